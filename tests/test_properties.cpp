// Invariants of the library, each checked against an independent reference: a closed form, a
// symmetry of the problem or a hand-computed value, never against an earlier output of our own.
// Every test states its tolerance and why.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "tpgmm/demonstration.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/local_data.hpp"
#include "tpgmm/model.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm {
namespace {

using test::data_path;
using test::load_json;

std::vector<Demonstration> tpgmm01() {
  return read_demonstrations(data_path("pbdlib-tpgmm01/demos.json"));
}

// A small portable generator for the random test inputs (fixed seeds, same numbers everywhere).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : gen_(seed) {}
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(gen_() >> 11) * 0x1.0p-53;
  }
  Eigen::MatrixXd matrix(Eigen::Index r, Eigen::Index c, double lo = -1.0, double hi = 1.0) {
    Eigen::MatrixXd m(r, c);
    for (Eigen::Index k = 0; k < m.size(); ++k) m.data()[k] = uniform(lo, hi);
    return m;
  }
  Eigen::VectorXd vector(Eigen::Index n, double lo = -1.0, double hi = 1.0) {
    return matrix(n, 1, lo, hi);
  }
  // Well conditioned SPD: M M^T + n/2 I, eigenvalues in [n/2, n/2 + n].
  Eigen::MatrixXd spd(Eigen::Index n) {
    const Eigen::MatrixXd m = matrix(n, n);
    Eigen::MatrixXd s =
        m * m.transpose() + 0.5 * static_cast<double>(n) * Eigen::MatrixXd::Identity(n, n);
    return 0.5 * (s + s.transpose());
  }

 private:
  std::mt19937_64 gen_;
};

Eigen::Matrix2d rotation(double angle) {
  Eigen::Matrix2d r;
  r << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  return r;
}

// blockdiag(1, A): how a spatial frame acts on [t; y].
Eigen::MatrixXd lift(const Eigen::MatrixXd& A) {
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(A.rows() + 1, A.cols() + 1);
  out(0, 0) = 1.0;
  out.bottomRightCorner(A.rows(), A.cols()) = A;
  return out;
}

Eigen::VectorXd lift(const Eigen::VectorXd& b) {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(b.size() + 1);
  out.tail(b.size()) = b;
  return out;
}

double normal_pdf(double x, double mean, double var) {
  return std::exp(-0.5 * (x - mean) * (x - mean) / var) / std::sqrt(2.0 * std::numbers::pi * var);
}

// ---- 1. a fitted model is a valid mixture ---------------------------------------------------

void expect_valid_mixture(const Model& m) {
  // Priors: a sum of K numbers that were each divided by N, so rounding is a few ulp; 1e-12.
  EXPECT_NEAR(m.priors().sum(), 1.0, 1e-12);
  EXPECT_GT(m.priors().minCoeff(), 0.0);
  double smallest = INFINITY;
  for (Eigen::Index j = 0; j < m.frames(); ++j) {
    for (Eigen::Index i = 0; i < m.components(); ++i) {
      SCOPED_TRACE("frame " + std::to_string(j + 1) + " component " + std::to_string(i + 1));
      const Eigen::MatrixXd& s = m.sigma(j, i);
      // Exactly symmetric, not up to rounding: the M-step writes both triangles from one value.
      EXPECT_TRUE(s == s.transpose()) << s;
      EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(s).info(), Eigen::Success);
      const double lo = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(s).eigenvalues().minCoeff();
      EXPECT_GT(lo, 0.0);
      smallest = std::min(smallest, lo);
    }
  }
  std::cout << "  smallest covariance eigenvalue: " << smallest << "\n";
}

TEST(FitInvariants, TimeBasedK3DefaultsGivesValidMixture) {
  FitOptions o;
  o.K = 3;
  const FitResult r = fit(tpgmm01(), o);
  EXPECT_EQ(r.model.components(), 3);
  expect_valid_mixture(r.model);
}

TEST(FitInvariants, KMeansK4GivesValidMixture) {
  FitOptions o;
  o.K = 4;
  o.init.method = InitMethod::KMeans;
  const FitResult r = fit(tpgmm01(), o);
  EXPECT_EQ(r.model.components(), 4);
  expect_valid_mixture(r.model);
}

// ---- 2. GMR against the closed-form conditional Gaussian -------------------------------------

TEST(Gmr, OneComponentIsTheConditionalGaussian) {
  Rng rng(20240601);
  for (Eigen::Index D : {1, 2, 3}) {
    SCOPED_TRACE("D = " + std::to_string(D));
    const Gaussian g{rng.vector(1 + D), rng.spd(1 + D)};
    const double t = rng.uniform(-2.0, 2.0);
    Eigen::VectorXd mean(D);
    Eigen::MatrixXd sigma;
    gmr(Eigen::VectorXd::Ones(1), {g}, t, mean, &sigma);

    const double s_tt = g.sigma(0, 0);
    const Eigen::VectorXd s_yt = g.sigma.col(0).tail(D);
    const Eigen::VectorXd expected_mean = g.mu.tail(D) + s_yt / s_tt * (t - g.mu[0]);
    const Eigen::MatrixXd expected_cov =
        g.sigma.bottomRightCorner(D, D) - s_yt * s_yt.transpose() / s_tt;
    // O(1) entries, a handful of operations: 1e-12 absolute is ~1e4 ulp of margin.
    EXPECT_MATRIX_NEAR(mean, expected_mean, 1e-12);
    EXPECT_MATRIX_NEAR(sigma, expected_cov, 1e-12);
  }
}

TEST(Gmr, TwoComponentsIsTheMomentMatchedMixtureOfConditionals) {
  Rng rng(77);
  const Eigen::Index D = 2;
  std::vector<Gaussian> g{{rng.vector(1 + D), rng.spd(1 + D)}, {rng.vector(1 + D), rng.spd(1 + D)}};
  g[0].mu[0] = -0.4;
  g[1].mu[0] = 0.6;
  Eigen::VectorXd priors(2);
  priors << 0.3, 0.7;
  for (double t : {-1.0, 0.0, 0.1, 0.5, 1.5}) {
    SCOPED_TRACE("t = " + std::to_string(t));
    // Written out independently: weights from the 1-D normal densities of t, conditional means and
    // covariances, then the mixture moments E[y] and E[yy^T] - E[y]E[y]^T.
    std::vector<Eigen::VectorXd> m(2);
    std::vector<Eigen::MatrixXd> c(2);
    Eigen::Vector2d w;
    for (int i = 0; i < 2; ++i) {
      const double s_tt = g[i].sigma(0, 0);
      const Eigen::VectorXd s_yt = g[i].sigma.col(0).tail(D);
      w[i] = priors[i] * normal_pdf(t, g[i].mu[0], s_tt);
      m[i] = g[i].mu.tail(D) + s_yt / s_tt * (t - g[i].mu[0]);
      c[i] = g[i].sigma.bottomRightCorner(D, D) - s_yt * s_yt.transpose() / s_tt;
    }
    w /= w.sum();
    ASSERT_GT(w.minCoeff(), 0.05) << "both components must matter for this test";
    const Eigen::VectorXd expected_mean = w[0] * m[0] + w[1] * m[1];
    const Eigen::MatrixXd second =
        w[0] * (c[0] + m[0] * m[0].transpose()) + w[1] * (c[1] + m[1] * m[1].transpose());
    const Eigen::MatrixXd expected_cov = second - expected_mean * expected_mean.transpose();

    Eigen::VectorXd mean(D);
    Eigen::MatrixXd sigma;
    gmr(priors, g, t, mean, &sigma);
    // O(1) entries; the raw-moment form above cancels about one digit: 1e-12 absolute.
    EXPECT_MATRIX_NEAR(mean, expected_mean, 1e-12);
    EXPECT_MATRIX_NEAR(sigma, expected_cov, 1e-12);
  }
}

// ---- 3. product of Gaussians ------------------------------------------------------------------

TEST(ProductOfGaussians, OneFrameIsTheAffineMapOfTheComponent) {
  Rng rng(3);
  const Eigen::Index K = 2, D = 2;
  Model m(K, 1, D);
  for (Eigen::Index i = 0; i < K; ++i) {
    m.mu(0, i) = rng.vector(1 + D);
    m.sigma(0, i) = rng.spd(1 + D);
  }
  const Frame f{1.3 * rotation(0.7), rng.vector(D)};
  const std::vector<Gaussian> g = product_of_gaussians(m, {f});
  ASSERT_EQ(g.size(), 2u);
  for (Eigen::Index i = 0; i < K; ++i) {
    const Eigen::MatrixXd A = lift(f.A);
    // Entries up to ~10 and a double inversion of a matrix with condition number < 10:
    // rounding ~1e-14; 1e-12 absolute.
    EXPECT_MATRIX_NEAR(g[i].mu, A * m.mu(0, i) + lift(f.b), 1e-12);
    EXPECT_MATRIX_NEAR(g[i].sigma, A * m.sigma(0, i) * A.transpose(), 1e-12);
  }
}

TEST(ProductOfGaussians, TwoIdenticalFramesHalveTheCovariance) {
  Rng rng(4);
  const Eigen::Index K = 3, D = 2;
  Model m(K, 2, D);
  for (Eigen::Index i = 0; i < K; ++i) {
    m.mu(0, i) = m.mu(1, i) = rng.vector(1 + D);
    m.sigma(0, i) = m.sigma(1, i) = rng.spd(1 + D);
  }
  const Frame f{0.8 * rotation(-1.1), rng.vector(D)};
  const std::vector<Gaussian> g = product_of_gaussians(m, {f, f});
  for (Eigen::Index i = 0; i < K; ++i) {
    const Eigen::MatrixXd A = lift(f.A);
    // N(x|m,S)^2 ∝ N(x|m,S/2). Same rounding budget as above: 1e-12 absolute.
    EXPECT_MATRIX_NEAR(g[i].mu, A * m.mu(0, i) + lift(f.b), 1e-12);
    EXPECT_MATRIX_NEAR(g[i].sigma, 0.5 * A * m.sigma(0, i) * A.transpose(), 1e-12);
  }
}

// ---- 4. affine equivariance ---------------------------------------------------------------------

// y' = R y + c and frames A' = R A, b' = R b + c leave the local data A'^{-1}(y' - b') unchanged.
std::vector<Demonstration> moved(std::vector<Demonstration> demos, const Eigen::Matrix2d& R,
                                 const Eigen::Vector2d& c) {
  for (auto& d : demos) {
    d.y = ((R * d.y.transpose()).colwise() + c).transpose();
    for (auto& track : d.frames) {
      for (auto& f : track.samples) {
        f.A = R * f.A;
        f.b = R * f.b + c;
      }
    }
  }
  return demos;
}

TEST(AffineEquivariance, MovingDataAndFramesTogetherMovesOnlyTheReproduction) {
  const Eigen::Matrix2d R = 1.7 * rotation(0.6);
  const Eigen::Vector2d c(0.3, -1.2);
  const auto demos = tpgmm01();
  const auto demos2 = moved(demos, R, c);
  FitOptions o;
  o.K = 3;
  const FitResult a = fit(demos, o);
  const FitResult b = fit(demos2, o);

  // The local data agree to rounding (a few ulp), and EM is a smooth map of them for a fixed
  // number of iterations: 1e-9 relative leaves ~1e6 of margin.
  EXPECT_EQ(a.report.iterations, b.report.iterations);
  const double dm = b.model.max_relative_difference(a.model);
  std::cout << "  local models: max relative difference " << dm << "\n";
  EXPECT_LE(dm, 1e-9);

  double extent = 0.0;
  for (const auto& d : demos2) extent = std::max(extent, d.y.cwiseAbs().maxCoeff());
  const double rs = R.cwiseAbs().maxCoeff();
  double worst = 0.0;
  for (std::size_t k = 0; k < demos.size(); ++k) {
    SCOPED_TRACE(demos[k].name);
    const Trajectory t1 = reproduce(a.model, demos[k].frames, demos[k].t);
    const Trajectory t2 = reproduce(b.model, demos2[k].frames, demos2[k].t);
    const Eigen::MatrixXd expected = ((R * t1.mean.transpose()).colwise() + c).transpose();
    // 1e-9 scaled by the extent of the moved data (reproduce' = R reproduce + c).
    EXPECT_MATRIX_NEAR(t2.mean, expected, 1e-9 * extent);
    worst = std::max(worst, (t2.mean - expected).cwiseAbs().maxCoeff() / extent);
    double sigma_scale = 0.0;
    for (const auto& s : t1.sigma) sigma_scale = std::max(sigma_scale, s.cwiseAbs().maxCoeff());
    for (std::size_t n = 0; n < t1.sigma.size(); ++n) {
      // Covariances move by R S R^T: 1e-9 of their scale times |R|^2.
      EXPECT_MATRIX_NEAR(t2.sigma[n], R * t1.sigma[n] * R.transpose(),
                         1e-9 * sigma_scale * rs * rs);
    }
  }
  std::cout << "  reproductions: max |mean' - (R mean + c)| / extent = " << worst << "\n";
}

// ---- 5. a converged model is (nearly) a fixed point of EM -------------------------------------

TEST(EmFixedPoint, RefittingTheEmFixedPointLeavesItUnchanged) {
  // EM with reg·I added in every M-step is a fixed-point iteration of its own (regularised) map;
  // LL is not monotone under it, so its stop rule can fire anywhere. Iterated long enough with
  // neither stop rule allowed to fire (min_iter = max_iter = 400), it reaches the fixed point:
  // then a full default refit, and a single step, change it only by rounding.
  // Measured: ~3e-16 (K=3) and ~2e-15 (K=4) relative; tolerance 1e-9.
  const auto demos = tpgmm01();
  const LocalData data = to_local(demos);
  for (const Eigen::Index K : {3, 4}) {
    SCOPED_TRACE("K = " + std::to_string(K));
    FitOptions o;
    o.K = K;
    FitOptions run = o;
    run.min_iter = run.max_iter = 400;
    const Model fixed = em(data, fit(demos, o).model, run).model;
    const FitResult again = em(data, fixed, o);
    FitOptions one = o;
    one.max_iter = 1;
    const FitResult step = em(data, fixed, one);
    EXPECT_EQ(step.report.iterations, 1);
    const double d = again.model.max_relative_difference(fixed);
    const double d1 = step.model.max_relative_difference(fixed);
    std::cout << "  K=" << K << ": default refit (" << again.report.iterations
              << " iterations) max relative change " << d << ", one step " << d1 << "\n";
    EXPECT_LE(d, 1e-9);
    EXPECT_LE(d1, 1e-9);
  }
}

TEST(EmFixedPoint, RefittingAModelThatConvergedByTheGainRuleChangesItLittle) {
  // fit's own stop (mean LL gains < tol = 1e-5) leaves the parameters on a flat, slow direction:
  // K=4 stops by the gain rule after 22 steps and a default refit (6 more steps) moves it by a
  // measured 6.1e-3 relative, LL by 4e-5; tolerances 3e-2 and 10·tol per step. (With K=3 the
  // fit stops on an LL *decrease* after 8 steps, 0.42 relative away from the fixed point: see
  // RefittingTheEmFixedPointLeavesItUnchanged for the property that holds there.)
  const auto demos = tpgmm01();
  FitOptions o;
  o.K = 4;
  const FitResult first = fit(demos, o);
  ASSERT_EQ(first.report.stop, StopReason::Converged);
  const FitResult again = em(to_local(demos), first.model, o);
  const double d = again.model.max_relative_difference(first.model);
  std::cout << "  refit: " << again.report.iterations << " more iterations, max relative change "
            << d << ", loglik " << first.report.loglik << " -> " << again.report.loglik << "\n";
  EXPECT_LE(d, 3e-2);
  EXPECT_NEAR(again.report.loglik, first.report.loglik, 10.0 * o.tol * again.report.iterations);
}

TEST(EmFixedPoint, MinIterZeroComparesFromTheSecondStep) {
  // With min_iter = 0 the first gain exists at step 2: a huge tol must stop exactly there.
  const auto demos = tpgmm01();
  FitOptions o;
  o.K = 3;
  o.min_iter = 0;
  o.tol = 1e9;
  const LocalData data = to_local(demos);
  const FitResult r = em(data, init_time_based(data, 3, o.init), o);
  EXPECT_EQ(r.report.iterations, 2);
  EXPECT_EQ(r.report.loglik_trace.size(), 2u);
  EXPECT_TRUE(r.report.converged);
}

// ---- 6. same input, same output ---------------------------------------------------------------

TEST(Determinism, SameInputGivesBitIdenticalModelsSkillsAndReproductions) {
  const auto demos = tpgmm01();
  for (const InitMethod method : {InitMethod::TimeBased, InitMethod::KMeans}) {
    SCOPED_TRACE(method == InitMethod::TimeBased ? "time" : "kmeans");
    FitOptions o;
    o.K = 4;
    o.init.method = method;
    o.init.seed = 12345;
    const Skill a = fit_skill(demos, o);
    const Skill b = fit_skill(demos, o);
    // Bit for bit: no tolerance.
    EXPECT_TRUE(a.model == b.model);
    EXPECT_EQ(a.fit.loglik_trace, b.fit.loglik_trace);
    EXPECT_EQ(skill_to_json(a), skill_to_json(b));
    const Trajectory ta = reproduce(a.model, demos[2].frames, demos[2].t);
    const Trajectory tb = reproduce(b.model, demos[2].frames, demos[2].t);
    EXPECT_TRUE(ta.mean == tb.mean);
    EXPECT_TRUE(ta.sigma == tb.sigma);
  }
}

// ---- 7. round trips ---------------------------------------------------------------------------

void expect_same_demos(const std::vector<Demonstration>& a, const std::vector<Demonstration>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    SCOPED_TRACE(a[k].name);
    EXPECT_EQ(a[k].name, b[k].name);
    EXPECT_TRUE(a[k].t == b[k].t);
    EXPECT_TRUE(a[k].y.rows() == b[k].y.rows() && a[k].y == b[k].y);
    EXPECT_TRUE(a[k].frames == b[k].frames);
  }
}

void expect_same_skill(const Skill& a, const Skill& b) {
  EXPECT_TRUE(a.model == b.model);
  EXPECT_TRUE(a.memory == b.memory);
  EXPECT_TRUE(a.history == b.history);
  EXPECT_EQ(a.fit.iterations, b.fit.iterations);
  EXPECT_EQ(a.fit.converged, b.fit.converged);
  EXPECT_EQ(a.fit.stop, b.fit.stop);
  EXPECT_EQ(a.fit.loglik, b.fit.loglik);
  EXPECT_EQ(a.fit.loglik_trace, b.fit.loglik_trace);
  EXPECT_EQ(a.fit.reg, b.fit.reg);
  EXPECT_EQ(a.fit.message, b.fit.message);
}

TEST(RoundTrip, SkillThroughJsonIsBitExact) {
  FitOptions o;
  o.K = 3;
  const Skill s = fit_skill(tpgmm01(), o);
  const std::string text = skill_to_json(s);
  const Skill back = parse_skill(text, "round trip");
  expect_same_skill(s, back);
  EXPECT_EQ(skill_to_json(back), text);
}

TEST(RoundTrip, DemonstrationsThroughJsonAreBitExact) {
  const auto demos = tpgmm01();
  const auto back = parse_demonstrations(demonstrations_to_json(demos), "round trip");
  expect_same_demos(demos, back);
}

// demo01..04 with frame 2 moving along the demonstration (rotating and sliding).
std::vector<Demonstration> with_moving_frame(std::vector<Demonstration> demos) {
  for (auto& d : demos) {
    const Frame f0 = d.frames[1].samples.front();
    std::vector<Frame> per_sample;
    for (Eigen::Index k = 0; k < d.samples(); ++k) {
      const double s = static_cast<double>(k) / static_cast<double>(d.samples());
      per_sample.push_back({rotation(0.3 * s) * f0.A, f0.b + Eigen::Vector2d(0.2 * s, -0.1 * s)});
    }
    d.frames[1] = FrameTrack(std::move(per_sample));
  }
  return demos;
}

TEST(RoundTrip, PerSampleFramesThroughJsonAreBitExact) {
  const auto demos = with_moving_frame(tpgmm01());
  ASSERT_FALSE(demos[0].frames[1].is_constant());
  const auto back = parse_demonstrations(demonstrations_to_json(demos), "round trip");
  expect_same_demos(demos, back);
  ASSERT_FALSE(back[0].frames[1].is_constant());

  // ... and in a skill's memory.
  FitOptions o;
  o.K = 3;
  const Skill s = fit_skill(demos, o);
  const Skill sb = parse_skill(skill_to_json(s), "round trip");
  expect_same_skill(s, sb);
  ASSERT_FALSE(sb.memory.demos[0].frames[1].is_constant());
}

// The model of K = 3 on pbdlib-tpgmm01 that the per-sample frame tests reproduce.
Model tpgmm01_k3(const std::vector<Demonstration>& demos) {
  FitOptions o;
  o.K = 3;
  return fit(demos, o).model;
}

TEST(RoundTrip, PerSampleTrackOfEqualFramesReproducesLikeTheConstantFrame) {
  const auto demos = tpgmm01();
  const Model model = tpgmm01_k3(demos);
  const Demonstration& d = demos[1];
  TaskParameters per_sample = d.frames;
  for (auto& track : per_sample) {
    track = FrameTrack(std::vector<Frame>(static_cast<std::size_t>(d.samples()), track.at(0)));
    ASSERT_FALSE(track.is_constant());
  }
  const Trajectory a = reproduce(model, d.frames, d.t);
  const Trajectory b = reproduce(model, per_sample, d.t);
  // Equal tracks are collapsed to constant frames (the same arithmetic); 1e-12 absolute on O(1)
  // positions and covariances. The per-sample path itself is the next test's.
  EXPECT_MATRIX_NEAR(b.mean, a.mean, 1e-12);
  ASSERT_EQ(a.sigma.size(), b.sigma.size());
  for (std::size_t n = 0; n < a.sigma.size(); ++n)
    EXPECT_MATRIX_NEAR(b.sigma[n], a.sigma[n], 1e-12);
}

// Per-sample frame tracks that really move (every sample its own frame, both frames: a rotation
// of up to 0.05 rad and a shift of up to 0.05, different at every sample, so no track is constant
// in value and reproduce() cannot collapse it) reproduce as the product of Gaussians (eq. 1-2)
// and GMR on time (eq. 3-5) written out here, sample by sample, from the model's parameters:
// per component, precisions of the mapped Gaussians A_j Sigma A_j^T summed, the mean from the
// precision-weighted mapped means; then the weights pi_i N(t | mu_t, sigma_tt), the conditional
// means and covariances, and the mixture's moments. O(1) positions and covariances, a few
// 3 x 3 inversions of well-conditioned matrices and the raw-moment covariance (one digit of
// cancellation): 1e-11 absolute (measured 8e-14).
TEST(RoundTrip, PerSampleTracksReproduceAsTheProductsWrittenOutSampleBySample) {
  const auto demos = tpgmm01();
  const Model model = tpgmm01_k3(demos);
  const Demonstration& d = demos[1];
  const Eigen::Index T = d.samples(), D = model.dim(), K = model.components(), P = model.frames();
  TaskParameters moving = d.frames;
  for (std::size_t j = 0; j < moving.size(); ++j) {
    const Frame f0 = d.frames[j].at(0);
    std::vector<Frame> track;
    for (Eigen::Index k = 0; k < T; ++k) {
      const double u = static_cast<double>(k) + 1.7 * static_cast<double>(j);
      track.push_back({rotation(0.05 * std::sin(0.37 * u)) * f0.A,
                       f0.b + 0.05 * Eigen::Vector2d(std::cos(0.23 * u), std::sin(0.41 * u))});
    }
    moving[j] = FrameTrack(std::move(track));
  }
  const Trajectory tr = reproduce(model, moving, d.t);
  ASSERT_EQ(tr.mean.rows(), T);
  ASSERT_EQ(tr.sigma.size(), static_cast<std::size_t>(T));
  double worst = 0.0, moved = 0.0;
  const Trajectory still = reproduce(model, d.frames, d.t);
  for (Eigen::Index k = 0; k < T; ++k) {
    const double t = d.t[k];
    std::vector<Eigen::VectorXd> m(static_cast<std::size_t>(K));
    std::vector<Eigen::MatrixXd> c(static_cast<std::size_t>(K));
    Eigen::VectorXd w(K);
    for (Eigen::Index i = 0; i < K; ++i) {
      Eigen::MatrixXd precision = Eigen::MatrixXd::Zero(D + 1, D + 1);
      Eigen::VectorXd weighted = Eigen::VectorXd::Zero(D + 1);
      for (Eigen::Index j = 0; j < P; ++j) {
        const Frame& f = moving[static_cast<std::size_t>(j)].at(k);
        const Eigen::MatrixXd A = lift(f.A);
        const Eigen::MatrixXd S = A * model.sigma(j, i) * A.transpose();
        const Eigen::MatrixXd Sinv = S.inverse();
        precision += Sinv;
        weighted += Sinv * (A * model.mu(j, i) + lift(f.b));
      }
      const Eigen::MatrixXd sigma = precision.inverse();
      const Eigen::VectorXd mu = sigma * weighted;
      const double s_tt = sigma(0, 0);
      const Eigen::VectorXd s_yt = sigma.col(0).tail(D);
      w[i] = model.priors()[i] * normal_pdf(t, mu[0], s_tt);
      m[static_cast<std::size_t>(i)] = mu.tail(D) + s_yt / s_tt * (t - mu[0]);
      c[static_cast<std::size_t>(i)] =
          sigma.bottomRightCorner(D, D) - s_yt * s_yt.transpose() / s_tt;
    }
    w /= w.sum();
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(D);
    Eigen::MatrixXd second = Eigen::MatrixXd::Zero(D, D);
    for (Eigen::Index i = 0; i < K; ++i) {
      const auto& mi = m[static_cast<std::size_t>(i)];
      mean += w[i] * mi;
      second += w[i] * (c[static_cast<std::size_t>(i)] + mi * mi.transpose());
    }
    const Eigen::MatrixXd cov = second - mean * mean.transpose();
    worst = std::max(
        {worst, (tr.mean.row(k).transpose() - mean).cwiseAbs().maxCoeff(),
         (Eigen::MatrixXd(tr.sigma[static_cast<std::size_t>(k)]) - cov).cwiseAbs().maxCoeff()});
    moved = std::max(moved, (still.mean.row(k) - tr.mean.row(k)).cwiseAbs().maxCoeff());
  }
  std::printf(
      "per-sample tracks: largest difference to the products written out %.3g; the moving frames "
      "move the reproduction by up to %.3g\n",
      worst, moved);
  EXPECT_LT(worst, 1e-11);
  // The perturbation matters: the reproduction with the moving frames is not the constant one
  // (measured 0.066; a per-sample path that used each track's first frame would show 0 here and
  // fail the comparison above).
  EXPECT_GT(moved, 1e-3);
}

// ---- 8. moving average and eq. 17 ----------------------------------------------------------

TEST(MovingAverage, WindowOneIsTheIdentity) {
  Rng rng(8);
  const Eigen::MatrixXd y = rng.matrix(17, 3);
  EXPECT_TRUE(moving_average(y, 1) == y);  // exact
}

TEST(MovingAverage, HandComputedWindowsTwoAndThree) {
  Eigen::MatrixXd y(4, 2);
  y << 1, 10, 3, 20, 5, 0, 10, -4;
  // Causal, shortened at the start: out(k) = mean(y(max(0, k-w+1)..k)). Every value below is
  // exact in binary, so the tolerance is 1e-15 only for the running-sum arithmetic.
  Eigen::MatrixXd w2(4, 2);
  w2 << 1, 10, 2, 15, 4, 10, 7.5, -2;
  EXPECT_MATRIX_NEAR(moving_average(y, 2), w2, 1e-15);
  Eigen::MatrixXd w3(4, 2);
  w3 << 1, 10, 2, 15, 3, 10, 6, 16.0 / 3.0;
  EXPECT_MATRIX_NEAR(moving_average(y, 3), w3, 1e-15);
  // A window longer than the data: the running mean of the prefix.
  Eigen::MatrixXd w9(4, 2);
  w9 << 1, 10, 2, 15, 3, 10, 4.75, 6.5;
  EXPECT_MATRIX_NEAR(moving_average(y, 9), w9, 1e-15);
}

TEST(MeanEuclideanError, HandComputedThreeFourFive) {
  Eigen::MatrixXd rep(4, 2), dem(4, 2);
  rep << 0, 0, 1, 1, 2, 2, -1, 5;
  dem << 3, 4, 7, 9, 2, 2, -4, 1;
  // Distances 5, 10, 0, 5: mean 5 (eq. 17). An RMS would give sqrt(150/4) = 6.12...
  EXPECT_NEAR(mean_euclidean_error(rep, dem), 5.0, 1e-15);
  EXPECT_NEAR(mean_euclidean_error(dem, rep), 5.0, 1e-15);
  EXPECT_EQ(mean_euclidean_error(rep, rep), 0.0);
}

// ---- 9. time-based initialisation bins -------------------------------------------------------

TEST(TimeBasedInit, BinCountsMatchTheReference) {
  const auto ref = load_json(data_path("pbdlib-tpgmr01/reference-k4-reg1e-8.json"));
  const auto& settings = ref["settings"];
  const auto K = settings["nbStates"].get<Eigen::Index>();
  const double scale = settings["time_scale"].get<double>();
  auto demos = read_demonstrations(data_path("pbdlib-tpgmr01/demos.json"));
  for (auto& d : demos) {
    for (Eigen::Index k = 0; k < d.samples(); ++k) d.t[k] = d.t[k] * scale;  // IEEE t * 0.1
  }
  const LocalData data = to_local(demos);
  const auto N = static_cast<double>(data.N);
  ASSERT_EQ(data.N, settings["n_training_samples"].get<Eigen::Index>());
  const Eigen::VectorXd closed = test::vec(settings["init_bin_counts_closed_last_bin"]);
  const Eigen::VectorXd open = test::vec(settings["init_bin_counts"]);

  // Closed last bin: every sample is in a bin, priors = counts / N. Counts are integers < 1000,
  // recovered from priors·N to within rounding: 1e-9.
  InitOptions o;
  o.close_last_bin = true;
  const Model mc = init_time_based(data, K, o);
  EXPECT_MATRIX_NEAR(Eigen::MatrixXd(mc.priors() * N), Eigen::MatrixXd(closed), 1e-9);
  EXPECT_NEAR((mc.priors() * N).sum(), N, 1e-9);
  EXPECT_EQ(closed.sum(), N);

  // Open last bin (pbdlib): the samples at exactly t_max are in no bin.
  o.close_last_bin = false;
  const Model mo = init_time_based(data, K, o);
  const double at_tmax = (data.t.array() == data.t.maxCoeff()).cast<double>().sum();
  EXPECT_EQ(at_tmax, static_cast<double>(demos.size()));  // one per demo: all end together
  EXPECT_EQ(open.sum(), N - at_tmax);
  EXPECT_MATRIX_NEAR(Eigen::MatrixXd(mo.priors() * open.sum()), Eigen::MatrixXd(open), 1e-9);
  EXPECT_NEAR(mo.priors().sum(), 1.0, 1e-12);
}

// ---- the time axis -----------------------------------------------------------------------------

// One check of a time axis (validate_time_axis) behind demonstrations and a skill's remembered
// demonstrations: the same three messages, each naming the place and the 1-based sample.
TEST(TimeAxis, OneCheckWithTheSameMessagesEverywhere) {
  const auto message = [](const auto& f) {
    try {
      f();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  Eigen::VectorXd t(3);
  t << 0.1, 0.2, 0.3;
  EXPECT_EQ(message([&] { validate_time_axis(t, "here"); }), "no error");
  EXPECT_EQ(message([&] { validate_time_axis(Eigen::VectorXd(0), "here"); }),
            "here: has no samples");
  t[1] = NAN;
  EXPECT_EQ(message([&] { validate_time_axis(t, "here"); }), "here: t[2] is not finite");
  t << 0.1, 0.3, 0.3;
  EXPECT_EQ(message([&] { validate_time_axis(t, "here"); }),
            "here: time not increasing at sample 3 (0.3 then 0.3)");

  // A demonstration and a skill's memory of it give the check's message for their place.
  Demonstration d{"d1",
                  t,
                  Eigen::MatrixXd::Zero(3, 2),
                  {FrameTrack(Frame{Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero()})},
                  {}};
  EXPECT_EQ(message([&] { validate_demonstration(d, 2, 1); }),
            "demo 'd1': time not increasing at sample 3 (0.3 then 0.3)");
  Skill skill;
  skill.model = Model(1, 1, 2);
  skill.memory.sample_count = 3;
  skill.memory.demos.push_back({"d1", t, d.frames});
  EXPECT_EQ(message([&] { validate_skill(skill, "s.json"); }),
            "s.json: memory demo 'd1': time not increasing at sample 3 (0.3 then 0.3)");
}

}  // namespace
}  // namespace tpgmm
