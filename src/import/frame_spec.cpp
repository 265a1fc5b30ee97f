// Frame specs (--frame start, end:N, NAME=POINT[:towards=POINT][:q=QUATERNION]) and the points
// files their @KEY points are read from.

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

using namespace import_detail;

bool FrameSpec::needs_points() const {
  return at.from_points() || (has_towards && towards.from_points()) || (has_q && q.from_points());
}

namespace {

bool valid_label(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '_' || c == '-' || c == '.';
  });
}

PointSource parse_point(std::string_view s, const std::string& label, const std::string& where) {
  s = trim(s);
  PointSource p;
  if (!s.empty() && s.front() == '@') {
    p.key = s.size() == 1 ? label : std::string(s.substr(1));
    if (!valid_label(p.key)) fail(where, squote(s) + " is not @KEY (letters, digits, _ - .)");
    return p;
  }
  const auto parts = split_fields(s);
  p.value.resize(static_cast<Eigen::Index>(parts.size()));
  for (std::size_t k = 0; k < parts.size(); ++k) {
    p.value[static_cast<Eigen::Index>(k)] =
        finite_number(parts[k], where + ": coordinate " + std::to_string(k + 1));
  }
  return p;
}

constexpr const char* kSpecGrammar =
    "expected start[:N], end[:N] or NAME=POINT[:towards=POINT][:q=QUATERNION], POINT being "
    "numbers (0.3,0.4) or @KEY of --points (e.g. start, end:5, object=0.3,0.4, object=@object, "
    "hand=@hand:towards=@elbow:q=@q)";

}  // namespace

FrameSpec parse_frame_spec(const std::string& text) {
  const std::string where = "--frame " + squote(text);
  const std::string_view s = trim(text);
  if (s.empty()) fail(where, "is empty; " + std::string(kSpecGrammar));
  FrameSpec spec;
  spec.text = std::string(s);
  const auto eq = s.find('=');
  if (eq == std::string_view::npos) {
    const auto colon = s.find(':');
    const std::string_view head = trim(s.substr(0, colon));
    if (head != "start" && head != "end") fail(where, kSpecGrammar);
    spec.kind = head == "start" ? FrameSpec::Kind::Start : FrameSpec::Kind::End;
    spec.label = std::string(head);
    if (colon != std::string_view::npos) {
      const std::string_view n = trim(s.substr(colon + 1));
      long long v = 0;
      const auto [ptr, ec] = std::from_chars(n.data(), n.data() + n.size(), v);
      if (n.empty() || ec != std::errc() || ptr != n.data() + n.size() || v < 1 || v > 1000000000) {
        fail(where, "N of " + spec.label +
                        ":N must be a whole number of samples, at least 1 (got " + squote(n) + ")");
      }
      spec.offset = static_cast<Eigen::Index>(v);
    }
    return spec;
  }
  spec.kind = FrameSpec::Kind::Point;
  spec.label = std::string(trim(s.substr(0, eq)));
  if (!valid_label(spec.label)) {
    fail(where, "NAME before '=' must be letters, digits, _ - . (got " + squote(spec.label) +
                    "); " + kSpecGrammar);
  }
  std::string_view rest = s.substr(eq + 1);
  std::vector<std::string_view> parts;
  for (;;) {
    const auto colon = rest.find(':');
    parts.push_back(trim(rest.substr(0, colon)));
    if (colon == std::string_view::npos) break;
    rest = rest.substr(colon + 1);
  }
  if (parts[0].empty()) fail(where, "no point after '='; " + std::string(kSpecGrammar));
  spec.at = parse_point(parts[0], spec.label, where);
  for (std::size_t k = 1; k < parts.size(); ++k) {
    const std::string_view part = parts[k];
    const auto peq = part.find('=');
    const std::string_view key = trim(part.substr(0, peq));
    if (peq == std::string_view::npos || (key != "towards" && key != "q")) {
      fail(where,
           "unknown part " + squote(part) + " (after the point: towards=POINT, q=QUATERNION)");
    }
    const bool towards = key == "towards";
    if ((towards && spec.has_towards) || (!towards && spec.has_q))
      fail(where, squote(key) + " is given twice");
    PointSource p = parse_point(part.substr(peq + 1), spec.label, where + ": " + std::string(key));
    if (towards) {
      spec.towards = std::move(p);
      spec.has_towards = true;
    } else {
      spec.q = std::move(p);
      spec.has_q = true;
    }
  }
  return spec;
}

// ---- points files -------------------------------------------------------------------------------

PointsByDemo parse_points(const std::string& text, const std::string& source) {
  using json = nlohmann::ordered_json;
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    const std::string what = e.what();
    const auto pos = what.find("] ");
    fail(source, "not valid JSON (truncated or malformed): " +
                     (pos == std::string::npos ? what : what.substr(pos + 2)));
  }
  if (!root.is_object()) {
    fail(source, "expected a JSON object {\"demo name\": {\"object\": [x, y], ...}, ...}");
  }
  if (root.empty()) fail(source, "no demonstrations: the object is empty");
  PointsByDemo out;
  for (const auto& [demo, points] : root.items()) {
    const std::string where = source + ": demo " + squote(demo);
    if (!points.is_object()) fail(where, "expected an object of named points {\"object\": [x, y]}");
    NamedPoints named;
    for (const auto& [key, value] : points.items()) {
      const std::string pw = where + ": point " + squote(key);
      if (!value.is_array() || value.empty()) fail(pw, "expected a non-empty array of numbers");
      Eigen::VectorXd v(static_cast<Eigen::Index>(value.size()));
      for (std::size_t k = 0; k < value.size(); ++k) {
        const json& x = value[k];
        if (!x.is_number()) fail(pw + "[" + std::to_string(k + 1) + "]", "expected a number");
        v[static_cast<Eigen::Index>(k)] = x.get<double>();
        if (!std::isfinite(v[static_cast<Eigen::Index>(k)]))
          fail(pw + "[" + std::to_string(k + 1) + "]", "is not a finite number");
      }
      named.emplace_back(key, std::move(v));
    }
    out.emplace_back(demo, std::move(named));
  }
  return out;
}

PointsByDemo read_points(const std::string& path) {
  return parse_points(read_text_file(path), path);
}

}  // namespace tpgmm
