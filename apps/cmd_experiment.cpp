#include <algorithm>
#include <cstdlib>
#include <iostream>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/experiment.hpp"
#include "tpgmm/incremental.hpp"

namespace tpgmm::cli {
namespace {

struct ExperimentArgs {
  std::string name, out, data, plot_script, optimizer = "lbfgs";
  std::uint64_t seed = 1;
  int samples = 200, smooth = 2;
  long K = 0;
  double reg = 1e-4;
  bool no_plot = false, grow = false;
};

int run_experiment_cmd(const ExperimentArgs& a) {
  const auto t0 = Clock::now();
  tpgmm::ExperimentOptions o;
  o.seed = a.seed;
  o.samples = a.samples;
  o.K = a.K;
  o.reg = a.reg;
  o.smooth = a.smooth;
  o.techniques.set("optimizer", a.optimizer);
  if (a.grow) o.techniques.set("grow", true);
  // One updating line on a terminal; every step's line otherwise (a log keeps them all).
  Progress progress("", 0.0, 0.0);
  o.progress = [&progress](const std::string& line) { progress.update(line); };

  std::vector<std::string> names;
  if (a.name == "all")
    names = tpgmm::experiment_names();
  else if (a.name != "control")
    names.push_back(a.name);

  // The pbdlib demonstrations: --data is a data directory or a demonstrations file; by default
  // the data/ that ships with tpgmm (the source tree's, or <prefix>/share/tpgmm/data installed).
  // The control experiment reads pbdlib-tpgmm01 (the same trajectories at full precision, time
  // in seconds) from a data directory, or the file given.
  const bool control = a.name == "control" || a.name == "all";
  const bool needs_pbdlib =
      std::find(names.begin(), names.end(), std::string("pbdlib")) != names.end() ||
      a.name == "chained";
  const std::filesystem::path root =
      a.data.empty() ? find_resource("data") : std::filesystem::path(a.data);
  auto demos_file = [&](const char* set, bool needed) {
    const std::filesystem::path data =
        std::filesystem::is_directory(root) ? root / set / "demos.json" : root;
    if (needed && (data.empty() || !std::filesystem::is_regular_file(data))) {
      throw InvalidInput(std::string("experiment ") + (needs_pbdlib ? "pbdlib" : "control") +
                         ": the pbdlib demonstrations were not found" +
                         (data.empty()
                              ? " (no data/ in any of " + resource_places_text("data") + ")"
                              : std::string(" at ") + data.string()) +
                         "; give them with --data DIR|FILE");
    }
    return data.string();
  };
  o.pbdlib_demos = demos_file("pbdlib-tpgmr01", needs_pbdlib);
  if (control) o.control_demos = demos_file("pbdlib-tpgmm01", true);

  std::vector<std::string> written;
  // chained additions (issue 10): every technique, one addition at a time, batch at every step.
  if (a.name == "chained") {
    const auto results = tpgmm::run_chained_all(o);
    tpgmm::write_chained(a.out, results);
    progress.finish();
    std::cout << tpgmm::chained_markdown(results) << "\n";
    names.clear();
    written.push_back("chained");
  }
  for (const auto& n : names) {
    const auto r = tpgmm::run_experiment(n, o);
    tpgmm::write_experiment(a.out, r);
    progress.finish();
    std::cout << tpgmm::experiment_markdown(r, false) << "\n";
    written.push_back(n);
  }
  // GMR against linear quadratic tracking (issue 20): `control`, and the last part of `all`.
  if (control) {
    const auto r = tpgmm::run_control(o);
    tpgmm::write_control(a.out, r);
    progress.finish();
    std::cout << tpgmm::control_markdown(r) << "\n";
    written.push_back("control");
  }
  std::cout << "tables (Markdown, CSV, JSON) in " << a.out << "/: ";
  for (std::size_t k = 0; k < written.size(); ++k)
    std::cout << (k ? ", " : "") << written[k] << ".{md,csv,json}";
  std::cout << " (" << fmt(ms_since(t0) / 1e3, 3) << " s)\n";

  if (a.no_plot) return 0;
  std::filesystem::path script = a.plot_script.empty() ? find_resource("experiments/plot.py")
                                                       : std::filesystem::path(a.plot_script);
  const std::string python = "/usr/bin/python3";
  if (script.empty() || !std::filesystem::exists(script)) {
    std::cerr << "experiment: the plot script "
              << (a.plot_script.empty() ? "experiments/plot.py was not found in any of " +
                                              resource_places_text("experiments/plot.py")
                                        : a.plot_script + " does not exist")
              << "; draw the figures with /usr/bin/python3 experiments/plot.py " << a.out
              << " (or give --plot-script)\n";
    return 0;
  }
  const std::string cmd =
      shell_quote(python) + " " + shell_quote(script.string()) + " " + shell_quote(a.out);
  if (!std::filesystem::exists(python)) {
    std::cerr << "experiment: " << python << " not found; draw the figures with: " << cmd << "\n";
    return 0;
  }
  std::cerr << "experiment: figures: " << cmd << "\n";
  std::cout.flush();
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::cerr << "experiment: the plot script failed (status " << rc
              << "); the tables are written\n";
    return 1;
  }
  std::cout << "figures (PNG, SVG) in " << a.out << "/figures/\n";
  return 0;
}

}  // namespace

Command add_experiment_command(CLI::App& app) {
  auto a = std::make_shared<ExperimentArgs>();
  auto* exp = app.add_subcommand("experiment",
                                 "Run the paper's experiments: existing skill, each technique, "
                                 "batch; eq. 17 tables and figures");
  exp->add_option("NAME", a->name,
                  "sweeping, grid, sleeve, distant, pbdlib, control (GMR against linear quadratic "
                  "tracking: eq. 17, a push, a moving object; the sleeve's orientation under "
                  "the controller on the manifold and the Euclidean one), all (every one of "
                  "these), or "
                  "chained (additions one at a time by every technique, batch at every step; not "
                  "part of all)")
      ->required()
      ->check(
          one_of({"sweeping", "grid", "sleeve", "distant", "pbdlib", "control", "all", "chained"}));
  exp->add_option("--out", a->out, "directory for NAME.md, NAME.csv, NAME.json and figures/")
      ->required();
  exp->add_option("--seed", a->seed, "seed of the task generators")->capture_default_str();
  exp->add_option("--samples", a->samples, "samples T per generated demonstration")
      ->capture_default_str()
      ->check(integer_in(20, 100000));
  exp->add_option("-k,--components", a->K, "K (0: the paper's 4; 3 for pbdlib)")
      ->capture_default_str()
      ->check(non_negative_integer());
  exp->add_option("--reg", a->reg, "regularisation of every EM")
      ->capture_default_str()
      ->check(non_negative_number());
  exp->add_option("--smooth", a->smooth,
                  "moving-average window of every measured reproduction (paper: 2)")
      ->capture_default_str()
      ->check(positive_integer());
  exp->add_option("--optimizer", a->optimizer, "model addition: neldermead, sbplx, bobyqa or lbfgs")
      ->capture_default_str()
      ->check(one_of({"neldermead", "sbplx", "bobyqa", "lbfgs"}));
  exp->add_flag("--grow", a->grow,
                "model addition may grow K by BIC (tpgmm add --grow); the other techniques "
                "ignore it");
  exp->add_option("--data", a->data,
                  "pbdlib, control: a data directory (holding pbdlib-tpgmr01/demos.json and, for "
                  "control, pbdlib-tpgmm01/demos.json) or a demonstrations file; default the "
                  "data/ shipped with tpgmm");
  exp->add_option("--plot-script", a->plot_script,
                  "the figure script (default: experiments/plot.py of the source tree)");
  exp->add_flag("--no-plot", a->no_plot, "write the tables only");
  return {exp, [a] { return run_experiment_cmd(*a); }};
}

}  // namespace tpgmm::cli
