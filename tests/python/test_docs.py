"""The Python code blocks of docs/PYTHON.md (the tour, the tasks) run as written, in order."""

from __future__ import annotations

import re

from conftest import REPO


def test_the_tour_in_the_docs_runs(tmp_path, data_dir, monkeypatch):
    text = (REPO / "docs" / "PYTHON.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 4  # the tour, the estimator, the tasks, a task a person defines
    # The tour reads data/ relative to the repository root and the blocks write skill.json
    # and sweeping.json in the current directory: run them in a temporary one, in order; they
    # share one namespace.
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        code = block.replace('"data/', f'"{data_dir}/')
        exec(compile(code, "docs/PYTHON.md", "exec"), namespace)
    assert (tmp_path / "skill.json").is_file()
    assert (tmp_path / "sweeping.json").is_file()
    assert (tmp_path / "reach.json").is_file()
