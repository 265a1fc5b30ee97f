// Eq. 13 of model addition (§4.2) and its exact gradient with respect to the mixing matrix.

#include "eq13.hpp"

#include "tpgmm/error.hpp"
#include "tpgmm/incremental.hpp"

namespace tpgmm {

double eq13_objective(const Model& model, const std::vector<Demonstration>& targets) {
  for (const auto& d : targets) validate_demonstration(d, model.dim(), model.frames());
  return detail::Eq13Targets(targets, model.components())(model);
}

double eq13_objective(const Model& model, const ValidatedDemonstrations& targets) {
  check_dimensions(targets, model.dim(), model.frames());
  return detail::Eq13Targets(targets, model.components())(model);
}

namespace detail {

Eq13Gradient::Eq13Gradient(const Simplifier& simplifier, const std::vector<Demonstration>& targets)
    : s_(simplifier), K_(simplifier.cols()), K12_(simplifier.rows()), targets_(targets, K_, true) {}

void Eq13Gradient::backward(const ConstantFramesMean& g, const Eigen::MatrixXd& dmean,
                            const Model& model) const {
  const Eigen::Index P = model.frames(), D = model.dim(), var = D + 1, T = dmean.rows();
  const Eigen::MatrixXd& h = g.responsibilities();
  const Eigen::ArrayXd t = g.times().array();
  // Backward through GMR: mean = sum_l h_l (mu_y,l + gain_l (t - mu_t,l)).
  Eigen::MatrixXd dh(T, K_);
  for (Eigen::Index l = 0; l < K_; ++l) {
    dh.col(l) = dmean * g.mu_y().col(l);
    dh.col(l).array() += (dmean * g.gain().col(l)).array() * (t - g.mu_t()[l]);
  }
  const Eigen::VectorXd sh = (h.array() * dh.array()).rowwise().sum();
  for (Eigen::Index l = 0; l < K_; ++l) {
    const Eigen::MatrixXd& Sp = g.product_sigma(l);
    const ProductParts& parts = g.parts(l);
    const double sig = Sp(0, 0);
    const Eigen::VectorXd gl = g.gain().col(l);
    const Eigen::ArrayXd dt = t - g.mu_t()[l];
    const Eigen::ArrayXd hl = h.col(l).array();
    const Eigen::ArrayXd dlogw = hl * (dh.col(l).array() - sh.array());  // softmax
    const Eigen::VectorXd dmuy = dmean.transpose() * hl.matrix();
    const Eigen::VectorXd dg = dmean.transpose() * (hl * dt).matrix();
    double dmut = -(dmean * gl).dot(hl.matrix());
    double dsig_l = (dlogw * (-0.5 / sig + 0.5 * dt.square() / (sig * sig))).sum();
    dmut += (dlogw * dt / sig).sum();
    dpn_[l] += dlogw.sum() / model.priors()[l];
    dsig_l -= gl.dot(dg) / sig;
    // Backward through condition_on_time: sigma_tt = Sp(0, 0), gain = Sp(1:, 0) / sigma_tt.
    Eigen::MatrixXd dSp = Eigen::MatrixXd::Zero(var, var);
    dSp(0, 0) = dsig_l;
    dSp.col(0).tail(D) = dg / sig;
    Eigen::VectorXd dmup(var);
    dmup[0] = dmut;
    dmup.tail(D) = dmuy;
    // Backward through eq. 2: mu_p = Sigma_p eta, Sigma_p = Lambda^{-1}, Lambda = sum_j P_j,
    // eta = sum_j P_j m_j, and eq. 1: P_j = (A_j Sigma_j A_j^T)^{-1}, m_j = A_j mu_j + b_j.
    dSp += dmup * parts.eta.transpose();
    const Eigen::VectorXd deta = Sp.transpose() * dmup;
    const Eigen::MatrixXd dLam = -Sp.transpose() * dSp * Sp.transpose();
    for (Eigen::Index j = 0; j < P; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      const Eigen::MatrixXd& Pm = parts.precision[jj];
      const Eigen::MatrixXd dP = dLam + deta * parts.mean[jj].transpose();
      const Eigen::VectorXd dm = Pm.transpose() * deta;
      const Eigen::MatrixXd dS = -Pm.transpose() * dP * Pm.transpose();
      const auto& A = g.lifted_A()[jj];
      dsig_[static_cast<std::size_t>(j * K_ + l)] += A.transpose() * dS * A;
      dmu_[static_cast<std::size_t>(j * K_ + l)] += A.transpose() * dm;
    }
  }
}

bool Eq13Gradient::operator()(const double* w, Model& model, double& f, double* grad) const {
  if (!s_.simplify(w, model)) return false;
  const Eigen::Index P = model.frames(), var = model.dim() + 1;
  if (grad != nullptr) {
    dmu_.assign(static_cast<std::size_t>(P * K_), Eigen::VectorXd::Zero(var));
    dsig_.assign(static_cast<std::size_t>(P * K_), Eigen::MatrixXd::Zero(var, var));
    dpn_.setZero(K_);
  }
  f = 0.0;
  for (const auto& tg : targets_.targets()) {
    try {
      const Eigen::MatrixXd r = Eq13Targets::residual(tg, model);
      const double T = Eq13Targets::samples(tg);
      f += r.squaredNorm() / T;
      if (grad == nullptr) continue;
      if (tg.constant) {
        backward(*tg.constant, 2.0 / T * r, model);
      } else {
        tg.varying->backward(model, 2.0 / T * r, dmu_, dsig_, dpn_);
      }
    } catch (const NumericalError&) {
      return false;  // a product's covariance is not positive definite
    }
  }
  if (grad == nullptr) return true;

  // Backward through the simplification (eq. 7-9) to w.
  const Eigen::Map<const Eigen::MatrixXd> W(w, K12_, K_);
  Eigen::Map<Eigen::MatrixXd> G(grad, K12_, K_);
  const std::vector<Eigen::VectorXd>& dmu = dmu_;
  const std::vector<Eigen::MatrixXd>& dsig = dsig_;
  const Eigen::VectorXd& dpn = dpn_;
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
