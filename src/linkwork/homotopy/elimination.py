"""Gaussian elimination with partial pivoting for the compiled kernels: x = A⁻¹ b (and y = A⁻¹ c), and
‖A⁻¹‖_F of many small matrices.

:func:`gauss_solve` is plain Python, compiled by :mod:`linkwork.homotopy.compiled` (inlined into its
kernels): one elimination for two right-hand sides (the corrector's Newton step and the next predictor's
velocity).  An exactly zero pivot gives NaN (the caller then rejects the step).  A, b and c are overwritten.
From 16 unknowns on (:data:`ORDERED_MIN`) the columns are taken in the order of their counts of nonzeros
(:func:`gauss_solve_ordered`), which keeps a sparse matrix's fill small.  The kernels that inline it are
cached with this file's hash in their stamp (:data:`linkwork.numba_cache.DEPENDENCIES`): an edit here alone
compiles them again.

:func:`inverse_norms_compiled` is a batched kernel of its own (Numba, parallel over blocks of matrices):
‖A⁻¹‖_F from one LU factorisation and n triangular solves per matrix, and A⁻¹ b for one right-hand side
beside it — the summary's singularity test and the α-test's μ and β, where NumPy's batched inverse and
solve cost ≈ 2× as much per 8 × 8 matrix (``np.linalg.inv`` of a batch also fails as a whole when one
matrix is exactly singular; here that matrix alone gets ∞).

>>> import numpy as np
>>> A = np.array([[2.0, 1.0], [4.0, 3.0]], complex); b = np.array([1.0, 2.0], complex); c = b.copy()
>>> x, y = np.zeros(2, complex), np.zeros(2, complex)
>>> gauss_solve(A.copy(), b.copy(), x, c, y, True); (np.round(x.real, 12) + 0.0).tolist(), bool(np.allclose(x, y))
([0.5, 0.0], True)
"""

from __future__ import annotations

import threading

import numpy as np

__all__ = ["gauss_solve", "gauss_solve_ordered", "pivot_step", "bind", "inverse_norms_compiled", "ORDERED_MIN"]


#: matrices from this size on are eliminated in the order of their columns' counts of nonzeros
ORDERED_MIN = 16


def pivot_step(A, b, c, x, y, k, col, first):
    """Partial pivoting at step k in column ``col``: the row of the largest |re| + |im| from row k on swapped
    into row k (its columns from ``first`` on, and b, c), the pivot replaced by its reciprocal — one
    complex reciprocal, scaled by that |re| + |im| (no overflow): multiplications after it, as Numba's
    complex division costs several.  Returns the reciprocal, or 0 with x, y set to NaN when the column is 0."""
    n = A.shape[0]
    p, big = k, abs(A[k, col].real) + abs(A[k, col].imag)
    for i in range(k + 1, n):
        v = abs(A[i, col].real) + abs(A[i, col].imag)
        if v > big:
            p, big = i, v
    if big == 0.0:
        for i in range(n):
            x[i] = np.nan
            y[i] = np.nan
        return 0j
    if p != k:
        for j in range(first, n):
            A[k, j], A[p, j] = A[p, j], A[k, j]
        b[k], b[p] = b[p], b[k]
        c[k], c[p] = c[p], c[k]
    r = 1.0 / big
    ar, ai = A[k, col].real * r, A[k, col].imag * r
    m = r / (ar * ar + ai * ai)
    inv = complex(ar * m, -ai * m)
    A[k, col] = inv
    return inv


def gauss_solve(A, b, x, c, y, two):
    """x = A⁻¹ b (and y = A⁻¹ c when ``two``) by Gaussian elimination with partial pivoting
    (:func:`pivot_step`; A, b, c overwritten: the diagonal ends as the pivots' reciprocals); NaN if a
    pivot is 0.  From ORDERED_MIN on, :func:`gauss_solve_ordered` (sparse matrices: the 6-UPS Stewart
    form's 29 × 29)."""
    n = A.shape[0]
    if n >= ORDERED_MIN:
        ordered_solver(A, b, x, c, y, two)
        return
    for k in range(n):
        inv = pivoting(A, b, c, x, y, k, k, k)
        if inv == 0:
            return
        for i in range(k + 1, n):
            f = A[i, k] * inv
            if f != 0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
                if two:
                    c[i] -= f * c[k]
    for i in range(n - 1, -1, -1):
        s, q = b[i], c[i]
        for j in range(i + 1, n):
            s -= A[i, j] * x[j]
            if two:
                q -= A[i, j] * y[j]
        x[i] = s * A[i, i]
        if two:
            y[i] = q * A[i, i]


def gauss_solve_ordered(A, b, x, c, y, two):
    """:func:`gauss_solve` for larger matrices (n ≥ ORDERED_MIN): the columns are eliminated in the order of
    their number of nonzero entries (fewest first; ties in index order), with partial pivoting in each, and
    each update runs over the pivot row's nonzero columns only: on a sparse matrix (the 6-UPS Stewart
    form's 29 × 29 H_X, 260 entries nonzero) the fill stays small — 570 updates instead of 7,000.  On an
    8 × 8 matrix the bookkeeping costs more than it saves (0.55 → 0.70 µs), hence the size limit."""
    n = A.shape[0]
    nz = np.empty(n, np.int64)                          # the columns' counts, then the pivot row's columns
    for j in range(n):
        m = 0
        for i in range(n):
            if A[i, j] != 0:
                m += 1
        nz[j] = m
    order = np.argsort(nz, kind="mergesort")
    for k in range(n):
        col = order[k]
        inv = pivoting(A, b, c, x, y, k, col, 0)
        if inv == 0:
            return
        q = 0
        for j in range(k + 1, n):                       # the pivot row's nonzero columns
            if A[k, order[j]] != 0:
                nz[q] = order[j]
                q += 1
        for i in range(k + 1, n):
            f = A[i, col] * inv
            if f != 0:
                for e in range(q):
                    A[i, nz[e]] -= f * A[k, nz[e]]
                b[i] -= f * b[k]
                if two:
                    c[i] -= f * c[k]
    for i in range(n - 1, -1, -1):
        s, t = b[i], c[i]
        for j in range(i + 1, n):
            a = A[i, order[j]]
            if a != 0:
                s -= a * x[order[j]]
                if two:
                    t -= a * y[order[j]]
        x[order[i]] = s * A[i, order[i]]
        if two:
            y[order[i]] = t * A[i, order[i]]


#: what the eliminations call: the Python functions, or their Numba forms once :func:`bind` has run
pivoting, ordered_solver = pivot_step, gauss_solve_ordered


def bind(jit) -> None:
    """Make gauss_solve call the compiled forms of its helpers (``jit``: the kernels' inlining njit), once —
    the compiled kernels call it before they compile gauss_solve (a Numba function can call only Numba
    functions; the Python ones stay for plain calls and doctests)."""
    global pivoting, ordered_solver
    if pivoting is not pivot_step:
        return
    pivoting = jit(pivot_step)
    ordered_solver = jit(gauss_solve_ordered)


def inverse_norms_compiled(M, b=None):
    """(‖M⁻¹‖_F (k,), M⁻¹ b (k, n) or None) for matrices M (k, n, n) and right-hand sides b (k, n): one LU
    with partial pivoting per matrix (compiled, in parallel); ∞ (and NaN for the solve) where M is not
    finite or a pivot is exactly 0.

    >>> nf, x = inverse_norms_compiled(np.array([np.diag([2.0, 4.0]), np.zeros((2, 2))]), np.ones((2, 2)))
    >>> np.round(nf, 12).tolist(), x[0].real.tolist(), bool(np.isnan(x[1]).all())
    ([0.559016994375, inf], [0.5, 0.25], True)
    """
    M = np.ascontiguousarray(M, dtype=np.complex128)
    k = len(M)
    n = M.shape[1] if M.ndim == 3 else 0
    out = np.full(k, np.inf)
    want = b is not None
    rhs = np.ascontiguousarray(b, dtype=np.complex128) if want else np.zeros((k, n), np.complex128)
    sol = np.full((k, n), np.nan + 0j)
    if k and n:
        _kernel()(M, rhs, want, out, sol)
    return out, (sol if want else None)


def _inverse_block_py(M, rhs, want, out, sol, A, y, perm, spare, lo, hi):
    """Matrices lo … hi − 1 (A, y, perm (the rows' order, carried through :func:`pivot_step` as its b),
    spare: this block's scratch).  LU in place — L's multipliers below the diagonal, the pivots'
    reciprocals on it — then the unit vectors and b through both triangles."""
    n = M.shape[1]
    for k in range(lo, hi):
        finite = True
        for i in range(n):
            perm[i] = i
            for j in range(n):
                A[i, j] = M[k, i, j]
                finite = finite and np.isfinite(A[i, j].real) and np.isfinite(A[i, j].imag)
        if not finite:
            continue
        ok = True
        for c in range(n):
            inv = pivoting(A, perm, spare, y, y, c, c, 0)
            if inv == 0:
                ok = False
                break
            for i in range(c + 1, n):
                f = A[i, c] * inv
                A[i, c] = f
                for j in range(c + 1, n):
                    A[i, j] -= f * A[c, j]
        if not ok:
            continue
        s = 0.0
        for col in range(n + 1 if want else n):         # the unit vectors, then b
            for i in range(n):
                r = int(perm[i].real)
                y[i] = rhs[k, r] if col == n else (1.0 if r == col else 0.0)
            for i in range(n):
                for j in range(i):
                    y[i] -= A[i, j] * y[j]
            for i in range(n - 1, -1, -1):
                t = y[i]
                for j in range(i + 1, n):
                    t -= A[i, j] * y[j]
                y[i] = t * A[i, i]
            if col == n:
                for i in range(n):
                    sol[k, i] = y[i]
            else:
                for i in range(n):
                    s += y[i].real ** 2 + y[i].imag ** 2
        out[k] = np.sqrt(s) if np.isfinite(s) else np.inf


def _inverse_kernel_py(M, rhs, want, out, sol):
    """Every matrix of M, in parallel over blocks of 64 (one scratch each)."""
    n = M.shape[1]
    for b in _prange((len(M) + 63) // 64):
        A, y = np.empty((n, n), np.complex128), np.empty(n, np.complex128)
        perm, spare = np.empty(n, np.complex128), np.empty(n, np.complex128)
        _inverse_block(M, rhs, want, out, sol, A, y, perm, spare, 64 * b, min(64 * b + 64, len(M)))


_prange = range
_inverse_block = None
_KERNEL: list = []
_LOCK = threading.Lock()


def _kernel():
    """The batched kernel, compiled on first use (or loaded from Numba's on-disk cache)."""
    global _prange, _inverse_block
    if not _KERNEL:
        with _LOCK:
            if not _KERNEL:
                import numba
                opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")
                _prange = numba.prange
                bind(numba.njit(inline="always", **opts))
                _inverse_block = numba.njit(**opts)(_inverse_block_py)
                _KERNEL.append(numba.njit(parallel=True, **opts)(_inverse_kernel_py))
    return _KERNEL[0]
