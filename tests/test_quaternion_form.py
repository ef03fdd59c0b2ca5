"""Spherical tree joints as unit quaternions in the polynomial closure (linkwork.loops.quaternion_form).

Independent references: Φ itself (the numeric recursion of LoopModel.phi at the tree's x-y-z angles),
the elementary rotations of linkwork.so3, the poses the leg lengths were made from, the known generic
counts (6-6 Stewart–Gough 40, 3-RPS 16), and Smale's α-test evaluated here on the normalised system.
"""

import numpy as np
import pytest
import sympy

import linkwork as lw
from linkwork.homotopy import PolySystem
from linkwork.homotopy.certify import ALPHA_0, alpha_test
from linkwork.loops.polynomial import (cached_polynomial_system, homotopy_modes, homotopy_solve_batch,
                                       polynomial_system, start_set, start_set_key)
from linkwork.loops.quaternion_form import quaternion_of_xyz, reduce_unit, rotation, xyz_angles
from linkwork.mechanisms.parallel import four_bar, stewart_geometry, stewart_gough, stewart_gough_ss, three_rps
from linkwork.so3 import rot_x, rot_y, rot_z


def _geometry(seed=3):
    return stewart_geometry(seed)


def _legs(lm, q):
    """The driven lengths (k,) of a tree configuration q (nq,): |p_a − p_b| of each driven distance."""
    kin = lm.tree_kinematics(q[None])
    return np.array([np.linalg.norm(kin.frame(a).p_WF[0] - kin.frame(b).p_WF[0])
                     for a, b in (lm.mechanism.driven_distances[n] for n in lm.actuated_names)])


@pytest.mark.slow
def test_the_quaternion_form_has_four_variables_and_the_unit_equation_per_spherical_joint():
    lm = stewart_gough_ss(*_geometry()).compile()
    ang, qf = polynomial_system(lm), polynomial_system(lm, spherical="quaternion")
    assert [str(v) for v in qf.variables] == ["d_px", "d_py", "d_pz", "qw_rot", "qx_rot", "qy_rot", "qz_rot"]
    w, x, y, z = qf.variables[3:]
    assert sympy.expand(qf.equations[-1] - (w ** 2 + x ** 2 + y ** 2 + z ** 2 - 1)) == 0
    assert qf.quaternions == (((3, 4, 5), 3),) and [s[1] for s in qf.slots] == ["P"] * 3
    assert ang.degrees.tolist() == [6] * 6 + [2] * 3                    # x-y-z angles: R cubic, |R a|² sextic
    assert qf.degrees.tolist() == [3] * 6 + [2]                         # R(q) quadratic, |R a|² = |a|² reduced
    assert int(np.prod(qf.degrees)) == 1458 < int(np.prod(ang.degrees)) == 373248
    assert start_set_key(ang) != start_set_key(qf)                      # another start set on disk
    f = four_bar(4.0, 1.0, 3.0, 3.5).compile()                          # no spherical joint: the same system
    assert start_set_key(polynomial_system(f)) == start_set_key(cached_polynomial_system(f))
    with pytest.raises(lw.InputError, match="spherical must be one of"):
        polynomial_system(lm, spherical="euler")


def test_reduce_unit_is_the_normal_form_modulo_the_unit_sphere():
    w, x, y, z = sympy.symbols("w x y z")
    n = w ** 2 + x ** 2 + y ** 2 + z ** 2
    assert reduce_unit(sympy.expand(3 * n ** 2 - 1), [(w, x, y, z)]) == 2
    assert sympy.expand(reduce_unit(w ** 3 + w * x, [(w, x, y, z)]) - w * (1 - x ** 2 - y ** 2 - z ** 2 + x)) == 0


@pytest.mark.parametrize("b", [0.4, np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9, 2.8])
def test_angles_and_quaternions_are_the_same_rotation_also_at_gimbal_lock(b):
    rng = np.random.default_rng(1)
    for a, c in rng.uniform(-np.pi, np.pi, (20, 2)):
        R = rot_x(a) @ rot_y(b) @ rot_z(c)
        Q = quaternion_of_xyz(np.array([a, b, c]))
        assert np.abs(rotation(Q) - R).max() < 1e-15 and abs(np.sum(Q * Q) - 1) < 1e-15
        a2, b2, c2 = xyz_angles(Q)
        assert abs(b2) <= np.pi / 2 and np.abs(rot_x(a2) @ rot_y(b2) @ rot_z(c2) - R).max() < 1e-15
        assert np.abs(xyz_angles(-Q) - [a2, b2, c2]).max() < 1e-15     # q and −q: one rotation


def _shipped_with_spherical():
    return [lw.io.load_mechanism(n) for n in ("three_rps", "stewart_gough_ss", "stewart_gough")]


@pytest.mark.parametrize("k", [0, pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow), 3,
                               pytest.param(4, marks=pytest.mark.slow),
                               pytest.param(5, marks=pytest.mark.slow)])     # 2, 5: the 6-UPS, 30 coordinates; 1, 4: 1–2 s
def test_quaternion_rows_are_phi_at_the_tree_angles(k):
    base, plat = _geometry()
    m = ([three_rps(0.7, 1.0), stewart_gough_ss(base, plat), stewart_gough(base, plat)] + _shipped_with_spherical())[k]
    lm = m.compile()
    ps = polynomial_system(lm, spherical="quaternion")
    assert len(ps.quaternions) == 1 and len(ps.equations) == len(ps.variables)
    rng = np.random.default_rng(k)
    q = rng.uniform(-np.pi, np.pi, (6, lm.tree.nq))
    kinds = np.array(lm.coordinate_kinds())
    q[:, kinds == "P"] = rng.uniform(0.5, 2.0, (6, int((kinds == "P").sum()))) * lm.scale
    cols = list(ps.quaternions[0][0])
    q[0, cols[1]], q[1, cols[1]] = np.pi / 2, -np.pi / 2              # gimbal lock of the x-y-z angles
    x = ps.from_q(q)
    qa = q[:, list(lm.actuated)]
    phi = lm.phi(q)
    nr = len(ps.rows)
    for n in range(len(q)):
        F, _ = ps.evaluate(x[n:n + 1], qa[n])
        assert np.allclose(F[0, :nr], phi[n, list(ps.rows)], atol=1e-12 * lm.scale ** 2)
        assert np.allclose(F[0, nr:], 0, atol=1e-14)                  # circles and the unit sphere
        back = ps.to_q(x[n:n + 1], qa[n])[0]                          # the same body poses from to_q
        k1, k2 = lm.tree_kinematics(q[n][None]), lm.tree_kinematics(back[None])
        named = [lm.tree.names.index(b) for b in lm.mechanism.bodies if b in lm.tree.names]
        assert np.abs(k1.R_WB[0, named] - k2.R_WB[0, named]).max() < 1e-12
        assert np.abs(k1.p_WB[0, named] - k2.p_WB[0, named]).max() < 1e-12 * lm.scale


@pytest.mark.slow
def test_stewart_pose_at_gimbal_lock_is_found_and_certified():
    base, plat = _geometry()
    m = stewart_gough_ss(base, plat)
    lm = m.compile()
    q = np.zeros(lm.tree.nq)
    for name, v in (("px", 0.03), ("py", -0.02), ("pz", 0.9), ("rot_1", 0.3), ("rot_2", np.pi / 2), ("rot_3", -0.2)):
        q[lm.q_names.index(name)] = v
    legs = _legs(lm, q)
    q[list(lm.actuated)] = legs
    target = lm.frame_motion(lm.tree_kinematics(q[None]), "platform")
    modes = homotopy_modes(m, dict(zip(lm.actuated_names, legs)))
    assert modes.report["complete"] and modes.report["finite"] == 40 and modes.report["paths"] == 40
    d = [max(np.abs(s.frame("platform").p_WF - target.p_WF[0]).max(), np.abs(s.frame("platform").R_WF
                                                                             - target.R_WF[0]).max()) for s in modes]
    i = int(np.argmin(d))
    assert d[i] < 1e-10 and modes.report["mode_certified"][i]          # isolated and certified in q
    assert np.abs(lm.phi(modes[i].q_tree)).max() < 1e-12


def _normalised(ps, v):
    F = ps.system_at(v)
    C = F.coefficients
    return PolySystem(F.exponents, C / np.abs(C).max(-1, keepdims=True))


@pytest.mark.slow
def test_stewart_ss_in_quaternions_has_40_certified_solutions_on_random_instances():
    base, plat = _geometry()
    ps = cached_polynomial_system(stewart_gough_ss(base, plat).compile())
    assert ps.quaternions and start_set(ps).solutions.shape == (40, 7)    # total degree 1458, one per pose
    rng = np.random.default_rng(23)
    p = np.array([0.0, 0.0, 1.0]) + 0.1 * rng.standard_normal((8, 3))
    R = lw.so3.rpy_to_R(0.2 * rng.standard_normal((8, 3)))
    V = np.linalg.norm(p[:, None] + np.einsum("kij,lj->kli", R, plat) - base[None], axis=-1)
    results, qs = homotopy_solve_batch(ps, V)
    for r, q, v, pk in zip(results, qs, V, p):
        assert r.complete and r.counts["finite"] == 40 and r.counts["failed"] == 0
        a = alpha_test(_normalised(ps, v), r.solutions)                 # Smale's α-test on all 40
        assert (a["alpha"] < ALPHA_0).all()
        assert r.certified.all() and r.counts["certified_all"] == 40 and r.counts["separated"]
        f = ps.loop_model.frame_motion(ps.loop_model.tree_kinematics(q), "platform")
        assert np.abs(f.p_WF - pk).max(-1).min() < 1e-10                # the pose the legs came from
