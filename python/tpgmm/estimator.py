"""A scikit-learn-style estimator over the tpgmm functions: :class:`TaskParameterizedGMM`.

Everything is computed by the C++ library through the functions of the package
(:func:`tpgmm.fit`, :func:`tpgmm.reproduce`, :func:`tpgmm.mean_log_likelihood`,
:func:`tpgmm.evaluate` and the three additions), so the estimator gives the same numbers as
those functions and as the ``tpgmm`` tool, bit for bit. scikit-learn is not needed; the
estimator follows its habits (constructor parameters stored as given, ``fit`` returns ``self``,
fitted attributes end in ``_``, ``get_params`` / ``set_params``, ``score`` and ``bic``).

Names. The function API and the tool use the paper's names; the estimator uses scikit-learn's
where it has one:

============================  ========================  ==========================
estimator                     ``tpgmm.fit``             ``tpgmm fit`` (the tool)
============================  ========================  ==========================
``n_components``              ``K``                     ``-k`` / ``--components``
``reg_covar``                 ``reg``                   ``--reg``
``random_state``              ``seed``                  ``--seed``
``weights_``                  ``model.priors``          ``priors``
``means_``                    ``model.mu``              ``mu``
``covariances_``              ``model.sigma``           ``sigma``
``n_iter_`` / ``converged_``  ``fit.iterations`` / ...  ``iterations`` / ...
============================  ========================  ==========================

Frames (task parameters) are accepted everywhere in one of these forms (:func:`as_frames`):

- a list of P entries, each a :class:`tpgmm.Frame` or an ``(A, b)`` pair (``A`` D x D, ``b`` D,
  constant over time), or a list of T of those, or a pair of stacked arrays ``A`` (T x D x D),
  ``b`` (T x D) (one frame per time sample);
- a pair of stacked arrays ``A`` (P x D x D), ``b`` (P x D): P constant frames;
- a pair of stacked arrays ``A`` (T x P x D x D), ``b`` (T x P x D): P frames per time sample.

Indices in messages are 1-based, as everywhere in tpgmm (``frame 2`` is the second frame).
"""

from __future__ import annotations

import inspect
import math
import numbers
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _tpgmm as _core

InvalidInput = _core.InvalidInput


class NotFittedError(ValueError, AttributeError):
    """The estimator was used before :meth:`TaskParameterizedGMM.fit` (as scikit-learn's
    ``NotFittedError``: both a ValueError and an AttributeError)."""


#: The incremental techniques, by the names ``tpgmm add --method`` takes (paper §4.1-4.3), and
#: the function of the package that runs each. The one list of them on the Python side.
#: geometry: the paper's model, or the Riemannian TP-GMM (unit quaternions on S^3).
GEOMETRIES: Tuple[str, ...] = ("euclidean", "riemannian")
#: The techniques with a manifold version: those whose registry entry lists "riemannian" among
#: its geometries (read from the library, not kept here).
RIEMANNIAN_ADD_METHODS: Tuple[str, ...] = tuple(
    t["name"] for t in _core.techniques() if "riemannian" in t["geometries"])

#: Every registered technique (tpgmm/techniques.hpp, `tpgmm add --list-methods`), in the
#: registry's order, read from the library: :meth:`TaskParameterizedGMM.add` runs each through the
#: registry's :func:`tpgmm.add` with the estimator's EM options (no list of techniques is kept
#: here).
TECHNIQUES: Tuple[str, ...] = tuple(t["name"] for t in _core.techniques())
#: The keywords of ``predict(..., controller="lqt")``: those of :func:`tpgmm.lqt` besides the
#: model, frames, times and smooth.
LQT_OPTIONS: Tuple[str, ...] = ("order", "r", "target", "x0")


# ---- argument conversion ------------------------------------------------------------------------


def _type_name(x: Any) -> str:
    return type(x).__name__


def _shape_text(shape: Tuple[int, ...]) -> str:
    if len(shape) == 2:
        return f"{shape[0]}x{shape[1]}"
    return "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def _numeric(x: Any) -> Optional[np.ndarray]:
    """x as a float64 array, or None if it is not a (non-ragged) array of numbers."""
    if isinstance(x, _core.Frame) or isinstance(x, (str, bytes)):
        return None
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return a


def _float_array(x: Any, what: str) -> np.ndarray:
    a = _numeric(x)
    if a is None:
        raise InvalidInput(f"{what} must be an array of numbers, got {_type_name(x)}")
    return np.array(a, dtype=np.float64, order="C")  # a copy: the caller may change its own


def as_frames(frames: Any, *, where: str = "frames", D: Optional[int] = None,
              P: Optional[int] = None, T: Optional[int] = None
              ) -> List[Tuple[np.ndarray, np.ndarray]]:
    """The one conversion of task parameters used by the estimator (fit's demonstrations,
    predict, reproduce, sample, add): the library's own (``tpgmm._tpgmm.as_frames``, the
    conversion every function of the package applies to its ``frames``), so the estimator takes
    exactly the forms and gives exactly the messages the functions do.

    frames: any of the forms of the module's docstring: a list of P entries (each a Frame, an
    (A, b) pair, a list of T of those, or stacked per-sample arrays A (T, D, D), b (T, D)); a
    pair of stacked arrays A (P, D, D), b (P, D); or A (T, P, D, D), b (T, P, D).
    D, P, T: the expected dimension, number of frames and number of time samples (None: taken
    from the frames: D from the first, T from the first given per sample).

    Returns a list of P pairs of new float64 arrays, ``(A (D, D), b (D,))`` for a constant
    frame and ``(A (T, D, D), b (T, D))`` for a frame given per sample: a form every function of
    the package takes. Raises :class:`tpgmm.InvalidInput` naming `where`, the frame (1-based)
    and what is wrong (shape, non-finite entry, singular A, count).
    """
    return _core.as_frames(frames, where=where, D=D, P=P, T=T)


def _as_times(t: Any, where: str) -> np.ndarray:
    a = _float_array(t, f"{where}: t")
    if a.ndim == 0:
        a = a.reshape(1)
    if a.ndim != 1:
        raise InvalidInput(f"{where}: t is {_shape_text(a.shape)}, expected a 1-D array of T "
                           "time samples")
    return a


def _as_demonstrations(demos: Any, where: str, D: Optional[int] = None,
                       P: Optional[int] = None, taken: Sequence[str] = ()
                       ) -> List[_core.Demonstration]:
    """Demonstrations from a path to a tpgmm.demonstrations JSON file, one Demonstration, or a
    list of Demonstration / dicts {"t", "y", "frames"[, "name"]} / tuples (t, y, frames). Unnamed
    ones are called demoNN (NN counting on, skipping the names in `taken` and the list's own)."""
    if isinstance(demos, (str, os.PathLike)):
        return _core.load_demonstrations(demos)
    if isinstance(demos, (_core.Demonstration, dict)):
        demos = [demos]
    if not isinstance(demos, (list, tuple)):
        raise InvalidInput(f"{where}: demos must be a list of demonstrations (Demonstration, "
                           f"dict or (t, y, frames) tuples) or a path, got {_type_name(demos)}")
    if len(demos) == 0:
        raise InvalidInput(f"{where}: demos is empty, expected at least one demonstration")
    used = set(taken) | {d.name for d in demos if isinstance(d, _core.Demonstration)}
    used |= {d["name"] for d in demos if isinstance(d, dict) and "name" in d}
    counter = 0

    def fresh_name() -> str:
        nonlocal counter
        while True:
            counter += 1
            name = f"demo{counter:02d}"
            if name not in used:
                used.add(name)
                return name

    out: List[_core.Demonstration] = []
    for n, d in enumerate(demos):
        here = f"{where}: demos[{n + 1}]"
        if isinstance(d, _core.Demonstration):
            out.append(d)
            continue
        if isinstance(d, dict):
            missing = [k for k in ("t", "y", "frames") if k not in d]
            if missing:
                raise InvalidInput(f"{here}: the dict has no {', '.join(map(repr, missing))} "
                                   "(expected keys 't', 'y', 'frames' and optionally 'name')")
            name, t, y, frames = d.get("name"), d["t"], d["y"], d["frames"]
        elif isinstance(d, (tuple, list)) and len(d) == 3:
            name, (t, y, frames) = None, d
        else:
            raise InvalidInput(f"{here}: expected a Demonstration, a dict with 't', 'y', "
                               f"'frames' or a tuple (t, y, frames), got {_type_name(d)}")
        t = _as_times(t, here)
        y = _float_array(y, f"{here}: y")
        if y.ndim != 2 or y.shape[0] != t.shape[0] or (D is not None and y.shape[1] != D):
            expected = f"({t.shape[0]}, {D if D is not None else 'D'})"
            raise InvalidInput(f"{here}: y is {_shape_text(y.shape)}, expected {expected} "
                               "(T x D, one sample per row)")
        if D is None:
            D = y.shape[1]
        entries = as_frames(frames, where=here, D=D, P=P, T=t.shape[0])
        if P is None:
            P = len(entries)
        out.append(_core.Demonstration(str(name) if name is not None else fresh_name(),
                                       t, y, entries))
    return out


def _sample_count(demos: Sequence[_core.Demonstration]) -> int:
    return int(sum(d.T for d in demos))


# ---- the estimator ------------------------------------------------------------------------------


class TaskParameterizedGMM:
    """A task-parameterized Gaussian mixture model (TP-GMM) with incremental learning.

    Parameters (stored as given; checked by :meth:`fit`):

    n_components : int, default 4
        K, the number of Gaussian components (``tpgmm.fit``'s ``K``, the tool's ``-k``).
    reg_covar : float, default 1e-4
        Added to the diagonal of every covariance in each M-step (``reg``, ``--reg``).
    max_iter : int, default 100
        EM iterations: the rule of pbdlib makes at most ``max_iter - 1`` steps.
    tol : float, default 1e-5
        EM stops when the mean log-likelihood per sample gains less than ``tol`` (or decreases).
    init : {"time", "kmeans"}, default "time"
        Initialisation: K equal time bins (the paper's), or k-means++ seeded by ``random_state``.
    min_iter : int, default 5
        EM steps made before the stopping rule applies.
    random_state : int or None, default None
        The k-means seed (``tpgmm.fit``'s ``seed``, the tool's ``--seed``; unsigned 64-bit).
        None is the library's default seed 1: fitting is deterministic, unlike scikit-learn's
        None. Only ``init="kmeans"`` uses it.
    close_last_bin : bool, default True
        Time-based init: put the sample(s) at t_max in the last bin (False: in none, as pbdlib;
        the tool's ``--open-last-bin``).
    init_reg : float, default 1e-4
        Added to the initial covariances.
    kmeans_max_iter : int, default 100
        Lloyd iterations of the k-means init.
    threads : int, default 1
        Threads of the EM's pass over the data (``tpgmm.fit``'s ``threads``, the tool's
        ``--threads``; scikit-learn calls it ``n_jobs``). The result is deterministic for a given
        count; different counts agree to rounding (sums reduced in another order). Used by
        :meth:`fit`; the incremental techniques run their own EM on one thread.
    geometry : {"euclidean", "riemannian"}, default "euclidean"
        The paper's model (a :class:`tpgmm.Skill`), or the Riemannian TP-GMM for states with
        unit quaternions (a :class:`tpgmm.RiemannianSkill`; ``tpgmm.fit``'s ``geometry``, the
        tool's ``--geometry``): the demonstrations' declared space (``Demonstration.space``,
        e.g. ``["R3", "S3"]``), predictions with unit quaternions, ``covariances_`` in the
        tangent space at each mean ((1+d) x (1+d), d = 3 per S3 part). It needs
        ``init="time"`` and ``threads=1``; :meth:`add` takes every registered technique (each
        lists ``"riemannian"`` in :func:`tpgmm.techniques`' ``geometries``; model addition there
        merges by Karcher means and optimises by lbfgs), and
        :meth:`sample` draws in the tangent space at the GMR mean.

    The defaults are those of :func:`tpgmm.fit` and the ``tpgmm fit`` tool, so
    ``TaskParameterizedGMM(n_components=3).fit(demos)`` is ``tpgmm.fit(demos, K=3)`` bit for bit.

    Demonstrations (``fit``, ``add``, ``score``, ``bic``, ``error``): a list of
    :class:`tpgmm.Demonstration`, dicts ``{"t", "y", "frames"[, "name"]}`` or tuples
    ``(t, y, frames)`` (t: T, y: T x D, frames as below), or a path to a tpgmm.demonstrations
    JSON file. Frames (``predict``, ``reproduce``, ``sample`` and inside demonstrations): see
    :func:`as_frames` and the module's docstring.

    Fitted attributes:

    weights_ : (K,) the priors pi_i.
    means_ : (P, K, 1+D) the mean of component i in frame j at [j, i], time first.
    covariances_ : (P, K, 1+D, 1+D) the covariances, same layout (riemannian: (P, K, 1+d, 1+d)
        in the tangent space at each mean).
    n_iter_ : EM iterations of the last estimation (``skill_.fit.iterations``).
    converged_ : whether it stopped by the tolerance (``skill_.fit.converged``).
    lower_bound_ : mean log-likelihood per sample of the model on the data it was fitted to.
    n_frames_, n_dims_ : P and D.
    skill_ : the :class:`tpgmm.Skill` (model, fit report, memory, history) or, with
        geometry="riemannian", the :class:`tpgmm.RiemannianSkill`; what
        ``tpgmm.save_skill(path, est.skill_)`` writes and the tool reads.
    last_add_report_ : the :class:`tpgmm.AddReport` of the last :meth:`add` (None after fit;
        riemannian: the :class:`tpgmm.RiemannianAddResult`).
    """

    #: The techniques :meth:`add` takes: every registered one (:data:`TECHNIQUES`).
    add_methods: Tuple[str, ...] = TECHNIQUES

    def __init__(self, n_components: int = 4, reg_covar: float = 1e-4, max_iter: int = 100,
                 tol: float = 1e-5, init: str = "time", *, min_iter: int = 5,
                 random_state: Optional[int] = None, close_last_bin: bool = True,
                 init_reg: float = 1e-4, kmeans_max_iter: int = 100, threads: int = 1,
                 geometry: str = "euclidean"):
        self.n_components = n_components
        self.reg_covar = reg_covar
        self.max_iter = max_iter
        self.tol = tol
        self.init = init
        self.min_iter = min_iter
        self.random_state = random_state
        self.close_last_bin = close_last_bin
        self.init_reg = init_reg
        self.kmeans_max_iter = kmeans_max_iter
        self.threads = threads
        self.geometry = geometry

    # ---- scikit-learn's parameter protocol --------------------------------------------------

    @classmethod
    def _get_param_names(cls) -> List[str]:
        sig = inspect.signature(cls.__init__)
        return [p.name for p in sig.parameters.values() if p.name != "self"]

    def get_params(self, deep: bool = True) -> Dict[str, Any]:
        """The constructor parameters as a dict (``deep`` is accepted for scikit-learn's sake;
        no parameter is an estimator)."""
        return {name: getattr(self, name) for name in self._get_param_names()}

    def set_params(self, **params: Any) -> "TaskParameterizedGMM":
        """Sets constructor parameters by name and returns self; they apply from the next
        :meth:`fit` (and :meth:`add`). An unknown name raises :class:`tpgmm.InvalidInput`."""
        valid = self._get_param_names()
        for name, value in params.items():
            if name not in valid:
                raise InvalidInput(f"set_params: invalid parameter {name!r} for "
                                   f"TaskParameterizedGMM; valid parameters: {', '.join(valid)}")
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        defaults = {p.name: p.default for p in inspect.signature(type(self).__init__)
                    .parameters.values() if p.name != "self"}
        shown = [f"{k}={v!r}" for k, v in self.get_params().items()
                 if not (type(v) is type(defaults[k]) and v == defaults[k])]
        return f"{type(self).__name__}({', '.join(shown)})"

    # ---- checks ------------------------------------------------------------------------------

    def _em_options(self, where: str) -> Dict[str, Any]:
        """The EM keywords of the package's functions, from the parameters, checked."""

        def integer(name: str, low: int) -> int:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < low:
                raise InvalidInput(f"{where}: {name} must be an integer >= {low}, got {v!r}")
            return int(v)

        def real(name: str) -> float:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) \
                    or v < 0:
                raise InvalidInput(f"{where}: {name} must be a finite number >= 0, got {v!r}")
            return float(v)

        if self.init not in ("time", "kmeans"):
            raise InvalidInput(f"{where}: init must be 'time' or 'kmeans', got {self.init!r}")
        seed = self.random_state
        if seed is None:
            seed = 1
        elif isinstance(seed, bool) or not isinstance(seed, numbers.Integral) \
                or not 0 <= seed < 2**64:
            raise InvalidInput(f"{where}: random_state must be None or an integer in "
                               f"[0, 2**64), got {seed!r}")
        if not isinstance(self.close_last_bin, (bool, np.bool_)):
            raise InvalidInput(f"{where}: close_last_bin must be True or False, got "
                               f"{self.close_last_bin!r}")
        return dict(reg=real("reg_covar"), init=self.init, min_iter=integer("min_iter", 0),
                    max_iter=integer("max_iter", 1), tol=real("tol"),
                    init_reg=real("init_reg"), close_last_bin=bool(self.close_last_bin),
                    seed=int(seed), kmeans_max_iter=integer("kmeans_max_iter", 1))

    def _geometry(self, where: str) -> str:
        if self.geometry not in GEOMETRIES:
            raise InvalidInput(f"{where}: geometry must be 'euclidean' or 'riemannian', got "
                               f"{self.geometry!r}")
        return self.geometry

    def _riemannian(self) -> bool:
        return isinstance(self.skill_, _core.RiemannianSkill)

    def _check_fitted(self, where: str) -> None:
        if not hasattr(self, "skill_"):
            raise NotFittedError(f"{where}: this {type(self).__name__} instance is not fitted "
                                 "yet; call fit(demos) first (or from_skill(skill))")

    def _set_skill(self, skill: _core.Skill) -> None:
        model = skill.model
        self.skill_ = skill
        self.weights_ = np.array(model.priors)
        self.means_ = model.mu
        self.covariances_ = model.sigma
        self.n_iter_ = skill.fit.iterations
        self.converged_ = skill.fit.converged
        self.lower_bound_ = skill.fit.loglik
        self.n_frames_ = model.P
        self.n_dims_ = model.D

    def _demos(self, demos: Any, where: str, new: bool = False) -> List[_core.Demonstration]:
        taken = [d.name for d in self.skill_.memory.demos] if new else ()
        return _as_demonstrations(demos, where, self.n_dims_, self.n_frames_, taken)

    # ---- learning ------------------------------------------------------------------------------

    def fit(self, demos: Any) -> "TaskParameterizedGMM":
        """Learns the model from demonstrations by the tensor EM (paper §3): ``tpgmm.fit(demos,
        K=n_components, reg=reg_covar, seed=random_state, ...)``. Returns self.

        demos: a list of Demonstration / dicts / (t, y, frames) tuples, or a path (see the
        class docstring); all with the same D and P. Refitting replaces everything fitted."""
        options = self._em_options("fit")
        t = self.threads
        if isinstance(t, bool) or not isinstance(t, numbers.Integral) or t < 1:
            raise InvalidInput(f"fit: threads must be an integer >= 1, got {t!r}")
        options["threads"] = int(t)
        k = self.n_components
        if isinstance(k, bool) or not isinstance(k, numbers.Integral) or k < 1:
            raise InvalidInput(f"fit: n_components must be an integer >= 1, got {k!r}")
        if self._geometry("fit") == "riemannian":
            options["geometry"] = "riemannian"  # the library refuses threads != 1, init kmeans
        demos = _as_demonstrations(demos, "fit")
        self._set_skill(_core.fit(demos, int(k), **options))
        self.last_add_report_ = None
        return self

    @classmethod
    def from_skill(cls, skill: _core.Skill, **params: Any) -> "TaskParameterizedGMM":
        """An estimator fitted to an existing skill (e.g. ``tpgmm.load_skill(path)``, what the
        tool wrote): n_components and reg_covar are the skill's; other parameters by keyword."""
        params.setdefault("n_components", skill.model.K)
        params.setdefault("reg_covar", skill.fit.reg)
        params.setdefault("geometry", skill.geometry)
        est = cls(**params)
        est._set_skill(skill)
        est.last_add_report_ = None
        return est

    def add(self, new: Any, method: str, **options: Any) -> "TaskParameterizedGMM":
        """Adds demonstrations to the fitted model without the old trajectories (paper §4) and
        returns self, with every fitted attribute updated and the technique's
        :class:`tpgmm.AddReport` in ``last_add_report_``.

        new: demonstrations (a list, a path, ...; the fitted D and P). Unnamed ones get names
        the skill's memory does not hold yet.
        method: one of :data:`TECHNIQUES`, the names of ``tpgmm add --method``
        (``"generative"`` §4.1, ``"addition"`` §4.2, ``"direct"`` §4.3, ``"stats"``), run by the
        registry's :func:`tpgmm.add`.
        options: the technique's options (``tpgmm.techniques()``; e.g. ``optimizer="neldermead"``,
        ``f1``, ``smooth``, ``start``) and ``progress``. The EM keywords default to the
        estimator's parameters (reg_covar, min_iter, max_iter, tol, init, init_reg,
        close_last_bin, random_state, kmeans_max_iter); with the default parameters the result
        is the technique's function's (e.g. :func:`tpgmm.add_by_model_addition`) with its
        defaults, bit for bit.
        """
        self._check_fitted("add")
        if method not in TECHNIQUES:
            raise InvalidInput(f"add: method {method!r} is not one of "
                               f"{', '.join(repr(m) for m in TECHNIQUES)}")
        demos = self._demos(new, "add", new=True)
        # Either geometry: the registry takes a Skill or a RiemannianSkill, and refuses a
        # technique without a manifold version with its reason before any work.
        kw = self._em_options("add")
        kw.update(options)
        result = _core.add(self.skill_, demos, method, **kw)
        self._set_skill(result.skill)
        self.last_add_report_ = result.report
        return self

    # ---- using the model -----------------------------------------------------------------------

    def predict(self, frames: Any, t: Any, return_cov: bool = False, *, smooth: int = 1,
                controller: Optional[str] = None, **lqt_options: Any):
        """The reproduction for task parameters `frames` at times `t` (T): the product of the
        frame Gaussians (eq. 1-2), then Gaussian mixture regression on time, then a causal
        moving average of `smooth` samples on the mean (1 = none): :func:`tpgmm.reproduce`.

        frames: P frames in any form of :func:`as_frames` (per-sample ones with T samples).
        Returns the mean (T x D), and with ``return_cov=True`` also the GMR covariance
        (T x D x D): ``(mean, cov)``. With geometry="riemannian" the mean's quaternions have
        unit norm and cov is T x d x d, in the tangent space at the mean (d = 3 per S3 part).

        controller: None (or "none", the default: the above) or "lqt": the path a linear
        quadratic tracking controller drives over the reproduction, :func:`tpgmm.lqt` with
        ``lqt_options`` (``order=2``, ``r=1e-3``, ``target="gmr"``, ``x0=None``, as there) and
        this `smooth`. Then the first value is the position block of the LQT states,
        ``lqt(...).x[:, :D]`` (T x D, a new C-contiguous array): the integrator chain's
        positions y_1..y_T from x_1 (default ``[mean[0]; 0]``), not the GMR mean; and with
        ``return_cov=True`` the second is still the GMR covariance (T x D x D), exactly what
        it is without a controller. With geometry="riemannian" it is the controller on the
        manifold (:func:`tpgmm.lqt` of a riemannian skill): the first value is its poses,
        ``lqt(...).pose`` (T x D, unit quaternions), and cov the GMR's (T x d x d).
        """
        unknown = sorted(set(lqt_options) - set(LQT_OPTIONS))
        if unknown:
            raise InvalidInput(f"predict: unexpected keyword {', '.join(unknown)}; the options "
                               f"of controller='lqt' are {', '.join(LQT_OPTIONS)}")
        if controller is None or controller == "none":
            if lqt_options:
                raise InvalidInput(f"predict: {', '.join(sorted(lqt_options))} need "
                                   "controller='lqt'")
            mean, cov = self._reproduce("predict", frames, t, smooth, bool(return_cov))
            return (mean, cov) if return_cov else mean
        if controller != "lqt":
            raise InvalidInput(f"predict: controller must be None, 'none' or 'lqt', got "
                               f"{controller!r}")
        self._check_fitted("predict")
        t = _as_times(t, "predict")
        tp = as_frames(frames, where="predict", D=self.n_dims_, P=self.n_frames_, T=t.shape[0])
        solution = _core.lqt(self.skill_.model, tp, t, smooth=smooth, **lqt_options)
        states = solution.pose if self._riemannian() else solution.x
        y = np.array(states[:, :self.n_dims_], order="C")
        return (y, solution.sigma) if return_cov else y

    def _reproduce(self, where: str, frames: Any, t: Any, smooth: int, covariance: bool):
        self._check_fitted(where)
        t = _as_times(t, where)
        tp = as_frames(frames, where=where, D=self.n_dims_, P=self.n_frames_, T=t.shape[0])
        return _core.reproduce(self.skill_.model, tp, t, smooth=smooth, covariance=covariance)

    def reproduce(self, frames: Any, t: Any, *, smooth: int = 1):
        """``predict(frames, t, return_cov=True, smooth=smooth)``: ``(mean (T x D),
        cov (T x D x D))``, the same pair as :func:`tpgmm.reproduce`."""
        return self._reproduce("reproduce", frames, t, smooth, True)

    def sample(self, frames: Any, t: Any, n_samples: int = 1, random_state: Any = None
               ) -> np.ndarray:
        """Draws `n_samples` trajectories for task parameters `frames` at times `t` (T).

        What is sampled: at each time step k independently, y(k) ~ N(mean[k], cov[k]), the
        Gaussian that GMR gives (``predict(frames, t, return_cov=True)``, no smoothing): the
        draws at different time steps (and different trajectories) are independent, so a
        trajectory is the mean plus white noise shaped by cov[k]; the empirical mean and
        covariance over many draws tend to predict's at every k. (It is not a draw from the
        conditional product GMM, whose per-step law is a mixture, and not a smooth path.)

        With geometry="riemannian" the draw is made where the covariance lives, in the tangent
        space at the mean, and mapped onto the manifold: y(k) = Exp_mean[k](v), v ~ N(0, cov[k])
        (:func:`tpgmm.exp_map`: R<n> parts mean + v, S3 parts exp(v) * mean), so every drawn
        quaternion has unit norm and Log_mean[k](y(k)) = v (a wrapped Gaussian).

        random_state: None (fresh entropy), an int seed or a numpy Generator, as
        ``numpy.random.default_rng`` takes; the same seed gives the same draws.
        Returns an array (n_samples, T, D).
        """
        self._check_fitted("sample")
        if isinstance(n_samples, bool) or not isinstance(n_samples, numbers.Integral) \
                or n_samples < 1:
            raise InvalidInput(f"sample: n_samples must be an integer >= 1, got {n_samples!r}")
        mean, cov = self._reproduce("sample", frames, t, 1, True)
        try:
            L = np.linalg.cholesky(cov)
        except np.linalg.LinAlgError:  # positive semi-definite by rounding: a symmetric root
            w, V = np.linalg.eigh(cov)
            L = V * np.sqrt(np.clip(w, 0.0, None))[:, None, :]
        rng = np.random.default_rng(random_state)
        z = rng.standard_normal((int(n_samples),) + cov.shape[:2])
        v = np.einsum("kij,nkj->nki", L, z)
        if not self._riemannian():
            return mean[None] + v
        space = self.skill_.model.space
        return np.stack([_core.exp_map(space, mean, v[n]) for n in range(v.shape[0])])

    def score(self, demos: Any) -> float:
        """The mean log-likelihood per sample of the demonstrations (as scikit-learn's
        ``score``): (1/N) sum_n log sum_i pi_i prod_j N(X_j[n] | mu[j, i], sigma[j, i]) over
        the N samples [t, y] of all demonstrations, X_j = A_j^-1 (xi - b_j) the local data in
        frame j: :func:`tpgmm.mean_log_likelihood`, the quantity the EM maximises
        (geometry="riemannian": N(Log_mu[j, i](X_j[n]) | 0, sigma[j, i]) on the manifold)."""
        self._check_fitted("score")
        return float(_core.mean_log_likelihood(self.skill_.model, self._demos(demos, "score")))

    def n_parameters(self) -> int:
        """Free parameters: (K - 1) + K * P * ((1+D) + (1+D)(2+D)/2) (priors, then a mean and a
        symmetric covariance per component and frame)."""
        self._check_fitted("n_parameters")
        # Riemannian: the same count in the tangent space (d = 3 per S3 part).
        V = self.covariances_.shape[-1]
        K, P = len(self.weights_), self.n_frames_
        return (K - 1) + K * P * (V + V * (V + 1) // 2)

    def bic(self, demos: Any) -> float:
        """Bayesian information criterion on the demonstrations, lower is better:
        ``-2 * N * score(demos) + n_params * log(N)``, N the number of samples of all
        demonstrations and n_params = (K - 1) + K * P * ((1+D) + (1+D)(2+D)/2)
        (:meth:`n_parameters`; each frame's Gaussians counted as free, as the EM fits them)."""
        self._check_fitted("bic")
        demos = self._demos(demos, "bic")
        N = _sample_count(demos)
        ll = float(_core.mean_log_likelihood(self.skill_.model, demos))
        return -2.0 * N * ll + self.n_parameters() * math.log(N)

    def error(self, demos: Any, *, smooth: int = 1) -> float:
        """The mean over the demonstrations of eq. 17, (1/T) sum_k ||y(k) - xi_d(k)|| (the
        paper's "RMS", a mean Euclidean distance), each reproduced with its own frames and times
        and a moving average of `smooth` samples: ``tpgmm.mean_error(tpgmm.evaluate(skill_,
        demos, smooth))``, the mean of ``tpgmm evaluate``'s numbers."""
        self._check_fitted("error")
        errors = _core.evaluate(self.skill_.model, self._demos(demos, "error"), smooth)
        return float(_core.mean_error(errors))


__all__ = ["GEOMETRIES", "LQT_OPTIONS", "NotFittedError", "RIEMANNIAN_ADD_METHODS", "TECHNIQUES", "TaskParameterizedGMM", "as_frames"]
