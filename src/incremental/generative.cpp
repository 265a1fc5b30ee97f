// §4.1 generative: replay the remembered demonstrations from the current model, refit on the
// replays and the new demonstrations (eq. 3).

#include <cmath>

#include "driver.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm {

void GenerativeOptions::validate() const {
  if (smooth < 1) throw InvalidInput("generative: option smooth must be at least 1");
  if (reg && (!std::isfinite(*reg) || *reg < 0))
    throw InvalidInput("generative: option reg must be finite and >= 0");
}

namespace {

FitResult refit(const Skill&, const ValidatedDemonstrations& all, const FitOptions& fo) {
  return fit(all, fo);
}
ManifoldFitResult refit(const RiemannianSkill&, const ValidatedDemonstrations& all,
                        const FitOptions& fo) {
  return fit_riemannian(all, fo);
}

// One estimation for both geometries: the replays are the model's GMR means (on the manifold,
// quaternions on S^3), the refit the geometry's EM.
template <class M>
BasicAddResult<M> generative(const BasicSkill<M>& skill, const NewDemonstrations& new_demos,
                             const GenerativeOptions& options) {
  using Skill_ = BasicSkill<M>;
  return detail::drive<M>(
      skill, new_demos, "generative", "generative", MemoryNeed::Demos, [&] { options.validate(); },
      [&](const Skill_& skill, const ValidatedDemonstrations& new_demos) {
        const FitOptions fo = detail::em_options(skill, options.em, options.reg);
        // eq. 3: the replayed trajectories with their frames, then the new ones. The replays are
        // validated here (the model's output, checked once as any demonstration); the new ones
        // are not checked again, only the union's set-wide rules (names, D, P, space).
        const ValidatedDemonstrations all = ValidatedDemonstrations::joined(
            ValidatedDemonstrations(detail::replay(skill, options.smooth)), new_demos);
        auto r = refit(skill, all, fo);
        detail::Outcome<M> o;
        o.report.em = r.report;
        o.report.message = "refit on " + std::to_string(all.size() - new_demos.size()) +
                           " replayed + " + std::to_string(new_demos.size()) +
                           " new demonstrations: " + r.report.message;
        o.report.summary = "EM on replayed + new: " + std::to_string(r.report.iterations) +
                           " iterations (" + to_string(r.report.stop) + "), mean loglik " +
                           std::to_string(r.report.loglik);
        o.options = describe(fo);
        o.options.insert(o.options.begin(), {"method", std::string("generative")});
        o.options.emplace_back("smooth", static_cast<std::int64_t>(options.smooth));
        o.sample_count = all.samples();
        o.fit = r.report;
        o.model = std::move(r.model);
        return o;
      });
}

template <class M>
BasicAddResult<M> run_generative(const BasicSkill<M>& skill, const NewDemonstrations& demos,
                                 const AddSettings& s) {
  GenerativeOptions o;
  o.smooth = static_cast<int>(detail::option_int(s, "smooth", o.smooth));
  o.reg = s.reg;
  o.em = s.em;
  return generative(skill, demos, o);
}

}  // namespace

AddResult add_generative(const Skill& skill, const std::vector<Demonstration>& new_demos,
                         const GenerativeOptions& options) {
  return generative(skill, new_demos, options);
}

RiemannianAddResult add_generative(const RiemannianSkill& skill,
                                   const std::vector<Demonstration>& new_demos,
                                   const GenerativeOptions& options) {
  return generative(skill, new_demos, options);
}

namespace detail {

Technique generative_technique() {
  Technique t;
  t.name = "generative";
  t.section = "§4.1";
  t.summary = "replay remembered demos from the model (mean only), refit with the new ones";
  t.needs = MemoryNeed::Demos;
  t.options = {{"smooth",
                "smooth",
                "moving-average window of the replayed trajectories",
                std::int64_t{2},
                1,
                1e9,
                {},
                {}}};
  t.run = run_generative<Model>;
  t.run_manifold = run_generative<ManifoldModel>;
  return t;
}

}  // namespace detail
}  // namespace tpgmm
