#include "tpgmm/frame.hpp"

#include <Eigen/LU>

#include "tpgmm/error.hpp"

namespace tpgmm {

bool Frame::operator==(const Frame& other) const {
  return A.rows() == other.A.rows() && A.cols() == other.A.cols() && b.size() == other.b.size() &&
         A == other.A && b == other.b;
}

namespace {

void validate_frame(const Frame& f, Eigen::Index dim, const std::string& where) {
  if (f.A.rows() != dim || f.A.cols() != dim) {
    throw InvalidInput(where + ": A is " + shape_text(f.A.rows(), f.A.cols()) + ", expected " +
                       shape_text(dim, dim));
  }
  if (f.b.size() != dim) {
    throw InvalidInput(where + ": b has " + std::to_string(f.b.size()) + " entries, expected " +
                       std::to_string(dim));
  }
  if (!f.A.allFinite()) throw InvalidInput(where + ": A has a non-finite entry");
  if (!f.b.allFinite()) throw InvalidInput(where + ": b has a non-finite entry");
  // A singular A would make the local data X = A^{-1}(xi - b) meaningless.
  const double scale = f.A.cwiseAbs().maxCoeff();
  if (scale == 0.0) throw InvalidInput(where + ": A is singular (all zeros)");
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(f.A / scale);
  const double rcond = lu.rcond();
  if (!(rcond > 0.0)) {  // exactly singular: Eigen's estimate is then 0 or NaN
    throw InvalidInput(where +
                       ": A is singular (it has no inverse: its rows are linearly dependent)");
  }
  if (!(rcond > 1e-12)) {
    throw InvalidInput(where +
                       ": A is singular to working precision (reciprocal condition number " +
                       number_text(rcond) + ", below 1e-12)");
  }
}

}  // namespace

void validate_task_parameters(const TaskParameters& frames, Eigen::Index dim, Eigen::Index P,
                              Eigen::Index T, const std::string& where) {
  if (static_cast<Eigen::Index>(frames.size()) != P) {
    throw InvalidInput(where + ": has " + std::to_string(frames.size()) + " frames, expected " +
                       std::to_string(P));
  }
  for (std::size_t j = 0; j < frames.size(); ++j) {
    const auto& track = frames[j];
    const std::string fw = where + " frame " + std::to_string(j + 1);
    const auto n = static_cast<Eigen::Index>(track.samples.size());
    if (n != 1 && n != T) {
      throw InvalidInput(fw + ": has " + std::to_string(n) + " samples, expected 1 (constant) or " +
                         std::to_string(T) + " (one per time sample)");
    }
    for (Eigen::Index k = 0; k < n; ++k) {
      const Frame& f = track.samples[static_cast<std::size_t>(k)];
      // A sample equal to the one before (a frame written per sample) passed its checks already.
      if (k > 0 && f == track.samples[static_cast<std::size_t>(k - 1)]) continue;
      validate_frame(f, dim, n == 1 ? fw : fw + " sample " + std::to_string(k + 1));
    }
  }
}

}  // namespace tpgmm
