// The shared driver of the incremental techniques and their registry.

#include "driver.hpp"

#include <set>

#include "../demonstration_trust.hpp"
#include "../reproduce_detail.hpp"
#include "../riemannian/detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm {

namespace detail {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

namespace {

// The model's space, which the new demonstrations must have on the manifold; the Euclidean model
// reads every space as R^D (its demonstrations' declared spaces are checked by
// validate_demonstration, and across the set by validate_demonstration_set).
std::string space_names(const Space& space) {
  std::string s;
  for (const auto& n : space.names()) s += (s.empty() ? "" : " x ") + n;
  return s;
}
void check_space(const Model&, const ValidatedDemonstrations&) {}
void check_space(const ManifoldModel& model, const ValidatedDemonstrations& new_demos) {
  const Space space = riemannian_detail::space_of(new_demos);
  if (space != model.space()) {
    throw InvalidInput("the new demonstrations' space (" + space_names(space) +
                       ") is not the skill's (" + space_names(model.space()) + ")");
  }
}

// The new demonstrations must fit the skill, and the technique must find in the memory what it
// needs. A plain list is validated here, each member once (after its D and P against the skill's,
// so the message says which), then across the set; a ValidatedDemonstrations is trusted and
// checked against the skill only. Returns the validated set: `given` itself, or `own` filled.
template <class M>
const ValidatedDemonstrations& check_addition(const BasicSkill<M>& skill,
                                              const NewDemonstrations& given,
                                              const std::string& label, MemoryNeed needs,
                                              std::optional<ValidatedDemonstrations>& own) {
  const std::vector<Demonstration>& new_demos = given.list();
  if (new_demos.empty()) {
    throw InvalidInput(label + ": nothing to add (the list of new demonstrations is empty)");
  }
  validate_skill(skill, "skill");
  const Eigen::Index D = skill.model.dim(), P = skill.model.frames();
  std::set<std::string> names;
  for (const auto& r : skill.memory.demos) names.insert(r.name);
  for (const auto& d : new_demos) {
    if (d.dim() != D) {
      throw InvalidInput("demo '" + d.name + "': dim " + std::to_string(d.dim()) +
                         " does not match the skill's dim " + std::to_string(D));
    }
    if (d.frame_count() != P) {
      throw InvalidInput("demo '" + d.name + "': " + std::to_string(d.frame_count()) +
                         " frames do not match the skill's " + std::to_string(P));
    }
    if (given.validated() == nullptr) validate_demonstration(d, D, P);
    if (!names.insert(d.name).second) {
      throw InvalidInput("demo '" + d.name +
                         "': name already in the skill's memory or given twice; rename it");
    }
  }
  if (given.validated() == nullptr)
    own.emplace(DemonstrationsTrust::members_validated(new_demos));  // each member checked above
  const ValidatedDemonstrations& checked = given.validated() ? *given.validated() : *own;
  check_space(skill.model, checked);
  if (needs == MemoryNeed::Stats && geometry_of<M> == Geometry::Riemannian &&
      skill.memory.stats.empty() && !skill.memory.demos.empty()) {
    throw InvalidInput(label +
                       " needs the statistics of the earlier demonstrations (memory.stats), and "
                       "this riemannian skill has none (written before riemannian skills kept "
                       "them); fit it again, or use direct, which needs only "
                       "memory.sample_count");
  }
  if (needs == MemoryNeed::Stats && (skill.memory.stats.empty() && !skill.memory.demos.empty())) {
    throw InvalidInput(label +
                       " needs the statistics of the earlier demonstrations (memory.stats, "
                       "kept by skills of format version 2), and this skill has none (a "
                       "version-1 skill); fit it again, or use direct, which needs only "
                       "memory.sample_count");
  }
  if (needs == MemoryNeed::Stats && skill.memory.stats.empty()) {
    throw InvalidInput(label +
                       " needs the statistics of the earlier demonstrations "
                       "(memory.stats), and this skill has none");
  }
  if (needs == MemoryNeed::Demos && skill.memory.demos.empty()) {
    throw InvalidInput(label +
                       " needs the task parameters and time samples of the earlier "
                       "demonstrations (memory.demos), and this skill has none; direct update "
                       "needs only memory.sample_count");
  }
  return checked;
}

// The memory of the new demonstrations in the model's geometry: the statistics pieces are
// Euclidean moments for a Model, Karcher means and tangent covariances for a ManifoldModel.
Memory remember_for(const Model&, const std::vector<Demonstration>& demos) {
  return remember(demos);
}
Memory remember_for(const ManifoldModel& model, const std::vector<Demonstration>& demos) {
  return riemannian_detail::remember(model.space(), demos);
}

template <class M>
BasicSkill<M> extended(const BasicSkill<M>& skill, M model, FitReport report,
                       const std::vector<Demonstration>& new_demos, Eigen::Index sample_count,
                       std::vector<std::pair<std::string, OptionValue>> options) {
  BasicSkill<M> out;
  out.model = std::move(model);
  out.fit = std::move(report);
  out.memory = skill.memory;
  const Memory added = remember_for(out.model, new_demos);
  out.memory.demos.insert(out.memory.demos.end(), added.demos.begin(), added.demos.end());
  // The pieces are kept by skills that have them for every earlier demonstration.
  if (!out.memory.stats.empty() || out.memory.demos.empty())
    out.memory.stats.insert(out.memory.stats.end(), added.stats.begin(), added.stats.end());
  out.memory.sample_count = sample_count;
  out.history = skill.history;
  out.history.push_back(history_entry(geometry_of<M>, "add", new_demos, std::move(options)));
  return out;
}

const OptionValue& typed(const AddSettings& s, const std::string& name) { return *s.find(name); }

[[noreturn]] void wrong_type(const std::string& name, const char* type) {
  throw InvalidInput("option " + name + " must be " + type);
}

Eigen::MatrixXd replayed_mean(const Model& model, const RememberedDemo& r,
                              const ReproduceOptions& ro) {
  return reproduce(model, r.frames, r.t, ro).mean;
}
Eigen::MatrixXd replayed_mean(const ManifoldModel& model, const RememberedDemo& r,
                              const ReproduceOptions& ro) {
  return reproduce_riemannian(model, r.frames, r.t, ro).mean;
}

}  // namespace

HistoryEntry history_entry(Geometry g, const std::string& op,
                           const std::vector<Demonstration>& demos,
                           std::vector<std::pair<std::string, OptionValue>> options) {
  HistoryEntry h;
  h.op = op;
  for (const auto& d : demos) h.demos.push_back(d.name);
  h.options = std::move(options);
  if (g == Geometry::Riemannian)
    h.options.insert(h.options.begin(), {"geometry", std::string(to_string(g))});
  return h;
}

template <class M>
FitOptions em_options(const BasicSkill<M>& skill, const FitOptions& base,
                      const std::optional<double>& reg) {
  FitOptions o = base;
  o.K = skill.model.components();
  o.reg = reg.value_or(skill.fit.reg);
  return o;
}

Eigen::Index total_samples(const std::vector<Demonstration>& demos) {
  Eigen::Index n = 0;
  for (const auto& d : demos) n += d.samples();
  return n;
}

template <class M>
std::vector<Demonstration> replay(const BasicSkill<M>& skill, int smooth) {
  std::vector<Demonstration> out;
  ReproduceOptions ro;
  ro.smooth = smooth;
  ro.covariance = false;
  for (const auto& r : skill.memory.demos) {
    Demonstration d;
    d.name = r.name;
    d.t = r.t;
    d.y = replayed_mean(skill.model, r, ro);
    d.frames = r.frames;
    if constexpr (geometry_of<M> == Geometry::Riemannian) d.space = skill.model.space();
    out.push_back(std::move(d));
  }
  return out;
}

template <class M>
BasicAddResult<M> drive(const BasicSkill<M>& skill, const NewDemonstrations& given,
                        const std::string& method, const std::string& label, MemoryNeed needs,
                        const std::function<void()>& validate_options,
                        const std::function<Outcome<M>(const BasicSkill<M>&,
                                                       const ValidatedDemonstrations&)>& estimate) {
  const auto t0 = Clock::now();
  validate_options();
  std::optional<ValidatedDemonstrations> own;
  const ValidatedDemonstrations& new_demos = check_addition(skill, given, label, needs, own);
  // Frames written per sample with equal values, detected once: the technique sees them as
  // constant frames. Copies are made only when some track changes; the new skill's memory keeps
  // the frames as they were given.
  std::optional<BasicSkill<M>> skill_c;
  for (std::size_t m = 0; m < skill.memory.demos.size(); ++m) {
    if (auto c = collapse_constant(skill.memory.demos[m].frames)) {
      if (!skill_c) {
        // The copy, without the remembered frames (each demo's are copied or collapsed below).
        // Aggregate initialisers: a member added to BasicSkill or Memory and not listed here is a
        // -Wmissing-field-initializers error, not a field silently dropped from the copy.
        skill_c.emplace(BasicSkill<M>{skill.model, skill.fit,
                                      Memory{skill.memory.sample_count, {}, skill.memory.stats},
                                      skill.history});
        for (const auto& r : skill.memory.demos) skill_c->memory.demos.push_back({r.name, r.t, {}});
        for (std::size_t e = 0; e < m; ++e)
          skill_c->memory.demos[e].frames = skill.memory.demos[e].frames;
      }
      skill_c->memory.demos[m].frames = std::move(*c);
    } else if (skill_c) {
      skill_c->memory.demos[m].frames = skill.memory.demos[m].frames;
    }
  }
  std::optional<std::vector<Demonstration>> demos_c;
  for (std::size_t m = 0; m < new_demos.size(); ++m) {
    if (auto c = collapse_constant(new_demos[m].frames)) {
      if (!demos_c) demos_c = new_demos.list();
      (*demos_c)[m].frames = std::move(*c);
    }
  }
  // The same frames at every sample, written once: still the validated set.
  std::optional<ValidatedDemonstrations> collapsed;
  if (demos_c) collapsed.emplace(DemonstrationsTrust::still_valid(std::move(*demos_c)));
  Outcome<M> o = estimate(skill_c ? *skill_c : skill, collapsed ? *collapsed : new_demos);
  BasicAddResult<M> out;
  out.report = std::move(o.report);
  out.report.method = method;
  out.report.demos_added = static_cast<int>(new_demos.size());
  out.skill = extended(skill, std::move(o.model), std::move(o.fit), new_demos, o.sample_count,
                       std::move(o.options));
  out.report.seconds = seconds_since(t0);
  if constexpr (geometry_of<M> == Geometry::Riemannian) validate_skill(out.skill, "added skill");
  return out;
}

// The two geometries the driver is written for.
template FitOptions em_options(const Skill&, const FitOptions&, const std::optional<double>&);
template FitOptions em_options(const RiemannianSkill&, const FitOptions&,
                               const std::optional<double>&);
template std::vector<Demonstration> replay(const Skill&, int);
template std::vector<Demonstration> replay(const RiemannianSkill&, int);
template AddResult drive(
    const Skill&, const NewDemonstrations&, const std::string&, const std::string&, MemoryNeed,
    const std::function<void()>&,
    const std::function<Outcome<Model>(const Skill&, const ValidatedDemonstrations&)>&);
template RiemannianAddResult drive(const RiemannianSkill&, const NewDemonstrations&,
                                   const std::string&, const std::string&, MemoryNeed,
                                   const std::function<void()>&,
                                   const std::function<Outcome<ManifoldModel>(
                                       const RiemannianSkill&, const ValidatedDemonstrations&)>&);

bool option_bool(const AddSettings& s, const std::string& name, bool fallback) {
  if (s.find(name) == nullptr) return fallback;
  if (const auto* v = std::get_if<bool>(&typed(s, name))) return *v;
  wrong_type(name, "true or false");
}

std::int64_t option_int(const AddSettings& s, const std::string& name, std::int64_t fallback) {
  if (s.find(name) == nullptr) return fallback;
  if (const auto* v = std::get_if<std::int64_t>(&typed(s, name))) return *v;
  if (const auto* d = std::get_if<double>(&typed(s, name))) {
    if (std::floor(*d) == *d && std::abs(*d) < 9e15) return static_cast<std::int64_t>(*d);
  }
  wrong_type(name, "an integer");
}

double option_double(const AddSettings& s, const std::string& name, double fallback) {
  if (s.find(name) == nullptr) return fallback;
  if (const auto* v = std::get_if<double>(&typed(s, name))) return *v;
  if (const auto* i = std::get_if<std::int64_t>(&typed(s, name))) return static_cast<double>(*i);
  wrong_type(name, "a number");
}

std::string option_string(const AddSettings& s, const std::string& name,
                          const std::string& fallback) {
  if (s.find(name) == nullptr) return fallback;
  if (const auto* v = std::get_if<std::string>(&typed(s, name))) return *v;
  wrong_type(name, "a string");
}

}  // namespace detail

// ---- the registry -----------------------------------------------------------------------------

const char* to_string(MemoryNeed need) {
  switch (need) {
    case MemoryNeed::SampleCount:
      return "sample_count";
    case MemoryNeed::Demos:
      return "demos";
    case MemoryNeed::Stats:
      return "stats";
  }
  return "unknown";
}

const OptionValue* AddSettings::find(const std::string& name) const {
  for (const auto& [k, v] : options)
    if (k == name) return &v;
  return nullptr;
}

AddSettings& AddSettings::set(const std::string& name, OptionValue value) {
  for (auto& [k, v] : options) {
    if (k == name) {
      v = std::move(value);
      return *this;
    }
  }
  options.emplace_back(name, std::move(value));
  return *this;
}

const std::vector<Technique>& techniques() {
  // One line per technique (each is one file in src/incremental/).
  static const std::vector<Technique> all = {
      detail::generative_technique(),      // §4.1
      detail::model_addition_technique(),  // §4.2
      detail::direct_update_technique(),   // §4.3
      detail::stats_technique(),           // EM on stored statistics
  };
  return all;
}

std::vector<Geometry> Technique::geometries() const {
  std::vector<Geometry> out;
  for (Geometry g : {Geometry::Euclidean, Geometry::Riemannian})
    if (supports(g)) out.push_back(g);
  return out;
}

std::vector<std::string> technique_names(Geometry g) {
  std::vector<std::string> out;
  for (const auto& t : techniques())
    if (t.supports(g)) out.push_back(t.name);
  return out;
}

std::vector<std::string> technique_names() {
  std::vector<std::string> out;
  for (const auto& t : techniques()) out.push_back(t.name);
  return out;
}

const Technique& find_technique(const std::string& name) {
  std::string list;
  for (const auto& t : techniques()) {
    if (t.name == name) return t;
    list += (list.empty() ? "" : ", ") + t.name;
  }
  throw InvalidInput("unknown method '" + name + "' (expected one of " + list + ")");
}

namespace {

AddResult add_to(const Skill& skill, const NewDemonstrations& new_demos, const std::string& method,
                 const AddSettings& settings) {
  return find_technique(method).run(skill, new_demos, settings);
}

RiemannianAddResult add_to(const RiemannianSkill& skill, const NewDemonstrations& new_demos,
                           const std::string& method, const AddSettings& settings) {
  const Technique& t = find_technique(method);
  if (!t.supports(Geometry::Riemannian)) {
    std::string list;
    for (const auto& n : technique_names(Geometry::Riemannian))
      list += (list.empty() ? "" : ", ") + n;
    throw InvalidInput("technique '" + t.name + "' has no riemannian version (" + t.no_manifold +
                       "); geometry riemannian: " + list);
  }
  return t.run_manifold(skill, new_demos, settings);
}

}  // namespace

AddResult add(const Skill& skill, const std::vector<Demonstration>& new_demos,
              const std::string& method, const AddSettings& settings) {
  return add_to(skill, new_demos, method, settings);
}
RiemannianAddResult add(const RiemannianSkill& skill, const std::vector<Demonstration>& new_demos,
                        const std::string& method, const AddSettings& settings) {
  return add_to(skill, new_demos, method, settings);
}
AddResult add(const Skill& skill, const ValidatedDemonstrations& new_demos,
              const std::string& method, const AddSettings& settings) {
  return add_to(skill, new_demos, method, settings);
}
RiemannianAddResult add(const RiemannianSkill& skill, const ValidatedDemonstrations& new_demos,
                        const std::string& method, const AddSettings& settings) {
  return add_to(skill, new_demos, method, settings);
}

}  // namespace tpgmm
