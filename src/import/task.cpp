// Tasks a person defines (include/tpgmm/task.hpp): their check, the frames of a situation from
// its markers, the markers of a demonstration, and a drawn stroke made a demonstration (the
// movement trimmed, resampled by a spline, its frames by Appendix A.1 from the task's kinds).

#include "tpgmm/task.hpp"

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "tpgmm/error.hpp"
#include "tpgmm/spline.hpp"

namespace tpgmm {

namespace {

constexpr struct {
  TaskFrameKind kind;
  const char* name;
} kKinds[] = {{TaskFrameKind::Point, "point"},
              {TaskFrameKind::Oriented, "oriented"},
              {TaskFrameKind::StrokeStart, "stroke-start"},
              {TaskFrameKind::StrokeEnd, "stroke-end"},
              {TaskFrameKind::Relative, "relative"}};

// A.1's second point: the sample 3 away from the stroke's first / last (as `tpgmm generate
// sweeping` and `tpgmm import`'s start / end take them).
constexpr Eigen::Index kStrokeOffset = 3;

std::string quoted(const std::string& s) { return "'" + s + "'"; }

std::string frame_where(const std::string& where, const TaskFrame& f) {
  return where + ": frame " + quoted(f.name);
}

Frame oriented_frame(const Marker& m) {
  Frame f;
  f.A.resize(2, 2);
  const double c = std::cos(m.angle), s = std::sin(m.angle);
  f.A << c, -s, s, c;
  f.b = m.at;
  return f;
}

const Marker& marker_of(const Markers& markers, const TaskFrame& f, const std::string& where) {
  const auto it = markers.find(f.name);
  if (it == markers.end()) throw InvalidInput(frame_where(where, f) + " has no marker");
  if (!it->second.at.allFinite() || !std::isfinite(it->second.angle)) {
    throw InvalidInput(frame_where(where, f) + ": its marker is not finite");
  }
  return it->second;
}

// The relative frames from the origins of the others (already set in `frames`).
void set_relative_frames(const Task& task, std::vector<Frame>& frames, const std::string& where) {
  for (std::size_t j = 0; j < task.frames.size(); ++j) {
    const TaskFrame& f = task.frames[j];
    if (f.kind != TaskFrameKind::Relative) continue;
    const Eigen::Vector2d from = frames[static_cast<std::size_t>(task.find(f.of))].b;
    const Eigen::Vector2d to = frames[static_cast<std::size_t>(task.find(f.towards))].b;
    if (!((to - from).norm() > 1e-12)) {
      throw InvalidInput(frame_where(where, f) + ": the origins of " + quoted(f.of) + " and " +
                         quoted(f.towards) + " coincide, so it has no orientation");
    }
    frames[j] = frame_from_points(from, to);
  }
}

}  // namespace

const char* to_string(TaskFrameKind kind) {
  for (const auto& k : kKinds) {
    if (k.kind == kind) return k.name;
  }
  return "?";
}

TaskFrameKind parse_task_frame_kind(const std::string& text, const std::string& where) {
  std::string names;
  for (const auto& k : kKinds) {
    if (text == k.name) return k.kind;
    names += (names.empty() ? "" : ", ") + std::string(k.name);
  }
  throw InvalidInput(where + ": unknown kind " + quoted(text) + " (kinds: " + names + ")");
}

Eigen::Index Task::find(const std::string& name) const {
  for (std::size_t j = 0; j < frames.size(); ++j) {
    if (frames[j].name == name) return static_cast<Eigen::Index>(j);
  }
  return -1;
}

Task sweeping_task() {
  return {{{"start", TaskFrameKind::StrokeStart, {}, {}},
           {"object", TaskFrameKind::Point, {}, {}},
           {"dustpan", TaskFrameKind::StrokeEnd, {}, {}}}};
}

void validate_task(const Task& task, const std::string& where) {
  if (task.frames.empty() || task.frames.size() > kTaskFramesMax) {
    throw InvalidInput(where + ": a task has 1 to " + std::to_string(kTaskFramesMax) +
                       " frames, got " + std::to_string(task.frames.size()));
  }
  std::set<std::string> names;
  for (std::size_t j = 0; j < task.frames.size(); ++j) {
    const TaskFrame& f = task.frames[j];
    const std::string at = where + ": frame " + std::to_string(j + 1);
    if (f.name.empty() || f.name.size() > kTaskNameMax) {
      throw InvalidInput(at + ": a name has 1 to " + std::to_string(kTaskNameMax) +
                         " characters, got " + std::to_string(f.name.size()));
    }
    if (!names.insert(f.name).second) {
      throw InvalidInput(at + ": the name " + quoted(f.name) + " is used twice");
    }
  }
  for (const TaskFrame& f : task.frames) {
    if (f.kind != TaskFrameKind::Relative) {
      if (!f.of.empty() || !f.towards.empty()) {
        throw InvalidInput(frame_where(where, f) + ": only a relative frame has \"of\" and " +
                           "\"towards\" (this one is " + to_string(f.kind) + ")");
      }
      continue;
    }
    for (const std::string* ref : {&f.of, &f.towards}) {
      const char* role = ref == &f.of ? "of" : "towards";
      const Eigen::Index k = task.find(*ref);
      if (k < 0) {
        throw InvalidInput(frame_where(where, f) + ": \"" + role + "\" names no frame of the " +
                           "task, got " + quoted(*ref));
      }
      if (!task.frames[static_cast<std::size_t>(k)].has_marker()) {
        throw InvalidInput(frame_where(where, f) + ": \"" + role + "\" names " + quoted(*ref) +
                           ", which is relative itself (it must be a frame with a marker)");
      }
    }
    if (f.of == f.towards) {
      throw InvalidInput(frame_where(where, f) + ": \"of\" and \"towards\" name the same frame " +
                         quoted(f.of));
    }
  }
}

std::vector<Frame> task_frames(const Task& task, const Markers& markers, const std::string& where) {
  validate_task(task, where + ": task");
  std::vector<Frame> frames(task.frames.size());
  for (std::size_t j = 0; j < task.frames.size(); ++j) {
    const TaskFrame& f = task.frames[j];
    if (!f.has_marker()) continue;
    const Marker& m = marker_of(markers, f, where);
    frames[j] = f.has_angle() ? oriented_frame(m) : identity_frame(m.at);
  }
  set_relative_frames(task, frames, where);
  return frames;
}

Markers task_markers(const Task& task, const TaskParameters& frames, const std::string& where) {
  if (frames.size() != task.frames.size()) {
    throw InvalidInput(where + ": " + std::to_string(frames.size()) + " frames, the task has " +
                       std::to_string(task.frames.size()));
  }
  Markers out;
  for (std::size_t j = 0; j < frames.size(); ++j) {
    const TaskFrame& f = task.frames[j];
    if (!f.has_marker()) continue;
    if (frames[j].samples.empty() || frames[j].samples.front().b.size() != 2 ||
        frames[j].samples.front().A.rows() != 2 || frames[j].samples.front().A.cols() != 2) {
      throw InvalidInput(frame_where(where, f) + ": a task's frames are 2-D");
    }
    const Frame& first = frames[j].samples.front();
    Marker m;
    m.at = first.b;
    if (f.has_angle()) m.angle = std::atan2(first.A(1, 0), first.A(0, 0));
    out[f.name] = m;
  }
  return out;
}

TaskParameters task_frames_of_trajectory(const Task& task,
                                         const Eigen::Ref<const Eigen::MatrixXd>& y,
                                         const Markers& markers, const std::string& where) {
  validate_task(task, where + ": task");
  const Eigen::Index T = y.rows();
  if (y.cols() != 2 || T < kStrokeOffset + 1) {
    throw InvalidInput(
        where + ": a task's trajectory is T x 2 with T >= " + std::to_string(kStrokeOffset + 1) +
        ", got " + std::to_string(T) + " x " + std::to_string(y.cols()));
  }
  std::vector<Frame> frames(task.frames.size());
  for (std::size_t j = 0; j < task.frames.size(); ++j) {
    const TaskFrame& f = task.frames[j];
    if (f.kind == TaskFrameKind::StrokeStart || f.kind == TaskFrameKind::StrokeEnd) {
      const bool start = f.kind == TaskFrameKind::StrokeStart;
      const Eigen::Index k = start ? 0 : T - 1, offset = start ? kStrokeOffset : -kStrokeOffset;
      if (!((y.row(k + offset) - y.row(k)).norm() > 0.0)) {
        throw InvalidInput(where + ": the trajectory does not move at its " +
                           (start ? "start" : "end") + " (frame " + quoted(f.name) + ")");
      }
      frames[j] = frame_from_trajectory(y, k, offset);
    } else if (f.has_marker()) {
      const Marker& m = marker_of(markers, f, where);
      frames[j] = f.has_angle() ? oriented_frame(m) : identity_frame(m.at);
    }
  }
  set_relative_frames(task, frames, where);
  TaskParameters out;
  for (auto& f : frames) out.push_back(FrameTrack(std::move(f)));
  return out;
}

Markers markers_from_points(const Task& task, const NamedPoints& points, const std::string& where) {
  Markers out;
  for (const auto& [key, v] : points) {
    const Eigen::Index j = task.find(key);
    if (j < 0) {
      std::string names;
      for (const auto& f : task.frames) names += (names.empty() ? "" : ", ") + f.name;
      throw InvalidInput(where + ": point " + quoted(key) + " names no frame of the task (its " +
                         "frames: " + names + ")");
    }
    const TaskFrame& f = task.frames[static_cast<std::size_t>(j)];
    if (!f.has_marker()) {
      throw InvalidInput(where + ": point " + quoted(key) + " is a relative frame's, which has " +
                         "no marker");
    }
    const Eigen::Index n = f.has_angle() ? 3 : 2;
    if (v.size() != n || !v.allFinite()) {
      throw InvalidInput(where + ": point " + quoted(key) + " (" + to_string(f.kind) +
                         ") must be " + (n == 3 ? "[x, y, angle]" : "[x, y]") +
                         " of finite numbers, got " + std::to_string(v.size()) + " numbers");
    }
    Marker m;
    m.at = v.head<2>();
    if (n == 3) m.angle = v(2);
    out[key] = m;
  }
  return out;
}

Demonstration demonstration_from_stroke(const std::string& name,
                                        const Eigen::Ref<const Eigen::VectorXd>& time,
                                        const Eigen::Ref<const Eigen::MatrixXd>& points,
                                        const Task& task, const Markers& markers,
                                        Eigen::Index samples) {
  const std::string where = "stroke " + quoted(name);
  validate_task(task, where + ": task");
  if (points.cols() != 2 || points.rows() != time.size()) {
    throw InvalidInput(where + ": points must be N x 2 with N times, got " +
                       std::to_string(points.rows()) + " x " + std::to_string(points.cols()) +
                       " and " + std::to_string(time.size()) + " times");
  }
  if (samples < 10) {
    throw InvalidInput(where + ": samples must be at least 10, got " + std::to_string(samples));
  }
  // Points in drawing order; a point at the time of the one before is dropped, a time that goes
  // back is an error.
  std::vector<double> times;
  std::vector<Eigen::Vector2d> xy;
  for (Eigen::Index k = 0; k < time.size(); ++k) {
    const std::string at = where + ": point " + std::to_string(k + 1);
    if (!std::isfinite(time(k)) || !points.row(k).allFinite()) {
      throw InvalidInput(at + " is not finite");
    }
    if (!times.empty() && time(k) < times.back()) {
      throw InvalidInput(at + ": its time goes back (" + std::to_string(time(k)) + " after " +
                         std::to_string(times.back()) + ")");
    }
    if (!times.empty() && time(k) == times.back()) continue;
    times.push_back(time(k));
    xy.emplace_back(points(k, 0), points(k, 1));
  }
  // The movement: from the last still point at the start to the first still point at the end.
  std::size_t first = 0, last = xy.size();
  while (first + 1 < xy.size() && xy[first + 1] == xy[first]) ++first;
  while (last > first + 1 && xy[last - 1] == xy[last - 2]) --last;
  const auto n = static_cast<Eigen::Index>(last - first);
  if (n < 4) {
    throw InvalidInput(where + ": a stroke needs at least 4 points at distinct times while " +
                       "moving, got " + std::to_string(n));
  }
  Eigen::VectorXd s(n);
  Eigen::MatrixXd moving(n, 2);
  double length = 0.0;
  for (Eigen::Index k = 0; k < n; ++k) {
    s(k) = times[first + static_cast<std::size_t>(k)] - times[first];
    moving.row(k) = xy[first + static_cast<std::size_t>(k)].transpose();
    if (k > 0) length += (moving.row(k) - moving.row(k - 1)).norm();
  }
  if (length < 1e-3) {
    throw InvalidInput(where + ": the stroke is " + std::to_string(length) +
                       " long; draw a path (at least 0.001)");
  }
  Demonstration d;
  d.name = name;
  d.y = resample_spline(s, moving, samples);
  d.t = Eigen::VectorXd::LinSpaced(samples, 0.0, 1.0);
  d.frames = task_frames_of_trajectory(task, d.y, markers, where);
  validate_demonstration(d, 2, static_cast<Eigen::Index>(task.frames.size()));
  return d;
}

}  // namespace tpgmm
