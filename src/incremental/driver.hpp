#pragma once
// The shared driver of the incremental techniques (src/incremental/*.cpp): what every technique
// does around its own estimation. Private to the library.

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "tpgmm/incremental.hpp"
#include "tpgmm/local_data.hpp"
#include "tpgmm/techniques.hpp"

namespace tpgmm::detail {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0);

/// The options of the technique's EM: `base` with the skill's K and `reg` (default the skill's).
template <class M>
FitOptions em_options(const BasicSkill<M>& skill, const FitOptions& base,
                      const std::optional<double>& reg);

Eigen::Index total_samples(const std::vector<Demonstration>& demos);

/// The existing model's reproduction of each remembered demonstration, with its own frames and
/// times, as a demonstration (§4.1 step 1; the targets of eq. 13), smoothed by `smooth`. On the
/// manifold the replays are GMR means on it and declare the model's space.
template <class M>
std::vector<Demonstration> replay(const BasicSkill<M>& skill, int smooth);

/// What a technique's own estimation produced; the driver does the rest.
template <class M>
struct Outcome {
  M model;
  FitReport fit;                                             ///< becomes the new skill's fit report
  Eigen::Index sample_count = 0;                             ///< the new memory.sample_count
  std::vector<std::pair<std::string, OptionValue>> options;  ///< the history entry's
  AddReport report;  ///< the technique's own fields (em, eq13, summary, message)
};

/// The driver, one for both geometries: checks the skill and the new demonstrations (names, dim,
/// frames, on the manifold the space, and what the technique needs from memory; a plain list is
/// validated here, each member once, a ValidatedDemonstrations only against the skill), runs
/// `estimate` on them as a ValidatedDemonstrations (so its fits and eq. 13 / eq. 17 trust them)
/// with every frame track that is written per sample but constant in value made one constant frame
/// (so the technique takes the constant path: the same numbers, without per-sample products), times
/// the whole addition, and extends the skill's memory (the new demonstrations' names, times and
/// frames; statistics pieces in the model's geometry) and history ("add" with the technique's
/// options; on the manifold led by "geometry"). `method` is the registry name ("generative"),
/// `label` the words used in messages ("model addition").
template <class M>
BasicAddResult<M> drive(const BasicSkill<M>& skill, const NewDemonstrations& new_demos,
                        const std::string& method, const std::string& label, MemoryNeed needs,
                        const std::function<void()>& validate_options,
                        const std::function<Outcome<M>(const BasicSkill<M>&,
                                                       const ValidatedDemonstrations&)>& estimate);

/// The history entry of an operation of a skill of geometry `g` (riemannian ones lead with
/// "geometry": "riemannian").
HistoryEntry history_entry(Geometry g, const std::string& op,
                           const std::vector<Demonstration>& demos,
                           std::vector<std::pair<std::string, OptionValue>> options);

/// Options of the registry (AddSettings) read into a technique's typed options.
bool option_bool(const AddSettings& s, const std::string& name, bool fallback);
std::int64_t option_int(const AddSettings& s, const std::string& name, std::int64_t fallback);
double option_double(const AddSettings& s, const std::string& name, double fallback);
std::string option_string(const AddSettings& s, const std::string& name,
                          const std::string& fallback);

/// EM on expected sufficient statistics (stats.cpp): rows of `data` are units with weights
/// (samples or groups of samples) and, per frame j, covariances Sflat[j] (N × (1+D)^2, one
/// flattened matrix per row; zero rows for plain samples). E-step with the trace terms when
/// `expected`, M-step with the weighted scatter plus the weighted covariances, + reg·I; from
/// `model`, which it updates; the stopping rule of the EM on the bound's weighted mean.
FitReport expected_em(const LocalData& data, const std::vector<double>& weight,
                      const std::vector<Eigen::MatrixXd>& Sflat, const FitOptions& fo,
                      bool expected, Model& model);

/// The registry entries, one per technique file.
Technique generative_technique();
Technique model_addition_technique();
Technique direct_update_technique();
Technique stats_technique();

}  // namespace tpgmm::detail
