#pragma once
// The paper's experiments (§5-6): learn an existing skill, add demonstrations with each technique
// (one at a time and all together), re-estimate in batch, and measure eq. 17 on every
// demonstration, with the time each step took.
//
//   sweeping  §5.1, Fig. 2-4: learn demo01-06, add each of demo07-10, then all four.
//   grid      Fig. 5-7: learn the inner 3 x 3, add the outer 16 together.
//   sleeve    §5.2, Fig. 11-13: learn the 4 arm-front, add each arm-back, then all four.
//   distant   Fig. 15-16: learn the 4 arm-front, add each distant demonstration, then all three.
//   pbdlib    the shared pbdlib demonstrations (demo_TPGMR01's data): learn demo01-03, add demo04.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/techniques.hpp"

namespace tpgmm {

struct ExperimentOptions {
  std::uint64_t seed = 1;    ///< of the task generator
  int samples = 200;         ///< T of the generated demonstrations
  Eigen::Index K = 0;        ///< 0: the experiment's own (4 as the paper; 3 for pbdlib)
  double reg = 1e-4;         ///< EM regularisation of every fit
  int smooth = 2;            ///< moving average of every reproduction that is measured (paper §5)
  std::string pbdlib_demos;  ///< the pbdlib demonstrations file (experiment "pbdlib")
  /// The real demonstrations of experiment "control" (data/pbdlib-tpgmm01/demos.json: time in
  /// seconds); empty: that task is not run.
  std::string control_demos;
  /// Options of the techniques (every registered technique runs; each reads its own, e.g.
  /// set("optimizer", "bobyqa") for model addition). reg is the experiment's.
  AddSettings techniques;
  std::function<void(const std::string&)> progress;  ///< one line per step
};

/// One model of one run: how it was obtained and how well it reproduces each demonstration.
struct MethodResult {
  std::string method;  ///< "existing", a registered technique (techniques()) or "batch"
  bool failed = false;
  double seconds = 0.0;  ///< wall time of the fit or addition that produced this model
  std::string note;      ///< what the method reported (EM iterations, eq. 13 objective, failure)
  std::vector<DemoError> errors;  ///< eq. 17 for every demonstration of the experiment, in order
  /// Smoothed reproductions (T × D) of the run's added demonstrations and of the first learned one.
  std::vector<std::pair<std::string, Eigen::MatrixXd>> reproductions;
};

/// Orientation (experiments whose demonstrations declare a quaternion part: sleeve, distant): one
/// model's pose errors on every demonstration, in one geometry. The Euclidean rows are the models
/// of `methods` measured again; the riemannian rows are the manifold's existing skill, every
/// registered technique on the manifold and its batch re-estimate.
struct PoseResult {
  std::string method;    ///< "existing", a technique or "batch"
  std::string geometry;  ///< "euclidean" or "riemannian"
  bool failed = false;
  double seconds = 0.0;
  std::string note;
  std::vector<PoseError> errors;  ///< every demonstration of the experiment, in order
};

struct ExperimentRun {
  std::string id;                  ///< e.g. "add demo07" or "add demo07-demo10"
  std::vector<std::string> added;  ///< the demonstrations added in this run
  std::vector<MethodResult> methods;
  std::vector<PoseResult> pose;  ///< empty unless the demonstrations have a quaternion part
  bool together() const { return added.size() > 1; }
};

/// A row of the summary: one method in one scenario, errors averaged over runs and demonstrations.
struct MethodSummary {
  std::string scenario;  ///< "one at a time" or "all together"
  std::string method;
  int runs = 0;
  double learned = 0.0;            ///< mean eq. 17 error on the learned demonstrations
  double added = 0.0;              ///< mean eq. 17 error on the added demonstrations
  double seconds = 0.0;            ///< mean time per run
  double vs_existing_added = 0.0;  ///< (added - existing's added) / existing's added
  double vs_batch_learned = 0.0;   ///< (learned - batch's learned) / batch's learned
};

/// A row of the orientation table: one method in one geometry and scenario, averaged over runs.
struct PoseSummary {
  std::string scenario, method, geometry;
  int runs = 0;
  double learned_position = 0.0, added_position = 0.0;  ///< eq. 17 over positions
  double learned_angle = 0.0, added_angle = 0.0;        ///< mean geodesic angle (degrees)
  double max_angle = 0.0;       ///< the largest angle on learned and added demonstrations
  double norm_deviation = 0.0;  ///< the largest | |q| - 1 | on learned and added
  double seconds = 0.0;
};

struct ExperimentResult {
  std::string experiment;  ///< sweeping, grid, sleeve, distant or pbdlib
  std::string task;        ///< the generator (sweeping, grid, sleeve) or the data file
  std::string description;
  Eigen::Index K = 0;
  double reg = 0.0;
  int smooth = 2;
  std::uint64_t seed = 0;
  std::vector<Demonstration> demos;  ///< every demonstration measured: learn, then candidates
  std::vector<std::string> learn, candidates;
  std::vector<ExperimentRun> runs;
  double seconds = 0.0;  ///< the whole experiment

  /// "learned", "added" or "unseen" (a candidate not added in that run).
  std::string role(const ExperimentRun& run, const std::string& demo) const;
  std::vector<MethodSummary> summary() const;
  /// Empty unless the demonstrations have a quaternion part.
  std::vector<PoseSummary> pose_summary() const;
};

/// sweeping, grid, sleeve, distant, pbdlib.
std::vector<std::string> experiment_names();
/// Runs one experiment (InvalidInput for an unknown name or a missing pbdlib file).
ExperimentResult run_experiment(const std::string& name, const ExperimentOptions& options);

/// The summary table (Markdown); with `details`, also one per-demonstration table per run.
std::string experiment_markdown(const ExperimentResult& result, bool details = true);
/// Long format: experiment,run,method,demo,role,error,seconds,failed.
std::string experiment_csv(const ExperimentResult& result);
/// {"format": "tpgmm.experiment", "version": 1, ...}: settings, demonstrations (t, y, frames),
/// runs with per-demonstration errors and reproductions, summary. What experiments/plot.py reads.
std::string experiment_json(const ExperimentResult& result);
/// Writes DIR/NAME.md, DIR/NAME.csv and DIR/NAME.json (creating DIR).
void write_experiment(const std::string& dir, const ExperimentResult& result);

// ---- chained additions (issue 10) ---------------------------------------------------------------
//
// Learn a few demonstrations, then add the rest one at a time, each addition starting from the
// previous skill, by every registered technique, with the batch re-estimate on the same
// demonstrations at every step. Tasks:
//   grid      learn 3 of the inner 3 x 3, add 10 one at a time (the other inner 6, then 4 outer)
//   sweeping  a long generated sequence (seeds 1 and 2, 20 demonstrations): learn 3, add 10
//   pbdlib    the real demonstrations (--data): learn demo01, add demo02-04

/// One technique (or the batch re-estimate) after one step of the chain.
struct ChainedMethod {
  std::string method;
  bool failed = false;
  std::string note;
  double seconds = 0.0;  ///< this addition's wall time
  double error = 0.0;    ///< mean eq. 17 error (smoothed) over every demonstration seen so far
  double ratio = 0.0;    ///< error / the batch re-estimate's error at this step
  /// Drift of the model against the batch re-estimate, components matched by their time mean in
  /// frame 1: the largest |pi_i - pi_batch_i|, and the mean over components and frames of
  /// log(det Sigma / det Sigma_batch) (negative: covariances shrink).
  double prior_drift = 0.0;
  double logdet_drift = 0.0;
};

struct ChainedStep {
  int additions = 0;                   ///< 1 .. n
  std::string added;                   ///< the demonstration added at this step
  std::vector<ChainedMethod> methods;  ///< every technique, then "batch"
};

struct ChainedResult {
  std::string task, description;
  Eigen::Index K = 0;
  double reg = 0.0;
  int smooth = 2;
  std::vector<std::string> learn, added;
  std::vector<ChainedStep> steps;
  double seconds = 0.0;
};

/// grid, sweeping, pbdlib.
std::vector<std::string> chained_tasks();
/// One chained run (InvalidInput for an unknown task or a missing pbdlib file).
ChainedResult run_chained(const std::string& task, const ExperimentOptions& options);
/// Every chained task: the experiment `tpgmm experiment chained`.
std::vector<ChainedResult> run_chained_all(const ExperimentOptions& options);
/// A table per task: one row per step, per technique error / batch and the drift.
std::string chained_markdown(const std::vector<ChainedResult>& results);
/// Long format: task,step,added,method,error,ratio,prior_drift,logdet_drift,seconds,failed.
std::string chained_csv(const std::vector<ChainedResult>& results);
/// {"format": "tpgmm.chained", "version": 1, "tasks": [...]}: what experiments/plot.py reads.
std::string chained_json(const std::vector<ChainedResult>& results);
/// Writes DIR/chained.md, DIR/chained.csv, DIR/chained.json.
void write_chained(const std::string& dir, const std::vector<ChainedResult>& results);

// ---- control (issue 20 item 6): GMR against linear quadratic tracking ---------------------------
//
// On the sweeping task (learn demo01-06, demo07-10 unseen) and the real pbdlib demonstrations of
// data/pbdlib-tpgmm01 (learn demo01-03, demo04 unseen), each with the skill fitted on the learned
// ones, order 2 and r = 1e-3, the targets from the smoothed reproduction (window `smooth`):
//   tracking  eq. 17 of the GMR mean and of the LQT states' position part (gmr and components
//             targets) on every demonstration, with its own frames and times;
//   push      with the first demonstration's frames, the position pushed by a fixed displacement
//             at mid-time and where Sigmahat is smallest and largest over the interior (25-75 %
//             of the horizon): the variance along the push, u^T Sigmahat u, averaged over the
//             return window [t, t + 0.2]; the distance to the unpushed run (the plan) 0.2 time
//             units later (0.2 s on pbdlib, whose time is in seconds; the sweeping task has the
//             same grid 0.01..2 without a unit) and 20 % of the horizon later;
//   moving    the object frame moves linearly over the first half of the motion; the distance of
//             the executed path to the object's final position (the smallest over the samples
//             within 10 % of the horizon of the object's phase, the sample where the reproduction
//             passes closest to the object's initial position), for the online Controller
//             (replanning on every frame change) against the plan for the initial frames.

struct ControlTracking {
  std::string method;                  ///< "gmr", "lqt gmr", "lqt components"
  std::vector<DemoError> errors;       ///< eq. 17 on every demonstration of the task, in order
  double learned = 0.0, unseen = 0.0;  ///< means over the learned / unseen demonstrations
  double to_gmr = 0.0;  ///< mean over demonstrations and samples of |position - GMR mean|
};

struct ControlPush {
  std::string where;        ///< "mid-time", "smallest trace", "largest trace"
  Eigen::Index sample = 0;  ///< the pushed sample (0-based)
  double t = 0.0;
  double trace = 0.0;              ///< trace of Sigmahat at the pushed sample
  double variance = 0.0;           ///< mean of u^T Sigmahat u over samples sample .. sample + later
  double deviation = 0.0;          ///< |position - plan's position| at sample + later
  double deviation_horizon = 0.0;  ///< the same at sample + later_horizon
  double to_mean = 0.0;            ///< |position - GMR mean| at sample + later
  double end = 0.0;                ///< |position - plan's position| at the last sample
  Eigen::MatrixXd path;            ///< T × D executed positions
};

struct ControlMoving {
  std::string
      method;  ///< "online controller", "plan for the initial frames", "gmr of the moving frames"
  double distance = 0.0;    ///< smallest |y_k - object's final position| over the phase window
  Eigen::Index sample = 0;  ///< where it is reached
  Eigen::MatrixXd path;     ///< T × D
};

struct ControlTask {
  std::string task, description;
  Eigen::Index K = 0;
  std::vector<Demonstration> demos;  ///< learned, then unseen
  std::vector<std::string> learn, unseen;
  std::vector<ControlTracking> tracking;

  std::string situation;           ///< the demonstration whose frames the push and moving runs use
  bool seconds = false;            ///< whether the task's time is in seconds
  Eigen::Index later = 0;          ///< samples from the push to the measure: 0.2 time units
  double later_t = 0.0;            ///< the same in time
  Eigen::Index later_horizon = 0;  ///< 20 % of the horizon, in samples
  Eigen::Index interior_first = 0, interior_last = 0;  ///< the samples searched for Sigmahat
  /// Spearman's rank correlation, over every interior push sample, between the variance along
  /// the push (as ControlPush::variance) and the deviation left `later` samples on.
  double rank_correlation = 0.0;
  Eigen::VectorXd push;           ///< D, the displacement
  Trajectory reproduction;        ///< of the situation, with Sigmahat
  Eigen::VectorXd traces;         ///< trace of Sigmahat per sample
  Eigen::MatrixXd plan;           ///< T × D: the LQT plan's positions (gmr targets)
  double plan_closed_loop = 0.0;  ///< max |closed loop without push - plan| / max |plan|
  std::vector<ControlPush> pushes;
  /// Over every demonstration's frames: how often the deviation after the push where Sigmahat is
  /// smallest is below the one where it is largest, and the mean of each (relative to |push|).
  int push_holds = 0, push_situations = 0;
  /// The same count with the pushes picked by the trace of Sigmahat at the push sample.
  int push_holds_trace = 0;
  double push_small_mean = 0.0, push_large_mean = 0.0;

  std::size_t object_frame = 0;  ///< 0-based
  Eigen::VectorXd object_from, object_to;
  double move_t0 = 0.0, move_t1 = 0.0;
  Eigen::Index phase = 0, window_first = 0, window_last = 0;
  std::size_t replans = 0;  ///< of the online controller
  std::vector<ControlMoving> moving;
  double seconds_taken = 0.0;
};

/// The controller on the orientation task (sleeve, R3 x S3): the riemannian skill's controller on
/// the manifold against the Euclidean controller of the Euclidean skill of the same learned
/// demonstrations (control.hpp), each situation with its own frames and times.
struct OrientationControlRow {
  std::string group;             ///< learned, added, distant
  std::string geometry;          ///< euclidean or riemannian
  double position_to_gmr = 0.0;  ///< the largest distance of its positions to its GMR's
  double angle_to_gmr = 0.0;     ///< the largest angle to its GMR's orientation (degrees)
  double angle_to_demo_mean = 0.0, angle_to_demo_max = 0.0;  ///< against the demonstration
  double norm_deviation = 0.0;  ///< the largest | |q| - 1 | of its states
};
struct OrientationControlPush {
  std::string geometry;
  double at_push = 0.0;   ///< the angle to the undisturbed run at the push's sample (degrees)
  double halved = 0.0;    ///< time until it is below half of that (NaN: never)
  double within3 = 0.0;   ///< time until it is below 3 degrees (NaN: never)
  double end = 0.0;       ///< the angle at the last sample
  Eigen::VectorXd angle;  ///< per sample, to the undisturbed run
};
struct OrientationControl {
  std::string description;
  std::string situation;  ///< the pushed situation's
  std::string shown;      ///< the situation whose angles over time are kept (angle_to_demo)
  Eigen::VectorXd t, t_shown;
  std::vector<OrientationControlRow> rows;
  double push_t = 0.0;
  Eigen::VectorXd push;                        ///< the tangent push (d = 6; the rotation is 2 |u|)
  std::vector<OrientationControlPush> pushes;  ///< riemannian, euclidean
  Eigen::VectorXd angle_to_demo_riemannian, angle_to_demo_euclidean;  ///< `shown`, per sample
  double seconds = 0.0;
};

struct ControlResult {
  int order = 2;
  double r = 1e-3;
  int smooth = 2;
  double reg = 0.0;
  std::uint64_t seed = 0;
  std::vector<ControlTask> tasks;
  OrientationControl orientation;
  double seconds = 0.0;
};

/// The experiment `tpgmm experiment control`: the sweeping task, and the real demonstrations of
/// options.control_demos when given (InvalidInput when that file is missing).
ControlResult run_control(const ExperimentOptions& options);
/// The three tables per task (Markdown).
std::string control_markdown(const ControlResult& result);
/// Long format: task,part,row,quantity,value.
std::string control_csv(const ControlResult& result);
/// {"format": "tpgmm.control", "version": 1, "tasks": [...]}: what experiments/plot.py reads.
std::string control_json(const ControlResult& result);
/// Writes DIR/control.md, DIR/control.csv, DIR/control.json.
void write_control(const std::string& dir, const ControlResult& result);

}  // namespace tpgmm
