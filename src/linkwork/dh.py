"""Denavit–Hartenberg tables (standard and modified/Craig) to a :class:`Model`.

Standard DH (Corke's ``DHRobot``, Spong): row i gives frame i relative to frame i−1 as

    T_(i-1)i = Rz(θᵢ) · Tz(dᵢ) · Tx(aᵢ) · Rx(αᵢ)

Modified DH (Craig): ``a`` and ``alpha`` are Craig's a₍ᵢ₋₁₎, α₍ᵢ₋₁₎ and

    T_(i-1)i = Rx(αᵢ₋₁) · Tx(aᵢ₋₁) · Rz(θᵢ) · Tz(dᵢ)

For a revolute row θᵢ = qᵢ + offset; for a prismatic row (``type="P"``, or a
row that gives ``theta``) dᵢ = qᵢ + d + offset and θᵢ = ``theta``.  The model's
bodies ``link1 … linkn`` carry frames 1 … n in order; ``tool`` (a 4×4 transform
of the tool frame in frame n) adds a fixed body ``tool``, which is then the last
body, and ``base`` (frame 0 in the ground) a fixed body ``base`` before link1.

Because the motion Rz(q) in a standard row comes *before* the constant
Tx(a)·Rx(α), such rows use the model's post placement T_MB; modified rows never
need it (the lecture's form: the joint axis is the body's own z).

>>> import numpy as np, sympy as sp
>>> m = from_dh([{"a": 1, "alpha": 0, "d": 0}, {"a": 1, "alpha": 0, "d": 0}])   # planar 2R
>>> import linkwork as lw
>>> kin = lw.kinematics(m, [0.0, np.pi / 2])
>>> np.round(kin.p_WB[-1], 12) + 0.0
array([1., 1., 0.])
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from . import backend as bk
from .errors import ModelError
from .model import Model, ModelBuilder, constant
from .se3 import split
from .so3 import matvec, rot_x, rot_z

__all__ = ["from_dh"]

_KEYS = {"a", "alpha", "d", "offset", "theta", "type", "name", "qlim"}


def _num(row: Mapping, key: str, i: int):
    val = row.get(key, 0)
    arr = constant(val, f"DH row {i + 1}: {key!r}")        # numbers or SymPy, real
    if arr.shape != ():
        raise ModelError(f"DH row {i + 1}: {key!r} must be a single number or symbol, got {val!r}")
    if arr.dtype != object and not np.isfinite(arr):
        raise ModelError(f"DH row {i + 1}: {key!r} is not finite ({val!r})")
    return arr[()]


def from_dh(rows: Sequence[Mapping], convention: str = "standard", tool=None, base=None) -> Model:
    """Build a serial :class:`Model` from a Denavit–Hartenberg table.

    ``rows``: one mapping per joint with keys ``a``, ``alpha``, ``d`` (default 0),
    optional ``offset``, ``theta`` (prismatic rows), ``type`` ("R" or "P"),
    ``name`` (the coordinate's name, default ``q<i>``) and ``qlim`` (lower, upper).
    ``convention``: ``"standard"`` or ``"modified"`` (Craig).  Entries may be
    SymPy expressions (``sp.pi/2``, ``l1``) for a symbolic model.
    """
    if convention not in ("standard", "modified"):
        raise ModelError(f"DH convention must be 'standard' or 'modified', got {convention!r}")
    if not isinstance(rows, Sequence) or len(rows) == 0:
        raise ModelError("a DH table needs at least one row")
    b = ModelBuilder()
    parent = "ground"
    if base is not None:
        R0, p0 = _placement(base, "base")
        b.add_body("base", parent, "fixed", R=R0, xyz=p0)
        parent = "base"
    for i, row in enumerate(rows):
        if not isinstance(row, Mapping):
            raise ModelError(f"DH row {i + 1} must be a mapping with keys a, alpha, d, …; got {row!r}")
        extra = set(row) - _KEYS
        if extra:
            raise ModelError(f"DH row {i + 1}: unknown key(s) {sorted(extra)}; allowed are {sorted(_KEYS)}")
        jt = str(row.get("type", "P" if "theta" in row else "R")).upper()
        if jt not in ("R", "P"):
            raise ModelError(f"DH row {i + 1}: joint type must be 'R' or 'P', got {row.get('type')!r}")
        if jt == "R" and "theta" in row:
            raise ModelError(f"DH row {i + 1}: a revolute row has θ as its variable; give 'offset', not 'theta'")
        a, alpha, d, off, theta = (_num(row, k, i) for k in ("a", "alpha", "d", "offset", "theta"))
        name = row.get("name", f"q{i + 1}")
        sym = bk.is_symbolic(np.array([a, alpha, d, off, theta], dtype=object))
        zero = 0 if sym else 0.0
        if convention == "standard":
            if jt == "R":   # Tz(d) · Rz(off) · [Rz(q)] · Tx(a) Rx(α)
                R_PJ, p_PJ = rot_z(off), _vec(zero, zero, d, sym)
            else:           # Rz(θ) · Tz(d + off) · [Tz(q)] · Tx(a) Rx(α)
                R_PJ, p_PJ = rot_z(theta), _vec(zero, zero, d + off, sym)
            b.add_body(f"link{i + 1}", parent, jt, q_name=name, R=R_PJ, xyz=p_PJ, where=f"DH row {i + 1}",
                       post_R=rot_x(alpha), post_xyz=_vec(a, zero, zero, sym), limits=row.get("qlim"))
        else:
            Rx = rot_x(alpha)
            if jt == "R":   # Rx(α) Tx(a) Tz(d) Rz(off) · [Rz(q)]
                R_PJ = Rx @ rot_z(off)
                p_PJ = _vec(a, zero, zero, sym) + matvec(Rx, _vec(zero, zero, d, sym))
            else:           # Rx(α) Tx(a) Rz(θ) Tz(d + off) · [Tz(q)]
                R_PJ = Rx @ rot_z(theta)
                p_PJ = _vec(a, zero, zero, sym) + matvec(Rx, _vec(zero, zero, d + off, sym))
            b.add_body(f"link{i + 1}", parent, jt, q_name=name, R=R_PJ, xyz=p_PJ, limits=row.get("qlim"),
                       where=f"DH row {i + 1}")
        parent = f"link{i + 1}"
    if tool is not None:
        Rt, pt = _placement(tool, "tool")
        b.add_body("tool", parent, "fixed", R=Rt, xyz=pt)
    return b.build()


def _vec(x, y, z, sym):
    return np.array([x, y, z], dtype=object if sym else float)


def _placement(T, what: str):
    T = bk.asarray(T)
    if T.shape != (4, 4):
        raise ModelError(f"{what} must be a 4×4 homogeneous transform, got shape {T.shape}")
    return split(T)
