"""The Jacobian's family (linkwork.jacobian_family) against independent references.

* J̇ against derivatives of ``lw.jacobians.jacobian`` along q(t) = q + q̇ t: central differences
  (J(q + h q̇) − J(q − h q̇)) / 2h and complex step (tests/helpers.py); J̇ q̇ against ``jacobian_bias``.
* ∂J/∂q against central differences and complex steps of J, one coordinate at a time; the symmetry
  claims of ``hessian``'s docstring on those reference Hessians; Robotics Toolbox's ``hessian0``
  formula, re-derived here for serial revolute chains.
* Pinocchio: ``getFrameJacobianTimeVariation`` (LOCAL_WORLD_ALIGNED, LOCAL) and its accelerations.
* SymPy: the symbolic J̇ and ∂J/∂q against ``sympy.diff`` of the symbolic J.
* manipulability = sqrt(det(J Jᵀ)) of the chosen rows computed here from ``jacobian``; eigenvalues of
  J Jᵀ; ``np.linalg.cond``; ∂m/∂q against central differences of m.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import TOL_CS, TOL_FD, central, complex_step

import linkwork as lw
from linkwork.errors import InputError, ModelError
from linkwork.interop import pinocchio_q_order, to_pinocchio
from linkwork.jacobian_family import (condition_number, hessian, jacobian_dot, manipulability,
                                      manipulability_jacobian, min_singular_value)
from linkwork.jacobians import jacobian, jacobian_bias
from linkwork.testing import random_state, random_tree

MODELS = {
    "tree_R": lambda: random_tree(6, branching=0.0, prismatic_fraction=0.0, fixed_fraction=0.0, seed=1),
    "tree_mixed": lambda: random_tree(8, branching=0.4, prismatic_fraction=0.3, post_fraction=0.5, seed=3),
    "tree_bushy": lambda: random_tree(10, branching=0.7, prismatic_fraction=0.4, fixed_fraction=0.2,
                                      post_fraction=0.6, seed=5),
    "tree_P": lambda: random_tree(4, branching=0.3, prismatic_fraction=1.0, fixed_fraction=0.0, seed=7),
    "ur5": lw.mechanisms.ur5,
    "puma560": lw.mechanisms.puma560,
    "panda": lw.mechanisms.panda,
    "planar_3r": lambda: lw.mechanisms.planar_3r(0.7, 1.1, 0.4),
}
SERIAL_R = ("ur5", "puma560", "panda")
FRAMES = ("world", "body")


@pytest.fixture(params=sorted(MODELS))
def model(request):
    return MODELS[request.param]()


def _targets(m, seed=0):
    """(body, point) pairs: every moving body at a random point, plus each named frame."""
    rng = np.random.default_rng(seed)
    out = [(b, rng.normal(scale=0.4, size=3)) for b in range(1, m.n_bodies)]
    return out + [(None, name) for name in m.frames]


def _ref_hessian(m, q, body, point, frame, step):
    """∂J/∂q_k, one coordinate at a time, by ``step`` (central or complex_step) of ``jacobian``."""
    E = np.eye(m.nq)
    zero = np.zeros(m.nq)
    cols = [step(lambda q_, qd_, qdd_: jacobian(m, q_, body, point, frame), q, E[k], zero) for k in range(m.nq)]
    return np.stack(cols, -1)


# ----------------------------------------------------------------------------------------- J̇
@pytest.mark.parametrize("frame", FRAMES)
def test_jacobian_dot_is_the_time_derivative_of_the_jacobian(model, frame):
    q, qd, _ = random_state(model, seed=11)
    zero = np.zeros(model.nq)
    for body, point in _targets(model):
        Jd = jacobian_dot(model, q, qd, body, point, frame)
        J_of = lambda q_, qd_, qdd_: jacobian(model, q_, body, point, frame)   # noqa: E731
        fd = central(J_of, q, qd, zero)                                    # (J(q + h q̇) − J(q − h q̇)) / 2h
        cs = complex_step(J_of, q, qd, zero)
        assert Jd.shape == (6, model.nq)
        assert np.abs(Jd - fd).max() < TOL_FD, (body, point, np.abs(Jd - fd).max())
        assert np.abs(Jd - cs).max() < TOL_CS, (body, point, np.abs(Jd - cs).max())


def test_jacobian_dot_times_rates_is_the_bias(model):
    """World: J̇ q̇ is jacobian_bias (classical).  Body: d/dt (R_BW J_W) q̇ = bias_B − [ω_B × v_Q; 0]."""
    q, qd, _ = random_state(model, seed=12)
    for body, point in _targets(model, seed=1):
        world = jacobian_dot(model, q, qd, body, point, "world") @ qd
        assert np.abs(world - jacobian_bias(model, q, qd, body, point, "world")).max() < 1e-12
        vw = jacobian(model, q, body, point, "body") @ qd                  # [v_Q; ω_B] in B
        want = jacobian_bias(model, q, qd, body, point, "body") - np.r_[np.cross(vw[3:], vw[:3]), 0, 0, 0]
        got = jacobian_dot(model, q, qd, body, point, "body") @ qd
        assert np.abs(got - want).max() < 1e-12
    b = model.n_bodies - 1
    if "R" in [model.joint_type[i] for i in model.ancestors(b)]:   # the term is there: bias_B is not J̇_B q̇
        gap = jacobian_dot(model, q, qd, b, [0.3, 0.2, 0.1], "body") @ qd - jacobian_bias(
            model, q, qd, b, [0.3, 0.2, 0.1], "body")
        assert np.abs(gap[:3]).max() > 1e-3


def test_batched_and_broadcast_against_one_at_a_time():
    m = random_tree(7, prismatic_fraction=0.3, post_fraction=0.4, seed=9)
    rng = np.random.default_rng(2)
    q, qd = rng.normal(size=(4, 3, m.nq)), rng.normal(size=(3, m.nq))       # q̇ broadcasts over the 4
    for frame in FRAMES:
        Jd = jacobian_dot(m, q, qd, "b5", [0.1, 0.2, 0.3], frame)
        H = hessian(m, q, "b5", [0.1, 0.2, 0.3], frame)
        assert Jd.shape == (4, 3, 6, m.nq) and H.shape == (4, 3, 6, m.nq, m.nq)
        for i in range(4):
            for j in range(3):
                one = jacobian_dot(m, q[i, j], qd[j], "b5", [0.1, 0.2, 0.3], frame)
                assert np.abs(Jd[i, j] - one).max() < 1e-14
                assert np.abs(H[i, j] - hessian(m, q[i, j], "b5", [0.1, 0.2, 0.3], frame)).max() < 1e-14
    q_map = {name: q[..., k] for k, name in enumerate(m.q_names)}            # mappings are joint vectors too
    assert np.abs(jacobian_dot(m, q_map, qd) - jacobian_dot(m, q, qd)).max() == 0


# ----------------------------------------------------------------------------------------- ∂J/∂q
@pytest.mark.parametrize("frame", FRAMES)
def test_hessian_is_the_derivative_of_the_jacobian(model, frame):
    q, qd, _ = random_state(model, seed=13)
    for body, point in _targets(model, seed=2):
        H = hessian(model, q, body, point, frame)
        assert H.shape == (6, model.nq, model.nq)
        fd = _ref_hessian(model, q, body, point, frame, central)
        cs = _ref_hessian(model, q, body, point, frame, complex_step)
        assert np.abs(H - fd).max() < TOL_FD
        assert np.abs(H - cs).max() < TOL_CS
        assert np.abs(H @ qd - jacobian_dot(model, q, qd, body, point, frame)).max() < 1e-12


def test_which_symmetries_hold(model):
    """On the reference (complex-step) Hessians, so the docstring's claims are about ∂J/∂q itself."""
    q, _, _ = random_state(model, seed=14)
    asym_body_linear = 0.0
    for body, point in _targets(model, seed=3):
        for frame in FRAMES:
            Href = _ref_hessian(model, q, body, point, frame, complex_step)
            H = hessian(model, q, body, point, frame)
            Jw = jacobian(model, q, body, point, frame)[3:]                   # J_ω columns
            cross_kj = np.cross(Jw.T[None, :, :], Jw.T[:, None, :])          # [j, k] = J_ω,k × J_ω,j
            want = cross_kj if frame == "world" else -cross_kj
            for h in (Href, H):
                anti = np.moveaxis(h[3:] - np.swapaxes(h[3:], -1, -2), 0, -1)  # [j, k] = H[3:, j, k] − H[3:, k, j]
                assert np.abs(anti - want).max() < 1e-10
                if frame == "world":                                        # the Hessian of p_WQ(q)
                    assert np.abs(h[:3] - np.swapaxes(h[:3], -1, -2)).max() < 1e-10
                else:
                    asym_body_linear = max(asym_body_linear, np.abs(h[:3] - np.swapaxes(h[:3], -1, -2)).max())
    if model.nq >= 2 and any(t == "R" for t in model.joint_type):
        assert asym_body_linear > 1e-2                  # in B the linear rows are not symmetric


@pytest.mark.parametrize("name", SERIAL_R)
def test_robotics_toolbox_hessian0_formula_on_serial_revolute_arms(name):
    """RTB's hessian0 (world, n × 6 × n): for j ≤ i, H[j, :3, i] = ω_j × J_v,i, H[j, 3:, i] = ω_j × ω_i,
    H[i, :3, j] = H[j, :3, i]; the rest 0.  Ours is H_rtb[k, :, j] = H[:, j, k]."""
    m = MODELS[name]()
    q, _, _ = random_state(m, seed=15)
    J = jacobian(m, q, point=[0.05, -0.1, 0.2])
    n = m.nq
    H_rtb = np.zeros((n, 6, n))
    for j in range(n):
        for i in range(j, n):
            H_rtb[j, :3, i] = np.cross(J[3:, j], J[:3, i])
            H_rtb[j, 3:, i] = np.cross(J[3:, j], J[3:, i])
            if i != j:
                H_rtb[i, :3, j] = H_rtb[j, :3, i]
    H = hessian(m, q, point=[0.05, -0.1, 0.2])
    assert np.abs(np.moveaxis(H, -1, 0) - H_rtb).max() < 1e-12
    # hessiane: the same formula on J_B is the world Hessian turned into B, not ∂J_B/∂q
    Jb = jacobian(m, q, point=[0.05, -0.1, 0.2], frame="body")
    He = np.zeros((n, 6, n))
    for j in range(n):
        for i in range(j, n):
            He[j, :3, i] = np.cross(Jb[3:, j], Jb[:3, i])
            He[j, 3:, i] = np.cross(Jb[3:, j], Jb[3:, i])
            if i != j:
                He[i, :3, j] = He[j, :3, i]
    R_BW = lw.kinematics(m, q).R_WB[-1].T
    turned = np.concatenate([np.einsum("ab,bjk->ajk", R_BW, H[:3]), np.einsum("ab,bjk->ajk", R_BW, H[3:])])
    assert np.abs(np.moveaxis(turned, -1, 0) - He).max() < 1e-12
    assert np.abs(np.moveaxis(hessian(m, q, point=[0.05, -0.1, 0.2], frame="body"), -1, 0) - He).max() > 1e-2


# ----------------------------------------------------------------------------------------- Pinocchio
def _pin_point_frames(m, pm, fids, targets):
    ids = []
    for k, (body, point) in enumerate(targets):
        if isinstance(point, str):
            ids.append(pm.getFrameId(point))
            continue
        parent = pm.frames[fids[body]]
        place = parent.placement * pin.SE3(np.eye(3), point)
        ids.append(pm.addFrame(pin.Frame(f"pt{k}", parent.parentJoint, fids[body], place, pin.FrameType.OP_FRAME),
                               False))
    return ids


def test_against_pinocchio_time_variation(model):
    """LOCAL_WORLD_ALIGNED dJ = our world J̇; LOCAL dJ = our body J̇ (same definition: d/dt of the Jacobian
    in that frame).  Their accelerations at q̈ = 0: classical LWA = J̇_W q̇; spatial LOCAL = J̇_B q̇; the
    LWA (non-classical) one is R_WB (J̇_B q̇) = J̇_W q̇ − [ω × v_Q; 0]."""
    pm, fids = to_pinocchio(model)
    targets = [(b, p) for b, p in _targets(model, seed=4) if not isinstance(p, str)]
    targets += [(model.frame(name).body, name) for name in model.frames]
    ids = _pin_point_frames(model, pm, fids, targets)
    data = pm.createData()
    perm = pinocchio_q_order(model)
    q, qd, _ = random_state(model, seed=16)
    qp, vp = q[perm], qd[perm]
    pin.forwardKinematics(pm, data, qp, vp, np.zeros(model.nq))
    pin.computeJointJacobiansTimeVariation(pm, data, qp, vp)
    pin.updateFramePlacements(pm, data)
    for (body, point), fid in zip(targets, ids):
        R_FB = model.frame(point).R_BF.T if isinstance(point, str) else np.eye(3)   # Pinocchio's LOCAL is F's
        Jw = jacobian_dot(model, q, qd, body, point, "world")
        Jb = jacobian_dot(model, q, qd, body, point, "body")
        assert np.abs(Jw[:, perm] - pin.getFrameJacobianTimeVariation(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)
                      ).max() < 1e-12
        Jb = np.vstack([R_FB @ Jb[:3], R_FB @ Jb[3:]])          # F is fixed on B: J̇_F = R_FB J̇_B
        assert np.abs(Jb[:, perm] - pin.getFrameJacobianTimeVariation(pm, data, fid, pin.LOCAL)).max() < 1e-12
        cl = pin.getFrameClassicalAcceleration(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)
        assert np.abs(np.r_[cl.linear, cl.angular] - Jw @ qd).max() < 1e-12
        sp_local = pin.getFrameAcceleration(pm, data, fid, pin.LOCAL)
        assert np.abs(np.r_[sp_local.linear, sp_local.angular] - Jb @ qd).max() < 1e-12
        lwa = pin.getFrameAcceleration(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)
        vw = jacobian(model, q, body, point, "world") @ qd
        assert np.abs(np.r_[lwa.linear, lwa.angular] - (Jw @ qd - np.r_[np.cross(vw[3:], vw[:3]), 0, 0, 0])
                      ).max() < 1e-12


# ----------------------------------------------------------------------------------------- SymPy
def _substituted(expr, values):
    """Numbers from an object array of SymPy expressions at ``values`` {symbol: number}."""
    import sympy

    sub = {k: sympy.Float(float(v)) for k, v in values.items()}
    return np.array([float(e.xreplace(sub)) for e in np.asarray(expr).flat]).reshape(np.shape(expr))


@pytest.mark.slow                                   # 3 s of SymPy: in .ci/run, not the editing loop
def test_symbolic_jacobian_dot_and_hessian_against_sympy_diff():
    """A planar arm with symbolic lengths: world J̇ equals Σ_k ∂J/∂q_k q̇_k exactly (simplified to 0); body
    J̇ and ∂J/∂q equal sympy.diff of J at random numbers."""
    import sympy as sp
    ls = sp.symbols("l1:4", positive=True)
    m = lw.mechanisms.planar_3r(*ls)
    q = np.array(sp.symbols("q1:4"), dtype=object)
    qd = np.array(sp.symbols("qd1:4"), dtype=object)
    rng = np.random.default_rng(20)
    values = dict(zip([*ls, *q, *qd], rng.uniform(0.3, 1.5, 9)))
    for frame in FRAMES:
        J = jacobian(m, q, point=[ls[2], 0, 0], frame=frame)
        dJ = [np.vectorize(lambda e, k=k: sp.diff(e, q[k]), otypes=[object])(J) for k in range(3)]
        Jd = jacobian_dot(m, q, qd, point=[ls[2], 0, 0], frame=frame)
        H = hessian(m, q, point=[ls[2], 0, 0], frame=frame)
        assert Jd.dtype == object and H.dtype == object and H.shape == (6, 3, 3)
        ref = sum(dJ[k] * qd[k] for k in range(3))
        if frame == "world":
            assert all(sp.simplify(e) == 0 for e in (Jd - ref).flat)
        assert np.abs(_substituted(Jd, values) - _substituted(ref, values)).max() < 1e-12
        assert np.abs(_substituted(H, values) - np.stack([_substituted(d, values) for d in dJ], -1)).max() < 1e-12


@pytest.mark.slow                                   # 3–4 s of SymPy each: in .ci/run, not the editing loop
@pytest.mark.parametrize("name", ["tree", "ur5"])
def test_symbolic_joint_values_substituted_equal_numeric(name):
    """Symbolic q, q̇ through the same code: substituted, the numeric results (a tree with P joints and post
    placements; the UR5, slow)."""
    import sympy as sp
    m = random_tree(4, prismatic_fraction=0.3, post_fraction=0.5, seed=2) if name == "tree" else lw.mechanisms.ur5()
    q = np.array(sp.symbols(f"q1:{m.nq + 1}"), dtype=object)
    qd = np.array(sp.symbols(f"u1:{m.nq + 1}"), dtype=object)
    a, b, _ = random_state(m, seed=17)
    values = {**dict(zip(q, a)), **dict(zip(qd, b))}
    got = _substituted(jacobian_dot(m, q, qd, frame="body"), values)
    assert np.abs(got - jacobian_dot(m, a, b, frame="body")).max() < 1e-12
    if name == "tree":
        got = _substituted(hessian(m, q, "b3", [0.2, 0.1, 0.0]), dict(zip(q, a)))
        assert np.abs(got - hessian(m, a, "b3", [0.2, 0.1, 0.0])).max() < 1e-12


# ----------------------------------------------------------------------------------------- manipulability
@pytest.mark.parametrize("part,rows", [("all", slice(0, 6)), ("translational", slice(0, 3)),
                                        ("rotational", slice(3, 6))])
def test_manipulability_measures(model, part, rows):
    rng = np.random.default_rng(18)
    q = rng.normal(size=(5, model.nq))
    point = [0.1, 0.0, 0.2]
    J = jacobian(model, q, point=point)[..., rows, :]
    A = J @ np.swapaxes(J, -1, -2)
    m_ref = np.sqrt(np.clip(np.linalg.det(A), 0, None))                # RTB: sqrt(det(J Jᵀ))
    m = manipulability(model, q, point=point, part=part)
    assert m.shape == (5,) and np.abs(m - m_ref).max() < 1e-8 * (1 + m_ref.max())
    if J.shape[-2] > J.shape[-1]:
        assert np.all(m == 0)
    lam = np.linalg.eigvalsh(A if J.shape[-2] <= J.shape[-1] else np.swapaxes(J, -1, -2) @ J)  # σ², ascending
    smin = min_singular_value(model, q, point=point, part=part)
    assert smin.shape == (5,) and np.abs(smin ** 2 - lam[..., 0]).max() < 1e-10 * (1 + lam.max())
    assert np.abs(manipulability(model, q, point=point, kind="minsingular", part=part) - smin).max() == 0
    inv = manipulability(model, q, point=point, kind="invcondition", part=part)
    top = lam[..., -1] > 1e-12
    assert np.all(inv[~top] == 0)                                     # J = 0: no motion at all
    assert np.abs(inv[top] ** 2 - lam[top, 0] / lam[top, -1]).max(initial=0) < 1e-10
    cond = condition_number(model, q, point=point, part=part)
    good = lam[..., 0] > 1e-6 * lam[..., -1]
    assert np.abs(cond[good] ** 2 - lam[good, -1] / lam[good, 0]).max(initial=0) < 1e-8 * (1 + cond[good].max(
        initial=0) ** 2)
    assert np.all((cond[~top] == np.inf))


@pytest.mark.parametrize("name,part", [("ur5", "all"), ("panda", "all"), ("puma560", "translational"),
                                       ("panda", "rotational"), ("tree_mixed", "translational"),
                                       ("tree_R", "all"), ("planar_3r", "all")])
def test_manipulability_jacobian_against_central_differences(name, part):
    m = MODELS[name]()
    rng = np.random.default_rng(19)
    h = 1e-6
    for q in rng.normal(size=(3, m.nq)):
        Jm = manipulability_jacobian(m, q, point=[0.1, 0.2, 0.0], part=part)
        E = np.eye(m.nq)
        fd = np.array([(manipulability(m, q + h * E[k], point=[0.1, 0.2, 0.0], part=part)
                        - manipulability(m, q - h * E[k], point=[0.1, 0.2, 0.0], part=part)) / (2 * h)
                       for k in range(m.nq)])
        assert Jm.shape == (m.nq,)
        assert np.abs(Jm - fd).max() < 1e-6 * (1 + np.abs(fd).max()), (q, Jm, fd)
    qb = rng.normal(size=(2, 4, m.nq))
    Jb = manipulability_jacobian(m, qb, point=[0.1, 0.2, 0.0], part=part)
    assert Jb.shape == (2, 4, m.nq)
    assert np.abs(Jb[1, 2] - manipulability_jacobian(m, qb[1, 2], point=[0.1, 0.2, 0.0], part=part)).max() < 1e-14


# ----------------------------------------------------------------------------------------- bad input
def test_bad_input_is_refused_with_clear_messages():
    m = lw.mechanisms.ur5()
    q = np.zeros(6)
    with pytest.raises(ModelError, match="no body named 'lnk6'.*did you mean 'link6'"):
        jacobian_dot(m, q, q, body="lnk6")
    with pytest.raises(ModelError, match="no frame or body named"):
        hessian(m, q, point="nowhere")
    with pytest.raises(InputError, match=r"point must be 3 coordinates.*\(2,\)"):
        hessian(m, q, point=[1.0, 2.0])
    with pytest.raises(InputError, match="point contains NaN"):
        jacobian_dot(m, q, q, point=[np.nan, 0, 0])
    with pytest.raises(InputError, match="frame must be 'world' or 'body'"):
        jacobian_dot(m, q, q, frame="local")
    with pytest.raises(InputError, match=r"q must have shape \(\.\.\., 6\)"):
        hessian(m, np.zeros(5))
    with pytest.raises(InputError, match=r"qd must have shape \(\.\.\., 6\)"):
        jacobian_dot(m, q, np.zeros(7))
    with pytest.raises(InputError, match="batch shapes do not broadcast"):
        jacobian_dot(m, np.zeros((3, 6)), np.zeros((4, 6)))
    with pytest.raises(InputError, match="part must be one of"):
        manipulability(m, q, part="trans")
    with pytest.raises(InputError, match="kind must be one of"):
        manipulability(m, q, kind="asada")
    with pytest.raises(InputError, match="part must be one of"):
        manipulability_jacobian(m, q, part="linear")
    with pytest.raises(InputError, match="q contains NaN"):
        condition_number(m, [np.nan] * 6)


def test_measures_refuse_symbolic_and_complex_input():
    import sympy as sp
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="needs real numbers"):
        manipulability(m, np.array(sp.symbols("q1:4"), dtype=object))
    with pytest.raises(InputError, match="needs real numbers.*complex"):
        min_singular_value(m, np.zeros(3, dtype=complex))
    with pytest.raises(InputError, match="symbolic model"):
        manipulability_jacobian(lw.mechanisms.planar_3r(*sp.symbols("a b c")), np.zeros(3))
