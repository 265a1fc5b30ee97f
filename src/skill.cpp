#include "tpgmm/skill.hpp"

#include <cmath>

#include "tpgmm/error.hpp"
#include "tpgmm/local_data.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm {

bool RememberedDemo::operator==(const RememberedDemo& o) const {
  return name == o.name && t.size() == o.t.size() && t == o.t && frames == o.frames;
}

bool StatPiece::operator==(const StatPiece& o) const {
  return demo == o.demo && count == o.count && mean == o.mean && cov == o.cov;
}

bool Memory::operator==(const Memory& o) const {
  return sample_count == o.sample_count && demos == o.demos && stats == o.stats;
}

std::vector<std::pair<Eigen::Index, Eigen::Index>> stat_runs(Eigen::Index N) {
  const Eigen::Index n = std::min<Eigen::Index>(kStatPieces, std::max<Eigen::Index>(1, N / 2));
  std::vector<std::pair<Eigen::Index, Eigen::Index>> runs;
  runs.reserve(static_cast<std::size_t>(n));
  for (Eigen::Index b = 0; b < n; ++b) runs.emplace_back(b * N / n, (b + 1) * N / n);
  return runs;
}

std::vector<StatPiece> summarise(const Demonstration& d) {
  const LocalData data = to_local({d});
  std::vector<StatPiece> out;
  for (const auto& [lo, hi] : stat_runs(data.N)) {
    StatPiece p;
    p.demo = d.name;
    p.count = static_cast<double>(hi - lo);
    for (Eigen::Index j = 0; j < data.P; ++j) {
      const auto X = data.X[static_cast<std::size_t>(j)].middleRows(lo, hi - lo);
      const Eigen::VectorXd mu = X.colwise().mean().transpose();
      const Eigen::MatrixXd c = X.rowwise() - mu.transpose();
      Eigen::MatrixXd cov = c.transpose() * c / p.count;
      p.mean.push_back(mu);
      p.cov.push_back(0.5 * (cov + cov.transpose()));
    }
    out.push_back(std::move(p));
  }
  return out;
}

bool HistoryEntry::operator==(const HistoryEntry& o) const {
  return op == o.op && demos == o.demos && options == o.options;
}

Memory remember(const std::vector<Demonstration>& demos) {
  Memory m;
  for (const auto& d : demos) {
    m.sample_count += d.samples();
    m.demos.push_back({d.name, d.t, d.frames});
    const auto pieces = summarise(d);
    m.stats.insert(m.stats.end(), pieces.begin(), pieces.end());
  }
  return m;
}

std::vector<std::pair<std::string, OptionValue>> describe(const FitOptions& o) {
  return {{"K", static_cast<std::int64_t>(o.K)},
          {"reg", o.reg},
          {"init", std::string(o.init.method == InitMethod::TimeBased ? "time" : "kmeans")},
          {"close_last_bin", o.init.close_last_bin},
          {"seed", static_cast<std::int64_t>(o.init.seed)},
          {"min_iter", static_cast<std::int64_t>(o.min_iter)},
          {"max_iter", static_cast<std::int64_t>(o.max_iter)},
          {"tol", o.tol}};
}

namespace {

// fit_skill for a raw list (fit validates it) or a ValidatedDemonstrations (fit trusts it).
template <class Demos>
Skill fit_skill_of(const Demos& demos, const FitOptions& options) {
  FitResult r = fit(demos, options);
  Skill s;
  s.model = std::move(r.model);
  s.fit = std::move(r.report);
  s.memory = remember(demos);
  HistoryEntry h;
  h.op = "fit";
  for (const auto& d : demos) h.demos.push_back(d.name);
  h.options = describe(options);
  s.history.push_back(std::move(h));
  return s;
}

}  // namespace

Skill fit_skill(const std::vector<Demonstration>& demos, const FitOptions& options) {
  return fit_skill_of(demos, options);
}
Skill fit_skill(const ValidatedDemonstrations& demos, const FitOptions& options) {
  return fit_skill_of(demos, options);
}

namespace {

// One check of a skill for both geometries: the model's own, then the memory against it.
template <class M>
void check_skill(const BasicSkill<M>& skill, const std::string& where) {
  skill.model.validate(where + ": model");
  if (skill.memory.sample_count < 1) {
    throw InvalidInput(where + ": memory.sample_count must be positive (got " +
                       std::to_string(skill.memory.sample_count) + ")");
  }
  for (std::size_t m = 0; m < skill.memory.demos.size(); ++m) {
    const auto& d = skill.memory.demos[m];
    const std::string dw = where + ": memory demo '" + d.name + "'";
    validate_time_axis(d.t, dw);
    validate_task_parameters(d.frames, skill.model.dim(), skill.model.frames(), d.t.size(), dw);
  }
}

}  // namespace

void validate_skill(const Skill& skill, const std::string& where) { check_skill(skill, where); }
void validate_skill(const RiemannianSkill& skill, const std::string& where) {
  check_skill(skill, where);
}

}  // namespace tpgmm
