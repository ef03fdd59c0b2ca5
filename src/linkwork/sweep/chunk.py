"""One chunk of a sweep, computed anywhere (in-process or on a Dask worker): :func:`run_chunk`.

* **trees**: the tree's kinematics on the plan's engine (:func:`linkwork.engines.kinematics`);
* **closed loops**: :func:`linkwork.solve` for the whole chunk from the plan's guess; with
  ``warm_start`` every sample that did not assemble is solved again from the solution of
  the nearest assembled sample before it (after it, if none is before), in up to
  :data:`~linkwork.sweep.plan.RETRIES` rounds; then :func:`linkwork.motion` for the rates
  (samples at a direct singularity keep their positions and get NaN rates); samples that
  do not assemble have NaN outputs (their actuated inputs are kept in ``q``);
* **closed-loop grids of two or more ranges** (:func:`is_loop_grid`): the whole grid is solved once
  per process by continuation from neighbours on the seed's assembly mode
  (:func:`linkwork.loops.grid.solve_grid`, the seed the grid sample nearest the guess; memoised,
  :data:`GRID_MEMO`), and each chunk takes its rows: one assembly mode, revolute passive angles
  wrapped to (−π, π]; samples not reached from the seed without crossing a singularity are not
  assembled (a LoopWarning says how many).  The fill is sequential, so on Dask each worker repeats
  it once; the chunks and their fields stay as they are.

Then the plan's fields are taken from the kinematics (:func:`extract`).

>>> import numpy as np, linkwork as lw
>>> from linkwork.sweep.plan import make_plan
>>> p = make_plan(lw.mechanisms.planar_3r(1, 1, 1), np.zeros((2, 3)), outputs=["tool.p"])
>>> out = run_chunk(p.system, p.task, next(p.jobs(False)))
>>> out.fields["tool.p"].tolist()
[[3.0, 0.0, 0.0], [3.0, 0.0, 0.0]]
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..engines import kinematics as engine_kinematics
from ..errors import ConvergenceError, SingularityError
from ..kinematics import Kinematics
from ..loops import LoopSolution, LoopWarning, SingularityWarning, classify_singularity, motion, solve
from ..loops.grid import solve_grid
from ..loops.singularities import RATE_TOL, rate_uncertainty
from ..model import Model
from ..platform import frame_of_points
from ..points import point_kinematics
from .inputs import Grid, linspace_at
from .plan import RETRIES, ChunkPlan, Job
from .store import write_chunk

__all__ = ["ChunkOut", "KIN_ARRAYS", "GRID_MEMO", "run_chunk", "extract", "is_loop_grid"]

#: the array fields of a Kinematics result
KIN_ARRAYS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")
#: grid continuations kept per process (a grid's chunks share one fill)
GRID_MEMO = 2
_GRIDS: list = []


@dataclass(frozen=True)
class ChunkOut:
    """What a chunk returns: its fields (None when it wrote them itself), failures and warnings."""

    index: int
    lo: int
    hi: int
    fields: dict | None
    n_failed: int
    warnings: tuple             # (category, message, count)


def _tree_kin(tree: Model, plan: ChunkPlan, q, qd, qdd, reuse: dict | None = None) -> Kinematics:
    """The tree's kinematics of a chunk.  ``reuse`` (where a chunk's results are copied out before
    the next one runs): the previous chunk's result, overwritten by the compiled engines (no allocation)."""
    if plan.engine == "numpy":
        return engine_kinematics(tree, q, qd, qdd, engine="numpy")
    key = (tree, q.shape, qd is None, qdd is None)
    out = reuse.get(key) if reuse is not None else None
    kin = engine_kinematics(tree, q, qd, qdd, engine=plan.engine, threads=plan.threads, out=out)
    if reuse is not None:
        reuse.clear()
        reuse[key] = kin
    return kin


def _in_W(R, x):
    """R x for stacks of 3×3 matrices and 3-vectors (einsum: several times faster than matmul here)."""
    return np.einsum("...ij,...j->...i", R, x)


def _rates_rows(r, n):
    """A job's rates as (n, k) (a constant (k,) broadcast)."""
    if r is None:
        return None
    return np.broadcast_to(r, (n, r.shape[-1])) if r.ndim == 1 else r


def _warm_retries(mech, plan: ChunkPlan, x, q, conv, res, it) -> None:
    """Solve the samples that did not assemble again from their nearest assembled neighbour (in place)."""
    names = plan.input_names
    n = x.shape[0]
    idx = np.arange(n)
    for _ in range(RETRIES):
        if conv.all() or not conv.any():
            break
        before = np.maximum.accumulate(np.where(conv, idx, -1))
        after = np.minimum.accumulate(np.where(conv, idx, n)[::-1])[::-1]
        src = np.where(before >= 0, before, after)
        retry = np.flatnonzero(~conv)
        sub = solve(mech, {k: x[retry, i] for i, k in enumerate(names)}, q[src[retry]], tol=plan.tol,
                    max_iter=plan.max_iter, raise_on_failure=False)
        got = np.asarray(sub.converged, dtype=bool)
        if not got.any():
            break
        rows = retry[got]
        q[rows] = sub.q_tree[got]
        conv[rows] = True
        res[rows] = np.asarray(sub.residual)[got]
        it[rows] += np.asarray(sub.iterations)[got]


def is_loop_grid(plan: ChunkPlan, x) -> bool:
    """Whether a chunk's inputs are a closed loop's grid of two or more ranges (solved by grid continuation)."""
    return plan.kind == "loop" and isinstance(x, Grid) and sum(k > 1 for _, _, _, k in x.axes) >= 2


def _grid_solution(mech, plan: ChunkPlan, grid: Grid):
    """:func:`linkwork.loops.solve_grid` of the whole grid, memoised per process (the latest
    :data:`GRID_MEMO` ones): every chunk of the grid takes its rows from one fill."""
    key = (grid, plan.input_names, None if plan.guess is None else np.asarray(plan.guess).tobytes(), plan.tol)
    for m, k, sol in _GRIDS:
        if m is mech and k == key:
            return sol
    spec = {plan.input_names[c]: linspace_at(a, b, k, np.arange(k)) for c, a, b, k in grid.axes}
    spec.update({plan.input_names[c]: v for c, v in grid.fixed})
    try:
        sol = solve_grid(mech, spec, plan.guess, tol=plan.tol)
    except ConvergenceError:                        # no sample of the grid assembles from the guess
        sol = None
    _GRIDS.insert(0, (mech, key, sol))
    del _GRIDS[GRID_MEMO:]
    return sol


def _grid_rows(mech, plan: ChunkPlan, grid: Grid, lo: int, hi: int, caught: list):
    """Rows lo..hi of the grid's continuation: (q (n, nq), converged, residual, iterations)."""
    sol = _grid_solution(mech, plan, grid)
    if sol is None:
        n, nq = hi - lo, mech.compile(plan.input_names).tree.nq
        q = np.full((n, nq), np.nan)
        q[:, list(mech.compile(plan.input_names).actuated)] = grid.rows(lo, hi)
        return q, np.zeros(n, dtype=bool), np.full(n, np.nan), np.zeros(n, dtype=np.int64)
    nq = sol.q_tree.shape[-1]
    conv = np.array(sol.converged.reshape(-1)[lo:hi], dtype=bool)
    res = np.array(sol.residual.reshape(-1)[lo:hi], dtype=float)
    out = (np.array(sol.q_tree.reshape(-1, nq)[lo:hi]), conv, res,
           np.array(sol.iterations.reshape(-1)[lo:hi], dtype=np.int64))
    if not conv.all():
        text = ("a grid sample is not reached from the seed's assembly mode without crossing a singularity "
                "(outside the workspace, or only in another mode): marked as not assembled")
        caught.extend([warnings.WarningMessage(LoopWarning(text), LoopWarning, __file__, 0)] * int(np.sum(~conv)))
    return out


def _solve_chunk(mech, plan: ChunkPlan, x: np.ndarray):
    """Solve the loops for the chunk's actuated rows x (n, na): (q (n, nq), converged, residual, iterations)."""
    act = {k: x[:, i] for i, k in enumerate(plan.input_names)}
    sol = solve(mech, act, plan.guess, tol=plan.tol, max_iter=plan.max_iter, raise_on_failure=False)
    q = np.array(sol.q_tree, dtype=float)
    conv = np.array(sol.converged, dtype=bool)
    res = np.array(sol.residual, dtype=float)
    it = np.array(sol.iterations, dtype=np.int64)
    if plan.warm_start:
        _warm_retries(mech, plan, x, q, conv, res, it)
    return q, conv, res, it


def _loop_rates(mech, plan: ChunkPlan, q, conv, res, it, qd, qdd, caught: list):
    """Tree rates (n, nq) from the actuated ones (NaN where not assembled or not determined)."""
    lm = mech.compile(plan.input_names)
    n, nq = q.shape
    qdt = np.full((n, nq), np.nan)
    qddt = None if qdd is None else np.full((n, nq), np.nan)
    rows = np.flatnonzero(conv)
    if not rows.size:
        return qdt, qddt

    def attempt(rows):
        sol = LoopSolution(lm, q[rows], res[rows], it[rows], conv[rows])
        rd = {k: qd[rows, i] for i, k in enumerate(plan.input_names)}
        rdd = None if qdd is None else {k: qdd[rows, i] for i, k in enumerate(plan.input_names)}
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            mot = motion(sol, rd, rdd)
        caught.extend(rec)
        return mot

    try:
        mot = attempt(rows)
    except SingularityError:
        rep = classify_singularity(lm, q[rows])
        bad = np.asarray(rep.direct, dtype=bool) | (rate_uncertainty(lm, q[rows], rep.sigma_p) > RATE_TOL)
        rows = rows[~bad]
        text = (f"{int(np.sum(bad))} sample(s) at a direct singularity (or within the solver's accuracy of one): "
                "their rates are not determined (NaN)")
        caught.append(warnings.WarningMessage(SingularityWarning(text), SingularityWarning, __file__, 0))
        if not rows.size:
            return qdt, qddt
        mot = attempt(rows)
    qdt[rows] = mot.qd_tree
    if qddt is not None:
        qddt[rows] = mot.qdd_tree
    return qdt, qddt


def _body_quantity(kin: Kinematics, b: int, qty: str):
    if qty == "R":
        return kin.R_WB[:, b]
    if qty == "p":
        return kin.p_WB[:, b]
    attr = {"w": "w_WB_B", "v": "v_WB_B", "alpha": "alpha_WB_B", "a": "a_WB_B"}[qty]
    return _in_W(kin.R_WB[:, b], getattr(kin, attr)[:, b])


def extract(system, plan: ChunkPlan, kin: Kinematics, coords: dict, loop: dict | None) -> dict:
    """The plan's fields of one chunk, from its kinematics, coordinates and (loops) solver results."""
    sel = slice(None) if plan.bodies is None else list(plan.bodies)
    out, pts, pfs = {}, {}, {}
    for f in plan.fields:
        kind = f.what[0]
        if kind == "kin":
            _, attr, in_W = f.what
            x = getattr(kin, attr)[:, sel]
            out[f.name] = _in_W(kin.R_WB[:, sel], x) if in_W else x
        elif kind == "coord":
            out[f.name] = coords[f.what[1]]
        elif kind == "loop":
            out[f.name] = loop[f.what[1]]
        elif kind == "body":
            out[f.name] = _body_quantity(kin, f.what[1], f.what[2])
        elif kind == "point":
            _, b, r, qty = f.what
            if (b, r) not in pts:
                pts[(b, r)] = point_kinematics(kin, b, np.asarray(r, float))
            out[f.name] = getattr(pts[(b, r)], qty)
        elif kind == "pframe":
            _, name, qty = f.what
            if name not in pfs:
                points, x_point, x_sense = system.point_frames[name]
                pfs[name] = frame_of_points(kin, points, x_point, x_sense, name=name)
            fm = pfs[name]
            out[f.name] = {"R": fm.R_WF, "p": fm.p_WF, "v": fm.v_WF_W, "a": fm.a_WF_W, "w": fm.w_WF_W,
                           "alpha": fm.alpha_WF_W}[qty]
    dtypes = {f.name: np.dtype(f.dtype) for f in plan.fields}
    return {k: np.ascontiguousarray(v, dtype=dtypes[k]) for k, v in out.items()}


def _masked(kin: Kinematics, failed, bad_rates) -> Kinematics:
    """NaN for every sample that did not assemble, and NaN rates where they are not determined."""
    if not failed.any() and (bad_rates is None or not bad_rates.any()):
        return kin
    vals = {}
    for k in KIN_ARRAYS:
        x = getattr(kin, k)
        if x is None:
            vals[k] = None
            continue
        x = np.array(x, dtype=float)
        x[failed] = np.nan
        if bad_rates is not None and k not in ("R_WB", "p_WB"):
            x[bad_rates] = np.nan
        vals[k] = x
    return Kinematics(kin.model, **vals)


def _loop_chunk(mech, plan: ChunkPlan, x, qd, qdd, caught: list, grid=None):
    """(kinematics, coordinates, solver results, failures) of a closed-loop chunk (``grid``: (Grid, lo, hi)
    of a loop grid, solved by continuation)."""
    lm = mech.compile(plan.input_names)
    q, conv, res, it = _solve_chunk(mech, plan, x) if grid is None else _grid_rows(mech, plan, *grid, caught)
    n_failed = int(np.sum(~conv))
    safe_q = q.copy()
    if n_failed:
        g = plan.guess if plan.guess is not None else lm.guess_vector(None)
        safe_q[~conv] = np.broadcast_to(g, q.shape)[~conv]
        safe_q[np.ix_(~conv, list(lm.actuated))] = x[~conv]
    qdt = qddt = None
    if qd is not None:
        qdt, qddt = _loop_rates(mech, plan, q, conv, res, it, qd, qdd, caught)
    bad_rates = None if qdt is None else ~np.isfinite(qdt).all(-1)
    safe = lambda r: None if r is None else np.where(np.isfinite(r), r, 0.0)  # noqa: E731
    kin = _tree_kin(lm.tree, plan, safe_q, safe(qdt), safe(qddt))
    if n_failed:
        q[np.ix_(~conv, list(lm.passive))] = np.nan
    coords = {"q": q, "qd": qdt, "qdd": qddt}
    loop = {"converged": conv, "residual": res, "iterations": it}
    return _masked(kin, ~conv, bad_rates), coords, loop, n_failed


def _summarise(caught) -> tuple:
    """Warnings of a chunk as (category name, first message, count) per category and message kind."""
    out: dict = {}
    for w in caught:
        cat = getattr(w.category, "__name__", "UserWarning")
        msg = str(w.message)
        key = (cat, re.sub(r"\d+", "#", msg)[:80])
        if key in out:
            out[key][2] += 1
        else:
            out[key] = [cat, msg, 1]
    return tuple(tuple(v) for v in out.values())


def run_chunk(system, plan: ChunkPlan, job: Job, reuse: dict | None = None) -> ChunkOut:
    """Compute one chunk (anywhere: in-process or on a worker) and return, or write, its fields."""
    n = job.hi - job.lo
    x = job.x.rows(job.lo, job.hi) if isinstance(job.x, Grid) else np.asarray(job.x, dtype=float)
    qd, qdd = _rates_rows(job.qd, n), _rates_rows(job.qdd, n)
    caught: list = []
    n_failed, loop = 0, None
    if plan.kind == "tree":
        tree = system if isinstance(system, Model) else system.compile().tree
        q = np.ascontiguousarray(x)
        kin = _tree_kin(tree, plan, q, None if qd is None else np.ascontiguousarray(qd),
                        None if qdd is None else np.ascontiguousarray(qdd), reuse)
        coords = {"q": q, "qd": qd, "qdd": qdd}
    else:
        grid = (job.x, job.lo, job.hi) if is_loop_grid(plan, job.x) else None
        kin, coords, loop, n_failed = _loop_chunk(system, plan, x, qd, qdd, caught, grid)
    fields = extract(system, plan, kin, coords, loop)
    if job.out_dir is not None:
        write_chunk(Path(job.out_dir), plan.fields, job.lo, job.hi, fields)
        fields = None
    return ChunkOut(job.index, job.lo, job.hi, fields, n_failed, _summarise(caught))
