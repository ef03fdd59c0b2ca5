"""The Jacobian's family: its time derivative J̇, its derivative ∂J/∂q, and the measures of
manipulability built on it — all from the same outward recursion as :func:`~linkwork.jacobians.jacobian`.

Notation (docs/architecture.md): Q is a point on body B (``body``, ``point`` as in ``jacobian``),
J_W = [J_v; J_ω] its geometric Jacobian in W (rows linear then angular: v_WQ = J_v q̇, ω_WB = J_ω q̇),
J_B = diag(R_BW, R_BW) J_W the same rows in B.  Joint column j moves body C_j, whose parent is P_j.

Column j of J_W is the motion the recursion gives for q̇ = e_j: the twist of joint j's axis, which
is fixed in P_j, seen at Q.  Along a motion q̇ that axis moves with P_j, so (Featherstone's
Ṡ_j = v_P × S_j, moved from W's origin to Q):

    d/dt J_ω[:, j] = Ω_j × J_ω[:, j]
    d/dt J_v[:, j] = Ω_j × J_v[:, j] + J_ω[:, j] × (v_WQ − v_Pj(Q))                       (D1)

with Ω_j = ω_WPj and v_Pj(Q) = v_WPj + Ω_j × (p_WQ − p_WPj) (the point of P_j at Q) from the velocity
pass at q̇, and the columns from the pass at the unit rates.  In B, with ω_B = ω_WB expressed in B:

    J̇_B[:, j] = diag(R_BW, R_BW) J̇_W[:, j] − [ω_B × J_Bv[:, j]; ω_B × J_Bω[:, j]]               (D2)

The Hessian is (D1), (D2) at q̇ = e_k: ``H[..., :, j, k] = ∂J[:, j]/∂q_k`` and ``J̇ = H q̇``.

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> q, qd = np.array([0.1, 0.2, 0.3]), np.array([1.0, -0.5, 2.0])
>>> Jd = jacobian_dot(m, q, qd)
>>> bool(np.allclose(Jd @ qd, lw.jacobian_bias(m, q, qd)))       # world: J̇ q̇ is the classical bias
True
>>> bool(np.allclose(hessian(m, q) @ qd, Jd))
True
"""

from __future__ import annotations

import numpy as np

from . import backend as bk
from .errors import InputError, ModelError
from .jacobians import frame_arg, jacobian, resolve_target
from .engines.dispatch import kinematics as dispatch_kinematics
from .kinematics import Kinematics, joint_vector
from .model import Model
from .points import point_kinematics
from .so3 import cross, matvec, transpose

__all__ = ["jacobian_dot", "hessian", "manipulability", "manipulability_jacobian", "condition_number",
           "min_singular_value"]

#: the rows of J that each ``part`` keeps
PARTS = {"all": slice(0, 6), "translational": slice(0, 3), "rotational": slice(3, 6)}
#: the measures :func:`manipulability` knows (Robotics Toolbox's names)
KINDS = ("yoshikawa", "invcondition", "minsingular")


def _target(model: Model, body, point):
    b, r = resolve_target(model, body, point)
    r = bk.asarray(r)
    if r.shape != (3,):
        raise InputError(f"point must be 3 coordinates in the body frame or a frame's name, got shape {r.shape}")
    if r.dtype != object and not np.all(np.isfinite(r)):
        raise InputError("point contains NaN or infinite values")
    return b, r


def joint_parents(model: Model) -> np.ndarray:
    """P_j for each joint column j: the parent of the body that column j moves (int array (nq,), 0 = ground).

    >>> import linkwork as lw
    >>> joint_parents(lw.mechanisms.planar_3r(1.0, 1.0, 1.0)).tolist()
    [0, 1, 2]
    """
    if model.coupled:
        raise ModelError(f"J̇ and ∂J/∂q take one joint per coordinate; bodies "
                         f"{[model.names[i] for i in model.coupled]} have coupled (mimic) joints (load the URDF "
                         "with mimic='independent' and chain with the coupling matrix)")
    P = np.zeros(model.nq, dtype=int)
    for i in range(1, model.n_bodies):
        if model.q_index[i] >= 0:
            P[model.q_index[i]] = model.parent[i]
    return P


def _dot_columns(model: Model, ku: Kinematics, km: Kinematics, b: int, r, world: bool):
    """(D1)/(D2): d/dt of every column along each motion of ``km``.

    ``ku``: the pass at the unit rates, batch (..., nq) (axis -1: column j); ``km``: the pass at the motions,
    batch (..., M).  Returns (..., M, nq, 6): [..., m, j, :] = d/dt J[:, j] along motion m.
    """
    pu, pm = point_kinematics(ku, b, r), point_kinematics(km, b, r)
    u, om = pu.v[..., None, :, :], ku.w_WB_W[..., None, :, b, :]             # columns: (..., 1, nq, 3)
    P = joint_parents(model)
    Om = km.w_WB_W[..., P, :]                                                # (..., M, nq, 3)
    vPQ = km.v_WB_W[..., P, :] + cross(Om, pm.p[..., None, :] - km.p_WB[..., P, :])
    lin = cross(Om, u) + cross(om, pm.v[..., None, :] - vPQ)
    ang = cross(Om, om)
    if not world:                                                            # (D2)
        R_BW = transpose(km.R_WB[..., None, b, :, :])
        wB = km.w_WB_B[..., None, b, :]
        lin = matvec(R_BW, lin) - cross(wB, matvec(R_BW, u))
        ang = matvec(R_BW, ang) - cross(wB, matvec(R_BW, om))
    return np.concatenate([lin, ang], axis=-1)


def kinematics(model: Model, q, qd) -> Kinematics:
    """The recursion's poses and velocities at q (..., 1, nq) for the rates qd (..., k, nq), on the engine
    ``engine="auto"`` picks (a compiled kernel for large numeric batches, the NumPy reference otherwise):
    q broadcast to the rates' shape first, as the compiled engines take equal shapes."""
    if model.is_symbolic or bk.is_symbolic(q, qd):
        return dispatch_kinematics(model, q, qd, engine="numpy")
    shape = np.broadcast_shapes(np.shape(q), np.shape(qd))
    return dispatch_kinematics(model, np.ascontiguousarray(np.broadcast_to(q, shape)),
                               np.ascontiguousarray(np.broadcast_to(qd, shape)))


def _unit_rates(model: Model, q, *more):
    """The identity (nq, nq) in the dtype of the inputs: one unit rate per column."""
    sym = model.is_symbolic or bk.is_symbolic(q, *more)
    return bk.eye(model.nq, object if sym else bk.result_dtype(q, *more))


def jacobian_dot(model: Model, q, qd, body=None, point=None, frame: str = "world") -> np.ndarray:
    """J̇(q, q̇) (..., 6, nq): the time derivative of ``jacobian(model, q, body, point, frame)`` along q̇.

    ``frame="world"``: d/dt J_W, and ``J̇ q̇`` is :func:`~linkwork.jacobians.jacobian_bias` (the classical
    acceleration [a_WQ; α_WB] at q̈ = 0).  ``frame="body"``: d/dt J_B = d/dt (R_BW J_W), and
    ``J̇ q̇ = jacobian_bias(frame="body") − [ω_B × v_Q; 0]`` (v_Q, ω_B in B): Pinocchio's LOCAL (spatial)
    acceleration, not the classical one.  Batched over the leading axes of q and q̇ (broadcast);
    SymPy input gives SymPy results.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> jacobian_dot(m, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0])[:2].round(12) + 0.0    # the arm swings: J_v turns
    array([[-3., -2., -1.],
           [ 0.,  0.,  0.]])
    """
    q = joint_vector(model, q, "q")
    qd = joint_vector(model, qd, "qd")
    try:
        np.broadcast_shapes(q.shape[:-1], qd.shape[:-1])
    except ValueError:
        raise InputError(f"q {q.shape} and qd {qd.shape} batch shapes do not broadcast") from None
    b, r = _target(model, body, point)
    world = frame_arg(frame) == "world"
    ku = kinematics(model, q[..., None, :], _unit_rates(model, q, qd))
    km = kinematics(model, q[..., None, :], qd[..., None, :])
    return np.swapaxes(_dot_columns(model, ku, km, b, r, world)[..., 0, :, :], -1, -2)


def hessian(model: Model, q, body=None, point=None, frame: str = "world") -> np.ndarray:
    """∂J/∂q (..., 6, nq, nq) of ``jacobian(model, q, body, point, frame)``: ``H[..., :, j, k] = ∂J[:, j]/∂q_k``.

    ``J̇ = H @ q̇``.  Robotics Toolbox's ``hessian0`` (n × 6 × n) is the world one as ``H_rtb[k, :, j]``
    (``np.moveaxis(H, -1, 0)``); its ``hessiane`` (the same formula on J_B) is diag(R_BW, R_BW) H_W, not
    ∂J_B/∂q.  Symmetry: the world frame's linear rows are the second derivatives of p_WQ(q), so
    ``H[:3, j, k] = H[:3, k, j]`` for every model (any joint types, any tree); the angular rows are not
    symmetric: ``H[3:, j, k] − H[3:, k, j] = J_ω[:, k] × J_ω[:, j]`` in W (and ``J_ω[:, j] × J_ω[:, k]``
    in B), and in B the linear rows are not symmetric either.

    >>> import numpy as np, linkwork as lw
    >>> H = hessian(lw.mechanisms.ur5(), np.full(6, 0.3))
    >>> H.shape, bool(np.allclose(H[:3], np.swapaxes(H[:3], -1, -2)))
    ((6, 6, 6), True)
    """
    q = joint_vector(model, q, "q")
    b, r = _target(model, body, point)
    world = frame_arg(frame) == "world"
    ku = kinematics(model, q[..., None, :], _unit_rates(model, q))
    cols = _dot_columns(model, ku, ku, b, r, world)                           # (..., k, j, 6)
    return np.swapaxes(np.moveaxis(cols, -1, -3), -1, -2)


def _rows(model: Model, q, body, point, part, what: str):
    if part not in PARTS:
        raise InputError(f"part must be one of {list(PARTS)}, got {part!r}")
    q = joint_vector(model, q, "q")
    if q.dtype.kind != "f" or model.is_symbolic:
        raise InputError(f"{what} needs real numbers for q and the model's constants, got "
                         f"{'a symbolic model' if model.is_symbolic else f'q of dtype {q.dtype}'} (for a formula, "
                         "take lw.jacobian of SymPy symbols and its determinant in SymPy)")
    b, r = _target(model, body, point)
    return q, b, r, jacobian(model, q, b, r)[..., PARTS[part], :]


def _singular_values(model, q, body, point, part, what):
    return np.linalg.svd(_rows(model, q, body, point, part, what)[3], compute_uv=False)   # descending


def manipulability(model: Model, q, body=None, point=None, kind: str = "yoshikawa", part: str = "all"):
    """A measure (...) of how well the point can move, from the ``part`` rows of J.

    ``kind="yoshikawa"``: m = sqrt(det(J Jᵀ)) (0 when J has more rows than columns);
    ``"invcondition"``: σ_min / σ_max; ``"minsingular"``: σ_min, over the min(rows, nq) singular values of
    J.  ``part``: ``"all"`` (6 rows), ``"translational"`` (J_v) or ``"rotational"`` (J_ω).  Every measure
    is the same in W and in B (the rows differ by a rotation), so there is no ``frame``.  Numeric only.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> float(manipulability(m, [0.0, np.pi / 2, 0.0], part="translational").round(12))  # planar: z row is 0
    0.0
    """
    if kind not in KINDS:
        raise InputError(f"kind must be one of {list(KINDS)}, got {kind!r}")
    what = f"manipulability(kind={kind!r})"
    J = _rows(model, q, body, point, part, what)[3]
    s = np.linalg.svd(J, compute_uv=False)
    if kind == "yoshikawa":
        return np.prod(s, axis=-1) if J.shape[-2] <= J.shape[-1] else np.zeros(J.shape[:-2])
    if kind == "minsingular":
        return s[..., -1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(s[..., 0] > 0, s[..., -1] / np.where(s[..., 0] > 0, s[..., 0], 1.0), 0.0)


def condition_number(model: Model, q, body=None, point=None, part: str = "all"):
    """σ_max / σ_min (...) of the ``part`` rows of J (``np.linalg.cond``'s 2-norm convention: over the
    min(rows, nq) singular values; ``inf`` where σ_min = 0).  Numeric only.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> float(condition_number(m, [0.0, 0.0, 0.0], part="translational"))    # outstretched: singular
    inf
    """
    s = _singular_values(model, q, body, point, part, "condition_number")
    with np.errstate(divide="ignore"):
        return np.where(s[..., -1] > 0, s[..., 0] / np.where(s[..., -1] > 0, s[..., -1], 1.0), np.inf)


def min_singular_value(model: Model, q, body=None, point=None, part: str = "all"):
    """σ_min (...) of the ``part`` rows of J (over min(rows, nq) singular values).  Numeric only.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> float(min_singular_value(m, [0.0, np.pi / 2, 0.0], part="rotational"))   # J_ω has rank 1
    0.0
    """
    return _singular_values(model, q, body, point, part, "min_singular_value")[..., -1]


def manipulability_jacobian(model: Model, q, body=None, point=None, part: str = "all") -> np.ndarray:
    """∂m/∂q (..., nq) of Yoshikawa's m = sqrt(det(J Jᵀ)) of the ``part`` rows (Robotics Toolbox's jacobm).

    Jacobi's formula with A = J Jᵀ: ∂m/∂q_k = ½ m tr(A⁻¹ ∂A/∂q_k) = m ⟨∂J/∂q_k, J⁺ᵀ⟩, J⁺ = Jᵀ A⁻¹ (the
    pseudo-inverse), ∂J/∂q_k = ``hessian(...)[..., k]``.  Where m = 0 (a singularity, where m is not
    differentiable, or more rows than joints, where m ≡ 0) the result is 0.  Numeric only.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> manipulability_jacobian(m, [0.0, np.pi / 2, 0.0], part="rotational").tolist()
    [0.0, 0.0, 0.0]
    """
    q, b, r, J = _rows(model, q, body, point, part, "manipulability_jacobian")
    H = hessian(model, q, b, r)[..., PARTS[part], :, :]                      # (..., rows, nq, nq)
    if J.shape[-2] > J.shape[-1]:
        return np.zeros(J.shape[:-2] + (model.nq,))
    m = np.prod(np.linalg.svd(J, compute_uv=False), axis=-1)
    Jp = np.linalg.pinv(J)                                                   # (..., nq, rows)
    return m[..., None] * np.einsum("...abk,...ba->...k", H, Jp)
