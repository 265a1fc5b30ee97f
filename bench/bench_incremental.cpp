// Speed of the incremental techniques against the batch refit on a sweeping-sized problem:
// 6 remembered + 1 new demonstration × 200 samples, K = 4, 3 frames (the size), and
// model addition with each NLopt optimizer. Run:
//   build/bench/bench_incremental --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <cmath>

#include "synthetic.hpp"
#include "tpgmm/incremental.hpp"

namespace {

struct Problem {
  std::vector<tpgmm::Demonstration> old, added;
  tpgmm::Skill skill;
  Problem()
      : old(tpgmm::test::synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11, 200)),
        added(tpgmm::test::synthetic_set("new", 1, {1.0, -0.6}, 0.15, 13, 200)) {
    tpgmm::FitOptions o;
    o.K = 4;
    skill = tpgmm::fit_skill(old, o);
  }
};

const Problem& problem() {
  static const Problem p;
  return p;
}

void BM_Generative(benchmark::State& state) {
  const auto& p = problem();
  for (auto _ : state)
    benchmark::DoNotOptimize(tpgmm::add_generative(p.skill, p.added).skill.model.priors().data());
}
BENCHMARK(BM_Generative)->Unit(benchmark::kMillisecond);

void BM_DirectUpdate(benchmark::State& state) {
  const auto& p = problem();
  for (auto _ : state)
    benchmark::DoNotOptimize(
        tpgmm::add_by_direct_update(p.skill, p.added).skill.model.priors().data());
}
BENCHMARK(BM_DirectUpdate)->Unit(benchmark::kMillisecond);

void BM_BatchRefit(benchmark::State& state) {
  const auto& p = problem();
  tpgmm::FitOptions o;
  o.K = 4;
  for (auto _ : state)
    benchmark::DoNotOptimize(tpgmm::batch_refit(p.old, p.added, o).skill.model.priors().data());
}
BENCHMARK(BM_BatchRefit)->Unit(benchmark::kMillisecond);

void BM_ModelAddition(benchmark::State& state) {
  const auto& p = problem();
  tpgmm::ModelAdditionOptions o;
  o.optimizer = static_cast<tpgmm::Optimizer>(state.range(0));
  o.ftol_rel = std::pow(10.0, -static_cast<double>(state.range(1)));
  int evals = 0;
  double f = 0.0;
  for (auto _ : state) {
    const auto r = tpgmm::add_by_model_addition(p.skill, p.added, o);
    evals = r.report.evaluations;
    f = r.report.objective_after;
  }
  state.counters["evaluations"] = evals;
  state.counters["eq13"] = f;
  state.SetLabel(tpgmm::to_string(o.optimizer));
}
// Second argument: ftol_rel = 10^-arg.
BENCHMARK(BM_ModelAddition)
    ->Args({static_cast<int>(tpgmm::Optimizer::Lbfgs), 8})
    ->Args({static_cast<int>(tpgmm::Optimizer::Bobyqa), 8})
    ->Args({static_cast<int>(tpgmm::Optimizer::Bobyqa), 6})
    ->Args({static_cast<int>(tpgmm::Optimizer::Bobyqa), 4})
    ->Args({static_cast<int>(tpgmm::Optimizer::Lbfgs), 6})
    ->Args({static_cast<int>(tpgmm::Optimizer::Sbplx), 8})
    ->Args({static_cast<int>(tpgmm::Optimizer::NelderMead), 8})
    ->Args({static_cast<int>(tpgmm::Optimizer::NelderMead), 6})
    ->ArgNames({"optimizer", "ftol_exp"})
    ->Unit(benchmark::kMillisecond);

// One evaluation of eq. 13 on the 7 targets (what the optimizers spend their time on).
void BM_Eq13Objective(benchmark::State& state) {
  const auto& p = problem();
  std::vector<tpgmm::Demonstration> targets = p.old;
  targets.insert(targets.end(), p.added.begin(), p.added.end());
  for (auto _ : state) benchmark::DoNotOptimize(tpgmm::eq13_objective(p.skill.model, targets));
}
BENCHMARK(BM_Eq13Objective)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
