// Chained additions (issue 10): learn a few, add the rest one at a time, each addition from the
// previous skill, by every registered technique, with the batch re-estimate at every step.

#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "experiment_detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/experiment.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/tasks.hpp"

namespace tpgmm {
namespace {

using detail::Clock;
using detail::fmt;
using detail::seconds_since;
using json = nlohmann::ordered_json;

struct ChainSetup {
  std::string description;
  std::vector<Demonstration> learn, add;
  Eigen::Index K = 4;
};

ChainSetup chain_setup(const std::string& task, const ExperimentOptions& o) {
  ChainSetup s;
  TaskOptions to;
  to.seed = o.seed;
  to.samples = o.samples;
  if (task == "grid") {
    const TaskSet g = make_grid(to);
    const auto inner = g.select(g.learn), outer = g.select(g.add);
    s.learn.assign(inner.begin(), inner.begin() + 3);
    s.add.assign(inner.begin() + 3, inner.end());
    s.add.insert(s.add.end(), outer.begin(), outer.begin() + 4);
    s.description =
        "grid (Fig. 5-6): learn 3 of the inner 3 x 3, add the other 6 inner and 4 "
        "outer positions one at a time; K = 4.";
  } else if (task == "sweeping") {
    std::vector<Demonstration> all;
    for (std::uint64_t k = 0; k < 2; ++k) {
      to.seed = o.seed + k;
      for (auto d : make_sweeping(to).demos) {
        d.name = "s" + std::to_string(to.seed) + "_" + d.name;
        all.push_back(std::move(d));
      }
    }
    s.learn.assign(all.begin(), all.begin() + 3);
    s.add.assign(all.begin() + 3, all.begin() + 13);
    s.description = "sweeping (§5.1): a long generated sequence (seeds " + std::to_string(o.seed) +
                    " and " + std::to_string(o.seed + 1) +
                    ", 20 demonstrations); learn the first 3, add the next 10 one at a time; "
                    "K = 4.";
  } else if (task == "pbdlib") {
    if (o.pbdlib_demos.empty() || !std::filesystem::exists(o.pbdlib_demos))
      throw InvalidInput("experiment chained: the pbdlib demonstrations were not found at '" +
                         o.pbdlib_demos + "' (give them with --data)");
    auto demos = read_demonstrations(o.pbdlib_demos);
    if (demos.size() < 2)
      throw InvalidInput("experiment chained: " + o.pbdlib_demos + " holds fewer than 2 demos");
    s.learn.assign(demos.begin(), demos.begin() + 1);
    s.add.assign(demos.begin() + 1, demos.end());
    s.K = 3;
    s.description = "the real pbdlib demonstrations (" + o.pbdlib_demos +
                    "): learn the first, add the others one at a time; K = 3.";
  } else {
    throw InvalidInput("unknown chained task '" + task + "' (expected grid, sweeping or pbdlib)");
  }
  if (o.K > 0) s.K = o.K;
  return s;
}

// Components ordered by their time mean in frame 1.
std::vector<Eigen::Index> by_time(const Model& m) {
  std::vector<Eigen::Index> idx(static_cast<std::size_t>(m.components()));
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(),
            [&](Eigen::Index a, Eigen::Index b) { return m.mu(0, a)[0] < m.mu(0, b)[0]; });
  return idx;
}

void drift(const Model& m, const Model& batch, ChainedMethod& r) {
  const auto a = by_time(m), b = by_time(batch);
  double prior = 0.0, logdet = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    prior = std::max(prior, std::abs(m.priors()[a[k]] - batch.priors()[b[k]]));
    for (Eigen::Index j = 0; j < m.frames(); ++j) {
      logdet += std::log(m.sigma(j, a[k]).determinant() / batch.sigma(j, b[k]).determinant());
    }
  }
  r.prior_drift = prior;
  r.logdet_drift = logdet / static_cast<double>(a.size() * static_cast<std::size_t>(m.frames()));
}

}  // namespace

std::vector<std::string> chained_tasks() { return {"grid", "sweeping", "pbdlib"}; }

ChainedResult run_chained(const std::string& task, const ExperimentOptions& o) {
  const auto t_all = Clock::now();
  const ChainSetup s = chain_setup(task, o);
  ChainedResult res;
  res.task = task;
  res.description = s.description;
  res.K = s.K;
  res.reg = o.reg;
  res.smooth = o.smooth;
  for (const auto& d : s.learn) res.learn.push_back(d.name);
  for (const auto& d : s.add) res.added.push_back(d.name);
  FitOptions fo;
  fo.K = s.K;
  fo.reg = o.reg;
  AddSettings settings = o.techniques;
  settings.reg = o.reg;

  const Skill existing = fit_skill(s.learn, fo);
  std::vector<Skill> skills(techniques().size(), existing);
  std::vector<bool> failed(techniques().size(), false);
  std::vector<Demonstration> seen = s.learn;
  for (std::size_t step = 0; step < s.add.size(); ++step) {
    const std::vector<Demonstration> nd = {s.add[step]};
    ChainedStep cs;
    cs.additions = static_cast<int>(step + 1);
    cs.added = s.add[step].name;
    const auto t0 = Clock::now();
    const AddResult batch = batch_refit(seen, nd, fo);
    seen.push_back(s.add[step]);
    ChainedMethod b;
    b.method = "batch";
    b.seconds = seconds_since(t0);
    b.note = batch.report.summary;
    b.error = mean_error(evaluate(batch.skill.model, seen, o.smooth));
    b.ratio = 1.0;
    for (std::size_t k = 0; k < techniques().size(); ++k) {
      const Technique& t = techniques()[k];
      ChainedMethod r;
      r.method = t.name;
      if (failed[k]) {
        r.failed = true;
        r.note = "failed at an earlier step";
      } else {
        const auto t1 = Clock::now();
        try {
          AddResult a = t.run(skills[k], nd, settings);
          r.seconds = a.report.seconds;
          r.note = a.report.summary;
          skills[k] = std::move(a.skill);
          r.error = mean_error(evaluate(skills[k].model, seen, o.smooth));
          r.ratio = r.error / b.error;
          drift(skills[k].model, batch.skill.model, r);
        } catch (const NumericalError& e) {
          failed[k] = true;
          r.failed = true;
          r.seconds = seconds_since(t1);
          r.note = std::string("failed: ") + e.what();
        }
      }
      if (r.failed) {
        r.error = r.ratio = r.prior_drift = r.logdet_drift =
            std::numeric_limits<double>::quiet_NaN();
      }
      cs.methods.push_back(std::move(r));
    }
    cs.methods.push_back(std::move(b));
    if (o.progress) {
      std::string line = "chained " + task + ": step " + std::to_string(step + 1) + "/" +
                         std::to_string(s.add.size()) + " (" + cs.added + ")";
      for (const auto& m : cs.methods)
        if (m.method != "batch") line += ", " + m.method + " " + fmt(m.ratio) + " x batch";
      o.progress(line);
    }
    res.steps.push_back(std::move(cs));
  }
  res.seconds = seconds_since(t_all);
  return res;
}

std::vector<ChainedResult> run_chained_all(const ExperimentOptions& o) {
  std::vector<ChainedResult> out;
  for (const auto& t : chained_tasks()) out.push_back(run_chained(t, o));
  return out;
}

std::string chained_markdown(const std::vector<ChainedResult>& results) {
  std::ostringstream out;
  out << "### Experiment `chained`: additions one at a time, each from the previous skill\n\n"
         "Error: mean eq. 17 error (smoothing window "
      << (results.empty() ? 2 : results.front().smooth)
      << ") over every demonstration seen so far; each technique's as a multiple of the batch "
         "re-estimate's on the same demonstrations (1.00 = batch; below 1 is better than "
         "batch). Drift against batch, components matched by time: largest prior difference; "
         "mean log det(Sigma / Sigma_batch) (negative: covariances shrink).\n";
  for (const auto& r : results) {
    out << "\n#### " << r.task << ": K = " << r.K << ", reg = " << r.reg << " ("
        << fmt(r.seconds, 3) << " s)\n\n"
        << r.description << "\n\n| step | added | batch error |";
    if (r.steps.empty()) continue;
    for (const auto& m : r.steps.front().methods)
      if (m.method != "batch") out << " " << m.method << " / batch |";
    out << "\n|---:|---|---:|";
    for (std::size_t k = 1; k < r.steps.front().methods.size(); ++k) out << "---:|";
    out << "\n";
    for (const auto& s : r.steps) {
      out << "| " << s.additions << " | " << s.added << " | " << fmt(s.methods.back().error)
          << " |";
      for (const auto& m : s.methods)
        if (m.method != "batch") out << " " << (m.failed ? "failed" : fmt(m.ratio, 4)) << " |";
      out << "\n";
    }
    out << "\n| technique | worst ratio | last ratio | prior drift (last) | log det drift (last) | "
           "ms per addition (mean) |\n|---|---:|---:|---:|---:|---:|\n";
    const auto& first = r.steps.front().methods;
    for (std::size_t k = 0; k < first.size(); ++k) {
      double worst = 0.0, secs = 0.0;
      for (const auto& s : r.steps) {
        worst = std::max(worst, s.methods[k].failed ? HUGE_VAL : s.methods[k].ratio);
        secs += s.methods[k].seconds;
      }
      const auto& last = r.steps.back().methods[k];
      out << "| " << first[k].method << " | " << fmt(worst) << " | " << fmt(last.ratio) << " | "
          << fmt(last.prior_drift, 3) << " | " << fmt(last.logdet_drift, 3) << " | "
          << fmt(1e3 * secs / static_cast<double>(r.steps.size()), 3) << " |\n";
    }
  }
  return out.str();
}

std::string chained_csv(const std::vector<ChainedResult>& results) {
  std::ostringstream out;
  out.precision(17);
  out << "task,step,added,method,error,ratio,prior_drift,logdet_drift,seconds,failed\n";
  for (const auto& r : results)
    for (const auto& s : r.steps)
      for (const auto& m : s.methods)
        out << r.task << "," << s.additions << "," << s.added << "," << m.method << "," << m.error
            << "," << m.ratio << "," << m.prior_drift << "," << m.logdet_drift << "," << m.seconds
            << "," << (m.failed ? 1 : 0) << "\n";
  return out.str();
}

std::string chained_json(const std::vector<ChainedResult>& results) {
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json root;
  root["format"] = "tpgmm.chained";
  root["version"] = 1;
  root["metric"] =
      "mean eq. 17 error over every demonstration seen so far; ratio = error / batch error";
  json tasks = json::array();
  for (const auto& r : results) {
    json steps = json::array();
    for (const auto& s : r.steps) {
      json methods = json::array();
      for (const auto& m : s.methods) {
        methods.push_back({{"method", m.method},
                           {"failed", m.failed},
                           {"error", num(m.error)},
                           {"ratio", num(m.ratio)},
                           {"prior_drift", num(m.prior_drift)},
                           {"logdet_drift", num(m.logdet_drift)},
                           {"seconds", m.seconds},
                           {"note", m.note}});
      }
      steps.push_back(
          {{"additions", s.additions}, {"added", s.added}, {"methods", std::move(methods)}});
    }
    tasks.push_back({{"task", r.task},
                     {"description", r.description},
                     {"K", r.K},
                     {"reg", r.reg},
                     {"smooth", r.smooth},
                     {"seconds", r.seconds},
                     {"learn", r.learn},
                     {"added", r.added},
                     {"steps", std::move(steps)}});
  }
  root["tasks"] = std::move(tasks);
  return root.dump(1) + "\n";
}

void write_chained(const std::string& dir, const std::vector<ChainedResult>& results) {
  detail::write_tables(dir, "chained", chained_markdown(results), chained_csv(results),
                       chained_json(results));
}

}  // namespace tpgmm
