#pragma once
// The benchmarks' plain GMM (P = 1, D = 2: three variables): four Gaussian clusters, N samples,
// seeded, shared by bench_core and em_peak_memory.

#include <Eigen/Core>
#include <cmath>
#include <random>

#include "tpgmm/local_data.hpp"

namespace tpgmm::bench {

inline LocalData plain_gmm(Eigen::Index N) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  LocalData d;
  d.P = 1;
  d.D = 2;
  d.N = N;
  d.t = Eigen::VectorXd::LinSpaced(N, 0.0, 1.0);
  Eigen::MatrixXd X(N, 3);  // one sample per row
  for (Eigen::Index n = 0; n < N; ++n) {
    const double c = static_cast<double>(n % 4);
    X(n, 0) = c + 0.3 * g(rng);
    X(n, 1) = 2.0 * std::sin(c) + 0.5 * g(rng);
    X(n, 2) = -c + 0.4 * g(rng) + 0.2 * X(n, 0);
  }
  d.X.push_back(std::move(X));
  return d;
}

}  // namespace tpgmm::bench
