"""The command ``symbolic``: a body's closed forms (the tree's recursion run on SymPy symbols), or a closed
loop's equations Φ(q) = 0 (:func:`linkwork.constraint_equations`), simplified and printed.

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_symbolic(p)
>>> p.parse_args(["planar_3r", "--only", "pose"]).only
['pose']
"""

from __future__ import annotations

import argparse

from .. import report, symbolic
from ..errors import InputError
from ..kinematics import kinematics
from ..loops import constraint_equations
from .common import print_text, use_unicode
from .loaded import load

__all__ = ["configure_symbolic", "run_symbolic"]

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
    p.add_argument("--simplify", choices=("auto", "fourier", "trigsimp", "none"), default="auto",
                   help="simplification: auto (fourier and the s12/c123 notation for a body, trigsimp for loop "
                        "equations), fourier, trigsimp, or none (raw and fast, e.g. for 6-axis arms)")
    p.add_argument("--latex", action="store_true", help="print LaTeX instead of terminal text")
    p.add_argument("--ascii", action="store_true", help="plain ASCII text (default: Unicode if the terminal has it)")


def _loop_lines(ctx, args, uni: bool) -> list:
    """The loop-closure rows Φ_k = 0, each named by what it constrains."""
    Phi, _ = constraint_equations(ctx.mech)
    method = "trigsimp" if args.simplify == "auto" else args.simplify
    rows = report.tidy(Phi if method == "none" else symbolic.simplify(Phi, method=method))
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
    if latex:
        return [f"{_LATEX_NAMES[sym_name]} = {symbolic.latex(e)}"]
    if e.ndim == 2:
        return report.matrix_lines(sym_name, [[symbolic.to_text(x, uni) for x in row] for row in e])
    label = sym_name if uni else _ASCII_NAMES.get(sym_name, sym_name)
    return report.vector_lines(label, [symbolic.to_text(x, uni) for x in e], symbolic.to_text(e, uni))


def _body_lines(ctx, args, uni: bool) -> list:
    """The closed forms of one body: the tree's kinematics on the joint symbols, simplified."""
    body = args.body or (ctx.bodies[-1] if ctx.bodies else None)
    tree = ctx.tree
    if body is None or body not in tree.names or body == "ground":
        raise InputError(f"--body: no body named {body!r}; bodies are {', '.join(ctx.bodies)}")
    only = args.only or ["pose", "velocity", "acceleration"]
    q, qd, qdd = symbolic.joint_symbols(tree)
    need_v = "velocity" in only or "acceleration" in only
    kin = kinematics(tree, q, qd if need_v else None, qdd if "acceleration" in only else None)
    method = "fourier" if args.simplify == "auto" else args.simplify

    def simp(x):
        return report.tidy(x if method == "none" else symbolic.compact(x, q, method=method))

    sym = lambda arr: ", ".join(symbolic.to_text(s, uni) for s in arr)   # noqa: E731
    out = ["", f"Closed forms of body {body!r} in the coordinates q = ({sym(q)})"
               + (f", rates ({sym(qd)})" if need_v else "")
               + (f", accelerations ({sym(qdd)})" if "acceleration" in only else "")]
    if method != "none":
        out.append("  s12 = sin(q1 + q2), c123 = cos(q1 + q2 + q3), …: the digits are positions in that list"
                   .replace("…", "..." if not uni else "…"))
    for sym_name, what, arr in _quantities(kin, tree.body_index(body), only, args.frame == "body"):
        out += ["", what] + _quantity_lines(sym_name, simp(arr), args.latex, uni)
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
