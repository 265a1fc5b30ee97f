#include <iostream>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm::cli {
namespace {

struct FitArgs {
  std::string demos, out, init = "time";
  long K = 0;
  double reg = 1e-4, tol = 1e-5;
  int max_iter = 100, min_iter = 5;
  std::uint64_t seed = 1;
  bool open_last_bin = false, quiet = false;
};

int run_fit(const FitArgs& a) {
  const auto t0 = Clock::now();
  const auto demos = tpgmm::read_demonstrations(a.demos);
  tpgmm::FitOptions o;
  o.K = a.K;
  o.reg = a.reg;
  o.tol = a.tol;
  o.max_iter = a.max_iter;
  o.min_iter = a.min_iter;
  o.init.method = a.init == "kmeans" ? tpgmm::InitMethod::KMeans : tpgmm::InitMethod::TimeBased;
  o.init.seed = a.seed;
  o.init.close_last_bin = !a.open_last_bin;
  Progress progress("fit");
  if (!a.quiet) {
    o.progress = [&progress](int step, int max_iter, double loglik) {
      progress.update("EM step " + std::to_string(step) + "/" + std::to_string(max_iter - 1) +
                      ", mean loglik " + fmt(loglik));
    };
  }
  tpgmm::Skill skill;
  try {
    skill = tpgmm::fit_skill(demos, o);
  } catch (const tpgmm::InvalidInput& e) {
    throw tpgmm::InvalidInput(a.demos + ": " + e.what());
  }
  progress.finish();
  tpgmm::write_skill(a.out, skill);
  if (!a.quiet) {
    std::cout << "fit: " << demos.size() << " demos, " << skill.memory.sample_count
              << " samples, K=" << a.K << ", " << skill.model.frames() << " frames, dim "
              << skill.model.dim() << ": " << skill.fit.iterations << " iterations ("
              << tpgmm::to_string(skill.fit.stop) << "), mean loglik " << fmt(skill.fit.loglik)
              << ", " << fmt(ms_since(t0), 3) << " ms -> " << a.out << "\n";
  }
  return 0;
}

}  // namespace

Command add_fit_command(CLI::App& app) {
  auto a = std::make_shared<FitArgs>();
  auto* fit = app.add_subcommand(
      "fit", "Learn a TP-GMM from demonstrations (time-based or k-means init, tensor EM)");
  fit->add_option("DEMOS", a->demos, "demonstrations file (tpgmm.demonstrations JSON)")->required();
  fit->add_option("-k,--components", a->K, "number of Gaussian components K")
      ->required()
      ->check(positive_integer());
  fit->add_option("--reg", a->reg, "regularisation added to every covariance in each M-step")
      ->capture_default_str()
      ->check(non_negative_number());
  fit->add_option("--init", a->init, "initialisation: time (equal time bins) or kmeans (seeded)")
      ->capture_default_str()
      ->check(one_of({"time", "kmeans"}));
  fit->add_option("--max-iter", a->max_iter,
                  "maximum EM iterations (the reference's rule stops at max-iter - 1)")
      ->capture_default_str()
      ->check(positive_integer());
  fit->add_option("--min-iter", a->min_iter, "EM iterations before the stopping test applies")
      ->capture_default_str()
      ->check(non_negative_integer());
  fit->add_option("--tol", a->tol, "stop when the mean log-likelihood gains less than this")
      ->capture_default_str()
      ->check(non_negative_number());
  fit->add_option("--seed", a->seed, "seed of the k-means initialisation")->capture_default_str();
  fit->add_flag("--open-last-bin", a->open_last_bin,
                "time init as pbdlib: samples at t_max in no bin");
  fit->add_option("-o,--output", a->out, "skill file to write (atomically)")->required();
  fit->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  return {fit, [a] { return run_fit(*a); }};
}

}  // namespace tpgmm::cli
