// The paper's three incremental techniques (§4) and the batch re-estimate.

#include "tpgmm/incremental.hpp"

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <memory>
#include <nlopt.hpp>
#include <random>
#include <set>

#include "em_loop.hpp"
#include "incremental_detail.hpp"
#include "reproduce_detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/reproduce.hpp"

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

FitOptions em_options(const Skill& skill, const FitOptions& base,
                      const std::optional<double>& reg) {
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
  if (reg && (!std::isfinite(*reg) || *reg < 0))
    throw InvalidInput("generative: option reg must be finite and >= 0");
}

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

void DirectUpdateOptions::validate() const {
  if (reg && (!std::isfinite(*reg) || *reg < 0))
    throw InvalidInput("direct update: option reg must be finite and >= 0");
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
        f += ((*fast_[m])(model)-d.y).rowwise().squaredNorm().sum() /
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
  out.skill =
      extended(skill, std::move(r.model), r.report, new_demos, total_samples(all), std::move(opts));
  out.report.seconds = seconds_since(t0);
  out.report.message = "refit on " + std::to_string(all.size() - new_demos.size()) +
                       " replayed + " + std::to_string(new_demos.size()) +
                       " new demonstrations: " + r.report.message;
  return out;
}

// ---- §4.2 model addition ----------------------------------------------------------------------

namespace {

// The concatenated model (eq. 6) and the simplification by a mixing matrix (eq. 7-9).
class Simplifier {
 public:
  Simplifier(const Model& existing, const Model& added, double f1)
      : K_(existing.components()),
        P_(existing.frames()),
        D_(existing.dim()),
        K12_(existing.components() + added.components()),
        beta_(K12_),
        pi_(K_),
        a_(K12_),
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
  const Eigen::VectorXd& beta() const { return beta_; }
  const Eigen::VectorXd& theta(Eigen::Index j, Eigen::Index i) const { return theta_[idx(j, i)]; }
  const Eigen::MatrixXd& xi(Eigen::Index j, Eigen::Index i) const { return xi_[idx(j, i)]; }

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
  std::size_t idx(Eigen::Index j, Eigen::Index i) const {
    return static_cast<std::size_t>(j * K12_ + i);
  }
  Eigen::Index K_, P_, D_, K12_;
  Eigen::VectorXd beta_;
  mutable Eigen::VectorXd pi_, a_, d_;  // workspaces of simplify()
  std::vector<Eigen::VectorXd> theta_;
  std::vector<Eigen::MatrixXd> xi_;
};

// Eq. 13 and its exact gradient with respect to w, by reverse-mode differentiation through the
// simplification (eq. 7-9), the product of Gaussians (eq. 2) and GMR on time, for targets whose
// frames are constant. Used by the gradient optimizer (lbfgs).
class Eq13Gradient {
 public:
  Eq13Gradient(const Simplifier& simplifier, const std::vector<Demonstration>& targets)
      : s_(simplifier), K_(simplifier.cols()), K12_(simplifier.rows()) {
    for (const auto& d : targets) {
      Target tg;
      tg.t = d.t;
      tg.y = d.y;
      for (const auto& track : d.frames) {
        if (!track.is_constant()) {
          usable_ = false;
          return;
        }
        const Frame& f = track.samples.front();
        const Eigen::Index D = f.A.rows();
        Eigen::MatrixXd A = Eigen::MatrixXd::Zero(D + 1, D + 1);
        A(0, 0) = 1.0;
        A.bottomRightCorner(D, D) = f.A;
        Eigen::VectorXd b = Eigen::VectorXd::Zero(D + 1);
        b.tail(D) = f.b;
        tg.A.push_back(std::move(A));
        tg.b.push_back(std::move(b));
      }
      targets_.push_back(std::move(tg));
    }
  }
  bool usable() const { return usable_; }

  /// f(w) and, into grad (K12 × K, column-major), df/dw. False if w leaves a component undefined
  /// or a covariance not positive definite.
  bool operator()(const double* w, Model& model, double& f, double* grad) const {
    if (!s_.simplify(w, model)) return false;
    const Eigen::Index P = model.frames(), D = model.dim(), var = D + 1;
    std::vector<Eigen::VectorXd> dmu(static_cast<std::size_t>(P * K_), Eigen::VectorXd::Zero(var));
    std::vector<Eigen::MatrixXd> dsig(static_cast<std::size_t>(P * K_),
                                      Eigen::MatrixXd::Zero(var, var));
    Eigen::VectorXd dpn = Eigen::VectorXd::Zero(K_);
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(var, var);
    Eigen::LLT<Eigen::MatrixXd> llt(var);
    f = 0.0;
    for (const Target& tg : targets_) {
      const Eigen::Index T = tg.t.size();
      // Forward: the products and GMR quantities of every component.
      std::vector<std::vector<Eigen::MatrixXd>> Pj(static_cast<std::size_t>(K_));
      std::vector<std::vector<Eigen::VectorXd>> mj(static_cast<std::size_t>(K_));
      std::vector<Eigen::MatrixXd> Sp(static_cast<std::size_t>(K_));
      std::vector<Eigen::VectorXd> eta(static_cast<std::size_t>(K_)),
          mup(static_cast<std::size_t>(K_));
      Eigen::VectorXd sig(K_), mut(K_);
      Eigen::MatrixXd muy(D, K_), g(D, K_);
      for (Eigen::Index l = 0; l < K_; ++l) {
        const auto ll = static_cast<std::size_t>(l);
        Eigen::MatrixXd Lam = Eigen::MatrixXd::Zero(var, var);
        eta[ll] = Eigen::VectorXd::Zero(var);
        for (Eigen::Index j = 0; j < P; ++j) {
          const auto& A = tg.A[static_cast<std::size_t>(j)];
          const Eigen::MatrixXd S = A * model.sigma(j, l) * A.transpose();
          llt.compute(S);
          if (llt.info() != Eigen::Success) return false;
          Eigen::MatrixXd Pinv = I;
          llt.solveInPlace(Pinv);
          const Eigen::VectorXd m = A * model.mu(j, l) + tg.b[static_cast<std::size_t>(j)];
          Lam += Pinv;
          eta[ll] += Pinv * m;
          Pj[ll].push_back(std::move(Pinv));
          mj[ll].push_back(m);
        }
        llt.compute(Lam);
        if (llt.info() != Eigen::Success) return false;
        Sp[ll] = I;
        llt.solveInPlace(Sp[ll]);
        mup[ll] = Sp[ll] * eta[ll];
        sig[l] = Sp[ll](0, 0);
        mut[l] = mup[ll][0];
        muy.col(l) = mup[ll].tail(D);
        g.col(l) = Sp[ll].col(0).tail(D) / sig[l];
      }
      Eigen::MatrixXd h(T, K_);
      for (Eigen::Index l = 0; l < K_; ++l) {
        h.col(l).array() = std::log(model.priors()[l]) -
                           0.5 * std::log(2.0 * std::numbers::pi * sig[l]) -
                           0.5 * (tg.t.array() - mut[l]).square() / sig[l];
      }
      const Eigen::VectorXd mx = h.rowwise().maxCoeff();
      for (Eigen::Index l = 0; l < K_; ++l) h.col(l).array() = (h.col(l) - mx).array().exp();
      const Eigen::VectorXd tot = h.rowwise().sum();
      for (Eigen::Index l = 0; l < K_; ++l) h.col(l).array() /= tot.array();
      Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(T, D);
      std::vector<Eigen::MatrixXd> c(static_cast<std::size_t>(K_));
      for (Eigen::Index l = 0; l < K_; ++l) {
        const Eigen::ArrayXd dt = tg.t.array() - mut[l];
        Eigen::MatrixXd cl(T, D);
        for (Eigen::Index d = 0; d < D; ++d) cl.col(d).array() = muy(d, l) + g(d, l) * dt;
        mean += (cl.array().colwise() * h.col(l).array()).matrix();
        c[static_cast<std::size_t>(l)] = std::move(cl);
      }
      const Eigen::MatrixXd r = mean - tg.y;
      f += r.squaredNorm() / static_cast<double>(T);
      if (grad == nullptr) continue;

      // Backward through GMR.
      const Eigen::MatrixXd dmean = 2.0 / static_cast<double>(T) * r;
      Eigen::MatrixXd dh(T, K_);
      for (Eigen::Index l = 0; l < K_; ++l)
        dh.col(l) =
            (dmean.array() * c[static_cast<std::size_t>(l)].array()).rowwise().sum().matrix();
      const Eigen::VectorXd sh = (h.array() * dh.array()).rowwise().sum();
      for (Eigen::Index l = 0; l < K_; ++l) {
        const auto ll = static_cast<std::size_t>(l);
        const Eigen::ArrayXd dt = tg.t.array() - mut[l];
        const Eigen::ArrayXd hl = h.col(l).array();
        const Eigen::ArrayXd dlogw = hl * (dh.col(l).array() - sh.array());  // softmax
        const Eigen::VectorXd dmuy = dmean.transpose() * hl.matrix();
        const Eigen::VectorXd dg = dmean.transpose() * (hl * dt).matrix();
        double dmut = -(dmean * g.col(l)).dot(hl.matrix());
        double dsig_l = (dlogw * (-0.5 / sig[l] + 0.5 * dt.square() / (sig[l] * sig[l]))).sum();
        dmut += (dlogw * dt / sig[l]).sum();
        dpn[l] += dlogw.sum() / model.priors()[l];
        dsig_l -= g.col(l).dot(dg) / sig[l];
        Eigen::MatrixXd dSp = Eigen::MatrixXd::Zero(var, var);
        dSp(0, 0) = dsig_l;
        dSp.col(0).tail(D) = dg / sig[l];
        Eigen::VectorXd dmup(var);
        dmup[0] = dmut;
        dmup.tail(D) = dmuy;
        // mu_p = Sigma_p eta; Sigma_p = Lambda^{-1}.
        dSp += dmup * eta[ll].transpose();
        const Eigen::VectorXd deta = Sp[ll].transpose() * dmup;
        const Eigen::MatrixXd dLam = -Sp[ll].transpose() * dSp * Sp[ll].transpose();
        for (Eigen::Index j = 0; j < P; ++j) {
          const auto jj = static_cast<std::size_t>(j);
          const Eigen::MatrixXd& Pm = Pj[ll][jj];
          const Eigen::MatrixXd dP = dLam + deta * mj[ll][jj].transpose();
          const Eigen::VectorXd dm = Pm.transpose() * deta;
          const Eigen::MatrixXd dS = -Pm.transpose() * dP * Pm.transpose();
          const auto& A = tg.A[jj];
          dsig[static_cast<std::size_t>(j * K_ + l)] += A.transpose() * dS * A;
          dmu[static_cast<std::size_t>(j * K_ + l)] += A.transpose() * dm;
        }
      }
    }
    if (grad == nullptr) return true;

    // Backward through the simplification (eq. 7-9) to w.
    const Eigen::Map<const Eigen::MatrixXd> W(w, K12_, K_);
    Eigen::Map<Eigen::MatrixXd> G(grad, K12_, K_);
    const Eigen::VectorXd& beta = s_.beta();
    const Eigen::VectorXd pi = W.transpose() * beta;
    const double pisum = pi.sum();
    const double dot = dpn.dot(model.priors());
    for (Eigen::Index l = 0; l < K_; ++l) {
      double dpi = (dpn[l] - dot) / pisum;  // priors = pi / sum(pi)
      Eigen::VectorXd da = Eigen::VectorXd::Zero(K12_);
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto q = static_cast<std::size_t>(j * K_ + l);
        const Eigen::VectorXd dmu_total = dmu[q] - (dsig[q] + dsig[q].transpose()) * model.mu(j, l);
        for (Eigen::Index i = 0; i < K12_; ++i) {
          const Eigen::VectorXd& th = s_.theta(j, i);
          da[i] += th.dot(dmu_total) +
                   (dsig[q].array() * (s_.xi(j, i) + th * th.transpose()).array()).sum();
        }
      }
      // a_il = w_il beta_i / pi_l.
      for (Eigen::Index i = 0; i < K12_; ++i) dpi -= da[i] * W(i, l) * beta[i] / (pi[l] * pi[l]);
      for (Eigen::Index i = 0; i < K12_; ++i) G(i, l) = beta[i] * (da[i] / pi[l] + dpi);
    }
    return true;
  }

 private:
  struct Target {
    Eigen::VectorXd t;
    Eigen::MatrixXd y;
    std::vector<Eigen::MatrixXd> A;
    std::vector<Eigen::VectorXd> b;
  };
  const Simplifier& s_;
  Eigen::Index K_, K12_;
  std::vector<Target> targets_;
  bool usable_ = true;
};

struct ObjectiveState {
  const Simplifier* simplifier;
  const Eq13Targets* targets;
  const Eq13Gradient* gradient;  // exact gradient, when every target has constant frames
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
    report();
    return f;
  }

  // The progress hook, after the first second at most twice a second: called from both the
  // derivative-free and the gradient path (every optimiser reports).
  void report() {
    if (progress != nullptr && *progress) {
      const double s = seconds_since(start);
      if (s > 1.0 && s - last_report > 0.5) {
        last_report = s;
        (*progress)(evaluations, best, s);
      }
    }
  }
};

double nlopt_objective(unsigned n, const double* x, double* grad, void* data) {
  auto* st = static_cast<ObjectiveState*>(data);
  if (grad != nullptr && st->gradient != nullptr && st->gradient->usable()) {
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

double detail::eq13_gradient_error(const Skill& skill, const std::vector<Demonstration>& new_demos,
                                   std::uint64_t seed) {
  FitOptions fo;
  fo.K = skill.model.components();
  fo.reg = skill.fit.reg;
  const FitResult added = fit(new_demos, fo);
  std::vector<Demonstration> targets = replay(skill, 1);
  targets.insert(targets.end(), new_demos.begin(), new_demos.end());
  const Simplifier simplifier(skill.model, added.model, 0.5);
  const Eq13Gradient gradient(simplifier, targets);
  const auto n = static_cast<std::size_t>(simplifier.rows() * simplifier.cols());
  std::mt19937_64 rng(seed);
  std::vector<double> w(n), grad(n), none;
  for (auto& v : w) v = 0.05 + 0.9 * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  Model work(skill.model.components(), skill.model.frames(), skill.model.dim());
  double f = 0.0;
  if (!gradient(w.data(), work, f, grad.data())) throw NumericalError("gradient check: invalid w");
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
  const Eq13Gradient gradient(simplifier, targets);
  ObjectiveState st{&simplifier, &eq13,
                    &gradient,   Model(K, skill.model.frames(), skill.model.dim()),
                    {},          HUGE_VAL,
                    0,           t0,
                    0.0,         &options.progress,
                    1e30};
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
      stop = r == nlopt::FTOL_REACHED   ? "converged (ftol)"
             : r == nlopt::XTOL_REACHED ? "converged (xtol)"
                                        : "converged";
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
      {"method", std::string("addition")},
      {"f1", options.f1},
      {"w0", options.w0},
      {"optimizer", std::string(to_string(options.optimizer))},
      {"max_evaluations", static_cast<std::int64_t>(options.max_evaluations)},
      {"ftol_rel", options.ftol_rel},
      {"xtol_rel", options.xtol_rel},
      {"reg", fo.reg}};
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
  out.skill = extended(skill, std::move(cur), rep, new_demos, skill.memory.sample_count + data.N,
                       std::move(opts));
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
  out.report.message = "batch re-estimate on " + std::to_string(all.size()) +
                       " demonstrations: " + out.skill.fit.message;
  out.report.seconds = seconds_since(t0);
  return out;
}

}  // namespace tpgmm
