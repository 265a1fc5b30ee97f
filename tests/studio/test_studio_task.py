"""The studio's routes for tasks a person defines (docs/STUDIO.md "Tasks"), against a running
`tpgmm studio`: strokes made demonstrations by the task's frame kinds, checked against the frames'
closed forms; reproductions for markers equal to those for the same frames given explicitly; the
demonstrations file with its task read by the tool; bad tasks and markers refused (400).

Run: TPGMM_CLI=build/tpgmm /usr/bin/python3 -m pytest -q tests/studio/test_studio_task.py
"""
from __future__ import annotations

import json
import math

import pytest

from test_studio_api import all_close, close, files_dir, post, run_tool, server  # noqa: F401

# start: where the stroke starts; target: a point the person places; approach: at the target,
# oriented towards the start (a frame relative to two others).
REACHING = {"frames": [{"name": "start", "kind": "stroke-start"},
                       {"name": "target", "kind": "point"},
                       {"name": "approach", "kind": "relative", "of": "target", "towards": "start"}]}
TARGETS = [(0.7, 0.3), (0.5, -0.4), (0.9, 0.0), (0.6, 0.5)]
STARTS = [(-0.8, -0.2), (-0.7, 0.2), (-0.9, 0.0), (-0.6, -0.4)]


def stroke(s, g, bend, n=40):
    """A bent path from s to g, one point every 10 ms (a quadratic Bezier through a side point)."""
    mx, my = (s[0] + g[0]) / 2, (s[1] + g[1]) / 2
    dx, dy = g[0] - s[0], g[1] - s[1]
    c = (mx - bend * dy, my + bend * dx)
    pts = []
    for k in range(n):
        u = k / (n - 1)
        x = (1 - u) ** 2 * s[0] + 2 * u * (1 - u) * c[0] + u * u * g[0]
        y = (1 - u) ** 2 * s[1] + 2 * u * (1 - u) * c[1] + u * u * g[1]
        pts.append([10.0 * k, x, y])
    return pts


def rotation(angle):
    c, s = math.cos(angle), math.sin(angle)
    return [[c, -s], [s, c]]


def axis_frame(origin, towards):
    """A.1: at `origin`, first axis the unit vector towards `towards`."""
    return {"A": rotation(math.atan2(towards[1] - origin[1], towards[0] - origin[0])),
            "b": list(origin)}


@pytest.fixture(scope="module")
def taught(server):  # noqa: F811
    demos, markers = [], []
    for k, (s, g) in enumerate(zip(STARTS, TARGETS)):
        status, a = post(server, "demonstration",
                         {"name": f"reach{k}", "stroke": stroke(s, g, 0.15 * (k - 1.5)),
                          "task": REACHING, "samples": 100,
                          "markers": {"target": {"at": list(g)}, "start": {"at": [0, 0],
                                                                           "angle": 0}}})
        assert status == 200, a
        demos.append(a["demonstration"])
        markers.append(a["markers"])
    file = {"format": "tpgmm.demonstrations", "version": 1, "dim": 2, "frames": 3,
            "task": REACHING, "demos": demos}
    status, a = post(server, "fit", {"demonstrations": file, "k": 3, "reg": 1e-4})
    assert status == 200, a
    return {"demos": demos, "markers": markers, "file": file, "skill": a["skill"]}


def test_stroke_frames_follow_the_task_kinds(taught):
    # stroke-start: b = the first sample, first axis towards the 4th (A.1); point: A = I at the
    # marker; relative: at the target, first axis towards the start frame's origin (1e-12: the
    # server computes the same closed forms in double precision).
    for d, m, g in zip(taught["demos"], taught["markers"], TARGETS):
        y = d["y"]
        start = d["frames"][0]
        assert all_close(start, axis_frame(y[0], y[3]))
        assert all_close(d["frames"][1], {"A": [[1, 0], [0, 1]], "b": list(g)})
        assert all_close(d["frames"][2], axis_frame(g, y[0]))
        # the answer's markers: the start snapped to the stroke, the target as placed, no
        # marker for the relative frame
        assert set(m) == {"start", "target"}
        assert all_close(m["start"]["at"], y[0])
        assert close(m["start"]["angle"], math.atan2(y[3][1] - y[0][1], y[3][0] - y[0][0]))
        assert all_close(m["target"]["at"], list(g))


def test_reproduction_for_markers_equals_the_explicit_frames(server, taught):  # noqa: F811
    # A new situation by its markers, and the same situation as frames built here from the kinds'
    # closed forms: the same reproduction (1e-12, the same library code on the same numbers).
    start, angle, target = [-0.75, 0.1], 0.3, [0.8, 0.2]
    markers = {"start": {"at": start, "angle": angle}, "target": {"at": target}}
    frames = [{"A": rotation(angle), "b": start}, {"A": [[1, 0], [0, 1]], "b": target},
              axis_frame(target, start)]
    status, by_markers = post(server, "reproduce", {"skill": taught["skill"], "task": REACHING,
                                                    "markers": markers, "samples": 100})
    assert status == 200, by_markers
    status, by_frames = post(server, "reproduce", {"skill": taught["skill"], "frames": frames,
                                                   "samples": 100})
    assert status == 200, by_frames
    assert all_close(by_markers["mean"], by_frames["mean"])
    assert all_close(by_markers["sigma"], by_frames["sigma"])
    # The skill reaches the target it is given: the demonstrations end on theirs, so the
    # reproduction ends within the demonstrations' own end spread of it (the largest distance
    # of a demonstration's last sample from its target, plus 0.05 for the GMR's smoothing).
    spread = max(math.dist(d["y"][-1], g) for d, g in zip(taught["demos"], TARGETS))
    assert math.dist(by_markers["mean"][-1], target) < spread + 0.05


def test_the_tool_reads_a_demonstrations_file_with_its_task(taught, tmp_path):
    path = tmp_path / "reach.json"
    path.write_text(json.dumps(taught["file"]))
    out = tmp_path / "skill.json"
    run_tool("fit", str(path), "-k", "3", "-o", str(out))
    # the tool ignores the task and learns what the studio learned from the same demonstrations
    # (the same EM on the same numbers: 1e-12)
    skill = json.loads(out.read_text())
    assert all_close(skill["model"], taught["skill"]["model"])
    info = json.loads(run_tool("info", str(out), "--format", "json"))
    assert info["frames"] == 3 and info["memory_demos"] == 4


@pytest.mark.parametrize("change,words", [
    ({"task": {"frames": [{"name": "a", "kind": "circle"}]}}, "unknown kind 'circle'"),
    ({"task": {"frames": [{"name": "a", "kind": "point"}, {"name": "a", "kind": "point"}]}},
     "used twice"),
    ({"task": {"frames": [{"name": "start", "kind": "stroke-start"},
                          {"name": "target", "kind": "point"}]}}, "markers are the task's"),
    ({"markers": {"start": {"at": [0, 0], "angle": 0}, "target": {"at": [1, 0]},
                  "approach": {"at": [0, 0]}}}, "relative"),
    ({"markers": {"start": {"at": [0, 0]}, "target": {"at": [1, 0]}}}, "angle"),
    ({"markers": {"start": {"at": [0, 0], "angle": 0}}}, "'target' has no marker"),
    ({"markers": {"start": {"at": [0, 0], "angle": 0}, "target": {"at": [0, 0]}}}, "coincide"),
    ({"markers": {"start": {"at": [0, 0], "angle": 0}, "target": {"at": [500, 0]}}},
     "workspace"),
    ({"task": None}, "no frame of this name"),  # the sweeping default has no target
])
def test_bad_tasks_and_markers(server, taught, change, words):  # noqa: F811
    body = {"skill": taught["skill"], "task": REACHING, "samples": 50,
            "markers": {"start": {"at": [-0.7, 0], "angle": 0}, "target": {"at": [0.7, 0]}},
            **change}
    status, a = post(server, "reproduce", body)
    assert status == 400, a
    assert words in a["error"], a["error"]


def test_bad_stroke_task(server):  # noqa: F811
    # a stroke-end frame needs the stroke to move at its end; a point frame needs its marker
    status, a = post(server, "demonstration", {"name": "x", "stroke": stroke((0, 0), (1, 0), 0),
                                               "task": REACHING, "markers": {}})
    assert status == 400 and "'target' has no marker" in a["error"], a
