#pragma once
// The manifold operations of the Riemannian TP-GMM on states [t; y] with y in a product of
// Euclidean blocks and unit quaternions (docs/ALGORITHMS.md, "Orientation on the manifold").
//
// S^3 carries the round metric of the unit sphere in R^4 (the geodesic distance between q and p
// is arccos |q . p|, half the angle of the rotation between them; q and -q are one rotation).
// A tangent vector at a base quaternion m is written in three coordinates by right translation to
// the identity: u = vec(V ⊗ m^-1). This is an isometry, so covariances in these coordinates are
// covariances on the sphere, and:
//   Log_m(q) = log(q ⊗ m^-1), the sign of q ⊗ m^-1 chosen with w >= 0 (the nearer of q, -q);
//   Exp_m(u) = exp(u) ⊗ m, with exp(u) = [sin|u| u/|u|, cos|u|];
//   parallel transport along the geodesic from m to p (u = Log_m(p)) rotates the coordinates by
//   R(exp(u/2)), the rotation by the angle |u| about u (the bi-invariant metric of the group S^3).

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "tpgmm/space.hpp"

namespace tpgmm::manifold {

using Quat = Eigen::Vector4d;  ///< [qx qy qz qw]

/// The Hamilton product a ⊗ b (inline: the EM's Log maps run it per sample, component, frame).
inline Quat quat_mul(const Quat& a, const Quat& b) {
  Quat r;
  r[0] = a[3] * b[0] + b[3] * a[0] + (a[1] * b[2] - a[2] * b[1]);
  r[1] = a[3] * b[1] + b[3] * a[1] + (a[2] * b[0] - a[0] * b[2]);
  r[2] = a[3] * b[2] + b[3] * a[2] + (a[0] * b[1] - a[1] * b[0]);
  r[3] = a[3] * b[3] - (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
  return r;
}
inline Quat quat_conj(const Quat& q) { return {-q[0], -q[1], -q[2], q[3]}; }  ///< q^-1, unit q
Eigen::Matrix3d rotation_matrix(
    const Quat& q);  ///< R(q) of a unit q: R(q) v = vec(q ⊗ [v,0] ⊗ q^-1)
/// The 4 × 4 matrix L(a) with L(a) q = a ⊗ q.
Eigen::Matrix4d left_matrix(const Quat& a);
/// (atan(x) / x - 1) / z for z = x^2, |x| <= 0.66: Cephes' rational P4/Q5, for a double or a
/// vector of them (the two-sample Logs of manifold.cpp: the same operations, so the same bits).
template <class T>
inline T atan_ratio(T z) {
  constexpr double P0 = -8.750608600031904122785e-01, P1 = -1.615753718733365076637e+01,
                   P2 = -7.500855792314704667340e+01, P3 = -1.228866684490136173410e+02,
                   P4 = -6.485021904942025371773e+01, Q0 = 2.485846490142306297962e+01,
                   Q1 = 1.650270098316988542046e+02, Q2 = 4.328810604912902668951e+02,
                   Q3 = 4.853903996359136964868e+02, Q4 = 1.945506571482613964425e+02;
  const T num = (((P0 * z + P1) * z + P2) * z + P3) * z + P4;
  const T den = ((((z + Q0) * z + Q1) * z + Q2) * z + Q3) * z + Q4;
  return num / den;
}
/// atan2(s, w) / s with s = sqrt(s2), for w >= 0 and s2 + w^2 = 1 (a unit quaternion's vector
/// part squared and its scalar part): the factor of quat_log, with its limit 1/w at s = 0. Cephes'
/// atan (rational P4/Q5 on [0, 0.66] with its two reductions), within 1.6 ulp of the exact value
/// (measured, 4e6 angles over [0, pi/2]; glibc's atan2 / s: 1.3 ulp); below 0.66 w no square
/// root (the common case near a mean). It replaced glibc's atan2, 31 % of the manifold EM.
inline double log_factor(double s2, double w) {
  auto ratio = [](double z) { return atan_ratio(z); };
  auto atan_small = [&](double x) {
    const double z = x * x;
    return x + x * (z * ratio(z));
  };
  if (s2 <= 0.4356 * (w * w)) {  // s / w <= 0.66: atan(x) / s = (1 + z ratio(z)) / w
    const double z = s2 / (w * w);
    return (1.0 + z * ratio(z)) / w;
  }
  constexpr double kPi2 = 1.57079632679489661923, kPi4 = 0.78539816339744830962;
  constexpr double kMoreBits = 6.123233995736765886130e-17;  // pi / 2 - kPi2
  constexpr double kTan3Pi8 = 2.41421356237309504880;
  const double s = std::sqrt(s2);
  const double angle = s > kTan3Pi8 * w ? kPi2 - atan_small(w / s) + kMoreBits
                                        : kPi4 + atan_small((s - w) / (s + w)) + 0.5 * kMoreBits;
  return angle / s;
}
/// log of a unit quaternion at the identity, sign chosen so that |u| = arccos |w| <= pi/2.
inline Eigen::Vector3d quat_log(const Quat& r_in) {
  // q and -q are one rotation: take the representative with w >= 0, so the geodesic is the
  // shorter one and |u| = arccos|w| <= pi/2.
  const Quat r = r_in[3] < 0.0 ? Quat(-r_in) : r_in;
  const Eigen::Vector3d v = r.head<3>();
  return log_factor(v.squaredNorm(), r[3]) * v;
}
Quat quat_exp(const Eigen::Vector3d& u);
inline Eigen::Vector3d log_at(const Quat& m, const Quat& q) {
  return quat_log(quat_mul(q, quat_conj(m)));
}
inline Quat exp_at(const Quat& m, const Eigen::Vector3d& u) { return quat_mul(quat_exp(u), m); }
/// Parallel transport of tangent coordinates from T_from to T_to along their geodesic.
Eigen::Matrix3d transport(const Quat& from, const Quat& to);
/// [v]x, the cross-product matrix: [v]x w = v x w.
Eigen::Matrix3d cross_matrix(const Eigen::Vector3d& v);
/// S^3's left Jacobian: exp(u + du) = exp(J_l(u) du) ⊗ exp(u) to first order. exp(u) is the
/// rotation by 2|u| about u, so this is SO(3)'s left Jacobian at phi = 2u:
/// I + (1 - cos|phi|) / |phi|^2 [phi]x + (|phi| - sin|phi|) / |phi|^3 [phi]x^2.
Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& u);
/// Its inverse, I - [phi]x / 2 + (1 / |phi|^2 - (1 + cos|phi|) / (2 |phi| sin|phi|)) [phi]x^2 at
/// phi = 2u: log(exp(e) ⊗ exp(u)) = u + J_l(u)^-1 e to first order. So Log_m(q) moves by
/// J_l^-1(Log_m(q)) e when q moves to Exp_q(e), and by -J_l^-1(-Log_m(q)) e when m moves to
/// Exp_m(e). Valid for |u| < pi/2 (a rotation of less than pi), where Log's sign choice puts it.
Eigen::Matrix3d left_jacobian_inverse(const Eigen::Vector3d& u);
/// The geodesic angle in degrees between the rotations of two quaternions (normalised first):
/// 2 arccos |q̂ . p̂|.
double rotation_angle_deg(const Quat& q, const Quat& p);

/// The state [t; y]: time (Euclidean, variable 0) followed by the parts of `space`. Ambient
/// vectors have 1 + D entries, tangent vectors 1 + d. Log, Exp and transport act part by part:
/// on Euclidean parts they are x - m, m + u and the identity.
class StateSpace {
 public:
  explicit StateSpace(const Space& space);
  const Space& space() const { return space_; }
  Eigen::Index ambient() const { return ambient_; }
  Eigen::Index tangent() const { return tangent_; }
  void log(const Eigen::Ref<const Eigen::VectorXd>& m, const Eigen::Ref<const Eigen::VectorXd>& x,
           Eigen::Ref<Eigen::VectorXd> u) const;
  void exp(const Eigen::Ref<const Eigen::VectorXd>& m, const Eigen::Ref<const Eigen::VectorXd>& u,
           Eigen::Ref<Eigen::VectorXd> x) const;
  /// The (1+d) × (1+d) block-diagonal transport from T_from to T_to.
  Eigen::MatrixXd transport(const Eigen::Ref<const Eigen::VectorXd>& from,
                            const Eigen::Ref<const Eigen::VectorXd>& to) const;
  /// Offsets of the quaternion parts in ambient and tangent vectors (including time).
  struct QuatPart {
    Eigen::Index ambient, tangent;
  };
  const std::vector<QuatPart>& quaternion_parts() const { return quats_; }
  /// Euclidean blocks: (ambient offset, tangent offset, size), time included as the first.
  struct EuclidPart {
    Eigen::Index ambient, tangent, size;
  };
  const std::vector<EuclidPart>& euclidean_parts() const { return euclids_; }
  /// Log_m of every column of X into the columns of U (tangent × X.cols()), as log() does one.
  /// The pose state [t; R3; S3] (1+D = 8, 1+d = 7) has a fixed-size kernel.
  void log_columns(const Eigen::Ref<const Eigen::VectorXd>& m,
                   const Eigen::Ref<const Eigen::MatrixXd>& X, Eigen::Ref<Eigen::MatrixXd> U) const;
  /// sum_n w_n Log_m(x_n) over the columns of X with w_n != 0, summed in column order.
  void weighted_log_sum(const Eigen::Ref<const Eigen::VectorXd>& m,
                        const Eigen::Ref<const Eigen::MatrixXd>& X,
                        const Eigen::Ref<const Eigen::VectorXd>& w,
                        Eigen::Ref<Eigen::VectorXd> sum) const;

 private:
  Space space_;
  Eigen::Index ambient_ = 1, tangent_ = 1;
  std::vector<QuatPart> quats_;
  std::vector<EuclidPart> euclids_;
  bool pose_ = false;  // [t; R3; S3]: time and R3 one Euclidean block of 4, then one quaternion
};

/// Weights below this fraction of their sum are left out of karcher_mean's sums.
inline constexpr double kNegligibleWeight = 1e-30;

/// Weighted Karcher (Fréchet) mean of the columns of X ((1+D) ambient × N: each sample contiguous)
/// with weights w, by
/// Gauss-Newton from `start`: m <- Exp_m(sum w_n Log_m(x_n) / sum w) until the step's norm is
/// below 1e-12 or after 30 steps, over the samples with w_n >= kNegligibleWeight sum w. Returns the
/// number of steps. `logs_at_start`, when given, are Log_start of X's columns already computed (the
/// E-step's, tangent × N): the first step reads them instead of recomputing them. After the first
/// step the Euclidean parts are their weighted mean (one step is exact there), so the later steps
/// move the quaternion parts alone and their stop rule reads the quaternion parts' step.
int karcher_mean(const StateSpace& S, const Eigen::Ref<const Eigen::MatrixXd>& X,
                 const Eigen::Ref<const Eigen::VectorXd>& w, Eigen::VectorXd& m,
                 const Eigen::MatrixXd* logs_at_start = nullptr);

}  // namespace tpgmm::manifold
