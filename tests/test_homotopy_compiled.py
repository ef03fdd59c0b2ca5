"""The compiled path tracker (linkwork.homotopy.compiled) against the NumPy reference loop
(tracker.track on tracker.homotopy_eval / a NumPy parameter evaluator): the same end points, statuses
and steps; H and H_X against the NumPy evaluation, H_t against a central difference; the atom form of a
mechanism's coefficients against PolynomialSystem.coefficients."""

import itertools
from functools import lru_cache

import numpy as np
import pytest
import sympy

from linkwork.errors import InputError
from linkwork.homotopy import PolySystem, solve_polynomials, start_solutions, track_paths
from linkwork.homotopy.atoms import atom_coefficients, atom_form
from linkwork.homotopy.compiled import ENDGAME, FAILED, INFINITY, REACHED, AtomHomotopy, total_degree_homotopy, track_compiled
from linkwork.homotopy.evaluation import system_eval
from linkwork.homotopy.parameter import ParameterFamily, track_parameters
from linkwork.homotopy.solve import square_up_coefficients
from linkwork.homotopy.tracker import homotopy_eval, projective_eval, projective_starts, projective_terms, random_patch, track
from linkwork.loops.polynomial import parameter_family, polynomial_system, start_set
from linkwork.mechanisms.parallel import four_bar, planar_3rpr, slider_crank, three_rps_ss

BASE = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.9]]
PLATFORM = [[0.0, 0.0], [0.4, 0.0], [0.2, 0.3]]
MECHANISMS = {"4-bar": lambda: four_bar(4.0, 1.0, 3.0, 3.5), "slider-crank": lambda: slider_crank(1.0, 3.0, 0.3),
              "3-RPR": lambda: planar_3rpr(BASE, PLATFORM), "3-RPS-SS": lambda: three_rps_ss(0.7, 1.0)}


@lru_cache(maxsize=None)
def closure(name):
    """(mechanism, its PolynomialSystem), derived once per test session."""
    m = MECHANISMS[name]()
    return m, polynomial_system(m.compile())


def dense(n_vars, degree, rng):
    E = np.array([e for e in itertools.product(range(degree + 1), repeat=n_vars) if sum(e) <= degree])
    return PolySystem(E, rng.standard_normal((n_vars, len(E))) + 0j)


def reference_track_paths(F, starts, gamma, group=None, seed=0):
    """The NumPy loop of track_paths as it was: tracker.track on tracker.homotopy_eval."""
    n = F.n_vars
    patch = random_patch(n + 1, seed)
    d = F.degrees.astype(float)
    X = projective_starts(np.asarray(starts, complex), patch)
    g = np.zeros(len(X), np.int64) if group is None else np.asarray(group, np.int64)
    return track(lambda X, t, grp: homotopy_eval(F, d, gamma, patch, X, t, grp), X, g)


def assert_same_tracks(F, starts, gamma, group=None, seed=0, singular_tol=None):
    tr = track_paths(F, starts, gamma, group, seed=seed)
    X, t, status, steps, rejected = reference_track_paths(F, starts, gamma, group, seed)
    assert tr.status.tolist() == status.tolist()
    assert np.all(np.abs(tr.steps - steps) <= 3) and np.all(np.abs(tr.rejected - rejected) <= 3)
    scale = np.linalg.norm(X, axis=1)
    err = np.linalg.norm(tr.X - X, axis=1) / scale
    fin = (status == REACHED) & (np.abs(X[:, 0]) > 1e-3 * scale)
    assert np.all(err[fin] <= (singular_tol or 1e-9)), err[fin].max()
    assert np.allclose(tr.t[status == REACHED], 0.0) and np.allclose(t, tr.t, atol=1e-12)
    return tr


# ----------------------------------------------------------------------------- atoms
@pytest.mark.parametrize("name", list(MECHANISMS))
def test_atom_form_equals_the_mechanisms_coefficients(name):
    _, ps = closure(name)
    fam = parameter_family(ps)
    assert fam.atoms is not None
    rng = np.random.default_rng(3)
    k = len(ps.parameters)
    P = np.concatenate([rng.standard_normal((6, k)) + 1j * rng.standard_normal((6, k)), rng.uniform(0.5, 2, (2, k))])
    C0 = ps.coefficients(P)
    assert np.abs(atom_coefficients(fam.atoms, P) - C0).max() <= 1e-13 * np.abs(C0).max()


def test_atom_form_refuses_what_is_not_polynomial_in_the_atoms():
    a, l = sympy.symbols("a l", real=True)
    for bad in (sympy.sqrt(l), 1 / l, sympy.tan(a), a * sympy.cos(a)):
        assert atom_form(np.array([[bad, 1]], dtype=object), [a, l], [True, False]) is None
    f = atom_form(np.array([[sympy.cos(a + 0.4) * l, sympy.sin(2 * a)]], dtype=object), [a, l], [True, False])
    C = atom_coefficients(f, [[0.3 + 0.2j, 1.7]])
    assert np.allclose(C[0, 0], [np.cos(0.7 + 0.2j) * 1.7, np.sin(0.6 + 0.4j)])


# ----------------------------------------------------------------------------- evaluation
def test_total_degree_evaluation_equals_numpy_and_H_t_a_central_difference():
    rng = np.random.default_rng(7)
    Fs = [dense(3, 2, rng) for _ in range(2)]
    F = PolySystem(Fs[0].exponents, np.stack([f.coefficients[0] for f in Fs]))
    patch, gamma = random_patch(4, 1), np.exp(0.9j)
    hom = total_degree_homotopy(F, gamma, patch)
    X = rng.standard_normal((5, 4)) + 1j * rng.standard_normal((5, 4))
    t, g = rng.uniform(0, 1, 5), np.array([0, 1, 1, 0, 1])
    H, HX, Ht = hom.evaluate(X, t, g)
    H0, HX0, Ht0 = homotopy_eval(F, F.degrees.astype(float), gamma, patch, X, t, g)
    for a, b in ((H, H0), (HX, HX0), (Ht, Ht0)):
        assert np.allclose(a, b, rtol=1e-13, atol=1e-13)
    h = 1e-6
    fd = (hom.evaluate(X, t + h, g)[0] - hom.evaluate(X, t - h, g)[0]) / (2 * h)
    assert np.allclose(Ht, fd, rtol=1e-7, atol=1e-7)


def test_system_eval_equals_numpy_affine_projective_and_per_group():
    rng = np.random.default_rng(11)
    Fs = [dense(3, 3, rng) for _ in range(3)]
    C = np.stack([f.coefficients[0] for f in Fs]) * (1 + 0.5j)
    C[1, 2, :4] = 0.0                                    # a set whose third equation has lower degree terms only
    F = PolySystem(Fs[0].exponents, C)
    x = rng.standard_normal((7, 3)) + 1j * rng.standard_normal((7, 3))
    g = np.array([0, 2, 1, 1, 0, 2, 2])
    f, J = system_eval(F, x, g)
    f0, J0 = F.evaluate(x, g)
    assert np.allclose(f, f0, rtol=1e-13, atol=1e-13) and np.allclose(J, J0, rtol=1e-13, atol=1e-13)
    assert system_eval(F, x, g, jacobian=False)[1] is None
    X = np.concatenate([rng.standard_normal((7, 1)) + 0j, x], 1)
    for a, b in zip(system_eval(F, X, g, projective=True), projective_eval(F, X, g)):
        assert np.allclose(a, b, rtol=1e-13, atol=1e-13)
    G = PolySystem(F.exponents, C[:, :2])                # not square: NumPy's own evaluation
    for a, b in zip(system_eval(G, x[:, :3], g), G.evaluate(x[:, :3], g)):
        assert np.allclose(a, b)


def numpy_parameter_homotopy(fam, Pu, pg, gamma, patch, seed=0):
    """(AtomHomotopy, NumPy evaluate(X, t, g)) of the parameter homotopy of ``fam`` (as track_parameters)."""
    n = fam.exponents.shape[1]
    Cg = fam.coefficients(pg[None])
    d_full = PolySystem(fam.exponents, Cg).degrees
    sq = lambda C: square_up_coefficients(C, d_full, n, seed)  # noqa: E731
    d = PolySystem(fam.exponents, sq(Cg)).degrees
    Csq = sq(fam.coefficients(Pu))
    w = np.abs(Csq).max(-1)
    Eu, K, ang = fam.atoms
    hom = AtomHomotopy(fam.exponents, d, Eu, ang, sq(K)[None], np.zeros(len(Pu), np.int64), Pu, pg, w, gamma, patch)

    def evaluate(X, t, g):
        den = 1.0 + (gamma - 1.0) * t
        s = gamma * t / den
        P = (1 - s)[:, None] * Pu[g] + s[:, None] * pg
        f, J = projective_terms(fam.exponents, d, X, sq(fam.coefficients(P)) / w[g][..., None])[:2]
        H = np.concatenate([f, (X @ patch - 1.0)[:, None]], 1)
        HX = np.concatenate([J, np.broadcast_to(patch, (len(X), 1, len(patch)))], 1)
        return H, HX, None

    return hom, evaluate


def test_parameter_evaluation_equals_numpy_and_H_t_a_central_difference():
    _, ps = closure("3-RPS-SS")
    fam = parameter_family(ps)
    rng = np.random.default_rng(11)
    Pu = rng.uniform(0.8, 1.3, (2, 3)) + 0j
    pg = 1.0 + 0.25 * (rng.standard_normal(3) + 1j * rng.standard_normal(3))
    patch, gamma = random_patch(7, 0), np.exp(2.1j)
    hom, ref = numpy_parameter_homotopy(fam, Pu, pg, gamma, patch)
    X = rng.standard_normal((4, 7)) + 1j * rng.standard_normal((4, 7))
    t, g = np.array([0.0, 0.3, 0.7, 1.0]), np.array([0, 1, 0, 1])
    H, HX, Ht = hom.evaluate(X, t, g)
    H0, HX0, _ = ref(X, t, g)
    assert np.allclose(H, H0, rtol=1e-12, atol=1e-12) and np.allclose(HX, HX0, rtol=1e-12, atol=1e-12)
    h = 1e-5
    fd = (hom.evaluate(X, t + h, g)[0] - hom.evaluate(X, t - h, g)[0]) / (2 * h)
    assert np.abs(Ht - fd).max() <= 1e-7 * max(1.0, np.abs(Ht).max())
    assert np.abs(Ht[:, :3]).min() > 0 and np.all(Ht[:, -1] == 0)          # the leg rows move, the patch not


# ----------------------------------------------------------------------------- tracking
@pytest.mark.parametrize("n, degree", [(2, 2), (2, 3), (3, 2)])
def test_compiled_total_degree_tracks_equal_numpy(n, degree):
    rng = np.random.default_rng(10 * n + degree)
    F = dense(n, degree, rng)
    tr = assert_same_tracks(F, start_solutions(F.degrees), np.exp(2.3j), seed=3)
    assert np.all(tr.status == REACHED)
    assert solve_polynomials(F, seed=3).counts["finite"] == degree ** n          # Bézout


def test_compiled_tracks_to_infinity_like_numpy():
    F = PolySystem(np.array([[1, 1], [1, 0], [0, 0]]), np.array([[1, 0, -1], [1, 1, -2]], complex))
    tr = assert_same_tracks(F, start_solutions(F.degrees), np.exp(0.4j))
    assert np.sum(tr.status == INFINITY) + np.sum(np.abs(tr.X[:, 0]) < 1e-6) >= 3


def test_compiled_double_root_like_numpy():
    # (x − 1)² = 0, y − 2 = 0: both paths end at the double root; near it the last steps depend on the
    # rounding (the Jacobian is singular there), so both trackers stop in the end zone, not step for step
    F = PolySystem(np.array([[2, 0], [1, 0], [0, 1], [0, 0]]), np.array([[1, -2, 0, 1], [0, 0, 1, -2]], complex))
    S = start_solutions(F.degrees)
    tr = track_paths(F, S, np.exp(1.3j))
    X, t, status, _, _ = reference_track_paths(F, S, np.exp(1.3j))
    for st_, tt, x in ((tr.status, tr.t, tr.x), (status, t, X[:, 1:] / X[:, :1])):
        assert set(st_.tolist()) <= {REACHED, ENDGAME} and np.all(tt < 1e-3)
        assert np.allclose(x, [[1, 2], [1, 2]], atol=1e-5)
    r = solve_polynomials(F)
    assert r.counts["finite"] == 1 and r.multiplicity.tolist() == [2] and r.singular.tolist() == [True]


def test_compiled_groups_equal_numpy_and_one_by_one():
    rng = np.random.default_rng(5)
    Fs = [dense(2, 2, rng) for _ in range(3)]
    F = PolySystem(Fs[0].exponents, np.stack([f.coefficients[0] for f in Fs]))
    S = start_solutions(F.degrees)
    tr = assert_same_tracks(F, np.tile(S, (3, 1)), np.exp(0.8j), np.repeat(np.arange(3), 4))
    for b, f in enumerate(Fs):
        one = track_paths(f, S, np.exp(0.8j))
        assert np.allclose(one.X, tr.X[4 * b:4 * b + 4], atol=1e-12)


def test_compiled_parameter_tracks_equal_numpy_for_the_4_bar():
    _, ps = closure("4-bar")
    fam, st = parameter_family(ps), start_set(ps)
    Pu = np.array([[0.3], [2.5], [-1.0]], complex)
    patch, gamma = random_patch(5, 0), np.exp(1.1j)
    hom, ref = numpy_parameter_homotopy(fam, Pu, st.p_generic, gamma, patch)
    X0 = np.tile(projective_starts(st.solutions, patch), (3, 1))
    g = np.repeat(np.arange(3), len(st.solutions))
    X, t, status, steps, rej = track_compiled(hom, X0, g)

    def ev(X, t, grp):                                   # H_t by a central difference, as parameter.py does
        h = 1e-6
        H, HX, _ = ref(X, t, grp)
        return H, HX, (ref(X, t + h, grp)[0] - ref(X, t - h, grp)[0]) / (2 * h)

    Xr, tr_, sr, stepr, _ = track(ev, X0, g)
    assert status.tolist() == sr.tolist() == [REACHED] * 6
    assert np.all(np.abs(steps - stepr) <= 3)
    assert np.all(np.linalg.norm(X - Xr, axis=1) <= 1e-9 * np.linalg.norm(Xr, axis=1))


def test_the_estimate_corrector_is_the_numpy_rule_saves_corrections_and_ends_on_the_same_points():
    # tracker eq. (2): a later correction whose bound ‖ΔX_k‖ θ/(1 − θ) is below tol also ends them
    _, ps = closure("3-RPS-SS")
    fam, st = parameter_family(ps), start_set(ps)
    Pu = np.array([[1.2, 1.0, 0.8], [1.05, 0.9, 1.1]], complex)
    patch, gamma = random_patch(len(fam.exponents[0]) + 1, 2), np.exp(0.9j)
    hom, ref = numpy_parameter_homotopy(fam, Pu, st.p_generic, gamma, patch)
    X0 = np.tile(projective_starts(st.solutions, patch), (2, 1))
    g = np.repeat(np.arange(2), len(st.solutions))
    seen = {"strict": 0, "estimate": 0}
    out = {}
    for rule in seen:
        def ev(X, t, grp, rule=rule):
            seen[rule] += len(X)
            return hom.evaluate(X, t, grp, generated=False)
        out[rule] = track(ev, X0, g, first_step=0.5, max_step=1.0, corrector=rule)
        X, t, status, steps, rej = track_compiled(hom, X0, g, first_step=0.5, max_step=1.0, corrector=rule)
        assert status.tolist() == out[rule][2].tolist() == [REACHED] * len(X0)
        assert np.all(np.abs(steps - out[rule][3]) <= 3)
        assert np.all(np.linalg.norm(X - out[rule][0], axis=1) <= 1e-7 * np.linalg.norm(X, axis=1))
    assert seen["estimate"] < 0.95 * seen["strict"]
    Xs, Xe = out["strict"][0], out["estimate"][0]
    assert np.all(np.linalg.norm(Xs - Xe, axis=1) <= 1e-7 * np.linalg.norm(Xs, axis=1))
    with pytest.raises(InputError, match="corrector"):
        track_compiled(hom, X0, g, corrector="loose")
    # below t = ESTIMATE_UNTIL the rule is strict: from there on both rules take the same steps exactly
    from linkwork.homotopy.compiled import ESTIMATE_UNTIL
    Xm = out["strict"][0]
    a, b = (track_compiled(hom, track_compiled(hom, X0, g, t_end=ESTIMATE_UNTIL)[0], g, t_start=ESTIMATE_UNTIL,
                           corrector=rule) for rule in ("strict", "estimate"))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[3], b[3]) and np.array_equal(a[4], b[4])
    assert np.all(np.linalg.norm(a[0] - Xm, axis=1) <= 1e-7 * np.linalg.norm(Xm, axis=1))


@pytest.mark.parametrize("name, values", [("4-bar", [[0.5], [2.0], [-2.9]]), ("3-RPR", None),
                                          ("3-RPS-SS", [[1.2, 1.0, 0.8], [1.0, 1.1, 0.9]])])
def test_compiled_parameter_homotopy_gives_todays_solutions(name, values):
    m, ps = closure(name)
    if values is None:
        home = np.array([float(m.home[n]) for n in ps.loop_model.actuated_names])
        values = home * np.array([[1.0, 1.0, 1.0], [0.9, 1.1, 1.05]])
    fam, st = parameter_family(ps), start_set(ps)
    ref = ParameterFamily(fam.exponents, fam.coefficients, fam.n_params)          # atoms=None: the NumPy loop
    for a, b in zip(track_parameters(fam, st, np.asarray(values)), track_parameters(ref, st, np.asarray(values))):
        assert a.counts == b.counts and a.complete and len(a.solutions) == len(st.solutions)
        d = np.linalg.norm(a.solutions[:, None] - b.solutions[None], axis=-1)
        assert np.all(d.min(1) <= 1e-9 * (1 + np.linalg.norm(a.solutions, axis=1)))


def test_paths_out_of_steps_fail_and_are_counted_and_bad_input_is_refused():
    _, ps = closure("3-RPS-SS")
    fam, st = parameter_family(ps), start_set(ps)
    [r] = track_parameters(fam, st, np.array([[1.2, 1.0, 0.8]]), max_steps=1)
    assert r.counts["failed"] == len(st.solutions) and not r.complete            # none silently dropped
    F = dense(2, 2, np.random.default_rng(0))
    hom = total_degree_homotopy(F, 1j, random_patch(3, 0))
    X0 = projective_starts(start_solutions(F.degrees), random_patch(3, 0))
    _, t, status, steps, rejected = track_compiled(hom, X0, np.zeros(4, np.int64), max_steps=3)
    assert status.tolist() == [FAILED] * 4 and np.all(steps + rejected == 3) and np.all(t > 0)
    with pytest.raises(InputError):
        track_compiled(hom, X0, np.full(4, 1))                                   # group 1 of 1 set
    with pytest.raises(InputError):
        track_compiled(hom, X0[:, :2], np.zeros(4, np.int64))
