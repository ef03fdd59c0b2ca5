"""Rotations: skew/vee, Rodrigues, elementary rotations, roll-pitch-yaw, quaternions.

All functions are batched over leading dimensions ``...`` and accept SymPy
expressions (object arrays) as well as float or complex numbers.  Rotation
matrices ``R_AB`` map B-coordinates to A-coordinates (``x_A = R_AB @ x_B``); the
columns of ``R_AB`` are B's unit axes written in A, as in the lecture.

>>> import numpy as np
>>> R = rot_z(np.pi / 2)
>>> np.round(R @ [1.0, 0.0, 0.0], 12) + 0.0
array([0., 1., 0.])
"""

from __future__ import annotations

import math

import numpy as np

from . import backend as bk
from .errors import InputError

__all__ = [
    "skew",
    "vee",
    "cross",
    "matvec",
    "transpose",
    "rot_axis",
    "safe_norm",
    "rot_x",
    "rot_y",
    "rot_z",
    "rpy_to_R",
    "R_to_rpy",
    "quat_to_R",
    "R_to_quat",
    "is_rotation",
]


def cross(a, b):
    """Cross product a × b over the last axis (works for object arrays)."""
    a = np.asarray(a)
    b = np.asarray(b)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def matvec(M, v):
    """Batched matrix-vector product ``M @ v`` with shapes (..., m, n), (..., n) -> (..., m)."""
    return (np.asarray(M) @ np.asarray(v)[..., None])[..., 0]


def transpose(M):
    """Swap the last two axes (the inverse of a batch of rotation matrices)."""
    return np.swapaxes(M, -1, -2)


def skew(w):
    """The skew-symmetric matrix [w]× with [w]× x = w × x.  Shape (..., 3) -> (..., 3, 3).

    >>> skew([1.0, 2.0, 3.0])
    array([[ 0., -3.,  2.],
           [ 3.,  0., -1.],
           [-2.,  1.,  0.]])
    """
    w = bk.asarray(w)
    _check_last(w, 3, "w")
    z = bk.zeros(w.shape[:-1], w.dtype)
    w0, w1, w2 = w[..., 0], w[..., 1], w[..., 2]
    rows = [np.stack([z, -w2, w1], -1), np.stack([w2, z, -w0], -1), np.stack([-w1, w0, z], -1)]
    return np.stack(rows, axis=-2)


def vee(S):
    """The vector of a skew-symmetric matrix, vee([w]×) = w.  Shape (..., 3, 3) -> (..., 3).

    Uses the antisymmetric part, ½(S − Sᵀ), so a nearly skew input (Ṙ Rᵀ from
    finite differences) gives its best skew approximation.

    >>> vee(skew([1.0, 2.0, 3.0]))
    array([1., 2., 3.])
    """
    S = np.asarray(S)
    if S.shape[-2:] != (3, 3):
        raise InputError(f"vee expects (..., 3, 3) matrices, got shape {S.shape}")
    return np.stack(
        [(S[..., 2, 1] - S[..., 1, 2]) / 2, (S[..., 0, 2] - S[..., 2, 0]) / 2, (S[..., 1, 0] - S[..., 0, 1]) / 2],
        axis=-1,
    )


def safe_norm(v) -> np.ndarray:
    """Euclidean length over the last axis, scaled first: ‖v‖ = s ‖v / s‖ with s = max |vᵢ|, so that
    entries of 1e200 (whose squares overflow) or 1e-200 (whose squares underflow) give their true length.

    >>> float(safe_norm([1e200, 1e200, 0.0])) / 1e200, float(safe_norm([0.0, 0.0, 0.0]))
    (1.4142135623730951, 0.0)
    """
    v = np.asarray(v, dtype=float)
    s = np.abs(v).max(axis=-1, keepdims=True, initial=0.0)
    with np.errstate(over="ignore"):
        return s[..., 0] * np.sqrt(np.sum((v / np.where(s > 0, s, 1.0)) ** 2, axis=-1))


def rot_axis(axis, angle):
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues' formula).

        R = cos θ · I + sin θ · [k]× + (1 − cos θ) · k kᵀ

    ``axis`` (..., 3) must be a unit vector; ``angle`` (...).  Returns (..., 3, 3).

    >>> import numpy as np
    >>> np.allclose(rot_axis([0.0, 0.0, 1.0], 0.3), rot_z(0.3))
    True
    """
    k = bk.asarray(axis)
    _check_last(k, 3, "axis")
    th = bk.asarray(angle)
    c = bk.cos(th)[..., None, None]
    s = bk.sin(th)[..., None, None]
    if bk.is_symbolic(k, th):
        k = bk.asarray(k, symbolic=True)
        I = bk.eye(3, object)
    else:
        I = np.eye(3)
    kkT = k[..., :, None] * k[..., None, :]
    return c * I + s * skew(k) + (1 - c) * kkT


def _elementary(angle, i: int):
    th = bk.asarray(angle)
    c, s = bk.cos(th), bk.sin(th)
    dtype = bk.result_dtype(th)
    one = bk.eye(1, dtype)[0, 0]
    o = bk.zeros(th.shape, dtype)
    l = o + one
    j, k = (i + 1) % 3, (i + 2) % 3
    M = [[None] * 3 for _ in range(3)]
    for r in range(3):
        for col in range(3):
            M[r][col] = o
    M[i][i] = l
    M[j][j] = c
    M[k][k] = c
    M[j][k] = -s
    M[k][j] = s
    return np.stack([np.stack(row, -1) for row in M], -2)


def rot_x(angle):
    """Elementary rotation about x: [[1,0,0],[0,c,−s],[0,s,c]].  (...) -> (..., 3, 3)."""
    return _elementary(angle, 0)


def rot_y(angle):
    """Elementary rotation about y: [[c,0,s],[0,1,0],[−s,0,c]].  (...) -> (..., 3, 3)."""
    return _elementary(angle, 1)


def rot_z(angle):
    """Elementary rotation about z: [[c,−s,0],[s,c,0],[0,0,1]].  (...) -> (..., 3, 3)."""
    return _elementary(angle, 2)


def rpy_to_R(rpy):
    """Roll-pitch-yaw (URDF convention): R = R_z(yaw) · R_y(pitch) · R_x(roll).  (..., 3) -> (..., 3, 3).

    >>> import numpy as np
    >>> np.allclose(R_to_rpy(rpy_to_R([0.1, -0.2, 0.3])), [0.1, -0.2, 0.3])
    True
    """
    rpy = bk.asarray(rpy)
    _check_last(rpy, 3, "rpy")
    if rpy.dtype == object:
        return rot_z(rpy[..., 2]) @ rot_y(rpy[..., 1]) @ rot_x(rpy[..., 0])
    return _rpy_numeric(rpy)


def _rpy_numeric(rpy: np.ndarray) -> np.ndarray:
    """R_z(y) R_y(p) R_x(r) for numbers, written out (one vectorised pass, no 3×3 products).

    A = R_z R_y = [[cy cp, −sy, cy sp], [sy cp, cy, sy sp], [−sp, 0, cp]]; then
    R = A R_x: column 0 is A's, column 1 is A₁ cr + A₂ sr, column 2 is A₂ cr − A₁ sr.
    One float rotation (a model builder's case, once per body) takes the scalar road.
    """
    rpy = rpy.astype(np.result_type(rpy.dtype, np.float64), copy=False)
    if rpy.shape == (3,) and rpy.dtype == np.float64:
        (cr, cp, cy), (sr, sp, sy) = [math.cos(v) for v in rpy.tolist()], [math.sin(v) for v in rpy.tolist()]
        R = np.empty((3, 3))
    else:
        c, s = np.cos(rpy), np.sin(rpy)
        (cr, cp, cy), (sr, sp, sy) = np.moveaxis(c, -1, 0), np.moveaxis(s, -1, 0)
        R = np.empty(rpy.shape + (3,), dtype=c.dtype)
    a02, a12 = cy * sp, sy * sp
    R[..., 0, 0], R[..., 1, 0], R[..., 2, 0] = cy * cp, sy * cp, -sp
    R[..., 0, 1] = a02 * sr - sy * cr
    R[..., 1, 1] = cy * cr + a12 * sr
    R[..., 2, 1] = cp * sr
    R[..., 0, 2] = a02 * cr + sy * sr
    R[..., 1, 2] = a12 * cr - cy * sr
    R[..., 2, 2] = cp * cr
    return R


def R_to_rpy(R):
    """Inverse of :func:`rpy_to_R` (numeric), pitch in [−π/2, π/2].  (..., 3, 3) -> (..., 3)."""
    R = np.asarray(R, dtype=float)
    pitch = np.arctan2(-R[..., 2, 0], np.hypot(R[..., 0, 0], R[..., 1, 0]))
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], -1)


def quat_to_R(quat):
    """Unit quaternion (w, x, y, z), scalar first, to a rotation matrix.  (..., 4) -> (..., 3, 3).

        R = I + 2w [v]× + 2 [v]×²,   v = (x, y, z)

    >>> import numpy as np
    >>> np.allclose(quat_to_R([np.cos(0.2), 0, 0, np.sin(0.2)]), rot_z(0.4))
    True
    """
    qt = bk.asarray(quat)
    _check_last(qt, 4, "quat")
    w = qt[..., 0][..., None, None]
    V = skew(qt[..., 1:])
    I = bk.eye(3, object) if qt.dtype == object else np.eye(3)
    return I + 2 * w * V + 2 * (V @ V)


def R_to_quat(R):
    """Rotation matrix to a unit quaternion (w, x, y, z) with w ≥ 0 (numeric, Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise InputError(f"R_to_quat expects (..., 3, 3) matrices, got shape {R.shape}")
    flat = R.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for n, M in enumerate(flat):
        tr = np.trace(M)
        cands = np.array([tr, M[0, 0], M[1, 1], M[2, 2]])
        k = int(np.argmax(cands))
        if k == 0:
            s = 2 * np.sqrt(1 + tr)
            q = [s / 4, (M[2, 1] - M[1, 2]) / s, (M[0, 2] - M[2, 0]) / s, (M[1, 0] - M[0, 1]) / s]
        elif k == 1:
            s = 2 * np.sqrt(1 + M[0, 0] - M[1, 1] - M[2, 2])
            q = [(M[2, 1] - M[1, 2]) / s, s / 4, (M[0, 1] + M[1, 0]) / s, (M[0, 2] + M[2, 0]) / s]
        elif k == 2:
            s = 2 * np.sqrt(1 + M[1, 1] - M[0, 0] - M[2, 2])
            q = [(M[0, 2] - M[2, 0]) / s, (M[0, 1] + M[1, 0]) / s, s / 4, (M[1, 2] + M[2, 1]) / s]
        else:
            s = 2 * np.sqrt(1 + M[2, 2] - M[0, 0] - M[1, 1])
            q = [(M[1, 0] - M[0, 1]) / s, (M[0, 2] + M[2, 0]) / s, (M[1, 2] + M[2, 1]) / s, s / 4]
        q = np.array(q)
        out[n] = q if q[0] >= 0 else -q
    return out.reshape(R.shape[:-2] + (4,))


def is_rotation(R, tol: float = 1e-9) -> bool:
    """True if every matrix in the batch is orthonormal with determinant +1 (numeric)."""
    R = np.asarray(R, dtype=float)
    err = np.abs(R @ transpose(R) - np.eye(3)).max(initial=0.0)
    return bool(err <= tol and np.all(np.abs(np.linalg.det(R) - 1) <= tol))


def _check_last(a: np.ndarray, n: int, name: str) -> None:
    if a.ndim == 0 or a.shape[-1] != n:
        raise InputError(f"{name} must have last dimension {n}, got shape {a.shape}")
