// Reproduction on the manifold: the product of the frames' Gaussians and GMR on time, iterated in
// tangent spaces with parallel transport; and the pose errors of a reproduction.

#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>
#include <optional>

#include "detail.hpp"
#include "gmr.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"

namespace tpgmm {

std::vector<ManifoldGaussian> product_riemannian(const ManifoldModel& model,
                                                 const std::vector<Frame>& frames) {
  const manifold::StateSpace S(model.space());
  const Eigen::Index K = model.components(), P = model.frames();
  if (static_cast<Eigen::Index>(frames.size()) != P)
    throw InvalidInput("product: " + std::to_string(frames.size()) + " frames for a model of " +
                       std::to_string(P));
  const std::vector<ManifoldFrame> mf = riemannian_detail::manifold_frames(S, frames);
  std::vector<ManifoldGaussian> out;
  out.reserve(static_cast<std::size_t>(K));
  std::vector<Eigen::VectorXd> mu(static_cast<std::size_t>(P));
  std::vector<Eigen::MatrixXd> sigma(static_cast<std::size_t>(P));
  for (Eigen::Index i = 0; i < K; ++i) {
    for (Eigen::Index j = 0; j < P; ++j) {
      mu[static_cast<std::size_t>(j)] = model.mu(j, i);
      sigma[static_cast<std::size_t>(j)] = model.sigma(j, i);
    }
    out.push_back(riemannian_detail::product_component(S, mf, mu, sigma));
  }
  return out;
}

namespace {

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
  std::optional<riemannian_detail::ManifoldGmr> gmr;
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
