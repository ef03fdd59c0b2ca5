"""Closed-loop mechanisms: a joint graph cut into a spanning tree plus loop-closure constraints.

A :class:`Mechanism` is a set of bodies joined by joints that may form loops; each
joint names its parent and child body and its frame's placement on **both**
(``xyz``/``R`` on the parent, ``child_xyz``/``child_R`` on the child).  The library
chooses a spanning tree (actuated joints first, spherical joints last, joints the
user names in ``cut=`` never) and turns every remaining *cut* joint into rows of

    Φ(q) = 0,     q = the tree's joint coordinates (..., nq)

with only the rows that the joint type constrains (spherical: 3, universal: 4,
cylindrical: 4, revolute: 5, prismatic: 5, fixed: 6).  User constraints add rows
too: ``add_distance(A, B, k)`` is the lecture's SS pair ``|S_A − S_B|² − k² = 0``, and
``add_distance(A, B, name="l1", actuated=True)`` a *driven* one, ``|S_A − S_B|² − l1² = 0``
with the length an input (a UPS leg reduced to its distance: a Stewart–Gough platform is
then 6 unknowns and 6 rows, :func:`linkwork.mechanisms.parallel.stewart_gough_ss`).  The
length is a coordinate of the tree — a virtual prismatic joint from the ground whose
displacement p_L = l e_z makes the row |d|² − p_L·p_L, so its derivatives (Φ_a = −2l, the
bias −2 l̇²) come from the same recursion as everything else.

Every row is a dot product of two *kinematic vectors* u·w − c, where a vector is
either a direction n fixed on a body (u = R_WB n) or the difference of two points
(d = p_Q − p_P).  That makes the derivatives generic (product rule):

    Φ_row       = u·w − c          (a driven distance: d·d − p_L·p_L, see above)
    Φ_q q̇       = u̇·w + u·ẇ                       u̇ = ω × u  or  v_Q − v_P
    Φ_q q̈ + b   = ü·w + 2 u̇·ẇ + u·ẅ               ü = α × u + ω × (ω × u)  or  a_Q − a_P

Column j of Φ_q is Φ̇ for the unit rate q̇ = e_j (the recursion is linear in q̇,
exactly as :func:`linkwork.jacobian` does), and the bias ``b`` is Φ̈ from the
ordinary recursion run with q̈ = 0 — no hand-derived second-derivative terms.

For numeric models, when Numba is installed, Φ and Φ_q are evaluated by a
compiled kernel instead (``fast=None``, the default; ``fast=False`` forces the
reference): the poses come from :func:`linkwork.fast.fast_kinematics`, and Φ_q is
the same product rule with the point and frame Jacobian columns of the joints on
each vector's path (R joint: ∂d/∂q_j = z_j × (p_Q − p_J), ∂u/∂q_j = z_j × u;
P joint: ∂d/∂q_j = z_j) — equal to the unit-rate recursion to rounding
(``tests/test_loops_fast.py``), at a cost proportional to the rows' path lengths
instead of n_q recursions.  The bias is the reference formula evaluated on
``fast_kinematics``.  The same kernel runs the whole Levenberg–Marquardt
iteration per sample (sparse normal equations, a Cholesky factorization in their
profile, the μ update), one pose evaluation per iteration, and samples leave the
batch as they converge.

Partitioning q into actuated (a) and passive (p) coordinates:

    positions       Φ(q_a, q_p) = 0          damped Newton / Levenberg–Marquardt in q_p
    velocities      Φ_p q̇_p = −Φ_a q̇_a
    accelerations   Φ_p q̈_p = −Φ_a q̈_a − b

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import four_bar
>>> m = four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)
>>> sol = solve(m, {"theta2": np.pi / 3})
>>> bool(sol.converged), float(sol.residual) < 1e-12
(True, True)
>>> mot = sol.motion({"theta2": 1.0}, {"theta2": 0.0})
>>> float(np.abs(constraint_jacobian(m, sol.q_tree) @ mot.qd_tree).max()) < 1e-12
True
"""

from __future__ import annotations

import math
import threading
import warnings
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from . import backend as bk
from .errors import ConvergenceError, InputError, LinkworkError, ModelError, SingularityError
from .kinematics import Kinematics, joint_vector, kinematics
from .model import COMPOSITE_JOINTS, Model, ModelBuilder
from .points import PointKinematics, point_kinematics
from .so3 import cross, matvec, rpy_to_R, transpose

__all__ = [
    "Mechanism", "LoopModel", "LoopSolution", "LoopMotion", "SingularityReport",
    "LoopWarning", "SingularityWarning", "MobilityWarning", "NoAssemblyError",
    "solve", "assembly_modes", "follow", "motion", "classify_singularity",
    "constraints", "constraint_jacobian", "constraint_bias", "constraint_equations", "JOINT_ROWS",
]

#: rows each joint type leaves constrained when it is cut (6 − its degrees of freedom)
JOINT_ROWS = {"fixed": 6, "R": 5, "P": 5, "cylindrical": 4, "universal": 4, "spherical": 3}
_DOF = {"fixed": 0, "R": 1, "P": 1, "cylindrical": 2, "universal": 2, "spherical": 3}
_ALIASES = {"revolute": "R", "r": "R", "continuous": "R", "prismatic": "P", "p": "P"}
# spanning-tree preference: lower = taken into the tree first
_TREE_PRIORITY = {"R": 1, "P": 1, "fixed": 1, "cylindrical": 2, "universal": 2, "spherical": 3}


class LoopWarning(UserWarning):
    """Base class of the warnings issued by the closed-loop code."""


class SingularityWarning(LoopWarning):
    """A configuration or a followed path is at (or reaches) a singularity or branch point."""


class MobilityWarning(LoopWarning):
    """The actuated count does not match the mobility, or the mobility counts disagree."""


class NoAssemblyError(ConvergenceError):
    """The loop-closure equations have no (real) solution for the given actuated values."""


# ----------------------------------------------------------------------------- description
@dataclass(frozen=True)
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    R_PJ: np.ndarray
    p_PJ: np.ndarray
    R_CJ: np.ndarray
    p_CJ: np.ndarray
    axes: tuple   # unit axes (in J) of the single-DOF motions: R/P: (axis,), composite: its axes
    limits: tuple | None = None   # (lower, upper) of an R/P joint's coordinate (rad or m), None: unlimited

    @property
    def dof(self) -> int:
        return _DOF[self.type]

    @property
    def coord_names(self) -> tuple:
        if self.type in COMPOSITE_JOINTS:
            return tuple(f"{self.name}_{k + 1}" for k in range(self.dof))
        return () if self.type == "fixed" else (self.name,)


def _as_rot(R, rpy, where):
    if R is not None and rpy is not None:
        raise ModelError(f"{where}: give either R or rpy, not both")
    if R is None:
        return rpy_to_R(bk.asarray(rpy)) if rpy is not None else np.eye(3)
    R = bk.asarray(R)
    if R.shape != (3, 3):
        raise ModelError(f"{where}: rotation must be 3×3, got shape {R.shape}")
    return R


def _as_vec(p, where):
    p = bk.asarray(p)
    if p.shape != (3,):
        raise ModelError(f"{where}: position must be 3 numbers, got shape {p.shape}")
    return p


def _unit(a, where):
    a = bk.asarray(a)
    if a.shape != (3,):
        raise ModelError(f"{where}: axis must be 3 numbers, got shape {a.shape}")
    if a.dtype == object:
        return a
    n = float(np.linalg.norm(a))
    if not np.isfinite(n) or n < 1e-12:
        raise ModelError(f"{where}: joint axis {a.tolist()} is zero or not finite")
    return a / n


def _is_identity(R, p) -> bool:
    if bk.is_symbolic(R, p):
        return all(e == (1 if i == j else 0) for (i, j), e in np.ndenumerate(R)) and all(e == 0 for e in p)
    return bool(np.allclose(R, np.eye(3), atol=0, rtol=0) and not np.any(p))


class Mechanism:
    """Bodies and joints forming a graph that may contain loops (the ground is ``"ground"``).

    Build it with :meth:`add_joint` (bodies are created by naming them),
    :meth:`add_point`, :meth:`add_distance` and :meth:`add_point_frame`; name the
    actuated joints with ``actuated=`` (or :attr:`actuated`) and optionally the
    joints to cut with ``cut=``.  ``home`` maps joint names to a guess used when
    :func:`solve` gets none (it selects the assembly mode).

    A *driven distance* (``add_distance(a, b, name="l1", actuated=True)``) is an SS
    pair whose length l is an input, |p_a − p_b|² − l² = 0 — a UPS/SPS leg without
    its joints: ``l1`` is then named in ``actuated`` and given to :func:`solve`,
    :func:`follow` and :func:`motion` like an actuated joint.
    """

    def __init__(self, name: str = "mechanism", actuated: Sequence[str] = (), cut: Sequence[str] = (),
                 home: Mapping | None = None):
        self.name = name
        self.bodies: list[str] = ["ground"]
        self.joints: list[_Joint] = []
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
        self._compiled: dict = {}
        self.actuated = actuated

    # ------------------------------------------------------------------ building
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
        self._compiled.clear()

    @property
    def cut(self) -> tuple:
        return self._cut

    def joint(self, name: str) -> _Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise InputError(f"no joint named {name!r}; joints are {[j.name for j in self.joints]}")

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
        if not isinstance(name, str) or not name:
            raise ModelError(f"joint name must be a non-empty string, got {name!r}")
        if any(j.name == name for j in self.joints):
            raise ModelError(f"{where}: a joint with this name already exists")
        if name in self.driven_distances:
            raise ModelError(f"{where}: a driven distance with this name already exists")
        jt = _ALIASES.get(type.lower(), type) if isinstance(type, str) else type
        if jt not in _DOF:
            raise ModelError(f"{where}: unknown joint type {type!r}; use R, P, fixed, spherical, universal, cylindrical")
        if child == "ground":
            raise ModelError(f"{where}: the ground cannot be a joint's child; swap parent and child")
        if parent == child:
            raise ModelError(f"{where}: parent and child are the same body {parent!r}")
        if jt in COMPOSITE_JOINTS:
            if jt == "cylindrical":
                ax = (axis if axis is not None else (0, 0, 1),) * 2
            else:
                ax = tuple(axes) if axes is not None else tuple(a for _, a in COMPOSITE_JOINTS[jt])
            if len(ax) != _DOF[jt]:
                raise ModelError(f"{where}: a {jt} joint takes {_DOF[jt]} axes, got {len(ax)}")
        else:
            ax = (axis if axis is not None else (0, 0, 1),)
        ax = tuple(_unit(a, where) for a in ax)
        if jt in COMPOSITE_JOINTS:
            clash = [f"{name}_{k + 1}" for k in range(_DOF[jt]) if f"{name}_{k + 1}" in self.driven_distances]
            if clash:
                raise ModelError(f"{where}: its coordinate {clash[0]!r} has the name of a driven distance")
        if limits is not None:
            if jt not in ("R", "P"):
                raise ModelError(f"{where}: limits apply to R and P joints only, not to a {jt} joint")
            try:
                lo, hi = (float(v) for v in limits)
            except (TypeError, ValueError):
                raise ModelError(f"{where}: limits must be two numbers (lower, upper), got {limits!r}") from None
            if not lo <= hi:
                raise ModelError(f"{where}: limits {list(limits)} have lower > upper (or are NaN)")
            limits = (lo, hi)
        for b in (parent, child):
            if b not in self.bodies:
                self.bodies.append(b)
        self.joints.append(_Joint(name, jt, parent, child, _as_rot(R, rpy, where), _as_vec(xyz, where),
                                  _as_rot(child_R, child_rpy, where + " (child)"), _as_vec(child_xyz, where + " (child)"),
                                  ax, limits))
        self._compiled.clear()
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
        xyz = _as_vec(xyz, where)
        Rm = _as_rot(R, rpy, where)
        if Rm.dtype != object:
            if not np.all(np.isfinite(Rm)):
                raise ModelError(f"{where}: rotation has non-finite entries")
            if np.abs(Rm @ Rm.T - np.eye(3)).max() > 1e-9 or np.linalg.det(Rm) < 0:
                raise ModelError(f"{where}: rotation is not orthonormal with det +1: {Rm.tolist()}")
        self.points[name] = (body, xyz)
        if not _is_identity(Rm, np.zeros(3)):
            self.point_R[name] = Rm
        self._compiled.clear()
        return self

    def point_rotation(self, name: str) -> np.ndarray:
        """R_BF of a named point's frame in its body's frame (identity unless the point was oriented)."""
        if name not in self.points:
            raise InputError(f"no point named {name!r}; points are {list(self.points)}")
        R = getattr(self, "point_R", {}).get(name)
        return np.eye(3) if R is None else R

    def add_distance(self, point_a: str, point_b: str, distance=None, name: str | None = None, *,
                     actuated: bool = False) -> "Mechanism":
        """The SS-pair constraint |p_a − p_b|² − distance² = 0 between two named points.

        ``actuated=True`` makes it a *driven distance* — the lecture's SS/UPS leg
        |S_i − B_i| = l_i with the length l_i an input: ``name`` (required) is then the
        length's coordinate, appended to :attr:`actuated` and given to :func:`solve`,
        :func:`follow` and :func:`motion` like an actuated joint (Φ_a = ∂Φ/∂l = −2l);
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
            self._compiled.clear()
            return self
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
            self.home[name] = d
        self.driven_distances[name] = (point_a, point_b)
        if name not in self._actuated:
            self._actuated = self._actuated + (name,)
        self._compiled.clear()
        return self

    def add_point_frame(self, name: str, points: Sequence[str], x_point: int = 0, x_sense: str = "outward") -> "Mechanism":
        """A frame defined by named points (:func:`linkwork.platform.frame_from_points`):
        origin at their centroid, x toward (``"outward"``) or from (``"inward"``) ``points[x_point]``,
        z the plane normal (p₁ − p₀) × (p₂ − p₀), y = z × x."""
        for p in points:
            if p not in self.points:
                raise ModelError(f"point frame {name!r}: no point named {p!r}")
        self.point_frames[name] = (tuple(points), int(x_point), x_sense)
        return self

    # ------------------------------------------------------------------ compile
    def compile(self, actuated: Sequence[str] | None = None) -> "LoopModel":
        """The spanning tree, cut constraints and actuated/passive partition (cached per actuated set)."""
        act = self._actuated if actuated is None else tuple(actuated)
        key = act
        if key not in self._compiled:
            self._compiled[key] = LoopModel._build(self, act)
        return self._compiled[key]

    def _repr_png_(self):
        """Jupyter: the mechanism assembled at its home guess, drawn with its cut joints (None if the
        home does not give every actuated value or does not assemble)."""
        if any(not isinstance(self.home.get(a), (int, float)) for a in self._actuated):
            return None
        try:
            sol = solve(self, {a: float(self.home[a]) for a in self._actuated})
        except LinkworkError:
            return None
        import io

        from .plot import draw, save

        buf = io.BytesIO()
        save(draw(sol.kinematics, loops=self, title=self.name), buf)
        return buf.getvalue()

    def __repr__(self):
        js = ", ".join(f"{j.name}:{j.type}({j.parent}->{j.child})" for j in self.joints)
        return f"Mechanism({self.name!r}: {js}; actuated={list(self._actuated)})"


# ----------------------------------------------------------------------------- rows
# A kinematic vector term is ("dir", body, n_B) or ("diff", body_a, r_a, body_b, r_b) (= p_b − p_a).
# A row is u·w − c, or u·w − u2·w2 − c (a driven distance: |d|² − |p_L|², p_L the length's virtual slider).
@dataclass(frozen=True, eq=False)
class _Row:
    u: tuple
    w: tuple
    c: object
    label: str
    u2: tuple | None = None
    w2: tuple | None = None


def _length_body(name: str) -> str:
    """The virtual body whose prismatic coordinate is the length of driven distance ``name``."""
    return f"|{name}|"


def _perp_pair(k):
    """Two unit vectors n1, n2 with (n1, n2, k) right-handed and orthonormal (numeric k)."""
    kf = np.asarray(k, dtype=float)
    e = np.eye(3)[int(np.argmin(np.abs(kf)))]
    n1 = np.cross(kf, e)
    n1 /= np.linalg.norm(n1)
    return n1, np.cross(kf, n1)


def _cut_rows(j: _Joint, P: int, C: int) -> list[_Row]:
    """Rows of the loop-closure constraint for a cut joint between tree bodies P and C."""
    RP, pP, RC, pC = j.R_PJ, j.p_PJ, j.R_CJ, j.p_CJ
    E = np.eye(3)
    d = ("diff", P, pP, C, pC)                       # p_JC − p_JP, in W
    rows: list[_Row] = []

    def dirP(n):
        return ("dir", P, matvec(RP, n))

    def dirC(n):
        return ("dir", C, matvec(RC, n))

    def position(ns=None, on_parent=False):
        if ns is None:      # coincidence: the three world components
            for i, nm in enumerate("xyz"):
                rows.append(_Row(("dir", 0, E[i]), d, 0, f"{j.name}: {nm} position"))
        else:               # no motion across the axis: n·d = 0 for n ⊥ axis (n on the parent)
            for n, nm in zip(ns, ("n1", "n2")):
                rows.append(_Row(dirP(n), d, 0, f"{j.name}: position along {nm}"))

    def orientation_full():
        for a, b in ((1, 2), (2, 0), (0, 1)):
            rows.append(_Row(dirP(E[a]), dirC(E[b]), 0, f"{j.name}: orientation {'xyz'[a]}·{'xyz'[b]}"))

    def axis_aligned(k):
        n1, n2 = _perp_pair(k)
        for n, nm in ((n1, "n1"), (n2, "n2")):
            rows.append(_Row(dirP(n), dirC(k), 0, f"{j.name}: axis alignment {nm}"))
        return n1, n2

    t = j.type
    if t == "spherical":
        position()
    elif t == "R":
        position()
        axis_aligned(j.axes[0])
    elif t == "P":
        orientation_full()
        position(_perp_pair(j.axes[0]))
    elif t == "cylindrical":
        ns = axis_aligned(j.axes[0])
        position(ns)
    elif t == "universal":
        position()
        a1, a2 = j.axes
        c = float(np.dot(np.asarray(a1, float), np.asarray(a2, float)))
        rows.append(_Row(dirP(a1), dirC(a2), c, f"{j.name}: cross axes"))
    elif t == "fixed":
        orientation_full()
        position()
    return rows


def _eval_terms(kin: Kinematics, rows: Sequence[_Row], order: int):
    """Values (and first/second time derivatives) of every row's u·w from one recursion result.

    order 0: u·w − c;  order 1: u̇·w + u·ẇ;  order 2: ü·w + 2 u̇·ẇ + u·ẅ.  Returns (..., m).
    """
    cache: dict = {}
    symbolic = bk.is_symbolic(kin.R_WB)

    def const(x):
        return bk.asarray(x, symbolic=True) if symbolic else x

    def vec(term):
        key = id(term)
        if key in cache:
            return cache[key]
        if term[0] == "dir":
            b, n = term[1], const(term[2])
            x = matvec(kin.R_WB[..., b, :, :], n)
            xd = xdd = None
            if order >= 1:
                w = kin.w_WB_W[..., b, :]
                xd = cross(w, x)
                if order >= 2:
                    xdd = cross(kin.alpha_WB_W[..., b, :], x) + cross(w, xd)
        else:
            _, ba, ra, bb, rb = term
            pa = point_kinematics(kin, ba, const(ra))
            pb = point_kinematics(kin, bb, const(rb))
            x = pb.p - pa.p
            xd = None if order < 1 else pb.v - pa.v
            xdd = None if order < 2 else pb.a - pa.a
        cache[key] = (x, xd, xdd)
        return cache[key]

    def product(ut, wt):
        u, ud, udd = vec(ut)
        w, wd, wdd = vec(wt)
        if order == 0:
            return np.sum(u * w, axis=-1)
        if order == 1:
            return np.sum(ud * w + u * wd, axis=-1)
        return np.sum(udd * w + 2 * ud * wd + u * wdd, axis=-1)

    out = []
    for r in rows:
        f = product(r.u, r.w)
        if r.u2 is not None:
            f = f - product(r.u2, r.w2)
        out.append(f - const(np.asarray(r.c)) if order == 0 else f)
    if not out:      # a tree: no constraint rows
        return bk.zeros(kin.batch_shape + (0,), object if symbolic else kin.p_WB.dtype)
    return np.stack(out, axis=-1)


# ----------------------------------------------------------------------------- compiled model
@dataclass(frozen=True, eq=False)
class LoopModel:
    """A mechanism cut into a tree ``tree`` plus constraint ``rows``, with the coordinate partition.

    ``q_names`` are the tree's coordinates (``tree.q_names``); ``actuated``/``passive``
    index them.  ``cut_joints`` are the joints that became constraints.  ``lengths``
    names the driven distances, whose lengths are tree coordinates too (each on a
    virtual prismatic body ``|name|``).
    """

    mechanism: Mechanism
    tree: Model
    rows: tuple
    cut_joints: tuple
    tree_joints: tuple
    actuated: tuple          # column indices into q
    passive: tuple
    actuated_names: tuple
    scale: float
    lengths: tuple = ()

    @property
    def q_names(self) -> tuple:
        return self.tree.q_names

    @property
    def n_constraints(self) -> int:
        return len(self.rows)

    @property
    def row_labels(self) -> list:
        return [r.label for r in self.rows]

    @staticmethod
    def _build(mech: Mechanism, actuated: tuple) -> "LoopModel":
        names = {j.name: j for j in mech.joints}
        driven = mech.driven_distances
        for a in actuated:
            if a in driven:
                continue
            if a not in names:
                raise InputError(f"actuated {a!r} is neither a joint nor a driven distance; joints are "
                                 f"{list(names)}" + (f", driven distances {list(driven)}" if driven else ""))
            if names[a].type not in ("R", "P"):
                raise InputError(f"actuated joint {a!r} is a {names[a].type} joint; only R and P joints can be actuated")
            if a in mech.cut:
                raise ModelError(f"joint {a!r} is both actuated and named as a cut joint; actuated joints stay in the tree")
        for c in mech.cut:
            if c not in names:
                raise ModelError(f"cut joint {c!r} does not exist; joints are {list(names)}")
        # --- spanning tree (Prim-like by priority: actuated, single-DOF, composite, spherical)
        reached = {"ground"}
        order: list[_Joint] = []
        remaining = [j for j in mech.joints if j.name not in mech.cut]

        def prio(j):
            return 0 if j.name in actuated else _TREE_PRIORITY[j.type]

        progress = True
        while progress:
            progress = False
            cands = [j for j in remaining if j.parent in reached and j.child not in reached]
            if cands:
                best = min(cands, key=lambda j: (prio(j), mech.joints.index(j)))
                order.append(best)
                reached.add(best.child)
                remaining.remove(best)
                progress = True
        unreached = [b for b in mech.bodies if b not in reached]
        if unreached:
            raise ModelError(
                f"bodies {unreached} cannot be reached from the ground along joints parent -> child "
                f"(excluding cut joints {list(mech.cut)}); every body needs a path of joints from the ground "
                "whose parent side comes first — swap a joint's parent and child, or cut fewer joints")
        b = ModelBuilder()
        for j in order:
            post = not _is_identity(j.R_CJ, j.p_CJ)
            kw = {}
            if post:
                RCt = transpose(j.R_CJ)
                kw = dict(post_R=RCt, post_xyz=-matvec(RCt, j.p_CJ))
            if j.type in COMPOSITE_JOINTS:
                kw["q_name"] = list(j.coord_names)
                if j.type == "cylindrical":
                    kw["axis"] = j.axes[0]
                else:
                    kw["axes"] = list(j.axes)
            elif j.type != "fixed":
                kw["q_name"] = j.name
                kw["axis"] = j.axes[0]
                kw["limits"] = j.limits
            b.add_body(j.child, j.parent, j.type, xyz=j.p_PJ, R=j.R_PJ, **kw)
        for dname in driven:       # a driven distance's length: a virtual slider from the ground along z
            body = _length_body(dname)
            if body in mech.bodies or body in mech.points:
                raise ModelError(f"driven distance {dname!r}: its virtual body {body!r} clashes with a body or point")
            b.add_body(body, "ground", "P", q_name=dname, axis=(0, 0, 1))
        point_R = getattr(mech, "point_R", {})
        for pname, (body, xyz) in mech.points.items():
            if body not in reached:
                raise ModelError(f"point {pname!r} is on unknown body {body!r}")
            b.add_frame(pname, body, xyz=xyz, R=point_R.get(pname))
        tree = b.build()
        cut = [j for j in mech.joints if j not in order]
        rows: list[_Row] = []
        for j in cut:
            rows += _cut_rows(j, tree.body_index(j.parent), tree.body_index(j.child))
        for pa, pb, dist, label in mech.distances:
            fa, fb = tree.frame(pa), tree.frame(pb)
            d = ("diff", fa.body, fa.p_BF, fb.body, fb.p_BF)
            rows.append(_Row(d, d, dist * dist, label))
        for dname, (pa, pb) in driven.items():
            fa, fb = tree.frame(pa), tree.frame(pb)
            d = ("diff", fa.body, fa.p_BF, fb.body, fb.p_BF)
            e = ("diff", 0, np.zeros(3), tree.body_index(_length_body(dname)), np.zeros(3))    # p_L = l e_z
            rows.append(_Row(d, d, 0, f"{dname}: |{pa}-{pb}|² − {dname}²", e, e))
        act_cols = tuple(tree.q_position(a) for a in actuated)
        pas_cols = tuple(i for i in range(tree.nq) if i not in act_cols)
        lengths = [np.linalg.norm(np.asarray(v, dtype=float)) for j in mech.joints for v in (j.p_PJ, j.p_CJ)
                   if not bk.is_symbolic(v)]
        lengths += [float(d) for _, _, d, _ in mech.distances if not bk.is_symbolic(np.asarray(d, dtype=object))]
        lengths += [float(mech.home[d]) for d in driven if isinstance(mech.home.get(d), (int, float))]
        scale = max([1.0] + [float(x) for x in lengths])
        return LoopModel(mech, tree, tuple(rows), tuple(cut), tuple(order), act_cols, pas_cols, actuated, scale,
                         tuple(driven))

    # --------------------------------------------------------------- Φ, Φ_q, b
    def phi(self, q, *, fast: bool | None = None):
        """Φ(q): (..., nq) -> (..., m).

        ``fast``: None (default) takes the compiled path for a numeric model and real q when
        Numba is installed, else the reference recursion; False forces the reference; True
        requires the compiled path.  Both give the same values to rounding."""
        q = joint_vector(self.tree, q, "q")
        if _use_fast(self, fast, q):
            return _fast_program(self).phi(q)
        return _eval_terms(kinematics(self.tree, q), self.rows, 0)

    def phi_q(self, q, cols: Sequence[int] | None = None, *, fast: bool | None = None):
        """Φ_q (..., m, len(cols)): column j = Φ̇ for the unit rate q̇ = e_j (the recursion is linear in q̇).

        The compiled path (``fast``, as in :meth:`phi`) evaluates the same product rule from the
        Jacobian columns of the joints on each row's paths."""
        q = joint_vector(self.tree, q, "q")
        cols = range(self.tree.nq) if cols is None else cols
        if _use_fast(self, fast, q):
            return _fast_program(self).phi(q, list(cols), jac=True)
        sym = bk.is_symbolic(q) or self.tree.is_symbolic
        E = bk.eye(self.tree.nq, object if sym else float)[list(cols)]
        kin = kinematics(self.tree, q[..., None, :], E)            # batch (..., ncols)
        return np.swapaxes(_eval_terms(kin, self.rows, 1), -1, -2)

    def bias(self, q, qd, *, fast: bool | None = None):
        """b(q, q̇) = Φ̈ at q̈ = 0, so that Φ̈ = Φ_q q̈ + b.  (..., m).

        The compiled path (``fast``, as in :meth:`phi`) runs the same formulas on
        :func:`linkwork.fast.fast_kinematics`."""
        q = joint_vector(self.tree, q, "q")
        qd = joint_vector(self.tree, qd, "qd")
        qdd = bk.zeros(qd.shape, bk.result_dtype(qd))
        if _use_fast(self, fast, q, qd):
            from .fast import fast_kinematics

            return _eval_terms(fast_kinematics(self.tree, q, qd, qdd), self.rows, 2)
        return _eval_terms(kinematics(self.tree, q, qd, qdd), self.rows, 2)

    # --------------------------------------------------------------- coordinates
    def coordinate_kinds(self) -> list:
        """Joint type ("R"/"P") of every tree coordinate."""
        return [self.tree.joint_type[self.tree.q_index.index(i)] for i in range(self.tree.nq)]

    def guess_vector(self, guess, batch=()) -> np.ndarray:
        """A full coordinate vector (..., nq) from a guess: None (the mechanism's home), a mapping
        joint name -> value, a :class:`LoopSolution`, or an array (..., nq) in ``q_names`` order.

        A driven distance that the mapping leaves out gets the distance between its points at
        the guessed configuration (a length of 0 would make its column of Φ_q vanish)."""
        nq = self.tree.nq
        if isinstance(guess, LoopSolution):
            return np.array(guess.q_tree, dtype=float)
        if guess is None or isinstance(guess, Mapping):
            g = dict(self.mechanism.home) if guess is None else dict(guess)
            out = np.zeros(nq)
            jn = {j.name: j for j in self.mechanism.joints}
            vals = []
            for k, v in g.items():
                if k in self.q_names:
                    vals.append(([self.q_names.index(k)], v))
                elif k in jn and jn[k] in self.tree_joints and jn[k].dof > 1:
                    vals.append(([self.q_names.index(c) for c in jn[k].coord_names], v))
                elif k in jn:
                    continue                    # a cut joint: not a coordinate, ignore
                else:
                    raise InputError(f"guess: unknown joint {k!r}; joints are {list(jn)}"
                                     + (f", driven distances {list(self.lengths)}" if self.lengths else ""))
            shapes = [np.shape(v) if len(c) == 1 else np.shape(v)[:-1] for c, v in vals]
            bshape = np.broadcast_shapes(*shapes) if shapes else ()
            out = np.zeros(bshape + (nq,))
            for cols, v in vals:
                v = np.asarray(v, dtype=float)
                if len(cols) == 1:
                    out[..., cols[0]] = v
                else:
                    if v.shape[-1:] != (len(cols),):
                        raise InputError(f"guess for a {len(cols)}-coordinate joint must have length {len(cols)}")
                    out[..., cols] = v
            missing = [d for d in self.lengths if d not in g]
            if missing:
                kin = kinematics(self.tree, out)
                for d in missing:
                    pa, pb = (self.tree.frame(x) for x in self.mechanism.driven_distances[d])
                    da = point_kinematics(kin, pb.body, pb.p_BF).p - point_kinematics(kin, pa.body, pa.p_BF).p
                    out[..., self.q_names.index(d)] = np.sqrt(np.sum(da * da, -1))
            return out
        g = np.asarray(guess, dtype=float)
        if g.ndim == 0 or g.shape[-1] != nq:
            raise InputError(f"guess must have length {nq} (the tree coordinates {list(self.q_names)}), "
                             f"got shape {g.shape}; or pass a mapping from joint names to values")
        if not np.all(np.isfinite(g)):
            raise InputError("guess contains NaN or infinite values")
        return g

    def random_passive(self, rng, shape) -> np.ndarray:
        """Random passive coordinates: angles uniform in (−π, π], slides uniform in ±2·scale,
        driven-distance lengths uniform in (0, 2·scale]."""
        kinds = self.coordinate_kinds()
        cols = [kinds[i] for i in self.passive]
        u = rng.uniform(-1.0, 1.0, size=tuple(shape) + (len(cols),))
        span = np.array([np.pi if k == "R" else 2 * self.scale for k in cols])
        length = np.array([self.q_names[i] in self.lengths for i in self.passive], dtype=bool)
        return np.where(length, (1.0 + u) / 2 * 2 * self.scale + 1e-3 * self.scale, u * span)


# ----------------------------------------------------------------------------- compiled rows (numeric)
# The rows u·w − u2·w2 − c and their Jacobian, evaluated from the poses of fast_kinematics by the
# product rule with the Jacobian columns of the joints on each vector's path (jacobians.py defines
# them as the velocity of the unit rate q̇ = e_j; in W, z_j the joint axis, p_J its origin):
#     R joint:  ∂(p_Q)/∂q_j = z_j × (p_Q − p_J),   ∂(R n)/∂q_j = z_j × (R n)
#     P joint:  ∂(p_Q)/∂q_j = z_j
# so that, with y the other vector of the product,  y·∂x/∂q_j = z_j·((Q − p_J) × y)  (R),  z_j·y  (P).
# For d = Q_b − Q_a a joint on both points' paths contributes z_j × d (R) or 0 (P): each difference
# vector's path is split into the common ancestors and the two private parts.
#
# Program (built once per LoopModel by _FastProgram):
#   BI (nb, 3) int   parent, joint code (0 fixed, 1 R, 2 P), q column
#   BF (nb, 6)       u = R_PJ z (the axis in the parent frame; z_W = R_WP u), p_PJ (p_J = p_WP + R_WP p_PJ)
#   VI (nv, 9) int   kind (0 direction, 1 difference), body a, body b, then (start, length) into PATH of
#                    the common R ancestors (a direction: its body's R ancestors), a's own, b's own path
#   VF (nv, 6)       direction: n (body frame) in 3:6;  difference: r_a in 0:3, r_b in 3:6
#   RI (m, 4) int    vectors u, w, u2, w2 of each row (u2 = w2 = −1: none);  RF (m,) the constant c
# Column plan (per column set): colpos (nq,) = position of each q column in cols, or −1;
#   NZ / NZS (m, 2): each row's nonzero column positions, ascending (start, length).

_JOINT_CODE = {"fixed": 0, "R": 1, "P": 2}


def _acc_py(Jr, kj, i, v, y0, y1, y2, s, VI, PATH, BI, colpos, zW, pJ, X, QA, QB):
    """Jr[kj, i, :] += s · y·∂x_v/∂q over the joints on vector v's path."""
    x0, x1, x2 = X[v, 0], X[v, 1], X[v, 2]
    c0, c1, c2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0          # x × y
    for h in range(VI[v, 3], VI[v, 3] + VI[v, 4]):                                  # common R ancestors
        j = PATH[h]
        col = colpos[BI[j, 2]]
        if col >= 0:
            Jr[kj, i, col] += s * (zW[j, 0] * c0 + zW[j, 1] * c1 + zW[j, 2] * c2)
    for side in range(2):
        st = VI[v, 5] if side == 0 else VI[v, 7]
        ln = VI[v, 6] if side == 0 else VI[v, 8]
        sg = -s if side == 0 else s
        for h in range(st, st + ln):
            j = PATH[h]
            col = colpos[BI[j, 2]]
            if col < 0:
                continue
            if BI[j, 1] == 1:
                if side == 0:
                    d0, d1, d2 = QA[v, 0] - pJ[j, 0], QA[v, 1] - pJ[j, 1], QA[v, 2] - pJ[j, 2]
                else:
                    d0, d1, d2 = QB[v, 0] - pJ[j, 0], QB[v, 1] - pJ[j, 1], QB[v, 2] - pJ[j, 2]
                e0, e1, e2 = d1 * y2 - d2 * y1, d2 * y0 - d0 * y2, d0 * y1 - d1 * y0
                Jr[kj, i, col] += sg * (zW[j, 0] * e0 + zW[j, 1] * e1 + zW[j, 2] * e2)
            else:
                Jr[kj, i, col] += sg * (zW[j, 0] * y0 + zW[j, 1] * y1 + zW[j, 2] * y2)


def _rows_py(R, p, k, BI, BF, VI, VF, PATH, RI, RF, colpos, NZ, NZS, do_jac, F, Jr, kf, zW, pJ, X, QA, QB):
    """Φ (m) into F[kf] and, if do_jac, Φ_q[:, cols] (m, nc) into Jr[kf], for configuration k of R, p.

    Only a row's nonzero columns (NZ) are cleared and written when NZS is non-empty (the solver's
    scratch); with an empty NZS every column is cleared (a dense result)."""
    nb = BI.shape[0]
    if do_jac:
        for i in range(1, nb):
            if BI[i, 1] != 0:
                P = BI[i, 0]
                u0, u1, u2 = BF[i, 0], BF[i, 1], BF[i, 2]
                x0, x1, x2 = BF[i, 3], BF[i, 4], BF[i, 5]
                for r in range(3):
                    g0, g1, g2 = R[k, P, r, 0], R[k, P, r, 1], R[k, P, r, 2]
                    zW[i, r] = g0 * u0 + g1 * u1 + g2 * u2
                    pJ[i, r] = p[k, P, r] + (g0 * x0 + g1 * x1 + g2 * x2)
    for v in range(VI.shape[0]):
        if VI[v, 0] == 0:
            b = VI[v, 2]
            n0, n1, n2 = VF[v, 3], VF[v, 4], VF[v, 5]
            for r in range(3):
                X[v, r] = R[k, b, r, 0] * n0 + R[k, b, r, 1] * n1 + R[k, b, r, 2] * n2
        else:
            a, b = VI[v, 1], VI[v, 2]
            for r in range(3):
                QA[v, r] = p[k, a, r] + (R[k, a, r, 0] * VF[v, 0] + R[k, a, r, 1] * VF[v, 1]
                                         + R[k, a, r, 2] * VF[v, 2])
                QB[v, r] = p[k, b, r] + (R[k, b, r, 0] * VF[v, 3] + R[k, b, r, 1] * VF[v, 4]
                                         + R[k, b, r, 2] * VF[v, 5])
                X[v, r] = QB[v, r] - QA[v, r]
    nc = Jr.shape[2]
    for i in range(RI.shape[0]):
        iu, iw, iu2, iw2 = RI[i, 0], RI[i, 1], RI[i, 2], RI[i, 3]
        f = X[iu, 0] * X[iw, 0] + X[iu, 1] * X[iw, 1] + X[iu, 2] * X[iw, 2]
        if iu2 >= 0:
            f -= X[iu2, 0] * X[iw2, 0] + X[iu2, 1] * X[iw2, 1] + X[iu2, 2] * X[iw2, 2]
        F[kf, i] = f - RF[i]
        if do_jac:
            if NZS.shape[0]:
                for h in range(NZS[i, 0], NZS[i, 0] + NZS[i, 1]):
                    Jr[kf, i, NZ[h]] = 0.0
            else:
                for c in range(nc):
                    Jr[kf, i, c] = 0.0
            # d(u·w) = w·du + u·dw (= 2 u·du for u = w, a distance row), minus the same for u2·w2
            for t in range(4):
                if t == 0:
                    v, o, sg = iu, iw, 2.0 if iu == iw else 1.0
                elif t == 1:
                    if iu == iw:
                        continue
                    v, o, sg = iw, iu, 1.0
                elif t == 2:
                    if iu2 < 0:
                        continue
                    v, o, sg = iu2, iw2, -2.0 if iu2 == iw2 else -1.0
                else:
                    if iu2 < 0 or iu2 == iw2:
                        continue
                    v, o, sg = iw2, iu2, -1.0
                _acc_nb(Jr, kf, i, v, X[o, 0], X[o, 1], X[o, 2], sg, VI, PATH, BI, colpos, zW, pJ, X, QA, QB)


def _phi_kernel_py(R, p, BI, BF, VI, VF, PATH, RI, RF, colpos, do_jac, F, J, lo, hi):
    """Rows lo..hi of F (N, m) and J (N, m, nc) from the poses R, p of those configurations (rows 0..)."""
    nb, nv = BI.shape[0], VI.shape[0]
    zW, pJ = np.zeros((nb, 3)), np.zeros((nb, 3))
    X, QA, QB = np.zeros((nv, 3)), np.zeros((nv, 3)), np.zeros((nv, 3))
    NZ, NZS = np.zeros(0, np.int64), np.zeros((0, 2), np.int64)
    for k in range(lo, hi):
        _rows_nb(R, p, k - lo, BI, BF, VI, VF, PATH, RI, RF, colpos, NZ, NZS, do_jac, F, J, k, zW, pJ, X, QA, QB)


def _lm_kernel_py(R, p, BI, BF, VI, VF, PATH, RI, RF, colpos, cols, NZ, NZS, FC, first, want_step, tol,
                  q, qt, F, J, mu, r, it, grad, ss, lo, hi):
    """One Levenberg–Marquardt iteration of configurations lo..hi (R, p: the poses at their trial qt).

    Exactly _lm's arithmetic per sample: accept the trial if |Φ|² fell (μ /= 3, else μ *= 8, clipped to
    [1e-12, 1e12]); then, unless converged, the stationarity measure and the next trial
    qt = q + Δ, (JᵀJ + μ D) Δ = −JᵀΦ, D = diag(JᵀJ) + 1e-12, by Cholesky (a failed factorization
    gives Δ = 0: the trial is rejected and μ grows).  ``first``: R, p are at the start q (= qt).
    J is kept packed (the rows' nonzeros NZ); the normal matrix and its Cholesky factor live in
    the profile FC (FC[a]: the first column of row a), so sparse, banded couplings cost in
    proportion to their profile, not to nc³.
    """
    nb, nv, m, nc = BI.shape[0], VI.shape[0], RI.shape[0], cols.shape[0]
    zW, pJ = np.zeros((nb, 3)), np.zeros((nb, 3))
    X, QA, QB = np.zeros((nv, 3)), np.zeros((nv, 3)), np.zeros((nv, 3))
    Ft, Jt = np.zeros((1, m)), np.zeros((1, m, nc))
    A, g = np.zeros((nc, nc)), np.zeros(nc)
    nq = q.shape[1]
    for k in range(lo, hi):
        _rows_nb(R, p, k - lo, BI, BF, VI, VF, PATH, RI, RF, colpos, NZ, NZS, True, Ft, Jt, 0, zW, pJ, X, QA, QB)
        s2 = 0.0
        rm = 0.0
        for i in range(m):
            s2 += Ft[0, i] * Ft[0, i]
            a_ = abs(Ft[0, i])
            if a_ > rm or a_ != a_:
                rm = a_
        accept = True if first else s2 < ss[k]
        if not first:
            it[k] += 1
            mu[k] = min(max(mu[k] / 3.0 if accept else mu[k] * 8.0, 1e-12), 1e12)
        if accept:
            if not first:
                for c in range(nq):
                    q[k, c] = qt[k, c]
            for i in range(m):
                F[k, i] = Ft[0, i]
                for h in range(NZS[i, 0], NZS[i, 0] + NZS[i, 1]):
                    J[k, h] = Jt[0, i, NZ[h]]
            ss[k] = s2
            r[k] = rm
        if not want_step or r[k] <= tol or nc == 0:
            continue
        for a_ in range(nc):
            g[a_] = 0.0
            for b_ in range(FC[a_], a_ + 1):
                A[a_, b_] = 0.0
        for i in range(m):
            fi = F[k, i]
            e = NZS[i, 0] + NZS[i, 1]
            for h in range(NZS[i, 0], e):
                ca = NZ[h]
                ja = J[k, h]
                g[ca] += ja * fi
                for h2 in range(h, e):
                    A[NZ[h2], ca] += ja * J[k, h2]                  # lower triangle: NZ ascending
        tr = 0.0
        gn = 0.0
        for a_ in range(nc):
            tr += A[a_, a_]
            gn += g[a_] * g[a_]
        den = math.sqrt(tr * ss[k])
        grad[k] = math.sqrt(gn) / (den if den > 1e-300 else 1e-300)
        for a_ in range(nc):
            A[a_, a_] += mu[k] * (A[a_, a_] + 1e-12)
        ok = True
        for i2 in range(nc):                                        # Cholesky in the profile, row by row
            f0 = FC[i2]
            for j in range(f0, i2):
                s = A[i2, j]
                for h in range(max(f0, FC[j]), j):
                    s -= A[i2, h] * A[j, h]
                A[i2, j] = s / A[j, j]
            s = A[i2, i2]
            for h in range(f0, i2):
                s -= A[i2, h] * A[i2, h]
            if not s > 0.0:
                ok = False
                break
            A[i2, i2] = math.sqrt(s)
        if ok:
            for i2 in range(nc):                                    # L y = −g
                s = -g[i2]
                for h in range(FC[i2], i2):
                    s -= A[i2, h] * g[h]
                g[i2] = s / A[i2, i2]
            for i2 in range(nc - 1, -1, -1):                        # Lᵀ Δ = y, column by column
                g[i2] = g[i2] / A[i2, i2]
                for h in range(FC[i2], i2):
                    g[h] -= A[i2, h] * g[i2]
        for c in range(nq):
            qt[k, c] = q[k, c]
        if ok:
            for a_ in range(nc):
                qt[k, cols[a_]] += g[a_]


_acc_nb = _rows_nb = _phi_kernel_nb = _lm_kernel_nb = None
_NUMBA_OK = None
_KERNEL_LOCK = threading.Lock()


def _numba_available() -> bool:
    global _NUMBA_OK
    if _NUMBA_OK is None:
        try:
            import numba  # noqa: F401
            _NUMBA_OK = True
        except ImportError:
            _NUMBA_OK = False
    return _NUMBA_OK


def _kernels():
    """(phi kernel, LM kernel), compiled on first use (or loaded from Numba's on-disk cache)."""
    global _acc_nb, _rows_nb, _phi_kernel_nb, _lm_kernel_nb
    if _lm_kernel_nb is None:
        with _KERNEL_LOCK:
            if _lm_kernel_nb is None:
                import numba

                opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")
                _acc_nb = numba.njit(inline="always", **opts)(_acc_py)
                _rows_nb = numba.njit(inline="always", **opts)(_rows_py)
                _phi_kernel_nb = numba.njit(**opts)(_phi_kernel_py)
                _lm_kernel_nb = numba.njit(**opts)(_lm_kernel_py)
    return _phi_kernel_nb, _lm_kernel_nb


def _use_fast(lm: "LoopModel", fast, *arrays) -> bool:
    """Whether Φ, Φ_q, the bias and the solver take the compiled path: numeric model, real inputs, Numba."""
    if fast is False:
        return False
    ok = not lm.tree.is_symbolic and all(isinstance(a, np.ndarray) and a.dtype.kind == "f" for a in arrays)
    if fast is True:
        if not _numba_available():
            raise ImportError("fast=True needs Numba (pip install numba); fast=None falls back to the reference")
        if not ok:
            raise InputError("fast=True needs a numeric mechanism and real inputs; fast=None uses the reference "
                             "path (symbolic, complex) instead")
        return True
    return ok and _numba_available()


_BLOCK = 1024            # configurations per kernel call (poses of one block stay in cache)
_PARALLEL_MIN = 4096     # below this everything runs in the calling thread


def _over_blocks(n: int, task) -> None:
    """task(lo, hi) over [0, n) in blocks of _BLOCK, on linkwork.fast's thread pool when n is large."""
    from .fast import _pool, default_threads

    threads = default_threads()
    if n < _PARALLEL_MIN or threads == 1:
        for lo in range(0, n, _BLOCK):
            task(lo, min(n, lo + _BLOCK))
        return
    per = -(-n // threads)

    def run(lo0, hi0):
        for lo in range(lo0, hi0, _BLOCK):
            task(lo, min(hi0, lo + _BLOCK))

    futures = [_pool(threads).submit(run, lo, min(n, lo + per)) for lo in range(0, n, per)]
    for f in futures:
        f.result()


class _FastProgram:
    """The rows of a numeric LoopModel as flat arrays for the compiled kernels (see the header above)."""

    def __init__(self, lm: "LoopModel"):
        tree = lm.tree
        nb = tree.n_bodies
        self.tree = tree
        self.m = len(lm.rows)
        BI = np.zeros((nb, 3), np.int64)
        BF = np.zeros((nb, 6))
        for i in range(1, nb):
            BI[i] = (tree.parent[i], _JOINT_CODE[tree.joint_type[i]], max(tree.q_index[i], 0))
            BF[i, :3] = np.asarray(tree.R_PJ[i], float) @ np.asarray(tree.axis[i], float)
            BF[i, 3:] = np.asarray(tree.p_PJ[i], float)
        moving = [tree.joint_type[i] != "fixed" for i in range(nb)]

        def path(b):
            return [i for i in tree.ancestors(b) if i > 0 and moving[i]]

        index: dict = {}
        VI, VF, PATH = [], [], []

        def seg(bodies):
            st = len(PATH)
            PATH.extend(bodies)
            return [st, len(bodies)]

        def vec(term):
            key = id(term)
            if key not in index:
                if term[0] == "dir":
                    b = int(term[1])
                    rot = [i for i in path(b) if tree.joint_type[i] == "R"]
                    VI.append([0, -1, b] + seg(rot) + seg([]) + seg([]))
                    VF.append([0.0, 0.0, 0.0] + [float(x) for x in term[2]])
                else:
                    _, a, ra, b, rb = term
                    pa, pb = path(int(a)), path(int(b))
                    n = 0
                    while n < min(len(pa), len(pb)) and pa[n] == pb[n]:
                        n += 1
                    common = [i for i in pa[:n] if tree.joint_type[i] == "R"]
                    VI.append([1, int(a), int(b)] + seg(common) + seg(pa[n:]) + seg(pb[n:]))
                    VF.append([float(x) for x in ra] + [float(x) for x in rb])
                index[key] = len(VI) - 1
            return index[key]

        RI, RF, self.row_cols = [], [], []
        for row in lm.rows:
            ids = [vec(row.u), vec(row.w)] + ([vec(row.u2), vec(row.w2)] if row.u2 is not None else [-1, -1])
            RI.append(ids)
            RF.append(float(row.c))
            qc = set()
            for v in ids:
                if v >= 0:
                    st, ln = VI[v][3], VI[v][4]
                    segs = [PATH[st:st + ln], PATH[VI[v][5]:VI[v][5] + VI[v][6]], PATH[VI[v][7]:VI[v][7] + VI[v][8]]]
                    qc.update(int(BI[j, 2]) for s in segs for j in s)
            self.row_cols.append(sorted(qc))
        self.BI, self.BF = BI, BF
        self.VI = np.array(VI, np.int64).reshape(-1, 9)
        self.VF = np.array(VF, float).reshape(-1, 6)
        self.PATH = np.array(PATH, np.int64)
        self.RI = np.array(RI, np.int64).reshape(-1, 4)
        self.RF = np.array(RF, float)
        self._plans: dict = {}

    def plan(self, cols, reorder: bool = False):
        """(colpos, cols, NZ, NZS, FC) for a column set: the position of each q column (−1: not a
        column), the columns in position order, each row's nonzero positions (ascending) and the
        first column FC[a] of row a of the normal matrix's profile.  ``reorder`` (the solver) may
        permute the positions — reverse Cuthill–McKee when it shrinks the profile; Φ_q's own
        column order is kept otherwise."""
        key = (tuple(int(c) for c in cols), bool(reorder))
        if key not in self._plans:
            cols = list(key[0])
            nq, nc = self.tree.nq, len(cols)
            pos_of = {c: a for a, c in enumerate(cols)}
            rows = [sorted(pos_of[c] for c in qc if c in pos_of) for qc in self.row_cols]

            def profile(order):          # FC in the positions `order` (old position -> new position)
                fc = np.arange(nc)
                for r in rows:
                    if r:
                        new = [order[a] for a in r]
                        lo = min(new)
                        for a in new:
                            fc[a] = min(fc[a], lo)
                return fc

            order = np.arange(nc)
            fc = profile(order)
            if reorder and nc > 2:
                from scipy.sparse import csr_matrix
                from scipy.sparse.csgraph import reverse_cuthill_mckee

                ij = [(a, b) for r in rows for a in r for b in r]
                if ij:
                    a_, b_ = np.array(ij).T
                    G = csr_matrix((np.ones(len(ij)), (a_, b_)), shape=(nc, nc))
                    perm = np.asarray(reverse_cuthill_mckee(G, symmetric_mode=True))
                    alt = np.empty(nc, np.int64)
                    alt[perm] = np.arange(nc)            # old position -> new position
                    fc_alt = profile(alt)
                    if np.sum(np.arange(nc) - fc_alt) < np.sum(np.arange(nc) - fc):
                        order, fc = alt, fc_alt
            colv = np.empty(nc, np.int64)
            colv[order] = cols
            colpos = np.full(max(nq, 1), -1, np.int64)
            colpos[colv] = np.arange(nc)
            NZ, NZS = [], []
            for r in rows:
                new = sorted(int(order[a]) for a in r)
                NZS.append([len(NZ), len(new)])
                NZ.extend(new)
            self._plans[key] = (colpos, colv, np.array(NZ, np.int64), np.array(NZS, np.int64).reshape(-1, 2),
                                np.asarray(fc, np.int64))
        return self._plans[key]

    def args(self):
        return self.BI, self.BF, self.VI, self.VF, self.PATH, self.RI, self.RF

    def poses(self, q):
        from .fast import fast_kinematics

        kin = fast_kinematics(self.tree, q, threads=1)
        return kin.R_WB, kin.p_WB

    def phi(self, q: np.ndarray, cols=None, jac: bool = False):
        """Φ (..., m) or, with jac, Φ_q[..., cols] (..., m, nc) of real q (..., nq)."""
        phi_k, _ = _kernels()
        nq = self.tree.nq
        cols = range(nq) if cols is None else cols
        colpos, colv, _, _, _ = self.plan(cols)
        batch = q.shape[:-1]
        N = int(np.prod(batch, dtype=np.int64))
        qf = np.ascontiguousarray(q.reshape(N, nq), dtype=float)
        F = np.empty((N, self.m))
        J = np.empty((N, self.m, len(colv) if jac else 0))
        args = self.args()

        def task(lo, hi):
            R, p = self.poses(qf[lo:hi])
            phi_k(R, p, *args, colpos, jac, F, J, lo, hi)

        _over_blocks(N, task)
        return J.reshape(batch + J.shape[1:]) if jac else F.reshape(batch + (self.m,))


def _tree_kinematics(lm: "LoopModel", q, qd=None, qdd=None) -> Kinematics:
    """kinematics(lm.tree, q, qd, qdd) — by linkwork.fast when the compiled path applies (same values)."""
    arrays = [np.asarray(x) for x in (q, qd, qdd) if x is not None]
    if _use_fast(lm, None, *arrays):
        from .fast import fast_kinematics

        return fast_kinematics(lm.tree, q, qd, qdd)
    return kinematics(lm.tree, q, qd, qdd)


def _fast_program(lm: "LoopModel") -> _FastProgram:
    key = "_fastprog"
    if key not in lm.__dict__:
        object.__setattr__(lm, key, _FastProgram(lm))
    return lm.__dict__[key]


def _lm_fast(lm: "LoopModel", q0: np.ndarray, cols: Sequence[int], tol: float, max_iter: int):
    """_lm on the compiled kernels: the same iterates, one pose evaluation per iteration, and the
    converged samples leave the working set (compacted) after every iteration."""
    _, lm_k = _kernels()
    prog = _fast_program(lm)
    colpos, colv, NZ, NZS, FC = prog.plan(cols, reorder=True)
    args = prog.args()
    q = np.array(q0, dtype=float, copy=True)
    batch, nq, m, nc = q.shape[:-1], q.shape[-1], prog.m, len(colv)
    N = int(np.prod(batch, dtype=np.int64))
    qf = q.reshape(N, nq)
    r_out = np.zeros(N)
    it_out = np.zeros(N, dtype=int)
    grad_out = np.full(N, np.inf)
    per = 2 * nq + m + len(NZ) + 8                       # doubles of working state per sample
    block = int(min(1 << 16, max(4096, (8 << 20) // per)))
    for b0 in range(0, N, block):
        b1 = min(N, b0 + block)
        n = b1 - b0
        idx = np.arange(b0, b1)
        qs = qf[b0:b1].copy()
        qt = qs.copy()
        F = np.empty((n, m))
        J = np.empty((n, len(NZ)))                   # packed: the rows' nonzeros
        mu = np.full(n, 1e-6)
        r = np.zeros(n)
        it = np.zeros(n, dtype=np.int64)
        grad = np.full(n, np.inf)
        ss = np.zeros(n)

        def sweep(first, want_step):
            def task(lo, hi):
                R, p = prog.poses(qt[lo:hi])
                lm_k(R, p, *args, colpos, colv, NZ, NZS, FC, first, want_step, tol, qs, qt, F, J, mu, r, it, grad,
                     ss, lo, hi)
            _over_blocks(len(qs), task)

        sweep(True, max_iter > 0)
        for k in range(max_iter):
            done = r <= tol
            if nc == 0:
                break
            if done.any():                            # the converged leave the working set
                qf[idx[done]] = qs[done]
                r_out[idx[done]], it_out[idx[done]], grad_out[idx[done]] = r[done], it[done], grad[done]
                keep = ~done
                idx, qs, qt, F, J = idx[keep], qs[keep], qt[keep], F[keep], J[keep]
                mu, r, it, grad, ss = mu[keep], r[keep], it[keep], grad[keep], ss[keep]
                if not len(idx):
                    break
            sweep(False, k < max_iter - 1)
        qf[idx] = qs
        r_out[idx], it_out[idx], grad_out[idx] = r, it, grad
    r_out, it_out, grad_out = r_out.reshape(batch), it_out.reshape(batch), grad_out.reshape(batch)
    conv = r_out <= tol
    stalled = ~conv & (grad_out < 1e-6)
    if not batch:                     # one configuration: NumPy scalars, as the reference gives
        return q, r_out[()], it_out[()], conv[()], stalled[()]
    return q, r_out, it_out, conv, stalled


# ----------------------------------------------------------------------------- numerics
def _lm(lm: LoopModel, q0: np.ndarray, cols: Sequence[int], tol: float, max_iter: int, fast: bool | None = None):
    """Batched Levenberg–Marquardt on the coordinates ``cols`` of q (the others stay fixed).

        (J ᵀJ + μ D) Δ = −Jᵀ Φ,   J = Φ_q[..., cols],   D = diag(JᵀJ) + ε

    μ shrinks (×⅓) after a step that lowers |Φ| and grows (×8) after one that does
    not, per sample (``np.where``, no per-sample branches).  Returns
    (q, |Φ|∞, iterations, converged, stalled) with stalled = |JᵀΦ| ≪ |J| |Φ| at |Φ| > tol:
    a least-squares local minimum, i.e. no assembly from this start.

    With the compiled path (``fast``, see :meth:`LoopModel.phi`) the same iteration runs per
    sample in :func:`_lm_fast`; this NumPy loop is the reference.
    """
    cols = list(cols)
    if _use_fast(lm, fast, np.asarray(q0, dtype=float)):
        return _lm_fast(lm, q0, cols, tol, max_iter)
    q = np.array(q0, dtype=float, copy=True)
    batch = q.shape[:-1]
    mu = np.full(batch, 1e-6)
    F = lm.phi(q, fast=False)
    r = np.abs(F).max(axis=-1, initial=0.0)
    iters = np.zeros(batch, dtype=int)
    grad = np.full(batch, np.inf)
    n = len(cols)
    I = np.eye(n)
    for _ in range(max_iter):
        done = r <= tol
        if np.all(done) or n == 0:
            break
        J = lm.phi_q(q, cols, fast=False)
        g = (np.swapaxes(J, -1, -2) @ F[..., None])[..., 0]
        H = np.swapaxes(J, -1, -2) @ J
        # stationarity: the cosine between Φ and the range of J (0 at a least-squares minimum)
        grad = np.sqrt(np.sum(g * g, -1)) / np.maximum(
            1e-300, np.sqrt(np.trace(H, axis1=-2, axis2=-1) * np.sum(F * F, -1)))
        D = np.diagonal(H, axis1=-2, axis2=-1)[..., None, :] * I + 1e-12 * I
        step = -np.linalg.solve(H + mu[..., None, None] * D, g[..., None])[..., 0]
        q_try = q.copy()
        q_try[..., cols] += step
        F_try = lm.phi(q_try, fast=False)
        r_try = np.abs(F_try).max(axis=-1, initial=0.0)
        ok = np.sum(F_try * F_try, -1) < np.sum(F * F, -1)
        accept = ok & ~done
        q = np.where(accept[..., None], q_try, q)
        F = np.where(accept[..., None], F_try, F)
        r = np.where(accept, r_try, r)
        mu = np.clip(np.where(accept, mu / 3, mu * 8), 1e-12, 1e12)
        iters = iters + (~done)
    conv = r <= tol
    stalled = ~conv & (grad < 1e-6)
    return q, r, iters, conv, stalled


def _svd(M):
    return np.linalg.svd(M, compute_uv=False) if M.shape[-1] and M.shape[-2] else np.zeros(M.shape[:-2] + (0,))


def _rank(s, ref, tol):
    return np.sum(s > tol * np.maximum(ref, 1.0)[..., None], axis=-1)


@dataclass(frozen=True, eq=False)
class SingularityReport:
    """Singularity classification per sample (batch shape ``...``), Gosselin–Angeles style.

    With the passive coordinates split into the output o (``output``) and the
    internal rest i, Φ_a q̇_a + Φ_o q̇_o + Φ_i q̇_i = 0 and

    * ``direct`` (forward-kinematic, type II): rank Φ_p < n_p — the passive joints
      can move with the actuators locked; Φ_p q̇_p = −Φ_a q̇_a does not fix q̇_p.
    * ``inverse`` (type I): rank [Φ_a Φ_i] < n_a + n_i — some actuator motion
      q̇_a ≠ 0 leaves the output still (the output is at a limit / dead point).
      With every passive coordinate as output this is rank Φ_a < n_a.

    ``sigma_p``/``sigma_a`` are the smallest singular values of Φ_p and [Φ_a Φ_i]
    relative to |Φ_q|.
    """

    direct: np.ndarray
    inverse: np.ndarray
    rank_p: np.ndarray
    rank_a: np.ndarray
    sigma_p: np.ndarray
    sigma_a: np.ndarray

    @property
    def singular(self):
        return self.direct | self.inverse

    def describe(self, index=()) -> str:
        kinds = []
        if np.asarray(self.direct)[index]:
            kinds.append(f"direct (forward-kinematic) singularity: rank Φ_p = {np.asarray(self.rank_p)[index]}, "
                         f"σ_min(Φ_p) = {np.asarray(self.sigma_p)[index]:.3g}")
        if np.asarray(self.inverse)[index]:
            kinds.append(f"inverse singularity: an actuator motion leaves the output still "
                         f"(rank [Φ_a Φ_i] = {np.asarray(self.rank_a)[index]}, σ_min = {np.asarray(self.sigma_a)[index]:.3g})")
        return "; ".join(kinds) or "not singular"


def classify_singularity(lm_or_mech, q, tol: float = 1e-8, output: Sequence[str] | None = None) -> SingularityReport:
    """Classify q (..., nq) as direct and/or inverse singular from SVDs of Φ_p and [Φ_a Φ_i].

    ``output``: names of the passive coordinates that are the output (default: the
    mechanism's ``output_coords``, else all passive coordinates).
    """
    lm = lm_or_mech.compile() if isinstance(lm_or_mech, Mechanism) else lm_or_mech
    out = output if output is not None else lm.mechanism.output_coords
    out_cols = list(lm.passive) if out is None else [lm.q_names.index(n) for n in out]
    internal = [c for c in lm.passive if c not in out_cols]
    J = lm.phi_q(np.asarray(q, dtype=float))
    ref = np.sqrt(np.sum(J * J, axis=(-1, -2)))
    Jp, Ja = J[..., list(lm.passive)], J[..., list(lm.actuated) + internal]
    sp_, sa = _svd(Jp), _svd(Ja)
    rp, ra = _rank(sp_, ref, tol), _rank(sa, ref, tol)

    def smin(s):
        return s[..., -1] / np.maximum(ref, 1e-300) if s.shape[-1] else np.full(s.shape[:-1], np.inf)

    # with no passive output (a tree, or every coordinate actuated) no actuator motion can leave an output still
    inverse = (ra < Ja.shape[-1]) & bool(out_cols)
    return SingularityReport(rp < len(lm.passive), inverse, rp, ra, smin(sp_), smin(sa))


# ----------------------------------------------------------------------------- results
def _wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


def _cut_joint_value(j: _Joint, kin: Kinematics, tree: Model):
    """Value of a cut joint's coordinate(s) from the relative pose of its two frames."""
    P, C = tree.body_index(j.parent), tree.body_index(j.child)
    R_WJP = kin.R_WB[..., P, :, :] @ j.R_PJ
    R_WJC = kin.R_WB[..., C, :, :] @ j.R_CJ
    p_WJP = kin.p_WB[..., P, :] + matvec(kin.R_WB[..., P, :, :], j.p_PJ)
    p_WJC = kin.p_WB[..., C, :] + matvec(kin.R_WB[..., C, :, :], j.p_CJ)
    Rr = transpose(R_WJP) @ R_WJC
    pr = matvec(transpose(R_WJP), p_WJC - p_WJP)
    t = j.type

    def angle(k):
        n1, n2 = _perp_pair(k)
        m = matvec(Rr, n1)
        return np.arctan2(m @ n2, m @ n1)

    if t == "R":
        return angle(j.axes[0])
    if t == "P":
        return pr @ np.asarray(j.axes[0], float)
    if t == "cylindrical":
        return np.stack([angle(j.axes[0]), pr @ np.asarray(j.axes[0], float)], -1)
    default = [np.asarray(a, float) for _, a in COMPOSITE_JOINTS.get(t, ())]
    same = all(np.allclose(np.asarray(a, float), d) for a, d in zip(j.axes, default))
    if t == "spherical" and same:     # R = Rx(a) Ry(b) Rz(c)
        return np.stack([np.arctan2(-Rr[..., 1, 2], Rr[..., 2, 2]), np.arcsin(np.clip(Rr[..., 0, 2], -1, 1)),
                         np.arctan2(-Rr[..., 0, 1], Rr[..., 0, 0])], -1)
    if t == "universal" and same:     # R = Rx(a) Ry(b)
        return np.stack([np.arctan2(Rr[..., 2, 1], Rr[..., 1, 1]), np.arctan2(Rr[..., 0, 2], Rr[..., 0, 0])], -1)
    if t == "fixed":
        return np.zeros(Rr.shape[:-2] + (0,))
    return np.full(Rr.shape[:-2] + (j.dof,), np.nan)


def _point_frame_pose(lm: LoopModel, kin: Kinematics, name: str, order: int = 0):
    from .platform import frame_from_points

    pts, xi, sense = lm.mechanism.point_frames[name]
    pks = [point_kinematics(kin, lm.tree.frame(p).body, lm.tree.frame(p).p_BF) for p in pts]
    P = np.stack([pk.p for pk in pks], -2)
    V = np.stack([pk.v for pk in pks], -2) if order >= 1 else None
    A = np.stack([pk.a for pk in pks], -2) if order >= 2 else None
    return frame_from_points(P, V, A, x_point=xi, x_sense=sense)


@dataclass(frozen=True, eq=False)
class LoopSolution:
    """Solved positions of a closed-loop mechanism, batched over ``...``.

    ``q_tree`` (..., nq): tree coordinates (``model.q_names``); ``q`` maps every
    joint name to its value (composite joints: (..., k); cut joints: computed from
    the relative pose of their frames) and every driven distance to its length;
    ``residual`` |Φ|∞, ``iterations`` and
    ``converged`` per sample; ``kinematics`` the poses of every tree body.
    """

    model: LoopModel
    q_tree: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray

    @property
    def batch_shape(self):
        return self.q_tree.shape[:-1]

    @property
    def kinematics(self) -> Kinematics:
        return _tree_kinematics(self.model, self.q_tree)

    @property
    def q(self) -> dict:
        out = {}
        tree = self.model.tree
        kin = None
        for j in self.model.mechanism.joints:
            if j in self.model.tree_joints:
                cols = [tree.q_position(c) for c in j.coord_names]
                if j.type == "fixed":
                    continue
                out[j.name] = self.q_tree[..., cols[0]] if len(cols) == 1 else self.q_tree[..., cols]
            else:
                kin = kin or self.kinematics
                if j.type != "fixed":
                    out[j.name] = _cut_joint_value(j, kin, tree)
        for d in self.model.lengths:
            out[d] = self.q_tree[..., tree.q_position(d)]
        return out

    def pose(self, name: str):
        """(R_WF (..., 3, 3), p_WF (..., 3)) of a body, a named point (R_WF = R_WB R_BF; R_BF = I unless
        the point was given an orientation) or a point frame."""
        if name in self.model.mechanism.point_frames:
            f = _point_frame_pose(self.model, self.kinematics, name)
            return f.R, f.p
        kin = self.kinematics
        f = self.model.tree.frame(name)
        R = kin.R_WB[..., f.body, :, :] @ f.R_BF
        return R, kin.p_WB[..., f.body, :] + matvec(kin.R_WB[..., f.body, :, :], f.p_BF)

    def point(self, name: str):
        """Position (..., 3) in W of a named point or body origin."""
        return self.pose(name)[1]

    def singularity(self, tol: float = 1e-8) -> SingularityReport:
        return classify_singularity(self.model, self.q_tree, tol)

    def motion(self, qd, qdd=None) -> "LoopMotion":
        """Velocities (and accelerations) for actuated rates ``qd`` (mapping), see :func:`motion`."""
        return motion(self, qd, qdd)

    def __getitem__(self, idx) -> "LoopSolution":
        idx = idx if isinstance(idx, tuple) else (idx,)
        return LoopSolution(self.model, self.q_tree[idx], self.residual[idx], self.iterations[idx],
                            self.converged[idx])


def _actuated_values(lm: LoopModel, actuated: Mapping, what: str):
    if not isinstance(actuated, Mapping):
        raise InputError(f"{what} must map actuated joint names to values, got {type(actuated).__name__}")
    names = list(actuated)
    known = _input_names(lm.mechanism)
    unknown = [k for k in names if k not in known]
    if unknown:
        raise InputError(f"{what}: unknown joint(s) {unknown}; {_known_text(lm.mechanism)}")
    missing = [k for k in lm.actuated_names if k not in actuated]
    extra = [k for k in names if k not in lm.actuated_names]
    if missing or extra:
        raise InputError(f"{what}: the actuated joints are {list(lm.actuated_names)}; "
                         f"missing {missing}, not actuated {extra}")
    vals = [np.asarray(actuated[k], dtype=float) for k in lm.actuated_names]
    for k, v in zip(lm.actuated_names, vals):
        if not np.all(np.isfinite(v)):
            raise InputError(f"{what}: value of {k!r} contains NaN or infinite values")
    shape = np.broadcast_shapes(*[v.shape for v in vals]) if vals else ()
    return np.stack([np.broadcast_to(v, shape) for v in vals], -1) if vals else np.zeros(shape + (0,))


def _input_names(mech: Mechanism) -> list:
    """Names that may be inputs: the joints and the driven distances."""
    return [j.name for j in mech.joints] + list(mech.driven_distances)


def _known_text(mech: Mechanism) -> str:
    txt = f"joints are {[j.name for j in mech.joints]}"
    return txt + (f", driven distances {list(mech.driven_distances)}" if mech.driven_distances else "")


def _resolve(mechanism, actuated: Mapping):
    """The compiled model for the actuated names (the declared set, or the mapping's keys)."""
    if not isinstance(mechanism, Mechanism):
        raise InputError(f"expected a Mechanism, got {type(mechanism).__name__}")
    if not isinstance(actuated, Mapping):
        raise InputError(f"actuated must map joint names to values, got {type(actuated).__name__}")
    known = _input_names(mechanism)
    unknown = [k for k in actuated if k not in known]
    if unknown:
        raise InputError(f"actuated: unknown joint(s) {unknown}; {_known_text(mechanism)}")
    names = mechanism.actuated or tuple(actuated)
    lm = mechanism.compile(names)
    mob = _mobility_cached(lm)
    if len(names) != mob:
        word = "too many" if len(names) > mob else "too few"
        raise InputError(f"{word} actuated joints: {list(names)} are {len(names)}, but the mechanism's mobility "
                         f"(nq − rank Φ_q at an assembled configuration) is {mob}")
    return lm


def _mobility_cached(lm: LoopModel) -> int:
    key = "_mob"
    if key not in lm.__dict__:
        from .mobility import rank_mobility

        object.__setattr__(lm, key, rank_mobility(lm)[0])
    return lm.__dict__[key]


def solve(mechanism: Mechanism, actuated: Mapping, guess=None, *, tol: float = 1e-12, max_iter: int = 60,
          raise_on_failure: bool = True, fast: bool | None = None) -> LoopSolution:
    """Solve Φ(q_a, q_p) = 0 for the passive coordinates, batched over the actuated values.

    ``actuated`` maps each actuated joint (or driven distance) to a value or an array
    (a batch, shapes broadcast); ``guess`` is None (the mechanism's ``home``), a mapping
    of joint names, a previous :class:`LoopSolution` or a full coordinate array; it
    selects the assembly mode — a previous solution of nearby inputs (a warm start along
    a trajectory) typically converges in 2 iterations.  Damped Newton
    (Levenberg–Marquardt) per sample:

        (Φ_pᵀ Φ_p + μ D) Δq_p = −Φ_pᵀ Φ

    Each sample converges on its own (its μ, its iteration count) and leaves the
    batch when |Φ|∞ ≤ ``tol``.  ``fast``: None (default) runs the iteration in the
    compiled kernel when the mechanism is numeric and Numba is installed, False the
    NumPy reference (the same iterates to rounding), True requires the kernel.

    Returns a :class:`LoopSolution` with ``residual``, ``iterations`` and
    ``converged`` per sample.  A sample that fails raises :class:`NoAssemblyError`
    (the residual stalled at a least-squares minimum > 0: no assembly from this
    start) or :class:`ConvergenceError`, both naming the residual — unless
    ``raise_on_failure=False``.
    """
    lm = _resolve(mechanism, actuated)
    qa = _actuated_values(lm, actuated, "actuated")
    g = lm.guess_vector(guess)
    batch = np.broadcast_shapes(qa.shape[:-1], g.shape[:-1])
    q0 = np.array(np.broadcast_to(g, batch + (lm.tree.nq,)), dtype=float)
    q0[..., list(lm.actuated)] = np.broadcast_to(qa, batch + (len(lm.actuated),))
    q, r, it, conv, stalled = _lm(lm, q0, lm.passive, tol, max_iter, fast)
    sol = LoopSolution(lm, q, r, it, conv)
    if raise_on_failure and not np.all(conv):
        bad = np.argwhere(~np.atleast_1d(conv))
        idx = tuple(bad[0]) if np.ndim(conv) else ()
        r0 = float(np.asarray(r)[idx])
        vals = {k: float(np.asarray(qa)[idx + (i,)]) for i, k in enumerate(lm.actuated_names)}
        where = f" (sample {idx}, {int(np.sum(~conv))} of {np.size(conv)} failed)" if np.ndim(conv) else ""
        if np.asarray(stalled)[idx]:
            raise NoAssemblyError(f"no assembly for actuated values {vals}{where}: the loop-closure residual "
                                  f"stalls at |Φ|∞ = {r0:.3g} > tol {tol:g} at a least-squares minimum "
                                  "(the loops cannot close from this guess; assembly_modes searches many starts)")
        raise ConvergenceError(f"loop-closure solve did not converge for actuated values {vals}{where}: "
                               f"|Φ|∞ = {r0:.3g} after {int(np.asarray(it)[idx])} iterations (tol {tol:g})")
    return sol


def _config_key(sol_q: np.ndarray, lm: LoopModel) -> np.ndarray:
    kin = _tree_kinematics(lm, sol_q)
    return np.concatenate([kin.p_WB.reshape(kin.p_WB.shape[:-2] + (-1,)) / lm.scale,
                           kin.R_WB.reshape(kin.R_WB.shape[:-3] + (-1,))], -1)


def _canonical(lm: LoopModel, q: np.ndarray) -> np.ndarray:
    """Wrap revolute coordinates to (−π, π], choose |b| ≤ π/2 for x-y-z spherical joints and
    |l| for driven distances."""
    q = np.array(q, dtype=float, copy=True)
    kinds = lm.coordinate_kinds()
    for j in lm.tree_joints:
        if j.type == "spherical":
            c = [lm.q_names.index(n) for n in j.coord_names]
            b = _wrap(q[..., c[1]])
            flip = np.abs(b) > np.pi / 2
            q[..., c[0]] = np.where(flip, q[..., c[0]] + np.pi, q[..., c[0]])
            q[..., c[1]] = np.where(flip, np.pi - b, b)
            q[..., c[2]] = np.where(flip, q[..., c[2]] + np.pi, q[..., c[2]])
    for i, k in enumerate(kinds):
        if k == "R":
            q[..., i] = _wrap(q[..., i])
    for d in lm.lengths:                 # only l² enters Φ: ±l is one configuration
        i = lm.q_names.index(d)
        q[..., i] = np.abs(q[..., i])
    return q


def assembly_modes(mechanism: Mechanism, actuated: Mapping, *, n_starts: int = 200, seed: int = 0,
                   tol: float = 1e-12, max_iter: int = 80) -> list:
    """All real assembly modes found for one set of actuated values (a list of :class:`LoopSolution`).

    ``n_starts`` seeded random passive starts are solved in one batch; converged
    ones are deduplicated by the pose of every body (so two coordinate
    representations of one configuration count once), verified by residual, put
    in canonical coordinates (angles in (−π, π]) and sorted — the same seed gives
    the same list.  Raises :class:`NoAssemblyError` if no start closes the loops.
    """
    lm = _resolve(mechanism, actuated)
    qa = _actuated_values(lm, actuated, "actuated")
    if qa.ndim != 1:
        raise InputError("assembly_modes takes one set of actuated values (scalars), not a batch")
    rng = np.random.default_rng(seed)
    q0 = np.zeros((n_starts, lm.tree.nq))
    q0[:, list(lm.passive)] = lm.random_passive(rng, (n_starts,))
    q0[:, list(lm.actuated)] = qa
    q, r, it, conv, _ = _lm(lm, q0, lm.passive, tol, max_iter)
    if not np.any(conv):
        raise NoAssemblyError(f"no assembly mode for actuated values {dict(zip(lm.actuated_names, qa.tolist()))}: "
                              f"none of {n_starts} seeded starts closes the loops (smallest |Φ|∞ = {r.min():.3g})")
    q = _canonical(lm, q[conv])
    keys = _config_key(q, lm)
    order = np.lexsort(np.round(q, 6).T[::-1])
    modes: list[int] = []
    for i in order:
        if all(np.abs(keys[i] - keys[m]).max() > 1e-6 for m in modes):
            modes.append(i)
    # polish and verify
    qm = q[modes]
    qm, r, it, conv, _ = _lm(lm, qm, lm.passive, tol, 5)
    return [LoopSolution(lm, qm[k], r[k], it[k], conv[k]) for k in range(len(modes)) if conv[k]]


def follow(mechanism: Mechanism, path: Mapping, guess=None, *, tol: float = 1e-12, sing_tol: float = 1e-6,
           jump: float = 5.0, fast: bool | None = None) -> LoopSolution:
    """Follow one assembly mode along a path of actuated values (arrays of shape (T,)).

    Each step starts from the previous solution extrapolated linearly.  The walk
    stops with a :class:`SingularityWarning` — and returns the steps before it —
    where Φ_p becomes singular (σ_min below ``sing_tol``), where the sign of
    det(U₀ᵀ Φ_p) flips (the path crossed a singularity or branch point between two
    steps), where the step in q_p is ``jump`` times larger than the previous one
    (a branch switch), or where no assembly is found (the path left the workspace).
    ``fast`` as in :func:`solve`.  (One step at a time, with an SVD per step; for many
    samples of a smooth path, :func:`solve` with the previous samples' solutions as the
    guess is the batched warm start.)
    """
    lm = _resolve(mechanism, path)
    qa = _actuated_values(lm, path, "path")
    if qa.ndim != 2:
        raise InputError("follow takes a path: arrays of shape (T,) for every actuated joint")
    q_prev = lm.guess_vector(guess)
    if q_prev.ndim != 1:
        q_prev = q_prev.reshape(-1, lm.tree.nq)[0]
    pas = list(lm.passive)
    out_q, out_r, out_it = [], [], []
    U0 = None
    last_sign = None
    reason = None
    for k in range(qa.shape[0]):
        q0 = q_prev.copy()
        if len(out_q) >= 2:
            q0 = out_q[-1] + (out_q[-1] - out_q[-2])
        q0[list(lm.actuated)] = qa[k]
        q, r, it, conv, stalled = _lm(lm, q0, pas, tol, 60, fast)
        if not conv:
            reason = (f"no assembly at step {k} (|Φ|∞ = {r:.3g}): the path leaves the workspace, "
                      "typically just past a singularity")
            break
        Jp = lm.phi_q(q, pas, fast=fast)
        if U0 is None:
            U0 = np.linalg.svd(Jp)[0][:, :len(pas)]
        s = np.linalg.svd(Jp, compute_uv=False)
        smin = s[-1] / max(s[0], 1e-300) if s.size else np.inf
        sign = np.sign(np.linalg.det(U0.T @ Jp)) if pas else 1.0
        if smin < sing_tol:
            reason = f"singularity at step {k}: σ_min(Φ_p)/σ_max = {smin:.3g}"
            break
        if last_sign is not None and sign != last_sign:
            reason = f"the path crosses a singularity (branch point) between steps {k - 1} and {k}: det Φ_p changes sign"
            break
        if len(out_q) >= 2:
            d_now = np.abs(q[pas] - out_q[-1][pas]).max()
            d_before = np.abs(out_q[-1][pas] - out_q[-2][pas]).max()
            if d_now > jump * max(d_before, 1e-9):
                reason = f"jump in the passive coordinates at step {k} ({d_now:.3g} vs {d_before:.3g}): a branch switch"
                break
        last_sign = sign
        out_q.append(q)
        out_r.append(r)
        out_it.append(it)
        q_prev = q
    if reason is not None:
        warnings.warn(f"follow stopped: {reason}; returning the {len(out_q)} steps before it", SingularityWarning,
                      stacklevel=2)
    nq = lm.tree.nq
    qs = np.array(out_q).reshape(-1, nq)
    sol = LoopSolution(lm, qs, np.array(out_r, dtype=float), np.array(out_it, dtype=int),
                       np.ones(len(out_q), dtype=bool))
    object.__setattr__(sol, "stopped_at", None if reason is None else len(out_q))
    return sol


# ----------------------------------------------------------------------------- rates
@dataclass(frozen=True, eq=False)
class LoopMotion:
    """Joint rates and the resulting motion of every body (``kinematics``, with ω, v, α, a).

    ``qd_tree``/``qdd_tree`` (..., nq); ``qd``/``qdd`` map tree joint names (and driven
    distances: l̇, l̈) to rates.
    """

    solution: LoopSolution
    qd_tree: np.ndarray
    qdd_tree: np.ndarray | None
    kinematics: Kinematics

    def _named(self, x):
        if x is None:
            return None
        out = {}
        lm = self.solution.model
        for j in lm.tree_joints:
            cols = [lm.q_names.index(c) for c in j.coord_names]
            if cols:
                out[j.name] = x[..., cols[0]] if len(cols) == 1 else x[..., cols]
        for d in lm.lengths:
            out[d] = x[..., lm.q_names.index(d)]
        return out

    @property
    def qd(self):
        return self._named(self.qd_tree)

    @property
    def qdd(self):
        return self._named(self.qdd_tree)

    def point(self, name: str, expressed_in: str = "world") -> PointKinematics:
        """Position, velocity and classical acceleration of a named point or body origin."""
        f = self.solution.model.tree.frame(name)
        return point_kinematics(self.kinematics, f.body, f.p_BF, expressed_in=expressed_in)

    def frame(self, name: str):
        """A :class:`linkwork.platform.PointFrame` (R, p, ω, α, …) of a point frame, a body or a
        named point (its frame R_WB R_BF, see :meth:`Mechanism.add_point`)."""
        from .platform import PointFrame

        if name in self.solution.model.mechanism.point_frames:
            return _point_frame_pose(self.solution.model, self.kinematics, name,
                                     2 if self.qdd_tree is not None else 1)
        kin = self.kinematics
        if name in self.solution.model.mechanism.points and name not in kin.model.names:
            f = self.solution.model.tree.frame(name)
            b = f.body
            pk = point_kinematics(kin, b, f.p_BF)
            p, v, a = pk.p, pk.v, pk.a
            R = kin.R_WB[..., b, :, :] @ f.R_BF
        else:
            b = kin.index(name)
            R = kin.R_WB[..., b, :, :]
            p, v = kin.p_WB[..., b, :], kin.v_WB_W[..., b, :]
            a = None if kin.a_WB_W is None else kin.a_WB_W[..., b, :]
        w = kin.w_WB_W[..., b, :]
        Rd = _skew(w) @ R
        Rdd = None
        if kin.alpha_WB_W is not None:
            Rdd = (_skew(kin.alpha_WB_W[..., b, :]) + _skew(w) @ _skew(w)) @ R
        return PointFrame(R, p, Rd, v, Rdd, a)


def _skew(w):
    from .so3 import skew

    return skew(w)


def motion(solution: LoopSolution, qd: Mapping, qdd: Mapping | None = None, *, tol: float = 1e-8) -> LoopMotion:
    """Passive rates and accelerations, then every body's ω, v, α, a by the outward recursion.

        Φ_p q̇_p = −Φ_a q̇_a                    (Φ̇ = Φ_q q̇ = 0)
        Φ_p q̈_p = −Φ_a q̈_a − b(q, q̇)         (Φ̈ = Φ_q q̈ + b = 0, b from the recursion at q̈ = 0)

    solved in the least-squares sense (Φ_p may have redundant rows, e.g. a planar
    loop cut by a revolute joint).  ``qd``/``qdd`` map the actuated joints and driven
    distances to their rates (a driven distance's column of Φ_a is ∂Φ/∂l = −2l).  A
    direct singularity (rank Φ_p < n_p) raises :class:`SingularityError` — the rates
    are not determined — and an inverse one warns (:class:`SingularityWarning`);
    nothing is divided through.
    """
    lm = solution.model
    q = solution.q_tree
    qa_d = _actuated_values(lm, qd, "qd")
    batch = np.broadcast_shapes(q.shape[:-1], qa_d.shape[:-1])
    q = np.broadcast_to(q, batch + q.shape[-1:])
    rep = classify_singularity(lm, q, tol)
    if np.any(rep.direct):
        idx = tuple(np.argwhere(np.atleast_1d(rep.direct))[0]) if np.ndim(rep.direct) else ()
        raise SingularityError(f"cannot solve Φ_p q̇_p = −Φ_a q̇_a at sample {idx}: {rep.describe(idx)}; "
                               "the passive rates are not determined by the actuated rates")
    if np.any(rep.inverse):
        idx = tuple(np.argwhere(np.atleast_1d(rep.inverse))[0]) if np.ndim(rep.inverse) else ()
        warnings.warn(f"configuration {idx} is at an {rep.describe(idx)}", SingularityWarning, stacklevel=2)
    J = lm.phi_q(q)
    A, P = list(lm.actuated), list(lm.passive)
    Jp_pinv = np.linalg.pinv(J[..., P])
    qdt = np.zeros(batch + (lm.tree.nq,))
    qdt[..., A] = np.broadcast_to(qa_d, batch + (len(A),))
    qdt[..., P] = -matvec(Jp_pinv, matvec(J[..., A], qdt[..., A]))
    qddt = None
    if qdd is not None:
        qa_dd = _actuated_values(lm, qdd, "qdd")
        b = lm.bias(q, qdt)
        qddt = np.zeros(batch + (lm.tree.nq,))
        qddt[..., A] = np.broadcast_to(qa_dd, batch + (len(A),))
        qddt[..., P] = -matvec(Jp_pinv, matvec(J[..., A], qddt[..., A]) + b)
    kin = _tree_kinematics(lm, q, qdt, qddt)
    sol = solution if solution.q_tree.shape == q.shape else LoopSolution(
        lm, q, np.broadcast_to(solution.residual, batch), np.broadcast_to(solution.iterations, batch),
        np.broadcast_to(solution.converged, batch))
    return LoopMotion(sol, qdt, qddt, kin)


# ----------------------------------------------------------------------------- public Φ helpers
def _lm_of(mech, actuated=None) -> LoopModel:
    if isinstance(mech, LoopModel):
        return mech
    if isinstance(mech, Mechanism):
        return mech.compile(actuated)
    raise InputError(f"expected a Mechanism, got {type(mech).__name__}")


def constraints(mechanism, q):
    """Φ(q) (..., m) for tree coordinates q (..., nq) (numbers or SymPy expressions)."""
    return _lm_of(mechanism).phi(q)


def constraint_jacobian(mechanism, q):
    """Φ_q(q) (..., m, nq)."""
    return _lm_of(mechanism).phi_q(q)


def constraint_bias(mechanism, q, qd):
    """b(q, q̇) (..., m): Φ̈ = Φ_q q̈ + b."""
    return _lm_of(mechanism).bias(q, qd)


def constraint_equations(mechanism, symbols: Mapping | None = None):
    """The loop equations Φ as SymPy expressions from the same code path.

    Returns ``(Phi, q)``: an object array (m,) and the SymPy symbols used for the
    tree coordinates (by default a Symbol named after each coordinate; ``symbols``
    may map coordinate names to other symbols or expressions).
    """
    import sympy as sp

    lm = _lm_of(mechanism)
    q = [symbols.get(n, sp.Symbol(n)) if symbols else sp.Symbol(n) for n in lm.q_names]
    qv = bk.asarray(np.array(q, dtype=object), symbolic=True)
    return lm.phi(qv), qv
