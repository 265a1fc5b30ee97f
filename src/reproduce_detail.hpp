#pragma once
// Internal fast path of reproduction for inputs that were validated once by the caller.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "gmr_kernel.hpp"
#include "tpgmm/frame.hpp"
#include "tpgmm/model.hpp"
#include "tpgmm/reproduce.hpp"

namespace tpgmm::detail {

/// Each frame lifted to the (1+D) space: blockdiag(1, A_j) and [0; b_j] (time is not transformed).
void lift_frames(const std::vector<Frame>& frames, std::vector<Eigen::MatrixXd>& Ab,
                 std::vector<Eigen::VectorXd>& bb);

/// What the product of one component is made of, kept for reverse-mode differentiation (the
/// model-addition gradient): per frame j the precision Sigma_j^{-1} of the component seen in the
/// global frame (eq. 1) and its mean mu_j, and eta = sum_j Sigma_j^{-1} mu_j (eq. 2).
struct ProductParts {
  std::vector<Eigen::MatrixXd> precision;  ///< P of (1+D) × (1+D)
  std::vector<Eigen::VectorXd> mean;       ///< P of 1+D
  Eigen::VectorXd eta;                     ///< 1+D
};

/// Eq. 1-2 for one component: the product of its P frame Gaussians mapped to the global frame,
/// with workspaces sized once (Cholesky solves, no explicit inverse of the inputs).
class ProductWorkspace {
 public:
  explicit ProductWorkspace(Eigen::Index var);
  /// mu (1+D) and sigma ((1+D) × (1+D)) of component i for lifted frames Ab, bb; with `parts`,
  /// also what the product was made of (sized on first use, then reused). With `parts` and
  /// `reuse`, the frames j with reuse[j] != 0 are not transformed again: parts->precision[j] and
  /// parts->mean[j] are taken as theirs (the same values, summed in the same order).
  void compute(const Model& model, Eigen::Index i, const std::vector<Eigen::MatrixXd>& Ab,
               const std::vector<Eigen::VectorXd>& bb, Eigen::VectorXd& mu, Eigen::MatrixXd& sigma,
               ProductParts* parts = nullptr, const std::vector<char>* reuse = nullptr);

 private:
  Eigen::MatrixXd I_, tmp_, sigma_g_, precision_, inv_;
  Eigen::VectorXd mu_g_, eta_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

/// GMR mean (T × D) for one set of constant frames and fixed times, for any model with the
/// frames' P and D and K components: products (eq. 2) then all T samples in vectorised passes.
/// Workspaces are sized at construction, so repeated calls (the model-addition objective) do not
/// allocate. Frames and times are not re-validated.
class ConstantFramesMean {
 public:
  /// With `keep_parts`, every call also keeps each component's product and what it was made of
  /// (for the model-addition gradient, which differentiates through them).
  ConstantFramesMean(const std::vector<Frame>& frames, const Eigen::Ref<const Eigen::VectorXd>& t,
                     Eigen::Index K, bool keep_parts = false);
  /// The mean for `model`; valid until the next call.
  const Eigen::MatrixXd& operator()(const Model& model);
  /// The online re-plan's path (needs keep_parts): the frames become `frames` (the same P and D
  /// as the constructor's) and the mean is computed at samples from..T-1 only (rows before
  /// `from` are left unspecified). The products over frames equal to the last call's are not
  /// transformed again (their parts are kept), so `model` must be the same at every call. The
  /// values are operator()'s for those frames within rounding: for D = 2 the changed frames'
  /// transforms and the products' inversions run at fixed size (cbe9fdc, at most 5e-15 of each
  /// value's size, measured), for other D bit for bit.
  const Eigen::MatrixXd& update(const Model& model, const std::vector<Frame>& frames,
                                Eigen::Index from);

  // After operator(): the quantities of the last call, for reverse-mode differentiation.
  const Eigen::VectorXd& times() const { return t_; }
  const Eigen::MatrixXd& responsibilities() const { return w_; }   ///< T × K, h_i(t)
  const Eigen::VectorXd& mu_t() const { return mu_t_; }            ///< K
  const Eigen::VectorXd& inv_var_t() const { return inv_var_t_; }  ///< K, 1 / sigma_tt
  const Eigen::MatrixXd& mu_y() const { return mu_y_; }            ///< D × K
  const Eigen::MatrixXd& gain() const { return gain_; }            ///< D × K, sigma_yt / sigma_tt
  const std::vector<Eigen::MatrixXd>& lifted_A() const { return Ab_; }  ///< blockdiag(1, A_j)
  /// Component i's product (needs keep_parts): mu, sigma and its parts.
  const Eigen::VectorXd& product_mu(Eigen::Index i) const { return mu_k_[idx(i)]; }
  const Eigen::MatrixXd& product_sigma(Eigen::Index i) const { return sigma_k_[idx(i)]; }
  const ProductParts& parts(Eigen::Index i) const { return parts_[idx(i)]; }
  /// After operator(): the GMR covariance (D × D) at every time, with the mixture spread term
  /// sum_i h_i (Sigma_i,y|t + (m_i - m)(m_i - m)^T), into `sigma` (resized to T matrices).
  void covariance(Covariances& sigma);
  /// After update(..., from): the covariance at samples from..T-1 into those matrices of `sigma`
  /// (resized to T matrices only when it has another shape; the others are left as they are).
  void covariance(Covariances& sigma, Eigen::Index from);

 private:
  static std::size_t idx(Eigen::Index i) { return static_cast<std::size_t>(i); }
  void condition(const Model& model, const std::vector<char>* reuse);  // products, GMR on time
  void mixture(Eigen::Index from);  // responsibilities and mean at samples from..T-1
  Eigen::Index K_, D_, var_, T_;
  bool keep_parts_;
  bool parts_valid_ = false;           // parts_ hold the products' parts for the frames in Ab_, bb_
  std::vector<char> reuse_;            // update(): frames equal to the last call's
  std::vector<Eigen::VectorXd> mu_k_;  // with keep_parts: K products
  std::vector<Eigen::MatrixXd> sigma_k_;  // with keep_parts
  std::vector<ProductParts> parts_;       // with keep_parts
  std::vector<Eigen::MatrixXd> Ab_;       // blockdiag(1, A_j)
  std::vector<Eigen::VectorXd> bb_;       // [0; b_j]
  Eigen::VectorXd t_;
  ProductWorkspace product_;
  Eigen::MatrixXd sigma_p_;
  Eigen::VectorXd mu_p_;
  Eigen::VectorXd log_norm_, mu_t_, inv_var_t_;
  Eigen::MatrixXd mu_y_, gain_;  // D × K
  Eigen::MatrixXd w_;            // T × K: log-weights, then responsibilities
  Eigen::VectorXd mx_, total_, dt_;
  Eigen::MatrixXd mean_;                   // T × D
  std::vector<Eigen::MatrixXd> cond_cov_;  // K of D × D: Sigma_yy - Sigma_yt Sigma_ty / Sigma_tt
  Eigen::MatrixXd dm_;                     // T × D: m_i(t) - m(t) of one component
  Eigen::MatrixXd upper_;  // T × D(D+1)/2: the upper triangle of the covariance over time
};

/// True if every sample of the track equals its first exactly (a constant frame written per
/// sample): such tracks take the constant path (products once) everywhere.
bool constant_in_value(const FrameTrack& track);
/// Each track that is constant in value as one constant frame; nullopt when none had to change.
std::optional<TaskParameters> collapse_constant(const TaskParameters& frames);

/// Eq. 1-2 and GMR on time for frames that move (one frame per sample), every sample in
/// vectorised passes over time, and the reverse-mode derivative of the mean (the model-addition
/// gradient with time-varying frames). The product at sample k is written in the information
/// form in each frame's own coordinates: with B = blockdiag(1, A_kj^{-1}) and u = B [0; b_kj],
///   Lambda_kl = sum_j B^T Sigma_jl^{-1} B,   eta_kl = sum_j B^T Sigma_jl^{-1} (mu_jl + u),
/// which is eq. 2 of the frames' Gaussians mapped by eq. 1 (A Sigma A^T)^{-1} = B^T Sigma^{-1} B,
/// (A Sigma A^T)^{-1} (A mu + b) = B^T Sigma^{-1} (mu + u). Both are linear in
/// (Sigma_jl^{-1}, Sigma_jl^{-1} mu_jl), so the T × K products are two matrix products with
/// coefficients fixed by the frames (computed once); the (1+D) × (1+D) Cholesky factors of
/// Lambda_kl, the solves and the conditioning on time (GMR, gmr_kernel.hpp) run over all T
/// samples at once, one array per matrix entry.
class VaryingFramesMean {
 public:
  VaryingFramesMean(const TaskParameters& frames, const Eigen::Ref<const Eigen::VectorXd>& t,
                    Eigen::Index K);
  /// The mean (T × D) for `model`; valid until the next call. NumericalError when a covariance
  /// or a product is not positive definite.
  const Eigen::MatrixXd& operator()(const Model& model);
  /// After operator(): the GMR covariance at every time, with the mixture spread term.
  void covariance(Covariances& sigma);
  /// After operator(): from dmean = d f / d mean (T × D), adds d f / d mu(j, l) into
  /// dmu[j * K + l], d f / d sigma(j, l) into dsig[j * K + l] and d f / d priors(l) into dprior.
  void backward(const Model& model, const Eigen::MatrixXd& dmean, std::vector<Eigen::VectorXd>& dmu,
                std::vector<Eigen::MatrixXd>& dsig, Eigen::VectorXd& dprior);

 private:
  Eigen::Index q(Eigen::Index a, Eigen::Index b) const {  // lower-triangle entry, a >= b
    return a * (a + 1) / 2 + b;
  }
  // The T samples of entry e of component l in a (T * entries) × K array.
  static auto seg(Eigen::MatrixXd& m, Eigen::Index l, Eigen::Index e, Eigen::Index T) {
    return m.col(l).segment(e * T, T).array();
  }
  void solve(Eigen::Index l, Eigen::MatrixXd& x);  // column l of x (T * n): Lambda_kl^{-1} x
  Eigen::Index K_, D_, n_, ns_, T_, P_, Pm_;       // Pm_: frames that move
  Eigen::VectorXd t_;
  std::vector<Eigen::Index> slot_;  // frame j's slot: moving frames first, then constant ones
  Eigen::MatrixXd M_;  // (T ns) × (Pm n²): Lambda entries from the moving frames' Sigma^{-1}
  Eigen::MatrixXd N_;  // (T n) × (Pm (n + n²)): eta from Sigma^{-1} mu and Sigma^{-1}
  std::vector<Eigen::MatrixXd> Bc_;  // constant frames: blockdiag(1, A^{-1})
  std::vector<Eigen::VectorXd> uc_;  // constant frames: B [0; b]
  Eigen::MatrixXd cl_ = Eigen::MatrixXd(0, 0);
  Eigen::VectorXd ce_;
  Eigen::MatrixXd Lc_;  // P (n + n²) × K: [Sigma_jl^{-1} mu_jl; vec Sigma_jl^{-1}] per slot
  std::vector<Eigen::MatrixXd> lambda_;  // P K of n × n: Sigma_jl^{-1}
  Eigen::MatrixXd lam_, L_;              // (T ns) × K: Lambda_kl, then its Cholesky factor
  Eigen::MatrixXd idiag_;                // (T n) × K: 1 / L(a, a)
  Eigen::MatrixXd ivt_;                  // T × K: 1 / sigma_tt of every product
  Eigen::MatrixXd eta_, s0_, mup_;       // (T n) × K: eta, Lambda^{-1} e_0, Lambda^{-1} eta
  Eigen::MatrixXd w_;                    // T × K: log-weights, then responsibilities h
  Eigen::MatrixXd mean_;                 // T × D
  Eigen::MatrixXd dh_, r1_, r2_, dlam_;  // backward workspaces
  Eigen::MatrixXd dLc_;
  Eigen::ArrayXd acc_, mx_, total_, dt_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::MatrixXd I_;
};

}  // namespace tpgmm::detail
