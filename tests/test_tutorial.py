"""docs/tutorial.md: its Python blocks run in order (their asserts check the lecture's numbers),
and its commands print what the page shows."""

import shlex
from pathlib import Path

from helpers import console_matches, doc_blocks

from linkwork.cli import main

DOC = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"


def _python_blocks(text):
    blocks, lines, i = [], text.split("\n"), 0
    while i < len(lines):
        if lines[i] == "```python":
            j = lines.index("```", i + 1)
            blocks.append("\n".join(lines[i + 1:j]))
            i = j
        i += 1
    return blocks


def test_tutorial_python_blocks_run():
    blocks = _python_blocks(DOC.read_text(encoding="utf-8"))
    assert len(blocks) >= 6
    ns: dict = {}
    for k, code in enumerate(blocks):
        exec(compile(code, f"{DOC.name}:python block {k + 1}", "exec"), ns)   # our own docs, not user input
    assert "sol" in ns and "mot" in ns


def test_tutorial_commands_print_what_the_page_shows(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _, examples = doc_blocks(DOC.read_text(encoding="utf-8"))
    assert {shlex.split(c)[1] for c, _ in examples} >= {"symbolic", "analyze", "mobility", "solve", "demo"}
    for cmd, want in examples:
        rc = main(shlex.split(cmd)[1:])
        cap = capsys.readouterr()
        got = (cap.out + cap.err).rstrip("\n").split("\n")
        assert rc == 0, (cmd, cap.err)
        assert console_matches(want, got), f"{cmd}\n--- the page shows:\n" + "\n".join(want) + "\n--- printed:\n" + \
            "\n".join(got)
    assert (tmp_path / "tutorial-demo.png").stat().st_size > 5000
