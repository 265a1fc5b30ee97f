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

}  // namespace

LqtSolution lqt(const IntegratorChain& chain, const LqtTargets& targets, double r,
                const Eigen::Ref<const Eigen::VectorXd>& x1) {
  check_problem(chain, targets, r, x1);
  const Eigen::Index N = chain.state_dim(), D = chain.dim, T = targets.m.rows();
  const Eigen::MatrixXd& A = chain.A;
  const Eigen::MatrixXd& B = chain.B;
  LqtSolution s;
  s.K.resize(D, (T - 1) * N);
  s.f.resize(T - 1, D);
  // Value function V_k(x) = x^T P x - 2 p^T x + c, from V_T = (x - m_T)^T Q_T (x - m_T).
  Eigen::MatrixXd P = targets.Q[static_cast<std::size_t>(T - 1)];
  Eigen::VectorXd p = P * targets.m.row(T - 1).transpose();
  Eigen::MatrixXd PB(N, D), S(D, D), Acl(N, N), Pn(N, N), PAcl(N, N);
  Eigen::VectorXd pn(N), fk(D);
  Eigen::LLT<Eigen::MatrixXd> llt(D);
  for (Eigen::Index k = T - 2; k >= 0; --k) {
    PB.noalias() = P * B;
    S.noalias() = B.transpose() * PB;
    S.diagonal().array() += r;
    llt.compute(S);  // r I + B^T P B, positive definite since r > 0 and P >= 0
    auto Kk = s.K.middleCols(k * N, N);
    Kk.noalias() = PB.transpose() * A;
    llt.solveInPlace(Kk);
    fk.noalias() = B.transpose() * p;
    llt.solveInPlace(fk);
    s.f.row(k) = fk.transpose();
    Acl = A;
    Acl.noalias() -= B * Kk;
    const auto Qk = targets.Q[static_cast<std::size_t>(k)];
    pn.noalias() = Qk * targets.m.row(k).transpose();
    pn.noalias() += Acl.transpose() * p;
    p.swap(pn);
    PAcl.noalias() = P * Acl;
    Pn = Qk;
    Pn.noalias() += A.transpose() * PAcl;
    P = 0.5 * (Pn + Pn.transpose());  // symmetric in exact arithmetic; keep it so in floating point
  }
  s.x.resize(T, N);
  s.u.resize(T - 1, D);
  Eigen::VectorXd x = x1, u(D), xn(N);
  s.x.row(0) = x.transpose();
  for (Eigen::Index k = 0; k + 1 < T; ++k) {
    u.noalias() = -s.gain(k) * x;
    u += s.f.row(k).transpose();
    xn.noalias() = A * x;
    xn.noalias() += B * u;
    x.swap(xn);
    s.u.row(k) = u.transpose();
    s.x.row(k + 1) = x.transpose();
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
