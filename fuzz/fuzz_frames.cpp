// libFuzzer target: the frame-spec parser (tpgmm::parse_frame_spec) and the points-file parser
// (tpgmm::parse_points), and what consumes them (build_frame through add_frames and
// make_situations). One target with a selector byte rather than two: both are small text grammars
// that only matter together (a spec's @KEY reads a points file), so one corpus can grow specs
// against points, and one 15-minute run covers both.
//
// Input: byte 0 selects, the rest is text.
//   even: up to 6 frame specs, one a line. All parsed (InvalidInput for any: rejected); then the
//         specs build the frames of one demonstration of dim 2, 3 and 7 (T = 12, a curve that
//         moves at both ends) with a fixed points file, and of situations from the point specs.
//   odd:  a points file. Parsed; then every demonstration of it becomes a situation whose one
//         frame is its first point (`f=@KEY`).
// Contract checked: the parsers and builders return or throw tpgmm::InvalidInput; any other
// exception, a crash, a sanitizer report or a leak is a finding. What they accept must pass the
// library's own validation (add_frames and make_situations validate what they build: a finding
// there would be an uncaught exception of another type or a frame set that validate_* refuses),
// a spec's text must parse again to the same spec, and a points file must write back (JSON,
// %.17g) and read again to the same names and values.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fuzz_util.hpp"
#include "tpgmm/demonstration.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"
#include "tpgmm/io.hpp"

namespace {

using ordered_json = nlohmann::ordered_json;

[[noreturn]] void finding(const std::string& what) { tpgmm::fuzz::finding("fuzz_frames", what); }

// One demonstration "a" of dim D: a curve that moves at both ends; for D = 7 columns 4-7 are a
// unit quaternion.
tpgmm::Demonstration curve(Eigen::Index D) {
  tpgmm::Demonstration d;
  d.name = "a";
  const Eigen::Index T = 12;
  d.t = Eigen::VectorXd::LinSpaced(T, 0.0, 1.0);
  d.y.resize(T, D);
  for (Eigen::Index k = 0; k < T; ++k) {
    const double s = d.t[k];
    for (Eigen::Index c = 0; c < D; ++c)
      d.y(k, c) = std::sin(1.3 * s * static_cast<double>(c + 1)) + s;
    if (D == 7) d.y.row(k).tail(4) << 0.0, 0.0, std::sin(0.5 * s), std::cos(0.5 * s);
  }
  return d;
}

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index k = 0;
  for (double x : v) out[k++] = x;
  return out;
}

// The points of "a" and "b": keys of every size a spec may ask for.
tpgmm::PointsByDemo fixed_points() {
  tpgmm::NamedPoints p = {{"object", vec({0.3, 0.4})},    {"target", vec({-0.2, 0.9})},
                          {"p3", vec({0.1, 0.2, 0.3})},   {"elbow", vec({0.5, -0.1, 0.7})},
                          {"hand", vec({0.2, 0.2, 0.2})}, {"q", vec({0.0, 0.0, 0.0, 1.0})},
                          {"zero", vec({0.0, 0.0})},      {"one", vec({1.0})}};
  tpgmm::NamedPoints b = p;
  for (auto& [k, v] : b) v *= 0.5;
  return {{"a", p}, {"b", b}};
}

void same_spec(const tpgmm::FrameSpec& s) {
  const tpgmm::FrameSpec again = tpgmm::parse_frame_spec(s.text);
  if (again.kind != s.kind || again.label != s.label || again.offset != s.offset ||
      again.has_towards != s.has_towards || again.has_q != s.has_q || again.at.key != s.at.key ||
      again.at.value != s.at.value || again.needs_points() != s.needs_points()) {
    finding("spec '" + s.text + "' parses again to another spec");
  }
}

void specs(const std::string& text) {
  std::vector<tpgmm::FrameSpec> list;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto nl = text.find('\n', pos);
    const std::string line = text.substr(pos, nl == std::string::npos ? nl : nl - pos);
    pos = nl == std::string::npos ? text.size() + 1 : nl + 1;
    if (list.size() == 6) return;
    try {
      list.push_back(tpgmm::parse_frame_spec(line));
    } catch (const tpgmm::InvalidInput&) {
      return;
    }
    same_spec(list.back());
  }
  tpgmm::FrameSources sources;
  sources.specs = list;
  sources.has_points = true;
  sources.points = fixed_points();
  sources.points_source = "points.json";
  for (Eigen::Index D : {2, 3, 7}) {
    std::vector<tpgmm::Demonstration> demos = {curve(D)};
    try {
      tpgmm::add_frames(demos, sources);  // validates what it builds
    } catch (const tpgmm::InvalidInput&) {
      continue;
    }
    if (demos[0].frame_count() != static_cast<Eigen::Index>(list.size()))
      finding("add_frames built another number of frames than specs");
    tpgmm::validate_demonstrations(demos);  // throws (uncaught: a finding) if not valid
  }
  try {
    const auto s = tpgmm::make_situations(Eigen::VectorXd::LinSpaced(5, 0.0, 1.0), sources);
    if (s.size() != 2) finding("make_situations: not one situation per points entry");
    tpgmm::validate_situations(s);
  } catch (const tpgmm::InvalidInput&) {
  }
}

void points(const std::string& text) {
  tpgmm::PointsByDemo pts;
  try {
    pts = tpgmm::parse_points(text, "points.json");
  } catch (const tpgmm::InvalidInput&) {
    return;
  }
  if (pts.empty()) finding("accepted a points file without demonstrations");
  ordered_json j = ordered_json::object();
  for (const auto& [demo, named] : pts) {
    ordered_json o = ordered_json::object();
    for (const auto& [key, v] : named) {
      if (v.size() == 0 || !v.allFinite()) finding("an empty or non-finite point");
      o[key] = std::vector<double>(v.data(), v.data() + v.size());
    }
    j[demo] = o;
  }
  const auto back = tpgmm::parse_points(j.dump(), "round trip");
  bool same = back.size() == pts.size();
  for (std::size_t m = 0; same && m < pts.size(); ++m) {
    same = back[m].first == pts[m].first && back[m].second.size() == pts[m].second.size();
    for (std::size_t k = 0; same && k < pts[m].second.size(); ++k) {
      same = back[m].second[k].first == pts[m].second[k].first &&
             back[m].second[k].second.size() == pts[m].second[k].second.size() &&
             back[m].second[k].second == pts[m].second[k].second;
    }
  }
  if (!same) finding("the points round trip changed the points");
  // Situations from the first demonstration's first point.
  if (pts.front().second.empty()) return;
  tpgmm::FrameSources sources;
  try {
    sources.specs = {tpgmm::parse_frame_spec("f=@" + pts.front().second.front().first)};
  } catch (const tpgmm::InvalidInput&) {
    return;  // a key that is not a label
  }
  sources.has_points = true;
  sources.points = pts;
  sources.points_source = "points.json";
  try {
    const auto s = tpgmm::make_situations(Eigen::VectorXd::LinSpaced(3, 0.0, 1.0), sources);
    if (s.size() != pts.size()) finding("make_situations: not one situation per points entry");
    tpgmm::validate_situations(s);
  } catch (const tpgmm::InvalidInput&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] % 2 == 0) {
    specs(text);
  } else {
    points(text);
  }
  return 0;
}
