"""The paper's tasks from Python: the generators against `tpgmm generate`, Appendix A's frames.

- make_sweeping / make_grid / make_sleeve / make_task give the demonstrations `tpgmm generate`
  writes, bit for bit, and task_to_json is that file's text;
- the frame builders are Appendix A's: A orthonormal with det +1 built from v1 = unit(p2 - p1),
  b = p1, the identity frame, the pose frames blockdiag(R, I_4) and [p1; q];
- bad input raises ValueError (tpgmm.InvalidInput) with the library's message.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import tpgmm

# `tpgmm generate TASK` options and the same options as Python keywords.
GENERATE_CASES = {
    "sweeping-seed-3": ("sweeping", ["--seed", 3], {"seed": 3}),
    "sweeping-samples-50": ("sweeping", ["--seed", 3, "--samples", 50], {"seed": 3, "samples": 50}),
    "sweeping-largest-seed": ("sweeping", ["--seed", 2**64 - 1], {"seed": 2**64 - 1}),
    "grid": ("grid", [], {}),
    "sleeve-seed-3": ("sleeve", ["--seed", 3], {"seed": 3}),
}


def bits(a) -> np.ndarray:
    """The float64 entries as their 64-bit patterns: equal bits, not just equal values."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_same_bits(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    np.testing.assert_array_equal(bits(a), bits(b))


def assert_same_frame(f: tpgmm.Frame, g: tpgmm.Frame):
    assert_same_bits(f.A, g.A)
    assert_same_bits(f.b, g.b)


def assert_same_demos(a: list, b: list):
    assert [d.name for d in a] == [d.name for d in b]
    for x, y in zip(a, b):
        assert_same_bits(x.t, y.t)
        assert_same_bits(x.y, y.y)
        assert len(x.frames) == len(y.frames)
        for f, g in zip(x.frames, y.frames):
            assert isinstance(f, tpgmm.Frame) and isinstance(g, tpgmm.Frame)  # constant frames
            assert_same_frame(f, g)


def raises(fn, message: str):
    """fn() raises tpgmm.InvalidInput (a ValueError) with exactly this message."""
    with pytest.raises(ValueError) as err:
        fn()
    assert isinstance(err.value, tpgmm.InvalidInput)
    assert str(err.value) == message


# ---- the generators equal the tool -------------------------------------------------------------

def test_sweeping_seed_3_equals_tpgmm_generate(cli, tmp_path):
    path = tmp_path / "sweeping.json"
    cli("generate", "sweeping", "-o", path, "--seed", 3, "-q")
    task = tpgmm.make_sweeping(seed=3)
    assert_same_demos(task.demos, tpgmm.load_demonstrations(path))
    assert (task.task, task.seed) == ("sweeping", 3)
    assert task.learn == [f"demo{k:02d}" for k in range(1, 7)]
    assert task.add == [f"demo{k:02d}" for k in range(7, 11)]
    assert task.distant == []
    d = task.demos[0]
    assert (len(task.demos), d.T, d.D, d.P) == (10, 200, 2, 3)


@pytest.mark.parametrize("case", GENERATE_CASES)
def test_generators_equal_tpgmm_generate(case, cli, tmp_path):
    name, args, kwargs = GENERATE_CASES[case]
    path = tmp_path / f"{name}.json"
    cli("generate", name, "-o", path, *args, "-q")
    task = {"sweeping": tpgmm.make_sweeping, "grid": tpgmm.make_grid,
            "sleeve": tpgmm.make_sleeve}[name](**kwargs)
    text = path.read_text()
    assert tpgmm.task_to_json(task) == text  # the file, byte for byte
    assert_same_demos(task.demos, tpgmm.load_demonstrations(path))
    assert_same_demos(task.demos, tpgmm.demonstrations_from_json(tpgmm.task_to_json(task)))
    written = json.loads(text)
    assert written["groups"] == task.groups == {"learn": task.learn, "add": task.add,
                                                "distant": task.distant}
    assert written["description"] == task.description
    assert written["source"] == (f"tpgmm generate {name} --seed {task.seed} "
                                 f"--samples {task.demos[0].T}")
    assert task.seed == kwargs.get("seed", 1)
    assert task.demos[0].T == kwargs.get("samples", 200)


@pytest.mark.parametrize("name", ["sweeping", "grid", "sleeve"])
def test_make_task_is_the_named_generator(name):
    assert tpgmm.task_names() == ["sweeping", "grid", "sleeve"]
    by_name = tpgmm.make_task(name, seed=5, samples=40)
    direct = getattr(tpgmm, f"make_{name}")(seed=5, samples=40)
    assert by_name.task == name
    assert tpgmm.task_to_json(by_name) == tpgmm.task_to_json(direct)


def test_task_sets_hold_their_groups():
    sleeve = tpgmm.make_sleeve()
    assert repr(sleeve) == "TaskSet('sleeve', seed=1, demos=11, learn=4, add=4, distant=3)"
    assert (len(sleeve.learn), len(sleeve.add), len(sleeve.distant)) == (4, 4, 3)
    assert [d.name for d in sleeve.demos] == sleeve.learn + sleeve.add + sleeve.distant
    d = sleeve.demos[0]
    assert (d.D, d.P) == (7, 3)
    grid = tpgmm.make_grid()
    assert (len(grid.demos), len(grid.learn), len(grid.add)) == (25, 9, 16)
    picked = grid.select(["demo12", grid.learn[0]])
    assert [p.name for p in picked] == ["demo12", "demo01"]
    assert_same_demos(picked, [grid.demos[11], grid.demos[0]])
    assert "Sweeping" in tpgmm.make_sweeping().description
    # Read-only values; demos is a copy.
    with pytest.raises(AttributeError):
        grid.seed = 2
    grid.demos.clear()
    assert len(grid.demos) == 25


def test_a_seed_gives_the_same_demonstrations_and_another_seed_others():
    a, b = tpgmm.make_sweeping(seed=11), tpgmm.make_sweeping(seed=11)
    assert_same_demos(a.demos, b.demos)
    c = tpgmm.make_sweeping(seed=12)
    assert not np.array_equal(a.demos[0].y, c.demos[0].y)
    assert tpgmm.make_sweeping().seed == 1  # TaskOptions' default


def test_generated_demonstrations_learn_and_add():
    task = tpgmm.make_sweeping(seed=3)
    skill = tpgmm.fit(task.select(task.learn), K=4)
    added = tpgmm.add_by_direct_update(skill, task.select(task.add)).skill
    assert added.memory.sample_count == 10 * 200


# ---- Appendix A frames -------------------------------------------------------------------------

def assert_orthonormal(A):
    A = np.asarray(A)
    np.testing.assert_allclose(A.T @ A, np.eye(A.shape[0]), rtol=0, atol=1e-15)
    assert np.linalg.det(A) == pytest.approx(1.0, abs=1e-15)


def test_2d_frame_from_points_is_appendix_a():
    rng = np.random.default_rng(4)
    for _ in range(20):
        p1, p2 = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        f = tpgmm.frame_from_points(p1, p2)
        A = np.asarray(f.A)
        assert A.shape == (2, 2)
        assert_orthonormal(A)
        v1 = (p2 - p1) / np.linalg.norm(p2 - p1)
        np.testing.assert_allclose(A[:, 0], v1, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(A[:, 1], [-A[1, 0], A[0, 0]])  # v1 turned by +90 degrees
        assert_same_bits(f.b, p1)  # b = p1 (eq. 19)
        assert_same_bits(tpgmm.orientation_from_points(p1, p2), A)
    # Lists work as arrays do; the axes point the expected way.
    np.testing.assert_allclose(tpgmm.orientation_from_points([0, 0], [0, 3]),
                               [[0, -1], [1, 0]], rtol=0, atol=1e-16)


def test_3d_frame_from_points_is_appendix_a():
    rng = np.random.default_rng(5)
    for _ in range(20):
        p1, p2 = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        f = tpgmm.frame_from_points(p1, p2)
        A = np.asarray(f.A)
        assert A.shape == (3, 3)
        assert_orthonormal(A)
        v1 = (p2 - p1) / np.linalg.norm(p2 - p1)
        vertical = abs(v1[2]) > np.cos(np.radians(8))
        ref = np.array([0.0, 1.0, 0.0]) if vertical else np.array([0.0, 0.0, 1.0])
        v2 = np.cross(ref, v1)
        v2 /= np.linalg.norm(v2)
        np.testing.assert_allclose(A[:, 0], v1, rtol=0, atol=1e-15)
        np.testing.assert_allclose(A[:, 1], v2, rtol=0, atol=1e-15)
        np.testing.assert_allclose(A[:, 2], np.cross(v1, v2), rtol=0, atol=1e-15)
        if not vertical:
            assert A[2, 1] == 0.0  # v2 is horizontal: the end-effector perpendicular to the ground
        assert_same_bits(f.b, p1)


def test_3d_frame_near_vertical_uses_e_y():
    # p2 - p1 is 0.57 degrees from vertical: v2 = e_y x v1 / |e_y x v1|.
    p1, p2 = np.array([0.2, 0.1, 0.0]), np.array([0.21, 0.1, 1.0])
    A = np.asarray(tpgmm.orientation_from_points(p1, p2))
    assert_orthonormal(A)
    v1 = (p2 - p1) / np.linalg.norm(p2 - p1)
    v2 = np.cross([0.0, 1.0, 0.0], v1)
    np.testing.assert_allclose(A[:, 1], v2 / np.linalg.norm(v2), rtol=0, atol=1e-15)


@pytest.mark.parametrize("D", [1, 2, 3, 7])
def test_identity_frame_is_a_identity_and_b_p1(D):
    p1 = np.linspace(-1.0, 2.0, D)
    f = tpgmm.identity_frame(p1)
    assert_same_bits(f.A, np.eye(D))
    assert_same_bits(f.b, p1)


def test_pose_frames_are_eq_20_21():
    p1, p2, q = np.array([0.6, 0.2, 0.5]), np.array([0.4, 0.3, 0.3]), np.array([1.0, 0, 0, 0])
    f = tpgmm.pose_frame_from_points(p1, p2, q)
    A = np.asarray(f.A)
    assert A.shape == (7, 7) and f.D == 7
    assert_same_bits(A[:3, :3], tpgmm.orientation_from_points(p1, p2))
    assert_same_bits(A[3:, 3:], np.eye(4))
    assert not A[:3, 3:].any() and not A[3:, :3].any()
    assert_orthonormal(A)
    assert_same_bits(f.b, np.concatenate([p1, q]))
    e = tpgmm.pose_identity_frame(p1, q)
    assert_same_bits(e.A, np.eye(7))
    assert_same_bits(e.b, np.concatenate([p1, q]))


def test_frame_from_trajectory_uses_the_sample_offset_away():
    y = np.asarray(tpgmm.make_sweeping(seed=3).demos[0].y)
    T = y.shape[0]
    assert_same_frame(tpgmm.frame_from_trajectory(y, 0), tpgmm.frame_from_points(y[0], y[3]))
    assert_same_frame(tpgmm.frame_from_trajectory(y, T - 1, -3),
                      tpgmm.frame_from_points(y[T - 1], y[T - 4]))
    assert_same_frame(tpgmm.frame_from_trajectory(y, 10, offset=5),
                      tpgmm.frame_from_points(y[10], y[15]))


def test_generated_frames_are_the_builders():
    # Sweeping (A.1): start from samples 0 and 3, object identity, dustpan from T-1 and T-4.
    for d in tpgmm.make_sweeping(seed=3).demos:
        start, obj, dustpan = d.frames
        assert_same_frame(start, tpgmm.frame_from_trajectory(d.y, 0, 3))
        assert_same_frame(obj, tpgmm.identity_frame(obj.b))
        assert_same_frame(dustpan, tpgmm.frame_from_trajectory(d.y, d.T - 1, -3))
    # Sleeve (A.2, Table 1): hand (p2 the elbow), elbow identity, shoulder (p2 the elbow).
    for d in tpgmm.make_sleeve(seed=3).demos:
        hand, elbow, shoulder = d.frames
        E, q = np.asarray(elbow.b[:3]), np.asarray(elbow.b[3:])
        np.testing.assert_array_equal(q, [1.0, 0.0, 0.0, 0.0])
        assert_same_frame(elbow, tpgmm.pose_identity_frame(E, q))
        assert_same_frame(hand, tpgmm.pose_frame_from_points(hand.b[:3], E, hand.b[3:]))
        assert_same_frame(shoulder, tpgmm.pose_frame_from_points(shoulder.b[:3], E, q))


# ---- bad input ---------------------------------------------------------------------------------

def test_coinciding_points_are_the_librarys_message():
    message = "orientation_from_points: the two points coincide (|p2 - p1| = 0.000000)"
    raises(lambda: tpgmm.frame_from_points([0.5, 1.0], [0.5, 1.0]), message)
    raises(lambda: tpgmm.orientation_from_points([1, 2, 3], [1, 2, 3]), message)
    raises(lambda: tpgmm.pose_frame_from_points([1, 2, 3], [1, 2, 3], [1, 0, 0, 0]), message)
    y = np.zeros((10, 2))
    raises(lambda: tpgmm.frame_from_trajectory(y, 0), message)


def test_bad_points():
    raises(lambda: tpgmm.frame_from_points([0, 0], [1, 0, 0]),
           "orientation_from_points: p1 and p2 must both have 2 or 3 entries (got 2 and 3)")
    raises(lambda: tpgmm.orientation_from_points([0, 0, 0, 0], [1, 0, 0, 0]),
           "orientation_from_points: p1 and p2 must both have 2 or 3 entries (got 4 and 4)")
    raises(lambda: tpgmm.frame_from_points([0, np.nan], [1, 0]),
           "orientation_from_points: a point has a non-finite entry")
    raises(lambda: tpgmm.frame_from_points([[0, 0]], [1, 0]),
           "frame_from_points: p1 must be a 1-D array (one entry per element), got a 2-D array "
           "of shape (1, 2)")
    raises(lambda: tpgmm.orientation_from_points("ab", [1, 0]),
           "orientation_from_points: p1 must be an array of numbers, got str")
    raises(lambda: tpgmm.identity_frame([]), "identity_frame: p1 must be finite and non-empty")
    raises(lambda: tpgmm.identity_frame([0.0, np.inf]),
           "identity_frame: p1 must be finite and non-empty")


def test_bad_pose_arguments():
    raises(lambda: tpgmm.pose_frame_from_points([0, 0], [1, 0], [1, 0, 0, 0]),
           "pose_frame_from_points: p1 must have 3 entries and q 4 ([qx qy qz qw]); got 2 and 4")
    raises(lambda: tpgmm.pose_identity_frame([0, 0, 0], [1, 0, 0]),
           "pose_identity_frame: p1 must have 3 entries and q 4 ([qx qy qz qw]); got 3 and 3")
    raises(lambda: tpgmm.pose_identity_frame([0, 0, 0], [np.nan, 0, 0, 1]),
           "pose_identity_frame: non-finite entry")


def test_bad_trajectory_samples():
    y = np.asarray(tpgmm.make_sweeping(samples=20).demos[0].y)
    raises(lambda: tpgmm.frame_from_trajectory(y, 19),
           "frame_from_trajectory: samples 19 and 22 must be distinct and within the 20 samples")
    raises(lambda: tpgmm.frame_from_trajectory(y, -1, 3),  # not wrapped as a Python index
           "frame_from_trajectory: samples -1 and 2 must be distinct and within the 20 samples")
    raises(lambda: tpgmm.frame_from_trajectory(y, 4, 0),
           "frame_from_trajectory: samples 4 and 4 must be distinct and within the 20 samples")
    raises(lambda: tpgmm.frame_from_trajectory(y[:, 0], 0),
           "frame_from_trajectory: y must be a 2-D array (rows x columns), got a 1-D array of "
           "shape (20,)")


def test_bad_task_options(cli, tmp_path):
    for make in (tpgmm.make_sweeping, tpgmm.make_grid, tpgmm.make_sleeve):
        raises(lambda: make(samples=19), "task: samples must be at least 20 (got 19)")
    raises(lambda: tpgmm.make_task("sweeping", samples=0),
           "task: samples must be at least 20 (got 0)")
    raises(lambda: tpgmm.make_task("dusting"),
           "unknown task 'dusting' (expected sweeping, grid or sleeve)")
    raises(lambda: tpgmm.make_sweeping().select(["demo01", "demo11"]),
           "task 'sweeping': no demonstration named 'demo11'")
    with pytest.raises(TypeError):
        tpgmm.make_sweeping(seed=-1)  # seeds are unsigned 64-bit, as the tool's --seed
    with pytest.raises(TypeError):
        tpgmm.make_sweeping(3)  # TaskOptions are keywords
    # The tool refuses the same samples (its own option check; exit code 2 for bad input).
    tool = cli("generate", "sweeping", "-o", tmp_path / "x.json", "--samples", 19, check=False)
    assert tool.returncode != 0 and not (tmp_path / "x.json").exists()


def test_every_task_function_documents_shapes():
    for name in ["orientation_from_points", "frame_from_points", "identity_frame",
                 "frame_from_trajectory", "pose_frame_from_points", "pose_identity_frame",
                 "make_sweeping", "make_grid", "make_sleeve", "make_task", "task_to_json"]:
        doc = getattr(tpgmm, name).__doc__
        assert doc and (" x " in doc), f"{name} does not state array shapes"
    assert " x " in tpgmm.TaskSet.__doc__
    for name in ["TaskSet", "make_sweeping", "frame_from_points", "task_names", "task_to_json"]:
        assert name in tpgmm.__all__
