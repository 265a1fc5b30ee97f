"""Installed, the tool finds its figure scripts: `cmake --install` of this build into a fresh
prefix, then `P/bin/tpgmm experiment sweeping` and `P/bin/tpgmm plot`, run from a directory
outside the source tree, draw their figures with the scripts of P/share/tpgmm/experiments."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = ("plot.py", "plot_skill.py", "figure_common.py")


def assert_picture(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(str(path))
    assert img.ndim == 3 and min(img.shape[:2]) > 200, img.shape
    flat = img.reshape(-1, img.shape[2])
    assert np.unique(np.round(flat * 255).astype(np.uint8), axis=0).shape[0] > 20
    assert flat.std(axis=0).max() > 0.05


@pytest.fixture(scope="module")
def prefix(tmp_path_factory):
    build = os.environ.get("TPGMM_BUILD_DIR")
    if not build:
        pytest.skip("TPGMM_BUILD_DIR is not set (ctest sets it)")
    cmake = os.environ.get("TPGMM_CMAKE", "cmake")
    p = tmp_path_factory.mktemp("prefix")
    subprocess.run([cmake, "--install", build, "--prefix", str(p)], check=True,
                   capture_output=True)
    assert not str(p).startswith(str(REPO))
    return p


def run(prefix, cwd, *args):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TPGMM_CLI")}
    r = subprocess.run([str(prefix / "bin" / "tpgmm"), *map(str, args)], cwd=cwd, env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, f"tpgmm {' '.join(map(str, args))}: {r.stderr}"
    return r


def test_the_figure_scripts_are_installed(prefix):
    installed = prefix / "share" / "tpgmm" / "experiments"
    for name in SCRIPTS:
        assert (installed / name).read_bytes() == (REPO / "experiments" / name).read_bytes()
    # The package's drawing module, which the scripts load by path (figure_common.py).
    assert (installed / "tpgmm_plot.py").read_bytes() == \
        (REPO / "python" / "tpgmm" / "plot.py").read_bytes()


def test_installed_experiment_draws_its_figures(prefix, tmp_path):
    work = tmp_path / "elsewhere"
    work.mkdir()
    r = run(prefix, work, "experiment", "sweeping", "--out", "out")
    # The script of the prefix, not of the source tree.
    assert str(prefix / "share" / "tpgmm" / "experiments" / "plot.py") in r.stderr
    figures = work / "out" / "figures"
    for name in ("sweeping_reproduction", "sweeping_added", "sweeping_learned", "summary",
                 "normalised"):
        assert_picture(figures / f"{name}.png")
        svg = (figures / f"{name}.svg").read_text()
        assert "<svg" in svg and len(svg) > 10000


def test_installed_plot_draws_a_skill(prefix, tmp_path):
    work = tmp_path / "elsewhere"
    work.mkdir()
    run(prefix, work, "generate", "sweeping", "-o", "sw.json", "-q")
    run(prefix, work, "fit", "sw.json", "-k", 4, "-o", "skill.json")
    run(prefix, work, "plot", "skill.json", "sw.json", "-o", "skill.png")
    run(prefix, work, "plot", "skill.json", "-o", "skill.svg", "--demo", "demo03")
    assert_picture(work / "skill.png")
    assert "<svg" in (work / "skill.svg").read_text()
