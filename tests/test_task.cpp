// Tasks a person defines (include/tpgmm/task.hpp): frames by kind against their closed forms,
// strokes made demonstrations (trimming, spline, A.1 frames), markers back from frames, the JSON
// forms and the demonstrations file's "task", and every bad input refused with its reason.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/task.hpp"

namespace tpgmm {
namespace {

constexpr double kPi = 3.14159265358979323846;

Task reaching_task() {
  return {{{"start", TaskFrameKind::StrokeStart, {}, {}},
           {"target", TaskFrameKind::Point, {}, {}},
           {"approach", TaskFrameKind::Relative, "target", "start"}}};
}

template <class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "(no InvalidInput)";
}

// A straight stroke from p to q at constant speed, n points 10 ms apart, with `still` repeats of
// its first and last point (a press before moving, a stop before releasing).
void straight_stroke(const Eigen::Vector2d& p, const Eigen::Vector2d& q, int n, int still,
                     Eigen::VectorXd& time, Eigen::MatrixXd& points) {
  const int N = n + 2 * still;
  time.resize(N);
  points.resize(N, 2);
  for (int k = 0; k < N; ++k) {
    const int moving = std::clamp(k - still, 0, n - 1);
    time(k) = 10.0 * k;
    points.row(k) = (p + (q - p) * (static_cast<double>(moving) / (n - 1))).transpose();
  }
}

TEST(Task, FramesOfEveryKindEqualTheirClosedForms) {
  const Task task = {{{"a", TaskFrameKind::Point, {}, {}},
                      {"b", TaskFrameKind::Oriented, {}, {}},
                      {"c", TaskFrameKind::StrokeEnd, {}, {}},
                      {"d", TaskFrameKind::Relative, "a", "b"}}};
  Markers m;
  m["a"].at = {0.1, 0.2};
  m["b"].at = {1.1, -0.3};
  m["b"].angle = 0.7;
  m["c"].at = {-0.5, 0.5};
  m["c"].angle = -2.0;
  const auto frames = task_frames(task, m, "markers");
  ASSERT_EQ(frames.size(), 4u);
  // point: A = I, b = at (exact)
  EXPECT_EQ(frames[0].A, Eigen::Matrix2d::Identity());
  EXPECT_EQ(frames[0].b, m["a"].at);
  // oriented and a stroke kind in a situation: A = R(angle) (1e-15: cos/sin rounding)
  for (const auto& [j, angle] : {std::pair{1, 0.7}, std::pair{2, -2.0}}) {
    Eigen::Matrix2d R;
    R << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
    EXPECT_LT((frames[static_cast<std::size_t>(j)].A - R).norm(), 1e-15);
  }
  EXPECT_EQ(frames[1].b, m["b"].at);
  // relative: at a's origin, first axis the unit vector towards b's origin, second its normal
  const Eigen::Vector2d u = (m["b"].at - m["a"].at).normalized();
  EXPECT_EQ(frames[3].b, m["a"].at);
  EXPECT_LT((frames[3].A.col(0) - u).norm(), 1e-15);
  EXPECT_LT((frames[3].A.col(1) - Eigen::Vector2d(-u.y(), u.x())).norm(), 1e-15);
}

TEST(Task, MarkersOfFramesInvertTaskFrames) {
  const Task task = reaching_task();
  Markers m;
  m["start"].at = {-0.8, 0.1};
  m["start"].angle = 2.5;
  m["target"].at = {0.6, 0.4};
  const auto frames = task_frames(task, m, "markers");
  TaskParameters tracks(frames.begin(), frames.end());
  const Markers back = task_markers(task, tracks, "demo");
  ASSERT_EQ(back.size(), 2u);  // the relative frame has none
  EXPECT_LT((back.at("start").at - m["start"].at).norm(), 1e-15);
  EXPECT_NEAR(back.at("start").angle, 2.5, 1e-14);
  EXPECT_EQ(back.at("target").at, m["target"].at);
}

TEST(Task, StrokeBecomesTheMovementWithItsA1Frames) {
  // A straight stroke at constant speed: the cubic spline of a linear path is the path, so the
  // resampled y_k = p + (q - p) t_k (1e-12: spline solve rounding); the press and stop repeats
  // are trimmed, so y_1 = p and y_T = q.
  const Eigen::Vector2d p(-0.8, -0.2), q(0.9, 0.3);
  Eigen::VectorXd time;
  Eigen::MatrixXd points;
  straight_stroke(p, q, 30, 4, time, points);
  Markers m;
  m["object"].at = {0.0, 0.25};
  const Demonstration d = demonstration_from_stroke("demo01", time, points, sweeping_task(), m, 50);
  ASSERT_EQ(d.y.rows(), 50);
  EXPECT_NEAR(d.t(0), 0.0, 0.0);
  EXPECT_NEAR(d.t(49), 1.0, 0.0);
  for (Eigen::Index k = 0; k < 50; ++k) {
    EXPECT_LT((d.y.row(k).transpose() - (p + (q - p) * d.t(k))).norm(), 1e-12) << k;
  }
  ASSERT_EQ(d.frames.size(), 3u);
  const Eigen::Vector2d u = (q - p).normalized();
  // stroke-start: b = y_1, first axis towards y_4 (along the line); stroke-end: towards y_{T-3}
  EXPECT_LT((d.frames[0].samples[0].b - p).norm(), 1e-12);
  EXPECT_LT((d.frames[0].samples[0].A.col(0) - u).norm(), 1e-12);
  EXPECT_EQ(d.frames[1].samples[0].b, m["object"].at);
  EXPECT_LT((d.frames[2].samples[0].b - q).norm(), 1e-12);
  EXPECT_LT((d.frames[2].samples[0].A.col(0) + u).norm(), 1e-12);
  // The markers of the demonstration: the stroke's ends snapped, their angles the axes'.
  const Markers snapped = task_markers(sweeping_task(), d.frames, "demo");
  EXPECT_NEAR(snapped.at("start").angle, std::atan2(u.y(), u.x()), 1e-12);
  EXPECT_NEAR(std::remainder(snapped.at("dustpan").angle - std::atan2(u.y(), u.x()) - kPi, 2 * kPi),
              0.0, 1e-12);
}

TEST(Task, StrokeTimesFromTheEventsDecideTheResampling) {
  // The same path drawn slowly at first: t is the stroke's own time, so halfway in time is not
  // halfway along the path. Points at x = s^2 for times s = 0..1: y(t=0.5) = 0.25 (1e-3: the
  // spline interpolates x(s) = s^2, a cubic, exactly up to the end conditions).
  const int n = 21;
  Eigen::VectorXd time(n);
  Eigen::MatrixXd points(n, 2);
  for (int k = 0; k < n; ++k) {
    const double s = k / 20.0;
    time(k) = 1000.0 * s;
    points.row(k) << s * s, 0.5 * s * s;
  }
  Markers m;
  m["object"].at = {0.0, 0.25};
  const Demonstration d = demonstration_from_stroke("slow", time, points, sweeping_task(), m, 201);
  EXPECT_NEAR(d.y(100, 0), 0.25, 1e-3);
}

TEST(Task, JsonRoundTripsAndTheDemonstrationsFileCarriesTheTask) {
  const Task task = reaching_task();
  const Task back = parse_task(task_to_json(task), "task.json");
  ASSERT_EQ(back.frames.size(), 3u);
  EXPECT_EQ(back.frames[2].kind, TaskFrameKind::Relative);
  EXPECT_EQ(back.frames[2].of, "target");
  EXPECT_EQ(back.frames[2].towards, "start");
  Markers m;
  m["start"].at = {-0.8, 0.1};
  m["start"].angle = 0.3;
  m["target"].at = {0.6, 0.4};
  const Markers mb = parse_markers(markers_to_json(task, m), task, "markers");
  EXPECT_EQ(mb.at("start").at, m["start"].at);
  EXPECT_EQ(mb.at("start").angle, 0.3);

  Eigen::VectorXd time;
  Eigen::MatrixXd points;
  straight_stroke({-0.8, 0.1}, {0.6, 0.4}, 20, 0, time, points);
  const Demonstration d = demonstration_from_stroke("a", time, points, task, m, 40);
  const std::string text = demonstrations_to_json({d}, task);
  // Readers that do not need the task ignore it; the task reader finds it.
  const auto demos = parse_demonstrations(text, "demos.json");
  ASSERT_EQ(demos.size(), 1u);
  EXPECT_EQ(demos[0].frames, d.frames);
  const auto t = parse_demonstrations_task(text, "demos.json");
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->frames.size(), 3u);
  EXPECT_EQ(t->frames[1].name, "target");
  EXPECT_FALSE(parse_demonstrations_task(demonstrations_to_json({d}), "plain.json").has_value());
}

TEST(Task, BadTasksAreRefusedWithTheirReason) {
  const auto bad = [](const std::string& frames) {
    return message_of([&] { parse_task("{\"frames\": " + frames + "}", "t.json"); });
  };
  EXPECT_NE(bad("[]").find("1 to 8 frames"), std::string::npos);
  EXPECT_NE(bad(R"([{"name": "a", "kind": "point"}, {"name": "a", "kind": "point"}])")
                .find("'a' is used twice"),
            std::string::npos);
  EXPECT_NE(bad(R"([{"name": "a", "kind": "circle"}])").find("unknown kind 'circle'"),
            std::string::npos);
  EXPECT_NE(bad(R"([{"name": "", "kind": "point"}])").find("1 to 32 characters"),
            std::string::npos);
  EXPECT_NE(
      bad(R"([{"name": "a", "kind": "point"}, {"name": "r", "kind": "relative", "of": "a", "towards": "x"}])")
          .find("\"towards\" names no frame"),
      std::string::npos);
  EXPECT_NE(
      bad(R"([{"name": "a", "kind": "point"}, {"name": "r", "kind": "relative", "of": "a", "towards": "a"}])")
          .find("the same frame"),
      std::string::npos);
  EXPECT_NE(
      bad(R"([{"name": "a", "kind": "point"}, {"name": "r", "kind": "relative", "of": "a", "towards": "s"}, {"name": "s", "kind": "relative", "of": "a", "towards": "r"}])")
          .find("relative itself"),
      std::string::npos);
  EXPECT_NE(bad(R"([{"name": "a", "kind": "point", "of": "b"}])").find("only a relative frame"),
            std::string::npos);
  EXPECT_NE(bad(R"([{"name": "a"}])").find("kind"), std::string::npos);
}

TEST(Task, BadMarkersAndStrokesAreRefusedWithTheirReason) {
  const Task task = reaching_task();
  const auto markers = [&](const std::string& text) {
    return message_of([&] { parse_markers(text, task, "markers"); });
  };
  EXPECT_NE(markers(R"({"goal": {"at": [0, 0]}})").find("no frame of this name"),
            std::string::npos);
  EXPECT_NE(markers(R"({"approach": {"at": [0, 0]}})").find("relative"), std::string::npos);
  EXPECT_NE(markers(R"({"start": {"at": [0, 0]}})").find("angle"), std::string::npos);
  EXPECT_NE(markers(R"({"target": {"at": [0]}})").find("at"), std::string::npos);
  // a missing marker, and a relative frame whose origins coincide
  Markers m;
  m["target"].at = {0.1, 0.1};
  EXPECT_NE(message_of([&] { task_frames(task, m, "markers"); }).find("'start' has no marker"),
            std::string::npos);
  m["start"].at = {0.1, 0.1};
  EXPECT_NE(message_of([&] { task_frames(task, m, "markers"); }).find("coincide"),
            std::string::npos);
  m["start"].at = {0.1, std::nan("")};
  EXPECT_NE(message_of([&] { task_frames(task, m, "markers"); }).find("not finite"),
            std::string::npos);

  m["start"].at = {-0.5, 0.0};
  Eigen::VectorXd time;
  Eigen::MatrixXd points;
  straight_stroke({-0.5, 0.0}, {0.5, 0.0}, 20, 2, time, points);
  Eigen::VectorXd back = time;
  back(5) = back(4) - 1.0;
  EXPECT_NE(message_of([&] {
              demonstration_from_stroke("x", back, points, task, m);
            }).find("time goes back"),
            std::string::npos);
  // only still points: no movement
  Eigen::MatrixXd still = Eigen::MatrixXd::Zero(time.size(), 2);
  EXPECT_NE(message_of([&] {
              demonstration_from_stroke("x", time, still, task, m);
            }).find("at least 4 points"),
            std::string::npos);
  EXPECT_NE(message_of([&] {
              demonstration_from_stroke("x", time, points.leftCols(1), task, m);
            }).find("N x 2"),
            std::string::npos);
  EXPECT_NE(message_of([&] {
              demonstration_from_stroke("x", time, points, task, m, 5);
            }).find("at least 10"),
            std::string::npos);
  // a demonstrations file whose task does not match its frames
  const Demonstration d = demonstration_from_stroke("x", time, points, task, m, 20);
  const std::string text = demonstrations_to_json({d}, task);
  const Task two = {
      {{"start", TaskFrameKind::StrokeStart, {}, {}}, {"target", TaskFrameKind::Point, {}, {}}}};
  EXPECT_NE(message_of([&] {
              demonstrations_to_json({d}, two);
            }).find("2 frames of dim 2 do not match the demonstrations' 3"),
            std::string::npos);
  const auto pos = text.find("\"task\"");
  ASSERT_NE(pos, std::string::npos);
  std::string mismatched =
      text.substr(0, pos) + R"("task": {"frames": [{"name": "a", "kind": "point"}]}})";
  EXPECT_NE(message_of([&] {
              parse_demonstrations_task(mismatched, "d.json");
            }).find("do not match the file's 3 frames"),
            std::string::npos);
}

}  // namespace
}  // namespace tpgmm
