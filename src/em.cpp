// Tensor EM (paper §3; pbdlib-matlab EM_tensorGMM), in the log domain.

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <numbers>

#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"

namespace tpgmm {

namespace {

// Buffers reused across iterations so the loop does not allocate.
struct Workspace {
  Eigen::MatrixXd logp;      // K × N: log pi_i + sum_j log N(X_j[n] | mu(j,i), sigma(j,i))
  Eigen::MatrixXd diff;      // (1+D) × N
  Eigen::RowVectorXd colmax, colsum;
  Eigen::RowVectorXd g;      // N, normalised responsibilities of one component
  Workspace(Eigen::Index K, Eigen::Index var, Eigen::Index N)
      : logp(K, N), diff(var, N), colmax(N), colsum(N), g(N) {}
};

// E-step: h (K × N) responsibilities by log-sum-exp; returns the mean log-likelihood per sample.
double e_step(const LocalData& data, const Model& model, Workspace& ws, Eigen::MatrixXd& h) {
  const Eigen::Index K = model.components();
  const Eigen::Index var = data.D + 1;
  const double log_2pi = std::log(2.0 * std::numbers::pi);
  for (Eigen::Index i = 0; i < K; ++i) {
    auto row = ws.logp.row(i);
    row.setConstant(std::log(model.priors()[i]));
    for (Eigen::Index j = 0; j < data.P; ++j) {
      // One Cholesky factor per component and frame per iteration, applied to all N samples.
      const Eigen::LLT<Eigen::MatrixXd> llt(model.sigma(j, i));
      if (llt.info() != Eigen::Success) {
        throw NumericalError("EM: covariance of component " + std::to_string(i + 1) +
                             " in frame " + std::to_string(j + 1) +
                             " is not positive definite (increase reg)");
      }
      const double half_logdet = llt.matrixLLT().diagonal().array().log().sum();
      ws.diff.noalias() = data.X[static_cast<std::size_t>(j)].colwise() - model.mu(j, i);
      llt.matrixL().solveInPlace(ws.diff);
      row.array() -= 0.5 * ws.diff.colwise().squaredNorm().array() +
                     (half_logdet + 0.5 * static_cast<double>(var) * log_2pi);
    }
  }
  ws.colmax = ws.logp.colwise().maxCoeff();
  if (!ws.colmax.allFinite()) {
    throw NumericalError("EM: a sample has zero likelihood under every component");
  }
  h = (ws.logp.rowwise() - ws.colmax).array().exp();
  ws.colsum = h.colwise().sum();
  h.array().rowwise() /= ws.colsum.array();
  return (ws.colmax.array() + ws.colsum.array().log()).sum() / static_cast<double>(data.N);
}

// M-step: priors, per-frame weighted means and covariances, + reg·I.
void m_step(const LocalData& data, const Eigen::MatrixXd& h, double reg, Workspace& ws,
            Model& model) {
  const Eigen::Index K = model.components();
  const double N = static_cast<double>(data.N);
  for (Eigen::Index i = 0; i < K; ++i) {
    const double w = h.row(i).sum();
    if (!(w > 0.0)) {
      throw NumericalError("EM: component " + std::to_string(i + 1) +
                           " has no responsibility left (use fewer components)");
    }
    model.priors()[i] = w / N;
    ws.g = h.row(i) / w;
    for (Eigen::Index j = 0; j < data.P; ++j) {
      const auto& X = data.X[static_cast<std::size_t>(j)];
      Eigen::VectorXd& mu = model.mu(j, i);
      mu.noalias() = X * ws.g.transpose();
      ws.diff.noalias() = X.colwise() - mu;
      Eigen::MatrixXd& sigma = model.sigma(j, i);
      sigma.noalias() = (ws.diff.array().rowwise() * ws.g.array()).matrix() * ws.diff.transpose();
      // Exactly symmetric (the product above is symmetric only up to rounding).
      sigma = 0.5 * (sigma + sigma.transpose()).eval();
      sigma.diagonal().array() += reg;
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
  Workspace ws(model.components(), data.D + 1, data.N);
  h.resize(model.components(), data.N);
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
  FitReport& rep = result.report;
  rep.reg = options.reg;
  Workspace ws(initial.components(), data.D + 1, data.N);
  Eigen::MatrixXd h(initial.components(), data.N);
  bool stopped = false;
  int n = 0;
  for (n = 1; n <= options.max_iter; ++n) {
    const double ll = e_step(data, result.model, ws, h);
    m_step(data, h, options.reg, ws, result.model);
    rep.loglik_trace.push_back(ll);
    // The reference's rule, with its 1-based step count n.
    if (n > options.min_iter) {
      const double gain = ll - rep.loglik_trace[rep.loglik_trace.size() - 2];
      if (gain < options.tol) {
        rep.stop = gain < 0.0 ? StopReason::LogLikDecreased : StopReason::Converged;
        stopped = true;
        break;
      }
      if (n == options.max_iter - 1) {
        rep.stop = StopReason::MaxIterations;
        stopped = true;
        break;
      }
    }
  }
  rep.iterations = stopped ? n : options.max_iter;
  if (!stopped) rep.stop = StopReason::MaxIterations;
  rep.converged = rep.stop != StopReason::MaxIterations;
  rep.loglik = e_step(data, result.model, ws, h);
  rep.message = std::string(to_string(rep.stop)) + " after " + std::to_string(rep.iterations) +
                " iterations";
  return result;
}

}  // namespace tpgmm
