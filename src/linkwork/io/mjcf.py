"""Read a MuJoCo MJCF model (``<mujoco>`` XML) into a :class:`~linkwork.model.Model`, safely.

Mapping (MJCF → linkwork; docs/mjcf.md has the full page):

* ``<body>`` → body of that name (unnamed: ``body<id>``, MuJoCo's body id, world = 0); its frame is
  MuJoCo's body frame (``xpos``/``xmat``).  ``<worldbody>`` is the ground; ``"world"`` names it.
* ``pos`` and one of ``quat`` (w x y z), ``axisangle``, ``euler`` (``<compiler eulerseq>``, lower case =
  rotating axes, upper case = fixed axes), ``xyaxes``, ``zaxis`` place a body or site in its parent;
  angles in ``<compiler angle>`` units (MuJoCo's default: degree).  ``<frame>`` elements compose.
* ``hinge`` → ``"R"``, ``slide`` → ``"P"``, ``ball`` → three ``"R"`` (x, y, z), no joint → ``"fixed"``.
  The coordinate is MuJoCo's ``qpos`` itself: q = ``ref`` is the model's reference pose (``ref`` is
  folded into the joint placement); ``range`` gives ``q_limits`` (``limited``/``autolimits`` honoured).
  A body with several joints is a chain of bodies ``B__1 … B`` composed in file order, each joint
  about its ``pos`` in the body frame.  A ball joint ``j`` has coordinates ``j_1, j_2, j_3``, the
  intrinsic x-y-z angles: MuJoCo's quaternion qpos is quat(R_x(j_1) R_y(j_2) R_z(j_3)).
  Joint names are the coordinate names (unnamed: ``joint<id>``, MuJoCo's joint id).
* ``<site>`` → a named frame (unnamed: ``site<id>``); ``<default>`` classes (``class``/``childclass``,
  nested inheritance) for joints and sites; ``<include file>`` relative to the main file's folder.
* ``<freejoint>`` / ``type="free"``: refused unless ``floating="fixed"`` (the body stays at its pose).
* ``<equality>`` ``<connect>`` / ``<weld>`` (body or site form): the result is a
  :class:`~linkwork.loops.Mechanism` with one cut joint per constraint (spherical / fixed, named after
  the constraint, unnamed: ``connect<id>`` / ``weld<id>``), ``home`` = qpos0, actuated: the hinge and
  slide joints named by ``<actuator>`` elements (``joint=``).

Safety as for URDF: expat with handlers that refuse any DOCTYPE (so every entity), numbers read with
``float`` only, no recursion over the body tree, includes must stay inside the main file's folder.

>>> m = parse_mjcf('<mujoco><worldbody><body name="a" pos="0 0 1"><joint name="j" axis="0 1 0"/>'
...                '<site name="tip" pos="1 0 0"/></body></worldbody></mujoco>')
>>> m.names, m.q_names, list(m.frames)
(('ground', 'a'), ('j',), ['tip'])
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..errors import ModelError
from ..kinematics import kinematics
from ..loops.mechanism import Mechanism
from ..model import Model, ModelBuilder
from .expressions import decimal, nonfinite_word
from .mechfile import mechanism_from_model
from .safe_xml import parse_xml

__all__ = ["load_mjcf", "parse_mjcf"]

_ORIENT = ("quat", "axisangle", "euler", "xyaxes", "zaxis")
_FLOATING = ("error", "fixed")
#: body children that make bodies or joints linkwork does not read
_REFUSED = {"replicate": "expand it in the file", "attach": "attach the model in the file itself",
            "composite": "composite objects are not read", "flexcomp": "flexible objects are not read"}
_EQUALITY_REFUSED = ("joint", "tendon", "flex", "flexvert", "distance")
_MAX_INCLUDES = 200


# --------------------------------------------------------------------------- XML
def _parse_xml(data, source: str, lines: dict):
    """The root element of XML text or bytes (:func:`~linkwork.io.safe_xml.parse_xml`: DTDs refused);
    each element's (source, line) recorded in ``lines``."""
    root, at = parse_xml(data, source, "MJCF")
    lines.update((el, (source, n)) for el, n in at.items())
    return root


class _Doc:
    """Element locations for messages, the compiler settings and the default classes."""

    def __init__(self, source: str):
        self.source = source
        self.lines: dict = {}
        self.unit = math.pi / 180.0              # MuJoCo's default <compiler angle="degree">
        self.eulerseq = "xyz"
        self.autolimits = True
        self.classes: dict = {}                  # class -> (parent class or None, {tag: {attr: value}})

    def error(self, el, problem: str) -> ModelError:
        src, line = self.lines.get(el, (self.source, "?"))
        name = el.get("name")
        desc = f"<{el.tag}>" if name is None else f'<{el.tag} name="{name}">'
        return ModelError(f"{src}, line {line}, {desc}: {problem}")


def _floats(doc: _Doc, el, key: str, text, n):
    """``text`` as ``n`` finite numbers."""
    parts = text.split()
    try:
        vals = [decimal(t) for t in parts]
    except ValueError:
        if any(nonfinite_word(t) for t in parts):
            raise doc.error(el, f"attribute {key}={text!r} has non-finite values") from None
        vals = None
    if vals is None or len(vals) != n:
        raise doc.error(el, f"attribute {key}={text!r} must be " + ("a number" if n == 1 else
                            f"{n} numbers separated by spaces"))
    if not all(math.isfinite(v) for v in vals):
        raise doc.error(el, f"attribute {key}={text!r} has non-finite values")
    return np.array(vals, dtype=float)


def _get(doc, el, attrs: dict, key: str, n, default=None):
    text = attrs.get(key)
    return np.array(default, dtype=float) if text is None else _floats(doc, el, key, text, n)


# --------------------------------------------------------------------------- rotations
def _rot(axis, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _quat_R(q) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _unit(doc, el, v, what: str) -> np.ndarray:
    scale = float(np.abs(v).max())                   # scaled before the norm: no overflow to "zero"
    if not scale > 1e-12:
        raise doc.error(el, f"{what} {v.tolist()} is zero; give a non-zero direction")
    w = v / scale
    return w / np.linalg.norm(w)


def _orientation(doc: _Doc, el, attrs: dict) -> np.ndarray:
    """R of ``quat`` / ``axisangle`` / ``euler`` / ``xyaxes`` / ``zaxis`` (at most one), else I."""
    given = [k for k in _ORIENT if k in attrs]
    if len(given) > 1:
        raise doc.error(el, f"orientation given twice ({' and '.join(given)}); give one of {', '.join(_ORIENT)}")
    if not given:
        return np.eye(3)
    key = given[0]
    if key == "quat":
        q = _get(doc, el, attrs, key, 4)
        return _quat_R(_unit(doc, el, q, "quaternion"))
    if key == "axisangle":
        v = _get(doc, el, attrs, key, 4)
        return _rot(_unit(doc, el, v[:3], "rotation axis"), v[3] * doc.unit)
    if key == "euler":
        v = _get(doc, el, attrs, key, 3) * doc.unit
        R = np.eye(3)
        for ch, a in zip(doc.eulerseq, v):
            step = _rot(np.eye(3)["xyz".index(ch.lower())], a)
            R = R @ step if ch.islower() else step @ R          # rotating axes: intrinsic; fixed: extrinsic
        return R
    if key == "xyaxes":
        v = _get(doc, el, attrs, key, 6)
        x = _unit(doc, el, v[:3], "x axis")
        y = _unit(doc, el, v[3:] - x * (x @ v[3:]), "y axis (made orthogonal to x)")
        return np.column_stack([x, y, np.cross(x, y)])
    z = _unit(doc, el, _get(doc, el, attrs, key, 3), "z axis")
    axis = np.cross([0.0, 0.0, 1.0], z)                         # the shortest rotation taking z to zaxis
    s = float(np.linalg.norm(axis))
    if s < 1e-14:
        return np.eye(3) if z[2] > 0 else _rot(np.array([1.0, 0.0, 0.0]), math.pi)
    return _rot(axis / s, math.atan2(s, z[2]))


def _compose(A, B):
    return A[0] @ B[0], A[1] + A[0] @ B[1]


_IDENT = (np.eye(3), np.zeros(3))


def _placement(doc, el, attrs: dict):
    if "fromto" in attrs and el.tag == "site":
        ft = _get(doc, el, attrs, "fromto", 6)
        d = ft[:3] - ft[3:]                             # MuJoCo's z points from 'to' to 'from'
        z = {"zaxis": " ".join(map(repr, d.tolist()))} if np.abs(d).max() > 0 else {}
        return _orientation(doc, el, z), (ft[:3] + ft[3:]) / 2
    return _orientation(doc, el, attrs), _get(doc, el, attrs, "pos", 3, (0, 0, 0))


# --------------------------------------------------------------------------- public API
def load_mjcf(path_or_text, *, floating: str = "error"):
    """Read an MJCF file (a path) or MJCF text into a :class:`~linkwork.model.Model`.

    ``path_or_text``: a ``str``/``os.PathLike`` file path, or the XML itself (a ``str`` starting with
    ``<``, or ``bytes``; its ``<include>`` files are then looked up from the current folder).
    ``floating``: ``"error"`` (default) refuses free joints, naming them; ``"fixed"`` fixes such a body
    to the world at its pose in the file.  A model with ``<equality>`` connect/weld constraints is
    returned as a :class:`~linkwork.loops.Mechanism` (the tree plus one cut joint per constraint, ``home``
    MuJoCo's qpos0, actuated the hinge/slide joints an ``<actuator>`` drives; set ``mech.actuated`` to change).
    Every problem is a :class:`~linkwork.errors.ModelError` naming the file, line and element.
    """
    if isinstance(path_or_text, bytes) or (isinstance(path_or_text, str)
                                           and path_or_text.lstrip("\ufeff \t\r\n").startswith("<")):
        return parse_mjcf(path_or_text, floating=floating)
    if not isinstance(path_or_text, (str, os.PathLike)):
        raise ModelError(f"load_mjcf expects a file path or MJCF text, got {type(path_or_text).__name__}")
    if not str(os.fspath(path_or_text)).strip():
        raise ModelError("load_mjcf: the path is empty; give an MJCF file's path or its XML text")
    path = Path(path_or_text)
    return parse_mjcf(_read(path, "MJCF file"), floating=floating, source=str(path), folder=path.parent)


def _read(path: Path, what: str) -> bytes:
    try:
        return path.read_bytes()
    except OSError as e:
        raise ModelError(f"cannot read {what} {str(path)!r}: {e.strerror or e}") from None
    except ValueError as e:
        raise ModelError(f"cannot read {what} {str(path)[:200]!r}: {e}") from None


def parse_mjcf(text, *, floating: str = "error", source: str = "<string>", folder=None):
    """Build a Model (or a Mechanism, with equality constraints) from MJCF text (``str`` or ``bytes``).

    ``source`` names the text in messages; ``folder`` is where ``<include file>`` paths start (default:
    the current folder); ``floating`` as in :func:`load_mjcf`.
    """
    if floating not in _FLOATING:
        raise ModelError(f"floating must be one of {_FLOATING}, got {floating!r}")
    if not isinstance(text, (str, bytes)):
        raise ModelError(f"{source}: MJCF text must be str or bytes, got {type(text).__name__}")
    if not text.strip():
        raise ModelError(f"{source}: empty document, expected a <mujoco> element")
    doc = _Doc(source)
    root = _parse_xml(text, source, doc.lines)
    if root.tag != "mujoco":
        raise doc.error(root, "the root element must be <mujoco> (is this an MJCF file?)")
    _expand_includes(doc, root, Path(folder) if folder is not None else Path.cwd())
    for comp in root.findall("compiler"):
        _compiler(doc, comp)
    for d in root.findall("default"):
        _defaults(doc, d)
    builder, info = ModelBuilder(), _Info()
    info.body_names = {el.get("name") for el in root.iter("body") if el.get("name")} | {"ground"}
    for wb in root.findall("worldbody"):
        _world(doc, wb, builder, info, floating)
    model = builder.build()
    eqs = [e for eq in root.findall("equality") for e in eq]
    if not eqs:
        return model
    acts = [a.get("joint") for act in root.findall("actuator") for a in act if a.get("joint") in model.q_names]
    name = root.get("model") or ("mjcf" if source.startswith("<") else Path(source).stem)
    return _mechanism(doc, name, model, eqs, info, tuple(dict.fromkeys(acts)))


class _Info:
    """Running MuJoCo ids (for default names) and what the equality constraints need."""

    def __init__(self):
        self.n_body, self.n_joint, self.n_site = 1, 0, 0
        self.bodies = {"world": "ground"}          # MuJoCo body name -> linkwork body
        self.sites = {}                            # MuJoCo site name -> (linkwork body, (R, p))
        self.q0: dict = {}                         # coordinate -> its value at MuJoCo's qpos0
        self.body_names: set = set()               # every <body name> of the file (a site named so is renamed)
        self.frame_names: set = set()              # the frames made from sites so far


def _expand_includes(doc: _Doc, root, folder: Path) -> None:
    """Replace every ``<include file>`` by the children of that file's ``<mujoco>`` (in place)."""
    base, seen, stack = folder.resolve(), set(), [root]
    while stack:
        el = stack.pop()
        kids = list(el)
        for ch in kids:
            if ch.tag != "include":
                continue
            name = ch.get("file")
            if not name or not name.strip():
                raise doc.error(ch, "missing attribute 'file'")
            path = Path(name)
            if path.is_absolute():
                raise doc.error(ch, f"absolute include path {name!r} refused: give it relative to the main file")
            full = (base / path).resolve()
            if base not in full.parents:
                raise doc.error(ch, f"include {name!r} leaves the main file's folder {str(base)!r}: refused")
            if full in seen or len(seen) >= _MAX_INCLUDES:
                raise doc.error(ch, f"file {name!r} included twice (or more than {_MAX_INCLUDES} includes)")
            seen.add(full)
            if not full.is_file():
                raise doc.error(ch, f"included file {name!r} does not exist (looked for {str(full)!r})")
            shown = name if doc.source.startswith("<") else os.path.join(os.path.dirname(doc.source), name)
            sub = _parse_xml(_read(full, "included file"), shown, doc.lines)
            if sub.tag != "mujoco":
                raise doc.error(sub, "an included file's root element must be <mujoco>")
            pos = list(el).index(ch)
            el.remove(ch)
            for j, s in enumerate(list(sub)):
                el.insert(pos + j, s)
            stack.append(el)                        # look at the inserted elements again (nested includes)
            break
        else:
            stack.extend(kids)


def _compiler(doc: _Doc, el) -> None:
    angle = el.get("angle")
    if angle is not None:
        if angle not in ("degree", "radian"):
            raise doc.error(el, f"angle={angle!r} must be 'degree' or 'radian'")
        doc.unit = math.pi / 180.0 if angle == "degree" else 1.0
    seq = el.get("eulerseq")
    if seq is not None:
        if len(seq) != 3 or any(c not in "xyzXYZ" for c in seq):
            raise doc.error(el, f"eulerseq={seq!r} must be 3 letters of xyzXYZ")
        doc.eulerseq = seq
    if el.get("coordinate", "local") != "local":
        raise doc.error(el, "coordinate='global' is not supported (MuJoCo 3 removed it): use local coordinates")
    if el.get("autolimits") is not None:
        doc.autolimits = el.get("autolimits") == "true"


def _defaults(doc: _Doc, top) -> None:
    """Read a top-level ``<default>`` tree into ``doc.classes`` (class -> parent, attributes per tag)."""
    stack = [(top, None)]
    while stack:
        el, parent = stack.pop()
        name = el.get("class", "main" if parent is None else None)
        if name is None:
            raise doc.error(el, "a nested <default> needs its class attribute")
        if name in doc.classes:
            raise doc.error(el, f"default class {name!r} is defined twice")
        doc.classes[name] = (parent, {ch.tag: dict(ch.attrib) for ch in el if ch.tag != "default"})
        stack.extend((ch, name) for ch in reversed([c for c in el if c.tag == "default"]))


def _attrs(doc: _Doc, el, cls) -> dict:
    """``el``'s attributes over those of its default class chain (its ``class``, else ``cls``)."""
    name = el.get("class", cls)
    if name not in doc.classes:
        if name == "main":
            return dict(el.attrib)
        raise doc.error(el, f"unknown default class {name!r}; classes are {sorted(doc.classes)}")
    chain = []
    while name is not None:
        chain.append(doc.classes[name])
        name = chain[-1][0]
    out: dict = {}
    for _, tags in reversed(chain):
        out.update(tags.get(el.tag, {}))
    if any(k in el.attrib for k in _ORIENT):
        for k in _ORIENT:
            out.pop(k, None)
    out.update(el.attrib)
    return out


# --------------------------------------------------------------------------- bodies
def _items(doc: _Doc, body, cls):
    """The body's direct content in file order, ``<frame>`` elements opened: (element, frame transform, class)."""
    out, stack = [], [(iter(body), _IDENT, cls, True)]
    while stack:
        it, F, c, is_body = stack[-1]
        ch = next(it, None)
        if ch is None:
            stack.pop()
        elif ch.tag == "frame":
            cc = _class(doc, ch, ch.get("childclass", c))
            stack.append((iter(ch), _compose(F, _placement(doc, ch, _attrs(doc, ch, c))), cc, False))
        elif ch.tag in _REFUSED:
            raise doc.error(ch, f"<{ch.tag}> is not supported: {_REFUSED[ch.tag]}")
        elif ch.tag in ("joint", "freejoint") and not is_body:
            raise doc.error(ch, "a joint inside a <frame> is not supported: put it in the body")
        else:
            out.append((ch, F, c))
    return out


def _class(doc: _Doc, el, name: str) -> str:
    """``name``, checked to be a default class (a childclass)."""
    if name != "main" and name not in doc.classes:
        raise doc.error(el, f"unknown default class {name!r}; classes are {sorted(doc.classes)}")
    return name


def _world(doc: _Doc, wb, b: ModelBuilder, info: _Info, floating: str) -> None:
    """Add the bodies under one ``<worldbody>``, parents first, in MuJoCo's (depth-first) id order."""
    stack = [(wb, "ground", "main", None)]
    while stack:
        el, parent, cls, F = stack.pop()
        if el is wb:
            name, cc = "ground", cls
        else:
            cc = _class(doc, el, el.get("childclass", cls))
            name = _body(doc, el, parent, F, cc, b, info, floating)
        kids = []
        for ch, G, c in _items(doc, el, cc):
            if ch.tag == "site":
                _site(doc, ch, name, G, c, b, info)
            elif ch.tag == "body":
                kids.append((ch, name, c, G))
        stack.extend(reversed(kids))


def _body(doc, el, parent, F, cls, b, info, floating) -> str:
    """Add one MuJoCo body (a chain of linkwork bodies if it has several joints); returns its name."""
    name = el.get("name") or f"body{info.n_body}"
    info.n_body += 1
    if name == "ground":
        raise doc.error(el, "a body named 'ground': linkwork reserves that name for the world (body 0); rename it")
    if name in info.bodies:
        raise doc.error(el, f"body name {name!r} is used twice")
    P = _compose(F, _placement(doc, el, el.attrib))
    prims = []                                      # (type, placement, axis, coordinate, limits, q0)
    for j in [ch for ch in el if ch.tag in ("joint", "freejoint")]:
        a = _attrs(doc, j, cls) if j.tag == "joint" else {"type": "free"}
        jname = j.get("name") or f"joint{info.n_joint}"
        info.n_joint += 1
        jt = a.get("type", "hinge")
        if jt == "free":
            if floating == "error":
                raise doc.error(j, "a free joint (6 degrees of freedom, a floating base) is not supported; pass "
                                   "floating='fixed' to fix this body to the world at its pose in the file")
            continue
        if jt not in ("hinge", "slide", "ball"):
            raise doc.error(j, f"unknown joint type {jt!r}; MJCF types are hinge, slide, ball, free")
        pos = _get(doc, j, a, "pos", 3, (0, 0, 0))
        if jt == "ball":
            prims += [("R", _compose(P, (np.eye(3), pos)), np.eye(3)[0], f"{jname}_1", None, 0.0),
                      ("R", _IDENT, np.eye(3)[1], f"{jname}_2", None, 0.0),
                      ("R", _IDENT, np.eye(3)[2], f"{jname}_3", None, 0.0)]
            P = (np.eye(3), -pos)
            continue
        u = _unit(doc, j, _get(doc, j, a, "axis", 3, (0, 0, 1)), "joint axis")
        unit = doc.unit if jt == "hinge" else 1.0
        ref = _get(doc, j, a, "ref", 1, (0,))[0] * unit
        lim = _joint_limits(doc, j, a, unit)
        if jt == "hinge":
            prims.append(("R", _compose(P, (_rot(u, -ref), pos)), u, jname, lim, ref))
            P = (np.eye(3), -pos)
        else:
            prims.append(("P", _compose(P, (np.eye(3), -u * ref)), u, jname, lim, ref))
            P = _IDENT
    try:
        if not prims:
            b.add_body(name, parent, "fixed", xyz=P[1], R=P[0])
        for k, (t, (R, p), u, q, lim, q0) in enumerate(prims):
            last = k == len(prims) - 1
            post = last and np.abs(P[1]).max() > 0
            b.add_body(name if last else f"{name}__{k + 1}", parent, t, xyz=p, R=R, axis=u, q_name=q,
                       limits=lim, post_xyz=P[1] if post else None)
            parent = f"{name}__{k + 1}"
            info.q0[q] = q0
    except ModelError as e:
        raise doc.error(el, str(e)) from None
    info.bodies[name] = name
    return name


def _joint_limits(doc, j, a: dict, unit: float):
    """(lower, upper) as MuJoCo reads ``limited``/``range``/``autolimits``, or None (no limit)."""
    limited = a.get("limited", "auto")
    if limited not in ("true", "false", "auto"):
        raise doc.error(j, f"limited={limited!r} must be true, false or auto")
    if limited == "false" or (limited == "auto" and "range" not in a):
        return None
    if limited == "auto" and not doc.autolimits:
        raise doc.error(j, "joint has a range but no limited attribute, and <compiler autolimits='false'>: give "
                           "limited='true' or 'false' (as MuJoCo asks)")
    r = _get(doc, j, a, "range", 2, (0, 0)) * unit
    if not r[0] < r[1]:
        if limited == "auto":
            return None                                  # MuJoCo: an empty range under autolimits is no limit
        raise doc.error(j, f"range {a.get('range', '0 0')!r}: a limited joint needs lower < upper")
    return (float(r[0]), float(r[1]))


def _site(doc, el, body: str, F, cls, b: ModelBuilder, info: _Info) -> None:
    a = _attrs(doc, el, cls)
    name = el.get("name") or f"site{info.n_site}"
    info.n_site += 1
    R, p = _compose(F, _placement(doc, el, a))
    frame, k = name, 1                 # MuJoCo's sites and bodies are named apart, linkwork's frames and bodies not
    while frame in info.body_names or frame in info.frame_names:
        frame, k = f"{name}_site" + (f"{k}" if k > 1 else ""), k + 1
    try:
        b.add_frame(frame, body, xyz=p, R=R)
    except ModelError as e:
        raise doc.error(el, str(e)) from None
    info.frame_names.add(frame)
    info.sites[name] = (body, (R, p))


# --------------------------------------------------------------------------- equality constraints
def _mechanism(doc: _Doc, name: str, model: Model, eqs: list, info: _Info, actuated: tuple) -> Mechanism:
    """The tree as a Mechanism plus one cut joint per connect/weld (placed from MuJoCo's qpos0); ``home`` is
    qpos0, ``actuated`` the hinge and slide joints that an ``<actuator>`` drives."""
    kin = kinematics(model, np.array([info.q0[n] for n in model.q_names]))
    pose = {n: (kin.R_WB[i], kin.p_WB[i]) for i, n in enumerate(model.names)}
    cuts = []
    for k, e in enumerate(eqs):                            # k: MuJoCo's equality id
        if e.tag in _EQUALITY_REFUSED:
            raise doc.error(e, f"<{e.tag}> equality constraints are not supported (connect and weld are)")
        if e.tag not in ("connect", "weld"):
            raise doc.error(e, f"unknown equality constraint <{e.tag}>")
        if e.get("active", "true") != "false":
            cuts.append((e, e.get("name") or f"{e.tag}{k}", *_cut_ends(doc, e, pose, info)))
    tree = mechanism_from_model(model, name)
    mech = Mechanism(name, actuated=actuated, cut=[c[1] for c in cuts], home=dict(info.q0))
    mech.bodies, mech.joints = list(tree.bodies), list(tree.joints)
    mech.points, mech.point_R = dict(tree.points), dict(tree.point_R)
    for e, jname, (b1, (R1, p1)), (b2, (R2, p2)) in cuts:
        if b2 == "ground":                                 # the ground cannot be a joint's child
            (b1, R1, p1), (b2, R2, p2) = (b2, R2, p2), (b1, R1, p1)
        try:
            mech.add_joint(jname, "spherical" if e.tag == "connect" else "fixed", b1, b2,
                           xyz=p1, R=R1, child_xyz=p2, child_R=R2)
        except ModelError as err:
            raise doc.error(e, str(err)) from None
    return mech


def _cut_ends(doc: _Doc, e, pose: dict, info: _Info):
    """((body1, placement of the cut joint's frame J on it), (body2, placement on it)) of a connect or weld.

    The placements make J's two copies coincide at MuJoCo's qpos0 for a connect (a point, J aligned
    with body1) and a weld without ``relpose``; with sites, J is each site's frame."""
    if e.get("site1") is not None or e.get("site2") is not None:
        ends = []
        for key in ("site1", "site2"):
            if e.get(key) not in info.sites:
                raise doc.error(e, f"{key}={e.get(key)!r} is not a site of this model")
            ends.append(info.sites[e.get(key)])
        if e.tag == "weld":
            return ends[0], ends[1]
        (b1, (_, p1)), (b2, (_, p2)) = ends
        return (b1, (np.eye(3), p1)), (b2, (pose[b2][0].T @ pose[b1][0], p2))
    bodies = []
    for key in ("body1", "body2"):
        bn = e.get(key, "world" if key == "body2" else None)
        if bn not in info.bodies:
            raise doc.error(e, f"{key}={bn!r} is not a body of this model" if bn else "missing attribute 'body1'")
        bodies.append(info.bodies[bn])
    if bodies[0] == bodies[1]:
        raise doc.error(e, "body1 and body2 are the same body")
    (RA, pA), (RB, pB) = pose[bodies[0]], pose[bodies[1]]
    if e.tag == "connect":
        anchor = _get(doc, e, e.attrib, "anchor", 3, (0, 0, 0))
        x = pA + RA @ anchor                               # the anchor at qpos0, in the world
        return (bodies[0], (np.eye(3), anchor)), (bodies[1], (RB.T @ RA, RB.T @ (x - pB)))
    rel = _get(doc, e, e.attrib, "relpose", 7, (0, 1, 0, 0, 0, 0, 0))
    if np.abs(rel[3:]).max() > 0:                          # body2's pose in body1
        T12 = (_quat_R(_unit(doc, e, rel[3:], "relpose quaternion")), rel[:3])
    else:                                                  # MuJoCo's default: the pose at qpos0
        T12 = (RA.T @ RB, RA.T @ (pB - pA))
    return (bodies[0], T12), (bodies[1], _IDENT)
