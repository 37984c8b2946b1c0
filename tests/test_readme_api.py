"""The README's Python API section: its `python` blocks run as written (from the checkout's root)."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def api_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("### Python API"):]
    section = section[: section.index("\n## ", 1)] if "\n## " in section else section
    return re.findall(r"^```python\n(.*?)^```", section, re.M | re.S)


def test_the_readme_api_examples_run(capsys):
    blocks = api_blocks()
    assert blocks, "the README has no python block in its Python API section"
    here = os.getcwd()
    os.chdir(ROOT)
    try:
        for block in blocks:
            exec(compile(block, "README.md", "exec"), {"__name__": "readme"})
    finally:
        os.chdir(here)
    out = capsys.readouterr().out
    # the plan printed is the one the comment under it shows
    shown = re.search(r"^# (\[.*\])$", blocks[0], re.M).group(1)
    assert shown in out
