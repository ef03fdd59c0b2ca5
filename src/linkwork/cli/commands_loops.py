"""The commands ``solve`` and ``modes`` of closed loops: :func:`linkwork.solve` (and the solution's
motion), :func:`linkwork.assembly_modes`, laid out as documents.

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_modes(p)
>>> a = p.parse_args(["four_bar", "--set", "theta2=1"])
>>> a.method, a.starts                            # the homotopy unless --method multistart or --starts N
(None, None)
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from .. import progress, report
from ..errors import InputError
from ..loops import assembly_modes, solve
from .common import add_loop_options, add_output_options, emit, int_arg
from .loaded import (actuated_values, coordinates, default_output, guess, load, need_loops, point,
                     point_frame, rates, rigid, roles, state)

__all__ = ["configure_solve", "run_solve", "configure_modes", "run_modes", "solution_doc"]


# ====================================================================== solve
def configure_solve(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name (e.g. three_rps)")
    add_loop_options(p)
    p.add_argument("--rates", nargs="+", metavar="NAME=VALUE",
                   help="actuated joint rates (rad/s or m/s); names left out are 0")
    p.add_argument("--accels", nargs="+", metavar="NAME=VALUE",
                   help="actuated joint accelerations (rad/s² or m/s²); names left out are 0")
    add_output_options(p)


def solution_doc(ctx, sol, mot, args, command: str = "solve", mode=None) -> dict:
    """The document of a solved configuration (and its motion, when rates were given)."""
    rep = sol.singularity()
    kin = mot.kinematics if mot is not None else sol.kinematics
    cut_names = set(ctx.cut_joints)
    cut = {n: v for n, v in sol.q.items() if n in cut_names}
    coords = coordinates(ctx, sol.q_tree, None if mot is None else mot.qd_tree,
                         None if mot is None else mot.qdd_tree, cut, roles(ctx))
    sing = {"direct": bool(np.asarray(rep.direct)), "inverse": bool(np.asarray(rep.inverse)),
            "sigma_p": report.json_number(rep.sigma_p), "sigma_a": report.json_number(rep.sigma_a),
            "description": rep.describe(())}
    return report.document(command, ctx.info(), **state(ctx, kin, args.frame, args.body, args.point),
                           coordinates=coords, mode=mode,
                           solver={"residual": float(sol.residual), "iterations": int(sol.iterations),
                                   "converged": bool(sol.converged)},
                           singularity=sing)


def run_solve(args: argparse.Namespace) -> int:
    ctx = load(args.file)
    need_loops(ctx, "solve", "'linkwork analyze FILE --q ...' gives its bodies' motion")
    act = actuated_values(ctx, args.set, args.deg)
    sol = solve(ctx.mech, act, guess(ctx, args, act))
    mot = None
    if not (args.rates or args.accels):
        rep = sol.singularity()
        if bool(rep.direct):
            warnings.warn(f"the configuration is at a {rep.describe(())}; the passive joints' rates are not "
                          "determined by the actuated ones here", stacklevel=1)
    else:
        qd = rates(ctx, args.rates, args.deg, "--rates")
        qdd = rates(ctx, args.accels, args.deg, "--accels") if args.accels else None
        mot = sol.motion(qd, qdd)
    doc = solution_doc(ctx, sol, mot, args, mode=args.mode)
    head = [ctx.title()]
    return emit(args, doc, lambda d, u: report.kinematics_text(d, u, head))


# ====================================================================== modes
def configure_modes(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml mechanism file or a shipped file's name (e.g. three_rps)")
    p.add_argument("--set", nargs="+", metavar="NAME=VALUE", required=True,
                   help="actuated joint values (rad or m), name=value or in the actuated order")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees")
    p.add_argument("--starts", type=int_arg, default=None, metavar="N",
                   help="seeded random starts of multistart (default 200; giving it picks multistart)")
    p.add_argument("--seed", type=int_arg, default=0,
                   help="random seed of the starts or of the homotopy's γ (default 0)")
    p.add_argument("--method", choices=("multistart", "homotopy"), default=None,
                   help="homotopy (the default: every mode, with path counts and certificates; a large mechanism "
                        "first builds its start set by monodromy, once, cached) or multistart (fast, may miss modes)")
    p.add_argument("--distinct", choices=("output", "configuration"), default="output",
                   help="modes are distinct poses of the output body (default) or of every body "
                        "(lists the universal-joint flips etc. as variants)")
    p.add_argument("--body", metavar="B", help="the body, point or point frame whose position the table shows "
                                               "(default: the first point frame, else a body named platform, "
                                               "else the last point, else the last body)")
    add_output_options(p, frame=False)
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _output_entry(ctx, kin, out):
    if out in ctx.bodies:
        return rigid(kin, out, "ground")
    if out in ctx.points:
        return point(ctx, kin, out, "ground")
    return None if out is None else point_frame(ctx, kin, out, "ground")


def run_modes(args: argparse.Namespace) -> int:
    ctx = load(args.file)
    need_loops(ctx, "modes", "its coordinates fix its one configuration")
    if args.starts is not None and args.starts < 1:
        raise InputError(f"--starts must be at least 1, got {args.starts}")
    act = actuated_values(ctx, args.set, args.deg)
    out = args.body or default_output(ctx)
    if out is not None and out not in ctx.bodies + list(ctx.points) + list(ctx.point_frames):
        raise InputError(f"--body: no body, point or point frame named {out!r}; bodies are {', '.join(ctx.bodies)}")
    with progress.bar(None, "assembly modes", enabled=not args.quiet, tick=True) as bar:
        bar.set(args.method or ("multistart" if args.starts is not None else "homotopy"))
        found = assembly_modes(ctx.mech, act, n_starts=args.starts, seed=args.seed, method=args.method,
                               distinct=args.distinct)
    rep = found.modes_report
    entries = []
    for k, sol in enumerate(found, start=1):
        kin = sol.kinematics
        cert = None if rep.mode_certified is None else bool(rep.mode_certified[k - 1])
        entries.append({"index": k, "residual": float(sol.residual),
                        "coordinates": coordinates(ctx, sol.q_tree, role=roles(ctx)),
                        "bodies": [rigid(kin, n, "ground") for n in ctx.bodies],
                        "output": _output_entry(ctx, kin, out), "certified": cert})
    inputs = [c for c in entries[0]["coordinates"] if c["role"] == "actuated"] if entries else []
    doc = report.document("modes", ctx.info(), coordinates=inputs, modes=entries, output=out,
                          search={"n_starts": rep.n_starts, "seed": args.seed}, report=rep.as_dict())
    vals = ", ".join(f"{c['name']} = {c['q']:g} {c['unit']}" for c in inputs)
    how = (f"{rep.n_starts} seeded starts, seed {args.seed}" if rep.method == "multistart" else
           f"homotopy, seed {args.seed}")
    head = [ctx.title(), f"{len(entries)} real assembly mode(s) for {vals} ({how}); 'linkwork solve --mode K' "
                         "solves for mode K", ""]
    return emit(args, doc, lambda d, u: report.modes_text(d, u, head))
