// Linear quadratic tracking over the integrator chain: the backward Riccati recursion, the batch
// least-squares form that checks it, and the frame product in the state space
// (include/tpgmm/control.hpp, docs/ALGORITHMS.md "Linear quadratic tracking").

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <optional>

#include "control_detail.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {

IntegratorChain integrator_chain(Eigen::Index dim, int order, double dt) {
  if (order < 1 || order > 3) {
    throw InvalidInput("lqt: order must be 1, 2 or 3 (got " + std::to_string(order) + ")");
  }
  if (dim < 1) throw InvalidInput("lqt: dimension must be at least 1");
  if (!std::isfinite(dt) || !(dt > 0.0)) {
    throw InvalidInput("lqt: time step must be finite and positive (got " + number_text(dt) + ")");
  }
  const Eigen::Index n = order;
  // A1[i][j] = dt^(j-i) / (j-i)! for j >= i; B1[n-1-i] = dt^(i+1) / (i+1)! (DESIGN.md).
  Eigen::MatrixXd A1 = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd B1(n);
  double power = 1.0, factorial = 1.0;
  for (Eigen::Index d = 0; d < n; ++d) {  // d = j - i
    for (Eigen::Index i = 0; i + d < n; ++i) A1(i, i + d) = power / factorial;
    power *= dt;
    factorial *= static_cast<double>(d + 1);
    B1[n - 1 - d] = power / factorial;
  }
  IntegratorChain c;
  c.order = order;
  c.dim = dim;
  c.dt = dt;
  c.A = Eigen::MatrixXd::Zero(n * dim, n * dim);
  c.B = Eigen::MatrixXd::Zero(n * dim, dim);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(dim, dim);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) c.A.block(i * dim, j * dim, dim, dim) = A1(i, j) * I;
    c.B.block(i * dim, 0, dim, dim) = B1[i] * I;
  }
  return c;
}

double uniform_time_step(const Eigen::Ref<const Eigen::VectorXd>& t, const std::string& where) {
  if (t.size() < 2) {
    throw InvalidInput(where + ": the time grid needs at least 2 samples (got " +
                       std::to_string(t.size()) + ")");
  }
  if (!t.allFinite()) throw InvalidInput(where + ": a time sample is not finite");
  const double dt = t[1] - t[0];
  if (!(dt > 0.0)) throw InvalidInput(where + ": the time grid must be increasing");
  // 1e-6 relative: grids written as decimals (0.01 k) are uniform to ~1e-13 relative; a grid whose
  // spacing varies by more than a millionth is not the one the discrete dynamics assume.
  for (Eigen::Index k = 1; k + 1 < t.size(); ++k) {
    if (std::abs((t[k + 1] - t[k]) - dt) > 1e-6 * dt) {
      throw InvalidInput(where + ": the time grid is not uniform (step " + number_text(dt) +
                         " at the start, " + number_text(t[k + 1] - t[k]) + " after sample " +
                         std::to_string(k + 1) + ")");
    }
  }
  return dt;
}

namespace {

void check_problem(const IntegratorChain& chain, const LqtTargets& targets, double r,
                   const Eigen::Ref<const Eigen::VectorXd>& x1) {
  if (!std::isfinite(r) || !(r > 0.0)) {
    throw InvalidInput("lqt: control cost r must be finite and positive (got " + number_text(r) +
                       ")");
  }
  const Eigen::Index N = chain.state_dim(), T = targets.m.rows();
  if (chain.A.rows() != N || chain.A.cols() != N || chain.B.rows() != N ||
      chain.B.cols() != chain.dim || N == 0) {
    throw InvalidInput("lqt: the integrator chain's A, B do not match its order and dimension");
  }
  if (T < 2) {
    throw InvalidInput("lqt: the time grid needs at least 2 samples (got " + std::to_string(T) +
                       ")");
  }
  if (targets.m.cols() != N || static_cast<Eigen::Index>(targets.Q.size()) != T ||
      targets.Q.dim() != N) {
    throw InvalidInput("lqt: targets have means " + shape_text(targets.m.rows(), targets.m.cols()) +
                       " and " + std::to_string(targets.Q.size()) + " weights of size " +
                       std::to_string(targets.Q.dim()) + ", expected T x " + std::to_string(N));
  }
  if (!targets.m.allFinite() || !targets.Q.block().allFinite()) {
    throw InvalidInput("lqt: a target is not finite");
  }
  if (x1.size() != N) {
    throw InvalidInput("lqt: start state has " + std::to_string(x1.size()) + " values, expected " +
                       std::to_string(N) + " (order " + std::to_string(chain.order) + " x dim " +
                       std::to_string(chain.dim) + ")");
  }
  if (!x1.allFinite()) throw InvalidInput("lqt: start state is not finite");
}

// The products of the recursion with A and B, as dense matrices (any chain) ...
template <int N, int D>
struct DenseDynamics {
  using MatNN = Eigen::Matrix<double, N, N>;
  using MatND = Eigen::Matrix<double, N, D>;
  using MatDN = Eigen::Matrix<double, D, N>;
  MatNN A;
  MatND B;
  explicit DenseDynamics(const IntegratorChain& chain) : A(chain.A), B(chain.B) {}
  void P_B(const MatNN& P, MatND& out) const { out.noalias() = P * B; }
  template <typename M, typename Out>
  void Bt_M(const M& m, Out& out) const {
    out.noalias() = B.transpose() * m;
  }
  void X_A(const MatND& PB, MatDN& out) const { out.noalias() = PB.transpose() * A; }
  void A_minus_BK(const MatDN& K, MatNN& out) const {
    out = A;
    out.noalias() -= B * K;
  }
  void At_M(const MatNN& m, MatNN& out) const { out.noalias() = A.transpose() * m; }
  template <typename VN, typename VD>
  void step(const VN& x, const VD& u, VN& out) const {
    out.noalias() = A * x;
    out.noalias() += B * u;
  }
};

// ... or by the blocks of A = kron(A1, I_D), B = kron(B1, I_D) (control.hpp): a D × D block of A
// is A1(i, j) I, so a product with A or B is a few scaled block sums, the terms summed in the
// order of the dense product (the skipped ones are exact zeros, the 1's of A1 exact), ~3 times
// fewer multiplications in the recursion. Fixed sizes only; used when the chain has this form.
template <int N, int D>
struct IntegratorDynamics {
  static constexpr int n = N / D;  // the order
  using MatNN = Eigen::Matrix<double, N, N>;
  using MatND = Eigen::Matrix<double, N, D>;
  using MatDN = Eigen::Matrix<double, D, N>;
  Eigen::Matrix<double, n, n> a;  // A1
  Eigen::Matrix<double, n, 1> b;  // B1
  // A1, B1 read off the chain; nullopt if A, B are not of the form kron(., I_D).
  static std::optional<IntegratorDynamics> of(const IntegratorChain& chain) {
    IntegratorDynamics dyn;
    for (int i = 0; i < n; ++i) {
      dyn.b[i] = chain.B(i * D, 0);
      for (int j = 0; j < n; ++j) dyn.a(i, j) = chain.A(i * D, j * D);
    }
    const auto I = Eigen::Matrix<double, D, D>::Identity();
    for (int i = 0; i < n; ++i) {
      if (chain.B.template block<D, D>(i * D, 0) != dyn.b[i] * I) return std::nullopt;
      for (int j = 0; j < n; ++j) {
        const double aij = dyn.a(i, j);
        if (chain.A.template block<D, D>(i * D, j * D) != aij * I) return std::nullopt;
        if (j < i && aij != 0.0) return std::nullopt;  // A1 upper triangular
      }
    }
    return dyn;
  }
  void P_B(const MatNN& P, MatND& out) const {  // out = sum_i P(:, block i) b_i
    out.noalias() = P.template middleCols<D>(0) * b[0];
    for (int i = 1; i < n; ++i) out.noalias() += P.template middleCols<D>(i * D) * b[i];
  }
  template <typename M, typename Out>
  void Bt_M(const M& m, Out& out) const {  // out = sum_i b_i m(block i, :)
    out.noalias() = b[0] * m.template topRows<D>();
    for (int i = 1; i < n; ++i) out.noalias() += b[i] * m.template middleRows<D>(i * D);
  }
  void X_A(const MatND& PB, MatDN& out) const {  // block j of PB^T A = sum_{i <= j} a_ij PB_i^T
    for (int j = 0; j < n; ++j) {
      auto o = out.template middleCols<D>(j * D);
      o.noalias() = a(0, j) * PB.template topRows<D>().transpose();
      for (int i = 1; i <= j; ++i) {
        o.noalias() += a(i, j) * PB.template middleRows<D>(i * D).transpose();
      }
    }
  }
  void A_minus_BK(const MatDN& K, MatNN& out) const {
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        auto o = out.template block<D, D>(i * D, j * D);
        o = -b[i] * K.template middleCols<D>(j * D);
        o.diagonal().array() += a(i, j);
      }
    }
  }
  void At_M(const MatNN& m, MatNN& out) const {  // block row i = sum_{j <= i} a_ji m(block j, :)
    for (int i = 0; i < n; ++i) {
      auto o = out.template middleRows<D>(i * D);
      o.noalias() = a(0, i) * m.template topRows<D>();
      for (int j = 1; j <= i; ++j) o.noalias() += a(j, i) * m.template middleRows<D>(j * D);
    }
  }
  template <typename VN, typename VD>
  void step(const VN& x, const VD& u, VN& out) const {  // block i: sum_{j >= i} a_ij x_j + b_i u
    for (int i = 0; i < n; ++i) {
      auto o = out.template segment<D>(i * D);
      o = a(i, i) * x.template segment<D>(i * D);
      for (int j = i + 1; j < n; ++j) o.noalias() += a(i, j) * x.template segment<D>(j * D);
      o.noalias() += b[i] * u;
    }
  }
};

// The backward Riccati recursion and the forward pass, over matrices of N × N (state) and D × D
// (control) whose sizes are known at compile time for the common chains (D = 2, 3 and the pose's
// tangent 6, order <= 3:
// 4 × 4 and 2 × 2 products are a few nanoseconds fixed, ~100 ns through Eigen's dynamic-size
// kernels, and the recursion does ~12 of them per sample; perf showed those kernels at > 50 % of
// the time). Eigen::Dynamic for the others (D = 1 too: GCC 12 warns falsely on 1 × 1 blocks):
// one algorithm, two speeds. Samples `from`..T-1 (the whole grid from 0; the controller's re-plan
// from the sample where the frames changed). Positional: Q_k is zero outside its top-left D × D
// block and m_k outside its first D entries, so Q_k m_k and the + Q_k of P_k take those blocks
// only (the same values: the skipped terms are exact zeros).
template <int N, int D, bool Positional, typename Dynamics>
void riccati(const IntegratorChain& chain, const Dynamics& dyn, const LqtTargets& targets, double r,
             const Eigen::Ref<const Eigen::VectorXd>& x1, Eigen::Index from, LqtSolution& s) {
  using MatNN = Eigen::Matrix<double, N, N>;
  using MatND = Eigen::Matrix<double, N, D>;
  using MatDN = Eigen::Matrix<double, D, N>;
  using MatDD = Eigen::Matrix<double, D, D>;
  using VecN = Eigen::Matrix<double, N, 1>;
  using VecD = Eigen::Matrix<double, D, 1>;
  const Eigen::Index n = chain.state_dim(), d = chain.dim, T = targets.m.rows();
  // resize() sets the dynamic sizes and checks the fixed ones (constructors taking sizes would read
  // them as coefficients for fixed-size vectors).
  MatND PB;
  MatDD S, Qp;
  MatDN Kk;
  MatNN P, Acl, Pn, Qk, PAcl;
  VecN p, pn, x, xn, mk;
  VecD fk, u, mp;
  PB.resize(n, d);
  S.resize(d, d);
  Qp.resize(d, d);
  Kk.resize(d, n);
  P.resize(n, n);
  Acl.resize(n, n);
  Pn.resize(n, n);
  PAcl.resize(n, n);
  Qk.resize(n, n);
  p.resize(n);
  pn.resize(n);
  mk.resize(n);
  x.resize(n);
  xn.resize(n);
  fk.resize(d);
  u.resize(d);
  mp.resize(d);
  Eigen::LLT<MatDD> llt(d);
  // Copied to fixed-size objects first: a product with the (strided, dynamic-size) row of m or a
  // Map of Q would take Eigen's general kernels again.
  const auto load = [&](Eigen::Index k) {
    if constexpr (Positional) {
      Qp = targets.Q[static_cast<std::size_t>(k)].topLeftCorner(d, d);
      mp = targets.m.row(k).head(d).transpose();
    } else {
      Qk = targets.Q[static_cast<std::size_t>(k)];
      mk = targets.m.row(k).transpose();
    }
  };
  // Value function V_k(x) = x^T P x - 2 p^T x + c, from V_T = (x - m_T)^T Q_T (x - m_T).
  load(T - 1);
  if constexpr (Positional) {
    P.setZero();
    P.topLeftCorner(d, d) = Qp;
    p.setZero();
    p.head(d).noalias() = Qp * mp;
  } else {
    P = Qk;
    p.noalias() = Qk * mk;
  }
  for (Eigen::Index k = T - 2; k >= from; --k) {
    dyn.P_B(P, PB);
    dyn.Bt_M(PB, S);
    S.diagonal().array() += r;
    // r I + B^T P B is positive definite (r > 0, P >= 0). Fixed D <= 3: its closed-form inverse
    // (Eigen's cofactors; ~40 % of the recursion's time went to LLT's general triangular solves);
    // fixed D > 3: by its Cholesky factor written out (detail::spd_inverse); otherwise a Cholesky
    // solve.
    dyn.X_A(PB, Kk);
    dyn.Bt_M(p, fk);
    if constexpr (D == Eigen::Dynamic) {
      llt.compute(S);
      llt.solveInPlace(Kk);
      llt.solveInPlace(fk);
    } else {
      MatDD Sinv;
      if constexpr (D == 2) {
        Sinv = detail::inverse2(S);
      } else if constexpr (D == 3) {
        Sinv = S.inverse();
      } else {
        Sinv = detail::spd_inverse<D>(S);
      }
      Kk = Sinv * Kk;
      fk = Sinv * fk;
    }
    s.K.middleCols(k * n, n) = Kk;
    s.f.row(k) = fk.transpose();
    dyn.A_minus_BK(Kk, Acl);
    load(k);
    // p_k = Q_k m_k + Acl^T p_{k+1}, P_k = Q_k + A^T P_{k+1} Acl.
    pn.noalias() = Acl.transpose() * p;
    if constexpr (N >= 12) {  // the pose's chains: Eigen's blocked kernels were 18 % (perf)
      PAcl.noalias() = P.lazyProduct(Acl);
    } else {
      PAcl.noalias() = P * Acl;
    }
    dyn.At_M(PAcl, Pn);
    if constexpr (Positional) {
      pn.head(d).noalias() += Qp * mp;
      Pn.topLeftCorner(d, d) += Qp;
    } else {
      pn.noalias() += Qk * mk;
      Pn += Qk;
    }
    p = pn;
    // Symmetric in exact arithmetic; kept so in floating point (entry by entry: the expression
    // with a transpose went to a non-inlined, non-vectorised kernel, ~4 % of a re-plan).
    for (Eigen::Index j = 0; j < n; ++j) {
      for (Eigen::Index i = 0; i < n; ++i) P(i, j) = 0.5 * (Pn(i, j) + Pn(j, i));
    }
  }
  x = x1;
  s.x.row(from) = x.transpose();
  for (Eigen::Index k = from; k + 1 < T; ++k) {
    Kk = s.gain(k);
    u.noalias() = -Kk * x;
    u += s.f.row(k).transpose();
    dyn.step(x, u, xn);
    x = xn;
    s.u.row(k) = u.transpose();
    s.x.row(k + 1) = x.transpose();
  }
}

template <int N, int D, bool Positional>
void riccati_fixed(const IntegratorChain& chain, const LqtTargets& targets, double r,
                   const Eigen::Ref<const Eigen::VectorXd>& x1, Eigen::Index from, LqtSolution& s) {
  if (const auto dyn = IntegratorDynamics<N, D>::of(chain)) {
    riccati<N, D, Positional>(chain, *dyn, targets, r, x1, from, s);
  } else {
    riccati<N, D, Positional>(chain, DenseDynamics<N, D>(chain), targets, r, x1, from, s);
  }
}

template <int D, bool Positional>
void riccati_order(const IntegratorChain& chain, const LqtTargets& targets, double r,
                   const Eigen::Ref<const Eigen::VectorXd>& x1, Eigen::Index from, LqtSolution& s) {
  switch (chain.order) {
    case 1:
      return riccati_fixed<D, D, Positional>(chain, targets, r, x1, from, s);
    case 2:
      return riccati_fixed<2 * D, D, Positional>(chain, targets, r, x1, from, s);
    default:
      return riccati_fixed<3 * D, D, Positional>(chain, targets, r, x1, from, s);
  }
}

template <bool Positional>
void riccati_dim(const IntegratorChain& chain, const LqtTargets& targets, double r,
                 const Eigen::Ref<const Eigen::VectorXd>& x1, Eigen::Index from, LqtSolution& s) {
  switch (chain.dim) {
    case 2:
      return riccati_order<2, Positional>(chain, targets, r, x1, from, s);
    case 3:
      return riccati_order<3, Positional>(chain, targets, r, x1, from, s);
    case 6:  // R3 x S3, the pose's tangent space (the controller on the manifold re-solves per
             // sample: dynamic-size products were ~70 % of its time, perf)
      return riccati_order<6, Positional>(chain, targets, r, x1, from, s);
    default:
      return riccati<Eigen::Dynamic, Eigen::Dynamic, Positional>(
          chain, DenseDynamics<Eigen::Dynamic, Eigen::Dynamic>(chain), targets, r, x1, from, s);
  }
}

}  // namespace

void detail::riccati_from(const IntegratorChain& chain, const LqtTargets& targets, double r,
                          const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Index from,
                          bool positional, LqtSolution& s) {
  if (positional) {
    riccati_dim<true>(chain, targets, r, x, from, s);
  } else {
    riccati_dim<false>(chain, targets, r, x, from, s);
  }
}

LqtSolution detail::lqt_solve(const IntegratorChain& chain, const LqtTargets& targets, double r,
                              const Eigen::Ref<const Eigen::VectorXd>& x1, bool positional) {
  check_problem(chain, targets, r, x1);
  const Eigen::Index N = chain.state_dim(), D = chain.dim, T = targets.m.rows();
  LqtSolution s;
  s.K.resize(D, (T - 1) * N);
  s.f.resize(T - 1, D);
  s.x.resize(T, N);
  s.u.resize(T - 1, D);
  riccati_from(chain, targets, r, x1, 0, positional, s);
  return s;
}

LqtSolution lqt(const IntegratorChain& chain, const LqtTargets& targets, double r,
                const Eigen::Ref<const Eigen::VectorXd>& x1) {
  return detail::lqt_solve(chain, targets, r, x1, false);
}

LqtSolution lqt_batch(const IntegratorChain& chain, const LqtTargets& targets, double r,
                      const Eigen::Ref<const Eigen::VectorXd>& x1, Eigen::MatrixXd* x_covariance) {
  check_problem(chain, targets, r, x1);
  const Eigen::Index N = chain.state_dim(), D = chain.dim, T = targets.m.rows();
  // Sx = [I; A; A^2; ...], Su block (k, j) = A^(k-1-j) B for j < k (states x_1..x_T, 0-based k).
  Eigen::MatrixXd Sx(T * N, N), Su = Eigen::MatrixXd::Zero(T * N, (T - 1) * D);
  Sx.topRows(N).setIdentity();
  for (Eigen::Index k = 1; k < T; ++k) {
    Sx.middleRows(k * N, N) = chain.A * Sx.middleRows((k - 1) * N, N);
    Su.block(k * N, (k - 1) * D, N, D) = chain.B;
    if (k > 1) {
      Su.block(k * N, 0, N, (k - 1) * D) = chain.A * Su.block((k - 1) * N, 0, N, (k - 1) * D);
    }
  }
  // Q block diagonal: Q Su and Q (M - Sx x1) block row by block row.
  Eigen::MatrixXd QSu(T * N, (T - 1) * D);
  Eigen::VectorXd e(T * N);
  for (Eigen::Index k = 0; k < T; ++k) {
    const auto Qk = targets.Q[static_cast<std::size_t>(k)];
    QSu.middleRows(k * N, N).noalias() = Qk * Su.middleRows(k * N, N);
    e.segment(k * N, N) = targets.m.row(k).transpose() - Sx.middleRows(k * N, N) * x1;
  }
  Eigen::MatrixXd H = Su.transpose() * QSu;
  H.diagonal().array() += r;
  const Eigen::LLT<Eigen::MatrixXd> llt(H);
  if (llt.info() != Eigen::Success)
    throw NumericalError("lqt batch: Su^T Q Su + r I not positive definite");
  const Eigen::VectorXd U = llt.solve(QSu.transpose() * e);
  const Eigen::VectorXd X = Sx * x1 + Su * U;
  LqtSolution s;
  s.x = Eigen::Map<const Eigen::MatrixXd>(X.data(), N, T).transpose();
  s.u = Eigen::Map<const Eigen::MatrixXd>(U.data(), D, T - 1).transpose();
  if (x_covariance != nullptr) *x_covariance = Su * llt.solve(Su.transpose());
  return s;
}

void frame_product(const std::vector<Eigen::VectorXd>& mu,
                   const std::vector<Eigen::MatrixXd>& sigma, const std::vector<Frame>& frames,
                   Eigen::VectorXd& m, Eigen::MatrixXd& Q) {
  if (frames.empty() || mu.size() != frames.size() || sigma.size() != frames.size()) {
    throw InvalidInput("frame product: " + std::to_string(mu.size()) + " means and " +
                       std::to_string(sigma.size()) + " covariances for " +
                       std::to_string(frames.size()) + " frames");
  }
  const Eigen::Index n = frames.front().b.size();
  Q = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd eta = Eigen::VectorXd::Zero(n);
  for (std::size_t j = 0; j < frames.size(); ++j) {
    const Frame& f = frames[j];
    if (f.A.rows() != n || f.A.cols() != n || f.b.size() != n || mu[j].size() != n ||
        sigma[j].rows() != n || sigma[j].cols() != n) {
      throw InvalidInput("frame product: frame " + std::to_string(j + 1) +
                         " and its Gaussian do not all have size " + std::to_string(n));
    }
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(f.A);
    const Eigen::LLT<Eigen::MatrixXd> llt(sigma[j]);
    if (llt.info() != Eigen::Success) {
      throw NumericalError("frame product: covariance " + std::to_string(j + 1) +
                           " is not positive definite");
    }
    // Lambda = A^-T sigma^-1 A^-1: the precision of N(A mu + b, A sigma A^T).
    const Eigen::MatrixXd Ainv = lu.inverse();
    const Eigen::MatrixXd Lambda = Ainv.transpose() * llt.solve(Ainv);
    Q += Lambda;
    eta += Lambda * (f.A * mu[j] + f.b);
  }
  Q = 0.5 * (Q + Q.transpose());
  m = Q.llt().solve(eta);
}

}  // namespace tpgmm
