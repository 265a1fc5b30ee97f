#pragma once
// Reproduction: product of the frame Gaussians in the global frame (eq. 1-2), then Gaussian mixture
// regression on time, with its covariance; the moving-average filter of the paper's §5.

#include <Eigen/Core>
#include <cstddef>
#include <type_traits>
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

/// T square matrices n × n (a trajectory's covariances) in one contiguous block: sample k is
/// columns k n .. k n + n - 1 of the n × (T n) matrix `block()`. One allocation for the whole
/// trajectory instead of one per sample; indexed and iterated like a vector of matrices, each
/// element an Eigen::Map of its n × n block (copy it into an Eigen::MatrixXd to keep it).
class Covariances {
 public:
  template <bool Const>
  class Iterator {
   public:
    using Owner = std::conditional_t<Const, const Covariances, Covariances>;
    Iterator(Owner* owner, std::size_t k) : owner_(owner), k_(k) {}
    auto operator*() const { return (*owner_)[k_]; }
    Iterator& operator++() {
      ++k_;
      return *this;
    }
    bool operator==(const Iterator& o) const { return k_ == o.k_; }

   private:
    Owner* owner_;
    std::size_t k_;
  };

  Covariances() = default;
  Covariances(std::size_t T, Eigen::Index n) { resize(T, n); }
  /// T matrices n × n, uninitialised.
  void resize(std::size_t T, Eigen::Index n) {
    T_ = T;
    n_ = n;
    block_.resize(n, n * static_cast<Eigen::Index>(T));
  }
  void clear() { resize(0, 0); }
  std::size_t size() const { return T_; }
  bool empty() const { return T_ == 0; }
  Eigen::Index dim() const { return n_; }  ///< n
  Eigen::Map<Eigen::MatrixXd> operator[](std::size_t k) {
    return {block_.data() + offset(k), n_, n_};
  }
  Eigen::Map<const Eigen::MatrixXd> operator[](std::size_t k) const {
    return {block_.data() + offset(k), n_, n_};
  }
  Iterator<false> begin() { return {this, 0}; }
  Iterator<false> end() { return {this, T_}; }
  Iterator<true> begin() const { return {this, 0}; }
  Iterator<true> end() const { return {this, T_}; }
  /// All T matrices side by side, n × (T n).
  Eigen::MatrixXd& block() { return block_; }
  const Eigen::MatrixXd& block() const { return block_; }
  bool operator==(const Covariances& o) const {
    return T_ == o.T_ && n_ == o.n_ && (T_ == 0 || block_ == o.block_);
  }

 private:
  Eigen::Index offset(std::size_t k) const { return static_cast<Eigen::Index>(k) * n_ * n_; }
  Eigen::MatrixXd block_;  // n × (T n)
  std::size_t T_ = 0;
  Eigen::Index n_ = 0;
};

/// A reproduced trajectory at the requested times.
struct Trajectory {
  Eigen::VectorXd t;     ///< T
  Eigen::MatrixXd mean;  ///< T × D
  Covariances sigma;     ///< T matrices D × D (empty if not requested)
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
