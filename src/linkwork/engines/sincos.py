"""sin and cos for the compiled kernels: Cephes' polynomials, branch-free, ≤ 1 ulp from libm.

With n = round(x · 2/π) and r = x − n π/2 (π/2 split in three parts, so the products
are exact for |n| < 2²⁹ and |r| ≤ π/4), (sin x, cos x) is (S, C), (C, −S), (−S, −C)
or (−C, S) for n mod 4 = 0, 1, 2, 3, where S = sin r and C = cos r are Cephes'
(Moshier's) minimax polynomials in r².  The kernels call libm instead for
|x| ≥ :data:`SINCOS_BIG`, where the three-part reduction is no longer exact.

A numeric helper of the kernels (the same function as ``math.sin``/``math.cos``,
only faster when inlined and vectorized), not an algorithm of the library.

>>> s, c = sincos_py(1.0)
>>> abs(s - 0.8414709848078965) < 1e-16, abs(c - 0.5403023058681398) < 1e-16
(True, True)
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .driver import require_numba

__all__ = ["SINCOS_BIG", "sincos_py", "sincos_array"]

#: |x| beyond which a revolute angle is reduced by libm instead of sincos_py
SINCOS_BIG = 1.0e8

_PIO2_1 = 2 * 7.85398125648498535156e-1
_PIO2_2 = 2 * 3.77489470793079817668e-8
_PIO2_3 = 2 * 2.69515142907905952645e-15
_TWO_OVER_PI = 0.63661977236758134308
_S1, _S2, _S3, _S4, _S5, _S6 = (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
                                -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1)
_C1, _C2, _C3, _C4, _C5, _C6 = (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
                                2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2)


def sincos_py(x):
    """(sin x, cos x) without branches (so that a loop of it vectorizes); |x| < SINCOS_BIG."""
    n = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    zz = r * r
    s = r + r * zz * (((((_S1 * zz + _S2) * zz + _S3) * zz + _S4) * zz + _S5) * zz + _S6)
    c = 1.0 - 0.5 * zz + zz * zz * (((((_C1 * zz + _C2) * zz + _C3) * zz + _C4) * zz + _C5) * zz + _C6)
    quadrant = np.int64(n) & 3
    swap = quadrant & 1
    sv = c if swap else s
    cv = s if swap else c
    sn = -sv if quadrant & 2 else sv
    cs = -cv if (quadrant + 1) & 2 else cv
    return sn, cs


def _sincos_array_py(x, s, c):
    """s[t], c[t] = sin x[t], cos x[t] for a 1-D array, as the kernels compute them (libm for |x| ≥ SINCOS_BIG)."""
    for t in range(x.shape[0]):
        s[t], c[t] = _sincos_nb(x[t])
    for t in range(x.shape[0]):
        if abs(x[t]) >= SINCOS_BIG:
            s[t] = math.sin(x[t])
            c[t] = math.cos(x[t])


_sincos_nb = None
_sincos_array_nb = None
_LOCK = threading.Lock()


def sincos_array(x) -> tuple[np.ndarray, np.ndarray]:
    """Compiled (sin x, cos x) of a float64 array (flattened) — the kernels' sin/cos, for tests and checks.

    >>> s, c = sincos_array([0.0, np.pi / 2])
    >>> s.round(15).tolist(), c.round(15).tolist()
    ([0.0, 1.0], [1.0, 0.0])
    """
    global _sincos_nb, _sincos_array_nb
    if _sincos_array_nb is None:
        numba = require_numba("linkwork.engines.sincos")
        with _LOCK:
            if _sincos_array_nb is None:
                opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")
                _sincos_nb = numba.njit(inline="always", **opts)(sincos_py)
                _sincos_array_nb = numba.njit(**opts)(_sincos_array_py)
    x = np.ascontiguousarray(x, dtype=float).ravel()
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_array_nb(x, s, c)
    return s, c
