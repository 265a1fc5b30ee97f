// The one-pass EM (src/em.cpp) against the textbook two-pass EM written out here (densities by
// explicit inverse and determinant, normalised responsibilities, centred scatter) for every
// dimension the library dispatches on (1 + D = 2..5 fixed-size, 6 the dynamic code) and sample
// counts that are not a multiple of the block; a kept workspace, threads, the final
// log-likelihood switch, and data given block by block.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>
#include <vector>

#include "test_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"
#include "vector_exp.hpp"

namespace tpgmm {
namespace {

// P frames of N samples in 1 + D columns: K clusters along time, each frame a different affine
// image of the same points.
LocalData clusters(Eigen::Index N, Eigen::Index P, Eigen::Index D, Eigen::Index K,
                   std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  LocalData data;
  data.P = P;
  data.D = D;
  data.N = N;
  data.t = Eigen::VectorXd::LinSpaced(N, 0.0, 2.0);
  Eigen::MatrixXd base(N, D + 1);
  for (Eigen::Index n = 0; n < N; ++n) {
    const double c = static_cast<double>(n % K);
    base(n, 0) = data.t[n];
    for (Eigen::Index d = 1; d <= D; ++d)
      base(n, d) = std::cos(c + static_cast<double>(d)) + 0.3 * g(rng) + 0.1 * base(n, 0);
  }
  for (Eigen::Index j = 0; j < P; ++j) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Identity(D + 1, D + 1);
    A.bottomRightCorner(D, D) += 0.2 * static_cast<double>(j + 1) * Eigen::MatrixXd::Ones(D, D);
    Eigen::MatrixXd X = base * A.transpose();
    X.rightCols(D).array() += 3.0 * static_cast<double>(j);
    data.X.push_back(std::move(X));
  }
  return data;
}

// One textbook E+M step; returns the mean log-likelihood of `m` before the step.
double textbook_step(const LocalData& data, Model& m, double reg) {
  const Eigen::Index K = m.components(), N = data.N, var = data.D + 1;
  Eigen::MatrixXd p(N, K);
  for (Eigen::Index i = 0; i < K; ++i) {
    for (Eigen::Index n = 0; n < N; ++n) {
      double v = m.priors()[i];
      for (Eigen::Index j = 0; j < data.P; ++j) {
        const Eigen::VectorXd d =
            data.X[static_cast<std::size_t>(j)].row(n).transpose() - m.mu(j, i);
        const Eigen::MatrixXd& S = m.sigma(j, i);
        v *=
            std::exp(-0.5 * d.dot(S.inverse() * d)) /
            std::sqrt(std::pow(2.0 * std::numbers::pi, static_cast<double>(var)) * S.determinant());
      }
      p(n, i) = v;
    }
  }
  const Eigen::VectorXd total = p.rowwise().sum();
  const double ll = total.array().log().mean();
  const Eigen::MatrixXd h = p.array().colwise() / total.array();
  for (Eigen::Index i = 0; i < K; ++i) {
    const double w = h.col(i).sum();
    m.priors()[i] = w / static_cast<double>(N);
    for (Eigen::Index j = 0; j < data.P; ++j) {
      const Eigen::MatrixXd& X = data.X[static_cast<std::size_t>(j)];
      const Eigen::VectorXd mu = X.transpose() * h.col(i) / w;
      const Eigen::MatrixXd c = X.rowwise() - mu.transpose();
      m.mu(j, i) = mu;
      m.sigma(j, i) =
          c.transpose() * h.col(i).asDiagonal() * c / w + reg * Eigen::MatrixXd::Identity(var, var);
    }
  }
  return ll;
}

// The E-step's exp (detail::exp_shifted) against std::exp on every representable range: within
// 4e-16 relative on [-708, 0] (a few ulp; measured worst 2.2e-16), exactly 0 below -708 where
// exp is subnormal or 0, exactly 1 at 0, and an odd count (the scalar tail) done the same way.
TEST(ExpShifted, WithinAFewUlpOfStdExp) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-800.0, 0.0);
  std::vector<double> x(100001), m(x.size());
  for (std::size_t n = 0; n < x.size(); ++n) {
    m[n] = 5.0 * static_cast<double>(n % 7) - 10.0;  // arbitrary shifts, v <= m
    const double d = n < 70800 ? -static_cast<double>(n) * 0.01 : u(rng);
    x[n] = m[n] + d;
  }
  std::vector<double> v = x;
  detail::exp_shifted(v.data(), m.data(), static_cast<Eigen::Index>(v.size()));
  double worst = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    const double d = x[n] - m[n];
    if (d < -708.0) {
      ASSERT_EQ(v[n], 0.0) << "at " << d;
    } else {
      worst = std::max(worst, std::abs(v[n] / std::exp(d) - 1.0));
    }
  }
  EXPECT_LE(worst, 4e-16);
  EXPECT_EQ(v[0], 1.0);  // exp(0) exactly
}

struct Shape {
  Eigen::Index N, P, D, K;
};

class OnePass : public ::testing::TestWithParam<Shape> {};

// Three EM steps equal three textbook steps to 1e-11 relative (the explicit inverse of the
// reference loses a few digits itself), the trace to 1e-12, and the returned model's
// log-likelihood equals the textbook's of it.
TEST_P(OnePass, EqualsTheTextbookTwoPassEm) {
  const Shape s = GetParam();
  const LocalData data = clusters(s.N, s.P, s.D, s.K, 5);
  const Model init = init_time_based(data, s.K);
  FitOptions o;
  o.K = s.K;
  o.min_iter = 10;  // above max_iter: the stopping test never applies, exactly max_iter steps
  o.max_iter = 3;
  const FitResult r = em(data, init, o);
  ASSERT_EQ(r.report.iterations, 3);
  Model m = init;
  for (int n = 0; n < 3; ++n) {
    EXPECT_NEAR(r.report.loglik_trace[static_cast<std::size_t>(n)], textbook_step(data, m, o.reg),
                1e-12)
        << "LL(" << n + 1 << ")";
  }
  EXPECT_LT(r.model.max_relative_difference(m), 1e-11);
  Model after = m;
  EXPECT_NEAR(r.report.loglik, textbook_step(data, after, o.reg), 1e-12);
  EXPECT_EQ(r.report.loglik_of, LogLikOf::ReturnedModel);
  EXPECT_NEAR(mean_log_likelihood(data, m), r.report.loglik, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Dimensions, OnePass,
                         ::testing::Values(Shape{700, 1, 1, 2}, Shape{1500, 2, 2, 3},
                                           Shape{1031, 3, 3, 4}, Shape{2049, 2, 4, 3},
                                           Shape{1100, 2, 5, 3}));

// Threads: the same count gives the same model bit for bit; 1 against 2 and 3 threads differ at
// rounding level only (the sums are reduced in another order): 1e-12 relative.
TEST(OnePassThreads, SameCountBitForBitOtherCountsAtRoundingLevel) {
  const LocalData data = clusters(20011, 2, 2, 4, 9);
  const Model init = init_time_based(data, 4);
  FitOptions o;
  o.K = 4;
  o.threads = 1;
  const FitResult one = em(data, init, o);
  for (int threads : {2, 3}) {
    o.threads = threads;
    const FitResult a = em(data, init, o);
    const FitResult b = em(data, init, o);
    EXPECT_EQ(a.model.priors(), b.model.priors()) << threads;
    for (Eigen::Index j = 0; j < 2; ++j) {
      for (Eigen::Index i = 0; i < 4; ++i) {
        EXPECT_EQ(a.model.mu(j, i), b.model.mu(j, i)) << threads;
        EXPECT_EQ(a.model.sigma(j, i), b.model.sigma(j, i)) << threads;
      }
    }
    EXPECT_EQ(a.report.loglik_trace, b.report.loglik_trace);
    EXPECT_EQ(a.report.iterations, one.report.iterations);
    EXPECT_LT(a.model.max_relative_difference(one.model), 1e-12) << threads << " threads";
    EXPECT_NEAR(a.report.loglik, one.report.loglik, 1e-12);
  }
}

// A kept workspace gives what a fresh one gives, bit for bit, also after a call of another shape.
TEST(OnePassWorkspace, ReusedAcrossCallsAndShapes) {
  const LocalData a = clusters(3000, 2, 2, 3, 1), b = clusters(1200, 1, 4, 2, 2);
  FitOptions oa, ob;
  oa.K = 3;
  ob.K = 2;
  ob.threads = 2;
  EmWorkspace ws;
  const FitResult fa = em(a, init_time_based(a, 3), oa, ws);
  const FitResult fb = em(b, init_time_based(b, 2), ob, ws);
  const FitResult fa2 = em(a, init_time_based(a, 3), oa, ws);
  EXPECT_EQ(fa.report.loglik_trace, em(a, init_time_based(a, 3), oa).report.loglik_trace);
  EXPECT_EQ(fb.report.loglik_trace, em(b, init_time_based(b, 2), ob).report.loglik_trace);
  EXPECT_EQ(fa2.report.loglik_trace, fa.report.loglik_trace);
  EXPECT_EQ(fa2.model.max_relative_difference(fa.model), 0.0);
}

// final_loglik = false: no extra pass; the report's log-likelihood is the trace's last value,
// the model the last step started from, and says so; the model is unchanged.
TEST(OnePassFinalLogLik, OffReportsTheLastStepsModel) {
  const LocalData data = clusters(2500, 2, 2, 3, 4);
  FitOptions o;
  o.K = 3;
  const FitResult on = em(data, init_time_based(data, 3), o);
  o.final_loglik = false;
  const FitResult off = em(data, init_time_based(data, 3), o);
  EXPECT_EQ(off.report.loglik_of, LogLikOf::LastStepStart);
  EXPECT_EQ(off.report.loglik, off.report.loglik_trace.back());
  EXPECT_EQ(off.model.max_relative_difference(on.model), 0.0);
  EXPECT_EQ(on.report.loglik, mean_log_likelihood(data, on.model));
}

// Samples [n0, n0 + n) of `data` as a LocalData of their own (one block of a block source).
LocalData slice(const LocalData& data, Eigen::Index n0, Eigen::Index n) {
  LocalData b;
  b.P = data.P;
  b.D = data.D;
  b.N = n;
  b.t = data.t.segment(n0, n);
  for (const Eigen::MatrixXd& X : data.X) b.X.push_back(X.middleRows(n0, n));
  return b;
}

// The data given block by block (each block made when it is asked for, as a reader of a file too
// large for memory would) give the model of the data given whole: the same iterations, the
// trace and the model to 1e-12 (blocks of 700 and 1, not multiples of the EM's 512-sample block,
// so the sums are added in another order), for 1 and 2 threads; blocks of 1024 samples give it
// bit for bit with one thread (the same blocks of 512, the same order).
TEST(BlockInput, SameModelAsTheWholeData) {
  const LocalData data = clusters(12345, 2, 2, 4, 21);
  const Model init = init_time_based(data, 4);
  for (int threads : {1, 2}) {
    FitOptions o;
    o.K = 4;
    o.threads = threads;
    const FitResult whole = em(data, init, o);
    for (Eigen::Index size : {Eigen::Index{700}, Eigen::Index{1}, Eigen::Index{1024}}) {
      if (size == 1 && threads == 2) continue;  // 12345 blocks of one sample: slow, nothing new
      int passes = 0;
      LocalDataBlocks blocks;
      blocks.P = data.P;
      blocks.D = data.D;
      blocks.for_each_block = [&](const std::function<void(const LocalData&)>& visit) {
        ++passes;
        for (Eigen::Index n0 = 0; n0 < data.N; n0 += size)
          visit(slice(data, n0, std::min(size, data.N - n0)));
      };
      const FitResult b = em(blocks, init, o);
      EXPECT_EQ(b.report.iterations, whole.report.iterations) << size << " " << threads;
      EXPECT_EQ(passes, whole.report.iterations + 1);  // one per iteration + the final LL
      ASSERT_EQ(b.report.loglik_trace.size(), whole.report.loglik_trace.size());
      for (std::size_t n = 0; n < b.report.loglik_trace.size(); ++n)
        EXPECT_NEAR(b.report.loglik_trace[n], whole.report.loglik_trace[n], 1e-12);
      EXPECT_NEAR(b.report.loglik, whole.report.loglik, 1e-12);
      EXPECT_LT(b.model.max_relative_difference(whole.model), 1e-12) << size << " " << threads;
      if (size == 1024 && threads == 1) {
        EXPECT_EQ(b.model.max_relative_difference(whole.model), 0.0);
        EXPECT_EQ(b.report.loglik_trace, whole.report.loglik_trace);
      }
    }
  }
}

// A source whose blocks do not fit, or change between passes, is an error, never a wrong model.
TEST(BlockInput, BadBlocksAreErrors) {
  const LocalData data = clusters(2000, 2, 2, 3, 5);
  const Model init = init_time_based(data, 3);
  FitOptions o;
  o.K = 3;
  LocalDataBlocks wrong_dim{data.P, data.D + 1, [&](const auto& visit) { visit(data); }};
  EXPECT_THROW(em(wrong_dim, init, o), InvalidInput);
  int pass = 0;
  LocalDataBlocks shrinking{
      data.P, data.D, [&](const auto& visit) { visit(slice(data, 0, pass++ == 0 ? 2000 : 1000)); }};
  EXPECT_THROW(em(shrinking, init, o), InvalidInput);
  LocalDataBlocks empty{data.P, data.D, [](const auto&) {}};
  EXPECT_THROW(em(empty, init, o), InvalidInput);
  EXPECT_THROW(em(LocalDataBlocks{data.P, data.D, {}}, init, o), InvalidInput);
}

}  // namespace
}  // namespace tpgmm
