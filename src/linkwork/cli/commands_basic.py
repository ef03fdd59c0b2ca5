"""The commands ``demo``, ``analyze`` and ``mobility``: each a ``configure(parser)`` and a ``run(args)``.

``analyze`` computes a tree's kinematics with :func:`linkwork.engines.kinematics` (``--engine``:
the engine floor's names, :data:`ENGINE_CHOICES`); a URDF robot is that tree itself.

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_analyze(p)
>>> p.parse_args(["planar_3r", "--q", "0", "0", "0", "--engine", "fast"]).engine
'fast'
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections import Counter

import numpy as np

from .. import demo, report
from ..io import mechanism_from_model
from ..loops import MobilityWarning, constraints
from ..mobility import mobility
from ..engines import ENGINE_ALIASES, ENGINES
from ..engines import kinematics as engine_kinematics
from .common import add_output_options, emit, float_arg, values
from .loaded import coordinates, load, state

__all__ = ["configure_demo", "run_demo", "configure_analyze", "run_analyze", "configure_mobility", "run_mobility",
           "ENGINE_CHOICES", "ENGINE_HELP"]

#: the values of ``--engine``: the engines, then their older names
ENGINE_CHOICES = tuple(ENGINES) + tuple(ENGINE_ALIASES)
ENGINE_HELP = ("how a tree's kinematics is computed: 'numpy' (the reference), 'generic' (the generic Numba "
               "kernel; alias 'fast'), 'generated' (a kernel generated for the model: seconds to compile once, "
               "then faster; alias 'compiled'), or 'auto' (the default: numpy for few samples, else generic)")


# ====================================================================== demo
def configure_demo(p: argparse.ArgumentParser) -> None:
    def three(flag, key, unit):
        p.add_argument(flag, nargs=3, type=float_arg, metavar=("V1", "V2", "V3"), default=demo.DEFAULTS[key],
                       help=f"{unit} (default: {' '.join(f'{v:g}' for v in demo.DEFAULTS[key])})")

    three("--lengths", "lengths", "planar 3R link lengths l1 l2 l3 in m")
    three("--theta", "theta_deg", "planar 3R joint angles in degrees")
    three("--theta-dot", "theta_dot", "planar 3R joint rates in rad/s")
    three("--theta-ddot", "theta_ddot", "planar 3R joint accelerations in rad/s^2")
    p.add_argument("--ascii", action="store_true", help="plain ASCII output (default: Unicode if the terminal has it)")
    p.add_argument("--numeric-only", action="store_true", help="skip the symbolic part")
    p.add_argument("--picture", metavar="PATH", default=demo.DEFAULT_PICTURE,
                   help=f"where to write the picture of both mechanisms (.png, .svg, .pdf; default: "
                        f"{demo.DEFAULT_PICTURE} in the current directory)")
    p.add_argument("--no-picture", action="store_true", help="do not write the picture")


def run_demo(args: argparse.Namespace) -> int:
    return demo.run(sys.stdout, unicode=False if args.ascii else None, numeric_only=args.numeric_only,
                    lengths=args.lengths, theta_deg=args.theta, theta_dot=args.theta_dot,
                    theta_ddot=args.theta_ddot, picture=None if args.no_picture else args.picture)


# ====================================================================== analyze
def configure_analyze(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name (e.g. puma560)")
    p.add_argument("--q", nargs="+", required=True, metavar="Q",
                   help="joint coordinates (rad or m): all, in the file's coordinate order, or name=value "
                        "pairs (names left out are 0, the home pose) — like --qd, --qdd and lw.kinematics' mappings")
    p.add_argument("--qd", nargs="+", metavar="QD", help="joint rates (rad/s or m/s); names left out are 0")
    p.add_argument("--qdd", nargs="+", metavar="QDD", help="joint accelerations (rad/s² or m/s²); names left out are 0")
    p.add_argument("--deg", action="store_true", help="revolute values in degrees (°, °/s, °/s²)")
    p.add_argument("--engine", choices=ENGINE_CHOICES, default="auto", help=ENGINE_HELP)
    add_output_options(p)


def _vector(ctx, tokens, what: str, deg: bool):
    """A coordinate vector from --qd/--qdd tokens (names left out are 0)."""
    d = values(tokens, ctx.q_names, ctx.kind, what, deg, partial=True)
    return np.array([d.get(n, 0.0) for n in ctx.q_names])


def run_analyze(args: argparse.Namespace) -> int:
    ctx = load(args.file)
    qv = values(args.q, ctx.q_names, ctx.kind, "--q", args.deg, partial=True)
    q = np.array([qv.get(n, 0.0) for n in ctx.q_names])
    qd = _vector(ctx, args.qd, "--qd", args.deg) if (args.qd or args.qdd) else None
    qdd = _vector(ctx, args.qdd, "--qdd", args.deg) if args.qdd else None
    kin = engine_kinematics(ctx.tree, q, qd, qdd, engine=args.engine)
    for name, v, _, lo, hi in ctx.tree.outside_limits(q):
        warnings.warn(f"{name} = {v:.6g} is outside its joint limits [{lo:.6g}, {hi:.6g}] "
                      f"(computed all the same)", stacklevel=1)
    if ctx.closed:
        r = float(np.abs(constraints(ctx.lm, q)).max())
        if r > 1e-9:
            warnings.warn(f"the loops are not closed at these coordinates (|Φ|∞ = {r:.3g}); "
                          "'linkwork solve' finds the passive joints for given actuated ones", stacklevel=1)
    doc = report.document("analyze", ctx.info(), **state(ctx, kin, args.frame, args.body, args.point),
                          coordinates=coordinates(ctx, q, qd, qdd))
    return emit(args, doc, lambda d, u: report.kinematics_text(d, u, [ctx.title()]))


# ====================================================================== mobility
def configure_mobility(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name (e.g. four_bar)")
    add_output_options(p, frame=False)


def _mobility_section(ctx, mech, r) -> dict:
    count = Counter(j.type for j in mech.joints)
    dof = {j.type: j.dof for j in mech.joints}
    return {"n_bodies": r.n_bodies, "n_joints": r.n_joints,
            "joint_types": {t: {"count": n, "freedom": dof[t]} for t, n in count.items()},
            "sum_freedoms": int(sum(r.freedoms)), "n_distances": r.n_distances, "planar": bool(r.planar),
            "grubler_spatial": int(r.grubler_spatial),
            "grubler_planar": None if r.grubler_planar is None else int(r.grubler_planar),
            "n_coordinates": len(ctx.q_names), "n_constraints": int(r.n_constraints), "rank": int(r.rank),
            "rank_mobility": int(r.rank_mobility), "n_actuated": int(r.n_actuated), "actuated": ctx.actuated,
            "assembled": bool(r.assembled), "notes": list(r.notes)}


def run_mobility(args: argparse.Namespace) -> int:
    ctx = load(args.file)
    # mobility counts bodies and joints of a mechanism graph: a URDF robot is read as one for it
    mech = ctx.mech if ctx.mech is not None else mechanism_from_model(ctx.tree, name=ctx.name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MobilityWarning)      # the report's notes say the same
        r = mobility(mech)
    doc = report.document("mobility", ctx.info(), mobility=_mobility_section(ctx, mech, r))
    head = [f"Mobility of {ctx.title()}"]
    return emit(args, doc, lambda d, u: report.mobility_text(d, u, head))
