#pragma once
// Internal pieces of the linear quadratic tracking shared by lqt() and the online controller's
// re-plan (src/control/lqt.cpp, targets.cpp, controller.cpp): the targets and the Riccati
// recursion over the samples from k on, written in place into a whole-grid LqtTargets and
// LqtSolution (no tail copies), for inputs the caller has validated.

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "../reproduce_detail.hpp"
#include "tpgmm/control.hpp"

namespace tpgmm::detail {

/// The inverse of a 2 × 2 matrix by Eigen's formula (Eigen/src/LU/InverseImpl.h: the cofactors
/// times 1 / determinant), the same operations in the same order, so the same bits as
/// S.inverse(); inline (GCC 12 left Eigen's as an out-of-line call, ~5 % of a re-plan, perf).
template <typename M>
Eigen::Matrix2d inverse2(const M& S) {
  const double invdet = 1.0 / (S(0, 0) * S(1, 1) - S(1, 0) * S(0, 1));
  Eigen::Matrix2d out;
  out(0, 0) = S(1, 1) * invdet;
  out(1, 0) = -S(1, 0) * invdet;
  out(0, 1) = -S(0, 1) * invdet;
  out(1, 1) = S(0, 0) * invdet;
  return out;
}

/// The inverse of a symmetric positive definite D × D matrix of fixed size (D > 3: the pose's
/// tangent space, 6) by its Cholesky factor L, S^-1 = L^-T L^-1, with L^-1 by forward
/// substitution written out: Eigen's LLT solves against a fixed 6 × 12 right-hand side through its
/// general blocked kernels, ~30 % of the controller on the manifold (perf).
template <int D>
Eigen::Matrix<double, D, D> spd_inverse(const Eigen::Matrix<double, D, D>& S) {
  Eigen::Matrix<double, D, D> L = Eigen::Matrix<double, D, D>::Zero();
  for (int j = 0; j < D; ++j) {
    double diag = S(j, j);
    for (int k = 0; k < j; ++k) diag -= L(j, k) * L(j, k);
    L(j, j) = std::sqrt(diag);
    for (int i = j + 1; i < D; ++i) {
      double v = S(i, j);
      for (int k = 0; k < j; ++k) v -= L(i, k) * L(j, k);
      L(i, j) = v / L(j, j);
    }
  }
  Eigen::Matrix<double, D, D> Li = Eigen::Matrix<double, D, D>::Zero();  // L^-1, lower
  for (int j = 0; j < D; ++j) {
    Li(j, j) = 1.0 / L(j, j);
    for (int i = j + 1; i < D; ++i) {
      double v = 0.0;
      for (int k = j; k < i; ++k) v -= L(i, k) * Li(k, j);
      Li(i, j) = v / L(i, i);
    }
  }
  return Li.transpose().lazyProduct(Li);
}

/// q_k = argmax_i log(pi_i N(t | mu_i,t, sigma_i,tt)) of the product Gaussians (the GMR's time
/// weights h_i(t) before normalisation), the first on ties: the components target's choice for
/// either geometry (Gaussian or ManifoldGaussian: time is their first, Euclidean, coordinate).
template <class G>
Eigen::Index most_likely(const Eigen::VectorXd& priors, const std::vector<G>& g, double t) {
  Eigen::Index best = 0;
  double best_score = -INFINITY;
  for (Eigen::Index i = 0; i < priors.size(); ++i) {
    const G& c = g[static_cast<std::size_t>(i)];
    const double var = c.sigma(0, 0), d = t - c.mu[0];
    const double score = std::log(priors[i]) - 0.5 * std::log(var) - 0.5 * d * d / var;
    if (score > best_score) {
      best_score = score;
      best = i;
    }
  }
  return best;
}

/// The backward recursion over samples T-1 down to `from` and the forward pass from state x at
/// `from` (the formulas of lqt(), include/tpgmm/control.hpp), into s's columns and rows from
/// `from` on (s sized for the whole grid; what is before `from` is left as it is). With
/// `positional`, every Q_k is taken as zero outside its top-left D × D block and every m_k as
/// zero outside its first D entries (the targets of the gmr and components builders), and the
/// products with them use those parts only. Nothing is checked: the caller has.
void riccati_from(const IntegratorChain& chain, const LqtTargets& targets, double r,
                  const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Index from, bool positional,
                  LqtSolution& s);

/// lqt(chain, targets, r, x1) (checks included), with `positional` as above: the targets are the
/// builders' (lqt from a skill).
LqtSolution lqt_solve(const IntegratorChain& chain, const LqtTargets& targets, double r,
                      const Eigen::Ref<const Eigen::VectorXd>& x1, bool positional);

/// What an online controller keeps between its re-plans (Controller::replan): its frames as
/// tracks for their validation, and the GMR over its whole grid with each component's product
/// parts per frame, so that a re-plan neither allocates nor transforms again the frames that did
/// not change.
struct ReplanWorkspace {
  ReplanWorkspace(const std::vector<Frame>& frames, const Eigen::VectorXd& t, Eigen::Index K);
  TaskParameters tracks;   ///< the frames last validated, one constant track each
  ConstantFramesMean gmr;  ///< over the controller's whole time grid, with parts kept
  Covariances sigma;       ///< the GMR covariance at every sample of the grid
};

/// The targets the options ask for at the samples k..T-1 of the grid the workspace was made for
/// (T samples), for constant frames (P of them, validated by the caller; the model the one of
/// every earlier call with this workspace), written into rows k..T-1 of `out` (sized for the
/// whole grid; rows before are left as they are): the same values as lqt_targets over the times
/// t[first..T-1] for those rows, with first = max(0, k - (smooth - 1)) (the reproduction's moving
/// average at k reads the samples from first on). `start` is not touched.
void targets_into(const Model& model, const std::vector<Frame>& frames, const LqtOptions& options,
                  Eigen::Index k, ReplanWorkspace& ws, LqtTargets& out);

}  // namespace tpgmm::detail
