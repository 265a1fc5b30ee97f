// Speed of linear quadratic tracking (issue 20's goals): LQT for T = 200, D = 2, order 2, K = 4
// from a skill (goal <= 50 us), the recursion alone and the batch form on the same targets (the
// 398 x 398 system pbdlib's demo_TPMPC01 solves; bench/lqt_batch_octave.m times pbdlib's own
// formula under Octave on the same problem size), and one online control tick with constant frames
// (goal <= 2 us) and when a frame changed (goal <= 20 us). Run, beside the Octave script:
//   build/bench/bench_control --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
//   octave --no-gui bench/lqt_batch_octave.m

#include <benchmark/benchmark.h>

#include "tpgmm/control.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"

namespace {

struct Setup {
  tpgmm::Model model;
  tpgmm::Situation situation;
  std::vector<tpgmm::Frame> frames, moved;
};

// K = 4 on the real pbdlib demonstrations (T = 200, D = 2, P = 2), reproduced for demo01's frames.
const Setup& setup() {
  static const Setup s = [] {
    const auto demos =
        tpgmm::read_demonstrations(std::string(TPGMM_DATA) + "/pbdlib-tpgmm01/demos.json");
    tpgmm::FitOptions o;
    o.K = 4;
    Setup r{tpgmm::fit(demos, o).model, {}, {}, {}};
    r.situation.name = demos[0].name;
    r.situation.t = demos[0].t;
    r.situation.frames = demos[0].frames;
    for (const auto& f : demos[0].frames) r.frames.push_back(f.samples[0]);
    r.moved = r.frames;
    r.moved.back().b += Eigen::Vector2d(0.01, -0.01);
    return r;
  }();
  return s;
}

// The whole path from a skill: products, GMR with covariance, gmr targets, Riccati recursion with
// gains and feed-forward, forward pass.
void BM_Lqt_FromSkill(benchmark::State& state) {
  const Setup& s = setup();
  tpgmm::LqtOptions o;
  o.order = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto sol = tpgmm::lqt(s.model, s.situation.frames, s.situation.t, o);
    benchmark::DoNotOptimize(sol.x.data());
  }
}
BENCHMARK(BM_Lqt_FromSkill)
    ->Arg(2)
    ->Arg(1)
    ->Arg(3)
    ->ArgName("order")
    ->Unit(benchmark::kMicrosecond);

// The solvers alone on the same gmr targets: the O(T) recursion and the O(T^3) batch form.
void BM_Lqt_Recursion(benchmark::State& state) {
  const Setup& s = setup();
  const tpgmm::LqtOptions o;
  const auto tg = tpgmm::lqt_targets(s.model, s.situation.frames, s.situation.t, o);
  const auto chain = tpgmm::integrator_chain(2, o.order, s.situation.t[1] - s.situation.t[0]);
  for (auto _ : state) {
    auto sol = tpgmm::lqt(chain, tg, o.r, tg.start);
    benchmark::DoNotOptimize(sol.x.data());
  }
}
BENCHMARK(BM_Lqt_Recursion)->Unit(benchmark::kMicrosecond);

void BM_Lqt_Batch(benchmark::State& state) {
  const Setup& s = setup();
  const tpgmm::LqtOptions o;
  const auto tg = tpgmm::lqt_targets(s.model, s.situation.frames, s.situation.t, o);
  const auto chain = tpgmm::integrator_chain(2, o.order, s.situation.t[1] - s.situation.t[0]);
  for (auto _ : state) {
    auto sol = tpgmm::lqt_batch(chain, tg, o.r, tg.start);
    benchmark::DoNotOptimize(sol.x.data());
  }
}
BENCHMARK(BM_Lqt_Batch)->Unit(benchmark::kMillisecond);

// One control tick with the frames of the last tick (the steady state of a control loop).
void BM_ControllerTick_ConstantFrames(benchmark::State& state) {
  const Setup& s = setup();
  tpgmm::Controller ctl(s.model, s.situation.t);
  Eigen::VectorXd x = ctl.chain().B.col(0);
  ctl.step(s.situation.t[0], x, s.frames);
  Eigen::Index k = 0;
  const Eigen::Index T = s.situation.t.size();
  for (auto _ : state) {
    const auto& u = ctl.step(s.situation.t[k], x, s.frames);
    benchmark::DoNotOptimize(u.data());
    k = (k + 1) % (T - 1);
  }
}
BENCHMARK(BM_ControllerTick_ConstantFrames)->Unit(benchmark::kNanosecond);

// One control tick where the object frame moved since the last tick (alternating two positions):
// the controller re-plans for the new frames (DESIGN: ALGORITHMS.md "Linear quadratic tracking").
void BM_ControllerTick_FrameChanged(benchmark::State& state) {
  const Setup& s = setup();
  tpgmm::Controller ctl(s.model, s.situation.t);
  Eigen::VectorXd x = ctl.chain().B.col(0);
  bool flip = false;
  Eigen::Index k = 0;
  const Eigen::Index T = s.situation.t.size();
  for (auto _ : state) {
    const auto& u = ctl.step(s.situation.t[k], x, flip ? s.moved : s.frames);
    benchmark::DoNotOptimize(u.data());
    flip = !flip;
    k = (k + 1) % (T - 1);
  }
  state.counters["replans"] = static_cast<double>(ctl.replans());
}
BENCHMARK(BM_ControllerTick_FrameChanged)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
