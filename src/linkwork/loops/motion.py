"""Rates of a solved closed-loop mechanism: passive velocities and accelerations, then every body's motion.

Differentiating Φ(q) = 0 along a motion, with the columns of Φ_q split into actuated (a)
and passive (p) coordinates:

    Φ_p q̇_p = −Φ_a q̇_a                    (Φ̇ = Φ_q q̇ = 0)
    Φ_p q̈_p = −Φ_a q̈_a − b(q, q̇)         (Φ̈ = Φ_q q̈ + b = 0, b from the recursion at q̈ = 0)

solved in the least-squares sense (Φ_p may have redundant rows, e.g. a planar loop
cut by a revolute joint) after checking that Φ_p has full column rank.  The tree's
recursion then gives every body's ω, v, α and classical a.

>>> import numpy as np
>>> from linkwork.loops import solve
>>> from linkwork.mechanisms.parallel import slider_crank
>>> sol = solve(slider_crank(1.0, 3.0), {"theta": 0.0})
>>> mot = motion(sol, {"theta": 1.0})
>>> round(float(mot.qd["s"]), 12) + 0.0       # at θ = 0 the slider is at rest
0.0
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import InputError, SingularityError
from ..framemotion import FrameMotion
from ..kinematics import Kinematics
from ..points import point_kinematics
from ..so3 import matvec
from .errors import SingularityWarning
from .options import check_options
from .singularities import RATE_TOL, classify_singularity, rate_uncertainty

__all__ = ["LoopMotion", "motion"]


@dataclass(frozen=True, eq=False)
class LoopMotion:
    """Joint rates and the resulting motion of every body (``kinematics``, with ω, v, α, a).

    ``qd_tree``/``qdd_tree`` (..., nq); ``qd``/``qdd`` map tree joint names (and driven
    distances: l̇, l̈) to rates; :meth:`point` and :meth:`frame` give one point's or frame's
    motion as a :class:`~linkwork.framemotion.FrameMotion`.
    """

    solution: object
    qd_tree: np.ndarray
    qdd_tree: np.ndarray | None
    kinematics: Kinematics

    @property
    def qd(self):
        return self.solution.model.named_rates(self.qd_tree)

    @property
    def qdd(self):
        return self.solution.model.named_rates(self.qdd_tree)

    def point(self, name: str, expressed_in: str = "world") -> FrameMotion:
        """Position, velocity and classical acceleration (``.p``, ``.v``, ``.a``) of a named point or
        body origin, with the body's orientation; ``.v``/``.a`` expressed in ``expressed_in``."""
        f = self.solution.model.tree.frame(name)
        return point_kinematics(self.kinematics, f.body, f.p_BF, expressed_in=expressed_in)

    def frame(self, name: str) -> FrameMotion:
        """The motion of a point frame, a body or a named point's frame (R_WB R_BF, see
        ``Mechanism.add_point``): R_WF, p_WF, w_WF_W, v_WF_W, alpha_WF_W, a_WF_W (and the old
        names ``Rd``, ``pd``, ``w_space``, …)."""
        return self.solution.model.frame_motion(self.kinematics, name)


def _check_rank(rep, near: float):
    if np.any(rep.direct):
        idx = tuple(int(i) for i in np.argwhere(np.atleast_1d(rep.direct))[0]) if np.ndim(rep.direct) else ()
        raise SingularityError(f"cannot solve Φ_p q̇_p = −Φ_a q̇_a at sample {idx}: {rep.describe(idx)}; "
                               "the passive rates are not determined by the actuated rates")
    if np.any(rep.inverse):
        idx = tuple(int(i) for i in np.argwhere(np.atleast_1d(rep.inverse))[0]) if np.ndim(rep.inverse) else ()
        warnings.warn(f"configuration {idx} is at an {rep.describe(idx)}", SingularityWarning, stacklevel=3)
    close = rep.near_direct(near) & ~np.asarray(rep.direct)
    if np.any(close):
        idx = tuple(int(i) for i in np.argwhere(np.atleast_1d(close))[0]) if np.ndim(close) else ()
        warnings.warn(f"configuration {idx} is {rep.describe(idx)}: the rates are ill-conditioned",
                      SingularityWarning, stacklevel=3)


def _check_accuracy(lm, q, rep, converged, rate_tol: float):
    """SingularityError where the rates' relative uncertainty h (:func:`rate_uncertainty`) of a converged
    sample exceeds ``rate_tol``; a warning where it exceeds 1e-3 ``rate_tol``."""
    h = np.where(converged, rate_uncertainty(lm, q, rep.sigma_p), 0.0)
    for limit, act in ((rate_tol, "raise"), (1e-3 * rate_tol, "warn")):
        bad = h > limit
        if not np.any(bad):
            continue
        idx = tuple(int(i) for i in np.argwhere(np.atleast_1d(bad))[0]) if np.ndim(bad) else ()
        text = (f"sample {idx}: σ_min/|Φ_q| of Φ_p = {float(np.asarray(rep.sigma_p)[idx]):.3g} is too small "
                f"for the solve's residual: the passive rates are uncertain by ~{float(h[idx]):.2g} of their "
                f"size (Kantorovich h = L|Φ|/σ² > {'' if act == 'raise' else '1e-3 × '}rate_tol {rate_tol:g})")
        if act == "raise":
            raise SingularityError(f"cannot solve Φ_p q̇_p = −Φ_a q̇_a at {text}; a direct singularity within "
                                   "the solver's accuracy: the passive rates are not determined")
        warnings.warn(text, SingularityWarning, stacklevel=3)
        return


def motion(solution, qd: Mapping, qdd: Mapping | None = None, *, tol: float = 1e-8,
           near: float = 1e-3, rate_tol: float = RATE_TOL) -> LoopMotion:
    """Passive rates and accelerations of a :class:`~linkwork.loops.LoopSolution`, then every body's
    ω, v, α, a by the outward recursion (the module's equations).

    ``qd``/``qdd`` map the actuated joints and driven distances to their rates (a driven
    distance's column of Φ_a is ∂Φ/∂l = −2l); one left out is at rest (0).  A direct singularity (rank Φ_p < n_p) raises
    :class:`~linkwork.errors.SingularityError` — the rates are not determined — and an inverse
    one warns (:class:`~linkwork.loops.SingularityWarning`); nothing is divided through.  Close to
    a direct singularity — σ_min/σ_max of the row- and column-equilibrated Φ_p (scale-free,
    :attr:`~linkwork.loops.SingularityReport.conditioning`) below ``near`` — it warns too: the
    passive rates are up to 1/``near`` times the actuated ones and grow without bound there.
    And the rates must be determined by the solved positions: where Kantorovich's h = L|Φ|/σ²
    (:func:`~linkwork.loops.singularities.rate_uncertainty`, the rates' relative uncertainty from
    the solve's residual |Φ| and the smallest singular value σ of Φ_p, scale-free) of a converged
    sample exceeds ``rate_tol`` — a solve that stopped short of a double root, where
    σ_min/|Φ_q| ~ 1e-6 passes the rank test — it raises SingularityError too, and above
    1e-3 ``rate_tol`` it warns.

    >>> from linkwork.loops import solve
    >>> from linkwork.mechanisms.parallel import four_bar
    >>> sol = solve(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": 0.5})
    >>> mot = motion(sol, {"theta2": 1.0}, {"theta2": 0.0})
    >>> bool(abs(sol.model.phi_q(sol.q_tree) @ mot.qd_tree).max() < 1e-12)         # Φ_q q̇ = 0
    True
    """
    check_options("motion", tol=tol, near=near, rate_tol=rate_tol)
    if not (hasattr(solution, "model") and hasattr(solution, "q_tree")):
        raise InputError(f"motion needs a LoopSolution (from lw.solve), got {type(solution).__name__}")
    lm = solution.model
    q = solution.q_tree
    qa_d = lm.actuated_values(qd, "qd", default=0.0)
    batch = np.broadcast_shapes(q.shape[:-1], qa_d.shape[:-1])
    q = np.broadcast_to(q, batch + q.shape[-1:])
    rep = classify_singularity(lm, q, tol)
    _check_rank(rep, near)
    _check_accuracy(lm, q, rep, np.broadcast_to(np.asarray(solution.converged, dtype=bool), batch), rate_tol)
    J = lm.phi_q(q)
    A, P = list(lm.actuated), list(lm.passive)
    Jp_pinv = np.linalg.pinv(J[..., P])
    qdt = np.zeros(batch + (lm.tree.nq,))
    qdt[..., A] = np.broadcast_to(qa_d, batch + (len(A),))
    qdt[..., P] = -matvec(Jp_pinv, matvec(J[..., A], qdt[..., A]))
    qddt = None
    if qdd is not None:
        qa_dd = lm.actuated_values(qdd, "qdd", default=0.0)
        b = lm.bias(q, qdt)
        qddt = np.zeros(batch + (lm.tree.nq,))
        qddt[..., A] = np.broadcast_to(qa_dd, batch + (len(A),))
        qddt[..., P] = -matvec(Jp_pinv, matvec(J[..., A], qddt[..., A]) + b)
    kin = lm.tree_kinematics(q, qdt, qddt)
    sol = solution if solution.q_tree.shape == q.shape else dataclasses.replace(
        solution, q_tree=q, residual=np.broadcast_to(solution.residual, batch),
        iterations=np.broadcast_to(solution.iterations, batch), converged=np.broadcast_to(solution.converged, batch))
    return LoopMotion(sol, qdt, qddt, kin)
