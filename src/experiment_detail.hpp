#pragma once
// What the two experiment runners (experiment.cpp, experiment_chained.cpp) share: their clock and
// the number format of their tables. Private to the library.

#include <chrono>
#include <string>

namespace tpgmm::detail {

using Clock = std::chrono::steady_clock;

/// Seconds since t0 (the incremental driver's, src/incremental/driver.cpp).
double seconds_since(Clock::time_point t0);

/// `v` with `digits` significant digits, "n/a" if not finite (the tables' numbers).
std::string fmt(double v, int digits = 4);

}  // namespace tpgmm::detail
