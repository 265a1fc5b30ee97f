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


def test_from_csv_to_a_skill_a_new_situation_and_a_figure(tmp_path, cli):
    """examples/from_csv.sh: CSV trajectories + object points -> demonstrations -> skill ->
    situation from points -> reproduction -> figure, with the tool alone."""
    import json

    import numpy as np

    tool = os.environ["TPGMM_CLI"]
    result = subprocess.run(["bash", str(REPO / "examples" / "from_csv.sh"), str(tmp_path)],
                            capture_output=True, text=True, timeout=300,
                            env=dict(os.environ, TPGMM=tool))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "skill.png").read_bytes()[:8] == PNG_MAGIC
    # The imported frames are exactly the generator's (the CSVs are `generate sweeping --seed 1`).
    cli("generate", "sweeping", "-o", tmp_path / "generated.json", "-q")
    generated = {d["name"]: d for d in json.loads((tmp_path / "generated.json").read_text())["demos"]}
    imported = json.loads((tmp_path / "demos.json").read_text())["demos"]
    assert [d["name"] for d in imported] == [f"demo0{k}" for k in range(1, 7)]
    for d in imported:
        assert d["frames"] == generated[d["name"]]["frames"]  # bit for bit
        assert d["y"] == generated[d["name"]]["y"]
    # The reproduction for the new situation starts at its start point, passes near its object
    # and ends near its dustpan (measured 0.014, 0.072 and 0.123; tolerances 0.03, 0.1, 0.15: the
    # dustpan lies at the edge of what the six demonstrations show).
    mean = np.array(json.loads((tmp_path / "new_trajectory.json").read_text())
                    ["trajectories"][0]["mean"])
    assert np.linalg.norm(mean[0] - [-0.9, -0.35]) < 0.03
    assert np.min(np.linalg.norm(mean - [0.0, 0.45], axis=1)) < 0.1
    assert np.linalg.norm(mean[-1] - [0.85, -0.25]) < 0.15
