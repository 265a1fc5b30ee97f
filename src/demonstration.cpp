#include "tpgmm/demonstration.hpp"

#include <cmath>
#include <set>

#include "tpgmm/error.hpp"

namespace tpgmm {

void validate_time_axis(const Eigen::Ref<const Eigen::VectorXd>& t, const std::string& where) {
  const Eigen::Index T = t.size();
  if (T == 0) throw InvalidInput(where + ": has no samples");
  for (Eigen::Index k = 0; k < T; ++k) {
    if (!std::isfinite(t[k])) {
      throw InvalidInput(where + ": t[" + std::to_string(k + 1) + "] is not finite");
    }
    if (k > 0 && !(t[k] > t[k - 1])) {
      throw InvalidInput(where + ": time not increasing at sample " + std::to_string(k + 1) + " (" +
                         number_text(t[k - 1]) + " then " + number_text(t[k]) + ")");
    }
  }
}

void validate_demonstration(const Demonstration& demo, Eigen::Index dim, Eigen::Index P) {
  const std::string where = "demo '" + demo.name + "'";
  const Eigen::Index T = demo.t.size();
  if (T == 0) throw InvalidInput(where + ": has no samples");
  if (demo.y.rows() != T || demo.y.cols() != dim) {
    throw InvalidInput(where + ": y is " + shape_text(demo.y.rows(), demo.y.cols()) +
                       ", expected " + shape_text(T, dim) + " (T x dim)");
  }
  validate_time_axis(demo.t, where);
  for (Eigen::Index k = 0; k < T; ++k) {
    if (!demo.y.row(k).allFinite()) {
      throw InvalidInput(where + ": y[" + std::to_string(k + 1) + "] has a non-finite value");
    }
  }
  validate_task_parameters(demo.frames, dim, P, T, where);
  if (demo.space.declared()) {
    if (demo.space.ambient_dim() != dim) {
      throw InvalidInput(where + ": space has " + std::to_string(demo.space.ambient_dim()) +
                         " entries, y has " + std::to_string(dim) + " columns");
    }
    check_unit_quaternions(demo.space, demo.y, where);
  }
}

void validate_demonstration_set(const std::vector<Demonstration>& demos) {
  if (demos.empty()) throw InvalidInput("no demonstrations: the list is empty");
  const Eigen::Index dim = demos.front().dim();
  const Eigen::Index P = demos.front().frame_count();
  if (dim < 1) throw InvalidInput("demo '" + demos.front().name + "': dim must be at least 1");
  if (P < 1) throw InvalidInput("demo '" + demos.front().name + "': needs at least one frame");
  std::set<std::string> names;
  const Demonstration* declared = nullptr;
  for (const auto& d : demos) {
    if (d.dim() != dim) {
      throw InvalidInput("demo '" + d.name + "': y is " + shape_text(d.y.rows(), d.y.cols()) +
                         ", expected " + shape_text(d.y.rows(), dim) + " (T x dim)");
    }
    if (d.frame_count() != P) {
      throw InvalidInput("demo '" + d.name + "': has " + std::to_string(d.frame_count()) +
                         " frames, expected " + std::to_string(P));
    }
    // A demonstration without a declared space (e.g. a replay of the Euclidean generative
    // technique) goes with declared ones; two different declarations do not.
    if (d.space.declared() && declared != nullptr && d.space != declared->space) {
      throw InvalidInput("demo '" + d.name + "': space differs from demo '" + declared->name +
                         "'s");
    }
    if (d.space.declared() && declared == nullptr) declared = &d;
    if (!names.insert(d.name).second) {
      throw InvalidInput("demo '" + d.name + "': name used twice");
    }
  }
}

void validate_demonstrations(const std::vector<Demonstration>& demos) {
  validate_demonstration_set(demos);
  for (const auto& d : demos) validate_demonstration(d, demos.front().dim(), d.frame_count());
}

ValidatedDemonstrations::ValidatedDemonstrations(std::vector<Demonstration> demos)
    : demos_(std::move(demos)) {
  validate_demonstrations(demos_);
}

ValidatedDemonstrations ValidatedDemonstrations::joined(const ValidatedDemonstrations& a,
                                                        const ValidatedDemonstrations& b) {
  std::vector<Demonstration> all;
  all.reserve(a.size() + b.size());
  all.insert(all.end(), a.begin(), a.end());
  all.insert(all.end(), b.begin(), b.end());
  validate_demonstration_set(all);  // each member is valid already (a's and b's proof)
  return {std::move(all), Checked{}};
}

Eigen::Index ValidatedDemonstrations::samples() const {
  Eigen::Index n = 0;
  for (const auto& d : demos_) n += d.samples();
  return n;
}

void check_dimensions(const ValidatedDemonstrations& demos, Eigen::Index dim, Eigen::Index P) {
  // The set shares one D and P, so the first member answers for all; the messages are
  // validate_demonstration's, whose first failing checks these would be.
  const Demonstration& d = demos.front();
  if (d.dim() != dim) {
    throw InvalidInput("demo '" + d.name + "': y is " + shape_text(d.y.rows(), d.y.cols()) +
                       ", expected " + shape_text(d.samples(), dim) + " (T x dim)");
  }
  if (d.frame_count() != P) {
    throw InvalidInput("demo '" + d.name + "': has " + std::to_string(d.frame_count()) +
                       " frames, expected " + std::to_string(P));
  }
}
}  // namespace tpgmm
