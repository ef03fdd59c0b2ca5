"""The power-series endgame: singular end points to near full precision, with their multiplicity.

Oracles: closed forms — the roots of (x − 0.7)^k (k = 2, 3, 4: the endgame's errors 6e-13, 2e-10,
1e-7, each root found once with multiplicity k; Newton alone at t = 0 reached 2e-9, 7e-6 and 1e-4 and
split the triple and quadruple roots into 3 and 4 "solutions"), Puiseux samples x(t) = x* + a t^(1/c) for the cycle number, cubics
for the Hermite extrapolation, and the change-point 4-bar (ground 4, crank 2, coupler 3, rocker 3) at
θ2 = π, where coupler and rocker are folded on the ground line (θ4 = π exactly).
"""

from math import comb

import numpy as np
import pytest

from linkwork.homotopy import PolySystem, solve_polynomials
from linkwork.homotopy.endgame import cycle_number, hermite_at_zero
from linkwork.loops.polynomial import homotopy_solve, polynomial_system
from linkwork.mechanisms.parallel import four_bar


def multiple_root_system(k: int, shift: float = 1.0) -> PolySystem:
    """(x − shift)^k = 0, y − 2 = 0."""
    E = np.array([[j, 0] for j in range(k, -1, -1)] + [[0, 1]])
    row = [comb(k, j) * (-shift) ** (k - j) for j in range(k, -1, -1)]
    C = np.array([row + [0.0], [0.0] * k + [-2.0, 1.0]])
    return PolySystem(E, C)


@pytest.mark.parametrize("k, accuracy", [(2, 1e-11), (3, 2e-9), (4, 1e-6)])
def test_a_k_fold_root_is_found_once_to_near_full_precision(k, accuracy):
    r = solve_polynomials(multiple_root_system(k, 0.7))
    assert r.counts["finite"] == 1 and r.multiplicity.tolist() == [k]
    assert np.abs(r.solutions[0] - [0.7, 2.0]).max() < accuracy
    assert r.singular.tolist() == [True] and not r.certified.any()      # singular: never certified


@pytest.mark.parametrize("c", [1, 2, 3, 5])
def test_cycle_number_from_puiseux_samples(c):
    a = np.array([[0.3 + 0.4j, -1.1]])
    t0, r = 1e-2, 0.25
    x = [np.array([[1.0, 2.0]]) + a * (t0 * r**k) ** (1 / c) * (1 + 0.1 * (t0 * r**k) ** (1 / c)) for k in range(3)]
    assert cycle_number(*x, r, 8).tolist() == [c]


def test_hermite_extrapolation_is_exact_for_cubics_and_fourth_order_otherwise():
    rng = np.random.default_rng(3)
    p = rng.standard_normal((4, 4))                                    # 4 random cubics, value at 0 is p[:, 0]
    f = lambda s: p @ s ** np.arange(4)
    df = lambda s: p[:, 1:] @ (np.arange(1, 4) * s ** np.arange(3))
    for s0, s1 in ((0.5, 0.25), (0.1, 0.03)):
        est = hermite_at_zero(np.full(4, s0), f(s0)[:, None], df(s0)[:, None], np.full(4, s1), f(s1)[:, None],
                              df(s1)[:, None])
        assert np.allclose(est[:, 0], p[:, 0], atol=1e-12)
    g, dg = np.exp, np.exp                                             # e^s: error ~ s0² s1² / 24
    errs = [abs(hermite_at_zero(np.array([h]), np.array([[g(h)]]), np.array([[dg(h)]]), np.array([h / 2]),
                                np.array([[g(h / 2)]]), np.array([[dg(h / 2)]]))[0, 0] - 1.0) for h in (0.2, 0.1)]
    assert 10 < errs[0] / errs[1] < 22                                 # ≈ 2⁴


def test_the_change_point_four_bar_folds_once_exactly():
    ps = polynomial_system(four_bar(4.0, 2.0, 3.0, 3.0).compile())
    r, q = homotopy_solve(ps, {"theta2": np.pi})
    assert r.counts["finite"] == 1 and r.multiplicity.tolist() == [2] and r.counts["singular"] == 1
    assert r.counts["certified_all"] == 0 and r.counts["path_jumps"] == 0 and r.complete     # F rounds to 1e-32 there
    th4 = q[0, list(ps.loop_model.q_names).index("theta4")]
    assert abs(np.sin(th4)) < 1e-10 and np.cos(th4) < 0                             # θ4 = π
    r2, q2 = homotopy_solve(ps, {"theta2": np.pi - 1e-3})                # beside it: two regular assemblies
    assert r2.counts["finite"] == 2 and r2.counts["certified"] == 2 and r2.counts["singular"] == 0
