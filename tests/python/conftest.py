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
