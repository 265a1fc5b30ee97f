// Speed of the incremental techniques against the batch refit on a sweeping-sized problem:
// 6 remembered + 1 new demonstration × 200 samples, K = 4, 3 frames (the size), and
// model addition with each NLopt optimizer; frames written per sample (equal in value) and frames
// that move (issue 13 item 5); reproduction with a moving frame. Run:
//   build/bench/bench_incremental --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "synthetic.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"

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
    evals = r.report.eq13->evaluations;
    f = r.report.eq13->after;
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

// ---- frames given per sample (issue 13 item 5) -------------------------------------------------

// Every track written per sample: the same frame T times.
tpgmm::TaskParameters per_sample(const tpgmm::TaskParameters& frames, Eigen::Index T) {
  tpgmm::TaskParameters out;
  for (const auto& track : frames)
    out.emplace_back(std::vector<tpgmm::Frame>(static_cast<std::size_t>(T), track.at(0)));
  return out;
}

// The object frame (frame 2) moving along each demonstration: turning by up to 0.3 rad and
// sliding by (0.2, -0.1), as a moved object would.
std::vector<tpgmm::Demonstration> with_moving_object(std::vector<tpgmm::Demonstration> demos) {
  for (auto& d : demos) {
    const tpgmm::Frame f0 = d.frames[1].at(0);
    std::vector<tpgmm::Frame> samples;
    for (Eigen::Index k = 0; k < d.samples(); ++k) {
      const double s = static_cast<double>(k) / static_cast<double>(d.samples());
      Eigen::Matrix2d R;
      R << std::cos(0.3 * s), -std::sin(0.3 * s), std::sin(0.3 * s), std::cos(0.3 * s);
      samples.push_back({R * f0.A, f0.b + Eigen::Vector2d(0.2 * s, -0.1 * s)});
    }
    d.frames[1] = tpgmm::FrameTrack(std::move(samples));
  }
  return demos;
}

// pbdlib-tpgmm01 (K = 3, learn demo01-03, add demo04), frames as recorded (constant) or written
// per sample with the same values.
struct Pbdlib {
  std::vector<tpgmm::Demonstration> added, added_ps;
  tpgmm::Skill skill, skill_ps;
  Pbdlib() {
    const std::string here = __FILE__;
    const auto all = tpgmm::read_demonstrations(here.substr(0, here.rfind("/bench/")) +
                                                "/data/pbdlib-tpgmm01/demos.json");
    tpgmm::FitOptions o;
    o.K = 3;
    skill = tpgmm::fit_skill({all.begin(), all.begin() + 3}, o);
    skill_ps = skill;
    for (auto& r : skill_ps.memory.demos) r.frames = per_sample(r.frames, r.t.size());
    added = {all[3]};
    added_ps = added;
    added_ps[0].frames = per_sample(added[0].frames, added[0].samples());
  }
};

const Pbdlib& pbdlib() {
  static const Pbdlib p;
  return p;
}

// Argument: 0 = constant frames, 1 = the same frames written per sample.
void BM_PbdlibAddition(benchmark::State& state) {
  const auto& p = pbdlib();
  const bool ps = state.range(0) == 1;
  int evals = 0;
  for (auto _ : state) {
    const auto r =
        tpgmm::add_by_model_addition(ps ? p.skill_ps : p.skill, ps ? p.added_ps : p.added);
    evals = r.report.eq13->evaluations;
  }
  state.counters["evaluations"] = evals;
  state.SetLabel(ps ? "per-sample frames" : "constant frames");
}
BENCHMARK(BM_PbdlibAddition)->Arg(0)->Arg(1)->ArgName("per_sample")->Unit(benchmark::kMillisecond);

void BM_PbdlibGenerative(benchmark::State& state) {
  const auto& p = pbdlib();
  const bool ps = state.range(0) == 1;
  for (auto _ : state)
    benchmark::DoNotOptimize(
        tpgmm::add_generative(ps ? p.skill_ps : p.skill, ps ? p.added_ps : p.added)
            .skill.model.priors()
            .data());
  state.SetLabel(ps ? "per-sample frames" : "constant frames");
}
BENCHMARK(BM_PbdlibGenerative)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("per_sample")
    ->Unit(benchmark::kMillisecond);

// The sweeping-sized problem (6 + 1 demonstrations × 200 samples, K = 4, 3 frames) with the object
// frame moving along every demonstration: model addition with the default (L-BFGS).
struct Moving {
  std::vector<tpgmm::Demonstration> old, added;
  tpgmm::Skill skill;
  Moving()
      : old(with_moving_object(tpgmm::test::synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11, 200))),
        added(
            with_moving_object(tpgmm::test::synthetic_set("new", 1, {1.0, -0.6}, 0.15, 13, 200))) {
    tpgmm::FitOptions o;
    o.K = 4;
    skill = tpgmm::fit_skill(old, o);
  }
};

const Moving& moving() {
  static const Moving p;
  return p;
}

void BM_MovingFramesAddition(benchmark::State& state) {
  const auto& p = moving();
  int evals = 0;
  double f = 0.0;
  for (auto _ : state) {
    const auto r = tpgmm::add_by_model_addition(p.skill, p.added);
    evals = r.report.eq13->evaluations;
    f = r.report.eq13->after;
  }
  state.counters["evaluations"] = evals;
  state.counters["eq13"] = f;
}
BENCHMARK(BM_MovingFramesAddition)->Unit(benchmark::kMillisecond);

void BM_MovingFramesGenerative(benchmark::State& state) {
  const auto& p = moving();
  for (auto _ : state)
    benchmark::DoNotOptimize(tpgmm::add_generative(p.skill, p.added).skill.model.priors().data());
}
BENCHMARK(BM_MovingFramesGenerative)->Unit(benchmark::kMillisecond);

// One 200-step reproduction with the moving object frame, mean + covariance.
void BM_MovingFramesReproduce_200(benchmark::State& state) {
  const auto& p = moving();
  const auto& d = p.added.front();
  for (auto _ : state)
    benchmark::DoNotOptimize(tpgmm::reproduce(p.skill.model, d.frames, d.t).mean.data());
}
BENCHMARK(BM_MovingFramesReproduce_200)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
