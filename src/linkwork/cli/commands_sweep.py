"""The command ``sweep``: inputs sampled over ranges, outputs written to a CSV (and/or NPY files), plotted.

A tree, or a grid (two or more ranges) of a closed loop, is :func:`linkwork.sweep`
(in-process or on Dask; a closed loop's grid filled by continuation on the start's assembly mode);
one range of a closed loop follows one assembly mode step by step
(:func:`linkwork.follow`, in pieces of ``--chunk`` samples for the progress bar).

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_sweep(p)
>>> p.parse_args(["planar_3r", "--range", "theta1=0:1:3", "-o", "a.csv", "--engine", "generated"]).engine
'generated'
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import math
import sys
import time
import warnings

import numpy as np

from .. import plot, progress, report
from ..errors import InputError
from ..joints import ANGULAR
from ..loops import follow
from ..sweep import CHUNK_LOOP, CHUNK_TREE, sweep
from .commands_basic import ENGINE_CHOICES, ENGINE_HELP
from .common import PROG, OutputFile, check_suffix, int_arg, parse_range, print_text, values
from .loaded import default_output, guess, load, output_arrays, rates

__all__ = ["configure_sweep", "run_sweep"]


def configure_sweep(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml or .urdf mechanism file, or a shipped file's name")
    p.add_argument("--range", nargs="+", required=True, metavar="NAME=START:STOP:STEPS", dest="ranges",
                   help="sample NAME at STEPS values from START to STOP (several ranges: every combination)")
    p.add_argument("--set", nargs="+", metavar="NAME=VALUE",
                   help="values of the other inputs (default: the file's home for closed loops, 0 for trees)")
    p.add_argument("--rates", nargs="+", metavar="NAME=VALUE", help="input rates: adds velocity columns")
    p.add_argument("--guess", nargs="+", metavar="NAME=VALUE", help="starting values of passive coordinates")
    p.add_argument("--mode", type=int_arg, metavar="K", help="follow assembly mode K (numbered at the first sample)")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees")
    p.add_argument("--output", action="append", metavar="NAME", dest="outputs",
                   help="a body, point or point frame whose motion to write (repeatable; default: as for "
                        "'linkwork modes')")
    p.add_argument("-o", metavar="CSV", dest="csv", help="the CSV file to write (needed unless --out-dir is given)")
    p.add_argument("--out-dir", metavar="DIR", dest="out_dir",
                   help="also (or instead) write every column group as a .npy file with a manifest.json, chunk "
                        "by chunk (docs/sweep.md)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the sweep already in --out-dir (its files are removed first); without it, refused")
    p.add_argument("--resume", action="store_true",
                   help="finish the interrupted sweep in --out-dir (the same command): only its chunks not written")
    p.add_argument("--chunk", type=int_arg, metavar="N",
                   help="samples per chunk: the unit of work, memory and progress (default: about 1/50 of the "
                        "sweep, at most 32768 for trees and 1024 for closed loops)")
    p.add_argument("--scheduler", metavar="ADDRESS|local",
                   help="run the chunks on Dask: 'local' (a local cluster of --workers processes, closed at the "
                        "end) or a scheduler address such as tcp://host:8786 (needs linkwork's 'dist' extra)")
    p.add_argument("--workers", type=int_arg, metavar="N", help="worker processes of --scheduler local (default 2)")
    p.add_argument("--engine", choices=ENGINE_CHOICES, default="auto", help=ENGINE_HELP)
    p.add_argument("--plot", metavar="PICTURE", help="also plot the histories (one range) or the workspace (several)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _units(ctx, names) -> dict:
    """{input name: "rad" or "m"} for the picture's axis labels."""
    return {n: "rad" if ctx.input_kinds.get(n) in ANGULAR else "m" for n in names}


def _check_flags(args) -> None:
    if args.csv is None and args.out_dir is None:
        raise InputError("give -o CSV, --out-dir DIR, or both")
    if args.csv is not None:
        check_suffix(args.csv, ("csv",), "-o")
    if args.plot:
        check_suffix(args.plot, ("png", "svg", "pdf"), "--plot")
        plot.require()                                   # the extra checked before anything is computed
    if args.chunk is not None and args.chunk < 1:
        raise InputError(f"--chunk must be at least 1, got {args.chunk}")
    if args.workers is not None and (args.scheduler != "local" or args.workers < 1):
        raise InputError("--workers N (N ≥ 1) sets the size of --scheduler local")


def _fixed_inputs(ctx, args, rn) -> dict:
    """The values of the inputs not swept: --set, else the file's home (closed loops) or 0 (trees)."""
    names = ctx.input_names()
    fixed = values(args.set, names, ctx.input_kinds, "--set", args.deg, partial=True)
    clash = [n for n in fixed if n in rn]
    if clash:
        raise InputError(f"{', '.join(clash)}: given by --range and by --set")
    defaults = {}
    for n in names:
        if n not in rn and n not in fixed:
            if ctx.closed and n not in ctx.home:
                raise InputError(f"--set: no value for {n} (not swept, and the file's home has none)")
            defaults[n] = float(ctx.home.get(n, 0.0)) if ctx.closed else 0.0
    return {**defaults, **fixed}


def _header(ctx, outputs, with_rates: bool) -> list:
    """CSV columns: every coordinate, then each output's position (and velocity, ω; points have no ω)."""
    header = list(ctx.q_names)
    for o in outputs:
        header += [f"{o}.x", f"{o}.y", f"{o}.z"]
        if with_rates:
            header += [f"{o}.vx", f"{o}.vy", f"{o}.vz"] + ([] if o in ctx.points else [f"{o}.wx", f"{o}.wy", f"{o}.wz"])
    return header


#: above this many rows a CSV sweep says that --out-dir (NumPy .npy files) is the fast way
CSV_HINT_ROWS = 100_000


def write_csv_blocks(path, header, blocks, total: int, show: bool = True) -> int:
    """:func:`linkwork.report.write_csv`'s file byte for byte (csv's ``\\r\\n`` rows, floats by ``repr``),
    written a block (2-D float array) at a time under a progress bar; returns the row count."""
    n = 0
    with open(path, "w", newline="", encoding="utf-8") as f, \
            progress.bar(total, "writing CSV", enabled=show, unit="row") as bar:
        csv.writer(f).writerow(header)
        for block in blocks:
            f.write("".join([",".join(map(repr, r)) + "\r\n" for r in block.tolist()]))
            n += len(block)
            bar.update(len(block))
    return n


def csv_hint(n: int, seconds: float, quiet: bool) -> None:
    """One line on stderr after a CSV of more than :data:`CSV_HINT_ROWS` rows: --out-dir is ~5-10x faster."""
    if n > CSV_HINT_ROWS and not quiet:
        print(f"{PROG}: note: writing {n} rows as CSV took {seconds:.1f} s; --out-dir DIR stores the same "
              "sweep as NumPy .npy files, several times faster (and resumable with --resume)", file=sys.stderr)


def run_sweep(args: argparse.Namespace) -> int:
    """The outputs (-o, --plot) are claimed before anything is computed, and written whole or not at all."""
    _check_flags(args)
    with contextlib.ExitStack() as stack:
        args.csv_out = None if args.csv is None else stack.enter_context(OutputFile(args.csv, "-o"))
        args.plot_out = None if not args.plot else stack.enter_context(OutputFile(args.plot, "--plot"))
        return _run_sweep(args)


def _run_sweep(args: argparse.Namespace) -> int:
    ctx = load(args.file)
    names = ctx.input_names()
    ranges = [parse_range(t, names, ctx.input_kinds, args.deg) for t in args.ranges]
    rn = [r[0] for r in ranges]
    if len(set(rn)) != len(rn):
        raise InputError("--range: each name may be swept once")
    fixed = _fixed_inputs(ctx, args, rn)
    N = math.prod(k for _, _, _, k in ranges)
    qd = rates(ctx, args.rates, args.deg, "--rates") if args.rates else None
    outputs = args.outputs or [default_output(ctx)]
    for o in outputs:
        if o not in ctx.bodies and o not in ctx.points and o not in ctx.point_frames:
            raise InputError(f"--output: no body, point or point frame named {o!r}; bodies are "
                             f"{', '.join(ctx.bodies)}")
    if not (ctx.closed and len(ranges) == 1):
        return _chunked_sweep(args, ctx, ranges, fixed, qd, outputs, N)
    if args.scheduler is not None or args.out_dir is not None:
        raise InputError("a one-range sweep of a closed loop follows one assembly mode step by step, in this "
                         "process; --scheduler and --out-dir are for grids (two or more ranges) and trees")
    return _follow_sweep(args, ctx, ranges, fixed, qd, outputs, N)


# ---------------------------------------------------------------------- one range of a closed loop
def _follow_in_pieces(ctx, args, inputs: dict, qd, N: int, prog):
    """Follow one assembly mode along the samples, ``chunk`` at a time (overlapping one step, so that
    continuity is checked across pieces): (q rows, kinematics rows, samples done or None if it stopped)."""
    names = ctx.input_names()
    chunk = args.chunk or max(1, -(-N // 50))
    q_rows, kin_rows = [], []
    start = guess(ctx, args, {n: inputs[n][0] for n in names})
    last = None
    for s in range(0, N, chunk):
        lo = max(0, s - 1) if last is not None else s
        path = {n: inputs[n][lo:s + chunk] for n in names}
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            sol = follow(ctx.mech, path, last if last is not None else start)
        for w in rec:       # the path is followed in pieces: say where its steps start
            warnings.warn(f"{w.message} (steps counted from sample {lo + 1} of {N})", w.category, stacklevel=1)
        got = sol if last is None or s == 0 else sol[1:]
        if got.q_tree.shape[0]:
            q_rows.append(got.q_tree)
            kin_rows.append(got.kinematics if qd is None else got.motion(qd).kinematics)
            last = got.q_tree[-1]
        prog.update(min(chunk, N - s))
        if getattr(sol, "stopped_at", None) is not None:
            return q_rows, kin_rows, sum(len(r) for r in q_rows)
    return q_rows, kin_rows, None


def _table_rows(ctx, q_rows, kin_rows, outputs, with_rates: bool) -> list:
    """CSV rows: every coordinate, then each output's position (and velocity, ω)."""
    rows = []
    for q, kin in zip(q_rows, kin_rows):
        cols = [q[:, i] for i in range(q.shape[1])]
        for o in outputs:
            p, v, w = output_arrays(ctx, kin, o)
            cols += [p[:, k] for k in range(3)]
            if with_rates:
                cols += [v[:, k] for k in range(3)] + ([] if o in ctx.points else [w[:, k] for k in range(3)])
        rows += [list(r) for r in np.stack(cols, -1).astype(float)]
    return rows


def _follow_sweep(args, ctx, ranges, fixed, qd, outputs, N: int) -> int:
    rn = [r[0] for r in ranges]
    grids = np.meshgrid(*[np.linspace(a, b, k) for _, a, b, k in ranges], indexing="ij")
    inputs = {n: g.ravel() for n, g in zip(rn, grids)}
    for n, v in fixed.items():
        inputs[n] = np.full(N, v)
    prog = progress.bar(N, f"{PROG} sweep", enabled=not args.quiet, unit="sample")
    try:
        q_rows, kin_rows, stopped = _follow_in_pieces(ctx, args, inputs, qd, N, prog)
    finally:
        prog.close()
    header = _header(ctx, outputs, qd is not None)
    rows = _table_rows(ctx, q_rows, kin_rows, outputs, qd is not None)
    n = args.csv_out.write(lambda path: report.write_csv(path, header, rows))
    msg = f"wrote {args.csv}: {n} rows, {len(header)} columns ({', '.join(header[:3])}, …)"
    if stopped is not None:
        msg += f"; the path was followed for {stopped} of {N} samples"
    if args.plot:
        args.plot_out.write(lambda path: report.sweep_plot(path, header, rows, rn, outputs, ctx.name,
                                                                       _units(ctx, rn)))
        msg += f"; plotted to {args.plot}"
    print_text(msg.replace("…", "...") + "\n")
    return 0


# ---------------------------------------------------------------------- trees and grids: lw.sweep
def _fields(ctx, outputs, with_rates: bool) -> list:
    fields = ["q"]
    for o in outputs:
        fields.append(f"{o}.p")
        if with_rates:
            fields += [f"{o}.v"] + ([] if o in ctx.points else [f"{o}.w"])
    return fields


def _chunked_sweep(args, ctx, ranges, fixed, qd, outputs, N: int) -> int:
    """A tree, or a grid of a closed loop: :func:`linkwork.sweep`, in-process or on Dask, the
    closed loop's grid filled from the start on one assembly mode (samples not reached: nan)."""
    rn = [r[0] for r in ranges]
    spec = {n: (a, b, k) for n, a, b, k in ranges}
    spec.update({n: v for n, v in fixed.items() if n not in spec})
    fields = _fields(ctx, outputs, qd is not None)
    start = guess(ctx, args, {n: (spec[n][0] if n in rn else spec[n]) for n in ctx.input_names()}) \
        if ctx.closed else None
    chunk = args.chunk or max(1, min(CHUNK_LOOP if ctx.closed else CHUNK_TREE, -(-N // 50)))
    prog = progress.bar(N, f"{PROG} sweep", enabled=not args.quiet, unit="sample")
    res = sweep(ctx.mech if ctx.mech is not None else ctx.tree, spec, qd=qd, outputs=fields, chunk=chunk,
                scheduler=args.scheduler, n_workers=args.workers or 2, out_dir=args.out_dir, progress=prog,
                guess=start, warm_start=False, overwrite=args.overwrite, engine=args.engine,
                resume=args.resume)
    header = _header(ctx, outputs, qd is not None)

    def blocks():
        step = 65536
        for lo in range(0, res.n, step):
            hi = min(res.n, lo + step)
            yield np.concatenate([np.asarray(res[f][lo:hi], dtype=float).reshape(hi - lo, -1) for f in fields], 1)

    table = [r for b in blocks() for r in b.tolist()] if args.plot else None
    parts = []
    if args.csv is not None:
        t0 = time.perf_counter()
        n = args.csv_out.write(lambda path: report.write_csv(path, header, table) if table is not None else
                               write_csv_blocks(path, header, blocks(), res.n, not args.quiet))
        parts.append(f"wrote {args.csv}: {n} rows, {len(header)} columns ({', '.join(header[:3])}, …)")
        csv_hint(n, time.perf_counter() - t0, args.quiet)
    if args.out_dir is not None:
        shown = list(res.keys())
        parts.append(f"wrote {args.out_dir}: {res.n} samples, {len(shown)} fields "
                     f"({', '.join(shown[:3])}{', …' if len(shown) > 3 else ''}) and manifest.json")
    if args.scheduler is not None:
        parts[-1] += f" (on {res.manifest.get('scheduler', args.scheduler)})"
    msg = "; ".join(parts)
    if args.plot:
        args.plot_out.write(lambda path: report.sweep_plot(path, header, table, rn, outputs, ctx.name,
                                                                       _units(ctx, rn)))
        msg += f"; plotted to {args.plot}"
    print_text(msg.replace("…", "...") + "\n")
    return 0
