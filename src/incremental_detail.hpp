#pragma once
// Internal checks of the model-addition objective, for the tests.

#include <cstdint>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm::detail {

/// Largest |exact - central difference| / max(1, |central difference|) over every entry of the
/// eq. 13 gradient with respect to the mixing matrix w, at a seeded random w in [0.05, 0.95].
double eq13_gradient_error(const Skill& skill, const std::vector<Demonstration>& new_demos,
                           std::uint64_t seed);

}  // namespace tpgmm::detail
