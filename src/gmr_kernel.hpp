#pragma once
// Gaussian mixture regression on time, written once. Every reproduction path calls these: the
// Reproducer (one sample), ConstantFramesMean and VaryingFramesMean (all T samples at once, one
// array per matrix entry) and the manifold's GMR (in tangent coordinates). The entry formulas are
// templates over double and Eigen array expressions, so the vectorised paths evaluate the same
// expressions, in the same order, as the one-sample paths.
//
// A component is a Gaussian over [t; y] (time first). Conditioned on t it gives the weight
//   h_i(t) ∝ pi_i N(t | mu_t, sigma_tt),
// the mean m_i(t) = mu_y + gain (t - mu_t) with gain = sigma_yt / sigma_tt, and the covariance
// C_i = sigma_yy - sigma_yt gain^T; the mixture is m = sum_i h_i m_i and
// Sigma = sum_i h_i (C_i + m_i m_i^T) - m m^T, written about the mean for accuracy:
// sum_i h_i (C_i + (m_i - m)(m_i - m)^T).

#include <Eigen/Core>
#include <cmath>
#include <numbers>

namespace tpgmm::detail::gmr {

/// log pi_i - 1/2 log(2 pi sigma_tt): the log of the normaliser of component i's time weight.
template <class Prior, class Var>
auto log_normaliser(const Prior& prior, const Var& var_t) {
  using std::log;
  return log(prior) - 0.5 * log(2.0 * std::numbers::pi * var_t);
}

/// log(pi_i N(t | mu_t, sigma_tt)) from the normaliser, 1 / sigma_tt and dt = t - mu_t.
template <class Norm, class Inv, class Dt>
auto log_weight(const Norm& log_norm, const Inv& inv_var_t, const Dt& dt) {
  return log_norm - 0.5 * inv_var_t * (dt * dt);
}

/// The conditional mean mu_y + gain dt (an entry, or a D × K matrix times diag(dt)).
template <class Mean, class Gain, class Dt>
auto conditional_mean(const Mean& mu_y, const Gain& gain, const Dt& dt) {
  return mu_y + gain * dt;
}

/// Entry (a, b) of the conditional covariance sigma_yy - sigma_yt gain^T:
/// sigma_ab - sigma_at gain_b.
template <class Sab, class Sat, class Gb>
auto conditional_covariance(const Sab& sigma_ab, const Sat& sigma_at, const Gb& gain_b) {
  return sigma_ab - sigma_at * gain_b;
}

/// Component i's share of entry (a, b) of the mixture covariance with the spread term:
/// h_i (C_i(a, b) + (m_i - m)_a (m_i - m)_b).
template <class H, class C, class Da, class Db>
auto spread_share(const H& h, const C& c_ab, const Da& dm_a, const Db& dm_b) {
  return h * (c_ab + dm_a * dm_b);
}

/// One Gaussian's conditioning on its first variable (time): sigma ((1+d) × (1+d), time first;
/// on a manifold d is the tangent dimension) and prior give component i's log_norm[i],
/// inv_var_t[i] = 1 / sigma_tt, gain column i (d) and the conditional covariance cond (d × d).
/// sigma_tt must be positive (the caller's check).
inline void condition_on_time(const Eigen::MatrixXd& sigma, double prior, Eigen::Index i,
                              Eigen::VectorXd& log_norm, Eigen::VectorXd& inv_var_t,
                              Eigen::MatrixXd& gain, Eigen::MatrixXd& cond) {
  const Eigen::Index d = sigma.rows() - 1;
  const double var_t = sigma(0, 0);
  inv_var_t[i] = 1.0 / var_t;
  log_norm[i] = log_normaliser(prior, var_t);
  for (Eigen::Index a = 0; a < d; ++a) gain(a, i) = sigma(1 + a, 0) * inv_var_t[i];
  cond.resize(d, d);
  for (Eigen::Index b = 0; b < d; ++b)
    for (Eigen::Index a = 0; a < d; ++a)
      cond(a, b) = conditional_covariance(sigma(1 + a, 1 + b), sigma(1 + a, 0), gain(b, i));
}

/// Log-weights (K) into responsibilities in place, normalised in the log domain; returns the
/// index of the largest weight.
inline Eigen::Index normalise_log_weights(Eigen::VectorXd& w) {
  Eigen::Index best = 0;
  const double mx = w.maxCoeff(&best);
  w.array() = (w.array() - mx).exp();
  w /= w.sum();
  return best;
}

/// The mixture at one time from the responsibilities h (K), the conditional means m (d × K) and
/// cond(i), the conditional covariance of component i (d × d): mean = sum_i h_i m_i and, when
/// sigma is not null, the covariance with the spread term (exactly symmetric). dm is a
/// workspace (d).
template <class Cond>
void mixture_moments(const Eigen::VectorXd& h, const Eigen::MatrixXd& m, Cond&& cond,
                     Eigen::Ref<Eigen::VectorXd> mean, Eigen::MatrixXd* sigma,
                     Eigen::VectorXd& dm) {
  const Eigen::Index K = h.size(), d = m.rows();
  mean.setZero();
  for (Eigen::Index i = 0; i < K; ++i) mean += h[i] * m.col(i);
  if (sigma == nullptr) return;
  sigma->setZero(d, d);
  for (Eigen::Index i = 0; i < K; ++i) {
    dm = m.col(i) - mean;
    const auto& C = cond(i);
    for (Eigen::Index b = 0; b < d; ++b)
      for (Eigen::Index a = 0; a <= b; ++a)
        (*sigma)(a, b) += spread_share(h[i], C(a, b), dm[a], dm[b]);
  }
  sigma->triangularView<Eigen::StrictlyLower>() = sigma->transpose();
}

}  // namespace tpgmm::detail::gmr
