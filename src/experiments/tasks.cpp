#include "tpgmm/tasks.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

namespace {

constexpr double kPi = std::numbers::pi;

}  // namespace

// ---- random numbers ----------------------------------------------------------------------------

TaskRandom::TaskRandom(std::uint64_t seed) : engine_(seed) {}
double TaskRandom::uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
double TaskRandom::uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
double TaskRandom::sign() { return (engine_() >> 63) ? 1.0 : -1.0; }

// ---- task sets ---------------------------------------------------------------------------------

std::vector<Demonstration> TaskSet::select(const std::vector<std::string>& names) const {
  std::vector<Demonstration> out;
  for (const auto& n : names) {
    bool found = false;
    for (const auto& d : demos) {
      if (d.name == n) {
        out.push_back(d);
        found = true;
        break;
      }
    }
    if (!found) throw InvalidInput("task '" + task + "': no demonstration named '" + n + "'");
  }
  return out;
}

void TaskOptions::validate() const {
  if (samples < 20)
    throw InvalidInput("task: samples must be at least 20 (got " + std::to_string(samples) + ")");
}

namespace {

// A smooth path through waypoints: cubic Hermite segments (C1 at the waypoints), plus a lateral
// bulge per segment that vanishes with its derivative at both ends, sampled through a smooth
// monotone time warp. Everything a demonstrator varies — the shape between the waypoints, the
// bulge, the speed profile — comes from the random numbers; the waypoints are the task.
struct Path {
  Eigen::MatrixXd W;      // n × d waypoints
  Eigen::MatrixXd M;      // n × d tangents (per unit of the segment parameter)
  Eigen::MatrixXd bulge;  // (n-1) × d: sin^2(pi s) amplitude
  Eigen::MatrixXd skew;   // (n-1) × d: sin^2(pi s) cos(pi s) amplitude

  Eigen::Index segments() const { return W.rows() - 1; }

  Eigen::VectorXd at(double phi) const {
    const auto nseg = static_cast<double>(segments());
    phi = std::clamp(phi, 0.0, nseg);
    const auto i =
        std::min<Eigen::Index>(static_cast<Eigen::Index>(std::floor(phi)), segments() - 1);
    const double s = phi - static_cast<double>(i);
    const double s2 = s * s, s3 = s2 * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2,
                 h11 = s3 - s2;
    Eigen::VectorXd p = h00 * W.row(i).transpose() + h10 * M.row(i).transpose() +
                        h01 * W.row(i + 1).transpose() + h11 * M.row(i + 1).transpose();
    const double sn = std::sin(kPi * s);
    p += sn * sn * (bulge.row(i).transpose() + std::cos(kPi * s) * skew.row(i).transpose());
    return p;
  }
};

// A monotone time warp phi(tau) = nseg (tau + sum_k a_k sin(k pi tau) / (k pi)), tau in [0, 1];
// sum |a_k| < 1 keeps the speed positive everywhere.
struct TimeWarp {
  double a[3] = {0, 0, 0};
  double nseg = 1;
  double at(double tau) const {
    double v = tau;
    for (int k = 1; k <= 3; ++k) v += a[k - 1] * std::sin(k * kPi * tau) / (k * kPi);
    return nseg * v;
  }
};

TimeWarp random_warp(TaskRandom& rng, Eigen::Index segments, double strength) {
  TimeWarp w;
  w.nseg = static_cast<double>(segments);
  for (double& c : w.a) c = rng.uniform(-strength, strength);
  return w;
}

Eigen::VectorXd time_grid(int T) {
  // 2/T .. 2 (for T = 200: 0.01 .. 2.00, the pbdlib demonstrations' grid).
  Eigen::VectorXd t(T);
  for (int k = 0; k < T; ++k) t[k] = 2.0 * (k + 1) / T;
  return t;
}

Eigen::MatrixXd sample(const Path& path, const TimeWarp& warp, int T) {
  Eigen::MatrixXd y(T, path.W.cols());
  for (int k = 0; k < T; ++k) {
    const double tau = k == T - 1 ? 1.0 : static_cast<double>(k) / (T - 1);
    y.row(k) = path.at(warp.at(tau)).transpose();
  }
  return y;
}

Eigen::Vector2d rot2(const Eigen::Vector2d& v, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}
Eigen::Vector2d normal2(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }

std::string demo_name(int k) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "demo%02d", k);
  return buf;
}

// One sweeping demonstration: from the start S to the object O, arriving along the push
// direction, then pushing the object into the dustpan D.
Demonstration sweep_demo(TaskRandom& rng, const Eigen::Vector2d& S, const Eigen::Vector2d& O,
                         const Eigen::Vector2d& D, int T, const std::string& name) {
  const double L1 = (O - S).norm(), L2 = (D - O).norm();
  const Eigen::Vector2d u1 = (O - S) / L1, u2 = (D - O) / L2;
  Path p;
  p.W.resize(3, 2);
  p.W << S.transpose(), O.transpose(), D.transpose();
  p.M.resize(3, 2);
  // Every draw is a statement of its own: C++ leaves the order of a call's arguments and of an
  // operator's operands unspecified, so two draws in one expression made GCC and clang generate
  // different tasks. The order below is the one GCC 12 used (the demonstrations, the golden files
  // and the experiments' numbers were all made with it): where two draws shared an expression,
  // GCC drew the right one first.
  const double sign0 = rng.sign();
  const double theta0 = sign0 * rng.uniform(0.15, 0.7);  // the first move leaves at an angle
  p.M.row(0) = (rot2(u1, theta0) * L1 * rng.uniform(0.7, 1.3)).transpose();
  p.M.row(1) = (u2 * std::sqrt(L1 * L2) * rng.uniform(0.6, 1.1)).transpose();  // arrive pushing
  const double scale2 = rng.uniform(0.8, 1.2), turn2 = rng.uniform(-0.2, 0.2);
  p.M.row(2) = (rot2(u2, turn2) * L2 * scale2).transpose();
  p.bulge.resize(2, 2);
  p.skew.resize(2, 2);
  p.bulge.row(0) = (normal2(u1) * L1 * rng.uniform(-0.12, 0.12)).transpose();
  p.skew.row(0) = (normal2(u1) * L1 * rng.uniform(-0.08, 0.08)).transpose();
  p.bulge.row(1) = (normal2(u2) * L2 * rng.uniform(-0.05, 0.05)).transpose();
  p.skew.row(1) = (normal2(u2) * L2 * rng.uniform(-0.03, 0.03)).transpose();
  const TimeWarp warp = random_warp(rng, 2, 0.22);
  Demonstration d;
  d.name = name;
  d.t = time_grid(T);
  d.y = sample(p, warp, T);
  // A.1: start and dustpan oriented by the point 3 samples away; the object frame is identity.
  d.frames = {FrameTrack(frame_from_trajectory(d.y, 0, 3)), FrameTrack(identity_frame(O)),
              FrameTrack(frame_from_trajectory(d.y, T - 1, -3))};
  return d;
}

const char* kSweepUnits =
    "Units: a dimensionless table workspace of about 2 x 1.5 (like the pbdlib demonstrations), "
    "time 2/T .. 2. Frames (A.1): start (p1 = first sample, p2 = the sample 3 later), object "
    "(identity at the object), dustpan (p1 = last sample, p2 = the sample 3 earlier); "
    "A = [v1 v2], v1 = unit(p2 - p1), v2 = v1 turned by +90 degrees, b = p1. Each demonstration: "
    "cubic Hermite path start -> object (arriving along the push direction) -> dustpan with a "
    "random departure angle, tangent lengths and a smooth lateral bulge per segment, sampled "
    "through a random smooth monotone time warp (speed varies by up to about 1:5).";

}  // namespace

TaskSet make_sweeping(const TaskOptions& options) {
  options.validate();
  TaskRandom rng(options.seed);
  TaskSet set;
  set.task = "sweeping";
  set.seed = options.seed;
  set.description =
      std::string(
          "Sweeping (paper 5.1, Fig. 1): 2-D, from a start point to the object, then "
          "pushing it to the dustpan; 10 demonstrations with start, object and dustpan "
          "drawn at random (start left, object in the middle, dustpan right); demo01-06 "
          "learned, demo07-10 added. ") +
      kSweepUnits;
  for (int m = 1; m <= 10; ++m) {
    // y before x: the order GCC 12 evaluated Eigen::Vector2d(x draw, y draw) in (sweep_demo)
    const double Sy = rng.uniform(-0.5, 0.1), Sx = rng.uniform(-1.0, -0.6);
    const double Oy = rng.uniform(0.0, 0.5), Ox = rng.uniform(-0.25, 0.25);
    const double Dy = rng.uniform(-0.45, 0.05), Dx = rng.uniform(0.65, 1.0);
    const Eigen::Vector2d S(Sx, Sy), O(Ox, Oy), D(Dx, Dy);
    set.demos.push_back(sweep_demo(rng, S, O, D, options.samples, demo_name(m)));
    (m <= 6 ? set.learn : set.add).push_back(demo_name(m));
  }
  return set;
}

TaskSet make_grid(const TaskOptions& options) {
  options.validate();
  TaskRandom rng(options.seed);
  TaskSet set;
  set.task = "grid";
  set.seed = options.seed;
  set.description =
      std::string(
          "Grid (Fig. 5-6): start (-0.85, -0.2) and dustpan (0.85, -0.25) fixed, the "
          "object on a 5 x 5 square of spacing 0.12 centred at (0, 0.25); demo01-09 are "
          "the inner 3 x 3 (learned, row by row from the bottom left), demo10-25 the outer "
          "16 (added together, row by row). ") +
      kSweepUnits;
  const Eigen::Vector2d S(-0.85, -0.2), D(0.85, -0.25), C(0.0, 0.25);
  std::vector<std::pair<int, int>> inner, outer;
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 5; ++c)
      ((r >= 1 && r <= 3 && c >= 1 && c <= 3) ? inner : outer).emplace_back(r, c);
  int m = 0;
  for (const auto* group : {&inner, &outer}) {
    for (const auto& [r, c] : *group) {
      ++m;
      const Eigen::Vector2d O = C + 0.12 * Eigen::Vector2d(c - 2, r - 2);
      set.demos.push_back(sweep_demo(rng, S, O, D, options.samples, demo_name(m)));
      (group == &inner ? set.learn : set.add).push_back(demo_name(m));
    }
  }
  return set;
}

namespace {

Eigen::Vector3d horizontal(double beta) { return {-std::cos(beta), std::sin(beta), 0.0}; }
// Direction of an arm segment at angle alpha from hanging straight down, towards horizontal(beta).
Eigen::Vector3d arm_direction(double alpha, double beta) {
  return std::sin(alpha) * horizontal(beta) - std::cos(alpha) * Eigen::Vector3d::UnitZ();
}
// The unit vector perpendicular to the segment d that points most upwards.
Eigen::Vector3d up_normal(const Eigen::Vector3d& d, double beta) {
  Eigen::Vector3d u = Eigen::Vector3d::UnitZ() - d.z() * d;
  if (u.norm() < 0.1) u = horizontal(beta) - horizontal(beta).dot(d) * d;
  return u.normalized();
}
Eigen::Vector3d random_perpendicular(TaskRandom& rng, const Eigen::Vector3d& d, double amp) {
  Eigen::Vector3d a = Eigen::Vector3d::UnitZ().cross(d);
  if (a.norm() < 0.1) a = Eigen::Vector3d::UnitY().cross(d);
  a.normalize();
  const Eigen::Vector3d b = d.normalized().cross(a);
  const double cb = rng.uniform(-1, 1), ca = rng.uniform(-1, 1);  // GCC 12's order (sweep_demo)
  return amp * (ca * a + cb * b);
}

struct ArmPose {
  double alpha_lo, alpha_hi, beta_lo, beta_hi, gamma_lo, gamma_hi;
  Eigen::Vector3d shoulder_shift;
};

// The end-effector orientation when a task parameter was recorded: perpendicular to the ground
// (tool axis down), a rotation of pi about x: [qx qy qz qw] = [1 0 0 0].
Eigen::Vector4d recorded_orientation() { return {1.0, 0.0, 0.0, 0.0}; }

Demonstration sleeve_demo(TaskRandom& rng, const ArmPose& pose, int T, const std::string& name) {
  const double deg = kPi / 180.0;
  // One draw a statement, in the order GCC 12 evaluated the expressions they were in (sweep_demo)
  const double shz = rng.uniform(-0.03, 0.03), shy = rng.uniform(-0.03, 0.03),
               shx = rng.uniform(-0.03, 0.03);
  const Eigen::Vector3d Sh =
      Eigen::Vector3d(0.65, 0.25, 0.55) + pose.shoulder_shift + Eigen::Vector3d(shx, shy, shz);
  const double Lu = rng.uniform(0.27, 0.30), Lf = rng.uniform(0.24, 0.27);
  const double alpha = rng.uniform(pose.alpha_lo, pose.alpha_hi) * deg;
  const double beta = rng.uniform(pose.beta_lo, pose.beta_hi) * deg;
  const double gamma = rng.uniform(pose.gamma_lo, pose.gamma_hi) * deg;
  const Eigen::Vector3d du = arm_direction(alpha, beta), df = arm_direction(alpha + gamma, beta);
  const Eigen::Vector3d E = Sh + Lu * du, H = E + Lf * df;

  // The gripper holds the sleeve's opening a few cm above the arm: from beyond the fingertips,
  // over the hand and the elbow, up onto the shoulder.
  Path p;
  p.W.resize(4, 3);
  const Eigen::Vector3d uf = up_normal(df, beta), uu = up_normal(du, beta);
  const double lift0 = rng.uniform(0.04, 0.07), beyond0 = rng.uniform(0.08, 0.12);
  p.W.row(0) = (H + beyond0 * df + lift0 * uf).transpose();
  p.W.row(1) = (H + rng.uniform(0.04, 0.06) * uf).transpose();
  p.W.row(2) = (E + rng.uniform(0.04, 0.06) * (uf + uu).normalized()).transpose();
  p.W.row(3) = (Sh + rng.uniform(0.05, 0.08) * Eigen::Vector3d::UnitZ()).transpose();
  p.M.resize(4, 3);
  const Eigen::Vector3d side0 =
      random_perpendicular(rng, (p.W.row(1) - p.W.row(0)).transpose(), 0.03);
  const double scale0 = rng.uniform(0.7, 1.3);
  p.M.row(0) = ((p.W.row(1) - p.W.row(0)) * scale0).transpose() + side0;
  for (int i = 1; i <= 2; ++i)
    p.M.row(i) = 0.5 * (p.W.row(i + 1) - p.W.row(i - 1)) * rng.uniform(0.8, 1.2);
  const Eigen::Vector3d side3 =
      random_perpendicular(rng, (p.W.row(3) - p.W.row(2)).transpose(), 0.03);
  const double scale3 = rng.uniform(0.6, 1.0);
  p.M.row(3) = ((p.W.row(3) - p.W.row(2)) * scale3).transpose() + side3;
  p.bulge.resize(3, 3);
  p.skew.resize(3, 3);
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d chord = (p.W.row(i + 1) - p.W.row(i)).transpose();
    p.bulge.row(i) = random_perpendicular(rng, chord, 0.12 * chord.norm()).transpose();
    p.skew.row(i) = random_perpendicular(rng, chord, 0.06 * chord.norm()).transpose();
  }
  const TimeWarp warp = random_warp(rng, 3, 0.22);

  // Orientation: tool axis down, yawed with the arm, pitched with the arm segment being dressed
  // (a Hermite curve through per-waypoint pitches with a random smooth deviation), a small roll.
  const double th_f = 0.4 * (alpha + gamma - kPi / 2), th_u = 0.4 * (alpha - kPi / 2);
  const double pitch_w[4] = {th_f, th_f, 0.5 * (th_f + th_u), th_u};
  double pitch_dev[3];
  for (double& v : pitch_dev) v = rng.uniform(-0.08, 0.08);
  const double yaw = beta + rng.uniform(-0.1, 0.1);
  const double roll_amp = rng.uniform(-0.12, 0.12);
  auto pitch_at = [&](double phi) {
    phi = std::clamp(phi, 0.0, 3.0);
    const int i = std::min(static_cast<int>(std::floor(phi)), 2);
    const double s = phi - i;
    const double m0 = i == 0 ? 0.0 : 0.5 * (pitch_w[i + 1] - pitch_w[i - 1]);
    const double m1 = i == 2 ? 0.0 : 0.5 * (pitch_w[i + 2] - pitch_w[i]);
    const double s2 = s * s, s3 = s2 * s, sn = std::sin(kPi * s);
    return (2 * s3 - 3 * s2 + 1) * pitch_w[i] + (s3 - 2 * s2 + s) * m0 +
           (-2 * s3 + 3 * s2) * pitch_w[i + 1] + (s3 - s2) * m1 + sn * sn * pitch_dev[i];
  };
  const Eigen::Quaterniond q_down(0.0, 1.0, 0.0, 0.0);  // (w, x, y, z): pi about x

  Demonstration d;
  d.name = name;
  d.t = time_grid(T);
  d.y.resize(T, 7);
  for (int k = 0; k < T; ++k) {
    const double tau = k == T - 1 ? 1.0 : static_cast<double>(k) / (T - 1);
    const double phi = warp.at(tau);
    d.y.block(k, 0, 1, 3) = p.at(phi).transpose();
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) *
        Eigen::Quaterniond(Eigen::AngleAxisd(pitch_at(phi), Eigen::Vector3d::UnitY())) *
        Eigen::Quaterniond(
            Eigen::AngleAxisd(roll_amp * std::sin(kPi * phi / 3.0), Eigen::Vector3d::UnitX())) *
        q_down;
    d.y.block(k, 3, 1, 4) << q.x(), q.y(), q.z(), q.w();
  }
  const Eigen::Vector4d qr = recorded_orientation();
  // Table 1 / eq. 20-21: hand (p1 hand, p2 elbow), elbow (identity), shoulder (p1 shoulder, p2
  // elbow).
  d.frames = {FrameTrack(pose_frame_from_points(H, E, qr)), FrameTrack(pose_identity_frame(E, qr)),
              FrameTrack(pose_frame_from_points(Sh, E, qr))};
  // Positions then a unit quaternion: what --geometry riemannian reads (the Euclidean treatment
  // of the paper ignores it).
  d.space = parse_space({"R3", "S3"}, "sleeve space");
  return d;
}

}  // namespace

TaskSet make_sleeve(const TaskOptions& options) {
  options.validate();
  TaskRandom rng(options.seed);
  TaskSet set;
  set.task = "sleeve";
  set.seed = options.seed;
  set.description =
      "Sleeve (paper 5.2, Fig. 8-10, 15; Appendix A.2): a gripper pulls a sleeve from beyond the "
      "mannequin's hand over the elbow onto the shoulder. State [x y z qx qy qz qw] (metres, unit "
      "quaternion; dim 7), time 2/T .. 2. Mannequin shoulder near (0.65, 0.25, 0.55) facing -x, "
      "upper "
      "arm 0.27-0.30 m, forearm 0.24-0.27 m. demo01-04: arm towards the front (upper arm 35-60 deg "
      "from hanging, elbow bent 10-35 deg; learned); demo05-08: arm towards the back (-35 to -15 "
      "deg, "
      "elbow 5-25 deg; added); demo09-11: distant task parameters (arm raised horizontal with the "
      "shoulder 0.10 m higher; arm swung 50 deg sideways; shoulder moved 0.12 m towards the robot "
      "with "
      "the arm 45 deg back). Frames (Table 1, eq. 20-21): hand (p1 hand, p2 elbow), elbow "
      "(identity), "
      "shoulder (p1 shoulder, p2 elbow); A = blockdiag([v1 v2 v3], I_4), v1 = unit(p2 - p1), v2 "
      "the "
      "horizontal normal, v3 = v1 x v2; b = [p1; q] with q = [1 0 0 0], the end-effector held "
      "perpendicular to the ground when the parameters were recorded (Fig. 10). Each "
      "demonstration: "
      "Hermite path through four waypoints above the arm with random tangents and bulges, a random "
      "smooth time warp, the gripper pitched along the arm with a random deviation and roll.";
  const ArmPose front{35, 60, -12, 12, 10, 35, Eigen::Vector3d::Zero()};
  const ArmPose back{-35, -15, -12, 12, 5, 25, Eigen::Vector3d::Zero()};
  const ArmPose distant[3] = {{80, 90, -8, 8, 5, 15, Eigen::Vector3d(0.0, 0.0, 0.10)},
                              {40, 50, 45, 55, 10, 25, Eigen::Vector3d::Zero()},
                              {-50, -40, -8, 8, 5, 20, Eigen::Vector3d(-0.12, -0.10, 0.0)}};
  int m = 0;
  for (int k = 0; k < 4; ++k) {
    set.demos.push_back(sleeve_demo(rng, front, options.samples, demo_name(++m)));
    set.learn.push_back(demo_name(m));
  }
  for (int k = 0; k < 4; ++k) {
    set.demos.push_back(sleeve_demo(rng, back, options.samples, demo_name(++m)));
    set.add.push_back(demo_name(m));
  }
  for (const auto& pose : distant) {
    set.demos.push_back(sleeve_demo(rng, pose, options.samples, demo_name(++m)));
    set.distant.push_back(demo_name(m));
  }
  return set;
}

std::vector<std::string> task_names() { return {"sweeping", "grid", "sleeve"}; }

TaskSet make_task(const std::string& name, const TaskOptions& options) {
  if (name == "sweeping") return make_sweeping(options);
  if (name == "grid") return make_grid(options);
  if (name == "sleeve") return make_sleeve(options);
  throw InvalidInput("unknown task '" + name + "' (expected sweeping, grid or sleeve)");
}

std::string task_to_json(const TaskSet& set) {
  using json = nlohmann::ordered_json;
  const json demos = json::parse(demonstrations_to_json(set.demos));
  json out;
  for (const auto& [k, v] : demos.items()) {
    if (k == "demos") {
      out["source"] = "tpgmm generate " + set.task + " --seed " + std::to_string(set.seed) +
                      " --samples " + std::to_string(set.demos.front().samples());
      out["description"] = set.description;
      out["groups"] = {{"learn", set.learn}, {"add", set.add}, {"distant", set.distant}};
    }
    out[k] = v;
  }
  return out.dump(1) + "\n";
}

}  // namespace tpgmm
