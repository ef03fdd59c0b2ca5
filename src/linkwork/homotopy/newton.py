"""Newton's method at one time of a homotopy, compiled: the end points' refinement without NumPy loops.

At t = 0 the homotopy of :mod:`linkwork.homotopy.compiled` is H(X, 0) = [F^h(X); a · X − 1] — the target
system, homogenised, on the affine patch.  :func:`newton_compiled` runs, per point and in parallel,

    projective (``affine=False``):  X ← X − H_X⁻¹ H          until ‖ΔX‖ ≤ 1e-14 ‖X‖,
    affine (``affine=True``):       the patch row replaced by X₀ = 1, so that with X = (1, x) the step is
                                    x ← x − DF(x)⁻¹ F(x)     until ‖Δx‖ ≤ 1e-14 (1 + ‖x‖),

or until a step below ``STALL`` (1e-10, relative) is no smaller than the one before (the rounding floor),

at most ``iters`` steps, with the kernel's own evaluation and Gaussian elimination (a step that is not
finite — an exactly singular H_X — is not taken, and the point stops there).  These are the rules of the
NumPy loops they replace (:func:`~linkwork.homotopy.solve.end_points`, ``solve._newton``), which launched
one evaluation and one batched solve per iteration.

>>> import numpy as np
>>> from linkwork.homotopy.system import PolySystem
>>> from linkwork.homotopy.compiled import total_degree_homotopy
>>> hom = total_degree_homotopy(PolySystem(np.array([[2], [0]]), np.array([[1.0, -4.0]])), 1.0, np.ones(2))
>>> X, step, stopped = newton_compiled(hom, np.array([[1.0, 2.1], [1.0, -1.7]], complex), np.zeros(2, np.int64),
...                                    affine=True)
>>> np.round(X[:, 1].real, 12).tolist(), stopped.tolist()
([2.0, -2.0], [True, True])
"""

from __future__ import annotations

import threading

import numpy as np

from . import compiled

__all__ = ["newton_compiled", "rounded", "ROUNDING", "STALL"]


def newton_compiled(hom, X, group, *, t: float = 0.0, affine: bool = False, iters: int = 8,
                    generated: bool | None = None):
    """(X, step, stopped): at most ``iters`` Newton steps on H(·, t) of ``hom`` (an
    :class:`~linkwork.homotopy.compiled.AtomHomotopy`) from each row of X (N, n + 1), point i of group
    ``group[i]``; ``step`` (N,) the last step's relative size (projective: ‖ΔX‖/‖X‖; affine: ‖Δx‖/(1 + ‖x‖)),
    ``stopped`` (N,) whether the point stopped (a step at the rounding level, or a step that was not finite)
    before ``iters`` ran out.  Affine: X₀ is kept (pass X₀ = 1)."""
    X, group = hom.points(X, group, "newton_compiled")
    N = len(X)
    step, stopped = np.full(N, np.inf), np.zeros(N, np.bool_)
    if N:
        _kernel()(X, group, *hom.kernel_data(N, generated), float(t), bool(affine), int(iters), step, stopped)
    return X, step, stopped


def _newton_block_py(X, group, t, hd, ws, bufs, affine, iters, step, stopped, lo, hi):
    """Newton at rows lo … hi − 1 of X (hd, ws, bufs borrowed: the caller owns them)."""
    hd, ws = _borrow(hd), _borrow(ws)
    H, HX, Ht, K, Xt, Xp, dX = _borrow(bufs)
    n1 = X.shape[1]
    for p in range(lo, hi):
        x = X[p]
        step[p] = np.inf
        for _ in range(iters):
            _evaluate(x, t, group[p], hd, True, ws, H, HX, Ht)
            if affine:                                  # the patch row becomes ΔX₀ = 0
                for j in range(n1):
                    HX[n1 - 1, j] = 0.0
                HX[n1 - 1, 0] = 1.0
                H[n1 - 1] = 0.0
            _solve(HX, H, dX, Ht, Xt, False)
            nd = 0.0
            for i in range(n1):
                nd += dX[i].real ** 2 + dX[i].imag ** 2
            if not np.isfinite(nd):
                stopped[p] = True
                break
            sc = 0.0
            for i in range(n1):
                x[i] -= dX[i]
                if i > 0 or not affine:
                    sc += x[i].real ** 2 + x[i].imag ** 2
            prev, step[p] = step[p], np.sqrt(nd) / (1.0 + np.sqrt(sc) if affine else np.sqrt(sc))
            if _rounded(step[p], prev):
                stopped[p] = True
                break


def _newton_kernel_py(X, group, tables, sfn, sflag, t, affine, iters, step, stopped):
    """Every row of X, in parallel over blocks of 64 rows (one workspace each)."""
    hd = tables + (sfn, sflag)
    for b in _prange((len(X) + 63) // 64):
        ws, bufs = _workspace(hd, X.shape[1]), _buffers(X.shape[1])
        _newton_block(X, group, t, hd, ws, bufs, affine, iters, step, stopped, 64 * b, min(64 * b + 64, len(X)))


#: a relative step this small is the rounding level: one more would not change the point
ROUNDING = 1e-14
#: a step this small that did not shrink is the rounding floor of a conditioned point (a Stewart platform's
#: ‖x‖ ~ 150 postures: steps of 1e-14 … 1e-12 for good, 8 % of the projective and 15 % of the affine
#: refinements ran all 8 steps); a double root's linear convergence (steps halving) is not stopped by it
STALL = 1e-10


def rounded(step, prev):
    """Whether Newton's relative step is at the rounding level (≤ 1e-14: one more would not change the point)
    or at a conditioned point's floor (≤ STALL and no smaller than the step ``prev`` before) — the stopping
    rule of the kernel and of the NumPy loops (``solve._newton``, ``solve.end_points``); scalars or arrays.

    >>> rounded(np.array([1e-15, 1e-12, 1e-12, 1e-9]), np.array([1.0, 2e-12, 5e-13, 1e-9])).tolist()
    [True, False, True, False]
    """
    return (step <= ROUNDING) | ((step >= prev) & (step <= STALL))


_prange = range
_newton_block = _evaluate = _solve = _workspace = _buffers = _borrow = _rounded = None
_KERNEL: list = []
_LOCK = threading.Lock()


def _kernel():
    """The Newton kernel, compiled on first use (or loaded from Numba's on-disk cache)."""
    global _prange, _newton_block, _evaluate, _solve, _workspace, _buffers, _borrow, _rounded
    if not _KERNEL:
        with _LOCK:
            if not _KERNEL:
                parts = compiled.kernel_parts()
                _evaluate, _solve, _workspace, _buffers, _borrow = (parts[k] for k in
                                                                    ("evaluate", "solve", "workspace", "buffers", "borrow"))
                import numba
                opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")
                _prange = numba.prange
                _rounded = numba.njit(inline="always", **opts)(rounded)
                _newton_block = numba.njit(**opts)(_newton_block_py)
                _KERNEL.append(numba.njit(parallel=True, **opts)(_newton_kernel_py))
    return _KERNEL[0]
