// The shared driver of the incremental techniques and their registry.

#include "driver.hpp"

#include <set>

#include "../reproduce_detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/reproduce.hpp"

namespace tpgmm {

namespace detail {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

namespace {

// The new demonstrations must fit the skill, and the technique must find in the memory what it
// needs.
void check_addition(const Skill& skill, const std::vector<Demonstration>& new_demos,
                    const std::string& label, MemoryNeed needs) {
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
    validate_demonstration(d, D, P);
    if (!names.insert(d.name).second) {
      throw InvalidInput("demo '" + d.name +
                         "': name already in the skill's memory or given twice; rename it");
    }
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
}

Skill extended(const Skill& skill, Model model, FitReport report,
               const std::vector<Demonstration>& new_demos, Eigen::Index sample_count,
               std::vector<std::pair<std::string, OptionValue>> options) {
  Skill out;
  out.model = std::move(model);
  out.fit = std::move(report);
  out.memory = skill.memory;
  const Memory added = remember(new_demos);
  out.memory.demos.insert(out.memory.demos.end(), added.demos.begin(), added.demos.end());
  // Statistics are kept only by skills that have them for every earlier demonstration.
  if (!out.memory.stats.empty() || out.memory.demos.empty())
    out.memory.stats.insert(out.memory.stats.end(), added.stats.begin(), added.stats.end());
  out.memory.sample_count = sample_count;
  out.history = skill.history;
  HistoryEntry h;
  h.op = "add";
  for (const auto& d : new_demos) h.demos.push_back(d.name);
  h.options = std::move(options);
  out.history.push_back(std::move(h));
  return out;
}

const OptionValue& typed(const AddSettings& s, const std::string& name) { return *s.find(name); }

[[noreturn]] void wrong_type(const std::string& name, const char* type) {
  throw InvalidInput("option " + name + " must be " + type);
}

}  // namespace

FitOptions em_options(const Skill& skill, const FitOptions& base,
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

std::vector<Demonstration> replay(const Skill& skill, int smooth) {
  std::vector<Demonstration> out;
  ReproduceOptions ro;
  ro.smooth = smooth;
  ro.covariance = false;
  for (const auto& r : skill.memory.demos) {
    Demonstration d;
    d.name = r.name;
    d.t = r.t;
    d.y = reproduce(skill.model, r.frames, r.t, ro).mean;
    d.frames = r.frames;
    out.push_back(std::move(d));
  }
  return out;
}

AddResult drive(
    const Skill& skill, const std::vector<Demonstration>& new_demos, const std::string& method,
    const std::string& label, MemoryNeed needs, const std::function<void()>& validate_options,
    const std::function<Outcome(const Skill&, const std::vector<Demonstration>&)>& estimate) {
  const auto t0 = Clock::now();
  validate_options();
  check_addition(skill, new_demos, label, needs);
  // Frames written per sample with equal values, detected once: the technique sees them as
  // constant frames. Copies are made only when some track changes; the new skill's memory keeps
  // the frames as they were given.
  std::optional<Skill> skill_c;
  for (std::size_t m = 0; m < skill.memory.demos.size(); ++m) {
    if (auto c = collapse_constant(skill.memory.demos[m].frames)) {
      if (!skill_c) {
        // The copy, without the remembered frames (each demo's are copied or collapsed below).
        // Aggregate initialisers: a member added to Skill or Memory and not listed here is a
        // -Wmissing-field-initializers error, not a field silently dropped from the copy.
        skill_c.emplace(Skill{skill.model, skill.fit,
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
      if (!demos_c) demos_c = new_demos;
      (*demos_c)[m].frames = std::move(*c);
    }
  }
  Outcome o = estimate(skill_c ? *skill_c : skill, demos_c ? *demos_c : new_demos);
  AddResult out;
  out.report = std::move(o.report);
  out.report.method = method;
  out.report.demos_added = static_cast<int>(new_demos.size());
  out.skill = extended(skill, std::move(o.model), std::move(o.fit), new_demos, o.sample_count,
                       std::move(o.options));
  out.report.seconds = seconds_since(t0);
  return out;
}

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

AddResult add(const Skill& skill, const std::vector<Demonstration>& new_demos,
              const std::string& method, const AddSettings& settings) {
  return find_technique(method).run(skill, new_demos, settings);
}

}  // namespace tpgmm
