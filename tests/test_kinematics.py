"""The outward recursion proven against derivatives of the level below.

Every velocity equals the time derivative of poses, every classical acceleration
the time derivative of velocities (complex step, to rounding; and central
differences), on random trees with R, P and fixed joints, branching, random
axes, placements and post placements.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import linkwork as lw
from helpers import TOL_CS, TOL_FD, central, complex_step
from linkwork.so3 import skew, transpose
from linkwork.testing import random_state, random_tree

TREES = [random_tree(n, seed=s, branching=br, prismatic_fraction=pf)
         for n, s, br, pf in [(1, 0, 0, 0), (1, 1, 0, 1), (4, 2, 0, 0.3), (8, 3, 0.5, 0.3), (12, 4, 0.3, 0.5),
                              (6, 5, 0.0, 0.0), (10, 6, 0.7, 0.2)]]


def pos(m):
    return lambda q, qd, qdd: lw.kinematics(m, q).p_WB


def rot(m):
    return lambda q, qd, qdd: lw.kinematics(m, q).R_WB


def vel_W(m):
    return lambda q, qd, qdd: lw.kinematics(m, q, qd).v_WB_W


def omega_W(m):
    return lambda q, qd, qdd: lw.kinematics(m, q, qd).w_WB_W


@pytest.mark.parametrize("m", TREES, ids=repr)
@pytest.mark.parametrize("deriv,tol", [(complex_step, TOL_CS), (central, TOL_FD)], ids=["cs", "fd"])
def test_velocities_are_derivatives_of_poses(m, deriv, tol):
    q, qd, qdd = random_state(m, (3,), seed=11)
    kin = lw.kinematics(m, q, qd)
    np.testing.assert_allclose(kin.v_WB_W, deriv(pos(m), q, qd, qdd), atol=tol, rtol=0)
    # ω from Ṙ Rᵀ = [ω]×
    Rdot = deriv(rot(m), q, qd, qdd)
    np.testing.assert_allclose(Rdot @ transpose(kin.R_WB), skew(kin.w_WB_W), atol=tol, rtol=0)


@pytest.mark.parametrize("m", TREES, ids=repr)
@pytest.mark.parametrize("deriv,tol", [(complex_step, TOL_CS), (central, TOL_FD)], ids=["cs", "fd"])
def test_accelerations_are_derivatives_of_velocities(m, deriv, tol):
    q, qd, qdd = random_state(m, (3,), seed=12)
    kin = lw.kinematics(m, q, qd, qdd)
    np.testing.assert_allclose(kin.a_WB_W, deriv(vel_W(m), q, qd, qdd), atol=tol, rtol=0)
    np.testing.assert_allclose(kin.alpha_WB_W, deriv(omega_W(m), q, qd, qdd), atol=tol, rtol=0)
    # body-frame angular acceleration is also the plain derivative of w_WB_B (since ω × ω = 0)
    wB = lambda q, qd, qdd: lw.kinematics(m, q, qd).w_WB_B  # noqa: E731
    np.testing.assert_allclose(kin.alpha_WB_B, deriv(wB, q, qd, qdd), atol=tol, rtol=0)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 9), seed=st.integers(0, 10**6), br=st.floats(0, 1), pf=st.floats(0, 1))
def test_property_random_trees_complex_step(n, seed, br, pf):
    m = random_tree(n, seed=seed, branching=br, prismatic_fraction=pf * 0.9)
    q, qd, qdd = random_state(m, (2,), seed=seed)
    kin = lw.kinematics(m, q, qd, qdd)
    np.testing.assert_allclose(kin.v_WB_W, complex_step(pos(m), q, qd, qdd), atol=TOL_CS, rtol=0)
    np.testing.assert_allclose(kin.a_WB_W, complex_step(vel_W(m), q, qd, qdd), atol=TOL_CS, rtol=0)


def test_batched_call_equals_loop_of_single_calls():
    m = TREES[3]
    q, qd, qdd = random_state(m, (2, 5), seed=3)
    kin = lw.kinematics(m, q, qd, qdd)
    assert kin.R_WB.shape == (2, 5, m.n_bodies, 3, 3)
    for i in range(2):
        for j in range(5):
            one = lw.kinematics(m, q[i, j], qd[i, j], qdd[i, j])
            for f in ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"):
                np.testing.assert_allclose(getattr(kin, f)[i, j], getattr(one, f), atol=1e-14, rtol=0)


def test_broadcasting_of_rates_against_configurations():
    m = TREES[2]
    q, qd, qdd = random_state(m, (4,), seed=5)
    kin = lw.kinematics(m, q, qd[0], qdd[0])
    for i in range(4):
        np.testing.assert_allclose(kin.a_WB_B[i], lw.kinematics(m, q[i], qd[0], qdd[0]).a_WB_B, atol=1e-14)


def test_position_only_and_velocity_only_calls_skip_the_higher_levels():
    m = TREES[2]
    q, qd, _ = random_state(m, seed=1)
    k0 = lw.kinematics(m, q)
    assert k0.w_WB_B is None and k0.a_WB_B is None
    k1 = lw.kinematics(m, q, qd)
    assert k1.v_WB_B is not None and k1.alpha_WB_B is None and k1.a_WB_B is None


def test_ground_is_at_rest_and_identity():
    m = TREES[4]
    kin = lw.kinematics(m, *random_state(m, seed=2))
    np.testing.assert_array_equal(kin.R_WB[0], np.eye(3))
    for f in ("p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"):
        np.testing.assert_array_equal(getattr(kin, f)[0], 0)


def test_prismatic_coriolis_term_is_needed():
    """A slider on a turntable: a = −ω² (r) + 2 ω × ḋ + d̈ — the closed form in polar coordinates."""
    b = lw.ModelBuilder()
    b.add_body("table", "ground", "R", q_name="phi")                       # about z
    b.add_body("slider", "table", "P", q_name="r", axis=(1, 0, 0))         # radial
    m = b.build()
    phi, r, phid, rd, phidd, rdd = 0.3, 0.7, 1.3, -0.4, 0.2, 0.5
    kin = lw.kinematics(m, [phi, r], [phid, rd], [phidd, rdd])
    er = np.array([np.cos(phi), np.sin(phi), 0])
    et = np.array([-np.sin(phi), np.cos(phi), 0])
    a_polar = (rdd - r * phid**2) * er + (r * phidd + 2 * rd * phid) * et
    np.testing.assert_allclose(kin.a_WB_W[2], a_polar, atol=1e-14)
    np.testing.assert_allclose(kin.v_WB_W[2], rd * er + r * phid * et, atol=1e-14)


def test_mapping_input_by_coordinate_name():
    m = lw.mechanisms.planar_3r(1.0, 2.0, 0.5)
    a = lw.kinematics(m, {"theta1": 0.1, "theta2": 0.2, "theta3": 0.3})
    b = lw.kinematics(m, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(a.p_WB, b.p_WB)


def test_planar_3r_tool_closed_form():
    l1, l2, l3 = 1.0, 0.8, 0.5
    m = lw.mechanisms.planar_3r(l1, l2, l3)
    th = np.array([0.5, -0.7, 1.1])
    thd = np.array([0.3, 0.9, -0.4])
    kin = lw.kinematics(m, th, thd)
    c = np.cumsum(th)
    x = l1 * np.cos(c[0]) + l2 * np.cos(c[1]) + l3 * np.cos(c[2])
    y = l1 * np.sin(c[0]) + l2 * np.sin(c[1]) + l3 * np.sin(c[2])
    np.testing.assert_allclose(kin.p_WB[-1], [x, y, 0], atol=1e-15)
    w = np.cumsum(thd)
    vx = -l1 * np.sin(c[0]) * w[0] - l2 * np.sin(c[1]) * w[1] - l3 * np.sin(c[2]) * w[2]
    vy = l1 * np.cos(c[0]) * w[0] + l2 * np.cos(c[1]) * w[1] + l3 * np.cos(c[2]) * w[2]
    np.testing.assert_allclose(kin.v_WB_W[-1], [vx, vy, 0], atol=1e-15)


# --------------------------------------------------------------------------- bad input
def test_wrong_q_length_names_the_expected_shape():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    with pytest.raises(lw.InputError, match=r"q must have shape \(\.\.\., 3\)"):
        lw.kinematics(m, [0.0, 0.0])
    with pytest.raises(lw.InputError, match="qd must have shape"):
        lw.kinematics(m, [0.0] * 3, [0.0] * 4)
    with pytest.raises(lw.InputError, match="qdd must have shape"):
        lw.kinematics(m, [0.0] * 3, [0.0] * 3, np.zeros((2, 2)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_is_rejected(bad):
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    with pytest.raises(lw.InputError, match="NaN or infinite"):
        lw.kinematics(m, [0.0, bad, 0.0])
    with pytest.raises(lw.InputError, match="qd contains NaN"):
        lw.kinematics(m, [0.0] * 3, [0.0, 0.0, bad])


def test_unbroadcastable_batches_and_missing_rates():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    with pytest.raises(lw.InputError, match="do not broadcast"):
        lw.kinematics(m, np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(lw.InputError, match="without qd"):
        lw.kinematics(m, np.zeros(3), None, np.zeros(3))
    with pytest.raises(lw.InputError, match="must hold numbers|must be numbers"):
        lw.kinematics(m, ["a", "b", "c"])


def test_mapping_with_unknown_or_missing_names():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    with pytest.raises(lw.InputError, match="unknown joint coordinate.*theta9"):
        lw.kinematics(m, {"theta1": 0, "theta2": 0, "theta3": 0, "theta9": 1})
    # names left out are 0 (the home pose; at rest for rates), as the CLI's name=value pairs
    part = lw.kinematics(m, {"theta2": 0.7}, {"theta1": 1.5}, {"theta3": -2.0})
    full = lw.kinematics(m, [0.0, 0.7, 0.0], [1.5, 0.0, 0.0], [0.0, 0.0, -2.0])
    for f in ("p_WB", "R_WB", "w_WB_W", "v_WB_W", "alpha_WB_W", "a_WB_W"):
        np.testing.assert_array_equal(getattr(part, f), getattr(full, f))


def test_model_errors_name_the_problem():
    b = lw.ModelBuilder()
    with pytest.raises(lw.ModelError, match="axis .* is zero"):
        b.add_body("a", "ground", "R", axis=(0, 0, 0))
    with pytest.raises(lw.ModelError, match="parent 'nope' does not exist"):
        b.add_body("a", "nope", "R")
    with pytest.raises(lw.ModelError, match="parent index 7 does not exist"):
        b.add_body("a", 7, "R")
    with pytest.raises(lw.ModelError, match="unknown joint type 'helix'"):
        b.add_body("a", "ground", "helix")
    with pytest.raises(lw.ModelError, match="not orthonormal"):
        b.add_body("a", "ground", "R", R=np.diag([1.0, 2.0, 1.0]))
    with pytest.raises(lw.ModelError, match="closed-loop API"):
        b.add_loop_joint("a", "b")
    b.add_body("a", "ground", "R")
    with pytest.raises(lw.ModelError, match="already exists"):
        b.add_body("a", "ground", "R")
    with pytest.raises(lw.ModelError, match="non-finite"):
        b.add_body("c", "a", "R", xyz=(0, np.nan, 0))


def test_model_constructor_validates_parent_order():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    import dataclasses

    with pytest.raises(lw.ModelError, match="parent"):
        dataclasses.replace(m, parent=(-1, 0, 3, 2, 3))
    with pytest.raises(lw.ModelError, match="unknown joint type"):
        dataclasses.replace(m, joint_type=("fixed", "R", "X", "R", "fixed"))


def test_model_is_immutable():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        m.p_PJ[1, 0] = 5.0
    with pytest.raises(dataclasses_error()):
        m.parent = (1,)


def dataclasses_error():
    import dataclasses

    return dataclasses.FrozenInstanceError


def test_composite_joints_expand_into_single_dof_joints():
    b = lw.ModelBuilder()
    b.add_body("ball", "ground", "spherical", xyz=(0, 0, 1), q_name=("a", "b", "c"))
    b.add_body("cyl", "ball", "cylindrical", axis=(1, 0, 0))
    b.add_body("uj", "cyl", "universal")
    m = b.build()
    assert m.q_names == ("a", "b", "c", "cyl_1", "cyl_2", "uj_1", "uj_2")
    assert m.joint_type[1:] == ("R", "R", "R", "R", "P", "R", "R")
    # the spherical joint's three axes meet at its centre: the ball's origin never moves
    q, qd, qdd = random_state(m, (5,), seed=4)
    kin = lw.kinematics(m, q, qd, qdd)
    ball = m.body_index("ball")
    np.testing.assert_allclose(kin.p_WB[:, ball], np.broadcast_to([0, 0, 1.0], (5, 3)), atol=1e-15)
    np.testing.assert_allclose(kin.v_WB_B[:, ball], 0, atol=1e-15)
    np.testing.assert_allclose(kin.a_WB_B[:, ball], 0, atol=1e-14)
    # and the three rotations compose to Rx(a) Ry(b) Rz(c)
    from linkwork.so3 import rot_x, rot_y, rot_z

    np.testing.assert_allclose(kin.R_WB[:, ball], rot_x(q[:, 0]) @ rot_y(q[:, 1]) @ rot_z(q[:, 2]), atol=1e-15)
    with pytest.raises(lw.ModelError, match="needs 3 coordinate names"):
        lw.ModelBuilder().add_body("s", "ground", "spherical", q_name="x")


def test_single_precision_input_is_computed_in_double():
    m = TREES[3]
    q, qd, qdd = (x.astype(np.float32) for x in random_state(m, (2,), seed=7))
    a = lw.kinematics(m, q, qd, qdd)
    b = lw.kinematics(m, q.astype(float), qd.astype(float), qdd.astype(float))
    assert a.a_WB_B.dtype == np.float64
    np.testing.assert_allclose(a.a_WB_B, b.a_WB_B, atol=1e-14, rtol=0)
    np.testing.assert_allclose(a.R_WB, b.R_WB, atol=1e-15, rtol=0)
