"""Loop-closure rows Φ(q) = 0, their Jacobian Φ_q and bias b, from the tree's kinematics and frame Jacobians.

Every row is a dot product of two *kinematic vectors*, minus a constant (and, for a
driven distance, minus a second product):

    Φ_row = u·w − c        or        u·w − u2·w2 − c

where a vector is a direction n fixed on a body B, ``u = R_WB n`` (:class:`Direction`),
or the difference of two points, ``d = p_WQb − p_WQa`` (:class:`Difference`).  A cut
joint gives the rows its type leaves constrained (``linkwork.joints.JOINTS[type].cut_rows``:
spherical 3, universal and cylindrical 4, R and P 5, fixed 6), :func:`cut_rows`.

**Φ_q from the engine's frame Jacobians** (the J_WF1 − J_WF2 pattern of jaxsim): with J_Q
(6, nq) the Jacobian [linear; angular] of a point Q on body B (any point of B has B's
angular rows J_ω,B), the derivatives of the two kinds of vectors are

    ∂d/∂q = J_v,Qb − J_v,Qa                ∂u/∂q_j = J_ω,B[:, j] × u

and, with Q = B + ρ (ρ = R_WB r), J_v,Q = J_v,B + J_ω,B × ρ: everything is a combination of
the moving *bodies'* Jacobians.  By the product rule, row ``u·w`` has the gradient
w·∂u/∂q + u·∂w/∂q, a sum of *slots* λ_s · J_s[part_s] over the bodies it touches:

    difference, y the other vector:  λ = ±y on the linear rows of Qb's (+) and Qa's (−) body,
                                     λ = ±ρ × y on their angular rows (a point off the origin)
    direction on B, y the other:     λ = u × y on the angular rows of B
    Φ_q[row] = Σ_s λ_sᵀ J_s[part_s]                                           (C1)

(a distance row d·d gets 2d; slots on the same body, part and vectors are merged).  A coincidence row e_i·(p_C − p_P) is exactly row i of
J_v,C − J_v,P.  **The bias** b = Φ̈ at q̈ = 0 follows from the recursion run with q̈ = 0
(u̇ = ω × u, ü = α × u + ω × u̇; a point's v and classical a):

    b = ü·w + 2 u̇·ẇ + u·ẅ  (− the same for u2·w2)                            (C2)

The :class:`ClosurePlan` holds the rows as index arrays; :func:`closure_vectors`,
:func:`phi_of`, :func:`phi_q_of` and :func:`bias_of` evaluate them on batched arrays of
any dtype (float, complex, SymPy objects): one code for every engine.

>>> import numpy as np
>>> d = Difference(0, np.zeros(3), 1, np.array([1.0, 0, 0]))
>>> plan = closure_plan([ClosureRow(Direction(0, np.eye(3)[0]), d, 0.0, "x")], n_bodies=2)
>>> plan.targets                                  # the one moving body whose Jacobian the rows need
((1, (0.0, 0.0, 0.0)),)
>>> R, p = np.eye(3)[None].repeat(2, 0), np.array([[0, 0, 0], [2.0, 0, 0]])
>>> phi_of(plan, closure_vectors(plan, R, p))     # e_x · (p_WQb − 0) = 3
array([3.])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import backend as bk
from ..joints import JOINTS
from ..so3 import cross, matvec

__all__ = ["Direction", "Difference", "ClosureRow", "ClosurePlan", "perpendicular_pair", "cut_rows",
           "closure_plan", "closure_vectors", "closure_vector_rates", "phi_of", "phi_q_of", "bias_of"]


@dataclass(frozen=True, eq=False)
class Direction:
    """u = R_WB n: a direction ``n`` fixed on body ``body`` (index into the tree)."""

    body: int
    n: np.ndarray


@dataclass(frozen=True, eq=False)
class Difference:
    """d = p_WQb − p_WQa: the points ``r_a`` on ``body_a`` and ``r_b`` on ``body_b`` (body frames)."""

    body_a: int
    r_a: np.ndarray
    body_b: int
    r_b: np.ndarray


@dataclass(frozen=True, eq=False)
class ClosureRow:
    """Φ_row = u·w − c, or u·w − u2·w2 − c (a driven distance: |d|² − |p_L|², p_L the length's slider)."""

    u: Direction | Difference
    w: Direction | Difference
    c: object
    label: str
    u2: Direction | Difference | None = None
    w2: Direction | Difference | None = None


def perpendicular_pair(k):
    """Two unit vectors n1, n2 with (n1, n2, k) right-handed and orthonormal (numeric unit k).

    >>> n1, n2 = perpendicular_pair(np.array([0.0, 0.0, 1.0]))
    >>> (np.cross(n1, n2) + 0.0).tolist()
    [0.0, 0.0, 1.0]
    """
    kf = np.asarray(k, dtype=float)
    e = np.eye(3)[int(np.argmin(np.abs(kf)))]
    n1 = np.cross(kf, e)
    n1 /= np.linalg.norm(n1)
    return n1, np.cross(kf, n1)


def cut_rows(j, P: int, C: int) -> list[ClosureRow]:
    """The rows of a joint ``j`` cut between tree bodies P (its parent) and C (its child).

    With d = p_WJC − p_WJP (the joint frame's origin on both sides) and directions on P
    (R_WP R_PJ n) and on C (R_WC R_CJ n): a coincidence is e_i·d = 0 (i = x, y, z), no
    motion across an axis k is n·d = 0 for n ⊥ k, an aligned axis is n·k_C = 0 and a
    full orientation x_P·y_C = y_P·z_C = z_P·x_C = 0; a universal joint keeps its cross
    axes at their angle, a1·a2 = cos.  Each type keeps the row groups ``JOINTS[type].cut``
    (:data:`linkwork.joints.CUT_ROW_GROUPS`), ``JOINTS[type].cut_rows`` rows in all:

        spherical: coincidence   R: coincidence + axis   P: orientation + across the axis
        cylindrical: axis + across the axis   universal: coincidence + cross axes   fixed: all

    >>> from linkwork.loops import Mechanism
    >>> j = Mechanism().add_joint("s", "spherical", "ground", "b").joint("s")
    >>> [r.label for r in cut_rows(j, 0, 1)]
    ['s: x position', 's: y position', 's: z position']
    """
    E = np.eye(3)
    d = Difference(P, j.p_PJ, C, j.p_CJ)
    rows: list[ClosureRow] = []

    def on_parent(n):
        return Direction(P, matvec(j.R_PJ, n))

    def on_child(n):
        return Direction(C, matvec(j.R_CJ, n))

    def coincidence():
        rows.extend(ClosureRow(Direction(0, E[i]), d, 0, f"{j.name}: {nm} position") for i, nm in enumerate("xyz"))

    def across(ns):
        rows.extend(ClosureRow(on_parent(n), d, 0, f"{j.name}: position along {nm}") for n, nm in zip(ns, ("n1", "n2")))

    def orientation():
        rows.extend(ClosureRow(on_parent(E[a]), on_child(E[b]), 0, f"{j.name}: orientation {'xyz'[a]}·{'xyz'[b]}")
                    for a, b in ((1, 2), (2, 0), (0, 1)))

    def aligned(k):
        ns = perpendicular_pair(k)
        rows.extend(ClosureRow(on_parent(n), on_child(k), 0, f"{j.name}: axis alignment {nm}")
                    for n, nm in zip(ns, ("n1", "n2")))
        return ns

    def cross_axes():
        a1, a2 = j.axes
        c = float(np.dot(np.asarray(a1, float), np.asarray(a2, float)))
        rows.append(ClosureRow(on_parent(a1), on_child(a2), c, f"{j.name}: cross axes"))

    groups = {"coincidence": coincidence, "axis": lambda: aligned(j.axes[0]),
              "across": lambda: across(perpendicular_pair(j.axes[0])), "orientation": orientation,
              "cross_axes": cross_axes}
    t = j.type
    for g in JOINTS[t].cut:           # the joint room says which row groups a cut joint keeps
        groups[g]()
    assert len(rows) == JOINTS[t].cut_rows, (t, len(rows))
    return rows


# ----------------------------------------------------------------------------- the plan
@dataclass(frozen=True, eq=False)
class ClosurePlan:
    """The rows of a loop model as index arrays (built once per model, :func:`closure_plan`).

    Vectors: ``dir_body`` (nd,), ``dir_n`` (nd, 3); points ``pt_body`` (np,), ``pt_r`` (np, 3),
    ``pt_kind`` (np,) 0 on the ground (constant), 1 a body's origin (r = 0), 2 any other, and
    differences ``diff_a``, ``diff_b`` (ndf,) into the points.  Vector index v counts
    the directions, then the differences, then one zero vector (index ``zero``, for rows
    without u2·w2).  Rows: ``row_vec`` (m, 4) vector indices of u, w, u2, w2, ``row_c`` (m,).
    ``targets``: the moving bodies whose Jacobians Φ_q needs, as (body, origin) pairs.
    Slots of (C1), padded to ``slot_len`` per row: target ``slot_t`` and part ``slot_part``
    (0 linear, 1 angular), factor ``slot_f`` times vector ``slot_o`` (linear) or
    ``slot_v`` × ``slot_o`` (angular), shapes (m, slot_len).
    """

    m: int
    dir_body: np.ndarray
    dir_n: np.ndarray
    pt_body: np.ndarray
    pt_r: np.ndarray
    pt_kind: np.ndarray
    diff_a: np.ndarray
    diff_b: np.ndarray
    zero: int
    row_vec: np.ndarray
    row_c: np.ndarray
    targets: tuple
    slot_t: np.ndarray
    slot_part: np.ndarray
    slot_f: np.ndarray
    slot_v: np.ndarray
    slot_o: np.ndarray
    symbolic: bool


def _stack3(rows, symbolic):
    if not rows:
        return np.zeros((0, 3), object if symbolic else float)
    return np.stack([bk.asarray(r, symbolic=True) if symbolic else np.asarray(r, float) for r in rows])


class _Vectors:
    """Collects the distinct vectors of the rows (by identity, as rows share them) and their points."""

    def __init__(self):
        self.dirs, self.diffs, self.points = [], [], []
        self.index: dict = {}
        self.point_index: dict = {}

    def point(self, body, r):
        key = (int(body), tuple(np.asarray(r).ravel().tolist()))
        if key not in self.point_index:
            self.point_index[key] = len(self.points)
            self.points.append((int(body), r))
        return self.point_index[key]

    def add(self, vec):
        if id(vec) not in self.index:
            if isinstance(vec, Direction):
                self.index[id(vec)] = ("d", len(self.dirs))
                self.dirs.append(vec)
            else:
                self.index[id(vec)] = ("f", len(self.diffs))
                self.diffs.append((self.point(vec.body_a, vec.r_a), self.point(vec.body_b, vec.r_b)))
        return self.index[id(vec)]

    def number(self, tag):
        kind, i = tag
        return i if kind == "d" else len(self.dirs) + i


def _row_slots(terms, vecs: _Vectors, target_of_body, arm):
    """The slots {(target, part, v, o): factor} of one row: ``terms`` = [(sign, vector, other vector)].

    A direction u on body B: (B, angular, u, o) — λ = u × y.  A difference's point Q on body B
    (Q = B + ρ): (B, linear, o) — λ = ±y — and, off B's origin, (B, angular, ρ, o) — λ = ±ρ × y —
    since J_v,Q = J_v,B + J_ω,B × ρ, so that every slot is on a body's own Jacobian."""
    slots: dict = {}

    def add(t, part, v, o, f):
        if t >= 0:
            k = (t, part, v, o)
            slots[k] = slots.get(k, 0.0) + f

    def point(i, o, f):
        t = target_of_body(vecs.points[i][0])
        add(t, 0, -1, o, f)
        if i in arm:
            add(t, 1, arm[i], o, f)

    for sign, vec, other in terms:
        tag = vecs.index[id(vec)]
        o = vecs.number(vecs.index[id(other)])
        if tag[0] == "d":
            add(target_of_body(vec.body), 1, vecs.number(tag), o, sign)
        else:
            a, b = vecs.diffs[tag[1]]
            point(b, o, sign)
            point(a, o, -sign)
    return {k: f for k, f in slots.items() if f != 0}


def closure_plan(rows, n_bodies: int) -> ClosurePlan:
    """The :class:`ClosurePlan` of ``rows`` (their vectors, points, Jacobian targets and slots).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> plan = four_bar(4.0, 1.0, 3.0, 3.5).compile().plan     # a revolute cut: 5 rows
    >>> plan.m, plan.row_vec.shape, [b for b, _ in plan.targets]
    (5, (5, 4), [2, 3])
    """
    vecs = _Vectors()
    for r in rows:
        for v in (r.u, r.w, r.u2, r.w2):
            if v is not None:
                vecs.add(v)
    arm = {}                                    # a moving point off its body's origin: its arm ρ = R_WB r
    for i, (b, r) in enumerate(vecs.points):
        if b != 0 and any(x != 0 for x in np.asarray(r).ravel().tolist()):
            arm[i] = vecs.number(vecs.add(Direction(b, r)))
    symbolic = any(bk.is_symbolic(bk.asarray(x)) for x in
                   [d.n for d in vecs.dirs] + [r for _, r in vecs.points] + [r.c for r in rows])
    bodies = sorted({b for b, _ in vecs.points if b != 0} | {d.body for d in vecs.dirs if d.body != 0})
    by_body = {b: t for t, b in enumerate(bodies)}
    targets = [(b, np.zeros(3)) for b in bodies]             # the moving bodies' own Jacobians
    slots = []
    for r in rows:
        terms = [(1.0, r.u, r.w), (1.0, r.w, r.u)]
        if r.u2 is not None:
            terms += [(-1.0, r.u2, r.w2), (-1.0, r.w2, r.u2)]
        slots.append(_row_slots(terms, vecs, lambda b: by_body.get(b, -1), arm))
    m, L = len(rows), max([1] + [len(s) for s in slots])
    st, sp, sv, so = (np.zeros((m, L), np.int64) for _ in range(4))
    sf = np.zeros((m, L))
    for i, s in enumerate(slots):
        for k, ((t, part, v, o), f) in enumerate(s.items()):
            st[i, k], sp[i, k], sv[i, k], so[i, k], sf[i, k] = t, part, max(v, 0), o, f
    nv = len(vecs.dirs) + len(vecs.diffs)
    row_vec = np.array([[vecs.number(vecs.index[id(v)]) if v is not None else nv for v in (r.u, r.w, r.u2, r.w2)]
                        for r in rows], np.int64).reshape(m, 4)
    row_c = np.array([r.c for r in rows], dtype=object if symbolic else float)
    if not symbolic:
        targets = [(b, tuple(float(x) for x in r)) for b, r in targets]
    pt_r = _stack3([r for _, r in vecs.points], symbolic)
    kind = [0 if b == 0 else (1 if all(x == 0 for x in pt_r[i]) else 2) for i, (b, _) in enumerate(vecs.points)]
    return ClosurePlan(m, np.array([d.body for d in vecs.dirs], np.int64), _stack3([d.n for d in vecs.dirs], symbolic),
                       np.array([b for b, _ in vecs.points], np.int64), pt_r, np.array(kind, np.int64),
                       np.array([a for a, _ in vecs.diffs], np.int64), np.array([b for _, b in vecs.diffs], np.int64),
                       nv, row_vec, row_c, tuple(targets), st, sp, sf, sv, so, symbolic)


# ----------------------------------------------------------------------------- evaluation
def _const(plan: ClosurePlan, x, like):
    return bk.asarray(x, symbolic=True) if (like.dtype == object and not plan.symbolic) else x


def _rotate(R, body, n):
    """R_WB n for each (body, n): R (..., nb, 3, 3), body (k,), n (k, 3) -> (..., k, 3) (columns summed in order)."""
    Rg = R[..., body, :, :]
    return Rg[..., 0] * n[:, None, 0] + Rg[..., 1] * n[:, None, 1] + Rg[..., 2] * n[:, None, 2]


def _vectors(plan: ClosurePlan, U, P):
    """X (..., nv + 1, 3): the directions U, the differences of the points P, and one zero vector."""
    nd = U.shape[-2]
    X = bk.zeros(P.shape[:-2] + (plan.zero + 1, 3), np.result_type(U.dtype, P.dtype))
    X[..., :nd, :] = U
    X[..., nd:plan.zero, :] = P[..., plan.diff_b, :] - P[..., plan.diff_a, :]
    return X


def _points(plan: ClosurePlan, p_WB, Rr):
    """Every point p_WQ (..., np, 3) = p_WB + R_WB r, from its body's p_WB and Rr (..., np, 3) = R_WB r
    (the ground's points are their r, a body origin's its p_WB)."""
    kind, b = plan.pt_kind, plan.pt_body
    P = bk.zeros(p_WB.shape[:-2] + (len(kind), 3), np.result_type(p_WB.dtype, Rr.dtype))
    P[..., kind == 0, :] = Rr[..., kind == 0, :]
    P[..., kind == 1, :] = p_WB[..., b[kind == 1], :]
    P[..., kind == 2, :] = p_WB[..., b[kind == 2], :] + Rr[..., kind == 2, :]
    return P


def _rotated(plan: ClosurePlan, R_WB, body, vecs, dtype_like):
    """R_WB v (..., k, 3) of vectors on bodies (the ground's as they are, zeros as zeros)."""
    v = _const(plan, vecs, dtype_like)
    out = bk.zeros(R_WB.shape[:-3] + v.shape, np.result_type(R_WB.dtype, v.dtype))
    const = body == 0
    out[..., const, :] = v[const]
    moving = ~const
    if moving.any():
        out[..., moving, :] = _rotate(R_WB, body[moving], v[moving])
    return out


def closure_vectors(plan: ClosurePlan, R_WB, p_WB):
    """Every vector of the rows, X (..., nv + 1, 3), from the bodies' poses (the last one is 0):
    directions u = R_WB n, differences p_WQb − p_WQa with p_WQ = p_WB + R_WB r.

    >>> import linkwork as lw
    >>> from linkwork.mechanisms.parallel import slider_crank
    >>> lm = slider_crank(1.0, 3.0).compile()
    >>> kin = lw.kinematics(lm.tree, lm.guess_vector(None))
    >>> closure_vectors(lm.plan, kin.R_WB, kin.p_WB).shape          # its vectors and the zero vector
    (10, 3)
    """
    U = _rotated(plan, R_WB, plan.dir_body, plan.dir_n, R_WB)
    gen = plan.pt_kind == 2
    Rr = _const(plan, plan.pt_r, R_WB) + bk.zeros(R_WB.shape[:-3] + plan.pt_r.shape, R_WB.dtype)
    if gen.any():
        Rr[..., gen, :] = _rotate(R_WB, plan.pt_body[gen], _const(plan, plan.pt_r, R_WB)[gen])
    return _vectors(plan, U, _points(plan, p_WB, Rr))


def closure_vector_rates(plan: ClosurePlan, kin):
    """(X, Ẋ, Ẍ) (..., nv + 1, 3) from a kinematics result with rates and accelerations.

    Directions: u̇ = ω × u, ü = α × u + ω × u̇; points Q = B + ρ, ρ = R_WB r:
    v_Q = v_B + ω × ρ, a_Q = a_B + α × ρ + ω × (ω × ρ) (all in W).

    >>> import linkwork as lw
    >>> from linkwork.mechanisms.parallel import slider_crank
    >>> lm = slider_crank(1.0, 3.0).compile()
    >>> q = lm.guess_vector(None)
    >>> X, Xd, Xdd = closure_vector_rates(lm.plan, lw.kinematics(lm.tree, q, np.ones(3), np.zeros(3)))
    >>> X.shape == Xd.shape == Xdd.shape
    True
    """
    R, p = kin.R_WB, kin.p_WB
    w, v, al, a = kin.w_WB_W, kin.v_WB_W, kin.alpha_WB_W, kin.a_WB_W
    n, r = _const(plan, plan.dir_n, R), _const(plan, plan.pt_r, R)
    db, pb = plan.dir_body, plan.pt_body
    U = matvec(R[..., db, :, :], n)
    Ud = cross(w[..., db, :], U)
    Udd = cross(al[..., db, :], U) + cross(w[..., db, :], Ud)
    rho = matvec(R[..., pb, :, :], r)
    wxr = cross(w[..., pb, :], rho)
    P, V = p[..., pb, :] + rho, v[..., pb, :] + wxr
    A = a[..., pb, :] + cross(al[..., pb, :], rho) + cross(w[..., pb, :], wxr)
    return tuple(_vectors(plan, X, Y) for X, Y in ((U, P), (Ud, V), (Udd, A)))


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def phi_of(plan: ClosurePlan, X):
    """Φ (..., m) = u·w − u2·w2 − c from the vectors X of :func:`closure_vectors`.

    >>> import linkwork as lw
    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> kin = lw.kinematics(lm.tree, np.zeros(3))                      # all links along x: the loop is open
    >>> phi_of(lm.plan, closure_vectors(lm.plan, kin.R_WB, kin.p_WB)).round(12)[:3] + 0.0
    array([3.5, 0. , 0. ])
    """
    V = plan.row_vec
    c = _const(plan, plan.row_c, X)
    f = _dot(X[..., V[:, 0], :], X[..., V[:, 1], :]) - c
    if np.any(V[:, 2] != plan.zero):
        f = f - _dot(X[..., V[:, 2], :], X[..., V[:, 3], :])
    return f


def phi_q_of(plan: ClosurePlan, X, J, cols=None):
    """Φ_q[..., cols] (..., m, nc) by (C1) from the vectors X and the targets' Jacobians J (..., k, 6, nq).

    >>> import linkwork as lw
    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> q = lm.guess_vector(None)
    >>> kin = lw.kinematics(lm.tree, q)
    >>> J = np.stack([lw.jacobian(lm.tree, q, body=b) for b, _ in lm.plan.targets])     # (k, 6, nq)
    >>> bool(np.allclose(phi_q_of(lm.plan, closure_vectors(lm.plan, kin.R_WB, kin.p_WB), J), lm.phi_q(q)))
    True
    """
    nq = J.shape[-1]
    if J.shape[-3] == 0 or plan.m == 0:                                        # nothing moves: Φ_q = 0
        return bk.zeros(X.shape[:-2] + (plan.m, nq if cols is None else len(cols)), np.result_type(X.dtype, J.dtype))
    lam = plan.slot_f[..., None] * X[..., plan.slot_o, :]                      # (..., m, L, 3)
    ang = plan.slot_part == 1
    if ang.any():
        lam[..., ang, :] = plan.slot_f[ang][..., None] * cross(X[..., plan.slot_v[ang], :], X[..., plan.slot_o[ang], :])
    J6 = J.reshape(J.shape[:-3] + (-1, nq))                                   # row 6 t + 3 part + c
    out = None
    for s in range(plan.slot_t.shape[1]):             # Σ over the slots and components, in a fixed order
        first = 6 * plan.slot_t[:, s] + 3 * plan.slot_part[:, s]
        for c in range(3):
            term = lam[..., :, s, c, None] * np.take(J6, first + c, axis=-2)  # (..., m, nq)
            out = term if out is None else out + term
    return out if cols is None else out[..., cols]


def bias_of(plan: ClosurePlan, X, Xd, Xdd):
    """b (..., m) by (C2): ü·w + 2 u̇·ẇ + u·ẅ − (the same for u2·w2).

    >>> import linkwork as lw
    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> q, qd = lm.guess_vector(None), np.array([1.0, -0.5, 0.2])
    >>> kin = lw.kinematics(lm.tree, q, qd, np.zeros(3))
    >>> bool(np.allclose(bias_of(lm.plan, *closure_vector_rates(lm.plan, kin)), lm.bias(q, qd)))
    True
    """
    V = plan.row_vec

    def product(i, k):
        return (_dot(Xdd[..., V[:, i], :], X[..., V[:, k], :]) + 2 * _dot(Xd[..., V[:, i], :], Xd[..., V[:, k], :])
                + _dot(X[..., V[:, i], :], Xdd[..., V[:, k], :]))

    return product(0, 1) - product(2, 3)
