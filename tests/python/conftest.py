"""Shared fixtures of the Python tests.

ctest (python/CMakeLists.txt) runs them with PYTHONPATH=<build>/python, TPGMM_CLI=<the tpgmm
tool of the same build> and TPGMM_DATA=<the data/ folder of the source tree>. Run by hand:

    PYTHONPATH=build/python TPGMM_CLI=build/tpgmm /usr/bin/python3 -m pytest -q tests/python
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

import tpgmm

REPO = Path(__file__).resolve().parents[2]


def _data_dir() -> Path:
    path = Path(os.environ.get("TPGMM_DATA", REPO / "data"))
    if not (path / "pbdlib-tpgmm01" / "demos.json").is_file():
        pytest.exit(f"pbdlib data not found at {path} (set TPGMM_DATA)", returncode=2)
    return path


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return _data_dir()


@pytest.fixture(scope="session")
def tpgmm01(data_dir) -> Path:
    """pbdlib-tpgmm01: 4 demos x 200 samples, D = 2, P = 2, time as stored, reference K = 3."""
    return data_dir / "pbdlib-tpgmm01"


@pytest.fixture(scope="session")
def tpgmr01(data_dir) -> Path:
    """pbdlib-tpgmr01: the same four trajectories rounded to 8 digits (demo_TPGMR01)."""
    return data_dir / "pbdlib-tpgmr01"


@pytest.fixture(scope="session")
def reference(tpgmm01) -> dict:
    return json.loads((tpgmm01 / "reference.json").read_text())


@pytest.fixture()
def demos(tpgmm01):
    return tpgmm.load_demonstrations(tpgmm01 / "demos.json")


@pytest.fixture(scope="session")
def cli():
    """Runs the `tpgmm` tool of the same build: cli(args...) -> CompletedProcess (text)."""
    path = os.environ.get("TPGMM_CLI")
    if not path:
        candidate = REPO / "build" / "tpgmm"
        path = str(candidate) if candidate.is_file() else None
    if not path or not Path(path).is_file():
        pytest.skip("the tpgmm tool is not available (set TPGMM_CLI)")

    def run(*args, check: bool = True):
        result = subprocess.run([path, *map(str, args)], capture_output=True, text=True)
        if check and result.returncode != 0:
            raise AssertionError(f"tpgmm {' '.join(map(str, args))} failed "
                                 f"({result.returncode}): {result.stderr}")
        return result

    return run


def _products_and_gmr_written_out(model, frames, t):
    """The reproduction computed here, sample by sample, independently of the library: per
    component the product of the Gaussians mapped by each frame (eq. 1-2: precisions summed, the
    mean from the precision-weighted mapped means), then GMR on time (eq. 3-5: weights
    pi_i N(t | mu_t, sigma_tt), conditional means and covariances, the mixture's moments).
    `frames`: one list of T (A, b) pairs per frame. Returns (mean T x D, covariance T x D x D)."""
    import numpy as np

    priors = np.asarray(model.priors)
    mu = np.asarray(model.mu)        # P x K x (1+D)
    sigma = np.asarray(model.sigma)  # P x K x (1+D) x (1+D)
    P, K, n = mu.shape
    D = n - 1
    T = len(t)
    means, covs = np.empty((T, D)), np.empty((T, D, D))
    for k in range(T):
        w, m, c = np.empty(K), [], []
        for i in range(K):
            precision, weighted = np.zeros((n, n)), np.zeros(n)
            for j in range(P):
                A, b = (np.asarray(x, dtype=float) for x in frames[j][k])
                Al, bl = np.eye(n), np.zeros(n)
                Al[1:, 1:], bl[1:] = A, b
                S_inv = np.linalg.inv(Al @ sigma[j, i] @ Al.T)
                precision += S_inv
                weighted += S_inv @ (Al @ mu[j, i] + bl)
            s = np.linalg.inv(precision)
            mean = s @ weighted
            s_tt, s_yt = s[0, 0], s[1:, 0]
            w[i] = priors[i] * np.exp(-0.5 * (t[k] - mean[0]) ** 2 / s_tt) / np.sqrt(
                2.0 * np.pi * s_tt)
            m.append(mean[1:] + s_yt / s_tt * (t[k] - mean[0]))
            c.append(s[1:, 1:] - np.outer(s_yt, s_yt) / s_tt)
        w /= w.sum()
        means[k] = sum(w[i] * m[i] for i in range(K))
        second = sum(w[i] * (c[i] + np.outer(m[i], m[i])) for i in range(K))
        covs[k] = second - np.outer(means[k], means[k])
    return means, covs


def _moving_frames(demo, amplitude=0.05):
    """`demo`'s frames made to move: every sample its own frame (a rotation of up to `amplitude`
    rad and a shift of up to `amplitude`, different at every sample and for every frame), so no
    track is constant in value and the library cannot collapse it to one frame. One list of T
    (A, b) pairs per frame."""
    import numpy as np

    out = []
    for j, f in enumerate(demo.frames):
        A0, b0 = np.asarray(f.A), np.asarray(f.b)
        track = []
        for k in range(demo.T):
            u = k + 1.7 * j
            a = amplitude * np.sin(0.37 * u)
            R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            track.append((R @ A0, b0 + amplitude * np.array([np.cos(0.23 * u), np.sin(0.41 * u)])))
        out.append(track)
    return out


@pytest.fixture(scope="session")
def gmr_written_out():
    """(model, frames as per-sample (A, b) lists, t) -> (mean, covariance), computed in numpy."""
    return _products_and_gmr_written_out


@pytest.fixture(scope="session")
def moving_frames():
    """demo -> its frames, moving: one list of T (A, b) pairs per frame."""
    return _moving_frames
