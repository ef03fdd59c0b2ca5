"""Monodromy: the start set of a parameter family from one solution, by loops in parameter space.

A family F(x; p) (:class:`~linkwork.homotopy.parameter.ParameterFamily`) whose incidence variety
V = {(x, p) : F(x; p) = 0} is irreducible has the same N isolated solutions over every generic p, and
carrying them along a closed loop in parameter space permutes them: the monodromy group acts on the
fibre, and for an irreducible V it acts transitively (Sommese & Wampler 2005, §A.12; Duff, Hill, Jensen,
Lee, Leykin & Sommars, *Solving polynomial systems via homotopy continuation and monodromy*, IMA J.
Numer. Anal. 39, 2019).  So from one point (x₀, p₀) of V — easy to find: Gauss–Newton on F(x; p) = 0 in
x *and* p together, an underdetermined system (:func:`seed_point`) — repeated loops

    p₀ → p₁ → p₂ → p₀      (p₁, p₂ random complex, each edge a gamma-trick parameter homotopy)

find every solution over p₀: N paths per loop instead of the total degree Π d_i.

**Classes.** With ``classify`` (x (K, n) → keys (K, r)), solutions with equal keys are one class and
only one representative of each is kept and tracked — for a mechanism, the output body's pose, so the
two x-y-z angle triples of one rotation, or a universal joint turned over, are one posture.  This is
sound when the equivalence comes from the family itself (the classes are carried along every path, as
the keys are functions of the solution), which is what a coordinate double or a joint flip is.

**Stopping, and the evidence.** The loops stop when ``stable_loops`` (10) consecutive *clean* loops add no
new class (HomotopyContinuation.jl's criterion, whose default ``max_loops_no_progress`` is 5; with 5, a test
here stopped at 8 of a dense system's 9 solutions when the loop points were near p₀), or at ``target``
classes if the caller knows the count.  A loop is clean when every known solution's path came back: it
then permutes the known set, and a set that is not the whole fibre is left invariant only by the
permutations of a subgroup — a loop that lost paths says nothing, and neither counts nor resets (before
this rule, a random 6R arm's loops, whose edges lost 27 to 30 of 30 paths, "stabilised" at 30 of 32).
Then ``fresh`` further random points of V (new Gauss–Newton seeds, which fall on any component of V) are
carried to p₀, and each must land on a known class (a fresh path that fails checks nothing; after 3 ×
``fresh`` tries the count is not stable): a check that V has no second component the loops could not
reach; a new class found this way restarts the loops.  Both are evidence, not proof (no trace test in this
version); :class:`MonodromyResult` records the loops, the clean ones, the paths tracked, the failed paths
and whether the count stabilised.

>>> E = np.array([[2, 0], [0, 2], [1, 1], [0, 0], [1, 0]])            # x² + y² − p₀, x y − p₁
>>> def coeffs(P):
...     P = np.atleast_2d(P); one, zero = np.ones(len(P)), np.zeros(len(P))
...     return np.stack([np.stack([one, one, zero, -P[:, 0], zero], -1),
...                      np.stack([zero, zero, one, -P[:, 1], zero], -1)], 1)
>>> fam = ParameterFamily(E, coeffs, 2)
>>> x0, p0 = seed_point(fam, np.array([0.3 + 0.2j, -0.7 + 0.4j]), np.array([1.0, 0.5 + 0.1j]))
>>> res = monodromy_solve(fam, x0, p0, seed=1)
>>> len(res.solutions), res.stable                                  # x² + y² = p₀, x y = p₁: 4 points
(4, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConvergenceError, InputError
from .parameter import RETRY_STEPS, ParameterFamily, StartSet, track_parameters, wide_gamma
from .system import PolySystem

__all__ = ["MonodromyResult", "seed_point", "monodromy_solve", "start_set_by_monodromy"]


@dataclass(frozen=True)
class MonodromyResult:
    """``solutions`` (N, n) over ``p`` (k,) (one per class), ``loops`` run, ``paths`` tracked in all,
    ``failed`` paths (ended nowhere usable), ``stable`` (the stopping criterion was met, not the loop
    limit), ``fresh_checked`` fresh points of V carried to p that all landed on known classes, and
    ``history``: the number of classes after each loop, ``clean`` loops (every path arrived)."""

    solutions: np.ndarray
    p: np.ndarray
    loops: int
    paths: int
    failed: int
    stable: bool
    fresh_checked: int
    history: tuple
    clean: int = 0

    def __repr__(self) -> str:
        """One line: ``MonodromyResult(16 solutions in 6 unknowns, 9 loops, 300 paths, 9 clean, 0 failed, stable)``."""
        k, n = np.shape(self.solutions)[0], np.shape(self.solutions)[-1]
        return (f"MonodromyResult({k} solutions in {n} unknowns, {self.loops} loops, {self.paths} paths, "
                f"{self.clean} clean, {self.failed} failed, {'stable' if self.stable else 'not stable'})")


def _fp(family: ParameterFamily, x, p, p_scale):
    """(F (m,), F_x (m, n), F_p (m, k)) at one point, rows normalised at p; F_p by central differences
    (C is holomorphic in p, so this is the complex derivative) with steps 1e-6 × p_scale."""
    C = family.coefficients(p[None])
    w = np.abs(C).max(-1, keepdims=True)
    w = np.where(w > 0, w, 1.0)
    F, J = PolySystem(family.exponents, C / w).evaluate(x[None])
    k = len(p)
    h = 1e-6 * p_scale
    Pp = p[None] + np.diag(h)
    Pm = p[None] - np.diag(h)
    Cd = (family.coefficients(Pp) - family.coefficients(Pm)) / (2 * h[:, None, None]) / w
    mon = PolySystem(family.exponents, Cd).evaluate(np.repeat(x[None], k, 0), np.arange(k), jacobian=False)[0]
    return F[0], J[0], mon.T


def seed_point(family: ParameterFamily, x, p, *, p_scale=None, iters: int = 60, tol: float = 1e-13):
    """(x₀, p₀): a point of the incidence variety F(x; p) = 0 near (x, p) (complex), by Gauss–Newton
    with minimum-norm steps in (x, p / p_scale) together, then Newton in x alone at the reached p₀
    (so x₀ is a solution to rounding).  ConvergenceError, with the residual, if it does not converge
    or ends on a singular solution (σ_min/σ_max of F_x below 1e-8)."""
    x = np.array(x, dtype=complex)
    p = np.array(p, dtype=complex)
    s = np.ones(len(p)) if p_scale is None else np.asarray(p_scale, dtype=float)
    r = np.inf
    for _ in range(iters):
        F, Jx, Jp = _fp(family, x, p, s)
        r = float(np.abs(F).max())
        if r <= tol:
            break
        step = np.linalg.lstsq(np.concatenate([Jx, Jp * s], 1), F, rcond=None)[0]
        x, p = x - step[:len(x)], p - s * step[len(x):]
    for _ in range(4):
        F, Jx, _ = _fp(family, x, p, s)
        x = x - np.linalg.lstsq(Jx, F, rcond=None)[0]
    F, Jx, _ = _fp(family, x, p, s)
    r = float(np.abs(F).max())
    sv = np.linalg.svd(Jx, compute_uv=False)
    if not (r <= 1e3 * tol and sv[-1] > 1e-8 * sv[0]):
        raise ConvergenceError(f"monodromy: no clean point of the incidence variety near the start "
                               f"(residual {r:.3g}, σ_min/σ_max {sv[-1] / max(sv[0], 1e-300):.3g})")
    return x, p


def _new_classes(keys_known, keys, tol):
    """Indices of ``keys`` (K, r) that differ from every known key and from each other (relative tol)."""
    out: list[int] = []
    known = list(keys_known)
    for i, k in enumerate(keys):
        scale = 1.0 + np.abs(k).max(initial=0.0)
        if all(np.abs(k - q).max() > tol * scale for q in known):
            out.append(i)
            known.append(k)
    return out


def _carry(family, sols, p_from, p_to, seed, tries: int = 3):
    """The distinct finite end points over p_to of the paths from ``sols`` over p_from, how many paths
    failed (or were lost to a merge) and how many were tracked in all — the edge tracked again along
    another arc (another γ, the retries' careful steps) while paths were lost, up to ``tries`` runs,
    keeping the run that lost fewest (one run's paths: a permutation only if none was lost).  The strict corrector: tracker eq. (2) is for
    solves from a start set."""
    if not len(sols):
        return sols, 0, 0
    best, lost = sols[:0], len(sols) + 1
    for k in range(tries):
        steps = RETRY_STEPS if k else dict(corrector="strict")
        [r] = track_parameters(family, StartSet(sols, p_from, np.zeros(3, np.int64)), p_to[None],
                               seed=seed + 7919 * k, gamma=wide_gamma(seed + 7919 * k), **steps)
        if len(sols) - len(r.solutions) < lost:
            best, lost = r.solutions, len(sols) - len(r.solutions)
        if not lost:
            break
    return best, lost, (k + 1) * len(sols)


def monodromy_solve(family: ParameterFamily, x0, p0, *, random_parameters: Callable[[int], np.ndarray] | None = None,
                    classify: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                    fresh_points: Callable[[int], tuple] | None = None, seed: int = 0,
                    stable_loops: int = 10, max_loops: int = 200, target: int | None = None,
                    fresh: int = 5, key_tol: float = 1e-6) -> MonodromyResult:
    """Every class of solutions over p₀ from one solution x₀ (see the module).

    ``random_parameters(i)``: the i-th random complex parameter point (default: a complex normal times
    1 + |p₀|, far apart, so that a loop winds around many branch points); ``classify(x, p)``: class keys (K, r) of solutions x (K, n) over p (default: x);
    ``fresh_points(i)``: the i-th fresh point (x, p) of V (default: :func:`seed_point` from random
    complex starts near (x₀, p₀)).  Stops after ``stable_loops`` loops without a new class, at
    ``target`` classes, or after ``max_loops`` (then ``stable`` is False)."""
    x0 = np.asarray(x0, dtype=complex).reshape(1, -1)
    p0 = np.asarray(p0, dtype=complex).reshape(family.n_params)
    if x0.shape[1] != family.exponents.shape[1]:
        raise InputError(f"monodromy_solve: x0 has {x0.shape[1]} entries, the family {family.exponents.shape[1]} unknowns")
    rng = np.random.default_rng(seed)
    scale = 1.0 + np.abs(p0)
    rand = random_parameters or (lambda i: scale * (rng.standard_normal(len(p0)) + 1j * rng.standard_normal(len(p0))))
    key = classify or (lambda x, p: x)

    def fresh_default(i):
        xs = x0[0] + 0.5 * (rng.standard_normal(x0.shape[1]) + 1j * rng.standard_normal(x0.shape[1]))
        return seed_point(family, xs, rand(10_000 + i), p_scale=scale)

    fresh_points = fresh_points or fresh_default
    sols, keys = x0, key(x0, p0)

    def absorb(points) -> int:
        """Add the points of classes not yet known (keys computed once); how many were new."""
        nonlocal sols, keys
        if not len(points):
            return 0
        kp = key(points, p0)
        new = _new_classes(keys, kp, key_tol)
        if new:
            sols, keys = np.concatenate([sols, points[new]]), np.concatenate([keys, kp[new]])
        return len(new)

    loops = paths = failed = checked = quiet = clean = 0
    history: list[int] = []
    stable, n_fresh = False, 0
    while loops < max_loops:
        if target is not None and len(sols) >= target or quiet >= stable_loops:
            if checked >= fresh:
                stable = True
                break
            if n_fresh >= 3 * fresh:                    # the fresh points' paths keep failing: not stable
                break
            xf, pf = fresh_points(n_fresh)
            n_fresh += 1
            xe, lost, tracked = _carry(family, np.atleast_2d(xf), pf, p0, seed + 7 * n_fresh + 100_003)
            paths, failed = paths + tracked, failed + lost
            if absorb(xe):
                quiet = checked = n_fresh = 0
            elif not lost:                              # a path that failed checked nothing
                checked += 1
            continue
        p1, p2 = rand(2 * loops), rand(2 * loops + 1)
        cur, lost_total = sols, 0
        for k, (a, b) in enumerate(((p0, p1), (p1, p2), (p2, p0))):
            cur, lost, tracked = _carry(family, cur, a, b, seed + 3 * loops + k + 1)
            paths, lost_total = paths + tracked, lost_total + lost
        failed += lost_total
        loops += 1
        clean += lost_total == 0
        if absorb(cur):
            quiet = 0
        elif lost_total == 0:                           # only a loop that carried every known solution
            quiet += 1                                  # back (a permutation of them) is evidence
        history.append(len(sols))
    return MonodromyResult(sols, p0, loops, paths, failed, stable, checked, tuple(history), clean)


def start_set_by_monodromy(family: ParameterFamily, x0, p0, **options) -> StartSet:
    """The :class:`StartSet` (one solution per class over p₀) of :func:`monodromy_solve`;
    ConvergenceError if the loops did not stabilise.  ``counts`` = [classes, loops, paths tracked]."""
    res = monodromy_solve(family, x0, p0, **options)
    if not res.stable:
        raise ConvergenceError(f"monodromy did not stabilise: {len(res.solutions)} solutions after {res.loops} loops "
                               f"({res.paths} paths, {res.failed} failed); history {list(res.history)[-10:]}")
    sols = np.array(res.solutions, dtype=complex)
    return StartSet(sols, res.p, np.array([len(sols), res.loops, res.paths], np.int64))
