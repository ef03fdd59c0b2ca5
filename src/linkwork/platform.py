"""Platform utilities: a frame from points, and ω, α from a rotation matrix and its derivatives.

The lecture finds the 3-RPS platform's pose from its three spherical-joint
centres S₁, S₂, S₃ (points (..., n, 3)):

    p = (1/n) Σ S_i                                  the centroid
    x = (S_k − p)/|S_k − p|   ("outward", toward S_k) or (p − S_k)/|p − S_k|  ("inward")
    z = (S₂ − S₁) × (S₃ − S₁) / |…|                  the plane normal (right hand, order 1→2→3)
    y = z × x,   R = [x y z]                         (columns: the platform axes in W)

and its angular velocity from Ṙ (lecture: "ω from Ṙ Rᵀ"):

    [ω_space]× = Ṙ Rᵀ,   [ω_body]× = Rᵀ Ṙ  (ω_space = R ω_body)
    [α_space]× = d/dt (Ṙ Rᵀ) = R̈ Rᵀ + Ṙ Ṙᵀ,   [α_body]× = Rᵀ R̈ + Ṙᵀ Ṙ

Ṙ and R̈ of a frame from moving points follow from the points' velocities and
accelerations by differentiating the formulas above (product rule and the
derivative of a normalisation u/|u|) — no finite differences.  Batched over
``...``; works on SymPy object arrays.

>>> import numpy as np
>>> S = np.array([[1.0, 0, 0], [-0.5, np.sqrt(3) / 2, 0], [-0.5, -np.sqrt(3) / 2, 0]])
>>> f = frame_from_points(S)
>>> np.round(f.R, 12) + 0.0
array([[1., 0., 0.],
       [0., 1., 0.],
       [0., 0., 1.]])
>>> V = np.cross([0.0, 0.0, 2.0], S)          # the points of a body spinning at 2 rad/s about z
>>> np.round(frame_from_points(S, V).w_space, 12) + 0.0
array([0., 0., 2.])
"""

from __future__ import annotations

import numpy as np

from . import backend as bk
from .errors import InputError
from .framemotion import FrameMotion
from .so3 import cross, transpose, vee

__all__ = ["PointFrame", "frame_from_points", "frame_of_points", "angular_velocity", "angular_acceleration"]


def angular_velocity(R, Rd, frame: str = "space"):
    """ω from R and Ṙ (..., 3, 3): vee(Ṙ Rᵀ) in the space frame, vee(Rᵀ Ṙ) in the body frame.

    >>> import numpy as np
    >>> from linkwork.so3 import rot_z, skew
    >>> R = rot_z(0.3); Rd = skew([0.0, 0.0, 1.5]) @ R
    >>> np.round(angular_velocity(R, Rd), 12) + 0.0
    array([0. , 0. , 1.5])
    """
    R, Rd = np.asarray(R), np.asarray(Rd)
    if frame == "space":
        return vee(Rd @ transpose(R))
    if frame == "body":
        return vee(transpose(R) @ Rd)
    raise InputError(f"frame must be 'space' or 'body', got {frame!r}")


def angular_acceleration(R, Rd, Rdd, frame: str = "space"):
    """α = d ω / dt: vee(R̈ Rᵀ + Ṙ Ṙᵀ) (space) or vee(Rᵀ R̈ + Ṙᵀ Ṙ) (body).

    >>> import numpy as np
    >>> from linkwork.so3 import rot_z, skew
    >>> R, w, al = rot_z(0.3), np.array([0.0, 0.0, 1.5]), np.array([0.0, 0.0, -2.0])
    >>> Rd, Rdd = skew(w) @ R, (skew(al) + skew(w) @ skew(w)) @ R
    >>> np.round(angular_acceleration(R, Rd, Rdd), 12) + 0.0
    array([ 0.,  0., -2.])
    """
    R, Rd, Rdd = np.asarray(R), np.asarray(Rd), np.asarray(Rdd)
    if frame == "space":
        return vee(Rdd @ transpose(R) + Rd @ transpose(Rd))
    if frame == "body":
        return vee(transpose(R) @ Rdd + transpose(Rd) @ Rd)
    raise InputError(f"frame must be 'space' or 'body', got {frame!r}")


#: the result of :func:`frame_from_points` (documented alias): the one frame-motion type, whose
#: ``Rd``, ``pd``, ``Rdd``, ``pdd``, ``w_space``, ``w_body``, ``alpha_space``, ``alpha_body`` are the
#: names this class had (aliases of Ṙ = [w_WF_W]× R_WF, v_WF_W, R̈, a_WF_W, w_WF_W, w_WF_F, alpha_WF_W,
#: alpha_WF_F)
PointFrame = FrameMotion


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _normalize(u, ud=None, udd=None):
    """x = u/|u| and its derivatives:  ṅ = x·u̇,  ẋ = (u̇ − ṅ x)/n,  n̈ = ẋ·u̇ + x·ü,  ẍ = (ü − n̈ x − 2 ṅ ẋ)/n."""
    n = bk.sqrt(_dot(u, u))[..., None]
    x = u / n
    xd = xdd = None
    if ud is not None:
        nd = _dot(x, ud)[..., None]
        xd = (ud - nd * x) / n
        if udd is not None:
            ndd = (_dot(xd, ud) + _dot(x, udd))[..., None]
            xdd = (udd - ndd * x - 2 * nd * xd) / n
    return x, xd, xdd


def _cross3(a, b):
    """(a × b, its first and second derivatives) for triples (value, rate, acceleration)."""
    (a0, a1, a2), (b0, b1, b2) = a, b
    c0 = cross(a0, b0)
    c1 = None if a1 is None else cross(a1, b0) + cross(a0, b1)
    c2 = None if a2 is None else cross(a2, b0) + 2 * cross(a1, b1) + cross(a0, b2)
    return c0, c1, c2


def frame_from_points(points, velocities=None, accelerations=None, x_point: int = 0,
                      x_sense: str = "outward", name: str = "") -> FrameMotion:
    """The frame of a platform through ``points`` (..., n ≥ 3, 3), with its rates.

    Origin: the centroid p.  x: toward ``points[x_point]`` from p (``x_sense="outward"``)
    or from it toward p (``"inward"``).  z: the normal (P₁ − P₀) × (P₂ − P₀) of the
    first three points, normalised (for n > 3 the first three must not be collinear).
    y = z × x.  With ``velocities`` (and ``accelerations``) of the points, Ṙ, ṗ (and
    R̈, p̈) by the product rule, and then

        w_WF_W = vee(Ṙ Rᵀ)      v_WF_W = ṗ      alpha_WF_W = vee(R̈ Rᵀ + Ṙ Ṙᵀ)      a_WF_W = p̈

    returned as a :class:`~linkwork.framemotion.FrameMotion` named ``name`` (``.Rd``,
    ``.w_space``… are its aliases of the old :class:`PointFrame` names).

    >>> import numpy as np
    >>> S = np.array([[1.0, 0, 0], [-0.5, np.sqrt(3) / 2, 0], [-0.5, -np.sqrt(3) / 2, 0]])
    >>> f = frame_from_points(S, np.cross([0.0, 0.0, 2.0], S), np.zeros((3, 3)) - 4 * S)
    >>> np.round(f.w_WF_W, 12) + 0.0, np.round(f.a_WF_W, 12) + 0.0     # spinning at 2 rad/s about z
    (array([0., 0., 2.]), array([0., 0., 0.]))
    """
    P = bk.asarray(points)
    if P.ndim < 2 or P.shape[-1] != 3 or P.shape[-2] < 3:
        raise InputError(f"points must have shape (..., n >= 3, 3), got {P.shape}")
    if x_sense not in ("outward", "inward"):
        raise InputError(f"x_sense must be 'outward' or 'inward', got {x_sense!r}")
    n = P.shape[-2]
    if not -n <= x_point < n:
        raise InputError(f"x_point {x_point} out of range for {n} points")
    V = None if velocities is None else bk.asarray(velocities)
    A = None if accelerations is None else bk.asarray(accelerations)
    if A is not None and V is None:
        raise InputError("accelerations need velocities too")
    for X, nm in ((V, "velocities"), (A, "accelerations")):
        if X is not None and X.shape[-2:] != P.shape[-2:]:
            raise InputError(f"{nm} must have the points' shape (..., {n}, 3), got {X.shape}")

    def trip(i=None, mean=False):
        out = []
        for X in (P, V, A):
            if X is None:
                out.append(None)
            else:
                out.append(np.sum(X, axis=-2) / n if mean else X[..., i, :])
        return out

    c = trip(mean=True)
    s = 1 if x_sense == "outward" else -1
    u = [None if (a is None or b is None) else s * (a - b) for a, b in zip(trip(x_point), c)]
    x = _normalize(*u)
    d1 = [None if a is None else a - b for a, b in zip(trip(1), trip(0))]
    d2 = [None if a is None else a - b for a, b in zip(trip(2), trip(0))]
    z = _normalize(*_cross3(d1, d2))
    y = _cross3(z, x)
    R = [None if x[k] is None else np.stack([x[k], y[k], z[k]], axis=-1) for k in range(3)]
    w = None if R[1] is None else angular_velocity(R[0], R[1])
    alpha = None if R[2] is None else angular_acceleration(R[0], R[1], R[2])
    return FrameMotion(R[0], c[0], w, c[1], alpha, c[2], name=name)


def frame_of_points(kin, names, x_point: int = 0, x_sense: str = "outward", name: str = "") -> FrameMotion:
    """The frame through named points of a kinematics result (a platform through its joint centres).

    Each of ``names`` is a body or named frame of ``kin.model`` (a mechanism's points are
    frames of its tree).  With their positions p_WQ (and v_WQ_W, a_WQ_W when ``kin`` has
    rates) from :meth:`~linkwork.kinematics.Kinematics.frame`, the frame is
    :func:`frame_from_points` of them, returned as a
    :class:`~linkwork.framemotion.FrameMotion`:

        R_WF, p_WF = R, p                 w_WF_W = vee(Ṙ Rᵀ)          v_WF_W = ṗ
        alpha_WF_W = vee(R̈ Rᵀ + Ṙ Ṙᵀ)      a_WF_W = p̈

    >>> import numpy as np, linkwork as lw
    >>> b = lw.ModelBuilder(); _ = b.add_body("disc", joint="R")
    >>> for k in range(3):
    ...     _ = b.add_frame(f"S{k + 1}", "disc", xyz=(np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3), 0))
    >>> f = frame_of_points(lw.kinematics(b.build(), [0.0], [2.0]), ["S1", "S2", "S3"])
    >>> np.round(f.w_WF_W, 12) + 0.0, np.round(f.R_WF, 12) + 0.0
    (array([0., 0., 2.]), array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]]))
    """
    fms = [kin.frame(n) for n in names]
    P = np.stack([f.p_WF for f in fms], -2)
    V = None if fms[0].v_WF_W is None else np.stack([f.v_WF_W for f in fms], -2)
    A = None if fms[0].a_WF_W is None else np.stack([f.a_WF_W for f in fms], -2)
    return frame_from_points(P, V, A, x_point=x_point, x_sense=x_sense, name=name)
