"""The words of a mechanism file: its tables and keys, and the joint types it names.

Joint types and their aliases are the rows of :data:`linkwork.joints.JOINTS`;
what the file format adds is which of them take a list ``axes`` (one direction
per part) instead of one ``axis``, and which can carry ``limits`` or be actuated
(those with a single coordinate; not the helical H, which a mechanism refuses).

>>> JOINT_TYPES
('fixed', 'R', 'P', 'H', 'cylindrical', 'universal', 'spherical')
>>> MULTI_AXIS, SINGLE_DOF
(('spherical', 'universal'), ('R', 'P'))
>>> [a.tolist() for a in default_axes("universal")], default_axes("fixed")[0].tolist()
([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [0.0, 0.0, 1.0])
"""

from __future__ import annotations

import numpy as np

from ...joints import JOINTS, PRIMITIVE

__all__ = ["JOINT_TYPES", "CONSTRAINT_TYPES", "MULTI_AXIS", "SINGLE_DOF", "TOP_KEYS", "MECHANISM_KEYS",
           "JOINT_KEYS", "POINT_KEYS", "CONSTRAINT_KEYS", "POINT_FRAME_KEYS", "default_axes", "join_words"]

#: joint types of a mechanism file (the rows of :data:`linkwork.joints.JOINTS`; their aliases are accepted too)
JOINT_TYPES = tuple(JOINTS)
#: constraint types of ``[[constraint]]`` tables
CONSTRAINT_TYPES = ("distance",)
#: joint types whose parts have different default axes, so they take ``axes`` (largest first)
MULTI_AXIS = tuple(sorted((n for n, j in JOINTS.items() if len({p.axis for p in j.parts}) > 1),
                          key=lambda n: -JOINTS[n].dof))
#: joint types with one coordinate: they take ``limits`` and can be actuated
SINGLE_DOF = tuple(n for n in PRIMITIVE if JOINTS[n].dof == 1 and JOINTS[n].cut)   # not H: loops refuse it

TOP_KEYS = ("mechanism", "parameters", "body", "joint", "point", "constraint", "point_frame", "home")
MECHANISM_KEYS = ("name", "actuated", "cut", "output", "output_coords", "virtual")
JOINT_KEYS = ("name", "type", "parent", "child", "xyz", "rpy", "R", "child_xyz", "child_rpy", "child_R",
              "axis", "axes", "limits")
POINT_KEYS = ("name", "body", "xyz", "R", "rpy")
CONSTRAINT_KEYS = {"distance": ("type", "name", "points", "distance", "actuated")}
POINT_FRAME_KEYS = ("name", "points", "x_point", "x_sense")

_Z = np.array([0.0, 0.0, 1.0])


def default_axes(jtype: str) -> tuple:
    """The axes (in J) a joint of type ``jtype`` has when the file gives none: its parts' axes;
    a fixed joint keeps z (the one axis :meth:`~linkwork.loops.Mechanism.add_joint` gives it)."""
    parts = JOINTS[jtype].parts
    return tuple(np.array(p.axis, dtype=float) for p in parts) if parts else (_Z.copy(),)


def join_words(names) -> str:
    """``"a"``, ``"a and b"``, ``"a, b and c"``.

    >>> join_words(["R", "P"])
    'R and P'
    """
    names = list(names)
    return " and ".join(names) if len(names) <= 2 else ", ".join(names[:-1]) + " and " + names[-1]
