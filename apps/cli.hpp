// Shared pieces of the `tpgmm` tool: one file per subcommand (cmd_*.cpp) registers its options on
// the CLI11 app and returns the function that runs it; main.cpp parses and dispatches.
#pragma once

#include <CLI/CLI.hpp>
#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm::cli {

using Clock = std::chrono::steady_clock;

// A registered subcommand: its CLI11 node (true once parsed) and what runs it.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

Command add_fit_command(CLI::App& app);
Command add_add_command(CLI::App& app);
Command add_reproduce_command(CLI::App& app);
Command add_evaluate_command(CLI::App& app);
Command add_info_command(CLI::App& app);
Command add_generate_command(CLI::App& app);
Command add_experiment_command(CLI::App& app);
Command add_plot_command(CLI::App& app);
Command add_import_command(CLI::App& app);
Command add_studio_command(CLI::App& app);
Command add_simulate_command(CLI::App& app);

double ms_since(Clock::time_point t0);
std::string fmt(double v, int digits = 6);

// Demonstrations must match the skill they are reproduced or evaluated with (dim, frame count).
void check_compatible(Eigen::Index dim, Eigen::Index frames,
                      const std::vector<Demonstration>& demos, const std::string& skill_path,
                      const std::string& demos_path);
template <class M>
void check_compatible(const BasicSkill<M>& skill, const std::vector<Demonstration>& demos,
                      const std::string& skill_path, const std::string& demos_path) {
  check_compatible(skill.model.dim(), skill.model.frames(), demos, skill_path, demos_path);
}

// The directory of this executable (Linux /proc/self/exe), or empty.
std::filesystem::path executable_dir();
// A file or folder that ships with tpgmm (data/, experiments/plot.py, ...), looked for in order
// (resource_places): `rel` beside this executable and up to three folders above it (the source
// tree that holds a build tree inside it), `<dir>/share/tpgmm/rel` at each of them (an installed
// `<prefix>/bin/tpgmm`), then in the source tree recorded when the build was configured (a build
// directory anywhere, or a copied binary on the machine that built it). Empty when none exists.
std::filesystem::path find_resource(const std::filesystem::path& rel);
std::vector<std::filesystem::path> resource_places(const std::filesystem::path& rel);
// Every place looked in, comma-separated, for the message when none has it.
std::string resource_places_text(const std::filesystem::path& rel);
std::string shell_quote(const std::string& s);

// Option checks whose messages say in words what is accepted: `-k/--components must be a positive
// integer, got "three"` (main.cpp puts the option's names in front). Validators see the text as
// typed, before conversion.
CLI::Validator positive_integer();
// A positive integer or the one word (-k auto).
CLI::Validator positive_integer_or(std::string word);
CLI::Validator non_negative_integer();
CLI::Validator integer_in(long lo, long hi);
CLI::Validator non_negative_number();
CLI::Validator positive_number();
CLI::Validator number_in(double lo, double hi);
CLI::Validator one_of(std::vector<std::string> choices);

// The name among `candidates` nearest to `typed` (case, dashes, prefixes, a few typos), or empty
// when none is close: "--regularization" -> "--reg", "-K" -> "-k", "fti" -> "fit".
std::string nearest_name(const std::string& typed, const std::vector<std::string>& candidates);

// The one line printed for a command line that does not parse: names the subcommand and the
// option with all its names ("tpgmm fit: -k/--components must be a positive integer, got
// \"three\""), and suggests the nearest option or subcommand for an unknown one.
std::string usage_message(CLI::App& app, const CLI::ParseError& e, int argc, char** argv);

// Progress of long work on stderr: nothing during the first `delay_seconds` (short work stays
// silent), then on a terminal one line rewritten in place (at most ~10 times a second), otherwise
// a line at most every `quiet_seconds` (0: every update); finish() ends the line. Each line is
// "LABEL: TEXT, ELAPSED s", or TEXT alone when the label is empty (TEXT carries its own times).
class Progress {
 public:
  explicit Progress(std::string label, double delay_seconds = 1.0, double quiet_seconds = 5.0);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  void update(const std::string& text);  // e.g. "120/20000 evaluations, eq. 13 = 0.0123"
  void finish();

 private:
  std::string label_;
  double delay_seconds_, quiet_seconds_;
  bool tty_;
  bool open_ = false;
  std::size_t width_ = 0;
  Clock::time_point start_, last_;
};

}  // namespace tpgmm::cli
