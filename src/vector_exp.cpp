#include "vector_exp.hpp"

#include <bit>

namespace tpgmm::detail {

namespace {

// exp(x) for x <= 0 (Eigen's exp divides; in the EM it was half of the small fit's pass):
// Cody-Waite reduction x = k ln 2 + r, |r| <= ln 2 / 2, k by the 1.5·2^52 rounding trick (whose low
// bits then hold k as an integer), exp(r) by its Taylor series to r^13 (truncation < 2e-16
// relative), times 2^k built from its exponent bits. Within a few ulp of exp; below -708 the result
// is 0 (exp is < 4e-308 there). Written with the compiler's vector types, so every step, 2^k and
// the select included, runs on whole registers on any target (Eigen 3.4.0's pldexp for SSE2 was not
// used: it returned ~1 instead of 2^k for some lanes, 185 of 102600 arguments in [-800, 0]).
inline Vec2d exp_nonpositive(Vec2d x0) {
  constexpr double log2e = 1.4426950408889634, ln2_hi = 0.693147180369123816490,
                   ln2_lo = 1.90821492927058770002e-10, magic = 6755399441055744.0, lo = -708.0;
  const Vec2l in_range = x0 >= lo;  // all ones where exp is a normal number
  const Vec2d x = in_range ? x0 : Vec2d{lo, lo};
  const Vec2d km = x * log2e + magic;  // k + 1.5·2^52, k = round(x log2 e)
  const Vec2d k = km - magic;
  const Vec2d r = (x - k * ln2_hi) - k * ln2_lo;
  // exp(r) = 1 + q, q = sum_{i=1..13} r^i / i!, by Estrin's scheme: the same operation count
  // as Horner's but a dependency chain of 8 instead of 26 (Horner's chain was the loop's limit);
  // the 1 added last, so the rounding of the sum is that of 1 + q.
  constexpr double c2 = 1.0 / 2, c3 = 1.0 / 6, c4 = 1.0 / 24, c5 = 1.0 / 120, c6 = 1.0 / 720,
                   c7 = 1.0 / 5040, c8 = 1.0 / 40320, c9 = 1.0 / 362880, c10 = 1.0 / 3628800,
                   c11 = 1.0 / 39916800, c12 = 1.0 / 479001600, c13 = 1.0 / 6227020800;
  const Vec2d r2 = r * r, r4 = r2 * r2;
  const Vec2d a = (c2 + c3 * r) + r2 * (c4 + c5 * r);      // r^2..r^5, over r^2
  const Vec2d b = (c6 + c7 * r) + r2 * (c8 + c9 * r);      // r^6..r^9, over r^6
  const Vec2d d = (c10 + c11 * r) + r2 * (c12 + c13 * r);  // r^10..r^13, over r^10
  const Vec2d p = 1.0 + (r + r2 * (a + r4 * (b + r4 * d)));
  const Vec2l kbits = std::bit_cast<Vec2l>(km) - std::bit_cast<Vec2l>(Vec2d{magic, magic});
  const Vec2d two_pow_k = std::bit_cast<Vec2d>((kbits + 1023) << 52);  // k >= -1022: normal
  return std::bit_cast<Vec2d>(std::bit_cast<Vec2l>(p * two_pow_k) & in_range);
}

}  // namespace

void exp_shifted(double* v, const double* m, Eigen::Index B) {
  Eigen::Index n = 0;
  for (; n + 2 <= B; n += 2) {
    store2(v + n, exp_nonpositive(load2(v + n) - load2(m + n)));
  }
  if (n < B) v[n] = exp_nonpositive(Vec2d{v[n] - m[n], 0.0})[0];
}

}  // namespace tpgmm::detail
