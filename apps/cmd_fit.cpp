#include <iostream>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/model_selection.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm::cli {
namespace {

struct FitArgs {
  std::string demos, out, init = "time", K, k_range, geometry = "euclidean";
  double reg = 1e-4, tol = 1e-5;
  int max_iter = 100, min_iter = 5, threads = 1;
  std::uint64_t seed = 1;
  bool open_last_bin = false, quiet = false;
};

// "A..B" -> {A, B}, both positive integers, A <= B.
std::pair<long, long> parse_k_range(const std::string& text) {
  const auto dots = text.find("..");
  long lo = 0, hi = 0;
  std::size_t used_lo = 0, used_hi = 0;
  try {
    if (dots != std::string::npos) {
      lo = std::stol(text.substr(0, dots), &used_lo);
      hi = std::stol(text.substr(dots + 2), &used_hi);
    }
  } catch (const std::exception&) {
    used_lo = 0;
  }
  if (dots == std::string::npos || used_lo != dots || used_hi != text.size() - dots - 2 || lo < 1 ||
      hi < lo) {
    throw InvalidInput("--k-range must be A..B with integers 1 <= A <= B, got \"" + text + "\"");
  }
  return {lo, hi};
}

// -k auto: fit every K of the range, print the BIC table, keep the lowest BIC.
template <class M>
tpgmm::BasicSkill<M> select_k(const tpgmm::ValidatedDemonstrations& demos, const FitArgs& a,
                              const tpgmm::FitOptions& o, std::pair<long, long> range) {
  const auto [lo, hi] = range;
  const auto sel = tpgmm::select_components<M>(demos, lo, hi, o);
  if (!a.quiet) {
    Eigen::Index N = 0;
    for (const auto& d : demos) N += d.samples();
    std::cout << "K by BIC = -2 N loglik + parameters ln N (N = " << N
              << " samples; loglik = mean per sample of the fitted model):\n\n"
              << "| K | loglik | parameters | BIC | EM iterations |\n|---:|---:|---:|---:|---:|\n";
    for (const auto& c : sel.candidates) {
      std::cout << "| " << c.K << (c.K == sel.best_K ? " (chosen)" : "") << " | ";
      if (!c.failed.empty()) {
        std::cout << "not fitted: " << c.failed << " | " << c.parameters << " | | |\n";
        continue;
      }
      std::cout << fmt(c.loglik) << " | " << c.parameters << " | " << fmt(c.bic, 8) << " | "
                << c.iterations << " |\n";
    }
    std::cout << "\n";
  }
  return sel.skill;
}

// Either geometry: -k auto (the BIC table) or one K, the skill written atomically, one line of
// account. --geometry riemannian: the manifold EM on the file's declared space (R^D when it
// declares none).
template <class M>
int fit_and_write(const FitArgs& a, const tpgmm::ValidatedDemonstrations& demos,
                  const tpgmm::FitOptions& o, bool auto_k, std::pair<long, long> range,
                  Clock::time_point t0, Progress& progress) {
  tpgmm::BasicSkill<M> skill;
  try {
    if (auto_k) {
      skill = select_k<M>(demos, a, o, range);
    } else if constexpr (tpgmm::geometry_of<M> == tpgmm::Geometry::Riemannian) {
      skill = tpgmm::fit_riemannian_skill(demos, o);
    } else {
      skill = tpgmm::fit_skill(demos, o);
    }
  } catch (const tpgmm::InvalidInput& e) {
    throw tpgmm::InvalidInput(a.demos + ": " + e.what());
  }
  progress.finish();
  tpgmm::write_skill(a.out, skill);
  if (!a.quiet) {
    std::cout << "fit";
    if constexpr (tpgmm::geometry_of<M> == tpgmm::Geometry::Riemannian) {
      std::string space;
      for (const auto& n : skill.model.space().names()) space += (space.empty() ? "" : " x ") + n;
      std::cout << " (riemannian, " << space << ")";
    }
    std::cout << ": " << demos.size() << " demos, " << skill.memory.sample_count
              << " samples, K=" << skill.model.components() << ", " << skill.model.frames()
              << " frames, dim " << skill.model.dim() << ": " << skill.fit.iterations
              << " iterations (" << tpgmm::to_string(skill.fit.stop) << "), mean loglik "
              << fmt(skill.fit.loglik) << ", " << fmt(ms_since(t0), 3) << " ms -> " << a.out
              << "\n";
  }
  return 0;
}

int run_fit(const FitArgs& a) {
  const auto t0 = Clock::now();
  const bool auto_k = a.K == "auto";
  if (!a.k_range.empty() && !auto_k) {
    throw InvalidInput("--k-range is for -k auto (got -k " + a.K + ")");
  }
  const auto range =
      auto_k ? parse_k_range(a.k_range.empty() ? "1..8" : a.k_range) : std::pair<long, long>{0, 0};
  // Validated once here, by the reader (its messages name the file and entry); the fit and every
  // K of -k auto trust them.
  const auto demos = tpgmm::read_validated_demonstrations(a.demos);
  tpgmm::FitOptions o;
  o.K = auto_k ? 1 : std::stol(a.K);
  o.reg = a.reg;
  o.tol = a.tol;
  o.max_iter = a.max_iter;
  o.min_iter = a.min_iter;
  o.threads = a.threads;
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
  if (a.geometry == "riemannian")
    return fit_and_write<tpgmm::ManifoldModel>(a, demos, o, auto_k, range, t0, progress);
  return fit_and_write<tpgmm::Model>(a, demos, o, auto_k, range, t0, progress);
}

}  // namespace

Command add_fit_command(CLI::App& app) {
  auto a = std::make_shared<FitArgs>();
  auto* fit = app.add_subcommand(
      "fit", "Learn a TP-GMM from demonstrations (time-based or k-means init, tensor EM)");
  fit->add_option("DEMOS", a->demos, "demonstrations file (tpgmm.demonstrations JSON)")->required();
  fit->add_option("-k,--components", a->K,
                  "number of Gaussian components K, or auto: the lowest BIC over --k-range")
      ->required()
      ->check(positive_integer_or("auto"));
  fit->add_option("--k-range", a->k_range, "with -k auto: the K to try, A..B (default 1..8)");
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
  fit->add_option("--threads", a->threads,
                  "threads of the EM's pass over the samples (the same count gives the same skill "
                  "bit for bit; another count changes it at rounding level)")
      ->capture_default_str()
      ->check(positive_integer());
  fit->add_option("--seed", a->seed, "seed of the k-means initialisation")->capture_default_str();
  fit->add_flag("--open-last-bin", a->open_last_bin,
                "time init as pbdlib: samples at t_max in no bin");
  fit->add_option("--geometry", a->geometry,
                  "euclidean: the paper's model (quaternions as four numbers); riemannian: "
                  "positions and unit quaternions on R^n x S^3 as the file's \"space\" declares "
                  "them (time-based init, one thread; docs/ALGORITHMS.md)")
      ->capture_default_str()
      ->check(one_of({"euclidean", "riemannian"}));
  fit->add_option("-o,--output", a->out, "skill file to write (atomically)")->required();
  fit->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  return {fit, [a] { return run_fit(*a); }};
}

}  // namespace tpgmm::cli
