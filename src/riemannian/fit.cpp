// The Riemannian fit: local data on the manifold, time-based initialisation and the tensor EM with
// Gauss-Newton means and tangent-space covariances.

#include <Eigen/Cholesky>
#include <cmath>
#include <map>
#include <numbers>

#include "../em_loop.hpp"
#include "../vector_exp.hpp"
#include "detail.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {
namespace riemannian_detail {

Space space_of(const std::vector<Demonstration>& demos) {
  validate_demonstrations(demos);  // one declared space, its quaternions of unit norm
  for (const auto& d : demos) {
    if (!d.space.declared()) continue;
    // Demonstrations that declare nothing take the declared space: their quaternions too must be
    // of unit norm.
    for (const auto& u : demos)
      if (!u.space.declared()) check_unit_quaternions(d.space, u.y, "demo '" + u.name + "'");
    return d.space;
  }
  return Space{}.or_euclidean(demos.front().dim());
}

ManifoldLocalData to_local(const manifold::StateSpace& S, const std::vector<Demonstration>& demos) {
  ManifoldLocalData data;
  data.P = demos.front().frame_count();
  for (const auto& d : demos) data.N += d.samples();
  data.t.resize(data.N);
  data.X.assign(static_cast<std::size_t>(data.P), Eigen::MatrixXd(S.ambient(), data.N));
  Eigen::Index row = 0;
  Eigen::VectorXd z(S.ambient());
  for (const auto& d : demos) {
    for (Eigen::Index j = 0; j < data.P; ++j) {
      const FrameTrack& track = d.frames[static_cast<std::size_t>(j)];
      const std::string where = "demo '" + d.name + "', frame " + std::to_string(j + 1);
      ManifoldFrame constant;
      if (track.is_constant()) constant = manifold_frame(S, track.at(0), where);
      for (Eigen::Index n = 0; n < d.samples(); ++n) {
        const ManifoldFrame f =
            track.is_constant() ? constant : manifold_frame(S, track.at(n), where);
        z[0] = d.t[n];
        z.tail(S.ambient() - 1) = d.y.row(n).transpose();
        data.X[static_cast<std::size_t>(j)].col(row + n) = to_local(S, f, z);
      }
    }
    data.t.segment(row, d.samples()) = d.t;
    row += d.samples();
  }
  return data;
}

void tangent_logs(const manifold::StateSpace& S, const ManifoldLocalData& data,
                  const ManifoldModel& model, std::vector<Eigen::MatrixXd>& logs) {
  const Eigen::Index K = model.components();
  logs.resize(static_cast<std::size_t>(data.P * K));
  for (Eigen::Index j = 0; j < data.P; ++j) {
    for (Eigen::Index i = 0; i < K; ++i) {
      auto& U = logs[static_cast<std::size_t>(j * K + i)];
      U.resize(S.tangent(), data.N);
      S.log_columns(model.mu(j, i), data.X[static_cast<std::size_t>(j)], U);
    }
  }
}

double responsibilities(const manifold::StateSpace& S, const ManifoldLocalData& data,
                        const ManifoldModel& model, const std::vector<Eigen::MatrixXd>& logs,
                        Eigen::MatrixXd& h, const Eigen::MatrixXd* extra,
                        const Eigen::VectorXd* weight) {
  const Eigen::Index K = model.components(), N = data.N, d = S.tangent();
  h.resize(N, K);
  const double log2pi = std::log(2.0 * std::numbers::pi);
  Eigen::LLT<Eigen::MatrixXd> llt(d);
  Eigen::MatrixXd Linv(d, d), Z(d, N);
  for (Eigen::Index i = 0; i < K; ++i) {
    h.col(i).setConstant(std::log(model.priors()[i]));
    for (Eigen::Index j = 0; j < data.P; ++j) {
      llt.compute(model.sigma(j, i));
      if (llt.info() != Eigen::Success)
        throw NumericalError("riemannian EM: a covariance is not positive definite");
      // ||L^-1 u||^2 of every sample at once: one product with L^-1 (the Euclidean EM's
      // whitening), then the columns' squared norms.
      Linv.setIdentity();
      llt.matrixL().solveInPlace(Linv);
      const double logdet = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
      Z.noalias() = Linv * logs[static_cast<std::size_t>(j * K + i)];
      h.col(i).array() -= 0.5 * (Z.colwise().squaredNorm().transpose().array() +
                                 (logdet + static_cast<double>(d) * log2pi));
    }
    if (extra != nullptr) h.col(i) += extra->col(i);
  }
  // Log-sum-exp over the components of each sample (eq. 15), by columns with the Euclidean EM's
  // vectorised exp.
  const Eigen::VectorXd mx = h.rowwise().maxCoeff();
  Eigen::ArrayXd sum = Eigen::ArrayXd::Zero(N);
  for (Eigen::Index i = 0; i < K; ++i) {
    detail::exp_shifted(h.col(i).data(), mx.data(), N);
    sum += h.col(i).array();
  }
  const double total = weight != nullptr
                           ? (weight->array() * (mx.array() + sum.log())).sum() / weight->sum()
                           : (mx.array() + sum.log()).sum() / static_cast<double>(N);
  sum = sum.inverse();
  for (Eigen::Index i = 0; i < K; ++i) h.col(i).array() *= sum;
  return total;
}

double responsibilities(const manifold::StateSpace& S, const ManifoldLocalData& data,
                        const ManifoldModel& model, Eigen::MatrixXd& h) {
  std::vector<Eigen::MatrixXd> logs;
  tangent_logs(S, data, model, logs);
  return responsibilities(S, data, model, logs, h);
}

Eigen::MatrixXd weighted_scatter(const Eigen::MatrixXd& U, const Eigen::VectorXd& w) {
  Eigen::MatrixXd out = U * w.asDiagonal() * U.transpose();
  return 0.5 * (out + out.transpose());
}

Eigen::MatrixXd tangent_scatter(const manifold::StateSpace& S, const Eigen::MatrixXd& X,
                                const Eigen::VectorXd& w, const Eigen::VectorXd& m) {
  Eigen::MatrixXd U(S.tangent(), X.cols());
  S.log_columns(m, X, U);
  return weighted_scatter(U, w);
}

Eigen::MatrixXd transported(const manifold::StateSpace& S,
                            const Eigen::Ref<const Eigen::VectorXd>& from,
                            const Eigen::Ref<const Eigen::VectorXd>& to, const Eigen::MatrixXd& C) {
  if (S.quaternion_parts().empty()) return C;
  const Eigen::MatrixXd T = S.transport(from, to);
  Eigen::MatrixXd out = T * C * T.transpose();
  return 0.5 * (out + out.transpose());
}

Eigen::VectorXd chordal_mean(const manifold::StateSpace& S, const Eigen::MatrixXd& X,
                             const Eigen::VectorXd& w) {
  Eigen::Index ref = 0;
  w.maxCoeff(&ref);
  Eigen::VectorXd m = Eigen::VectorXd::Zero(S.ambient());
  for (Eigen::Index n = 0; n < X.cols(); ++n) {
    Eigen::VectorXd x = X.col(n);
    for (const auto& q : S.quaternion_parts()) {
      if (x.segment<4>(q.ambient).dot(X.col(ref).segment<4>(q.ambient)) < 0)
        x.segment<4>(q.ambient) *= -1.0;
    }
    m += w[n] * x;
  }
  m /= w.sum();
  for (const auto& q : S.quaternion_parts()) {
    const double nq = m.segment<4>(q.ambient).norm();
    if (nq > 1e-6)
      m.segment<4>(q.ambient) /= nq;
    else
      m.segment<4>(q.ambient) = X.col(ref).segment<4>(q.ambient);
  }
  return m;
}

}  // namespace riemannian_detail

using namespace riemannian_detail;

ManifoldModel riemannian_detail::init_time_based(const manifold::StateSpace& S,
                                                 const ManifoldLocalData& data, Eigen::Index K,
                                                 const InitOptions& options,
                                                 const WeightedUnits* units) {
  if (K > data.N) {
    throw InvalidInput("K = " + std::to_string(K) + " is larger than the number of samples (" +
                       std::to_string(data.N) + ")");
  }
  const auto bins = time_bins(data.t, K, options.close_last_bin);
  ManifoldModel model(S.space(), K, data.P);
  double binned = 0.0;
  const Eigen::MatrixXd reg = options.reg * Eigen::MatrixXd::Identity(S.tangent(), S.tangent());
  for (Eigen::Index i = 0; i < K; ++i) {
    const auto& b = bins[static_cast<std::size_t>(i)];
    Eigen::VectorXd w = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(b.size()));
    if (units != nullptr)
      for (std::size_t c = 0; c < b.size(); ++c) w[static_cast<Eigen::Index>(c)] = units->w[b[c]];
    // Frequency weights: the bin's total weight is its sample count (b.size() without units).
    const double n = units != nullptr ? w.sum() : static_cast<double>(b.size());
    for (Eigen::Index j = 0; j < data.P; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      Eigen::MatrixXd sub(S.ambient(), static_cast<Eigen::Index>(b.size()));
      for (std::size_t c = 0; c < b.size(); ++c)
        sub.col(static_cast<Eigen::Index>(c)) = data.X[jj].col(b[c]);
      Eigen::VectorXd m = chordal_mean(S, sub, w);
      manifold::karcher_mean(S, sub, w, m);
      model.mu(j, i) = m;
      Eigen::MatrixXd scatter = tangent_scatter(S, sub, w, m);
      if (units != nullptr) {
        for (std::size_t c = 0; c < b.size(); ++c) {
          if (b[c] >= units->pieces) continue;
          scatter += w[static_cast<Eigen::Index>(c)] *
                     transported(S, sub.col(static_cast<Eigen::Index>(c)), m,
                                 units->cov[jj][static_cast<std::size_t>(b[c])]);
        }
      }
      model.sigma(j, i) = scatter / (n - 1.0) + reg;
    }
    model.priors()[i] = n;
    binned += n;
  }
  model.priors() /= binned;
  return model;
}

double mean_log_likelihood_riemannian(const ManifoldModel& model,
                                      const std::vector<Demonstration>& demos) {
  model.validate("model");
  const Space space = space_of(demos);
  if (space != model.space())
    throw InvalidInput("mean log-likelihood: the demonstrations' space is not the model's");
  if (demos.front().dim() != model.dim() || demos.front().frame_count() != model.frames())
    throw InvalidInput(
        "mean log-likelihood: the demonstrations' dim or frame count is not the "
        "model's");
  const manifold::StateSpace S(model.space());
  const ManifoldLocalData data = riemannian_detail::to_local(S, demos);
  Eigen::MatrixXd h;
  return responsibilities(S, data, model, h);
}

ManifoldFitResult fit_riemannian(const std::vector<Demonstration>& demos,
                                 const FitOptions& options) {
  options.validate();
  if (options.threads != 1)
    throw InvalidInput("geometry riemannian: threads must be 1 (its EM is single-threaded)");
  if (options.init.method != InitMethod::TimeBased)
    throw InvalidInput("geometry riemannian: only the time-based initialisation is available");
  const Space space = space_of(demos);
  const manifold::StateSpace S(space);
  const ManifoldLocalData data = riemannian_detail::to_local(S, demos);
  ManifoldModel model = init_time_based(S, data, options.K, options.init);

  const Eigen::Index K = model.components();
  const Eigen::MatrixXd reg = options.reg * Eigen::MatrixXd::Identity(S.tangent(), S.tangent());
  Eigen::MatrixXd h;
  // Log_mu(j,i)(X_j[n]) at the current means. One set serves three uses: the covariance about
  // the new mean (M-step), the next E-step at that same mean, and the next M-step's first
  // Gauss-Newton step, which starts from it.
  std::vector<Eigen::MatrixXd> logs;
  tangent_logs(S, data, model, logs);
  FitReport rep = detail::iterate(options, [&] {
    const double ll = responsibilities(S, data, model, logs, h);
    for (Eigen::Index i = 0; i < K; ++i) {
      const Eigen::VectorXd w = h.col(i);
      const double Ni = w.sum();
      model.priors()[i] = Ni / static_cast<double>(data.N);
      for (Eigen::Index j = 0; j < data.P; ++j) {
        const auto& X = data.X[static_cast<std::size_t>(j)];
        auto& U = logs[static_cast<std::size_t>(j * K + i)];
        // M-step on the manifold: the weighted Karcher mean by Gauss-Newton from the previous
        // mean, then the weighted covariance of the logs about it.
        manifold::karcher_mean(S, X, w, model.mu(j, i), &U);
        S.log_columns(model.mu(j, i), X, U);
        model.sigma(j, i) = weighted_scatter(U, w) / Ni + reg;
      }
    }
    model.priors() /= model.priors().sum();
    return ll;
  });
  if (options.final_loglik) {
    rep.loglik = responsibilities(S, data, model, logs, h);
    rep.loglik_of = LogLikOf::ReturnedModel;
  } else {
    rep.loglik = rep.loglik_trace.back();
    rep.loglik_of = LogLikOf::LastStepStart;
  }
  rep.message += " (riemannian)";
  model.validate("riemannian fit result");
  return {std::move(model), std::move(rep)};
}

}  // namespace tpgmm
