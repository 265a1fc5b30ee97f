#pragma once
// The paper's tasks (§5): seeded generators of demonstrations that look like what a person would
// show, with the frames of Appendix A (their builders, orientation_from_points, frame_from_points
// and the others, are in tpgmm/frame.hpp, which this header includes). Library tpgmm::experiments.
//
// The generators use std::mt19937_64 and their own conversion to doubles (53 high bits), so a
// seed gives the same demonstrations, bit for bit, on every platform.

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/frame.hpp"

namespace tpgmm {

/// Deterministic random numbers: std::mt19937_64 with a portable conversion to doubles.
class TaskRandom {
 public:
  explicit TaskRandom(std::uint64_t seed);
  double uniform();                      ///< [0, 1): the 53 high bits of one draw
  double uniform(double lo, double hi);  ///< [lo, hi)
  double sign();                         ///< -1 or +1
 private:
  std::mt19937_64 engine_;
};

/// A generated task: the demonstrations and which of them are learned, added, or distant.
struct TaskSet {
  std::string task;         ///< "sweeping", "grid" or "sleeve"
  std::string description;  ///< one paragraph: what the demonstrations are, units, frames
  std::uint64_t seed = 1;
  std::vector<Demonstration> demos;
  std::vector<std::string> learn;    ///< the existing model is fitted on these
  std::vector<std::string> add;      ///< added by the incremental techniques
  std::vector<std::string> distant;  ///< sleeve only: the distant task parameters (Fig. 15)

  /// The demonstrations with these names, in that order (InvalidInput if one is missing).
  std::vector<Demonstration> select(const std::vector<std::string>& names) const;
};

struct TaskOptions {
  std::uint64_t seed = 1;
  int samples = 200;  ///< T per demonstration (at least 20)
  void validate() const;
};

/// §5.1, Fig. 1: 2-D sweeping, start -> object -> dustpan, frames start / object / dustpan (A.1),
/// 10 demonstrations: demo01-06 learned, demo07-10 added.
TaskSet make_sweeping(const TaskOptions& options = {});
/// Fig. 5-6: start and dustpan fixed, the object on a 5 × 5 square; the inner 3 × 3 learned, the
/// outer 16 added.
TaskSet make_grid(const TaskOptions& options = {});
/// §5.2, Fig. 8-10, 15, A.2: dim 7 (position + quaternion), frames hand / elbow / shoulder;
/// 4 arm-front (learned), 4 arm-back (added), 3 with distant task parameters.
TaskSet make_sleeve(const TaskOptions& options = {});

/// "sweeping", "grid" or "sleeve" (InvalidInput otherwise).
TaskSet make_task(const std::string& name, const TaskOptions& options = {});
std::vector<std::string> task_names();

/// The demonstrations file of docs/FORMATS.md with two extra top-level keys that readers ignore:
/// "source" (the generator and seed) and "groups" {"learn", "add", "distant"} (names).
std::string task_to_json(const TaskSet& set);

}  // namespace tpgmm
