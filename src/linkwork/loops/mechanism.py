"""The joint graph of a closed-loop mechanism: a builder and the frozen description it produces.

A :class:`Mechanism` is a set of bodies joined by joints that may form loops; each
joint names its parent and child body and its frame's placement on **both**
(``xyz``/``R`` on the parent, ``child_xyz``/``child_R`` on the child), so that a
joint between two bodies already connected closes a loop.  Named points, distance
constraints (the lecture's SS pair |S_a − S_b| = k) and driven distances (a UPS leg
reduced to its length, an input) complete the description.

The builder is mutable; :meth:`Mechanism.freeze` takes an immutable snapshot, a
:class:`MechanismSpec`, whose ``key`` is the value of everything in it.  Compiling
(:meth:`Mechanism.compile`: the spanning tree, the cut constraints and the
actuated/passive partition, :mod:`linkwork.loops.loopmodel`) is memoised explicitly
on ``(spec.key, actuated)``: editing the builder changes the key, so nothing is
cleared by hand and a stale compilation can never be returned.  Joints, points and
limits are checked by the model's own validators (:mod:`linkwork.model`), the joint
types come from the joint room (:mod:`linkwork.joints`).

>>> m = Mechanism("pendulum pair", actuated=["a"])
>>> _ = m.add_joint("a", "R", "ground", "arm").add_joint("b", "revolute", "arm", "tip", xyz=(1, 0, 0))
>>> spec = m.freeze()
>>> [j.type for j in spec.joints], spec.actuated
(['R', 'R'], ('a',))
>>> m.compile() is m.compile()                      # memoised on the snapshot
True
>>> _ = m.add_point("end", "tip", (0.5, 0, 0))
>>> m.freeze().key == spec.key                      # an edit is a new snapshot
False
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from .. import backend as bk
from ..errors import InputError, ModelError
from ..joints import JOINTS, joint_type
from ..model import check_limits, check_rotation, check_unit_axis, check_vector
from .loopmodel import LoopModel, is_identity_placement, loop_model

__all__ = ["Mechanism", "MechanismJoint", "MechanismSpec", "value_key"]

#: how many compiled actuated sets a builder keeps (the latest ones)
MEMO_SIZE = 8


def _readonly(a) -> np.ndarray:
    """A read-only copy of ``a`` (``a`` itself when it already is a read-only array)."""
    if isinstance(a, np.ndarray) and not a.flags.writeable:
        return a
    a = np.array(a, dtype=a.dtype if isinstance(a, np.ndarray) else None, copy=True)
    a.setflags(write=False)
    return a


def value_key(x):
    """A hashable value of ``x`` (arrays, mappings, sequences, sets, numbers, SymPy): equal values, equal keys.

    >>> value_key({"a": np.zeros(2), "b": (1, "x")})
    (('a', ((2,), (0.0, 0.0))), ('b', (1, 'x')))
    """
    if x is None or isinstance(x, (str, int, float)):
        return x
    if isinstance(x, np.ndarray):
        return x.shape, tuple(x.ravel().tolist())
    if isinstance(x, (list, tuple)):
        return tuple(value_key(v) for v in x)
    if isinstance(x, (dict, MappingProxyType, Mapping)):
        return tuple((k, value_key(v)) for k, v in x.items())
    if isinstance(x, (set, frozenset)):
        return tuple(sorted(x, key=repr))
    return x


@dataclass(frozen=True, eq=False)
class MechanismJoint:
    """One joint of the graph: frame J placed on the parent (R_PJ, p_PJ) and on the child (R_CJ, p_CJ).

    ``axes``: the unit axes (in J) of its single-DOF motions (R/P: one; a composite joint: its
    parts'); ``limits``: (lower, upper) of an R or P joint's coordinate, or None.
    """

    name: str
    type: str
    parent: str
    child: str
    R_PJ: np.ndarray
    p_PJ: np.ndarray
    R_CJ: np.ndarray
    p_CJ: np.ndarray
    axes: tuple
    limits: tuple | None = None
    #: the joint's value (see :func:`value_key`), made once with the joint (None: computed when asked)
    value: tuple | None = field(default=None, repr=False)

    @classmethod
    def make(cls, *fields) -> "MechanismJoint":
        """A joint from its fields, with its ``value`` key."""
        j = cls(*fields)
        return cls(*fields, value=j.key)

    @property
    def dof(self) -> int:
        """Degrees of freedom (the joint room's ``JOINTS[type].dof``)."""
        return JOINTS[self.type].dof

    @property
    def coord_names(self) -> tuple:
        """Its coordinates' names: ``name`` (R, P), ``name_1 … name_dof`` (composite), none (fixed)."""
        return JOINTS[self.type].coordinate_names(self.name)

    @property
    def key(self) -> tuple:
        """The joint's value (see :func:`value_key`): equal joints have equal keys."""
        if self.value is not None:
            return self.value
        return (self.name, self.type, self.parent, self.child) + tuple(
            value_key(x) for x in (self.R_PJ, self.p_PJ, self.R_CJ, self.p_CJ, self.axes, self.limits))


def _axes(jt: str, axis, axes, where: str) -> tuple:
    """The unit axes of a joint of type ``jt`` (composite defaults from the joint room)."""
    parts = JOINTS[jt].parts
    if JOINTS[jt].is_composite:
        if jt == "cylindrical":
            ax = (axis if axis is not None else (0, 0, 1),) * 2
        else:
            ax = tuple(axes) if axes is not None else tuple(p.axis for p in parts)
        if len(ax) != JOINTS[jt].dof:
            raise ModelError(f"{where}: a {jt} joint takes {JOINTS[jt].dof} axes, got {len(ax)}")
    else:
        ax = (axis if axis is not None else (0, 0, 1),)
    return tuple(_readonly(check_unit_axis(a, where)) for a in ax)


def _joint_limits(jt: str, limits, where: str):
    if limits is None:
        return None
    if jt not in ("R", "P"):
        raise ModelError(f"{where}: limits apply to R and P joints only, not to a {jt} joint")
    return check_limits(limits, where)


class _Lookups:
    """The look-ups that a mechanism and its frozen snapshot share (both have ``joints``, ``points``,
    ``point_R``)."""

    def joint(self, name: str) -> MechanismJoint:
        """The joint called ``name``."""
        for j in self.joints:
            if j.name == name:
                return j
        raise InputError(f"no joint named {name!r}; joints are {[j.name for j in self.joints]}")

    def point_rotation(self, name: str) -> np.ndarray:
        """R_BF of a named point's frame in its body's frame (identity unless the point was oriented)."""
        if name not in self.points:
            raise InputError(f"no point named {name!r}; points are {list(self.points)}")
        R = self.point_R.get(name)
        return np.eye(3) if R is None else R


@dataclass(frozen=True, eq=False)
class MechanismSpec(_Lookups):
    """A frozen description of a mechanism (:meth:`Mechanism.freeze`); the same attributes as the builder.

    ``key`` is the value of the whole description (hashable; equal descriptions have equal
    keys): the memo of :meth:`compile` is keyed on it.
    """

    name: str
    bodies: tuple
    joints: tuple
    points: Mapping
    point_R: Mapping
    distances: tuple
    driven_distances: Mapping
    point_frames: Mapping
    home: Mapping
    virtual_joints: frozenset
    output: str | None
    output_coords: tuple | None
    actuated: tuple
    cut: tuple
    key: tuple

    def compile(self, actuated: Sequence[str] | None = None) -> LoopModel:
        """The compiled mechanism for ``actuated`` (default: the declared set), memoised on (key, actuated)."""
        return loop_model(self, self.actuated if actuated is None else tuple(actuated))


class Mechanism(_Lookups):
    """Bodies and joints forming a graph that may contain loops (the ground is ``"ground"``).

    Build it with :meth:`add_joint` (bodies are created by naming them),
    :meth:`add_point`, :meth:`add_distance` and :meth:`add_point_frame`; name the
    actuated joints with ``actuated=`` (or :attr:`actuated`) and optionally the
    joints to cut with ``cut=``.  ``home`` maps joint names to a guess used when
    :func:`~linkwork.loops.solve` gets none (it selects the assembly mode).

    A *driven distance* (``add_distance(a, b, name="l1", actuated=True)``) is an SS
    pair whose length l is an input, |p_a − p_b|² − l² = 0 — a UPS/SPS leg without
    its joints: ``l1`` is then named in ``actuated`` and given to ``solve``,
    ``follow`` and ``motion`` like an actuated joint.

    >>> m = Mechanism("crank").add_joint("theta", "R", "ground", "crank")
    >>> m.joint("theta").coord_names, m.compile([]).tree.nq
    (('theta',), 1)
    """

    def __init__(self, name: str = "mechanism", actuated: Sequence[str] = (), cut: Sequence[str] = (),
                 home: Mapping | None = None):
        self.name = name
        self.bodies: list[str] = ["ground"]
        self.joints: list[MechanismJoint] = []
        self.points: dict[str, tuple[str, np.ndarray]] = {}
        #: orientations R_BF of the named points whose frame is not aligned with their body's
        #: (absent: identity); see :meth:`point_rotation`
        self.point_R: dict[str, np.ndarray] = {}
        self.distances: list[tuple[str, str, object, str]] = []
        self.driven_distances: dict[str, tuple[str, str]] = {}
        self.point_frames: dict[str, tuple[tuple, int, str]] = {}
        self.home: dict = dict(home or {})
        #: joints that only carry a body's pose (a virtual free chain): pictures do not draw them
        self.virtual_joints: set = set()
        self.output: str | None = None
        self.output_coords: tuple | None = None   # passive coordinates that are the output (singularity kinds)
        self._actuated: tuple = ()
        self._cut: tuple = tuple(cut)
        #: the explicit memo of :meth:`compile`: (snapshot key, actuated) -> LoopModel
        self._compiled: dict = {}
        self.actuated = actuated

    def __getstate__(self):
        """A mechanism pickles without its memo of compiled closures: each process compiles its own, from the
        same description, to the same numbers (so a sweep's workers get only the description)."""
        state = self.__dict__.copy()
        state["_compiled"] = {}
        return state

    @property
    def memo_size(self) -> int:
        """How many compiled closures (:meth:`compile` results) this mechanism holds."""
        return len(self._compiled)

    # ------------------------------------------------------------------ state
    @property
    def actuated(self) -> tuple:
        """Names of the actuated inputs: single-DOF R or P joints, and driven distances."""
        return self._actuated

    @actuated.setter
    def actuated(self, names):
        names = (names,) if isinstance(names, str) else tuple(names)
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"actuated joints named more than once: {dup}")
        self._actuated = names

    @property
    def cut(self) -> tuple:
        """Joints the spanning tree must not take (they become constraints)."""
        return self._cut

    # ------------------------------------------------------------------ building
    def _check_new_joint(self, name, parent, child, where):
        if not isinstance(name, str) or not name:
            raise ModelError(f"joint name must be a non-empty string, got {name!r}")
        if any(j.name == name for j in self.joints):
            raise ModelError(f"{where}: a joint with this name already exists")
        if name in self.driven_distances:
            raise ModelError(f"{where}: a driven distance with this name already exists")
        if child == "ground":
            raise ModelError(f"{where}: the ground cannot be a joint's child; swap parent and child")
        if parent == child:
            raise ModelError(f"{where}: parent and child are the same body {parent!r}")

    def add_joint(self, name: str, type: str, parent: str, child: str, *, xyz=(0, 0, 0), R=None, rpy=None,
                  child_xyz=(0, 0, 0), child_R=None, child_rpy=None, axis=None, axes=None,
                  limits=None) -> "Mechanism":
        """Join ``child`` to ``parent`` by a joint frame J placed on both bodies.

        ``xyz``/``R`` place J on the parent, ``child_xyz``/``child_R`` on the child;
        the joint moves J_child relative to J_parent about/along ``axis`` (in J,
        default z) — or ``axes`` for a composite joint (spherical: x, y, z;
        universal: x, y; cylindrical: ``axis`` for both).  ``limits=(lo, hi)`` bounds an R or P
        joint's coordinate (rad or m; the tree model's ``q_limits``).  Returns ``self``.
        """
        where = f"joint {name!r}"
        self._check_new_joint(name, parent, child, where)
        jt = joint_type(type, where).name
        if jt == "H":
            raise ModelError(f"{where}: a helical joint cannot be part of a closed-loop mechanism (its closure is "
                             "not polynomial in (cos θ, sin θ), and neither the cut rows nor the solvers take it); "
                             "use it in a tree: ModelBuilder.add_body(..., joint='helical', pitch=h) or lw.from_poe")
        ax = _axes(jt, axis, axes, where)
        clash = [c for c in JOINTS[jt].coordinate_names(name) if JOINTS[jt].is_composite and c in self.driven_distances]
        if clash:
            raise ModelError(f"{where}: its coordinate {clash[0]!r} has the name of a driven distance")
        lim = _joint_limits(jt, limits, where)
        joint = MechanismJoint.make(name, jt, parent, child, _readonly(check_rotation(R, rpy, where)),
                               _readonly(check_vector(xyz, where)),
                               _readonly(check_rotation(child_R, child_rpy, where + " (child)")),
                               _readonly(check_vector(child_xyz, where + " (child)")), ax, lim)
        for b in (parent, child):
            if b not in self.bodies:
                self.bodies.append(b)
        self.joints.append(joint)
        return self

    def add_point(self, name: str, body: str, xyz, *, R=None, rpy=None) -> "Mechanism":
        """Name a point fixed on ``body`` at ``xyz`` (body frame) — a named frame F if it has an orientation.

        ``R`` (3×3, R_BF: columns = F's axes in the body frame; orthonormal, det +1) or
        ``rpy`` (roll, pitch, yaw: R = R_z(yaw) R_y(pitch) R_x(roll)) orient the point's
        frame F on the body; give one or neither (identity).  The compiled tree model names
        the point as a frame (R_BF, p_BF), so :func:`linkwork.points.frame_kinematics` of it
        gives F's orientation and its motion expressed in F.  ``points[name]`` stays
        ``(body, xyz)``; a non-identity orientation is kept in :attr:`point_R`
        (:meth:`point_rotation` gives it, identity included).  Returns ``self``.
        """
        where = f"point {name!r}"
        if name in self.points or name in self.bodies:
            raise ModelError(f"a point or body named {name!r} already exists")
        xyz = _readonly(check_vector(xyz, where))
        Rm = check_rotation(R, rpy, where)
        self.points[name] = (body, xyz)
        if not is_identity_placement(Rm, np.zeros(3)):
            self.point_R[name] = _readonly(Rm)
        return self

    def add_distance(self, point_a: str, point_b: str, distance=None, name: str | None = None, *,
                     actuated: bool = False) -> "Mechanism":
        """The SS-pair constraint |p_a − p_b|² − distance² = 0 between two named points.

        ``actuated=True`` makes it a *driven distance* — the lecture's SS/UPS leg
        |S_i − B_i| = l_i with the length l_i an input: ``name`` (required) is then the
        length's coordinate, appended to :attr:`actuated` and given to ``solve``,
        ``follow`` and ``motion`` like an actuated joint (Φ_a = ∂Φ/∂l = −2l);
        ``distance``, if given, is its home value.  Compiled, the length is a
        coordinate of the spanning tree: a virtual prismatic joint from the ground
        (body ``|name|``, along z) whose displacement is l, so that the row
        |p_a − p_b|² − |p_L|² is again made of kinematic vectors.  A driven distance
        left out of ``actuated`` (``compile(actuated=...)``) is a passive length.
        """
        for p in (point_a, point_b):
            if p not in self.points:
                raise ModelError(f"distance constraint: no point named {p!r}; add it with add_point")
        if not actuated:
            if distance is None:
                raise ModelError(f"distance constraint {point_a!r}-{point_b!r}: give the distance "
                                 "(or actuated=True and a name for a driven distance)")
            self.distances.append((point_a, point_b, distance, name or f"|{point_a}-{point_b}|"))
            return self
        self._check_driven(point_a, point_b, distance, name)
        if distance is not None:
            self.home[name] = float(distance)
        self.driven_distances[name] = (point_a, point_b)
        if name not in self._actuated:
            self._actuated = self._actuated + (name,)
        return self

    def _check_driven(self, point_a, point_b, distance, name):
        where = f"driven distance {name!r}"
        if not isinstance(name, str) or not name:
            raise ModelError(f"a driven distance needs a name (its length is an input coordinate, e.g. name='l1'), "
                             f"got {name!r}")
        if name in self.driven_distances:
            raise ModelError(f"{where} is defined twice (between {self.driven_distances[name]} and "
                             f"{(point_a, point_b)}); give each driven distance its own name")
        if any(j.name == name or name in j.coord_names for j in self.joints):
            raise ModelError(f"{where}: a joint or joint coordinate with this name already exists")
        if point_a == point_b:
            raise ModelError(f"{where}: both ends are the point {point_a!r}")
        if distance is not None:
            try:
                d = float(distance)
            except (TypeError, ValueError):
                raise ModelError(f"{where}: the home length must be a number (the length itself is the input), "
                                 f"got {distance!r}") from None
            if not np.isfinite(d) or d <= 0:
                raise ModelError(f"{where}: the home length must be a positive number, got {distance!r}")

    def add_point_frame(self, name: str, points: Sequence[str], x_point: int = 0, x_sense: str = "outward") -> "Mechanism":
        """A frame defined by named points (:func:`linkwork.platform.frame_from_points`):
        origin at their centroid, x toward (``"outward"``) or from (``"inward"``) ``points[x_point]``,
        z the plane normal (p₁ − p₀) × (p₂ − p₀), y = z × x."""
        for p in points:
            if p not in self.points:
                raise ModelError(f"point frame {name!r}: no point named {p!r}")
        self.point_frames[name] = (tuple(points), int(x_point), x_sense)
        return self

    # ------------------------------------------------------------------ freeze, compile
    def freeze(self) -> MechanismSpec:
        """An immutable snapshot of the description (copies; arrays read-only) with its value ``key``."""
        fields = dict(
            name=self.name, bodies=tuple(self.bodies), joints=tuple(self.joints),
            points=MappingProxyType({k: (b, _readonly(x if isinstance(x, np.ndarray) else bk.asarray(x)))
                                    for k, (b, x) in self.points.items()}),
            point_R=MappingProxyType({k: _readonly(R if isinstance(R, np.ndarray) else bk.asarray(R))
                                     for k, R in self.point_R.items()}),
            distances=tuple(tuple(d) for d in self.distances),
            driven_distances=MappingProxyType({k: tuple(v) for k, v in self.driven_distances.items()}),
            point_frames=MappingProxyType({k: (tuple(p), int(x), s) for k, (p, x, s) in self.point_frames.items()}),
            home=MappingProxyType({k: _readonly(v) if isinstance(v, np.ndarray) else v for k, v in self.home.items()}),
            virtual_joints=frozenset(self.virtual_joints), output=self.output,
            output_coords=None if self.output_coords is None else tuple(self.output_coords),
            actuated=tuple(self._actuated), cut=tuple(self._cut))
        key = tuple(j.key for j in fields["joints"]) + tuple(
            (k, value_key(v)) for k, v in fields.items() if k != "joints")
        return MechanismSpec(**fields, key=key)

    def compile(self, actuated: Sequence[str] | None = None) -> LoopModel:
        """The spanning tree, cut constraints and actuated/passive partition of the current description.

        Memoised on (:meth:`freeze`'s key, actuated): the same description and actuated set give the
        same :class:`~linkwork.loops.loopmodel.LoopModel` object; any edit gives a fresh one."""
        spec = self.freeze()
        act = spec.actuated if actuated is None else tuple(actuated)
        memo = (spec.key, act)
        lm = self._compiled.get(memo)
        if lm is None:
            lm = loop_model(spec, act)
            while len(self._compiled) >= MEMO_SIZE:
                self._compiled.pop(next(iter(self._compiled)))
            self._compiled[memo] = lm
        return lm

    def __repr__(self):
        js = ", ".join(f"{j.name}:{j.type}({j.parent}->{j.child})" for j in self.joints)
        return f"Mechanism({self.name!r}: {js}; actuated={list(self._actuated)})"
