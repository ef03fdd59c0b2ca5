"""The compiled solver: Φ, Φ_q and the Levenberg–Marquardt iteration per sample, on the engine's outputs.

Each evaluation is one call of the compiled engine,
``fast_kinematics(tree, q, jacobian_of=plan.targets)`` — the bodies' poses R_WB, p_WB and
the Jacobians J (6, nq) of the bodies the rows touch — followed by one Numba kernel
that, per sample, forms the rows' vectors and the closure formulas of
:mod:`linkwork.loops.closure` on them:

    Φ_row = u·w − u2·w2 − c,      Φ_q[row] = Σ_s λ_sᵀ J_s[part_s]          (closure's C1)

in the same order of operations (the two agree to 1e-12 by test, ``tests/test_loops_fast.py``;
the NumPy functions are the definition, and the path for SymPy, complex numbers and the
reference engine), and — in the solver — the iteration of
:func:`linkwork.loops.solver.levenberg_marquardt`: accept the trial if |Φ|² fell
(μ /= 3, else μ *= 8, clipped to [1e-12, 1e12]), then the stationarity measure and the
next trial q + Δ from

    (JᵀJ + μ D) Δ = −JᵀΦ,     D = diag(JᵀJ) + 1e-12

by a Cholesky factorization in the normal matrix's profile (a failed factorization
gives Δ = 0: the trial is rejected and μ grows).  Φ_q is kept packed — each row's
possibly nonzero columns, those of the joints on its bodies' paths — and the columns
are ordered by reverse Cuthill–McKee when that shrinks the profile, so sparse, banded
couplings (a tower of platforms) cost in proportion to the profile, not to n³.  No
model encoding of its own: the tree is the engine's, the rows the closure plan's.

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import four_bar
>>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
>>> F, J = compiled_closure(lm, lm.guess_vector(None)[None], list(range(3)))
>>> F.shape, J.shape
((1, 5), (1, 5, 3))
"""

from __future__ import annotations

import math
import threading
import weakref
from typing import NamedTuple

import numpy as np

from ..engines.driver import require_numba
from ..fast import fast_kinematics

__all__ = ["RowTables", "ColumnPlan", "SolverPlan", "solver_plan", "prepare", "compiled_closure",
           "compiled_solve_block"]


# ----------------------------------------------------------------------------- the kernels' tables
class RowTables(NamedTuple):
    """The closure plan (:class:`linkwork.loops.closure.ClosurePlan`) as the kernels read it.

    Directions u = R_WB n: ``dir_body``, ``dir_n``; points p_WQ = p_WB + R_WB r: ``pt_body``, ``pt_r``;
    differences ``diff_b`` − ``diff_a`` (into the points); rows u·w − u2·w2 − c: ``row_vec`` (m, 4)
    (indices of u, w, u2, w2), ``row_c``; the rows' Jacobian slots (m, s): ``slot_target`` (which
    Jacobian), ``slot_part`` (0 linear, 1 angular), ``slot_factor``, ``slot_vec``, ``slot_other``;
    each target's nonzero columns ``path_cols`` (t, ·) and their count ``path_len``.
    """

    dir_body: np.ndarray
    dir_n: np.ndarray
    pt_body: np.ndarray
    pt_r: np.ndarray
    diff_a: np.ndarray
    diff_b: np.ndarray
    row_vec: np.ndarray
    row_c: np.ndarray
    slot_target: np.ndarray
    slot_part: np.ndarray
    slot_factor: np.ndarray
    slot_vec: np.ndarray
    slot_other: np.ndarray
    path_cols: np.ndarray
    path_len: np.ndarray


class ColumnPlan(NamedTuple):
    """The solver's column plan for one column set of a loop model.

    ``pos_col`` (nc,): the q column of each position; ``nonzero``, ``nonzero_span`` (m, 2): each row's
    possibly nonzero positions, ascending (start, length into ``nonzero``) — the columns of the joints
    on the paths of the frames its slots touch; ``first_col`` (nc,): the first column of each row of
    the normal matrix's profile.
    """

    pos_col: np.ndarray
    nonzero: np.ndarray
    nonzero_span: np.ndarray
    first_col: np.ndarray


#: the name this plan had before (documented alias)
SolverPlan = ColumnPlan


# ----------------------------------------------------------------------------- the kernels (Numba)
def _rows_py(R, p, J, k, rows, cols, X, P, ROW, F, Jp, kf, dense):
    """Φ into F[kf] and Φ_q into Jp[kf] for configuration k of R, p, J: packed (the rows' nonzeros
    nonzero, positions into pos_col) or, with ``dense``, Jp[kf] (m, nc).  A target t's Jacobian is nonzero
    only in its path's columns path_cols[t, :path_len[t]].  ``rows``: the closure plan's
    :class:`RowTables`; ``cols``: the column plan's :class:`ColumnPlan`."""
    dir_body, dir_n, pt_body, pt_r = rows.dir_body, rows.dir_n, rows.pt_body, rows.pt_r
    diff_a, diff_b, row_vec, row_c = rows.diff_a, rows.diff_b, rows.row_vec, rows.row_c
    slot_target, slot_part, slot_factor = rows.slot_target, rows.slot_part, rows.slot_factor
    slot_vec, slot_other, path_cols, path_len = rows.slot_vec, rows.slot_other, rows.path_cols, rows.path_len
    pos_col, nonzero, nonzero_span = cols.pos_col, cols.nonzero, cols.nonzero_span
    nd = dir_body.shape[0]
    for i in range(nd):                                             # directions u = R_WB n
        b = dir_body[i]
        for r in range(3):
            X[i, r] = R[k, b, r, 0] * dir_n[i, 0] + R[k, b, r, 1] * dir_n[i, 1] + R[k, b, r, 2] * dir_n[i, 2]
    for i in range(pt_body.shape[0]):                                    # points p_WQ = p_WB + R_WB r
        b = pt_body[i]
        for r in range(3):
            P[i, r] = p[k, b, r] + (R[k, b, r, 0] * pt_r[i, 0] + R[k, b, r, 1] * pt_r[i, 1]
                                    + R[k, b, r, 2] * pt_r[i, 2])
    for i in range(diff_a.shape[0]):                                    # differences p_WQb − p_WQa
        for r in range(3):
            X[nd + i, r] = P[diff_b[i], r] - P[diff_a[i], r]
    nq = ROW.shape[0]
    for i in range(row_vec.shape[0]):
        u, w, u2, w2 = row_vec[i, 0], row_vec[i, 1], row_vec[i, 2], row_vec[i, 3]
        f = (X[u, 0] * X[w, 0] + X[u, 1] * X[w, 1] + X[u, 2] * X[w, 2]) - row_c[i]
        if u2 != X.shape[0] - 1:
            f = f - (X[u2, 0] * X[w2, 0] + X[u2, 1] * X[w2, 1] + X[u2, 2] * X[w2, 2])
        F[kf, i] = f
        for c in range(nq):
            ROW[c] = 0.0
        for s in range(slot_target.shape[1]):                                # Σ_s λ_sᵀ J_s, slot by slot (C1)
            o, fs = slot_other[i, s], slot_factor[i, s]
            if fs == 0.0:
                continue
            if slot_part[i, s] == 0:
                l0, l1, l2 = fs * X[o, 0], fs * X[o, 1], fs * X[o, 2]
            else:
                v = slot_vec[i, s]
                l0 = fs * (X[v, 1] * X[o, 2] - X[v, 2] * X[o, 1])
                l1 = fs * (X[v, 2] * X[o, 0] - X[v, 0] * X[o, 2])
                l2 = fs * (X[v, 0] * X[o, 1] - X[v, 1] * X[o, 0])
            t, base = slot_target[i, s], 3 * slot_part[i, s]
            for h in range(path_len[t]):
                c = path_cols[t, h]
                ROW[c] += l0 * J[k, t, base, c]
                ROW[c] += l1 * J[k, t, base + 1, c]
                ROW[c] += l2 * J[k, t, base + 2, c]
        if dense:
            for a in range(pos_col.shape[0]):
                Jp[kf, i, a] = ROW[pos_col[a]]
        else:
            for h in range(nonzero_span[i, 0], nonzero_span[i, 0] + nonzero_span[i, 1]):
                Jp[kf, h] = ROW[pos_col[nonzero[h]]]


def _closure_kernel_py(R, p, J, rows, cols, F, Jd, lo, hi):
    """Rows lo..hi of F (N, m) and the dense Jd (N, m, nc) from the engine's R, p, J of those configurations."""
    X = np.zeros((rows.dir_body.shape[0] + rows.diff_a.shape[0] + 1, 3))
    P = np.zeros((rows.pt_body.shape[0], 3))
    ROW = np.zeros(J.shape[3])
    for k in range(lo, hi):
        _rows_nb(R, p, J, k - lo, rows, cols, X, P, ROW, F, Jd, k, True)


def _normal_step(A, g, Jk, Fk, cols, nc, mu):
    """g = JᵀΦ, A = JᵀJ (lower profile), then A + μ (diag A + 1e-12) factored in place and g ← −A⁻¹ g.
    Returns (|g|, tr JᵀJ, ok)."""
    nonzero, nonzero_span, first_col = cols.nonzero, cols.nonzero_span, cols.first_col
    for a_ in range(nc):
        g[a_] = 0.0
        for b_ in range(first_col[a_], a_ + 1):
            A[a_, b_] = 0.0
    for i in range(nonzero_span.shape[0]):
        fi = Fk[i]
        e = nonzero_span[i, 0] + nonzero_span[i, 1]
        for h in range(nonzero_span[i, 0], e):
            ca, ja = nonzero[h], Jk[h]
            g[ca] += ja * fi
            for h2 in range(h, e):
                A[nonzero[h2], ca] += ja * Jk[h2]                        # lower triangle: nonzero ascending
    tr, gn = 0.0, 0.0
    for a_ in range(nc):
        tr += A[a_, a_]
        gn += g[a_] * g[a_]
        A[a_, a_] += mu * (A[a_, a_] + 1e-12)
    for i2 in range(nc):                                            # Cholesky in the profile, row by row
        f0 = first_col[i2]
        for j in range(f0, i2):
            s = A[i2, j]
            for h in range(max(f0, first_col[j]), j):
                s -= A[i2, h] * A[j, h]
            A[i2, j] = s / A[j, j]
        s = A[i2, i2]
        for h in range(f0, i2):
            s -= A[i2, h] * A[i2, h]
        if not s > 0.0:
            return math.sqrt(gn), tr, False
        A[i2, i2] = math.sqrt(s)
    for i2 in range(nc):                                            # L y = −g
        s = -g[i2]
        for h in range(first_col[i2], i2):
            s -= A[i2, h] * g[h]
        g[i2] = s / A[i2, i2]
    for i2 in range(nc - 1, -1, -1):                                # Lᵀ Δ = y, column by column
        g[i2] = g[i2] / A[i2, i2]
        for h in range(first_col[i2], i2):
            g[h] -= A[i2, h] * g[i2]
    return math.sqrt(gn), tr, True


def _iteration_kernel_py(R, p, J, rows, cols, first, want_step, tol, q, qt, F, Jp, mu, r, it, grad, ss, lo, hi):
    """One Levenberg–Marquardt iteration of configurations lo..hi (R, p, J: the engine at their trial qt).

    Accept the trial if |Φ|² fell (``first``: R, p, J are at the start q = qt), update μ, then,
    unless converged, the stationarity measure and the next trial qt = q + Δ."""
    pos_col, nonzero = cols.pos_col, cols.nonzero
    m, nc, nq = rows.row_vec.shape[0], pos_col.shape[0], q.shape[1]
    X = np.zeros((rows.dir_body.shape[0] + rows.diff_a.shape[0] + 1, 3))
    P = np.zeros((rows.pt_body.shape[0], 3))
    ROW = np.zeros(J.shape[3])
    Ft, Jt = np.zeros((1, m)), np.zeros((1, nonzero.shape[0]))
    A, g = np.zeros((nc, nc)), np.zeros(nc)
    for k in range(lo, hi):
        _rows_nb(R, p, J, k - lo, rows, cols, X, P, ROW, Ft, Jt, 0, False)
        s2, rm = 0.0, 0.0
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
            for h in range(nonzero.shape[0]):
                Jp[k, h] = Jt[0, h]
            ss[k] = s2
            r[k] = rm
        if not want_step or r[k] <= tol or nc == 0:
            continue
        gn, tr, ok = _normal_nb(A, g, Jp[k], F[k], cols, nc, mu[k])
        den = math.sqrt(tr * ss[k])
        grad[k] = gn / (den if den > 1e-300 else 1e-300)
        for c in range(nq):
            qt[k, c] = q[k, c]
        if ok:
            for a_ in range(nc):
                qt[k, pos_col[a_]] += g[a_]


_rows_nb = _normal_nb = _closure_nb = _iteration_nb = None
_LOCK = threading.Lock()


def _kernels():
    """(closure kernel, LM kernel), compiled on first use (or loaded from Numba's on-disk cache)."""
    global _rows_nb, _normal_nb, _closure_nb, _iteration_nb
    if _iteration_nb is None:
        with _LOCK:
            if _iteration_nb is None:
                numba = require_numba("linkwork.loops' compiled solver")
                opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")
                _rows_nb = numba.njit(inline="always", **opts)(_rows_py)
                _normal_nb = numba.njit(inline="always", **opts)(_normal_step)
                _closure_nb = numba.njit(**opts)(_closure_kernel_py)
                _iteration_nb = numba.njit(**opts)(_iteration_kernel_py)
    return _closure_nb, _iteration_nb


# ----------------------------------------------------------------------------- plans and drivers
_PLANS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _path_columns(lm) -> list:
    """For each Jacobian target, the q columns of the moving joints on its body's path (where J ≠ 0)."""
    tree = lm.tree
    return [sorted({tree.q_index[i] for i in tree.ancestors(b) if i > 0 and tree.joint_type[i] != "fixed"})
            for b, _ in lm.plan.targets]


def _row_columns(lm) -> list:
    """For each row, the q columns its Φ_q can be nonzero in (union over its slots' bodies' paths)."""
    plan, path_cols = lm.plan, _path_columns(lm)
    return [sorted({c for s in range(plan.slot_t.shape[1]) if plan.slot_f[i, s] != 0
                    for c in path_cols[plan.slot_t[i, s]]}) for i in range(plan.m)]


def _profile(rows, order, nc):
    """FC in the positions ``order`` (old position -> new position)."""
    fc = np.arange(nc)
    for r in rows:
        if r:
            new = [order[a] for a in r]
            lo = min(new)
            for a in new:
                fc[a] = min(fc[a], lo)
    return fc


def _reordered(rows, nc):
    """(order, FC): reverse Cuthill–McKee on the rows' column graph when it shrinks the profile."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    order = np.arange(nc)
    fc = _profile(rows, order, nc)
    ij = [(a, b) for r in rows for a in r for b in r]
    if nc > 2 and ij:
        a_, b_ = np.array(ij).T
        perm = np.asarray(reverse_cuthill_mckee(csr_matrix((np.ones(len(ij)), (a_, b_)), shape=(nc, nc)),
                                                symmetric_mode=True))
        alt = np.empty(nc, np.int64)
        alt[perm] = np.arange(nc)                        # old position -> new position
        fc_alt = _profile(rows, alt, nc)
        if np.sum(np.arange(nc) - fc_alt) < np.sum(np.arange(nc) - fc):
            order, fc = alt, fc_alt
    return order, fc


def solver_plan(lm, cols, reorder: bool = False) -> ColumnPlan:
    """The :class:`ColumnPlan` of ``cols`` (memoised per loop model); ``reorder`` (the solver) may
    permute the positions; Φ_q's own column order is kept otherwise.

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> sp = solver_plan(lm, lm.passive)
    >>> sp.pos_col.tolist(), sp.nonzero_span[:, 1].tolist()   # each row's nonzero passive columns
    ([1, 2], [2, 2, 2, 2, 2])
    """
    memo = _PLANS.setdefault(lm, {})
    key = (tuple(int(c) for c in cols), bool(reorder))
    if key not in memo:
        cols = list(key[0])
        nc = len(cols)
        pos_of = {c: a for a, c in enumerate(cols)}
        rows = [sorted(pos_of[c] for c in rc if c in pos_of) for rc in _row_columns(lm)]
        order, fc = _reordered(rows, nc) if reorder else (np.arange(nc), _profile(rows, np.arange(nc), nc))
        colv = np.empty(nc, np.int64)
        colv[order] = cols
        NZ, NZS = [], []
        for r in rows:
            new = sorted(int(order[a]) for a in r)
            NZS.append([len(NZ), len(new)])
            NZ.extend(new)
        memo[key] = ColumnPlan(colv, np.array(NZ, np.int64), np.array(NZS, np.int64).reshape(-1, 2),
                               np.asarray(fc, np.int64))
    return memo[key]


def _plan_args(lm) -> tuple:
    """The closure plan's arrays, and the targets' path columns (TC padded, TN counts), for the kernels."""
    memo = _PLANS.setdefault(lm, {})
    if "args" not in memo:
        plan, paths = lm.plan, _path_columns(lm)
        TC = np.zeros((max(1, len(paths)), max([1] + [len(c) for c in paths])), np.int64)
        for t, c in enumerate(paths):
            TC[t, :len(c)] = c
        TN = np.array([len(c) for c in paths] or [0], np.int64)
        memo["args"] = RowTables(plan.dir_body, np.asarray(plan.dir_n, float), plan.pt_body,
                                 np.asarray(plan.pt_r, float), plan.diff_a, plan.diff_b, plan.row_vec,
                                 np.asarray(plan.row_c, float), plan.slot_t, plan.slot_part, plan.slot_f,
                                 plan.slot_v, plan.slot_o, TC, TN)
    return memo["args"]


def _engine(lm, q):
    """(R_WB, p_WB, J): the compiled engine at q (n, nq), J the plan's targets' Jacobians (n, k, 6, nq)."""
    if not lm.plan.targets:
        kin = fast_kinematics(lm.tree, q, threads=1)
        return kin.R_WB, kin.p_WB, np.zeros((q.shape[0], 1, 6, q.shape[1]))
    kin, J = fast_kinematics(lm.tree, q, jacobian_of=list(lm.plan.targets), threads=1)
    return kin.R_WB, kin.p_WB, J


def prepare(lm, cols) -> None:
    """Compile the kernels and make the solver's plans for ``cols`` (before the threads share them).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> prepare(lm, lm.passive)
    """
    _kernels()
    solver_plan(lm, cols, reorder=True)
    _plan_args(lm)


def compiled_closure(lm, q: np.ndarray, cols, run=None):
    """(Φ (N, m), Φ_q[:, :, cols] (N, m, nc)) of real q (N, nq) by the engine and the closure kernel;
    ``run(N, task)`` runs ``task(lo, hi)`` over the batch (default: in blocks of 1024, here).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> q = lm.guess_vector(None)[None]
    >>> F, J = compiled_closure(lm, q, lm.passive)
    >>> bool(np.allclose(F, lm.phi(q, fast=False))), bool(np.allclose(J, lm.phi_q(q, lm.passive, fast=False)))
    (True, True)
    """
    closure_k, _ = _kernels()
    sp = solver_plan(lm, cols)
    _plan_args(lm)
    N, m = q.shape[0], lm.plan.m
    F, Jd = np.empty((N, m)), np.empty((N, m, len(sp.pos_col)))
    args = _plan_args(lm)

    def task(lo, hi):
        R, p, J = _engine(lm, q[lo:hi])
        closure_k(R, p, J, args, sp, F, Jd, lo, hi)
        return 0.0

    if run is None:
        for lo in range(0, N, 1024):
            task(lo, min(N, lo + 1024))
    else:
        run(N, task)
    return F, Jd


def compiled_solve_block(lm, qf, out, lo, hi, cols, tol, max_iter):
    """Levenberg–Marquardt on the configurations lo..hi of qf (N, nq) (written back in place, with
    ``out`` = (|Φ|∞, iterations, stationarity) (N,)): one engine call and one kernel call per
    iteration; the converged samples leave the working set (compacted) after every iteration.

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> q = lm.guess_vector(None)[None] + [0.0, 0.3, -0.2]          # off the constraint surface
    >>> out = (np.zeros(1), np.zeros(1, int), np.zeros(1))
    >>> prepare(lm, lm.passive); compiled_solve_block(lm, q, out, 0, 1, lm.passive, 1e-12, 60)
    >>> bool(out[0][0] <= 1e-12), int(out[1][0]) > 0
    (True, True)
    """
    _, iterate_k = _kernels()
    sp = solver_plan(lm, cols, reorder=True)
    args = _plan_args(lm)
    r_out, it_out, grad_out = out
    n, m, nc = hi - lo, lm.plan.m, len(sp.pos_col)
    st = dict(idx=np.arange(lo, hi), q=qf[lo:hi].copy(), F=np.empty((n, m)), Jp=np.empty((n, len(sp.nonzero))),
              mu=np.full(n, 1e-6), r=np.zeros(n), it=np.zeros(n, dtype=np.int64), grad=np.full(n, np.inf),
              ss=np.zeros(n))
    st["qt"] = st["q"].copy()

    def sweep(first, want_step):
        R, p, J = _engine(lm, st["qt"])
        iterate_k(R, p, J, args, sp, first, want_step, tol, st["q"], st["qt"], st["F"], st["Jp"], st["mu"], st["r"],
                  st["it"], st["grad"], st["ss"], 0, len(st["idx"]))

    def leave(mask):
        i = st["idx"][mask]
        qf[i], r_out[i], it_out[i], grad_out[i] = st["q"][mask], st["r"][mask], st["it"][mask], st["grad"][mask]

    sweep(True, max_iter > 0)
    for k in range(max_iter):
        done = st["r"] <= tol
        if nc == 0:
            break
        if done.any():                            # the converged leave the working set
            leave(done)
            st = {name: x[~done] for name, x in st.items()}
            if not len(st["idx"]):
                break
        sweep(False, k < max_iter - 1)
    leave(np.ones(len(st["idx"]), dtype=bool))
