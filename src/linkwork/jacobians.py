"""Geometric Jacobians and their bias term, from the same outward recursion.

The recursion is linear in q̇, so column j of the Jacobian of a point Q on body B
is the velocity that the recursion gives for the unit rate q̇ = e_j:

    J(q) = [ ∂v_WQ/∂q̇ ; ∂w_WB/∂q̇ ]            (6 × nq, rows linear then angular)
    J(q) q̇ = [v_WQ ; w_WB]                     (by construction)
    J̇(q, q̇) q̇ = [a_WQ ; alpha_WB] at q̈ = 0      (the classical bias)

so ``J q̈ + J̇ q̇`` is the point's classical acceleration and angular
acceleration.  Rows are expressed in W (``frame="world"``, Pinocchio's
LOCAL_WORLD_ALIGNED) or in the body frame (``frame="body"``, LOCAL).

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> J = lw.jacobian(m, [0.0, 0.0, 0.0])          # tool frame origin, at (3, 0, 0)
>>> J[:3].round(12) + 0.0
array([[0., 0., 0.],
       [3., 2., 1.],
       [0., 0., 0.]])
"""

from __future__ import annotations

import numpy as np

from . import backend as bk
from .errors import InputError
from .kinematics import joint_vector, kinematics
from .model import Model
from .points import point_kinematics

__all__ = ["jacobian", "jacobian_bias", "resolve_target", "frame_arg"]


def resolve_target(model: Model, body, point):
    """(body index, point in the body frame) for the body/point arguments of the Jacobian functions."""
    if isinstance(point, str):
        f = model.frame(point)
        if body is not None and model.body_index(body) != f.body:
            raise InputError(f"point {point!r} is on body {model.names[f.body]!r}, not on {body!r}")
        return f.body, f.p_BF
    b = model.body_index(-1 if body is None else body)
    return b, np.zeros(3) if point is None else point


def frame_arg(frame):
    """``"world"`` for frame="world", None for "body"; InputError otherwise."""
    if frame not in ("world", "body"):
        raise InputError(f"frame must be 'world' or 'body', got {frame!r}")
    return "world" if frame == "world" else None


def jacobian(model: Model, q, body=None, point=None, frame: str = "world") -> np.ndarray:
    """Geometric Jacobian (..., 6, nq) of a point on a body: rows [linear; angular].

    ``body``: name or index (default: the last body); ``point``: coordinates in
    the body frame (default its origin) or the name of a frame on the body.
    ``frame``: ``"world"`` (vectors expressed in W) or ``"body"`` (in the body frame).
    """
    q = joint_vector(model, q, "q")
    b, r = resolve_target(model, body, point)
    expressed = frame_arg(frame) or model.names[b]
    E = bk.eye(model.nq, object if bk.is_symbolic(q) or model.is_symbolic else float)
    kin = kinematics(model, q[..., None, :], E)                 # batch (..., nq): one unit rate each
    pk = point_kinematics(kin, b, r, expressed_in=expressed)
    w = kin.w_WB_W[..., b, :] if expressed == "world" else kin.w_WB_B[..., b, :]
    J = np.concatenate([pk.v, w], axis=-1)                      # (..., nq, 6)
    return np.swapaxes(J, -1, -2)


def jacobian_bias(model: Model, q, qd, body=None, point=None, frame: str = "world") -> np.ndarray:
    """The bias J̇ q̇ (..., 6): classical acceleration and angular acceleration at q̈ = 0."""
    q = joint_vector(model, q, "q")
    qd = joint_vector(model, qd, "qd")
    b, r = resolve_target(model, body, point)
    expressed = frame_arg(frame) or model.names[b]
    kin = kinematics(model, q, qd, bk.zeros(qd.shape, bk.result_dtype(qd)))
    pk = point_kinematics(kin, b, r, expressed_in=expressed)
    al = kin.alpha_WB_W[..., b, :] if expressed == "world" else kin.alpha_WB_B[..., b, :]
    return np.concatenate([pk.a, al], axis=-1)
