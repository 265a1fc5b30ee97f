// Riemannian skills: fitting one, and the incremental techniques that have a manifold
// counterpart (generative replay, direct update).

#include <chrono>
#include <set>

#include "../em_loop.hpp"
#include "detail.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {

using namespace riemannian_detail;

namespace {

Memory remember_names_times_frames(const std::vector<Demonstration>& demos) {
  Memory m;  // no stats pieces: they are Euclidean moments, which this geometry does not use
  for (const auto& d : demos) {
    m.sample_count += d.samples();
    m.demos.push_back({d.name, d.t, d.frames});
  }
  return m;
}

HistoryEntry history_entry(const std::string& op, const std::vector<Demonstration>& demos,
                           std::vector<std::pair<std::string, OptionValue>> options) {
  HistoryEntry h;
  h.op = op;
  for (const auto& d : demos) h.demos.push_back(d.name);
  h.options = std::move(options);
  h.options.insert(h.options.begin(), {"geometry", std::string("riemannian")});
  return h;
}

}  // namespace

RiemannianSkill fit_riemannian_skill(const std::vector<Demonstration>& demos,
                                     const FitOptions& options) {
  ManifoldFitResult r = fit_riemannian(demos, options);
  RiemannianSkill s;
  s.model = std::move(r.model);
  s.fit = std::move(r.report);
  s.memory = remember_names_times_frames(demos);
  s.history.push_back(history_entry("fit", demos, describe(options)));
  return s;
}

void validate_riemannian_skill(const RiemannianSkill& skill, const std::string& where) {
  skill.model.validate(where + ": model");
  if (skill.memory.sample_count < 1)
    throw InvalidInput(where + ": memory.sample_count must be positive");
  for (const auto& d : skill.memory.demos) {
    const std::string dw = where + ": memory demo '" + d.name + "'";
    if (d.t.size() == 0) throw InvalidInput(dw + ": has no time samples");
    for (Eigen::Index k = 0; k < d.t.size(); ++k) {
      if (!std::isfinite(d.t[k]) || (k > 0 && !(d.t[k] > d.t[k - 1])))
        throw InvalidInput(dw + ": t must be finite and increasing (sample " +
                           std::to_string(k + 1) + ")");
    }
    validate_task_parameters(d.frames, skill.model.dim(), skill.model.frames(), d.t.size(), dw);
  }
}

RiemannianAddResult add_riemannian(const RiemannianSkill& skill,
                                   const std::vector<Demonstration>& new_demos,
                                   const std::string& method, const FitOptions& em_in, int smooth) {
  if (method == "addition" || method == "model_addition") {
    throw InvalidInput(
        "model addition is Euclidean only: its simplification (eq. 13) fits a Euclidean "
        "reproduction; with geometry riemannian use generative or direct");
  }
  if (method != "generative" && method != "direct") {
    throw InvalidInput("technique '" + method +
                       "' has no riemannian version (geometry riemannian: generative or direct)");
  }
  if (smooth < 1) throw InvalidInput("generative: option smooth must be at least 1");
  validate_riemannian_skill(skill, "skill");
  if (new_demos.empty()) throw InvalidInput("no new demonstrations to add");
  const Space space = space_of(new_demos);
  if (space != skill.model.space()) {
    throw InvalidInput("the new demonstrations' space (" + std::to_string(space.ambient_dim()) +
                       " entries) is not the skill's");
  }
  if (new_demos.front().frame_count() != skill.model.frames())
    throw InvalidInput("the new demonstrations have " +
                       std::to_string(new_demos.front().frame_count()) + " frames, the skill " +
                       std::to_string(skill.model.frames()));
  std::set<std::string> names;
  for (const auto& r : skill.memory.demos) names.insert(r.name);
  for (const auto& d : new_demos)
    if (!names.insert(d.name).second)
      throw InvalidInput("demo '" + d.name + "': name already in the skill's memory; rename it");

  FitOptions fo = em_in;
  fo.K = skill.model.components();
  fo.validate();
  const auto t0 = std::chrono::steady_clock::now();
  RiemannianAddResult out;
  out.skill = skill;
  std::vector<std::pair<std::string, OptionValue>> opts = describe(fo);
  opts.insert(opts.begin(), {"method", method});

  if (method == "generative") {
    if (skill.memory.demos.empty())
      throw InvalidInput("generative needs the remembered demonstrations; the skill has none");
    // eq. 3 on the manifold: each remembered demonstration replayed (the GMR mean, quaternions on
    // S^3), then the EM on the replays and the new demonstrations.
    std::vector<Demonstration> all;
    ReproduceOptions ro;
    ro.smooth = smooth;
    ro.covariance = false;
    for (const auto& r : skill.memory.demos) {
      Demonstration d;
      d.name = r.name;
      d.t = r.t;
      d.frames = r.frames;
      d.space = new_demos.front().space;
      d.y = reproduce_riemannian(skill.model, r.frames, r.t, ro).mean;
      all.push_back(std::move(d));
    }
    all.insert(all.end(), new_demos.begin(), new_demos.end());
    ManifoldFitResult r = fit_riemannian(all, fo);
    out.skill.model = std::move(r.model);
    out.em = r.report;
    out.summary = "EM on " + std::to_string(skill.memory.demos.size()) + " replayed + " +
                  std::to_string(new_demos.size()) + " new (riemannian): " + r.report.message;
    opts.emplace_back("smooth", static_cast<std::int64_t>(smooth));
    out.skill.memory.sample_count = 0;
    for (const auto& d : all) out.skill.memory.sample_count += d.samples();
  } else {
    // Direct update (eq. 14-16) in the tangent spaces: the old component enters each M-step as
    // E_i = N pi_i virtual samples at its mean with its covariance, transported to the updated
    // mean; the new data's responsibilities come from the current estimate.
    const ManifoldModel& old = skill.model;
    const manifold::StateSpace S(old.space());
    const Eigen::Index K = old.components(), P = old.frames();
    const double N_old = static_cast<double>(skill.memory.sample_count);
    const Eigen::VectorXd E = N_old * old.priors();  // eq. 14
    const ManifoldLocalData data = riemannian_detail::to_local(S, new_demos);
    const double N_new = static_cast<double>(data.N);
    // As the Euclidean direct update: the EM starts from the time-based initialisation on the new
    // data (its components follow the old ones' time order).
    ManifoldModel cur = init_time_based(S, data, K, fo.init);
    const Eigen::MatrixXd reg = fo.reg * Eigen::MatrixXd::Identity(S.tangent(), S.tangent());
    Eigen::MatrixXd h;
    FitReport rep = detail::iterate(fo, [&] {
      const double ll = responsibilities(S, data, cur, h);  // eq. 15
      for (Eigen::Index i = 0; i < K; ++i) {
        const double En = h.col(i).sum(), Et = E[i] + En;  // eq. 16
        cur.priors()[i] = Et / (N_old + N_new);
        Eigen::VectorXd w(data.N + 1);
        w.head(data.N) = h.col(i);
        w[data.N] = E[i];
        for (Eigen::Index j = 0; j < P; ++j) {
          Eigen::MatrixXd X(S.ambient(), data.N + 1);
          X.leftCols(data.N) = data.X[static_cast<std::size_t>(j)];
          X.col(data.N) = old.mu(j, i);
          Eigen::VectorXd m = cur.mu(j, i);
          manifold::karcher_mean(S, X, w, m);
          const Eigen::MatrixXd T = S.transport(old.mu(j, i), m);
          cur.mu(j, i) = m;
          cur.sigma(j, i) =
              (tangent_scatter(S, X, w, m) + E[i] * T * old.sigma(j, i) * T.transpose()) / Et + reg;
        }
      }
      cur.priors() /= cur.priors().sum();
      return ll;
    });
    rep.loglik = responsibilities(S, data, cur, h);
    rep.message = "direct update on " + std::to_string(data.N) +
                  " new samples (riemannian): " + rep.message +
                  "; loglik is that of the added demonstrations";
    cur.validate("direct update result");
    out.skill.model = std::move(cur);
    out.em = rep;
    out.summary = rep.message;
    out.skill.memory.sample_count = skill.memory.sample_count + data.N;
  }
  out.skill.fit = out.em;
  for (const auto& d : new_demos) out.skill.memory.demos.push_back({d.name, d.t, d.frames});
  out.skill.history.push_back(history_entry("add", new_demos, std::move(opts)));
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  validate_riemannian_skill(out.skill, "added skill");
  return out;
}

}  // namespace tpgmm
