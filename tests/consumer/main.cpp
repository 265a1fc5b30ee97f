// A consumer of the installed tpgmm package: learns a skill from demonstrations, adds one by
// model addition (which links NLopt through the package's dependencies), reproduces, and checks
// that the skill survives a JSON round trip; generates the paper's sweeping task
// (tpgmm::experiments) and checks its groups and its Appendix A frames. Exit 0 when everything
// holds.
// Usage: tpgmm_consumer DEMOS.json   (a tpgmm.demonstrations file with at least 2 demos)

#include <cmath>
#include <cstdio>
#include <exception>
#include <tpgmm/error.hpp>
#include <tpgmm/evaluate.hpp>
#include <tpgmm/frame.hpp>
#include <tpgmm/incremental.hpp>
#include <tpgmm/io.hpp>
#include <tpgmm/reproduce.hpp>
#include <tpgmm/skill.hpp>
#include <tpgmm/tasks.hpp>
#include <vector>

namespace {

int fail(const char* what) {
  std::fprintf(stderr, "tpgmm_consumer: FAILED: %s\n", what);
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: tpgmm_consumer DEMOS.json\n");
    return 2;
  }
  try {
    const std::vector<tpgmm::Demonstration> demos = tpgmm::read_demonstrations(argv[1]);
    if (demos.size() < 2) return fail("need at least two demonstrations");
    const std::vector<tpgmm::Demonstration> old(demos.begin(), demos.end() - 1);
    const std::vector<tpgmm::Demonstration> added(demos.end() - 1, demos.end());

    tpgmm::FitOptions options;
    options.K = 3;
    const tpgmm::Skill skill = tpgmm::fit_skill(old, options);
    const tpgmm::AddResult result = tpgmm::add_by_model_addition(skill, added);

    const double before = tpgmm::evaluate(skill.model, added).front().error;
    const double after = tpgmm::evaluate(result.skill.model, added).front().error;
    std::printf("fit on %zu demos: %d EM iterations, mean loglik %.6f\n", old.size(),
                skill.fit.iterations, skill.fit.loglik);
    std::printf("added %s by model addition: eq. 17 error %.6f -> %.6f\n",
                added.front().name.c_str(), before, after);
    for (const auto& e : tpgmm::evaluate(result.skill.model, demos)) {
      std::printf("  %s  %.6f\n", e.name.c_str(), e.error);
    }
    if (!(after < before)) return fail("model addition did not lower the error of the new demo");

    const tpgmm::Trajectory traj =
        tpgmm::reproduce(result.skill.model, demos.front().frames, demos.front().t);
    if (!traj.mean.allFinite() || traj.sigma.size() != static_cast<std::size_t>(traj.t.size())) {
      return fail("reproduction is not finite or has no covariance per sample");
    }
    const tpgmm::Skill again = tpgmm::parse_skill(tpgmm::skill_to_json(result.skill), "memory");
    if (!(again.model == result.skill.model))
      return fail("skill JSON round trip changed the model");

    // Bad input arrives as tpgmm::InvalidInput, a std::invalid_argument.
    try {
      tpgmm::FitOptions bad = options;
      bad.K = 0;
      tpgmm::fit_skill(old, bad);
      return fail("K = 0 was accepted");
    } catch (const std::invalid_argument& e) {
      std::printf("bad input rejected: %s\n", e.what());
    }
    // tpgmm::experiments: the sweeping task (§5.1) is 10 demonstrations of 200 samples, 6
    // learned and 4 added; its start and dustpan frames are the Appendix A builders' (frame.hpp)
    // on the trajectory's first and last samples, exactly.
    const tpgmm::TaskSet sweeping = tpgmm::make_sweeping({});
    if (sweeping.demos.size() != 10 || sweeping.learn.size() != 6 || sweeping.add.size() != 4)
      return fail("make_sweeping: not 10 demonstrations, 6 learned and 4 added");
    for (const auto& d : sweeping.demos) {
      const Eigen::Index T = d.y.rows();
      if (T != 200 || d.frames.size() != 3) return fail("make_sweeping: a demo is not 200 x 3");
      if (!(d.frames[0].at(0) == tpgmm::frame_from_trajectory(d.y, 0, 3)) ||
          !(d.frames[2].at(0) == tpgmm::frame_from_trajectory(d.y, T - 1, -3)))
        return fail("make_sweeping: start/dustpan frames differ from frame_from_trajectory");
    }
    std::printf("sweeping task: %zu demos (%zu learned, %zu added), frames from frame.hpp\n",
                sweeping.demos.size(), sweeping.learn.size(), sweeping.add.size());
    std::printf("tpgmm_consumer: OK\n");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tpgmm_consumer: error: %s\n", e.what());
    return 1;
  }
}
