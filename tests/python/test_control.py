"""Linear quadratic tracking from Python (issue 20): tpgmm.lqt, lqt_targets, lqt_solve,
integrator_chain, tpgmm.Controller and TaskParameterizedGMM.predict(controller="lqt").

References: the `tpgmm reproduce --controller lqt` tool of the same build (its JSON), a closed
loop written here on the integrator chain, and the batch least-squares problem of DESIGN.md
written here in numpy (stacked Su, Sx, solved by numpy.linalg) as the independent reference.
"""

from __future__ import annotations

import json
import math
import re
import threading

import numpy as np
import pytest

import tpgmm
from conftest import REPO

K = 3


def max_rel(a, b) -> float:
    """max |a - b| / max |b| (b the reference)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def skill_file(tmp_path_factory, cli, tpgmm01):
    path = tmp_path_factory.mktemp("control") / "skill.json"
    cli("fit", tpgmm01 / "demos.json", "-k", K, "-q", "-o", path)
    return path


@pytest.fixture(scope="module")
def skill(skill_file):
    return tpgmm.load_skill(skill_file)


@pytest.fixture(scope="module")
def situations(tpgmm01):
    return tpgmm.load_demonstrations(tpgmm01 / "demos.json")


# ---- (1) the tool's JSON ------------------------------------------------------------------------

TOOL_CASES = [
    # (tool options, the same as keywords)
    ([], {}),
    (["--order", "1", "--r", "0.01"], dict(order=1, r=0.01)),
    (["--order", "3", "--target", "components", "--smooth", "2"],
     dict(order=3, target="components", smooth=2)),
    (["--x0", "-0.5,0.25"], dict(x0=[-0.5, 0.25])),                      # D positions
    (["--order", "2", "--x0", "-0.5,0.25,0.1,-0.2"], dict(x0=[-0.5, 0.25, 0.1, -0.2])),  # nD
]


@pytest.mark.parametrize("args,kw", TOOL_CASES, ids=["default", "order1", "components-smooth2",
                                                     "x0-positions", "x0-state"])
def test_lqt_equals_the_tool(tmp_path, cli, skill_file, skill, situations, tpgmm01, args, kw):
    """tpgmm.lqt gives what `tpgmm reproduce --controller lqt` writes, per situation: the states,
    controls, gains, feed-forward, dt, options and the GMR (mean, sigma) beside them.
    Tolerance 1e-12 relative: the same library function on the same inputs, so the numbers are
    the same doubles; the JSON carries them with round-trip precision (measured: 0)."""
    out = tmp_path / "traj.json"
    cli("reproduce", skill_file, tpgmm01 / "demos.json", "--controller", "lqt", *args, "-o", out)
    entries = json.loads(out.read_text())["trajectories"]
    assert [e["name"] for e in entries] == [d.name for d in situations]
    worst = 0.0
    for d, e in zip(situations, entries):
        s = tpgmm.lqt(skill, d.frames, d.t, **kw)
        ref = e["lqt"]
        assert (ref["order"], ref["r"], ref["target"]) == (s.order, s.r, s.target)
        assert s.order == kw.get("order", 2) and s.target == kw.get("target", "gmr")
        assert abs(ref["dt"] - s.dt) <= 1e-12 * ref["dt"]
        T, D = len(d.t), d.D
        n = s.order * D
        assert s.x.shape == (T, n) and s.u.shape == (T - 1, D)
        assert s.K.shape == (T - 1, D, n) and s.f.shape == (T - 1, D)
        assert s.mean.shape == (T, D) and s.sigma.shape == (T, D, D)
        for name, mine, theirs in [("x", s.x, ref["x"]), ("u", s.u, ref["u"]),
                                   ("K", s.K, ref["K"]), ("f", s.f, ref["f"]),
                                   ("mean", s.mean, e["mean"]), ("sigma", s.sigma, e["sigma"])]:
            err = max_rel(mine, theirs)
            worst = max(worst, err)
            assert err <= 1e-12, (d.name, name, err)
        if "x0" in kw:
            assert np.array_equal(s.x[0, :len(kw["x0"])], kw["x0"])
    print(f"max relative difference to the tool over {len(entries)} situations: {worst:.3g}")


def test_lqt_is_lqt_targets_then_lqt_solve(skill, situations):
    """The skill form is its targets solved by the lower-level form (the same library calls:
    bit for bit), and a Model works as its Skill does."""
    d = situations[1]
    for target in ("gmr", "components"):
        s = tpgmm.lqt(skill, d.frames, d.t, order=2, r=1e-3, target=target)
        m, Q, start = tpgmm.lqt_targets(skill, d.frames, d.t, order=2, target=target)
        low = tpgmm.lqt_solve(m, Q, start, order=2, dt=d.t[1] - d.t[0], r=1e-3)
        for name in ("x", "u", "K", "f"):
            assert np.array_equal(getattr(low, name), getattr(s, name)), (target, name)
        assert low.mean is None and low.sigma is None and low.target is None
        assert np.array_equal(tpgmm.lqt(skill.model, d.frames, d.t, target=target).x, s.x)
    assert np.array_equal(start, np.r_[s.mean[0], 0.0, 0.0])  # the default start [yhat_1; 0]


# ---- (2) the closed loop ------------------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 2, 3])
def test_closed_loop_follows_the_plan(skill, situations, order):
    """Controller.step in closed loop on the integrator chain, x_{k+1} = A x_k + B u_k from the
    plan's start, reproduces the plan's states. Tolerance 1e-9 relative: the loop applies the
    same law u_k = -K_k x_k + f_k as the forward pass, so only the order of the operations in
    A x + B u (numpy here, Eigen there) can differ; rounding over T = 200 steps stays far
    below it (measured: 0, the same doubles)."""
    d = situations[2]
    ctl = tpgmm.Controller(skill, d.t, order=order, r=1e-3)
    assert ctl.plan is None and ctl.replans == 0
    A, B = tpgmm.integrator_chain(d.D, order, d.t[1] - d.t[0])
    assert np.array_equal(ctl.A, A) and np.array_equal(ctl.B, B) and ctl.order == order
    ref = tpgmm.lqt(skill, d.frames, d.t, order=order, r=1e-3)
    x = ref.x[0].copy()
    xs = [x]
    for k in range(len(d.t) - 1):
        u = ctl.step(d.t[k], x, d.frames)
        assert u.shape == (d.D,)
        x = ctl.A @ x + ctl.B @ u
        xs.append(x)
    assert np.array_equal(ctl.step(d.t[-1], x, d.frames), np.zeros(d.D))  # after the last control
    xs = np.array(xs)
    plan = ctl.plan
    assert ctl.replans == 1  # constant frames: planned once
    err = max_rel(xs, plan.x)
    print(f"order {order}: closed loop vs plan {err:.3g}")
    assert err <= 1e-9
    # The plan is lqt()'s for the same frames (the same library recursion: bit for bit).
    for name in ("x", "u", "K", "f"):
        assert np.array_equal(getattr(plan, name), getattr(ref, name)), name
    assert plan.dt == ref.dt and plan.target == "gmr" and plan.mean is None


def test_controller_replans_when_a_frame_moves_and_recovers_from_a_push(skill, situations):
    """A moved frame makes the controller re-plan once (then not again), from the sample it moved
    at on; its law there is lqt()'s for the moved frames. A push at mid-time is answered by the feedback alone: against the
    same run without the push, the executed path returns (less than 1% of the push left at the
    end; measured 3e-7)."""
    d = situations[0]
    T = len(d.t)
    moved = [d.frames[0], (np.asarray(d.frames[1].A), np.asarray(d.frames[1].b) + [0.1, -0.05])]
    push = np.array([0.05, -0.05])

    def run(pushed: bool):
        ctl = tpgmm.Controller(skill, d.t)
        x = tpgmm.lqt(skill, d.frames, d.t).x[0].copy()
        for k in range(T - 1):
            if pushed and k == T // 2:
                x[:2] += push
            frames = d.frames if k < T // 4 else moved
            x = ctl.A @ x + ctl.B @ ctl.step(d.t[k], x, frames)
        return ctl, x

    ctl, end_pushed = run(True)
    _, end = run(False)
    assert ctl.replans == 2
    # The re-plan at sample T // 4 covers the samples from there on: its law is lqt()'s for the
    # moved frames there (the same recursion over the same targets: measured equal bit for bit;
    # 1e-12 relative allows the reproduction's vectorisation over a shorter grid to round
    # otherwise), and before it the law that was run, the first plan's.
    k = T // 4
    ref, first = tpgmm.lqt(skill, moved, d.t), tpgmm.lqt(skill, d.frames, d.t)
    assert max_rel(ctl.plan.K[k:], ref.K[k:]) <= 1e-12 and max_rel(ctl.plan.f[k:], ref.f[k:]) <= 1e-12
    assert np.array_equal(ctl.plan.K[:k], first.K[:k]) and np.array_equal(ctl.plan.f[:k], first.f[:k])
    print(f"re-planned law vs lqt: K {max_rel(ctl.plan.K[k:], ref.K[k:]):.3g}, "
          f"f {max_rel(ctl.plan.f[k:], ref.f[k:]):.3g}")
    left = np.linalg.norm(end_pushed[:2] - end[:2]) / np.linalg.norm(push)
    print(f"fraction of the push left at the end: {left:.3g}")
    assert left <= 0.01


def test_controller_is_safe_from_threads(skill, situations):
    """step releases the GIL; a lock keeps concurrent steps on one controller consistent:
    four threads stepping the same controller all get lqt()'s law."""
    d = situations[0]
    ctl = tpgmm.Controller(skill, d.t)
    ref = tpgmm.lqt(skill, d.frames, d.t)
    errors = []

    def run():
        for k in range(len(d.t) - 1):
            u = ctl.step(d.t[k], ref.x[k], d.frames)
            if not np.allclose(u, ref.u[k], rtol=1e-12, atol=1e-12 * np.abs(ref.u).max()):
                errors.append(k)

    threads = [threading.Thread(target=run) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and ctl.replans == 1


# ---- (3) the independent reference: the batch least squares in numpy ------------------------------


def chain_in_numpy(D: int, order: int, dt: float):
    """A, B of DESIGN.md written out: A1[i][j] = dt^(j-i)/(j-i)! (j >= i), B1[n-1-i] =
    dt^(i+1)/(i+1)!, A = kron(A1, I_D), B = kron(B1, I_D)."""
    n = order
    A1 = np.zeros((n, n))
    for i in range(n):
        for j in range(i, n):
            A1[i, j] = dt ** (j - i) / math.factorial(j - i)
    B1 = np.array([dt ** (n - i) / math.factorial(n - i) for i in range(n)])  # B1[n-1-i]
    return np.kron(A1, np.eye(D)), np.kron(B1[:, None], np.eye(D))


def batch_in_numpy(A, B, m, Q, r, x1):
    """min sum_k (x_k - m_k)^T Q_k (x_k - m_k) + r sum u^T u over X = Sx x1 + Su U (states
    x_1..x_T stacked, controls u_1..u_{T-1}): U = (Su^T Q Su + r I)^-1 Su^T Q (M - Sx x1)."""
    T, N = m.shape
    D = B.shape[1]
    Sx = np.zeros((T * N, N))
    Su = np.zeros((T * N, (T - 1) * D))
    power = np.eye(N)
    for k in range(T):
        Sx[k * N:(k + 1) * N] = power
        power = A @ power
        for j in range(k):  # x_k gets A^(k-1-j) B u_j
            Su[k * N:(k + 1) * N, j * D:(j + 1) * D] = np.linalg.matrix_power(A, k - 1 - j) @ B
    Qbig = np.zeros((T * N, T * N))
    for k in range(T):
        Qbig[k * N:(k + 1) * N, k * N:(k + 1) * N] = Q[k]
    H = Su.T @ Qbig @ Su + r * np.eye((T - 1) * D)
    U = np.linalg.solve(H, Su.T @ Qbig @ (m.reshape(-1) - Sx @ x1))
    X = Sx @ x1 + Su @ U
    return X.reshape(T, N), U.reshape(T - 1, D)


def gmr_targets_in_numpy(mean, sigma, order):
    """m_k = [yhat_k; 0], Q_k = blockdiag(Sigmahat_k^-1, 0) (DESIGN.md's `gmr` target)."""
    T, D = mean.shape
    m = np.zeros((T, order * D))
    m[:, :D] = mean
    Q = np.zeros((T, order * D, order * D))
    Q[:, :D, :D] = np.linalg.inv(sigma)
    return m, Q


@pytest.mark.parametrize("order,r", [(1, 1e-2), (2, 1e-3), (3, 1e-3)])
def test_riccati_equals_the_batch_least_squares_in_numpy(skill, situations, order, r):
    """tpgmm.lqt (backward Riccati recursion) against the batch problem set up and solved here
    in numpy from the reproduction (tpgmm.reproduce) and DESIGN.md's chain: the same optimum.
    Tolerance 1e-8 relative: the batch system Su^T Q Su + r I is poorly conditioned (Q up to
    Sigmahat^-1 ~ 2e4, r 1e-3..1e-2, T = 200: condition 7e5..7e6 measured), so numpy's solve
    may lose up to ~eps x cond ~ 1e-9 relative in U; measured 8e-11..3e-10 on the controls and
    2e-12..2e-11 on the states (the chain integrates the controls' errors away)."""
    d = situations[3]
    T, D = len(d.t), d.D
    dt = d.t[1] - d.t[0]
    A, B = chain_in_numpy(D, order, dt)
    A_lib, B_lib = tpgmm.integrator_chain(D, order, dt)
    assert max_rel(A_lib, A) <= 1e-15 and max_rel(B_lib, B) <= 1e-15
    mean, sigma = tpgmm.reproduce(skill, d.frames, d.t)
    m, Q = gmr_targets_in_numpy(mean, sigma, order)
    x1 = m[0]  # the default start [yhat_1; 0]
    X, U = batch_in_numpy(A, B, m, Q, r, x1)

    s = tpgmm.lqt(skill, d.frames, d.t, order=order, r=r)
    ex, eu = max_rel(s.x, X), max_rel(s.u, U)
    print(f"order {order}, r {r}: states {ex:.3g}, controls {eu:.3g} from the numpy batch")
    assert ex <= 1e-8 and eu <= 1e-8
    # The targets the library built are the ones written here (an inverse per sample: 1e-10).
    m_lib, Q_lib, _ = tpgmm.lqt_targets(skill, d.frames, d.t, order=order)
    assert max_rel(m_lib, m) <= 1e-14 and max_rel(Q_lib, Q) <= 1e-10
    # The law reproduces the controls: u_k = -K_k x_k + f_k (the forward pass itself: 1e-12).
    law = -np.einsum("kij,kj->ki", s.K, s.x[:-1]) + s.f
    assert max_rel(law, s.u) <= 1e-12
    # The lower-level form on the numpy targets, recursive and batch (with its covariance).
    low = tpgmm.lqt_solve(m, Q, x1, order=order, dt=dt, r=r)
    batch = tpgmm.lqt_solve(m, Q, x1, order=order, dt=dt, r=r, batch=True)
    assert max_rel(low.x, X) <= 1e-8 and max_rel(batch.x, X) <= 1e-8
    assert batch.K is None and batch.f is None and batch.x_cov.shape == (T * order * D,) * 2


def test_lqt_solve_with_velocity_weights_equals_numpy(situations):
    """Targets over the whole state (weights on the velocities too, as pbdlib's models of
    [y, y'] give): random positive semi-definite Q_k of random rank, hand-made means; the
    recursion against the numpy batch solve (1e-8 relative, as above)."""
    rng = np.random.default_rng(20)
    T, D, order, dt, r = 60, 2, 2, 0.01, 1e-2
    N = order * D
    m = rng.normal(size=(T, N))
    Q = np.zeros((T, N, N))
    for k in range(T):
        L = rng.normal(size=(N, int(rng.integers(0, N + 1))))
        Q[k] = L @ L.T
    Q[-1] += np.eye(N)
    x1 = rng.normal(size=N)
    A, B = chain_in_numpy(D, order, dt)
    X, U = batch_in_numpy(A, B, m, Q, r, x1)
    s = tpgmm.lqt_solve(m, Q, x1, order=order, dt=dt, r=r)
    ex, eu = max_rel(s.x, X), max_rel(s.u, U)
    print(f"velocity weights: states {ex:.3g}, controls {eu:.3g}")
    assert ex <= 1e-8 and eu <= 1e-8


# ---- (4) bad input ------------------------------------------------------------------------------


def bad_inputs(skill, d):
    nonuniform = np.array(d.t)
    nonuniform[50] += 0.003
    t, f = d.t, d.frames
    cases = [
        # (call, a word of the message that names the argument)
        (lambda: tpgmm.lqt(skill, f, t, r=0.0), "r must be"),
        (lambda: tpgmm.lqt(skill, f, t, r=-1e-3), "r must be"),
        (lambda: tpgmm.lqt(skill, f, t, r=float("nan")), "r must be"),
        (lambda: tpgmm.lqt(skill, f, t, r=float("inf")), "r must be"),
        (lambda: tpgmm.lqt(skill, f, t, order=0), "order must be"),
        (lambda: tpgmm.lqt(skill, f, t, order=4), "order must be"),
        (lambda: tpgmm.lqt(skill, f, nonuniform), "time grid is not uniform"),
        (lambda: tpgmm.lqt(skill, f, t[:1]), "time grid needs at least 2 samples"),
        (lambda: tpgmm.lqt(skill, f, t, x0=[0.0, 0.0, 0.0]), "x0"),
        (lambda: tpgmm.lqt(skill, f, t, x0=[0.0, float("nan")]), "x0"),
        (lambda: tpgmm.lqt(skill, f, t, target="mean"), "target must be"),
        (lambda: tpgmm.lqt(skill, f, t, smooth=0), "smooth"),
        (lambda: tpgmm.lqt(skill, f[:1], t), "frame"),
        (lambda: tpgmm.lqt(skill, f, t[::-1]), "time grid must be increasing"),
        (lambda: tpgmm.lqt_targets(skill, f, t, order=5), "order must be"),
        (lambda: tpgmm.Controller(skill, t, r=0.0), "r must be"),
        (lambda: tpgmm.Controller(skill, t, order=4), "order must be"),
        (lambda: tpgmm.Controller(skill, nonuniform), "time grid is not uniform"),
        (lambda: tpgmm.Controller(skill, t[:1]), "time grid needs at least 2 samples"),
        (lambda: tpgmm.integrator_chain(2, 0, 0.01), "order must be"),
        (lambda: tpgmm.integrator_chain(2, 2, -0.01), "time step"),
        (lambda: tpgmm.lqt_solve(np.zeros((5, 4)), np.zeros((5, 4, 4)), np.zeros(4), order=3,
                                 dt=0.1), "columns, not a positive multiple of order"),
        (lambda: tpgmm.lqt_solve(np.zeros((5, 4)), np.zeros((4, 4, 4)), np.zeros(4), order=2,
                                 dt=0.1), "targets have"),
        (lambda: tpgmm.lqt_solve(np.zeros((5, 4)), np.zeros((5, 4)), np.zeros(4), order=2,
                                 dt=0.1), "Q must be a 3-D array"),
        (lambda: tpgmm.lqt_solve(np.zeros((5, 4)), np.zeros((5, 4, 4)), np.zeros(3), order=2,
                                 dt=0.1), "start state has 3 values"),
        (lambda: tpgmm.lqt_solve(np.zeros((5, 4)), np.zeros((5, 4, 4)), np.zeros(4), order=2,
                                 dt=0.1, r=0.0), "r must be"),
    ]
    return cases


def test_bad_input_raises_invalid_input_naming_the_argument(skill, situations):
    """Each bad input raises tpgmm.InvalidInput (a ValueError) whose message names what is
    wrong; nothing crashes."""
    for k, (call, word) in enumerate(bad_inputs(skill, situations[0])):
        with pytest.raises(tpgmm.InvalidInput) as info:
            call()
        assert isinstance(info.value, ValueError)
        assert word in str(info.value), (k, str(info.value))


def test_bad_step_raises(skill, situations):
    d = situations[0]
    ctl = tpgmm.Controller(skill, d.t)
    x = np.r_[d.y[0], 0.0, 0.0]
    for bad, word in [(np.array([0.0, np.nan, 0.0, 0.0]), "state is not finite"),
                      (np.zeros(3), "state has 3 values, expected 4"),
                      (np.zeros((2, 2)), "x must be a 1-D array")]:
        with pytest.raises(tpgmm.InvalidInput, match=re.escape(word)):
            ctl.step(d.t[0], bad, d.frames)
    with pytest.raises(tpgmm.InvalidInput, match="time is not finite"):
        ctl.step(float("nan"), x, d.frames)
    with pytest.raises(tpgmm.InvalidInput, match="frame 2: expected one frame now"):
        ctl.step(d.t[0], x, [d.frames[0], [d.frames[1]] * len(d.t)])
    with pytest.raises(tpgmm.InvalidInput, match="frames"):
        ctl.step(d.t[0], x, d.frames[:1])
    assert ctl.replans == 0  # nothing was planned from bad input
    assert ctl.step(d.t[0], x, d.frames).shape == (2,)  # and it still works


def test_a_riemannian_skill_is_controlled_on_the_manifold(situations):
    """lqt and the estimator's predict(controller='lqt') run the controller on the manifold for a
    riemannian skill (its poses, test_riemannian.py checks them against the tool); the online
    Controller and lqt_targets (targets over a Euclidean chain) stay Euclidean and say so."""
    sleeve = tpgmm.make_sleeve(samples=40)
    learn = sleeve.select(sleeve.learn)
    rskill = tpgmm.fit(learn, K=2, geometry="riemannian", max_iter=5)
    d = learn[0]
    for call in (lambda: tpgmm.Controller(rskill, d.t),
                 lambda: tpgmm.lqt_targets(rskill.model, d.frames, d.t)):
        with pytest.raises(tpgmm.InvalidInput, match="Euclidean only .a riemannian skill: lqt"):
            call()
    with pytest.raises(tpgmm.InvalidInput, match="a euclidean skill's online controller is"):
        tpgmm.ManifoldController(tpgmm.fit(learn, K=2, max_iter=5), d.t)
    s = tpgmm.lqt(rskill, d.frames, d.t)
    assert s.geometry == "riemannian" and s.pose.shape == (40, 7)
    est = tpgmm.TaskParameterizedGMM.from_skill(rskill)
    y, cov = est.predict(d.frames, d.t, controller="lqt", return_cov=True)
    assert np.array_equal(y, s.pose) and np.array_equal(cov, s.sigma) and cov.shape == (40, 6, 6)


def test_manifold_controller_online_is_lqt():
    """tpgmm.ManifoldController stepped in a Python loop with its plant_step (the geodesic
    integrator) from lqt()'s first state is lqt()'s run of a riemannian skill, bit for bit (the
    same law at the same states); a push on the orientation (tangent 0.2 about z at sample 15, a
    rotation of 22.9 degrees, 1e-9 of its closed form) is answered: from 0.1 later on the pose is
    within 3 degrees of the undisturbed run's, its quaternions unit within 1e-12."""
    sleeve = tpgmm.make_sleeve(samples=40)
    learn = sleeve.select(sleeve.learn)
    rskill = tpgmm.fit(learn, K=2, geometry="riemannian", max_iter=5)
    d = learn[1]
    s = tpgmm.lqt(rskill, d.frames, d.t)
    ctl = tpgmm.ManifoldController(rskill, d.t)
    assert ctl.tangent_dim == 6 and ctl.order == 2 and ctl.dt == pytest.approx(d.t[1] - d.t[0])
    state = s.state[0].copy()
    run = [state]
    for k in range(d.T - 1):
        state = ctl.plant_step(state, ctl.step(d.t[k], state, d.frames))
        run.append(state)
    assert np.array_equal(np.asarray(run), s.state)
    assert ctl.replans == 1

    def angle(q, p):
        return np.degrees(2 * np.arccos(min(1.0, abs(float(np.dot(q, p))))))

    pushed = tpgmm.ManifoldController(rskill, d.t)
    state = s.state[0].copy()
    angles = []
    for k in range(d.T - 1):
        if k == 15:  # the pose turned about z: q <- exp(u) q, the tangent convention's push
            u = np.array([0.0, 0.0, 0.2])
            th = np.linalg.norm(u)
            e = np.concatenate([np.sin(th) * u / th, [np.cos(th)]])
            x, y, z, w = state[3:7]
            ex, ey, ez, ew = e
            state = state.copy()
            state[3:7] = [ew * x + w * ex + (ey * z - ez * y), ew * y + w * ey + (ez * x - ex * z),
                          ew * z + w * ez + (ex * y - ey * x), ew * w - (ex * x + ey * y + ez * z)]
            at_push = angle(state[3:7], s.state[k][3:7])
        state = pushed.plant_step(state, pushed.step(d.t[k], state, d.frames))
        angles.append(angle(state[3:7], s.state[k + 1][3:7]))
        assert abs(np.linalg.norm(state[3:7]) - 1) <= 1e-12
    assert at_push == pytest.approx(np.degrees(0.4), abs=1e-9)  # 2 |u| = 22.9 degrees
    # angles[k] is at sample k + 1: the push acts at sample 15 and is answered at once
    assert 0 < angles[15] < at_push, angles[15]
    dt = d.t[1] - d.t[0]
    assert max(angles[15 + int(round(0.1 / dt)):]) < 3.0, angles
    with pytest.raises(tpgmm.InvalidInput, match="state has 12 values, expected 13"):
        ctl.step(d.t[0], np.zeros(12), d.frames)


# ---- (5) the estimator --------------------------------------------------------------------------


def test_predict_with_the_lqt_controller(skill, situations):
    """predict(controller="lqt") returns the position block of lqt()'s states (bit for bit,
    the same library call), and return_cov the GMR covariance, the same as without a
    controller; the default is unchanged (tpgmm.reproduce's mean, bit for bit); every form of
    frames gives the same numbers."""
    est = tpgmm.TaskParameterizedGMM.from_skill(skill)
    d = situations[3]
    D = d.D
    for kw in ({}, dict(order=3, r=1e-2, target="components"), dict(x0=[-0.4, 0.1])):
        ref = tpgmm.lqt(skill, d.frames, d.t, smooth=2, **kw)
        y = est.predict(d.frames, d.t, smooth=2, controller="lqt", **kw)
        assert y.shape == (len(d.t), D) and y.flags["C_CONTIGUOUS"]
        assert np.array_equal(y, ref.x[:, :D])
        y2, cov = est.predict(d.frames, d.t, return_cov=True, smooth=2, controller="lqt", **kw)
        assert np.array_equal(y2, y)
        assert np.array_equal(cov, est.predict(d.frames, d.t, return_cov=True, smooth=2)[1])
        assert np.array_equal(cov, ref.sigma)
    # LQT is not the GMR mean (it starts on it, then tracks with a lag and a finite stiffness).
    mean = est.predict(d.frames, d.t)
    assert np.array_equal(mean, tpgmm.reproduce(skill, d.frames, d.t, covariance=False)[0])
    y = est.predict(d.frames, d.t, controller="lqt")
    assert np.array_equal(y[0], mean[0]) and 0 < np.abs(y - mean).max() < 0.1
    assert np.array_equal(est.predict(d.frames, d.t, controller="none"), mean)
    stacked = (np.stack([f.A for f in d.frames]), np.stack([f.b for f in d.frames]))
    assert np.array_equal(est.predict(stacked, d.t, controller="lqt"), y)


def test_predict_rejects_bad_controller_options(skill, situations):
    est = tpgmm.TaskParameterizedGMM.from_skill(skill)
    d = situations[0]
    for kw, word in [(dict(controller="mpc"), "controller must be None, 'none' or 'lqt'"),
                     (dict(order=2), "order need controller='lqt'"),
                     (dict(controller="lqt", gain=2), "unexpected keyword gain"),
                     (dict(controller="lqt", r=0.0), "r must be"),
                     (dict(controller="lqt", x0=[1.0]), "x0")]:
        with pytest.raises(tpgmm.InvalidInput, match=re.escape(word)):
            est.predict(d.frames, d.t, **kw)
    with pytest.raises(tpgmm.NotFittedError):
        tpgmm.TaskParameterizedGMM().predict(d.frames, d.t, controller="lqt")


def test_the_control_example_in_the_docs_runs(tmp_path, monkeypatch, data_dir):
    text = (REPO / "docs" / "PYTHON.md").read_text()
    section = text.split("## A skill as a controller", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```py\n(.*?)```", section, flags=re.S)
    assert blocks, "no ```py block in the section"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(blocks[0].replace('"data/', f'"{data_dir}/'), "docs/PYTHON.md", "exec"),
         namespace)
    assert isinstance(namespace["ctl"], tpgmm.Controller) and namespace["ctl"].replans >= 1
