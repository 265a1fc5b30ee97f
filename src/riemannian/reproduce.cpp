// Reproduction on the manifold: the product of the frames' Gaussians and GMR on time, iterated in
// tangent spaces with parallel transport; and the pose errors of a reproduction.

#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>
#include <optional>

#include "../gmr_kernel.hpp"
#include "detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"

namespace tpgmm {

namespace {

constexpr int kMaxSteps = 30;       // Gauss-Newton steps of the product and of GMR
constexpr double kStepTol = 1e-12;  // stop when the tangent step's norm is below this

}  // namespace

std::vector<ManifoldGaussian> product_riemannian(const ManifoldModel& model,
                                                 const std::vector<Frame>& frames) {
  const manifold::StateSpace S(model.space());
  const Eigen::Index K = model.components(), P = model.frames(), d = S.tangent();
  if (static_cast<Eigen::Index>(frames.size()) != P)
    throw InvalidInput("product: " + std::to_string(frames.size()) + " frames for a model of " +
                       std::to_string(P));
  std::vector<ManifoldFrame> mf;
  for (Eigen::Index j = 0; j < P; ++j)
    mf.push_back(
        manifold_frame(S, frames[static_cast<std::size_t>(j)], "frame " + std::to_string(j + 1)));
  std::vector<ManifoldGaussian> out(static_cast<std::size_t>(K));
  std::vector<Eigen::VectorXd> mu_g(static_cast<std::size_t>(P));
  std::vector<Eigen::MatrixXd> sigma_g(static_cast<std::size_t>(P));
  Eigen::VectorXd u(d), eta(d), step(d), next(S.ambient());
  Eigen::MatrixXd lambda(d, d), Tj(d, d), Sj(d, d);
  for (Eigen::Index i = 0; i < K; ++i) {
    for (Eigen::Index j = 0; j < P; ++j) {
      const auto& f = mf[static_cast<std::size_t>(j)];
      mu_g[static_cast<std::size_t>(j)] = to_global(S, f, model.mu(j, i));
      sigma_g[static_cast<std::size_t>(j)] = f.J * model.sigma(j, i) * f.J.transpose();
    }
    // Precision-weighted mean in the tangent space at the current estimate, each frame's
    // Gaussian transported there (Zeestraten et al. 2017); one step is exact on Euclidean parts.
    Eigen::VectorXd mu = mu_g[0];
    for (int it = 0; it < kMaxSteps; ++it) {
      lambda.setZero();
      eta.setZero();
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto jj = static_cast<std::size_t>(j);
        Tj = S.transport(mu_g[jj], mu);
        Sj = Tj * sigma_g[jj] * Tj.transpose();
        const Eigen::LLT<Eigen::MatrixXd> llt(Sj);
        if (llt.info() != Eigen::Success)
          throw NumericalError("product: a frame's covariance is not positive definite");
        const Eigen::MatrixXd prec = llt.solve(Eigen::MatrixXd::Identity(d, d));
        S.log(mu, mu_g[jj], u);
        lambda += prec;
        eta += prec * u;
      }
      const Eigen::LLT<Eigen::MatrixXd> lt(lambda);
      step = lt.solve(eta);
      S.exp(mu, step, next);
      mu = next;
      if (step.norm() < kStepTol || it == kMaxSteps - 1) {
        Eigen::MatrixXd sigma = lt.solve(Eigen::MatrixXd::Identity(d, d));
        out[static_cast<std::size_t>(i)] = {mu, 0.5 * (sigma + sigma.transpose())};
        break;
      }
    }
  }
  return out;
}

namespace {

// GMR on time over K global manifold Gaussians, with per-component quantities computed once.
class ManifoldGmr {
 public:
  ManifoldGmr(const manifold::StateSpace& S, const Eigen::VectorXd& priors,
              const std::vector<ManifoldGaussian>& comps)
      : S_(S), priors_(priors), comps_(comps) {
    const Eigen::Index K = priors.size(), d = S.tangent() - 1;
    log_norm_.resize(K);
    inv_var_t_.resize(K);
    gain_.resize(d, K);
    cond_.resize(static_cast<std::size_t>(K));
    h_.resize(K);
    x_.resize(S.ambient());
    next_.resize(S.ambient());
    u_.resize(d + 1);
    moved_.resize(d);
    step_.resize(d + 1);
    delta_.resize(d, K);
    // The conditioning of each component on time, in the tangent coordinates of its mean.
    for (Eigen::Index i = 0; i < K; ++i)
      detail::gmr::condition_on_time(comps[static_cast<std::size_t>(i)].sigma, priors[i], i,
                                     log_norm_, inv_var_t_, gain_,
                                     cond_[static_cast<std::size_t>(i)]);
  }

  // Mean (ambient y, D) and covariance (tangent, d × d) at time t. Nothing is allocated per call
  // (the scratch below is the instance's, so at() is not const: one instance serves one
  // reproduction's loop): the inner loop of eq. 13 on the manifold (~3.4 Gauss-Newton steps of K
  // components a sample).
  void at(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::MatrixXd* sigma) {
    const Eigen::Index K = priors_.size(), d = S_.tangent() - 1, A = S_.ambient();
    for (Eigen::Index i = 0; i < K; ++i)
      h_[i] = detail::gmr::log_weight(log_norm_[i], inv_var_t_[i],
                                      t - comps_[static_cast<std::size_t>(i)].mu[0]);
    const Eigen::Index best = detail::gmr::normalise_log_weights(h_);
    x_ = comps_[static_cast<std::size_t>(best)].mu;
    x_[0] = t;
    for (int it = 0; it < kMaxSteps; ++it) {
      // Each component's conditional mean, linearised in the tangent space at the estimate x:
      // Log_x(mu_i) + transported gain_i (t - mu_t,i).
      for (Eigen::Index i = 0; i < K; ++i) {
        const auto& g = comps_[static_cast<std::size_t>(i)];
        S_.log(x_, g.mu, u_);
        transport_spatial(g.mu, x_, gain_.col(i), moved_);
        delta_.col(i) = detail::gmr::conditional_mean(u_.tail(d), moved_, t - g.mu[0]);
      }
      step_[0] = 0.0;
      step_.tail(d).noalias() = delta_ * h_;
      if (step_.norm() < kStepTol || it == kMaxSteps - 1) break;
      S_.exp(x_, step_, next_);
      x_.swap(next_);
    }
    mean = x_.tail(A - 1);
    if (sigma != nullptr) {
      // The mixture of the conditionals in the tangent space at the mean, each component's
      // conditional covariance transported there.
      std::vector<Eigen::MatrixXd> T(static_cast<std::size_t>(K));
      for (Eigen::Index i = 0; i < K; ++i)
        T[static_cast<std::size_t>(i)] =
            S_.transport(comps_[static_cast<std::size_t>(i)].mu, x_).bottomRightCorner(d, d);
      Eigen::VectorXd m(d), dm(d);
      detail::gmr::mixture_moments(
          h_, delta_,
          [&](Eigen::Index i) -> Eigen::MatrixXd {
            const auto& Ti = T[static_cast<std::size_t>(i)];
            return Ti * cond_[static_cast<std::size_t>(i)] * Ti.transpose();
          },
          m, sigma, dm);
    }
  }

 private:
  const manifold::StateSpace& S_;
  const Eigen::VectorXd& priors_;
  const std::vector<ManifoldGaussian>& comps_;
  Eigen::VectorXd log_norm_, inv_var_t_;
  Eigen::MatrixXd gain_;
  std::vector<Eigen::MatrixXd> cond_;
  // at()'s scratch: the weights, the estimate and its next value, a Log, a transported gain, the
  // step and the components' linearised conditional means (d × K).
  Eigen::VectorXd h_, x_, next_, u_, moved_, step_;
  Eigen::MatrixXd delta_;

  // T v, T = S.transport(from, to) without its time row and column and v of size d: the
  // transport is the identity but on the quaternion parts, where it is a rotation (T is not
  // formed: the Euclidean entries are v's, each quaternion part's 3 entries R(from, to) v there).
  void transport_spatial(const Eigen::VectorXd& from, const Eigen::VectorXd& to,
                         const Eigen::Ref<const Eigen::VectorXd>& v, Eigen::VectorXd& out) const {
    out = v;
    for (const auto& q : S_.quaternion_parts()) {
      const Eigen::Matrix3d R =
          manifold::transport(from.segment<4>(q.ambient), to.segment<4>(q.ambient));
      const Eigen::Index o = q.tangent - 1;
      out.segment<3>(o) = R.col(0) * v[o] + R.col(1) * v[o + 1] + R.col(2) * v[o + 2];
    }
  }
};

// The moving average of a reproduction on the manifold: Euclidean columns as moving_average does;
// on each quaternion part the window's quaternions aligned to the current one's hemisphere,
// averaged and normalised (for two samples this is the geodesic midpoint).
Eigen::MatrixXd smooth_on_manifold(const manifold::StateSpace& S, const Eigen::MatrixXd& y,
                                   int window) {
  Eigen::MatrixXd out = moving_average(y, window);
  for (const auto& q : S.quaternion_parts()) {
    const Eigen::Index c = q.ambient - 1;
    for (Eigen::Index k = 0; k < y.rows(); ++k) {
      Eigen::Vector4d s = Eigen::Vector4d::Zero();
      for (Eigen::Index m = std::max<Eigen::Index>(0, k - window + 1); m <= k; ++m) {
        const Eigen::Vector4d qm = y.row(m).segment<4>(c).transpose();
        s += qm.dot(y.row(k).segment<4>(c).transpose()) < 0 ? Eigen::Vector4d(-qm) : qm;
      }
      out.row(k).segment<4>(c) = s.normalized().transpose();
    }
  }
  return out;
}

}  // namespace

Trajectory reproduce_riemannian(const ManifoldModel& model, const TaskParameters& frames,
                                const Eigen::Ref<const Eigen::VectorXd>& t,
                                const ReproduceOptions& options) {
  options.validate();
  model.validate("model");
  const manifold::StateSpace S(model.space());
  const Eigen::Index T = t.size(), D = model.dim(), P = model.frames();
  validate_task_parameters(frames, D, P, T, "reproduction");
  for (Eigen::Index k = 0; k < T; ++k)
    if (!std::isfinite(t[k])) throw InvalidInput("reproduction: t has a non-finite value");
  bool constant = true;
  for (const auto& tr : frames) constant = constant && tr.is_constant();
  Trajectory out;
  out.t = t;
  out.mean.resize(T, D);
  if (options.covariance) out.sigma.resize(static_cast<std::size_t>(T), S.tangent() - 1);
  auto frames_at = [&](Eigen::Index k) {
    std::vector<Frame> f;
    for (const auto& tr : frames) f.push_back(tr.at(k));
    return f;
  };
  // Constant frames: the K products once; otherwise per sample.
  std::vector<ManifoldGaussian> comps = product_riemannian(model, frames_at(0));
  std::optional<ManifoldGmr> gmr;
  gmr.emplace(S, model.priors(), comps);
  Eigen::VectorXd row(D);
  Eigen::MatrixXd sigma;
  for (Eigen::Index k = 0; k < T; ++k) {
    if (!constant && k > 0) {
      comps = product_riemannian(model, frames_at(k));
      gmr.emplace(S, model.priors(), comps);
    }
    gmr->at(t[k], row, options.covariance ? &sigma : nullptr);
    if (options.covariance) out.sigma[static_cast<std::size_t>(k)] = sigma;
    out.mean.row(k) = row.transpose();
  }
  if (options.smooth > 1) out.mean = smooth_on_manifold(S, out.mean, options.smooth);
  return out;
}

PoseError pose_error(const Space& space, const Eigen::Ref<const Eigen::MatrixXd>& reproduced,
                     const Eigen::Ref<const Eigen::MatrixXd>& demonstrated) {
  const Space sp = space.or_euclidean(demonstrated.cols());
  if (reproduced.rows() != demonstrated.rows() || reproduced.cols() != demonstrated.cols() ||
      sp.ambient_dim() != demonstrated.cols()) {
    throw InvalidInput(
        "pose error: the reproduction, the demonstration and the space differ in "
        "shape");
  }
  const manifold::StateSpace S(sp);
  const Eigen::Index T = demonstrated.rows();
  PoseError e;
  Eigen::VectorXd dist2 = Eigen::VectorXd::Zero(T);
  for (const auto& p : S.euclidean_parts()) {
    const Eigen::Index lo = std::max<Eigen::Index>(p.ambient, 1), hi = p.ambient + p.size;
    if (hi <= lo) continue;
    dist2 += (reproduced.middleCols(lo - 1, hi - lo) - demonstrated.middleCols(lo - 1, hi - lo))
                 .rowwise()
                 .squaredNorm();
  }
  e.position = dist2.array().sqrt().mean();  // eq. 17 over the Euclidean parts
  e.full = mean_euclidean_error(reproduced, demonstrated);
  double sum = 0.0;
  Eigen::Index count = 0;
  bool first = true;
  for (const auto& q : S.quaternion_parts()) {
    const Eigen::Index c = q.ambient - 1;
    for (Eigen::Index k = 0; k < T; ++k) {
      const Eigen::Vector4d r = reproduced.row(k).segment<4>(c).transpose();
      const Eigen::Vector4d g = demonstrated.row(k).segment<4>(c).transpose();
      const double a = manifold::rotation_angle_deg(r, g);
      if (first) e.angle_deg.push_back(a);
      sum += a;
      ++count;
      e.angle_max_deg = std::max(e.angle_max_deg, a);
      e.norm_deviation = std::max(e.norm_deviation, std::abs(r.norm() - 1.0));
    }
    first = false;
  }
  e.angle_mean_deg = count > 0 ? sum / static_cast<double>(count) : 0.0;
  return e;
}

namespace {

// The reproductions of demonstrations validated against the model by the caller.
std::vector<PoseError> evaluate_validated(const ManifoldModel& model,
                                          const std::vector<Demonstration>& demos, int smooth) {
  std::vector<PoseError> out;
  ReproduceOptions ro;
  ro.smooth = smooth;
  ro.covariance = false;
  for (const auto& d : demos) {
    PoseError e =
        pose_error(model.space(), reproduce_riemannian(model, d.frames, d.t, ro).mean, d.y);
    e.name = d.name;
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace

std::vector<PoseError> evaluate_riemannian(const ManifoldModel& model,
                                           const std::vector<Demonstration>& demos, int smooth) {
  for (const auto& d : demos) validate_demonstration(d, model.dim(), model.frames());
  return evaluate_validated(model, demos, smooth);
}

std::vector<PoseError> evaluate_riemannian(const ManifoldModel& model,
                                           const ValidatedDemonstrations& demos, int smooth) {
  check_dimensions(demos, model.dim(), model.frames());
  return evaluate_validated(model, demos, smooth);
}

std::vector<PoseError> evaluate_pose(const Model& model, const std::vector<Demonstration>& demos,
                                     int smooth) {
  std::vector<PoseError> out;
  ReproduceOptions ro;
  ro.smooth = smooth;
  ro.covariance = false;
  for (const auto& d : demos) {
    PoseError e = pose_error(d.space, reproduce(model, d.frames, d.t, ro).mean, d.y);
    e.name = d.name;
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace tpgmm
