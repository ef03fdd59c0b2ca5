"""Compact symbolic kinematics and code generation from the library's own recursion.

:func:`derive` runs :func:`linkwork.kinematics` on the SymPy symbols of
:func:`linkwork.symbolic.joint_symbols` — the same code that computes the
numbers, so there is one source of truth for the formulas — and turns what it
returns into a *straight-line program*: a list of assignments ``t_k = f(…)``
followed by the requested outputs in terms of those ``t_k``.  From that program
it writes standalone NumPy, Numba and C functions, and LaTeX.

Why this is compact by construction
    Written out, the recursion's results swell: the tip acceleration of a 6-link
    spatial chain is ~8,500 operations, ~2.3× more with every link, because
    each body's ω, v, α, a appear inside every descendant's expressions.  But
    the object arrays that :func:`~linkwork.kinematics` returns are *trees that
    share their subtrees*: a child's ``w_WB_B`` holds the very Python object of
    its parent's.  ``sympy.cse`` (which hashes subtrees) therefore recovers the
    recursion's own sequence of intermediate quantities — one block of
    assignments per body — so the program grows *linearly* with the number of
    bodies (~70 operations per link for v and a).  Two steps help it:

    1. every ``sin(q_i)``, ``cos(q_i)`` is named first, ``s_i``, ``c_i`` (with
       ``simplify=True``, sums of angles too: ``s_12 = sin(θ₁ + θ₂)``, the
       slides' notation), so the program starts with the trigonometry;
    2. ``sympy.cse(…, optimizations=None, order="none")`` over *all* requested
       outputs together (the velocity and acceleration share ω, v, R)
       (:mod:`linkwork.engines.programs`; sizes and timings in docs/symbolic.md).

    Float constants within ``snap`` (default 1e-14) of zero in the model (the
    ``cos(π/2) = 6.1e-17`` of a DH twist) are set to 0 before deriving, so they
    do not litter the program; this moves results by ~1e-16 relative.

Generated code
    The generated sources are built only from our own SymPy trees, by SymPy's
    code printers (floats printed with ``repr``, exact to the last bit); no user
    text is ever evaluated.  :meth:`Derivation.to_function` compiles that
    source with ``compile``/``exec`` in a fresh namespace — it is the same text
    that :meth:`Derivation.to_numpy_source` returns, which can be written to a
    file and imported without linkwork (it imports only ``numpy``, ``math`` and,
    for the Numba backend, ``numba``).

The generated function takes ``q`` (and ``qd``, ``qdd`` when an output needs
them), each (..., nq), then one argument per free model parameter (e.g. the
``l1, l2, l3`` of a symbolic :func:`~linkwork.mechanisms.planar_3r`), scalars or
arrays broadcasting with the batch, and returns a tuple with one array per
output, (...,) + shape: ``p``, ``v``, ``a`` are (..., 3).

>>> import numpy as np, linkwork as lw
>>> from linkwork.codegen import derive
>>> d = derive(lw.mechanisms.planar_3r(), outputs=("p", "v"))     # tool frame of the 3R, lengths l1..l3
>>> d.params
(l1, l2, l3)
>>> print(d.program[0], d.program[1], sep="\\n")
(s1, sin(theta1))
(c1, cos(theta1))
>>> ops = d.count_ops()
>>> ops.after < ops.before
True
>>> f = d.to_function()                                           # NumPy; f(q, qd, l1, l2, l3)
>>> p, v = f([0.0, np.pi / 2, 0.0], [1.0, 0.0, 0.0], 1.0, 1.0, 1.0)
>>> np.round(p, 12) + 0.0, np.round(v, 12) + 0.0
(array([1., 2., 0.]), array([-2.,  1.,  0.]))
"""

from __future__ import annotations

import dataclasses
import linecache
import math
import re
import time
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np
import sympy
from sympy.core.function import AppliedUndef

from . import backend as bk
from .engines.programs import snapped_model, straight_line, subtrees
from .errors import InputError, ModelError
from .jacobians import jacobian
from .kinematics import kinematics
from .model import Frame, Model
from .points import frame_kinematics, point_kinematics
from .printers import RESERVED, CCode, MathCode, NumpyCode, fresh
from .symbolic import joint_symbols
from .symbolic import latex as _latex
from .symbolic import simplify as _simplify

__all__ = ["derive", "Derivation", "OpCount", "OUTPUTS"]

#: output name -> (shape, highest derivative needed: 0 q, 1 q̇, 2 q̈, meaning); "J" is (6, nq)
OUTPUTS = {
    "R": ((3, 3), 0, "orientation R_WT of the target frame T (the body, or the named frame)"),
    "p": ((3,), 0, "position p_WQ of the point Q (T's origin) in W"),
    "J": (None, 0, "geometric Jacobian (6, nq) of Q: rows [linear; angular]"),
    "w": ((3,), 1, "angular velocity of the body"),
    "v": ((3,), 1, "velocity of Q"),
    "alpha": ((3,), 2, "angular acceleration of the body"),
    "a": ((3,), 2, "classical acceleration of Q (d²p_WQ/dt²)"),
}
_TARGET = "__codegen_target__"
_ALLOWED_FUNCS = (sympy.sin, sympy.cos)


class OpCount(NamedTuple):
    """Operation counts (``sympy.count_ops``): the plain written-out expressions and the program."""

    before: int
    after: int

    @property
    def ratio(self) -> float:
        """before / after: how many times smaller the program is."""
        return self.before / max(self.after, 1)


# ------------------------------------------------------------------------ helpers
def _natural_key(name: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def _check_outputs(outputs) -> tuple:
    if isinstance(outputs, str):
        outputs = (outputs,)
    if not isinstance(outputs, Sequence) or len(outputs) == 0:
        raise InputError(f"outputs must be a non-empty sequence of names from {list(OUTPUTS)}, got {outputs!r}")
    outs = tuple(outputs)
    bad = [o for o in outs if not isinstance(o, str) or o not in OUTPUTS]
    if bad:
        raise InputError(f"unknown output(s) {bad}; choose from {list(OUTPUTS)}")
    if len(set(outs)) != len(outs):
        raise InputError(f"outputs has repeated names: {list(outs)}")
    return outs


def _point_array(point, qsyms) -> np.ndarray:
    try:
        r = bk.asarray(point, symbolic=True)
    except InputError as e:
        raise InputError(f"point: {e}") from None
    if r.shape != (3,):
        raise InputError(f"point must be 3 coordinates in the body frame (or a frame name), got shape {r.shape}")
    for e in r.flat:
        if not isinstance(e, sympy.Expr) or e.atoms(AppliedUndef) or e.has(sympy.I):
            raise InputError(f"point coordinates must be real numbers or symbols, got {e!r}")
        if isinstance(e, sympy.Float) and not math.isfinite(float(e)):
            raise InputError(f"point has a non-finite coordinate {e!r}")
        clash = {str(s) for s in e.free_symbols} & qsyms
        if clash:
            raise InputError(f"point must not depend on the joint symbols {sorted(clash)}")
    return r


def _target(model: Model, body, point, qsyms):
    """(model with a target frame T on body b, T's name, body index b, named frame or None)."""
    if isinstance(point, str):
        f = model.frame(point)                                   # ModelError if unknown
        if body is not None and model.body_index(body) != f.body:
            raise InputError(f"point {point!r} is on body {model.names[f.body]!r}, not on {body!r}")
        return model, point, f.body
    b = model.body_index(-1 if body is None else body)
    r = bk.asarray(np.zeros(3), symbolic=True) if point is None else _point_array(point, qsyms)
    frames = dict(model.frames)
    frames[_TARGET] = Frame(_TARGET, b, bk.eye(3, object), r)
    return dataclasses.replace(model, frames=frames), _TARGET, b


def _raw_outputs(model: Model, outs, frame_name: str, b: int, frame: str, q, qd, qdd) -> dict:
    """The requested outputs as the library computes them (object arrays of SymPy expressions)."""
    need = max(OUTPUTS[o][1] for o in outs)
    kin = kinematics(model, q, qd if need >= 1 else None, qdd if need >= 2 else None)
    f = model.frame(frame_name)
    fk = frame_kinematics(kin, frame_name)                       # R_WT, p_WT and motion expressed in T
    raw = {}
    pk = None
    if frame == "world" and any(o in outs for o in ("v", "a")):
        pk = point_kinematics(kin, b, bk.asarray(f.p_BF, symbolic=True))
    for o in outs:
        if o == "R":
            raw[o] = fk.R_WF
        elif o == "p":
            raw[o] = fk.p_WF
        elif o == "J":
            J = jacobian(model, q, body=b, point=bk.asarray(f.p_BF, symbolic=True),
                         frame="world" if frame == "world" else "body")
            if frame != "world":                               # body rows -> rows in T
                R_TB = bk.asarray(np.asarray(f.R_BF).T, symbolic=True)
                J = np.concatenate([R_TB @ J[:3], R_TB @ J[3:]], axis=0)
            raw[o] = J
        elif frame == "world":
            raw[o] = {"w": kin.w_WB_W, "alpha": kin.alpha_WB_W}[o][b] if o in ("w", "alpha") else \
                {"v": pk.v, "a": pk.a}[o]
        else:
            raw[o] = {"w": fk.w_WF_F, "v": fk.v_WF_F, "alpha": fk.alpha_WF_F, "a": fk.a_WF_F}[o]
    return {k: np.asarray(v, dtype=object) for k, v in raw.items()}


def _check_atoms(e, allowed_syms):
    for f in e.atoms(sympy.Function):
        if not isinstance(f, _ALLOWED_FUNCS):
            raise ModelError(f"cannot generate code for the function {f.func} in {f}; only sin and cos occur "
                             "in kinematics")
    for s in e.free_symbols:
        if s not in allowed_syms:
            raise ModelError(f"unexpected symbol {s} in the derivation")


#: the input checks every generated Python module starts with
_PRELUDE = ["", "Error = ValueError  # linkwork's Derivation.to_function rebinds this to linkwork.InputError",
            "", "", "def _lw_input(x, label, nq):",
            "    x = numpy.asarray(x)",
            "    if x.dtype.kind in 'biu':", "        x = x.astype(float)",
            "    if x.dtype.kind not in 'fc':",
            "        raise Error(f'{label} must hold numbers, got dtype {x.dtype}')",
            "    if x.ndim == 0 or x.shape[-1] != nq:",
            "        raise Error(f'{label} must have shape (..., {nq}), got shape {x.shape}')",
            "    return x", "", "", "def _lw_param(x, label):",
            "    x = numpy.asarray(x)",
            "    if x.dtype.kind in 'biu':", "        x = x.astype(float)",
            "    if x.dtype.kind not in 'fc':",
            "        raise Error(f'parameter {label} must be a number or an array of numbers, got dtype {x.dtype}')",
            "    return x", "", "", "def _lw_broadcast(*shapes):",
            "    try:", "        return numpy.broadcast_shapes(*shapes)",
            "    except ValueError:",
            "        raise Error(f'the batch shapes {list(shapes)} of the arguments do not broadcast') from None"]


# ------------------------------------------------------------------ Derivation
@dataclass(frozen=True, eq=False)
class Derivation:
    """A straight-line program for some outputs of a model's kinematics.

    ``program``: list of ``(symbol, expression)`` assignments, each using only the
    inputs (``q``, ``qd``, ``qdd`` symbols, ``params``) and earlier symbols;
    ``exprs``: output name -> object array of expressions in those symbols;
    ``raw``: the same outputs as the plain symbolic run returns them (in the
    joint symbols, written out — the baseline of :meth:`count_ops`).
    ``inputs`` names the joint-space arguments the outputs need (``("q",)``,
    ``("q", "qd")`` or ``("q", "qd", "qdd")``); ``params`` the other free
    symbols (model constants, symbolic point coordinates), in argument order.
    ``timings`` holds the seconds spent in the symbolic run and in CSE.
    """

    model: Model
    outputs: tuple
    body: str
    frame: str
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    params: tuple
    inputs: tuple
    program: list
    exprs: dict
    raw: dict
    timings: dict

    # ------------------------------------------------------------- inspection
    def count_ops(self) -> OpCount:
        """``sympy.count_ops`` of the written-out outputs (``before``) and of the program (``after``).

        ``after`` counts every assignment's right-hand side and the outputs'
        expressions in the program's symbols (a ``sin`` counts as one operation).
        """
        before = sum(sympy.count_ops(e) for a in self.raw.values() for e in a.flat)
        after = sum(sympy.count_ops(e) for _, e in self.program) + \
            sum(sympy.count_ops(e) for a in self.exprs.values() for e in a.flat)
        return OpCount(int(before), int(after))

    def expressions(self) -> dict:
        """The outputs with the program substituted back: plain SymPy expressions in q, q̇, q̈.

        Equal (as functions) to :attr:`raw`; after ``simplify=True`` these are the simplified ones.
        """
        env = {}
        for s, e in self.program:
            env[s] = e.xreplace(env)
        return {k: np.vectorize(lambda e: e.xreplace(env), otypes=[object])(v) if v.size else v
                for k, v in self.exprs.items()}

    def __repr__(self) -> str:
        shapes = ", ".join(f"{k} {v.shape}" for k, v in self.exprs.items())
        return (f"Derivation({shapes} of {self.body!r} in {self.frame}; {len(self.program)} assignments; "
                f"inputs {self.inputs}, params {tuple(str(p) for p in self.params)})")

    def __str__(self) -> str:
        lines = [f"{s} = {e}" for s, e in self.program]
        for k, v in self.exprs.items():
            lines.append(f"{k} = {v.tolist()}")
        return "\n".join(lines)

    def latex(self) -> str:
        r"""The program as a LaTeX ``aligned`` block: one line per assignment, then the outputs.

        >>> import linkwork as lw
        >>> d = derive(lw.mechanisms.planar_3r(), outputs="p")
        >>> print(d.latex().splitlines()[1])
        s_{1} &= \sin{\left(\theta_{1} \right)} \\
        """
        heads = {"R": "R", "p": r"\mathbf{p}", "J": "J", "w": r"\boldsymbol{\omega}", "v": r"\mathbf{v}",
                 "alpha": r"\boldsymbol{\alpha}", "a": r"\mathbf{a}"}
        rows = [f"{sympy.latex(s)} &= {sympy.latex(e)}" for s, e in self.program]
        for k, v in self.exprs.items():
            rows.append(f"{heads[k]} &= {_latex(v)}")
        return "\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}"

    # ------------------------------------------------------------- code names
    def _code_names(self, fname: str | None = None) -> dict:
        """Symbol -> identifier used in generated code (ASCII, not a keyword or reserved name)."""
        taken = set(RESERVED) | ({fname} if fname else set())
        names = {}

        def assign(sym, fallback):
            n = sym.name
            ok = n.isascii() and n.isidentifier() and not n.startswith("_")
            names[sym] = fresh(n if ok else fallback, taken)

        for k, s in enumerate(self.params):
            assign(s, f"param{k}")
        for arr, base in ((self.q, "q"), (self.qd, "qd"), (self.qdd, "qdd")):
            for k, s in enumerate(arr):
                assign(s, f"{base}_{k}")
        for k, (s, _) in enumerate(self.program):
            assign(s, f"t_{k}")
        return names

    def _check_name(self, name: str):
        if not (isinstance(name, str) and name.isascii() and name.isidentifier()) or name in RESERVED \
                or name.startswith("_"):
            raise InputError(f"function name must be an ASCII identifier that is not a keyword or a reserved "
                             f"name and does not start with '_', got {name!r}")

    def _doc(self) -> str:
        ops = sum(sympy.count_ops(e) for _, e in self.program) + \
            sum(sympy.count_ops(e) for a in self.exprs.values() for e in a.flat)
        outs = ", ".join(f"{k} (...,{','.join(map(str, v.shape))})" for k, v in self.exprs.items())
        body = re.sub(r"[^A-Za-z0-9_.+\-]", "?", self.body)          # user text: only safe characters
        joints = "".join(self.model.joint_type[i][0] for i in range(1, self.model.n_bodies))
        return (f"Generated by linkwork.codegen: {outs} of body {body}, vectors in {self.frame} "
                f"coordinates, for a model of {self.model.n_bodies - 1} joints ({joints}; f = fixed), "
                f"nq = {self.model.nq}. Straight-line program of {len(self.program)} assignments, {ops} operations.")

    def _used(self) -> set:
        """Input symbols that the program or the outputs actually use (the rest are not unpacked)."""
        used = set()
        for _, e in self.program:
            used |= e.free_symbols
        for a in self.exprs.values():
            for e in a.flat:
                used |= sympy.sympify(e).free_symbols
        return used

    # ------------------------------------------------------------- Python code
    def to_numpy_source(self, name: str = "kinematics") -> str:
        """Source of a standalone, batched NumPy function ``name(q[, qd[, qdd]], *params)``.

        The module imports only ``numpy``; inputs are (..., nq) arrays (float or
        complex: complex stays complex, so complex-step derivatives work) and
        parameters scalars or arrays that broadcast with the batch.  Bad shapes
        raise ``Error`` (``ValueError``; :meth:`to_function` rebinds it to
        :class:`linkwork.InputError`).
        """
        return self._python_source(name, "numpy")

    def to_numba_source(self, name: str = "kinematics", parallel: bool = False) -> str:
        """Source of the same function with a compiled Numba kernel (one loop over configurations).

        The kernel is ``@numba.njit`` over (N, nq) float64 arrays, every
        intermediate a scalar; the Python wrapper broadcasts and reshapes the
        batch.  ``parallel`` runs the loop with ``numba.prange``.  Real inputs only.
        """
        return self._python_source(name, "numba", parallel)

    def _python_source(self, name: str, backend: str, parallel: bool = False) -> str:
        # Internal names of the generated code start with "_lw_" (no code name can: see _code_names).
        self._check_name(name)
        names = self._code_names(name)
        nq = len(self.q)
        pnames = [names[s] for s in self.params]
        sig = list(self.inputs) + pnames
        sub = {s: sympy.Symbol(names[s]) for s in names}
        program = [(names[s], e.xreplace(sub)) for s, e in self.program]
        outs = {k: [(idx, sympy.sympify(e).xreplace(sub)) for idx, e in np.ndenumerate(v)]
                for k, v in self.exprs.items()}
        shapes = {k: v.shape for k, v in self.exprs.items()}
        used = self._used()
        unpack = []
        for inp, arr in zip(("q", "qd", "qdd"), (self.q, self.qd, self.qdd)):
            if inp in self.inputs:
                unpack += [(names[s], inp, k) for k, s in enumerate(arr) if s in used]
        L = [f'"""{self._doc()}"""', "", "import numpy"]
        if backend == "numba":
            L += ["import math", "", "import numba"]
        L += _PRELUDE
        checks = [f"    {x} = _lw_input({x}, {x!r}, {nq})" for x in self.inputs]
        checks += [f"    {x} = _lw_param({x}, {x!r})" for x in pnames]
        batch = ", ".join([f"{x}.shape[:-1]" for x in self.inputs] + [f"{x}.shape" for x in pnames])
        if backend == "numpy":
            pr = NumpyCode()
            L += ["", "", f"def {name}({', '.join(sig)}):", f'    """{self._doc()}"""']
            L += checks
            L += [f"    _lw_dtype = numpy.result_type({', '.join(sig)}, 1.0)",
                  f"    _lw_batch = _lw_broadcast({batch})"]
            L += [f"    {v} = {x}[..., {k}]" for v, x, k in unpack]
            L += [f"    {v} = {pr.doprint(e)}" for v, e in program]
            for k, rows in outs.items():
                L.append(f"    _lw_out_{k} = numpy.empty(_lw_batch + {shapes[k]!r}, _lw_dtype)")
                L += [f"    _lw_out_{k}[(...,) + {idx!r}] = {pr.doprint(e)}" for idx, e in rows]
            L.append(f"    return ({', '.join('_lw_out_' + k for k in outs)},)")
            return "\n".join(L) + "\n"
        # numba: a compiled kernel over (N, nq) float64 arrays, scalar code; a Python wrapper around it
        pr = MathCode()
        parr = [f"_lw_param_{k}" for k in range(len(pnames))]
        kargs = list(self.inputs) + parr + [f"_lw_out_{k}" for k in outs]
        loop = "numba.prange" if parallel else "range"
        L += ["", "", f"@numba.njit(cache=False, nogil=True, parallel={bool(parallel)})",
              f"def _lw_kernel({', '.join(kargs)}):",
              f"    for _lw_i in {loop}({self.inputs[0]}.shape[0]):"]
        L += [f"        {v} = {x}[_lw_i, {k}]" for v, x, k in unpack]
        L += [f"        {v} = {a}[_lw_i]" for v, a in zip(pnames, parr)]
        L += [f"        {v} = {pr.doprint(e)}" for v, e in program]
        for k, rows in outs.items():
            L += [f"        _lw_out_{k}[_lw_i, {', '.join(map(str, idx))}] = {pr.doprint(e)}" for idx, e in rows]
        L += ["", "", f"def {name}({', '.join(sig)}):", f'    """{self._doc()} Numba kernel."""']
        L += checks
        cplx = " or ".join(f"{x}.dtype.kind == 'c'" for x in sig)
        L += [f"    if {cplx}:", "        raise Error('the numba backend takes real inputs only')",
              f"    _lw_batch = _lw_broadcast({batch})",
              "    _lw_n = 1", "    for _lw_b in _lw_batch:", "        _lw_n *= _lw_b"]
        L += [f"    {x} = numpy.ascontiguousarray(numpy.broadcast_to({x}, _lw_batch + ({nq},)), "
              f"dtype=numpy.float64).reshape(_lw_n, {nq})" for x in self.inputs]
        L += [f"    {a} = numpy.ascontiguousarray(numpy.broadcast_to({x}, _lw_batch), "
              f"dtype=numpy.float64).reshape(_lw_n)" for x, a in zip(pnames, parr)]
        L += [f"    _lw_out_{k} = numpy.empty((_lw_n,) + {shapes[k]!r})" for k in outs]
        L.append(f"    _lw_kernel({', '.join(kargs)})")
        L.append(f"    return ({', '.join(f'_lw_out_{k}.reshape(_lw_batch + {shapes[k]!r})' for k in outs)},)")
        return "\n".join(L) + "\n"

    def to_function(self, backend: str = "numpy", name: str = "kinematics", parallel: bool = False):
        """Compile the generated source (``"numpy"`` or ``"numba"``) and return the function.

        This ``exec``\\ s the text of :meth:`to_numpy_source` / :meth:`to_numba_source`
        — generated here from our own SymPy trees, never from user text — in a
        fresh namespace, with ``Error`` bound to :class:`linkwork.InputError`.  The
        function carries ``.source``, ``.inputs``, ``.params`` and ``.outputs``.
        """
        if backend == "numpy":
            src = self.to_numpy_source(name)
        elif backend == "numba":
            try:
                import numba  # noqa: F401
            except ImportError as e:                               # pragma: no cover - numba is installed here
                raise ImportError("the numba backend needs the numba package") from e
            src = self.to_numba_source(name, parallel)
        else:
            raise InputError(f"backend must be 'numpy' or 'numba', got {backend!r}")
        filename = f"<linkwork.codegen {backend} {name} {id(self):x}>"
        linecache.cache[filename] = (len(src), None, src.splitlines(True), filename)   # tracebacks show it
        ns = {"__name__": f"linkwork_codegen_{name}"}
        exec(compile(src, filename, "exec"), ns)                   # our generated text only (see docstring)
        ns["Error"] = InputError
        fn = ns[name]
        fn.source = src
        fn.inputs = self.inputs
        fn.params = tuple(self._code_names(name)[s] for s in self.params)
        fn.outputs = self.outputs
        return fn

    # ------------------------------------------------------------------ C code
    def to_c_source(self, name: str = "kinematics") -> str:
        """C99 source: ``void name(q[, qd[, qdd]][, param], out)`` for one configuration, and
        ``void name_batch(long n, …)`` over n configurations stored row by row.

        ``q``, ``qd``, ``qdd`` point to nq doubles, ``param`` to the parameters in
        the order of :attr:`params` (shared by the whole batch), ``out`` to the
        outputs one after another, each flattened row-major (``p`` at 0..2, ``v``
        at 3..5, … in the order of :attr:`outputs`).  Each assignment is printed
        by SymPy's ``ccode`` printer; link with ``-lm``.
        """
        self._check_name(name)
        names = self._code_names(name)
        pr = CCode()
        sub = {s: sympy.Symbol(names[s]) for s in names}
        nq = len(self.q)
        nout = sum(v.size for v in self.exprs.values())
        args = [f"const double *{i}" for i in self.inputs] + (["const double *param"] if self.params else [])
        L = ["/* " + self._doc(), " * out: " + ", ".join(f"{k} {v.shape} at {off}" for k, v, off in
                                                          self._offsets()) + " */",
             "#include <math.h>", "", f"void {name}({', '.join(args + ['double *out'])})", "{"]
        used = self._used()
        for inp, arr in zip(("q", "qd", "qdd"), (self.q, self.qd, self.qdd)):
            if inp in self.inputs:
                L += [f"    const double {names[s]} = {inp}[{k}];" for k, s in enumerate(arr) if s in used]
        L += [f"    const double {names[s]} = param[{k}];" for k, s in enumerate(self.params)]
        L += [f"    const double {names[s]} = {pr.doprint(e.xreplace(sub))};" for s, e in self.program]
        j = 0
        for k, v in self.exprs.items():
            for e in v.flat:
                L.append(f"    out[{j}] = {pr.doprint(sympy.sympify(e).xreplace(sub))};")
                j += 1
        call = [f"{x} + i * {nq}" for x in self.inputs] + (["param"] if self.params else []) + [f"out + i * {nout}"]
        L += ["}", "", f"void {name}_batch({', '.join(['long n'] + args + ['double *out'])})", "{",
              "    for (long i = 0; i < n; ++i)", f"        {name}({', '.join(call)});", "}"]
        return "\n".join(L) + "\n"

    def _offsets(self):
        off = 0
        for k, v in self.exprs.items():
            yield k, v, off
            off += v.size


# ---------------------------------------------------------------------- derive
def _check_constant_names(model: Model, qnames: set) -> None:
    """ModelError if a symbolic model constant is named like a joint symbol."""
    const_syms = set()
    for n in ("axis", "R_PJ", "p_PJ", "R_MB", "p_MB"):
        a = getattr(model, n)
        if a.dtype == object:
            for e in a.flat:
                if isinstance(e, sympy.Basic):
                    const_syms |= {str(s) for s in e.free_symbols}
    if const_syms & qnames:
        raise ModelError(f"model constants use the joint symbol name(s) {sorted(const_syms & qnames)}; "
                         "rename the constants or the coordinates")


def derive(model: Model, outputs=("p", "v", "a"), body=None, point=None, frame: str = "world",
           simplify=False, snap: float = 1e-14) -> Derivation:
    """Derive outputs of a body's (or point's) kinematics symbolically, as a compact straight-line program.

    ``outputs``: names from :data:`OUTPUTS` — ``"R"`` (3, 3), ``"p"``, ``"w"``,
    ``"v"``, ``"alpha"``, ``"a"`` (3,) and ``"J"`` (6, nq).  ``body``: name or
    index (default the last body).  ``point``: coordinates in the body frame
    (numbers or SymPy symbols, which become parameters; default the origin) or
    the name of a frame in ``model.frames``.  ``frame``: ``"world"`` (vectors
    in W) or ``"local"`` (in the target frame: the body's, or the named frame's).
    ``simplify``: ``False``, ``True``/``"fourier"`` or ``"trigsimp"`` —
    :func:`linkwork.symbolic.simplify` on each output first (costly beyond ~3
    joints), after which sines of angle sums are named too (``s12``).
    ``snap``: float model constants with |x| < snap become 0 (0 disables).

    With T the target frame at Q = p_WB + R_WB r (``R_BT`` = I for a point):
    ``p = p_WQ``, ``v = ṗ_WQ``, ``a = p̈_WQ`` (classical), ``w``, ``alpha`` the
    body's; in ``"local"`` they are expressed in T (``R_WTᵀ ·``), as
    :func:`linkwork.frame_kinematics` gives them.  ``J`` is :func:`linkwork.jacobian`'s.
    """
    t0 = time.perf_counter()
    if not isinstance(model, Model):
        raise InputError(f"derive needs a linkwork Model, got {type(model).__name__}")
    outs = _check_outputs(outputs)
    if frame not in ("world", "local"):
        raise InputError(f"frame must be 'world' or 'local', got {frame!r}")
    if simplify is True:
        simplify = "fourier"
    if simplify not in (False, None, "fourier", "trigsimp"):
        raise InputError(f"simplify must be False, True, 'fourier' or 'trigsimp', got {simplify!r}")
    if isinstance(snap, bool) or not isinstance(snap, (int, float)) or not snap >= 0:
        raise InputError(f"snap must be a number >= 0, got {snap!r}")
    q, qd, qdd = joint_symbols(model)
    qnames = {str(s) for s in (*q, *qd, *qdd)}
    _check_constant_names(model, qnames)
    model = snapped_model(model, float(snap))
    model_t, frame_name, b = _target(model, body, point, qnames)
    raw = _raw_outputs(model_t, outs, frame_name, b, frame, q, qd, qdd)
    t1 = time.perf_counter()

    exprs = raw
    if simplify:
        exprs = {k: np.asarray(_simplify(v, method=simplify), dtype=object).reshape(v.shape) for k, v in raw.items()}
    t2 = time.perf_counter()
    need = max(OUTPUTS[o][1] for o in outs)
    inputs = ("q", "qd", "qdd")[:need + 1]
    flat = [sympy.sympify(e) for k in outs for e in exprs[k].flat]
    joint = set(q) | (set(qd) if need >= 1 else set()) | (set(qdd) if need >= 2 else set())
    free = {e for e in subtrees(flat) if isinstance(e, sympy.Symbol)}
    params = tuple(sorted(free - set(q) - set(qd) - set(qdd), key=lambda s: _natural_key(s.name)))
    bad = (free - set(params)) - joint
    if bad:                                                        # pragma: no cover - guarded by `need`
        raise ModelError(f"outputs depend on {sorted(map(str, bad))} that are not inputs")
    taken = {s.name for s in free} | qnames
    program, reduced = straight_line(flat, q, taken)
    allowed = set(params) | joint
    for s, e in program:
        _check_atoms(e, allowed)
        allowed.add(s)
    for e in reduced:
        _check_atoms(sympy.sympify(e), allowed)
    out_exprs, k = {}, 0
    for o in outs:
        shape = raw[o].shape
        n = raw[o].size
        arr = np.empty(n, dtype=object)
        arr[:] = [sympy.sympify(e) for e in reduced[k:k + n]]
        out_exprs[o] = arr.reshape(shape)
        k += n
    t3 = time.perf_counter()
    return Derivation(model=model, outputs=outs, body=model.names[b], frame=frame, q=q, qd=qd, qdd=qdd,
                      params=params, inputs=inputs, program=program, exprs=out_exprs, raw=raw,
                      timings={"kinematics": t1 - t0, "simplify": t2 - t1, "cse": t3 - t2})
