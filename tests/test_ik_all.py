"""Every inverse-kinematics solution (``lw.inverse_kinematics(..., all_solutions=True)``) as a loop closure.

Oracles: the forward kinematics (every solution reproduces the target to 1e-10 of the length scale;
the closure mechanism closes at the q a target was made from), the PUMA 560's closed-form inverse
kinematics (tests/helpers.py ``puma560_ik``, written from its DH table alone: 8 solutions), the known
count of a general 6R arm (16 complex solutions, so at most 16 real), and the same arm in millimetres.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import linkwork as lw
from linkwork.errors import ConvergenceError, InputError, ModelError
from linkwork.loops.ik_closure import (TARGET_COORDS, IKSolutions, all_ik_solutions, closure_cut, ik_mechanism,
                                       rotation_xyz, target_values)
from linkwork.loops.polynomial import polynomial_system
from linkwork.model import ModelBuilder
from linkwork.testing import random_rotation

from helpers import puma560_ik


def random_arm(seed: int, joints: str = "RRRRRR", tool: bool = False):
    """A random serial arm: joint k of type joints[k] at a random placement (offsets ~ 0.4), random axis,
    random post placements; with ``tool`` a fixed body and a named frame with an offset at the end."""
    rng = np.random.default_rng(seed)
    b = ModelBuilder()
    parent = "ground"
    for k, jt in enumerate(joints):
        kw = dict(post_R=random_rotation(rng), post_xyz=rng.normal(scale=0.2, size=3)) if k % 2 else {}
        parent = b.add_body(f"l{k + 1}", parent, jt, xyz=rng.normal(scale=0.4, size=3), R=random_rotation(rng),
                            axis=rng.normal(size=3), q_name=f"j{k + 1}", **kw)
    if tool:
        parent = b.add_body("flange", parent, "fixed", xyz=(0.05, 0.0, 0.1), R=random_rotation(rng))
        b.add_frame("tcp", parent, xyz=(0.0, 0.02, 0.12), rpy=(0.3, -0.2, 0.5))
    return b.build()


def random_dh_arm(seed: int):
    """A general 6R arm from a random standard DH table (a, α, d random): every 6R arm has such a table
    (with a base and a tool placement), and this one's sparse constants keep the polynomial closure's
    derivation at ~15 s instead of ~150 s for arbitrary placements.  Generic: 16 complex solutions."""
    rng = np.random.default_rng(seed)
    return lw.from_dh([dict(a=float(rng.uniform(0.1, 0.5)), alpha=float(rng.uniform(-2.5, 2.5)),
                            d=float(rng.uniform(-0.3, 0.3))) for _ in range(6)])


def _wrapped(q):
    return np.pi - np.mod(np.pi - np.asarray(q, float), 2 * np.pi)


def _angle_rows(model):
    return [model.q_index[i] for i in range(1, model.n_bodies) if model.joint_type[i] == "R"]


def _same_q(model, a, b, tol):
    """max difference of two joint vectors, revolute ones modulo 2π."""
    d = np.asarray(a, float) - np.asarray(b, float)
    r = _angle_rows(model)
    d[..., r] = _wrapped(d[..., r])
    return np.abs(d).max(-1) <= tol


def _pose(model, frame, q):
    f = lw.kinematics(model, q)[frame]
    return f.R, f.p


# --------------------------------------------------------------------------- the closure mechanism
def test_target_values_encode_the_rotation_on_both_branches_and_at_gimbal_lock():
    rng = np.random.default_rng(3)
    Rs = [random_rotation(rng) for _ in range(20)] + [rotation_xyz(0.4, np.pi / 2, -0.3),
                                                      rotation_xyz(-1.0, -np.pi / 2, 2.0), np.eye(3)]
    for R in Rs:
        p = rng.normal(size=3)
        v = target_values(R, p)
        assert list(v) == list(TARGET_COORDS)
        assert np.abs(rotation_xyz(v["target_rx"], v["target_ry"], v["target_rz"]) - R).max() < 1e-12
        assert np.allclose([v[k] for k in TARGET_COORDS[:3]], p, atol=0)
    with pytest.raises(InputError):
        target_values(np.eye(3)[None], np.zeros(3))


@pytest.mark.parametrize("make,frame", [(lw.mechanisms.puma560, "link6"), (lambda: random_arm(1), "l6"),
                                        (lambda: random_arm(2), "l6"),
                                        (lambda: random_arm(4, "RPRRPR", tool=True), "tcp")],
                         ids=["puma560", "6R-1", "6R-2", "RPRRPR+tool"])
@pytest.mark.parametrize("cut", ["weld", "joint"])
def test_the_closure_closes_at_the_q_a_target_came_from(make, frame, cut):
    m = make()
    mech = ik_mechanism(m, frame, cut=cut)
    lm = mech.compile()
    assert lm.tree.nq == m.nq + 6 - (cut == "joint") and set(lm.actuated_names) == set(TARGET_COORDS)
    assert lm.n_constraints == (6 if cut == "weld" else 5)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = rng.uniform(-1.5, 1.5, m.nq)
        R, p = _pose(m, frame, q)
        sol = lw.solve(mech, target_values(R, p), guess=dict(zip(m.q_names, q + 0.03)))
        q_back = np.array([float(sol.q[n]) for n in m.q_names])
        assert np.abs(q_back - q).max() < 1e-9
        R2, p2 = _pose(m, frame, q_back)
        assert np.abs(R2 - R).max() < 1e-10 and np.abs(p2 - p).max() < 1e-10
        assert np.abs(sol.pose("target")[1] - p).max() < 1e-10     # the target body G sits at the pose


@pytest.mark.parametrize("make,frame,cut", [
    pytest.param(lw.mechanisms.puma560, "link6", "joint", marks=pytest.mark.slow),
    pytest.param(lw.mechanisms.puma560, "link6", "weld", marks=pytest.mark.slow),
    pytest.param(lambda: random_dh_arm(5), "link6", "joint", marks=pytest.mark.slow),
    pytest.param(lambda: random_dh_arm(5), "link6", "weld", marks=pytest.mark.slow)],
    ids=["puma560-joint", "puma560-weld", "6R-joint", "6R-weld"])
def test_polynomial_closure_has_12_or_10_unknowns_and_vanishes_at_cos_sin_q(make, frame, cut):
    m = make()
    mech = ik_mechanism(m, frame, cut=cut)
    lm = mech.compile()
    ps = polynomial_system(lm)
    arm = m.q_names if cut == "weld" else m.q_names[:-1]          # "joint": the last joint is the cut
    assert [str(v) for v in ps.variables] == [f"{c}_{n}" for n in arm for c in "cs"]
    assert [str(p) for p in ps.parameters] == list(TARGET_COORDS)
    assert len(ps.equations) == (12 if cut == "weld" else 10)
    rng = np.random.default_rng(11)
    q = rng.uniform(-2, 2, m.nq)
    v = target_values(*_pose(m, frame, q))
    qt = np.array([q[m.q_names.index(n)] if n in m.q_names else v[n] for n in lm.q_names])
    x = ps.from_q(qt[None])
    k = len(arm)
    assert np.allclose(x[0], np.ravel(np.column_stack([np.cos(q[:k]), np.sin(q[:k])])))
    F, _ = ps.evaluate(x, [v[k] for k in TARGET_COORDS])
    assert np.abs(F).max() < 1e-12
    arm = np.array([n in m.q_names for n in lm.q_names])
    F_off, _ = ps.evaluate(ps.from_q((qt + 0.1 * arm)[None]), [v[k] for k in TARGET_COORDS])
    assert np.abs(F_off).max() > 1e-3                                      # and does not vanish elsewhere


def test_mechanism_errors_are_clear():
    with pytest.raises(InputError, match="tree Model"):
        ik_mechanism(lw.mechanisms.parallel.four_bar(4.0, 1.0, 3.0, 3.5), "C")
    with pytest.raises(ModelError, match="no frame"):
        ik_mechanism(lw.mechanisms.puma560(), "nope")
    with pytest.raises(InputError, match="numeric"):
        ik_mechanism(lw.mechanisms.planar_3r(), "tool")
    b = ModelBuilder()
    b.add_body("target", "ground", "R", q_name="a")
    with pytest.raises(InputError, match="reserves"):
        ik_mechanism(b.build(), "target")
    b = ModelBuilder()
    b.add_body("base", "ground", "fixed", xyz=(0, 0, 1))
    with pytest.raises(InputError, match="does not move"):
        ik_mechanism(b.build(), "base")


# --------------------------------------------------------------------------- every solution
def _puma_targets(n, seed):
    m = lw.mechanisms.puma560()
    rng = np.random.default_rng(seed)
    lo, hi = m.q_limits.T
    return m, rng.uniform(0.8 * lo, 0.8 * hi, (n, 6))


def test_puma_multistart_finds_the_8_closed_form_solutions_each_reproducing_the_pose():
    m, qs = _puma_targets(3, 21)
    for q in qs:
        R, p = _pose(m, "link6", q)
        sol = lw.inverse_kinematics(m, "link6", (R, p), all_solutions=True, method="multistart")
        assert isinstance(sol, IKSolutions) and not sol.complete and sol.report["method"] == "multistart"
        every = np.concatenate([sol.q, sol.outside_limits])
        assert every.shape == (8, 6) and sol.report["solutions"] == 8
        cf = puma560_ik(R, p)                                                  # the independent oracle
        for row in cf:
            assert np.sum(_same_q(m, every, row, 1e-8)) == 1
        fk_R, fk_p = _pose(m, "link6", every)
        assert np.abs(fk_p - p).max() < 1e-10 * sol.scale and np.abs(fk_R - R).max() < 1e-10
        assert np.any(_same_q(m, sol.q, q, 1e-8))                              # the q the pose came from
        lo, hi = m.q_limits.T
        assert np.all((sol.q >= lo) & (sol.q <= hi))
        assert np.all(np.any((sol.outside_limits < lo) | (sol.outside_limits > hi), axis=-1))
        assert sol.report["outside_limits"] == len(sol.outside_limits)
        assert sol.motion.p.shape == (len(sol.q), 3) and np.all(sol.position_error < 1e-10 * sol.scale)
        assert np.all(np.lexsort(np.round(sol.q, 9).T[::-1]) == np.arange(len(sol.q)))   # sorted


def test_the_other_orientation_branches_are_counted_not_returned():
    m, qs = _puma_targets(1, 5)
    R, p = _pose(m, "link6", qs[0])
    sol = lw.inverse_kinematics(m, "link6", (R, p), all_solutions=True, method="multistart")
    # the cut last joint's axis rows n1·k_C = n2·k_C = 0 hold for k_C = ±k_P: 2 closure solutions each
    assert sol.report["real"] == 16 and sol.report["other_orientation"] == 8 and sol.report["solutions"] == 8
    # the weld's x_F·y_G = y_F·z_G = z_F·x_G = 0 hold for 8 relative rotations (I, 3 half turns, 4 signed
    # cyclic permutations): 64 real closure solutions, of which 8 reach the pose — the closed-form ones
    modes = lw.assembly_modes(ik_mechanism(m, "link6", cut="weld"), target_values(R, p), method="multistart",
                              distinct="configuration", n_starts=400)
    assert len(modes) == 64
    q = np.stack([[float(s.q[n]) for n in m.q_names] for s in modes])
    fk_R, fk_p = _pose(m, "link6", q)
    reach = (np.abs(fk_p - p).max(-1) < 1e-9) & (np.abs(fk_R - R).max((-2, -1)) < 1e-9)
    assert reach.sum() == 8
    for row in puma560_ik(R, p):
        assert np.sum(_same_q(m, q[reach], row, 1e-8)) == 1


def test_an_arm_ending_in_a_prismatic_joint_uses_the_weld():
    m = random_arm(6, "RRRRRP", tool=True)
    assert closure_cut(m, "tcp") == "weld" and closure_cut(lw.mechanisms.puma560(), "link6") == "joint"
    with pytest.raises(InputError, match="revolute"):
        ik_mechanism(m, "tcp", cut="joint")
    q = np.random.default_rng(2).uniform(-1.5, 1.5, 6)
    R, p = _pose(m, "tcp", q)
    sol = lw.inverse_kinematics(m, "tcp", (R, p), all_solutions=True, method="multistart")
    assert np.any(_same_q(m, sol.q, q, 1e-8)) and sol.report["other_orientation"] > 0
    fk_R, fk_p = _pose(m, "tcp", sol.q)
    assert np.abs(fk_p - p).max() < 1e-10 * sol.scale and np.abs(fk_R - R).max() < 1e-10


def test_a_random_6r_gives_at_most_16_solutions_all_reproducing_the_pose():
    m = random_arm(8)
    q = np.random.default_rng(9).uniform(-2, 2, 6)
    R, p = _pose(m, "l6", q)
    sol = lw.inverse_kinematics(m, "l6", (R, p), all_solutions=True, method="multistart")
    assert 1 <= len(sol) <= 16 and len(sol.outside_limits) == 0            # no limits on this arm
    assert np.any(_same_q(m, sol.q, q, 1e-8))
    fk_R, fk_p = _pose(m, "l6", sol.q)
    assert np.abs(fk_p - p).max() < 1e-10 * sol.scale and np.abs(fk_R - R).max() < 1e-10
    assert len(np.unique(np.round(sol.q, 6), axis=0)) == len(sol.q)            # pairwise distinct


def test_a_puma_in_millimetres_gives_the_same_angles():
    m, qs = _puma_targets(1, 33)
    mm = dataclasses.replace(m, p_PJ=m.p_PJ * 1000, p_MB=m.p_MB * 1000)
    R, p = _pose(m, "link6", qs[0])
    a = lw.inverse_kinematics(m, "link6", (R, p), all_solutions=True, method="multistart")
    b = lw.inverse_kinematics(mm, "link6", (R, 1000 * p), all_solutions=True, method="multistart")
    assert b.scale == pytest.approx(1000 * a.scale)
    assert a.q.shape == b.q.shape and np.abs(a.q - b.q).max() < 1e-8
    assert np.abs(b.motion.p - 1000 * p).max() < 1e-10 * b.scale


def test_a_4x4_target_and_the_pair_agree():
    m, qs = _puma_targets(1, 2)
    T = lw.kinematics(m, qs[0]).T_WB[-1]
    a = lw.inverse_kinematics(m, "link6", T, all_solutions=True, method="multistart")
    b = lw.inverse_kinematics(m, "link6", (T[:3, :3], T[:3, 3]), all_solutions=True, method="multistart")
    assert np.array_equal(a.q, b.q)


def test_all_solutions_errors_and_an_unreachable_pose():
    m = lw.mechanisms.puma560()
    T = lw.kinematics(m, np.zeros(6)).T_WB[-1]
    for kw, msg in [(dict(position_only=True), "full target pose"), (dict(guess=np.zeros(6)), "no guess"),
                    (dict(method="newton"), "method"), (dict(tol=-1.0), "positive")]:
        target = T[:3, 3] if kw.get("position_only") else T
        with pytest.raises(InputError, match=msg):
            lw.inverse_kinematics(m, "link6", target, all_solutions=True, **kw)
    with pytest.raises(InputError, match="batch"):
        lw.inverse_kinematics(m, "link6", np.stack([[T, T]]), all_solutions=True)
    far = T.copy()
    far[:3, 3] = (3.0, 0.0, 0.5)
    with pytest.raises(ConvergenceError, match="no solution"):
        lw.inverse_kinematics(m, "link6", far, all_solutions=True, method="multistart")
    sol = lw.inverse_kinematics(m, "link6", far, all_solutions=True, method="multistart", raise_on_failure=False)
    assert len(sol) == 0 and sol.outside_limits.shape == (0, 6) and sol.report["solutions"] == 0
    assert "no_real_solution" in sol.report


def test_a_batch_of_targets_gives_one_result_each_equal_to_one_by_one():
    m, qs = _puma_targets(3, 12)
    T = lw.kinematics(m, qs).T_WB[:, -1]
    far = T[0].copy()
    far[:3, 3] = (3.0, 0.0, 0.5)
    out = lw.inverse_kinematics(m, "link6", np.concatenate([T, far[None]]), all_solutions=True,
                                method="multistart", raise_on_failure=False)
    assert isinstance(out, list) and len(out) == 4 and len(out[3]) == 0 and len(out[3].outside_limits) == 0
    for k in range(3):
        one = lw.inverse_kinematics(m, "link6", T[k], all_solutions=True, method="multistart")
        assert np.array_equal(out[k].q, one.q) and np.array_equal(out[k].outside_limits, one.outside_limits)
    with pytest.raises(ConvergenceError, match="at 1 of 4 targets"):
        lw.inverse_kinematics(m, "link6", np.concatenate([T, far[None]]), all_solutions=True, method="multistart")


def test_all_ik_solutions_directly_takes_the_length_scale():
    m, qs = _puma_targets(1, 4)
    R, p = _pose(m, "link6", qs[0])
    sol = all_ik_solutions(m, "link6", R, p, 1.0, method="multistart", n_starts=400)
    assert sol.scale == 1.0 and sol.report["solutions"] == 8


# --------------------------------------------------------------------------- the command line
def test_cli_ik_all_lists_the_closed_form_solutions(capsys):
    import json

    from linkwork.cli import main
    m = lw.mechanisms.puma560()
    T = lw.kinematics(m, np.array([0.2, 0.4, -0.9, 0.3, 0.7, 0.1]))["link6"]
    rpy = lw.so3.R_to_rpy(T.R)
    argv = ["ik", "puma560", "--xyz", *map(repr, T.p.tolist()), "--rpy", *map(repr, rpy.tolist()), "--all",
            "--method", "multistart"]
    assert main(argv + ["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["all"] and doc["coordinate_names"] == list(m.q_names) and doc["report"]["method"] == "multistart"
    every = np.array(doc["solutions"] + doc["outside_limits"])
    assert every.shape == (8, 6)
    for row in puma560_ik(T.R, T.p):
        assert np.sum(_same_q(m, every, row, 1e-8)) == 1
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "Every inverse-kinematics solution" in out and "outside the joint limits" in out and "q6" in out
    assert main(["ik", "puma560", "--xyz", "0.5", "0", "0.9", "--all"]) == 2
    assert "give --rpy" in capsys.readouterr().err


# --------------------------------------------------------------------------- by homotopy (the default)
@pytest.mark.slow
def test_puma_homotopy_gives_exactly_the_8_closed_form_solutions_certified_and_complete():
    m, qs = _puma_targets(4, 41)
    for q in qs:
        R, p = _pose(m, "link6", q)
        sol = lw.inverse_kinematics(m, "link6", (R, p), all_solutions=True)
        rep = sol.report
        assert sol.complete and rep["method"] == "homotopy" and rep["failed"] == 0 and rep["path_jumps"] == 0
        assert rep["finite"] == 16 and rep["real"] == 16 and rep["certified"] == 16   # 8 poses × k_C = ±k_P
        every = np.concatenate([sol.q, sol.outside_limits])
        assert every.shape == (8, 6) and rep["solutions"] == 8 and rep["other_orientation"] == 8
        for row in puma560_ik(R, p):                                             # the closed form
            assert np.sum(_same_q(m, every, row, 1e-8)) == 1
        fk_R, fk_p = _pose(m, "link6", every)
        assert np.abs(fk_p - p).max() < 1e-10 * sol.scale and np.abs(fk_R - R).max() < 1e-10
        assert np.all(sol.certified)
    batch = lw.inverse_kinematics(m, "link6", lw.kinematics(m, qs).T_WB[:, -1], all_solutions=True)
    for b, q in zip(batch, qs):                       # all 4 × 16 paths in one batch: the same answers
        one = lw.inverse_kinematics(m, "link6", _pose(m, "link6", q), all_solutions=True)
        assert b.complete and np.abs(b.q - one.q).max(initial=0) < 1e-9
        assert len(b.outside_limits) == len(one.outside_limits)
    other = lw.inverse_kinematics(m, "link6", (R, p), all_solutions=True, seed=1)      # another γ, same answer
    assert other.complete and np.abs(other.q - sol.q).max() < 1e-9
    assert len(other.outside_limits) == len(sol.outside_limits)


@pytest.mark.slow
def test_a_general_6r_by_homotopy_returns_only_solutions_of_the_pose_and_says_if_it_is_complete():
    m = random_dh_arm(3)
    rng = np.random.default_rng(3)
    q = rng.uniform(-2, 2, 6)
    R, p = _pose(m, "link6", q)
    sol = lw.inverse_kinematics(m, "link6", (R, p), all_solutions=True, raise_on_failure=False)
    rep = sol.report
    fk_R, fk_p = _pose(m, "link6", sol.q)
    assert np.abs(fk_p - p).max(initial=0) < 1e-10 * sol.scale and np.abs(fk_R - R).max(initial=0) < 1e-10
    assert rep["complete"] == (rep["failed"] == 0 and rep["path_jumps"] == 0)
    assert rep["finite_paths"] + rep["at_infinity"] + rep["failed"] + rep["extraneous"] == rep["paths"]
    if rep["complete"]:                      # a general 6R: 16 complex solutions, × 2 axis branches
        assert rep["finite"] == 32 and len(sol.q) % 2 == 0 and np.any(_same_q(m, sol.q, q, 1e-8))
        ms = lw.inverse_kinematics(m, "link6", (R, p), all_solutions=True, method="multistart")
        for row in ms.q:
            assert np.sum(_same_q(m, sol.q, row, 1e-8)) == 1


@pytest.mark.slow
def test_cli_ik_all_by_homotopy_json_carries_the_report(capsys):
    import json

    from linkwork.cli import main
    assert main(["ik", "puma560", "--xyz", "0.5", "-0.15", "0.9", "--rpy", "0", "90", "0", "--deg", "--all",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rep = doc["report"]
    assert rep["method"] == "homotopy" and rep["complete"] and rep["paths"] == 16 and rep["failed"] == 0
    assert isinstance(rep["start_set"], dict) and len(doc["solutions"]) + len(doc["outside_limits"]) == 8
    assert all(doc["certified"]) and max(doc["position_error"]) < 1e-10


# --------------------------------------------------------------------------- the general 6R family
def _dh_table_arm(seed: int):
    """A general 6R arm from a random standard DH table (a, d in [−0.5, 0.5], α in [−π, π])."""
    rng = np.random.default_rng(seed)
    return lw.from_dh([dict(a=float(rng.uniform(-0.5, 0.5)), alpha=float(rng.uniform(-np.pi, np.pi)),
                            d=float(rng.uniform(-0.5, 0.5))) for _ in range(6)])


def test_any_6r_arm_is_a_dh_chain_between_a_base_and_a_tool():
    from linkwork.loops.ik_6r import dh_of_arm
    arms = [(random_arm(s), "l6") for s in range(4)] + [(random_arm(6, tool=True), "tcp"),
                                                        (lw.mechanisms.puma560(), "link6"), (_dh_table_arm(1), "link6")]
    for m, frame in arms:
        arm = dh_of_arm(m, frame, 1.0)
        chain = lw.from_dh([dict(a=arm.a[i], alpha=arm.alpha[i], d=arm.d[i], offset=arm.offset[i]) for i in range(6)],
                           base=arm.T_W0, tool=arm.T_6F)
        q = np.random.default_rng(5).uniform(-4, 4, (10, m.nq))
        want, got = lw.kinematics(m, q)[frame], lw.kinematics(chain, q[:, list(arm.q_columns)])
        assert np.abs(got.p_WB[:, -1] - want.p).max() < 1e-12 and np.abs(got.R_WB[:, -1] - want.R).max() < 1e-12
        assert arm.a[5] == arm.alpha[5] == arm.d[5] == 0.0 and abs(arm.d[0]) < 1e-12     # the family's frames
    puma = dh_of_arm(lw.mechanisms.puma560(), "link6", 1.0)                     # its table, up to signs
    assert np.allclose(np.abs(puma.a), [0, 0.4318, 0.0203, 0, 0, 0]) and np.allclose(np.abs(puma.d),
                                                                                     [0, 0, 0.15005, 0.4318, 0, 0])
    assert np.allclose(np.abs(puma.alpha), [np.pi / 2, 0, np.pi / 2, np.pi / 2, np.pi / 2, 0])
    with pytest.raises(InputError, match="six revolute"):
        dh_of_arm(random_arm(6, "RRRRRP", tool=True), "tcp", 1.0)
    with pytest.raises(InputError, match="one of"):
        lw.inverse_kinematics(lw.mechanisms.puma560(), "link6", np.eye(4), all_solutions=True, method="general6r")


@pytest.mark.slow
def test_the_general_6r_family_is_derived_once_and_its_start_set_has_the_16_solutions():
    from linkwork.loops.ik_6r import GENERIC_COUNT, general_6r_family, general_6r_start_set
    fam = general_6r_family()
    assert fam.family.n_params == 20 and len(fam.variables) == 12 and len(fam.degrees) == 18
    assert sorted(set(fam.degrees.tolist())) == [2, 3]                  # the loop cut in the middle: not 6
    rng = np.random.default_rng(4)                                      # (1) vanishes at cos/sin of a pose's θ
    al, a, d = rng.uniform(-3, 3, 6), rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    al[5] = a[5] = d[5] = d[0] = 0.0                                    # frames 0 and 6 of dh_of_arm
    theta = rng.uniform(-3, 3, 6)
    m = lw.from_dh([dict(alpha=al[i], a=a[i], d=d[i]) for i in range(6)])
    kin = lw.kinematics(m, theta)
    P = np.concatenate([al[:5], a[:5], d[1:5], lw.so3.R_to_rpy(kin.R_WB[-1]), kin.p_WB[-1]])
    x = np.ravel(np.stack([np.cos(theta), np.sin(theta)], -1))
    F, J = fam.family.system(P[None]).evaluate(x[None])
    assert np.abs(F).max() < 1e-14 and np.linalg.matrix_rank(J[0]) == 12
    st = general_6r_start_set()
    assert len(st.solutions) == GENERIC_COUNT == 16                       # Lee & Liang's count, by monodromy
    Fg, Jg = fam.family.system(st.p_generic[None]).evaluate(st.solutions)
    assert np.abs(Fg).max() < 1e-10 and np.all(np.linalg.svd(Jg, compute_uv=False)[:, -1] > 1e-8)
    assert np.min(np.linalg.norm(st.solutions[:, None] - st.solutions[None], axis=-1)[~np.eye(16, dtype=bool)]) > 1e-3


@pytest.mark.slow
def test_a_general_6r_has_16_certified_solutions_on_20_random_arms_and_poses():
    """The acceptance of issue 10 item 8: every arm (10 random DH tables, 10 arbitrary placements with a
    tool frame), a pose from random joint angles: 16 distinct solutions, all certified, every one — the
    complex ones through the complex forward kinematics — reproducing the pose to 1e-10 L."""
    from linkwork.loops.ik import length_scale
    from linkwork.loops.ik_6r import general_6r_ik
    for k in range(20):
        m, frame = (random_arm(100 + k, tool=True), "tcp") if k % 2 else (_dh_table_arm(200 + k), "link6")
        q = np.random.default_rng(300 + k).uniform(-np.pi, np.pi, 6)
        fm = lw.kinematics(m, q)[frame]
        L = length_scale(m, frame)
        [s] = general_6r_ik(m, frame, fm.R[None], fm.p[None], L)
        rep = s.report
        assert rep["complete"] and rep["paths"] == 16 and rep["finite"] == 16, (k, rep)
        assert rep["failed"] == rep["at_infinity"] == rep["path_jumps"] == 0
        assert np.all(s.certified) and rep["certified_all"] == 16 and rep["separated"]
        d = np.abs(s.q[:, None] - s.q[None]).max(-1) + np.diag(np.full(16, np.inf))
        assert d.min() > 1e-6                                                      # pairwise distinct
        f = lw.kinematics(m, s.q)[frame]                                           # complex q: complex FK
        assert np.abs(f.p - fm.p).max() < 1e-10 * L and np.abs(f.R - fm.R).max() < 1e-10, k
        assert np.all(np.abs(s.q[s.real].imag) == 0) and np.any(_same_q(m, s.q[s.real].real, q, 1e-8))
        assert s.real.sum() % 2 == 0                                 # complex solutions come in conjugate pairs
        sol = lw.inverse_kinematics(m, frame, (fm.R, fm.p), all_solutions=True, method="general_6r")
        assert len(sol) == s.real.sum() and sol.report["solutions"] == s.real.sum() and np.all(sol.certified)
        for row in s.q[s.real].real:
            assert np.sum(_same_q(m, sol.q, row, 1e-9)) == 1


@pytest.mark.slow
def test_general_6r_gives_the_pumas_8_closed_form_solutions_the_others_at_infinity_and_agrees_in_mm():
    m, qs = _puma_targets(3, 51)
    T = lw.kinematics(m, qs).T_WB[:, -1]
    batch = lw.inverse_kinematics(m, "link6", T, all_solutions=True, method="general_6r")
    for sol, Tk in zip(batch, T):
        rep = sol.report
        # the PUMA is the family at special constants: 8 finite, the other 8 paths diverge (a diverging path
        # may fail before its endgame: then the report says so and is not complete, but the 8 are all there)
        assert rep["paths"] == 16 and rep["finite"] == 8 and rep["at_infinity"] + rep["failed"] == 8
        assert sol.complete == (rep["failed"] == 0 and rep["path_jumps"] == 0)
        every = np.concatenate([sol.q, sol.outside_limits])
        assert every.shape == (8, 6) and np.all(sol.certified) and rep["certified"] == 8
        for row in puma560_ik(Tk[:3, :3], Tk[:3, 3]):                               # the closed form
            assert np.sum(_same_q(m, every, row, 1e-8)) == 1
    pm = dataclasses.replace(m, p_PJ=m.p_PJ * 1000, p_MB=m.p_MB * 1000)          # the PUMA in millimetres
    in_mm = lw.inverse_kinematics(pm, "link6", (T[0, :3, :3], 1000 * T[0, :3, 3]), all_solutions=True,
                                  method="general_6r")
    every_mm = np.concatenate([in_mm.q, in_mm.outside_limits])
    assert in_mm.scale == pytest.approx(1000 * batch[0].scale) and every_mm.shape == (8, 6)
    for row in np.concatenate([batch[0].q, batch[0].outside_limits]):
        assert np.sum(_same_q(m, every_mm, row, 1e-8)) == 1
    with pytest.raises(InputError, match="targets"):
        from linkwork.loops.ik_6r import general_6r_ik
        general_6r_ik(m, "link6", np.eye(3), np.zeros(3), 1.0)
    arm = random_arm(21, tool=True)
    mm = dataclasses.replace(arm, p_PJ=arm.p_PJ * 1000, p_MB=arm.p_MB * 1000)
    mm = dataclasses.replace(mm, frames={k: dataclasses.replace(f, p_BF=1000 * f.p_BF) for k, f in mm.frames.items()})
    q = np.random.default_rng(22).uniform(-2, 2, 6)
    fa, fb = lw.kinematics(arm, q)["tcp"], lw.kinematics(mm, q)["tcp"]
    a = lw.inverse_kinematics(arm, "tcp", (fa.R, fa.p), all_solutions=True, method="general_6r")
    b = lw.inverse_kinematics(mm, "tcp", (fb.R, fb.p), all_solutions=True, method="general_6r")
    assert a.complete and b.complete and a.q.shape == b.q.shape and np.abs(a.q - b.q).max() < 1e-8
    ms = lw.inverse_kinematics(arm, "tcp", (fa.R, fa.p), all_solutions=True, method="multistart")
    for row in ms.q:                                                 # the multistart finds no other solution
        assert np.sum(_same_q(arm, a.q, row, 1e-8)) == 1



@pytest.mark.slow
def test_cli_ik_all_by_the_general_6r_family(capsys):
    import json

    from linkwork.cli import main
    m = lw.mechanisms.puma560()
    T = lw.kinematics(m, np.array([0.2, 0.4, -0.9, 0.3, 0.7, 0.1]))["link6"]
    rpy = lw.so3.R_to_rpy(T.R)
    assert main(["ik", "puma560", "--xyz", *map(repr, T.p.tolist()), "--rpy", *map(repr, rpy.tolist()), "--all",
                 "--method", "general_6r", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["report"]["method"] == "general_6r" and doc["report"]["paths"] == 16
    every = np.array(doc["solutions"] + doc["outside_limits"])
    assert every.shape == (8, 6) and all(doc["certified"])
    for row in puma560_ik(T.R, T.p):
        assert np.sum(_same_q(m, every, row, 1e-8)) == 1
