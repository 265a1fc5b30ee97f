"""The studio's HTTP API (docs/STUDIO.md) against a running `tpgmm studio --port 0 --dir DIR`.

Every answer is checked against an independent computation: the tool's own subcommands on the
same files (fit, reproduce, reproduce --controller lqt, evaluate, add: the same numbers to 1e-12 relative, since both run the
library's code on the same input), or a closed form (the spline of a straight stroke, the A.1
frames). Then every bad-input class gets its status and message, path traversal in static and
--dir requests is refused, 100 concurrent reproductions are all answered correctly, and a long
model addition is cancelled.

Run by ctest (tests/CMakeLists.txt) with TPGMM_CLI = the tool; by hand:
    TPGMM_CLI=build/tpgmm python3 -m pytest -q tests/studio
"""

from __future__ import annotations

import concurrent.futures
import http.client
import json
import math
import os
import re
import signal
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from urllib.parse import urlparse

import pytest

TOOL = os.environ.get("TPGMM_CLI", "build/tpgmm")
REL = 1e-12  # the API and the tool run the same library code on the same numbers


def start_studio(*args: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([TOOL, "studio", "--port", "0", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    assert line.startswith("tpgmm studio: http://"), line + proc.stderr.read()
    return proc, line.split(": ", 1)[1].strip()


def stop(proc: subprocess.Popen) -> int:
    proc.send_signal(signal.SIGTERM)
    return proc.wait(timeout=20)


@pytest.fixture(scope="module")
def files_dir():
    with tempfile.TemporaryDirectory() as d:
        yield Path(d)


@pytest.fixture(scope="module")
def server(files_dir):
    proc, url = start_studio("--dir", str(files_dir))
    u = urlparse(url)
    yield u.hostname, u.port
    assert stop(proc) == 0, "SIGTERM must stop the studio cleanly (exit 0)"


def request(server, method: str, path: str, body=None, raw: bytes | None = None,
            timeout: float = 60.0):
    host, port = server
    conn = http.client.HTTPConnection(host, port, timeout=timeout)
    data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    conn.request(method, path, body=data, headers={"Content-Type": "application/json"})
    res = conn.getresponse()
    text = res.read().decode()
    conn.close()
    try:
        return res.status, json.loads(text)
    except json.JSONDecodeError:
        return res.status, text


def post(server, route: str, body):
    return request(server, "POST", "/api/" + route, body)


def raw_get(server, target: str) -> int:
    """GET with the target sent byte for byte (no client-side normalisation of '..')."""
    host, port = server
    with socket.create_connection((host, port), timeout=10) as s:
        s.sendall(f"GET {target} HTTP/1.1\r\nHost: {host}:{port}\r\nConnection: close\r\n\r\n"
                  .encode())
        head = s.recv(4096).decode(errors="replace")
    return int(head.split()[1])


def run_tool(*args: str) -> str:
    r = subprocess.run([TOOL, *args], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


def close(a, b, rel=REL) -> bool:
    return math.isclose(a, b, rel_tol=rel, abs_tol=rel)


def flat(x):
    if isinstance(x, dict):
        for k in sorted(x):
            yield from flat(x[k])
    elif isinstance(x, list):
        for v in x:
            yield from flat(v)
    else:
        yield x


def all_close(a, b, rel=REL) -> bool:
    fa, fb = list(flat(a)), list(flat(b))
    return len(fa) == len(fb) and all(close(x, y, rel) for x, y in zip(fa, fb))


# --- strokes: the sweeping generator's demonstrations, drawn as a person would send them ---------


@pytest.fixture(scope="module")
def sweeping(tmp_path_factory):
    path = tmp_path_factory.mktemp("gen") / "sweeping.json"
    run_tool("generate", "sweeping", "-o", str(path))
    return json.loads(path.read_text())


def stroke_of(demo) -> list:
    # One point every 10 ms along the generated path.
    return [[10.0 * k, y[0], y[1]] for k, y in enumerate(demo["y"])]


@pytest.fixture(scope="module")
def drawn(server, sweeping):
    """Demonstrations made by POST /api/demonstration from the first 7 generated paths."""
    out = []
    for demo in sweeping["demos"][:7]:
        status, a = post(server, "demonstration",
                         {"name": demo["name"], "stroke": stroke_of(demo),
                          "object": demo["frames"][1]["b"], "samples": 100})
        assert status == 200, a
        out.append(a)
    return out


def demos_file(entries) -> dict:
    return {"format": "tpgmm.demonstrations", "version": 1, "dim": 2, "frames": 3,
            "demos": entries}


@pytest.fixture(scope="module")
def learned(server, drawn, tmp_path_factory):
    d = tmp_path_factory.mktemp("learned")
    demos = demos_file([a["demonstration"] for a in drawn[:5]])
    (d / "demos.json").write_text(json.dumps(demos))
    status, a = post(server, "fit", {"demonstrations": demos, "k": 4, "reg": 1e-4})
    assert status == 200, a
    return {"dir": d, "demos": demos, "skill": a["skill"], "report": a["report"]}


# --- answers against independent computations --------------------------------------------------


def test_info_lists_the_registry(server):
    status, info = request(server, "GET", "/api/info")
    assert status == 200
    names = run_tool("add", "--list-methods").split()
    assert [t["name"] for t in info["techniques"]] == names
    # Each option's defaults per geometry, as the tool's help shows them ("[1e-08, riemannian
    # 1e-05]"): the same declaration.
    help_text = run_tool("add", "--help")
    for t in info["techniques"]:
        for o in t["options"]:
            if o["riemannian_default"] is not None:
                assert f"riemannian {o['riemannian_default']}" in help_text, (t["name"], o)
    addition = next(t for t in info["techniques"] if t["name"] == "addition")
    assert {o["name"]: o["riemannian_default"] for o in addition["options"]
            if o["riemannian_default"] is not None} == {"ftol_rel": 1e-5}
    assert info["defaults"]["k"] == 4 and info["dir"] is True
    assert info["limits"]["body_bytes"] == 8 * 1024 * 1024


def test_straight_stroke_is_resampled_exactly(server):
    # Points on a line at uniform times: the natural spline is that line, so sample k of T lies
    # at start + k/(T-1) (end - start) (tolerance 1e-12); the A.1 frames are rotations by the
    # line's angle with b the end points.
    a0, a1 = (-0.8, -0.3), (0.6, 0.1)
    pts = [[20.0 * k, a0[0] + (a1[0] - a0[0]) * k / 9, a0[1] + (a1[1] - a0[1]) * k / 9]
           for k in range(10)]
    status, a = post(server, "demonstration",
                     {"name": "line", "stroke": pts, "object": [0, 0.2], "samples": 50})
    assert status == 200, a
    d = a["demonstration"]
    assert len(d["y"]) == 50 and d["t"][0] == 0 and d["t"][-1] == 1
    for k, y in enumerate(d["y"]):
        assert close(y[0], a0[0] + (a1[0] - a0[0]) * k / 49)
        assert close(y[1], a0[1] + (a1[1] - a0[1]) * k / 49)
    ang = math.atan2(a1[1] - a0[1], a1[0] - a0[0])
    c, s = math.cos(ang), math.sin(ang)
    assert all_close(d["frames"][0]["A"], [[c, -s], [s, c]])
    assert all_close(d["frames"][0]["b"], list(a0))
    assert all_close(d["frames"][1]["A"], [[1, 0], [0, 1]])
    assert all_close(d["frames"][2]["A"], [[-c, s], [-s, -c]])
    assert all_close(d["frames"][2]["b"], list(a1))
    assert close(a["markers"]["start"]["angle"], ang)
    assert close(a["markers"]["dustpan"]["angle"], math.atan2(-(a1[1] - a0[1]), -(a1[0] - a0[0])))


def test_curved_stroke_follows_the_curve(server):
    # A quarter circle drawn at 41 uniform times, resampled to 200: the natural end conditions
    # (zero curvature) cost O(h^2) near the ends (measured 7.6e-5 off the circle), O(h^4) inside
    # (tolerances 2e-4 and 1e-6 on the middle 80 %).
    pts = [[5.0 * k, math.cos(math.pi / 2 * k / 40), math.sin(math.pi / 2 * k / 40)]
           for k in range(41)]
    status, a = post(server, "demonstration",
                     {"name": "arc", "stroke": pts, "object": [0, 0], "samples": 200})
    assert status == 200, a
    off = [abs(math.hypot(*y) - 1) for y in a["demonstration"]["y"]]
    assert max(off) < 2e-4
    assert max(off[20:180]) < 1e-6


def test_still_points_at_the_ends_are_trimmed(server):
    line = [[10.0 * k, -0.5 + 0.1 * k, 0.0] for k in range(8)]
    paused = [[0.0, -0.5, 0.0], [100.0, -0.5, 0.0]] + [[p[0] + 200, p[1], p[2]] for p in line] + \
             [[400.0, line[-1][1], 0.0], [900.0, line[-1][1], 0.0]]
    _, a = post(server, "demonstration",
                {"name": "l", "stroke": line, "object": [0, 0], "samples": 30})
    _, b = post(server, "demonstration",
                {"name": "l", "stroke": paused, "object": [0, 0], "samples": 30})
    assert all_close(a["demonstration"]["y"], b["demonstration"]["y"])


def test_fit_equals_the_tool(server, learned):
    d = learned["dir"]
    run_tool("fit", str(d / "demos.json"), "-k", "4", "-o", str(d / "tool.json"), "-q")
    tool = json.loads((d / "tool.json").read_text())
    assert all_close(learned["skill"]["model"], tool["model"])
    assert learned["report"]["iterations"] == tool["fit"]["iterations"]


def test_reproduce_equals_the_tool(server, learned, drawn):
    # Markers at the first demonstration's frames (angle = the direction of A's first column):
    # the same reproduction as `tpgmm reproduce` for that demonstration (mean and covariance).
    d = learned["dir"]
    demo = drawn[0]["demonstration"]
    (d / "skill.json").write_text(json.dumps(learned["skill"]))
    one = demos_file([demo])
    (d / "one.json").write_text(json.dumps(one))
    run_tool("reproduce", str(d / "skill.json"), str(d / "one.json"), "-o", str(d / "r.json"))
    tool = json.loads((d / "r.json").read_text())["trajectories"][0]
    status, a = post(server, "reproduce",
                     {"skill": learned["skill"], "markers": drawn[0]["markers"], "samples": 100})
    assert status == 200, a
    assert all_close(a["t"], tool["t"])
    assert all_close(a["mean"], tool["mean"], 1e-9)  # frames rebuilt from the angle: 1e-9
    assert all_close(a["sigma"], tool["sigma"], 1e-9)
    assert len(a["products"]) == 4 and close(sum(p["prior"] for p in a["products"]), 1.0, 1e-9)
    # the same through explicit frames
    status, b = post(server, "reproduce",
                     {"skill": learned["skill"], "frames": demo["frames"], "samples": 100})
    assert status == 200 and all_close(b["mean"], tool["mean"])


def integrator_chain(order: int, dim: int, dt: float):
    """A, B of DESIGN.md written out: A = kron(A1, I_D), A1[i][j] = dt^(j-i)/(j-i)! (j >= i),
    B = kron(B1, I_D), B1[n-1-i] = dt^(i+1)/(i+1)!."""
    n = order * dim
    A = [[0.0] * n for _ in range(n)]
    B = [[0.0] * dim for _ in range(n)]
    for i in range(order):
        for j in range(i, order):
            for d in range(dim):
                A[i * dim + d][j * dim + d] = dt ** (j - i) / math.factorial(j - i)
        for d in range(dim):
            B[(order - 1 - i) * dim + d][d] = dt ** (i + 1) / math.factorial(i + 1)
    return A, B


def closed_loop(A, B, K, f, x0):
    """x_{k+1} = A x_k + B u_k with u_k = -K_k x_k + f_k, from x0."""
    xs = [list(x0)]
    for Kk, fk in zip(K, f):
        x = xs[-1]
        u = [fk[i] - sum(Kk[i][c] * x[c] for c in range(len(x))) for i in range(len(fk))]
        xs.append([sum(A[r][c] * x[c] for c in range(len(x))) +
                   sum(B[r][c] * u[c] for c in range(len(u))) for r in range(len(x))])
    return xs


@pytest.fixture(scope="module")
def control_files(learned, drawn):
    d = learned["dir"]
    (d / "skill.json").write_text(json.dumps(learned["skill"]))
    (d / "one.json").write_text(json.dumps(demos_file([drawn[0]["demonstration"]])))
    return d


@pytest.mark.parametrize("options", [
    {},
    {"order": 3, "r": 0.01, "x0": [-0.7, -0.1]},
    {"order": 1, "r": 1e-4, "target": "components", "smooth": 2},
])
def test_control_equals_the_tool(server, learned, drawn, control_files, options):
    # /api/control for the markers of the first demonstration and `tpgmm reproduce --controller
    # lqt` for that demonstration: the GMR and the "lqt" entry (DESIGN.md) equal to 1e-9 (the
    # frames rebuilt from an angle, as for /api/reproduce), and to 1e-12 through the explicit
    # frames; A and B are DESIGN.md's, written out above.
    d = control_files
    args = ["--controller", "lqt"]
    for key, flag in [("order", "--order"), ("r", "--r"), ("target", "--target"),
                      ("smooth", "--smooth")]:
        if key in options:
            args += [flag, str(options[key])]
    if "x0" in options:
        args += ["--x0", ",".join(repr(v) for v in options["x0"])]
    run_tool("reproduce", str(d / "skill.json"), str(d / "one.json"), "-o", str(d / "lqt.json"),
             *args)
    tool = json.loads((d / "lqt.json").read_text())["trajectories"][0]
    demo = drawn[0]["demonstration"]
    for situation, rel in [({"markers": drawn[0]["markers"]}, 1e-9),
                           ({"frames": demo["frames"]}, REL)]:
        status, a = post(server, "control", {"skill": learned["skill"], "samples": 100,
                                             **situation, **options})
        assert status == 200, a
        assert a["k0"] == 0
        assert all_close(a["t"], tool["t"])
        assert all_close(a["mean"], tool["mean"], rel)
        assert all_close(a["sigma"], tool["sigma"], rel)
        lqt, want = a["lqt"], tool["lqt"]
        assert set(lqt) == {"order", "r", "target", "dt", "x", "u", "K", "f"} == set(want)
        assert (lqt["order"], lqt["r"], lqt["target"]) == (want["order"], want["r"],
                                                           want["target"])
        assert close(lqt["dt"], want["dt"])
        for key in ["x", "u", "K", "f"]:
            assert all_close(lqt[key], want[key], rel), key
        A, B = integrator_chain(want["order"], 2, want["dt"])
        assert all_close(a["A"], A) and all_close(a["B"], B)
        # the law and the dynamics give the states (the page runs exactly this loop)
        assert all_close(closed_loop(A, B, lqt["K"], lqt["f"], lqt["x"][0]), lqt["x"], 1e-10)
        # the same reproduction as /api/reproduce
        status, r = post(server, "reproduce", {"skill": learned["skill"], "samples": 100,
                                               "smooth": options.get("smooth", 1), **situation})
        assert status == 200 and r["mean"] == a["mean"] and r["products"] == a["products"]


def test_control_from_a_later_sample(server, learned, drawn):
    # From sample k0 in another state (a push): the gains are the whole plan's from k0 on (the
    # same backward recursion), the states start at x0 and follow the law. Positions alone as
    # x0 mean derivatives 0 (as --x0).
    body = {"skill": learned["skill"], "markers": drawn[0]["markers"], "samples": 100}
    status, whole = post(server, "control", body)
    assert status == 200, whole
    x0 = [v + dv for v, dv in zip(whole["lqt"]["x"][40], [0.1, -0.05, 0.3, 0.0])]
    status, a = post(server, "control", {**body, "k0": 40, "x0": x0})
    assert status == 200, a
    lqt = a["lqt"]
    assert a["k0"] == 40 and len(lqt["x"]) == 60 and len(lqt["K"]) == len(lqt["f"]) == 59
    assert all_close(lqt["K"], whole["lqt"]["K"][40:]) and all_close(lqt["f"],
                                                                     whole["lqt"]["f"][40:])
    assert lqt["x"][0] == x0
    assert all_close(closed_loop(a["A"], a["B"], lqt["K"], lqt["f"], x0), lqt["x"], 1e-10)
    assert a["mean"] == whole["mean"]  # the reproduction is the whole grid's
    # the pushed state returns: 0.1 off at sample 41, within 1e-2 of the plan at the end
    end = math.dist(lqt["x"][-1][:2], whole["lqt"]["x"][-1][:2])
    assert end < 1e-2, end
    status, b = post(server, "control", {**body, "k0": 40, "x0": x0[:2]})
    assert status == 200 and b["lqt"]["x"][0] == x0[:2] + [0.0, 0.0]


@pytest.mark.parametrize("change,words", [
    ({"r": 0}, '"r" (the control cost) must be a finite number > 0, got 0'),
    ({"r": -1e-3}, '"r" (the control cost) must be a finite number > 0, got -0.001'),
    ({"r": "1e-3"}, '"r" (the control cost) must be a finite number > 0, got "1e-3"'),
    ({"order": 0}, '"order" must be an integer in [1, 3], got 0'),
    ({"order": 4}, '"order" must be an integer in [1, 3], got 4'),
    ({"order": 1.5}, '"order" must be an integer in [1, 3], got 1.5'),
    ({"x0": [0.1, 0.2, 0.3]},
     '"x0" must be a list of 2 (positions) or 4 (the state, order 2 x dim 2) numbers, got 3'),
    ({"x0": 0.5}, '"x0" must be a list of 2 (positions) or 4'),
    ({"x0": [0.1, None, 0, 0]}, "x0[2] must be a finite number, got null"),
    ({"x0": [0.1, "nan", 0, 0]}, 'x0[2] must be a finite number, got "nan"'),
    ({"x0": [1e300, 0]}, "x0[1] is beyond 1e+06"),
    ({"k0": -1, "x0": [0, 0]}, '"k0" must be an integer in [0, 98], got -1'),
    ({"k0": 99, "x0": [0, 0]}, '"k0" must be an integer in [0, 98], got 99'),
    ({"k0": 10}, '"k0" needs "x0"'),
    ({"target": "nope"}, "target must be 'gmr' or 'components'"),
    ({"markers": None, "frames": [{"A": [[1, 0], [0, 1]], "b": [0, 0]}]},
     "1 frames do not match the skill's 3"),
])
def test_control_bad_input(server, learned, drawn, change, words):
    body = {"skill": learned["skill"], "markers": drawn[0]["markers"], "samples": 100, **change}
    if body.get("markers") is None:
        del body["markers"]
    got, a = post(server, "control", body)
    assert got == 400, a
    assert words in a["error"] and "\n" not in a["error"], a


def test_control_non_finite_json_is_400(server, learned, drawn):
    # NaN and overflowing numbers cannot be JSON: the parser's one-line message.
    body = json.dumps({"skill": learned["skill"], "markers": drawn[0]["markers"]})
    for x0 in ["[NaN, 0]", "[1e999, 0]"]:
        got, a = request(server, "POST", "/api/control",
                         raw=(body[:-1] + ', "x0": ' + x0 + "}").encode())
        assert got == 400 and "malformed JSON" in a["error"] and "\n" not in a["error"], a


def test_evaluate_equals_the_tool(server, learned):
    d = learned["dir"]
    (d / "skill.json").write_text(json.dumps(learned["skill"]))
    tool = json.loads(run_tool("evaluate", str(d / "skill.json"), str(d / "demos.json"),
                               "--format", "json"))
    status, a = post(server, "evaluate",
                     {"skill": learned["skill"], "demonstrations": learned["demos"]})
    assert status == 200, a
    want = {e["name"]: e["error"] for e in tool["demos"]}
    assert {e["name"] for e in a["errors"]} == set(want)
    for e in a["errors"]:
        assert close(e["error"], want[e["name"]])


@pytest.mark.parametrize("method", ["generative", "addition", "direct", "stats"])
def test_add_equals_the_tool(server, learned, drawn, method):
    d = learned["dir"]
    (d / "skill.json").write_text(json.dumps(learned["skill"]))
    new = demos_file([drawn[5]["demonstration"]])
    (d / "new.json").write_text(json.dumps(new))
    run_tool("add", str(d / "skill.json"), str(d / "new.json"), "--method", method, "-o",
             str(d / f"added-{method}.json"), "-q")
    tool = json.loads((d / f"added-{method}.json").read_text())
    status, a = post(server, "add",
                     {"skill": learned["skill"], "demonstrations": new, "method": method})
    assert status == 200, a
    assert a["report"]["method"] == method and a["report"]["demos_added"] == 1
    assert all_close(a["skill"]["model"], tool["model"])
    assert a["skill"]["history"][-1]["op"] == tool["history"][-1]["op"]


def test_add_with_grow_reports_its_bic_table(server, learned, drawn):
    # model addition with grow: the report's BIC table covers K = 4 .. K_after at least and the
    # kept K is the lowest BIC among the fitted candidates; the skill has that many components.
    status, a = post(server, "add", {"skill": learned["skill"], "method": "addition",
                                     "demonstrations": demos_file([drawn[6]["demonstration"]]),
                                     "options": {"grow": True}})
    assert status == 200, a
    g = a["report"]["grow"]
    assert g["K_before"] == 4
    fitted = [c for c in g["candidates"] if not c["failed"]]
    assert min(fitted, key=lambda c: c["bic"])["K"] == g["K_after"]
    assert len(a["skill"]["model"]["priors"]) == g["K_after"]
    status, r = post(server, "reproduce", {"skill": a["skill"], "markers": drawn[6]["markers"]})
    assert status == 200 and len(r["products"]) == g["K_after"]


def test_batch_equals_a_fit_on_all(server, learned, drawn):
    every = demos_file(learned["demos"]["demos"] + [drawn[5]["demonstration"]])
    status, a = post(server, "batch", {"skill": learned["skill"], "demonstrations": every})
    assert status == 200, a
    status, f = post(server, "fit", {"demonstrations": every, "k": 4, "reg": 1e-4})
    assert all_close(a["skill"]["model"], f["skill"]["model"])


# --- bad input: status and message --------------------------------------------------------------


@pytest.mark.parametrize("route,body,status,words", [
    ("fit", b"{not json", 400, "malformed JSON"),
    ("fit", b"", 400, "empty"),
    ("fit", b"[1, 2]", 400, "JSON object"),
    ("fit", b'{"k": 4}', 400, 'missing field "demonstrations"'),
    ("demonstration", b'{"name": "a", "object": [0, 0], "stroke": [[0, 1e999, 0]]}', 400,
     "number overflow"),
    ("demonstration", b'{"name": "a", "object": [0, 0], "stroke": [[0, 1e300, 0]]}', 400,
     "workspace"),
    ("demonstration", b'{"name": "a", "object": [0, 0], "stroke": [[0, 0], [1, 1]]}', 400,
     "[time_ms, x, y]"),
    ("demonstration", b'{"name": "a", "object": [0, 0], "stroke": [[0, 0, 0], [1, 1, 1]]}', 400,
     "at least 4 points"),
    ("demonstration",
     b'{"name": "a", "object": [0, 0], "stroke": [[5, 0, 0], [4, 1, 1], [6, 2, 2], [7, 3, 3]]}',
     400, "goes back"),
    ("demonstration", b'{"name": "a", "object": [1000, 0], "stroke": []}', 400, "workspace"),
    ("reproduce", b'{"skill": {"format": "tpgmm.skill"}, "markers": {}}', 400, "skill"),
    ("nothing", b"{}", 404, "no API route"),
])
def test_bad_requests(server, route, body, status, words):
    got, a = request(server, "POST", "/api/" + route, raw=body)
    assert got == status, a
    assert words in a["error"], a


def test_bad_shapes_and_limits(server, learned, drawn):
    demos = json.loads(json.dumps(learned["demos"]))
    demos["demos"][0]["y"] = demos["demos"][0]["y"][:-1]  # one sample short of t
    got, a = post(server, "fit", {"demonstrations": demos, "k": 4})
    assert got == 400 and "demonstrations" in a["error"], a
    got, a = post(server, "fit", {"demonstrations": learned["demos"], "k": 1000})
    assert got == 400 and '"k" must be an integer in [1, 50]' in a["error"], a
    got, a = post(server, "fit", {"demonstrations": learned["demos"], "k": 30, "reg": -1})
    assert got == 400 and '"reg"' in a["error"], a
    got, a = post(server, "add", {"skill": learned["skill"], "method": "nope",
                                  "demonstrations": demos_file([drawn[5]["demonstration"]])})
    assert got == 400 and "generative" in a["error"], a  # the message lists the techniques
    got, a = post(server, "add", {"skill": learned["skill"], "method": "addition",
                                  "demonstrations": demos_file([drawn[5]["demonstration"]]),
                                  "options": {"f1": 3}})
    assert got == 400 and "options.f1" in a["error"], a
    got, a = post(server, "add", {"skill": learned["skill"], "method": "direct",
                                  "demonstrations": demos_file([drawn[5]["demonstration"]]),
                                  "options": {"nope": 1}})
    assert got == 400 and 'no option "nope"' in a["error"], a
    got, a = post(server, "reproduce", {"skill": learned["skill"], "frames": [{"A": [[1, 0], [0, 1]],
                                                                              "b": [0, 0]}]})
    assert got == 400 and "1 frames do not match the skill's 3" in a["error"], a


def test_an_estimation_that_fails_on_the_data_is_400(server):
    """A NumericalError (here EM's covariance not positive definite in a stats addition) is the
    request's to change, 400 with the library's message, not 500 'internal error' (found by
    fuzz_studio; the body is its finding, kept as a seed: byte 0 selects the route, 5 = add)."""
    seeds = Path(__file__).resolve().parents[2] / "fuzz/seeds/studio"
    seed = seeds / "regression_add_stats_not_positive_definite"
    body = seed.read_bytes()[1:]
    got, a = request(server, "POST", "/api/add", raw=body)
    assert got == 400, a
    assert "not positive definite" in a["error"] and "internal" not in a["error"], a


def test_body_over_the_limit_is_413(server):
    got, a = request(server, "POST", "/api/fit", raw=b" " * (8 * 1024 * 1024 + 1))
    assert got == 413, a
    assert "limit" in a["error"]


def test_unknown_paths_are_404(server):
    assert request(server, "GET", "/api/nothing")[0] == 404
    assert request(server, "GET", "/nothing.html")[0] == 404
    assert request(server, "DELETE", "/api/fit")[0] == 404
    status, page = request(server, "GET", "/")
    assert status == 200 and "<html" in page.lower()


@pytest.mark.parametrize("target", [
    "/../CMakeLists.txt", "/..%2fCMakeLists.txt", "/%2e%2e/README.md", "/studio/../README.md",
    "/.hidden", "/%2e%2e%2f%2e%2e%2fetc%2fpasswd", "/api/files/..%2fescape.json",
    "/api/files/%2e%2e%2fREADME.md"])
def test_traversal_is_refused(server, target):
    assert raw_get(server, target) in (400, 404)


# --- files in --dir -----------------------------------------------------------------------------


def test_files_round_trip(server, files_dir, learned):
    skill = json.dumps(learned["skill"]).encode()
    assert request(server, "PUT", "/api/files/sweep.skill.json", raw=skill)[0] == 201
    got, a = request(server, "PUT", "/api/files/sweep.skill.json", raw=skill)
    assert got == 409 and "overwrite" in a["error"]
    assert request(server, "PUT", "/api/files/sweep.skill.json?overwrite=1", raw=skill)[0] == 201
    info = run_tool("info", str(files_dir / "sweep.skill.json"))
    assert "| K | 4 |" in info and "| memory_demos | 5 |" in info, info
    status, listing = request(server, "GET", "/api/files")
    assert status == 200
    assert {"name": "sweep.skill.json", "bytes": len(skill), "format": "tpgmm.skill"} in \
        listing["files"]
    status, back = request(server, "GET", "/api/files/sweep.skill.json")
    assert status == 200 and back == learned["skill"]
    # not a tool file, not a plain name, not JSON: refused, nothing written
    for name, body, code in [("x.json", b'{"format": "other"}', 400),
                             ("x.json", b'{"format": "tpgmm.skill", "version": 2}', 400),
                             ("x.json", b"{oops", 400), ("x.txt", skill, 400),
                             (".x.json", skill, 400), ("a%2fb.json", skill, 400),
                             ("..%2fup.json", skill, 400)]:
        got, a = request(server, "PUT", "/api/files/" + name, raw=body)
        assert got == code, (name, a)
    assert sorted(p.name for p in files_dir.iterdir()) == ["sweep.skill.json"]
    assert not (files_dir.parent / "up.json").exists()


def test_symlinks_in_dir_are_not_followed(server, files_dir, tmp_path):
    outside = tmp_path / "secret.json"
    outside.write_text('{"format": "tpgmm.skill"}')
    (files_dir / "link.json").symlink_to(outside)
    try:
        assert request(server, "GET", "/api/files/link.json")[0] == 404
        names = [f["name"] for f in request(server, "GET", "/api/files")[1]["files"]]
        assert "link.json" not in names
    finally:
        (files_dir / "link.json").unlink()


# --- concurrency, cancellation, the command line -------------------------------------------------


def test_100_concurrent_reproductions(server, learned, drawn):
    bodies = [{"skill": learned["skill"], "markers": drawn[k % 7]["markers"], "samples": 100}
              for k in range(100)]
    want = [post(server, "reproduce", bodies[k])[1]["mean"] for k in range(7)]
    with concurrent.futures.ThreadPoolExecutor(max_workers=16) as pool:
        answers = list(pool.map(lambda b: post(server, "reproduce", b), bodies))
    for k, (status, a) in enumerate(answers):
        assert status == 200, a
        assert a["mean"] == want[k % 7]  # bit for bit: the same computation


def test_a_long_addition_is_cancelled(server, learned, drawn):
    # Nelder-Mead with no tolerance and a budget of a million evaluations runs for about a
    # minute; the cancel lands at the next progress call (about twice a second after the first
    # second), so the answer must come within 10 s as 409.
    body = {"skill": learned["skill"], "method": "addition", "job": "long-one",
            "demonstrations": demos_file([drawn[5]["demonstration"]]),
            "options": {"optimizer": "neldermead", "max_evaluations": 1000000,
                        "ftol_rel": 0, "xtol_rel": 0}}
    result = {}

    def run():
        result["answer"] = post(server, "add", body)
        result["at"] = time.monotonic()

    worker = threading.Thread(target=run)
    worker.start()
    time.sleep(0.5)
    t0 = time.monotonic()
    status, a = post(server, "cancel", {"job": "long-one"})
    assert status == 200 and a["cancelled"] is True, a
    worker.join(timeout=30)
    assert not worker.is_alive()
    status, a = result["answer"]
    assert status == 409 and a["error"] == "addition cancelled", a
    assert result["at"] - t0 < 10
    assert post(server, "cancel", {"job": "long-one"})[1]["cancelled"] is False


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def test_an_addition_whose_client_went_away_stops(learned, drawn):
    # The same minute-long Nelder-Mead addition as above, sent by a client that closes its
    # connection at once. Nothing will read the answer, so the studio must stop computing it:
    # measured as its own CPU time, which grows at about one second a second while the addition
    # runs (one thread) and must fall to (nearly) nothing. Bounds: the progress hook is called
    # about twice a second, so 30 s is ample even under a sanitizer; "stopped" is under 0.25 s of
    # CPU in a 1 s window (an idle studio uses ~0).
    proc, url = start_studio()
    u = urlparse(url)
    body = json.dumps({"skill": learned["skill"], "method": "addition",
                       "demonstrations": demos_file([drawn[5]["demonstration"]]),
                       "options": {"optimizer": "neldermead", "max_evaluations": 1000000,
                                   "ftol_rel": 0, "xtol_rel": 0}}).encode()
    try:
        with socket.create_connection((u.hostname, u.port), timeout=10) as s:
            s.sendall(f"POST /api/add HTTP/1.1\r\nHost: {u.hostname}:{u.port}\r\n"
                      f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n"
                      .encode() + body)
            # It is running: CPU time grows.
            c0 = cpu_seconds(proc.pid)
            deadline = time.monotonic() + 30
            while cpu_seconds(proc.pid) - c0 < 0.5:
                assert time.monotonic() < deadline, "the addition never started"
                time.sleep(0.1)
        # Connection closed by the client.
        deadline = time.monotonic() + 30
        while True:
            c0, t0 = cpu_seconds(proc.pid), time.monotonic()
            time.sleep(1.0)
            rate = (cpu_seconds(proc.pid) - c0) / (time.monotonic() - t0)
            if rate < 0.25:
                break
            assert time.monotonic() < deadline, f"still computing ({rate:.2f} CPU s/s) 30 s later"
        # And the studio still answers.
        status, info = request((u.hostname, u.port), "GET", "/api/info")
        assert status == 200, info
    finally:
        assert stop(proc) == 0


def test_a_signal_during_requests_stops_it_cleanly(learned, drawn):
    # SIGTERM while 16 clients keep sending reproductions: exit 0; every request either got its
    # full, correct answer or a closed connection (never a wrong or half answer).
    proc, url = start_studio()
    u = urlparse(url)
    server = (u.hostname, u.port)
    body = {"skill": learned["skill"], "markers": drawn[0]["markers"], "samples": 100}
    want = post(server, "reproduce", body)[1]["mean"]
    outcomes = {"ok": 0, "closed": 0}
    lock = threading.Lock()
    stop_at = time.monotonic() + 60

    def client():
        while time.monotonic() < stop_at:
            try:
                status, a = post(server, "reproduce", body)
            except (ConnectionError, http.client.HTTPException, OSError):
                with lock:
                    outcomes["closed"] += 1
                return
            assert status == 200 and a["mean"] == want, (status, str(a)[:200])
            with lock:
                outcomes["ok"] += 1

    with concurrent.futures.ThreadPoolExecutor(max_workers=16) as pool:
        futures = [pool.submit(client) for _ in range(16)]
        deadline = time.monotonic() + 30
        while outcomes["ok"] < 32:
            assert time.monotonic() < deadline, outcomes
            time.sleep(0.02)
        assert stop(proc) == 0, "SIGTERM during requests must stop the studio cleanly (exit 0)"
        for f in futures:
            f.result(timeout=60)
    assert outcomes["closed"] == 16, outcomes  # every client saw the server go


def test_a_signal_at_once_still_stops_it():
    # SIGTERM right after the first line, before the server may be listening: still exit 0.
    for _ in range(5):
        proc, _ = start_studio()
        assert stop(proc) == 0


def test_busy_port_and_non_loopback_host():
    proc, url = start_studio()
    try:
        port = urlparse(url).port
        r = subprocess.run([TOOL, "studio", "--port", str(port)], capture_output=True, text=True,
                           timeout=20)
        assert r.returncode == 1
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and f"cannot listen on 127.0.0.1:{port}" in lines[0], r.stderr
        assert "--port 0" in lines[0]
    finally:
        assert stop(proc) == 0
    proc = subprocess.Popen([TOOL, "studio", "--port", "0", "--host", "0.0.0.0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert re.fullmatch(r"tpgmm studio: http://0\.0\.0\.0:\d+/\?token=[0-9a-f]{32}\n",
                            proc.stdout.readline())
        note = proc.stderr.readline()
        assert "not loopback" in note and "token" in note, note
    finally:
        assert stop(proc) == 0
    r = subprocess.run([TOOL, "studio", "--port", "70000"], capture_output=True, text=True)
    assert r.returncode == 2 and "--port" in r.stderr


# --- the skill by its key (docs/STUDIO.md, "Live dragging") --------------------------------------


@pytest.fixture(scope="module")
def two_skills(server, learned, drawn):
    """The learned skill (5 demonstrations, K 4) and another (4 demonstrations, K 3), each with
    its key from a full-skill reproduction."""
    demos = demos_file([a["demonstration"] for a in drawn[:4]])
    status, b = post(server, "fit", {"demonstrations": demos, "k": 3, "reg": 1e-4})
    assert status == 200, b
    out = []
    for skill in (learned["skill"], b["skill"]):
        status, a = post(server, "reproduce", {"skill": skill, "markers": drawn[0]["markers"],
                                               "samples": 100})
        assert status == 200, a
        assert re.fullmatch(r"[0-9a-f]{16}-\d+", a["skill_key"]), a["skill_key"]
        out.append({"skill": skill, "key": a["skill_key"], "answer": a})
    return out


def tool_reproduction(learned, skill, demo, name):
    d = learned["dir"]
    (d / f"{name}.skill.json").write_text(json.dumps(skill))
    (d / f"{name}.demo.json").write_text(json.dumps(demos_file([demo])))
    run_tool("reproduce", str(d / f"{name}.skill.json"), str(d / f"{name}.demo.json"), "-o",
             str(d / f"{name}.r.json"))
    return json.loads((d / f"{name}.r.json").read_text())["trajectories"][0]


def test_a_skill_key_reproduces_the_skill_it_names(server, learned, drawn, two_skills):
    # Two different skills: each key gives its own skill's reproduction, the tool's for that
    # skill file (explicit frames: the same numbers, 1e-12), and the same answer as the skill.
    assert two_skills[0]["key"] != two_skills[1]["key"]
    demo = drawn[1]["demonstration"]
    means = []
    for k, s in enumerate(two_skills):
        tool = tool_reproduction(learned, s["skill"], demo, f"keyed{k}")
        status, a = post(server, "reproduce", {"skill_key": s["key"], "frames": demo["frames"],
                                               "samples": 100})
        assert status == 200, a
        assert a["skill_key"] == s["key"]
        assert all_close(a["mean"], tool["mean"]) and all_close(a["sigma"], tool["sigma"])
        assert len(a["products"]) == (4, 3)[k]
        status, b = post(server, "reproduce", {"skill": s["skill"], "frames": demo["frames"],
                                               "samples": 100})
        assert status == 200 and b["skill_key"] == s["key"]
        assert {**a, "ms": 0} == {**b, "ms": 0}  # bit for bit: the same skill, the same code
        means.append(a["mean"])
    assert not all_close(means[0], means[1], 1e-3)  # the two skills are told apart


def test_the_key_is_the_skills_content(server, two_skills):
    # The same skill with its fields in another order has the same key; a skill that differs in
    # one character of its fit report has another.
    skill = two_skills[0]["skill"]
    reordered = {k: skill[k] for k in reversed(list(skill))}
    changed = json.loads(json.dumps(skill))
    changed["fit"]["message"] += "."
    keys = []
    for s in (reordered, changed):
        status, a = post(server, "reproduce", {"skill": s, "markers": {
            "start": {"at": [-0.9, -0.3], "angle": 0.3}, "object": {"at": [0.0, 0.3]},
            "dustpan": {"at": [0.9, -0.2], "angle": 2.9}}, "samples": 50})
        assert status == 200, a
        keys.append(a["skill_key"])
    assert keys[0] == two_skills[0]["key"] and keys[1] != two_skills[0]["key"]


def test_control_by_the_skill_key(server, drawn, two_skills):
    body = {"markers": drawn[2]["markers"], "samples": 100, "order": 2, "r": 1e-3}
    answers = []
    for s in two_skills:
        status, a = post(server, "control", {**body, "skill_key": s["key"]})
        assert status == 200, a
        status, b = post(server, "control", {**body, "skill": s["skill"]})
        assert status == 200, b
        assert {**a, "ms": 0} == {**b, "ms": 0} and a["skill_key"] == s["key"]
        answers.append(a)
    assert not all_close(answers[0]["lqt"]["x"], answers[1]["lqt"]["x"], 1e-3)


def no_memory(skill):
    return {k: v for k, v in skill.items() if k != "memory"}


def bad_sigma(skill):
    s = json.loads(json.dumps(skill))
    s["model"]["sigma"][0][0][0][0] = -1.0  # not positive definite
    return s


@pytest.mark.parametrize("change, status, words", [
    (lambda b, s: {**b, "skill_key": s["key"], "skill": s["skill"]}, 400,
     'give "skill" or "skill_key", not both'),
    (lambda b, s: {**b, "skill_key": 5}, 400, '"skill_key" must be the string'),
    (lambda b, s: {**b, "skill_key": ""}, 400, '"skill_key" must be the string'),
    (lambda b, s: {**b, "skill_key": "a" * 65}, 400, '"skill_key" must be the string'),
    (lambda b, s: {**b, "skill_key": "0123456789abcdef-10"}, 410,
     'names no skill this server holds'),
    (lambda b, s: {**b, "skill_key": s["key"], "samples": 1}, 400, '"samples"'),
    (lambda b, s: {**b, "skill_key": s["key"], "smooth": 0}, 400, '"smooth"'),
    (lambda b, s: {**b, "skill": no_memory(s["skill"])}, 400, "memory"),
    (lambda b, s: {**b, "skill": bad_sigma(s["skill"])}, 400, "sigma"),
    (lambda b, s: {"markers": b["markers"]}, 400, 'missing field "skill"'),
])
@pytest.mark.parametrize("route", ["reproduce", "control"])
def test_skill_key_bad_input(server, drawn, two_skills, route, change, status, words):
    body = {"markers": drawn[0]["markers"], "samples": 100}
    got, a = post(server, route, change(body, two_skills[0]))
    assert got == status, a
    assert words in a["error"] and "\n" not in a["error"], a


def test_a_restarted_server_holds_no_key(two_skills, drawn):
    # Keys live in the server's memory only: a new server answers 410 to an old key, and the page
    # sends the skill again, which gives the same key (the content's).
    s = two_skills[0]
    body = {"markers": drawn[0]["markers"], "samples": 100}
    proc, url = start_studio()
    try:
        u = urlparse(url)
        there = (u.hostname, u.port)
        got, a = post(there, "reproduce", {**body, "skill_key": s["key"]})
        assert got == 410 and 'send "skill" again' in a["error"], a
        got, a = post(there, "reproduce", {**body, "skill": s["skill"]})
        assert got == 200 and a["skill_key"] == s["key"], a
        got, b = post(there, "reproduce", {**body, "skill_key": s["key"]})
        assert got == 200 and b["mean"] == a["mean"], b
    finally:
        assert stop(proc) == 0


def test_the_held_skills_are_bounded(two_skills, drawn):
    # 32 skills are held, the most recently used first: after 32 others the first is gone (410),
    # the last 32 are there.
    body = {"markers": drawn[0]["markers"], "samples": 20}
    proc, url = start_studio()
    try:
        u = urlparse(url)
        there = (u.hostname, u.port)
        keys = []
        for i in range(33):
            s = json.loads(json.dumps(two_skills[1]["skill"]))
            s["fit"]["message"] += f" ({i})"
            got, a = post(there, "reproduce", {**body, "skill": s})
            assert got == 200, a
            keys.append(a["skill_key"])
        assert len(set(keys)) == 33
        got, a = post(there, "reproduce", {**body, "skill_key": keys[0]})
        assert got == 410, a
        for key in reversed(keys[1:]):
            got, a = post(there, "reproduce", {**body, "skill_key": key})
            assert got == 200, a
    finally:
        assert stop(proc) == 0


def test_api_answers_are_not_compressed(server, learned, drawn):
    # A client that accepts Brotli and gzip (as Chromium does) gets the answer as is: compressing
    # a 32 kB reproduction took 50-80 ms on loopback (apps/cmd_studio.cpp send()), most of a
    # live drag's round trip. The body is the JSON itself, byte for byte, declared as UTF-8.
    host, port = server
    body = json.dumps({"skill": learned["skill"], "markers": drawn[0]["markers"], "samples": 200})
    conn = http.client.HTTPConnection(host, port, timeout=60)
    conn.request("POST", "/api/reproduce", body=body.encode(),
                 headers={"Content-Type": "application/json",
                          "Accept-Encoding": "br, gzip, deflate"})
    res = conn.getresponse()
    raw = res.read()
    conn.close()
    assert res.status == 200
    assert res.getheader("Content-Encoding") is None
    assert res.getheader("Content-Type") == "application/json; charset=utf-8"
    assert json.loads(raw.decode())["mean"]
