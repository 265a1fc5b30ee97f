#include "tpgmm/reproduce.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>

#include "tpgmm/error.hpp"
#include "reproduce_detail.hpp"

namespace tpgmm {

void ReproduceOptions::validate() const {
  if (smooth < 1) {
    throw InvalidInput("option smooth (moving-average window) must be at least 1 (got " +
                       std::to_string(smooth) + ")");
  }
}

std::vector<Gaussian> product_of_gaussians(const Model& model, const std::vector<Frame>& frames) {
  const Eigen::Index K = model.components(), P = model.frames(), D = model.dim(), var = D + 1;
  if (static_cast<Eigen::Index>(frames.size()) != P) {
    throw InvalidInput("product of Gaussians: " + std::to_string(frames.size()) +
                       " frames given, the model has " + std::to_string(P));
  }
  // blockdiag(1, A_j) and [0; b_j]: time is never transformed.
  std::vector<Eigen::MatrixXd> Ab(static_cast<std::size_t>(P), Eigen::MatrixXd::Zero(var, var));
  std::vector<Eigen::VectorXd> bb(static_cast<std::size_t>(P), Eigen::VectorXd::Zero(var));
  for (Eigen::Index j = 0; j < P; ++j) {
    const auto& f = frames[static_cast<std::size_t>(j)];
    if (f.A.rows() != D || f.A.cols() != D || f.b.size() != D) {
      throw InvalidInput("product of Gaussians: frame " + std::to_string(j + 1) + " has A " +
                         shape_text(f.A.rows(), f.A.cols()) + ", expected " + shape_text(D, D));
    }
    Ab[static_cast<std::size_t>(j)](0, 0) = 1.0;
    Ab[static_cast<std::size_t>(j)].bottomRightCorner(D, D) = f.A;
    bb[static_cast<std::size_t>(j)].tail(D) = f.b;
  }
  std::vector<Gaussian> out(static_cast<std::size_t>(K));
  // Workspaces allocated once per call and reused for every component and frame.
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(var, var);
  Eigen::MatrixXd precision(var, var), sigma_g(var, var), tmp(var, var), inv(var, var);
  Eigen::VectorXd eta(var), mu_g(var);
  Eigen::LLT<Eigen::MatrixXd> llt(var);
  for (Eigen::Index i = 0; i < K; ++i) {
    precision.setZero();
    eta.setZero();
    for (Eigen::Index j = 0; j < P; ++j) {
      const auto& A = Ab[static_cast<std::size_t>(j)];
      // eq. 1: the component seen in the global frame through frame j.
      tmp.noalias() = A * model.sigma(j, i);
      sigma_g.noalias() = tmp * A.transpose();
      mu_g.noalias() = A * model.mu(j, i);
      mu_g += bb[static_cast<std::size_t>(j)];
      llt.compute(sigma_g);
      if (llt.info() != Eigen::Success) {
        throw NumericalError("product of Gaussians: component " + std::to_string(i + 1) +
                             " in frame " + std::to_string(j + 1) + " is not positive definite");
      }
      inv = I;
      llt.solveInPlace(inv);
      precision += inv;
      eta.noalias() += inv * mu_g;
    }
    // eq. 2: Sigma = (sum_j Sigma_j^{-1})^{-1}, mu = Sigma sum_j Sigma_j^{-1} mu_j.
    tmp = 0.5 * (precision + precision.transpose());
    llt.compute(tmp);
    if (llt.info() != Eigen::Success) {
      throw NumericalError("product of Gaussians: precision of component " +
                           std::to_string(i + 1) + " is not positive definite");
    }
    Gaussian& g = out[static_cast<std::size_t>(i)];
    inv = I;
    llt.solveInPlace(inv);
    g.sigma = 0.5 * (inv + inv.transpose());
    g.mu = g.sigma * eta;
  }
  return out;
}

Reproducer::Reproducer(const Model& model) : model_(&model) {}

Reproducer::Reproducer(const Eigen::VectorXd& priors, const std::vector<Gaussian>& components) {
  set_components(priors, components);
}

void Reproducer::set_frames(const std::vector<Frame>& frames) {
  if (model_ == nullptr) throw InvalidInput("Reproducer: constructed without a model");
  set_components(model_->priors(), product_of_gaussians(*model_, frames));
}

void Reproducer::set_components(const Eigen::VectorXd& priors,
                                const std::vector<Gaussian>& components) {
  K_ = static_cast<Eigen::Index>(components.size());
  if (K_ == 0 || priors.size() != K_) {
    throw InvalidInput("GMR: " + std::to_string(priors.size()) + " priors for " +
                       std::to_string(K_) + " components");
  }
  D_ = components.front().mu.size() - 1;
  log_norm_.resize(K_);
  mu_t_.resize(K_);
  inv_var_t_.resize(K_);
  mu_y_.resize(D_, K_);
  gain_.resize(D_, K_);
  cond_cov_.assign(static_cast<std::size_t>(K_), Eigen::MatrixXd(D_, D_));
  h_.resize(K_);
  dt_.resize(K_);
  m_.resize(D_, K_);
  dm_.resize(D_);
  for (Eigen::Index i = 0; i < K_; ++i) {
    const Gaussian& g = components[static_cast<std::size_t>(i)];
    const double var_t = g.sigma(0, 0);
    if (!(var_t > 0.0)) throw NumericalError("GMR: component " + std::to_string(i + 1) +
                                             " has no variance in time");
    mu_t_[i] = g.mu[0];
    inv_var_t_[i] = 1.0 / var_t;
    log_norm_[i] = std::log(priors[i]) - 0.5 * std::log(2.0 * std::numbers::pi * var_t);
    mu_y_.col(i) = g.mu.tail(D_);
    const Eigen::VectorXd s_yt = g.sigma.col(0).tail(D_);
    gain_.col(i) = s_yt / var_t;
    // Conditional covariance Sigma_yy - Sigma_yt Sigma_tt^{-1} Sigma_ty.
    cond_cov_[static_cast<std::size_t>(i)] =
        g.sigma.bottomRightCorner(D_, D_) - s_yt * s_yt.transpose() / var_t;
  }
}

void Reproducer::at(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::MatrixXd* sigma) const {
  if (K_ == 0) throw InvalidInput("Reproducer: no frames set");
  // Responsibilities of the components for t, normalised in the log domain.
  dt_.array() = t - mu_t_.array();
  h_.array() = log_norm_.array() - 0.5 * dt_.array().square() * inv_var_t_.array();
  const double mx = h_.maxCoeff();
  h_.array() = (h_.array() - mx).exp();
  h_ /= h_.sum();
  // Conditional means m_i = mu_y + Sigma_yt / Sigma_tt (t - mu_t).
  m_.noalias() = mu_y_ + gain_ * dt_.asDiagonal();
  mean.noalias() = m_ * h_;
  if (sigma != nullptr) {
    // Mixture covariance: sum_i h_i (cond_i + (m_i - mean)(m_i - mean)^T), the spread term
    // written about the mean for accuracy.
    sigma->setZero(D_, D_);
    for (Eigen::Index i = 0; i < K_; ++i) {
      dm_.noalias() = m_.col(i) - mean;
      sigma->noalias() += h_[i] * cond_cov_[static_cast<std::size_t>(i)];
      sigma->noalias() += h_[i] * dm_ * dm_.transpose();
    }
  }
}

void gmr(const Eigen::VectorXd& priors, const std::vector<Gaussian>& components, double t,
         Eigen::Ref<Eigen::VectorXd> mean, Eigen::MatrixXd* sigma) {
  Reproducer(priors, components).at(t, mean, sigma);
}

Eigen::MatrixXd moving_average(const Eigen::Ref<const Eigen::MatrixXd>& y, int window) {
  if (window < 1) throw InvalidInput("moving average: window must be at least 1");
  if (window == 1) return y;
  Eigen::MatrixXd out(y.rows(), y.cols());
  Eigen::RowVectorXd running = Eigen::RowVectorXd::Zero(y.cols());
  for (Eigen::Index k = 0; k < y.rows(); ++k) {
    running += y.row(k);
    if (k >= window) running -= y.row(k - window);
    const Eigen::Index n = std::min<Eigen::Index>(k + 1, window);
    out.row(k) = running / static_cast<double>(n);
  }
  return out;
}

namespace detail {

void gmr_mean_constant_frames(const Model& model, const std::vector<Frame>& frames,
                              const Eigen::Ref<const Eigen::VectorXd>& t, Eigen::MatrixXd& mean) {
  const auto products = product_of_gaussians(model, frames);
  const Eigen::Index T = t.size(), D = model.dim();
  const Eigen::Index K = model.components();
  Eigen::MatrixXd logw(T, K);
  for (Eigen::Index i = 0; i < K; ++i) {
    const Gaussian& g = products[static_cast<std::size_t>(i)];
    const double var_t = g.sigma(0, 0);
    logw.col(i).array() = std::log(model.priors()[i]) -
                          0.5 * std::log(2.0 * std::numbers::pi * var_t) -
                          0.5 * (t.array() - g.mu[0]).square() / var_t;
  }
  const Eigen::VectorXd mx = logw.rowwise().maxCoeff();
  logw = (logw.colwise() - mx).array().exp();
  const Eigen::VectorXd total = logw.rowwise().sum();
  mean.setZero(T, D);
  for (Eigen::Index i = 0; i < K; ++i) {
    const Gaussian& g = products[static_cast<std::size_t>(i)];
    const Eigen::ArrayXd h = logw.col(i).array() / total.array();
    const Eigen::ArrayXd dt = t.array() - g.mu[0];
    for (Eigen::Index d = 0; d < D; ++d) {
      // h_i(t) (mu_y + Sigma_yt / Sigma_tt (t - mu_t)), per output dimension.
      mean.col(d).array() += h * (g.mu[1 + d] + g.sigma(1 + d, 0) / g.sigma(0, 0) * dt);
    }
  }
}

}  // namespace detail

Trajectory reproduce(const Model& model, const TaskParameters& frames,
                     const Eigen::Ref<const Eigen::VectorXd>& t, const ReproduceOptions& options) {
  options.validate();
  const Eigen::Index T = t.size(), D = model.dim();
  validate_task_parameters(frames, D, model.frames(), T, "reproduction");
  if (!t.allFinite()) throw InvalidInput("reproduction: a time sample is not finite");
  Trajectory out;
  out.t = t;
  if (options.covariance) out.sigma.assign(static_cast<std::size_t>(T), Eigen::MatrixXd(D, D));
  bool all_constant = true;
  for (const auto& f : frames) all_constant = all_constant && f.is_constant();

  std::vector<Frame> at(frames.size());
  if (all_constant && !options.covariance) {
    // Mean only, constant frames: the GMR of all T samples at once, in vectorised passes over
    // time (the hot path of evaluation and of the model-addition objective).
    for (std::size_t j = 0; j < frames.size(); ++j) at[j] = frames[j].at(0);
    Eigen::MatrixXd mean;
    detail::gmr_mean_constant_frames(model, at, t, mean);
    out.mean = moving_average(mean, options.smooth);
    return out;
  }
  Eigen::MatrixXd mean_cols(D, T);  // one sample per column while filling
  Reproducer r(model);
  for (Eigen::Index k = 0; k < T; ++k) {
    if (k == 0 || !all_constant) {
      for (std::size_t j = 0; j < frames.size(); ++j) at[j] = frames[j].at(k);
      r.set_frames(at);
    }
    r.at(t[k], mean_cols.col(k),
         options.covariance ? &out.sigma[static_cast<std::size_t>(k)] : nullptr);
  }
  out.mean = moving_average(mean_cols.transpose(), options.smooth);
  return out;
}

}  // namespace tpgmm
