// The control experiment (issue 20 item 6, `tpgmm experiment control`): its invariants on both
// tasks (the closed loop without a push is the plan; a push is answered faster where Sigmahat is
// small; the online controller passes closer to a moved object than the plan for the initial
// frames), its determinism, and the tool's files with the fields experiments/plot.py reads and
// the figure it draws from them.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/experiment.hpp"

namespace {

using tpgmm::test::data_path;
using tpgmm::test::load_json;
using json = nlohmann::json;

tpgmm::ExperimentOptions options() {
  tpgmm::ExperimentOptions o;
  o.control_demos = data_path("pbdlib-tpgmm01/demos.json");
  return o;
}

const tpgmm::ControlResult& result() {
  static const tpgmm::ControlResult r = tpgmm::run_control(options());
  return r;
}

const tpgmm::ControlPush& push(const tpgmm::ControlTask& t, const std::string& where) {
  for (const auto& p : t.pushes)
    if (p.where == where) return p;
  throw std::runtime_error("no push at " + where);
}

const tpgmm::ControlMoving& moving(const tpgmm::ControlTask& t, const std::string& method) {
  for (const auto& m : t.moving)
    if (m.method == method) return m;
  throw std::runtime_error("no moving run " + method);
}

TEST(ExperimentControl, BothTasksAreRun) {
  const auto& r = result();
  ASSERT_EQ(r.tasks.size(), 2u);
  EXPECT_EQ(r.tasks[0].task, "sweeping");
  EXPECT_EQ(r.tasks[1].task, "pbdlib");
  EXPECT_EQ(r.order, 2);
  EXPECT_EQ(r.r, 1e-3);
  for (const auto& t : r.tasks) {
    ASSERT_EQ(t.tracking.size(), 3u);
    for (const auto& row : t.tracking) {
      EXPECT_EQ(row.errors.size(), t.demos.size()) << row.method;
      EXPECT_TRUE(std::isfinite(row.learned) && row.learned > 0) << t.task << " " << row.method;
      EXPECT_TRUE(std::isfinite(row.unseen) && row.unseen > 0) << t.task << " " << row.method;
    }
  }
  // pbdlib's time is in seconds: 0.2 s = 20 samples of 0.01 s; sweeping's has the same grid
  // without a unit. 20 % of the horizon 1.99 = 40 samples.
  EXPECT_TRUE(r.tasks[1].seconds);
  EXPECT_FALSE(r.tasks[0].seconds);
  for (const auto& t : r.tasks) {
    EXPECT_EQ(t.later, 20);
    EXPECT_EQ(t.later_horizon, 40);
  }
}

// Without a push the closed loop is the plan (the same feedback law): 1e-9 relative.
TEST(ExperimentControl, ClosedLoopWithoutPushIsThePlan) {
  for (const auto& t : result().tasks) {
    std::printf("%s: closed loop without push vs plan %.2g (relative)\n", t.task.c_str(),
                t.plan_closed_loop);
    EXPECT_LE(t.plan_closed_loop, 1e-9) << t.task;
  }
}

// After the same push, the deviation from the plan 0.2 time units on is smaller where Sigmahat (the
// variance along the push over the return) is smallest over the interior than where it is
// largest, on the figure's situation and with the frames of most demonstrations of each task
// (measured: all of them, 10 of 10 and 4 of 4); and the push is answered (less than a tenth of it
// left at the end).
TEST(ExperimentControl, PushReturnsFasterWhereSigmaIsSmall) {
  for (const auto& t : result().tasks) {
    const auto& small = push(t, "smallest Sigmahat");
    const auto& large = push(t, "largest Sigmahat");
    std::printf(
        "%s: variance along the push %.3g -> %.3g left, %.3g -> %.3g left (|push| %.3g); smaller "
        "where Sigmahat is smaller with %d of %d situations' frames\n",
        t.task.c_str(), small.variance, small.deviation, large.variance, large.deviation,
        t.push.norm(), t.push_holds, t.push_situations);
    EXPECT_LT(small.variance, large.variance) << t.task;
    EXPECT_LT(small.deviation, large.deviation) << t.task;
    EXPECT_LT(t.push_small_mean, t.push_large_mean) << t.task;
    EXPECT_GT(2 * t.push_holds, t.push_situations) << t.task;
    for (const auto& p : t.pushes) {
      EXPECT_GE(p.sample, t.interior_first) << t.task << " " << p.where;
      EXPECT_LE(p.sample, t.interior_last) << t.task << " " << p.where;
      EXPECT_GT(p.deviation, 0.0) << t.task << " " << p.where;  // the push did happen
      EXPECT_LT(p.end, 0.1 * t.push.norm()) << t.task << " " << p.where;
    }
  }
}

// The object frame moves over the first half: the online controller (replanning) passes closer
// to its final position than the plan made for the initial frames, which ignores the move.
TEST(ExperimentControl, OnlineControllerPassesCloserToTheMovedObject) {
  for (const auto& t : result().tasks) {
    const auto& online = moving(t, "online controller");
    const auto& stale = moving(t, "plan for the initial frames");
    std::printf("%s: online %.4g, stale plan %.4g from the object's final position (%zu replans)\n",
                t.task.c_str(), online.distance, stale.distance, t.replans);
    EXPECT_LT(online.distance, stale.distance) << t.task;
    EXPECT_GT(t.replans, 1u) << t.task;
    // The stale plan misses by about the move itself (|move| = 0.15 sqrt(2) = 0.21).
    EXPECT_GT(stale.distance, 0.5 * (t.object_to - t.object_from).norm()) << t.task;
  }
}

// Two runs give the same numbers (the task generator is seeded, every step deterministic).
TEST(ExperimentControl, Deterministic) {
  const auto again = tpgmm::run_control(options());
  const auto& r = result();
  ASSERT_EQ(again.tasks.size(), r.tasks.size());
  for (std::size_t k = 0; k < r.tasks.size(); ++k) {
    const auto &a = r.tasks[k], &b = again.tasks[k];
    for (std::size_t m = 0; m < a.tracking.size(); ++m) {
      EXPECT_EQ(a.tracking[m].learned, b.tracking[m].learned);
      EXPECT_EQ(a.tracking[m].unseen, b.tracking[m].unseen);
    }
    for (std::size_t m = 0; m < a.pushes.size(); ++m)
      EXPECT_EQ(a.pushes[m].deviation, b.pushes[m].deviation);
    for (std::size_t m = 0; m < a.moving.size(); ++m)
      EXPECT_EQ(a.moving[m].distance, b.moving[m].distance);
  }
}

// The sleeve under both controllers (experiment_control_orientation.cpp): on the manifold the
// states are rotations (|q| - 1 within 1e-12), the Euclidean controller's quaternions leave the
// unit sphere on the added and distant situations (measured 0.27: more than 0.1); positions track
// each skill's GMR about equally (within 10 % + 0.001 of each other, measured 0.0073 / 0.0849 /
// 0.0719 against 0.0073 / 0.0828 / 0.0722); the push of 28.6 degrees is that angle at its sample
// (28.6-28.7, the rotation's closed form) and both controllers come back within 3 degrees in less
// than 0.2 (measured 0.06) and end within 0.01 degrees of the undisturbed run.
TEST(ExperimentControl, OrientationOnTheManifoldStaysARotation) {
  const tpgmm::OrientationControl& o = result().orientation;
  ASSERT_EQ(o.rows.size(), 6u);
  for (std::size_t k = 0; k < 6; k += 2) {
    const auto &m = o.rows[k], &e = o.rows[k + 1];
    ASSERT_EQ(m.geometry, "riemannian");
    ASSERT_EQ(e.geometry, "euclidean");
    ASSERT_EQ(m.group, e.group);
    EXPECT_LT(m.norm_deviation, 1e-12) << m.group;
    if (m.group != "learned") {
      EXPECT_GT(e.norm_deviation, 0.1) << e.group;
    }
    EXPECT_LT(std::abs(m.position_to_gmr - e.position_to_gmr), 0.1 * e.position_to_gmr + 0.001)
        << m.group;
  }
  ASSERT_EQ(o.pushes.size(), 2u);
  for (const auto& p : o.pushes) {
    EXPECT_GT(p.at_push, 28.6) << p.geometry;
    EXPECT_LT(p.at_push, 28.7) << p.geometry;
    EXPECT_LT(p.within3, 0.2) << p.geometry;
    EXPECT_LT(p.end, 0.01) << p.geometry;
  }
  EXPECT_EQ(o.angle_to_demo_riemannian.size(), o.t_shown.size());
}

// `tpgmm experiment control --out DIR` writes control.{md,csv,json}; the JSON has every field
// experiments/plot.py reads, with the library's numbers, and the script draws control.png from it.
TEST(ExperimentControl, ToolWritesWhatThePlotScriptReads) {
  const std::string dir = ::testing::TempDir() + "tpgmm_experiment_control";
  std::filesystem::remove_all(dir);
  const bool plot = std::filesystem::exists("/usr/bin/python3") &&
                    std::system("/usr/bin/python3 -c 'import matplotlib, numpy' 2>/dev/null") == 0;
  const std::string cmd = std::string(TPGMM_CLI) + " experiment control --data " + TPGMM_DATA +
                          " --out " + dir + (plot ? "" : " --no-plot") + " > " + dir + ".log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  for (const char* ext : {".md", ".csv", ".json"})
    EXPECT_TRUE(std::filesystem::is_regular_file(dir + "/control" + ext)) << ext;
  const json j = load_json(dir + "/control.json");
  EXPECT_EQ(j["format"], "tpgmm.control");
  for (const char* key : {"order", "r"}) EXPECT_TRUE(j.contains(key)) << key;
  ASSERT_EQ(j["tasks"].size(), 2u);
  const auto& r = result();
  for (std::size_t k = 0; k < 2; ++k) {
    const json& t = j["tasks"][k];
    for (const char* key : {"task", "demos", "situation", "push", "moving", "tracking"})
      ASSERT_TRUE(t.contains(key)) << key;
    EXPECT_TRUE(t["demos"][0].contains("y"));
    const json& s = t["situation"];
    for (const char* key : {"demo", "mean", "sigma", "plan", "trace"})
      EXPECT_TRUE(s.contains(key)) << key;
    const auto T = s["mean"].size();
    EXPECT_EQ(s["sigma"].size(), T);
    EXPECT_EQ(s["plan"].size(), T);
    const json& p = t["push"];
    for (const char* key : {"dy", "seconds", "later", "later_t", "runs"})
      EXPECT_TRUE(p.contains(key)) << key;
    ASSERT_EQ(p["runs"].size(), 3u);
    for (std::size_t m = 0; m < 3; ++m) {
      const json& run = p["runs"][m];
      for (const char* key : {"where", "sample", "t", "trace", "deviation", "path"})
        EXPECT_TRUE(run.contains(key)) << key;
      EXPECT_EQ(run["path"].size(), T);
      EXPECT_EQ(run["deviation"].get<double>(), r.tasks[k].pushes[m].deviation);
    }
    const json& mv = t["moving"];
    for (const char* key : {"frame", "from", "to", "t0", "t1", "replans", "runs"})
      EXPECT_TRUE(mv.contains(key)) << key;
    ASSERT_EQ(mv["runs"].size(), 3u);
    for (std::size_t m = 0; m < 3; ++m) {
      const json& run = mv["runs"][m];
      for (const char* key : {"method", "distance", "sample", "path"})
        EXPECT_TRUE(run.contains(key)) << key;
      EXPECT_EQ(run["path"].size(), T);
      EXPECT_EQ(run["distance"].get<double>(), r.tasks[k].moving[m].distance);
    }
  }
  const json& o = j["orientation"];
  for (const char* key : {"rows", "push", "shown"}) ASSERT_TRUE(o.contains(key)) << key;
  ASSERT_EQ(o["rows"].size(), 6u);
  EXPECT_EQ(o["rows"][1]["norm_deviation"].get<double>(), r.orientation.rows[1].norm_deviation);
  ASSERT_EQ(o["push"]["runs"].size(), 2u);
  EXPECT_EQ(o["push"]["runs"][0]["angle"].size(), o["push"]["t"].size());
  if (!plot) GTEST_SKIP() << "no /usr/bin/python3 with matplotlib: the figure is not drawn";
  for (const char* name : {"control.png", "control_orientation.png"}) {
    const auto png = std::filesystem::path(dir) / "figures" / name;
    ASSERT_TRUE(std::filesystem::is_regular_file(png)) << name;
    EXPECT_GT(std::filesystem::file_size(png), 20000u) << name;
  }
}

TEST(ExperimentControl, MissingDataIsInvalidInput) {
  tpgmm::ExperimentOptions o;
  o.control_demos = "/nonexistent/demos.json";
  EXPECT_THROW(tpgmm::run_control(o), tpgmm::InvalidInput);
}

}  // namespace
