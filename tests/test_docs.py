"""Every ```python block of the docs runs, after the README's own install: the blocks of one page in
order, in one namespace, in a scratch folder holding the user files the pages name (a mechanism file
of yours, a URDF robot).  Blocks written as ``>>>`` sessions are run as doctests, so their printed
output is checked too.  A block may be left out only by an HTML comment ``<!-- not run: why -->`` on
the line before it (a block that needs a cluster at some address)."""

import doctest
import os
import shutil
import sys
from pathlib import Path

import pytest

from helpers import erd_robots_dir

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: tutorial.md's blocks are run, and their output checked, by test_tutorial.py
PAGES = sorted(p.name for p in DOCS.glob("*.md")
               if "```python" in p.read_text(encoding="utf-8") and p.name != "tutorial.md")
#: pages whose blocks run 10⁶-point sweeps or start subprocesses: the full suite only
SLOW = {"sweep.md", "json.md", "symbolic.md"}


def python_blocks(text: str) -> list[str]:
    """The ```python blocks of a page, without those marked ``<!-- not run: … -->``."""
    blocks, lines, i = [], text.split("\n"), 0
    while i < len(lines):
        if lines[i].strip() == "```python":
            j = lines.index("```", i + 1)
            if not (i and lines[i - 1].strip().startswith("<!-- not run:")):
                blocks.append("\n".join(lines[i + 1:j]))
            i = j
        i += 1
    return blocks


def test_the_block_reader_finds_blocks_and_honours_the_marker():
    text = "a\n```python\nx = 1\n```\n<!-- not run: cluster -->\n```python\nz = 0\n```\n```python\ny = 2\n```\n"
    assert python_blocks(text) == ["x = 1", "y = 2"]
    assert "architecture.md" in PAGES and "symbolic.md" in PAGES


def _user_files(d: Path) -> None:
    from linkwork.mechanisms.catalogue import shipped_mechanisms

    shutil.copy(shipped_mechanisms()["four_bar"], d / "my_mechanism.toml")
    shutil.copy(ROOT / "tests" / "data" / "two_link_arm.urdf", d / "robot.urdf")
    shutil.copy(erd_robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf", d / "ur5_robot.urdf")


def _run(code: str, ns: dict, where: str) -> None:
    if code.lstrip().startswith(">>>"):
        test = doctest.DocTestParser().get_doctest(code, ns, where, where, 0)
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
        out = []
        runner.run(test, out=out.append, clear_globs=False)
        ns.update(test.globs)                                  # the page's later blocks see its names
        assert runner.failures == 0, "".join(out)
    else:
        exec(compile(code, where, "exec"), ns)                 # our own docs, not user input


@pytest.mark.parametrize("page", [pytest.param(p, marks=pytest.mark.slow) if p in SLOW else p for p in PAGES])
def test_every_python_block_runs(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PATH", str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""))
    _user_files(tmp_path)
    ns: dict = {"__name__": f"docs_{page}"}
    blocks = python_blocks((DOCS / page).read_text(encoding="utf-8"))
    assert blocks
    for k, code in enumerate(blocks):
        _run(code, ns, f"docs/{page} block {k + 1}")
