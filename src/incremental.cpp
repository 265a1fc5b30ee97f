// The paper's three incremental techniques (§4) and the batch re-estimate.

#include "tpgmm/incremental.hpp"

#include <Eigen/Cholesky>
#include <chrono>
#include <memory>
#include <cmath>
#include <nlopt.hpp>
#include <set>

#include "em_loop.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/reproduce.hpp"
#include "reproduce_detail.hpp"

namespace tpgmm {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The new demonstrations must fit the skill, and the technique must find in the memory what it
// needs.
void check_addition(const Skill& skill, const std::vector<Demonstration>& new_demos,
                    const std::string& method, bool needs_memory_demos) {
  if (new_demos.empty()) {
    throw InvalidInput(method + ": nothing to add (the list of new demonstrations is empty)");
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
  if (needs_memory_demos && skill.memory.demos.empty()) {
    throw InvalidInput(method +
                       " needs the task parameters and time samples of the earlier "
                       "demonstrations (memory.demos), and this skill has none; direct update "
                       "needs only memory.sample_count");
  }
}

FitOptions em_options(const Skill& skill, const FitOptions& base, const std::optional<double>& reg) {
  FitOptions o = base;
  o.K = skill.model.components();
  o.reg = reg.value_or(skill.fit.reg);
  return o;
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
  out.memory.sample_count = sample_count;
  out.history = skill.history;
  HistoryEntry h;
  h.op = "add";
  for (const auto& d : new_demos) h.demos.push_back(d.name);
  h.options = std::move(options);
  out.history.push_back(std::move(h));
  return out;
}

Eigen::Index total_samples(const std::vector<Demonstration>& demos) {
  Eigen::Index n = 0;
  for (const auto& d : demos) n += d.samples();
  return n;
}

// The existing model's reproduction of each remembered demonstration, with its own frames and
// times, as a demonstration (§4.1 step 1; also the targets of eq. 13).
std::vector<Demonstration> replay(const Skill& skill, int smooth) {
  std::vector<Demonstration> out;
  ReproduceOptions ro;
  ro.smooth = smooth;
  ro.covariance = false;
  for (const auto& r : skill.memory.demos) {
    out.push_back({r.name, r.t, reproduce(skill.model, r.frames, r.t, ro).mean, r.frames});
  }
  return out;
}

}  // namespace

// ---- options ----------------------------------------------------------------------------------

void GenerativeOptions::validate() const {
  if (smooth < 1) throw InvalidInput("generative: option smooth must be at least 1");
  if (reg && (!std::isfinite(*reg) || *reg < 0)) throw InvalidInput("generative: option reg must be finite and >= 0");
}

void ModelAdditionOptions::validate() const {
  if (!(f1 > 0.0 && f1 < 1.0)) {
    throw InvalidInput("model addition: option f1 must be in (0, 1) (got " + std::to_string(f1) + ")");
  }
  if (!(w0 > 0.0 && w0 <= 1.0)) throw InvalidInput("model addition: option w0 must be in (0, 1]");
  if (max_evaluations < 1) throw InvalidInput("model addition: option max_evaluations must be at least 1");
  if (!(ftol_rel >= 0.0) || !(xtol_rel >= 0.0)) throw InvalidInput("model addition: tolerances must be >= 0");
  if (reg && (!std::isfinite(*reg) || *reg < 0)) throw InvalidInput("model addition: option reg must be finite and >= 0");
}

void DirectUpdateOptions::validate() const {
  if (reg && (!std::isfinite(*reg) || *reg < 0)) throw InvalidInput("direct update: option reg must be finite and >= 0");
}

const char* to_string(Optimizer o) {
  switch (o) {
    case Optimizer::NelderMead:
      return "neldermead";
    case Optimizer::Sbplx:
      return "sbplx";
    case Optimizer::Bobyqa:
      return "bobyqa";
    case Optimizer::Lbfgs:
      return "lbfgs";
  }
  return "unknown";
}

Optimizer optimizer_from_string(const std::string& name) {
  for (Optimizer o : {Optimizer::NelderMead, Optimizer::Sbplx, Optimizer::Bobyqa, Optimizer::Lbfgs}) {
    if (name == to_string(o)) return o;
  }
  throw InvalidInput("unknown optimizer '" + name + "' (expected neldermead, sbplx, bobyqa or lbfgs)");
}

// ---- eq. 13 -----------------------------------------------------------------------------------

namespace {

// Eq. 13 over targets whose frames are constant and were validated once: the optimiser's inner
// loop, free of per-evaluation validation.
class Eq13Targets {
 public:
  Eq13Targets(const std::vector<Demonstration>& targets, Eigen::Index K) {
    for (const auto& d : targets) {
      demos_.push_back(&d);
      std::vector<Frame> f;
      bool constant = true;
      for (const auto& track : d.frames) {
        constant = constant && track.is_constant();
        f.push_back(track.samples.front());
      }
      if (constant) {
        fast_.push_back(std::make_unique<detail::ConstantFramesMean>(f, d.t, K));
      } else {
        fast_.push_back(nullptr);  // time-varying frames take the general path
      }
    }
  }
  double operator()(const Model& model) const {
    double f = 0.0;
    for (std::size_t m = 0; m < demos_.size(); ++m) {
      const Demonstration& d = *demos_[m];
      if (fast_[m]) {
        f += ((*fast_[m])(model) - d.y).rowwise().squaredNorm().sum() /
             static_cast<double>(d.samples());
      } else {
        ReproduceOptions ro;
        ro.covariance = false;
        f += (reproduce(model, d.frames, d.t, ro).mean - d.y).rowwise().squaredNorm().sum() /
             static_cast<double>(d.samples());
      }
    }
    return f;
  }

 private:
  std::vector<const Demonstration*> demos_;
  std::vector<std::unique_ptr<detail::ConstantFramesMean>> fast_;
};

}  // namespace

double eq13_objective(const Model& model, const std::vector<Demonstration>& targets) {
  for (const auto& d : targets) validate_demonstration(d, model.dim(), model.frames());
  return Eq13Targets(targets, model.components())(model);
}

// ---- §4.1 generative --------------------------------------------------------------------------

AddResult add_generative(const Skill& skill, const std::vector<Demonstration>& new_demos,
                         const GenerativeOptions& options) {
  const auto t0 = Clock::now();
  options.validate();
  check_addition(skill, new_demos, "generative", true);
  const FitOptions fo = em_options(skill, options.em, options.reg);
  // eq. 3: the replayed trajectories with their frames, then the new ones.
  std::vector<Demonstration> all = replay(skill, options.smooth);
  all.insert(all.end(), new_demos.begin(), new_demos.end());
  FitResult r = fit(all, fo);
  AddResult out;
  out.report.method = "generative";
  out.report.demos_added = static_cast<int>(new_demos.size());
  out.report.em = r.report;
  auto opts = describe(fo);
  opts.insert(opts.begin(), {"method", std::string("generative")});
  opts.emplace_back("smooth", static_cast<std::int64_t>(options.smooth));
  out.skill = extended(skill, std::move(r.model), r.report, new_demos, total_samples(all), std::move(opts));
  out.report.seconds = seconds_since(t0);
  out.report.message = "refit on " + std::to_string(all.size() - new_demos.size()) +
                       " replayed + " + std::to_string(new_demos.size()) + " new demonstrations: " +
                       r.report.message;
  return out;
}

// ---- §4.2 model addition ----------------------------------------------------------------------

namespace {

// The concatenated model (eq. 6) and the simplification by a mixing matrix (eq. 7-9).
class Simplifier {
 public:
  Simplifier(const Model& existing, const Model& added, double f1)
      : K_(existing.components()), P_(existing.frames()), D_(existing.dim()),
        K12_(existing.components() + added.components()), beta_(K12_), pi_(K_), a_(K12_),
        d_(existing.dim() + 1) {
    beta_.head(existing.components()) = f1 * existing.priors();
    beta_.tail(added.components()) = (1.0 - f1) * added.priors();
    for (Eigen::Index j = 0; j < P_; ++j) {
      for (Eigen::Index i = 0; i < K12_; ++i) {
        const bool old = i < existing.components();
        const Model& m = old ? existing : added;
        const Eigen::Index ii = old ? i : i - existing.components();
        theta_.push_back(m.mu(j, ii));
        xi_.push_back(m.sigma(j, ii));
      }
    }
  }

  Eigen::Index rows() const { return K12_; }
  Eigen::Index cols() const { return K_; }

  // Eq. 7-9 for w ((K1+K2) × K, column-major in `w`). False if a column of w carries no weight
  // (that component would be undefined).
  bool simplify(const double* w, Model& out) const {
    const Eigen::Map<const Eigen::MatrixXd> W(w, K12_, K_);
    pi_.noalias() = W.transpose() * beta_;  // eq. 7
    for (Eigen::Index l = 0; l < K_; ++l) {
      if (!(pi_[l] > 1e-300)) return false;
    }
    out.priors() = pi_ / pi_.sum();  // priors that sum to one, by construction
    for (Eigen::Index l = 0; l < K_; ++l) {
      // Effective weights w_il beta_i / pi_l sum to one for any w >= 0.
      a_ = W.col(l).cwiseProduct(beta_) / pi_[l];
      for (Eigen::Index j = 0; j < P_; ++j) {
        Eigen::VectorXd& mu = out.mu(j, l);
        mu.setZero();
        for (Eigen::Index i = 0; i < K12_; ++i) mu += a_[i] * theta_[idx(j, i)];  // eq. 8
        Eigen::MatrixXd& s = out.sigma(j, l);
        s.setZero();
        for (Eigen::Index i = 0; i < K12_; ++i) {
          if (a_[i] == 0.0) continue;
          // eq. 9, written about the merged mean: sum a_i (Xi_i + (th_i - mu)(th_i - mu)^T).
          d_ = theta_[idx(j, i)] - mu;
          s += a_[i] * xi_[idx(j, i)];
          s.noalias() += a_[i] * d_ * d_.transpose();
        }
        s = 0.5 * (s + s.transpose()).eval();  // exactly symmetric; the outer product is not
      }
    }
    return true;
  }

 private:
  std::size_t idx(Eigen::Index j, Eigen::Index i) const { return static_cast<std::size_t>(j * K12_ + i); }
  Eigen::Index K_, P_, D_, K12_;
  Eigen::VectorXd beta_;
  mutable Eigen::VectorXd pi_, a_, d_;  // workspaces of simplify()
  std::vector<Eigen::VectorXd> theta_;
  std::vector<Eigen::MatrixXd> xi_;
};

struct ObjectiveState {
  const Simplifier* simplifier;
  const Eq13Targets* targets;
  Model work;
  std::vector<double> best_x;
  double best = HUGE_VAL;
  int evaluations = 0;
  Clock::time_point start;
  double last_report = 0.0;
  const AdditionProgress* progress;
  double penalty = 1e30;

  double eval(const double* x, std::size_t n) {
    ++evaluations;
    double f = penalty;
    if (simplifier->simplify(x, work)) {
      try {
        f = (*targets)(work);
      } catch (const NumericalError&) {
        f = penalty;
      }
      if (!std::isfinite(f)) f = penalty;
    }
    if (f < best) {
      best = f;
      best_x.assign(x, x + n);
    }
    if (progress != nullptr && *progress) {
      const double s = seconds_since(start);
      if (s > 1.0 && s - last_report > 0.5) {
        last_report = s;
        (*progress)(evaluations, best, s);
      }
    }
    return f;
  }
};

double nlopt_objective(unsigned n, const double* x, double* grad, void* data) {
  auto* st = static_cast<ObjectiveState*>(data);
  const double f = st->eval(x, n);
  if (grad != nullptr) {
    // Forward differences, step scaled to the variable (w in [0, 1]).
    std::vector<double> xp(x, x + n);
    for (unsigned k = 0; k < n; ++k) {
      const double h = 1e-7 * std::max(1.0, std::abs(x[k]));
      const double keep = xp[k];
      xp[k] = keep + h <= 1.0 ? keep + h : keep - h;
      const double step = xp[k] - keep;
      grad[k] = (st->eval(xp.data(), n) - f) / step;
      xp[k] = keep;
    }
  }
  return f;
}

nlopt::algorithm nlopt_algorithm(Optimizer o) {
  switch (o) {
    case Optimizer::NelderMead:
      return nlopt::LN_NELDERMEAD;
    case Optimizer::Sbplx:
      return nlopt::LN_SBPLX;
    case Optimizer::Bobyqa:
      return nlopt::LN_BOBYQA;
    case Optimizer::Lbfgs:
      return nlopt::LD_LBFGS;
  }
  return nlopt::LN_BOBYQA;
}

}  // namespace

AddResult add_by_model_addition(const Skill& skill, const std::vector<Demonstration>& new_demos,
                                const ModelAdditionOptions& options) {
  const auto t0 = Clock::now();
  options.validate();
  check_addition(skill, new_demos, "model addition", true);
  const Eigen::Index K = skill.model.components();

  // Step 1: the model of the new demonstrations (time-based init + EM), K components.
  const FitOptions fo = em_options(skill, options.em, options.reg);
  const FitResult added = fit(new_demos, fo);

  // Eq. 13 targets: the existing model's reproductions of the remembered demonstrations, and the
  // new demonstrations themselves.
  std::vector<Demonstration> targets = replay(skill, 1);
  targets.insert(targets.end(), new_demos.begin(), new_demos.end());

  // Steps 2-3: concatenate (eq. 6) and simplify (eq. 7-9) by optimising w from eq. 12.
  const Simplifier simplifier(skill.model, added.model, options.f1);
  const auto n = static_cast<std::size_t>(simplifier.rows() * simplifier.cols());
  std::vector<double> x(n, 0.0);
  for (Eigen::Index l = 0; l < K; ++l) {
    x[static_cast<std::size_t>(l * simplifier.rows() + l)] = options.w0;      // w0 I (existing)
    x[static_cast<std::size_t>(l * simplifier.rows() + K + l)] = options.w0;  // w0 I (new)
  }
  const Eq13Targets eq13(targets, K);
  ObjectiveState st{&simplifier, &eq13, Model(K, skill.model.frames(), skill.model.dim()),
                    {}, HUGE_VAL, 0, t0, 0.0, &options.progress, 1e30};
  const double f_before = st.eval(x.data(), n);
  st.penalty = std::max(1e30, 1e6 * f_before);

  nlopt::opt opt(nlopt_algorithm(options.optimizer), static_cast<unsigned>(n));
  opt.set_lower_bounds(std::vector<double>(n, 0.0));
  opt.set_upper_bounds(std::vector<double>(n, 1.0));
  opt.set_min_objective(nlopt_objective, &st);
  opt.set_maxeval(options.max_evaluations);
  opt.set_ftol_rel(options.ftol_rel);
  opt.set_xtol_rel(options.xtol_rel);
  if (options.optimizer != Optimizer::Lbfgs) opt.set_initial_step(std::vector<double>(n, 0.1));
  double fmin = f_before;
  std::string stop;
  bool converged = true;
  try {
    const nlopt::result r = opt.optimize(x, fmin);
    if (r == nlopt::MAXEVAL_REACHED || st.evaluations >= options.max_evaluations) {
      converged = false;
      stop = "evaluation budget of " + std::to_string(options.max_evaluations) +
             " reached before convergence; returning the best point found";
    } else {
      stop = r == nlopt::FTOL_REACHED ? "converged (ftol)" : r == nlopt::XTOL_REACHED ? "converged (xtol)" : "converged";
    }
  } catch (const nlopt::roundoff_limited&) {
    stop = "stopped by round-off; returning the best point found";
  } catch (const std::exception& e) {
    converged = false;
    stop = std::string("optimizer failed (") + e.what() + "); returning the best point found";
  }
  if (st.evaluations > options.max_evaluations) converged = false;

  Model result(K, skill.model.frames(), skill.model.dim());
  if (st.best_x.empty() || !simplifier.simplify(st.best_x.data(), result)) {
    throw NumericalError("model addition: no valid mixing matrix found");
  }
  result.validate("model addition result");

  AddResult out;
  AddReport& rep = out.report;
  rep.method = "addition";
  rep.demos_added = static_cast<int>(new_demos.size());
  rep.objective_before = f_before;
  rep.objective_after = st.best;
  rep.evaluations = st.evaluations;
  rep.converged = converged;
  rep.em = added.report;
  rep.message = std::string(to_string(options.optimizer)) + ": eq. 13 " + std::to_string(f_before) +
                " -> " + std::to_string(st.best) + " in " + std::to_string(st.evaluations) +
                " evaluations; " + stop;

  FitReport fr;
  fr.iterations = st.evaluations;
  fr.converged = converged;
  fr.stop = converged ? StopReason::Converged : StopReason::MaxIterations;
  fr.reg = fo.reg;
  fr.loglik = mean_log_likelihood(to_local(new_demos), result);
  fr.message = "model addition (" + rep.message + "); loglik is that of the added demonstrations";
  std::vector<std::pair<std::string, OptionValue>> opts = {
      {"method", std::string("addition")}, {"f1", options.f1}, {"w0", options.w0},
      {"optimizer", std::string(to_string(options.optimizer))},
      {"max_evaluations", static_cast<std::int64_t>(options.max_evaluations)},
      {"ftol_rel", options.ftol_rel}, {"xtol_rel", options.xtol_rel}, {"reg", fo.reg}};
  out.skill = extended(skill, std::move(result), std::move(fr), new_demos,
                       skill.memory.sample_count + total_samples(new_demos), std::move(opts));
  rep.seconds = seconds_since(t0);
  return out;
}

// ---- §4.3 direct update -----------------------------------------------------------------------

AddResult add_by_direct_update(const Skill& skill, const std::vector<Demonstration>& new_demos,
                               const DirectUpdateOptions& options) {
  const auto t0 = Clock::now();
  options.validate();
  check_addition(skill, new_demos, "direct update", false);
  const FitOptions fo = em_options(skill, options.em, options.reg);
  fo.validate();
  const Model& old = skill.model;
  const Eigen::Index K = old.components(), P = old.frames(), var = old.dim() + 1;
  const double N_old = static_cast<double>(skill.memory.sample_count);
  const Eigen::VectorXd E = N_old * old.priors();  // eq. 14

  const LocalData data = to_local(new_demos);
  const double N_new = static_cast<double>(data.N);
  Model cur = initialise(data, K, fo.init);  // step 2: time-based init on the new data
  Eigen::MatrixXd h;
  Eigen::MatrixXd diff(data.N, var);
  Eigen::VectorXd g(data.N);

  FitReport rep = detail::iterate(fo, [&] {
    const double ll = responsibilities(data, cur, h);  // eq. 15 with the current estimate
    for (Eigen::Index i = 0; i < K; ++i) {
      const double En = h.col(i).sum();  // eq. 16: E~_i
      const double Et = E[i] + En;
      cur.priors()[i] = Et / (N_old + N_new);
      g = h.col(i);
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto& X = data.X[static_cast<std::size_t>(j)];
        // Updated mean: old statistics weighted by E_i plus the new data in frame j.
        const Eigen::VectorXd mu = (E[i] * old.mu(j, i) + X.transpose() * g) / Et;
        // s1: the old scatter moved to the updated mean; s2: the new data's scatter about it.
        const Eigen::VectorXd dm = old.mu(j, i) - mu;
        Eigen::MatrixXd s = E[i] * (old.sigma(j, i) + dm * dm.transpose());
        diff.noalias() = X.rowwise() - mu.transpose();
        for (Eigen::Index a = 0; a < var; ++a) {
          for (Eigen::Index b = a; b < var; ++b) {
            const double v = (diff.col(a).array() * diff.col(b).array() * g.array()).sum();
            s(a, b) += v;
            if (b != a) s(b, a) += v;
          }
        }
        cur.mu(j, i) = mu;
        cur.sigma(j, i) = s / Et;
        cur.sigma(j, i).diagonal().array() += fo.reg;
      }
    }
    cur.priors() /= cur.priors().sum();
    return ll;
  });
  rep.loglik = mean_log_likelihood(data, cur);
  rep.message = "direct update on " + std::to_string(data.N) + " new samples: " + rep.message +
                "; loglik is that of the added demonstrations";
  cur.validate("direct update result");

  AddResult out;
  out.report.method = "direct";
  out.report.demos_added = static_cast<int>(new_demos.size());
  out.report.em = rep;
  out.report.message = rep.message;
  auto opts = describe(fo);
  opts.insert(opts.begin(), {"method", std::string("direct")});
  out.skill = extended(skill, std::move(cur), rep, new_demos,
                       skill.memory.sample_count + data.N, std::move(opts));
  out.report.seconds = seconds_since(t0);
  return out;
}

// ---- batch ------------------------------------------------------------------------------------

AddResult batch_refit(const std::vector<Demonstration>& old_demos,
                      const std::vector<Demonstration>& new_demos, const FitOptions& options) {
  const auto t0 = Clock::now();
  std::vector<Demonstration> all = old_demos;
  all.insert(all.end(), new_demos.begin(), new_demos.end());
  AddResult out;
  out.skill = fit_skill(all, options);
  out.skill.history.back().op = "batch";
  out.report.method = "batch";
  out.report.demos_added = static_cast<int>(new_demos.size());
  out.report.em = out.skill.fit;
  out.report.message = "batch re-estimate on " + std::to_string(all.size()) + " demonstrations: " + out.skill.fit.message;
  out.report.seconds = seconds_since(t0);
  return out;
}

}  // namespace tpgmm
