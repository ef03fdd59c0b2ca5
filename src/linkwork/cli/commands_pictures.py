"""The commands ``plot`` and ``animate``: a picture of one configuration (:func:`linkwork.plot.draw`), an
animation along a trajectory (:func:`linkwork.plot.animate`; closed loops followed by :func:`linkwork.follow`).

Both claim their ``-o`` file before computing anything (:class:`~linkwork.cli.common.OutputFile`: an
unwritable place or a folder is one error at once) and write it whole or not at all (a temporary file
beside it, renamed when complete).

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_animate(p)
>>> p.parse_args(["four_bar", "--trajectory", "t.csv", "-o", "a.gif"]).fps is None
True
"""

from __future__ import annotations

import argparse
import contextlib

import numpy as np

from .. import plot, progress
from ..points import point_kinematics
from ..errors import InputError
from ..kinematics import kinematics
from ..loops import follow, solve
from .common import OutputFile, check_suffix, int_arg, print_text, read_csv, values
from .loaded import actuated_values, guess, load

__all__ = ["configure_plot", "run_plot", "configure_animate", "run_animate"]


# ====================================================================== plot
def configure_plot(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--q", nargs="+", metavar="Q", help="tree coordinates: all, in order, or name=value pairs (names left out are 0), drawn as given")
    g.add_argument("--set", nargs="+", metavar="NAME=VALUE", help="actuated values; closed loops are solved first")
    p.add_argument("--guess", nargs="+", metavar="NAME=VALUE", help="starting values of passive coordinates")
    p.add_argument("--mode", type=int_arg, metavar="K", help="draw assembly mode K as numbered by 'linkwork modes'")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees")
    p.add_argument("-o", "--output", required=True, metavar="PICTURE", help="the picture to write: .png, .svg or .pdf")
    p.add_argument("--frames", action="store_true", help="draw every body's x, y, z axes (red, green, blue)")
    p.add_argument("--no-labels", action="store_true", help="leave out the body and point names")
    p.add_argument("--title", help="the picture's title (default: the mechanism's name)")
    _view_option(p)


def _view_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--view", choices=("auto",) + tuple(plot.VIEWS), default="auto",
                   help="the plane drawn (xy, xz, yz) or 3d; auto (default): 2-D when the mechanism is planar")


def _tree_only(args) -> None:
    if args.mode is not None or args.guess:
        raise InputError("--guess and --mode are for closed loops; this mechanism is a tree")


def _configuration(ctx, args):
    """The kinematics to draw: --q as given, or --set (closed loops solved first)."""
    if args.q:
        if args.mode is not None or args.guess:
            raise InputError("--guess and --mode go with --set (solving the loops), not with --q")
        qv = values(args.q, ctx.q_names, ctx.kind, "--q", args.deg, partial=True)
        return kinematics(ctx.tree, np.array([qv.get(n, 0.0) for n in ctx.q_names]))
    act = actuated_values(ctx, args.set, args.deg)
    if ctx.closed:
        return solve(ctx.mech, act, guess(ctx, args, act)).kinematics
    _tree_only(args)
    return kinematics(ctx.tree, np.array([act[n] for n in ctx.q_names]))


def run_plot(args: argparse.Namespace) -> int:
    check_suffix(args.output, ("png", "svg", "pdf"), "-o")
    plot.require()
    with OutputFile(args.output, "-o") as out:                # claimed before anything is computed
        ctx = load(args.file)
        kin = _configuration(ctx, args)
        fig = plot.draw(kin, frames=args.frames, labels=not args.no_labels,
                        title=args.title if args.title is not None else ctx.name, loops=ctx.lm, view=args.view)
        out.write(lambda path: plot.save(fig, path))
    what = []
    if ctx.cut_joints:
        what.append(f"{len(ctx.cut_joints)} cut joint(s)")
    if ctx.n_distances:
        what.append(f"{ctx.n_distances} distance constraint(s) dashed")
    print_text(f"wrote {args.output}" + (f" ({', '.join(what)})" if what else "") + "\n")
    return 0


# ====================================================================== animate
def configure_animate(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name")
    p.add_argument("--trajectory", required=True, metavar="CSV",
                   help="CSV with a header of actuated joint names (trees: coordinate names) and optionally t [s]")
    p.add_argument("-o", "--output", required=True, metavar="GIF|MP4", help="the animation to write (.gif or .mp4)")
    p.add_argument("--histories", metavar="PICTURE", help="also write the time histories q, q̇, q̈ of every "
                   "coordinate (.png/.svg/.pdf; rates by differences of the followed samples)")
    p.add_argument("--fps", type=float, help="frames per second (default: real time from the t column, else 15)")
    p.add_argument("--guess", nargs="+", metavar="NAME=VALUE", help="starting values of passive coordinates")
    p.add_argument("--mode", type=int_arg, metavar="K", help="follow assembly mode K (numbered at the first row)")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees")
    p.add_argument("--frames", action="store_true", help="draw every body's axes")
    p.add_argument("--title", help="the animation's title (default: the mechanism's name)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _view_option(p)


def _trajectory(ctx, args, cols, T: int):
    """(kinematics along the rows, rows done): closed loops followed from the first row's mode."""
    names = ctx.input_names()
    if not ctx.closed:
        _tree_only(args)
        q = np.stack([np.array(cols[n]) for n in ctx.q_names], -1)
        return kinematics(ctx.tree, q), T, q
    path = {n: np.array(cols[n]) for n in names}
    sol = follow(ctx.mech, path, guess(ctx, args, {n: v[0] for n, v in path.items()}))
    if sol.q_tree.shape[0] < 2:
        raise InputError(f"the path could be followed for {sol.q_tree.shape[0]} of {T} steps only; "
                         "nothing to animate")
    return sol.kinematics, sol.q_tree.shape[0], sol.q_tree


#: the frame rates a GIF can carry (its frame delay is in hundredths of a second, at most 655.35 s)
FPS_RANGE = (0.01, 100.0)


def _fps(args, t) -> float:
    fps = args.fps
    if fps is None:
        fps = 15.0
        if t is not None and len(t) >= 2 and t[-1] > t[0]:
            fps = min(50.0, max(1.0, (len(t) - 1) / (t[-1] - t[0])))
    if not (FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        raise InputError(f"--fps must be between {FPS_RANGE[0]:g} and {FPS_RANGE[1]:g} frames per second, got {fps:g}")
    return fps


def _point_paths(ctx, kin) -> dict:
    """{name: p (T, 3)} of the file's named points along the followed samples (none for a URDF's frames)."""
    out = {}
    for name, (body, xyz) in ctx.points.items():
        if body in kin.model.names:
            out[name] = np.asarray(point_kinematics(kin, body, xyz).p, dtype=float)
    return out


def _histories(ctx, kin, q, t, fps: float, path, title: str) -> None:
    """The trajectory's q, q̇, q̈ against time, and the speed |v| and acceleration |a| of each named point
    (rates by second-order differences of the samples)."""
    t = np.arange(len(q)) / fps if t is None else np.asarray(t[:len(q)], dtype=float)
    if len(q) < 3 or np.any(np.diff(t) <= 0):
        raise InputError("--histories needs at least 3 rows at increasing times")
    qd = np.gradient(q, t, axis=0, edge_order=2)
    qdd = np.gradient(qd, t, axis=0, edge_order=2)
    names = list(ctx.q_names)
    series = {"q [rad, m]": dict(zip(names, q.T)), "q̇ [rad/s, m/s]": dict(zip(names, qd.T)),
              "q̈ [rad/s², m/s²]": dict(zip(names, qdd.T))}
    points = _point_paths(ctx, kin)
    if points:
        v = {n: np.gradient(p, t, axis=0, edge_order=2) for n, p in points.items()}
        series["point speed |v| [m/s]"] = {n: np.linalg.norm(x, axis=-1) for n, x in v.items()}
        series["point acceleration |a| [m/s²]"] = {
            n: np.linalg.norm(np.gradient(x, t, axis=0, edge_order=2), axis=-1) for n, x in v.items()}
    plot.histories(path, t, series, title)


def run_animate(args: argparse.Namespace) -> int:
    check_suffix(args.output, ("gif", "mp4"), "-o")
    if args.histories:
        check_suffix(args.histories, ("png", "svg", "pdf"), "--histories")
    plot.require(mp4=args.output.lower().endswith(".mp4"))
    with OutputFile(args.output, "-o") as out, \
            (OutputFile(args.histories, "--histories") if args.histories else contextlib.nullcontext()) as hist:
        ctx = load(args.file)
        cols, t = read_csv(args.trajectory, ctx.input_names(), ctx.input_kinds, args.deg)
        T = len(next(iter(cols.values())))
        if T < 2:
            raise InputError(f"{args.trajectory}: an animation needs at least 2 rows, got {T}")
        with progress.bar(None, "following the path", enabled=not args.quiet and ctx.closed, tick=True):
            kin, done, q = _trajectory(ctx, args, cols, T)
        fps = _fps(args, t)
        title = args.title if args.title is not None else ctx.name
        if hist is not None:
            hist.write(lambda path: _histories(ctx, kin, q, t, fps, path, title))
        with progress.bar(done, "animate", enabled=not args.quiet, unit="frame") as bar:
            out.write(lambda path: plot.animate(kin, path, fps=int(round(fps)), frames=args.frames, title=title,
                                                loops=ctx.lm, progress=lambda i, n: bar.update(), view=args.view))
    print_text(f"wrote {args.output}: {done} frames at {int(round(fps))} frames/s"
               + ("" if done == T else f" (the path was followed for {done} of {T} rows)")
               + (f"; {args.histories}: q, q̇, q̈ of {len(ctx.q_names)} coordinates"
                  + (f", |v| and |a| of {len(ctx.points)} point(s)" if ctx.points else "") if args.histories else "")
               + "\n")
    return 0
