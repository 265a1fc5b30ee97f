#pragma once
// Two doubles in one vector register (the compiler's vector types: SSE2 on x86-64, NEON on
// AArch64, plain pairs elsewhere), and the exp of the log-sum-exp passes built on them: the EM's
// responsibilities (eq. 15) and GMR's weights on time (eq. 4).

#include <Eigen/Core>
#include <cstdint>
#include <cstring>

namespace tpgmm::detail {

using Vec2d = double __attribute__((vector_size(16)));
using Vec2l = std::int64_t __attribute__((vector_size(16)));

inline Vec2d load2(const double* p) {
  Vec2d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store2(double* p, const Vec2d& v) { std::memcpy(p, &v, sizeof v); }

/// v[n] = exp(v[n] - m[n]) for n < B, where v[n] <= m[n] (each sample shifted by its largest
/// term): vectorised, within a few ulp of std::exp (measured worst 2.2e-16 relative), exactly 1
/// at 0 and 0 where v[n] - m[n] < -708.
void exp_shifted(double* v, const double* m, Eigen::Index B);

}  // namespace tpgmm::detail
