// Peak memory of one em() call at N = 1e6 (plain GMM in three variables, K = 4, one iteration and
// the returned model's log-likelihood): the data (X 24 MB + t 8 MB) plus what the EM allocates; the
// initial model is written by hand so that no initialisation adds its own buffers. Run:
//   /usr/bin/time -v build/bench/em_peak_memory   (docs/PERFORMANCE.md: "Maximum resident set
//   size")

#include <cmath>
#include <cstdio>
#include <random>

#include "tpgmm/fit.hpp"
int main() {
  const Eigen::Index N = 1000000;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  tpgmm::LocalData d;
  d.P = 1;
  d.D = 2;
  d.N = N;
  d.t = Eigen::VectorXd::LinSpaced(N, 0.0, 1.0);
  Eigen::MatrixXd X(N, 3);
  for (Eigen::Index n = 0; n < N; ++n) {
    const double c = static_cast<double>(n % 4);
    X(n, 0) = c + 0.3 * g(rng);
    X(n, 1) = 2.0 * std::sin(c) + 0.5 * g(rng);
    X(n, 2) = -c + 0.4 * g(rng) + 0.2 * X(n, 0);
  }
  d.X.push_back(std::move(X));
  tpgmm::Model m(4, 1, 2);
  for (int i = 0; i < 4; ++i) m.mu(0, i) = d.X[0].row(i).transpose();
  tpgmm::FitOptions o;
  o.K = 4;
  o.max_iter = 1;
  const auto r = tpgmm::em(d, m, o);
  std::printf("%g\n", r.report.loglik);
}
