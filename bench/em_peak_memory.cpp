// Peak memory of one em() call at N = 1e6 (plain GMM in three variables, K = 4, one iteration and
// the returned model's log-likelihood): the data (X 24 MB + t 8 MB) plus what the EM allocates; the
// initial model is written by hand so that no initialisation adds its own buffers. Run:
//   /usr/bin/time -v build/bench/em_peak_memory   (docs/PERFORMANCE.md: "Maximum resident set
//   size")

#include <cstdio>

#include "plain_gmm.hpp"
#include "tpgmm/fit.hpp"

int main() {
  const tpgmm::LocalData d = tpgmm::bench::plain_gmm(1000000);
  tpgmm::Model m(4, 1, 2);
  for (int i = 0; i < 4; ++i) m.mu(0, i) = d.X[0].row(i).transpose();
  tpgmm::FitOptions o;
  o.K = 4;
  o.max_iter = 1;
  const auto r = tpgmm::em(d, m, o);
  std::printf("%g\n", r.report.loglik);
}
