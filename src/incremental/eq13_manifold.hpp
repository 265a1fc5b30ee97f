#pragma once
// Eq. 6-9 and 13 of model addition (§4.2) on the manifold: the concatenated model of two manifold
// models (eq. 6), its simplification by a mixing matrix (eq. 7-9) with each merged mean the
// weighted Karcher mean of the concatenated components' means and its covariance their tangent
// covariances transported to it plus the spread term, and eq. 13 measured by the manifold GMR in
// the tangent space at each target sample. Private to the library (src/incremental/).

#include <Eigen/Core>
#include <vector>

#include "../riemannian/detail.hpp"
#include "../riemannian/gmr.hpp"
#include "tpgmm/demonstration.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm::detail {

// The concatenation (eq. 6) of `existing` (weight f1) and `added` (1 - f1), simplified to K
// components (default: the existing model's) by w ((K1+K2) × K, column-major).
class ManifoldSimplifier {
 public:
  ManifoldSimplifier(const ManifoldModel& existing, const ManifoldModel& added, double f1,
                     Eigen::Index K = 0)
      : S_(existing.space()),
        space_(existing.space()),
        K_(K > 0 ? K : existing.components()),
        P_(existing.frames()),
        K12_(existing.components() + added.components()),
        beta_(K12_),
        pi_(K_),
        a_(K12_) {
    beta_.head(existing.components()) = f1 * existing.priors();
    beta_.tail(added.components()) = (1.0 - f1) * added.priors();
    for (Eigen::Index j = 0; j < P_; ++j) {
      Eigen::MatrixXd theta(S_.ambient(), K12_);
      for (Eigen::Index i = 0; i < K12_; ++i) {
        const bool old = i < existing.components();
        const ManifoldModel& m = old ? existing : added;
        const Eigen::Index ii = old ? i : i - existing.components();
        theta.col(i) = m.mu(j, ii);
        xi_.push_back(m.sigma(j, ii));
      }
      theta_.push_back(std::move(theta));
    }
  }

  Eigen::Index rows() const { return K12_; }
  Eigen::Index frames() const { return P_; }
  Eigen::Index cols() const { return K_; }
  const Space& space() const { return space_; }
  const Eigen::VectorXd& beta() const { return beta_; }

  // Eq. 7-9 on the manifold for w. False if a column of w carries no weight.
  bool simplify(const double* w, ManifoldModel& out) const {
    const Eigen::Map<const Eigen::MatrixXd> W(w, K12_, K_);
    pi_.noalias() = W.transpose() * beta_;  // eq. 7
    for (Eigen::Index l = 0; l < K_; ++l) {
      if (!(pi_[l] > 1e-300)) return false;
    }
    out.priors() = pi_ / pi_.sum();
    for (Eigen::Index l = 0; l < K_; ++l) {
      a_ = W.col(l).cwiseProduct(beta_) / pi_[l];  // weights that sum to one
      for (Eigen::Index j = 0; j < P_; ++j) merge(j, a_, out.mu(j, l), out.sigma(j, l));
    }
    return true;
  }

  // One merged Gaussian of frame j with weights a (K12, summing to one): eq. 8 as the weighted
  // Karcher mean mu of the means theta_i (Gauss-Newton from their chordal mean), eq. 9 as
  // sum_i a_i (T_i Xi_i T_i^T + Log_mu(theta_i) Log_mu(theta_i)^T), T_i the transport from
  // theta_i to mu. On Euclidean parts these are eq. 8-9 exactly.
  void merge(Eigen::Index j, const Eigen::VectorXd& a, Eigen::VectorXd& mu,
             Eigen::MatrixXd& sigma) const {
    const Eigen::MatrixXd& theta = theta_[static_cast<std::size_t>(j)];
    mu = riemannian_detail::chordal_mean(S_, theta, a);
    manifold::karcher_mean(S_, theta, a, mu);
    sigma = riemannian_detail::tangent_scatter(S_, theta, a, mu);  // the spread term
    for (Eigen::Index i = 0; i < K12_; ++i) {
      if (a[i] == 0.0) continue;
      sigma += a[i] * riemannian_detail::transported(S_, theta.col(i), mu, xi_[idx(j, i)]);
    }
    sigma = 0.5 * (sigma + sigma.transpose()).eval();
  }

  // The adjoint of merge() (reverse mode, its implicit function): for the merged Gaussian of
  // frame j with weights a (mean mu, covariance sigma as merge() gave them) and the adjoints of a
  // function of them, mu_bar (tangent at mu: the function's gradient along Exp_mu) and sigma_bar
  // (its gradient in sigma's entries), adds to a_bar (K12) the function's gradient in a, the
  // weights taken as independent. Eq13_manifold.cpp gives the derivation.
  void merge_adjoint(Eigen::Index j, const Eigen::VectorXd& a, const Eigen::VectorXd& mu,
                     const Eigen::VectorXd& mu_bar, const Eigen::MatrixXd& sigma_bar,
                     Eigen::VectorXd& a_bar) const;

 private:
  std::size_t idx(Eigen::Index j, Eigen::Index i) const {
    return static_cast<std::size_t>(j * K12_ + i);
  }
  manifold::StateSpace S_;
  Space space_;
  Eigen::Index K_, P_, K12_;
  Eigen::VectorXd beta_;
  mutable Eigen::VectorXd pi_, a_;
  std::vector<Eigen::MatrixXd> theta_;  // per frame: (1+D) × K12, the components' means
  std::vector<Eigen::MatrixXd> xi_;     // j * K12 + i: tangent covariances at theta
};

// Eq. 13 on the manifold: sum over targets m of (1/T_m) sum_k ||Log_{y_m(k)}(y^s_m(k))||^2, y^s
// the manifold GMR mean of the model for the target's frames and times (reproduce_riemannian,
// unsmoothed). On Euclidean parts Log_y(y^s) = y^s - y (eq. 13 as written); on a quaternion part
// its norm is the geodesic distance on S^3 (half the rotation angle between them).
class ManifoldEq13Targets {
 public:
  ManifoldEq13Targets(const std::vector<Demonstration>& targets, const Space& space)
      : S_(space), targets_(&targets) {}
  double operator()(const ManifoldModel& model) const {
    ReproduceOptions ro;
    ro.covariance = false;
    Eigen::VectorXd a(S_.ambient()), b(S_.ambient()), u(S_.tangent());
    double f = 0.0;
    for (const Demonstration& d : *targets_) {
      const Eigen::MatrixXd y = reproduce_riemannian(model, d.frames, d.t, ro).mean;
      double s = 0.0;
      for (Eigen::Index k = 0; k < y.rows(); ++k) {
        a[0] = b[0] = d.t[k];
        a.tail(a.size() - 1) = d.y.row(k).transpose();
        b.tail(b.size() - 1) = y.row(k).transpose();
        S_.log(a, b, u);
        s += u.squaredNorm();
      }
      f += s / static_cast<double>(d.samples());
    }
    return f;
  }

 private:
  manifold::StateSpace S_;
  const std::vector<Demonstration>* targets_;
};

// Eq. 13 on the manifold and its gradient with respect to the mixing matrix w, in reverse mode:
// through the manifold GMR (ManifoldGmr::mean_adjoint: the implicit-function adjoint of its
// Gauss-Newton fixed point at every sample) to the K products of every target's frames, through
// the products (product_adjoint: the adjoint of their fixed point) to the merged components' local
// Gaussians, exactly through the priors (eq. 7), and to w through eq. 8-9 (the weighted Karcher
// means and merged covariances) by the merges' implicit-function adjoint
// (ManifoldSimplifier::merge_adjoint). The value is ManifoldEq13Targets' to the last bit (the same
// products and GMR in the same order). On an all-Euclidean space it is Eq13Gradient's gradient.
class ManifoldEq13Gradient {
 public:
  ManifoldEq13Gradient(const ManifoldSimplifier& simplifier,
                       const std::vector<Demonstration>& targets);
  /// Eq. 13 at w into f and, when grad is not null, its gradient (K12 × K, column-major). False
  /// (f and grad unset) where the value is not defined: a column of w without weight, a simplified
  /// model the reproduction refuses, or a product's covariance not positive definite.
  bool operator()(const double* w, ManifoldModel& model, double& f, double* grad) const;

 private:
  // One set of frames of a target (one for constant frames, one per sample otherwise), its K
  // products at the current w and what the GMR's samples sent back to them.
  struct Slot {
    std::vector<ManifoldFrame> frames;
    std::vector<ManifoldGaussian> comps;
    riemannian_detail::GmrAdjoint adjoint;
  };
  const ManifoldSimplifier& s_;
  manifold::StateSpace S_;
  const std::vector<Demonstration>* targets_;
  mutable std::vector<std::vector<Slot>> slots_;  // per target
};

}  // namespace tpgmm::detail
