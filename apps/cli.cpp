#include "cli.hpp"

#include <sstream>

#include "tpgmm/error.hpp"

namespace tpgmm::cli {

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string fmt(double v, int digits) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

void check_compatible(const Skill& skill, const std::vector<Demonstration>& demos,
                      const std::string& skill_path, const std::string& demos_path) {
  const auto& d = demos.front();
  if (d.dim() != skill.model.dim()) {
    throw InvalidInput(demos_path + ": dim " + std::to_string(d.dim()) +
                       " does not match the skill's dim " + std::to_string(skill.model.dim()) +
                       " (" + skill_path + ")");
  }
  if (d.frame_count() != skill.model.frames()) {
    throw InvalidInput(demos_path + ": " + std::to_string(d.frame_count()) +
                       " frames do not match the skill's " + std::to_string(skill.model.frames()) +
                       " (" + skill_path + ")");
  }
}

std::filesystem::path executable_dir() {
  std::error_code ec;
  const auto p = std::filesystem::canonical("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : p.parent_path();
}

std::filesystem::path find_resource(const std::filesystem::path& rel) {
  auto dir = executable_dir();
  for (int k = 0; k < 4 && !dir.empty(); ++k) {
    for (const auto& candidate : {dir / rel, dir / "share" / "tpgmm" / rel}) {
      if (std::filesystem::exists(candidate)) return candidate;
    }
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  return {};
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace tpgmm::cli
