"""The documented user install (docs/PYTHON.md) works: `cmake --install` into a prefix, a .pth
file in the user site, then `import tpgmm` from anywhere, without PYTHONPATH.

PYTHONUSERBASE stands in for ~/.local so that the test touches nothing of the user's.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest


def test_install_into_a_prefix_and_import_through_a_pth_file(tmp_path, tpgmm01):
    build = os.environ.get("TPGMM_BUILD_DIR")
    cmake = os.environ.get("TPGMM_CMAKE", "cmake")
    if not build:
        pytest.skip("TPGMM_BUILD_DIR is not set (ctest sets it)")
    userbase = tmp_path / "local"  # plays ~/.local
    subprocess.run([cmake, "--install", build, "--prefix", str(userbase)], check=True,
                   capture_output=True)
    package = userbase / "lib" / "python3" / "dist-packages" / "tpgmm"
    assert {p.name for p in package.iterdir()} >= {"__init__.py", "plot.py"}
    assert any(p.name.startswith("_tpgmm") and p.suffix == ".so" for p in package.iterdir())

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONUSERBASE"] = str(userbase)
    user_site = subprocess.run([sys.executable, "-m", "site", "--user-site"], env=env,
                               check=True, capture_output=True, text=True).stdout.strip()
    assert user_site.startswith(str(userbase))
    Path(user_site).mkdir(parents=True, exist_ok=True)
    (Path(user_site) / "tpgmm.pth").write_text(str(package.parent) + "\n")

    code = ("import tpgmm, tpgmm.plot; "
            f"d = tpgmm.load_demonstrations({str(tpgmm01 / 'demos.json')!r}); "
            "s = tpgmm.fit(d, K=3); print(tpgmm.__file__); print(s.fit.iterations)")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, check=True,
                         capture_output=True, text=True).stdout.split()
    assert out[0] == str(package / "__init__.py")
    assert int(out[1]) > 0


def test_installed_studio_serves_its_page(tmp_path):
    """`<prefix>/bin/tpgmm studio` serves the page compiled into it (the stderr line says so), the
    bytes of the source tree's studio/."""
    import signal
    import urllib.request

    build = os.environ.get("TPGMM_BUILD_DIR")
    cmake = os.environ.get("TPGMM_CMAKE", "cmake")
    if not build:
        pytest.skip("TPGMM_BUILD_DIR is not set (ctest sets it)")
    prefix = tmp_path / "prefix"
    subprocess.run([cmake, "--install", build, "--prefix", str(prefix)], check=True,
                   capture_output=True)
    proc = subprocess.Popen([str(prefix / "bin" / "tpgmm"), "studio", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        url = proc.stdout.readline().split(": ", 1)[1].strip()
        serving = proc.stderr.readline()
        assert "compiled into this tpgmm" in serving, serving
        studio = Path(__file__).resolve().parents[2] / "studio"
        for path, file in [("", "index.html"), ("studio.js", "studio.js")]:
            with urllib.request.urlopen(url + path, timeout=10) as r:
                assert r.status == 200 and r.read() == (studio / file).read_bytes()
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 0
