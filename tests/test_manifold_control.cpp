// Linear quadratic tracking on the manifold (include/tpgmm/control.hpp, "On the manifold"): on an
// all-Euclidean space it is the Euclidean controller; on the sleeve (R3 x S3) its first law equals
// the batch least squares of the same tangent-space problem built here from the manifold's maps,
// the geodesic integrator follows the closed-form geodesic, and the closed loop recovers from a
// push on the orientation.

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/manifold.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/tasks.hpp"

using namespace tpgmm;
using manifold::Quat;

namespace {

const TaskSet& sleeve() {
  static const TaskSet set = make_task("sleeve");
  return set;
}

FitOptions options(Eigen::Index K) {
  FitOptions o;
  o.K = K;
  return o;
}

const ManifoldModel& sleeve_model() {
  static const ManifoldModel m = fit_riemannian(sleeve().select(sleeve().learn), options(4)).model;
  return m;
}

double max_abs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

}  // namespace

TEST(ManifoldLqt, OnAnAllEuclideanSpaceIsTheEuclideanController) {
  // The sweeping task (R2, no quaternion part), the manifold model copied from the Euclidean one.
  // Log, Exp and transport are y - m, m + u and I, so the problem at each sample is the Euclidean
  // one shifted by m_k (the target's position at k), and the law from k of the fixed-horizon
  // problem is the whole plan's: poses = the plan's positions, x = the plan's x - [m_k; 0], u and K
  // the plan's, f = f_plan - K [m_k; 0]; for both targets (gmr, and the components' products, which
  // the manifold's product iterates to the Euclidean closed form). Tolerance 1e-9 relative to each
  // quantity's largest entry: the two GMRs (iterated once in the tangent space against the closed
  // form) agree to ~1e-14, and the shifts by m_k round at 1e-16 of |y| ~ 1, amplified by the
  // gains (|K| up to ~1e3).
  const TaskSet set = make_task("sweeping");
  const auto learn = set.select(set.learn);
  const FitResult e = fit(learn, options(4));
  ManifoldModel m = fit_riemannian(learn, options(4)).model;
  for (Eigen::Index j = 0; j < m.frames(); ++j) {
    for (Eigen::Index i = 0; i < m.components(); ++i) {
      m.mu(j, i) = e.model.mu(j, i);
      m.sigma(j, i) = e.model.sigma(j, i);
    }
  }
  m.priors() = e.model.priors();
  for (int order : {1, 2, 3}) {
    for (const LqtTarget target : {LqtTarget::Gmr, LqtTarget::Components}) {
      if (order == 1 && target == LqtTarget::Components) continue;  // order 2, 3 cover the target
      LqtOptions o;
      o.order = order;
      o.target = target;
      for (const auto& d : set.demos) {
        Trajectory rep;
        const LqtSolution E = lqt(e.model, d.frames, d.t, o, {}, &rep);
        const ManifoldLqtSolution R = lqt(m, d.frames, d.t, o);
        const Eigen::Index T = d.t.size(), D = e.model.dim(), N = order * D;
        ASSERT_EQ(R.pose.rows(), T);
        ASSERT_EQ(R.pose.cols(), D);
        ASSERT_EQ(rep.mean.rows(), T);
        ASSERT_EQ(R.law.K.cols(), E.K.cols());
        // The shift: the target's position at each sample (the GMR's or the chosen product's).
        const Eigen::MatrixXd target = lqt_targets(e.model, d.frames, d.t, o).m.leftCols(D);
        Eigen::MatrixXd shifted = E.x;
        shifted.leftCols(D) -= target;
        Eigen::MatrixXd f = E.f;
        for (Eigen::Index k = 0; k + 1 < T; ++k) {
          f.row(k) -= (E.gain(k).leftCols(D) * target.row(k).transpose()).transpose();
        }
        EXPECT_LT(max_abs(R.pose - E.x.leftCols(D)), 1e-9 * max_abs(E.x)) << d.name << " " << order;
        EXPECT_LT(max_abs(R.law.x - shifted), 1e-9 * max_abs(E.x)) << d.name;
        EXPECT_LT(max_abs(R.law.u - E.u), 1e-9 * max_abs(E.u)) << d.name;
        EXPECT_LT(max_abs(R.law.K - E.K), 1e-9 * max_abs(E.K)) << d.name;
        EXPECT_LT(max_abs(R.law.f - f), 1e-9 * max_abs(E.f)) << d.name;
        ASSERT_EQ(R.state.cols(), D + (order - 1) * D);
        if (order > 1) {  // the derivatives as the plant holds them: the plan's
          EXPECT_LT(max_abs(R.state.rightCols(N - D) - E.x.rightCols(N - D)), 1e-9 * max_abs(E.x));
        }
      }
    }
  }
}

TEST(ManifoldLqt, FirstLawIsTheBatchLeastSquaresOfTheTangentProblem) {
  // At sample 1 the controller solves, in the tangent space at the pose y1, the tracking problem
  // with m_j = Log_y1(yhat_j) - Log_y1(yhat_1) and Q_j = G_j Sigmahat_j^-1 G_j^T (G_j the
  // transport from yhat_j to y1), from x1 = [-Log_y1(yhat_1); 0]. Built here from the manifold's
  // maps part by part and solved by the batch least squares (lqt_batch, O(T^3), an independent
  // algorithm): its first control is the law's within 1e-8 relative (the batch normal equations
  // are conditioned ~1e8 at r = 1e-3). A start off the GMR (0.2 rad about x, 0.05 in position)
  // makes every term matter.
  const auto& d = sleeve().demos.front();
  LqtOptions o;
  Trajectory rep;
  const ManifoldLqtSolution plan0 = lqt(sleeve_model(), d.frames, d.t, o, {}, &rep);
  Eigen::VectorXd start = plan0.state.row(0).transpose();
  start.head(3) += Eigen::Vector3d(0.05, -0.02, 0.01);
  const Quat q1 = manifold::exp_at(start.segment<4>(3), Eigen::Vector3d(0.1, 0.0, 0.0));
  start.segment<4>(3) = q1;
  const ManifoldLqtSolution R = lqt(sleeve_model(), d.frames, d.t, o, start);

  const Eigen::Index T = d.t.size();
  const IntegratorChain chain = integrator_chain(6, 2, d.t[1] - d.t[0]);
  LqtTargets tg;
  tg.m = Eigen::MatrixXd::Zero(T, 12);
  tg.Q.resize(static_cast<std::size_t>(T), 12);
  tg.Q.block().setZero();
  auto log_at = [&](Eigen::Index j) {  // Log_y1(yhat_j), [position; rotation]
    Eigen::VectorXd u(6);
    u.head(3) = rep.mean.row(j).head(3).transpose() - start.head(3);
    u.tail(3) = manifold::log_at(q1, rep.mean.row(j).tail<4>().transpose());
    return u;
  };
  const Eigen::VectorXd c = log_at(0);
  for (Eigen::Index j = 0; j < T; ++j) {
    tg.m.row(j).head(6) = (log_at(j) - c).transpose();
    Eigen::MatrixXd G = Eigen::MatrixXd::Identity(6, 6);
    G.bottomRightCorner(3, 3) = manifold::transport(rep.mean.row(j).tail<4>().transpose(), q1);
    const Eigen::MatrixXd Lambda = rep.sigma[static_cast<std::size_t>(j)].inverse();
    tg.Q[static_cast<std::size_t>(j)].topLeftCorner(6, 6) = G * Lambda * G.transpose();
  }
  Eigen::VectorXd x1 = Eigen::VectorXd::Zero(12);
  x1.head(6) = -c;
  const LqtSolution B = lqt_batch(chain, tg, o.r, x1);
  EXPECT_LT((R.law.x.row(0).transpose() - x1).norm(), 1e-12);
  EXPECT_LT((R.law.u.row(0) - B.u.row(0)).norm(), 1e-8 * B.u.row(0).norm())
      << R.law.u.row(0) << "\n"
      << B.u.row(0);
}

TEST(ManifoldLqt, TheGeodesicIntegratorFollowsTheGeodesic) {
  // Order 2 with no control: a constant velocity v at y stays on the geodesic t -> Exp_y(t v) at
  // constant speed, so after k steps the pose is Exp_y(k dt v) (positions y + k dt v) and the
  // velocity is v transported there: 1e-12 after 100 steps (a quarter turn).
  const Space space = parse_space({"R3", "S3"}, "test");
  const IntegratorChain chain = integrator_chain(6, 2, 0.01);
  Eigen::VectorXd state(13);
  const Quat y0 = Quat(0.2, -0.3, 0.1, 0.9).normalized();
  state << 1.0, 2.0, 3.0, y0, 0.3, -0.1, 0.2, 1.2, -0.4, 0.5;
  const Eigen::Vector3d w = state.tail<3>();
  Eigen::VectorXd s = state;
  for (int k = 1; k <= 100; ++k) {
    s = manifold_step(space, chain, s, Eigen::VectorXd::Zero(6));
    const Quat expected = manifold::exp_at(y0, k * 0.01 * w);
    EXPECT_LT((s.segment<4>(3) - expected).norm(), 1e-12) << k;
    EXPECT_LT((s.head(3) - (state.head(3) + k * 0.01 * state.segment<3>(7))).norm(), 1e-12);
    EXPECT_LT((s.tail(3) - manifold::transport(y0, expected) * w).norm(), 1e-12) << k;
  }
}

TEST(ManifoldLqt, TracksTheSleeveAsTheEuclideanControllerAndRecoversFromAPush) {
  // Every sleeve situation (learned, added and distant): the closed loop (simulate) without
  // disturbances is the plan of lqt() bit for bit (the same law at the same states), its
  // quaternions unit within 1e-12. Minimal intervention tracks the GMR loosely where it is wide:
  // the largest position error is the Euclidean controller's on the Euclidean skill of the same
  // demonstrations within 10 % + 0.001 (measured: 0.0031-0.0784 against 0.0030-0.0790, at most
  // 0.00066 apart), and on the four learned situations the orientation stays within 3 degrees of
  // the GMR's (measured 0.73-2.39; on the added and distant ones up to 18.4 where the GMR is
  // widest, at the end). A push of 0.25 (a rotation of 28.6 deg) about x at t = 0.8 is answered:
  // right after it the pose is 25+ degrees from the undisturbed run's, and within 3 degrees of it
  // again 0.3 s later at most (measured 0.06 s).
  LqtOptions o;
  const auto learn = sleeve().select(sleeve().learn);
  const Model euclidean = fit(learn, options(4)).model;
  double worst_recovery = 0.0;
  for (const auto& d : sleeve().demos) {
    Trajectory rep, erep;
    const ManifoldLqtSolution plan = lqt(sleeve_model(), d.frames, d.t, o, {}, &rep);
    const LqtSolution E = lqt(euclidean, d.frames, d.t, o, {}, &erep);
    ManifoldController ctl(sleeve_model(), d.t, o);
    const Eigen::MatrixXd run = simulate(ctl, d.frames, plan.state.row(0).transpose());
    EXPECT_EQ(max_abs(run - plan.state), 0.0) << d.name;
    double pos = 0.0, epos = 0.0, deg = 0.0;
    for (Eigen::Index k = 0; k < d.t.size(); ++k) {
      EXPECT_NEAR(plan.pose.row(k).tail<4>().norm(), 1.0, 1e-12);
      pos = std::max(pos, (plan.pose.row(k).head(3) - rep.mean.row(k).head(3)).norm());
      epos = std::max(epos, (E.x.row(k).head(3) - erep.mean.row(k).head(3)).norm());
      deg = std::max(deg, manifold::rotation_angle_deg(plan.pose.row(k).tail<4>().transpose(),
                                                       rep.mean.row(k).tail<4>().transpose()));
    }
    EXPECT_LT(std::abs(pos - epos), 0.1 * epos + 0.001) << d.name << ": " << pos << " " << epos;
    if (std::find(sleeve().learn.begin(), sleeve().learn.end(), d.name) != sleeve().learn.end()) {
      EXPECT_LT(deg, 3.0) << d.name;
    }
    ManifoldController pushed(sleeve_model(), d.t, o);
    Eigen::VectorXd dy = Eigen::VectorXd::Zero(6);
    dy[3] = 0.25;
    const Eigen::MatrixXd p =
        simulate(pushed, d.frames, plan.state.row(0).transpose(), {Push{0.8, dy}});
    auto off = [&](Eigen::Index k) {
      return manifold::rotation_angle_deg(p.row(k).segment<4>(3).transpose(),
                                          plan.pose.row(k).tail<4>().transpose());
    };
    Eigen::Index k0 = 0;
    while (d.t[k0] < 0.8) ++k0;
    EXPECT_GT(off(k0), 25.0) << d.name;
    Eigen::Index k = k0;
    while (k < d.t.size() && off(k) > 3.0) ++k;
    ASSERT_LT(k, d.t.size()) << d.name << ": never recovered";
    worst_recovery = std::max(worst_recovery, d.t[k] - d.t[k0]);
    for (Eigen::Index j = 0; j < p.rows(); ++j) {
      EXPECT_NEAR(p.row(j).segment<4>(3).norm(), 1.0, 1e-12);
    }
  }
  EXPECT_LT(worst_recovery, 0.3);
}

TEST(ManifoldLqt, RefusesWhatItCannotDo) {
  const auto& d = sleeve().demos.front();
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  LqtOptions o;
  EXPECT_NE(message([&] {
              lqt(sleeve_model(), d.frames, d.t, o, Eigen::VectorXd::Zero(12));
            }).find("has 12 values, expected 13"),
            std::string::npos);
  Eigen::VectorXd start = Eigen::VectorXd::Zero(13);
  start[6] = 1.1;
  EXPECT_NE(message([&] { lqt(sleeve_model(), d.frames, d.t, o, start); }).find("norm 1.1"),
            std::string::npos);
  start[6] = 1.0;
  ManifoldController ctl(sleeve_model(), d.t, o);
  EXPECT_NE(message([&] {
              simulate(ctl, d.frames, start, {Push{0.5, Eigen::VectorXd::Zero(7)}});
            }).find("push has 7 values, expected 6"),
            std::string::npos);
  FrameMotion m{0, 0.5, 0.5, Eigen::VectorXd::Zero(7)};
  m.db[4] = 0.1;
  EXPECT_NE(message([&] { simulate(ctl, d.frames, start, {}, {m}); }).find("Euclidean parts only"),
            std::string::npos);
  start[0] = NAN;
  EXPECT_NE(message([&] { simulate(ctl, d.frames, start); }).find("not finite"), std::string::npos);
}
