// The control experiment (issue 20 item 6): GMR against linear quadratic tracking on the sweeping
// task and the real pbdlib demonstrations — eq. 17 to the demonstrations, the return after a push
// where Sigmahat is small and where it is large, and a moving object followed online.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "experiment_detail.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/experiment.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/skill.hpp"
#include "tpgmm/tasks.hpp"

namespace tpgmm {
namespace {

using detail::Clock;
using detail::fmt;
using detail::seconds_since;
using json = nlohmann::ordered_json;

constexpr int kOrder = 2;
constexpr double kR = 1e-3;
constexpr double kPush = 0.1;            // each position coordinate pushed by +0.1
constexpr double kMove = 0.15;           // the object's origin moves by +0.15 on each coordinate
constexpr std::size_t kObjectFrame = 1;  // frame 2: the object (sweeping), the end (pbdlib)

struct ControlSetup {
  std::string task, description;
  std::vector<Demonstration> learn, unseen;
  Eigen::Index K = 4;
  bool seconds = false;
};

ControlSetup control_setup(const std::string& task, const ExperimentOptions& o) {
  ControlSetup s;
  if (task == "sweeping") {
    TaskOptions to;
    to.seed = o.seed;
    to.samples = o.samples;
    const TaskSet set = make_task("sweeping", to);
    s.learn = set.select(set.learn);
    s.unseen = set.select(set.add);
    s.description = "sweeping (§5.1, seed " + std::to_string(o.seed) +
                    "): learn demo01-06, demo07-10 unseen; K = 4; time 0.01..2 (the pbdlib "
                    "recordings' grid) in no declared unit.";
  } else {
    if (o.control_demos.empty() || !std::filesystem::exists(o.control_demos)) {
      throw InvalidInput("experiment control: the pbdlib demonstrations were not found at '" +
                         o.control_demos + "' (give them with --data)");
    }
    auto demos = read_demonstrations(o.control_demos);
    if (demos.size() < 2) {
      throw InvalidInput("experiment control: " + o.control_demos + " holds fewer than 2 demos");
    }
    s.unseen.push_back(demos.back());
    demos.pop_back();
    s.learn = std::move(demos);
    s.K = 3;
    s.seconds = true;
    s.description = "the real pbdlib demonstrations (" + o.control_demos + ", time in seconds, " +
                    "dt = 0.01 s): learn the first " + std::to_string(s.learn.size()) +
                    ", the last one unseen; K = 3.";
  }
  s.task = task;
  if (o.K > 0) s.K = o.K;
  return s;
}

LqtOptions lqt_options(LqtTarget target, int smooth) {
  LqtOptions lo;
  lo.order = kOrder;
  lo.r = kR;
  lo.target = target;
  lo.smooth = smooth;
  return lo;
}

double position_distance(const Eigen::MatrixXd& a, Eigen::Index ka, const Eigen::MatrixXd& b,
                         Eigen::Index kb, Eigen::Index D) {
  return (a.row(ka).head(D) - b.row(kb).head(D)).norm();
}

// Spearman's rank correlation of two samples of the same size (no ties expected).
double rank_correlation(const std::vector<double>& a, const std::vector<double>& b) {
  auto ranks = [](const std::vector<double>& v) {
    std::vector<std::size_t> order(v.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(),
              [&](std::size_t x, std::size_t y) { return v[x] < v[y]; });
    Eigen::VectorXd r(static_cast<Eigen::Index>(v.size()));
    for (std::size_t k = 0; k < order.size(); ++k)
      r[static_cast<Eigen::Index>(order[k])] = static_cast<double>(k);
    return r;
  };
  Eigen::VectorXd ra = ranks(a), rb = ranks(b);
  ra.array() -= ra.mean();
  rb.array() -= rb.mean();
  return ra.dot(rb) / std::sqrt(ra.squaredNorm() * rb.squaredNorm());
}

// The push runs of one situation: reproduction, plan, and pushes at mid-time and where the
// variance along the push over the return window is smallest and largest over the interior.
struct PushRuns {
  Trajectory rep;
  Eigen::VectorXd traces;
  LqtSolution plan;
  double closed_loop = 0.0;  // max |unpushed closed loop - plan| / max |plan|
  Eigen::Index first = 0, last = 0, later = 0, later_horizon = 0;
  double rank_correlation = 0.0;
  // Picked by the trace of Sigmahat at the push sample instead: does the push at the smallest
  // trace leave less than the one at the largest?
  bool trace_orders = false;
  std::vector<ControlPush> pushes;
};

PushRuns push_runs(const Model& model, const Demonstration& d, const LqtOptions& lo) {
  PushRuns out;
  const Eigen::Index T = d.t.size(), D = model.dim();
  out.plan = lqt(model, d.frames, d.t, lo, {}, &out.rep);
  out.traces.resize(T);
  const Eigen::VectorXd dy = Eigen::VectorXd::Constant(D, kPush), u = dy.normalized();
  Eigen::VectorXd along(T);
  for (Eigen::Index k = 0; k < T; ++k) {
    const auto sigma = out.rep.sigma[static_cast<std::size_t>(k)];
    out.traces[k] = sigma.trace();
    along[k] = u.dot(sigma * u);
  }
  Controller ctl(model, d.t, lo);
  const Eigen::VectorXd x1 = out.plan.x.row(0).transpose();
  const Eigen::MatrixXd free = simulate(ctl, d.frames, x1);
  out.closed_loop = (free - out.plan.x).cwiseAbs().maxCoeff() / out.plan.x.cwiseAbs().maxCoeff();
  const double dt = ctl.chain().dt, horizon = d.t[T - 1] - d.t[0];
  out.later = std::lround(0.2 / dt);
  out.later_horizon = std::lround(0.2 * horizon / dt);
  out.first = static_cast<Eigen::Index>(std::ceil(0.25 * static_cast<double>(T - 1)));
  out.last = std::min(static_cast<Eigen::Index>(std::floor(0.75 * static_cast<double>(T - 1))),
                      T - 1 - std::max(out.later, out.later_horizon));
  if (out.last <= out.first) {
    throw InvalidInput("experiment control: the time grid is too short for the push runs");
  }
  auto run = [&](const std::string& where, Eigen::Index k) {
    ControlPush p;
    p.where = where;
    p.sample = k;
    p.t = d.t[k];
    p.trace = out.traces[k];
    p.variance = along.segment(k, out.later + 1).mean();
    const Eigen::MatrixXd X = simulate(ctl, d.frames, x1, {Push{d.t[k], dy}});
    p.deviation = position_distance(X, k + out.later, out.plan.x, k + out.later, D);
    p.deviation_horizon =
        position_distance(X, k + out.later_horizon, out.plan.x, k + out.later_horizon, D);
    p.to_mean = position_distance(X, k + out.later, out.rep.mean, k + out.later, D);
    p.end = position_distance(X, T - 1, out.plan.x, T - 1, D);
    p.path = X.leftCols(D);
    return p;
  };
  // Every interior push: the rank correlation, and where the variance is smallest and largest.
  std::vector<double> variance, deviation;
  Eigen::Index small = out.first, large = out.first, mid = 0;
  for (Eigen::Index k = out.first; k <= out.last; ++k) {
    ControlPush p = run("", k);
    variance.push_back(p.variance);
    deviation.push_back(p.deviation);
    if (p.variance < variance[static_cast<std::size_t>(small - out.first)]) small = k;
    if (p.variance > variance[static_cast<std::size_t>(large - out.first)]) large = k;
  }
  out.rank_correlation = rank_correlation(variance, deviation);
  const auto interior = out.traces.segment(out.first, out.last - out.first + 1);
  Eigen::Index small_trace = 0, large_trace = 0;
  interior.minCoeff(&small_trace);
  interior.maxCoeff(&large_trace);
  out.trace_orders = deviation[static_cast<std::size_t>(small_trace)] <
                     deviation[static_cast<std::size_t>(large_trace)];
  while (mid + 1 < T && d.t[mid] < 0.5 * (d.t[0] + d.t[T - 1])) ++mid;
  out.pushes.push_back(run("mid-time", mid));
  out.pushes.push_back(run("smallest Sigmahat", small));
  out.pushes.push_back(run("largest Sigmahat", large));
  return out;
}

ControlTracking tracking_row(const std::string& method, const Model& model, const ControlTask& task,
                             const LqtOptions* lo, int smooth) {
  ControlTracking row;
  row.method = method;
  const Eigen::Index D = model.dim();
  if (lo == nullptr) {
    row.errors = evaluate(model, task.demos, smooth);
  } else {
    double lag = 0;
    for (const auto& d : task.demos) {
      Trajectory rep;
      const LqtSolution s = lqt(model, d.frames, d.t, *lo, {}, &rep);
      row.errors.push_back({d.name, mean_euclidean_error(s.x.leftCols(D), d.y)});
      lag += mean_euclidean_error(s.x.leftCols(D), rep.mean);
    }
    row.to_gmr = lag / static_cast<double>(task.demos.size());
  }
  const auto n_learn = static_cast<std::ptrdiff_t>(task.learn.size());
  std::vector<DemoError> learned(row.errors.begin(), row.errors.begin() + n_learn);
  std::vector<DemoError> unseen(row.errors.begin() + n_learn, row.errors.end());
  row.learned = mean_error(learned);
  row.unseen = mean_error(unseen);
  return row;
}

double nearest(const Eigen::MatrixXd& path, const Eigen::VectorXd& p, Eigen::Index first,
               Eigen::Index last, Eigen::Index& at) {
  double best = INFINITY;
  for (Eigen::Index k = first; k <= last; ++k) {
    const double e = (path.row(k).transpose() - p).norm();
    if (e < best) {
      best = e;
      at = k;
    }
  }
  return best;
}

void moving_runs(const Model& model, const Demonstration& d, const LqtOptions& lo,
                 const PushRuns& base, ControlTask& task) {
  const Eigen::Index T = d.t.size(), D = model.dim();
  if (model.frames() <= static_cast<Eigen::Index>(kObjectFrame)) {
    throw InvalidInput("experiment control: the skill has no object frame (frame 2)");
  }
  task.object_frame = kObjectFrame;
  task.object_from = d.frames[kObjectFrame].at(0).b;
  task.object_to = task.object_from + Eigen::VectorXd::Constant(D, kMove);
  task.move_t0 = d.t[0];
  task.move_t1 = 0.5 * (d.t[0] + d.t[T - 1]);
  const FrameMotion motion{kObjectFrame, task.move_t0, task.move_t1,
                           task.object_to - task.object_from};
  // The object's phase: where the reproduction for the initial frames passes closest to it.
  Eigen::Index phase = 0;
  nearest(base.rep.mean, task.object_from, 0, T - 1, phase);
  const auto half = static_cast<Eigen::Index>(std::lround(0.1 * static_cast<double>(T - 1)));
  task.phase = phase;
  task.window_first = std::max<Eigen::Index>(0, phase - half);
  task.window_last = std::min<Eigen::Index>(T - 1, phase + half);

  Controller online(model, d.t, lo);
  const Eigen::MatrixXd X =
      simulate(online, d.frames, base.plan.x.row(0).transpose(), {}, {motion});
  task.replans = online.replans();
  // The GMR of the moving frames, sample by sample (the reference the controller tracks as it
  // replans; not a dynamically feasible path).
  TaskParameters moving(d.frames.size());
  std::vector<std::vector<Frame>> per_sample(d.frames.size(), std::vector<Frame>(T));
  std::vector<Frame> now;
  for (Eigen::Index k = 0; k < T; ++k) {
    frames_at(d.frames, {motion}, d.t, k, now);
    for (std::size_t j = 0; j < now.size(); ++j)
      per_sample[j][static_cast<std::size_t>(k)] = now[j];
  }
  for (std::size_t j = 0; j < moving.size(); ++j) moving[j] = FrameTrack(per_sample[j]);
  ReproduceOptions ro;
  ro.smooth = lo.smooth;
  ro.covariance = false;
  const Eigen::MatrixXd gmr_moving = reproduce(model, moving, d.t, ro).mean;
  for (const auto& [method, path] : std::vector<std::pair<std::string, Eigen::MatrixXd>>{
           {"online controller", X.leftCols(D)},
           {"plan for the initial frames", base.plan.x.leftCols(D)},
           {"gmr of the moving frames", gmr_moving}}) {
    ControlMoving m;
    m.method = method;
    m.distance = nearest(path, task.object_to, task.window_first, task.window_last, m.sample);
    m.path = path;
    task.moving.push_back(std::move(m));
  }
}

ControlTask run_control_task(const std::string& name, const ExperimentOptions& o,
                             const std::function<void(const std::string&)>& say) {
  const auto t0 = Clock::now();
  ControlSetup s = control_setup(name, o);
  ControlTask task;
  task.task = name;
  task.description = s.description;
  task.K = s.K;
  task.seconds = s.seconds;
  for (auto* group : {&s.learn, &s.unseen}) {
    for (const auto& d : *group) {
      (group == &s.learn ? task.learn : task.unseen).push_back(d.name);
      task.demos.push_back(d);
    }
  }
  FitOptions fit;
  fit.K = s.K;
  fit.reg = o.reg;
  const Skill skill = fit_skill(s.learn, fit);
  const Model& model = skill.model;
  say(name + ": skill fitted, K = " + std::to_string(s.K));

  const LqtOptions gmr = lqt_options(LqtTarget::Gmr, o.smooth);
  const LqtOptions components = lqt_options(LqtTarget::Components, o.smooth);
  task.tracking.push_back(tracking_row("gmr", model, task, nullptr, o.smooth));
  task.tracking.push_back(tracking_row("lqt gmr", model, task, &gmr, o.smooth));
  task.tracking.push_back(tracking_row("lqt components", model, task, &components, o.smooth));
  say(name + ": tracking errors");

  const Demonstration& d = task.demos.front();
  task.situation = d.name;
  task.push = Eigen::VectorXd::Constant(model.dim(), kPush);
  PushRuns base = push_runs(model, d, gmr);
  task.reproduction = base.rep;
  task.traces = base.traces;
  task.plan = base.plan.x.leftCols(model.dim());
  task.plan_closed_loop = base.closed_loop;
  task.later = base.later;
  task.later_t = static_cast<double>(base.later) * (d.t[1] - d.t[0]);
  task.later_horizon = base.later_horizon;
  task.rank_correlation = base.rank_correlation;
  task.interior_first = base.first;
  task.interior_last = base.last;
  task.pushes = base.pushes;
  // The same comparison with the frames of every demonstration.
  for (const auto& other : task.demos) {
    const PushRuns r = &other == &d ? base : push_runs(model, other, gmr);
    const double small = r.pushes[1].deviation, large = r.pushes[2].deviation;
    task.push_holds += small < large ? 1 : 0;
    task.push_holds_trace += r.trace_orders ? 1 : 0;
    ++task.push_situations;
    task.push_small_mean += small / task.push.norm();
    task.push_large_mean += large / task.push.norm();
  }
  task.push_small_mean /= task.push_situations;
  task.push_large_mean /= task.push_situations;
  say(name + ": pushes");
  moving_runs(model, d, gmr, base, task);
  task.seconds_taken = seconds_since(t0);
  say(name + ": moving object, " + fmt(task.seconds_taken, 3) + " s");
  return task;
}

std::string time_text(const ControlTask& t) {
  return fmt(t.later_t, 3) + (t.seconds ? " s" : " time units");
}

}  // namespace

ControlResult run_control(const ExperimentOptions& o) {
  const auto t0 = Clock::now();
  if (o.smooth < 1) throw InvalidInput("experiment: smooth must be at least 1");
  if (!(o.reg >= 0) || !std::isfinite(o.reg))
    throw InvalidInput("experiment: reg must be finite and >= 0");
  auto say = [&](const std::string& line) {
    if (o.progress) o.progress("experiment control: " + line);
  };
  if (!o.control_demos.empty() && !std::filesystem::exists(o.control_demos)) {
    throw InvalidInput("experiment control: the pbdlib demonstrations were not found at '" +
                       o.control_demos + "' (give them with --data)");
  }
  ControlResult res;
  res.order = kOrder;
  res.r = kR;
  res.smooth = o.smooth;
  res.reg = o.reg;
  res.seed = o.seed;
  res.tasks.push_back(run_control_task("sweeping", o, say));
  if (!o.control_demos.empty()) res.tasks.push_back(run_control_task("pbdlib", o, say));
  res.orientation = detail::run_orientation_control(o, say);
  res.seconds = seconds_since(t0);
  say("done in " + fmt(res.seconds, 3) + " s");
  return res;
}

std::string control_markdown(const ControlResult& r) {
  std::ostringstream out;
  out << "### Experiment `control`: GMR against linear quadratic tracking (order " << r.order
      << ", r = " << r.r << ", smoothing window " << r.smooth << ", reg " << r.reg << ", seed "
      << r.seed << ")\n\nTotal run time " << fmt(r.seconds, 3) << " s.\n";
  for (const auto& t : r.tasks) {
    out << "\n#### " << t.task << "\n\n" << t.description << "\n\n";
    out << "Tracking: eq. 17 of the GMR mean and of the LQT states' position part on every "
           "demonstration (its own frames and times; the LQT from [yhat_1; 0]); the last column "
           "is the mean distance of the LQT positions to the GMR mean they track.\n\n"
        << "| method | eq. 17, learned | eq. 17, unseen | distance to the GMR mean |\n"
        << "|---|---:|---:|---:|\n";
    for (const auto& row : t.tracking) {
      out << "| " << row.method << " | " << fmt(row.learned) << " | " << fmt(row.unseen) << " | "
          << (row.method == "gmr" ? std::string("0") : fmt(row.to_gmr)) << " |\n";
    }
    const double push = t.push.norm();
    const auto interior =
        t.traces.segment(t.interior_first, t.interior_last - t.interior_first + 1);
    out << "\nPush: with the frames of " << t.situation << ", the position pushed by "
        << fmt(t.push[0]) << " on each coordinate (|push| = " << fmt(push)
        << ") at mid-time and where Sigmahat is smallest and largest over the interior (samples "
        << t.interior_first + 1 << ".." << t.interior_last + 1
        << "): the variance along the push, u^T Sigmahat u, averaged over the return window [t, t "
           "+ "
        << time_text(t) << "]. Measured: the distance to the unpushed run (the plan) "
        << time_text(t) << " later (" << t.later << " samples) and 20 % of the horizon later ("
        << t.later_horizon
        << " samples). Trace of Sigmahat over the interior: " << fmt(interior.minCoeff()) << " .. "
        << fmt(interior.maxCoeff())
        << ". Closed loop without a push against the plan: " << fmt(t.plan_closed_loop, 2)
        << " (max relative difference).\n\n"
        << "| push at | t | trace of Sigmahat at t | variance along the push | distance to the "
           "plan "
        << time_text(t) << " later | of the push | 20 % of the horizon later | distance to the "
        << "GMR mean " << time_text(t) << " later | left at the end |\n"
        << "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& p : t.pushes) {
      out << "| " << p.where << " | " << fmt(p.t) << " | " << fmt(p.trace) << " | "
          << fmt(p.variance) << " | " << fmt(p.deviation) << " | "
          << fmt(100.0 * p.deviation / push, 3) << " % | " << fmt(p.deviation_horizon, 3) << " | "
          << fmt(p.to_mean) << " | " << fmt(p.end, 2) << " |\n";
    }
    out << "\nOver every interior push sample of " << t.situation
        << ", Spearman's rank correlation between the variance along the push and the distance "
           "left "
        << time_text(t) << " later: " << fmt(t.rank_correlation, 2) << ".\n";
    out << "With the frames of each of the " << t.push_situations
        << " demonstrations: the push where Sigmahat is smallest leaves less " << time_text(t)
        << " later than the one where it is largest in " << t.push_holds << " of "
        << t.push_situations << " (mean fraction of the push left "
        << fmt(100.0 * t.push_small_mean, 3) << " % against " << fmt(100.0 * t.push_large_mean, 3)
        << " %). Picked by the trace of Sigmahat at the push sample instead, in "
        << t.push_holds_trace << " of " << t.push_situations << ".\n\n";
    out << "Moving object: frame " << t.object_frame + 1 << " of " << t.situation
        << " moves linearly from (" << fmt(t.object_from[0]) << ", " << fmt(t.object_from[1])
        << ") to (" << fmt(t.object_to[0]) << ", " << fmt(t.object_to[1])
        << ") over t = " << fmt(t.move_t0) << ".." << fmt(t.move_t1)
        << "; distance of each path to the final position, the smallest over samples "
        << t.window_first + 1 << ".." << t.window_last + 1 << " (the object's phase: sample "
        << t.phase + 1 << "). The online controller replanned " << t.replans << " times.\n\n"
        << "| path | distance to the object's final position | at t |\n|---|---:|---:|\n";
    for (const auto& m : t.moving) {
      out << "| " << m.method << " | " << fmt(m.distance) << " | "
          << fmt(t.reproduction.t[m.sample]) << " |\n";
    }
    out << "\nRun time of this task " << fmt(t.seconds_taken, 3) << " s.\n";
  }
  out << detail::orientation_control_markdown(r.orientation);
  return out.str();
}

std::string control_csv(const ControlResult& r) {
  std::ostringstream out;
  out.precision(17);
  out << "task,part,row,quantity,value\n";
  for (const auto& t : r.tasks) {
    for (const auto& row : t.tracking) {
      for (const auto& e : row.errors)
        out << t.task << ",tracking," << row.method << ",eq17 " << e.name << "," << e.error << "\n";
      out << t.task << ",tracking," << row.method << ",to_gmr," << row.to_gmr << "\n";
    }
    for (const auto& p : t.pushes) {
      out << t.task << ",push," << p.where << ",t," << p.t << "\n";
      out << t.task << ",push," << p.where << ",trace," << p.trace << "\n";
      out << t.task << ",push," << p.where << ",variance," << p.variance << "\n";
      out << t.task << ",push," << p.where << ",deviation," << p.deviation << "\n";
      out << t.task << ",push," << p.where << ",deviation_horizon," << p.deviation_horizon << "\n";
      out << t.task << ",push," << p.where << ",to_mean," << p.to_mean << "\n";
    }
    for (const auto& m : t.moving)
      out << t.task << ",moving," << m.method << ",distance," << m.distance << "\n";
  }
  detail::orientation_control_csv(r.orientation, out);
  return out.str();
}

namespace {
using detail::matrix_json;
json vec(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
}  // namespace

std::string control_json(const ControlResult& r) {
  json root;
  root["format"] = "tpgmm.control";
  root["version"] = 1;
  root["order"] = r.order;
  root["r"] = r.r;
  root["smooth"] = r.smooth;
  root["reg"] = r.reg;
  root["seed"] = r.seed;
  root["seconds"] = r.seconds;
  json tasks = json::array();
  for (const auto& t : r.tasks) {
    json task;
    task["task"] = t.task;
    task["description"] = t.description;
    task["K"] = t.K;
    task["learn"] = t.learn;
    task["unseen"] = t.unseen;
    task["demos"] = json::parse(demonstrations_to_json(t.demos))["demos"];
    json tracking = json::array();
    for (const auto& row : t.tracking) {
      json errors = json::array();
      for (const auto& e : row.errors) errors.push_back({{"demo", e.name}, {"error", e.error}});
      tracking.push_back({{"method", row.method},
                          {"learned", row.learned},
                          {"unseen", row.unseen},
                          {"to_gmr", row.to_gmr},
                          {"errors", std::move(errors)}});
    }
    task["tracking"] = std::move(tracking);
    json sigma = json::array();
    for (const auto& s : t.reproduction.sigma) sigma.push_back(matrix_json(Eigen::MatrixXd(s)));
    task["situation"] = {{"demo", t.situation},
                         {"t", vec(t.reproduction.t)},
                         {"mean", matrix_json(t.reproduction.mean)},
                         {"sigma", std::move(sigma)},
                         {"trace", vec(t.traces)},
                         {"plan", matrix_json(t.plan)},
                         {"plan_closed_loop", t.plan_closed_loop}};
    json pushes = json::array();
    for (const auto& p : t.pushes) {
      pushes.push_back({{"where", p.where},
                        {"sample", p.sample},
                        {"t", p.t},
                        {"trace", p.trace},
                        {"variance", p.variance},
                        {"deviation", p.deviation},
                        {"deviation_horizon", p.deviation_horizon},
                        {"to_mean", p.to_mean},
                        {"end", p.end},
                        {"path", matrix_json(p.path)}});
    }
    task["push"] = {{"dy", vec(t.push)},
                    {"seconds", t.seconds},
                    {"later", t.later},
                    {"later_t", t.later_t},
                    {"later_horizon", t.later_horizon},
                    {"rank_correlation", t.rank_correlation},
                    {"interior", {t.interior_first, t.interior_last}},
                    {"holds", t.push_holds},
                    {"holds_by_trace", t.push_holds_trace},
                    {"situations", t.push_situations},
                    {"small_mean", t.push_small_mean},
                    {"large_mean", t.push_large_mean},
                    {"runs", std::move(pushes)}};
    json moving = json::array();
    for (const auto& m : t.moving) {
      moving.push_back({{"method", m.method},
                        {"distance", m.distance},
                        {"sample", m.sample},
                        {"path", matrix_json(m.path)}});
    }
    task["moving"] = {{"frame", t.object_frame},
                      {"from", vec(t.object_from)},
                      {"to", vec(t.object_to)},
                      {"t0", t.move_t0},
                      {"t1", t.move_t1},
                      {"phase", t.phase},
                      {"window", {t.window_first, t.window_last}},
                      {"replans", t.replans},
                      {"runs", std::move(moving)}};
    task["seconds"] = t.seconds_taken;
    tasks.push_back(std::move(task));
  }
  root["tasks"] = std::move(tasks);
  if (!r.orientation.rows.empty())
    root["orientation"] = detail::orientation_control_json(r.orientation);
  return root.dump(1) + "\n";
}

void write_control(const std::string& dir, const ControlResult& r) {
  detail::write_tables(dir, "control", control_markdown(r), control_csv(r), control_json(r));
}

}  // namespace tpgmm
