"""The SymPy → code printers: one set, used by every code generator of linkwork.

Three printers, each SymPy's own with floats printed by ``repr`` (exact to the
last bit, so generated code computes with the model's very constants):

=================  ===============================================  ===========================================
``NumpyCode``      NumPy expressions (``numpy.sin(x)``, ``1/x``)     ``codegen`` NumPy source, ``symbolic.lambdify``
``MathCode``       scalar Python/Numba (``math.sin(x)``)              ``codegen`` Numba source, the generic kernel,
                                                                     the kernels generated per model
``CCode``          C99 (``sin(x)``, π as a double)                   ``codegen`` C source
=================  ===============================================  ===========================================

plus the naming rules of generated code: :data:`RESERVED` (identifiers the
generated Python and C use themselves, keywords and C math functions) and
:func:`fresh` (a name not yet taken).  Only SymPy trees that linkwork built are
printed; no user text ever reaches generated code except as a checked identifier.

>>> import sympy
>>> x, y = sympy.symbols("x y")
>>> MathCode().doprint(sympy.sin(x) * y + 0.1), NumpyCode().doprint(1 / x), CCode().doprint(sympy.pi * x)
('y*math.sin(x) + 0.1', '1/x', '3.141592653589793*x')
"""

from __future__ import annotations

import keyword
import math

from sympy.printing.c import C99CodePrinter
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["NumpyCode", "MathCode", "CCode", "RESERVED", "fresh"]

#: identifiers generated code never gives to a symbol: Python and C keywords, the names the generated
#: Python and C use themselves, and C math functions
RESERVED = frozenset(keyword.kwlist) | {
    "q", "qd", "qdd", "param", "out", "n", "i", "batch", "dtype", "numpy", "math", "numba", "Error",
    "range", "float", "int", "len", "tuple", "auto", "break", "case", "char", "const", "continue",
    "default", "do", "double", "enum", "extern", "goto", "long", "register", "restrict", "short",
    "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void", "volatile",
    "inline", "sin", "cos", "tan", "sqrt", "pow", "exp", "log", "fabs", "atan2", "abs", "M_PI", "main",
}


def fresh(name: str, taken: set) -> str:
    """``name``, or ``name_1``, ``name_2`` … — the first not in ``taken`` (which it is then added to).

    >>> taken = {"t"}
    >>> fresh("t", taken), fresh("t", taken), sorted(taken)
    ('t_1', 't_2', ['t', 't_1', 't_2'])
    """
    out = name
    k = 1
    while out in taken:
        out = f"{name}_{k}"
        k += 1
    taken.add(out)
    return out


class NumpyCode(NumPyPrinter):
    """NumPy expressions, module-qualified (``numpy.cos``); floats exact; 1/x rather than x**(-1.0)."""

    def __init__(self, settings=None):
        super().__init__({"fully_qualified_modules": True, "allow_unknown_functions": False, **(settings or {})})

    def _print_Float(self, e):
        return repr(float(e))

    def _print_Pow(self, expr, rational=False):
        return self._hprint_Pow(expr, rational=rational, sqrt="numpy.sqrt")


class MathCode(PythonCodePrinter):
    """Scalar Python (``math.sin``) — what a Numba kernel compiles; floats exact."""

    def __init__(self, settings=None):
        super().__init__({"fully_qualified_modules": True, "allow_unknown_functions": False, **(settings or {})})

    def _print_Float(self, e):
        return repr(float(e))


class CCode(C99CodePrinter):
    """C99; floats exact, π printed as its double."""

    def _print_Float(self, e):
        return repr(float(e))

    def _print_Pi(self, e):
        return repr(math.pi)
