"""The README's library example runs as written, and its quick start matches .ci/run."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _section(title: str) -> str:
    text = README.read_text()
    start = text.index(f"## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end > 0 else None]


def test_library_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", _section("The library"), flags=re.S)
    assert len(blocks) == 1, "the library section has exactly one python example"
    assert 10 <= len(blocks[0].strip().splitlines()) <= 20
    exec(compile(blocks[0], "README.md:library", "exec"), {})
    out = capsys.readouterr().out
    assert "covers path points 0.." in out and "N" in out


def test_quick_start_is_two_commands_and_ci_runs_the_second():
    blocks = re.findall(r"```bash\n(.*?)```", _section("Quick start"), flags=re.S)
    assert len(blocks) == 1
    cmds = [line for line in blocks[0].splitlines() if line.strip()]
    assert len(cmds) == 2 and "teleresync demo" in cmds[0]
    ci = (README.parent / ".ci" / "run").read_text()
    assert cmds[1] in ci.splitlines()
