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
//
// On the manifold (riemannian skills, states [t; R^3; S^3]) a piece is, per frame, its count n_b,
// the Karcher mean m_jb of its local states and their covariance C_jb in the tangent space at m_jb
// (riemannian_detail::summarise). The same EM over units, each formula the manifold EM's:
//   E-step  log h[b,i] = log pi_i + sum_j (log N(Log_mu_ji(m_jb) | 0, Sigma_ji)
//                                          - 1/2 tr(Sigma_ji^{-1} G C_jb G^T)),
//   M-step  mu_ji = the Karcher mean of the m_jb weighted by g[b,i] = n_b h[b,i] (karcher_mean),
//           Sigma_ji = sum_b g[b,i] (u u^T + G C_jb G^T) / W_i + reg I, u = Log_mu_ji(m_jb),
// with G the parallel transport from T_{m_jb} to T_{mu_ji} along their geodesic. This is the
// expectation of the log-density to first order: it treats a piece's samples x = Exp_m(v),
// v ~ (0, C), as Log_mu(x) ~ Log_mu(m) + G v, i.e. it takes the differential of Log_mu at m to be
// the transport. Exact on the Euclidean parts (time, position); on S^3 the error is of order
// |v|^2 |Log_mu(m)| (curvature), and a piece spans a run of about a twentieth of a demonstration,
// whose tangent spread is a few degrees. The exact expectation would need the Jacobian of Log and
// its second derivative per piece and component at every step, for a correction below the
// regularisation on the data measured (docs/ALGORITHMS.md). With pieces of one sample each (count
// 1, no covariance) the EM is the riemannian batch EM term for term, and the time start is its
// initialisation (frequency weights: the bin's total weight n, tangent covariance / (n - 1)).

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "../em_loop.hpp"
#include "../riemannian/detail.hpp"
#include "driver.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"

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

// The pieces of remembered demonstration r with their runs of samples (stat_runs): consecutive in
// memory.stats, in the order of its runs; anything else is refused (the estimate would compare a
// piece with another run's reproduction).
template <class F>
void for_each_piece(const Memory& memory, const RememberedDemo& r, const F& f) {
  const auto runs = stat_runs(r.t.size());
  std::size_t b = 0;
  while (b < memory.stats.size() && memory.stats[b].demo != r.name) ++b;
  if (b + runs.size() > memory.stats.size())
    throw InvalidInput("stats: memory.stats lacks the pieces of demo '" + r.name + "'");
  for (const auto& [first, last] : runs) {
    const StatPiece& p = memory.stats[b++];
    if (p.demo != r.name || p.count != static_cast<double>(last - first)) {
      throw InvalidInput("stats: memory.stats does not hold the " + std::to_string(runs.size()) +
                         " pieces of demo '" + r.name + "' in order");
    }
    f(first, last, p);
  }
}

// Eq. 17 (the mean over demonstrations of the mean distance between reproduction and
// demonstration, no smoothing) estimated from what the skill keeps and the new demonstrations:
// a remembered demonstration contributes, per stored piece (its run of samples, stat_runs), the
// distance between the piece's mean position and the mean of the reproduction over the piece's
// samples (its frames and times from memory.demos), weighted by the piece's count; a new one its
// eq. 17. The piece's mean position is its local mean carried to the world by each frame at the
// run's middle sample, averaged over the frames (exact for constant frames).
double eq17_estimate(const Model& model, const Memory& memory,
                     const ValidatedDemonstrations& new_demos) {
  const Eigen::Index P = model.frames(), D = model.dim();
  ReproduceOptions ro;
  ro.covariance = false;
  double total = 0.0;
  for (const auto& r : memory.demos) {
    const Trajectory tr = reproduce(model, r.frames, r.t, ro);
    double err = 0.0, count = 0.0;
    for_each_piece(memory, r, [&](Eigen::Index first, Eigen::Index last, const StatPiece& p) {
      const Eigen::Index mid = (first + last - 1) / 2;
      Eigen::VectorXd y = Eigen::VectorXd::Zero(D);
      for (Eigen::Index j = 0; j < P; ++j) {
        const Frame& f = r.frames[static_cast<std::size_t>(j)].at(mid);
        y += f.A * p.mean[static_cast<std::size_t>(j)].tail(D) + f.b;
      }
      y /= static_cast<double>(P);
      const Eigen::VectorXd yhat =
          tr.mean.middleRows(first, last - first).colwise().mean().transpose();
      err += p.count * (y - yhat).norm();
      count += p.count;
    });
    total += err / count;
  }
  for (const auto& e : evaluate(model, new_demos, 1)) total += e.error;
  return total / static_cast<double>(memory.demos.size() + new_demos.size());
}

// The same estimate on the manifold, each quantity the manifold's: a piece's state in the world
// is the Karcher mean over the frames of its local (Karcher) mean carried by each frame at the
// run's middle sample (to_global); the reproduction's over the piece is the Karcher mean of its
// reproduced states; the distance between two states is |Log_a(b)| (on the Euclidean parts their
// distance, on S^3 the half rotation angle — the metric the manifold EM measures its data with);
// a new demonstration contributes the mean over its samples of that distance between reproduction
// and demonstration (eq. 17 on the manifold). Time is set equal on both sides: a piece's mean time
// is the mean of its samples' times in every frame, as the reproduction's.
double eq17_estimate(const ManifoldModel& model, const Memory& memory,
                     const ValidatedDemonstrations& new_demos) {
  const manifold::StateSpace S(model.space());
  const Eigen::Index P = model.frames(), A = S.ambient();
  ReproduceOptions ro;
  ro.covariance = false;
  Eigen::VectorXd u(S.tangent());
  const auto distance = [&](const Eigen::VectorXd& from, Eigen::VectorXd to) {
    to[0] = from[0];
    S.log(from, to, u);
    return u.norm();
  };
  // The states [t; y] of samples first .. first + n - 1 as columns.
  const auto states = [&](const Eigen::VectorXd& t, const Eigen::MatrixXd& y, Eigen::Index first,
                          Eigen::Index n) {
    Eigen::MatrixXd X(A, n);
    X.row(0) = t.segment(first, n).transpose();
    X.bottomRows(A - 1) = y.middleRows(first, n).transpose();
    return X;
  };
  double total = 0.0;
  Eigen::MatrixXd world(A, P);
  const Eigen::VectorXd frame_weights = Eigen::VectorXd::Ones(P);
  for (const auto& r : memory.demos) {
    const Trajectory tr = reproduce_riemannian(model, r.frames, r.t, ro);
    double err = 0.0, count = 0.0;
    for_each_piece(memory, r, [&](Eigen::Index first, Eigen::Index last, const StatPiece& p) {
      const Eigen::Index mid = (first + last - 1) / 2, n = last - first;
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto jj = static_cast<std::size_t>(j);
        world.col(j) = to_global(
            S, manifold_frame(S, r.frames[jj].at(mid), "stats: frame " + std::to_string(j + 1)),
            p.mean[jj]);
      }
      Eigen::VectorXd y = world.col(0);
      manifold::karcher_mean(S, world, frame_weights, y);
      const Eigen::MatrixXd X = states(r.t, tr.mean, first, n);
      Eigen::VectorXd yhat = X.col(n / 2);
      manifold::karcher_mean(S, X, Eigen::VectorXd::Ones(n), yhat);
      err += p.count * distance(yhat, y);
      count += p.count;
    });
    total += err / count;
  }
  for (const auto& d : new_demos) {
    const Eigen::Index T = d.samples();
    const Eigen::MatrixXd X = states(d.t, d.y, 0, T),
                          Xhat = states(d.t, reproduce_riemannian(model, d.frames, d.t, ro).mean, 0,
                                        T);
    double err = 0.0;
    for (Eigen::Index n = 0; n < T; ++n) err += distance(Xhat.col(n), X.col(n));
    total += err / static_cast<double>(T);
  }
  return total / static_cast<double>(memory.demos.size() + new_demos.size());
}

// The starts of the EM over units, in both geometries: from the current model (`run` updates
// it), from the weighted time-based init (as batch), or both with one run kept: "bound" the one
// that ends with the higher EM objective (the data's bound), "best" the one with the lower
// estimate of eq. 17 (`eq17`, eq17_estimate) — the criterion the technique is judged by, which
// the bound does not predict when the two runs end in different optima (docs/RESULTS.md,
// "Chained additions on more sets"); in both geometries eq17_estimate.
template <class M, class Run, class Init, class Eq17>
std::pair<M, FitReport> from_starts(const M& model, const std::string& start, const Run& run,
                                    const Init& init, const Eq17& eq17) {
  M cur = model;
  FitReport rep;
  if (start != "time") rep = run(cur);
  if (start != "model") {
    M alt = init();
    FitReport r2 = run(alt);
    bool take = start == "time" || r2.loglik_trace.back() > rep.loglik_trace.back();
    // A run whose model cannot reproduce (a NumericalError) is never the one kept.
    auto estimate = [&](const M& m) {
      try {
        return eq17(m);
      } catch (const NumericalError&) {
        return std::numeric_limits<double>::infinity();
      }
    };
    if (start == "best") take = estimate(alt) < estimate(cur);
    if (take) {
      cur = std::move(alt);
      rep = std::move(r2);
    }
  }
  return {std::move(cur), std::move(rep)};
}

// What the driver takes from stats, in both geometries.
template <class M>
detail::Outcome<M> outcome(M model, FitReport rep, const std::string& what, Eigen::Index pieces,
                           const FitOptions& fo, Eigen::Index sample_count) {
  detail::Outcome<M> o;
  o.report.em = rep;
  o.report.message = rep.message;
  o.report.summary = what + std::to_string(rep.iterations) + " iterations (" + to_string(rep.stop) +
                     "), " + std::to_string(pieces) + " pieces";
  o.options = describe(fo);
  o.options.insert(o.options.begin(), {"method", std::string("stats")});
  o.sample_count = sample_count;
  o.fit = std::move(rep);
  o.model = std::move(model);
  return o;
}

struct StatsOptions {
  /// "best": from both starts below, the lower estimate of eq. 17 kept (eq17_estimate, in
  /// either geometry); "bound": both, the higher EM objective kept; "time": weighted time-based
  /// init (as batch); "model": the skill's model.
  std::string start = "best";
  std::optional<double> reg;
  FitOptions em;
  void validate() const {
    if (start != "best" && start != "bound" && start != "time" && start != "model")
      throw InvalidInput("stats: option start must be best, bound, time or model");
    if (reg && (!std::isfinite(*reg) || *reg < 0))
      throw InvalidInput("stats: option reg must be finite and >= 0");
  }
};

AddResult add_by_stats(const Skill& skill, const NewDemonstrations& new_demos,
                       const StatsOptions& options) {
  return detail::drive<Model>(
      skill, new_demos, "stats", "stats", MemoryNeed::Stats, [&] { options.validate(); },
      [&](const Skill& skill, const ValidatedDemonstrations& new_demos) {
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
        auto [cur, rep] = from_starts(
            skill.model, options.start,
            [&](Model& m) { return detail::expected_em(data, weight, Sflat, fo, true, m); },
            [&] {
              return weighted_time_init(data, weight, Sflat, skill.model.components(), fo.init);
            },
            [&](const Model& m) { return eq17_estimate(m, skill.memory, new_demos); });
        rep.loglik = mean_log_likelihood(fresh, cur);
        rep.message = "EM over " + std::to_string(pieces) + " stored pieces + " +
                      std::to_string(fresh.N) + " new samples: " + rep.message +
                      "; loglik is that of the added demonstrations";
        cur.validate("stats result");

        return outcome(std::move(cur), std::move(rep),
                       "EM on stored statistics + new data: ", pieces, fo,
                       skill.memory.sample_count + fresh.N);
      });
}

// ---- on the manifold ---------------------------------------------------------------------------

// The EM over weighted units on the manifold (the header comment's E- and M-step), from `cur`,
// which it updates; the stopping rule of the EM on the bound's weighted mean.
FitReport expected_em_riemannian(const manifold::StateSpace& S,
                                 const riemannian_detail::ManifoldLocalData& data,
                                 const riemannian_detail::WeightedUnits& units,
                                 const FitOptions& fo, ManifoldModel& cur) {
  using namespace riemannian_detail;
  const Eigen::Index K = cur.components(), P = cur.frames(), d = S.tangent();
  const double W = units.w.sum();
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(d, d), reg = fo.reg * I;
  Eigen::MatrixXd h, extra = Eigen::MatrixXd::Zero(data.N, K);
  std::vector<Eigen::MatrixXd> logs;
  tangent_logs(S, data, cur, logs);
  return detail::iterate(fo, [&] {
    // The trace terms of the pieces: -1/2 sum_j tr(Sigma_ji^{-1} G C_jb G^T).
    for (Eigen::Index i = 0; i < K; ++i) {
      for (Eigen::Index j = 0; j < P && units.pieces > 0; ++j) {
        const Eigen::LLT<Eigen::MatrixXd> llt(cur.sigma(j, i));
        if (llt.info() != Eigen::Success)
          throw NumericalError("stats (riemannian): a covariance is not positive definite");
        const Eigen::MatrixXd inv = llt.solve(I);
        const auto& X = data.X[static_cast<std::size_t>(j)];
        for (Eigen::Index b = 0; b < units.pieces; ++b) {
          const double tr =
              inv
                  .cwiseProduct(transported(
                      S, X.col(b), cur.mu(j, i),
                      units.cov[static_cast<std::size_t>(j)][static_cast<std::size_t>(b)]))
                  .sum();
          extra(b, i) = (j == 0 ? 0.0 : extra(b, i)) - 0.5 * tr;
        }
      }
    }
    const double bound = responsibilities(S, data, cur, logs, h, &extra, &units.w);
    for (Eigen::Index i = 0; i < K; ++i) {
      const Eigen::VectorXd g = units.w.cwiseProduct(h.col(i));
      const double Wi = g.sum();
      if (!(Wi > 0.0)) {
        throw NumericalError("stats (riemannian): component " + std::to_string(i + 1) +
                             " has no responsibility left (use fewer components)");
      }
      cur.priors()[i] = Wi / W;
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto& X = data.X[static_cast<std::size_t>(j)];
        auto& U = logs[static_cast<std::size_t>(j * K + i)];
        // The manifold EM's M-step (fit.cpp) on the weights g, plus the pieces' covariances
        // transported to the new mean.
        manifold::karcher_mean(S, X, g, cur.mu(j, i), &U);
        S.log_columns(cur.mu(j, i), X, U);
        Eigen::MatrixXd scatter = weighted_scatter(U, g);
        for (Eigen::Index b = 0; b < units.pieces; ++b)
          scatter +=
              g[b] *
              transported(S, X.col(b), cur.mu(j, i),
                          units.cov[static_cast<std::size_t>(j)][static_cast<std::size_t>(b)]);
        cur.sigma(j, i) = scatter / Wi + reg;
      }
    }
    cur.priors() /= cur.priors().sum();
    return bound;
  });
}

RiemannianAddResult add_by_stats(const RiemannianSkill& skill, const NewDemonstrations& new_demos,
                                 const StatsOptions& options) {
  return detail::drive<ManifoldModel>(
      skill, new_demos, "stats", "stats", MemoryNeed::Stats, [&] { options.validate(); },
      [&](const RiemannianSkill& skill, const ValidatedDemonstrations& new_demos) {
        using namespace riemannian_detail;
        const FitOptions fo = detail::em_options(skill, options.em, options.reg);
        fo.validate();
        if (fo.threads != 1)
          throw InvalidInput("geometry riemannian: threads must be 1 (its EM is single-threaded)");
        if (fo.init.method != InitMethod::TimeBased)
          throw InvalidInput(
              "geometry riemannian: only the time-based initialisation is available");
        check_stat_pieces(skill.model, skill.memory.stats, "stats");
        const manifold::StateSpace S(skill.model.space());
        const Eigen::Index P = skill.model.frames();
        const ManifoldLocalData fresh = to_local(S, new_demos);
        // Units: the stored pieces (their means), then the new samples.
        WeightedUnits units;
        units.pieces = static_cast<Eigen::Index>(skill.memory.stats.size());
        ManifoldLocalData data;
        data.P = P;
        data.N = units.pieces + fresh.N;
        data.t.resize(data.N);
        data.X.assign(static_cast<std::size_t>(P), Eigen::MatrixXd(S.ambient(), data.N));
        units.w = Eigen::VectorXd::Ones(data.N);
        units.cov.assign(static_cast<std::size_t>(P), {});
        for (Eigen::Index b = 0; b < units.pieces; ++b) {
          const StatPiece& p = skill.memory.stats[static_cast<std::size_t>(b)];
          units.w[b] = p.count;
          data.t[b] = p.mean.front()[0];
          for (Eigen::Index j = 0; j < P; ++j) {
            const auto jj = static_cast<std::size_t>(j);
            data.X[jj].col(b) = p.mean[jj];
            units.cov[jj].push_back(p.cov[jj]);
          }
        }
        data.t.tail(fresh.N) = fresh.t;
        for (Eigen::Index j = 0; j < P; ++j) {
          const auto jj = static_cast<std::size_t>(j);
          data.X[jj].rightCols(fresh.N) = fresh.X[jj];
        }
        // The Euclidean run's starts, and the manifold's estimate of eq. 17.
        auto [cur, rep] = from_starts(
            skill.model, options.start,
            [&](ManifoldModel& m) { return expected_em_riemannian(S, data, units, fo, m); },
            [&] { return init_time_based(S, data, skill.model.components(), fo.init, &units); },
            [&](const ManifoldModel& m) { return eq17_estimate(m, skill.memory, new_demos); });
        cur.validate("stats result");
        rep.loglik = mean_log_likelihood_riemannian(cur, new_demos);
        rep.message = "EM over " + std::to_string(units.pieces) + " stored pieces + " +
                      std::to_string(fresh.N) + " new samples: " + rep.message +
                      " (riemannian); loglik is that of the added demonstrations";

        return outcome(std::move(cur), std::move(rep),
                       "EM on stored statistics + new data on the manifold: ", units.pieces, fo,
                       skill.memory.sample_count + fresh.N);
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
  t.options = {
      {"start",
       "start",
       "EM start: best (both below, the run with the lower eq. 17 estimated from the stored "
       "pieces and the new demos kept), bound (both, the higher EM "
       "objective kept), time (time-based init over the statistics, as batch) or model (the "
       "skill's)",
       std::string("best"),  // StatsOptions' default: the one the tool, Python and the studio show
       -1e300,
       1e300,
       {"best", "bound", "time", "model"},
       {}}};
  t.run = [](const Skill& skill, const NewDemonstrations& demos, const AddSettings& s) {
    StatsOptions o;
    o.start = option_string(s, "start", o.start);
    o.reg = s.reg;
    o.em = s.em;
    return add_by_stats(skill, demos, o);
  };
  t.run_manifold = [](const RiemannianSkill& skill, const NewDemonstrations& demos,
                      const AddSettings& s) {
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
