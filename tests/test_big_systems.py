"""Every assembly mode of the large mechanisms: monodromy start sets, then the parameter homotopy.

Independent references: the known generic counts (6-6 Stewart–Gough 40: Raghavan 1993, Ronga & Vust
1995, Lazard 1993; the lecture's 3-RPS 16), the SS form of the 3-RPS solved by the total-degree homotopy
(which needs no start set), the delta's three-sphere intersection in closed form, and Levenberg–Marquardt
from each mode's own coordinates.
"""

import numpy as np
import pytest

import linkwork as lw
from linkwork.loops.polynomial import (cached_polynomial_system, class_keys, homotopy_modes, homotopy_solve_batch,
                                       start_set)
from linkwork.mechanisms import parallel
from linkwork.mechanisms.parallel import delta_robot, stewart_gough, stewart_gough_ss, three_rps, three_rps_ss

LECTURE = {"l1": 1.2, "l2": 1.0, "l3": 0.8}


def _pose(sol, frame="platform"):
    f = sol.frame(frame)
    return np.concatenate([np.ravel(f.p_WF), np.ravel(f.R_WF)])


def _pairwise_distinct(keys, tol=1e-6):
    d = np.abs(keys[:, None] - keys[None]).max(-1) + np.eye(len(keys))
    return bool((d > tol).all())


def _closes_by_itself(sol, tol=1e-12):
    """LM started at the mode's own coordinates stays there (it is a solution, to rounding)."""
    lm = sol.model
    again = lw.solve(lm.mechanism, {n: float(sol.q[n]) for n in lm.actuated_names},
                     guess={n: float(sol.q_tree[i]) for i, n in enumerate(lm.q_names)})
    return np.abs(again.q_tree - sol.q_tree).max() < 1e-10 and float(np.max(np.abs(lm.phi(sol.q_tree)))) < tol


@pytest.mark.slow
def test_lecture_3rps_joint_graph_has_the_16_postures_of_its_ss_form():
    jg = homotopy_modes(three_rps(0.7, 1.0), LECTURE)                   # 12 unknowns: monodromy start set
    ss = homotopy_modes(three_rps_ss(0.7, 1.0), LECTURE, start="total_degree")
    assert jg.report["start"] == "parameter" and jg.report["complete"]
    assert jg.report["finite"] == 16 and jg.report["failed"] == 0 and jg.report["paths"] == 16
    assert len(jg) == len(ss) == 8 and all(jg.report["mode_certified"])
    a, b = np.stack([_pose(s) for s in jg]), np.stack([_pose(s) for s in ss])
    d = np.abs(a[:, None] - b[None]).max(-1)
    assert d.min(1).max() < 1e-10 and d.min(0).max() < 1e-10           # the same 8 platform poses
    assert all(_closes_by_itself(s) for s in jg)


@pytest.fixture(scope="module")
def stewart_geometry():
    return parallel.stewart_geometry(3)


def _legs(base, plat, R, p):
    return np.linalg.norm(p[:, None] + np.einsum("kij,lj->kli", R, plat) - base[None], axis=-1)


@pytest.mark.slow
def test_stewart_gough_ss_has_40_postures_on_20_random_instances(stewart_geometry):
    base, plat = stewart_geometry
    m = stewart_gough_ss(base, plat)
    ps = cached_polynomial_system(m.compile())
    st = start_set(ps)
    assert st.solutions.shape == (40, len(ps.variables))
    rng = np.random.default_rng(11)
    p = np.array([0.0, 0.0, 1.0]) + 0.1 * rng.standard_normal((20, 3))
    R = lw.so3.rpy_to_R(0.2 * rng.standard_normal((20, 3)))
    values = _legs(base, plat, R, p)
    results, qs = homotopy_solve_batch(ps, values)
    keys = class_keys(ps, "output")
    for r, q, v, Rk, pk in zip(results, qs, values, R, p):
        assert r.complete and r.counts["finite"] == 40 and r.counts["failed"] == 0 and r.counts["paths"] == 40
        assert _pairwise_distinct(keys(r.solutions, v))                   # 40 distinct platform poses
        kin = ps.loop_model.tree_kinematics(q)
        f = ps.loop_model.frame_motion(kin, "platform")
        assert np.abs(f.p_WF - pk).max(-1).min() < 1e-10                  # the pose the legs came from
        assert np.abs(_legs(base, plat, f.R_WF, f.p_WF) - v).max() < 1e-10
        assert r.certified[r.real].all()


@pytest.mark.slow
def test_stewart_gough_joint_graph_finds_the_ss_forms_postures(stewart_geometry):
    base, plat = stewart_geometry
    pose = np.array([0.02, -0.01, 1.05])
    legs = {f"l{i + 1}": float(np.linalg.norm(pose + plat[i] - base[i])) for i in range(6)}
    ss = homotopy_modes(stewart_gough_ss(base, plat), legs)
    ups = homotopy_modes(stewart_gough(base, plat), legs)              # 30 unknowns, U-joint flips as one
    assert ups.report["complete"] and ups.report["finite"] == ss.report["finite"] == 40
    a, b = np.stack([_pose(s) for s in ups]), np.stack([_pose(s) for s in ss])
    assert len(a) == len(b)
    d = np.abs(a[:, None] - b[None]).max(-1)
    assert d.min(1).max() < 1e-9 and d.min(0).max() < 1e-9


def _three_spheres(c, r):
    """Both intersections (2, 3) of three spheres of radius r about c (3, 3), in closed form (trilateration)."""
    ex = (c[1] - c[0]) / np.linalg.norm(c[1] - c[0])
    i = ex @ (c[2] - c[0])
    ey = c[2] - c[0] - i * ex
    ey /= np.linalg.norm(ey)
    ez = np.cross(ex, ey)
    d, j = np.linalg.norm(c[1] - c[0]), ey @ (c[2] - c[0])
    x = d / 2                                                           # equal radii
    y = (i * i + j * j) / (2 * j) - i * x / j
    z2 = r * r - x * x - y * y
    if z2 < 0:
        return np.zeros((0, 3))
    return np.stack([c[0] + x * ex + y * ey + s * np.sqrt(z2) * ez for s in (1, -1)])


def test_real_delta_has_the_two_sphere_intersections_on_20_random_inputs():
    m = delta_robot(0.2, 0.05, 0.3, 0.8, parallelograms=True)
    lm = m.compile()
    rng = np.random.default_rng(5)
    found = 0
    for th in rng.uniform(-0.6, 1.2, (20, 3)):
        act = {f"theta{k + 1}": float(th[k]) for k in range(3)}
        q = np.zeros(lm.tree.nq)
        q[list(lm.actuated)] = th
        kin = lm.tree_kinematics(q[None])                               # the platform at p = 0
        E = [(kin.frame(f"E{k}a").p_WF[0] + kin.frame(f"E{k}b").p_WF[0]) / 2 for k in (1, 2, 3)]
        Q = [(kin.frame(f"Q{k}a").p_WF[0] + kin.frame(f"Q{k}b").p_WF[0]) / 2 for k in (1, 2, 3)]
        ref = _three_spheres(np.array(E) - np.array(Q), 0.8)
        try:
            modes = homotopy_modes(m, act)
        except lw.loops.NoAssemblyError:
            assert len(ref) == 0
            continue
        assert modes.report["complete"] and modes.report["finite"] == 2
        got = np.stack([s.frame("platform").p_WF for s in modes])
        assert len(got) == len(ref) == 2
        assert np.abs(got[:, None] - ref[None]).max(-1).min(1).max() < 1e-10
        found += 1
    assert found >= 15


def _instances(name, rng):
    """(mechanism, values (20, k) in its actuated order, the generic complex count) for the acceptance table."""
    from linkwork.mechanisms.parallel import four_bar, slider_crank
    if name == "four_bar":
        return four_bar(4.0, 1.0, 3.0, 3.5), rng.uniform(-np.pi, np.pi, (20, 1)), 2
    if name == "slider_crank":
        return slider_crank(1.0, 3.0), rng.uniform(-np.pi, np.pi, (20, 1)), 2
    if name == "delta":
        return delta_robot(0.2, 0.05, 0.3, 0.8, parallelograms=True), rng.uniform(-0.6, 1.2, (20, 3)), 2
    if name == "three_rps_ss":
        return three_rps_ss(0.7, 1.0), rng.uniform(0.8, 1.3, (20, 3)), 16
    return three_rps(0.7, 1.0), rng.uniform(0.8, 1.3, (20, 3)), 16


@pytest.mark.parametrize("name", ["four_bar", "slider_crank", "delta",
                                  pytest.param("three_rps_ss", marks=pytest.mark.slow),
                                  pytest.param("three_rps", marks=pytest.mark.slow)])
def test_generic_counts_on_20_random_instances(name):
    m, values, count = _instances(name, np.random.default_rng(len(name)))
    ps = cached_polynomial_system(m.compile())
    results, qs = homotopy_solve_batch(ps, values)
    keys = class_keys(ps, "output")
    for r, q, v in zip(results, qs, values):
        assert r.complete and r.counts["finite"] == count and r.counts["failed"] == 0
        assert _pairwise_distinct(keys(r.solutions, v))
        assert r.counts["certified_all"] == count and r.counts["separated"]
        if len(q):
            assert np.abs(ps.loop_model.phi(q)).max() < 1e-10 * ps.loop_model.scale
