"""The command ``symbolic``: a body's closed forms (the tree's recursion run on SymPy symbols), or a closed
loop's equations Φ(q) = 0 (:func:`linkwork.constraint_equations`), simplified and printed.

A body's forms are printed one of three ways (``--simplify``): ``fourier``/``trigsimp`` (simplified, in the
slides' s12/c123 notation; costly beyond ~4 joints), ``cse`` (the straight-line program of
:func:`linkwork.codegen.derive`: named sines and cosines, then ``t_k = …`` assignments the outputs use;
linear in the number of bodies, ~1 s for a 6-axis arm) or ``none`` (written out).  ``auto`` takes
``fourier`` while the body's raw pose has at most :data:`AUTO_CSE_OPS` operations, ``cse`` beyond.

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_symbolic(p)
>>> p.parse_args(["planar_3r", "--only", "pose"]).only
['pose']
"""

from __future__ import annotations

import argparse

from .. import progress, report
from ..errors import InputError
from ..kinematics import kinematics
from ..loops import constraint_equations
from .common import print_text, use_unicode
from .loaded import load, one_body

__all__ = ["configure_symbolic", "run_symbolic", "AUTO_CSE_OPS"]

#: ``--simplify auto``: above this many operations (``sympy.count_ops``) in the raw R and p of the body,
#: print the CSE program instead of simplifying (planar 3R: 137, SCARA: 146, 6-axis arms: 1,900-2,500)
AUTO_CSE_OPS = 500

_LATEX_NAMES = {"R": "R", "p": "p", "ω": r"\omega", "v": "v", "α": r"\alpha", "a": "a"}
_ASCII_NAMES = {"ω": "w", "α": "alpha"}


def configure_symbolic(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name (e.g. planar_3r)")
    p.add_argument("--body", metavar="B", help="the body whose closed forms to print (trees: default the last body; "
                                               "closed loops: the loop equations, and this body's forms if given)")
    p.add_argument("--frame", choices=("ground", "body"), default="ground",
                   help="express ω, v, α, a in the ground frame (default) or in the body's own frame")
    p.add_argument("--only", action="append", choices=("pose", "velocity", "acceleration"),
                   help="print only these quantities (repeatable; default all three)")
    p.add_argument("--simplify", choices=("auto", "fourier", "trigsimp", "cse", "none"), default="auto",
                   help="simplification: auto (for a body: fourier and the s12/c123 notation when its pose is "
                        f"small, at most {AUTO_CSE_OPS} operations, else cse; trigsimp for loop equations), "
                        "fourier, trigsimp, cse (a straight-line program of common subexpressions, fast and "
                        "compact, e.g. for 6-axis arms) or none (written out)")
    p.add_argument("--latex", action="store_true", help="print LaTeX instead of terminal text")
    p.add_argument("--ascii", action="store_true", help="plain ASCII text (default: Unicode if the terminal has it)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _loop_lines(ctx, args, uni: bool) -> list:
    """The loop-closure rows Φ_k = 0, each named by what it constrains."""
    from .. import symbolic             # SymPy: imported by the command, not by `linkwork --help`
    Phi, _ = constraint_equations(ctx.mech)
    method = "trigsimp" if args.simplify in ("auto", "cse") else args.simplify
    with progress.bar(None, "simplifying the loop equations", enabled=not args.quiet, tick=True) as b:
        b.set(method)
        rows = symbolic.tidy(Phi if method == "none" else symbolic.simplify(Phi, method=method))
    out = ["", f"Loop-closure equations Φ(q) = 0: {len(rows)} rows in the tree coordinates "
               f"{', '.join(ctx.q_names)} (actuated: {', '.join(ctx.actuated)})"]
    for k, (label, e) in enumerate(zip(ctx.lm.row_labels, rows), start=1):
        zero = e == 0
        if args.latex:
            out.append(f"\\Phi_{{{k}}} \\equiv 0 \\quad \\text{{({label}; a dependent row)}}" if zero else
                       f"\\Phi_{{{k}}} = {symbolic.latex(e)} = 0 \\quad \\text{{({label})}}")
        else:
            head = f"Φ{str(k).translate(report.SUBSCRIPT)}" if uni else f"Phi{k}"
            if zero:
                out.append(f"  {head} [{label}]: identically 0 (a dependent row)")
            else:
                out += report.equation_lines(f"{head} [{label}]", symbolic.to_text(e, uni))
    return out


def _quantities(kin, b: int, only, own: bool) -> list:
    """(symbol, description, expression array) of each quantity asked for."""
    fr = "its own frame" if own else "the ground frame"
    out = []
    if "pose" in only:
        out += [("R", "orientation R (columns: the body's axes in the ground frame)", kin.R_WB[b]),
                ("p", "origin p in the ground frame [m]", kin.p_WB[b])]
    if "velocity" in only:
        w, v = (kin.w_WB_B[b], kin.v_WB_B[b]) if own else (kin.w_WB_W[b], kin.v_WB_W[b])
        out += [("ω", f"angular velocity ω in {fr} [rad/s]", w), ("v", f"origin velocity v in {fr} [m/s]", v)]
    if "acceleration" in only:
        al, a = (kin.alpha_WB_B[b], kin.a_WB_B[b]) if own else (kin.alpha_WB_W[b], kin.a_WB_W[b])
        out += [("α", f"angular acceleration α in {fr} [rad/s²]", al),
                ("a", f"origin acceleration a in {fr} [m/s²]", a)]
    return out


def _quantity_lines(sym_name: str, e, latex: bool, uni: bool) -> list:
    from .. import symbolic
    if latex:
        return [f"{_LATEX_NAMES[sym_name]} = {symbolic.latex(e)}"]
    if e.ndim == 2:
        return report.matrix_lines(sym_name, [[symbolic.to_text(x, uni) for x in row] for row in e])
    label = sym_name if uni else _ASCII_NAMES.get(sym_name, sym_name)
    return report.vector_lines(label, [symbolic.to_text(x, uni) for x in e], symbolic.to_text(e, uni))


def choose_method(asked: str, kin, b: int) -> str:
    """``--simplify`` for a body: ``auto`` is fourier while R and p of body ``b`` are small, else cse."""
    if asked != "auto":
        return asked
    import sympy

    ops = sum(sympy.count_ops(e) for e in (*kin.R_WB[b].flat, *kin.p_WB[b].flat))
    return "fourier" if ops <= AUTO_CSE_OPS else "cse"


_CSE_OUTPUTS = {"pose": ("R", "p"), "velocity": ("w", "v"), "acceleration": ("alpha", "a")}


def _program_lines(d, args, uni: bool) -> list:
    """The assignments of a :class:`~linkwork.codegen.Derivation`, one per line (LaTeX: one aligned block)."""
    import sympy

    from .. import symbolic
    prog = [(s, symbolic.tidy(e)) for s, e in d.program]
    ops = d.count_ops()
    head = [f"  as a straight-line program (linkwork.codegen.derive): {len(prog)} assignments, {ops.after} operations "
            f"({ops.before} written out); s1 = sin(q1), t_k: shared subterms"]
    if args.latex:
        rows = [f"{sympy.latex(s)} &= {symbolic.latex(e)}" for s, e in prog]
        return head + ["", "\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}"]
    return head + [""] + [f"  {symbolic.to_text(s, uni)} = {symbolic.to_text(e, uni)}" for s, e in prog]


def _cse_quantities(ctx, body: str, only, args, bar):
    """(lines of the program, [(symbol, description, expressions in the program's names)]) from ``derive``."""
    from ..codegen import derive

    outs = tuple(o for k in ("pose", "velocity", "acceleration") if k in only for o in _CSE_OUTPUTS[k])
    bar.set("common subexpressions")
    d = derive(ctx.tree, outputs=outs, body=body, frame="local" if args.frame == "body" else "world")
    fake = _Forms(d.exprs)
    quants = _quantities(fake, 0, only, args.frame == "body")
    return _program_lines(d, args, uni=use_unicode(args) and not args.latex), quants


class _Forms:
    """The outputs of a Derivation under the names ``_quantities`` reads (index 0 = the body)."""

    def __init__(self, exprs: dict):
        get = lambda k: [exprs.get(k)]                     # noqa: E731
        self.R_WB, self.p_WB = get("R"), get("p")
        self.w_WB_W = self.w_WB_B = get("w")
        self.v_WB_W = self.v_WB_B = get("v")
        self.alpha_WB_W = self.alpha_WB_B = get("alpha")
        self.a_WB_W = self.a_WB_B = get("a")


def _body_lines(ctx, args, uni: bool) -> list:
    """The closed forms of one body: the tree's kinematics on the joint symbols, simplified (or as a program)."""
    from .. import symbolic
    body = one_body(ctx, args.body)
    tree = ctx.tree
    only = args.only or ["pose", "velocity", "acceleration"]
    q, qd, qdd = symbolic.joint_symbols(tree)
    need_v = "velocity" in only or "acceleration" in only
    b = tree.body_index(body)
    with progress.bar(1 + 2 * len(only), f"symbolic {body}", enabled=not args.quiet, unit="step",
                      tick=True) as bar:
        bar.set("kinematics")
        method = args.simplify if args.simplify != "auto" else choose_method("auto", kinematics(tree, q), b)
        if method != "cse":                             # derive runs the recursion itself
            kin = kinematics(tree, q, qd if need_v else None, qdd if "acceleration" in only else None)
        bar.update()
        sym = lambda arr: ", ".join(symbolic.to_text(s, uni) for s in arr)   # noqa: E731
        out = ["", f"Closed forms of body {body!r} in the coordinates q = ({sym(q)})"
                   + (f", rates ({sym(qd)})" if need_v else "")
                   + (f", accelerations ({sym(qdd)})" if "acceleration" in only else "")]
        if method == "cse":
            lines, quants = _cse_quantities(ctx, body, only, args, bar)
            out += lines
        else:
            quants = _quantities(kin, b, only, args.frame == "body")
            if method != "none":
                out.append("  s12 = sin(q1 + q2), c123 = cos(q1 + q2 + q3), …: the digits are positions in that "
                           "list".replace("…", "..." if not uni else "…"))
        for sym_name, what, arr in quants:
            bar.set(f"{method} {sym_name}")
            arr = symbolic.tidy(arr if method in ("none", "cse") else symbolic.compact(arr, q, method=method))
            out += ["", what] + _quantity_lines(sym_name, arr, args.latex, uni)
            bar.update()
    return out


def _symbolic_text(lines: list, uni: bool, latex: bool) -> str:
    """The symbolic command's lines; with --latex the explanations become LaTeX comments (% …)."""
    if latex:
        lines = [s if not s or s.startswith("\\Phi") or "\\begin{" in s else "% " + s.strip() for s in lines]
    text = "\n".join(lines) + "\n"
    return text if uni else report.ascii_text(text)


def run_symbolic(args: argparse.Namespace) -> int:
    ctx = load(args.file)
    uni = use_unicode(args) and not args.latex
    out = [ctx.title()]
    if ctx.closed:
        out += _loop_lines(ctx, args, uni)
        if not args.body:
            print_text(_symbolic_text(out, uni, args.latex))
            return 0
    out += _body_lines(ctx, args, uni)
    print_text(_symbolic_text(out, uni, args.latex))
    return 0
