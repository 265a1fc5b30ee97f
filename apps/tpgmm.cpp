// The `tpgmm` command-line tool: fit, reproduce, evaluate, info (DESIGN.md's contract).
// Exit codes: 0 success, 2 bad usage or bad input (one line on stderr), 1 anything else.

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/experiment.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/skill.hpp"
#include "tpgmm/tasks.hpp"

namespace {

using json = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string fmt(double v, int digits = 6) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

// Demonstrations must match the skill they are reproduced or evaluated with.
void check_compatible(const tpgmm::Skill& skill, const std::vector<tpgmm::Demonstration>& demos,
                      const std::string& skill_path, const std::string& demos_path) {
  const auto& d = demos.front();
  if (d.dim() != skill.model.dim()) {
    throw tpgmm::InvalidInput(demos_path + ": dim " + std::to_string(d.dim()) +
                              " does not match the skill's dim " +
                              std::to_string(skill.model.dim()) + " (" + skill_path + ")");
  }
  if (d.frame_count() != skill.model.frames()) {
    throw tpgmm::InvalidInput(demos_path + ": " + std::to_string(d.frame_count()) +
                              " frames do not match the skill's " +
                              std::to_string(skill.model.frames()) + " (" + skill_path + ")");
  }
}

struct FitArgs {
  std::string demos, out, init = "time";
  long K = 0;
  double reg = 1e-4, tol = 1e-5;
  int max_iter = 100, min_iter = 5;
  std::uint64_t seed = 1;
  bool open_last_bin = false, quiet = false;
};

int run_fit(const FitArgs& a) {
  const auto t0 = Clock::now();
  const auto demos = tpgmm::read_demonstrations(a.demos);
  tpgmm::FitOptions o;
  o.K = a.K;
  o.reg = a.reg;
  o.tol = a.tol;
  o.max_iter = a.max_iter;
  o.min_iter = a.min_iter;
  o.init.method = a.init == "kmeans" ? tpgmm::InitMethod::KMeans : tpgmm::InitMethod::TimeBased;
  o.init.seed = a.seed;
  o.init.close_last_bin = !a.open_last_bin;
  tpgmm::Skill skill;
  try {
    skill = tpgmm::fit_skill(demos, o);
  } catch (const tpgmm::InvalidInput& e) {
    throw tpgmm::InvalidInput(a.demos + ": " + e.what());
  }
  tpgmm::write_skill(a.out, skill);
  if (!a.quiet) {
    std::cout << "fit: " << demos.size() << " demos, " << skill.memory.sample_count
              << " samples, K=" << a.K << ", " << skill.model.frames() << " frames, dim "
              << skill.model.dim() << ": " << skill.fit.iterations << " iterations ("
              << tpgmm::to_string(skill.fit.stop) << "), mean loglik " << fmt(skill.fit.loglik)
              << ", " << fmt(ms_since(t0), 3) << " ms -> " << a.out << "\n";
  }
  return 0;
}

struct AddArgs {
  std::string skill, demos, out, method, optimizer = "lbfgs";
  double f1 = 0.5, w0 = 0.45;
  int smooth = 2, max_evals = 20000;
  bool quiet = false;
};

int run_add(const AddArgs& a) {
  const auto skill = tpgmm::read_skill(a.skill);
  const auto demos = tpgmm::read_demonstrations(a.demos);
  tpgmm::AddResult r;
  try {
    if (a.method == "generative") {
      tpgmm::GenerativeOptions o;
      o.smooth = a.smooth;
      r = tpgmm::add_generative(skill, demos, o);
    } else if (a.method == "addition") {
      tpgmm::ModelAdditionOptions o;
      o.f1 = a.f1;
      o.w0 = a.w0;
      o.optimizer = tpgmm::optimizer_from_string(a.optimizer);
      o.max_evaluations = a.max_evals;
      if (!a.quiet) {
        o.progress = [](int evals, double best, double s) {
          std::cerr << "add: model addition: " << evals << " evaluations, eq. 13 = " << fmt(best)
                    << ", " << fmt(s, 3) << " s\n";
        };
      }
      r = tpgmm::add_by_model_addition(skill, demos, o);
    } else {
      r = tpgmm::add_by_direct_update(skill, demos, {});
    }
  } catch (const tpgmm::InvalidInput& e) {
    throw tpgmm::InvalidInput(a.demos + ": " + e.what());
  }
  tpgmm::write_skill(a.out, r.skill);  // atomic: -o may name the input skill
  if (!a.quiet) {
    std::cout << "add: method " << r.report.method << ", " << r.report.demos_added
              << " demonstration(s) added (";
    for (std::size_t k = 0; k < demos.size(); ++k) std::cout << (k ? ", " : "") << demos[k].name;
    std::cout << "), " << fmt(r.report.seconds * 1e3, 4) << " ms; ";
    if (r.report.method == "addition") {
      std::cout << "eq. 13 objective " << fmt(r.report.objective_before) << " -> "
                << fmt(r.report.objective_after) << " in " << r.report.evaluations
                << " evaluations ("
                << (r.report.converged ? "converged" : "budget reached, best point returned")
                << ")";
    } else {
      std::cout << "EM " << r.report.em.iterations << " iterations ("
                << tpgmm::to_string(r.report.em.stop) << "), mean loglik "
                << fmt(r.report.em.loglik);
    }
    std::cout << "; memory " << r.skill.memory.demos.size() << " demos, "
              << r.skill.memory.sample_count << " samples -> " << a.out << "\n";
    if (r.report.method == "addition" && !r.report.converged) {
      std::cerr << "add: warning: " << r.report.message << "\n";
    }
  }
  return 0;
}

struct ReproArgs {
  std::string skill, demos, out, format = "table";
  int smooth = 1;
};

int run_reproduce(const ReproArgs& a) {
  const auto skill = tpgmm::read_skill(a.skill);
  const auto demos = tpgmm::read_demonstrations(a.demos);
  check_compatible(skill, demos, a.skill, a.demos);
  tpgmm::ReproduceOptions o;
  o.smooth = a.smooth;
  std::vector<std::string> names;
  std::vector<tpgmm::Trajectory> trajs;
  for (const auto& d : demos) {
    names.push_back(d.name);
    trajs.push_back(tpgmm::reproduce(skill.model, d.frames, d.t, o));
  }
  tpgmm::write_trajectories(a.out, names, trajs);
  std::cout << "reproduce: " << trajs.size() << " trajectories -> " << a.out << "\n";
  return 0;
}

int run_evaluate(const ReproArgs& a) {
  const auto skill = tpgmm::read_skill(a.skill);
  const auto demos = tpgmm::read_demonstrations(a.demos);
  check_compatible(skill, demos, a.skill, a.demos);
  const auto errors = tpgmm::evaluate(skill.model, demos, a.smooth);
  const double mean = tpgmm::mean_error(errors);
  if (a.format == "json") {
    json list = json::array();
    for (const auto& e : errors) list.push_back({{"name", e.name}, {"error", e.error}});
    json root = {{"metric", "eq. 17: mean Euclidean distance (1/T) sum_k ||y(k) - xi_d(k)||"},
                 {"smooth", a.smooth},
                 {"demos", std::move(list)},
                 {"mean_error", mean}};
    std::cout << root.dump(1) << "\n";
  } else {
    std::cout << "| demo | T | error (eq. 17, mean Euclidean distance) |\n|---|---:|---:|\n";
    for (std::size_t k = 0; k < errors.size(); ++k) {
      std::cout << "| " << errors[k].name << " | " << demos[k].samples() << " | "
                << fmt(errors[k].error) << " |\n";
    }
    std::cout << "| mean | | " << fmt(mean) << " |\n";
  }
  return 0;
}

int run_info(const std::string& path, const std::string& format) {
  const auto s = tpgmm::read_skill(path);
  if (format == "json") {
    json names = json::array();
    for (const auto& d : s.memory.demos) names.push_back(d.name);
    json ops = json::array();
    for (const auto& h : s.history) ops.push_back(h.op);
    json root = {{"K", s.model.components()},
                 {"frames", s.model.frames()},
                 {"dim", s.model.dim()},
                 {"iterations", s.fit.iterations},
                 {"converged", s.fit.converged},
                 {"stop", tpgmm::to_string(s.fit.stop)},
                 {"loglik", s.fit.loglik},
                 {"reg", s.fit.reg},
                 {"sample_count", s.memory.sample_count},
                 {"memory_demos", s.memory.demos.size()},
                 {"memory_demo_names", std::move(names)},
                 {"history", std::move(ops)}};
    std::cout << root.dump(1) << "\n";
  } else {
    std::cout << "| field | value |\n|---|---|\n"
              << "| K | " << s.model.components() << " |\n"
              << "| frames | " << s.model.frames() << " |\n"
              << "| dim | " << s.model.dim() << " |\n"
              << "| iterations | " << s.fit.iterations << " |\n"
              << "| converged | " << (s.fit.converged ? "yes" : "no") << " ("
              << tpgmm::to_string(s.fit.stop) << ") |\n"
              << "| loglik (mean per sample) | " << fmt(s.fit.loglik) << " |\n"
              << "| reg | " << s.fit.reg << " |\n"
              << "| sample_count | " << s.memory.sample_count << " |\n"
              << "| memory_demos | " << s.memory.demos.size() << " |\n";
    std::string ops;
    for (const auto& h : s.history) ops += (ops.empty() ? "" : ", ") + h.op;
    std::cout << "| history | " << ops << " |\n";
    std::cout << "| priors |";
    for (Eigen::Index i = 0; i < s.model.components(); ++i)
      std::cout << " " << fmt(s.model.priors()[i], 4);
    std::cout << " |\n";
  }
  return 0;
}

struct GenerateArgs {
  std::string task, out, group = "all";
  std::uint64_t seed = 1;
  int samples = 200;
  bool quiet = false;
};

int run_generate(const GenerateArgs& a) {
  tpgmm::TaskOptions o;
  o.seed = a.seed;
  o.samples = a.samples;
  tpgmm::TaskSet set = tpgmm::make_task(a.task, o);
  if (a.group != "all") {
    const auto& names = a.group == "learn" ? set.learn : a.group == "add" ? set.add : set.distant;
    if (names.empty()) {
      throw tpgmm::InvalidInput("--group " + a.group + ": task '" + a.task +
                                "' has no such demonstrations");
    }
    set.demos = set.select(names);
    for (auto* g : {&set.learn, &set.add, &set.distant}) {
      if (g != &names) g->clear();
    }
  }
  tpgmm::write_file_atomic(a.out, tpgmm::task_to_json(set));
  if (!a.quiet) {
    std::cout << "generate: " << a.task << " (seed " << a.seed << "), " << set.demos.size()
              << " demonstrations of " << a.samples << " samples, dim " << set.demos.front().dim()
              << ", " << set.demos.front().frame_count() << " frames";
    const char* sep = "; ";
    for (const auto& [label, g] :
         {std::pair{"learn", &set.learn}, {"add", &set.add}, {"distant", &set.distant}}) {
      if (g->empty()) continue;
      std::cout << sep << label << " " << g->size();
      sep = ", ";
    }
    std::cout << " -> " << a.out << "\n";
  }
  return 0;
}

struct ExperimentArgs {
  std::string name, out, data, plot_script, optimizer = "lbfgs";
  std::uint64_t seed = 1;
  int samples = 200, smooth = 2;
  long K = 0;
  double reg = 1e-4;
  bool no_plot = false;
};

// The directory of this executable (Linux /proc/self/exe), or empty.
std::filesystem::path executable_dir() {
  std::error_code ec;
  const auto p = std::filesystem::canonical("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : p.parent_path();
}

// `rel` under the executable's directory or one of its parents (the build tree sits in the
// source tree: build/tpgmm -> ../experiments/plot.py), or empty.
std::filesystem::path find_near_executable(const std::filesystem::path& rel) {
  auto dir = executable_dir();
  for (int k = 0; k < 4 && !dir.empty(); ++k) {
    if (std::filesystem::exists(dir / rel)) return dir / rel;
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

int run_experiment_cmd(const ExperimentArgs& a) {
  const auto t0 = Clock::now();
  tpgmm::ExperimentOptions o;
  o.seed = a.seed;
  o.samples = a.samples;
  o.K = a.K;
  o.reg = a.reg;
  o.smooth = a.smooth;
  o.addition.optimizer = tpgmm::optimizer_from_string(a.optimizer);
  o.progress = [](const std::string& line) { std::cerr << line << std::endl; };

  std::vector<std::string> names;
  if (a.name == "all")
    names = tpgmm::experiment_names();
  else
    names.push_back(a.name);

  // The pbdlib demonstrations: --data is the shared data directory or a demonstrations file;
  // by default ../shared/data next to the repository that holds this executable's build tree.
  std::filesystem::path data = a.data;
  if (data.empty()) {
    const auto marker = find_near_executable("experiments/plot.py");
    const auto repo =
        marker.empty() ? std::filesystem::current_path() : marker.parent_path().parent_path();
    data = repo.parent_path() / "shared" / "data";
  }
  if (std::filesystem::is_directory(data)) data = data / "pbdlib-tpgmr01" / "demos.json";
  o.pbdlib_demos = data.string();

  std::vector<std::string> written;
  for (const auto& n : names) {
    if (n == "pbdlib" && a.name == "all" && !std::filesystem::exists(data)) {
      std::cerr << "experiment pbdlib: skipped, " << data.string()
                << " not found (give the shared data with --data)\n";
      continue;
    }
    const auto r = tpgmm::run_experiment(n, o);
    tpgmm::write_experiment(a.out, r);
    std::cout << tpgmm::experiment_markdown(r, false) << "\n";
    written.push_back(n);
  }
  std::cout << "tables (Markdown, CSV, JSON) in " << a.out << "/: ";
  for (std::size_t k = 0; k < written.size(); ++k)
    std::cout << (k ? ", " : "") << written[k] << ".{md,csv,json}";
  std::cout << " (" << fmt(ms_since(t0) / 1e3, 3) << " s)\n";

  if (a.no_plot) return 0;
  std::filesystem::path script = a.plot_script.empty() ? find_near_executable("experiments/plot.py")
                                                       : std::filesystem::path(a.plot_script);
  const std::string python = "/usr/bin/python3";
  if (script.empty() || !std::filesystem::exists(script)) {
    std::cerr << "experiment: plot script not found; draw the figures with "
                 "/usr/bin/python3 experiments/plot.py "
              << a.out << " (or give --plot-script)\n";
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

int main(int argc, char** argv) {
  CLI::App app{
      "tpgmm: task-parameterized Gaussian mixture models (TP-GMM) that learn a skill from\n"
      "demonstrations and reproduce it for new task parameters (frames).\n\n"
      "  tpgmm fit demos.json -k 3 -o skill.json       learn a skill\n"
      "  tpgmm add skill.json new.json --method addition -o skill.json   add demonstrations\n"
      "  tpgmm evaluate skill.json demos.json          eq. 17 error per demonstration\n"
      "  tpgmm reproduce skill.json demos.json -o t.json   trajectories for each demo's frames\n"
      "  tpgmm info skill.json                         what a skill holds\n"
      "  tpgmm generate sweeping -o demos.json         the paper's tasks as demonstrations\n"
      "  tpgmm experiment sweeping --out out/sweeping  the paper's experiments: tables, figures\n\n"
      "File formats: docs/FORMATS.md. Exit codes: 0 ok, 2 bad usage or input, 1 other errors."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "tpgmm 0.1.0");

  FitArgs fa;
  auto* fit = app.add_subcommand(
      "fit", "Learn a TP-GMM from demonstrations (time-based or k-means init, tensor EM)");
  fit->add_option("DEMOS", fa.demos, "demonstrations file (tpgmm.demonstrations JSON)")->required();
  fit->add_option("-k,--components", fa.K, "number of Gaussian components K")
      ->required()
      ->check(CLI::PositiveNumber);
  fit->add_option("--reg", fa.reg, "regularisation added to every covariance in each M-step")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  fit->add_option("--init", fa.init, "initialisation: time (equal time bins) or kmeans (seeded)")
      ->capture_default_str()
      ->check(CLI::IsMember({"time", "kmeans"}));
  fit->add_option("--max-iter", fa.max_iter,
                  "maximum EM iterations (the reference's rule stops at max-iter - 1)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  fit->add_option("--min-iter", fa.min_iter, "EM iterations before the stopping test applies")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  fit->add_option("--tol", fa.tol, "stop when the mean log-likelihood gains less than this")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  fit->add_option("--seed", fa.seed, "seed of the k-means initialisation")->capture_default_str();
  fit->add_flag("--open-last-bin", fa.open_last_bin,
                "time init as pbdlib: samples at t_max in no bin");
  fit->add_option("-o,--output", fa.out, "skill file to write (atomically)")->required();
  fit->add_flag("-q,--quiet", fa.quiet, "print nothing on success");

  AddArgs aa;
  auto* add = app.add_subcommand(
      "add", "Add demonstrations to a skill without its old trajectories (paper §4)");
  add->add_option(
         "SKILL", aa.skill,
         "skill file to extend (never modified unless -o names it; then replaced atomically)")
      ->required();
  add->add_option("NEW", aa.demos, "new demonstrations (tpgmm.demonstrations JSON)")->required();
  add->add_option(
         "--method", aa.method,
         "generative: replay remembered demos + refit (§4.1); addition: fit new, concatenate, "
         "simplify by optimising the mixing matrix (§4.2); direct: EM merging stored statistics "
         "(§4.3)")
      ->required()
      ->check(CLI::IsMember({"generative", "addition", "direct"}));
  add->add_option("--smooth", aa.smooth,
                  "generative: moving-average window of the replayed trajectories")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  add->add_option("--f1", aa.f1,
                  "addition: weight of the existing model in the concatenation (eq. 6)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  add->add_option("--w0", aa.w0, "addition: initial mixing matrix w0 [I; I] (eq. 12)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  add->add_option(
         "--optimizer", aa.optimizer,
         "addition: lbfgs (exact gradient, default), bobyqa, sbplx or neldermead (the paper's)")
      ->capture_default_str()
      ->check(CLI::IsMember({"neldermead", "sbplx", "bobyqa", "lbfgs"}));
  add->add_option("--max-evals", aa.max_evals, "addition: evaluation budget of eq. 13")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  add->add_option("-o,--output", aa.out, "skill file to write (atomically)")->required();
  add->add_flag("-q,--quiet", aa.quiet, "print nothing on success");

  ReproArgs ra;
  auto* repro = app.add_subcommand(
      "reproduce",
      "Reproduce one trajectory (mean and covariance) per demonstration's frames and times");
  repro->add_option("SKILL", ra.skill, "skill file")->required();
  repro->add_option("DEMOS", ra.demos, "demonstrations whose frames and time samples to use")
      ->required();
  repro
      ->add_option("--smooth", ra.smooth,
                   "moving-average window on the mean (1 = none; the paper uses 2)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  repro->add_option("-o,--output", ra.out, "trajectories file to write (tpgmm.trajectories JSON)")
      ->required();

  ReproArgs ea;
  auto* eval = app.add_subcommand(
      "evaluate", "Eq. 17 error (mean Euclidean distance) of each demonstration's reproduction");
  eval->add_option("SKILL", ea.skill, "skill file")->required();
  eval->add_option("DEMOS", ea.demos, "demonstrations to reproduce and compare with")->required();
  eval->add_option("--smooth", ea.smooth, "moving-average window on the reproduction (1 = none)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  eval->add_option("--format", ea.format, "output: table (Markdown) or json")
      ->capture_default_str()
      ->check(CLI::IsMember({"table", "json"}));

  std::string info_path, info_format = "table";
  auto* info = app.add_subcommand(
      "info", "Show what a skill holds: K, frames, dim, fit report, memory, history");
  info->add_option("SKILL", info_path, "skill file")->required();
  info->add_option("--format", info_format, "output: table (Markdown) or json")
      ->capture_default_str()
      ->check(CLI::IsMember({"table", "json"}));

  GenerateArgs ga;
  auto* gen = app.add_subcommand(
      "generate",
      "Write the seeded demonstrations of one of the paper's tasks (sweeping, grid, sleeve)");
  gen->add_option("TASK", ga.task,
                  "sweeping (2-D, 10 demos), grid (2-D, 5 x 5 object positions) or sleeve (3-D + "
                  "quaternion, 11 demos)")
      ->required()
      ->check(CLI::IsMember({"sweeping", "grid", "sleeve"}));
  gen->add_option("-o,--output", ga.out,
                  "demonstrations file to write (tpgmm.demonstrations JSON, with groups)")
      ->required();
  gen->add_option("--seed", ga.seed, "generator seed: the same seed gives the same file everywhere")
      ->capture_default_str();
  gen->add_option("--samples", ga.samples, "samples T per demonstration")
      ->capture_default_str()
      ->check(CLI::Range(20, 100000));
  gen->add_option("--group", ga.group, "write only this group: all, learn, add or distant")
      ->capture_default_str()
      ->check(CLI::IsMember({"all", "learn", "add", "distant"}));
  gen->add_flag("-q,--quiet", ga.quiet, "print nothing on success");

  ExperimentArgs xa;
  auto* exp = app.add_subcommand("experiment",
                                 "Run the paper's experiments: existing skill, each technique, "
                                 "batch; eq. 17 tables and figures");
  exp->add_option("NAME", xa.name, "sweeping, grid, sleeve, distant, pbdlib or all")
      ->required()
      ->check(CLI::IsMember({"sweeping", "grid", "sleeve", "distant", "pbdlib", "all"}));
  exp->add_option("--out", xa.out, "directory for NAME.md, NAME.csv, NAME.json and figures/")
      ->required();
  exp->add_option("--seed", xa.seed, "seed of the task generators")->capture_default_str();
  exp->add_option("--samples", xa.samples, "samples T per generated demonstration")
      ->capture_default_str()
      ->check(CLI::Range(20, 100000));
  exp->add_option("-k,--components", xa.K, "K (0: the paper's 4; 3 for pbdlib)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  exp->add_option("--reg", xa.reg, "regularisation of every EM")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  exp->add_option("--smooth", xa.smooth,
                  "moving-average window of every measured reproduction (paper: 2)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  exp->add_option("--optimizer", xa.optimizer, "model addition: neldermead, sbplx, bobyqa or lbfgs")
      ->capture_default_str()
      ->check(CLI::IsMember({"neldermead", "sbplx", "bobyqa", "lbfgs"}));
  exp->add_option("--data", xa.data,
                  "shared data directory (or a demonstrations file) for pbdlib; default "
                  "../shared/data beside the repository");
  exp->add_option("--plot-script", xa.plot_script,
                  "the figure script (default: experiments/plot.py of the source tree)");
  exp->add_flag("--no-plot", xa.no_plot, "write the tables only");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // CLI11 reports a mistyped subcommand only as "A subcommand is required": name it.
    if (app.get_subcommands().empty() && argc > 1 && argv[1][0] != '-') {
      std::cerr << "tpgmm: unknown subcommand '" << argv[1]
                << "' (expected fit, add, reproduce, evaluate, info, generate or experiment; see "
                   "tpgmm --help)\n";
      return 2;
    }
    std::cerr << "tpgmm: " << e.what() << " (see tpgmm --help)\n";
    return 2;
  }

  try {
    if (*fit) return run_fit(fa);
    if (*add) return run_add(aa);
    if (*repro) return run_reproduce(ra);
    if (*eval) return run_evaluate(ea);
    if (*info) return run_info(info_path, info_format);
    if (*gen) return run_generate(ga);
    if (*exp) return run_experiment_cmd(xa);
  } catch (const tpgmm::InvalidInput& e) {
    std::cerr << "tpgmm: error: " << e.what() << "\n";
    return 2;
  } catch (const tpgmm::NumericalError& e) {
    std::cerr << "tpgmm: numerical error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "tpgmm: error: " << e.what() << "\n";
    return 1;
  }
  return 1;
}
