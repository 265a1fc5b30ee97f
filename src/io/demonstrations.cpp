// The demonstrations format of docs/FORMATS.md ("tpgmm.demonstrations") and the same file read
// as situations (entries without "y"), plus the --frames file of `tpgmm import`. Every reader
// checks types, shapes, finiteness and ranges and names the file, the demonstration or frame and
// the field in its message.

#include <cmath>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "../demonstration_trust.hpp"
#include "json.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

using namespace io_detail;

// ---- demonstrations ---------------------------------------------------------------------------

namespace {

// The optional "space" of a demonstrations file: names of parts whose entries add up to D.
Space parse_space_field(const json& root, Eigen::Index D, const std::string& source) {
  const auto it = root.find("space");
  if (it == root.end()) return {};
  const json& a = array(*it, source + ": space");
  std::vector<std::string> names;
  for (const auto& n : a) {
    if (!n.is_string())
      fail(source + ": space", std::string("expected strings, got ") + type_name(n));
    names.push_back(n.get<std::string>());
  }
  const Space sp = parse_space(names, source + ": space");
  if (sp.ambient_dim() != D) {
    fail(source + ": space", "its parts have " + std::to_string(sp.ambient_dim()) +
                                 " entries, dim is " + std::to_string(D));
  }
  return sp;
}

// The header of a demonstrations or situations file: D and P.
std::pair<Eigen::Index, Eigen::Index> demonstrations_header(const json& root,
                                                            const std::string& source) {
  check_header(root, "tpgmm.demonstrations", kDemonstrationsVersion, source);
  const std::int64_t D = integer(field(root, "dim", source), source + ": dim");
  const std::int64_t P = integer(field(root, "frames", source), source + ": frames");
  if (D < 1 || D > 1000)
    fail(source + ": dim", "must be between 1 and 1000 (got " + std::to_string(D) + ")");
  if (P < 1 || P > 1000)
    fail(source + ": frames", "must be between 1 and 1000 (got " + std::to_string(P) + ")");
  return {D, P};
}

// t non-empty, finite and strictly increasing (validate_time_axis, the check of a
// demonstration's time), frames valid: what a situation must be.
void check_situation(const Situation& s, Eigen::Index D, Eigen::Index P) {
  const std::string where = "demo '" + s.name + "'";
  validate_time_axis(s.t, where);
  validate_task_parameters(s.frames, D, P, s.t.size(), where);
}

}  // namespace

void validate_situations(const std::vector<Situation>& list) {
  if (list.empty()) throw InvalidInput("no situations: the list is empty");
  const Eigen::Index D = list.front().dim(), P = list.front().frame_count();
  if (P < 1) throw InvalidInput("demo '" + list.front().name + "': needs at least one frame");
  if (D < 1) throw InvalidInput("demo '" + list.front().name + "': dim must be at least 1");
  std::set<std::string> names;
  for (const auto& s : list) {
    check_situation(s, D, P);
    if (!names.insert(s.name).second) throw InvalidInput("demo '" + s.name + "': name used twice");
  }
}

namespace {

// The entries of a demonstrations file. With `situations`, an entry may lack "y" (its y is then
// left empty, 0 x 0) and the set is checked as situations; otherwise a missing "y" is refused
// with a message that says what such a file is.
std::vector<Demonstration> parse_entries(const std::string& text, const std::string& source,
                                         bool situations) {
  const json root = parse_json(text, source);
  const auto [D, P] = demonstrations_header(root, source);
  const json& list = array(field(root, "demos", source), source + ": demos");
  if (list.empty()) fail(source, "no demonstrations: 'demos' is empty");
  const Space space = parse_space_field(root, D, source);
  std::vector<Demonstration> demos;
  for (std::size_t m = 0; m < list.size(); ++m) {
    const json& d = list[m];
    const std::string where = demo_where(source, d, m);
    Demonstration demo;
    const json& name = field(d, "name", where);
    if (!name.is_string())
      fail(where + ": name", std::string("expected a string, got ") + type_name(name));
    demo.name = name.get<std::string>();
    demo.t = vector(field(d, "t", where), -1, where + ": t");
    const auto y_it = d.find("y");
    const bool has_y = y_it != d.end();
    if (!has_y && !situations) {
      fail(where, "no \"y\" (a situations file: only tpgmm reproduce reads it)");
    }
    if (has_y) demo.y = matrix(*y_it, demo.t.size(), D, where + ": y");
    demo.space = space;
    // q and -q are one rotation: one hemisphere per demonstration, continuous in time.
    if (has_y && space.has_quaternion()) make_quaternions_continuous(space, demo.y);
    demo.frames = task_parameters(field(d, "frames", where), D, P, where);
    try {
      if (has_y) {
        validate_demonstration(demo, D, P);
      } else {
        check_situation({demo.name, demo.t, demo.frames}, D, P);
      }
    } catch (const InvalidInput& e) {
      throw InvalidInput(source + ": " + e.what());
    }
    demos.push_back(std::move(demo));
  }
  try {
    if (situations) {
      std::set<std::string> names;
      for (const auto& d : demos) {
        if (!names.insert(d.name).second)
          throw InvalidInput("demo '" + d.name + "': name used twice");
      }
    } else {
      validate_demonstration_set(demos);  // each one was validated above
    }
  } catch (const InvalidInput& e) {
    throw InvalidInput(source + ": " + e.what());
  }
  return demos;
}

}  // namespace

std::vector<Demonstration> parse_demonstrations(const std::string& text,
                                                const std::string& source) {
  return parse_entries(text, source, false);
}

std::vector<Demonstration> read_demonstrations(const std::string& path) {
  return parse_demonstrations(read_text_file(path), path);
}

ValidatedDemonstrations parse_validated_demonstrations(const std::string& text,
                                                       const std::string& source) {
  // parse_entries has validated every entry and then the set (validate_demonstration_set).
  return detail::DemonstrationsTrust::still_valid(parse_entries(text, source, false));
}

ValidatedDemonstrations read_validated_demonstrations(const std::string& path) {
  return parse_validated_demonstrations(read_text_file(path), path);
}

std::string frames_to_json(const TaskParameters& frames) { return to_json(frames).dump(); }

json io_detail::demonstrations_json(const std::vector<Demonstration>& demos) {
  validate_demonstrations(demos);
  json list = json::array();
  for (const auto& d : demos) {
    list.push_back({{"name", d.name},
                    {"t", to_json(d.t)},
                    {"y", to_json(d.y)},
                    {"frames", to_json(d.frames)}});
  }
  json root = {{"format", "tpgmm.demonstrations"},
               {"version", kDemonstrationsVersion},
               {"dim", demos.front().dim()},
               {"frames", demos.front().frame_count()},
               {"demos", std::move(list)}};
  if (demos.front().space.declared()) root["space"] = demos.front().space.names();
  return root;
}

std::string demonstrations_to_json(const std::vector<Demonstration>& demos) {
  return demonstrations_json(demos).dump(1) + "\n";
}

void write_demonstrations(const std::string& path, const std::vector<Demonstration>& demos) {
  write_file_atomic(path, demonstrations_to_json(demos));
}

// ---- situations and frames files --------------------------------------------------------------

Situation situation_of(const Demonstration& demo) { return {demo.name, demo.t, demo.frames}; }

std::vector<Situation> parse_situations(const std::string& text, const std::string& source) {
  std::vector<Situation> out;
  for (auto& d : parse_entries(text, source, true)) {
    out.push_back({std::move(d.name), std::move(d.t), std::move(d.frames)});
  }
  return out;
}

std::vector<Situation> read_situations(const std::string& path) {
  return parse_situations(read_text_file(path), path);
}

std::string situations_to_json(const std::vector<Situation>& situations) {
  validate_situations(situations);
  json list = json::array();
  for (const auto& s : situations) {
    list.push_back({{"name", s.name}, {"t", to_json(s.t)}, {"frames", to_json(s.frames)}});
  }
  json root = {{"format", "tpgmm.demonstrations"},
               {"version", kDemonstrationsVersion},
               {"dim", situations.front().dim()},
               {"frames", situations.front().frame_count()},
               {"demos", std::move(list)}};
  return root.dump(1) + "\n";
}

void write_situations(const std::string& path, const std::vector<Situation>& situations) {
  write_file_atomic(path, situations_to_json(situations));
}

FramesByDemo parse_frames_file(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  FramesByDemo out;
  if (root.is_object() && root.contains("format") && root["format"].is_string()) {
    for (auto& s : parse_situations(text, source)) out.emplace_back(s.name, std::move(s.frames));
    return out;
  }
  if (!root.is_object()) {
    fail(source,
         std::string("expected a JSON object {\"demo name\": [frames]}, got ") + type_name(root));
  }
  if (root.empty()) fail(source, "no demonstrations: the object is empty");
  for (const auto& [name, frames] : root.items()) {
    const std::string where = source + ": demo '" + name + "'";
    array(frames, where + ": frames");
    TaskParameters tp;
    for (std::size_t f = 0; f < frames.size(); ++f) {
      // D is checked against the demonstration the frames are given to; here only that A is
      // square with b of the same size.
      const std::string fw = where + " frame " + std::to_string(f + 1);
      FrameTrack track = frame_track(frames[f], -1, fw);
      for (std::size_t k = 0; k < track.samples.size(); ++k) {
        const Frame& fr = track.samples[k];
        const std::string sw =
            track.samples.size() == 1 ? fw : fw + " sample " + std::to_string(k + 1);
        if (fr.A.rows() != fr.A.cols() || fr.A.rows() != fr.b.size() || fr.b.size() < 1) {
          fail(sw, "A is " + shape_text(fr.A.rows(), fr.A.cols()) + " and b has " +
                       std::to_string(fr.b.size()) + " entries; expected D x D and D");
        }
      }
      tp.push_back(std::move(track));
    }
    out.emplace_back(name, std::move(tp));
  }
  return out;
}

FramesByDemo read_frames_file(const std::string& path) {
  return parse_frames_file(read_text_file(path), path);
}

}  // namespace tpgmm
