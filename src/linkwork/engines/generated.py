"""The generated engine: kinematics compiled for one model, from the recursion derived symbolically.

The generic engine (:mod:`linkwork.engines.generic`) runs one kernel for every model that reads
the model's constants from tables and does every 3×3 product in full.  :func:`compile_kinematics`
instead writes a kernel for *one* model (:mod:`linkwork.engines.generated_source`): the model's own
recursion, :func:`linkwork.kinematics.kinematics`, run on the SymPy joint symbols, constants within
``snap`` of zero made exact zeros, reduced by CSE over all bodies and printed as a Numba loop — so
the formulas are still the reference's,

    w_WB_B = R_BP w_WP_P + q̇ z,   v_WB_B = R_BP (v_WP_P + w_WP_P × p_PB_P) [+ ḋ z],   R_WB = R_WP R_PB, …

but every product with a structural zero or one is gone.  The price is paid once per model and
level (seconds of SymPy and Numba compilation, growing with the number of bodies); the source is
cached on disk under :func:`~linkwork.engines.generated_source.cache_dir`, regenerated and compared
on every use.  Results equal :func:`linkwork.kinematics.kinematics`'s to rounding (the program's
operations are the recursion's, reordered by SymPy and contracted to fused multiply-adds) and do
not depend on ``threads`` or ``chunk``.  Sizes and timings: docs/performance.md.

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> ck = compile_kinematics(m)
>>> kin = ck([0.0, np.pi / 2, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
>>> np.round(kin.p_WB[-1], 12) + 0.0, np.round(kin.v_WB_W[-1], 12) + 0.0
(array([1., 2., 0.]), array([-2.,  1.,  0.]))
"""

from __future__ import annotations

import functools
import threading
import time
import weakref

import numpy as np

from ..errors import InputError
from ..kinematics import Kinematics, flag_overflow
from ..model import Model
from .driver import CHUNK, batch_of, check_finite, contiguous_rows, joint_input, joint_inputs, positive_int, \
    require_numba, result_arrays, run_chunks, unflat
from .generated_source import LEVEL_INPUTS, LEVELS, kernel_source, load_source

__all__ = ["compile_kinematics", "CompiledKinematics", "LEVELS"]


# ------------------------------------------------------------------ the object
class CompiledKinematics:
    """The kinematics of one model as generated, compiled kernels (one per level, made on first use).

    Call it like :func:`linkwork.fast.fast_kinematics`: ``ck(q[, qd[, qdd]], threads=…, chunk=…, out=…)``
    returns the :class:`~linkwork.kinematics.Kinematics` of every body.  ``stats[level]`` holds the
    program's size (assignments, operations) and the seconds spent deriving and compiling.
    """

    def __init__(self, model: Model, snap: float = 1e-14):
        if not isinstance(model, Model):
            raise InputError(f"compile_kinematics needs a linkwork Model, got {type(model).__name__}")
        if model.is_symbolic:
            raise InputError("compile_kinematics is numeric only and this model has SymPy constants; "
                             "use linkwork.codegen.derive for code with parameters")
        if isinstance(snap, bool) or not isinstance(snap, (int, float)) or not 0 <= snap < 1e-6:
            raise InputError(f"snap must be a number in [0, 1e-6), got {snap!r}")
        self.model = model
        self.snap = float(snap)
        self.stats: dict = {}
        self._kernels: dict = {}
        self._ones: dict = {}
        self._typed: set = set()                  # levels whose one-configuration entry is compiled
        self._lock = threading.Lock()
        #: results handed to ``into`` -> their flat views (kept here, not on the frozen result)
        self._views: "weakref.WeakKeyDictionary[Kinematics, tuple]" = weakref.WeakKeyDictionary()

    def __repr__(self) -> str:
        return f"CompiledKinematics({self.model!r}, levels compiled: {sorted(self._kernels)})"

    def kernel(self, level: str):
        """The compiled Numba kernel of ``level`` (``"pose"``, ``"vel"`` or ``"acc"``), generating it if needed."""
        try:
            return self._kernels[level]
        except KeyError:
            pass
        if level not in LEVELS:
            raise InputError(f"level must be one of {list(LEVELS)}, got {level!r}")
        with self._lock:
            if level not in self._kernels:
                src, st = kernel_source(self.model, level, self.snap)
                t0 = time.perf_counter()
                mod = load_source(src)
                kern = mod.kernel
                self._ones[level] = mod.one
                nq, nb = self.model.nq, self.model.n_bodies
                z = np.zeros((1, nq))
                outs = [np.empty((1, nb * 9) if f == "R_WB" else (1, nb * 3)) for f in LEVELS[level]]
                kern(*([z] * len(LEVEL_INPUTS[level])), *outs, 0, 1)          # compile (or load Numba's cache) now
                st["compile_s"] = time.perf_counter() - t0
                st["source"] = src
                self.stats[level] = st
                self._kernels[level] = kern
        return self._kernels[level]

    def source(self, level: str = "acc") -> str:
        """The generated Python/Numba source of ``level`` (a standalone module but for the engines' sin/cos)."""
        self.kernel(level)
        return self.stats[level]["source"]

    def __call__(self, q, qd=None, qdd=None, *, threads: int | None = None, chunk: int = CHUNK, out=None):
        model = self.model
        q, qd, qdd = joint_inputs(model, q, qd, qdd)
        if chunk is not CHUNK:
            chunk = positive_int(chunk, "chunk")
        if threads is not None:
            threads = positive_int(threads, "threads")
        level = "pose" if qd is None else ("vel" if qdd is None else "acc")
        kern = self.kernel(level)
        if out is None and q.ndim == 1 and all(x is None or x.shape == q.shape for x in (qd, qdd)):
            got = self._single(level, q, qd, qdd)     # one configuration: one buffer, the typed entry
            if got is not None:
                return got
        fields = LEVELS[level]
        b = batch_of(q, qd, qdd)
        nb, batch, N = model.n_bodies, b.shape, b.size
        shapes = [(N, nb, 3, 3) if f == "R_WB" else (N, nb, 3) for f in fields]
        prev = None
        if out is not None:
            if not isinstance(out, Kinematics) or out.model is not model:
                raise InputError("out must be the result of an earlier call of this compiled model")
            if out.batch_shape != batch:
                raise InputError(f"out has batch shape {out.batch_shape}, this call {batch}")
            prev = [None if getattr(out, f) is None else getattr(out, f).reshape((-1,) + sh[1:])
                    for f, sh in zip(fields, shapes)]
        res = result_arrays(prev, shapes, fields)
        flat = [x for x in b.rows if x is not None]

        rows = [r.reshape(N, r[0].size if N else 0) for r in res]   # kernel indexes (configuration, entry)

        def task(lo, hi):
            return kern(*[contiguous_rows(x, lo, hi) for x in flat], *rows, lo, hi)

        check_finite(model, run_chunks(N, chunk, threads, task), q, qd, qdd)
        if out is not None:
            return flag_overflow(out, "compiled kinematics")
        return flag_overflow(Kinematics(model, *[unflat(r, batch) for r in res]), "compiled kinematics")

    def into(self, out: Kinematics, q, qd=None, qdd=None) -> Kinematics:
        """Overwrite ``out`` — an earlier result of this object with the same batch shape — and return it.

        The lean entry for one configuration at a time (control loops, optimizers):
        no allocation, and for float64 arrays of exactly ``out``'s batch shape
        nothing but a few attribute checks before the compiled kernel; like
        Pinocchio's ``data``, the arrays of ``out`` are reused, so copy what you keep.
        ``qd``/``qdd`` may be left out only where ``out`` lacks those fields too.
        """
        try:
            views = self._views[out]
        except (KeyError, TypeError):
            if not isinstance(out, Kinematics) or out.model is not self.model:
                raise InputError("out must be the result of an earlier call of this compiled model") from None
            views = self._flat_views(out)
            self._views[out] = views
        level, shape, N, arrays, kern, one = views
        if level == "acc" and qdd is not None and qd is not None:
            xs = (q, qd, qdd)
        elif level == "vel" and qdd is None and qd is not None:
            xs = (q, qd)
        elif level == "pose" and qd is None and qdd is None:
            xs = (q,)
        else:
            raise InputError(f"out holds the {level!r} level ({', '.join(LEVELS[level])}); give exactly "
                             f"{', '.join(LEVEL_INPUTS[level])}")
        if one is not None:                       # one configuration: Numba checks the types, `one` the shapes
            try:
                chk = one(*xs)
            except TypeError:                     # not float64 C-contiguous 1-D arrays: the general path
                chk = -1.0
            if chk == 0.0:
                return out
            if chk != -1.0:
                check_finite(self.model, chk, q, qd, qdd)
        args = [x.reshape(N, shape[-1]) if type(x) is np.ndarray and x.shape == shape and x.dtype == np.float64
                and x.flags.c_contiguous else self._slow_input(x, name, shape, N)
                for x, name in zip(xs, ("q", "qd", "qdd"))]
        chk = run_chunks(N, CHUNK, None, lambda lo, hi: kern(*[x[lo:hi] for x in args], *arrays, lo, hi))
        if chk != 0.0:
            check_finite(self.model, chk, q, qd, qdd)
        return out

    def _slow_input(self, x, name, shape, N):
        x = joint_input(self.model, x, name)
        try:
            x = np.ascontiguousarray(np.broadcast_to(x, shape))
        except ValueError:
            raise InputError(f"{name} has shape {x.shape}; out was made for inputs of shape {shape}") from None
        return x.reshape(N, shape[-1])

    def _single(self, level, q, qd, qdd):
        """One configuration into one new buffer (the fields are contiguous views of it); None if not applicable."""
        nb = self.model.n_bodies
        fields = LEVELS[level]
        buf = np.empty(nb * (9 + 3 * (len(fields) - 1)))
        views, k = [], 0
        for f in fields:
            n = nb * (9 if f == "R_WB" else 3)
            views.append(buf[k:k + n].reshape((nb, 3, 3) if f == "R_WB" else (nb, 3)))
            k += n
        xs = [x if x.flags.c_contiguous else np.ascontiguousarray(x) for x in (q, qd, qdd) if x is not None]
        chk = self._one(level)(*views, *xs)
        if chk == -1.0:
            return None
        if chk != 0.0:
            check_finite(self.model, chk, q, qd, qdd)
        return flag_overflow(Kinematics(self.model, *views), "compiled kinematics")

    def _one(self, level: str):
        """The one-configuration entry of ``level``, compiled for float64 C arrays only (other types: TypeError)."""
        fn = self._ones[level]
        if level in self._typed:
            return fn
        with self._lock:
            if not fn.signatures:
                numba = require_numba("linkwork's generated engine (compile_kinematics)")
                c1, c2, c3 = numba.float64[::1], numba.float64[:, ::1], numba.float64[:, :, ::1]
                fn.compile(tuple([c3] + [c2] * (len(LEVELS[level]) - 1) + [c1] * len(LEVEL_INPUTS[level])))
                fn.disable_compile()
            self._typed.add(level)
        return fn

    def _flat_views(self, out: Kinematics):
        present = [f for f in LEVELS["acc"] if getattr(out, f) is not None]
        level = next((lv for lv, fs in LEVELS.items() if list(fs) == present), None)
        if level is None:
            raise InputError(f"out has the fields {present}, which is no level of {list(LEVELS)}")
        self.kernel(level)
        batch = out.batch_shape
        N = int(np.prod(batch, dtype=np.int64))
        nb = self.model.n_bodies
        arrays = []
        for f in LEVELS[level]:
            a = getattr(out, f)
            tail = (nb, 3, 3) if f == "R_WB" else (nb, 3)
            if a.shape != batch + tail or a.dtype != np.float64 or not a.flags.c_contiguous or not a.flags.writeable:
                raise InputError(f"out.{f} is not a writeable C-contiguous float64 array of shape {batch + tail}")
            arrays.append(a.reshape(N, 9 * nb if f == "R_WB" else 3 * nb))
        one = functools.partial(self._one(level), *[getattr(out, f) for f in LEVELS[level]]) if batch == () else None
        return level, batch + (self.model.nq,), N, arrays, self._kernels[level], one


_COMPILED: "weakref.WeakKeyDictionary[Model, CompiledKinematics]" = weakref.WeakKeyDictionary()


def compile_kinematics(model: Model, *, snap: float = 1e-14) -> CompiledKinematics:
    """Kinematics of ``model`` (poses, velocities, classical accelerations of every body) as generated code.

    Returns a :class:`CompiledKinematics` ``ck``; ``ck(q)``, ``ck(q, qd)``,
    ``ck(q, qd, qdd)`` (each (..., nq)) return what ``lw.kinematics`` returns,
    to rounding, computed by a kernel generated for this model (see the module
    docstring).  Each level is derived and compiled on its first call (a few
    seconds for a 6-joint arm; ``ck.stats`` says how long); the object is cached
    per model, so calling this again is free.  ``threads``, ``chunk`` and
    ``out`` work as in :func:`linkwork.fast.fast_kinematics`.  Needs Numba.
    ``snap``: model constants with |x| < snap are taken as 0 (moves results by
    ~1e-16 relative; 0 keeps every constant).
    """
    require_numba("linkwork's generated engine (compile_kinematics)")
    try:
        ck = _COMPILED.get(model)
    except TypeError:
        ck = None
    if ck is None or ck.snap != snap:
        ck = CompiledKinematics(model, snap)
        if snap == 1e-14:
            _COMPILED[model] = ck
    return ck
