#pragma once
// A demonstration: T samples [t_n, y_n] with the task parameters under which it was shown.

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <utility>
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

namespace detail {
struct DemonstrationsTrust;  // the library's readers and driver (src/demonstration_trust.hpp)
}

/// A set of demonstrations that has passed validate_demonstrations, carried as a value so that
/// the code inside trusts it instead of checking it again: validate once, at the boundary. It is
/// never empty; every member has at least one sample, t finite and strictly increasing, y
/// (T × D) finite, valid frames; all share D and P, declare at most one space (with unit
/// quaternions), and have unique names. It is immutable (const access only), so the proof cannot
/// go stale. The public functions that take a raw std::vector<Demonstration> (fit, fit_skill,
/// select_components, evaluate, the incremental techniques, ...) validate it once with the
/// messages they always gave and go on with this; overloads that take it skip the checks.
/// Inside the library a list whose members the caller validated one by one (the file readers,
/// which name file and entry in their messages; the incremental driver, which names the skill)
/// becomes one through detail::DemonstrationsTrust, after the checks across the set only.
class ValidatedDemonstrations {
 public:
  /// Validates `demos` (validate_demonstrations: the same checks, the same messages).
  explicit ValidatedDemonstrations(std::vector<Demonstration> demos);

  /// `a` then `b`, two validated sets: only the checks across the set run (one D and P, one
  /// declared space, names unique); no member is checked again.
  static ValidatedDemonstrations joined(const ValidatedDemonstrations& a,
                                        const ValidatedDemonstrations& b);

  const std::vector<Demonstration>& list() const noexcept { return demos_; }
  /// Read as the plain list by the code that only reads demonstrations (to_local, remember, ...).
  operator const std::vector<Demonstration>&() const noexcept { return demos_; }  // NOLINT
  std::size_t size() const noexcept { return demos_.size(); }
  bool empty() const noexcept { return demos_.empty(); }  ///< false, but generic code asks
  std::vector<Demonstration>::const_iterator begin() const noexcept { return demos_.begin(); }
  std::vector<Demonstration>::const_iterator end() const noexcept { return demos_.end(); }
  const Demonstration& front() const { return demos_.front(); }
  const Demonstration& operator[](std::size_t m) const { return demos_[m]; }
  Eigen::Index dim() const { return demos_.front().dim(); }                  ///< D
  Eigen::Index frame_count() const { return demos_.front().frame_count(); }  ///< P
  Eigen::Index samples() const;  ///< N, the samples of all members

 private:
  struct Checked {};
  ValidatedDemonstrations(std::vector<Demonstration> demos, Checked) : demos_(std::move(demos)) {}
  friend struct detail::DemonstrationsTrust;
  std::vector<Demonstration> demos_;
};

/// A validated set against a model's (or skill's) spatial dimension D and frame count P: the
/// messages validate_demonstration gives for the two ("demo 'NAME': y is T×D', expected T×D
/// (T x dim)", "demo 'NAME': has P' frames, expected P"); nothing else is checked again.
void check_dimensions(const ValidatedDemonstrations& demos, Eigen::Index dim, Eigen::Index P);

}  // namespace tpgmm
