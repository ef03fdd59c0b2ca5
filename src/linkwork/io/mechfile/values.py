"""The values of a mechanism file: numbers, expressions, vectors, rotations, names, and ``[parameters]``.

:class:`ValueReader` holds the text, its key lines and the resolved parameters,
and turns each raw TOML value into a checked one, or into a
:class:`~linkwork.io.mechfile.MechanismFileError` that names file, line and key.
Expressions go to :func:`linkwork.io.expressions.evaluate` (a parser over floats;
nothing is passed to ``eval``).

>>> r = ValueReader('[parameters]\\na = 2\\nb = "a*3"\\n', "p.toml")
>>> r.parameters(r.parse()["parameters"])
{'a': 2.0, 'b': 6.0}
>>> r.number(("joint", 1, "xyz"), "b + 1")
Traceback (most recent call last):
...
linkwork.io.mechfile.MechanismFileError: p.toml: joint[1].xyz: unknown name 'b' in expression 'b + 1' (parameters: none; also pi and the functions abs acos asin atan cos exp log sin sqrt tan)
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping

import numpy as np

from ...errors import did_you_mean
from ...so3 import rpy_to_R
from ..expressions import CONSTANTS, FUNCTIONS, ExpressionError, evaluate
from .lines import MechanismFileError, key_lines, path_str

__all__ = ["ValueReader", "tname", "show", "hint", "strip_prefix"]

_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_WORD = re.compile(r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|([A-Za-z_][A-Za-z0-9_]*)")   # names, not numbers


def tname(v) -> str:
    """The kind of a TOML value in words (``"a list"``, ``"text"``, …)."""
    return {bool: "a boolean", int: "an integer", float: "a number", str: "text", list: "a list",
            dict: "a table"}.get(type(v), type(v).__name__)


def show(v) -> str:
    """``repr(v)``, cut to 60 characters."""
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def hint(name, known) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``known``, or ``""`` (:func:`linkwork.errors.did_you_mean`)."""
    return did_you_mean(name, known)


def strip_prefix(msg: str, prefix: str) -> str:
    """``msg`` without ``prefix`` (a builder's ``"joint 'j': "``, which the key path already says)."""
    return msg[len(prefix):] if msg.startswith(prefix) else msg


class ValueReader:
    """The text of one mechanism file, its key lines and its parameters; checked values from raw ones."""

    def __init__(self, text: str, filename: str):
        self.file = filename
        self.text = text
        self.lines = key_lines(text)
        self.params: Mapping = {}

    # ------------------------------------------------------------------ errors
    def line(self, path: tuple):
        """The line of ``path``, or of its nearest enclosing key or table that has one."""
        for k in range(len(path), 0, -1):
            if path[:k] in self.lines:
                return self.lines[path[:k]]
        return None

    def err(self, path: tuple, problem: str) -> MechanismFileError:
        return MechanismFileError(self.file, problem, path_str(path) or None, self.line(tuple(path)))

    def keys(self, path: tuple, table, allowed, required=(), what=None):
        """``table`` is a table with keys from ``allowed`` only (closest one suggested) and all of ``required``."""
        if not isinstance(table, dict):
            raise self.err(path, f"must be a table, got {tname(table)}")
        for k in table:
            if k not in allowed:
                why = did_you_mean(k, allowed) or f"; allowed keys are {', '.join(allowed)}"
                raise MechanismFileError(self.file, f"unknown key {k!r}{why}", path_str(path) or None,
                                         self.line(path + (k,)))
        for k in required:
            if k not in table:
                raise self.err(path, f"missing required key {k!r}" + (f" ({what})" if what else ""))

    def unknown_name(self, path, kind, name, known) -> MechanismFileError:
        return self.err(path, f"{kind} {name!r} does not exist{hint(name, known)}")

    # ------------------------------------------------------------------ values
    def number(self, path, v, allow_inf=False) -> float:
        """A finite float from a number or an expression (±inf too with ``allow_inf``)."""
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            raise self.err(path, f"expected a number or an expression, got {tname(v)} {show(v)}")
        if isinstance(v, str):
            return self.expression(path, v, self.params)
        try:
            x = float(v)
        except OverflowError:
            raise self.err(path, f"the number {v} is too large") from None
        if math.isnan(x) or (math.isinf(x) and not allow_inf):
            raise self.err(path, f"the number {v} is not finite")
        return x

    def names_in(self, path, text: str, names) -> list:
        """The parameter names an expression uses; forbidden and unknown names are errors."""
        words = [w for w in _WORD.findall(text) if w and w not in FUNCTIONS and w not in CONSTANTS]
        for w in words:
            if w.startswith("_"):
                raise self.err(path, f"forbidden name {w!r} in expression {text!r}: expressions use numbers, "
                                     "+ - * / ^ ( ), pi, the functions " + " ".join(sorted(FUNCTIONS))
                                     + " and the names of [parameters]")
            if w not in names:
                known = ", ".join(sorted(names)) or "none"
                raise self.err(path, f"unknown name {w!r} in expression {text!r}{hint(w, names)} "
                                     f"(parameters: {known}; also pi and the functions "
                                     + " ".join(sorted(FUNCTIONS)) + ")")
        return list(dict.fromkeys(words))

    def expression(self, path, text: str, names: Mapping) -> float:
        """Evaluate an expression with the safe grammar of :mod:`linkwork.io.expressions`."""
        self.names_in(path, text, names)
        try:
            return evaluate(text, names)
        except ExpressionError as e:
            raise self.err(path, str(e)) from None

    def vector(self, path, v, n=3) -> np.ndarray:
        if not isinstance(v, list):
            raise self.err(path, f"expected a list of {n} numbers, got {tname(v)} {show(v)}")
        if len(v) != n:
            raise self.err(path, f"expected a list of {n} numbers, got {len(v)}: {show(v)}")
        return np.array([self.number(path, x) for x in v], dtype=float)

    def rotation(self, path, table, key_R, key_rpy) -> np.ndarray | None:
        """R from ``table[key_R]`` (3×3, orthonormal, det +1) or ``table[key_rpy]``; None if neither is given."""
        if key_R in table and key_rpy in table:
            raise self.err(path + (key_R,), f"give either {key_R!r} or {key_rpy!r}, not both")
        if key_rpy in table:
            return np.asarray(rpy_to_R(self.vector(path + (key_rpy,), table[key_rpy])), dtype=float)
        if key_R not in table:
            return None
        p = path + (key_R,)
        v = table[key_R]
        if not isinstance(v, list) or len(v) != 3 or not all(isinstance(r, list) and len(r) == 3 for r in v):
            raise self.err(p, f"expected a 3×3 matrix (a list of 3 rows of 3 numbers), got {show(v)}")
        R = np.array([self.vector(p, r) for r in v])
        dev = float(np.abs(R @ R.T - np.eye(3)).max())
        if dev > 1e-9 or np.linalg.det(R) < 0:
            raise self.err(p, f"rotation matrix is not orthonormal with determinant +1 "
                              f"(|R Rᵀ − I| = {dev:.3g}, det = {np.linalg.det(R):.6g})")
        return R

    def string(self, path, v, what="a string") -> str:
        if not isinstance(v, str) or not v:
            raise self.err(path, f"expected {what} (non-empty text), got {tname(v)} {show(v)}")
        return v

    def strings(self, path, v) -> list:
        """A list of distinct non-empty names."""
        if not isinstance(v, list):
            raise self.err(path, f"expected a list of names, got {tname(v)} {show(v)}")
        out = [self.string(path, x, "a name") for x in v]
        dup = sorted({x for x in out if out.count(x) > 1})
        if dup:
            raise self.err(path, f"names listed more than once: {dup}")
        return out

    def array_of_tables(self, data, key) -> list:
        v = data.get(key, [])
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            raise self.err((key,), f"must be an array of tables: write each one under a [[{key}]] header")
        return v

    # ------------------------------------------------------------------ the file, [parameters]
    def parse(self) -> dict:
        """The TOML document; a syntax error names its line and column."""
        try:
            return tomllib.loads(self.text)
        except RecursionError:
            raise MechanismFileError(self.file, "arrays or tables nested too deeply to read") from None
        except tomllib.TOMLDecodeError as e:
            msg = str(e)
            m = re.search(r"\(at line (\d+), column (\d+)\)$", msg)
            if m:
                problem = msg[:m.start()].rstrip()
                raise MechanismFileError(self.file, f"TOML syntax error at column {m.group(2)}: {problem}",
                                         None, int(m.group(1))) from None
            raise MechanismFileError(self.file, f"TOML syntax error: {msg}") from None

    def parameters(self, raw: dict) -> dict:
        """Resolve ``[parameters]`` in dependency order (iteratively: no depth limit); report cycles."""
        for n in raw:
            if not _IDENT.fullmatch(n):
                raise self.err(("parameters", n), f"parameter name {n!r} is not a plain identifier "
                                                  "(a letter, then letters, digits or _)")
            if n in FUNCTIONS or n in CONSTANTS:
                raise self.err(("parameters", n), f"parameter name {n!r} is reserved (a function or constant "
                                                  "of the expression grammar)")
        deps = {n: self.names_in(("parameters", n), v, raw) if isinstance(v, str) else [] for n, v in raw.items()}
        done: dict = {}
        state: dict = {}                 # 1: on the current path, 2: finished
        for start in raw:
            if start in state:
                continue
            path, its = [start], [iter(deps[start])]
            state[start] = 1
            while path:
                nxt = next(its[-1], None)
                if nxt is None:
                    n = path.pop()
                    its.pop()
                    state[n] = 2
                    v, p = raw[n], ("parameters", n)
                    done[n] = self.expression(p, v, done) if isinstance(v, str) else self.number(p, v)
                elif state.get(nxt) == 1:
                    cycle = " -> ".join(path[path.index(nxt):] + [nxt])
                    raise self.err(("parameters", nxt), f"parameter {nxt!r} is defined in terms of itself: {cycle}")
                elif nxt not in state:
                    state[nxt] = 1
                    path.append(nxt)
                    its.append(iter(deps[nxt]))
        return {n: done[n] for n in raw}
