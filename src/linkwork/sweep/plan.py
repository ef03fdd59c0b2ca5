"""A sweep planned: every argument of :func:`linkwork.sweep` checked once, into an immutable :class:`Plan`.

:func:`make_plan` resolves the system (a tree Model, or a Mechanism: a tree if it has
no loops), the inputs (:mod:`linkwork.sweep.inputs`), the rates, the engine
(:mod:`linkwork.engines`), the outputs (:mod:`linkwork.sweep.fields`) and the
chunks; :mod:`linkwork.sweep.run` then executes the plan.  The engine is the engine floor's
(:func:`linkwork.engines.choose_engine`: ``"auto"``, ``"numpy"``, ``"generic"``, ``"generated"``,
or the older ``"fast"``, ``"compiled"``), chosen once for the whole sweep.  What each chunk needs
besides the system and its own inputs is the small :class:`ChunkPlan` (pickled per
Dask task); each chunk is a :class:`Job`.

>>> import numpy as np, linkwork as lw
>>> p = make_plan(lw.mechanisms.planar_3r(1, 1, 1), np.zeros((10, 3)), chunk=4)
>>> p.kind, p.n, p.chunks, p.task.engine
('tree', 10, ((0, 4), (4, 8), (8, 10)), 'numpy')
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping

import numpy as np

from ..engines import AUTO_MIN, choose_engine
from ..errors import InputError
from ..loops import Mechanism
from ..mobility import rank_mobility
from ..model import Model
from .fields import plan_fields
from .inputs import Grid, parse_inputs, parse_rates
from .store import MANIFEST, field_bytes, remove_sweep

__all__ = ["CHUNK_TREE", "CHUNK_LOOP", "RETRIES", "FAST_MIN", "MAX_SAMPLES", "MAX_CHUNKS", "ChunkPlan", "Job",
           "Plan", "make_plan", "check_size"]

#: default samples per chunk for a tree (≈ 45 MB of results per chunk for a 6-joint arm, every field)
CHUNK_TREE = 32768
#: default samples per chunk for a closed loop (the batched solver's working arrays grow with it)
CHUNK_LOOP = 1024
#: rounds of warm-started retries of the samples of a chunk that did not assemble
RETRIES = 3
#: below this many samples ``engine="auto"`` uses NumPy (:data:`linkwork.engines.AUTO_MIN`; documented alias)
FAST_MIN = AUTO_MIN
#: the most samples one sweep takes (10¹⁰: a day at 10⁵ samples/s); more is refused before anything is made
MAX_SAMPLES = 10**10
#: the most chunks one sweep is cut into (the plan holds their ranges: ~100 bytes each)
MAX_CHUNKS = 10**6


@dataclass(frozen=True)
class ChunkPlan:
    """Everything a chunk needs besides the system and its own inputs (small, pickled per task)."""

    kind: str                   # "tree" or "loop"
    fields: tuple
    bodies: tuple | None        # body indices along the body axis of the kinematics fields (None: all)
    engine: str                 # "numpy", "generic" or "generated"
    threads: int | None
    input_names: tuple
    rate_order: int             # 0 none, 1 qd, 2 qd and qdd
    guess: np.ndarray | None = None
    warm_start: bool = True
    tol: float = 1e-12
    max_iter: int = 60


@dataclass(frozen=True)
class Job:
    """One chunk: samples [lo, hi) of the sweep; its inputs (rows, or the grid) and rates."""

    index: int
    lo: int
    hi: int
    x: np.ndarray | Grid        # (hi-lo, k) rows, or the whole grid (expanded on the worker)
    qd: np.ndarray | None       # (k,) constant or (hi-lo, k)
    qdd: np.ndarray | None
    out_dir: str | None = None  # set when the worker writes its results itself


@dataclass(frozen=True, eq=False)
class Plan:
    """A checked sweep: the system, its inputs and rates, the chunks, where they run and are written."""

    system: object              # the Model or Mechanism swept
    tree: Model                 # its tree
    task: ChunkPlan
    source: np.ndarray | Grid
    n: int
    qd: np.ndarray | None
    qdd: np.ndarray | None
    chunk: int
    chunks: tuple
    inputs_doc: dict
    body_names: tuple
    scheduler: object = None
    n_workers: int = 2
    out_dir: Path | None = None
    write: str = "client"
    overwrite: bool = False
    resume: bool = False

    @property
    def kind(self) -> str:
        return self.task.kind

    def jobs(self, remote: bool, skip=()):
        """The chunks as :class:`Job` s, but those whose index is in ``skip`` (written already: a resumed
        sweep); ``remote``: they run on workers (who write only with ``write="workers"``)."""
        d = self.out_dir
        for i, (lo, hi) in enumerate(self.chunks):
            if i in skip:
                continue
            x = self.source if isinstance(self.source, Grid) else self.source[lo:hi]
            r1 = None if self.qd is None else (self.qd if self.qd.ndim == 1 else self.qd[lo:hi])
            r2 = None if self.qdd is None else (self.qdd if self.qdd.ndim == 1 else self.qdd[lo:hi])
            to = str(d.resolve()) if (d is not None and (not remote or self.write == "workers")) else None
            yield Job(i, lo, hi, x, r1, r2, to)

    def on_workers(self) -> "Plan":
        """The plan as run on a cluster: one kernel thread per task unless ``threads`` was given."""
        if self.task.threads is not None:
            return self
        return replace(self, task=replace(self.task, threads=1))


def _system(system):
    """(kind, tree Model, Mechanism or None)."""
    if isinstance(system, Model):
        if system.is_symbolic:
            raise InputError("sweep is numeric; this model has SymPy constants (use lw.kinematics)")
        return "tree", system, None
    if isinstance(system, Mechanism):
        lm = system.compile()
        return ("tree" if lm.n_constraints == 0 else "loop"), lm.tree, system
    raise InputError(f"sweep takes a linkwork Model (a tree) or a Mechanism, got {type(system).__name__}")


def _actuated(mech: Mechanism, inputs):
    """(the compiled loop model for the actuated inputs, their names in its order)."""
    names = tuple(mech.actuated) or (tuple(inputs) if isinstance(inputs, Mapping) else ())
    if not names:
        raise InputError("this mechanism declares no actuated joints (Mechanism.actuated); "
                         "give the inputs as a mapping of actuated joint names")
    lm = mech.compile(names)
    mob = rank_mobility(lm)[0]
    if len(names) != mob:
        word = "too many" if len(names) > mob else "too few"
        raise InputError(f"{word} actuated joints: {list(names)} are {len(names)}, but the mechanism's mobility "
                         f"(nq − rank Φ_q at an assembled configuration) is {mob}")
    return lm, tuple(lm.actuated_names)


def _positive_int(x, what, allow_none=False):
    if x is None and allow_none:
        return None
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 1:
        raise InputError(f"{what} must be a positive integer{' or None' if allow_none else ''}, got {x!r}")
    return int(x)


def _guess_vector(lm, tree: Model, guess):
    g = np.asarray(lm.guess_vector(guess), dtype=float)
    if g.shape != (tree.nq,):
        raise InputError(f"guess must be one start (a mapping of joint names, or {tree.nq} coordinates), "
                         f"got shape {g.shape}")
    return g


def _out_dir(out_dir, overwrite: bool, resume: bool = False) -> Path | None:
    if out_dir is None:
        if resume:
            raise InputError("resume=True finishes the sweep in an out_dir; give out_dir")
        return None
    d = Path(out_dir)
    if d.exists() and not d.is_dir():
        raise InputError(f"out_dir {str(d)!r} is a file, not a directory")
    if resume:
        if overwrite:
            raise InputError("resume=True and overwrite=True contradict each other: resume keeps the chunks "
                             "written, overwrite removes them")
        if not (d / MANIFEST).exists():
            raise InputError(f"{d}: no {MANIFEST} here, no sweep to resume")
        return d
    if (d / MANIFEST).exists():
        if not overwrite:
            raise InputError(f"{d} already holds a sweep ({MANIFEST}); pass overwrite=True (on the command line "
                             "--overwrite) to replace it")
        remove_sweep(d)                         # the old sweep's files go with it, not left beside the new one
    return d


#: a scheduler address: [tcp:// | tls://] host : port (host a name, an IPv4 address or [an IPv6 address])
ADDRESS = re.compile(r"^(?:(?:tcp|tls)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]{0,251}[A-Za-z0-9])?)"
                     r":(\d{1,5})$")


def check_scheduler(scheduler) -> None:
    """InputError unless ``scheduler`` is None, "local", a well-formed address (``tcp://host:8786``,
    ``tls://…``, ``host:port``, port 1–65535) or a Dask object — checked before Dask is touched.

    >>> check_scheduler("tcp://127.0.0.1:8786"); check_scheduler("local")
    >>> check_scheduler("nope")
    Traceback (most recent call last):
    ...
    linkwork.errors.InputError: scheduler 'nope' is not 'local' or an address such as tcp://host:8786
    """
    if scheduler is None or not isinstance(scheduler, str) or scheduler == "local":
        return
    m = ADDRESS.match(scheduler)
    if not m or not 1 <= int(m.group(1)) <= 65535:
        raise InputError(f"scheduler {scheduler[:80]!r} is not 'local' or an address such as tcp://host:8786")


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None


def check_size(N: int, inputs_doc: dict, chunk: int | None = None, fields=(), in_memory: bool = False) -> None:
    """InputError, before anything is allocated, for a sweep too big to plan or to hold: N >
    :data:`MAX_SAMPLES`, more than :data:`MAX_CHUNKS` chunks of ``chunk``, or (``in_memory``: no out_dir)
    results of more bytes than the machine's physical memory.

    >>> check_size(10**12, {"kind": "grid", "grid": [{"steps": 10**6}, {"steps": 10**6}]})
    Traceback (most recent call last):
    ...
    linkwork.errors.InputError: inputs: the grid 1000000 × 1000000 is 1,000,000,000,000 samples; a sweep takes at most 10,000,000,000 (linkwork.sweep.MAX_SAMPLES): split it into several sweeps
    """
    what = "inputs: " + (("the grid " + " × ".join(str(a["steps"]) for a in inputs_doc["grid"]) + " is ")
                         if inputs_doc.get("kind") == "grid" else "")
    if N > MAX_SAMPLES:
        raise InputError(f"{what}{N:,} samples; a sweep takes at most {MAX_SAMPLES:,} "
                         "(linkwork.sweep.MAX_SAMPLES): split it into several sweeps")
    if chunk is not None and -(-N // chunk) > MAX_CHUNKS:
        raise InputError(f"chunk={chunk} cuts {N:,} samples into {-(-N // chunk):,} chunks; a sweep has at most "
                         f"{MAX_CHUNKS:,} (linkwork.sweep.MAX_CHUNKS): use chunk ≥ {-(-N // MAX_CHUNKS):,}")
    need, ram = field_bytes(fields, N), _physical_memory()
    if in_memory and ram is not None and need > ram:
        raise InputError(f"{what}{N:,} samples, whose results ({len(fields)} fields) take {need:,} bytes, more "
                         f"than this machine's memory ({ram:,} bytes); give out_dir to write them to disk "
                         "(the CLI's --out-dir), or fewer samples or outputs")


def make_plan(system, inputs, *, qd=None, qdd=None, outputs=None, bodies=None, chunk: int | None = None,
              scheduler=None, n_workers: int = 2, out_dir=None, guess=None, warm_start: bool = True,
              tol: float = 1e-12, max_iter: int = 60, engine: str = "auto", threads: int | None = None,
              write: str = "client", overwrite: bool = False, resume: bool = False) -> Plan:
    """Check every argument of :func:`linkwork.sweep` (same meanings) and return the :class:`Plan`.

    Nothing is computed or written here; errors are :class:`~linkwork.errors.InputError`.
    """
    check_scheduler(scheduler)
    kind, tree, mech = _system(system)
    lm = None
    if kind == "tree":
        names = tuple(tree.q_names)
    else:
        lm, names = _actuated(mech, inputs)
    src, N, inputs_doc = parse_inputs(inputs, names)
    if N < 1:
        raise InputError("inputs: no samples (N = 0)")
    check_size(N, inputs_doc)
    rd, rdd = parse_rates(qd, names, N, "qd"), parse_rates(qdd, names, N, "qdd")
    if rdd is not None and rd is None:
        raise InputError("qdd was given without qd; accelerations need the rates too")
    rate_order = 0 if rd is None else (1 if rdd is None else 2)
    if kind == "tree" and guess is not None:
        raise InputError("guess is for closed loops; a tree needs none")
    chunk = _positive_int((CHUNK_TREE if kind == "tree" else CHUNK_LOOP) if chunk is None else chunk, "chunk")
    n_workers = _positive_int(n_workers, "n_workers")
    threads = _positive_int(threads, "threads", allow_none=True)
    # the engine for the whole sweep (a chunk must not switch): the engine floor's rule for N configurations
    engine = choose_engine(tree, engine, np.broadcast_to(0.0, (N, tree.nq)))
    if write not in ("client", "workers"):
        raise InputError(f"write must be 'client' or 'workers', got {write!r}")
    fields, sel, body_names = plan_fields(system, kind, outputs, bodies, rate_order, tree)
    check_size(N, inputs_doc, chunk, fields, in_memory=out_dir is None)
    g = _guess_vector(lm, tree, guess) if kind == "loop" else None
    task = ChunkPlan(kind, fields, sel, engine, threads, names, rate_order, g, bool(warm_start), float(tol),
                     int(max_iter))
    chunks = tuple((lo, min(N, lo + chunk)) for lo in range(0, N, chunk))
    return Plan(system, tree, task, src, N, rd, rdd, chunk, chunks, inputs_doc, body_names, scheduler, n_workers,
                _out_dir(out_dir, overwrite, bool(resume)), write, overwrite, bool(resume))
