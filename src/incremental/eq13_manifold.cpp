// Eq. 13 of model addition (§4.2) on the manifold: its gradient with respect to the mixing matrix.

#include "eq13_manifold.hpp"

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

  // Eq. 8-9 (the Karcher means and the merged covariances): component l's local Gaussians for
  // w(i, l) moved by +-h (central differences; forward ones within h of the bound 0, where a
  // negative weight would leave the Karcher mean), contracted with their adjoints.
  Eigen::VectorXd al(K12), v(S_.tangent());
  auto moved = [&](Eigen::Index i, Eigen::Index l, double wil, std::vector<Eigen::VectorXd>& mu_l,
                   std::vector<Eigen::MatrixXd>& sigma_l) {
    al = W.col(l).cwiseProduct(beta);
    al[i] = wil * beta[i];
    al /= al.sum();
    for (Eigen::Index j = 0; j < P; ++j)
      s_.merge(j, al, mu_l[static_cast<std::size_t>(j)], sigma_l[static_cast<std::size_t>(j)]);
  };
  std::vector<Eigen::VectorXd> mu_p(uP), mu_m(uP);
  std::vector<Eigen::MatrixXd> sigma_p(uP), sigma_m(uP);
  for (Eigen::Index l = 0; l < K; ++l) {
    const auto ul = static_cast<std::size_t>(l);
    for (Eigen::Index i = 0; i < K12; ++i) {
      const double wil = W(i, l);
      const bool central = wil >= 1e-5;
      const double h = central ? 1e-5 : 1e-7;
      moved(i, l, wil + h, mu_p, sigma_p);
      if (central) moved(i, l, wil - h, mu_m, sigma_m);
      double sum = 0.0;
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        S_.log(model.mu(j, l), mu_p[uj], u);
        Eigen::MatrixXd dsigma = sigma_p[uj];
        if (central) {
          S_.log(model.mu(j, l), mu_m[uj], v);
          u -= v;
          dsigma -= sigma_m[uj];
        } else {
          dsigma -= model.sigma(j, l);
        }
        sum += lmu[ul][uj].dot(u) + (lsigma[ul][uj].array() * dsigma.array()).sum();
      }
      G(i, l) += sum / (central ? 2.0 * h : h);
    }
  }
  return true;
}

}  // namespace tpgmm::detail
