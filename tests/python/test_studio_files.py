"""A skill and demonstrations made in the studio are files the Python package reads: fitted and
added through the studio's API (what the page does), saved with PUT /api/files into --dir, then
loaded with tpgmm.load_skill / load_demonstrations and compared with the package's own
computation on the same demonstrations (1e-12 relative: the same library code)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import urllib.request

import numpy as np
import pytest

import tpgmm


def _call(url, method, path, body):
    req = urllib.request.Request(url + path, data=json.dumps(body).encode(), method=method,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=60) as r:
        return json.loads(r.read().decode())


def test_studio_files_load_in_python(tmp_path, cli):
    tool = os.environ["TPGMM_CLI"]
    demos_path = tmp_path / "sweeping.json"
    cli("generate", "sweeping", "-o", str(demos_path))
    generated = json.loads(demos_path.read_text())
    proc = subprocess.Popen([tool, "studio", "--port", "0", "--dir", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        url = proc.stdout.readline().split(": ", 1)[1].strip()
        drawn = []
        for d in generated["demos"][:7]:  # strokes as the page sends them: [time_ms, x, y]
            a = _call(url, "POST", "api/demonstration",
                      {"name": d["name"], "object": d["frames"][1]["b"], "samples": 100,
                       "stroke": [[10.0 * k, y[0], y[1]] for k, y in enumerate(d["y"])]})
            drawn.append(a["demonstration"])
        file = lambda entries: {"format": "tpgmm.demonstrations", "version": 1, "dim": 2,
                                "frames": 3, "demos": entries}
        skill = _call(url, "POST", "api/fit", {"demonstrations": file(drawn[:6]), "k": 4})["skill"]
        added = _call(url, "POST", "api/add", {"skill": skill, "method": "direct",
                                               "demonstrations": file(drawn[6:])})["skill"]
        for name, body in [("studio.skill.json", added), ("studio.demos.json", file(drawn))]:
            _call(url, "PUT", "api/files/" + name, body)
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 0

    s = tpgmm.load_skill(str(tmp_path / "studio.skill.json"))
    demos = tpgmm.load_demonstrations(str(tmp_path / "studio.demos.json"))
    assert [d.name for d in demos] == [d["name"] for d in generated["demos"][:7]]
    assert s.model.K == 4 and s.memory.sample_count == 700
    assert [h.op for h in s.history] == ["fit", "add"]
    # the package's own fit + direct update on the loaded demonstrations: the same skill
    mine = tpgmm.add_by_direct_update(tpgmm.fit(demos[:6], K=4), demos[6:]).skill
    np.testing.assert_allclose(s.model.priors, mine.model.priors, rtol=1e-12, atol=1e-14)
    mean, _ = tpgmm.reproduce(s.model, demos[6].frames, demos[6].t)
    assert mean.shape == (100, 2) and np.isfinite(mean).all()
