"""The immutable kinematic model of a tree of bodies, and a small builder for it.

Body 0 is the ground; body ``i`` hangs from ``parent[i] < i`` (Featherstone's λ).
Each body has one joint to its parent, of type ``"R"`` (revolute), ``"P"``
(prismatic), ``"H"`` (helical: a screw of ``pitch`` h, length per radian) or ``"fixed"``.
The transform from parent P to body B is

    T_PB = T_PJ · X_J(q) · T_MB

where ``T_PJ = (R_PJ, p_PJ)`` is the constant placement of the joint frame J in
the parent, ``X_J(q)`` the joint motion along/about the unit ``axis`` (given in
J, the lecture's local Z by default): ``rot(axis, q)`` for R and
``trans(axis · q)`` for P, ``rot(axis, q) · trans(axis · h q)`` for H, and ``T_MB`` an optional
constant placement of the
body frame after the motion (identity unless a standard Denavit–Hartenberg row
needs it; Drake's X_MB).  With T_MB = I — the lecture's case — the body frame
*is* the moved joint frame, so the joint axis is the body's own z.

Spherical (3 R), universal (2 R) and cylindrical (R + P) joints are expanded by
the builder into single-DOF joints with intermediate, massless frames, exactly
as the lecture prescribes.  A model is a tree: closed loops are described by the
closed-loop API, which cuts them into a tree plus constraints.

>>> b = ModelBuilder()
>>> _ = b.add_body("link1", joint="R", q_name="theta1")
>>> _ = b.add_body("link2", parent="link1", joint="R", q_name="theta2", xyz=(1, 0, 0))
>>> m = b.build()
>>> m.nq, m.n_bodies, m.q_names
(2, 3, ('theta1', 'theta2'))
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from . import backend as bk
from .errors import InputError, ModelError, did_you_mean
from .joints import COMPOSITE, JOINTS, PRIMITIVE, joint_type, rodrigues_constants
from .so3 import rpy_to_R, safe_norm

__all__ = ["Model", "Frame", "ModelBuilder", "JOINT_TYPES", "COMPOSITE_JOINTS", "frozen", "stack_rows", "constant"]

#: the joint types of a Model's bodies (documented alias of :data:`linkwork.joints.PRIMITIVE`)
JOINT_TYPES = PRIMITIVE
#: composite joint -> ((type, default axis), …) of its expansion (a view of :data:`linkwork.joints.JOINTS`)
COMPOSITE_JOINTS = MappingProxyType({n: tuple((p.type, p.axis) for p in JOINTS[n].parts) for n in COMPOSITE})


@dataclass(frozen=True)
class Frame:
    """A named frame F fixed on body ``body``: its placement (R_BF, p_BF) in the body frame."""

    name: str
    body: int
    R_BF: np.ndarray
    p_BF: np.ndarray


def _constant_array(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


_I3, _Z3 = _constant_array(np.eye(3)), _constant_array(np.zeros(3))   # shared rows of the builder (read-only)


def frozen(a: np.ndarray) -> np.ndarray:
    """A read-only copy of an array (model constants never change after building)."""
    a = np.array(a, dtype=a.dtype, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Model:
    """A tree of ``n_bodies`` bodies (index 0 = ground) joined by R, P, H and fixed joints.

    Arrays are indexed by body (row 0 belongs to the ground and is unused):

    ======================  ==================  ===========================================
    field                   shape               meaning
    ======================  ==================  ===========================================
    ``names``               (n_bodies,)         body names, ``names[0] == "ground"``
    ``parent``              (n_bodies,)         parent body index, ``parent[0] == -1``
    ``joint_type``          (n_bodies,)         ``"R"``, ``"P"``, ``"H"`` or ``"fixed"``
    ``q_index``             (n_bodies,)         column of q driving the joint, −1 if fixed
    ``axis``                (n_bodies, 3)       unit joint axis in J (and in B when T_MB = I)
    ``R_PJ``, ``p_PJ``      (n_bodies, 3, 3/—)  joint frame placement in the parent
    ``R_MB``, ``p_MB``      (n_bodies, 3, 3/—)  body frame placement after the motion
    ``has_post``            (n_bodies,)         whether T_MB differs from the identity
    ``q_names``             (nq,)               name of each joint coordinate
    ``q_limits``            (nq, 2)             lower/upper limits (±inf when none)
    ``frames``              mapping             named frames/points fixed on bodies
    ``pitch``               (n_bodies,)         helical pitch h (length per radian; 0 unless "H")
    ``q_scale``             (n_bodies,)         coupling (mimic joints): the joint value is
    ``q_offset``            (n_bodies,)         q_scale·q[q_index] + q_offset, rates × q_scale; 1 and 0 if not
    ``axis_P``              (n_bodies, 3)       derived: u = R_PJ z, the joint axis in the parent
    ``rod_A/rod_B/rod_K``   (n_bodies, 3, 3)    derived: A = R_PJ z zᵀ, B = R_PJ − A, K = R_PJ [z]×
    ======================  ==================  ===========================================

    The last four are Rodrigues' formula distributed over the joint placement
    (R_PJ · rot(z, q) = A + cos q B + sin q K, :func:`linkwork.joints.rodrigues_constants`),
    computed once here so that every engine uses the same numbers.
    The arrays are read-only; a model never changes after it is built.
    """

    names: tuple
    parent: tuple
    joint_type: tuple
    q_index: tuple
    axis: np.ndarray
    R_PJ: np.ndarray
    p_PJ: np.ndarray
    R_MB: np.ndarray
    p_MB: np.ndarray
    has_post: tuple
    q_names: tuple
    q_limits: np.ndarray
    frames: Mapping[str, Frame] = field(default_factory=dict)
    pitch: np.ndarray | None = None
    q_scale: np.ndarray | None = None
    q_offset: np.ndarray | None = None
    axis_P: np.ndarray = field(init=False, repr=False)
    rod_A: np.ndarray = field(init=False, repr=False)
    rod_B: np.ndarray = field(init=False, repr=False)
    rod_K: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        n = len(self.names)
        if n < 1 or self.names[0] != "ground":
            raise ModelError("body 0 must be the ground, named 'ground'")
        for name, seq in (("parent", self.parent), ("joint_type", self.joint_type), ("q_index", self.q_index),
                          ("has_post", self.has_post)):
            if len(seq) != n:
                raise ModelError(f"{name} has {len(seq)} entries, expected one per body ({n})")
        if len(set(self.names)) != n:
            dup = sorted({x for x in self.names if self.names.count(x) > 1})
            raise ModelError(f"duplicate body names: {dup}")
        for i in range(1, n):
            if not (0 <= self.parent[i] < i):
                raise ModelError(
                    f"body {i} ({self.names[i]!r}) has parent {self.parent[i]}, which does not exist before it "
                    "(bodies must be ordered so that parent[i] < i)"
                )
            if self.joint_type[i] not in JOINT_TYPES:
                raise ModelError(f"body {self.names[i]!r}: unknown joint type {self.joint_type[i]!r}; "
                                 f"use one of {JOINT_TYPES}")
        qs = [self.q_index[i] for i in range(1, n) if self.joint_type[i] != "fixed"]
        nq = len(set(qs))                       # coupled joints (q_scale, q_offset) share their coordinate
        if sorted(set(qs)) != list(range(nq)):
            raise ModelError(f"q_index must number the moving joints' coordinates 0..{nq - 1} (each one driving "
                             f"at least one joint), got {qs}")
        if len(self.q_names) != nq or len(set(self.q_names)) != nq:
            raise ModelError(f"q_names must give one distinct name per joint coordinate, got {self.q_names}")
        for arr, shape, nm in ((self.axis, (n, 3), "axis"), (self.R_PJ, (n, 3, 3), "R_PJ"), (self.p_PJ, (n, 3), "p_PJ"),
                               (self.R_MB, (n, 3, 3), "R_MB"), (self.p_MB, (n, 3), "p_MB")):
            if arr.shape != shape:
                raise ModelError(f"{nm} has shape {arr.shape}, expected {shape}")
        object.__setattr__(self, "frames", MappingProxyType(dict(self.frames)))
        object.__setattr__(self, "pitch", _pitches(self.pitch, self.joint_type, self.names))
        for nm, default in (("q_scale", 1.0), ("q_offset", 0.0)):
            object.__setattr__(self, nm, _coupling(nm, getattr(self, nm), default, self.joint_type, self.names))
        for nm, arr in zip(("axis_P", "rod_A", "rod_B", "rod_K"), rodrigues_constants(self.R_PJ, self.axis)):
            object.__setattr__(self, nm, frozen(arr))

    # ------------------------------------------------------------------ sizes
    @property
    def n_bodies(self) -> int:
        """Number of bodies including the ground."""
        return len(self.names)

    @property
    def nq(self) -> int:
        """Number of joint coordinates (R and P joints)."""
        return len(self.q_names)

    @property
    def is_symbolic(self) -> bool:
        """True if any model constant is a SymPy expression."""
        return bk.is_symbolic(self.axis, self.R_PJ, self.p_PJ, self.R_MB, self.p_MB)

    @property
    def coupled(self) -> tuple:
        """Bodies whose joint is coupled (a URDF mimic joint): a q_scale ≠ 1 or q_offset ≠ 0, or a
        coordinate that already drives an earlier body's joint."""
        seen, out = set(), []
        for i in range(1, self.n_bodies):
            k = self.q_index[i]
            if self.joint_type[i] != "fixed" and (k in seen or self.q_scale[i] != 1 or self.q_offset[i] != 0):
                out.append(i)
            seen.add(k)
        return tuple(out)

    # ---------------------------------------------------------------- lookups
    def body_index(self, body) -> int:
        """Index of a body given by name or index (negative indices count from the end)."""
        if isinstance(body, (int, np.integer)):
            i = int(body)
            if not -self.n_bodies <= i < self.n_bodies:
                raise ModelError(f"body index {i} out of range for a model of {self.n_bodies} bodies")
            return i % self.n_bodies
        try:
            return self.names.index(body)
        except ValueError:
            raise ModelError(f"no body named {body!r}{did_you_mean(body, self.names)}; bodies are {list(self.names)}") from None

    def q_position(self, name: str) -> int:
        """Column of q that belongs to the joint coordinate ``name``."""
        try:
            return self.q_names.index(name)
        except ValueError:
            raise ModelError(f"no joint coordinate named {name!r}{did_you_mean(name, self.q_names)}; coordinates are "
                             f"{list(self.q_names)}") from None

    def outside_limits(self, q) -> list:
        """The coordinates of q (nq,) or a batch (..., nq) outside their ``q_limits`` in any sample, as
        (name, lowest value, highest value, lower limit, upper limit) — for a warning: kinematics is defined
        beyond the limits, so nothing refuses such a q.

        >>> b = ModelBuilder()
        >>> _ = b.add_body("a", joint="R", limits=(-1, 1))
        >>> m = b.build()
        >>> m.outside_limits([1.5]), m.outside_limits([0.5])
        ([('q1', 1.5, 1.5, -1.0, 1.0)], [])
        """
        q = np.asarray(q, dtype=float).reshape(-1, self.nq)
        if not q.size:
            return []
        lo, hi = self.q_limits[:, 0], self.q_limits[:, 1]
        bad = np.flatnonzero(((q < lo) | (q > hi)).any(0))
        return [(self.q_names[j], float(q[:, j].min()), float(q[:, j].max()), float(lo[j]), float(hi[j])) for j in bad]

    def frame(self, name: str) -> Frame:
        """A named frame; every body is also a frame (identity placement) under its own name."""
        if name in self.frames:
            return self.frames[name]
        if name in self.names:
            i = self.names.index(name)
            return Frame(name, i, bk.eye(3, float), np.zeros(3))
        raise ModelError(f"no frame or body named {name!r}{did_you_mean(name, [*self.frames, *self.names])}; frames "
                         f"are {list(self.frames)}, "
                         f"bodies are {list(self.names)}")

    def ancestors(self, body) -> list[int]:
        """Bodies from the ground to ``body`` inclusive (the path the recursion follows)."""
        i = self.body_index(body)
        path = []
        while i >= 0:
            path.append(i)
            i = self.parent[i]
        return path[::-1]

    def children(self, body) -> list[int]:
        """Direct children of ``body``."""
        i = self.body_index(body)
        return [k for k in range(1, self.n_bodies) if self.parent[k] == i]

    def __repr__(self) -> str:
        joints = ", ".join(f"{self.names[i]}<-{self.names[self.parent[i]]}:{self.joint_type[i]}"
                           for i in range(1, self.n_bodies))
        return f"Model(nq={self.nq}, bodies={self.n_bodies}: {joints})"


def _pitches(pitch, joint_type, names) -> np.ndarray:
    """The model's ``pitch`` row (n_bodies,) float, read-only: zeros when None; ModelError for a
    wrong shape, a non-finite entry or a non-zero pitch on a joint that is not helical."""
    n = len(names)
    if pitch is None:
        helical = [names[i] for i in range(n) if joint_type[i] == "H"]
        if helical:
            raise ModelError(f"bodies {helical} have helical ('H') joints: the model needs their pitch")
        return frozen(np.zeros(n))
    h = _body_row("pitch", pitch, n)
    bad = [names[i] for i in range(n) if h[i] != 0 and joint_type[i] != "H"]
    if bad:
        raise ModelError(f"bodies {bad}: a pitch is for helical ('H') joints only")
    return frozen(h)


def _body_row(what: str, values, n: int) -> np.ndarray:
    """``values`` as n finite floats (one per body); ModelError naming ``what`` otherwise."""
    try:
        x = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{what} must be {n} real numbers (one per body), got {values!r}") from None
    if x.shape != (n,):
        raise ModelError(f"{what} has shape {x.shape}, expected ({n},)")
    if not np.isfinite(x).all():
        raise ModelError(f"{what} has non-finite entries {x.tolist()}")
    return x


def _coupling(what: str, values, default: float, joint_type, names) -> np.ndarray:
    """The ``q_scale`` / ``q_offset`` row (n_bodies,) float, read-only (``default`` when None); ModelError
    for a wrong shape, a non-finite entry, or a fixed joint's entry other than the default."""
    n = len(names)
    if values is None:
        return frozen(np.full(n, default))
    x = _body_row(what, values, n)
    bad = [names[i] for i in range(n) if x[i] != default and joint_type[i] == "fixed"]
    if bad:
        raise ModelError(f"bodies {bad}: {what} is for moving (coupled) joints only")
    return frozen(x)


def _check_pitch(pitch, where: str) -> float:
    """A helical joint's pitch as a float: a finite real number (length per radian), else ModelError."""
    if isinstance(pitch, (bool, np.bool_)) or not isinstance(pitch, (int, float, np.integer, np.floating)):
        raise ModelError(f"{where}: pitch must be a real number (length per radian), got {pitch!r}")
    if not np.isfinite(pitch):
        raise ModelError(f"{where}: pitch must be finite, got {pitch!r}")
    return float(pitch)


def stack_rows(rows) -> np.ndarray:
    """Per-body rows frozen into one read-only array: object (SymPy) if any row is symbolic, else float."""
    sym = any(bk.is_symbolic(r) for r in rows)
    return frozen(np.stack([bk.asarray(r, symbolic=True) if sym else np.asarray(r, float) for r in rows]))


def constant(x, where: str) -> np.ndarray:
    """A model constant as an array: real numbers or SymPy expressions; ModelError naming ``where``."""
    try:
        a = bk.asarray(x)
    except InputError as e:
        raise ModelError(f"{where}: {e}") from None
    if a.dtype.kind == "c":
        raise ModelError(f"{where}: model constants must be real, got {x!r}")
    return a


def _limits(limits, where: str):
    if limits is None:
        return None
    try:
        lo, hi = (float(v) for v in limits)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: limits must be two numbers (lower, upper), got {limits!r}") from None
    if not lo <= hi:
        raise ModelError(f"{where}: limits {limits} have lower > upper")
    return lo, hi


def _unit_axis(axis, where: str) -> np.ndarray:
    a = constant(axis, where)
    if a.shape != (3,):
        raise ModelError(f"{where}: axis must be 3 numbers, got shape {a.shape}")
    if a.dtype == object:
        return a
    if not np.isfinite(a).all():
        raise ModelError(f"{where}: axis has non-finite entries {a.tolist()}")
    norm = float(safe_norm(a))                        # scaled before the norm: 1e200 1e200 0 is no overflow
    if norm < 1e-12:
        raise ModelError(f"{where}: joint axis {a.tolist()} is zero; give a non-zero direction")
    return a / norm


def _rotation(R, rpy, where: str) -> np.ndarray:
    if R is not None and rpy is not None:
        raise ModelError(f"{where}: give either R or rpy, not both")
    if R is None:
        rpy = constant(rpy if rpy is not None else (0, 0, 0), where)
        if rpy.shape == (3,) and rpy.dtype == float and np.isfinite(rpy).all():
            return rpy_to_R(rpy)                        # a rotation by construction: nothing to check
        R = rpy_to_R(rpy)
    R = constant(R, where)
    if R.shape != (3, 3):
        raise ModelError(f"{where}: rotation must be 3×3, got shape {R.shape}")
    if R.dtype != object:
        if not np.all(np.isfinite(R)):
            raise ModelError(f"{where}: rotation has non-finite entries")
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
            raise ModelError(f"{where}: rotation is not orthonormal with det +1: {R.tolist()}")
    return R


def _vector(p, where: str) -> np.ndarray:
    p = constant(p, where)
    if p.shape != (3,):
        raise ModelError(f"{where}: position must be 3 numbers, got shape {p.shape}")
    if p.dtype != object and not np.all(np.isfinite(p)):
        raise ModelError(f"{where}: position has non-finite entries {p.tolist()}")
    return p


#: The builder's validators, public for the other builders (linkwork.loops.Mechanism checks its joints,
#: points and limits with them, so that a mechanism and a model refuse the same input in the same words).
check_rotation = _rotation
check_vector = _vector
check_unit_axis = _unit_axis
check_limits = _limits


class ModelBuilder:
    """Build a :class:`Model` body by body (a tree: each body names an existing parent).

    ``add_body(name, parent, joint, ...)`` adds a body and the joint to its parent;
    ``joint`` is ``"R"``, ``"P"``, ``"fixed"`` or a composite ``"spherical"``,
    ``"universal"``, ``"cylindrical"`` (expanded into single-DOF joints with
    intermediate frames named ``name__1``, ``name__2``, …).  ``add_frame`` names a
    frame or point fixed on a body (a tool frame, a marker).
    """

    def __init__(self):
        self._names = ["ground"]
        self._parent = [-1]
        self._type = ["fixed"]
        self._qidx = [-1]
        self._axis = [np.array([0.0, 0.0, 1.0])]
        self._R_PJ = [np.eye(3)]
        self._p_PJ = [np.zeros(3)]
        self._R_MB = [np.eye(3)]
        self._p_MB = [np.zeros(3)]
        self._post = [False]
        self._pitch = [0.0]
        self._coupling = [(1.0, 0.0)]
        self._q_names: list[str] = []
        self._limits: list[tuple[float, float]] = []
        self._frames: dict[str, Frame] = {}
        self._position = {"ground": 0}                  # body name -> index (lookups in O(1): linear building)
        self._q_taken: set[str] = set()

    # --------------------------------------------------------------- helpers
    def _index(self, body, where: str) -> int:
        if isinstance(body, (int, np.integer)):
            if 0 <= int(body) < len(self._names):
                return int(body)
            raise ModelError(f"{where}: parent index {body} does not exist (there are {len(self._names)} bodies)")
        try:
            return self._position[body]
        except (KeyError, TypeError):
            pass
        shown = self._names if len(self._names) <= 20 else self._names[:10] + ["…"] + self._names[-5:]
        raise ModelError(f"{where}: parent {body!r} does not exist; add it first (bodies: {shown})")

    def _append(self, name, parent, jtype, axis, R_PJ, p_PJ, q_name, limits, R_MB=None, p_MB=None, pitch=0.0,
                mimic=None):
        if name in self._position or name in self._frames:
            raise ModelError(f"a body or frame named {name!r} already exists")
        if jtype != "fixed" and mimic is None and q_name in self._q_taken:  # checked first: no trace when refused
            raise ModelError(f"joint coordinate name {q_name!r} is used twice")
        if mimic is not None and q_name not in self._q_taken:
            raise ModelError(f"body {name!r}: mimic= couples the joint to an existing coordinate, and {q_name!r} is "
                             f"none (coordinates: {self._q_names})")
        self._position[name] = len(self._names)
        self._names.append(name)
        self._parent.append(parent)
        self._type.append(jtype)
        self._axis.append(axis)
        self._R_PJ.append(R_PJ)
        self._p_PJ.append(p_PJ)
        post = R_MB is not None or p_MB is not None
        self._R_MB.append(R_MB if R_MB is not None else _I3)
        self._p_MB.append(p_MB if p_MB is not None else _Z3)
        self._post.append(post)
        self._pitch.append(pitch)
        self._coupling.append((1.0, 0.0) if mimic is None else mimic)
        if jtype == "fixed":
            self._qidx.append(-1)
        elif mimic is not None:
            self._qidx.append(self._q_names.index(q_name))
        else:
            self._q_taken.add(q_name)
            self._qidx.append(len(self._q_names))
            self._q_names.append(q_name)
            lo, hi = (-np.inf, np.inf) if limits is None else limits
            self._limits.append((float(lo), float(hi)))

    # ------------------------------------------------------------------- API
    def add_body(
        self,
        name: str,
        parent="ground",
        joint: str = "R",
        *,
        q_name: str | Sequence[str] | None = None,
        xyz=(0, 0, 0),
        rpy=None,
        R=None,
        axis=None,
        axes: Sequence | None = None,
        limits=None,
        post_xyz=None,
        post_R=None,
        pitch=None,
        mimic=None,
        where: str | None = None,
    ) -> str:
        """Add body ``name`` joined to ``parent`` by ``joint``; returns ``name``.

        The joint frame J sits at ``xyz`` in the parent with orientation ``R`` (or
        roll-pitch-yaw ``rpy``); the joint moves along/about ``axis`` (in J,
        default z).  ``post_xyz``/``post_R`` place the body frame after the motion
        (T_MB: standard DH rows, and joints placed on both bodies, need it; for a
        composite joint it follows the last expanded joint).  ``q_name`` names the coordinate(s);
        the default is ``q<k>`` with k counting from 1.  ``pitch`` (a helical joint's, ``"H"`` /
        ``"helical"`` / ``"screw"``: length per radian, required) — the body turns by q about the axis
        and slides by h q along it.  ``mimic=(multiplier, offset)`` with ``q_name`` an existing coordinate
        couples a single-DOF joint to it (a URDF mimic joint): its value is multiplier·q + offset, and it
        gets no coordinate of its own (limits are the coordinate's).

        >>> b = ModelBuilder()
        >>> _ = b.add_body("left", joint="P", q_name="grip")
        >>> _ = b.add_body("right", joint="P", q_name="grip", mimic=(-1.0, 0.0))
        >>> m = b.build()
        >>> m.nq, m.q_index[1:], m.q_scale.tolist(), m.coupled
        (1, (0, 0), [1.0, 1.0, -1.0], (2,))

        >>> b = ModelBuilder()
        >>> _ = b.add_body("nut", joint="helical", pitch=0.01)
        >>> m = b.build()
        >>> m.joint_type[1], float(m.pitch[1])
        ('H', 0.01)
        """
        if not isinstance(name, str) or not name:
            raise ModelError(f"body name must be a non-empty string, got {name!r}")
        where = where or f"body {name!r}"
        if not isinstance(joint, str):
            raise ModelError(f"{where}: joint type must be a string, got {joint!r}")
        jt = joint_type(joint, where).name
        if jt == "H":
            if pitch is None:
                raise ModelError(f"{where}: a helical joint needs pitch= (length per radian)")
            pitch = _check_pitch(pitch, where)
        elif pitch is not None:
            raise ModelError(f"{where}: pitch is for helical joints, not a {jt} joint")
        if mimic is not None:
            if jt not in ("R", "P", "H") or limits is not None:
                raise ModelError(f"{where}: mimic= couples a single-DOF joint (R, P, H) and takes no limits, "
                                 f"got a {jt} joint" + (" with limits" if limits is not None else ""))
            try:
                mimic = tuple(_coupling("mimic (multiplier, offset)", mimic, 0.0, "RR", "mo").tolist())
            except ModelError as e:
                raise ModelError(f"{where}: {e}") from None
        p = self._index(parent, where)
        R_PJ = _rotation(R, rpy, where)
        p_PJ = _vector(xyz, where)
        R_MB = None if post_R is None else _rotation(post_R, None, where + " (post)")
        p_MB = None if post_xyz is None else _vector(post_xyz, where + " (post)")
        if jt in COMPOSITE_JOINTS:
            parts = COMPOSITE_JOINTS[jt]
            if axes is None:
                axes = [a for _, a in parts]
            if len(axes) != len(parts):
                raise ModelError(f"{where}: a {jt} joint takes {len(parts)} axes, got {len(axes)}")
            if jt == "cylindrical" and axis is not None:
                axes = [axis, axis]
            if q_name is None:
                q_names = [f"{name}_{k + 1}" for k in range(len(parts))]
            elif isinstance(q_name, str) or len(q_name) != len(parts):
                raise ModelError(f"{where}: a {jt} joint needs {len(parts)} coordinate names, got {q_name!r}")
            else:
                q_names = list(q_name)
            prev = p
            for k, ((t, _), ax) in enumerate(zip(parts, axes)):
                last = k == len(parts) - 1
                nm = name if last else f"{name}__{k + 1}"
                first = k == 0
                self._append(nm, prev, t, _unit_axis(ax, where), R_PJ if first else np.eye(3),
                             p_PJ if first else np.zeros(3), q_names[k], None,
                             R_MB if last else None, p_MB if last else None)
                prev = len(self._names) - 1
            return name
        if axes is not None:
            raise ModelError(f"{where}: 'axes' is for composite joints; use 'axis'")
        ax = _unit_axis((0, 0, 1) if axis is None else axis, where)
        if jt != "fixed" and q_name is None:
            q_name = f"q{len(self._q_names) + 1}"
        if q_name is not None and not isinstance(q_name, str):
            raise ModelError(f"{where}: q_name must be a string for a single-DOF joint")
        limits = _limits(limits, where)
        self._append(name, p, jt, ax, R_PJ, p_PJ, q_name, limits, R_MB, p_MB, pitch or 0.0, mimic)
        return name

    def add_frame(self, name: str, body, xyz=(0, 0, 0), rpy=None, R=None) -> str:
        """Name a frame (or point, if only ``xyz`` matters) fixed on ``body``."""
        where = f"frame {name!r}"
        if name in self._position or name in self._frames:
            raise ModelError(f"a body or frame named {name!r} already exists")
        b = self._index(body, where)
        self._frames[name] = Frame(name, b, _rotation(R, rpy, where), _vector(xyz, where))
        return name

    def add_loop_joint(self, *args, **kwargs):
        """Not possible in a tree: a joint between two existing bodies closes a loop."""
        raise ModelError(
            "ModelBuilder builds trees; a joint between two existing bodies closes a loop. "
            "Describe closed-loop mechanisms with the closed-loop API (linkwork.loops), which cuts "
            "the loop into a tree plus loop-closure constraints."
        )

    def build(self) -> Model:
        """Freeze into a :class:`Model`."""

        lim = np.array(self._limits, dtype=float).reshape(-1, 2)
        return Model(
            names=tuple(self._names),
            parent=tuple(self._parent),
            joint_type=tuple(self._type),
            q_index=tuple(self._qidx),
            axis=stack_rows(self._axis),
            R_PJ=stack_rows(self._R_PJ),
            p_PJ=stack_rows(self._p_PJ),
            R_MB=stack_rows(self._R_MB),
            p_MB=stack_rows(self._p_MB),
            has_post=tuple(self._post),
            q_names=tuple(self._q_names),
            q_limits=frozen(lim),
            frames=dict(self._frames),
            pitch=np.array(self._pitch, dtype=float),
            q_scale=np.array([c[0] for c in self._coupling]),
            q_offset=np.array([c[1] for c in self._coupling]),
        )
