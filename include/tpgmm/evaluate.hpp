#pragma once
// The error of the paper's eq. 17.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/model.hpp"

namespace tpgmm {

/// Eq. 17: e = (1/T) sum_k ||y(k) - xi_d(k)||. The paper calls it RMS; it is the mean Euclidean
/// distance between the reproduction and the demonstration. Both T × D.
double mean_euclidean_error(const Eigen::Ref<const Eigen::MatrixXd>& reproduced,
                            const Eigen::Ref<const Eigen::MatrixXd>& demonstrated);

struct DemoError {
  std::string name;
  double error = 0.0;  ///< eq. 17 for the reproduction with this demonstration's frames and times
};

/// Reproduces every demonstration with its own frames and time samples (moving average `smooth`)
/// and measures eq. 17 against it. The demonstrations must match the model's D and P.
std::vector<DemoError> evaluate(const Model& model, const std::vector<Demonstration>& demos,
                                int smooth = 1);
/// The same for a set validated already: only its D and P are checked against the model's.
std::vector<DemoError> evaluate(const Model& model, const ValidatedDemonstrations& demos,
                                int smooth = 1);

/// Mean of the errors (0 for an empty list).
double mean_error(const std::vector<DemoError>& errors);

}  // namespace tpgmm
