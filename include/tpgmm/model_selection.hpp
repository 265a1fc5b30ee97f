#pragma once
// Choosing the number of components K by the Bayesian information criterion. The paper fixes K by
// hand ("heuristically established in four"); this is what a scikit-learn user reaches for.

#include <optional>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm {

/// Free parameters of a TP-GMM with K components, P frames and D spatial dimensions: K - 1 priors,
/// and per component and frame a (1+D) mean and a symmetric (1+D) × (1+D) covariance.
Eigen::Index parameter_count(Eigen::Index K, Eigen::Index P, Eigen::Index D);

/// BIC = -2 · N · mean_loglik + parameters · ln N, with mean_loglik the mean log-likelihood per
/// sample of N samples (lower is better).
double bic(double mean_loglik, Eigen::Index samples, Eigen::Index parameters);

/// One K of a selection: the fit's mean log-likelihood per sample (of the returned model),
/// parameters, BIC; or why it could not be fitted (e.g. an empty time bin), then no numbers.
struct KCandidate {
  Eigen::Index K = 0;
  double loglik = 0.0;
  Eigen::Index parameters = 0;
  double bic = 0.0;
  int iterations = 0;
  std::string failed;  ///< empty when fitted
};

template <class M>
struct BasicKSelection {
  std::vector<KCandidate> candidates;  ///< in K order, K_min..K_max
  Eigen::Index best_K = 0;             ///< the lowest BIC among the fitted ones
  BasicSkill<M> skill;                 ///< fitted with best_K
};
using KSelection = BasicKSelection<Model>;
using RiemannianKSelection = BasicKSelection<ManifoldModel>;

/// Fits K = k_min..k_max with `options` (its K is ignored) in the geometry of M (Model: the
/// paper's EM, the default; ManifoldModel: the Riemannian EM on the demonstrations' space, whose
/// Gaussians have 1 + d tangent dimensions, so parameter_count(K, P, d)) and keeps the lowest BIC.
/// Throws InvalidInput for a bad range, or when no K in it can be fitted (naming each reason).
/// Instantiated for Model and ManifoldModel.
template <class M = Model>
BasicKSelection<M> select_components(const std::vector<Demonstration>& demos, Eigen::Index k_min,
                                     Eigen::Index k_max, const FitOptions& options);
/// The same on a set validated already: no candidate's fit checks it again.
template <class M = Model>
BasicKSelection<M> select_components(const ValidatedDemonstrations& demos, Eigen::Index k_min,
                                     Eigen::Index k_max, const FitOptions& options);

}  // namespace tpgmm
