#include "tpgmm/reproduce.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>

#include "reproduce_detail.hpp"
#include "tpgmm/error.hpp"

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
  for (Eigen::Index j = 0; j < P; ++j) {
    const auto& f = frames[static_cast<std::size_t>(j)];
    if (f.A.rows() != D || f.A.cols() != D || f.b.size() != D) {
      throw InvalidInput("product of Gaussians: frame " + std::to_string(j + 1) + " has A " +
                         shape_text(f.A.rows(), f.A.cols()) + ", expected " + shape_text(D, D));
    }
  }
  std::vector<Eigen::MatrixXd> Ab;
  std::vector<Eigen::VectorXd> bb;
  detail::lift_frames(frames, Ab, bb);
  detail::ProductWorkspace ws(var);
  std::vector<Gaussian> out(static_cast<std::size_t>(K));
  for (Eigen::Index i = 0; i < K; ++i) {
    Gaussian& g = out[static_cast<std::size_t>(i)];
    ws.compute(model, i, Ab, bb, g.mu, g.sigma);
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
    if (!(g.sigma(0, 0) > 0.0))
      throw NumericalError("GMR: component " + std::to_string(i + 1) + " has no variance in time");
    detail::condition_on_time(g.mu, g.sigma, priors[i], i, log_norm_, mu_t_, inv_var_t_, mu_y_,
                              gain_, cond_cov_[static_cast<std::size_t>(i)]);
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

void lift_frames(const std::vector<Frame>& frames, std::vector<Eigen::MatrixXd>& Ab,
                 std::vector<Eigen::VectorXd>& bb) {
  Ab.clear();
  bb.clear();
  for (const auto& f : frames) {
    const Eigen::Index D = f.A.rows();
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(D + 1, D + 1);
    A(0, 0) = 1.0;
    A.bottomRightCorner(D, D) = f.A;
    Eigen::VectorXd b = Eigen::VectorXd::Zero(D + 1);
    b.tail(D) = f.b;
    Ab.push_back(std::move(A));
    bb.push_back(std::move(b));
  }
}

ProductWorkspace::ProductWorkspace(Eigen::Index var)
    : I_(Eigen::MatrixXd::Identity(var, var)),
      tmp_(var, var),
      sigma_g_(var, var),
      precision_(var, var),
      inv_(var, var),
      mu_g_(var),
      eta_(var),
      llt_(var) {}

void ProductWorkspace::compute(const Model& model, Eigen::Index i,
                               const std::vector<Eigen::MatrixXd>& Ab,
                               const std::vector<Eigen::VectorXd>& bb, Eigen::VectorXd& mu,
                               Eigen::MatrixXd& sigma) {
  precision_.setZero();
  eta_.setZero();
  for (std::size_t j = 0; j < Ab.size(); ++j) {
    const auto& A = Ab[j];
    // eq. 1: the component seen in the global frame through frame j.
    tmp_.noalias() = A * model.sigma(static_cast<Eigen::Index>(j), i);
    sigma_g_.noalias() = tmp_ * A.transpose();
    mu_g_.noalias() = A * model.mu(static_cast<Eigen::Index>(j), i);
    mu_g_ += bb[j];
    llt_.compute(sigma_g_);
    if (llt_.info() != Eigen::Success) {
      throw NumericalError("product of Gaussians: component " + std::to_string(i + 1) +
                           " in frame " + std::to_string(j + 1) + " is not positive definite");
    }
    inv_ = I_;
    llt_.solveInPlace(inv_);
    precision_ += inv_;
    eta_.noalias() += inv_ * mu_g_;
  }
  // eq. 2: Sigma = (sum_j Sigma_j^{-1})^{-1}, mu = Sigma sum_j Sigma_j^{-1} mu_j.
  tmp_ = 0.5 * (precision_ + precision_.transpose());
  llt_.compute(tmp_);
  if (llt_.info() != Eigen::Success) {
    throw NumericalError("product of Gaussians: precision of component " + std::to_string(i + 1) +
                         " is not positive definite");
  }
  inv_ = I_;
  llt_.solveInPlace(inv_);
  sigma = 0.5 * (inv_ + inv_.transpose());
  mu.noalias() = sigma * eta_;
}

ConstantFramesMean::ConstantFramesMean(const std::vector<Frame>& frames,
                                       const Eigen::Ref<const Eigen::VectorXd>& t, Eigen::Index K)
    : K_(K),
      D_(frames.front().A.rows()),
      var_(D_ + 1),
      T_(t.size()),
      t_(t),
      product_(var_),
      sigma_p_(var_, var_),
      mu_p_(var_),
      log_norm_(K),
      mu_t_(K),
      inv_var_t_(K),
      mu_y_(D_, K),
      gain_(D_, K),
      w_(T_, K),
      mx_(T_),
      total_(T_),
      dt_(T_),
      mean_(T_, D_),
      cond_cov_(static_cast<std::size_t>(K), Eigen::MatrixXd(D_, D_)),
      dm_(T_, D_),
      upper_(T_, D_ * (D_ + 1) / 2) {
  lift_frames(frames, Ab_, bb_);
}

const Eigen::MatrixXd& ConstantFramesMean::operator()(const Model& model) {
  for (Eigen::Index i = 0; i < K_; ++i) {
    product_.compute(model, i, Ab_, bb_, mu_p_, sigma_p_);
    // GMR on time: the component's weight as a function of t and its conditional mean.
    condition_on_time(mu_p_, sigma_p_, model.priors()[i], i, log_norm_, mu_t_, inv_var_t_, mu_y_,
                      gain_, cond_cov_[static_cast<std::size_t>(i)]);
  }
  for (Eigen::Index i = 0; i < K_; ++i) {
    w_.col(i).array() = log_norm_[i] - 0.5 * inv_var_t_[i] * (t_.array() - mu_t_[i]).square();
  }
  mx_ = w_.col(0);
  for (Eigen::Index i = 1; i < K_; ++i) mx_ = mx_.cwiseMax(w_.col(i));
  total_.setZero();
  for (Eigen::Index i = 0; i < K_; ++i) {
    w_.col(i).array() = (w_.col(i) - mx_).array().exp();
    total_ += w_.col(i);
  }
  mean_.setZero();
  for (Eigen::Index i = 0; i < K_; ++i) {
    w_.col(i).array() /= total_.array();
    dt_.array() = t_.array() - mu_t_[i];
    for (Eigen::Index d = 0; d < D_; ++d) {
      // h_i(t) (mu_y + Sigma_yt / Sigma_tt (t - mu_t)), per output dimension.
      mean_.col(d).array() += w_.col(i).array() * (mu_y_(d, i) + gain_(d, i) * dt_.array());
    }
  }
  return mean_;
}

void ConstantFramesMean::covariance(std::vector<Eigen::MatrixXd>& sigma) {
  upper_.setZero();
  for (Eigen::Index i = 0; i < K_; ++i) {
    dt_.array() = t_.array() - mu_t_[i];
    for (Eigen::Index d = 0; d < D_; ++d) {
      dm_.col(d).array() = mu_y_(d, i) + gain_(d, i) * dt_.array() - mean_.col(d).array();
    }
    const auto h = w_.col(i).array();  // responsibilities, normalised by operator()
    const auto& C = cond_cov_[static_cast<std::size_t>(i)];
    Eigen::Index q = 0;
    for (Eigen::Index a = 0; a < D_; ++a) {
      for (Eigen::Index b = a; b < D_; ++b, ++q) {
        upper_.col(q).array() += h * (C(a, b) + dm_.col(a).array() * dm_.col(b).array());
      }
    }
  }
  sigma.resize(static_cast<std::size_t>(T_));
  for (Eigen::Index k = 0; k < T_; ++k) {
    Eigen::MatrixXd& s = sigma[static_cast<std::size_t>(k)];
    s.resize(D_, D_);
    Eigen::Index q = 0;
    for (Eigen::Index a = 0; a < D_; ++a) {
      for (Eigen::Index b = a; b < D_; ++b, ++q) s(a, b) = s(b, a) = upper_(k, q);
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
  if (all_constant) {
    // Constant frames: products once, then GMR of all T samples at once in vectorised passes over
    // time (the hot path of evaluation and of the model-addition objective).
    for (std::size_t j = 0; j < frames.size(); ++j) at[j] = frames[j].at(0);
    detail::ConstantFramesMean gmr(at, t, model.components());
    out.mean = moving_average(gmr(model), options.smooth);
    if (options.covariance) gmr.covariance(out.sigma);
    return out;
  }
  // Some frame moves: the products at every sample.
  Eigen::MatrixXd mean_cols(D, T);  // one sample per column while filling
  Reproducer r(model);
  for (Eigen::Index k = 0; k < T; ++k) {
    for (std::size_t j = 0; j < frames.size(); ++j) at[j] = frames[j].at(k);
    r.set_frames(at);
    r.at(t[k], mean_cols.col(k),
         options.covariance ? &out.sigma[static_cast<std::size_t>(k)] : nullptr);
  }
  out.mean = moving_average(mean_cols.transpose(), options.smooth);
  return out;
}

}  // namespace tpgmm
