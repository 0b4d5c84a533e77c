"""The README's Python examples run as written, and its set-up commands are the ones CI runs."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_python_examples_run() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.DOTALL)
    assert blocks
    for block in blocks:
        if block.startswith("# needs a display"):
            continue  # the viewer loop opens a window; tests/test_render.py compiles it
        exec(compile(block, "README.md", "exec"), {})


def test_readme_opens_with_the_two_set_up_commands() -> None:
    commands = re.findall(r"```bash\n(.*?)\n```", README, flags=re.DOTALL)
    assert commands[0].endswith("qpik run tasks/panda_reach.toml")
    assert 'pip install -e ".[dev]"' in commands[0]
    assert commands[1].endswith("pytest")
    ci = (ROOT / ".ci" / "run").read_text()
    assert "qpik run tasks/panda_reach.toml" in ci and "pytest" in ci
