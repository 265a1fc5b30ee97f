"""`tpgmm plot` and `tpgmm info` through the tool: bad input exits 2 with one line, the figure
is written and is a real picture, missing Python pieces exit 1 saying what to install, the plot
data agree with the library, and info's per-component figures agree with the skill file."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest

import tpgmm


def one_line(result):
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    return lines[0]


def assert_picture(path):
    """A PNG that matplotlib reads, of a real size and not a single colour."""
    import matplotlib.image as mpimg

    img = mpimg.imread(str(path))
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200, img.shape
    flat = img.reshape(-1, img.shape[2])
    assert np.unique(np.round(flat * 255).astype(np.uint8), axis=0).shape[0] > 20
    assert flat.std(axis=0).max() > 0.05


@pytest.fixture(scope="module")
def skill_file(tmp_path_factory, cli, tpgmm01):
    path = tmp_path_factory.mktemp("plot") / "skill.json"
    cli("fit", tpgmm01 / "demos.json", "-k", 3, "-o", path)
    return path


# ---- bad input -------------------------------------------------------------------------------

def test_unknown_figure_extension_exits_2_naming_the_option(cli, skill_file, tmp_path):
    for name in ("fig.pdf", "fig", "fig.png.txt"):
        r = cli("plot", skill_file, "-o", tmp_path / name, check=False)
        assert r.returncode == 2
        line = one_line(r)
        assert "-o/--output" in line and ".png or .svg" in line
    assert list(tmp_path.iterdir()) == []


def test_missing_skill_and_incompatible_demos_exit_2(cli, skill_file, tmp_path):
    r = cli("plot", tmp_path / "none.json", "-o", tmp_path / "f.png", check=False)
    assert r.returncode == 2 and "none.json" in one_line(r)
    sweeping = tmp_path / "sweeping.json"  # 3 frames; the skill has 2
    cli("generate", "sweeping", "-o", sweeping, "-q")
    r = cli("plot", skill_file, sweeping, "-o", tmp_path / "f.png", check=False)
    assert r.returncode == 2
    line = one_line(r)
    assert "sweeping.json" in line and "frames" in line
    r = cli("plot", skill_file, "--demo", "demo99", "-o", tmp_path / "f.png", check=False)
    assert r.returncode == 2
    line = one_line(r)
    assert "'demo99'" in line and "'demo01'" in line
    r = cli("plot", skill_file, "-o", tmp_path / "nodir" / "f.png", check=False)
    assert r.returncode == 2 and "does not exist" in one_line(r)
    assert not (tmp_path / "f.png").exists()


def test_missing_python_or_matplotlib_exits_1_saying_what_to_install(cli, skill_file, tmp_path):
    r = cli("plot", skill_file, "-o", tmp_path / "f.png", "--python", tmp_path / "no-python",
            check=False)
    assert r.returncode == 1
    assert "python3-matplotlib" in one_line(r)
    # An interpreter that cannot import matplotlib: Debian's python3 without its site packages.
    fake = tmp_path / "python-without-matplotlib"
    fake.write_text('#!/bin/sh\nexec /usr/bin/python3 -S "$@"\n')
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    r = cli("plot", skill_file, "-o", tmp_path / "f.png", "--python", fake, check=False)
    assert r.returncode == 1
    line = one_line(r)
    assert "matplotlib" in line and "python3-matplotlib" in line
    assert not (tmp_path / "f.png").exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith("tpgmm-plot")]


# ---- figures ----------------------------------------------------------------------------------

def test_plot_writes_png_and_svg(cli, skill_file, tpgmm01, tmp_path):
    png, svg = tmp_path / "skill.png", tmp_path / "skill.svg"
    out = cli("plot", skill_file, tpgmm01 / "demos.json", "-o", png).stdout
    assert str(png) in out and "demo01" in out
    assert_picture(png)
    cli("plot", skill_file, "--demo", "demo04", "-o", svg)  # frames from the skill's memory
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text and len(text) > 20000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["skill.png", "skill.svg"]


def test_plot_of_a_3d_skill_with_orientation(cli, tmp_path):
    demos, skill = tmp_path / "sleeve.json", tmp_path / "sleeve-skill.json"
    cli("generate", "sleeve", "-o", demos, "--group", "learn", "-q")
    cli("fit", demos, "-k", 4, "-o", skill)
    data = tmp_path / "sleeve-plot.json"
    cli("plot", skill, demos, "-o", tmp_path / "sleeve.png", "--json", data)
    assert_picture(tmp_path / "sleeve.png")
    d = json.loads(data.read_text())
    assert d["dim"] == 7 and d["frames"] == 3 and len(d["products"]) == 4


# ---- the numbers handed to the script are the library's ---------------------------------------

def product_of_gaussians(mus, sigmas, frames):
    """Eq. 2 in numpy for one component: mus[j], sigmas[j] in frame j; frames (A, b) spatial."""
    precision, weighted = 0, 0
    for mu, S, (A, b) in zip(mus, sigmas, frames):
        D = A.shape[0]
        Ab = np.eye(D + 1)
        Ab[1:, 1:] = A
        bb = np.concatenate([[0.0], b])
        m = Ab @ mu + bb
        C = Ab @ S @ Ab.T
        Ci = np.linalg.inv(C)
        precision = precision + Ci
        weighted = weighted + Ci @ m
    sigma = np.linalg.inv(precision)
    return sigma @ weighted, sigma


def test_plot_data_agree_with_the_library(cli, skill_file, tpgmm01, tmp_path):
    data_path = tmp_path / "plot.json"
    cli("plot", skill_file, tpgmm01 / "demos.json", "-o", tmp_path / "f.png", "--json",
        data_path, "--no-draw", "--demo", "demo02")
    assert not (tmp_path / "f.png").exists()
    d = json.loads(data_path.read_text())
    skill = tpgmm.load_skill(str(skill_file))
    demo = tpgmm.load_demonstrations(tpgmm01 / "demos.json")[1]
    assert d["situation"]["name"] == "demo02"
    mean, sigma = tpgmm.reproduce(skill, demo.frames, demo.t)
    np.testing.assert_allclose(d["reproduction"]["mean"], mean, rtol=0, atol=1e-12 * abs(mean).max())
    np.testing.assert_allclose(d["reproduction"]["sigma"], sigma, rtol=0,
                               atol=1e-12 * abs(sigma).max())
    mu, sg = np.asarray(skill.model.mu), np.asarray(skill.model.sigma)  # P x K x ...
    np.testing.assert_array_equal(np.array([f["mu"] for f in d["local"]]), mu)
    np.testing.assert_array_equal(np.array([f["sigma"] for f in d["local"]]), sg)
    frames = [(np.asarray(f.A), np.asarray(f.b)) for f in demo.frames]
    for i, p in enumerate(d["products"]):
        m, S = product_of_gaussians(mu[:, i], sg[:, i], frames)
        np.testing.assert_allclose(p["mu"], m, rtol=0, atol=1e-9 * abs(m).max())
        np.testing.assert_allclose(p["sigma"], S, rtol=0, atol=1e-9 * abs(S).max())


# ---- info --------------------------------------------------------------------------------------

def test_info_per_component_figures_agree_with_the_skill_file(cli, skill_file):
    info = json.loads(cli("info", skill_file, "--format", "json").stdout)
    stored = json.loads(skill_file.read_text())["model"]
    for key in ("K", "frames", "dim", "iterations", "converged", "stop", "loglik", "reg",
                "sample_count", "memory_demos", "memory_demo_names", "history"):
        assert key in info
    K, P, D = info["K"], info["frames"], info["dim"]
    assert info["priors"] == stored["priors"]
    assert abs(sum(info["priors"]) - 1.0) < 1e-12
    assert len(info["components"]) == K
    for i, c in enumerate(info["components"]):
        assert c["prior"] == stored["priors"][i]
        assert len(c["per_frame"]) == P
        for j, f in enumerate(c["per_frame"]):
            S = np.array(stored["sigma"][j][i])
            assert f["mu"] == stored["mu"][j][i]
            assert f["det"] == pytest.approx(np.linalg.det(S), rel=1e-10)
            assert f["det_spatial"] == pytest.approx(np.linalg.det(S[1:, 1:]), rel=1e-10)
            np.testing.assert_allclose(f["eig"], np.linalg.eigvalsh(S), rtol=1e-10)
            np.testing.assert_allclose(f["eig_spatial"], np.linalg.eigvalsh(S[1:, 1:]), rtol=1e-10)
            assert len(f["eig"]) == D + 1 and len(f["eig_spatial"]) == D

    table = cli("info", skill_file).stdout
    assert "| K | 3 |" in table
    rows = [line for line in table.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert [(r.split("|")[1].strip(), r.split("|")[3].strip()) for r in rows] == \
        [(str(i + 1), str(j + 1)) for i in range(K) for j in range(P)]


def test_plot_with_a_situations_file_and_chosen_coordinates(cli, skill_file, tpgmm01, tmp_path):
    demos = json.loads((tpgmm01 / "demos.json").read_text())
    for d in demos["demos"]:
        del d["y"]  # a situations file: times and frames only
    situations = tmp_path / "situations.json"
    situations.write_text(json.dumps(demos))
    data_path = tmp_path / "plot.json"
    cli("plot", skill_file, situations, "--demo", "demo03", "-o", tmp_path / "s.png",
        "--json", data_path, "--coords", "2,1")
    assert_picture(tmp_path / "s.png")
    d = json.loads(data_path.read_text())
    assert d["situation"]["name"] == "demo03" and d["demos"] == [] and d["coords"] == [2, 1]
    demo = tpgmm.load_demonstrations(tpgmm01 / "demos.json")[2]
    mean, _ = tpgmm.reproduce(tpgmm.load_skill(str(skill_file)), demo.frames, demo.t)
    np.testing.assert_allclose(d["reproduction"]["mean"], mean, rtol=0, atol=1e-12 * abs(mean).max())
    for coords in ("1,1", "1,3", "0,2"):
        r = cli("plot", skill_file, "--coords", coords, "-o", tmp_path / "c.png", check=False)
        assert r.returncode == 2 and "--coords" in one_line(r)


# ---- an executed run over the reproduction (tpgmm plot --executed) ----------------------------

def test_plot_draws_an_executed_run(cli, skill_file, tpgmm01, tmp_path):
    """The plan and the executed states handed to the script are the ones `simulate` wrote
    (position block, exactly: the numbers are copied, not recomputed), and the figure is drawn."""
    run = tmp_path / "run.json"
    cli("simulate", skill_file, tpgmm01 / "demos.json", "--push", "1:0.02,-0.02", "-o", run)
    entry = json.loads(run.read_text())["trajectories"][1]
    assert entry["name"] == "demo02"
    data_path, png = tmp_path / "plot.json", tmp_path / "run.png"
    cli("plot", skill_file, tpgmm01 / "demos.json", "--demo", "demo02", "--executed", run, "-o",
        png, "--json", data_path)
    assert_picture(png)
    c = json.loads(data_path.read_text())["controller"]
    D = 2
    assert c["order"] == 2 and c["target"] == "gmr"
    np.testing.assert_array_equal(c["planned"], np.asarray(entry["lqt"]["x"])[:, :D])
    np.testing.assert_array_equal(c["executed"], np.asarray(entry["executed"])[:, :D])
    # The push is in what is drawn: the executed path leaves the plan by the push (0.02 per axis).
    gap = np.abs(np.asarray(c["executed"]) - np.asarray(c["planned"])).max()
    assert 0.015 < gap < 0.03, gap


def test_plot_executed_bad_input(cli, skill_file, tpgmm01, tmp_path):
    plain = tmp_path / "plain.json"
    cli("reproduce", skill_file, tpgmm01 / "demos.json", "-o", plain)
    run = tmp_path / "run.json"
    cli("simulate", skill_file, tpgmm01 / "demos.json", "-o", run)
    short = json.loads(run.read_text())
    short["trajectories"][0]["executed"] = short["trajectories"][0]["executed"][:-1]
    (tmp_path / "short.json").write_text(json.dumps(short))
    nan = json.loads(run.read_text())
    nan["trajectories"][0]["lqt"]["x"][3][1] = "NaN"
    (tmp_path / "nan.json").write_text(json.dumps(nan))
    (tmp_path / "broken.json").write_text("{")
    cases = {
        plain: "has no \"lqt\"",
        tmp_path / "short.json": "executed must have 200 rows",
        tmp_path / "nan.json": "not a finite number",
        tmp_path / "broken.json": "not JSON",
        skill_file: "not a tpgmm.trajectories file",
    }
    for path, message in cases.items():
        r = cli("plot", skill_file, tpgmm01 / "demos.json", "--executed", path, "-o",
                tmp_path / "f.png", check=False)
        assert r.returncode == 2, (path, r.stderr)
        assert message in one_line(r), (path, r.stderr)
    r = cli("plot", skill_file, tpgmm01 / "demos.json", "--demo", "demo02", "--executed",
            tmp_path / "short.json", "-o", tmp_path / "f.png", "--json", tmp_path / "d.json",
            "--no-draw")
    assert r.returncode == 0  # only demo01's entry is short; demo02's is drawn
    r = cli("plot", skill_file, "--demo", "demo04", "--executed", run, "-o", tmp_path / "f.png",
            "--no-draw", "--json", tmp_path / "d.json")
    assert r.returncode == 0
    assert not (tmp_path / "f.png").exists()


# ---- a riemannian skill ------------------------------------------------------------------------

def rotation_matrix(q):
    """R(q) of a unit quaternion [qx qy qz qw] (R v = vec(q [v, 0] q^-1)), written here."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.fixture(scope="module")
def riemannian_files(tmp_path_factory, cli):
    """The sleeve task's learned demonstrations ([R3, S3]) and the tool's riemannian K = 3 skill."""
    base = tmp_path_factory.mktemp("plot-riemannian")
    demos, skill = base / "sleeve.json", base / "skill.json"
    cli("generate", "sleeve", "-o", demos, "--group", "learn", "-q")
    cli("fit", demos, "-k", 3, "--geometry", "riemannian", "-o", skill)
    return demos, skill


def test_plot_of_a_riemannian_skill_agrees_with_python_and_numpy(cli, riemannian_files, tmp_path):
    demos_path, skill_path = riemannian_files
    data_path, png = tmp_path / "plot.json", tmp_path / "sleeve-riemannian.png"
    cli("plot", skill_path, demos_path, "-o", png, "--json", data_path, "--demo", "demo02")
    assert_picture(png)
    d = json.loads(data_path.read_text())
    assert d["geometry"] == "riemannian" and d["space"] == ["R3", "S3"]
    assert d["coords"] == [1, 2] and d["tangent_coords"] == [1, 2]
    skill = tpgmm.load_skill(str(skill_path))
    assert isinstance(skill, tpgmm.RiemannianSkill)
    demo = next(x for x in tpgmm.load_demonstrations(demos_path) if x.name == "demo02")
    # The GMR mean and its tangent covariance: Python's reproduce of the same skill file.
    mean, sigma = tpgmm.reproduce(skill, demo.frames, demo.t)
    np.testing.assert_allclose(d["reproduction"]["mean"], mean, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d["reproduction"]["sigma"], sigma, rtol=0,
                               atol=1e-12 * abs(sigma).max())
    # The frames drawn: R(q) of the reproduced quaternion (y entries 4-7) at 12 regular samples.
    o = d["orientation"]
    T = demo.T
    assert o["offset"] == 3 and o["axes"] == [0, 1]
    assert o["samples"] == [round(k * (T - 1) / 11) for k in range(12)]
    np.testing.assert_array_equal(o["t"], np.asarray(demo.t)[o["samples"]])
    for k, q, R in zip(o["samples"], o["quaternion"], o["R"]):
        np.testing.assert_allclose(q, mean[k, 3:7], rtol=0, atol=1e-12)
        np.testing.assert_allclose(R, rotation_matrix(mean[k, 3:7]), rtol=0, atol=1e-12)
        assert abs(np.linalg.det(R) - 1) <= 1e-12
    # The Gaussians in each frame are the skill's, exactly (mu 1+D ambient, sigma 1+d tangent).
    mu, sg = np.asarray(skill.model.mu), np.asarray(skill.model.sigma)
    np.testing.assert_array_equal(np.array([f["mu"] for f in d["local"]]), mu)
    np.testing.assert_array_equal(np.array([f["sigma"] for f in d["local"]]), sg)
    # Local data: positions A_pos^-1 (p - b_pos), quaternions (b_q a)^-1 q, both of unit norm.
    for entry, x in zip(d["demos"], tpgmm.load_demonstrations(demos_path)):
        y = np.asarray(x.y)
        for j, f in enumerate(x.frames):
            A, b = np.asarray(f.A), np.asarray(f.b)
            local = np.asarray(entry["local"][j])
            positions = np.linalg.solve(A[:3, :3], (y[:, :3] - b[:3]).T).T
            np.testing.assert_allclose(local[:, :3], positions, rtol=0, atol=1e-12)
            assert np.max(np.abs(np.linalg.norm(local[:, 3:7], axis=1) - 1)) <= 1e-12
    # Products: K Gaussians on the manifold, unit quaternions, symmetric tangent covariances.
    assert len(d["products"]) == 3
    for p in d["products"]:
        assert abs(np.linalg.norm(p["mu"][4:8]) - 1) <= 1e-12
        S = np.asarray(p["sigma"])
        assert S.shape == (7, 7) and np.max(np.abs(S - S.T)) <= 1e-12 * abs(S).max()
        assert np.linalg.eigvalsh(S).min() > 0


def test_plot_draws_a_riemannian_run(cli, riemannian_files, tmp_path):
    """A riemannian skill's closed loop (tpgmm simulate on the manifold, a push on the orientation
    and one on the position): the plan drawn is the entry's poses and the executed path the
    executed states' poses, the numbers copied exactly; the figure is drawn."""
    demos_path, skill_path = riemannian_files
    run = tmp_path / "run.json"
    cli("simulate", skill_path, demos_path, "--push", "1:0.03,0,0,0,0.2,0", "-o", run)
    entry = json.loads(run.read_text())["trajectories"][0]
    assert entry["lqt"]["geometry"] == "riemannian"
    data_path, png = tmp_path / "plot.json", tmp_path / "run.png"
    cli("plot", skill_path, demos_path, "--executed", run, "-o", png, "--json", data_path)
    assert_picture(png)
    c = json.loads(data_path.read_text())["controller"]
    D = 7
    np.testing.assert_array_equal(c["planned"], np.asarray(entry["lqt"]["pose"]))
    np.testing.assert_array_equal(c["executed"], np.asarray(entry["executed"])[:, :D])
    gap = np.abs(np.asarray(c["executed"])[:, :3] - np.asarray(c["planned"])[:, :3]).max()
    assert 0.01 < gap < 0.04, gap  # the position push of 0.03 is in what is drawn


def test_plot_of_a_riemannian_skill_bad_input(cli, riemannian_files, tmp_path):
    demos_path, skill_path = riemannian_files
    r = cli("plot", skill_path, demos_path, "-o", tmp_path / "f.png", "--coords", "1,5",
            check=False)
    assert r.returncode == 2
    line = one_line(r)
    assert "--coords 5" in line and "quaternion" in line
    # A euclidean skill's run is not drawn over a riemannian skill's reproduction.
    euclidean_skill, euclidean_run = tmp_path / "e.json", tmp_path / "erun.json"
    cli("fit", demos_path, "-k", "3", "-q", "-o", euclidean_skill)
    cli("simulate", euclidean_skill, demos_path, "-o", euclidean_run)
    r = cli("plot", skill_path, demos_path, "-o", tmp_path / "f.png", "--executed",
            euclidean_run, check=False)
    assert r.returncode == 2 and "is a euclidean skill's run; the skill is riemannian" in \
        one_line(r), r.stderr
    # Coordinates 1 and 3 (x, z): the tangent rows follow, and the frames' axes are rows 0 and 2.
    data_path = tmp_path / "xz.json"
    cli("plot", skill_path, "-o", tmp_path / "xz.png", "--coords", "3,1", "--json", data_path,
        "--no-draw")
    d = json.loads(data_path.read_text())
    assert d["tangent_coords"] == [3, 1] and d["orientation"]["axes"] == [2, 0]
    assert not list(tmp_path.glob("*.png"))
