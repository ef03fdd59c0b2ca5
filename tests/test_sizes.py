"""Rooms stay small: every module of src/linkwork under ~600 lines and every function under ~80 lines
of code (its docstring not counted), except generated code (a file whose header says "do not edit")."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "linkwork"
MODULE_LINES = 620          # "~600": a few lines of slack, not a second room
FUNCTION_LINES = 80


def _generated(text: str) -> bool:
    return "do not edit" in text[:800].lower()


def _code_lines(node) -> int:
    n = node.end_lineno - node.lineno + 1
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant) \
            and isinstance(body[0].value.value, str):
        n -= body[0].end_lineno - body[0].lineno + 1
    return n


def sizes(src: Path):
    """(too long modules, too long functions) as readable lines."""
    modules, functions = [], []
    for f in sorted(src.rglob("*.py")):
        text = f.read_text(encoding="utf-8")
        if _generated(text):
            continue
        rel = f.relative_to(src.parent)
        if text.count("\n") > MODULE_LINES:
            modules.append(f"{rel}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _code_lines(node) > FUNCTION_LINES:
                functions.append(f"{rel}:{node.lineno} {node.name}: {_code_lines(node)} lines")
    return modules, functions


def test_the_counter_counts(tmp_path):
    body = "\n".join(f"    x{k} = {k}" for k in range(FUNCTION_LINES + 1))
    (tmp_path / "a.py").write_text(f'def long():\n    """doc\n    more"""\n{body}\n\n\ndef short():\n    pass\n')
    (tmp_path / "b.py").write_text('"""Generated; do not edit."""\n' + f"def gen():\n{body}\n")
    assert sizes(tmp_path) == ([], [f"{tmp_path.name}/a.py:1 long: {FUNCTION_LINES + 2} lines"])


def test_modules_and_functions_are_small():
    modules, functions = sizes(SRC)
    assert not modules and not functions, "\n" + "\n".join(modules + functions)
