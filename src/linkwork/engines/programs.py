"""Straight-line programs from the recursion's SymPy results: snapping, trigonometry first, CSE.

Every code generator of linkwork (the generic kernel, the kernels generated per
model, :func:`linkwork.codegen.derive`) turns expressions that the one body step
built on SymPy symbols into a *straight-line program* — assignments
``t_k = f(…)`` followed by the outputs in the ``t_k`` — the same way:

1. :func:`snapped_model`: float model constants |x| < ``snap`` become 0 (the
   ``cos(π/2) = 6.1e-17`` of URDF and DH twists), so products with them vanish;
2. :func:`straight_line`: every ``sin``/``cos`` of (a sum of) joint angles is named
   first, ``s1``, ``c12`` (the slides' notation), then ``sympy.cse(…,
   optimizations=None, order="none")`` over all outputs together recovers the
   recursion's intermediate quantities once each: the results are trees that share
   their subtrees (a child's ω holds its parent's very object), so the program
   grows linearly with the number of bodies.

The helpers visit each distinct subtree once (:func:`subtrees`): the written-out
trees repeat shared parts ~100× for a 6-body chain.

>>> import sympy
>>> x = sympy.Symbol("x")
>>> program, reduced = straight_line([sympy.sin(x) * (x + 1), (x + 1) ** 2], [x], set())
>>> program
[(s1, sin(x)), (t0, x + 1)]
>>> reduced
[s1*t0, t0**2]
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import sympy

from ..model import Frame, Model
from ..printers import fresh
from ..symbolic import short_name

__all__ = ["snapped_model", "subtrees", "straight_line"]


def _snap_scalar(x, tol):
    if isinstance(x, sympy.Basic):
        rep = {f: sympy.S.Zero for f in x.atoms(sympy.Float) if abs(float(f)) < tol}
        return x.xreplace(rep) if rep else x
    return 0.0 if abs(x) < tol else x


def _snap_array(a: np.ndarray, tol: float) -> np.ndarray:
    if tol <= 0:
        return a
    if a.dtype != object:
        return np.where(np.abs(a) < tol, 0.0, a)
    out = np.empty(a.shape, dtype=object)
    for idx, e in np.ndenumerate(a):
        out[idx] = _snap_scalar(e, tol)
    return out


def snapped_model(model: Model, tol: float) -> Model:
    """The model with float constants |x| < tol set to 0 (rounding litter such as cos(π/2)); tol ≤ 0: itself.

    >>> import linkwork as lw
    >>> m = lw.mechanisms.puma560()
    >>> int((m.R_MB == 0).sum()), int((snapped_model(m, 1e-14).R_MB == 0).sum())      # DH twists: cos(π/2) -> 0
    (34, 42)
    """
    if tol <= 0:
        return model
    kw = {n: _snap_array(getattr(model, n), tol) for n in ("axis", "R_PJ", "p_PJ", "R_MB", "p_MB")}
    frames = {k: Frame(f.name, f.body, _snap_array(np.asarray(f.R_BF), tol), _snap_array(np.asarray(f.p_BF), tol))
              for k, f in model.frames.items()}
    return dataclasses.replace(model, frames=frames, **kw)


def subtrees(exprs) -> set:
    """Every distinct subexpression of ``exprs`` (each visited once).

    >>> x, y = sympy.symbols("x y")
    >>> sorted(map(str, subtrees([x * y + x, x * y])))
    ['x', 'x*y', 'x*y + x', 'y']
    """
    seen, stack = set(), list(exprs)
    while stack:
        e = stack.pop()
        if e not in seen:
            seen.add(e)
            stack.extend(e.args)
    return seen


def _replace(e, rep: dict, memo: dict):
    """``e.xreplace(rep)``, rebuilding each distinct subtree once (memo: subtree -> result)."""
    if e in rep:
        return rep[e]
    out = memo.get(e)
    if out is None:
        if e.args:
            args = [_replace(a, rep, memo) for a in e.args]
            out = e.func(*args) if any(a is not b for a, b in zip(args, e.args)) else e
        else:
            out = e
        memo[e] = out
    return out


def _trig_names(exprs, q, taken: set) -> dict:
    """{sin(θᵢ + …): s_i…, cos(…): c_i…} for the sines/cosines of (sums of) joint angles."""
    pos = {s: i + 1 for i, s in enumerate(q)}
    found = []
    for f in subtrees(exprs):
        if not isinstance(f, (sympy.sin, sympy.cos)):
            continue
        terms = f.args[0].as_coefficients_dict()
        if terms and all(k in pos and v == 1 for k, v in terms.items()):
            idx = sorted(pos[k] for k in terms)
            found.append((len(idx), idx, 0 if isinstance(f, sympy.sin) else 1, f))
    rep = {}
    for _, idx, kind, f in sorted(found, key=lambda t: t[:3]):
        rep[f] = sympy.Symbol(fresh(short_name("sc"[kind], idx), taken), real=True)
    return rep


def _prefix(taken: set) -> str:
    for p in ("t", "u", "x", "tmp"):
        if not any(re.fullmatch(re.escape(p) + r"\d+", n) for n in taken):
            return p
    return "_t"


def straight_line(flat, q, taken: set):
    """(program, reduced): sines/cosines of the joint angles ``q`` named first, then ``sympy.cse`` of everything.

    ``program`` is a list of ``(symbol, expression)`` assignments, ``reduced`` the
    expressions ``flat`` in the program's symbols (same order).  ``taken``: names in use
    (the trigonometric names are added to it)."""
    trig = _trig_names(flat, q, taken)
    memo = {}
    flat = [_replace(e, trig, memo) for e in flat]
    repl, reduced = sympy.cse(flat, symbols=sympy.numbered_symbols(_prefix(taken)), optimizations=None, order="none")
    return [(s, f) for f, s in trig.items()] + list(repl), reduced
