// Tasks and markers as JSON (docs/FORMATS.md "Tasks"), and the "task" of a demonstrations file.
// Every reader checks types and names the source, the frame and the field in its message.

#include <cmath>
#include <string>
#include <vector>

#include "json.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/task.hpp"

namespace tpgmm {

using namespace io_detail;

namespace {

std::string string_field(const json& obj, const char* name, const std::string& where) {
  const json& v = field(obj, name, where);
  if (!v.is_string())
    fail(where + ": " + name, std::string("expected a string, got ") + type_name(v));
  return v.get<std::string>();
}

Task task_of(const json& j, const std::string& where) {
  if (!j.is_object()) fail(where, std::string("expected an object, got ") + type_name(j));
  const json& list = array(field(j, "frames", where), where + ": frames");
  Task task;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string at = where + ": frame " + std::to_string(i + 1);
    const json& f = list[i];
    if (!f.is_object()) fail(at, std::string("expected an object, got ") + type_name(f));
    TaskFrame frame;
    frame.name = string_field(f, "name", at);
    frame.kind = parse_task_frame_kind(string_field(f, "kind", at), at + ": kind");
    if (frame.kind == TaskFrameKind::Relative) {
      frame.of = string_field(f, "of", at);
      frame.towards = string_field(f, "towards", at);
    } else if (f.contains("of") || f.contains("towards")) {
      fail(at, std::string("only a relative frame has \"of\" and \"towards\" (this one is ") +
                   to_string(frame.kind) + ")");
    }
    task.frames.push_back(std::move(frame));
  }
  validate_task(task, where);
  return task;
}

json task_json(const Task& task) {
  json frames = json::array();
  for (const auto& f : task.frames) {
    json j = {{"name", f.name}, {"kind", to_string(f.kind)}};
    if (f.kind == TaskFrameKind::Relative) {
      j["of"] = f.of;
      j["towards"] = f.towards;
    }
    frames.push_back(std::move(j));
  }
  return {{"frames", std::move(frames)}};
}

}  // namespace

Task parse_task(const std::string& text, const std::string& source) {
  return task_of(parse_json(text, source), source);
}

std::string task_to_json(const Task& task) {
  validate_task(task, "task");
  return task_json(task).dump();
}

Markers parse_markers(const std::string& text, const Task& task, const std::string& source) {
  const json root = parse_json(text, source);
  if (!root.is_object()) fail(source, std::string("expected an object, got ") + type_name(root));
  Markers out;
  for (const auto& [name, m] : root.items()) {
    const std::string where = source + ": " + name;
    const Eigen::Index j = task.find(name);
    if (j < 0) {
      std::string names;
      for (const auto& f : task.frames) names += (names.empty() ? "" : ", ") + f.name;
      fail(where, "the task has no frame of this name (its frames: " + names + ")");
    }
    const TaskFrame& f = task.frames[static_cast<std::size_t>(j)];
    if (!f.has_marker()) fail(where, "the frame is relative: it has no marker of its own");
    if (!m.is_object()) fail(where, std::string("expected an object, got ") + type_name(m));
    Marker marker;
    marker.at = vector(field(m, "at", where), 2, where + ": at");
    if (f.has_angle()) {
      marker.angle = number(field(m, "angle", where), where + ": angle");
    } else if (m.contains("angle")) {
      number(m["angle"], where + ": angle");  // a point's angle is not used, but must be a number
    }
    out[name] = marker;
  }
  return out;
}

std::string markers_to_json(const Task& task, const Markers& markers) {
  json out = json::object();
  for (const auto& f : task.frames) {
    const auto it = markers.find(f.name);
    if (!f.has_marker() || it == markers.end()) continue;
    json m = {{"at", to_json(Eigen::VectorXd(it->second.at))}};
    if (f.has_angle()) m["angle"] = it->second.angle;
    out[f.name] = std::move(m);
  }
  return out.dump();
}

Task parse_task_file(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  if (root.is_object() && root.contains("format")) {
    auto task = parse_demonstrations_task(text, source);
    if (!task) fail(source, "this demonstrations file has no \"task\"");
    return *task;
  }
  return task_of(root, source);
}

Task read_task_file(const std::string& path) { return parse_task_file(read_text_file(path), path); }

std::optional<Task> parse_demonstrations_task(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  if (!root.is_object()) fail(source, std::string("expected an object, got ") + type_name(root));
  const auto it = root.find("task");
  if (it == root.end() || it->is_null()) return std::nullopt;
  Task task = task_of(*it, source + ": task");
  const std::int64_t P = integer(field(root, "frames", source), source + ": frames");
  const std::int64_t D = integer(field(root, "dim", source), source + ": dim");
  if (D != 2 || P != static_cast<std::int64_t>(task.frames.size())) {
    fail(source + ": task", "its " + std::to_string(task.frames.size()) +
                                " frames of dim 2 do not match the file's " + std::to_string(P) +
                                " frames of dim " + std::to_string(D));
  }
  return task;
}

std::optional<Task> read_demonstrations_task(const std::string& path) {
  return parse_demonstrations_task(read_text_file(path), path);
}

std::string demonstrations_to_json(const std::vector<Demonstration>& demos, const Task& task) {
  validate_task(task, "task");
  json root = demonstrations_json(demos);
  if (root["dim"] != 2 || root["frames"] != task.frames.size()) {
    throw InvalidInput("task: its " + std::to_string(task.frames.size()) +
                       " frames of dim 2 do not match the demonstrations' " +
                       root["frames"].dump() + " frames of dim " + root["dim"].dump());
  }
  root["task"] = task_json(task);
  return root.dump(1) + "\n";
}

void write_demonstrations(const std::string& path, const std::vector<Demonstration>& demos,
                          const Task& task) {
  write_file_atomic(path, demonstrations_to_json(demos, task));
}

}  // namespace tpgmm
