#include "tpgmm/frame.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <numbers>

#include "tpgmm/error.hpp"

namespace tpgmm {

bool Frame::operator==(const Frame& other) const {
  return A.rows() == other.A.rows() && A.cols() == other.A.cols() && b.size() == other.b.size() &&
         A == other.A && b == other.b;
}

namespace {

void validate_frame(const Frame& f, Eigen::Index dim, const std::string& where) {
  if (f.A.rows() != dim || f.A.cols() != dim) {
    throw InvalidInput(where + ": A is " + shape_text(f.A.rows(), f.A.cols()) + ", expected " +
                       shape_text(dim, dim));
  }
  if (f.b.size() != dim) {
    throw InvalidInput(where + ": b has " + std::to_string(f.b.size()) + " entries, expected " +
                       std::to_string(dim));
  }
  if (!f.A.allFinite()) throw InvalidInput(where + ": A has a non-finite entry");
  if (!f.b.allFinite()) throw InvalidInput(where + ": b has a non-finite entry");
  // A singular A would make the local data X = A^{-1}(xi - b) meaningless.
  const double scale = f.A.cwiseAbs().maxCoeff();
  if (scale == 0.0) throw InvalidInput(where + ": A is singular (all zeros)");
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(f.A / scale);
  const double rcond = lu.rcond();
  if (!(rcond > 0.0)) {  // exactly singular: Eigen's estimate is then 0 or NaN
    throw InvalidInput(where +
                       ": A is singular (it has no inverse: its rows are linearly dependent)");
  }
  if (!(rcond > 1e-12)) {
    throw InvalidInput(where +
                       ": A is singular to working precision (reciprocal condition number " +
                       number_text(rcond) + ", below 1e-12)");
  }
}

}  // namespace

void validate_task_parameters(const TaskParameters& frames, Eigen::Index dim, Eigen::Index P,
                              Eigen::Index T, const std::string& where) {
  if (static_cast<Eigen::Index>(frames.size()) != P) {
    throw InvalidInput(where + ": has " + std::to_string(frames.size()) + " frames, expected " +
                       std::to_string(P));
  }
  for (std::size_t j = 0; j < frames.size(); ++j) {
    const auto& track = frames[j];
    const std::string fw = where + " frame " + std::to_string(j + 1);
    const auto n = static_cast<Eigen::Index>(track.samples.size());
    if (n != 1 && n != T) {
      throw InvalidInput(fw + ": has " + std::to_string(n) + " samples, expected 1 (constant) or " +
                         std::to_string(T) + " (one per time sample)");
    }
    for (Eigen::Index k = 0; k < n; ++k) {
      const Frame& f = track.samples[static_cast<std::size_t>(k)];
      // A sample equal to the one before (a frame written per sample) passed its checks already.
      if (k > 0 && f == track.samples[static_cast<std::size_t>(k - 1)]) continue;
      validate_frame(f, dim, n == 1 ? fw : fw + " sample " + std::to_string(k + 1));
    }
  }
}

namespace {

constexpr double kPi = std::numbers::pi;

Eigen::VectorXd unit(const Eigen::VectorXd& v, const std::string& what) {
  const double n = v.norm();
  if (!(n > 1e-12) || !std::isfinite(n)) {
    throw InvalidInput(what + ": the two points coincide (|p2 - p1| = " + std::to_string(n) + ")");
  }
  return v / n;
}

}  // namespace

// ---- frames from points (Appendix A) -----------------------------------------------------------

Eigen::MatrixXd orientation_from_points(const Eigen::Ref<const Eigen::VectorXd>& p1,
                                        const Eigen::Ref<const Eigen::VectorXd>& p2) {
  if (p1.size() != p2.size() || (p1.size() != 2 && p1.size() != 3)) {
    throw InvalidInput("orientation_from_points: p1 and p2 must both have 2 or 3 entries (got " +
                       std::to_string(p1.size()) + " and " + std::to_string(p2.size()) + ")");
  }
  if (!p1.allFinite() || !p2.allFinite()) {
    throw InvalidInput("orientation_from_points: a point has a non-finite entry");
  }
  const Eigen::VectorXd v1 = unit(p2 - p1, "orientation_from_points");
  if (p1.size() == 2) {
    Eigen::MatrixXd A(2, 2);
    A << v1[0], -v1[1], v1[1], v1[0];  // [v1 v2], v2 = v1 turned by +90 degrees
    return A;
  }
  const Eigen::Vector3d a = v1;
  // The horizontal normal, unless p2 - p1 is (nearly) vertical.
  const Eigen::Vector3d ref = std::abs(a.z()) > std::cos(8.0 * kPi / 180.0)
                                  ? Eigen::Vector3d::UnitY()
                                  : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d v2 = ref.cross(a).normalized();
  const Eigen::Vector3d v3 = a.cross(v2);
  Eigen::MatrixXd A(3, 3);
  A.col(0) = a;
  A.col(1) = v2;
  A.col(2) = v3;
  return A;
}

Frame frame_from_points(const Eigen::Ref<const Eigen::VectorXd>& p1,
                        const Eigen::Ref<const Eigen::VectorXd>& p2) {
  return Frame{orientation_from_points(p1, p2), p1};
}

Frame identity_frame(const Eigen::Ref<const Eigen::VectorXd>& p1) {
  if (p1.size() < 1 || !p1.allFinite())
    throw InvalidInput("identity_frame: p1 must be finite and non-empty");
  return Frame{Eigen::MatrixXd::Identity(p1.size(), p1.size()), p1};
}

Frame frame_from_trajectory(const Eigen::Ref<const Eigen::MatrixXd>& y, Eigen::Index index,
                            Eigen::Index offset) {
  const Eigen::Index other = index + offset;
  if (index < 0 || index >= y.rows() || other < 0 || other >= y.rows() || offset == 0) {
    throw InvalidInput("frame_from_trajectory: samples " + std::to_string(index) + " and " +
                       std::to_string(other) + " must be distinct and within the " +
                       std::to_string(y.rows()) + " samples");
  }
  return frame_from_points(y.row(index).transpose(), y.row(other).transpose());
}

namespace {
void check_pose_args(const Eigen::Ref<const Eigen::VectorXd>& p1,
                     const Eigen::Ref<const Eigen::VectorXd>& q, const char* fn) {
  if (p1.size() != 3 || q.size() != 4) {
    throw InvalidInput(std::string(fn) + ": p1 must have 3 entries and q 4 ([qx qy qz qw]); got " +
                       std::to_string(p1.size()) + " and " + std::to_string(q.size()));
  }
  if (!p1.allFinite() || !q.allFinite()) throw InvalidInput(std::string(fn) + ": non-finite entry");
}
}  // namespace

Frame pose_frame_from_points(const Eigen::Ref<const Eigen::VectorXd>& p1,
                             const Eigen::Ref<const Eigen::VectorXd>& p2,
                             const Eigen::Ref<const Eigen::VectorXd>& q) {
  check_pose_args(p1, q, "pose_frame_from_points");
  Frame f{Eigen::MatrixXd::Identity(7, 7), Eigen::VectorXd(7)};
  f.A.topLeftCorner(3, 3) = orientation_from_points(p1, p2);
  f.b << p1, q;
  return f;
}

Frame pose_identity_frame(const Eigen::Ref<const Eigen::VectorXd>& p1,
                          const Eigen::Ref<const Eigen::VectorXd>& q) {
  check_pose_args(p1, q, "pose_identity_frame");
  Frame f{Eigen::MatrixXd::Identity(7, 7), Eigen::VectorXd(7)};
  f.b << p1, q;
  return f;
}

}  // namespace tpgmm
