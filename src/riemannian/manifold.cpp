// Quaternion algebra and the part-by-part Log, Exp and parallel transport of a state space.

#include "tpgmm/manifold.hpp"

#include <cmath>
#include <numbers>

#include "../vector_exp.hpp"

namespace tpgmm::manifold {

Eigen::Matrix3d rotation_matrix(const Quat& q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  Eigen::Matrix3d R;
  R << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),   //
      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  return R;
}

Eigen::Matrix4d left_matrix(const Quat& a) {
  const double x = a[0], y = a[1], z = a[2], w = a[3];
  Eigen::Matrix4d L;  // columns: a ⊗ e_x, a ⊗ e_y, a ⊗ e_z, a ⊗ 1 in [x y z w] order
  L << w, -z, y, x,   //
      z, w, -x, y,    //
      -y, x, w, z,    //
      -x, -y, -z, w;
  return L;
}

Quat quat_exp(const Eigen::Vector3d& u) {
  const double a = u.norm();
  // sin(a)/a, with its series below 1e-8 (error below 1e-17).
  const double f = a < 1e-8 ? 1.0 - a * a / 6.0 : std::sin(a) / a;
  Quat q;
  q.head<3>() = f * u;
  q[3] = std::cos(a);
  return q;
}

Eigen::Matrix3d transport(const Quat& from, const Quat& to) {
  // Along the geodesic exp(s u) ⊗ from, s in [0, 1], the round metric's transport acts on the
  // right-translated coordinates as Ad(exp(u/2)): a rotation by |u|, the geodesic's length.
  return rotation_matrix(quat_exp(0.5 * log_at(from, to)));
}

Eigen::Matrix3d cross_matrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0;
  return m;
}

Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& u) {
  const Eigen::Vector3d phi = 2.0 * u;
  const double t2 = phi.squaredNorm(), t = std::sqrt(t2);
  const Eigen::Matrix3d W = cross_matrix(phi);
  // 1 - cos t as 2 sin^2(t / 2) (no cancellation); t - sin t and c below by their series below
  // 1e-2 (the next terms below 1e-18 relative there; above it the cancellation costs < 1e-11).
  const double s = std::sin(0.5 * t);
  const double a = t < 1e-8 ? 0.5 : 2.0 * s * s / t2;
  const double b =
      t < 1e-2 ? 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0 : (t - std::sin(t)) / (t2 * t);
  return Eigen::Matrix3d::Identity() + a * W + b * W * W;
}

Eigen::Matrix3d left_jacobian_inverse(const Eigen::Vector3d& u) {
  const Eigen::Vector3d phi = 2.0 * u;
  const double t2 = phi.squaredNorm(), t = std::sqrt(t2);
  const Eigen::Matrix3d W = cross_matrix(phi);
  const double c = t < 1e-2 ? 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
                            : 1.0 / t2 - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
  return Eigen::Matrix3d::Identity() - 0.5 * W + c * W * W;
}

double rotation_angle_deg(const Quat& q, const Quat& p) {
  const double c = std::min(1.0, std::abs(q.normalized().dot(p.normalized())));
  return 2.0 * std::acos(c) * 180.0 / std::numbers::pi;
}

StateSpace::StateSpace(const Space& space) : space_(space) {
  euclids_.push_back({0, 0, 1});  // time
  for (const auto& p : space.parts) {
    if (p.kind == PartKind::Quaternion) {
      quats_.push_back({ambient_, tangent_});
      ambient_ += 4;
      tangent_ += 3;
    } else {
      // Adjacent Euclidean blocks (time and R3) act alike: merge them into one block.
      auto& last = euclids_.back();
      if (last.ambient + last.size == ambient_) {
        last.size += p.dim;
      } else {
        euclids_.push_back({ambient_, tangent_, p.dim});
      }
      ambient_ += p.dim;
      tangent_ += p.dim;
    }
  }
  pose_ =
      euclids_.size() == 1 && euclids_[0].size == 4 && quats_.size() == 1 && quats_[0].ambient == 4;
}

void StateSpace::log(const Eigen::Ref<const Eigen::VectorXd>& m,
                     const Eigen::Ref<const Eigen::VectorXd>& x,
                     Eigen::Ref<Eigen::VectorXd> u) const {
  for (const auto& e : euclids_)
    u.segment(e.tangent, e.size) = x.segment(e.ambient, e.size) - m.segment(e.ambient, e.size);
  for (const auto& q : quats_)
    u.segment<3>(q.tangent) = log_at(m.segment<4>(q.ambient), x.segment<4>(q.ambient));
}

void StateSpace::exp(const Eigen::Ref<const Eigen::VectorXd>& m,
                     const Eigen::Ref<const Eigen::VectorXd>& u,
                     Eigen::Ref<Eigen::VectorXd> x) const {
  for (const auto& e : euclids_)
    x.segment(e.ambient, e.size) = m.segment(e.ambient, e.size) + u.segment(e.tangent, e.size);
  for (const auto& q : quats_)
    x.segment<4>(q.ambient) = exp_at(m.segment<4>(q.ambient), u.segment<3>(q.tangent));
}

namespace {

using detail::load2;
using detail::Vec2d;
using Vec2l = detail::Vec2l;

inline Vec2d splat(double v) { return Vec2d{v, v}; }

// quat_log(quat_mul(x, mc)) of two quaternions x at once (lane k: x = [a0 a1 a2 a3][k]), into
// u0..u2: per lane the same operations in the same order as the scalar functions (so the same
// bits; SSE2 has no fused multiply-add), log_factor's first branch in the vector registers and its
// second one (s / w > 0.66, rotations farther than 67 degrees from m) lane by lane.
inline void quat_log2(Vec2d a0, Vec2d a1, Vec2d a2, Vec2d a3, const Quat& mc, Vec2d& u0, Vec2d& u1,
                      Vec2d& u2) {
  const Vec2d b0 = splat(mc[0]), b1 = splat(mc[1]), b2 = splat(mc[2]), b3 = splat(mc[3]);
  Vec2d r0 = a3 * b0 + b3 * a0 + (a1 * b2 - a2 * b1);
  Vec2d r1 = a3 * b1 + b3 * a1 + (a2 * b0 - a0 * b2);
  Vec2d r2 = a3 * b2 + b3 * a2 + (a0 * b1 - a1 * b0);
  Vec2d r3 = a3 * b3 - (a0 * b0 + a1 * b1 + a2 * b2);
  const Vec2l neg = r3 < 0.0;
  r0 = neg ? -r0 : r0;
  r1 = neg ? -r1 : r1;
  r2 = neg ? -r2 : r2;
  r3 = neg ? -r3 : r3;
  const Vec2d s2 = r0 * r0 + r1 * r1 + r2 * r2;
  const Vec2d ww = r3 * r3;
  // log_factor's first branch: (1 + z P(z)/Q(z)) / w with z = s2 / w^2.
  const Vec2d z = s2 / ww;
  Vec2d f = (1.0 + z * atan_ratio(z)) / r3;
  const Vec2l far = s2 > 0.4356 * ww;
  if (far[0] != 0 || far[1] != 0) {
    for (int k = 0; k < 2; ++k)
      if (far[k] != 0) f[k] = log_factor(s2[k], r3[k]);
  }
  u0 = f * r0;
  u1 = f * r1;
  u2 = f * r2;
}

// sum_n w_n Log_m(q_n) over n quaternions stored as four rows (structure of arrays: qx[n], qy[n],
// qz[n], qw[n]), two per vector: lane 0 sums the even samples, lane 1 the odd ones, then the two
// and the last odd sample.
Eigen::Vector3d weighted_quat_log_sum(const double* qx, const double* qy, const double* qz,
                                      const double* qw, const double* w, Eigen::Index n,
                                      const Quat& m) {
  const Quat mc = quat_conj(m);
  Vec2d s0 = splat(0.0), s1 = s0, s2 = s0, u0, u1, u2;
  Eigen::Index k = 0;
  for (; k + 2 <= n; k += 2) {
    quat_log2(load2(qx + k), load2(qy + k), load2(qz + k), load2(qw + k), mc, u0, u1, u2);
    const Vec2d wk = load2(w + k);
    s0 += wk * u0;
    s1 += wk * u1;
    s2 += wk * u2;
  }
  Eigen::Vector3d s(s0[0] + s0[1], s1[0] + s1[1], s2[0] + s2[1]);
  if (k < n) s += w[k] * log_at(m, Quat(qx[k], qy[k], qz[k], qw[k]));
  return s;
}

// Log_m(x) of a pose state [t; R3; S3] with mc = m's quaternion conjugated: the operations of
// StateSpace::log on that layout, in the same order (so the same bits), on fixed sizes.
inline void pose_log(const double* m, const Quat& mc, const double* x, double* u) {
  for (int k = 0; k < 4; ++k) u[k] = x[k] - m[k];
  const Eigen::Vector3d l = quat_log(quat_mul(Eigen::Map<const Quat>(x + 4), mc));
  u[4] = l[0];
  u[5] = l[1];
  u[6] = l[2];
}

}  // namespace

void StateSpace::log_columns(const Eigen::Ref<const Eigen::VectorXd>& m,
                             const Eigen::Ref<const Eigen::MatrixXd>& X,
                             Eigen::Ref<Eigen::MatrixXd> U) const {
  if (pose_ && X.outerStride() == 8 && U.outerStride() == 7) {
    // Two samples per vector, the same bits as pose_log's.
    const Quat mc = quat_conj(m.segment<4>(4));
    const double* x = X.data();
    double* u = U.data();
    const Eigen::Index N = X.cols();
    Eigen::Index n = 0;
    Vec2d u0, u1, u2;
    for (; n + 2 <= N; n += 2) {
      const double* xa = x + 8 * n;
      const double* xb = xa + 8;
      double* ua = u + 7 * n;
      double* ub = ua + 7;
      for (int k = 0; k < 4; ++k) {
        ua[k] = xa[k] - m[k];
        ub[k] = xb[k] - m[k];
      }
      quat_log2(Vec2d{xa[4], xb[4]}, Vec2d{xa[5], xb[5]}, Vec2d{xa[6], xb[6]}, Vec2d{xa[7], xb[7]},
                mc, u0, u1, u2);
      ua[4] = u0[0];
      ua[5] = u1[0];
      ua[6] = u2[0];
      ub[4] = u0[1];
      ub[5] = u1[1];
      ub[6] = u2[1];
    }
    if (n < N) pose_log(m.data(), mc, x + 8 * n, u + 7 * n);
    return;
  }
  if (pose_) {
    const Quat mc = quat_conj(m.segment<4>(4));
    for (Eigen::Index n = 0; n < X.cols(); ++n)
      pose_log(m.data(), mc, X.col(n).data(), U.col(n).data());
    return;
  }
  for (Eigen::Index n = 0; n < X.cols(); ++n) log(m, X.col(n), U.col(n));
}

void StateSpace::weighted_log_sum(const Eigen::Ref<const Eigen::VectorXd>& m,
                                  const Eigen::Ref<const Eigen::MatrixXd>& X,
                                  const Eigen::Ref<const Eigen::VectorXd>& w,
                                  Eigen::Ref<Eigen::VectorXd> sum) const {
  if (pose_) {
    const Quat mc = quat_conj(m.segment<4>(4));
    Eigen::Matrix<double, 7, 1> s = Eigen::Matrix<double, 7, 1>::Zero(), u;
    for (Eigen::Index n = 0; n < X.cols(); ++n) {
      if (w[n] == 0.0) continue;
      pose_log(m.data(), mc, X.col(n).data(), u.data());
      s += w[n] * u;
    }
    sum = s;
    return;
  }
  Eigen::VectorXd u(tangent_);
  sum.setZero();
  for (Eigen::Index n = 0; n < X.cols(); ++n) {
    if (w[n] == 0.0) continue;
    log(m, X.col(n), u);
    sum += w[n] * u;
  }
}

Eigen::MatrixXd StateSpace::transport(const Eigen::Ref<const Eigen::VectorXd>& from,
                                      const Eigen::Ref<const Eigen::VectorXd>& to) const {
  Eigen::MatrixXd T = Eigen::MatrixXd::Identity(tangent_, tangent_);
  for (const auto& q : quats_) {
    T.block<3, 3>(q.tangent, q.tangent) =
        manifold::transport(from.segment<4>(q.ambient), to.segment<4>(q.ambient));
  }
  return T;
}

int karcher_mean(const StateSpace& S, const Eigen::Ref<const Eigen::MatrixXd>& X,
                 const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd& m,
                 const Eigen::MatrixXd* logs_at_start) {
  const double total = w.sum();
  // The samples that move the mean: w_n >= kNegligibleWeight * total. The others add below
  // N 1e-30 max |Log| / total to a step, far under its rounding; an EM's responsibilities leave
  // about 45 % of them (the sleeve, K = 4), whose Logs were half of the M-step.
  const double cutoff = kNegligibleWeight * total;
  Eigen::Index active = 0;
  for (Eigen::Index n = 0; n < X.cols(); ++n) active += w[n] >= cutoff ? 1 : 0;
  const auto& quats = S.quaternion_parts();
  const auto nq = static_cast<Eigen::Index>(quats.size());
  // The active samples' quaternions as rows (structure of arrays, 4 rows per part) and weights.
  Eigen::MatrixXd Q(4 * nq, active);
  Eigen::VectorXd wa(active);
  for (Eigen::Index n = 0, c = 0; n < X.cols(); ++n) {
    if (w[n] < cutoff) continue;
    for (Eigen::Index p = 0; p < nq; ++p)
      Q.block<4, 1>(4 * p, c) = X.col(n).segment<4>(quats[static_cast<std::size_t>(p)].ambient);
    wa[c++] = w[n];
  }
  // Q's rows, contiguous.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Qr = Q;
  auto quat_sum = [&](Eigen::Index p, const Quat& mq) {
    return weighted_quat_log_sum(Qr.row(4 * p).data(), Qr.row(4 * p + 1).data(),
                                 Qr.row(4 * p + 2).data(), Qr.row(4 * p + 3).data(), wa.data(),
                                 active, mq);
  };
  // Step 1: every part. The Euclidean parts' step is their weighted mean's: after it they are
  // that mean, and a further step would only add its rounding, so the steps after it move the
  // quaternion parts alone (their Logs the only ones computed).
  Eigen::VectorXd step = Eigen::VectorXd::Zero(S.tangent()), next(S.ambient());
  if (logs_at_start != nullptr) {
    for (Eigen::Index n = 0; n < X.cols(); ++n)
      if (w[n] >= cutoff) step += w[n] * logs_at_start->col(n);
  } else {
    for (Eigen::Index n = 0; n < X.cols(); ++n) {
      if (w[n] < cutoff) continue;
      for (const auto& e : S.euclidean_parts())
        step.segment(e.tangent, e.size) +=
            w[n] * (X.col(n).segment(e.ambient, e.size) - m.segment(e.ambient, e.size));
    }
    for (Eigen::Index p = 0; p < nq; ++p)
      step.segment<3>(quats[static_cast<std::size_t>(p)].tangent) =
          quat_sum(p, m.segment<4>(quats[static_cast<std::size_t>(p)].ambient));
  }
  step /= total;
  S.exp(m, step, next);
  m = next;
  if (step.norm() < 1e-12 || nq == 0) return 1;
  Eigen::VectorXd qstep(3 * nq);
  int it = 2;
  for (; it <= 30; ++it) {
    for (Eigen::Index p = 0; p < nq; ++p)
      qstep.segment<3>(3 * p) =
          quat_sum(p, m.segment<4>(quats[static_cast<std::size_t>(p)].ambient)) / total;
    for (Eigen::Index p = 0; p < nq; ++p) {
      auto mq = m.segment<4>(quats[static_cast<std::size_t>(p)].ambient);
      mq = exp_at(mq, qstep.segment<3>(3 * p));
    }
    if (qstep.norm() < 1e-12) break;
  }
  return std::min(it, 30);
}

}  // namespace tpgmm::manifold
