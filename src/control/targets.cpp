// Target builders of the linear quadratic tracking: `gmr` (the reproduction's mean and precision)
// and `components` (the product Gaussians, eq. 2, along q_k = argmax_i h_i(t_k)).

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "../reproduce_detail.hpp"
#include "control_detail.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {

LqtTarget parse_lqt_target(const std::string& name) {
  if (name == "gmr") return LqtTarget::Gmr;
  if (name == "components") return LqtTarget::Components;
  throw InvalidInput("lqt: target must be 'gmr' or 'components' (got '" + name + "')");
}

const char* to_string(LqtTarget target) { return target == LqtTarget::Gmr ? "gmr" : "components"; }

void LqtOptions::validate() const {
  if (order < 1 || order > 3) {
    throw InvalidInput("lqt: order must be 1, 2 or 3 (got " + std::to_string(order) + ")");
  }
  if (!std::isfinite(r) || !(r > 0.0)) {
    throw InvalidInput("lqt: control cost r must be finite and positive (got " + number_text(r) +
                       ")");
  }
  ReproduceOptions o;
  o.smooth = smooth;
  o.validate();
}

namespace {

// True if sigma (fixed D = 2 or 3, symmetric) is positive definite, by its leading principal
// minors (Sylvester's criterion): no square root or division, the same answer as a Cholesky
// factorisation except within rounding of singular (LLT::compute took ~6 % of a controller
// re-plan with its L1 norm, perf). Written as !(m <= 0) like Eigen's LLT, so a NaN passes here and
// is caught by the finiteness check of the targets.
template <int D, typename Sigma>
bool positive_definite(const Sigma& S) {
  static_assert(D == 2 || D == 3);
  if (S(0, 0) <= 0.0) return false;
  const double m2 = S(0, 0) * S(1, 1) - S(1, 0) * S(1, 0);
  if (m2 <= 0.0) return false;
  if constexpr (D == 3) {
    const double m3 = S(0, 0) * (S(1, 1) * S(2, 2) - S(2, 1) * S(2, 1)) -
                      S(1, 0) * (S(1, 0) * S(2, 2) - S(2, 1) * S(2, 0)) +
                      S(2, 0) * (S(1, 0) * S(2, 1) - S(1, 1) * S(2, 0));
    if (m3 <= 0.0) return false;
  }
  return true;
}

// sigma^-1 into Q's top-left D × D block, sigma checked positive definite first.
// D = 2, 3 with fixed sizes (closed-form inverse): the dynamic-size Cholesky solve against the
// identity was ~40 % of `lqt` from a skill (perf, T = 200, D = 2).
template <int D, typename Sigma, typename Block>
bool invert_into(const Sigma& sigma, Block&& Q) {
  using MatDD = Eigen::Matrix<double, D, D>;
  MatDD S = sigma;
  if constexpr (D == Eigen::Dynamic) {
    const Eigen::LLT<MatDD> llt(S);
    if (llt.info() != Eigen::Success) return false;
    S = llt.solve(MatDD::Identity(S.rows(), S.cols()));
  } else if constexpr (D == 2) {
    if (!positive_definite<D>(S)) return false;
    S = detail::inverse2(S);
  } else {
    if (!positive_definite<D>(S)) return false;
    S = S.inverse().eval();
  }
  Q = 0.5 * (S + S.transpose());
  return true;
}

// Position block of row k: mean y with precision inverse(sigma); zero on the derivatives.
// y is any D-vector expression (a row of a column-major mean, a segment): a Ref to a contiguous
// vector would copy a strided row into a heap temporary at every sample. Without `zero_rest` the
// row's entries outside the position block are left as they are (a re-plan's: zero since the
// builder wrote them; filling them was ~3 % of a re-plan).
template <typename Y, typename Sigma>
void position_target(const Y& y, const Sigma& sigma, Eigen::Index k, LqtTargets& out,
                     bool zero_rest = true) {
  const Eigen::Index D = y.size();
  if (zero_rest) out.m.row(k).setZero();
  out.m.row(k).head(D) = y;
  auto Qk = out.Q[static_cast<std::size_t>(k)];
  if (zero_rest) Qk.setZero();
  const bool ok = D == 2   ? invert_into<2>(sigma, Qk.topLeftCorner(D, D))
                  : D == 3 ? invert_into<3>(sigma, Qk.topLeftCorner(D, D))
                           : invert_into<Eigen::Dynamic>(sigma, Qk.topLeftCorner(D, D));
  if (!ok) {
    throw NumericalError("lqt: the covariance at sample " + std::to_string(k + 1) +
                         " is not positive definite");
  }
}

// The gmr targets of a reproduction's samples skip.. into rows first + skip.. of out.
void gmr_rows(const Eigen::MatrixXd& mean, const Covariances& sigma, Eigen::Index first,
              Eigen::Index skip, LqtTargets& out) {
  for (Eigen::Index j = skip; j < mean.rows(); ++j) {
    position_target(mean.row(j), sigma[static_cast<std::size_t>(j)], first + j, out);
  }
}

// The components target of row k at time t: the most likely product's marginal on y (time
// dropped).
void component_row(const Model& model, const std::vector<Gaussian>& products, double t,
                   Eigen::Index k, LqtTargets& out) {
  const Eigen::Index D = model.dim();
  const Gaussian& g =
      products[static_cast<std::size_t>(detail::most_likely(model.priors(), products, t))];
  position_target(g.mu.tail(D).transpose(), g.sigma.bottomRightCorner(D, D), k, out);
}

void allocate(LqtTargets& out, Eigen::Index T, Eigen::Index N) {
  out.m.resize(T, N);
  out.Q.resize(static_cast<std::size_t>(T), N);
}

void set_start(const Trajectory& rep, int order, LqtTargets& out) {
  const Eigen::Index D = rep.mean.cols();
  out.start = Eigen::VectorXd::Zero(order * D);
  out.start.head(D) = rep.mean.row(0).transpose();
}

}  // namespace

LqtTargets gmr_targets(const Trajectory& reproduction, int order) {
  if (order < 1 || order > 3) {
    throw InvalidInput("lqt: order must be 1, 2 or 3 (got " + std::to_string(order) + ")");
  }
  const Eigen::Index T = reproduction.mean.rows(), D = reproduction.mean.cols();
  if (T < 1 || static_cast<Eigen::Index>(reproduction.sigma.size()) != T ||
      reproduction.sigma.dim() != D) {
    throw InvalidInput("lqt: the reproduction needs a mean and a covariance at every sample");
  }
  LqtTargets out;
  allocate(out, T, order * D);
  gmr_rows(reproduction.mean, reproduction.sigma, 0, 0, out);
  set_start(reproduction, order, out);
  return out;
}

LqtTargets targets_from(const LqtTargets& targets, Eigen::Index k) {
  const Eigen::Index T = targets.m.rows();
  if (k < 0 || k >= T || static_cast<Eigen::Index>(targets.Q.size()) != T) {
    throw InvalidInput("lqt: targets from sample " + std::to_string(k + 1) + " of " +
                       std::to_string(T));
  }
  LqtTargets out;
  out.m = targets.m.bottomRows(T - k);
  out.Q.resize(static_cast<std::size_t>(T - k), targets.Q.dim());
  for (Eigen::Index j = k; j < T; ++j) {
    out.Q[static_cast<std::size_t>(j - k)] = targets.Q[static_cast<std::size_t>(j)];
  }
  return out;
}

LqtTargets lqt_targets(const Model& model, const TaskParameters& frames,
                       const Eigen::Ref<const Eigen::VectorXd>& t, const LqtOptions& options,
                       Trajectory* reproduction) {
  options.validate();
  ReproduceOptions ro;
  ro.smooth = options.smooth;
  ro.covariance = true;
  Trajectory rep = reproduce(model, frames, t, ro);  // validates the frames and times
  LqtTargets out;
  if (options.target == LqtTarget::Gmr) {
    out = gmr_targets(rep, options.order);
  } else {
    const Eigen::Index T = t.size();
    allocate(out, T, options.order * model.dim());
    bool constant = true;
    for (const auto& f : frames) constant = constant && f.is_constant();
    std::vector<Frame> at(frames.size());
    std::vector<Gaussian> products;
    for (Eigen::Index k = 0; k < T; ++k) {
      if (k == 0 || !constant) {
        for (std::size_t j = 0; j < frames.size(); ++j) at[j] = frames[j].at(k);
        products = product_of_gaussians(model, at);
      }
      component_row(model, products, t[k], k, out);
    }
    set_start(rep, options.order, out);
  }
  if (reproduction != nullptr) *reproduction = std::move(rep);
  return out;
}

detail::ReplanWorkspace::ReplanWorkspace(const std::vector<Frame>& frames, const Eigen::VectorXd& t,
                                         Eigen::Index K)
    : gmr(frames, t, K, true) {
  for (const auto& f : frames) tracks.emplace_back(f);
}

void detail::targets_into(const Model& model, const std::vector<Frame>& frames,
                          const LqtOptions& options, Eigen::Index k, ReplanWorkspace& ws,
                          LqtTargets& out) {
  const Eigen::VectorXd& t = ws.gmr.times();
  const Eigen::Index T = t.size();
  if (options.target == LqtTarget::Gmr) {
    // reproduce()'s path for constant frames (the same products, GMR and moving average), without
    // its validation of what the caller checked, over the samples the targets from k need. The
    // rows' derivative parts are the zeros the gmr builder wrote (the controller's first plan).
    const Eigen::Index first = std::max<Eigen::Index>(0, k - (options.smooth - 1));
    const Eigen::MatrixXd& mean = ws.gmr.update(model, frames, first);
    ws.gmr.covariance(ws.sigma, first);
    if (options.smooth == 1) {
      for (Eigen::Index j = k; j < T; ++j) {
        position_target(mean.row(j), ws.sigma[static_cast<std::size_t>(j)], j, out, false);
      }
    } else {  // the moving average of the samples from first on, as over t[first..T-1]
      const Eigen::MatrixXd avg = moving_average(mean.middleRows(first, T - first), options.smooth);
      for (Eigen::Index j = k; j < T; ++j) {
        position_target(avg.row(j - first), ws.sigma[static_cast<std::size_t>(j)], j, out, false);
      }
    }
  } else {  // the products once (constant frames); no reproduction needed
    const std::vector<Gaussian> products = product_of_gaussians(model, frames);
    for (Eigen::Index j = k; j < T; ++j) component_row(model, products, t[j], j, out);
  }
  // Finite inputs can still overflow (frames far from the skill's): the check lqt() makes, on the
  // rows written. A sum is finite when every term is (one vectorised pass over the contiguous
  // blocks); only a non-finite sum (a NaN or Inf, or an overflow of the sum) looks term by term.
  const Eigen::Index rows = T - k, n = out.Q.dim();
  const auto m = out.m.middleRows(k, rows);
  const auto Q = out.Q.block().middleCols(k * n, rows * n);
  if (!std::isfinite(m.sum() + Q.sum()) && !(m.allFinite() && Q.allFinite())) {
    throw InvalidInput("lqt: a target is not finite");
  }
}

LqtSolution lqt(const Model& model, const TaskParameters& frames,
                const Eigen::Ref<const Eigen::VectorXd>& t, const LqtOptions& options,
                const Eigen::VectorXd& x1, Trajectory* reproduction) {
  options.validate();
  const double dt = uniform_time_step(t, "lqt");
  const IntegratorChain chain = integrator_chain(model.dim(), options.order, dt);
  if (x1.size() != 0 && x1.size() != chain.state_dim()) {
    throw InvalidInput("lqt: start state has " + std::to_string(x1.size()) + " values, expected " +
                       std::to_string(chain.state_dim()) + " (order " +
                       std::to_string(options.order) + " x dim " + std::to_string(model.dim()) +
                       ")");
  }
  const LqtTargets targets = lqt_targets(model, frames, t, options, reproduction);
  return detail::lqt_solve(chain, targets, options.r, x1.size() == 0 ? targets.start : x1, true);
}

}  // namespace tpgmm
