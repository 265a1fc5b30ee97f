#include "tpgmm/model_selection.hpp"

#include <cmath>
#include <limits>
#include <type_traits>

#include "riemannian/detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm {

Eigen::Index parameter_count(Eigen::Index K, Eigen::Index P, Eigen::Index D) {
  const Eigen::Index v = 1 + D;
  return (K - 1) + K * P * (v + v * (v + 1) / 2);
}

double bic(double mean_loglik, Eigen::Index samples, Eigen::Index parameters) {
  const auto N = static_cast<double>(samples);
  return -2.0 * N * mean_loglik + static_cast<double>(parameters) * std::log(N);
}

namespace {

// The candidates' fits of one geometry on a validated set and the dimension their Gaussians have
// (1 + that is their size). On the manifold the set's space is taken once (space_of checks the
// undeclared members' quaternions, O(N)), not again by each K's fit.
struct EuclideanCandidates {
  const ValidatedDemonstrations& demos;
  Eigen::Index gaussian_dim() const { return demos.dim(); }
  Skill fit(const FitOptions& o) const { return fit_skill(demos, o); }
};
struct ManifoldCandidates {
  const ValidatedDemonstrations& demos;
  Space space = riemannian_detail::space_of(demos);
  Eigen::Index gaussian_dim() const { return space.tangent_dim(); }
  RiemannianSkill fit(const FitOptions& o) const {
    return riemannian_detail::fit_skill_in_space(demos, space, o);
  }
};
template <class M>
using CandidatesOf =
    std::conditional_t<std::is_same_v<M, Model>, EuclideanCandidates, ManifoldCandidates>;

void check_range(Eigen::Index k_min, Eigen::Index k_max) {
  if (k_min < 1 || k_max < k_min) {
    throw InvalidInput("K range " + std::to_string(k_min) + ".." + std::to_string(k_max) +
                       " must be A..B with 1 <= A <= B");
  }
  if (k_max - k_min > 99) throw InvalidInput("K range: at most 100 values of K");
}

// Every K of a checked range on a validated set: each candidate's fit trusts the set.
template <class M>
BasicKSelection<M> select_validated(const ValidatedDemonstrations& demos, Eigen::Index k_min,
                                    Eigen::Index k_max, const FitOptions& options) {
  const CandidatesOf<M> candidates{demos};
  const Eigen::Index N = demos.samples(), P = demos.frame_count(), D = candidates.gaussian_dim();

  BasicKSelection<M> out;
  double best = std::numeric_limits<double>::infinity();
  std::string reasons;
  for (Eigen::Index K = k_min; K <= k_max; ++K) {
    KCandidate c;
    c.K = K;
    c.parameters = parameter_count(K, P, D);
    FitOptions o = options;
    o.K = K;
    try {
      BasicSkill<M> s = candidates.fit(o);
      c.loglik = s.fit.loglik;
      c.iterations = s.fit.iterations;
      c.bic = bic(c.loglik, N, c.parameters);
      if (c.bic < best) {  // ties keep the smaller K
        best = c.bic;
        out.best_K = K;
        out.skill = std::move(s);
      }
    } catch (const InvalidInput& e) {
      c.failed = e.what();
    } catch (const NumericalError& e) {
      c.failed = e.what();
    }
    if (!c.failed.empty()) reasons += "; K = " + std::to_string(K) + ": " + c.failed;
    out.candidates.push_back(std::move(c));
  }
  if (out.best_K == 0) {
    throw InvalidInput("no K in " + std::to_string(k_min) + ".." + std::to_string(k_max) +
                       " could be fitted" + reasons);
  }
  return out;
}

}  // namespace

template <class M>
BasicKSelection<M> select_components(const std::vector<Demonstration>& demos, Eigen::Index k_min,
                                     Eigen::Index k_max, const FitOptions& options) {
  check_range(k_min, k_max);
  return select_validated<M>(ValidatedDemonstrations(demos), k_min, k_max, options);
}

template <class M>
BasicKSelection<M> select_components(const ValidatedDemonstrations& demos, Eigen::Index k_min,
                                     Eigen::Index k_max, const FitOptions& options) {
  check_range(k_min, k_max);
  return select_validated<M>(demos, k_min, k_max, options);
}

template KSelection select_components<Model>(const std::vector<Demonstration>&, Eigen::Index,
                                             Eigen::Index, const FitOptions&);
template RiemannianKSelection select_components<ManifoldModel>(const std::vector<Demonstration>&,
                                                               Eigen::Index, Eigen::Index,
                                                               const FitOptions&);
template KSelection select_components<Model>(const ValidatedDemonstrations&, Eigen::Index,
                                             Eigen::Index, const FitOptions&);
template RiemannianKSelection select_components<ManifoldModel>(const ValidatedDemonstrations&,
                                                               Eigen::Index, Eigen::Index,
                                                               const FitOptions&);

}  // namespace tpgmm
