"""Task-parameterized Gaussian mixture models (TP-GMM) with incremental learning.

A thin package over the C++ library (module ``tpgmm._tpgmm``): learn a skill from
demonstrations and their task parameters (frames), reproduce it for new frames with its
covariance, add demonstrations without the old trajectories (the paper's three techniques),
and measure it as the paper does (eq. 17).

Array conventions (float64 numpy arrays, one sample per row):

- a demonstration: ``t`` (T), ``y`` (T x D) and P frames;
- a frame: ``A`` (D x D), ``b`` (D), mapping local to global coordinates ``y = A x + b``;
  constant, or per sample (a list of T frames, or stacked arrays ``A`` (T x D x D),
  ``b`` (T x D));
- a model: ``priors`` (K), ``mu`` (P x K x (1+D)), ``sigma`` (P x K x (1+D) x (1+D)),
  time being variable 0;
- a reproduction: ``mean`` (T x D), ``sigma`` (T x D x D).

Orientation on the manifold (``fit(..., geometry="riemannian")``, a :class:`RiemannianSkill`):
a demonstration declares how y is made of parts, ``Demonstration.space`` (e.g. ``["R3", "S3"]``:
a position and a unit quaternion ``[qx qy qz qw]``, D = 7); the :class:`ManifoldModel` has
``priors`` (K), ``mu`` (P x K x (1+D)) on the manifold and ``sigma`` (P x K x (1+d) x (1+d)) in
the tangent space at its mean, d = 3 per S3 part (d = 6 for R3 x S3); a reproduction has
``mean`` (T x D, unit quaternions) and ``sigma`` (T x d x d, tangent at the mean).
:func:`reproduce`, :func:`evaluate`, :func:`evaluate_pose`, :func:`add_generative`,
:func:`add_by_direct_update`, :func:`add_by_model_addition` (on the manifold by Karcher means and
lbfgs with eq. 13's gradient through the manifold GMR), :func:`load_skill` and :func:`save_skill` take either kind of
skill.

The paper's tasks: :func:`make_sweeping`, :func:`make_grid`, :func:`make_sleeve` (or
:func:`make_task` by name) generate seeded demonstrations as a :class:`TaskSet`, the same as
``tpgmm generate``; :func:`frame_from_points` and its siblings build Appendix A's frames.

A skill as a controller: :func:`lqt` (linear quadratic tracking over a chain of integrators,
the learned covariance as the stiffness; states, controls, gains and feed-forward) and the
online :class:`Controller` (``u = controller.step(t, x, frames)``), as ``tpgmm reproduce
--controller lqt`` and ``tpgmm simulate``.

Bad input raises :class:`InvalidInput`, a :class:`ValueError`, with the C++ library's message;
a numerical failure raises :class:`NumericalError`, a :class:`RuntimeError`.

Example::

    import tpgmm
    demos = tpgmm.load_demonstrations("demos.json")
    skill = tpgmm.fit(demos[:3], K=3)
    skill = tpgmm.add_by_model_addition(skill, demos[3:]).skill
    mean, sigma = tpgmm.reproduce(skill, demos[0].frames, demos[0].t)
    print([e.error for e in tpgmm.evaluate(skill, demos)])

Plots: :mod:`tpgmm.plot` (matplotlib, imported on demand).
"""

from ._tpgmm import (
    AddReport,
    AddResult,
    Demonstration,
    DemoError,
    FitReport,
    Frame,
    HistoryEntry,
    InvalidInput,
    ManifoldModel,
    Memory,
    Model,
    NumericalError,
    PoseError,
    RememberedDemo,
    RiemannianAddResult,
    RiemannianSkill,
    Skill,
    TaskSet,
    __version__,
    add_by_direct_update,
    add_by_model_addition,
    add_generative,
    batch_refit,
    demonstrations_from_json,
    demonstrations_to_json,
    eq13_objective,
    evaluate,
    evaluate_pose,
    exp_map,
    fit,
    frame_from_points,
    frame_from_trajectory,
    identity_frame,
    load_demonstrations,
    load_skill,
    log_map,
    make_grid,
    make_sleeve,
    make_sweeping,
    make_task,
    mean_error,
    mean_euclidean_error,
    mean_log_likelihood,
    moving_average,
    orientation_from_points,
    pose_frame_from_points,
    pose_identity_frame,
    reproduce,
    save_demonstrations,
    save_skill,
    skill_from_json,
    skill_to_json,
    task_names,
    task_to_json,
)

from .estimator import NotFittedError, TaskParameterizedGMM  # scikit-learn style (estimator.py)

#: Eq. 17, ``(1/T) sum_k ||y(k) - xi_d(k)||``: the paper's "RMS", a mean Euclidean distance.
error = mean_euclidean_error

__all__ = [
    "AddReport",
    "AddResult",
    "DemoError",
    "Demonstration",
    "FitReport",
    "Frame",
    "HistoryEntry",
    "InvalidInput",
    "ManifoldModel",
    "Memory",
    "Model",
    "NotFittedError",
    "NumericalError",
    "PoseError",
    "RememberedDemo",
    "RiemannianAddResult",
    "RiemannianSkill",
    "Skill",
    "TaskParameterizedGMM",
    "TaskSet",
    "__version__",
    "add_by_direct_update",
    "add_by_model_addition",
    "add_generative",
    "batch_refit",
    "demonstrations_from_json",
    "demonstrations_to_json",
    "eq13_objective",
    "error",
    "evaluate",
    "evaluate_pose",
    "exp_map",
    "fit",
    "frame_from_points",
    "frame_from_trajectory",
    "identity_frame",
    "load_demonstrations",
    "load_skill",
    "log_map",
    "make_grid",
    "make_sleeve",
    "make_sweeping",
    "make_task",
    "mean_error",
    "mean_euclidean_error",
    "mean_log_likelihood",
    "moving_average",
    "orientation_from_points",
    "pose_frame_from_points",
    "pose_identity_frame",
    "reproduce",
    "save_demonstrations",
    "save_skill",
    "skill_from_json",
    "skill_to_json",
    "task_names",
    "task_to_json",
]

# ---- Data in: CSV / NumPy trajectories, frames from specs and points, situations --------------
# (tpgmm/import.hpp; the same names as `tpgmm import` and the C++ library; docs/FORMATS.md)
from ._tpgmm import (  # noqa: E402
    Situation,
    demonstration_from_arrays,
    frames_from_specs,
    import_demonstrations,
    load_situations,
    make_situations,
    read_trajectories,
    save_situations,
    situation_of,
)

__all__ += [
    "Situation",
    "demonstration_from_arrays",
    "frames_from_specs",
    "import_demonstrations",
    "load_situations",
    "make_situations",
    "read_trajectories",
    "save_situations",
    "situation_of",
]

# Tasks a person defines (tpgmm/task.hpp; the studio's; docs/FORMATS.md "Tasks"): dicts in and out.
from ._tpgmm import (  # noqa: E402
    demonstration_from_stroke,
    read_task,
    sweeping_task,
    task_frames,
    task_markers,
)

__all__ += ["demonstration_from_stroke", "read_task", "sweeping_task", "task_frames", "task_markers"]
# ---- end of data in ------------------------------------------------------------------------------

# ---- Choosing K by BIC (tpgmm/model_selection.hpp; `tpgmm fit -k auto`) ----------------------------
from ._tpgmm import KCandidate, KSelection, parameter_count, select_components  # noqa: E402

__all__ += ["KCandidate", "KSelection", "parameter_count", "select_components"]

# ---- The incremental techniques as a registry (tpgmm/techniques.hpp; `tpgmm add --method`) -------
from ._tpgmm import add, techniques  # noqa: E402

__all__ += ["add", "techniques"]

# ---- Linear quadratic tracking: the skill as a controller (tpgmm/control.hpp; issue 20) ---------
# (`tpgmm reproduce --controller lqt`, `tpgmm simulate`; docs/PYTHON.md)
from ._tpgmm import (  # noqa: E402
    Controller,
    ManifoldController,
    LqtSolution,
    integrator_chain,
    lqt,
    lqt_solve,
    lqt_targets,
)

__all__ += ["Controller", "LqtSolution", "ManifoldController", "integrator_chain", "lqt",
            "lqt_solve", "lqt_targets"]
