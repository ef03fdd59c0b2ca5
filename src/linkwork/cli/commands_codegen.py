"""The command ``codegen``: a body's kinematics as a standalone NumPy, Numba or C function.

The program is :func:`linkwork.codegen.derive`'s (the library's one recursion on SymPy
symbols, then common subexpressions: linear in the number of bodies), written by
:meth:`~linkwork.codegen.Derivation.to_numpy_source`, ``to_numba_source`` or ``to_c_source``.
``--what`` picks the outputs (repeatable): pose → R, p; velocity → w, v; acceleration →
alpha, a; jacobian → J (6, nq), in the order asked.  The source goes to stdout, or to
``-o FILE`` (written whole or not at all) with one summary line.

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_codegen(p)
>>> a = p.parse_args(["puma560", "--lang", "c", "--what", "pose", "--what", "jacobian"])
>>> a.lang, outputs_of(a.what)
('c', ('R', 'p', 'J'))
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import progress
from ..errors import InputError
from .common import OutputFile, check_suffix, print_text
from .loaded import load, one_body

__all__ = ["configure_codegen", "run_codegen", "outputs_of", "WHAT"]

#: ``--what`` -> the outputs of :func:`linkwork.codegen.derive`
WHAT = {"pose": ("R", "p"), "velocity": ("w", "v"), "acceleration": ("alpha", "a"), "jacobian": ("J",)}
_SUFFIX = {"numpy": ("py",), "numba": ("py",), "c": ("c", "h")}


def configure_codegen(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name (e.g. puma560)")
    p.add_argument("--lang", choices=("numpy", "numba", "c"), default="numpy",
                   help="numpy: a batched NumPy function; numba: the same with a compiled kernel; c: C99 "
                        "functions NAME(q, …, out) and NAME_batch(n, q, …, out) (default numpy)")
    p.add_argument("--what", action="append", choices=tuple(WHAT),
                   help="outputs (repeatable, in this order): pose (R, p), velocity (w, v), acceleration "
                        "(alpha, a), jacobian (J, 6 x nq; rows linear then angular) (default pose, velocity, "
                        "acceleration)")
    p.add_argument("--body", metavar="B", help="the body (default the last body of the tree)")
    p.add_argument("--frame", choices=("ground", "body"), default="ground",
                   help="vectors (and J) in the ground frame (default) or in the body's own frame")
    p.add_argument("--name", default="kinematics", help="the generated function's name (default kinematics)")
    p.add_argument("-o", "--output", metavar="FILE", help="write the source here (.py, or .c for --lang c) "
                                                          "instead of to stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def outputs_of(what) -> tuple:
    """The ``derive`` outputs for the ``--what`` list (default pose, velocity, acceleration), repeats dropped."""
    out = []
    for w in what or ("pose", "velocity", "acceleration"):
        out += [o for o in WHAT[w] if o not in out]
    return tuple(out)


def _source(d, lang: str, name: str) -> str:
    if lang == "c":
        return d.to_c_source(name)
    return d.to_numba_source(name) if lang == "numba" else d.to_numpy_source(name)


def run_codegen(args: argparse.Namespace) -> int:
    from ..codegen import derive

    if args.output is not None:
        check_suffix(args.output, _SUFFIX[args.lang], "-o")
    if not args.name.isidentifier():
        raise InputError(f"--name {args.name!r} is not an identifier")
    ctx = load(args.file)
    tree = ctx.tree
    body = one_body(ctx, args.body)
    outs = outputs_of(args.what)
    out_file = OutputFile(args.output, "-o") if args.output is not None else None
    try:
        with progress.bar(2, f"codegen {body}", enabled=not args.quiet, unit="step", tick=True) as bar:
            bar.set("kinematics and common subexpressions")
            d = derive(tree, outputs=outs, body=body, frame="local" if args.frame == "body" else "world")
            bar.update()
            bar.set(f"{args.lang} source")
            src = _source(d, args.lang, args.name)
            bar.update()
        if out_file is None:
            print_text(src)
            return 0
        out_file.write(lambda path: Path(path).write_text(src, encoding="utf-8"))
    finally:
        if out_file is not None:
            out_file.discard()
    ops = d.count_ops()
    print_text(f"wrote {args.output}: {args.lang} {args.name}({', '.join(d.inputs + tuple(map(str, d.params)))}) "
               f"-> {', '.join(outs)} of {body!r}; {len(d.program)} assignments, {ops.after} operations "
               f"({ops.before} written out)\n")
    return 0
