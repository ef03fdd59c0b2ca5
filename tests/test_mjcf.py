"""MJCF reading, checked against MuJoCo itself (the oracle): every body's and site's pose, world
velocity (``mj_objectVelocity``, flg_local=0) and classical acceleration (``mj_rnePostConstraint``'s
cacc through ``mj_objectAcceleration``, gravity off) at random states, to 1e-12; coordinates are
mapped by joint name through ``jnt_qposadr``.  Ball joints: linkwork's x-y-z angles (a, b, c) are
turned into MuJoCo's quaternion, local angular velocity and its rate by hand (below).  Plus the
equality constraints (a Mechanism whose closure, once solved by linkwork, MuJoCo finds satisfied),
and hostile or malformed files (one-line ModelErrors naming file, line and element)."""

from __future__ import annotations

import numpy as np
import pytest

import linkwork as lw
from linkwork.errors import ModelError
from linkwork.io.mjcf import load_mjcf, parse_mjcf

import mujoco  # noqa: E402 - the oracle (the test extra): never skipped

TOL = 1e-12
G = '<geom size="0.05"/>'          # MuJoCo needs mass on moving bodies; linkwork ignores geoms

HUMANOID = f"""<mujoco model="humanoid-like">
  <compiler angle="degree"/>
  <default>
    <joint limited="true" range="-45 45"/>
    <default class="big"><joint range="-120 20" axis="0 1 0"/><site pos="0 0 -0.1"/></default>
    <default class="knee"><joint pos="0 0 0.02" axis="0 -1 0" range="-160 -2"/></default>
  </default>
  <worldbody>
    <body name="torso" pos="0 0 1.4" quat="0.9 0.1 0.2 0.3">{G}
      <site name="head" pos="0 0 0.19" euler="10 20 30"/>
      <body name="lwaist" pos="-.01 0 -0.26" quat="1.000 0 -0.002 0">{G}
        <joint name="abdomen_z" pos="0 0 0.065" axis="0 0 1" range="-45 45"/>
        <joint name="abdomen_y" pos="0 0 0.065" axis="0 1 0" range="-75 30" ref="10"/>
        <body name="pelvis" pos="0 0 -0.165" quat="1.000 0 -0.002 0">{G}
          <joint name="abdomen_x" pos="0 0 0.1" axis="1 0 0" range="-35 35"/>
          <body name="right_thigh" pos="0 -0.1 -0.04" childclass="big">{G}
            <joint name="right_hip_x" axis="1 0 0" range="-25 5"/>
            <joint name="right_hip_z" axis="0 0 1" range="-60 35"/>
            <joint name="right_hip_y"/>
            <site name="right_thigh_site"/>
            <body name="right_shin" pos="0 0.01 -0.403">{G}
              <joint name="right_knee" class="knee"/>
              <body name="right_foot" pos="0 0 -0.45" axisangle="0 1 0 15">{G}<site/></body>
            </body>
          </body>
          <body name="left_thigh" pos="0 0.1 -0.04" childclass="big">{G}
            <joint name="left_hip_x" axis="-1 0 0" range="-25 5"/>
            <joint name="left_hip_z" axis="0 0 -1" range="-60 35"/>
            <joint name="left_hip_y" pos="0.01 0.02 0"/>
            <body name="left_shin" pos="0 -0.01 -0.403">{G}
              <joint class="knee"/>
            </body>
          </body>
        </body>
      </body>
      <body name="right_upper_arm" pos="0 -0.17 0.06" xyaxes="1 0.2 0 -0.1 1 0.3">{G}
        <joint name="right_shoulder" type="ball" pos="0.01 0.02 0.03" range="0 60"/>
        <body name="right_lower_arm" pos=".18 -.18 -.18" zaxis="1 -1 0.5">{G}
          <joint name="right_elbow" axis="0 -1 1" range="-90 50" ref="-20"/>
          <site name="right_hand" type="capsule" size="0.01" fromto="0 0 0 0.1 0.2 0.3"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""

CHEETAH = f"""<mujoco model="cheetah-like">
  <compiler angle="radian"/>
  <default><joint type="hinge" axis="0 1 0" limited="false"/><default class="leg"><joint range="-0.5 0.8"/></default></default>
  <worldbody>
    <body name="torso" pos="0 0 .7">{G}
      <joint name="rootx" type="slide" axis="1 0 0" ref="0.3"/>
      <joint name="rootz" type="slide" axis="0 0 1"/>
      <joint name="rooty" pos="0.1 0 0" ref="0.2"/>
      <site name="nose" pos=".6 0 .1" euler="0 0.5 0"/>
      <body name="bthigh" pos="-.5 0 0" childclass="leg">{G}<joint name="bthigh" pos="0 0 0"/>
        <body name="bshin" pos=".16 0 -.25">{G}<joint name="bshin" pos="0 0 0" limited="true"/>
          <body name="bfoot" pos="-.28 0 -.14">{G}<joint name="bfoot" pos="0.02 0 0"/></body>
        </body>
      </body>
      <body name="fthigh" pos=".5 0 0" childclass="leg">{G}<joint name="fthigh"/>
        <body name="fshin" pos="-.14 0 -.24">{G}<joint name="fshin"/>
          <body name="ffoot" pos=".13 0 -.18">{G}<joint name="ffoot" pos="0 0 -0.05"/></body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""

MANIPULATOR = f"""<mujoco model="manipulator">
  <compiler angle="radian" eulerseq="ZYX"/>
  <worldbody>
    <site name="base_marker" pos="0.1 0 0" quat="0 1 0 0"/>
    <body name="base" pos="0 0 0.1">{G}
      <body name="carriage">{G}<joint name="lift" type="slide" axis="0 0 1" range="0 0.5" ref="0.05"/>
        <body name="arm" pos="0 0 0.2" euler="0.1 0.2 0.3">{G}<joint name="turn" axis="0 0 1"/>
          <frame pos="0.3 0 0" euler="0 0 1.57">
            <site name="elbow_marker"/>
            <body name="slider">{G}<joint name="reach" type="slide" axis="1 1 0"/>
              <body name="wrist" pos="0.2 0 0">{G}
                <joint name="wrist_x" axis="1 0 0"/><joint name="wrist_slide" type="slide" axis="0 1 0"/>
                <joint name="wrist_z" axis="0 0 1" pos="0 0 0.05" range="0.5 0.2"/>
                <site name="tool" pos="0 0 0.1" axisangle="1 0 0 0.5"/>
              </body>
            </body>
          </frame>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""

MODELS = {"humanoid": HUMANOID, "cheetah": CHEETAH, "manipulator": MANIPULATOR}


def _rx(i, a):
    v = np.zeros(3)
    v[i] = 1.0
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def _ball(angles, rates, accs):
    """MuJoCo's (quaternion, local ω, its rate) of R = R_x(a) R_y(b) R_z(c) moving at the given rates."""
    (a, b, c), (da, db, dc), (dda, ddb, ddc) = angles, rates, accs
    ex, ey, ez = np.eye(3)
    Rx, Ry, Rz = _rx(0, a), _rx(1, b), _rx(2, c)
    R = Rx @ Ry @ Rz
    u2, u3 = Rx @ ey, Rx @ Ry @ ez                     # the 2nd and 3rd axes in the parent frame
    w = ex * da + u2 * db + u3 * dc
    dw = (ex * dda + u2 * ddb + u3 * ddc + np.cross(ex * da, u2) * db
          + np.cross(ex * da + u2 * db, u3) * dc)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.ravel())
    return quat, R.T @ w, R.T @ dw                    # d/dt (Rᵀ w) = Rᵀ ẇ − ω × ω = Rᵀ ẇ


def _mj_state(mm, d, model, q, qd, qdd):
    """Put linkwork's (q, q̇, q̈) into MuJoCo's qpos/qvel/qacc, joint by joint name (a free joint stays at
    qpos0, at rest: linkwork's floating="fixed")."""
    for j in range(mm.njnt):
        if mm.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            continue
        name = mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
        qa, va = mm.jnt_qposadr[j], mm.jnt_dofadr[j]
        if mm.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            cols = [model.q_position(f"{name}_{k}") for k in (1, 2, 3)]
            d.qpos[qa:qa + 4], d.qvel[va:va + 3], d.qacc[va:va + 3] = _ball(q[cols], qd[cols], qdd[cols])
        else:
            c = model.q_position(name)
            d.qpos[qa], d.qvel[va], d.qacc[va] = q[c], qd[c], qdd[c]


def _oracle(mm, model, q, qd, qdd):
    """MuJoCo's poses, world velocities and classical accelerations of every body and site, by name."""
    mm.opt.gravity[:] = 0
    d = mujoco.MjData(mm)
    _mj_state(mm, d, model, q, qd, qdd)
    mujoco.mj_kinematics(mm, d)
    mujoco.mj_comPos(mm, d)
    mujoco.mj_comVel(mm, d)
    mujoco.mj_rnePostConstraint(mm, d)
    out, vel, acc = {}, np.zeros(6), np.zeros(6)
    for b in range(1, mm.nbody):
        mujoco.mj_objectVelocity(mm, d, mujoco.mjtObj.mjOBJ_XBODY, b, vel, 0)     # the body frame, not the COM
        mujoco.mj_objectAcceleration(mm, d, mujoco.mjtObj.mjOBJ_XBODY, b, acc, 0)
        name = mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        out[name] = (d.xmat[b].reshape(3, 3).copy(), d.xpos[b].copy(), vel.copy(), acc.copy())
    for s in range(mm.nsite):
        mujoco.mj_objectVelocity(mm, d, mujoco.mjtObj.mjOBJ_SITE, s, vel, 0)
        mujoco.mj_objectAcceleration(mm, d, mujoco.mjtObj.mjOBJ_SITE, s, acc, 0)
        name = mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_SITE, s) or f"site{s}"
        out[name] = (d.site_xmat[s].reshape(3, 3).copy(), d.site_xpos[s].copy(), vel.copy(), acc.copy())
    return out


def _check_against_mujoco(xml: str, model=None, n_states: int = 4, seed: int = 0) -> float:
    mm = mujoco.MjModel.from_xml_string(xml)
    model = parse_mjcf(xml) if model is None else model
    assert model.nq == mm.nv
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(n_states):
        q, qd, qdd = rng.uniform(-1.5, 1.5, (3, model.nq))
        kin = lw.kinematics(model, q, qd, qdd)
        want = _oracle(mm, model, q, qd, qdd)
        assert len(want) == mm.nbody - 1 + mm.nsite
        for name, (R, p, v, a) in want.items():
            f = kin[name]
            got = (f.R_WF, f.p_WF, np.r_[f.w_WF_W, f.v_WF_W], np.r_[f.alpha_WF_W, f.a_WF_W])
            for g, w, what in zip(got, (R, p, v, a), ("R", "p", "velocity", "acceleration")):
                err = float(np.abs(g - w).max())
                assert err < TOL, f"{name} {what}: {err:.2e}"
                worst = max(worst, err)
    return worst


@pytest.mark.parametrize("name", sorted(MODELS))
def test_poses_velocities_accelerations_agree_with_mujoco(name):
    _check_against_mujoco(MODELS[name], seed=len(name))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_coordinates_limits_and_reference_pose_are_mujocos(name):
    mm = mujoco.MjModel.from_xml_string(MODELS[name])
    model = parse_mjcf(MODELS[name])
    d = mujoco.MjData(mm)
    mujoco.mj_kinematics(mm, d)                      # at qpos0 (= ref): linkwork at q = ref
    q0 = np.zeros(model.nq)
    for j in range(mm.njnt):
        jn = mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
        if mm.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            assert all(np.isinf(model.q_limits[model.q_position(f"{jn}_{k}")]).all() for k in (1, 2, 3))
            continue
        c = model.q_position(jn)
        q0[c] = mm.qpos0[mm.jnt_qposadr[j]]
        want = mm.jnt_range[j] if mm.jnt_limited[j] else [-np.inf, np.inf]
        assert np.allclose(model.q_limits[c], want, rtol=0, atol=1e-15), jn
    kin = lw.kinematics(model, q0)
    for b in range(1, mm.nbody):
        i = model.body_index(mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}")
        assert np.abs(kin.p_WB[i] - d.xpos[b]).max() < TOL
    assert any(mm.qpos0 != 0)                         # the refs are exercised


EULER_BODY = """<mujoco><compiler angle="{angle}" eulerseq="{seq}"/><worldbody>
  <body name="a" euler="{e}"><geom size="0.1"/><joint name="j" axis="1 2 3"/>
    <site name="s" pos="0.1 0.2 0.3" euler="{e2}"/></body></worldbody></mujoco>"""


@pytest.mark.parametrize("seq", ["xyz", "XYZ", "zyx", "ZYX", "zxz", "XzY", "yXy"])
@pytest.mark.parametrize("angle", ["degree", "radian"])
def test_euler_sequences_and_angle_units(seq, angle):
    k = 180 / np.pi if angle == "degree" else 1.0
    e, e2 = " ".join(str(x * k) for x in (0.3, -1.1, 2.0)), " ".join(str(x * k) for x in (-0.7, 0.4, 1.3))
    _check_against_mujoco(EULER_BODY.format(angle=angle, seq=seq, e=e, e2=e2), n_states=2)


def test_mujocos_default_angle_unit_is_degree():
    xml = '<mujoco><worldbody><body euler="90 0 0"><geom size="1"/><joint range="0 90"/></body></worldbody></mujoco>'
    m = parse_mjcf(xml)
    assert m.names == ("ground", "body1") and m.q_names == ("joint0",)
    assert np.allclose(m.q_limits[0], [0, np.pi / 2])
    _check_against_mujoco(xml, m)


def test_includes_and_classes_from_files(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "defaults.xml").write_text(
        '<mujoco><default><joint axis="1 0 0"/><default class="y"><joint axis="0 1 1" ref="30"/>'
        '<site pos="0 0 0.3"/></default></default></mujoco>')
    (tmp_path / "parts" / "arm.xml").write_text(
        f'<mujoco><body name="upper" pos="0 0 1" childclass="y">{G}<joint name="shoulder"/><site name="s"/>'
        f'<body name="lower" pos="0.5 0 0">{G}<joint name="elbow" class="main" pos="0.1 0 0"/></body></body></mujoco>')
    main = tmp_path / "robot.xml"
    main.write_text('<mujoco><include file="parts/defaults.xml"/><worldbody>'
                    '<include file="parts/arm.xml"/></worldbody></mujoco>')
    m = load_mjcf(main)
    assert m.q_names == ("shoulder", "elbow") and np.allclose(m.axis[-1], [1, 0, 0])
    text = main.read_text().replace('<include file="parts/defaults.xml"/>', (tmp_path / "parts" / "defaults.xml")
                                    .read_text()[8:-9]).replace('<include file="parts/arm.xml"/>',
                                                                (tmp_path / "parts" / "arm.xml").read_text()[8:-9])
    assert "include" not in text
    _check_against_mujoco(text, m)                     # MuJoCo on the expanded text: the same model
    assert mujoco.MjModel.from_xml_path(str(main)).nq == m.nq


def test_free_joint_is_refused_or_fixed_where_the_file_puts_it():
    xml = f"""<mujoco><worldbody><body name="base" pos="1 2 3" euler="10 20 30">{G}<freejoint name="root"/>
      <body name="link" pos="0 0 1">{G}<joint name="hinge" axis="0 1 0"/><site name="tip" pos="1 0 0"/></body>
      </body></worldbody></mujoco>"""
    with pytest.raises(ModelError, match=r'<string>, line 1, <freejoint name="root">: a free joint .*floating=\'fixed\''):
        parse_mjcf(xml)
    m = parse_mjcf(xml, floating="fixed")
    assert m.q_names == ("hinge",) and m.joint_type[1] == "fixed"
    mm = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(mm)
    d.qpos[7] = 0.7                                  # the free joint at qpos0: the body's pose in the file
    mujoco.mj_kinematics(mm, d)
    kin = lw.kinematics(m, [0.7])
    assert np.abs(kin["tip"].p_WF - d.site_xpos[0]).max() < TOL
    assert np.abs(kin["base"].R_WF - d.xmat[1].reshape(3, 3)).max() < TOL


_C, _S = np.cos(0.3), np.sin(0.3)
#: the pose of the world in the tab, T_tab,world = (R_z(0.3), (0.4, −2, 0))⁻¹, as MJCF relpose (pos, quat)
_RELPOSE = " ".join(map(str, [-(_C * 0.4 + _S * -2.0), -(-_S * 0.4 + _C * -2.0), 0.0,
                              np.cos(0.15), 0.0, 0.0, -np.sin(0.15)]))
CLOSED = f"""<mujoco><compiler angle="radian"/><worldbody>
  <body name="crank" pos="0 0 0">{G}<joint name="theta" axis="0 0 1"/>
    <body name="coupler" pos="1 0 0">{G}<joint name="phi" axis="0 0 1"/>
      <site name="cs" pos="2.5 0.1 0"/></body></body>
  <body name="rocker" pos="3 0 0">{G}<joint name="psi" axis="0 0 1" ref="1.2"/><site name="rs" pos="0.8 0.3 0.0"/></body>
  <body name="slider" pos="0 -2 0">{G}<joint name="s" type="slide" axis="1 0 0"/>
    <body name="tab">{G}<joint name="h" axis="0 0 1"/></body></body>
  </worldbody>
  <equality>
    <connect name="loop" body1="coupler" body2="rocker" anchor="2.2 0.8 0"/>
    <weld body1="tab" relpose="{_RELPOSE}"/>
    <connect site1="cs" site2="rs" active="false"/>
  </equality>
  <actuator><motor joint="theta"/><position joint="theta"/><motor site="cs"/></actuator></mujoco>"""


def test_connect_and_weld_become_a_mechanism_that_mujoco_finds_closed():
    mech = parse_mjcf(CLOSED)
    assert isinstance(mech, lw.Mechanism)
    assert [j.name for j in mech.joints[-2:]] == ["loop", "weld1"] and mech.cut == ("loop", "weld1")
    assert mech.actuated == ("theta",) and mech.home == {"theta": 0, "phi": 0, "psi": 1.2, "s": 0, "h": 0}
    sol = lw.solve(mech, {"theta": np.array([0.3, 0.5])}, guess={"phi": -0.3, "psi": 1.1, "s": 0.3, "h": 0.2})
    assert np.allclose(sol.q["s"], 0.4) and np.allclose(sol.q["h"], 0.3)       # the weld's pose, by hand
    mm = mujoco.MjModel.from_xml_string(CLOSED)
    d = mujoco.MjData(mm)
    eq = mujoco.mjtConstraint.mjCNSTR_EQUALITY
    for k in range(2):
        for j in range(mm.njnt):
            d.qpos[mm.jnt_qposadr[j]] = sol.q[mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j)][k]
        mujoco.mj_forward(mm, d)
        assert (d.efc_type == eq).sum() == 3 + 6 and np.abs(d.efc_pos[d.efc_type == eq]).max() < 1e-10
    d.qpos[:] = d.qpos + 0.05                          # the check can fail: MuJoCo sees a violation
    mujoco.mj_forward(mm, d)
    assert np.abs(d.efc_pos[d.efc_type == eq]).max() > 1e-3


def test_site_connect_and_weld():
    xml = CLOSED.replace(' active="false"', "").replace('<connect name="loop"', '<connect name="off" active="false"')
    xml = xml.replace(f'<weld body1="tab" relpose="{_RELPOSE}"/>', '<weld site1="ts" site2="ws"/>')
    xml = xml.replace('<joint name="h" axis="0 0 1"/>', '<joint name="h" axis="0 0 1"/><site name="ts"/>')
    xml = xml.replace("<worldbody>", '<worldbody><site name="ws" pos="0.4 -2 0" euler="0 0 0.3"/>')
    mech = parse_mjcf(xml)
    assert [j.name for j in mech.joints[-2:]] == ["weld1", "connect2"] and mech.cut == ("weld1", "connect2")
    mech.actuated = ["theta"]
    sol = lw.solve(mech, {"theta": np.array([0.1, 0.2])}, guess={"phi": -0.2, "psi": 1.5, "s": 0.3, "h": 0.2})
    assert np.allclose(sol.q["h"], 0.3) and np.allclose(sol.q["s"], 0.4)   # by hand
    mm = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(mm)
    for k in range(2):
        for j in range(mm.njnt):
            d.qpos[mm.jnt_qposadr[j]] = sol.q[mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_JOINT, j)][k]
        mujoco.mj_forward(mm, d)
        rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert rows.sum() == 6 + 3 and np.abs(d.efc_pos[rows]).max() < 1e-10


@pytest.mark.parametrize("xml, match", [
    ('<!DOCTYPE m [<!ENTITY a "b">]><mujoco/>', r"<string>, line 1: <!DOCTYPE> declaration refused"),
    ("<mujoco><worldbody><body></worldbody></mujoco>", r"<string>, line 1, column \d+: malformed XML"),
    ("<robot/>", r"line 1, <robot>: the root element must be <mujoco>"),
    ("<mujoco><worldbody>\n<body name='a'><joint type='planar'/></body></worldbody></mujoco>",
     r"<string>, line 2, <joint>: unknown joint type 'planar'"),
    ("<mujoco><worldbody><body name='a' quat='1 0 0 0' euler='0 0 1'/></worldbody></mujoco>",
     r'<body name="a">: orientation given twice'),
    ("<mujoco><worldbody><body name='a' pos='1 x 2'/></worldbody></mujoco>", r"pos='1 x 2' must be 3 numbers"),
    ("<mujoco><worldbody><body name='a' pos='1 nan 2'/></worldbody></mujoco>", r"non-finite"),
    ("<mujoco><worldbody><body name='a'><joint name='j' axis='0 0 0'/></body></worldbody></mujoco>",
     r'<joint name="j">: joint axis \[0.0, 0.0, 0.0\] is zero'),
    ("<mujoco><worldbody><body name='a'><joint class='nope'/></body></worldbody></mujoco>",
     r"unknown default class 'nope'"),
    ("<mujoco><worldbody><body name='a' childclass='nope'/></worldbody></mujoco>", r"unknown default class"),
    ("<mujoco><worldbody><body name='a'><joint range='1 -1' limited='true'/></body></worldbody></mujoco>",
     r"range '1 -1': a limited joint needs lower < upper"),
    ("<mujoco><worldbody><body name='a'><replicate count='2'/></body></worldbody></mujoco>",
     r"<replicate> is not supported"),
    ("<mujoco><worldbody><body name='a'/><body name='a'/></worldbody></mujoco>", r"'a' is used twice"),
    ("<mujoco><compiler eulerseq='xyw'/></mujoco>", r"<compiler>: eulerseq='xyw' must be 3 letters"),
    ("<mujoco><compiler autolimits='false'/><worldbody><body><joint range='0 1'/></body></worldbody></mujoco>",
     r"<joint>: joint has a range but no limited attribute"),
    ("<mujoco><worldbody><body><joint limited='true'/></body></worldbody></mujoco>", r"needs lower < upper"),
    ("<mujoco><worldbody><body name='ground'/></worldbody></mujoco>", r"reserves that name"),
    ("<mujoco><worldbody/><equality><joint joint1='a'/></equality></mujoco>", r"<joint> equality constraints"),
    ("<mujoco><worldbody/><equality><connect body1='x' anchor='0 0 0'/></equality></mujoco>",
     r"body1='x' is not a body"),
    ("<mujoco><include file='/etc/passwd'/></mujoco>", r"absolute include path"),
    ("<mujoco><include file='../outside.xml'/></mujoco>", r"leaves the main file's folder"),
    ("<mujoco><include file='missing.xml'/></mujoco>", r"line 1, <include>: included file 'missing.xml' does not exist"),
])
def test_bad_files_are_one_line_model_errors(xml, match, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ModelError, match=match) as e:
        parse_mjcf(xml)
    assert "\n" not in str(e.value) and "Traceback" not in str(e.value)


def test_errors_name_the_file_and_line_also_inside_includes(tmp_path):
    (tmp_path / "part.xml").write_text("<mujoco>\n<body name='b'>\n<joint type='hinge' ref='oops'/></body></mujoco>")
    main = tmp_path / "m.xml"
    main.write_text("<mujoco><worldbody><include file='part.xml'/></worldbody></mujoco>")
    with pytest.raises(ModelError, match=r"part\.xml, line 3, <joint>: attribute ref='oops' must be a number"):
        load_mjcf(main)
    with pytest.raises(ModelError, match=r"cannot read MJCF file 'nope\.xml'"):
        load_mjcf(tmp_path / "nope.xml" if False else "nope.xml")
    (tmp_path / "loop.xml").write_text("<mujoco><include file='loop.xml'/></mujoco>")
    with pytest.raises(ModelError, match=r"included twice"):
        load_mjcf(tmp_path / "loop.xml")
    with pytest.raises(ModelError, match=r"floating must be one of"):
        load_mjcf(main, floating="free")


def test_entity_bomb_is_refused_before_expansion():
    bomb = '<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">' + "".join(
        f'<!ENTITY lol{k} "{("&lol%s;" % (k - 1 if k > 1 else "")) * 10}">' for k in range(1, 10)) + \
        ']>\n<mujoco>&lol9;</mujoco>'
    with pytest.raises(ModelError, match=r"line 2: <!DOCTYPE> declaration refused"):
        parse_mjcf(bomb)


def test_unnamed_elements_get_mujocos_ids_and_frames_pass_their_class():
    xml = f"""<mujoco><default><default class="c"><site pos="0 0 0.5"/><joint axis="1 0 0"/></default></default>
      <worldbody><body name="a">{G}<joint name="j"/>
        <frame pos="1 0 0" childclass="c"><site/><body>{G}<joint/></body></frame><site name="n"/></body>
      </worldbody></mujoco>"""
    m, mm = parse_mjcf(xml), mujoco.MjModel.from_xml_string(xml)
    assert m.q_names == ("j", "joint1") and np.allclose(m.axis[-1], [1, 0, 0])
    assert mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, "n") == 1 and set(m.frames) == {"site0", "n"}
    assert m.names == ("ground", "a", "body2")
    _check_against_mujoco(xml, m, n_states=2)


def test_equality_errors_name_the_constraint():
    base = f'<mujoco><worldbody><body name="a">{G}<joint name="j"/></body></worldbody><equality>{{}}</equality></mujoco>'
    with pytest.raises(ModelError, match=r"line 1, <connect>: site1='x' is not a site"):
        parse_mjcf(base.format('<connect site1="x" site2="y"/>'))
    with pytest.raises(ModelError, match=r'<weld name="j">: joint \'j\': a joint with this name already exists'):
        parse_mjcf(base.format('<weld name="j" body1="a"/>'))
    with pytest.raises(ModelError, match=r"body1 and body2 are the same body"):
        parse_mjcf(base.format('<weld body1="a" body2="a"/>'))
    mech = parse_mjcf(base.format('<weld body1="a"/>').replace("<mujoco>", '<mujoco model="welded">'))
    assert mech.name == "welded" and mech.home == {"j": 0.0} and mech.actuated == ()


def test_the_command_line_reads_mjcf_files(tmp_path, capsys):
    """`linkwork analyze robot.xml`: the CLI's poses of every body are MuJoCo's (trees); a file with
    equality constraints is a closed-loop mechanism there ('--lock' refused on it)."""
    import json

    from linkwork.cli import main

    path = tmp_path / "manipulator.xml"
    path.write_text(MANIPULATOR)
    model = parse_mjcf(MANIPULATOR)
    q = np.random.default_rng(7).uniform(-1, 1, model.nq)
    argv = ["analyze", str(path), "--q", *map(repr, q.tolist()), "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    want = _oracle(mujoco.MjModel.from_xml_string(MANIPULATOR), model, q, 0 * q, 0 * q)
    bodies = {b["name"]: np.array(b["p"]) for b in doc["bodies"]}
    for name, (_, p, _, _) in want.items():
        if name in bodies:
            np.testing.assert_allclose(bodies[name], p, atol=TOL)
    assert set(bodies) & set(want) and doc["mechanism"]["closed_loops"] is False
    loops = tmp_path / "closed.xml"
    loops.write_text(CLOSED)
    assert main(["mobility", str(loops)]) == 0
    capsys.readouterr()
    assert main(["mobility", str(loops), "--lock", "x=1"]) == 2
    assert "closed loops" in capsys.readouterr().err


def _dm_control_suite():
    """The MJCF files that dm_control ships (its package found, not imported: importing it starts GLFW)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.find_spec("dm_control")
    assert spec is not None, "dm-control is part of the test extra"
    return Path(spec.submodule_search_locations[0]) / "suite"


#: dm_control's suite models that are trees (manipulator, quadruped, stacker couple joints by tendon
#: equalities, refused by name); free roots are fixed where the file puts them (floating="fixed")
DM_CONTROL = ("acrobot", "ball_in_cup", "cartpole", "cheetah", "dog", "finger", "fish", "hopper", "humanoid",
              "humanoid_CMU", "pendulum", "point_mass", "reacher", "swimmer", "walker")


@pytest.mark.parametrize("name", DM_CONTROL)
def test_dm_control_suite_models_agree_with_mujoco(name, tmp_path, monkeypatch):
    """Every body and site of dm_control's own models, at random states: poses, velocities and classical
    accelerations equal MuJoCo's (free joints held at their file pose: qpos0, zero rates)."""
    monkeypatch.chdir(tmp_path)                  # MuJoCo writes its warnings (MUJOCO_LOG.TXT) to the cwd
    path = _dm_control_suite() / f"{name}.xml"
    model = lw.load_mjcf(path, floating="fixed")
    mm = mujoco.MjModel.from_xml_path(str(path))
    mm.opt.gravity[:] = 0
    free = [j for j in range(mm.njnt) if mm.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    assert model.nq == mm.nv - 6 * len(free)
    site_frame = {}
    for s in range(mm.nsite):
        n = mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_SITE, s) or f"site{s}"
        site_frame[s] = n if n in model.frames else f"{n}_site"
    rng = np.random.default_rng(len(name))
    for _ in range(2):
        q, qd, qdd = rng.uniform(-1, 1, (3, model.nq))
        d = mujoco.MjData(mm)                    # qpos = qpos0: the free joints where the file puts them
        _mj_state(mm, d, model, q, qd, qdd)
        for fn in (mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_comVel, mujoco.mj_rnePostConstraint):
            fn(mm, d)
        kin = lw.kinematics(model, q, qd, qdd)
        vel, acc = np.zeros(6), np.zeros(6)
        objects = [(mujoco.mjtObj.mjOBJ_XBODY, b, mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}",
                    d.xmat[b], d.xpos[b]) for b in range(1, mm.nbody)]
        objects += [(mujoco.mjtObj.mjOBJ_SITE, s, site_frame[s], d.site_xmat[s], d.site_xpos[s])
                    for s in range(mm.nsite)]
        for kind, i, n, R, p in objects:
            mujoco.mj_objectVelocity(mm, d, kind, i, vel, 0)
            mujoco.mj_objectAcceleration(mm, d, kind, i, acc, 0)
            f = kin[n]
            scale = max(1.0, float(np.abs(p).max()))
            np.testing.assert_allclose(f.R_WF, R.reshape(3, 3), atol=TOL, err_msg=n)
            np.testing.assert_allclose(f.p_WF, p, atol=TOL * scale, err_msg=n)
            np.testing.assert_allclose(np.r_[f.w_WF_W, f.v_WF_W], vel, atol=1e-10, err_msg=n)
            np.testing.assert_allclose(np.r_[f.alpha_WF_W, f.a_WF_W], acc, atol=1e-9, err_msg=n)
