#pragma once
// The paper's tasks (§5, Appendix A): frames built from points, and seeded generators of
// demonstrations that look like what a person would show.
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
//
// The generators use std::mt19937_64 and their own conversion to doubles (53 high bits), so a
// seed gives the same demonstrations, bit for bit, on every platform.

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/frame.hpp"

namespace tpgmm {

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

/// Deterministic random numbers: std::mt19937_64 with a portable conversion to doubles.
class TaskRandom {
 public:
  explicit TaskRandom(std::uint64_t seed);
  double uniform();                      ///< [0, 1): the 53 high bits of one draw
  double uniform(double lo, double hi);  ///< [lo, hi)
  double sign();                         ///< -1 or +1
 private:
  std::mt19937_64 engine_;
};

/// A generated task: the demonstrations and which of them are learned, added, or distant.
struct TaskSet {
  std::string task;         ///< "sweeping", "grid" or "sleeve"
  std::string description;  ///< one paragraph: what the demonstrations are, units, frames
  std::uint64_t seed = 1;
  std::vector<Demonstration> demos;
  std::vector<std::string> learn;    ///< the existing model is fitted on these
  std::vector<std::string> add;      ///< added by the incremental techniques
  std::vector<std::string> distant;  ///< sleeve only: the distant task parameters (Fig. 15)

  /// The demonstrations with these names, in that order (InvalidInput if one is missing).
  std::vector<Demonstration> select(const std::vector<std::string>& names) const;
};

struct TaskOptions {
  std::uint64_t seed = 1;
  int samples = 200;  ///< T per demonstration (at least 20)
  void validate() const;
};

/// §5.1, Fig. 1: 2-D sweeping, start -> object -> dustpan, frames start / object / dustpan (A.1),
/// 10 demonstrations: demo01-06 learned, demo07-10 added.
TaskSet make_sweeping(const TaskOptions& options = {});
/// Fig. 5-6: start and dustpan fixed, the object on a 5 × 5 square; the inner 3 × 3 learned, the
/// outer 16 added.
TaskSet make_grid(const TaskOptions& options = {});
/// §5.2, Fig. 8-10, 15, A.2: dim 7 (position + quaternion), frames hand / elbow / shoulder;
/// 4 arm-front (learned), 4 arm-back (added), 3 with distant task parameters.
TaskSet make_sleeve(const TaskOptions& options = {});

/// "sweeping", "grid" or "sleeve" (InvalidInput otherwise).
TaskSet make_task(const std::string& name, const TaskOptions& options = {});
std::vector<std::string> task_names();

/// The demonstrations file of docs/FORMATS.md with two extra top-level keys that readers ignore:
/// "source" (the generator and seed) and "groups" {"learn", "add", "distant"} (names).
std::string task_to_json(const TaskSet& set);

}  // namespace tpgmm
