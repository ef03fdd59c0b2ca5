"""The ``linkwork`` command line: parse, call the library, print.  No mathematics here.

Each subcommand is one :class:`Command` in :data:`COMMANDS`: a name, a one-line
help, a function that adds its arguments to its subparser, and a function that
runs it with the parsed arguments and returns the exit status.  Adding a
subcommand means appending one entry.  The commands live in ``commands_*.py``
(:mod:`~linkwork.cli.commands_basic`: demo, analyze, mobility;
:mod:`~linkwork.cli.commands_loops`: solve, modes; :mod:`~linkwork.cli.commands_symbolic`;
:mod:`~linkwork.cli.commands_pictures`: plot, animate; :mod:`~linkwork.cli.commands_sweep`),
what they share in :mod:`~linkwork.cli.common` (reading values, options, printing) and
:mod:`~linkwork.cli.loaded` (a loaded file and the document entries of results).
Tables, JSON documents and pictures are laid out by :mod:`linkwork.report`; the
commands are documented in ``docs/cli.md`` and the JSON schema in ``docs/json.md``.

Any error is reported as one line on stderr, ``linkwork: error: …``, with exit
status 2 (``--debug`` shows the traceback instead); a warning of the library
(a singularity, a path that stops) is one line ``linkwork: warning: …``.

>>> main(["--version"])
linkwork 0.1.0
0
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from dataclasses import dataclass
from typing import Callable, Sequence

from ..report import package_version
from .common import EXIT_ERROR, MINUS, PROG, Parser, UsageError, dedupe, one_line, protect_values

__all__ = ["Command", "COMMANDS", "build_parser", "main"]


@dataclass(frozen=True)
class Command:
    """A subcommand: ``configure(parser)`` adds its arguments, ``run(args) -> int`` runs it — the functions
    ``configure_<entry>`` and ``run_<entry>`` of ``linkwork.cli.<module>``, imported when the command is
    used (``linkwork --help`` imports none of them)."""

    name: str
    help: str
    module: str
    entry: str

    @property
    def configure(self) -> Callable[[argparse.ArgumentParser], None]:
        return getattr(importlib.import_module(f"{__name__}.{self.module}"), f"configure_{self.entry}")

    @property
    def run(self) -> Callable[[argparse.Namespace], int]:
        return getattr(importlib.import_module(f"{__name__}.{self.module}"), f"run_{self.entry}")


COMMANDS: list[Command] = [
    Command("demo", "the lecture's examples end to end: the planar 3R (symbolic and numeric), the 3-RPS, a picture",
            "commands_basic", "demo"),
    Command("analyze", "pose, ω, v, α, a of every body and point of a tree for given q, q̇, q̈",
            "commands_basic", "analyze"),
    Command("solve", "closed loops: the passive joints for given actuated ones, then every body's pose and motion",
            "commands_loops", "solve"),
    Command("modes", "real assembly modes for given actuated values, numbered, with how they were found",
            "commands_loops", "modes"),
    Command("mobility", "Grübler–Kutzbach and rank mobility, and what they mean",
            "commands_basic", "mobility"),
    Command("symbolic", "closed-form pose, velocity and acceleration of a body, or the loop equations",
            "commands_symbolic", "symbolic"),
    Command("codegen", "a body's kinematics as a standalone NumPy, Numba or C function (the CSE program)",
            "commands_codegen", "codegen"),
    Command("plot", "draw the mechanism in 3D (bodies as links, joints marked) to a .png/.svg/.pdf",
            "commands_pictures", "plot"),
    Command("animate", "an animation (.gif) along a trajectory of actuated inputs, following one assembly mode",
            "commands_pictures", "animate"),
    Command("sweep", "sample inputs over ranges and write the outputs to a CSV (with a progress bar and plots)",
            "commands_sweep", "sweep"),
    Command("ik", "inverse kinematics of a tree robot: the joint values that put a frame at a target pose",
            "commands_ik", "ik"),
    Command("view", "an interactive 3-D viewer in the browser: a slider per actuated joint, loops solved live",
            "commands_view", "view"),
    Command("convert", "write a robot or mechanism as URDF, MuJoCo MJCF (loops as equality constraints) or .toml",
            "commands_convert", "convert"),
]


def build_parser(only: str | None = "all") -> argparse.ArgumentParser:
    """The top-level parser with one subparser per entry of :data:`COMMANDS`, each configured (its module
    imported) when ``only`` is "all" or its name; the others are listed with their help only."""
    parser = Parser(prog=PROG, description="Position, velocity and acceleration of multi-body systems.")
    parser.add_argument("--version", action="version", version=f"{PROG} {package_version()}")
    parser.add_argument("--debug", action="store_true", help="show a traceback on errors")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show a traceback on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help, parents=[common])
        if only not in ("all", cmd.name):
            continue
        cmd.configure(p)
        if any(a.dest == "file" for a in p._actions):            # a command that reads a model file
            p.add_argument("--rename", nargs="+", metavar="OLD=NEW",
                           help="URDF: read link OLD as body NEW (e.g. a link named 'ground', linkwork's body 0)")
            p.add_argument("--mimic", choices=("error", "independent", "coupled"), default="error",
                           help="URDF <mimic> joints: refuse them (default), give each its own coordinate, "
                                "or keep them coupled (multiplier·q_ref + offset, no coordinate of their own)")
            p.add_argument("--xacro", nargs="*", metavar="NAME=VALUE",
                           help="expand a .xacro file first, with these <xacro:arg> values (the 'xacro' extra; "
                                "xacro evaluates the file's expressions: only for files you trust)")
            p.add_argument("--lock", nargs="+", metavar="NAME=VALUE",
                           help="URDF: fix joint coordinate NAME at VALUE (rad or length; e.g. finger_joint1=0.02): "
                                "it is no longer a coordinate")
        p.set_defaults(_run=cmd.run)
    return parser


def _err(msg: str) -> int:
    print(f"{PROG}: error: {msg}", file=sys.stderr)
    return EXIT_ERROR


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 on success, 2 on any error)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        args = build_parser(_command_of(argv)).parse_args(protect_values(argv))
    except UsageError as e:
        return _err(f"{e} (see '{PROG} --help')".replace(MINUS, "-"))
    except SystemExit as e:            # --help, --version
        return e.code if isinstance(e.code, int) else 0
    if getattr(args, "_run", None) is None:
        return _err(f"no command given; choose one of: {', '.join(c.name for c in COMMANDS)} "
                    f"(see '{PROG} --help')")
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        args.recorded_warnings = rec           # a JSON document lists the warnings recorded so far
        try:
            return _run(args, debug)
        finally:
            for m in dedupe(one_line(w.message, warning=True) for w in rec):
                print(f"{PROG}: warning: {m}", file=sys.stderr)


def _command_of(argv) -> str | None:
    """The subcommand named in ``argv`` (the first word that is not an option), None when there is none."""
    return next((a for a in argv if not a.startswith("-")), None)


def _run(args, debug: bool) -> int:
    from .loaded import URDF_OPTIONS, urdf_options
    token = None
    try:
        if hasattr(args, "mimic"):
            token = URDF_OPTIONS.set(urdf_options(args.rename, args.mimic, args.lock, args.xacro))
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:            # e.g. `linkwork demo | head`: the reader left; not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except Exception as e:
        if debug or getattr(args, "debug", False):
            raise
        return _err(one_line(e))
    finally:
        if token is not None:
            URDF_OPTIONS.reset(token)


if __name__ == "__main__":   # pragma: no cover
    sys.exit(main())
