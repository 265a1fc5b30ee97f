#pragma once
// The library's exception for bad input: a message that says what was expected and what came.

#include <stdexcept>
#include <string>

namespace tpgmm {

/// Thrown for input that does not meet the documented contract (shapes, finiteness, ranges,
/// file formats). The CLI turns it into one line on stderr and exit code 2; Python into ValueError.
class InvalidInput : public std::invalid_argument {
 public:
  explicit InvalidInput(const std::string& message) : std::invalid_argument(message) {}
};

/// Thrown when a numerical procedure cannot continue (an empty cluster, a covariance that is no
/// longer positive definite). It is never silently replaced by NaN.
class NumericalError : public std::runtime_error {
 public:
  explicit NumericalError(const std::string& message) : std::runtime_error(message) {}
};

/// "A is 3×2, expected 2×2" style shape text.
std::string shape_text(long rows, long cols);

/// A number for messages, with enough digits (10 significant) to tell close values apart.
std::string number_text(double v);

}  // namespace tpgmm
