#pragma once
// The incremental techniques as a family: a registry that the tool (`tpgmm add --method`,
// `--list-methods`), the experiments, the studio and the Python package iterate instead of naming
// techniques. Each technique is one file in src/incremental/ behind one shared driver written
// once over both geometries (checks of the skill against the new demonstrations, replay of
// remembered task parameters, timing, memory and history update); each declares the geometries it
// supports by the runs it provides. Adding one is that file, its declaration in driver.hpp and one
// line in the registry (src/incremental/driver.cpp).

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "tpgmm/incremental.hpp"

namespace tpgmm {

/// What a technique needs from the skill's memory.
enum class MemoryNeed {
  SampleCount,  ///< memory.sample_count only (direct update)
  Demos,        ///< also the remembered task parameters and time samples (memory.demos)
  Stats,        ///< the per-demonstration sufficient statistics (memory.stats, format version 2)
};
const char* to_string(MemoryNeed need);

/// One option of a technique: `name` is Python's keyword and the history's key, `flag` the tool's
/// long option (without "--"), the default's type is the option's type. Numbers are checked to
/// lie in [min, max]; a string option with `choices` must be one of them. `riemannian_default`,
/// when set, is the default on a riemannian skill where it differs from `default_value` (model
/// addition's optimizer and tolerance): the tool's help, Python and the studio read it here.
struct TechniqueOption {
  std::string name;
  std::string flag;
  std::string help;
  OptionValue default_value;
  double min = -1e300, max = 1e300;
  std::vector<std::string> choices;
  std::optional<OptionValue> riemannian_default;

  /// The value used on a skill of geometry `g` when the option is not given.
  const OptionValue& default_for(Geometry g) const {
    return g == Geometry::Riemannian && riemannian_default ? *riemannian_default : default_value;
  }
};

/// What every technique takes: the EM options and regularisation they share, a progress hook
/// (long optimisations call it; when it throws, the addition stops and the exception propagates:
/// cancellation), and named options. A technique reads its own options and ignores the others,
/// so one settings serves every technique (the experiments run all of them with one).
struct AddSettings {
  std::optional<double> reg;  ///< default: the skill's
  FitOptions em;              ///< init and stopping rule of the technique's EM (K is the skill's)
  AdditionProgress progress;
  std::vector<std::pair<std::string, OptionValue>> options;

  /// The option's value, or nullptr if not given.
  const OptionValue* find(const std::string& name) const;
  /// Sets (or replaces) an option.
  AddSettings& set(const std::string& name, OptionValue value);
};

struct Technique {
  std::string name;     ///< e.g. "addition": `tpgmm add --method NAME`, report.method, history
  std::string section;  ///< where it comes from: "§4.2", or "this library" for the fourth
  std::string summary;  ///< one line for help texts
  MemoryNeed needs = MemoryNeed::Demos;
  std::vector<TechniqueOption> options;
  /// The Euclidean technique (every technique has one).
  std::function<AddResult(const Skill&, const NewDemonstrations&, const AddSettings&)> run;
  /// The technique on the manifold; empty when it has none, and then `no_manifold` says why in
  /// the technique's own words (the tool, Python and the studio show it).
  std::function<RiemannianAddResult(const RiemannianSkill&, const NewDemonstrations&,
                                    const AddSettings&)>
      run_manifold;
  std::string no_manifold;

  bool supports(Geometry g) const {
    return g == Geometry::Euclidean ? static_cast<bool>(run) : static_cast<bool>(run_manifold);
  }
  /// The geometries it supports, in the order euclidean, riemannian.
  std::vector<Geometry> geometries() const;
};

/// Every registered technique, in the order the tool and the tables list them.
const std::vector<Technique>& techniques();
std::vector<std::string> technique_names();
/// The technique called `name` (InvalidInput listing the names otherwise).
const Technique& find_technique(const std::string& name);

/// The techniques that support geometry `g`, in registry order.
std::vector<std::string> technique_names(Geometry g);

/// Adds by the technique called `method` with `settings`. On a riemannian skill a technique that
/// does not support the manifold is InvalidInput with its reason.
AddResult add(const Skill& skill, const std::vector<Demonstration>& new_demos,
              const std::string& method, const AddSettings& settings = {});
RiemannianAddResult add(const RiemannianSkill& skill, const std::vector<Demonstration>& new_demos,
                        const std::string& method, const AddSettings& settings = {});
/// The same for a set validated already (read_validated_demonstrations): the driver checks it
/// against the skill only, and no member is validated again.
AddResult add(const Skill& skill, const ValidatedDemonstrations& new_demos,
              const std::string& method, const AddSettings& settings = {});
RiemannianAddResult add(const RiemannianSkill& skill, const ValidatedDemonstrations& new_demos,
                        const std::string& method, const AddSettings& settings = {});

}  // namespace tpgmm
