#pragma once
// The Riemannian TP-GMM (--geometry riemannian): the paper's model with states on R^1 (time) ×
// R^n × S^3 parts. Gaussians live in the tangent space at their mean; EM estimates means by
// Gauss-Newton on the manifold; frames act on quaternions by rotation; the product of the frames'
// Gaussians and GMR are iterated in tangent spaces with parallel transport, so a reproduced
// orientation is a unit quaternion by construction (docs/ALGORITHMS.md). The Euclidean model of
// the paper (model.hpp, fit.hpp, reproduce.hpp) stays the default.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/manifold.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm {

/// A frame acting on the parts of a state. From a Frame (A, b) of the file: on a Euclidean part
/// x -> A_part x + b_part; on a quaternion part the 4 × 4 block of A must be a left
/// multiplication L(a) by a unit quaternion a (eq. 21 writes the identity, L(1)) and b's four
/// entries a unit quaternion, and q -> b_q ⊗ a ⊗ q (A acts first, then the offset, as in
/// A x + b). Blocks of A between different parts must be zero.
struct ManifoldFrame {
  Eigen::MatrixXd A;                     ///< D × D as given (its Euclidean blocks are used)
  Eigen::VectorXd b;                     ///< D as given (its Euclidean blocks are used)
  std::vector<manifold::Quat> rotation;  ///< per quaternion part: o = b_q ⊗ a
  Eigen::MatrixXd J;      ///< (1+d) × (1+d) action on tangent vectors: blockdiag(1, A, R(o))
  Eigen::MatrixXd J_inv;  ///< its inverse
};
/// Converts and checks a frame for `space` (tolerance 1e-6 on the quaternion structure); the
/// message starts with `where`.
ManifoldFrame manifold_frame(const manifold::StateSpace& S, const Frame& f,
                             const std::string& where);
/// Global from local ([t; y], 1 + D entries) and back.
Eigen::VectorXd to_global(const manifold::StateSpace& S, const ManifoldFrame& f,
                          const Eigen::Ref<const Eigen::VectorXd>& local);
Eigen::VectorXd to_local(const manifold::StateSpace& S, const ManifoldFrame& f,
                         const Eigen::Ref<const Eigen::VectorXd>& global);

/// K components, P frames; per frame j and component i a mean on the manifold mu(j, i) (1+D
/// ambient entries, time first) and a covariance sigma(j, i) ((1+d) × (1+d)) in the tangent space
/// at that mean, both in the local coordinates of frame j.
class ManifoldModel {
 public:
  ManifoldModel() = default;
  /// Means at the origin (quaternions at the identity), identity covariances, priors 1/K.
  ManifoldModel(const Space& space, Eigen::Index K, Eigen::Index P);
  const Space& space() const { return space_; }
  Eigen::Index components() const { return K_; }
  Eigen::Index frames() const { return P_; }
  Eigen::Index dim() const { return space_.ambient_dim(); }  ///< D
  Eigen::Index ambient() const { return space_.ambient_dim() + 1; }
  Eigen::Index tangent() const { return space_.tangent_dim() + 1; }
  Eigen::VectorXd& priors() { return priors_; }
  const Eigen::VectorXd& priors() const { return priors_; }
  Eigen::VectorXd& mu(Eigen::Index j, Eigen::Index i) { return mu_[index(j, i)]; }
  const Eigen::VectorXd& mu(Eigen::Index j, Eigen::Index i) const { return mu_[index(j, i)]; }
  Eigen::MatrixXd& sigma(Eigen::Index j, Eigen::Index i) { return sigma_[index(j, i)]; }
  const Eigen::MatrixXd& sigma(Eigen::Index j, Eigen::Index i) const { return sigma_[index(j, i)]; }
  /// K, P > 0, finite entries, priors summing to 1 within 1e-9, quaternion means of unit norm
  /// within 1e-9, covariances symmetric (relative 1e-9) and positive definite.
  void validate(const std::string& where) const;

 private:
  std::size_t index(Eigen::Index j, Eigen::Index i) const {
    return static_cast<std::size_t>(j * K_ + i);
  }
  Space space_;
  Eigen::Index K_ = 0, P_ = 0;
  Eigen::VectorXd priors_;
  std::vector<Eigen::VectorXd> mu_;
  std::vector<Eigen::MatrixXd> sigma_;
};

/// The Riemannian fit: demonstrations checked as for the Euclidean one (a declared space, or R^D
/// when undeclared), the local data X_j[n] = frame_j^-1([t; y]), the time-based initialisation
/// (the Euclidean one's bins; per bin the Karcher mean and the tangent covariance / (n - 1) +
/// reg I) and the EM: E-step N(Log_mu(x) | 0, Sigma) in each frame, M-step priors, means by
/// Gauss-Newton (karcher_mean from the previous mean) and covariances about the new mean + reg I,
/// stopped by the Euclidean EM's rule (options.tol, min_iter, max_iter). options.threads must be
/// 1 and options.init.method time-based.
struct ManifoldFitResult {
  ManifoldModel model;
  FitReport report;
};
ManifoldFitResult fit_riemannian(const std::vector<Demonstration>& demos,
                                 const FitOptions& options);
/// The same on a set validated already (not checked again): the same model bit for bit.
ManifoldFitResult fit_riemannian(const ValidatedDemonstrations& demos, const FitOptions& options);

/// The mean log-likelihood per sample of demonstrations under a manifold model (the E-step's,
/// which FitReport::loglik reports): (1/N) sum_n log sum_i pi_i prod_j N(Log_mu(X_j[n]) | 0,
/// Sigma). The demonstrations must be valid, with the model's space (or none declared), D and P.
double mean_log_likelihood_riemannian(const ManifoldModel& model,
                                      const std::vector<Demonstration>& demos);
/// The same for a set validated already (its members are not checked again).
double mean_log_likelihood_riemannian(const ManifoldModel& model,
                                      const ValidatedDemonstrations& demos);

/// A Gaussian on the manifold: mean (1+D ambient), covariance in its tangent space (1+d).
struct ManifoldGaussian {
  Eigen::VectorXd mu;
  Eigen::MatrixXd sigma;
};
/// The product of the frames' Gaussians of every component for one set of frames (P of them): each
/// frame's Gaussian mapped to the global frame (mean by the frame's action, covariance J Sigma
/// J^T), then the precision-weighted mean iterated in the tangent space at the current estimate
/// with each Gaussian transported there, until the step is below 1e-12 (at most 30 steps).
std::vector<ManifoldGaussian> product_riemannian(const ManifoldModel& model,
                                                 const std::vector<Frame>& frames);
/// GMR on time: at each t, the mean y on the manifold iterated in the tangent space at the
/// current estimate (each component transported there), covariance (d × d) in the tangent space
/// at the returned mean, with the mixture spread term. Mean rows are ambient (D), quaternion
/// parts of unit norm by construction. smooth > 1: a moving average of the Euclidean parts and,
/// on quaternion parts, the normalised average of the window's quaternions (hemisphere-aligned).
Trajectory reproduce_riemannian(const ManifoldModel& model, const TaskParameters& frames,
                                const Eigen::Ref<const Eigen::VectorXd>& t,
                                const ReproduceOptions& options = {});

/// The reproduction by overload, for code written once over both geometries (reproduce.hpp's
/// for a Model).
inline Trajectory reproduce(const ManifoldModel& model, const TaskParameters& frames,
                            const Eigen::Ref<const Eigen::VectorXd>& t,
                            const ReproduceOptions& options = {}) {
  return reproduce_riemannian(model, frames, t, options);
}

/// Errors of a reproduction of a pose trajectory against a demonstration (both T × D) in `space`:
/// eq. 17 over the Euclidean parts (positions); on quaternion parts the geodesic angle between
/// the rotations in degrees (after normalising the reproduction: a Euclidean reproduction is not
/// unit) with its mean and max over samples and parts, and the largest | |q| - 1 | of the
/// reproduction.
struct PoseError {
  std::string name;
  double full = 0.0;  ///< eq. 17 over all of y: the paper's error, quaternions as four numbers
  double position = 0.0;
  double angle_mean_deg = 0.0, angle_max_deg = 0.0;
  double norm_deviation = 0.0;
  std::vector<double> angle_deg;  ///< per sample (the first quaternion part)
};
PoseError pose_error(const Space& space, const Eigen::Ref<const Eigen::MatrixXd>& reproduced,
                     const Eigen::Ref<const Eigen::MatrixXd>& demonstrated);
/// Reproduces every demonstration with its own frames and times and measures pose_error.
std::vector<PoseError> evaluate_riemannian(const ManifoldModel& model,
                                           const std::vector<Demonstration>& demos, int smooth = 1);
/// The same for a set validated already: only its D and P are checked against the model's.
std::vector<PoseError> evaluate_riemannian(const ManifoldModel& model,
                                           const ValidatedDemonstrations& demos, int smooth = 1);
/// The same for a Euclidean model, measured with the demonstrations' declared space.
std::vector<PoseError> evaluate_pose(const Model& model, const std::vector<Demonstration>& demos,
                                     int smooth = 1);
/// evaluate_riemannian under the name of the Euclidean one, for code written over both geometries.
inline std::vector<PoseError> evaluate_pose(const ManifoldModel& model,
                                            const std::vector<Demonstration>& demos,
                                            int smooth = 1) {
  return evaluate_riemannian(model, demos, smooth);
}
inline std::vector<PoseError> evaluate_pose(const ManifoldModel& model,
                                            const ValidatedDemonstrations& demos, int smooth = 1) {
  return evaluate_riemannian(model, demos, smooth);
}

/// Fits a Riemannian skill (skill format version 3, "geometry": "riemannian"): the model, the
/// memory of the demonstrations (names, times, frames, sample count, and the statistics pieces of
/// the "stats" technique on the manifold: per run of samples and frame its count, Karcher mean and
/// tangent covariance) and a "fit" history entry recording the geometry.
RiemannianSkill fit_riemannian_skill(const std::vector<Demonstration>& demos,
                                     const FitOptions& options);
/// The same on a set validated already (fit_riemannian's overload: not checked again).
RiemannianSkill fit_riemannian_skill(const ValidatedDemonstrations& demos,
                                     const FitOptions& options);
void validate_skill(const RiemannianSkill& skill, const std::string& where);

// The incremental techniques on the manifold are the registry's (techniques.hpp): each declares
// the geometries it supports, and add(RiemannianSkill, ...) runs the ones that do.

}  // namespace tpgmm
