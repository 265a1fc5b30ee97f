"""The tour in docs/PYTHON.md runs as written."""

from __future__ import annotations

import re

from conftest import REPO


def test_the_tour_in_the_docs_runs(tmp_path, shared_data, monkeypatch):
    text = (REPO / "docs" / "PYTHON.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1
    # The tour reads the shared data relative to the checkout and writes skill.json in the
    # current directory: run it in a temporary one.
    code = blocks[0].replace('"../shared/data/', f'"{shared_data}/')
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/PYTHON.md", "exec"), {})
    assert (tmp_path / "skill.json").is_file()
