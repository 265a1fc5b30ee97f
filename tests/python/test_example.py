"""The newcomer's example runs and writes its figure."""

from __future__ import annotations

import os
import subprocess
import sys

from conftest import REPO

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_learn_and_add_writes_its_figure(tmp_path, data_dir):
    out = tmp_path / "fig" / "learn_and_add.png"  # the directory is created by the example
    env = dict(os.environ, TPGMM_DATA=str(data_dir))
    result = subprocess.run(
        [sys.executable, str(REPO / "examples" / "learn_and_add.py"), "--out", str(out)],
        capture_output=True, text=True, env=env, timeout=300)
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[:8] == PNG_MAGIC
    rows = {line.split()[0]: [float(v) for v in line.split()[1:]]
            for line in result.stdout.splitlines()
            if line.startswith(("demo0", "mean "))}
    before, after = rows["demo04"]
    assert after < before  # the added demonstration is reproduced better
    assert f"figure written to {out}" in result.stdout
