// Situations for `tpgmm reproduce` without demonstrations: a time grid and frames from specs,
// points or a frames file.

#include <charconv>
#include <string>
#include <string_view>
#include <vector>

#include "detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/import.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

using namespace import_detail;

// ---- situations ---------------------------------------------------------------------------------

Eigen::VectorXd parse_time_grid(const std::string& text, const std::string& what) {
  const std::string where = what + " " + squote(text);
  std::vector<std::string_view> parts;
  std::string_view rest = trim(text);
  for (;;) {
    const auto colon = rest.find(':');
    parts.push_back(trim(rest.substr(0, colon)));
    if (colon == std::string_view::npos) break;
    rest = rest.substr(colon + 1);
  }
  if (parts.size() != 1 && parts.size() != 3) {
    fail(where, "expected T0:T1:T (T samples from T0 to T1, e.g. 0.01:2:200) or one time");
  }
  const double t0 = finite_number(parts[0], where + ": T0");
  if (parts.size() == 1) return Eigen::VectorXd::Constant(1, t0);
  const double t1 = finite_number(parts[1], where + ": T1");
  long long T = 0;
  const std::string_view n = parts[2];
  const auto [ptr, ec] = std::from_chars(n.data(), n.data() + n.size(), T);
  if (n.empty() || ec != std::errc() || ptr != n.data() + n.size() || T < 1 || T > 100000000) {
    fail(where, "T must be a whole number of samples between 1 and 1e8 (got " + squote(n) + ")");
  }
  if (T > 1 && !(t1 > t0)) fail(where, "T1 must be larger than T0");
  Eigen::VectorXd t(T);
  for (long long k = 0; k < T; ++k) {
    // The skill memory's uniform grid (src/io/skill_file.cpp): the same numbers, bit for bit.
    t[k] = T == 1 ? t0 : t0 + (t1 - t0) * static_cast<double>(k) / static_cast<double>(T - 1);
  }
  return t;
}

std::vector<Situation> make_situations(const Eigen::VectorXd& t, const FrameSources& sources,
                                       const std::string& name) {
  for (const auto& s : sources.specs) {
    if (s.needs_trajectory()) {
      fail("--frame " + squote(s.text), "a situation has no trajectory to take the " + s.label +
                                            " from; give the frame's points, e.g. " + s.label +
                                            "=x,y:towards=x2,y2");
    }
  }
  check_points_given(sources);
  std::vector<std::string> names;
  if (sources.has_points) {
    for (const auto& [n, p] : sources.points) names.push_back(n);
  } else if (sources.has_frames_file) {
    for (const auto& [n, f] : sources.frames_file) names.push_back(n);
  } else {
    names.push_back(name);
  }
  std::vector<Situation> out;
  const Eigen::MatrixXd none(0, 0);
  for (const auto& n : names) out.push_back({n, t, frames_for(n, none, -1, sources)});
  validate_situations(out);
  return out;
}

}  // namespace tpgmm
