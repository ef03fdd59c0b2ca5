"""Inverse kinematics (``lw.inverse_kinematics``, ``linkwork ik``) against forward kinematics and closed forms.

Oracles: the forward kinematics itself (a target made from known q is reached to 1e-10), the
PUMA 560's closed-form elbow mirror (derived below from its DH table), a 2R arm's law of
cosines, and a model scaled by 1000 (the same angles).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import linkwork as lw
from linkwork.cli import main
from linkwork.errors import ConvergenceError, InputError
from linkwork.so3 import rpy_to_R

ROBOTS = [(lw.mechanisms.puma560, "link6"), (lw.mechanisms.ur5, "link6"), (lw.mechanisms.panda, "tool")]


def _random_q(m, n, rng):
    lo, hi = m.q_limits.T
    lo, hi = np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi)
    return rng.uniform(lo, hi, (n, m.nq))


@pytest.mark.parametrize("make,frame", ROBOTS, ids=lambda x: getattr(x, "__name__", x))
def test_random_reachable_targets_are_reached_from_a_perturbed_guess(make, frame):
    m = make()
    rng = np.random.default_rng(1)
    q_true = _random_q(m, 60, rng)
    T = lw.kinematics(m, q_true)[frame]
    guess = np.clip(q_true + rng.normal(0, 0.2, q_true.shape), *m.q_limits.T)
    sol = lw.inverse_kinematics(m, frame, (T.R, T.p), guess)
    assert sol.q.shape == (60, m.nq) and np.all(sol.converged)
    fk = lw.kinematics(m, sol.q)[frame]                      # the oracle: forward kinematics
    assert np.abs(fk.p - T.p).max() < 1e-10 and np.abs(fk.R - T.R).max() < 1e-10
    assert np.allclose(sol.motion.p, fk.p, atol=1e-14) and np.allclose(sol.motion.R, fk.R, atol=1e-14)
    lo, hi = m.q_limits.T
    assert np.all(sol.q >= lo) and np.all(sol.q <= hi)


def test_transforms_and_batches_keep_their_shape():
    m = lw.mechanisms.ur5()
    q_true = _random_q(m, 6, np.random.default_rng(2)).reshape(2, 3, 6)
    T = lw.kinematics(m, q_true).T_WB[..., -1, :, :]
    sol = lw.inverse_kinematics(m, "link6", T, q_true + 0.05)
    assert sol.q.shape == (2, 3, 6) and sol.converged.shape == (2, 3) and sol.motion.p.shape == (2, 3, 3)
    assert np.abs(lw.kinematics(m, sol.q).T_WB[..., -1, :, :] - T).max() < 1e-10
    one = lw.inverse_kinematics(m, "link6", T[0, 0], q_true[0, 0] + 0.05)
    assert one.q.shape == (6,) and bool(one.converged) and np.ndim(one.residual) == 0


def _puma_elbow_mirror(m, q):
    """The PUMA's other elbow for the same pose, from its DH table (closed form).

    The wrist centre seen from joint 2, in frame 1: Rz(q2) [(a2, 0) + Rz(q3) (a3, d4)] (and d3 along
    z), so |u|² = a2² + a3² + d4² + 2 a2 ρ cos(q3 + γ), γ = atan2(d4, a3): q3' = −q3 − 2γ, and
    q2' = q2 + ∠u(q3) − ∠u(q3').  The wrist: R_36 = Rz(q4) Rx(π/2) Rz(q5) Rx(−π/2) Rz(q6)
    = Rz(q4) Ry(−q5) Rz(q6), ZYZ Euler angles of R_W3(q')ᵀ R_W6."""
    a2, a3, d4 = 0.4318, 0.0203, 0.4318
    gam = np.arctan2(d4, a3)

    def ang(q3):
        return np.arctan2(a3 * np.sin(q3) + d4 * np.cos(q3), a2 + a3 * np.cos(q3) - d4 * np.sin(q3))

    q3b = -q[2] - 2 * gam
    q3b = (q3b + np.pi) % (2 * np.pi) - np.pi
    if q3b > np.deg2rad(45):
        q3b -= 2 * np.pi
    q2b = q[1] + ang(q[2]) - ang(q3b)
    arm = np.array([q[0], q2b, q3b, 0.0, 0.0, 0.0])
    kin_a, kin_b = lw.kinematics(m, q), lw.kinematics(m, arm)
    M = kin_b.R_WB[3].T @ kin_a.R_WB[6]
    q4 = np.arctan2(M[1, 2], M[0, 2])
    q5 = -np.arctan2(np.hypot(M[0, 2], M[1, 2]), M[2, 2])
    q6 = np.arctan2(M[2, 1], -M[2, 0])
    wrap = (lambda x: (x + np.pi) % (2 * np.pi) - np.pi)
    for w in ((q4, q5, q6), (wrap(q4 + np.pi), -q5, wrap(q6 + np.pi))):   # the two wrists: the one in the limits
        qb = np.array([q[0], q2b, q3b, *w])
        if np.all(qb >= m.q_limits[:, 0]) and np.all(qb <= m.q_limits[:, 1]):
            break
    return qb


def test_puma_elbow_up_and_down_each_from_its_own_guess():
    m = lw.mechanisms.puma560()
    q_a = np.array([0.3, 0.9, -1.2, 0.5, 0.8, -0.3])
    q_b = _puma_elbow_mirror(m, q_a)
    assert abs(q_b[2] - q_a[2]) > 0.5                        # genuinely the other elbow
    lo, hi = m.q_limits.T
    assert np.all(q_b >= lo) and np.all(q_b <= hi)
    T = lw.kinematics(m, q_a)["link6"]
    Tb = lw.kinematics(m, q_b)["link6"]                       # the closed form reaches the same pose
    assert np.abs(Tb.p - T.p).max() < 1e-12 and np.abs(Tb.R - T.R).max() < 1e-12
    sols = lw.inverse_kinematics(m, "link6", (np.stack([T.R] * 2), np.stack([T.p] * 2)),
                                 np.stack([q_a + 0.1, q_b + 0.1]))
    assert np.all(sols.converged)
    assert np.abs(sols.q[0] - q_a).max() < 1e-9              # elbow up, from the guess near it
    assert np.abs(sols.q[1] - q_b).max() < 1e-9              # elbow down: the closed-form solution
    fk = lw.kinematics(m, sols.q)["link6"]
    assert np.abs(fk.p - T.p).max() < 1e-10 and np.abs(fk.R - T.R).max() < 1e-10


def test_out_of_reach_fails_with_the_residual_and_the_failed_sample():
    m = lw.mechanisms.ur5()
    q = np.array([0.1, -1.0, 1.2, 0.3, 0.5, 0.2])
    T = lw.kinematics(m, q).T_WB[-1]
    far = T.copy()
    far[:3, 3] = [3.0, 0.0, 0.5]                               # the UR5 reaches < 1 m
    with pytest.raises(ConvergenceError, match=r"1 of 2 target\(s\) at targets \[1\].*\|Δp\|∞ = ") as e:
        lw.inverse_kinematics(m, "link6", np.stack([T, far]), q + 0.05)
    res = e.value.result
    assert res.converged.tolist() == [True, False] and res.failed.tolist() == [1]
    assert res.position_error[1] > 1.0                         # the distance it is short by, roughly
    soft = lw.inverse_kinematics(m, "link6", far, raise_on_failure=False)
    assert not soft.converged and soft.residual > 0.1


def _two_r(qlim2):
    return lw.from_dh([dict(a=1.0, d=0.0, alpha=0.0), dict(a=1.0, d=0.0, alpha=0.0, qlim=qlim2)], "standard")


def test_joint_limits_are_respected():
    # 2R arm, unit links: |p| = 2 cos(q2/2) (law of cosines); |p| = 2 cos(0.5) needs q2 = ±1
    target = np.array([2 * np.cos(0.5), 0.0, 0.0])
    free = lw.inverse_kinematics(_two_r((-3.0, 3.0)), "link2", target, [0.3, 0.8], position_only=True)
    assert abs(abs(free.q[1]) - 1.0) < 1e-10
    m = _two_r((-0.5, 0.5))                                    # both solutions outside the limits
    with pytest.raises(ConvergenceError) as e:
        lw.inverse_kinematics(m, "link2", target, [0.3, 0.4], position_only=True)
    q = e.value.result.q
    assert -0.5 <= q[1] <= 0.5 and abs(q[1]) > 0.49            # pressed against the limit, not past it
    inside = lw.inverse_kinematics(_two_r((0.0, 1.5)), "link2", target, [0.3, 0.1], position_only=True)
    assert inside.q[1] == pytest.approx(1.0, abs=1e-10)        # the one solution inside the limits


def test_millimetre_and_metre_models_give_the_same_angles():
    m = lw.mechanisms.puma560()
    mm = dataclasses.replace(m, p_PJ=m.p_PJ * 1000, p_MB=m.p_MB * 1000)
    q = np.array([[0.3, 0.7, -0.4, 0.5, 0.8, -0.3], [-0.5, 1.2, -1.9, -0.4, 1.1, 0.6]])
    g = q + 0.1
    T, T_mm = lw.kinematics(m, q)["link6"], lw.kinematics(mm, q)["link6"]
    a = lw.inverse_kinematics(m, "link6", (T.R, T.p), g)
    b = lw.inverse_kinematics(mm, "link6", (T_mm.R, T_mm.p), g)
    assert b.scale == pytest.approx(1000 * a.scale)
    assert np.abs(a.q - b.q).max() < 1e-9
    assert np.abs(a.iterations - b.iterations).max() <= 1
    assert np.abs(b.motion.p - T_mm.p).max() < 1e-10 * b.scale


def test_position_only_and_the_default_guess():
    m = lw.mechanisms.panda()
    p = lw.kinematics(m, [0.2, 0.3, -0.1, -1.5, 0.2, 1.8, 0.4])["tool"].p
    sol = lw.inverse_kinematics(m, "tool", p, position_only=True)   # from mid-limits
    assert np.abs(lw.kinematics(m, sol.q)["tool"].p - p).max() < 1e-10


def test_bad_inputs_are_input_errors():
    m = lw.mechanisms.ur5()
    with pytest.raises(InputError, match="target_pose"):
        lw.inverse_kinematics(m, "link6", np.zeros((3, 3)))
    with pytest.raises(InputError, match="orthonormal"):
        lw.inverse_kinematics(m, "link6", (2 * np.eye(3), np.zeros(3)))
    with pytest.raises(lw.ModelError, match="no frame or body"):
        lw.inverse_kinematics(m, "nope", np.eye(4))
    with pytest.raises(InputError, match="tree Model"):
        lw.inverse_kinematics(lw.mechanisms.parallel.four_bar(4.0, 1.0, 3.0, 3.5), "crank", np.eye(4))


# ---------------------------------------------------------------------- the command line
def test_cli_ik_reaches_a_pose_made_by_forward_kinematics(capsys):
    m = lw.mechanisms.puma560()
    q = np.array([0.3, 0.7, -0.4, 0.5, 0.8, -0.3])
    T = lw.kinematics(m, q)["link6"]
    rpy = lw.so3.R_to_rpy(T.R)
    argv = ["ik", "puma560", "--xyz", *map(repr, T.p.tolist()), "--rpy", *map(repr, rpy.tolist()),
            "--guess", *map(repr, (q + 0.05).tolist()), "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    got = np.array([c["value"] for c in doc["coordinates"]])
    assert doc["command"] == "ik" and doc["solver"]["converged"]
    assert np.abs(got - q).max() < 1e-9
    assert np.abs(np.array(doc["pose"]["R"]) - rpy_to_R(rpy)).max() < 1e-10


def test_cli_ik_table_and_degrees(capsys):
    assert main(["ik", "ur5", "--xyz", "0.3", "0.2", "0.4", "--rpy", "180", "0", "0", "--deg",
                 "--guess", "q2=-60", "q3=90"]) == 0
    out = capsys.readouterr().out
    assert "converged" in out and "q6" in out


@pytest.mark.parametrize("argv,msg", [
    (["ik", "ur5", "--xyz", "3", "0", "0.5"], "did not reach"),
    (["ik", "four_bar", "--xyz", "1", "0", "0"], "tree robots"),
    (["ik", "ur5", "--xyz", "0.3", "0.2", "0.4", "--frame", "nope"], "no frame or body named 'nope'"),
    (["ik", "ur5", "--xyz", "0.3", "0.2", "0.4", "--guess", "q9=1"], "unknown name 'q9'"),
    (["ik", "ur5", "--xyz", "0.3", "0.2"], "expected 3 argument"),
])
def test_cli_ik_errors_are_one_line_and_exit_2(capsys, argv, msg):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("linkwork: error:") and msg in err and "\n" not in err
