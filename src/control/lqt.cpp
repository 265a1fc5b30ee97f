// Linear quadratic tracking over the integrator chain: the backward Riccati recursion, the batch
// least-squares form that checks it, and the frame product in the state space
// (include/tpgmm/control.hpp, docs/ALGORITHMS.md "Linear quadratic tracking").

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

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

// The backward Riccati recursion and the forward pass, over matrices of N × N (state) and D × D
// (control) whose sizes are known at compile time for the common chains (D = 2, 3, order <= 3:
// 4 × 4 and 2 × 2 products are a few nanoseconds fixed, ~100 ns through Eigen's dynamic-size
// kernels, and the recursion does ~12 of them per sample; perf showed those kernels at > 50 % of
// the time). Eigen::Dynamic for the others (D = 1 too: GCC 12 warns falsely on 1 × 1 blocks):
// one algorithm, two speeds.
template <int N, int D>
void riccati(const IntegratorChain& chain, const LqtTargets& targets, double r,
             const Eigen::Ref<const Eigen::VectorXd>& x1, LqtSolution& s) {
  using MatNN = Eigen::Matrix<double, N, N>;
  using MatND = Eigen::Matrix<double, N, D>;
  using MatDN = Eigen::Matrix<double, D, N>;
  using MatDD = Eigen::Matrix<double, D, D>;
  using VecN = Eigen::Matrix<double, N, 1>;
  using VecD = Eigen::Matrix<double, D, 1>;
  const Eigen::Index n = chain.state_dim(), d = chain.dim, T = targets.m.rows();
  const MatNN A = chain.A;
  const MatND B = chain.B;
  // Value function V_k(x) = x^T P x - 2 p^T x + c, from V_T = (x - m_T)^T Q_T (x - m_T).
  MatNN P = targets.Q[static_cast<std::size_t>(T - 1)];
  VecN p = P * targets.m.row(T - 1).transpose();
  // resize() sets the dynamic sizes and checks the fixed ones (constructors taking sizes would read
  // them as coefficients for fixed-size vectors).
  MatND PB;
  MatDD S;
  MatDN Kk;
  MatNN Acl, Pn, Qk;
  VecN pn, x, xn, mk;
  VecD fk, u;
  PB.resize(n, d);
  S.resize(d, d);
  Kk.resize(d, n);
  Acl.resize(n, n);
  Pn.resize(n, n);
  Qk.resize(n, n);
  pn.resize(n);
  mk.resize(n);
  xn.resize(n);
  fk.resize(d);
  u.resize(d);
  Eigen::LLT<MatDD> llt(d);
  for (Eigen::Index k = T - 2; k >= 0; --k) {
    PB.noalias() = P * B;
    S.noalias() = B.transpose() * PB;
    S.diagonal().array() += r;
    // r I + B^T P B is positive definite (r > 0, P >= 0). Fixed D <= 3: its closed-form inverse
    // (Eigen's cofactors; ~40 % of the recursion's time went to LLT's general triangular solves);
    // otherwise a Cholesky solve.
    Kk.noalias() = PB.transpose() * A;
    fk.noalias() = B.transpose() * p;
    if constexpr (D == Eigen::Dynamic) {
      llt.compute(S);
      llt.solveInPlace(Kk);
      llt.solveInPlace(fk);
    } else {
      const MatDD Sinv = S.inverse();
      Kk = Sinv * Kk;
      fk = Sinv * fk;
    }
    s.K.middleCols(k * n, n) = Kk;
    s.f.row(k) = fk.transpose();
    Acl = A;
    Acl.noalias() -= B * Kk;
    // Copied to fixed-size objects first: a product with the (strided, dynamic-size) row of m
    // or a Map of Q would take Eigen's general kernels again.
    Qk = targets.Q[static_cast<std::size_t>(k)];
    mk = targets.m.row(k).transpose();
    pn.noalias() = Qk * mk;
    pn.noalias() += Acl.transpose() * p;
    p = pn;
    Pn = Qk;
    Pn.noalias() += A.transpose() * (P * Acl);
    P = 0.5 * (Pn + Pn.transpose());  // symmetric in exact arithmetic; keep it so in floating point
  }
  x = x1;
  s.x.row(0) = x.transpose();
  for (Eigen::Index k = 0; k + 1 < T; ++k) {
    Kk = s.gain(k);
    u.noalias() = -Kk * x;
    u += s.f.row(k).transpose();
    xn.noalias() = A * x;
    xn.noalias() += B * u;
    x = xn;
    s.u.row(k) = u.transpose();
    s.x.row(k + 1) = x.transpose();
  }
}

template <int D>
void riccati_order(const IntegratorChain& chain, const LqtTargets& targets, double r,
                   const Eigen::Ref<const Eigen::VectorXd>& x1, LqtSolution& s) {
  switch (chain.order) {
    case 1:
      return riccati<D, D>(chain, targets, r, x1, s);
    case 2:
      return riccati<2 * D, D>(chain, targets, r, x1, s);
    default:
      return riccati<3 * D, D>(chain, targets, r, x1, s);
  }
}

}  // namespace

LqtSolution lqt(const IntegratorChain& chain, const LqtTargets& targets, double r,
                const Eigen::Ref<const Eigen::VectorXd>& x1) {
  check_problem(chain, targets, r, x1);
  const Eigen::Index N = chain.state_dim(), D = chain.dim, T = targets.m.rows();
  LqtSolution s;
  s.K.resize(D, (T - 1) * N);
  s.f.resize(T - 1, D);
  s.x.resize(T, N);
  s.u.resize(T - 1, D);
  switch (D) {
    case 2:
      riccati_order<2>(chain, targets, r, x1, s);
      break;
    case 3:
      riccati_order<3>(chain, targets, r, x1, s);
      break;
    default:
      riccati<Eigen::Dynamic, Eigen::Dynamic>(chain, targets, r, x1, s);
  }
  return s;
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
