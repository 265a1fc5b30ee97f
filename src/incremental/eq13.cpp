// Eq. 13 of model addition (§4.2) and its exact gradient with respect to the mixing matrix.

#include "eq13.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>

#include "tpgmm/incremental.hpp"

namespace tpgmm {

double eq13_objective(const Model& model, const std::vector<Demonstration>& targets) {
  for (const auto& d : targets) validate_demonstration(d, model.dim(), model.frames());
  return detail::Eq13Targets(targets, model.components())(model);
}

namespace detail {

bool Eq13Gradient::operator()(const double* w, Model& model, double& f, double* grad) const {
  if (!s_.simplify(w, model)) return false;
  const Eigen::Index P = model.frames(), D = model.dim(), var = D + 1;
  std::vector<Eigen::VectorXd> dmu(static_cast<std::size_t>(P * K_), Eigen::VectorXd::Zero(var));
  std::vector<Eigen::MatrixXd> dsig(static_cast<std::size_t>(P * K_),
                                    Eigen::MatrixXd::Zero(var, var));
  Eigen::VectorXd dpn = Eigen::VectorXd::Zero(K_);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(var, var);
  Eigen::LLT<Eigen::MatrixXd> llt(var);
  f = 0.0;
  for (const Target& tg : targets_) {
    const Eigen::Index T = tg.t.size();
    // Forward: the products and GMR quantities of every component.
    std::vector<std::vector<Eigen::MatrixXd>> Pj(static_cast<std::size_t>(K_));
    std::vector<std::vector<Eigen::VectorXd>> mj(static_cast<std::size_t>(K_));
    std::vector<Eigen::MatrixXd> Sp(static_cast<std::size_t>(K_));
    std::vector<Eigen::VectorXd> eta(static_cast<std::size_t>(K_)),
        mup(static_cast<std::size_t>(K_));
    Eigen::VectorXd sig(K_), mut(K_);
    Eigen::MatrixXd muy(D, K_), g(D, K_);
    for (Eigen::Index l = 0; l < K_; ++l) {
      const auto ll = static_cast<std::size_t>(l);
      Eigen::MatrixXd Lam = Eigen::MatrixXd::Zero(var, var);
      eta[ll] = Eigen::VectorXd::Zero(var);
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto& A = tg.A[static_cast<std::size_t>(j)];
        const Eigen::MatrixXd S = A * model.sigma(j, l) * A.transpose();
        llt.compute(S);
        if (llt.info() != Eigen::Success) return false;
        Eigen::MatrixXd Pinv = I;
        llt.solveInPlace(Pinv);
        const Eigen::VectorXd m = A * model.mu(j, l) + tg.b[static_cast<std::size_t>(j)];
        Lam += Pinv;
        eta[ll] += Pinv * m;
        Pj[ll].push_back(std::move(Pinv));
        mj[ll].push_back(m);
      }
      llt.compute(Lam);
      if (llt.info() != Eigen::Success) return false;
      Sp[ll] = I;
      llt.solveInPlace(Sp[ll]);
      mup[ll] = Sp[ll] * eta[ll];
      sig[l] = Sp[ll](0, 0);
      mut[l] = mup[ll][0];
      muy.col(l) = mup[ll].tail(D);
      g.col(l) = Sp[ll].col(0).tail(D) / sig[l];
    }
    Eigen::MatrixXd h(T, K_);
    for (Eigen::Index l = 0; l < K_; ++l) {
      h.col(l).array() = std::log(model.priors()[l]) -
                         0.5 * std::log(2.0 * std::numbers::pi * sig[l]) -
                         0.5 * (tg.t.array() - mut[l]).square() / sig[l];
    }
    const Eigen::VectorXd mx = h.rowwise().maxCoeff();
    for (Eigen::Index l = 0; l < K_; ++l) h.col(l).array() = (h.col(l) - mx).array().exp();
    const Eigen::VectorXd tot = h.rowwise().sum();
    for (Eigen::Index l = 0; l < K_; ++l) h.col(l).array() /= tot.array();
    Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(T, D);
    std::vector<Eigen::MatrixXd> c(static_cast<std::size_t>(K_));
    for (Eigen::Index l = 0; l < K_; ++l) {
      const Eigen::ArrayXd dt = tg.t.array() - mut[l];
      Eigen::MatrixXd cl(T, D);
      for (Eigen::Index d = 0; d < D; ++d) cl.col(d).array() = muy(d, l) + g(d, l) * dt;
      mean += (cl.array().colwise() * h.col(l).array()).matrix();
      c[static_cast<std::size_t>(l)] = std::move(cl);
    }
    const Eigen::MatrixXd r = mean - tg.y;
    f += r.squaredNorm() / static_cast<double>(T);
    if (grad == nullptr) continue;

    // Backward through GMR.
    const Eigen::MatrixXd dmean = 2.0 / static_cast<double>(T) * r;
    Eigen::MatrixXd dh(T, K_);
    for (Eigen::Index l = 0; l < K_; ++l)
      dh.col(l) = (dmean.array() * c[static_cast<std::size_t>(l)].array()).rowwise().sum().matrix();
    const Eigen::VectorXd sh = (h.array() * dh.array()).rowwise().sum();
    for (Eigen::Index l = 0; l < K_; ++l) {
      const auto ll = static_cast<std::size_t>(l);
      const Eigen::ArrayXd dt = tg.t.array() - mut[l];
      const Eigen::ArrayXd hl = h.col(l).array();
      const Eigen::ArrayXd dlogw = hl * (dh.col(l).array() - sh.array());  // softmax
      const Eigen::VectorXd dmuy = dmean.transpose() * hl.matrix();
      const Eigen::VectorXd dg = dmean.transpose() * (hl * dt).matrix();
      double dmut = -(dmean * g.col(l)).dot(hl.matrix());
      double dsig_l = (dlogw * (-0.5 / sig[l] + 0.5 * dt.square() / (sig[l] * sig[l]))).sum();
      dmut += (dlogw * dt / sig[l]).sum();
      dpn[l] += dlogw.sum() / model.priors()[l];
      dsig_l -= g.col(l).dot(dg) / sig[l];
      Eigen::MatrixXd dSp = Eigen::MatrixXd::Zero(var, var);
      dSp(0, 0) = dsig_l;
      dSp.col(0).tail(D) = dg / sig[l];
      Eigen::VectorXd dmup(var);
      dmup[0] = dmut;
      dmup.tail(D) = dmuy;
      // mu_p = Sigma_p eta; Sigma_p = Lambda^{-1}.
      dSp += dmup * eta[ll].transpose();
      const Eigen::VectorXd deta = Sp[ll].transpose() * dmup;
      const Eigen::MatrixXd dLam = -Sp[ll].transpose() * dSp * Sp[ll].transpose();
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto jj = static_cast<std::size_t>(j);
        const Eigen::MatrixXd& Pm = Pj[ll][jj];
        const Eigen::MatrixXd dP = dLam + deta * mj[ll][jj].transpose();
        const Eigen::VectorXd dm = Pm.transpose() * deta;
        const Eigen::MatrixXd dS = -Pm.transpose() * dP * Pm.transpose();
        const auto& A = tg.A[jj];
        dsig[static_cast<std::size_t>(j * K_ + l)] += A.transpose() * dS * A;
        dmu[static_cast<std::size_t>(j * K_ + l)] += A.transpose() * dm;
      }
    }
  }
  if (grad == nullptr) return true;

  // Backward through the simplification (eq. 7-9) to w.
  const Eigen::Map<const Eigen::MatrixXd> W(w, K12_, K_);
  Eigen::Map<Eigen::MatrixXd> G(grad, K12_, K_);
  const Eigen::VectorXd& beta = s_.beta();
  const Eigen::VectorXd pi = W.transpose() * beta;
  const double pisum = pi.sum();
  const double dot = dpn.dot(model.priors());
  for (Eigen::Index l = 0; l < K_; ++l) {
    double dpi = (dpn[l] - dot) / pisum;  // priors = pi / sum(pi)
    Eigen::VectorXd da = Eigen::VectorXd::Zero(K12_);
    for (Eigen::Index j = 0; j < P; ++j) {
      const auto q = static_cast<std::size_t>(j * K_ + l);
      const Eigen::VectorXd dmu_total = dmu[q] - (dsig[q] + dsig[q].transpose()) * model.mu(j, l);
      for (Eigen::Index i = 0; i < K12_; ++i) {
        const Eigen::VectorXd& th = s_.theta(j, i);
        da[i] += th.dot(dmu_total) +
                 (dsig[q].array() * (s_.xi(j, i) + th * th.transpose()).array()).sum();
      }
    }
    // a_il = w_il beta_i / pi_l.
    for (Eigen::Index i = 0; i < K12_; ++i) dpi -= da[i] * W(i, l) * beta[i] / (pi[l] * pi[l]);
    for (Eigen::Index i = 0; i < K12_; ++i) G(i, l) = beta[i] * (da[i] / pi[l] + dpi);
  }
  return true;
}

}  // namespace detail
}  // namespace tpgmm
