"""The README's API tour runs as written (from the repository root)."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_api_tour_runs(capsys):
    text = (ROOT / "README.md").read_text()
    tour = text[text.index("## API tour") :]
    block = re.search(r"```python\n(.*?)```", tour, re.S)
    assert block is not None, "no python block in the API tour"
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        namespace: dict = {}
        exec(compile(block.group(1), "README.md", "exec"), namespace)
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    assert "fell: False" in out, out
    assert namespace["J_mid"] > 0 and namespace["J_exact"] > 0
