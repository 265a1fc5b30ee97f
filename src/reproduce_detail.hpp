#pragma once
// Internal fast path of reproduction for inputs that were validated once by the caller.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <vector>

#include "tpgmm/frame.hpp"
#include "tpgmm/model.hpp"

namespace tpgmm::detail {

/// Each frame lifted to the (1+D) space: blockdiag(1, A_j) and [0; b_j] (time is not transformed).
void lift_frames(const std::vector<Frame>& frames, std::vector<Eigen::MatrixXd>& Ab,
                 std::vector<Eigen::VectorXd>& bb);

/// GMR's conditioning of component i on time, the library's one implementation (Reproducer and
/// ConstantFramesMean): from its global Gaussian (mu, sigma) and prior, the log of its weight's
/// normaliser log pi_i - 1/2 log(2 pi sigma_tt), mu_t, 1/sigma_tt, mu_y, the gain
/// sigma_yt / sigma_tt (columns i of mu_y and gain) and the conditional covariance
/// sigma_yy - sigma_yt gain^T.
inline void condition_on_time(const Eigen::VectorXd& mu, const Eigen::MatrixXd& sigma, double prior,
                              Eigen::Index i, Eigen::VectorXd& log_norm, Eigen::VectorXd& mu_t,
                              Eigen::VectorXd& inv_var_t, Eigen::MatrixXd& mu_y,
                              Eigen::MatrixXd& gain, Eigen::MatrixXd& cond_cov) {
  const Eigen::Index D = mu.size() - 1;
  const double var_t = sigma(0, 0);
  mu_t[i] = mu[0];
  inv_var_t[i] = 1.0 / var_t;
  log_norm[i] = std::log(prior) - 0.5 * std::log(2.0 * std::numbers::pi * var_t);
  mu_y.col(i) = mu.tail(D);
  gain.col(i) = sigma.col(0).tail(D) / var_t;
  cond_cov = sigma.bottomRightCorner(D, D) - sigma.col(0).tail(D) * gain.col(i).transpose();
}

/// Eq. 1-2 for one component: the product of its P frame Gaussians mapped to the global frame,
/// with workspaces sized once (Cholesky solves, no explicit inverse of the inputs).
class ProductWorkspace {
 public:
  explicit ProductWorkspace(Eigen::Index var);
  /// mu (1+D) and sigma ((1+D) × (1+D)) of component i for lifted frames Ab, bb.
  void compute(const Model& model, Eigen::Index i, const std::vector<Eigen::MatrixXd>& Ab,
               const std::vector<Eigen::VectorXd>& bb, Eigen::VectorXd& mu, Eigen::MatrixXd& sigma);

 private:
  Eigen::MatrixXd I_, tmp_, sigma_g_, precision_, inv_;
  Eigen::VectorXd mu_g_, eta_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

/// GMR mean (T × D) for one set of constant frames and fixed times, for any model with the
/// frames' P and D and K components: products (eq. 2) then all T samples in vectorised passes.
/// Workspaces are sized at construction, so repeated calls (the model-addition objective) do not
/// allocate. Frames and times are not re-validated.
class ConstantFramesMean {
 public:
  ConstantFramesMean(const std::vector<Frame>& frames, const Eigen::Ref<const Eigen::VectorXd>& t,
                     Eigen::Index K);
  /// The mean for `model`; valid until the next call.
  const Eigen::MatrixXd& operator()(const Model& model);
  /// After operator(): the GMR covariance (D × D) at every time, with the mixture spread term
  /// sum_i h_i (Sigma_i,y|t + (m_i - m)(m_i - m)^T), into `sigma` (T matrices).
  void covariance(std::vector<Eigen::MatrixXd>& sigma);

 private:
  Eigen::Index K_, D_, var_, T_;
  std::vector<Eigen::MatrixXd> Ab_;  // blockdiag(1, A_j)
  std::vector<Eigen::VectorXd> bb_;  // [0; b_j]
  Eigen::VectorXd t_;
  ProductWorkspace product_;
  Eigen::MatrixXd sigma_p_;
  Eigen::VectorXd mu_p_;
  Eigen::VectorXd log_norm_, mu_t_, inv_var_t_;
  Eigen::MatrixXd mu_y_, gain_;  // D × K
  Eigen::MatrixXd w_;            // T × K: log-weights, then responsibilities
  Eigen::VectorXd mx_, total_, dt_;
  Eigen::MatrixXd mean_;                   // T × D
  std::vector<Eigen::MatrixXd> cond_cov_;  // K of D × D: Sigma_yy - Sigma_yt Sigma_ty / Sigma_tt
  Eigen::MatrixXd dm_;                     // T × D: m_i(t) - m(t) of one component
  Eigen::MatrixXd upper_;  // T × D(D+1)/2: the upper triangle of the covariance over time
};

}  // namespace tpgmm::detail
