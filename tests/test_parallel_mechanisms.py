"""Stewart–Gough 6-UPS, planar 3-RPR and delta robot: closed-form inverse kinematics as the
oracle for the (numerical) forward solve, and the rate checks of helpers.fd_check."""

from __future__ import annotations

import numpy as np

from linkwork.loops import assembly_modes, solve
from linkwork.mechanisms.parallel import delta_robot, planar_3rpr, stewart_gough
from linkwork.mobility import mobility
from linkwork.so3 import rot_z, rpy_to_R
from helpers import fd_check

ANG_B = np.deg2rad([0, 10, 120, 130, 240, 250])
ANG_P = np.deg2rad([-20, 40, 100, 160, 220, 280])
BASE = np.stack([np.cos(ANG_B), np.sin(ANG_B), 0 * ANG_B], 1)
PLAT = 0.6 * np.stack([np.cos(ANG_P), np.sin(ANG_P), 0 * ANG_P], 1)


def _sg_lengths(R, p):
    """Inverse kinematics: l_i = |p + R P_i − B_i| (batched over poses)."""
    S = p[..., None, :] + np.einsum("...ij,kj->...ki", R, PLAT)
    L = np.linalg.norm(S - BASE, axis=-1)
    return {f"l{i + 1}": L[..., i] for i in range(6)}


def test_stewart_gough_forward_kinematics_inverts_the_closed_form_inverse():
    m = stewart_gough(BASE, PLAT)
    rng = np.random.default_rng(0)
    R = rpy_to_R(0.15 * rng.normal(size=(5, 3)))
    p = np.array([0.0, 0.0, 1.0]) + 0.08 * rng.normal(size=(5, 3))
    sol = solve(m, _sg_lengths(R, p))              # batched over 5 poses, from the home guess
    Rs, ps = sol.pose("platform")
    assert np.allclose(Rs, R, atol=1e-10) and np.allclose(ps, p, atol=1e-10)
    for i in range(6):                             # every leg joins base point i to platform point i
        assert np.allclose(sol.point(f"P{i + 1}"), ps + np.einsum("...ij,j->...i", Rs, PLAT[i]), atol=1e-12)


def test_stewart_gough_rates_and_mobility():
    m = stewart_gough(BASE, PLAT)
    r = mobility(m)
    assert r.grubler == 6 and r.rank_mobility == 6
    L0 = _sg_lengths(rpy_to_R(np.array([0.05, -0.1, 0.2])), np.array([0.03, -0.02, 1.02]))
    rng = np.random.default_rng(1)
    fd_check(m, L0, {k: 0.1 * rng.normal() for k in L0}, {k: 0.1 * rng.normal() for k in L0})


def test_stewart_gough_leg_rates_are_the_platform_twist_projected():
    """l̇_i = u_i · (v + ω × R P_i), u_i the unit leg direction — the classic inverse Jacobian."""
    m = stewart_gough(BASE, PLAT)
    L0 = _sg_lengths(rpy_to_R(np.array([0.1, 0.0, -0.1])), np.array([0.0, 0.05, 0.98]))
    sol = solve(m, L0)
    rng = np.random.default_rng(2)
    ld = {k: rng.normal() for k in L0}
    f = sol.motion(ld).frame("platform")
    R, p = sol.pose("platform")
    for i in range(6):
        rp = R @ PLAT[i]
        u = p + rp - BASE[i]
        u /= np.linalg.norm(u)
        assert np.isclose(u @ (f.pd + np.cross(f.w_space, rp)), ld[f"l{i + 1}"], atol=1e-10)


B3 = np.array([[0.0, 0.0], [2.0, 0.0], [0.5, 1.8]])
P3 = np.array([[-0.3, -0.2], [0.3, -0.2], [0.0, 0.3]])


def _rpr_lengths(x, y, phi):
    R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    return {f"rho{i + 1}": float(np.hypot(*(np.array([x, y]) + R @ P3[i] - B3[i]))) for i in range(3)}


def test_planar_3rpr_forward_kinematics_and_modes():
    m = planar_3rpr(B3, P3)
    x, y, phi = 1.0, 0.5, -0.2       # a well-conditioned pose (σ_min(Φ_p)/|Φ_q| ≈ 0.05)
    sol = solve(m, _rpr_lengths(x, y, phi))
    R, p = sol.pose("platform")
    assert np.allclose(p, [x, y, 0], atol=1e-10) and np.allclose(R, rot_z(phi), atol=1e-10)
    modes = assembly_modes(m, _rpr_lengths(x, y, phi), n_starts=150, seed=0)
    # at most 6 real assembly modes (a sextic); the pose we started from is one of them
    assert 1 <= len(modes) <= 6 and len(modes) % 2 == 0
    assert any(np.allclose(s.pose("platform")[1], [x, y, 0], atol=1e-8) for s in modes)
    for s in modes:
        Rm, pm = s.pose("platform")
        for i in range(3):
            S = pm[:2] + Rm[:2, :2] @ P3[i]
            assert np.isclose(np.hypot(*(S - B3[i])), _rpr_lengths(x, y, phi)[f"rho{i + 1}"], atol=1e-10)


def test_planar_3rpr_mobility_and_rates():
    m = planar_3rpr(B3, P3)
    r = mobility(m)
    assert r.planar and r.grubler == 3 and r.rank_mobility == 3 and r.grubler_spatial != 3
    fd_check(m, _rpr_lengths(1.0, 0.5, -0.2), {"rho1": 0.3, "rho2": -0.2, "rho3": 0.1},
             {"rho1": 0.0, "rho2": 0.5, "rho3": -0.3})


def test_delta_robot():
    rb, rp, lu, ll = 0.2, 0.05, 0.3, 0.6
    m = delta_robot(rb, rp, lu, ll)
    r = mobility(m)
    assert r.grubler == 3 and r.rank_mobility == 3
    th = np.array([0.3, 0.2, 0.4])
    sol = solve(m, {f"theta{i + 1}": th[i] for i in range(3)})
    R, c = sol.pose("platform")
    assert np.allclose(R, np.eye(3), atol=1e-10)            # the parallelograms keep it translating
    for i in range(3):                                      # classic delta: |c + r_p r̂ − E_i| = lower
        ph = 2 * np.pi * i / 3
        rh = np.array([np.cos(ph), np.sin(ph), 0.0])
        E = (rb + lu * np.cos(th[i])) * rh - np.array([0, 0, lu * np.sin(th[i])])
        assert np.isclose(np.linalg.norm(c + rp * rh - E), ll, atol=1e-10)
    fd_check(m, {f"theta{i + 1}": th[i] for i in range(3)}, {"theta1": 1.0, "theta2": -0.5, "theta3": 0.2},
             {"theta1": 0.0, "theta2": 0.3, "theta3": -1.0})
