"""Path tracking for the total-degree homotopy with the gamma trick, batched over paths.

Target F (n polynomials, degrees d_i, in n unknowns), start system G_i(x) = x_i^{d_i} − 1 with
its D = Π d_i known roots (products of roots of unity), and

    H(x, t) = (1 − t) · F(x) + t · γ · G(x),      γ a random complex number, |γ| = 1,

tracked from t = 1 (x a root of G) to t = 0 (a root of F or a path to infinity).  For all γ outside
a finite set of real curves — so with probability one — the paths are smooth for t ∈ (0, 1] and
every isolated root of F is the end of at least one path (Sommese & Wampler, *The Numerical
Solution of Systems of Polynomials*, 2005, §8.4; Bates, Hauenstein, Sommese & Wampler,
*Numerically Solving Polynomial Systems with Bertini*, 2013, ch. 2).

The paths are tracked in projective coordinates X = (X₀, X₁, …, X_n), x = X[1:]/X₀, on a random
affine patch a · X = 1 (Bertini's and HomotopyContinuation.jl's choice): F_i^h(X) = X₀^{d_i} F_i(X[1:]/X₀),
G_i^h = X_i^{d_i} − X₀^{d_i}, and the square system [(1 − t) F^h + t γ G^h; a · X − 1] in n + 1 unknowns.
A path to infinity then stays bounded and ends at X₀ = 0 instead of overflowing.

Each step: a fourth-order Runge–Kutta predictor on the Davidenko equation
dX/dt = −H_X⁻¹ H_t (H_t = [γ G^h − F^h; 0]), then at most ``corrector_iters`` Newton corrections
X ← X − H_X⁻¹ H at the new t, stopping as soon as ‖ΔX‖ ≤ ``tol`` ‖X‖ (the tracking accuracy; the end
points are refined to full precision by Newton at t = 0 afterwards).  Each correction also solves for
the velocity −H_X⁻¹ H_t at its point (the same matrix, a second right-hand side), so the next step's k1
is the last correction's velocity — within ``tol`` ‖X‖ of the accepted point — and after a rejected
step the k1 at the unchanged (X, t) is kept: three evaluations per RK4 step instead of four.  A step is accepted when the
corrections converge, shrink (‖ΔX_{k+1}‖ ≤ ½ ‖ΔX_k‖, the path-jumping guard) and the first one is small
(≤ ``max_correction`` ‖X‖).  The step size follows the predictor's error: the first correction
e = ‖ΔX₁‖/‖X‖ is RK4's local error, O(h⁵), so the next step is

    h ← h · clip(0.9 (ρ / e)^(1/5), ¼, 2)     (ρ = ``step_error``; at most ``max_step``),      (1)

and a rejected step is at least halved.  With ``corrector="estimate"`` a later correction also ends them when

    ‖ΔX_k‖ θ / (1 − θ) ≤ tol ‖X‖,      θ = ‖ΔX_k‖ / ‖ΔX_{k−1}‖ < 1,                       (2)

the a-posteriori bound on the error left by an iteration that contracts by θ (Deuflhard, *Newton Methods
for Nonlinear Problems*, 2004, §1.2): on the usual step (‖ΔX₁‖ ~ 10⁻³, ‖ΔX₂‖ ~ 10⁻⁶) one correction
fewer — on steps that end above t = ``ESTIMATE_UNTIL`` (0.1) only: nearer the end, where paths end
singular or at infinity, the rule is strict (with (2) to t = 0 one PUMA target lost one of its 8
solutions).  The parameter homotopy from a cached start set uses it; the start-set builders (total
degree, monodromy), retries and endgames keep "strict".  Status per path: REACHED (t = 0); INFINITY (t below
``endgame_t`` with |X₀| < ``infinity_tol`` ‖X‖); ENDGAME (h fell below ``min_step`` once t <
``endgame_t``: the usual sign of a singular end point, left to the caller's Newton step); FAILED (h below
``min_step`` earlier, or ``max_steps`` steps).

>>> import numpy as np
>>> from linkwork.homotopy.system import PolySystem
>>> E = np.array([[2], [0]]); F = PolySystem(E, np.array([[1.0, -4.0]]))      # x² − 4
>>> r = track_paths(F, start_solutions([2]), gamma=np.exp(0.7j))
>>> sorted(np.round(r.x[:, 0].real, 10).tolist()), r.status.tolist()            # both REACHED
([-2.0, 2.0], [1, 1])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .compiled import (ENDGAME, ESTIMATE_UNTIL, FAILED, INFINITY, REACHED, TRACKING, corrector_rule,
                       total_degree_homotopy, track_compiled)
from .system import PolySystem, monomials

__all__ = ["TrackResult", "start_solutions", "track_paths", "track", "homotopy_eval", "batched_solve",
           "projective_terms", "projective_starts", "random_patch", "step_factor", "remaining_error",
           "TRACKING", "REACHED", "INFINITY", "ENDGAME", "FAILED"]


@dataclass(frozen=True)
class TrackResult:
    """Where each path ended: ``X`` (N, n + 1) projective (X₀ ≈ 0: at infinity; else x = X[1:] / X₀),
    ``t`` (N,), ``status`` (N,) (REACHED, ENDGAME, FAILED), ``steps`` and ``rejected`` (N,) counts,
    ``gamma`` the γ used, ``patch`` the affine patch a (a · X = 1)."""

    X: np.ndarray
    t: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    rejected: np.ndarray
    gamma: complex
    patch: np.ndarray

    @property
    def x(self) -> np.ndarray:
        """The affine end points X[1:] / X₀ (N, n) (inf/nan at infinity)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.X[:, 1:] / self.X[:, :1]


def start_solutions(degrees) -> np.ndarray:
    """The D = Π d_i roots (D, n) of G_i = x_i^{d_i} − 1: every combination of d_i-th roots of unity.

    >>> start_solutions([2, 1]).real.round(12).tolist()
    [[1.0, 1.0], [-1.0, 1.0]]
    """
    degrees = [int(d) for d in degrees]
    if any(d < 1 for d in degrees):
        raise InputError(f"start_solutions: every degree must be at least 1, got {degrees}")
    roots = [np.exp(2j * np.pi * np.arange(d) / d) for d in degrees]
    grid = np.meshgrid(*roots, indexing="ij")
    return np.stack([g.ravel() for g in grid], -1)


def batched_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A⁻¹ b for stacks A (N, n, n), b (N, n); an exactly singular A gets its least-squares answer."""
    try:
        return np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return np.stack([np.linalg.lstsq(a, v, rcond=None)[0] for a, v in zip(A, b)])


def projective_eval(F: PolySystem, X, group):
    """(F^h (N, m), ∂F^h/∂X (N, m, n+1)): the homogenised system F_i^h(X₀, X) = X₀^{d_i} F_i(X / X₀)
    at points X = (X₀, X₁, …, X_n) (N, n + 1), term by term (no division by X₀)."""
    C = F.coefficients[0][None] if group is None or F.n_groups == 1 else F.coefficients[np.asarray(group)]
    return projective_terms(F.exponents, F.degrees, X, C)[:2]


def projective_terms(E, degrees, X, C, *extra):
    """(F^h (N, m), ∂F^h/∂X (N, m, n+1), *G^h (N, m)): the homogenisation (degrees d fixed) of the
    polynomials with coefficients C (N or 1, m, T) on exponents E (T, n) at X (N, n + 1), and of each
    further coefficient array in ``extra`` (values only: e.g. ∂C/∂t for H_t)."""
    mon, dmon = monomials(E, X[:, 1:])
    p = np.maximum(np.asarray(degrees)[:, None] - E.sum(1)[None, :], 0)                 # (m, T)
    X0 = X[:, 0][:, None, None]
    P0, dP0 = X0 ** p[None], p[None] * X0 ** np.maximum(p - 1, 0)[None]
    CP = C * P0
    f = np.einsum("nmt,nt->nm", CP, mon)
    J = np.empty(f.shape + (X.shape[1],), dtype=complex)
    J[..., 0] = np.einsum("nmt,nt->nm", C * dP0, mon)
    J[..., 1:] = np.einsum("nmt,ntj->nmj", CP, dmon)
    return (f, J) + tuple(np.einsum("nmt,nt->nm", G * P0, mon) for G in extra)


def homotopy_eval(F: PolySystem, d: np.ndarray, gamma: complex, patch: np.ndarray, X, t, group):
    """(H (N, n+1), H_X (N, n+1, n+1), H_t (N, n+1)) of H = [(1 − t) F^h + t γ G^h; a·X − 1] at points X,
    times t, with G_i^h = X_i^{d_i} − X₀^{d_i} and the affine patch a·X = 1."""
    f, J = projective_eval(F, X, group)
    X0, x = X[:, :1], X[:, 1:]
    G = x ** d - X0 ** d
    n = x.shape[1]
    a, b = (1.0 - t)[:, None], (t * gamma)[:, None]
    H = np.concatenate([a * f + b * G, (X @ patch - 1.0)[:, None]], 1)
    HX = np.zeros((len(X), n + 1, n + 1), dtype=complex)
    HX[:, :n] = a[..., None] * J
    idx = np.arange(n)
    HX[:, idx, idx + 1] += b * d * x ** np.maximum(d - 1, 0)
    HX[:, :n, 0] -= b * d * X0 ** np.maximum(d - 1, 0)
    HX[:, n] = patch
    Ht = np.concatenate([gamma * G - f, np.zeros((len(X), 1))], 1)
    return H, HX, Ht


def _velocity(ev, X, t, group):
    _, HX, Ht = ev(X, t, group)
    return -batched_solve(HX, Ht)


def _rk4(ev, X, t, dt, group, k1):
    """RK4 from X at t over dt; ``k1`` the velocity at (X, t) (from the last correction of the step
    before, or evaluated by the caller)."""
    k2 = _velocity(ev, X + 0.5 * dt[:, None] * k1, t + 0.5 * dt, group)
    k3 = _velocity(ev, X + 0.5 * dt[:, None] * k2, t + 0.5 * dt, group)
    k4 = _velocity(ev, X + dt[:, None] * k3, t + dt, group)
    return X + dt[:, None] / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def _correct(ev, X, t, group, iters, tol, max_correction, estimate=None):
    """Newton on H(·, t), each path stopping when converged: (X, ok (N,), e (N,), V (N, n + 1)) — ok when
    converged, contracting and the first step small; e = ‖ΔX₁‖/‖X‖, the predictor's relative error; V the
    velocity −H_X⁻¹ H_t at the last point Newton evaluated (within tol ‖X‖ of the result: the next
    step's k1, one evaluation saved per step)."""
    X = np.array(X)
    N = len(X)
    ok, done = np.ones(N, bool), np.zeros(N, bool)
    prev, first = np.zeros(N), np.full(N, np.nan)
    V = np.full(X.shape, np.nan + 0j)
    for k in range(iters):
        a = np.flatnonzero(~done)
        if not len(a):
            break
        H, HX, Ht = ev(X[a], t[a], group[a])
        both = batched_solve_2(HX, H, -Ht)
        dX, V[a] = both[..., 0], both[..., 1]
        X[a] = X[a] - dX
        nd = np.linalg.norm(dX, axis=1)
        scale = np.linalg.norm(X[a], axis=1)
        ok[a] &= np.isfinite(nd)
        if k == 0:
            ok[a] &= nd <= max_correction * scale
            with np.errstate(divide="ignore", invalid="ignore"):
                first[a] = nd / scale
        else:
            ok[a] &= nd <= 0.5 * prev[a]
        done[a] |= nd <= tol * scale
        if estimate is not None and k > 0:                      # (N,): where the bound (2) may end them
            done[a] |= estimate[a] & (remaining_error(nd, prev[a]) <= tol * scale)
        prev[a] = nd
    return X, ok & done, first, V


def remaining_error(nd, prev):
    """The a-posteriori bound (2) of the module on the error left after a Newton correction of size ``nd``
    that followed one of size ``prev``: nd θ / (1 − θ), θ = nd / prev (∞ unless 0 ≤ θ < 1).

    >>> remaining_error(np.array([1e-6, 1e-3, 2.0]), np.array([1e-3, 1e-3, 1.0])).tolist()
    [1.0010010010010011e-09, inf, inf]
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = nd / prev
        return np.where((theta >= 0) & (theta < 1), nd * theta / (1.0 - theta), np.inf)


def batched_solve_2(A: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(N, n, 2): A⁻¹ b and A⁻¹ c for stacks A (N, n, n), b and c (N, n), one factorisation each."""
    B = np.stack([b, c], -1)
    try:
        return np.linalg.solve(A, B)
    except np.linalg.LinAlgError:
        return np.stack([np.linalg.lstsq(a, v, rcond=None)[0] for a, v in zip(A, B)])


def step_factor(e, rho: float) -> np.ndarray:
    """The step-size factor (1) of the module: 0.9 (ρ/e)^(1/5) clipped to [¼, 2]; ¼ where e is not finite.

    >>> step_factor(np.array([1e-3, 1e-8, np.nan]), 1e-3).round(3).tolist()
    [0.9, 2.0, 0.25]
    """
    e = np.asarray(e, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = 0.9 * (rho / np.maximum(e, 1e-300)) ** 0.2
    return np.where(np.isfinite(e), np.clip(f, 0.25, 2.0), 0.25)


def projective_starts(starts, patch) -> np.ndarray:
    """X = (1, x) / (a · (1, x)): affine start points (N, n) on the patch a · X = 1."""
    X = np.concatenate([np.ones((len(starts), 1)), starts], 1)
    return X / (X @ patch)[:, None]


def track_paths(F: PolySystem, starts, gamma: complex, group=None, *, seed: int = 0, tol: float = 1e-8,
                corrector_iters: int = 3, max_correction: float = 0.1, first_step: float = 0.05,
                max_step: float = 0.5, min_step: float = 1e-14, endgame_t: float = 1e-3,
                infinity_tol: float = 1e-6, max_steps: int = 20000, step_error: float = 1e-3) -> TrackResult:
    """Track the paths of H from ``starts`` (N, n) (roots of G) at t = 1 to t = 0 (see the module),
    in projective coordinates X on a random affine patch (``seed``).  ``group`` (N,): each path's
    coefficient set of F (default 0).  Runs the compiled kernel (:func:`~linkwork.homotopy.compiled.track_compiled`
    on :func:`~linkwork.homotopy.compiled.total_degree_homotopy`); :func:`track` on :func:`homotopy_eval` is
    the NumPy reference of the same loop."""
    starts = np.asarray(starts, dtype=complex)
    N, n = starts.shape
    if n != F.n_vars or F.n_eqs != n:
        raise InputError(f"track_paths needs a square system: {F.n_eqs} equations, {F.n_vars} variables, "
                         f"starts of width {n}")
    patch = random_patch(n + 1, seed)
    g = complex(gamma)
    X = projective_starts(starts, patch)
    group = np.zeros(N, np.int64) if group is None or F.n_groups == 1 else np.asarray(group, np.int64)
    out = track_compiled(total_degree_homotopy(F, g, patch), X, group, tol=tol, corrector_iters=corrector_iters,
                         max_correction=max_correction, first_step=first_step, max_step=max_step,
                         min_step=min_step, endgame_t=endgame_t, infinity_tol=infinity_tol, max_steps=max_steps,
                         step_error=step_error)
    return TrackResult(*out, g, patch)


def random_patch(size: int, seed: int) -> np.ndarray:
    """The seeded random unit complex vector a of the affine patch a · X = 1."""
    rng = np.random.default_rng(seed + 7919)
    patch = rng.standard_normal(size) + 1j * rng.standard_normal(size)
    return patch / np.linalg.norm(patch)


def track(evaluate, X, group, *, tol: float = 1e-8, corrector_iters: int = 3, max_correction: float = 0.1,
          first_step: float = 0.05, max_step: float = 0.5, min_step: float = 1e-14, endgame_t: float = 1e-3,
          infinity_tol: float = 1e-6, max_steps: int = 20000, step_error: float = 1e-3, t_start=1.0,
          t_end: float = 0.0, corrector: str = "strict"):
    """The predictor–corrector loop of :func:`track_paths` for any homotopy: ``evaluate(X, t, group)`` →
    (H, H_X, H_t) at projective points X (N, n + 1), X₀ its first column; paths from t = ``t_start``
    (scalar or (N,)) to ``t_end``; ``corrector`` "strict" (a correction ≤ tol ‖X‖ ends them) or "estimate"
    (also a later one whose bound (2) is, on steps ending above ESTIMATE_UNTIL: :func:`remaining_error`).
    Returns (X, t, status, steps, rejected), arrays over the paths."""
    estimate = corrector_rule(corrector) == 1
    X = np.array(X, dtype=complex)
    N = len(X)
    group = np.asarray(group, np.int64)
    t, h = np.array(np.broadcast_to(np.asarray(t_start, float), (N,))), np.full(N, first_step)
    status, steps, rejected = (np.zeros(N, np.int64) for _ in range(3))
    status[t <= t_end] = REACHED
    K1, have = np.zeros_like(X), np.zeros(N, bool)          # k1 at (X, t): kept after a rejection too
    for _ in range(max_steps):
        a = np.flatnonzero(status == TRACKING)
        if not len(a):
            break
        dt = -np.minimum(h[a], t[a] - t_end)
        need = a[~have[a]]
        if len(need):
            K1[need], have[need] = _velocity(evaluate, X[need], t[need], group[need]), True
        Xp = _rk4(evaluate, X[a], t[a], dt, group[a], K1[a])
        Xc, ok, e, V = _correct(evaluate, Xp, t[a] + dt, group[a], corrector_iters, tol, max_correction,
                                (t[a] + dt > ESTIMATE_UNTIL) if estimate else None)
        fac = step_factor(e, step_error)
        acc, rej = a[ok], a[~ok]
        K1[acc] = V[ok]
        X[acc], t[acc] = Xc[ok], np.where(np.abs(t[acc] + dt[ok] - t_end) < 1e-15, t_end, t[acc] + dt[ok])
        steps[acc] += 1
        h[acc] = np.minimum(h[acc] * fac[ok], max_step)
        h[rej], rejected[rej] = h[rej] * np.minimum(fac[~ok], 0.5), rejected[rej] + 1
        status[acc[t[acc] <= t_end]] = REACHED
        far = acc[(t[acc] < endgame_t) & (np.abs(X[acc, 0]) < infinity_tol * np.linalg.norm(X[acc], axis=1))]
        status[far] = INFINITY
        small = rej[(h[rej] < min_step) & (status[rej] == TRACKING)]
        status[small] = np.where(t[small] < endgame_t, ENDGAME, FAILED)
    status[status == TRACKING] = FAILED
    return X, t, status, steps, rejected
