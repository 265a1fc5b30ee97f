#include <iostream>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <variant>

#include "cli.hpp"
#include "control_args.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm::cli {
namespace {

struct ReproArgs {
  std::string skill, demos, out, format = "table", controller = "none";
  int smooth = 1;
  LqtArgs lqt;
  bool lqt_options_given = false;  // --order, --r, --target or --x0 on the command line
};

// One trajectory per situation of a.demos with `reproduce_one` (either geometry's reproduction),
// after checking the situations' D and P against the skill's model.
template <class M, class Reproduce, class Write = std::nullptr_t>
int reproduce_all(const ReproArgs& a, const M& model, const char* label, Reproduce&& reproduce_one,
                  Write&& write = nullptr) {
  // Only the times and frames are used: a situations file (entries without "y") will do.
  const auto demos = tpgmm::read_situations(a.demos);
  const auto& first = demos.front();
  if (first.dim() != model.dim()) {
    throw tpgmm::InvalidInput(a.demos + ": dim " + std::to_string(first.dim()) +
                              " does not match the skill's dim " + std::to_string(model.dim()) +
                              " (" + a.skill + ")");
  }
  if (first.frame_count() != model.frames()) {
    throw tpgmm::InvalidInput(a.demos + ": " + std::to_string(first.frame_count()) +
                              " frames do not match the skill's " + std::to_string(model.frames()) +
                              " (" + a.skill + ")");
  }
  tpgmm::ReproduceOptions o;
  o.smooth = a.smooth;
  std::vector<std::string> names;
  std::vector<tpgmm::Trajectory> trajs;
  for (const auto& d : demos) {
    names.push_back(d.name);
    trajs.push_back(reproduce_one(d, o));
  }
  if constexpr (std::is_same_v<std::decay_t<Write>, std::nullptr_t>) {
    tpgmm::write_trajectories(a.out, names, trajs);
  } else {
    write(names, trajs);
  }
  std::cout << label << ": " << trajs.size() << " trajectories -> " << a.out << "\n";
  return 0;
}

// --controller lqt: per situation the GMR (mean, sigma) and the tracking controller over it, the
// trajectory entry's "lqt" (DESIGN.md, docs/FORMATS.md). Either geometry: on the manifold the
// chain acts in the tangent space at the pose (control.hpp, "On the manifold").
template <class SkillT>
int run_reproduce_lqt(const ReproArgs& a, const SkillT& skill) {
  const tpgmm::LqtOptions o = lqt_options(a.lqt, a.smooth);
  Eigen::VectorXd x0;
  if constexpr (std::is_same_v<SkillT, tpgmm::Skill>) {
    x0 = start_state(a.lqt.x0, skill.model.dim(), o.order);
  } else {
    x0 = manifold_start_state(a.lqt.x0, skill.model.space(), o.order);
  }
  std::vector<std::string> names;
  std::vector<tpgmm::Trajectory> trajs;
  std::vector<nlohmann::json> entries;
  reproduce_all(
      a, skill.model, "reproduce --controller lqt",
      [&](const tpgmm::Situation& d, const tpgmm::ReproduceOptions&) {
        try {
          tpgmm::Trajectory rep;
          const auto sol = tpgmm::lqt(skill.model, d.frames, d.t, o, x0, &rep);
          entries.push_back(lqt_json(sol, o, d.t[1] - d.t[0]));
          return rep;
        } catch (const tpgmm::InvalidInput& e) {
          throw tpgmm::InvalidInput(a.demos + ": demo '" + d.name + "': " + e.what());
        }
      },
      [&](const std::vector<std::string>& n, const std::vector<tpgmm::Trajectory>& t) {
        nlohmann::json root = nlohmann::json::parse(tpgmm::trajectories_to_json(n, t));
        for (std::size_t k = 0; k < entries.size(); ++k) {
          root["trajectories"][k]["lqt"] = std::move(entries[k]);
        }
        tpgmm::write_file_atomic(a.out, root.dump(1) + "\n");
      });
  return 0;
}

int run_reproduce(const ReproArgs& a) {
  const std::string text = tpgmm::read_text_file(a.skill);
  const bool lqt = a.controller == "lqt";
  if (!lqt && a.lqt_options_given) {
    throw tpgmm::InvalidInput("--order, --r, --target and --x0 need --controller lqt");
  }
  const tpgmm::AnySkill any = tpgmm::parse_any_skill(text, a.skill);
  if (lqt) {
    return std::visit([&](const auto& skill) { return run_reproduce_lqt(a, skill); }, any);
  }
  // Either geometry: on the manifold the mean has unit quaternions and sigma lives in the
  // tangent space at the mean.
  const bool riemannian = tpgmm::geometry_of_skill(any) == tpgmm::Geometry::Riemannian;
  return std::visit(
      [&](const auto& skill) {
        return reproduce_all(
            a, skill.model, riemannian ? "reproduce (riemannian)" : "reproduce",
            [&](const tpgmm::Situation& d, const tpgmm::ReproduceOptions& o) {
              try {
                return tpgmm::reproduce(skill.model, d.frames, d.t, o);
              } catch (const tpgmm::InvalidInput& e) {
                throw tpgmm::InvalidInput(a.demos + ": demo '" + d.name + "': " + e.what());
              }
            });
      },
      any);
}

}  // namespace

Command add_reproduce_command(CLI::App& app) {
  auto a = std::make_shared<ReproArgs>();
  auto* repro = app.add_subcommand(
      "reproduce",
      "Reproduce one trajectory (mean and covariance) per demonstration's frames and times");
  repro->add_option("SKILL", a->skill, "skill file")->required();
  repro
      ->add_option("DEMOS", a->demos,
                   "demonstrations or situations (entries without y: tpgmm import --situations) "
                   "whose frames and time samples to use")
      ->required();
  repro
      ->add_option("--smooth", a->smooth,
                   "moving-average window on the mean (1 = none; the paper uses 2)")
      ->capture_default_str()
      ->check(positive_integer());
  repro
      ->add_option("--controller", a->controller,
                   "none: the GMR only; lqt: also the linear quadratic tracking controller over it "
                   "(states, controls, gains, feed-forward in each entry's \"lqt\")")
      ->capture_default_str()
      ->check(one_of({"none", "lqt"}));
  add_lqt_options(repro, a->lqt);
  repro->add_option("-o,--output", a->out, "trajectories file to write (tpgmm.trajectories JSON)")
      ->required();
  return {repro, [a, repro] {
            a->lqt_options_given = repro->count("--order") + repro->count("--r") +
                                       repro->count("--target") + repro->count("--x0") >
                                   0;
            return run_reproduce(*a);
          }};
}

}  // namespace tpgmm::cli
