// The Riemannian fit: local data on the manifold, time-based initialisation and the tensor EM with
// Gauss-Newton means and tangent-space covariances.

#include <Eigen/Cholesky>
#include <cmath>
#include <map>
#include <numbers>
#include <type_traits>

#include "../em_loop.hpp"
#include "../vector_exp.hpp"
#include "detail.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {
namespace {

using detail::Vec2d;

// Fixed-size kernels of the E- and M-step products for tangent dimension D (the Eigen products
// of 7 x 7 by 7 x N were 45 % of the sleeve's fit, mostly packing): two samples per vector, lane
// 0 the even columns of U (D x N, column-major), lane 1 the odd ones.
template <int D>
inline void load_pair(const double* U, Eigen::Index n, Vec2d* u) {
  const double* a = U + D * n;
#pragma GCC unroll 16
  for (int c = 0; c < D; ++c) u[c] = Vec2d{a[c], a[c + D]};
}

// out[n] = ||L^-1 u_n||^2 with Linv = L^-1 lower triangular.
template <int D>
void whitened_norms(const Eigen::MatrixXd& Linv, const Eigen::MatrixXd& U, double* out) {
  double L[D][D];
  for (int r = 0; r < D; ++r)
    for (int c = 0; c <= r; ++c) L[r][c] = Linv(r, c);
  const Eigen::Index N = U.cols();
  Eigen::Index n = 0;
  Vec2d u[D];
  for (; n + 2 <= N; n += 2) {
    load_pair<D>(U.data(), n, u);
    Vec2d q = Vec2d{0.0, 0.0};
#pragma GCC unroll 16
    for (int r = 0; r < D; ++r) {
      Vec2d z = L[r][0] * u[0];
#pragma GCC unroll 16
      for (int c = 1; c <= r; ++c) z += L[r][c] * u[c];
      q += z * z;
    }
    out[n] = q[0];
    out[n + 1] = q[1];
  }
  for (; n < N; ++n) {
    const double* a = U.data() + D * n;
    double q = 0.0;
    for (int r = 0; r < D; ++r) {
      double z = L[r][0] * a[0];
      for (int c = 1; c <= r; ++c) z += L[r][c] * a[c];
      q += z * z;
    }
    out[n] = q;
  }
}

// sum_n w_n u_n u_n^T, exactly symmetric, over the samples with |w_n| >= kNegligibleWeight
// sum |w| (as karcher_mean's: the others change no entry beyond its rounding; an EM's
// responsibilities leave about 45 % of them). One sample at a time, each column c of the lower
// triangle as pairs of rows c + 2p, c + 2p + 1 in one vector (the last row alone when D - c is
// odd); every entry summed in sample order.
constexpr int pair_offset(int D, int c) {
  return c == 0 ? 0 : pair_offset(D, c - 1) + (D - c + 1) / 2;
}

template <int D>
Eigen::MatrixXd scatter(const Eigen::MatrixXd& U, const Eigen::VectorXd& w) {
  constexpr int E = pair_offset(D, D);
  Vec2d acc[E];
  double single[D];
  for (auto& a : acc) a = Vec2d{0.0, 0.0};
  for (auto& a : single) a = 0.0;
  const double cutoff = manifold::kNegligibleWeight * w.cwiseAbs().sum();
  for (Eigen::Index n = 0; n < U.cols(); ++n) {
    const double wn = w[n];
    if (std::abs(wn) < cutoff) continue;
    const double* u = U.data() + D * n;
#pragma GCC unroll 16
    for (int c = 0; c < D; ++c) {
      const double wu = wn * u[c];
      const Vec2d wu2 = Vec2d{wu, wu};
#pragma GCC unroll 8
      for (int p = 0; p < (D - c) / 2; ++p)
        acc[pair_offset(D, c) + p] += wu2 * detail::load2(u + c + 2 * p);
      if ((D - c) % 2 != 0) single[c] += wu * u[D - 1];
    }
  }
  Eigen::MatrixXd out(D, D);
  for (int c = 0; c < D; ++c) {
    for (int p = 0; p < (D - c) / 2; ++p) {
      const Vec2d a = acc[pair_offset(D, c) + p];
      out(c + 2 * p, c) = out(c, c + 2 * p) = a[0];
      out(c + 2 * p + 1, c) = out(c, c + 2 * p + 1) = a[1];
    }
    if ((D - c) % 2 != 0) out(D - 1, c) = out(c, D - 1) = single[c];
  }
  return out;
}

// The kernels' tangent dimensions: 1 + d of t + S3, t + R2 + S3 and the pose t + R3 + S3.
template <class F>
bool with_fixed_size(Eigen::Index d, F&& f) {
  switch (d) {
    case 4:
      f(std::integral_constant<int, 4>{});
      return true;
    case 6:
      f(std::integral_constant<int, 6>{});
      return true;
    case 7:
      f(std::integral_constant<int, 7>{});
      return true;
    default:
      return false;
  }
}

}  // namespace

namespace riemannian_detail {

namespace {

// The space of a valid set: its one declared space (demonstrations that declare nothing take it,
// and their quaternions too must be of unit norm), or R^D.
Space declared_space(const std::vector<Demonstration>& demos) {
  for (const auto& d : demos) {
    if (!d.space.declared()) continue;
    for (const auto& u : demos)
      if (!u.space.declared()) check_unit_quaternions(d.space, u.y, "demo '" + u.name + "'");
    return d.space;
  }
  return Space{}.or_euclidean(demos.front().dim());
}

}  // namespace

Space space_of(const std::vector<Demonstration>& demos) {
  validate_demonstrations(demos);  // one declared space, its quaternions of unit norm
  return declared_space(demos);
}

Space space_of(const ValidatedDemonstrations& demos) { return declared_space(demos); }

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
  Eigen::MatrixXd Linv(d, d), Z;
  Eigen::VectorXd q(N);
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
      const Eigen::MatrixXd& U = logs[static_cast<std::size_t>(j * K + i)];
      if (!with_fixed_size(
              d, [&](auto D) { whitened_norms<decltype(D)::value>(Linv, U, q.data()); })) {
        Z.noalias() = Linv * U;
        q = Z.colwise().squaredNorm().transpose();
      }
      h.col(i).array() -= 0.5 * (q.array() + (logdet + static_cast<double>(d) * log2pi));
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
  Eigen::MatrixXd out;
  if (with_fixed_size(U.rows(), [&](auto D) { out = scatter<decltype(D)::value>(U, w); }))
    return out;
  out = U * w.asDiagonal() * U.transpose();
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

namespace {

// For a raw list (space_of validates it) or a ValidatedDemonstrations (space_of trusts it).
template <class Demos>
double mean_log_likelihood_of(const ManifoldModel& model, const Demos& demos) {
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

}  // namespace

double mean_log_likelihood_riemannian(const ManifoldModel& model,
                                      const std::vector<Demonstration>& demos) {
  return mean_log_likelihood_of(model, demos);
}
double mean_log_likelihood_riemannian(const ManifoldModel& model,
                                      const ValidatedDemonstrations& demos) {
  return mean_log_likelihood_of(model, demos);
}

namespace {

void check_riemannian_options(const FitOptions& options) {
  options.validate();
  if (options.threads != 1)
    throw InvalidInput("geometry riemannian: threads must be 1 (its EM is single-threaded)");
  if (options.init.method != InitMethod::TimeBased)
    throw InvalidInput("geometry riemannian: only the time-based initialisation is available");
}

// The Riemannian EM on a validated set of the given space (the two public entry points below).
ManifoldFitResult fit_validated(const std::vector<Demonstration>& demos, const Space& space,
                                const FitOptions& options) {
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

}  // namespace

ManifoldFitResult fit_riemannian(const std::vector<Demonstration>& demos,
                                 const FitOptions& options) {
  check_riemannian_options(options);
  return fit_validated(demos, space_of(demos), options);  // space_of validates them
}

ManifoldFitResult fit_riemannian(const ValidatedDemonstrations& demos, const FitOptions& options) {
  return riemannian_detail::fit_in_space(demos, space_of(demos), options);
}

ManifoldFitResult riemannian_detail::fit_in_space(const ValidatedDemonstrations& demos,
                                                  const Space& space, const FitOptions& options) {
  check_riemannian_options(options);
  return fit_validated(demos, space, options);
}

}  // namespace tpgmm
