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

double ms_since(Clock::time_point t0);
std::string fmt(double v, int digits = 6);

// Demonstrations must match the skill they are reproduced or evaluated with (dim, frame count).
void check_compatible(const Skill& skill, const std::vector<Demonstration>& demos,
                      const std::string& skill_path, const std::string& demos_path);

// The directory of this executable (Linux /proc/self/exe), or empty.
std::filesystem::path executable_dir();
// A file or folder that ships with tpgmm (data/, experiments/plot.py, ...): `rel` in the source
// tree that holds this executable's build tree, or `<prefix>/share/tpgmm/rel` beside an installed
// `<prefix>/bin/tpgmm`; empty when neither exists.
std::filesystem::path find_resource(const std::filesystem::path& rel);
std::string shell_quote(const std::string& s);

}  // namespace tpgmm::cli
