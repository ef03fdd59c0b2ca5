"""Modern Robotics' product of exponentials (Lynch & Park, ch. 4) to a :class:`Model`.

A serial chain of n joints is given by its screw axes S_i = (ω_i, v_i) — angular part first, the
book's order — as the columns of a 6×n array (the book's ``Slist``), and the home pose M (4×4) of
the end-effector.  Space form (``frame="space"``, the axes in the fixed frame {s} at q = 0):

    T_sb(q) = e^[S_1]q_1 · e^[S_2]q_2 ⋯ e^[S_n]q_n · M                  (FKinSpace)

Body form (``frame="body"``, the axes ``Blist`` in the end-effector frame {b} at q = 0):

    T_sb(q) = M · e^[B_1]q_1 ⋯ e^[B_n]q_n,      S_i = Ad_M B_i             (FKinBody)

A revolute axis has ‖ω‖ = 1 and ω·v = 0: it is the line through q_i = ω × v (the point of the
axis nearest the origin; v = −ω × q_i), direction ω.  A prismatic axis has ω = 0, ‖v‖ = 1: a
translation along v.  A screw with ‖ω‖ = 1 and pitch h = ω·v ≠ 0 is a helical joint (``"H"``, pitch h):
v = −ω × q_i + h ω, the same line through q_i = ω × v, turning by q and sliding by h q along ω.

The model: body ``link<i>`` (or ``names[i]``) is the lecture's joint frame of joint i, its home
pose T_i0 = (R_i, p_i) with z along ω_i (R, H) or v_i (P) and origin q_i (R, H) or the previous joint's
origin (P); R_i is the smallest rotation taking ẑ to the axis (I for an axis along +z).  Joint i
then hangs from joint i−1 at T_(i−1)0⁻¹ T_i0 and moves as Rz(q_i) / Tz(q_i) / Rz(q_i) Tz(h q_i), and since
T_i0 · Rz(q) · T_i0⁻¹ = e^[S_i]q (and so for the others), the pose of body i is e^[S_1]q_1 ⋯ e^[S_i]q_i T_i0.  The
end-effector is a fixed body named ``tool`` (the last body, so ``lw.jacobian(model, q)`` and
:func:`linkwork.poe_jacobians.space_jacobian` default to it) placed at T_n0⁻¹ M: kin["tool"]
at q is FKinSpace(M, Slist, q).  Numbers only (no SymPy constants); q may be anything the
kinematics takes.

>>> import numpy as np, linkwork as lw
>>> Slist = np.array([[0, 0, 1, 0, 0, 0], [0, 0, 1, 0, -1, 0]], float).T       # planar 2R, links of 1
>>> M = np.eye(4); M[0, 3] = 2.0
>>> m = from_poe(Slist, M)
>>> m.names, m.q_names
(('ground', 'link1', 'link2', 'tool'), ('q1', 'q2'))
>>> np.round(lw.kinematics(m, [0.0, np.pi / 2])["tool"].p, 12) + 0.0
array([1., 1., 0.])
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .errors import ModelError
from .model import Model, ModelBuilder, check_rotation

__all__ = ["from_poe", "adjoint", "screw_to_space", "TOL"]

#: tolerance of the checks: ‖ω‖ = 1, ‖v‖ = 1 (prismatic), pitch ω·v = 0 (relative to max(1, ‖v‖): else helical),
#: ω = 0 (‖ω‖ below it means prismatic), M's rotation and last row
TOL = 1e-9


def adjoint(T) -> np.ndarray:
    """The 6×6 adjoint Ad_T of a transform T = (R, p), in Modern Robotics' order (angular first):
    Ad_T = [[R, 0], [[p]× R, R]], so that a twist V_b in {b} is V_s = Ad_T V_b in {s} (T = T_sb).
    Batched over ``...``.

    >>> T = np.eye(4); T[:3, 3] = (1.0, 0.0, 0.0)
    >>> adjoint(T) @ [0, 0, 1, 0, 0, 0] + 0.0          # rotation about z through (1, 0, 0)
    array([ 0.,  0.,  1.,  0., -1.,  0.])
    """
    T = np.asarray(T, dtype=float)
    R, p = T[..., :3, :3], T[..., :3, 3]
    px = np.zeros(p.shape + (3,))
    px[..., 0, 1], px[..., 0, 2], px[..., 1, 2] = -p[..., 2], p[..., 1], -p[..., 0]
    px = px - np.swapaxes(px, -1, -2)
    out = np.zeros(T.shape[:-2] + (6, 6))
    out[..., :3, :3] = R
    out[..., 3:, 3:] = R
    out[..., 3:, :3] = px @ R
    return out


def _home_pose(M, where: str) -> np.ndarray:
    try:
        M = np.array(M, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: the home pose M must be a 4×4 array of numbers, got {M!r}") from None
    if M.shape != (4, 4):
        raise ModelError(f"{where}: the home pose M must be a 4×4 homogeneous transform, got shape {M.shape}")
    if not np.isfinite(M).all():
        raise ModelError(f"{where}: the home pose M has non-finite entries")
    if np.abs(M[3] - (0, 0, 0, 1)).max() > TOL:
        raise ModelError(f"{where}: the home pose M's last row must be [0, 0, 0, 1], got {M[3].tolist()}")
    check_rotation(M[:3, :3], None, f"{where}: the rotation of the home pose M")
    return M


def _screws(screw_axes, name: str, where: str) -> np.ndarray:
    try:
        S = np.array(screw_axes, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: {name} must be a 6×n array of numbers (columns = joints), got "
                         f"{screw_axes!r}") from None
    if S.ndim != 2 or S.shape[0] != 6 or S.shape[1] == 0:
        hint = " (columns are the joints: pass its transpose)" if S.ndim == 2 and S.shape[1] == 6 else ""
        raise ModelError(f"{where}: {name} must have shape (6, n) with n ≥ 1 — one column (ω, v) per joint, "
                         f"as the book's Slist/Blist — got shape {S.shape}{hint}")
    if not np.isfinite(S).all():
        raise ModelError(f"{where}: {name} has non-finite entries")
    for i in range(S.shape[1]):
        w, v = S[:3, i], S[3:, i]
        nw, nv = np.linalg.norm(w), np.linalg.norm(v)
        col = f"{where}: {name} column {i + 1} (ω = {w.tolist()}, v = {v.tolist()})"
        if nw <= TOL:
            if abs(nv - 1) > TOL:
                raise ModelError(f"{col}: a prismatic axis (ω = 0) needs ‖v‖ = 1, got ‖v‖ = {nv:.12g}"
                                 + ("" if nv else "; a zero screw axis moves nothing"))
        elif abs(nw - 1) > TOL:
            raise ModelError(f"{col}: a revolute axis needs ‖ω‖ = 1, got ‖ω‖ = {nw:.12g}; divide the column by "
                             "‖ω‖ (and the joint variable scales by it)")
    return S


def screw_to_space(screw_axes, M, frame: str = "space") -> np.ndarray:
    """The space-frame axes (6, n): ``screw_axes`` themselves for ``frame="space"``, Ad_M B_i for "body"
    (both checked as :func:`from_poe` checks them).

    >>> M = np.eye(4); M[0, 3] = 2.0
    >>> screw_to_space(np.array([[0, 0, 1, 0, 2, 0]], float).T, M, "body")[:, 0] + 0.0
    array([0., 0., 1., 0., 0., 0.])
    """
    if frame not in ("space", "body"):
        raise ModelError(f"from_poe: frame must be 'space' (Slist) or 'body' (Blist), got {frame!r}")
    name = "Slist" if frame == "space" else "Blist"
    S = _screws(screw_axes, name, "from_poe")
    M = _home_pose(M, "from_poe")
    return S if frame == "space" else adjoint(M) @ S


def _z_to(u) -> np.ndarray:
    """The smallest rotation R with R ẑ = u (u unit): Rodrigues about ẑ × u; near −ẑ via Rx(π)."""
    flip = u[2] < -0.5
    if flip:                                  # R = Rx(π) R', R' ẑ = Rx(π) u, which is near +ẑ
        u = np.array([u[0], -u[1], -u[2]])
    k = np.array([-u[1], u[0], 0.0])          # ẑ × u
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R = np.eye(3) + K + K @ K / (1.0 + u[2])
    return np.diag([1.0, -1.0, -1.0]) @ R if flip else R


def _names(given, n: int, default: str, what: str) -> list:
    if given is None:
        return [f"{default}{i + 1}" for i in range(n)]
    if isinstance(given, str) or not isinstance(given, Sequence) or len(given) != n:
        raise ModelError(f"from_poe: {what} must be a sequence of {n} names (one per screw axis), got {given!r}")
    for x in given:
        if not isinstance(x, str) or not x:
            raise ModelError(f"from_poe: {what} must be non-empty strings, got {x!r}")
    return list(given)


def from_poe(screw_axes, M, *, frame: str = "space", names: Sequence[str] | None = None,
             q_names: Sequence[str] | None = None) -> Model:
    """A serial :class:`Model` from screw axes (6, n) and the end-effector's home pose M (4×4).

    ``screw_axes``: columns S_i = (ω_i, v_i), angular first — the book's ``Slist`` (``frame="space"``,
    axes in {s}) or ``Blist`` (``frame="body"``, axes in the end-effector frame at home).  ‖ω‖ = 1 and
    ω·v = 0 is a revolute joint, ‖ω‖ = 1 and ω·v = h ≠ 0 a helical one of pitch h, ω = 0 and ‖v‖ = 1 a
    prismatic one; anything else (an unnormalised axis) is a ModelError.  ``names``: the n moving bodies (default ``link1 …``);
    ``q_names``: the coordinates (default ``q1 …``).  The end-effector is the last body, the fixed
    ``tool``, and ``lw.kinematics(model, q)["tool"].T_WF`` equals FKinSpace(M, Slist, q) /
    FKinBody(M, Blist, q).
    """
    S = screw_to_space(screw_axes, M, frame)
    M = _home_pose(M, "from_poe")
    n = S.shape[1]
    names = _names(names, n, "link", "names")
    q_names = _names(q_names, n, "q", "q_names")
    b = ModelBuilder()
    parent, R_prev, p_prev = "ground", np.eye(3), np.zeros(3)
    for i in range(n):
        w, v = S[:3, i], S[3:, i]
        nw = np.linalg.norm(w)
        kw = {}
        if nw > TOL:                          # revolute (helical): z along ω, origin on the axis, q_i = ω × v
            jt, u = "R", w / nw
            p = np.cross(u, v)
            h = float(u @ v)
            if abs(h) > TOL * max(1.0, np.linalg.norm(v)):
                jt, kw = "H", {"pitch": h}
        else:                                 # prismatic: z along v, origin kept from the previous joint
            jt, u, p = "P", v / np.linalg.norm(v), p_prev
        R = _z_to(u)
        b.add_body(names[i], parent, jt, q_name=q_names[i], R=R_prev.T @ R, xyz=R_prev.T @ (p - p_prev),
                   where=f"from_poe: joint {i + 1} ({names[i]!r})", **kw)
        parent, R_prev, p_prev = names[i], R, p
    b.add_body("tool", parent, "fixed", R=R_prev.T @ M[:3, :3], xyz=R_prev.T @ (M[:3, 3] - p_prev),
               where="from_poe: the end-effector 'tool'")
    return b.build()
