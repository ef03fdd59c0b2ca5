"""A tree :class:`~linkwork.model.Model` (a DH arm, a URDF robot) as a :class:`~linkwork.loops.Mechanism`."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ...errors import ModelError
from ...joints import JOINTS
from ...loops import Mechanism
from ...model import Model
from .vocabulary import SINGLE_DOF

__all__ = ["mechanism_from_model"]


def mechanism_from_model(model: Model, name: str = "mechanism") -> Mechanism:
    """A tree :class:`~linkwork.model.Model` (DH arm, URDF robot) as a :class:`Mechanism`.

    One joint per body i ≥ 1, from ``parent[i]`` to body i: an R/P joint is named
    after its coordinate (``model.q_names``) and keeps its ``q_limits`` (unless both
    infinite), a fixed joint is named ``<body>_fixed``.  The parent placement is
    T_PJ; a post placement T_MB becomes the child-side placement T_CJ = T_MB⁻¹
    (R_CJ = R_MBᵀ, p_CJ = −R_MBᵀ p_MB).  Composite joints are already expanded in
    a model, so their intermediate bodies (``name__1`` …) appear.  Named frames
    become points that keep their placement: p_BF as the point's ``xyz`` and R_BF as its
    orientation (:meth:`Mechanism.add_point`; the compiled tree names the same frames).
    Every R/P joint is actuated.

    >>> import linkwork as lw
    >>> m = mechanism_from_model(lw.mechanisms.planar_3r(1.0, 1.0, 1.0), name="3R")
    >>> [j.name for j in m.joints], m.actuated, list(m.points)
    (['theta1', 'theta2', 'theta3', 'tool_fixed'], ('theta1', 'theta2', 'theta3'), [])
    """
    if not isinstance(model, Model):
        raise ModelError(f"mechanism_from_model expects a Model, got {type(model).__name__}")
    if model.coupled:
        raise ModelError(f"mechanism_from_model: bodies {[model.names[i] for i in model.coupled]} have coupled "
                         "(mimic) joints, which a Mechanism (one coordinate per joint) cannot hold")
    m = Mechanism(name)
    used = set(model.q_names)
    for i in range(1, model.n_bodies):
        t = model.joint_type[i]
        kw = dict(xyz=model.p_PJ[i], R=model.R_PJ[i])
        if model.has_post[i]:
            RC = np.swapaxes(model.R_MB[i], -1, -2)
            kw.update(child_R=RC, child_xyz=-(RC @ model.p_MB[i]))
        if JOINTS[t].dof == 0:
            jn = f"{model.names[i]}_fixed"
            while jn in used:
                jn += "_"
            used.add(jn)
        else:
            q = model.q_index[i]
            jn = model.q_names[q]
            kw["axis"] = model.axis[i]
            lo, hi = (float(x) for x in model.q_limits[q])
            if not (math.isinf(lo) and math.isinf(hi) and lo < 0 < hi):
                kw["limits"] = (lo, hi)
        m.add_joint(jn, t, model.names[model.parent[i]], model.names[i], **kw)
        # the model's axes are unit already; keep them bit for bit
        m.joints[-1] = dataclasses.replace(m.joints[-1], axes=(np.array(model.axis[i]),))
    for fname, f in model.frames.items():
        m.add_point(fname, model.names[f.body], f.p_BF, R=f.R_BF)
    m.actuated = [j.name for j in m.joints if j.type in SINGLE_DOF]
    return m
