// Eq. 13 of model addition (§4.2) on the manifold: its gradient with respect to the mixing matrix.

#include "eq13_manifold.hpp"

#include <Eigen/LU>
#include <cmath>
#include <optional>

namespace tpgmm::detail {

using riemannian_detail::ManifoldGmr;

ManifoldEq13Gradient::ManifoldEq13Gradient(const ManifoldSimplifier& simplifier,
                                           const std::vector<Demonstration>& targets)
    : s_(simplifier), S_(simplifier.space()), targets_(&targets) {
  for (const Demonstration& d : targets) {
    bool constant = true;
    for (const auto& tr : d.frames) constant = constant && tr.is_constant();
    std::vector<Slot> slots(constant ? 1 : static_cast<std::size_t>(d.samples()));
    for (std::size_t k = 0; k < slots.size(); ++k) {
      std::vector<Frame> f;
      for (const auto& tr : d.frames) f.push_back(tr.at(static_cast<Eigen::Index>(k)));
      slots[k].frames = riemannian_detail::manifold_frames(S_, f);
    }
    slots_.push_back(std::move(slots));
  }
}

bool ManifoldEq13Gradient::operator()(const double* w, ManifoldModel& model, double& f,
                                      double* grad) const {
  if (!s_.simplify(w, model)) return false;
  const Eigen::Index K = s_.cols(), K12 = s_.rows(), P = s_.frames(), d = S_.tangent() - 1;
  const auto uK = static_cast<std::size_t>(K), uP = static_cast<std::size_t>(P);
  std::vector<Eigen::VectorXd> mu(uP);
  std::vector<Eigen::MatrixXd> sigma(uP);
  auto products = [&](Slot& slot) {
    slot.comps.resize(uK);
    for (Eigen::Index i = 0; i < K; ++i) {
      for (Eigen::Index j = 0; j < P; ++j) {
        mu[static_cast<std::size_t>(j)] = model.mu(j, i);
        sigma[static_cast<std::size_t>(j)] = model.sigma(j, i);
      }
      slot.comps[static_cast<std::size_t>(i)] =
          riemannian_detail::product_component(S_, slot.frames, mu, sigma);
    }
    slot.adjoint.reset(K, d + 1);
  };
  // The value as ManifoldEq13Targets computes it (reproduce_riemannian: the model checked, the
  // products, GMR sample by sample), with each sample's adjoint.
  Eigen::VectorXd a(S_.ambient()), b(S_.ambient()), u(S_.tangent()), row(model.dim());
  f = 0.0;
  try {
    model.validate("model");
    for (std::size_t m = 0; m < targets_->size(); ++m) {
      const Demonstration& dm = (*targets_)[m];
      std::vector<Slot>& slots = slots_[m];
      const double T = static_cast<double>(dm.samples());
      std::optional<ManifoldGmr> gmr;
      double s = 0.0;
      for (Eigen::Index k = 0; k < dm.samples(); ++k) {
        Slot& slot = slots[slots.size() == 1 ? 0 : static_cast<std::size_t>(k)];
        if (k == 0 || slots.size() > 1) {
          products(slot);
          gmr.emplace(S_, model.priors(), slot.comps);
        }
        gmr->at(dm.t[k], row, nullptr);
        a[0] = b[0] = dm.t[k];
        a.tail(a.size() - 1) = dm.y.row(k).transpose();
        b.tail(b.size() - 1) = row;
        S_.log(a, b, u);
        s += u.squaredNorm();
        // d|Log_y(x)|^2 at x = Exp_x(e) is 2 J_l^-1(Log_y(x))^T Log_y(x) e = 2 Log_y(x) e.
        if (grad != nullptr) gmr->mean_adjoint(dm.t[k], (2.0 / T) * u.tail(d), slot.adjoint);
      }
      f += s / T;
    }
  } catch (const InvalidInput&) {
    return false;  // a simplified model the reproduction refuses
  } catch (const NumericalError&) {
    return false;  // a product's covariance is not positive definite
  }
  if (grad == nullptr) return true;

  const Eigen::Map<const Eigen::MatrixXd> W(w, K12, K);
  Eigen::Map<Eigen::MatrixXd> G(grad, K12, K);
  const Eigen::VectorXd& beta = s_.beta();
  // Eq. 7 exactly: priors = pi / sum(pi), pi = W^T beta.
  Eigen::VectorXd dprior = Eigen::VectorXd::Zero(K);
  for (const auto& slots : slots_)
    for (const Slot& slot : slots) dprior += slot.adjoint.prior;
  const Eigen::VectorXd pi = W.transpose() * beta;
  const double pisum = pi.sum(), dot = dprior.dot(model.priors());
  for (Eigen::Index l = 0; l < K; ++l)
    for (Eigen::Index i = 0; i < K12; ++i) G(i, l) = beta[i] * (dprior[l] - dot) / pisum;

  // The products (eq. 2 on the manifold) in reverse: each slot's product l sends its adjoint to
  // the local Gaussians of component l (summed over the slots).
  std::vector<std::vector<Eigen::VectorXd>> lmu(uK, std::vector<Eigen::VectorXd>(uP));
  std::vector<std::vector<Eigen::MatrixXd>> lsigma(uK, std::vector<Eigen::MatrixXd>(uP));
  try {
    for (Eigen::Index l = 0; l < K; ++l) {
      const auto ul = static_cast<std::size_t>(l);
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        mu[uj] = model.mu(j, l);
        sigma[uj] = model.sigma(j, l);
        lmu[ul][uj] = Eigen::VectorXd::Zero(S_.tangent());
        lsigma[ul][uj] = Eigen::MatrixXd::Zero(S_.tangent(), S_.tangent());
      }
      for (const auto& slots : slots_)
        for (const Slot& slot : slots)
          riemannian_detail::product_adjoint(S_, slot.frames, mu, sigma, slot.comps[ul],
                                             slot.adjoint.mu[ul], slot.adjoint.sigma[ul], lmu[ul],
                                             lsigma[ul]);
    }
  } catch (const NumericalError&) {
    return false;
  }

  // Eq. 8-9 (the Karcher means and the merged covariances) in reverse: per component l and frame
  // j the merge's adjoint gives the gradient in its weights a = (w_l o beta) / (w_l . beta), and
  // a's normalisation takes it to w: da_k / dw_il = beta_i (delta_ki - a_k) / (w_l . beta).
  Eigen::VectorXd al(K12), abar(K12);
  for (Eigen::Index l = 0; l < K; ++l) {
    const auto ul = static_cast<std::size_t>(l);
    al = W.col(l).cwiseProduct(beta);
    const double sl = al.sum();
    al /= sl;
    abar.setZero();
    for (Eigen::Index j = 0; j < P; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      s_.merge_adjoint(j, al, model.mu(j, l), lmu[ul][uj], lsigma[ul][uj], abar);
    }
    const double mean_bar = abar.dot(al);
    for (Eigen::Index i = 0; i < K12; ++i) G(i, l) += beta[i] * (abar[i] - mean_bar) / sl;
  }
  return true;
}

// The merged Gaussian of ManifoldSimplifier::merge: mu the weighted Karcher mean of the means
// theta_i, the zero of F(mu, a) = sum_i a_i L_i with L_i = Log_mu(theta_i); sigma =
// sym(sum_i a_i (Y_i + L_i L_i^T)) with Y_i = T_i Xi_i T_i^T, T_i the transport from theta_i to mu.
// With mu moved to Exp_mu(e):
// - L_i moves by D_i e: -I on Euclidean parts, -J_l^-1(-L_i) on a quaternion part (manifold.hpp);
// - T_i's quaternion block turns, dT_i = [omega]x T_i with omega = J_l(v/2) J_l^-1(v) e,
//   v = Log_theta_i(mu) = -L_i (as in product_adjoint), so Y_i moves by E Y_i - Y_i E with E the
//   [omega]x block.
// By the implicit function theorem e = -M^-1 sum_i L_i da_i, M = sum_i a_i D_i; so with
// Sbar = sym(sigma_bar) and e's total adjoint ebar = mu_bar + sum_i a_i (2 D_i^T Sbar L_i +
// (the turn's) Dx_i^T g_i), lambda = -M^-T ebar and a_bar_i = <Sbar, Y_i + L_i L_i^T> +
// lambda . L_i.
void ManifoldSimplifier::merge_adjoint(Eigen::Index j, const Eigen::VectorXd& a,
                                       const Eigen::VectorXd& mu, const Eigen::VectorXd& mu_bar,
                                       const Eigen::MatrixXd& sigma_bar,
                                       Eigen::VectorXd& a_bar) const {
  using manifold::cross_matrix;
  using manifold::left_jacobian;
  using manifold::left_jacobian_inverse;
  const Eigen::MatrixXd& theta = theta_[static_cast<std::size_t>(j)];
  const Eigen::Index n = S_.tangent();
  const auto& quats = S_.quaternion_parts();
  const Eigen::MatrixXd Sbar = 0.5 * (sigma_bar + sigma_bar.transpose());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, n), L(n, K12_);
  Eigen::VectorXd ebar = mu_bar, u(n);
  std::vector<Eigen::MatrixXd> Y(static_cast<std::size_t>(K12_));
  for (Eigen::Index i = 0; i < K12_; ++i) {
    S_.log(mu, theta.col(i), u);
    L.col(i) = u;
    Y[static_cast<std::size_t>(i)] =
        riemannian_detail::transported(S_, theta.col(i), mu, xi_[idx(j, i)]);
    Eigen::MatrixXd Di = -Eigen::MatrixXd::Identity(n, n);
    for (const auto& q : quats) {
      Di.block<3, 3>(q.tangent, q.tangent) = -left_jacobian_inverse(-u.segment<3>(q.tangent));
    }
    if (a[i] == 0.0) continue;  // merge() skips it: no term of sigma, none of F
    M += a[i] * Di;
    ebar += a[i] * 2.0 * Di.transpose() * (Sbar * u);
    for (const auto& q : quats) {
      const Eigen::Vector3d v = -u.segment<3>(q.tangent);
      const Eigen::Matrix3d Dx = left_jacobian(0.5 * v) * left_jacobian_inverse(v);
      const Eigen::MatrixXd& Yi = Y[static_cast<std::size_t>(i)];
      Eigen::Vector3d g;
      for (int c = 0; c < 3; ++c) {
        Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, n);
        E.block<3, 3>(q.tangent, q.tangent) = cross_matrix(Eigen::Vector3d::Unit(c));
        g[c] = (Sbar.array() * (E * Yi - Yi * E).array()).sum();
      }
      ebar.segment<3>(q.tangent) += a[i] * Dx.transpose() * g;
    }
  }
  const Eigen::VectorXd lambda = -M.transpose().partialPivLu().solve(ebar);
  for (Eigen::Index i = 0; i < K12_; ++i) {
    const Eigen::MatrixXd C = Y[static_cast<std::size_t>(i)] + L.col(i) * L.col(i).transpose();
    a_bar[i] += (Sbar.array() * C.array()).sum() + lambda.dot(L.col(i));
  }
}

}  // namespace tpgmm::detail
