"""URDF mimic joints kept as coupled coordinates (``load_urdf(..., mimic="coupled")``, ``ModelBuilder.add_body(...,
mimic=(m, o))``): the joint has no coordinate of its own, its value is m·q[k] + o, its rates m·q̇[k], m·q̈[k].

Independent routes: the same tree with every coupled joint given its own coordinate (the "independent" twin)
fed m·q + o, m·q̇, m·q̈ by hand through a coupling matrix E built from the spec (or the URDF text, read here
with ElementTree); central differences for the Jacobian; Pinocchio's own mimic joints.
"""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import linkwork as lw
from linkwork.cli import main
from linkwork.errors import InputError, ModelError
from linkwork.so3 import rpy_to_R

from helpers import assert_bodies_match_pinocchio, assert_symbolic_recursion_gives_the_numbers, erd_robots_dir

TOL = 1e-12
FIELDS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")
PANDA = erd_robots_dir() / "panda_description/urdf/panda.urdf"


# ------------------------------------------------------------------------------ the twins and E
def _spec(n, seed, coupled_helical=True, helical=True):
    """n random bodies (name, parent, type, xyz, rpy, axis, post, mimic) — mimic (ref body, m, o) or None."""
    rng = np.random.default_rng(seed)
    out, moving = [], []
    for i in range(n):
        jt = ["R", "R", "P", "H" if helical else "R", "fixed"][rng.integers(5)] if i else "R"
        post = (rng.normal(size=3), rng.uniform(-3, 3, 3)) if rng.random() < 0.3 else None
        mimic = None
        if jt != "fixed" and moving and rng.random() < 0.5 and (coupled_helical or jt != "H"):
            mimic = (moving[rng.integers(len(moving))], float(rng.choice([-1, 1]) * rng.uniform(0.3, 2.5)),
                     float(rng.uniform(-1, 1)))
        if jt != "fixed" and mimic is None:
            moving.append(f"b{i}")
        out.append((f"b{i}", "ground" if i == 0 else f"b{rng.integers(i)}", jt, rng.normal(size=3),
                    rng.uniform(-3, 3, 3), rng.normal(size=3), post, mimic))
    assert any(s[-1] for s in out), "the spec has no coupled joint"
    return out


def _twins(spec):
    """(the coupled model, its independent twin: every joint its own coordinate, named like its body)."""
    a, b = lw.ModelBuilder(), lw.ModelBuilder()
    for name, parent, jt, xyz, rpy, axis, post, mimic in spec:
        kw = dict(xyz=xyz, rpy=rpy)
        if post is not None:
            kw.update(post_xyz=post[0], post_R=rpy_to_R(post[1]))
        if jt != "fixed":
            kw.update(axis=axis, pitch=0.3 if jt == "H" else None)
        b.add_body(name, parent, jt, q_name=None if jt == "fixed" else name, **kw)
        if mimic is not None:
            a.add_body(name, parent, jt, q_name=mimic[0], mimic=mimic[1:], **kw)
        else:
            a.add_body(name, parent, jt, q_name=None if jt == "fixed" else name, **kw)
    for m in (a, b):
        m.add_frame("tip", spec[-1][0], xyz=(0.2, -0.1, 0.3), rpy=(0.1, 0.2, 0.3))
    return a.build(), b.build()


def _coupling(coupled, indep, links):
    """(E (nq_indep, nq_coupled), o (nq_indep,)) from ``links`` {joint: (reference, m, o)}: q_indep = E q + o."""
    E, o = np.zeros((indep.nq, coupled.nq)), np.zeros(indep.nq)
    for name in indep.q_names:
        ref, m, off = links.get(name, (name, 1.0, 0.0))
        E[indep.q_position(name), coupled.q_position(ref)] = m
        o[indep.q_position(name)] = off
    return E, o


def _spec_links(spec):
    return {s[0]: s[-1] for s in spec if s[-1] is not None}


def _assert_same_motion(kc, ki, what=""):
    for f in FIELDS:
        err = np.abs(getattr(kc, f) - getattr(ki, f)).max()
        assert err < TOL, (what, f, err)


SPECS = [_spec(5, 1), _spec(9, 4), _spec(12, 7)]


# ------------------------------------------------------------------------------ (1) the Panda
def _urdf_mimics(text):
    """{mimic joint: (reference, multiplier, offset)} read from the URDF text here (not by linkwork)."""
    out = {}
    for j in ET.fromstring(text).iter("joint"):
        mm = j.find("mimic")
        if mm is not None:
            out[j.get("name")] = (mm.get("joint"), float(mm.get("multiplier", 1)), float(mm.get("offset", 0)))
    return out


@pytest.mark.parametrize("multiplier,offset", [(None, None), (-0.7, 0.013)])
def test_the_panda_coupled_moves_like_the_independent_model_fed_by_hand(multiplier, offset):
    text = PANDA.read_text()
    if multiplier is not None:                                # the file's coupling is 1·q + 0: also try another
        text = text.replace('<mimic joint="panda_finger_joint1"/>',
                            f'<mimic joint="panda_finger_joint1" multiplier="{multiplier}" offset="{offset}"/>')
    links = _urdf_mimics(text)
    assert set(links) == {"panda_finger_joint2"} and (multiplier is None or links["panda_finger_joint2"][1] == -0.7)
    c, i = lw.load_urdf(text, mimic="coupled"), lw.load_urdf(text, mimic="independent")
    assert c.nq == 8 and i.nq == 9 and "panda_finger_joint2" not in c.q_names
    assert [c.names[b] for b in c.coupled] == ["panda_rightfinger"]
    E, o = _coupling(c, i, links)
    q, qd, qdd = lw.testing.random_state(c, (4,), seed=3)
    _assert_same_motion(lw.kinematics(c, q, qd, qdd, engine="numpy"),
                        lw.kinematics(i, q @ E.T + o, qd @ E.T, qdd @ E.T, engine="numpy"))


# ------------------------------------------------------------------------------ (2) random trees, every engine
@pytest.mark.parametrize("spec", SPECS)
def test_a_coupled_tree_moves_like_its_independent_twin_fed_by_hand(spec):
    c, i = _twins(spec)
    assert c.nq < i.nq and c.coupled
    E, o = _coupling(c, i, _spec_links(spec))
    q, qd, qdd = lw.testing.random_state(c, (6,), seed=5, scale=1.5)
    kc, ki = lw.kinematics(c, q, qd, qdd, engine="numpy"), lw.kinematics(i, q @ E.T + o, qd @ E.T, qdd @ E.T,
                                                                         engine="numpy")
    _assert_same_motion(kc, ki)
    for f in ("R_WF", "p_WF", "w_WF_F", "v_WF_F", "alpha_WF_F", "a_WF_F"):
        assert np.abs(getattr(kc["tip"], f) - getattr(ki["tip"], f)).max() < TOL, f


def test_the_symbolic_recursion_gives_the_numbers():
    assert_symbolic_recursion_gives_the_numbers(_twins(SPECS[0])[0], seed=2)


def _engine_case():
    c, i = _twins(SPECS[1])
    q, qd, qdd = lw.testing.random_state(c, (5,), seed=8)
    return c, i, (q, qd, qdd), _coupling(c, i, _spec_links(SPECS[1]))


def test_the_generic_kernel_equals_the_twin():
    c, i, (q, qd, qdd), (E, o) = _engine_case()
    _assert_same_motion(lw.kinematics(c, q, qd, qdd, engine="generic"),
                        lw.kinematics(i, q @ E.T + o, qd @ E.T, qdd @ E.T, engine="numpy"), "generic")
    for frame in ("world", "body"):
        Jg = lw.jacobian(c, q, point="tip", frame=frame, engine="generic")
        Ji = lw.jacobian(i, q @ E.T + o, point="tip", frame=frame, engine="numpy")
        assert np.abs(Jg - Ji @ E).max() < TOL, frame


def test_the_generated_kernel_equals_the_twin():
    c, i, (q, qd, qdd), (E, o) = _engine_case()
    _assert_same_motion(lw.compile_kinematics(c)(q, qd, qdd),
                        lw.kinematics(i, q @ E.T + o, qd @ E.T, qdd @ E.T, engine="numpy"), "generated")


def test_the_codegen_numpy_function_equals_the_twin():
    from linkwork.codegen import derive
    c, i, (q, qd, qdd), (E, o) = _engine_case()
    b = c.names[-1]
    d = derive(c, ("R", "p", "w", "v", "alpha", "a", "J"), body=b)
    ki = lw.kinematics(i, q @ E.T + o, qd @ E.T, qdd @ E.T, engine="numpy")
    pk = lw.point_kinematics(ki, i.n_bodies - 1, np.zeros(3))
    n = i.n_bodies - 1
    ref = dict(R=ki.R_WB[:, n], p=ki.p_WB[:, n], w=ki.w_WB_W[:, n], v=pk.v, alpha=ki.alpha_WB_W[:, n], a=pk.a,
               J=lw.jacobian(i, q @ E.T + o, body=b, engine="numpy") @ E)
    for name, got in zip(d.outputs, d.to_function("numpy")(q, qd, qdd)):
        assert np.abs(got - ref[name]).max() < 1e-11, name


# ------------------------------------------------------------------------------ (3) the Jacobian
@pytest.mark.parametrize("spec", SPECS)
def test_the_coupled_jacobian_is_the_twins_times_E_and_the_derivative(spec):
    c, i = _twins(spec)
    E, o = _coupling(c, i, _spec_links(spec))
    q = lw.testing.random_state(c, (), seed=4)[0]
    J = lw.jacobian(c, q, point="tip", engine="numpy")
    assert np.abs(J - lw.jacobian(i, q @ E.T + o, point="tip", engine="numpy") @ E).max() < TOL
    h = 1e-6                                                  # linear rows: central differences of p
    for k in range(c.nq):
        dq = np.zeros(c.nq)
        dq[k] = h
        dp = (lw.kinematics(c, q + dq)["tip"].p_WF - lw.kinematics(c, q - dq)["tip"].p_WF) / (2 * h)
        assert np.abs(J[:3, k] - dp).max() < 1e-7 * max(1.0, np.abs(dp).max()), k


# ------------------------------------------------------------------------------ (4) Pinocchio
def test_pinocchio_mimic_joints_agree_body_by_body():
    from linkwork.interop import to_pinocchio
    c, _ = _twins(SPECS[2])
    helical = [c.names[b] for b in c.coupled if c.joint_type[b] == "H"]
    assert helical                                            # Pinocchio's mimic joint takes no helical joint
    with pytest.raises(ModelError, match="have coupled helical joints") as e:
        to_pinocchio(c)
    assert str(helical) in str(e.value)
    spec = _spec(12, 3, coupled_helical=False)
    c, _ = _twins(spec)
    assert "H" in c.joint_type and len(c.coupled) >= 2
    pm, _ = to_pinocchio(c)
    assert pm.nq == c.nq and sum(j.shortname() == "JointModelMimic" for j in pm.joints) == len(c.coupled)
    assert_bodies_match_pinocchio(c)


def test_pinocchios_own_urdf_mimic_reading_of_the_panda_agrees():
    import pinocchio as pin
    text = PANDA.read_text().replace('<mimic joint="panda_finger_joint1"/>',
                                     '<mimic joint="panda_finger_joint1" multiplier="-0.5" offset="0.01"/>')
    c = lw.load_urdf(text, mimic="coupled")
    pm = pin.buildModelFromXML(text, mimic=True)
    assert pm.nq == c.nq == 8
    q = lw.testing.random_state(c, (), seed=1)[0]
    qp = np.array([q[c.q_position(pm.names[j])] for j in range(1, pm.njoints) if pm.joints[j].nq])
    data = pm.createData()
    pin.framesForwardKinematics(pm, data, qp)
    kin = lw.kinematics(c, q)
    for link in ("panda_hand", "panda_leftfinger", "panda_rightfinger"):
        M = data.oMf[pm.getFrameId(link)]
        assert np.abs(M.translation - kin[link].p_WF).max() < 1e-12, link
        assert np.abs(M.rotation - kin[link].R_WF).max() < 1e-12, link


# ------------------------------------------------------------------------------ reduction and writers
def test_locking_the_reference_fixes_every_coupled_joint_and_merging_keeps_the_coupling():
    spec = SPECS[1]
    c, _ = _twins(spec)
    ref = next(s[-1][0] for s in spec if s[-1] is not None)
    r = lw.lock_joints(c, {ref: 0.4})
    assert ref not in r.q_names and r.nq == c.nq - 1
    q = lw.testing.random_state(r, (), seed=3)[0]
    full = np.insert(q, c.q_position(ref), 0.4)
    assert np.abs(lw.kinematics(r, q).p_WB - lw.kinematics(c, full).p_WB).max() < TOL
    coupled_to_ref = [c.names[b] for b in c.coupled if c.q_names[c.q_index[b]] == ref]
    assert coupled_to_ref and all(r.joint_type[r.body_index(n)] == "fixed" for n in coupled_to_ref)
    merged = lw.merge_fixed(c)
    assert len(merged.coupled) == len(c.coupled)
    q = lw.testing.random_state(c, (), seed=6)
    km, kc = lw.kinematics(merged, *q), lw.kinematics(c, *q)
    for n in c.names[1:]:                                     # removed bodies are frames of the merged model
        assert np.abs(km[n].a_WF_F - kc[n].a_WF_F).max() < TOL, n


def test_the_urdf_writer_writes_mimic_and_reads_back_coupled():
    from linkwork.io.urdf_writer import to_urdf
    c, _ = _twins(_spec(10, 2, helical=False))                # URDF has no helical joint
    assert len(c.coupled) >= 2
    text = to_urdf(c)
    back = lw.load_urdf(text, mimic="coupled")
    assert text.count("<mimic ") == len(c.coupled) and back.nq == c.nq
    q, qd, qdd = lw.testing.random_state(c, (3,), seed=2)
    perm = [c.q_position(n) for n in back.q_names]
    kc, kb = lw.kinematics(c, q, qd, qdd), lw.kinematics(back, q[:, perm], qd[:, perm], qdd[:, perm])
    for n in c.names[1:]:
        for f in ("R_WF", "p_WF", "v_WF_F", "a_WF_F"):
            assert np.abs(getattr(kc[n], f) - getattr(kb[n], f)).max() < 1e-12, (n, f)


def test_mjcf_loops_and_the_jacobian_family_refuse_coupled_joints_by_name():
    from linkwork.io.mjcf_writer import to_mjcf
    from linkwork.loops.errors import refuse_helical
    c = lw.load_urdf(PANDA, mimic="coupled")
    with pytest.raises(ModelError, match=r"to_mjcf: bodies \['panda_rightfinger'\] have coupled"):
        to_mjcf(c)
    with pytest.raises(ModelError, match="cannot take coupled .*'panda_rightfinger'"):
        refuse_helical(c, "the polynomial form")
    with pytest.raises(ModelError, match="coupled .*mimic"):
        lw.jacobian_dot(c, np.zeros(8), np.ones(8))
    from linkwork.io.mechfile.convert import mechanism_from_model
    with pytest.raises(ModelError, match="panda_rightfinger"):
        mechanism_from_model(c, name="panda")


# ------------------------------------------------------------------------------ (5) bad input
def _two_fingers(mimic1, mimic2=""):
    return f"""<robot name="r"><link name="base"/><link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="prismatic"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="base"/><child link="b"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/>{mimic1}</joint>
  <joint name="j3" type="revolute"><parent link="base"/><child link="c"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>{mimic2}</joint>
</robot>"""


def test_a_mimic_of_a_mimic_is_composed():
    text = _two_fingers('<mimic joint="j1" multiplier="2.0" offset="0.1"/>',
                        '<mimic joint="j2" multiplier="-3.0" offset="0.5"/>')
    c, i = lw.load_urdf(text, mimic="coupled"), lw.load_urdf(text, mimic="independent")
    assert c.q_names == ("j1",)
    E, o = _coupling(c, i, {"j2": ("j1", 2.0, 0.1), "j3": ("j1", -6.0, -3.0 * 0.1 + 0.5)})  # by hand
    q, qd, qdd = lw.testing.random_state(c, (4,), seed=1)
    _assert_same_motion(lw.kinematics(c, q, qd, qdd), lw.kinematics(i, q @ E.T + o, qd @ E.T, qdd @ E.T))


@pytest.mark.parametrize("m1,m2,words", [
    ('<mimic joint="nope"/>', "", r"mimics joint 'nope', which is not a joint"),
    ('<mimic joint="j3"/>', '<mimic joint="j2"/>', "mimic each other in a cycle"),
    ('<mimic joint="j1" multiplier="inf"/>', "", "multiplier='inf' is not finite"),
    ('<mimic joint="j1" offset="nan"/>', "", "offset='nan' is not finite"),
    ('<mimic joint="j3"/>', "", "comes after it in the tree's order"),
])
def test_bad_mimic_joints_are_model_errors(m1, m2, words):
    with pytest.raises(ModelError, match=words):
        lw.load_urdf(_two_fingers(m1, m2), mimic="coupled")
    with pytest.raises(ModelError, match="mimic must be one of"):
        lw.load_urdf(_two_fingers(m1, m2), mimic="coupl")


@pytest.mark.parametrize("kw,words", [
    (dict(q_name="nope", mimic=(1.0, 0.0)), "'nope' is none"),
    (dict(q_name="q1", mimic=(float("inf"), 0.0)), "non-finite"),
    (dict(q_name="q1", mimic=(1.0,)), "shape"),
    (dict(q_name="q1", mimic=(1.0, 0.0), limits=(0, 1)), "takes no limits"),
    (dict(q_name="q1", mimic=(1.0, 0.0), joint="fixed"), "single-DOF joint"),
])
def test_bad_builder_couplings_are_model_errors(kw, words):
    b = lw.ModelBuilder()
    b.add_body("a", joint="R")
    kw = {"joint": "R", **kw}
    with pytest.raises(ModelError, match=words):
        b.add_body("b", "a", **kw)
    assert b.build().n_bodies == 2                            # a refused body leaves no trace


def test_a_model_checks_its_coupling_rows():
    import dataclasses
    c = lw.load_urdf(PANDA, mimic="coupled")
    with pytest.raises(ModelError, match="non-finite"):
        dataclasses.replace(c, q_scale=np.full(c.n_bodies, np.nan))
    with pytest.raises(ModelError, match="shape"):
        dataclasses.replace(c, q_offset=np.zeros(3))
    bad = np.ones(c.n_bodies)
    bad[0] = 2.0                                              # the ground's joint is fixed
    with pytest.raises(ModelError, match="moving .*coupled.* joints only"):
        dataclasses.replace(c, q_scale=bad)
    assert not c.q_scale.flags.writeable and not c.q_offset.flags.writeable
    with pytest.raises(InputError):
        lw.kinematics(c, np.zeros(9))                         # 8 coordinates, not 9


# ------------------------------------------------------------------------------ (6) the CLI
def test_cli_analyze_the_panda_coupled(capsys):
    assert main(["analyze", str(PANDA), "--mimic", "coupled", "--q", "panda_finger_joint1=0.03",
                 "panda_joint2=0.3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    i = lw.load_urdf(PANDA, mimic="independent")
    q = np.zeros(i.nq)
    q[i.q_position("panda_joint2")] = 0.3
    q[i.q_position("panda_finger_joint1")] = q[i.q_position("panda_finger_joint2")] = 0.03   # 1·q + 0
    got = np.array([b["p"] for b in doc["bodies"]])
    np.testing.assert_allclose(got, lw.kinematics(i, q).p_WB[1:], atol=1e-12)
    assert main(["analyze", str(PANDA), "--mimic", "coupled", "--q", "panda_joint2=0.3"]) == 0
    out = capsys.readouterr().out
    assert "; 8 coordinates" in out.splitlines()[0] and "panda_finger_joint2" not in out
    assert main(["analyze", str(PANDA), "--mimic", "coupled", "--q", "panda_finger_joint2=0.01"]) == 2
    assert "panda_finger_joint2" in capsys.readouterr().err                  # not a coordinate there
