#pragma once
// A demonstration: T samples [t_n, y_n] with the task parameters under which it was shown.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tpgmm/frame.hpp"
#include "tpgmm/space.hpp"

namespace tpgmm {

struct Demonstration {
  std::string name;
  Eigen::VectorXd t;      ///< T, strictly increasing
  Eigen::MatrixXd y;      ///< T × D, one sample per row
  TaskParameters frames;  ///< P tracks, each constant or T samples
  /// How y is made of parts (the file's "space"); undeclared = Euclidean. The Euclidean
  /// treatment ignores it; --geometry riemannian reads it.
  Space space;

  Eigen::Index samples() const { return t.size(); }
  Eigen::Index dim() const { return y.cols(); }
  Eigen::Index frame_count() const { return static_cast<Eigen::Index>(frames.size()); }
};

/// The one check of a time axis t (T) (demonstrations, situations, a skill's remembered
/// demonstrations): at least one sample, every t finite, strictly increasing. Throws InvalidInput
/// "WHERE: has no samples", "WHERE: t[k] is not finite" or "WHERE: time not increasing at sample
/// k (t_{k-1} then t_k)", k 1-based.
void validate_time_axis(const Eigen::Ref<const Eigen::VectorXd>& t, const std::string& where);

/// Checks one demonstration against the expected spatial dimension D and frame count P:
/// at least one sample, t finite and strictly increasing, y (T × D) finite, frames valid; with a
/// declared space, its size is D and its quaternions have unit norm.
void validate_demonstration(const Demonstration& demo, Eigen::Index dim, Eigen::Index P);

/// Checks a set: not empty, every demonstration valid with the first one's D and P, every declared
/// space the same (undeclared ones go with it), names unique.
void validate_demonstrations(const std::vector<Demonstration>& demos);

/// The checks of validate_demonstrations across the set only (not empty, one D and P, one
/// declared space, names unique), for a caller that has validated each demonstration already (the
/// readers, which name the file and entry in their messages).
void validate_demonstration_set(const std::vector<Demonstration>& demos);

}  // namespace tpgmm
