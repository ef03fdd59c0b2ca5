"""A mechanism compiled: its spanning tree, the cut constraints Φ, and the actuated/passive partition.

:func:`loop_model` (what ``Mechanism.compile`` calls) chooses a spanning tree of the
joint graph — Prim's way from the ground, actuated joints first, then by the joint
room's ``tree_priority`` (R, P, fixed; cylindrical, universal; spherical last), never a
joint named in ``cut=`` — builds it as a :class:`~linkwork.model.Model` (composite
joints expanded, child placements as the post placement T_MB = T_CJ⁻¹, named points as
frames, a driven distance's length as a virtual slider ``|name|`` from the ground), and
turns every other joint and every distance into rows (:mod:`linkwork.loops.closure`).

Φ, Φ_q and the bias come from one engine call per evaluation: for a numeric model
and real inputs, when Numba is installed (``fast=None``), the compiled engine
:func:`linkwork.fast.fast_kinematics` with ``jacobian_of=`` the plan's moving bodies, the
rows then formed per sample by the closure kernel (:mod:`linkwork.loops.kernels`);
otherwise (``fast=False``, SymPy models, complex q) the reference recursion
:func:`linkwork.kinematics` — its Jacobians by unit rates, column j being the velocity
for q̇ = e_j exactly as :func:`linkwork.jacobian` defines them — and the closure formulas
on arrays (:mod:`linkwork.loops.closure`).  The two agree to rounding.

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import four_bar
>>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
>>> lm.q_names, [j.name for j in lm.cut_joints], lm.n_constraints
(('theta2', 'phi3', 'theta4'), ['phi4'], 5)
>>> q = lm.guess_vector(None)
>>> bool(np.allclose(lm.phi(q, fast=False), lm.phi(q), atol=1e-14))
True
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from .. import backend as bk
from ..engines.driver import require_numba, run_chunks
from ..errors import InputError, ModelError, did_you_mean
from ..fast import fast_kinematics
from ..framemotion import FrameMotion
from ..joints import JOINTS
from ..kinematics import Kinematics, joint_vector, kinematics
from ..model import Model, ModelBuilder
from ..platform import frame_from_points
from ..so3 import matvec, transpose
from .closure import (ClosurePlan, ClosureRow, Difference, bias_of, closure_plan, closure_vector_rates,
                      closure_vectors, cut_rows, perpendicular_pair, phi_of, phi_q_of)
from .kernels import compiled_closure

__all__ = ["LoopModel", "loop_model", "build_loop_model", "spanning_tree", "length_body", "use_compiled",
           "numba_available", "is_identity_placement", "point_frame_motion", "cut_joint_value", "known_inputs_text", "output_frame"]

#: how many compiled mechanisms :func:`loop_model` keeps (the latest ones)
MEMO_SIZE = 32
_MEMO: OrderedDict = OrderedDict()
_MEMO_LOCK = threading.Lock()
_NUMBA: list = []


def numba_available() -> bool:
    """Whether Numba can be imported (checked once).

    >>> numba_available()
    True
    """
    if not _NUMBA:
        try:
            require_numba()
            _NUMBA.append(True)
        except ImportError:
            _NUMBA.append(False)
    return _NUMBA[0]


def use_compiled(lm: "LoopModel", fast, *arrays) -> bool:
    """Whether Φ, Φ_q, the bias and the solver use the compiled engine: a numeric model, real inputs, Numba.

    ``fast``: None (when it applies), True (required: ImportError / InputError otherwise), False (never).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> use_compiled(lm, None, np.zeros(3)), use_compiled(lm, None, np.zeros(3, complex)), use_compiled(lm, False)
    (True, False, False)
    """
    if fast is False:
        return False
    ok = not lm.tree.is_symbolic and not lm.plan.symbolic and all(isinstance(a, np.ndarray) and a.dtype.kind == "f" for a in arrays)
    if fast is True:
        if not numba_available():
            raise ImportError("fast=True needs Numba (pip install numba); fast=None falls back to the reference")
        if not ok:
            raise InputError("fast=True needs a numeric mechanism and real inputs; fast=None uses the reference "
                             "path (symbolic, complex) instead")
        return True
    return ok and numba_available()


def length_body(name: str) -> str:
    """The virtual body whose prismatic coordinate is the length of driven distance ``name``.

    >>> length_body("l1")
    '|l1|'
    """
    return f"|{name}|"


# ----------------------------------------------------------------------------- compiling
def _check_inputs(spec, actuated: tuple):
    names = {j.name: j for j in spec.joints}
    driven = spec.driven_distances
    for a in actuated:
        if a in driven:
            continue
        if a not in names:
            raise InputError(f"actuated {a!r} is neither a joint nor a driven distance; joints are "
                             f"{list(names)}" + (f", driven distances {list(driven)}" if driven else ""))
        if names[a].type not in ("R", "P"):
            raise InputError(f"actuated joint {a!r} is a {names[a].type} joint; only R and P joints can be actuated")
        if a in spec.cut:
            raise ModelError(f"joint {a!r} is both actuated and named as a cut joint; actuated joints stay in the tree")
    for c in spec.cut:
        if c not in names:
            raise ModelError(f"cut joint {c!r} does not exist; joints are {list(names)}")


def spanning_tree(spec, actuated: tuple) -> list:
    """The tree joints in the order they are reached from the ground (Prim: the lowest priority first —
    actuated joints 0, then ``JOINTS[type].tree_priority``, ties by declaration order).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> m = four_bar(4.0, 1.0, 3.0, 3.5)
    >>> [j.name for j in spanning_tree(m.freeze(), ("theta2",))]      # the fourth joint is cut
    ['theta2', 'phi3', 'theta4']
    """
    reached, order = {"ground"}, []
    remaining = [j for j in spec.joints if j.name not in spec.cut]
    rank = {id(j): ((0 if j.name in actuated else JOINTS[j.type].tree_priority), k) for k, j in enumerate(spec.joints)}
    while True:
        cands = [j for j in remaining if j.parent in reached and j.child not in reached]
        if not cands:
            break
        best = min(cands, key=lambda j: rank[id(j)])
        order.append(best)
        reached.add(best.child)
        remaining.remove(best)
    unreached = [b for b in spec.bodies if b not in reached]
    if unreached:
        raise ModelError(
            f"bodies {unreached} cannot be reached from the ground along joints parent -> child "
            f"(excluding cut joints {list(spec.cut)}); every body needs a path of joints from the ground "
            "whose parent side comes first — swap a joint's parent and child, or cut fewer joints")
    return order


def is_identity_placement(R, p) -> bool:
    """Whether (R, p) is exactly (I, 0) — numbers or SymPy expressions.

    >>> is_identity_placement(np.eye(3), np.zeros(3)), is_identity_placement(np.eye(3), np.ones(3))
    (True, False)
    """
    if bk.is_symbolic(R, p):
        return all(e == (1 if i == j else 0) for (i, j), e in np.ndenumerate(R)) and all(e == 0 for e in p)
    return bool(np.allclose(R, np.eye(3), atol=0, rtol=0) and not np.any(p))


def _build_tree(spec, order) -> Model:
    b = ModelBuilder()
    for j in order:
        kw = {}
        if not is_identity_placement(j.R_CJ, j.p_CJ):
            RCt = transpose(j.R_CJ)
            kw = dict(post_R=RCt, post_xyz=-matvec(RCt, j.p_CJ))
        if JOINTS[j.type].is_composite:
            kw["q_name"] = list(j.coord_names)
            kw.update(axis=j.axes[0]) if j.type == "cylindrical" else kw.update(axes=list(j.axes))
        elif j.type != "fixed":
            kw.update(q_name=j.name, axis=j.axes[0], limits=j.limits)
        b.add_body(j.child, j.parent, j.type, xyz=j.p_PJ, R=j.R_PJ, **kw)
    for dname in spec.driven_distances:     # a driven distance's length: a virtual slider from the ground along z
        body = length_body(dname)
        if body in spec.bodies or body in spec.points:
            raise ModelError(f"driven distance {dname!r}: its virtual body {body!r} clashes with a body or point")
        b.add_body(body, "ground", "P", q_name=dname, axis=(0, 0, 1))
    reached = {"ground"} | {j.child for j in order}
    for pname, (body, xyz) in spec.points.items():
        if body not in reached:
            raise ModelError(f"point {pname!r} is on unknown body {body!r}")
        b.add_frame(pname, body, xyz=xyz, R=spec.point_R.get(pname))
    return b.build()


def _rows(spec, tree: Model, cut) -> list:
    rows: list[ClosureRow] = []
    for j in cut:
        rows += cut_rows(j, tree.body_index(j.parent), tree.body_index(j.child))
    for pa, pb, dist, label in spec.distances:
        fa, fb = tree.frame(pa), tree.frame(pb)
        d = Difference(fa.body, fa.p_BF, fb.body, fb.p_BF)
        rows.append(ClosureRow(d, d, dist * dist, label))
    for dname, (pa, pb) in spec.driven_distances.items():
        fa, fb = tree.frame(pa), tree.frame(pb)
        d = Difference(fa.body, fa.p_BF, fb.body, fb.p_BF)
        e = Difference(0, np.zeros(3), tree.body_index(length_body(dname)), np.zeros(3))    # p_L = l e_z
        rows.append(ClosureRow(d, d, 0, f"{dname}: |{pa}-{pb}|² − {dname}²", e, e))
    return rows


def _scale(spec) -> float:
    """The mechanism's length scale s: its largest placement, distance or home length (1 if it has none).

    Every tolerance of the solver is relative to it (:mod:`linkwork.loops.scaling`): lengths
    multiplied by k give s multiplied by k."""
    lengths = [np.linalg.norm(np.asarray(v, dtype=float)) for j in spec.joints for v in (j.p_PJ, j.p_CJ)
               if not bk.is_symbolic(v)]
    lengths += [float(d) for _, _, d, _ in spec.distances if not bk.is_symbolic(np.asarray(d, dtype=object))]
    lengths += [float(spec.home[d]) for d in spec.driven_distances if isinstance(spec.home.get(d), (int, float))]
    s = max([0.0] + [abs(float(x)) for x in lengths])
    return s if s > 0 and np.isfinite(s) else 1.0


def build_loop_model(spec, actuated: tuple) -> "LoopModel":
    """The :class:`LoopModel` of a frozen description and an actuated set (not memoised: :func:`loop_model`).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> spec = four_bar(4.0, 1.0, 3.0, 3.5).freeze()
    >>> lm = build_loop_model(spec, ("theta2",))
    >>> lm is not build_loop_model(spec, ("theta2",)), lm.n_constraints
    (True, 5)
    """
    _check_inputs(spec, actuated)
    order = spanning_tree(spec, actuated)
    tree = _build_tree(spec, order)
    cut = [j for j in spec.joints if j not in order]
    rows = _rows(spec, tree, cut)
    act_cols = tuple(tree.q_position(a) for a in actuated)
    pas_cols = tuple(i for i in range(tree.nq) if i not in act_cols)
    return LoopModel(spec, tree, tuple(rows), tuple(cut), tuple(order), act_cols, pas_cols, tuple(actuated),
                     _scale(spec), tuple(spec.driven_distances), closure_plan(rows, tree.n_bodies))


def loop_model(spec, actuated: Sequence[str]) -> "LoopModel":
    """:func:`build_loop_model`, memoised on ``(spec.key, actuated)`` (the latest :data:`MEMO_SIZE` ones):
    equal descriptions share one compiled model, whichever builder they were frozen from.

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> spec = four_bar(4.0, 1.0, 3.0, 3.5).freeze()
    >>> loop_model(spec, ("theta2",)) is loop_model(four_bar(4.0, 1.0, 3.0, 3.5).freeze(), ("theta2",))
    True
    """
    key = (spec.key, tuple(actuated))
    with _MEMO_LOCK:
        lm = _MEMO.get(key)
        if lm is not None:
            _MEMO.move_to_end(key)
            return lm
    lm = build_loop_model(spec, tuple(actuated))
    with _MEMO_LOCK:
        _MEMO[key] = lm
        while len(_MEMO) > MEMO_SIZE:
            _MEMO.popitem(last=False)
    return lm


# ----------------------------------------------------------------------------- the compiled model
def _no_jacobian(batch, k, nc, dtype):
    return bk.zeros(tuple(batch) + (k, 6, nc), dtype)


def _reference_state(tree: Model, plan: ClosurePlan, q, cols, want_J: bool):
    """(R_WB, p_WB, J) by the reference recursion; J (..., k, 6, nc): column j the target bodies'
    velocities [v_WB; w_WB] for the unit rate q̇ = e_cols[j] (:func:`linkwork.jacobian`'s definition)."""
    k, nc = len(plan.targets), len(cols)
    if not want_J or not k or not nc:
        kin = kinematics(tree, q)
        return kin.R_WB, kin.p_WB, _no_jacobian(q.shape[:-1], k if want_J else 0, nc, kin.R_WB.dtype)
    sym = bk.is_symbolic(q) or tree.is_symbolic
    E = bk.eye(tree.nq, object if sym else float)[list(cols)]
    kin = kinematics(tree, q[..., None, :], E)                  # batch (..., nc): one unit rate each
    V, W = kin.v_WB_W, kin.w_WB_W                              # the targets are body origins
    J = [np.concatenate([V[..., b, :], W[..., b, :]], axis=-1) for b, _ in plan.targets]
    return kin.R_WB[..., 0, :, :, :], kin.p_WB[..., 0, :, :], np.swapaxes(np.stack(J, axis=-3), -1, -2)


@dataclass(frozen=True, eq=False)
class LoopModel:
    """A mechanism cut into a tree ``tree`` plus constraint ``rows``, with the coordinate partition.

    ``q_names`` are the tree's coordinates (``tree.q_names``); ``actuated``/``passive``
    index them.  ``cut_joints`` are the joints that became constraints, ``tree_joints``
    the others in the order the spanning tree took them.  ``lengths`` names the driven
    distances, whose lengths are tree coordinates too (each on a virtual prismatic body
    ``|name|``).  ``mechanism`` is the frozen description it was compiled from and
    ``plan`` its rows as index arrays (:class:`~linkwork.loops.closure.ClosurePlan`).
    """

    mechanism: object
    tree: Model
    rows: tuple
    cut_joints: tuple
    tree_joints: tuple
    actuated: tuple          # column indices into q
    passive: tuple
    actuated_names: tuple
    scale: float
    lengths: tuple
    plan: ClosurePlan

    def __post_init__(self):
        if isinstance(self.tree, Model) and self.tree.coupled:      # the closure rows read one joint per column
            raise ModelError(f"a closed-loop mechanism cannot take coupled (mimic) joints (bodies "
                             f"{[self.tree.names[i] for i in self.tree.coupled]} of its spanning tree)")

    @property
    def q_names(self) -> tuple:
        return self.tree.q_names

    @property
    def n_constraints(self) -> int:
        return len(self.rows)

    @property
    def row_labels(self) -> list:
        return [r.label for r in self.rows]

    # --------------------------------------------------------------- Φ, Φ_q, b
    def closure(self, q, cols: Sequence[int] | None = None, *, fast: bool | None = None, threads=None):
        """(Φ (..., m), Φ_q[..., cols] (..., m, len(cols))) from one engine evaluation at q (..., nq).

        ``fast``: None (default) takes the compiled path for a numeric model and real q when Numba
        is installed — the compiled engine and the closure kernel (:mod:`linkwork.loops.kernels`) —,
        else the reference recursion and the closure formulas on arrays; False forces the reference;
        True requires the compiled path.  Both give the same values to rounding.  ``threads``: the
        compiled path's threads (default: every core from 4096 configurations)."""
        q = joint_vector(self.tree, q, "q")
        cols = list(range(self.tree.nq)) if cols is None else [int(c) for c in cols]
        if use_compiled(self, fast, q):
            batch = q.shape[:-1]
            F, J = compiled_closure(self, np.ascontiguousarray(q.reshape(-1, self.tree.nq)), cols,
                                    lambda n, task: run_chunks(n, 1024, threads, task))
            return F.reshape(batch + F.shape[1:]), J.reshape(batch + J.shape[1:])
        R, p, J = _reference_state(self.tree, self.plan, q, cols, True)
        X = closure_vectors(self.plan, R, p)
        return np.ascontiguousarray(phi_of(self.plan, X)), np.ascontiguousarray(phi_q_of(self.plan, X, J))

    def phi(self, q, *, fast: bool | None = None):
        """Φ(q): (..., nq) -> (..., m)  (``fast`` as in :meth:`closure`)."""
        q = joint_vector(self.tree, q, "q")
        if use_compiled(self, fast, q):
            return self.closure(q, (), fast=True)[0]
        R, p, _ = _reference_state(self.tree, self.plan, q, (), False)
        return np.ascontiguousarray(phi_of(self.plan, closure_vectors(self.plan, R, p)))

    def phi_q(self, q, cols: Sequence[int] | None = None, *, fast: bool | None = None):
        """Φ_q (..., m, len(cols)) by the product rule on the frame Jacobians, (C1) of
        :mod:`linkwork.loops.closure`  (``fast`` as in :meth:`closure`)."""
        return self.closure(q, cols, fast=fast)[1]

    def bias(self, q, qd, *, fast: bool | None = None):
        """b(q, q̇) = Φ̈ at q̈ = 0, so that Φ̈ = Φ_q q̈ + b: (C2) on the recursion run with q̈ = 0.  (..., m)."""
        q = joint_vector(self.tree, q, "q")
        qd = joint_vector(self.tree, qd, "qd")
        qdd = bk.zeros(qd.shape, bk.result_dtype(qd))
        kin = self.tree_kinematics(q, qd, qdd, fast=fast)
        return bias_of(self.plan, *closure_vector_rates(self.plan, kin))

    def tree_kinematics(self, q, qd=None, qdd=None, *, fast: bool | None = None) -> Kinematics:
        """kinematics(tree, q, qd, qdd) — by the compiled engine when it applies (the same values)."""
        arrays = [np.asarray(x) for x in (q, qd, qdd) if x is not None]
        if use_compiled(self, fast, *arrays):
            return fast_kinematics(self.tree, q, qd, qdd)
        return kinematics(self.tree, q, qd, qdd)

    # --------------------------------------------------------------- inputs
    def input_names(self) -> list:
        """Names that may be inputs: the joints and the driven distances."""
        return [j.name for j in self.mechanism.joints] + list(self.mechanism.driven_distances)

    def actuated_values(self, values: Mapping, what: str, default: float | None = None) -> np.ndarray:
        """The actuated values (or rates) of a mapping name -> value, as one array (..., n_actuated)
        in ``actuated_names`` order (shapes broadcast); InputError naming ``what`` otherwise.  With a
        ``default`` (rates: 0) an actuated joint left out takes it; without, every one is needed."""
        if not isinstance(values, Mapping):
            raise InputError(f"{what} must map actuated joint names to values, got {type(values).__name__}")
        unknown = [k for k in values if k not in self.input_names()]
        if unknown:
            raise InputError(f"{what}: unknown joint(s) {unknown}{did_you_mean(unknown[0], self.input_names())}; "
                             f"{known_inputs_text(self.mechanism)}")
        missing = [k for k in self.actuated_names if k not in values]
        if default is not None:
            values, missing = {**{k: default for k in missing}, **values}, []
        extra = [k for k in values if k not in self.actuated_names]
        if missing or extra:
            raise InputError(f"{what}: the actuated joints are {list(self.actuated_names)}; "
                             f"missing {missing}, not actuated {extra}")
        vals = [_numbers(values[k], f"{what}: value of {k!r}") for k in self.actuated_names]
        for k, v in zip(self.actuated_names, vals):
            if not np.all(np.isfinite(v)):
                raise InputError(f"{what}: value of {k!r} contains NaN or infinite values")
        try:
            shape = np.broadcast_shapes(*[v.shape for v in vals]) if vals else ()
        except ValueError:
            raise InputError(f"{what}: the values' shapes {[v.shape for v in vals]} (in the order "
                             f"{list(self.actuated_names)}) do not broadcast to one batch") from None
        return np.stack([np.broadcast_to(v, shape) for v in vals], -1) if vals else np.zeros(shape + (0,))

    # --------------------------------------------------------------- coordinates
    def coordinate_kinds(self) -> list:
        """Joint type ("R"/"P") of every tree coordinate."""
        return [self.tree.joint_type[self.tree.q_index.index(i)] for i in range(self.tree.nq)]

    def guess_vector(self, guess, batch=()) -> np.ndarray:
        """A full coordinate vector (..., nq) from a guess: None (the mechanism's home), a mapping
        joint name -> value, a :class:`~linkwork.loops.LoopSolution`, or an array (..., nq) in
        ``q_names`` order.

        A driven distance that the mapping leaves out gets the distance between its points at
        the guessed configuration (a length of 0 would make its column of Φ_q vanish)."""
        if hasattr(guess, "q_tree"):
            return np.array(guess.q_tree, dtype=float)
        if guess is None or isinstance(guess, Mapping):
            return self._guess_from_names(dict(self.mechanism.home) if guess is None else dict(guess))
        g = _numbers(guess, "guess")
        nq = self.tree.nq
        if g.ndim == 0 or g.shape[-1] != nq:
            raise InputError(f"guess must have length {nq} (the tree coordinates {list(self.q_names)}), "
                             f"got shape {g.shape}; or pass a mapping from joint names to values")
        if not np.all(np.isfinite(g)):
            raise InputError("guess contains NaN or infinite values")
        return g

    def _guess_from_names(self, g: dict) -> np.ndarray:
        jn = {j.name: j for j in self.mechanism.joints}
        vals = []
        for k, v in g.items():
            if k in self.q_names:
                vals.append(([self.q_names.index(k)], _numbers(v, f"guess: value of {k!r}")))
            elif k in jn and jn[k] in self.tree_joints and jn[k].dof > 1:
                vals.append(([self.q_names.index(c) for c in jn[k].coord_names], _numbers(v, f"guess: {k!r}")))
            elif k not in jn:            # (a cut joint is not a coordinate: ignored)
                raise InputError(f"guess: unknown joint {k!r}{did_you_mean(k, [*jn, *self.q_names])}; joints are {list(jn)}"
                                 + (f", driven distances {list(self.lengths)}" if self.lengths else ""))
        shapes = [np.shape(v) if len(c) == 1 else np.shape(v)[:-1] for c, v in vals]
        try:
            out = np.zeros((np.broadcast_shapes(*shapes) if shapes else ()) + (self.tree.nq,))
        except ValueError:
            raise InputError(f"guess: the values' shapes {shapes} do not broadcast to one batch") from None
        for cols, v in vals:
            if not np.all(np.isfinite(v)):
                raise InputError("guess contains NaN or infinite values")
            if len(cols) > 1 and v.shape[-1:] != (len(cols),):
                raise InputError(f"guess for a {len(cols)}-coordinate joint must have length {len(cols)}")
            out[..., cols if len(cols) > 1 else cols[0]] = v
        missing = [d for d in self.lengths if d not in g]
        if missing:
            kin = kinematics(self.tree, out)
            for d in missing:
                pa, pb = (kin.frame(x).p_WF for x in self.mechanism.driven_distances[d])
                out[..., self.q_names.index(d)] = np.sqrt(np.sum((pb - pa) ** 2, -1))
        return out

    def random_passive(self, rng, shape) -> np.ndarray:
        """Random passive coordinates: angles uniform in (−π, π], slides uniform in ±2·scale,
        driven-distance lengths uniform in (0, 2·scale]."""
        kinds = self.coordinate_kinds()
        cols = [kinds[i] for i in self.passive]
        u = rng.uniform(-1.0, 1.0, size=tuple(shape) + (len(cols),))
        span = np.array([np.pi if k == "R" else 2 * self.scale for k in cols])
        length = np.array([self.q_names[i] in self.lengths for i in self.passive], dtype=bool)
        return np.where(length, (1.0 + u) / 2 * 2 * self.scale + 1e-3 * self.scale, u * span)

    # --------------------------------------------------------------- named results
    def frame_motion(self, kin: Kinematics, name: str) -> FrameMotion:
        """The :class:`~linkwork.framemotion.FrameMotion` of a body, a named point (its frame
        R_WB R_BF) or a point frame, from a kinematics result of the tree."""
        if name in self.mechanism.point_frames:
            return point_frame_motion(self, kin, name)
        return kin.frame(name)

    def joint_values(self, q_tree, kin: Kinematics | None = None) -> dict:
        """Every joint's value (composite: (..., k); cut joints from the relative pose of their frames,
        :func:`cut_joint_value`) and every driven distance's length."""
        out, tree = {}, self.tree
        for j in self.mechanism.joints:
            if j.type == "fixed":
                continue
            if j in self.tree_joints:
                cols = [tree.q_position(c) for c in j.coord_names]
                out[j.name] = q_tree[..., cols[0]] if len(cols) == 1 else q_tree[..., cols]
            else:
                kin = kin if kin is not None else self.tree_kinematics(q_tree)
                out[j.name] = cut_joint_value(j, kin, tree)
        for d in self.lengths:
            out[d] = q_tree[..., tree.q_position(d)]
        return out

    def named_rates(self, x) -> dict | None:
        """Tree joints (composite: (..., k)) and driven distances -> their columns of x (..., nq)."""
        if x is None:
            return None
        out = {}
        for j in self.tree_joints:
            cols = [self.q_names.index(c) for c in j.coord_names]
            if cols:
                out[j.name] = x[..., cols[0]] if len(cols) == 1 else x[..., cols]
        for d in self.lengths:
            out[d] = x[..., self.q_names.index(d)]
        return out


def output_frame(lm: LoopModel) -> str | None:
    """The frame whose pose tells modes apart: the mechanism's ``output`` if it names a body or point
    frame, else a body or point frame called ``platform``, else None (every body's pose).

    >>> from linkwork.mechanisms.parallel import four_bar, three_rps_ss
    >>> output_frame(four_bar(4.0, 1.0, 3.0, 3.5).compile()), output_frame(three_rps_ss(0.7, 1.0).compile())
    ('rocker', 'platform')
    """
    frames = set(lm.mechanism.bodies) | set(lm.mechanism.point_frames)
    for name in (lm.mechanism.output, "platform"):
        if name is not None and name in frames:
            return name
    return None


def _numbers(v, what: str) -> np.ndarray:
    """v as a float array, or InputError naming ``what`` (a string, None, a complex number, a ragged list,
    a masked array — its hidden values would be used, as the engines refuse them too, …)."""
    if isinstance(v, np.ma.MaskedArray):
        raise InputError(f"{what}: masked arrays are not accepted (fill or drop the masked entries first)")
    try:
        a = np.asarray(v)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be real numbers in a regular array, got {v!r}"[:300]) from None
    if a.dtype.kind not in "biuf" and not (a.dtype == object and all(isinstance(x, (int, float, np.number))
                                                                       and not isinstance(x, complex) for x in a.flat)):
        raise InputError(f"{what} must be real numbers, got {v!r}"[:300])
    try:
        return np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be real numbers, got {v!r}"[:300]) from None


def known_inputs_text(mech) -> str:
    """"joints are [...], driven distances [...]" for error messages.

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> known_inputs_text(four_bar(4.0, 1.0, 3.0, 3.5))
    "joints are ['theta2', 'phi3', 'theta4', 'phi4']"
    """
    txt = f"joints are {[j.name for j in mech.joints]}"
    return txt + (f", driven distances {list(mech.driven_distances)}" if mech.driven_distances else "")


def point_frame_motion(lm: LoopModel, kin: Kinematics, name: str, order: int | None = None) -> FrameMotion:
    """The frame through a point frame's points (:func:`linkwork.platform.frame_from_points`) with the
    rates ``kin`` has — up to ``order`` (0: pose, 1: and velocities; None: all).

    >>> from linkwork.loops import solve
    >>> from linkwork.mechanisms.parallel import three_rps_ss
    >>> sol = solve(three_rps_ss(0.7, 1.0), {"l1": 1.2, "l2": 1.0, "l3": 0.8})
    >>> f = point_frame_motion(sol.model, sol.kinematics, "platform")       # the frame through S1, S2, S3
    >>> f.name, bool(np.allclose(f.p_WF, (sol.point("S1") + sol.point("S2") + sol.point("S3")) / 3))
    ('platform', True)
    """
    pts, xi, sense = lm.mechanism.point_frames[name]
    fms = [kin.frame(p) for p in pts]
    P = np.stack([f.p_WF for f in fms], -2)
    V = None if fms[0].v_WF_W is None or (order is not None and order < 1) else np.stack([f.v_WF_W for f in fms], -2)
    A = None if fms[0].a_WF_W is None or V is None or (order is not None and order < 2) else \
        np.stack([f.a_WF_W for f in fms], -2)
    return frame_from_points(P, V, A, x_point=xi, x_sense=sense, name=name)


def cut_joint_value(j, kin: Kinematics, tree: Model):
    """Value of a cut joint's coordinate(s) from the relative pose (R_r, p_r) of its two frames:
    R, cylindrical: the angle about the axis; P: p_r · axis; spherical/universal with their default
    axes: the x-y-z / x-y angles of R_r (other axes: NaN); fixed: none.

    >>> from linkwork.loops import solve
    >>> from linkwork.mechanisms.parallel import four_bar
    >>> sol = solve(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": 0.5})
    >>> j = sol.model.cut_joints[0]
    >>> bool(np.isclose(cut_joint_value(j, sol.kinematics, sol.model.tree), sol.q[j.name]))
    True
    """
    P, C = tree.body_index(j.parent), tree.body_index(j.child)
    R_WJP = kin.R_WB[..., P, :, :] @ j.R_PJ
    R_WJC = kin.R_WB[..., C, :, :] @ j.R_CJ
    p_WJP = kin.p_WB[..., P, :] + matvec(kin.R_WB[..., P, :, :], j.p_PJ)
    p_WJC = kin.p_WB[..., C, :] + matvec(kin.R_WB[..., C, :, :], j.p_CJ)
    Rr = transpose(R_WJP) @ R_WJC
    pr = matvec(transpose(R_WJP), p_WJC - p_WJP)
    t = j.type

    def angle(k):
        n1, n2 = perpendicular_pair(k)
        m = matvec(Rr, n1)
        return np.arctan2(m @ n2, m @ n1)

    if t == "R":
        return angle(j.axes[0])
    if t == "P":
        return pr @ np.asarray(j.axes[0], float)
    if t == "cylindrical":
        return np.stack([angle(j.axes[0]), pr @ np.asarray(j.axes[0], float)], -1)
    same = all(np.allclose(np.asarray(a, float), p.axis) for a, p in zip(j.axes, JOINTS[t].parts))
    if t == "spherical" and same:     # R = Rx(a) Ry(b) Rz(c)
        return np.stack([np.arctan2(-Rr[..., 1, 2], Rr[..., 2, 2]), np.arcsin(np.clip(Rr[..., 0, 2], -1, 1)),
                         np.arctan2(-Rr[..., 0, 1], Rr[..., 0, 0])], -1)
    if t == "universal" and same:     # R = Rx(a) Ry(b)
        return np.stack([np.arctan2(Rr[..., 2, 1], Rr[..., 1, 1]), np.arctan2(Rr[..., 0, 2], Rr[..., 0, 0])], -1)
    if t == "fixed":
        return np.zeros(Rr.shape[:-2] + (0,))
    return np.full(Rr.shape[:-2] + (j.dof,), np.nan)
