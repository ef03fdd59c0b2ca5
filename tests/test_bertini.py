"""linkwork's homotopy counts against an independent solver: Bertini 2 (the ``bertini`` package on PyPI,
its Python bindings), on the polynomial systems linkwork derives (linkwork.loops.polynomial).

The SymPy equations of :func:`polynomial_system`, with the actuated values substituted as numbers, are
built as Bertini function trees (``Variable``, ``Float`` nodes, ``+ * **``: no text is parsed or evaluated)
and solved by Bertini's total-degree zero-dimensional algorithm (power-series endgame, double precision).
Bertini returns every path's endpoint in homogeneous coordinates z = (z₀, z₀ x); its per-path metadata
has no Python converter in bertini 2.0.0, so a finite solution here is an endpoint x = z[1:] / z₀ whose
residual is below RES_TOL (the rows are in length² units: relative to L²).  Paths at infinity end with
z₀/|z| ~ 1e-6 and residuals ~1e4 or more, so the cut is wide.

Bertini is a test dependency (the ``test`` extra): it is imported, never skipped, so a missing package
fails the run instead of hiding it.
"""

import time

import bertini
import numpy as np
import pytest
import sympy

from linkwork.loops.polynomial import homotopy_solve, polynomial_system
from linkwork.mechanisms.parallel import four_bar, planar_3rpr, slider_crank, three_rps_ss

BASE = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.9]]
PLATFORM = [[0.0, 0.0], [0.4, 0.0], [0.2, 0.3]]
RES_TOL = 1e-8          # × L²: a finite endpoint satisfies the closure
MATCH_TOL = 1e-8        # the variables (cos, sin, d = q/L) are dimensionless
REAL_TOL = 1e-8


def bertini_system(ps, values):
    """The Bertini System of ps.equations at actuated ``values`` (ps.parameters order): each equation
    expanded as a polynomial in ps.variables, Σ_α c_α Π v_i^α_i, built from Bertini nodes."""
    subs = {p: sympy.Float(float(v), 30) for p, v in zip(ps.parameters, values)}
    v_B = [bertini.Variable(f"x{i}") for i in range(len(ps.variables))]
    system = bertini.System()
    for eq in ps.equations:
        f = None
        for alpha, c in sympy.Poly(sympy.expand(eq.xreplace(subs)), *ps.variables).terms():
            term = bertini.function_tree.symbol.Float(repr(float(c)))
            for v, k in zip(v_B, alpha):
                if k:
                    term = term * v ** k
            f = term if f is None else f + term
        system.add_function(f)
    group = bertini.VariableGroup()
    for v in v_B:
        group.append(v)
    system.add_variable_group(group)
    return system


def bertini_finite_solutions(ps, values):
    """(finite solutions x (k, n), number of paths): Bertini's total-degree solve, endpoints dehomogenized
    (z₀ first) and kept when |F(x)| < RES_TOL · L²; equal endpoints are merged."""
    algo = bertini.nag_algorithm.ZeroDimPowerSeriesDoublePrecisionTotalDegree(bertini_system(ps, values))
    algo.solve()
    Z = np.array([np.asarray(z) for z in algo.solutions()])
    with np.errstate(divide="ignore", invalid="ignore"):
        X = Z[:, 1:] / Z[:, :1]
    ok = np.all(np.isfinite(X), axis=1)
    F, _ = ps.evaluate(np.where(ok[:, None], X, 0), values)
    ok &= np.abs(F).max(1) < RES_TOL * ps.loop_model.scale ** 2
    keep = []
    for x in X[ok]:
        if all(np.abs(x - y).max() > 1e-6 for y in keep):
            keep.append(x)
    return np.array(keep).reshape(-1, len(ps.variables)), len(Z)


def matched(A, B, tol):
    """Every row of A has a row of B within tol (max norm), one to one."""
    left = list(range(len(B)))
    for a in A:
        d = [np.abs(a - B[j]).max() for j in left]
        if not d or min(d) > tol:
            return False
        left.pop(int(np.argmin(d)))
    return True


def planar_3rpr_case():
    m = planar_3rpr(BASE, PLATFORM)
    return m, {k: float(v) for k, v in m.home.items()}


CASES = {
    "four_bar": (lambda: (four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": 0.5}), 4, 2),
    "four_bar_mm": (lambda: (four_bar(4000.0, 1000.0, 3000.0, 3500.0), {"theta2": 2.0}), 4, 2),
    "slider_crank": (lambda: (slider_crank(1.0, 3.0, 0.3), {"theta": 0.7}), 2, 2),
    "planar_3rpr": (planar_3rpr_case, 256, 6),
    "three_rps_ss": (lambda: (three_rps_ss(0.7, 1.0), {"l1": 1.2, "l2": 1.0, "l3": 0.8}), 64, 16),
}
SLOW = {"planar_3rpr", "three_rps_ss", "four_bar_mm"}     # Bertini: 1–13 s (random starts); mm: up to 2 s


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in CASES])
def test_bertini_finds_linkworks_solutions(name):
    make, paths, finite = CASES[name]
    m, actuated = make()
    lm = m.compile()
    ps = polynomial_system(lm)
    values = lm.actuated_values(actuated, "actuated")
    t0 = time.perf_counter()
    X_B, n_paths = bertini_finite_solutions(ps, values)
    t_B = time.perf_counter() - t0
    r, _ = homotopy_solve(ps, actuated)
    assert n_paths == paths == r.counts["paths"]                        # both total degree: Π d_i
    assert r.complete and r.counts["finite"] == finite
    assert len(X_B) == finite, f"Bertini: {len(X_B)} finite solutions in {t_B:.2f} s, linkwork {finite}"
    X_L = r.solutions                                                  # linkwork: the distinct finite ones
    assert matched(X_B, X_L, MATCH_TOL) and matched(X_L, X_B, MATCH_TOL)   # the same complex points
    real_B = X_B[np.abs(X_B.imag).max(1) < REAL_TOL].real
    real_L = np.real(r.solutions[r.real])
    assert len(real_B) == r.counts["real"] == len(real_L)
    assert matched(real_B, real_L, MATCH_TOL)


def test_bertini_system_is_ps_equations():
    """The conversion itself: Bertini's values of the built system equal ps.evaluate at random complex x."""
    m = slider_crank(1.0, 3.0, 0.3)
    ps = polynomial_system(m.compile())
    values = np.array([0.7])
    system = bertini_system(ps, values)
    rng = np.random.default_rng(0)
    for _ in range(3):
        x = rng.normal(size=len(ps.variables)) + 1j * rng.normal(size=len(ps.variables))
        F, _ = ps.evaluate(x[None], values)
        assert np.allclose(np.asarray(system.eval(x)), F[0], rtol=0, atol=1e-12)
