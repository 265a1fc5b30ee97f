#pragma once
// A small seeded 2-D task for the tests and benchmarks of the incremental techniques: from a start
// point to an object, then on to a goal, with three frames (start and goal oriented along the
// motion, object identity). Each demonstration has its own time warp and lateral bulges, so they
// differ in shape and speed, not only by noise.

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"

namespace tpgmm::test {

inline Frame rotation_frame(const Eigen::Vector2d& p, const Eigen::Vector2d& direction) {
  const Eigen::Vector2d u = direction.normalized();
  Eigen::Matrix2d A;
  A << u.x(), -u.y(), u.y(), u.x();
  return {A, p};
}

inline Demonstration synthetic_demo(const std::string& name, const Eigen::Vector2d& start,
                                    const Eigen::Vector2d& object, const Eigen::Vector2d& goal,
                                    std::uint64_t seed, Eigen::Index T = 100) {
  std::mt19937_64 rng(seed);
  auto uni = [&rng](double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  };
  const double warp = uni(-0.08, 0.08), bulge1 = uni(0.05, 0.25), bulge2 = uni(-0.2, 0.05);
  Demonstration d;
  d.name = name;
  d.t = Eigen::VectorXd::LinSpaced(T, 0.01, 2.0);
  d.y.resize(T, 2);
  for (Eigen::Index k = 0; k < T; ++k) {
    const double tau = static_cast<double>(k) / static_cast<double>(T - 1);
    const double s = tau + warp * std::sin(std::numbers::pi * tau);  // speed varies per demo
    Eigen::Vector2d a, b;
    double u, bulge;
    if (s < 0.5) {
      a = start, b = object, u = s / 0.5, bulge = bulge1;
    } else {
      a = object, b = goal, u = (s - 0.5) / 0.5, bulge = bulge2;
    }
    const Eigen::Vector2d dir = b - a;
    const Eigen::Vector2d normal(-dir.y(), dir.x());
    // Smoothstep along the segment plus a sine bulge sideways: zero at both ends.
    const double along = u * u * (3.0 - 2.0 * u);
    d.y.row(k) = (a + along * dir + bulge * std::sin(std::numbers::pi * u) * normal).transpose();
  }
  d.frames = {FrameTrack(rotation_frame(start, object - start)),
              FrameTrack(Frame{Eigen::Matrix2d::Identity(), object}),
              FrameTrack(rotation_frame(goal, goal - object))};
  return d;
}

/// n demonstrations with start, object and goal drawn around the given centres (spread `spread`).
inline std::vector<Demonstration> synthetic_set(const std::string& prefix, int n,
                                                const Eigen::Vector2d& object_centre, double spread,
                                                std::uint64_t seed, Eigen::Index T = 100) {
  std::mt19937_64 rng(seed);
  auto uni = [&rng](double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  };
  std::vector<Demonstration> out;
  for (int m = 0; m < n; ++m) {
    const Eigen::Vector2d start(uni(-0.2, 0.2), uni(-0.2, 0.2));
    const Eigen::Vector2d object =
        object_centre + Eigen::Vector2d(uni(-spread, spread), uni(-spread, spread));
    const Eigen::Vector2d goal(2.0 + uni(-0.2, 0.2), uni(-0.2, 0.2));
    out.push_back(synthetic_demo(prefix + std::to_string(m + 1), start, object, goal, rng(), T));
  }
  return out;
}

}  // namespace tpgmm::test
