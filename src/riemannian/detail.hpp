#pragma once
// Internal pieces of the Riemannian TP-GMM shared by its fit, reproduction and incremental
// techniques.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tpgmm/riemannian.hpp"

namespace tpgmm::riemannian_detail {

/// Every sample of the demonstrations seen from every frame: X[j] is (1+D) × N, one local state
/// [t; frame_j^-1(y)] per column (contiguous, so the maps take it without a copy); t the stacked
/// times.
struct ManifoldLocalData {
  Eigen::Index P = 0, N = 0;
  std::vector<Eigen::MatrixXd> X;
  Eigen::VectorXd t;
};
ManifoldLocalData to_local(const manifold::StateSpace& S, const std::vector<Demonstration>& demos);

/// Log_mu(j,i)(X_j[n]) for every frame, component and sample: logs[j K + i] is (1+d) × N.
void tangent_logs(const manifold::StateSpace& S, const ManifoldLocalData& data,
                  const ManifoldModel& model, std::vector<Eigen::MatrixXd>& logs);

/// E-step (eq. 15 on the manifold): h (N × K) ∝ pi_i prod_j N(Log_mu(j,i)(X_j[n]) | 0, Sigma(j,i)),
/// returns the mean log-likelihood per sample. From the logs of tangent_logs at model's means.
/// `extra` (N × K), when given, is added to each log-density before normalising (the "stats"
/// technique's trace terms); `weight` (N), when given, weights the returned mean.
double responsibilities(const manifold::StateSpace& S, const ManifoldLocalData& data,
                        const ManifoldModel& model, const std::vector<Eigen::MatrixXd>& logs,
                        Eigen::MatrixXd& h, const Eigen::MatrixXd* extra = nullptr,
                        const Eigen::VectorXd* weight = nullptr);
/// The same, computing the logs.
double responsibilities(const manifold::StateSpace& S, const ManifoldLocalData& data,
                        const ManifoldModel& model, Eigen::MatrixXd& h);

/// sum_n w_n u_n u_n^T over the columns u_n of U (not normalised), exactly symmetric.
Eigen::MatrixXd weighted_scatter(const Eigen::MatrixXd& U, const Eigen::VectorXd& w);

/// Weighted tangent scatter about m of the columns of X: sum_n w_n Log_m(x_n) Log_m(x_n)^T (not
/// normalised).
Eigen::MatrixXd tangent_scatter(const manifold::StateSpace& S, const Eigen::MatrixXd& X,
                                const Eigen::VectorXd& w, const Eigen::VectorXd& m);

/// Weighted units for EM on stored statistics (the "stats" technique on the manifold): unit n of a
/// ManifoldLocalData has weight w[n] (a count of samples); the first `pieces` units are pieces
/// with, per frame j, a covariance cov[j][b] in the tangent space at their mean X_j[b]; the others
/// are plain samples (no covariance).
struct WeightedUnits {
  Eigen::VectorXd w;
  Eigen::Index pieces = 0;
  std::vector<std::vector<Eigen::MatrixXd>> cov;  ///< P × pieces
};

/// T C T^T with T the parallel transport from T_from to T_to: a tangent covariance at `from`
/// carried to `to` (the identity on Euclidean parts).
Eigen::MatrixXd transported(const manifold::StateSpace& S,
                            const Eigen::Ref<const Eigen::VectorXd>& from,
                            const Eigen::Ref<const Eigen::VectorXd>& to, const Eigen::MatrixXd& C);

/// A first estimate of a weighted mean to start Gauss-Newton from: the weighted average of the
/// ambient rows with each quaternion aligned to the heaviest sample's hemisphere, normalised.
Eigen::VectorXd chordal_mean(const manifold::StateSpace& S, const Eigen::MatrixXd& X,
                             const Eigen::VectorXd& w);

/// Time-based initialisation on the manifold: the Euclidean one's bins (init_time_based), per bin
/// and frame the Karcher mean and the tangent covariance / (n - 1) + reg I, priors by bin count.
/// With `units`, over weighted units: n = the bin's total weight (frequency weights), the Karcher
/// mean weighted, and the pieces' covariances transported to it added to the scatter; with unit
/// weights and no pieces this is the unweighted one exactly.
ManifoldModel init_time_based(const manifold::StateSpace& S, const ManifoldLocalData& data,
                              Eigen::Index K, const InitOptions& options,
                              const WeightedUnits* units = nullptr);

/// The "stats" pieces of demonstrations on the manifold (skill memory.stats): per demonstration
/// kStatPieces runs of consecutive samples (fewer if it has fewer than 2 kStatPieces samples), per
/// run and frame the count, the Karcher mean of the local states and their tangent covariance
/// about it (normalised by the count).
std::vector<StatPiece> summarise(const manifold::StateSpace& S, const Demonstration& demo);
/// The memory of demonstrations for a riemannian skill: names, times, frames, sample count and the
/// pieces of summarise.
Memory remember(const Space& space, const std::vector<Demonstration>& demos);
/// Checks a riemannian skill's memory.stats against its model: P means of 1 + D entries with
/// quaternion parts of unit norm (1e-6), P covariances (1+d) × (1+d), finite, symmetric (relative
/// 1e-9), count >= 1. One-line InvalidInput starting with `where`.
void check_stat_pieces(const ManifoldModel& model, const std::vector<StatPiece>& pieces,
                       const std::string& where);

/// The demonstrations' space, or R^D when undeclared; validates them (validate_demonstrations:
/// one declared space) and checks that the undeclared ones' quaternions have unit norm in it.
Space space_of(const std::vector<Demonstration>& demos);
/// The same for a validated set: only the undeclared members' quaternions are checked (the one
/// check of the manifold that validate_demonstrations does not make).
Space space_of(const ValidatedDemonstrations& demos);

/// fit_riemannian and fit_riemannian_skill of a validated set whose space the caller has already
/// taken from space_of: -k auto's candidates share one check of the set, not one per K.
ManifoldFitResult fit_in_space(const ValidatedDemonstrations& demos, const Space& space,
                               const FitOptions& options);
RiemannianSkill fit_skill_in_space(const ValidatedDemonstrations& demos, const Space& space,
                                   const FitOptions& options);

}  // namespace tpgmm::riemannian_detail
