// Riemannian skills: fitting one (src/skill.cpp checks skills of both geometries). Their
// incremental techniques are the registry's (src/incremental/), through the driver both geometries
// share.

#include "../incremental/driver.hpp"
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

}  // namespace

RiemannianSkill fit_riemannian_skill(const std::vector<Demonstration>& demos,
                                     const FitOptions& options) {
  ManifoldFitResult r = fit_riemannian(demos, options);
  RiemannianSkill s;
  s.model = std::move(r.model);
  s.fit = std::move(r.report);
  s.memory = remember_names_times_frames(demos);
  s.history.push_back(detail::history_entry(Geometry::Riemannian, "fit", demos, describe(options)));
  return s;
}

}  // namespace tpgmm
