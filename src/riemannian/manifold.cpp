// Quaternion algebra and the part-by-part Log, Exp and parallel transport of a state space.

#include "tpgmm/manifold.hpp"

#include <cmath>
#include <numbers>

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
  Eigen::MatrixXd Xa(X.rows(), active);
  Eigen::VectorXd wa(active);
  for (Eigen::Index n = 0, c = 0; n < X.cols(); ++n) {
    if (w[n] < cutoff) continue;
    Xa.col(c) = X.col(n);
    wa[c++] = w[n];
  }
  Eigen::VectorXd step(S.tangent()), next(S.ambient());
  int it = 0;
  for (it = 1; it <= 30; ++it) {
    if (it == 1 && logs_at_start != nullptr) {
      step.setZero();
      for (Eigen::Index n = 0; n < X.cols(); ++n)
        if (w[n] >= cutoff) step += w[n] * logs_at_start->col(n);
    } else {
      S.weighted_log_sum(m, Xa, wa, step);
    }
    step /= total;
    S.exp(m, step, next);
    m = next;
    if (step.norm() < 1e-12) break;
  }
  return it;
}

}  // namespace tpgmm::manifold
