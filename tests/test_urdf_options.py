"""URDF reading options in Python and on the command line: ``rename`` (a link named like linkwork's body 0,
'ground', that is not the root) and ``mimic`` — ``--rename OLD=NEW`` and ``--mimic independent`` on every
command that reads a file, e.g. example-robot-data's Panda (finger joint 2 mimics 1)."""

import json

import numpy as np
import pytest

import linkwork as lw
from linkwork.cli import main
from helpers import erd_robots_dir

GROUNDED = ('<robot name="r"><link name="base"/><link name="ground"/><link name="tip"/>'
            '<joint name="j" type="revolute"><parent link="base"/><child link="ground"/><origin xyz="1 0 0"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
            '<joint name="k" type="fixed"><parent link="ground"/><child link="tip"/><origin xyz="0.5 0 0"/>'
            '</joint></robot>')


def test_rename_a_link_called_ground():
    with pytest.raises(lw.ModelError, match=r"rename=\{'ground': 'ground_link'\} \(CLI: --rename"):
        lw.parse_urdf(GROUNDED)
    m = lw.parse_urdf(GROUNDED, rename={"ground": "ground_link"})
    assert m.names == ("ground", "base", "ground_link", "tip") and m.parent == (-1, 0, 1, 2)
    kin = lw.kinematics(m, [np.pi / 2])
    np.testing.assert_allclose(kin["tip"].p_WF, [1.0, 0.5, 0.0], atol=1e-15)     # 1 along x, then 0.5 turned
    for bad, words in (({"grnd": "x"}, "did you mean 'ground'"), ({"ground": "tip"}, "used twice"),
                       ({"ground": "ground"}, "not a usable body name"), ("ground", "must map")):
        with pytest.raises(lw.ModelError, match=words):
            lw.parse_urdf(GROUNDED, rename=bad)


def test_cli_rename_and_its_errors(tmp_path, capsys):
    f = tmp_path / "grounded.urdf"
    f.write_text(GROUNDED)
    assert main(["analyze", str(f), "--q", "0.5"]) == 2
    assert "--rename ground=ground_link" in capsys.readouterr().err
    assert main(["analyze", str(f), "--q", "0.5", "--rename", "ground=ground_link", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [b["name"] for b in doc["bodies"]][-2:] == ["ground_link", "tip"]
    assert main(["analyze", str(f), "--q", "0.5", "--rename", "ground"]) == 2
    err = capsys.readouterr().err
    assert "expected OLD=NEW" in err and err.count("\n") == 1


def test_cli_mimic_independent_loads_the_panda(capsys):
    path = erd_robots_dir() / "panda_description/urdf/panda.urdf"
    assert main(["analyze", str(path), "--q", "panda_joint2=0.3"]) == 2
    err = capsys.readouterr().err
    assert "mimic joints are not supported" in err and "--mimic independent" in err and err.count("\n") == 1
    assert main(["analyze", str(path), "--q", "panda_joint2=0.3", "--mimic", "independent", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    m = lw.load_urdf(path, mimic="independent")
    q = np.zeros(m.nq)
    q[m.q_position("panda_joint2")] = 0.3
    want = lw.kinematics(m, q).p_WB
    got = np.array([b["p"] for b in doc["bodies"]])
    np.testing.assert_allclose(got, want[1:], atol=1e-12)


# ---------------------------------------------------------------- locking joints (lw.lock_joints, --lock)
@pytest.mark.parametrize("seed", range(4))
def test_a_locked_model_moves_like_the_full_one_with_those_values_and_zero_rates(seed):
    """Random trees (R, P, fixed, T_MB), a random subset of coordinates locked: poses, velocities and
    classical accelerations of every body equal the full model's at the locked values, rates zero — and
    merge_fixed folds the locked bodies into frames that move the same."""
    from linkwork.testing import random_state, random_tree

    m = random_tree(9, seed=seed)
    rng = np.random.default_rng(seed)
    names = list(rng.choice(m.q_names, size=max(1, m.nq // 3), replace=False))
    fixed = {n: float(rng.uniform(-2, 2)) for n in names}
    r = lw.lock_joints(m, fixed)
    assert r.q_names == tuple(n for n in m.q_names if n not in fixed) and r.names == m.names
    q, qd, qdd = random_state(r, (3,), seed=seed)
    full = [np.zeros((3, m.nq)) for _ in range(3)]
    for j, n in enumerate(r.q_names):
        for f, x in zip(full, (q, qd, qdd)):
            f[:, m.q_position(n)] = x[:, j]
    for n, v in fixed.items():
        full[0][:, m.q_position(n)] = v
    got, want = lw.kinematics(r, q, qd, qdd), lw.kinematics(m, *full)
    for f in ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"):
        np.testing.assert_allclose(getattr(got, f), getattr(want, f), atol=1e-12, err_msg=f)
    np.testing.assert_array_equal(r.q_limits, np.asarray(m.q_limits)[[m.q_position(n) for n in r.q_names]])
    merged = lw.merge_fixed(r)
    moved = lw.kinematics(merged, q, qd, qdd)
    for n in fixed:
        body = m.names[m.q_index.index(m.q_position(n))]
        np.testing.assert_allclose(moved[body].p_WF, want.p_WB[:, m.body_index(body)], atol=1e-12)


def test_lock_joints_refuses_what_it_cannot_lock():
    m = lw.mechanisms.planar_3r()
    for bad, words in (({"theta7": 1.0}, "did you mean"), ({"theta1": float("nan")}, "finite number"),
                       ({"theta1": "1"}, "finite number"), (["theta1"], "must map"), ({"theta1": True}, "finite")):
        with pytest.raises(lw.ModelError, match=words):
            lw.lock_joints(m, bad)
    assert lw.lock_joints(m, {}) is m


def test_locked_panda_equals_pinocchios_reduced_model():
    """example-robot-data's Panda with joint 4 and both fingers locked: our poses of every link against
    Pinocchio's buildReducedModel of the same URDF (an independent implementation)."""
    import pinocchio as pin

    path = erd_robots_dir() / "panda_description/urdf/panda.urdf"
    fixed = {"panda_joint4": -1.5, "panda_finger_joint1": 0.02, "panda_finger_joint2": 0.03}
    ours = lw.lock_joints(lw.load_urdf(path, mimic="independent"), fixed)
    pm = pin.buildModelFromUrdf(str(path))
    qref = pin.neutral(pm)
    for n, v in fixed.items():
        qref[pm.joints[pm.getJointId(n)].idx_q] = v
    red = pin.buildReducedModel(pm, [pm.getJointId(n) for n in fixed], qref)
    data = red.createData()
    for q in np.random.default_rng(5).uniform(-1, 1, (3, ours.nq)):
        qp = np.array([q[ours.q_position(red.names[j])] for j in range(1, red.njoints)])
        pin.framesForwardKinematics(red, data, qp)
        kin = lw.kinematics(ours, q)
        for b in ("panda_link5", "panda_link7", "panda_hand", "panda_leftfinger", "panda_rightfinger"):
            M = data.oMf[red.getFrameId(b)]
            np.testing.assert_allclose(kin.p_WB[ours.body_index(b)], M.translation, atol=1e-12, err_msg=b)
            np.testing.assert_allclose(kin.R_WB[ours.body_index(b)], M.rotation, atol=1e-12, err_msg=b)


def test_load_urdf_lock_is_lock_joints_and_names_the_file():
    path = erd_robots_dir() / "panda_description/urdf/panda.urdf"
    fixed = {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}
    direct = lw.load_urdf(path, mimic="independent", lock=fixed)
    after = lw.lock_joints(lw.load_urdf(path, mimic="independent"), fixed)
    assert direct.q_names == after.q_names and len(direct.q_names) == 7
    q = np.random.default_rng(1).uniform(-1, 1, 7)
    np.testing.assert_array_equal(lw.kinematics(direct, q).p_WB, lw.kinematics(after, q).p_WB)
    with pytest.raises(lw.ModelError, match=r"panda\.urdf: no joint coordinate named 'panda_finger_joint'; did you mean"):
        lw.load_urdf(path, mimic="independent", lock={"panda_finger_joint": 0.0})


def test_cli_lock_fixes_the_fingers_of_the_panda(capsys):
    path = erd_robots_dir() / "panda_description/urdf/panda.urdf"
    argv = ["analyze", str(path), "--mimic", "independent", "--qd", "panda_joint1=1", "--json"]
    fingers = ["panda_finger_joint1=0.02", "panda_finger_joint2=0.02"]
    assert main(argv + ["--q", "panda_joint2=0.3", "--lock", *fingers]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["mechanism"]["coordinates"] == [f"panda_joint{k}" for k in range(1, 8)]
    assert main(argv + ["--q", "panda_joint2=0.3", *fingers]) == 0       # the same values as coordinates
    full = json.loads(capsys.readouterr().out)
    for a, b in zip(doc["bodies"], full["bodies"]):
        assert a["name"] == b["name"]
        np.testing.assert_allclose(a["p"], b["p"], atol=1e-12)
        np.testing.assert_allclose(a["v"], b["v"], atol=1e-12)
    assert main(argv + ["--q", "panda_joint2=0.3", "--lock", "panda_finger_joint3=0"]) == 2
    err = capsys.readouterr().err
    assert "--lock: unknown name 'panda_finger_joint3'; did you mean" in err and err.count("\n") == 1
    assert main(["analyze", "four_bar", "--q", "0", "0", "0", "--lock", "theta2=1"]) == 2
    assert "mechanism file" in capsys.readouterr().err
