"""Closed loops: Φ, Φ_q, bias, solve, assembly modes, path following, rates — proven by
finite differences along solved paths (``helpers.fd_check``, whose tolerances are reasoned
there), the 4-bar's Freudenstein equation and circle intersection, the slider-crank's closed
form, and random closed mechanisms (``helpers.random_loop``).
"""

from __future__ import annotations

import numpy as np
import pytest

import linkwork as lw
from linkwork.errors import ConvergenceError, InputError, ModelError, SingularityError
from linkwork.loops import (
    Mechanism, NoAssemblyError, SingularityWarning, assembly_modes, constraint_jacobian, constraints, follow, solve,
)
from linkwork.mechanisms.parallel import four_bar, slider_crank
from helpers import fd_check, random_loop


# ----------------------------------------------------------------------------- 4-bar
A_, B_, C_, D_ = 1.0, 3.0, 3.5, 4.0      # crank, coupler, rocker, ground: Grashof crank-rocker


def _freudenstein(th2, th4, a=A_, b=B_, c=C_, d=D_):
    """K1 cos θ4 − K2 cos θ2 + K3 − cos(θ2 − θ4) = 0 (Freudenstein)."""
    K1, K2, K3 = d / a, d / c, (a * a - b * b + c * c + d * d) / (2 * a * c)
    return K1 * np.cos(th4) - K2 * np.cos(th2) + K3 - np.cos(th2 - th4)


def _circle_C(th2, sign=1.0, a=A_, b=B_, c=C_, d=D_):
    """Joint C by intersecting the circles |C − B| = b and |C − D| = c (independent oracle)."""
    Bx, By = a * np.cos(th2), a * np.sin(th2)
    ex, ey = d - Bx, -By
    e = np.hypot(ex, ey)
    al = (b * b - c * c + e * e) / (2 * e)
    h = np.sqrt(b * b - al * al)
    return np.stack([Bx + al * ex / e - sign * h * ey / e, By + al * ey / e + sign * h * ex / e], -1)


@pytest.mark.parametrize("output", ["rocker", "coupler"])
def test_four_bar_freudenstein_and_circles(output):
    m = four_bar(D_, A_, B_, C_, output=output)
    th2 = np.linspace(0, 2 * np.pi, 25)[:-1]
    sol = follow(m, {"theta2": th2})          # one assembly mode around the full crank turn
    assert sol.q_tree.shape[0] == th2.size
    q = sol.q
    assert np.abs(_freudenstein(q["theta2"], q["theta4"])).max() < 1e-11
    C = sol.point("C")[..., :2]
    assert np.allclose(C, _circle_C(th2), atol=1e-11)
    assert np.allclose(q["phi4"], np.angle(np.exp(1j * (q["theta4"] - q["theta2"] - q["phi3"]))), atol=1e-10)
    assert m.output == output


def test_four_bar_rates_against_differences():
    m = four_bar(D_, A_, B_, C_)
    fd_check(m, {"theta2": 0.7}, {"theta2": 1.3}, {"theta2": -0.4})


def test_four_bar_rocker_rate_closed_form():
    """θ̇4 from differentiating Freudenstein: ∂F/∂θ2 θ̇2 + ∂F/∂θ4 θ̇4 = 0."""
    m = four_bar(D_, A_, B_, C_)
    sol = solve(m, {"theta2": 1.1})
    mot = sol.motion({"theta2": 2.0})
    th2, th4 = float(sol.q["theta2"]), float(sol.q["theta4"])
    K1, K2 = D_ / A_, D_ / C_
    dF2 = K2 * np.sin(th2) + np.sin(th2 - th4)
    dF4 = -K1 * np.sin(th4) - np.sin(th2 - th4)
    assert np.isclose(float(mot.qd["theta4"]), -dF2 / dF4 * 2.0, rtol=1e-10)


def test_four_bar_assembly_modes_are_the_two_circle_intersections():
    m = four_bar(D_, A_, B_, C_)
    modes = assembly_modes(m, {"theta2": 0.9}, n_starts=40, seed=3)
    assert len(modes) == 2
    Cs = sorted([tuple(np.round(s.point("C")[:2], 9)) for s in modes])
    ref = sorted([tuple(np.round(_circle_C(0.9, s), 9)) for s in (1.0, -1.0)])
    assert np.allclose(Cs, ref, atol=1e-8)
    again = assembly_modes(m, {"theta2": 0.9}, n_starts=40, seed=3)
    assert all(np.array_equal(x.q_tree, y.q_tree) for x, y in zip(modes, again))


def test_four_bar_no_assembly_and_follow_stops_at_the_dead_point():
    # non-Grashof: crank 2, coupler 2, rocker 2.5, ground 4 — |B − D| ≤ b + c = 4.5 limits the
    # crank to cos θ2 ≥ (4 + 16 − 20.25)/16, θ2 ≤ 1.586: at θ2 = π the loop cannot close
    m = four_bar(4.0, 2.0, 2.0, 2.5, theta2_home=0.5)
    with pytest.raises(NoAssemblyError, match="no assembly"):
        solve(m, {"theta2": np.pi})
    with pytest.raises(NoAssemblyError):
        assembly_modes(m, {"theta2": np.pi}, n_starts=20)
    with pytest.warns(SingularityWarning, match="follow stopped"):
        sol = follow(m, {"theta2": np.linspace(0.5, np.pi, 60)})
    assert 0 < sol.q_tree.shape[0] < 60
    assert sol.stopped_at == sol.q_tree.shape[0]


def _four_bar_q(lm, th2, phi3, th4):
    q = np.zeros(lm.tree.nq)
    q[lm.q_names.index("theta2")], q[lm.q_names.index("phi3")], q[lm.q_names.index("theta4")] = th2, phi3, th4
    return q


def test_four_bar_direct_singularity_is_detected_not_divided_through():
    """Coupler and rocker in line (B, C, D collinear): the crank-driven linkage is at a direct
    (type II) singularity — Freudenstein's ∂F/∂θ4 = 0."""
    a, b, c, d = 1.0, 2.0, 2.0, 4.5        # |B − D| reaches b + c = 4 at cos θ2 = (a² + d² − 16)/(2ad)
    m = four_bar(d, a, b, c, theta2_home=0.2)
    lm = m.compile()
    th2 = np.arccos((a * a + d * d - (b + c) ** 2) / (2 * a * d))
    Bp, Dp = a * np.array([np.cos(th2), np.sin(th2)]), np.array([d, 0.0])
    Cp = (Bp + Dp) / 2                      # b = c: C is the midpoint of B–D
    th3, th4 = np.arctan2(*(Cp - Bp)[::-1]), np.arctan2(*(Cp - Dp)[::-1])
    q = _four_bar_q(lm, th2, th3 - th2, th4)
    assert np.abs(constraints(lm, q)).max() < 1e-12
    rep = lw.loops.classify_singularity(lm, q)
    assert bool(rep.direct) and not bool(rep.inverse)
    sol = lw.loops.LoopSolution(lm, q, np.array(0.0), np.array(0), np.array(True))
    with pytest.raises(SingularityError, match="direct"):
        sol.motion({"theta2": 1.0})


def test_four_bar_inverse_singularity_warns():
    """Crank and coupler in line: the rocker (the output) is at its extreme, θ̇4 = 0 for θ̇2 ≠ 0 —
    an inverse (type I) singularity, Freudenstein's ∂F/∂θ2 = 0.  Rates still exist: it warns."""
    m = four_bar(D_, A_, B_, C_)
    lm = m.compile()
    C = _circle_on(A_ + B_, C_, D_)         # |C| = a + b, |C − D| = c
    th2 = np.arctan2(C[1], C[0])
    q = _four_bar_q(lm, th2, 0.0, np.arctan2(C[1], C[0] - D_))
    assert np.abs(constraints(lm, q)).max() < 1e-12
    rep = lw.loops.classify_singularity(lm, q)
    assert bool(rep.inverse) and not bool(rep.direct)
    assert not bool(lw.loops.classify_singularity(lm, q, output=["theta4", "phi3"]).inverse)
    sol = lw.loops.LoopSolution(lm, q, np.array(0.0), np.array(0), np.array(True))
    with pytest.warns(SingularityWarning, match="inverse"):
        mot = sol.motion({"theta2": 1.0})
    assert abs(float(mot.qd["theta4"])) < 1e-10


def _circle_on(r1, r2, d):
    """Intersection (upper) of |X| = r1 and |X − (d, 0)| = r2."""
    x = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    return np.array([x, np.sqrt(r1 * r1 - x * x)])


# ----------------------------------------------------------------------------- slider-crank
def test_slider_crank_closed_form_position_velocity_acceleration():
    r, l, e = 1.0, 3.0, 0.4
    m = slider_crank(r, l, e)
    th = np.linspace(0, 2 * np.pi, 13)
    thd, thdd = 2.0, -0.7
    sol = follow(m, {"theta": th})          # one mode (slider to the right) around the turn
    mot = sol.motion({"theta": thd * np.ones_like(th)}, {"theta": thdd * np.ones_like(th)})
    # closed form: s = r cos θ + √(l² − (r sin θ − e)²)
    u = r * np.sin(th) - e
    w = np.sqrt(l * l - u * u)
    s = r * np.cos(th) + w
    ud, udd = r * np.cos(th) * thd, -r * np.sin(th) * thd ** 2 + r * np.cos(th) * thdd
    wd = -u * ud / w
    wdd = -(ud * ud + u * udd) / w + u * ud * wd / w ** 2
    sd = -r * np.sin(th) * thd + wd
    sdd = -r * np.cos(th) * thd ** 2 - r * np.sin(th) * thdd + wdd
    assert np.allclose(sol.q["s"], s, atol=1e-12)
    assert np.allclose(mot.qd["s"], sd, atol=1e-10)
    assert np.allclose(mot.qdd["s"], sdd, atol=1e-9)
    # the slider body's classical acceleration from the recursion is s̈ along x
    assert np.allclose(mot.kinematics.a_WB_W[..., m.compile().tree.body_index("slider"), 0], sdd, atol=1e-9)


def test_slider_crank_rates_against_differences():
    fd_check(slider_crank(0.8, 2.5, -0.3), {"theta": 2.2}, {"theta": -1.5}, {"theta": 3.0})


# ----------------------------------------------------------------------------- random closed mechanisms
def _well_conditioned_loop(n, cut, seed):
    """A random loop and the actuated set with the best-conditioned Φ_p at q0 (σ_min/σ_max > 0.05),
    so that the test exercises generic — not near-singular — configurations."""
    import itertools

    rows = lw.loops.JOINT_ROWS[cut]
    mob = n - rows
    for s in range(seed, seed + 50 * 1000, 1000):
        m, q0 = random_loop(n, cut, s)
        lm = m.compile([])
        J = constraint_jacobian(lm, q0)
        if np.linalg.matrix_rank(J) != rows:
            continue
        best = None
        for act in itertools.combinations(range(n), mob):
            Jp = J[:, [i for i in range(n) if i not in act]]
            sv = np.linalg.svd(Jp, compute_uv=False)
            c = sv[-1] / sv[0]
            if best is None or c > best[0]:
                best = (c, act)
        if best[0] > 0.05:
            return m, q0, [f"j{i + 1}" for i in best[1]]
    raise AssertionError("no well-conditioned random loop found")


@pytest.mark.parametrize("n,cut,seed", [(6, "spherical", 1), (7, "R", 2), (5, "universal", 3), (8, "P", 4),
                                        (6, "cylindrical", 5), (9, "fixed", 6)])
def test_random_closed_mechanisms(n, cut, seed):
    m, q0, act = _well_conditioned_loop(n, cut, seed)
    lm0 = m.compile([])
    assert np.abs(constraints(lm0, q0)).max() < 1e-12                 # closed by construction
    assert lm0.n_constraints == lw.loops.JOINT_ROWS[cut]
    m.actuated = act
    rng = np.random.default_rng(seed + 100)
    idx = {f"j{i + 1}": i for i in range(n)}
    a0 = {k: q0[idx[k]] + 0.02 * rng.normal() for k in act}
    ad = {k: rng.normal() for k in act}
    add = {k: rng.normal() for k in act}
    guess = {f"j{i + 1}": q0[i] for i in range(n)}
    sol, _ = fd_check(m, a0, ad, add, guess)
    # the cut joint's own coordinate(s) are reported in .q, consistent with the tree's poses
    if cut != "fixed":
        assert "close" in sol.q and np.all(np.isfinite(sol.q["close"]))


def test_batch_equals_loop():
    m = four_bar(D_, A_, B_, C_)
    th = np.array([0.3, 1.4, 2.9, 4.0])
    bat = solve(m, {"theta2": th})
    for k, t in enumerate(th):
        one = solve(m, {"theta2": t}, bat[k])
        assert np.allclose(one.q_tree, bat.q_tree[k], atol=1e-12)
    assert bat.residual.shape == bat.iterations.shape == bat.converged.shape == th.shape


# ----------------------------------------------------------------------------- bad input
def test_bad_actuated_input():
    m = four_bar(D_, A_, B_, C_)
    with pytest.raises(InputError, match="unknown joint"):
        solve(m, {"theta9": 0.1})
    with pytest.raises(InputError, match="more than once"):
        m.actuated = ["theta2", "theta2"]
    with pytest.raises(InputError, match="too many"):
        m2 = four_bar(D_, A_, B_, C_)
        m2.actuated = ["theta2", "phi3"]
        solve(m2, {"theta2": 0.1, "phi3": 0.2})
    m3 = slider_crank(1.0, 3.0)
    m3.actuated = []
    with pytest.raises(InputError, match="too few"):
        solve(m3, {})
    with pytest.raises(InputError, match="missing"):
        solve(m, {"phi3": 0.1})
    with pytest.raises(InputError, match="NaN"):
        solve(m, {"theta2": np.nan})
    with pytest.raises(InputError, match="guess must have length 3"):
        solve(m, {"theta2": 0.1}, guess=np.zeros(5))
    with pytest.raises(InputError, match="only R and P"):
        lw.mechanisms.three_rps(0.7, 1.0).compile(["s1"])


def test_bad_mechanisms():
    m = Mechanism()
    with pytest.raises(ModelError, match="ground cannot be"):
        m.add_joint("j", "R", "a", "ground")
    with pytest.raises(ModelError, match="unknown joint type"):
        m.add_joint("j", "Q", "ground", "a")
    m.add_joint("j", "R", "ground", "a")
    with pytest.raises(ModelError, match="already exists"):
        m.add_joint("j", "R", "ground", "b")
    m.add_joint("k", "R", "b", "a")           # b is never reached from the ground
    with pytest.raises(ModelError, match="cannot be reached"):
        m.compile([])
    with pytest.raises(ModelError, match="no point named"):
        m.add_distance("X", "Y", 1.0)


def test_convergence_error_carries_the_residual():
    m = slider_crank(1.0, 3.0)
    with pytest.raises(ConvergenceError, match=r"\|Φ\|∞ = "):
        solve(m, {"theta": 1.0}, max_iter=1)
    sol = solve(m, {"theta": np.array([1.0, 2.0])}, max_iter=1, raise_on_failure=False)
    assert not np.all(sol.converged) and sol.residual.shape == (2,)


def test_symbolic_constraints_match_numeric():
    import sympy as sp

    m = slider_crank(1.0, 3.0, 0.2)
    Phi, qs = lw.loops.constraint_equations(m)
    f = sp.lambdify(list(qs), list(Phi), "numpy")
    q = np.array([0.4, -0.3, 2.1])
    assert np.allclose(f(*q), constraints(m.compile(), q), atol=1e-13)


def test_tree_mechanisms_solve_move_and_count_without_constraints():
    """A loop-free mechanism (a DH arm from a file) has no constraint rows: solve is the identity,
    its mobility is its coordinate count by both counts, and nothing is reported singular."""
    import warnings

    import linkwork as lw

    m = lw.io.load_mechanism("puma560")
    q = {k: 0.1 * (i + 1) for i, k in enumerate(m.actuated)}
    sol = lw.solve(m, q)
    assert sol.residual == 0.0 and sol.converged
    np.testing.assert_array_equal(sol.q_tree, [0.1 * (i + 1) for i in range(6)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mot = lw.motion(sol, {k: 1.0 for k in m.actuated}, {k: 0.0 for k in m.actuated})
    ref = lw.kinematics(lw.mechanisms.puma560(), sol.q_tree, np.ones(6), np.zeros(6))
    np.testing.assert_allclose(mot.kinematics.a_WB_B[..., -1, :], ref.a_WB_B[..., -1, :], atol=1e-12)
    r = lw.mobility(m)
    assert r.rank_mobility == 6 and r.grubler == 6 and r.rank == 0 and r.notes[0].startswith("a tree")
    assert len(lw.assembly_modes(m, q)) == 1
    with pytest.raises(lw.InputError, match="no closure equation"):
        lw.assembly_modes(m, q, method="homotopy")


# ----------------------------------------------------------------------------- the package's new seams
def test_compile_is_memoised_on_the_frozen_description():
    """A builder compiles once per description; any edit (even of ``home``, or of a point through the
    public dict) is a new snapshot and a new compiled model; the description it holds is frozen."""
    import dataclasses

    m = four_bar(D_, A_, B_, C_)
    lm = m.compile()
    assert m.compile() is lm and m.compile(["theta2"]) is lm
    assert four_bar(D_, A_, B_, C_).compile() is lm                   # equal descriptions share one
    spec = lm.mechanism
    assert spec.key == m.freeze().key and spec.actuated == ("theta2",)
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.name = "other"
    with pytest.raises(TypeError):
        spec.points["X"] = ("ground", np.zeros(3))
    with pytest.raises(ValueError):
        spec.points["C"][1][0] = 9.0                                  # read-only arrays
    m.home["theta2"] = 0.25
    lm2 = m.compile()
    assert lm2 is not lm and lm2.mechanism.home["theta2"] == 0.25 and spec.home["theta2"] != 0.25
    m.points["C"] = (m.points["C"][0], np.array([0.0, 0.1, 0.0]))
    assert m.compile() is not lm2
    # the frozen description is a mechanism too: solve, mobility and the Φ helpers take it
    sol = solve(lm.mechanism, {"theta2": 0.7})
    assert np.array_equal(sol.q_tree, solve(four_bar(D_, A_, B_, C_), {"theta2": 0.7}).q_tree)
    assert lw.mobility(lm.mechanism).rank_mobility == 1 and constraints(lm.mechanism, sol.q_tree).shape == (5,)


def test_mechanism_validates_with_the_models_validators():
    m = Mechanism("v")
    with pytest.raises(ModelError, match="rotation is not orthonormal"):
        m.add_joint("j", "R", "ground", "a", R=np.diag([1.0, 2.0, 1.0]))
    with pytest.raises(ModelError, match="non-finite"):
        m.add_joint("j", "R", "ground", "a", xyz=(0.0, np.inf, 0.0))
    with pytest.raises(ModelError, match="is zero"):
        m.add_joint("j", "R", "ground", "a", axis=(0, 0, 0))
    assert m.joints == []                                             # nothing half-added
    m.add_joint("j", "revolute", "ground", "a", axis=(0, 0, 2))
    assert m.joint("j").type == "R" and m.joint("j").axes[0].tolist() == [0.0, 0.0, 1.0]
    assert lw.loops.JOINT_ROWS == {n: 6 - j.dof for n, j in lw.joints.JOINTS.items() if n != "H"}   # H: no loops


def test_the_results_frames_are_frame_motions():
    """LoopSolution.frame/pose/point and LoopMotion.point/frame give the one frame-motion type; a point
    frame's ω and α (from Ṙ Rᵀ of the points' frame) equal the platform body's."""
    m = lw.mechanisms.three_rps_ss(0.7, 1.0)                          # "platform": a point frame of S1, S2, S3
    sol = solve(m, {"l1": 1.2, "l2": 1.0, "l3": 0.8})
    f = sol.frame("platform")
    assert isinstance(f, lw.FrameMotion) and f.w_WF_W is None
    R, p = sol.pose("platform")
    assert np.array_equal(R, f.R_WF) and np.array_equal(p, f.p_WF) and np.array_equal(sol.point("S1"), sol.frame("S1").p)
    mot = sol.motion({"l1": 0.1, "l2": -0.2, "l3": 0.3}, {"l1": 0.0, "l2": 0.1, "l3": 0.0})
    pk = mot.point("S2")
    assert isinstance(pk, lw.FrameMotion) and np.allclose(pk.p, sol.point("S2"), atol=0)
    pf = mot.frame("platform")
    assert isinstance(pf, lw.FrameMotion) and pf.name == "platform"
    h, ld = 1e-5, {"l1": 0.1, "l2": -0.2, "l3": 0.3}                 # ω = vee(Ṙ Rᵀ), Ṙ by central differences
    near = solve(m, {k: v + np.array([-h, h]) * ld[k] for k, v in {"l1": 1.2, "l2": 1.0, "l3": 0.8}.items()}, sol)
    Rm, Rp = near.frame("platform").R_WF
    assert np.allclose(pf.w_WF_W, lw.platform.angular_velocity(f.R_WF, (Rp - Rm) / (2 * h)), atol=1e-7)
    assert np.array_equal(pf.w_space, pf.w_WF_W) and np.array_equal(pf.pd, pf.v_WF_W) and np.array_equal(pf.pdd, pf.a)
    assert np.allclose(pf.Rd, lw.so3.skew(pf.w_WF_W) @ pf.R_WF, atol=0)


def test_a_cut_spherical_joint_is_the_difference_of_its_frames_jacobians():
    """Φ_q of a spherical cut is J_v(p_C) − J_v(p_P) of the cut joint's frame origins on its two bodies
    (lw.jacobian of the tree), the J_WF1 − J_WF2 pattern, on both engines."""
    m, q0 = random_loop(6, "spherical", 3)
    lm = m.compile([])
    j = lm.cut_joints[0]
    q = q0 + 0.2 * np.random.default_rng(0).normal(size=q0.shape)
    JP = lw.jacobian(lm.tree, q, body=j.parent, point=j.p_PJ)[:3]
    JC = lw.jacobian(lm.tree, q, body=j.child, point=j.p_CJ)[:3]
    for fast in (True, False):
        assert np.allclose(lm.phi_q(q, fast=fast), JC - JP, rtol=0, atol=1e-12)
