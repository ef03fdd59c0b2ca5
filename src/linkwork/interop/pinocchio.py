"""An equivalent Pinocchio model of a linkwork :class:`~linkwork.model.Model`.

Pinocchio composes a child joint's frame as ``oMi = oMλ · jointPlacement · M_J(q)``,
which is linkwork's ``T_PJ · X_J(q)`` with P the parent *joint* frame.  Linkwork
has two things Pinocchio joints lack — fixed joints and the post placement
``T_MB`` of standard DH rows — so they are folded in as constant placements:

    C(i)    = the Pinocchio joint that carries body i (its own joint, or its
              parent's carrier when i hangs on a fixed joint; 0 = universe)
    T_CB(i) = placement of body i's frame in the frame of joint C(i)

    moving i:  jointPlacement(i) = T_CB(P) · T_PJ(i),           T_CB(i) = T_MB(i)
    fixed i:   C(i) = C(P),          T_CB(i) = T_CB(P) · T_PJ(i) · T_MB(i)

and every linkwork body i gets an operational frame (``OP_FRAME``, named like
the body) on joint C(i) at T_CB(i), so that frame ``frame_ids[i]`` *coincides*
with body i: ``data.oMf[frame_ids[i]]`` is (R_WB, p_WB), ``getFrameVelocity(…,
LOCAL)`` is (v_WB_B, w_WB_B) and ``getFrameClassicalAcceleration(…, LOCAL)`` is
(a_WB_B, alpha_WB_B).  ``frame_ids[0]`` is the universe frame, 0.  Named frames
of ``model.frames`` become operational frames of the same name
(``pin_model.getFrameId(name)``).

Joint coordinates.  Pinocchio joints are added body by body (parents first),
so Pinocchio's q column j belongs to the j-th moving body in body order, whose
linkwork column is ``model.q_index[body]``.  :func:`pinocchio_q_order` returns
that order ``perm``:

    q_pin = q_lw[..., perm]        J_pin = J_lw[..., perm]

For models made with :class:`~linkwork.model.ModelBuilder` or
:func:`~linkwork.from_dh` the order is the identity; coupled (mimic) joints have no column there.

Axes along x, y or z of the joint frame use Pinocchio's RX/RY/RZ (PX/PY/PZ)
joints when the axis is exactly +x, +y or +z, otherwise the ``…Unaligned`` joints.
Each body gets a small positive inertia (a 1 kg sphere of radius 0.1 m at its
origin) so that Pinocchio's dynamics algorithms also run; linkwork has no
inertias.  Pinocchio is imported only when :func:`to_pinocchio` is called.

>>> import numpy as np, linkwork as lw, pinocchio as pin
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> pm, fids = to_pinocchio(m)
>>> pm.nq, len(fids)
(3, 5)
>>> data = pm.createData()
>>> pin.framesForwardKinematics(pm, data, np.array([0.0, np.pi / 2, 0.0]))
>>> np.round(data.oMf[fids[-1]].translation, 12) + 0.0     # the tool, as in lw.kinematics
array([1., 2., 0.])
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from ..model import Model

__all__ = ["to_pinocchio", "pinocchio_q_order"]

_UNIT = {(1.0, 0.0, 0.0): "X", (0.0, 1.0, 0.0): "Y", (0.0, 0.0, 1.0): "Z"}


def pinocchio_q_order(model: Model) -> np.ndarray:
    """Linkwork q columns in Pinocchio's order: ``q_pin = q_lw[..., perm]`` (int array (nq,)).

    >>> import linkwork as lw
    >>> pinocchio_q_order(lw.mechanisms.planar_3r(1.0, 1.0, 1.0)).tolist()
    [0, 1, 2]
    """
    coupled = set(model.coupled)                  # mimic joints have no coordinate of their own there either
    return np.array([model.q_index[i] for i in range(1, model.n_bodies)
                     if model.joint_type[i] != "fixed" and i not in coupled], dtype=int)


def _import_pinocchio():
    try:
        import pinocchio
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "linkwork.interop.to_pinocchio needs Pinocchio, which is not installed; "
            "install it with `pip install pin` (it is part of linkwork's `test` extra)"
        ) from e
    return pinocchio


def _joint_model(pin, jt: str, axis: np.ndarray, pitch: float = 0.0):
    key = tuple(float(x) for x in axis)
    letter = _UNIT.get(key)
    if jt == "H":                    # Pinocchio ≥ 3: rotation q about the axis, translation pitch · q along it
        if not hasattr(pin, "JointModelHelicalUnaligned"):    # pragma: no cover - depends on the version
            raise ModelError(f"to_pinocchio: this Pinocchio ({pin.__version__}) has no helical joint "
                             "(JointModelHelicalUnaligned, Pinocchio ≥ 3)")
        return pin.JointModelHelicalUnaligned(axis, float(pitch))
    if jt == "R":
        return getattr(pin, f"JointModelR{letter}")() if letter else pin.JointModelRevoluteUnaligned(axis)
    return getattr(pin, f"JointModelP{letter}")() if letter else pin.JointModelPrismaticUnaligned(axis)


def to_pinocchio(model: Model):
    """Build an equivalent ``pinocchio.Model``; returns ``(pin_model, frame_ids)``.

    ``frame_ids[i]`` (a list, one per linkwork body, ``frame_ids[0] == 0``) is the
    Pinocchio operational frame that coincides with linkwork body i.  Pinocchio's
    joint coordinates are linkwork's in the order :func:`pinocchio_q_order`.
    Joint limits are copied to ``lowerPositionLimit``/``upperPositionLimit``; a helical joint
    becomes ``JointModelHelicalUnaligned(axis, pitch)``; a coupled joint (``model.coupled``) becomes a
    ``JointModelMimic`` of its coordinate's first joint (``pinocchio.transformJointIntoMimic``, Pinocchio ≥ 3.4).
    Raises :class:`~linkwork.ModelError` for a symbolic model and ``ImportError``
    when Pinocchio is missing.
    """
    if not isinstance(model, Model):
        raise ModelError(f"to_pinocchio needs a linkwork Model, got {type(model).__name__}")
    if model.is_symbolic:
        raise ModelError("to_pinocchio needs a numeric model; this one has SymPy constants "
                         "(substitute numbers first, e.g. planar_3r(1.0, 1.0, 1.0))")
    pin = _import_pinocchio()

    mimics = _mimic_references(pin, model)
    nb = model.n_bodies
    pm = pin.Model()
    pm.name = "linkwork"
    inf = np.array([np.inf])
    carrier = [0] * nb
    T_CB = [pin.SE3.Identity()] * nb
    frame_ids = [0]
    for i in range(1, nb):
        P = model.parent[i]
        jt = model.joint_type[i]
        T_PJ = pin.SE3(np.asarray(model.R_PJ[i], float), np.asarray(model.p_PJ[i], float))
        T_MB = pin.SE3(np.asarray(model.R_MB[i], float), np.asarray(model.p_MB[i], float))
        placement = T_CB[P] * T_PJ
        if jt == "fixed":
            carrier[i] = carrier[P]
            T_CB[i] = placement * T_MB
        else:
            lo, hi = (float(x) for x in model.q_limits[model.q_index[i]])
            if i in mimics:
                lo, hi = -np.inf, np.inf
            jm = _joint_model(pin, jt, np.asarray(model.axis[i], float), float(model.pitch[i]))
            carrier[i] = pm.addJoint(carrier[P], jm, placement, model.names[i], inf, inf,
                                     np.array([lo]), np.array([hi]))
            T_CB[i] = T_MB
        pm.appendBodyToJoint(carrier[i], pin.Inertia.FromSphere(1.0, 0.1), T_CB[i])
        frame = pin.Frame(model.names[i], carrier[i], frame_ids[P], T_CB[i], pin.FrameType.OP_FRAME)
        frame_ids.append(pm.addFrame(frame, False))
    for name, f in model.frames.items():
        T_BF = pin.SE3(np.asarray(f.R_BF, float), np.asarray(f.p_BF, float))
        pm.addFrame(pin.Frame(name, carrier[f.body], frame_ids[f.body], T_CB[f.body] * T_BF,
                              pin.FrameType.OP_FRAME), False)
    for i, ref in mimics.items():
        pm = pin.transformJointIntoMimic(pm, carrier[ref], carrier[i], float(model.q_scale[i]),
                                         float(model.q_offset[i]))
    return pm, frame_ids


def _mimic_references(pin, model: Model) -> dict:
    """coupled body -> the body whose joint it mimics (its coordinate's first joint, which must be plain)."""
    if not model.coupled:
        return {}
    if not hasattr(pin, "transformJointIntoMimic"):            # pragma: no cover - depends on the version
        raise ModelError(f"to_pinocchio: this Pinocchio ({pin.__version__}) has no mimic joints "
                         "(JointModelMimic, Pinocchio ≥ 3.4); bodies "
                         f"{[model.names[i] for i in model.coupled]} have coupled joints")
    helical = [model.names[i] for i in model.coupled if model.joint_type[i] == "H"]
    if helical:                     # JointModelMimic of a helical joint crashes Pinocchio 4.1's forwardKinematics
        raise ModelError(f"to_pinocchio: bodies {helical} have coupled helical joints, which Pinocchio's mimic "
                         "joint does not take (lock them, or load the URDF with mimic='independent')")
    first = {}
    for i in range(1, model.n_bodies):
        if model.joint_type[i] != "fixed":
            first.setdefault(model.q_index[i], i)
    bad = [model.names[i] for i in first.values() if i in model.coupled]
    if bad:
        raise ModelError(f"to_pinocchio: the first joints of bodies {bad} are coupled (q_scale ≠ 1 or "
                         "q_offset ≠ 0); a Pinocchio mimic joint needs a plain joint to mimic")
    return {i: first[model.q_index[i]] for i in model.coupled}
