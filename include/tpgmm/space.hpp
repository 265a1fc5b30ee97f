#pragma once
// How a state y is made of parts: Euclidean blocks R^n and unit quaternions S^3 ([qx qy qz qw]).
// A demonstrations file may declare it ("space": ["R3", "S3"]); without it y is one Euclidean
// block, as the paper treats it.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace tpgmm {

enum class PartKind {
  Euclidean,   ///< R^n, n entries
  Quaternion,  ///< S^3: a unit quaternion [qx qy qz qw], 4 entries, 3 tangent directions
};

struct SpacePart {
  PartKind kind = PartKind::Euclidean;
  Eigen::Index dim = 0;  ///< entries of y it takes (n, or 4)
  bool operator==(const SpacePart&) const = default;
};

/// The parts of y in order. Empty = undeclared: all of y is Euclidean.
struct Space {
  std::vector<SpacePart> parts;

  bool declared() const { return !parts.empty(); }
  bool has_quaternion() const;
  /// D: entries of y (0 when undeclared).
  Eigen::Index ambient_dim() const;
  /// d: dimension of the tangent space (3 per quaternion part).
  Eigen::Index tangent_dim() const;
  /// "R3", "S3", ... as the file writes them.
  std::vector<std::string> names() const;
  /// The declared space, or R^D when undeclared.
  Space or_euclidean(Eigen::Index D) const;
  bool operator==(const Space&) const = default;
};

/// Parses the names of a "space" array: "R<n>" (1 <= n <= 1000) or "S3". Throws InvalidInput
/// naming the bad entry (`where` prefixes the message).
Space parse_space(const std::vector<std::string>& names, const std::string& where);

/// How far a declared quaternion's norm may be from 1: recorded data carry a few digits less than
/// double precision, so 1e-6 (a rotation error below 1e-4 degrees).
inline constexpr double kUnitQuaternionTolerance = 1e-6;

/// Checks that every quaternion part of every row of y (T × D) has norm 1 within
/// kUnitQuaternionTolerance; the message names `where`, the sample (from 1) and the norm.
void check_unit_quaternions(const Space& space, const Eigen::Ref<const Eigen::MatrixXd>& y,
                            const std::string& where);

/// q and -q are the same rotation. Picks one hemisphere per demonstration: the first sample keeps
/// its sign, every later sample takes the sign whose dot product with its predecessor is >= 0,
/// so the quaternions of a demonstration move continuously. Returns the number of flipped samples.
Eigen::Index make_quaternions_continuous(const Space& space, Eigen::Ref<Eigen::MatrixXd> y);

}  // namespace tpgmm
