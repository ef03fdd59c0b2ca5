"""Coefficients as polynomials in parameter *atoms*: the form the compiled tracker evaluates.

The coefficients C(p) of a parametrised polynomial system (a mechanism's closure with its actuated values
p) are, for the mechanisms of the package, polynomials in the atoms u(p) — per parameter p_j two atoms
(cos p_j, sin p_j) if it is an angle, else the atom p_j:

    C(p) = Σ_u K[u] · Π_a u_a(p)^Eu[u, a]                       (K (Tu, m, T), Eu (Tu, n_atoms)).

:func:`atom_form` finds K and Eu from the SymPy coefficient expressions (or says the coefficients are
not of this form), :func:`atom_coefficients` evaluates C at parameter sets;
:mod:`linkwork.homotopy.compiled` tracks homotopies written in this form.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
import sympy

from ..errors import InputError

__all__ = ["AtomForm", "atom_form", "atoms_of", "atom_coefficients"]


class AtomForm(NamedTuple):
    """C(p) = Σ_u ``coefficients``[u] · Π_a u_a(p)^``exponents``[u, a]: exponents Eu (Tu, n_atoms),
    coefficients K (Tu, m, T) complex, ``is_angle`` (k,) — atoms (cos p_j, sin p_j) if p_j is an angle,
    else p_j, in parameter order."""

    exponents: np.ndarray
    coefficients: np.ndarray
    is_angle: np.ndarray


def atoms_of(P, is_angle) -> np.ndarray:
    """The atoms u(P) (N, n_atoms) of parameter sets P (N, k): cos p_j, sin p_j for an angle, else p_j."""
    P = np.atleast_2d(np.asarray(P, dtype=complex))
    cols = []
    for j, a in enumerate(np.asarray(is_angle, bool)):
        cols += [np.cos(P[:, j]), np.sin(P[:, j])] if a else [P[:, j]]
    return np.stack(cols, -1) if cols else np.ones((len(P), 0), complex)


def atom_coefficients(form: AtomForm, P) -> np.ndarray:
    """C (N, m, T) = Σ_u K[u] · mon_u(u(P)) at parameter sets P (N, k) (NumPy).

    >>> a = sympy.Symbol("a", real=True)
    >>> form = atom_form(np.array([[2 * sympy.cos(a) * sympy.sin(a), sympy.cos(2 * a)]], dtype=object), [a], [True])
    >>> C = atom_coefficients(form, [[0.3]])
    >>> bool(np.allclose(C[0, 0], [np.sin(0.6), np.cos(0.6)]))
    True
    """
    A = atoms_of(P, form.is_angle)
    mon = np.prod(A[:, None, :] ** form.exponents[None], -1)                     # (N, Tu)
    return np.einsum("nu,umt->nmt", mon, form.coefficients)


def atom_form(coefficient_exprs, parameters, is_angle):
    """The :class:`AtomForm` of coefficients given as SymPy expressions (m, T) in the ``parameters``
    (symbols; ``is_angle`` (k,) bool), or None when an entry is not a polynomial in the atoms (then the
    callers keep the NumPy path).  Memoised on the expressions.

    >>> a, l = sympy.symbols("a l", real=True)
    >>> f = atom_form(np.array([[l**2, 3 * sympy.cos(a) * l, 1]], dtype=object), [a, l], [True, False])
    >>> f.exponents.tolist(), f.coefficients[:, 0].real.tolist()            # atoms (cos a, sin a, l)
    ([[0, 0, 0], [0, 0, 2], [1, 0, 1]], [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    """
    C = np.asarray(coefficient_exprs, dtype=object)
    if C.ndim != 2:
        raise InputError(f"atom_form: coefficient expressions (m, T) needed, got shape {C.shape}")
    pars = tuple(parameters)
    ang = tuple(bool(v) for v in np.asarray(is_angle, bool).reshape(-1))
    if len(ang) != len(pars):
        raise InputError(f"atom_form: {len(pars)} parameters but {len(ang)} angle flags")
    entries = tuple(sympy.sympify(c, strict=True) for c in C.ravel())
    return _atom_form(entries, C.shape, pars, ang)


@lru_cache(maxsize=64)
def _atom_form(entries, shape, pars, ang):
    gens, repl = [], {}
    for p, a in zip(pars, ang):
        if a:
            c, s = sympy.Dummy(f"c_{p}"), sympy.Dummy(f"s_{p}")
            repl[sympy.cos(p)], repl[sympy.sin(p)] = c, s
            gens += [c, s]
        else:
            gens.append(p)
    angles = {p for p, a in zip(pars, ang) if a}
    terms = {}
    for flat, e in enumerate(entries):
        e = e.xreplace(repl)
        if e.free_symbols & angles:                      # cos(2 a), cos(a + c): expand, try again
            e = sympy.expand_trig(entries[flat]).xreplace(repl)
        if e.free_symbols & angles:
            return None
        if e == 0:
            continue
        try:
            poly = sympy.Poly(sympy.expand(e), *gens) if gens else None
        except sympy.PolynomialError:
            return None
        pairs = poly.terms() if poly is not None else [((), e)]
        for mono, coef in pairs:
            if not coef.is_number:
                return None
            terms.setdefault(tuple(mono), {})[flat] = complex(coef)
    monos = sorted(terms) or [tuple(0 for _ in gens)]
    K = np.zeros((len(monos),) + tuple(shape), complex)
    for u, mono in enumerate(monos):
        for flat, v in terms.get(mono, {}).items():
            K[(u,) + np.unravel_index(flat, shape)] = v
    Eu = np.array(monos, np.int64).reshape(len(monos), len(gens))
    out = AtomForm(Eu, K, np.array(ang, bool))
    for arr in out:                                      # memoised: shared, so read-only
        arr.setflags(write=False)
    return out
