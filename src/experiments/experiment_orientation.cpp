// The orientation part of the sleeve and distant experiments: every model's pose errors (eq. 17
// over positions, the geodesic angle of the orientation, the norm of the reproduced quaternion)
// in the paper's Euclidean treatment and on the manifold (--geometry riemannian), side by side.

#include <cmath>
#include <limits>
#include <sstream>

#include "experiment_detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/techniques.hpp"

namespace tpgmm {

namespace detail {

PoseResult euclidean_pose(const std::string& method, const Model& model, double seconds,
                          const std::string& note, const std::vector<Demonstration>& all,
                          int smooth) {
  PoseResult p;
  p.method = method;
  p.geometry = "euclidean";
  p.seconds = seconds;
  p.note = note;
  p.errors = evaluate_pose(model, all, smooth);
  return p;
}

void riemannian_pose_runs(ExperimentRun& run, const RiemannianSkill& existing,
                          double existing_seconds, const std::vector<Demonstration>& learn,
                          const std::vector<Demonstration>& added, const FitOptions& fo,
                          const std::vector<Demonstration>& all, int smooth,
                          const std::function<void(const std::string&)>& say) {
  auto record = [&](const std::string& method, const ManifoldModel& model, double seconds,
                    const std::string& note) {
    PoseResult p;
    p.method = method;
    p.geometry = "riemannian";
    p.seconds = seconds;
    p.note = note;
    p.errors = evaluate_riemannian(model, all, smooth);
    double a = 0;
    int n = 0;
    for (const auto& e : p.errors) {
      for (const auto& d : added) {
        if (d.name == e.name) {
          a += e.angle_mean_deg;
          ++n;
        }
      }
    }
    say(run.id + ": riemannian " + method + " " + fmt(seconds, 3) + " s; orientation error on " +
        "added " + fmt(a / std::max(1, n)) + " deg");
    run.pose.push_back(std::move(p));
  };
  record("existing", existing.model, existing_seconds, "riemannian fit on the learned");
  // Every technique the registry runs on the manifold.
  AddSettings settings;
  settings.em = fo;
  settings.reg = fo.reg;
  settings.set("smooth", static_cast<std::int64_t>(smooth));
  for (const std::string& method : technique_names(Geometry::Riemannian)) {
    try {
      const RiemannianAddResult r = add(existing, added, method, settings);
      record(method, r.skill.model, r.report.seconds, r.report.summary);
    } catch (const NumericalError& e) {
      PoseResult p;
      p.method = method;
      p.geometry = "riemannian";
      p.failed = true;
      p.note = std::string("failed: ") + e.what();
      run.pose.push_back(std::move(p));
    }
  }
  std::vector<Demonstration> both = learn;
  both.insert(both.end(), added.begin(), added.end());
  const auto t0 = Clock::now();
  const ManifoldFitResult b = fit_riemannian(both, fo);
  record("batch", b.model, seconds_since(t0), "riemannian fit on learned + added");
}

std::string pose_markdown(const ExperimentResult& r) {
  const auto rows = r.pose_summary();
  if (rows.empty()) return "";
  std::ostringstream out;
  out << "\n#### Orientation: the paper's Euclidean treatment and the Riemannian geometry\n\n"
      << "Position: eq. 17 over x, y, z. Angle: the geodesic angle between the reproduced and the "
         "demonstrated rotation, 2 arccos |q̂ . q| in degrees (a Euclidean reproduction is "
         "normalised first). |q| - 1: the largest deviation of a reproduced quaternion's norm from "
         "1, before any normalisation. Riemannian model addition optimises eq. 13 by lbfgs "
         "with its gradient through the manifold GMR (three reproductions' work a gradient), hence "
         "its time.\n\n"
      << "| scenario | method | geometry | position, learned | position, added | angle, learned | "
         "angle, added | max angle | max abs(abs(q) - 1) | time (s) |\n"
      << "|---|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& s : rows) {
    out << "| " << s.scenario << " | " << s.method << " | " << s.geometry << " | "
        << fmt(s.learned_position) << " | " << fmt(s.added_position) << " | "
        << fmt(s.learned_angle) << " | " << fmt(s.added_angle) << " | " << fmt(s.max_angle) << " | "
        << fmt(s.norm_deviation, 2) << " | " << fmt(s.seconds, 3) << " |\n";
  }
  return out.str();
}

void pose_json(const ExperimentResult& r, nlohmann::ordered_json& root) {
  using json = nlohmann::ordered_json;
  const auto rows = r.pose_summary();
  if (rows.empty()) return;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json summary = json::array();
  for (const auto& s : rows) {
    summary.push_back({{"scenario", s.scenario},
                       {"method", s.method},
                       {"geometry", s.geometry},
                       {"runs", s.runs},
                       {"learned_position", num(s.learned_position)},
                       {"added_position", num(s.added_position)},
                       {"learned_angle_deg", num(s.learned_angle)},
                       {"added_angle_deg", num(s.added_angle)},
                       {"max_angle_deg", num(s.max_angle)},
                       {"max_norm_deviation", num(s.norm_deviation)},
                       {"seconds", s.seconds}});
  }
  root["pose_summary"] = std::move(summary);
  for (std::size_t k = 0; k < r.runs.size(); ++k) {
    const auto& run = r.runs[k];
    json list = json::array();
    for (const auto& p : run.pose) {
      json errors = json::array();
      for (const auto& e : p.errors) {
        json row = {{"demo", e.name},
                    {"role", r.role(run, e.name)},
                    {"position", num(e.position)},
                    {"angle_mean_deg", num(e.angle_mean_deg)},
                    {"angle_max_deg", num(e.angle_max_deg)},
                    {"norm_deviation", num(e.norm_deviation)}};
        if (run.together()) row["angle_deg"] = e.angle_deg;  // the figure over time
        errors.push_back(std::move(row));
      }
      list.push_back({{"method", p.method},
                      {"geometry", p.geometry},
                      {"failed", p.failed},
                      {"seconds", p.seconds},
                      {"note", p.note},
                      {"errors", std::move(errors)}});
    }
    root["runs"][k]["pose"] = std::move(list);
  }
}

}  // namespace detail

std::vector<PoseSummary> ExperimentResult::pose_summary() const {
  std::vector<PoseSummary> out;
  for (const bool together : {false, true}) {
    std::vector<const ExperimentRun*> rs;
    for (const auto& r : runs)
      if (r.together() == together && !r.pose.empty()) rs.push_back(&r);
    if (rs.empty()) continue;
    for (const auto& first : rs.front()->pose) {
      PoseSummary s;
      s.scenario = together ? "all together" : "one at a time";
      s.method = first.method;
      s.geometry = first.geometry;
      bool failed = false;
      for (const auto* r : rs) {
        for (const auto& p : r->pose) {
          if (p.method != s.method || p.geometry != s.geometry) continue;
          if (p.failed) {
            failed = true;
            continue;
          }
          double lp = 0, ap = 0, la = 0, aa = 0;
          int nl = 0, na = 0;
          for (const auto& e : p.errors) {
            const std::string ro = role(*r, e.name);
            if (ro == "unseen") continue;
            s.max_angle = std::max(s.max_angle, e.angle_max_deg);
            s.norm_deviation = std::max(s.norm_deviation, e.norm_deviation);
            if (ro == "learned") {
              lp += e.position;
              la += e.angle_mean_deg;
              ++nl;
            } else {
              ap += e.position;
              aa += e.angle_mean_deg;
              ++na;
            }
          }
          s.learned_position += nl ? lp / nl : 0.0;
          s.learned_angle += nl ? la / nl : 0.0;
          s.added_position += na ? ap / na : 0.0;
          s.added_angle += na ? aa / na : 0.0;
          s.seconds += p.seconds;
          ++s.runs;
        }
      }
      const double n = s.runs > 0 ? s.runs : std::numeric_limits<double>::quiet_NaN();
      s.learned_position /= n;
      s.added_position /= n;
      s.learned_angle /= n;
      s.added_angle /= n;
      s.seconds /= n;
      if (failed && s.runs == 0) s.max_angle = s.norm_deviation = std::nan("");
      out.push_back(s);
    }
  }
  return out;
}

}  // namespace tpgmm
