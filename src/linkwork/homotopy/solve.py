"""All isolated solutions of a square (or squared-up) polynomial system, with honest counts.

:func:`solve_polynomials` squares the system up if it has more equations than unknowns
(F̃_i = F_i + Σ_j A_ij F_{n+j}, A a seeded random *real* matrix, so real systems stay real; every
root of F is a root of F̃, and an end point is kept only if it satisfies all of F), normalises each
equation (largest coefficient 1: the answer does not depend on the units), tracks the D = Π d_i paths
of the total-degree homotopy (:mod:`linkwork.homotopy.tracker`) for every coefficient set in one batch,
and ends each path with Newton's method on F̃ at t = 0, or, for a path that ends singular, with the
power-series endgame (:mod:`linkwork.homotopy.endgame`: a double root to ~1e-12 instead of Newton's √ε).

Every path is accounted for in :class:`HomotopyResult.counts`: ``paths`` = ``finite_paths`` +
``extraneous`` (roots of the squared-up system that are not roots of F) + ``at_infinity`` + ``failed``.  Finite end points are merged into distinct solutions; two paths ending
at one *nonsingular* solution are path jumping (``path_jumps``).  ``complete`` is True only when no path
failed and none jumped — then, with probability one over γ, every isolated solution is listed.

>>> import numpy as np
>>> from linkwork.homotopy.system import PolySystem
>>> E = np.array([[2, 0], [0, 2], [1, 0], [0, 1], [0, 0]])
>>> C = np.array([[1, 1, 0, 0, -1], [1, 0, 0, 0, -0.25]])          # x² + y² = 1, x² = 1/4
>>> r = solve_polynomials(PolySystem(E, C))
>>> r.counts["paths"], r.counts["finite"], r.counts["real"], r.complete, bool(r.certified.all())
(4, 4, 4, True, True)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from .certify import alpha_test, group_degrees, inverse_norms
from .system import PolySystem
from .compiled import total_degree_homotopy, track_compiled
from .evaluation import system_degrees, system_eval, system_newton, use_homotopy
from .newton import ROUNDING, newton_compiled, rounded
from .endgame import ENDGAME_ACCEPT, endgame_runner
from .tracker import (ENDGAME, INFINITY, REACHED, batched_solve, homotopy_eval, projective_starts,
                      start_solutions, track_paths)

__all__ = ["HomotopyResult", "solve_polynomials", "square_up", "square_up_coefficients", "normalise_rows",
           "summarise_paths", "summarise_batch", "end_points", "projective_singular", "ratio_below", "with_retries",
           "RETRIES"]

#: how often a coefficient set whose paths did not all end cleanly is solved again (with_retries)
RETRIES = 4


@dataclass(frozen=True)
class HomotopyResult:
    """The distinct finite solutions of one coefficient set, and how every path ended.

    ``solutions`` (k, n) complex; ``real`` (k,) whether |Im x| ≤ ``real_tol`` (1 + ‖x‖) (those rows are
    then real, polished by real Newton); ``singular`` (k,) whether the solution is numerically singular
    (not certified, and :func:`projective_singular`: σ_min/σ_max < ``singular_tol`` of the projective Newton
    matrix, so a large regular solution is not singular); ``multiplicity`` (k,) how many paths ended there;
    ``residuals`` (k,) ‖F(x)‖∞ of the normalised system; ``certified`` (k,) Smale's α-test passed (real
    solutions of a real system tested at the real point, so the zero it certifies is real; the others at
    their complex point; a certified zero is simple) and ``alpha`` (k,) its α; ``counts`` a dict:
    paths, finite_paths, at_infinity, failed, extraneous, finite (distinct), real, singular, path_jumps,
    certified (real solutions certified), certified_all (all solutions certified), separated (the α-test balls
    of radius 2β are pairwise disjoint: the certified zeros are distinct);
    ``complete`` whether every path ended cleanly (finite or at infinity) without path jumping (and, from
    a start set, none at an extraneous root: :func:`~linkwork.homotopy.track_parameters`)."""

    solutions: np.ndarray
    real: np.ndarray
    singular: np.ndarray
    multiplicity: np.ndarray
    residuals: np.ndarray
    certified: np.ndarray
    alpha: np.ndarray
    counts: dict = field(default_factory=dict)
    complete: bool = False

    def __repr__(self) -> str:
        """One line of counts: ``HomotopyResult(2 finite of 8 paths, 2 unknowns, 2 real, 2 certified, complete)``."""
        k, n = np.shape(self.solutions)[0], np.shape(self.solutions)[-1]
        return (f"HomotopyResult({k} finite of {self.counts.get('paths', '?')} paths, {n} unknowns, "
                f"{int(np.sum(self.real))} real, {int(np.sum(self.certified))} certified, "
                f"{'complete' if self.complete else 'not complete'})")


def normalise_rows(C: np.ndarray) -> np.ndarray:
    """C (B, m, T) with every row divided by its largest |coefficient| (a zero row left as it is)."""
    s = np.abs(C).max(-1, keepdims=True)
    return C / np.where(s > 0, s, 1.0)


def square_up(F: PolySystem, seed: int = 0) -> PolySystem:
    """F itself if square, else n equations F_i + Σ_j A_ij F_{n+j} (A seeded, real, standard normal)."""
    m, n = F.n_eqs, F.n_vars
    if m < n:
        raise InputError(f"the polynomial system has {m} equations in {n} unknowns: its solutions are not "
                         "isolated (a positive-dimensional set); homotopy here needs at least as many equations")
    if m == n:
        return F
    return PolySystem(F.exponents, square_up_coefficients(F.coefficients, F.degrees, n, seed))


def square_up_coefficients(C, degrees, n: int, seed: int = 0) -> np.ndarray:
    """C (B, m, T) → (B, n, T): rows sorted by degree (highest first, stable), then row i of the first n
    plus Σ_j A_ij × row n + j (A (n, m − n) seeded standard normal) — the map of :func:`square_up`."""
    C = np.asarray(C)
    m = C.shape[1]
    if m == n:
        return C
    order = np.argsort(-np.asarray(degrees), kind="stable")
    C = C[:, order]
    A = np.random.default_rng(seed).standard_normal((n, m - n))
    return C[:, :n] + np.einsum("ij,bjt->bit", A, C[:, n:])


def _newton(F: PolySystem, x, group, iters: int = 8):
    """At most ``iters`` Newton steps on F from x (N, n); a point stops once its step is at the rounding
    level (‖Δx‖ ≤ 1e-14 (1 + ‖x‖): one more step would not change it) or its floor (:func:`~.newton.rounded`)."""
    fast = system_newton(F, x, group, iters)                # the compiled kernel (square systems)
    if fast is not None:
        return fast
    x = np.array(x, dtype=complex)
    g = None if group is None else np.asarray(group)
    act, step = np.arange(len(x)), np.full(len(x), np.inf)
    for _ in range(iters):
        if not len(act):
            break
        f, J = system_eval(F, x[act], None if g is None else g[act])
        dx = batched_solve(J, f)
        x[act] = x[act] - dx
        prev, step[act] = step[act], np.linalg.norm(dx, axis=1) / (1.0 + np.linalg.norm(x[act], axis=1))
        act = act[~(rounded(step[act], prev) | ~np.isfinite(dx).all(1))]
    return x


def _cluster(near):
    """Labels (N,) grouping points by ``near`` (N, N: point i is within the merge tolerance of point j, as
    tol (1 + ‖x_i‖)) — greedy, in order: each unlabelled point takes the unlabelled points near it."""
    N = len(near)
    labels = -np.ones(N, np.int64)
    k = 0
    for i in range(N):
        if labels[i] < 0:
            labels[near[i] & (labels < 0)] = k
            k += 1
    return labels


def end_points(Fsq: PolySystem, X, status, patch, opts, group=None, evaluate=None, endgame=None, newton=None):
    """(x (N, n), kind (N,)) per path: kind 0 — a finite end point x (after Newton), 1 — at infinity,
    2 — not ended (x NaN).  The paths that reached t = 0 (or stopped in the endgame) get Newton on
    [F^h; a·X − 1] at t = 0; then X₀ ≈ 0 (relative to ‖X‖, below ``infinity_tol``) is a point at infinity,
    else x = X[1:]/X₀ — polished by Newton on F (and counted at infinity if it ran off) unless the Newton at
    t = 0 already ended at the rounding level (a last step ≤ 1e-14 ‖X‖: x is then at F's too, and a second
    refinement only confirmed it — ≈ 2 evaluations per point, 5 % of a Stewart–Gough solve; a point stopped
    at a conditioned floor (``newton.STALL``) still gets it: one such 6R solution was left uncertified).  ``group``
    (N,): each path's coefficient set of ``Fsq`` (all paths refined in one batch); ``evaluate(X, t, group)``
    → (H, H_X, H_t) the homotopy the paths were tracked on (its value at t = 0 is [F^h; a·X − 1] on the
    tracking degrees; default: :func:`~linkwork.homotopy.tracker.homotopy_eval` of ``Fsq``).  A path that
    ends singular — stopped in the endgame, or Newton at t = 0 still moving after 8 steps where H_X has
    σ_min/σ_max < ``singular_tol`` — gets ``endgame(indices)`` → (x, converged) if given
    (:func:`~linkwork.homotopy.endgame.endgame_runner`: the power-series endgame), whose estimate replaces
    Newton's where successive estimates agreed within ENDGAME_ACCEPT or better than Newton's last step
    (at a singular end Newton converges linearly: its last step is about its error).  ``newton(X, group)`` →
    (X, step, stopped), if given, runs the Newton at t = 0 on the same homotopy in one call
    (:func:`~linkwork.homotopy.newton.newton_compiled`); else NumPy's loop does."""
    N, n = len(X), Fsq.n_vars
    g = np.zeros(N, np.int64) if group is None else np.asarray(group, np.int64)
    kind, x = np.full(N, 2), np.full((N, n), np.nan + 0j)
    kind[status == INFINITY] = 1
    ci = np.flatnonzero((status == REACHED) | (status == ENDGAME))
    Xe = X[ci]
    if evaluate is None:
        def evaluate(X, t, g):
            return homotopy_eval(Fsq, Fsq.degrees.astype(float), 1.0, patch, X, t, g)
    act, step = np.arange(len(Xe)), np.full(len(Xe), np.inf)
    if newton is not None and len(Xe):                  # Newton at t = 0, each point until its step is rounding
        Xe, step, stopped = newton(Xe, g[ci])
        act = np.flatnonzero(~stopped)
    for _ in range(0 if newton is not None else 8):
        if not len(act):
            break
        H, HX, _ = evaluate(Xe[act], np.zeros(len(act)), g[ci[act]])
        dX = batched_solve(HX, H)
        Xe[act] = Xe[act] - dX
        prev, step[act] = step[act], np.linalg.norm(dX, axis=1) / np.linalg.norm(Xe[act], axis=1)
        act = act[~(rounded(step[act], prev) | ~np.isfinite(dX).all(1))]
    by_endgame = np.zeros(len(Xe), bool)
    sing = _singular_ends(Fsq, evaluate, Xe, ci, act, status, g, opts) if endgame is not None else np.zeros(0, np.int64)
    if len(sing):
        Xs, agree = endgame(ci[sing])
        ok = (agree <= ENDGAME_ACCEPT) | (agree < step[sing])
        Xe[sing[ok]], by_endgame[sing[ok]] = Xs[ok], True
    inf = np.abs(Xe[:, 0]) <= opts["infinity_tol"] * np.linalg.norm(Xe, axis=1)
    kind[ci[inf]] = 1
    fi = ci[~inf]
    with np.errstate(divide="ignore", invalid="ignore"):
        xe = Xe[~inf, 1:] / Xe[~inf, :1]
    settled = np.isfinite(Xe).all(1) & (step <= ROUNDING)   # Newton at t = 0 ended at the rounding level
    settled[act] = False
    newton = ~by_endgame[~inf] & ~settled[~inf]         # (and at a singular end it would undo the endgame)
    if newton.any():
        xe[newton] = _newton(Fsq, xe[newton], g[fi[newton]])
    far = ~(np.linalg.norm(xe, axis=1) <= 1.0 / opts["infinity_tol"])       # Newton ran off: at infinity
    kind[fi[far]] = 1
    kind[fi[~far]], x[fi[~far]] = 0, xe[~far]
    return x, kind


def _singular_ends(Fsq, evaluate, Xe, ci, act, status, g, opts) -> np.ndarray:
    """Rows of Xe (end points of paths ci) that end singular: stopped in the endgame, or still moving
    after Newton (``act``) with σ_min/σ_max(H_X) < singular_tol — and, for a finite end point, singular
    intrinsically too (:func:`projective_singular` of x = X[1:]/X₀): H_X on the patch is also ill-conditioned
    at a large regular solution (‖x‖ ~ 10², a Stewart platform's isotropic postures), where the endgame would
    re-track the path for nothing."""
    cand = np.union1d(act, np.flatnonzero(status[ci] == ENDGAME))
    cand = cand[np.isfinite(Xe[cand]).all(1)]
    if not len(cand):
        return cand
    _, HX, _ = evaluate(Xe[cand], np.zeros(len(cand)), g[ci[cand]])
    sing = ratio_below(HX, opts["singular_tol"])
    Xc = Xe[cand]
    k = np.flatnonzero(sing & (np.abs(Xc[:, 0]) > opts["infinity_tol"] * np.linalg.norm(Xc, axis=1)))
    if len(k):
        sing[k] = projective_singular(Fsq, Xc[k, 1:] / Xc[k, :1], opts["singular_tol"], g[ci[cand[k]]])
    return cand[sing | (status[ci[cand]] == ENDGAME)]


def projective_singular(F: PolySystem, x, tol: float, group=None, values=None) -> np.ndarray:
    """(k,) whether each solution x (k, n) of F is singular: σ_min/σ_max < ``tol`` of the projective
    Newton matrix [∂F^h/∂X (X); X̄ᵀ] at the unit representative X = (1, x)/‖(1, x)‖ (Shub & Smale's
    projective Newton method) — intrinsic to the solution: a large regular solution, whose affine DF has
    σ_min/σ_max ~ ‖x‖^(1−d), is not called singular; a double root is, in either chart.  ``group`` (k,):
    each solution's coefficient set (default 0); ``values`` (F(x), DF(x)) if already evaluated — then
    ∂F^h/∂X at (1, x) is (d_i F_i − DF_i x, DF_i) (Euler's identity) instead of a second evaluation.

    >>> E = np.array([[2], [1], [0]])
    >>> F = PolySystem(E, np.array([[1.0, -2.0, 1.0]]))                       # (x − 1)²
    >>> G = PolySystem(E, np.array([[1e-4, -1.0, 1.0]]))                      # roots ≈ 1 and ≈ 9999
    >>> projective_singular(F, np.array([[1.0]]), 1e-6).tolist()
    [True]
    >>> projective_singular(G, np.array([[9998.9999]]), 1e-6).tolist()
    [False]
    """
    x = np.asarray(x, dtype=complex)
    if not len(x):
        return np.zeros(0, bool)
    X = np.concatenate([np.ones((len(x), 1)), x], 1)
    r = np.linalg.norm(X, axis=1, keepdims=True)
    X /= r
    if values is None:
        _, J = system_eval(F, X, group, projective=True)
    else:
        J = _projective_jacobian(F, x, r, *values)
    M = np.concatenate([J, X.conj()[:, None, :]], 1)
    return ratio_below(M, tol)


def _projective_jacobian(F: PolySystem, x, r, f, J):
    """∂F^h/∂X (k, n, n + 1) at X = (1, x)/r from f = F(x), J = DF(x) (k, n, n): at (1, x) the columns
    (d_i f_i − J_i · x, J_i) by Euler's identity Σ_j X_j ∂_j F_i^h = d_i F_i^h, each row then times
    r^{1 − d_i} (∂F_i^h is homogeneous of degree d_i − 1); d the degrees :func:`system_eval` homogenises with."""
    d = np.asarray(system_degrees(F), float)
    col0 = d * f - np.einsum("kij,kj->ki", J, x)
    return np.concatenate([col0[:, :, None], J], 2) * (r ** (1.0 - d))[:, :, None]


def ratio_below(M, tol: float) -> np.ndarray:
    """(k,) whether σ_min/σ_max < ``tol`` for each matrix of M (k, n, n) — the SVD only where the cheap bound
    σ_min/σ_max ≥ 1/(‖M‖_F ‖M⁻¹‖_F) (an inverse costs a third of an SVD) does not already say no (a margin
    of 1e-6 over the bound's rounding).

    >>> ratio_below(np.array([np.eye(2), np.diag([1.0, 1e-9])]), 1e-6).tolist()
    [False, True]
    """
    M = np.asarray(M)
    out = np.ones(len(M), bool)
    if not len(M):
        return out
    with np.errstate(all="ignore"):
        low = 1.0 / (np.linalg.norm(M, axis=(1, 2)) * inverse_norms(M))
    clear = np.isfinite(low) & (low >= tol * (1 + 1e-6))
    out[clear] = False
    rest = np.flatnonzero(~clear)
    if len(rest):
        sv = np.linalg.svd(M[rest], compute_uv=False)
        out[rest] = sv[:, -1] <= tol * np.maximum(sv[:, 0], 1e-300)
    return out


def _padded(x, sets, B: int):
    """(P (B, M, n) with NaN rows past each set's points, valid (B, M)): points x (N, n) of sets ``sets``
    (N,, ascending) laid out per set, M the largest set."""
    cut = np.searchsorted(sets, np.arange(B + 1))
    M = int(np.diff(cut).max(initial=0))
    pos = np.arange(len(x)) - cut[sets]
    P = np.full((B, M) + x.shape[1:], np.nan, dtype=x.dtype)
    P[sets, pos] = x
    valid = np.zeros((B, M), bool)
    valid[sets, pos] = True
    return P, valid


def _set_distances(P) -> np.ndarray:
    """‖P[b, i] − P[b, j]‖ (B, M, M) within each set (NaN at padding), summed one coordinate at a time."""
    d2 = np.zeros(P.shape[:2] + P.shape[1:2])
    for j in range(P.shape[2]):
        d2 += np.abs(P[:, :, None, j] - P[:, None, :, j]) ** 2
    return np.sqrt(d2)


def _chunks(B: int, M: int):
    """Slices of sets whose distance tables (B, M, M) stay below ≈ 4 million entries."""
    step = max(1, 4_000_000 // max(M * M, 1))
    return [slice(a, min(a + step, B)) for a in range(0, B, step)]


def _apart(P, valid, thr) -> np.ndarray:
    """(B,) True where every two points of a set are certainly farther apart than ``thr[b]`` — screened on
    one line: the projections Re(u · x) on a fixed complex unit vector u (complex, so that conjugate points
    differ) are 1-Lipschitz, so sorted neighbours more than thr apart there are more than thr apart in ℂⁿ.
    False only means "not shown by the screen"."""
    u = np.array([1.0, 1j]) @ np.random.default_rng(7).standard_normal((2, P.shape[2]))
    u /= np.linalg.norm(u)
    proj = np.where(valid, (P @ u).real, np.inf) if P.shape[2] else np.where(valid, 0.0, np.inf)
    proj.sort(axis=1)
    counted = np.arange(proj.shape[1] - 1)[None, :] < valid.sum(1)[:, None] - 1
    with np.errstate(invalid="ignore"):                 # ∞ − ∞ past each set's points: not counted
        return ~(counted & ~(np.diff(proj, axis=1) > thr[:, None])).any(1)


def _separated_sets(x, sets, beta, B: int) -> np.ndarray:
    """(B,) whether, in each set, the α-test balls (radius 2β about each x, where its zero lies) are pairwise
    disjoint: then the certified zeros are distinct.  A set with an uncertified point (β = ∞) is not
    separated; an empty set is.  Screened by :func:`_apart`, the distances computed where it cannot tell."""
    P, valid = _padded(x, sets, B)
    R, _ = _padded(2.0 * beta, sets, B)
    out = np.ones(B, bool)
    out[sets[~np.isfinite(beta)]] = False
    with np.errstate(invalid="ignore"):
        rest = np.flatnonzero(out & ~_apart(P, valid, 2.0 * np.nanmax(np.where(valid, R, 0.0), axis=1, initial=0.0)))
    for c in _chunks(len(rest), P.shape[1]):
        b = rest[c]
        d = _set_distances(P[b])
        pair = valid[b][:, :, None] & valid[b][:, None, :] & ~np.eye(P.shape[1], dtype=bool)
        with np.errstate(invalid="ignore"):
            out[b] = ~(pair & ~(d > R[b][:, :, None] + R[b][:, None, :])).any((1, 2))
    return out


def summarise_paths(Fsq: PolySystem, Ffull: PolySystem, X, status, patch, opts, ends=None) -> HomotopyResult:
    """The result of one coefficient set (``Fsq`` squared up, ``Ffull`` all equations) from its paths'
    projective end points X on the patch a · X = 1 and statuses; ``opts`` the tolerances of
    :func:`solve_polynomials` (residual_tol, real_tol, singular_tol, merge_tol, infinity_tol); ``ends``
    the (x, kind) of :func:`end_points` if already computed."""
    ends = end_points(Fsq, X, status, patch, opts) if ends is None else ends
    return summarise_batch(Fsq, Ffull, ends, opts, len(X), 1)[0]


def _merge_sets(xf, gf, B: int, merge_tol: float):
    """(solutions (M, n), their sets (M,), multiplicities (M,), their rows of xf (M,)): each set's end
    points xf (rows of set gf, ascending) merged by :func:`_cluster` — batched: a set whose points the line
    screen (:func:`_apart`) shows apart (the usual case) keeps them; only the others get a distance table,
    and are clustered if it has a near pair."""
    keep, mult = np.ones(len(xf), bool), np.ones(len(xf), np.int64)
    if not len(xf):
        return xf, gf, mult, np.zeros(0, np.int64)
    P, valid = _padded(xf, gf, B)
    scale = np.where(valid, merge_tol * (1.0 + np.linalg.norm(P, axis=2)), 0.0)
    rest = np.flatnonzero(~_apart(P, valid, scale.max(1, initial=0.0)))
    cut = np.searchsorted(gf, np.arange(B + 1))
    for c in _chunks(len(rest), P.shape[1]):
        with np.errstate(invalid="ignore"):
            near = _set_distances(P[rest[c]]) <= scale[rest[c]][:, :, None]
        for b, nb in zip(rest[c], near):
            m = cut[b + 1] - cut[b]
            if np.count_nonzero(nb) == m:                   # no near pair besides each point itself
                continue
            labels = _cluster(nb[:m, :m])
            first = np.unique(labels, return_index=True)[1]
            keep[cut[b]:cut[b + 1]] = False
            keep[cut[b] + first] = True
            mult[cut[b] + first] = np.bincount(labels)
    return xf[keep], gf[keep], mult[keep], np.flatnonzero(keep)


def _certify(Fsq: PolySystem, sols, sg, real, singular_tol: float, values):
    """(sols polished, singular, alpha, beta, certified, residual) — every solution α-tested: the real ones
    of real sets after real Newton, at the real point, the others where they are (:func:`end_points` left
    them at the rounding level: its Newton at t = 0, and the affine one where that stopped short; batched).  Only the ones not
    certified get :func:`projective_singular` (a certified zero is simple: at it DF is invertible, Smale's
    α-theorem), at their end points, and a singular one is put back there (Newton near a singular root may
    run off to another).  ``residual`` ‖F̃(x)‖∞ at the tested points from the α-test's evaluation (NaN at
    the singular ones); ``values`` (F̃, DF̃) at ``sols`` as given."""
    k = len(sols)
    real_coeffs = ~np.any(Fsq.coefficients.imag != 0, axis=(1, 2))[sg]     # real Newton: a real system only
    polish = real & real_coeffs
    alpha, beta, cert, resid = np.full(k, np.inf), np.full(k, np.inf), np.zeros(k, bool), np.full(k, np.nan)
    ends = sols.copy()
    if polish.any():
        sols[polish] = _newton(Fsq, sols[polish].real.astype(complex), sg[polish], 3).real
    for rows, vals in ((polish, None), (~polish, values)):
        if rows.any():
            a = alpha_test(Fsq, sols[rows], sg[rows], None if vals is None else (vals[0][rows], vals[1][rows]))
            alpha[rows], beta[rows], cert[rows], resid[rows] = a["alpha"], a["beta"], a["certified"], a["residual"]
    singular, test = np.zeros(k, bool), np.flatnonzero(~cert)
    if len(test):
        singular[test] = projective_singular(Fsq, ends[test], singular_tol, sg[test],
                                             None if values is None else (values[0][test], values[1][test]))
    sols[singular], alpha[singular], beta[singular], resid[singular] = ends[singular], np.inf, np.inf, np.nan
    return sols, singular, alpha, beta, cert, resid


def summarise_batch(Fsq: PolySystem, Ffull: PolySystem, ends, opts, S: int, B: int) -> list:
    """:func:`summarise_paths` for B coefficient sets at once — path i belongs to set i // S, ``ends`` the
    (x, kind) of :func:`end_points` for all B·S paths: the residuals, the singularity test, the polishing
    and the α-test are evaluated over all sets in one batch; only the merging of end points into distinct
    solutions is per set.  A list of B :class:`HomotopyResult`."""
    x, kind = ends
    gp = np.arange(len(x)) // max(S, 1)
    D = group_degrees(Fsq).max(1)
    fe = np.flatnonzero(kind == 0)
    xe, ge = x[fe], gp[fe]
    f, J = system_eval(Fsq, xe, ge) if len(fe) else (np.zeros((0, Fsq.n_eqs), complex), None)
    res = np.abs(f).max(1, initial=0)
    same = Ffull.coefficients.shape == Fsq.coefficients.shape and np.array_equal(Ffull.coefficients, Fsq.coefficients)
    full = res if same or not len(fe) else np.abs(system_eval(Ffull, xe, ge, jacobian=False)[0]).max(1, initial=0)
    bound = opts["residual_tol"] * (1 + np.linalg.norm(xe, axis=1)) ** D[ge]
    ended = np.isfinite(res) & (res <= bound)                   # a root of the squared-up system
    fin = ended & (full <= bound)                               # ... and of F itself
    sols, sg, mult, kept = _merge_sets(xe[fin], ge[fin], B, opts["merge_tol"])
    at = np.flatnonzero(fin)[kept]                                                  # sols' rows of f and J
    values = (f[at], J[at]) if len(fe) else None                                    # at sols: one evaluation
    real = np.abs(sols.imag).max(1, initial=0) <= opts["real_tol"] * (1 + np.linalg.norm(sols, axis=1))
    sols, singular, alpha, beta, cert, resid = _certify(Fsq, sols, sg, real, opts["singular_tol"], values)
    redo = np.flatnonzero(~np.isfinite(resid)) if same else np.arange(len(sols))   # the α-test evaluated Fsq
    if len(redo) and same and values is not None:                                 # the singular ones: not moved
        resid[redo] = np.abs(values[0][redo]).max(1, initial=0)
    elif len(redo):
        f = system_eval(Fsq if same else Ffull, sols[redo], sg[redo], jacobian=False)[0]
        resid[redo] = np.abs(f).max(1, initial=0)
    return _per_set(B, gp, kind, ge, ended, fin, sols, sg, mult, real, singular, cert, beta, alpha, resid)


def _per_set(B, gp, kind, ge, ended, fin, sols, sg, mult, real, singular, cert, beta, alpha, resid) -> list:
    """The B results of :func:`summarise_batch` from its per-path (gp, kind), per-end-point (ge, ended, fin)
    and per-solution arrays, each sorted by set: counts by ``np.bincount``, each set's solutions a slice."""
    def count(groups, weights=None):
        return np.bincount(groups, weights, minlength=B).astype(np.int64)

    paths, at_inf, e_n, f_n = count(gp), count(gp, kind == 1), count(ge, ended), count(ge, fin)
    k_n, real_n, sing_n = count(sg), count(sg, real), count(sg, singular)
    jumps_n, cert_real, cert_n = count(sg, (mult - 1) * ~singular), count(sg, cert & real), count(sg, cert)
    cut = np.searchsorted(sg, np.arange(B + 1))
    apart = _separated_sets(sols, sg, np.where(cert, beta, np.inf), B)
    out = []
    for b in range(B):
        m = slice(cut[b], cut[b + 1])
        failed = int(paths[b] - e_n[b] - at_inf[b])
        counts = dict(paths=int(paths[b]), finite_paths=int(f_n[b]), at_infinity=int(at_inf[b]), failed=failed,
                      extraneous=int(e_n[b] - f_n[b]), finite=int(k_n[b]), real=int(real_n[b]),
                      singular=int(sing_n[b]), path_jumps=int(jumps_n[b]), certified=int(cert_real[b]),
                      certified_all=int(cert_n[b]), separated=bool(apart[b]))
        out.append(HomotopyResult(sols[m], real[m], singular[m], mult[m], resid[m], cert[m], alpha[m], counts,
                                  bool(failed == 0 and jumps_n[b] == 0)))
    return out


def solve_polynomials(F: PolySystem, *, seed: int = 0, gamma: complex | None = None, tol: float = 1e-8,
                      residual_tol: float = 1e-8, real_tol: float = 1e-8, singular_tol: float = 1e-6,
                      merge_tol: float = 1e-6, infinity_tol: float = 1e-6, max_steps: int = 20000,
                      max_paths: int = 20000, retries: int = RETRIES):
    """All isolated solutions of ``F`` by the total-degree homotopy: a :class:`HomotopyResult`, or a list
    of them when ``F`` has several coefficient sets (groups, all tracked in one batch).

    ``seed`` fixes γ (unless ``gamma`` is given) and the squaring-up matrix; the other tolerances are on
    the normalised system in the caller's (dimensionless) variables.  A total degree above ``max_paths``
    raises InputError (this NumPy tracker holds every path in memory).  A coefficient set whose paths did
    not all end cleanly (a failure or a jump) is solved again with seed + 1, … (another γ, patch and
    squaring-up), up to ``retries`` times, keeping the run with the fewest failures and jumps;
    ``counts["retries"]`` says how many were run."""
    Fn = PolySystem(F.exponents, normalise_rows(F.coefficients))
    Fsq = square_up(Fn, seed)
    Fsq = PolySystem(Fsq.exponents, normalise_rows(Fsq.coefficients))
    rng = np.random.default_rng(seed)
    g = np.exp(2j * np.pi * rng.random()) if gamma is None else complex(gamma)
    D = int(np.prod(Fsq.degrees.astype(float)))
    if D * Fsq.n_groups > max_paths:
        raise InputError(f"the total-degree homotopy needs {D} paths per system (degrees {Fsq.degrees.tolist()}), "
                         f"{D * Fsq.n_groups} in all, more than max_paths={max_paths}: too large for this version "
                         "(see docs/homotopy.md)")
    starts = start_solutions(Fsq.degrees)
    B, D = Fsq.n_groups, len(starts)
    tr = track_paths(Fsq, np.tile(starts, (B, 1)), g, np.repeat(np.arange(B), D), seed=seed, tol=tol,
                     infinity_tol=infinity_tol, max_steps=max_steps)
    opts = dict(residual_tol=residual_tol, real_tol=real_tol, singular_tol=singular_tol, merge_tol=merge_tol,
                infinity_tol=infinity_tol)
    group = np.repeat(np.arange(B), D)
    hom = total_degree_homotopy(Fsq, g, tr.patch)
    use_homotopy(Fsq, hom)                                          # its t = 0 is Fsq: one structure throughout

    def track(X, a, b, gr, tol):
        out = track_compiled(hom, X, gr, tol=tol, infinity_tol=infinity_tol, max_steps=max_steps, t_start=a, t_end=b)
        return out[0], out[2]

    endgame = endgame_runner(track, hom.evaluate, projective_starts(np.tile(starts, (B, 1)), tr.patch), group)
    x, kind = end_points(Fsq, tr.X, tr.status, tr.patch, opts, group, hom.evaluate, endgame,
                         lambda X, g: newton_compiled(hom, X, g))
    out = summarise_batch(Fsq, Fn, (x, kind), opts, D, B)

    def again(bad, k):
        r = solve_polynomials(PolySystem(F.exponents, F.coefficients[bad]), seed=seed + k, tol=tol,
                              residual_tol=residual_tol, real_tol=real_tol, singular_tol=singular_tol,
                              merge_tol=merge_tol, infinity_tol=infinity_tol, max_steps=max_steps,
                              max_paths=max_paths, retries=0)
        return r if isinstance(r, list) else [r]

    out = with_retries(out, again, retries)
    return out[0] if B == 1 else out


def with_retries(results: list, again, retries: int = RETRIES) -> list:
    """``results`` with ``counts["retries"]``: each result whose paths did not all end cleanly (a failure,
    a jump, or an extraneous end of a parameter homotopy) is replaced by ``again(indices, k)`` (the same
    instances solved with seed + k: another γ, patch and squaring-up), k = 1 … ``retries``, where that run
    has fewer failures, jumps and extraneous ends."""
    out = [replace(r, counts=dict(r.counts, retries=0)) for r in results]
    for k in range(1, retries + 1):
        bad = [i for i, r in enumerate(out) if not r.complete]
        if not bad:
            break
        for i, r in zip(bad, again(bad, k)):
            if _flaws(r) < _flaws(out[i]):
                out[i] = replace(r, counts=dict(r.counts, retries=k))
    return out


def _flaws(r: HomotopyResult) -> int:
    return r.counts["failed"] + r.counts["path_jumps"] + r.counts["extraneous"]
