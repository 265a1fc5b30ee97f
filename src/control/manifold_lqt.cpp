// Linear quadratic tracking on the manifold: the integrator chain in the tangent space at the
// current pose, the tracking problem solved again at every sample there (the targets are the GMR's
// means as Log maps and its precisions transported), the plant the geodesic integrator
// (include/tpgmm/control.hpp, docs/ALGORITHMS.md "Linear quadratic tracking on the manifold").

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "control_detail.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {

namespace {

// The GMR the controller tracks over the grid: its means (T × D) and precisions (d × d, in the
// tangent space at each mean).
struct Reference {
  Eigen::MatrixXd mean;
  Covariances precision;
};

// Row k of `ref`: the pose `mean` and the precision of `sigma` (d × d, tangent at the pose).
template <typename Mean, typename Sigma>
void reference_row(Eigen::Index k, const Mean& mean, const Sigma& sigma, Reference& ref) {
  const Eigen::Index d = sigma.rows();
  ref.mean.row(k) = mean;
  const Eigen::LLT<Eigen::MatrixXd> llt{Eigen::MatrixXd(sigma)};
  if (llt.info() != Eigen::Success) {
    throw NumericalError("lqt: the covariance at sample " + std::to_string(k + 1) +
                         " is not positive definite");
  }
  const Eigen::MatrixXd inv = llt.solve(Eigen::MatrixXd::Identity(d, d));
  ref.precision[static_cast<std::size_t>(k)] = 0.5 * (inv + inv.transpose());
}

// Rows from..T-1 of `ref` for the gmr target, from a reproduction whose row 0 is grid sample
// `first` (first <= from).
void reference_rows(const Trajectory& rep, Eigen::Index first, Eigen::Index from, Reference& ref) {
  for (Eigen::Index k = from; k < ref.mean.rows(); ++k) {
    reference_row(k, rep.mean.row(k - first), rep.sigma[static_cast<std::size_t>(k - first)], ref);
  }
}

// Rows from..T-1 of `ref` for the components target: at each sample the most likely product
// Gaussian (eq. 2, detail::most_likely) and its marginal on y, the pose of its mean and the
// tangent block of its covariance (time dropped). `frames(k)` are the frames at grid sample k,
// the products made once when they are constant.
template <class FramesAt>
void component_rows(const ManifoldModel& model, const Eigen::VectorXd& t, Eigen::Index from,
                    bool constant, FramesAt&& frames, Reference& ref) {
  const Eigen::Index D = model.dim(), d = model.tangent() - 1;
  std::vector<ManifoldGaussian> products;
  for (Eigen::Index k = from; k < ref.mean.rows(); ++k) {
    if (k == from || !constant) products = product_riemannian(model, frames(k));
    const ManifoldGaussian& g =
        products[static_cast<std::size_t>(detail::most_likely(model.priors(), products, t[k]))];
    reference_row(k, g.mu.tail(D).transpose(), g.sigma.bottomRightCorner(d, d), ref);
  }
}

Reference allocate_reference(Eigen::Index T, Eigen::Index D, Eigen::Index d) {
  Reference ref;
  ref.mean.resize(T, D);
  ref.precision.resize(static_cast<std::size_t>(T), d);
  return ref;
}

// [0; y]: StateSpace's maps act on [t; y] (time a Euclidean part, unused here).
Eigen::VectorXd with_time(const Eigen::Ref<const Eigen::VectorXd>& y) {
  Eigen::VectorXd v(y.size() + 1);
  v[0] = 0.0;
  v.tail(y.size()) = y;
  return v;
}

// The state (D + (n-1) d) checked: its size, finite, quaternion parts of unit norm within 1e-6
// (then normalised, so the maps see unit quaternions).
Eigen::VectorXd checked_state(const manifold::StateSpace& S, int order,
                              const Eigen::Ref<const Eigen::VectorXd>& state,
                              const std::string& where) {
  const Eigen::Index D = S.ambient() - 1, d = S.tangent() - 1, n = D + (order - 1) * d;
  if (state.size() != n) {
    throw InvalidInput(where + " has " + std::to_string(state.size()) + " values, expected " +
                       std::to_string(n) + " (the pose's " + std::to_string(D) + " and " +
                       std::to_string(order - 1) + " derivatives of " + std::to_string(d) + ")");
  }
  if (!state.allFinite()) throw InvalidInput(where + " is not finite");
  Eigen::VectorXd out = state;
  for (const auto& q : S.quaternion_parts()) {
    auto part = out.segment<4>(q.ambient - 1);
    const double norm = part.norm();
    if (std::abs(norm - 1.0) > 1e-6) {
      throw InvalidInput(where + ": the quaternion at entries " + std::to_string(q.ambient) + ".." +
                         std::to_string(q.ambient + 3) + " has norm " + number_text(norm) +
                         ", not 1");
    }
    part /= norm;
  }
  return out;
}

// The plant's step (control.hpp's manifold_step) with the state space made.
Eigen::VectorXd geodesic_step(const manifold::StateSpace& S, const IntegratorChain& chain,
                              const Eigen::Ref<const Eigen::VectorXd>& state,
                              const Eigen::Ref<const Eigen::VectorXd>& u) {
  const Eigen::Index D = S.ambient() - 1, d = chain.dim, N = chain.state_dim();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(N);
  x.tail(N - d) = state.tail(N - d);  // the derivatives; the pose is the tangent space's origin
  const Eigen::VectorXd xn = chain.A * x + chain.B * u;
  const Eigen::VectorXd y = with_time(state.head(D));
  Eigen::VectorXd yn(D + 1);
  S.exp(y, with_time(xn.head(d)), yn);
  const Eigen::MatrixXd G = S.transport(y, yn).bottomRightCorner(d, d);
  Eigen::VectorXd out(state.size());
  out.head(D) = yn.tail(D);
  for (Eigen::Index i = 1; i < chain.order; ++i) {
    out.segment(D + (i - 1) * d, d) = G * xn.segment(i * d, d);
  }
  return out;
}

// The law at sample k from `state`: the targets of samples k..T-1 in the tangent space at the pose
// y, shifted by c = Log_y(yhat_k) so that the state's position block is the tracking error -c,
// then the Riccati recursion from k. Writes law's row k (x; and u, f, K's block k when k < T-1);
// `targets` and `sol` are whole-grid workspaces.
void solve_at(const manifold::StateSpace& S, const IntegratorChain& chain, double r,
              const Reference& ref, Eigen::Index k, const Eigen::VectorXd& state,
              LqtTargets& targets, LqtSolution& sol, LqtSolution& law) {
  const Eigen::Index D = S.ambient() - 1, d = chain.dim, N = chain.state_dim();
  const Eigen::Index T = ref.mean.rows();
  const Eigen::VectorXd y = with_time(state.head(D));
  Eigen::VectorXd m(D + 1), u(d + 1);
  m[0] = 0.0;
  m.tail(D) = ref.mean.row(k).transpose();
  S.log(y, m, u);
  const Eigen::VectorXd c = u.tail(d);
  for (Eigen::Index j = k; j < T; ++j) {
    m.tail(D) = ref.mean.row(j).transpose();
    S.log(y, m, u);
    targets.m.row(j).head(d) = (u.tail(d) - c).transpose();
    // The precision at m_j moved to the tangent space at y: G Lambda G^T with G the transport,
    // block-diagonal (I on Euclidean parts, a rotation R on each quaternion part): rows then
    // columns of each quaternion block turned by R (lazy products: 3 × d blocks, where Eigen's
    // general product kernels were a fifth of the controller's time, perf).
    auto Q = targets.Q[static_cast<std::size_t>(j)].topLeftCorner(d, d);
    Q = ref.precision[static_cast<std::size_t>(j)];
    for (const auto& part : S.quaternion_parts()) {
      const Eigen::Matrix3d R =
          manifold::transport(m.segment<4>(part.ambient), y.segment<4>(part.ambient));
      const Eigen::Index o = part.tangent - 1;
      Q.middleRows(o, 3) = R.lazyProduct(Q.middleRows(o, 3)).eval();
      Q.middleCols(o, 3) = Q.middleCols(o, 3).lazyProduct(R.transpose()).eval();
    }
    Q = (0.5 * (Q + Q.transpose())).eval();
  }
  Eigen::VectorXd x(N);
  x.head(d) = -c;
  x.tail(N - d) = state.tail(N - d);
  detail::riccati_from(chain, targets, r, x, k, true, sol);
  law.x.row(k) = x.transpose();
  if (k + 1 < T) {
    law.K.middleCols(k * N, N) = sol.gain(k);
    law.f.row(k) = sol.f.row(k);
    law.u.row(k) = sol.u.row(k);
  }
}

// Whole-grid workspaces of the recursion (Q and m zero outside the blocks solve_at writes).
void allocate(const IntegratorChain& chain, Eigen::Index T, LqtTargets& targets, LqtSolution& s) {
  const Eigen::Index N = chain.state_dim(), d = chain.dim;
  targets.m = Eigen::MatrixXd::Zero(T, N);
  targets.Q.resize(static_cast<std::size_t>(T), N);
  targets.Q.block().setZero();
  s.K = Eigen::MatrixXd::Zero(d, (T - 1) * N);
  s.f = Eigen::MatrixXd::Zero(T - 1, d);
  s.x = Eigen::MatrixXd::Zero(T, N);
  s.u = Eigen::MatrixXd::Zero(T - 1, d);
}

IntegratorChain tangent_chain(const manifold::StateSpace& S, const LqtOptions& options,
                              const Eigen::Ref<const Eigen::VectorXd>& t,
                              const std::string& where) {
  options.validate();
  return integrator_chain(S.tangent() - 1, options.order, uniform_time_step(t, where));
}

}  // namespace

Eigen::VectorXd manifold_step(const Space& space, const IntegratorChain& chain,
                              const Eigen::Ref<const Eigen::VectorXd>& state,
                              const Eigen::Ref<const Eigen::VectorXd>& u) {
  const manifold::StateSpace S(space);
  if (chain.dim != S.tangent() - 1) {
    throw InvalidInput("manifold_step: the chain's dimension " + std::to_string(chain.dim) +
                       " is not the space's tangent dimension " + std::to_string(S.tangent() - 1));
  }
  if (u.size() != chain.dim || !u.allFinite()) {
    throw InvalidInput("manifold_step: the control must be " + std::to_string(chain.dim) +
                       " finite values");
  }
  // Checked, but stepped as given (not normalised again): a loop of ManifoldController::step and
  // manifold_step is simulate()'s, bit for bit.
  checked_state(S, chain.order, state, "manifold_step: state");
  return geodesic_step(S, chain, state, u);
}

ManifoldLqtSolution lqt(const ManifoldModel& model, const TaskParameters& frames,
                        const Eigen::Ref<const Eigen::VectorXd>& t, const LqtOptions& options,
                        const Eigen::VectorXd& start, Trajectory* reproduction) {
  const manifold::StateSpace S(model.space());
  const IntegratorChain chain = tangent_chain(S, options, t, "lqt");
  ReproduceOptions ro;
  ro.smooth = options.smooth;
  Trajectory rep = reproduce_riemannian(model, frames, t, ro);  // checks the model and frames
  const Eigen::Index T = t.size(), D = model.dim(), d = chain.dim;
  Reference ref = allocate_reference(T, D, d);
  if (options.target == LqtTarget::Gmr) {
    reference_rows(rep, 0, 0, ref);
  } else {
    bool constant = true;
    for (const auto& f : frames) constant = constant && f.is_constant();
    std::vector<Frame> at(frames.size());
    component_rows(
        model, t, 0, constant,
        [&](Eigen::Index k) {
          for (std::size_t j = 0; j < frames.size(); ++j) at[j] = frames[j].at(k);
          return at;
        },
        ref);
  }
  Eigen::VectorXd state = start;
  if (start.size() == 0) {
    state = Eigen::VectorXd::Zero(D + (options.order - 1) * d);
    state.head(D) = rep.mean.row(0).transpose();
  }
  state = checked_state(S, options.order, state, "lqt: start state");
  ManifoldLqtSolution out;
  out.pose.resize(T, D);
  out.state.resize(T, state.size());
  LqtTargets targets;
  LqtSolution sol;
  allocate(chain, T, targets, sol);
  allocate(chain, T, targets, out.law);
  for (Eigen::Index k = 0; k < T; ++k) {
    out.state.row(k) = state.transpose();
    out.pose.row(k) = state.head(D).transpose();
    // The law solved at the state as ManifoldController::step takes it (checked, normalised),
    // the plant stepped from the state as it is: simulate() without disturbances is this run bit
    // for bit.
    solve_at(S, chain, options.r, ref, k, checked_state(S, options.order, state, "lqt: state"),
             targets, sol, out.law);
    if (k + 1 < T) state = geodesic_step(S, chain, state, out.law.u.row(k).transpose());
  }
  if (reproduction != nullptr) *reproduction = std::move(rep);
  return out;
}

struct ManifoldController::Impl {
  ManifoldModel model;
  Eigen::VectorXd t;
  LqtOptions options;
  manifold::StateSpace S;
  IntegratorChain chain;
  std::vector<Frame> frames;  // those the reference was computed for
  Reference ref;
  LqtTargets targets;
  LqtSolution sol, law;
  Eigen::VectorXd u;
  std::size_t replans = 0;
  Impl(ManifoldModel m, Eigen::VectorXd times, LqtOptions o)
      : model(std::move(m)), t(std::move(times)), options(o), S(model.space()) {
    model.validate("controller: model");
    chain = tangent_chain(S, options, t, "controller");
    ref = allocate_reference(t.size(), model.dim(), chain.dim);
    allocate(chain, t.size(), targets, sol);
    allocate(chain, t.size(), targets, law);
    u = Eigen::VectorXd::Zero(chain.dim);
  }
};

ManifoldController::ManifoldController(ManifoldModel model, Eigen::VectorXd t, LqtOptions options)
    : p_(std::make_unique<Impl>(std::move(model), std::move(t), options)) {}
ManifoldController::~ManifoldController() = default;
ManifoldController::ManifoldController(ManifoldController&&) noexcept = default;
ManifoldController& ManifoldController::operator=(ManifoldController&&) noexcept = default;
const LqtSolution& ManifoldController::law() const { return p_->law; }
const IntegratorChain& ManifoldController::chain() const { return p_->chain; }
const Eigen::VectorXd& ManifoldController::times() const { return p_->t; }
const ManifoldModel& ManifoldController::model() const { return p_->model; }
std::size_t ManifoldController::replans() const { return p_->replans; }

const Eigen::VectorXd& ManifoldController::step(double t,
                                                const Eigen::Ref<const Eigen::VectorXd>& x,
                                                const std::vector<Frame>& frames) {
  Impl& c = *p_;
  if (!std::isfinite(t)) throw InvalidInput("controller: time is not finite");
  const Eigen::VectorXd state = checked_state(c.S, c.chain.order, x, "controller: state");
  const Eigen::Index T = c.t.size();
  const double pos = (t - c.t[0]) / c.chain.dt + 1e-6;  // as Controller::step
  const Eigen::Index k =
      pos < 0.0 ? 0 : std::min<Eigen::Index>(T - 1, static_cast<Eigen::Index>(std::floor(pos)));
  if (c.replans == 0 || (k < T - 1 && frames != c.frames)) {
    // The targets of these frames over the samples left: the GMR from smooth - 1 samples earlier
    // (the moving average at k reads them; reproduce_riemannian checks the frames), or the
    // components' products.
    TaskParameters tracks;
    for (const auto& f : frames) tracks.emplace_back(f);
    const Eigen::Index from = c.replans == 0 ? 0 : k;
    if (c.options.target == LqtTarget::Gmr) {
      const Eigen::Index first = std::max<Eigen::Index>(0, from - (c.options.smooth - 1));
      ReproduceOptions ro;
      ro.smooth = c.options.smooth;
      const Trajectory rep = reproduce_riemannian(c.model, tracks, c.t.tail(T - first), ro);
      reference_rows(rep, first, from, c.ref);
    } else {
      validate_task_parameters(tracks, c.model.dim(), c.model.frames(), T, "controller: frames");
      component_rows(
          c.model, c.t, from, true, [&](Eigen::Index) { return frames; }, c.ref);
    }
    c.frames = frames;
    ++c.replans;
  }
  if (k >= T - 1) {
    c.u.setZero();
    return c.u;
  }
  solve_at(c.S, c.chain, c.options.r, c.ref, k, state, c.targets, c.sol, c.law);
  c.u = c.law.u.row(k).transpose();
  return c.u;
}

Eigen::MatrixXd simulate(ManifoldController& controller, const TaskParameters& frames,
                         const Eigen::Ref<const Eigen::VectorXd>& start,
                         const std::vector<Push>& pushes, const std::vector<FrameMotion>& motions) {
  const manifold::StateSpace S(controller.model().space());
  const IntegratorChain& chain = controller.chain();
  const Eigen::VectorXd& t = controller.times();
  const Eigen::Index T = t.size(), D = S.ambient() - 1, d = chain.dim;
  Eigen::VectorXd state = checked_state(S, chain.order, start, "simulate: start state");
  for (const auto& p : pushes) {
    if (p.dy.size() != d) {
      throw InvalidInput("simulate: push has " + std::to_string(p.dy.size()) +
                         " values, expected " + std::to_string(d) +
                         " (a tangent vector: 3 per quaternion part)");
    }
    if (!p.dy.allFinite() || !std::isfinite(p.t)) {
      throw InvalidInput("simulate: push is not finite");
    }
  }
  for (const auto& f : frames) {
    if (!f.is_constant() && static_cast<Eigen::Index>(f.samples.size()) != T) {
      throw InvalidInput("simulate: a frame track has " + std::to_string(f.samples.size()) +
                         " samples, the time grid " + std::to_string(T));
    }
  }
  for (const auto& m : motions) {
    if (m.db.size() != D || !m.db.allFinite() || !std::isfinite(m.t0) || !std::isfinite(m.t1)) {
      throw InvalidInput("simulate: frame motion must have " + std::to_string(D) +
                         " finite offsets and finite times");
    }
    for (const auto& q : S.quaternion_parts()) {
      if (!m.db.segment<4>(q.ambient - 1).isZero(0.0)) {
        throw InvalidInput("simulate: a frame motion moves Euclidean parts only (entries " +
                           std::to_string(q.ambient) + ".." + std::to_string(q.ambient + 3) +
                           " are a quaternion part and must be 0)");
      }
    }
  }
  Eigen::MatrixXd executed(T, state.size());
  std::vector<bool> pushed(pushes.size(), false);
  std::vector<Frame> now;
  Eigen::VectorXd y(D + 1);
  for (Eigen::Index k = 0; k < T; ++k) {
    for (std::size_t p = 0; p < pushes.size(); ++p) {
      if (!pushed[p] && t[k] >= pushes[p].t) {
        // The pose moved along the push; the derivatives transported with it.
        const Eigen::VectorXd y0 = with_time(state.head(D));
        S.exp(y0, with_time(pushes[p].dy), y);
        const Eigen::MatrixXd G = S.transport(y0, y).bottomRightCorner(d, d);
        state.head(D) = y.tail(D);
        for (Eigen::Index i = 1; i < chain.order; ++i) {
          state.segment(D + (i - 1) * d, d) = G * state.segment(D + (i - 1) * d, d).eval();
        }
        pushed[p] = true;
      }
    }
    executed.row(k) = state.transpose();
    if (k + 1 == T) break;
    frames_at(frames, motions, t, k, now);
    const Eigen::VectorXd& u = controller.step(t[k], state, now);
    state = geodesic_step(S, chain, state, u);
  }
  return executed;
}

}  // namespace tpgmm
