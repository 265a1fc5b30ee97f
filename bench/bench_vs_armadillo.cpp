// tpgmm's em() against Armadillo's gmm_full, side by side in one process (issue 13 item 6): the
// plain GMM of bench/plain_gmm.hpp (N = 1e6, three variables, K = 4), the same initial model
// (tpgmm's k-means initialisation, handed to Armadillo with set_params), the same number of EM
// iterations, 1 and 2 threads. Armadillo runs gmm_full::learn(X, K, eucl_dist, keep_existing,
// km_iter = 0, em_iter, var_floor, false): no seeding, no k-means, only its EM; eucl_dist because
// maha_dist adds a variance pass over the data that is not EM. tpgmm runs em() with min_iter =
// max_iter = iterations (exactly that many steps, no stop test) and final_loglik off, since
// gmm_full reports the log-likelihood of the model each step started from, as our trace does.
// reg = 0 for tpgmm and a variance floor of 1e-300 for Armadillo, so both compute the same model,
// and the program prints how far apart the two models are (a check that the work is the same).
//
// Timing: each case runs `rounds` times, the two libraries alternating (the order swapped every
// round, so a slow spell of the shared machine hits both), wall-clock medians. Per iteration =
// (call with 1 + m iterations - call with 1 iteration) / m: the set-up of a call cancels.
// Threads: tpgmm's FitOptions::threads; Armadillo's OpenMP loop over sample ranges
// (omp_set_num_threads; the bench is built with OpenMP when the compiler has it, else Armadillo
// has one thread only). The BLAS is the reference BLAS (Debian's default; gmm_full's EM does not
// call it per sample), pinned to one thread anyway through OPENBLAS_NUM_THREADS = 1.
//   build/bench/bench_vs_armadillo [rounds = 7] [m = 10]

#include <algorithm>
#include <armadillo>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>
#if defined(_OPENMP)
#include <omp.h>
#endif

#include "plain_gmm.hpp"
#include "tpgmm/fit.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Problem {
  tpgmm::LocalData data;
  tpgmm::Model init;
  arma::mat X;  // 3 × N, one sample per column (Armadillo's layout), the same numbers
  arma::mat means;
  arma::cube fcovs;
  arma::rowvec hefts;
};

Problem make_problem(Eigen::Index N, Eigen::Index K) {
  Problem p{tpgmm::bench::plain_gmm(N), tpgmm::Model(K, 1, 2), {}, {}, {}, {}};
  p.init = tpgmm::init_kmeans(p.data, K);
  const Eigen::MatrixXd& X = p.data.X[0];
  const auto var = static_cast<arma::uword>(X.cols());
  p.X.set_size(var, static_cast<arma::uword>(N));
  for (Eigen::Index n = 0; n < N; ++n)
    for (Eigen::Index c = 0; c < X.cols(); ++c)
      p.X(static_cast<arma::uword>(c), static_cast<arma::uword>(n)) = X(n, c);
  p.means.set_size(var, static_cast<arma::uword>(K));
  p.fcovs.set_size(var, var, static_cast<arma::uword>(K));
  p.hefts.set_size(static_cast<arma::uword>(K));
  for (Eigen::Index i = 0; i < K; ++i) {
    const auto g = static_cast<arma::uword>(i);
    p.hefts(g) = p.init.priors()[i];
    for (arma::uword a = 0; a < var; ++a) {
      p.means(a, g) = p.init.mu(0, i)[static_cast<Eigen::Index>(a)];
      for (arma::uword b = 0; b < var; ++b)
        p.fcovs(a, b, g) =
            p.init.sigma(0, i)(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b));
    }
  }
  return p;
}

void set_threads(int threads) {
#if defined(_OPENMP)
  omp_set_num_threads(threads);
#else
  (void)threads;
#endif
}

// One whole gmm_full::learn call of `iterations` EM steps from the initial model.
double arma_call(const Problem& p, int iterations, int threads, arma::gmm_full* out = nullptr) {
  set_threads(threads);
  arma::gmm_full g;
  g.set_params(p.means, p.fcovs, p.hefts);
  const auto t0 = Clock::now();
  const bool ok = g.learn(p.X, p.means.n_cols, arma::eucl_dist, arma::keep_existing, 0,
                          static_cast<arma::uword>(iterations), 1e-300, false);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!ok) {
    std::fprintf(stderr, "bench_vs_armadillo: gmm_full::learn failed\n");
    std::exit(1);
  }
  if (out) *out = g;
  return s;
}

// One whole tpgmm::em call of exactly `iterations` EM steps from the same model.
double tpgmm_call(const Problem& p, int iterations, int threads, tpgmm::Model* out = nullptr) {
  tpgmm::FitOptions o;
  o.K = p.init.components();
  o.reg = 0.0;
  o.min_iter = iterations;  // no stop test before max_iter: exactly `iterations` steps
  o.max_iter = iterations;
  o.threads = threads;
  o.final_loglik = false;
  const auto t0 = Clock::now();
  tpgmm::FitResult r = tpgmm::em(p.data, p.init, o);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (r.report.iterations != iterations) {
    std::fprintf(stderr, "bench_vs_armadillo: em made %d iterations, not %d\n", r.report.iterations,
                 iterations);
    std::exit(1);
  }
  if (out) *out = std::move(r.model);
  return s;
}

// Largest difference between the two models, relative to each quantity's largest magnitude.
double model_difference(const tpgmm::Model& m, const arma::gmm_full& g) {
  double worst = 0.0;
  auto rel = [&](double a, double b, double scale) {
    worst = std::max(worst, std::abs(a - b) / std::max(scale, 1e-300));
  };
  for (Eigen::Index i = 0; i < m.components(); ++i) {
    const auto gi = static_cast<arma::uword>(i);
    rel(m.priors()[i], g.hefts(gi), 1.0);
    const double ms = m.mu(0, i).cwiseAbs().maxCoeff(), ss = m.sigma(0, i).cwiseAbs().maxCoeff();
    for (Eigen::Index a = 0; a < m.mu(0, i).size(); ++a) {
      rel(m.mu(0, i)[a], g.means(static_cast<arma::uword>(a), gi), ms);
      for (Eigen::Index b = 0; b < m.mu(0, i).size(); ++b)
        rel(m.sigma(0, i)(a, b),
            g.fcovs(static_cast<arma::uword>(a), static_cast<arma::uword>(b), gi), ss);
    }
  }
  return worst;
}

}  // namespace

int main(int argc, char** argv) {
  setenv("OPENBLAS_NUM_THREADS", "1", 1);
  const int rounds = argc > 1 ? std::atoi(argv[1]) : 7;
  const int m = argc > 2 ? std::atoi(argv[2]) : 10;
  if (rounds < 1 || m < 1) {
    std::fprintf(stderr, "usage: bench_vs_armadillo [rounds >= 1] [m >= 1]\n");
    return 2;
  }
  const Eigen::Index N = 1000000, K = 4;
  const Problem p = make_problem(N, K);
#if defined(_OPENMP)
  const bool arma_threads = true;
#else
  const bool arma_threads = false;
#endif
  std::printf(
      "plain GMM, N = %ld, 3 variables, K = %ld; Armadillo %s (%s); %d rounds, "
      "per iteration from 1 and %d iterations\n",
      static_cast<long>(N), static_cast<long>(K), arma::arma_version::as_string().c_str(),
      arma_threads ? "OpenMP" : "no OpenMP: one thread only", rounds, 1 + m);

  // The same work: one and 1 + m steps from the same model give the same model in both.
  for (int it : {1, 1 + m}) {
    tpgmm::Model mt(K, 1, 2);
    arma::gmm_full ga;
    tpgmm_call(p, it, 1, &mt);
    arma_call(p, it, 1, &ga);
    std::printf("after %d iteration(s): models differ by %.2e (relative)\n", it,
                model_difference(mt, ga));
  }

  std::printf("\n| threads | measure | tpgmm (ms) | Armadillo (ms) | tpgmm / Armadillo |\n");
  std::printf("|---:|---|---:|---:|---:|\n");
  for (int threads : {1, 2}) {
    if (threads > 1 && !arma_threads) {
      std::printf("| %d | (Armadillo built without OpenMP: skipped) | | | |\n", threads);
      continue;
    }
    std::vector<double> t1, a1, tm, am, tper, aper;
    for (int r = 0; r < rounds; ++r) {
      double tt1, aa1, ttm, aam;
      if (r % 2 == 0) {
        tt1 = tpgmm_call(p, 1, threads);
        aa1 = arma_call(p, 1, threads);
        ttm = tpgmm_call(p, 1 + m, threads);
        aam = arma_call(p, 1 + m, threads);
      } else {
        aa1 = arma_call(p, 1, threads);
        tt1 = tpgmm_call(p, 1, threads);
        aam = arma_call(p, 1 + m, threads);
        ttm = tpgmm_call(p, 1 + m, threads);
      }
      t1.push_back(tt1);
      a1.push_back(aa1);
      tm.push_back(ttm);
      am.push_back(aam);
      tper.push_back((ttm - tt1) / m);
      aper.push_back((aam - aa1) / m);
    }
    auto row = [&](const char* what, const std::vector<double>& t, const std::vector<double>& a) {
      const double mt = median(t) * 1e3, ma = median(a) * 1e3;
      std::printf("| %d | %s | %.1f | %.1f | %.2f |\n", threads, what, mt, ma, mt / ma);
    };
    row("whole call, 1 iteration", t1, a1);
    row(("whole call, " + std::to_string(1 + m) + " iterations").c_str(), tm, am);
    row("one iteration (difference)", tper, aper);
  }
  return 0;
}
