"""The joint room (linkwork.joints), the one body step, and the one frame-motion result."""

import numpy as np
import pytest
import sympy as sp

import linkwork as lw
from linkwork.errors import ModelError
from linkwork.joints import (COMPOSITE, CUT_ROW_GROUPS, JOINTS, PRIMITIVE, URDF_JOINT_TYPES, joint_rates, joint_transform,
                             joint_type, rodrigues_constants)
from linkwork.kinematics import BodyState, body_constants, body_step
from linkwork.so3 import rot_axis, rpy_to_R, vee

from helpers import central


def _random_placement(rng):
    R_PJ = rpy_to_R(rng.uniform(-3, 3, 3))
    z = rng.normal(size=3)
    return R_PJ, rng.normal(size=3), z / np.linalg.norm(z)


# ----------------------------------------------------------------------------------- the table
def test_every_spelling_resolves_to_its_row_and_rows_are_consistent():
    for name, j in JOINTS.items():
        for spelling in (name, name.upper(), *j.aliases):
            assert joint_type(spelling).name == name
        assert j.cut_rows == (0 if name == "H" else 6 - j.dof)     # a helical joint is never cut (loops refuse it)
        assert len(j.kinds) == j.dof
        if j.is_composite:
            assert len(j.parts) == j.dof and all(p.type in PRIMITIVE for p in j.parts)
            assert len(j.coordinate_names("s")) == j.dof and j.coordinate_names("s")[0] == "s_1"
        else:
            assert j.code >= 0 and len(j.parts) == j.dof
    assert set(PRIMITIVE) | set(COMPOSITE) == set(JOINTS)
    assert {g for j in JOINTS.values() for g in j.cut} == set(CUT_ROW_GROUPS)     # every row group is used
    assert URDF_JOINT_TYPES == {"revolute": "R", "continuous": "R", "prismatic": "P", "fixed": "fixed"}


def test_cut_rows_follow_the_table_for_every_joint_type():
    from linkwork.loops.closure import cut_rows

    with pytest.raises(ModelError, match="helical joint cannot be part of a closed-loop mechanism"):
        lw.Mechanism().add_joint("j", "helical", "ground", "b")
    for name, j in JOINTS.items():
        if name == "H":
            continue
        m = lw.Mechanism().add_joint("j", name, "ground", "b")
        rows = cut_rows(m.joint("j"), 0, 1)
        assert len(rows) == j.cut_rows == 6 - j.dof


def test_unknown_or_disallowed_joint_types_are_named():
    with pytest.raises(ModelError, match=r"body 'x': unknown joint type 'helix'"):
        joint_type("helix", "body 'x'")
    with pytest.raises(ModelError, match="unknown joint type 'spherical'"):
        joint_type("spherical", allowed=PRIMITIVE)
    with pytest.raises(ModelError, match="unknown joint type 3"):
        joint_type(3)
    with pytest.raises(ModelError, match="unknown joint type 'ball'"):
        lw.ModelBuilder().add_body("b", joint="ball")


def test_builder_expands_composites_from_the_table():
    b = lw.ModelBuilder()
    b.add_body("s", joint="spherical")
    b.add_body("c", parent="s", joint="Cylindrical")
    m = b.build()
    want = [p.type for n in ("spherical", "cylindrical") for p in JOINTS[n].parts]
    assert list(m.joint_type[1:]) == want
    assert m.nq == JOINTS["spherical"].dof + JOINTS["cylindrical"].dof


# ----------------------------------------------------------------------------- joint functions
def test_distributed_rodrigues_equals_placement_times_rotation():
    rng = np.random.default_rng(3)
    for _ in range(20):
        R_PJ, p_PJ, z = _random_placement(rng)
        q = rng.uniform(-7, 7)
        u, A, B, K = rodrigues_constants(R_PJ, z)
        R, p = joint_transform("R", R_PJ, p_PJ, u, A, B, K, c=np.cos(q), s=np.sin(q))
        np.testing.assert_allclose(R, R_PJ @ rot_axis(z, q), atol=1e-14)
        np.testing.assert_array_equal(p, p_PJ)
        R, p = joint_transform("P", R_PJ, p_PJ, u, A, B, K, d=q)
        np.testing.assert_allclose(p, p_PJ + R_PJ @ z * q, atol=1e-14)
        np.testing.assert_array_equal(R, R_PJ)


def test_model_carries_the_rodrigues_constants():
    m = lw.mechanisms.puma560()
    u, A, B, K = rodrigues_constants(m.R_PJ, m.axis)
    for got, want in zip((m.axis_P, m.rod_A, m.rod_B, m.rod_K), (u, A, B, K)):
        np.testing.assert_array_equal(got, want)
        assert not got.flags.writeable


def test_joint_rates_are_the_derivatives_of_the_transformed_frame():
    """Δw, Δv from finite differences of (R_PM, p_PM) along q(t); the bias terms from the formulas' own
    derivative of the transported velocity (ω_M fixed: a parent at rest in rotation gives Δalpha = q̈ z)."""
    rng = np.random.default_rng(5)
    R_PJ, p_PJ, z = _random_placement(rng)
    u, A, B, K = rodrigues_constants(R_PJ, z)
    q, qd = 0.7, 1.3
    for jt in ("R", "P"):
        def pose(t):
            x = q + qd * t
            return joint_transform(jt, R_PJ, p_PJ, u, A, B, K, c=np.cos(x), s=np.sin(x), d=x)

        h = 1e-6
        (Rp, pp), (Rm, pm), (R0, _) = pose(h), pose(-h), pose(0)
        w_M = vee(R0.T @ (Rp - Rm) / (2 * h))               # ω of M relative to P, in M
        v_M = R0.T @ (pp - pm) / (2 * h)
        dw, dv, dal, da = joint_rates(jt, z, np.zeros(3), qd, 0.0)
        np.testing.assert_allclose(np.zeros(3) if dw is None else dw, w_M, atol=1e-8)
        np.testing.assert_allclose(np.zeros(3) if dv is None else dv, v_M, atol=1e-8)
    assert joint_rates("fixed", z, np.ones(3), qd, 0.0) == (None, None, None, None)


def test_body_step_on_symbols_is_polynomial_in_c_s_d():
    m = lw.mechanisms.puma560()
    k = body_constants(m, symbolic=True)
    c, s, d = sp.symbols("c s d")
    parent = BodyState(*(sp.Matrix(3, 3, sp.symbols("r:9")), sp.Matrix(sp.symbols("p:3"))))
    parent = BodyState(np.array(parent.R_WB, dtype=object), np.array(parent.p_WB, dtype=object).ravel())
    for i in range(1, m.n_bodies):
        out = body_step(parent, m.joint_type[i], k[i], m.has_post[i], c=c, s=s, d=d)
        for e in (*out.R_WB.flat, *out.p_WB.flat):
            assert sp.sympify(e).is_polynomial(c, s, d)


# ------------------------------------------------------------------------------ frame motion
def test_kin_lookup_by_name_equals_frame_and_point_kinematics():
    m = lw.mechanisms.ur5()
    q, qd, qdd = lw.testing.random_state(m, (4,), seed=2)
    kin = lw.kinematics(m, q, qd, qdd)
    name = m.names[-1]
    fm = kin[name]
    assert isinstance(fm, lw.FrameMotion) and fm.name == name
    i = m.body_index(name)
    np.testing.assert_array_equal(fm.R_WF, kin.R_WB[:, i])
    np.testing.assert_allclose(fm.w_WF_F, kin.w_WB_B[:, i], atol=1e-14)
    np.testing.assert_allclose(fm.a_WF_F, kin.a_WB_B[:, i], atol=1e-14)
    np.testing.assert_allclose(fm.v_WF_W, kin.v_WB_W[:, i], atol=1e-14)
    pk = lw.point_kinematics(kin, name, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(pk.a, fm.a_WF_W, atol=1e-14)
    assert kin.body(i).name == name and kin[i].name == name


def test_frame_motion_is_the_derivative_of_its_pose():
    b = lw.ModelBuilder()
    b.add_body("l1", joint="R", axis=(0, 1, 1))
    b.add_body("l2", parent="l1", joint="P", xyz=(0.3, 0.1, 0), axis=(1, 0, 0))
    b.add_body("l3", parent="l2", joint="R", xyz=(0, 0.4, 0), rpy=(0.2, 0.1, 0.3))
    b.add_frame("tcp", "l3", xyz=(0.1, 0.2, 0.3), rpy=(0.3, -0.2, 0.5))
    m = b.build()
    q, qd, qdd = lw.testing.random_state(m, (), seed=9)

    def frame(q_, qd_, qdd_):
        return lw.kinematics(m, q_, qd_, qdd_)["tcp"]

    fm = frame(q, qd, qdd)
    np.testing.assert_allclose(central(lambda *x: frame(*x).p_WF, q, qd, qdd), fm.v_WF_W, atol=1e-7)
    np.testing.assert_allclose(central(lambda *x: frame(*x).v_WF_W, q, qd, qdd), fm.a_WF_W, atol=1e-7)
    np.testing.assert_allclose(central(lambda *x: frame(*x).w_WF_W, q, qd, qdd), fm.alpha_WF_W, atol=1e-7)
    Rd = central(lambda *x: frame(*x).R_WF, q, qd, qdd)
    np.testing.assert_allclose(vee(Rd @ fm.R_WF.T), fm.w_WF_W, atol=1e-7)
    np.testing.assert_allclose(fm.R_WF @ fm.v_WF_F, fm.v_WF_W, atol=1e-14)
    ff = lw.frame_kinematics(lw.kinematics(m, q, qd, qdd), "tcp")
    np.testing.assert_array_equal(ff.a_WF_F, fm.a_WF_F)


def test_point_expressed_in_a_body_frame():
    m = lw.mechanisms.puma560()
    q, qd, qdd = lw.testing.random_state(m, (3,), seed=4)
    kin = lw.kinematics(m, q, qd, qdd)
    world = lw.point_kinematics(kin, -1, [0.1, 0.0, 0.2])
    local = lw.point_kinematics(kin, -1, [0.1, 0.0, 0.2], expressed_in=m.names[2])
    R = kin.R_WB[:, 2]
    np.testing.assert_allclose(np.einsum("...ji,...j->...i", R, world.v), local.v, atol=1e-13)
    assert local.expressed_in == m.names[2] and world.expressed_in == "world"
    np.testing.assert_array_equal(local.v_WF_W, world.v_WF_W)


def test_unknown_frame_is_named():
    kin = lw.kinematics(lw.mechanisms.puma560(), np.zeros(6))
    with pytest.raises(ModelError, match="no body named 'nope'"):
        kin["nope"]
