"""A point on a body — fixed in it or moving in it — and named frames.

For a point Q at ``r = p_BQ_B`` on body B, with velocity ``v_rel`` and
acceleration ``a_rel`` relative to B (both in B), the lecture's five-term formula:

    p_WQ   = p_WB + R_WB r
    v_WQ_B = v_WB_B + w_WB_B × r + v_rel
    a_WQ_B = a_WB_B + alpha_WB_B × r + w_WB_B × (w_WB_B × r) + 2 w_WB_B × v_rel + a_rel

(origin acceleration, tangential, centripetal, Coriolis, relative).  Results are
expressed in W by default, or in any body's frame (still derivatives in W).

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> kin = lw.kinematics(m, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
>>> pk = point_kinematics(kin, "link3", [0.5, 0.0, 0.0])
>>> np.round(pk.a, 12) + 0.0                   # centripetal: −ω² r toward the axis
array([-2.5,  0. ,  0. ])
"""

from __future__ import annotations

import numpy as np

from . import backend as bk
from .errors import InputError
from .framemotion import FrameMotion
from .kinematics import Kinematics
from .so3 import cross, matvec

__all__ = ["FrameMotion", "PointKinematics", "point_kinematics", "FrameKinematics", "frame_kinematics"]


#: the result of :func:`point_kinematics` (documented alias: one frame-motion type for every frame)
PointKinematics = FrameMotion
#: the result of :func:`frame_kinematics` (documented alias)
FrameKinematics = FrameMotion


def _vec3(x, name, batch_ok=True):
    x = bk.asarray(x)
    if x.ndim == 0 or x.shape[-1] != 3:
        raise InputError(f"{name} must have shape (..., 3), got {x.shape}")
    if x.dtype != object and not np.all(np.isfinite(x)):
        raise InputError(f"{name} contains NaN or infinite values")
    return x


def point_kinematics(kin: Kinematics, body, r, v_rel=None, a_rel=None, expressed_in="world") -> FrameMotion:
    """Position, velocity and five-term classical acceleration of a point on ``body``.

    ``r`` (..., 3): the point in the body frame; ``v_rel``/``a_rel`` (..., 3): its
    motion relative to the body, in the body frame (default: fixed in the body).
    The result is a :class:`~linkwork.framemotion.FrameMotion` of the point's frame
    (orientation R_WB: a point is a frame with R_BF = I); ``.p``, ``.v``, ``.a``
    are expressed in ``expressed_in`` (``"world"`` or a body name).
    """
    if not isinstance(kin, Kinematics):
        raise InputError(f"kin must be the Kinematics of lw.kinematics(model, q, ...), got {type(kin).__name__}")
    b = kin.index(body)
    r = _vec3(r, "r")
    R = kin.R_WB[..., b, :, :]
    p = kin.p_WB[..., b, :] + matvec(R, r)
    v = a = w = al = None
    if kin.w_WB_B is not None:
        w = kin.w_WB_B[..., b, :]
        wxr = cross(w, r)
        v = kin.v_WB_B[..., b, :] + wxr
        if v_rel is not None:
            v_rel = _vec3(v_rel, "v_rel")
            v = v + v_rel
        if kin.a_WB_B is not None:
            al = kin.alpha_WB_B[..., b, :]
            a = kin.a_WB_B[..., b, :] + cross(al, r) + cross(w, wxr)
            if v_rel is not None:
                a = a + 2 * cross(w, v_rel)
            if a_rel is not None:
                a = a + _vec3(a_rel, "a_rel")
    elif v_rel is not None or a_rel is not None:
        raise InputError("v_rel/a_rel need a kinematics result computed with qd (and qdd)")
    world = expressed_in in ("world", "W", "ground", None)
    R_WE = None if world else kin.R_WB[..., kin.index(expressed_in), :, :]
    return FrameMotion.in_frame(R, p, w, v, al, a, name=kin.model.names[b], expressed_in="world" if world else expressed_in,
                       R_WE=R_WE)


def frame_kinematics(kin: Kinematics, frame: str) -> FrameMotion:
    """The motion of a named frame (``model.frames``, or any body by name): ``kin.frame(frame)``.

    The :class:`~linkwork.framemotion.FrameMotion` has the pose (R_WF, p_WF), the vectors in W
    (``w_WF_W`` …) and in F itself (``w_WF_F``, ``v_WF_F``, ``alpha_WF_F``, ``a_WF_F``).
    """
    if not isinstance(kin, Kinematics):
        raise InputError(f"kin must be the Kinematics of lw.kinematics(model, q, ...), got {type(kin).__name__}")
    return kin.frame(frame)
