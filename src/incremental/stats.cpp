// The fourth technique, "stats": EM over the new demonstrations and the stored sufficient
// statistics of the old ones, whose responsibilities are re-estimated under the current model at
// every step (this library's answer to §7's "alternative techniques ... using EM").
//
// Why the paper's three drift when chained: generative replays the mean trajectory only, so each
// round loses the spread of the old data about it and the covariances shrink; direct update
// freezes the old data's responsibilities at the old model's (the old data enter eq. 16 as one
// block per component); model addition's simplification discards mass. And every technique that
// replays from the model (generative, model addition's targets, a replay with the GMR covariance
// too: "moments") learns the model's own reproduction back, not the data: the error of the
// reproduction compounds at every round.
//
// Here the skill remembers, for each demonstration, kStatPieces runs of consecutive samples
// summarised in every frame by their count n_b, local mean m_jb and covariance C_jb (memory.stats,
// skill format version 2): statistics of the data themselves, never of a model, so nothing
// drifts from one addition to the next. The addition is EM over units: every new sample
// (weight 1, no covariance) and every stored piece (weight n_b, covariance C_jb):
//   E-step (eq. 15 on the expected log-density)
//     log h[b,i] = log pi_i + sum_j (log N(m_jb | mu_ji, Sigma_ji) - 1/2 tr(Sigma_ji^{-1} C_jb))
//   M-step (eq. 16 with re-estimated responsibilities, g[b,i] = n_b h[b,i], W_i = sum_b g[b,i])
//     pi_i = W_i / N,  mu_ji = sum_b g[b,i] m_jb / W_i,
//     Sigma_ji = sum_b g[b,i] ((m_jb - mu_ji)(m_jb - mu_ji)^T + C_jb) / W_i + reg I.
// With pieces of one sample each this is the batch EM exactly; with the old data as one piece
// per component whose responsibility is held at one, it is the direct update. It starts from the
// current model. The new demonstrations' pieces are appended to the memory by the driver (every
// technique keeps them).

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "../em_loop.hpp"
#include "driver.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"

namespace tpgmm {

namespace detail {

FitReport expected_em(const LocalData& data, const std::vector<double>& weight,
                      const std::vector<Eigen::MatrixXd>& Sflat, const FitOptions& fo,
                      bool expected, Model& cur) {
  const Eigen::Index K = cur.components(), P = cur.frames(), var = cur.dim() + 1;
  const Eigen::Map<const Eigen::VectorXd> w(weight.data(), data.N);
  const double W = w.sum();
  Eigen::MatrixXd h, diff, inv(var, var);
  Eigen::VectorXd ll(data.N), g(data.N), cmin(data.N), tot(data.N);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(var, var);
  Eigen::MatrixXd corr(data.N, K);

  return iterate(fo, [&] {
    responsibilities(data, cur, h, ll);
    // The expected log-density's trace terms: corr[n,i] = sum_j tr(Sigma_ji^{-1} S_j[n]).
    corr.setZero();
    for (Eigen::Index i = 0; i < K && expected; ++i) {
      for (Eigen::Index j = 0; j < P; ++j) {
        const Eigen::LLT<Eigen::MatrixXd> llt(cur.sigma(j, i));
        inv = llt.solve(I);
        corr.col(i).noalias() += Sflat[static_cast<std::size_t>(j)] *
                                 Eigen::Map<const Eigen::VectorXd>(inv.data(), var * var);
      }
    }
    // h[n,i] exp(-corr/2), renormalised; the bound's per-sample value ll + log of the sum.
    cmin = corr.rowwise().minCoeff();
    tot.setZero();
    for (Eigen::Index i = 0; i < K; ++i) {
      h.col(i).array() *= (-0.5 * (corr.col(i) - cmin).array()).exp();
      tot += h.col(i);
    }
    for (Eigen::Index i = 0; i < K; ++i) h.col(i).array() /= tot.array();
    const double bound =
        (w.array() * (ll.array() + tot.array().log() - 0.5 * cmin.array())).sum() / W;
    // M-step on the weighted expected statistics.
    for (Eigen::Index i = 0; i < K; ++i) {
      g = w.cwiseProduct(h.col(i));
      const double Wi = g.sum();
      if (!(Wi > 0.0)) {
        throw NumericalError("expected-statistics EM: component " + std::to_string(i + 1) +
                             " has no responsibility left (use fewer components)");
      }
      cur.priors()[i] = Wi / W;
      g /= Wi;
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto& X = data.X[static_cast<std::size_t>(j)];
        Eigen::VectorXd& mu = cur.mu(j, i);
        mu.noalias() = X.transpose() * g;
        Eigen::MatrixXd& sigma = cur.sigma(j, i);
        weighted_scatter(X, g, mu, diff, sigma);
        const Eigen::VectorXd s = Sflat[static_cast<std::size_t>(j)].transpose() * g;
        sigma += Eigen::Map<const Eigen::MatrixXd>(s.data(), var, var);
        sigma.diagonal().array() += fo.reg;
      }
    }
    cur.priors() /= cur.priors().sum();
    return bound;
  });
}

}  // namespace detail

namespace {

// The time-based initialisation (as the batch re-estimate's) over weighted units: the units in
// the batch's K time bins (time_bins, init.cpp: the same edges, the same error when a bin holds
// fewer than 2 units), per bin the weighted mean and covariance (scatter of the units' means
// plus their covariances) in every frame + reg I, priors by weight.
Model weighted_time_init(const LocalData& data, const std::vector<double>& w,
                         const std::vector<Eigen::MatrixXd>& Sflat, Eigen::Index K,
                         const InitOptions& init) {
  const Eigen::Index var = data.D + 1;
  const double reg = init.reg;
  Model m(K, data.P, data.D);
  const auto bins = time_bins(data.t, K, init.close_last_bin);
  double total = 0.0;
  for (Eigen::Index i = 0; i < K; ++i) {
    const auto& idx = bins[static_cast<std::size_t>(i)];
    double W = 0.0;
    for (auto n : idx) W += w[static_cast<std::size_t>(n)];
    m.priors()[i] = W;
    total += W;
    for (Eigen::Index j = 0; j < data.P; ++j) {
      const auto& X = data.X[static_cast<std::size_t>(j)];
      Eigen::VectorXd mu = Eigen::VectorXd::Zero(var);
      for (auto n : idx) mu += w[static_cast<std::size_t>(n)] * X.row(n).transpose();
      mu /= W;
      Eigen::MatrixXd S = Eigen::MatrixXd::Zero(var, var);
      for (auto n : idx) {
        const Eigen::VectorXd d = X.row(n).transpose() - mu;
        S += w[static_cast<std::size_t>(n)] *
             (d * d.transpose() +
              Eigen::Map<const Eigen::MatrixXd>(
                  Sflat[static_cast<std::size_t>(j)].row(n).eval().data(), var, var));
      }
      m.mu(j, i) = mu;
      m.sigma(j, i) = 0.5 * (S + S.transpose()) / W;
      m.sigma(j, i).diagonal().array() += reg;
    }
  }
  m.priors() /= total;
  return m;
}

struct StatsOptions {
  /// "best": from both starts below, the higher EM objective kept; "time": weighted time-based
  /// init (as batch); "model": the skill's model.
  std::string start = "best";
  std::optional<double> reg;
  FitOptions em;
  void validate() const {
    if (start != "best" && start != "time" && start != "model")
      throw InvalidInput("stats: option start must be best, time or model");
    if (reg && (!std::isfinite(*reg) || *reg < 0))
      throw InvalidInput("stats: option reg must be finite and >= 0");
  }
};

AddResult add_by_stats(const Skill& skill, const std::vector<Demonstration>& new_demos,
                       const StatsOptions& options) {
  return detail::drive<Model>(
      skill, new_demos, "stats", "stats", MemoryNeed::Stats, [&] { options.validate(); },
      [&](const Skill& skill, const std::vector<Demonstration>& new_demos) {
        const FitOptions fo = detail::em_options(skill, options.em, options.reg);
        fo.validate();
        const Eigen::Index P = skill.model.frames(), var = skill.model.dim() + 1;
        const LocalData fresh = to_local(new_demos);
        const auto pieces = static_cast<Eigen::Index>(skill.memory.stats.size());
        // Units: the stored pieces, then the new samples.
        LocalData data;
        data.P = P;
        data.D = skill.model.dim();
        data.N = pieces + fresh.N;
        data.t.resize(data.N);
        data.X.assign(static_cast<std::size_t>(P), Eigen::MatrixXd(data.N, var));
        std::vector<Eigen::MatrixXd> Sflat(static_cast<std::size_t>(P),
                                           Eigen::MatrixXd::Zero(data.N, var * var));
        std::vector<double> weight(static_cast<std::size_t>(data.N), 1.0);
        for (Eigen::Index b = 0; b < pieces; ++b) {
          const StatPiece& p = skill.memory.stats[static_cast<std::size_t>(b)];
          weight[static_cast<std::size_t>(b)] = p.count;
          data.t[b] = p.mean.front()[0];
          for (Eigen::Index j = 0; j < P; ++j) {
            const auto jj = static_cast<std::size_t>(j);
            data.X[jj].row(b) = p.mean[jj].transpose();
            Sflat[jj].row(b) = Eigen::Map<const Eigen::RowVectorXd>(p.cov[jj].data(), var * var);
          }
        }
        data.t.tail(fresh.N) = fresh.t;
        for (Eigen::Index j = 0; j < P; ++j) {
          const auto jj = static_cast<std::size_t>(j);
          data.X[jj].bottomRows(fresh.N) = fresh.X[jj];
        }
        // From the weighted time-based init (as batch) and from the current model; the run that
        // ends with the higher EM objective (the data's bound) is kept ("best", the default).
        Model cur = skill.model;
        FitReport rep;
        if (options.start != "time") rep = detail::expected_em(data, weight, Sflat, fo, true, cur);
        if (options.start != "model") {
          Model alt = weighted_time_init(data, weight, Sflat, skill.model.components(), fo.init);
          FitReport r2 = detail::expected_em(data, weight, Sflat, fo, true, alt);
          if (options.start == "time" || r2.loglik_trace.back() > rep.loglik_trace.back()) {
            cur = std::move(alt);
            rep = std::move(r2);
          }
        }
        rep.loglik = mean_log_likelihood(fresh, cur);
        rep.message = "EM over " + std::to_string(pieces) + " stored pieces + " +
                      std::to_string(fresh.N) + " new samples: " + rep.message +
                      "; loglik is that of the added demonstrations";
        cur.validate("stats result");

        detail::Outcome<Model> o;
        o.report.em = rep;
        o.report.message = rep.message;
        o.report.summary = "EM on stored statistics + new data: " + std::to_string(rep.iterations) +
                           " iterations (" + to_string(rep.stop) + "), " + std::to_string(pieces) +
                           " pieces";
        o.options = describe(fo);
        o.options.insert(o.options.begin(), {"method", std::string("stats")});
        o.sample_count = skill.memory.sample_count + fresh.N;
        o.fit = rep;
        o.model = std::move(cur);
        return o;
      });
}

}  // namespace

namespace detail {

Technique stats_technique() {
  Technique t;
  t.name = "stats";
  t.section = "this library (EM on stored statistics, §7's open problem)";
  t.summary = "EM on the new demos + stored per-demo statistics, re-weighted under the model";
  t.needs = MemoryNeed::Stats;
  t.no_manifold =
      "its pieces are Euclidean moments (means and covariances of runs of samples); on S^3 they "
      "would be Karcher means and tangent covariances, which the riemannian skill does not store";
  t.options = {{"start",
                "start",
                "EM start: best (both below, the higher EM objective kept), time (time-based init "
                "over the statistics, as batch) or model (the skill's)",
                std::string("time"),
                -1e300,
                1e300,
                {"best", "time", "model"}}};
  t.run = [](const Skill& skill, const std::vector<Demonstration>& demos, const AddSettings& s) {
    StatsOptions o;
    o.start = option_string(s, "start", o.start);
    o.reg = s.reg;
    o.em = s.em;
    return add_by_stats(skill, demos, o);
  };
  return t;
}

}  // namespace detail
}  // namespace tpgmm
