"""Every assembly mode of a 6-6 Stewart–Gough platform (40 complex), from a monodromy start set.

For the SS form (``stewart_gough_ss``: 9 unknowns, total degree 373,248) and the 6-UPS joint graph
(``stewart_gough``: 30 unknowns): the start set made once by monodromy in a fresh cache directory (its build
time), then batches of K random real instances (leg lengths of random poses) solved by
``homotopy_solve_batch`` (K × 40 paths in one batch): ms per instance (wall), CPU seconds per instance
(``time.process_time``, all threads), instances per second, and whether every instance was complete with
40 solutions.  Then multistart Levenberg–Marquardt (``lw.assembly_modes``) on the same instances with as many
starts as fit in the homotopy's time per instance: how many of the real postures it finds.  The physical
estimate beside it: 40 paths × ~40 steps × (RK4: 4 Jacobians + ≤ 3 Newton: ~7 evaluations and solves of
a 10 × 10 complex system, ~3 kflop each) ≈ 40 · 40 · 20 kflop ≈ 30 Mflop ≈ 10 ms at a few Gflop/s per core —
less when the steps are longer.  Bertini 2 is not run: it would track the 373,248 total-degree paths (its
Python bindings have no monodromy), hours on this machine.

The 6-UPS form twice: with the table-driven evaluation, and with its generated straight-line evaluation
(:mod:`linkwork.homotopy.straight_line`: compiled once per structure, ≈ 90 s, then loaded from the cache;
a solve compiles it itself only from a batch of ≈ 76,000 paths).

Then, for K = 100 SS instances, the best of 5 runs split into path tracking, the batch summary and the rest
(:func:`breakdown`; with ``NUMBA_NUM_THREADS=1`` the per-core figures).

Run: ``python -m benchmarks.bench_modes_large`` (``--quick``: K ≤ 20, no 6-UPS build).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time

import numpy as np

import linkwork as lw
from linkwork.homotopy import parameter as hp
from linkwork.homotopy import straight_line
from linkwork.loops.polynomial import cached_polynomial_system, homotopy_solve_batch, start_set
from linkwork.mechanisms.parallel import stewart_geometry, stewart_gough, stewart_gough_ss


def geometry(seed: int = 3):
    """The Stewart–Gough geometry of the benchmark (:func:`linkwork.mechanisms.parallel.stewart_geometry`)."""
    return stewart_geometry(seed)


def instances(base, plat, k: int, seed: int = 11) -> np.ndarray:
    """Leg lengths (k, 6) of k random poses near the home pose."""
    rng = np.random.default_rng(seed)
    p = np.array([0.0, 0.0, 1.0]) + 0.1 * rng.standard_normal((k, 3))
    R = lw.so3.rpy_to_R(0.2 * rng.standard_normal((k, 3)))
    return np.linalg.norm(p[:, None] + np.einsum("kij,lj->kli", R, plat) - base[None], axis=-1)


def build_time(mech) -> tuple:
    """(seconds, start set) of a monodromy build in a fresh cache directory."""
    old = os.environ.get("LINKWORK_CACHE_DIR")
    with tempfile.TemporaryDirectory() as d:
        os.environ["LINKWORK_CACHE_DIR"] = d
        try:
            ps = cached_polynomial_system(mech.compile())
            t0 = time.perf_counter()
            st = start_set(ps)
            return time.perf_counter() - t0, st
        finally:
            if old is None:
                os.environ.pop("LINKWORK_CACHE_DIR", None)
            else:
                os.environ["LINKWORK_CACHE_DIR"] = old


def solve_rate(ps, V) -> dict:
    t0, c0 = time.perf_counter(), time.process_time()
    results, qs = homotopy_solve_batch(ps, V)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return dict(K=len(V), ms=1e3 * wall / len(V), cpu_ms=1e3 * cpu / len(V), per_s=len(V) / wall,
                ok=all(r.complete and r.counts["finite"] == 40 for r in results),
                real=[int(r.counts["real"]) for r in results], qs=qs)


def breakdown(ps, V, repeat: int = 5) -> dict:
    """ms per instance (best of ``repeat``) of the whole batch solve, of its path tracking
    (``track_compiled``) and of its summary (``summarise_batch``: end points' residuals, singularity test,
    polishing, α-test), measured by wrapping the two inside one ``homotopy_solve_batch``."""
    track, summary, seen = hp.track_compiled, hp.summarise_batch, {"track": [], "summary": []}

    def timed(f, key):
        def g(*a, **k):
            t0 = time.perf_counter()
            out = f(*a, **k)
            seen[key].append(time.perf_counter() - t0)
            return out
        return g
    best = dict(total=np.inf, track=np.inf, summary=np.inf)
    hp.track_compiled, hp.summarise_batch = timed(track, "track"), timed(summary, "summary")
    try:
        for _ in range(repeat):
            seen["track"].clear(), seen["summary"].clear()
            t0 = time.perf_counter()
            homotopy_solve_batch(ps, V)
            best["total"] = min(best["total"], time.perf_counter() - t0)
            best["track"] = min(best["track"], seen["track"][0])
            best["summary"] = min(best["summary"], seen["summary"][0])
    finally:
        hp.track_compiled, hp.summarise_batch = track, summary
    return {k: 1e3 * v / len(V) for k, v in best.items()}


def captured_homotopy(ps, V):
    """(the AtomHomotopy, start points, groups, options) of the first tracking in ``homotopy_solve_batch(ps, V)``."""
    seen, track = {}, hp.track_compiled

    def spy(hom, X, g, **kw):
        seen.setdefault("call", (hom, np.array(X), np.array(g), kw))
        return track(hom, X, g, **kw)
    hp.track_compiled = spy
    try:
        homotopy_solve_batch(ps, V)
    finally:
        hp.track_compiled = track
    return seen["call"]


def generated_evaluation(ps, V) -> tuple:
    """("compiled" or "loaded", seconds): the structure's straight-line evaluation
    (:mod:`linkwork.homotopy.straight_line`) made ready in this process — compiled if its marker says it is
    not on disk yet (the 6-UPS form's: ≈ 90 s), else loaded from the cache."""
    hd = captured_homotopy(ps, V)[0].arrays
    how = "loaded" if straight_line.is_compiled(hd) else "compiled"
    t0 = time.perf_counter()
    straight_line.structural_function(hd)
    return how, time.perf_counter() - t0


def multistart_found(mech, names, V, qs, budget_s) -> tuple:
    """(real postures multistart finds with the starts that fit in budget_s per instance, of how many)."""
    lm = mech.compile()
    t0 = time.perf_counter()
    lw.assembly_modes(mech, dict(zip(names, map(float, V[0]))), n_starts=200)
    per_start = max((time.perf_counter() - t0) / 200, 1e-6)
    n = int(max(1, budget_s / per_start))
    hit = total = 0
    for v, q in zip(V, qs):
        try:
            modes = lw.assembly_modes(mech, dict(zip(names, map(float, v))), n_starts=n)
            got = np.stack([m.frame("platform").p_WF for m in modes])
        except lw.ConvergenceError:
            got = np.zeros((0, 3))
        ref = lm.frame_motion(lm.tree_kinematics(q), "platform").p_WF
        hit += sum(bool(len(got)) and np.abs(got - r).max(-1).min() < 1e-6 for r in ref)
        total += len(ref)
    return hit, total, n


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    base, plat = geometry()
    ss, ups = stewart_gough_ss(base, plat), stewart_gough(base, plat)
    t_ss, st = build_time(ss)
    print(f"SS form: start set {len(st.solutions)} postures in {t_ss:.1f} s (counts {st.counts.tolist()}: "
          "monodromy [classes, loops, paths]; quaternion by class [classes, classes again, paths per run])")
    ps = cached_polynomial_system(ss.compile())
    names = ps.loop_model.actuated_names
    start_set(ps)                                                   # into the user cache (loads next time)
    homotopy_solve_batch(ps, instances(base, plat, 2))              # compile / load the kernel
    how, t_gen = generated_evaluation(ps, instances(base, plat, 2))
    print(f"SS form: its generated evaluation {how} in {t_gen:.1f} s (once per structure)")
    print("| form | K | ms per instance (wall) | CPU ms per instance | instances/s | all 40 and complete |")
    print("|---|---|---|---|---|---|")
    rows = {}
    for K in ((1, 20) if quick else (1, 20, 200, 1000)):
        r = solve_rate(ps, instances(base, plat, K))
        rows[K] = r
        print(f"| SS | {K} | {r['ms']:.2f} | {r['cpu_ms']:.2f} | {r['per_s']:.0f} | {r['ok']} |")
    b = breakdown(ps, instances(base, plat, 100))
    print(f"SS, K = 100, best of 5 (ms per instance): whole solve {b['total']:.2f}, tracking {b['track']:.2f}, "
          f"summary {b['summary']:.2f}, the rest (end points' Newton, set-up, to_q) "
          f"{b['total'] - b['track'] - b['summary']:.2f}")
    if not quick:
        t_ups, st_u = build_time(ups)
        print(f"6-UPS: start set {len(st_u.solutions)} postures by monodromy in {t_ups:.1f} s")
    psu = cached_polynomial_system(ups.compile())
    start_set(psu)
    V20 = instances(base, plat, 20)
    generate = straight_line.worth_generating
    straight_line.worth_generating = lambda hd, n: False           # the table-driven evaluation first
    try:
        homotopy_solve_batch(psu, instances(base, plat, 2))
        ru = solve_rate(psu, V20)
    finally:
        straight_line.worth_generating = generate
    print(f"| 6-UPS, tables | 20 | {ru['ms']:.2f} | {ru['cpu_ms']:.2f} | {ru['per_s']:.0f} | {ru['ok']} |")
    how, t_gen = generated_evaluation(psu, instances(base, plat, 2))
    rg = solve_rate(psu, V20)
    print(f"| 6-UPS, generated | 20 | {rg['ms']:.2f} | {rg['cpu_ms']:.2f} | {rg['per_s']:.0f} | {rg['ok']} |")
    print(f"6-UPS / SS per instance (K = 20): {ru['ms'] / rows[20]['ms']:.1f}× with the tables, "
          f"{rg['ms'] / rows[20]['ms']:.1f}× with its generated evaluation ({how} in {t_gen:.1f} s, once per structure)")
    V = instances(base, plat, 20)
    hit, total, n = multistart_found(ss, names, V, rows[20]["qs"], rows[20]["ms"] / 1e3)
    print(f"multistart LM in the same time per instance ({n} starts): {hit} of the {total} real postures "
          f"(homotopy: all {total}, and the {40 * 20 - total} complex ones)")


if __name__ == "__main__":
    main()
