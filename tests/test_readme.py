"""Every README example runs as written: its ```python blocks, in order, as one script."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
READMES = sorted([ROOT / "README.md", *ROOT.glob("scara_pin/**/README.md"), *ROOT.glob("scripts/**/README.md")])
BLOCK = re.compile(r"^```python[^\n]*\n(.*?)^```", re.MULTILINE | re.DOTALL)


def python_blocks(text: str) -> list[str]:
    """The fenced ```python blocks of a Markdown text, in order."""
    return BLOCK.findall(text)


def test_the_block_reader_finds_fenced_python_blocks_only():
    text = "intro\n```python\na = 1\n```\n```sh\nls\n```\n    ```python\n```python title\nb = a + 1\n```\n"
    assert python_blocks(text) == ["a = 1\n", "b = a + 1\n"]


def test_the_readme_examples_run_in_order_as_one_script(tmp_path):
    """A block that stops at a placeholder (a name it never defines) or an error fails here."""
    sources = [(path, python_blocks(path.read_text(encoding="utf-8"))) for path in READMES]
    assert sum(len(blocks) for _, blocks in sources) >= 3  # the Library section's, at least
    for path, blocks in sources:
        if not blocks:
            continue
        script = tmp_path / f"{path.parent.name}_{path.stem}.py"
        script.write_text(
            "\n".join(f"# --- block {i + 1}\n{block}" for i, block in enumerate(blocks)), encoding="utf-8"
        )
        env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
        done = subprocess.run(
            [sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, f"{path.relative_to(ROOT)}: its python blocks fail as one script:\n{done.stderr}"
