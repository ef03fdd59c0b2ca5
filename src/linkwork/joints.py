"""The joint room: every joint type linkwork knows, and the lecture's two functions of one joint.

One table (:data:`JOINTS`) says, for each joint type, everything the rest of the
library needs to know about it — its canonical name and accepted spellings, its
degrees of freedom, how a composite joint expands into single-DOF joints, its
URDF names, the constraint rows it leaves when a loop is cut through it, the
kind of each coordinate (angle or length) and its preference when a spanning
tree is chosen.  Every other module (the model builder, the closed-loop code,
the file readers, the engines, the command line) reads it from here.

The two functions of one single-DOF joint (spatial_v2's ``jcalc``), with
(c, s) = (cos q, sin q) for a revolute joint, d = q for a prismatic one and both, with
d = h q, for a helical (screw) joint of pitch h (length per radian):

**Motion** (:func:`joint_transform`), the joint placement T_PJ composed with the
motion X_J about/along the unit axis z (in J).  With the model constants
u = R_PJ z, A = R_PJ z zᵀ, B = R_PJ − A and K = R_PJ [z]× (Rodrigues' formula
distributed over R_PJ, :func:`rodrigues_constants`)::

    R joint:   R_PM = A + c B + s K            p_PM_P = p_PJ                 (J1)
    P joint:   R_PM = R_PJ                     p_PM_P = p_PJ + u d           (J2)
    fixed:     R_PM = R_PJ                     p_PM_P = p_PJ                 (J3)
    H joint:   R_PM = A + c B + s K            p_PM_P = p_PJ + u d,  d = h q (J1 + J2)

so every closure row built from them is a polynomial in (c, s, d) — for an H joint (c, s) and
d = h q are not independent and not polynomially related, so the polynomial loop forms refuse it.

**Rates** (:func:`joint_rates`), what the joint adds to the rigidly transported
parent motion (w_M = R_MP w_WP_P, the parent's angular velocity in M)::

    R joint:   Δw = q̇ z     Δalpha = w_M × q̇ z + q̈ z     Δv = 0          Δa = 0            (J4)
    P joint:   Δw = 0       Δalpha = 0                   Δv = ḋ z        Δa = 2 w_M × ḋ z + d̈ z   (J5)
    H joint:   Δw = q̇ z     Δalpha = w_M × q̇ z + q̈ z     Δv = h q̇ z      Δa = 2 w_M × h q̇ z + h q̈ z
                                                                                   (J4 + J5, ḋ = h q̇)

(the P joint's Δa is the Coriolis term 2 ω × ḋ ẑ and the relative acceleration of the
lecture's prismatic propagation).  The helical joint is an R and a P joint on one axis
with ḋ = h q̇: the two commute (rot(z, q) z = z), and the slide's Coriolis term takes the
angular velocity of the frame the slide is fixed in — the parent's, w_M (the child's,
w_M + q̇ z, gives the same: z × z = 0).  Adding a joint type is one :data:`JOINTS`
entry plus one case in each of these two functions.

>>> joint_type("revolute").name, joint_type("spherical").dof, JOINTS["universal"].cut_rows
('R', 3, 4)
>>> [p.type for p in joint_type("cylindrical").parts]
['R', 'P']
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .errors import ModelError, did_you_mean
from .so3 import cross, matvec, skew

__all__ = ["JointType", "Part", "JOINTS", "CUT_ROW_GROUPS", "PRIMITIVE", "COMPOSITE", "URDF_JOINT_TYPES", "CODES", "ANGULAR",
           "joint_type", "rodrigues_constants", "joint_transform", "joint_rates"]


@dataclass(frozen=True)
class Part:
    """One single-DOF joint of an expansion: its primitive type and default axis (in J)."""

    type: str
    axis: tuple


@dataclass(frozen=True)
class JointType:
    """One row of the joint table.

    ``name`` canonical name; ``aliases`` other accepted spellings (matched
    case-insensitively); ``dof`` degrees of freedom; ``parts`` the single-DOF
    joints it expands into (a primitive joint is its own single part, a fixed
    joint has none); ``urdf`` URDF ``type=`` names; ``cut_rows`` constraint rows
    left when a loop is cut through it (6 − dof; 0 for H, never cut), made of the row groups ``cut``
    (:data:`CUT_ROW_GROUPS`); ``kinds`` "angle" or "length" per coordinate;
    ``tree_priority`` lower = taken into a spanning tree first (no ``cut`` groups: never a cut
    joint — a helical joint's closure is not polynomial, so loops refuse it); ``code`` the integer
    the compiled kernels switch on (primitive
    joints only, −1 for composites).
    """

    name: str
    aliases: tuple
    dof: int
    parts: tuple
    urdf: tuple
    kinds: tuple
    tree_priority: int
    cut: tuple
    code: int = -1

    @property
    def cut_rows(self) -> int:
        """Rows of the closure constraint when a loop is cut through this joint (6 − dof)."""
        return sum(CUT_ROW_GROUPS[g] for g in self.cut)

    @property
    def is_composite(self) -> bool:
        return self.code < 0

    def coordinate_names(self, name: str) -> tuple:
        """Names of the coordinates of a joint called ``name``: itself, or ``name_1 … name_dof``."""
        if self.is_composite:
            return tuple(f"{name}_{k + 1}" for k in range(self.dof))
        return (name,) * self.dof


_X, _Y, _Z = (1, 0, 0), (0, 1, 0), (0, 0, 1)

#: the groups of closure rows a cut joint keeps (built by linkwork.loops.closure.cut_rows), and their
#: sizes; d = p_WJC − p_WJP (the joint origin seen from both sides), k the joint's (first) axis:
#: coincidence  e_i · d = 0, i = x, y, z          axis  n · k_C = 0 for the two n ⊥ k (k stays aligned)
#: across       n · d = 0 for the two n ⊥ k        orientation  x_P·y_C = y_P·z_C = z_P·x_C = 0
#: cross_axes   a1_P · a2_C = a1 · a2 (a universal joint's two axes keep their angle)
CUT_ROW_GROUPS = MappingProxyType({"coincidence": 3, "axis": 2, "across": 2, "orientation": 3, "cross_axes": 1})

JOINTS = MappingProxyType({j.name: j for j in (
    JointType("fixed", ("fixed",), 0, (), ("fixed",), (), 1, ("orientation", "coincidence"), code=0),
    JointType("R", ("r", "revolute", "continuous"), 1, (Part("R", _Z),), ("revolute", "continuous"),
              ("angle",), 1, ("coincidence", "axis"), code=1),
    JointType("P", ("p", "prismatic"), 1, (Part("P", _Z),), ("prismatic",), ("length",), 1,
              ("orientation", "across"), code=2),
    JointType("H", ("h", "helical", "screw"), 1, (Part("H", _Z),), (), ("angle",), 1, (), code=3),
    JointType("cylindrical", (), 2, (Part("R", _Z), Part("P", _Z)), (), ("angle", "length"), 2, ("axis", "across")),
    JointType("universal", (), 2, (Part("R", _X), Part("R", _Y)), (), ("angle", "angle"), 2,
              ("coincidence", "cross_axes")),
    JointType("spherical", (), 3, (Part("R", _X), Part("R", _Y), Part("R", _Z)), (), ("angle",) * 3, 3,
              ("coincidence",)),
)})

#: the joint types of a Model's bodies (what the recursion and the kernels step through)
PRIMITIVE = tuple(n for n, j in JOINTS.items() if not j.is_composite)
#: joint types expanded into primitive ones by the builders
COMPOSITE = tuple(n for n, j in JOINTS.items() if j.is_composite)
#: primitive joint type -> kernel switch code
CODES = MappingProxyType({n: JOINTS[n].code for n in PRIMITIVE})
#: primitive joint types whose coordinate is an angle (rad; ``--deg`` converts it): R and H
ANGULAR = tuple(n for n in PRIMITIVE if JOINTS[n].kinds == ("angle",))
#: URDF ``type=`` -> primitive joint type
URDF_JOINT_TYPES = MappingProxyType({u: j.name for j in JOINTS.values() for u in j.urdf})

_LOOKUP = {s.lower(): j for j in JOINTS.values() for s in (j.name, *j.aliases)}


def joint_type(name, where: str = "joint", allowed=None) -> JointType:
    """The table row of a joint type given by its name or an alias (case-insensitive).

    ``allowed``: restrict to these canonical names (e.g. :data:`PRIMITIVE`).
    Raises :class:`~linkwork.errors.ModelError` naming ``where`` otherwise.

    >>> joint_type("Prismatic").name
    'P'
    """
    j = _LOOKUP.get(name.lower()) if isinstance(name, str) else None
    names = tuple(JOINTS) if allowed is None else tuple(allowed)
    if j is None or j.name not in names:
        spell = ", ".join(names)
        raise ModelError(f"{where}: unknown joint type {name!r}{did_you_mean(name, [*names, *_LOOKUP])}; use one of {spell} "
                         "(or revolute, continuous, prismatic)")
    return j


def rodrigues_constants(R_PJ, z):
    """(u, A, B, K) = (R_PJ z, R_PJ z zᵀ, R_PJ − A, R_PJ [z]×) — Rodrigues' formula distributed over R_PJ.

    R_PJ · rot(z, q) = A + cos q · B + sin q · K, exactly (rot(z, q) = c I + s [z]× + (1 − c) z zᵀ).
    Shapes (..., 3, 3), (..., 3) -> (..., 3), (..., 3, 3) ×3; numbers or SymPy.

    >>> u, A, B, K = rodrigues_constants(np.eye(3), np.array([0.0, 0.0, 1.0]))
    >>> (A + B).tolist() == np.eye(3).tolist(), float(K[1, 0])
    (True, 1.0)
    """
    R_PJ, z = np.asarray(R_PJ), np.asarray(z)
    u = matvec(R_PJ, z)
    A = u[..., :, None] * z[..., None, :]
    return u, A, R_PJ - A, R_PJ @ skew(z)


def joint_transform(jtype: str, R_PJ, p_PJ, u, A, B, K, c=None, s=None, d=None):
    """(R_PM, p_PM_P): the joint placement composed with the joint motion, equations (J1)–(J3).

    ``c``, ``s`` (...,): cos and sin of a revolute (or helical) angle; ``d`` (...,): a prismatic
    displacement (a helical joint's h q); the constants are one body's rows of the model.

    >>> u, A, B, K = rodrigues_constants(np.eye(3), np.array([0.0, 0.0, 1.0]))
    >>> R, p = joint_transform("R", np.eye(3), np.zeros(3), u, A, B, K, c=0.0, s=1.0)
    >>> R.round(12).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    if jtype == "R":
        c, s = np.asarray(c)[..., None, None], np.asarray(s)[..., None, None]
        return A + c * B + s * K, p_PJ
    if jtype == "P":
        return R_PJ, p_PJ + u * np.asarray(d)[..., None]
    if jtype == "H":
        c, s = np.asarray(c)[..., None, None], np.asarray(s)[..., None, None]
        return A + c * B + s * K, p_PJ + u * np.asarray(d)[..., None]
    if jtype == "fixed":
        return R_PJ, p_PJ
    raise ModelError(f"joint_transform: {jtype!r} is not a primitive joint type {PRIMITIVE}")


def joint_rates(jtype: str, z, w_M, qd=None, qdd=None, h=0.0):
    """(Δw, Δv, Δalpha, Δa): the joint's terms added to the transported parent motion, (J4)–(J5).

    ``w_M`` (..., 3) is the transported parent angular velocity R_MP w_WP_P;
    ``qd``/``qdd`` (...,) the joint's rate and acceleration (None: not computed); ``h`` the pitch
    of a helical joint (unused by the others).
    A zero term is returned as ``None`` (nothing to add).

    >>> dw, dv, dal, da = joint_rates("P", np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), 2.0, 0.0)
    >>> dw, dv.tolist(), da.tolist()          # 2 ω × ḋ z: Coriolis
    (None, [0.0, 0.0, 2.0], [0.0, -4.0, 0.0])
    """
    if jtype == "fixed" or qd is None:
        return None, None, None, None
    zqd = z * np.asarray(qd)[..., None]
    if jtype == "R":
        dal = None if qdd is None else cross(w_M, zqd) + z * np.asarray(qdd)[..., None]
        return zqd, None, dal, None
    if jtype == "P":
        da = None if qdd is None else 2 * cross(w_M, zqd) + z * np.asarray(qdd)[..., None]
        return None, zqd, None, da
    if jtype == "H":
        hzqd = zqd * h
        dal = None if qdd is None else cross(w_M, zqd) + z * np.asarray(qdd)[..., None]
        da = None if qdd is None else 2 * cross(w_M, hzqd) + z * (np.asarray(qdd)[..., None] * h)
        return zqd, hzqd, dal, da
    raise ModelError(f"joint_rates: {jtype!r} is not a primitive joint type {PRIMITIVE}")
