"""Mechanism files (TOML): read, validate and write a :class:`~linkwork.loops.Mechanism`.

A mechanism file describes bodies and joints as a graph that may contain loops —
each joint names its parent and child body and its frame's placement on **both**,
which URDF cannot express — plus named points, extra constraints, the actuated
joints and a ``[parameters]`` table.  The format is documented, key by key, in
``docs/file-format.md``.

* :func:`load_mechanism` — a ``.toml`` file, a ``.urdf`` file, or the name of a
  file shipped with the library (``"three_rps"``, ``"puma560"``, …).
* :func:`parse_mechanism` — TOML text.
* :func:`dump_mechanism` / :func:`save_mechanism` — the inverse: plain numbers
  written with ``repr`` precision, so reading the text back gives the same
  mechanism (:func:`mechanisms_equal`), to the last bit.
* :func:`mechanism_from_model` — a tree :class:`~linkwork.model.Model` (a DH arm,
  a URDF robot) as a mechanism with one joint per body.

Safety: the text is read by the standard library's ``tomllib``; parameter
expressions (``"a*sqrt(3)"``) go to :func:`linkwork.io.expressions.evaluate`, a
recursive-descent parser over floats — nothing is passed to ``eval``, ``exec`` or
``sympify``.

Every problem is a :class:`MechanismFileError` (a :class:`~linkwork.errors.ModelError`)
whose message is ``"<file>: line N: <key path>: <problem>"``; ``joint[2]`` is the
second ``[[joint]]`` table of the file (counting from 1).

>>> m = parse_mechanism('''
... [mechanism]
... name = "pendulum"
... [parameters]
... L = 0.5
... [[joint]]
... name = "theta"
... type = "R"
... parent = "ground"
... child = "rod"
... axis = [0, 1, 0]
... [[point]]
... name = "bob"
... body = "rod"
... xyz = [0, 0, "-L"]
... ''')
>>> m.name, m.actuated, m.points["bob"][1].tolist()
('pendulum', ('theta',), [0.0, 0.0, -0.5])
>>> mechanisms_equal(parse_mechanism(dump_mechanism(m)), m)
True
>>> parse_mechanism('[mechanism]\\nname = "x"\\n[[joint]]\\nname = "j"\\ntype = "R"\\nparent = "ground"\\n'
...                 'chlid = "b"\\n')
Traceback (most recent call last):
...
linkwork.io.mechfile.MechanismFileError: <string>: line 7: joint[1]: unknown key 'chlid'; did you mean 'child'?
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import InputError, ModelError
from ..loops import Mechanism, _Joint
from ..model import COMPOSITE_JOINTS, Model
from .expressions import CONSTANTS, FUNCTIONS, ExpressionError, evaluate

__all__ = [
    "MechanismFileError", "load_mechanism", "parse_mechanism", "dump_mechanism", "save_mechanism",
    "mechanism_from_model", "mechanisms_equal", "mechanism_differences", "shipped_mechanisms",
    "shipped_mechanism_texts", "write_shipped_mechanisms", "JOINT_TYPES", "CONSTRAINT_TYPES",
]

#: joint types of a mechanism file, and the aliases accepted for them (case-insensitive)
JOINT_TYPES = ("R", "P", "fixed", "spherical", "universal", "cylindrical")
_TYPE_ALIASES = {"r": "R", "revolute": "R", "continuous": "R", "p": "P", "prismatic": "P"}
#: constraint types of ``[[constraint]]`` tables
CONSTRAINT_TYPES = ("distance",)
_DOF = {"R": 1, "P": 1, "fixed": 0, "cylindrical": 2, "universal": 2, "spherical": 3}

_TOP_KEYS = ("mechanism", "parameters", "body", "joint", "point", "constraint", "point_frame", "home")
_MECH_KEYS = ("name", "actuated", "cut", "output", "output_coords", "virtual")
_JOINT_KEYS = ("name", "type", "parent", "child", "xyz", "rpy", "R", "child_xyz", "child_rpy", "child_R",
               "axis", "axes", "limits")
_POINT_KEYS = ("name", "body", "xyz", "R", "rpy")
_CONSTRAINT_KEYS = {"distance": ("type", "name", "points", "distance", "actuated")}
_FRAME_KEYS = ("name", "points", "x_point", "x_sense")
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_WORD = re.compile(r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|([A-Za-z_][A-Za-z0-9_]*)")   # names, not numbers
_UNIT_TOL = 4 * np.finfo(float).eps     # an axis this close to unit length is kept exactly as written

SHIPPED_DIR = Path(__file__).resolve().parent.parent / "mechanisms" / "files"


class MechanismFileError(ModelError):
    """A mechanism file is malformed; ``file``, ``line`` (or None), ``key`` (or None) and ``problem``
    are also attributes.  ``str(e)`` is ``"<file>: line N: <key path>: <problem>"``."""

    def __init__(self, file: str, problem: str, key: str | None = None, line: int | None = None):
        self.file, self.problem, self.key, self.line = file, problem, key, line
        parts = [file] + ([f"line {line}"] if line else []) + ([key] if key else []) + [problem]
        super().__init__(": ".join(parts))


# ============================================================================ line numbers
def _split_key(text: str, pos: int):
    """Parse a (dotted) TOML key starting at ``pos``; returns (parts, end) or (None, pos)."""
    parts = []
    n = len(text)
    while True:
        while pos < n and text[pos] in " \t":
            pos += 1
        if pos < n and text[pos] in "\"'":
            q = text[pos]
            end = pos + 1
            buf = []
            while end < n and text[end] != q:
                if q == '"' and text[end] == "\\" and end + 1 < n:
                    buf.append(text[end:end + 2])
                    end += 2
                    continue
                buf.append(text[end])
                end += 1
            if end >= n:
                return None, pos
            raw = "".join(buf)
            if q == '"':
                try:
                    raw = tomllib.loads(f"k = \"{raw}\"")["k"]
                except tomllib.TOMLDecodeError:
                    pass
            parts.append(raw)
            pos = end + 1
        else:
            m = _BARE_KEY.match(text, pos)
            if not m:
                return None, pos
            parts.append(m.group())
            pos = m.end()
        while pos < n and text[pos] in " \t":
            pos += 1
        if pos < n and text[pos] == ".":
            pos += 1
            continue
        return parts, pos


def _key_lines(text: str) -> dict:
    """Map key paths to the line (1-based) where they are defined, by scanning the text.

    ``tomllib`` gives no positions, so table headers (``[mechanism]``, the k-th
    ``[[joint]]`` -> ("joint", k)) and ``key =`` lines are located here.  Brackets
    and strings spanning several lines (multi-line arrays, \"\"\"strings\"\"\") are tracked
    so that their continuation lines are not mistaken for keys or headers.
    """
    out: dict = {}
    counts: dict = {}
    table: tuple = ()
    depth = 0
    ml = None               # the open multi-line string delimiter, if any
    for lineno, line in enumerate(text.splitlines(), start=1):
        i = 0
        n = len(line)
        if ml is None and depth == 0:
            s = line.lstrip()
            off = n - len(s)
            if s.startswith("[["):
                parts, end = _split_key(line, off + 2)
                if parts is not None:
                    name = tuple(parts)
                    counts[name] = counts.get(name, 0) + 1
                    table = name + (counts[name],)
                    out.setdefault(table, lineno)
                    out.setdefault(name, lineno)
                continue
            if s.startswith("["):
                parts, end = _split_key(line, off + 1)
                if parts is not None:
                    table = tuple(parts)
                    out.setdefault(table, lineno)
                continue
            parts, end = _split_key(line, off)
            if parts is not None and end < n and line[end] == "=":
                out.setdefault(table + tuple(parts), lineno)
                i = end + 1
            elif not s or s.startswith("#"):
                continue
        # track strings and brackets through the rest of the line
        while i < n:
            if ml is not None:
                j = line.find(ml, i)
                if j < 0:
                    i = n
                    break
                i = j + 3
                ml = None
                continue
            c = line[i]
            if c == "#":
                break
            if line.startswith('"""', i) or line.startswith("'''", i):
                ml = line[i:i + 3]
                i += 3
                continue
            if c in "\"'":
                j = i + 1
                while j < n and line[j] != c:
                    j += 2 if (c == '"' and line[j] == "\\") else 1
                i = j + 1
                continue
            if c in "[{":
                depth += 1
            elif c in "]}":
                depth = max(0, depth - 1)
            i += 1
    return out


def _path_str(path: tuple) -> str:
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            q = p if _BARE_KEY.fullmatch(p) else '"' + p.replace("\\", "\\\\").replace('"', '\\"') + '"'
            out += q if not out else "." + q
    return out


# ============================================================================ reading
class _Reader:
    def __init__(self, text: str, filename: str):
        self.file = filename
        self.text = text
        self.lines = _key_lines(text)
        self.params: Mapping = {}

    # ------------------------------------------------------------------ errors
    def line(self, path: tuple):
        for k in range(len(path), 0, -1):
            if path[:k] in self.lines:
                return self.lines[path[:k]]
        return None

    def err(self, path: tuple, problem: str) -> MechanismFileError:
        return MechanismFileError(self.file, problem, _path_str(path) or None, self.line(tuple(path)))

    def keys(self, path: tuple, table, allowed, required=(), what=None):
        if not isinstance(table, dict):
            raise self.err(path, f"must be a table, got {_tname(table)}")
        for k in table:
            if k not in allowed:
                close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.6)
                hint = f"; did you mean {close[0]!r}?" if close else f"; allowed keys are {', '.join(allowed)}"
                raise MechanismFileError(self.file, f"unknown key {k!r}{hint}", _path_str(path) or None,
                                         self.line(path + (k,)))
        for k in required:
            if k not in table:
                raise self.err(path, f"missing required key {k!r}" + (f" ({what})" if what else ""))

    # ------------------------------------------------------------------ values
    def number(self, path, v, allow_inf=False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            raise self.err(path, f"expected a number or an expression, got {_tname(v)} {_show(v)}")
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
                raise self.err(path, f"unknown name {w!r} in expression {text!r}{_hint(w, names)} "
                                     f"(parameters: {known}; also pi and the functions "
                                     + " ".join(sorted(FUNCTIONS)) + ")")
        return list(dict.fromkeys(words))

    def parameters(self, raw: dict) -> dict:
        """Resolve ``[parameters]`` in dependency order (iteratively: no depth limit); report cycles."""
        for n in raw:
            if not _IDENT.fullmatch(n):
                raise self.err(("parameters", n), f"parameter name {n!r} is not a plain identifier "
                                                  "(a letter, then letters, digits or _)")
            if n in FUNCTIONS or n in CONSTANTS:
                raise self.err(("parameters", n), f"parameter name {n!r} is reserved (a function or constant "
                                                  "of the expression grammar)")
        deps = {}
        for n, v in raw.items():
            deps[n] = self.names_in(("parameters", n), v, raw) if isinstance(v, str) else []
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
                    v = raw[n]
                    p = ("parameters", n)
                    done[n] = self.expression(p, v, done) if isinstance(v, str) else self.number(p, v)
                elif state.get(nxt) == 1:
                    cycle = " -> ".join(path[path.index(nxt):] + [nxt])
                    raise self.err(("parameters", nxt), f"parameter {nxt!r} is defined in terms of itself: {cycle}")
                elif nxt not in state:
                    state[nxt] = 1
                    path.append(nxt)
                    its.append(iter(deps[nxt]))
        return {n: done[n] for n in raw}

    def expression(self, path, text: str, names: Mapping) -> float:
        """Evaluate an expression with the safe grammar of :mod:`linkwork.io.expressions`."""
        self.names_in(path, text, names)
        try:
            return evaluate(text, names)
        except ExpressionError as e:
            raise self.err(path, str(e)) from None
        except RecursionError:
            raise self.err(path, f"expression {_show(text)} nests its parentheses too deeply") from None

    def vector(self, path, v, n=3) -> np.ndarray:
        if not isinstance(v, list):
            raise self.err(path, f"expected a list of {n} numbers, got {_tname(v)} {_show(v)}")
        if len(v) != n:
            raise self.err(path, f"expected a list of {n} numbers, got {len(v)}: {_show(v)}")
        return np.array([self.number(path, x) for x in v], dtype=float)

    def rotation(self, path, table, key_R, key_rpy) -> np.ndarray | None:
        if key_R in table and key_rpy in table:
            raise self.err(path + (key_R,), f"give either {key_R!r} or {key_rpy!r}, not both")
        if key_rpy in table:
            from ..so3 import rpy_to_R

            return np.asarray(rpy_to_R(self.vector(path + (key_rpy,), table[key_rpy])), dtype=float)
        if key_R not in table:
            return None
        p = path + (key_R,)
        v = table[key_R]
        if not isinstance(v, list) or len(v) != 3 or not all(isinstance(r, list) and len(r) == 3 for r in v):
            raise self.err(p, f"expected a 3×3 matrix (a list of 3 rows of 3 numbers), got {_show(v)}")
        R = np.array([self.vector(p, r) for r in v])
        dev = float(np.abs(R @ R.T - np.eye(3)).max())
        if dev > 1e-9 or np.linalg.det(R) < 0:
            raise self.err(p, f"rotation matrix is not orthonormal with determinant +1 "
                              f"(|R Rᵀ − I| = {dev:.3g}, det = {np.linalg.det(R):.6g})")
        return R

    def string(self, path, v, what="a string") -> str:
        if not isinstance(v, str) or not v:
            raise self.err(path, f"expected {what} (non-empty text), got {_tname(v)} {_show(v)}")
        return v

    def strings(self, path, v) -> list:
        if not isinstance(v, list):
            raise self.err(path, f"expected a list of names, got {_tname(v)} {_show(v)}")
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

    def unknown_name(self, path, kind, name, known) -> MechanismFileError:
        close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        return self.err(path, f"{kind} {name!r} does not exist{hint}")

    # ------------------------------------------------------------------ the file
    def parse(self) -> dict:
        try:
            return tomllib.loads(self.text)
        except tomllib.TOMLDecodeError as e:
            msg = str(e)
            m = re.search(r"\(at line (\d+), column (\d+)\)$", msg)
            if m:
                problem = msg[:m.start()].rstrip()
                raise MechanismFileError(self.file, f"TOML syntax error at column {m.group(2)}: {problem}",
                                         None, int(m.group(1))) from None
            raise MechanismFileError(self.file, f"TOML syntax error: {msg}") from None

    def read(self) -> Mechanism:
        data = self.parse()
        self.keys((), data, _TOP_KEYS, ("mechanism", "joint"))
        # ---- parameters first: everything else may use them
        raw = data.get("parameters", {})
        if not isinstance(raw, dict):
            raise self.err(("parameters",), f"must be a table, got {_tname(raw)}")
        self.params = self.parameters(raw)

        mt = data["mechanism"]
        self.keys(("mechanism",), mt, _MECH_KEYS, ("name",))
        name = self.string(("mechanism", "name"), mt["name"])

        # ---- bodies (optional declaration)
        bodies_decl = None
        if "body" in data:
            bodies_decl = {}
            for k, bt in enumerate(self.array_of_tables(data, "body"), start=1):
                path = ("body", k)
                self.keys(path, bt, ("name",), ("name",))
                bn = self.string(path + ("name",), bt["name"], "a body name")
                if bn == "ground":
                    raise self.err(path + ("name",), "'ground' is implicit; do not declare it")
                if bn in bodies_decl:
                    raise self.err(path + ("name",), f"body {bn!r} is declared twice "
                                                     f"(first as body[{bodies_decl[bn]}])")
                bodies_decl[bn] = k

        # ---- joints
        joints = self.array_of_tables(data, "joint")
        if not joints:
            raise self.err(("joint",), "a mechanism needs at least one [[joint]]")
        specs = []
        seen: dict = {}
        coords: dict = {}
        for k, jt in enumerate(joints, start=1):
            path = ("joint", k)
            self.keys(path, jt, _JOINT_KEYS, ("name", "type", "parent", "child"))
            jn = self.string(path + ("name",), jt["name"], "a joint name")
            if jn in seen:
                raise self.err(path + ("name",), f"duplicate joint name {jn!r} (first defined in joint[{seen[jn]}])")
            seen[jn] = k
            tp = jt["type"]
            if not isinstance(tp, str):
                raise self.err(path + ("type",), f"expected a joint type (text), got {_tname(tp)} {_show(tp)}")
            typ = tp if tp in JOINT_TYPES else _TYPE_ALIASES.get(tp.lower(), tp.lower())
            if typ not in JOINT_TYPES:
                close = difflib.get_close_matches(tp, list(JOINT_TYPES) + list(_TYPE_ALIASES), n=1, cutoff=0.6)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise self.err(path + ("type",), f"unknown joint type {tp!r}{hint} (known: {', '.join(JOINT_TYPES)}, "
                                                 "and revolute, continuous, prismatic)")
            parent = self.string(path + ("parent",), jt["parent"], "a body name")
            child = self.string(path + ("child",), jt["child"], "a body name")
            if child == "ground":
                raise self.err(path + ("child",), "the ground cannot be a joint's child; swap parent and child")
            if parent == child:
                raise self.err(path + ("child",), f"parent and child are the same body {parent!r}")
            kw = {}
            for key in ("xyz", "child_xyz"):
                if key in jt:
                    kw[key] = self.vector(path + (key,), jt[key])
            for kR, kr in (("R", "rpy"), ("child_R", "child_rpy")):
                R = self.rotation(path, jt, kR, kr)
                if R is not None:
                    kw[kR] = R
            given_axes = None
            if typ in ("spherical", "universal"):
                if "axis" in jt:
                    raise self.err(path + ("axis",), f"a {typ} joint takes 'axes' (a list of {_DOF[typ]} "
                                                     "directions), not 'axis'")
                if "axes" in jt:
                    v = jt["axes"]
                    if not isinstance(v, list) or len(v) != _DOF[typ]:
                        raise self.err(path + ("axes",), f"a {typ} joint takes {_DOF[typ]} axes, got {_show(v)}")
                    given_axes = [self.vector(path + ("axes",), a) for a in v]
                    kw["axes"] = given_axes
            else:
                if "axes" in jt:
                    raise self.err(path + ("axes",), f"'axes' is for spherical and universal joints; a {typ} "
                                                     "joint takes 'axis'")
                if "axis" in jt:
                    given_axes = [self.vector(path + ("axis",), jt["axis"])]
                    kw["axis"] = given_axes[0]
            if given_axes is not None:
                for a in given_axes:
                    if float(np.linalg.norm(a)) < 1e-12:
                        raise self.err(path + ("axes" if "axes" in jt else "axis",),
                                       f"joint axis {a.tolist()} is zero; give a non-zero direction")
            if "limits" in jt:
                if typ not in ("R", "P"):
                    raise self.err(path + ("limits",), f"limits apply to R and P joints only, not to a {typ} joint")
                v = jt["limits"]
                if not isinstance(v, list) or len(v) != 2:
                    raise self.err(path + ("limits",), f"expected [lower, upper], got {_show(v)}")
                lo, hi = (self.number(path + ("limits",), x, allow_inf=True) for x in v)
                if not lo <= hi:
                    raise self.err(path + ("limits",), f"lower limit {lo!r} is above upper limit {hi!r}")
                kw["limits"] = (lo, hi)
            cn = (jn,) if typ in ("R", "P") else tuple(f"{jn}_{i + 1}" for i in range(_DOF[typ])) \
                if typ in COMPOSITE_JOINTS else ()
            for c in cn:
                if c in coords:
                    raise self.err(path + ("name",), f"coordinate name {c!r} is also used by joint[{coords[c]}] "
                                                     "(composite joints name theirs <joint>_1, <joint>_2, …)")
                coords[c] = k
            specs.append((k, jn, typ, parent, child, kw, given_axes))

        children = {s[4] for s in specs}
        known_bodies = ["ground"] + list(dict.fromkeys(b for s in specs for b in (s[3], s[4])))
        if bodies_decl is not None:
            for k, jn, typ, parent, child, kw, _ in specs:
                for key, b in (("parent", parent), ("child", child)):
                    if b != "ground" and b not in bodies_decl:
                        raise self.err(("joint", k, key), f"body {b!r} is not declared in a [[body]] table"
                                       + _hint(b, bodies_decl))
            used = set(known_bodies)
            for bn, k in bodies_decl.items():
                if bn not in used:
                    raise self.err(("body", k, "name"), f"body {bn!r} is declared but no joint uses it")
        for k, jn, typ, parent, child, kw, _ in specs:
            if parent != "ground" and parent not in children:
                raise self.err(("joint", k, "parent"), f"parent body {parent!r} does not exist: it is not the "
                               "ground and no joint has it as its child" + _hint(parent, [b for b in known_bodies
                                                                                          if b in children or b == "ground"]))
        bodies = ["ground"] + sorted(children, key=known_bodies.index)

        jnames = [s[1] for s in specs]
        types = {s[1]: s[2] for s in specs}
        cut = self.strings(("mechanism", "cut"), mt["cut"]) if "cut" in mt else []
        for c in cut:
            if c not in types:
                raise self.unknown_name(("mechanism", "cut"), "cut joint", c, jnames)

        # ---- the Mechanism
        m = Mechanism(name, cut=cut)
        for k, jn, typ, parent, child, kw, given_axes in specs:
            try:
                m.add_joint(jn, typ, parent, child, **kw)
            except ModelError as e:
                raise self.err(("joint", k), _strip(str(e), f"joint {jn!r}: ")) from None
            if given_axes is not None:     # keep an axis that is already unit length exactly as written
                j = m.joints[-1]
                keep = tuple(np.array(a) if abs(float(np.linalg.norm(a)) - 1.0) <= _UNIT_TOL else b
                             for a, b in zip(given_axes * (2 if typ == "cylindrical" else 1), j.axes))
                if any(a is not b for a, b in zip(keep, j.axes)):
                    m.joints[-1] = dataclasses.replace(j, axes=keep)

        # ---- points
        for k, pt in enumerate(self.array_of_tables(data, "point"), start=1):
            path = ("point", k)
            self.keys(path, pt, _POINT_KEYS, ("name", "body"))
            pn = self.string(path + ("name",), pt["name"], "a point name")
            body = self.string(path + ("body",), pt["body"], "a body name")
            if body not in bodies:
                raise self.err(path + ("body",), f"body {body!r} does not exist" + _hint(body, bodies))
            if pn in m.points:
                raise self.err(path + ("name",), f"duplicate point name {pn!r}")
            if pn in m.bodies:
                raise self.err(path + ("name",), f"point name {pn!r} is also a body's name")
            xyz = self.vector(path + ("xyz",), pt["xyz"]) if "xyz" in pt else np.zeros(3)
            R = self.rotation(path, pt, "R", "rpy")
            try:
                m.add_point(pn, body, xyz, R=R)
            except ModelError as e:
                raise self.err(path, _strip(str(e), f"point {pn!r}: ")) from None

        # ---- constraints
        for k, ct in enumerate(self.array_of_tables(data, "constraint"), start=1):
            path = ("constraint", k)
            if not isinstance(ct, dict) or "type" not in ct:
                self.keys(path, ct, ("type",), ("type",))
            tp = ct["type"]
            if not isinstance(tp, str) or tp not in CONSTRAINT_TYPES:
                raise self.err(path + ("type",), f"unknown constraint type {_show(tp)}"
                               + (_hint(tp, CONSTRAINT_TYPES) if isinstance(tp, str) else "")
                               + f" (known: {', '.join(CONSTRAINT_TYPES)})")
            driven = ct.get("actuated", False)
            if not isinstance(driven, bool):
                raise self.err(path + ("actuated",), f"expected true or false, got {_show(driven)}")
            self.keys(path, ct, _CONSTRAINT_KEYS[tp], ("points", "name") if driven else ("points", "distance"),
                      f"a driven {tp} constraint" if driven else f"a {tp} constraint")
            pts = self.strings(path + ("points",), ct["points"])
            if len(pts) != 2:
                raise self.err(path + ("points",), f"a distance constraint joins 2 points, got {len(pts)}")
            for p in pts:
                if p not in m.points:
                    raise self.err(path + ("points",), f"point {p!r} does not exist" + _hint(p, m.points))
            dist = self.number(path + ("distance",), ct["distance"]) if "distance" in ct else None
            if dist is not None and dist < 0:
                raise self.err(path + ("distance",), f"a distance must not be negative, got {dist!r}")
            label = self.string(path + ("name",), ct["name"], "a name") if "name" in ct else None
            if driven and (label in types or label in coords):
                raise self.err(path + ("name",), f"{label!r} is already a joint or coordinate name")
            try:
                m.add_distance(pts[0], pts[1], dist, name=label, actuated=driven)
            except ModelError as e:
                raise self.err(path, str(e)) from None

        # ---- point frames
        for k, ft in enumerate(self.array_of_tables(data, "point_frame"), start=1):
            path = ("point_frame", k)
            self.keys(path, ft, _FRAME_KEYS, ("name", "points"))
            fn = self.string(path + ("name",), ft["name"], "a frame name")
            if fn in m.point_frames or fn in m.points or fn in m.bodies:
                raise self.err(path + ("name",), f"name {fn!r} is already used by a point frame, point or body")
            pts = self.strings(path + ("points",), ft["points"])
            if len(pts) < 3:
                raise self.err(path + ("points",), f"a point frame needs at least 3 points, got {len(pts)}")
            for p in pts:
                if p not in m.points:
                    raise self.err(path + ("points",), f"point {p!r} does not exist" + _hint(p, m.points))
            xi = ft.get("x_point", 0)
            if isinstance(xi, bool) or not isinstance(xi, int) or not -len(pts) <= xi < len(pts):
                raise self.err(path + ("x_point",), f"expected an index into points (0 … {len(pts) - 1}, or "
                                                    f"negative from the end), got {_show(xi)}")
            sense = ft.get("x_sense", "outward")
            if sense not in ("outward", "inward"):
                raise self.err(path + ("x_sense",), f"expected 'outward' or 'inward', got {_show(sense)}")
            m.add_point_frame(fn, pts, xi, sense)

        # ---- actuated, output
        tree_like = len(specs) == len(bodies) - 1 and not m.distances
        if "actuated" in mt:
            act = self.strings(("mechanism", "actuated"), mt["actuated"])
            for a in act:
                if a in m.driven_distances:
                    continue
                if a not in types:
                    raise self.unknown_name(("mechanism", "actuated"), "actuated joint", a, jnames)
                if types[a] not in ("R", "P"):
                    raise self.err(("mechanism", "actuated"), f"joint {a!r} is a {types[a]} joint; only R and P "
                                                              "joints can be actuated")
                if a in cut:
                    raise self.err(("mechanism", "actuated"), f"joint {a!r} is both actuated and cut; actuated "
                                                              "joints stay in the spanning tree")
        else:
            act = [s[1] for s in specs if s[2] in ("R", "P")] if tree_like else []
            act += [d for d in m.driven_distances if d not in act]
        m.actuated = act
        if "output" in mt:
            m.output = self.string(("mechanism", "output"), mt["output"])
        if "output_coords" in mt:
            oc = self.strings(("mechanism", "output_coords"), mt["output_coords"])
            for c in oc:
                if c not in coords:
                    raise self.unknown_name(("mechanism", "output_coords"), "coordinate", c, coords)
            m.output_coords = tuple(oc)
        if "virtual" in mt:
            virt = self.strings(("mechanism", "virtual"), mt["virtual"])
            for v in virt:
                if v not in types:
                    raise self.unknown_name(("mechanism", "virtual"), "joint", v, jnames)
            m.virtual_joints = set(virt)

        # ---- home
        home = data.get("home", {})
        if not isinstance(home, dict):
            raise self.err(("home",), f"must be a table, got {_tname(home)}")
        hv = {}
        for key, v in home.items():
            path = ("home", key)
            if key in types:
                dof = _DOF[types[key]]
                if dof == 0:
                    raise self.err(path, f"joint {key!r} is fixed: it has no coordinate")
                if dof == 1:
                    hv[key] = self.number(path, v)
                else:
                    hv[key] = self.vector(path, v, dof)
            elif key in coords or key in m.driven_distances:
                hv[key] = self.number(path, v)
            else:
                raise self.unknown_name(path, "joint", key, jnames + list(coords) + list(m.driven_distances))
        m.home = hv

        self.check_tree(m, specs, cut, act)
        return m

    def check_tree(self, m: Mechanism, specs, cut, act):
        """A spanning tree must exist: every body reachable without the cut joints, and no loop of actuated joints."""
        def reach(excluded):
            seen = {"ground"}
            grow = True
            while grow:
                grow = False
                for s in specs:
                    if s[1] not in excluded and s[3] in seen and s[4] not in seen:
                        seen.add(s[4])
                        grow = True
            return [b for b in m.bodies if b not in seen]

        lost = reach(set(cut))
        if lost:
            if cut and not reach(set()):
                raise self.err(("mechanism", "cut"), f"no spanning tree: with the joints {cut} cut, bodies {lost} "
                               "cannot be reached from the ground; cut fewer joints (one per loop)")
            k = next(s[0] for s in specs if s[4] in lost)
            raise self.err(("joint", k), f"no spanning tree: bodies {lost} cannot be reached from the ground "
                           "along joints parent -> child; connect them to the ground, or swap a joint's parent and child")
        # actuated joints must all be in the tree: a loop made only of actuated joints leaves none to cut
        root = {b: b for b in m.bodies}

        def find(b):
            while root[b] != b:
                root[b] = root[root[b]]
                b = root[b]
            return b

        loop = []
        for s in specs:
            if s[1] in act:
                loop.append(s[1])
                a, b = find(s[3]), find(s[4])
                if a == b:
                    raise self.err(("mechanism", "actuated"), f"no cut possible: a loop closes through actuated "
                                   f"joints only (joint {s[1]!r} closes it); every loop needs a passive joint to cut")
                root[a] = b
        try:
            m.compile()
        except (ModelError, InputError) as e:
            raise self.err(("mechanism",), str(e)) from None


def _tname(v) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "text", list: "a list",
            dict: "a table"}.get(type(v), type(v).__name__)


def _show(v) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _hint(name, known) -> str:
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _strip(msg: str, prefix: str) -> str:
    return msg[len(prefix):] if msg.startswith(prefix) else msg


def parse_mechanism(text: str, filename: str = "<string>") -> Mechanism:
    """A :class:`~linkwork.loops.Mechanism` from mechanism-file text (TOML); ``filename`` names it in errors."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as e:
            raise MechanismFileError(filename, f"not UTF-8 text ({e.reason} at byte {e.start})") from None
    if not isinstance(text, str):
        raise MechanismFileError(filename, f"mechanism text must be str, got {type(text).__name__}")
    return _Reader(text, filename).read()


def shipped_mechanisms() -> dict:
    """Name -> path of every mechanism file shipped with the library (``linkwork/mechanisms/files``)."""
    return {p.stem: p for p in sorted(SHIPPED_DIR.glob("*.toml")) if not p.stem.startswith("_")}


def load_mechanism(source) -> Mechanism:
    """Read a mechanism: a ``.toml`` mechanism file, a ``.urdf`` robot (one joint per link, see
    :func:`mechanism_from_model`), or the bare name of a shipped file (``"three_rps"``; see
    :func:`shipped_mechanisms`).  Errors are :class:`MechanismFileError` naming file, line and key."""
    if not isinstance(source, (str, os.PathLike)):
        raise MechanismFileError(repr(source), f"expected a file path or a shipped mechanism's name, "
                                               f"got {type(source).__name__}")
    text = os.fspath(source)
    path = Path(text)
    if not path.exists() and path.parent == Path(".") and path.suffix in ("", ".toml"):
        shipped = shipped_mechanisms()
        if path.stem in shipped:
            path = shipped[path.stem]
            text = str(path)
        else:
            names = sorted(shipped)
            raise MechanismFileError(text, "no such file, and no shipped mechanism of that name"
                                     + _hint(path.stem, names) + f" (shipped: {', '.join(names)})")
    if path.is_dir():
        raise MechanismFileError(text, "is a directory, not a mechanism file")
    if path.suffix.lower() == ".urdf":
        from .urdf import load_urdf

        return mechanism_from_model(load_urdf(path), name=path.stem)
    if path.suffix.lower() not in ("", ".toml"):
        raise MechanismFileError(text, f"unknown file type {path.suffix!r}: give a .toml mechanism file or a .urdf")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise MechanismFileError(text, f"cannot read: {e.strerror or e}") from None
    return parse_mechanism(data, filename=text)


# ============================================================================ from a tree Model
def mechanism_from_model(model: Model, name: str = "mechanism") -> Mechanism:
    """A tree :class:`~linkwork.model.Model` (DH arm, URDF robot) as a :class:`Mechanism`.

    One joint per body i ≥ 1, from ``parent[i]`` to body i: an R/P joint is named
    after its coordinate (``model.q_names``) and keeps its ``q_limits`` (unless both
    infinite), a fixed joint is named ``<body>_fixed``.  The parent placement is
    T_PJ; a post placement T_MB becomes the child-side placement T_CJ = T_MB⁻¹
    (R_CJ = R_MBᵀ, p_CJ = −R_MBᵀ p_MB).  Composite joints are already expanded in
    a model, so their intermediate bodies (``name__1`` …) appear.  Named frames
    become points that keep their placement: p_BF as the point's ``xyz`` and R_BF as its
    orientation (:meth:`Mechanism.add_point`; the compiled tree names the same frames).
    Every R/P joint is actuated.
    """
    if not isinstance(model, Model):
        raise ModelError(f"mechanism_from_model expects a Model, got {type(model).__name__}")
    m = Mechanism(name)
    used = set(model.q_names)
    for i in range(1, model.n_bodies):
        t = model.joint_type[i]
        kw = dict(xyz=model.p_PJ[i], R=model.R_PJ[i])
        if model.has_post[i]:
            RC = np.swapaxes(model.R_MB[i], -1, -2)
            kw.update(child_R=RC, child_xyz=-(RC @ model.p_MB[i]))
        if t == "fixed":
            jn = f"{model.names[i]}_fixed"
            while jn in used:
                jn += "_"
            used.add(jn)
        else:
            q = model.q_index[i]
            jn = model.q_names[q]
            kw["axis"] = model.axis[i]
            lo, hi = (float(x) for x in model.q_limits[q])
            if not (math.isinf(lo) and math.isinf(hi) and lo < 0 < hi):
                kw["limits"] = (lo, hi)
        m.add_joint(jn, t, model.names[model.parent[i]], model.names[i], **kw)
        # the model's axes are unit already; keep them bit for bit
        m.joints[-1] = dataclasses.replace(m.joints[-1], axes=(np.array(model.axis[i]),))
    for fname, f in model.frames.items():
        m.add_point(fname, model.names[f.body], f.p_BF, R=f.R_BF)
    m.actuated = [j.name for j in m.joints if j.type in ("R", "P")]
    return m


# ============================================================================ writing
def _num(x, where: str, allow_inf=False) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: cannot write {x!r} as a number (symbolic values are not written; "
                         "substitute numbers first)") from None
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ModelError(f"{where}: cannot write the non-finite number {v!r}")
    return repr(v)


def _str(s: str) -> str:
    out = ['"']
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _key(k: str) -> str:
    return k if _BARE_KEY.fullmatch(k) else _str(k)


def _vec(v, where) -> str:
    return "[" + ", ".join(_num(x, where) for x in np.asarray(v, dtype=object).reshape(-1)) + "]"


def _mat(R, where, indent) -> str:
    rows = [_vec(r, where) for r in np.asarray(R, dtype=object)]
    pad = " " * indent
    return "[" + (",\n" + pad + " ").join(rows) + "]"


def _names(xs) -> str:
    return "[" + ", ".join(_str(x) for x in xs) + "]"


def _is_eye(R) -> bool:
    try:
        return bool(np.array_equal(np.asarray(R, dtype=float), np.eye(3)))
    except (TypeError, ValueError):
        return False


def _is_zero(p) -> bool:
    try:
        return not np.any(np.asarray(p, dtype=float))
    except (TypeError, ValueError):
        return False


def _default_axes(j: _Joint) -> tuple:
    if j.type in ("spherical", "universal"):
        return tuple(np.array(a, float) for _, a in COMPOSITE_JOINTS[j.type])
    return (np.array([0.0, 0.0, 1.0]),) * (2 if j.type == "cylindrical" else 1)


def dump_mechanism(mechanism: Mechanism, header: str | None = None) -> str:
    """The mechanism as mechanism-file text (TOML) with plain numbers (``repr`` precision).

    ``header`` (optional) is written first as ``#`` comment lines.  Defaults are
    left out (zero ``xyz``, identity ``R``, the default axes); rotations are written
    as matrices ``R`` (never ``rpy``), so that reading the text back gives the same
    mechanism bit for bit.  ``actuated`` is always written.  Symbolic (SymPy) and
    non-finite values raise :class:`~linkwork.errors.ModelError`.  Attributes outside
    the format (``home_pose`` of some ready mechanisms) are not written.
    """
    if not isinstance(mechanism, Mechanism):
        raise ModelError(f"dump_mechanism expects a Mechanism, got {type(mechanism).__name__}")
    m = mechanism
    out = []
    if header:
        out += [("# " + ln).rstrip() for ln in header.splitlines()] + [""]
    out += ["[mechanism]", f"name = {_str(m.name)}", f"actuated = {_names(m.actuated)}"]
    if m.cut:
        out.append(f"cut = {_names(m.cut)}")
    if m.output is not None:
        out.append(f"output = {_str(m.output)}")
    if m.output_coords is not None:
        out.append(f"output_coords = {_names(m.output_coords)}")
    if getattr(m, "virtual_joints", None):
        out.append(f"virtual = {_names(sorted(m.virtual_joints))}")
    for j in m.joints:
        w = f"joint {j.name!r}"
        out += ["", "[[joint]]", f"name = {_str(j.name)}", f"type = {_str(j.type)}",
                f"parent = {_str(j.parent)}", f"child = {_str(j.child)}"]
        if not _is_zero(j.p_PJ):
            out.append(f"xyz = {_vec(j.p_PJ, w)}")
        if not _is_eye(j.R_PJ):
            out.append(f"R = {_mat(j.R_PJ, w, 4)}")
        if not _is_zero(j.p_CJ):
            out.append(f"child_xyz = {_vec(j.p_CJ, w)}")
        if not _is_eye(j.R_CJ):
            out.append(f"child_R = {_mat(j.R_CJ, w, 10)}")
        dflt = _default_axes(j)
        same = all(np.array_equal(np.asarray(a, dtype=object).astype(float), d) if not _symbolic(a) else False
                   for a, d in zip(j.axes, dflt))
        if not same:
            if j.type in ("spherical", "universal"):
                out.append("axes = [" + ", ".join(_vec(a, w) for a in j.axes) + "]")
            else:
                out.append(f"axis = {_vec(j.axes[0], w)}")
        if j.limits is not None:
            out.append(f"limits = [{_num(j.limits[0], w, True)}, {_num(j.limits[1], w, True)}]")
    point_R = getattr(m, "point_R", {})
    for pn, (body, xyz) in m.points.items():
        out += ["", "[[point]]", f"name = {_str(pn)}", f"body = {_str(body)}", f"xyz = {_vec(xyz, f'point {pn!r}')}"]
        if pn in point_R and not _is_eye(point_R[pn]):
            out.append(f"R = {_mat(point_R[pn], f'point {pn!r}', 4)}")
    for pa, pb, dist, label in m.distances:
        out += ["", "[[constraint]]", 'type = "distance"']
        if label != f"|{pa}-{pb}|":
            out.append(f"name = {_str(label)}")
        out += [f"points = {_names([pa, pb])}", f"distance = {_num(dist, f'distance {label!r}')}"]
    for name, (pa, pb) in m.driven_distances.items():
        out += ["", "[[constraint]]", 'type = "distance"', f"name = {_str(name)}", f"points = {_names([pa, pb])}",
                "actuated = true"]
    for fn, (pts, xi, sense) in m.point_frames.items():
        out += ["", "[[point_frame]]", f"name = {_str(fn)}", f"points = {_names(pts)}", f"x_point = {int(xi)}",
                f"x_sense = {_str(sense)}"]
    if m.home:
        out += ["", "[home]"]
        for k, v in m.home.items():
            a = np.asarray(v, dtype=object)
            val = _num(v, f"home {k!r}") if a.ndim == 0 else _vec(a, f"home {k!r}")
            out.append(f"{_key(k)} = {val}")
    return "\n".join(out) + "\n"


def _symbolic(a) -> bool:
    try:
        np.asarray(a, dtype=float)
        return False
    except (TypeError, ValueError):
        return True


def save_mechanism(mechanism: Mechanism, path, header: str | None = None) -> Path:
    """Write :func:`dump_mechanism`'s text to ``path`` (UTF-8); returns the path."""
    text = dump_mechanism(mechanism, header)
    p = Path(path)
    p.write_text(text, encoding="utf-8")
    return p


# ============================================================================ equality
def _eq(a, b, tol: float) -> bool:
    try:
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
    except (TypeError, ValueError):
        return bool(np.all(np.asarray(a, dtype=object) == np.asarray(b, dtype=object)))
    if a.shape != b.shape:
        return False
    if tol == 0.0:
        return bool(np.array_equal(a, b))
    return bool(np.allclose(a, b, rtol=0.0, atol=tol))


def mechanism_differences(a: Mechanism, b: Mechanism, tol: float = 0.0) -> list:
    """What differs between two mechanisms (empty if equal): name, joints (type, parent, child,
    both placements, axes, limits — numbers to within ``tol``, exactly by default), points (body,
    position, orientation), distances, point frames, actuated, cut, output, output_coords and home."""
    d = []
    for attr in ("name", "bodies", "actuated", "cut", "output", "output_coords"):
        va, vb = getattr(a, attr), getattr(b, attr)
        if (tuple(va) if isinstance(va, (list, tuple)) else va) != (tuple(vb) if isinstance(vb, (list, tuple)) else vb):
            d.append(f"{attr}: {va!r} != {vb!r}")
    ja, jb = [j.name for j in a.joints], [j.name for j in b.joints]
    if ja != jb:
        d.append(f"joints: {ja} != {jb}")
    else:
        for x, y in zip(a.joints, b.joints):
            for f in ("type", "parent", "child"):
                if getattr(x, f) != getattr(y, f):
                    d.append(f"joint {x.name!r} {f}: {getattr(x, f)!r} != {getattr(y, f)!r}")
            for f in ("R_PJ", "p_PJ", "R_CJ", "p_CJ"):
                if not _eq(getattr(x, f), getattr(y, f), tol):
                    d.append(f"joint {x.name!r} {f}: {np.asarray(getattr(x, f)).tolist()} != "
                             f"{np.asarray(getattr(y, f)).tolist()}")
            if len(x.axes) != len(y.axes) or not all(_eq(p, q, tol) for p, q in zip(x.axes, y.axes)):
                d.append(f"joint {x.name!r} axes: {[np.asarray(v).tolist() for v in x.axes]} != "
                         f"{[np.asarray(v).tolist() for v in y.axes]}")
            if (x.limits is None) != (y.limits is None) or (x.limits is not None and not _eq(x.limits, y.limits, tol)):
                d.append(f"joint {x.name!r} limits: {x.limits} != {y.limits}")
    if list(a.points) != list(b.points):
        d.append(f"points: {list(a.points)} != {list(b.points)}")
    else:
        for n in a.points:
            (ba, pa), (bb, pb) = a.points[n], b.points[n]
            if ba != bb or not _eq(pa, pb, tol):
                d.append(f"point {n!r}: {ba} {np.asarray(pa).tolist()} != {bb} {np.asarray(pb).tolist()}")
            Ra, Rb = a.point_rotation(n), b.point_rotation(n)
            if not _eq(Ra, Rb, tol):
                d.append(f"point {n!r} R: {np.asarray(Ra).tolist()} != {np.asarray(Rb).tolist()}")
    if len(a.distances) != len(b.distances):
        d.append(f"distances: {len(a.distances)} != {len(b.distances)} constraints")
    else:
        for x, y in zip(a.distances, b.distances):
            if x[0] != y[0] or x[1] != y[1] or x[3] != y[3] or not _eq(x[2], y[2], tol):
                d.append(f"distance: {x} != {y}")
    if set(getattr(a, "virtual_joints", ())) != set(getattr(b, "virtual_joints", ())):
        d.append(f"virtual joints: {sorted(a.virtual_joints)} != {sorted(b.virtual_joints)}")
    if dict(a.driven_distances) != dict(b.driven_distances):
        d.append(f"driven distances: {a.driven_distances} != {b.driven_distances}")
    if {k: (tuple(v[0]), int(v[1]), v[2]) for k, v in a.point_frames.items()} != \
            {k: (tuple(v[0]), int(v[1]), v[2]) for k, v in b.point_frames.items()}:
        d.append(f"point_frames: {a.point_frames} != {b.point_frames}")
    if set(a.home) != set(b.home):
        d.append(f"home keys: {sorted(a.home)} != {sorted(b.home)}")
    else:
        for k in a.home:
            if not _eq(a.home[k], b.home[k], tol):
                d.append(f"home {k!r}: {a.home[k]!r} != {b.home[k]!r}")
    return d


def mechanisms_equal(a: Mechanism, b: Mechanism, tol: float = 0.0) -> bool:
    """True if :func:`mechanism_differences` finds nothing (exact float equality by default)."""
    return not mechanism_differences(a, b, tol)


# ============================================================================ shipped files
# The Stewart–Gough example geometry (the one the tests use): base points at 0°, 10°, 120°, 130°,
# 240°, 250° on the unit circle, platform points at −20°, 40°, 100°, 160°, 220°, 280° on radius 0.6.
_SG_BASE_DEG = (0, 10, 120, 130, 240, 250)
_SG_PLAT_DEG = (-20, 40, 100, 160, 220, 280)
_RPR_BASE = ((0.0, 0.0), (2.0, 0.0), (0.5, 1.8))
_RPR_PLAT = ((-0.3, -0.2), (0.3, -0.2), (0.0, 0.3))


def _shipped_builders() -> dict:
    """Name -> (Python call, as text, and a function returning the Mechanism) of every shipped file."""
    from .. import mechanisms as M

    def circle(deg, r):
        a = np.deg2rad(deg)
        return r * np.stack([np.cos(a), np.sin(a), 0 * a], 1)

    out = {"planar_3r": ("mechanism_from_model(planar_3r(1.0, 1.0, 1.0)): the lecture's planar 3R with unit "
                         "link lengths (l1 = l2 = l3 = 1 m)",
                         lambda: mechanism_from_model(M.planar_3r(1.0, 1.0, 1.0), name="planar_3r"))}
    for n in ("puma560", "stanford_arm", "scara", "ur5", "panda"):
        out[n] = (f"mechanism_from_model({n}())", lambda n=n: mechanism_from_model(getattr(M, n)(), name=n))
    out.update({
        "four_bar": ("four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)",
                     lambda: M.four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)),
        "slider_crank": ("slider_crank(crank=1.0, rod=3.0)", lambda: M.slider_crank(1.0, 3.0)),
        "three_rps": ("three_rps(a=0.7, b=1.0): the lecture's numbers", lambda: M.three_rps(0.7, 1.0)),
        "three_rps_ss": ("three_rps_ss(a=0.7, b=1.0): the lecture's numbers", lambda: M.three_rps_ss(0.7, 1.0)),
        "stewart_gough": ("stewart_gough(base, platform): base points at 0, 10, 120, 130, 240, 250 degrees on "
                          "the unit circle,\nplatform points at -20, 40, 100, 160, 220, 280 degrees on radius 0.6 "
                          "(z = 0); home height 1",
                          lambda: M.stewart_gough(circle(_SG_BASE_DEG, 1.0), circle(_SG_PLAT_DEG, 0.6))),
        "stewart_gough_ss": ("stewart_gough_ss(base, platform): the stewart_gough geometry, legs as driven "
                             "distances l1..l6",
                             lambda: M.stewart_gough_ss(circle(_SG_BASE_DEG, 1.0), circle(_SG_PLAT_DEG, 0.6))),
        "planar_3rpr": (f"planar_3rpr(base={[list(p) for p in _RPR_BASE]}, platform={[list(p) for p in _RPR_PLAT]})",
                        lambda: M.planar_3rpr(np.array(_RPR_BASE), np.array(_RPR_PLAT))),
        "delta_robot": ("delta_robot(base_radius=0.2, platform_radius=0.05, upper=0.3, lower=0.6)",
                        lambda: M.delta_robot(0.2, 0.05, 0.3, 0.6)),
    })
    return out


def shipped_mechanism_texts() -> dict:
    """Name -> the text each shipped file must have, generated from the Python builders by the writer."""
    out = {}
    for name, (call, build) in _shipped_builders().items():
        header = (f"{name}: generated from linkwork.mechanisms.{call}\n"
                  "by linkwork.io.mechfile.write_shipped_mechanisms() — edit the Python builder, not this file.\n"
                  "Lengths in metres, angles in radians; the format is described in docs/file-format.md.")
        out[name] = dump_mechanism(build(), header)
    return out


def write_shipped_mechanisms(directory=None) -> dict:
    """(Re)write every shipped mechanism file into ``directory`` (default: the package's); name -> path."""
    d = Path(directory) if directory is not None else SHIPPED_DIR
    d.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, text in shipped_mechanism_texts().items():
        p = d / f"{name}.toml"
        p.write_text(text, encoding="utf-8")
        out[name] = p
    return out

