"""Export (linkwork.io.urdf_writer, linkwork.io.mjcf_writer), checked against independent readers.

URDF: our reader (load_urdf) must give a model that moves like the original — pose, angular and linear
velocity of every body and named frame at random states, to 1e-12 — and Pinocchio (its own URDF
parser, urdfdom) must place every link where lw.kinematics puts the body or frame of that name.
MJCF: our reader the same way, MuJoCo's xpos/xmat/site_xpos/site_xmat at random qpos against
lw.kinematics; for closed loops, MuJoCo's equality rows (efc_pos) vanish at configurations lw.solve
found — and do not at a perturbed one, so the check can fail.  Coordinates are always mapped by name.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import linkwork as lw
from linkwork.errors import ModelError
from linkwork.io.mjcf_writer import save_mjcf, to_mjcf
from linkwork.io.urdf_writer import UNBOUNDED, rpy_of, save_urdf, to_urdf
from linkwork.mechanisms.parallel import (delta_robot, four_bar, planar_3rpr, slider_crank, stewart_geometry,
                                         stewart_gough, stewart_gough_ss, three_rps)
from linkwork.so3 import rot_z, rpy_to_R
from linkwork.testing import random_rotation, random_tree

import mujoco  # noqa: E402 - the oracle (the test extra): never skipped

TOL = 1e-12
TREES = [dict(n=1, post_fraction=1.0, seed=1), dict(n=6, branching=0.5, post_fraction=0.5, seed=4),
         dict(n=10, branching=0.4, prismatic_fraction=0.5, post_fraction=0.8, seed=7),
         dict(n=12, branching=0.7, fixed_fraction=0.3, post_fraction=0.5, seed=9, n_frames=4)]
ARMS = {"ur5": lw.mechanisms.ur5, "puma560": lw.mechanisms.puma560, "panda": lw.mechanisms.panda}
MODELS = {**{f"tree{k}": (lambda kw=kw: random_tree(**kw)) for k, kw in enumerate(TREES)}, **ARMS}


def _same_motion(m, m2, seed=0, n=3) -> float:
    """Largest difference of pose and velocities of every body and frame of ``m`` between m and m2."""
    rng = np.random.default_rng(seed)
    cols = [m.q_position(name) for name in m2.q_names]
    assert sorted(cols) == list(range(m.nq))
    worst = 0.0
    for _ in range(n):
        q, qd = rng.uniform(-2, 2, (2, m.nq))
        k1, k2 = lw.kinematics(m, q, qd), lw.kinematics(m2, q[cols], qd[cols])
        for name in (*m.names[1:], *m.frames):
            a, b = k1[name], k2[name]
            for x, y in ((a.R_WF, b.R_WF), (a.p_WF, b.p_WF), (a.w_WF_W, b.w_WF_W), (a.v_WF_W, b.v_WF_W)):
                worst = max(worst, float(np.abs(x - y).max()))
    return worst


# ------------------------------------------------------------------------------------------- URDF
@pytest.mark.parametrize("name", sorted(MODELS))
def test_urdf_round_trip_moves_like_the_model(name):
    m = MODELS[name]()
    m2 = lw.load_urdf(to_urdf(m))
    assert set(m.names) | set(m.frames) <= set(m2.names)
    assert _same_motion(m, m2, seed=len(name)) < TOL
    for i in range(1, m.n_bodies):                      # numbers are written with repr: read back exactly
        if not m.has_post[i]:
            assert np.array_equal(m2.p_PJ[m2.body_index(m.names[i])], m.p_PJ[i])
    k = {n: i for i, n in enumerate(m2.q_names)}
    for j, qn in enumerate(m.q_names):                  # limits: equal (an infinite side written ±UNBOUNDED)
        assert tuple(m2.q_limits[k[qn]]) == tuple(m.q_limits[j])


def _pinocchio_poses(text, m, q):
    """{link: (R, p)} from Pinocchio's own URDF parser at linkwork's q (mapped by joint name)."""
    pm = pin.buildModelFromXML(text)
    pd = pm.createData()
    qp = pin.neutral(pm)
    for jid in range(1, pm.njoints):
        j, v = pm.joints[jid], q[m.q_position(pm.names[jid])]
        qp[j.idx_q:j.idx_q + j.nq] = [np.cos(v), np.sin(v)] if j.nq == 2 else [v]   # continuous: (cos, sin)
    pin.forwardKinematics(pm, pd, qp)
    pin.updateFramePlacements(pm, pd)
    return {f.name: (pd.oMf[i].rotation.copy(), pd.oMf[i].translation.copy())
            for i, f in enumerate(pm.frames) if f.type == pin.FrameType.BODY}


@pytest.mark.parametrize("name", sorted(MODELS))
def test_pinocchio_places_every_link_where_linkwork_does(name):
    m = MODELS[name]()
    text = to_urdf(m)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(-2, 2, m.nq)
        kin, got = lw.kinematics(m, q), _pinocchio_poses(text, m, q)
        for body in (*m.names[1:], *m.frames):
            R, p = got[body]
            assert np.abs(R - kin[body].R_WF).max() < TOL and np.abs(p - kin[body].p_WF).max() < TOL, body


def test_rpy_is_exact_also_at_gimbal_lock():
    rng = np.random.default_rng(0)
    for pitch in (np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9, 0.3):
        for _ in range(20):
            R = rpy_to_R([rng.uniform(-3, 3), pitch, rng.uniform(-3, 3)])
            assert np.abs(rpy_to_R(rpy_of(R)) - R).max() < 2e-15
    for R in random_rotation(rng, (50,)):
        assert np.abs(rpy_to_R(rpy_of(R)) - R).max() < 2e-15
    b = lw.ModelBuilder()                               # a joint frame at pitch 90°, through the files
    b.add_body("a", joint="R", rpy=(0.4, np.pi / 2, -1.1), xyz=(1, 2, 3), axis=(0, 1, 1))
    b.add_frame("tip", "a", xyz=(0.5, 0, 0), rpy=(1.0, -np.pi / 2, 0.2))
    m = b.build()
    assert _same_motion(m, lw.load_urdf(to_urdf(m))) < TOL


def test_urdf_limits_and_joint_kinds():
    b = lw.ModelBuilder()
    b.add_body("a", joint="R", limits=(-1.5, 2.0), q_name="rev")
    b.add_body("b", "a", joint="R", q_name="cont")
    b.add_body("c", "b", joint="P", limits=(0.0, 0.3), q_name="pri")
    b.add_body("d", "c", joint="R", limits=(-np.inf, 1.0), q_name="half")
    b.add_body("e", "d", joint="fixed", xyz=(0, 0, 1))
    m = b.build()
    text = to_urdf(m)
    for jn, kind in (("rev", "revolute"), ("cont", "continuous"), ("pri", "prismatic"), ("half", "revolute")):
        assert f'<joint name="{jn}" type="{kind}">' in text
    m2 = lw.load_urdf(text)
    assert f'lower="{-UNBOUNDED!r}"' in text                    # written as the largest double, read as none
    assert m2.q_limits.tolist() == [[-1.5, 2.0], [-np.inf, np.inf], [0.0, 0.3], [-np.inf, 1.0]]
    assert m2.joint_type == m.joint_type and m2.names == m.names


def test_extra_link_names_never_clash_and_files_are_written(tmp_path):
    b = lw.ModelBuilder()
    b.add_body("a__M", joint="R")                       # the name the extra link of "a" would take
    b.add_body("a", "a__M", joint="R", xyz=(1, 0, 0), post_xyz=(0, 0.5, 0), post_R=rot_z(0.3))
    b.add_frame("a__joint", "a", xyz=(0.1, 0, 0))
    m = b.build()
    path = save_urdf(m, tmp_path / "arm.urdf")
    assert 'robot name="arm"' in path.read_text()
    assert _same_motion(m, lw.load_urdf(path)) < TOL
    mj = save_mjcf(m, tmp_path / "arm.xml")
    assert _same_motion(m, lw.load_mjcf(mj)) < TOL


def test_what_cannot_be_written_is_a_model_error():
    import sympy as sp
    b = lw.ModelBuilder()
    b.add_body("a", joint="R", xyz=(sp.Symbol("L"), 0, 0))
    with pytest.raises(ModelError, match="symbols"):
        to_urdf(b.build())
    with pytest.raises(ModelError, match="Model"):
        to_urdf("robot.urdf")
    with pytest.raises(ModelError, match="compile\\(\\).tree.*to_mjcf"):
        to_urdf(four_bar(4.0, 1.0, 3.0, 3.5))
    with pytest.raises(ModelError, match="file path"):
        save_urdf(lw.mechanisms.ur5(), "")


# ------------------------------------------------------------------------------------------- MJCF
@pytest.mark.parametrize("name", sorted(MODELS))
def test_mjcf_round_trip_moves_like_the_model(name):
    m = MODELS[name]()
    m2 = lw.load_mjcf(to_mjcf(m))
    assert set(m2.names) == set(m.names) and set(m2.frames) == set(m.frames)
    assert _same_motion(m, m2, seed=len(name)) < TOL


def _set_qpos(mm, d, q_of):
    for j in range(mm.njnt):
        d.qpos[mm.jnt_qposadr[j]] = q_of(mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_mujoco_puts_every_body_and_site_where_linkwork_does(name):
    m = MODELS[name]()
    mm = mujoco.MjModel.from_xml_string(to_mjcf(m))
    assert (mm.nbody, mm.nsite, mm.nq) == (m.n_bodies, len(m.frames), m.nq)
    d = mujoco.MjData(mm)
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.uniform(-2, 2, m.nq)
        _set_qpos(mm, d, lambda n: q[m.q_position(n)])
        mujoco.mj_kinematics(mm, d)
        kin = lw.kinematics(m, q)
        for objtype, n, xpos, xmat in ((mujoco.mjtObj.mjOBJ_BODY, mm.nbody, d.xpos, d.xmat),
                                       (mujoco.mjtObj.mjOBJ_SITE, mm.nsite, d.site_xpos, d.site_xmat)):
            for i in range(1 if objtype == mujoco.mjtObj.mjOBJ_BODY else 0, n):
                f = kin[mujoco.mj_id2name(mm, objtype, i)]
                assert np.abs(xpos[i] - f.p_WF).max() < TOL and np.abs(xmat[i].reshape(3, 3) - f.R_WF).max() < TOL


def _welded():
    """A planar loop closed by a fixed (weld) cut: an arm and a P-P-R chain holding its tip."""
    m = lw.Mechanism("welded", actuated=["th"], cut=["w"])
    m.add_joint("th", "R", "ground", "arm")
    m.add_joint("x", "P", "ground", "cart", axis=(1, 0, 0), xyz=(0, 0, 0.5))
    m.add_joint("y", "P", "cart", "carriage", axis=(0, 1, 0))
    m.add_joint("phi", "R", "carriage", "slider")
    m.add_joint("w", "fixed", "arm", "slider", xyz=(1.5, 0, 0.5), R=rot_z(0.3), child_xyz=(0.2, 0.1, 0))
    m.home = {"th": 0.0, "x": 1.3, "y": 0.1, "phi": -0.3}
    return m


B3, P3 = ((0.0, 0.0), (2.0, 0.0), (0.5, 1.8)), ((-0.3, -0.2), (0.3, -0.2), (0.0, 0.3))
LOOPS = {  # mechanism, actuated inputs (two samples), the cut joints' types
    "four_bar": (lambda: four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": [0.5, 1.0]}, ["R"]),
    "four_bar_cut_at_the_ground": (lambda: four_bar(4.0, 1.0, 3.0, 3.5, output="coupler"), {"theta2": [0.5, 1.0]},
                                   ["R"]),
    "slider_crank": (lambda: slider_crank(1.0, 3.0, 0.2), {"theta": [0.3, 1.0]}, ["R"]),
    "three_rps": (lambda: three_rps(0.7, 1.0), {"l1": [1.2, 1.1], "l2": [1.0, 1.0], "l3": [0.8, 0.9]},
                  ["spherical"] * 2),
    "planar_3rpr": (lambda: planar_3rpr(B3, P3), {"rho1": [1.0, 1.05], "rho2": [1.0, 0.95], "rho3": [0.9, 0.9]},
                    ["R", "R"]),
    "welded": (_welded, {"th": [0.2, 0.6]}, ["fixed"]),
    "stewart_gough": (lambda: stewart_gough(*stewart_geometry()),        # universal joints in the tree
                      {f"l{k}": [1.1 + 0.01 * k, 1.12 + 0.01 * k] for k in range(1, 7)}, ["spherical"] * 5),
}


@pytest.mark.parametrize("name", sorted(LOOPS))
def test_mujoco_finds_the_loops_closed_where_linkwork_solved_them(name):
    make, inputs, cut_types = LOOPS[name]
    mech = make()
    lm = mech.compile()
    assert [j.type for j in lm.cut_joints] == cut_types
    sol = lw.solve(mech, {k: np.array(v) for k, v in inputs.items()})
    assert sol.converged.all()
    text = to_mjcf(mech)
    mm = mujoco.MjModel.from_xml_string(text)
    d = mujoco.MjData(mm)
    eq = mujoco.mjtConstraint.mjCNSTR_EQUALITY
    rows = sum({"R": 6, "spherical": 3, "fixed": 6}[t] for t in cut_types)
    for s in range(2):
        _set_qpos(mm, d, lambda n: sol.q_tree[s][lm.tree.q_position(n)])
        mujoco.mj_forward(mm, d)
        assert (d.efc_type == eq).sum() == rows
        assert np.abs(d.efc_pos[d.efc_type == eq]).max() < 1e-10 * lm.scale
    d.qpos[:] += 0.05                                   # the check can fail: MuJoCo sees the loop open
    mujoco.mj_forward(mm, d)
    assert np.abs(d.efc_pos[d.efc_type == eq]).max() > 1e-3
    assert [mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(mm.nu)] == list(lm.actuated_names)


@pytest.mark.parametrize("name", sorted(LOOPS))
def test_our_reader_reads_the_loop_back(name):
    make, inputs, _ = LOOPS[name]
    mech = make()
    lm = mech.compile()
    back = lw.load_mjcf(to_mjcf(mech))
    assert isinstance(back, lw.Mechanism) and back.actuated == mech.actuated
    lm2 = back.compile()
    assert _same_motion(lm.tree, lm2.tree) < TOL               # the spanning tree moves the same
    sol = lw.solve(mech, {k: np.array(v) for k, v in inputs.items()})
    q2 = sol.q_tree[:, [lm.tree.q_position(n) for n in lm2.tree.q_names]]
    assert np.abs(lm2.phi(q2)).max() < 1e-10 * lm.scale         # our solution closes the loops read back
    assert np.abs(lm2.phi(q2 + 0.05)).max() > 1e-3


@pytest.mark.parametrize("parallelograms", [True, False])
def test_distance_constraints_become_tendon_equalities_mujoco_holds(parallelograms):
    mech = delta_robot(0.2, 0.05, 0.3, 0.6, parallelograms=parallelograms)
    lm = mech.compile()
    sol = lw.solve(mech, {"theta1": np.array([0.3, 0.5]), "theta2": np.array([0.4, 0.2]),
                          "theta3": np.array([0.5, 0.6])})
    text = to_mjcf(mech)
    mm = mujoco.MjModel.from_xml_string(text)
    d = mujoco.MjData(mm)
    eq = mujoco.mjtConstraint.mjCNSTR_EQUALITY
    for s in range(2):
        _set_qpos(mm, d, lambda n: sol.q_tree[s][lm.tree.q_position(n)])
        mujoco.mj_forward(mm, d)
        assert (d.efc_type == eq).sum() == len(mech.distances) == mm.ntendon
        assert np.abs(d.efc_pos[d.efc_type == eq]).max() < 1e-10
        for t in range(mm.ntendon):                     # each tendon has its distance's length
            assert abs(d.ten_length[t] - mech.distances[t][2]) < 1e-10
    d.qpos[:] += 0.05
    mujoco.mj_forward(mm, d)
    assert np.abs(d.efc_pos[d.efc_type == eq]).max() > 1e-3
    with pytest.raises(ModelError, match="tendon"):      # our reader does not read tendon equalities (yet)
        lw.load_mjcf(text)


def test_home_keyframe_is_an_assembled_configuration():
    mech = four_bar(4.0, 1.0, 3.0, 3.5)
    sol = lw.solve(mech, {"theta2": 0.7})
    mm = mujoco.MjModel.from_xml_string(to_mjcf(mech, qpos=sol))
    d = mujoco.MjData(mm)
    mujoco.mj_resetDataKeyframe(mm, d, 0)
    mujoco.mj_forward(mm, d)
    eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert eq.sum() == 6 and np.abs(d.efc_pos[eq]).max() < 1e-10
    assert d.qpos[mm.jnt_qposadr[mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, "theta2")]] == 0.7
    with pytest.raises(ModelError, match="unknown coordinates"):
        to_mjcf(mech, qpos={"nope": 1.0})


def test_the_exported_four_bar_swings_in_mujoco_with_its_loop_kept():
    """A simulation, not only kinematics: geoms give the bodies mass, the loop holds (MuJoCo's soft
    constraints: a small violation while moving), and linkwork's closure agrees at MuJoCo's state."""
    mech = four_bar(4.0, 1.0, 3.0, 3.5)
    lm = mech.compile()
    mm = mujoco.MjModel.from_xml_string(to_mjcf(mech, qpos=lw.solve(mech, {"theta2": 0.7})))
    mm.opt.gravity[:] = (0.0, -9.81, 0.0)               # in the mechanism's plane
    d = mujoco.MjData(mm)
    mujoco.mj_resetDataKeyframe(mm, d, 0)
    q0, worst = d.qpos.copy(), 0.0
    for _ in range(1000):                               # 2 s
        mujoco.mj_step(mm, d)
        worst = max(worst, float(np.abs(d.efc_pos[d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]).max()))
    assert np.abs(d.qpos - q0).max() > 0.5 and worst < 1e-2
    q = np.zeros(lm.tree.nq)
    qpos_of = {mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j): d.qpos[mm.jnt_qposadr[j]]
                         for j in range(mm.njnt)}
    for n, v in qpos_of.items():
        q[lm.tree.q_position(n)] = v
    assert np.abs(lm.phi(q)).max() < 1e-2


def test_what_mjcf_cannot_express_is_a_model_error():
    with pytest.raises(ModelError, match="'s' is a P joint.*Cut the loop"):
        to_mjcf(_with_cut(slider_crank(1.0, 3.0), "s"))
    with pytest.raises(ModelError, match="driven distances"):
        to_mjcf(stewart_gough_ss(*stewart_geometry()))
    b = lw.ModelBuilder()
    b.add_body("world", joint="R")
    with pytest.raises(ModelError, match="'world'"):
        to_mjcf(b.build())
    b = lw.ModelBuilder()
    b.add_body("a", joint="R", limits=(0.0, np.inf))
    with pytest.raises(ModelError, match="half-open"):
        to_mjcf(b.build())
    with pytest.raises(ModelError, match="radius"):
        to_mjcf(lw.mechanisms.ur5(), radius=-1.0)


def _with_cut(m, cut):
    """``m`` with the loop cut at joint ``cut``."""
    out = lw.Mechanism(m.name, actuated=m.actuated, cut=[cut], home=m.home)
    out.bodies, out.joints = list(m.bodies), list(m.joints)
    return out


def test_the_convert_command(tmp_path, capsys, monkeypatch):
    """`linkwork convert`: the UR5 to URDF moves like the shipped one (Pinocchio reads the file), the
    four-bar to MJCF loads in MuJoCo with its loop as equality rows and back as the same closed loop, a
    loop refused as URDF in one line, an unknown suffix refused before anything is read."""
    import mujoco

    from linkwork.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["convert", "ur5", "-o", "ur5.urdf"]) == 0
    assert capsys.readouterr().out.startswith("wrote ur5.urdf: ur5: a tree")
    ur5 = lw.mechanisms.ur5()
    assert _same_motion(ur5, lw.load_urdf("ur5.urdf"), seed=3) < TOL
    pm = pin.buildModelFromUrdf("ur5.urdf")
    assert pm.nv == ur5.nq                                    # (continuous joints: nq = 2 each in Pinocchio)
    assert main(["convert", "four_bar", "-o", "fb.xml"]) == 0
    mm = mujoco.MjModel.from_xml_path("fb.xml")
    assert mm.neq >= 1 and mm.njnt == 3
    back = lw.load_mjcf("fb.xml")
    assert isinstance(back, lw.Mechanism)
    sol = lw.solve(back, {"theta2": 0.7})
    assert float(np.abs(lw.constraints(back, sol.q_tree)).max()) < 1e-10
    assert main(["convert", "four_bar", "-o", "fb.urdf"]) == 2
    err = capsys.readouterr().err
    assert "URDF describes trees only" in err and err.count("\n") == 1 and not (tmp_path / "fb.urdf").exists()
    assert main(["convert", "ur5", "-o", "ur5.obj"]) == 2
    assert main(["convert", "ur5", "-o", "ur5.toml"]) == 0
    assert _same_motion(ur5, lw.io.load_mechanism("ur5.toml").compile().tree, seed=4) < TOL
