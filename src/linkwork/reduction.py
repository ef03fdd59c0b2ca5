"""Model reduction: fold fixed joints away, turning fixed bodies into named frames; lock joints.

A body on a ``"fixed"`` joint moves rigidly with its parent, so it need not be a
body of the recursion at all: like Pinocchio, which turns the links of fixed URDF
joints into operational frames, :func:`merge_fixed` removes it and keeps it as a
:class:`~linkwork.model.Frame` of the same name on its nearest surviving
ancestor.  Fewer bodies mean smaller results and fewer steps in every kernel,
while every pose, velocity and acceleration stays available through
:func:`~linkwork.points.frame_kinematics`.

For a removed body i with parent P (X_J = I for a fixed joint)

    T_Pi   = T_PJ[i] · T_MB[i]
    T_A,i  = T_A,P · T_Pi            (T_A,P = I when P = A survives; chains compose)

where A is i's nearest surviving ancestor.  Then

* a surviving child c of i is reattached to A with ``T_AJ[c] = T_A,i · T_PJ[c]``
  (its axis, q column, T_MB and ``has_post`` are unchanged);
* i becomes the frame ``Frame(names[i], A, R_A,i, p_A,i)``;
* a frame F on i moves to A with placement ``T_A,i · T_iF``.

Surviving bodies keep their order (so ``parent[k] < k`` still holds) and the joint
coordinates (``q_names``, ``q_index``, ``q_limits``) are unchanged.  Numeric and
symbolic (SymPy) models are reduced by the same code.

>>> import numpy as np, linkwork as lw
>>> b = lw.ModelBuilder()
>>> _ = b.add_body("upper", joint="R", q_name="shoulder")
>>> _ = b.add_body("fore", parent="upper", joint="R", q_name="elbow", xyz=(1, 0, 0))
>>> _ = b.add_body("tool", parent="fore", joint="fixed", xyz=(0.5, 0, 0), rpy=(0, 0, np.pi / 2))
>>> m = b.build()
>>> r = merge_fixed(m)
>>> r.names, r.frames["tool"].body
(('ground', 'upper', 'fore'), 2)
>>> q, qd, qdd = [0.3, -0.4], [1.0, 2.0], [0.5, -1.0]
>>> body = lw.frame_kinematics(lw.kinematics(m, q, qd, qdd), "tool")     # the original body
>>> frame = lw.frame_kinematics(lw.kinematics(r, q, qd, qdd), "tool")    # the frame it became
>>> all(np.allclose(getattr(body, f), getattr(frame, f))
...     for f in ("R_WF", "p_WF", "w_WF_F", "v_WF_F", "alpha_WF_F", "a_WF_F"))
True
"""

from __future__ import annotations

import numpy as np

from . import backend as bk
from .errors import ModelError
from .joints import joint_transform
from .model import Frame, Model, frozen, stack_rows
from .so3 import matvec

__all__ = ["merge_fixed", "lock_joints"]


def _compose(R1, p1, R2, p2):
    """(R1, p1) · (R2, p2) = (R1 R2, p1 + R1 p2); symbolic if either factor is."""
    if bk.is_symbolic(R1, p1, R2, p2):
        R1, p1, R2, p2 = (bk.asarray(x, symbolic=True) for x in (R1, p1, R2, p2))
    return R1 @ R2, p1 + matvec(R1, p2)


def _keep_set(model: Model, keep) -> set[int]:
    if isinstance(keep, (str, int, np.integer)):
        keep = (keep,)
    out = set()
    for k in keep:
        try:
            out.add(model.body_index(k))
        except ModelError as e:
            raise ModelError(f"merge_fixed: keep={k!r}: {e}") from None
    return out


def merge_fixed(model: Model, keep=()) -> Model:
    """A model with every fixed-joint body folded into its parent as a named frame.

    ``keep``: bodies (names or indices) to leave as bodies even though their joint
    is fixed; an unknown one is a :class:`~linkwork.errors.ModelError`.  For a
    removed body i with nearest surviving ancestor A, ``T_A,i = T_A,P · T_PJ[i] ·
    T_MB[i]`` (composed along chains of fixed bodies); its children get the joint
    placement ``T_A,i · T_PJ[c]``, it becomes the frame ``names[i]`` on A at
    ``T_A,i``, and its frames F move to A at ``T_A,i · T_iF``.  Returns ``model``
    itself when nothing is fixed.
    """
    if not isinstance(model, Model):
        raise ModelError(f"merge_fixed: model must be a linkwork Model, got {type(model).__name__}")
    kept = _keep_set(model, keep)
    n = model.n_bodies
    removed = [i for i in range(1, n) if model.joint_type[i] == "fixed" and i not in kept]
    if not removed:
        return model
    removed_set = set(removed)
    clash = sorted(model.names[i] for i in removed if model.names[i] in model.frames)
    if clash:
        raise ModelError(f"merge_fixed: removed bodies {clash} would become frames, but frames of those names exist")

    # anchor[i] = (A, R_A,i, p_A,i): the surviving body i is rigidly attached to, and
    # the placement of i's frame in A (None = identity, for surviving bodies).
    anchor: list[tuple] = []
    new_index: dict[int, int] = {}
    survivors: list[int] = []
    R_PJ, p_PJ = [], []
    for i in range(n):
        P = model.parent[i]
        if i in removed_set:
            R_Pi, p_Pi = model.R_PJ[i], model.p_PJ[i]
            if model.has_post[i]:
                R_Pi, p_Pi = _compose(R_Pi, p_Pi, model.R_MB[i], model.p_MB[i])
            A, R_AP, p_AP = anchor[P]
            if R_AP is not None:
                R_Pi, p_Pi = _compose(R_AP, p_AP, R_Pi, p_Pi)
            anchor.append((A, R_Pi, p_Pi))
            continue
        anchor.append((i, None, None))
        new_index[i] = len(survivors)
        survivors.append(i)
        R, p = model.R_PJ[i], model.p_PJ[i]
        if P >= 0:
            _, R_AP, p_AP = anchor[P]
            if R_AP is not None:                       # parent removed: T_AJ = T_A,P · T_PJ
                R, p = _compose(R_AP, p_AP, R, p)
        R_PJ.append(R)
        p_PJ.append(p)

    def on_anchor(name, body, R_BF, p_BF):
        A, R_AB, p_AB = anchor[body]
        if R_AB is not None:
            R_BF, p_BF = _compose(R_AB, p_AB, R_BF, p_BF)
        R_BF, p_BF = (frozen(bk.asarray(x)) for x in (R_BF, p_BF))
        return Frame(name, new_index[A], R_BF, p_BF)

    frames = {name: on_anchor(name, f.body, f.R_BF, f.p_BF) for name, f in model.frames.items()}
    for i in removed:
        A, R_Ai, p_Ai = anchor[i]
        frames[model.names[i]] = Frame(model.names[i], new_index[A], frozen(bk.asarray(R_Ai)),
                                       frozen(bk.asarray(p_Ai)))

    s = survivors
    return Model(
        names=tuple(model.names[i] for i in s),
        parent=tuple(-1 if i == 0 else new_index[anchor[model.parent[i]][0]] for i in s),
        joint_type=tuple(model.joint_type[i] for i in s),
        q_index=tuple(model.q_index[i] for i in s),
        axis=frozen(model.axis[s]),
        R_PJ=stack_rows(R_PJ),
        p_PJ=stack_rows(p_PJ),
        R_MB=frozen(model.R_MB[s]),
        p_MB=frozen(model.p_MB[s]),
        has_post=tuple(model.has_post[i] for i in s),
        q_names=tuple(model.q_names),
        q_limits=frozen(model.q_limits),
        frames=frames,
        pitch=model.pitch[s],
        q_scale=model.q_scale[s],
        q_offset=model.q_offset[s],
    )


def _lock_values(model: Model, values) -> dict:
    """{coordinate column: value} of a mapping coordinate name -> real number; ModelError naming what is wrong."""
    if not hasattr(values, "items"):
        raise ModelError(f"lock_joints: values must map coordinate names to numbers, got {type(values).__name__}")
    out = {}
    for name, v in values.items():
        k = model.q_position(name)
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v):
            raise ModelError(f"lock_joints: {name!r} needs a finite number (rad or length), got {v!r}")
        out[k] = float(v)
    return out


def lock_joints(model: Model, values) -> Model:
    """The model with the joints of the coordinates in ``values`` fixed at those values (rad or length).

    Pinocchio's ``buildReducedModel``: the joint of a locked coordinate k on body i becomes ``"fixed"``
    with its placement composed with its motion at that value, (R_PJ, p_PJ)[i] ← (R_PM, p_PM)(q_k)
    (equations (J1)–(J3), :func:`linkwork.joints.joint_transform`); the other coordinates keep their order
    and names, so for every q of the reduced model its poses, velocities and accelerations are those of
    the full model at q with the locked values inserted and their rates zero; locking a coupled joint's
    coordinate fixes every joint it drives at its own value qs·v + qo.  The bodies stay (as
    fixed bodies); :func:`merge_fixed` folds them away.  A name that is not a coordinate is a ModelError.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> r = lock_joints(m, {"theta2": np.pi / 2})
    >>> r.q_names, r.joint_type[2]
    (('theta1', 'theta3'), 'fixed')
    >>> np.allclose(lw.kinematics(r, [0.3, 0.1]).p_WB, lw.kinematics(m, [0.3, np.pi / 2, 0.1]).p_WB)
    True
    """
    if not isinstance(model, Model):
        raise ModelError(f"lock_joints: model must be a linkwork Model, got {type(model).__name__}")
    locked = _lock_values(model, values)
    if not locked:
        return model
    R_PJ, p_PJ = list(model.R_PJ), list(model.p_PJ)
    joint_type, q_index, pitch = list(model.joint_type), list(model.q_index), np.array(model.pitch)
    scale, offset = np.array(model.q_scale), np.array(model.q_offset)
    for i in range(1, model.n_bodies):
        k = model.q_index[i]
        if model.joint_type[i] == "fixed" or k not in locked:
            continue
        v = scale[i] * locked[k] + offset[i]          # every joint coupled to q_k is fixed at its value
        scale[i], offset[i] = 1.0, 0.0
        R_PJ[i], p_PJ[i] = joint_transform(model.joint_type[i], model.R_PJ[i], model.p_PJ[i], model.axis_P[i],
                                           model.rod_A[i], model.rod_B[i], model.rod_K[i],
                                           c=np.cos(v), s=np.sin(v), d=v * model.pitch[i] if model.joint_type[i] == "H"
                                           else v)
        joint_type[i], q_index[i], pitch[i] = "fixed", -1, 0.0
    kept = [k for k in range(len(model.q_names)) if k not in locked]
    renumber = {k: j for j, k in enumerate(kept)}
    return Model(
        names=model.names, parent=model.parent, joint_type=tuple(joint_type),
        q_index=tuple(-1 if k < 0 else renumber[k] for k in q_index),
        axis=model.axis, R_PJ=stack_rows(R_PJ), p_PJ=stack_rows(p_PJ), R_MB=model.R_MB, p_MB=model.p_MB,
        has_post=model.has_post, q_names=tuple(model.q_names[k] for k in kept),
        q_limits=frozen(np.asarray(model.q_limits)[kept].reshape(-1, 2)), frames=dict(model.frames), pitch=pitch,
        q_scale=scale, q_offset=offset,
    )
