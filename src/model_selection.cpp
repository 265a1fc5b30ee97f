#include "tpgmm/model_selection.hpp"

#include <cmath>
#include <limits>

#include "riemannian/detail.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm {

Eigen::Index parameter_count(Eigen::Index K, Eigen::Index P, Eigen::Index D) {
  const Eigen::Index v = 1 + D;
  return (K - 1) + K * P * (v + v * (v + 1) / 2);
}

double bic(double mean_loglik, Eigen::Index samples, Eigen::Index parameters) {
  const auto N = static_cast<double>(samples);
  return -2.0 * N * mean_loglik + static_cast<double>(parameters) * std::log(N);
}

namespace {

// The skill of one candidate K and the dimension its Gaussians have (1 + that is their size).
Skill fit_candidate(const Model*, const ValidatedDemonstrations& demos, const FitOptions& o) {
  return fit_skill(demos, o);
}
RiemannianSkill fit_candidate(const ManifoldModel*, const ValidatedDemonstrations& demos,
                              const FitOptions& o) {
  return fit_riemannian_skill(demos, o);
}
Eigen::Index gaussian_dim(const Model*, const ValidatedDemonstrations& demos) {
  return demos.front().dim();
}
Eigen::Index gaussian_dim(const ManifoldModel*, const ValidatedDemonstrations& demos) {
  return riemannian_detail::space_of(demos).tangent_dim();
}

void check_range(Eigen::Index k_min, Eigen::Index k_max) {
  if (k_min < 1 || k_max < k_min) {
    throw InvalidInput("K range " + std::to_string(k_min) + ".." + std::to_string(k_max) +
                       " must be A..B with 1 <= A <= B");
  }
  if (k_max - k_min > 99) throw InvalidInput("K range: at most 100 values of K");
}

// Every K of a checked range on a validated set: each candidate's fit trusts the set.
template <class M>
BasicKSelection<M> select_validated(const ValidatedDemonstrations& demos, Eigen::Index k_min,
                                    Eigen::Index k_max, const FitOptions& options) {
  constexpr const M* tag = nullptr;
  Eigen::Index N = 0;
  for (const auto& d : demos) N += d.samples();
  const Eigen::Index P = demos.front().frame_count(), D = gaussian_dim(tag, demos);

  BasicKSelection<M> out;
  double best = std::numeric_limits<double>::infinity();
  std::string reasons;
  for (Eigen::Index K = k_min; K <= k_max; ++K) {
    KCandidate c;
    c.K = K;
    c.parameters = parameter_count(K, P, D);
    FitOptions o = options;
    o.K = K;
    try {
      BasicSkill<M> s = fit_candidate(tag, demos, o);
      c.loglik = s.fit.loglik;
      c.iterations = s.fit.iterations;
      c.bic = bic(c.loglik, N, c.parameters);
      if (c.bic < best) {  // ties keep the smaller K
        best = c.bic;
        out.best_K = K;
        out.skill = std::move(s);
      }
    } catch (const InvalidInput& e) {
      c.failed = e.what();
    } catch (const NumericalError& e) {
      c.failed = e.what();
    }
    if (!c.failed.empty()) reasons += "; K = " + std::to_string(K) + ": " + c.failed;
    out.candidates.push_back(std::move(c));
  }
  if (out.best_K == 0) {
    throw InvalidInput("no K in " + std::to_string(k_min) + ".." + std::to_string(k_max) +
                       " could be fitted" + reasons);
  }
  return out;
}

}  // namespace

template <class M>
BasicKSelection<M> select_components(const std::vector<Demonstration>& demos, Eigen::Index k_min,
                                     Eigen::Index k_max, const FitOptions& options) {
  check_range(k_min, k_max);
  return select_validated<M>(ValidatedDemonstrations(demos), k_min, k_max, options);
}

template <class M>
BasicKSelection<M> select_components(const ValidatedDemonstrations& demos, Eigen::Index k_min,
                                     Eigen::Index k_max, const FitOptions& options) {
  check_range(k_min, k_max);
  return select_validated<M>(demos, k_min, k_max, options);
}

template KSelection select_components<Model>(const std::vector<Demonstration>&, Eigen::Index,
                                             Eigen::Index, const FitOptions&);
template RiemannianKSelection select_components<ManifoldModel>(const std::vector<Demonstration>&,
                                                               Eigen::Index, Eigen::Index,
                                                               const FitOptions&);
template KSelection select_components<Model>(const ValidatedDemonstrations&, Eigen::Index,
                                             Eigen::Index, const FitOptions&);
template RiemannianKSelection select_components<ManifoldModel>(const ValidatedDemonstrations&,
                                                               Eigen::Index, Eigen::Index,
                                                               const FitOptions&);

}  // namespace tpgmm
