"""The mechanism's own length scale: a mechanism scaled by k, and every solve in units of the scale.

A mechanism whose lengths are all multiplied by k has the same configurations with its
slides and distances multiplied by k and its angles unchanged; its rows of Φ scale as
their units do (a coincidence row e·(p_C − p_P) with k, a distance row d·d − ℓ² with k²,
a direction row n·k not at all).  :func:`scaled_mechanism` builds that copy, and
:func:`unit_model` the copy at k = 1 / ``scale`` (``scale`` = the mechanism's largest
placement, distance or home length, :attr:`LoopModel.scale`): the solver iterates on the
unit model in the coordinates of :func:`to_unit`, so every tolerance — on |Φ|∞, on the
singular values of Φ_p — is relative to the mechanism's own length scale, and a mechanism
in millimetres takes the same iterations as the same one in metres:

    q_unit = q / s on the length coordinates (slides, driven distances),  q_unit = q on angles

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import slider_crank
>>> big = scaled_mechanism(slider_crank(1.0, 3.0), 1000.0)
>>> lm = big.compile()
>>> float(lm.scale), float(unit_model(lm).scale)
(3000.0, 1.0)
>>> float(to_unit(lm, np.array([0.5, 0.0, 4000.0]))[-1].round(12))          # the slide in units of s
1.333333333333
"""

from __future__ import annotations

import weakref
from types import MappingProxyType

import numpy as np

from .. import backend as bk
from ..errors import InputError
from ..joints import JOINTS
from .loopmodel import LoopModel
from .mechanism import Mechanism, MechanismJoint, MechanismSpec, value_key

__all__ = ["scaled_mechanism", "unit_model", "length_columns", "to_unit", "from_unit"]

_UNIT: "weakref.WeakKeyDictionary[LoopModel, LoopModel]" = weakref.WeakKeyDictionary()


def _scaled_joint(j: MechanismJoint, k: float) -> MechanismJoint:
    limits = j.limits
    if limits is not None and j.type == "P":
        limits = tuple(None if x is None else k * float(x) for x in limits)
    return MechanismJoint.make(j.name, j.type, j.parent, j.child, j.R_PJ, np.asarray(j.p_PJ, dtype=float) * k,
                               j.R_CJ, np.asarray(j.p_CJ, dtype=float) * k, j.axes, limits)


def _scaled_home(spec, k: float) -> dict:
    kinds = {j.name: JOINTS[j.type].kinds for j in spec.joints}
    home = {}
    for name, v in spec.home.items():
        if name in spec.driven_distances:
            home[name] = k * float(v)
        elif name in kinds and kinds[name]:
            f = np.array([k if kd == "length" else 1.0 for kd in kinds[name]])
            home[name] = float(v) * f[0] if np.ndim(v) == 0 else np.asarray(v, dtype=float) * f
        else:
            home[name] = v
    return home


def scaled_mechanism(mechanism, k: float) -> MechanismSpec:
    """The mechanism with every length multiplied by ``k`` (> 0): joint placements p_PJ, p_CJ, named
    points, distances, prismatic limits and the home values of slides and driven distances.

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> spec = scaled_mechanism(four_bar(4.0, 1.0, 3.0, 3.5), 1e-3)
    >>> [round(float(x), 12) for x in spec.joints[1].p_PJ], float(spec.compile().scale)   # the crank's 1 → 1e-3
    ([0.001, 0.0, 0.0], 0.004)
    """
    spec = mechanism.freeze() if isinstance(mechanism, Mechanism) else mechanism
    if not isinstance(spec, MechanismSpec):
        raise InputError(f"expected a Mechanism, got {type(mechanism).__name__}")
    k = float(k)
    if not (np.isfinite(k) and k > 0):
        raise InputError(f"scale factor must be positive and finite, got {k}")
    numeric = all(not bk.is_symbolic(v) for j in spec.joints for v in (j.p_PJ, j.p_CJ))
    if not numeric:
        raise InputError("scaled_mechanism needs a numeric mechanism")
    fields = dict(
        name=spec.name, bodies=spec.bodies, joints=tuple(_scaled_joint(j, k) for j in spec.joints),
        points=MappingProxyType({n: (b, np.asarray(x, dtype=float) * k) for n, (b, x) in spec.points.items()}),
        point_R=spec.point_R,
        distances=tuple((a, b, k * float(d), label) for a, b, d, label in spec.distances),
        driven_distances=spec.driven_distances, point_frames=spec.point_frames,
        home=MappingProxyType(_scaled_home(spec, k)), virtual_joints=spec.virtual_joints, output=spec.output,
        output_coords=spec.output_coords, actuated=spec.actuated, cut=spec.cut)
    key = tuple(j.key for j in fields["joints"]) + tuple((n, value_key(v)) for n, v in fields.items() if n != "joints")
    return MechanismSpec(**fields, key=key)


def length_columns(lm: LoopModel) -> np.ndarray:
    """Boolean mask (nq,) of the coordinates that are lengths (slides, driven distances)."""
    return np.array([k == "P" for k in lm.coordinate_kinds()], dtype=bool)


def unit_model(lm: LoopModel) -> LoopModel:
    """The loop model of the mechanism scaled by 1 / ``lm.scale`` (scale 1; ``lm`` itself when it is
    already 1, or symbolic), memoised per model."""
    if lm.scale == 1.0 or lm.tree.is_symbolic:
        return lm
    u = _UNIT.get(lm)
    if u is None:
        try:
            u = scaled_mechanism(lm.mechanism, 1.0 / lm.scale).compile(lm.actuated_names)
        except InputError:
            u = lm
        if u.q_names != lm.q_names or u.actuated != lm.actuated:     # (the same tree, by construction)
            u = lm
        _UNIT[lm] = u
    return u


def to_unit(lm: LoopModel, q) -> np.ndarray:
    """q (..., nq) in the unit model's coordinates: lengths over ``lm.scale``, angles unchanged."""
    q = np.array(q, dtype=float, copy=True)
    if unit_model(lm) is not lm:
        q[..., length_columns(lm)] /= lm.scale
    return q


def from_unit(lm: LoopModel, q) -> np.ndarray:
    """The inverse of :func:`to_unit`."""
    q = np.array(q, dtype=float, copy=True)
    if unit_model(lm) is not lm:
        q[..., length_columns(lm)] *= lm.scale
    return q
