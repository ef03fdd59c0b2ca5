"""The lecture's 3-RPS (a = 0.7, b = 1.0, l = (1.2, 1.0, 0.8)) in both formulations.

References are the slide's printed numbers and its η equations; see
docs/closed-loops.md for what the slide's numbers do and do not correspond to.

* θ = (1.235, 1.348, 0.217): the solution truncated (not rounded) to 3 decimals
  (ours is 1.23567…, which rounds to 1.236).
* centroid (0.0352, 0.1617, 0.7601): what the slide's *printed* θ give, truncated
  to 4 decimals; the exact solution's centroid is (0.03546, 0.16175, 0.76031) —
  within 3e-4 of the slide.
* R columns x = (0.814, −0.231, 0.533), z = (−0.533, −0.662, 0.527): ours rounded
  to 3 decimals, with x from the centroid *toward* S₁ (the spoken "P − S₁" would
  flip x) and z = (S₂ − S₁) × (S₃ − S₁) = (P − S₃) × (P − S₁).
* The slide's rate figures are not consistent with l̇ = (0.12, 0.10, 0.08):
  its θ̇ = (0.1235, 0.1348, 0.0217) is θ/10 (digits copied from θ) and violates
  Φ_q q̇ = 0; its centroid velocity (0.0263, 0.2323, 0.9939) is 10× the true one
  (it is the true velocity for l̇ = (1.2, 1.0, 0.8)); its ω (0.753, −0.968, 0.148)
  matches neither.  The tests below prove our rates by finite differences along
  the constrained path and only *document* the slide's rate figures.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from linkwork.loops import assembly_modes, constraint_equations, constraint_jacobian, solve
from linkwork.mechanisms.parallel import three_rps, three_rps_ss
from linkwork.mobility import mobility
from linkwork.platform import angular_velocity

A, B = 0.7, 1.0
L = {"l1": 1.2, "l2": 1.0, "l3": 0.8}
LD = {"l1": 0.12, "l2": 0.10, "l3": 0.08}
SLIDE_THETA = np.array([1.235, 1.348, 0.217])
SLIDE_P = np.array([0.0352, 0.1617, 0.7601])
SLIDE_X = np.array([0.814, -0.231, 0.533])
SLIDE_Z = np.array([-0.533, -0.662, 0.527])
GUESS = {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2}     # "some initial guesses", as fsolve was given


def _theta(sol):
    return np.array([sol.q[f"theta{i}"] for i in (1, 2, 3)])


def _slide_mode_of(m):
    """The joint-graph solution in the slide's assembly mode (legs up, θ near the slide's)."""
    modes = assembly_modes(m, L, n_starts=120, seed=0)
    return min(modes, key=lambda s: np.abs(_theta(s) - SLIDE_THETA).max())


@pytest.fixture(scope="module")
def ss():
    return solve(three_rps_ss(A, B), L, GUESS)


@pytest.fixture(scope="module")
def graph():
    return _slide_mode_of(three_rps(A, B))


def test_theta_matches_the_slide_truncated(ss):
    th = _theta(ss)
    assert np.array_equal(np.floor(th * 1000) / 1000, SLIDE_THETA)
    assert np.abs(th - SLIDE_THETA).max() < 1e-3


def test_centroid_and_rotation_match_the_slide(ss):
    R, p = ss.pose("platform")
    assert np.abs(p - SLIDE_P).max() < 3e-4                      # slide computed from truncated θ
    assert np.array_equal(np.round(R[:, 0], 3), SLIDE_X)
    assert np.array_equal(np.round(R[:, 2], 3), SLIDE_Z)
    # the slide's centroid: the printed θ put into the same geometry, truncated to 4 decimals
    lm = ss.model
    q = np.array(ss.q_tree)
    for i in (1, 2, 3):
        q[lm.q_names.index(f"theta{i}")] = SLIDE_THETA[i - 1]
    kin = lm.tree
    from linkwork import kinematics

    k = kinematics(kin, q)
    S = np.stack([k.p_WB[kin.frame(f"S{i}").body] for i in (1, 2, 3)])
    assert np.array_equal(np.floor(S.mean(0) * 1e4) / 1e4, SLIDE_P)
    # x points from the centroid toward S1; the spoken "P − S1" would be −x
    u = ss.point("S1") - p
    assert np.allclose(R[:, 0], u / np.linalg.norm(u), atol=1e-12)


def test_lecture_geometry_and_the_S3_typo(ss):
    th = _theta(ss)
    l1, l2, l3 = L["l1"], L["l2"], L["l3"]
    c, s = np.cos(th), np.sin(th)
    S1 = [B - l1 * c[0], 0, l1 * s[0]]
    S2 = [-B / 2 + l2 / 2 * c[1], np.sqrt(3) / 2 * B - np.sqrt(3) / 2 * l2 * c[1], l2 * s[1]]
    S3_slide = [-B / 2 + l3 / 2 * c[2], np.sqrt(3) / 2 * B - np.sqrt(3) / 2 * l3 * c[2], l3 * s[2]]
    S3_fixed = [-B / 2 + l3 / 2 * c[2], -np.sqrt(3) / 2 * B + np.sqrt(3) / 2 * l3 * c[2], l3 * s[2]]
    assert np.allclose(ss.point("S1"), S1, atol=1e-12)
    assert np.allclose(ss.point("S2"), S2, atol=1e-12)
    assert np.allclose(ss.point("S3"), S3_fixed, atol=1e-12)
    assert not np.allclose(ss.point("S3"), S3_slide, atol=1e-2)      # the slide's y sign is a typo


def test_both_formulations_give_the_same_answers(ss, graph):
    assert np.allclose(_theta(graph), _theta(ss), atol=1e-10)
    for nm in ("S1", "S2", "S3"):
        assert np.allclose(graph.point(nm), ss.point(nm), atol=1e-10)
    Rg, pg = graph.pose("platform")
    Rs, ps = ss.pose("platform")
    assert np.allclose(Rg, Rs, atol=1e-10) and np.allclose(pg, ps, atol=1e-10)
    mg, ms = graph.motion(LD), ss.motion(LD)
    assert np.allclose([mg.qd[f"theta{i}"] for i in (1, 2, 3)], [ms.qd[f"theta{i}"] for i in (1, 2, 3)], atol=1e-10)
    fg, fs = mg.frame("platform"), ms.frame("platform")
    assert np.allclose(fg.w_space, fs.w_space, atol=1e-10) and np.allclose(fg.pd, fs.pd, atol=1e-10)


def test_rates_by_finite_differences_along_the_constrained_path(ss):
    """θ̇, centroid velocity and ω for l̇ = (0.12, 0.10, 0.08), against central differences
    of solved positions at l ± h l̇ (h = 1e-5: truncation h² ~ 1e-10, solve noise 1e-14/h ~ 1e-9)."""
    m = ss.model.mechanism
    mot = ss.motion(LD)
    h = 1e-5
    sp_ = solve(m, {k: L[k] + np.array([-h, h]) * LD[k] for k in L}, ss, tol=1e-14)
    th_fd = (_theta(sp_[1]) - _theta(sp_[0])) / (2 * h)
    thd = np.array([mot.qd[f"theta{i}"] for i in (1, 2, 3)])
    assert np.allclose(thd, th_fd, atol=1e-7)
    (R0, p0), (Rm, pm), (Rp, pp) = ss.pose("platform"), sp_[0].pose("platform"), sp_[1].pose("platform")
    f = mot.frame("platform")
    assert np.allclose(f.pd, (pp - pm) / (2 * h), atol=1e-7)
    assert np.allclose(f.w_space, angular_velocity(R0, (Rp - Rm) / (2 * h)), atol=1e-7)
    assert np.allclose(f.w_body, R0.T @ f.w_space, atol=1e-12)
    # The slide's rate figures (documented, not used as references):
    lm = ss.model
    J = constraint_jacobian(lm, ss.q_tree)
    qd_slide = np.array(mot.qd_tree)
    for i in (1, 2, 3):
        qd_slide[lm.q_names.index(f"theta{i}")] = [0.1235, 0.1348, 0.0217][i - 1]
    assert np.abs(J @ qd_slide).max() > 0.1            # the slide's θ̇ (= θ/10) violates Φ_q q̇ = 0
    assert np.allclose(np.array([0.0263, 0.2323, 0.9939]), 10 * f.pd, atol=3e-4)   # 10× ours: l̇ read as l
    assert np.abs(np.array([0.753, -0.968, 0.148]) - f.w_space).max() > 0.1         # no match


def test_all_real_assembly_modes():
    """Eight real assembly modes (four mirror pairs through the base plane z → −z), the same in
    both formulations; every one closes the loops and satisfies the slide's η equations."""
    modes_ss = assembly_modes(three_rps_ss(A, B), L, n_starts=120, seed=1)
    modes_g = assembly_modes(three_rps(A, B), L, n_starts=120, seed=1)
    assert len(modes_ss) == len(modes_g) == 8
    P_ss = sorted(tuple(np.round(s.pose("platform")[1], 7)) for s in modes_ss)
    P_g = sorted(tuple(np.round(s.pose("platform")[1], 7)) for s in modes_g)
    assert np.allclose(P_ss, P_g, atol=1e-6)
    zs = sorted(p[2] for p in P_ss)
    assert np.allclose(zs, sorted(-z for z in zs), atol=1e-6)           # mirror pairs
    for s in modes_ss:
        th = _theta(s)
        assert np.abs(_eta(th, [L["l1"], L["l2"], L["l3"]], A)).max() < 1e-10
        assert s.residual <= 1e-12
    assert any(np.abs(_theta(s) - SLIDE_THETA).max() < 1e-3 for s in modes_ss)


def _eta(th, l, a):
    """The slide's η₁, η₂, η₃ (written for b = 1)."""
    c, s = np.cos(th), np.sin(th)
    out = []
    for i, j in ((0, 1), (1, 2), (2, 0)):
        out.append(3 - 3 * a * a + l[i] ** 2 + l[j] ** 2 + l[i] * l[j] * c[i] * c[j] - 2 * l[i] * l[j] * s[i] * s[j]
                   - 3 * l[i] * c[i] - 3 * l[j] * c[j])
    return np.array(out)


@pytest.mark.slow
def test_symbolic_loop_equations_are_the_slides_eta():
    a, b = sp.symbols("a b", positive=True)
    Phi, q = constraint_equations(three_rps_ss(a, b))
    th = sp.symbols("theta1:4")
    l = sp.symbols("l1:4")
    c, s = [sp.cos(t) for t in th], [sp.sin(t) for t in th]
    for row, (i, j) in zip(Phi, ((0, 1), (1, 2), (2, 0))):
        eta_b = (3 * b ** 2 - 3 * a ** 2 + l[i] ** 2 + l[j] ** 2 + l[i] * l[j] * c[i] * c[j]
                 - 2 * l[i] * l[j] * s[i] * s[j] - 3 * b * l[i] * c[i] - 3 * b * l[j] * c[j])
        assert sp.simplify(sp.expand_trig(row - eta_b)) == 0
        # for b = 1 this is the slide's η exactly
        eta_slide = (3 - 3 * a ** 2 + l[i] ** 2 + l[j] ** 2 + l[i] * l[j] * c[i] * c[j]
                     - 2 * l[i] * l[j] * s[i] * s[j] - 3 * l[i] * c[i] - 3 * l[j] * c[j])
        assert sp.simplify(row.subs(b, 1) - eta_slide) == 0


def test_mobility_is_three_by_both_counts():
    for m in (three_rps(A, B), three_rps_ss(A, B)):
        r = mobility(m)
        assert r.grubler == 3 and r.rank_mobility == 3 and not r.planar
    r = mobility(three_rps(A, B))
    assert (r.n_bodies, r.n_joints, sum(r.freedoms)) == (8, 9, 15)       # the lecture's N, J, Σf
