"""POST /api/reproduce with a riemannian skill (docs/STUDIO.md, "The viewer"), against a running
`tpgmm studio`: the orientation task's demonstrations made by `tpgmm generate sleeve` (3-D
positions and unit quaternions, space R3 x S3, 3 frames), a skill fitted by `tpgmm fit --geometry
riemannian`. Each answer is checked against `tpgmm reproduce` on the same skill and situation
(the same library code on the same numbers: 1e-12 relative), its quaternions against the unit
sphere (1e-12: the manifold GMR returns them normalised by construction), and against an
invariant the tool does not check: the same translation of every frame moves the reproduced
positions by it and leaves the orientations as they were. Then every bad input is 400 with its
one-line message.

Run: TPGMM_CLI=build/tpgmm /usr/bin/python3 -m pytest -q tests/studio/test_studio_riemannian.py
"""
from __future__ import annotations

import json
import math

import pytest

from test_studio_api import all_close, close, files_dir, post, request, run_tool, server  # noqa: F401

UNIT = 1e-12  # | |q| - 1 | of a reproduced quaternion
# Translating every frame by d: the products' means and the GMR's positions move by d in exact
# arithmetic; in doubles the sums of terms of size ~1 differ by rounding: measured 1.1e-16.
SHIFT_TOL = 1e-12


@pytest.fixture(scope="module")
def sleeve(tmp_path_factory):
    d = tmp_path_factory.mktemp("sleeve")
    run_tool("generate", "sleeve", "-o", str(d / "demos.json"), "--group", "learn",
             "--samples", "50")
    run_tool("fit", str(d / "demos.json"), "-k", "3", "--geometry", "riemannian", "-o",
             str(d / "skill.json"), "-q")
    run_tool("fit", str(d / "demos.json"), "-k", "3", "-o", str(d / "euclidean.json"), "-q")
    return {"dir": d, "demos": json.loads((d / "demos.json").read_text()),
            "skill": json.loads((d / "skill.json").read_text()),
            "euclidean": json.loads((d / "euclidean.json").read_text())}


def situation(demo, frames=None):
    return {"name": demo["name"], "t": demo["t"], "frames": frames or demo["frames"]}


def tool_reproduce(sleeve, entry, name):
    """`tpgmm reproduce` of the riemannian skill for one situation (a file without "y")."""
    d = sleeve["dir"]
    f = {"format": "tpgmm.demonstrations", "version": 1, "dim": 7, "frames": 3,
         "space": ["R3", "S3"], "demos": [entry]}
    (d / f"{name}.json").write_text(json.dumps(f))
    run_tool("reproduce", str(d / "skill.json"), str(d / f"{name}.json"), "-o",
             str(d / f"{name}.r.json"))
    return json.loads((d / f"{name}.r.json").read_text())["trajectories"][0]


def moved(frames, index, delta):
    out = json.loads(json.dumps(frames))
    for k in range(3):
        out[index]["b"][k] += delta[k]
    return out


def moving(frames, index, delta):
    """Frame `index` as a track of one frame per time, its origin moving by `delta` over it."""
    out = json.loads(json.dumps(frames))
    f, T = out[index], 50
    out[index] = {"A": [f["A"]] * T,
                  "b": [[v + (delta[k] * n / (T - 1) if k < 3 else 0.0) for k, v in enumerate(f["b"])]
                        for n in range(T)]}
    return out


def unit_norms(mean):
    return [math.sqrt(sum(v * v for v in row[3:7])) for row in mean]


@pytest.mark.parametrize("which", ["own frames", "a frame moved", "a frame moving in time"])
def test_a_riemannian_reproduction_equals_the_tool(server, sleeve, which):
    demo = sleeve["demos"]["demos"][1]
    frames = {"own frames": demo["frames"],
              "a frame moved": moved(demo["frames"], 0, [0.06, -0.03, 0.04]),
              "a frame moving in time": moving(demo["frames"], 1, [0.12, -0.05, 0.03])}[which]
    tool = tool_reproduce(sleeve, situation(demo, frames), which.replace(" ", "_"))
    status, a = post(server, "reproduce", {"skill": sleeve["skill"], "frames": frames,
                                           "t": demo["t"]})
    assert status == 200, a
    assert a["geometry"] == "riemannian" and a["space"] == ["R3", "S3"]
    assert all_close(a["t"], tool["t"]) and len(a["mean"]) == 50
    assert all_close(a["mean"], tool["mean"]) and all_close(a["sigma"], tool["sigma"])
    assert len(a["sigma"][0]) == 6  # d x d in the tangent space at the mean: 3 + 3
    assert max(abs(n - 1.0) for n in unit_norms(a["mean"])) <= UNIT
    # the K products: priors summing to 1, means on the manifold, tangent covariances (6 x 6)
    assert len(a["products"]) == 3
    assert close(sum(p["prior"] for p in a["products"]), 1.0, 1e-9)
    for p in a["products"]:
        assert len(p["mu"]) == 7 and len(p["sigma"]) == 6
        assert abs(math.sqrt(sum(v * v for v in p["mu"][3:])) - 1.0) <= 1e-9
    # by the key the answer gave: bit for bit the same
    status, b = post(server, "reproduce", {"skill_key": a["skill_key"], "frames": frames,
                                           "t": demo["t"]})
    assert status == 200 and {**a, "ms": 0} == {**b, "ms": 0}, b


def test_translating_every_frame_translates_the_positions(server, sleeve):
    # An independent check of the reproduction (not the tool's): with every frame's origin moved
    # by d, each product's mean and the GMR's positions move by d; orientations do not change.
    demo = sleeve["demos"]["demos"][0]
    d = [0.11, -0.07, 0.05]
    frames = demo["frames"]
    for j in range(3):
        frames = moved(frames, j, d)
    answers = []
    for fr in (demo["frames"], frames):
        status, a = post(server, "reproduce", {"skill": sleeve["skill"], "frames": fr,
                                               "t": demo["t"]})
        assert status == 200, a
        answers.append(a)
    before, after = answers
    worst_pos = max(abs(q[k] - (p[k] + d[k])) for p, q in zip(before["mean"], after["mean"])
                    for k in range(3))
    worst_q = max(abs(q[k] - p[k]) for p, q in zip(before["mean"], after["mean"])
                  for k in range(3, 7))
    assert worst_pos <= SHIFT_TOL and worst_q <= SHIFT_TOL, (worst_pos, worst_q)
    assert all_close(before["sigma"], after["sigma"], 1e-9)


def test_a_euclidean_skill_of_the_same_task_says_its_geometry(server, sleeve):
    # The same route with the paper's Euclidean skill of the same demonstrations: its geometry
    # named, no space, and its quaternions (four numbers to it) off the unit sphere.
    demo = sleeve["demos"]["demos"][0]
    status, a = post(server, "reproduce", {"skill": sleeve["euclidean"], "frames": demo["frames"],
                                           "t": demo["t"]})
    assert status == 200, a
    assert a["geometry"] == "euclidean" and a["space"] is None
    assert max(abs(n - 1.0) for n in unit_norms(a["mean"])) > 1e-6


def frames_with(demo, change):
    frames = json.loads(json.dumps(demo["frames"]))
    change(frames)
    return frames


def set_b(frames, index, value):
    frames[0]["b"][index] = value


@pytest.mark.parametrize("change, status, words", [
    (lambda b, d: {**b, "samples": 50}, 400, 'give "t" or "samples", not both'),
    (lambda b, d: {**b, "t": [0.1]}, 400, '"t" must be a list of 2 to'),
    (lambda b, d: {**b, "t": "soon"}, 400, '"t" must be a list of 2 to'),
    (lambda b, d: {**b, "t": [0.0] * 5001}, 400, '"t" must be a list of 2 to 5000 times'),
    (lambda b, d: {**b, "t": [0.0, 0.5, 0.5, 1.0]}, 400, '"t": time not increasing at sample 3 (0.5 then 0.5)'),
    (lambda b, d: {**b, "t": [0.0, "x"]}, 400, "t[2] must be a finite number"),
    (lambda b, d: {**b, "t": [0.0, 1e7]}, 400, "t[2] is beyond"),
    (lambda b, d: {**b, "frames": d["frames"][:2]}, 400, "2 frames do not match the skill's 3"),
    (lambda b, d: {**b, "frames": [{"A": [d["frames"][0]["A"]] * 3,
                                    "b": [d["frames"][0]["b"]] * 3}] + d["frames"][1:]}, 400,
     "frames[1] has 3 frames: give one constant frame {A, b} or one per time (50)"),
    (lambda b, d: {**b, "frames": [{"A": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "b": [0, 0, 0]}] * 3},
     400, "frames[1] is of dim 3, not the skill's dim 7"),
    (lambda b, d: {**b, "frames": frames_with(d, lambda f: set_b(f, 3, 2.0))}, 400,
     "must be a unit quaternion"),
    # an origin beyond the markers' coordinate limit (100), and a Euclidean block of A beyond it
    (lambda b, d: {**b, "frames": frames_with(d, lambda f: set_b(f, 0, 1e6))}, 400,
     "frames[1] has an entry of A or b beyond 100 (the coordinate limit)"),
    (lambda b, d: {**b, "frames": frames_with(d, lambda f: f[1]["A"][0].__setitem__(0, 1e6))},
     400, "frames[2] has an entry of A or b beyond 100"),
    (lambda b, d: {k: v for k, v in b.items() if k != "frames"} | {"markers": {
        "start": {"at": [0, 0], "angle": 0}, "object": {"at": [0.1, 0]},
        "dustpan": {"at": [0.5, 0], "angle": 3}}}, 400,
     'markers are the plane\'s task; a riemannian skill takes "frames"'),
])
def test_bad_riemannian_requests(server, sleeve, change, status, words):
    demo = sleeve["demos"]["demos"][0]
    body = {"skill": sleeve["skill"], "frames": demo["frames"], "t": demo["t"]}
    got, a = post(server, "reproduce", change(body, demo))
    assert got == status, a
    assert words in a["error"] and "\n" not in a["error"], a


def test_samples_null_beside_t_is_absent(server, sleeve):
    demo = sleeve["demos"]["demos"][0]
    status, a = post(server, "reproduce", {"skill": sleeve["skill"], "frames": demo["frames"],
                                           "t": demo["t"], "samples": None})
    assert status == 200 and len(a["mean"]) == len(demo["t"]), a


def test_the_echo_of_a_bad_t_is_cut(server, sleeve):
    # A string "t" of 100 kB is echoed by its first 80 characters only, as "skill_key" is.
    demo = sleeve["demos"]["demos"][0]
    got, a = post(server, "reproduce", {"skill": sleeve["skill"], "frames": demo["frames"],
                                        "t": "x" * 100000})
    assert got == 400 and len(a["error"]) < 200, len(a["error"])
    assert a["error"].endswith('got "' + "x" * 79), a["error"][-100:]


def test_a_skill_over_k_max_is_refused(server, sleeve):
    # 51 components (the fit's k_max is 50): refused before the reader builds the model.
    skill = json.loads(json.dumps(sleeve["skill"]))
    skill["model"]["priors"] = [1.0 / 51] * 51
    got, a = post(server, "reproduce", {"skill": skill, "frames": sleeve["demos"]["demos"][0][
        "frames"], "t": sleeve["demos"]["demos"][0]["t"]})
    assert got == 400 and "51 components, more than the studio's limit of 50" in a["error"], a


def test_a_memory_remembering_too_many_samples_is_refused(server, sleeve):
    # A compact grid of 1e8 samples is a few bytes; the reader would expand it to 800 MB. The cap
    # is body_bytes / 2 (GET /api/info says it): refused with the limit named.
    status, info = request(server, "GET", "/api/info")
    assert status == 200, info
    limits = info["limits"]
    cap = limits["memory_samples_max"]
    assert cap == limits["body_bytes"] // 2
    demo = sleeve["demos"]["demos"][0]
    for grid in [{"t0": 0.0, "t1": 1.0, "T": 100000000}, {"t0": 0.0, "t1": 1.0, "T": cap + 1}]:
        skill = json.loads(json.dumps(sleeve["skill"]))
        skill["memory"]["demos"][0]["t"] = grid
        got, a = post(server, "reproduce", {"skill": skill, "frames": demo["frames"],
                                            "t": demo["t"]})
        assert got == 400 and f"remember more than {cap} samples in total" in a["error"], a
    # two demos each under the cap but together over it
    skill = json.loads(json.dumps(sleeve["skill"]))
    skill["memory"]["demos"][0]["t"] = {"t0": 0.0, "t1": 1.0, "T": cap // 2 + 1}
    skill["memory"]["demos"][1]["t"] = {"t0": 0.0, "t1": 1.0, "T": cap // 2 + 1}
    got, a = post(server, "reproduce", {"skill": skill, "frames": demo["frames"], "t": demo["t"]})
    assert got == 400 and "remember more than" in a["error"], a


def tool_control(sleeve, entry, name, *options):
    """`tpgmm reproduce --controller lqt` of the riemannian skill for one situation."""
    d = sleeve["dir"]
    f = {"format": "tpgmm.demonstrations", "version": 1, "dim": 7, "frames": 3,
         "space": ["R3", "S3"], "demos": [entry]}
    (d / f"{name}.json").write_text(json.dumps(f))
    run_tool("reproduce", str(d / "skill.json"), str(d / f"{name}.json"), "--controller", "lqt",
             *options, "-o", str(d / f"{name}.c.json"))
    return json.loads((d / f"{name}.c.json").read_text())["trajectories"][0]


@pytest.mark.parametrize("which", ["own frames", "a frame moving in time", "components, order 3"])
def test_play_of_a_riemannian_skill_equals_the_tool(server, sleeve, which):
    # POST /api/control with a riemannian skill and the situation's own (uniform) times: the
    # controller on the manifold, the same numbers as `tpgmm reproduce --controller lqt` (the same
    # library code: 1e-12 relative), poses with unit quaternions, the GMR beside it.
    demo = sleeve["demos"]["demos"][2]
    frames = moving(demo["frames"], 1, [0.12, -0.05, 0.03]) if "moving" in which else \
        demo["frames"]
    components = which.startswith("components")
    options = ["--target", "components", "--order", "3"] if components else []
    tool = tool_control(sleeve, situation(demo, frames), "c_" + which.replace(" ", "_"), *options)
    extra = {"target": "components", "order": 3} if components else {}
    status, a = post(server, "control", {"skill": sleeve["skill"], "frames": frames,
                                         "t": demo["t"], **extra})
    assert status == 200, a
    lqt = a["lqt"]
    order = 3 if components else 2
    assert lqt["geometry"] == "riemannian" and lqt["order"] == order
    assert lqt["target"] == ("components" if components else "gmr")
    for key in ["pose", "x", "u", "f", "K"]:
        assert all_close(lqt[key], tool["lqt"][key]), key
    assert all_close(a["mean"], tool["mean"])
    assert len(lqt["pose"]) == 50 and len(lqt["x"][0]) == 6 * order and len(lqt["u"][0]) == 6
    assert max(abs(n - 1.0) for n in unit_norms(lqt["pose"])) <= UNIT
    assert len(a["A"]) == 6 * order and len(a["B"][0]) == 6  # the chain over the tangent dim


def test_play_of_a_riemannian_skill_bad_input(server, sleeve):
    demo = sleeve["demos"]["demos"][0]
    base = {"skill": sleeve["skill"], "frames": demo["frames"], "t": demo["t"]}
    bent = list(demo["t"])
    bent[20] += 0.003
    pose = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    cases = [
        ({"t": bent}, 'request: "t": the time grid is not uniform'),
        ({"x0": pose[:5]}, '"x0" must be a list of 7 (the pose) or 13 (the pose and its derivatives)'),
        ({"x0": pose[:6] + [1.1]}, "the quaternion at entries 4..7 has norm 1.1, not 1"),
        ({"x0": pose, "k0": 3}, '"k0" (a plan from a later sample) is for euclidean skills'),
        ({"x0": [1e7] + pose[1:]}, "x0[1] is beyond"),
    ]
    for change, words in cases:
        got, a = post(server, "control", {**base, **change})
        assert got == 400 and words in a["error"], (change, a)
    # a start of the pose only: derivatives 0; the run starts there
    got, a = post(server, "control", {**base, "x0": pose})
    assert got == 200 and a["lqt"]["pose"][0] == pose, a.get("error")
