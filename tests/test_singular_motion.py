"""motion() at a direct singularity that the solve stopped short of (issue 13, item 3).

The change-point 4-bar (ground 4, crank 2, coupler 3, rocker 3: s + l = p + q) has a double root at
θ2 = π, where coupler and rocker lie in line and two branches cross.  LM converges linearly there and
stops ~1e-6 rad short with |Φ| ~ 6e-13, where σ_min/|Φ_q| ≈ 9e-7 passes the rank test (1e-8): motion()
used to return φ̇3 = −0.667, a rate of neither branch (the branch tends to −1.138).  The reference here
is the closed form (circle intersection) and central differences of solved positions.
"""

import warnings

import numpy as np
import pytest

from linkwork.errors import InputError, SingularityError
from linkwork.loops import SingularityWarning, motion, solve
from linkwork.loops.scaling import scaled_mechanism
from linkwork.loops.singularities import RATE_TOL, rate_uncertainty
from linkwork.mechanisms.parallel import four_bar, slider_crank


def change_point(k=1.0):
    return four_bar(4.0 * k, 2.0 * k, 3.0 * k, 3.0 * k)


def closed_form(th2, sign):
    """(θ2, φ3, θ4) of the change-point 4-bar from the two circles about B and D (radius 3)."""
    B, D = 2.0 * np.array([np.cos(th2), np.sin(th2)]), np.array([4.0, 0.0])
    d = np.linalg.norm(D - B)
    u = (D - B) / d
    C = B + d / 2 * u + sign * np.sqrt(max(9.0 - d * d / 4, 0.0)) * np.array([-u[1], u[0]])
    th3, th4 = np.arctan2(C[1] - B[1], C[0] - B[0]), np.arctan2(C[1] - D[1], C[0] - D[0])
    return np.array([th2, th3 - th2, th4])


def branch_rate(sol, th2):
    """q̇ per unit θ̇2 of the closed-form branch that ``sol`` is on (central difference, step 1e-7)."""
    q = sol.q_tree
    err = [np.abs(np.angle(np.exp(1j * (closed_form(th2, s) - q)))).max() for s in (1, -1)]
    s = (1, -1)[int(np.argmin(err))]
    return (closed_form(th2 + 1e-7, s) - closed_form(th2 - 1e-7, s)) / 2e-7


@pytest.mark.parametrize("k", [1.0, 1e-3, 1e3])
def test_motion_at_the_double_root_raises_naming_the_sample_and_sigma(k):
    sol = solve(change_point(k), {"theta2": np.pi})
    assert bool(sol.converged) and float(sol.residual) > 1e-14           # stopped short, as the issue saw
    with pytest.raises(SingularityError, match=r"sample \(\): σ_min/\|Φ_q\| of Φ_p = 8\.\d+e-07.*not determined"):
        motion(sol, {"theta2": 1.0})
    # batched: the message names the singular sample's index
    sols = solve(change_point(k), {"theta2": np.array([2.0, 2.5, np.pi])})
    with pytest.raises(SingularityError, match=r"sample \(2,\)"):
        motion(sols, {"theta2": 1.0})


def test_the_rate_uncertainty_is_scale_free():
    hs = []
    for k in (1.0, 1e-3, 1e3):
        th = np.pi - np.array([1e-4, 1e-5, 1e-6, 0.0])
        sol = solve(change_point(k), {"theta2": th})
        hs.append(rate_uncertainty(sol.model, sol.q_tree))
    assert np.all(hs[0] > 0)
    for h in hs[1:]:
        assert np.allclose(h, hs[0], rtol=1e-6, atol=0)


def test_the_uncertainty_bounds_the_actual_rate_error_near_the_double_root():
    """h = L|Φ|/σ² is an upper estimate of the relative rate error against the closed form."""
    m = change_point()
    for eps in (1e-4, 1e-5, 1e-6):
        sol = solve(m, {"theta2": np.pi - eps})
        h = float(rate_uncertainty(sol.model, sol.q_tree))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularityWarning)
            qd = motion(sol, {"theta2": 1.0}, rate_tol=1.0).qd_tree
        ref = branch_rate(sol, np.pi - eps)
        err = np.abs(qd - ref).max() / np.abs(ref).max()
        assert err <= h, (eps, err, h)
        assert h < 30 * err + 1e-6, (eps, err, h)                      # and not wildly pessimistic
    # 1e-6 rad short: the rates are 21 % off the branch: not determined to rate_tol
    sol = solve(m, {"theta2": np.pi - 1e-6})
    with pytest.raises(SingularityError, match="within the solver's accuracy"):
        motion(sol, {"theta2": 1.0})


def test_near_the_double_root_it_warns_and_the_rates_are_still_the_branch():
    sol = solve(change_point(), {"theta2": np.pi - 1e-4})
    with pytest.warns(SingularityWarning, match="uncertain by"):
        qd = motion(sol, {"theta2": 1.0}).qd_tree
    assert np.allclose(qd, branch_rate(sol, np.pi - 1e-4), rtol=1e-4)


@pytest.mark.parametrize("th2", [1.0, 2.0, np.pi - 0.3, np.pi - 0.01])
def test_away_from_it_motion_agrees_with_finite_differences_of_solved_positions(th2):
    m = change_point()
    sol = solve(m, {"theta2": th2})
    with warnings.catch_warnings():
        warnings.simplefilter("error", SingularityWarning)             # regular: no warning at all
        qd = motion(sol, {"theta2": 1.0}).qd_tree
    assert float(rate_uncertainty(sol.model, sol.q_tree)) < 1e-6
    d = 1e-5
    qp, qm = (solve(m, {"theta2": th2 + s * d}, guess=sol).q_tree for s in (1, -1))
    fd = (qp - qm) / (2 * d)
    assert np.allclose(qd, fd, rtol=0, atol=1e-4 * np.abs(fd).max())
    assert np.allclose(qd, branch_rate(sol, th2), rtol=0, atol=1e-6 * np.abs(fd).max())


def test_regular_configurations_skip_the_perturbation_and_are_unchanged():
    for m, key, vals in ((four_bar(4.0, 1.0, 3.0, 3.5), "theta2", np.linspace(0, 2 * np.pi, 25)),
                         (slider_crank(1.0, 3.0), "theta", np.linspace(0, 2 * np.pi, 25)),
                         (scaled_mechanism(four_bar(4.0, 1.0, 3.0, 3.5), 1e-3), "theta2", np.linspace(0, 6, 7))):
        sol = solve(m, {key: vals})
        assert np.all(rate_uncertainty(sol.model, sol.q_tree) == 0.0)      # screened out: r/σ² ≤ 1e-7
        with warnings.catch_warnings():
            warnings.simplefilter("error", SingularityWarning)
            motion(sol, {key: 1.0}, {key: 0.0})


def test_rate_tol_is_checked_and_can_be_relaxed():
    sol = solve(change_point(), {"theta2": np.pi})
    for bad in (float("nan"), 0.0, -1.0, "x"):
        with pytest.raises(InputError, match="rate_tol"):
            motion(sol, {"theta2": 1.0}, rate_tol=bad)
    with pytest.warns(SingularityWarning, match="uncertain by"):
        motion(sol, {"theta2": 1.0}, rate_tol=10.0)                       # the caller takes the risk
    assert RATE_TOL == 1e-2


def test_a_sweep_through_the_double_root_gives_nan_rates_there_and_warns():
    from linkwork.sweep import sweep
    th = np.array([2.0, np.pi - 0.01, np.pi, 2.5])
    with pytest.warns(SingularityWarning, match="within the solver's accuracy"):
        res = sweep(change_point(), {"theta2": th}, qd={"theta2": 1.0}, outputs=["q", "qd"], progress=False)
    qd = np.asarray(res["qd"])
    assert np.isnan(qd[2, 1:]).all() and not np.isnan(qd[[0, 1, 3]]).any()
    assert np.asarray(res["converged"]).all()                               # positions kept: only rates NaN
    for i in (0, 1, 3):
        sol = solve(change_point(), {"theta2": th[i]}, guess=np.asarray(res["q"])[i])
        assert np.allclose(qd[i], branch_rate(sol, th[i]), rtol=0, atol=1e-6)
