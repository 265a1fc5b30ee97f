#pragma once
// The library's way into a ValidatedDemonstrations for lists it has validated member by member
// itself, with messages that name their own context (the file readers: the file and the entry;
// the incremental driver: the skill). Private to the library and its front ends in this
// repository; a user's code goes through ValidatedDemonstrations' validating constructor.

#include <utility>
#include <vector>

#include "tpgmm/demonstration.hpp"

namespace tpgmm::detail {

struct DemonstrationsTrust {
  /// `demos`, each member validated by the caller (validate_demonstration with the set's D and
  /// P): the checks across the set run here (validate_demonstration_set), no member's again.
  static ValidatedDemonstrations members_validated(std::vector<Demonstration> demos) {
    validate_demonstration_set(demos);
    return {std::move(demos), ValidatedDemonstrations::Checked{}};
  }
  /// A validated set changed in a way that keeps it valid (frame tracks that are constant in
  /// value written as constant frames: the same frames at every sample).
  static ValidatedDemonstrations still_valid(std::vector<Demonstration> demos) {
    return {std::move(demos), ValidatedDemonstrations::Checked{}};
  }
};

}  // namespace tpgmm::detail
