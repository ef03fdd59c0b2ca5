"""The compiled closed-loop path and driven distances.

* Φ, Φ_q and the bias of the compiled path (``fast=True``: poses from linkwork.fast,
  Φ_q by the product rule from the joints' Jacobian columns) equal the reference
  (``fast=False``: Φ_q from n_q unit-rate recursions) to 1e-12 on every ready
  mechanism and on random closed mechanisms of every cut type;
* the compiled Levenberg–Marquardt gives the reference's iterates: the same
  iteration counts, converged/stalled flags, and solutions to rounding; a sample's
  result does not depend on the batch it is in, nor on the thread split;
* driven distances (``add_distance(..., actuated=True)``): Φ ≈ 0, Φ_q q̇ ≈ 0,
  Φ_q q̈ + b ≈ 0 and finite differences of positions along solved paths
  (``helpers.fd_check``); Φ_a = −2l; the joint-graph Stewart–Gough and the
  compact one give the same poses, twists and accelerations; bad input is refused.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import linkwork as lw
from linkwork import loops
from linkwork.loops import loopmodel, solver
from linkwork.errors import InputError, ModelError
from linkwork.loops import Mechanism, assembly_modes, constraint_jacobian, follow, solve
from linkwork.mechanisms.parallel import (
    delta_robot, four_bar, planar_3rpr, slider_crank, stewart_gough, stewart_gough_ss, three_rps, three_rps_ss,
)
from linkwork.mobility import mobility
from linkwork.so3 import rpy_to_R
from helpers import fd_check, random_loop

ANG_B = np.deg2rad([0, 10, 120, 130, 240, 250])
ANG_P = np.deg2rad([-20, 40, 100, 160, 220, 280])
BASE = np.stack([np.cos(ANG_B), np.sin(ANG_B), 0 * ANG_B], 1)
PLAT = 0.6 * np.stack([np.cos(ANG_P), np.sin(ANG_P), 0 * ANG_P], 1)
B3 = np.array([[0.0, 0.0], [2.0, 0.0], [0.5, 1.8]])
P3 = np.array([[-0.3, -0.2], [0.3, -0.2], [0.0, 0.3]])


def _lengths(R, p):
    """Stewart–Gough inverse kinematics l_i = |p + R P_i − B_i| (batched over poses)."""
    S = p[..., None, :] + np.einsum("...ij,kj->...ki", R, PLAT)
    L = np.linalg.norm(S - BASE, axis=-1)
    return {f"l{i + 1}": L[..., i] for i in range(6)}


def _random_poses(n, seed, amp=1.0):
    rng = np.random.default_rng(seed)
    R = rpy_to_R(amp * 0.15 * rng.uniform(-1, 1, size=(n, 3)))
    p = np.array([0.0, 0.0, 1.0]) + amp * 0.08 * rng.uniform(-1, 1, size=(n, 3))
    return R, p


def _planar_3rpr_ss():
    """The planar 3-RPR as a platform on a virtual planar chain (x, y, φ) with three driven distances."""
    m = Mechanism("3-RPR (driven distances)")
    m.add_joint("x", "P", "ground", "cx", axis=(1, 0, 0))
    m.add_joint("y", "P", "cx", "cy", axis=(0, 1, 0))
    m.add_joint("phi", "R", "cy", "platform")
    for i in range(3):
        m.add_point(f"B{i + 1}", "ground", (B3[i, 0], B3[i, 1], 0))
        m.add_point(f"P{i + 1}", "platform", (P3[i, 0], P3[i, 1], 0))
        m.add_distance(f"B{i + 1}", f"P{i + 1}", name=f"rho{i + 1}", actuated=True)
    m.home = {"x": B3[:, 0].mean(), "y": B3[:, 1].mean()}
    return m


def _slider_and_passive_length():
    """A cart on x (s, actuated) and a driven distance l from (0, 1, 0) to the cart, left passive."""
    m = Mechanism("cart", actuated=["s"])
    m.add_joint("s", "P", "ground", "cart", axis=(1, 0, 0))
    m.add_point("A", "ground", (0.0, 1.0, 0.0))
    m.add_point("C", "cart", (0.0, 0.0, 0.0))
    m.add_distance("A", "C", name="l", actuated=True)
    m.actuated = ["s"]                       # the length is then a passive coordinate
    return m


READY = {
    "four_bar": lambda: four_bar(4.0, 1.0, 3.0, 3.5),
    "four_bar_coupler": lambda: four_bar(4.0, 1.0, 3.0, 3.5, output="coupler"),
    "slider_crank": lambda: slider_crank(1.0, 3.0, 0.2),
    "three_rps": lambda: three_rps(0.7, 1.0),
    "three_rps_ss": lambda: three_rps_ss(0.7, 1.0),
    "stewart_gough": lambda: stewart_gough(BASE, PLAT),
    "stewart_gough_ss": lambda: stewart_gough_ss(BASE, PLAT),
    "planar_3rpr": lambda: planar_3rpr(B3, P3),
    "planar_3rpr_ss": _planar_3rpr_ss,
    "delta_robot": lambda: delta_robot(0.2, 0.05, 0.3, 0.6, parallelograms=False),     # the six-rod model
    "delta_real": lambda: delta_robot(0.2, 0.05, 0.3, 0.6),
    "cart": _slider_and_passive_length,
}


def _assert_same_rows(lm, q, qd):
    """Φ, Φ_q (all columns and the passive ones) and b: compiled == reference to 1e-12 (relative)."""
    for fast in (True, False):
        assert lm.phi(q, fast=fast).shape == q.shape[:-1] + (lm.n_constraints,)
    F1, F0 = lm.phi(q, fast=True), lm.phi(q, fast=False)
    J1, J0 = lm.phi_q(q, fast=True), lm.phi_q(q, fast=False)
    Jp1, Jp0 = lm.phi_q(q, lm.passive, fast=True), lm.phi_q(q, lm.passive, fast=False)
    b1, b0 = lm.bias(q, qd, fast=True), lm.bias(q, qd, fast=False)
    assert J1.shape == J0.shape == q.shape[:-1] + (lm.n_constraints, lm.tree.nq)
    assert Jp1.shape == Jp0.shape == q.shape[:-1] + (lm.n_constraints, len(lm.passive))
    for a, b in ((F1, F0), (J1, J0), (Jp1, Jp0), (b1, b0)):
        assert np.abs(a - b).max(initial=0.0) <= 1e-12 * (1 + np.abs(b).max(initial=0.0))
    # and they are not trivially equal: Φ_q q̇ is the rate of Φ (a wrong column would show here)
    h = 1e-6
    dF = (lm.phi(q + h * qd, fast=True) - lm.phi(q - h * qd, fast=True)) / (2 * h)
    assert np.allclose(np.einsum("...ij,...j->...i", J1, qd), dF, atol=1e-6 * (1 + np.abs(dF).max(initial=0.0)))


@pytest.mark.parametrize("name", sorted(READY))
def test_compiled_rows_equal_the_reference_on_ready_mechanisms(name):
    lm = READY[name]().compile()
    rng = np.random.default_rng(abs(hash(name)) % 2 ** 32)
    q0 = lm.guess_vector(None)
    q = q0 + 0.3 * rng.normal(size=(2, 3, lm.tree.nq))          # batched and off the constraint surface
    qd = rng.normal(size=(2, 3, lm.tree.nq))
    _assert_same_rows(lm, q, qd)
    _assert_same_rows(lm, q[0, 0], qd[0, 0])                    # one configuration: shape ()


@pytest.mark.parametrize("cut", ["spherical", "R", "universal", "P", "cylindrical", "fixed"])
@pytest.mark.parametrize("seed", [11, 12])
def test_compiled_rows_equal_the_reference_on_random_closed_mechanisms(cut, seed):
    m, q0 = random_loop(7, cut, seed)
    m.add_point("A", "b2", (0.3, -0.2, 0.1))
    m.add_point("C", "b6", (-0.1, 0.4, 0.2))
    m.add_distance("A", "C", 1.3)                                # a fixed SS pair too
    m.add_point("G", "ground", (0.5, 0.5, -0.5))
    m.add_distance("G", "C", name="leg", actuated=True)           # and a driven one
    for act in ([], ["j1", "leg"]):
        lm = m.compile(act)
        rng = np.random.default_rng(seed)
        q = lm.guess_vector(None) + rng.normal(size=(4, lm.tree.nq))
        _assert_same_rows(lm, q, rng.normal(size=(4, lm.tree.nq)))


def test_trees_have_no_rows_on_either_path():
    m = lw.io.mechanism_from_model(lw.mechanisms.puma560(), name="puma") if hasattr(lw, "io") else None
    if m is None:                                                # pragma: no cover - io is part of linkwork
        pytest.fail("linkwork.io is missing")
    lm = m.compile()
    q = np.zeros((3, lm.tree.nq))
    assert lm.phi(q, fast=True).shape == (3, 0) and lm.phi_q(q, fast=True).shape == (3, 0, lm.tree.nq)
    sol = solve(m, {n: 0.1 for n in m.actuated})
    assert np.all(sol.converged) and sol.iterations == 0


# ----------------------------------------------------------------------------- the solver
def _solve_both(lm, q0, cols, tol=1e-12, max_iter=60):
    return (solver.levenberg_marquardt(lm, q0, cols, tol, max_iter, fast=True),
            solver.levenberg_marquardt(lm, q0, cols, tol, max_iter, fast=False))


def test_compiled_solver_gives_the_reference_iterates():
    lm = stewart_gough(BASE, PLAT).compile()
    R, p = _random_poses(40, 0)
    L = _lengths(R, p)
    q0 = np.repeat(lm.guess_vector(None)[None], 40, 0)
    q0[:, list(lm.actuated)] = np.stack([L[k] for k in lm.actuated_names], -1)
    (q1, r1, i1, c1, s1), (q0_, r0, i0, c0, s0) = _solve_both(lm, q0, lm.passive)
    assert np.all(c1) and np.all(c0) and r1.max() <= 1e-12
    assert np.array_equal(i1, i0) and np.array_equal(s1, s0)
    assert np.abs(q1 - q0_).max() < 1e-10
    # unassembled starts, a stalled sample among them: the same flags
    lm4 = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    q0 = np.repeat(lm4.guess_vector(None)[None], 3, 0)
    q0[:, 0] = [0.5, 1.0, 2.0]
    q0[1, list(lm4.passive)] += [2.0, -1.0]
    far = four_bar(10.0, 1.0, 3.0, 3.5).compile()              # 1 + 3 + 3.5 < 10: no assembly at all
    (_, r1, i1, c1, s1), (_, r0, i0, c0, s0) = _solve_both(far, q0, far.passive, max_iter=30)
    assert not c1.any() and not c0.any() and np.array_equal(i1, i0) and np.array_equal(s1, s0) and s1.any()
    (qa, r1, i1, c1, s1), (qb, r0, i0, c0, s0) = _solve_both(lm4, q0, lm4.passive)
    assert c1.all() and np.array_equal(i1, i0) and np.abs(qa - qb).max() < 1e-10
    # max_iter = 0 only evaluates; an empty batch is an empty result
    (qa, r1, i1, c1, _), (qb, r0, i0, c0, _) = _solve_both(lm4, q0, lm4.passive, max_iter=0)
    assert np.array_equal(qa, q0) and np.array_equal(qb, q0) and np.allclose(r1, r0, rtol=1e-12)
    assert not i1.any() and not i0.any()
    (qa, r1, *_), _ = _solve_both(lm, np.zeros((0, lm.tree.nq)), lm.passive)
    assert qa.shape == (0, lm.tree.nq) and r1.shape == (0,)


@pytest.mark.slow
def test_a_sample_does_not_depend_on_its_batch_or_the_threads(monkeypatch):
    m = stewart_gough_ss(BASE, PLAT)
    R, p = _random_poses(5000, 3)
    L = _lengths(R, p)
    L["l1"] = L["l1"].copy()
    L["l1"][::7] += 0.8                                          # some samples hard or unreachable
    full = solve(m, L, raise_on_failure=False)
    assert (~full.converged).any() and full.converged.mean() > 0.5
    for k in (0, 7, 4999):
        one = solve(m, {n: v[k] for n, v in L.items()}, raise_on_failure=False)
        assert np.array_equal(one.q_tree, full.q_tree[k]) and one.iterations == full.iterations[k]
    monkeypatch.setattr(solver, "PARALLEL_MIN", 10 ** 9)        # all in the calling thread
    serial = solve(m, L, raise_on_failure=False)
    assert np.array_equal(serial.q_tree, full.q_tree) and np.array_equal(serial.iterations, full.iterations)
    monkeypatch.setattr(solver, "BLOCK", 77)                    # other block sizes, too
    monkeypatch.setattr(solver, "PARALLEL_MIN", 100)
    other = solve(m, L, raise_on_failure=False)
    assert np.array_equal(other.q_tree, full.q_tree)


def test_reference_fallback_without_numba_and_for_symbolic_models(monkeypatch):
    m = stewart_gough_ss(BASE, PLAT)
    L = _lengths(*_random_poses(6, 4))
    fast = solve(m, L)
    real = loopmodel.numba_available
    monkeypatch.setattr(loopmodel, "numba_available", lambda: False)
    ref = solve(m, L)                                            # fast=None falls back silently
    assert np.abs(ref.q_tree - fast.q_tree).max() < 1e-10 and np.array_equal(ref.iterations, fast.iterations)
    with pytest.raises(ImportError, match="Numba"):
        solve(m, L, fast=True)
    monkeypatch.setattr(loopmodel, "numba_available", real)
    sym = three_rps_ss(sp.Symbol("a"), 1).compile()
    q = sym.guess_vector(None)
    assert sym.phi(q).dtype == object                           # the reference, symbolic
    with pytest.raises(InputError, match="numeric"):
        sym.phi(q, fast=True)
    lm = m.compile()
    with pytest.raises(InputError, match="numeric"):
        lm.phi(q=np.zeros(lm.tree.nq, dtype=complex), fast=True)
    assert lm.phi(np.zeros(lm.tree.nq, dtype=complex)).dtype.kind == "c"    # complex step: the reference


# ----------------------------------------------------------------------------- driven distances
def test_stewart_gough_ss_inverts_the_closed_form_and_agrees_with_the_joint_graph():
    R, p = _random_poses(50, 5)
    L = _lengths(R, p)
    ss, jg = solve(stewart_gough_ss(BASE, PLAT), L), solve(stewart_gough(BASE, PLAT), L)
    Rs, ps = ss.pose("platform")
    Rj, pj = jg.pose("platform")
    assert np.allclose(Rs, R, atol=1e-10) and np.allclose(ps, p, atol=1e-10)
    assert np.allclose(Rs, Rj, atol=1e-10) and np.allclose(ps, pj, atol=1e-10)
    for i in range(6):
        k = f"{i + 1}"
        assert np.allclose(ss.point("P" + k), jg.point("P" + k), atol=1e-10)
        assert np.allclose(np.linalg.norm(ss.point("P" + k) - ss.point("B" + k), axis=-1), L["l" + k], atol=1e-12)
        assert np.array_equal(ss.q["l" + k], L["l" + k])
    assert ss.model.n_constraints == 6 and len(ss.model.passive) == 6
    assert jg.model.n_constraints == 15 and len(jg.model.passive) == 15 and jg.model.tree.nq == 21
    # same leg rates -> same platform twist and acceleration, and Φ_a = ∂Φ/∂l = −2l
    rng = np.random.default_rng(6)
    ld = {k: rng.normal(size=50) for k in L}
    ldd = {k: rng.normal(size=50) for k in L}
    fs, fj = ss.motion(ld, ldd).frame("platform"), jg.motion(ld, ldd).frame("platform")
    for a in ("w_space", "pd", "alpha_space", "pdd"):
        assert np.allclose(getattr(fs, a), getattr(fj, a), atol=1e-9), a
    J = constraint_jacobian(ss.model, ss.q_tree)
    Ja = J[..., list(ss.model.actuated)]
    lv = np.stack([L[k] for k in ss.model.actuated_names], -1)
    assert np.allclose(Ja, -2 * lv[..., None, :] * np.eye(6), atol=1e-12)
    mot = ss.motion(ld, ldd)
    assert np.array_equal(mot.qd["l3"], ld["l3"]) and np.array_equal(mot.qdd["l3"], ldd["l3"])


def test_stewart_gough_ss_rates_against_differences_and_mobility():
    m = stewart_gough_ss(BASE, PLAT)
    r = mobility(m)
    assert r.grubler == 6 and r.rank_mobility == 6 and r.n_constraints == 6 and r.n_actuated == 6 and not r.notes
    L0 = _lengths(rpy_to_R(np.array([0.05, -0.1, 0.2])), np.array([0.03, -0.02, 1.02]))
    rng = np.random.default_rng(7)
    fd_check(m, L0, {k: 0.1 * rng.normal() for k in L0}, {k: 0.1 * rng.normal() for k in L0})


def test_planar_driven_distances_rates_modes_and_planar_mobility():
    m = _planar_3rpr_ss()
    r = mobility(m)
    assert r.planar and r.grubler == 3 and r.rank_mobility == 3
    x, y, phi = 1.0, 0.5, -0.2
    Rz = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    rho = {f"rho{i + 1}": float(np.hypot(*(np.array([x, y]) + Rz @ P3[i] - B3[i]))) for i in range(3)}
    sol = solve(m, rho, {"x": 0.9, "y": 0.6, "phi": 0.0})
    assert np.allclose(sol.pose("platform")[1], [x, y, 0], atol=1e-10)
    # the joint-graph 3-RPR finds the same set of assembly modes
    modes = assembly_modes(m, rho, n_starts=150, seed=0)
    ref = assembly_modes(planar_3rpr(B3, P3), rho, n_starts=150, seed=0)
    got = sorted(tuple(np.round(s.pose("platform")[1][:2], 8)) for s in modes)
    want = sorted(tuple(np.round(s.pose("platform")[1][:2], 8)) for s in ref)
    assert len(got) >= 2 and got == want
    fd_check(m, rho, {"rho1": 0.3, "rho2": -0.2, "rho3": 0.1}, {"rho1": 0.0, "rho2": 0.5, "rho3": -0.3},
             guess={"x": 0.9, "y": 0.6, "phi": 0.0})


def test_follow_with_driven_distances_matches_the_batched_solve():
    m = stewart_gough_ss(BASE, PLAT)
    t = np.linspace(0, 1, 30)
    R = rpy_to_R(np.stack([0.1 * t, -0.05 * t, 0.2 * t], -1))
    p = np.stack([0.05 * t, 0 * t, 1.0 + 0.1 * t], -1)
    path = _lengths(R, p)
    fol = follow(m, path)
    assert fol.stopped_at is None and fol.q_tree.shape == (30, 12)
    assert np.allclose(fol.pose("platform")[1], p, atol=1e-10)
    # the batched warm start along the path: each sample from its predecessor's solution
    q = solve(m, {k: v[0] for k, v in path.items()}).q_tree
    for k in range(1, 30):
        s = solve(m, {n: v[k] for n, v in path.items()}, q)
        assert s.iterations <= 3 and s.residual <= 1e-12
        q = s.q_tree
    assert np.allclose(q, fol.q_tree[-1], atol=1e-10)


def test_a_passive_driven_distance_is_the_measured_length():
    m = _slider_and_passive_length()
    lm = m.compile()
    assert lm.lengths == ("l",) and [lm.q_names[i] for i in lm.passive] == ["l"]
    assert np.isclose(lm.guess_vector(None)[lm.q_names.index("l")], 1.0)   # |A − C| at home, not 0
    r = mobility(m)
    assert r.grubler == 1 and r.rank_mobility == 1
    s = np.linspace(-2, 2, 8)                                   # s = 0: l̇ = 0 whatever ṡ (inverse singular)
    sol = solve(m, {"s": s})
    assert np.allclose(sol.q["l"], np.sqrt(1 + s * s), atol=1e-12)
    mot = sol.motion({"s": 1.0}, {"s": 0.0})
    assert np.allclose(mot.qd["l"], s / np.sqrt(1 + s * s), atol=1e-12)        # d|d|/dt
    assert np.allclose(mot.qdd["l"], 1 / np.sqrt(1 + s * s) ** 3, atol=1e-12)
    modes = assembly_modes(m, {"s": 0.5}, n_starts=40)
    assert len(modes) == 1 and np.isclose(modes[0].q["l"], np.sqrt(1.25))    # ±l is one configuration


def test_symbolic_loop_equations_of_a_driven_distance():
    m = Mechanism("leg")
    m.add_joint("x", "P", "ground", "cart", axis=(1, 0, 0))
    m.add_point("A", "ground", (0, sp.Symbol("h"), 0))
    m.add_point("C", "cart", (0, 0, 0))
    m.add_distance("A", "C", name="l", actuated=True)
    Phi, q = loops.constraint_equations(m)
    x, l, h = sp.Symbol("x"), sp.Symbol("l"), sp.Symbol("h")
    assert sp.simplify(Phi[0] - (x ** 2 + h ** 2 - l ** 2)) == 0


def test_bad_driven_distances():
    m = stewart_gough_ss(BASE, PLAT)
    with pytest.raises(ModelError, match="defined twice"):
        m.add_distance("B1", "P2", name="l1", actuated=True)
    with pytest.raises(ModelError, match="needs a name"):
        m.add_distance("B1", "P2", actuated=True)
    with pytest.raises(ModelError, match="joint or joint coordinate"):
        m.add_distance("B1", "P2", name="px", actuated=True)
    with pytest.raises(ModelError, match="joint or joint coordinate"):
        m.add_distance("B1", "P2", name="rot_2", actuated=True)
    with pytest.raises(ModelError, match="driven distance"):
        m.add_joint("l2", "R", "platform", "extra")
    with pytest.raises(ModelError, match="both ends"):
        m.add_distance("B1", "B1", name="l7", actuated=True)
    with pytest.raises(ModelError, match="positive"):
        m.add_distance("B1", "P2", -1.0, name="l7", actuated=True)
    with pytest.raises(ModelError, match="no point named"):
        m.add_distance("B1", "Q9", name="l7", actuated=True)
    with pytest.raises(ModelError, match="give the distance"):
        m.add_distance("B1", "P2")
    m2 = Mechanism("x")
    m2.add_joint("j", "spherical", "ground", "b")
    with pytest.raises(ModelError, match="driven distance"):
        m2.add_point("A", "ground", (1, 0, 0)).add_point("C", "b", (0, 0, 1)).add_distance(
            "A", "C", name="k_2", actuated=True).add_joint("k", "spherical", "b", "c")
    # an actuated name that is neither a joint nor a driven distance
    m3 = stewart_gough_ss(BASE, PLAT)
    m3.actuated = ["l1", "l2", "l3", "l4", "l5", "l9"]
    with pytest.raises(InputError, match="neither a joint nor a driven distance"):
        m3.compile()
    L = _lengths(*_random_poses(1, 8))
    with pytest.raises(InputError, match="unknown joint"):
        solve(stewart_gough_ss(BASE, PLAT), dict(L, l9=1.0))
    with pytest.raises(InputError, match="missing"):
        solve(stewart_gough_ss(BASE, PLAT), {k: v for k, v in L.items() if k != "l4"})
    with pytest.raises(InputError, match="NaN"):
        solve(stewart_gough_ss(BASE, PLAT), dict(L, l2=np.nan))
    with pytest.raises(ModelError, match="6 base and 6 platform"):
        stewart_gough_ss(BASE[:5], PLAT)
    # the same driven name may not be actuated twice either
    with pytest.raises(InputError, match="more than once"):
        m3.actuated = ["l1", "l1"]
