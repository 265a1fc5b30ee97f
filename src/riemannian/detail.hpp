#pragma once
// Internal pieces of the Riemannian TP-GMM shared by its fit, reproduction and incremental
// techniques.

#include <Eigen/Core>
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
double responsibilities(const manifold::StateSpace& S, const ManifoldLocalData& data,
                        const ManifoldModel& model, const std::vector<Eigen::MatrixXd>& logs,
                        Eigen::MatrixXd& h);
/// The same, computing the logs.
double responsibilities(const manifold::StateSpace& S, const ManifoldLocalData& data,
                        const ManifoldModel& model, Eigen::MatrixXd& h);

/// sum_n w_n u_n u_n^T over the columns u_n of U (not normalised), exactly symmetric.
Eigen::MatrixXd weighted_scatter(const Eigen::MatrixXd& U, const Eigen::VectorXd& w);

/// Weighted tangent scatter about m of the columns of X: sum_n w_n Log_m(x_n) Log_m(x_n)^T (not
/// normalised).
Eigen::MatrixXd tangent_scatter(const manifold::StateSpace& S, const Eigen::MatrixXd& X,
                                const Eigen::VectorXd& w, const Eigen::VectorXd& m);

/// Time-based initialisation on the manifold: the Euclidean one's bins (init_time_based), per bin
/// and frame the Karcher mean and the tangent covariance / (n - 1) + reg I, priors by bin count.
ManifoldModel init_time_based(const manifold::StateSpace& S, const ManifoldLocalData& data,
                              Eigen::Index K, const InitOptions& options);

/// The demonstrations' space, or R^D when undeclared; checks that all share it.
Space space_of(const std::vector<Demonstration>& demos);

}  // namespace tpgmm::riemannian_detail
