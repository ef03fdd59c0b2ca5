"""The headline comparison of issue 5, repeated: every body's pose + velocity + classical acceleration of the UR5.

Measured side by side on the same configurations of example-robot-data's UR5
URDF (12 bodies, 6 joints; 5 fixed links), µs per configuration:

=====================  =========================================================================
column                 what is timed
=====================  =========================================================================
lw.compiled            ``compile_kinematics(model)(q, qd, qdd)``: kernel generated for the model
                       (all 12 bodies, fresh result arrays)
lw.compiled out=       the same writing into the arrays of a previous result
lw.compiled 7 out=     the model after ``merge_fixed`` (7 bodies: the ground and the 6 moving
                       links — the bodies Pinocchio's ``forwardKinematics`` computes; the fixed
                       links become frames), writing into a previous result
lw.fast / out=         the generic fused kernel ``fast_kinematics`` (12 bodies)
pin loop               ``forwardKinematics(model, data, q, v, a)`` once per configuration from
                       Python (placements, spatial velocities and spatial — not classical —
                       accelerations of the 7 joint frames; nothing copied out)
pin loop +EE           the same plus ``updateFramePlacements`` and the end effector's
                       ``getFrameClassicalAcceleration``
pin rnea ∥2            ``rneaInParallel`` on 2 threads (this forward pass plus a backward pass)
=====================  =========================================================================

Single configuration: ``CompiledKinematics.into(out, q, qd, qdd)`` (overwrites a
result, like Pinocchio's ``data``), the plain call, and ``fast_kinematics``,
against one ``forwardKinematics`` call.

The whole measurement is run ``ROUNDS`` times (3); the tables give the median of the
rounds (each round's figure is itself the median of at least ``REPEATS`` timed calls, short
calls repeated within ``BUDGET`` seconds, up to 2000 times) and the
range over rounds; speed-ups are medians of the per-round ratios (each ratio from
figures measured in the same round).  Pinocchio's loop is timed on 2,000
configurations (its cost per configuration does not depend on N).

Run: ``python -m benchmarks.bench_compiled [--quick] [--docs]`` (``--docs`` rewrites the
section between the ``compiled:`` markers of docs/performance.md).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import linkwork as lw
from benchmarks.bench_peers import ROBOTS, Robot, erd_robots_dir, header, median_time, pin_loop, pin_parallel, \
    quiet, write_docs

ROUNDS = 3
REPEATS = 3
#: seconds of repeated calls per figure (short calls are repeated up to 2000 times: medians of many)
BUDGET = 0.5
BATCHES = (1_000, 100_000, 1_000_000)
PIN_SAMPLE = 2_000
TARGETS = {"pin loop": 10.0, "pin rnea ∥2": 2.0}          # issue 5: ≥ 10× the loop, ≥ 2× rneaInParallel(2)


def setup():
    d = erd_robots_dir()
    rel, mimic, ee = ROBOTS["UR5"]
    with quiet():
        rb = Robot("UR5", d / rel, mimic, ee)
    merged = lw.merge_fixed(rb.model)
    t0 = time.perf_counter()
    ck = lw.compile_kinematics(rb.model)
    ck.kernel("acc")
    t_ck = time.perf_counter() - t0
    ck7 = lw.compile_kinematics(merged)
    ck7.kernel("acc")
    return rb, merged, ck, ck7, t_ck


def one_round(rb, merged, ck, ck7, batches, rng):
    m = rb.model
    nmax = max(batches)
    Q, QD, QDD = (rng.uniform(-1.0, 1.0, (nmax, m.nq)) for _ in range(3))
    r = {}
    pin_acc = pin_loop(rb)["acc"]
    pin_ee = pin_loop(rb, "ee")["acc"]
    t = median_time(pin_acc(Q[:PIN_SAMPLE], QD[:PIN_SAMPLE], QDD[:PIN_SAMPLE]), budget=BUDGET)
    r["pin loop"] = {n: 1e6 * t / PIN_SAMPLE for n in batches}
    t = median_time(pin_ee(Q[:PIN_SAMPLE], QD[:PIN_SAMPLE], QDD[:PIN_SAMPLE]), budget=BUDGET)
    r["pin loop +EE"] = {n: 1e6 * t / PIN_SAMPLE for n in batches}
    par = pin_parallel(rb, 2)["acc"]
    r["pin rnea ∥2"] = {}
    r["lw.compiled"], r["lw.compiled out="], r["lw.compiled 7 out="], r["lw.fast"], r["lw.fast out="] = \
        {}, {}, {}, {}, {}
    for n in batches:
        q, qd, qdd = Q[:n], QD[:n], QDD[:n]
        r["pin rnea ∥2"][n] = 1e6 * median_time(par(q, qd, qdd), REPEATS, budget=BUDGET) / n
        r["lw.compiled"][n] = 1e6 * median_time(lambda: ck(q, qd, qdd), REPEATS, budget=BUDGET) / n
        held = ck(q, qd, qdd)
        r["lw.compiled out="][n] = 1e6 * median_time(lambda: ck(q, qd, qdd, out=held), REPEATS, budget=BUDGET) / n
        held = None
        held7 = ck7(q, qd, qdd)
        r["lw.compiled 7 out="][n] = 1e6 * median_time(lambda: ck7(q, qd, qdd, out=held7), REPEATS, budget=BUDGET) / n
        held7 = None
        r["lw.fast"][n] = 1e6 * median_time(lambda: lw.fast_kinematics(m, q, qd, qdd), REPEATS, budget=BUDGET) / n
        heldf = lw.fast_kinematics(m, q, qd, qdd)
        r["lw.fast out="][n] = 1e6 * median_time(lambda: lw.fast_kinematics(m, q, qd, qdd, out=heldf), REPEATS, budget=BUDGET) / n
        heldf = None
    # single configuration
    import pinocchio as pin

    with quiet():
        pm = pin.buildModelFromUrdf(str(rb.path))
    data = pm.createData()
    perm = np.empty(pm.nq, dtype=int)
    for j in range(1, pm.njoints):
        perm[pm.idx_qs[j]] = m.q_position(pm.names[j])
    q1, qd1, qdd1 = (np.ascontiguousarray(x[0]) for x in (Q, QD, QDD))
    pq, pv, pa = (np.ascontiguousarray(x[perm]) for x in (q1, qd1, qdd1))
    one = ck(q1, qd1, qdd1)
    one7 = ck7(q1, qd1, qdd1)
    s = {"pin forwardKinematics": median_time(lambda: pin.forwardKinematics(pm, data, pq, pv, pa), budget=0.3),
         "lw.compiled into": median_time(lambda: ck.into(one, q1, qd1, qdd1), budget=0.3),
         "lw.compiled 7 into": median_time(lambda: ck7.into(one7, q1, qd1, qdd1), budget=0.3),
         "lw.compiled call": median_time(lambda: ck(q1, qd1, qdd1), budget=0.3),
         "lw.fast call": median_time(lambda: lw.fast_kinematics(m, q1, qd1, qdd1), budget=0.3)}
    return r, {k: 1e6 * v for k, v in s.items()}


COLS = ["lw.compiled", "lw.compiled out=", "lw.compiled 7 out=", "lw.fast", "lw.fast out=", "pin loop",
        "pin loop +EE", "pin rnea ∥2"]
MINE = ["lw.compiled", "lw.compiled out=", "lw.compiled 7 out=", "lw.fast", "lw.fast out="]


def report(rounds, singles, batches, rb, merged, ck, t_ck):
    def med(col, n):
        return statistics.median(rd[col][n] for rd in rounds)

    def rng_(col, n):
        xs = [rd[col][n] for rd in rounds]
        return f"{min(xs):.3g}–{max(xs):.3g}"

    st = ck.stats["acc"]
    L = [f"`python -m benchmarks.bench_compiled`: {header()}.",
         f"UR5 URDF ({rb.model.n_bodies} bodies, nq = {rb.model.nq}); merged: {merged.n_bodies} bodies. "
         f"{len(rounds)} rounds, each figure the median of ≥ {REPEATS} calls (repeated within ~{BUDGET} s); "
         "table: median over rounds (range).",
         f"Generated program (acc level, 12 bodies): {st['assignments']} assignments, {st['operations']} operations; "
         f"derived in {st['derive_s']:.2f} s, printed in {st['print_s']:.2f} s, compiled/loaded in "
         f"{st['compile_s']:.2f} s (first compile_kinematics + kernel call in this process: {t_ck:.2f} s; "
         "a later process loads Numba's cache).",
         "\n**UR5, every body's pose + velocity + classical acceleration**, µs per configuration\n",
         "| N | " + " | ".join(COLS) + " |", "|---:|" + "---:|" * len(COLS)]
    for n in batches:
        L.append(f"| {n:,} | " + " | ".join(f"{med(c, n):.3g} ({rng_(c, n)})" for c in COLS) + " |")
    L += ["\nspeed-up (peer time / linkwork time, median of the per-round ratios; target in brackets):\n",
          "| N | linkwork column | vs pin loop [10×] | vs pin loop +EE | vs pin rnea ∥2 [2×] |", "|---:|---|---:|---:|---:|"]
    for n in batches:
        for c in MINE:
            cells = []
            for peer in ("pin loop", "pin loop +EE", "pin rnea ∥2"):
                x = statistics.median(rd[peer][n] / rd[c][n] for rd in rounds)
                mark = " ✓" if peer in TARGETS and x >= TARGETS[peer] else ""
                cells.append(f"{x:.1f}×{mark}")
            L.append(f"| {n:,} | {c} | " + " | ".join(cells) + " |")
    L += ["\n**One configuration**, µs per call (median over rounds; range)\n", "| call | µs | vs pin |", "|---|---:|---:|"]
    for k in singles[0]:
        xs = [s[k] for s in singles]
        ratio = statistics.median(s[k] / s["pin forwardKinematics"] for s in singles)
        L.append(f"| {k} | {statistics.median(xs):.3g} ({min(xs):.3g}–{max(xs):.3g}) | {ratio:.1f}× pin's time |")
    return "\n".join(L)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one round, small batches (a smoke run)")
    ap.add_argument("--docs", action="store_true", help="write the results into docs/performance.md")
    args = ap.parse_args(argv)
    try:
        import numba  # noqa: F401
        import pinocchio  # noqa: F401
    except ImportError as e:
        print(f"bench_compiled: {e.name} is not installed; skipping (install the bench extra)")
        return
    if erd_robots_dir() is None:
        print("bench_compiled: example-robot-data is not installed; skipping")
        return
    rb, merged, ck, ck7, t_ck = setup()
    batches = (1_000, 10_000) if args.quick else BATCHES
    rounds, singles = [], []
    for k in range(1 if args.quick else ROUNDS):
        r, s = one_round(rb, merged, ck, ck7, batches, np.random.default_rng(k))
        rounds.append(r)
        singles.append(s)
        print(f"  round {k + 1} done", flush=True)
    text = report(rounds, singles, batches, rb, merged, ck, t_ck)
    print(text)
    if args.docs:
        write_docs(text, "compiled")


if __name__ == "__main__":
    main()
