"""Following one assembly mode along a path of actuated values: tangent predictor, corrector, step control.

From the solution q at actuated values a, the step to a + Δa is predicted along the tangent
of the solution curve — the velocity solution of Φ_q q̇ = 0,

    Φ_p Δq_p = −Φ_a Δa          (least squares: Φ_p may have redundant rows)

— and corrected by Levenberg–Marquardt in q_p.  The corrected point belongs to the same
branch when the correction is small against the step: with the step length
h = |(Δa, Δq_p)|∞ and the correction c = |q − q_pred|∞ (lengths over the mechanism's scale,
so the test is unit-free), the tangent predictor's error is O(h²) on a smooth branch
(c/h = O(h)), while a corrector that lands on another branch moves by the distance between
the branches, whatever h.  A step is accepted when c ≤ :data:`RHO` · h (or c is at rounding
level); otherwise — or when the corrector fails — the step is halved (bisection, at most
:data:`MAX_HALVINGS` times per sample) and the next one doubled again after a success.
So an output link that merely reverses (q̇_p = 0, h = |Δa|) is followed at any sample count,
and a path stops — with :class:`~linkwork.loops.SingularityWarning` — only where it really
reaches a singularity: σ_min/σ_max of the scale-free Φ_p below ``sing_tol``, a sign flip of
det(U₀ᵀ Φ_p) between two accepted points (a branch point crossed), or a step that cannot
be made acceptable or closed at 2^−MAX_HALVINGS of a sample step (a dead point, the edge of
the workspace).

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import four_bar
>>> sol = follow(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": np.linspace(0.0, 2 * np.pi, 37)})
>>> sol.stopped_at, sol.q_tree.shape
(None, (37, 3))
"""

from __future__ import annotations

import warnings
from typing import Mapping

import numpy as np

from ..errors import InputError
from .errors import SingularityWarning
from .loopmodel import LoopModel
from .options import check_options
from .results import LoopSolution
from .scaling import from_unit, to_unit, unit_model
from .solver import complete_guess, levenberg_marquardt, resolve_actuated

__all__ = ["follow", "tangent_step", "RHO", "MAX_HALVINGS"]

#: largest accepted correction |q − q_pred| as a fraction of the step length (the same-branch test)
RHO = 0.5
#: halvings of one sample's step before the walk is declared stuck at a singularity
MAX_HALVINGS = 12
_ROUNDING = 1e-9          # corrections at this level (unit coordinates) are always accepted


def tangent_step(lm: LoopModel, q, a1, *, fast: bool | None = None) -> np.ndarray:
    """The tangent predictor from the solution q (nq,) to actuated values a1: q with q_a = a1 and
    q_p += Δq_p, Φ_p Δq_p = −Φ_a (a1 − q_a) (least squares, in the mechanism's unit coordinates).

    >>> import numpy as np
    >>> from linkwork.mechanisms.parallel import slider_crank
    >>> from linkwork.loops import solve
    >>> sol = solve(slider_crank(1.0, 3.0), {"theta": np.pi / 2})        # ṡ = −r sin θ θ̇ − … = −1 at θ = π/2
    >>> q = tangent_step(sol.model, sol.q_tree, np.array([np.pi / 2 + 1e-3]))
    >>> round(float((q[-1] - sol.q_tree[-1]) / 1e-3), 6)
    -1.0
    """
    A, P = list(lm.actuated), list(lm.passive)
    q = np.array(q, dtype=float, copy=True)
    d = np.zeros_like(q)
    d[A] = np.asarray(a1, dtype=float) - q[A]
    J = unit_model(lm).phi_q(to_unit(lm, q), fast=fast)
    du = to_unit(lm, d)
    if P:
        du[P] = np.linalg.lstsq(J[:, P], -J[:, A] @ du[A], rcond=None)[0]
    d = from_unit(lm, du)                                            # back to the mechanism's units
    q[A] = np.asarray(a1, dtype=float)
    q[P] += d[P]
    return q


def _unit_dist(lm, x, y, cols) -> float:
    return float(np.abs(to_unit(lm, x - y)[cols]).max(initial=0.0))


class _Walk:
    """The state of one path: the accepted points' branch data (U₀, the sign of det(U₀ᵀ Φ_p))."""

    def __init__(self, lm, tol, sing_tol, fast):
        self.lm, self.tol, self.sing_tol, self.fast = lm, tol, sing_tol, fast
        self.U0, self.sign = None, None

    def check(self, q, where: str):
        """The reason to stop at an accepted point q (a singularity, a branch point crossed), or None."""
        lm, P = self.lm, list(self.lm.passive)
        if not P:
            return None
        Jp = unit_model(lm).phi_q(to_unit(lm, q), P, fast=self.fast)
        if self.U0 is None:
            self.U0 = np.linalg.svd(Jp)[0][:, :len(P)]
        s = np.linalg.svd(Jp, compute_uv=False)
        smin = s[-1] / max(s[0], 1e-300)
        if smin < self.sing_tol:
            return f"singularity at {where}: σ_min(Φ_p)/σ_max = {smin:.3g}"
        sign = np.sign(np.linalg.det(self.U0.T @ Jp))
        if self.sign is not None and sign != self.sign:
            return f"the path crosses a singularity (branch point) before {where}: det Φ_p changes sign"
        self.sign = sign
        return None

    def corrector(self, q_pred):
        q, r, it, conv, _ = levenberg_marquardt(self.lm, q_pred, self.lm.passive, self.tol, 60, self.fast)
        return q, float(r), int(it), bool(conv)

    def advance(self, q, a1, k):
        """From the accepted q to the actuated values a1 (sample k) by halved and regrown sub-steps.
        Returns (q, |Φ|∞, iterations, reason): reason None when a1 was reached."""
        lm, A, P = self.lm, list(self.lm.actuated), list(self.lm.passive)
        a0, a1 = q[A].copy(), np.asarray(a1, dtype=float)
        t, h, total, r, why = 0.0, 1.0, 0, 0.0, None
        while t < 1.0:
            h = min(h, 1.0 - t)
            target = a1 if t + h >= 1.0 else a0 + (t + h) * (a1 - a0)
            q_pred = tangent_step(lm, q, target, fast=self.fast)
            q_new, r_new, it, conv = self.corrector(q_pred)
            total += it
            step = max(_unit_dist(lm, q_pred, q, P), _unit_dist(lm, q_pred, q, A))
            corr = _unit_dist(lm, q_new, q_pred, P)
            if conv and corr <= max(RHO * step, _ROUNDING):
                reason = self.check(q_new, f"step {k}")
                if reason is not None:
                    return q, r, total, reason
                q, r, t, h = q_new, r_new, t + h, 2.0 * h
                continue
            why = (f"no assembly at step {k} (|Φ|∞ = {r_new:.3g}): the path leaves the workspace, typically "
                   "just past a singularity") if not conv else (
                f"the corrector leaves the branch at step {k} even at 2^-{MAX_HALVINGS} of the step "
                f"(correction {corr:.3g} vs step {step:.3g}): a branch point")
            h /= 2.0
            if h < 2.0 ** -MAX_HALVINGS:
                return q, r, total, why
        return q, r, total, None


def _start(lm, qa0, guess, tol, fast):
    q0 = lm.guess_vector(guess)
    if q0.ndim != 1:
        q0 = q0.reshape(-1, lm.tree.nq)[0]
    q0 = q0.copy()
    q0[list(lm.actuated)] = qa0
    q0, it0 = complete_guess(lm, q0, guess, tol, 60, fast)
    q, r, it, conv, _ = levenberg_marquardt(lm, q0, lm.passive, tol, 60, fast)
    return q, float(r), int(it) + it0, bool(conv)


def follow(mechanism, path: Mapping, guess=None, *, tol: float = 1e-12, sing_tol: float = 1e-6,
           jump: float | None = None, fast: bool | None = None) -> LoopSolution:
    """Follow one assembly mode along a path of actuated values (arrays of shape (T,)).

    The first sample is solved from ``guess`` (as in :func:`~linkwork.loops.solve`: a partial
    mapping is completed near the named values); each next one by the module's tangent
    predictor and corrector, with sub-steps halved where the correction is not small against
    the step (the same-branch test, |q − q_pred| ≤ RHO · h).  The walk stops with a
    :class:`~linkwork.loops.SingularityWarning` — and returns the samples before it,
    ``stopped_at`` their count — where Φ_p becomes singular (σ_min/σ_max of the scale-free Φ_p
    below ``sing_tol``), where det(U₀ᵀ Φ_p) changes sign (a branch point crossed), or where
    no acceptable sub-step is found (the path leaves the workspace or reaches a branch point).
    ``jump`` is accepted for compatibility and ignored (the branch test is geometric now).
    ``fast`` as in :func:`~linkwork.loops.solve`.  ``iterations`` counts every corrector
    iteration of a sample, its sub-steps included.

    >>> import numpy as np
    >>> from linkwork.mechanisms.parallel import slider_crank
    >>> sol = follow(slider_crank(1.0, 3.0), {"theta": np.linspace(0.0, np.pi, 7)})
    >>> sol.stopped_at, sol.q["s"][[0, -1]].round(12).tolist()
    (None, [4.0, 2.0])
    """
    check_options("follow", tol=tol, sing_tol=sing_tol, jump=jump)
    lm = resolve_actuated(mechanism, path)
    qa = lm.actuated_values(path, "path")
    if qa.ndim != 2:
        raise InputError("follow takes a path: arrays of shape (T,) for every actuated joint")
    walk, out_q, out_r, out_it, reason = _Walk(lm, tol, sing_tol, fast), [], [], [], None
    for k in range(qa.shape[0]):
        if not out_q:
            q, r, it, conv = _start(lm, qa[0], guess, tol, fast)
            reason = None if conv else (f"no assembly at step 0 (|Φ|∞ = {r:.3g}): the path starts outside "
                                        "the workspace or the guess is far from an assembly")
            reason = reason or walk.check(q, "step 0")
        else:
            q, r, it, reason = walk.advance(out_q[-1], qa[k], k)
        if reason is not None:
            break
        out_q.append(q)
        out_r.append(r)
        out_it.append(it)
    if reason is not None:
        warnings.warn(f"follow stopped: {reason}; returning the {len(out_q)} steps before it", SingularityWarning,
                      stacklevel=2)
    qs = np.array(out_q).reshape(-1, lm.tree.nq)
    return LoopSolution(lm, qs, np.array(out_r, dtype=float), np.array(out_it, dtype=int),
                        np.ones(len(out_q), dtype=bool), None if reason is None else len(out_q))
