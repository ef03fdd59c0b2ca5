"""Modern Robotics' product of exponentials (linkwork.poe) and its space/body Jacobians
(linkwork.poe_jacobians), checked against the book's own code (the ``modern_robotics`` package:
FKinSpace, FKinBody, JacobianSpace, JacobianBody), against products of scipy.linalg.expm written
here, against linkwork's velocity recursion and against central differences of the pose."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

import linkwork as lw
from linkwork.errors import ModelError
from linkwork.poe import from_poe
from linkwork.poe_jacobians import body_jacobian, space_jacobian

import modern_robotics as mr  # noqa: E402 - the independent reference (the test extra): never skipped

TOL = 1e-12


# --------------------------------------------------------------------------- chains


def revolute(w, point):
    """The screw axis (ω, v) of a revolute joint about unit ω through ``point``: v = −ω × point."""
    w = np.asarray(w, float) / np.linalg.norm(w)
    return np.concatenate([w, -np.cross(w, point)])


def prismatic(v):
    v = np.asarray(v, float) / np.linalg.norm(v)
    return np.concatenate([np.zeros(3), v])


def ur5():
    """The UR5 of the book's chapter 4 (space form, metres)."""
    W1, W2, L1, L2, H1, H2 = 0.109, 0.082, 0.425, 0.392, 0.089, 0.095
    M = np.array([[-1, 0, 0, L1 + L2], [0, 0, 1, W1 + W2], [0, 1, 0, H1 - H2], [0, 0, 0, 1.0]])
    S = np.array([[0, 0, 1, 0, 0, 0], [0, 1, 0, -H1, 0, 0], [0, 1, 0, -H1, 0, L1], [0, 1, 0, -H1, 0, L1 + L2],
                  [0, 0, -1, -W1, L1 + L2, 0], [0, 1, 0, H2 - H1, 0, L1 + L2]], float).T
    return S, M, "space"


def wam():
    """The 7R Barrett WAM of the book's chapter 4 (body form, metres)."""
    L1, L2, L3, W1 = 0.55, 0.3, 0.06, 0.045
    M = np.eye(4)
    M[2, 3] = L1 + L2 + L3
    B = np.array([[0, 0, 1, 0, 0, 0], [0, 1, 0, L1 + L2 + L3, 0, 0], [0, 0, 1, 0, 0, 0], [0, 1, 0, L2 + L3, 0, W1],
                  [0, 0, 1, 0, 0, 0], [0, 1, 0, L3, 0, 0], [0, 0, 1, 0, 0, 0]], float).T
    return B, M, "body"


def rrp():
    """A SCARA-like RRP chain: two vertical revolute axes, then a vertical slide."""
    M = np.eye(4)
    M[:3, 3] = (0.7, 0.0, 0.2)
    S = np.stack([revolute((0, 0, 1), (0, 0, 0)), revolute((0, 0, 1), (0.4, 0, 0)), prismatic((0, 0, -1))], 1)
    return S, M, "space"


def rpr():
    """The FKinSpace docstring example of the modern_robotics package with its third joint's pitch
    (0.1: a helical joint) made 0: R, P, R."""
    M = np.array([[-1, 0, 0, 0], [0, 1, 0, 6], [0, 0, -1, 2], [0, 0, 0, 1.0]])
    S = np.array([[0, 0, 1, 4, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, -1, -6, 0, 0]], float).T
    return S, M, "space"


def rph():
    """The FKinSpace docstring example of the modern_robotics package as it is: R, P and a helical third
    joint of pitch 0.1 (ω = (0, 0, −1), v = (−6, 0, −0.1): ω·v = 0.1)."""
    S, M, _ = rpr()
    S[5, 2] = -0.1
    return S, M, "space"


def rph_body():
    """The FKinBody docstring example of the modern_robotics package: its third joint helical, pitch 0.1."""
    M = np.array([[-1, 0, 0, 0], [0, 1, 0, 6], [0, 0, -1, 2], [0, 0, 0, 1.0]])
    B = np.array([[0, 0, -1, 2, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0.1]], float).T
    return B, M, "body"


def rrprrr():
    """A Stanford-type RRPRRR arm: shoulder, elbow, a slide along the forearm, a spherical wrist."""
    M = np.array([[0, 0, 1, 0.1], [0, 1, 0, 0.3], [-1, 0, 0, 0.6], [0, 0, 0, 1.0]])
    S = np.stack([revolute((0, 0, 1), (0, 0, 0)), revolute((1, 0, 0), (0, 0, 0.4)), prismatic((0, 1, 0)),
                  revolute((0, 1, 0), (0.1, 0, 0.6)), revolute((1, 0, 0), (0, 0.3, 0.6)),
                  revolute((0, 1, 0), (0.1, 0, 0.6))], 1)
    return S, M, "space"


def random_chain(seed, n=6):
    """n random screws (a third prismatic), a random home pose M."""
    rng = np.random.default_rng(seed)
    cols = [prismatic(rng.normal(size=3)) if rng.random() < 0.3 else revolute(rng.normal(size=3), rng.normal(size=3))
            for _ in range(n)]
    M = np.eye(4)
    M[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    M[:3, 3] = rng.normal(size=3)
    return np.stack(cols, 1), M, "space" if seed % 2 else "body"


CHAINS = {"ur5": ur5, "wam": wam, "rrp": rrp, "rpr": rpr, "rph": rph, "rph_body": rph_body, "rrprrr": rrprrr,
          **{f"random{s}": (lambda s=s: random_chain(s, n=1 + s % 7)) for s in range(8)}}


def mr_pose(A, M, frame, q):
    return mr.FKinSpace(M, A, q) if frame == "space" else mr.FKinBody(M, A, q)


def configurations(n, k=5, seed=0):
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, size=(k, n))


def se3(V):
    """[V] (4×4) of a twist V = (ω, v), written out here."""
    w, v = V[:3], V[3:]
    out = np.zeros((4, 4))
    out[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    out[:3, 3] = v
    return out


def vee6(X):
    """The twist (ω, v) of a 4×4 matrix [V] (its rotation block's antisymmetric part)."""
    W = (X[:3, :3] - X[:3, :3].T) / 2
    return np.array([W[2, 1], W[0, 2], W[1, 0], *X[:3, 3]])


def tool_pose(model, q):
    return lw.kinematics(model, q)["tool"].T_WF


# --------------------------------------------------------------------------- against modern_robotics


@pytest.mark.parametrize("chain", CHAINS)
def test_the_tool_pose_is_the_book_product_of_exponentials(chain):
    A, M, frame = CHAINS[chain]()
    m = from_poe(A, M, frame=frame)
    Q = configurations(A.shape[1])
    T = tool_pose(m, Q)                                                 # one batched call
    for q, Tq in zip(Q, T):
        assert np.abs(Tq - mr_pose(A, M, frame, q)).max() < TOL
    assert np.abs(tool_pose(m, np.zeros(A.shape[1])) - M).max() < TOL   # home


@pytest.mark.parametrize("chain", CHAINS)
def test_the_jacobians_are_the_book_jacobians(chain):
    A, M, frame = CHAINS[chain]()
    m = from_poe(A, M, frame=frame)
    S = A if frame == "space" else mr.Adjoint(M) @ A
    B = mr.Adjoint(mr.TransInv(M)) @ S
    Q = configurations(A.shape[1], seed=1)
    Js, Jb = space_jacobian(m, Q), body_jacobian(m, Q)
    assert Js.shape == Jb.shape == (len(Q), 6, A.shape[1])
    for q, js, jb in zip(Q, Js, Jb):
        assert np.abs(js - mr.JacobianSpace(S, q)).max() < TOL
        assert np.abs(jb - mr.JacobianBody(B, q)).max() < TOL


def test_the_space_and_body_forms_of_one_chain_are_one_model():
    S, M, _ = rrprrr()
    B = mr.Adjoint(mr.TransInv(M)) @ S
    ms, mb = from_poe(S, M), from_poe(B, M, frame="body")
    Q = configurations(6, seed=2)
    assert np.abs(tool_pose(ms, Q) - tool_pose(mb, Q)).max() < TOL
    for q in Q:
        assert np.abs(mr.FKinBody(M, B, q) - mr.FKinSpace(M, S, q)).max() < TOL


# --------------------------------------------------------------------------- independent of modern_robotics


@pytest.mark.parametrize("chain", CHAINS)
def test_the_tool_pose_is_a_product_of_matrix_exponentials(chain):
    A, M, frame = CHAINS[chain]()
    m = from_poe(A, M, frame=frame)
    for q in configurations(A.shape[1], k=3, seed=3):
        factors = [scipy.linalg.expm(se3(A[:, i]) * q[i]) for i in range(len(q))]
        T = np.linalg.multi_dot([*factors, M, np.eye(4)]) if frame == "space" else \
            np.linalg.multi_dot([M, *factors, np.eye(4)])
        assert np.abs(tool_pose(m, q) - T).max() < 1e-11


def test_each_revolute_body_sits_on_its_axis_with_z_along_it():
    S, M, _ = rrprrr()
    m = from_poe(S, M)
    kin = lw.kinematics(m, np.zeros(6))
    for i in range(6):
        w, v = S[:3, i], S[3:, i]
        z, p = kin.R_WB[i + 1][:, 2], kin.p_WB[i + 1]
        if np.linalg.norm(w):
            assert np.abs(z - w).max() < TOL and np.abs(-np.cross(w, p) - v).max() < TOL
        else:
            assert np.abs(z - v).max() < TOL
    assert m.joint_type[1:] == ("R", "R", "P", "R", "R", "R", "fixed") and m.names[-1] == "tool"


@pytest.mark.parametrize("chain", ["ur5", "wam", "rrprrr", "random3", "random6"])
def test_the_jacobians_give_the_recursion_twists(chain):
    """J_s q̇ = (ω, v_p − ω × p) and J_b q̇ = (ω_F, v_F) with ω, v_p of lw.kinematics' tool frame."""
    A, M, frame = CHAINS[chain]()
    m = from_poe(A, M, frame=frame)
    q, qd, _ = lw.testing.random_state(m, batch=(4,), seed=4)
    F = lw.kinematics(m, q, qd)["tool"]
    Vs = np.concatenate([F.w_WF_W, F.v_WF_W - np.cross(F.w_WF_W, F.p_WF)], -1)
    Vb = np.concatenate([F.w_WF_F, F.v_WF_F], -1)
    assert np.abs(np.einsum("...ij,...j", space_jacobian(m, q), qd) - Vs).max() < TOL
    assert np.abs(np.einsum("...ij,...j", body_jacobian(m, q), qd) - Vb).max() < TOL


def _fd_twists(pose, q, h=1e-6):
    """Central differences: column j of J_s is vee(∂T/∂q_j T⁻¹), of J_b vee(T⁻¹ ∂T/∂q_j)."""
    T = pose(q)
    Ti = np.linalg.inv(T)
    Js, Jb = [], []
    for j in range(len(q)):
        e = np.zeros(len(q))
        e[j] = h
        dT = (pose(q + e) - pose(q - e)) / (2 * h)
        Js.append(vee6(dT @ Ti))
        Jb.append(vee6(Ti @ dT))
    return np.stack(Js, 1), np.stack(Jb, 1)


@pytest.mark.parametrize("chain", ["ur5", "wam", "rrp", "random1", "random4"])
def test_the_jacobians_are_derivatives_of_the_pose(chain):
    A, M, frame = CHAINS[chain]()
    m = from_poe(A, M, frame=frame)
    for q in configurations(A.shape[1], k=2, seed=5):
        Js, Jb = _fd_twists(lambda x: tool_pose(m, x), q)
        assert np.abs(space_jacobian(m, q) - Js).max() < 1e-8
        assert np.abs(body_jacobian(m, q) - Jb).max() < 1e-8


def test_complex_steps_of_the_pose_give_the_jacobians():
    """∂T/∂q_j = Im T(q + i h e_j) / h (h = 1e-20, no cancellation): the columns to rounding."""
    A, M, frame = random_chain(5, n=6)
    m = from_poe(A, M, frame=frame)
    q = configurations(6, k=1, seed=8)[0]
    T = tool_pose(m, q)
    for j in range(6):
        dT = np.imag(tool_pose(m, q + 1e-20j * np.eye(6)[j])) / 1e-20
        assert np.abs(space_jacobian(m, q)[:, j] - vee6(dT @ np.linalg.inv(T))).max() < TOL
        assert np.abs(body_jacobian(m, q)[:, j] - vee6(np.linalg.inv(T) @ dT)).max() < TOL
    Jc = space_jacobian(m, q + 0j)
    assert np.iscomplexobj(Jc) and np.abs(Jc - space_jacobian(m, q)).max() < 1e-15


@pytest.mark.parametrize("seed", range(3))
def test_any_model_any_body_and_named_frame(seed):
    """Not only POE models: a random tree (post placements, P joints, branches) and its named frames."""
    m = lw.testing.random_tree(7, seed=seed, n_frames=3)
    q = lw.testing.random_state(m, seed=seed)[0]
    for target in [dict(body="b5"), dict(point="f1"), dict(point="f2"), dict(body="b3", point=[0.2, -0.1, 0.3])]:
        if "point" in target and isinstance(target["point"], str):
            pose = lambda x, f=target["point"]: lw.kinematics(m, x)[f].T_WF
        else:
            b, r = target["body"], np.array(target.get("point", np.zeros(3)))
            pose = lambda x, b=b, r=r: lw.kinematics(m, x)[b].T_WF @ np.vstack([np.c_[np.eye(3), r], [0, 0, 0, 1]])
        Js, Jb = _fd_twists(pose, q)
        assert np.abs(space_jacobian(m, q, **target) - Js).max() < 1e-8
        assert np.abs(body_jacobian(m, q, **target) - Jb).max() < 1e-8
        T = pose(q)                                               # J_s = Ad_T J_b
        assert np.abs(space_jacobian(m, q, **target) - mr.Adjoint(T) @ body_jacobian(m, q, **target)).max() < TOL


def test_the_space_jacobian_does_not_depend_on_the_point():
    m = lw.mechanisms.puma560()
    q = configurations(m.nq, k=1, seed=6)[0]
    J0 = space_jacobian(m, q)
    assert np.abs(space_jacobian(m, q, point=[0.3, -0.2, 0.5]) - J0).max() < TOL
    assert np.abs(body_jacobian(m, q, point=[0.3, -0.2, 0.5]) - body_jacobian(m, q)).max() > 1e-3


def test_batches_of_any_shape_are_sample_by_sample():
    m = from_poe(*ur5()[:2])
    Q = np.random.default_rng(7).normal(size=(2, 3, 6))
    Js, Jb = space_jacobian(m, Q), body_jacobian(m, Q)
    assert Js.shape == Jb.shape == (2, 3, 6, 6)
    for idx in np.ndindex(2, 3):
        assert np.abs(Js[idx] - space_jacobian(m, Q[idx])).max() < 1e-15
        assert np.abs(Jb[idx] - body_jacobian(m, Q[idx])).max() < 1e-15


def test_symbolic_joint_values_give_the_numeric_jacobian():
    import sympy as sp
    S, M, _ = rrp()
    m = from_poe(S, M)
    qs = np.array(sp.symbols("a b c"), dtype=object)
    q = np.array([0.3, -1.1, 0.25])
    Js = space_jacobian(m, qs)
    sub = dict(zip(qs, q))
    num = np.array([[float(sp.sympify(x).subs(sub)) for x in row] for row in Js])
    assert np.abs(num - space_jacobian(m, q)).max() < TOL


# --------------------------------------------------------------------------- names and bad input


def test_names_and_coordinate_names():
    S, M, _ = rrp()
    m = from_poe(S, M, names=["shoulder", "elbow", "slide"], q_names=["t1", "t2", "d3"])
    assert m.names == ("ground", "shoulder", "elbow", "slide", "tool") and m.q_names == ("t1", "t2", "d3")


def _bad_cases():
    S, M, _ = rpr()
    long_w, long_v, zero, nan = S.copy(), S.copy(), S.copy(), S.copy()
    long_w[:3, 0] *= 2
    long_v[3:, 1] *= 0.5
    zero[:, 1] = 0
    nan[0, 0] = np.nan
    Mrow, Mrefl, Mskew = M.copy(), M.copy(), M.copy()
    Mrow[3, 0] = 1
    Mrefl[:3, 0] *= -1
    Mskew[0, 1] = 0.3
    return [
        (dict(screw_axes=long_w), "‖ω‖ = 1"),
        (dict(screw_axes=long_v), "‖v‖ = 1"), (dict(screw_axes=zero), "zero screw"),
        (dict(screw_axes=nan), "non-finite"), (dict(screw_axes=S.T), "transpose"),
        (dict(screw_axes=S[:, 0]), "shape (6, n)"), (dict(screw_axes=np.zeros((6, 0))), "n ≥ 1"),
        (dict(screw_axes=[["a"] * 3] * 6), "numbers"),
        (dict(M=np.eye(3)), "4×4"), (dict(M=Mrow), "last row"), (dict(M=Mrefl), "det +1"),
        (dict(M=Mskew), "orthonormal"), (dict(M=np.full((4, 4), np.inf)), "non-finite"),
        (dict(frame="world"), "'space'"), (dict(names=["a", "b"]), "3 names"),
        (dict(q_names=["t", "t", "u"]), "used twice"), (dict(names=["a", "tool", "c"]), "already exists"),
        (dict(names=["a", "", "c"]), "non-empty"),
    ]


@pytest.mark.parametrize("case,words", _bad_cases())
def test_bad_input_is_a_model_error_that_says_what(case, words):
    S, M, _ = rpr()
    kw = dict(screw_axes=S, M=M) | case
    with pytest.raises(ModelError, match=re.escape(words)):
        from_poe(kw.pop("screw_axes"), kw.pop("M"), **kw)


def test_a_helical_screw_is_an_H_joint_that_matches_the_book():
    """ω·v = h ≠ 0 makes an "H" joint of pitch h; FKinSpace/FKinBody's own docstring examples (pitch 0.1)
    and their printed answers (computed here by the package, not copied) agree to 1e-12."""
    for make, q in ((rph, [np.pi / 2, 3, np.pi]), (rph_body, [np.pi / 2, 3, np.pi])):
        A, M, frame = make()
        m = from_poe(A, M, frame=frame)
        assert m.joint_type[1:4] == ("R", "P", "H") and abs(m.pitch[3] - 0.1) < 1e-15
        assert np.abs(tool_pose(m, q) - mr_pose(A, M, frame, q)).max() < 1e-12
    h = rph()[0]                            # the pitch's sign: ω = −z, v·ω = +0.1: along ω, +0.1 per radian
    m = from_poe(h, rph()[1])
    d = tool_pose(m, [0, 0, 1.0])[:3, 3] - tool_pose(m, [0, 0, 0.0])[:3, 3]
    rot = mr.FKinSpace(rph()[1], rpr()[0], [0, 0, 1.0])[:3, 3] - rph()[1][:3, 3]
    assert np.abs(d - rot - 0.1 * np.array([0, 0, -1.0])).max() < 1e-12
