#include "tpgmm/reproduce.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <numbers>

#include "reproduce_detail.hpp"
#include "tpgmm/error.hpp"
#include "vector_exp.hpp"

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
    mu_t_[i] = g.mu[0];
    mu_y_.col(i) = g.mu.tail(D_);
    detail::gmr::condition_on_time(g.sigma, priors[i], i, log_norm_, inv_var_t_, gain_,
                                   cond_cov_[static_cast<std::size_t>(i)]);
  }
}

void Reproducer::at(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::MatrixXd* sigma) const {
  if (K_ == 0) throw InvalidInput("Reproducer: no frames set");
  // Responsibilities of the components for t, normalised in the log domain.
  dt_.array() = t - mu_t_.array();
  h_.array() = detail::gmr::log_weight(log_norm_.array(), inv_var_t_.array(), dt_.array());
  detail::gmr::normalise_log_weights(h_);
  m_.noalias() = detail::gmr::conditional_mean(mu_y_, gain_, dt_.asDiagonal());
  detail::gmr::mixture_moments(
      h_, m_,
      [&](Eigen::Index i) -> const Eigen::MatrixXd& {
        return cond_cov_[static_cast<std::size_t>(i)];
      },
      mean, sigma, dm_);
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

namespace {

// Eq. 1 for frame (A, b) lifted, at the fixed size n = 1 + D (the online re-plan's path for
// D = 2, ConstantFramesMean::update): the component seen in the global frame as its precision
// and mean, by the formulas of ProductWorkspace::compute in Eigen's fixed-size kernels (the
// dynamic-size 3 × 3 products, Cholesky factor and triangular solves were ~12 % of a re-plan,
// perf); equal to them within rounding. False if A sigma A^T is not positive definite.
template <int n>
bool transform_fixed(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                     const Eigen::MatrixXd& sigma, const Eigen::VectorXd& mu,
                     Eigen::MatrixXd& precision, Eigen::VectorXd& mean) {
  using Mat = Eigen::Matrix<double, n, n>;
  using Vec = Eigen::Matrix<double, n, 1>;
  const Mat Af = A;
  const Mat S = Af * Mat(sigma) * Af.transpose();
  const Eigen::LLT<Mat> llt(S);
  if (llt.info() != Eigen::Success) return false;
  precision = llt.solve(Mat::Identity());
  mean = Af * Vec(mu) + Vec(b);
  return true;
}

// Eq. 2's inversion at the fixed size n: sigma = (precision)^-1 (symmetrised first and after),
// mu = sigma eta. False if the precision is not positive definite.
template <int n>
bool product_fixed(const Eigen::MatrixXd& precision, const Eigen::VectorXd& eta,
                   Eigen::VectorXd& mu, Eigen::MatrixXd& sigma) {
  using Mat = Eigen::Matrix<double, n, n>;
  const Mat Pm = 0.5 * (precision + precision.transpose());
  const Eigen::LLT<Mat> llt(Pm);
  if (llt.info() != Eigen::Success) return false;
  const Mat inv = llt.solve(Mat::Identity());
  const Mat S = 0.5 * (inv + inv.transpose());
  sigma = S;
  mu = S * Eigen::Matrix<double, n, 1>(eta);
  return true;
}

}  // namespace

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
                               Eigen::MatrixXd& sigma, ProductParts* parts,
                               const std::vector<char>* reuse) {
  if (parts != nullptr && parts->precision.size() != Ab.size()) {
    parts->precision.assign(Ab.size(), I_);
    parts->mean.assign(Ab.size(), mu_g_);
  }
  const auto not_positive = [i](std::size_t j) {
    return NumericalError("product of Gaussians: component " + std::to_string(i + 1) +
                          " in frame " + std::to_string(j + 1) + " is not positive definite");
  };
  const auto product_not_positive = [i] {
    return NumericalError("product of Gaussians: precision of component " + std::to_string(i + 1) +
                          " is not positive definite");
  };
  // The online path (reuse given) for D = 2 at fixed sizes.
  const bool fixed3 = parts != nullptr && reuse != nullptr && I_.rows() == 3;
  precision_.setZero();
  eta_.setZero();
  for (std::size_t j = 0; j < Ab.size(); ++j) {
    const bool kept = parts != nullptr && reuse != nullptr && (*reuse)[j] != 0;
    if (kept || fixed3) {
      // Frame j as at the last call (its transformed precision and mean are the parts kept), or
      // transformed again at fixed size into the parts.
      const auto jj = static_cast<Eigen::Index>(j);
      if (!kept && !transform_fixed<3>(Ab[j], bb[j], model.sigma(jj, i), model.mu(jj, i),
                                       parts->precision[j], parts->mean[j])) {
        throw not_positive(j);
      }
      precision_ += parts->precision[j];
      eta_.noalias() += parts->precision[j] * parts->mean[j];
      continue;
    }
    const auto& A = Ab[j];
    // eq. 1: the component seen in the global frame through frame j.
    tmp_.noalias() = A * model.sigma(static_cast<Eigen::Index>(j), i);
    sigma_g_.noalias() = tmp_ * A.transpose();
    mu_g_.noalias() = A * model.mu(static_cast<Eigen::Index>(j), i);
    mu_g_ += bb[j];
    llt_.compute(sigma_g_);
    if (llt_.info() != Eigen::Success) throw not_positive(j);
    inv_ = I_;
    llt_.solveInPlace(inv_);
    precision_ += inv_;
    eta_.noalias() += inv_ * mu_g_;
    if (parts != nullptr) {
      parts->precision[j] = inv_;
      parts->mean[j] = mu_g_;
    }
  }
  if (parts != nullptr) parts->eta = eta_;
  // eq. 2: Sigma = (sum_j Sigma_j^{-1})^{-1}, mu = Sigma sum_j Sigma_j^{-1} mu_j.
  if (fixed3) {
    if (!product_fixed<3>(precision_, eta_, mu, sigma)) throw product_not_positive();
    return;
  }
  tmp_ = 0.5 * (precision_ + precision_.transpose());
  llt_.compute(tmp_);
  if (llt_.info() != Eigen::Success) throw product_not_positive();
  inv_ = I_;
  llt_.solveInPlace(inv_);
  sigma = 0.5 * (inv_ + inv_.transpose());
  mu.noalias() = sigma * eta_;
}

ConstantFramesMean::ConstantFramesMean(const std::vector<Frame>& frames,
                                       const Eigen::Ref<const Eigen::VectorXd>& t, Eigen::Index K,
                                       bool keep_parts)
    : K_(K),
      D_(frames.front().A.rows()),
      var_(D_ + 1),
      T_(t.size()),
      keep_parts_(keep_parts),
      mu_k_(keep_parts ? idx(K) : 0, Eigen::VectorXd(var_)),
      sigma_k_(keep_parts ? idx(K) : 0, Eigen::MatrixXd(var_, var_)),
      parts_(keep_parts ? idx(K) : 0),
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
  condition(model, nullptr);
  mixture(0);
  return mean_;
}

const Eigen::MatrixXd& ConstantFramesMean::update(const Model& model,
                                                  const std::vector<Frame>& frames,
                                                  Eigen::Index from) {
  // The lifted frames in place (no allocation), noting which are unchanged.
  reuse_.resize(frames.size());
  for (std::size_t j = 0; j < frames.size(); ++j) {
    auto A = Ab_[j].bottomRightCorner(D_, D_);
    auto b = bb_[j].tail(D_);
    reuse_[j] = parts_valid_ && A == frames[j].A && b == frames[j].b ? 1 : 0;
    if (reuse_[j] == 0) {
      A = frames[j].A;
      b = frames[j].b;
    }
  }
  parts_valid_ = false;  // until every product is made again (a NumericalError leaves them stale)
  condition(model, &reuse_);
  mixture(from);
  return mean_;
}

void ConstantFramesMean::condition(const Model& model, const std::vector<char>* reuse) {
  for (Eigen::Index i = 0; i < K_; ++i) {
    Eigen::VectorXd& mu = keep_parts_ ? mu_k_[idx(i)] : mu_p_;
    Eigen::MatrixXd& sigma = keep_parts_ ? sigma_k_[idx(i)] : sigma_p_;
    product_.compute(model, i, Ab_, bb_, mu, sigma, keep_parts_ ? &parts_[idx(i)] : nullptr, reuse);
    // GMR on time: the component's weight as a function of t and its conditional mean.
    mu_t_[i] = mu[0];
    mu_y_.col(i) = mu.tail(D_);
    gmr::condition_on_time(sigma, model.priors()[i], i, log_norm_, inv_var_t_, gain_,
                           cond_cov_[idx(i)]);
  }
  parts_valid_ = keep_parts_;
}

void ConstantFramesMean::mixture(Eigen::Index from) {
  // Every pass is elementwise over the samples from..T-1, so the values there do not depend on
  // `from`.
  const Eigen::Index n = T_ - from;
  const auto t = t_.segment(from, n).array();
  for (Eigen::Index i = 0; i < K_; ++i) {
    w_.col(i).segment(from, n).array() = gmr::log_weight(log_norm_[i], inv_var_t_[i], t - mu_t_[i]);
  }
  auto mx = mx_.segment(from, n);
  auto total = total_.segment(from, n);
  mx = w_.col(0).segment(from, n);
  for (Eigen::Index i = 1; i < K_; ++i) mx = mx.cwiseMax(w_.col(i).segment(from, n));
  total.setZero();
  for (Eigen::Index i = 0; i < K_; ++i) {
    exp_shifted(w_.col(i).data() + from, mx_.data() + from, n);
    total += w_.col(i).segment(from, n);
  }
  mean_.middleRows(from, n).setZero();
  for (Eigen::Index i = 0; i < K_; ++i) {
    auto h = w_.col(i).segment(from, n).array();
    h /= total.array();
    auto dt = dt_.segment(from, n).array();
    dt = t - mu_t_[i];
    for (Eigen::Index d = 0; d < D_; ++d) {
      // h_i(t) m_i(t), per output dimension.
      mean_.col(d).segment(from, n).array() +=
          h * gmr::conditional_mean(mu_y_(d, i), gain_(d, i), dt);
    }
  }
}

void ConstantFramesMean::covariance(Covariances& sigma) {
  sigma.resize(static_cast<std::size_t>(T_), D_);
  covariance(sigma, 0);
}

void ConstantFramesMean::covariance(Covariances& sigma, Eigen::Index from) {
  if (sigma.size() != static_cast<std::size_t>(T_) || sigma.dim() != D_) {
    sigma.resize(static_cast<std::size_t>(T_), D_);
  }
  const Eigen::Index n = T_ - from;
  upper_.middleRows(from, n).setZero();
  for (Eigen::Index i = 0; i < K_; ++i) {
    auto dt = dt_.segment(from, n).array();
    dt = t_.segment(from, n).array() - mu_t_[i];
    for (Eigen::Index d = 0; d < D_; ++d) {
      dm_.col(d).segment(from, n).array() = gmr::conditional_mean(mu_y_(d, i), gain_(d, i), dt) -
                                            mean_.col(d).segment(from, n).array();
    }
    const auto h = w_.col(i).segment(from, n).array();  // responsibilities, normalised
    const auto& C = cond_cov_[static_cast<std::size_t>(i)];
    Eigen::Index q = 0;
    for (Eigen::Index a = 0; a < D_; ++a) {
      for (Eigen::Index b = a; b < D_; ++b, ++q) {
        upper_.col(q).segment(from, n).array() += gmr::spread_share(
            h, C(a, b), dm_.col(a).segment(from, n).array(), dm_.col(b).segment(from, n).array());
      }
    }
  }
  // Entry (a, b) of every sample's matrix is one pass with stride D^2 through the block (one
  // D × D matrix per sample, column-major), and its mirror (b, a) another.
  double* out = sigma.block().data() + from * D_ * D_;
  const Eigen::InnerStride<> stride(D_ * D_);
  Eigen::Index q = 0;
  for (Eigen::Index a = 0; a < D_; ++a) {
    for (Eigen::Index b = a; b < D_; ++b, ++q) {
      Eigen::Map<Eigen::VectorXd, 0, Eigen::InnerStride<>>(out + a + b * D_, n, stride) =
          upper_.col(q).segment(from, n);
      if (b != a) {
        Eigen::Map<Eigen::VectorXd, 0, Eigen::InnerStride<>>(out + b + a * D_, n, stride) =
            upper_.col(q).segment(from, n);
      }
    }
  }
}

bool constant_in_value(const FrameTrack& track) {
  for (const Frame& f : track.samples) {
    if (!(f == track.samples.front())) return false;
  }
  return true;
}

std::optional<TaskParameters> collapse_constant(const TaskParameters& frames) {
  bool change = false;
  for (const auto& track : frames)
    change = change || (!track.is_constant() && constant_in_value(track));
  if (!change) return std::nullopt;
  TaskParameters out;
  for (const auto& track : frames) {
    out.push_back(constant_in_value(track) ? FrameTrack(track.samples.front()) : track);
  }
  return out;
}

namespace {
// vec Sigma^{-1} is stored row by row: entry (c, d) at c n + d.
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
}  // namespace

VaryingFramesMean::VaryingFramesMean(const TaskParameters& frames,
                                     const Eigen::Ref<const Eigen::VectorXd>& t, Eigen::Index K)
    : K_(K),
      D_(frames.front().samples.front().A.rows()),
      n_(D_ + 1),
      ns_(n_ * (n_ + 1) / 2),
      T_(t.size()),
      P_(static_cast<Eigen::Index>(frames.size())),
      Pm_(0),
      t_(t),
      Lc_(P_ * (n_ + n_ * n_), K),
      lambda_(static_cast<std::size_t>(P_ * K), Eigen::MatrixXd(n_, n_)),
      lam_(T_ * ns_, K),
      L_(T_ * ns_, K),
      idiag_(T_ * n_, K),
      ivt_(T_, K),
      eta_(T_ * n_, K),
      s0_(T_ * n_, K),
      mup_(T_ * n_, K),
      w_(T_, K),
      mean_(T_, D_),
      dh_(T_, K),
      r1_(T_ * n_, K),
      r2_(T_ * n_, K),
      dlam_(T_ * ns_, K),
      dLc_(P_ * (n_ + n_ * n_), K),
      acc_(T_),
      mx_(T_),
      total_(T_),
      dt_(T_),
      llt_(n_),
      I_(Eigen::MatrixXd::Identity(n_, n_)) {
  const Eigen::Index nn = n_ * n_;
  // Slots: the moving frames first (their coefficients per sample in M_, N_), then the frames
  // that are constant in value (their B and u once; their share of every product is the same).
  std::vector<Eigen::Index> order;
  for (Eigen::Index j = 0; j < P_; ++j)
    if (!constant_in_value(frames[static_cast<std::size_t>(j)])) order.push_back(j);
  Pm_ = static_cast<Eigen::Index>(order.size());
  for (Eigen::Index j = 0; j < P_; ++j)
    if (constant_in_value(frames[static_cast<std::size_t>(j)])) order.push_back(j);
  slot_.assign(static_cast<std::size_t>(P_), 0);
  for (Eigen::Index m = 0; m < P_; ++m)
    slot_[static_cast<std::size_t>(order[static_cast<std::size_t>(m)])] = m;
  cl_.resize(n_, n_);
  ce_.resize(n_);
  M_ = Eigen::MatrixXd::Zero(T_ * ns_, Pm_ * nn);
  N_ = Eigen::MatrixXd::Zero(T_ * n_, Pm_ * (n_ + nn));
  Bc_.assign(static_cast<std::size_t>(P_ - Pm_), Eigen::MatrixXd::Zero(n_, n_));
  uc_.assign(static_cast<std::size_t>(P_ - Pm_), Eigen::VectorXd::Zero(n_));
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n_, n_);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(n_);
  B(0, 0) = 1.0;  // time is not transformed
  for (Eigen::Index m = 0; m < P_; ++m) {
    const FrameTrack& track = frames[static_cast<std::size_t>(order[static_cast<std::size_t>(m)])];
    for (Eigen::Index k = 0; k < (m < Pm_ ? T_ : 1); ++k) {
      const Frame& f = track.at(k);
      B.bottomRightCorner(D_, D_) = f.A.partialPivLu().inverse();
      u.tail(D_).noalias() = B.bottomRightCorner(D_, D_) * f.b;
      if (m >= Pm_) {
        Bc_[static_cast<std::size_t>(m - Pm_)] = B;
        uc_[static_cast<std::size_t>(m - Pm_)] = u;
        continue;
      }
      const Eigen::Index j = m;
      // Lambda(a, b) = sum_cd B(c, a) B(d, b) Sigma^{-1}(c, d).
      for (Eigen::Index a = 0; a < n_; ++a)
        for (Eigen::Index b = 0; b <= a; ++b)
          for (Eigen::Index c = 0; c < n_; ++c)
            for (Eigen::Index d = 0; d < n_; ++d)
              M_(q(a, b) * T_ + k, j * nn + c * n_ + d) = B(c, a) * B(d, b);
      // eta(a) = sum_c B(c, a) (Sigma^{-1} mu)(c) + sum_cd B(c, a) u(d) Sigma^{-1}(c, d).
      const Eigen::Index col = j * (n_ + nn);
      for (Eigen::Index a = 0; a < n_; ++a)
        for (Eigen::Index c = 0; c < n_; ++c) {
          N_(a * T_ + k, col + c) = B(c, a);
          for (Eigen::Index d = 0; d < n_; ++d)
            N_(a * T_ + k, col + n_ + c * n_ + d) = B(c, a) * u(d);
        }
    }
  }
}

void VaryingFramesMean::solve(Eigen::Index l, Eigen::MatrixXd& x) {
  // Lambda = L L^T: forward substitution, then backward, every sample at once.
  for (Eigen::Index a = 0; a < n_; ++a) {
    for (Eigen::Index c = 0; c < a; ++c)
      seg(x, l, a, T_) -= seg(L_, l, q(a, c), T_) * seg(x, l, c, T_);
    seg(x, l, a, T_) *= seg(idiag_, l, a, T_);
  }
  for (Eigen::Index a = n_ - 1; a >= 0; --a) {
    for (Eigen::Index c = a + 1; c < n_; ++c)
      seg(x, l, a, T_) -= seg(L_, l, q(c, a), T_) * seg(x, l, c, T_);
    seg(x, l, a, T_) *= seg(idiag_, l, a, T_);
  }
}

const Eigen::MatrixXd& VaryingFramesMean::operator()(const Model& model) {
  const Eigen::Index nn = n_ * n_;
  for (Eigen::Index j = 0; j < P_; ++j) {
    const Eigen::Index m = slot_[static_cast<std::size_t>(j)];
    for (Eigen::Index l = 0; l < K_; ++l) {
      llt_.compute(model.sigma(j, l));
      if (llt_.info() != Eigen::Success) {
        throw NumericalError("product of Gaussians: component " + std::to_string(l + 1) +
                             " in frame " + std::to_string(j + 1) + " is not positive definite");
      }
      Eigen::MatrixXd& lam = lambda_[static_cast<std::size_t>(j * K_ + l)];
      lam = I_;
      llt_.solveInPlace(lam);
      const Eigen::Index col = m * (n_ + nn);
      Lc_.col(l).segment(col, n_).noalias() = lam * model.mu(j, l);
      for (Eigen::Index c = 0; c < n_; ++c)
        for (Eigen::Index d = 0; d < n_; ++d) Lc_(col + n_ + c * n_ + d, l) = lam(c, d);
    }
  }
  // Eq. 2 at every sample, in information form: two products with the frames' coefficients.
  lam_.setZero();
  for (Eigen::Index m = 0; m < Pm_; ++m)
    lam_.noalias() += M_.middleCols(m * nn, nn) * Lc_.middleRows(m * (n_ + nn) + n_, nn);
  eta_.noalias() = N_ * Lc_.topRows(Pm_ * (n_ + nn));
  for (Eigen::Index l = 0; l < K_; ++l) {
    // The constant frames' share, the same at every sample: sum B^T Sigma^{-1} B and
    // sum B^T (Sigma^{-1} mu + Sigma^{-1} u).
    if (Pm_ < P_) {
      Eigen::MatrixXd& C = cl_;
      Eigen::VectorXd& e = ce_;
      C.setZero();
      e.setZero();
      for (Eigen::Index m = Pm_; m < P_; ++m) {
        const auto& B = Bc_[static_cast<std::size_t>(m - Pm_)];
        const Eigen::Index col = m * (n_ + nn);
        const Eigen::Map<const RowMatrix> lam(Lc_.col(l).data() + col + n_, n_, n_);
        C.noalias() += B.transpose() * lam * B;
        e.noalias() += B.transpose() *
                       (Lc_.col(l).segment(col, n_) + lam * uc_[static_cast<std::size_t>(m - Pm_)]);
      }
      for (Eigen::Index a = 0; a < n_; ++a) {
        seg(eta_, l, a, T_) += e[a];
        for (Eigen::Index b = 0; b <= a; ++b) seg(lam_, l, q(a, b), T_) += C(a, b);
      }
    }
    // Cholesky factor of Lambda_kl, entry by entry over all samples.
    for (Eigen::Index a = 0; a < n_; ++a) {
      for (Eigen::Index b = 0; b <= a; ++b) {
        acc_ = seg(lam_, l, q(a, b), T_);
        for (Eigen::Index c = 0; c < b; ++c)
          acc_ -= seg(L_, l, q(a, c), T_) * seg(L_, l, q(b, c), T_);
        if (a == b) {
          if (!(acc_ > 0.0).all()) {
            throw NumericalError("product of Gaussians: precision of component " +
                                 std::to_string(l + 1) + " is not positive definite");
          }
          seg(L_, l, q(a, a), T_) = acc_.sqrt();
          seg(idiag_, l, a, T_) = seg(L_, l, q(a, a), T_).inverse();
        } else {
          seg(L_, l, q(a, b), T_) = acc_ * seg(idiag_, l, b, T_);
        }
      }
    }
    // Sigma_p e_0 and mu_p = Sigma_p eta: what GMR on time needs of the product.
    s0_.col(l).setZero();
    s0_.col(l).head(T_).setOnes();
    solve(l, s0_);
    mup_.col(l) = eta_.col(l);
    solve(l, mup_);
    // GMR's conditioning on time (gmr_kernel.hpp): the log-weight of component l.
    const auto var_t = seg(s0_, l, 0, T_);
    ivt_.col(l).array() = var_t.inverse();
    w_.col(l).array() = gmr::log_weight(gmr::log_normaliser(model.priors()[l], var_t),
                                        ivt_.col(l).array(), t_.array() - seg(mup_, l, 0, T_));
  }
  mx_ = w_.rowwise().maxCoeff().array();
  total_.setZero();
  for (Eigen::Index l = 0; l < K_; ++l) {
    exp_shifted(w_.col(l).data(), mx_.data(), T_);
    total_ += w_.col(l).array();
  }
  mean_.setZero();
  for (Eigen::Index l = 0; l < K_; ++l) {
    w_.col(l).array() /= total_;
    dt_ = t_.array() - seg(mup_, l, 0, T_);
    const auto iv = ivt_.col(l).array();
    for (Eigen::Index d = 0; d < D_; ++d) {
      // h_l m_l(t), the gain Sigma_yt / Sigma_tt.
      mean_.col(d).array() +=
          w_.col(l).array() *
          gmr::conditional_mean(seg(mup_, l, 1 + d, T_), seg(s0_, l, 1 + d, T_) * iv, dt_);
    }
  }
  return mean_;
}

void VaryingFramesMean::covariance(Covariances& sigma) {
  sigma.resize(static_cast<std::size_t>(T_), D_);
  sigma.block().setZero();
  Eigen::MatrixXd dm(T_, D_);
  for (Eigen::Index l = 0; l < K_; ++l) {
    const auto iv = ivt_.col(l).array();
    dt_ = t_.array() - seg(mup_, l, 0, T_);
    for (Eigen::Index d = 0; d < D_; ++d)
      dm.col(d).array() =
          gmr::conditional_mean(seg(mup_, l, 1 + d, T_), seg(s0_, l, 1 + d, T_) * iv, dt_) -
          mean_.col(d).array();
    for (Eigen::Index a = 0; a < D_; ++a) {
      // Column 1 + a of Sigma_p: Lambda^{-1} e_{1+a}.
      r1_.col(l).setZero();
      r1_.col(l).segment((1 + a) * T_, T_).setOnes();
      solve(l, r1_);
      for (Eigen::Index b = 0; b <= a; ++b) {
        // h (Sigma_yy - Sigma_yt Sigma_ty / Sigma_tt + (m_l - m)(m_l - m)^T).
        acc_ = gmr::spread_share(
            w_.col(l).array(),
            gmr::conditional_covariance(seg(r1_, l, 1 + b, T_), seg(s0_, l, 1 + a, T_),
                                        seg(s0_, l, 1 + b, T_) * iv),
            dm.col(a).array(), dm.col(b).array());
        for (Eigen::Index k = 0; k < T_; ++k) sigma[static_cast<std::size_t>(k)](a, b) += acc_[k];
      }
    }
  }
  for (auto s : sigma) s.triangularView<Eigen::StrictlyUpper>() = s.transpose();
}

void VaryingFramesMean::backward(const Model& model, const Eigen::MatrixXd& dmean,
                                 std::vector<Eigen::VectorXd>& dmu,
                                 std::vector<Eigen::MatrixXd>& dsig, Eigen::VectorXd& dprior) {
  const Eigen::Index nn = n_ * n_;
  // Through GMR: mean = sum_l h_l (mu_y,l + g_l dt_l), h the softmax of the log-weights.
  for (Eigen::Index l = 0; l < K_; ++l) {
    dt_ = t_.array() - seg(mup_, l, 0, T_);
    dh_.col(l).setZero();
    for (Eigen::Index d = 0; d < D_; ++d)
      dh_.col(l).array() +=
          dmean.col(d).array() * gmr::conditional_mean(seg(mup_, l, 1 + d, T_),
                                                       seg(s0_, l, 1 + d, T_) * ivt_.col(l).array(),
                                                       dt_);
  }
  mx_ = (w_.array() * dh_.array()).rowwise().sum();  // sum_l h_l dh_l
  for (Eigen::Index l = 0; l < K_; ++l) {
    const auto iv = ivt_.col(l).array();
    const auto h = w_.col(l).array();
    dt_ = t_.array() - seg(mup_, l, 0, T_);
    total_ = h * (dh_.col(l).array() - mx_);  // d f / d log-weight (softmax)
    dprior[l] += total_.sum() / model.priors()[l];
    // r1 = d f / d (Sigma_p e_0) = [d sigma_tt; d g / sigma_tt], r2 = d f / d mu_p.
    seg(r2_, l, 0, T_) = total_ * dt_ * iv;
    seg(r1_, l, 0, T_) = total_ * (-0.5 * iv + 0.5 * dt_.square() * iv.square());
    for (Eigen::Index d = 0; d < D_; ++d) {
      const auto g = seg(s0_, l, 1 + d, T_) * iv;
      acc_ = dmean.col(d).array() * h;  // d f / d mu_y
      seg(r2_, l, 1 + d, T_) = acc_;
      seg(r2_, l, 0, T_) -= acc_ * g;
      acc_ *= dt_;  // d f / d g
      seg(r1_, l, 0, T_) -= g * acc_ * iv;
      seg(r1_, l, 1 + d, T_) = acc_ * iv;
    }
    // Sigma_p = Lambda^{-1}: d Lambda = -(Sigma_p r1) s0^T - (Sigma_p r2) mu_p^T,
    // d eta = Sigma_p r2.
    solve(l, r1_);
    solve(l, r2_);
    for (Eigen::Index a = 0; a < n_; ++a) {
      for (Eigen::Index b = 0; b <= a; ++b) {
        acc_ =
            -(seg(r1_, l, a, T_) * seg(s0_, l, b, T_) + seg(r2_, l, a, T_) * seg(mup_, l, b, T_));
        if (a != b)
          acc_ -=
              seg(r1_, l, b, T_) * seg(s0_, l, a, T_) + seg(r2_, l, b, T_) * seg(mup_, l, a, T_);
        seg(dlam_, l, q(a, b), T_) = acc_;  // the stored (lower) entry carries both halves
      }
    }
  }
  // Through the two products to [Sigma^{-1} mu; vec Sigma^{-1}] of every frame and component.
  dLc_.topRows(Pm_ * (n_ + nn)).noalias() = N_.transpose() * r2_;
  for (Eigen::Index m = 0; m < Pm_; ++m)
    dLc_.middleRows(m * (n_ + nn) + n_, nn).noalias() +=
        M_.middleCols(m * nn, nn).transpose() * dlam_;
  Eigen::MatrixXd dL(n_, n_);
  if (Pm_ < P_) {
    // The constant frames: their share entered every sample, so its derivative is the sum over
    // samples; d Sigma^{-1} = B G B^T + (B d eta) u^T, d (Sigma^{-1} mu) = B d eta, with G the
    // summed derivative of the stored (lower) entries of Lambda.
    for (Eigen::Index l = 0; l < K_; ++l) {
      cl_.setZero();
      for (Eigen::Index a = 0; a < n_; ++a) {
        ce_[a] = seg(r2_, l, a, T_).sum();
        for (Eigen::Index b = 0; b <= a; ++b) cl_(a, b) = seg(dlam_, l, q(a, b), T_).sum();
      }
      for (Eigen::Index m = Pm_; m < P_; ++m) {
        const auto& B = Bc_[static_cast<std::size_t>(m - Pm_)];
        const Eigen::Index col = m * (n_ + nn);
        Eigen::Map<RowMatrix> dlam(dLc_.col(l).data() + col + n_, n_, n_);
        dLc_.col(l).segment(col, n_).noalias() = B * ce_;
        dlam.noalias() = B * cl_ * B.transpose();
        dlam.noalias() +=
            dLc_.col(l).segment(col, n_) * uc_[static_cast<std::size_t>(m - Pm_)].transpose();
      }
    }
  }
  for (Eigen::Index j = 0; j < P_; ++j) {
    for (Eigen::Index l = 0; l < K_; ++l) {
      const auto jl = static_cast<std::size_t>(j * K_ + l);
      const Eigen::MatrixXd& lam = lambda_[jl];
      const Eigen::Index col = slot_[static_cast<std::size_t>(j)] * (n_ + nn);
      const auto dv = dLc_.col(l).segment(col, n_);
      for (Eigen::Index c = 0; c < n_; ++c)
        for (Eigen::Index d = 0; d < n_; ++d) dL(c, d) = dLc_(col + n_ + c * n_ + d, l);
      dL.noalias() += dv * model.mu(j, l).transpose();  // v = Sigma^{-1} mu
      dmu[jl].noalias() += lam.transpose() * dv;
      dsig[jl].noalias() -= lam.transpose() * dL * lam.transpose();  // Sigma^{-1}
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
  // Tracks written per sample with equal values are constant frames (products once).
  bool all_constant = true;
  for (const auto& f : frames) all_constant = all_constant && detail::constant_in_value(f);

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
  // Some frame moves: the products at every sample, all samples in vectorised passes.
  detail::VaryingFramesMean gmr(frames, t, model.components());
  out.mean = moving_average(gmr(model), options.smooth);
  if (options.covariance) gmr.covariance(out.sigma);
  return out;
}

}  // namespace tpgmm
