// The parts of a state: parsing, unit-norm checks and the hemisphere of quaternion samples.

#include "tpgmm/space.hpp"

#include <cmath>
#include <cstdio>

#include "tpgmm/error.hpp"

namespace tpgmm {

bool Space::has_quaternion() const {
  for (const auto& p : parts)
    if (p.kind == PartKind::Quaternion) return true;
  return false;
}

Eigen::Index Space::ambient_dim() const {
  Eigen::Index D = 0;
  for (const auto& p : parts) D += p.dim;
  return D;
}

Eigen::Index Space::tangent_dim() const {
  Eigen::Index d = 0;
  for (const auto& p : parts) d += p.kind == PartKind::Quaternion ? 3 : p.dim;
  return d;
}

std::vector<std::string> Space::names() const {
  std::vector<std::string> out;
  for (const auto& p : parts)
    // append(), not "R" + to_string(): GCC 12 warns falsely (-Wrestrict) on the latter.
    out.push_back(p.kind == PartKind::Quaternion ? std::string("S3")
                                                 : std::string("R").append(std::to_string(p.dim)));
  return out;
}

Space Space::or_euclidean(Eigen::Index D) const {
  if (declared()) return *this;
  return Space{{SpacePart{PartKind::Euclidean, D}}};
}

Space parse_space(const std::vector<std::string>& names, const std::string& where) {
  if (names.empty()) throw InvalidInput(where + ": is empty (expected e.g. [\"R3\", \"S3\"])");
  Space s;
  for (std::size_t k = 0; k < names.size(); ++k) {
    const std::string& n = names[k];
    const std::string at = where + "[" + std::to_string(k + 1) + "] '" + n + "'";
    if (n == "S3") {
      s.parts.push_back({PartKind::Quaternion, 4});
      continue;
    }
    long dim = 0;
    bool digits = n.size() >= 2 && n.size() <= 5 && n[0] == 'R';
    for (std::size_t c = 1; digits && c < n.size(); ++c) {
      digits = n[c] >= '0' && n[c] <= '9';
      dim = 10 * dim + (n[c] - '0');
    }
    if (digits) {
      if (dim >= 1 && dim <= 1000) {
        s.parts.push_back({PartKind::Euclidean, dim});
        continue;
      }
    }
    throw InvalidInput(at + ": expected R<n> (1 <= n <= 1000) or S3 (a unit quaternion)");
  }
  return s;
}

void check_unit_quaternions(const Space& space, const Eigen::Ref<const Eigen::MatrixXd>& y,
                            const std::string& where) {
  Eigen::Index col = 0;
  for (const auto& p : space.parts) {
    if (p.kind == PartKind::Quaternion) {
      for (Eigen::Index k = 0; k < y.rows(); ++k) {
        const double norm = y.row(k).segment(col, 4).norm();
        if (!(std::abs(norm - 1.0) <= kUnitQuaternionTolerance)) {
          char buf[64];
          std::snprintf(buf, sizeof buf, "%.9g", norm);
          throw InvalidInput(where + ": sample " + std::to_string(k + 1) +
                             ": the quaternion in y[" + std::to_string(col + 1) + ".." +
                             std::to_string(col + 4) + "] has norm " + buf +
                             ", not 1 (tolerance 1e-6)");
        }
      }
    }
    col += p.dim;
  }
}

Eigen::Index make_quaternions_continuous(const Space& space, Eigen::Ref<Eigen::MatrixXd> y) {
  Eigen::Index flips = 0, col = 0;
  for (const auto& p : space.parts) {
    if (p.kind == PartKind::Quaternion) {
      for (Eigen::Index k = 1; k < y.rows(); ++k) {
        if (y.row(k).segment(col, 4).dot(y.row(k - 1).segment(col, 4)) < 0.0) {
          y.row(k).segment(col, 4) *= -1.0;
          ++flips;
        }
      }
    }
    col += p.dim;
  }
  return flips;
}

}  // namespace tpgmm
