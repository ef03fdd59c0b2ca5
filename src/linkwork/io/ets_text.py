"""Elementary transform sequences written as text: ``"tz(0.333) Rz(q1) Rx(-pi/2) Rz(q2)"``.

The text is *parsed*, never evaluated: each transform's argument is a joint (a coordinate's name,
optionally signed: ``Rz(q1)``, ``Rz(-q2)`` flips it, ``Rz()`` numbers it) or a constant in the safe
grammar of mechanism files (:mod:`linkwork.io.expressions`: numbers, ``pi``, ``sqrt`` …, + − * / ^,
and the names of ``params``).  Grammar::

    ets  := sep* (et sep*)*                 sep := blank | "*" | "⊕"
    et   := KIND "(" arg ")"                KIND := Rx | Ry | Rz | tx | ty | tz
    arg  := | ["+" | "-"] NAME | expr ["°"]

``°`` marks degrees (rotations only), so the Toolbox's own printout — ``print(ets)``, e.g.
``"tz(0.333) ⊕ Rz(q0) ⊕ Rx(-90°) ⊕ Rz(q1)"`` — reads as it is.  Every error is one
:class:`~linkwork.errors.ModelError` line naming the token and its position (1-based).

>>> e = parse_ets("tz(0.333) Rz(q1) Rx(-pi/2) Rz(-q2) tx(L)", params={"L": 0.1})
>>> str(e)
'tz(0.333) Rz(q1) Rx(-1.5707963267948966) Rz(-q2) tx(0.1)'
>>> from_ets("Rz(theta) tx(1) Rz(phi) tx(1)").q_names
('theta', 'phi')
"""

from __future__ import annotations

import math
import re
from typing import Mapping, Sequence

from ..errors import ModelError
from ..ets import ET, ETS, JOINT_NAME, KINDS, as_ets, kind_hint
from ..ets import from_ets as _model_from_ets
from ..model import Model
from .expressions import CONSTANTS, FUNCTIONS, ExpressionError, evaluate

__all__ = ["parse_ets", "from_ets", "MAX_TEXT"]

#: the longest ETS text read (characters)
MAX_TEXT = 100_000
_SEP = " \t\r\n*\u2295"
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*", re.ASCII)


def _show(text: str) -> str:
    return repr(text) if len(text) <= 80 else repr(text[:77] + "...")


def _close(text: str, start: int, kind: str, at: int) -> int:
    """Index of the ``)`` that closes the ``(`` at ``start``."""
    depth = 0
    for i in range(start, len(text)):
        if text[i] == "(":
            depth += 1
        elif text[i] == ")":
            depth -= 1
            if depth == 0:
                return i
        elif text[i] in "\r\n":
            break
    raise ModelError(f"ETS text: the '(' of {kind} at position {at} is never closed in {_show(text)}")


def _argument(kind: str, arg: str, at: int, params: Mapping[str, float], text: str) -> ET:
    """The ET ``kind(arg)``; ``at``: the 1-based position of the argument in ``text``."""
    m = JOINT_NAME.fullmatch(arg)
    if arg.strip() == "":
        return ET(kind)
    if m and m.group(2) not in params and m.group(2) not in CONSTANTS and m.group(2) not in FUNCTIONS:
        return ET(kind, None, m.group(1) == "-", m.group(2))
    body, scale = arg, 1.0
    if arg.rstrip().endswith("°"):
        if kind[0] != "R":
            raise ModelError(f"ETS text: {kind}({arg}) at position {at - len(kind) - 1}: degrees (°) are for "
                             "rotations only")
        body, scale = arg.rstrip()[:-1], math.pi / 180
    try:
        value = evaluate(body, params) * scale
    except ExpressionError as e:
        hint = ("; a joint is written as a name alone, e.g. Rz(q1) or Rz(-q1)"
                if "unknown name" in str(e) else "")
        raise ModelError(f"ETS text: cannot read the argument {arg.strip()!r} of {kind} at position {at}: "
                         f"{e}{hint}") from None
    return ET(kind, value)


def parse_ets(text: str, params: Mapping[str, float] | None = None) -> ETS:
    """The :class:`~linkwork.ets.ETS` written in ``text`` (grammar in the module docstring).

    ``params``: values of names the constants may use (``{"L1": 0.3}``: ``tx(L1)``, ``tz(L1/2)``); a
    name that is not a parameter, ``pi`` or a function is a joint's coordinate.

    >>> parse_ets("Rz() ⊕ tx(1) ⊕ Ry(90°)")
    ETS('Rz(q1) tx(1.0) Ry(1.5707963267948966)')
    >>> parse_ets("tz(0.3) Rz(q1) rz(2)")                      # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    linkwork.errors.ModelError: ETS text: unknown elementary transform 'rz' at position 16; did you mean 'Rz'? (use one of ...)
    """
    if not isinstance(text, str):
        raise ModelError(f"ETS text must be a string, got {type(text).__name__}")
    if len(text) > MAX_TEXT:
        raise ModelError(f"ETS text is longer than {MAX_TEXT} characters ({len(text)})")
    params = dict(params or {})
    for k, v in params.items():
        if not (isinstance(k, str) and _WORD.fullmatch(k)) or k in CONSTANTS or k in FUNCTIONS:
            raise ModelError(f"ETS parameter name {k!r} must be an identifier other than pi and the functions")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelError(f"ETS parameter {k!r} must be a finite number, got {v!r}")
    out, i = [], 0
    while True:
        while i < len(text) and text[i] in _SEP:
            i += 1
        if i == len(text):
            return ETS(out)
        m = _WORD.match(text, i)
        if not m:
            raise ModelError(f"ETS text: unexpected {text[i:i + 20]!r} at position {i + 1}; expected a "
                             f"transform ({', '.join(KINDS)}) in {_show(text)}")
        kind = m.group()
        if kind not in KINDS:
            raise ModelError(f"ETS text: unknown elementary transform {kind!r} at position {i + 1}"
                             f"{kind_hint(kind)} (use one of {', '.join(KINDS)})")
        j = m.end()
        while j < len(text) and text[j] in " \t":
            j += 1
        if j == len(text) or text[j] != "(":
            found = "the end" if j == len(text) else repr(text[j:j + 20])
            raise ModelError(f"ETS text: {kind} at position {i + 1} needs '(' but has {found}")
        end = _close(text, j, kind, i + 1)
        out.append(_argument(kind, text[j + 1:end], j + 2, params, text))
        i = end + 1


def from_ets(sequence, *, name: str | None = None, q_names: Sequence[str] | None = None,
             tool: str | None = "tool", params: Mapping[str, float] | None = None) -> Model:
    """:func:`linkwork.ets.from_ets` that also takes text (read by :func:`parse_ets` with ``params``).

    >>> m = from_ets("tz(0.333) Rz(q1) Rx(-pi/2) Rz(q2) tz(0.1)")
    >>> m.nq, sorted(m.frames)
    (2, ['tool'])
    """
    if isinstance(sequence, str):
        seq = parse_ets(sequence, params)
    else:
        if params:
            raise ModelError("params are for ETS text; a sequence of ETs carries its numbers")
        seq = as_ets(sequence)
    return _model_from_ets(seq, name=name, q_names=q_names, tool=tool)
