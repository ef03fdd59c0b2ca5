"""Write a :class:`~linkwork.model.Model` as URDF text (docs/export.md), the inverse of :mod:`linkwork.io.urdf`.

Mapping (linkwork → URDF):

=================================  =============================================================
linkwork                           URDF
=================================  =============================================================
the ground (body 0)                the root ``<link name="ground">`` (read back as the ground)
body ``B``                         ``<link name="B">``, its frame the body frame
``"R"`` with finite limits         ``revolute`` with ``<limit lower upper effort="0" velocity="0">``
``"R"`` with limits (−∞, ∞)        ``continuous``
``"P"``                            ``prismatic`` with ``<limit>`` (always: URDF requires it)
``"fixed"``                        ``fixed``
T_PJ = (R_PJ, p_PJ)                ``<origin xyz rpy>``, R_PJ = R_z(y) R_y(p) R_x(r)
``axis``                           ``<axis xyz>`` (in the joint frame J)
the coordinate ``q_names[k]``      the joint's ``name``
a post placement T_MB ≠ I          an extra link ``B__M`` (the moved joint frame M) and a fixed
                                   joint ``B__post`` from it to ``B`` with origin T_MB
a named frame ``F`` on ``B``       a link ``F`` on a fixed joint ``F__frame`` with origin (R_BF, p_BF)
a coupled joint (``coupled``)      a joint ``B__mimic`` with ``<mimic joint=q multiplier offset>`` (read
                                   back with ``mimic="coupled"``), limits q_scale·limits + q_offset
=================================  =============================================================

An infinite side of a limit that URDF must write as a number (a prismatic joint, a half-open
revolute one) is written as ∓1.7976931348623157e+308, the largest double — Pinocchio's own way of
saying "no limit"; :func:`~linkwork.io.urdf.load_urdf` reads it back as no limit (±inf).
Numbers are written with ``repr``, so each one is read back exactly; rpy angles are computed from
R_PJ (exact to rounding, also at pitch ±90°).  Reading the text back
(:func:`~linkwork.io.urdf.load_urdf`) gives a model that moves like this one, body by body and frame
by frame (the extra ``B__M`` links and the frames as links are bodies there); the q columns follow
the URDF reader's depth-first order, so map them by name (``q_position``).

>>> import linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> text = to_urdf(m, name="arm")
>>> lw.load_urdf(text).q_names == m.q_names
True
"""

from __future__ import annotations

import math
import os
import re
import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import ModelError
from ..model import Model

__all__ = ["to_urdf", "save_urdf", "numeric_arrays", "xml_element", "numbers_text", "unique_name", "rpy_of"]

#: what URDF gets for an infinite side of a limit (the largest double: Pinocchio's "no limit")
UNBOUNDED = sys.float_info.max
#: characters XML 1.0 cannot hold, even escaped
_BAD_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")


# --------------------------------------------------------------------------- shared with mjcf_writer
def numeric_arrays(model: Model, what: str) -> dict:
    """The model's placements and axes as float arrays (a symbolic model is refused, naming ``what``)."""
    if not isinstance(model, Model):
        hint = ("; a Mechanism's spanning tree is mech.compile().tree, and its loops go to MJCF "
                "(linkwork.io.mjcf_writer.to_mjcf)" if type(model).__name__ == "Mechanism" else "")
        raise ModelError(f"{what} writes a linkwork Model, got {type(model).__name__}{hint}")
    helical = [model.names[i] for i in range(1, model.n_bodies) if model.joint_type[i] == "H"]
    if helical:
        raise ModelError(f"{what}: the file format has no helical joint, and bodies {helical} have one "
                         "(lock it with linkwork.lock_joints, or keep the model as PoE/Python)")
    out = {}
    for key in ("axis", "R_PJ", "p_PJ", "R_MB", "p_MB", "q_limits"):
        try:
            out[key] = np.asarray(getattr(model, key), dtype=float)
        except (TypeError, ValueError):
            raise ModelError(f"{what}: the model's {key} holds symbols; a file needs numbers — substitute "
                             "values first (e.g. build the model from numbers)") from None
    for name, f in model.frames.items():
        try:
            out[f"frame:{name}"] = (np.asarray(f.R_BF, dtype=float), np.asarray(f.p_BF, dtype=float))
        except (TypeError, ValueError):
            raise ModelError(f"{what}: frame {name!r} has a symbolic placement; a file needs numbers") from None
    for key in ("axis", "R_PJ", "p_PJ", "R_MB", "p_MB"):
        if not np.isfinite(out[key]).all():
            raise ModelError(f"{what}: the model's {key} has non-finite entries")
    for name in (*model.names, *model.frames, *model.q_names):
        if _BAD_XML.search(name):
            raise ModelError(f"{what}: the name {name!r} has a character XML cannot hold")
    return out


def numbers_text(values) -> str:
    """Numbers as ``repr`` text separated by spaces (each read back exactly).

    >>> numbers_text([0.1, -0.0, 1e-20])
    '0.1 -0.0 1e-20'
    """
    return " ".join(repr(float(v)) for v in np.ravel(values))


def xml_element(tag: str, attrs: dict, depth: int, close: bool = True) -> str:
    """One XML start tag (``close``: an empty element ``<tag …/>``), indented by ``depth`` levels.

    >>> xml_element("link", {"name": 'a"b'}, 1)
    '  <link name=\\'a"b\\'/>'
    """
    text = "".join(f" {k}={quoteattr(str(v))}" for k, v in attrs.items())
    return f"{'  ' * depth}<{tag}{text}{'/' if close else ''}>"


def unique_name(base: str, taken: set) -> str:
    """``base``, or ``base_2``, ``base_3`` … — the first not in ``taken`` (which then holds it).

    >>> taken = {"a", "a_2"}
    >>> unique_name("a", taken), unique_name("b", taken)
    ('a_3', 'b')
    """
    name, k = base, 1
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    taken.add(name)
    return name


def rpy_of(R) -> np.ndarray:
    """(roll, pitch, yaw) with R = R_z(yaw) R_y(pitch) R_x(roll), exact to rounding everywhere.

    The yaw first, then pitch and roll from R_z(yaw)ᵀ R = R_y(pitch) R_x(roll): near pitch ±90°
    the yaw is ill-determined but the roll then takes up what it misses, so R is rebuilt to ~1e-16.

    >>> from linkwork.so3 import rpy_to_R
    >>> R = rpy_to_R([0.3, np.pi / 2, -1.0])
    >>> bool(np.abs(rpy_to_R(rpy_of(R)) - R).max() < 1e-15)
    True
    """
    R = np.asarray(R, dtype=float)
    yaw = math.atan2(R[1, 0], R[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    M = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ R       # R_z(yaw)ᵀ R
    pitch = math.atan2(-M[2, 0], M[0, 0])
    roll = math.atan2(-M[1, 2], M[1, 1])
    return np.array([roll, pitch, yaw])


def _is_identity(R, p) -> bool:
    return bool(np.array_equal(R, np.eye(3)) and not np.any(p))


# --------------------------------------------------------------------------- URDF
def to_urdf(model: Model, name: str = "robot") -> str:
    """The URDF text of ``model`` (a numeric :class:`~linkwork.model.Model`), ``<robot name=name>``.

    See the module docstring for the mapping; :func:`~linkwork.io.urdf.load_urdf` reads it back.
    A symbolic model, a name XML cannot hold, or non-finite placements are a
    :class:`~linkwork.errors.ModelError`.
    """
    arr = numeric_arrays(model, "to_urdf")
    links = ["ground"]
    joints: list = []
    taken_links = set(model.names) | set(model.frames)
    taken_joints = set(model.q_names)
    coupled = _mimics(model)
    for i in range(1, model.n_bodies):
        body, parent = model.names[i], model.names[model.parent[i]]
        post = not _is_identity(arr["R_MB"][i], arr["p_MB"][i])
        child = unique_name(f"{body}__M", taken_links) if post else body
        links.append(child)
        jt, k = model.joint_type[i], model.q_index[i]
        lim = None if jt == "fixed" else arr["q_limits"][k]
        if i in coupled:                                   # a coupled joint: <mimic>, limits mapped
            jname, m, o = unique_name(f"{body}__mimic", taken_joints), model.q_scale[i], model.q_offset[i]
            lim = np.sort(m * lim + o) if np.isfinite(lim).all() else None
        else:
            jname = model.q_names[k] if jt != "fixed" else unique_name(f"{body}__joint", taken_joints)
        joints.append(_joint(jname, jt, parent, child, arr["R_PJ"][i], arr["p_PJ"][i], arr["axis"][i], lim,
                             (model.q_names[k], m, o) if i in coupled else None))
        if post:
            links.append(body)
            joints.append(_joint(unique_name(f"{body}__post", taken_joints), "fixed", child, body,
                                 arr["R_MB"][i], arr["p_MB"][i]))
    for fname, f in model.frames.items():
        R, p = arr[f"frame:{fname}"]
        links.append(fname)
        joints.append(_joint(unique_name(f"{fname}__frame", taken_joints), "fixed", model.names[f.body],
                             fname, R, p))
    out = ['<?xml version="1.0"?>', xml_element("robot", {"name": name}, 0, close=False)]
    out += [xml_element("link", {"name": n}, 1) for n in links]
    for j in joints:
        out += j
    out.append("</robot>")
    return "\n".join(out) + "\n"


def _mimics(model: Model) -> set:
    """The coupled bodies (written with ``<mimic>``); ModelError when a coordinate's first joint is coupled
    (URDF's mimic needs a plain reference joint)."""
    first = {}
    for i in range(1, model.n_bodies):
        first.setdefault(model.q_index[i], i)
    bad = [model.names[i] for i in first.values() if i in model.coupled]
    if bad:
        raise ModelError(f"to_urdf: the first joints of bodies {bad} are coupled (q_scale ≠ 1 or q_offset ≠ 0); "
                         "a URDF <mimic> needs a plain joint of the coordinate to mimic")
    return set(model.coupled)


def _joint(name, jt, parent, child, R, p, axis=None, limits=None, mimic=None) -> list:
    """The lines of one ``<joint>`` element (``mimic``: (reference joint, multiplier, offset))."""
    lo, hi = (-math.inf, math.inf) if limits is None else (float(limits[0]), float(limits[1]))
    kind = {"fixed": "fixed", "P": "prismatic"}.get(jt) or ("continuous" if (lo, hi) == (-math.inf, math.inf)
                                                             else "revolute")
    lines = [xml_element("joint", {"name": name, "type": kind}, 1, close=False),
             xml_element("parent", {"link": parent}, 2), xml_element("child", {"link": child}, 2),
             xml_element("origin", {"xyz": numbers_text(p), "rpy": numbers_text(rpy_of(R))}, 2)]
    if jt != "fixed":
        lines.append(xml_element("axis", {"xyz": numbers_text(axis)}, 2))
    if kind in ("revolute", "prismatic"):
        lines.append(xml_element("limit", {"lower": numbers_text([max(lo, -UNBOUNDED)]),
                                           "upper": numbers_text([min(hi, UNBOUNDED)]),
                                           "effort": "0", "velocity": "0"}, 2))
    if mimic is not None:
        lines.append(xml_element("mimic", {"joint": mimic[0], "multiplier": numbers_text([mimic[1]]),
                                           "offset": numbers_text([mimic[2]])}, 2))
    return lines + ["  </joint>"]


def save_urdf(model: Model, path, name: str | None = None) -> Path:
    """Write :func:`to_urdf` of ``model`` to ``path`` (UTF-8); ``name`` defaults to the file's stem.
    Returns the path."""
    if not isinstance(path, (str, os.PathLike)) or not str(os.fspath(path)).strip():
        raise ModelError(f"save_urdf: give a file path, got {path!r}")
    path = Path(path)
    text = to_urdf(model, name=name or path.name.split(".")[0] or "robot")
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as e:
        raise ModelError(f"cannot write URDF file {str(path)!r}: {e.strerror or e}") from None
    return path
