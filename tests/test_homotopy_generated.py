"""The generated straight-line evaluation (homotopy.straight_line), the borrowed views (homotopy.borrow) and
the compiled Newton (homotopy.newton): H, H_X and H_t of the generated code against the table-driven kernel
and against central differences; tracks with either evaluation the same; Newton's end points against a
NumPy Newton written here; the α-test's bound, the inverse-bounded singularity test and the endgame's
intrinsic check; the summary's system on the tracking homotopy."""

from functools import lru_cache

import numba
import numpy as np
import pytest

import linkwork as lw
from linkwork.homotopy import PolySystem, straight_line
from linkwork.homotopy.borrow import borrow
from linkwork.homotopy.compiled import REACHED, AtomHomotopy, total_degree_homotopy, track_compiled
from linkwork.homotopy.evaluation import system_newton
from linkwork.homotopy.newton import newton_compiled
from linkwork.homotopy.solve import square_up_coefficients
from linkwork.homotopy.tracker import projective_starts, random_patch
from linkwork.loops.polynomial import cached_polynomial_system, parameter_family, start_set
from linkwork.mechanisms.parallel import planar_3rpr, stewart_geometry, stewart_gough_ss

BASE = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.9]]
PLATFORM = [[0.0, 0.0], [0.4, 0.0], [0.2, 0.3]]


def stewart_lengths(k, rng):
    """Leg lengths (k, 6) of k random poses of the stewart_geometry(3) platform near its home pose."""
    base, plat = stewart_geometry(3)
    p = np.array([0.0, 0.0, 1.0]) + 0.1 * rng.standard_normal((k, 3))
    R = lw.so3.rpy_to_R(0.2 * rng.standard_normal((k, 3)))
    return np.linalg.norm(p[:, None] + np.einsum("kij,lj->kli", R, plat) - base[None], axis=-1)


@lru_cache(maxsize=None)
def family(name):
    """(parameter family, start set, real parameter sets (3, k)) of a mechanism's closure."""
    m = {"3-RPR": lambda: planar_3rpr(BASE, PLATFORM), "SG-SS": lambda: stewart_gough_ss(*stewart_geometry(3))}[name]()
    ps = cached_polynomial_system(m.compile())
    rng = np.random.default_rng(4)
    st = start_set(ps)
    if name == "SG-SS":
        return parameter_family(ps), st, stewart_lengths(3, rng)
    return parameter_family(ps), st, np.abs(st.p_generic.real)[None] * (1 + 0.05 * rng.standard_normal((3, 3)))


def parameter_homotopy(name, seed=0):
    """The AtomHomotopy track_parameters builds for the family's three parameter sets."""
    fam, st, P = family(name)
    Eu, K, ang = fam.atoms
    n = fam.exponents.shape[1]
    Cg = fam.coefficients(st.p_generic[None])
    d_full = PolySystem(fam.exponents, Cg).degrees
    Ksq = square_up_coefficients(K, d_full, n, seed)
    d = PolySystem(fam.exponents, square_up_coefficients(Cg, d_full, n, seed)).degrees
    w = np.abs(square_up_coefficients(fam.coefficients(P + 0j), d_full, n, seed)).max(-1) + 0.5
    return AtomHomotopy(fam.exponents, d, Eu, ang, Ksq[None], np.zeros(len(P), np.int64), P + 0j, st.p_generic,
                        w, np.exp(0.4j), random_patch(n + 1, seed)), st


def points(hom, N, rng):
    n1 = hom.exponents.shape[1] + 1
    return (rng.standard_normal((N, n1)) + 1j * rng.standard_normal((N, n1))), rng.random(N), rng.integers(0, len(hom.Pu), N)


@pytest.mark.parametrize("name", ["3-RPR", "SG-SS"])
def test_generated_evaluation_equals_the_tables_and_differences(name):
    hom, _ = parameter_homotopy(name)
    rng = np.random.default_rng(1)
    X, t, g = points(hom, 50, rng)
    H0, HX0, Ht0 = hom.evaluate(X, t, g, generated=False)
    H1, HX1, Ht1 = hom.evaluate(X, t, g, generated=True)
    for a, b in ((H0, H1), (HX0, HX1), (Ht0, Ht1)):
        assert np.abs(a - b).max() <= 1e-13 * np.abs(a).max()
    h = 1e-6                                              # central differences of the generated H
    for j in range(X.shape[1]):
        e = np.zeros(X.shape[1])
        e[j] = h
        Hp, Hm = hom.evaluate(X + e, t, g, generated=True)[0], hom.evaluate(X - e, t, g, generated=True)[0]
        assert np.abs((Hp - Hm) / (2 * h) - HX1[:, :, j]).max() <= 1e-6 * np.abs(HX1).max()
    Hp, Hm = hom.evaluate(X, t + h, g, generated=True)[0], hom.evaluate(X, t - h, g, generated=True)[0]
    assert np.abs((Hp - Hm) / (2 * h) - Ht1).max() <= 1e-6 * np.abs(Ht1).max()


def test_generated_total_degree_evaluation_with_several_groups():
    rng = np.random.default_rng(2)
    E = np.array([[3, 0], [1, 1], [0, 2], [1, 0], [0, 1], [0, 0]])
    F = PolySystem(E, rng.standard_normal((4, 2, 6)) + 1j * rng.standard_normal((4, 2, 6)))
    hom = total_degree_homotopy(F, np.exp(1.1j), random_patch(3, 0))
    X, t, g = points(hom, 40, rng)
    a, b = hom.evaluate(X, t, g, generated=False), hom.evaluate(X, t, g, generated=True)
    for u, v in zip(a, b):
        assert np.abs(u - v).max() <= 1e-13 * np.abs(u).max()


def test_a_structure_written_in_functions_of_rows_evaluates_as_the_tables(monkeypatch):
    """Above CHUNK_PRODUCTS products the text is several functions: the values into an array, each once, then
    consecutive rows from it (the 6-UPS form's 3,812 products): made to happen here on the 3-RPR form."""
    import re
    hom, _ = parameter_homotopy("3-RPR")
    whole = straight_line.structural_source(hom.arrays)
    monkeypatch.setattr(straight_line, "CHUNK_PRODUCTS", straight_line.program_size(hom.arrays) // 3)
    monkeypatch.setattr(straight_line, "_FUNCTIONS", {})
    src = straight_line.structural_source(hom.arrays)
    assert "def rows_2(" in src and src.count("@numba.njit(") == src.count("def rows_") + src.count("def values_")
    stored = re.findall(r"^    w\[(\d+)\] = ", src, re.M)                 # each value computed once
    assert len(stored) == len(set(stored)) == len(re.findall(r"^    v\d+ = ", whole, re.M))
    rng = np.random.default_rng(5)
    X, t, g = points(hom, 30, rng)
    a, b = hom.evaluate(X, t, g, generated=False), hom.evaluate(X, t, g, generated=True)
    for u, v in zip(a, b):
        assert np.abs(u - v).max() <= 1e-13 * np.abs(u).max()


def test_the_batch_that_compiles_a_structure_grows_with_its_size(monkeypatch):
    """GENERATE_MIN_PATHS paths per thousand products: a structure (never compiled, no marker) of ≈ 2,000
    products needs a batch twice as large as a small one before its compilation starts."""
    from itertools import product
    monkeypatch.setattr(straight_line, "_SEEN", {})
    E = np.array([e for e in product(range(9), repeat=3) if sum(e) <= 8])            # dense, degree 8
    rng = np.random.default_rng(0)
    big = total_degree_homotopy(PolySystem(E, rng.standard_normal((1, 3, len(E)))), 1.0, np.ones(4))
    size = straight_line.program_size(big.arrays)
    assert 1500 < size < straight_line.GENERATE_MAX_PRODUCTS
    need = int(np.ceil(straight_line.GENERATE_MIN_PATHS * size / 1000))
    assert not straight_line.worth_generating(big.arrays, straight_line.GENERATE_MIN_PATHS)
    assert not straight_line.worth_generating(big.arrays, need - 1)
    assert straight_line.worth_generating(big.arrays, need)


def test_tracks_with_the_generated_evaluation_equal_the_tables():
    hom, st = parameter_homotopy("SG-SS")
    B = len(hom.Pu)
    X0 = np.tile(projective_starts(st.solutions, hom.patch), (B, 1))
    g = np.repeat(np.arange(B), len(st.solutions))
    a = track_compiled(hom, X0, g, first_step=0.5, max_step=1.0, generated=False)
    b = track_compiled(hom, X0, g, first_step=0.5, max_step=1.0, generated=True)
    assert a[2].tolist() == b[2].tolist() and np.all(a[2] == REACHED)
    assert np.abs(a[0] - b[0]).max() <= 1e-9 * np.abs(a[0]).max()
    assert np.all(np.abs(a[3] - b[3]) <= 1)


def test_generated_text_is_ours_and_keyed_by_structure(monkeypatch):
    hom, _ = parameter_homotopy("3-RPR")
    other, _ = parameter_homotopy("SG-SS")
    src = straight_line.structural_source(hom.arrays)
    assert src.startswith('"""linkwork generated homotopy evaluation') and "import os" not in src
    assert straight_line.structural_function(hom.arrays) is straight_line.structural_function(hom.arrays)
    assert straight_line.structural_function(hom.arrays) is not straight_line.structural_function(other.arrays)
    assert straight_line.program_size(other.arrays) < straight_line.GENERATE_MAX_PRODUCTS
    # loaded in this process (above): used for any batch; compiled on disk only (its marker): once this process
    # has evaluated WARM_MIN_PATHS paths of it, in one batch or many; never compiled: from GENERATE_MIN_PATHS
    assert straight_line.worth_generating(other.arrays, 1)
    key = straight_line._structure_key(other.arrays)
    monkeypatch.setattr(straight_line, "_FUNCTIONS", {k: f for k, f in straight_line._FUNCTIONS.items() if k != key})
    monkeypatch.setattr(straight_line, "_SEEN", {})
    assert not straight_line.worth_generating(other.arrays, straight_line.WARM_MIN_PATHS - 1)
    assert straight_line.worth_generating(other.arrays, 1)                  # WARM_MIN_PATHS in all
    E = np.array([[4, 0], [0, 3], [1, 1], [0, 0]])                            # a structure no test compiles
    fresh = total_degree_homotopy(PolySystem(E, np.arange(1.0, 9.0).reshape(2, 4)), 1.0, np.ones(3))
    assert straight_line.worth_generating(fresh.arrays, straight_line.GENERATE_MIN_PATHS)
    assert not straight_line.worth_generating(fresh.arrays, straight_line.GENERATE_MIN_PATHS - 1)


def numpy_newton(F, x, iters=8):
    """Affine Newton on F with NumPy's solve, stopping as system_newton does."""
    x = np.array(x, complex)
    for _ in range(iters):
        f, J = F.evaluate(x)
        dx = np.linalg.solve(J, f[..., None])[..., 0]
        x = x - dx
        if np.all(np.linalg.norm(dx, axis=1) <= 1e-14 * (1 + np.linalg.norm(x, axis=1))):
            break
    return x


def test_compiled_newton_affine_and_projective_against_numpy():
    rng = np.random.default_rng(5)
    E = np.array([[2, 0], [0, 2], [1, 1], [1, 0], [0, 1], [0, 0]])
    F = PolySystem(E, rng.standard_normal((2, 6)) + 0j)
    from linkwork.homotopy import solve_polynomials
    r = solve_polynomials(F)
    x0 = r.solutions + 1e-3 * (rng.standard_normal(r.solutions.shape) + 1j * rng.standard_normal(r.solutions.shape))
    ref = numpy_newton(F, x0)
    got = system_newton(F, x0)
    assert np.abs(got - ref).max() <= 1e-12 * (1 + np.abs(ref).max())
    assert np.abs(F.evaluate(got)[0]).max() <= 1e-12
    hom = total_degree_homotopy(F, 1.0, random_patch(3, 0))      # projective, on the patch, at t = 0
    X = projective_starts(x0, hom.patch)
    Xn, step, stopped = newton_compiled(hom, X, np.zeros(len(X), np.int64))
    assert stopped.all() and np.all(step <= 1e-14)
    H = hom.evaluate(Xn, np.zeros(len(Xn)), np.zeros(len(Xn), np.int64))[0]
    assert np.abs(H).max() <= 1e-12
    assert np.abs(Xn[:, 1:] / Xn[:, :1] - ref).max() <= 1e-10 * (1 + np.abs(ref).max())


def test_compiled_newton_stops_at_a_singular_matrix_without_nan():
    F = PolySystem(np.array([[2], [0]]), np.array([[1.0, 0.0]]))            # x², singular at 0
    x = system_newton(F, np.array([[0.0]]))
    assert np.all(np.isfinite(x)) and x[0, 0] == 0


def test_borrowed_views_share_memory_with_their_owners():
    @numba.njit
    def fill(tup):
        b = borrow(tup)
        b[0][:] = 2.0
        b[1][1, 1] = 5.0
        return b[0].sum() + b[1].sum()

    a, m = np.zeros(3), np.zeros((2, 2))
    assert fill((a, m)) == 11.0 and a.tolist() == [2.0, 2.0, 2.0] and m[1, 1] == 5.0


def test_alpha_tests_bound_gives_the_exact_verdict_and_bounds_mu():
    from linkwork.homotopy.certify import ALPHA_0, alpha_test, condition_number
    hom, st = parameter_homotopy("SG-SS")
    fam, _, P = family("SG-SS")
    F = PolySystem(fam.exponents, fam.coefficients(st.p_generic[None]))
    rng = np.random.default_rng(3)
    x = np.concatenate([st.solutions, st.solutions + 1e-4 * rng.standard_normal(st.solutions.shape),
                        st.solutions + 3e-2 * rng.standard_normal(st.solutions.shape)])
    a = alpha_test(F, x)
    mu = condition_number(F, x)
    n = F.n_vars
    assert np.all(a["mu"] >= mu * (1 - 1e-12)) and np.all(a["mu"] <= np.sqrt(n) * mu * (1 + 1e-12))
    f, J = F.evaluate(x)
    beta = np.linalg.norm(np.linalg.solve(J, f[..., None])[..., 0], axis=1)
    D = F.degrees.max()
    exact = beta * mu * D ** 1.5 / (2 * np.sqrt(1 + np.linalg.norm(x, axis=1) ** 2)) < ALPHA_0
    assert a["certified"].tolist() == exact.tolist() and 0 < exact.sum() < len(x)


def test_ratio_below_equals_the_svd_ratio_test():
    from linkwork.homotopy.solve import ratio_below
    rng = np.random.default_rng(8)
    M = rng.standard_normal((60, 6, 6)) + 1j * rng.standard_normal((60, 6, 6))
    U, s, Vh = np.linalg.svd(M)
    s[:, -1] = s[:, 0] * np.logspace(-9, -3, 60)                          # ratios on both sides of 1e-6
    M = np.einsum("kij,kj,kjl->kil", U, s, Vh)
    sv = np.linalg.svd(M, compute_uv=False)
    assert ratio_below(M, 1e-6).tolist() == (sv[:, -1] <= 1e-6 * sv[:, 0]).tolist()


def test_large_regular_postures_are_not_sent_to_the_endgame(monkeypatch):
    # on 200 Stewart instances H_X on the patch is ill-conditioned at a few large regular postures
    # (‖x‖ ~ 10²); Newton at t = 0 stops at their rounding floor (newton.STALL), and where it would not,
    # the intrinsic projective test clears them: no path is re-tracked by the endgame (and the summary asks
    # the projective test only about solutions the α-test did not certify)
    from linkwork.homotopy import parameter as hp
    from linkwork.homotopy import solve as hs
    fam, st, _ = family("SG-SS")
    asked, calls = [], []
    real_test, real_runner = hs.projective_singular, hp.endgame_runner

    def test_spy(F, x, tol, group=None, values=None):
        asked.append(len(x))
        return real_test(F, x, tol, group, values)

    def runner_spy(*a, **k):
        run = real_runner(*a, **k)

        def wrapped(idx):
            calls.append(len(idx))
            return run(idx)
        return wrapped
    monkeypatch.setattr(hs, "projective_singular", test_spy)
    monkeypatch.setattr(hp, "endgame_runner", runner_spy)
    results = hp.track_parameters(fam, st, stewart_lengths(200, np.random.default_rng(1)))
    assert all(r.complete and r.counts["finite"] == 40 and not r.singular.any() for r in results)
    assert all(r.counts["certified_all"] == 40 for r in results) and sum(calls) == 0
    assert all(1 <= a < 200 * 40 for a in asked)     # the summary tests only uncertified solutions: none here


def test_the_summary_system_on_the_tracking_homotopy_equals_its_coefficients():
    from linkwork.errors import InputError
    from linkwork.homotopy.evaluation import system_eval, use_homotopy
    hom, st = parameter_homotopy("SG-SS")
    fam, _, P = family("SG-SS")
    n = fam.exponents.shape[1]
    Cg = fam.coefficients(st.p_generic[None])
    d_full = PolySystem(fam.exponents, Cg).degrees
    C = square_up_coefficients(fam.coefficients(P + 0j), d_full, n, 0) / (1.0 / hom.arrays[14])[:, :, None]
    F, G = PolySystem(fam.exponents, C), PolySystem(fam.exponents, C.copy())      # G keeps the total-degree path
    use_homotopy(F, hom)
    rng = np.random.default_rng(6)
    x = rng.standard_normal((30, n)) + 1j * rng.standard_normal((30, n))
    g = rng.integers(0, len(P), 30)
    (f1, J1), (f2, J2) = system_eval(F, x, g), system_eval(G, x, g)
    assert np.abs(f1 - f2).max() <= 1e-12 * np.abs(f2).max() and np.abs(J1 - J2).max() <= 1e-12 * np.abs(J2).max()
    with pytest.raises(InputError, match="use_homotopy"):
        use_homotopy(PolySystem(fam.exponents, C[:2]), hom)


def test_the_kernels_refuse_points_of_another_width_or_group():
    from linkwork.errors import InputError
    hom, _ = parameter_homotopy("3-RPR")
    n1 = hom.exponents.shape[1] + 1
    for call in (lambda X, g: hom.evaluate(X, np.zeros(len(X)), g), lambda X, g: newton_compiled(hom, X, g),
                 lambda X, g: track_compiled(hom, X, g)):
        with pytest.raises(InputError, match=f"points \\(N, {n1}\\) needed"):
            call(np.ones((2, n1 + 1), complex), np.zeros(2, np.int64))
        with pytest.raises(InputError, match="groups must lie in"):
            call(np.ones((2, n1), complex), np.array([0, len(hom.Pu)]))
