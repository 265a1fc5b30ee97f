#pragma once
// The manifold reproduction's two Gauss-Newton fixed points, written once: the product of one
// component's frame Gaussians and GMR on time over the K products; and the adjoint of GMR's mean,
// the reverse-mode derivative that eq. 13's gradient on the manifold runs through
// (docs/ALGORITHMS.md, "Model addition on the manifold"). Private to the library.

#include <Eigen/Core>
#include <vector>

#include "tpgmm/manifold.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm::riemannian_detail {

constexpr int kMaxSteps = 30;       // Gauss-Newton steps of the product and of GMR
constexpr double kStepTol = 1e-12;  // stop when the tangent step's norm is below this

/// Every frame of a set checked and in its manifold form ("frame 1".. in messages).
std::vector<ManifoldFrame> manifold_frames(const manifold::StateSpace& S,
                                           const std::vector<Frame>& frames);

/// The product of one component's P local Gaussians (mean mu[j], tangent covariance sigma[j] in
/// frame j) seen in the global frame: each mapped by its frame, then the precision-weighted mean
/// iterated in the tangent space at the current estimate with each Gaussian transported there
/// (Zeestraten et al. 2017). NumericalError when a transported covariance is not positive definite.
ManifoldGaussian product_component(const manifold::StateSpace& S,
                                   const std::vector<ManifoldFrame>& frames,
                                   const std::vector<Eigen::VectorXd>& mu,
                                   const std::vector<Eigen::MatrixXd>& sigma);

/// The adjoint of product_component: given the gradients of a loss with respect to the product's
/// mean (tangent, 1 + d, the mean perturbed as Exp_x(e)) and to its covariance's entries, adds
/// the gradients with respect to the local Gaussians' means (tangent at mu[j]) and covariances'
/// entries to mu_bar[j] and sigma_bar[j]. The mean x is the zero of G(x) = sum_j Lambda_j(x)
/// Log_x(m_j) (m_j = frame_j(mu[j]), Lambda_j = (T_j C_j T_j^T)^-1, C_j = J_j sigma[j] J_j^T, T_j
/// the transport from m_j to x) and the covariance (sum_j Lambda_j(x))^-1: by the implicit
/// function theorem, lambda = -(dG/dx)^-T (the mean's gradient plus what the covariance sends to
/// x through the transports), then (dG/dm_j)^T lambda and (dG/dC_j)^T lambda with the
/// covariance's own terms. On Euclidean parts T_j = I and this is eq. 2's reverse mode.
void product_adjoint(const manifold::StateSpace& S, const std::vector<ManifoldFrame>& frames,
                     const std::vector<Eigen::VectorXd>& mu,
                     const std::vector<Eigen::MatrixXd>& sigma, const ManifoldGaussian& product,
                     const Eigen::VectorXd& product_mu_bar,
                     const Eigen::MatrixXd& product_sigma_bar, std::vector<Eigen::VectorXd>& mu_bar,
                     std::vector<Eigen::MatrixXd>& sigma_bar);

/// What a loss's gradient at GMR's means sends back to the K global Gaussians: per component the
/// gradient with respect to its mean (tangent, 1 + d, time first: the mean perturbed as
/// Exp_mu(e)), to its covariance's entries ((1+d) × (1+d); only the time column is read by GMR, so
/// only column 0 is filled) and to its prior.
struct GmrAdjoint {
  std::vector<Eigen::VectorXd> mu;
  std::vector<Eigen::MatrixXd> sigma;
  Eigen::VectorXd prior;
  void reset(Eigen::Index K, Eigen::Index tangent);
};

/// GMR on time over K global manifold Gaussians, with per-component quantities computed once.
class ManifoldGmr {
 public:
  ManifoldGmr(const manifold::StateSpace& S, const Eigen::VectorXd& priors,
              const std::vector<ManifoldGaussian>& comps);

  /// Mean (ambient y, D) and covariance (tangent, d × d) at time t. Nothing is allocated per call
  /// (the scratch below is the instance's, so at() is not const: one instance serves one
  /// reproduction's loop): the inner loop of eq. 13 on the manifold (~3.4 Gauss-Newton steps of K
  /// components a sample).
  void at(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::MatrixXd* sigma);

  /// The adjoint of the mean of the last at(t): given g, a loss's gradient with respect to the
  /// mean (spatial tangent, d, the mean perturbed as Exp_x(e)), adds its gradient with respect to
  /// the components to `out`. The mean x is the zero of F(x) = sum_i h_i (Log_x(mu_i) + T_i g_i
  /// dt_i) (T_i the transport from mu_i to x, g_i the gain, dt_i = t - mu_t,i); by the implicit
  /// function theorem dx = -(dF/dx)^-1 dF, so with lambda = -(dF/dx)^-T g each parameter's
  /// gradient is (dF/dparameter)^T lambda; the weights h_i (the softmax of the log-weights) and
  /// the gains (sigma_yt / sigma_tt) are then taken back to the covariances' time column, the
  /// means' time and the priors. On Euclidean parts dF/dx = -I, lambda = g and this is the
  /// Euclidean GMR's reverse mode (Eq13Gradient::backward).
  void mean_adjoint(double t, const Eigen::Ref<const Eigen::VectorXd>& g, GmrAdjoint& out);

 private:
  const manifold::StateSpace& S_;
  const Eigen::VectorXd& priors_;
  const std::vector<ManifoldGaussian>& comps_;
  Eigen::VectorXd log_norm_, inv_var_t_;
  Eigen::MatrixXd gain_;
  std::vector<Eigen::MatrixXd> cond_;
  // at()'s scratch: the weights, the estimate and its next value, a Log, a transported gain, the
  // step and the components' linearised conditional means (d × K).
  Eigen::VectorXd h_, x_, next_, u_, moved_, step_;
  Eigen::MatrixXd delta_;

  // T v, T = S.transport(from, to) without its time row and column and v of size d: the
  // transport is the identity but on the quaternion parts, where it is a rotation (T is not
  // formed: the Euclidean entries are v's, each quaternion part's 3 entries R(from, to) v there).
  void transport_spatial(const Eigen::VectorXd& from, const Eigen::VectorXd& to,
                         const Eigen::Ref<const Eigen::VectorXd>& v, Eigen::VectorXd& out) const;
};

}  // namespace tpgmm::riemannian_detail
