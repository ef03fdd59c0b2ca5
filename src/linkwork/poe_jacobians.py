"""Modern Robotics' space and body Jacobians (Lynch & Park, ch. 5), from the geometric Jacobian.

Modern Robotics writes a twist angular part first, V = (ω, v), and has two of them for a body
with frame {b} at T_sb = (R, p):

    V_s = (ω_s, v_s)   in the fixed frame {s}: v_s is the velocity of the body-fixed point that is at
                       the origin of {s} now, v_s = v_p + ω_s × (0 − p) = v_p − ω_s × p;  [V_s] = Ṫ T⁻¹
    V_b = (ω_b, v_b)   in {b}: ω_b = Rᵀ ω_s, v_b = Rᵀ v_p, the velocity of {b}'s origin;   [V_b] = T⁻¹ Ṫ

with v_p = ṗ.  :func:`linkwork.jacobians.jacobian` (``frame="world"``) gives J_w, rows [v_Q; ω] of
a point Q = p (rows linear first, in W = {s}), and each MR Jacobian is that matrix moved by one
formula (J_s q̇ = V_s, J_b q̇ = V_b):

    J_s = [[0, I], [I, [p]×]] J_w          (rows swapped; v_s = v_p + p × ω)
    J_b = [[0, Rᵀ], [Rᵀ, 0]] J_w           (rows swapped and expressed in {b})

For a serial chain of screw axes these are JacobianSpace(Slist, q) and JacobianBody(Blist, q),
J_s = Ad_T J_b.  J_s is the same for every point of the body (only ``body`` matters); J_b is that of
the frame {b}: a named frame (``point="tool0"``: its orientation R_WF), else the body's frame
moved to ``point`` (coordinates in the body).  Batched over q (..., nq) -> (..., 6, nq); numbers,
complex or SymPy, as the reference recursion.

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> Js = space_jacobian(m, [0.0, 0.0, 0.0])
>>> Js[[2, 3, 4]].round(12) + 0.0            # ω_z, v_x, v_y: the joints on z through x = 0, 1, 2
array([[ 1.,  1.,  1.],
       [ 0.,  0.,  0.],
       [ 0., -1., -2.]])
"""

from __future__ import annotations

import numpy as np

from .jacobians import jacobian, resolve_target
from .kinematics import joint_vector, kinematics
from .model import Model
from .so3 import cross, matvec, transpose

__all__ = ["space_jacobian", "body_jacobian"]


def _rows(J):
    """(J_v, J_ω) of a (..., 6, nq) Jacobian as column stacks (..., nq, 3)."""
    Jt = np.swapaxes(J, -1, -2)
    return Jt[..., :3], Jt[..., 3:]


def _pose(model: Model, q, body, point):
    """R_WF, p_WF (batched) of the frame the MR Jacobians are taken at, and (body, point) for jacobian()."""
    b, r = resolve_target(model, body, point)
    R_BF = model.frame(point).R_BF if isinstance(point, str) else np.eye(3)
    kin = kinematics(model, q)
    R_WB = kin.R_WB[..., b, :, :]
    return R_WB @ R_BF, kin.p_WB[..., b, :] + matvec(R_WB, r), b, r


def space_jacobian(model: Model, q, body=None, point=None) -> np.ndarray:
    """Modern Robotics' space Jacobian J_s (..., 6, nq), rows [ω_s; v_s] in {s} = W: J_s q̇ = V_s.

    ``body``/``point`` as for :func:`linkwork.jacobians.jacobian` (default: the last body, e.g. the
    ``tool`` of :func:`linkwork.poe.from_poe`); J_s depends only on the body, not on the point.
    J_s = [[0, I], [I, [p]×]] J_w: v_s = v_p + p × ω.
    """
    q = joint_vector(model, q, "q")
    _, p, b, r = _pose(model, q, body, point)
    Jv, Jw = _rows(jacobian(model, q, b, r))
    vs = Jv + cross(p[..., None, :], Jw)
    return np.swapaxes(np.concatenate([Jw, vs], axis=-1), -1, -2)


def body_jacobian(model: Model, q, body=None, point=None) -> np.ndarray:
    """Modern Robotics' body Jacobian J_b (..., 6, nq), rows [ω_b; v_b] in the frame {b}: J_b q̇ = V_b.

    {b}: the named frame ``point``, else the body frame moved to ``point`` (default the last body's
    origin).  J_b = [[0, Rᵀ], [Rᵀ, 0]] J_w at {b}'s origin, R = R_WF.
    """
    q = joint_vector(model, q, "q")
    R, _, b, r = _pose(model, q, body, point)
    Jv, Jw = _rows(jacobian(model, q, b, r))
    Rt = transpose(R)[..., None, :, :]
    J = np.concatenate([matvec(Rt, Jw), matvec(Rt, Jv)], axis=-1)
    return np.swapaxes(J, -1, -2)
