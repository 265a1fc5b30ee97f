// The manifold reproduction's fixed points (the frames' product and GMR on time) and the adjoint
// of GMR's mean.

#include "gmr.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <string>

#include "../gmr_kernel.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm::riemannian_detail {

std::vector<ManifoldFrame> manifold_frames(const manifold::StateSpace& S,
                                           const std::vector<Frame>& frames) {
  std::vector<ManifoldFrame> mf;
  mf.reserve(frames.size());
  for (std::size_t j = 0; j < frames.size(); ++j)
    mf.push_back(manifold_frame(S, frames[j], "frame " + std::to_string(j + 1)));
  return mf;
}

ManifoldGaussian product_component(const manifold::StateSpace& S,
                                   const std::vector<ManifoldFrame>& frames,
                                   const std::vector<Eigen::VectorXd>& mu_local,
                                   const std::vector<Eigen::MatrixXd>& sigma_local) {
  const Eigen::Index d = S.tangent();
  const std::size_t P = frames.size();
  std::vector<Eigen::VectorXd> mu_g(P);
  std::vector<Eigen::MatrixXd> sigma_g(P);
  for (std::size_t j = 0; j < P; ++j) {
    mu_g[j] = to_global(S, frames[j], mu_local[j]);
    sigma_g[j] = frames[j].J * sigma_local[j] * frames[j].J.transpose();
  }
  Eigen::VectorXd u(d), eta(d), step(d), next(S.ambient());
  Eigen::MatrixXd lambda(d, d), Tj(d, d), Sj(d, d);
  // Precision-weighted mean in the tangent space at the current estimate, each frame's Gaussian
  // transported there; one step is exact on Euclidean parts.
  Eigen::VectorXd mu = mu_g[0];
  for (int it = 0;; ++it) {
    lambda.setZero();
    eta.setZero();
    for (std::size_t j = 0; j < P; ++j) {
      Tj = S.transport(mu_g[j], mu);
      Sj = Tj * sigma_g[j] * Tj.transpose();
      const Eigen::LLT<Eigen::MatrixXd> llt(Sj);
      if (llt.info() != Eigen::Success)
        throw NumericalError("product: a frame's covariance is not positive definite");
      const Eigen::MatrixXd prec = llt.solve(Eigen::MatrixXd::Identity(d, d));
      S.log(mu, mu_g[j], u);
      lambda += prec;
      eta += prec * u;
    }
    const Eigen::LLT<Eigen::MatrixXd> lt(lambda);
    step = lt.solve(eta);
    S.exp(mu, step, next);
    mu = next;
    if (step.norm() < kStepTol || it == kMaxSteps - 1) {
      Eigen::MatrixXd sigma = lt.solve(Eigen::MatrixXd::Identity(d, d));
      return {mu, 0.5 * (sigma + sigma.transpose())};
    }
  }
}

void product_adjoint(const manifold::StateSpace& S, const std::vector<ManifoldFrame>& frames,
                     const std::vector<Eigen::VectorXd>& mu,
                     const std::vector<Eigen::MatrixXd>& sigma, const ManifoldGaussian& product,
                     const Eigen::VectorXd& product_mu_bar,
                     const Eigen::MatrixXd& product_sigma_bar, std::vector<Eigen::VectorXd>& mu_bar,
                     std::vector<Eigen::MatrixXd>& sigma_bar) {
  using manifold::cross_matrix;
  using manifold::left_jacobian;
  using manifold::left_jacobian_inverse;
  const Eigen::Index n = S.tangent();
  const std::size_t P = frames.size();
  const auto& quats = S.quaternion_parts();
  const Eigen::VectorXd& x = product.mu;
  // The covariance is (sum_j Lambda_j)^-1, symmetrised: its gradient sends Lbar to the sum.
  const Eigen::MatrixXd sbar = 0.5 * (product_sigma_bar + product_sigma_bar.transpose());
  const Eigen::MatrixXd Lbar = -product.sigma * sbar * product.sigma;
  Eigen::VectorXd xbar = product_mu_bar;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);  // dG/dx
  std::vector<Eigen::VectorXd> m(P), u(P), Lu(P), mbar(P, Eigen::VectorXd::Zero(n));
  std::vector<Eigen::MatrixXd> T(P), L(P), dGdm(P);
  for (std::size_t j = 0; j < P; ++j) {
    m[j] = to_global(S, frames[j], mu[j]);
    const Eigen::MatrixXd C = frames[j].J * sigma[j] * frames[j].J.transpose();
    T[j] = S.transport(m[j], x);
    const Eigen::MatrixXd TC = T[j] * C * T[j].transpose();
    const Eigen::LLT<Eigen::MatrixXd> llt(TC);
    if (llt.info() != Eigen::Success)
      throw NumericalError("product: a frame's covariance is not positive definite");
    L[j] = llt.solve(Eigen::MatrixXd::Identity(n, n));
    u[j].resize(n);
    S.log(x, m[j], u[j]);
    Lu[j] = L[j] * u[j];
    // Log_x(m_j): -I and I on Euclidean parts; -J_l^-1(-u) and J_l^-1(u) on a quaternion part.
    Eigen::MatrixXd dudx = -Eigen::MatrixXd::Identity(n, n), dudm = Eigen::MatrixXd::Identity(n, n);
    for (const auto& q : quats) {
      const Eigen::Vector3d uq = u[j].segment<3>(q.tangent);
      dudx.block<3, 3>(q.tangent, q.tangent) = -left_jacobian_inverse(-uq);
      dudm.block<3, 3>(q.tangent, q.tangent) = left_jacobian_inverse(uq);
    }
    A += L[j] * dudx;
    dGdm[j] = L[j] * dudm;
    // Per quaternion part, T_j's block turns by omega = J_l(v/2) dv (v = Log_{m_j}(x) = -u_j
    // there): dT_j = [omega]x T_j, so dLambda_j = [omega]x Lambda_j - Lambda_j [omega]x and
    // Lambda_j u_j moves by dLu omega; omega = Dx dx + Dm dm_j.
    for (const auto& q : quats) {
      const Eigen::Vector3d uq = u[j].segment<3>(q.tangent), v = -uq;
      Eigen::MatrixXd dLu = L[j].middleCols<3>(q.tangent) * cross_matrix(uq);
      dLu.middleRows<3>(q.tangent) -= cross_matrix(Lu[j].segment<3>(q.tangent));
      const Eigen::Matrix3d Jh = left_jacobian(0.5 * v);
      const Eigen::Matrix3d Dx = Jh * left_jacobian_inverse(v),
                            Dm = -Jh * left_jacobian_inverse(-v);
      A.middleCols<3>(q.tangent) += dLu * Dx;
      dGdm[j].middleCols<3>(q.tangent) += dLu * Dm;
      // The covariance's gradient through omega: <Lbar, E_a Lambda_j - Lambda_j E_a>.
      Eigen::Vector3d g;
      for (int a = 0; a < 3; ++a) {
        Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, n);
        E.block<3, 3>(q.tangent, q.tangent) = cross_matrix(Eigen::Vector3d::Unit(a));
        g[a] = (Lbar.array() * (E * L[j] - L[j] * E).array()).sum();
      }
      xbar.segment<3>(q.tangent) += Dx.transpose() * g;
      mbar[j].segment<3>(q.tangent) += Dm.transpose() * g;
    }
  }
  const Eigen::VectorXd lambda = -A.transpose().partialPivLu().solve(xbar);
  for (std::size_t j = 0; j < P; ++j) {
    mbar[j] += dGdm[j].transpose() * lambda;
    // Lambda_j = T_j C_j^-1 T_j^T moves by -Lambda_j T_j dC T_j^T Lambda_j: from G (lambda^T
    // dLambda_j u_j) and from the covariance (<Lbar, dLambda_j>).
    const Eigen::MatrixXd Cbar =
        -T[j].transpose() * (L[j] * lambda * Lu[j].transpose() + L[j] * Lbar * L[j]) * T[j];
    // To the local Gaussian: m_j = frame_j(mu_j) moves by J_j e, C_j = J_j sigma_j J_j^T.
    mu_bar[j] += frames[j].J.transpose() * mbar[j];
    sigma_bar[j] += frames[j].J.transpose() * Cbar * frames[j].J;
  }
}

void GmrAdjoint::reset(Eigen::Index K, Eigen::Index tangent) {
  mu.assign(static_cast<std::size_t>(K), Eigen::VectorXd::Zero(tangent));
  sigma.assign(static_cast<std::size_t>(K), Eigen::MatrixXd::Zero(tangent, tangent));
  prior.setZero(K);
}

ManifoldGmr::ManifoldGmr(const manifold::StateSpace& S, const Eigen::VectorXd& priors,
                         const std::vector<ManifoldGaussian>& comps)
    : S_(S), priors_(priors), comps_(comps) {
  const Eigen::Index K = priors.size(), d = S.tangent() - 1;
  log_norm_.resize(K);
  inv_var_t_.resize(K);
  gain_.resize(d, K);
  cond_.resize(static_cast<std::size_t>(K));
  h_.resize(K);
  x_.resize(S.ambient());
  next_.resize(S.ambient());
  u_.resize(d + 1);
  moved_.resize(d);
  step_.resize(d + 1);
  delta_.resize(d, K);
  // The conditioning of each component on time, in the tangent coordinates of its mean.
  for (Eigen::Index i = 0; i < K; ++i)
    detail::gmr::condition_on_time(comps[static_cast<std::size_t>(i)].sigma, priors[i], i,
                                   log_norm_, inv_var_t_, gain_,
                                   cond_[static_cast<std::size_t>(i)]);
}

void ManifoldGmr::at(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::MatrixXd* sigma) {
  const Eigen::Index K = priors_.size(), d = S_.tangent() - 1, A = S_.ambient();
  for (Eigen::Index i = 0; i < K; ++i)
    h_[i] = detail::gmr::log_weight(log_norm_[i], inv_var_t_[i],
                                    t - comps_[static_cast<std::size_t>(i)].mu[0]);
  const Eigen::Index best = detail::gmr::normalise_log_weights(h_);
  x_ = comps_[static_cast<std::size_t>(best)].mu;
  x_[0] = t;
  for (int it = 0; it < kMaxSteps; ++it) {
    // Each component's conditional mean, linearised in the tangent space at the estimate x:
    // Log_x(mu_i) + transported gain_i (t - mu_t,i).
    for (Eigen::Index i = 0; i < K; ++i) {
      const auto& g = comps_[static_cast<std::size_t>(i)];
      S_.log(x_, g.mu, u_);
      transport_spatial(g.mu, x_, gain_.col(i), moved_);
      delta_.col(i) = detail::gmr::conditional_mean(u_.tail(d), moved_, t - g.mu[0]);
    }
    step_[0] = 0.0;
    step_.tail(d).noalias() = delta_ * h_;
    if (step_.norm() < kStepTol || it == kMaxSteps - 1) break;
    S_.exp(x_, step_, next_);
    x_.swap(next_);
  }
  mean = x_.tail(A - 1);
  if (sigma != nullptr) {
    // The mixture of the conditionals in the tangent space at the mean, each component's
    // conditional covariance transported there.
    std::vector<Eigen::MatrixXd> T(static_cast<std::size_t>(K));
    for (Eigen::Index i = 0; i < K; ++i)
      T[static_cast<std::size_t>(i)] =
          S_.transport(comps_[static_cast<std::size_t>(i)].mu, x_).bottomRightCorner(d, d);
    Eigen::VectorXd m(d), dm(d);
    detail::gmr::mixture_moments(
        h_, delta_,
        [&](Eigen::Index i) -> Eigen::MatrixXd {
          const auto& Ti = T[static_cast<std::size_t>(i)];
          return Ti * cond_[static_cast<std::size_t>(i)] * Ti.transpose();
        },
        m, sigma, dm);
  }
}

void ManifoldGmr::mean_adjoint(double t, const Eigen::Ref<const Eigen::VectorXd>& g,
                               GmrAdjoint& out) {
  using manifold::left_jacobian;
  using manifold::left_jacobian_inverse;
  const Eigen::Index K = priors_.size(), d = S_.tangent() - 1;
  const auto& quats = S_.quaternion_parts();
  const auto nq = static_cast<Eigen::Index>(quats.size());
  // The Logs Log_x(mu_i) and the transported gains T_i g_i at the converged mean (spatial), with
  // each component's transport R and left Jacobian J_l(-u / 2) per quaternion part kept for the
  // two loops below (both read them; computing them once is the same numbers).
  Eigen::MatrixXd logs(d, K), moved(d, K);
  std::vector<Eigen::Matrix3d> R(static_cast<std::size_t>(K * nq)), Jh(R.size());
  for (Eigen::Index i = 0; i < K; ++i) {
    const auto& c = comps_[static_cast<std::size_t>(i)];
    S_.log(x_, c.mu, u_);
    logs.col(i) = u_.tail(d);
    moved.col(i) = gain_.col(i);  // transport_spatial's, R kept
    for (Eigen::Index p = 0; p < nq; ++p) {
      const auto& q = quats[static_cast<std::size_t>(p)];
      const auto ip = static_cast<std::size_t>(i * nq + p);
      const Eigen::Index o = q.tangent - 1;
      R[ip] = manifold::transport(c.mu.segment<4>(q.ambient), x_.segment<4>(q.ambient));
      const auto v = gain_.col(i);
      moved.col(i).segment<3>(o) =
          R[ip].col(0) * v[o] + R[ip].col(1) * v[o + 1] + R[ip].col(2) * v[o + 2];
      Jh[ip] = left_jacobian(-0.5 * Eigen::Vector3d(logs.col(i).segment<3>(o)));
    }
  }
  // lambda = -(dF/dx)^-T g, dF/dx block-diagonal by part: -I on Euclidean parts; on a quaternion
  // part sum_i h_i (dLog_x(mu_i)/dx + dt_i d(T_i g_i)/dx), with u_i = Log_x(mu_i) and
  // Log_{mu_i}(x) = -u_i: dLog_x(mu)/dx = -J_l^-1(-u), and T_i g_i = R(exp(-u_i / 2)) g_i moves
  // by -[T_i g_i]x J_l(-u_i / 2) J_l^-1(-u_i) (S^3's left Jacobians J_l, manifold.hpp).
  Eigen::VectorXd lambda = g;
  for (Eigen::Index p = 0; p < nq; ++p) {
    const Eigen::Index o = quats[static_cast<std::size_t>(p)].tangent - 1;
    Eigen::Matrix3d Aq = Eigen::Matrix3d::Zero();
    for (Eigen::Index i = 0; i < K; ++i) {
      const Eigen::Vector3d u = logs.col(i).segment<3>(o);
      const double dt = t - comps_[static_cast<std::size_t>(i)].mu[0];
      const Eigen::Matrix3d Jin = left_jacobian_inverse(-u);
      Aq -= h_[i] * (Jin + dt * manifold::cross_matrix(moved.col(i).segment<3>(o)) *
                               Jh[static_cast<std::size_t>(i * nq + p)] * Jin);
    }
    lambda.segment<3>(o) = -Aq.transpose().partialPivLu().solve(g.segment<3>(o));
  }
  // Each parameter's dF^T lambda. F = sum_i h_i delta_i, delta_i = u_i + dt_i T_i g_i.
  Eigen::VectorXd hbar(K), dtbar(K);
  for (Eigen::Index i = 0; i < K; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    const auto& c = comps_[ii];
    const double dt = t - c.mu[0], hi = h_[i];
    hbar[i] = lambda.dot(logs.col(i) + dt * moved.col(i));
    dtbar[i] = hi * lambda.dot(moved.col(i));
    // The gain (tangent at mu_i): dF/dg_i = h_i dt_i T_i, so gbar = h_i dt_i T_i^T lambda.
    Eigen::VectorXd gbar = hi * dt * lambda;
    // The mean (Exp_mu(e)): on Euclidean parts u_i = mu_i - x and T_i = I; on a quaternion part
    // dLog_x(mu)/dmu = J_l^-1(u), and Log_mu(x) = -u moves by -J_l^-1(u) de, so T_i g_i by
    // [T_i g_i]x J_l(-u / 2) J_l^-1(u).
    Eigen::VectorXd mubar = hi * lambda;
    for (Eigen::Index p = 0; p < nq; ++p) {
      const auto ip = static_cast<std::size_t>(i * nq + p);
      const Eigen::Index o = quats[static_cast<std::size_t>(p)].tangent - 1;
      const Eigen::Vector3d u = logs.col(i).segment<3>(o);
      gbar.segment<3>(o) = hi * dt * (R[ip].transpose() * lambda.segment<3>(o));
      const Eigen::Matrix3d Jiu = left_jacobian_inverse(u);
      const Eigen::Matrix3d dmove =
          manifold::cross_matrix(moved.col(i).segment<3>(o)) * Jh[ip] * Jiu;
      mubar.segment<3>(o) = hi * (Jiu + dt * dmove).transpose() * lambda.segment<3>(o);
    }
    out.mu[ii].tail(d) += mubar;
    // The gain is sigma_yt / sigma_tt.
    const double inv = inv_var_t_[i];
    out.sigma[ii].col(0).tail(d) += inv * gbar;
    out.sigma[ii](0, 0) -= inv * gbar.dot(gain_.col(i));
  }
  // The weights: h = softmax(log_norm_i - dt_i^2 / (2 sigma_tt,i)), log_norm_i = log pi_i -
  // log(2 pi sigma_tt,i) / 2.
  const double mean_hbar = h_.dot(hbar);
  for (Eigen::Index i = 0; i < K; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    const double lw = h_[i] * (hbar[i] - mean_hbar), inv = inv_var_t_[i];
    const double dt = t - comps_[ii].mu[0];
    out.prior[i] += lw / priors_[i];
    out.sigma[ii](0, 0) += lw * (-0.5 * inv + 0.5 * dt * dt * inv * inv);
    dtbar[i] -= lw * dt * inv;
    out.mu[ii][0] -= dtbar[i];  // dt = t - mu_t
  }
}

void ManifoldGmr::transport_spatial(const Eigen::VectorXd& from, const Eigen::VectorXd& to,
                                    const Eigen::Ref<const Eigen::VectorXd>& v,
                                    Eigen::VectorXd& out) const {
  out = v;
  for (const auto& q : S_.quaternion_parts()) {
    const Eigen::Matrix3d R =
        manifold::transport(from.segment<4>(q.ambient), to.segment<4>(q.ambient));
    const Eigen::Index o = q.tangent - 1;
    out.segment<3>(o) = R.col(0) * v[o] + R.col(1) * v[o + 1] + R.col(2) * v[o + 2];
  }
}

}  // namespace tpgmm::riemannian_detail
