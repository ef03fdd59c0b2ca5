"""URDF reading and model building against the number of links (issue 13, item 9: cost before failing).

A generated serial chain of n revolute links (each joint: ``<origin xyz rpy>``, ``<axis>``, ``<limit>``)
is read with :func:`linkwork.parse_urdf`; the table gives the wall and CPU seconds, the µs per link and
the ratio to the previous row's per-link cost (1 for a linear reader, n₂/n₁ for a quadratic one).

Figures from one session (2-core shared box, load 4–6, Python 3.11; CPU seconds of ``parse_urdf``, the
old code run from a copy of the tree before the change, in the same session):

=========  ===================  ==============  ==========================================
links      before               after           where the time went before
=========  ===================  ==============  ==========================================
2 000      0.81 (406 µs/link)   0.26 (129)      ``ModelBuilder._index``/``_append``:
10 000     10.6 (1059 µs/link)  1.34 (134)      ``name in list`` and ``list.index`` per body
20 000     24.5 (1225 µs/link)  2.45 (123)      (O(n) each → O(n²)); ``rpy_to_R`` as three
100 000    ≈ 8 min (extrap.)    14.8 (148)      3×3 products of stacked elementary rotations
=========  ===================  ==============  ==========================================

Wall time was about twice the CPU time on that loaded box (the issue's campaign: 23.6 s and 82 s for
10⁴ and 2·10⁴ links before).

The fix: the builder keeps ``{name: index}`` and a set of coordinate names; ``rpy_to_R`` writes the
nine entries out (scalar ``math`` road for one rotation, one vectorised pass for a batch: 150 →
15 µs per call); a rotation made from finite roll-pitch-yaw is not re-checked for orthonormality;
the URDF number reader checks for nan/inf words only when a value fails to parse.  What is left is
linear (the µs per link flat in n): expat and the element handlers, the number reader, the per-body checks.

Run: ``python -m benchmarks.bench_urdf_build [--sizes 2000 10000 20000 100000]``.
"""

from __future__ import annotations

import argparse
import time


def chain_urdf(n: int) -> str:
    """A serial chain of ``n`` revolute joints (n + 1 links) as URDF text."""
    parts = ['<robot name="chain">', '<link name="l0"/>']
    for i in range(1, n + 1):
        parts.append(f'<link name="l{i}"/>')
        parts.append(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
                     f'<origin xyz="0.1 0 0" rpy="0.01 0.02 0.03"/><axis xyz="0 0 1"/>'
                     f'<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


def main(argv=None) -> None:
    from linkwork.io.urdf import parse_urdf

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000, 10000, 20000, 100000])
    args = ap.parse_args(argv)
    print(f"{'links':>8} {'wall s':>8} {'CPU s':>8} {'µs/link':>8} {'ratio':>6}")
    prev = None
    for n in args.sizes:
        text = chain_urdf(n)
        w0, c0 = time.perf_counter(), time.process_time()
        m = parse_urdf(text)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        assert m.nq == n
        per = 1e6 * cpu / n
        ratio = "" if prev is None else f"{per / prev:6.2f}"
        print(f"{n:>8} {wall:8.2f} {cpu:8.2f} {per:8.1f} {ratio:>6}")
        prev = per


if __name__ == "__main__":
    main()
