#include "cli.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <iostream>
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

void check_compatible(Eigen::Index dim, Eigen::Index frames,
                      const std::vector<Demonstration>& demos, const std::string& skill_path,
                      const std::string& demos_path) {
  const auto& d = demos.front();
  if (d.dim() != dim) {
    throw InvalidInput(demos_path + ": dim " + std::to_string(d.dim()) +
                       " does not match the skill's dim " + std::to_string(dim) + " (" +
                       skill_path + ")");
  }
  if (d.frame_count() != frames) {
    throw InvalidInput(demos_path + ": " + std::to_string(d.frame_count()) +
                       " frames do not match the skill's " + std::to_string(frames) + " (" +
                       skill_path + ")");
  }
}

std::filesystem::path executable_dir() {
  std::error_code ec;
  const auto p = std::filesystem::canonical("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : p.parent_path();
}

// The source tree this tool was configured from (root CMakeLists.txt); empty when the compile
// definition is absent (the fuzz targets compile this file without it).
#ifndef TPGMM_SOURCE_DIR
#define TPGMM_SOURCE_DIR ""
#endif
namespace {
// Read through a volatile pointer so that the path stays one string in the binary (a short
// literal is otherwise folded into instructions): tests/studio/test_studio_static.py overwrites
// it in a copy of the tool to see the message when no place has the file.
const char* volatile source_dir = TPGMM_SOURCE_DIR;
}  // namespace

std::vector<std::filesystem::path> resource_places(const std::filesystem::path& rel) {
  std::vector<std::filesystem::path> places;
  const auto add = [&places](const std::filesystem::path& p) {
    if (std::find(places.begin(), places.end(), p) == places.end()) places.push_back(p);
  };
  auto dir = executable_dir();
  for (int k = 0; k < 4 && !dir.empty(); ++k) {
    add(dir / rel);
    add(dir / "share" / "tpgmm" / rel);
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  const std::string source = source_dir;
  if (!source.empty()) add(std::filesystem::path(source) / rel);
  return places;
}

std::filesystem::path find_resource(const std::filesystem::path& rel) {
  for (const auto& p : resource_places(rel)) {
    std::error_code ec;
    if (std::filesystem::exists(p, ec)) return p;
  }
  return {};
}

std::string resource_places_text(const std::filesystem::path& rel) {
  std::string text;
  for (const auto& p : resource_places(rel)) text += (text.empty() ? "" : ", ") + p.string();
  return text;
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

namespace {

std::string in_quotes(const std::string& s) { return "\"" + s + "\""; }

// The whole text as a long / a finite double, or nothing.
bool parse_long(const std::string& text, long& out) {
  if (text.empty()) return false;
  std::size_t used = 0;
  try {
    out = std::stol(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == text.size();
}

bool parse_double(const std::string& text, double& out) {
  if (text.empty()) return false;
  std::size_t used = 0;
  try {
    out = std::stod(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == text.size() && std::isfinite(out);
}

std::string number_words(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

CLI::Validator positive_integer() {
  return CLI::Validator(
      [](std::string& v) -> std::string {
        long x = 0;
        if (parse_long(v, x) && x >= 1) return {};
        return "must be a positive integer, got " + in_quotes(v);
      },
      "POSITIVE INTEGER");
}

CLI::Validator positive_integer_or(std::string word) {
  return CLI::Validator(
      [word](std::string& v) -> std::string {
        long x = 0;
        if (v == word || (parse_long(v, x) && x >= 1)) return {};
        return "must be a positive integer or " + word + ", got " + in_quotes(v);
      },
      "POSITIVE INTEGER or " + word);
}

CLI::Validator non_negative_integer() {
  return CLI::Validator(
      [](std::string& v) -> std::string {
        long x = 0;
        if (parse_long(v, x) && x >= 0) return {};
        return "must be an integer >= 0, got " + in_quotes(v);
      },
      "INTEGER >= 0");
}

CLI::Validator integer_in(long lo, long hi) {
  return CLI::Validator(
      [lo, hi](std::string& v) -> std::string {
        long x = 0;
        if (parse_long(v, x) && x >= lo && x <= hi) return {};
        return "must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi) +
               ", got " + in_quotes(v);
      },
      "INTEGER in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

CLI::Validator non_negative_number() {
  return CLI::Validator(
      [](std::string& v) -> std::string {
        double x = 0;
        if (parse_double(v, x) && x >= 0.0) return {};
        return "must be a finite number >= 0, got " + in_quotes(v);
      },
      "NUMBER >= 0");
}

CLI::Validator positive_number() {
  return CLI::Validator(
      [](std::string& v) -> std::string {
        double x = 0;
        if (parse_double(v, x) && x > 0.0) return {};
        return "must be a finite number > 0, got " + in_quotes(v);
      },
      "NUMBER > 0");
}

CLI::Validator number_in(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& v) -> std::string {
        double x = 0;
        if (parse_double(v, x) && x >= lo && x <= hi) return {};
        return "must be a number from " + number_words(lo) + " to " + number_words(hi) + ", got " +
               in_quotes(v);
      },
      "NUMBER in [" + number_words(lo) + ", " + number_words(hi) + "]");
}

CLI::Validator one_of(std::vector<std::string> choices) {
  std::string list;
  for (std::size_t k = 0; k < choices.size(); ++k) {
    list += (k == 0 ? "" : k + 1 == choices.size() ? " or " : ", ") + choices[k];
  }
  return CLI::Validator(
      [choices, list](std::string& v) -> std::string {
        if (std::find(choices.begin(), choices.end(), v) != choices.end()) return {};
        std::string msg = "must be " + list + ", got " + in_quotes(v);
        if (const auto near = nearest_name(v, choices); !near.empty()) {
          msg += "; did you mean " + near + "?";
        }
        return msg;
      },
      "{" + list + "}");
}

std::string nearest_name(const std::string& typed, const std::vector<std::string>& candidates) {
  auto bare = [](const std::string& s) {
    std::string out = s.substr(std::min(s.find_first_not_of('-'), s.size()));
    std::transform(out.begin(), out.end(), out.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return out;
  };
  auto distance = [](const std::string& a, const std::string& b) {  // Levenshtein
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
      std::size_t diag = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= b.size(); ++j) {
        const std::size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
        diag = up;
      }
    }
    return row[b.size()];
  };
  const std::string t = bare(typed);
  if (t.empty()) return {};
  std::string best;
  std::size_t best_score = static_cast<std::size_t>(-1);
  for (const auto& c : candidates) {
    const std::string b = bare(c);
    if (b.empty()) continue;
    std::size_t score;
    if (b == t) {
      score = 0;  // only case or dashes differ: -K for -k, --k for -k
    } else if (std::min(b.size(), t.size()) >= 3 && (b.rfind(t, 0) == 0 || t.rfind(b, 0) == 0)) {
      score = 1;  // one is a prefix of the other: --regularization for --reg
    } else {
      const std::size_t d = distance(t, b);
      if (d > std::max<std::size_t>(t.size() >= 3 ? 2 : 1, std::max(t.size(), b.size()) / 3))
        continue;
      score = 1 + d;
    }
    if (score < best_score) {
      best_score = score;
      best = c;
    }
  }
  return best;
}

namespace {

bool looks_like_number(const std::string& s) {
  double x = 0;
  return parse_double(s, x);
}

std::vector<std::string> option_names(const CLI::App& sub) {
  std::vector<std::string> names;
  for (const CLI::Option* o : sub.get_options()) {
    for (const auto& n : o->get_snames()) names.push_back("-" + n);
    for (const auto& n : o->get_lnames()) names.push_back("--" + n);
  }
  return names;
}

}  // namespace

std::string usage_message(CLI::App& app, const CLI::ParseError& e, int argc, char** argv) {
  std::vector<std::string> subcommands;
  CLI::App* sub = nullptr;
  for (CLI::App* s : app.get_subcommands([](CLI::App*) { return true; })) {
    subcommands.push_back(s->get_name());
    if (s->parsed()) sub = s;
  }
  if (sub == nullptr) {
    if (argc > 1 && argv[1][0] != '-') {
      std::string list;
      for (std::size_t k = 0; k < subcommands.size(); ++k)
        list += (k == 0 ? "" : k + 1 == subcommands.size() ? " or " : ", ") + subcommands[k];
      std::string msg = "tpgmm: unknown subcommand '" + std::string(argv[1]) + "'";
      if (const auto near = nearest_name(argv[1], subcommands); !near.empty())
        msg += "; did you mean '" + near + "'?";
      return msg + " (expected " + list + "; see tpgmm --help)";
    }
    return "tpgmm: " + std::string(e.what()) + " (see tpgmm --help)";
  }
  const std::string prog = "tpgmm " + sub->get_name();
  const std::string help = " (see " + prog + " --help)";
  // An unknown option first: CLI11 would otherwise report a consequence ("--components is
  // required" for `-K 3`) instead of the cause.
  for (const auto& arg : sub->remaining()) {
    if (arg.size() < 2 || arg[0] != '-' || looks_like_number(arg)) continue;
    const std::string typed = arg.substr(0, arg.find('='));
    std::string msg = prog + ": unknown option " + typed;
    if (const auto near = nearest_name(typed, option_names(*sub)); !near.empty())
      msg += "; did you mean " + near + "?";
    return msg + help;
  }
  // CLI11 names an option by its first long name ("--components: ..."); name it by all of them.
  std::string what = e.what();
  for (const CLI::Option* o : sub->get_options()) {
    const std::string name = o->get_name();
    if (name.empty() || what.rfind(name, 0) != 0) continue;
    const std::string rest = what.substr(name.size());
    if (rest.rfind(": ", 0) != 0 && rest.rfind(" is required", 0) != 0) continue;
    std::string all = o->get_name(false, true);
    std::replace(all.begin(), all.end(), ',', '/');
    what = all + (rest.rfind(": ", 0) == 0 ? " " + rest.substr(2) : rest);
    break;
  }
  return prog + ": " + what + help;
}

Progress::Progress(std::string label, double delay_seconds, double quiet_seconds)
    : label_(std::move(label)),
      delay_seconds_(delay_seconds),
      quiet_seconds_(quiet_seconds),
      tty_(::isatty(STDERR_FILENO) == 1),
      start_(Clock::now()),
      last_(start_ - std::chrono::hours(1)) {}

Progress::~Progress() { finish(); }

void Progress::update(const std::string& text) {
  const auto now = Clock::now();
  if (std::chrono::duration<double>(now - start_).count() < delay_seconds_) return;
  const double since = std::chrono::duration<double>(now - last_).count();
  if (since < (tty_ ? 0.1 : quiet_seconds_)) return;
  last_ = now;
  const std::string line =
      label_.empty() ? text
                     : label_ + ": " + text + ", " +
                           fmt(std::chrono::duration<double>(now - start_).count(), 3) + " s";
  if (tty_) {
    // Rewrite the line in place; pad over a longer previous one.
    std::cerr << '\r' << line << std::string(width_ > line.size() ? width_ - line.size() : 0, ' ')
              << std::flush;
    width_ = line.size();
    open_ = true;
  } else {
    std::cerr << line << '\n' << std::flush;
  }
}

void Progress::finish() {
  if (open_) std::cerr << '\n' << std::flush;
  open_ = false;
}

}  // namespace tpgmm::cli
