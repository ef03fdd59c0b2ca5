"""One homotopy's evaluation as generated straight-line code: the structural part of the compiled tracker.

:mod:`linkwork.homotopy.compiled` evaluates H, H_X and H_t of any homotopy from index tables (which
coefficient entry times which monomial value makes which output), so one kernel serves every system.  For
many paths of one system the tables' indirection is most of an evaluation's time; this module writes the
same sums for *one* system's structure as straight-line code,

    v_z = X₀^p x^E[t],   ∂v_z/∂X₀ = p X₀^(p−1) x^E[t],   ∂v_z/∂x_j = X₀^p E[t, j] x^(E[t] − e_j),
    H_i = Σ_e c_e v_z(e),   (H_X)_ij = Σ_e c_e ∂v_z(e)/∂X_j,   (H_t)_i = Σ_e ċ_e v_z(e),

the last row the patch a · X − 1 — from the kernel's own tables (:func:`structural_source`), so it is the
generic evaluation with the indices resolved, not a second formula.  The text names no user symbol; it is
compiled as a Numba ``cfunc`` of :data:`SIGNATURE` (a first-class function the generic kernel calls) and
cached like the generated kinematics kernels (:func:`~linkwork.engines.generated_source.load_source`: the
file is regenerated and compared on every use, Numba's cache files are authenticated).  The coefficients
c(t) and ċ(t) stay in the generic kernel.

:func:`structural_function` returns it for a homotopy when :func:`worth_generating` says so: a program
short enough to compile (≈ 16 s for the Stewart–Gough SS form's 730 products, ≈ 90 s for the 6-UPS
form's 3,812 written in functions of at most 800: values, then rows; once per structure), in a batch large
enough to pay for that compilation, or once a thousand paths of it have been evaluated in this process (in any number of
batches) when it is compiled (it is then loaded from the cache in well under a second; loaded, it serves
every batch — a loop of one-instance solves too).  The gain is in the tracking: the SS form's 40-path
batches evaluate in 0.64–0.9 µs instead of ≈ 2 µs, the 6-UPS form's in 4.8 instead of 10.0 µs (2 threads;
``benchmarks/bench_homotopy_generated.py``, ``benchmarks/bench_modes_large.py``).  Compiled with
``fastmath={'contract'}`` (fused multiply-adds, each rounded once: 0.81–0.88 → 0.64 µs for the SS form).

>>> import numpy as np
>>> from linkwork.homotopy.system import PolySystem
>>> from linkwork.homotopy.compiled import total_degree_homotopy
>>> hom = total_degree_homotopy(PolySystem(np.array([[2], [0]]), np.array([[1.0, -4.0]])), 1.0, np.ones(2))
>>> src = structural_source(hom.arrays)
>>> "def structural(X, c, ct, patch, H, HX, Ht):" in src, program_size(hom.arrays) > 0
(True, True)
"""

from __future__ import annotations

import hashlib
import re

import numpy as np

__all__ = ["structural_source", "structural_function", "program_size", "worth_generating", "is_compiled",
           "signature", "SIGNATURE_TEXT", "RANKS", "WARM_MIN_PATHS", "GENERATE_MIN_PATHS", "GENERATE_MAX_PRODUCTS",
           "CHUNK_PRODUCTS"]

#: the arguments' ranks (X, c, ct, patch, H, HX, Ht: contiguous complex128 arrays)
RANKS = (1, 1, 1, 1, 1, 2, 1)
#: the generated function's Numba signature as written in its text (:func:`signature` builds the same type)
SIGNATURE_TEXT = "types.void(" + ", ".join("types.complex128[:, ::1]" if r == 2 else "types.complex128[::1]"
                                           for r in RANKS) + ")"


def signature():
    """The Numba signature of the structural functions (the kernels' first-class function type)."""
    from numba import types
    return types.void(*(types.complex128[:, ::1] if r == 2 else types.complex128[::1] for r in RANKS))

#: a batch of this many paths per thousand products (and at least this many) compiles the structure's function
#: when it is not compiled yet (≈ 16 s for the Stewart–Gough SS form's 730 products, ≈ 90 s for the 6-UPS
#: form's 3,812: 76,000 paths, ≈ 2,000 instances; once: later processes load it from the cache)
GENERATE_MIN_PATHS = 20000
#: once this process has evaluated this many paths of a structure compiled on disk, it loads the function
#: (for fewer, loading costs more than it saves; once loaded, every batch uses it)
WARM_MIN_PATHS = 1000
#: a structure with more products than this keeps the table-driven evaluation (its compilation would take
#: minutes even in functions of rows: :data:`CHUNK_PRODUCTS`)
GENERATE_MAX_PRODUCTS = 6000
#: bump when the generated text changes meaning (the text is compared anyway; this names the generator)
GENERATOR = 2


def program_size(hd) -> int:
    """The number of coefficient × value products of the structure (H, H_X and H_t together)."""
    return int(len(hd[28]) + len(hd[33]) + len(np.unique(hd[22])))


def worth_generating(hd, n_paths: int) -> bool:
    """Whether a batch of ``n_paths`` paths on structure ``hd`` gets the generated evaluation: a structure of
    at most GENERATE_MAX_PRODUCTS products, once its function is loaded in this process (any batch), or in a
    batch of GENERATE_MIN_PATHS paths per thousand products (at least GENERATE_MIN_PATHS), or once this
    process has evaluated WARM_MIN_PATHS paths of it (in one batch or many: a loop of one-instance solves too)
    and it is compiled on disk (:func:`is_compiled`: a marker written after its first compilation)."""
    if program_size(hd) > GENERATE_MAX_PRODUCTS:
        return False
    key = _structure_key(hd)
    if key in _FUNCTIONS:
        return True
    _SEEN[key] = _SEEN.get(key, 0) + n_paths
    if n_paths >= GENERATE_MIN_PATHS * max(1.0, program_size(hd) / 1000):
        return True
    return _SEEN[key] >= WARM_MIN_PATHS and is_compiled(hd)


#: paths evaluated per structure in this process (worth_generating)
_SEEN: dict = {}


def is_compiled(hd) -> bool:
    """Whether the structure's function, as this version writes it, is compiled in the cache (its marker)."""
    marker = _marker(hd)
    return marker is not None and marker.exists()


def _marker(hd, source: str | None = None):
    """``cache_dir()/homotopy/straight-<h>.compiled``, h the SHA-256 of the structure's text (so that a marker
    never speaks for another text: a generator's change, or CHUNK_PRODUCTS), or None without a cache directory;
    the text made here once per structure unless ``source`` (the caller's, already made) is given."""
    from ..engines.generated_source import cache_dir
    base = cache_dir()
    if base is None:
        return None
    key = (_structure_key(hd), CHUNK_PRODUCTS)
    if key not in _TEXTS:
        _TEXTS[key] = hashlib.sha256((structural_source(hd) if source is None else source).encode()).hexdigest()
    return base / "homotopy" / f"straight-{_TEXTS[key][:40]}.compiled"


_TEXTS: dict = {}


def _power(name: str, e: int) -> str | None:
    return None if e == 0 else (name if e == 1 else f"{name}_{e}")


def _product(factors, scale: int = 1) -> str:
    fs = [f for f in factors if f is not None]
    if scale != 1:
        fs.insert(0, f"{float(scale)!r}")
    return " * ".join(fs) if fs else "(1.0 + 0.0j)"


def _sum(terms) -> str:
    terms = list(terms)
    return " + ".join(terms) if terms else "0.0j"


def _value_lines(hd) -> tuple[list, dict]:
    """Lines computing the value vector of the tables (v of ``compiled._row_programs``) and its names."""
    E, ep, mptr, mvar, mexp, zp, zt, zptr = hd[0], hd[1], hd[17], hd[18], hd[19], hd[24], hd[25], hd[26]
    T, n = E.shape
    Z = len(zp)
    lines = []
    for j in range(n):
        lines.append(f"    x{j} = X[{j + 1}]")
        for e in range(2, int(E[:, j].max(initial=0)) + 1):
            lines.append(f"    x{j}_{e} = {_power(f'x{j}', e - 1)} * x{j}")
    lines.append("    z = X[0]")
    for e in range(2, int(ep.max(initial=0)) + 1):
        lines.append(f"    z_{e} = {_power('z', e - 1)} * z")
    names = {}
    for k in range(Z):
        tt, p = int(zt[k]), int(zp[k])
        vs = [(int(mvar[q]), int(mexp[q])) for q in range(mptr[tt], mptr[tt + 1])]
        names[k] = f"v{k}"
        lines.append(f"    v{k} = {_product([_power('z', p)] + [_power(f'x{v}', e) for v, e in vs])}")
        if p > 0:
            names[Z + k] = f"v{Z + k}"
            lines.append(f"    v{Z + k} = {_product([_power('z', p - 1)] + [_power(f'x{v}', e) for v, e in vs], p)}")
        for r, (v, e) in enumerate(vs):
            idx = 2 * Z + int(zptr[k]) + r
            names[idx] = f"v{idx}"
            rest = [_power(f"x{v2}", e2) for r2, (v2, e2) in enumerate(vs) if r2 != r]
            lines.append(f"    v{idx} = {_product([_power('z', p), _power(f'x{v}', e - 1)] + rest, e)}")
    return lines, names


def structural_source(hd) -> str:
    """The module text of one structure's ``structural(X, c, ct, patch, H, HX, Ht)`` (a Numba cfunc):
    H, every entry of H_X (structural zeros written as zeros: the tracker's solve overwrites H_X) and H_t
    from the coefficient entries c, their t-derivatives ct (zero where they do not vary) and the patch.
    A structure of more than CHUNK_PRODUCTS products is written as functions of at most about CHUNK_PRODUCTS
    each, which ``structural`` calls in turn: ``values_k`` compute the value vector into an array w (each
    value once), ``rows_k`` consecutive equation rows from it — LLVM's time grows faster than a function's
    length (the 6-UPS Stewart form's 3,812 products in one function had not compiled after 7 minutes)."""
    n = hd[0].shape[1]
    values, v = _value_lines(hd)
    rows = _row_lines(hd, v)
    patch = [f"    H[{n}] = {_sum(f'patch[{j}] * X[{j}]' for j in range(n + 1))} - 1.0"]
    patch += [f"    HX[{n}, {j}] = patch[{j}]" for j in range(n + 1)] + [f"    Ht[{n}] = 0.0j"]
    head = [f'"""linkwork generated homotopy evaluation (generator {GENERATOR}); do not edit."""', "import numba",
            "from numba import types", "", ""]
    cfunc = (f"@numba.cfunc({SIGNATURE_TEXT}, cache=True, nopython=True, boundscheck=False, error_model='numpy', "
             "fastmath={'contract'})")
    if program_size(hd) <= CHUNK_PRODUCTS:
        body = values + [line for r in rows for line in r]
        return "\n".join(head + [cfunc, "def structural(X, c, ct, patch, H, HX, Ht):"] + body + patch) + "\n"
    text = head[:2] + ["import numpy as np"] + head[2:]
    njit = "@numba.njit(cache=True, boundscheck=False, error_model='numpy', fastmath={'contract'})"
    powers = [line for line in values if not line.lstrip().startswith("v")]
    calls = [f"    w = np.empty({max(v, default=-1) + 1}, dtype=np.complex128)"]
    for k, group in enumerate(_chunks([[line] for line in values if line.lstrip().startswith("v")])):
        text += [njit, f"def values_{k}(X, w):"] + powers + [_stored(r[0]) for r in group] + ["", ""]
        calls.append(f"    values_{k}(X, w)")
    for k, group in enumerate(_chunks(rows)):
        text += [njit, f"def rows_{k}(c, ct, H, HX, Ht, w):"] + [_stored(line) for r in group for line in r] + ["", ""]
        calls.append(f"    rows_{k}(c, ct, H, HX, Ht, w)")
    return "\n".join(text + [cfunc, "def structural(X, c, ct, patch, H, HX, Ht):"] + calls + patch) + "\n"


def _stored(line: str) -> str:
    """A line with its values v<k> read from (and, on the left, written to) the value array w[k]."""
    return _NAME.sub(lambda m: f"w[{m.group(0)[1:]}]", line)


#: a structure with more products than this is written in functions of rows (:func:`structural_source`)
CHUNK_PRODUCTS = 800
_NAME = re.compile(r"\bv\d+\b")


def _row_lines(hd, v) -> list:
    """Per equation row i < n: the lines of H_i, of row i of H_X and of (H_t)_i."""
    ei, ve, ez, hptr, hc, hs, jptr, jr, jj, jc, js = (hd[i] for i in (2, 22, 23, 27, 28, 29, 30, 31, 32, 33, 34))
    n = hd[0].shape[1]
    filled = {}
    for k in range(len(jr)):
        filled[(int(jr[k]), int(jj[k]))] = _sum(f"c[{jc[q]}] * {v[int(js[q])]}" for q in range(jptr[k], jptr[k + 1]))
    varying = sorted(set(int(e) for e in ve))
    rows = []
    for i in range(n):
        r = [f"    H[{i}] = {_sum(f'c[{hc[q]}] * {v[int(hs[q])]}' for q in range(hptr[i], hptr[i + 1]))}"]
        r += [f"    HX[{i}, {j}] = {filled.get((i, j), '0.0j')}" for j in range(n + 1)]
        r.append(f"    Ht[{i}] = {_sum(f'ct[{e}] * {v[int(ez[e])]}' for e in varying if ei[e] == i)}")
        rows.append(r)
    return rows


def _chunks(rows) -> list:
    """Consecutive rows grouped so that each group has at most about CHUNK_PRODUCTS products."""
    groups, size = [[]], 0
    for r in rows:
        m = sum(line.count(" * ") for line in r)
        if groups[-1] and size + m > CHUNK_PRODUCTS:
            groups.append([])
            size = 0
        groups[-1].append(r)
        size += m
    return groups


_FUNCTIONS: dict = {}


def structural_function(hd):
    """The compiled ``structural`` cfunc of structure ``hd`` (made once per process and structure; the
    module through :func:`~linkwork.engines.generated_source.load_source`)."""
    from ..engines.generated_source import load_source

    key = _structure_key(hd)
    fn = _FUNCTIONS.get(key)
    if fn is None:
        source = structural_source(hd)
        fn = _FUNCTIONS[key] = load_source(source).structural
        marker = _marker(hd, source)
        if marker is not None:
            try:
                marker.parent.mkdir(exist_ok=True)
                marker.touch()
            except OSError:
                pass
    return fn


def _structure_key(hd) -> str:
    """SHA-256 of the tables the text is made from (the same key, the same text); remembered for the last
    64 table tuples (each held, so that its id is not reused: a kernel call asks 3–6 times per solve)."""
    seen = _KEYS.get(id(hd))
    if seen is not None and seen[0] is hd:
        return seen[1]
    h = hashlib.sha256(f"straight-line-{GENERATOR}".encode())
    for i in _STRUCTURE:
        a = np.ascontiguousarray(hd[i])
        h.update(f"{i}{a.dtype.str}{a.shape}".encode() + a.tobytes())
    key = h.hexdigest()
    if len(_KEYS) >= 64:
        _KEYS.pop(next(iter(_KEYS)))
    _KEYS[id(hd)] = (hd, key)
    return key


_KEYS: dict = {}


#: the entries of the kernel's tables that the text depends on (exponents, entries, value and row programs)
_STRUCTURE = (0, 1, 2, 17, 18, 19, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34)
