"""The batch driver of the compiled engines: inputs, chunks, threads, result buffers, the finite check.

Both compiled engines (the generic kernel, :mod:`linkwork.engines.generic`, and the kernels
generated per model, :mod:`linkwork.engines.generated`) run a Numba kernel
``task(lo, hi) -> chk`` over configurations ``lo … hi − 1`` of a flattened batch; this
module does everything around it, once:

* **inputs** (:func:`batch_inputs`): q, q̇, q̈ as float64 (..., nq) arrays — a float64 ndarray
  of the right width is taken as it is, anything else goes through
  :func:`linkwork.kinematics.joint_vector`; their batch shapes broadcast to ``shape``
  (N = prod(shape) configurations) and each is viewed as (N, nq) rows;
* **chunks and threads** (:func:`run_chunks`): [0, N) is cut into tasks of at most ``chunk``
  configurations, balanced over ``threads`` threads (a multiple of :data:`SPLIT_ALIGN`) from
  N ≥ :data:`PARALLEL_MIN` on, run on one shared pool (the kernels release the GIL).  Every
  configuration is computed by the same code whatever the split, so results are bitwise
  independent of ``chunk`` and ``threads``;
* **inputs per task** (:func:`contiguous_rows`): rows lo:hi, copied only if not C-contiguous;
* **results** (:func:`result_arrays`): fresh arrays, or the checked arrays of ``out=``;
* **the finite check** (:func:`check_finite`): a kernel adds ``x · 0.0`` for every input it
  reads, so its return value is 0 unless some q, q̇ or q̈ is NaN or ±inf; then
  ``joint_vector`` names which (the cost of the check is one add per input, not a pass).

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> b = batch_inputs(m, np.zeros((4, 1, 3)), np.zeros((5, 3)))
>>> b.shape, b.size, b.rows[0].shape
((4, 5), 20, (20, 3))
>>> run_chunks(20, 8, None, lambda lo, hi: float(hi - lo))      # three tasks of ≤ 8 configurations
20.0
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ..kinematics import joint_vector

__all__ = ["CHUNK", "PARALLEL_MIN", "SPLIT_ALIGN", "require_numba", "default_threads", "thread_pool",
           "positive_int", "joint_input", "joint_inputs", "Batch", "batch_of", "batch_inputs", "contiguous_rows", "result_arrays",
           "run_chunks", "check_finite", "unflat"]

#: default number of configurations per thread task (bounds the working memory)
CHUNK = 16384
#: below this many configurations everything runs in the calling thread
PARALLEL_MIN = 4096
#: thread tasks are multiples of this many configurations (cache-line friendly splits)
SPLIT_ALIGN = 32


def require_numba(what: str = "the compiled engines"):
    """The ``numba`` module, or ImportError saying how to install it and what works without it."""
    try:
        import numba
    except ImportError as e:
        raise ImportError(
            f"{what} needs Numba, which is not installed: `pip install numba` (or linkwork's `fast` extra). "
            "lw.kinematics / lw.jacobian (engine='numpy') compute the same results without it, about 30× "
            "slower on large batches."
        ) from e
    return numba


# --------------------------------------------------------------------------- threads
_POOL: ThreadPoolExecutor | None = None
_POOL_SIZE = 0
_POOL_LOCK = threading.Lock()


def default_threads() -> int:
    """Threads used when ``threads=None``: the cores this process may run on.

    >>> default_threads() >= 1
    True
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def thread_pool(n: int) -> ThreadPoolExecutor:
    """The shared pool of the engines, grown to at least ``n`` threads."""
    global _POOL, _POOL_SIZE
    with _POOL_LOCK:
        if _POOL is None or _POOL_SIZE < n:
            if _POOL is not None:
                _POOL.shutdown(wait=False)
            _POOL = ThreadPoolExecutor(max_workers=n, thread_name_prefix="linkwork-engine")
            _POOL_SIZE = n
        return _POOL


# --------------------------------------------------------------------------- inputs
def positive_int(x, name: str, allow_none: bool = False):
    """``x`` as an int ≥ 1 (or None where allowed); InputError naming ``name`` otherwise.

    >>> positive_int(np.int64(3), "chunk"), positive_int(None, "threads", allow_none=True)
    (3, None)
    """
    if x is None and allow_none:
        return None
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 1:
        raise InputError(f"{name} must be a positive integer{' or None' if allow_none else ''}, got {x!r}")
    return int(x)


def joint_input(model, x, name: str) -> np.ndarray:
    """q, q̇ or q̈ as a float64 array (..., nq).  A float64 ndarray of the right width is taken as it
    is (the kernels check finiteness as they read); anything else goes through ``joint_vector``."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.ndim >= 1 and x.shape[-1] == model.nq:
        return x
    x = joint_vector(model, x, name)
    if x.dtype == object:
        raise InputError(f"{name} holds SymPy expressions; the compiled engines are numeric only — use "
                         "lw.kinematics (engine='numpy'), which evaluates the same formulas symbolically")
    if x.dtype.kind == "c":
        raise InputError(f"{name} is complex; the compiled engines compute in float64 only — use "
                         "lw.kinematics (engine='numpy') for complex inputs (complex-step derivatives)")
    return x if x.dtype == np.float64 else x.astype(np.float64)


class Batch(NamedTuple):
    """Checked inputs of one call: ``q``, ``qd``, ``qdd`` (float64 (..., nq) or None), their broadcast
    batch ``shape`` and its ``size`` N."""

    q: np.ndarray
    qd: np.ndarray | None
    qdd: np.ndarray | None
    shape: tuple
    size: int

    @property
    def rows(self) -> list:
        """The inputs as (N, nq) arrays (views where possible; None where not given)."""
        N = self.size
        return [None if x is None else (x.reshape(N, x.shape[-1]) if x.shape[:-1] == self.shape
                                        else np.broadcast_to(x, self.shape + x.shape[-1:]).reshape(N, x.shape[-1]))
                for x in (self.q, self.qd, self.qdd)]


def joint_inputs(model, q, qd=None, qdd=None) -> tuple:
    """(q, qd, qdd) checked by :func:`joint_input` (None stays None); q̈ needs q̇."""
    q = joint_input(model, q, "q")
    qd = None if qd is None else joint_input(model, qd, "qd")
    qdd = None if qdd is None else joint_input(model, qdd, "qdd")
    if qdd is not None and qd is None:
        raise InputError("qdd was given without qd; accelerations need the joint rates too")
    return q, qd, qdd


def batch_of(q, qd=None, qdd=None) -> Batch:
    """The :class:`Batch` of inputs already checked by :func:`joint_inputs` (their batch shapes broadcast)."""
    shape = q.shape[:-1]
    if (qd is not None and qd.shape[:-1] != shape) or (qdd is not None and qdd.shape[:-1] != shape):
        try:
            shape = np.broadcast_shapes(*[x.shape[:-1] for x in (q, qd, qdd) if x is not None])
        except ValueError:
            got = [None if x is None else x.shape for x in (q, qd, qdd)]
            raise InputError(f"q, qd, qdd batch shapes do not broadcast: {got}") from None
    return Batch(q, qd, qdd, shape, math.prod(shape))


def batch_inputs(model, q, qd=None, qdd=None) -> Batch:
    """Check the inputs of one engine call and broadcast their batch shapes (see the module docstring)."""
    return batch_of(*joint_inputs(model, q, qd, qdd))


def contiguous_rows(x: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """Rows lo:hi of x (N, nq) as a C-contiguous, writeable float64 array (a copy of one chunk if needed)."""
    rows = x if lo == 0 and hi == x.shape[0] else x[lo:hi]
    if rows.flags.c_contiguous and rows.flags.writeable:
        return rows
    return np.array(rows, dtype=np.float64, order="C")


# --------------------------------------------------------------------------- results
def result_arrays(out, shapes, names) -> list:
    """The result arrays to write: fresh (``out`` None), or those of ``out`` after checking that they fit.

    ``shapes[k]`` None: that result is not computed (None in the list)."""
    if out is None:
        return [None if sh is None else np.empty(sh) for sh in shapes]
    arrays = []
    for name, arr, sh in zip(names, out, shapes):
        if sh is None:
            arrays.append(None)
            continue
        if (not isinstance(arr, np.ndarray) or arr.shape != sh or arr.dtype != np.float64
                or not arr.flags.c_contiguous or not arr.flags.writeable):
            got = None if not isinstance(arr, np.ndarray) else (arr.shape, arr.dtype)
            raise InputError(f"out: {name} must be a writeable C-contiguous float64 array of shape {sh} "
                             f"(a result of the same call on the same model and batch), got {got}")
        arrays.append(arr)
    return arrays


def unflat(buf, shape: tuple):
    """(N, …) result -> (shape…, …) (a view: reshaping the leading axis of a C-contiguous array).

    >>> unflat(np.zeros((6, 5, 3)), (2, 3)).shape
    (2, 3, 5, 3)
    """
    if buf is None or (len(shape) == 1 and buf.shape[0] == shape[0]):
        return buf
    return buf.reshape(shape + buf.shape[1:])


# --------------------------------------------------------------------------- running
def run_chunks(N: int, chunk: int, threads: int | None, task) -> float:
    """Run ``task(lo, hi)`` over [0, N) in chunks, on ``threads`` threads from N ≥ PARALLEL_MIN; sum of results."""
    chk = 0.0
    if N:
        nthreads = 1 if N < PARALLEL_MIN else (default_threads() if threads is None else threads)
        if nthreads == 1:
            for lo in range(0, N, chunk):
                chk += task(lo, min(N, lo + chunk))
        else:
            per = -(-min(chunk, -(-N // nthreads)) // SPLIT_ALIGN) * SPLIT_ALIGN    # balanced, aligned
            futures = [thread_pool(nthreads).submit(task, lo, min(N, lo + per)) for lo in range(0, N, per)]
            chk = sum(f.result() for f in futures)
    return chk


def check_finite(model, chk: float, q, qd=None, qdd=None) -> None:
    """A kernel's check sum is 0 unless an input was NaN or ±inf: then joint_vector names which."""
    if chk != 0.0:
        for x, name in zip((q, qd, qdd), ("q", "qd", "qdd")):
            if x is not None:
                joint_vector(model, x, name)
        raise InputError("q, qd or qdd contains NaN or infinite values")  # pragma: no cover - found above
