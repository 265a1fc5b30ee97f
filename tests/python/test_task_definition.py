"""Tasks a person defines, from Python (tpgmm/task.hpp; docs/FORMATS.md "Tasks"): strokes made
demonstrations against closed forms, a situation's frames from markers, the demonstrations file's
task written and read back, and bad input refused with its reason."""
import json
import math

import numpy as np
import pytest

import tpgmm

REACHING = {"frames": [{"name": "start", "kind": "stroke-start"},
                       {"name": "target", "kind": "point"},
                       {"name": "approach", "kind": "relative", "of": "target", "towards": "start"}]}


def rotation(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def line_stroke(p, q, n=25, still=3):
    """p to q at constant speed, 10 ms apart, with `still` repeats at both ends (press, stop)."""
    k = np.clip(np.arange(n + 2 * still) - still, 0, n - 1) / (n - 1)
    pts = np.asarray(p) + np.outer(k, np.subtract(q, p))
    return np.column_stack([10.0 * np.arange(len(k)), pts])


def test_sweeping_task_is_the_papers():
    assert tpgmm.sweeping_task() == {"frames": [{"name": "start", "kind": "stroke-start"},
                                                {"name": "object", "kind": "point"},
                                                {"name": "dustpan", "kind": "stroke-end"}]}


def test_a_straight_stroke_lies_on_its_line_with_a1_frames():
    # The spline of a path at constant speed is the path (1e-12); the still ends are trimmed, so
    # y_1 = p, y_T = q; stroke-start's axis points along the line, the relative frame sits at the
    # target with its axis towards the start (closed forms, 1e-12).
    p, q, g = (-0.8, 0.1), (0.6, 0.4), (0.7, 0.45)
    d = tpgmm.demonstration_from_stroke("a", line_stroke(p, q), REACHING,
                                        {"target": {"at": np.array(g)}}, samples=60)
    assert d.T == 60 and d.P == 3
    expected = np.asarray(p) + np.outer(d.t, np.subtract(q, p))
    np.testing.assert_allclose(d.y, expected, rtol=0, atol=1e-12)
    u = np.subtract(q, p) / np.linalg.norm(np.subtract(q, p))
    np.testing.assert_allclose(d.frames[0].A[:, 0], u, atol=1e-12)
    np.testing.assert_allclose(d.frames[0].b, p, atol=1e-12)
    np.testing.assert_allclose(d.frames[1].A, np.eye(2), atol=0)
    w = np.subtract(d.y[0], g) / np.linalg.norm(np.subtract(d.y[0], g))
    np.testing.assert_allclose(d.frames[2].A[:, 0], w, atol=1e-12)
    np.testing.assert_allclose(d.frames[2].b, g, atol=0)
    m = tpgmm.task_markers(REACHING, d)
    assert set(m) == {"start", "target"}
    assert math.isclose(m["start"]["angle"], math.atan2(u[1], u[0]), abs_tol=1e-12)


def test_markers_give_the_situations_frames():
    markers = {"start": {"at": [-0.7, 0.0], "angle": 0.4}, "target": {"at": [0.5, 0.5]}}
    f = tpgmm.task_frames(REACHING, markers)
    np.testing.assert_allclose(f[0].A, rotation(0.4), atol=1e-15)
    np.testing.assert_allclose(f[1].A, np.eye(2), atol=0)
    ang = math.atan2(0.0 - 0.5, -0.7 - 0.5)
    np.testing.assert_allclose(f[2].A, rotation(ang), atol=1e-15)
    np.testing.assert_allclose(f[2].b, [0.5, 0.5], atol=0)


def test_the_file_carries_its_task(tmp_path):
    demos = [tpgmm.demonstration_from_stroke(f"d{k}", line_stroke((-0.8, 0.1 * k), (0.6, 0.4)),
                                             REACHING, {"target": {"at": [0.7, 0.5]}}, samples=40)
             for k in range(3)]
    path = tmp_path / "reach.json"
    tpgmm.save_demonstrations(path, demos, task=REACHING)
    assert tpgmm.read_task(path) == REACHING
    back = tpgmm.load_demonstrations(path)  # the reader that does not need the task ignores it
    np.testing.assert_array_equal(back[1].y, demos[1].y)
    assert json.loads(path.read_text())["task"] == REACHING
    plain = tmp_path / "plain.json"
    tpgmm.save_demonstrations(plain, demos)
    assert tpgmm.read_task(plain) is None


@pytest.mark.parametrize("task,markers,words", [
    ({"frames": [{"name": "a", "kind": "circle"}]}, None, "unknown kind 'circle'"),
    ({"frames": []}, None, "1 to 8 frames"),
    (REACHING, {"goal": {"at": [0, 0]}}, "no frame of this name"),
    (REACHING, {"approach": {"at": [0, 0]}}, "relative"),
    (REACHING, {}, "'target' has no marker"),
    (REACHING, {"target": {"at": [float("nan"), 0]}}, "NaN"),
    ("sweeping", None, "expected a dict"),
])
def test_bad_input_is_refused(task, markers, words):
    with pytest.raises(tpgmm.InvalidInput, match=words):
        tpgmm.demonstration_from_stroke("x", line_stroke((0, 0), (1, 0)), task, markers)


def test_a_stroke_that_does_not_move_is_refused():
    still = np.column_stack([np.arange(10.0), np.zeros(10), np.zeros(10)])
    with pytest.raises(tpgmm.InvalidInput, match="at least 4 points"):
        tpgmm.demonstration_from_stroke("x", still, None, {"object": {"at": [0, 0]}})
    with pytest.raises(tpgmm.InvalidInput, match="N x 3"):
        tpgmm.demonstration_from_stroke("x", np.zeros((5, 2)))


def test_the_tool_imports_trajectories_by_a_task(cli, tmp_path):
    # tpgmm import --task: the studio's saved file names the task; frames of CSV trajectories by
    # its kinds, against closed forms (A.1 at the first sample towards the 4th; the relative frame
    # at the target towards the start's origin; 1e-12), and the file written carries the task.
    studio_file = tmp_path / "studio.json"
    demo = tpgmm.demonstration_from_stroke("s", line_stroke((-0.8, 0.1), (0.6, 0.4)), REACHING,
                                           {"target": {"at": [0.7, 0.5]}}, samples=40)
    tpgmm.save_demonstrations(studio_file, [demo], task=REACHING)
    u = np.linspace(0, 1, 30)
    ys = {"a": np.column_stack([-0.8 + 1.5 * u, 0.2 * np.sin(3 * u)]),
          "b": np.column_stack([-0.6 + 1.2 * u, -0.3 + 0.5 * u ** 2])}
    csv = tmp_path / "strokes.csv"
    csv.write_text("demo,t,x,y\n" + "".join(f"{n},{t},{p[0]!r},{p[1]!r}\n"
                                             for n, y in ys.items() for t, p in zip(u, y)))
    targets = {"a": [0.7, 0.2], "b": [0.6, 0.2]}
    points = tmp_path / "targets.json"
    points.write_text(json.dumps({n: {"target": g} for n, g in targets.items()}))
    out = tmp_path / "demos.json"
    cli("import", str(csv), "--task", str(studio_file), "--points", str(points), "-o", str(out))
    assert tpgmm.read_task(out) == REACHING
    for d in tpgmm.load_demonstrations(out):
        y, g = ys[d.name], np.array(targets[d.name])
        v = (y[3] - y[0]) / np.linalg.norm(y[3] - y[0])
        np.testing.assert_allclose(d.frames[0].A[:, 0], v, atol=1e-12)
        np.testing.assert_allclose(d.frames[0].b, y[0], atol=1e-12)
        np.testing.assert_allclose(d.frames[1].b, g, atol=0)
        w = (y[0] - g) / np.linalg.norm(y[0] - g)
        np.testing.assert_allclose(d.frames[2].A[:, 0], w, atol=1e-12)
    # a marker of the wrong shape: one line, exit 2, nothing written
    points.write_text(json.dumps({"a": {"target": [0.7, 0.2, 1.0]}}))
    bad = tmp_path / "bad.json"
    r = cli("import", str(csv), "--task", str(studio_file), "--points", str(points), "-o",
            str(bad), check=False)
    assert r.returncode == 2 and "must be [x, y]" in r.stderr and not bad.exists()
