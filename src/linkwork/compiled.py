"""Kinematics compiled for one model: the recursion derived symbolically, reduced, and emitted as Numba code.

:func:`linkwork.fast.fast_kinematics` runs one generic compiled kernel that
reads the model's constants from arrays and does every 3×3 product in full.
:func:`compile_kinematics` instead writes a kernel for *one* model:

1. the model's own recursion, :func:`linkwork.kinematics`, is run on the
   SymPy joint symbols (:func:`linkwork.symbolic.joint_symbols`) — the same
   code that computes the numbers, so there is still one source of truth for
   the formulas;
2. model constants within ``snap`` (1e-14) of zero become exact zeros (the
   ``cos(π/2) = 6.1e-17`` of URDF and DH twists), so products with them, and
   with the exact ones of aligned axes, disappear from the program;
3. the sines/cosines of the joint angles are named, and ``sympy.cse`` over the
   poses, velocities and classical accelerations of *all* bodies recovers the
   recursion's intermediate quantities once each (:mod:`linkwork.codegen`);
4. the straight-line program is printed as the body of a Numba loop over the
   configurations that writes the :class:`~linkwork.kinematics.Kinematics`
   arrays directly, with the sin/cos of :mod:`linkwork.fast` (Cephes, ≤ 1 ulp),
   computed first for blocks of 128 configurations in one loop that LLVM vectorizes.

For the UR5 of example-robot-data (12 bodies, 5 of them fixed) the program of
poses, velocities and accelerations of every body is ~650 operations, roughly a
quarter of what the generic kernel executes (~200–280 per body), and the call
is 2–2.5× faster than ``fast_kinematics`` on large batches (docs/performance.md).  The price is
paid once per model and level: ~0.3 s of SymPy and 2–5 s of Numba compilation
for a 6-joint arm (growing with the number of bodies: prefer
``fast_kinematics`` for large trees and one-off calls).  The generated source
is written under :func:`cache_dir` so that Numba's on-disk cache makes later
processes skip the compilation; the source is regenerated and compared on
every :func:`compile_kinematics`, never trusted from the disk.

Results equal :func:`linkwork.kinematics`'s to rounding (the program's
operations are the recursion's, reordered by SymPy and contracted to fused
multiply-adds; tests check 1e-12 on random trees and real robots), and do not
depend on ``threads`` or ``chunk``.

>>> import numpy as np, linkwork as lw
>>> from linkwork.compiled import compile_kinematics
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> ck = compile_kinematics(m)
>>> kin = ck([0.0, np.pi / 2, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
>>> np.round(kin.p_WB[-1], 12) + 0.0, np.round(kin.v_WB_W[-1], 12) + 0.0
(array([1., 2., 0.]), array([-2.,  1.,  0.]))
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
import time
import weakref
from pathlib import Path

import numpy as np
import sympy

from . import codegen as _cg
from .errors import InputError
from .fast import CHUNK, _check_finite, _check_int, _contiguous_rows, _flatten, _joint_input, _out_arrays, \
    _parallel, _unflat
from .kinematics import Kinematics, kinematics
from .model import Model
from .symbolic import joint_symbols

__all__ = ["compile_kinematics", "CompiledKinematics", "cache_dir", "LEVELS"]

#: level -> the Kinematics fields it fills
LEVELS = {
    "pose": ("R_WB", "p_WB"),
    "vel": ("R_WB", "p_WB", "w_WB_B", "v_WB_B"),
    "acc": ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"),
}
_ARG = {"R_WB": "R", "p_WB": "p", "w_WB_B": "w", "v_WB_B": "v", "alpha_WB_B": "al", "a_WB_B": "a"}
_INPUTS = {"pose": ("q",), "vel": ("q", "qd"), "acc": ("q", "qd", "qdd")}
#: bump when the generated text changes shape (old cache files are then simply not used)
_GENERATOR = 4
#: configurations whose sines and cosines are computed together (one vectorized loop)
_BLOCK = 128


def cache_dir() -> Path | None:
    """Where generated kernels are written: ``$LINKWORK_CACHE_DIR``, else ``~/.cache/linkwork/compiled``.

    None (no on-disk cache: every process compiles) when it cannot be created or written."""
    base = os.environ.get("LINKWORK_CACHE_DIR")
    path = Path(base) if base else Path(os.path.expanduser("~")) / ".cache" / "linkwork" / "compiled"
    try:
        path.mkdir(parents=True, exist_ok=True)
        if not os.access(path, os.W_OK):
            return None
    except OSError:
        return None
    return path


# ------------------------------------------------------------------ generation
def _program(model: Model, level: str, snap: float):
    """(program, outputs): the straight-line program of ``level`` for all bodies, and per field its expressions."""
    m = _cg._snapped(model, snap)
    q, qd, qdd = joint_symbols(m)
    kin = kinematics(m, q, qd if level != "pose" else None, qdd if level == "acc" else None)
    fields = LEVELS[level]
    arrays = [np.asarray(getattr(kin, f), dtype=object) for f in fields]
    flat = [sympy.sympify(e) for a in arrays for e in a.flat]
    taken = {str(s) for s in (*q, *qd, *qdd)}
    program, reduced = _cg._straight_line(flat, q, taken)
    outs, k = {}, 0
    for f, a in zip(fields, arrays):
        outs[f] = (a.shape, reduced[k:k + a.size])
        k += a.size
    return (q, qd, qdd), program, outs


def _source(model: Model, level: str, snap: float) -> tuple[str, dict]:
    """The Python/Numba source of the kernel for ``level``, and statistics about it."""
    t0 = time.perf_counter()
    (q, qd, qdd), program, outs = _program(model, level, snap)
    t1 = time.perf_counter()
    pr = _cg._MathCode()
    names = {}
    taken = set(_cg._RESERVED) | {"k", "kq", "lo", "hi", "chk", "kernel"} | set(_ARG.values())
    for arr, base in ((q, "q"), (qd, "qd"), (qdd, "qdd")):
        for j, s in enumerate(arr):
            names[s] = _cg._fresh(f"{base}_{j}", taken)
    for j, (s, _) in enumerate(program):
        names[s] = _cg._fresh(f"t_{j}", taken)
    sub = {s: sympy.Symbol(n) for s, n in names.items()}
    inputs = _INPUTS[level]
    nq = model.nq
    args = list(inputs) + [_ARG[f] for f in LEVELS[level]] + ["lo", "hi"]
    ops = sum(sympy.count_ops(e) for _, e in program) + sum(sympy.count_ops(e) for _, ex in outs.values() for e in ex)
    joints = "".join(model.joint_type[i][0] for i in range(1, model.n_bodies))
    L = [f'"""Generated by linkwork.compiled (generator {_GENERATOR}): {level} of all {model.n_bodies} bodies of a '
         f'model with joints {joints} (f = fixed), nq = {nq};',
         f'{len(program)} assignments, {ops} operations.  Do not edit: regenerated from the model."""',
         "", "import math", "", "import numba", "import numpy as np", "",
         "from linkwork.fast import _SINCOS_BIG, _sincos_py", "",
         "_sincos = numba.njit(inline='always', cache=True, nogil=True, error_model='numpy')(_sincos_py)", "", "",
         "@numba.njit(cache=True, nogil=True, boundscheck=False, error_model='numpy', fastmath={'contract'})",
         f"def kernel({', '.join(args)}):",
         "    # rows 0..hi-lo of the inputs are configurations lo..hi of the results",
         "    chk = 0.0"]
    trig = {}
    rest = []
    for s, e in program:
        if isinstance(e, (sympy.sin, sympy.cos)) and e.args[0] in names:
            trig.setdefault(e.args[0], {})[type(e).__name__] = names[s]
        else:
            rest.append((s, e))
    col = {s: j for j, s in enumerate(q)}
    nt = len(trig)
    if nt:
        # sin/cos first, for a block of configurations at a time: a loop of the branch-free Cephes
        # polynomials that LLVM vectorizes (libm for the rare |angle| >= _SINCOS_BIG afterwards)
        L += [f"    X = np.empty(min({_BLOCK}, hi - lo) * {nt})", f"    S = np.empty(min({_BLOCK}, hi - lo) * {nt})",
              f"    C = np.empty(min({_BLOCK}, hi - lo) * {nt})",
              f"    for b0 in range(lo, hi, {_BLOCK}):", f"        b1 = min(hi, b0 + {_BLOCK})",
              "        for kk in range(b1 - b0):"]
        L += [f"            X[kk * {nt} + {t}] = q[b0 - lo + kk, {col[arg]}]" for t, arg in enumerate(trig)]
        L += [f"        for t in range((b1 - b0) * {nt}):", "            S[t], C[t] = _sincos(X[t])",
              f"        for t in range((b1 - b0) * {nt}):", "            if abs(X[t]) >= _SINCOS_BIG:",
              "                S[t] = math.sin(X[t])", "                C[t] = math.cos(X[t])",
              "        for k in range(b0, b1):", "            kq = k - lo", f"            tb = (k - b0) * {nt}"]
        ind = "            "
    else:
        L += ["    for k in range(lo, hi):", "        kq = k - lo"]
        ind = "        "
    readv = []
    for inp, arr in zip(inputs, (q, qd, qdd)):
        for j, s in enumerate(arr):
            L.append(f"{ind}{names[s]} = {inp}[kq, {j}]")
            readv.append(names[s])
    if readv:
        L.append(f"{ind}chk += ({' + '.join(readv)}) * 0.0")
    for t, (arg, sc) in enumerate(trig.items()):
        if "sin" in sc:
            L.append(f"{ind}{sc['sin']} = S[tb + {t}]")
        if "cos" in sc:
            L.append(f"{ind}{sc['cos']} = C[tb + {t}]")
    L += [f"{ind}{names[s]} = {pr.doprint(e.xreplace(sub))}" for s, e in rest]
    for f in LEVELS[level]:
        shape, exprs = outs[f]
        for idx, e in zip(np.ndindex(shape), exprs):
            c = int(np.ravel_multi_index(idx, shape))         # results are passed as (N, nb·9) / (N, nb·3)
            L.append(f"{ind}{_ARG[f]}[k, {c}] = {pr.doprint(sympy.sympify(e).xreplace(sub))}")
    L += ["    return chk", ""]
    # one configuration: (nq,) inputs and (nb, 3, 3) / (nb, 3) results.  Compiled only when first used
    # (CompiledKinematics._one: for the types below, then no more), as it costs about the kernel's compile again.
    nb = model.n_bodies
    outs_ = [_ARG[f] for f in LEVELS[level]]
    checks = [f"{x}.shape[0] != {nq}" for x in inputs]
    checks += [f"R.shape[0] != {nb}", "R.shape[1] != 3", "R.shape[2] != 3"] + \
        [c for a in outs_[1:] for c in (f"{a}.shape[0] != {nb}", f"{a}.shape[1] != 3")]
    call = [f"{x}.reshape((1, {nq}))" for x in inputs] + \
        [f"{a}.reshape((1, {nb * 9 if a == 'R' else nb * 3}))" for a in outs_]
    L += ["", "@numba.njit(cache=True, nogil=True, boundscheck=False, error_model='numpy')",
          f"def one({', '.join(outs_ + list(inputs))}):",
          '    """kernel for one configuration; -1.0 when a shape does not fit (nothing is written then)."""',
          f"    if {' or '.join(checks)}:", "        return -1.0",
          f"    return kernel({', '.join(call)}, 0, 1)", ""]
    t2 = time.perf_counter()
    return "\n".join(L), {"assignments": len(program), "operations": int(ops), "derive_s": t1 - t0,
                          "print_s": t2 - t1}


_LOAD_LOCK = threading.Lock()


def _load(src: str):
    """The module of ``src``: from a file under cache_dir() (Numba caches its compilation) or, failing that, exec'd."""
    digest = hashlib.sha256(src.encode()).hexdigest()[:24]
    modname = f"linkwork_compiled_{digest}"
    with _LOAD_LOCK:
        if modname in sys.modules:
            return sys.modules[modname]
        d = cache_dir()
        if d is not None:
            path = d / f"{modname}.py"
            try:
                if not path.is_file() or path.read_text(encoding="utf-8") != src:
                    fd, tmp = tempfile.mkstemp(dir=d, suffix=".tmp")
                    with os.fdopen(fd, "w", encoding="utf-8") as fh:
                        fh.write(src)
                    os.replace(tmp, path)
                spec = importlib.util.spec_from_file_location(modname, path)
                mod = importlib.util.module_from_spec(spec)
                sys.modules[modname] = mod            # before exec: Numba's cache refers to the module by name
                try:
                    spec.loader.exec_module(mod)
                except BaseException:
                    del sys.modules[modname]
                    raise
                return mod
            except OSError:
                pass
        # no usable cache directory: our own generated text (never user text), compiled in memory
        mod = type(sys)(modname)
        sys.modules[modname] = mod
        try:
            exec(compile(src.replace("cache=True", "cache=False"), f"<{modname}>", "exec"), mod.__dict__)
        except BaseException:
            del sys.modules[modname]
            raise
        return mod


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
                src, st = _source(self.model, level, self.snap)
                t0 = time.perf_counter()
                mod = _load(src)
                kern = mod.kernel
                self._ones[level] = mod.one
                nq, nb = self.model.nq, self.model.n_bodies
                z = np.zeros((1, nq))
                outs = [np.empty((1, nb * 9) if f == "R_WB" else (1, nb * 3)) for f in LEVELS[level]]
                kern(*([z] * len(_INPUTS[level])), *outs, 0, 1)          # compile (or load Numba's cache) now
                st["compile_s"] = time.perf_counter() - t0
                st["source"] = src
                self.stats[level] = st
                self._kernels[level] = kern
        return self._kernels[level]

    def source(self, level: str = "acc") -> str:
        """The generated Python/Numba source of ``level`` (a standalone module but for linkwork.fast's sin/cos)."""
        self.kernel(level)
        return self.stats[level]["source"]

    def __call__(self, q, qd=None, qdd=None, *, threads: int | None = None, chunk: int = CHUNK, out=None):
        model = self.model
        q = _joint_input(model, q, "q")
        qd = None if qd is None else _joint_input(model, qd, "qd")
        qdd = None if qdd is None else _joint_input(model, qdd, "qdd")
        if qdd is not None and qd is None:
            raise InputError("qdd was given without qd; accelerations need the joint rates too")
        if chunk is not CHUNK:
            chunk = _check_int(chunk, "chunk")
        if threads is not None:
            threads = _check_int(threads, "threads")
        level = "pose" if qd is None else ("vel" if qdd is None else "acc")
        kern = self.kernel(level)
        if out is None and q.ndim == 1 and all(x is None or x.shape == q.shape for x in (qd, qdd)):
            got = self._single(level, q, qd, qdd)     # one configuration: one buffer, the typed entry
            if got is not None:
                return got
        fields = LEVELS[level]
        nb, nq = model.n_bodies, model.nq
        batch, N, flat = _flatten(q, qd, qdd, nq)
        shapes = [(N, nb, 3, 3) if f == "R_WB" else (N, nb, 3) for f in fields]
        prev = None
        if out is not None:
            if not isinstance(out, Kinematics) or out.model is not model:
                raise InputError("out must be the result of an earlier call of this compiled model")
            if out.batch_shape != batch:
                raise InputError(f"out has batch shape {out.batch_shape}, this call {batch}")
            prev = [None if getattr(out, f) is None else getattr(out, f).reshape((-1,) + sh[1:])
                    for f, sh in zip(fields, shapes)]
        res = _out_arrays(prev, shapes, fields)
        flat = [x for x in flat if x is not None]

        rows = [r.reshape(N, r[0].size if N else 0) for r in res]   # kernel indexes (configuration, entry)

        def task(lo, hi):
            return kern(*[_contiguous_rows(x, lo, hi) for x in flat], *rows, lo, hi)

        _check_finite(model, _parallel(N, chunk, threads, task), q, qd, qdd)
        if out is not None:
            return out
        return Kinematics(model, *[_unflat(r, batch) for r in res])

    def into(self, out: Kinematics, q, qd=None, qdd=None) -> Kinematics:
        """Overwrite ``out`` — an earlier result of this object with the same batch shape — and return it.

        The lean entry for one configuration at a time (control loops, optimizers):
        no allocation, and for float64 arrays of exactly ``out``'s batch shape
        nothing but a few attribute checks before the compiled kernel; like
        Pinocchio's ``data``, the arrays of ``out`` are reused, so copy what you keep.
        ``qd``/``qdd`` may be left out only where ``out`` lacks those fields too.
        """
        views = out.__dict__.get("_lw_compiled") if type(out) is Kinematics else None
        if views is None or views[0] is not self:
            if not isinstance(out, Kinematics) or out.model is not self.model:
                raise InputError("out must be the result of an earlier call of this compiled model")
            views = (self,) + self._flat_views(out)
            object.__setattr__(out, "_lw_compiled", views)          # cached on the result itself
        _, level, shape, N, arrays, kern, one = views
        if level == "acc" and qdd is not None and qd is not None:
            xs = (q, qd, qdd)
        elif level == "vel" and qdd is None and qd is not None:
            xs = (q, qd)
        elif level == "pose" and qd is None and qdd is None:
            xs = (q,)
        else:
            raise InputError(f"out holds the {level!r} level ({', '.join(LEVELS[level])}); give exactly "
                             f"{', '.join(_INPUTS[level])}")
        if one is not None:                       # one configuration: Numba checks the types, `one` the shapes
            try:
                chk = one(*xs)
            except TypeError:                     # not float64 C-contiguous 1-D arrays: the general path
                chk = -1.0
            if chk == 0.0:
                return out
            if chk != -1.0:
                _check_finite(self.model, chk, q, qd, qdd)
        args = [x.reshape(N, shape[-1]) if type(x) is np.ndarray and x.shape == shape and x.dtype == np.float64
                and x.flags.c_contiguous else self._slow_input(x, name, shape, N)
                for x, name in zip(xs, ("q", "qd", "qdd"))]
        chk = _parallel(N, CHUNK, None, lambda lo, hi: kern(*[x[lo:hi] for x in args], *arrays, lo, hi))
        if chk != 0.0:
            _check_finite(self.model, chk, q, qd, qdd)
        return out

    def _slow_input(self, x, name, shape, N):
        x = _joint_input(self.model, x, name)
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
            _check_finite(self.model, chk, q, qd, qdd)
        return Kinematics(self.model, *views)

    def _one(self, level: str):
        """The one-configuration entry of ``level``, compiled for float64 C arrays only (other types: TypeError)."""
        fn = self._ones[level]
        if level in self._typed:
            return fn
        with self._lock:
            if not fn.signatures:
                import numba

                c1, c2, c3 = numba.float64[::1], numba.float64[:, ::1], numba.float64[:, :, ::1]
                fn.compile(tuple([c3] + [c2] * (len(LEVELS[level]) - 1) + [c1] * len(_INPUTS[level])))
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
    try:
        import numba  # noqa: F401
    except ImportError as e:
        raise ImportError("linkwork.compiled needs Numba, which is not installed: `pip install numba` "
                          "(or linkwork's `fast` extra)") from e
    try:
        ck = _COMPILED.get(model)
    except TypeError:
        ck = None
    if ck is None or ck.snap != snap:
        ck = CompiledKinematics(model, snap)
        if snap == 1e-14:
            _COMPILED[model] = ck
    return ck
