"""Running a planned sweep: its chunks in this process or on a Dask cluster, gathered or written.

:func:`execute` takes a :class:`~linkwork.sweep.plan.Plan` and runs its jobs — one
after the other in-process (the tree kernel uses every core by itself), or on the
workers of a Dask scheduler (``"local"``: a LocalCluster started and closed here;
an address, a Client or a cluster: used and left running), at most two chunks per
worker thread in flight.  Each chunk is :func:`linkwork.sweep.chunk.run_chunk` from
the same inputs (the workers get an exact copy of the system, :func:`dumps`), so a
distributed result equals the in-process one bit for bit.  :func:`sweep` is
:func:`~linkwork.sweep.plan.make_plan` followed by :func:`execute`.

>>> import numpy as np, linkwork as lw
>>> res = sweep(lw.mechanisms.planar_3r(1, 1, 1), np.zeros((3, 3)), outputs=["tool.p"], progress=False)
>>> res["tool.p"][:, 0].tolist()
[3.0, 3.0, 3.0]
"""

from __future__ import annotations

import contextlib
import copyreg
import hashlib
import io
import json
import logging
import pickle
import re
import signal
import threading
import time
import types
import uuid
import warnings
from collections import OrderedDict
from contextlib import contextmanager
from typing import Sequence

import numpy as np

from .. import loops
from ..errors import InputError, WorkerLostError
from ..loops import LoopWarning
from ..progress import bar as progress_bar
from .chunk import KIN_ARRAYS, ChunkOut, run_chunk
from .plan import Job, Plan, make_plan
from .fields import file_names
from .inputs import Grid
from .store import (JOURNAL, MANIFEST, SweepResult, load_sweep, manifest, preallocate, record_chunk, remove_sweep,
                    write_chunk, write_json, written_chunks)

__all__ = ["sweep", "execute", "dumps", "remote_chunk", "sigint_held", "DIST_HINT"]

DIST_HINT = ("linkwork.sweep on a cluster needs Dask's distributed scheduler, which is not installed: "
             "`pip install 'linkwork[dist]'` (or `pip install 'dask[distributed]'`); "
             "without scheduler= the sweep runs in this process and needs no Dask")


# ----------------------------------------------------------------------------- shipping the system
def _mappingproxy(d):
    return types.MappingProxyType(d)


def _reduce_mappingproxy(mp):
    return _mappingproxy, (dict(mp),)


def dumps(obj) -> bytes:
    """Pickle a Model or Mechanism for the workers.  A model's ``frames`` is a read-only mapping
    proxy, which plain pickle refuses: it travels as a dict and is wrapped again when loaded.  A
    mechanism travels without its caches (``Mechanism.__getstate__``): each worker compiles it
    once, from the same description, to the same numbers."""
    buf = io.BytesIO()
    p = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
    table = copyreg.dispatch_table.copy()
    table[types.MappingProxyType] = _reduce_mappingproxy
    p.dispatch_table = table
    p.dump(obj)
    return buf.getvalue()


_SYSTEMS: "OrderedDict[str, object]" = OrderedDict()
_SYSTEMS_LOCK = threading.Lock()
_WORKER = threading.local()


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


def remote_chunk(payload: bytes, token: str, plan, job: Job) -> ChunkOut:
    """The task a Dask worker runs.  Each worker thread keeps the kernel's result arrays of its last
    chunk and overwrites them in the next (no fresh pages per chunk); what a task returns is copied
    out of them first, since Dask may hold a result until the client fetches it."""
    reuse = getattr(_WORKER, "reuse", None)
    if reuse is None:
        reuse = _WORKER.reuse = {}
    out = run_chunk(_system_from(payload, token), plan, job, reuse)
    if out.fields is not None:
        bufs = [getattr(kin, k) for kin in reuse.values() for k in KIN_ARRAYS if getattr(kin, k) is not None]
        fields = {k: v.copy() if any(np.may_share_memory(v, b) for b in bufs) else v for k, v in out.fields.items()}
        out = ChunkOut(out.index, out.lo, out.hi, fields, out.n_failed, out.warnings)
    return out


# ----------------------------------------------------------------------------- Dask
def _distributed():
    try:
        import distributed
    except ImportError as e:
        raise ImportError(DIST_HINT) from e
    return distributed


#: seconds to wait for a scheduler address to answer
CONNECT_TIMEOUT_S = 10


@contextmanager
def sigint_held():
    """Hold Ctrl-C back for the block: the SIGINTs that arrive in it are delivered, once, to the handler that was
    there (KeyboardInterrupt by default) when the block ends.  Dask's start-up and shutdown of a local cluster are
    not interruptible — a KeyboardInterrupt inside them leaves a half-made cluster that Python's exit then fails
    to close, with a traceback — and take seconds at most (Dask's own time-outs).  Outside the main thread
    (where Python runs no signal handlers) nothing is held.

    >>> with sigint_held():
    ...     pass
    """
    old = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or old is None:
        yield
        return
    got: list = []

    def held(signum, frame):
        got.append(signum)

    signal.signal(signal.SIGINT, held)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
    if got:
        if old is signal.default_int_handler or old == signal.SIG_DFL:
            raise KeyboardInterrupt
        if callable(old):
            old(signal.SIGINT, None)


@contextmanager
def _local_cluster(dist, n_workers: int):
    """A client of a LocalCluster started here and closed after, with Ctrl-C held while it starts and stops
    (:func:`sigint_held`; one pressed during the start-up interrupts as soon as the cluster is up, and it is
    closed cleanly on the way out)."""
    # its logs are silenced (a task's error reaches the caller as the exception; the shutdown can log a
    # harmless heartbeat race); no dashboard, and the scheduler's HTTP server on a free port (not Dask's
    # 8787, which the user's own cluster may hold: Dask would warn, and leave a socket unclosed)
    cluster = client = None
    try:
        with sigint_held():      # a Ctrl-C held here is raised at the end of the block, inside the try
            cluster = dist.LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None, silence_logs=logging.CRITICAL,
                                        scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"})
            client = dist.Client(cluster, set_as_default=False)
        yield client
    finally:
        with sigint_held():
            try:
                if client is not None:
                    client.close()
            finally:
                if cluster is not None:
                    cluster.close()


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
        with _local_cluster(dist, n_workers) as client:
            yield client, f"a local Dask cluster of {n_workers} worker process{'es' if n_workers > 1 else ''}"
        return
    if isinstance(scheduler, str):
        try:
            client = dist.Client(scheduler, set_as_default=False, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as e:
            raise InputError(f"no Dask scheduler answered at {scheduler} within {CONNECT_TIMEOUT_S} s "
                             f"({type(e).__name__})") from None
        with client:                                                     # our connection only: the cluster stays
            yield client, f"the Dask scheduler at {scheduler}"
        return
    if hasattr(scheduler, "scheduler_address"):
        with dist.Client(scheduler, set_as_default=False) as client:
            yield client, f"the Dask scheduler at {scheduler.scheduler_address}"
        return
    raise InputError("scheduler must be None (in-process), 'local', a scheduler address, a "
                     f"dask.distributed.Client or a cluster, got {type(scheduler).__name__}")


def _run_dask(client, plan: Plan, consume, skip=()) -> None:
    """Run the plan's jobs on the client's workers, at most 2 per worker thread in flight (memory stays bounded)."""
    dist = _distributed()
    payload = dumps(plan.system)
    token = hashlib.sha1(payload).hexdigest()
    [sys_future] = client.scatter([payload], broadcast=True, hash=False)
    window = max(2, 2 * (sum(client.nthreads().values()) or 1))
    tag = uuid.uuid4().hex[:8]
    it = plan.jobs(True, skip)
    live = set()

    def submit():
        job = next(it, None)
        if job is None:
            return None
        f = client.submit(remote_chunk, sys_future, token, plan.task, job, pure=False,
                          key=f"linkwork-sweep-{tag}-{job.index}", retries=0)
        live.add(f)
        return f

    lost = _lost_types(dist)
    try:
        ac = dist.as_completed([f for f in (submit() for _ in range(window)) if f is not None], loop=client.loop)
        for f in ac:
            try:
                out = f.result()
            except lost as e:
                raise WorkerLostError(_lost(plan, f.key, e)) from e
            except OSError as e:                             # raised on the worker
                if plan.write != "workers":
                    raise
                raise _worker_io(plan, f.key, e) from e
            live.discard(f)
            f.release()
            consume(out)
            more = submit()
            if more is not None:
                ac.add(more)
    finally:
        with contextlib.suppress(*lost):                     # (a client whose scheduler is gone cannot cancel)
            if live:
                client.cancel(list(live))
            sys_future.release()


def _lost_types(dist) -> tuple:
    """The exceptions of a task whose worker was lost, with the inputs only it held: cancelled ("already
    forgotten": the scattered system died with every worker that had it), KilledWorker (the task's workers
    died, e.g. out of memory), a closed connection to the scheduler."""
    from concurrent.futures import CancelledError

    from distributed.comm.core import CommClosedError
    return (CancelledError, dist.KilledWorker, CommClosedError, dist.client.ClosedClientError)


def _kept(plan: Plan) -> str:
    """What an interrupted Dask sweep keeps, and how to finish it."""
    if plan.out_dir is None:
        return "nothing was kept (no out_dir); run the sweep again"
    k = len(written_chunks(plan.out_dir, plan.chunks))
    return (f"the sweep's journal keeps the {k} of {len(plan.chunks)} chunks written in {str(plan.out_dir)!r}: "
            "finish it with sweep(..., out_dir=, resume=True) (linkwork sweep … --resume)")


def _chunk_of(key) -> str:
    return str(key).rsplit("-", 1)[-1]


def _lost(plan: Plan, key, e: BaseException) -> str:
    """The one line of a sweep whose Dask workers were lost."""
    why = " ".join(str(e).split())[:200] or "no message"
    return f"the Dask workers were lost ({type(e).__name__} on chunk {_chunk_of(key)}: {why}); {_kept(plan)}"


def _worker_io(plan: Plan, key, e: OSError) -> InputError:
    """The one error of a worker that could not write its chunk into the out_dir (write="workers")."""
    why = " ".join(f"{type(e).__name__}: {e}".split())[:300]
    return InputError(f"a Dask worker could not write chunk {_chunk_of(key)} into out_dir {str(plan.out_dir)!r} "
                      f"({why}); {_kept(plan)}")


# ----------------------------------------------------------------------------- progress, gathering, warnings
class _Callback:
    """A progress object calling ``f(done, total)``."""

    def __init__(self, f, total: int):
        self.f, self.total, self.done = f, total, 0

    def update(self, n):
        self.done += n
        self.f(self.done, self.total)

    def close(self):
        pass


def _progress(progress, N):
    """An object with update(n)/close() from progress=True/False/a callable (done, total)/a bar (update, close)."""
    if progress is True:
        return progress_bar(N, "linkwork.sweep", unit="sample")
    if progress is False or progress is None:
        return progress_bar(N, enabled=False)
    if hasattr(progress, "update") and hasattr(progress, "close"):
        return progress
    if callable(progress):
        return _Callback(progress, N)
    raise InputError(f"progress must be True, False, a callable (done, total) or a progress bar, got {progress!r}")


class _Gather:
    """Takes each chunk's output: into the gathered arrays or the out_dir, counting failures and warnings."""

    def __init__(self, plan: Plan, bar, failed: int = 0):
        self.plan, self.bar = plan, bar
        self.failed = failed
        self.warnings: dict = {}
        self.arrays = None if plan.out_dir is not None else {
            f.name: np.empty((plan.n, *f.shape), np.dtype(f.dtype)) for f in plan.task.fields}

    def __call__(self, out: ChunkOut) -> None:
        if out.fields is not None:
            if self.arrays is not None:
                for k, v in out.fields.items():
                    self.arrays[k][out.lo:out.hi] = v
            else:
                write_chunk(self.plan.out_dir, self.plan.task.fields, out.lo, out.hi, out.fields)
        if self.plan.out_dir is not None:                  # written (here, or by the worker): journal it
            record_chunk(self.plan.out_dir, out.index, out.lo, out.hi, out.n_failed)
        self.failed += out.n_failed
        for cat, msg, count in out.warnings:
            key = (cat, re.sub(r"\d+", "#", msg)[:80])
            w = self.warnings.setdefault(key, [cat, msg, 0, out.lo, 0])
            if out.lo < w[3]:
                w[1], w[3] = msg, out.lo
            w[2] += count
            w[4] += 1
        self.bar.update(out.hi - out.lo)


def _rewarn(collected: dict) -> None:
    """One warning per kind of chunk warning: its first message, and how many samples/chunks had it."""
    for cat, msg, count, lo, nchunks in sorted(collected.values(), key=lambda w: w[3]):
        category = getattr(loops, cat, None)
        if not (isinstance(category, type) and issubclass(category, Warning)):
            category = UserWarning
        more = f" ({count} times in {nchunks} chunk(s); the first in the chunk from sample {lo})" \
            if count > 1 or nchunks > 1 else f" (in the chunk from sample {lo})"
        warnings.warn(msg + more, category, stacklevel=4)


# ----------------------------------------------------------------------------- out_dir: start or resume
def fingerprint(plan: Plan) -> str:
    """SHA-256 of what a sweep's numbers depend on: the system (:func:`dumps`), the input, rate and guess
    arrays, the manifest's description of inputs, fields, chunks and engine, and the solver options — a
    resumed sweep must match it."""
    h = hashlib.sha256(dumps(plan.system))
    src = None if isinstance(plan.source, Grid) else plan.source
    for a in (src, plan.qd, plan.qdd, plan.task.guess):
        a = None if a is None else np.ascontiguousarray(a)
        h.update(b"-" if a is None else f"{a.dtype}{a.shape}".encode() + a.tobytes())
    doc = manifest(plan, False, 0, "", 0.0)
    keys = ("n", "chunk", "input_names", "inputs", "q_names", "bodies", "rates", "engine", "fields", "chunks")
    h.update(json.dumps([{k: doc[k] for k in keys}, plan.task.warm_start, plan.task.tol, plan.task.max_iter],
                        sort_keys=True).encode())
    return h.hexdigest()


def _start(plan: Plan, fp: str) -> None:
    """A fresh out_dir: the manifest first (``complete: false``), then the allocated files; a full disk
    leaves nothing behind."""
    d = plan.out_dir
    d.mkdir(parents=True, exist_ok=True)
    write_json(d / MANIFEST, manifest(plan, False, 0, None, 0.0, fp))
    try:
        preallocate(d, plan.task.fields, plan.n)
    except BaseException:
        remove_sweep(d)
        raise


def _resume(plan: Plan, fp: str) -> dict:
    """{index: n_failed} of the chunks already written in the plan's out_dir, after checking that the sweep
    there is this one (the fingerprint) and that its files are all there, of the right shape."""
    d = plan.out_dir
    try:
        man = json.loads((d / MANIFEST).read_text(encoding="utf-8"))
        assert isinstance(man, dict)
    except (OSError, ValueError, AssertionError):
        raise InputError(f"{d / MANIFEST}: cannot be read as a sweep manifest; nothing to resume") from None
    if man.get("fingerprint") != fp:
        raise InputError(f"{d}: the sweep there was made by another call (system, inputs, outputs, chunk or "
                         "options differ); resume needs the same call, or overwrite=True to replace it")
    files = file_names(plan.task.fields)
    for f in plan.task.fields:
        try:
            a = np.load(d / files[f.name], mmap_mode="r")
            ok = a.shape == (plan.n, *f.shape) and a.dtype == np.dtype(f.dtype)
        except (OSError, ValueError):
            ok = False
        if not ok:
            raise InputError(f"{d}: {files[f.name]} is missing or damaged; the sweep cannot be resumed "
                             "(overwrite=True starts it again)")
    if man.get("complete") is True:
        return {i: (int(man.get("n_failed", 0)) if i == 0 else 0) for i in range(len(plan.chunks))}
    return written_chunks(d, plan.chunks)


# ----------------------------------------------------------------------------- the sweep
def execute(plan: Plan, progress=True, t0: float | None = None) -> SweepResult:
    """Run a :class:`~linkwork.sweep.plan.Plan`: every chunk, gathered in memory or written to its out_dir
    (each chunk journalled once written; with ``plan.resume`` only the chunks not written yet)."""
    t0 = time.perf_counter() if t0 is None else t0
    d, done, fp = plan.out_dir, {}, None
    if d is not None:
        fp = fingerprint(plan)
        if plan.resume:
            done = _resume(plan, fp)
        else:
            _start(plan, fp)
    bar = _progress(progress, plan.n)
    gather = _Gather(plan, bar, sum(done.values()))
    where = "in-process"
    try:
        if done:
            bar.update(sum(plan.chunks[i][1] - plan.chunks[i][0] for i in done))
        with _client(plan.scheduler if len(done) < len(plan.chunks) else None, plan.n_workers) as (client, where):
            if client is None:
                reuse: dict = {}
                for job in plan.jobs(False, done):
                    gather(run_chunk(plan.system, plan.task, job, reuse))
            else:
                plan = plan.on_workers()
                _run_dask(client, plan, gather, done)
    finally:
        bar.close()
    elapsed = time.perf_counter() - t0
    _rewarn(gather.warnings)
    if gather.failed:
        warnings.warn(f"{gather.failed} of {plan.n} samples did not assemble (their outputs are nan)",
                      LoopWarning, stacklevel=3)
    man = manifest(plan, True, gather.failed, where, elapsed, fp)
    fields = gather.arrays
    if d is not None:
        write_json(d / MANIFEST, man)
        (d / JOURNAL).unlink(missing_ok=True)
        fields = load_sweep(d).fields
    task = plan.task
    return SweepResult(fields, plan.n, task.input_names, tuple(plan.tree.q_names), plan.body_names,
                       {f.name: f.unit for f in task.fields}, {f.name: f.description for f in task.fields},
                       plan.chunks, gather.failed, d, man, elapsed)


def sweep(system, inputs, *, qd=None, qdd=None, outputs: Sequence[str] | None = None, bodies=None,
          chunk: int | None = None, scheduler=None, n_workers: int = 2, out_dir=None, progress=True,
          guess=None, warm_start: bool = True, tol: float = 1e-12, max_iter: int = 60, engine: str = "auto",
          threads: int | None = None, write: str = "client", overwrite: bool = False,
          resume: bool = False) -> SweepResult:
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

    ``chunk``: samples per chunk (default :data:`~linkwork.sweep.CHUNK_TREE` for trees,
    :data:`~linkwork.sweep.CHUNK_LOOP` for loops) — the unit of work, of memory (a chunk's
    inputs and results) and of progress.  ``scheduler``: None (in-process), ``"local"``
    (a LocalCluster of ``n_workers`` processes × 1 thread, closed before the call
    returns), a scheduler address, a ``dask.distributed.Client`` or a cluster (used,
    not closed; at most two chunks per worker thread are in flight).
    ``out_dir``: write each field to ``out_dir/<field>.npy`` (preallocated, filled
    chunk by chunk) and ``out_dir/manifest.json`` (fields, shapes, dtypes, units,
    chunk ranges, inputs); the full result is never in memory and the returned
    fields are read-only memory maps.  ``write="workers"`` lets the workers write
    their chunks themselves (``out_dir`` must then be a directory they see — always
    true for ``"local"``); by default the calling process writes.  An ``out_dir``
    holding a sweep is refused unless ``overwrite=True``.  Each chunk written is journalled
    (``chunks-written.jsonl``) until the sweep ends; ``resume=True`` finishes an interrupted sweep
    in ``out_dir`` — the same call (checked by the manifest's ``fingerprint``) — computing only the
    chunks not written, to the same bits as an uninterrupted run.  A full disk is one InputError
    naming ``out_dir`` and the bytes needed (the files are allocated before any chunk runs).

    ``progress``: True (a bar on stderr when it is a terminal), False, a callable
    ``f(done, total)``, or an object with ``update(n)``/``close()``.  Closed loops:
    ``guess`` (the start, selecting the assembly mode; default the home),
    ``warm_start`` (retry failed samples from their assembled neighbours, see
    :mod:`linkwork.sweep.chunk`; a grid of two or more ranges is always filled by continuation
    from neighbours on the guess's assembly mode instead), ``tol``, ``max_iter`` as for :func:`linkwork.solve`.
    ``engine`` (:mod:`linkwork.engines`): ``"auto"``, ``"numpy"``, ``"generic"`` (the
    generic Numba kernel; ImportError without Numba; alias ``"fast"``) or ``"generated"`` (a
    kernel generated for the model by :func:`linkwork.compile_kinematics`: seconds to compile
    once per process, then ~2× faster on large sweeps; alias ``"compiled"``);
    ``threads``: the kernel's threads (default: every core in-process, 1 per task
    on a cluster).

    Warnings of the chunks (singularities) are repeated here once per kind, with
    their counts; samples that did not assemble give one warning.
    """
    t0 = time.perf_counter()
    plan = make_plan(system, inputs, qd=qd, qdd=qdd, outputs=outputs, bodies=bodies, chunk=chunk,
                     scheduler=scheduler, n_workers=n_workers, out_dir=out_dir, guess=guess, warm_start=warm_start,
                     tol=tol, max_iter=max_iter, engine=engine, threads=threads, write=write, overwrite=overwrite,
                     resume=resume)
    return execute(plan, progress, t0)
