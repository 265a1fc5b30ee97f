#include "tpgmm/fit.hpp"

#include <cmath>

#include "tpgmm/error.hpp"

namespace tpgmm {

void FitOptions::validate() const {
  if (K < 1) throw InvalidInput("option K must be at least 1 (got " + std::to_string(K) + ")");
  if (!std::isfinite(reg) || reg < 0.0) {
    throw InvalidInput("option reg must be finite and >= 0 (got " + std::to_string(reg) + ")");
  }
  if (min_iter < 0) throw InvalidInput("option min_iter must be >= 0");
  if (max_iter < 1) {
    throw InvalidInput("option max_iter must be at least 1 (got " + std::to_string(max_iter) + ")");
  }
  if (!std::isfinite(tol) || tol < 0.0) throw InvalidInput("option tol must be finite and >= 0");
  if (!std::isfinite(init.reg) || init.reg < 0.0) {
    throw InvalidInput("option init.reg must be finite and >= 0");
  }
  if (threads < 1) {
    throw InvalidInput("option threads must be at least 1 (got " + std::to_string(threads) + ")");
  }
  if (init.kmeans_max_iter < 1) throw InvalidInput("option kmeans_max_iter must be at least 1");
}

namespace {

// The EM on a set validated by the caller (the public fit below, or ValidatedDemonstrations).
FitResult fit_validated(const std::vector<Demonstration>& demos, const FitOptions& options) {
  const LocalData data = to_local(demos);
  if (options.K > data.N) {
    throw InvalidInput("K = " + std::to_string(options.K) +
                       " is larger than the number of samples (" + std::to_string(data.N) + ")");
  }
  const Model initial = initialise(data, options.K, options.init);
  FitResult result = em(data, initial, options);
  result.model.validate("fit result");  // never hand back a NaN or non-SPD model
  return result;
}

}  // namespace

FitResult fit(const std::vector<Demonstration>& demos, const FitOptions& options) {
  options.validate();
  validate_demonstrations(demos);
  return fit_validated(demos, options);
}

FitResult fit(const ValidatedDemonstrations& demos, const FitOptions& options) {
  options.validate();
  return fit_validated(demos, options);
}

}  // namespace tpgmm
