#pragma once
// The data tensor of the tensor EM: every sample seen from every frame, X_j = A_j^{-1} (xi - b_j).

#include <Eigen/Core>
#include <vector>

#include "tpgmm/demonstration.hpp"

namespace tpgmm {

/// Local coordinates of N stacked samples in each of P frames. X[j] is N × (1+D), one sample per
/// row (time in column 0, never transformed); each variable is a contiguous column, which is what
/// the EM's vectorised passes over the samples want.
/// Built once per fit: the frame solves are not repeated per iteration.
struct LocalData {
  Eigen::Index P = 0, D = 0, N = 0;
  std::vector<Eigen::MatrixXd> X;  ///< P matrices, N × (1+D)
  Eigen::VectorXd t;               ///< N, the time of each stacked sample
};

/// Stacks the demonstrations in order and solves A_j x = y - b_j per sample (LU with partial
/// pivoting, factored once per constant frame). The demonstrations must be valid.
LocalData to_local(const std::vector<Demonstration>& demos);

}  // namespace tpgmm
