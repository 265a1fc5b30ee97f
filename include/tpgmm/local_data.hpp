#pragma once
// The data tensor of the tensor EM: every sample seen from every frame, X_j = A_j^{-1} (xi - b_j).

#include <Eigen/Core>
#include <vector>

#include "tpgmm/demonstration.hpp"

namespace tpgmm {

/// Local coordinates of N stacked samples in each of P frames. X[j] is (1+D) × N, one sample per
/// column (time in row 0, never transformed), so the EM works on contiguous columns.
/// Built once per fit: the frame solves are not repeated per iteration.
struct LocalData {
  Eigen::Index P = 0, D = 0, N = 0;
  std::vector<Eigen::MatrixXd> X;  ///< P matrices, (1+D) × N
  Eigen::VectorXd t;               ///< N, the time of each stacked sample
};

/// Stacks the demonstrations in order and solves A_j x = y - b_j per sample (LU with partial
/// pivoting, factored once per constant frame). The demonstrations must be valid.
LocalData to_local(const std::vector<Demonstration>& demos);

}  // namespace tpgmm
