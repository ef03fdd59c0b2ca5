"""Gaussian elimination with partial pivoting for the compiled tracker: x = A⁻¹ b (and y = A⁻¹ c).

Plain Python, compiled by :mod:`linkwork.homotopy.compiled` (inlined into its kernels): one elimination
for two right-hand sides (the corrector's Newton step and the next predictor's velocity).  An exactly zero
pivot gives NaN (the caller then rejects the step).  A, b and c are overwritten.

>>> import numpy as np
>>> A = np.array([[2.0, 1.0], [4.0, 3.0]], complex); b = np.array([1.0, 2.0], complex); c = b.copy()
>>> x, y = np.zeros(2, complex), np.zeros(2, complex)
>>> gauss_solve(A.copy(), b.copy(), x, c, y, True); (np.round(x.real, 12) + 0.0).tolist(), bool(np.allclose(x, y))
([0.5, 0.0], True)
"""

from __future__ import annotations

import numpy as np

__all__ = ["gauss_solve"]


def gauss_solve(A, b, x, c, y, two):
    """x = A⁻¹ b (and y = A⁻¹ c when ``two``) by Gaussian elimination with partial pivoting (A, b, c
    overwritten); NaN if a pivot is 0."""
    n = A.shape[0]
    for k in range(n):
        p, big = k, abs(A[k, k].real) + abs(A[k, k].imag)
        for i in range(k + 1, n):
            v = abs(A[i, k].real) + abs(A[i, k].imag)
            if v > big:
                p, big = i, v
        if big == 0.0:
            for i in range(n):
                x[i] = np.nan
                y[i] = np.nan
            return
        if p != k:
            for j in range(k, n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            b[k], b[p] = b[p], b[k]
            c[k], c[p] = c[p], c[k]
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            if f != 0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
                if two:
                    c[i] -= f * c[k]
    for i in range(n - 1, -1, -1):
        s, r = b[i], c[i]
        for j in range(i + 1, n):
            s -= A[i, j] * x[j]
            if two:
                r -= A[i, j] * y[j]
        x[i] = s / A[i, i]
        if two:
            y[i] = r / A[i, i]
