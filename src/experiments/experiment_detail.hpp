#pragma once
// What the two experiment runners (experiment.cpp, experiment_chained.cpp) share: their clock and
// the number format of their tables. Private to tpgmm_experiments.

#include <chrono>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tpgmm/experiment.hpp"

namespace tpgmm::detail {

using Clock = std::chrono::steady_clock;

/// Seconds since t0 (the incremental driver's, src/incremental/driver.cpp).
double seconds_since(Clock::time_point t0);

/// `v` with `digits` significant digits, "n/a" if not finite (the tables' numbers).
std::string fmt(double v, int digits = 4);

/// A matrix as a JSON array of rows.
nlohmann::ordered_json matrix_json(const Eigen::MatrixXd& m);

/// Writes DIR/NAME.md, DIR/NAME.csv and DIR/NAME.json (creating DIR).
void write_tables(const std::string& dir, const std::string& name, const std::string& md,
                  const std::string& csv, const std::string& json);

// ---- orientation (src/experiments/experiment_orientation.cpp) ----------------------------------

/// A Euclidean model's pose errors on every demonstration (the paper's treatment).
PoseResult euclidean_pose(const std::string& method, const Model& model, double seconds,
                          const std::string& note, const std::vector<Demonstration>& all,
                          int smooth);
/// The manifold's rows of one run: its existing skill (fitted once, passed in), generative,
/// addition, direct, stats (every technique the registry runs on the manifold), and the batch
/// re-estimate on learned + added.
void riemannian_pose_runs(ExperimentRun& run, const RiemannianSkill& existing,
                          double existing_seconds, const std::vector<Demonstration>& learn,
                          const std::vector<Demonstration>& added, const FitOptions& fo,
                          const std::vector<Demonstration>& all, int smooth,
                          const std::function<void(const std::string&)>& say);
/// The orientation table (Markdown), empty without pose results.
std::string pose_markdown(const ExperimentResult& r);
/// The JSON of the pose results: "pose_summary" and, per run, "pose" (angle per sample for the
/// runs that add all candidates together, for the figure of orientation error over time).
void pose_json(const ExperimentResult& r, nlohmann::ordered_json& root);

// The orientation part of `tpgmm experiment control` (experiment_control_orientation.cpp): the
// sleeve's controller on the manifold against the Euclidean one, its table, CSV rows and JSON.
OrientationControl run_orientation_control(const ExperimentOptions& options,
                                           const std::function<void(const std::string&)>& say);
std::string orientation_control_markdown(const OrientationControl& control);
void orientation_control_csv(const OrientationControl& control, std::ostream& out);
nlohmann::ordered_json orientation_control_json(const OrientationControl& control);

}  // namespace tpgmm::detail
