"""The summary's batched pieces against plain references written here: ‖A⁻¹‖_F and A⁻¹ b of the compiled
elimination kernel (homotopy.elimination) against NumPy's inverse and solve, the tracker's Gaussian
elimination at extreme scales and, for large sparse matrices, in its column order, and the per-set
merging and separation tests of homotopy.solve (batched over sets, screened on one line) against
set-by-set loops over all pairs."""

import numpy as np

from linkwork.homotopy.elimination import gauss_solve, inverse_norms_compiled
from linkwork.homotopy.solve import _apart, _merge_sets, _padded, _separated_sets


def test_inverse_norms_equal_numpys_inverse_and_solve_and_a_bad_matrix_spoils_only_itself():
    rng = np.random.default_rng(4)
    M = rng.standard_normal((130, 7, 7)) + 1j * rng.standard_normal((130, 7, 7))
    b = rng.standard_normal((130, 7)) + 1j * rng.standard_normal((130, 7))
    M[5] = 0.0                                                  # exactly singular
    M[9, 2, 3] = np.nan                                         # not finite
    M[11, :, 4] = 2.0 * M[11, :, 1]                             # singular by a repeated column (rounding decides)
    nf, x = inverse_norms_compiled(M, b)
    good = np.setdiff1d(np.arange(130), [5, 9, 11])
    ref = np.linalg.norm(np.linalg.inv(M[good]), axis=(1, 2))
    assert np.allclose(nf[good], ref, rtol=1e-11, atol=0)
    assert np.allclose(x[good], np.linalg.solve(M[good], b[good][..., None])[..., 0], rtol=1e-10, atol=1e-12)
    assert np.isinf(nf[5]) and np.isinf(nf[9]) and np.isnan(x[5]).all() and np.isnan(x[9]).all()
    assert nf[11] > 1e12
    alone, none = inverse_norms_compiled(M[good])
    assert none is None and np.array_equal(alone, nf[good])


def test_gauss_solve_is_accurate_from_tiny_to_huge_entries():
    rng = np.random.default_rng(5)
    for scale in (1e-150, 1e-8, 1.0, 1e8, 1e150):
        A = scale * (rng.standard_normal((8, 8)) + 1j * rng.standard_normal((8, 8)))
        b, c = rng.standard_normal(8) + 0j, rng.standard_normal(8) * 1j
        x, y = np.zeros(8, complex), np.zeros(8, complex)
        gauss_solve(A.copy(), b.copy(), x, c.copy(), y, True)
        assert np.abs(A @ x - b).max() < 1e-12 * np.abs(b).max()
        assert np.abs(A @ y - c).max() < 1e-12 * np.abs(c).max()


def test_large_sparse_matrices_are_solved_in_column_order_to_rounding():
    # a block-arrow pattern like the 6-UPS form's H_X (each leg's unknowns, then shared ones, a dense last row),
    # rows and columns shuffled, solved through gauss_solve (n ≥ ORDERED_MIN) against NumPy
    from linkwork.homotopy.elimination import ORDERED_MIN
    rng = np.random.default_rng(9)
    n = 29
    assert n >= ORDERED_MIN
    for trial in range(20):
        A = np.zeros((n, n), complex)
        for leg in range(6):
            r = slice(4 * leg, 4 * leg + 4)
            A[r, r] = rng.standard_normal((4, 4)) + 1j * rng.standard_normal((4, 4))
            A[r, 24:] = rng.standard_normal((4, 5)) * (rng.random((4, 5)) < 0.5)
        A[24:] = rng.standard_normal((5, n)) + 1j * rng.standard_normal((5, n))
        P, Q = rng.permutation(n), rng.permutation(n)
        A = A[P][:, Q]
        b, c = rng.standard_normal(n) + 0j, rng.standard_normal(n) + 1j
        x, y = np.zeros(n, complex), np.zeros(n, complex)
        gauss_solve(A.copy(), b.copy(), x, c.copy(), y, True)
        assert np.allclose(x, np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
        assert np.allclose(y, np.linalg.solve(A, c), rtol=1e-10, atol=1e-12)
    A[:, 3] = 0.0                                               # a zero column: singular, NaN
    x, y = np.zeros(n, complex), np.zeros(n, complex)
    gauss_solve(A.copy(), b.copy(), x, c.copy(), y, True)
    assert np.isnan(x).all() and np.isnan(y).all()


def _reference_merge(x, sets, B, tol):
    """Greedy clustering per set, written out: each unlabelled point takes the unlabelled points within
    tol (1 + its norm); the cluster's first point is kept, with the cluster's size."""
    sols, sg, mult = [], [], []
    for b in range(B):
        xb = x[sets == b]
        free = np.ones(len(xb), bool)
        for i in range(len(xb)):
            if free[i]:
                near = free & (np.linalg.norm(xb - xb[i], axis=1) <= tol * (1 + np.linalg.norm(xb[i])))
                free &= ~near
                sols.append(xb[i]), sg.append(b), mult.append(int(near.sum()))
    return np.array(sols), np.array(sg), np.array(mult)


def test_merged_sets_equal_the_set_by_set_greedy_clustering():
    rng = np.random.default_rng(6)
    B, n = 30, 5
    parts, sets = [], []
    for b in range(B):
        if b % 7 == 3:
            continue                                            # a set with no end points
        k = rng.integers(1, 12)
        x = 10 * (rng.standard_normal((k, n)) + 1j * rng.standard_normal((k, n)))
        if b % 3 == 0:
            x = np.concatenate([x, x[:2] + 1e-9, x[:1].conj()])  # duplicates and a conjugate
        parts.append(x), sets.append(np.full(len(x), b))
    x, sets = np.concatenate(parts), np.concatenate(sets)
    sols, sg, mult, kept = _merge_sets(x, sets, B, 1e-6)
    rs, rg, rm = _reference_merge(x, sets, B, 1e-6)
    assert np.array_equal(sols, rs) and np.array_equal(sg, rg) and np.array_equal(mult, rm)
    assert mult.max() >= 2 and np.array_equal(x[kept], sols) and np.array_equal(sets[kept], sg)


def test_projective_jacobian_from_the_affine_values_is_the_evaluated_one():
    # Euler's identity: ∂F^h/∂X at (1, x)/r from F(x), DF(x) equals system_eval's projective evaluation,
    # and the singularity verdicts agree (a double root, a large regular root, generic roots)
    from linkwork.homotopy.solve import _projective_jacobian, projective_singular
    from linkwork.homotopy.system import PolySystem
    from linkwork.homotopy.evaluation import system_eval
    rng = np.random.default_rng(11)
    E = np.array([[2, 0], [1, 1], [0, 2], [1, 0], [0, 1], [0, 0]])
    F = PolySystem(E, rng.standard_normal((3, 2, 6)) + 1j * rng.standard_normal((3, 2, 6)))
    x = 3 * (rng.standard_normal((30, 2)) + 1j * rng.standard_normal((30, 2)))
    g = np.arange(30) % 3
    f, J = system_eval(F, x, g)
    X = np.concatenate([np.ones((30, 1)), x], 1)
    r = np.linalg.norm(X, axis=1, keepdims=True)
    Jp = system_eval(F, X / r, g, projective=True)[1]
    assert np.allclose(_projective_jacobian(F, x, r, f, J), Jp, rtol=0, atol=1e-13 * np.abs(Jp).max())
    D = PolySystem(np.array([[2], [1], [0]]), np.array([[[1.0, -2.0, 1.0]], [[1e-4, -1.0, 1.0]]]))  # (x − 1)²; ≈ 1, 9999
    xs = np.array([[1.0], [9998.9999]])
    fv, Jv = system_eval(D, xs, np.array([0, 1]))
    for values in (None, (fv, Jv)):
        assert projective_singular(D, xs, 1e-6, np.array([0, 1]), values).tolist() == [True, False]


def test_separated_sets_equal_the_pairwise_ball_test():
    rng = np.random.default_rng(7)
    B, n = 40, 4
    x = rng.standard_normal((B * 6, n)) + 1j * rng.standard_normal((B * 6, n))
    sets = np.repeat(np.arange(B), 6)
    beta = np.full(len(x), 1e-14)
    beta[sets % 5 == 1] = 1.2                                   # balls that may overlap
    beta[(sets == 7) & (np.arange(len(x)) % 6 == 2)] = np.inf   # not certified
    x[sets == 9] = x[sets == 9][0]                              # one set of equal points
    got = _separated_sets(x, sets, beta, B + 1)                 # the last set is empty
    for b in range(B + 1):
        xb, rb = x[sets == b], 2 * beta[sets == b]
        ref = np.all(np.isfinite(rb)) and all(np.linalg.norm(xb[i] - xb[j]) > rb[i] + rb[j]
                                              for i in range(len(xb)) for j in range(len(xb)) if i != j)
        assert got[b] == ref, b
    assert got.sum() > 0 and (~got).sum() > 2


def test_the_line_screen_never_calls_close_points_apart():
    rng = np.random.default_rng(8)
    for trial in range(200):
        k, n = rng.integers(2, 9), rng.integers(1, 5)
        x = rng.standard_normal((k, n)) + 1j * rng.standard_normal((k, n))
        if trial % 2:
            x = np.concatenate([x, x[:1].conj()])
        thr = np.array([10 ** rng.uniform(-3, 0)])
        P, valid = _padded(x, np.zeros(len(x), np.int64), 1)
        d = np.linalg.norm(x[:, None] - x[None], axis=-1)[~np.eye(len(x), dtype=bool)]
        if _apart(P, valid, thr)[0]:
            assert d.min() > thr[0]


def test_newton_stops_at_the_rounding_floor_but_not_on_a_double_roots_linear_convergence():
    from linkwork.homotopy.compiled import total_degree_homotopy
    from linkwork.homotopy.newton import STALL, newton_compiled, rounded
    from linkwork.homotopy.system import PolySystem
    assert rounded(np.array([1e-15, 1e-12, 1e-12, 1e-9]), np.array([1.0, 2e-12, 5e-13, 1e-9])).tolist() == \
        [True, False, True, False]                          # rounding; shrinking; floor; too large for a floor
    E = np.array([[2], [1], [0]])
    double = PolySystem(E, np.array([[1.0, -2.0, 1.0]]))    # (x − 1)²: steps halve, never stall
    simple = PolySystem(E, np.array([[1.0, -3.0, 2.0]]))    # (x − 1)(x − 2)
    for F, stops in ((double, False), (simple, True)):
        hom = total_degree_homotopy(F, 1.0, np.ones(2))
        X, step, stopped = newton_compiled(hom, np.array([[1.0, 1.3]], complex), np.zeros(1, np.int64), affine=True)
        assert stopped.tolist() == [stops] and (step[0] <= STALL) == stops
