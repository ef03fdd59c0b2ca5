"""Read a URDF robot description into a :class:`~linkwork.model.Model`, safely.

Mapping (URDF → linkwork):

=============================  ==============================================================
URDF                           linkwork
=============================  ==============================================================
``<link name="L">``            body ``"L"``
root link (no parent joint)    body 1, on a fixed identity joint to the ground (body 0);
                               a root link named ``"ground"`` *is* the ground
``<joint type="revolute">``    ``"R"`` joint, limits from ``<limit lower upper>``
``<joint type="continuous">``  ``"R"`` joint, limits (−∞, ∞)
``<joint type="prismatic">``   ``"P"`` joint, limits from ``<limit lower upper>``
``<joint type="fixed">``       ``"fixed"`` joint
``<origin xyz rpy>``           joint frame placement T_PJ: p_PJ = xyz, R_PJ = R_z(y)·R_y(p)·R_x(r)
``<axis xyz>``                 unit joint axis in J (no <axis>: 1 0 0; <axis> without xyz or a zero axis is an error)
joint ``name``                 the joint coordinate's name in ``model.q_names``
child link frame               the joint frame after the motion (no post placement, T_MB = I)
=============================  ==============================================================

so that T_PB = T_PJ · X_J(q), exactly URDF's ``T_parent_child = origin · motion(q)``.
Bodies are numbered in depth-first pre-order from the root, children in the
order their joints appear in the file, so parents always come before children
and each serial branch is contiguous; the q columns follow the same order.

Not representable (a :class:`~linkwork.errors.ModelError` names them):
``floating`` and ``planar`` joints, closed loops (a link that is the child of two
joints: describe such mechanisms with the closed-loop API), and ``<mimic>``
joints unless ``mimic="independent"`` asks for each mimic joint to get its own
free coordinate (what Pinocchio's ``buildModelFromUrdf`` does by default) or
``mimic="coupled"`` keeps it as θ = multiplier·q_ref + offset (no coordinate of its own).
A revolute or prismatic joint without ``<limit>`` gets limits (−∞, ∞) (the URDF
spec requires the element; a ``<limit>`` without ``lower``/``upper`` means 0, as
the spec says).  Visual, collision, inertial, transmission, gazebo and sensor
elements are ignored.

Safety: the text is parsed by the standard library's expat with handlers that
reject any ``<!DOCTYPE …>`` (hence every entity declaration, internal or
external) *before* its contents are read, so entity-expansion bombs and external
entities (``SYSTEM "file:///etc/passwd"``) fail at once; nothing is fetched,
nothing is evaluated, numbers are read with ``float`` only, and the tree is
walked without recursion.

>>> import numpy as np, linkwork as lw
>>> arm = '''<robot name="arm">
...   <link name="base"/> <link name="upper"/> <link name="fore"/>
...   <joint name="shoulder" type="revolute">
...     <parent link="base"/> <child link="upper"/>
...     <axis xyz="0 0 1"/> <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
...   </joint>
...   <joint name="elbow" type="continuous">
...     <parent link="upper"/> <child link="fore"/>
...     <origin xyz="1 0 0"/> <axis xyz="0 0 1"/>
...   </joint>
... </robot>'''
>>> m = parse_urdf(arm)
>>> m.names, m.q_names
(('ground', 'base', 'upper', 'fore'), ('shoulder', 'elbow'))
>>> m.q_limits.tolist()
[[-1.5, 1.5], [-inf, inf]]
>>> kin = lw.kinematics(m, [np.pi / 2, 0.0])
>>> np.round(kin.p_WB[-1], 12) + 0.0               # the elbow's link, 1 m along y
array([0., 1., 0.])
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import ModelError, did_you_mean
from ..joints import JOINTS, URDF_JOINT_TYPES
from .expressions import decimal, nonfinite_word
from ..model import Model, ModelBuilder, check_unit_axis
from ..reduction import lock_joints
from .safe_xml import parse_xml
from .xacro import expand_xacro, is_xacro_path

#: why a xacro file is not read as it is, and the ways round it
_XACRO_REFUSAL = ("xacro is a macro language whose ${…} expressions are evaluated as Python; expand it with "
                  "`xacro file.urdf.xacro > file.urdf`, or ask linkwork to (xacro={} in Python, --xacro on the "
                  "command line: the 'xacro' extra) for a file you trust")

__all__ = ["load_urdf", "parse_urdf", "URDF_JOINT_TYPES"]

# URDF_JOINT_TYPES (URDF ``type=`` -> linkwork joint type) is the joint room's table, re-exported here.
#: URDF joint types of the URDF specification that no linkwork joint type reads, and why
_UNSUPPORTED = {
    "floating": "a floating joint has 6 degrees of freedom; give the tree a fixed base, or model the "
                "free motion explicitly (3 P + 3 R bodies)",
    "planar": "a planar joint has 3 degrees of freedom; model it explicitly (2 P + 1 R bodies)",
}
_MIMIC_MODES = ("error", "independent", "coupled")


class _Doc:
    """The parsed document plus what error messages need: the source name and element lines."""

    def __init__(self, source: str, lines: dict):
        self.source = source
        self.lines = lines

    def where(self, el, owner=None) -> str:
        """'file, line n, <joint name="j">' for an element (or a child of ``owner``)."""
        line = self.lines.get(el, "?")
        desc = _describe(owner if owner is not None else el)
        if owner is not None and el is not owner:
            desc += f" <{el.tag}>"
        return f"{self.source}, line {line}, {desc}"

    def error(self, el, problem: str, owner=None) -> ModelError:
        return ModelError(f"{self.where(el, owner)}: {problem}")


def _describe(el) -> str:
    name = el.get("name")
    return f"<{el.tag}>" if name is None else f'<{el.tag} name="{name}">'


def _attr(doc: _Doc, el, key: str, owner=None) -> str:
    val = el.get(key)
    if val is None:
        raise doc.error(el, f"missing attribute {key!r}", owner)
    if not val.strip():
        raise doc.error(el, f"attribute {key!r} is empty", owner)
    return val.strip()


def _one(doc: _Doc, el, tag: str, required: bool):
    found = el.findall(tag)
    if len(found) > 1:
        raise doc.error(found[1], f"more than one <{tag}> element", el)
    if not found and required:
        raise doc.error(el, f"missing <{tag}> element")
    return found[0] if found else None


def _numbers(doc: _Doc, el, key: str, n: int, default, owner) -> np.ndarray:
    text = el.get(key)
    if text is None:
        return np.array(default, dtype=float)
    parts = text.split()
    try:
        vals = [decimal(t) for t in parts]
    except ValueError:
        vals = None
    if vals is None and any(nonfinite_word(t) for t in parts):
        raise doc.error(el, f"attribute {key}={text!r} has non-finite values", owner)
    if vals is None or len(vals) != n:
        raise doc.error(el, f"attribute {key}={text!r} must be {n} numbers separated by spaces", owner)
    if not all(math.isfinite(v) for v in vals):
        raise doc.error(el, f"attribute {key}={text!r} has non-finite values", owner)
    return np.array(vals, dtype=float)


def _number(doc: _Doc, el, key: str, default: float, owner) -> float:
    text = el.get(key)
    if text is None:
        return default
    if nonfinite_word(text):
        raise doc.error(el, f"attribute {key}={text!r} is not finite", owner)
    try:
        val = decimal(text)
    except ValueError:
        raise doc.error(el, f"attribute {key}={text!r} is not a number", owner) from None
    if not np.isfinite(val):
        raise doc.error(el, f"attribute {key}={text!r} is not finite", owner)
    return val


# --------------------------------------------------------------------------- public API
def load_urdf(path_or_string, *, root: str | None = None, mimic: str = "error", rename=None, lock=None,
              xacro=None) -> Model:
    """Read a URDF file (a path) or URDF text into a :class:`~linkwork.model.Model`.

    ``path_or_string``: a ``str``/``os.PathLike`` file path, or the XML itself
    (a ``str`` starting with ``<`` or ``bytes``).  ``root``: the link to use as
    the root; only the subtree hanging from it is loaded (it sits on the ground at
    the identity), which also picks one tree out of a file with several roots.
    ``mimic``: ``"error"`` (default) refuses ``<mimic>`` joints, naming them;
    ``"independent"`` gives each mimic joint its own coordinate, ignoring the
    coupling (Pinocchio's default); ``"coupled"`` keeps the coupling: the mimic joint gets no
    coordinate, its value is multiplier·q_ref + offset (``model.q_scale``, ``model.q_offset``; a mimic
    of a mimic is composed, a cycle or an unknown joint refused).  ``rename``: a mapping link name -> body name, e.g.
    ``{"ground": "ground_link"}`` for a link named like linkwork's reserved body 0 (``"ground"``)
    that is not the root.  ``lock``: a mapping joint coordinate -> value (rad or m) whose joints are
    fixed at those values (:func:`linkwork.lock_joints`, e.g. ``{"panda_finger_joint1": 0.04}``).
    ``xacro``: a mapping of ``<xacro:arg>`` values (``{}`` for none) to expand a xacro file first
    (:func:`linkwork.io.xacro.expand_xacro`: the ``xacro`` extra; its expressions are evaluated by the
    xacro processor, so only for files you trust); without it a ``.xacro`` file is refused.
    Every problem is a :class:`~linkwork.errors.ModelError` naming the file, line and element.

    Bodies are the links in depth-first order (parents first); ``model.q_names``
    are the joint names.  See the module docstring for the full mapping.
    """
    if isinstance(path_or_string, bytes):
        return parse_urdf(path_or_string, root=root, mimic=mimic, rename=rename, lock=lock)
    if isinstance(path_or_string, str) and path_or_string.lstrip("\ufeff \t\r\n").startswith("<"):
        return parse_urdf(path_or_string, root=root, mimic=mimic, rename=rename, lock=lock)
    if not isinstance(path_or_string, (str, os.PathLike)):
        raise ModelError(f"load_urdf expects a file path or URDF text, got {type(path_or_string).__name__}")
    if not str(os.fspath(path_or_string)).strip():
        raise ModelError("load_urdf: the path is empty; give a URDF file's path or its XML text")
    path = Path(path_or_string)
    if xacro is not None or is_xacro_path(path):
        if xacro is None:
            raise ModelError(f"{path}: {_XACRO_REFUSAL}")
        return parse_urdf(expand_xacro(path, xacro), root=root, mimic=mimic, rename=rename, lock=lock,
                          source=f"{path} (expanded by xacro)")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ModelError(f"cannot read URDF file {str(path)!r}: {e.strerror or e}") from None
    except ValueError as e:                                  # a NUL byte in the path
        raise ModelError(f"cannot read URDF file {str(path)[:200]!r}: {e}") from None
    return parse_urdf(data, root=root, mimic=mimic, rename=rename, lock=lock, source=str(path))


def parse_urdf(text, *, root: str | None = None, mimic: str = "error", rename=None, lock=None,
               source: str = "<string>") -> Model:
    """Build a :class:`~linkwork.model.Model` from URDF text (``str`` or ``bytes``).

    ``source`` names the text in error messages; ``root``, ``mimic``, ``rename`` and ``lock`` as in
    :func:`load_urdf`.

    >>> m = parse_urdf('<robot name="r"><link name="a"/><link name="b"/>'
    ...                '<joint name="j" type="prismatic"><parent link="a"/><child link="b"/></joint></robot>')
    >>> m.joint_type, m.axis[-1].tolist()            # URDF's default axis is x
    (('fixed', 'fixed', 'P'), [1.0, 0.0, 0.0])
    """
    if mimic not in _MIMIC_MODES:
        raise ModelError(f"mimic must be one of {_MIMIC_MODES}, got {mimic!r}")
    if not isinstance(text, (str, bytes)):
        raise ModelError(f"{source}: URDF text must be str or bytes, got {type(text).__name__}")
    if not text.strip():
        raise ModelError(f"{source}: empty document, expected a <robot> element")
    robot, lines = parse_xml(text, source, "URDF")
    doc = _Doc(source, lines)
    links, joints = _read_robot(doc, robot)
    order, parent_joint = _tree_order(doc, robot, links, joints, root)
    model = _build(doc, links, order, parent_joint, mimic, _renames(doc, rename, links))
    if lock is None:
        return model
    try:
        return lock_joints(model, lock)
    except ModelError as e:
        raise ModelError(f"{source}: {e}") from None


def _renames(doc: _Doc, rename, links: dict) -> dict:
    """``rename`` checked: a mapping from links of the file to new, distinct body names."""
    if rename is None:
        return {}
    if not isinstance(rename, Mapping):
        raise ModelError(f"rename must map link names to body names, got {type(rename).__name__}")
    out = {}
    for old, new in rename.items():
        if old not in links:
            raise ModelError(f"{doc.source}: rename: no link named {old!r}{did_you_mean(old, links)}")
        if not isinstance(new, str) or not new.strip() or new == "ground":
            raise ModelError(f"{doc.source}: rename: {old!r} -> {new!r} is not a usable body name")
        out[old] = new
    names = [out.get(k, k) for k in links]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ModelError(f"{doc.source}: rename: body name(s) {twice} would be used twice")
    return out


# --------------------------------------------------------------------------- reading
def _read_robot(doc: _Doc, robot):
    if robot.tag != "robot":
        raise doc.error(robot, "the root element must be <robot>")
    for el in robot.iter():
        if el.tag.startswith("xacro:"):
            raise doc.error(el, f"this is a xacro file, not URDF: {_XACRO_REFUSAL}")
    links: dict = {}                                       # name -> element, in document order
    for el in robot.findall("link"):
        name = _attr(doc, el, "name")
        if name in links:
            raise doc.error(el, f"duplicate link name {name!r} (first at line {doc.lines.get(links[name])})")
        links[name] = el
    if not links:
        raise doc.error(robot, "no <link> elements")
    joints = []
    seen: dict = {}
    for el in robot.findall("joint"):
        name = _attr(doc, el, "name")
        if name in seen:
            raise doc.error(el, f"duplicate joint name {name!r} (first at line {doc.lines.get(seen[name])})")
        seen[name] = el
        jtype = _attr(doc, el, "type")
        if jtype in _UNSUPPORTED:
            raise doc.error(el, f"unsupported joint type {jtype!r}: {_UNSUPPORTED[jtype]}")
        if jtype not in URDF_JOINT_TYPES:
            raise doc.error(el, f"unknown joint type {jtype!r}; URDF types linkwork reads are "
                                f"{sorted(URDF_JOINT_TYPES)} (floating and planar are not supported)")
        ends = {}
        for tag in ("parent", "child"):
            sub = _one(doc, el, tag, required=True)
            link = _attr(doc, sub, "link", owner=el)
            if link not in links:
                raise doc.error(sub, f"{tag} link {link!r} does not exist (no <link name={link!r}>)", el)
            ends[tag] = link
        joints.append(dict(el=el, name=name, type=jtype, parent=ends["parent"], child=ends["child"]))
    return links, joints


def _tree_order(doc: _Doc, robot, links: dict, joints: list, root):
    """Check the joints form a tree; return the links in DFS pre-order and each link's parent joint."""
    parent_joint: dict = {}
    for j in joints:
        c = j["child"]
        if c == j["parent"]:
            raise doc.error(j["el"], f"joint connects link {c!r} to itself (a cycle)")
        if c in parent_joint:
            first = parent_joint[c]
            raise doc.error(j["el"], f"link {c!r} is the child of two joints, {first['name']!r} (line "
                                     f"{doc.lines.get(first['el'])}) and {j['name']!r}: that closes a loop, "
                                     "which URDF (a tree) cannot describe. Load the spanning tree without one "
                                     "of them and add the cut joint as a loop-closure constraint with the "
                                     "closed-loop API (linkwork.loops)")
        parent_joint[c] = j
    children: dict = {name: [] for name in links}
    for j in joints:                                       # document order of the joints
        children[j["parent"]].append(j["child"])
    roots = [name for name in links if name not in parent_joint]

    def walk(start):
        out, stack = [], [start]
        while stack:
            link = stack.pop()
            out.append(link)
            stack.extend(reversed(children[link]))
        return out

    reached = set()
    for r in roots:
        reached.update(walk(r))
    in_cycle = [name for name in links if name not in reached]
    if in_cycle:
        raise doc.error(parent_joint[in_cycle[0]]["el"],
                        f"the joints form a cycle through links {in_cycle}: a kinematic tree has no cycles "
                        "(describe closed loops with the closed-loop API, linkwork.loops)")
    if root is not None:
        if root not in links:
            raise doc.error(robot, f"root={root!r} is not a link of this robot; links are {list(links)}")
        return walk(root), parent_joint
    if len(roots) > 1:
        raise doc.error(robot, f"several root links (links that are no joint's child): {roots}; a URDF is one "
                               "tree — connect them with joints, or pass root=<link> to load one subtree")
    return walk(roots[0]), parent_joint


# --------------------------------------------------------------------------- building
def _build(doc: _Doc, links: dict, order: list, parent_joint: dict, mimic: str, renamed: dict) -> Model:
    root = order[0]
    if "ground" in order[1:] and "ground" not in renamed:
        raise doc.error(links["ground"], "a link named 'ground' that is not the root: linkwork reserves that "
                                         "name for body 0 (the root link, if so named, becomes the ground); "
                                         "rename it: rename={'ground': 'ground_link'} (CLI: --rename "
                                         "ground=ground_link)")
    name = {k: renamed.get(k, k) for k in order}
    mimics = [parent_joint[c] for c in order[1:] if parent_joint[c]["el"].find("mimic") is not None]
    if mimics and mimic == "error":
        listed = ", ".join(f"{j['name']!r} (mimics {j['el'].find('mimic').get('joint')!r}, line "
                           f"{doc.lines.get(j['el'])})" for j in mimics)
        raise ModelError(f"{doc.source}: mimic joints are not supported: {listed}. A linkwork tree has one "
                         "free coordinate per joint; pass mimic='independent' (CLI: --mimic independent) to give each mimic joint its "
                         "own coordinate (ignoring the coupling, as Pinocchio does by default), or "
                         "mimic='coupled' (CLI: --mimic coupled) to keep q = multiplier·q_ref + offset")
    coupled = _couplings(doc, parent_joint, order, mimics) if mimic == "coupled" else {}
    b = ModelBuilder()
    if name[root] != "ground":
        b.add_body(name[root], "ground", "fixed")
    for link in order[1:]:
        j = parent_joint[link]
        el = j["el"]
        jt = URDF_JOINT_TYPES[j["type"]]
        origin = _one(doc, el, "origin", required=False)
        xyz = np.zeros(3) if origin is None else _numbers(doc, origin, "xyz", 3, (0, 0, 0), el)
        rpy = np.zeros(3) if origin is None else _numbers(doc, origin, "rpy", 3, (0, 0, 0), el)
        kw = {}
        if JOINTS[jt].dof:
            ax_el = _one(doc, el, "axis", required=False)
            if ax_el is not None and ax_el.get("xyz") is None:
                raise doc.error(ax_el, "<axis> needs its xyz attribute (three numbers)", el)
            axis = np.array([1.0, 0.0, 0.0]) if ax_el is None else _numbers(doc, ax_el, "xyz", 3, (1, 0, 0), el)
            try:
                axis = check_unit_axis(axis, "axis")      # scaled before the norm (no overflow to "zero")
            except ModelError:
                raise doc.error(ax_el, f"joint axis {axis.tolist()} is zero; give a non-zero direction", el) from None
            kw = dict(axis=axis, q_name=j["name"], limits=_limits(doc, el, j["type"]))
            if j["name"] in coupled:
                kw["q_name"], m, o = coupled[j["name"]]
                kw.update(limits=None, mimic=(m, o))
        try:
            b.add_body(name[link], name[j["parent"]], jt, xyz=xyz, rpy=rpy, **kw)
        except ModelError as e:                            # e.g. a link named like an earlier one
            raise doc.error(el, str(e)) from None
    return b.build()


def _couplings(doc: _Doc, parent_joint: dict, order: list, mimics: list) -> dict:
    """mimic joint name -> (reference joint, multiplier, offset), a chain of mimics resolved to the first
    joint that mimics none (θ = m₁(m₂ q + o₂) + o₁); ModelError for an unknown, fixed, later or cyclic
    reference."""
    joints = {parent_joint[c]["name"]: (k, parent_joint[c]) for k, c in enumerate(order[1:])}
    direct = {}
    for j in mimics:
        el = j["el"].find("mimic")
        ref = el.get("joint")
        if ref not in joints:
            raise doc.error(el, f"mimics joint {ref!r}, which is not a joint of the loaded tree", j["el"])
        if not JOINTS[URDF_JOINT_TYPES[joints[ref][1]["type"]]].dof:
            raise doc.error(el, f"mimics the fixed joint {ref!r}", j["el"])
        direct[j["name"]] = (ref, _number(doc, el, "multiplier", 1.0, j["el"]),
                             _number(doc, el, "offset", 0.0, j["el"]), el, j["el"])
    out = {}
    for name, (ref, m, o, el, jel) in direct.items():
        seen = [name]
        while ref in direct:                      # a mimic of a mimic: compose the couplings
            if ref in seen:
                raise doc.error(el, f"the mimic joints {seen} mimic each other in a cycle", jel)
            seen.append(ref)
            ref, m2, o2 = direct[ref][:3]
            m, o = m * m2, m * o2 + o
        if joints[ref][0] > joints[name][0]:
            raise doc.error(el, f"mimics {ref!r}, which comes after it in the tree's order; coupled joints need "
                                "their reference joint first (or use mimic='independent')", jel)
        out[name] = (ref, m, o)
    return out


def _limits(doc: _Doc, el, jtype: str):
    if jtype == "continuous":
        return None
    lim = _one(doc, el, "limit", required=False)
    if lim is None:
        return None
    lo = _number(doc, lim, "lower", 0.0, el)
    hi = _number(doc, lim, "upper", 0.0, el)
    if lo > hi:
        raise doc.error(lim, f"lower limit {lo} is above upper limit {hi}", el)
    # ±1.797e308 (the largest float: Pinocchio's and linkwork's writer's "no limit" on that side) is none
    return tuple(math.copysign(math.inf, x) if abs(x) >= sys.float_info.max else x for x in (lo, hi))
