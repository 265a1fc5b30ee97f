// The orientation part of `tpgmm experiment control`: on the sleeve task (positions and a unit
// quaternion, R3 x S3) the riemannian skill's controller on the manifold against the Euclidean
// controller of the Euclidean skill of the same demonstrations (include/tpgmm/control.hpp): how
// closely each tracks its GMR, how far its orientation is from the demonstration's, whether its
// states are rotations, and how each answers a push on the orientation.

#include <cmath>
#include <limits>
#include <sstream>

#include "experiment_detail.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/manifold.hpp"
#include "tpgmm/tasks.hpp"

namespace tpgmm::detail {

namespace {

using manifold::Quat;
constexpr Eigen::Index kQuat = 3;  // the quaternion's first entry in y = [x y z qx qy qz qw]
constexpr double kPushT = 0.8;
constexpr double kPushTangent = 0.25;  // about x: a rotation of 2 * 0.25 rad = 28.6 degrees

Quat quat_of(const Eigen::Ref<const Eigen::RowVectorXd>& row) {
  return row.segment<4>(kQuat).transpose();
}

// The pose parts (the first D columns) of the states compared by pose_error (riemannian.hpp): the
// geodesic angle per sample, its mean and largest, the first run's largest | |q| - 1 |.
PoseError pose_error_of(const Space& space, const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const Eigen::Index D = space.ambient_dim();
  return pose_error(space, a.leftCols(D), b.leftCols(D));
}

// The push's answer: the angle to the undisturbed run from the push's sample on.
OrientationControlPush push_answer(const Space& space, const std::string& geometry,
                                   const Eigen::MatrixXd& pushed,
                                   const Eigen::MatrixXd& undisturbed, const Eigen::VectorXd& t,
                                   Eigen::Index k0) {
  OrientationControlPush p;
  p.geometry = geometry;
  const std::vector<double> angle = pose_error_of(space, pushed, undisturbed).angle_deg;
  p.angle =
      Eigen::Map<const Eigen::VectorXd>(angle.data(), static_cast<Eigen::Index>(angle.size()));
  p.at_push = p.angle[k0];
  p.halved = p.within3 = std::numeric_limits<double>::quiet_NaN();
  for (Eigen::Index k = k0; k < t.size(); ++k) {
    if (std::isnan(p.halved) && p.angle[k] < 0.5 * p.at_push) p.halved = t[k] - t[k0];
    if (std::isnan(p.within3) && p.angle[k] < 3.0) p.within3 = t[k] - t[k0];
  }
  p.end = p.angle[t.size() - 1];
  return p;
}

}  // namespace

OrientationControl run_orientation_control(const ExperimentOptions& o,
                                           const std::function<void(const std::string&)>& say) {
  const auto t0 = Clock::now();
  TaskOptions to;
  to.seed = o.seed;
  to.samples = o.samples;
  const TaskSet set = make_task("sleeve", to);
  FitOptions fo;
  fo.K = o.K > 0 ? o.K : 4;
  fo.reg = o.reg;
  const auto learn = set.select(set.learn);
  const Space& space = learn.front().space;  // R3 x S3
  const Model euclidean = fit(learn, fo).model;
  const ManifoldModel riemannian = fit_riemannian(learn, fo).model;
  say("sleeve: both skills fitted, K = " + std::to_string(fo.K));
  LqtOptions lo;
  lo.order = 2;
  lo.r = 1e-3;
  lo.smooth = o.smooth;

  OrientationControl out;
  out.description = "sleeve (seed " + std::to_string(o.seed) + "): learn " + set.learn.front() +
                    "-" + set.learn.back() + ", K = " + std::to_string(fo.K) +
                    "; every situation with its own frames and times; order 2, r = 1e-3.";
  const std::vector<std::pair<std::string, std::vector<std::string>>> groups = {
      {"learned", set.learn}, {"added", set.add}, {"distant", set.distant}};
  out.shown = set.add.front();
  for (const auto& [group, names] : groups) {
    OrientationControlRow rows[2];
    rows[0].geometry = "riemannian";
    rows[1].geometry = "euclidean";
    double mean[2] = {0.0, 0.0};
    for (const auto& d : set.select(names)) {
      Trajectory rrep, erep;
      const ManifoldLqtSolution R = lqt(riemannian, d.frames, d.t, lo, {}, &rrep);
      const LqtSolution E = lqt(euclidean, d.frames, d.t, lo, {}, &erep);
      const Eigen::MatrixXd epose = E.x.leftCols(euclidean.dim());
      const Eigen::MatrixXd* pose[2] = {&R.pose, &epose};
      const Eigen::MatrixXd* gmr[2] = {&rrep.mean, &erep.mean};
      for (int g = 0; g < 2; ++g) {
        OrientationControlRow& row = rows[g];
        for (Eigen::Index k = 0; k < d.t.size(); ++k) {
          row.position_to_gmr = std::max(row.position_to_gmr,
                                         (pose[g]->row(k).head(3) - gmr[g]->row(k).head(3)).norm());
        }
        const PoseError to_gmr = pose_error_of(space, *pose[g], *gmr[g]);
        const PoseError to_demo = pose_error_of(space, *pose[g], d.y);
        row.norm_deviation = std::max(row.norm_deviation, to_demo.norm_deviation);
        row.angle_to_gmr = std::max(row.angle_to_gmr, to_gmr.angle_max_deg);
        row.angle_to_demo_max = std::max(row.angle_to_demo_max, to_demo.angle_max_deg);
        mean[g] += to_demo.angle_mean_deg / static_cast<double>(names.size());
        if (d.name == out.shown) {
          (g == 0 ? out.angle_to_demo_riemannian : out.angle_to_demo_euclidean) =
              Eigen::Map<const Eigen::VectorXd>(to_demo.angle_deg.data(), d.t.size());
          out.t_shown = d.t;
        }
      }
    }
    for (int g = 0; g < 2; ++g) {
      rows[g].group = group;
      rows[g].angle_to_demo_mean = mean[g];
      out.rows.push_back(rows[g]);
    }
  }
  say("sleeve: tracking of both controllers");

  // The push: the orientation turned by 2 |u| about x at the first sample with t >= kPushT, on
  // the manifold a tangent push (y <- Exp_y(u)); for the Euclidean controller the same rotation
  // applied to its state's quaternion (q <- exp(u) ⊗ q, as four numbers), its other entries kept.
  const Demonstration d = set.select({set.learn.front()}).front();
  out.situation = d.name;
  out.t = d.t;
  out.push_t = kPushT;
  out.push = Eigen::VectorXd::Zero(6);
  out.push[3] = kPushTangent;
  Eigen::Index k0 = 0;
  while (d.t[k0] < kPushT) ++k0;
  {
    const ManifoldLqtSolution plan = lqt(riemannian, d.frames, d.t, lo);
    ManifoldController ctl(riemannian, d.t, lo);
    const Eigen::MatrixXd run =
        simulate(ctl, d.frames, plan.state.row(0).transpose(), {Push{kPushT, out.push}});
    out.pushes.push_back(push_answer(space, "riemannian", run, plan.state, d.t, k0));
  }
  {
    const LqtSolution plan = lqt(euclidean, d.frames, d.t, lo);
    const Quat q = quat_of(plan.x.row(k0));
    const Quat turned = manifold::quat_mul(manifold::quat_exp(out.push.tail<3>()), q);
    Eigen::VectorXd dy = Eigen::VectorXd::Zero(euclidean.dim());
    dy.segment<4>(kQuat) = turned - q;
    Controller ctl(euclidean, d.t, lo);
    const Eigen::MatrixXd run =
        simulate(ctl, d.frames, plan.x.row(0).transpose(), {Push{kPushT, dy}});
    out.pushes.push_back(push_answer(space, "euclidean", run, plan.x, d.t, k0));
  }
  out.seconds = seconds_since(t0);
  say("sleeve: pushes, " + fmt(out.seconds, 3) + " s");
  return out;
}

std::string orientation_control_markdown(const OrientationControl& c) {
  if (c.rows.empty()) return "";
  std::ostringstream out;
  out << "\n#### sleeve: orientation under the controller\n\n"
      << c.description
      << " The riemannian skill's controller runs on the manifold (the problem solved again at "
         "every sample in the tangent space at the pose); the Euclidean skill's treats the "
         "quaternion as four numbers. Largest values over each group's situations and samples; "
         "angles are geodesic (a Euclidean state's quaternion normalised first), in degrees.\n\n"
      << "| situations | controller | position to its GMR | angle to its GMR | angle to the "
         "demonstration, mean | max | max abs(abs(q) - 1) |\n"
      << "|---|---|---:|---:|---:|---:|---:|\n";
  for (const auto& r : c.rows) {
    out << "| " << r.group << " | " << r.geometry << " | " << fmt(r.position_to_gmr) << " | "
        << fmt(r.angle_to_gmr) << " | " << fmt(r.angle_to_demo_mean) << " | "
        << fmt(r.angle_to_demo_max) << " | " << fmt(r.norm_deviation, 2) << " |\n";
  }
  out << "\nPush: with the frames of " << c.situation << ", the orientation turned by "
      << fmt(2.0 * c.push.norm() * 180.0 / M_PI, 3) << " degrees about x at t = " << fmt(c.push_t)
      << "; the angle to the undisturbed run.\n\n"
      << "| controller | at the push | halved after | within 3 degrees after | at the end |\n"
      << "|---|---:|---:|---:|---:|\n";
  for (const auto& p : c.pushes) {
    out << "| " << p.geometry << " | " << fmt(p.at_push, 3) << " | " << fmt(p.halved, 3) << " | "
        << fmt(p.within3, 3) << " | " << fmt(p.end, 2) << " |\n";
  }
  out << "\nRun time of this part " << fmt(c.seconds, 3) << " s.\n";
  return out.str();
}

void orientation_control_csv(const OrientationControl& c, std::ostream& out) {
  for (const auto& r : c.rows) {
    const std::string row = "sleeve,orientation," + r.group + " " + r.geometry + ",";
    out << row << "position_to_gmr," << r.position_to_gmr << "\n"
        << row << "angle_to_gmr," << r.angle_to_gmr << "\n"
        << row << "angle_to_demo_mean," << r.angle_to_demo_mean << "\n"
        << row << "angle_to_demo_max," << r.angle_to_demo_max << "\n"
        << row << "norm_deviation," << r.norm_deviation << "\n";
  }
  for (const auto& p : c.pushes) {
    const std::string row = "sleeve,orientation push," + p.geometry + ",";
    out << row << "at_push," << p.at_push << "\n"
        << row << "halved," << p.halved << "\n"
        << row << "within3," << p.within3 << "\n"
        << row << "end," << p.end << "\n";
  }
}

nlohmann::ordered_json orientation_control_json(const OrientationControl& c) {
  using json = nlohmann::ordered_json;
  auto vec = [](const Eigen::VectorXd& v) {
    return std::vector<double>(v.data(), v.data() + v.size());
  };
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json rows = json::array();
  for (const auto& r : c.rows) {
    rows.push_back({{"group", r.group},
                    {"geometry", r.geometry},
                    {"position_to_gmr", r.position_to_gmr},
                    {"angle_to_gmr", r.angle_to_gmr},
                    {"angle_to_demo_mean", r.angle_to_demo_mean},
                    {"angle_to_demo_max", r.angle_to_demo_max},
                    {"norm_deviation", r.norm_deviation}});
  }
  json pushes = json::array();
  for (const auto& p : c.pushes) {
    pushes.push_back({{"geometry", p.geometry},
                      {"at_push", p.at_push},
                      {"halved", num(p.halved)},
                      {"within3", num(p.within3)},
                      {"end", p.end},
                      {"angle", vec(p.angle)}});
  }
  return {{"description", c.description},
          {"rows", std::move(rows)},
          {"push",
           {{"demo", c.situation},
            {"t", vec(c.t)},
            {"at", c.push_t},
            {"tangent", vec(c.push)},
            {"runs", std::move(pushes)}}},
          {"shown",
           {{"demo", c.shown},
            {"t", vec(c.t_shown)},
            {"riemannian", vec(c.angle_to_demo_riemannian)},
            {"euclidean", vec(c.angle_to_demo_euclidean)}}},
          {"seconds", c.seconds}};
}

}  // namespace tpgmm::detail
