"""The README's example runs, and its commands are the ones .ci/run and the docs use."""

import shlex
from pathlib import Path

from linkwork.cli import main

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def _blocks(kind):
    out, lines, i = [], README.split("\n"), 0
    while i < len(lines):
        if lines[i] == "```" + kind:
            j = lines.index("```", i + 1)
            out.append(lines[i + 1:j])
            i = j
        i += 1
    return out


def test_readme_python_example_runs_and_gives_the_lecture_numbers():
    (code,) = _blocks("python")
    ns: dict = {}
    exec(compile("\n".join(code), "README.md", "exec"), ns)      # our own README, not user input
    assert abs(float(ns["sol"].q["theta1"]) - 1.2357) < 1e-4
    assert ns["fast"].a_WB_B.shape == ns["kin"].a_WB_B.shape
    import numpy as np

    np.testing.assert_allclose(ns["fast"].a_WB_B, ns["kin"].a_WB_B, atol=1e-12)
    np.testing.assert_allclose(ns["kin2"].a_WB_B, ns["kin"].a_WB_B, atol=1e-12)


def test_readme_commands(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (cmds,) = _blocks("console")
    for line in cmds:
        argv = shlex.split(line)
        assert argv[0] == "linkwork"
        assert main(argv[1:]) == 0, line
    capsys.readouterr()
    assert (tmp_path / "four_bar.png").stat().st_size > 5000


def test_first_two_bash_commands_install_demo_and_tests():
    bash = _blocks("bash")
    assert bash[0] == ['python3 -m venv .venv && .venv/bin/pip install ".[plot]" && .venv/bin/linkwork demo']
    test_cmd = bash[1][0]
    ci = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
    assert test_cmd in ci          # .ci/run runs exactly the README's test command
