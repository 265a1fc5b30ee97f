// Speed of the core: fit and reproduction on pbdlib-tpgmr01 (the data the C++ PbDlib was measured
// on), one EM iteration at N = 1e5, K = 10, P = 3, D = 3, and a plain GMM (one identity frame)
// at N = 1e6, three variables, K = 4: one em() call of one iteration, with 1 and 2 threads. Run:
//   build/bench/bench_core --benchmark_repetitions=10 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <random>

#include "plain_gmm.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"

namespace {

std::vector<tpgmm::Demonstration> tpgmr01() {
  auto demos = tpgmm::read_demonstrations(std::string(TPGMM_DATA) + "/pbdlib-tpgmr01/demos.json");
  for (auto& d : demos) d.t = d.t * 0.1;  // demo_TPGMR01's time scale
  return demos;
}

tpgmm::FitOptions options_k3() {
  tpgmm::FitOptions o;
  o.K = 3;
  o.reg = 1e-4;
  return o;
}

// The whole fit: frame solves, time-based init, EM to the reference's stop rule, final loglik.
void BM_Fit_tpgmr01_K3(benchmark::State& state) {
  const auto demos = tpgmr01();
  const auto o = options_k3();
  int iterations = 0;
  for (auto _ : state) {
    auto r = tpgmm::fit(demos, o);
    iterations = r.report.iterations;
    benchmark::DoNotOptimize(r.model.priors().data());
  }
  state.counters["em_iterations"] = iterations;
}
BENCHMARK(BM_Fit_tpgmr01_K3)->Unit(benchmark::kMicrosecond);

// 200-step reproduction for demo01's frames: products (eq. 2) once, GMR mean + covariance.
void BM_Reproduce_200(benchmark::State& state) {
  const auto demos = tpgmr01();
  const auto model = tpgmm::fit(demos, options_k3()).model;
  tpgmm::ReproduceOptions ro;
  ro.covariance = state.range(0) != 0;
  for (auto _ : state) {
    auto tr = tpgmm::reproduce(model, demos[0].frames, demos[0].t, ro);
    benchmark::DoNotOptimize(tr.mean.data());
  }
}
BENCHMARK(BM_Reproduce_200)->Arg(1)->Arg(0)->ArgName("covariance")->Unit(benchmark::kMicrosecond);

// The control-loop path: one GMR step from a Reproducer whose products are already computed.
void BM_ReproducerStep(benchmark::State& state) {
  const auto demos = tpgmr01();
  const auto model = tpgmm::fit(demos, options_k3()).model;
  tpgmm::Reproducer r(model);
  std::vector<tpgmm::Frame> frames;
  for (const auto& f : demos[0].frames) frames.push_back(f.samples[0]);
  r.set_frames(frames);
  Eigen::VectorXd mean(2);
  Eigen::MatrixXd sigma(2, 2);
  double t = 0.0;
  for (auto _ : state) {
    r.at(t, mean, &sigma);
    t += 1e-4;
    if (t > 0.2) t = 0.0;
    benchmark::DoNotOptimize(mean.data());
  }
}
BENCHMARK(BM_ReproducerStep)->Unit(benchmark::kNanosecond);

// FitOptions::threads / final_loglik where the library has them (the same file builds against
// the library before they existed, for before/after runs side by side).
template <class O>
void set_threads(O& o, int threads) {
  if constexpr (requires { o.threads = threads; }) o.threads = threads;
}
template <class O>
void set_final_loglik(O& o, bool on) {
  if constexpr (requires { o.final_loglik = on; }) o.final_loglik = on;
}

// One E+M step at N = 1e5 samples, K = 10, P = 3 frames, D = 3.
void BM_EmIteration_N1e5_K10_P3_D3(benchmark::State& state) {
  const Eigen::Index N = 100000, K = 10, P = 3, D = 3;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  tpgmm::LocalData data;
  data.P = P;
  data.D = D;
  data.N = N;
  data.t = Eigen::VectorXd::LinSpaced(N, 0.0, 1.0);
  for (Eigen::Index j = 0; j < P; ++j) {
    Eigen::MatrixXd X(N, D + 1);  // one sample per row, time first
    X.col(0) = data.t;
    for (Eigen::Index n = 0; n < N; ++n)
      for (Eigen::Index d = 1; d <= D; ++d)
        X(n, d) = std::sin(6.0 * data.t[n] + static_cast<double>(d + j)) + 0.1 * g(rng);
    data.X.push_back(std::move(X));
  }
  const tpgmm::Model init = tpgmm::init_time_based(data, K);
  tpgmm::FitOptions o;
  o.K = K;
  o.max_iter = 1;
  // final_loglik = 1: the call as before (the iteration + the returned model's log-likelihood);
  // 0: the iteration only (a library without the option always computes it).
  set_final_loglik(o, state.range(0) != 0);
  for (auto _ : state) {
    auto r = tpgmm::em(data, init, o);
    benchmark::DoNotOptimize(r.model.priors().data());
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(N), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_EmIteration_N1e5_K10_P3_D3)
    ->Arg(1)
    ->Arg(0)
    ->ArgName("final_loglik")
    ->Unit(benchmark::kMillisecond);

// The plain GMM at N = 1e6, made once.
const tpgmm::LocalData& plain_gmm_1e6() {
  static const tpgmm::LocalData data = tpgmm::bench::plain_gmm(1000000);
  return data;
}

// One whole em() call making one iteration (as Armadillo's gmm_full with one iteration), the
// returned model's log-likelihood not asked for; range(0) = threads.
void BM_PlainGmm_EmCall_N1e6_K4(benchmark::State& state) {
  const auto& data = plain_gmm_1e6();
  const tpgmm::Model init = tpgmm::init_kmeans(data, 4);
  tpgmm::FitOptions o;
  o.K = 4;
  o.max_iter = 1;
  set_threads(o, static_cast<int>(state.range(0)));
  set_final_loglik(o, false);
  for (auto _ : state) {
    auto r = tpgmm::em(data, init, o);
    benchmark::DoNotOptimize(r.model.priors().data());
  }
}
BENCHMARK(BM_PlainGmm_EmCall_N1e6_K4)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
