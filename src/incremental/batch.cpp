// The batch re-estimate the incremental techniques are judged against, in either geometry.

#include "driver.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm {

template <class M>
BasicAddResult<M> batch_refit(const std::vector<Demonstration>& old_demos,
                              const std::vector<Demonstration>& new_demos,
                              const FitOptions& options) {
  const auto t0 = detail::Clock::now();
  std::vector<Demonstration> all = old_demos;
  all.insert(all.end(), new_demos.begin(), new_demos.end());
  BasicAddResult<M> out;
  if constexpr (geometry_of<M> == Geometry::Riemannian) {
    out.skill = fit_riemannian_skill(all, options);
  } else {
    out.skill = fit_skill(all, options);
  }
  out.skill.history.back().op = "batch";
  out.report.method = "batch";
  out.report.demos_added = static_cast<int>(new_demos.size());
  out.report.em = out.skill.fit;
  out.report.message = "batch re-estimate on " + std::to_string(all.size()) +
                       " demonstrations: " + out.skill.fit.message;
  out.report.summary = "EM on old + new trajectories: " + std::to_string(out.skill.fit.iterations) +
                       " iterations (" + to_string(out.skill.fit.stop) + ")";
  out.report.seconds = detail::seconds_since(t0);
  return out;
}

template AddResult batch_refit<Model>(const std::vector<Demonstration>&,
                                      const std::vector<Demonstration>&, const FitOptions&);
template RiemannianAddResult batch_refit<ManifoldModel>(const std::vector<Demonstration>&,
                                                        const std::vector<Demonstration>&,
                                                        const FitOptions&);

}  // namespace tpgmm
