#pragma once
// Task parameters: reference frames given in spatial form, global = A * local + b, and the
// frames built from points of the paper's Appendix A.
//
// Frames from points (Appendix A), as this library reads it:
//   * Two points p1 (the task parameter's position) and p2 (a second point: for the simulated
//     tasks the trajectory sample 3 samples away from p1, for the sleeve the elbow, Table 1).
//   * v1 = (p2 - p1) / |p2 - p1|, the direction towards p2 ("the orientation of p1 regarding p2").
//   * v2 = the unit normal of p2 - p1: in 2-D v1 turned by +90 degrees, [-v1y, v1x]; in 3-D the
//     horizontal normal e_z x v1 / |e_z x v1| (the end-effector was held perpendicular to the
//     ground, §5.2); if p2 - p1 is within 8 degrees of vertical, e_y x v1 is used instead.
//   * v3 = v1 x v2 (3-D only), so A = [v1 v2 (v3)] is orthonormal with det A = +1.
//   * b = p1 (eq. 19). The object frame (A.1) and the elbow frame (A.2) have A = I.
//   * A.2 (eq. 20-21): the state is [x y z qx qy qz qw] (dim 7); A = blockdiag(R, I_4) with R the
//     3-D rotation above, b = [p1; q] with q the end-effector's orientation quaternion when the
//     parameter was recorded. Time is never transformed (docs/ALGORITHMS.md), so eq. 18/21's
//     leading 1 and eq. 20's t are implicit.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace tpgmm {

/// One reference frame in spatial form: A (D × D), b (D). Inside the model it acts on the
/// (1+D) vector [t; y] as blockdiag(1, A) and [0; b]; time is never transformed.
struct Frame {
  Eigen::MatrixXd A;  ///< D × D, invertible
  Eigen::VectorXd b;  ///< D

  bool operator==(const Frame& other) const;
};

/// One task parameter over a demonstration: a single Frame when it is constant, or one Frame per
/// time sample when it moves (time-varying task parameter).
struct FrameTrack {
  std::vector<Frame> samples;  ///< size 1 (constant) or T (per sample)

  FrameTrack() = default;
  explicit FrameTrack(Frame constant) : samples{std::move(constant)} {}
  explicit FrameTrack(std::vector<Frame> per_sample) : samples(std::move(per_sample)) {}

  bool is_constant() const { return samples.size() == 1; }
  /// The frame at sample n (the single frame when constant).
  const Frame& at(Eigen::Index n) const {
    return samples[is_constant() ? 0 : static_cast<std::size_t>(n)];
  }
  bool operator==(const FrameTrack& other) const { return samples == other.samples; }
};

/// The P task parameters of one demonstration or reproduction.
using TaskParameters = std::vector<FrameTrack>;

/// Checks P tracks of D-dimensional frames, each constant or with T samples: shapes, finite values,
/// A invertible (reciprocal condition number above 1e-12). `where` prefixes every message,
/// e.g. "demo 'demo03'"; frames are numbered from 1 in messages.
void validate_task_parameters(const TaskParameters& frames, Eigen::Index dim, Eigen::Index P,
                              Eigen::Index T, const std::string& where);

/// Orientation matrix [v1 v2 (v3)] of Appendix A for 2-D or 3-D points (p1 != p2).
Eigen::MatrixXd orientation_from_points(const Eigen::Ref<const Eigen::VectorXd>& p1,
                                        const Eigen::Ref<const Eigen::VectorXd>& p2);

/// A.1 frame: A = orientation_from_points(p1, p2), b = p1 (D = 2 or 3).
Frame frame_from_points(const Eigen::Ref<const Eigen::VectorXd>& p1,
                        const Eigen::Ref<const Eigen::VectorXd>& p2);

/// The object (A.1) / elbow (A.2) frame of a position: A = I, b = p1.
Frame identity_frame(const Eigen::Ref<const Eigen::VectorXd>& p1);

/// A.1 frame of a trajectory sample: p1 = y.row(index), p2 = y.row(index + offset) (offset may be
/// negative, e.g. -3 for the last sample). y is T × D (D = 2 or 3).
Frame frame_from_trajectory(const Eigen::Ref<const Eigen::MatrixXd>& y, Eigen::Index index,
                            Eigen::Index offset = 3);

/// A.2 frame (eq. 20-21) for a position-plus-quaternion state of dim 7:
/// A = blockdiag(orientation_from_points(p1, p2), I_4), b = [p1; q] (q = [qx qy qz qw]).
Frame pose_frame_from_points(const Eigen::Ref<const Eigen::VectorXd>& p1,
                             const Eigen::Ref<const Eigen::VectorXd>& p2,
                             const Eigen::Ref<const Eigen::VectorXd>& q);
/// A.2 elbow frame: A = I_7, b = [p1; q].
Frame pose_identity_frame(const Eigen::Ref<const Eigen::VectorXd>& p1,
                          const Eigen::Ref<const Eigen::VectorXd>& q);

}  // namespace tpgmm
