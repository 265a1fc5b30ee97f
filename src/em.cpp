// Tensor EM (paper §3; pbdlib-matlab EM_tensorGMM), in the log domain.

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "em_loop.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"

namespace tpgmm {

namespace {

// Samples per block of the E-step: a block of every column fits in the L1/L2 caches.
constexpr Eigen::Index kBlock = 1024;

// Buffers reused across iterations so the loop does not allocate. Samples run down the rows:
// every pass over the N samples works on contiguous, vectorisable columns.
struct Workspace {
  Eigen::MatrixXd logp;  // N × K: log pi_i + sum_j log N(X_j[n] | mu(j,i), sigma(j,i))
  Eigen::MatrixXd I;     // (1+D) × (1+D) identity
  std::vector<Eigen::MatrixXd> Linv;  // P·K: L^{-1} of each component in each frame
  std::vector<Eigen::VectorXd> c;     // P·K: L^{-1} mu, the whitened means
  Eigen::VectorXd offset;             // P·K: log det L + (1+D)/2 log 2 pi
  Eigen::VectorXd z;                  // kBlock: one whitened coordinate of a block of samples
  Eigen::VectorXd colmax;             // N
  Eigen::VectorXd colsum;             // N
  Eigen::VectorXd g;                  // N, normalised responsibilities of one component
  Eigen::MatrixXd diff;  // kBlock × (1+D), a block of samples about one component's mean
  Workspace(Eigen::Index K, Eigen::Index P, Eigen::Index var, Eigen::Index N)
      : logp(N, K),
        I(Eigen::MatrixXd::Identity(var, var)),
        Linv(static_cast<std::size_t>(K * P), Eigen::MatrixXd(var, var)),
        c(static_cast<std::size_t>(K * P), Eigen::VectorXd(var)),
        offset(K * P),
        z(kBlock),
        colmax(N),
        colsum(N),
        g(N),
        diff(kBlock, var) {}
};

// E-step: h (N × K) responsibilities by log-sum-exp; returns the mean log-likelihood per sample.
double e_step(const LocalData& data, const Model& model, Workspace& ws, Eigen::MatrixXd& h,
              Eigen::VectorXd* per_sample = nullptr) {
  const Eigen::Index K = model.components();
  const Eigen::Index var = data.D + 1;
  const double log_2pi = std::log(2.0 * std::numbers::pi);
  // One Cholesky factor per component and frame per iteration: L^{-1}, L^{-1} mu and log det.
  for (Eigen::Index j = 0; j < data.P; ++j) {
    for (Eigen::Index i = 0; i < K; ++i) {
      const Eigen::LLT<Eigen::MatrixXd> llt(model.sigma(j, i));
      if (llt.info() != Eigen::Success) {
        throw NumericalError("EM: covariance of component " + std::to_string(i + 1) + " in frame " +
                             std::to_string(j + 1) + " is not positive definite (increase reg)");
      }
      const auto q = static_cast<std::size_t>(j * K + i);
      ws.Linv[q] = llt.matrixL().solve(ws.I);
      ws.c[q].noalias() = ws.Linv[q] * model.mu(j, i);
      ws.offset[static_cast<Eigen::Index>(q)] =
          llt.matrixLLT().diagonal().array().log().sum() + 0.5 * static_cast<double>(var) * log_2pi;
    }
  }
  // The Mahalanobis terms ||L^{-1}(x - mu)||^2 in vectorised passes over contiguous columns,
  // a block of samples at a time so that the block stays in cache across components and frames.
  for (Eigen::Index n0 = 0; n0 < data.N; n0 += kBlock) {
    const Eigen::Index B = std::min(kBlock, data.N - n0);
    auto z = ws.z.head(B).array();
    for (Eigen::Index i = 0; i < K; ++i) {
      auto lp = ws.logp.col(i).segment(n0, B).array();
      lp = std::log(model.priors()[i]);
      for (Eigen::Index j = 0; j < data.P; ++j) {
        const auto& X = data.X[static_cast<std::size_t>(j)];
        const auto q = static_cast<std::size_t>(j * K + i);
        const Eigen::MatrixXd& Linv = ws.Linv[q];
        lp -= ws.offset[static_cast<Eigen::Index>(q)];
        for (Eigen::Index r = 0; r < var; ++r) {
          z = Linv(r, 0) * X.col(0).segment(n0, B).array() - ws.c[q][r];
          for (Eigen::Index c = 1; c <= r; ++c) z += Linv(r, c) * X.col(c).segment(n0, B).array();
          lp -= 0.5 * z.square();
        }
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
  if (per_sample != nullptr) *per_sample = ws.colmax.array() + ws.colsum.array().log();
  return (ws.colmax.array() + ws.colsum.array().log()).sum() / static_cast<double>(data.N);
}

// M-step: priors, per-frame weighted means and covariances, + reg·I.
void m_step(const LocalData& data, const Eigen::MatrixXd& h, double reg, Workspace& ws,
            Model& model) {
  const Eigen::Index K = model.components();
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
      Eigen::MatrixXd& sigma = model.sigma(j, i);
      detail::weighted_scatter(X, ws.g, mu, ws.diff, sigma);
      sigma.diagonal().array() += reg;
    }
  }
}

}  // namespace

void detail::weighted_scatter(const Eigen::MatrixXd& X, const Eigen::VectorXd& g,
                              const Eigen::VectorXd& mu, Eigen::MatrixXd& diff_block,
                              Eigen::MatrixXd& sigma) {
  const Eigen::Index N = X.rows(), var = X.cols();
  if (diff_block.rows() != kBlock || diff_block.cols() != var) diff_block.resize(kBlock, var);
  // The upper triangle accumulated one block of samples at a time (the centred block stays in
  // cache), then mirrored.
  sigma.setZero(var, var);
  for (Eigen::Index n0 = 0; n0 < N; n0 += kBlock) {
    const Eigen::Index B = std::min(kBlock, N - n0);
    auto diff = diff_block.topRows(B);
    diff.noalias() = X.middleRows(n0, B).rowwise() - mu.transpose();
    const auto w = g.segment(n0, B).array();
    for (Eigen::Index a = 0; a < var; ++a) {
      for (Eigen::Index b = a; b < var; ++b) {
        sigma(a, b) += (diff.col(a).array() * diff.col(b).array() * w).sum();
      }
    }
  }
  for (Eigen::Index a = 0; a < var; ++a) {
    for (Eigen::Index b = a + 1; b < var; ++b) sigma(b, a) = sigma(a, b);
  }
}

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
  Workspace ws(model.components(), data.P, data.D + 1, data.N);
  h.resize(data.N, model.components());
  return e_step(data, model, ws, h);
}

double detail::responsibilities(const LocalData& data, const Model& model, Eigen::MatrixXd& h,
                                Eigen::VectorXd& per_sample) {
  if (model.frames() != data.P || model.dim() != data.D) {
    throw InvalidInput("log-likelihood: the model does not match the data's frames and dim");
  }
  Workspace ws(model.components(), data.P, data.D + 1, data.N);
  h.resize(data.N, model.components());
  return e_step(data, model, ws, h, &per_sample);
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
  Workspace ws(initial.components(), data.P, data.D + 1, data.N);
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
