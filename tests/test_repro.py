"""Regression cases of issue 10 (the hand-written mechanisms of ``tests/data/repro``, the 3-RPS guesses).

Oracles: closed forms (the four-bar's circle intersection, the RSSR's cos(ψ − α) = K, the offset
slider-crank), the modes found by assembly_modes, and the lecture's fsolve answer.
"""

import warnings
from pathlib import Path

import numpy as np
import pytest

import linkwork as lw
from linkwork.io.mechfile.reader import load_mechanism
from linkwork.loops import SingularityWarning
from linkwork.loops.solver import canonical
from linkwork.mechanisms.parallel import four_bar, three_rps

REPRO = Path(__file__).parent / "data" / "repro"
COUNTS = (37, 73, 181, 361)


def _wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


def _follow_quiet(m, path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", SingularityWarning)      # a stop fails the test
        return lw.follow(m, path)


def _fourbar_theta4(th2, sign):
    """Rocker angle of the 4-bar ground 4, crank 1, coupler 3, rocker 3.5 (C = D + 3.5 e(θ4), |C − B| = 3):
    (D − B)·e = (9 − 3.5² − |D − B|²) / 7, so θ4 = β + π ± acos(·) with D − B = ρ e(β)."""
    B = np.stack([np.cos(th2), np.sin(th2)], -1)
    DB = np.array([4.0, 0.0]) - B
    rho = np.linalg.norm(DB, axis=-1)
    beta = np.arctan2(DB[..., 1], DB[..., 0])
    return beta + np.pi + sign * np.arccos(-(9.0 - 12.25 - rho ** 2) / (7.0 * rho))


def _rssr_psi(theta, sign, r=0.1, c=0.4, L=0.65):
    """RSSR rocker angle: A = r e(θ), B = (0.2, 0.8 + c cos ψ, 0.3 + c sin ψ), |A − B| = L gives
    u cos ψ + w sin ψ = K / (2c) with u = 0.8 − r sin θ, w = 0.3, x = 0.2 − r cos θ."""
    u, w, x = 0.8 - r * np.sin(theta), 0.3, 0.2 - r * np.cos(theta)
    K = L ** 2 - x ** 2 - u ** 2 - w ** 2 - c ** 2
    return np.arctan2(w, u) + sign * np.arccos(K / (2 * c * np.hypot(u, w)))


#: (file, the crank, the output coordinate, its closed form (crank angle, branch sign)) of the follow cases
BRANCH_CASES = {"fourbar_dist": ("fourbar_dist.toml", "theta2", "theta4", _fourbar_theta4),
                "rssr": ("rssr.toml", "theta", "psi", _rssr_psi)}


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("case", sorted(BRANCH_CASES))
def test_follow_keeps_every_sample_on_one_branch(case, n):
    file, crank, out, closed_form = BRANCH_CASES[case]
    m = load_mechanism(REPRO / file)
    th = np.linspace(0.0, 2 * np.pi, n)
    sol = _follow_quiet(m, {crank: th})
    assert sol.stopped_at is None and sol.q_tree.shape[0] == n
    y = np.asarray(sol.q[out])
    got = [np.abs(_wrap(y - closed_form(th, s))).max() for s in (1.0, -1.0)]
    assert min(got) < 1e-9 and max(got) > 0.5           # all on one closed-form branch, not the other


def test_follow_still_stops_at_a_dead_point_and_at_a_branch_point():
    # non-Grashof 4-bar: the crank's limit θ2 = acos((4 + 16 − 4.5²)/16); every sample before it is kept
    lim = np.arccos((4.0 + 16.0 - 20.25) / 16.0)
    for n in (37, 60, 181):
        th = np.linspace(0.5, np.pi, n)
        with pytest.warns(SingularityWarning, match="follow stopped"):
            sol = lw.follow(four_bar(4.0, 2.0, 2.0, 2.5, theta2_home=0.5), {"theta2": th})
        assert sol.stopped_at == int(np.sum(th < lim))
    # a parallelogram (change point at θ2 = π: the two branches cross): the walk stops there
    for n in (37, 180):
        th = np.linspace(0.5, np.pi + 0.6, n)
        with pytest.warns(SingularityWarning, match="branch point"):
            sol = lw.follow(four_bar(2.0, 1.0, 2.0, 1.0, theta2_home=0.5), {"theta2": th})
        assert sol.stopped_at == int(np.sum(th < np.pi))


def test_offset_slider_crank_equals_its_closed_form():
    m = load_mechanism(REPRO / "offset_slider_crank.toml")
    th = np.linspace(0.0, 2 * np.pi, 73)
    sol = _follow_quiet(m, {"theta": th})
    r, L, e = 0.1, 0.35, 0.04
    assert np.allclose(sol.q["s"], r * np.cos(th) + np.sqrt(L ** 2 - (r * np.sin(th) - e) ** 2), atol=1e-12)


def test_watt2_follows_a_full_crank_turn_and_closes():
    m = load_mechanism(REPRO / "watt2.toml")
    sol = _follow_quiet(m, {"theta2": 1.05 + np.linspace(0.0, 2 * np.pi, 73)})
    assert sol.q_tree.shape[0] == 73
    assert np.abs(sol.model.phi(sol.q_tree)).max() < 1e-10
    assert np.allclose(_wrap(sol.q_tree[-1] - sol.q_tree[0]), 0.0, atol=1e-8)      # back to the start


# ----------------------------------------------------------------------------- guesses mean "near this"
LENGTHS = {"l1": 1.2, "l2": 1.0, "l3": 0.8}
THETAS = ("theta1", "theta2", "theta3")


def test_the_issue_guess_gives_the_lecture_answer():
    """The issue's example: a guess of just the θ's near the lecture's fsolve answer (1.236, 1.348, 0.217)."""
    sol = lw.solve(three_rps(0.7, 1.0), LENGTHS, guess={"theta1": 1.2, "theta2": 1.3, "theta3": 0.2})
    assert np.round([float(sol.q[k]) for k in THETAS], 3).tolist() == [1.236, 1.348, 0.217]


def test_a_guess_of_the_rounded_thetas_returns_that_mode():
    m = three_rps(0.7, 1.0)
    modes = lw.assembly_modes(m, LENGTHS)
    assert len(modes) == 8                                     # the lecture's 8 real modes
    cols = [modes[0].model.q_names.index(k) for k in THETAS]
    for mode in modes:
        guess = {k: round(float(mode.q[k]), 1) for k in THETAS}
        sol = lw.solve(m, LENGTHS, guess=guess)
        got = canonical(sol.model, sol.q_tree)[cols]
        others = [np.abs(_wrap(got - o.q_tree[cols])).max() for o in modes]
        assert int(np.argmin(others)) == modes.index(mode) and min(others) < 1e-9, guess


# ----------------------------------------------------------------------------- near-singular rates warn
def _five_bar_near_collinear(eps, th1=2.2):
    """Cranks such that the elbows are 2 l2 (1 − eps) apart: the distal links almost collinear (a direct
    singularity at eps = 0).  Elbow 2 = (1, 0) + e(t) with |elbow 2 − elbow 1| = D:
    cos(t − ∠w) = (1 + |w|² − D²) / (2|w|), w = elbow 1 − (1, 0)."""
    w = np.array([np.cos(th1) - 1.0, np.sin(th1)])
    rho, D = np.linalg.norm(w), 2.4 * (1 - eps)
    return th1, float(np.arctan2(w[1], w[0]) - np.arccos((1 + rho ** 2 - D ** 2) / (2 * rho)))


def test_five_bar_near_a_direct_singularity_warns_before_the_rates_blow_up():
    from linkwork.loops.scaling import scaled_mechanism
    m = load_mechanism(REPRO / "five_bar.toml")
    th1, th2 = _five_bar_near_collinear(1e-10)
    sol = lw.solve(m, {"theta1": th1, "theta2": th2}, guess={"phi1": -0.3, "phi2": 0.3, "pe": 0.0})
    assert abs(abs(float(sol.q["pe"])) - np.pi) < 1e-3                  # distal links folded in line
    rep = lw.loops.classify_singularity(sol.model, sol.q_tree)
    assert not rep.direct and rep.conditioning < 1e-3 and "near a direct singularity" in rep.describe()
    with pytest.warns(SingularityWarning, match="near a direct singularity"):
        mot = lw.loops.motion(sol, {"theta1": 1.0, "theta2": 0.0})
    assert abs(float(mot.qd["phi1"])) > 1e3                             # the rate the issue saw, now warned
    # the same configuration at other scales has the same (scale-free) conditioning
    conds = []
    for k in (1e-3, 1e3):
        mk = scaled_mechanism(m, k)
        solk = lw.solve(mk, {"theta1": th1, "theta2": th2}, guess=sol.q_tree)
        conds.append(float(lw.loops.classify_singularity(solk.model, solk.q_tree).conditioning))
    assert np.allclose(conds, float(rep.conditioning), rtol=1e-4)
    # away from it: no warning, "not singular"
    home = lw.solve(m, {"theta1": 1.8, "theta2": 1.34})
    with warnings.catch_warnings():
        warnings.simplefilter("error", SingularityWarning)
        lw.loops.motion(home, {"theta1": 1.0, "theta2": 0.0})
    assert lw.loops.classify_singularity(home.model, home.q_tree).describe() == "not singular"


def test_equilibrated_conditioning_matches_a_hand_computed_case():
    from linkwork.loops.singularities import equilibrated
    M = np.array([[1e3, 1e3], [1e-3, 2e-3]])                 # rows in different units
    E = equilibrated(M)
    assert np.allclose(E, [[1.0, 1.0], [0.5, 1.0]])        # rows over 1e3, 2e-3; columns then over 1
    s = np.linalg.svd(E, compute_uv=False)
    # EᵀE = [[1.25, 1.5], [1.5, 2]]: trace 3.25, determinant 0.25
    lo, hi = (3.25 - np.sqrt(3.25 ** 2 - 1.0)) / 2, (3.25 + np.sqrt(3.25 ** 2 - 1.0)) / 2
    assert np.isclose(s[-1] / s[0], np.sqrt(lo / hi))
    assert np.isclose(np.linalg.svd(equilibrated(M * [[1e6], [1.0]]) , compute_uv=False)[-1], s[-1])   # row units drop out
