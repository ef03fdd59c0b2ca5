"""The homotopy tracker's two evaluations on one system: the tables and the generated straight-line code.

For the 6-6 Stewart–Gough SS form (``stewart_gough_ss``, 7 unknowns, 730 coefficient × value products), on
the parameter homotopy of K = 100 random instances (4,000 paths): µs per evaluation of H, H_X, H_t by the
table-driven kernel and by the structure's generated function (:mod:`linkwork.homotopy.straight_line`),
and ms per instance of tracking all paths with each (best of 5, one thread unless ``NUMBA_NUM_THREADS``
says otherwise), with the compilation time of the generated function in a fresh cache directory.  The
physical estimate beside it: 730 complex multiply-adds ≈ 5.8 kflop per evaluation, ≈ 1 µs at 6 Gflop/s —
the scalar rate of one core.

Run: ``python -m benchmarks.bench_homotopy_generated``.
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from benchmarks.bench_modes_large import captured_homotopy, geometry, instances
from linkwork.homotopy import parameter as hp
from linkwork.homotopy import straight_line
from linkwork.loops.polynomial import cached_polynomial_system, start_set
from linkwork.mechanisms.parallel import stewart_gough_ss


def best(f, repeat=5) -> float:
    out = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        out = min(out, time.perf_counter() - t0)
    return out


def main():
    base, plat = geometry()
    ps = cached_polynomial_system(stewart_gough_ss(base, plat).compile())
    start_set(ps)
    V = instances(base, plat, 100)
    hom, X0, g, kw = captured_homotopy(ps, V)
    old = os.environ.get("LINKWORK_CACHE_DIR")
    with tempfile.TemporaryDirectory() as d:
        os.environ["LINKWORK_CACHE_DIR"] = d
        straight_line._FUNCTIONS.clear()
        t0 = time.perf_counter()
        straight_line.structural_function(hom.arrays)
        compile_s = time.perf_counter() - t0
        if old is None:
            os.environ.pop("LINKWORK_CACHE_DIR")
        else:
            os.environ["LINKWORK_CACHE_DIR"] = old
    rng = np.random.default_rng(0)
    t = rng.random(len(X0))
    print(f"SS form: {straight_line.program_size(hom.arrays)} products; the generated function compiled in "
          f"{compile_s:.1f} s (fresh cache)")
    print("| evaluation | µs per evaluation | tracking, ms per instance (K = 100) |")
    print("|---|---|---|")
    for gen in (False, True):
        hom.evaluate(X0[:10], t[:10], g[:10], generated=gen)
        ev = best(lambda: hom.evaluate(X0, t, g, generated=gen)) / len(X0)
        tr = best(lambda: hp.track_compiled(hom, X0, g, generated=gen, **kw)) / len(V)
        print(f"| {'generated' if gen else 'tables'} | {1e6 * ev:.2f} | {1e3 * tr:.2f} |")


if __name__ == "__main__":
    main()
