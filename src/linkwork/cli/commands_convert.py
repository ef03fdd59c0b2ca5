"""The command ``convert``: a robot or mechanism written as URDF, MuJoCo MJCF or a linkwork mechanism file.

``linkwork convert FILE -o OUT`` reads FILE as every command does (``--lock``, ``--mimic``, ``--rename``,
``--xacro`` apply) and writes OUT by its suffix: ``.urdf`` (:func:`linkwork.io.to_urdf`: trees only),
``.xml``/``.mjcf`` (:func:`linkwork.io.to_mjcf`: closed loops as equality constraints, so the design runs
in MuJoCo) or ``.toml`` (:func:`linkwork.io.dump_mechanism`).  OUT is claimed before anything is read
and written whole or not at all.

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_convert(p)
>>> a = p.parse_args(["four_bar", "-o", "four_bar.xml"]); (a.file, a.output)
('four_bar', 'four_bar.xml')
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from ..io import dump_mechanism, mechanism_from_model, to_mjcf, to_urdf
from .common import OutputFile, check_suffix, float_arg, print_text
from .loaded import load

__all__ = ["configure_convert", "run_convert"]


def configure_convert(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml, .urdf, .xacro, MJCF .xml or .ets file, or a shipped file's name")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="the file to write: .urdf (trees), .xml or .mjcf (MuJoCo; loops as equality constraints) "
                        "or .toml (a linkwork mechanism file)")
    p.add_argument("--name", help="the robot / model name written (default: the output file's name)")
    p.add_argument("--radius", type=float_arg, metavar="R",
                   help="MJCF: radius of the generated geoms (default: 2%% of the mechanism's size)")


def _text(ctx, suffix: str, name: str, radius) -> str:
    if suffix == ".urdf":
        if ctx.closed:
            raise InputError(f"{ctx.source} has closed loops (cut at {', '.join(ctx.cut_joints)}); URDF describes "
                             "trees only: write MJCF (-o OUT.xml), whose equality constraints hold the loops")
        return to_urdf(ctx.tree, name=name)
    if suffix == ".toml":
        return dump_mechanism(ctx.mech if ctx.mech is not None else mechanism_from_model(ctx.tree, name))
    if radius is not None and not radius > 0:
        raise InputError(f"--radius must be a positive length, got {radius:g}")
    return to_mjcf(ctx.mech if ctx.closed else ctx.tree, name=name,
                   **({} if radius is None else {"radius": radius}))


def run_convert(args: argparse.Namespace) -> int:
    check_suffix(args.output, ("urdf", "xml", "mjcf", "toml"), "-o")
    with OutputFile(args.output, "-o") as out:
        ctx = load(args.file)
        name = args.name or Path(args.output).name.split(".")[0] or ctx.name
        text = _text(ctx, Path(args.output).suffix.lower(), name, args.radius)
        out.write(lambda path: Path(path).write_text(text, encoding="utf-8"))
    print_text(f"wrote {args.output}: {ctx.title()}\n")
    return 0
