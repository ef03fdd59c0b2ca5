"""Symbolic results at the boundary: joint symbols, simplification, display, lambdify.

The algorithms themselves never simplify: run :func:`linkwork.kinematics` with
the symbols of :func:`joint_symbols` and it returns NumPy object arrays of raw
SymPy expressions from the very code that does the numbers.  This module is
what one does with such arrays afterwards:

==================  ==========================================================
``joint_symbols``   q, q̇, q̈ symbols named after ``model.q_names`` (θ₁, θ̇₁, θ̈₁)
``simplify``        exact trigonometric simplification, collected on the rates
``compact``         the slides' notation s₁₂ = sin(θ₁+θ₂), c₁₂₃ (display only)
``tidy``            rounding litter dropped (cos(π/2) = 6.1e-17 → 0), whole floats as integers
``latex``           LaTeX; vectors and matrices as ``pmatrix``
``to_text``         one-line terminal text (Unicode θ̇₁, s₁₂ or plain ASCII)
``lambdify``        a NumPy function of the symbols that broadcasts over batches
==================  ==========================================================

Only SymPy objects (and plain numbers) are accepted; text is never parsed.

>>> import linkwork as lw
>>> m = lw.mechanisms.planar_3r()
>>> q, qd, qdd = joint_symbols(m)
>>> kin = lw.kinematics(m, q, qd, qdd)
>>> compact(kin.v_WB_B[2], q)                 # ²V₂ on the slide: (l₁s₂θ̇₁, l₁c₂θ̇₁, 0)
array([l1*s2*thetadot1, c2*l1*thetadot1, 0], dtype=object)
>>> print(to_text(compact(kin.v_WB_B[2], q)))
(l₁s₂θ̇₁, l₁c₂θ̇₁, 0)
"""

from __future__ import annotations

import numbers
import re
from typing import Sequence

import numpy as np
import sympy
from sympy.core.function import AppliedUndef
from sympy.printing.pretty.pretty_symbology import pretty_symbol, pretty_use_unicode
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.str import StrPrinter
from sympy.simplify.fu import TR8

from .errors import InputError, ModelError
from .model import Model
from .printers import NumpyCode

__all__ = ["joint_symbols", "rate_names", "simplify", "compact", "tidy", "latex", "show", "to_text", "lambdify"]


# -------------------------------------------------------------------------- tidy
#: :func:`tidy`'s tolerance, relative to max(1, the largest |float| in the expression)
TIDY_RTOL = 1e-12


def _tidy_scalar(e):
    if not isinstance(e, sympy.Basic):
        return e
    floats = e.atoms(sympy.Float)
    if not floats:
        return e
    tol = TIDY_RTOL * max(1.0, max(abs(float(f)) for f in floats))
    rep = {}
    for f in floats:
        v = float(f)
        if abs(v) < tol:
            rep[f] = sympy.Integer(0)
        elif abs(v - round(v)) < TIDY_RTOL * max(1.0, abs(v)):
            rep[f] = sympy.Integer(round(v))
    return e.xreplace(rep) if rep else e


def tidy(x):
    """For display: floating-point litter dropped and whole floats (1.0) written as integers.

    A float constant smaller than :data:`TIDY_RTOL` × max(1, the expression's largest float) is
    rounding (cos(π/2) = 6.1e-17 in a DH twist, and its products with lengths): it becomes 0, in
    metres or millimetres alike.  :func:`latex`, :func:`to_text` and :func:`compact` tidy what they
    are given; to compute with the exact floats, do not tidy.

    >>> l = sympy.Symbol("l")
    >>> tidy(1.0 * l + 5.5e-17 * l**2 + 0.25)
    l + 0.25
    >>> tidy(250.0 * l + 5.5e-14 * l**2)                 # millimetres: the same litter, scaled
    250*l
    """
    return _map(_tidy_scalar, x)


# --------------------------------------------------------------------------- symbols
_NAME_RE = re.compile(r"^(?P<base>.*?)(?P<digits>\d*)(?P<rest>[_^].*)?$", re.S)


def rate_names(name: str) -> tuple[str, str]:
    """Names of the rate and acceleration symbols of the coordinate ``name``.

    SymPy's printers read a trailing ``dot``/``ddot`` on the letters of a name as
    an accent, and trailing digits (or ``_…``) as a subscript, so the modifier is
    put between the letters and the subscript:

    >>> rate_names("theta1"), rate_names("q3"), rate_names("x"), rate_names("leg_2")
    (('thetadot1', 'thetaddot1'), ('qdot3', 'qddot3'), ('xdot', 'xddot'), ('legdot_2', 'legddot_2'))
    """
    m = _NAME_RE.match(name)
    base, digits, rest = m.group("base"), m.group("digits"), m.group("rest") or ""
    if not base:                      # nothing to put an accent on ('_1', '12'): append
        return name + "dot", name + "ddot"
    return base + "dot" + digits + rest, base + "ddot" + digits + rest


def _names_of(model_or_names) -> tuple[str, ...]:
    if isinstance(model_or_names, Model):
        return tuple(model_or_names.q_names)
    if isinstance(model_or_names, str) or not isinstance(model_or_names, Sequence):
        raise InputError("joint_symbols needs a Model or a sequence of coordinate names, "
                         f"got {type(model_or_names).__name__}")
    names = tuple(model_or_names)
    if not all(isinstance(n, str) and n for n in names):
        raise InputError(f"coordinate names must be non-empty strings, got {list(names)!r}")
    return names


def joint_symbols(model, real: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""SymPy symbols (q, q̇, q̈), each an object array of shape (nq,), named after the coordinates.

    ``model`` is a :class:`~linkwork.Model` (or a sequence of coordinate names).
    For a coordinate ``theta1`` the symbols are ``theta1``, ``thetadot1``,
    ``thetaddot1``, which SymPy prints as θ₁, θ̇₁, θ̈₁ (LaTeX ``\theta_{1}``,
    ``\dot{\theta}_{1}``, ``\ddot{\theta}_{1}``); see :func:`rate_names`.  The
    symbols are ``real`` (default) so that simplification may use it; a symbol
    you make yourself must carry the same assumptions to be the same symbol.

    >>> import linkwork as lw
    >>> q, qd, qdd = joint_symbols(lw.mechanisms.planar_3r())
    >>> q, qd[0], qdd[2]
    (array([theta1, theta2, theta3], dtype=object), thetadot1, thetaddot3)
    >>> print(latex(qd[0]))
    \dot{\theta}_{1}
    """
    names = _names_of(model)
    rates = [rate_names(n) for n in names]
    all_names = list(names) + [r for r, _ in rates] + [a for _, a in rates]
    if len(set(all_names)) != len(all_names):
        dup = sorted({n for n in all_names if all_names.count(n) > 1})
        raise ModelError(f"coordinate names {list(names)} give clashing symbol names {dup} for q, q̇, q̈; "
                         "rename the coordinates")
    kw = {"real": True} if real else {}

    def arr(ns):
        out = np.empty(len(ns), dtype=object)
        for i, n in enumerate(ns):
            out[i] = sympy.Symbol(n, **kw)
        return out

    return arr(names), arr([r for r, _ in rates]), arr([a for _, a in rates])


# ------------------------------------------------------------------- input handling
def _as_expr(x, what="expression"):
    """A SymPy expression from a SymPy object or a plain number (never from text)."""
    if isinstance(x, sympy.Basic):
        return x
    if isinstance(x, (bool, np.bool_)):
        raise InputError(f"{what}: got a boolean {x!r}, expected a SymPy expression or a number")
    if isinstance(x, (numbers.Number, np.number)):
        if isinstance(x, (complex, np.complexfloating)):
            return sympy.Float(x.real) + sympy.I * sympy.Float(x.imag)
        if isinstance(x, (numbers.Integral, np.integer)):
            return sympy.Integer(int(x))
        return sympy.Float(float(x))
    if isinstance(x, str):
        raise InputError(f"{what}: got the string {x!r}; linkwork does not parse text into SymPy "
                         "expressions, pass SymPy objects")
    raise InputError(f"{what}: expected a SymPy expression or a number, got {type(x).__name__}")


def _as_array(x, what="expression"):
    """(object array of SymPy expressions, was_scalar)."""
    if isinstance(x, sympy.MatrixBase):
        x = np.array(x.tolist(), dtype=object)
    if isinstance(x, np.ndarray) or isinstance(x, (list, tuple)):
        a = np.asarray(x, dtype=object)
        out = np.empty(a.shape, dtype=object)
        for idx, e in np.ndenumerate(a):
            out[idx] = _as_expr(e, what)
        return out, False
    return np.asarray(_as_expr(x, what), dtype=object).reshape(()), True


def _map(fun, x, what="expression"):
    arr, scalar = _as_array(x, what)
    out = np.empty(arr.shape, dtype=object)
    for idx, e in np.ndenumerate(arr):
        out[idx] = fun(e)
    return out[()] if scalar else out


def _detect_rates(e) -> list:
    """Symbols named as rates (``…dot…``, ``…ddot…``, as from joint_symbols) and Derivatives in ``e``."""
    found = [d for d in e.atoms(sympy.Derivative)]
    for s in e.free_symbols:
        base = _NAME_RE.match(s.name).group("base")
        if base.endswith("dot") and len(base) > 3:
            found.append(s)
    return sorted(found, key=sympy.default_sort_key)


def _rate_list(rates):
    if rates is None:
        return None
    arr, _ = _as_array(list(np.asarray(rates, dtype=object).ravel()), "rates")
    for r in arr:
        if not isinstance(r, (sympy.Symbol, sympy.Derivative, AppliedUndef)):
            raise InputError(f"rates must be SymPy symbols, got {r!r}")
    return list(arr)


# ---------------------------------------------------------------------- simplify
def _simplify_trig(c, method: str):
    if method == "fourier":
        return sympy.factor_terms(sympy.expand(TR8(c)))
    return sympy.factor_terms(sympy.trigsimp(c))


def _simplify_scalar(e, rates, method):
    rs = _detect_rates(e) if rates is None else rates
    e = sympy.expand(e)
    if e.is_number:
        return e
    groups: dict = {}
    for term in sympy.Add.make_args(e):
        coeff, mono = term.as_independent(*rs, as_Add=False) if rs else (term, sympy.S.One)
        groups.setdefault(mono, []).append(coeff)
    return sympy.Add(*[_simplify_trig(sympy.Add(*cs), method) * mono for mono, cs in groups.items()])


def simplify(x, rates=None, method: str = "fourier"):
    """Simplify a SymPy expression, or elementwise an array of them (same shape back).

    Each element is expanded, split by monomials of the rates (q̇, q̈: products
    such as θ̇₁θ̇₂), and each coefficient is simplified on its own; the result is
    Σ coefficient · monomial, i.e. collected on the rates.  ``method``:

    ``"fourier"`` (default)
        Fu's product-to-sum rule (``TR8``, from SymPy's ``trigsimp`` machinery)
        and expansion: every product of sines and cosines becomes a sum of
        sin/cos of combined angles, a canonical form in which equal terms cancel
        exactly.  Fast, and gives the slides' sin(θ₁+θ₂) forms.
    ``"trigsimp"``
        ``sympy.trigsimp`` on each coefficient (slower; sometimes shorter in 3D).

    ``rates`` are the symbols to collect on; by default every symbol named as a
    rate (``thetadot1``, ``qddot3``: what :func:`joint_symbols` makes) and every
    ``Derivative``.  The result is equal to the input, only rewritten.

    >>> import sympy as sp
    >>> th1, th2, l1 = sp.symbols("theta1 theta2 l1", real=True)
    >>> th1d, th2d = sp.symbols("thetadot1 thetadot2", real=True)
    >>> e = l1 * th1d * (sp.cos(th1) * sp.sin(th1 + th2) - sp.sin(th1) * sp.cos(th1 + th2)) + th2d * 0
    >>> simplify(e)
    l1*thetadot1*sin(theta2)
    >>> simplify([e, sp.sin(th1)**2 + sp.cos(th1)**2]).tolist()
    [l1*thetadot1*sin(theta2), 1]
    """
    if method not in ("fourier", "trigsimp"):
        raise InputError(f"method must be 'fourier' or 'trigsimp', got {method!r}")
    rs = _rate_list(rates)
    return _map(lambda e: _simplify_scalar(e, rs, method), x)


# ------------------------------------------------------------------------ compact
def _angle_symbols(q):
    qs = list(np.asarray(q, dtype=object).ravel())
    for s in qs:
        if not isinstance(s, (sympy.Symbol, AppliedUndef)):
            raise InputError(f"q must hold the joint-angle symbols (e.g. from joint_symbols), got {s!r}")
    if len(set(qs)) != len(qs):
        raise InputError(f"q has repeated symbols: {qs}")
    return qs


def short_name(kind: str, idx: list[int]) -> str:
    """The slides' name of sin/cos of a sum of joint angles: ``short_name("s", [1, 2])`` is ``"s12"``."""
    if all(i < 10 for i in idx):
        return kind + "".join(str(i) for i in idx)
    return kind + "_" + ",".join(str(i) for i in idx)


def _compact_scalar(e, pos):
    rep = {}
    for f in e.atoms(sympy.sin, sympy.cos):
        terms = f.args[0].as_coefficients_dict()
        if terms and all(k in pos and v == 1 for k, v in terms.items()):
            idx = sorted(pos[k] for k in terms)
            rep[f] = sympy.Symbol(short_name("s" if isinstance(f, sympy.sin) else "c", idx))
    return e.xreplace(rep)


def compact(x, q, rates=None, method: str = "fourier"):
    """For display: :func:`simplify`, then write sin/cos of sums of joint angles as s₁₂, c₁₂₃.

    ``sin(θᵢ + θⱼ + …)`` becomes the symbol ``s`` + the 1-based positions of the
    angles in ``q`` (sorted), ``cos`` likewise ``c``: ``s12``, ``c123``, ``c2``
    (``s_1,10`` once a position has two digits).  Other angles (θ₁ − θ₂, 2θ₁, a
    prismatic coordinate) are left as they are.  The result is for reading and
    printing: ``s12`` is a new, free symbol that no longer knows it is a sine,
    so do not compute (differentiate, lambdify) with it — use :func:`simplify`.

    >>> import sympy as sp
    >>> th = sp.symbols("theta1:4", real=True)
    >>> compact(sp.sin(th[0]) * sp.cos(th[1]) + sp.cos(th[0]) * sp.sin(th[1]) + sp.cos(th[1] + th[2]), th)
    c23 + s12
    """
    qs = _angle_symbols(q)
    pos = {s: i + 1 for i, s in enumerate(qs)}
    simp = simplify(tidy(x), rates=rates, method=method)
    return _map(lambda e: _compact_scalar(e, pos), simp)


# -------------------------------------------------------------------------- latex
def latex(x, **options) -> str:
    r"""LaTeX for an expression, or a ``pmatrix`` for a vector (a column) or a matrix.

    ``options`` go to ``sympy.latex`` (e.g. ``mat_str="bmatrix"``).  The expression is :func:`tidy`-ed first.

    >>> import sympy as sp
    >>> th1d, l1 = sp.symbols("thetadot1 l1")
    >>> print(latex([0, 0, th1d]))
    \begin{pmatrix}0\\0\\\dot{\theta}_{1}\end{pmatrix}
    >>> print(latex([[l1, 0], [0, th1d]], mat_str="bmatrix"))
    \begin{bmatrix}l_{1} & 0\\0 & \dot{\theta}_{1}\end{bmatrix}
    >>> print(latex(sympy.Float(6.123233995736766e-17) * th1d + l1))       # rounding litter: tidy
    l_{1}
    """
    arr, scalar = _as_array(tidy(x))
    if scalar:
        return sympy.latex(arr[()], **options)
    if arr.ndim > 2:
        raise InputError(f"latex takes an expression, a vector or a matrix, got an array of shape {arr.shape}")
    opts = {"mat_str": "pmatrix", "mat_delim": ""}
    opts.update(options)
    M = sympy.Matrix(arr.reshape(-1, 1) if arr.ndim == 1 else arr)
    return sympy.latex(M, **opts)


class _LatexView:
    """Wraps an expression or array so that Jupyter renders it as LaTeX (``_repr_latex_``)."""

    def __init__(self, x, **options):
        self._tex = latex(x, **options)

    def _repr_latex_(self) -> str:
        return f"$${self._tex}$$"

    def __str__(self) -> str:
        return self._tex

    __repr__ = __str__


def show(x, **options):
    r"""For notebooks: an object that Jupyter renders as LaTeX (``print`` shows the LaTeX source).

    >>> import sympy as sp
    >>> print(show([0, 0, sp.Symbol("thetadot1")])._repr_latex_())
    $$\begin{pmatrix}0\\0\\\dot{\theta}_{1}\end{pmatrix}$$
    """
    return _LatexView(x, **options)


# ------------------------------------------------------------------------- text
_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


_COMPACT_RE = re.compile(r"^[sc](\d+|_[\d,]+)$")


def _rank(f) -> int:
    """Order of factors in a printed product, as on the slides: l₁ s₂ (…) θ̇₁."""
    b = f.base if isinstance(f, sympy.Pow) else f
    if isinstance(b, sympy.Symbol):
        if _rate_class(b) >= 0:
            return 4
        return 2 if _COMPACT_RE.match(b.name) else 1
    if isinstance(b, (sympy.sin, sympy.cos)):
        return 2
    if isinstance(b, sympy.Add):
        return 3
    return 0


def _rate_class(s) -> int:
    """0 for a rate symbol (…dot…), 1 for an acceleration (…ddot…), −1 otherwise."""
    if not isinstance(s, sympy.Symbol):
        return -1
    base = _NAME_RE.match(s.name).group("base")
    if base.endswith("ddot") and len(base) > 4:
        return 1
    if base.endswith("dot") and len(base) > 3:
        return 0
    return -1


class _TextPrinter(StrPrinter):
    """One-line text in the slides' order: terms by their rates (θ̇ products, then θ̈), each
    term as coefficient, lengths, sines/cosines, sums, rates; Unicode names (θ̇₁, s₁₂), x²
    and juxtaposed factors when ``unicode``, SymPy's ASCII ``str`` spelling otherwise."""

    def __init__(self, unicode: bool):
        super().__init__()
        self.unicode = unicode
        self._memo: dict = {}

    def _print(self, expr, **kwargs) -> str:
        """Each distinct sub-expression is printed once (the sort keys below print every term
        again): linear in the size of the expression's DAG instead of exponential in its depth."""
        if kwargs or not isinstance(expr, sympy.Basic):
            return super()._print(expr, **kwargs)
        out = self._memo.get(expr)
        if out is None:
            out = self._memo[expr] = super()._print(expr)
        return out

    def _print_Symbol(self, expr):
        return pretty_symbol(expr.name) if self.unicode else expr.name

    def _print_Pow(self, expr, rational=False):
        if self.unicode and expr.exp.is_Integer and 2 <= int(expr.exp) <= 9:
            return self.parenthesize(expr.base, PRECEDENCE["Pow"], strict=False) + \
                str(int(expr.exp)).translate(_SUPERSCRIPT)
        return super()._print_Pow(expr, rational)

    def _print_Mul(self, expr):
        c, factors = expr.as_coeff_mul()
        if not c.is_Rational or any(f.is_Pow and f.exp.is_negative for f in factors):
            out = super()._print_Mul(expr)
            return out.replace("*", "") if self.unicode and "**" not in out else out
        sign = "-" if c < 0 else ""
        c = abs(c)
        parts = [] if c == 1 else [self._print(c) if c.is_Integer else "(" + self._print(c) + ")"]
        for f in sorted(factors, key=lambda f: (_rank(f), self._print(f))):
            parts.append(self.parenthesize(f, PRECEDENCE["Mul"], strict=False))
        return sign + ("" if self.unicode else "*").join(parts)

    def _print_Add(self, expr, order=None):
        def key(term):
            rates = [(_rate_class(b), str(b), -int(e)) for b, e in term.as_powers_dict().items()
                     if _rate_class(b) >= 0]
            text = self._print(term).lstrip("-")
            if not rates:
                return (0, (), text)
            return (1 + max(r[0] for r in rates), tuple(sorted(rates)), text)

        out = ""
        for k, t in enumerate(sorted(sympy.Add.make_args(expr), key=key)):
            s = self._print(t)
            if k == 0:
                out = s
            elif s.startswith("-"):
                out += " - " + s[1:]
            else:
                out += " + " + s
        return out


def _text_scalar(e, unicode: bool) -> str:
    prev = pretty_use_unicode(True)
    try:
        return _TextPrinter(unicode).doprint(e)
    finally:
        pretty_use_unicode(prev)


def to_text(x, unicode: bool = True) -> str:
    """One line of terminal text: an expression, or ``(a, b, c)`` for a vector.

    With ``unicode`` the symbols print as SymPy's pretty printer names them (θ̇₁,
    s₁₂, l₁), powers as θ̇₁² and products by juxtaposition (``l₁s₂θ̇₁``); without,
    it is SymPy's plain ``str``.  Matrices print row by row, ``((…), (…))``; the expression is
    :func:`tidy`-ed first.

    >>> import sympy as sp
    >>> l1, s2, th1d = sp.symbols("l1 s2 thetadot1")
    >>> print(to_text([l1 * s2 * th1d, -l1 * th1d**2, 0]))
    (l₁s₂θ̇₁, -l₁θ̇₁², 0)
    >>> print(to_text(-l1 * th1d**2, unicode=False))
    -l1*thetadot1**2
    """
    arr, scalar = _as_array(tidy(x))

    def rec(a):
        if not isinstance(a, np.ndarray):
            return _text_scalar(a, unicode)
        if a.ndim == 0:
            return _text_scalar(a[()], unicode)
        return "(" + ", ".join(rec(a[i]) for i in range(a.shape[0])) + ")"

    return rec(arr)


# ---------------------------------------------------------------------- lambdify
def _arg_array(a, k):
    if isinstance(a, (sympy.Symbol, AppliedUndef)):
        arr = np.asarray(a, dtype=object).reshape(())
    elif isinstance(a, (np.ndarray, list, tuple, sympy.MatrixBase)):
        arr = np.asarray(a.tolist() if isinstance(a, sympy.MatrixBase) else a, dtype=object)
    else:
        raise InputError(f"lambdify argument {k}: expected a SymPy symbol or an array of symbols, got {a!r}")
    for s in arr.flat:
        if not isinstance(s, (sympy.Symbol, AppliedUndef)):
            raise InputError(f"lambdify argument {k}: expected SymPy symbols, got {s!r}")
    return arr


def lambdify(args, expr, cse: bool = True):
    """A NumPy function of ``args`` evaluating ``expr`` (SymPy, any shape), batched.

    ``args`` is one argument or a list/tuple of them; each argument is a SymPy
    symbol (a scalar) or an array of symbols of shape ``s`` (e.g. the ``q`` of
    :func:`joint_symbols`, s = (nq,)).  The returned ``f(*values)`` takes for
    each argument an array of shape ``(...,) + s``; the batch dimensions ``...``
    of all arguments broadcast, and the result has shape ``(...,) + expr.shape``
    — constant elements (an exact 0) are broadcast too.  Built on
    ``sympy.lambdify`` with the ``numpy`` module and linkwork's NumPy printer
    (:class:`linkwork.printers.NumpyCode`: floats exact, ``1/x``; and common subexpressions
    eliminated once, ``cse``); complex inputs give complex outputs.  Every free
    symbol of ``expr`` must be among the arguments (substitute model constants
    such as ``l1`` first).

    >>> import numpy as np, sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> f = lambdify(np.array([x, y]), [[x * y, 0], [sp.cos(x), 1]])
    >>> f(np.zeros((5, 2))).shape
    (5, 2, 2)
    >>> f([0.0, 2.0])
    array([[0., 0.],
           [1., 1.]])
    >>> g = lambdify((x, np.array([y])), x + y)  # two arguments: a scalar and a 1-vector
    >>> g(np.arange(3.0), [[10.0]]).tolist()
    [10.0, 11.0, 12.0]
    """
    single = isinstance(args, (sympy.Symbol, AppliedUndef, np.ndarray, sympy.MatrixBase))
    arg_list = [args] if single else list(args) if isinstance(args, (list, tuple)) else None
    if arg_list is None:
        raise InputError(f"lambdify: args must be a SymPy symbol, an array of symbols or a list/tuple of "
                         f"those, got {type(args).__name__}")
    arg_arrays = [_arg_array(a, k) for k, a in enumerate(arg_list)]
    flat_syms = [s for a in arg_arrays for s in a.flat]
    if len(set(flat_syms)) != len(flat_syms):
        dup = sorted({str(s) for s in flat_syms if flat_syms.count(s) > 1})
        raise InputError(f"lambdify: symbol(s) {dup} appear more than once among the arguments")
    ex, _ = _as_array(expr)
    dummies = {s: sympy.Dummy() for s in flat_syms}
    rest = set()
    for e in ex.flat:
        e = e.xreplace(dummies)
        rest |= {str(s) for s in e.free_symbols if not isinstance(s, sympy.Dummy)}
        rest |= {str(a) for a in e.atoms(AppliedUndef)}
    if rest:
        raise InputError(f"lambdify: the expression depends on {sorted(rest)}, which are not arguments; "
                         "substitute them (e.g. model constants) or add them to args")
    out_shape = ex.shape
    flat_exprs = list(ex.flat)
    fn = sympy.lambdify(flat_syms, flat_exprs, modules="numpy", printer=NumpyCode({"inline": True}), cse=cse,
                         dummify=True) if flat_exprs else None
    arg_shapes = [a.shape for a in arg_arrays]

    def f(*values):
        if len(values) != len(arg_shapes):
            raise InputError(f"this function takes {len(arg_shapes)} argument(s) of shapes "
                             f"{['(...,)+' + str(s) for s in arg_shapes]}, got {len(values)}")
        cols, batches = [], []
        for k, (v, s) in enumerate(zip(values, arg_shapes)):
            try:
                v = np.asarray(v)
                if v.dtype.kind not in "fc":
                    v = v.astype(float)
            except (TypeError, ValueError):
                raise InputError(f"argument {k} must hold numbers") from None
            if v.ndim < len(s) or v.shape[v.ndim - len(s):] != s:
                raise InputError(f"argument {k} must have shape (...,)+{s}, got {v.shape}")
            b = v.shape[:v.ndim - len(s)]
            batches.append(b)
            cols += [v[(Ellipsis,) + idx] for idx in np.ndindex(*s)]
        try:
            batch = np.broadcast_shapes(*batches)
        except ValueError:
            raise InputError(f"the arguments' batch shapes {batches} do not broadcast") from None
        if fn is None:
            return np.zeros(batch + out_shape)
        res = [np.asarray(r) for r in fn(*cols)]
        dtype = np.result_type(float, *res)
        out = np.empty(batch + (len(res),), dtype=dtype)
        for j, r in enumerate(res):
            out[..., j] = r
        return out.reshape(batch + out_shape)

    f.__doc__ = (f"Evaluate a {out_shape} SymPy array for arguments of shapes "
                 f"{['(...,)+' + str(s) for s in arg_shapes]} (linkwork.symbolic.lambdify).")
    f.arg_shapes = arg_shapes
    f.shape = out_shape
    return f
