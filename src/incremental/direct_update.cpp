// §4.3 direct update: EM on the new data only, merging the old model's statistics in the M-step
// (eq. 14-16).

#include <cmath>

#include "../em_loop.hpp"
#include "../riemannian/detail.hpp"
#include "driver.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {

void DirectUpdateOptions::validate() const {
  if (reg && (!std::isfinite(*reg) || *reg < 0))
    throw InvalidInput("direct update: option reg must be finite and >= 0");
}

namespace {

// The technique in each geometry for a plain list or a validated set (NewDemonstrations); the
// public add_by_direct_update and the registry's entry call these.
AddResult direct_update(const Skill& skill, const NewDemonstrations& new_demos,
                        const DirectUpdateOptions& options) {
  return detail::drive<Model>(
      skill, new_demos, "direct", "direct update", MemoryNeed::SampleCount,
      [&] { options.validate(); },
      [&](const Skill& skill, const ValidatedDemonstrations& new_demos) {
        const FitOptions fo = detail::em_options(skill, options.em, options.reg);
        fo.validate();
        const Model& old = skill.model;
        const Eigen::Index K = old.components(), P = old.frames(), var = old.dim() + 1;
        const double N_old = static_cast<double>(skill.memory.sample_count);
        const Eigen::VectorXd E = N_old * old.priors();  // eq. 14

        const LocalData data = to_local(new_demos);
        const double N_new = static_cast<double>(data.N);
        Model cur = initialise(data, K, fo.init);  // time-based init on the new data
        Eigen::MatrixXd h, diff, scatter(var, var);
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
              // s1: the old scatter moved to the updated mean; s2: the new data's scatter about
              // it, the EM's weighted scatter with the unnormalised responsibilities.
              const Eigen::VectorXd dm = old.mu(j, i) - mu;
              Eigen::MatrixXd s = E[i] * (old.sigma(j, i) + dm * dm.transpose());
              detail::weighted_scatter(X, g, mu, diff, scatter);
              s += scatter;
              cur.mu(j, i) = mu;
              cur.sigma(j, i) = s / Et;
              cur.sigma(j, i).diagonal().array() += fo.reg;
            }
          }
          cur.priors() /= cur.priors().sum();
          return ll;
        });
        rep.loglik = mean_log_likelihood(data, cur);
        rep.message = "direct update on " + std::to_string(data.N) +
                      " new samples: " + rep.message +
                      "; loglik is that of the added demonstrations";
        cur.validate("direct update result");

        detail::Outcome<Model> o;
        o.report.em = rep;
        o.report.message = rep.message;
        o.report.summary =
            "EM on the new data merging stored statistics: " + std::to_string(rep.iterations) +
            " iterations (" + to_string(rep.stop) + "), mean loglik of the new data " +
            std::to_string(rep.loglik);
        o.options = describe(fo);
        o.options.insert(o.options.begin(), {"method", std::string("direct")});
        o.sample_count = skill.memory.sample_count + data.N;
        o.fit = rep;
        o.model = std::move(cur);
        return o;
      });
}

}  // namespace

AddResult add_by_direct_update(const Skill& skill, const std::vector<Demonstration>& new_demos,
                               const DirectUpdateOptions& options) {
  return direct_update(skill, new_demos, options);
}

namespace {

RiemannianAddResult direct_update(const RiemannianSkill& skill, const NewDemonstrations& new_demos,
                                  const DirectUpdateOptions& options) {
  using namespace riemannian_detail;
  return detail::drive<ManifoldModel>(
      skill, new_demos, "direct", "direct update", MemoryNeed::SampleCount,
      [&] { options.validate(); },
      [&](const RiemannianSkill& skill, const ValidatedDemonstrations& new_demos) {
        const FitOptions fo = detail::em_options(skill, options.em, options.reg);
        fo.validate();
        // eq. 14-16 in the tangent spaces: the old component enters each M-step as E_i = N pi_i
        // virtual samples at its mean with its covariance, transported to the updated mean; the
        // new data's responsibilities come from the current estimate.
        const ManifoldModel& old = skill.model;
        const manifold::StateSpace S(old.space());
        const Eigen::Index K = old.components(), P = old.frames();
        const double N_old = static_cast<double>(skill.memory.sample_count);
        const Eigen::VectorXd E = N_old * old.priors();  // eq. 14
        const ManifoldLocalData data = riemannian_detail::to_local(S, new_demos);
        const double N_new = static_cast<double>(data.N);
        // As in the Euclidean update: the EM starts from the time-based initialisation on the new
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
                  (tangent_scatter(S, X, w, m) + E[i] * T * old.sigma(j, i) * T.transpose()) / Et +
                  reg;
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

        detail::Outcome<ManifoldModel> o;
        o.report.em = rep;
        o.report.message = rep.message;
        o.report.summary = "EM on the new data merging stored statistics in the tangent spaces: " +
                           std::to_string(rep.iterations) + " iterations (" + to_string(rep.stop) +
                           "), mean loglik of the new data " + std::to_string(rep.loglik);
        o.options = describe(fo);
        o.options.insert(o.options.begin(), {"method", std::string("direct")});
        o.sample_count = skill.memory.sample_count + data.N;
        o.fit = rep;
        o.model = std::move(cur);
        return o;
      });
}

}  // namespace

RiemannianAddResult add_by_direct_update(const RiemannianSkill& skill,
                                         const std::vector<Demonstration>& new_demos,
                                         const DirectUpdateOptions& options) {
  return direct_update(skill, new_demos, options);
}

namespace {

template <class M>
BasicAddResult<M> run_direct(const BasicSkill<M>& skill, const NewDemonstrations& demos,
                             const AddSettings& s) {
  DirectUpdateOptions o;
  o.reg = s.reg;
  o.em = s.em;
  return direct_update(skill, demos, o);
}

}  // namespace

namespace detail {

Technique direct_update_technique() {
  Technique t;
  t.name = "direct";
  t.section = "§4.3";
  t.summary = "EM on the new data merging the stored statistics E_i = N pi_i (eq. 14-16)";
  t.needs = MemoryNeed::SampleCount;
  t.run = run_direct<Model>;
  t.run_manifold = run_direct<ManifoldModel>;
  return t;
}

}  // namespace detail
}  // namespace tpgmm
