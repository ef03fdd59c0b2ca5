"""The delta robot as the real robot (``delta_robot(..., parallelograms=True)``): the platform stays
level and the assemblies are the two points of the three arms' sphere intersection (closed form).

The six-rod model (the default, ``parallelograms=False``) is checked to contain the same two level
assemblies among its modes, plus tilted ones (which the real robot's parallelograms exclude).
"""

from __future__ import annotations

import numpy as np
import pytest

import linkwork as lw
from linkwork.mechanisms.parallel import delta_robot

GEOMETRY = (0.2, 0.05, 0.3, 0.6)          # base radius, platform radius, upper arm, forearm (m)


def sphere_intersection(th, rb, rp, lu, ll):
    """The two platform centres (upper, lower): |p − C_i| = ll with C_i = E_i − rp r̂_i (trilateration)."""
    C = []
    for i in range(3):
        ph = 2 * np.pi * i / 3
        r = np.array([np.cos(ph), np.sin(ph), 0.0])
        E = (rb + lu * np.cos(th[i])) * r - np.array([0.0, 0.0, lu * np.sin(th[i])])
        C.append(E - rp * r)
    P1, P2, P3 = C
    ex = (P2 - P1) / np.linalg.norm(P2 - P1)
    i_ = ex @ (P3 - P1)
    ey = P3 - P1 - i_ * ex
    ey /= np.linalg.norm(ey)
    ez = np.cross(ex, ey)
    d, j = np.linalg.norm(P2 - P1), ey @ (P3 - P1)
    x = d / 2                                        # equal radii: x = (r1² − r2² + d²) / 2d
    y = (i_ * i_ + j * j - 2 * i_ * x) / (2 * j)
    z2 = ll * ll - x * x - y * y
    assert z2 > 0, "not assembled"
    base = P1 + x * ex + y * ey
    pts = [base + s * np.sqrt(z2) * ez for s in (1.0, -1.0)]
    return sorted(pts, key=lambda p: -p[2])


@pytest.mark.parametrize("th", [(0.3, 0.2, 0.4), (0.0, 0.0, 0.0), (-0.4, 0.6, 0.1), (1.0, 0.9, 1.1)])
def test_real_delta_has_exactly_the_two_level_assemblies_of_the_sphere_intersection(th):
    m = delta_robot(*GEOMETRY, parallelograms=True)
    modes = lw.assembly_modes(m, {f"theta{i + 1}": th[i] for i in range(3)})
    assert len(modes) == 2
    poses = [s.pose("platform") for s in modes]
    for R, _ in poses:
        assert np.abs(R - np.eye(3)).max() < 1e-12              # level: R = I exactly (no rotation freedom)
    got = sorted((p for _, p in poses), key=lambda p: -p[2])
    want = sphere_intersection(np.array(th), *GEOMETRY)
    for g, w in zip(got, want):
        assert np.abs(g - w).max() < 1e-10
    assert got[0][2] > got[1][2]                                 # platform above and below


def test_real_delta_solve_and_mobility():
    m = delta_robot(*GEOMETRY, parallelograms=True)
    r = lw.mobility(m)
    assert r.grubler == 3 and r.rank_mobility == 3
    th = np.array([0.3, 0.2, 0.4])
    sol = lw.solve(m, {f"theta{i + 1}": th[i] for i in range(3)})   # from home: the platform below
    R, p = sol.pose("platform")
    assert np.allclose(R, np.eye(3), atol=0) and np.abs(p - sphere_intersection(th, *GEOMETRY)[1]).max() < 1e-10
    # the rods' ends: each parallelogram's two rods have the same length and stay parallel
    for i in (1, 2, 3):
        rods = [np.asarray(sol.point(f"E{i}{t}")) - np.asarray(sol.point(f"Q{i}{t}")) for t in ("a", "b")]
        assert np.abs(rods[0] - rods[1]).max() < 1e-12               # parallel and equal: a parallelogram
        assert abs(np.linalg.norm(rods[0]) - GEOMETRY[3]) < 1e-10


def test_real_delta_in_millimetres_is_the_same_robot():
    th = {"theta1": 0.3, "theta2": 0.2, "theta3": 0.4}
    a = lw.assembly_modes(delta_robot(*GEOMETRY, parallelograms=True), th)
    b = lw.assembly_modes(delta_robot(*(1000 * np.array(GEOMETRY)), parallelograms=True), th)
    pa = sorted((s.pose("platform")[1] for s in a), key=lambda p: p[2])
    pb = sorted((s.pose("platform")[1] for s in b), key=lambda p: p[2])
    assert len(pa) == len(pb) == 2
    assert np.abs(np.array(pb) / 1000 - np.array(pa)).max() < 1e-10


def test_six_rod_model_has_the_level_assemblies_and_tilted_ones():
    th = np.array([0.3, 0.2, 0.4])
    modes = lw.assembly_modes(delta_robot(*GEOMETRY, parallelograms=False), {f"theta{i + 1}": th[i] for i in range(3)},
                              n_starts=200)                 # multistart: a lower bound, enough to see tilted ones
    level = [s.pose("platform")[1] for s in modes if np.abs(s.pose("platform")[0] - np.eye(3)).max() < 1e-8]
    tilted = [s for s in modes if np.abs(s.pose("platform")[0] - np.eye(3)).max() > 1e-3]
    want = sphere_intersection(th, *GEOMETRY)
    assert len(level) == 2 and tilted                      # the extra assemblies tilt the platform
    for w in want:
        assert min(np.abs(p - w).max() for p in level) < 1e-9
