#include <iostream>
#include <map>
#include <variant>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/techniques.hpp"

namespace tpgmm::cli {
namespace {

// Every technique and its options come from the registry (include/tpgmm/techniques.hpp): a
// technique added there is a --method choice here, with its options, without a change to this
// file.
struct AddArgs {
  std::string skill, demos, out, method;
  std::map<std::string, std::string> values;  // flag -> text, for the options given
  std::map<std::string, CLI::Option*> flags;
  std::string geometry;  // --list-methods --geometry G: the techniques that support G
  bool quiet = false, list = false;
};

OptionValue parse_value(const TechniqueOption& o, const std::string& text) {
  if (std::holds_alternative<std::int64_t>(o.default_value)) return std::int64_t{std::stoll(text)};
  if (std::holds_alternative<double>(o.default_value)) return std::stod(text);
  if (std::holds_alternative<bool>(o.default_value))
    return text == "true" || text == "1" || text == "yes";
  return text;
}

std::string value_text(const OptionValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) return fmt(*d);
  if (const auto* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  return std::get<std::string>(v);
}

// Either geometry's skill, after the boundary read it: the registry's technique (a riemannian
// skill refuses one that does not support the manifold, with its reason), the new skill written
// atomically (-o may name the input skill), one line of account.
template <class M>
int add_and_write(const AddArgs& a, const Technique& technique, const BasicSkill<M>& skill,
                  const tpgmm::ValidatedDemonstrations& demos, const AddSettings& settings,
                  Progress& progress) {
  BasicAddResult<M> r;
  try {
    r = tpgmm::add(skill, demos, technique.name, settings);
    progress.finish();
  } catch (const tpgmm::InvalidInput& e) {
    throw tpgmm::InvalidInput(a.demos + ": " + e.what());
  }
  tpgmm::write_skill(a.out, r.skill);
  if (!a.quiet) {
    std::cout << "add" << (geometry_of<M> == Geometry::Riemannian ? " (riemannian)" : "")
              << ": method " << r.report.method << ", " << r.report.demos_added
              << " demonstration(s) added (";
    for (std::size_t k = 0; k < demos.size(); ++k) std::cout << (k ? ", " : "") << demos[k].name;
    std::cout << "), " << fmt(r.report.seconds * 1e3, 4) << " ms; " << r.report.summary;
    std::cout << "; memory " << r.skill.memory.demos.size() << " demos, "
              << r.skill.memory.sample_count << " samples -> " << a.out << "\n";
    if (r.report.grow) {
      const auto& g = *r.report.grow;
      std::cout << "grow: K by BIC = -2 N loglik + parameters ln N on the replayed + new data (N = "
                << g.samples << "), K " << g.K_before << " -> " << g.K_after << "\n"
                << "| K | loglik | parameters | BIC | eq. 13 evaluations |\n"
                << "|---:|---:|---:|---:|---:|\n";
      for (const auto& c : g.candidates) {
        const std::string k = std::to_string(c.K) + (c.K == g.K_after ? " (chosen)" : "");
        std::cout << "| " << k << " | "
                  << (c.failed.empty()
                          ? fmt(c.loglik) + " | " + std::to_string(c.parameters) + " | " +
                                fmt(c.bic, 8) + " | " + std::to_string(c.iterations) + " |"
                          : "failed: " + c.failed + " | | | |")
                  << "\n";
      }
    }
    if (r.report.eq13 && !r.report.eq13->converged) {
      std::cerr << "add: warning: " << r.report.message << "\n";
    }
  }
  return 0;
}

int run_add(const AddArgs& a) {
  if (a.list) {
    const auto names =
        a.geometry.empty() ? technique_names() : technique_names(tpgmm::parse_geometry(a.geometry));
    for (const auto& n : names) std::cout << n << "\n";
    return 0;
  }
  const Technique& technique = find_technique(a.method);
  const tpgmm::AnySkill skill = tpgmm::read_any_skill(a.skill);
  // Validated once here, by the reader (its messages name the file and entry); the technique's
  // driver checks them against the skill only.
  const auto demos = tpgmm::read_validated_demonstrations(a.demos);
  AddSettings settings;
  for (const auto& o : technique.options) {
    const auto it = a.values.find(o.flag);
    if (it != a.values.end() && a.flags.at(o.flag)->count() > 0)
      settings.set(o.name, parse_value(o, it->second));
  }
  // The library calls this after its first second (long optimisations); Progress adds the
  // elapsed time.
  Progress progress("add: " + technique.name, 0.0);
  if (!a.quiet) {
    settings.progress = [&progress](int evals, double best, double) {
      progress.update(std::to_string(evals) + " evaluations, best objective " + fmt(best));
    };
  }
  return std::visit(
      [&](const auto& s) { return add_and_write(a, technique, s, demos, settings, progress); },
      skill);
}

}  // namespace

Command add_add_command(CLI::App& app) {
  auto a = std::make_shared<AddArgs>();
  auto* add = app.add_subcommand(
      "add", "Add demonstrations to a skill without its old trajectories (paper §4)");
  add->add_option(
      "SKILL", a->skill,
      "skill file to extend (never modified unless -o names it; then replaced atomically)");
  add->add_option("NEW", a->demos, "new demonstrations (tpgmm.demonstrations JSON)");
  std::string method_help, names;
  std::vector<std::string> choices;
  for (const auto& t : techniques()) {
    std::string geometries;
    for (const Geometry g : t.geometries())
      geometries += (geometries.empty() ? "" : ", ") + std::string(to_string(g));
    method_help += (method_help.empty() ? "" : "; ") + t.name + ": " + t.summary + " (" +
                   t.section + "; needs memory." + to_string(t.needs) + "; " + geometries + ")";
    choices.push_back(t.name);
  }
  auto* method = add->add_option("--method", a->method, method_help)->check(one_of(choices));
  // The options of every technique, each flag once (its help names the techniques using it).
  std::map<std::string, std::string> help;
  for (const auto& t : techniques()) {
    for (const auto& o : t.options) {
      auto& h = help[o.flag];
      h += (h.empty() ? "" : "; ") + t.name + ": " + o.help;
    }
  }
  for (const auto& t : techniques()) {
    for (const auto& o : t.options) {
      if (a->flags.count(o.flag) != 0) continue;
      if (std::holds_alternative<bool>(o.default_value)) {
        // A yes/no option is a flag (e.g. --grow): given means true.
        a->values[o.flag] = "true";
        const std::string& description = help[o.flag];  // const: CLI11's description overload
        a->flags[o.flag] = add->add_flag("--" + o.flag, description);
        continue;
      }
      std::string shown = value_text(o.default_value);
      if (o.riemannian_default) shown += ", riemannian " + value_text(*o.riemannian_default);
      auto* opt =
          add->add_option("--" + o.flag, a->values[o.flag], help[o.flag])->default_str(shown);
      if (!o.choices.empty()) {
        opt->check(one_of(o.choices));
      } else if (std::holds_alternative<std::int64_t>(o.default_value)) {
        opt->check(o.min >= 1 ? positive_integer() : non_negative_integer());
      } else if (std::holds_alternative<double>(o.default_value)) {
        opt->check(o.max < 1e299 ? number_in(o.min, o.max) : non_negative_number());
      }
      a->flags[o.flag] = opt;
    }
  }
  auto* out = add->add_option("-o,--output", a->out, "skill file to write (atomically)");
  add->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  add->add_flag("--list-methods", a->list,
                "print the name of every technique, one a line, and exit");
  add->add_option("--geometry", a->geometry,
                  "with --list-methods: only the techniques that support this geometry (a "
                  "skill's geometry is its file's; the techniques' are in --method's help)")
      ->check(one_of({"euclidean", "riemannian"}));
  // SKILL, NEW, --method and -o are required unless --list-methods is given.
  add->callback([a, add, method, out] {
    if (a->list) return;
    if (a->skill.empty()) throw CLI::RequiredError("SKILL");
    if (a->demos.empty()) throw CLI::RequiredError("NEW");
    if (method->count() == 0) throw CLI::RequiredError("--method");
    if (out->count() == 0) throw CLI::RequiredError("-o,--output");
    (void)add;
  });
  return {add, [a] { return run_add(*a); }};
}

}  // namespace tpgmm::cli
