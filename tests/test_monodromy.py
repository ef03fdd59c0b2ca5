"""Monodromy start sets (linkwork.homotopy.monodromy) against the total-degree homotopy and known counts."""

import numpy as np
import pytest

from linkwork.errors import ConvergenceError, InputError
from linkwork.homotopy import PolySystem, solve_polynomials
from linkwork.homotopy.monodromy import monodromy_solve, seed_point, start_set_by_monodromy
from linkwork.homotopy.parameter import ParameterFamily, track_parameters


def _same_sets(a, b, tol=1e-8):
    d = np.linalg.norm(a[:, None] - b[None], axis=-1)
    return len(a) == len(b) and bool((d.min(1) < tol).all() and (d.min(0) < tol).all())


def dense_family(n, degree, seed):
    """n random dense polynomials of one degree whose constant terms are the parameters p (n,)."""
    from itertools import product
    E = np.array([e for e in product(range(degree + 1), repeat=n) if sum(e) <= degree])
    const = int(np.flatnonzero(E.sum(1) == 0)[0])
    rng = np.random.default_rng(seed)
    C0 = rng.standard_normal((n, len(E))) + 1j * rng.standard_normal((n, len(E)))

    def coeffs(P):
        P = np.atleast_2d(P)
        C = np.repeat(C0[None], len(P), 0)
        C[:, :, const] = P
        return C

    return ParameterFamily(E, coeffs, n), C0[:, const]


@pytest.mark.parametrize("n, degree", [pytest.param(2, 2, marks=pytest.mark.slow), pytest.param(2, 3, marks=pytest.mark.slow),
                                       pytest.param(3, 2, marks=pytest.mark.slow)])
def test_dense_family_reaches_the_bezout_number_and_equals_total_degree(n, degree):
    fam, p = dense_family(n, degree, seed=n * 10 + degree)
    rng = np.random.default_rng(1)
    x0, p0 = seed_point(fam, rng.standard_normal(n) + 1j * rng.standard_normal(n), p)
    assert np.abs(fam.system(p0[None]).evaluate(x0[None])[0]).max() < 1e-10
    res = monodromy_solve(fam, x0, p0, seed=2)
    assert res.stable and res.failed == 0
    ref = solve_polynomials(fam.system(p0[None]))                    # independent: the total-degree homotopy
    assert ref.complete and ref.counts["finite"] == degree ** n
    assert _same_sets(res.solutions, ref.solutions)
    assert res.history[-1] == degree ** n and res.paths > 0


@pytest.mark.slow
def test_classes_keep_one_solution_per_class():
    # x² − p₀ = 0, y² − p₁ = 0: 4 solutions; the key x² … y identifies ±x, so 2 classes (y = ±√p₁)
    E = np.array([[2, 0], [0, 2], [0, 0]])

    def coeffs(P):
        P = np.atleast_2d(P)
        one, zero = np.ones(len(P)), np.zeros(len(P))
        return np.stack([np.stack([one, zero, -P[:, 0]], -1), np.stack([zero, one, -P[:, 1]], -1)], 1)

    fam = ParameterFamily(E, coeffs, 2)
    p0 = np.array([0.7 + 0.2j, -0.4 + 0.9j])
    x0 = np.sqrt(p0)
    res = monodromy_solve(fam, x0, p0, classify=lambda x, p: np.stack([x[:, 0] ** 2, x[:, 1]], -1), seed=3)
    assert res.stable and len(res.solutions) == 2
    assert np.allclose(np.sort_complex(res.solutions[:, 1]), np.sort_complex([np.sqrt(p0[1]), -np.sqrt(p0[1])]))
    full = monodromy_solve(fam, x0, p0, seed=3)
    assert len(full.solutions) == 4


@pytest.mark.slow
def test_start_set_tracks_to_a_real_instance_like_the_total_degree_homotopy():
    fam, p = dense_family(2, 3, seed=5)
    x0, p0 = seed_point(fam, np.array([0.2 + 0.1j, -0.3 + 0.5j]), p)
    st = start_set_by_monodromy(fam, x0, p0, seed=4)
    assert st.counts[0] == 9 and st.counts[2] > 9
    target = np.array([[0.3 + 0.0j, -1.1 + 0.0j]])
    [r] = track_parameters(fam, st, target)
    ref = solve_polynomials(fam.system(target))
    assert r.complete and r.counts["finite"] == 9
    assert _same_sets(r.solutions, ref.solutions)


@pytest.mark.slow
def test_a_start_set_rebased_to_another_point_solves_it_and_is_kept_where_paths_merge():
    from linkwork.homotopy.parameter import rebased
    fam, p = dense_family(2, 3, seed=5)
    x0, p0 = seed_point(fam, np.array([0.2 + 0.1j, -0.3 + 0.5j]), p)
    st = start_set_by_monodromy(fam, x0, p0, seed=4)
    pc = np.array([0.4 + 0.3j, -0.7 + 0.2j])
    moved = rebased(fam, st, pc)
    assert np.array_equal(moved.p_generic, pc) and len(moved.solutions) == 9
    assert _same_sets(moved.solutions, solve_polynomials(fam.system(pc[None])).solutions)
    [r] = track_parameters(fam, moved, np.array([[0.3 + 0.0j, -1.1 + 0.0j]]))          # and it is a start set
    assert r.complete and _same_sets(r.solutions, solve_polynomials(fam.system(np.array([[0.3, -1.1]]))).solutions)
    # x² − p at p = 0: the two start solutions merge into a double root — not a start set; st is kept
    def square(P):
        P = np.atleast_2d(P)
        return np.stack([np.ones(len(P)), -P[:, 0]], -1)[:, None]
    fam1 = ParameterFamily(np.array([[2], [0]]), square, 1)
    st1 = type(st)(np.array([[1.0 + 0j], [-1.0 + 0j]]), np.array([1.0 + 0j]), st.counts)
    assert rebased(fam1, st1, np.array([0.0 + 0j])) is st1


def test_unstable_monodromy_and_bad_seeds_are_errors():
    fam, p = dense_family(2, 2, seed=7)
    x0, p0 = seed_point(fam, np.array([0.1 + 0.3j, 0.4 - 0.2j]), p)
    with pytest.raises(ConvergenceError, match="did not stabilise"):
        start_set_by_monodromy(fam, x0, p0, max_loops=1)
    with pytest.raises(InputError, match="unknowns"):
        monodromy_solve(fam, np.zeros(3), p0)
    # x − 1 = 0 and x − 2 = 0 with no parameter able to reconcile them: no point of the incidence variety
    E = np.array([[1], [0]])
    bad = ParameterFamily(E, lambda P: np.tile(np.array([[[1.0, -1.0], [1.0, -2.0]]], complex), (len(np.atleast_2d(P)), 1, 1)), 1)
    with pytest.raises(ConvergenceError, match="residual"):
        seed_point(bad, np.array([0.5 + 0j]), np.array([1.0 + 0j]))


@pytest.mark.slow
def test_loops_that_lose_paths_are_not_evidence_of_a_complete_count(monkeypatch):
    """A loop whose edges lost paths is no permutation of the known set: it must neither count towards
    stability nor be called clean — with every loop losing its last path, the count never stabilises
    (before, such loops counted as quiet ones, and a 6R closure "stabilised" at 30 of its 32)."""
    import linkwork.homotopy.monodromy as mono
    fam, p = dense_family(2, 2, seed=7)
    x0, p0 = seed_point(fam, np.array([0.1 + 0.3j, 0.4 - 0.2j]), p)
    good = monodromy_solve(fam, x0, p0, seed=3)
    assert good.stable and len(good.solutions) == 4 and good.clean >= 10 and "clean" in repr(good)
    carry = mono._carry

    def lossy(family, sols, a, b, seed, tries=3):
        out, lost, tracked = carry(family, sols, a, b, seed, tries)
        return (out[:-1], lost + 1, tracked) if len(out) > 1 else (out, lost, tracked)

    monkeypatch.setattr(mono, "_carry", lossy)
    res = monodromy_solve(fam, x0, p0, seed=3, max_loops=25)
    assert not res.stable and res.loops == 25 and res.clean < 10          # clean: only while 1 was known
    with pytest.raises(ConvergenceError, match="did not stabilise"):
        start_set_by_monodromy(fam, x0, p0, seed=3, max_loops=12)


def test_a_target_angle_a_whole_turn_away_is_the_same_system_and_gives_the_same_solutions():
    from linkwork.homotopy.parameter import nearest_turns
    from linkwork.loops.polynomial import cached_polynomial_system, parameter_family, start_set
    from linkwork.mechanisms.parallel import four_bar
    ps = cached_polynomial_system(four_bar(4.0, 1.0, 3.0, 3.5).compile())
    fam = parameter_family(ps)
    ang = np.asarray(fam.atoms[2], bool)
    assert ang.any()
    st = start_set(ps)
    P = np.array([[0.7 + 0j] * fam.n_params])
    far = P + 2 * np.pi * np.where(ang, 3, 0)                       # three turns on, lengths unchanged
    near = nearest_turns(fam, st.p_generic, far)
    assert np.all(np.abs((near - st.p_generic).real[:, ang]) <= np.pi + 1e-12)
    assert np.allclose(fam.coefficients(near), fam.coefficients(far), atol=1e-12)
    [a], [b] = track_parameters(fam, st, P), track_parameters(fam, st, far)
    assert a.complete and b.complete and _same_sets(a.solutions, b.solutions, 1e-9)


def test_poly_system_helper_is_consistent():
    fam, p = dense_family(2, 2, seed=11)
    F = fam.system(p[None])
    assert isinstance(F, PolySystem) and F.n_vars == 2
