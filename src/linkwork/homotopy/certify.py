"""Smale's α-test for a square polynomial system, with the Shub–Smale bound on γ.

For F: ℂⁿ → ℂⁿ and a point x with DF(x) invertible (Smale 1986; Blum, Cucker, Shub & Smale,
*Complexity and Real Computation*, 1998, ch. 8; Hauenstein & Sottile, *alphaCertified*, ACM TOMS 2012):

    β(F, x) = ‖DF(x)⁻¹ F(x)‖                           (the Newton step),
    γ(F, x) = sup_{k≥2} ‖DF(x)⁻¹ D^kF(x) / k!‖^{1/(k−1)},
    α(F, x) = β · γ.

If α < α₀ = (13 − 3√17)/4 ≈ 0.1577, x is an approximate zero: Newton's iterates from x converge
quadratically to a zero ξ with ‖x − ξ‖ ≤ 2β.  γ is not computed but bounded above by the
polynomial bound of Shub & Smale (*Complexity of Bézout's theorem I*, 1993):

    γ(F, x) ≤ μ(F, x) · D^{3/2} / (2 ‖x‖₁),   ‖x‖₁ = √(1 + ‖x‖²),   D = max d_i,
    μ(F, x) = max(1, ‖F‖ · ‖DF(x)⁻¹ · diag(√d_i ‖x‖₁^{d_i − 1})‖),

applied to F̂ (each equation divided by its Bombieri–Weyl norm: the same zeros, β and Newton iterates,
a smaller bound — :func:`condition_number`),

with ‖F‖ the Bombieri–Weyl norm, ‖F_i‖² = Σ_α |c_α|² α! (d_i − |α|)! / d_i!.  A larger γ only makes
the test stricter, so "certified" stays true with the bound.

Real solutions: for a system with real coefficients, a test passed at a *real* point x means ξ is
real (Newton's iterates from a real point stay real), so real solutions are tested at Re(x).
Limits: the arithmetic is floating point (complex128), not interval or exact rational arithmetic as in
alphaCertified — the test is a strong numerical certificate, not a computer proof.  A point whose μ exceeds
:data:`MU_MAX` = 10⁻³/ε (4.5·10¹²) is not certified: there DF⁻¹ is not resolved in double precision at
all, and β — the Newton step of a residual that is itself rounding — means nothing (an exact double root
of a 4-bar's change point, where F(x) rounded to 10⁻³², had β = 10⁻³², μ = 7·10¹⁶, α = 5·10⁻¹⁶).
Carrying F(x)'s rounding through DF⁻¹ (|δF_i| ≤ (T_i + d_i) ε ‖F_i‖ ‖x‖₁^{d_i} for T_i terms,
Kostlan's bound with |c|; μ (T + D) ε ‖x‖₁ added to β) would be the rigorous form; with it, no point with
μ above ≈ (2α₀ / ((T + D) ε D^{3/2}))^{1/2} can pass — and the Stewart–Gough SS form's large postures
(‖x‖ ≈ 200, μ ≈ 2·10⁷; 600 of 12,000 solutions) would lose their certificates (one ulp of rounding, T + D
replaced by 1, already takes all 600 above α₀).  Certifying those needs the α-test in double-double
arithmetic (not done: see docs/homotopy.md).

>>> import numpy as np
>>> from linkwork.homotopy.system import PolySystem
>>> F = PolySystem(np.array([[2], [0]]), np.array([[1.0, -4.0]]))        # x² − 4
>>> a = alpha_test(F, np.array([[2.0 + 1e-9], [2.5]]))
>>> a["certified"].tolist(), bool(a["beta"][0] < 1e-8)
([True, False], True)
"""

from __future__ import annotations

from math import factorial, sqrt

import numpy as np

from .evaluation import system_eval
from .system import PolySystem
from .elimination import inverse_norms_compiled

__all__ = ["ALPHA_0", "MU_MAX", "alpha_test", "bombieri_weyl_norm", "bombieri_weyl_table", "condition_number",
           "group_degrees", "inverse_norms"]

#: Smale's constant: α < ALPHA_0 makes x an approximate zero
ALPHA_0 = (13.0 - 3.0 * sqrt(17.0)) / 4.0
#: a larger μ is not resolved in double precision: no certificate there (see the module)
MU_MAX = 1e-3 / float(np.finfo(float).eps)


def group_degrees(F: PolySystem) -> np.ndarray:
    """(B, m): the total degree of each equation in each coefficient group (its own nonzero terms)."""
    tdeg = F.exponents.sum(1)
    return np.where(F.coefficients != 0, tdeg[None, None, :], 0).max(-1).astype(np.int64)


def bombieri_weyl_table(F: PolySystem) -> np.ndarray:
    """‖F_i‖ (B, m): the Bombieri–Weyl norm of each equation of each group, on that group's own degrees."""
    E, C, d = F.exponents, F.coefficients, group_degrees(F)
    table = np.array([float(factorial(k)) for k in range(max(int(d.max(initial=0)), int(E.max(initial=0))) + 1)])
    size = E.sum(1)                                                      # |α| per term
    rest = d[..., None] - size                                           # d_i − |α| (B, m, T); < 0: not in F_i
    w = table[E].prod(1) * np.where(rest >= 0, table[np.maximum(rest, 0)], 0.0) / table[d][..., None]
    return np.sqrt(np.sum(np.abs(C) ** 2 * w, axis=-1))


def bombieri_weyl_rows(F: PolySystem) -> np.ndarray:
    """‖F_i‖ (m,): the Bombieri–Weyl norm of each equation of group 0 (see :func:`bombieri_weyl_norm`)."""
    return bombieri_weyl_table(PolySystem(F.exponents, F.coefficients[0]))[0]


def bombieri_weyl_norm(F: PolySystem) -> float:
    """‖F‖ = √(Σ_i Σ_α |c_iα|² α! (d_i − |α|)! / d_i!) of group 0 of ``F``.

    >>> F = PolySystem(np.array([[2, 0], [1, 1], [0, 0]]), np.array([[1.0, 2.0, -1.0]]))  # x² + 2xy − 1
    >>> round(bombieri_weyl_norm(F) ** 2, 12)                        # 1 + 4·(1!1!0!/2!) + 1·(2!/2!)
    4.0
    """
    return sqrt(float(np.sum(bombieri_weyl_rows(F) ** 2)))


def condition_number(F: PolySystem, x, J=None, group=None) -> np.ndarray:
    """μ(F̂, x) = max(1, ‖F̂‖ ‖DF̂(x)⁻¹ diag(√d_i ‖x‖₁^{d_i−1})‖) (k,) at points x (k, n): Shub & Smale's
    normalised condition number of F̂, the system with each equation divided by its Bombieri–Weyl norm
    (F̂_i = F_i / ‖F_i‖, so ‖F̂‖ = √n; the same zeros and the same Newton iterates as F), ∞ where DF is
    singular.  It does not change when an equation or the unknowns' units are scaled, and 1/μ measures
    the distance to the nearest system with a singular zero (the condition number theorem), so it is the
    scale-free test of "singular": a large solution (‖x‖ ≫ 1) is not called singular merely because DF's
    entries grow like ‖x‖^(d−1).  ``J`` (k, n, n): DF at x, if the caller has it; ``group`` (k,): each
    point's coefficient set (default 0), with that set's own degrees and norms.

    >>> F = PolySystem(np.array([[2], [0]]), np.array([[1.0, -4.0]]))        # x² − 4
    >>> bool(condition_number(F, np.array([[2.0]]))[0] < 10), bool(condition_number(F, np.array([[0.0]]))[0] > 1e12)
    (True, True)
    """
    S, good, _ = _scaled_jacobian(F, x, J, group)
    if not len(S):
        return np.zeros(0)
    sv = np.full(S.shape[:2], np.nan)
    if good.any():
        sv[good] = np.linalg.svd(S[good], compute_uv=False)       # S = (DF⁻¹ diag(scaling))⁻¹
    ok = good & (sv[:, -1] > 1e-15 * np.maximum(sv[:, 0], 1e-300))
    with np.errstate(divide="ignore", invalid="ignore"):
        return _mu(F, ok, 1.0 / sv[:, -1])                            # ‖DF⁻¹ diag(scaling)‖₂ = 1/σ_min


def _scaled_jacobian(F: PolySystem, x, J, group):
    """(S (k, n, n) = diag(scaling)⁻¹ DF at points x, finite (k,), scaling (k, n)) — the matrix whose
    inverse's norm is μ / ‖F̂‖."""
    x = np.atleast_2d(np.asarray(x, dtype=complex))
    g = np.zeros(len(x), np.int64) if group is None else np.asarray(group, np.int64)
    J = system_eval(F, x, g)[1] if J is None else J
    if not len(x):
        return np.zeros((0, F.n_vars, F.n_vars), complex), np.zeros(0, bool), np.zeros((0, F.n_vars))
    d = group_degrees(F).astype(float)[g]                                 # (k, n)
    n1 = np.sqrt(1.0 + np.linalg.norm(x, axis=1) ** 2)
    scaling = np.sqrt(d) * n1[:, None] ** (d - 1.0) * bombieri_weyl_table(F)[g]   # (k, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        S = J / scaling[:, :, None]                                   # diag(scaling)⁻¹ DF
    return S, np.isfinite(S).all((1, 2)), scaling


def _mu(F: PolySystem, ok, op) -> np.ndarray:
    """μ = max(1, √n ‖S⁻¹‖) where ``ok``, else ∞."""
    with np.errstate(invalid="ignore"):
        return np.where(ok, np.maximum(1.0, sqrt(F.n_eqs) * np.where(ok, op, 1.0)), np.inf)


def inverse_norms(M) -> np.ndarray:
    """‖M⁻¹‖_F (k,) of matrices M (k, n, n) — an upper bound of ‖M⁻¹‖₂, at most √n larger, from one LU per
    matrix (:func:`~linkwork.homotopy.elimination.inverse_norms_compiled`: a third of an SVD); ∞ where M is
    not finite or exactly singular.

    >>> inverse_norms(np.array([np.diag([2.0, 4.0])])).tolist()
    [0.5590169943749475]
    """
    return inverse_norms_compiled(np.asarray(M))[0]


def alpha_test(F: PolySystem, x, group=None, values=None) -> dict:
    """Smale's α-test at points x (k, n) of the square system ``F`` (point i of coefficient set
    ``group[i]``, default 0): a dict of arrays ``alpha``, ``beta``, ``gamma`` (the upper bound), ``mu``
    (an upper bound of :func:`condition_number`: its Frobenius form ‖S⁻¹‖_F where that already certifies,
    else the exact value), ``certified`` (α < ALPHA_0 and μ ≤ MU_MAX — the same verdict as with the exact μ), ``radius``
    (2β: the zero lies within it) and ``residual`` (‖F(x)‖∞).  β and the bound of μ come from one LU of
    S = diag(scaling)⁻¹ DF per point (S y = F / scaling is DF y = F).  ``values`` (F(x), DF(x)) if already
    evaluated."""
    x = np.atleast_2d(np.asarray(x, dtype=complex))
    g = np.zeros(len(x), np.int64) if group is None else np.asarray(group, np.int64)
    f, J = system_eval(F, x, g) if values is None else values
    D = group_degrees(F).max(1).astype(float)[g]
    S, good, scaling = _scaled_jacobian(F, x, J, g)
    with np.errstate(divide="ignore", invalid="ignore"):
        op, step = inverse_norms_compiled(S, f / scaling)
    beta = np.linalg.norm(step, axis=1)
    n1 = np.sqrt(1.0 + np.linalg.norm(x, axis=1) ** 2)
    mu = _mu(F, good & np.isfinite(op), op)                           # an upper bound: ‖S⁻¹‖_F ≥ ‖S⁻¹‖₂
    with np.errstate(invalid="ignore"):
        exact = ~(np.isfinite(beta * mu) & (beta * mu * D ** 1.5 / (2.0 * n1) < ALPHA_0) & (mu <= MU_MAX))
    if exact.any():                                                   # the bound did not certify: the SVD's μ
        mu[exact] = condition_number(F, x[exact], J[exact], g[exact])
    gamma = mu * D ** 1.5 / (2.0 * n1)
    with np.errstate(invalid="ignore"):
        alpha = beta * gamma
    ok = np.isfinite(alpha) & (alpha < ALPHA_0) & (mu <= MU_MAX)      # beyond MU_MAX: not resolved (module)
    return {"alpha": alpha, "beta": beta, "gamma": gamma, "mu": mu, "certified": ok, "radius": 2.0 * beta,
            "residual": np.abs(f).max(1, initial=0)}
