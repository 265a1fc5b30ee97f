// Target builders of the linear quadratic tracking: `gmr` (the reproduction's mean and precision)
// and `components` (the product Gaussians, eq. 2, along q_k = argmax_i h_i(t_k)).

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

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

// sigma^-1 into Q's top-left D × D block, sigma checked positive definite by its Cholesky factor.
// D = 2, 3 with fixed sizes (closed-form inverse): the dynamic-size Cholesky solve against the
// identity was ~40 % of `lqt` from a skill (perf, T = 200, D = 2).
template <int D, typename Sigma, typename Block>
bool invert_into(const Sigma& sigma, Block&& Q) {
  using MatDD = Eigen::Matrix<double, D, D>;
  MatDD S = sigma;
  const Eigen::LLT<MatDD> llt(S);
  if (llt.info() != Eigen::Success) return false;
  if constexpr (D == Eigen::Dynamic) {
    S = llt.solve(MatDD::Identity(S.rows(), S.cols()));
  } else {
    S = S.inverse().eval();
  }
  Q = 0.5 * (S + S.transpose());
  return true;
}

// Position block: mean y with precision inverse(sigma); zero on the derivatives.
template <typename Sigma>
void position_target(const Eigen::Ref<const Eigen::VectorXd>& y, const Sigma& sigma, Eigen::Index k,
                     LqtTargets& out) {
  const Eigen::Index D = y.size();
  out.m.row(k).setZero();
  out.m.row(k).head(D) = y.transpose();
  auto Qk = out.Q[static_cast<std::size_t>(k)];
  Qk.setZero();
  const bool ok = D == 2   ? invert_into<2>(sigma, Qk.topLeftCorner(D, D))
                  : D == 3 ? invert_into<3>(sigma, Qk.topLeftCorner(D, D))
                           : invert_into<Eigen::Dynamic>(sigma, Qk.topLeftCorner(D, D));
  if (!ok) {
    throw NumericalError("lqt: the covariance at sample " + std::to_string(k + 1) +
                         " is not positive definite");
  }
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
  for (Eigen::Index k = 0; k < T; ++k) {
    position_target(reproduction.mean.row(k).transpose(),
                    reproduction.sigma[static_cast<std::size_t>(k)], k, out);
  }
  set_start(reproduction, order, out);
  return out;
}

namespace {

// q_k = argmax_i log(pi_i N(t | mu_i,t, sigma_i,tt)) of the product Gaussians (the GMR's time
// weights h_i(t) before normalisation); the first on ties.
Eigen::Index most_likely(const Eigen::VectorXd& priors, const std::vector<Gaussian>& g, double t) {
  Eigen::Index best = 0;
  double best_score = -INFINITY;
  for (Eigen::Index i = 0; i < priors.size(); ++i) {
    const Gaussian& c = g[static_cast<std::size_t>(i)];
    const double var = c.sigma(0, 0), d = t - c.mu[0];
    const double score = std::log(priors[i]) - 0.5 * std::log(var) - 0.5 * d * d / var;
    if (score > best_score) {
      best_score = score;
      best = i;
    }
  }
  return best;
}

}  // namespace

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
    const Eigen::Index T = t.size(), D = model.dim();
    allocate(out, T, options.order * D);
    bool constant = true;
    for (const auto& f : frames) constant = constant && f.is_constant();
    std::vector<Frame> at(frames.size());
    std::vector<Gaussian> products;
    for (Eigen::Index k = 0; k < T; ++k) {
      if (k == 0 || !constant) {
        for (std::size_t j = 0; j < frames.size(); ++j) at[j] = frames[j].at(k);
        products = product_of_gaussians(model, at);
      }
      const Gaussian& g =
          products[static_cast<std::size_t>(most_likely(model.priors(), products, t[k]))];
      // The product Gaussian's marginal on y (time dropped).
      position_target(g.mu.tail(D), g.sigma.bottomRightCorner(D, D), k, out);
    }
    set_start(rep, options.order, out);
  }
  if (reproduction != nullptr) *reproduction = std::move(rep);
  return out;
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
  return lqt(chain, targets, options.r, x1.size() == 0 ? targets.start : x1);
}

}  // namespace tpgmm
