#pragma once
// Linear quadratic tracking (LQT) over a chain of integrators: the learned skill as a controller
// (minimal intervention: stiff where Sigmahat is small, compliant where it is large).
// docs/ALGORITHMS.md "Linear quadratic tracking"; the problem is fixed in DESIGN.md:
//   state x_k = [y; y'; y''][:n] in R^(nD), x_{k+1} = A x_k + B u_k,
//   A = kron(A1, I_D), A1[i][j] = dt^(j-i)/(j-i)! (j >= i), B = kron(B1, I_D),
//   B1[n-1-i] = dt^(i+1)/(i+1)!,
//   minimise sum_{k=1..T} (x_k - m_k)^T Q_k (x_k - m_k) + sum_{k=1..T-1} r u_k^T u_k.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "tpgmm/frame.hpp"
#include "tpgmm/model.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm {

namespace detail {
struct ReplanWorkspace;
}

/// The discrete integrator chain of order n (1..3) in D dimensions with time step dt.
struct IntegratorChain {
  int order = 0;
  Eigen::Index dim = 0;  ///< D
  double dt = 0.0;
  Eigen::MatrixXd A;  ///< nD × nD
  Eigen::MatrixXd B;  ///< nD × D
  Eigen::Index state_dim() const { return order * dim; }
};

/// A and B as above. InvalidInput for an order outside 1..3, D < 1, dt not finite and positive.
IntegratorChain integrator_chain(Eigen::Index dim, int order, double dt);

/// The time step of a uniform grid t (T >= 2 samples, spacing equal within 1e-6 relative).
/// InvalidInput otherwise; `where` prefixes the message.
double uniform_time_step(const Eigen::Ref<const Eigen::VectorXd>& t, const std::string& where);

/// Tracking targets over the whole state: T means m_k (nD) and T symmetric positive
/// semi-definite weights Q_k (nD × nD).
struct LqtTargets {
  Eigen::MatrixXd m;  ///< T × nD, row k = m_k
  Covariances Q;      ///< T matrices nD × nD
  /// The default start [yhat_1; 0] of the builders below (empty for hand-made targets).
  Eigen::VectorXd start;
};

/// The targets of samples k..T-1 (0-based k < T), start left empty: the problem from sample k on,
/// whose backward recursion is the whole grid's from T down to k (so its gains are the whole
/// plan's K_j, f_j for j >= k). InvalidInput for k outside 0..T-1.
LqtTargets targets_from(const LqtTargets& targets, Eigen::Index k);

/// A solution: states, controls, and the time-varying feedback law u_k = -K_k x_k + f_k.
struct LqtSolution {
  Eigen::MatrixXd x;  ///< T × nD
  Eigen::MatrixXd u;  ///< (T-1) × D
  Eigen::MatrixXd K;  ///< D × ((T-1) nD): K_k = K.middleCols(k nD, nD)
  Eigen::MatrixXd f;  ///< (T-1) × D, row k = f_k
  auto gain(Eigen::Index k) const { return K.middleCols(k * x.cols(), x.cols()); }
};

/// Solves the tracking problem from x1 (nD) by the backward Riccati recursion, O(T):
///   P_T = Q_T, p_T = Q_T m_T;
///   K_k = (rI + B^T P_{k+1} B)^-1 B^T P_{k+1} A,  f_k = (rI + B^T P_{k+1} B)^-1 B^T p_{k+1},
///   P_k = Q_k + A^T P_{k+1} (A - B K_k),       p_k = Q_k m_k + (A - B K_k)^T p_{k+1};
/// then the forward pass u_k = -K_k x_k + f_k, x_{k+1} = A x_k + B u_k.
/// InvalidInput for r <= 0 or not finite, targets of the wrong shape or not finite, x1 of the
/// wrong size or not finite.
LqtSolution lqt(const IntegratorChain& chain, const LqtTargets& targets, double r,
                const Eigen::Ref<const Eigen::VectorXd>& x1);

/// The same optimum by the batch least squares over the stacked controls U ((T-1) D):
///   X = Sx x1 + Su U,  U = (Su^T Q Su + r I)^-1 Su^T Q (M - Sx x1),
/// O(T^3); the independent check of lqt(). Fills x and u only (K and f are left empty). If
/// x_covariance is not null it receives Su (Su^T Q Su + r I)^-1 Su^T ((T nD)²), the covariance of
/// the stacked states the batch form gives for stochastic sampling (as pbdlib's demo_MPC
/// family; scaled by the control noise).
LqtSolution lqt_batch(const IntegratorChain& chain, const LqtTargets& targets, double r,
                      const Eigen::Ref<const Eigen::VectorXd>& x1,
                      Eigen::MatrixXd* x_covariance = nullptr);

/// Product of P Gaussians N(mu_j, sigma_j) given in local frames j over a state of size n, with
/// frames acting on the state as x = A_j x_local + b_j (A_j n × n invertible):
///   Q = sum_j A_j^-T sigma_j^-1 A_j^-1,  m = Q^-1 sum_j A_j^-T sigma_j^-1 A_j^-1 (A_j mu_j + b_j).
/// The precision of the projected Gaussian N(A mu + b, A sigma A^T) is A^-T sigma^-1 A^-1 for
/// any invertible A; A sigma^-1 A^T equals it only when A is orthonormal.
void frame_product(const std::vector<Eigen::VectorXd>& mu,
                   const std::vector<Eigen::MatrixXd>& sigma, const std::vector<Frame>& frames,
                   Eigen::VectorXd& m, Eigen::MatrixXd& Q);

enum class LqtTarget {
  Gmr,         ///< m_k = [yhat_k; 0], Q_k = blockdiag(Sigmahat_k^-1, 0): track the reproduction
  Components,  ///< the product Gaussian q_k = argmax_i h_i(t_k) (eq. 2): y-marginal, zero on y',
               ///< y''
};
/// "gmr" / "components"; InvalidInput otherwise.
LqtTarget parse_lqt_target(const std::string& name);
const char* to_string(LqtTarget target);

struct LqtOptions {
  int order = 2;
  double r = 1e-3;
  LqtTarget target = LqtTarget::Gmr;
  int smooth = 1;  ///< the reproduction's moving-average window (ReproduceOptions::smooth)
  void validate() const;
};

/// `gmr` targets from a reproduction (mean and sigma, as reproduce() gives them) for order n.
/// NumericalError if a Sigmahat_k is not positive definite.
LqtTargets gmr_targets(const Trajectory& reproduction, int order);

/// The targets the options ask for, for `frames` (P tracks, constant or T samples) at times t.
/// `reproduction`, if not null, receives the GMR (with covariance) the targets and start come from.
LqtTargets lqt_targets(const Model& model, const TaskParameters& frames,
                       const Eigen::Ref<const Eigen::VectorXd>& t, const LqtOptions& options,
                       Trajectory* reproduction = nullptr);

/// lqt_targets, then lqt() from x1 (nD; empty = the default start [yhat_1; 0]).
LqtSolution lqt(const Model& model, const TaskParameters& frames,
                const Eigen::Ref<const Eigen::VectorXd>& t, const LqtOptions& options,
                const Eigen::VectorXd& x1 = {}, Trajectory* reproduction = nullptr);

/// Online execution on the time grid t: u = step(t, x, frames) at each control tick.
/// The gains are the finite-horizon ones of lqt() for the frames last seen (the feedback law is
/// optimal from any state, so a push is answered without replanning). The first call plans the
/// whole grid. When the frames differ from the last call's at sample k, the targets and the
/// backward recursion are recomputed for the new (constant) frames over the samples k..T-1 only:
/// the law there is the whole-grid plan's for those frames (it depends only on the targets from
/// k on), at a cost in proportion to the samples left; the components' Gaussians seen through the
/// frames that did not change are kept from the last re-plan, not transformed again. With
/// unchanged frames a tick is one D × nD product and allocates nothing.
class Controller {
 public:
  Controller(Model model, Eigen::VectorXd t, LqtOptions options = {});
  /// The control for time t (the grid sample k with t_k <= t < t_{k+1}; t before t_1 is sample
  /// 1) in state x (nD) under `frames` (P constant frames). Zero after the last control sample.
  /// InvalidInput for x of the wrong size or not finite, t not finite, bad frames.
  const Eigen::VectorXd& step(double t, const Eigen::Ref<const Eigen::VectorXd>& x,
                              const std::vector<Frame>& frames);
  /// The law in use at every sample: from the sample of the last re-plan on, lqt()'s for the
  /// current frames, with x, u the path it predicts from the state given at that re-plan; before
  /// it, the law that was run (the first plan's x, u start at the default start).
  const LqtSolution& plan() const { return plan_; }
  const LqtTargets& targets() const { return targets_; }
  const IntegratorChain& chain() const { return chain_; }
  const Eigen::VectorXd& times() const { return t_; }
  /// How many times the frames changed (replans, the first included).
  std::size_t replans() const { return replans_; }

 private:
  void replan(const std::vector<Frame>& frames, Eigen::Index k,
              const Eigen::Ref<const Eigen::VectorXd>& x);
  // What re-plans keep (src/control/control_detail.hpp): made at the first plan; a copy of the
  // controller starts with none (it is a cache: the next re-plan recomputes everything).
  struct Workspace {
    std::unique_ptr<detail::ReplanWorkspace> p;
    Workspace();
    ~Workspace();
    Workspace(const Workspace&);
    Workspace& operator=(const Workspace&);
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
  };
  Model model_;
  Eigen::VectorXd t_;
  LqtOptions options_;
  IntegratorChain chain_;
  std::vector<Frame> frames_;
  LqtTargets targets_;
  LqtSolution plan_;
  Eigen::VectorXd u_;
  std::size_t replans_ = 0;
  Workspace ws_;
};

/// A disturbance of a closed-loop run: dy (D) is added to the position at the first sample with
/// t_k >= t.
struct Push {
  double t = 0.0;
  Eigen::VectorXd dy;
};

/// A task parameter that moves during a run: frame `frame` (0-based) has its origin b displaced
/// by s(t_k) db, s rising linearly from 0 at t_k = t0 to 1 at t_k = t1 and held at 1 after;
/// t1 <= t0 is a step at t0 (s = 1 from the first sample with t_k >= t0).
struct FrameMotion {
  std::size_t frame = 0;
  double t0 = 0.0, t1 = 0.0;
  Eigen::VectorXd db;
  /// s(t) as above.
  double fraction(double t) const;
};

/// The frames seen at sample k of a closed-loop run: `frames` (P tracks, constant or T samples)
/// at k with every motion's displacement at t_k added to its frame's origin. `out` is resized.
void frames_at(const TaskParameters& frames, const std::vector<FrameMotion>& motions,
               const Eigen::VectorXd& t, Eigen::Index k, std::vector<Frame>& out);

/// Runs `controller` in closed loop on its integrator chain over its time grid, from x1 (nD):
/// at each sample k the pushes due are added to the position, the state is recorded, and
/// x_{k+1} = A x_k + B controller.step(t_k, x_k, frames_at(k)). Returns the visited states
/// (T × nD). Without pushes or motions the run is the plan of lqt() from x1 (the same law).
/// InvalidInput for x1, a push or a motion of the wrong size or not finite, a motion's frame out
/// of range, and for frames the controller rejects.
Eigen::MatrixXd simulate(Controller& controller, const TaskParameters& frames,
                         const Eigen::Ref<const Eigen::VectorXd>& x1,
                         const std::vector<Push>& pushes = {},
                         const std::vector<FrameMotion>& motions = {});

// ---- On the manifold: a riemannian skill as a controller ----
//
// The integrator chain acts in tangent spaces (docs/ALGORITHMS.md "Linear quadratic tracking on
// the manifold"). A state of order n is the pose y (D ambient entries, quaternion parts unit) and
// its n - 1 derivatives, tangent vectors at y (d entries each): [y; y'; y''][: D + (n-1) d]. The
// plant is the geodesic integrator: in the tangent space at y the chain's step x' = A [0; y'; y'']
// + B u, then y <- Exp_y(x'[position]) and the derivatives transported from y to the new pose. At
// every sample k the controller solves the tracking problem from k to T again in the tangent space
// at the current pose y_k (as pbdlib's demo_Riemannian_S2_batchLQR01 recomputes it online): the
// targets are the GMR's means (or the components target's products) as Log_{y_k}(yhat_j) and its
// precisions transported from yhat_j to y_k, and it applies the first control of that plan. On
// Euclidean parts Log, Exp and the transport are y - m, m + u and the identity, so there this is
// the Euclidean controller exactly (the problem is the same shifted by a constant, and the law from
// k of a fixed-horizon problem is the whole-grid plan's).

/// A run of the manifold controller. In `law`, x (T × nd) is the state at sample k written in the
/// tangent space at y_k: [-Log_{y_k}(m_k); y'_k; y''_k][: nd] with m_k the target's pose at k (the
/// GMR's yhat_k, or the chosen product's mean), so its position block is the tracking error
/// (y_k - m_k on Euclidean parts); u ((T-1) × d) is the control applied at y_k; K and f are the
/// law solved at k, u_k = -K_k x_k + f_k, in the same tangent space.
struct ManifoldLqtSolution {
  Eigen::MatrixXd pose;   ///< T × D: the poses y_k (quaternion parts of unit norm)
  Eigen::MatrixXd state;  ///< T × (D + (n-1) d): [y_k; y'_k; ...] as the plant holds it
  LqtSolution law;
};

/// The targets as LqtOptions::target says: the GMR (gmr), or at each sample the most likely
/// product Gaussian's marginal on y (components: the pose of its mean, the tangent block of its
/// covariance), transported to the pose each time as above. `start` (D + (n-1) d; empty =
/// [yhat_1; 0], the GMR's first pose) is checked: finite, quaternion parts of unit norm within
/// 1e-6 (then normalised). `reproduction`, if not null, receives the GMR. NumericalError if a
/// target's covariance is not positive definite.
ManifoldLqtSolution lqt(const ManifoldModel& model, const TaskParameters& frames,
                        const Eigen::Ref<const Eigen::VectorXd>& t, const LqtOptions& options,
                        const Eigen::VectorXd& start = {}, Trajectory* reproduction = nullptr);

/// The online form: u = step(t, state, frames) at each control tick, the law of lqt() above at the
/// state given, with the GMR of the frames last seen (recomputed over the samples left when they
/// change, from smooth - 1 samples earlier as Controller does).
class ManifoldController {
 public:
  ManifoldController(ManifoldModel model, Eigen::VectorXd t, LqtOptions options = {});
  ~ManifoldController();
  ManifoldController(ManifoldController&&) noexcept;
  ManifoldController& operator=(ManifoldController&&) noexcept;
  /// The control (d, a tangent vector at the state's pose) for time t (the grid sample as
  /// Controller::step) in `state` (D + (n-1) d) under `frames` (P constant frames). Zero after
  /// the last control sample. InvalidInput for a state of the wrong size, not finite or with a
  /// quaternion part not of unit norm (1e-6), t not finite, bad frames.
  const Eigen::VectorXd& step(double t, const Eigen::Ref<const Eigen::VectorXd>& state,
                              const std::vector<Frame>& frames);
  /// The law solved at the last step's sample (row k of x, u, f and K's block k filled).
  const LqtSolution& law() const;
  const IntegratorChain& chain() const;  ///< over the tangent dimension d
  const Eigen::VectorXd& times() const;
  const ManifoldModel& model() const;
  std::size_t replans() const;  ///< how many times the GMR was computed (the first included)

 private:
  struct Impl;
  std::unique_ptr<Impl> p_;
};

/// The plant's step: from `state` (D + (n-1) d) with control u (d, tangent at the pose) on
/// `chain` (tangent dimension d), the next state, as above. The state is checked as
/// ManifoldController::step checks it and stepped as given, so a loop of step() and
/// manifold_step() is simulate() without disturbances bit for bit.
Eigen::VectorXd manifold_step(const Space& space, const IntegratorChain& chain,
                              const Eigen::Ref<const Eigen::VectorXd>& state,
                              const Eigen::Ref<const Eigen::VectorXd>& u);

/// Runs `controller` in closed loop on the geodesic integrator from `start` (D + (n-1) d): at each
/// sample the pushes due move the pose, y <- Exp_y(dy) with dy a tangent vector at y (d entries:
/// on a quaternion part u of Log's convention, a rotation by 2|u| about u), then
/// state_{k+1} = manifold_step(state_k, controller.step(t_k, state_k, frames_at(k))). A frame
/// motion moves Euclidean parts of an origin only (its entries on quaternion parts must be 0).
/// Returns the states visited (T × (D + (n-1) d)). Without pushes or motions the run is lqt()'s.
Eigen::MatrixXd simulate(ManifoldController& controller, const TaskParameters& frames,
                         const Eigen::Ref<const Eigen::VectorXd>& start,
                         const std::vector<Push>& pushes = {},
                         const std::vector<FrameMotion>& motions = {});

}  // namespace tpgmm
