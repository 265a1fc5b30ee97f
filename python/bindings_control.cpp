// Linear quadratic tracking (include/tpgmm/control.hpp, docs/ALGORITHMS.md "Linear quadratic
// tracking"): integrator_chain, lqt_targets, lqt (from a skill), lqt_solve (any targets), the
// LqtSolution they return and the online Controller.

#include <mutex>

#include "bindings.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm::python {

namespace {

std::string type_name(py::handle h) { return py::str(py::type::handle_of(h).attr("__name__")); }

// The model of a Model or a (euclidean) Skill; the object `h` keeps it alive.
const Model& euclidean_model(py::handle h, const std::string& where) {
  if (py::isinstance<Skill>(h)) return h.cast<const Skill&>().model;
  if (py::isinstance<Model>(h)) return h.cast<const Model&>();
  throw InvalidInput(where + ": model must be a Model or a Skill (geometry euclidean), got " +
                     type_name(h) +
                     "; this form is Euclidean only (a riemannian skill: lqt() or "
                     "ManifoldController)");
}

LqtOptions lqt_options(int order, double r, const std::string& target, int smooth) {
  LqtOptions o;
  o.order = order;
  o.r = r;
  o.target = parse_lqt_target(target);
  o.smooth = smooth;
  o.validate();
  return o;
}

// x0 as the tool's --x0 takes it: None (the default start [yhat_1; 0]), D positions (zero
// derivatives) or the whole state of order x D values.
Eigen::VectorXd start_from(const py::object& x0, Eigen::Index D, int order,
                           const std::string& where) {
  if (x0.is_none()) return {};
  const Eigen::VectorXd v = to_vector(x0, where + ": x0");
  const Eigen::Index N = order * D;
  if (v.size() != D && v.size() != N) {
    throw InvalidInput(where + ": x0 (the start state) has " + std::to_string(v.size()) +
                       " values, expected " + std::to_string(D) + " (positions) or " +
                       std::to_string(N) + " (the state, order " + std::to_string(order) +
                       " x dim " + std::to_string(D) + ")");
  }
  if (!v.allFinite()) throw InvalidInput(where + ": x0 (the start state) is not finite");
  Eigen::VectorXd x = Eigen::VectorXd::Zero(N);
  x.head(v.size()) = v;
  return x;
}

// T matrices n x n from a 3-D array-like (T x n x n).
Covariances to_stack(py::handle h, const std::string& what) {
  using Array = py::array_t<double, py::array::forcecast>;
  const Array a = Array::ensure(h);
  if (!a || a.ndim() != 3 || a.shape(1) != a.shape(2)) {
    throw InvalidInput(what + " must be a 3-D array (T x n x n), got " +
                       (a ? std::to_string(a.ndim()) + "-D array" : type_name(h)));
  }
  Covariances out(static_cast<std::size_t>(a.shape(0)), a.shape(1));
  const auto v = a.unchecked<3>();
  for (py::ssize_t k = 0; k < a.shape(0); ++k) {
    auto Qk = out[static_cast<std::size_t>(k)];
    for (py::ssize_t r = 0; r < a.shape(1); ++r)
      for (py::ssize_t c = 0; c < a.shape(2); ++c) Qk(r, c) = v(k, r, c);
  }
  return out;
}

py::array_t<double> from_stack(const Covariances& s) {
  const auto T = static_cast<py::ssize_t>(s.size());
  const py::ssize_t n = s.dim();
  py::array_t<double> out({T, n, n});
  auto o = out.mutable_unchecked<3>();
  for (py::ssize_t k = 0; k < T; ++k)
    for (py::ssize_t r = 0; r < n; ++r)
      for (py::ssize_t c = 0; c < n; ++c) o(k, r, c) = s[static_cast<std::size_t>(k)](r, c);
  return out;
}

// What lqt, lqt_solve and Controller.plan return.
struct PySolution {
  py::object x, u, K, f, mean = py::none(), sigma = py::none(), x_cov = py::none();
  py::object target = py::none();
  py::object pose = py::none(), state = py::none();  // a riemannian skill's run
  std::string geometry = "euclidean";
  double dt = 0.0, r = 0.0;
  int order = 0;
};

PySolution to_python(const LqtSolution& s, const IntegratorChain& chain, double r) {
  PySolution out;
  out.x = py::cast(s.x);
  out.u = py::cast(s.u);
  const py::ssize_t N = s.x.cols(), D = chain.dim, T1 = s.u.rows();
  if (s.K.size() != 0) {  // the batch form has no feedback law
    py::array_t<double> K({T1, D, N});
    auto o = K.mutable_unchecked<3>();
    for (py::ssize_t k = 0; k < T1; ++k)
      for (py::ssize_t i = 0; i < D; ++i)
        for (py::ssize_t j = 0; j < N; ++j) o(k, i, j) = s.K(i, k * N + j);
    out.K = std::move(K);
    out.f = py::cast(s.f);
  } else {
    out.K = py::none();
    out.f = py::none();
  }
  out.dt = chain.dt;
  out.r = r;
  out.order = chain.order;
  return out;
}

// Controller with a lock: step runs without the GIL, so two Python threads stepping the same
// controller must not interleave (its plan is state).
struct PyController {
  PyController(Model model, Eigen::VectorXd t, const LqtOptions& o)
      : ctl(std::move(model), std::move(t), o), options(o) {}
  Controller ctl;
  LqtOptions options;
  std::mutex mutex;
};

// ManifoldController with a lock, as PyController.
struct PyManifoldController {
  PyManifoldController(ManifoldModel model, Eigen::VectorXd t, const LqtOptions& o)
      : ctl(std::move(model), std::move(t), o), options(o) {}
  ManifoldController ctl;
  LqtOptions options;
  std::mutex mutex;
};

// The model of a RiemannianSkill or a ManifoldModel; the object `h` keeps it alive.
const ManifoldModel& manifold_model(py::handle h, const std::string& where) {
  if (py::isinstance<RiemannianSkill>(h)) return h.cast<const RiemannianSkill&>().model;
  if (py::isinstance<ManifoldModel>(h)) return h.cast<const ManifoldModel&>();
  throw InvalidInput(where + ": model must be a RiemannianSkill or a ManifoldModel, got " +
                     type_name(h) + "; a euclidean skill's online controller is Controller");
}

std::vector<Frame> constant_frames(const py::object& frames, const std::string& where) {
  const TaskParameters tracks = to_task_parameters(frames, where);
  std::vector<Frame> out;
  out.reserve(tracks.size());
  for (std::size_t j = 0; j < tracks.size(); ++j) {
    if (!tracks[j].is_constant()) {
      throw InvalidInput(where + " frame " + std::to_string(j + 1) +
                         ": expected one frame now (a Frame or an (A, b) pair), got " +
                         std::to_string(tracks[j].samples.size()) + " per-sample frames");
    }
    out.push_back(tracks[j].samples.front());
  }
  return out;
}

constexpr const char* kSolutionDoc =
    "A linear quadratic tracking solution over the integrator chain x_{k+1} = A x_k + B u_k\n"
    "(state x = [y; y'; y''][:order], position block first):\n"
    "  x (T x nD) the states from x_1, u (T-1 x D) the controls,\n"
    "  K (T-1 x D x nD) the gains and f (T-1 x D) the feed-forward terms of the law\n"
    "  u_k = -K[k] @ x_k + f[k] (None from the batch form),\n"
    "  dt, order, r; target ('gmr' / 'components', None for hand-made targets);\n"
    "  mean (T x D) and sigma (T x D x D): the GMR reproduction the targets came from (None\n"
    "  for hand-made targets and a Controller's plan);\n"
    "  x_cov ((T nD) x (T nD)): the batch form's covariance Su (Su^T Q Su + r I)^-1 Su^T of the\n"
    "  stacked states (lqt_solve(..., batch=True) only, else None).";

}  // namespace

void init_control(py::module_& m) {
  py::class_<PySolution>(m, "LqtSolution", kSolutionDoc)
      .def_readonly("x", &PySolution::x, "states, T x nD")
      .def_readonly("u", &PySolution::u, "controls, (T-1) x D")
      .def_readonly("K", &PySolution::K, "gains, (T-1) x D x nD (None from the batch form)")
      .def_readonly("f", &PySolution::f, "feed-forward, (T-1) x D (None from the batch form)")
      .def_readonly("dt", &PySolution::dt, "time step t_2 - t_1")
      .def_readonly("order", &PySolution::order, "integrators per dimension (1..3)")
      .def_readonly("r", &PySolution::r, "control cost (R = r I)")
      .def_readonly("target", &PySolution::target, "'gmr', 'components' or None")
      .def_readonly("mean", &PySolution::mean, "the GMR mean, T x D (or None)")
      .def_readonly("sigma", &PySolution::sigma, "the GMR covariance, T x D x D (or None)")
      .def_readonly("x_cov", &PySolution::x_cov, "the batch form's state covariance (or None)")
      .def_readonly("geometry", &PySolution::geometry,
                    "'euclidean', or 'riemannian' for a riemannian skill's run on the manifold")
      .def_readonly("pose", &PySolution::pose,
                    "a riemannian run's poses, T x D (unit quaternions); None otherwise")
      .def_readonly("state", &PySolution::state,
                    "a riemannian run's states as the plant holds them, T x (D + (n-1) d): the "
                    "pose and its derivatives as tangent vectors at it; None otherwise")
      .def("__repr__", [](const PySolution& s) {
        const auto shape = [](const py::object& a) {
          return std::string(py::str(a.attr("shape")));
        };
        return "LqtSolution(x=" + shape(s.x) + ", u=" + shape(s.u) +
               ", order=" + std::to_string(s.order) +
               ", dt=" + std::string(py::repr(py::float_(s.dt))) + ")";
      });

  m.def(
      "integrator_chain",
      [](Eigen::Index dim, int order, double dt) {
        const IntegratorChain c = integrator_chain(dim, order, dt);
        return py::make_tuple(py::cast(c.A), py::cast(c.B));
      },
      py::arg("dim"), py::arg("order"), py::arg("dt"),
      "The discrete chain of `order` (1..3) integrators per dimension in `dim` dimensions with\n"
      "time step dt: returns (A (nD x nD), B (nD x D)), n = order, x_{k+1} = A x_k + B u_k,\n"
      "A = kron(A1, I_D) with A1[i][j] = dt^(j-i)/(j-i)! (j >= i), B = kron(B1, I_D) with\n"
      "B1[n-1-i] = dt^(i+1)/(i+1)! (DESIGN.md). InvalidInput for an order outside 1..3, dim < 1,\n"
      "dt not finite and positive.");

  const LqtOptions d;
  m.def(
      "lqt_targets",
      [](const py::object& model, const py::object& frames, const py::object& t, int order,
         const std::string& target, int smooth) {
        const Model& mo = euclidean_model(model, "lqt_targets");
        const LqtOptions o = lqt_options(order, LqtOptions().r, target, smooth);  // r unused
        const TaskParameters tp = to_task_parameters(frames, "lqt_targets");
        const Eigen::VectorXd tv = to_vector(t, "lqt_targets: t");
        LqtTargets out;
        {
          py::gil_scoped_release nogil;
          out = lqt_targets(mo, tp, tv, o);
        }
        return py::make_tuple(py::cast(std::move(out.m)), from_stack(out.Q),
                              py::cast(std::move(out.start)));
      },
      py::arg("model"), py::arg("frames"), py::arg("t"), py::kw_only(), py::arg("order") = d.order,
      py::arg("target") = to_string(d.target), py::arg("smooth") = d.smooth,
      "The tracking targets lqt() uses for a skill: returns (m (T x nD), Q (T x nD x nD),\n"
      "start (nD)). target 'gmr': m_k = [yhat_k; 0], Q_k = blockdiag(Sigmahat_k^-1, 0) from the\n"
      "reproduction (smooth as reproduce's); 'components': the product Gaussian (eq. 2) of the\n"
      "most likely component q_k = argmax_i h_i(t_k) on the position block. start = [yhat_1; 0].");

  m.def(
      "lqt",
      [](const py::object& model, const py::object& frames, const py::object& t, int order,
         double r, const std::string& target, int smooth, const py::object& x0) {
        const LqtOptions o = lqt_options(order, r, target, smooth);
        const TaskParameters tp = to_task_parameters(frames, "lqt");
        const Eigen::VectorXd tv = to_vector(t, "lqt: t");
        if (py::isinstance<RiemannianSkill>(model) || py::isinstance<ManifoldModel>(model)) {
          // On the manifold (control.hpp, "On the manifold"): x, u, K, f in the tangent space at
          // each pose, the poses and the plant's states beside them.
          const ManifoldModel& mm = py::isinstance<RiemannianSkill>(model)
                                        ? model.cast<const RiemannianSkill&>().model
                                        : model.cast<const ManifoldModel&>();
          Eigen::VectorXd x1 =
              x0.is_none() ? Eigen::VectorXd() : to_vector(x0, "lqt: x0 (the start state)");
          if (x1.size() == mm.dim() && order > 1) {  // the pose only: derivatives 0, as --x0
            const Eigen::VectorXd pose = x1;
            x1 = Eigen::VectorXd::Zero(mm.dim() + (order - 1) * mm.space().tangent_dim());
            x1.head(pose.size()) = pose;
          }
          ManifoldLqtSolution s;
          Trajectory rep;
          {
            py::gil_scoped_release nogil;
            s = lqt(mm, tp, tv, o, x1, &rep);
          }
          const IntegratorChain chain =
              integrator_chain(mm.space().tangent_dim(), order, tv[1] - tv[0]);
          PySolution out = to_python(s.law, chain, r);
          out.target = py::str(to_string(o.target));
          out.geometry = "riemannian";
          out.pose = py::cast(s.pose);
          out.state = py::cast(s.state);
          const py::tuple gmr = reproduction_tuple(std::move(rep), mm.space().tangent_dim(), true);
          out.mean = gmr[0];
          out.sigma = gmr[1];
          return out;
        }
        const Model& mo = euclidean_model(model, "lqt");
        const Eigen::VectorXd x1 = start_from(x0, mo.dim(), order, "lqt");
        LqtSolution s;
        Trajectory rep;
        {
          py::gil_scoped_release nogil;
          s = lqt(mo, tp, tv, o, x1, &rep);
        }
        // The chain lqt() solved over (t has passed its checks): its dt is t_2 - t_1.
        const IntegratorChain chain = integrator_chain(mo.dim(), order, tv[1] - tv[0]);
        PySolution out = to_python(s, chain, r);
        out.target = py::str(to_string(o.target));
        const py::tuple gmr = reproduction_tuple(std::move(rep), mo.dim(), true);
        out.mean = gmr[0];
        out.sigma = gmr[1];
        return out;
      },
      py::arg("model"), py::arg("frames"), py::arg("t"), py::kw_only(), py::arg("order") = d.order,
      py::arg("r") = d.r, py::arg("target") = to_string(d.target), py::arg("smooth") = d.smooth,
      py::arg("x0") = py::none(),
      (std::string(
           "Linear quadratic tracking of a skill for task parameters `frames` at times `t`: the\n"
           "skill as a controller over a chain of `order` integrators per dimension (1 velocity,\n"
           "2 acceleration, 3 jerk control), minimising\n"
           "  sum_k (x_k - m_k)^T Q_k (x_k - m_k) + r sum_k u_k^T u_k\n"
           "by the backward Riccati recursion (O(T)), as `tpgmm reproduce --controller lqt`.\n\n"
           "model: a Model or a Skill, or a RiemannianSkill or ManifoldModel: then the chain\n"
           "    acts in the tangent space at the pose, the problem solved again at every sample\n"
           "    there (x, u, K, f in that tangent space; x's position block the error to the\n"
           "    target; the solution's pose (T x D) and state the run; x0 the pose, D values, or\n"
           "    the pose and its derivatives, D + (order - 1) d).\n"
           "frames: as reproduce's (a list of P entries, each a Frame, an (A, b) pair, a list of\n"
           "    T of those or stacked arrays A (T x D x D), b (T x D)).\n"
           "t: T >= 2 uniform time samples (spacing equal within 1e-6 relative); dt = t[1] - "
           "t[0].\n"
           "target: 'gmr' (track the reproduction: mean with precision Sigmahat^-1, zero weight\n"
           "    on the derivatives) or 'components' (the most likely product Gaussian).\n"
           "smooth: the reproduction's moving average (1 = none). r > 0: control cost.\n"
           "x0: the start state: None ([yhat_1; 0]), D positions (derivatives 0) or nD values.\n\n"
           "Returns an LqtSolution: x (T x nD), u (T-1 x D), K (T-1 x D x nD), f (T-1 x D) with\n"
           "u_k = -K[k] @ x_k + f[k] and x_{k+1} = A x_k + B u_k (integrator_chain), dt, and the\n"
           "GMR reproduction mean (T x D), sigma (T x D x D) the targets came from.\n"
           "Bad input (r <= 0 or not finite, order outside 1..3, a non-uniform or too short\n"
           "grid, x0 of the wrong size, ...) raises InvalidInput.\n\n") +
       kSolutionDoc)
          .c_str());

  m.def(
      "lqt_solve",
      [](const py::object& m_in, const py::object& Q_in, const py::object& x0, int order, double dt,
         double r, bool batch) {
        LqtTargets targets;
        targets.m = to_matrix(m_in, "lqt_solve: m");
        targets.Q = to_stack(Q_in, "lqt_solve: Q");
        const Eigen::Index N = targets.m.cols();
        IntegratorChain chain = integrator_chain(1, order, dt);  // the library checks order, dt
        if (N == 0 || N % order != 0) {
          throw InvalidInput("lqt_solve: m has " + std::to_string(N) +
                             " columns, not a positive multiple of order " + std::to_string(order) +
                             " (the state is order x D)");
        }
        chain = integrator_chain(N / order, order, dt);
        const Eigen::VectorXd x1 = to_vector(x0, "lqt_solve: x0");
        LqtSolution s;
        Eigen::MatrixXd cov;
        {
          py::gil_scoped_release nogil;
          s = batch ? lqt_batch(chain, targets, r, x1, &cov) : lqt(chain, targets, r, x1);
        }
        PySolution out = to_python(s, chain, r);
        if (batch) out.x_cov = py::cast(std::move(cov));
        return out;
      },
      py::arg("m"), py::arg("Q"), py::arg("x0"), py::kw_only(), py::arg("order"), py::arg("dt"),
      py::arg("r") = d.r, py::arg("batch") = false,
      "Linear quadratic tracking of any targets: minimises\n"
      "  sum_{k=1..T} (x_k - m_k)^T Q_k (x_k - m_k) + r sum_{k=1..T-1} u_k^T u_k\n"
      "over the integrator chain of `order` with time step dt (integrator_chain(D, order, dt),\n"
      "D = nD / order) from x_1 = x0.\n\n"
      "m: T x nD target means; Q: T x nD x nD symmetric positive semi-definite weights (over\n"
      "the whole state, derivatives included); x0: nD.\n"
      "batch=False: the backward Riccati recursion (O(T)), with the law K, f. batch=True: the\n"
      "batch least squares over the stacked controls (O(T^3); the independent check), x and u\n"
      "only, and x_cov = Su (Su^T Q Su + r I)^-1 Su^T (for stochastic sampling, scaled by the\n"
      "control noise). Returns an LqtSolution (mean, sigma and target None).");

  py::class_<PyController>(
      m, "Controller",
      "Online execution of the linear quadratic tracking on the time grid t:\n"
      "u = controller.step(t, x, frames) at each control tick.\n\n"
      "The law is the finite-horizon u_k = -K_k x + f_k of lqt() for the frames last seen: a\n"
      "push is answered by the feedback without replanning. When the frames differ from the\n"
      "last call's (a moving object) at sample k, the targets and the backward recursion are\n"
      "recomputed for the new frames, held constant, over the samples k..T-1 (the whole-grid\n"
      "plan's law there, at a cost in proportion to what is left; counted in `replans`).")
      .def(py::init([](const py::object& model, const py::object& t, int order, double r,
                       const std::string& target, int smooth) {
             const Model& mo = euclidean_model(model, "Controller");
             return std::make_unique<PyController>(mo, to_vector(t, "Controller: t"),
                                                   lqt_options(order, r, target, smooth));
           }),
           py::arg("model"), py::arg("t"), py::kw_only(), py::arg("order") = d.order,
           py::arg("r") = d.r, py::arg("target") = to_string(d.target),
           py::arg("smooth") = d.smooth,
           "Controller(model, t, *, order=2, r=1e-3, target='gmr', smooth=1)\n\n"
           "model: a Model or a Skill (euclidean, copied); t: T >= 2 uniform time samples; the\n"
           "options as lqt()'s. InvalidInput for bad options or a bad grid.")
      .def(
          "step",
          [](PyController& c, double t, const py::object& x, const py::object& frames) {
            const Eigen::VectorXd xv = to_vector(x, "Controller.step: x");
            const std::vector<Frame> fr = constant_frames(frames, "Controller.step: frames");
            Eigen::VectorXd u;
            {
              py::gil_scoped_release nogil;
              const std::lock_guard<std::mutex> lock(c.mutex);
              u = c.ctl.step(t, xv, fr);
            }
            return u;
          },
          py::arg("t"), py::arg("x"), py::arg("frames"),
          "The control u (D) for time t in state x (nD = order x D, [y; y'; y''][:order]) under\n"
          "`frames`: P frames as they are now, each a Frame or an (A, b) pair. The grid sample k\n"
          "with t_k <= t < t_{k+1} (t before t_1: the first), u = -K_k x + f_k; zero after the\n"
          "last control sample. Frames unlike the last call's re-plan first. InvalidInput for x\n"
          "of the wrong size or not finite, t not finite, bad frames.")
      .def_property_readonly(
          "plan",
          [](PyController& c) -> py::object {
            const std::lock_guard<std::mutex> lock(c.mutex);
            if (c.ctl.replans() == 0) return py::none();
            PySolution s = to_python(c.ctl.plan(), c.ctl.chain(), c.options.r);
            s.target = py::str(to_string(c.options.target));
            return py::cast(std::move(s));
          },
          "The law in use (x, u, K, f, dt; mean and sigma None): from the sample of the last\n"
          "re-plan on, lqt()'s for the current frames, x and u predicted from the state given\n"
          "there; before it, the law that was run (the first plan from [yhat_1; 0]). None before\n"
          "the first step.")
      .def_property_readonly(
          "replans",
          [](PyController& c) {
            const std::lock_guard<std::mutex> lock(c.mutex);
            return c.ctl.replans();
          },
          "how many times the frames changed (the first step included)")
      .def_property_readonly(
          "A", [](const PyController& c) { return c.ctl.chain().A; }, "the chain's A, nD x nD")
      .def_property_readonly(
          "B", [](const PyController& c) { return c.ctl.chain().B; }, "the chain's B, nD x D")
      .def_property_readonly(
          "dt", [](const PyController& c) { return c.ctl.chain().dt; }, "the grid's time step")
      .def_property_readonly(
          "order", [](const PyController& c) { return c.ctl.chain().order; },
          "integrators per dimension");

  py::class_<PyManifoldController>(
      m, "ManifoldController",
      "The online controller of a riemannian skill (control.hpp, 'On the manifold'):\n"
      "u = controller.step(t, state, frames) at each control tick, the law lqt() of a\n"
      "riemannian skill applies: the tracking problem from the tick's sample to the end solved\n"
      "again in the tangent space at the state's pose. A state is the pose (D, unit\n"
      "quaternions) and its order - 1 derivatives as tangent vectors at it: D + (order-1) d\n"
      "values. plant_step(state, u) is the geodesic integrator the controller is made for.")
      .def(py::init([](const py::object& model, const py::object& t, int order, double r,
                       const std::string& target, int smooth) {
             const ManifoldModel& mo = manifold_model(model, "ManifoldController");
             return std::make_unique<PyManifoldController>(
                 mo, to_vector(t, "ManifoldController: t"), lqt_options(order, r, target, smooth));
           }),
           py::arg("model"), py::arg("t"), py::kw_only(), py::arg("order") = d.order,
           py::arg("r") = d.r, py::arg("target") = to_string(d.target),
           py::arg("smooth") = d.smooth,
           "ManifoldController(model, t, *, order=2, r=1e-3, target='gmr', smooth=1)\n\n"
           "model: a RiemannianSkill or a ManifoldModel (copied); t: T >= 2 uniform samples.")
      .def(
          "step",
          [](PyManifoldController& c, double t, const py::object& state, const py::object& frames) {
            const Eigen::VectorXd sv = to_vector(state, "ManifoldController.step: state");
            const std::vector<Frame> fr =
                constant_frames(frames, "ManifoldController.step: frames");
            Eigen::VectorXd u;
            {
              py::gil_scoped_release nogil;
              const std::lock_guard<std::mutex> lock(c.mutex);
              u = c.ctl.step(t, sv, fr);
            }
            return u;
          },
          py::arg("t"), py::arg("state"), py::arg("frames"),
          "The control u (d, a tangent vector at the state's pose) for time t in `state` under\n"
          "`frames` (P frames as they are now). Zero after the last control sample. InvalidInput\n"
          "for a state of the wrong size, not finite or with a quaternion not of unit norm\n"
          "(1e-6), t not finite, bad frames.")
      .def(
          "plant_step",
          [](PyManifoldController& c, const py::object& state, const py::object& u) {
            const Eigen::VectorXd sv = to_vector(state, "ManifoldController.plant_step: state");
            const Eigen::VectorXd uv = to_vector(u, "ManifoldController.plant_step: u");
            return manifold_step(c.ctl.model().space(), c.ctl.chain(), sv, uv);
          },
          py::arg("state"), py::arg("u"),
          "The geodesic integrator's next state from `state` under control u: in the tangent\n"
          "space at the pose x' = A [0; y'; y''] + B u, the pose moved to Exp(x' position) and\n"
          "the derivatives transported there. A loop of step and plant_step from lqt()'s first\n"
          "state is lqt()'s run, bit for bit.")
      .def_property_readonly(
          "replans",
          [](PyManifoldController& c) {
            const std::lock_guard<std::mutex> lock(c.mutex);
            return c.ctl.replans();
          },
          "how many times the targets were computed (the first step and each change of frames)")
      .def_property_readonly(
          "dt", [](const PyManifoldController& c) { return c.ctl.chain().dt; },
          "the grid's time step")
      .def_property_readonly(
          "order", [](const PyManifoldController& c) { return c.ctl.chain().order; },
          "integrators per tangent dimension")
      .def_property_readonly(
          "tangent_dim", [](const PyManifoldController& c) { return c.ctl.chain().dim; },
          "d, the size of a control");
}

}  // namespace tpgmm::python
