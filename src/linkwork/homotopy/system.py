"""Polynomial systems in monomial form, evaluated in batches: F(x) = C · m(x) and its Jacobian.

A system of m polynomials in n variables is one list of monomials x^E[t] (E: (T, n) integer
exponents, shared by all equations) and a coefficient matrix C (m, T), so that

    F_i(x) = Σ_t C[i, t] · Π_j x_j^E[t, j],
    ∂F_i/∂x_j = Σ_t C[i, t] · E[t, j] · x_j^(E[t, j] − 1) · Π_{k≠j} x_k^E[t, k].

Coefficients may differ per group of paths (C of shape (B, m, T): one system per parameter set,
``group`` naming each path's system), which is how many parameter sets are solved in one batch.
Nothing here knows about mechanisms.

>>> import numpy as np
>>> E = np.array([[2, 0], [0, 2], [0, 0], [1, 0], [0, 1]])          # x², y², 1, x, y
>>> C = np.array([[1, 1, -1, 0, 0], [0, 0, 0, 1, -1]], complex)     # x² + y² − 1, x − y
>>> ps = PolySystem(E, C)
>>> ps.degrees.tolist(), ps.n_vars
([2, 1], 2)
>>> F, J = ps.evaluate(np.array([[0.6, 0.8]], complex))
>>> np.round(F.real, 12).tolist(), J[0].real.tolist()
([[0.0, -0.2]], [[1.2, 1.6], [1.0, -1.0]])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy

from ..errors import InputError

__all__ = ["PolySystem", "monomial_form", "monomials"]


def monomials(E: np.ndarray, x: np.ndarray, derivatives: bool = True):
    """(m (N, T), dm (N, T, n) or None): the monomials x^E[t] of points x (N, n) and their gradients.

    >>> mon, dmon = monomials(np.array([[1, 2]]), np.array([[2.0, 3.0]]))
    >>> mon.tolist(), dmon.tolist()                                      # x y², (y², 2 x y)
    ([[18.0]], [[[9.0, 12.0]]])
    """
    N, n = x.shape
    pw = np.ones((N, n, int(E.max(initial=0)) + 1), dtype=np.result_type(x, float))   # x_j^e by products
    for e in range(1, pw.shape[-1]):
        pw[..., e] = pw[..., e - 1] * x
    j = np.arange(n)
    P = pw[:, j, E]                                                     # (N, T, n): x_j^E[t, j]
    mon = P.prod(-1)
    if not derivatives:
        return mon, None
    ones = np.ones(P.shape[:2] + (1,), P.dtype)
    before = np.cumprod(np.concatenate([ones, P[..., :-1]], -1), -1)             # Π_{k<j} x_k^E[t, k]
    after = np.cumprod(np.concatenate([ones, P[..., :0:-1]], -1), -1)[..., ::-1]  # Π_{k>j} x_k^E[t, k]
    dmon = E * pw[:, j, np.maximum(E - 1, 0)] * before * after
    return mon, dmon


@dataclass(frozen=True, eq=False)
class PolySystem:
    """Polynomials F(x) = C · x^E: ``exponents`` E (T, n), ``coefficients`` C (m, T) or (B, m, T).

    ``degrees`` (m,) are the total degrees (the largest |E[t]| over the terms an equation uses in
    any group)."""

    exponents: np.ndarray
    coefficients: np.ndarray

    def __post_init__(self):
        E = np.asarray(self.exponents, dtype=np.int64)
        C = np.asarray(self.coefficients, dtype=complex)
        if C.ndim == 2:
            C = C[None]
        if E.ndim != 2 or C.ndim != 3 or C.shape[-1] != E.shape[0]:
            raise InputError(f"PolySystem: exponents (T, n) and coefficients (m, T) or (B, m, T) needed, "
                             f"got {E.shape} and {np.shape(self.coefficients)}")
        if np.any(E < 0):
            raise InputError("PolySystem: exponents must be non-negative")
        object.__setattr__(self, "exponents", E)
        object.__setattr__(self, "coefficients", C)

    @property
    def n_vars(self) -> int:
        return self.exponents.shape[1]

    @property
    def n_eqs(self) -> int:
        return self.coefficients.shape[1]

    @property
    def n_groups(self) -> int:
        return self.coefficients.shape[0]

    @property
    def degrees(self) -> np.ndarray:
        used = np.any(self.coefficients != 0, axis=0)                   # (m, T)
        tdeg = self.exponents.sum(1)
        return np.array([tdeg[u].max() if u.any() else 0 for u in used], dtype=np.int64)

    def evaluate(self, x, group=None, jacobian: bool = True):
        """(F (N, m), J (N, m, n) or None) at points x (N, n); ``group`` (N,) picks each point's
        coefficient set (default: group 0 for all)."""
        x = np.asarray(x, dtype=complex)
        mon, dmon = monomials(self.exponents, x, jacobian)
        if self.n_groups == 1 or group is None:
            C = self.coefficients[0]
            F = mon @ C.T
            J = np.matmul(C, dmon) if jacobian else None
        else:                                   # one product per coefficient set (no (N, m, T) gather)
            group = np.asarray(group)
            F = np.empty((len(x), self.n_eqs), complex)
            J = np.empty((len(x), self.n_eqs, self.n_vars), complex) if jacobian else None
            for b in np.unique(group):
                at = group == b
                F[at] = mon[at] @ self.coefficients[b].T
                if jacobian:
                    J[at] = np.matmul(self.coefficients[b], dmon[at])
        return F, J

    def group(self, b: int) -> "PolySystem":
        """The system of group ``b`` alone."""
        return PolySystem(self.exponents, self.coefficients[b])


def monomial_form(equations, variables):
    """(E (T, n) int, coefficients (m, T) SymPy objects): polynomial ``equations`` in ``variables``
    (SymPy), their coefficients left as expressions in any other symbols (the parameters).

    >>> x, y, a = sympy.symbols("x y a")
    >>> E, C = monomial_form([x**2 + a*y - 1, x - y], [x, y])
    >>> E.tolist(), C.tolist()
    ([[2, 0], [1, 0], [0, 1], [0, 0]], [[1, 0, a, -1], [0, 1, -1, 0]])
    """
    polys = [sympy.Poly(sympy.expand(e), *variables) for e in equations]
    terms, index = [], {}
    for p in polys:
        for mono in p.monoms():
            if mono not in index:
                index[mono] = len(terms)
                terms.append(mono)
    order = sorted(range(len(terms)), key=lambda t: (-sum(terms[t]), [-e for e in terms[t]]))
    pos = {terms[t]: k for k, t in enumerate(order)}
    C = np.full((len(polys), len(terms)), sympy.Integer(0), dtype=object)
    for i, p in enumerate(polys):
        for mono, coef in zip(p.monoms(), p.coeffs()):
            C[i, pos[mono]] = coef
    E = np.array([terms[t] for t in order], dtype=np.int64).reshape(len(terms), len(variables))
    return E, C
