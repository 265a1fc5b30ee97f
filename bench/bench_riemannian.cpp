// The manifold EM against the Euclidean EM on the same data (issue 21 item 2): the 11 sleeve
// demonstrations (`tpgmm generate sleeve`, seed 1, T = 200, dim 7 = position + quaternion,
// 3 frames), K = 4, the tool's defaults otherwise. Fixed iteration counts compare the cost of one
// iteration; the converged fits compare `tpgmm fit` (87 euclidean, 99 riemannian iterations).
// Model addition on the manifold (demo05 added to the skill of demo01-04, K = 4, the registry's
// defaults there: lbfgs, ftol_rel 1e-5; and bobyqa at the same tolerance) times eq. 13 on the
// manifold GMR, its inner loop: per_evaluation is a value and gradient (lbfgs) or a value.
// The controller each way on one sleeve situation (BM_Sleeve_*Lqt, below).
// Run:
//   build/bench/bench_riemannian --benchmark_repetitions=10 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <string>

#include "tpgmm/control.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/tasks.hpp"
#include "tpgmm/techniques.hpp"

namespace {

const std::vector<tpgmm::Demonstration>& sleeve() {
  static const std::vector<tpgmm::Demonstration> demos = tpgmm::make_sleeve().demos;
  return demos;
}

// range(0) = max_iter: 0 for the tool's defaults (the converged fit), otherwise that many
// iterations made (min_iter = max_iter, so the stop rule cannot end the loop earlier).
tpgmm::FitOptions options(const benchmark::State& state) {
  tpgmm::FitOptions o;
  o.K = 4;
  if (state.range(0) > 0) {
    o.max_iter = static_cast<int>(state.range(0));
    o.min_iter = o.max_iter;
  }
  return o;
}

template <class Fit>
void run(benchmark::State& state, Fit&& fit) {
  const auto& demos = sleeve();
  const auto o = options(state);
  int iterations = 0;
  for (auto _ : state) {
    auto r = fit(demos, o);
    iterations = r.report.iterations;
    benchmark::DoNotOptimize(r.model.priors().data());
  }
  state.counters["em_iterations"] = iterations;
  // The time of one EM iteration (the fit's time over its iterations), printed in seconds.
  state.counters["per_em_iteration"] = benchmark::Counter(
      static_cast<double>(iterations),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// The whole fit (frames to local data, time-based init, EM, final log-likelihood) each way.
void BM_Sleeve_Euclidean(benchmark::State& state) {
  run(state, [](const auto& d, const auto& o) { return tpgmm::fit(d, o); });
}
void BM_Sleeve_Riemannian(benchmark::State& state) {
  run(state, [](const auto& d, const auto& o) { return tpgmm::fit_riemannian(d, o); });
}
// One model addition on the manifold: the new demonstration's riemannian EM, the concatenation
// and eq. 13 minimised by range(0) = 0: lbfgs (~310 values and gradients of eq. 13 on the manifold
// GMR, 5 targets x 200 samples) or 1: bobyqa (~390 values); per_evaluation is the addition's time
// over its evaluations.
void BM_Sleeve_RiemannianModelAddition(benchmark::State& state) {
  const tpgmm::TaskSet set = tpgmm::make_sleeve();
  tpgmm::FitOptions o;
  o.K = 4;
  const tpgmm::RiemannianSkill skill = tpgmm::fit_riemannian_skill(set.select(set.learn), o);
  const auto added = set.select({set.add.front()});
  tpgmm::AddSettings settings;
  settings.em = o;
  settings.set("optimizer", std::string(state.range(0) == 0 ? "lbfgs" : "bobyqa"));
  int evaluations = 0;
  for (auto _ : state) {
    const tpgmm::RiemannianAddResult r = tpgmm::add(skill, added, "addition", settings);
    evaluations = r.report.eq13 ? r.report.eq13->evaluations : 0;
    benchmark::DoNotOptimize(r.skill.model.priors().data());
  }
  state.counters["eq13_evaluations"] = evaluations;
  state.counters["per_evaluation"] = benchmark::Counter(
      static_cast<double>(evaluations),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

BENCHMARK(BM_Sleeve_Euclidean)->Arg(0)->Arg(20)->ArgName("max_iter")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sleeve_Riemannian)
    ->Arg(0)
    ->Arg(20)
    ->ArgName("max_iter")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sleeve_RiemannianModelAddition)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("bobyqa")
    ->Unit(benchmark::kMillisecond);

}  // namespace

// Linear quadratic tracking of the sleeve's demo01 situation (T = 200, order 2, r = 1e-3) from
// the skill of demo01-04 (K = 4) each way: the Euclidean recursion once over the grid (D = 7), and
// on the manifold the problem solved again at every sample in the tangent space at the pose
// (d = 6), O(T^2): `tpgmm reproduce --controller lqt` per situation, the reproduction included.
template <class M>
void run_lqt(benchmark::State& state, const M& model) {
  const auto& d = sleeve().front();
  tpgmm::LqtOptions o;
  for (auto _ : state) {
    auto s = tpgmm::lqt(model, d.frames, d.t, o);
    benchmark::DoNotOptimize(s);
  }
}
const std::vector<tpgmm::Demonstration>& learned() {
  static const std::vector<tpgmm::Demonstration> demos(sleeve().begin(), sleeve().begin() + 4);
  return demos;
}
void BM_Sleeve_EuclideanLqt(benchmark::State& state) {
  tpgmm::FitOptions o;
  o.K = 4;
  run_lqt(state, tpgmm::fit(learned(), o).model);
}
void BM_Sleeve_ManifoldLqt(benchmark::State& state) {
  tpgmm::FitOptions o;
  o.K = 4;
  run_lqt(state, tpgmm::fit_riemannian(learned(), o).model);
}
BENCHMARK(BM_Sleeve_EuclideanLqt)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sleeve_ManifoldLqt)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
