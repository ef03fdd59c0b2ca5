"""The power-series endgame: the end point of a path that ends at a singular solution.

Near t = 0 every path x(t) of a polynomial homotopy has a convergent Puiseux expansion: x is analytic
in s = t^(1/c), c the path's *cycle number* (how many times it winds around t = 0 before closing up).
A path to a nonsingular solution has c = 1 and Newton's method at t = 0 refines its end point to full
precision; at a singular solution (a double root, a multiple point — a mechanism at a singular
configuration) Newton converges only linearly and stops at about √ε.  The endgame (Morgan, Sommese &
Wampler, *A power series method for computing singular solutions to nonlinear analytic systems*,
Numer. Math. 63, 1992; Bates, Hauenstein, Sommese & Wampler, *Numerically Solving Polynomial Systems
with Bertini*, 2013, §3.3) samples the path at t_k = t_e r^k with its velocity dx/dt, estimates

    c = round( log r / log( ‖x_{k+1} − x_{k+2}‖ / ‖x_k − x_{k+1}‖ ) )  ∈ [1, max_cycle]        (1)

(x − x* ≈ a t^(1/c): successive differences shrink by r^(1/c)), and extrapolates to s = 0 with the cubic
Hermite interpolant in s through the last two samples, dx/ds = c s^(c−1) dx/dt:

    x*(0) = H₀₀(u) x_k + H₁₀(u) h v_k + H₀₁(u) x_{k+1} + H₁₁(u) h v_{k+1},
    h = s_{k+1} − s_k, u = −s_k / h                                                              (2)

(H the cubic Hermite basis), applied to the projective point X on the tracking patch, so that a path
to infinity (X₀ → 0) is extrapolated like any other.  A path is done when two successive estimates agree to ``tol``
(relative to 1 + ‖x*‖); the others go on sampling, up to ``max_samples``, and keep the estimate whose
successor agreed best — the samples' own accuracy (ε times the growing condition number near a singular
end) limits how well estimates can agree.  :func:`~linkwork.homotopy.solve.end_points` takes an
estimate whose agreement is within ENDGAME_ACCEPT, else Newton's end point.

>>> import numpy as np
>>> from linkwork.homotopy import PolySystem, solve_polynomials
>>> E = np.array([[2, 0], [1, 0], [0, 1], [0, 0]])
>>> F = PolySystem(E, np.array([[1.0, -2.0, 0.0, 1.0], [0.0, 0.0, 1.0, -2.0]]))   # (x − 1)², y − 2
>>> r = solve_polynomials(F)
>>> r.counts["finite"], r.multiplicity.tolist(), bool(np.abs(r.solutions - [1, 2]).max() < 1e-10)
(1, [2], True)
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .tracker import REACHED, batched_solve

__all__ = ["power_series_endgame", "hermite_at_zero", "cycle_number", "endgame_runner", "ENDGAME_START",
           "ENDGAME_ACCEPT"]

#: where the endgame's samples start (t_e): Bertini's default endgame boundary
ENDGAME_START = 0.1
#: the agreement of successive estimates (relative) below which an endgame estimate beats Newton's
#: end point (which reaches about √ε ≈ 1e-8 at a double root, ε^(1/3) at a triple one)
ENDGAME_ACCEPT = 1e-9


def hermite_at_zero(s0, x0, v0, s1, x1, v1) -> np.ndarray:
    """Equation (2): the cubic Hermite interpolant through (s0, x0, dx/ds = v0), (s1, x1, v1) at s = 0
    (rows of x, v (N, n); s (N,)).

    >>> s0, s1 = np.array([0.5]), np.array([0.25])
    >>> f, df = (lambda s: 2 + s - s**3), (lambda s: 1 - 3 * s**2)                  # a cubic: exact
    >>> float(hermite_at_zero(s0, f(s0)[:, None], df(s0)[:, None], s1, f(s1)[:, None], df(s1)[:, None])[0, 0])
    2.0
    """
    h = (s1 - s0)[:, None]
    u = -s0[:, None] / h
    h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
    h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 * x0 + h10 * h * v0 + h01 * x1 + h11 * h * v1


def cycle_number(x0, x1, x2, ratio: float, max_cycle: int) -> np.ndarray:
    """Equation (1) from three samples x(t), x(r t), x(r² t) (rows (N, n)); 1 where the differences do
    not shrink (or vanish: the path has arrived)."""
    d0 = np.linalg.norm(x0 - x1, axis=1)
    d1 = np.linalg.norm(x1 - x2, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.log(ratio) / np.log(d1 / d0)
    return np.where(np.isfinite(c) & (c > 0), np.clip(np.rint(c), 1, max_cycle), 1).astype(np.int64)


def _velocity(evaluate, X, t, group):
    """The Davidenko velocity dX/dt = −H_X⁻¹ H_t at projective points X (on the patch)."""
    _, HX, Ht = evaluate(X, np.full(len(X), t), group)
    return -batched_solve(HX, Ht)


def power_series_endgame(evaluate: Callable, track_to: Callable, X, group, *, t_e: float = ENDGAME_START,
                         ratio: float = 0.25, tol: float = 1e-11, max_samples: int = 14, max_cycle: int = 8):
    """(X (N, n + 1), cycle (N,), agreement (N,)): the projective end points at t = 0 (on the patch) of
    paths given at t = ``t_e`` as projective points X (N, n + 1), by equations (1)–(2) applied to X —
    bounded and analytic in s also on a path to infinity (X₀ → 0) — and how well that estimate agreed
    with the next, relative to ‖X‖ (inf: fewer than two estimates).  ``evaluate(X, t, group)`` → (H, H_X, H_t) of
    the homotopy; ``track_to(X, t_from, t_to, group)`` → (X, status) tracks rows from t_from to t_to.
    A path whose tracking fails stops with the estimates it has."""
    X = np.array(X, dtype=complex)
    group = np.asarray(group, np.int64)
    N, n = X.shape
    est, cyc = np.full((N, n), np.nan + 0j), np.ones(N, np.int64)
    best, best_x, best_c = np.full(N, np.inf), np.full((N, n), np.nan + 0j), np.ones(N, np.int64)
    done, alive = np.zeros(N, bool), np.ones(N, bool)
    hist: list = []                                       # (t, x, dx/dt) per sample, rows over the paths
    t = float(t_e)
    for k in range(max_samples):
        act = np.flatnonzero(alive & ~done)
        if not len(act):
            break
        x, v = np.full((N, n), np.nan + 0j), np.full((N, n), np.nan + 0j)
        x[act], v[act] = X[act], _velocity(evaluate, X[act], t, group[act])
        hist.append((t, x, v))
        if len(hist) >= 3:
            (ta, xa, va), (tb, xb, vb) = hist[-2], hist[-1]
            c = cycle_number(hist[-3][1][act], xa[act], xb[act], ratio, max_cycle)
            sa, sb = ta ** (1.0 / c), tb ** (1.0 / c)
            new = hermite_at_zero(sa, xa[act], _dxds(va[act], ta, c), sb, xb[act], _dxds(vb[act], tb, c))
            with np.errstate(invalid="ignore"):
                diff = np.linalg.norm(new - est[act], axis=1) / np.linalg.norm(new, axis=1)
            better = diff < best[act]
            b = act[better]
            best[b], best_x[b], best_c[b] = diff[better], new[better], c[better]
            est[act], cyc[act] = new, c
            done[act[diff <= tol]] = True
        if k + 1 < max_samples:
            go = np.flatnonzero(alive & ~done)
            if len(go):
                X[go], status = track_to(X[go], t, t * ratio, group[go])
                alive[go[status != REACHED]] = False
            t *= ratio
    return best_x, best_c, best


def _dxds(v, t: float, c) -> np.ndarray:
    """dx/ds = dx/dt · dt/ds with t = s^c: c s^(c−1) dx/dt, s = t^(1/c)."""
    s = t ** (1.0 / c)
    return (c * s ** (c - 1.0))[:, None] * v


def endgame_runner(track: Callable, evaluate: Callable, X_start, group, *, tol: float = 1e-11,
                   lead_tol: float = 1e-8) -> Callable:
    """``run(idx)`` → (X (k, n + 1), agreement (k,)) for :func:`~linkwork.homotopy.solve.end_points`: the paths
    ``idx`` tracked again from their start points X_start[idx] at t = 1 to 2 t_e at the tracking accuracy
    ``lead_tol``, on to t_e at ``tol`` (``track(X, t_from, t_to, group, tol)`` → (X, status)), then
    :func:`power_series_endgame` with samples tracked to ``tol``.  Only the samples need ``tol``: the whole
    path at 1e-11 took the 6-UPS Stewart–Gough's singular ends 46 steps and 65 rejections, and lost 36 of 84."""
    X_start, group = np.asarray(X_start), np.asarray(group, np.int64)

    def run(idx):
        idx = np.asarray(idx, np.int64)
        x = np.full((len(idx), X_start.shape[1]), np.nan + 0j)
        ok = np.full(len(idx), np.inf)
        Xe, status = track(X_start[idx], 1.0, 2 * ENDGAME_START, group[idx], lead_tol)
        on = np.flatnonzero(status == REACHED)
        if len(on):
            Xe[on], status[on] = track(Xe[on], 2 * ENDGAME_START, ENDGAME_START, group[idx][on], tol)
        at = np.flatnonzero(status == REACHED)
        if len(at):
            x[at], _, ok[at] = power_series_endgame(
                evaluate, lambda X, a, b, g: track(X, a, b, g, tol), Xe[at], group[idx][at])
        return x, ok

    return run
