"""The command ``ik``: inverse kinematics of a tree robot, on :func:`linkwork.inverse_kinematics`.

``linkwork ik ROBOT --xyz X Y Z [--rpy R P Y] [--frame F] [--guess ...] [--deg] [--json]``: the
joint coordinates that put the frame F (default: the last body) at the position (X, Y, Z) —
and, with ``--rpy``, the orientation R = R_z(Y) R_y(P) R_x(R) — nearest the guess (default:
mid-limits).  Without ``--rpy`` only the position is matched.  Bad input or a target that
cannot be reached is one line on stderr and exit status 2.

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_ik(p)
>>> p.parse_args(["puma560", "--xyz", "0.4", "-0.15", "1.0"]).xyz
[0.4, -0.15, 1.0]
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from ..errors import InputError
from ..joints import ANGULAR
from ..loops.ik import default_guess, inverse_kinematics
from ..report import package_version
from ..so3 import R_to_rpy, rpy_to_R
from .common import float_arg, int_arg, print_text, values
from .loaded import load

__all__ = ["configure_ik", "run_ik"]


def configure_ik(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a tree robot: a .toml or .urdf file, or a shipped file's name (e.g. puma560)")
    p.add_argument("--frame", metavar="F", help="the body or named frame to place (default: the last body)")
    p.add_argument("--xyz", nargs=3, type=float_arg, required=True, metavar=("X", "Y", "Z"),
                   help="target position of the frame's origin in the ground frame (the model's length unit)")
    p.add_argument("--rpy", nargs=3, type=float_arg, metavar=("R", "P", "Y"),
                   help="target orientation, roll-pitch-yaw (rad; degrees with --deg): R = Rz(Y) Ry(P) Rx(R); "
                        "without it only the position is matched")
    p.add_argument("--guess", nargs="+", metavar="Q",
                   help="starting joint values (selects the solution: the one nearest them), in the file's "
                        "coordinate order or name=value pairs (names left out: mid-limits, else 0)")
    p.add_argument("--deg", action="store_true", help="angles (--rpy, revolute --guess, the output) in degrees")
    p.add_argument("--tol", type=float_arg, help="tolerance on |Δp|/L and |Δθ| (default 1e-12)")
    p.add_argument("--max-iter", type=int_arg, default=200, help="most Levenberg–Marquardt iterations (default 200)")
    p.add_argument("--all", action="store_true",
                   help="list every solution of the pose (needs --rpy, takes no --guess): the loop closure solved "
                        "by homotopy (linkwork.loops.ik_closure); those outside the joint limits listed apart")
    p.add_argument("--method", choices=("homotopy", "general_6r", "multistart"), default="homotopy",
                   help="with --all: 'homotopy' (complete, the default), 'general_6r' (a 6R arm: one start set "
                        "for every arm, complete) or 'multistart' (fast, never complete)")
    p.add_argument("--json", action="store_true", help="print a JSON document instead of a table")


def _guess(ctx, tree, tokens, deg: bool):
    g = default_guess(tree)
    if tokens:
        d = values(tokens, ctx.q_names, ctx.kind, "--guess", deg, partial=True)
        g = np.array([d.get(n, g[i]) for i, n in enumerate(ctx.q_names)])
    return g


def _document(ctx, sol, target, deg: bool) -> dict:
    kinds = ctx.kind
    conv = (lambda n, v: math.degrees(v) if deg and kinds[n] in ANGULAR else v)
    rpy = R_to_rpy(sol.motion.R)
    return {"command": "ik", "linkwork_version": package_version(), "mechanism": ctx.info(),
            "frame": sol.frame, "units": {"angle": "deg" if deg else "rad"},
            "target": target,
            "coordinates": [{"name": n, "value": float(conv(n, v))} for n, v in zip(ctx.q_names, sol.q)],
            "solver": {"converged": bool(sol.converged), "iterations": int(sol.iterations),
                       "residual": float(sol.residual), "position_error": float(sol.position_error),
                       "angle_error": float(sol.angle_error), "length_scale": float(sol.scale)},
            "pose": {"p": sol.motion.p.tolist(), "R": sol.motion.R.tolist(),
                     "rpy": [float(math.degrees(x) if deg else x) for x in rpy]}}


def _text(doc: dict) -> str:
    a = doc["units"]["angle"]
    s = doc["solver"]
    lines = [f"Inverse kinematics of {doc['mechanism']['name']}: frame {doc['frame']!r}",
             f"  target p = ({', '.join(f'{x:.6g}' for x in doc['target']['p'])})"
             + ("" if doc["target"]["rpy"] is None else
                f", rpy = ({', '.join(f'{x:.6g}' for x in doc['target']['rpy'])}) {a}"),
             f"  converged in {s['iterations']} iterations: |Δp| = {s['position_error']:.3g}, "
             f"|Δθ| = {s['angle_error']:.3g} rad", "", f"  coordinate        value [{a} or m]"]
    lines += [f"  {c['name']:<16} {c['value'] + 0.0: .9f}" for c in doc["coordinates"]]
    return "\n".join(lines) + "\n"


def _plain(x):
    """A report as JSON values: mappings and sequences kept, NumPy numbers as Python ones."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    return float(x) if isinstance(x, (float, np.floating)) else x


def _all_document(ctx, sol, target, deg: bool) -> dict:
    conv = (lambda n, v: math.degrees(v) if deg and ctx.kind[n] in ANGULAR else v)
    rows = (lambda Q: [[float(conv(n, v)) for n, v in zip(ctx.q_names, q)] for q in Q])
    rep = _plain(sol.report)
    return {"command": "ik", "all": True, "linkwork_version": package_version(), "mechanism": ctx.info(),
            "frame": sol.frame, "units": {"angle": "deg" if deg else "rad"}, "target": target,
            "coordinate_names": list(ctx.q_names), "solutions": rows(sol.q), "outside_limits": rows(sol.outside_limits),
            "certified": [bool(c) for c in sol.certified], "position_error": sol.position_error.tolist(),
            "angle_error": sol.angle_error.tolist(), "length_scale": float(sol.scale), "report": rep}


def _all_text(doc: dict) -> str:
    a, rep = doc["units"]["angle"], doc["report"]
    head = "  #  " + "".join(f"{n:>14}" for n in doc["coordinate_names"])
    lines = [f"Every inverse-kinematics solution of {doc['mechanism']['name']}: frame {doc['frame']!r}",
             f"  target p = ({', '.join(f'{x:.6g}' for x in doc['target']['p'])}), "
             f"rpy = ({', '.join(f'{x:.6g}' for x in doc['target']['rpy'])}) {a}",
             f"  {rep.get('method')}: {len(doc['solutions'])} inside the joint limits, "
             f"{len(doc['outside_limits'])} outside; complete: {'yes' if rep.get('complete') else 'not known'}"
             + "".join(f", {k} {rep[k]}" for k in ("paths", "finite", "real", "at_infinity", "failed") if k in rep),
             "", f"  values [{a} or m]", head]
    lines += [f"  {k + 1:<3}" + "".join(f"{v + 0.0:14.6f}" for v in q) for k, q in enumerate(doc["solutions"])]
    if doc["outside_limits"]:
        lines += ["", "  outside the joint limits", head]
        lines += [f"  {k + 1:<3}" + "".join(f"{v + 0.0:14.6f}" for v in q) for k, q in enumerate(doc["outside_limits"])]
    return "\n".join(lines) + "\n"


def _run_all(ctx, args, tree, frame, p, rpy) -> int:
    if rpy is None or args.guess:
        raise InputError("ik --all lists every solution of a full pose: give --rpy, and no --guess")
    sol = inverse_kinematics(tree, frame, (rpy_to_R(rpy), p), all_solutions=True, method=args.method,
                             tol=args.tol, raise_on_failure=False)
    doc = _all_document(ctx, sol, {"p": p.tolist(), "rpy": list(args.rpy)}, args.deg)
    print_text(json.dumps(doc, indent=2) + "\n" if args.json else _all_text(doc))
    return 0


def run_ik(args: argparse.Namespace) -> int:
    ctx = load(args.file)
    if ctx.closed:
        raise InputError(f"{args.file}: 'linkwork ik' is for tree robots; this mechanism has closed loops "
                         "(use 'linkwork solve' or 'linkwork modes')")
    tree = ctx.tree
    frame = args.frame or tree.names[-1]
    p = np.array(args.xyz, dtype=float)
    rpy = None if args.rpy is None else np.radians(args.rpy) if args.deg else np.array(args.rpy, dtype=float)
    if args.all:
        return _run_all(ctx, args, tree, frame, p, rpy)
    target = p if rpy is None else (rpy_to_R(rpy), p)
    sol = inverse_kinematics(tree, frame, target, _guess(ctx, tree, args.guess, args.deg),
                             position_only=rpy is None, tol=args.tol, max_iter=args.max_iter)
    doc = _document(ctx, sol, {"p": p.tolist(), "rpy": None if args.rpy is None else list(args.rpy)}, args.deg)
    print_text(json.dumps(doc, indent=2) + "\n" if args.json else _text(doc))
    return 0
