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
