"""All assembly modes by parameter homotopy from the cached start set, against multistart LM given the same time.

For the 4-bar (4, 1, 3, 3.5), the planar 3-RPR and the lecture's 3-RPS in SS form: the start set (made
once by two total-degree solves at a random complex parameter point, then read from the disk cache), then a
batch of K random actuated value sets solved by ``homotopy_solve_batch`` (all K × S paths in one batch):
ms per instance, complex and real solutions per second, and the total-degree homotopy per instance for
comparison.  Then multistart Levenberg–Marquardt (``lw.assembly_modes``, ``distinct="configuration"``)
on the same instances with as many starts as fit in the homotopy's time per instance (calibrated on a
first run): the fraction of the homotopy's real modes it finds (a real mode is found when a multistart
mode has the same passive coordinates, angles wrapped, to 1e-6).

Then the compiled tracker (:mod:`linkwork.homotopy.compiled`, the default of ``track_parameters`` when
the family has an atom form) against the NumPy reference loop (the same family without ``atoms``) on the
same K = 20 and K = 200 instances, in one run: ms per instance for the whole ``track_parameters`` call and
for the tracking alone (the rest is the NumPy end game and the per-instance summary: Newton at t = 0,
merging, SVD, α-test), the CPU time of the compiled tracking (``time.process_time``: with one Numba thread
(``NUMBA_NUM_THREADS=1``) the cost per core, unaffected by other processes' load), and the threads used.

Run: ``python -m benchmarks.bench_homotopy`` (``--quick``: fewer instances; ``--tracker``: only the
compiled-vs-NumPy table; ``--stewart``: add the 6-6 Stewart–Gough SS form, 40 paths of 9 unknowns, at the
first K — its monodromy start set is built once if not in the cache).  Timings with ``time.perf_counter``, one run each (the machine's load shows in them).
"""

from __future__ import annotations

import sys
import time

import numpy as np

import linkwork as lw
import linkwork.homotopy.parameter as parameter_module
from linkwork.homotopy import ParameterFamily, track_parameters
from linkwork.loops.polynomial import (homotopy_solve, homotopy_solve_batch, parameter_family, polynomial_system,
                                       start_set)
from linkwork.mechanisms.parallel import four_bar, planar_3rpr, stewart_gough_ss, three_rps_ss

BASE = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.9]]
PLATFORM = [[0.0, 0.0], [0.4, 0.0], [0.2, 0.3]]


def cases(rng, k):
    """(name, mechanism, values (k, n_actuated)) of the three benchmarks."""
    rpr = planar_3rpr(BASE, PLATFORM)
    home = np.array([float(rpr.home[n]) for n in rpr.compile().actuated_names])
    return [("4-bar", four_bar(4.0, 1.0, 3.0, 3.5), rng.uniform(-np.pi, np.pi, (k, 1))),
            ("3-RPR", rpr, home * rng.uniform(0.8, 1.25, (k, 3))),
            ("3-RPS (SS)", three_rps_ss(0.7, 1.0), rng.uniform(0.8, 1.3, (k, 3)))]


def found_fraction(lm, q_hom, modes) -> tuple:
    """(homotopy real modes that multistart found, of how many)."""
    pas = list(lm.passive)
    got = np.array([s.q_tree[pas] for s in modes]).reshape(len(modes), len(pas))
    hit = sum(bool(len(got)) and np.min(np.abs(np.angle(np.exp(1j * (got - row[pas])))).max(1)) < 1e-6
              for row in q_hom)
    return hit, len(q_hom)


def multistart(m, names, values, n_starts):
    try:
        return lw.assembly_modes(m, dict(zip(names, map(float, values))), n_starts=n_starts,
                                 distinct="configuration")
    except lw.ConvergenceError:                         # NoAssemblyError: nothing closed
        return []


def calibrate(m, names, values, budget_s: float) -> int:
    """The number of multistart starts that takes ``budget_s``: a + b n fitted to runs of 50 and 400."""
    t = []
    multistart(m, names, values, 50)                    # warm-up (caches, first calls)
    for n in (50, 400):
        t0 = time.perf_counter()
        multistart(m, names, values, n)
        t.append(time.perf_counter() - t0)
    b = max((t[1] - t[0]) / 350, 1e-9)
    a = max(t[0] - 50 * b, 0.0)
    return int(min(max(1, (budget_s - a) / b), 20000))


def bench_one(name, m, V, n_total_degree: int = 2) -> dict:
    lm = m.compile()
    ps = polynomial_system(lm)
    t0 = time.perf_counter()
    st = start_set(ps)
    t_start = time.perf_counter() - t0
    homotopy_solve_batch(ps, V[:1])                     # warm-up: the compiled tracker loads from Numba's cache
    t0 = time.perf_counter()
    results, qs = homotopy_solve_batch(ps, V)
    t_batch = time.perf_counter() - t0
    t0 = time.perf_counter()
    for v in V[:n_total_degree]:
        homotopy_solve(ps, dict(zip(lm.actuated_names, map(float, v))))
    t_td = (time.perf_counter() - t0) / n_total_degree
    per = t_batch / len(V)
    n_starts = calibrate(m, lm.actuated_names, V[0], per)
    hit = total = 0
    t0 = time.perf_counter()
    for v, q in zip(V, qs):
        h, n = found_fraction(lm, q, multistart(m, lm.actuated_names, v, n_starts))
        hit, total = hit + h, total + n
    t_ms = (time.perf_counter() - t0) / len(V)
    return dict(name=name, S=len(st.solutions), paths_td=int(st.counts[2]), source=st.source, t_start=t_start,
                K=len(V), ms=1e3 * per, complex_per_s=sum(r.counts["finite"] for r in results) / t_batch,
                real_per_s=sum(r.counts["real"] for r in results) / t_batch, td_ms=1e3 * t_td,
                complete=all(r.complete for r in results), n_starts=n_starts, ms_ms=1e3 * t_ms, hit=hit, total=total)


class _Timed:
    """Wraps ``parameter_module.<name>`` (the tracker that track_parameters calls) and sums its time."""

    def __init__(self, name):
        self.name, self.seconds, self.cpu = name, 0.0, 0.0
        self.inner = getattr(parameter_module, name)

    def __enter__(self):
        def timed(*a, **k):
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                return self.inner(*a, **k)
            finally:
                self.seconds += time.perf_counter() - t0
                self.cpu += time.process_time() - c0
        setattr(parameter_module, self.name, timed)
        return self

    def __exit__(self, *exc):
        setattr(parameter_module, self.name, self.inner)


def bench_tracker(name, m, V) -> dict:
    """ms per instance of track_parameters, compiled vs NumPy reference, on the instances V (K, k)."""
    ps = polynomial_system(m.compile())
    st, fam = start_set(ps), parameter_family(ps)
    ref = ParameterFamily(fam.exponents, fam.coefficients, fam.n_params)       # atoms=None: the NumPy loop
    track_parameters(fam, st, V[:2])                                           # compile / load the kernel
    out = dict(name=name, K=len(V), S=len(st.solutions))
    for label, f, inner in (("compiled", fam, "track_compiled"), ("numpy", ref, "track")):
        with _Timed(inner) as tm:
            t0 = time.perf_counter()
            rs = track_parameters(f, st, V)
            total = time.perf_counter() - t0
        out[label] = (1e3 * total / len(V), 1e3 * tm.seconds / len(V), all(r.complete for r in rs),
                      [r.counts["finite"] for r in rs], 1e3 * tm.cpu / len(V))
    out["same"] = out["compiled"][3] == out["numpy"][3]
    return out


def stewart_case(rng, k):
    """(name, the 6-6 Stewart–Gough SS form of tests/test_big_systems.py, k leg-length sets of random poses)."""
    g = np.random.default_rng(3)
    a = np.deg2rad([0, 10, 120, 130, 240, 250]) + 0.05 * g.standard_normal(6)
    b = np.deg2rad([-20, 40, 100, 160, 220, 280]) + 0.05 * g.standard_normal(6)
    base = np.stack([np.cos(a), np.sin(a), 0.1 * g.standard_normal(6)], 1)
    plat = 0.6 * np.stack([np.cos(b), np.sin(b), 0.1 * g.standard_normal(6)], 1)
    p = np.array([0.0, 0.0, 1.0]) + 0.1 * rng.standard_normal((k, 3))
    w = 0.2 * rng.standard_normal((k, 3))
    R = np.stack([_rotvec(v) for v in w])
    legs = np.linalg.norm(p[:, None] + np.einsum("kij,lj->kli", R, plat) - base[None], axis=-1)
    return "Stewart–Gough 6-6 (SS)", stewart_gough_ss(base, plat), legs


def _rotvec(v):
    """R = exp([v]×) by Rodrigues' formula."""
    th = np.linalg.norm(v)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / max(th, 1e-300)
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def tracker_table(rng, sizes=(20, 200), stewart: bool = False) -> None:
    import numba
    print(f"\ncompiled tracker vs NumPy reference ({numba.get_num_threads()} Numba threads)")
    print("| mechanism | paths / instance | K | compiled: ms / instance (tracking only) | compiled tracking, CPU ms "
          "/ instance | NumPy: ms / instance (tracking only) | speed-up, tracking | all complete | same counts |")
    print("|---|---|---|---|---|---|---|---|---|")
    for k in sizes:
        for name, m, V in cases(rng, k) + ([stewart_case(rng, k)] if stewart and k == sizes[0] else []):
            r = bench_tracker(name, m, V)
            c, n = r["compiled"], r["numpy"]
            print(f"| {name} | {r['S']} | {k} | {c[0]:.2f} ({c[1]:.2f}) | {c[4]:.2f} | {n[0]:.1f} ({n[1]:.1f}) "
                  f"| {n[1] / c[1]:.0f}× "
                  f"| {c[2] and n[2]} | {r['same']} |")


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    k = 5 if "--quick" in argv else 20
    if "--tracker" not in argv:
        modes_table(k)
    tracker_table(np.random.default_rng(1), (k, 10 * k), stewart="--stewart" in argv)


def modes_table(k: int) -> None:
    rows = [bench_one(*c) for c in cases(np.random.default_rng(0), k)]
    print("| mechanism | start set (paths → S) | start set | K | ms / instance | complex sol/s | real sol/s "
          "| total degree ms / instance | all complete | multistart starts (ms / instance) | real modes found by multistart |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['name']} | {r['paths_td']} → {r['S']} | {r['source']} {r['t_start']:.3g} s | {r['K']} | {r['ms']:.1f} "
              f"| {r['complex_per_s']:.0f} | {r['real_per_s']:.0f} | {r['td_ms']:.0f} | {r['complete']} "
              f"| {r['n_starts']} ({r['ms_ms']:.1f}) | {r['hit']} of {r['total']} |")


if __name__ == "__main__":
    main()
