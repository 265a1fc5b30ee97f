"""`pip install .` from the repository root works without a package index (docs/PYTHON.md):
a venv with the system's packages (numpy, setuptools, wheel), `pip install --no-build-isolation
--no-index REPO`, then the estimator from that venv's python outside the source tree gives the
in-tree module's numbers (to 1e-12 relative).

It compiles the library and the module once (Release, `nice`, CMAKE_BUILD_PARALLEL_LEVEL=2):
minutes, so ctest runs it as its own test (python_pip_install, python/CMakeLists.txt) beside
python_pytest. TPGMM_SKIP_PIP_INSTALL=1 skips it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import tpgmm
from conftest import REPO

SCRIPT = """
import sys
import numpy as np
import tpgmm, tpgmm.plot
demos = tpgmm.load_demonstrations(sys.argv[1])
est = tpgmm.TaskParameterizedGMM(n_components=3).fit(demos)
mean, cov = est.predict(demos[3].frames, demos[3].t, return_cov=True)
np.savez(sys.argv[2], weights=est.weights_, means=est.means_, covariances=est.covariances_,
         mean=mean, cov=cov, score=est.score(demos), error=est.error(demos))
print(tpgmm.__file__)
print(tpgmm.__version__)
"""


def in_tree(demos_path):
    demos = tpgmm.load_demonstrations(demos_path)
    est = tpgmm.TaskParameterizedGMM(n_components=3).fit(demos)
    mean, cov = est.predict(demos[3].frames, demos[3].t, return_cov=True)
    return dict(weights=est.weights_, means=est.means_, covariances=est.covariances_,
                mean=mean, cov=cov, score=est.score(demos), error=est.error(demos))


def test_pip_install_of_the_repository_and_use_outside_the_tree(tmp_path, tpgmm01):
    if os.environ.get("TPGMM_SKIP_PIP_INSTALL") == "1":
        pytest.skip("TPGMM_SKIP_PIP_INSTALL=1")
    egg_info = REPO / "python" / "tpgmm.egg-info"
    egg_info_before = egg_info.exists()
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)],
                   check=True, capture_output=True)
    python = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(PYTHONNOUSERSITE="1", CMAKE_BUILD_PARALLEL_LEVEL="2",
               TPGMM_PIP_BUILD_DIR=str(tmp_path / "build"), PIP_DISABLE_PIP_VERSION_CHECK="1")

    start = time.monotonic()
    pip = subprocess.run(["nice", "-n", "10", str(python), "-m", "pip", "install",
                          "--no-build-isolation", "--no-index", "--no-cache-dir", str(REPO)],
                         env=env, cwd=tmp_path, capture_output=True, text=True)
    seconds = time.monotonic() - start
    assert pip.returncode == 0, f"pip install failed:\n{pip.stdout[-6000:]}\n{pip.stderr[-6000:]}"
    print(f"pip install: {seconds:.0f} s")
    assert egg_info.exists() == egg_info_before  # setuptools wrote nothing into the sources

    out = tmp_path / "installed.npz"
    demos_json = (tpgmm01 / "demos.json").resolve()  # the script runs elsewhere
    run = subprocess.run([str(python), "-c", SCRIPT, str(demos_json), str(out)],
                         env=env, cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    module_file, version = run.stdout.split()
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()"
                           "['platlib'])"], env=env, capture_output=True, text=True,
                          check=True).stdout.strip()
    assert Path(module_file) == Path(site) / "tpgmm" / "__init__.py"  # the venv's, not the tree's
    assert version == tpgmm.__version__

    installed = np.load(out)
    expected = in_tree(tpgmm01 / "demos.json")
    for name, want in expected.items():
        got = installed[name]
        want = np.asarray(want)
        assert got.shape == want.shape, name
        scale = max(1.0, float(np.abs(want).max()))
        assert float(np.abs(got - want).max()) <= 1e-12 * scale, name

    # pip knows what it installed, and removes it again
    shown = subprocess.run([str(python), "-m", "pip", "show", "tpgmm"], env=env,
                           capture_output=True, text=True, check=True).stdout
    assert f"Version: {tpgmm.__version__}" in shown
    subprocess.run([str(python), "-m", "pip", "uninstall", "-y", "tpgmm"], env=env,
                   capture_output=True, check=True)
    assert not (Path(site) / "tpgmm").exists()
