// §4.2 model addition: fit the new demonstrations, concatenate (eq. 6), simplify back to K
// components by a mixing matrix (eq. 7-9) that minimises eq. 13 from eq. 12's start; with grow
// (opt-in), also to K + 1 .. K + K_new components, the lowest BIC on the replayed + new data kept.

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <exception>
#include <nlopt.hpp>
#include <random>
#include <type_traits>

#include "../incremental_detail.hpp"
#include "driver.hpp"
#include "eq13.hpp"
#include "eq13_manifold.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/model_selection.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm {

using detail::Clock;
using detail::Eq13Gradient;
using detail::Eq13Targets;
using detail::seconds_since;
using detail::Simplifier;

void ModelAdditionOptions::validate() const {
  if (!(f1 > 0.0 && f1 < 1.0)) {
    throw InvalidInput("model addition: option f1 must be in (0, 1) (got " + std::to_string(f1) +
                       ")");
  }
  if (!(w0 > 0.0 && w0 <= 1.0)) throw InvalidInput("model addition: option w0 must be in (0, 1]");
  if (max_evaluations < 1)
    throw InvalidInput("model addition: option max_evaluations must be at least 1");
  if (!(ftol_rel >= 0.0) || !(xtol_rel >= 0.0))
    throw InvalidInput("model addition: tolerances must be >= 0");
  if (reg && (!std::isfinite(*reg) || *reg < 0))
    throw InvalidInput("model addition: option reg must be finite and >= 0");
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
  for (Optimizer o :
       {Optimizer::NelderMead, Optimizer::Sbplx, Optimizer::Bobyqa, Optimizer::Lbfgs}) {
    if (name == to_string(o)) return o;
  }
  throw InvalidInput("unknown optimizer '" + name +
                     "' (expected neldermead, sbplx, bobyqa or lbfgs)");
}

namespace {

// What eq. 13 is made of in each geometry: the simplification (eq. 7-9), the objective over
// the targets and its gradient with respect to the mixing matrix (reverse mode: Eq13Gradient
// exactly; ManifoldEq13Gradient exactly too, through the adjoints of the manifold GMR, of the
// products and of the merges' Karcher means).
template <class M>
struct Eq13Of;
template <>
struct Eq13Of<Model> {
  using Simplifier = detail::Simplifier;
  using Targets = Eq13Targets;
  using Gradient = Eq13Gradient;
  static Targets targets(const std::vector<Demonstration>& t, const Model&, Eigen::Index K) {
    return Targets(t, K);
  }
  static Model blank(const Model& like, Eigen::Index K) {
    return Model(K, like.frames(), like.dim());
  }
  static double value(const Targets& t, const Model& m) { return t(m); }
};
template <>
struct Eq13Of<ManifoldModel> {
  using Simplifier = detail::ManifoldSimplifier;
  using Targets = detail::ManifoldEq13Targets;
  using Gradient = detail::ManifoldEq13Gradient;
  static Targets targets(const std::vector<Demonstration>& t, const ManifoldModel& like,
                         Eigen::Index) {
    return Targets(t, like.space());
  }
  static ManifoldModel blank(const ManifoldModel& like, Eigen::Index K) {
    return ManifoldModel(like.space(), K, like.frames());
  }
  // The reproduction checks the model it is given: a simplified model it refuses (InvalidInput: a
  // covariance not positive definite in rounding) is a point the optimiser must leave, so it
  // scores HUGE_VAL (the optimiser's penalty).
  static double value(const Targets& t, const ManifoldModel& m) {
    try {
      return t(m);
    } catch (const InvalidInput&) {
      return HUGE_VAL;
    }
  }
};

template <class M>
struct ObjectiveState {
  const typename Eq13Of<M>::Simplifier* simplifier;
  const typename Eq13Of<M>::Targets* targets;
  const typename Eq13Of<M>::Gradient* gradient;  // lbfgs's (constant and time-varying frames)
  M work;
  std::vector<double> best_x;
  double best = HUGE_VAL;
  int evaluations = 0;
  Clock::time_point start;
  double last_report = 0.0;
  const AdditionProgress* progress;
  double penalty = 1e30;
  double progress_after = 1.0, progress_every = 0.5;
  std::exception_ptr stopped;  // what the progress hook threw: the caller's cancellation

  double eval(const double* x, std::size_t n) {
    ++evaluations;
    double f = penalty;
    if (simplifier->simplify(x, work)) {
      try {
        f = Eq13Of<M>::value(*targets, work);
      } catch (const NumericalError&) {
        f = penalty;
      }
      if (!std::isfinite(f)) f = penalty;
    }
    if (f < best) {
      best = f;
      best_x.assign(x, x + n);
    }
    report();
    return f;
  }

  // The progress hook, after progress_after seconds at most once every progress_every seconds:
  // called from both the derivative-free and the gradient path (every optimiser reports). When
  // the hook throws (cancellation: Ctrl-C in Python, a caller's stop), the exception is kept,
  // NLopt is stopped, and add_by_model_addition rethrows it.
  void report() {
    if (progress != nullptr && *progress && !stopped) {
      const double s = seconds_since(start);
      if (s >= progress_after && s - last_report >= progress_every) {
        last_report = s;
        try {
          (*progress)(evaluations, best, s);
        } catch (...) {
          stopped = std::current_exception();
          throw nlopt::forced_stop();
        }
      }
    }
  }
};

template <class M>
double nlopt_objective(unsigned n, const double* x, double* grad, void* data) {
  auto* st = static_cast<ObjectiveState<M>*>(data);
  if (grad == nullptr) return st->eval(x, n);
  double f = st->penalty;
  ++st->evaluations;
  if (!(*st->gradient)(x, st->work, f, grad) || !std::isfinite(f)) {
    f = st->penalty;
    for (unsigned k = 0; k < n; ++k) grad[k] = 0.0;
  }
  if (f < st->best) {
    st->best = f;
    st->best_x.assign(x, x + n);
  }
  st->report();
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

namespace {

FitResult fit_of(const Model&, const std::vector<Demonstration>& d, const FitOptions& fo) {
  return fit(d, fo);
}
ManifoldFitResult fit_of(const ManifoldModel&, const std::vector<Demonstration>& d,
                         const FitOptions& fo) {
  return fit_riemannian(d, fo);
}

template <class M>
double gradient_error(const BasicSkill<M>& skill, const std::vector<Demonstration>& new_demos,
                      std::uint64_t seed) {
  using Of = Eq13Of<M>;
  FitOptions fo;
  fo.K = skill.model.components();
  fo.reg = skill.fit.reg;
  const auto added = fit_of(skill.model, new_demos, fo);
  std::vector<Demonstration> targets = detail::replay(skill, 1);
  targets.insert(targets.end(), new_demos.begin(), new_demos.end());
  const typename Of::Simplifier simplifier(skill.model, added.model, 0.5);
  const typename Of::Gradient gradient(simplifier, targets);
  const typename Of::Targets value = Of::targets(targets, skill.model, fo.K);
  const auto n = static_cast<std::size_t>(simplifier.rows() * simplifier.cols());
  std::mt19937_64 rng(seed);
  std::vector<double> w(n), grad(n);
  for (auto& v : w) v = 0.05 + 0.9 * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  M work = Of::blank(skill.model, fo.K);
  double f = 0.0;
  if (!gradient(w.data(), work, f, grad.data())) throw NumericalError("gradient check: invalid w");
  if (!(std::abs(f - Of::value(value, work)) <= 1e-12 * std::abs(f)))
    throw NumericalError("gradient check: the gradient's eq. 13 is not the value's");
  double worst = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double h = 1e-6, keep = w[k];
    double fp = 0.0, fm = 0.0;
    w[k] = keep + h;
    gradient(w.data(), work, fp, nullptr);
    w[k] = keep - h;
    gradient(w.data(), work, fm, nullptr);
    w[k] = keep;
    const double fd = (fp - fm) / (2.0 * h);
    worst = std::max(worst, std::abs(grad[k] - fd) / std::max(1.0, std::abs(fd)));
  }
  return worst;
}

}  // namespace

double detail::eq13_gradient_error(const Skill& skill, const std::vector<Demonstration>& new_demos,
                                   std::uint64_t seed) {
  return gradient_error(skill, new_demos, seed);
}

double detail::eq13_gradient_error(const RiemannianSkill& skill,
                                   const std::vector<Demonstration>& new_demos,
                                   std::uint64_t seed) {
  return gradient_error(skill, new_demos, seed);
}

namespace {

// One simplification of the concatenated model to Kout components: eq. 13 minimised over the
// mixing matrix from x (the start), by the options' optimiser.
template <class M>
struct Simplified {
  M model;
  Eq13Report eq;
  std::string stop;
  std::vector<double> w;  // the mixing matrix of `model` (the best point found)
};

template <class M>
Simplified<M> simplify_by_eq13(const BasicSkill<M>& skill, const M& added,
                               const std::vector<Demonstration>& targets, Eigen::Index Kout,
                               std::vector<double> x, const ModelAdditionOptions& options,
                               Clock::time_point t0) {
  using Of = Eq13Of<M>;
  const typename Of::Simplifier simplifier(skill.model, added, options.f1, Kout);
  const auto n = static_cast<std::size_t>(simplifier.rows() * simplifier.cols());
  const typename Of::Targets eq13 = Of::targets(targets, skill.model, Kout);
  const typename Of::Gradient gradient(simplifier, targets);
  ObjectiveState<M> st{&simplifier,
                       &eq13,
                       &gradient,
                       Of::blank(skill.model, Kout),
                       {},
                       HUGE_VAL,
                       0,
                       t0,
                       0.0,
                       &options.progress,
                       1e30,
                       options.progress_after,
                       options.progress_every,
                       nullptr};
  const double f_before = st.eval(x.data(), n);
  st.penalty = std::max(1e30, 1e6 * f_before);

  nlopt::opt opt(nlopt_algorithm(options.optimizer), static_cast<unsigned>(n));
  opt.set_lower_bounds(std::vector<double>(n, 0.0));
  opt.set_upper_bounds(std::vector<double>(n, 1.0));
  opt.set_min_objective(nlopt_objective<M>, &st);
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
      stop = r == nlopt::FTOL_REACHED   ? "converged (ftol)"
             : r == nlopt::XTOL_REACHED ? "converged (xtol)"
                                        : "converged";
    }
  } catch (const nlopt::roundoff_limited&) {
    stop = "stopped by round-off; returning the best point found";
  } catch (const std::exception& e) {
    if (st.stopped) std::rethrow_exception(st.stopped);  // cancelled by the caller
    converged = false;
    stop = std::string("optimizer failed (") + e.what() + "); returning the best point found";
  }
  if (st.stopped) std::rethrow_exception(st.stopped);
  if (st.evaluations > options.max_evaluations) converged = false;

  Simplified<M> out{Of::blank(skill.model, Kout), {}, std::move(stop), st.best_x};
  if (st.best_x.empty() || !simplifier.simplify(st.best_x.data(), out.model)) {
    throw NumericalError("model addition: no valid mixing matrix found");
  }
  out.model.validate("model addition result");
  out.eq.optimizer = to_string(options.optimizer);
  out.eq.before = f_before;
  out.eq.after = st.best;
  out.eq.evaluations = st.evaluations;
  out.eq.converged = converged;
  return out;
}

// KL(N(m0, S0) || N(m1, S1)) in closed form.
double kl_divergence(const Eigen::VectorXd& m0, const Eigen::MatrixXd& S0,
                     const Eigen::VectorXd& m1, const Eigen::MatrixXd& S1) {
  const Eigen::LLT<Eigen::MatrixXd> l0(S0), l1(S1);
  const auto d = static_cast<double>(m0.size());
  const Eigen::VectorXd dm = m1 - m0;
  const double logdet0 = 2.0 * l0.matrixL().toDenseMatrix().diagonal().array().log().sum();
  const double logdet1 = 2.0 * l1.matrixL().toDenseMatrix().diagonal().array().log().sum();
  return 0.5 * (l1.solve(S0).trace() + dm.dot(l1.solve(dm)) - d + logdet1 - logdet0);
}

// The divergence --grow ranks by between component i of `a` and component k of `b` in frame j:
// KL of the two Gaussians. On the manifold both are taken in the tangent space at b's mean: a's
// mean as Log_{mu_b}(mu_a), its covariance transported there (on Euclidean parts this is the
// Euclidean KL exactly).
double component_divergence(const Model& a, Eigen::Index i, const Model& b, Eigen::Index k,
                            Eigen::Index j) {
  return kl_divergence(a.mu(j, i), a.sigma(j, i), b.mu(j, k), b.sigma(j, k));
}
double component_divergence(const ManifoldModel& a, Eigen::Index i, const ManifoldModel& b,
                            Eigen::Index k, Eigen::Index j) {
  const manifold::StateSpace S(a.space());
  Eigen::VectorXd u(S.tangent());
  S.log(b.mu(j, k), a.mu(j, i), u);
  const Eigen::MatrixXd C =
      riemannian_detail::transported(S, a.mu(j, i), b.mu(j, k), a.sigma(j, i));
  return kl_divergence(u, C, Eigen::VectorXd::Zero(S.tangent()), b.sigma(j, k));
}

// The new components in the order --grow keeps them: farthest first from every existing
// component, the distance of new component i to existing component k being the KL divergence of
// their products over the frames (the sum of the per-frame divergences); ties keep the index order.
template <class M>
std::vector<Eigen::Index> novelty_order(const M& existing, const M& added) {
  const Eigen::Index K = existing.components(), Kn = added.components();
  std::vector<double> novelty(static_cast<std::size_t>(Kn));
  for (Eigen::Index i = 0; i < Kn; ++i) {
    double nearest = HUGE_VAL;
    for (Eigen::Index k = 0; k < K; ++k) {
      double d = 0.0;
      for (Eigen::Index j = 0; j < existing.frames(); ++j)
        d += component_divergence(added, i, existing, k, j);
      nearest = std::min(nearest, d);
    }
    novelty[static_cast<std::size_t>(i)] = nearest;
  }
  std::vector<Eigen::Index> order(static_cast<std::size_t>(Kn));
  for (Eigen::Index i = 0; i < Kn; ++i) order[static_cast<std::size_t>(i)] = i;
  std::stable_sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) {
    return novelty[static_cast<std::size_t>(a)] > novelty[static_cast<std::size_t>(b)];
  });
  return order;
}

// Eq. 12's start for K + kept.size() columns: w0 on old component l and new component l in
// column l (w0 [I; I]), except that a kept new component is alone, with w0, in a column of its own.
std::vector<double> start_point(Eigen::Index K, Eigen::Index Kn,
                                const std::vector<Eigen::Index>& kept, double w0) {
  const Eigen::Index rows = K + Kn, cols = K + static_cast<Eigen::Index>(kept.size());
  std::vector<double> x(static_cast<std::size_t>(rows * cols), 0.0);
  auto at = [&](Eigen::Index r, Eigen::Index c) -> double& {
    return x[static_cast<std::size_t>(c * rows + r)];
  };
  for (Eigen::Index l = 0; l < K; ++l) {
    at(l, l) = w0;  // existing
    if (l < Kn && std::find(kept.begin(), kept.end(), l) == kept.end()) at(K + l, l) = w0;  // new
  }
  for (std::size_t c = 0; c < kept.size(); ++c)
    at(K + kept[c], K + static_cast<Eigen::Index>(c)) = w0;
  return x;
}

// The geometry's EM and log-likelihood.
FitResult fit_new(const Model&, const ValidatedDemonstrations& d, const FitOptions& fo) {
  return fit(d, fo);
}
ManifoldFitResult fit_new(const ManifoldModel&, const ValidatedDemonstrations& d,
                          const FitOptions& fo) {
  return fit_riemannian(d, fo);
}
double loglik_of(const Model& m, const ValidatedDemonstrations& d) {
  return mean_log_likelihood(to_local(d), m);
}
double loglik_of(const ManifoldModel& m, const ValidatedDemonstrations& d) {
  return mean_log_likelihood_riemannian(m, d);
}
// --grow's BIC over the replayed + new data, and the dimension parameter_count counts (1 + that
// per Gaussian): D, or the manifold's tangent d.
double grow_loglik(const Model& m, const std::vector<Demonstration>& d) {
  return mean_log_likelihood(to_local(d), m);
}
double grow_loglik(const ManifoldModel& m, const std::vector<Demonstration>& d) {
  return mean_log_likelihood_riemannian(m, d);
}
Eigen::Index gaussian_dim(const Model& m) { return m.dim(); }
Eigen::Index gaussian_dim(const ManifoldModel& m) {
  return manifold::StateSpace(m.space()).tangent() - 1;
}

// The technique's estimation (the driver does the rest), in both geometries: on the manifold
// the new demonstrations' model is the Riemannian EM's, the simplification ManifoldSimplifier's
// and eq. 13 the manifold GMR's with ManifoldEq13Gradient. With `end`
// (Euclidean), also the end point of the K-component simplification: w, eq. 13 and its exact
// gradient there (the tests' stationarity check, detail::model_addition_end_point).
template <class M>
detail::Outcome<M> model_addition_outcome(const BasicSkill<M>& skill,
                                          const ValidatedDemonstrations& new_demos,
                                          const ModelAdditionOptions& options, Clock::time_point t0,
                                          detail::Eq13EndPoint* end) {
  constexpr bool euclidean = std::is_same_v<M, Model>;
  const Eigen::Index K = skill.model.components();

  // Step 1: the model of the new demonstrations (time-based init + EM), K components.
  const FitOptions fo = detail::em_options(skill, options.em, options.reg);
  const auto added = fit_new(skill.model, new_demos, fo);

  // Eq. 13 targets: the existing model's reproductions of the remembered demonstrations,
  // and the new demonstrations themselves.
  std::vector<Demonstration> targets = detail::replay(skill, 1);
  targets.insert(targets.end(), new_demos.begin(), new_demos.end());

  // Steps 2-3: concatenate (eq. 6) and simplify (eq. 7-9) by optimising w from eq. 12.
  Simplified<M> best = simplify_by_eq13(skill, added.model, targets, K,
                                        start_point(K, K, {}, options.w0), options, t0);
  if constexpr (euclidean) {
    if (end != nullptr) {
      const Simplifier simplifier(skill.model, added.model, options.f1, K);
      const Eq13Gradient gradient(simplifier, targets);
      Model work(K, skill.model.frames(), skill.model.dim());
      end->w = best.w;
      end->gradient.assign(best.w.size(), 0.0);
      if (!gradient(end->w.data(), work, end->objective, end->gradient.data()))
        throw NumericalError("model addition: the end point's mixing matrix is invalid");
    }
  }

  // --grow: K' = K .. K + K_new, the lowest BIC on the replayed + new data (on the manifold its
  // log-likelihood and 1 + d tangent dimensions per Gaussian, as -k auto counts them).
  std::optional<GrowReport> grow;
  if (options.grow) {
    GrowReport g;
    g.K_before = K;
    const Eigen::Index N = detail::total_samples(targets);
    g.samples = N;
    const Eigen::Index Kn = added.model.components(), P = skill.model.frames(),
                       D = gaussian_dim(skill.model);
    auto candidate = [&](const Simplified<M>& s) {
      KCandidate c;
      c.K = s.model.components();
      c.parameters = parameter_count(c.K, P, D);
      c.loglik = grow_loglik(s.model, targets);
      c.bic = tpgmm::bic(c.loglik, N, c.parameters);
      c.iterations = s.eq.evaluations;
      return c;
    };
    g.candidates.push_back(candidate(best));
    double lowest = g.candidates.back().bic;
    g.K_after = K;
    const std::vector<Eigen::Index> order = novelty_order(skill.model, added.model);
    for (Eigen::Index m = 1; m <= Kn; ++m) {
      const std::vector<Eigen::Index> kept(order.begin(), order.begin() + m);
      try {
        Simplified<M> s = simplify_by_eq13(skill, added.model, targets, K + m,
                                           start_point(K, Kn, kept, options.w0), options, t0);
        KCandidate c = candidate(s);
        if (std::isfinite(c.bic) && c.bic < lowest) {  // ties keep the smaller K'
          lowest = c.bic;
          g.K_after = K + m;
          best = std::move(s);
        }
        g.candidates.push_back(std::move(c));
      } catch (const NumericalError& e) {
        KCandidate c;
        c.K = K + m;
        c.parameters = parameter_count(c.K, P, D);
        c.failed = e.what();
        g.candidates.push_back(std::move(c));
      }
    }
    grow = std::move(g);
  }
  M result = std::move(best.model);
  const Eq13Report& eq = best.eq;
  const bool converged = eq.converged;

  detail::Outcome<M> o;
  AddReport& rep = o.report;
  rep.eq13 = eq;
  rep.em = added.report;
  rep.message = std::string(to_string(options.optimizer)) + ": eq. 13 " +
                std::to_string(eq.before) + " -> " + std::to_string(eq.after) + " in " +
                std::to_string(eq.evaluations) + " evaluations; " + best.stop;
  rep.summary = "eq. 13 objective " + std::to_string(eq.before) + " -> " +
                std::to_string(eq.after) + " in " + std::to_string(eq.evaluations) +
                " evaluations (" +
                (converged ? "converged" : "budget reached, best point returned") + ")";
  if (grow) {
    rep.summary += "; grow: K " + std::to_string(grow->K_before) + " -> " +
                   std::to_string(grow->K_after) +
                   " by BIC over K' = " + std::to_string(grow->K_before) + ".." +
                   std::to_string(grow->candidates.back().K) +
                   " (N = " + std::to_string(grow->samples) + " replayed + new samples)";
    rep.grow = grow;
  }

  // The skill's fit report is that of an estimation by optimisation, not EM: no EM
  // iterations (the evaluations are in the history's report), the log-likelihood of the
  // added demonstrations under the result.
  FitReport fr;
  fr.iterations = 0;
  fr.converged = converged;
  fr.stop = converged ? StopReason::Converged : StopReason::MaxIterations;
  fr.reg = fo.reg;
  fr.loglik = loglik_of(result, new_demos);
  fr.message = "model addition (" + rep.message + "); loglik is that of the added demonstrations";
  o.fit = std::move(fr);
  o.options = {{"method", std::string("addition")},
               {"f1", options.f1},
               {"w0", options.w0},
               {"optimizer", std::string(to_string(options.optimizer))},
               {"max_evaluations", static_cast<std::int64_t>(options.max_evaluations)},
               {"ftol_rel", options.ftol_rel},
               {"xtol_rel", options.xtol_rel},
               {"reg", fo.reg}};
  if (grow) {
    o.options.emplace_back("grow", true);
    o.options.emplace_back("K_before", static_cast<std::int64_t>(grow->K_before));
    o.options.emplace_back("K_after", static_cast<std::int64_t>(grow->K_after));
  }
  o.sample_count = skill.memory.sample_count + detail::total_samples(new_demos);
  o.model = std::move(result);
  return o;
}

// The technique for a plain list or a validated set (NewDemonstrations), in either geometry: the
// public add_by_model_addition and the registry's entries.
template <class M>
BasicAddResult<M> model_addition(const BasicSkill<M>& skill, const NewDemonstrations& new_demos,
                                 const ModelAdditionOptions& options) {
  const auto t0 = Clock::now();
  return detail::drive<M>(
      skill, new_demos, "addition", "model addition", MemoryNeed::Demos,
      [&] { options.validate(); },
      [&](const BasicSkill<M>& s, const ValidatedDemonstrations& d) {
        return model_addition_outcome(s, d, options, t0, nullptr);
      });
}

// The stopping tolerance on a riemannian skill when none is given (measured on the sleeve with
// lbfgs, docs/ALGORITHMS.md model addition step 7): 1e-8, the Euclidean default, takes 1.2-3.3x
// the time of 1e-5 (3.9 / 3.0 s adding demo05, 3.9 / 1.2 s demo09-11 together) for an eq. 13
// 0-7 % lower, with the added orientations' mean angle 8.00 against 8.13 deg (demo05-08) but
// 13.37 against 12.32 deg (demo09-11).
constexpr double kManifoldFtolRel = 1e-5;

// The registry's options read into ModelAdditionOptions; `optimizer` and `ftol_rel` when none is
// given.
ModelAdditionOptions read_options(const AddSettings& s, Optimizer optimizer, double ftol_rel) {
  ModelAdditionOptions o;
  o.ftol_rel = ftol_rel;
  o.f1 = detail::option_double(s, "f1", o.f1);
  o.w0 = detail::option_double(s, "w0", o.w0);
  o.optimizer = optimizer_from_string(detail::option_string(s, "optimizer", to_string(optimizer)));
  o.max_evaluations = static_cast<int>(detail::option_int(s, "max_evaluations", o.max_evaluations));
  o.ftol_rel = detail::option_double(s, "ftol_rel", o.ftol_rel);
  o.xtol_rel = detail::option_double(s, "xtol_rel", o.xtol_rel);
  o.grow = detail::option_bool(s, "grow", o.grow);
  o.reg = s.reg;
  o.em = s.em;
  o.progress = s.progress;
  return o;
}

}  // namespace

AddResult add_by_model_addition(const Skill& skill, const std::vector<Demonstration>& new_demos,
                                const ModelAdditionOptions& options) {
  return model_addition(skill, new_demos, options);
}

detail::Eq13EndPoint detail::model_addition_end_point(const Skill& skill,
                                                      const std::vector<Demonstration>& new_demos,
                                                      const ModelAdditionOptions& options) {
  if (options.grow) throw InvalidInput("model_addition_end_point: grow is not supported");
  const auto t0 = Clock::now();
  Eq13EndPoint end;
  end.result = detail::drive<Model>(
      skill, new_demos, "addition", "model addition", MemoryNeed::Demos,
      [&] { options.validate(); },
      [&](const Skill& s, const ValidatedDemonstrations& d) {
        return model_addition_outcome(s, d, options, t0, &end);
      });
  return end;
}

namespace detail {

Technique model_addition_technique() {
  Technique t;
  t.name = "addition";
  t.section = "§4.2";
  t.summary =
      "fit the new demos, concatenate, simplify by optimising the mixing matrix (eq. 6-13); on the "
      "manifold by weighted Karcher means and eq. 13's gradient through the manifold GMR: the "
      "smallest largest orientation error of the riemannian techniques on every sleeve and distant "
      "row and the best mean on two of four (sleeve demos one at a time 5.03 deg against batch's "
      "7.63), in 1.1-1.7 s against under 0.3 s (docs/RESULTS.md)";
  t.needs = MemoryNeed::Demos;
  const ModelAdditionOptions d;
  t.options = {
      {"f1",
       "f1",
       "weight of the existing model in the concatenation (eq. 6)",
       d.f1,
       0.0,
       1.0,
       {},
       {}},
      {"w0", "w0", "initial mixing matrix w0 [I; I] (eq. 12)", d.w0, 0.0, 1.0, {}, {}},
      {"optimizer",
       "optimizer",
       "lbfgs (eq. 13's gradient: exact reverse mode; on a riemannian skill through the manifold "
       "GMR's adjoint), bobyqa, sbplx or neldermead (the paper's)",
       std::string(to_string(d.optimizer)),
       -1e300,
       1e300,
       {"neldermead", "sbplx", "bobyqa", "lbfgs"},
       {}},
      {"max_evaluations",
       "max-evals",
       "evaluation budget of eq. 13",
       static_cast<std::int64_t>(d.max_evaluations),
       1,
       1e15,
       {},
       {}},
      {"ftol_rel",
       "ftol-rel",
       "stop when eq. 13 changes by less than this (relative)",
       d.ftol_rel,
       0.0,
       1e300,
       {},
       kManifoldFtolRel},
      {"xtol_rel",
       "xtol-rel",
       "stop when w changes by less than this (relative)",
       d.xtol_rel,
       0.0,
       1e300,
       {},
       {}},
      {"grow",
       "grow",
       "keep some of the new demonstrations' components: K' = K..2K, the lowest BIC on the "
       "replayed + new data (recorded in the history as K_before, K_after; on a riemannian skill "
       "KL divergences and BIC in the tangent spaces)",
       d.grow,
       -1e300,
       1e300,
       {},
       {}},
  };
  t.run = [](const Skill& skill, const NewDemonstrations& demos, const AddSettings& s) {
    const ModelAdditionOptions d;
    return model_addition(skill, demos, read_options(s, d.optimizer, d.ftol_rel));
  };
  t.run_manifold = [](const RiemannianSkill& skill, const NewDemonstrations& demos,
                      const AddSettings& s) {
    return model_addition(skill, demos,
                          read_options(s, ModelAdditionOptions{}.optimizer, kManifoldFtolRel));
  };
  return t;
}

}  // namespace detail
}  // namespace tpgmm
