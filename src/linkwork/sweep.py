"""Sweeps: the kinematics of millions of samples, chunk by chunk, in-process or on a Dask cluster.

:func:`sweep` evaluates a tree (a :class:`~linkwork.model.Model`) or a closed-loop
:class:`~linkwork.loops.Mechanism` at many input samples — an array, a mapping of
1-D arrays, or a grid ``{name: (start, stop, steps)}`` that is expanded chunk by
chunk, so that a 10⁷-point grid never exists at once — and returns the chosen
outputs gathered into arrays, or writes them, chunk by chunk, to one ``.npy``
file per field with a ``manifest.json`` (memory bounded by the chunk size).

Where the chunks run:

* ``scheduler=None`` (the default): in this process, one chunk after the other
  (the tree kernel uses every core by itself); Dask is not needed;
* ``scheduler="local"``: a ``dask.distributed.LocalCluster`` of ``n_workers``
  processes, one thread each, started for the call and closed by it;
* an address (``"tcp://host:8786"``), a ``dask.distributed.Client`` or a cluster
  object: that scheduler's workers, which the call uses and leaves running.

The numbers do not depend on where the chunks ran: each chunk is computed by the
same function from the same inputs (workers get an exact copy of the model), so a
distributed result equals the in-process one bit for bit.  Trees do not depend on
the chunk size either; closed loops do, through the warm starts (below).

Per chunk:

* **trees**: :func:`linkwork.fast.fast_kinematics` (the Numba-fused kernel) —
  or :func:`linkwork.kinematics` (NumPy, the same formulas, ~30× slower on big
  batches) when Numba is not installed or the sweep has fewer than
  :data:`FAST_MIN` samples (``engine="auto"``; ``"fast"``/``"numpy"`` choose);
* **closed loops**: :func:`linkwork.solve` for the whole chunk at once from
  ``guess`` (default: the mechanism's home), then — with ``warm_start=True`` —
  every sample that did not assemble is solved again from the solution of the
  nearest assembled sample before it in the input order (after it, if there is
  none before), in up to :data:`RETRIES` rounds; samples that still do not
  assemble have ``converged = False`` and NaN outputs (their actuated inputs are
  kept in ``q``).  Then :func:`linkwork.motion` for the rates (``qd``, ``qdd``);
  samples at a direct singularity keep their positions and get NaN rates.  The
  tree's kinematics of the solved coordinates comes from the tree engine above.

>>> import numpy as np, linkwork as lw
>>> from linkwork.sweep import sweep
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> res = sweep(m, {"theta1": (0.0, np.pi / 2, 3), "theta2": 0.0, "theta3": 0.0}, outputs=["tool.p"],
...             progress=False)
>>> res["tool.p"].round(6) + 0.0
array([[3.     , 0.     , 0.     ],
       [2.12132, 2.12132, 0.     ],
       [0.     , 3.     , 0.     ]])
"""

from __future__ import annotations

import copy
import copyreg
import hashlib
import io
import json
import logging
import math
import os
import pickle
import re
import threading
import time
import types
import uuid
import warnings
from collections import OrderedDict
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .errors import InputError, LinkworkError, SingularityError
from .kinematics import Kinematics, kinematics
from .loops import LoopSolution, Mechanism, classify_singularity, motion, solve
from .model import Model

__all__ = ["sweep", "SweepResult", "load_sweep", "CHUNK_TREE", "CHUNK_LOOP", "FAST_MIN", "RETRIES",
           "MANIFEST", "FORMAT", "FORMAT_VERSION"]

#: default samples per chunk for a tree (≈ 45 MB of results per chunk for a 6-joint arm, every field)
CHUNK_TREE = 32768
#: default samples per chunk for a closed loop (the batched solver's working arrays grow with it)
CHUNK_LOOP = 1024
#: below this many samples ``engine="auto"`` uses NumPy (loading the compiled kernel costs more)
FAST_MIN = 4096
#: rounds of warm-started retries of the samples of a chunk that did not assemble
RETRIES = 3
#: the name of the manifest in an ``out_dir``, and its format tag
MANIFEST = "manifest.json"
FORMAT = "linkwork.sweep"
FORMAT_VERSION = 1

_DIST_HINT = ("linkwork.sweep on a cluster needs Dask's distributed scheduler, which is not installed: "
              "`pip install 'linkwork[dist]'` (or `pip install 'dask[distributed]'`); "
              "without scheduler= the sweep runs in this process and needs no Dask")

# ----------------------------------------------------------------------------- outputs
_KIN_FIELDS = {
    # name: (attribute of Kinematics, per-body shape, unit, needs: 0 pose / 1 qd / 2 qdd, description)
    "R_WB": ("R_WB", (3, 3), "1", 0, "orientation of each body in the ground frame W"),
    "p_WB": ("p_WB", (3,), "m", 0, "position of each body origin in W"),
    "w_WB_B": ("w_WB_B", (3,), "rad/s", 1, "angular velocity, expressed in the body"),
    "v_WB_B": ("v_WB_B", (3,), "m/s", 1, "velocity of the body origin, expressed in the body"),
    "alpha_WB_B": ("alpha_WB_B", (3,), "rad/s^2", 2, "angular acceleration, expressed in the body"),
    "a_WB_B": ("a_WB_B", (3,), "m/s^2", 2, "classical acceleration of the body origin, expressed in the body"),
    "w_WB_W": ("w_WB_B", (3,), "rad/s", 1, "angular velocity, expressed in W"),
    "v_WB_W": ("v_WB_B", (3,), "m/s", 1, "velocity of the body origin, expressed in W"),
    "alpha_WB_W": ("alpha_WB_B", (3,), "rad/s^2", 2, "angular acceleration, expressed in W"),
    "a_WB_W": ("a_WB_B", (3,), "m/s^2", 2, "classical acceleration of the body origin, expressed in W"),
}
# quantities of a named body, point or point frame (all in W): shape, unit, needs, description
_QUANTITIES = {
    "R": ((3, 3), "1", 0, "orientation in W (columns: its axes)"),
    "p": ((3,), "m", 0, "position in W"),
    "w": ((3,), "rad/s", 1, "angular velocity in W"),
    "v": ((3,), "m/s", 1, "velocity in W"),
    "alpha": ((3,), "rad/s^2", 2, "angular acceleration in W"),
    "a": ((3,), "m/s^2", 2, "classical acceleration in W"),
}
_POINT_QUANTITIES = ("p", "v", "a")
_RIGID_QUANTITIES = ("R", "p", "w", "v", "alpha", "a")
_NEEDS_WORD = {1: "qd (rates)", 2: "qdd (accelerations)"}


@dataclass(frozen=True)
class _Field:
    """One output: its name, per-sample shape, dtype, unit, description and how a chunk computes it."""

    name: str
    shape: tuple
    dtype: str
    unit: str
    description: str
    what: tuple             # ("kin", attr, in_W) | ("coord", "q"/"qd"/"qdd") | ("loop", key)
    #                         | ("body", b, qty) | ("point", b, r, qty) | ("pframe", name, qty)
    column_units: tuple | None = None


@dataclass(frozen=True)
class _Plan:
    """Everything a chunk needs besides the system and its own inputs (small, pickled per task)."""

    kind: str                   # "tree" or "loop"
    fields: tuple
    bodies: tuple | None        # body indices along the body axis of the kinematics fields (None: all)
    engine: str                 # "fast", "compiled" or "numpy"
    threads: int | None
    input_names: tuple
    rate_order: int             # 0 none, 1 qd, 2 qd and qdd
    guess: np.ndarray | None = None
    warm_start: bool = True
    tol: float = 1e-12
    max_iter: int = 60


@dataclass(frozen=True)
class _Grid:
    """A lazily expanded grid: every combination of the ranges (the first slowest), others fixed."""

    names: tuple                # the input columns
    axes: tuple                 # (column, start, stop, steps), slowest first
    fixed: tuple                # (column, value)

    @property
    def shape(self) -> tuple:
        return tuple(k for _, _, _, k in self.axes)

    @property
    def n(self) -> int:
        return math.prod(self.shape)

    def rows(self, lo: int, hi: int) -> np.ndarray:
        """Samples lo..hi-1 (hi-lo, columns): the rows of ``np.meshgrid(..., indexing="ij")`` raveled."""
        x = np.empty((hi - lo, len(self.names)))
        idx = np.unravel_index(np.arange(lo, hi, dtype=np.int64), self.shape) if self.axes else ()
        for (col, a, b, k), i in zip(self.axes, idx):
            x[:, col] = _linspace_at(a, b, k, i)
        for col, v in self.fixed:
            x[:, col] = v
        return x


def _linspace_at(start: float, stop: float, num: int, i: np.ndarray) -> np.ndarray:
    """``np.linspace(start, stop, num)[i]`` without making the whole axis (the same arithmetic)."""
    i = np.asarray(i)
    y = i.astype(float)
    div = num - 1
    delta = stop - start
    if div > 0:
        step = delta / div
        y = (y / div) * delta if step == 0 else y * step
    else:
        y = y * delta
    y = y + start
    if num > 1:
        y = np.where(i == num - 1, stop, y)
    return y


@dataclass(frozen=True)
class _Job:
    """One chunk: samples [lo, hi) of the sweep; its inputs (rows, or the grid) and rates."""

    index: int
    lo: int
    hi: int
    x: np.ndarray | _Grid       # (hi-lo, k) rows, or the whole grid (expanded on the worker)
    qd: np.ndarray | None       # (k,) constant or (hi-lo, k)
    qdd: np.ndarray | None
    out_dir: str | None = None  # set when the worker writes its results itself


@dataclass(frozen=True)
class _ChunkOut:
    index: int
    lo: int
    hi: int
    fields: dict | None
    n_failed: int
    warnings: tuple             # (category, message, count)


# ----------------------------------------------------------------------------- the result
@dataclass(frozen=True, eq=False)
class SweepResult:
    """The outputs of a :func:`sweep`, one array (N, …) per field, in the input order.

    ``fields`` maps each output name to an array — gathered in memory, or, when the
    sweep was written to ``out_dir``, a read-only memory map of ``out_dir/<file>.npy``
    (nothing is loaded until indexed).  ``res["p_WB"]`` is ``res.fields["p_WB"]``.
    ``units`` and ``descriptions`` per field; ``input_names`` are the columns of the
    inputs (a tree's coordinates, a mechanism's actuated joints), ``q_names`` the
    columns of ``q``/``qd``/``qdd``, ``bodies`` the bodies along the body axis of the
    kinematics fields (``p_WB`` …).  ``n_failed``: samples that did not assemble (closed
    loops; their outputs are NaN).  ``chunks``: (start, stop) of every chunk.
    ``elapsed``: seconds the sweep took (cluster start-up included for ``"local"``).
    """

    fields: Mapping[str, np.ndarray]
    n: int
    input_names: tuple
    q_names: tuple
    bodies: tuple
    units: Mapping[str, str]
    descriptions: Mapping[str, str]
    chunks: tuple
    n_failed: int = 0
    out_dir: Path | None = None
    manifest: dict = field(default_factory=dict)
    elapsed: float = 0.0

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.fields[name]
        except KeyError:
            raise InputError(f"no output {name!r} in this sweep; it has {list(self.fields)}") from None

    def __contains__(self, name) -> bool:
        return name in self.fields

    def keys(self):
        return self.fields.keys()

    @property
    def throughput(self) -> float:
        """Samples per second (``n / elapsed``)."""
        return self.n / self.elapsed if self.elapsed > 0 else math.inf

    @classmethod
    def load(cls, out_dir) -> "SweepResult":
        """The sweep written to ``out_dir`` (its arrays memory-mapped, read-only)."""
        return load_sweep(out_dir)

    def __repr__(self) -> str:
        where = f", out_dir={str(self.out_dir)!r}" if self.out_dir is not None else ""
        return f"SweepResult(n={self.n}, fields={list(self.fields)}{where})"


def load_sweep(out_dir) -> SweepResult:
    """Read a sweep written with ``out_dir=``: the manifest, and each field's ``.npy`` memory-mapped."""
    d = Path(out_dir)
    try:
        man = json.loads((d / MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{d}: no {MANIFEST} here; not the out_dir of a linkwork sweep") from None
    if man.get("format") != FORMAT:
        raise InputError(f"{d / MANIFEST}: not a {FORMAT} manifest (format {man.get('format')!r})")
    if not man.get("complete", False):
        warnings.warn(f"{d}: the sweep written here did not finish (manifest says complete: false); "
                      "samples of chunks not written are zero", stacklevel=2)
    fields = {k: np.load(d / f["file"], mmap_mode="r") for k, f in man["fields"].items()}
    return SweepResult(fields, man["n"], tuple(man["input_names"]), tuple(man["q_names"]), tuple(man["bodies"]),
                       {k: f["unit"] for k, f in man["fields"].items()},
                       {k: f["description"] for k, f in man["fields"].items()},
                       tuple((c["start"], c["stop"]) for c in man["chunks"]), man.get("n_failed", 0), d, man,
                       man.get("elapsed_s", 0.0))


# ----------------------------------------------------------------------------- shipping the system
def _mappingproxy(d):
    return types.MappingProxyType(d)


def _reduce_mappingproxy(mp):
    return _mappingproxy, (dict(mp),)


def _dumps(obj) -> bytes:
    """Pickle a Model or Mechanism for the workers.  A model's ``frames`` is a read-only mapping
    proxy, which plain pickle refuses: it travels as a dict and is wrapped again when loaded.  A
    mechanism travels without its caches (compiled loop models, solver programs): each worker
    compiles it once, from the same description, to the same numbers."""
    if isinstance(obj, Mechanism):
        obj = copy.copy(obj)
        obj._compiled = {}
    buf = io.BytesIO()
    p = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
    table = copyreg.dispatch_table.copy()
    table[types.MappingProxyType] = _reduce_mappingproxy
    p.dispatch_table = table
    p.dump(obj)
    return buf.getvalue()


_SYSTEMS: "OrderedDict[str, object]" = OrderedDict()
_SYSTEMS_LOCK = threading.Lock()


def _system_from(payload: bytes, token: str):
    """The unpickled system, kept per worker process (its caches — the compiled loop model,
    the kernel's constants — then serve every chunk of the sweep)."""
    with _SYSTEMS_LOCK:
        if token in _SYSTEMS:
            _SYSTEMS.move_to_end(token)
            return _SYSTEMS[token]
        obj = pickle.loads(payload)
        _SYSTEMS[token] = obj
        while len(_SYSTEMS) > 4:
            _SYSTEMS.popitem(last=False)
        return obj


# ----------------------------------------------------------------------------- one chunk
def _tree_kin(tree: Model, plan: _Plan, q, qd, qdd, reuse: dict | None = None) -> Kinematics:
    """The tree's kinematics of a chunk.  ``reuse`` (in-process only, where a chunk's results are
    copied out before the next one runs): the previous chunk's arrays, overwritten (no allocation)."""
    if plan.engine in ("fast", "compiled"):
        key = (tree, q.shape, qd is None, qdd is None)
        out = reuse.get(key) if reuse is not None else None
        if plan.engine == "compiled":                 # generated for this model: compiled once per process
            from .compiled import compile_kinematics

            kin = compile_kinematics(tree)(q, qd, qdd, threads=plan.threads, out=out)
        else:
            from .fast import fast_kinematics

            kin = fast_kinematics(tree, q, qd, qdd, threads=plan.threads, out=out)
        if reuse is not None:
            reuse.clear()
            reuse[key] = kin
        return kin
    return kinematics(tree, q, qd, qdd)


def _in_W(R, x):
    """R x for stacks of 3×3 matrices and 3-vectors (einsum: several times faster than matmul here)."""
    return np.einsum("...ij,...j->...i", R, x)


def _rates_rows(r, n):
    """A job's rates as (n, k) (a constant (k,) broadcast)."""
    if r is None:
        return None
    return np.broadcast_to(r, (n, r.shape[-1])) if r.ndim == 1 else r


def _solve_chunk(mech: Mechanism, plan: _Plan, x: np.ndarray):
    """Solve the loops for the chunk's actuated rows x (n, na): (q (n, nq), converged, residual, iterations)."""
    names = plan.input_names
    n = x.shape[0]
    act = {k: x[:, i] for i, k in enumerate(names)}
    sol = solve(mech, act, plan.guess, tol=plan.tol, max_iter=plan.max_iter, raise_on_failure=False)
    q = np.array(sol.q_tree, dtype=float)
    conv = np.array(sol.converged, dtype=bool)
    res = np.array(sol.residual, dtype=float)
    it = np.array(sol.iterations, dtype=np.int64)
    if plan.warm_start:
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
    return q, conv, res, it


def _loop_rates(mech: Mechanism, plan: _Plan, q, conv, res, it, qd, qdd, caught: list):
    """Tree rates (n, nq) from the actuated ones (NaN where not assembled or not determined)."""
    lm = mech.compile(plan.input_names)
    n, nq = q.shape
    qdt = np.full((n, nq), np.nan)
    qddt = None if qdd is None else np.full((n, nq), np.nan)
    rows = np.flatnonzero(conv)
    if not rows.size:
        return qdt, qddt, rows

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
        rows = rows[~np.asarray(rep.direct, dtype=bool)]
        from .loops import SingularityWarning

        text = (f"{int(np.sum(rep.direct))} sample(s) at a direct singularity: their rates are not determined "
                "(NaN)")
        caught.append(warnings.WarningMessage(SingularityWarning(text), SingularityWarning, __file__, 0))
        if not rows.size:
            return qdt, qddt, rows
        mot = attempt(rows)
    qdt[rows] = mot.qd_tree
    if qddt is not None:
        qddt[rows] = mot.qdd_tree
    return qdt, qddt, rows


def _extract(system, plan: _Plan, kin: Kinematics, coords: dict, loop: dict | None) -> dict:
    """The plan's fields of one chunk."""
    sel = slice(None) if plan.bodies is None else list(plan.bodies)
    out = {}
    pts = {}

    def point(b, r):
        key = (b, tuple(np.asarray(r, float).tolist()))
        if key not in pts:
            from .points import point_kinematics

            pts[key] = point_kinematics(kin, b, np.asarray(r, float))
        return pts[key]

    pfs = {}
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
            _, b, qty = f.what
            if qty == "R":
                out[f.name] = kin.R_WB[:, b]
            elif qty == "p":
                out[f.name] = kin.p_WB[:, b]
            else:
                attr = {"w": "w_WB_B", "v": "v_WB_B", "alpha": "alpha_WB_B", "a": "a_WB_B"}[qty]
                out[f.name] = _in_W(kin.R_WB[:, b], getattr(kin, attr)[:, b])
        elif kind == "point":
            _, b, r, qty = f.what
            out[f.name] = getattr(point(b, r), qty)
        elif kind == "pframe":
            _, name, qty = f.what
            if name not in pfs:
                from .loops import _point_frame_pose

                pfs[name] = _point_frame_pose(_mech_lm(system, plan), kin, name, plan.rate_order)
            pf = pfs[name]
            out[f.name] = {"R": pf.R, "p": pf.p, "v": pf.pd, "a": pf.pdd, "w": pf.w_space,
                           "alpha": pf.alpha_space}[qty]
    return {k: np.ascontiguousarray(v, dtype=_dtype(plan, k)) for k, v in out.items()}


def _mech_lm(system, plan):
    """The compiled loop model of a Mechanism (point frames are defined on it)."""
    return system.compile(plan.input_names if plan.kind == "loop" else None)


def _dtype(plan: _Plan, name: str):
    for f in plan.fields:
        if f.name == name:
            return np.dtype(f.dtype)
    raise KeyError(name)  # pragma: no cover - fields come from the plan


def _run_chunk(system, plan: _Plan, job: _Job, reuse: dict | None = None) -> _ChunkOut:
    """Compute one chunk (anywhere: in-process or on a worker) and return, or write, its fields."""
    n = job.hi - job.lo
    x = job.x.rows(job.lo, job.hi) if isinstance(job.x, _Grid) else np.asarray(job.x, dtype=float)
    qd, qdd = _rates_rows(job.qd, n), _rates_rows(job.qdd, n)
    caught: list = []
    n_failed = 0
    loop = None
    if plan.kind == "tree":
        tree = system if isinstance(system, Model) else system.compile().tree
        q = np.ascontiguousarray(x)
        kin = _tree_kin(tree, plan, q, None if qd is None else np.ascontiguousarray(qd),
                        None if qdd is None else np.ascontiguousarray(qdd), reuse)
        coords = {"q": q, "qd": qd, "qdd": qdd}
    else:
        lm = system.compile(plan.input_names)
        tree = lm.tree
        q, conv, res, it = _solve_chunk(system, plan, x)
        n_failed = int(np.sum(~conv))
        passive = list(lm.passive)
        safe_q = q.copy()
        if n_failed:
            g = plan.guess if plan.guess is not None else lm.guess_vector(None)
            safe_q[~conv] = np.broadcast_to(g, q.shape)[~conv]
            safe_q[np.ix_(~conv, list(lm.actuated))] = x[~conv]
        qdt = qddt = None
        if qd is not None:
            qdt, qddt, _ = _loop_rates(system, plan, q, conv, res, it, qd, qdd, caught)
        bad_rates = None if qdt is None else ~np.isfinite(qdt).all(-1)
        safe = lambda r: None if r is None else np.where(np.isfinite(r), r, 0.0)  # noqa: E731
        kin = _tree_kin(tree, plan, safe_q, safe(qdt), safe(qddt))
        if n_failed:
            q[np.ix_(~conv, passive)] = np.nan
        coords = {"q": q, "qd": qdt, "qdd": qddt}
        loop = {"converged": conv, "residual": res, "iterations": it}
        kin = _masked(kin, ~conv, bad_rates)
    fields = _extract(system, plan, kin, coords, loop)
    summary = _summarise(caught)
    if job.out_dir is not None:
        _write_chunk(Path(job.out_dir), plan, job, fields)
        fields = None
    return _ChunkOut(job.index, job.lo, job.hi, fields, n_failed, summary)


def _masked(kin: Kinematics, failed, bad_rates) -> Kinematics:
    """NaN for every sample that did not assemble, and NaN rates where they are not determined."""
    if not failed.any() and (bad_rates is None or not bad_rates.any()):
        return kin
    vals = {}
    for k in ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"):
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


_WORKER = threading.local()


def _remote_chunk(payload: bytes, token: str, plan: _Plan, job: _Job) -> _ChunkOut:
    """The task a Dask worker runs.  Each worker thread keeps the kernel's result arrays of its last
    chunk and overwrites them in the next (no fresh pages per chunk); what a task returns is copied
    out of them first, since Dask may hold a result until the client fetches it."""
    reuse = getattr(_WORKER, "reuse", None)
    if reuse is None:
        reuse = _WORKER.reuse = {}
    out = _run_chunk(_system_from(payload, token), plan, job, reuse)
    if out.fields is not None:
        bufs = [getattr(kin, k) for kin in reuse.values() for k in
                ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B") if getattr(kin, k) is not None]
        fields = {k: v.copy() if any(np.may_share_memory(v, b) for b in bufs) else v for k, v in out.fields.items()}
        out = _ChunkOut(out.index, out.lo, out.hi, fields, out.n_failed, out.warnings)
    return out


# ----------------------------------------------------------------------------- writing
def _file_names(fields) -> dict:
    names, used = {}, set()
    for f in fields:
        base = re.sub(r"[^A-Za-z0-9_.-]", "_", f.name) or "field"
        name, k = base, 1
        while name.lower() in used:
            k += 1
            name = f"{base}-{k}"
        used.add(name.lower())
        names[f.name] = name + ".npy"
    return names


def _write_chunk(d: Path, plan: _Plan, job: _Job, fields: dict) -> None:
    files = _file_names(plan.fields)
    for k, v in fields.items():
        mm = np.lib.format.open_memmap(d / files[k], mode="r+")
        mm[job.lo:job.hi] = v
        mm.flush()
        del mm


def _manifest(system, plan: _Plan, n: int, chunk: int, chunks, inputs_doc: dict, q_names, bodies,
              complete: bool, n_failed: int, where: str, elapsed: float) -> dict:
    from . import __version__

    files = _file_names(plan.fields)
    return {
        "format": FORMAT, "version": FORMAT_VERSION, "linkwork_version": __version__, "complete": complete,
        "system": {"name": getattr(system, "name", None), "kind": "closed_loop" if plan.kind == "loop"
                   else "tree"},
        "n": n, "chunk": chunk, "input_names": list(plan.input_names), "inputs": inputs_doc,
        "q_names": list(q_names), "bodies": list(bodies),
        "rates": ["none", "qd", "qd, qdd"][plan.rate_order], "engine": plan.engine,
        "fields": {f.name: {"file": files[f.name], "shape": [n, *f.shape], "dtype": f.dtype, "unit": f.unit,
                            "description": f.description,
                            **({"column_units": list(f.column_units)} if f.column_units else {})}
                   for f in plan.fields},
        "chunks": [{"index": i, "start": lo, "stop": hi} for i, (lo, hi) in enumerate(chunks)],
        "n_failed": n_failed, "scheduler": where, "elapsed_s": round(elapsed, 6),
    }


def _manifest_text(doc: dict) -> str:
    """The manifest as JSON: one top-level key per line, one field or chunk per line."""
    lines = []
    for k, v in doc.items():
        if k in ("fields", "chunks") and v:
            items = [f"  {json.dumps(name)}: {json.dumps(x)}" for name, x in v.items()] if k == "fields" \
                else [f"  {json.dumps(x)}" for x in v]
            o, c = ("{", "}") if k == "fields" else ("[", "]")
            lines.append(f" {json.dumps(k)}: {o}\n" + ",\n".join(items) + f"\n {c}")
        else:
            lines.append(f" {json.dumps(k)}: {json.dumps(v)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def _write_json(path: Path, doc: dict) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(_manifest_text(doc), encoding="utf-8")
    os.replace(tmp, path)


# ----------------------------------------------------------------------------- preparing a sweep
def _is_range(v) -> bool:
    return isinstance(v, tuple) and len(v) == 3


def _finite_number(v, what):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise InputError(f"{what} must be a real number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise InputError(f"{what} must be finite, got {v}")
    return v


def _inputs(inputs, names: tuple, what: str = "inputs"):
    """(source: a _Grid or an (N, k) array, N, a description for the manifest)."""
    k = len(names)
    if isinstance(inputs, Mapping):
        unknown = [n for n in inputs if n not in names]
        if unknown:
            raise InputError(f"{what}: unknown name(s) {unknown}; the inputs are {list(names)}")
        missing = [n for n in names if n not in inputs]
        if missing:
            raise InputError(f"{what}: missing value(s) for {missing} (give every one of {list(names)}; "
                             "a scalar holds an input fixed)")
        if any(_is_range(v) for v in inputs.values()):
            axes, fixed, doc = [], [], {"kind": "grid", "grid": [], "fixed": {}}
            for n, v in inputs.items():
                col = names.index(n)
                if _is_range(v):
                    a = _finite_number(v[0], f"{what}: {n} start")
                    b = _finite_number(v[1], f"{what}: {n} stop")
                    s = v[2]
                    if isinstance(s, bool) or not isinstance(s, (int, np.integer)):
                        raise InputError(f"{what}: {n} steps must be a whole number, got {s!r}")
                    if s < 1:
                        raise InputError(f"{what}: {n} steps must be at least 1, got {s}")
                    axes.append((col, a, b, int(s)))
                    doc["grid"].append({"name": n, "start": a, "stop": b, "steps": int(s)})
                elif np.ndim(v) == 0:
                    val = _finite_number(np.asarray(v).item() if isinstance(v, np.ndarray) else v, f"{what}: {n}")
                    fixed.append((col, val))
                    doc["fixed"][n] = val
                else:
                    raise InputError(f"{what}: {n} is an array in a grid spec; a grid takes (start, stop, steps) "
                                     "ranges and scalars (fixed inputs) — or give every input as a 1-D array of "
                                     "samples")
            g = _Grid(names, tuple(axes), tuple(fixed))
            return g, g.n, doc
        cols = []
        for n in names:
            try:
                v = np.asarray(inputs[n], dtype=float)
            except (TypeError, ValueError):
                raise InputError(f"{what}: {n} must be numbers, got {inputs[n]!r}") from None
            if v.ndim > 1:
                raise InputError(f"{what}: {n} must be a 1-D array of samples or a scalar, got shape {v.shape}")
            cols.append(v)
        lengths = sorted({v.shape[0] for v in cols if v.ndim == 1})
        if len(lengths) > 1:
            raise InputError(f"{what}: the 1-D arrays have different lengths {lengths}")
        N = lengths[0] if lengths else 1
        x = np.stack([np.broadcast_to(v, (N,)) for v in cols], -1)
        doc = {"kind": "samples"}
    else:
        try:
            x = np.asarray(inputs, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{what} must be an array (N, {k}), a mapping of names to arrays, or a grid "
                             f"{{name: (start, stop, steps)}}; got {type(inputs).__name__}") from None
        if x.ndim != 2 or x.shape[1] != k:
            raise InputError(f"{what} must have shape (N, {k}) (columns {list(names)}), got shape {x.shape}")
        N = x.shape[0]
        doc = {"kind": "samples"}
    if not np.all(np.isfinite(x)):
        bad = np.argwhere(~np.isfinite(x))[0]
        raise InputError(f"{what}: {names[bad[1]]} contains NaN or infinite values (first at sample {bad[0]})")
    return x, N, doc


def _rates(r, names: tuple, N: int, what: str):
    """Rates as (k,) (the same for every sample) or (N, k); a mapping's unnamed inputs are 0."""
    if r is None:
        return None
    k = len(names)
    if isinstance(r, Mapping):
        unknown = [n for n in r if n not in names]
        if unknown:
            raise InputError(f"{what}: unknown name(s) {unknown}; the inputs are {list(names)}")
        vals = []
        for n in names:
            v = np.asarray(r.get(n, 0.0), dtype=float)
            if v.ndim > 1 or (v.ndim == 1 and v.shape[0] != N):
                raise InputError(f"{what}: {n} must be a scalar or a 1-D array of {N} samples, got shape {v.shape}")
            vals.append(v)
        x = (np.stack([np.broadcast_to(v, (N,)) for v in vals], -1) if any(v.ndim for v in vals)
             else np.array([float(v) for v in vals]))
    else:
        try:
            x = np.asarray(r, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{what} must be numbers, got {type(r).__name__}") from None
        if x.shape not in ((k,), (N, k)):
            raise InputError(f"{what} must have shape ({k},) (one value per input, {list(names)}) or ({N}, {k}), "
                             f"got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError(f"{what} contains NaN or infinite values")
    return x


def _plan_fields(system, tree: Model, kind: str, outputs, bodies, rate_order: int, lm=None):
    """The output fields (and the body indices of the kinematics fields) for ``outputs``."""
    q_units_R = {"R": "rad", "P": "m"}
    kinds = [tree.joint_type[tree.q_index.index(i)] for i in range(tree.nq)]
    if outputs is None:
        outputs = ["q", "R_WB", "p_WB"]
        if rate_order >= 1:
            outputs += ["w_WB_W", "v_WB_W"] + (["qd"] if kind == "loop" else [])
        if rate_order >= 2:
            outputs += ["alpha_WB_W", "a_WB_W"] + (["qdd"] if kind == "loop" else [])
        if kind == "loop":
            outputs += ["residual"]
    elif isinstance(outputs, str):
        outputs = [outputs]
    outputs = list(outputs)
    if kind == "loop" and "converged" not in outputs:
        outputs.append("converged")
    if bodies is None:
        sel = None
        body_names = tuple(tree.names)
    else:
        if isinstance(bodies, (str, int, np.integer)):
            bodies = [bodies]
        try:
            sel = tuple(tree.body_index(b) for b in bodies)
        except LinkworkError as e:
            raise InputError(f"bodies: {e}") from None
        body_names = tuple(tree.names[i] for i in sel)
    nsel = len(body_names)
    points = {} if not isinstance(system, Mechanism) else dict(system.points)
    frames = dict(tree.frames)
    pframes = {} if not isinstance(system, Mechanism) else dict(system.point_frames)
    fields = []

    def need(level, name):
        if level > rate_order:
            raise InputError(f"output {name!r} needs {_NEEDS_WORD[level]}, which this sweep was not given")

    def add(f):
        if any(g.name == f.name for g in fields):
            raise InputError(f"output {f.name!r} asked for twice")
        fields.append(f)

    coord_units = {"q": ("", ""), "qd": ("/s", " rate"), "qdd": ("/s^2", " acceleration")}
    for o in outputs:
        if not isinstance(o, str):
            raise InputError(f"outputs must be names (strings), got {o!r}")
        if o in _KIN_FIELDS:
            attr, shape, unit, lvl, desc = _KIN_FIELDS[o]
            need(lvl, o)
            add(_Field(o, (nsel, *shape), "float64", unit, desc + " (body axis: the manifest's bodies)",
                       ("kin", attr, o.endswith("_W"))))
        elif o in ("q", "qd", "qdd"):
            lvl = {"q": 0, "qd": 1, "qdd": 2}[o]
            need(lvl, o)
            suffix, word = coord_units[o]
            cu = tuple(q_units_R[k] + suffix for k in kinds)
            unit = cu[0] if len(set(cu)) == 1 else "mixed (column_units)"
            desc = ("joint coordinates" if o == "q" else f"joint coordinate{word}s") + " (columns: q_names)"
            if kind == "loop":
                desc += "; NaN where the loops did not close" if o == "q" else "; NaN where not determined"
            add(_Field(o, (tree.nq,), "float64", unit, desc, ("coord", o), cu))
        elif o in ("converged", "residual", "iterations"):
            if kind != "loop":
                raise InputError(f"output {o!r} is for closed loops; this is a tree")
            spec = {"converged": ("bool", "1", "whether the loop-closure solve converged"),
                    "residual": ("float64", "mixed (m, 1, m^2)", "|Φ|∞ reached by the loop-closure solve"),
                    "iterations": ("int64", "1", "solver iterations (all rounds)")}[o]
            add(_Field(o, (), spec[0], spec[1], spec[2], ("loop", o)))
        else:
            name, dot, qty = o.rpartition(".")
            if not dot or qty not in _QUANTITIES:
                name, qty = o, None
            if name in tree.names:
                what, qtys = ("body", tree.names.index(name)), _RIGID_QUANTITIES
            elif name in pframes:
                what, qtys = ("pframe", name), _RIGID_QUANTITIES
            elif name in points or name in frames:
                f = tree.frame(name)
                what, qtys = ("point", f.body, tuple(np.asarray(f.p_BF, float).tolist())), _POINT_QUANTITIES
            else:
                valid = list(_KIN_FIELDS) + ["q"] + (["qd", "qdd", "converged", "residual", "iterations"]
                                                      if kind == "loop" else ["qd", "qdd"])
                raise InputError(f"unknown output {o!r}: give a field ({', '.join(valid)}) or a body, point or "
                                 f"point frame name, optionally with .R/.p/.w/.v/.alpha/.a (bodies: "
                                 f"{', '.join(tree.names[1:])}"
                                 + (f"; points: {', '.join(list(points) or list(frames))}" if points or frames else "")
                                 + (f"; point frames: {', '.join(pframes)}" if pframes else "") + ")")
            if qty is None:
                chosen = [k for k in qtys if _QUANTITIES[k][2] <= rate_order]
            else:
                if qty not in qtys:
                    raise InputError(f"output {o!r}: a point has {', '.join('.' + k for k in qtys)} "
                                     "(no orientation or angular rates)")
                chosen = [qty]
            for k in chosen:
                shape, unit, lvl, desc = _QUANTITIES[k]
                need(lvl, f"{name}.{k}")
                add(_Field(f"{name}.{k}", shape, "float64", unit, f"{name}: {desc}", what + (k,)))
    return tuple(fields), sel, body_names


def _system(system):
    """(kind, tree Model, Mechanism or None, compiled loop model or None, input names)."""
    if isinstance(system, Model):
        if system.is_symbolic:
            raise InputError("sweep is numeric; this model has SymPy constants (use lw.kinematics)")
        return "tree", system, None, None
    if isinstance(system, Mechanism):
        lm = system.compile()
        if lm.n_constraints == 0:
            return "tree", lm.tree, system, lm
        return "loop", lm.tree, system, lm
    raise InputError(f"sweep takes a linkwork Model (a tree) or a Mechanism, got {type(system).__name__}")


def _progress(progress, N):
    """An object with update(n)/close() from progress=True/False/a callable/a Progress-like object."""
    from . import report

    if progress is True:
        return report.Progress(N, label="linkwork.sweep ")
    if progress is False or progress is None:
        return report.Progress(N, enabled=False)
    if hasattr(progress, "update") and hasattr(progress, "close"):
        return progress
    if callable(progress):
        class _Callback:
            done = 0

            def update(self, n):
                self.done += n
                progress(self.done, N)

            def close(self):
                pass

        return _Callback()
    raise InputError(f"progress must be True, False, a callable (done, total) or a progress bar, got {progress!r}")


def _positive_int(x, what, allow_none=False):
    if x is None and allow_none:
        return None
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 1:
        raise InputError(f"{what} must be a positive integer{' or None' if allow_none else ''}, got {x!r}")
    return int(x)


# ----------------------------------------------------------------------------- Dask
def _distributed():
    try:
        import distributed
    except ImportError as e:
        raise ImportError(_DIST_HINT) from e
    return distributed


@contextmanager
def _client(scheduler, n_workers: int):
    """(client or None, a description): in-process, a local cluster (closed after), or the caller's scheduler."""
    if scheduler is None:
        yield None, "in-process"
        return
    dist = _distributed()
    if isinstance(scheduler, dist.Client):
        yield scheduler, f"the Dask scheduler at {getattr(scheduler.scheduler, 'address', '?')}"
        return
    if isinstance(scheduler, str) and scheduler == "local":
        # its logs are silenced (a task's error reaches the caller as the exception; the shutdown
        # can log a harmless heartbeat race)
        with dist.LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.CRITICAL) as cluster, \
                dist.Client(cluster, set_as_default=False) as client:
            yield client, f"a local Dask cluster of {n_workers} worker process{'es' if n_workers > 1 else ''}"
        return
    if isinstance(scheduler, str):
        with dist.Client(scheduler, set_as_default=False) as client:     # our connection only: the cluster stays
            yield client, f"the Dask scheduler at {scheduler}"
        return
    if hasattr(scheduler, "scheduler_address"):
        with dist.Client(scheduler, set_as_default=False) as client:
            yield client, f"the Dask scheduler at {scheduler.scheduler_address}"
        return
    raise InputError("scheduler must be None (in-process), 'local', a scheduler address, a "
                     f"dask.distributed.Client or a cluster, got {type(scheduler).__name__}")


def _run_dask(client, system, plan: _Plan, jobs, consume) -> None:
    """Run the jobs on the client's workers, at most 2 per worker thread in flight (memory stays bounded)."""
    dist = _distributed()
    payload = _dumps(system)
    token = hashlib.sha1(payload).hexdigest()
    [sys_future] = client.scatter([payload], broadcast=True, hash=False)
    nthreads = sum(client.nthreads().values()) or 1
    window = max(2, 2 * nthreads)
    tag = uuid.uuid4().hex[:8]
    it = iter(jobs)
    live = set()

    def submit():
        job = next(it, None)
        if job is None:
            return None
        f = client.submit(_remote_chunk, sys_future, token, plan, job, pure=False,
                          key=f"linkwork-sweep-{tag}-{job.index}", retries=0)
        live.add(f)
        return f

    try:
        first = [f for f in (submit() for _ in range(window)) if f is not None]
        ac = dist.as_completed(first, loop=client.loop)

        def submit_more():
            f = submit()
            if f is not None:
                ac.add(f)

        for f in ac:
            out = f.result()
            live.discard(f)
            f.release()
            consume(out)
            submit_more()
    finally:
        if live:
            client.cancel(list(live))
        sys_future.release()


# ----------------------------------------------------------------------------- the sweep
def sweep(system, inputs, *, qd=None, qdd=None, outputs: Sequence[str] | None = None, bodies=None,
          chunk: int | None = None, scheduler=None, n_workers: int = 2, out_dir=None, progress=True,
          guess=None, warm_start: bool = True, tol: float = 1e-12, max_iter: int = 60, engine: str = "auto",
          threads: int | None = None, write: str = "client", overwrite: bool = False) -> SweepResult:
    """Kinematics of a tree, or solved closed loops, at N samples, chunk by chunk, in-process or on Dask.

    ``system``: a :class:`~linkwork.model.Model` (a tree) or a
    :class:`~linkwork.loops.Mechanism` (a tree if it has no loops).  The inputs
    are a tree's joint coordinates (``model.q_names``) or a mechanism's actuated
    joints (``mechanism.actuated``), given as

    * an array (N, k), columns in that order;
    * a mapping of every input name to a 1-D array of N samples or a scalar (held);
    * a grid ``{name: (start, stop, steps), other: value, …}``: every combination of
      the ranges (``np.linspace(start, stop, steps)`` each; the first range varies
      slowest — ``np.meshgrid(..., indexing="ij")`` raveled), scalars held fixed;
      expanded chunk by chunk (on the worker), never as a whole.

    ``qd``/``qdd``: rates and accelerations of the same inputs — one value per input
    (a sequence, or a mapping where unnamed inputs are 0) for every sample, or
    (N, k) / mappings of N-arrays per sample.  ``qdd`` needs ``qd``.

    ``outputs``: names of fields, each an array (N, …) in the result —

    * ``"R_WB"``, ``"p_WB"``, ``"w_WB_B"``, ``"v_WB_B"``, ``"alpha_WB_B"``, ``"a_WB_B"``
      (:class:`~linkwork.kinematics.Kinematics`' fields) and ``"w_WB_W"``,
      ``"v_WB_W"``, ``"alpha_WB_W"``, ``"a_WB_W"`` (in the ground frame):
      (N, n_bodies, 3[, 3]), over the bodies chosen by ``bodies`` (names or
      indices; default every body, ground included);
    * ``"q"``, ``"qd"``, ``"qdd"``: (N, nq) joint coordinates (for loops: solved);
    * ``"NAME"`` or ``"NAME.QTY"`` for a body, a named point or a point frame: QTY
      ``R`` (N, 3, 3), ``p``, ``w``, ``v``, ``alpha``, ``a`` (N, 3) in the ground
      frame (points: ``p``, ``v``, ``a``); a bare name gives every quantity the
      rates allow;
    * loops: ``"converged"`` (always included), ``"residual"``, ``"iterations"``.

    Default: ``q``, ``R_WB``, ``p_WB``, and the W-frame rates the inputs allow (loops:
    also ``qd``/``qdd`` and ``residual``).

    ``chunk``: samples per chunk (default :data:`CHUNK_TREE` for trees,
    :data:`CHUNK_LOOP` for loops) — the unit of work, of memory (a chunk's inputs
    and results) and of progress.  ``scheduler``: None (in-process), ``"local"``
    (a LocalCluster of ``n_workers`` processes × 1 thread, closed before the call
    returns), a scheduler address, a ``dask.distributed.Client`` or a cluster (used,
    not closed; at most two chunks per worker thread are in flight).
    ``out_dir``: write each field to ``out_dir/<field>.npy`` (preallocated, filled
    chunk by chunk) and ``out_dir/manifest.json`` (fields, shapes, dtypes, units,
    chunk ranges, inputs); the full result is never in memory and the returned
    fields are read-only memory maps.  ``write="workers"`` lets the workers write
    their chunks themselves (``out_dir`` must then be a directory they see — always
    true for ``"local"``); by default the calling process writes.  An ``out_dir``
    holding a sweep is refused unless ``overwrite=True``.

    ``progress``: True (a bar on stderr when it is a terminal), False, a callable
    ``f(done, total)``, or an object with ``update(n)``/``close()``.  Closed loops:
    ``guess`` (the start, selecting the assembly mode; default the home),
    ``warm_start`` (retry failed samples from their assembled neighbours, see the
    module doc), ``tol``, ``max_iter`` as for :func:`linkwork.solve`.  ``engine``:
    ``"auto"``, ``"fast"`` (Numba; ImportError without it), ``"compiled"`` (a kernel generated for the
    model by :func:`linkwork.compile_kinematics`: seconds to compile once per process, then ~2× faster
    on large sweeps) or ``"numpy"``;
    ``threads``: the kernel's threads (default: every core in-process, 1 per task
    on a cluster).

    Warnings of the chunks (singularities) are repeated here once per kind, with
    their counts; samples that did not assemble give one warning.
    """
    t0 = time.perf_counter()
    kind, tree, mech, lm = _system(system)
    if kind == "tree":
        names = tuple(tree.q_names)
    else:
        names = tuple(mech.actuated) or (tuple(inputs) if isinstance(inputs, Mapping) else ())
        if not names:
            raise InputError("this mechanism declares no actuated joints (Mechanism.actuated); "
                             "give the inputs as a mapping of actuated joint names")
        from .loops import _resolve

        lm = _resolve(mech, dict.fromkeys(names, 0.0))
        names = tuple(lm.actuated_names)
    src, N, inputs_doc = _inputs(inputs, names)
    if N < 1:
        raise InputError("inputs: no samples (N = 0)")
    rd = _rates(qd, names, N, "qd")
    rdd = _rates(qdd, names, N, "qdd")
    if rdd is not None and rd is None:
        raise InputError("qdd was given without qd; accelerations need the rates too")
    rate_order = 0 if rd is None else (1 if rdd is None else 2)
    if kind == "tree" and guess is not None:
        raise InputError("guess is for closed loops; a tree needs none")
    chunk = _positive_int(CHUNK_TREE if (chunk is None and kind == "tree") else
                          CHUNK_LOOP if chunk is None else chunk, "chunk")
    n_workers = _positive_int(n_workers, "n_workers")
    threads = _positive_int(threads, "threads", allow_none=True)
    if engine not in ("auto", "fast", "compiled", "numpy"):
        raise InputError(f"engine must be 'auto', 'fast', 'compiled' or 'numpy', got {engine!r}")
    if engine == "auto":
        import importlib.util

        engine = "fast" if N >= FAST_MIN and importlib.util.find_spec("numba") is not None else "numpy"
    if write not in ("client", "workers"):
        raise InputError(f"write must be 'client' or 'workers', got {write!r}")
    fields, sel, body_names = _plan_fields(system, tree, kind, outputs, bodies, rate_order, lm)
    g = None
    if kind == "loop":
        g = np.asarray(lm.guess_vector(guess), dtype=float)
        if g.shape != (tree.nq,):
            raise InputError(f"guess must be one start (a mapping of joint names, or {tree.nq} coordinates), "
                             f"got shape {g.shape}")
    plan = _Plan(kind, fields, sel, engine, threads, names, rate_order, g, bool(warm_start), float(tol),
                 int(max_iter))
    chunks = tuple((lo, min(N, lo + chunk)) for lo in range(0, N, chunk))

    d = None
    if out_dir is not None:
        d = Path(out_dir)
        if (d / MANIFEST).exists() and not overwrite:
            raise InputError(f"{d} already holds a sweep ({MANIFEST}); pass overwrite=True to replace it")
        d.mkdir(parents=True, exist_ok=True)
        files = _file_names(fields)
        for f in fields:
            np.lib.format.open_memmap(d / files[f.name], mode="w+", dtype=np.dtype(f.dtype),
                                      shape=(N, *f.shape)).flush()
    gathered = None if d is not None else {f.name: np.empty((N, *f.shape), np.dtype(f.dtype)) for f in fields}

    def jobs(remote: bool):
        for i, (lo, hi) in enumerate(chunks):
            x = src if isinstance(src, _Grid) else src[lo:hi]
            r1 = None if rd is None else (rd if rd.ndim == 1 else rd[lo:hi])
            r2 = None if rdd is None else (rdd if rdd.ndim == 1 else rdd[lo:hi])
            to = str(d.resolve()) if (d is not None and (not remote or write == "workers")) else None
            yield _Job(i, lo, hi, x, r1, r2, to)

    bar = _progress(progress, N)
    state = {"failed": 0, "warnings": {}}

    def consume(out: _ChunkOut):
        if out.fields is not None:
            if gathered is not None:
                for k, v in out.fields.items():
                    gathered[k][out.lo:out.hi] = v
            else:
                _write_chunk(d, plan, _Job(out.index, out.lo, out.hi, None, None, None), out.fields)
        state["failed"] += out.n_failed
        for cat, msg, count in out.warnings:
            key = (cat, re.sub(r"\d+", "#", msg)[:80])
            w = state["warnings"].setdefault(key, [cat, msg, 0, out.lo, 0])
            if out.lo < w[3]:
                w[1], w[3] = msg, out.lo
            w[2] += count
            w[4] += 1
        bar.update(out.hi - out.lo)

    where = "in-process"
    try:
        with _client(scheduler, n_workers) as (client, where):
            if d is not None:
                _write_json(d / MANIFEST, _manifest(system, plan, N, chunk, chunks, inputs_doc, tree.q_names,
                                                    body_names, False, 0, where, 0.0))
            if client is None:
                reuse: dict = {}
                for job in jobs(False):
                    consume(_run_chunk(system, plan, job, reuse))
            else:
                if plan.threads is None:
                    plan = _Plan(**{**plan.__dict__, "threads": 1})
                _run_dask(client, system, plan, jobs(True), consume)
    finally:
        bar.close()
    elapsed = time.perf_counter() - t0
    _rewarn(state["warnings"])
    if state["failed"]:
        warnings.warn(f"{state['failed']} of {N} samples did not assemble (their outputs are nan)",
                      _loop_warning(), stacklevel=2)
    man = _manifest(system, plan, N, chunk, chunks, inputs_doc, tree.q_names, body_names, True, state["failed"],
                    where, elapsed)
    units = {f.name: f.unit for f in fields}
    desc = {f.name: f.description for f in fields}
    if d is not None:
        _write_json(d / MANIFEST, man)
        res = load_sweep(d)
        return SweepResult(res.fields, N, names, tuple(tree.q_names), body_names, units, desc, chunks,
                           state["failed"], d, man, elapsed)
    return SweepResult(gathered, N, names, tuple(tree.q_names), body_names, units, desc, chunks, state["failed"],
                       None, man, elapsed)


def _loop_warning():
    from .loops import LoopWarning

    return LoopWarning


def _rewarn(collected: dict) -> None:
    """One warning per kind of chunk warning: its first message, and how many samples/chunks had it."""
    from . import loops

    for cat, msg, count, lo, nchunks in sorted(collected.values(), key=lambda w: w[3]):
        category = getattr(loops, cat, None)
        if not (isinstance(category, type) and issubclass(category, Warning)):
            category = UserWarning
        more = f" ({count} times in {nchunks} chunk(s); the first in the chunk from sample {lo})" \
            if count > 1 or nchunks > 1 else f" (in the chunk from sample {lo})"
        warnings.warn(msg + more, category, stacklevel=3)
