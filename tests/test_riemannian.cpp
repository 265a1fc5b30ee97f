// The Riemannian TP-GMM (R^n × S^3 states) against independent references: closed forms of the
// quaternion maps, symmetric configurations, the Euclidean TP-GMM where the two must agree, and
// invariants (unit norm, equivariance).

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <random>

#include "incremental/driver.hpp"
#include "incremental/eq13.hpp"
#include "incremental/eq13_manifold.hpp"
#include "incremental_detail.hpp"
#include "riemannian/detail.hpp"
#include "test_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/model_selection.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/tasks.hpp"
#include "tpgmm/techniques.hpp"

using namespace tpgmm;
using namespace tpgmm::test;
using manifold::Quat;

namespace {

Quat random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Quat q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized();
}

Eigen::Vector3d random_vec(std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(-1, 1);
  return scale * Eigen::Vector3d(u(rng), u(rng), u(rng));
}

// The same rotation: q = ±p.
double quat_distance(const Quat& q, const Quat& p) {
  return std::min((q - p).norm(), (q + p).norm());
}

Space pose_space() { return parse_space({"R3", "S3"}, "test"); }

// A frame of the pose space: position rotation R, offset c, quaternion offset o (A's quaternion
// block the identity, as eq. 21 builds it).
Frame pose_frame(const Eigen::Matrix3d& R, const Eigen::Vector3d& c, const Quat& o) {
  Frame f{Eigen::MatrixXd::Identity(7, 7), Eigen::VectorXd(7)};
  f.A.topLeftCorner(3, 3) = R;
  f.b << c, o;
  return f;
}

Eigen::Matrix3d rotation_of(const Quat& q) { return manifold::rotation_matrix(q); }

}  // namespace

TEST(Quaternion, ExpLogRoundTripsAtRandomBases) {
  std::mt19937_64 rng(3);
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const Quat m = random_unit(rng);
    const Eigen::Vector3d u = random_vec(rng, 1.5 / std::sqrt(3.0));  // |u| < pi/2
    const Quat q = manifold::exp_at(m, u);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    worst = std::max(worst, (manifold::log_at(m, q) - u).norm());
    // Exp(Log(q)) = q up to the sign of the representative.
    const Quat p = random_unit(rng);
    worst = std::max(worst, quat_distance(manifold::exp_at(m, manifold::log_at(m, p)), p));
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(Quaternion, LogOfAntipodalIsZeroAndSignBlind) {
  std::mt19937_64 rng(5);
  for (int k = 0; k < 50; ++k) {
    const Quat q = random_unit(rng), p = random_unit(rng);
    EXPECT_LT(manifold::log_at(q, Quat(-q)).norm(), 1e-15);  // -q is the rotation q
    EXPECT_LT((manifold::log_at(q, Quat(-p)) - manifold::log_at(q, p)).norm(), 1e-13);
    // |Log| is half the rotation angle between them (the sphere's geodesic distance).
    const double half = 0.5 * manifold::rotation_angle_deg(q, p) * M_PI / 180.0;
    EXPECT_NEAR(manifold::log_at(q, p).norm(), half, 1e-12);
  }
}

TEST(Quaternion, LogMatchesAngleAxisClosedForm) {
  // A rotation by theta about n is [sin(theta/2) n, cos(theta/2)]; its log is theta/2 n.
  const Eigen::Vector3d n = Eigen::Vector3d(1, -2, 0.5).normalized();
  for (double theta : {1e-9, 1e-4, 0.3, 2.0, 3.1}) {
    const Eigen::Quaterniond e(Eigen::AngleAxisd(theta, n));
    const Quat q(e.x(), e.y(), e.z(), e.w());
    EXPECT_LT((manifold::quat_log(q) - 0.5 * theta * n).norm(), 1e-15 + 1e-14 * theta);
    EXPECT_LT((manifold::rotation_matrix(q) - e.toRotationMatrix()).norm(), 1e-14);
  }
}

TEST(Quaternion, TransportIsAnIsometryAlongTheGeodesic) {
  std::mt19937_64 rng(7);
  for (int k = 0; k < 50; ++k) {
    const Quat a = random_unit(rng), b = random_unit(rng);
    const Eigen::Matrix3d T = manifold::transport(a, b);
    EXPECT_LT((T * T.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-13);
    // The geodesic's own direction is carried to the geodesic's direction at the end:
    // transport(Log_a(b)) = -Log_b(a).
    EXPECT_LT((T * manifold::log_at(a, b) + manifold::log_at(b, a)).norm(), 1e-12);
    // Back and forth is the identity.
    EXPECT_LT((manifold::transport(b, a) * T - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(Quaternion, LeftJacobiansAreTheDerivativesOfExpAndLog) {
  // J_l(u) and its inverse against central differences (step 1e-6, error O(h^2) ~ 1e-12, round-off
  // ~1e-10: pinned 1e-8) of their definitions exp(u + h e) = exp(J_l(u) h e) ⊗ exp(u) and
  // log(exp(h e) ⊗ exp(u)) = u + J_l^-1(u) h e, at rotations up to 0.9 pi (|u| < pi/2) and near
  // the identity (the series branches); and J_l(u) J_l^-1(u) = I.
  std::mt19937_64 rng(17);
  for (double scale : {1e-9, 1e-3, 0.2, 0.8, 1.5}) {
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d e = random_vec(rng, 1.0);
      Eigen::Vector3d u = random_vec(rng, scale);
      if (u.norm() > 1.41) u *= 1.41 / u.norm();  // 0.9 pi / 2: inside Log's range
      const double h = 1e-6;
      const Quat q = manifold::quat_exp(u);
      const Eigen::Vector3d dexp = (manifold::log_at(q, manifold::quat_exp(u + h * e)) -
                                    manifold::log_at(q, manifold::quat_exp(u - h * e))) /
                                   (2 * h);
      EXPECT_LT((dexp - manifold::left_jacobian(u) * e).norm(), 1e-8) << scale;
      const Eigen::Vector3d dlog =
          (manifold::quat_log(manifold::quat_mul(manifold::quat_exp(h * e), q)) -
           manifold::quat_log(manifold::quat_mul(manifold::quat_exp(-h * e), q))) /
          (2 * h);
      EXPECT_LT((dlog - manifold::left_jacobian_inverse(u) * e).norm(), 1e-8) << scale;
      EXPECT_LT((manifold::left_jacobian(u) * manifold::left_jacobian_inverse(u) -
                 Eigen::Matrix3d::Identity())
                    .norm(),
                1e-12)
          << scale;
    }
  }
}

TEST(Karcher, MeanOfRotationsSymmetricAboutAKnownOne) {
  std::mt19937_64 rng(11);
  const manifold::StateSpace S(parse_space({"S3"}, "test"));
  for (int k = 0; k < 10; ++k) {
    const Quat m0 = random_unit(rng);
    Eigen::MatrixXd X(5, 8);  // one sample per column
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector3d v = random_vec(rng, 0.6);
      X.col(2 * c) << 0.1 * c, manifold::exp_at(m0, v);
      X.col(2 * c + 1) << -0.1 * c, manifold::exp_at(m0, -v);
    }
    Eigen::VectorXd m(5);
    m << 0.3, manifold::exp_at(m0, Eigen::Vector3d(0.2, -0.1, 0.3));  // start away from it
    manifold::karcher_mean(S, X, Eigen::VectorXd::Ones(8), m);
    EXPECT_LT(quat_distance(m.tail<4>(), m0), 1e-12);
    EXPECT_NEAR(m[0], 0.0, 1e-15);
  }
}

TEST(Frames, RefuseFramesThatMixPartsOrAreNotRotations) {
  const manifold::StateSpace S(pose_space());
  Frame f = pose_frame(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), Quat(0, 0, 0, 1));
  EXPECT_NO_THROW(manifold_frame(S, f, "f"));
  Frame mix = f;
  mix.A(0, 4) = 0.5;
  EXPECT_THROW(manifold_frame(S, mix, "f"), InvalidInput);
  Frame scaled = f;
  scaled.A.bottomRightCorner(4, 4) *= 2.0;
  EXPECT_THROW(manifold_frame(S, scaled, "f"), InvalidInput);
  Frame notunit = f;
  notunit.b.tail(4) << 0, 0, 0, 2;
  EXPECT_THROW(manifold_frame(S, notunit, "f"), InvalidInput);
  // A's quaternion block L(a) composes with b: q -> b ⊗ a ⊗ q.
  std::mt19937_64 rng(2);
  const Quat a = random_unit(rng), bq = random_unit(rng), q = random_unit(rng);
  Frame g = f;
  g.A.bottomRightCorner(4, 4) = manifold::left_matrix(a);
  g.b.tail(4) = bq;
  const ManifoldFrame mg = manifold_frame(S, g, "g");
  Eigen::VectorXd z(8);
  z << 0.5, 1, 2, 3, q;
  const Eigen::VectorXd w = to_global(S, mg, z);
  EXPECT_LT(quat_distance(w.tail<4>(), manifold::quat_mul(bq, manifold::quat_mul(a, q))), 1e-14);
  EXPECT_LT((to_local(S, mg, w) - z).norm(), 1e-14);
}

TEST(Product, IdenticalMeansGiveThatMeanWithTheCombinedPrecision) {
  std::mt19937_64 rng(13);
  const Space space = pose_space();
  ManifoldModel model(space, 1, 2);
  const Quat mq = random_unit(rng);
  // Frame 2 is rotated and shifted; its local mean is chosen to map onto frame 1's global mean.
  const Quat o2 = random_unit(rng);
  const Eigen::Matrix3d R2 = rotation_of(random_unit(rng));
  const Eigen::Vector3d c2(0.3, -0.2, 0.1), p(0.5, 0.4, -0.3);
  const Frame f1 =
      pose_frame(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), Quat(0, 0, 0, 1));
  const Frame f2 = pose_frame(R2, c2, o2);
  model.mu(0, 0) << 0.5, p, mq;
  model.mu(1, 0) << 0.5, R2.transpose() * (p - c2), manifold::quat_mul(manifold::quat_conj(o2), mq);
  Eigen::MatrixXd B1 = Eigen::MatrixXd::Random(7, 7), B2 = Eigen::MatrixXd::Random(7, 7);
  model.sigma(0, 0) = B1 * B1.transpose() + 0.1 * Eigen::MatrixXd::Identity(7, 7);
  model.sigma(1, 0) = B2 * B2.transpose() + 0.1 * Eigen::MatrixXd::Identity(7, 7);
  const auto g = product_riemannian(model, {f1, f2});
  ASSERT_EQ(g.size(), 1u);
  EXPECT_LT((g[0].mu.head(4) - model.mu(0, 0).head(4)).norm(), 1e-13);
  EXPECT_LT(quat_distance(g[0].mu.tail<4>(), mq), 1e-13);
  const manifold::StateSpace S(space);
  const ManifoldFrame m2 = manifold_frame(S, f2, "f2");
  const Eigen::MatrixXd S2 = m2.J * model.sigma(1, 0) * m2.J.transpose();
  const Eigen::MatrixXd expected = (model.sigma(0, 0).inverse() + S2.inverse()).inverse();
  EXPECT_LT((g[0].sigma - expected).norm() / expected.norm(), 1e-12);
}

TEST(Reproduce, OneComponentReproducesItsMeanRotationExactly) {
  std::mt19937_64 rng(17);
  const Space space = pose_space();
  ManifoldModel model(space, 1, 1);
  const Quat mq = random_unit(rng), o = random_unit(rng);
  model.mu(0, 0) << 1.0, 0.1, 0.2, 0.3, mq;
  // No time-orientation covariance: the conditional mean of the orientation is its mean.
  // Block-diagonal: time and position together, orientation alone.
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(7, 7);
  Eigen::Matrix4d B1;
  Eigen::Matrix3d B2;
  std::normal_distribution<double> nd;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) B1(r, c) = nd(rng);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) B2(r, c) = nd(rng);
  s.topLeftCorner(4, 4) = B1 * B1.transpose() + 0.1 * Eigen::Matrix4d::Identity();
  s.bottomRightCorner(3, 3) = B2 * B2.transpose() + 0.1 * Eigen::Matrix3d::Identity();
  model.sigma(0, 0) = s;
  const Eigen::Matrix3d R = rotation_of(random_unit(rng));
  const TaskParameters frames{FrameTrack(pose_frame(R, Eigen::Vector3d(1, 2, 3), o))};
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(50, 0.0, 2.0);
  const Trajectory tr = reproduce_riemannian(model, frames, t);
  const Quat expected = manifold::quat_mul(o, mq);
  for (Eigen::Index k = 0; k < t.size(); ++k) {
    EXPECT_LT(quat_distance(tr.mean.row(k).tail<4>().transpose(), expected), 1e-14);
    EXPECT_NEAR(tr.mean.row(k).tail<4>().norm(), 1.0, 1e-15);
  }
}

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

}  // namespace

TEST(Sleeve, DeclaresItsSpaceAndItsQuaternionsAreUnit) {
  const auto demos = sleeve().select(sleeve().learn);
  EXPECT_EQ(demos.front().space.names(), (std::vector<std::string>{"R3", "S3"}));
  Demonstration bad = demos.front();
  bad.y(17, 5) += 0.01;
  try {
    validate_demonstration(bad, 7, 3);
    FAIL() << "a non-unit quaternion was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("sample 18"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("norm"), std::string::npos) << e.what();
  }
}

TEST(Sleeve, EveryReproducedQuaternionHasUnitNorm) {
  const auto learn = sleeve().select(sleeve().learn);
  const ManifoldFitResult r = fit_riemannian(learn, options(4));
  double worst = 0.0;
  for (const auto& d : sleeve().demos) {
    for (int smooth : {1, 2}) {
      ReproduceOptions ro;
      ro.smooth = smooth;
      const Trajectory tr = reproduce_riemannian(r.model, d.frames, d.t, ro);
      for (Eigen::Index k = 0; k < tr.mean.rows(); ++k)
        worst = std::max(worst, std::abs(tr.mean.row(k).tail<4>().norm() - 1.0));
      for (const auto& s : tr.sigma) ASSERT_EQ(s.rows(), 6);
    }
  }
  EXPECT_LT(worst, 1e-12);
  // The EM improved the likelihood. Its M-step (Karcher mean, then the covariance about it) is
  // not an exact maximiser on the manifold, so near the optimum the log-likelihood may fall by a
  // little and the reference's rule stops there: at most 1e-5 of its value (5e-5 of 49.4 on this
  // data, measured).
  EXPECT_GT(r.report.loglik, r.report.loglik_trace.front() + 0.5);  // 48.66 -> 49.42 measured
  const auto& tr = r.report.loglik_trace;
  for (std::size_t k = 1; k < tr.size(); ++k) EXPECT_GT(tr[k] - tr[k - 1], -1e-5 * std::abs(tr[k]));
}

TEST(Sleeve, RotatingEveryFrameRotatesTheReproduction) {
  const auto learn = sleeve().select(sleeve().learn);
  const ManifoldFitResult r = fit_riemannian(learn, options(4));
  std::mt19937_64 rng(19);
  const Quat g = random_unit(rng);
  const Eigen::Matrix3d Rg = rotation_of(g);
  const Eigen::Vector3d c(0.2, -0.4, 0.1);
  // The world moved by (Rg, c): every frame's position part and orientation compose with it.
  auto move = [&](const Frame& f) {
    Frame m = f;
    m.A.topLeftCorner(3, 3) = Rg * f.A.topLeftCorner(3, 3);
    m.b.head(3) = Rg * f.b.head(3) + c;
    m.b.tail(4) = manifold::quat_mul(g, f.b.tail<4>());
    return m;
  };
  double worst = 0.0;
  for (const auto& d : sleeve().demos) {
    TaskParameters moved;
    for (const auto& tr : d.frames) moved.push_back(FrameTrack(move(tr.at(0))));
    const Trajectory a = reproduce_riemannian(r.model, d.frames, d.t);
    const Trajectory b = reproduce_riemannian(r.model, moved, d.t);
    for (Eigen::Index k = 0; k < d.t.size(); ++k) {
      const Eigen::Vector3d pa = a.mean.row(k).head<3>().transpose();
      worst = std::max(worst, (Rg * pa + c - b.mean.row(k).head<3>().transpose()).norm());
      worst = std::max(worst, quat_distance(manifold::quat_mul(g, a.mean.row(k).tail<4>()),
                                            b.mean.row(k).tail<4>().transpose()));
    }
    // The model of the moved demonstrations is the same model: the local data are unchanged.
  }
  EXPECT_LT(worst, 1e-9);
  std::vector<Demonstration> moved_demos = learn;
  for (auto& d : moved_demos) {
    for (auto& tr : d.frames) tr = FrameTrack(move(tr.at(0)));
    for (Eigen::Index k = 0; k < d.y.rows(); ++k) {
      const Eigen::Vector3d p = d.y.row(k).head<3>().transpose();
      d.y.row(k).head<3>() = (Rg * p + c).transpose();
      d.y.row(k).tail<4>() = manifold::quat_mul(g, d.y.row(k).tail<4>().transpose()).transpose();
    }
  }
  const ManifoldFitResult m = fit_riemannian(moved_demos, options(4));
  EXPECT_NEAR(m.report.loglik, r.report.loglik, 1e-9 * std::abs(r.report.loglik));
  for (Eigen::Index j = 0; j < 3; ++j)
    for (Eigen::Index i = 0; i < 4; ++i)
      EXPECT_LT((m.model.sigma(j, i) - r.model.sigma(j, i)).norm(), 1e-9);
}

TEST(Euclidean, AllEuclideanSpaceEqualsTheEuclideanTpgmm) {
  // With no quaternion part every manifold operation is the Euclidean one: the Riemannian fit and
  // reproduction must give the golden-tested Euclidean EM's model and GMR.
  const TaskSet set = make_task("sweeping");
  const auto learn = set.select(set.learn);
  const FitResult e = fit(learn, options(4));
  const ManifoldFitResult r = fit_riemannian(learn, options(4));
  EXPECT_EQ(r.report.iterations, e.report.iterations);
  EXPECT_NEAR(r.report.loglik, e.report.loglik, 1e-9 * std::abs(e.report.loglik));
  for (Eigen::Index j = 0; j < 3; ++j) {
    for (Eigen::Index i = 0; i < 4; ++i) {
      EXPECT_LT((r.model.mu(j, i) - e.model.mu(j, i)).norm(), 1e-9);
      EXPECT_LT((r.model.sigma(j, i) - e.model.sigma(j, i)).norm(), 1e-9);
    }
  }
  for (const auto& d : set.demos) {
    const Trajectory a = reproduce(e.model, d.frames, d.t);
    const Trajectory b = reproduce_riemannian(r.model, d.frames, d.t);
    EXPECT_LT((a.mean - b.mean).cwiseAbs().maxCoeff(), 1e-9);
    for (std::size_t k = 0; k < a.sigma.size(); ++k)
      EXPECT_LT((a.sigma[k] - b.sigma[k]).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Euclidean, SmallRotationsAgreeWithTheEuclideanFitToFirstOrder) {
  // Orientations within eps of one rotation: the Euclidean treatment of the quaternion (eq. 20-21)
  // and the manifold one differ at second order in eps. Measured at two scales: the gap must
  // shrink about four times when eps halves, and stay below 0.5 eps^2.
  auto gap = [](double eps) {
    TaskSet set = make_task("sleeve");
    std::vector<Demonstration> demos = set.select(set.learn);
    const Quat q0(0.0, 0.0, 0.0, 1.0);
    for (auto& d : demos) {
      for (Eigen::Index k = 0; k < d.y.rows(); ++k) {
        // Shrink the recorded orientation's log towards the identity by eps.
        const Eigen::Vector3d u = manifold::log_at(q0, d.y.row(k).tail<4>().transpose());
        d.y.row(k).tail<4>() = manifold::exp_at(q0, eps * u / std::max(1.0, u.norm())).transpose();
      }
      for (auto& tr : d.frames) tr.samples[0].b.tail(4) = q0;
    }
    const FitResult e = fit(demos, options(4));
    const ManifoldFitResult r = fit_riemannian(demos, options(4));
    double worst = 0.0;
    for (const auto& d : demos) {
      const Trajectory a = reproduce(e.model, d.frames, d.t);
      const Trajectory b = reproduce_riemannian(r.model, d.frames, d.t);
      for (Eigen::Index k = 0; k < d.t.size(); ++k) {
        const Eigen::Vector4d qa = a.mean.row(k).tail<4>().transpose();
        worst =
            std::max(worst, quat_distance(qa.normalized(), b.mean.row(k).tail<4>().transpose()));
      }
    }
    return worst;
  };
  const double g1 = gap(0.02), g2 = gap(0.01);
  std::printf("small rotations: gap %.3g at eps 0.02, %.3g at eps 0.01 (ratio %.2f)\n", g1, g2,
              g1 / g2);
  EXPECT_LT(g1, 0.5 * 0.02 * 0.02);
  EXPECT_LT(g2, 0.5 * 0.01 * 0.01);
  EXPECT_GT(g1 / g2, 2.5);
}

TEST(Incremental, EveryTechniqueKeepsUnitQuaternionsAndImprovesTheAdded) {
  const auto learn = sleeve().select(sleeve().learn);
  const auto add = sleeve().select(sleeve().add);
  const RiemannianSkill s = fit_riemannian_skill(learn, options(4));
  AddSettings settings;
  settings.em = options(4);
  settings.set("max_evaluations", std::int64_t{400});  // model addition: a short optimisation
  // Every registered technique declares the manifold.
  EXPECT_EQ(technique_names(Geometry::Riemannian),
            (std::vector<std::string>{"generative", "addition", "direct", "stats"}));
  for (const std::string& method : technique_names(Geometry::Riemannian)) {
    const RiemannianAddResult r = tpgmm::add(s, add, method, settings);
    EXPECT_EQ(r.report.method, method);
    // The history entry leads with the geometry, as the fit's.
    ASSERT_FALSE(r.skill.history.back().options.empty());
    EXPECT_EQ(r.skill.history.back().options.front().first, "geometry");
    // Every declared option not given was used at its declared riemannian default (model
    // addition's ftol_rel 1e-5 is declared so, not only told in the help).
    int defaults_seen = 0;
    for (const auto& [name, value] : r.skill.history.back().options) {
      for (const auto& o : find_technique(method).options) {
        if (o.name != name || settings.find(name) != nullptr) continue;
        EXPECT_TRUE(value == o.default_for(Geometry::Riemannian)) << method << " " << name;
        ++defaults_seen;
      }
    }
    if (method == "addition") {
      EXPECT_GE(defaults_seen, 5);
    }
    EXPECT_EQ(r.skill.memory.demos.size(), 8u);
    const auto errs = evaluate_riemannian(r.skill.model, sleeve().demos, 1);
    for (const auto& e : errs) EXPECT_LT(e.norm_deviation, 1e-12) << method << " " << e.name;
    // The added demonstrations are reproduced better than by the old skill.
    const auto before = evaluate_riemannian(s.model, add, 1);
    const auto after = evaluate_riemannian(r.skill.model, add, 1);
    double b = 0, a = 0;
    for (std::size_t k = 0; k < add.size(); ++k) {
      b += before[k].angle_mean_deg;
      a += after[k].angle_mean_deg;
    }
    EXPECT_LT(a, b) << method;
  }
  // The space of the new demonstrations must be the skill's.
  auto flat = add;
  for (auto& d : flat) d.space = Space{}.or_euclidean(d.dim());
  EXPECT_THROW(tpgmm::add(s, flat, "direct", settings), InvalidInput);
}

// ---- model addition on the manifold (§4.2: eq. 6-9 by weighted Karcher means, eq. 13 by GMR) ----

TEST(ModelAddition, MergedMeanOfTwoComponentsIsTheGeodesicMidpoint) {
  // Two one-component, one-frame models; w = [1; 1] and f1 = 1/2 give equal weights, so the merged
  // mean is the Karcher mean of two points: the positions' average and the quaternions' slerp at
  // 1/2 (Eigen's, an independent reference); the covariance eps I + u u^T with u = Log_m(theta_1)
  // of length half the distance on S^3 (the spread term; transport keeps eps I).
  std::mt19937_64 rng(7);
  const Space space = pose_space();
  const double eps = 1e-3;
  for (int trial = 0; trial < 20; ++trial) {
    ManifoldModel a(space, 1, 1), b(space, 1, 1);
    const Quat qa = random_unit(rng);
    Quat qb = random_unit(rng);
    if (qa.dot(qb) < 0) qb = -qb;
    const Eigen::Vector3d pa = random_vec(rng, 1.0), pb = random_vec(rng, 1.0);
    a.mu(0, 0) << 0.3, pa, qa;
    b.mu(0, 0) << 0.3, pb, qb;
    a.sigma(0, 0) = b.sigma(0, 0) = eps * Eigen::MatrixXd::Identity(7, 7);
    const detail::ManifoldSimplifier simplifier(a, b, 0.5);
    const double w[2] = {1.0, 1.0};
    ManifoldModel out(space, 1, 1);
    ASSERT_TRUE(simplifier.simplify(w, out));
    Eigen::Quaterniond ea, eb;
    ea.coeffs() = qa;
    eb.coeffs() = qb;
    const Quat mid = ea.slerp(0.5, eb).coeffs();
    const Eigen::VectorXd& m = out.mu(0, 0);
    EXPECT_LT(quat_distance(m.tail<4>(), mid), 1e-12) << trial;
    EXPECT_LT((m.segment<3>(1) - 0.5 * (pa + pb)).norm(), 1e-12) << trial;
    EXPECT_NEAR(m[0], 0.3, 1e-15);
    const double half = 0.5 * std::acos(std::min(1.0, qa.dot(qb)));  // half the S^3 distance
    const Eigen::MatrixXd& S = out.sigma(0, 0);
    const Eigen::Vector3d dp = 0.5 * (pa - pb);
    EXPECT_LT((S.block<3, 3>(1, 1) - eps * Eigen::Matrix3d::Identity() - dp * dp.transpose())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-12);
    const double trace = S.block<3, 3>(4, 4).trace();
    EXPECT_NEAR(trace, 3 * eps + half * half, 1e-12) << trial;
    EXPECT_NEAR(S(0, 0), eps, 1e-15);
    EXPECT_DOUBLE_EQ(out.priors()[0], 1.0);
    // Unequal weights (f1 = 0.3): the weighted Karcher mean of two points is the geodesic point
    // at 0.7 of the way (slerp at 0.7; the chordal mean differs at third order in the distance).
    ASSERT_TRUE(detail::ManifoldSimplifier(a, b, 0.3).simplify(w, out));
    EXPECT_LT(quat_distance(out.mu(0, 0).tail<4>(), ea.slerp(0.7, eb).coeffs()), 1e-12) << trial;
    EXPECT_LT((out.mu(0, 0).segment<3>(1) - (0.3 * pa + 0.7 * pb)).norm(), 1e-12) << trial;
  }
}

TEST(ModelAddition, OnAnAllEuclideanSpaceIsTheEuclideanSimplificationAndEq13) {
  // With no quaternion part the manifold simplification and eq. 13 are eq. 7-9 and 13 exactly
  // (detail::Simplifier, eq13_objective): the Euclidean models and theirs, at random mixing
  // matrices, agree to 1e-12 (simplification) and 1e-10 relative (eq. 13).
  const TaskSet set = make_task("sweeping");
  const auto learn = set.select(set.learn);
  const auto add = set.select(set.add);
  const FitResult e1 = fit(learn, options(4)), e2 = fit(add, options(4));
  const ManifoldFitResult r1 = fit_riemannian(learn, options(4)),
                          r2 = fit_riemannian(add, options(4));
  // Both geometries from the same numbers: the manifold models copied from the Euclidean ones.
  ManifoldModel m1 = r1.model, m2 = r2.model;
  for (Eigen::Index j = 0; j < 3; ++j) {
    for (Eigen::Index i = 0; i < 4; ++i) {
      m1.mu(j, i) = e1.model.mu(j, i);
      m1.sigma(j, i) = e1.model.sigma(j, i);
      m2.mu(j, i) = e2.model.mu(j, i);
      m2.sigma(j, i) = e2.model.sigma(j, i);
    }
  }
  m1.priors() = e1.model.priors();
  m2.priors() = e2.model.priors();
  const detail::Simplifier es(e1.model, e2.model, 0.5);
  const detail::ManifoldSimplifier ms(m1, m2, 0.5);
  std::vector<Demonstration> targets = learn;
  targets.insert(targets.end(), add.begin(), add.end());
  const detail::ManifoldEq13Targets eq13(targets, m1.space());
  const detail::Eq13Gradient egrad(es, targets);
  const detail::ManifoldEq13Gradient mgrad(ms, targets);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.02, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<double> w(8 * 4);
    for (auto& v : w) v = u(rng);
    Model eo(4, 3, 2);
    ManifoldModel mo(m1.space(), 4, 3);
    ASSERT_TRUE(es.simplify(w.data(), eo));
    ASSERT_TRUE(ms.simplify(w.data(), mo));
    EXPECT_LT((eo.priors() - mo.priors()).cwiseAbs().maxCoeff(), 1e-15);
    for (Eigen::Index j = 0; j < 3; ++j) {
      for (Eigen::Index i = 0; i < 4; ++i) {
        EXPECT_LT((eo.mu(j, i) - mo.mu(j, i)).cwiseAbs().maxCoeff(), 1e-12);
        EXPECT_LT((eo.sigma(j, i) - mo.sigma(j, i)).cwiseAbs().maxCoeff(), 1e-12);
      }
    }
    const double fe = eq13_objective(eo, targets), fm = eq13(mo);
    EXPECT_NEAR(fm, fe, 1e-10 * fe) << trial;
    // The gradients: the manifold's (GMR adjoint, merged products by central differences of step
    // 1e-5) is the exact reverse mode's: measured 4e-12 to 2.5e-11 apart (entries up to 0.13);
    // pinned 1e-6 of the largest entry (the differences' truncation at 1e-5 is O(1e-10)).
    std::vector<double> ge(w.size()), gm(w.size());
    double f1 = 0.0, f2 = 0.0;
    ASSERT_TRUE(egrad(w.data(), eo, f1, ge.data()));
    ASSERT_TRUE(mgrad(w.data(), mo, f2, gm.data()));
    EXPECT_EQ(f2, fm);  // the gradient's value is the value's, bit for bit
    double worst = 0.0, largest = 0.0;
    for (std::size_t k = 0; k < w.size(); ++k) {
      worst = std::max(worst, std::abs(gm[k] - ge[k]));
      largest = std::max(largest, std::abs(ge[k]));
    }
    std::printf("all-Euclidean eq. 13 gradient, trial %d: manifold - exact %.3g of %.3g\n", trial,
                worst, largest);
    EXPECT_LT(worst, 1e-6 * largest) << trial;
  }
}

TEST(ModelAddition, ManifoldEq13GradientMatchesFiniteDifferences) {
  // ManifoldEq13Gradient on the sleeve (R3 x S3, 2 frames, K = 4: 32 weights) against central
  // differences of eq. 13's value (step 1e-6, error O(h^2) plus the value's round-off over h,
  // ~1e-10): measured 2.5e-11 to 1.1e-10 relative (max(1, |fd|)); pinned 1e-7, a thousand times
  // the worst (another compiler's rounding) and still far below a wrong term's size (the
  // gradient's entries are 1e-3 to 1e-1).
  const auto sl = sleeve().select(sleeve().learn);
  const RiemannianSkill s = fit_riemannian_skill(sl, options(4));
  for (const std::uint64_t seed : {1u, 2u}) {
    for (std::size_t a : {std::size_t{0}, sleeve().add.size() - 1}) {
      const double e = detail::eq13_gradient_error(s, sleeve().select({sleeve().add[a]}), seed);
      std::printf("manifold eq. 13 gradient, sleeve, added %zu, seed %u: max error %.3g\n", a,
                  static_cast<unsigned>(seed), e);
      EXPECT_LT(e, 1e-7);
    }
  }
}

TEST(ModelAddition, ManifoldEq13GradientWithMovingFramesMatchesFiniteDifferences) {
  // With time-varying frames every sample of a target has its own products (one slot per sample
  // in ManifoldEq13Gradient). The sleeve (every fourth sample: 50 a demonstration, for time) with
  // its second frame's origin moving 0.1 along x and turning 0.2 rad about z over each
  // demonstration (learned and added alike): the gradient against central differences as above,
  // measured 2.1e-11, pinned 1e-7.
  auto moving = [](std::vector<Demonstration> demos) {
    for (auto& d : demos) {
      const Eigen::Index T = d.samples() / 4;
      Eigen::VectorXd t(T);
      Eigen::MatrixXd y(T, d.dim());
      for (Eigen::Index k = 0; k < T; ++k) {
        t[k] = d.t[4 * k];
        y.row(k) = d.y.row(4 * k);
      }
      d.t = t;
      d.y = y;
      const Frame f = d.frames[1].at(0);
      std::vector<Frame> track;
      for (Eigen::Index k = 0; k < d.samples(); ++k) {
        const double a = static_cast<double>(k) / static_cast<double>(d.samples() - 1);
        Frame g = f;
        g.b[0] += 0.1 * a;
        const Quat turn(0.0, 0.0, std::sin(0.1 * a), std::cos(0.1 * a));
        g.b.tail<4>() = manifold::quat_mul(turn, f.b.tail<4>());
        g.A.topLeftCorner(3, 3) = rotation_of(turn) * f.A.topLeftCorner(3, 3);
        track.push_back(g);
      }
      d.frames[1] = FrameTrack(track);
    }
    return demos;
  };
  const auto sl = moving(sleeve().select(sleeve().learn));
  const RiemannianSkill s = fit_riemannian_skill(sl, options(4));
  ASSERT_FALSE(s.memory.demos[0].frames[1].is_constant());
  const double e =
      detail::eq13_gradient_error(s, moving(sleeve().select({sleeve().add.front()})), 1);
  std::printf("manifold eq. 13 gradient, sleeve with a moving frame: max error %.3g\n", e);
  EXPECT_LT(e, 1e-7);
}

TEST(ModelAddition, WithoutTheNewComponentsOrWithTheSameDemonstrationsIsTheExistingModel) {
  const auto learn = sleeve().select(sleeve().learn);
  const RiemannianSkill s = fit_riemannian_skill(learn, options(4));
  const ManifoldFitResult other = fit_riemannian(sleeve().select(sleeve().add), options(4));
  auto expect_existing = [&](const ManifoldModel& m, double tol, const std::string& what) {
    EXPECT_LT((m.priors() - s.model.priors()).cwiseAbs().maxCoeff(), tol) << what;
    for (Eigen::Index j = 0; j < 3; ++j) {
      for (Eigen::Index i = 0; i < 4; ++i) {
        EXPECT_LT((m.mu(j, i) - s.model.mu(j, i)).cwiseAbs().maxCoeff(), tol) << what;
        EXPECT_LT((m.sigma(j, i) - s.model.sigma(j, i)).cwiseAbs().maxCoeff(),
                  tol * s.model.sigma(j, i).cwiseAbs().maxCoeff())
            << what;
      }
    }
  };
  // W = [I; 0]: each component merges with nothing, so the existing model comes back.
  std::vector<double> w(8 * 4, 0.0);
  for (int l = 0; l < 4; ++l) w[static_cast<std::size_t>(l * 8 + l)] = 0.45;
  ManifoldModel out(s.model.space(), 4, 3);
  ASSERT_TRUE(detail::ManifoldSimplifier(s.model, other.model, 0.5).simplify(w.data(), out));
  expect_existing(out, 1e-14, "W = [I; 0]");
  // The concatenation of the model with itself at eq. 12's start w0 [I; I]: each pair merges two
  // equal Gaussians (the Karcher mean of a point with itself, no spread).
  for (int l = 0; l < 4; ++l) w[static_cast<std::size_t>(l * 8 + 4 + l)] = 0.45;
  ASSERT_TRUE(detail::ManifoldSimplifier(s.model, s.model, 0.5).simplify(w.data(), out));
  expect_existing(out, 1e-13, "itself at w0 [I; I]");

  // End to end: adding the learned demonstrations again (renamed) fits the same new model, so
  // eq. 12's start is the existing model. With a budget of one evaluation the result is that
  // start: the skill's model to 1e-13, and eq. 13 there is the existing model's, computed here
  // from its reproductions (the replays' term is zero; the demonstrations' term by positions'
  // differences and quaternions' logs, manifold::log_at) to 1e-10 relative. With a longer run
  // the optimiser lowers eq. 13.
  auto again = learn;
  for (auto& d : again) d.name += "_again";
  AddSettings settings;
  settings.em = options(4);
  settings.set("max_evaluations", std::int64_t{1});
  const RiemannianAddResult r = tpgmm::add(s, again, "addition", settings);
  expect_existing(r.skill.model, 1e-13, "one evaluation");
  ReproduceOptions ro;
  ro.covariance = false;
  double f = 0.0;
  for (const auto& d : learn) {
    const Eigen::MatrixXd y = reproduce_riemannian(s.model, d.frames, d.t, ro).mean;
    double sum = 0.0;
    for (Eigen::Index k = 0; k < d.samples(); ++k) {
      sum += (y.row(k).head<3>() - d.y.row(k).head<3>()).squaredNorm();
      sum +=
          manifold::log_at(d.y.row(k).segment<4>(3).transpose(), y.row(k).segment<4>(3).transpose())
              .squaredNorm();
    }
    f += sum / static_cast<double>(d.samples());
  }
  ASSERT_TRUE(r.report.eq13.has_value());
  EXPECT_NEAR(r.report.eq13->before, f, 1e-10 * f);
  EXPECT_NEAR(r.report.eq13->after, f, 1e-10 * f);
  settings.set("max_evaluations", std::int64_t{300});
  const RiemannianAddResult longer = tpgmm::add(s, again, "addition", settings);
  EXPECT_NEAR(longer.report.eq13->before, f, 1e-10 * f);
  EXPECT_LT(longer.report.eq13->after, 0.999 * f);
}

TEST(ModelAddition, BadOptionsOnARiemannianSkillAreOneLineErrors) {
  const auto learn = sleeve().select(sleeve().learn);
  const RiemannianSkill s = fit_riemannian_skill(learn, options(4));
  const auto add = sleeve().select(sleeve().add);
  auto refused = [&](const std::string& name, OptionValue v, const std::string& expected) {
    AddSettings settings;
    settings.em = options(4);
    settings.set(name, std::move(v));
    try {
      tpgmm::add(s, add, "addition", settings);
      ADD_FAILURE() << name << " accepted";
    } catch (const InvalidInput& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(expected), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  };
  refused("optimizer", std::string("newton"), "unknown optimizer 'newton'");
  refused("f1", 1.5, "option f1 must be in (0, 1)");
  refused("w0", 0.0, "option w0 must be in (0, 1]");
  refused("max_evaluations", std::int64_t{0}, "max_evaluations must be at least 1");
}

TEST(ModelAddition, LbfgsOnTheManifoldReachesTheEuclideanExactGradientsObjective) {
  // lbfgs on the manifold takes ManifoldEq13Gradient. On an all-Euclidean space the manifold eq. 13
  // and its gradient are the Euclidean ones (tests above), so from the same skill and new
  // demonstrations the manifold run must end where the Euclidean lbfgs with the exact reverse-mode
  // gradient ends, both at ftol_rel 1e-8. The objective is pinned (a flat optimum, not w) to 1e-6
  // relative: measured below; the gradients differ by ~1e-10 relative, which can end L-BFGS's line
  // search elsewhere on the flat optimum under another compiler's rounding, but far less than the
  // 5.6 % (ftol 1e-8) and 9.7 % (1e-5) above it where bobyqa ends on this problem. On the sleeve
  // (quaternions): lbfgs ends lower on eq. 13 than bobyqa, each at the manifold's default ftol_rel
  // 1e-5 (measured 0.005670 against 0.006638 adding demo05), within its budget of evaluations
  // (each gradient one), records lbfgs and keeps the reproduction's quaternions of unit norm.
  TaskOptions small;
  small.samples = 50;  // 50 samples and K = 3 (18 weights): ~1 s here, where 200 and 4 took 60 s
  const TaskSet set = make_task("sweeping", small);
  const auto learn = set.select(set.learn);
  const auto add = set.select({set.add.front()});
  const Skill es = fit_skill(learn, options(3));
  const RiemannianSkill ms = fit_riemannian_skill(learn, options(3));
  AddSettings settings;
  settings.em = options(3);
  settings.set("optimizer", std::string("lbfgs")).set("ftol_rel", 1e-8);
  const AddResult e = tpgmm::add(es, add, "addition", settings);
  const RiemannianAddResult m = tpgmm::add(ms, add, "addition", settings);
  ASSERT_TRUE(e.report.eq13.has_value() && m.report.eq13.has_value());
  EXPECT_EQ(m.report.eq13->optimizer, "lbfgs");
  EXPECT_NEAR(m.report.eq13->before, e.report.eq13->before, 1e-9 * e.report.eq13->before);
  EXPECT_LT(m.report.eq13->after, 0.9 * m.report.eq13->before);
  std::printf("all-Euclidean lbfgs: manifold %.12g, Euclidean %.12g\n", m.report.eq13->after,
              e.report.eq13->after);
  EXPECT_NEAR(m.report.eq13->after, e.report.eq13->after, 1e-6 * e.report.eq13->after);

  const auto sl = sleeve().select(sleeve().learn);
  const RiemannianSkill s = fit_riemannian_skill(sl, options(4));
  const auto sa = sleeve().select({sleeve().add.front()});
  AddSettings by_default;
  by_default.em = options(4);
  const RiemannianAddResult r = tpgmm::add(s, sa, "addition", by_default);
  AddSettings by_bobyqa = by_default;
  by_bobyqa.set("optimizer", std::string("bobyqa"));
  const RiemannianAddResult rb = tpgmm::add(s, sa, "addition", by_bobyqa);
  EXPECT_EQ(r.report.eq13->optimizer, "lbfgs");
  EXPECT_EQ(rb.report.eq13->optimizer, "bobyqa");
  std::printf("sleeve, demo05 added: lbfgs %.6g in %d, bobyqa %.6g in %d evaluations\n",
              r.report.eq13->after, r.report.eq13->evaluations, rb.report.eq13->after,
              rb.report.eq13->evaluations);
  EXPECT_LT(r.report.eq13->after, rb.report.eq13->after);
  EXPECT_LE(r.report.eq13->evaluations, ModelAdditionOptions{}.max_evaluations + 1);
  for (const auto& [name, value] : r.skill.history.back().options)
    if (name == "optimizer") {
      EXPECT_EQ(std::get<std::string>(value), "lbfgs");
    }
  settings.set("max_evaluations", std::int64_t{20});
  settings.em = options(4);
  const RiemannianAddResult short_run = tpgmm::add(s, sa, "addition", settings);
  EXPECT_LE(short_run.report.eq13->evaluations, 21);  // the start, then the budget
  const Eigen::MatrixXd y = reproduce_riemannian(r.skill.model, sa[0].frames, sa[0].t).mean;
  for (Eigen::Index k = 0; k < y.rows(); ++k)
    EXPECT_NEAR(y.row(k).tail<4>().norm(), 1.0, 1e-12) << k;
}

TEST(ModelAddition, GrowOnTheManifoldKeepsTheLowestBicOfKToTwoK) {
  // --grow on the manifold ranks the new components by KL divergences in the tangent space at the
  // existing means and scores K' = K..2K by BIC with the manifold log-likelihood of the replayed +
  // new data and 1 + d tangent dimensions per Gaussian (as -k auto). On the sleeve with demo09
  // (distant task parameters) added: the candidates are K..2K; each BIC is -2 N loglik + p ln N
  // with p = parameter_count(K', 3, 6) (1e-12 relative); K_after is the lowest BIC's K' (ties the
  // smaller); the skill has K_after components, its log-likelihood on that data is the chosen
  // candidate's (1e-12: the same function on the same data), the history records K_before and
  // K_after, and every reproduced quaternion has unit norm. (The candidates' end points are not
  // compared with the Euclidean grow's on an all-Euclidean space: eq. 13's two implementations
  // differ by ~1e-10, and on the K' > K problems that sends lbfgs and bobyqa to other end points
  // of their flat optima, measured 1.7e-6 to 0.11 relative apart in log-likelihood.)
  const auto sl = sleeve().select(sleeve().learn);
  const RiemannianSkill s = fit_riemannian_skill(sl, options(4));
  const auto sa = sleeve().select({sleeve().add.back()});
  AddSettings settings;
  settings.em = options(4);
  settings.set("grow", true).set("max_evaluations", std::int64_t{60});
  const RiemannianAddResult r = tpgmm::add(s, sa, "addition", settings);
  ASSERT_TRUE(r.report.grow.has_value());
  const GrowReport& g = *r.report.grow;
  std::vector<Demonstration> data = detail::replay(s, 1);
  data.insert(data.end(), sa.begin(), sa.end());
  Eigen::Index N = 0;
  for (const auto& d : data) N += d.samples();
  EXPECT_EQ(g.samples, N);
  EXPECT_EQ(g.K_before, 4);
  ASSERT_EQ(g.candidates.size(), 5u);
  double lowest = HUGE_VAL;
  Eigen::Index chosen = -1;
  for (std::size_t c = 0; c < g.candidates.size(); ++c) {
    const KCandidate& k = g.candidates[c];
    ASSERT_TRUE(k.failed.empty()) << k.failed;
    EXPECT_EQ(k.K, 4 + static_cast<Eigen::Index>(c));
    EXPECT_EQ(k.parameters, parameter_count(k.K, 3, 6));
    const double bic = -2.0 * static_cast<double>(N) * k.loglik +
                       static_cast<double>(k.parameters) * std::log(static_cast<double>(N));
    EXPECT_NEAR(k.bic, bic, 1e-12 * std::abs(bic)) << c;
    std::printf("grow on the manifold: K' = %ld, loglik %.6f, BIC %.2f, %d evaluations\n",
                static_cast<long>(k.K), k.loglik, k.bic, k.iterations);
    if (k.bic < lowest) {
      lowest = k.bic;
      chosen = k.K;
    }
  }
  EXPECT_EQ(g.K_after, chosen);
  EXPECT_EQ(r.skill.model.components(), chosen);
  const double ll = mean_log_likelihood_riemannian(r.skill.model, data);
  EXPECT_NEAR(ll, g.candidates[static_cast<std::size_t>(chosen - 4)].loglik, 1e-12 * std::abs(ll));
  std::int64_t before = 0, after = 0;
  for (const auto& [name, value] : r.skill.history.back().options) {
    if (name == "K_before") before = std::get<std::int64_t>(value);
    if (name == "K_after") after = std::get<std::int64_t>(value);
  }
  EXPECT_EQ(before, 4);
  EXPECT_EQ(after, chosen);
  const Eigen::MatrixXd y = reproduce_riemannian(r.skill.model, sa[0].frames, sa[0].t).mean;
  for (Eigen::Index k = 0; k < y.rows(); ++k)
    EXPECT_NEAR(y.row(k).tail<4>().norm(), 1.0, 1e-12) << k;
}

TEST(Incremental, DirectUpdateOnEuclideanSpaceIsEq14To16) {
  // One iteration (max_iter = 1) is the closed form of eq. 14-16: priors
  // (E_i + sum h)/(N + N'), means (E_i mu + sum h x)/(E_i + sum h), covariances from the moved
  // old scatter and the new scatter.
  const TaskSet set = make_task("sweeping");
  const auto learn = set.select(set.learn);
  const auto add = set.select({set.add.front()});
  const RiemannianSkill s = fit_riemannian_skill(learn, options(3));
  FitOptions one = options(3);
  one.max_iter = 1;
  one.min_iter = 0;
  DirectUpdateOptions direct;
  direct.em = one;
  const RiemannianAddResult r = add_by_direct_update(s, add, direct);
  // Closed form: the E-step of the time-based initialisation on the new data (where the direct
  // update's EM starts, as the Euclidean one), with the Euclidean library's init and E-step.
  const ManifoldModel& old = s.model;
  const LocalData data = to_local(add);
  const Model start = init_time_based(data, 3);
  Eigen::MatrixXd h;
  responsibilities(data, start, h);
  const double N = static_cast<double>(s.memory.sample_count), Nn = static_cast<double>(data.N);
  for (Eigen::Index i = 0; i < 3; ++i) {
    const double E = N * old.priors()[i], En = h.col(i).sum();
    EXPECT_NEAR(r.skill.model.priors()[i], (E + En) / (N + Nn), 1e-12);
    for (Eigen::Index j = 0; j < 3; ++j) {
      const auto& X = data.X[static_cast<std::size_t>(j)];
      const Eigen::VectorXd mu = (E * old.mu(j, i) + X.transpose() * h.col(i)) / (E + En);
      const Eigen::VectorXd dm = old.mu(j, i) - mu;
      Eigen::MatrixXd sg = E * (old.sigma(j, i) + dm * dm.transpose());
      for (Eigen::Index n = 0; n < data.N; ++n) {
        const Eigen::VectorXd dx = X.row(n).transpose() - mu;
        sg += h(n, i) * dx * dx.transpose();
      }
      sg = sg / (E + En) + 1e-4 * Eigen::MatrixXd::Identity(3, 3);
      EXPECT_LT((r.skill.model.mu(j, i) - mu).norm(), 1e-10);
      EXPECT_LT((r.skill.model.sigma(j, i) - sg).norm(), 1e-10);
    }
  }
}

// ---- files and the tool ------------------------------------------------------------------------

namespace {

std::string temp(const std::string& name) { return ::testing::TempDir() + "/riem_" + name; }

}  // namespace

TEST(Files, RiemannianSkillRoundTripsAndEuclideanReadersRefuseIt) {
  const RiemannianSkill s = fit_riemannian_skill(sleeve().select(sleeve().learn), options(4));
  const std::string text = riemannian_skill_to_json(s);
  EXPECT_EQ(skill_geometry(text, "s"), Geometry::Riemannian);
  const RiemannianSkill r = parse_riemannian_skill(text, "s");
  EXPECT_EQ(r.model.space(), s.model.space());
  for (Eigen::Index j = 0; j < 3; ++j) {
    for (Eigen::Index i = 0; i < 4; ++i) {
      EXPECT_EQ(r.model.mu(j, i), s.model.mu(j, i));  // 17 significant digits: exact
      EXPECT_EQ(r.model.sigma(j, i), s.model.sigma(j, i));
    }
  }
  EXPECT_EQ(r.memory, s.memory);
  EXPECT_EQ(r.history, s.history);
  try {
    parse_skill(text, "s.json");
    FAIL() << "the Euclidean reader took a riemannian skill";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("riemannian"), std::string::npos) << e.what();
  }
  // A Euclidean skill is still written as version 2 and read as Euclidean.
  const Skill e = fit_skill(sleeve().select(sleeve().learn), options(4));
  const std::string et = skill_to_json(e);
  EXPECT_NE(et.find("\"version\": 2"), std::string::npos);
  EXPECT_EQ(skill_geometry(et, "e"), Geometry::Euclidean);
}

TEST(Files, DemonstrationsKeepTheirSpaceAndRefuseBadOnes) {
  const auto demos = sleeve().select(sleeve().learn);
  const auto back = parse_demonstrations(demonstrations_to_json(demos), "d");
  EXPECT_EQ(back.front().space, demos.front().space);
  std::string text = demonstrations_to_json(demos);
  const auto at = text.find("\"S3\"");
  ASSERT_NE(at, std::string::npos);
  std::string s2 = text;
  s2.replace(at, 4, "\"S2\"");
  EXPECT_THROW(parse_demonstrations(s2, "d"), InvalidInput);
  // A sign flip in the middle of a demonstration is undone on reading (one hemisphere).
  std::vector<Demonstration> flipped = demos;
  flipped[1].y.block(50, 3, 30, 4) *= -1.0;
  const auto read = parse_demonstrations(demonstrations_to_json(flipped), "d");
  EXPECT_LT((read[1].y - demos[1].y).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Tool, FitReproduceEvaluateAndAddWithGeometryRiemannian) {
  const auto learn = sleeve().select(sleeve().learn);
  write_text(temp("learn.json"), demonstrations_to_json(learn));
  write_text(temp("add.json"), demonstrations_to_json(sleeve().select(sleeve().add)));
  auto r =
      run_cli("fit " + temp("learn.json") + " -k 4 --geometry riemannian -o " + temp("skill.json"),
              "riem_fit");
  ASSERT_EQ(r.code, 0) << r.err;
  // The tool writes the library's skill.
  const RiemannianSkill lib = fit_riemannian_skill(learn, options(4));
  const RiemannianSkill cli = read_riemannian_skill(temp("skill.json"));
  for (Eigen::Index j = 0; j < 3; ++j)
    for (Eigen::Index i = 0; i < 4; ++i)
      EXPECT_LT((cli.model.sigma(j, i) - lib.model.sigma(j, i)).norm(), 1e-12);
  r = run_cli("evaluate " + temp("skill.json") + " " + temp("learn.json") + " --format json",
              "riem_eval");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["geometry"], "riemannian");
  EXPECT_LT(j["max_norm_deviation"].get<double>(), 1e-12);
  const auto expected = evaluate_riemannian(lib.model, learn, 1);
  EXPECT_NEAR(j["demos"][0]["angle_mean_deg"].get<double>(), expected[0].angle_mean_deg, 1e-9);
  r = run_cli(
      "reproduce " + temp("skill.json") + " " + temp("learn.json") + " -o " + temp("traj.json"),
      "riem_repro");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto traj = nlohmann::json::parse(read_all(temp("traj.json")));
  const auto& q = traj["trajectories"][0]["mean"][7];
  double n2 = 0;
  for (int c = 3; c < 7; ++c) n2 += q[c].get<double>() * q[c].get<double>();
  EXPECT_NEAR(std::sqrt(n2), 1.0, 1e-12);
  r = run_cli("add " + temp("skill.json") + " " + temp("add.json") + " --method direct -o " +
                  temp("skill2.json"),
              "riem_add");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(read_riemannian_skill(temp("skill2.json")).memory.demos.size(), 8u);
  // Model addition on the manifold, listed for the geometry.
  r = run_cli("add --list-methods --geometry riemannian", "riem_list");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("addition\n"), std::string::npos) << r.out;
  r = run_cli("add " + temp("skill.json") + " " + temp("add.json") +
                  " --method addition --max-evals 150 -o " + temp("skill3.json"),
              "riem_add_addition");
  ASSERT_EQ(r.code, 0) << r.err;
  const RiemannianSkill added = read_riemannian_skill(temp("skill3.json"));
  EXPECT_EQ(added.memory.demos.size(), 8u);
  EXPECT_EQ(added.history.back().options.front().first, "geometry");
  // The manifold's defaults when none is given: lbfgs (as on a Euclidean skill), ftol_rel 1e-5.
  for (const auto& [name, value] : added.history.back().options) {
    if (name == "optimizer") {
      EXPECT_EQ(std::get<std::string>(value), "lbfgs");
    }
    if (name == "ftol_rel") {
      EXPECT_EQ(std::get<double>(value), 1e-5);
    }
  }
  // A derivative-free optimiser on the manifold.
  r = run_cli("add " + temp("skill.json") + " " + temp("add.json") +
                  " --method addition --optimizer bobyqa --max-evals 70 -o " + temp("skill4.json"),
              "riem_add_bobyqa");
  ASSERT_EQ(r.code, 0) << r.err;
  const RiemannianSkill by_bobyqa = read_riemannian_skill(temp("skill4.json"));
  for (const auto& [name, value] : by_bobyqa.history.back().options)
    if (name == "optimizer") {
      EXPECT_EQ(std::get<std::string>(value), "bobyqa");
    }
  // --grow on the manifold: the history records the K it chose among K..2K.
  r = run_cli("add " + temp("skill.json") + " " + temp("add.json") +
                  " --method addition --grow --max-evals 60 -o " + temp("skill5.json"),
              "riem_add_grow");
  ASSERT_EQ(r.code, 0) << r.err;
  const RiemannianSkill grown = read_riemannian_skill(temp("skill5.json"));
  bool recorded = false;
  for (const auto& [name, value] : grown.history.back().options)
    if (name == "K_after") {
      recorded = true;
      EXPECT_EQ(std::get<std::int64_t>(value), grown.model.components());
    }
  EXPECT_TRUE(recorded);
}

TEST(Tool, NonUnitQuaternionIsAnErrorNamingDemoSampleAndNorm) {
  auto demos = sleeve().select(sleeve().learn);
  demos[2].y.row(9).tail(4) *= 1.01;
  // Written by hand: the library's writer validates and would refuse it.
  nlohmann::json j = nlohmann::json::parse(demonstrations_to_json(sleeve().select(sleeve().learn)));
  for (int c = 0; c < 4; ++c) j["demos"][2]["y"][9][3 + c] = demos[2].y(9, 3 + c);
  write_text(temp("bad.json"), j.dump());
  const auto r = run_cli(
      "fit " + temp("bad.json") + " -k 4 --geometry riemannian -o " + temp("bad_skill.json"),
      "riem_bad");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("demo03"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("sample 10"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("norm 1.01"), std::string::npos) << r.err;
}

// ---- stats on the manifold ---------------------------------------------------------------------

namespace {

// Pieces of one sample each (count 1, no covariance) of demonstrations, built here from the public
// frame action: per sample and frame the local state frame_j^-1([t; y]).
std::vector<StatPiece> one_sample_pieces(const Space& space, const std::vector<Demonstration>& ds) {
  const manifold::StateSpace S(space);
  std::vector<StatPiece> out;
  for (const auto& d : ds) {
    for (Eigen::Index n = 0; n < d.samples(); ++n) {
      StatPiece p;
      p.demo = d.name;
      p.count = 1.0;
      Eigen::VectorXd z(S.ambient());
      z[0] = d.t[n];
      z.tail(S.ambient() - 1) = d.y.row(n).transpose();
      for (const auto& track : d.frames) {
        p.mean.push_back(to_local(S, manifold_frame(S, track.at(n), "test"), z));
        p.cov.push_back(Eigen::MatrixXd::Zero(S.tangent(), S.tangent()));
      }
      out.push_back(std::move(p));
    }
  }
  return out;
}

// Mean over demonstrations of eq. 17 on the positions and of the mean geodesic angle.
std::pair<double, double> mean_pose_error(const ManifoldModel& m,
                                          const std::vector<Demonstration>& demos) {
  double pos = 0.0, ang = 0.0;
  for (const auto& e : evaluate_riemannian(m, demos, 1)) {
    pos += e.position;
    ang += e.angle_mean_deg;
  }
  return {pos / static_cast<double>(demos.size()), ang / static_cast<double>(demos.size())};
}

AddSettings stats_settings(const std::string& start) {
  AddSettings s;
  s.em = options(4);
  s.set("start", start);
  return s;
}

}  // namespace

// With pieces of one sample each the manifold stats EM is the riemannian batch EM on all the
// data term for term (the same units in the same order, the same initialisation: frequency
// weights of 1): measured equal to the last bit; asserted within 1e-10 (relative to the entry's
// magnitude, at least 1) and the same iteration count.
TEST(Stats, OneSamplePiecesGiveTheRiemannianBatchEm) {
  const auto learn = sleeve().select(sleeve().learn);
  const auto add = sleeve().select(sleeve().add);
  RiemannianSkill s = fit_riemannian_skill(learn, options(4));
  s.memory.stats = one_sample_pieces(s.model.space(), learn);
  const RiemannianAddResult r = tpgmm::add(s, add, "stats", stats_settings("time"));
  std::vector<Demonstration> all = learn;
  all.insert(all.end(), add.begin(), add.end());
  const ManifoldFitResult b = fit_riemannian(all, options(4));
  const ManifoldModel& a = r.skill.model;
  double worst = (a.priors() - b.model.priors()).cwiseAbs().maxCoeff();
  for (Eigen::Index j = 0; j < a.frames(); ++j) {
    for (Eigen::Index i = 0; i < a.components(); ++i) {
      const auto rel = [](const auto& x, const auto& y) {
        return (x - y).cwiseAbs().maxCoeff() / std::max(1.0, y.cwiseAbs().maxCoeff());
      };
      worst = std::max(worst, rel(a.mu(j, i), b.model.mu(j, i)));
      worst = std::max(worst, rel(a.sigma(j, i), b.model.sigma(j, i)));
    }
  }
  std::printf(
      "stats with one-sample pieces vs riemannian batch EM: worst difference %.3g, "
      "iterations %d and %d\n",
      worst, r.report.em.iterations, b.report.iterations);
  EXPECT_LT(worst, 1e-10);
  EXPECT_EQ(r.report.em.iterations, b.report.iterations);
}

// The pieces a riemannian skill keeps are Karcher means and tangent covariances of their runs
// (checked against the definition: the tangent mean of the run's logs at the piece's mean is zero,
// and the covariance is their scatter / count), 20 per demonstration; an addition by stats (time
// start) of the 4 added sleeve demonstrations to the 4 learnt, K = 4, reproduces all 8 within 1.05
// x the batch re-estimate's error, on the positions (eq. 17) and on the mean geodesic angle
// (measured: 0.9776 and 1.0299); the added skill round-trips through its file with its pieces,
// bit for bit, and the skill read back takes a further addition.
TEST(Stats, RiemannianPiecesAdditionWithinRatioOfBatchAndRoundTrip) {
  const auto learn = sleeve().select(sleeve().learn);
  const auto add = sleeve().select(sleeve().add);
  const RiemannianSkill s = fit_riemannian_skill(learn, options(4));
  ASSERT_EQ(s.memory.stats.size(), learn.size() * static_cast<std::size_t>(kStatPieces));
  {
    const manifold::StateSpace S(s.model.space());
    const Demonstration& d = learn.front();
    Eigen::Index lo = 0;
    double worst_mean = 0.0, worst_cov = 0.0;
    for (std::size_t k = 0; k < static_cast<std::size_t>(kStatPieces); ++k) {
      const StatPiece& p = s.memory.stats[k];
      EXPECT_EQ(p.demo, d.name);
      const auto n = static_cast<Eigen::Index>(p.count);
      for (std::size_t j = 0; j < p.mean.size(); ++j) {
        Eigen::VectorXd sum = Eigen::VectorXd::Zero(S.tangent());
        Eigen::MatrixXd C = Eigen::MatrixXd::Zero(S.tangent(), S.tangent());
        for (Eigen::Index m = lo; m < lo + n; ++m) {
          Eigen::VectorXd z(S.ambient()), u(S.tangent());
          z[0] = d.t[m];
          z.tail(S.ambient() - 1) = d.y.row(m).transpose();
          const Eigen::VectorXd x = to_local(S, manifold_frame(S, d.frames[j].at(m), "t"), z);
          S.log(p.mean[j], x, u);
          sum += u;
          C += u * u.transpose() / p.count;
        }
        worst_mean = std::max(worst_mean, sum.norm() / p.count);
        worst_cov = std::max(worst_cov, (C - p.cov[j]).cwiseAbs().maxCoeff());
      }
      lo += n;
    }
    EXPECT_EQ(lo, d.samples());
    EXPECT_LT(worst_mean, 1e-10);
    EXPECT_LT(worst_cov, 1e-12);
  }
  std::vector<Demonstration> all = learn;
  all.insert(all.end(), add.begin(), add.end());
  const RiemannianAddResult r = tpgmm::add(s, add, "stats", stats_settings("time"));
  EXPECT_EQ(r.skill.memory.stats.size(), all.size() * static_cast<std::size_t>(kStatPieces));
  Eigen::Index samples = 0;
  for (const auto& d : all) samples += d.samples();
  EXPECT_EQ(r.skill.memory.sample_count, samples);
  const RiemannianAddResult b = batch_refit<ManifoldModel>(learn, add, options(4));
  const auto [sp, sa] = mean_pose_error(r.skill.model, all);
  const auto [bp, ba] = mean_pose_error(b.skill.model, all);
  std::printf(
      "sleeve, K = 4, add %zu to %zu: stats position eq.17 %.5g (batch %.5g, ratio %.4f), "
      "angle %.4g deg (batch %.4g, ratio %.4f)\n",
      add.size(), learn.size(), sp, bp, sp / bp, sa, ba, sa / ba);
  EXPECT_LT(sp / bp, 1.05);
  EXPECT_LT(sa / ba, 1.05);
  // "bound" keeps, of the time start and the model start, the run with the higher EM objective
  // (here the model start's: position ratio 1.196, angle 0.972, measured).
  const RiemannianAddResult bound = tpgmm::add(s, add, "stats", stats_settings("bound"));
  const RiemannianAddResult from_model = tpgmm::add(s, add, "stats", stats_settings("model"));
  EXPECT_GE(bound.report.em.loglik_trace.back(), r.report.em.loglik_trace.back());
  EXPECT_EQ(bound.report.em.loglik_trace.back(),
            std::max(r.report.em.loglik_trace.back(), from_model.report.em.loglik_trace.back()));
  for (const auto& e : evaluate_riemannian(r.skill.model, all, 1))
    EXPECT_LT(e.norm_deviation, 1e-12) << e.name;

  // The file keeps the pieces: written and read back, the memory is the same to the last bit.
  const std::string text = riemannian_skill_to_json(r.skill);
  const RiemannianSkill back = parse_riemannian_skill(text, "stats skill");
  EXPECT_EQ(back.memory, r.skill.memory);
  EXPECT_EQ(back.memory.stats.front().cov.front().rows(), 7);
  // And the skill read back adds by stats as the one in memory did.
  Demonstration once_more = add.front();
  once_more.name = "once more";
  const auto again = tpgmm::add(back, {once_more}, "stats");
  EXPECT_EQ(again.skill.memory.stats.size(),
            r.skill.memory.stats.size() + static_cast<std::size_t>(kStatPieces));
}

namespace {

// |Log_a(b)| between two states [t; y] with the time of b set to a's: on R^3 the distance, on S^3
// the half rotation angle.
double state_distance(const manifold::StateSpace& S, const Eigen::VectorXd& a, Eigen::VectorXd b) {
  b[0] = a[0];
  Eigen::VectorXd u(S.tangent());
  S.log(a, b, u);
  return u.norm();
}

// Bit for bit the same model (ManifoldModel has no operator==).
bool same(const ManifoldModel& a, const ManifoldModel& b) {
  if (a.components() != b.components() || a.frames() != b.frames() || a.priors() != b.priors())
    return false;
  for (Eigen::Index j = 0; j < a.frames(); ++j) {
    for (Eigen::Index i = 0; i < a.components(); ++i) {
      if (a.mu(j, i) != b.mu(j, i) || a.sigma(j, i) != b.sigma(j, i)) return false;
    }
  }
  return true;
}

// The Karcher mean of the states [t; y] of samples first .. first + n - 1.
Eigen::VectorXd karcher_of(const manifold::StateSpace& S, const Eigen::VectorXd& t,
                           const Eigen::MatrixXd& y, Eigen::Index first, Eigen::Index n) {
  Eigen::MatrixXd X(S.ambient(), n);
  X.row(0) = t.segment(first, n).transpose();
  X.bottomRows(S.ambient() - 1) = y.middleRows(first, n).transpose();
  Eigen::VectorXd m = X.col(n / 2);
  manifold::karcher_mean(S, X, Eigen::VectorXd::Ones(n), m);
  return m;
}

// The reference for stats' "best" start on the manifold, written from the demonstrations
// themselves (not from the stored pieces and the frames): per earlier demonstration and run of
// samples (stat_runs), the distance between the Karcher mean of its states in the world and that
// of the reproduction over the run, weighted by the run's length; per added demonstration the
// mean distance over its samples; averaged over demonstrations. For constant frames (the
// sleeve's) it equals the library's estimate up to the Karcher means' convergence: the frames act
// on R^3 affinely and on S^3 by left multiplication, an isometry, and Karcher means commute with
// both.
double riemannian_eq17_from_runs(const ManifoldModel& model, const std::vector<Demonstration>& old,
                                 const std::vector<Demonstration>& added) {
  const manifold::StateSpace S(model.space());
  ReproduceOptions ro;
  ro.covariance = false;
  double total = 0.0;
  for (const auto& d : old) {
    const Eigen::MatrixXd yhat = reproduce_riemannian(model, d.frames, d.t, ro).mean;
    double err = 0.0;
    for (const auto& [first, last] : stat_runs(d.t.size())) {
      const Eigen::Index n = last - first;
      err += static_cast<double>(n) * state_distance(S, karcher_of(S, d.t, yhat, first, n),
                                                     karcher_of(S, d.t, d.y, first, n));
    }
    total += err / static_cast<double>(d.t.size());
  }
  for (const auto& d : added) {
    const Eigen::MatrixXd yhat = reproduce_riemannian(model, d.frames, d.t, ro).mean;
    double err = 0.0;
    for (Eigen::Index n = 0; n < d.samples(); ++n)
      err += state_distance(S, karcher_of(S, d.t, yhat, n, 1), karcher_of(S, d.t, d.y, n, 1));
    total += err / static_cast<double>(d.samples());
  }
  return total / static_cast<double>(old.size() + added.size());
}

}  // namespace

// stats' default start on the manifold ("best") keeps, of the time start and the model start, the
// run with the lower estimate of eq. 17 on the manifold, as the Euclidean one does: over chains of
// sleeve additions one at a time (K = 3, 4) it equals one of the single-start runs bit for bit,
// the one with the lower reference estimate above wherever the two estimates differ by more than
// 1e-6 relative (the Karcher means converge to 1e-12; the choice is not asserted on ties); the
// default is "best"; and best and bound differ at least once (else the test could not tell them
// apart).
TEST(Stats, RiemannianBestStartKeepsTheLowerEq17Estimate) {
  const auto& all = sleeve().demos;
  int differ = 0, decided = 0;
  for (const Eigen::Index K : {3, 4}) {
    std::vector<Demonstration> old(all.begin(), all.begin() + 3);
    RiemannianSkill skill = fit_riemannian_skill(old, options(K));
    for (std::size_t m = 3; m < 7; ++m) {
      const std::vector<Demonstration> added = {all[m]};
      auto run = [&](const std::string& start) {
        AddSettings st;
        st.em = options(K);
        st.set("start", start);
        return tpgmm::add(skill, added, "stats", st).skill.model;
      };
      const ManifoldModel time = run("time"), model = run("model"), best = run("best"),
                          bound = run("bound");
      const double e_time = riemannian_eq17_from_runs(time, old, added);
      const double e_model = riemannian_eq17_from_runs(model, old, added);
      const std::string where = "K " + std::to_string(K) + " step " + std::to_string(m - 2);
      EXPECT_TRUE(same(best, time) || same(best, model)) << where;
      if (std::abs(e_time - e_model) > 1e-6 * std::max(e_time, e_model)) {
        EXPECT_TRUE(same(best, e_time < e_model ? time : model)) << where;
        ++decided;
      }
      EXPECT_TRUE(same(bound, time) || same(bound, model)) << where;
      if (!same(best, bound)) ++differ;
      old.push_back(all[m]);
      AddSettings st;
      st.em = options(K);
      skill = tpgmm::add(skill, added, "stats", st).skill;  // the default start
      EXPECT_TRUE(same(skill.model, best)) << where;
    }
  }
  std::printf("riemannian stats start: best and bound differ in %d of 8 additions, %d decided\n",
              differ, decided);
  EXPECT_GT(decided, 4);
  EXPECT_GT(differ, 0) << "best and bound never differed: the test cannot tell them apart";
}

// A riemannian skill's memory.stats of the wrong shape is refused in one line: by the reader (a
// cov of 1 + D rows, the Euclidean shape; a mean's quaternion not of unit norm) and by stats on a
// skill built in memory (a mean of the wrong size). A riemannian skill without pieces (written
// before they were kept) is refused by stats naming memory.stats; direct still adds to it.
TEST(Stats, RiemannianPiecesOfTheWrongShapeAreRefused) {
  const auto learn = sleeve().select(sleeve().learn);
  const auto add = sleeve().select(sleeve().add);
  const RiemannianSkill s = fit_riemannian_skill(learn, options(4));
  const auto one_line = [](const std::string& what) {
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  };
  const auto refused = [&](const std::string& text, const std::string& needle) {
    try {
      parse_riemannian_skill(text, "bad.json");
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("memory.stats"), std::string::npos) << e.what();
      one_line(e.what());
    }
  };
  nlohmann::json j = nlohmann::json::parse(riemannian_skill_to_json(s));
  {
    nlohmann::json bad = j;
    auto& cov = bad["memory"]["stats"][3]["cov"][0];
    nlohmann::json row = cov[0];
    row.push_back(0.0);
    for (auto& r : cov) r.push_back(0.0);
    cov.push_back(row);  // 8 x 8: the Euclidean 1 + D
    refused(bad.dump(), "tangent");
  }
  {
    nlohmann::json bad = j;
    bad["memory"]["stats"][0]["mean"][1][7] = 2.0;  // qw: |q| != 1
    refused(bad.dump(), "unit norm");
  }
  {
    RiemannianSkill bad = s;
    bad.memory.stats[5].mean[2].conservativeResize(6);
    try {
      tpgmm::add(bad, add, "stats");
      ADD_FAILURE() << "a piece's mean of 6 entries was accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("memory.stats[6]"), std::string::npos) << e.what();
      one_line(e.what());
    }
  }
  {
    RiemannianSkill old = s;
    old.memory.stats.clear();
    try {
      tpgmm::add(old, add, "stats");
      ADD_FAILURE() << "stats ran without pieces";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("memory.stats"), std::string::npos) << e.what();
      one_line(e.what());
    }
    EXPECT_TRUE(tpgmm::add(old, add, "direct").skill.memory.stats.empty());
  }
}

// The manifold EM's fixed-size kernels (tangent dimension 1 + d = 4, 6, 7: S3, R2 x S3, R3 x S3)
// and its generic path (5: R1 x S3) against textbook formulas written here, with an odd number of
// samples (the two-sample vector loops' scalar remainder) and weights of zero and below
// kNegligibleWeight: the E-step's responsibilities and mean log-likelihood against
// log pi_i + sum_j log N(Log_mu(j,i)(x_j) | 0, Sigma(j,i)) normalised per sample (1e-12 absolute
// on h in [0, 1], 1e-12 relative on the log-likelihood: 3 x 7 x 7 Cholesky solves per sample;
// measured ~6e-15), the weighted scatter against U diag(w) U^T (1e-13 relative to its largest
// entry; the skipped weights contribute below 1e-30 of it).
TEST(ManifoldKernels, EStepAndScatterEqualTheTextbookFormulas) {
  std::mt19937_64 rng(23);
  std::normal_distribution<double> nd;
  for (const std::vector<std::string>& parts :
       std::vector<std::vector<std::string>>{{"S3"}, {"R2", "S3"}, {"R3", "S3"}, {"R1", "S3"}}) {
    const Space space = parse_space(parts, "test");
    const manifold::StateSpace S(space);
    const Eigen::Index K = 3, P = 2, N = 37, a = S.ambient(), d = S.tangent();
    const std::string what = "tangent dimension " + std::to_string(d);
    // Random states: time, positions, unit quaternions near a few orientations.
    auto random_state = [&](const Quat& around) {
      Eigen::VectorXd x(a);
      for (Eigen::Index r = 0; r < a - 4; ++r) x[r] = nd(rng);
      Quat q = around + 0.3 * Eigen::Vector4d(nd(rng), nd(rng), nd(rng), nd(rng));
      q.normalize();
      x.tail<4>() = q;
      return x;
    };
    const Quat c0 = random_unit(rng), c1 = random_unit(rng);
    riemannian_detail::ManifoldLocalData data;
    data.P = P;
    data.N = N;
    data.X.assign(P, Eigen::MatrixXd(a, N));
    for (Eigen::Index j = 0; j < P; ++j)
      for (Eigen::Index n = 0; n < N; ++n) data.X[j].col(n) = random_state(n % 2 ? c0 : c1);
    data.t = data.X[0].row(0).transpose();
    ManifoldModel model(space, K, P);
    model.priors() << 0.2, 0.5, 0.3;
    for (Eigen::Index j = 0; j < P; ++j) {
      for (Eigen::Index i = 0; i < K; ++i) {
        model.mu(j, i) = random_state(i % 2 ? c0 : c1);
        Eigen::MatrixXd B(d, d);
        for (Eigen::Index r = 0; r < d; ++r)
          for (Eigen::Index c = 0; c < d; ++c) B(r, c) = nd(rng);
        model.sigma(j, i) = B * B.transpose() + 0.5 * Eigen::MatrixXd::Identity(d, d);
      }
    }
    Eigen::MatrixXd h;
    const double ll = riemannian_detail::responsibilities(S, data, model, h);
    double ll_ref = 0.0;
    Eigen::VectorXd u(d);
    for (Eigen::Index n = 0; n < N; ++n) {
      Eigen::VectorXd logp(K);
      for (Eigen::Index i = 0; i < K; ++i) {
        logp[i] = std::log(model.priors()[i]);
        for (Eigen::Index j = 0; j < P; ++j) {
          S.log(model.mu(j, i), data.X[j].col(n), u);
          const Eigen::LLT<Eigen::MatrixXd> llt(model.sigma(j, i));
          const double logdet = 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
          logp[i] += -0.5 * u.dot(llt.solve(u)) - 0.5 * logdet -
                     0.5 * static_cast<double>(d) * std::log(2.0 * M_PI);
        }
      }
      const double top = logp.maxCoeff();
      const double lse = top + std::log((logp.array() - top).exp().sum());
      ll_ref += lse / static_cast<double>(N);
      for (Eigen::Index i = 0; i < K; ++i)
        EXPECT_NEAR(h(n, i), std::exp(logp[i] - lse), 1e-12) << what << " sample " << n;
    }
    EXPECT_NEAR(ll, ll_ref, 1e-12 * std::abs(ll_ref)) << what;

    Eigen::MatrixXd U(d, N);
    for (Eigen::Index r = 0; r < d; ++r)
      for (Eigen::Index n = 0; n < N; ++n) U(r, n) = nd(rng);
    Eigen::VectorXd w = Eigen::VectorXd::Random(N).cwiseAbs();
    w[3] = 0.0;
    w[10] = 1e-40;  // below kNegligibleWeight of the total: left out of the sums
    const Eigen::MatrixXd expected = U * w.asDiagonal() * U.transpose();
    const Eigen::MatrixXd got = riemannian_detail::weighted_scatter(U, w);
    EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-13 * expected.cwiseAbs().maxCoeff())
        << what;
    EXPECT_EQ((got - got.transpose()).cwiseAbs().maxCoeff(), 0.0) << what << ": not symmetric";
  }
}
