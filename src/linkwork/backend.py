"""Numeric (NumPy) and symbolic (SymPy) backends behind one array interface.

Algorithms in linkwork use NumPy array semantics only (``@``, broadcasting,
``stack``) plus the few elementwise functions below, which NumPy cannot apply to
SymPy expressions.  The symbolic backend is simply NumPy *object* arrays whose
elements are SymPy expressions, so loops, shapes and batching are identical in
both backends.  The backend is chosen once per call from the dtype of the inputs
(object dtype -> symbolic), never from their values.

>>> import numpy as np, sympy as sp
>>> sin(np.array([0.0]))
array([0.])
>>> sin(np.array([sp.Symbol('x')], dtype=object))
array([sin(x)], dtype=object)
"""

from __future__ import annotations

import functools
import numbers
import sys

import numpy as np

from .errors import InputError

__all__ = [
    "is_symbolic",
    "asarray",
    "sin",
    "cos",
    "sqrt",
    "atan2",
    "zeros",
    "eye",
    "result_dtype",
]


def _is_sympy_scalar(x) -> bool:
    """True for a SymPy object.  SymPy is never imported here: where it is not loaded, nothing is SymPy
    (so numeric work does not pay SymPy's start-up, about 0.5 s)."""
    basic = getattr(sys.modules.get("sympy"), "Basic", None)    # None too while another thread imports it
    return basic is not None and isinstance(x, basic)


def is_symbolic(*arrays) -> bool:
    """True if any argument is an object array (or a SymPy expression)."""
    for a in arrays:
        if a is None:
            continue
        if isinstance(a, np.ndarray):
            if a.dtype == object:
                return True
        elif _is_sympy_scalar(a):
            return True
    return False


def asarray(x, symbolic: bool | None = None) -> np.ndarray:
    """Convert ``x`` to an array: float/complex for numbers, object for SymPy.

    Nested lists that contain any SymPy expression become object arrays whose
    plain numbers are turned into exact SymPy numbers (so ``1`` stays ``1``,
    never ``1.0``).  ``symbolic=True`` forces an object array.  A masked array is an InputError (which
    values count is the caller's choice: ``x.filled(v)``); other ndarray subclasses (``np.matrix``) are read
    as plain arrays.
    """
    if isinstance(x, np.ma.MaskedArray):
        raise InputError("a masked array: pass plain values (x.filled(value), or x.data to use the masked ones)")
    if isinstance(x, np.ndarray) and type(x) is not np.ndarray:
        x = np.asarray(x)
    if isinstance(x, np.ndarray) and x.dtype != object and not symbolic:
        if x.dtype.kind in "biu":
            return x.astype(float)
        if x.dtype.kind not in "fc":
            raise InputError(f"expected numbers, got an array of dtype {x.dtype}")
        return x
    try:
        arr = np.asarray(x, dtype=object) if not isinstance(x, np.ndarray) else x
    except ValueError as e:  # ragged nesting
        raise InputError(f"expected a regular array of numbers: {e}") from None
    if arr.dtype != object:
        if symbolic:
            return _to_sympy(arr.astype(object))
        return arr.astype(float) if arr.dtype.kind in "biu" else arr
    if symbolic or any(_is_sympy_scalar(e) for e in arr.flat):
        return _to_sympy(arr)
    # an object array of plain numbers: make it numeric
    for e in arr.flat:
        if not isinstance(e, numbers.Number):
            raise InputError(f"expected numbers or SymPy expressions, got {e!r} ({type(e).__name__})")
    if any(isinstance(e, complex) for e in arr.flat):
        return arr.astype(complex)
    return arr.astype(float)


def _to_sympy(arr: np.ndarray) -> np.ndarray:
    import sympy
    out = np.empty(arr.shape, dtype=object)
    for idx, e in np.ndenumerate(arr):
        if isinstance(e, numbers.Number) and not isinstance(e, sympy.Basic):
            e = sympy.nsimplify(e) if isinstance(e, float) and float(e).is_integer() else sympy.sympify(e)
        out[idx] = e
    return out


@functools.lru_cache(maxsize=None)
def _sym_ufunc(name: str, nin: int):
    """SymPy's elementwise ``name`` as a NumPy object ufunc (SymPy imported on first symbolic use)."""
    import sympy
    return np.frompyfunc(getattr(sympy, name), nin, 1)


def _as_obj(x):
    return np.asarray(x, dtype=object)


def sin(x):
    """Elementwise sine for either backend."""
    if is_symbolic(x):
        return np.asarray(_sym_ufunc("sin", 1)(_as_obj(x)), dtype=object)
    return np.sin(x)


def cos(x):
    """Elementwise cosine for either backend."""
    if is_symbolic(x):
        return np.asarray(_sym_ufunc("cos", 1)(_as_obj(x)), dtype=object)
    return np.cos(x)


def sqrt(x):
    """Elementwise square root for either backend (complex-safe for numbers)."""
    if is_symbolic(x):
        return np.asarray(_sym_ufunc("sqrt", 1)(_as_obj(x)), dtype=object)
    return np.sqrt(x)


def atan2(y, x):
    """Elementwise two-argument arctangent for either backend."""
    if is_symbolic(y, x):
        return np.asarray(_sym_ufunc("atan2", 2)(_as_obj(y), _as_obj(x)), dtype=object)
    return np.arctan2(y, x)


def result_dtype(*arrays):
    """The dtype of a result computed from ``arrays``: object, complex or float."""
    if is_symbolic(*arrays):
        return object
    if any(a is not None and np.iscomplexobj(a) for a in arrays):
        return complex
    return float


def zeros(shape, dtype) -> np.ndarray:
    """Zeros of ``dtype``; for object arrays the zeros are SymPy's exact 0."""
    if dtype == object:
        import sympy
        out = np.empty(shape, dtype=object)
        out.fill(sympy.S.Zero)
        return out
    return np.zeros(shape, dtype=dtype)


def eye(n: int, dtype) -> np.ndarray:
    """Identity of ``dtype``; exact SymPy 0/1 for object arrays."""
    out = zeros((n, n), dtype)
    one = 1
    if dtype == object:
        import sympy
        one = sympy.S.One
    for i in range(n):
        out[i, i] = one
    return out
