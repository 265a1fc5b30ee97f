#pragma once
// The TP-GMM value type: K components, P frames, (1+D)-dimensional Gaussians, time = variable 0.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace tpgmm {

/// Priors pi[K]; per frame j and component i a mean mu(j, i) (1+D) and covariance sigma(j, i)
/// ((1+D) × (1+D)), both in the local coordinates of frame j (the paper's Z^mu_{i,j},
/// Z^Sigma_{i,j}). A plain copyable value; algorithms are free functions over it.
class Model {
 public:
  Model() = default;
  /// A model with zero means and identity covariances, priors 1/K.
  Model(Eigen::Index K, Eigen::Index P, Eigen::Index D);

  Eigen::Index components() const { return K_; }
  Eigen::Index frames() const { return P_; }
  Eigen::Index dim() const { return D_; }  ///< spatial dimension D (without time)
  Eigen::Index var() const { return D_ + 1; }

  Eigen::VectorXd& priors() { return priors_; }
  const Eigen::VectorXd& priors() const { return priors_; }
  Eigen::VectorXd& mu(Eigen::Index j, Eigen::Index i) { return mu_[index(j, i)]; }
  const Eigen::VectorXd& mu(Eigen::Index j, Eigen::Index i) const { return mu_[index(j, i)]; }
  Eigen::MatrixXd& sigma(Eigen::Index j, Eigen::Index i) { return sigma_[index(j, i)]; }
  const Eigen::MatrixXd& sigma(Eigen::Index j, Eigen::Index i) const { return sigma_[index(j, i)]; }

  /// Every entry within `rel` of the other's, relative to the largest magnitude of that array.
  bool isApprox(const Model& other, double rel = 1e-12) const;
  /// Largest |a - b| / max(|b|, tiny) over all entries of one kind ("priors", "mu", "sigma").
  double max_relative_difference(const Model& other) const;
  bool operator==(const Model& other) const;

  /// Checks: K, P, D > 0, finite entries, priors in [0, 1] summing to 1 within 1e-9, every
  /// covariance symmetric (relative 1e-9) and positive definite. Messages start with `where`.
  void validate(const std::string& where) const;

 private:
  std::size_t index(Eigen::Index j, Eigen::Index i) const {
    return static_cast<std::size_t>(j * K_ + i);
  }
  Eigen::Index K_ = 0, P_ = 0, D_ = 0;
  Eigen::VectorXd priors_;
  std::vector<Eigen::VectorXd> mu_;
  std::vector<Eigen::MatrixXd> sigma_;
};

}  // namespace tpgmm
