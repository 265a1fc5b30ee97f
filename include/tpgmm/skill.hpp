#pragma once
// A skill: the model, what was remembered instead of the trajectories, and its history.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/model.hpp"

namespace tpgmm {

/// What the incremental techniques keep of an earlier demonstration instead of its trajectory
/// (paper §4.1-4.2): its name, time samples and task parameters.
struct RememberedDemo {
  std::string name;
  Eigen::VectorXd t;      ///< T
  TaskParameters frames;  ///< P tracks
  bool operator==(const RememberedDemo& other) const;
};

/// Sufficient statistics of a run of consecutive samples of one demonstration (skill format
/// version 2): their count and, in every frame, their local mean and covariance (about the mean,
/// normalised by the count). What the "stats" technique re-weights under the current model
/// instead of the old trajectories; kStatPieces per demonstration, equal runs of samples.
struct StatPiece {
  std::string demo;                   ///< the demonstration's name
  double count = 0.0;                 ///< samples summarised
  std::vector<Eigen::VectorXd> mean;  ///< P vectors of 1+D (time first)
  std::vector<Eigen::MatrixXd> cov;   ///< P matrices (1+D) × (1+D)
  bool operator==(const StatPiece& other) const;
};
inline constexpr int kStatPieces = 20;
/// The runs [first, last) of a demonstration's N samples that become its pieces: kStatPieces equal
/// runs, fewer (of at least 2 samples) when N < 2 kStatPieces; both geometries' summaries use them.
std::vector<std::pair<Eigen::Index, Eigen::Index>> stat_runs(Eigen::Index N);

/// The statistics pieces of one demonstration (kStatPieces runs, fewer if it has fewer samples).
std::vector<StatPiece> summarise(const Demonstration& demo);

struct Memory {
  Eigen::Index sample_count = 0;  ///< N, the samples the model was estimated from (§4.3, eq. 14)
  std::vector<RememberedDemo> demos;
  /// Per-demonstration statistics (format version 2; empty in a version-1 skill).
  std::vector<StatPiece> stats;
  bool operator==(const Memory& other) const;
};

using OptionValue = std::variant<bool, std::int64_t, double, std::string>;

/// One operation in the life of a skill ("fit", "add"), with the demonstrations it used and the
/// options it ran with.
struct HistoryEntry {
  std::string op;
  std::vector<std::string> demos;
  std::vector<std::pair<std::string, OptionValue>> options;
  bool operator==(const HistoryEntry& other) const;
};

/// The geometry of a model's states: the paper's Euclidean TP-GMM (Model) or the Riemannian one
/// with unit-quaternion parts (ManifoldModel, riemannian.hpp).
enum class Geometry { Euclidean, Riemannian };
const char* to_string(Geometry g);
/// "euclidean" or "riemannian"; anything else is InvalidInput.
Geometry parse_geometry(const std::string& name);

class ManifoldModel;  // riemannian.hpp

/// The geometry of a model type, for code written once over both.
template <class M>
inline constexpr Geometry geometry_of = Geometry::Euclidean;
template <>
inline constexpr Geometry geometry_of<ManifoldModel> = Geometry::Riemannian;

/// A skill over either geometry: the model, the report of the estimation that produced it, what
/// was remembered instead of the trajectories, and its history. One template rather than one type
/// holding either model (docs/ALGORITHMS.md, "One skill over both geometries"): the fields and the
/// code around them (driver, memory, history) are the same, the model's type decides at compile
/// time which estimation and reproduction run, and a front end that reads a file of unknown
/// geometry holds an AnySkill (io.hpp) and dispatches once at its boundary.
template <class M>
struct BasicSkill {
  M model;
  FitReport fit;  ///< the report of the last estimation that produced the model
  Memory memory;
  std::vector<HistoryEntry> history;
};
using Skill = BasicSkill<Model>;
/// Skill format version 3, "geometry": "riemannian" (riemannian.hpp).
using RiemannianSkill = BasicSkill<ManifoldModel>;

/// The memory of a set of demonstrations: names, times, frames, and the sample count.
Memory remember(const std::vector<Demonstration>& demos);

/// Fits demonstrations and returns the skill with its memory and a "fit" history entry.
Skill fit_skill(const std::vector<Demonstration>& demos, const FitOptions& options);
/// The same on a set validated already (fit's overload: not checked again).
Skill fit_skill(const ValidatedDemonstrations& demos, const FitOptions& options);

/// The options of a fit, as recorded in history.
std::vector<std::pair<std::string, OptionValue>> describe(const FitOptions& options);

/// Checks the model and that the memory is consistent with it (D, P, positive sample count).
void validate_skill(const Skill& skill, const std::string& where);

}  // namespace tpgmm
