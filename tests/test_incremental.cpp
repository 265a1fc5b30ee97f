// The incremental techniques of the paper's §4 on real and generated data, their invariants and
// their bad input.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "incremental/driver.hpp"
#include "incremental_detail.hpp"
#include "synthetic.hpp"
#include "test_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/experiment.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/local_data.hpp"
#include "tpgmm/model_selection.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/tasks.hpp"
#include "tpgmm/techniques.hpp"

namespace tpgmm::test {
namespace {

enum class Method { Generative, Addition, Direct };
const char* name(Method m) {
  return m == Method::Generative ? "generative" : m == Method::Addition ? "addition" : "direct";
}

AddResult add(Method m, const Skill& s, const std::vector<Demonstration>& d) {
  switch (m) {
    case Method::Generative:
      return add_generative(s, d);
    case Method::Addition:
      return add_by_model_addition(s, d);
    case Method::Direct:
      return add_by_direct_update(s, d);
  }
  throw std::logic_error("method");
}

double error_on(const Model& m, const std::vector<Demonstration>& demos) {
  return mean_error(evaluate(m, demos, 2));  // smooth 2, as the paper's §5
}

void expect_valid_model(const Model& m) {
  EXPECT_NEAR(m.priors().sum(), 1.0, 1e-12);
  for (Eigen::Index j = 0; j < m.frames(); ++j)
    for (Eigen::Index i = 0; i < m.components(); ++i) {
      ASSERT_TRUE(m.mu(j, i).allFinite());
      ASSERT_TRUE(m.sigma(j, i).allFinite());
      EXPECT_EQ(m.sigma(j, i), m.sigma(j, i).transpose());
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m.sigma(j, i));
      EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
    }
}

FitOptions k_options(Eigen::Index K) {
  FitOptions o;
  o.K = K;
  return o;
}

const std::vector<Method> kMethods = {Method::Generative, Method::Addition, Method::Direct};

// ---- real data --------------------------------------------------------------------------------

// pbdlib demos 1-3 learned, demo 4 added: every technique lowers demo 4's eq. 17 error below the
// existing skill's. The numbers, with the batch fit of all four, go to the test output.
TEST(IncrementalRealData, EachTechniqueLowersTheErrorOnTheAddedDemo) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const std::vector<Demonstration> old(all.begin(), all.begin() + 3),
      added(all.begin() + 3, all.end());
  const Skill skill = fit_skill(old, k_options(3));
  const double existing = error_on(skill.model, added);
  const double batch = error_on(batch_refit(old, added, k_options(3)).skill.model, added);
  std::printf(
      "pbdlib-tpgmm01, K=3, learn demo01-03, add demo04; eq. 17 (smooth 2) on demo04:\n"
      "  existing %.5f  batch %.5f (learned: existing %.5f)\n",
      existing, batch, error_on(skill.model, old));
  for (Method m : kMethods) {
    const AddResult r = add(m, skill, added);
    const double e = error_on(r.skill.model, added);
    std::printf("  %-10s %.5f on demo04, %.5f on demo01-03, %.2f ms\n", name(m), e,
                error_on(r.skill.model, old), r.report.seconds * 1e3);
    EXPECT_LT(e, existing) << name(m);
    EXPECT_EQ(r.skill.memory.demos.size(), 4u);
    EXPECT_EQ(r.skill.memory.sample_count, 800);
    EXPECT_EQ(r.skill.history.size(), 2u);
    EXPECT_EQ(r.skill.history.back().op, "add");
    expect_valid_model(r.skill.model);
  }
}

// ---- generated data in new frame positions
// -------------------------------------------------------

class IncrementalSynthetic : public ::testing::TestWithParam<Method> {
 protected:
  static void SetUpTestSuite() {
    old_ = new std::vector<Demonstration>(synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11));
    new_ = new std::vector<Demonstration>(synthetic_set("new", 2, {1.0, -0.6}, 0.15, 12));
    skill_ = new Skill(fit_skill(*old_, k_options(4)));
  }
  static void TearDownTestSuite() {
    delete old_;
    delete new_;
    delete skill_;
  }
  static std::vector<Demonstration>* old_;
  static std::vector<Demonstration>* new_;
  static Skill* skill_;
};
std::vector<Demonstration>* IncrementalSynthetic::old_ = nullptr;
std::vector<Demonstration>* IncrementalSynthetic::new_ = nullptr;
Skill* IncrementalSynthetic::skill_ = nullptr;

// New demonstrations whose object lies on the other side of the start-goal line: the added
// technique lowers their error below the existing skill's.
TEST_P(IncrementalSynthetic, LowersErrorOnDemosInNewFramePositions) {
  const double existing = error_on(skill_->model, *new_);
  const AddResult r = add(GetParam(), *skill_, *new_);
  const double e = error_on(r.skill.model, *new_);
  std::printf(
      "synthetic, %s: added demos %.5f (existing %.5f), learned demos %.5f (existing %.5f)\n",
      name(GetParam()), e, existing, error_on(r.skill.model, *old_),
      error_on(skill_->model, *old_));
  EXPECT_LT(e, existing);
  expect_valid_model(r.skill.model);
}

// Same input, same output, bit for bit.
TEST_P(IncrementalSynthetic, Deterministic) {
  const AddResult a = add(GetParam(), *skill_, *new_);
  const AddResult b = add(GetParam(), *skill_, *new_);
  EXPECT_TRUE(a.skill.model == b.skill.model);
  EXPECT_EQ(skill_to_json(a.skill), skill_to_json(b.skill));
}

// The added skill survives a round trip through its file bit for bit.
TEST_P(IncrementalSynthetic, SkillRoundTrip) {
  const AddResult a = add(GetParam(), *skill_, *new_);
  const Skill back = parse_skill(skill_to_json(a.skill), "round trip");
  EXPECT_TRUE(back.model == a.skill.model);
  EXPECT_TRUE(back.memory == a.skill.memory);
  EXPECT_EQ(back.history, a.skill.history);
}

// Five chained additions stay finite, with priors summing to one and SPD covariances.
TEST_P(IncrementalSynthetic, FiveChainedAdditionsStayValid) {
  Skill s = *skill_;
  for (int round = 0; round < 5; ++round) {
    const auto more =
        synthetic_set("round" + std::to_string(round) + "_", 1, {1.0, -0.6 + 0.3 * round}, 0.1,
                      100 + static_cast<std::uint64_t>(round));
    s = add(GetParam(), s, more).skill;
    expect_valid_model(s.model);
  }
  EXPECT_EQ(s.memory.demos.size(), 11u);
  EXPECT_EQ(s.history.size(), 6u);
  EXPECT_TRUE(std::isfinite(error_on(s.model, *old_)));
}

// Adding nothing is rejected with a clear error.
TEST_P(IncrementalSynthetic, AddingNothingIsRejected) {
  try {
    add(GetParam(), *skill_, {});
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("nothing to add"), std::string::npos) << e.what();
  }
}

// New demonstrations whose dim or frame count differ from the skill's.
TEST_P(IncrementalSynthetic, RejectsMismatchedDemonstrations) {
  auto wrong_frames = *new_;
  wrong_frames[0].frames.pop_back();
  try {
    add(GetParam(), *skill_, wrong_frames);
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("frames do not match the skill's 3"), std::string::npos)
        << e.what();
  }
  auto wrong_dim = *new_;
  wrong_dim[1].y.conservativeResize(Eigen::NoChange, 3);
  try {
    add(GetParam(), *skill_, wrong_dim);
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("dim 3 does not match the skill's dim 2"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("new2"), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(Techniques, IncrementalSynthetic, ::testing::ValuesIn(kMethods),
                         [](const auto& info) { return std::string(name(info.param)); });

// Model addition's error on the added demonstrations is no worse than the existing skill's, and
// its eq. 13 objective decreases from w0.
TEST(ModelAddition, ObjectiveDecreasesAndAddedErrorNoWorse) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 1, {1.0, -0.6}, 0.15, 13);
  const Skill skill = fit_skill(old, k_options(4));
  const AddResult r = add_by_model_addition(skill, added);
  EXPECT_LT(r.report.eq13->after, r.report.eq13->before);
  EXPECT_LE(error_on(r.skill.model, added), error_on(skill.model, added));
  EXPECT_TRUE(r.report.eq13->converged) << r.report.message;
  // The reported objective is eq. 13 of the returned model, recomputed independently.
  std::vector<Demonstration> targets;
  ReproduceOptions ro;
  ro.covariance = false;
  for (const auto& d : old) {
    Demonstration replayed = d;
    replayed.y = reproduce(skill.model, d.frames, d.t, ro).mean;
    targets.push_back(std::move(replayed));
  }
  targets.insert(targets.end(), added.begin(), added.end());
  EXPECT_NEAR(eq13_objective(r.skill.model, targets), r.report.eq13->after, 1e-12);
}

// The exact eq. 13 gradient of the lbfgs optimizer agrees with central differences (step 1e-6)
// to 1e-5 relative, on the synthetic task (3 frames) and on pbdlib (2 frames).
TEST(ModelAddition, ExactGradientMatchesFiniteDifferences) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 1, {1.0, -0.6}, 0.15, 13);
  const Skill skill = fit_skill(old, k_options(4));
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const double e = detail::eq13_gradient_error(skill, added, seed);
    std::printf("eq. 13 gradient, synthetic, seed %u: max error %.3g\n",
                static_cast<unsigned>(seed), e);
    EXPECT_LT(e, 1e-5);
  }
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const Skill real = fit_skill({all.begin(), all.begin() + 3}, k_options(3));
  const double e = detail::eq13_gradient_error(real, {all.begin() + 3, all.end()}, 4);
  std::printf("eq. 13 gradient, pbdlib: max error %.3g\n", e);
  EXPECT_LT(e, 1e-5);
}

// Every optimizer lowers eq. 13 from w0 and returns a valid model.
TEST(ModelAddition, EveryOptimizerLowersTheObjective) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 1, {1.0, -0.6}, 0.15, 13);
  const Skill skill = fit_skill(old, k_options(4));
  for (Optimizer opt :
       {Optimizer::NelderMead, Optimizer::Sbplx, Optimizer::Bobyqa, Optimizer::Lbfgs}) {
    ModelAdditionOptions o;
    o.optimizer = opt;
    o.max_evaluations = 3000;
    const AddResult r = add_by_model_addition(skill, added, o);
    std::printf("%-10s eq. 13 %.6f -> %.6f, %d evaluations, %.1f ms\n", to_string(opt),
                r.report.eq13->before, r.report.eq13->after, r.report.eq13->evaluations,
                r.report.seconds * 1e3);
    EXPECT_LT(r.report.eq13->after, r.report.eq13->before) << to_string(opt);
    expect_valid_model(r.skill.model);
  }
}

// The progress hook fires with the default optimiser (L-BFGS, the gradient path) and with every
// other one; a hook that throws cancels the addition with any optimiser and its exception comes
// out of add_by_model_addition (what Ctrl-C in Python and a caller's cancel rely on).
TEST(ModelAddition, ProgressAndCancellationWithEveryOptimizer) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 1, {1.0, -0.6}, 0.15, 13);
  const Skill skill = fit_skill(old, k_options(4));
  struct Cancelled {};
  for (Optimizer opt :
       {Optimizer::Lbfgs, Optimizer::NelderMead, Optimizer::Sbplx, Optimizer::Bobyqa}) {
    ModelAdditionOptions o;
    o.optimizer = opt;
    o.max_evaluations = 400;
    o.progress_after = 0.0;  // the test hook: at every evaluation
    o.progress_every = 0.0;
    int calls = 0, last = 0;
    o.progress = [&](int evaluations, double best, double seconds) {
      ++calls;
      EXPECT_GE(evaluations, last);
      EXPECT_TRUE(std::isfinite(best));
      EXPECT_GE(seconds, 0.0);
      last = evaluations;
    };
    const AddResult r = add_by_model_addition(skill, added, o);
    EXPECT_GT(calls, 0) << to_string(opt);
    EXPECT_EQ(last, r.report.eq13->evaluations) << to_string(opt);
    int before_stop = 0;
    o.progress = [&](int, double, double) {
      if (++before_stop == 3) throw Cancelled{};
    };
    EXPECT_THROW(add_by_model_addition(skill, added, o), Cancelled) << to_string(opt);
    EXPECT_EQ(before_stop, 3) << to_string(opt);
  }
}

// A problem that does not converge in the evaluation budget returns the best point found, says
// so, and is still a valid skill that is no worse than w0.
TEST(ModelAddition, BudgetExhaustedReturnsBestPoint) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 1, {1.0, -0.6}, 0.15, 13);
  const Skill skill = fit_skill(old, k_options(4));
  ModelAdditionOptions o;
  o.max_evaluations = 10;
  const AddResult r = add_by_model_addition(skill, added, o);
  EXPECT_FALSE(r.report.eq13->converged);
  EXPECT_NE(r.report.message.find("budget"), std::string::npos) << r.report.message;
  EXPECT_LE(r.report.eq13->after, r.report.eq13->before);
  expect_valid_model(r.skill.model);
}

// A skill without the memory a technique needs: generative and model addition need memory.demos
// and say so; direct update needs only the sample count and works.
TEST(IncrementalMemory, TechniquesSayWhatMemoryTheyNeed) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 1, {1.0, -0.6}, 0.15, 13);
  Skill skill = fit_skill(old, k_options(4));
  skill.memory.demos.clear();
  for (Method m : {Method::Generative, Method::Addition}) {
    try {
      add(m, skill, added);
      FAIL() << name(m);
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("memory.demos"), std::string::npos) << e.what();
    }
  }
  const AddResult r = add_by_direct_update(skill, added);
  EXPECT_EQ(r.skill.memory.sample_count, 700);
}

// Largest |a - b| over the priors, over every mean entry and over every covariance entry, each
// relative to the largest entry of its kind in `b`.
struct ModelDistance {
  double priors = 0.0, mu = 0.0, sigma = 0.0;
};
ModelDistance distance(const Model& a, const Model& b) {
  ModelDistance d;
  d.priors = (a.priors() - b.priors()).cwiseAbs().maxCoeff() / b.priors().cwiseAbs().maxCoeff();
  double mu_scale = 0.0, sigma_scale = 0.0;
  for (Eigen::Index j = 0; j < b.frames(); ++j)
    for (Eigen::Index i = 0; i < b.components(); ++i) {
      mu_scale = std::max(mu_scale, b.mu(j, i).cwiseAbs().maxCoeff());
      sigma_scale = std::max(sigma_scale, b.sigma(j, i).cwiseAbs().maxCoeff());
    }
  for (Eigen::Index j = 0; j < b.frames(); ++j)
    for (Eigen::Index i = 0; i < b.components(); ++i) {
      d.mu = std::max(d.mu, (a.mu(j, i) - b.mu(j, i)).cwiseAbs().maxCoeff() / mu_scale);
      d.sigma =
          std::max(d.sigma, (a.sigma(j, i) - b.sigma(j, i)).cwiseAbs().maxCoeff() / sigma_scale);
    }
  return d;
}

// Direct update with new data from the same distribution as the old moves the model little, but
// moves it: toward the batch fit of all eight demonstrations. Little: the learned demonstrations'
// eq. 17 error changes by less than 20 % and every prior by less than 0.1 (measured: see the
// output). Moves: the new data carry 2/8 of the samples, so an update that returns the old model
// unchanged (or ignores the new data) stays where it was. Measured: the updated means are 0.0108
// (relative to the largest mean entry) from the batch fit's, the old model's 0.0289, so the update
// must close at least a quarter of that distance (it closes 63 %), and its means must move by at
// least 1e-3 relative (measured 0.023). Under clang the data differ (tests/synthetic.hpp draws in
// one expression too, in unspecified order): the means move 0.044, from the batch fit 0.0526 ->
// 0.0179. An update that returns the old model (put in by hand) moves 0 and stays 0.0526 away.
TEST(DirectUpdate, SameDistributionMovesModelLittle) {
  const auto all = synthetic_set("d", 8, {1.0, 0.6}, 0.15, 21);
  const std::vector<Demonstration> old(all.begin(), all.begin() + 6),
      added(all.begin() + 6, all.end());
  const Skill skill = fit_skill(old, k_options(4));
  const AddResult r = add_by_direct_update(skill, added);
  const Model batch = batch_refit(old, added, k_options(4)).skill.model;
  const double before = error_on(skill.model, old), after = error_on(r.skill.model, old);
  const double prior_change = (r.skill.model.priors() - skill.model.priors()).cwiseAbs().maxCoeff();
  const ModelDistance moved = distance(r.skill.model, skill.model);
  const ModelDistance old_to_batch = distance(skill.model, batch);
  const ModelDistance new_to_batch = distance(r.skill.model, batch);
  std::printf(
      "direct update, same distribution: learned error %.5f -> %.5f, largest prior change %.4f, "
      "means moved %.3g, means from the batch fit %.3g -> %.3g, priors %.3g -> %.3g\n",
      before, after, prior_change, moved.mu, old_to_batch.mu, new_to_batch.mu, old_to_batch.priors,
      new_to_batch.priors);
  EXPECT_LT(std::abs(after - before), 0.2 * before);
  EXPECT_LT(prior_change, 0.1);
  EXPECT_GT(moved.mu, 1e-3);
  EXPECT_LT(new_to_batch.mu, 0.75 * old_to_batch.mu);
}

// Re-adding the old data keeps the model, by eq. 14-16 in closed form: when the new data are the
// old data again and the current estimate is the old model, a converged EM fixed point of the old
// data, eq. 15's responsibilities are the old model's, so E~_i = N pi_i = E_i, and eq. 16 gives
// pi_i (E_i + E~_i)/(2N) = pi_i, the merged mean (E_i mu_i + sum h x)/(2 E_i) = mu_i, and the
// merged covariance (E_i Sigma_i + sum h (x - mu)(x - mu)^T)/(2 E_i) + reg' I = Sigma_i - reg/2 I
// + reg' I: with the update's reg' = reg/2 the old model is an exact fixed point of the update.
// Both EMs are run to convergence (tol 1e-12, up to 3000 iterations) so the update reaches it from
// its time-based init; priors, means and covariances agree within 1e-8 relative to the largest
// entry of their kind. Measured (31 iterations): priors 4.6e-12, means 1.4e-12, covariances
// 1.3e-11, what is left of both EMs' convergence; 1e-8 leaves ~1000x for other compilers and
// rounding, and an update that weights the old statistics wrongly (E_i = N/K instead of N pi_i,
// put in by hand) moves the priors by 0.119, the means by 7.3e-4 and the covariances by 1.4e-3.
TEST(DirectUpdate, ReAddingTheOldDataKeepsTheModel) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  FitOptions o = k_options(4);
  o.tol = 1e-12;
  o.max_iter = 3000;
  const Skill skill = fit_skill(old, o);
  ASSERT_EQ(skill.fit.stop, StopReason::Converged) << skill.fit.message;
  std::vector<Demonstration> again = old;
  for (auto& d : again) d.name += "-again";
  DirectUpdateOptions du;
  du.reg = skill.fit.reg / 2.0;
  du.em.tol = 1e-12;
  du.em.max_iter = 3000;
  const AddResult r = add_by_direct_update(skill, again, du);
  const ModelDistance d = distance(r.skill.model, skill.model);
  std::printf(
      "direct update re-adding the old data: %d iterations (%s), relative change priors %.3g, "
      "means %.3g, covariances %.3g\n",
      r.report.em.iterations, to_string(r.report.em.stop), d.priors, d.mu, d.sigma);
  EXPECT_LT(d.priors, 1e-8);
  EXPECT_LT(d.mu, 1e-8);
  EXPECT_LT(d.sigma, 1e-8);
  EXPECT_EQ(r.skill.memory.sample_count, 2 * skill.memory.sample_count);
}

// The sample count and the report of a direct update: N_old + N_new, the method's name, at least
// one EM iteration.
TEST(DirectUpdate, SampleCountBookkeeping) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 2, {1.0, -0.6}, 0.15, 12);
  const Skill skill = fit_skill(old, k_options(4));
  const AddResult r = add_by_direct_update(skill, added);
  EXPECT_EQ(r.skill.memory.sample_count, 800);
  EXPECT_EQ(r.report.method, "direct");
  EXPECT_GE(r.report.em.iterations, 1);
}

// ---- pinned results ---------------------------------------------------------------------------

// Each technique's result on pbdlib-tpgmm01 (K = 3, learn demo01-03, add demo04) and on the
// generated sweeping task (seed 1, K = 4, learn demo01-06, add demo07), recorded to full precision
// by the single-file implementation before the restructuring into src/incremental/ (issue 10):
// tests/pinned/incremental.json. Every prior, mean and covariance entry must agree within 1e-12
// relative (of the largest entry of its kind), and the EM iterations, eq. 13 evaluations and
// objectives must be the same.
void expect_pinned(const nlohmann::json& pin, const AddResult& r, const std::string& what) {
  const Model& m = r.skill.model;
  std::vector<double> mu, sg;
  for (Eigen::Index f = 0; f < m.frames(); ++f)
    for (Eigen::Index i = 0; i < m.components(); ++i) {
      for (Eigen::Index a = 0; a <= m.dim(); ++a) mu.push_back(m.mu(f, i)[a]);
      for (Eigen::Index a = 0; a <= m.dim(); ++a)
        for (Eigen::Index b = 0; b <= m.dim(); ++b) sg.push_back(m.sigma(f, i)(a, b));
    }
  const std::vector<double> pri(m.priors().data(), m.priors().data() + m.priors().size());
  double worst = 0.0;
  for (const auto& [key, got] : {std::pair{"priors", pri}, {"mu", mu}, {"sigma", sg}}) {
    const std::vector<double> want = pin.at(key).get<std::vector<double>>();
    ASSERT_EQ(want.size(), got.size()) << what << " " << key;
    double scale = 0.0;
    for (double v : want) scale = std::max(scale, std::abs(v));
    for (std::size_t k = 0; k < want.size(); ++k) {
      worst = std::max(worst, std::abs(got[k] - want[k]) / scale);
      EXPECT_LE(std::abs(got[k] - want[k]), 1e-12 * scale) << what << " " << key << "[" << k << "]";
    }
  }
  std::printf("pinned %-22s largest relative difference %.3g\n", what.c_str(), worst);
  EXPECT_EQ(r.report.em.iterations, pin.at("em_iterations").get<int>()) << what;
  EXPECT_NEAR(r.report.em.loglik, pin.at("em_loglik").get<double>(),
              1e-12 * std::abs(pin.at("em_loglik").get<double>()))
      << what;
  // Only model addition gives an account of eq. 13 (the pins of the others record 0 evaluations,
  // from the report fields that existed before AddReport::eq13).
  EXPECT_FALSE(r.report.eq13.has_value()) << what;
  EXPECT_EQ(pin.at("evaluations").get<int>(), 0) << what;
  EXPECT_EQ(pin.at("objective_after").get<double>(), 0.0) << what;
  EXPECT_EQ(r.skill.memory.sample_count, pin.at("sample_count").get<Eigen::Index>()) << what;
}

// Model addition is pinned at the level of its optimum, not of its parameters nor of its
// objective value: eq. 13 is flat in the mixing matrix w near its minimum, so rounding-level
// changes of the objective's code (the shared product of Gaussians and GMR) send L-BFGS along
// another path to another end point (measured when eq. 13's gradient moved onto the shared code:
// sweeping 249 -> 279 evaluations, eq. 13 8.2e-4 lower), and the end point is not unique either:
// with rounding-level EM changes in the tree (em_loglik still within 1e-12) L-BFGS stopped in
// another local minimum, eq. 13 7.7 % higher (0400a8a). A pin of the value therefore had to be
// loose (0.1 relative) and let an optimiser that stops 9 % short pass.
// What is pinned instead is path-independent: the new demonstrations' EM (1e-12, as the other
// techniques), eq. 13 at the start w0 (1e-12: the forward pass is deterministic), convergence,
// and first-order optimality of the end point on the box 0 <= w <= 1, which every local minimum
// satisfies whichever path reached it: the projected gradient ||w - clamp(w - grad, 0, 1)||_inf
// of eq. 13 (the exact gradient, checked against central differences by
// ExactGradientMatchesFiniteDifferences) at most kStationarity times its value at w0.
// kStationarity: measured 1.0e-5 (pbdlib) and 4.8e-6 (sweeping) at the end points L-BFGS reaches
// with ftol_rel 1e-8 (GCC 12 -O3 and clang 14 alike); 1e-3 is 100x above the larger, for another
// path to another end point. An optimisation stopped short is above it: with ftol_rel 1e-2 put
// into the optimiser by hand (eq. 13 64 % and 169 % above the end point) the measure is 0.035
// (pbdlib) and 0.46 (sweeping); stopped 8-12 % short (ftol_rel 1e-3 or 60 evaluations on pbdlib,
// 120 evaluations on sweeping) 0.0135-0.042; every stop measured 1 % or more above the end point
// gave at least 2.0e-3 (ftol_rel 1e-4 on pbdlib, 0.96 % above), and 0.2 % above, 6.1e-4. The
// 1e-2 of a looser bound would pass a stop 113 % above (sweeping, 30 evaluations: 7.0e-3).
constexpr double kStationarity = 1e-3;

// First-order optimality on the box [0, 1]^n: || w - clamp(w - g, 0, 1) ||_inf (zero exactly at
// a KKT point: g = 0 inside, g >= 0 at 0, g <= 0 at 1).
double projected_gradient(const std::vector<double>& w, const std::vector<double>& g) {
  double worst = 0.0;
  for (std::size_t k = 0; k < w.size(); ++k)
    worst = std::max(worst, std::abs(w[k] - std::clamp(w[k] - g[k], 0.0, 1.0)));
  return worst;
}

void expect_pinned_optimum(const nlohmann::json& pin, const Skill& s,
                           const std::vector<Demonstration>& added,
                           const std::vector<Demonstration>& all, const std::string& what) {
  const detail::Eq13EndPoint end = detail::model_addition_end_point(s, added);
  const AddResult& r = end.result;
  ModelAdditionOptions first;
  first.max_evaluations = 1;  // one evaluation: the end point is w0 itself
  const detail::Eq13EndPoint start = detail::model_addition_end_point(s, added, first);
  const double pg = projected_gradient(end.w, end.gradient);
  const double pg0 = projected_gradient(start.w, start.gradient);
  std::printf(
      "pinned %-22s eq. 13 %.17g (recorded %.17g), error %.17g (recorded %.17g), %d evaluations, "
      "projected gradient %.3g at the end, %.3g at w0 (ratio %.3g)\n",
      what.c_str(), r.report.eq13->after, pin.at("objective_after").get<double>(),
      error_on(r.skill.model, all), pin.at("error").get<double>(), r.report.eq13->evaluations, pg,
      pg0, pg / pg0);
  EXPECT_EQ(r.report.em.iterations, pin.at("em_iterations").get<int>()) << what;
  EXPECT_NEAR(r.report.em.loglik, pin.at("em_loglik").get<double>(),
              1e-12 * std::abs(pin.at("em_loglik").get<double>()))
      << what;
  EXPECT_NEAR(r.report.eq13->before, pin.at("objective_before").get<double>(),
              1e-12 * std::abs(pin.at("objective_before").get<double>()))
      << what;
  EXPECT_TRUE(r.report.eq13->converged) << what << ": " << r.report.message;
  EXPECT_EQ(r.skill.memory.sample_count, pin.at("sample_count").get<Eigen::Index>()) << what;
  // The end point is the reported one: eq. 13 there is the reported objective (the same code,
  // so to rounding) and w0's is objective_before.
  EXPECT_NEAR(end.objective, r.report.eq13->after, 1e-12 * r.report.eq13->after) << what;
  EXPECT_NEAR(start.objective, r.report.eq13->before, 1e-12 * r.report.eq13->before) << what;
  EXPECT_GT(pg0, 0.0) << what;
  EXPECT_LE(pg, kStationarity * pg0)
      << what << ": eq. 13's projected gradient at the end point is " << pg / pg0
      << " of w0's; the optimiser stopped short of a minimum";
  // The same run as add_by_model_addition, bit for bit.
  const AddResult called = add_by_model_addition(s, added);
  EXPECT_EQ(called.skill.model.priors(), r.skill.model.priors()) << what;
  EXPECT_EQ(called.report.eq13->after, r.report.eq13->after) << what;
}

// One case of tests/pinned/incremental.json: K = 3 on pbdlib-tpgmm01 (learn demo01-03, add
// demo04) or K = 4 on the sweeping task (seed 1, learn demo01-06, add demo07).
void expect_pinned_case(const std::string& name) {
  std::ifstream f(std::string(TPGMM_SOURCE_DIR) + "/tests/pinned/incremental.json");
  ASSERT_TRUE(f) << "tests/pinned/incremental.json";
  const nlohmann::json pin = nlohmann::json::parse(f);
  std::vector<Demonstration> old, added;
  Eigen::Index K = 0;
  if (name == "pbdlib") {
    const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
    old.assign(all.begin(), all.begin() + 3);
    added.assign(all.begin() + 3, all.end());
    K = 3;
  } else {
    const TaskSet sweep = make_sweeping({});
    old = sweep.select(sweep.learn);
    added = sweep.select({sweep.add.front()});
    K = 4;
  }
  const Skill s = fit_skill(old, k_options(K));
  const auto& p = pin.at(name);
  std::vector<Demonstration> every = old;
  every.insert(every.end(), added.begin(), added.end());
  expect_pinned(p.at("generative"), add_generative(s, added), name + " generative");
  expect_pinned_optimum(p.at("addition"), s, added, every, name + " addition");
  expect_pinned(p.at("direct"), add_by_direct_update(s, added), name + " direct");
  expect_pinned(p.at("batch"), batch_refit(old, added, k_options(K)), name + " batch");
  // The registry runs the same functions: the same results through tpgmm::add (model addition
  // bit for bit with the direct call).
  for (const char* m : {"generative", "direct"})
    expect_pinned(p.at(m), tpgmm::add(s, added, m), name + " registry " + m);
  const AddResult addition = add_by_model_addition(s, added);
  const AddResult via_registry = tpgmm::add(s, added, "addition");
  EXPECT_EQ(via_registry.skill.model.priors(), addition.skill.model.priors()) << name;
  EXPECT_EQ(via_registry.report.eq13->evaluations, addition.report.eq13->evaluations) << name;
  EXPECT_EQ(via_registry.report.eq13->after, addition.report.eq13->after) << name;
}

TEST(PinnedResults, PbdlibAsRecordedBeforeTheRestructuring) { expect_pinned_case("pbdlib"); }

// The sweeping task is generated (make_sweeping), the same demonstrations with every compiler:
// its draws used to share expressions (Eigen::Vector2d(rng.uniform(..), rng.uniform(..))),
// whose order C++ leaves unspecified, and clang, drawing left to right where GCC drew right to
// left, generated another task, so this case was skipped under clang (the sanitizer stages).
// src/experiments/tasks.cpp now draws in statements of their own, in GCC 12's order: `tpgmm
// generate` gives the same bytes as before with GCC 12 and, since, with clang 14 (all three tasks,
// seeds 1, 2, 3, 7, 42, 12345, T = 200 and 60, measured for issue 19), and the case runs
// everywhere.
TEST(PinnedResults, SweepingAsRecordedBeforeTheRestructuring) { expect_pinned_case("sweeping"); }

// ---- eq. 14-16 against an independent computation ----------------------------------------------

// One step of the direct update (min_iter 0, max_iter 1) from the time-based init on the new
// data equals eq. 14-16 computed here sample by sample: E_i = N pi_i, h from eq. 15 under the
// init, pi_i = (E_i + sum h)/(N + N~), mu = (E_i mu_old + sum h x)/(E_i + E~_i),
// Sigma = (E_i (Sigma_old + (mu_old - mu)(mu_old - mu)^T) + sum h (x - mu)(x - mu)^T)/(E_i + E~_i)
// + reg I. Tolerance 1e-12 relative to the largest entry.
TEST(DirectUpdate, OneStepEqualsTheClosedFormOfEq14To16) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const std::vector<Demonstration> old(all.begin(), all.begin() + 3),
      added(all.begin() + 3, all.end());
  const Skill skill = fit_skill(old, k_options(3));
  DirectUpdateOptions o;
  o.em.min_iter = 0;
  o.em.max_iter = 1;
  const Model got = add_by_direct_update(skill, added, o).skill.model;

  const Model& m0 = skill.model;
  const Eigen::Index K = 3, P = m0.frames(), var = m0.dim() + 1;
  const double N = static_cast<double>(skill.memory.sample_count), reg = skill.fit.reg;
  const LocalData data = to_local(added);
  const Model init = init_time_based(data, K);
  Eigen::MatrixXd h;
  responsibilities(data, init, h);
  Model want(K, P, m0.dim());
  for (Eigen::Index i = 0; i < K; ++i) {
    const double E = N * m0.priors()[i], En = h.col(i).sum();
    want.priors()[i] = (E + En) / (N + static_cast<double>(data.N));
    for (Eigen::Index j = 0; j < P; ++j) {
      const auto& X = data.X[static_cast<std::size_t>(j)];
      Eigen::VectorXd mu = E * m0.mu(j, i);
      for (Eigen::Index n = 0; n < data.N; ++n) mu += h(n, i) * X.row(n).transpose();
      mu /= E + En;
      const Eigen::VectorXd dm = m0.mu(j, i) - mu;
      Eigen::MatrixXd S = E * (m0.sigma(j, i) + dm * dm.transpose());
      for (Eigen::Index n = 0; n < data.N; ++n) {
        const Eigen::VectorXd d = X.row(n).transpose() - mu;
        S += h(n, i) * d * d.transpose();
      }
      want.mu(j, i) = mu;
      want.sigma(j, i) = S / (E + En) + reg * Eigen::MatrixXd::Identity(var, var);
    }
  }
  want.priors() /= want.priors().sum();
  EXPECT_LE((got.priors() - want.priors()).cwiseAbs().maxCoeff(), 1e-12);
  for (Eigen::Index j = 0; j < P; ++j)
    for (Eigen::Index i = 0; i < K; ++i) {
      const double smu = want.mu(j, i).cwiseAbs().maxCoeff();
      const double ssg = want.sigma(j, i).cwiseAbs().maxCoeff();
      EXPECT_LE((got.mu(j, i) - want.mu(j, i)).cwiseAbs().maxCoeff(), 1e-12 * smu);
      EXPECT_LE((got.sigma(j, i) - want.sigma(j, i)).cwiseAbs().maxCoeff(), 1e-12 * ssg);
    }
}

// ---- the fourth technique and the skill format version 2 -------------------------------------

// The statistics of a demonstration: kStatPieces runs whose counts add up to T and whose means
// and covariances are those of the local data of the run, computed here directly (1e-12).
TEST(Stats, PiecesAreTheLocalStatisticsOfTheirRuns) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const auto pieces = summarise(all[0]);
  ASSERT_EQ(pieces.size(), static_cast<std::size_t>(kStatPieces));
  const LocalData data = to_local({all[0]});
  Eigen::Index start = 0;
  double total = 0;
  for (const auto& p : pieces) {
    const auto n = static_cast<Eigen::Index>(p.count);
    for (Eigen::Index j = 0; j < data.P; ++j) {
      const Eigen::MatrixXd X = data.X[static_cast<std::size_t>(j)].middleRows(start, n);
      Eigen::VectorXd mu = Eigen::VectorXd::Zero(X.cols());
      for (Eigen::Index k = 0; k < n; ++k) mu += X.row(k).transpose() / static_cast<double>(n);
      Eigen::MatrixXd C = Eigen::MatrixXd::Zero(X.cols(), X.cols());
      for (Eigen::Index k = 0; k < n; ++k) {
        const Eigen::VectorXd d = X.row(k).transpose() - mu;
        C += d * d.transpose() / static_cast<double>(n);
      }
      EXPECT_LE((p.mean[static_cast<std::size_t>(j)] - mu).cwiseAbs().maxCoeff(),
                1e-12 * mu.cwiseAbs().maxCoeff());
      EXPECT_LE((p.cov[static_cast<std::size_t>(j)] - C).cwiseAbs().maxCoeff(),
                1e-12 * C.cwiseAbs().maxCoeff());
    }
    start += n;
    total += p.count;
  }
  EXPECT_EQ(total, static_cast<double>(all[0].samples()));
}

// A skill with statistics round-trips through its file (version 2) bit for bit; the same skill
// written as version 1 (no memory.stats) is still read, every technique but stats works on it,
// and stats says what it needs.
TEST(Stats, SkillFormatVersion2RoundTripAndVersion1Read) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const Skill skill = fit_skill({all.begin(), all.begin() + 3}, k_options(3));
  const AddResult r = tpgmm::add(skill, {all.begin() + 3, all.end()}, "stats");
  EXPECT_EQ(r.skill.memory.stats.size(), 4u * kStatPieces);
  const std::string text = skill_to_json(r.skill);
  const Skill back = parse_skill(text, "round trip");
  EXPECT_TRUE(back.memory == r.skill.memory);
  EXPECT_TRUE(back.model == r.skill.model);
  EXPECT_EQ(nlohmann::json::parse(text)["version"], 2);

  nlohmann::json v1 = nlohmann::json::parse(skill_to_json(skill));
  v1["version"] = 1;
  v1["memory"].erase("stats");
  const Skill old = parse_skill(v1.dump(), "version 1");
  EXPECT_TRUE(old.memory.stats.empty());
  EXPECT_TRUE(old.model == skill.model);
  EXPECT_EQ(old.memory.demos.size(), 3u);
  try {
    tpgmm::add(old, {all.begin() + 3, all.end()}, "stats");
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("memory.stats"), std::string::npos) << e.what();
  }
  // Direct update on the version-1 skill: a valid skill, still without statistics.
  const AddResult d = add_by_direct_update(old, {all.begin() + 3, all.end()});
  EXPECT_TRUE(d.skill.memory.stats.empty());
}

// stats' default start "best" runs both starts (the skill's model, the weighted time init) and
// keeps the run with the lower eq. 17 estimated from what the skill keeps. Reference, written
// independently here from the demonstrations themselves (constant frames: a piece's local mean
// carried to the world is exactly the mean of y over its run): per old demonstration the
// count-weighted distance between y's and the reproduction's means over each run of stat_runs,
// per new one eq. 17 without smoothing, averaged over demonstrations. "bound" keeps the run with
// the higher EM objective (the earlier default). Each must equal one of the single-start runs bit
// for bit, and "best" the one with the lower reference estimate; over the chains below the two
// choices differ at least once (else the test would not tell them apart).
double eq17_from_runs(const Model& model, const std::vector<Demonstration>& old,
                      const std::vector<Demonstration>& added) {
  double total = 0.0;
  ReproduceOptions ro;
  ro.covariance = false;
  for (const auto& d : old) {
    const Eigen::MatrixXd yhat = reproduce(model, d.frames, d.t, ro).mean;
    double err = 0.0;
    for (const auto& [first, last] : stat_runs(d.t.size())) {
      const Eigen::Index n = last - first;
      err += static_cast<double>(n) * (d.y.middleRows(first, n).colwise().mean() -
                                       yhat.middleRows(first, n).colwise().mean())
                                          .norm();
    }
    total += err / static_cast<double>(d.t.size());
  }
  for (const auto& d : added)
    total += mean_euclidean_error(reproduce(model, d.frames, d.t, ro).mean, d.y);
  return total / static_cast<double>(old.size() + added.size());
}

TEST(Stats, BestStartKeepsTheLowerEq17Estimate) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  int differ = 0;
  for (const Eigen::Index K : {2, 3, 4, 5}) {
    std::vector<Demonstration> old = {all[0]};
    Skill skill = fit_skill(old, k_options(K));
    for (std::size_t m = 1; m < all.size(); ++m) {
      const std::vector<Demonstration> added = {all[m]};
      auto run = [&](const std::string& start) {
        AddSettings s;
        s.set("start", start);
        return tpgmm::add(skill, added, "stats", s).skill.model;
      };
      const Model time = run("time"), model = run("model"), best = run("best"),
                  bound = run("bound");
      const double e_time = eq17_from_runs(time, old, added);
      const double e_model = eq17_from_runs(model, old, added);
      const std::string where = "K " + std::to_string(K) + " step " + std::to_string(m);
      // Ties are left out: the estimates of the two runs differ by more than rounding.
      if (std::abs(e_time - e_model) > 1e-9 * std::max(e_time, e_model)) {
        EXPECT_TRUE(best == (e_time < e_model ? time : model)) << where;
      }
      EXPECT_TRUE(bound == time || bound == model) << where;
      if (!(best == bound)) ++differ;
      old.push_back(all[m]);
      skill = tpgmm::add(skill, added, "stats").skill;  // chain on, as the chained experiment
      EXPECT_TRUE(skill.model == best) << where;        // the default is best
    }
  }
  EXPECT_GT(differ, 0) << "best and bound never differed: the test cannot tell them apart";
}

// ---- chained additions -------------------------------------------------------------------------

// The chained experiment's tables are complete and finite, the batch column is 1, and the fourth
// technique holds within 1.02 x batch at every step on grid and pbdlib (measured with GCC 12 -O3:
// 1.010 and 0.923 at worst; docs/RESULTS.md). Built by clang (the sanitizer stages) the EM takes
// other paths (measured 1.049 at grid step 2), so there the bound is 1.10. Its time is measured
// by the experiment and the benchmarks, not asserted here.
TEST(Chained, TablesCompleteFiniteAndStatsWithinTwoPercentOfBatch) {
  ExperimentOptions o;
  o.pbdlib_demos = data_path("pbdlib-tpgmr01/demos.json");
  std::vector<ChainedResult> results;
  for (const char* task : {"grid", "pbdlib"}) results.push_back(run_chained(task, o));
  const std::size_t methods = techniques().size() + 1;
  std::size_t rows = 0;
  for (const auto& r : results) {
    ASSERT_EQ(r.steps.size(), r.added.size()) << r.task;
    EXPECT_EQ(r.steps.size(), r.task == "grid" ? 10u : 3u);
    for (const auto& s : r.steps) {
      ASSERT_EQ(s.methods.size(), methods);
      EXPECT_EQ(s.methods.back().method, "batch");
      EXPECT_EQ(s.methods.back().ratio, 1.0);
      for (const auto& m : s.methods) {
        EXPECT_FALSE(m.failed) << r.task << " " << m.method << ": " << m.note;
        EXPECT_TRUE(std::isfinite(m.error) && std::isfinite(m.ratio) &&
                    std::isfinite(m.prior_drift) && std::isfinite(m.logdet_drift))
            << r.task << " step " << s.additions << " " << m.method;
        if (m.method == "stats") {
#ifdef __clang__
          EXPECT_LE(m.ratio, 1.10) << r.task << " step " << s.additions;
#else
          EXPECT_LE(m.ratio, 1.02) << r.task << " step " << s.additions;
#endif
        }
      }
      rows += s.methods.size();
    }
  }
  const std::string csv = chained_csv(results);
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')), 1 + rows);
  EXPECT_EQ(csv.find("nan"), std::string::npos);
  const std::string md = chained_markdown(results);
  EXPECT_EQ(md.find("n/a"), std::string::npos);
  EXPECT_NE(md.find("stats / batch"), std::string::npos);
  const auto j = nlohmann::json::parse(chained_json(results));
  EXPECT_EQ(j["format"], "tpgmm.chained");
  EXPECT_EQ(j["tasks"].size(), 2u);
}

// ---- model addition's --grow -------------------------------------------------------------------

// The data --grow's BIC is computed on: the skill's replay of its remembered demonstrations (GMR
// mean, no smoothing: eq. 13's targets) and the new demonstrations.
std::vector<Demonstration> grow_data(const Skill& skill, const std::vector<Demonstration>& added) {
  std::vector<Demonstration> out = detail::replay(skill, 1);  // the driver's replay, window 1
  out.insert(out.end(), added.begin(), added.end());
  return out;
}

// With grow: the candidates are K' = K .. 2K; each BIC equals -2 N loglik + p ln N computed here
// (p = (K'-1) + K' P (v + v (v+1) / 2), v = 1 + D, by hand; N the replayed + new samples;
// 1e-9 relative); the kept K' is the lowest BIC; the K' = K candidate is the plain addition's
// model (its loglik recomputed from grow=false's model, 1e-12); the model has K' components, its
// eq. 13 is the reported one (1e-12), and the history records grow, K_before and K_after. If K
// is kept, the skill is grow=false's bit for bit.
TEST(ModelAdditionGrow, BicChoosesAmongKToTwoKAndTheHistoryRecordsIt) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 2, {-1.0, -0.9}, 0.15, 13);
  const Eigen::Index K = 4;
  const Skill skill = fit_skill(old, k_options(K));
  ModelAdditionOptions plain_o, grow_o;
  grow_o.grow = true;
  const AddResult plain = add_by_model_addition(skill, added, plain_o);
  const AddResult r = add_by_model_addition(skill, added, grow_o);
  ASSERT_TRUE(r.report.grow.has_value());
  EXPECT_FALSE(plain.report.grow.has_value());
  const GrowReport& g = *r.report.grow;
  const auto data = grow_data(skill, added);
  const LocalData local = to_local(data);
  Eigen::Index N = 0;
  for (const auto& d : data) N += d.samples();
  EXPECT_EQ(g.samples, N);
  EXPECT_EQ(g.K_before, K);
  ASSERT_EQ(g.candidates.size(), static_cast<std::size_t>(K + 1));
  const Eigen::Index P = skill.model.frames(), v = 1 + skill.model.dim();
  Eigen::Index lowest_K = 0;
  double lowest = HUGE_VAL;
  for (std::size_t c = 0; c < g.candidates.size(); ++c) {
    const KCandidate& k = g.candidates[c];
    EXPECT_EQ(k.K, K + static_cast<Eigen::Index>(c));
    EXPECT_EQ(k.parameters, (k.K - 1) + k.K * P * (v + v * (v + 1) / 2));
    ASSERT_TRUE(k.failed.empty()) << k.failed;
    const double by_hand = -2.0 * static_cast<double>(N) * k.loglik +
                           static_cast<double>(k.parameters) * std::log(static_cast<double>(N));
    EXPECT_NEAR(k.bic, by_hand, 1e-9 * std::abs(by_hand));
    if (k.bic < lowest) {
      lowest = k.bic;
      lowest_K = k.K;
    }
    std::printf("grow candidate K' = %ld: loglik %.6f, BIC %.3f, %d evaluations\n",
                static_cast<long>(k.K), k.loglik, k.bic, k.iterations);
  }
  EXPECT_NEAR(g.candidates.front().loglik, mean_log_likelihood(local, plain.skill.model), 1e-12);
  EXPECT_EQ(g.K_after, lowest_K);
  EXPECT_EQ(r.skill.model.components(), g.K_after);
  expect_valid_model(r.skill.model);
  EXPECT_NEAR(eq13_objective(r.skill.model, data), r.report.eq13->after,
              1e-12 * r.report.eq13->after);
  const double chosen_loglik = g.candidates[static_cast<std::size_t>(g.K_after - K)].loglik;
  EXPECT_NEAR(mean_log_likelihood(local, r.skill.model), chosen_loglik, 1e-12);
  const HistoryEntry& h = r.skill.history.back();
  auto option = [&](const std::string& key) -> const OptionValue* {
    for (const auto& [k, val] : h.options)
      if (k == key) return &val;
    return nullptr;
  };
  ASSERT_NE(option("grow"), nullptr);
  EXPECT_EQ(std::get<bool>(*option("grow")), true);
  EXPECT_EQ(std::get<std::int64_t>(*option("K_before")), K);
  EXPECT_EQ(std::get<std::int64_t>(*option("K_after")), g.K_after);
  EXPECT_EQ(plain.skill.history.back().options.size() + 3, h.options.size());
  if (g.K_after == K) {
    EXPECT_EQ(r.skill.model, plain.skill.model);
  }
  // Demonstrations the skill does not explain (another frame position): K grows here.
  EXPECT_GT(g.K_after, K);
  std::printf(
      "grow: K %ld -> %ld; eq. 17 on the added: plain %.4f, grow %.4f; learned: %.4f, %.4f\n",
      static_cast<long>(K), static_cast<long>(g.K_after), error_on(plain.skill.model, added),
      error_on(r.skill.model, added), error_on(plain.skill.model, old),
      error_on(r.skill.model, old));
  // Through the registry (the tool's and Python's path): the same skill.
  AddSettings s;
  s.set("grow", true);
  EXPECT_EQ(tpgmm::add(skill, added, "addition", s).skill.model, r.skill.model);
}

// A grown skill is a skill: its file round-trips, reproduce and evaluate work with K' components,
// and every technique adds to it (K' kept; model addition with grow may grow it again, up to 2K').
TEST(ModelAdditionGrow, TheGrownSkillIsWrittenReproducedEvaluatedAndAddedTo) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 2, {-1.0, -0.9}, 0.15, 13);
  const auto later = synthetic_set("later", 1, {0.2, 1.4}, 0.15, 17);
  ModelAdditionOptions o;
  o.grow = true;
  const Skill grown = add_by_model_addition(fit_skill(old, k_options(4)), added, o).skill;
  const Eigen::Index K = grown.model.components();
  ASSERT_GT(K, 4);
  const std::string path = ::testing::TempDir() + "/grown_skill.json";
  write_skill(path, grown);
  const Skill back = read_skill(path);
  EXPECT_EQ(back.model, grown.model);
  EXPECT_EQ(back.memory, grown.memory);
  EXPECT_EQ(back.history, grown.history);
  const auto errors = evaluate(back.model, later, 2);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_TRUE(std::isfinite(errors[0].error));
  const auto rep = reproduce(back.model, later[0].frames, later[0].t);
  EXPECT_EQ(rep.mean.rows(), later[0].samples());
  EXPECT_TRUE(rep.mean.allFinite());
  for (const auto& name : technique_names()) {
    const AddResult r = tpgmm::add(back, later, name);
    EXPECT_EQ(r.skill.model.components(), K) << name;
    expect_valid_model(r.skill.model);
    EXPECT_EQ(r.skill.memory.demos.size(), 9u) << name;
    // No option given: each one the history records is its declared Euclidean default.
    for (const auto& [key, value] : r.skill.history.back().options) {
      for (const auto& o : find_technique(name).options) {
        if (o.name == key) {
          EXPECT_TRUE(value == o.default_for(Geometry::Euclidean)) << name << " " << key;
        }
      }
    }
  }
  AddSettings s;
  s.set("grow", true);
  const AddResult again = tpgmm::add(back, later, "addition", s);
  ASSERT_TRUE(again.report.grow.has_value());
  EXPECT_EQ(again.report.grow->K_before, K);
  EXPECT_EQ(again.report.grow->candidates.back().K, 2 * K);
  EXPECT_EQ(again.skill.model.components(), again.report.grow->K_after);
  expect_valid_model(again.skill.model);
}

// The tool: --grow is a flag of `tpgmm add`; the skill it writes has the K the report chose, the
// table is printed, and the result equals the library's.
TEST(AddCli, GrowFlagWritesTheGrownSkillAndPrintsTheBicTable) {
  const auto old = synthetic_set("learn", 6, {1.0, 0.6}, 0.15, 11);
  const auto added = synthetic_set("new", 2, {-1.0, -0.9}, 0.15, 13);
  const std::string dir = ::testing::TempDir();
  const Skill skill = fit_skill(old, k_options(4));
  write_skill(dir + "/grow_skill.json", skill);
  write_demonstrations(dir + "/grow_new.json", added);
  const auto r = run_cli("add " + dir + "/grow_skill.json " + dir +
                             "/grow_new.json --method addition --grow -o " + dir + "/grown.json",
                         "add_grow");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("grow: K by BIC"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(chosen)"), std::string::npos) << r.out;
  ModelAdditionOptions o;
  o.grow = true;
  const AddResult lib = add_by_model_addition(read_skill(dir + "/grow_skill.json"), added, o);
  const Skill tool = read_skill(dir + "/grown.json");
  EXPECT_EQ(tool.model.components(), lib.skill.model.components());
  EXPECT_EQ(tool.model, lib.skill.model);
}

// ---- the tool ---------------------------------------------------------------------------------

TEST(AddCli, NeverChangesItsInputAndReplacesInPlaceAtomically) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const std::string dir = ::testing::TempDir();
  write_demonstrations(dir + "/cli_old.json", {all.begin(), all.begin() + 3});
  write_demonstrations(dir + "/cli_new.json", {all.begin() + 3, all.end()});
  ASSERT_EQ(run_cli("fit " + dir + "/cli_old.json -k 3 -q -o " + dir + "/cli_skill.json").code, 0);
  const std::string before = read_all(dir + "/cli_skill.json");
  for (const char* m : {"generative", "addition", "direct"}) {
    const auto r = run_cli("add " + dir + "/cli_skill.json " + dir + "/cli_new.json --method " + m +
                               " -o " + dir + "/cli_out_" + m + ".json",
                           std::string("add_") + m);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find(std::string("method ") + m), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("demo04"), std::string::npos) << r.out;
    EXPECT_EQ(read_all(dir + "/cli_skill.json"), before);  // input untouched
    const Skill s = read_skill(dir + "/cli_out_" + m + ".json");
    EXPECT_EQ(s.memory.demos.size(), 4u);
  }
  // -o naming the input: replaced, valid, and extended.
  const auto r = run_cli("add " + dir + "/cli_skill.json " + dir +
                             "/cli_new.json --method direct -o " + dir + "/cli_skill.json",
                         "add_inplace");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(read_skill(dir + "/cli_skill.json").memory.demos.size(), 4u);
  // Adding the same demonstrations again is refused (names already remembered), exit 2, one line.
  const auto again = run_cli("add " + dir + "/cli_skill.json " + dir +
                                 "/cli_new.json --method direct -o " + dir + "/cli_skill2.json",
                             "add_again");
  EXPECT_EQ(again.code, 2);
  EXPECT_NE(again.err.find("demo04"), std::string::npos) << again.err;
  EXPECT_EQ(std::count(again.err.begin(), again.err.end(), '\n'), 1) << again.err;
}

// ---- time-varying frames (issue 13 item 5) -----------------------------------------------------

// Every track written per sample: the same frame T times.
TaskParameters per_sample(const TaskParameters& frames, Eigen::Index T) {
  TaskParameters out;
  for (const auto& track : frames)
    out.emplace_back(std::vector<Frame>(static_cast<std::size_t>(T), track.at(0)));
  return out;
}

// Frame 2 (the object) moving along each demonstration: turning by up to 0.3 rad and sliding.
std::vector<Demonstration> with_moving_object(std::vector<Demonstration> demos) {
  for (auto& d : demos) {
    const Frame f0 = d.frames[1].at(0);
    std::vector<Frame> samples;
    for (Eigen::Index k = 0; k < d.samples(); ++k) {
      const double s = static_cast<double>(k) / static_cast<double>(d.samples());
      const double c = std::cos(0.3 * s), n = std::sin(0.3 * s);
      Eigen::Matrix2d R;
      R << c, -n, n, c;
      samples.push_back({R * f0.A, f0.b + Eigen::Vector2d(0.2 * s, -0.1 * s)});
    }
    d.frames[1] = FrameTrack(std::move(samples));
  }
  return demos;
}

void expect_same_model(const Model& a, const Model& b, double tol, const std::string& what) {
  EXPECT_MATRIX_NEAR(a.priors(), b.priors(), tol) << what;
  for (Eigen::Index j = 0; j < a.frames(); ++j)
    for (Eigen::Index i = 0; i < a.components(); ++i) {
      EXPECT_MATRIX_NEAR(a.mu(j, i), b.mu(j, i), tol) << what;
      EXPECT_MATRIX_NEAR(a.sigma(j, i), b.sigma(j, i), tol) << what;
    }
}

// Frames written per sample but equal in value take the constant path: on pbdlib-tpgmm01 (learn
// demo01-03, add demo04), the skill's memory and the new demonstration with every frame written
// per sample give every technique the model of the constant frames, to 1e-12 absolute (the same
// arithmetic: exactly equal here), and the new skill's memory keeps the frames as given.
TEST(TimeVaryingFrames, PerSampleEqualFramesGiveTheConstantResult) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const std::vector<Demonstration> old(all.begin(), all.begin() + 3), added{all[3]};
  const Skill skill = fit_skill(old, k_options(3));
  Skill skill_ps = skill;
  for (auto& r : skill_ps.memory.demos) r.frames = per_sample(r.frames, r.t.size());
  std::vector<Demonstration> added_ps = added;
  added_ps[0].frames = per_sample(added[0].frames, added[0].samples());
  for (const auto& m : technique_names()) {
    const AddResult a = tpgmm::add(skill, added, m);
    const AddResult b = tpgmm::add(skill_ps, added_ps, m);
    expect_same_model(b.skill.model, a.skill.model, 1e-12, m);
    ASSERT_EQ(b.report.eq13.has_value(), a.report.eq13.has_value()) << m;
    if (a.report.eq13) {
      EXPECT_EQ(b.report.eq13->evaluations, a.report.eq13->evaluations) << m;
    }
    EXPECT_FALSE(b.skill.memory.demos.back().frames[0].is_constant()) << m;
    // The new demonstration's statistics, from its frames as given (one factorisation per run
    // of equal frames), are those of the constant frames.
    ASSERT_EQ(b.skill.memory.stats.size(), a.skill.memory.stats.size()) << m;
    for (std::size_t q = 0; q < a.skill.memory.stats.size(); ++q) {
      const StatPiece &sa = a.skill.memory.stats[q], &sb = b.skill.memory.stats[q];
      for (std::size_t j = 0; j < sa.mean.size(); ++j) {
        EXPECT_MATRIX_NEAR(sb.mean[j], sa.mean[j], 1e-12) << m;
        EXPECT_MATRIX_NEAR(sb.cov[j], sa.cov[j], 1e-12) << m;
      }
    }
  }
  // reproduce() too, mean and covariance.
  const Trajectory c = reproduce(skill.model, old[0].frames, old[0].t);
  const Trajectory p =
      reproduce(skill.model, per_sample(old[0].frames, old[0].samples()), old[0].t);
  EXPECT_MATRIX_NEAR(p.mean, c.mean, 1e-12);
  for (std::size_t k = 0; k < c.sigma.size(); ++k)
    EXPECT_MATRIX_NEAR(p.sigma[k], c.sigma[k], 1e-12);
}

// Reproduction with a moving frame (the vectorised information-form products over time) equals
// the products and GMR computed sample by sample by a Reproducer (product_of_gaussians: eq. 1-2 in
// the global frame, then GMR at one time), mean and covariance, to 1e-12 absolute on O(1) values
// (measured 1e-14).
TEST(TimeVaryingFrames, ReproductionEqualsThePerSampleProducts) {
  const auto all = with_moving_object(read_demonstrations(data_path("pbdlib-tpgmm01/demos.json")));
  const Model model = fit(all, k_options(3)).model;
  for (const auto& d : all) {
    const Trajectory tr = reproduce(model, d.frames, d.t);
    Reproducer r(model);
    Eigen::VectorXd mean(model.dim());
    Eigen::MatrixXd sigma;
    double worst = 0.0;
    for (Eigen::Index k = 0; k < d.samples(); ++k) {
      std::vector<Frame> at;
      for (const auto& track : d.frames) at.push_back(track.at(k));
      r.set_frames(at);
      r.at(d.t[k], mean, &sigma);
      worst = std::max({worst, (tr.mean.row(k).transpose() - mean).cwiseAbs().maxCoeff(),
                        (tr.sigma[static_cast<std::size_t>(k)] - sigma).cwiseAbs().maxCoeff()});
    }
    std::printf("moving frame, %s: largest difference to the per-sample products %.3g\n",
                d.name.c_str(), worst);
    EXPECT_LT(worst, 1e-12) << d.name;
  }
}

// Reproduction with constant frames (products once, GMR vectorised over time, the covariances
// written into one contiguous block) equals a Reproducer at each time, mean and covariance, to
// 1e-12 absolute on O(1) values; sample k of the Covariances is columns k D .. k D + D - 1 of its
// block, symmetric.
TEST(ConstantFrames, ReproductionEqualsTheReproducerAtEachTime) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const Model model = fit(all, k_options(3)).model;
  const Eigen::Index D = model.dim();
  for (const auto& d : all) {
    const Trajectory tr = reproduce(model, d.frames, d.t);
    ASSERT_EQ(tr.sigma.size(), static_cast<std::size_t>(d.samples()));
    ASSERT_EQ(tr.sigma.dim(), D);
    ASSERT_EQ(tr.sigma.block().cols(), D * d.samples());
    Reproducer r(model);
    std::vector<Frame> at;
    for (const auto& track : d.frames) at.push_back(track.at(0));
    r.set_frames(at);
    Eigen::VectorXd mean(D);
    Eigen::MatrixXd sigma;
    double worst = 0.0;
    std::size_t k = 0;
    for (const auto s : tr.sigma) {
      r.at(d.t[static_cast<Eigen::Index>(k)], mean, &sigma);
      EXPECT_TRUE(s == tr.sigma.block().middleCols(static_cast<Eigen::Index>(k) * D, D));
      EXPECT_TRUE(s == s.transpose());
      worst = std::max(
          {worst,
           (tr.mean.row(static_cast<Eigen::Index>(k)).transpose() - mean).cwiseAbs().maxCoeff(),
           (s - sigma).cwiseAbs().maxCoeff()});
      ++k;
    }
    EXPECT_EQ(k, tr.sigma.size());
    EXPECT_LT(worst, 1e-12) << d.name;
    EXPECT_TRUE(reproduce(model, d.frames, d.t).sigma == tr.sigma);
  }
}

// The exact eq. 13 gradient with time-varying frames (every target's object frame moves) agrees
// with central differences (step 1e-6) to 1e-5 relative, as for constant frames.
TEST(TimeVaryingFrames, GradientMatchesFiniteDifferences) {
  const auto all = with_moving_object(read_demonstrations(data_path("pbdlib-tpgmm01/demos.json")));
  const Skill skill = fit_skill({all.begin(), all.begin() + 3}, k_options(3));
  ASSERT_FALSE(skill.memory.demos[0].frames[1].is_constant());
  for (std::uint64_t seed : {1u, 2u}) {
    const double e = detail::eq13_gradient_error(skill, {all.begin() + 3, all.end()}, seed);
    std::printf("eq. 13 gradient, moving frame, seed %u: max error %.3g\n",
                static_cast<unsigned>(seed), e);
    EXPECT_LT(e, 1e-5);
  }
}

// With time-varying frames the default optimiser is L-BFGS on the exact gradient: one evaluation
// per L-BFGS step. Forward differences would cost n + 1 = 19 evaluations per gradient (n = 2K x K
// mixing weights, K = 3), well over 1000 for the ~100 steps L-BFGS takes here; the count must
// stay within twice the constant-frame count of the same problem, and eq. 13 must decrease.
TEST(TimeVaryingFrames, ModelAdditionUsesLbfgsWithTheExactGradient) {
  const auto raw = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const auto all = with_moving_object(raw);
  const Skill skill = fit_skill({all.begin(), all.begin() + 3}, k_options(3));
  const AddResult r = add_by_model_addition(skill, {all.begin() + 3, all.end()});
  const Skill still = fit_skill({raw.begin(), raw.begin() + 3}, k_options(3));
  const AddResult c = add_by_model_addition(still, {raw.begin() + 3, raw.end()});
  std::printf("moving frame: %d evaluations (constant frames %d), eq. 13 %.6g -> %.6g\n",
              r.report.eq13->evaluations, c.report.eq13->evaluations, r.report.eq13->before,
              r.report.eq13->after);
  EXPECT_EQ(r.report.eq13->optimizer, "lbfgs");
  EXPECT_TRUE(r.report.eq13->converged) << r.report.message;
  EXPECT_LT(r.report.eq13->after, r.report.eq13->before);
  EXPECT_LE(r.report.eq13->evaluations, 2 * c.report.eq13->evaluations);
}

// Batch refit is one template over the model: on the manifold it is the Riemannian EM of
// fit_riemannian_skill on old + new with the options' K and reg, bit for bit (the same code), its
// history the fit's with op "batch" (led by the geometry), its means' quaternions unit.
TEST(BatchRefit, RiemannianIsTheRiemannianFitOfAllDemonstrations) {
  const TaskSet set = make_sleeve();
  const auto old = set.select(set.learn), added = set.select(set.add);
  std::vector<Demonstration> all = old;
  all.insert(all.end(), added.begin(), added.end());
  const RiemannianAddResult r = batch_refit<ManifoldModel>(old, added, k_options(3));
  const RiemannianSkill fit = fit_riemannian_skill(all, k_options(3));
  const ManifoldModel &a = r.skill.model, &b = fit.model;
  ASSERT_EQ(a.components(), 3);
  ASSERT_EQ(a.frames(), b.frames());
  EXPECT_EQ(a.priors(), b.priors());
  for (Eigen::Index j = 0; j < a.frames(); ++j) {
    for (Eigen::Index i = 0; i < a.components(); ++i) {
      EXPECT_EQ(a.mu(j, i), b.mu(j, i)) << j << " " << i;
      EXPECT_EQ(a.sigma(j, i), b.sigma(j, i)) << j << " " << i;
      // [t, x y z, qx qy qz qw]: the S3 part of each mean is a unit quaternion.
      EXPECT_NEAR(a.mu(j, i).tail(4).norm(), 1.0, 1e-12);
    }
  }
  EXPECT_EQ(r.skill.fit.iterations, fit.fit.iterations);
  EXPECT_EQ(r.skill.memory, fit.memory);
  EXPECT_EQ(r.skill.memory.demos.size(), all.size());
  ASSERT_EQ(r.skill.history.size(), 1u);
  EXPECT_EQ(r.skill.history[0].op, "batch");
  EXPECT_EQ(r.skill.history[0].demos, fit.history[0].demos);
  EXPECT_EQ(r.skill.history[0].options, fit.history[0].options);
  ASSERT_FALSE(r.skill.history[0].options.empty());
  EXPECT_EQ(r.skill.history[0].options[0].first, "geometry");
  EXPECT_EQ(r.report.method, "batch");
  EXPECT_EQ(r.report.demos_added, static_cast<int>(added.size()));
  validate_skill(r.skill, "batch");
  // The Euclidean one, called as before, is fit_skill on the same demonstrations.
  const AddResult e = batch_refit(old, added, k_options(3));
  const Skill ef = fit_skill(all, k_options(3));
  EXPECT_EQ(e.skill.model.priors(), ef.model.priors());
  EXPECT_EQ(e.skill.model.mu(0, 0), ef.model.mu(0, 0));
  EXPECT_EQ(e.skill.history.back().op, "batch");
}

// ---- validated once, at the boundary (ValidatedDemonstrations) --------------------------------

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "no error";
}

// The checked set the tool's reader returns gives the same results, to the last bit, as the raw
// list that the public functions validate themselves: the fit, every registered technique (the
// driver trusts the set and checks it against the skill only), eq. 17 and eq. 13. Reference: the
// raw-list path, whose numbers the golden and technique tests pin; tolerance 0 (exact equality),
// since both paths run the same arithmetic on the same data.
TEST(ValidatedOnce, CheckedSetGivesTheRawListsResultsBitForBit) {
  const std::string path = data_path("pbdlib-tpgmm01/demos.json");
  const auto all = read_demonstrations(path);
  const ValidatedDemonstrations file = read_validated_demonstrations(path);
  ASSERT_EQ(file.size(), all.size());
  for (std::size_t m = 0; m < all.size(); ++m) {
    EXPECT_EQ(file[m].name, all[m].name);
    EXPECT_TRUE(file[m].t == all[m].t && file[m].y == all[m].y && file[m].frames == all[m].frames);
  }
  const std::vector<Demonstration> learn(all.begin(), all.begin() + 3),
      more(all.begin() + 3, all.end());
  const ValidatedDemonstrations learn_v(learn), more_v(more);
  EXPECT_EQ(learn_v.samples(), detail::total_samples(learn));

  const Skill raw = fit_skill(learn, k_options(3));
  const Skill checked = fit_skill(learn_v, k_options(3));
  EXPECT_TRUE(raw.model == checked.model);
  EXPECT_TRUE(raw.memory == checked.memory);
  EXPECT_EQ(raw.fit.iterations, checked.fit.iterations);
  EXPECT_EQ(raw.fit.loglik, checked.fit.loglik);

  for (const auto& method : technique_names()) {
    const AddResult a = tpgmm::add(raw, more, method);
    const AddResult b = tpgmm::add(raw, more_v, method);
    EXPECT_TRUE(a.skill.model == b.skill.model) << method;
    EXPECT_TRUE(a.skill.memory == b.skill.memory) << method;
    EXPECT_EQ(a.report.demos_added, b.report.demos_added) << method;
  }

  const auto e_raw = evaluate(raw.model, more), e_checked = evaluate(raw.model, more_v);
  ASSERT_EQ(e_raw.size(), e_checked.size());
  for (std::size_t m = 0; m < e_raw.size(); ++m) EXPECT_EQ(e_raw[m].error, e_checked[m].error);
  EXPECT_EQ(eq13_objective(raw.model, more), eq13_objective(raw.model, more_v));
  const auto k_raw = select_components(learn, 2, 3, k_options(1));
  const auto k_checked = select_components(learn_v, 2, 3, k_options(1));
  EXPECT_EQ(k_raw.best_K, k_checked.best_K);
  EXPECT_TRUE(k_raw.skill.model == k_checked.skill.model);
}

// The checked set refuses what validate_demonstrations refuses, with its message; joined sets get
// the set-wide checks; against a model or skill, the checked set gets the messages the raw list
// gets (the raw path validates each member against the model's D and P).
TEST(ValidatedOnce, CheckedSetRefusesWithTheValidationMessages) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const auto same_message = [](std::vector<Demonstration> list, const std::string& expected) {
    EXPECT_EQ(message_of([&] { validate_demonstrations(list); }), expected);
    EXPECT_EQ(message_of([&] { ValidatedDemonstrations checked(list); }), expected);
  };
  same_message({}, "no demonstrations: the list is empty");
  auto bad = all;
  bad[1].t[4] = bad[1].t[3];
  same_message(bad, "demo '" + all[1].name + "': time not increasing at sample 5 (" +
                        number_text(bad[1].t[3]) + " then " + number_text(bad[1].t[3]) + ")");
  bad = all;
  bad[2].y(6, 1) = NAN;
  same_message(bad, "demo '" + all[2].name + "': y[7] has a non-finite value");
  bad = all;
  bad[3].name = bad[0].name;
  same_message(bad, "demo '" + all[0].name + "': name used twice");

  const ValidatedDemonstrations first({all.begin(), all.begin() + 2}),
      again({all.begin() + 1, all.begin() + 3});
  EXPECT_EQ(message_of([&] { ValidatedDemonstrations::joined(first, again); }),
            "demo '" + all[1].name + "': name used twice");
  EXPECT_EQ(ValidatedDemonstrations::joined(first, ValidatedDemonstrations({all[2]})).size(), 3u);

  const Skill skill = fit_skill({all.begin(), all.begin() + 3}, k_options(3));
  Model wider(3, skill.model.frames(), skill.model.dim() + 1);
  const std::vector<Demonstration> more(all.begin() + 3, all.end());
  const ValidatedDemonstrations more_v(more);
  EXPECT_EQ(message_of([&] { evaluate(wider, more_v); }),
            message_of([&] { evaluate(wider, more); }));
  EXPECT_NE(message_of([&] { evaluate(wider, more_v); }).find("expected"), std::string::npos);
  EXPECT_EQ(message_of([&] { eq13_objective(wider, more_v); }),
            message_of([&] { eq13_objective(wider, more); }));
  // Against the skill: its names (demo 1 again) and its D, as for the raw list.
  const std::vector<Demonstration> known(all.begin(), all.begin() + 1);
  EXPECT_EQ(
      message_of([&] { tpgmm::add(skill, ValidatedDemonstrations(known), "direct"); }),
      "demo '" + all[0].name + "': name already in the skill's memory or given twice; rename it");
  auto wide = more;
  for (auto& d : wide) d.y.conservativeResize(Eigen::NoChange, 3);
  for (auto& d : wide)
    for (auto& track : d.frames)
      for (auto& f : track.samples) {
        f.A.conservativeResize(3, 3);
        f.A.row(2).setZero();
        f.A.col(2).setZero();
        f.A(2, 2) = 1.0;
        f.b.conservativeResize(3);
        f.b[2] = 0.0;
      }
  for (auto& d : wide) d.y.col(2).setZero();
  EXPECT_EQ(message_of([&] { tpgmm::add(skill, ValidatedDemonstrations(wide), "direct"); }),
            message_of([&] { tpgmm::add(skill, wide, "direct"); }));
  EXPECT_NE(message_of([&] {
              tpgmm::add(skill, wide, "direct");
            }).find("dim 3 does not match the skill's dim 2"),
            std::string::npos);
}

// The one check the driver gained: new demonstrations of a Euclidean addition that declare two
// different spaces are refused across the set (fit always refused such a set).
TEST(ValidatedOnce, AdditionRefusesNewDemonstrationsOfDifferentSpaces) {
  const auto all = read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
  const Skill skill = fit_skill({all.begin(), all.begin() + 2}, k_options(3));
  std::vector<Demonstration> more(all.begin() + 2, all.end());
  more[0].space = parse_space({"R2"}, "test");
  more[1].space = parse_space({"R1", "R1"}, "test");
  ASSERT_FALSE(more[0].space == more[1].space);
  EXPECT_EQ(message_of([&] { validate_demonstrations(more); }),
            "demo '" + more[1].name + "': space differs from demo '" + more[0].name + "'s");
  EXPECT_EQ(message_of([&] { tpgmm::add(skill, more, "direct"); }),
            message_of([&] { validate_demonstrations(more); }));
}

}  // namespace
}  // namespace tpgmm::test
