#pragma once
// Reproduction: product of the frame Gaussians in the global frame (eq. 1-2), then Gaussian mixture
// regression on time, with its covariance; the moving-average filter of the paper's §5.

#include <Eigen/Core>
#include <vector>

#include "tpgmm/frame.hpp"
#include "tpgmm/model.hpp"

namespace tpgmm {

/// A Gaussian in the global (1+D) space, time first.
struct Gaussian {
  Eigen::VectorXd mu;     ///< 1+D
  Eigen::MatrixXd sigma;  ///< (1+D) × (1+D)
};

/// Eq. 2 for one time sample: the K products prod_j N(A_j mu(j,i) + b_j, A_j sigma(j,i) A_j^T),
/// with A_j, b_j acting on (1+D) as blockdiag(1, A) and [0; b]. `frames` holds P frames.
std::vector<Gaussian> product_of_gaussians(const Model& model, const std::vector<Frame>& frames);

/// A reproduced trajectory at the requested times.
struct Trajectory {
  Eigen::VectorXd t;                   ///< T
  Eigen::MatrixXd mean;                ///< T × D
  std::vector<Eigen::MatrixXd> sigma;  ///< T matrices D × D (empty if not requested)
};

struct ReproduceOptions {
  int smooth = 1;          ///< moving-average window on the mean (1 = none; the paper uses 2)
  bool covariance = true;  ///< also compute the GMR covariance (with the mixture spread term)
  void validate() const;
};

/// GMR on time of K global Gaussians with priors: mean and covariance of y given t.
/// mean (D), sigma (D × D); sigma includes the spread term sum h_i m_i m_i^T - m m^T and no added
/// regularisation.
void gmr(const Eigen::VectorXd& priors, const std::vector<Gaussian>& components, double t,
         Eigen::Ref<Eigen::VectorXd> mean, Eigen::MatrixXd* sigma);

/// Reproduces y at times t (T) for task parameters `frames` (P tracks, constant or T samples):
/// products once when every track is constant, per sample otherwise; then GMR; then the filter.
Trajectory reproduce(const Model& model, const TaskParameters& frames,
                     const Eigen::Ref<const Eigen::VectorXd>& t,
                     const ReproduceOptions& options = {});

/// Causal moving average over `window` samples, shortened at the start:
/// out(k) = mean of y(max(0, k-window+1) .. k). y is T × D, one sample per row; window 1 = copy.
Eigen::MatrixXd moving_average(const Eigen::Ref<const Eigen::MatrixXd>& y, int window);

/// A const model plus the workspace of repeated reproduction, for control loops: no allocation
/// after construction when the frames are constant, and one Reproducer per thread can share a
/// model.
class Reproducer {
 public:
  explicit Reproducer(const Model& model);
  /// GMR over given global components (no frames): priors (K) and K Gaussians in (1+D).
  Reproducer(const Eigen::VectorXd& priors, const std::vector<Gaussian>& components);
  /// Sets constant frames (P of them): computes the K products once.
  void set_frames(const std::vector<Frame>& frames);
  /// Mean (D) and, if sigma is not null, covariance (D × D) at time t for the frames last set.
  void at(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::MatrixXd* sigma = nullptr) const;

 private:
  void set_components(const Eigen::VectorXd& priors, const std::vector<Gaussian>& components);
  const Model* model_ = nullptr;
  Eigen::Index K_ = 0, D_ = 0;
  // Per component, precomputed for the conditional on time.
  Eigen::VectorXd log_norm_, mu_t_, inv_var_t_;
  Eigen::MatrixXd mu_y_, gain_;            // D × K each
  std::vector<Eigen::MatrixXd> cond_cov_;  // K of D × D
  mutable Eigen::VectorXd h_, dt_, dm_;
  mutable Eigen::MatrixXd m_;
};

}  // namespace tpgmm
