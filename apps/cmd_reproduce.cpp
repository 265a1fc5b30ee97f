#include <iostream>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm::cli {
namespace {

struct ReproArgs {
  std::string skill, demos, out, format = "table";
  int smooth = 1;
};

// One trajectory per situation of a.demos with `reproduce_one` (either geometry's reproduction),
// after checking the situations' D and P against the skill's model.
template <class M, class Reproduce>
int reproduce_all(const ReproArgs& a, const M& model, const char* label,
                  Reproduce&& reproduce_one) {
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
  tpgmm::write_trajectories(a.out, names, trajs);
  std::cout << label << ": " << trajs.size() << " trajectories -> " << a.out << "\n";
  return 0;
}

int run_reproduce(const ReproArgs& a) {
  const std::string text = tpgmm::read_text_file(a.skill);
  if (tpgmm::skill_geometry(text, a.skill) == tpgmm::Geometry::Riemannian) {
    // The mean on the manifold (unit quaternions), sigma in its tangent space.
    const auto skill = tpgmm::parse_riemannian_skill(text, a.skill);
    return reproduce_all(
        a, skill.model, "reproduce (riemannian)",
        [&](const tpgmm::Situation& d, const tpgmm::ReproduceOptions& o) {
          try {
            return tpgmm::reproduce_riemannian(skill.model, d.frames, d.t, o);
          } catch (const tpgmm::InvalidInput& e) {
            throw tpgmm::InvalidInput(a.demos + ": demo '" + d.name + "': " + e.what());
          }
        });
  }
  const auto skill = tpgmm::parse_skill(text, a.skill);
  return reproduce_all(a, skill.model, "reproduce",
                       [&](const tpgmm::Situation& d, const tpgmm::ReproduceOptions& o) {
                         return tpgmm::reproduce(skill.model, d.frames, d.t, o);
                       });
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
  repro->add_option("-o,--output", a->out, "trajectories file to write (tpgmm.trajectories JSON)")
      ->required();
  return {repro, [a] { return run_reproduce(*a); }};
}

}  // namespace tpgmm::cli
