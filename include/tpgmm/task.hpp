#pragma once
// A task a person defines for a planar skill: a list of P frames, each of a kind, and where its
// marker is. It says how a drawn stroke becomes a demonstration (its frames by Appendix A.1) and
// how the markers of a new situation become task parameters, so the studio, the tool and Python
// build the same frames from the same description. The description travels in the
// demonstrations file ("task", docs/FORMATS.md "Tasks").
//
// Kinds (frame j of a demonstration with samples y_1..y_T, or of a situation's markers):
//   point         A = I, b = the marker's position (the object frame of A.1);
//   oriented      A = R(angle), b = the marker's position: a pose the person sets;
//   stroke-start  A.1 at the first sample: b = y_1, A's first axis towards y_4 (`tpgmm import`'s
//                 start:3); in a situation, its marker's position and angle;
//   stroke-end    A.1 at the last sample: b = y_T, first axis towards y_{T-3} (end:3);
//   relative      b = frame `of`'s origin, first axis towards frame `towards`'s origin (e.g. at the
//                 object, oriented towards the goal); no marker of its own.

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/frame.hpp"
#include "tpgmm/import.hpp"

namespace tpgmm {

enum class TaskFrameKind { Point, Oriented, StrokeStart, StrokeEnd, Relative };

/// "point", "oriented", "stroke-start", "stroke-end", "relative".
const char* to_string(TaskFrameKind kind);
/// The inverse of to_string; InvalidInput naming `where` and the kinds otherwise.
TaskFrameKind parse_task_frame_kind(const std::string& text, const std::string& where);

struct TaskFrame {
  std::string name;
  TaskFrameKind kind = TaskFrameKind::Point;
  std::string of, towards;  ///< relative frames only: names of two other, non-relative frames
  /// Whether the frame has a marker (every kind but relative).
  bool has_marker() const { return kind != TaskFrameKind::Relative; }
  /// Whether its marker has an angle (oriented, stroke-start, stroke-end).
  bool has_angle() const {
    return kind == TaskFrameKind::Oriented || kind == TaskFrameKind::StrokeStart ||
           kind == TaskFrameKind::StrokeEnd;
  }
};

/// Limits of a task description: frames and a name's length.
inline constexpr std::size_t kTaskFramesMax = 8;
inline constexpr std::size_t kTaskNameMax = 32;

struct Task {
  std::vector<TaskFrame> frames;
  /// Index of the frame named `name`, or -1.
  Eigen::Index find(const std::string& name) const;
};

/// The paper's sweeping task (Appendix A.1): start (stroke-start), object (point), dustpan
/// (stroke-end); what the studio teaches by default.
Task sweeping_task();

/// 1..kTaskFramesMax frames; names non-empty, at most kTaskNameMax characters, unique; a relative
/// frame's `of` and `towards` name two distinct non-relative frames of the task, other kinds
/// leave them empty. InvalidInput prefixed by `where` otherwise.
void validate_task(const Task& task, const std::string& where);

/// Where a frame's marker is: position (2-D) and, for the kinds with one, the angle (radians) of
/// its first axis.
struct Marker {
  Eigen::Vector2d at = Eigen::Vector2d::Zero();
  double angle = 0.0;
};
using Markers = std::map<std::string, Marker>;

/// The task parameters of a situation: frame j from its marker (relative frames from the origins
/// of theirs). Every frame with a marker must have one in `markers`, finite; InvalidInput naming
/// `where` and the frame otherwise (also when a relative frame's two origins coincide).
std::vector<Frame> task_frames(const Task& task, const Markers& markers, const std::string& where);

/// The markers of a demonstration's (or situation's) frames (P frames of dim 2, the first sample
/// of a per-sample track): position b, angle of A's first column. InvalidInput when the frames do
/// not match the task.
Markers task_markers(const Task& task, const TaskParameters& frames, const std::string& where);

/// The frames of a trajectory (y: T × 2, T >= 4) by the task's kinds: stroke-start / stroke-end
/// by A.1 from its first / last samples (towards the sample 3 later / earlier), point / oriented
/// from `markers` (the others ignored), relative from those. InvalidInput naming `where` and the
/// frame (a trajectory that does not move at an end, a missing marker).
TaskParameters task_frames_of_trajectory(const Task& task,
                                         const Eigen::Ref<const Eigen::MatrixXd>& y,
                                         const Markers& markers, const std::string& where);

/// Markers from a points file's entry (`tpgmm import --task --points`): a point frame's is
/// [x, y], an oriented / stroke-start / stroke-end frame's [x, y, angle]; keys the task does not
/// have, or a relative frame's, are refused. Frames without a point get no marker.
Markers markers_from_points(const Task& task, const NamedPoints& points, const std::string& where);

/// A demonstration from a drawn stroke: points (N × 2) at times `time` (N, non-decreasing, any
/// unit). A point at the time of the one before is dropped (events of one frame); the person
/// presses before moving and stops before releasing, so the demonstration is the movement, from
/// the last still point at the start to the first still point at the end (at least 4 points,
/// length at least 1e-3). The movement is resampled by a cubic spline in time to `samples` (>= 10)
/// samples on t = 0..1; its frames are the task's: stroke-start / stroke-end from its samples,
/// point / oriented from `markers` (the others ignored), relative from those. InvalidInput for
/// bad shapes, non-finite values, a time going back, too short a movement, a missing marker.
Demonstration demonstration_from_stroke(const std::string& name,
                                        const Eigen::Ref<const Eigen::VectorXd>& time,
                                        const Eigen::Ref<const Eigen::MatrixXd>& points,
                                        const Task& task, const Markers& markers,
                                        Eigen::Index samples = 200);

// ---- JSON (docs/FORMATS.md "Tasks") -------------------------------------------------------------

/// {"frames": [{"name": ..., "kind": ..., ("of": ..., "towards": ...)}]}, validated.
Task parse_task(const std::string& text, const std::string& source);
std::string task_to_json(const Task& task);
/// {"NAME": {"at": [x, y], "angle": a}, ...}: a marker for every frame of `task` that has one
/// (angle required for the kinds with one); names the task does not have are refused.
Markers parse_markers(const std::string& text, const Task& task, const std::string& source);
std::string markers_to_json(const Task& task, const Markers& markers);

/// A task file: a task {"frames": [...]} or a demonstrations file with a "task".
Task parse_task_file(const std::string& text, const std::string& source);
Task read_task_file(const std::string& path);

/// The "task" of a demonstrations file, if it has one: validated, and its frames matching the
/// file's (P = the file's "frames", dim 2). InvalidInput naming the file otherwise.
std::optional<Task> parse_demonstrations_task(const std::string& text, const std::string& source);
std::optional<Task> read_demonstrations_task(const std::string& path);
/// demonstrations_to_json with the file's "task" (dim 2, P = the task's frames, checked).
std::string demonstrations_to_json(const std::vector<Demonstration>& demos, const Task& task);
void write_demonstrations(const std::string& path, const std::vector<Demonstration>& demos,
                          const Task& task);

}  // namespace tpgmm
