// Linear quadratic tracking (include/tpgmm/control.hpp): the Riccati recursion against the batch
// least squares and closed forms, the target builders against reproduce(), the online controller
// (closed loop, push, moving object, no allocation per tick), pbdlib-matlab's demo_TPMPC01 batch
// LQR (data/pbdlib-tpmpc01, made by its export.m under Octave), and the tool's
// `reproduce --controller lqt` and `simulate` (files, closed loop, bad input).

#include <gtest/gtest.h>
#include <malloc.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <random>
#include <unsupported/Eigen/KroneckerProduct>

#include "test_util.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"

// Allocation counter for the no-allocation-per-tick test: malloc interposed in this executable
// (Eigen allocates through std::malloc, libstdc++'s operator new calls malloc too), counting only
// while g_counting is set. Not under AddressSanitizer or ThreadSanitizer: their runtimes own
// malloc/free, and memory from glibc's __libc_malloc freed through them is a reported error.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TPGMM_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define TPGMM_COUNT_MALLOC 0
#endif
#endif
#ifndef TPGMM_COUNT_MALLOC
#define TPGMM_COUNT_MALLOC 1
#endif

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace
#if TPGMM_COUNT_MALLOC
extern "C" void* __libc_malloc(std::size_t) noexcept;
extern "C" void* malloc(std::size_t n) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_malloc(n);
}
#endif

namespace tpgmm::test {
namespace {

double max_abs(const Eigen::MatrixXd& a) { return a.cwiseAbs().maxCoeff(); }

// Random targets over nD: means in [-1, 1], weights W W^T with W nD × rank (rank 1..nD), some
// samples with zero weight (as the gmr targets' derivative blocks).
LqtTargets random_targets(std::mt19937_64& rng, Eigen::Index T, Eigen::Index N) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  LqtTargets tg;
  tg.m = Eigen::MatrixXd::NullaryExpr(T, N, [&] { return u(rng); });
  tg.Q.resize(static_cast<std::size_t>(T), N);
  for (Eigen::Index k = 0; k < T; ++k) {
    const Eigen::Index rank = 1 + static_cast<Eigen::Index>(rng() % static_cast<unsigned>(N));
    const Eigen::MatrixXd W = Eigen::MatrixXd::NullaryExpr(N, rank, [&] { return u(rng); });
    if (k % 7 == 3) {
      tg.Q[static_cast<std::size_t>(k)].setZero();
    } else {
      tg.Q[static_cast<std::size_t>(k)] = W * W.transpose();
    }
  }
  return tg;
}

// Recursive and batch forms are the same optimum (the batch solves the normal equations of the
// stacked problem). 1e-9 relative to the largest state / control: the batch LLT of a ((T-1) D)²
// matrix with condition ~1e6 here loses ~6 digits at most.
TEST(Lqt, RecursionEqualsBatchOnRandomTargets) {
  std::mt19937_64 rng(20);
  for (int order = 1; order <= 3; ++order) {
    for (Eigen::Index D : {1, 2, 3, 4}) {  // 2, 3: fixed-size recursion; 1, 4: dynamic
      const Eigen::Index T = 60, N = order * D;
      const IntegratorChain chain = integrator_chain(D, order, 0.05);
      const LqtTargets tg = random_targets(rng, T, N);
      const Eigen::VectorXd x1 = Eigen::VectorXd::Random(N);
      const double r = 1e-2;
      const LqtSolution rec = lqt(chain, tg, r, x1);
      const LqtSolution bat = lqt_batch(chain, tg, r, x1);
      SCOPED_TRACE("order " + std::to_string(order) + " D " + std::to_string(D));
      EXPECT_LE(max_abs(rec.x - bat.x), 1e-9 * max_abs(bat.x));
      EXPECT_LE(max_abs(rec.u - bat.u), 1e-9 * max_abs(bat.u));
      // The returned law reproduces the returned states and controls (to rounding, 1e-12).
      for (Eigen::Index k = 0; k + 1 < T; ++k) {
        const Eigen::VectorXd uk =
            -rec.gain(k) * rec.x.row(k).transpose() + rec.f.row(k).transpose();
        EXPECT_LE((uk - rec.u.row(k).transpose()).cwiseAbs().maxCoeff(), 1e-12 * max_abs(rec.u));
        const Eigen::VectorXd xn = chain.A * rec.x.row(k).transpose() + chain.B * uk;
        EXPECT_LE((xn - rec.x.row(k + 1).transpose()).cwiseAbs().maxCoeff(),
                  1e-12 * max_abs(rec.x));
      }
    }
  }
}

// The batch form's trajectory covariance Su (Su^T Q Su + r I)^-1 Su^T in the closed form of the
// scalar first-order chain with T = 2: X = [x1; x1 + dt u], so the covariance is zero except
// dt^2 / (q dt^2 + r) at x_2 (1e-15: a handful of roundings of numbers of order 1).
TEST(Lqt, BatchCovarianceClosedForm) {
  const double dt = 0.1, q = 3.0, r = 0.2;
  const IntegratorChain c = integrator_chain(1, 1, dt);
  LqtTargets tg;
  tg.m = Eigen::MatrixXd::Constant(2, 1, 0.7);
  tg.Q.resize(2, 1);
  tg.Q[0](0, 0) = 5.0;
  tg.Q[1](0, 0) = q;
  Eigen::MatrixXd cov;
  const LqtSolution s = lqt_batch(c, tg, r, Eigen::VectorXd::Constant(1, -0.4), &cov);
  ASSERT_EQ(cov.rows(), 2);
  ASSERT_EQ(cov.cols(), 2);
  EXPECT_EQ(cov(0, 0), 0.0);
  EXPECT_EQ(cov(0, 1), 0.0);
  EXPECT_EQ(cov(1, 0), 0.0);
  EXPECT_NEAR(cov(1, 1), dt * dt / (q * dt * dt + r), 1e-15);
  EXPECT_NEAR(s.u(0, 0), q * dt * (0.7 + 0.4) / (r + q * dt * dt), 1e-15);
}

// A and B exactly as DESIGN.md writes them (order 3: the Taylor expansion to dt^3 / 3!).
TEST(Lqt, IntegratorChainMatrices) {
  const double dt = 0.1;
  const IntegratorChain c = integrator_chain(2, 3, dt);
  Eigen::MatrixXd A1(3, 3), B1(3, 1);
  A1 << 1, dt, dt * dt / 2, 0, 1, dt, 0, 0, 1;
  B1 << dt * dt * dt / 6, dt * dt / 2, dt;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(2, 2);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(Eigen::MatrixXd(c.A.block(2 * i, 2 * j, 2, 2)), Eigen::MatrixXd(A1(i, j) * I));
    }
    EXPECT_EQ(Eigen::MatrixXd(c.B.block(2 * i, 0, 2, 2)), Eigen::MatrixXd(B1(i, 0) * I));
  }
}

// Closed forms of the scalar first-order chain x' = x + dt u.
// T = 2: minimise q (x1 + dt u - m)^2 + r u^2  =>  u = q dt (m - x1) / (r + q dt^2).
// Long horizon, constant q and m = 0: the first gain tends to the scalar DARE's,
//   P = (q dt^2 + sqrt(q^2 dt^4 + 4 q r dt^2)) / (2 dt^2),  K = P dt / (r + P dt^2).
TEST(Lqt, ScalarClosedForms) {
  const double dt = 0.1, q = 3.0, r = 0.2, m = 0.7, x1 = -0.4;
  const IntegratorChain c = integrator_chain(1, 1, dt);
  LqtTargets tg;
  tg.m = Eigen::MatrixXd::Constant(2, 1, m);
  tg.Q.resize(2, 1);
  tg.Q[0](0, 0) = 5.0;  // the weight at x_1 does not change the optimum (x_1 is given)
  tg.Q[1](0, 0) = q;
  const LqtSolution s = lqt(c, tg, r, Eigen::VectorXd::Constant(1, x1));
  EXPECT_NEAR(s.u(0, 0), q * dt * (m - x1) / (r + q * dt * dt), 1e-15);
  EXPECT_NEAR(s.K(0, 0), q * dt / (r + q * dt * dt), 1e-15);

  const Eigen::Index T = 2000;
  LqtTargets lg;
  lg.m = Eigen::MatrixXd::Zero(T, 1);
  lg.Q.resize(T, 1);
  for (auto Qk : lg.Q) Qk(0, 0) = q;
  const LqtSolution l = lqt(c, lg, r, Eigen::VectorXd::Constant(1, 1.0));
  const double P =
      (q * dt * dt + std::sqrt(q * q * std::pow(dt, 4) + 4 * q * r * dt * dt)) / (2 * dt * dt);
  // The Riccati iteration contracts geometrically; after 2000 steps it is at the fixed point to
  // rounding (1e-12 relative).
  EXPECT_NEAR(l.K(0, 0), P * dt / (r + P * dt * dt), 1e-12 * P);
  EXPECT_NEAR(l.f(0, 0), 0.0, 1e-15);
}

// A small two-frame model (D = 2, K = 3), built by hand so Sigmahat is known to be small near the
// ends and large in the middle.
Model hand_model(double middle_var = 0.05) {
  Model m(3, 2, 2);
  m.priors() << 0.3, 0.4, 0.3;
  const double ts[3] = {0.2, 1.0, 1.8};
  const Eigen::Vector2d ys[2][3] = {{{0.0, 0.0}, {0.5, 0.3}, {1.0, 0.0}},
                                    {{-1.0, 0.0}, {-0.5, 0.3}, {0.0, 0.0}}};
  const double vs[2][3] = {{1e-4, middle_var, 1.0}, {1.0, middle_var, 1e-4}};
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 3; ++i) {
      m.mu(j, i) << ts[i], ys[j][i];
      m.sigma(j, i) = Eigen::Matrix3d::Identity();
      m.sigma(j, i)(0, 0) = 0.05;
      m.sigma(j, i).bottomRightCorner(2, 2) *= vs[j][i];
      m.sigma(j, i)(0, 1) = m.sigma(j, i)(1, 0) = 0.1 * std::sqrt(0.05 * vs[j][i]);
    }
  }
  return m;
}

std::vector<Frame> hand_frames(const Eigen::Vector2d& object = {1.0, 0.0}) {
  return {Frame{Eigen::Matrix2d::Identity(), Eigen::Vector2d(0.0, 0.0)},
          Frame{Eigen::Matrix2d::Identity(), object}};
}

TaskParameters tracks(const std::vector<Frame>& frames) {
  TaskParameters p;
  for (const auto& f : frames) p.emplace_back(f);
  return p;
}

Eigen::VectorXd grid() { return Eigen::VectorXd::LinSpaced(200, 0.01, 2.0); }

// The gmr builder targets exactly what reproduce() gives: position block = the GMR mean (bit for
// bit, the same call), precision = inverse of the GMR covariance (1e-10 of the identity: one LLT
// of a 2 × 2 matrix with condition < 1e4), nothing on the derivatives; start [yhat_1; 0].
TEST(Lqt, GmrTargetsAreTheReproduction) {
  const Model model = hand_model();
  const auto frames = tracks(hand_frames());
  for (int smooth : {1, 2}) {
    LqtOptions o;
    o.order = 3;
    o.smooth = smooth;
    Trajectory rep;
    const LqtTargets tg = lqt_targets(model, frames, grid(), o, &rep);
    ReproduceOptions ro;
    ro.smooth = smooth;
    const Trajectory ref = reproduce(model, frames, grid(), ro);
    EXPECT_EQ(rep.mean, ref.mean);
    ASSERT_EQ(tg.m.cols(), 6);
    EXPECT_EQ(Eigen::MatrixXd(tg.m.leftCols(2)), ref.mean);
    EXPECT_EQ(max_abs(tg.m.rightCols(4)), 0.0);
    for (std::size_t k = 0; k < ref.sigma.size(); ++k) {
      const Eigen::MatrixXd Qk = tg.Q[k];
      EXPECT_LE(max_abs(Qk.topLeftCorner(2, 2) * ref.sigma[k] - Eigen::MatrixXd::Identity(2, 2)),
                1e-10);
      EXPECT_EQ(max_abs(Qk.rightCols(4)), 0.0);
      EXPECT_EQ(max_abs(Qk.bottomRows(4)), 0.0);
    }
    EXPECT_EQ(Eigen::VectorXd(tg.start.head(2)), Eigen::VectorXd(ref.mean.row(0).transpose()));
    EXPECT_EQ(max_abs(tg.start.tail(4)), 0.0);
    // lqt(model, ...) is lqt(chain, these targets, start).
    const LqtSolution a = lqt(model, frames, grid(), o);
    const LqtSolution b = lqt(integrator_chain(2, 3, grid()[1] - grid()[0]), tg, o.r, tg.start);
    EXPECT_EQ(a.x, b.x);
  }
}

// The components builder targets, at each sample, the y-marginal of the product Gaussian (eq. 2)
// with the largest time weight h_i(t_k); along this grid the sequence visits all three.
TEST(Lqt, ComponentTargetsFollowTheMostLikelyProduct) {
  const Model model = hand_model();
  const auto fr = hand_frames();
  LqtOptions o;
  o.target = LqtTarget::Components;
  const LqtTargets tg = lqt_targets(model, tracks(fr), grid(), o);
  const auto g = product_of_gaussians(model, fr);
  std::vector<int> seen(3, 0);
  for (Eigen::Index k = 0; k < grid().size(); ++k) {
    Eigen::Index best = 0;
    double bw = -1;
    for (Eigen::Index i = 0; i < 3; ++i) {
      const auto& c = g[static_cast<std::size_t>(i)];
      const double d = grid()[k] - c.mu[0];
      const double w =
          model.priors()[i] * std::exp(-0.5 * d * d / c.sigma(0, 0)) / std::sqrt(c.sigma(0, 0));
      if (w > bw) bw = w, best = i;
    }
    ++seen[static_cast<std::size_t>(best)];
    const auto& c = g[static_cast<std::size_t>(best)];
    EXPECT_LE((tg.m.row(k).head(2).transpose() - c.mu.tail(2)).cwiseAbs().maxCoeff(), 1e-15);
    const Eigen::MatrixXd Qk = tg.Q[static_cast<std::size_t>(k)];
    EXPECT_LE(max_abs(Qk.topLeftCorner(2, 2) * c.sigma.bottomRightCorner(2, 2) -
                      Eigen::MatrixXd::Identity(2, 2)),
              1e-10);
  }
  EXPECT_GT(seen[0], 0);
  EXPECT_GT(seen[1], 0);
  EXPECT_GT(seen[2], 0);
}

// Frame precisions: A^-T Sigma^-1 A^-1 is the inverse of the projected covariance A Sigma A^T for a
// non-orthonormal A; pbdlib's A Sigma^-1 A^T is not (it is for a rotation).
TEST(Lqt, FrameProductPrecisions) {
  Eigen::MatrixXd A(2, 2), S(2, 2);
  A << 0.3, -0.1, 0.2, 0.5;
  S << 2.0, 0.3, 0.3, 0.5;
  const Eigen::VectorXd mu = Eigen::Vector2d(0.2, -0.4), b = Eigen::Vector2d(1.0, 2.0);
  Eigen::VectorXd m;
  Eigen::MatrixXd Q;
  frame_product({mu}, {S}, {Frame{A, b}}, m, Q);
  EXPECT_LE(max_abs(Q * (A * S * A.transpose()) - Eigen::MatrixXd::Identity(2, 2)), 1e-12);
  EXPECT_LE((m - (A * mu + b)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(max_abs(A * S.inverse() * A.transpose() - Q), 1.0);
  const double c = std::cos(0.7), s = std::sin(0.7);
  Eigen::MatrixXd Rot(2, 2);
  Rot << c, -s, s, c;
  frame_product({mu}, {S}, {Frame{Rot, b}}, m, Q);
  EXPECT_LE(max_abs(Rot * S.inverse() * Rot.transpose() - Q), 1e-12);
}

void expect_invalid(const std::function<void()>& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "no InvalidInput (expected '" << part << "')";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(Lqt, BadInput) {
  const Model model = hand_model();
  const auto fr = tracks(hand_frames());
  const Eigen::VectorXd t = grid();
  LqtOptions o;
  for (double r : {0.0, -1.0, double(NAN), double(INFINITY)}) {
    o = {};
    o.r = r;
    expect_invalid([&] { lqt(model, fr, t, o); }, "control cost r must be finite and positive");
  }
  for (int order : {0, 4}) {
    o = {};
    o.order = order;
    expect_invalid([&] { lqt(model, fr, t, o); }, "order must be 1, 2 or 3");
  }
  o = {};
  Eigen::VectorXd bent = t;
  bent[100] += 0.003;
  expect_invalid([&] { lqt(model, fr, bent, o); }, "time grid is not uniform");
  expect_invalid([&] { lqt(model, fr, t.head(1), o); }, "at least 2 samples");
  expect_invalid([&] { lqt(model, fr, t, o, Eigen::VectorXd::Zero(3)); },
                 "start state has 3 values, expected 4");
  Eigen::VectorXd x1 = Eigen::VectorXd::Zero(4);
  x1[2] = NAN;
  const IntegratorChain chain = integrator_chain(2, 2, 0.01);
  const LqtTargets tg = lqt_targets(model, fr, t, o);
  expect_invalid([&] { lqt(chain, tg, 1e-3, x1); }, "start state is not finite");
  expect_invalid([&] { parse_lqt_target("gmm"); }, "target must be 'gmr' or 'components'");
  Controller ctl(model, t, o);
  const auto frames = hand_frames();
  expect_invalid([&] { ctl.step(0.01, x1, frames); }, "controller: state is not finite");
  expect_invalid([&] { ctl.step(0.01, Eigen::VectorXd::Zero(2), frames); },
                 "state has 2 values, expected 4");
  expect_invalid([&] { Controller(model, bent, o); }, "time grid is not uniform");
  const Eigen::VectorXd x_ok = Eigen::VectorXd::Zero(4);
  expect_invalid([&] { ctl.step(NAN, x_ok, frames); }, "controller: time is not finite");
  expect_invalid([&] { ctl.step(0.01, x_ok, {frames[0]}); },
                 "controller: frames: has 1 frames, expected 2");
  // A rejected call leaves the controller as it was: the next good tick plans once.
  EXPECT_EQ(ctl.replans(), 0u);
  ctl.step(0.01, x_ok, frames);
  EXPECT_EQ(ctl.replans(), 1u);
}

// Runs the controller in closed loop on its chain from x1, adding `push` to the position at
// sample `push_at` (-1: none) and switching to `moved` frames from sample `move_at` (-1: never).
// Returns the visited states (T × nD).
Eigen::MatrixXd closed_loop(Controller& ctl, const Eigen::VectorXd& t, Eigen::VectorXd x,
                            const std::vector<Frame>& frames, Eigen::Index push_at = -1,
                            const Eigen::VectorXd& push = {}, Eigen::Index move_at = -1,
                            const std::vector<Frame>& moved = {}) {
  const Eigen::Index T = t.size(), D = ctl.chain().dim;
  Eigen::MatrixXd X(T, x.size());
  for (Eigen::Index k = 0; k < T; ++k) {
    if (k == push_at) x.head(D) += push;
    X.row(k) = x.transpose();
    if (k + 1 == T) break;
    const auto& u = ctl.step(t[k], x, (move_at >= 0 && k >= move_at) ? moved : frames);
    x = ctl.chain().A * x + ctl.chain().B * u;
  }
  return X;
}

// Without disturbance the closed loop is the open-loop optimum (the same law): 1e-9 relative, the
// rounding of 200 steps of the recursion's products.
TEST(Controller, ClosedLoopFollowsOpenLoop) {
  const Model model = hand_model();
  const auto frames = hand_frames();
  for (int order = 1; order <= 3; ++order) {
    LqtOptions o;
    o.order = order;
    Controller ctl(model, grid(), o);
    const LqtSolution open = lqt(model, tracks(frames), grid(), o);
    const Eigen::MatrixXd X = closed_loop(ctl, grid(), open.x.row(0).transpose(), frames);
    const double e = max_abs(X - open.x) / max_abs(open.x);
    std::printf("order %d: closed loop vs open-loop optimum %.2g (relative)\n", order, e);
    EXPECT_LE(e, 1e-9);
    EXPECT_EQ(ctl.replans(), 1u);
  }
}

// With constant frames a tick allocates nothing (the frames compared, one gain product).
TEST(Controller, TickDoesNotAllocate) {
#if !TPGMM_COUNT_MALLOC
  GTEST_SKIP() << "malloc is not interposed under this sanitizer (see TPGMM_COUNT_MALLOC)";
#endif
  const Model model = hand_model();
  const auto frames = hand_frames();
  LqtOptions o;
  Controller ctl(model, grid(), o);
  const LqtSolution open = lqt(model, tracks(frames), grid(), o);
  Eigen::VectorXd x = open.x.row(0).transpose();
  const Eigen::VectorXd t = grid();
  ctl.step(t[0], x, frames);
  g_allocations = 0;
  g_counting = true;
  double sink = 0;
  for (Eigen::Index k = 0; k < 199; ++k) sink += ctl.step(t[k], x, frames)[0];
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0) << sink;
  // The counter does see Eigen's allocations (else the 0 above would prove nothing).
  g_counting = true;
  const Eigen::VectorXd probe = Eigen::VectorXd::Constant(64, sink);
  g_counting = false;
  EXPECT_GE(g_allocations.load(), 1) << probe.sum();
}

// A push at mid-time (t = 1.0, +0.1 on both position coordinates) is corrected, and the return is
// stiffer when the model's middle component (hence Sigmahat at t = 1) is tight than when it is
// loose. Measured: the deviation left 0.2 s later, relative to the push.
TEST(Controller, PushReturnsStifferWhereSigmaIsSmall) {
  const auto frames = hand_frames();
  const Eigen::VectorXd t = grid();
  const Eigen::Index at = 99, later = at + 20;  // t = 1.00 and 1.20
  const Eigen::VectorXd push = Eigen::Vector2d(0.1, 0.1);
  double left[2], sigma_mid[2];
  for (int c = 0; c < 2; ++c) {
    const Model model = hand_model(c == 0 ? 1e-4 : 1e-1);
    LqtOptions o;
    Controller ctl(model, t, o);
    const LqtSolution open = lqt(model, tracks(frames), t, o);
    const Eigen::MatrixXd X = closed_loop(ctl, t, open.x.row(0).transpose(), frames, at, push);
    left[c] = (X.row(later) - open.x.row(later)).head(2).norm() / push.norm();
    Trajectory rep = reproduce(model, tracks(frames), t);
    sigma_mid[c] = rep.sigma[static_cast<std::size_t>(at)].trace();
    std::printf(
        "middle variance %g: trace Sigmahat(t=1) %.3g, deviation left after 0.2 s %.3g of "
        "the push, at the end %.3g\n",
        c == 0 ? 1e-4 : 1e-1, sigma_mid[c], left[c],
        (X.row(199) - open.x.row(199)).head(2).norm() / push.norm());
  }
  EXPECT_LT(sigma_mid[0], sigma_mid[1]);
  EXPECT_LT(left[0], 0.1);      // tight: nearly back within 0.2 s
  EXPECT_LT(left[0], left[1]);  // stiffer where Sigmahat is small
  EXPECT_LT(left[1], 1.0);      // loose: still pulled back, more slowly
}

// The object frame jumps at mid-time from (1, 0) to (1.2, 0.3): the controller replans and the
// executed path ends at the object's new position. Tolerance 0.01 (1 % of the motion): the end
// target sits within ~1e-4 of the object (the start frame's variance 1 there against 1e-4) and the
// tracking lag with r = 1e-3 is a few 1e-3.
// A re-plan at sample k covers k..T-1 only: the law there equals the whole-grid plan for the new
// frames (the recursion from T down to k reads only the targets from k on) — with the moving
// average of smooth = 3, which reads two samples before k — and before k stays the first plan's.
// 1e-12 relative: the same recursion over the same targets, the reproduction computed over a
// shorter grid (measured: equal bit for bit). A re-plan
// that forgot the smoothing's earlier samples or wrote the gains one sample off fails it.
TEST(Controller, ReplanFromTheSampleReachedIsTheWholeGridLaw) {
  const Model model = hand_model();
  const auto frames = hand_frames();
  const auto moved = hand_frames(Eigen::Vector2d(1.2, 0.3));
  for (const int smooth : {1, 3}) {
    LqtOptions o;
    o.smooth = smooth;
    Controller ctl(model, grid(), o);
    const LqtSolution first = lqt(model, tracks(frames), grid(), o);
    const LqtSolution whole = lqt(model, tracks(moved), grid(), o);
    const Eigen::MatrixXd X =
        closed_loop(ctl, grid(), first.x.row(0).transpose(), frames, -1, {}, 100, moved);
    ASSERT_EQ(ctl.replans(), 2u);
    const Eigen::Index k = 100, N = ctl.chain().state_dim(), T = grid().size();
    const LqtSolution& p = ctl.plan();
    const double dK = max_abs(p.K.rightCols((T - 1 - k) * N) - whole.K.rightCols((T - 1 - k) * N));
    const double df = max_abs(p.f.bottomRows(T - 1 - k) - whole.f.bottomRows(T - 1 - k));
    std::printf("smooth %d: re-planned law vs whole-grid plan: K %.2g, f %.2g (absolute)\n", smooth,
                dK, df);
    EXPECT_LE(dK, 1e-12 * max_abs(whole.K));
    EXPECT_LE(df, 1e-12 * max_abs(whole.f));
    EXPECT_EQ(p.K.leftCols(k * N), first.K.leftCols(k * N));
    EXPECT_EQ(p.f.topRows(k), first.f.topRows(k));
    // The plan's path from sample k starts at the state the controller was given there.
    EXPECT_LE((p.x.row(k) - X.row(k)).cwiseAbs().maxCoeff(), 1e-12 * max_abs(X));
  }
}

// A re-plan keeps each frame's share of the components' products and transforms again only the
// frames that changed. Through re-plans where the object frame moves, then the start frame alone,
// then both, the law from each re-plan's sample on is the whole-grid plan's for the frames of that
// moment, and a copy of the controller taken just before (a copy keeps no products: it recomputes
// every frame's share) re-plans to the same law bit for bit. Reusing a stale share (the frame that
// moved, or the one of an earlier re-plan) fails both.
TEST(Controller, ReplanRecomputesOnlyTheFramesThatChanged) {
  const Model model = hand_model();
  auto start_moved = hand_frames(Eigen::Vector2d(1.2, 0.3));
  start_moved[0].b = Eigen::Vector2d(0.05, -0.04);
  auto both_moved = start_moved;
  both_moved[0].A = Eigen::Rotation2Dd(0.1).toRotationMatrix();
  both_moved[1].b = Eigen::Vector2d(0.9, 0.2);
  const std::vector<std::pair<Eigen::Index, std::vector<Frame>>> steps = {
      {0, hand_frames()},
      {50, hand_frames(Eigen::Vector2d(1.2, 0.3))},
      {90, start_moved},
      {130, both_moved},
      {160, hand_frames()}};
  LqtOptions o;
  Controller ctl(model, grid(), o);
  const Eigen::Index N = ctl.chain().state_dim(), T = grid().size();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(N);
  x.head(2) = Eigen::Vector2d(0.02, -0.01);
  for (const auto& [k, frames] : steps) {
    Controller copy = ctl;
    const Eigen::VectorXd u = ctl.step(grid()[k], x, frames);
    const Eigen::VectorXd uc = copy.step(grid()[k], x, frames);
    EXPECT_EQ(u, uc);
    const LqtSolution& p = ctl.plan();
    EXPECT_EQ(p.K.rightCols((T - 1 - k) * N), copy.plan().K.rightCols((T - 1 - k) * N));
    EXPECT_EQ(p.f.bottomRows(T - 1 - k), copy.plan().f.bottomRows(T - 1 - k));
    const LqtSolution whole = lqt(model, tracks(frames), grid(), o);
    EXPECT_LE(max_abs(p.K.rightCols((T - 1 - k) * N) - whole.K.rightCols((T - 1 - k) * N)),
              1e-12 * max_abs(whole.K))
        << "re-plan at sample " << k;
    EXPECT_LE(max_abs(p.f.bottomRows(T - 1 - k) - whole.f.bottomRows(T - 1 - k)),
              1e-12 * max_abs(whole.f))
        << "re-plan at sample " << k;
  }
  EXPECT_EQ(ctl.replans(), steps.size());
}

TEST(Controller, MovingObjectIsReached) {
  const Model model = hand_model();
  const auto frames = hand_frames();
  const Eigen::Vector2d moved_to(1.2, 0.3);
  const auto moved = hand_frames(moved_to);
  LqtOptions o;
  Controller ctl(model, grid(), o);
  const LqtSolution open = lqt(model, tracks(frames), grid(), o);
  const Eigen::MatrixXd X =
      closed_loop(ctl, grid(), open.x.row(0).transpose(), frames, -1, {}, 100, moved);
  EXPECT_EQ(ctl.replans(), 2u);
  const double miss = (X.row(199).head(2).transpose() - moved_to).norm();
  const double old_miss = (open.x.row(199).head(2).transpose() - Eigen::Vector2d(1.0, 0.0)).norm();
  std::printf(
      "moving object: executed end %.4g from the new object (open loop %.4g from the old)\n", miss,
      old_miss);
  EXPECT_LT(miss, 0.01);
  EXPECT_LT(old_miss, 0.01);
}

// pbdlib-matlab demo_TPMPC01 (data/pbdlib-tpmpc01/reference.json): its own targets, i.e. per frame
// m the projected means Mu_m(:, q_k) and precisions P_m(:, :, q_k) summed into
//   Q_k = sum_m P_m,  m_k = Q_k^-1 sum_m P_m Mu_m   (the same cost up to a constant),
// its start X and r = 1e-3: our recursion and our batch reach pbdlib's batch solution (x and u)
// to 1e-9 relative.
struct PbdlibDemo {
  LqtTargets pbd, corrected;
  Eigen::VectorXd x1;
  Eigen::MatrixXd x, u, xc, uc;
};

std::vector<PbdlibDemo> load_pbdlib(nlohmann::json& ref) {
  ref = load_json(data_path("pbdlib-tpmpc01/reference.json"));
  const auto& mj = ref["model"];
  const std::size_t P = mj["mu"].size(), K = mj["mu"][0].size();
  std::vector<PbdlibDemo> out;
  for (const auto& d : ref["demos"]) {
    PbdlibDemo p;
    p.x1 = vec(d["x1"]);
    p.x = mat(d["x"]);
    p.u = mat(d["u"]);
    p.xc = mat(d["corrected"]["x"]);
    p.uc = mat(d["corrected"]["u"]);
    const Eigen::Index T = p.x.rows(), N = p.x.cols();
    std::vector<Frame> frames;
    for (const auto& f : d["frames"]) frames.push_back({mat(f["A"]), vec(f["b"])});
    for (LqtTargets* tg : {&p.pbd, &p.corrected}) {
      tg->m.resize(T, N);
      tg->Q.resize(static_cast<std::size_t>(T), N);
    }
    for (Eigen::Index k = 0; k < T; ++k) {
      const std::size_t q = d["q"][static_cast<std::size_t>(k)].get<std::size_t>() - 1;  // 1-based
      EXPECT_LT(q, K);
      Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(N, N);
      Eigen::VectorXd eta = Eigen::VectorXd::Zero(N);
      std::vector<Eigen::VectorXd> mus;
      std::vector<Eigen::MatrixXd> sigmas;
      for (std::size_t m = 0; m < P; ++m) {
        const Eigen::MatrixXd Pm = mat(d["projected"][m]["precision"][q]);
        Q += Pm;
        eta += Pm * vec(d["projected"][m]["mu"][q]);
        mus.push_back(vec(mj["mu"][m][q]));
        sigmas.push_back(mat(mj["sigma"][m][q]));
      }
      p.pbd.m.row(k) = Q.llt().solve(eta).transpose();
      p.pbd.Q[static_cast<std::size_t>(k)] = Q;
      Eigen::VectorXd mk;
      Eigen::MatrixXd Qk;
      frame_product(mus, sigmas, frames, mk, Qk);
      p.corrected.m.row(k) = mk.transpose();
      p.corrected.Q[static_cast<std::size_t>(k)] = Qk;
    }
    out.push_back(std::move(p));
  }
  return out;
}

TEST(LqtGolden, PbdlibTPMPC01BatchSolution) {
  nlohmann::json ref;
  const auto demos = load_pbdlib(ref);
  ASSERT_EQ(demos.size(), 4u);
  const double dt = ref["settings"]["dt"].get<double>(),
               r = ref["settings"]["rfactor"].get<double>();
  const IntegratorChain chain = integrator_chain(2, 2, dt);
  // The dynamics as pbdlib builds them (the same Taylor terms; 1e-17 absolute, rounding of dt^2/2).
  EXPECT_LE(max_abs(chain.A - mat(ref["A"])), 1e-17);
  EXPECT_LE(max_abs(chain.B - mat(ref["B"])), 1e-17);
  for (std::size_t n = 0; n < demos.size(); ++n) {
    const auto& d = demos[n];
    SCOPED_TRACE("demo " + std::to_string(n + 1));
    const LqtSolution rec = lqt(chain, d.pbd, r, d.x1);
    const LqtSolution bat = lqt_batch(chain, d.pbd, r, d.x1);
    const double ex = max_abs(rec.x - d.x) / max_abs(d.x), eu = max_abs(rec.u - d.u) / max_abs(d.u);
    std::printf("demo%02zu: recursion vs pbdlib x %.2g u %.2g (relative); batch vs pbdlib x %.2g\n",
                n + 1, ex, eu, max_abs(bat.x - d.x) / max_abs(d.x));
    EXPECT_LE(ex, 1e-9);
    EXPECT_LE(eu, 1e-9);
    EXPECT_LE(max_abs(bat.x - d.x), 1e-9 * max_abs(d.x));
    EXPECT_LE(max_abs(bat.u - d.u), 1e-9 * max_abs(d.u));
  }
}

// The same problem with the frame precisions transformed as A^-T Sigma^-1 A^-1 (frame_product):
// equal to the export script's own "corrected" batch solution (NOT pbdlib output; the same 1e-9),
// and how far that moves pbdlib's reproduction (reported, not a pass criterion).
TEST(LqtGolden, PbdlibWithCorrectPrecisions) {
  nlohmann::json ref;
  const auto demos = load_pbdlib(ref);
  const double dt = ref["settings"]["dt"].get<double>(),
               r = ref["settings"]["rfactor"].get<double>();
  const IntegratorChain chain = integrator_chain(2, 2, dt);
  for (std::size_t n = 0; n < demos.size(); ++n) {
    const auto& d = demos[n];
    const LqtSolution rec = lqt(chain, d.corrected, r, d.x1);
    EXPECT_LE(max_abs(rec.x - d.xc), 1e-9 * max_abs(d.xc));
    EXPECT_LE(max_abs(rec.u - d.uc), 1e-9 * max_abs(d.uc));
    // Every frame of DataWithDeriv01 is sqrt(0.1) times a rotation, so the right precision is 100
    // times pbdlib's and the corrected problem is pbdlib's with r / 100 (1e-9, as above).
    const LqtSolution scaled = lqt(chain, d.pbd, r / 100.0, d.x1);
    EXPECT_LE(max_abs(scaled.x - d.xc), 1e-9 * max_abs(d.xc));
    for (Eigen::Index k = 0; k < d.x.rows(); ++k) {
      const Eigen::MatrixXd ratio =
          d.corrected.Q[static_cast<std::size_t>(k)] - 100.0 * d.pbd.Q[static_cast<std::size_t>(k)];
      EXPECT_LE(max_abs(ratio), 1e-9 * max_abs(d.corrected.Q[static_cast<std::size_t>(k)]));
    }
    double worst = 0, mean = 0;
    for (Eigen::Index k = 0; k < d.x.rows(); ++k) {
      const double e = (rec.x.row(k).head(2) - d.x.row(k).head(2)).norm();
      worst = std::max(worst, e);
      mean += e / static_cast<double>(d.x.rows());
    }
    std::printf(
        "demo%02zu: correct precisions move pbdlib's path by %.4g on average, %.4g at most "
        "(end point %.4g)\n",
        n + 1, mean, worst, (rec.x.row(d.x.rows() - 1) - d.x.row(d.x.rows() - 1)).head(2).norm());
  }
}

// ---- The tool: `tpgmm reproduce --controller lqt` and `tpgmm simulate` (DESIGN.md, FORMATS.md).

using json = nlohmann::json;

std::string tmp(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return ::testing::TempDir() + "tpgmm_control_" + info->name() + "_" + name;
}

// A skill fitted from the real pbdlib demonstrations (K = 3), written as `fit` writes it; the
// demonstrations file serves as the situations (uniform grid 0.01..2.00).
const std::string& skill_file() {
  static const std::string path = [] {
    FitOptions o;
    o.K = 3;
    const std::string p = ::testing::TempDir() + "tpgmm_control_skill.json";
    write_skill(p, fit_skill(read_demonstrations(data_path("pbdlib-tpgmm01/demos.json")), o));
    return p;
  }();
  return path;
}
std::string demos_file() { return data_path("pbdlib-tpgmm01/demos.json"); }

Eigen::MatrixXd rows(const json& j) { return mat(j); }

// K as [T-1][D][nD] -> gain k.
Eigen::MatrixXd gain(const json& K, std::size_t k) { return mat(K[k]); }

// The integrator chain written out from DESIGN.md, independent of integrator_chain().
void design_chain(int n, Eigen::Index D, double dt, Eigen::MatrixXd& A, Eigen::MatrixXd& B) {
  Eigen::MatrixXd A1 = Eigen::MatrixXd::Zero(n, n), B1(n, 1);
  auto fact = [](int m) { return m <= 1 ? 1.0 : m == 2 ? 2.0 : 6.0; };
  for (int i = 0; i < n; ++i) {
    for (int j = i; j < n; ++j) A1(i, j) = std::pow(dt, j - i) / fact(j - i);
    B1(n - 1 - i, 0) = std::pow(dt, i + 1) / fact(i + 1);
  }
  A = Eigen::kroneckerProduct(A1, Eigen::MatrixXd::Identity(D, D));
  B = Eigen::kroneckerProduct(B1, Eigen::MatrixXd::Identity(D, D));
}

// Every entry: the GMR `mean`/`sigma` are exactly plain `reproduce`'s (same --smooth), and `lqt`
// is a controller: u_k = -K_k x_k + f_k and x_{k+1} = A x_k + B u_k with A, B from DESIGN.md
// (1e-12 relative: a few roundings of the JSON's exact doubles), x_1 the start asked for, and the
// states equal to the library's lqt() for the same situation (bit for bit: the same calls, and the
// file's 17 digits round-trip).
void check_lqt_file(const std::string& out, const std::string& plain, int order, double r,
                    const std::string& target, const Eigen::VectorXd& x0, int smooth) {
  const json j = load_json(out), p = load_json(plain);
  const auto demos = read_situations(demos_file());
  const Skill skill = read_skill(skill_file());
  ASSERT_EQ(j["trajectories"].size(), demos.size());
  for (std::size_t n = 0; n < demos.size(); ++n) {
    SCOPED_TRACE(demos[n].name);
    const json& e = j["trajectories"][n];
    EXPECT_EQ(e["mean"], p["trajectories"][n]["mean"]);
    EXPECT_EQ(e["sigma"], p["trajectories"][n]["sigma"]);
    const json& l = e["lqt"];
    EXPECT_EQ(l["order"].get<int>(), order);
    EXPECT_EQ(l["r"].get<double>(), r);
    EXPECT_EQ(l["target"].get<std::string>(), target);
    const Eigen::VectorXd t = demos[n].t;
    const double dt = l["dt"].get<double>();
    EXPECT_EQ(dt, t[1] - t[0]);
    const Eigen::MatrixXd x = rows(l["x"]), u = rows(l["u"]), f = rows(l["f"]);
    const Eigen::Index T = t.size(), D = 2, N = order * D;
    ASSERT_EQ(x.rows(), T);
    ASSERT_EQ(x.cols(), N);
    ASSERT_EQ(u.rows(), T - 1);
    ASSERT_EQ(u.cols(), D);
    ASSERT_EQ(f.rows(), T - 1);
    ASSERT_EQ(l["K"].size(), static_cast<std::size_t>(T - 1));
    Eigen::VectorXd start = x0;
    if (start.size() == 0) {
      start = Eigen::VectorXd::Zero(N);
      start.head(D) = mat(e["mean"]).row(0).transpose();
    }
    EXPECT_EQ(Eigen::VectorXd(x.row(0).transpose()), start);
    Eigen::MatrixXd A, B;
    design_chain(order, D, dt, A, B);
    for (Eigen::Index k = 0; k + 1 < T; ++k) {
      const Eigen::MatrixXd Kk = gain(l["K"], static_cast<std::size_t>(k));
      ASSERT_EQ(Kk.rows(), D);
      ASSERT_EQ(Kk.cols(), N);
      const Eigen::VectorXd uk = -Kk * x.row(k).transpose() + f.row(k).transpose();
      EXPECT_LE((uk - u.row(k).transpose()).cwiseAbs().maxCoeff(), 1e-12 * max_abs(u));
      const Eigen::VectorXd xn = A * x.row(k).transpose() + B * u.row(k).transpose();
      EXPECT_LE((xn - x.row(k + 1).transpose()).cwiseAbs().maxCoeff(), 1e-12 * max_abs(x));
    }
    LqtOptions o;
    o.order = order;
    o.r = r;
    o.target = parse_lqt_target(target);
    o.smooth = smooth;
    const LqtSolution lib = lqt(skill.model, demos[n].frames, t, o, x0);
    EXPECT_EQ(x, lib.x);
    EXPECT_EQ(u, lib.u);
  }
}

TEST(Tool, ReproduceWithLqtController) {
  const std::string plain = tmp("plain.json"), out = tmp("lqt.json");
  auto r = run_cli("reproduce " + skill_file() + " " + demos_file() + " -o " + plain, "lqt1");
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_cli("reproduce " + skill_file() + " " + demos_file() + " --controller lqt -o " + out,
              "lqt2");
  ASSERT_EQ(r.code, 0) << r.err;
  check_lqt_file(out, plain, 2, 1e-3, "gmr", {}, 1);

  // Every option: order 3, r, components, a start of positions only, --smooth 2.
  const std::string plain2 = tmp("plain2.json"), out2 = tmp("lqt2.json");
  r = run_cli("reproduce " + skill_file() + " " + demos_file() + " --smooth 2 -o " + plain2,
              "lqt3");
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_cli("reproduce " + skill_file() + " " + demos_file() +
                  " --smooth 2 --controller lqt --order 3 --r 0.01 --target components "
                  "--x0 -0.5,0.25 -o " +
                  out2,
              "lqt4");
  ASSERT_EQ(r.code, 0) << r.err;
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(6);
  x0[0] = -0.5;
  x0[1] = 0.25;
  check_lqt_file(out2, plain2, 3, 0.01, "components", x0, 2);
}

// simulate: without a disturbance the executed states are the plan (1e-12 relative: the closed
// loop applies the same law, rounded differently); with --push the position jumps by DY at the
// first sample with t >= T, every executed step follows the file's law u_k = -K_k x_k + f_k, and
// the deviation from the plan shrinks afterwards.
TEST(Tool, SimulateFollowsThePlanAndAnswersAPush) {
  const std::string out = tmp("sim.json"), pushed = tmp("push.json");
  auto r = run_cli("simulate " + skill_file() + " " + demos_file() + " -o " + out, "sim1");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = load_json(out);
  for (const auto& e : j["trajectories"]) {
    const Eigen::MatrixXd x = rows(e["lqt"]["x"]), ex = rows(e["executed"]);
    ASSERT_EQ(ex.rows(), x.rows());
    ASSERT_EQ(ex.cols(), x.cols());
    EXPECT_LE(max_abs(ex - x), 1e-12 * max_abs(x));
  }
  r = run_cli("simulate " + skill_file() + " " + demos_file() +
                  " --push 1.0:0.1,-0.05 --push 1.5:0,0.05 -o " + pushed,
              "sim2");
  ASSERT_EQ(r.code, 0) << r.err;
  const json p = load_json(pushed);
  const auto demos = read_situations(demos_file());
  for (std::size_t n = 0; n < demos.size(); ++n) {
    const json& e = p["trajectories"][n];
    const Eigen::MatrixXd x = rows(e["lqt"]["x"]), ex = rows(e["executed"]),
                          f = rows(e["lqt"]["f"]);
    const Eigen::VectorXd& t = demos[n].t;
    Eigen::MatrixXd A, B;
    design_chain(2, 2, e["lqt"]["dt"].get<double>(), A, B);
    Eigen::Index k1 = 0, k2 = 0;
    while (t[k1] < 1.0) ++k1;
    while (t[k2] < 1.5) ++k2;
    for (Eigen::Index k = 0; k < k1; ++k) {
      EXPECT_LE((ex.row(k) - x.row(k)).cwiseAbs().maxCoeff(), 1e-12 * max_abs(x));
    }
    for (Eigen::Index k = 0; k + 1 < t.size(); ++k) {
      const Eigen::VectorXd u =
          -gain(e["lqt"]["K"], static_cast<std::size_t>(k)) * ex.row(k).transpose() +
          f.row(k).transpose();
      Eigen::VectorXd xn = A * ex.row(k).transpose() + B * u;
      if (k + 1 == k1) xn.head(2) += Eigen::Vector2d(0.1, -0.05);
      if (k + 1 == k2) xn.head(2) += Eigen::Vector2d(0.0, 0.05);
      EXPECT_LE((xn - ex.row(k + 1).transpose()).cwiseAbs().maxCoeff(), 1e-12) << k;
    }
    const double at_push = (ex.row(k1) - x.row(k1)).head(2).norm();
    EXPECT_NEAR(at_push, Eigen::Vector2d(0.1, -0.05).norm(), 1e-12);
    EXPECT_LT((ex.row(k1 + 20) - x.row(k1 + 20)).head(2).norm(), at_push);
  }
}

// A riemannian skill (the sleeve, R3 x S3): reproduce --controller lqt and simulate write the
// manifold controller's run (control.hpp, "On the manifold"), the same numbers as the library's
// (exactly: JSON keeps doubles to the last bit); the entry says its geometry and carries the poses;
// a push on the orientation (tangent 0.25 about x: 28.6 degrees) moves the executed pose by that
// rotation at its sample, and every executed quaternion is unit within 1e-12.
TEST(Tool, RiemannianSkillTracksOnTheManifold) {
  const std::string sleeve = tmp("r-sleeve.json"), rskill = tmp("r-skill.json"),
                    out = tmp("r-lqt.json"), sim = tmp("r-sim.json");
  ASSERT_EQ(run_cli("generate sleeve --group learn -q -o " + sleeve, "rgen").code, 0);
  ASSERT_EQ(run_cli("fit " + sleeve + " -k 3 --geometry riemannian -q -o " + rskill, "rfit").code,
            0);
  auto r = run_cli("reproduce " + rskill + " " + sleeve + " --controller lqt -o " + out, "rl");
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_cli("simulate " + rskill + " " + sleeve + " --push 0.8:0,0,0,0.25,0,0 -o " + sim, "rs");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("simulate (riemannian)"), std::string::npos) << r.out;
  const auto skill = std::get<RiemannianSkill>(read_any_skill(rskill));
  const auto demos = read_situations(sleeve);
  const json j = load_json(out), s = load_json(sim);
  LqtOptions o;
  for (std::size_t n = 0; n < demos.size(); ++n) {
    const auto& d = demos[n];
    const ManifoldLqtSolution lib = lqt(skill.model, d.frames, d.t, o);
    const json& e = j["trajectories"][n]["lqt"];
    EXPECT_EQ(e["geometry"], "riemannian");
    EXPECT_EQ(rows(e["pose"]), lib.pose);
    EXPECT_EQ(rows(e["x"]), lib.law.x);
    EXPECT_EQ(rows(e["u"]), lib.law.u);
    EXPECT_EQ(rows(e["f"]), lib.law.f);
    EXPECT_EQ(gain(e["K"], 5), lib.law.gain(5));
    ManifoldController ctl(skill.model, d.t, o);
    Eigen::VectorXd dy = Eigen::VectorXd::Zero(6);
    dy[3] = 0.25;
    const Eigen::MatrixXd ex = simulate(ctl, d.frames, lib.state.row(0).transpose(), {{0.8, dy}});
    const Eigen::MatrixXd file = rows(s["trajectories"][n]["executed"]);
    EXPECT_EQ(file, ex);
    Eigen::Index k1 = 0;
    while (d.t[k1] < 0.8) ++k1;
    // The pose at the push's sample: the plant's step from the sample before, then Exp by dy.
    const Eigen::VectorXd before =
        manifold_step(skill.model.space(), ctl.chain(), ex.row(k1 - 1).transpose(),
                      rows(s["trajectories"][n]["lqt"]["u"]).row(k1 - 1).transpose());
    EXPECT_GT(
        manifold::rotation_angle_deg(ex.row(k1).segment<4>(3).transpose(), before.segment<4>(3)),
        28.6);
    EXPECT_LT(
        manifold::rotation_angle_deg(ex.row(k1).segment<4>(3).transpose(), before.segment<4>(3)),
        28.7);
    for (Eigen::Index k = 0; k < ex.rows(); ++k) {
      EXPECT_NEAR(ex.row(k).segment<4>(3).norm(), 1.0, 1e-12);
    }
  }
}

// A moving frame: frame 2 (the end) moves by (0.1, -0.1) from t = 1; the controller replans and
// the executed end point follows the moved frame: it ends nearer to the plan for the moved frames
// (lqt() with frame 2 moved from the start) than to the original plan. Measured distances printed.
TEST(Tool, SimulateWithAMovingFrame) {
  const std::string out = tmp("moving.json");
  auto r = run_cli(
      "simulate " + skill_file() + " " + demos_file() + " --moving 2:1.0:0.1,-0.1 -o " + out,
      "sim3");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = load_json(out);
  const auto demos = read_situations(demos_file());
  const Skill skill = read_skill(skill_file());
  for (std::size_t n = 0; n < demos.size(); ++n) {
    TaskParameters moved = demos[n].frames;
    ASSERT_TRUE(moved[1].is_constant());
    moved[1].samples[0].b += Eigen::Vector2d(0.1, -0.1);
    const LqtSolution target = lqt(skill.model, moved, demos[n].t, LqtOptions{});
    const Eigen::MatrixXd ex = rows(j["trajectories"][n]["executed"]);
    const Eigen::MatrixXd x = rows(j["trajectories"][n]["lqt"]["x"]);
    const Eigen::Index T = ex.rows();
    const double to_moved = (ex.row(T - 1) - target.x.row(T - 1)).head(2).norm();
    const double to_old = (ex.row(T - 1) - x.row(T - 1)).head(2).norm();
    std::printf("%s: executed end %.3g from the moved plan's end, %.3g from the original's\n",
                demos[n].name.c_str(), to_moved, to_old);
    EXPECT_LT(to_moved, 0.1 * to_old);
  }
}

// Bad input through the tool: exit 2, one line on stderr naming the problem, nothing on stdout, no
// output file.
TEST(Tool, BadInput) {
  auto demos = load_json(demos_file());
  json bent = demos;
  bent["demos"][1]["t"][100] = bent["demos"][1]["t"][100].get<double>() + 0.003;
  const std::string bent_file = tmp("bent.json");
  write_text(bent_file, bent.dump());
  json shorter = demos;
  for (auto& d : shorter["demos"]) {
    d["t"] = json::array({d["t"][0]});
    d["y"] = json::array({d["y"][0]});
  }
  const std::string short_file = tmp("short.json");
  write_text(short_file, shorter.dump());
  const std::string s = skill_file(), d = demos_file(), out = tmp("never.json");
  // A riemannian skill (orientation on S^3): what its controller cannot take, in one line.
  const std::string sleeve = tmp("sleeve.json"), rskill = tmp("sleeve-riemannian.json");
  ASSERT_EQ(run_cli("generate sleeve --group learn -q -o " + sleeve, "sleeve").code, 0);
  ASSERT_EQ(run_cli("fit " + sleeve + " -k 2 --geometry riemannian -q -o " + rskill, "fitr").code,
            0);
  const std::string rl = "reproduce " + s + " " + d + " --controller lqt ";
  const std::string sim = "simulate " + s + " " + d + " ";
  struct Case {
    std::string args;
    std::vector<std::string> words;
  };
  const std::vector<Case> cases = {
      {rl + "--r 0", {"--r must be a finite number > 0, got \"0\""}},
      {rl + "--r -1e-3", {"--r must be a finite number > 0"}},
      {rl + "--r nan", {"--r must be a finite number > 0"}},
      {rl + "--r inf", {"--r must be a finite number > 0"}},
      {rl + "--order 4", {"--order"}},
      {rl + "--order 0", {"--order"}},
      {rl + "--target gmm", {"--target must be gmr or components", "did you mean gmr?"}},
      {rl + "--x0 1,2,3", {"--x0: 3 values, expected 2 (positions) or 4"}},
      {rl + "--x0 1,nan", {"--x0", "not a finite number"}},
      {"reproduce " + s + " " + d + " --order 3", {"need --controller lqt"}},
      {"reproduce " + s + " " + bent_file + " --controller lqt",
       {bent_file, "demo02", "time grid is not uniform"}},
      {"reproduce " + s + " " + short_file + " --controller lqt", {"at least 2 samples"}},
      {sim + "--r 0", {"--r must be a finite number > 0"}},
      {sim + "--order 5", {"--order"}},
      {sim + "--push 1.0:0.1", {"--push: 1 offsets, the skill has dim 2"}},
      {sim + "--push 1.0", {"--push", "no ':'"}},
      {sim + "--push 9:0.1,0", {"--push 9:0.1,0: time after the last sample"}},
      {sim + "--push x:0.1,0", {"--push time", "not a finite number"}},
      {sim + "--moving 3:1:0,0", {"--moving: frame '3' must be 1..2"}},
      {sim + "--moving 2:1:0,nan", {"--moving", "not a finite number"}},
      {sim + "--x0 1,2,3", {"--x0: 3 values"}},
      {"simulate " + s + " " + bent_file, {bent_file, "demo02", "time grid is not uniform"}},
      {"reproduce " + rskill + " " + sleeve + " --controller lqt --x0 1,2,3,4,5",
       {"--x0: 5 values, expected 7 (the pose) or 13"}},
      {"reproduce " + rskill + " " + sleeve + " --controller lqt --x0 0,0,0,0,0,0,1.1",
       {"demo01", "start state: the quaternion at entries 4..7 has norm 1.1, not 1"}},
      {"simulate " + rskill + " " + sleeve + " --push 1.0:0.1,0,0",
       {"--push: 3 offsets, the skill has tangent dim 6"}},
      {"simulate " + rskill + " " + sleeve + " --moving 1:0.5:0,0,0,0,0.1,0,0",
       {"demo01", "a frame motion moves Euclidean parts only (entries 4..7"}},
  };
  int n = 0;
  for (const auto& c : cases) {
    std::filesystem::remove(out);
    const CliResult r = run_cli(c.args + " -o " + out, "bad" + std::to_string(n++));
    SCOPED_TRACE(c.args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    for (const auto& w : c.words) EXPECT_NE(r.err.find(w), std::string::npos) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_FALSE(std::filesystem::exists(out));
  }
}

}  // namespace
}  // namespace tpgmm::test
