"""Grid continuation (linkwork.loops.grid): one assembly mode over a grid of actuated values.

The reference is the five-bar's closed form, independent of the solver: with the elbows
B1 = l1 (cos θ1, sin θ1), B2 = (d, 0) + l1 (cos θ2, sin θ2), the distal links meet iff
|B1 − B2| ≤ 2 l2 (both modes exist there), and the mode of a configuration is the sign of the
elbow cross product (P − B1) × (P − B2), computed from the link positions P = B_i + l2 (cos(θ_i + φ_i), …).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import linkwork as lw
from linkwork.errors import ConvergenceError, InputError
from linkwork.io import load_mechanism
from linkwork.loops import LoopWarning, SingularityWarning
from linkwork.loops.grid import GridSolution, revolute_columns, solve_grid, wrap_angles
from linkwork.loops.scaling import scaled_mechanism

REPRO = Path(__file__).parent / "data" / "repro"
D, L1, L2 = 1.0, 1.0, 1.2          # the five_bar.toml parameters
T1, T2 = (0.8, 2.8), (0.3, 2.3)    # the issue's grid ranges


@pytest.fixture(scope="module")
def five_bar():
    return load_mechanism(REPRO / "five_bar.toml")


def elbows(t1, t2, k=1.0):
    B1 = k * L1 * np.stack([np.cos(t1), np.sin(t1)], -1)
    B2 = k * np.array([D, 0.0]) + k * L1 * np.stack([np.cos(t2), np.sin(t2)], -1)
    return B1, B2


def assembles(t1, t2):
    """The closed-form truth: the distal links can meet (either mode)."""
    B1, B2 = elbows(t1, t2)
    return np.linalg.norm(B1 - B2, axis=-1) < 2 * L2


def elbow_sign(t1, t2, phi1, phi2, k=1.0):
    """sign (P − B1) × (P − B2) from the link positions, and the closure gap |P1 − P2|."""
    B1, B2 = elbows(t1, t2, k)
    P1 = B1 + k * L2 * np.stack([np.cos(t1 + phi1), np.sin(t1 + phi1)], -1)
    P2 = B2 + k * L2 * np.stack([np.cos(t2 + phi2), np.sin(t2 + phi2)], -1)
    a, b = P1 - B1, P1 - B2
    return np.sign(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]), np.abs(P1 - P2).max(-1)


def check_one_mode(t1, t2, q, ok, k=1.0, marked=True):
    """Every assembled sample closes the loop and is in the same mode; no wrapped angle beyond π."""
    s, gap = elbow_sign(t1[ok], t2[ok], q[..., 2][ok], q[..., 3][ok], k)
    assert gap.max() < 1e-9 * k
    assert len(np.unique(s)) == 1 and s[0] != 0
    assert np.abs(q[ok]).max() <= np.pi
    assert not marked or np.isnan(q[~ok][:, 2:]).all()
    return s[0]


def axes(n):
    return np.linspace(*T1, n), np.linspace(*T2, n)


def test_five_bar_issue_grid_holds_one_mode(five_bar):
    a1, a2 = axes(41)
    t1, t2 = np.meshgrid(a1, a2, indexing="ij")
    # the bug: each sample solved on its own from the home mixes the two modes
    plain = lw.solve(five_bar, {"theta1": t1.ravel(), "theta2": t2.ravel()}, raise_on_failure=False)
    ok0 = np.asarray(plain.converged, bool)
    s0, _ = elbow_sign(t1.ravel()[ok0], t2.ravel()[ok0], plain.q_tree[ok0, 2], plain.q_tree[ok0, 3])
    assert len(np.unique(s0)) == 2
    # continuation: one mode, every sample where the closed form says the links meet, angles wrapped
    sol = solve_grid(five_bar, {"theta1": a1, "theta2": a2})
    assert isinstance(sol, GridSolution) and sol.grid_shape == (41, 41) and sol.q_tree.shape == (41, 41, 4)
    truth = assembles(t1, t2)
    assert truth.sum() == 1496
    np.testing.assert_array_equal(sol.converged, truth)
    home = check_one_mode(t1, t2, sol.q_tree, sol.converged)
    assert home == elbow_sign(np.array(1.8), np.array(1.34), np.array(-0.88), np.array(0.88))[0]
    assert sol.mode[truth].tolist() == [1] * 1496 and (sol.mode[~truth] == 0).all()
    # the actuated columns are the grid itself; the tree of parents reaches the seed from every sample
    np.testing.assert_array_equal(sol.q_tree[..., 0], t1)
    par = sol.parent.ravel()
    assert par[np.ravel_multi_index(sol.seed, sol.grid_shape)] == -1
    assert (par[sol.converged.ravel()] >= 0).sum() == 1495


def test_sweep_of_a_loop_grid_uses_continuation(five_bar):
    a1, a2 = axes(9)
    t1, t2 = np.meshgrid(a1, a2, indexing="ij")
    with pytest.warns(LoopWarning, match="not reached from the seed's assembly mode"):
        res = lw.sweep(five_bar, {"theta1": (*T1, 9), "theta2": (*T2, 9)}, outputs=["q", "P"], chunk=30,
                       progress=False)
    ok = res["converged"]
    np.testing.assert_array_equal(ok, assembles(t1, t2).ravel())
    q = res["q"]
    check_one_mode(t1.ravel(), t2.ravel(), q, ok)
    # the same numbers as the grid solved at once (the chunks take their rows of one fill)
    sol = solve_grid(five_bar, {"theta1": a1, "theta2": a2})
    np.testing.assert_array_equal(np.nan_to_num(q, nan=7.0), np.nan_to_num(sol.q_tree.reshape(-1, 4), nan=7.0))
    # the point P from the tree's kinematics agrees with the closed form of the solved angles
    B1, _ = elbows(t1.ravel(), t2.ravel())
    ang = t1.ravel() + q[:, 2]
    P = B1 + L2 * np.stack([np.cos(ang), np.sin(ang)], -1)
    np.testing.assert_allclose(res["P.p"][ok][:, :2], P[ok], rtol=0, atol=1e-12)
    # a one-range sweep keeps its behaviour (no grid continuation)
    from linkwork.sweep.chunk import is_loop_grid
    from linkwork.sweep.inputs import Grid
    from linkwork.sweep.plan import ChunkPlan
    cp = ChunkPlan("loop", (), None, "numpy", None, ("theta1", "theta2"), 0)
    assert is_loop_grid(cp, Grid(("theta1", "theta2"), ((0, 0.0, 1.0, 3), (1, 0.0, 1.0, 4)), ()))
    assert not is_loop_grid(cp, Grid(("theta1", "theta2"), ((0, 0.0, 1.0, 3), (1, 0.0, 1.0, 1)), ()))
    assert not is_loop_grid(cp, Grid(("theta1", "theta2"), ((0, 0.0, 1.0, 3),), ((1, 0.5),)))


def test_other_mode_seed_and_labels(five_bar):
    a1, a2 = axes(7)
    t1, t2 = np.meshgrid(a1, a2, indexing="ij")
    up = solve_grid(five_bar, {"theta1": a1, "theta2": a2})
    # a guess in the elbow-down mode at the home's cranks (the closed form: P mirrored in the line B1 B2)
    B1, B2 = elbows(np.array(1.8), np.array(1.34))
    P = B1 + L2 * np.array([np.cos(1.8 - 0.88), np.sin(1.8 - 0.88)])
    u = (B2 - B1) / np.linalg.norm(B2 - B1)
    Pm = B1 + 2 * ((P - B1) @ u) * u - (P - B1)
    phi = [np.arctan2(*(Pm - B)[::-1]) - t for B, t in ((B1, 1.8), (B2, 1.34))]
    s_seed = elbow_sign(np.array(1.8), np.array(1.34), phi[0], phi[1])[0]
    down = solve_grid(five_bar, {"theta1": a1, "theta2": a2}, guess={"theta1": 1.8, "theta2": 1.34,
                                                                     "phi1": phi[0], "phi2": phi[1]})
    assert check_one_mode(t1, t2, up.q_tree, up.converged) == -check_one_mode(t1, t2, down.q_tree, down.converged)
    assert check_one_mode(t1, t2, down.q_tree, down.converged) == s_seed
    np.testing.assert_array_equal(down.converged, up.converged)
    # an explicit seed index; labels: +1 reached, 0 outside the workspace (nothing assembles there)
    lab = solve_grid(five_bar, {"theta1": a1, "theta2": a2}, seed=(5, 5), label_others=True)
    assert lab.seed == (5, 5)
    np.testing.assert_array_equal(lab.mode, np.where(assembles(t1, t2), 1, 0))
    np.testing.assert_allclose(lab.q_tree[lab.converged], up.q_tree[up.converged], rtol=0, atol=1e-9)


def test_a_singularity_splits_the_grid_and_the_cut_off_part_is_marked(five_bar):
    """Forbidding the near-singular samples (a large sing_tol) cuts the grid: the part beyond is not filled
    from the other mode; labelled, it shows which mode each of its samples assembles in on its own."""
    a1, a2 = axes(11)
    t1, t2 = np.meshgrid(a1, a2, indexing="ij")
    sol = solve_grid(five_bar, {"theta1": a1, "theta2": a2}, sing_tol=0.3, label_others=True)
    ok = sol.converged
    assert 0 < ok.sum() < assembles(t1, t2).sum()
    assert np.isnan(sol.q_tree[sol.mode == 0][:, 2:]).all() and (sol.mode[ok] == 1).all()
    others = ~ok & (sol.mode != 0)
    assert set(np.unique(sol.mode[others]).tolist()) <= {-1, 2}
    s = elbow_sign(t1[others], t2[others], sol.q_tree[others][:, 2], sol.q_tree[others][:, 3])[0]
    home = check_one_mode(t1, t2, sol.q_tree, ok, marked=False)
    np.testing.assert_array_equal(s == home, sol.mode[others] == 2)


def test_one_range_grid_equals_follow():
    fb = lw.mechanisms.four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)
    path = np.linspace(0.0, 2 * np.pi, 37)
    walk = lw.follow(fb, {"theta2": path})
    sol = solve_grid(fb, {"theta2": path})
    assert sol.converged.all() and sol.grid_shape == (37,)
    lm = sol.model
    rc = revolute_columns(lm)
    want = walk.q_tree.copy()
    want[:, rc] = wrap_angles(want[:, rc])
    np.testing.assert_allclose(sol.q_tree, want, rtol=0, atol=1e-10)
    assert np.abs(sol.q_tree[:, rc]).max() <= np.pi


@pytest.mark.slow
def test_distance_coupler_four_bar_full_turn():
    """The repro 4-bar with a distance coupler, where the output link reverses: all 181 samples, as follow."""
    m = load_mechanism(REPRO / "fourbar_dist.toml")
    name = m.compile().actuated_names[0]
    path = np.linspace(0.0, 2 * np.pi, 181)
    sol = solve_grid(m, {name: path})
    with warnings.catch_warnings():
        warnings.simplefilter("error", SingularityWarning)
        walk = lw.follow(m, {name: path})
    assert sol.converged.all()
    rc = revolute_columns(sol.model)
    want = walk.q_tree.copy()
    want[:, rc] = wrap_angles(want[:, rc])
    d = np.abs(sol.q_tree - want)
    d[:, rc] = np.minimum(d[:, rc], 2 * np.pi - d[:, rc])      # ±π are one angle
    assert d.max() < 1e-9


def test_scale_invariance(five_bar):
    a1, a2 = axes(9)
    t1, t2 = np.meshgrid(a1, a2, indexing="ij")
    ref = solve_grid(five_bar, {"theta1": a1, "theta2": a2})
    for k in (1e-3, 1e3):
        sol = solve_grid(scaled_mechanism(five_bar, k), {"theta1": a1, "theta2": a2})
        np.testing.assert_array_equal(sol.converged, ref.converged)
        np.testing.assert_allclose(sol.q_tree[ref.converged], ref.q_tree[ref.converged], rtol=0, atol=1e-9)
        check_one_mode(t1, t2, sol.q_tree, sol.converged, k)


def test_wrap_angles_and_errors(five_bar):
    x = np.array([-3 * np.pi, -np.pi, -np.pi + 1e-3, 0.0, np.pi, 7.0, -8.759])
    w = wrap_angles(x)
    assert (w > -np.pi).all() and (w <= np.pi).all()
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(x), atol=1e-12)
    a1, a2 = axes(3)
    with pytest.raises(InputError, match="every actuated input"):
        solve_grid(five_bar, {"theta1": a1})
    with pytest.raises(InputError, match="1-D array"):
        solve_grid(five_bar, {"theta1": np.zeros((2, 2)), "theta2": a2})
    with pytest.raises(InputError, match="not an index"):
        solve_grid(five_bar, {"theta1": a1, "theta2": a2}, seed=(3, 0))
    with pytest.raises(ConvergenceError, match=r"\|Φ\|∞"):      # the seed is far outside the workspace
        solve_grid(five_bar, {"theta1": [4.0], "theta2": [0.0]})
    held = solve_grid(five_bar, {"theta1": a1, "theta2": 1.34})
    assert held.grid_shape == (3,) and (held.q_tree[:, 1] == 1.34).all()


def test_command_line_grid_of_the_issue(tmp_path, capsys):
    """`linkwork sweep five_bar.toml --range theta1=0.8:2.8:41 theta2=0.3:2.3:41`: one mode, wrapped angles."""
    from linkwork.cli import main
    out = tmp_path / "fb.csv"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LoopWarning)
        rc = main(["sweep", str(REPRO / "five_bar.toml"), "--range", "theta1=0.8:2.8:41", "theta2=0.3:2.3:41",
                   "-o", str(out), "--quiet"])
    assert rc in (0, None)
    tab = np.genfromtxt(out, delimiter=",", names=True)
    assert len(tab) == 41 * 41
    ok = np.isfinite(tab["phi1"])
    np.testing.assert_array_equal(ok, assembles(tab["theta1"], tab["theta2"]))
    q = np.stack([tab[k] for k in ("theta1", "theta2", "phi1", "phi2")], -1)
    home = check_one_mode(tab["theta1"], tab["theta2"], q, ok)
    assert home == elbow_sign(np.array(1.8), np.array(1.34), np.array(-0.88), np.array(0.88))[0]
    B1, _ = elbows(tab["theta1"][ok], tab["theta2"][ok])
    ang = tab["theta1"][ok] + tab["phi1"][ok]
    np.testing.assert_allclose(np.stack([tab["Px"][ok], tab["Py"][ok]], -1),
                               B1 + L2 * np.stack([np.cos(ang), np.sin(ang)], -1), rtol=0, atol=1e-12)


@pytest.mark.slow
def test_seed_outside_the_workspace_falls_back_to_the_nearest_assembled_sample(five_bar):
    a1, a2 = axes(9)
    t1, t2 = np.meshgrid(a1, a2, indexing="ij")
    assert not assembles(np.array(2.8), np.array(0.3))           # the corner nearest the guess
    sol = solve_grid(five_bar, {"theta1": a1, "theta2": a2}, guess={"theta1": 2.8, "theta2": 0.3, "phi1": -0.88,
                                                                    "phi2": 0.88})
    assert sol.seed != (8, 0) and sol.converged[sol.seed]
    np.testing.assert_array_equal(sol.converged, assembles(t1, t2))
    check_one_mode(t1, t2, sol.q_tree, sol.converged)
    with pytest.raises(ConvergenceError, match="does not assemble"):      # an explicit seed is not moved
        solve_grid(five_bar, {"theta1": a1, "theta2": a2}, seed=(8, 0))
    # a grid entirely outside the workspace: the sweep marks every sample, as before
    with pytest.warns(LoopWarning, match="9 of 9 samples did not assemble"):
        res = lw.sweep(five_bar, {"theta1": (4.0, 4.2, 3), "theta2": (0.0, 0.1, 3)}, outputs=["q"], progress=False)
    assert not res["converged"].any() and np.isnan(res["q"][:, 2:]).all()
    np.testing.assert_allclose(res["q"][:, 0], np.repeat([4.0, 4.1, 4.2], 3))


@pytest.mark.slow
def test_three_dimensional_grid_of_the_3rps():
    """An n-D grid: the SS-pair 3-RPS over (l1, l2, l3); near the home every sample solved on its own is in the
    home's mode, so the fill must find exactly those samples and the same platform positions."""
    rps = lw.mechanisms.three_rps_ss(0.7, 1.0)
    ax = np.linspace(0.7, 1.4, 6)
    sol = solve_grid(rps, {"l1": ax, "l2": ax, "l3": ax})
    assert sol.grid_shape == (6, 6, 6) and sol.q_tree.shape == (6, 6, 6, sol.model.tree.nq)
    L = np.meshgrid(ax, ax, ax, indexing="ij")
    plain = lw.solve(rps, {"l1": L[0].ravel(), "l2": L[1].ravel(), "l3": L[2].ravel()}, raise_on_failure=False)
    ok = np.asarray(plain.converged, bool).reshape(6, 6, 6)
    np.testing.assert_array_equal(sol.converged, ok)
    assert 100 < ok.sum() < 216
    got = lw.LoopSolution(sol.model, sol.q_tree[ok], sol.residual[ok], sol.iterations[ok], sol.converged[ok])
    np.testing.assert_allclose(got.point("platform"), plain.point("platform").reshape(6, 6, 6, 3)[ok],
                               rtol=0, atol=1e-10)
    rc = revolute_columns(sol.model)
    assert rc and np.abs(sol.q_tree[ok][:, rc]).max() <= np.pi
