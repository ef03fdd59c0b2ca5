"""Reading a mechanism file, one function per table of the file.

The tables are read in this order, each with the names the earlier ones made
known (so that an error names the first problem of the file, at its line):

==========================  ====================================  ==========================
table                       method                                makes known
==========================  ====================================  ==========================
``[parameters]``            :meth:`FileReader.read_parameters`    parameter values
``[mechanism]`` (name)      :meth:`FileReader.read_header`        the mechanism's name
``[[body]]``                :meth:`FileReader.read_bodies`        declared bodies (optional)
``[[joint]]``               :meth:`FileReader.read_joints`        joints, coordinates, bodies
``[mechanism]`` ``cut``     :meth:`FileReader.read_cut`           the cut joints
``[[point]]``               :meth:`FileReader.read_points`        named points
``[[constraint]]``          :meth:`FileReader.read_constraints`   distances, driven distances
``[[point_frame]]``         :meth:`FileReader.read_point_frames`  frames through points
``[mechanism]`` (the rest)  :meth:`FileReader.read_inputs`        actuated, output, virtual
``[home]``                  :meth:`FileReader.read_home`          the home guess
==========================  ====================================  ==========================

and :meth:`FileReader.check_tree` last (a spanning tree exists, and the mechanism compiles).
Joint types, their aliases, DOF and expansions come from :mod:`linkwork.joints`.

>>> m = parse_mechanism('[mechanism]\\nname = "p"\\n[[joint]]\\nname = "q"\\ntype = "revolute"\\n'
...                     'parent = "ground"\\nchild = "rod"\\n')
>>> m.joint("q").type, m.actuated
('R', ('q',))
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from ...errors import InputError, ModelError, did_you_mean
from ...joints import JOINTS, JointType, joint_type
from ...loops import Mechanism
from ...mechanisms.catalogue import shipped_mechanisms
from ...so3 import safe_norm
from ..urdf import load_urdf
from .convert import mechanism_from_model
from .lines import MechanismFileError
from .values import ValueReader, hint, show, strip_prefix, tname
from .vocabulary import (CONSTRAINT_KEYS, CONSTRAINT_TYPES, JOINT_KEYS, JOINT_TYPES, MECHANISM_KEYS, MULTI_AXIS,
                         POINT_FRAME_KEYS, POINT_KEYS, SINGLE_DOF, TOP_KEYS, join_words)

__all__ = ["FileReader", "parse_mechanism", "load_mechanism"]

_SPELLINGS = tuple(dict.fromkeys(s for n, j in JOINTS.items() for s in (n, *j.aliases)))
_ALIASES_TEXT = ", ".join(f"{a} = {n}" for n, j in JOINTS.items() for a in j.aliases if a.lower() != n.lower())
_UNIT_TOL = 4 * np.finfo(float).eps     # an axis this close to unit length is kept exactly as written


@dataclasses.dataclass(frozen=True)
class _JointSpec:
    """One checked ``[[joint]]`` table: ``k`` its number in the file (from 1), ``kw`` add_joint's keywords."""

    k: int
    name: str
    type: JointType
    parent: str
    child: str
    kw: dict
    given_axes: list | None


class FileReader(ValueReader):
    """One mechanism file read table by table into a :class:`~linkwork.loops.Mechanism`
    (:meth:`read`); what each table makes known is kept on the reader for the later ones."""

    def read(self) -> Mechanism:
        data = self.parse()
        self.keys((), data, TOP_KEYS, ("mechanism", "joint"))
        self.read_parameters(data)                          # first: everything else may use them
        mt = data["mechanism"]
        name = self.read_header(mt)
        declared = self.read_bodies(data)
        self.read_joints(data)
        bodies = self.check_bodies(declared)
        cut = self.read_cut(mt)
        m = self.build(name, cut)
        self.read_points(data, m, bodies)
        self.read_constraints(data, m)
        self.read_point_frames(data, m)
        act = self.read_inputs(mt, m, bodies, cut)
        self.read_home(data, m)
        self.check_tree(m, cut, act)
        return m

    # ------------------------------------------------------------------ [parameters], [mechanism], [[body]]
    def read_parameters(self, data) -> None:
        raw = data.get("parameters", {})
        if not isinstance(raw, dict):
            raise self.err(("parameters",), f"must be a table, got {tname(raw)}")
        self.params = self.parameters(raw)

    def read_header(self, mt) -> str:
        """The ``[mechanism]`` table's keys, and its name."""
        self.keys(("mechanism",), mt, MECHANISM_KEYS, ("name",))
        return self.string(("mechanism", "name"), mt["name"])

    def read_bodies(self, data) -> dict | None:
        """``[[body]]`` declarations (optional): body name -> its table's number; None if there are none."""
        if "body" not in data:
            return None
        declared: dict = {}
        for k, bt in enumerate(self.array_of_tables(data, "body"), start=1):
            path = ("body", k)
            self.keys(path, bt, ("name",), ("name",))
            bn = self.string(path + ("name",), bt["name"], "a body name")
            if bn == "ground":
                raise self.err(path + ("name",), "'ground' is implicit; do not declare it")
            if bn in declared:
                raise self.err(path + ("name",), f"body {bn!r} is declared twice (first as body[{declared[bn]}])")
            declared[bn] = k
        return declared

    # ------------------------------------------------------------------ [[joint]]
    def read_joints(self, data) -> None:
        """Every ``[[joint]]`` table; sets ``specs``, ``types`` (name -> JointType) and ``coords``
        (coordinate name -> the number of its joint's table)."""
        tables = self.array_of_tables(data, "joint")
        if not tables:
            raise self.err(("joint",), "a mechanism needs at least one [[joint]]")
        self.specs, self.types, self.coords = [], {}, {}
        seen: dict = {}
        for k, jt in enumerate(tables, start=1):
            s = self.read_joint(k, jt, seen)
            for c in s.type.coordinate_names(s.name):
                if c in self.coords:
                    raise self.err(("joint", k, "name"), f"coordinate name {c!r} is also used by "
                                   f"joint[{self.coords[c]}] (composite joints name theirs <joint>_1, <joint>_2, …)")
                self.coords[c] = k
            self.specs.append(s)
            self.types[s.name] = s.type

    def read_joint(self, k: int, jt, seen: dict) -> _JointSpec:
        """One ``[[joint]]`` table (``seen``: joint names so far -> their table's number)."""
        path = ("joint", k)
        self.keys(path, jt, JOINT_KEYS, ("name", "type", "parent", "child"))
        jn = self.string(path + ("name",), jt["name"], "a joint name")
        if jn in seen:
            raise self.err(path + ("name",), f"duplicate joint name {jn!r} (first defined in joint[{seen[jn]}])")
        seen[jn] = k
        typ = self.joint_type_of(path + ("type",), jt["type"])
        parent = self.string(path + ("parent",), jt["parent"], "a body name")
        child = self.string(path + ("child",), jt["child"], "a body name")
        if child == "ground":
            raise self.err(path + ("child",), "the ground cannot be a joint's child; swap parent and child")
        if parent == child:
            raise self.err(path + ("child",), f"parent and child are the same body {parent!r}")
        kw = {}
        for key in ("xyz", "child_xyz"):
            if key in jt:
                kw[key] = self.vector(path + (key,), jt[key])
        for kR, kr in (("R", "rpy"), ("child_R", "child_rpy")):
            R = self.rotation(path, jt, kR, kr)
            if R is not None:
                kw[kR] = R
        given_axes = self.joint_axes(path, jt, typ, kw)
        if "limits" in jt:
            kw["limits"] = self.joint_limits(path + ("limits",), jt["limits"], typ)
        return _JointSpec(k, jn, typ, parent, child, kw, given_axes)

    def joint_type_of(self, path, tp) -> JointType:
        """The joint type named by ``tp`` (a name or an alias of :data:`linkwork.joints.JOINTS`, any case)."""
        if not isinstance(tp, str):
            raise self.err(path, f"expected a joint type (text), got {tname(tp)} {show(tp)}")
        try:
            return joint_type(tp)
        except ModelError:
            raise self.err(path, f"unknown joint type {tp!r}{did_you_mean(tp, _SPELLINGS)} (known: {', '.join(JOINT_TYPES)}; "
                                 f"also {_ALIASES_TEXT})") from None

    def joint_axes(self, path, jt, typ: JointType, kw: dict):
        """``axes`` (spherical, universal: one per part) or ``axis`` (the others) into ``kw``; the
        directions as given (None: the default ones)."""
        given = None
        if typ.name in MULTI_AXIS:
            if "axis" in jt:
                raise self.err(path + ("axis",), f"a {typ.name} joint takes 'axes' (a list of {typ.dof} "
                                                 "directions), not 'axis'")
            if "axes" in jt:
                v = jt["axes"]
                if not isinstance(v, list) or len(v) != typ.dof:
                    raise self.err(path + ("axes",), f"a {typ.name} joint takes {typ.dof} axes, got {show(v)}")
                given = kw["axes"] = [self.vector(path + ("axes",), a) for a in v]
        else:
            if "axes" in jt:
                raise self.err(path + ("axes",), f"'axes' is for {join_words(MULTI_AXIS)} joints; a {typ.name} "
                                                 "joint takes 'axis'")
            if "axis" in jt:
                given = [self.vector(path + ("axis",), jt["axis"])]
                kw["axis"] = given[0]
        for a in given or ():
            if float(safe_norm(a)) < 1e-12:
                raise self.err(path + ("axes" if "axes" in jt else "axis",),
                               f"joint axis {a.tolist()} is zero; give a non-zero direction")
        return given

    def joint_limits(self, path, v, typ: JointType) -> tuple:
        if typ.name not in SINGLE_DOF:
            raise self.err(path, f"limits apply to {join_words(SINGLE_DOF)} joints only, not to a {typ.name} joint")
        if not isinstance(v, list) or len(v) != 2:
            raise self.err(path, f"expected [lower, upper], got {show(v)}")
        lo, hi = (self.number(path, x, allow_inf=True) for x in v)
        if not lo <= hi:
            raise self.err(path, f"lower limit {lo!r} is above upper limit {hi!r}")
        return (lo, hi)

    def check_bodies(self, declared: dict | None) -> list:
        """Every joint's bodies exist (declared, if ``[[body]]`` tables are given; a parent is the ground or
        some joint's child); the bodies, ground first, in the order the joints name them."""
        specs = self.specs
        children = {s.child for s in specs}
        known = ["ground"] + list(dict.fromkeys(b for s in specs for b in (s.parent, s.child)))
        if declared is not None:
            for s in specs:
                for key, b in (("parent", s.parent), ("child", s.child)):
                    if b != "ground" and b not in declared:
                        raise self.err(("joint", s.k, key), f"body {b!r} is not declared in a [[body]] table"
                                       + hint(b, declared))
            for bn, k in declared.items():
                if bn not in known:
                    raise self.err(("body", k, "name"), f"body {bn!r} is declared but no joint uses it")
        for s in specs:
            if s.parent != "ground" and s.parent not in children:
                there = [b for b in known if b in children or b == "ground"]
                raise self.err(("joint", s.k, "parent"), f"parent body {s.parent!r} does not exist: it is not the "
                               "ground and no joint has it as its child" + hint(s.parent, there))
        return ["ground"] + sorted(children, key=known.index)

    def read_cut(self, mt) -> list:
        cut = self.strings(("mechanism", "cut"), mt["cut"]) if "cut" in mt else []
        for c in cut:
            if c not in self.types:
                raise self.unknown_name(("mechanism", "cut"), "cut joint", c, list(self.types))
        return cut

    def build(self, name: str, cut: list) -> Mechanism:
        """The Mechanism with the joints; an axis given at unit length (to 4 ulp) is kept exactly as written."""
        m = Mechanism(name, cut=cut)
        for s in self.specs:
            try:
                m.add_joint(s.name, s.type.name, s.parent, s.child, **s.kw)
            except ModelError as e:
                raise self.err(("joint", s.k), strip_prefix(str(e), f"joint {s.name!r}: ")) from None
            if s.given_axes is not None:
                j = m.joints[-1]
                given = s.given_axes * (len(j.axes) // len(s.given_axes))     # one axis for all parts
                keep = tuple(np.array(a) if abs(float(safe_norm(a)) - 1.0) <= _UNIT_TOL else b
                             for a, b in zip(given, j.axes))
                if any(a is not b for a, b in zip(keep, j.axes)):
                    m.joints[-1] = dataclasses.replace(j, axes=keep)
        return m

    # ------------------------------------------------------------------ [[point]], [[constraint]], [[point_frame]]
    def read_points(self, data, m: Mechanism, bodies: list) -> None:
        for k, pt in enumerate(self.array_of_tables(data, "point"), start=1):
            path = ("point", k)
            self.keys(path, pt, POINT_KEYS, ("name", "body"))
            pn = self.string(path + ("name",), pt["name"], "a point name")
            body = self.string(path + ("body",), pt["body"], "a body name")
            if body not in bodies:
                raise self.err(path + ("body",), f"body {body!r} does not exist" + hint(body, bodies))
            if pn in m.points:
                raise self.err(path + ("name",), f"duplicate point name {pn!r}")
            if pn in m.bodies:
                raise self.err(path + ("name",), f"point name {pn!r} is also a body's name")
            xyz = self.vector(path + ("xyz",), pt["xyz"]) if "xyz" in pt else np.zeros(3)
            R = self.rotation(path, pt, "R", "rpy")
            try:
                m.add_point(pn, body, xyz, R=R)
            except ModelError as e:
                raise self.err(path, strip_prefix(str(e), f"point {pn!r}: ")) from None

    def read_constraints(self, data, m: Mechanism) -> None:
        for k, ct in enumerate(self.array_of_tables(data, "constraint"), start=1):
            self.read_constraint(("constraint", k), ct, m)

    def read_constraint(self, path, ct, m: Mechanism) -> None:
        """One ``[[constraint]]``: a distance between two points, or a driven distance (``actuated = true``)."""
        if "type" not in ct:
            self.keys(path, ct, ("type",), ("type",))
        tp = ct["type"]
        if not isinstance(tp, str) or tp not in CONSTRAINT_TYPES:
            raise self.err(path + ("type",), f"unknown constraint type {show(tp)}"
                           + (hint(tp, CONSTRAINT_TYPES) if isinstance(tp, str) else "")
                           + f" (known: {', '.join(CONSTRAINT_TYPES)})")
        driven = ct.get("actuated", False)
        if not isinstance(driven, bool):
            raise self.err(path + ("actuated",), f"expected true or false, got {show(driven)}")
        self.keys(path, ct, CONSTRAINT_KEYS[tp], ("points", "name") if driven else ("points", "distance"),
                  f"a driven {tp} constraint" if driven else f"a {tp} constraint")
        pts = self.strings(path + ("points",), ct["points"])
        if len(pts) != 2:
            raise self.err(path + ("points",), f"a distance constraint joins 2 points, got {len(pts)}")
        for p in pts:
            if p not in m.points:
                raise self.err(path + ("points",), f"point {p!r} does not exist" + hint(p, m.points))
        dist = self.number(path + ("distance",), ct["distance"]) if "distance" in ct else None
        if dist is not None and dist < 0:
            raise self.err(path + ("distance",), f"a distance must not be negative, got {dist!r}")
        label = self.string(path + ("name",), ct["name"], "a name") if "name" in ct else None
        if driven and (label in self.types or label in self.coords):
            raise self.err(path + ("name",), f"{label!r} is already a joint or coordinate name")
        try:
            m.add_distance(pts[0], pts[1], dist, name=label, actuated=driven)
        except ModelError as e:
            raise self.err(path, str(e)) from None

    def read_point_frames(self, data, m: Mechanism) -> None:
        for k, ft in enumerate(self.array_of_tables(data, "point_frame"), start=1):
            path = ("point_frame", k)
            self.keys(path, ft, POINT_FRAME_KEYS, ("name", "points"))
            fn = self.string(path + ("name",), ft["name"], "a frame name")
            if fn in m.point_frames or fn in m.points or fn in m.bodies:
                raise self.err(path + ("name",), f"name {fn!r} is already used by a point frame, point or body")
            pts = self.strings(path + ("points",), ft["points"])
            if len(pts) < 3:
                raise self.err(path + ("points",), f"a point frame needs at least 3 points, got {len(pts)}")
            for p in pts:
                if p not in m.points:
                    raise self.err(path + ("points",), f"point {p!r} does not exist" + hint(p, m.points))
            xi = ft.get("x_point", 0)
            if isinstance(xi, bool) or not isinstance(xi, int) or not -len(pts) <= xi < len(pts):
                raise self.err(path + ("x_point",), f"expected an index into points (0 … {len(pts) - 1}, or "
                                                    f"negative from the end), got {show(xi)}")
            sense = ft.get("x_sense", "outward")
            if sense not in ("outward", "inward"):
                raise self.err(path + ("x_sense",), f"expected 'outward' or 'inward', got {show(sense)}")
            m.add_point_frame(fn, pts, xi, sense)

    # ------------------------------------------------------------------ [mechanism] inputs and outputs, [home]
    def read_inputs(self, mt, m: Mechanism, bodies: list, cut: list) -> list:
        """``actuated`` (default: every R/P joint of a tree, and the driven distances), ``output``,
        ``output_coords`` and ``virtual`` of ``[mechanism]``; returns the actuated names."""
        types, jnames = self.types, list(self.types)
        if "actuated" in mt:
            act = self.strings(("mechanism", "actuated"), mt["actuated"])
            for a in act:
                if a in m.driven_distances:
                    continue
                if a not in types:
                    raise self.unknown_name(("mechanism", "actuated"), "actuated joint", a, jnames)
                if types[a].name not in SINGLE_DOF:
                    raise self.err(("mechanism", "actuated"), f"joint {a!r} is a {types[a].name} joint; only "
                                   f"{join_words(SINGLE_DOF)} joints can be actuated")
                if a in cut:
                    raise self.err(("mechanism", "actuated"), f"joint {a!r} is both actuated and cut; actuated "
                                                              "joints stay in the spanning tree")
        else:
            tree_like = len(self.specs) == len(bodies) - 1 and not m.distances
            act = [s.name for s in self.specs if s.type.name in SINGLE_DOF] if tree_like else []
            act += [d for d in m.driven_distances if d not in act]
        m.actuated = act
        if "output" in mt:
            m.output = self.string(("mechanism", "output"), mt["output"])
        if "output_coords" in mt:
            oc = self.strings(("mechanism", "output_coords"), mt["output_coords"])
            for c in oc:
                if c not in self.coords:
                    raise self.unknown_name(("mechanism", "output_coords"), "coordinate", c, self.coords)
            m.output_coords = tuple(oc)
        if "virtual" in mt:
            virt = self.strings(("mechanism", "virtual"), mt["virtual"])
            for v in virt:
                if v not in types:
                    raise self.unknown_name(("mechanism", "virtual"), "joint", v, jnames)
            m.virtual_joints = set(virt)
        return act

    def read_home(self, data, m: Mechanism) -> None:
        """``[home]``: a number per single-DOF joint, coordinate or driven distance, a list per composite joint."""
        home = data.get("home", {})
        if not isinstance(home, dict):
            raise self.err(("home",), f"must be a table, got {tname(home)}")
        hv = {}
        for key, v in home.items():
            path = ("home", key)
            if key in self.types:
                dof = self.types[key].dof
                if dof == 0:
                    raise self.err(path, f"joint {key!r} is fixed: it has no coordinate")
                hv[key] = self.number(path, v) if dof == 1 else self.vector(path, v, dof)
            elif key in self.coords or key in m.driven_distances:
                hv[key] = self.number(path, v)
            else:
                raise self.unknown_name(path, "joint", key, list(self.types) + list(self.coords)
                                        + list(m.driven_distances))
        m.home = hv

    # ------------------------------------------------------------------ the spanning tree
    def _unreached(self, m: Mechanism, excluded) -> list:
        """Bodies not reached from the ground along joints parent -> child, leaving out ``excluded`` joints."""
        seen = {"ground"}
        grow = True
        while grow:
            grow = False
            for s in self.specs:
                if s.name not in excluded and s.parent in seen and s.child not in seen:
                    seen.add(s.child)
                    grow = True
        return [b for b in m.bodies if b not in seen]

    def check_tree(self, m: Mechanism, cut: list, act: list) -> None:
        """A spanning tree must exist: every body reachable without the cut joints, and no loop of
        actuated joints; then the mechanism must compile."""
        lost = self._unreached(m, set(cut))
        if lost:
            if cut and not self._unreached(m, set()):
                raise self.err(("mechanism", "cut"), f"no spanning tree: with the joints {cut} cut, bodies {lost} "
                               "cannot be reached from the ground; cut fewer joints (one per loop)")
            k = next(s.k for s in self.specs if s.child in lost)
            raise self.err(("joint", k), f"no spanning tree: bodies {lost} cannot be reached from the ground "
                           "along joints parent -> child; connect them to the ground, or swap a joint's parent and child")
        root = {b: b for b in m.bodies}          # union-find over the actuated joints

        def find(b):
            while root[b] != b:
                root[b] = root[root[b]]
                b = root[b]
            return b

        for s in self.specs:
            if s.name in act:
                a, b = find(s.parent), find(s.child)
                if a == b:
                    raise self.err(("mechanism", "actuated"), f"no cut possible: a loop closes through actuated "
                                   f"joints only (joint {s.name!r} closes it); every loop needs a passive joint to cut")
                root[a] = b
        try:
            m.compile()
        except (ModelError, InputError) as e:
            raise self.err(("mechanism",), str(e)) from None


# ============================================================================ entry points
def parse_mechanism(text: str, filename: str = "<string>") -> Mechanism:
    """A :class:`~linkwork.loops.Mechanism` from mechanism-file text (TOML); ``filename`` names it in errors.

    >>> parse_mechanism('[mechanism]\\nname = "m"\\n[[joint]]\\nname = "d"\\ntype = "P"\\n'
    ...                 'parent = "ground"\\nchild = "slider"\\naxis = [1, 0, 0]\\n').joint("d").axes[0].tolist()
    [1.0, 0.0, 0.0]
    """
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as e:
            raise MechanismFileError(filename, f"not UTF-8 text ({e.reason} at byte {e.start})") from None
    if not isinstance(text, str):
        raise MechanismFileError(filename, f"mechanism text must be str, got {type(text).__name__}")
    return FileReader(text, filename).read()


def load_mechanism(source) -> Mechanism:
    """Read a mechanism: a ``.toml`` mechanism file, a ``.urdf`` robot (one joint per link, see
    :func:`mechanism_from_model`), or the bare name of a shipped file (``"three_rps"``; see
    :func:`~linkwork.mechanisms.catalogue.shipped_mechanisms`).  Errors are :class:`MechanismFileError`
    naming file, line and key.

    >>> load_mechanism("four_bar").actuated
    ('theta2',)
    """
    if not isinstance(source, (str, os.PathLike)):
        raise MechanismFileError(repr(source), f"expected a file path or a shipped mechanism's name, "
                                               f"got {type(source).__name__}")
    text = os.fspath(source)
    path = Path(text)
    if not path.exists() and path.parent == Path(".") and path.suffix in ("", ".toml"):
        shipped = shipped_mechanisms()
        if path.stem not in shipped:
            names = sorted(shipped)
            raise MechanismFileError(text, "no such file, and no shipped mechanism of that name"
                                     + hint(path.stem, names) + f" (shipped: {', '.join(names)})")
        path = shipped[path.stem]
        text = str(path)
    if path.is_dir():
        raise MechanismFileError(text, "is a directory, not a mechanism file")
    if path.suffix.lower() == ".urdf":
        return mechanism_from_model(load_urdf(path), name=path.stem)
    if path.suffix.lower() not in ("", ".toml"):
        raise MechanismFileError(text, f"unknown file type {path.suffix!r}: give a .toml mechanism file or a .urdf")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise MechanismFileError(text, f"cannot read: {e.strerror or e}") from None
    return parse_mechanism(data, filename=text)
