#include <iostream>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm::cli {
namespace {

struct AddArgs {
  std::string skill, demos, out, method, optimizer = "lbfgs";
  double f1 = 0.5, w0 = 0.45;
  int smooth = 2, max_evals = 20000;
  bool quiet = false;
};

int run_add(const AddArgs& a) {
  const auto skill = tpgmm::read_skill(a.skill);
  const auto demos = tpgmm::read_demonstrations(a.demos);
  tpgmm::AddResult r;
  try {
    if (a.method == "generative") {
      tpgmm::GenerativeOptions o;
      o.smooth = a.smooth;
      r = tpgmm::add_generative(skill, demos, o);
    } else if (a.method == "addition") {
      tpgmm::ModelAdditionOptions o;
      o.f1 = a.f1;
      o.w0 = a.w0;
      o.optimizer = tpgmm::optimizer_from_string(a.optimizer);
      o.max_evaluations = a.max_evals;
      // The library calls this after its first second; Progress adds the elapsed time.
      Progress progress("add: model addition", 0.0);
      if (!a.quiet) {
        o.progress = [&progress, budget = a.max_evals](int evals, double best, double) {
          progress.update(std::to_string(evals) + "/" + std::to_string(budget) +
                          " evaluations, eq. 13 = " + fmt(best));
        };
      }
      r = tpgmm::add_by_model_addition(skill, demos, o);
      progress.finish();
    } else {
      r = tpgmm::add_by_direct_update(skill, demos, {});
    }
  } catch (const tpgmm::InvalidInput& e) {
    throw tpgmm::InvalidInput(a.demos + ": " + e.what());
  }
  tpgmm::write_skill(a.out, r.skill);  // atomic: -o may name the input skill
  if (!a.quiet) {
    std::cout << "add: method " << r.report.method << ", " << r.report.demos_added
              << " demonstration(s) added (";
    for (std::size_t k = 0; k < demos.size(); ++k) std::cout << (k ? ", " : "") << demos[k].name;
    std::cout << "), " << fmt(r.report.seconds * 1e3, 4) << " ms; ";
    if (r.report.method == "addition") {
      std::cout << "eq. 13 objective " << fmt(r.report.objective_before) << " -> "
                << fmt(r.report.objective_after) << " in " << r.report.evaluations
                << " evaluations ("
                << (r.report.converged ? "converged" : "budget reached, best point returned")
                << ")";
    } else {
      std::cout << "EM " << r.report.em.iterations << " iterations ("
                << tpgmm::to_string(r.report.em.stop) << "), mean loglik "
                << fmt(r.report.em.loglik);
    }
    std::cout << "; memory " << r.skill.memory.demos.size() << " demos, "
              << r.skill.memory.sample_count << " samples -> " << a.out << "\n";
    if (r.report.method == "addition" && !r.report.converged) {
      std::cerr << "add: warning: " << r.report.message << "\n";
    }
  }
  return 0;
}

}  // namespace

Command add_add_command(CLI::App& app) {
  auto a = std::make_shared<AddArgs>();
  auto* add = app.add_subcommand(
      "add", "Add demonstrations to a skill without its old trajectories (paper §4)");
  add->add_option(
         "SKILL", a->skill,
         "skill file to extend (never modified unless -o names it; then replaced atomically)")
      ->required();
  add->add_option("NEW", a->demos, "new demonstrations (tpgmm.demonstrations JSON)")->required();
  add->add_option(
         "--method", a->method,
         "generative: replay remembered demos + refit (§4.1); addition: fit new, concatenate, "
         "simplify by optimising the mixing matrix (§4.2); direct: EM merging stored statistics "
         "(§4.3)")
      ->required()
      ->check(one_of({"generative", "addition", "direct"}));
  add->add_option("--smooth", a->smooth,
                  "generative: moving-average window of the replayed trajectories")
      ->capture_default_str()
      ->check(positive_integer());
  add->add_option("--f1", a->f1,
                  "addition: weight of the existing model in the concatenation (eq. 6)")
      ->capture_default_str()
      ->check(number_in(0.0, 1.0));
  add->add_option("--w0", a->w0, "addition: initial mixing matrix w0 [I; I] (eq. 12)")
      ->capture_default_str()
      ->check(number_in(0.0, 1.0));
  add->add_option(
         "--optimizer", a->optimizer,
         "addition: lbfgs (exact gradient, default), bobyqa, sbplx or neldermead (the paper's)")
      ->capture_default_str()
      ->check(one_of({"neldermead", "sbplx", "bobyqa", "lbfgs"}));
  add->add_option("--max-evals", a->max_evals, "addition: evaluation budget of eq. 13")
      ->capture_default_str()
      ->check(positive_integer());
  add->add_option("-o,--output", a->out, "skill file to write (atomically)")->required();
  add->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  return {add, [a] { return run_add(*a); }};
}

}  // namespace tpgmm::cli
