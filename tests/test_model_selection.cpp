// Choosing K by BIC (tpgmm::select_components, `tpgmm fit -k auto`): the parameter count and the
// criterion against a hand computation, the chosen skill equal to a plain fit with that K, and a
// case with a known number of clusters that BIC must find.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "test_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/local_data.hpp"
#include "tpgmm/model_selection.hpp"

namespace tpgmm {
namespace {

TEST(ModelSelection, ParameterCountByHand) {
  // K = 3, P = 2, D = 2: 2 priors + 3 · 2 · (3 mean + 6 covariance entries) = 56.
  EXPECT_EQ(parameter_count(3, 2, 2), 56);
  // K = 1, P = 1, D = 1: no free prior, a 2-vector and a 2 × 2 symmetric matrix = 5.
  EXPECT_EQ(parameter_count(1, 1, 1), 5);
  // K = 4, P = 3, D = 7 (the sleeve task): 3 + 4 · 3 · (8 + 36) = 531.
  EXPECT_EQ(parameter_count(4, 3, 7), 531);
}

TEST(ModelSelection, TableOnThePbdlibDataMatchesTheDefinition) {
  const auto demos = read_demonstrations(test::data_path("pbdlib-tpgmm01/demos.json"));
  FitOptions o;
  const KSelection sel = select_components(demos, 1, 5, o);
  ASSERT_EQ(sel.candidates.size(), 5u);
  const LocalData data = to_local(demos);
  double best = HUGE_VAL;
  Eigen::Index best_K = 0;
  for (const auto& c : sel.candidates) {
    ASSERT_TRUE(c.failed.empty()) << c.failed;
    // The candidate's log-likelihood is that of a plain fit with its K, recomputed here.
    o.K = c.K;
    const Skill plain = fit_skill(demos, o);
    EXPECT_NEAR(c.loglik, mean_log_likelihood(data, plain.model), 1e-12);
    // BIC = -2 N ll + p ln N, N = 800 (tolerance: rounding of the sum, 1e-12 relative).
    const double expected =
        -2.0 * 800.0 * c.loglik + static_cast<double>(c.parameters) * std::log(800.0);
    EXPECT_NEAR(c.bic, expected, 1e-12 * std::abs(expected));
    if (c.bic < best) best = c.bic, best_K = c.K;
  }
  EXPECT_EQ(sel.best_K, best_K);
  o.K = best_K;
  EXPECT_TRUE(sel.skill.model.isApprox(fit_skill(demos, o).model, 0.0));  // bit for bit
}

// Three well-separated clusters in (t, y): each demonstration has 20 samples near t = 1, 2 and 3
// (sd 0.05), with y Gaussian around a different point per cluster. BIC must pick K = 3 of 1..6.
TEST(ModelSelection, FindsTheNumberOfClusters) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Eigen::Vector2d centres[3] = {{0.0, 0.0}, {2.0, 1.0}, {4.0, -1.0}};
  std::vector<Demonstration> demos;
  for (int m = 0; m < 6; ++m) {
    std::vector<std::pair<double, Eigen::Vector2d>> samples;
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 20; ++k) {
        const double t = 1.0 + c + 0.05 * n01(rng);
        samples.push_back({t, centres[c] + 0.1 * Eigen::Vector2d(n01(rng), n01(rng))});
      }
    }
    std::sort(samples.begin(), samples.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    Demonstration d;
    d.name = "cluster" + std::to_string(m + 1);
    d.t.resize(60);
    d.y.resize(60, 2);
    for (int k = 0; k < 60; ++k) d.t[k] = samples[k].first, d.y.row(k) = samples[k].second;
    d.frames = {FrameTrack(Frame{Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero()})};
    demos.push_back(std::move(d));
  }
  FitOptions o;
  o.reg = 1e-6;
  const KSelection sel = select_components(demos, 1, 6, o);
  EXPECT_EQ(sel.best_K, 3);
  EXPECT_EQ(sel.skill.model.components(), 3);
}

TEST(ModelSelection, BadRangesAreRefused) {
  const auto demos = read_demonstrations(test::data_path("pbdlib-tpgmm01/demos.json"));
  EXPECT_THROW(select_components(demos, 0, 3, {}), InvalidInput);
  EXPECT_THROW(select_components(demos, 4, 3, {}), InvalidInput);
  EXPECT_THROW(select_components(demos, 1, 1000, {}), InvalidInput);
}

}  // namespace
}  // namespace tpgmm
