#pragma once
// Internal checks of the model-addition objective, for the tests.

#include <cstdint>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm::detail {

/// Largest |exact - central difference| / max(1, |central difference|) over every entry of the
/// eq. 13 gradient with respect to the mixing matrix w, at a seeded random w in [0.05, 0.95].
double eq13_gradient_error(const Skill& skill, const std::vector<Demonstration>& new_demos,
                           std::uint64_t seed);

/// The same on a riemannian skill: ManifoldEq13Gradient against central differences of its value
/// (which is checked to be ManifoldEq13Targets', the value the optimisers see, to 1e-12).
double eq13_gradient_error(const RiemannianSkill& skill,
                           const std::vector<Demonstration>& new_demos, std::uint64_t seed);

/// Model addition's end point, for the tests' stationarity check: the run of
/// add_by_model_addition (the same driver and steps, so `result` is bit for bit its result; grow is
/// not supported) with the mixing matrix w it ended at ((K1+K2) × K, column-major), eq. 13 there
/// and eq. 13's exact gradient with respect to w there.
struct Eq13EndPoint {
  AddResult result;
  std::vector<double> w, gradient;
  double objective = 0.0;
};
Eq13EndPoint model_addition_end_point(const Skill& skill,
                                      const std::vector<Demonstration>& new_demos,
                                      const ModelAdditionOptions& options = {});

}  // namespace tpgmm::detail
