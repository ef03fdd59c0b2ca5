"""The polynomial homotopy solver (linkwork.homotopy) against independent counts and roots:
NumPy's companion-matrix roots, Bézout counts of generic dense systems, systems with known
solutions at infinity and a double root, finite differences for the Jacobian, Smale's α-test."""

import os

import numpy as np
import pytest

from linkwork.errors import InputError
from linkwork.homotopy import PolySystem, alpha_test, monomials, solve_polynomials, start_solutions, track_paths
from linkwork.homotopy.certify import ALPHA_0, bombieri_weyl_norm
from linkwork.homotopy.solve import square_up


def univariate(coeffs_high_first):
    d = len(coeffs_high_first) - 1
    return PolySystem(np.arange(d, -1, -1)[:, None], np.asarray(coeffs_high_first, complex)[None])


def dense(n_vars, degree, rng, n_eqs=None):
    """A random dense system: every monomial of total degree ≤ degree, standard normal coefficients."""
    import itertools
    E = np.array([e for e in itertools.product(range(degree + 1), repeat=n_vars) if sum(e) <= degree])
    C = rng.standard_normal((n_eqs or n_vars, len(E)))
    return PolySystem(E, C)


def test_monomial_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    F = dense(3, 3, rng)
    x = rng.standard_normal((4, 3)) + 1j * rng.standard_normal((4, 3))
    f, J = F.evaluate(x)
    h = 1e-6
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fd = (F.evaluate(x + e, jacobian=False)[0] - F.evaluate(x - e, jacobian=False)[0]) / (2 * h)
        assert np.allclose(J[:, :, j], fd, rtol=1e-7, atol=1e-7)
    mon, _ = monomials(F.exponents, x, derivatives=False)
    assert np.allclose(mon[:, 0], np.prod(x ** F.exponents[0], axis=1))


def test_start_solutions_are_roots_of_the_start_system():
    S = start_solutions([3, 2, 1])
    assert S.shape == (6, 3)
    assert np.allclose(S ** np.array([3, 2, 1]), 1.0)
    assert len({tuple(np.round(s, 9)) for s in S}) == 6
    with pytest.raises(InputError):
        start_solutions([2, 0])


def test_univariate_roots_match_numpy():
    rng = np.random.default_rng(2)
    for d in (1, 3, 6):
        c = rng.standard_normal(d + 1)
        r = solve_polynomials(univariate(c), seed=d)
        assert r.complete and r.counts["finite"] == d and r.counts["paths"] == d
        ref = np.roots(c)
        for z in r.solutions[:, 0]:
            assert np.min(np.abs(ref - z)) < 1e-9 * (1 + abs(z))
        assert r.counts["real"] == int(np.sum(np.abs(ref.imag) < 1e-9))


@pytest.mark.parametrize("n, degree", [(2, 2), (2, 3), (3, 2)])
def test_generic_dense_system_has_the_bezout_number_of_solutions(n, degree):
    rng = np.random.default_rng(10 * n + degree)
    F = dense(n, degree, rng)
    r = solve_polynomials(F, seed=3)
    assert r.counts["paths"] == degree ** n
    assert r.complete and r.counts["finite"] == degree ** n and r.counts["at_infinity"] == 0
    assert np.all(r.residuals < 1e-10) and not r.singular.any() and np.all(r.multiplicity == 1)
    # the same solutions with another gamma and patch
    r2 = solve_polynomials(F, seed=11)
    for z in r.solutions:
        assert np.min(np.linalg.norm(r2.solutions - z, axis=1)) < 1e-8


def test_paths_at_infinity_are_counted():
    # x y − 1 = 0, x y + x − 2 = 0: only (1, 1); total degree 4, so 3 paths go to infinity
    E = np.array([[1, 1], [1, 0], [0, 0]])
    F = PolySystem(E, np.array([[1, 0, -1], [1, 1, -2]], complex))
    r = solve_polynomials(F)
    assert r.counts == dict(r.counts, paths=4, finite=1, finite_paths=1, at_infinity=3, failed=0, extraneous=0)
    assert r.complete and np.allclose(r.solutions, [[1, 1]])


def test_double_root_is_singular_not_a_path_jump():
    # (x − 1)² = 0, y − 2 = 0: one double solution
    E = np.array([[2, 0], [1, 0], [0, 1], [0, 0]])
    F = PolySystem(E, np.array([[1, -2, 0, 1], [0, 0, 1, -2]], complex))
    r = solve_polynomials(F)
    assert r.counts["finite"] == 1 and r.singular.tolist() == [True] and r.multiplicity.tolist() == [2]
    assert r.counts["path_jumps"] == 0 and r.complete and not r.certified.any()
    assert np.allclose(r.solutions, [[1, 2]], atol=1e-6)


def test_groups_are_solved_in_one_batch_like_one_by_one():
    rng = np.random.default_rng(5)
    Fs = [dense(2, 2, rng) for _ in range(3)]
    batch = solve_polynomials(PolySystem(Fs[0].exponents, np.stack([F.coefficients[0] for F in Fs])), seed=4)
    assert isinstance(batch, list) and len(batch) == 3
    for F, rb in zip(Fs, batch):
        r1 = solve_polynomials(F, seed=4)
        assert rb.counts == r1.counts
        for z in r1.solutions:
            assert np.min(np.linalg.norm(rb.solutions - z, axis=1)) < 1e-9


def test_a_batch_certifies_each_set_on_its_own_degrees_like_one_by_one():
    # a x² + x − 2 = 0, y − 1 = 0 with a = 1, 0, 3: the middle set has degree 1 (one root, one path at
    # infinity); the batch's α-tests (Bombieri–Weyl norms on each set's own degrees) equal the sets' alone
    E = np.array([[2, 0], [1, 0], [0, 1], [0, 0]])
    C = np.array([[[a, 1.0, 0.0, -2.0], [0.0, 0.0, 1.0, -1.0]] for a in (1.0, 0.0, 3.0)])
    batch = solve_polynomials(PolySystem(E, C), seed=2)
    for Cb, rb in zip(C, batch):
        r1 = solve_polynomials(PolySystem(E, Cb), seed=2)
        same = {k: v for k, v in rb.counts.items() if k not in ("paths", "at_infinity")}
        assert same == {k: v for k, v in r1.counts.items() if k not in ("paths", "at_infinity")}
        assert rb.certified.all() and rb.counts["paths"] == 2           # alone, the degree-1 set has 1 path
        order_b, order_1 = np.argsort(rb.solutions[:, 0].real), np.argsort(r1.solutions[:, 0].real)
        assert np.allclose(rb.solutions[order_b], r1.solutions[order_1], atol=1e-12)
        tiny = 1e-300                                                     # an exact root has α = 0
        assert np.allclose(np.log(np.maximum(rb.alpha[order_b], tiny)), np.log(np.maximum(r1.alpha[order_1], tiny)), atol=1e-6)
    assert [r.counts["finite"] for r in batch] == [2, 1, 2] and batch[1].counts["at_infinity"] == 1


def test_overdetermined_system_is_squared_up():
    # circle, line x = y, and x² − 1/2 = 0: the two points ±(1/√2)(1, 1)
    E = np.array([[2, 0], [0, 2], [1, 0], [0, 1], [0, 0]])
    C = np.array([[1, 1, 0, 0, -1], [0, 0, 1, -1, 0], [1, 0, 0, 0, -0.5]], complex)
    F = PolySystem(E, C)
    assert square_up(F).n_eqs == 2
    r = solve_polynomials(F)
    assert r.counts["real"] == 2 and r.complete and r.counts["extraneous"] == 2
    assert np.allclose(np.sort(r.solutions[:, 0].real), [-np.sqrt(0.5), np.sqrt(0.5)])
    with pytest.raises(InputError):
        solve_polynomials(PolySystem(E, C[:1]))


def test_track_paths_rejects_non_square_input():
    F = PolySystem(np.array([[1, 0], [0, 0]]), np.array([[1.0, -1.0]]))
    with pytest.raises(InputError):
        track_paths(F, np.zeros((1, 2)), 1.0)


def test_alpha_test_certifies_true_roots_and_bounds_the_distance():
    # x² − 2 = 0, y² − 3 = 0 at a perturbed root
    E = np.array([[2, 0], [0, 2], [0, 0]])
    F = PolySystem(E, np.array([[1, 0, -2], [0, 1, -3]], complex))
    xi = np.array([np.sqrt(2), np.sqrt(3)])
    x = xi + np.array([1e-7, -2e-7])
    a = alpha_test(F, np.stack([x, [1.0, 1.0]]))
    assert a["certified"].tolist() == [True, False]
    assert np.linalg.norm(x - xi) <= a["radius"][0]
    assert a["alpha"][0] < ALPHA_0 < a["alpha"][1]
    # the γ bound is at least the true γ = ‖DF⁻¹ D²F / 2‖ (here max_i 1 / (2 |x_i|))
    assert a["gamma"][0] >= 1 / (2 * np.sqrt(2)) - 1e-12
    # the Bombieri–Weyl norm of x² − 2 is √(1 + 4)
    assert bombieri_weyl_norm(PolySystem(np.array([[2], [0]]), np.array([[1, -2]]))) == pytest.approx(np.sqrt(5))


def test_solutions_do_not_depend_on_the_equation_scaling():
    rng = np.random.default_rng(9)
    F = dense(2, 2, rng)
    G = PolySystem(F.exponents, F.coefficients * np.array([1e-6, 1e6])[None, :, None])
    a, b = solve_polynomials(F, seed=2), solve_polynomials(G, seed=2)
    assert a.counts == b.counts
    for z in a.solutions:
        assert np.min(np.linalg.norm(b.solutions - z, axis=1)) < 1e-9


# ---------------------------------------------------------------- parameter homotopy and its start-set cache

def circle_line_family():
    """x² + y² − p₀², x − p₁: 2 solutions (±√(p₀² − p₁²) in y) for generic p, total degree 2."""
    from linkwork.homotopy.parameter import ParameterFamily
    E = np.array([[2, 0], [0, 2], [1, 0], [0, 0]])

    def coeffs(P):
        one, zero = np.ones(len(P)), np.zeros(len(P))
        return np.stack([np.stack([one, one, zero, -P[:, 0] ** 2], -1),
                         np.stack([zero, zero, one, -P[:, 1]], -1)], 1).astype(complex)
    return ParameterFamily(E, coeffs, 2)


def test_parameter_homotopy_matches_closed_form_in_one_batch():
    from linkwork.homotopy.parameter import build_start_set, track_parameters
    fam = circle_line_family()
    st = build_start_set(fam, np.array([1.1 + 0.4j, 0.3 - 0.7j]))
    assert st.counts.tolist() == [2, 2, 2] and st.solutions.shape == (2, 2)
    rng = np.random.default_rng(3)
    P = np.stack([rng.uniform(1, 2, 12), rng.uniform(-2, 2, 12)], -1)
    results = track_parameters(fam, st, P)
    for (r0, p1), r in zip(P, results):
        assert r.complete and r.counts["paths"] == 2 and r.counts["finite"] == 2
        y = np.sqrt(complex(r0 ** 2 - p1 ** 2))
        assert r.counts["real"] == (2 if abs(p1) < r0 else 0)
        for yy in (y, -y):
            assert np.min(np.abs(r.solutions - [p1, yy]).max(1)) < 1e-10


def test_parameter_homotopy_of_a_random_dense_family_equals_total_degree():
    from linkwork.homotopy.parameter import ParameterFamily, build_start_set, track_parameters
    rng = np.random.default_rng(11)
    F0, F1 = dense(2, 3, rng), dense(2, 3, rng)           # C(p) = C0 + p C1 (+ p² C0 C1 elementwise)
    C0, C1 = F0.coefficients[0], F1.coefficients[0]
    fam = ParameterFamily(F0.exponents, lambda P: C0[None] + P[:, :1, None] * C1[None] + (P[:, :1, None] ** 2) * C0 * C1, 1)
    st = build_start_set(fam, np.array([0.4 + 0.9j]))
    assert st.counts[0] == st.counts[1] == 9                  # Bézout: generic dense cubics
    P = rng.uniform(-1, 1, (4, 1))
    for p, r in zip(P, track_parameters(fam, st, P)):
        ref = solve_polynomials(fam.system(p[None].astype(complex)), seed=5)
        assert r.complete and r.counts["finite"] == ref.counts["finite"] == 9
        for z in ref.solutions:
            assert np.min(np.linalg.norm(r.solutions - z, axis=1)) < 1e-8 * (1 + np.linalg.norm(z))


def test_a_parameter_path_ending_at_an_extraneous_root_is_not_complete():
    """x² − p and x³ − p x: the squared-up system (x³ − p x) + a (x² − p) = (x² − p)(x + a) has the extra
    root x = −a for every p.  A start set holding it (as a path that jumped would end) gives a result with
    one extraneous end that is not complete — it was counted complete before."""
    from linkwork.homotopy.parameter import ParameterFamily, StartSet, track_parameters
    E = np.array([[3], [2], [1], [0]])

    def coeffs(P):
        one, zero, p = np.ones(len(P)), np.zeros(len(P)), P[:, 0]
        return np.stack([np.stack([zero, one, zero, -p], -1), np.stack([one, zero, -p, zero], -1)], 1).astype(complex)
    fam = ParameterFamily(E, coeffs, 1)
    a = np.random.default_rng(0).standard_normal((1, 1))[0, 0]            # the squaring-up of seed 0
    pg = 0.7 + 0.4j
    good = StartSet(np.array([[np.sqrt(pg)], [-np.sqrt(pg)]]), np.array([pg]), np.zeros(3, np.int64))
    bad = StartSet(np.array([[np.sqrt(pg)], [-np.sqrt(pg)], [-a + 0j]]), np.array([pg]), np.zeros(3, np.int64))
    [r] = track_parameters(fam, good, np.array([[2.0]]))
    assert r.complete and r.counts["extraneous"] == 0 and r.counts["finite"] == 2
    [r] = track_parameters(fam, bad, np.array([[2.0]]))
    assert r.counts["extraneous"] == 1 and r.counts["finite"] == 2 and r.counts["failed"] == 0
    assert not r.complete
    assert np.allclose(np.sort(r.solutions[:, 0].real), [-np.sqrt(2), np.sqrt(2)])


def test_start_set_cache_round_trip_tamper_and_no_pickle(tmp_path, monkeypatch):
    import warnings
    from linkwork.homotopy import parameter as hp
    monkeypatch.setenv("LINKWORK_CACHE_DIR", str(tmp_path))
    fam = circle_line_family()
    builds = []

    def build():
        builds.append(1)
        return hp.build_start_set(fam, np.array([1.1 + 0.4j, 0.3 - 0.7j]))
    key = hp.structure_key(fam.exponents, "circle-line")
    a = hp.cached_start_set(key, 2, build)
    path = hp.start_set_path(key)
    assert a.source == "built" and path.exists() and path.parent == tmp_path / "homotopy"
    with warnings.catch_warnings():
        warnings.simplefilter("error")                       # a valid file loads without a warning
        b = hp.cached_start_set(key, 2, build)
    assert b.source == "disk" and len(builds) == 1          # loaded, not built again
    assert np.array_equal(a.solutions, b.solutions) and np.array_equal(a.p_generic, b.p_generic)
    reads, load = [], hp.load_start_set
    monkeypatch.setattr(hp, "load_start_set", lambda *args: reads.append(1) or load(*args))
    assert hp.cached_start_set(key, 2, build) is b and not reads    # read and checked once per process
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 10**9))
    assert hp.cached_start_set(key, 2, build).source == "disk" and reads == [1]   # the file changed: read again
    with np.load(path, allow_pickle=False) as z:             # arrays only: readable without pickle
        assert all(z[f].dtype != object for f in z.files)
    # tampered solutions: the checksum no longer matches
    with np.load(path) as z:
        d = {f: z[f] for f in z.files}
    d["solutions"] = d["solutions"] + 1e-3
    np.savez(path, **d)
    with pytest.warns(UserWarning, match="discarded"):
        c = hp.cached_start_set(key, 2, build)
    assert c.source == "built" and len(builds) == 2 and np.array_equal(c.solutions, a.solutions)
    # a pickled object array in place of the file: refused (allow_pickle=False), rebuilt
    np.savez(path, **dict(d, solutions=np.array([{"evil": 1}], dtype=object)))
    with pytest.warns(UserWarning, match="discarded"):
        hp.cached_start_set(key, 2, build)
    path.write_bytes(b"not a zip file")                      # garbage
    with pytest.warns(UserWarning, match="discarded"):
        hp.cached_start_set(key, 2, build)
    assert len(builds) == 4 and hp.cached_start_set(key, 2, build).source == "disk"
    # another key finds no file of its own; a file of another key under its name is discarded
    other = hp.structure_key(fam.exponents, "other")
    assert hp.cached_start_set(other, 2, build).source == "built"
    hp.start_set_path(other).write_bytes(path.read_bytes())
    with pytest.warns(UserWarning, match="mismatch"):
        assert hp.cached_start_set(other, 2, build).source == "built"


def test_track_parameters_rejects_wrong_shapes():
    from linkwork.homotopy.parameter import build_start_set, track_parameters
    fam = circle_line_family()
    st = build_start_set(fam, np.array([1.1 + 0.4j, 0.3 - 0.7j]))
    with pytest.raises(InputError):
        track_parameters(fam, st, np.ones((3, 3)))
