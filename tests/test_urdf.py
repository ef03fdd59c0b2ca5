"""URDF reading: agreement with Pinocchio on real robots, closed forms, hostile and malformed files.

Real robots come from ``example-robot-data`` (found through its installed
distribution); each file is loaded both by ``linkwork.io.load_urdf`` and by
``pinocchio.buildModelFromUrdf`` (fixed base: the tree hangs from its root link,
as in linkwork).  Pinocchio makes one BODY frame per URDF link, so every link is
compared — pose ``oMf``, ``getFrameVelocity(LOCAL)``, ``getFrameClassicalAcceleration(LOCAL)``
and ``computeFrameJacobian`` in LOCAL_WORLD_ALIGNED and LOCAL — at several random
states from one batched linkwork call.  Joint columns are matched by joint name
(Pinocchio orders sibling subtrees differently).  Tolerance 1e-12 absolute: the
quantities are O(1–30) and agree to ~1e-14.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import erd_robots_dir, pinocchio_body_pairs

import linkwork as lw
from linkwork.io import load_urdf, parse_urdf

pin = pytest.importorskip("pinocchio")

DATA = Path(__file__).parent / "data"
TOL = 1e-12
N_STATES = 3

ROBOTS = {
    # name: (file under example-robot-data/robots/, mimic mode)
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "error"),
    "panda": ("panda_description/urdf/panda.urdf", "independent"),          # finger joint 2 mimics 1
    "talos": ("talos_data/robots/talos_reduced.urdf", "independent"),       # humanoid, mimic grippers
    "solo12": ("solo_description/robots/solo12.urdf", "error"),             # quadruped
    "anymal_c": ("anymal_c_simple_description/urdf/anymal.urdf", "error"),  # quadruped, 65 fixed joints
}


def _erd_robots_dir() -> Path:
    return erd_robots_dir()


def _robot_path(name: str) -> Path:
    if name == "branchy":
        return DATA / "branchy.urdf"
    path = _erd_robots_dir() / ROBOTS[name][0]
    assert path.is_file(), f"{path} missing from example-robot-data"
    return path


_CACHE: dict = {}


def _loaded(name: str):
    """(linkwork model, pinocchio model, perm with q_pin = q_lw[perm], BODY frame id per linkwork body)."""
    if name not in _CACHE:
        path = _robot_path(name)
        model = load_urdf(path, mimic=ROBOTS.get(name, (None, "error"))[1])
        pm = pin.buildModelFromUrdf(str(path))
        assert pm.nq == pm.nv == model.nq, "a continuous joint (nq=2 in Pinocchio) would need special handling"
        perm = np.empty(pm.nq, dtype=int)
        for j in range(1, pm.njoints):
            perm[pm.idx_qs[j]] = model.q_position(pm.names[j])
        fids = [0] + [pm.getFrameId(n, pin.FrameType.BODY) for n in model.names[1:]]
        _CACHE[name] = model, pm, perm, fids
    return _CACHE[name]


CASES = sorted(ROBOTS) + ["branchy"]


def _err(got, want):
    got = np.asarray(got)
    return float(np.abs(got - np.asarray(want).reshape(got.shape)).max())


# --------------------------------------------------------------------------- Pinocchio agreement
@pytest.mark.parametrize("name", CASES)
def test_structure_matches_pinocchio(name):
    model, pm, perm, fids = _loaded(name)
    pin_links = {f.name for f in pm.frames if f.type == pin.FrameType.BODY}
    assert set(model.names[1:]) == pin_links                     # every link is a body, nothing else
    assert sorted(model.q_names) == sorted(pm.names[1:])          # q names are the joint names
    assert sorted(perm.tolist()) == list(range(model.nq))
    np.testing.assert_array_equal(model.q_limits[perm, 0], pm.lowerPositionLimit)
    np.testing.assert_array_equal(model.q_limits[perm, 1], pm.upperPositionLimit)
    assert all(model.parent[i] < i for i in range(1, model.n_bodies))
    for i in range(2, model.n_bodies):        # Pinocchio: link frame <- joint frame <- parent link frame
        joint_frame = pm.frames[pm.frames[fids[i]].parentFrame]
        assert pm.frames[joint_frame.parentFrame].name == model.names[model.parent[i]]
        if model.joint_type[i] != "fixed":
            assert model.q_names[model.q_index[i]] == joint_frame.name


@pytest.mark.parametrize("name", CASES)
def test_poses_velocities_classical_accelerations_match_pinocchio(name):
    model, pm, perm, fids = _loaded(name)
    rng = np.random.default_rng(CASES.index(name))
    q, qd, qdd = (rng.uniform(-2.0, 2.0, (N_STATES, model.nq)) for _ in range(3))
    kin = lw.kinematics(model, q, qd, qdd)                         # one batched call
    worst = 0.0
    for s, i, what, got, want in pinocchio_body_pairs(kin, pm, perm, fids, q, qd, qdd):
        e = _err(got, want)
        assert e < TOL, f"{name}: {what} of link {model.names[i]!r}, state {s}: error {e:.2e}"
        worst = max(worst, e)
    print(f"{name}: max |linkwork − pinocchio| over motion = {worst:.1e}")


#: the big robots' Jacobian comparisons run in the full suite; the editing loop keeps the small ones
JACOBIAN_CASES = [pytest.param(n, marks=pytest.mark.slow) if n in ("anymal_c", "talos") else n for n in CASES]


@pytest.mark.parametrize("name", JACOBIAN_CASES)
def test_jacobians_of_every_link_match_pinocchio(name):
    model, pm, perm, fids = _loaded(name)
    q = np.random.default_rng(7).uniform(-2.0, 2.0, (N_STATES, model.nq))
    data = pm.createData()
    worst = 0.0
    for i in range(1, model.n_bodies):
        Jw = lw.jacobian(model, q, body=model.names[i], frame="world")
        Jb = lw.jacobian(model, q, body=model.names[i], frame="body")
        assert Jw.shape == (N_STATES, 6, model.nq)
        for s in range(N_STATES):
            qp = q[s, perm]
            for got, ref in ((Jw, pin.LOCAL_WORLD_ALIGNED), (Jb, pin.LOCAL)):
                e = _err(got[s][:, perm], pin.computeFrameJacobian(pm, data, qp, fids[i], ref))
                assert e < TOL, f"{name}: {ref} Jacobian of link {model.names[i]!r}, state {s}: error {e:.2e}"
                worst = max(worst, e)
    print(f"{name}: max |linkwork − pinocchio| over Jacobians = {worst:.1e}")


# --------------------------------------------------------------------------- mapping and closed forms
def test_urdf_joint_types_are_the_joint_rooms():
    from linkwork import joints

    assert lw.io.URDF_JOINT_TYPES is joints.URDF_JOINT_TYPES
    assert dict(lw.io.URDF_JOINT_TYPES) == {"revolute": "R", "continuous": "R", "prismatic": "P", "fixed": "fixed"}
    with pytest.raises(lw.ModelError, match=r"unknown joint type 'hinge'; URDF types linkwork reads are "
                                            r"\['continuous', 'fixed', 'prismatic', 'revolute'\]"):
        parse_urdf(_robot(_joint(type="hinge")))


def test_two_link_arm_closed_form():
    m = load_urdf(DATA / "two_link_arm.urdf")
    assert m.names == ("ground", "base", "upper_arm", "forearm", "tool")
    assert m.joint_type == ("fixed", "fixed", "R", "R", "fixed")
    assert m.q_names == ("shoulder", "elbow")
    np.testing.assert_array_equal(m.q_limits, [[-2.5, 2.5], [-np.inf, np.inf]])   # continuous: unbounded
    l1, l2 = 0.7, 0.4
    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.normal(size=(5, 2)) for _ in range(3))
    kin = lw.kinematics(m, q, qd, qdd)
    t1, t12 = q[:, 0], q[:, 0] + q[:, 1]
    w1, w12 = qd[:, 0], qd[:, 0] + qd[:, 1]
    d1, d12 = qdd[:, 0], qdd[:, 0] + qdd[:, 1]
    c1, s1, c12, s12 = np.cos(t1), np.sin(t1), np.cos(t12), np.sin(t12)
    z = np.zeros_like(t1)
    p = np.stack([l1 * c1 + l2 * c12, l1 * s1 + l2 * s12, z], -1)
    v = np.stack([-l1 * s1 * w1 - l2 * s12 * w12, l1 * c1 * w1 + l2 * c12 * w12, z], -1)
    a = np.stack([-l1 * (c1 * w1**2 + s1 * d1) - l2 * (c12 * w12**2 + s12 * d12),
                  -l1 * (s1 * w1**2 - c1 * d1) - l2 * (s12 * w12**2 - c12 * d12), z], -1)
    R = np.stack([np.stack([c12, -s12, z], -1), np.stack([s12, c12, z], -1), np.stack([z, z, z + 1], -1)], -2)
    tool = m.body_index("tool")
    np.testing.assert_allclose(kin.p_WB[:, tool], p, atol=1e-14)
    np.testing.assert_allclose(kin.R_WB[:, tool], R, atol=1e-14)
    np.testing.assert_allclose(kin.v_WB_W[:, tool], v, atol=1e-14)
    np.testing.assert_allclose(kin.a_WB_W[:, tool], a, atol=1e-13)
    np.testing.assert_allclose(kin.w_WB_W[:, tool], np.stack([z, z, w12], -1), atol=1e-15)
    np.testing.assert_allclose(kin.alpha_WB_W[:, tool], np.stack([z, z, d12], -1), atol=1e-15)
    J = lw.jacobian(m, q, body="tool")
    Jref = np.zeros((5, 6, 2))
    Jref[:, 0] = np.stack([-l1 * s1 - l2 * s12, -l2 * s12], -1)
    Jref[:, 1] = np.stack([l1 * c1 + l2 * c12, l2 * c12], -1)
    Jref[:, 5] = 1.0
    np.testing.assert_allclose(J, Jref, atol=1e-14)


def _robot(*joints: str, links=("a", "b")) -> str:
    ls = "".join(f'<link name="{n}"/>' for n in links)
    return f'<robot name="t">{ls}{"".join(joints)}</robot>'


def _joint(name="j", type="revolute", parent="a", child="b", inner="") -> str:
    return f'<joint name="{name}" type="{type}"><parent link="{parent}"/><child link="{child}"/>{inner}</joint>'


def _Rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _Ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _Rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_origin_rpy_is_fixed_axis_roll_pitch_yaw():
    r, p, y = 0.3, -1.1, 2.4
    m = parse_urdf(_robot(_joint(type="fixed", inner=f'<origin xyz="1 -2 3.5" rpy="{r} {p} {y}"/>')))
    kin = lw.kinematics(m, np.zeros(0))
    np.testing.assert_allclose(kin.R_WB[-1], _Rz(y) @ _Ry(p) @ _Rx(r), atol=1e-15)
    np.testing.assert_array_equal(kin.p_WB[-1], [1, -2, 3.5])


def test_axis_default_is_x_and_axes_are_normalized():
    m = parse_urdf(_robot(_joint(inner='<origin rpy="0 0 0.5"/>')))              # no <axis>: x
    np.testing.assert_array_equal(m.axis[-1], [1, 0, 0])
    kin = lw.kinematics(m, [0.8])
    np.testing.assert_allclose(kin.R_WB[-1], _Rz(0.5) @ _Rx(0.8), atol=1e-15)
    m2 = parse_urdf(_robot(_joint(type="prismatic", inner='<axis xyz="0 3 -4"/>')))
    np.testing.assert_allclose(m2.axis[-1], [0, 0.6, -0.8], atol=1e-16)
    np.testing.assert_allclose(lw.kinematics(m2, [2.0]).p_WB[-1], [0, 1.2, -1.6], atol=1e-15)


def test_limits_mapping():
    lim = '<limit lower="-0.5" upper="1.25" effort="1" velocity="1"/>'
    m = parse_urdf(_robot(_joint(name="r", inner=lim), _joint(name="p", type="prismatic", child="c", inner=lim),
                          _joint(name="c", type="continuous", parent="c", child="d", inner=lim),
                          _joint(name="n", parent="d", child="e"),                       # no <limit>
                          _joint(name="z", parent="e", child="f", inner='<limit effort="1" velocity="1"/>'),
                          links="abcdef"))
    np.testing.assert_array_equal(m.q_limits, [[-0.5, 1.25], [-0.5, 1.25], [-np.inf, np.inf],
                                               [-np.inf, np.inf], [0, 0]])           # spec: lower/upper default 0


def test_bodies_in_depth_first_document_order():
    m = load_urdf(DATA / "branchy.urdf")        # joints and links deliberately listed out of order
    assert m.names == ("ground", "base", "pedestal", "hub", "arm_b1", "arm_b2", "tip_b",
                       "arm_a1", "arm_a2", "flange_a", "tool_a")
    assert m.q_names == ("j_hub", "j_b1", "j_b2", "j_a1", "j_a2")
    assert [m.names[p] for p in m.parent[1:]] == ["ground", "base", "pedestal", "hub", "arm_b1", "arm_b2",
                                                   "hub", "arm_a1", "arm_a2", "flange_a"]


def test_path_string_bytes_and_text_give_the_same_model():
    path = DATA / "branchy.urdf"
    models = [load_urdf(path), load_urdf(str(path)), load_urdf(path.read_bytes()),
              load_urdf(path.read_text()), parse_urdf(path.read_text()),
              load_urdf("\ufeff\n  " + path.read_text().split("?>", 1)[1])]        # BOM, no declaration
    for m in models[1:]:
        assert m.names == models[0].names and m.q_names == models[0].q_names
        for f in ("axis", "R_PJ", "p_PJ", "q_limits"):
            np.testing.assert_array_equal(getattr(m, f), getattr(models[0], f))


def test_root_option_loads_a_subtree():
    full = load_urdf(DATA / "branchy.urdf")
    sub = load_urdf(DATA / "branchy.urdf", root="hub")
    assert sub.names == ("ground", "hub", "arm_b1", "arm_b2", "tip_b", "arm_a1", "arm_a2", "flange_a", "tool_a")
    assert sub.q_names == ("j_b1", "j_b2", "j_a1", "j_a2")
    q = np.random.default_rng(1).normal(size=(4, full.nq))
    kf = lw.kinematics(full, q)
    ks = lw.kinematics(sub, q[:, 1:])                     # same joint values, hub now at the identity
    T_hub = kf.T_WB[:, full.body_index("hub")]
    for name in sub.names[1:]:
        T_rel = np.linalg.inv(T_hub) @ kf.T_WB[:, full.body_index(name)]
        np.testing.assert_allclose(ks.T_WB[:, sub.body_index(name)], T_rel, atol=1e-14)


def test_root_link_named_ground_is_the_ground():
    m = parse_urdf(_robot(_joint(parent="ground"), links=("ground", "b")))
    assert m.names == ("ground", "b") and m.parent == (-1, 0)


def test_mimic_joints_are_refused_by_name_unless_independent():
    text = _robot(_joint(name="j1"), _joint(name="j2", parent="b", child="c", inner='<mimic joint="j1"/>'),
                  _joint(name="j3", parent="b", child="d", inner='<mimic joint="j1" multiplier="-1"/>'),
                  links="abcd")
    with pytest.raises(lw.ModelError, match=r"mimic joints are not supported: 'j2' \(mimics 'j1'.*'j3'.*"
                                            r"mimic='independent'"):
        parse_urdf(text)
    assert parse_urdf(text, mimic="independent").q_names == ("j1", "j2", "j3")
    with pytest.raises(lw.ModelError, match="mimic must be one of"):
        parse_urdf(text, mimic="couple")


def test_real_robot_mimic_joints_are_named():
    with pytest.raises(lw.ModelError, match=r"panda\.urdf: mimic joints are not supported: 'panda_finger_joint2' "
                                            r"\(mimics 'panda_finger_joint1'"):
        load_urdf(_erd_robots_dir() / ROBOTS["panda"][0])


@pytest.mark.slow
def test_deep_chain_needs_no_recursion():
    n = 2000
    links = [f"l{k}" for k in range(n + 1)]
    joints = [_joint(name=f"j{k}", parent=f"l{k}", child=f"l{k + 1}", inner='<origin xyz="0.001 0 0"/>')
              for k in reversed(range(n))]
    m = parse_urdf(_robot(*joints, links=links))
    assert m.n_bodies == n + 2 and m.q_names[0] == "j0" and m.q_names[-1] == f"j{n - 1}"


def test_predefined_xml_entities_and_character_references_are_fine():
    m = parse_urdf(_robot(_joint(child="b&amp;c"), links=("a", "b&amp;c")).replace("&amp;c\"/>", "&#38;c\"/>", 1))
    assert m.names == ("ground", "a", "b&c")


# --------------------------------------------------------------------------- hostile input
@pytest.mark.parametrize("fname", ["billion_laughs.urdf", "external_entity.urdf", "external_dtd.urdf"])
def test_hostile_doctype_rejected_quickly(fname):
    t0 = time.perf_counter()
    with pytest.raises(lw.ModelError, match=re.escape(f"{fname}, line 2: <!DOCTYPE> declaration refused")) as e:
        load_urdf(DATA / fname)
    assert time.perf_counter() - t0 < 5.0                    # guards against expansion / fetching hangs
    assert "root:" not in str(e.value)                       # nothing of /etc/passwd leaks into the message


def test_inline_bomb_string_rejected_quickly():
    bomb = ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "' + "x" * 1000 + '">'
            + "".join(f'<!ENTITY a{k + 1} "' + f"&a{k};" * 50 + '">' for k in range(12)).replace("&a0;", "&a;")
            + ']><robot name="&a12;"><link name="b"/></robot>')
    t0 = time.perf_counter()
    with pytest.raises(lw.ModelError, match="DOCTYPE"):
        parse_urdf(bomb)
    assert time.perf_counter() - t0 < 5.0


def test_undeclared_entity_is_malformed_not_resolved():
    with pytest.raises(lw.ModelError, match=r"<string>, line 1, column \d+: malformed XML: undefined entity"):
        parse_urdf('<robot name="r"><link name="&secret;"/></robot>')


def test_closed_loop_points_to_the_loop_api():
    with pytest.raises(lw.ModelError, match=r"closed_loop\.urdf, line 20, <joint name=\"j_coupler_b\">: link "
                                            r"'coupler' is the child of two joints, 'j_coupler_a' .* closes a loop"
                                            r".*closed-loop API"):
        load_urdf(DATA / "closed_loop.urdf")


L = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
MALFORMED = [
    # (document, regex the message must match after "bad.urdf, line N, ")
    ('<robot name="r"><link name="a"></robot>', r"column \d+: malformed XML: mismatched tag"),
    ("", r"empty document"),
    ('<model name="r"><link name="a"/></model>', r"<model name=\"r\">: the root element must be <robot>"),
    ('<robot name="r"/>', r"no <link> elements"),
    ('<robot name="r"><link/></robot>', r"<link>: missing attribute 'name'"),
    (_robot('<joint name="j"><parent link="a"/><child link="b"/></joint>'),
     r"<joint name=\"j\">: missing attribute 'type'"),
    (_robot('<joint type="fixed"><parent link="a"/><child link="b"/></joint>'), r"<joint>: missing attribute 'name'"),
    (_robot(_joint(type="hinge")), r"<joint name=\"j\">: unknown joint type 'hinge'"),
    (_robot(_joint(name="free", type="floating")), r"<joint name=\"free\">: unsupported joint type 'floating'"),
    (_robot(_joint(name="pl", type="planar")), r"<joint name=\"pl\">: unsupported joint type 'planar'"),
    (_robot(_joint(child="nowhere")), r"<joint name=\"j\"> <child>: child link 'nowhere' does not exist"),
    (_robot(_joint(parent="nowhere")), r"<joint name=\"j\"> <parent>: parent link 'nowhere' does not exist"),
    (_robot('<joint name="j" type="fixed"><child link="b"/></joint>'), r"<joint name=\"j\">: missing <parent>"),
    (_robot('<joint name="j" type="fixed"><parent/><child link="b"/></joint>'),
     r"<joint name=\"j\"> <parent>: missing attribute 'link'"),
    (_robot(_joint(inner='<axis xyz="0 0 0"/>' + L)), r"<joint name=\"j\"> <axis>: joint axis .* is zero"),
    (_robot(_joint(inner='<origin xyz="1 2"/>')), r"<joint name=\"j\"> <origin>: attribute xyz='1 2' must be 3 "
                                                  r"numbers"),
    (_robot(_joint(inner="<origin xyz=\"__import__('os').system('true') 0 0\"/>")),
     r"<origin>: attribute xyz=.*__import__.* must be 3 numbers"),
    (_robot(_joint(inner='<origin rpy="nan 0 0"/>')), r"<origin>: attribute rpy='nan 0 0' has non-finite values"),
    (_robot(_joint(inner='<limit lower="1" upper="-1" effort="1" velocity="1"/>')),
     r"<joint name=\"j\"> <limit>: lower limit 1.0 is above upper limit -1.0"),
    (_robot(_joint(inner='<limit lower="low" upper="1" effort="1" velocity="1"/>')),
     r"<limit>: attribute lower='low' is not a number"),
    (_robot(_joint(inner='<origin/><origin xyz="1 0 0"/>')), r"<joint name=\"j\"> <origin>: more than one <origin>"),
    (_robot(_joint(), _joint(name="j", parent="b", child="c"), links="abc"), r"duplicate joint name 'j'"),
    ('<robot name="r"><link name="a"/><link name="a"/></robot>', r"<link name=\"a\">: duplicate link name 'a'"),
    (_robot(links="ab"), r"<robot name=\"t\">: several root links .*\['a', 'b'\].*root=<link>"),
    (_robot(_joint(child="a")), r"<joint name=\"j\">: joint connects link 'a' to itself"),
    (_robot(_joint(name="j1", parent="b", child="c"), _joint(name="j2", parent="c", child="b"), links="abc"),
     r"the joints form a cycle through links \['b', 'c'\]"),
    (_robot(_joint(parent="a", child="ground"), links=("a", "ground")), r"a link named 'ground' that is not the "
                                                                        r"root"),
    ('<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:property name="l" value="1"/>'
     '<link name="a"/></robot>', r"<xacro:property name=\"l\">: this is a xacro file"),
]


@pytest.mark.parametrize("text, pattern", MALFORMED, ids=[f"bad{k}" for k in range(len(MALFORMED))])
def test_malformed_files_give_clear_errors(tmp_path, text, pattern):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(lw.ModelError) as e:
        load_urdf(path)
    msg = str(e.value)
    assert msg.startswith(str(path)), msg                         # names the file …
    assert re.search(pattern, msg), msg                           # … the element and the problem


def test_root_option_errors():
    with pytest.raises(lw.ModelError, match=r"root='nope' is not a link of this robot"):
        load_urdf(DATA / "branchy.urdf", root="nope")


def test_unreadable_path_and_wrong_type():
    with pytest.raises(lw.ModelError, match=r"cannot read URDF file '.*no_such\.urdf'"):
        load_urdf(DATA / "no_such.urdf")
    with pytest.raises(lw.ModelError, match="file path or URDF text"):
        load_urdf(42)
