// The manifold EM against the Euclidean EM on the same data (issue 21 item 2): the 11 sleeve
// demonstrations (`tpgmm generate sleeve`, seed 1, T = 200, dim 7 = position + quaternion,
// 3 frames), K = 4, the tool's defaults otherwise. Fixed iteration counts compare the cost of one
// iteration; the converged fits compare `tpgmm fit` (87 euclidean, 99 riemannian iterations).
// Run:
//   build/bench/bench_riemannian --benchmark_repetitions=10 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include "tpgmm/fit.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/tasks.hpp"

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
BENCHMARK(BM_Sleeve_Euclidean)->Arg(0)->Arg(20)->ArgName("max_iter")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sleeve_Riemannian)
    ->Arg(0)
    ->Arg(20)
    ->ArgName("max_iter")
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
