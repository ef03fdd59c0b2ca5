"""Inverse kinematics of a serial tree as one more loop closure: the frame F must reach a target pose.

The closure is the pose error of the frame F (a body or a named frame of the tree Model)
against the target T_WG = (R_WG, p_WG), in W:

    e(q) = [ (p_WG − p_WF(q)) / L ;  log(R_WG R_WF(q)ᵀ) ]          (6 rows; 3 with position_only)

with L the model's own length scale (:func:`length_scale`: the sum of the joint and frame
offsets along the path to F), so that a robot in millimetres and the same robot in metres
take the same steps and the same angles.  Its Jacobian is the frame's geometric Jacobian
(:func:`linkwork.engines.jacobian`, rows [v; w] in W) with the linear rows divided by L:

    de/dq = −J_F(q) / [L; 1]    ⇒   Levenberg–Marquardt step  (JᵀJ + μ D) Δq = Jᵀ e,
    D = diag(JᵀJ) + ε,  q ← Π(q + Δq)  (Π: clipped into the joint limits; a step is kept
    only if it lowers |e|, else μ grows)

started at the guess, so the answer is the solution the guess's basin leads to: the nearest
one in practice (the PUMA's elbow up or down, by the guess).  Converged means
|Δp|∞ ≤ tol·L and |Δθ|∞ ≤ tol (default tol = 1e-12).

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.puma560()
>>> q_true = np.array([0.3, 0.5, -1.0, 0.4, 0.6, -0.2])
>>> T = lw.kinematics(m, q_true).T_WB[-1]
>>> sol = inverse_kinematics(m, "link6", T, guess=q_true + 0.1)
>>> bool(sol.converged), bool(np.allclose(sol.q, q_true, atol=1e-9))
(True, True)
>>> bool(np.allclose(sol.motion.p, T[:3, 3], atol=1e-12))
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engines import jacobian as engine_jacobian
from ..engines import kinematics as engine_kinematics
from ..errors import ConvergenceError, InputError
from ..framemotion import FrameMotion
from ..kinematics import joint_vector
from ..model import Model
from .ik_closure import IKSolutions, all_ik_solutions

__all__ = ["IKSolution", "IKSolutions", "inverse_kinematics", "length_scale", "rotation_log", "default_guess"]


@dataclass(frozen=True, eq=False)
class IKSolution:
    """The result of :func:`inverse_kinematics`, batched over the targets' ``...``.

    ``q`` (..., nq) the joint coordinates; ``residual`` (...) the scaled error
    max(|Δp|∞ / L, |Δθ|∞); ``position_error`` (...) |Δp| in the model's units and
    ``angle_error`` (...) |Δθ| in rad; ``iterations`` (...); ``converged`` (...);
    ``motion``: the :class:`~linkwork.framemotion.FrameMotion` of the frame at ``q``
    (``lw.kinematics(model, q)[frame]``); ``scale``: the length scale L used.
    """

    q: np.ndarray
    residual: np.ndarray
    position_error: np.ndarray
    angle_error: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    motion: FrameMotion
    frame: str
    scale: float

    @property
    def failed(self) -> np.ndarray:
        """Indices (into the flattened batch) of the targets that were not reached."""
        return np.flatnonzero(~np.asarray(self.converged).reshape(-1))


def length_scale(model: Model, frame: str | None = None) -> float:
    """The model's length scale L: the sum of the offsets |p_PJ| + |p_MB| of the joints on the path to
    ``frame`` (default: every joint) and the frame's own offset |p_BF|; where that is 0 (a chain of
    coincident joints), the largest finite prismatic range; else 1.

    >>> import linkwork as lw
    >>> round(length_scale(lw.mechanisms.planar_3r(1.0, 2.0, 3.0), "tool"), 12)
    6.0
    """
    if frame is None:
        bodies, p_BF = range(1, model.n_bodies), np.zeros(3)
    else:
        f = model.frame(frame)
        bodies, p_BF = model.ancestors(f.body)[1:], np.asarray(f.p_BF, dtype=float)
    L = sum(float(np.linalg.norm(model.p_PJ[i])) + float(np.linalg.norm(model.p_MB[i])) for i in bodies)
    L += float(np.linalg.norm(p_BF))
    if L > 0:
        return L
    spans = [hi - lo for (lo, hi), i in zip(model.q_limits, range(model.nq)) if np.isfinite(hi - lo)]
    return float(max(spans)) if spans and max(spans) > 0 else 1.0


def rotation_log(E) -> np.ndarray:
    """The rotation vector w (..., 3) with exp([w]×) = E, |w| ≤ π (vectorised, robust at 0 and π):

        |w| = atan2(|v|, (tr E − 1)/2),  v = vee(E − Eᵀ)/2,  w = |w| v / |v|;
        at |v| → 0 with tr E < 0 (a half turn), the axis is the largest column of E + I.

    >>> from linkwork.so3 import rot_z
    >>> rotation_log(rot_z(0.5)).round(12) + 0.0
    array([0. , 0. , 0.5])
    """
    E = np.asarray(E, dtype=float)
    v = 0.5 * np.stack([E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0], E[..., 1, 0] - E[..., 0, 1]], -1)
    c = 0.5 * (np.trace(E, axis1=-2, axis2=-1) - 1.0)
    s = np.linalg.norm(v, axis=-1)
    th = np.arctan2(s, c)
    small = s < 1e-9
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(small[..., None], v, v * (th / np.where(small, 1.0, s))[..., None])
    half = small & (c < 0)
    if np.any(half):
        M = E[half] + np.eye(3)
        k = np.argmax(np.linalg.norm(M, axis=-2), axis=-1)
        axis = M[np.arange(len(k)), :, k]
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        w[half] = np.pi * axis
    return w


def default_guess(model: Model) -> np.ndarray:
    """The default start: the middle of each joint's limits where both are finite, else 0."""
    lo, hi = np.asarray(model.q_limits, dtype=float).T
    both = np.isfinite(lo) & np.isfinite(hi)
    return np.where(both, 0.5 * (np.where(both, lo, 0.0) + np.where(both, hi, 0.0)), 0.0)


def _target(target_pose, position_only: bool):
    """(R_WG or None, p_WG) from (..., 4, 4), (R, p), or with position_only (..., 3)."""
    if isinstance(target_pose, (tuple, list)) and len(target_pose) == 2 and np.ndim(target_pose[0]) >= 2:
        R, p = (np.asarray(x, dtype=float) for x in target_pose)
    else:
        T = np.asarray(target_pose, dtype=float)
        if position_only and T.shape[-1:] == (3,) and T.shape[-2:] != (3, 3):
            R, p = None, T
        elif T.shape[-2:] == (4, 4):
            R, p = T[..., :3, :3], T[..., :3, 3]
        else:
            raise InputError(f"target_pose must be (..., 4, 4) transforms or a pair (R, p)"
                             f"{' or positions (..., 3)' if position_only else ''}, got shape {T.shape}")
    if p.shape[-1:] != (3,) or (R is not None and (R.shape[-2:] != (3, 3) or R.shape[:-2] != p.shape[:-1])):
        raise InputError(f"target_pose: R must be (..., 3, 3) and p (..., 3) with the same batch, got "
                         f"{None if R is None else R.shape} and {p.shape}")
    if not (np.all(np.isfinite(p)) and (R is None or np.all(np.isfinite(R)))):
        raise InputError("target_pose has NaN or infinite entries")
    if R is not None and np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3)).max(initial=0.0) > 1e-6:
        raise InputError("target_pose: the rotation part is not orthonormal")
    return (None if position_only else R), p


class _Problem:
    """The pose error e(q) and its Jacobian for one frame, targets flattened to (N, ...)."""

    def __init__(self, model, frame, R_t, p_t, L, engine):
        self.model, self.frame, self.R_t, self.p_t, self.L, self.engine = model, frame, R_t, p_t, L, engine

    def motion(self, q):
        return engine_kinematics(self.model, q, engine=self.engine)[self.frame]

    def error(self, q, idx):
        """(e (n, 6|3), |Δp|∞, |Δθ|∞) at q (n, nq) for the targets idx."""
        fm = self.motion(q)
        dp = self.p_t[idx] - fm.p
        if self.R_t is None:
            return dp / self.L, np.abs(dp).max(-1), np.zeros(len(idx))
        dth = rotation_log(self.R_t[idx] @ np.swapaxes(fm.R, -1, -2))
        return np.concatenate([dp / self.L, dth], -1), np.abs(dp).max(-1), np.abs(dth).max(-1)

    def jac(self, q):
        J = engine_jacobian(self.model, q, point=self.frame, engine=self.engine)
        J = np.concatenate([J[..., :3, :] / self.L, J[..., 3:, :]], -2)
        return J if self.R_t is not None else J[..., :3, :]


def _lm(prob: _Problem, q, lo, hi, tol, max_iter):
    """Batched Levenberg–Marquardt with projection into [lo, hi]; returns (q, |Δp|∞, |Δθ|∞, iterations)."""
    N, nq = q.shape
    idx = np.arange(N)
    e, ep, eth = prob.error(q, idx)
    cost = np.einsum("ni,ni->n", e, e)
    mu = np.full(N, 1e-3)
    it = np.zeros(N, dtype=int)
    for _ in range(max_iter):
        act = np.flatnonzero((np.maximum(ep / prob.L, eth) > tol) & (mu < 1e12))
        if act.size == 0:
            break
        J = prob.jac(q[act])
        JtJ = np.swapaxes(J, -1, -2) @ J
        g = np.einsum("nri,nr->ni", J, e[act])
        D = np.einsum("nii->ni", JtJ) + 1e-12
        A = JtJ + mu[act, None, None] * (D[:, :, None] * np.eye(nq))
        dq = np.linalg.solve(A, g[..., None])[..., 0]
        qn = np.clip(q[act] + dq, lo, hi)
        pinned = qn != q[act] + dq                            # a limit cut the step: solve again without them
        if np.any(pinned):
            keep = ~pinned[:, :, None] & ~pinned[:, None, :]
            A2 = np.where(keep, A, 0.0) + pinned[:, :, None] * np.eye(nq)
            dq = np.linalg.solve(A2, np.where(pinned, 0.0, g)[..., None])[..., 0]
            qn = np.clip(q[act] + dq, lo, hi)
        en, epn, ethn = prob.error(qn, act)
        cn = np.einsum("ni,ni->n", en, en)
        ok = cn < cost[act]
        a = act[ok]
        q[a], e[a], ep[a], eth[a], cost[a] = qn[ok], en[ok], epn[ok], ethn[ok], cn[ok]
        mu[a] = np.maximum(mu[a] / 3.0, 1e-12)
        mu[act[~ok]] *= 4.0
        it[act] += 1
    return q, ep, eth, it


def _start(model, guess, batch):
    """The starting q (N, nq) and the limits, the guess clipped inside them."""
    g = default_guess(model) if guess is None else joint_vector(model, guess, "guess")
    if g.dtype == object or not np.all(np.isfinite(g)):
        raise InputError("guess must be finite numbers")
    lo, hi = np.asarray(model.q_limits, dtype=float).T
    try:
        g = np.broadcast_to(g, batch + (model.nq,))
    except ValueError:
        raise InputError(f"guess of shape {g.shape} does not fit the targets' batch {batch}") from None
    return np.clip(g.reshape(-1, model.nq), lo, hi).astype(float), lo, hi


def _nearest_turn(model: Model, q, q0):
    """Unlimited revolute coordinates moved by whole turns to within π of the guess (the same pose)."""
    cols = [model.q_index[i] for i in range(1, model.n_bodies) if model.joint_type[i] == "R"]
    cols = [c for c in cols if not np.all(np.isfinite(model.q_limits[c]))
            and c not in {model.q_index[i] for i in model.coupled}]       # a coupled joint's turn is m·2π
    if cols:
        d = q[:, cols] - q0[:, cols]
        q[:, cols] = q0[:, cols] + (d - 2 * np.pi * np.round(d / (2 * np.pi)))
    return q


def _all_solutions(model, frame, target_pose, guess, position_only, tol, raise_on_failure, method, seed):
    """``inverse_kinematics(..., all_solutions=True)``: checks, then :func:`all_ik_solutions`."""
    if position_only:
        raise InputError("all_solutions needs a full target pose: with position_only the solutions of a "
                         "6-joint arm are not isolated (a 3-D set)")
    if guess is not None:
        raise InputError("all_solutions lists every solution: it takes no guess")
    R_t, p_t = _target(target_pose, False)
    if p_t.ndim > 2:
        raise InputError(f"all_solutions takes one target pose (4, 4) or (R (3, 3), p (3,)), or a 1-D batch "
                         f"(K, 4, 4) (a list of results), not a batch of shape {p_t.shape[:-1]}")
    tol = 1e-10 if tol is None else float(tol)
    if not tol > 0:
        raise InputError(f"tol must be positive, got {tol}")
    L = length_scale(model, frame)
    sol = all_ik_solutions(model, frame, R_t, p_t, L, method=method, seed=seed, tol=tol)
    bad = [k for k, s in enumerate([sol] if p_t.ndim == 1 else sol) if not len(s)]
    if raise_on_failure and bad:
        s = sol if p_t.ndim == 1 else sol[bad[0]]
        which = "" if p_t.ndim == 1 else f" at {len(bad)} of {len(sol)} targets (first: {bad[0]})"
        err = ConvergenceError(
            f"inverse kinematics of {frame!r}: no solution inside the joint limits{which} ({len(s.outside_limits)} "
            f"outside them; {s.report.get('method')} report {s.report})")
        err.result = sol
        raise err
    return sol


def inverse_kinematics(model: Model, frame: str, target_pose, guess=None, *, position_only: bool = False,
                       tol: float | None = None, max_iter: int = 200, engine: str = "auto",
                       raise_on_failure: bool = True, all_solutions: bool = False, method: str = "homotopy",
                       seed: int = 0) -> IKSolution | IKSolutions:
    """Joint coordinates q with the frame ``frame`` at ``target_pose``, nearest the guess (module docstring).

    ``target_pose``: (..., 4, 4) transforms T_WG, or a pair (R_WG (..., 3, 3), p_WG (..., 3)),
    or with ``position_only`` positions (..., 3) (then only p_WF is matched: 3 rows).
    ``guess`` (..., nq) or a mapping of coordinate names (default: mid-limits, else 0),
    broadcast against the targets.  Joint limits are kept: every iterate is clipped into
    ``model.q_limits``.  ``tol``: on |Δp|∞ / L and |Δθ|∞ (default 1e-12), L = :func:`length_scale`.
    Raises :class:`~linkwork.errors.ConvergenceError` naming the residual and the failed targets
    (the result is its ``.result``) unless ``raise_on_failure=False``.

    ``all_solutions=True``: every solution of one full pose (no guess, not position_only; a 1-D batch
    (K, 4, 4) gives a list of K results),
    as an :class:`~linkwork.loops.ik_closure.IKSolutions` (:func:`~linkwork.loops.ik_closure.all_ik_solutions`:
    the loop closure of :func:`~linkwork.loops.ik_closure.ik_mechanism` solved by homotopy, ``method``
    "homotopy" or "multistart", ``seed``; each solution reproduces the pose to ``tol`` (default 1e-10)
    relative to L through the forward kinematics; those outside the limits in ``.outside_limits``).
    Raises ConvergenceError when none is inside the limits, unless ``raise_on_failure=False``.
    """
    if not isinstance(model, Model):
        raise InputError(f"inverse_kinematics needs a tree Model (e.g. lw.mechanisms.puma560()), got "
                         f"{type(model).__name__}")
    model.frame(frame)                                        # ModelError naming the frames if unknown
    if all_solutions:
        return _all_solutions(model, frame, target_pose, guess, position_only, tol, raise_on_failure, method, seed)
    tol = 1e-12 if tol is None else float(tol)
    if not tol > 0:
        raise InputError(f"tol must be positive, got {tol}")
    R_t, p_t = _target(target_pose, position_only)
    batch = p_t.shape[:-1]
    q0, lo, hi = _start(model, guess, batch)
    L = length_scale(model, frame)
    prob = _Problem(model, frame, None if R_t is None else R_t.reshape(-1, 3, 3), p_t.reshape(-1, 3), L, engine)
    q, ep, eth, it = _lm(prob, q0.copy(), lo, hi, tol, int(max_iter))
    q = _nearest_turn(model, q, q0)
    res = np.maximum(ep / L, eth)
    conv = res <= tol
    motion = engine_kinematics(model, q.reshape(batch + (model.nq,)), engine=engine)[frame]
    shape = (lambda x: x.reshape(batch)[()] if not batch else x.reshape(batch))
    sol = IKSolution(q.reshape(batch + (model.nq,)), shape(res), shape(ep), shape(eth), shape(it), shape(conv),
                     motion, frame, L)
    if raise_on_failure and not np.all(conv):
        bad = np.flatnonzero(~conv)
        which = "" if not batch else f" at targets {bad[:10].tolist()}{' …' if bad.size > 10 else ''}"
        err = ConvergenceError(
            f"inverse kinematics of {frame!r} did not reach {bad.size} of {conv.size} target(s){which}: "
            f"residual |Δp|∞ = {ep[bad].max():.3g} (length scale {L:.3g}), |Δθ|∞ = {eth[bad].max():.3g} rad "
            f"after {int(it[bad].max())} iterations (tol {tol:g}); out of reach or outside the joint limits")
        err.result = sol
        raise err
    return sol
