// The task generators against Appendix A, their determinism, and a complete experiment run.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <nlohmann/json.hpp>

#include "tpgmm/error.hpp"
#include "tpgmm/experiment.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/tasks.hpp"
#include "tpgmm/techniques.hpp"

namespace {

using tpgmm::TaskOptions;
using tpgmm::TaskSet;

void expect_orthonormal(const Eigen::MatrixXd& R, const std::string& where) {
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(R.rows(), R.cols());
  EXPECT_LT((R.transpose() * R - I).cwiseAbs().maxCoeff(), 1e-12) << where;
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12) << where;
}

TEST(FramesFromPoints, TwoDimensional) {
  const Eigen::Vector2d p1(0.3, -0.2), p2(0.7, 0.1);
  const auto f = tpgmm::frame_from_points(p1, p2);
  expect_orthonormal(f.A, "2-D frame");
  EXPECT_EQ(f.b, Eigen::VectorXd(p1));
  const Eigen::Vector2d d = (p2 - p1).normalized();
  EXPECT_NEAR((f.A.col(0) - d).norm(), 0.0, 1e-15);  // v1 along p2 - p1
  EXPECT_NEAR(f.A.col(1).dot(p2 - p1), 0.0, 1e-15);  // v2 normal to it
  EXPECT_NEAR(f.A(0, 1), -d.y(), 1e-15);             // turned by +90 degrees
}

TEST(FramesFromPoints, ThreeDimensionalAndPose) {
  const Eigen::Vector3d p1(0.5, 0.2, 0.4), p2(0.6, 0.1, 0.2);
  const auto R = tpgmm::orientation_from_points(p1, p2);
  expect_orthonormal(R, "3-D frame");
  EXPECT_NEAR(R.col(1).dot(p2 - p1), 0.0, 1e-14);
  EXPECT_NEAR(R.col(1).z(), 0.0, 1e-15);  // the horizontal normal
  // Vertical p2 - p1: the fallback axis still gives an orthonormal frame.
  expect_orthonormal(
      tpgmm::orientation_from_points(p1, Eigen::Vector3d(p1 + Eigen::Vector3d(0, 0, 0.3))),
      "vertical");
  const Eigen::Vector4d q(1, 0, 0, 0);
  const auto f = tpgmm::pose_frame_from_points(p1, p2, q);
  ASSERT_EQ(f.A.rows(), 7);
  EXPECT_EQ(Eigen::MatrixXd(f.A.topLeftCorner(3, 3)), R);
  EXPECT_EQ(Eigen::MatrixXd(f.A.bottomRightCorner(4, 4)), Eigen::MatrixXd::Identity(4, 4));
  EXPECT_EQ(Eigen::MatrixXd(f.A.topRightCorner(3, 4)), Eigen::MatrixXd::Zero(3, 4));
  EXPECT_EQ(Eigen::VectorXd(f.b.head(3)), Eigen::VectorXd(p1));
  EXPECT_EQ(Eigen::VectorXd(f.b.tail(4)), Eigen::VectorXd(q));
  EXPECT_THROW(tpgmm::frame_from_points(p1, p1), tpgmm::InvalidInput);
  EXPECT_THROW(tpgmm::frame_from_trajectory(Eigen::MatrixXd::Zero(3, 2), 0, 3),
               tpgmm::InvalidInput);
}

// Every demonstration: sizes, smooth and finite; start/dustpan frames per A.1 with p2 the sample 3
// away; the object frame identity.
void check_sweeping_like(const TaskSet& set, std::size_t n, std::size_t learn, int T) {
  ASSERT_EQ(set.demos.size(), n);
  EXPECT_EQ(set.learn.size(), learn);
  EXPECT_EQ(set.add.size(), n - learn);
  EXPECT_NO_THROW(tpgmm::validate_demonstrations(set.demos));
  for (const auto& d : set.demos) {
    ASSERT_EQ(d.samples(), T);
    ASSERT_EQ(d.dim(), 2);
    ASSERT_EQ(d.frame_count(), 3);
    const auto& start = d.frames[0].at(0);
    const auto& object = d.frames[1].at(0);
    const auto& dustpan = d.frames[2].at(0);
    for (int j = 0; j < 3; ++j) EXPECT_TRUE(d.frames[static_cast<std::size_t>(j)].is_constant());
    expect_orthonormal(start.A, d.name + " start");
    expect_orthonormal(dustpan.A, d.name + " dustpan");
    EXPECT_EQ(start.b, Eigen::VectorXd(d.y.row(0).transpose()));        // b = p1 (first sample)
    EXPECT_EQ(dustpan.b, Eigen::VectorXd(d.y.row(T - 1).transpose()));  // b = p1 (last sample)
    const Eigen::VectorXd ds = (d.y.row(3) - d.y.row(0)).transpose();
    const Eigen::VectorXd dd = (d.y.row(T - 4) - d.y.row(T - 1)).transpose();
    EXPECT_NEAR(start.A.col(1).dot(ds), 0.0, 1e-14) << d.name;  // v2 normal to p2 - p1
    EXPECT_NEAR(dustpan.A.col(1).dot(dd), 0.0, 1e-14) << d.name;
    EXPECT_GT(start.A.col(0).dot(ds), 0.0) << d.name;  // v1 towards p2
    EXPECT_GT(dustpan.A.col(0).dot(dd), 0.0) << d.name;
    EXPECT_EQ(object.A, Eigen::MatrixXd::Identity(2, 2)) << d.name;
    // The trajectory passes the object: its closest sample is within one step of it.
    const double closest = (d.y.rowwise() - object.b.transpose()).rowwise().norm().minCoeff();
    const double step = (d.y.bottomRows(T - 1) - d.y.topRows(T - 1)).rowwise().norm().maxCoeff();
    EXPECT_LE(closest, step) << d.name;
    // Smooth: no step is more than a few times the mean step.
    const double mean_step = (d.y.bottomRows(T - 1) - d.y.topRows(T - 1)).rowwise().norm().mean();
    EXPECT_LT(step, 4.0 * mean_step) << d.name;
  }
}

TEST(Tasks, Sweeping) {
  check_sweeping_like(tpgmm::make_sweeping(), 10, 6, 200);
  check_sweeping_like(tpgmm::make_sweeping({7, 60}), 10, 6, 60);
}

TEST(Tasks, GridObjectsOnASquare) {
  const TaskSet set = tpgmm::make_grid();
  check_sweeping_like(set, 25, 9, 200);
  const auto& first = set.demos.front().frames;
  for (const auto& d : set.demos) {
    // start and dustpan positions fixed (the trajectory starts and ends there)
    EXPECT_NEAR((d.frames[0].at(0).b - first[0].at(0).b).norm(), 0.0, 1e-15);
    EXPECT_NEAR((d.frames[2].at(0).b - first[2].at(0).b).norm(), 0.0, 1e-15);
  }
  // The object positions: a 5 × 5 square, the learned ones the inner 3 × 3.
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const auto& d : set.demos) {
    lo = lo.cwiseMin(Eigen::Vector2d(d.frames[1].at(0).b));
    hi = hi.cwiseMax(Eigen::Vector2d(d.frames[1].at(0).b));
  }
  for (const auto& d : set.select(set.learn)) {
    const Eigen::Vector2d o = d.frames[1].at(0).b;
    EXPECT_TRUE((o.array() > lo.array() + 1e-9).all() && (o.array() < hi.array() - 1e-9).all())
        << d.name;
  }
  int on_border = 0;
  for (const auto& d : set.select(set.add)) {
    const Eigen::Vector2d o = d.frames[1].at(0).b;
    on_border += (std::abs(o.x() - lo.x()) < 1e-9 || std::abs(o.x() - hi.x()) < 1e-9 ||
                  std::abs(o.y() - lo.y()) < 1e-9 || std::abs(o.y() - hi.y()) < 1e-9);
  }
  EXPECT_EQ(on_border, 16);
}

TEST(Tasks, SleeveFramesAsTable1AndEq20To21) {
  const TaskSet set = tpgmm::make_sleeve();
  ASSERT_EQ(set.demos.size(), 11u);
  EXPECT_EQ(set.learn.size(), 4u);
  EXPECT_EQ(set.add.size(), 4u);
  EXPECT_EQ(set.distant.size(), 3u);
  EXPECT_NO_THROW(tpgmm::validate_demonstrations(set.demos));
  for (const auto& d : set.demos) {
    ASSERT_EQ(d.dim(), 7);
    ASSERT_EQ(d.frame_count(), 3);
    ASSERT_EQ(d.samples(), 200);
    const auto& hand = d.frames[0].at(0);
    const auto& elbow = d.frames[1].at(0);
    const auto& shoulder = d.frames[2].at(0);
    EXPECT_EQ(elbow.A, Eigen::MatrixXd::Identity(7, 7)) << d.name;
    for (const auto* f : {&hand, &shoulder}) {
      expect_orthonormal(f->A.topLeftCorner(3, 3), d.name);
      EXPECT_EQ(Eigen::MatrixXd(f->A.bottomRightCorner(4, 4)), Eigen::MatrixXd::Identity(4, 4));
      EXPECT_EQ(Eigen::MatrixXd(f->A.topRightCorner(3, 4)), Eigen::MatrixXd::Zero(3, 4));
      EXPECT_EQ(Eigen::MatrixXd(f->A.bottomLeftCorner(4, 3)), Eigen::MatrixXd::Zero(4, 3));
      // Table 1: p2 is the elbow; v1 towards it, v2 normal to p2 - p1.
      const Eigen::Vector3d to_elbow = elbow.b.head(3) - f->b.head(3);
      EXPECT_NEAR(f->A.col(1).head(3).dot(to_elbow), 0.0, 1e-14);
      EXPECT_NEAR((Eigen::Vector3d(f->A.col(0).head(3)) - to_elbow.normalized()).norm(), 0.0,
                  1e-14);
      EXPECT_NEAR(f->b.tail(4).norm(), 1.0, 1e-15);  // eq. 20: the recorded quaternion
    }
    // The state's quaternion is unit along the whole trajectory.
    EXPECT_LT((d.y.rightCols(4).rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-12) << d.name;
    // The trajectory starts near the hand and ends near the shoulder.
    EXPECT_LT((d.y.row(0).head(3).transpose() - hand.b.head(3)).norm(), 0.2) << d.name;
    EXPECT_LT((d.y.row(199).head(3).transpose() - shoulder.b.head(3)).norm(), 0.12) << d.name;
  }
}

TEST(Tasks, DeterministicPerSeedAndDifferentAcrossSeeds) {
  for (const auto& name : tpgmm::task_names()) {
    const std::string a = tpgmm::task_to_json(tpgmm::make_task(name, {5, 200}));
    const std::string b = tpgmm::task_to_json(tpgmm::make_task(name, {5, 200}));
    const std::string c = tpgmm::task_to_json(tpgmm::make_task(name, {6, 200}));
    EXPECT_EQ(a, b) << name;
    EXPECT_NE(a, c) << name;
    // The file is a valid demonstrations file, with the groups the experiments use.
    const auto demos = tpgmm::parse_demonstrations(a, name);
    EXPECT_EQ(demos.size(), tpgmm::make_task(name, {5, 200}).demos.size());
    const auto j = nlohmann::json::parse(a);
    EXPECT_TRUE(j.contains("groups"));
    EXPECT_FALSE(j["groups"]["learn"].empty());
  }
  tpgmm::TaskRandom r1(42), r2(42);
  for (int k = 0; k < 100; ++k) {
    const double u = r1.uniform();
    EXPECT_EQ(u, r2.uniform());
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
  // mt19937_64's 10000th output for the default seed is fixed by the standard.
  std::mt19937_64 e;
  e.discard(9999);
  EXPECT_EQ(e(), 9981545732273789042ull);
}

// Demonstrations differ in shape, not only by an offset or noise: after removing each one's
// straight line from start to end, their lateral profiles and their speed profiles differ.
TEST(Tasks, DemonstrationsDifferInShapeAndSpeed) {
  for (const auto& name : tpgmm::task_names()) {
    const TaskSet set = tpgmm::make_task(name);
    const auto& ds = set.demos;
    std::vector<Eigen::VectorXd> speed;
    for (const auto& d : ds) {
      const Eigen::MatrixXd p = d.y.leftCols(d.dim() == 7 ? 3 : 2);
      Eigen::VectorXd v = (p.bottomRows(p.rows() - 1) - p.topRows(p.rows() - 1)).rowwise().norm();
      speed.push_back(v / v.mean());
    }
    double min_speed_diff = 1e9;
    for (std::size_t a = 0; a < ds.size(); ++a)
      for (std::size_t b = a + 1; b < ds.size(); ++b)
        min_speed_diff = std::min(min_speed_diff, (speed[a] - speed[b]).cwiseAbs().mean());
    EXPECT_GT(min_speed_diff, 0.02) << name << ": two demonstrations have the same speed profile";
    for (const auto& v : speed)
      EXPECT_GT(v.maxCoeff() / v.minCoeff(), 1.3) << name << ": speed constant";
  }
  // Sweeping: the lateral deviation from the start-object chord differs between demonstrations.
  const TaskSet set = tpgmm::make_sweeping();
  std::vector<double> bulge;
  for (const auto& d : set.demos) {
    const Eigen::Vector2d s = d.y.row(0), o = d.frames[1].at(0).b;
    const Eigen::Vector2d n = Eigen::Vector2d(-(o - s).y(), (o - s).x()).normalized();
    double dev = 0;
    for (Eigen::Index k = 0; k < d.samples() / 3; ++k)
      dev += n.dot(Eigen::Vector2d(d.y.row(k)) - s);
    bulge.push_back(dev / static_cast<double>(d.samples() / 3) / (o - s).norm());
  }
  std::sort(bulge.begin(), bulge.end());
  for (std::size_t k = 1; k < bulge.size(); ++k) EXPECT_GT(bulge[k] - bulge[k - 1], 1e-4);
  EXPECT_GT(bulge.back() - bulge.front(), 0.1);
}

TEST(Experiment, SweepingTablesCompleteAndFinite) {
  tpgmm::ExperimentOptions o;
  o.samples = 100;
  int lines = 0;
  o.progress = [&](const std::string&) { ++lines; };
  const auto r = tpgmm::run_experiment("sweeping", o);
  EXPECT_EQ(r.K, 4);
  ASSERT_EQ(r.runs.size(), 5u);  // demo07, 08, 09, 10 alone, then together
  // The existing skill, every registered technique, the batch re-estimate.
  std::vector<std::string> methods = {"existing"};
  for (const auto& name : tpgmm::technique_names()) methods.push_back(name);
  methods.push_back("batch");
  EXPECT_EQ(lines, 1 + static_cast<int>(methods.size() - 1) * 5 + 1);
  for (const auto& run : r.runs) {
    ASSERT_EQ(run.methods.size(), methods.size()) << run.id;
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const auto& mr = run.methods[m];
      EXPECT_EQ(mr.method, methods[m]);
      EXPECT_FALSE(mr.failed) << run.id << " " << mr.method << ": " << mr.note;
      ASSERT_EQ(mr.errors.size(), 10u);
      for (const auto& e : mr.errors) {
        EXPECT_TRUE(std::isfinite(e.error) && e.error > 0)
            << run.id << " " << mr.method << " " << e.name;
      }
      EXPECT_TRUE(std::isfinite(mr.seconds) && mr.seconds >= 0);
      EXPECT_EQ(mr.reproductions.size(), run.added.size() + 1);
    }
  }
  const auto summary = r.summary();
  EXPECT_EQ(summary.size(), 2 * methods.size());
  for (const auto& s : summary) {
    EXPECT_TRUE(std::isfinite(s.learned) && std::isfinite(s.added) && std::isfinite(s.seconds))
        << s.method;
  }
  // The three formats hold every row.
  const std::string md = tpgmm::experiment_markdown(r);
  EXPECT_NE(md.find("| one at a time | addition |"), std::string::npos);
  EXPECT_EQ(md.find("n/a"), std::string::npos);
  const std::string csv = tpgmm::experiment_csv(r);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'),
            1 + 5 * static_cast<long>(methods.size()) * 10);
  EXPECT_EQ(csv.find("nan"), std::string::npos);
  const auto j = nlohmann::json::parse(tpgmm::experiment_json(r));
  EXPECT_EQ(j["format"], "tpgmm.experiment");
  EXPECT_EQ(j["runs"].size(), 5u);
  EXPECT_EQ(j["demos"].size(), 10u);
  for (const auto& s : j["summary"]) {
    EXPECT_TRUE(s["learned"].is_number() && s["added"].is_number()) << s.dump();
  }
}

TEST(Experiment, UnknownNameAndMissingData) {
  EXPECT_THROW(tpgmm::run_experiment("nope", {}), tpgmm::InvalidInput);
  tpgmm::ExperimentOptions o;
  o.pbdlib_demos = "/nonexistent/demos.json";
  EXPECT_THROW(tpgmm::run_experiment("pbdlib", o), tpgmm::InvalidInput);
}

TEST(Cli, GenerateAndExperimentExitCodes) {
  const std::string cli = TPGMM_CLI;
  const std::string out = ::testing::TempDir() + "tpgmm_generate_test.json";
  EXPECT_EQ(std::system((cli + " generate sleeve --seed 3 -q -o " + out).c_str()), 0);
  const auto demos = tpgmm::read_demonstrations(out);
  EXPECT_EQ(demos.size(), 11u);
  EXPECT_EQ(demos[0].dim(), 7);
  EXPECT_EQ(
      WEXITSTATUS(std::system((cli + " generate nothing -o " + out + " 2>/dev/null").c_str())), 2);
  EXPECT_EQ(WEXITSTATUS(std::system((cli + " experiment sweeping 2>/dev/null").c_str())),
            2);  // no --out
}

}  // namespace
