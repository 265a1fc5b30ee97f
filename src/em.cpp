// Tensor EM (paper §3; pbdlib-matlab EM_tensorGMM), in the log domain.

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <numbers>

#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"
#include "em_loop.hpp"

namespace tpgmm {

namespace {

// Buffers reused across iterations so the loop does not allocate. Samples run down the rows:
// every pass over the N samples works on contiguous, vectorisable columns.
struct Workspace {
  Eigen::MatrixXd logp;    // N × K: log pi_i + sum_j log N(X_j[n] | mu(j,i), sigma(j,i))
  Eigen::MatrixXd I, Linv;  // (1+D) × (1+D): identity, L^{-1} of one component
  Eigen::VectorXd c;        // 1+D: L^{-1} mu, the whitened mean
  Eigen::VectorXd z;        // N: one whitened coordinate of every sample
  Eigen::VectorXd colmax;  // N
  Eigen::VectorXd colsum;  // N
  Eigen::VectorXd g;       // N, normalised responsibilities of one component
  Eigen::MatrixXd diff;    // N × (1+D), samples about one component's mean
  Workspace(Eigen::Index K, Eigen::Index var, Eigen::Index N)
      : logp(N, K), I(Eigen::MatrixXd::Identity(var, var)), Linv(var, var), c(var), z(N),
        colmax(N), colsum(N), g(N), diff(N, var) {}
};

// E-step: h (N × K) responsibilities by log-sum-exp; returns the mean log-likelihood per sample.
double e_step(const LocalData& data, const Model& model, Workspace& ws, Eigen::MatrixXd& h) {
  const Eigen::Index K = model.components();
  const Eigen::Index var = data.D + 1;
  const double log_2pi = std::log(2.0 * std::numbers::pi);
  for (Eigen::Index i = 0; i < K; ++i) ws.logp.col(i).setConstant(std::log(model.priors()[i]));
  for (Eigen::Index j = 0; j < data.P; ++j) {
    const auto& X = data.X[static_cast<std::size_t>(j)];
    for (Eigen::Index i = 0; i < K; ++i) {
      // One Cholesky factor per component and frame per iteration, then the Mahalanobis term
      // ||L^{-1}(x - mu)||^2 of all N samples in vectorised passes over contiguous columns.
      const Eigen::LLT<Eigen::MatrixXd> llt(model.sigma(j, i));
      if (llt.info() != Eigen::Success) {
        throw NumericalError("EM: covariance of component " + std::to_string(i + 1) +
                             " in frame " + std::to_string(j + 1) +
                             " is not positive definite (increase reg)");
      }
      const double half_logdet = llt.matrixLLT().diagonal().array().log().sum();
      ws.Linv = llt.matrixL().solve(ws.I);
      ws.c.noalias() = ws.Linv * model.mu(j, i);
      auto lp = ws.logp.col(i).array();
      lp -= half_logdet + 0.5 * static_cast<double>(var) * log_2pi;
      for (Eigen::Index r = 0; r < var; ++r) {
        auto z = ws.z.array();
        z = ws.Linv(r, 0) * X.col(0).array() - ws.c[r];
        for (Eigen::Index q = 1; q <= r; ++q) z += ws.Linv(r, q) * X.col(q).array();
        lp -= 0.5 * z.square();
      }
    }
  }
  // Log-sum-exp over the components of each sample.
  ws.colmax = ws.logp.col(0);
  for (Eigen::Index i = 1; i < K; ++i) ws.colmax = ws.colmax.cwiseMax(ws.logp.col(i));
  if (!ws.colmax.allFinite()) {
    throw NumericalError("EM: a sample has zero likelihood under every component");
  }
  ws.colsum.setZero();
  for (Eigen::Index i = 0; i < K; ++i) {
    h.col(i).array() = (ws.logp.col(i) - ws.colmax).array().exp();
    ws.colsum += h.col(i);
  }
  for (Eigen::Index i = 0; i < K; ++i) h.col(i).array() /= ws.colsum.array();
  return (ws.colmax.array() + ws.colsum.array().log()).sum() / static_cast<double>(data.N);
}

// M-step: priors, per-frame weighted means and covariances, + reg·I.
void m_step(const LocalData& data, const Eigen::MatrixXd& h, double reg, Workspace& ws,
            Model& model) {
  const Eigen::Index K = model.components();
  const Eigen::Index var = data.D + 1;
  const double N = static_cast<double>(data.N);
  for (Eigen::Index i = 0; i < K; ++i) {
    const double w = h.col(i).sum();
    if (!(w > 0.0)) {
      throw NumericalError("EM: component " + std::to_string(i + 1) +
                           " has no responsibility left (use fewer components)");
    }
    model.priors()[i] = w / N;
    ws.g = h.col(i) / w;
    for (Eigen::Index j = 0; j < data.P; ++j) {
      const auto& X = data.X[static_cast<std::size_t>(j)];
      Eigen::VectorXd& mu = model.mu(j, i);
      mu.noalias() = X.transpose() * ws.g;
      ws.diff.noalias() = X.rowwise() - mu.transpose();
      // Weighted scatter about the new mean, one vectorised pass per entry of the upper triangle.
      Eigen::MatrixXd& sigma = model.sigma(j, i);
      for (Eigen::Index a = 0; a < var; ++a) {
        for (Eigen::Index b = a; b < var; ++b) {
          const double s = (ws.diff.col(a).array() * ws.diff.col(b).array() * ws.g.array()).sum();
          sigma(a, b) = s;
          sigma(b, a) = s;
        }
        sigma(a, a) += reg;
      }
    }
  }
}

}  // namespace

const char* to_string(StopReason reason) {
  switch (reason) {
    case StopReason::Converged:
      return "converged";
    case StopReason::LogLikDecreased:
      return "loglik decreased";
    case StopReason::MaxIterations:
      return "max iterations";
  }
  return "unknown";
}

double responsibilities(const LocalData& data, const Model& model, Eigen::MatrixXd& h) {
  if (model.frames() != data.P || model.dim() != data.D) {
    throw InvalidInput("log-likelihood: the model has " + std::to_string(model.frames()) +
                       " frames and dim " + std::to_string(model.dim()) + ", the data " +
                       std::to_string(data.P) + " and " + std::to_string(data.D));
  }
  Workspace ws(model.components(), data.D + 1, data.N);
  h.resize(data.N, model.components());
  return e_step(data, model, ws, h);
}

double mean_log_likelihood(const LocalData& data, const Model& model) {
  Eigen::MatrixXd h;
  return responsibilities(data, model, h);
}

FitResult em(const LocalData& data, const Model& initial, const FitOptions& options) {
  options.validate();
  if (initial.frames() != data.P || initial.dim() != data.D) {
    throw InvalidInput("EM: the initial model has " + std::to_string(initial.frames()) +
                       " frames and dim " + std::to_string(initial.dim()) + ", the data " +
                       std::to_string(data.P) + " and " + std::to_string(data.D));
  }
  FitResult result{initial, {}};
  Workspace ws(initial.components(), data.D + 1, data.N);
  Eigen::MatrixXd h(data.N, initial.components());
  result.report = detail::iterate(options, [&] {
    const double ll = e_step(data, result.model, ws, h);
    m_step(data, h, options.reg, ws, result.model);
    return ll;
  });
  result.report.loglik = e_step(data, result.model, ws, h);
  return result;
}

}  // namespace tpgmm
