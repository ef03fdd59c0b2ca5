"""The ``linkwork`` command line: parse, call the library, print.  No mathematics here.

Each subcommand is one :class:`Command` in :data:`COMMANDS`: a name, a one-line
help, a function that adds its arguments to its subparser, and a function that
runs it with the parsed arguments and returns the exit status.  Adding a
subcommand means appending one entry.  Tables, JSON documents and pictures are
laid out by :mod:`linkwork.report`; the commands are documented in
``docs/cli.md`` and the JSON schema in ``docs/json.md``.

Any error is reported as one line on stderr, ``linkwork: error: …``, with exit
status 2 (``--debug`` shows the traceback instead); a warning of the library
(a singularity, a path that stops) is one line ``linkwork: warning: …``.

>>> main(["--version"])
linkwork 0.1.0
0
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

__all__ = ["Command", "COMMANDS", "build_parser", "main"]

PROG = "linkwork"
EXIT_ERROR = 2
_MINUS = "\u2212"        # a leading '-' of a value such as -pi/4 is carried as '−' past argparse


class _UsageError(Exception):
    """A command-line usage error found by argparse."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting, so errors stay one line."""

    def error(self, message):
        raise _UsageError(message)


@dataclass(frozen=True)
class Command:
    """A subcommand: ``configure(parser)`` adds its arguments, ``run(args) -> int`` runs it."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


# ====================================================================== shared helpers
def _input_error(msg: str):
    from .errors import InputError

    return InputError(msg)


def _load(source: str):
    """The mechanism of a .toml or .urdf file, or of a shipped file's bare name (``three_rps``)."""
    from .io import load_mechanism

    return load_mechanism(source)


class _Loaded:
    """A loaded mechanism with the names the commands need (no computation beyond compiling)."""

    def __init__(self, source: str):
        self.source = source
        self.mech = _load(source)
        self.lm = self.mech.compile()
        self.tree = self.lm.tree
        self.closed = self.lm.n_constraints > 0
        self.q_names = list(self.tree.q_names)
        self.kind = dict(zip(self.q_names, self.lm.coordinate_kinds()))
        self.actuated = list(self.lm.actuated_names)
        self.bodies = list(self.mech.bodies[1:])
        self.points = list(self.mech.points)
        self.point_frames = list(self.mech.point_frames)

    def joint_kind(self, name: str) -> str:
        if name in getattr(self.mech, "driven_distances", {}):
            return "P"                      # a driven distance is a length, like a prismatic joint's
        return self.mech.joint(name).type

    def input_names(self) -> list:
        """The values a user sets: the actuated joints of a closed-loop mechanism, every coordinate of a tree."""
        return self.actuated if self.closed else self.q_names

    def input_kinds(self) -> dict:
        return {n: (self.joint_kind(n) if self.closed else self.kind[n]) for n in self.input_names()}

    def info(self) -> dict:
        return {"name": self.mech.name, "source": self.source, "closed_loops": self.closed,
                "coordinates": self.q_names, "actuated": self.actuated, "bodies": self.bodies,
                "cut_joints": [j.name for j in self.lm.cut_joints]}

    def title(self) -> str:
        parts = []
        if self.lm.cut_joints:
            parts.append(f"cut at {', '.join(j.name for j in self.lm.cut_joints)}")
        if self.mech.distances:
            parts.append(f"{len(self.mech.distances)} distance constraint(s)")
        driven = getattr(self.mech, "driven_distances", {})
        if driven:
            parts.append(f"{len(driven)} driven distance(s)")
        what = f"closed loops ({'; '.join(parts)})" if self.closed else "a tree (no loops)"
        name = self.mech.name if self.mech.name == self.source else f"{self.mech.name} ({self.source})"
        return f"{name}: {what}; {len(self.q_names)} coordinates"


def _number(text: str, what: str) -> float:
    """A value from the command line: a number or an expression of the files' grammar (pi/4, sqrt(2)/2)."""
    from .io.expressions import evaluate

    t = text.strip()
    if t.startswith(_MINUS):
        t = "-" + t[1:]
    try:
        v = float(t)
    except ValueError:
        pass
    else:
        if not math.isfinite(v):
            raise _input_error(f"{what}: {text!r} is not a finite number")
        return v
    try:
        return evaluate(t, {})
    except Exception as e:
        why = str(e).split(";")[0]
        raise _input_error(f"{what}: cannot read {text.replace(_MINUS, '-')!r} as a number or an expression "
                           f"such as pi/4 or sqrt(2)/2 ({why})") from None


def _float(text: str) -> float:
    """argparse type: a float, accepting the '−' that carries a leading minus."""
    return float(text.replace(_MINUS, "-", 1) if text.startswith(_MINUS) else text)


_float.__name__ = "float"          # argparse names the type in its message: "invalid float value: 'x'"


def _values(tokens, names: Sequence[str], kinds: Mapping[str, str], what: str, deg: bool = False,
            partial: bool = False) -> dict:
    """``name=value`` pairs or bare values in the order of ``names`` -> {name: value in SI units}.

    With ``deg`` the values of revolute (R) names are degrees (and converted to rad).
    ``partial``: names may be left out (the caller supplies a default)."""
    if not tokens:
        return {}
    tokens = list(tokens)
    pairs = [t for t in tokens if "=" in t]
    if pairs and len(pairs) != len(tokens):
        raise _input_error(f"{what}: give either name=value pairs or bare values in the order "
                           f"{', '.join(names)}, not a mix")
    out: dict = {}
    if pairs:
        for t in tokens:
            n, _, v = t.partition("=")
            n = n.strip()
            if n not in names:
                raise _input_error(f"{what}: unknown name {n!r}; the names are {', '.join(names) or '(none)'}")
            if n in out:
                raise _input_error(f"{what}: {n!r} is given twice")
            out[n] = _number(v, f"{what} {n}")
    else:
        if len(tokens) != len(names):
            raise _input_error(f"{what}: expected {len(names)} values ({', '.join(names)}), got {len(tokens)}"
                               + ("; or name=value pairs for some of them" if partial else ""))
        out = {n: _number(t, f"{what} {n}") for n, t in zip(names, tokens)}
    if not partial:
        missing = [n for n in names if n not in out]
        if missing:
            raise _input_error(f"{what}: missing {', '.join(missing)} (give all of {', '.join(names)})")
    if deg:
        out = {n: (math.radians(v) if kinds.get(n) == "R" else v) for n, v in out.items()}
    return out


def _print(text: str) -> None:
    sys.stdout.write(text)
    sys.stdout.flush()


def _unicode(args) -> bool:
    if getattr(args, "ascii", False):
        return False
    from .demo import _supports_unicode

    return _supports_unicode(sys.stdout)


def _caught() -> list:
    """Messages of the warnings recorded so far in this run (for a JSON document's ``warnings``)."""
    return _dedupe(_one_line(w.message, warning=True) for w in (_WARNINGS if _WARNINGS is not None else []))


def _dedupe(msgs) -> list:
    out = []
    for m in msgs:
        if m not in out:
            out.append(m)
    return out


_WARNINGS: list | None = None      # the warnings recorded while a command runs (set by main)


# ---------------------------------------------------------------------- state documents
def _rigid(kin, name: str, frame: str) -> dict:
    from . import report

    b = kin.index(name)
    w = v = al = a = None
    if kin.w_WB_B is not None:
        if frame == "body":
            w, v = kin.w_WB_B[..., b, :], kin.v_WB_B[..., b, :]
            if kin.a_WB_B is not None:
                al, a = kin.alpha_WB_B[..., b, :], kin.a_WB_B[..., b, :]
        else:
            w, v = kin.w_WB_W[..., b, :], kin.v_WB_W[..., b, :]
            if kin.a_WB_B is not None:
                al, a = kin.alpha_WB_W[..., b, :], kin.a_WB_W[..., b, :]
    return report.rigid_entry(name, kin.R_WB[..., b, :, :], kin.p_WB[..., b, :], w, v, al, a,
                              "ground" if frame == "ground" else name)


def _point(ctx: _Loaded, kin, name: str, frame: str) -> dict:
    from . import report
    from .points import point_kinematics

    body, xyz = ctx.mech.points[name]
    pk = point_kinematics(kin, body, xyz, expressed_in="world" if frame == "ground" else body)
    return report.point_entry(name, body, pk.p, pk.v, pk.a, "ground" if frame == "ground" else body)


def _point_frame(ctx: _Loaded, kin, name: str):
    """The :class:`linkwork.platform.PointFrame` of a point frame of the mechanism."""
    import numpy as np

    from .platform import frame_from_points
    from .points import point_kinematics

    pts, xi, sense = ctx.mech.point_frames[name]
    pks = [point_kinematics(kin, *ctx.mech.points[p]) for p in pts]
    P = np.stack([pk.p for pk in pks], -2)
    V = None if pks[0].v is None else np.stack([pk.v for pk in pks], -2)
    A = None if pks[0].a is None else np.stack([pk.a for pk in pks], -2)
    return frame_from_points(P, V, A, x_point=xi, x_sense=sense)


def _point_frame_entry(ctx: _Loaded, kin, name: str, frame: str) -> dict:
    from . import report
    from .so3 import matvec, transpose

    f = _point_frame(ctx, kin, name)
    pts = ctx.mech.point_frames[name][0]
    if frame == "ground":
        w, v, al, a = f.w_space, f.pd, f.alpha_space, f.pdd
    else:
        Rt = transpose(f.R)
        w, al = f.w_body, f.alpha_body
        v = None if f.pd is None else matvec(Rt, f.pd)
        a = None if f.pdd is None else matvec(Rt, f.pdd)
    return report.rigid_entry(name, f.R, f.p, w, v, al, a, "ground" if frame == "ground" else name, points=pts)


def _selection(ctx: _Loaded, bodies, points):
    """(bodies, points, point frames) to report: all, or those named by --body/--point."""
    if not bodies and not points:
        return ctx.bodies, ctx.points, ctx.point_frames
    sb, sp, sf = [], [], []
    for n in bodies or []:
        if n in ctx.bodies:
            sb.append(n)
        elif n in ctx.point_frames:
            sf.append(n)
        else:
            raise _input_error(f"--body: no body or point frame named {n!r}; bodies are {', '.join(ctx.bodies)}"
                               + (f"; point frames {', '.join(ctx.point_frames)}" if ctx.point_frames else ""))
    for n in points or []:
        if n not in ctx.points:
            raise _input_error(f"--point: no point named {n!r}; points are {', '.join(ctx.points) or '(none)'}")
        sp.append(n)
    return sb, sp, sf


def _state(ctx: _Loaded, kin, frame: str, bodies, points) -> dict:
    sb, sp, sf = _selection(ctx, bodies, points)
    return {"frame": frame,
            "bodies": [_rigid(kin, n, frame) for n in sb],
            "points": [_point(ctx, kin, n, frame) for n in sp],
            "point_frames": [_point_frame_entry(ctx, kin, n, frame) for n in sf]}


_COMPOSITE_KINDS = {"spherical": "RRR", "universal": "RR", "cylindrical": "RP", "R": "R", "P": "P", "fixed": ""}


def _coordinates(ctx: _Loaded, q_tree, qd_tree=None, qdd_tree=None, cut_values=None, roles=None) -> list:
    """One entry per coordinate, joint by joint in the mechanism's order (cut joints included)."""
    from . import report

    col = {n: i for i, n in enumerate(ctx.q_names)}
    tree_joints = {j.name for j in ctx.lm.tree_joints}
    out = []
    for j in ctx.mech.joints:
        if j.type == "fixed":
            continue
        if j.name in tree_joints:
            for c in j.coord_names:
                i = col[c]
                role = roles(c) if roles else "input"
                out.append(report.coordinate_entry(
                    c, j.name, ctx.kind[c], role, q_tree[..., i],
                    None if qd_tree is None else qd_tree[..., i], None if qdd_tree is None else qdd_tree[..., i]))
        elif cut_values is not None and j.name in cut_values:
            import numpy as np

            vals = np.atleast_1d(np.asarray(cut_values[j.name], dtype=float))
            for c, k, v in zip(j.coord_names, _COMPOSITE_KINDS[j.type], vals):
                out.append(report.coordinate_entry(c, j.name, k, "cut", v))
    for name, (pa, pb) in getattr(ctx.mech, "driven_distances", {}).items():    # a length between two points
        i = col[name]
        out.append(report.coordinate_entry(
            name, f"{pa}-{pb}", "P", roles(name) if roles else "input", q_tree[..., i],
            None if qd_tree is None else qd_tree[..., i], None if qdd_tree is None else qdd_tree[..., i]))
    return out


def _role(ctx: _Loaded):
    return lambda c: "actuated" if c in ctx.actuated else "passive"


def _add_output_options(p: argparse.ArgumentParser, frame: bool = True) -> None:
    if frame:
        p.add_argument("--frame", choices=("ground", "body"), default="ground",
                       help="express ω, v, α, a in the ground frame (default) or in each body's own frame")
        p.add_argument("--body", action="append", metavar="B",
                       help="report only this body or point frame (repeatable; default: all bodies, points, point frames)")
        p.add_argument("--point", action="append", metavar="P", help="report only this named point (repeatable)")
    p.add_argument("--json", action="store_true", help="print a JSON document (schema: docs/json.md) instead of tables")
    p.add_argument("--ascii", action="store_true", help="plain ASCII tables (default: Unicode if the terminal has it)")


def _add_loop_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", nargs="+", metavar="NAME=VALUE", required=True,
                   help="actuated joint values (rad or m), name=value or in the actuated order")
    p.add_argument("--guess", nargs="+", metavar="NAME=VALUE",
                   help="starting values of passive coordinates (selects the assembly mode; default: the file's home)")
    p.add_argument("--mode", type=int, metavar="K", help="solve for assembly mode K as numbered by 'linkwork modes'")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees (rates in °/s, °/s²)")


def _emit(args, doc: dict, text: Callable[[dict, bool], str]) -> int:
    from . import report

    doc["warnings"] = _caught()
    _print(report.to_json(doc) if args.json else text(doc, _unicode(args)))
    return 0


def _guess(ctx: _Loaded, args, actuated: Mapping):
    """The guess for solve/follow: an assembly mode (--mode), --guess over the home, or None."""
    if args.mode is not None and args.guess:
        raise _input_error("give --mode or --guess, not both")
    if args.mode is not None:
        modes = _modes(ctx, actuated)
        if not 1 <= args.mode <= len(modes):
            raise _input_error(f"--mode {args.mode}: there are {len(modes)} assembly mode(s) here, numbered "
                               f"1..{len(modes)} (see 'linkwork modes')")
        return modes[args.mode - 1]
    if not args.guess:
        return None
    if any("=" not in t for t in args.guess):
        raise _input_error(f"--guess takes name=value pairs of the coordinates {', '.join(ctx.q_names)}")
    g = _values(args.guess, ctx.q_names, ctx.kind, "--guess", args.deg, partial=True)
    return {**ctx.mech.home, **g}


def _modes(ctx: _Loaded, actuated: Mapping, n_starts: int = 200, seed: int = 0) -> list:
    from .loops import assembly_modes

    return assembly_modes(ctx.mech, actuated, n_starts=n_starts, seed=seed)


def _actuated(ctx: _Loaded, tokens, deg: bool, what: str = "--set", partial: bool = False) -> dict:
    names = ctx.actuated if ctx.closed else ctx.q_names
    kinds = {n: ctx.joint_kind(n) for n in ctx.actuated} if ctx.closed else ctx.kind
    return _values(tokens, names, kinds, what, deg, partial)


def _rates(ctx: _Loaded, tokens, deg: bool, what: str) -> dict:
    vals = _actuated(ctx, tokens, deg, what, partial=True)
    names = ctx.actuated if ctx.closed else ctx.q_names
    return {n: vals.get(n, 0.0) for n in names}


def _need_loops(ctx: _Loaded, command: str, instead: str) -> None:
    if not ctx.closed:
        raise _input_error(f"'linkwork {command}' is for closed loops, and {ctx.source} is a tree (no loops): "
                           + instead)


def _default_output(ctx: _Loaded):
    """What a table of modes or a sweep shows by default: the first point frame, else a body named
    platform, else the last named point, else the last body."""
    if ctx.point_frames:
        return ctx.point_frames[0]
    if "platform" in ctx.bodies:
        return "platform"
    if ctx.points:
        return ctx.points[-1]
    return ctx.bodies[-1] if ctx.bodies else None


# ====================================================================== demo
def _configure_demo(p: argparse.ArgumentParser) -> None:
    from .demo import DEFAULT_PICTURE, DEFAULTS

    def three(flag, key, unit):
        p.add_argument(flag, nargs=3, type=_float, metavar=("V1", "V2", "V3"), default=DEFAULTS[key],
                       help=f"{unit} (default: {' '.join(f'{v:g}' for v in DEFAULTS[key])})")

    three("--lengths", "lengths", "planar 3R link lengths l1 l2 l3 in m")
    three("--theta", "theta_deg", "planar 3R joint angles in degrees")
    three("--theta-dot", "theta_dot", "planar 3R joint rates in rad/s")
    three("--theta-ddot", "theta_ddot", "planar 3R joint accelerations in rad/s^2")
    p.add_argument("--ascii", action="store_true", help="plain ASCII output (default: Unicode if the terminal has it)")
    p.add_argument("--numeric-only", action="store_true", help="skip the symbolic part")
    p.add_argument("--picture", metavar="PATH", default=DEFAULT_PICTURE,
                   help=f"where to write the picture of both mechanisms (.png, .svg, .pdf; default: {DEFAULT_PICTURE} "
                        "in the current directory)")
    p.add_argument("--no-picture", action="store_true", help="do not write the picture")


def _run_demo(args: argparse.Namespace) -> int:
    from . import demo

    return demo.run(sys.stdout, unicode=False if args.ascii else None, numeric_only=args.numeric_only,
                    lengths=args.lengths, theta_deg=args.theta, theta_dot=args.theta_dot,
                    theta_ddot=args.theta_ddot, picture=None if args.no_picture else args.picture)


# ====================================================================== analyze
def _configure_analyze(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name (e.g. puma560)")
    p.add_argument("--q", nargs="+", required=True, metavar="Q",
                   help="joint coordinates (rad or m): in the file's coordinate order, or name=value pairs")
    p.add_argument("--qd", nargs="+", metavar="QD", help="joint rates (rad/s or m/s); names left out are 0")
    p.add_argument("--qdd", nargs="+", metavar="QDD", help="joint accelerations (rad/s² or m/s²); names left out are 0")
    p.add_argument("--deg", action="store_true", help="revolute values in degrees (°, °/s, °/s²)")
    _add_output_options(p)


def _run_analyze(args: argparse.Namespace) -> int:
    import numpy as np

    from . import report
    from .kinematics import kinematics

    ctx = _Loaded(args.file)
    qv = _values(args.q, ctx.q_names, ctx.kind, "--q", args.deg)
    q = np.array([qv[n] for n in ctx.q_names])
    qd = qdd = None
    if args.qd or args.qdd:
        d = _values(args.qd, ctx.q_names, ctx.kind, "--qd", args.deg, partial=True)
        qd = np.array([d.get(n, 0.0) for n in ctx.q_names])
    if args.qdd:
        d = _values(args.qdd, ctx.q_names, ctx.kind, "--qdd", args.deg, partial=True)
        qdd = np.array([d.get(n, 0.0) for n in ctx.q_names])
    kin = kinematics(ctx.tree, q, qd, qdd)
    if ctx.closed:
        from .loops import constraints

        r = float(np.abs(constraints(ctx.lm, q)).max())
        if r > 1e-9:
            warnings.warn(f"the loops are not closed at these coordinates (|Φ|∞ = {r:.3g}); "
                          "'linkwork solve' finds the passive joints for given actuated ones", stacklevel=1)
    doc = report.document("analyze", ctx.info(), **_state(ctx, kin, args.frame, args.body, args.point),
                          coordinates=_coordinates(ctx, q, qd, qdd))
    return _emit(args, doc, lambda d, u: report.kinematics_text(d, u, [ctx.title()]))


# ====================================================================== solve
def _configure_solve(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name (e.g. three_rps)")
    _add_loop_options(p)
    p.add_argument("--rates", nargs="+", metavar="NAME=VALUE",
                   help="actuated joint rates (rad/s or m/s); names left out are 0")
    p.add_argument("--accels", nargs="+", metavar="NAME=VALUE",
                   help="actuated joint accelerations (rad/s² or m/s²); names left out are 0")
    _add_output_options(p)


def _solution_doc(ctx: _Loaded, sol, mot, args, command: str = "solve", mode=None) -> dict:
    import numpy as np

    from . import report

    rep = sol.singularity()
    kin = mot.kinematics if mot is not None else sol.kinematics
    cut_names = {j.name for j in ctx.lm.cut_joints}
    cut = {n: v for n, v in sol.q.items() if n in cut_names}
    coords = _coordinates(ctx, sol.q_tree, None if mot is None else mot.qd_tree,
                          None if mot is None else mot.qdd_tree, cut, _role(ctx))
    sing = {"direct": bool(np.asarray(rep.direct)), "inverse": bool(np.asarray(rep.inverse)),
            "sigma_p": report._num(rep.sigma_p), "sigma_a": report._num(rep.sigma_a),
            "description": rep.describe(())}
    return report.document(command, ctx.info(), **_state(ctx, kin, args.frame, args.body, args.point),
                           coordinates=coords, mode=mode,
                           solver={"residual": float(sol.residual), "iterations": int(sol.iterations),
                                   "converged": bool(sol.converged)},
                           singularity=sing)


def _run_solve(args: argparse.Namespace) -> int:
    from . import report
    from .loops import solve

    ctx = _Loaded(args.file)
    _need_loops(ctx, "solve", "'linkwork analyze FILE --q ...' gives its bodies' motion")
    act = _actuated(ctx, args.set, args.deg)
    guess = _guess(ctx, args, act)
    sol = solve(ctx.mech, act, guess)
    mot = None
    if not (args.rates or args.accels):
        rep = sol.singularity()
        if bool(rep.direct):
            warnings.warn(f"the configuration is at a {rep.describe(())}; the passive joints' rates are not "
                          "determined by the actuated ones here", stacklevel=1)
    else:
        rates = _rates(ctx, args.rates, args.deg, "--rates")
        accels = _rates(ctx, args.accels, args.deg, "--accels") if args.accels else None
        mot = sol.motion(rates, accels)
    doc = _solution_doc(ctx, sol, mot, args, mode=args.mode)
    head = [ctx.title()]
    return _emit(args, doc, lambda d, u: report.kinematics_text(d, u, head))


# ====================================================================== modes
def _configure_modes(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml mechanism file or a shipped file's name (e.g. three_rps)")
    p.add_argument("--set", nargs="+", metavar="NAME=VALUE", required=True,
                   help="actuated joint values (rad or m), name=value or in the actuated order")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees")
    p.add_argument("--starts", type=int, default=200, metavar="N", help="seeded random starts (default 200)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the starts (default 0)")
    p.add_argument("--body", metavar="B", help="the body, point or point frame whose position the table shows "
                                               "(default: the first point frame, else a body named platform, "
                                               "else the last point, else the last body)")
    _add_output_options(p, frame=False)


def _run_modes(args: argparse.Namespace) -> int:
    from . import report

    ctx = _Loaded(args.file)
    _need_loops(ctx, "modes", "its coordinates fix its one configuration")
    if args.starts < 1:
        raise _input_error(f"--starts must be at least 1, got {args.starts}")
    act = _actuated(ctx, args.set, args.deg)
    out = args.body or _default_output(ctx)
    if out is not None and out not in ctx.bodies + ctx.points + ctx.point_frames:
        raise _input_error(f"--body: no body, point or point frame named {out!r}; bodies are {', '.join(ctx.bodies)}")
    modes = _modes(ctx, act, args.starts, args.seed)
    entries = []
    for k, sol in enumerate(modes, start=1):
        kin = sol.kinematics
        output = None
        if out in ctx.bodies:
            output = _rigid(kin, out, "ground")
        elif out in ctx.points:
            output = _point(ctx, kin, out, "ground")
        elif out is not None:
            output = _point_frame_entry(ctx, kin, out, "ground")
        entries.append({"index": k, "residual": float(sol.residual),
                        "coordinates": _coordinates(ctx, sol.q_tree, roles=_role(ctx)),
                        "bodies": [_rigid(kin, n, "ground") for n in ctx.bodies], "output": output})
    inputs = [c for c in entries[0]["coordinates"] if c["role"] == "actuated"] if entries else []
    doc = report.document("modes", ctx.info(), coordinates=inputs, modes=entries, output=out,
                          search={"n_starts": args.starts, "seed": args.seed})
    vals = ", ".join(f"{c['name']} = {c['q']:g} {c['unit']}" for c in inputs)
    head = [ctx.title(), f"{len(entries)} real assembly mode(s) for {vals} ({args.starts} seeded starts, seed "
                         f"{args.seed}); 'linkwork solve --mode K' solves for mode K", ""]
    return _emit(args, doc, lambda d, u: report.modes_text(d, u, head))


# ====================================================================== mobility
def _configure_mobility(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name (e.g. four_bar)")
    _add_output_options(p, frame=False)


def _run_mobility(args: argparse.Namespace) -> int:
    from collections import Counter

    from . import report
    from .loops import MobilityWarning
    from .mobility import mobility

    ctx = _Loaded(args.file)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MobilityWarning)      # the report's notes say the same
        r = mobility(ctx.mech)
    count = Counter(j.type for j in ctx.mech.joints)
    dof = {j.type: j.dof for j in ctx.mech.joints}
    m = {"n_bodies": r.n_bodies, "n_joints": r.n_joints,
         "joint_types": {t: {"count": n, "freedom": dof[t]} for t, n in count.items()},
         "sum_freedoms": int(sum(r.freedoms)), "n_distances": r.n_distances, "planar": bool(r.planar),
         "grubler_spatial": int(r.grubler_spatial),
         "grubler_planar": None if r.grubler_planar is None else int(r.grubler_planar),
         "n_coordinates": len(ctx.q_names), "n_constraints": int(r.n_constraints), "rank": int(r.rank),
         "rank_mobility": int(r.rank_mobility), "n_actuated": int(r.n_actuated), "actuated": ctx.actuated,
         "assembled": bool(r.assembled), "notes": list(r.notes)}
    doc = report.document("mobility", ctx.info(), mobility=m)
    head = [f"Mobility of {ctx.title()}"]
    return _emit(args, doc, lambda d, u: report.mobility_text(d, u, head))


# ====================================================================== symbolic
def _configure_symbolic(p: argparse.ArgumentParser) -> None:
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


def _run_symbolic(args: argparse.Namespace) -> int:
    from . import report, symbolic
    from .kinematics import kinematics
    from .loops import constraint_equations

    ctx = _Loaded(args.file)
    uni = _unicode(args) and not args.latex
    out = [ctx.title()]
    if ctx.closed:
        Phi, _ = constraint_equations(ctx.mech)
        method = "trigsimp" if args.simplify == "auto" else args.simplify
        rows = Phi if method == "none" else symbolic.simplify(Phi, method=method)
        rows = report.tidy(rows)
        out += ["", f"Loop-closure equations Φ(q) = 0: {len(rows)} rows in the tree coordinates "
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
        if not args.body:
            _print(_symbolic_text(out, uni, args.latex))
            return 0
    body = args.body or (ctx.bodies[-1] if ctx.bodies else None)
    if body is None or body not in ctx.tree.names or body == "ground":
        raise _input_error(f"--body: no body named {body!r}; bodies are {', '.join(ctx.bodies)}")
    only = args.only or ["pose", "velocity", "acceleration"]
    tree = ctx.tree
    q, qd, qdd = symbolic.joint_symbols(tree)
    need_v = "velocity" in only or "acceleration" in only
    kin = kinematics(tree, q, qd if need_v else None, qdd if "acceleration" in only else None)
    b = tree.body_index(body)
    method = "fourier" if args.simplify == "auto" else args.simplify

    def simp(x):
        if method == "none":
            return report.tidy(x)
        return report.tidy(symbolic.compact(x, q, method=method))

    B = body if args.frame == "body" else "ground"
    fr = "its own frame" if args.frame == "body" else "the ground frame"
    quantities = []
    if "pose" in only:
        quantities += [("R", "orientation R (columns: the body's axes in the ground frame)", kin.R_WB[b]),
                       ("p", "origin p in the ground frame [m]", kin.p_WB[b])]
    if need_v and "velocity" in only:
        w, v = (kin.w_WB_B[b], kin.v_WB_B[b]) if B != "ground" else (kin.w_WB_W[b], kin.v_WB_W[b])
        quantities += [("ω", f"angular velocity ω in {fr} [rad/s]", w), ("v", f"origin velocity v in {fr} [m/s]", v)]
    if "acceleration" in only:
        al, a = (kin.alpha_WB_B[b], kin.a_WB_B[b]) if B != "ground" else (kin.alpha_WB_W[b], kin.a_WB_W[b])
        quantities += [("α", f"angular acceleration α in {fr} [rad/s²]", al),
                       ("a", f"origin acceleration a in {fr} [m/s²]", a)]
    sym = lambda arr: ", ".join(symbolic.to_text(s, uni) for s in arr)   # noqa: E731
    out += ["", f"Closed forms of body {body!r} in the coordinates q = ({sym(q)})"
                + (f", rates ({sym(qd)})" if need_v else "") + (f", accelerations ({sym(qdd)})" if "acceleration" in only else "")]
    if method != "none":
        out.append("  s12 = sin(q1 + q2), c123 = cos(q1 + q2 + q3), …: the digits are positions in that list"
                   .replace("…", "..." if not uni else "…"))
    latex_names = {"R": "R", "p": "p", "ω": r"\omega", "v": "v", "α": r"\alpha", "a": "a"}
    ascii_names = {"ω": "w", "α": "alpha"}
    for sym_name, what, arr in quantities:
        e = simp(arr)
        out += ["", what]
        if args.latex:
            out.append(f"{latex_names[sym_name]} = {symbolic.latex(e)}")
        elif e.ndim == 2:
            out += report.matrix_lines(sym_name, [[symbolic.to_text(x, uni) for x in row] for row in e])
        else:
            label = sym_name if uni else ascii_names.get(sym_name, sym_name)
            out += report.vector_lines(label, [symbolic.to_text(x, uni) for x in e], symbolic.to_text(e, uni))
    _print(_symbolic_text(out, uni, args.latex))
    return 0


def _symbolic_text(lines: list, uni: bool, latex: bool) -> str:
    """The symbolic command's lines; with --latex the explanations become LaTeX comments (% …)."""
    if latex:
        lines = [s if not s or s.startswith("\\Phi") or "\\begin{" in s else "% " + s.strip() for s in lines]
    from . import report

    text = "\n".join(lines) + "\n"
    return text if uni else report.ascii_text(text)


# ====================================================================== plot
def _configure_plot(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--q", nargs="+", metavar="Q", help="all tree coordinates (order or name=value), drawn as given")
    g.add_argument("--set", nargs="+", metavar="NAME=VALUE", help="actuated values; closed loops are solved first")
    p.add_argument("--guess", nargs="+", metavar="NAME=VALUE", help="starting values of passive coordinates")
    p.add_argument("--mode", type=int, metavar="K", help="draw assembly mode K as numbered by 'linkwork modes'")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees")
    p.add_argument("-o", "--output", required=True, metavar="PICTURE", help="the picture to write: .png, .svg or .pdf")
    p.add_argument("--frames", action="store_true", help="draw every body's x, y, z axes (red, green, blue)")
    p.add_argument("--no-labels", action="store_true", help="leave out the body and point names")
    p.add_argument("--title", help="the picture's title (default: the mechanism's name)")


def _check_suffix(path: str, allowed: Sequence[str], flag: str) -> None:
    suf = Path(path).suffix.lower().lstrip(".")
    if suf not in allowed:
        raise _input_error(f"{flag} {path!r}: the file name must end in {' or '.join('.' + a for a in allowed)}")
    parent = Path(path).parent
    if not parent.is_dir():
        raise _input_error(f"{flag} {path!r}: the folder {str(parent)!r} does not exist")


def _run_plot(args: argparse.Namespace) -> int:
    import numpy as np

    from . import plot
    from .kinematics import kinematics
    from .loops import solve

    _check_suffix(args.output, ("png", "svg", "pdf"), "-o")
    ctx = _Loaded(args.file)
    if args.q:
        if args.mode is not None or args.guess:
            raise _input_error("--guess and --mode go with --set (solving the loops), not with --q")
        qv = _values(args.q, ctx.q_names, ctx.kind, "--q", args.deg)
        kin = kinematics(ctx.tree, np.array([qv[n] for n in ctx.q_names]))
    else:
        act = _actuated(ctx, args.set, args.deg)
        if ctx.closed:
            kin = solve(ctx.mech, act, _guess(ctx, args, act)).kinematics
        else:
            if args.mode is not None or args.guess:
                raise _input_error("--guess and --mode are for closed loops; this mechanism is a tree")
            kin = kinematics(ctx.tree, np.array([act[n] for n in ctx.q_names]))
    extra = plot.closure_segments(ctx.lm, kin)
    fig = plot.draw(kin, frames=args.frames, labels=not args.no_labels,
                    title=args.title if args.title is not None else ctx.mech.name, loops=ctx.lm)
    plot.save(fig, args.output)
    what = []
    if extra["joints"]:
        what.append(f"{len(extra['joints'])} cut joint(s)")
    if ctx.mech.distances:
        what.append(f"{len(ctx.mech.distances)} distance constraint(s) dashed")
    _print(f"wrote {args.output}" + (f" ({', '.join(what)})" if what else "") + "\n")
    return 0


# ====================================================================== animate
def _configure_animate(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name")
    p.add_argument("--trajectory", required=True, metavar="CSV",
                   help="CSV with a header of actuated joint names (trees: coordinate names) and optionally t [s]")
    p.add_argument("-o", "--output", required=True, metavar="GIF", help="the animation to write (.gif)")
    p.add_argument("--fps", type=float, help="frames per second (default: real time from the t column, else 15)")
    p.add_argument("--guess", nargs="+", metavar="NAME=VALUE", help="starting values of passive coordinates")
    p.add_argument("--mode", type=int, metavar="K", help="follow assembly mode K (numbered at the first row)")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees")
    p.add_argument("--frames", action="store_true", help="draw every body's axes")
    p.add_argument("--title", help="the animation's title (default: the mechanism's name)")


def _read_csv(path: str, names: Sequence[str], kinds: Mapping[str, str], deg: bool, allow_t: bool = True):
    """(columns {name: list of floats}, t or None) of a CSV with a header row of names."""
    import csv

    with open(path, newline="", encoding="utf-8") as f:
        rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    if len(rows) < 2:
        raise _input_error(f"{path}: needs a header row and at least one row of values")
    header = [h.strip() for h in rows[0]]
    known = list(names) + (["t"] if allow_t else [])
    bad = [h for h in header if h not in known]
    if bad:
        raise _input_error(f"{path}: unknown column(s) {', '.join(bad)}; the columns are {', '.join(names)}"
                           + (" and optionally t" if allow_t else ""))
    missing = [n for n in names if n not in header]
    if missing:
        raise _input_error(f"{path}: missing column(s) {', '.join(missing)}")
    cols: dict = {h: [] for h in header}
    for k, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise _input_error(f"{path}, line {k}: {len(r)} values for {len(header)} columns")
        for h, v in zip(header, r):
            try:
                x = float(v)
            except ValueError:
                raise _input_error(f"{path}, line {k}, column {h}: {v!r} is not a number") from None
            if not math.isfinite(x):
                raise _input_error(f"{path}, line {k}, column {h}: {v!r} is not a finite number")
            cols[h].append(math.radians(x) if deg and kinds.get(h) == "R" else x)
    t = cols.pop("t", None)
    return cols, t


def _run_animate(args: argparse.Namespace) -> int:
    import numpy as np

    from . import plot
    from .kinematics import kinematics
    from .loops import follow

    _check_suffix(args.output, ("gif",), "-o")
    ctx = _Loaded(args.file)
    names = ctx.input_names()
    cols, t = _read_csv(args.trajectory, names, ctx.input_kinds(), args.deg)
    T = len(next(iter(cols.values())))
    if T < 2:
        raise _input_error(f"{args.trajectory}: an animation needs at least 2 rows, got {T}")
    if ctx.closed:
        path = {n: np.array(cols[n]) for n in names}
        guess = _guess(ctx, args, {n: v[0] for n, v in path.items()})
        sol = follow(ctx.mech, path, guess)
        if sol.q_tree.shape[0] < 2:
            raise _input_error(f"the path could be followed for {sol.q_tree.shape[0]} of {T} steps only; "
                               "nothing to animate")
        kin = sol.kinematics
        done = sol.q_tree.shape[0]
    else:
        if args.mode is not None or args.guess:
            raise _input_error("--guess and --mode are for closed loops; this mechanism is a tree")
        kin = kinematics(ctx.tree, np.stack([np.array(cols[n]) for n in ctx.q_names], -1))
        done = T
    fps = args.fps
    if fps is None:
        fps = 15.0
        if t is not None and len(t) >= 2 and t[-1] > t[0]:
            fps = min(50.0, max(1.0, (len(t) - 1) / (t[-1] - t[0])))
    if not (fps > 0 and math.isfinite(fps)):
        raise _input_error(f"--fps must be positive, got {fps}")
    plot.animate(kin, args.output, fps=int(round(fps)), frames=args.frames,
                 title=args.title if args.title is not None else ctx.mech.name, loops=ctx.lm if ctx.closed else None)
    _print(f"wrote {args.output}: {done} frames at {int(round(fps))} frames/s"
           + ("" if done == T else f" (the path was followed for {done} of {T} rows)") + "\n")
    return 0


# ====================================================================== sweep
def _configure_sweep(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name")
    p.add_argument("--range", nargs="+", required=True, metavar="NAME=START:STOP:STEPS", dest="ranges",
                   help="sample NAME at STEPS values from START to STOP (several ranges: every combination)")
    p.add_argument("--set", nargs="+", metavar="NAME=VALUE",
                   help="values of the other inputs (default: the file's home for closed loops, 0 for trees)")
    p.add_argument("--rates", nargs="+", metavar="NAME=VALUE", help="input rates: adds velocity columns")
    p.add_argument("--guess", nargs="+", metavar="NAME=VALUE", help="starting values of passive coordinates")
    p.add_argument("--mode", type=int, metavar="K", help="follow assembly mode K (numbered at the first sample)")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees")
    p.add_argument("--output", action="append", metavar="NAME", dest="outputs",
                   help="a body, point or point frame whose motion to write (repeatable; default: as for "
                        "'linkwork modes')")
    p.add_argument("-o", metavar="CSV", dest="csv", help="the CSV file to write (needed unless --out-dir is given)")
    p.add_argument("--out-dir", metavar="DIR", dest="out_dir",
                   help="also (or instead) write every column group as a .npy file with a manifest.json, chunk "
                        "by chunk (docs/sweep.md)")
    p.add_argument("--chunk", type=int, metavar="N",
                   help="samples per chunk: the unit of work, memory and progress (default: about 1/50 of the "
                        "sweep, at most 32768 for trees and 1024 for closed loops)")
    p.add_argument("--scheduler", metavar="ADDRESS|local",
                   help="run the chunks on Dask: 'local' (a local cluster of --workers processes, closed at the "
                        "end) or a scheduler address such as tcp://host:8786 (needs linkwork's 'dist' extra)")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes of --scheduler local (default 2)")
    p.add_argument("--engine", choices=("auto", "fast", "compiled", "numpy"), default="auto",
                   help="how a tree's kinematics is computed: 'fast' (Numba kernel), 'compiled' (a kernel generated "
                        "for the model: seconds to compile once, then faster), 'numpy' (reference); default 'auto'")
    p.add_argument("--plot", metavar="PICTURE", help="also plot the histories (one range) or the workspace (several)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _parse_range(tok: str, names, kinds, deg: bool):
    n, eq, spec = tok.partition("=")
    n = n.strip()
    parts = spec.split(":")
    if not eq or len(parts) != 3:
        raise _input_error(f"--range {tok!r}: expected NAME=START:STOP:STEPS")
    if n not in names:
        raise _input_error(f"--range: unknown name {n!r}; the inputs are {', '.join(names)}")
    a, b = _number(parts[0], f"--range {n} start"), _number(parts[1], f"--range {n} stop")
    try:
        k = int(parts[2])
    except ValueError:
        raise _input_error(f"--range {n}: STEPS must be a whole number, got {parts[2]!r}") from None
    if k < 1:
        raise _input_error(f"--range {n}: STEPS must be at least 1, got {k}")
    if deg and kinds.get(n) == "R":
        a, b = math.radians(a), math.radians(b)
    return n, a, b, k


def _run_sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from . import report
    from .loops import follow

    if args.csv is None and args.out_dir is None:
        raise _input_error("give -o CSV, --out-dir DIR, or both")
    if args.csv is not None:
        _check_suffix(args.csv, ("csv",), "-o")
    if args.plot:
        _check_suffix(args.plot, ("png", "svg", "pdf"), "--plot")
    if args.chunk is not None and args.chunk < 1:
        raise _input_error(f"--chunk must be at least 1, got {args.chunk}")
    if args.workers is not None and (args.scheduler != "local" or args.workers < 1):
        raise _input_error("--workers N (N ≥ 1) sets the size of --scheduler local")
    ctx = _Loaded(args.file)
    names, kinds = ctx.input_names(), ctx.input_kinds()
    ranges = [_parse_range(t, names, kinds, args.deg) for t in args.ranges]
    rn = [r[0] for r in ranges]
    if len(set(rn)) != len(rn):
        raise _input_error("--range: each name may be swept once")
    fixed = _values(args.set, names, kinds, "--set", args.deg, partial=True)
    clash = [n for n in fixed if n in rn]
    if clash:
        raise _input_error(f"{', '.join(clash)}: given by --range and by --set")
    defaults = {}
    for n in names:
        if n not in rn and n not in fixed:
            if ctx.closed and n not in ctx.mech.home:
                raise _input_error(f"--set: no value for {n} (not swept, and the file's home has none)")
            defaults[n] = float(ctx.mech.home.get(n, 0.0)) if ctx.closed else 0.0
    fixed = {**defaults, **fixed}
    N = math.prod(k for _, _, _, k in ranges)
    rates = _rates(ctx, args.rates, args.deg, "--rates") if args.rates else None
    outputs = args.outputs or [_default_output(ctx)]
    for o in outputs:
        if o not in ctx.bodies and o not in ctx.points and o not in ctx.point_frames:
            raise _input_error(f"--output: no body, point or point frame named {o!r}; bodies are "
                               f"{', '.join(ctx.bodies)}")
    if not (ctx.closed and len(ranges) == 1):
        return _run_chunked_sweep(args, ctx, ranges, fixed, rates, outputs, N)
    if args.scheduler is not None or args.out_dir is not None:
        raise _input_error("a one-range sweep of a closed loop follows one assembly mode step by step, in this "
                           "process; --scheduler and --out-dir are for grids (two or more ranges) and trees")
    grids = np.meshgrid(*[np.linspace(a, b, k) for _, a, b, k in ranges], indexing="ij")
    inputs = {n: g.ravel() for n, g in zip(rn, grids)}
    for n, v in fixed.items():
        inputs[n] = np.full(N, v)

    prog = report.Progress(N, enabled=not args.quiet, label=f"{PROG} sweep ")
    chunk = args.chunk or max(1, -(-N // 50))
    q_rows, kin_rows, ok_rows = [], [], []
    stopped = None
    try:
        # one range: follow one assembly mode along it
        guess = _guess(ctx, args, {n: inputs[n][0] for n in names})
        last = None
        for s in range(0, N, chunk):
            lo = max(0, s - 1) if last is not None else s        # overlap one step: continuity checks
            path = {n: inputs[n][lo:s + chunk] for n in names}
            with warnings.catch_warnings(record=True) as rec:
                warnings.simplefilter("always")
                sol = follow(ctx.mech, path, last if last is not None else guess)
            for w in rec:       # the path is followed in pieces: say where its steps start
                warnings.warn(f"{w.message} (steps counted from sample {lo + 1} of {N})", w.category,
                              stacklevel=1)
            got = sol if last is None or s == 0 else sol[1:]
            if got.q_tree.shape[0]:
                q_rows.append(got.q_tree)
                kin_rows.append(got.kinematics if rates is None else got.motion(rates).kinematics)
                ok_rows.append(np.ones(got.q_tree.shape[0], bool))
                last = got.q_tree[-1]
            prog.update(min(chunk, N - s))
            if getattr(sol, "stopped_at", None) is not None:
                stopped = sum(len(r) for r in q_rows)
                break
    finally:
        prog.close()
    header, rows = _sweep_table(ctx, q_rows, kin_rows, ok_rows, outputs, rates is not None)
    n = report.write_csv(args.csv, header, rows)
    msg = f"wrote {args.csv}: {n} rows, {len(header)} columns ({', '.join(header[:3])}, …)"
    if stopped is not None:
        msg += f"; the path was followed for {stopped} of {N} samples"
    if args.plot:
        report.sweep_plot(args.plot, header, rows, rn, outputs, ctx.mech.name)
        msg += f"; plotted to {args.plot}"
    _print(msg.replace("…", "...") + "\n")
    return 0


def _run_chunked_sweep(args, ctx: _Loaded, ranges, fixed, rates, outputs, N: int) -> int:
    """A tree, or a grid of a closed loop: :func:`linkwork.sweep.sweep`, in-process or on Dask, every
    sample of a closed loop solved from the same start (samples that do not assemble: nan)."""
    from . import report
    from .sweep import CHUNK_LOOP, CHUNK_TREE, sweep

    rn = [r[0] for r in ranges]
    spec = {n: (a, b, k) for n, a, b, k in ranges}
    spec.update({n: v for n, v in fixed.items() if n not in spec})
    fields = ["q"]
    for o in outputs:
        fields.append(f"{o}.p")
        if rates is not None:
            fields += [f"{o}.v"] + ([] if o in ctx.points else [f"{o}.w"])
    guess = _guess(ctx, args, {n: (spec[n][0] if n in rn else spec[n]) for n in ctx.input_names()}) \
        if ctx.closed else None
    chunk = args.chunk or max(1, min(CHUNK_LOOP if ctx.closed else CHUNK_TREE, -(-N // 50)))
    prog = report.Progress(N, enabled=not args.quiet, label=f"{PROG} sweep ")
    res = sweep(ctx.mech, spec, qd=rates, outputs=fields, chunk=chunk, scheduler=args.scheduler,
                n_workers=args.workers or 2, out_dir=args.out_dir, progress=prog, guess=guess, warm_start=False,
                overwrite=True, engine=args.engine)
    header = list(ctx.q_names)
    for o in outputs:
        header += [f"{o}.x", f"{o}.y", f"{o}.z"]
        if rates is not None:
            header += [f"{o}.vx", f"{o}.vy", f"{o}.vz"] + ([] if o in ctx.points else [f"{o}.wx", f"{o}.wy", f"{o}.wz"])

    def rows():
        import numpy as np

        step = 65536
        for lo in range(0, res.n, step):
            hi = min(res.n, lo + step)
            block = np.concatenate([np.asarray(res[f][lo:hi], dtype=float).reshape(hi - lo, -1) for f in fields], 1)
            yield from block.tolist()

    table = list(rows()) if args.plot else None
    parts = []
    if args.csv is not None:
        n = report.write_csv(args.csv, header, table if table is not None else rows())
        parts.append(f"wrote {args.csv}: {n} rows, {len(header)} columns ({', '.join(header[:3])}, …)")
    if args.out_dir is not None:
        shown = list(res.keys())
        parts.append(f"wrote {args.out_dir}: {res.n} samples, {len(shown)} fields "
                     f"({', '.join(shown[:3])}{', …' if len(shown) > 3 else ''}) and manifest.json")
    if args.scheduler is not None:
        parts[-1] += f" (on {res.manifest.get('scheduler', args.scheduler)})"
    msg = "; ".join(parts)
    if args.plot:
        report.sweep_plot(args.plot, header, table, rn, outputs, ctx.mech.name)
        msg += f"; plotted to {args.plot}"
    _print(msg.replace("…", "...") + "\n")
    return 0


def _sweep_table(ctx: _Loaded, q_rows, kin_rows, ok_rows, outputs, with_rates: bool):
    """CSV header and rows: every coordinate, then each output's position (and velocity, ω).
    A sample that did not assemble keeps its inputs and has nan elsewhere."""
    import numpy as np

    header = list(ctx.q_names)
    for o in outputs:
        header += [f"{o}.x", f"{o}.y", f"{o}.z"]
        if with_rates:
            header += [f"{o}.vx", f"{o}.vy", f"{o}.vz"] + ([] if o in ctx.points else [f"{o}.wx", f"{o}.wy", f"{o}.wz"])
    given = [ctx.q_names.index(n) for n in ctx.input_names()]
    rows = []
    for q, kin, ok in zip(q_rows, kin_rows, ok_rows):
        cols = [q[:, i] for i in range(q.shape[1])]
        for o in outputs:
            p, v, w = _output_arrays(ctx, kin, o)
            cols += [p[:, k] for k in range(3)]
            if with_rates:
                cols += [v[:, k] for k in range(3)] + ([] if o in ctx.points else [w[:, k] for k in range(3)])
        block = np.stack(cols, -1).astype(float)
        unknown = np.ones(block.shape[1], bool)
        unknown[given] = False
        block[np.ix_(~ok, unknown)] = np.nan
        rows += [list(r) for r in block]
    return header, rows


def _output_arrays(ctx: _Loaded, kin, name: str):
    """Batched (p, v, w) of a body, point or point frame in the ground frame (v, w None without rates)."""
    import numpy as np

    from .points import point_kinematics

    if name in ctx.points:
        body, xyz = ctx.mech.points[name]
        pk = point_kinematics(kin, body, xyz)
        return np.asarray(pk.p), None if pk.v is None else np.asarray(pk.v), None
    if name in ctx.point_frames:
        f = _point_frame(ctx, kin, name)
        return np.asarray(f.p), None if f.pd is None else np.asarray(f.pd), \
            None if f.Rd is None else np.asarray(f.w_space)
    b = kin.index(name)
    v = None if kin.v_WB_B is None else np.asarray(kin.v_WB_W[:, b])
    w = None if kin.w_WB_B is None else np.asarray(kin.w_WB_W[:, b])
    return np.asarray(kin.p_WB[:, b]), v, w


# ====================================================================== the table of commands
COMMANDS: list[Command] = [
    Command("demo", "the lecture's examples end to end: the planar 3R (symbolic and numeric), the 3-RPS, a picture",
            _configure_demo, _run_demo),
    Command("analyze", "pose, ω, v, α, a of every body and point of a tree for given q, q̇, q̈",
            _configure_analyze, _run_analyze),
    Command("solve", "closed loops: the passive joints for given actuated ones, then every body's pose and motion",
            _configure_solve, _run_solve),
    Command("modes", "every real assembly mode for given actuated values, numbered",
            _configure_modes, _run_modes),
    Command("mobility", "Grübler–Kutzbach and rank mobility, and what they mean",
            _configure_mobility, _run_mobility),
    Command("symbolic", "closed-form pose, velocity and acceleration of a body, or the loop equations",
            _configure_symbolic, _run_symbolic),
    Command("plot", "draw the mechanism in 3D (bodies as links, joints marked) to a .png/.svg/.pdf",
            _configure_plot, _run_plot),
    Command("animate", "an animation (.gif) along a trajectory of actuated inputs, following one assembly mode",
            _configure_animate, _run_animate),
    Command("sweep", "sample inputs over ranges and write the outputs to a CSV (with a progress bar and plots)",
            _configure_sweep, _run_sweep),
]


# ---------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with one subparser per entry of :data:`COMMANDS`."""
    from . import __version__

    parser = _Parser(prog=PROG, description="Position, velocity and acceleration of multi-body systems.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    parser.add_argument("--debug", action="store_true", help="show a traceback on errors")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show a traceback on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help, parents=[common])
        cmd.configure(p)
        p.set_defaults(_run=cmd.run)
    return parser


def _one_line(e: BaseException, warning: bool = False) -> str:
    from .errors import LinkworkError

    msg = " ".join(str(e).split()) or type(e).__name__
    if warning or isinstance(e, (LinkworkError, OSError, ImportError)):   # ImportError: a missing optional extra
        return msg
    return f"internal error ({type(e).__name__}: {msg}); rerun with --debug for a traceback"


def _err(msg: str) -> int:
    print(f"{PROG}: error: {msg}", file=sys.stderr)
    return EXIT_ERROR


_VALUE_RE = re.compile(r"^-(\d|\.\d|pi\b|\(|[a-z]+\()")


def _protect_values(argv: list) -> list:
    """Let values such as ``-pi/4`` or ``-1e-3`` through argparse (which reads them as options)."""
    out = []
    for t in argv:
        if t.startswith("-") and not t.startswith("--") and t[:2] not in ("-h", "-o") and _VALUE_RE.match(t) \
                and not re.match(r"^-\d+$|^-\d*\.\d+$", t):
            t = _MINUS + t[1:]
        out.append(t)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 on success, 2 on any error)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        parser = build_parser()
        args = parser.parse_args(_protect_values(argv))
    except _UsageError as e:
        return _err(f"{e} (see '{PROG} --help')".replace(_MINUS, "-"))
    except SystemExit as e:            # --help, --version
        return e.code if isinstance(e.code, int) else 0
    if getattr(args, "_run", None) is None:
        return _err(f"no command given; choose one of: {', '.join(c.name for c in COMMANDS)} "
                    f"(see '{PROG} --help')")
    global _WARNINGS
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        _WARNINGS = rec
        try:
            return _run(args, debug)
        finally:
            _WARNINGS = None
            for m in _dedupe(_one_line(w.message, warning=True) for w in rec):
                print(f"{PROG}: warning: {m}", file=sys.stderr)


def _run(args, debug: bool) -> int:
    try:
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
        return _err(_one_line(e))


if __name__ == "__main__":   # pragma: no cover
    sys.exit(main())
