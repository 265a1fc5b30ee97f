#include "tpgmm/experiment.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "experiment_detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/skill.hpp"
#include "tpgmm/tasks.hpp"

namespace tpgmm {

std::string detail::fmt(double v, int digits) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

namespace {

using detail::Clock;
using detail::fmt;
using detail::seconds_since;
using json = nlohmann::ordered_json;

std::string percent(double v) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << (v >= 0 ? "+" : "") << 100.0 * v << " %";
  return s.str();
}

const char* kMetric =
    "eq. 17: e = (1/T) sum_k ||y(k) - xi_d(k)||, the mean Euclidean distance between the smoothed "
    "reproduction and the demonstration (the paper calls it RMS)";

struct Setup {
  std::string task, description;
  std::vector<Demonstration> learn, candidates;
  bool singles = true;  // one run per candidate as well as one with all of them
  Eigen::Index K = 4;
};

std::vector<Demonstration> read_pbdlib(const std::string& path) {
  if (path.empty()) throw InvalidInput("experiment pbdlib: no demonstrations file given");
  if (!std::filesystem::exists(path)) {
    throw InvalidInput("experiment pbdlib: " + path +
                       " does not exist (give the pbdlib demonstrations with --data)");
  }
  return read_demonstrations(path);
}

Setup make_setup(const std::string& name, const ExperimentOptions& o) {
  Setup s;
  TaskOptions to;
  to.seed = o.seed;
  to.samples = o.samples;
  if (name == "sweeping" || name == "grid" || name == "sleeve" || name == "distant") {
    const TaskSet set = make_task(name == "distant" ? "sleeve" : name, to);
    s.task = set.task;
    s.description = set.description;
    s.learn = set.select(set.learn);
    s.candidates = set.select(name == "distant" ? set.distant : set.add);
    s.singles = name != "grid";  // the paper's grid test adds the 16 together
  } else if (name == "pbdlib") {
    auto demos = read_pbdlib(o.pbdlib_demos);
    if (demos.size() < 2)
      throw InvalidInput("experiment pbdlib: " + o.pbdlib_demos +
                         " holds fewer than 2 demonstrations");
    s.task = o.pbdlib_demos;
    s.description =
        "The shared pbdlib demonstrations (demo_TPGMR01's data, 2-D, 2 frames, time 0.01..2 as "
        "stored): the first " +
        std::to_string(demos.size() - 1) + " learned, the last one added; K = 3.";
    s.candidates.push_back(demos.back());
    demos.pop_back();
    s.learn = std::move(demos);
    s.K = 3;
  } else {
    throw InvalidInput("unknown experiment '" + name +
                       "' (expected sweeping, grid, sleeve, distant or pbdlib)");
  }
  if (o.K > 0) s.K = o.K;
  return s;
}

MethodResult measure(const std::string& method, const Model& model, double seconds,
                     std::string note, const std::vector<Demonstration>& all,
                     const std::vector<std::string>& plotted, int smooth) {
  MethodResult r;
  r.method = method;
  r.seconds = seconds;
  r.note = std::move(note);
  r.errors = evaluate(model, all, smooth);
  ReproduceOptions ro;
  ro.smooth = smooth;
  ro.covariance = false;
  for (const auto& name : plotted) {
    for (const auto& d : all) {
      if (d.name == name)
        r.reproductions.emplace_back(name, reproduce(model, d.frames, d.t, ro).mean);
    }
  }
  return r;
}

MethodResult failure(const std::string& method, double seconds, const std::string& what,
                     const std::vector<Demonstration>& all) {
  MethodResult r;
  r.method = method;
  r.failed = true;
  r.seconds = seconds;
  r.note = "failed: " + what;
  for (const auto& d : all) r.errors.push_back({d.name, std::numeric_limits<double>::quiet_NaN()});
  return r;
}

std::string names_text(const std::vector<std::string>& names) {
  if (names.size() == 1) return names[0];
  return names.front() + "-" + names.back();
}

}  // namespace

std::vector<std::string> experiment_names() {
  return {"sweeping", "grid", "sleeve", "distant", "pbdlib"};
}

std::string ExperimentResult::role(const ExperimentRun& run, const std::string& demo) const {
  for (const auto& n : learn)
    if (n == demo) return "learned";
  for (const auto& n : run.added)
    if (n == demo) return "added";
  return "unseen";
}

std::vector<MethodSummary> ExperimentResult::summary() const {
  std::vector<MethodSummary> out;
  for (const bool together : {false, true}) {
    std::vector<const ExperimentRun*> rs;
    for (const auto& r : runs)
      if (r.together() == together) rs.push_back(&r);
    if (rs.empty()) continue;
    std::vector<MethodSummary> rows;
    for (const auto& m : rs.front()->methods) {
      MethodSummary s;
      s.scenario = together ? "all together" : "one at a time";
      s.method = m.method;
      rows.push_back(s);
    }
    for (auto& s : rows) {
      double learned = 0, added = 0, secs = 0;
      int n = 0;
      for (const auto* r : rs) {
        for (const auto& m : r->methods) {
          if (m.method != s.method) continue;
          double l = 0, a = 0;
          int nl = 0, na = 0;
          for (const auto& e : m.errors) {
            const std::string ro = role(*r, e.name);
            if (ro == "learned") {
              l += e.error;
              ++nl;
            }
            if (ro == "added") {
              a += e.error;
              ++na;
            }
          }
          learned += nl ? l / nl : 0.0;
          added += na ? a / na : 0.0;
          secs += m.seconds;
          ++n;
        }
      }
      s.runs = n;
      s.learned = learned / n;
      s.added = added / n;
      s.seconds = secs / n;
    }
    double ex_added = std::numeric_limits<double>::quiet_NaN();
    double batch_learned = std::numeric_limits<double>::quiet_NaN();
    for (const auto& s : rows) {
      if (s.method == "existing") ex_added = s.added;
      if (s.method == "batch") batch_learned = s.learned;
    }
    for (auto& s : rows) {
      s.vs_existing_added = (s.added - ex_added) / ex_added;
      s.vs_batch_learned = (s.learned - batch_learned) / batch_learned;
      out.push_back(s);
    }
  }
  return out;
}

ExperimentResult run_experiment(const std::string& name, const ExperimentOptions& o) {
  const auto t_all = Clock::now();
  if (o.smooth < 1) throw InvalidInput("experiment: smooth must be at least 1");
  if (!(o.reg >= 0) || !std::isfinite(o.reg))
    throw InvalidInput("experiment: reg must be finite and >= 0");
  Setup s = make_setup(name, o);
  auto say = [&](const std::string& line) {
    if (o.progress) o.progress("experiment " + name + ": " + line);
  };

  ExperimentResult res;
  res.experiment = name;
  res.task = s.task;
  res.description = s.description;
  res.K = s.K;
  res.reg = o.reg;
  res.smooth = o.smooth;
  res.seed = o.seed;
  res.demos = s.learn;
  res.demos.insert(res.demos.end(), s.candidates.begin(), s.candidates.end());
  for (const auto& d : s.learn) res.learn.push_back(d.name);
  for (const auto& d : s.candidates) res.candidates.push_back(d.name);

  FitOptions fo;
  fo.K = s.K;
  fo.reg = o.reg;
  AddSettings settings = o.techniques;
  settings.reg = o.reg;

  std::vector<std::vector<Demonstration>> adds;
  if (s.singles)
    for (const auto& d : s.candidates) adds.push_back({d});
  if (!s.singles || s.candidates.size() > 1) adds.push_back(s.candidates);
  const int steps = 1 + (static_cast<int>(techniques().size()) + 1) * static_cast<int>(adds.size());
  int step = 0;
  auto counter = [&] { return "[" + std::to_string(++step) + "/" + std::to_string(steps) + "] "; };

  const auto t_fit = Clock::now();
  const Skill existing = fit_skill(s.learn, fo);
  const double fit_seconds = seconds_since(t_fit);
  // Demonstrations with a quaternion part (sleeve, distant): also the orientation's errors, in
  // the paper's Euclidean treatment and on the manifold.
  const bool pose = s.learn.front().space.has_quaternion();
  RiemannianSkill riemannian;
  double riemannian_seconds = 0.0;
  if (pose) {
    const auto t_r = Clock::now();
    riemannian = fit_riemannian_skill(s.learn, fo);
    riemannian_seconds = seconds_since(t_r);
  }
  const std::string fit_note = "fit on " + std::to_string(s.learn.size()) +
                               " demonstrations: " + std::to_string(existing.fit.iterations) +
                               " EM iterations (" + to_string(existing.fit.stop) + ")";
  say(counter() + "existing skill, K=" + std::to_string(s.K) + ", " + fit_note + ", " +
      fmt(fit_seconds, 3) + " s");

  for (const auto& nd : adds) {
    ExperimentRun run;
    for (const auto& d : nd) run.added.push_back(d.name);
    run.id = "add " + names_text(run.added);
    std::vector<std::string> plotted = run.added;
    plotted.insert(plotted.begin(), res.learn.front());
    run.methods.push_back(
        measure("existing", existing.model, fit_seconds, fit_note, res.demos, plotted, o.smooth));
    if (pose) {
      run.pose.push_back(detail::euclidean_pose("existing", existing.model, fit_seconds, fit_note,
                                                res.demos, o.smooth));
    }

    // Every registered technique, then the batch re-estimate.
    std::vector<std::pair<std::string, std::function<AddResult()>>> runs;
    for (const auto& t : techniques())
      runs.emplace_back(t.name, [&] { return t.run(existing, nd, settings); });
    runs.emplace_back("batch", [&] { return batch_refit(s.learn, nd, fo); });
    for (const auto& [method, technique] : runs) {
      const auto t0 = Clock::now();
      try {
        const AddResult r = technique();
        const std::string note = r.report.summary;
        run.methods.push_back(
            measure(method, r.skill.model, r.report.seconds, note, res.demos, plotted, o.smooth));
        if (pose) {
          run.pose.push_back(detail::euclidean_pose(method, r.skill.model, r.report.seconds, note,
                                                    res.demos, o.smooth));
        }
        const auto& m = run.methods.back();
        double added = 0;
        for (const auto& e : m.errors)
          if (res.role(run, e.name) == "added") added += e.error;
        say(counter() + run.id + ": " + method + " " + fmt(r.report.seconds, 3) + " s, " + note +
            "; error on added " + fmt(added / static_cast<double>(nd.size())));
      } catch (const NumericalError& e) {
        run.methods.push_back(failure(method, seconds_since(t0), e.what(), res.demos));
        say(counter() + run.id + ": " + method + " FAILED: " + e.what());
      }
    }
    if (pose) {
      detail::riemannian_pose_runs(run, riemannian, riemannian_seconds, s.learn, nd, fo, res.demos,
                                   o.smooth, say);
    }
    res.runs.push_back(std::move(run));
  }
  res.seconds = seconds_since(t_all);
  say("done in " + fmt(res.seconds, 3) + " s");
  return res;
}

// ---- tables ------------------------------------------------------------------------------------

std::string experiment_markdown(const ExperimentResult& r, bool details) {
  std::ostringstream out;
  out << "### Experiment `" << r.experiment << "`: K = " << r.K << ", reg = " << r.reg
      << ", smoothing window " << r.smooth << ", seed " << r.seed << "\n\n";
  out << "Error: " << kMetric << ". Learned: " << r.learn.size() << " demonstrations ("
      << names_text(r.learn) << "); candidates to add: " << r.candidates.size() << " ("
      << names_text(r.candidates) << "). Total run time " << fmt(r.seconds, 3) << " s.\n\n";
  out << "| scenario | method | runs | error, learned | error, added | added vs existing | learned "
         "vs batch | time (s) |\n"
      << "|---|---|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& s : r.summary()) {
    out << "| " << s.scenario << " | " << s.method << " | " << s.runs << " | " << fmt(s.learned)
        << " | " << fmt(s.added) << " | "
        << (s.method == "existing" ? "" : percent(s.vs_existing_added)) << " | "
        << (s.method == "batch" ? "" : percent(s.vs_batch_learned)) << " | " << fmt(s.seconds, 3)
        << " |\n";
  }
  out << "\n`existing` is the skill fitted on the learned demonstrations (its time is that fit); "
         "`batch` re-estimates on learned + added together (it needs the old trajectories: the "
         "reference, not a product path). Errors are means over the runs of each scenario and over "
         "the demonstrations of each role.\n";
  out << detail::pose_markdown(r);
  if (!details) return out.str();
  for (const auto& run : r.runs) {
    out << "\n#### " << run.id << "\n\n| demo | role |";
    for (const auto& m : run.methods) out << " " << m.method << " |";
    out << "\n|---|---|";
    for (std::size_t k = 0; k < run.methods.size(); ++k) out << "---:|";
    out << "\n";
    for (std::size_t d = 0; d < r.demos.size(); ++d) {
      out << "| " << r.demos[d].name << " | " << r.role(run, r.demos[d].name) << " |";
      for (const auto& m : run.methods)
        out << " " << (m.failed ? "failed" : fmt(m.errors[d].error)) << " |";
      out << "\n";
    }
    out << "| time (s) | |";
    for (const auto& m : run.methods) out << " " << fmt(m.seconds, 3) << " |";
    out << "\n\n";
    for (const auto& m : run.methods) out << "- " << m.method << ": " << m.note << "\n";
  }
  return out.str();
}

std::string experiment_csv(const ExperimentResult& r) {
  std::ostringstream out;
  out.precision(17);
  out << "experiment,run,method,demo,role,error,seconds,failed\n";
  for (const auto& run : r.runs) {
    for (const auto& m : run.methods) {
      for (const auto& e : m.errors) {
        out << r.experiment << "," << run.id << "," << m.method << "," << e.name << ","
            << r.role(run, e.name) << "," << e.error << "," << m.seconds << ","
            << (m.failed ? 1 : 0) << "\n";
      }
    }
  }
  return out.str();
}

json detail::matrix_json(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(std::move(row));
  }
  return rows;
}

namespace {
using detail::matrix_json;
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
}  // namespace

std::string experiment_json(const ExperimentResult& r) {
  json root;
  root["format"] = "tpgmm.experiment";
  root["version"] = 1;
  root["experiment"] = r.experiment;
  root["task"] = r.task;
  root["description"] = r.description;
  root["metric"] = kMetric;
  root["K"] = r.K;
  root["reg"] = r.reg;
  root["smooth"] = r.smooth;
  root["seed"] = r.seed;
  root["seconds"] = r.seconds;
  root["learn"] = r.learn;
  root["candidates"] = r.candidates;
  root["demos"] = json::parse(demonstrations_to_json(r.demos))["demos"];
  json runs = json::array();
  for (const auto& run : r.runs) {
    json methods = json::array();
    for (const auto& m : run.methods) {
      json errors = json::array();
      for (const auto& e : m.errors) {
        errors.push_back(
            {{"demo", e.name}, {"role", r.role(run, e.name)}, {"error", number(e.error)}});
      }
      json repro = json::array();
      for (const auto& [name, mean] : m.reproductions)
        repro.push_back({{"demo", name}, {"mean", matrix_json(mean)}});
      methods.push_back({{"method", m.method},
                         {"failed", m.failed},
                         {"seconds", m.seconds},
                         {"note", m.note},
                         {"errors", std::move(errors)},
                         {"reproductions", std::move(repro)}});
    }
    runs.push_back({{"id", run.id},
                    {"added", run.added},
                    {"together", run.together()},
                    {"methods", std::move(methods)}});
  }
  root["runs"] = std::move(runs);
  json summary = json::array();
  for (const auto& s : r.summary()) {
    summary.push_back({{"scenario", s.scenario},
                       {"method", s.method},
                       {"runs", s.runs},
                       {"learned", number(s.learned)},
                       {"added", number(s.added)},
                       {"seconds", s.seconds},
                       {"vs_existing_added", number(s.vs_existing_added)},
                       {"vs_batch_learned", number(s.vs_batch_learned)}});
  }
  root["summary"] = std::move(summary);
  detail::pose_json(r, root);
  return root.dump(1) + "\n";
}

void detail::write_tables(const std::string& dir, const std::string& name, const std::string& md,
                          const std::string& csv, const std::string& json) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InvalidInput("cannot create directory " + dir + ": " + ec.message());
  const std::string base = (std::filesystem::path(dir) / name).string();
  write_file_atomic(base + ".md", md);
  write_file_atomic(base + ".csv", csv);
  write_file_atomic(base + ".json", json);
}

void write_experiment(const std::string& dir, const ExperimentResult& r) {
  detail::write_tables(dir, r.experiment, experiment_markdown(r, true), experiment_csv(r),
                       experiment_json(r));
}

}  // namespace tpgmm
