"""The source of a kernel generated for one model, and the on-disk cache that keeps it.

For one numeric model and one level (poses; + velocities; + classical accelerations):

1. the model's own recursion, :func:`linkwork.kinematics.kinematics`, is run on the SymPy
   joint symbols (:func:`linkwork.symbolic.joint_symbols`) — the same code that computes the
   numbers, so there is one source of truth for the formulas;
2. model constants within ``snap`` (1e-14) of zero become exact zeros
   (:func:`~linkwork.engines.programs.snapped_model`), so products with them, and with the
   exact ones of aligned axes, disappear from the program;
3. the sines/cosines of the joint angles are named and ``sympy.cse`` over the poses,
   velocities and accelerations of *all* bodies recovers the recursion's intermediate
   quantities once each (:func:`~linkwork.engines.programs.straight_line`);
4. the program is printed (:class:`linkwork.printers.MathCode`) as the body of a Numba loop over
   configurations that writes the :class:`~linkwork.kinematics.Kinematics` arrays (passed as
   (N, entries) rows, so each store has a constant offset), with the Cephes sin/cos of
   :mod:`linkwork.engines.sincos` computed first for blocks of :data:`BLOCK` configurations
   (one loop LLVM vectorizes; libm beyond 1e8), and fused multiply-adds.

The text holds no user text (no body or coordinate name), is written under :func:`cache_dir`
so that Numba's on-disk cache makes later processes skip the compilation, and is regenerated
and compared on every use, never trusted from the disk (:func:`load_source`).

>>> import linkwork as lw
>>> src, stats = kernel_source(lw.mechanisms.planar_3r(1.0, 1.0, 1.0), "vel", 1e-14)
>>> "def kernel(q, qd, R_WB, p_WB, w_WB_B, v_WB_B, lo, hi):" in src, stats["assignments"] > 0
(True, True)
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path

import numpy as np

from ..kinematics import kinematics
from ..model import Model
from ..numba_cache import install as install_cache_root
# SymPy, the printers and the programs are imported by the functions that generate code (start-up)

__all__ = ["LEVELS", "LEVEL_INPUTS", "GENERATOR", "BLOCK", "cache_dir", "kernel_source", "load_source"]

#: level -> the Kinematics fields it fills (also the names of the kernel's result arguments)
LEVELS = {
    "pose": ("R_WB", "p_WB"),
    "vel": ("R_WB", "p_WB", "w_WB_B", "v_WB_B"),
    "acc": ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"),
}
#: level -> the joint-space inputs it reads
LEVEL_INPUTS = {"pose": ("q",), "vel": ("q", "qd"), "acc": ("q", "qd", "qdd")}
#: bump when the generated text changes shape (old cache files are then simply not used)
GENERATOR = 5
#: configurations whose sines and cosines are computed together (one vectorized loop)
BLOCK = 128
_OPTS = "cache=True, nogil=True, boundscheck=False, error_model='numpy'"


def cache_dir() -> Path | None:
    """Where generated kernels are written: ``$LINKWORK_CACHE_DIR``, else ``~/.cache/linkwork/compiled``
    (made with mode 0700).

    None (no on-disk cache: every process compiles) when it cannot be created or written, or when it is not
    private to the user — owned by another user, or writable by group or others (one warning): a directory
    others can write is not where code we run may be kept.  Its Numba cache files are authenticated
    (:mod:`linkwork.numba_cache`)."""
    base = os.environ.get("LINKWORK_CACHE_DIR")
    path = Path(base) if base else Path(os.path.expanduser("~")) / ".cache" / "linkwork" / "compiled"
    try:
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
        if not os.access(path, os.W_OK):
            return None
        st = path.stat()
    except OSError:
        return None
    if st.st_mode & 0o022 or (hasattr(os, "getuid") and st.st_uid != os.getuid()):
        if str(path) not in _UNSAFE:
            _UNSAFE.add(str(path))
            warnings.warn(f"linkwork: not using the kernel cache {path}: it is writable by others or not yours "
                          f"(mode {st.st_mode & 0o777:o}); kernels are compiled in memory", stacklevel=2)
        return None
    install_cache_root(path)
    return path


_UNSAFE: set = set()


# ------------------------------------------------------------------ the program
def _program(model: Model, level: str, snap: float):
    """((q, qd, qdd), program, outputs): the straight-line program of ``level`` for all bodies, and per
    field (its shape, its expressions in the program's symbols)."""
    import sympy

    from ..symbolic import joint_symbols
    from .programs import snapped_model, straight_line
    m = snapped_model(model, snap)
    q, qd, qdd = joint_symbols(m)
    kin = kinematics(m, q, qd if level != "pose" else None, qdd if level == "acc" else None)
    fields = LEVELS[level]
    arrays = [np.asarray(getattr(kin, f), dtype=object) for f in fields]
    flat = [sympy.sympify(e) for a in arrays for e in a.flat]
    taken = {str(s) for s in (*q, *qd, *qdd)}
    program, reduced = straight_line(flat, q, taken)
    outs, k = {}, 0
    for f, a in zip(fields, arrays):
        outs[f] = (a.shape, reduced[k:k + a.size])
        k += a.size
    return (q, qd, qdd), program, outs


def _code_names(syms, program) -> dict:
    """Symbol -> identifier in the kernel: q_0 …, qd_0 …, qdd_0 …, t_0 … (no user text)."""
    from ..printers import RESERVED, fresh
    taken = set(RESERVED) | {"k", "kq", "lo", "hi", "chk", "kernel", "one", "tb", "X", "S", "C"} \
        | {f for fs in LEVELS.values() for f in fs}
    names = {}
    for arr, base in zip(syms, ("q", "qd", "qdd")):
        for j, s in enumerate(arr):
            names[s] = fresh(f"{base}_{j}", taken)
    for j, (s, _) in enumerate(program):
        names[s] = fresh(f"t_{j}", taken)
    return names


def _trig_block(trig: dict, col: dict) -> list:
    """The loop head: sin/cos of the angles for a block of configurations at a time (then libm for the rare
    |angle| ≥ SINCOS_BIG), then the configurations of the block."""
    nt = len(trig)
    L = [f"    X = np.empty(min({BLOCK}, hi - lo) * {nt})", f"    S = np.empty(min({BLOCK}, hi - lo) * {nt})",
         f"    C = np.empty(min({BLOCK}, hi - lo) * {nt})",
         f"    for b0 in range(lo, hi, {BLOCK}):", f"        b1 = min(hi, b0 + {BLOCK})",
         "        for kk in range(b1 - b0):"]
    L += [f"            X[kk * {nt} + {t}] = q[b0 - lo + kk, {col[arg]}]" for t, arg in enumerate(trig)]
    L += [f"        for t in range((b1 - b0) * {nt}):", "            S[t], C[t] = sincos(X[t])",
          f"        for t in range((b1 - b0) * {nt}):", "            if abs(X[t]) >= SINCOS_BIG:",
          "                S[t] = math.sin(X[t])", "                C[t] = math.cos(X[t])",
          "        for k in range(b0, b1):", "            kq = k - lo", f"            tb = (k - b0) * {nt}"]
    return L


def _kernel_lines(level: str, syms, program, outs, names) -> list:
    """``def kernel(inputs…, results…, lo, hi)``: configurations lo … hi − 1, returning the finite check."""
    import sympy

    from ..printers import MathCode
    pr = MathCode()
    sub = {s: sympy.Symbol(n) for s, n in names.items()}
    inputs = LEVEL_INPUTS[level]
    L = [f"@numba.njit({_OPTS}, fastmath={{'contract'}})",
         f"def kernel({', '.join(list(inputs) + list(LEVELS[level]) + ['lo', 'hi'])}):",
         "    # rows 0..hi-lo of the inputs are configurations lo..hi of the results", "    chk = 0.0"]
    trig, rest, angles = {}, [], set(syms[0])
    for s, e in program:                       # sin/cos of a coordinate (not of a coupled joint's m q + o)
        if isinstance(e, (sympy.sin, sympy.cos)) and e.args[0] in angles:
            trig.setdefault(e.args[0], {})[type(e).__name__] = names[s]
        else:
            rest.append((s, e))
    if trig:
        L += _trig_block(trig, {s: j for j, s in enumerate(syms[0])})
        ind = " " * 12
    else:
        L += ["    for k in range(lo, hi):", "        kq = k - lo"]
        ind = " " * 8
    readv = []
    for inp, arr in zip(inputs, syms):
        for j, s in enumerate(arr):
            L.append(f"{ind}{names[s]} = {inp}[kq, {j}]")
            readv.append(names[s])
    if readv:
        L.append(f"{ind}chk += ({' + '.join(readv)}) * 0.0")
    for t, sc in enumerate(trig.values()):
        L += [f"{ind}{sc[f]} = {a}[tb + {t}]" for f, a in (("sin", "S"), ("cos", "C")) if f in sc]
    L += [f"{ind}{names[s]} = {pr.doprint(e.xreplace(sub))}" for s, e in rest]
    for f in LEVELS[level]:
        shape, exprs = outs[f]
        for idx, e in zip(np.ndindex(shape), exprs):
            c = int(np.ravel_multi_index(idx, shape))         # results are passed as (N, nb·9) / (N, nb·3)
            L.append(f"{ind}{f}[k, {c}] = {pr.doprint(sympy.sympify(e).xreplace(sub))}")
    return L + ["    return chk", ""]


def _one_lines(level: str, nb: int, nq: int) -> list:
    """``def one(results…, inputs…)``: the kernel for one configuration ((nq,) inputs, (nb, 3[, 3]) results);
    -1.0 when a shape does not fit (nothing is written then).  Compiled only when first used, for float64
    C arrays only (it costs about the kernel's compile again)."""
    inputs, fields = LEVEL_INPUTS[level], LEVELS[level]
    checks = [f"{x}.shape[0] != {nq}" for x in inputs]
    checks += [f"R_WB.shape[0] != {nb}", "R_WB.shape[1] != 3", "R_WB.shape[2] != 3"] + \
        [c for a in fields[1:] for c in (f"{a}.shape[0] != {nb}", f"{a}.shape[1] != 3")]
    call = [f"{x}.reshape((1, {nq}))" for x in inputs] + \
        [f"{a}.reshape((1, {nb * 9 if a == 'R_WB' else nb * 3}))" for a in fields]
    return ["", f"@numba.njit({_OPTS})", f"def one({', '.join(list(fields) + list(inputs))}):",
            '    """kernel for one configuration; -1.0 when a shape does not fit (nothing is written then)."""',
            f"    if {' or '.join(checks)}:", "        return -1.0", f"    return kernel({', '.join(call)}, 0, 1)", ""]


def kernel_source(model: Model, level: str, snap: float) -> tuple[str, dict]:
    """The Python/Numba source of the kernel of ``model`` for ``level``, and statistics about it
    (assignments, operations, seconds deriving and printing)."""
    import sympy
    t0 = time.perf_counter()
    syms, program, outs = _program(model, level, snap)
    t1 = time.perf_counter()
    names = _code_names(syms, program)
    ops = sum(sympy.count_ops(e) for _, e in program) + sum(sympy.count_ops(e) for _, ex in outs.values() for e in ex)
    joints = "".join(model.joint_type[i][0] for i in range(1, model.n_bodies))
    L = [f'"""Generated by linkwork.engines.generated_source (generator {GENERATOR}): {level} of all '
         f'{model.n_bodies} bodies of a model with joints {joints} (f = fixed), nq = {model.nq};',
         f'{len(program)} assignments, {ops} operations.  Do not edit: regenerated from the model."""',
         "", "import math", "", "import numba", "import numpy as np", "",
         "from linkwork.engines.sincos import SINCOS_BIG, sincos_py", "",
         f"sincos = numba.njit(inline='always', {_OPTS})(sincos_py)", "", ""]
    L += _kernel_lines(level, syms, program, outs, names) + _one_lines(level, model.n_bodies, model.nq)
    t2 = time.perf_counter()
    return "\n".join(L), {"assignments": len(program), "operations": int(ops), "derive_s": t1 - t0,
                          "print_s": t2 - t1}


# ------------------------------------------------------------------ loading
_LOAD_LOCK = threading.Lock()


def _exec_in_memory(src: str, modname: str):
    """No usable cache directory: our own generated text (never user text), compiled in memory."""
    mod = type(sys)(modname)
    sys.modules[modname] = mod
    try:
        exec(compile(src.replace("cache=True", "cache=False"), f"<{modname}>", "exec"), mod.__dict__)
    except BaseException:
        del sys.modules[modname]
        raise
    return mod


def load_source(src: str):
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
        return _exec_in_memory(src, modname)
