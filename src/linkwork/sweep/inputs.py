"""A sweep's inputs: sample rows, mappings of columns, or a grid expanded lazily, and their rates.

The inputs of :func:`linkwork.sweep` become a *source* of N rows of k input values:

* an array (N, k), columns in the order of the input names;
* a mapping of every name to a 1-D array of N samples or a scalar (held);
* a grid ``{name: (start, stop, steps), other: value}``: a :class:`Grid`, whose rows
  are made chunk by chunk (``np.meshgrid(..., indexing="ij")`` raveled, the first
  range slowest), never as a whole.

>>> g = Grid(("a", "b"), ((0, 0.0, 1.0, 3),), ((1, 5.0),))
>>> g.n, g.rows(1, 3).tolist()
(3, [[0.5, 5.0], [1.0, 5.0]])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import InputError

__all__ = ["Grid", "linspace_at", "parse_inputs", "parse_rates"]


def linspace_at(start: float, stop: float, num: int, i: np.ndarray) -> np.ndarray:
    """``np.linspace(start, stop, num)[i]`` without making the whole axis (the same arithmetic).

    >>> linspace_at(0.0, 1.0, 5, np.array([0, 3, 4])).tolist()
    [0.0, 0.75, 1.0]
    """
    i = np.asarray(i)
    y = i.astype(float)
    div = num - 1
    delta = stop - start
    if div > 0:
        step = delta / div
        y = (y / div) * delta if step == 0 else y * step
    else:
        y = y * delta
    y = y + start
    if num > 1:
        y = np.where(i == num - 1, stop, y)
    return y


@dataclass(frozen=True)
class Grid:
    """A lazily expanded grid: every combination of the ranges (the first slowest), others fixed."""

    names: tuple                # the input columns
    axes: tuple                 # (column, start, stop, steps), slowest first
    fixed: tuple                # (column, value)

    @property
    def shape(self) -> tuple:
        return tuple(k for _, _, _, k in self.axes)

    @property
    def n(self) -> int:
        return math.prod(self.shape)

    def rows(self, lo: int, hi: int) -> np.ndarray:
        """Samples lo..hi-1 (hi-lo, columns): the rows of ``np.meshgrid(..., indexing="ij")`` raveled."""
        x = np.empty((hi - lo, len(self.names)))
        idx = np.unravel_index(np.arange(lo, hi, dtype=np.int64), self.shape) if self.axes else ()
        for (col, a, b, k), i in zip(self.axes, idx):
            x[:, col] = linspace_at(a, b, k, i)
        for col, v in self.fixed:
            x[:, col] = v
        return x


def _is_range(v) -> bool:
    return isinstance(v, tuple) and len(v) == 3


def _finite_number(v, what):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise InputError(f"{what} must be a real number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise InputError(f"{what} must be finite, got {v}")
    return v


def _grid(inputs: Mapping, names: tuple, what: str):
    """(Grid, its manifest description) of a grid spec: ranges and scalars."""
    axes, fixed, doc = [], [], {"kind": "grid", "grid": [], "fixed": {}}
    for n, v in inputs.items():
        col = names.index(n)
        if _is_range(v):
            a = _finite_number(v[0], f"{what}: {n} start")
            b = _finite_number(v[1], f"{what}: {n} stop")
            s = v[2]
            if isinstance(s, bool) or not isinstance(s, (int, np.integer)):
                raise InputError(f"{what}: {n} steps must be a whole number, got {s!r}")
            if s < 1:
                raise InputError(f"{what}: {n} steps must be at least 1, got {s}")
            axes.append((col, a, b, int(s)))
            doc["grid"].append({"name": n, "start": a, "stop": b, "steps": int(s)})
        elif np.ndim(v) == 0:
            val = _finite_number(np.asarray(v).item() if isinstance(v, np.ndarray) else v, f"{what}: {n}")
            fixed.append((col, val))
            doc["fixed"][n] = val
        else:
            raise InputError(f"{what}: {n} is an array in a grid spec; a grid takes (start, stop, steps) "
                             "ranges and scalars (fixed inputs) — or give every input as a 1-D array of "
                             "samples")
    return Grid(names, tuple(axes), tuple(fixed)), doc


def _columns(inputs: Mapping, names: tuple, what: str) -> np.ndarray:
    """(N, k) rows of a mapping of 1-D arrays and scalars (held)."""
    cols = []
    for n in names:
        try:
            v = np.asarray(inputs[n], dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{what}: {n} must be numbers, got {inputs[n]!r}") from None
        if v.ndim > 1:
            raise InputError(f"{what}: {n} must be a 1-D array of samples or a scalar, got shape {v.shape}")
        cols.append(v)
    lengths = sorted({v.shape[0] for v in cols if v.ndim == 1})
    if len(lengths) > 1:
        raise InputError(f"{what}: the 1-D arrays have different lengths {lengths}")
    N = lengths[0] if lengths else 1
    return np.stack([np.broadcast_to(v, (N,)) for v in cols], -1)


def _rows(inputs, names: tuple, what: str) -> np.ndarray:
    """(N, k) rows of an array."""
    k = len(names)
    try:
        x = np.asarray(inputs, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be an array (N, {k}), a mapping of names to arrays, or a grid "
                         f"{{name: (start, stop, steps)}}; got {type(inputs).__name__}") from None
    if x.ndim != 2 or x.shape[1] != k:
        raise InputError(f"{what} must have shape (N, {k}) (columns {list(names)}), got shape {x.shape}")
    return x


def _refuse_masked(x, what: str) -> None:
    """A masked array is refused, as by every engine (which values count is the caller's choice)."""
    vals = x.values() if isinstance(x, Mapping) else (x,)
    if any(isinstance(v, np.ma.MaskedArray) for v in vals):
        raise InputError(f"{what}: a masked array: pass plain values (x.filled(value), or x.data to use the "
                         "masked ones)")


def parse_inputs(inputs, names: tuple, what: str = "inputs"):
    """(source: a :class:`Grid` or an (N, k) array, N, a description for the manifest).

    >>> src, n, doc = parse_inputs({"a": (0.0, 1.0, 3), "b": 2.0}, ("a", "b"))
    >>> type(src).__name__, n, doc["kind"]
    ('Grid', 3, 'grid')
    """
    _refuse_masked(inputs, what)
    if isinstance(inputs, Mapping):
        unknown = [n for n in inputs if n not in names]
        if unknown:
            raise InputError(f"{what}: unknown name(s) {unknown}; the inputs are {list(names)}")
        missing = [n for n in names if n not in inputs]
        if missing:
            raise InputError(f"{what}: missing value(s) for {missing} (give every one of {list(names)}; "
                             "a scalar holds an input fixed)")
        if any(_is_range(v) for v in inputs.values()):
            g, doc = _grid(inputs, names, what)
            return g, g.n, doc
        x = _columns(inputs, names, what)
    else:
        x = _rows(inputs, names, what)
    if not np.all(np.isfinite(x)):
        bad = np.argwhere(~np.isfinite(x))[0]
        raise InputError(f"{what}: {names[bad[1]]} contains NaN or infinite values (first at sample {bad[0]})")
    return x, x.shape[0], {"kind": "samples"}


def _rate_mapping(r: Mapping, names: tuple, N: int, what: str) -> np.ndarray:
    unknown = [n for n in r if n not in names]
    if unknown:
        raise InputError(f"{what}: unknown name(s) {unknown}; the inputs are {list(names)}")
    vals = []
    for n in names:
        v = np.asarray(r.get(n, 0.0), dtype=float)
        if v.ndim > 1 or (v.ndim == 1 and v.shape[0] != N):
            raise InputError(f"{what}: {n} must be a scalar or a 1-D array of {N} samples, got shape {v.shape}")
        vals.append(v)
    if any(v.ndim for v in vals):
        return np.stack([np.broadcast_to(v, (N,)) for v in vals], -1)
    return np.array([float(v) for v in vals])


def parse_rates(r, names: tuple, N: int, what: str):
    """Rates as (k,) (the same for every sample) or (N, k); a mapping's unnamed inputs are 0.

    >>> parse_rates({"b": 1.5}, ("a", "b"), 4, "qd").tolist()
    [0.0, 1.5]
    """
    if r is None:
        return None
    _refuse_masked(r, what)
    k = len(names)
    if isinstance(r, Mapping):
        x = _rate_mapping(r, names, N, what)
    else:
        try:
            x = np.asarray(r, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{what} must be numbers, got {type(r).__name__}") from None
        if x.shape not in ((k,), (N, k)):
            raise InputError(f"{what} must have shape ({k},) (one value per input, {list(names)}) or ({N}, {k}), "
                             f"got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError(f"{what} contains NaN or infinite values")
    return x
