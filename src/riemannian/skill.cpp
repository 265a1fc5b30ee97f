// Riemannian skills: fitting one and what its memory keeps (src/skill.cpp checks skills of both
// geometries). Their incremental techniques are the registry's (src/incremental/), through the
// driver both geometries share.

#include <algorithm>
#include <cmath>

#include "../incremental/driver.hpp"
#include "detail.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {

namespace riemannian_detail {

std::vector<StatPiece> summarise(const manifold::StateSpace& S, const Demonstration& d) {
  const ManifoldLocalData data = to_local(S, {d});
  // The runs of the Euclidean summarise (src/skill.cpp): the same count and boundaries.
  std::vector<StatPiece> out;
  for (const auto& [lo, hi] : stat_runs(data.N)) {
    StatPiece p;
    p.demo = d.name;
    p.count = static_cast<double>(hi - lo);
    const Eigen::VectorXd w = Eigen::VectorXd::Ones(hi - lo);
    for (Eigen::Index j = 0; j < data.P; ++j) {
      const Eigen::MatrixXd X = data.X[static_cast<std::size_t>(j)].middleCols(lo, hi - lo);
      Eigen::VectorXd m = chordal_mean(S, X, w);
      manifold::karcher_mean(S, X, w, m);
      p.cov.push_back(tangent_scatter(S, X, w, m) / p.count);
      p.mean.push_back(std::move(m));
    }
    out.push_back(std::move(p));
  }
  return out;
}

Memory remember(const Space& space, const std::vector<Demonstration>& demos) {
  const manifold::StateSpace S(space);
  Memory m;
  for (const auto& d : demos) {
    m.sample_count += d.samples();
    m.demos.push_back({d.name, d.t, d.frames});
    const auto pieces = summarise(S, d);
    m.stats.insert(m.stats.end(), pieces.begin(), pieces.end());
  }
  return m;
}

void check_stat_pieces(const ManifoldModel& model, const std::vector<StatPiece>& pieces,
                       const std::string& where) {
  const manifold::StateSpace S(model.space());
  const auto P = static_cast<std::size_t>(model.frames());
  for (std::size_t k = 0; k < pieces.size(); ++k) {
    const StatPiece& p = pieces[k];
    const std::string pw = where + ": memory.stats[" + std::to_string(k + 1) + "]";
    if (!(p.count >= 1.0) || !std::isfinite(p.count))
      throw InvalidInput(pw + ": count must be a finite number >= 1 (samples summarised)");
    if (p.mean.size() != P || p.cov.size() != P)
      throw InvalidInput(pw + ": expected a mean and a cov for each of the " + std::to_string(P) +
                         " frames");
    for (std::size_t j = 0; j < P; ++j) {
      const Eigen::VectorXd& m = p.mean[j];
      const Eigen::MatrixXd& c = p.cov[j];
      if (m.size() != S.ambient() || c.rows() != S.tangent() || c.cols() != S.tangent())
        throw InvalidInput(pw + ": a riemannian piece's mean has 1 + D = " +
                           std::to_string(S.ambient()) + " entries and its cov is " +
                           std::to_string(S.tangent()) + " x " + std::to_string(S.tangent()) +
                           " (1 + the tangent dimension); got " + std::to_string(m.size()) +
                           " and " + std::to_string(c.rows()) + " x " + std::to_string(c.cols()));
      if (!m.allFinite() || !c.allFinite()) throw InvalidInput(pw + ": values must be finite");
      for (const auto& q : S.quaternion_parts())
        if (std::abs(m.segment<4>(q.ambient).norm() - 1.0) > 1e-6)
          throw InvalidInput(pw + ": the mean's quaternion must be of unit norm (within 1e-6)");
      if ((c - c.transpose()).cwiseAbs().maxCoeff() > 1e-9 * std::max(1.0, c.cwiseAbs().maxCoeff()))
        throw InvalidInput(pw + ": cov must be symmetric");
    }
  }
}

}  // namespace riemannian_detail

namespace {

// The skill of a fit of `demos`: its model, the memory and the history's first entry.
template <class Demos>
RiemannianSkill skill_of_fit(const Demos& demos, ManifoldFitResult r, const FitOptions& options) {
  RiemannianSkill s;
  s.memory = riemannian_detail::remember(r.model.space(), demos);
  s.model = std::move(r.model);
  s.fit = std::move(r.report);
  s.history.push_back(detail::history_entry(Geometry::Riemannian, "fit", demos, describe(options)));
  return s;
}

}  // namespace

// A raw list: fit_riemannian validates it; a ValidatedDemonstrations: trusted, its space checked.
RiemannianSkill fit_riemannian_skill(const std::vector<Demonstration>& demos,
                                     const FitOptions& options) {
  return skill_of_fit(demos, fit_riemannian(demos, options), options);
}
RiemannianSkill fit_riemannian_skill(const ValidatedDemonstrations& demos,
                                     const FitOptions& options) {
  return skill_of_fit(demos, fit_riemannian(demos, options), options);
}
RiemannianSkill riemannian_detail::fit_skill_in_space(const ValidatedDemonstrations& demos,
                                                      const Space& space,
                                                      const FitOptions& options) {
  return skill_of_fit(demos, fit_in_space(demos, space, options), options);
}

}  // namespace tpgmm
