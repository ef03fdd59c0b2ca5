"""Oriented named points of a Mechanism: full named frames in the compiled tree and in mechanism files.

* ``Mechanism.add_point(..., R=/rpy=)``: the compiled tree names the point as a frame with that
  R_BF, so ``frame_kinematics`` of it equals an independent computation from the body's motion
  (R_WB R_BF; ω, α, v, a of the point rotated by R_BFᵀ) and central differences along the motion
  — for a tree and for closed loops (4-bar, slider-crank), where the rates come from ``motion``.
* Files: ``R``/``rpy`` of a ``[[point]]`` round-trip bit for bit; ``rpy`` is ``rpy_to_R``; both, or a
  non-rotation, is an error naming the key; the identity is not written.
* ``mechanism_from_model`` keeps R_BF: a ModelBuilder model, a random tree and the UR5 URDF (with
  tool frames added) give, through mechanism → file → mechanism → compile, the original model's
  ``frame_kinematics`` for every named frame and every body to 1e-12.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import TOL_FD, central, erd_robots_dir

import linkwork as lw
from linkwork.errors import ModelError
from linkwork.io import (MechanismFileError, dump_mechanism, load_mechanism, load_urdf, mechanism_differences,
                         mechanism_from_model, parse_mechanism)
from linkwork.loops import Mechanism, solve
from linkwork.mechanisms.parallel import four_bar, slider_crank
from linkwork.model import Frame, ModelBuilder
from linkwork.points import frame_kinematics, point_kinematics
from linkwork.so3 import rpy_to_R, skew
from linkwork.testing import random_rotation, random_state, random_tree

UR5 = "ur_description/urdf/ur5_robot.urdf"


def _expected_frame(kin, body, p_BF, R_BF):
    """Frame F fixed on ``body`` from the body's motion and the point's, not from frame_kinematics:
    R_WF = R_WB R_BF, ω_F = R_BFᵀ ω_B, α_F = R_BFᵀ α_B, v_F = R_BFᵀ v_Q_B, a_F = R_BFᵀ a_Q_B."""
    b = kin.index(body)
    pk = point_kinematics(kin, b, p_BF, expressed_in=kin.model.names[b])
    R_BF = np.asarray(R_BF)
    out = dict(R=kin.R_WB[..., b, :, :] @ R_BF, p=pk.p)
    # x @ R_BF is R_BFᵀ x for a batch of row vectors x
    if kin.w_WB_B is not None:
        out.update(w=kin.w_WB_B[..., b, :] @ R_BF, v=pk.v @ R_BF)
    if kin.alpha_WB_B is not None:
        out.update(alpha=kin.alpha_WB_B[..., b, :] @ R_BF, a=pk.a @ R_BF)
    return out


def _assert_frame(fk, exp, atol):
    assert np.allclose(fk.R_WF, exp["R"], rtol=0, atol=atol)
    assert np.allclose(fk.p_WF, exp["p"], rtol=0, atol=atol)
    for k, got in (("w", fk.w_WF_F), ("v", fk.v_WF_F), ("alpha", fk.alpha_WF_F), ("a", fk.a_WF_F)):
        if k in exp:
            assert np.allclose(got, exp[k], rtol=0, atol=atol), k


def _frames_equal(model_a, model_b, seed=0, n=6, tol=1e-12):
    """Every named frame of ``model_a`` (and every body) has the same frame_kinematics in ``model_b``."""
    assert model_a.q_names == model_b.q_names
    q, qd, qdd = random_state(model_a, (n,), seed=seed)
    ka, kb = lw.kinematics(model_a, q, qd, qdd), lw.kinematics(model_b, q, qd, qdd)
    names = list(model_a.frames) + list(model_a.names[1:])
    assert set(model_a.frames) <= set(model_b.frames)
    for name in names:
        fa, fb = frame_kinematics(ka, name), frame_kinematics(kb, name)
        for attr in ("R_WF", "p_WF", "w_WF_F", "v_WF_F", "alpha_WF_F", "a_WF_F"):
            x, y = getattr(fa, attr), getattr(fb, attr)
            scale = 1.0 + np.abs(x).max()
            assert np.allclose(x, y, rtol=0, atol=tol * scale), (name, attr, np.abs(x - y).max())
    return names


# ============================================================================ the API
def _tree_mechanism():
    m = Mechanism("tree")
    m.add_joint("q1", "R", "ground", "a", axis=(0.2, 0.3, 1.0), rpy=(0.1, 0.2, -0.3))
    m.add_joint("s", "P", "a", "b", xyz=(0.4, 0.1, 0.0), axis=(1, 0, 0))
    m.add_joint("sph", "spherical", "b", "c", xyz=(0.0, 0.3, 0.2), child_xyz=(0.1, 0.0, -0.2),
                child_rpy=(0.5, -0.4, 0.2))
    m.add_joint("q2", "R", "c", "d", xyz=(0.3, 0.0, 0.0), axis=(0, 1, 0))
    m.add_point("tcp", "d", (0.2, -0.1, 0.35), rpy=(0.7, -1.1, 2.3))
    m.add_point("mid", "c", (0.05, 0.2, 0.0), R=random_rotation(np.random.default_rng(3)))
    m.add_point("plain", "b", (0.1, 0.0, 0.0))
    m.actuated = ["q1", "s", "q2"]
    return m


def test_add_point_keeps_points_as_pairs_and_orientations_apart():
    m = _tree_mechanism()
    for name, (body, xyz) in m.points.items():            # consumers unpack 2-tuples
        assert isinstance(body, str) and xyz.shape == (3,)
    assert set(m.point_R) == {"tcp", "mid"}                # the identity is not stored
    assert np.array_equal(m.point_rotation("tcp"), rpy_to_R(np.array([0.7, -1.1, 2.3])))
    assert np.array_equal(m.point_rotation("plain"), np.eye(3))
    m.add_point("zero", "a", (0, 0, 0), rpy=(0, 0, 0))
    assert "zero" not in m.point_R
    tree = m.compile().tree
    for name in m.points:
        f = tree.frame(name)
        assert tree.names[f.body] == m.points[name][0]
        assert np.array_equal(f.R_BF, m.point_rotation(name)) and np.array_equal(f.p_BF, m.points[name][1])


def test_add_point_rejects_bad_orientations():
    m = Mechanism("m")
    m.add_joint("j", "R", "ground", "b")
    with pytest.raises(ModelError, match="point 'p': give either R or rpy, not both"):
        m.add_point("p", "b", (0, 0, 0), R=np.eye(3), rpy=(0, 0, 0))
    with pytest.raises(ModelError, match="point 'p': rotation is not orthonormal"):
        m.add_point("p", "b", (0, 0, 0), R=np.diag([1.0, 2.0, 1.0]))
    with pytest.raises(ModelError, match="point 'p': rotation is not orthonormal"):
        m.add_point("p", "b", (0, 0, 0), R=np.diag([1.0, 1.0, -1.0]))        # a reflection
    with pytest.raises(ModelError, match="point 'p': rotation must be 3×3"):
        m.add_point("p", "b", (0, 0, 0), R=np.eye(2))
    assert "p" not in m.points and "p" not in m.point_R


def test_tree_mechanism_frame_kinematics_of_an_oriented_point():
    m = _tree_mechanism()
    tree = m.compile().tree
    q, qd, qdd = random_state(tree, (7,), seed=4)
    kin = lw.kinematics(tree, q, qd, qdd)
    for name in ("tcp", "mid", "plain"):
        body, xyz = m.points[name]
        _assert_frame(frame_kinematics(kin, name), _expected_frame(kin, body, xyz, m.point_rotation(name)), 1e-12)

    # along q(t): d/dt R_WF = R_WF [ω_F]×, d/dt (R_WF ω_F) = R_WF α_F, d/dt p_WF = R_WF v_F
    def fk(q_, qd_, qdd_):
        return frame_kinematics(lw.kinematics(tree, q_, qd_, qdd_), "tcp")

    f0 = fk(q, qd, qdd)
    Rd = central(lambda *s: fk(*s).R_WF, q, qd, qdd)
    assert np.allclose(Rd, f0.R_WF @ skew(f0.w_WF_F), rtol=0, atol=TOL_FD)
    wd = central(lambda *s: np.einsum("...ij,...j->...i", fk(*s).R_WF, fk(*s).w_WF_F), q, qd, qdd)
    assert np.allclose(wd, np.einsum("...ij,...j->...i", f0.R_WF, f0.alpha_WF_F), rtol=0, atol=TOL_FD)
    pd = central(lambda *s: fk(*s).p_WF, q, qd, qdd)
    assert np.allclose(pd, np.einsum("...ij,...j->...i", f0.R_WF, f0.v_WF_F), rtol=0, atol=TOL_FD)


LOOPS = {
    "four_bar": (lambda: four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5), "coupler", "theta2",
                 np.array([0.3, 1.0, 2.2, 4.0])),
    "slider_crank": (lambda: slider_crank(crank=1.0, rod=3.0, offset=0.2), "rod", "theta",
                     np.array([0.1, 1.3, 2.9, 5.0])),
}


@pytest.mark.parametrize("case", sorted(LOOPS))
def test_closed_loop_frame_kinematics_of_an_oriented_point(case):
    build, body, act, th = LOOPS[case]
    R_BF = rpy_to_R(np.array([0.4, -0.9, 1.7]))
    m = build()
    m.add_point("tcp", body, (1.2, 0.3, -0.1), R=R_BF)
    sol = solve(m, {act: th})
    assert np.all(sol.converged)
    rate, acc = 0.8, -0.5
    mot = sol.motion({act: np.full_like(th, rate)}, {act: np.full_like(th, acc)})
    kin = mot.kinematics
    fk = frame_kinematics(kin, "tcp")
    _assert_frame(fk, _expected_frame(kin, body, m.points["tcp"][1], R_BF), 1e-12)
    R, p = sol.pose("tcp")
    assert np.allclose(R, fk.R_WF, rtol=0, atol=1e-14) and np.allclose(p, fk.p_WF, rtol=0, atol=1e-14)
    pf = mot.frame("tcp")                                  # the LoopMotion's PointFrame of the named point
    assert np.allclose(pf.R, fk.R_WF, rtol=0, atol=1e-14)
    assert np.allclose(pf.w_body, fk.w_WF_F, rtol=0, atol=1e-12)
    assert np.allclose(pf.alpha_body, fk.alpha_WF_F, rtol=0, atol=1e-12)
    assert np.allclose(pf.pd, np.einsum("...ij,...j->...i", fk.R_WF, fk.v_WF_F), rtol=0, atol=1e-12)
    assert np.allclose(pf.pdd, np.einsum("...ij,...j->...i", fk.R_WF, fk.a_WF_F), rtol=0, atol=1e-12)
    # differences along the solved path θ(t) = θ + rate t + ½ acc t²
    h = 1e-4
    guess = np.repeat(sol.q_tree[:, None, :], 2, axis=1)
    sp = solve(m, {act: th[:, None] + rate * np.array([-h, h]) + 0.5 * acc * h * h}, guess)
    Rs, ps = sp.pose("tcp")
    Rd = (Rs[:, 1] - Rs[:, 0]) / (2 * h)
    assert np.allclose(Rd, fk.R_WF @ skew(fk.w_WF_F), rtol=0, atol=1e-6)
    assert np.allclose((ps[:, 1] - ps[:, 0]) / (2 * h), np.einsum("...ij,...j->...i", fk.R_WF, fk.v_WF_F),
                       rtol=0, atol=1e-6)
    # the orientation is an output only: the same mechanism without it solves to the same q
    ref = build()
    ref.add_point("tcp", body, (1.2, 0.3, -0.1))
    assert np.array_equal(solve(ref, {act: th}).q_tree, sol.q_tree)
    assert np.allclose(solve(ref, {act: th}).pose("tcp")[0] @ R_BF, R, rtol=0, atol=1e-14)


# ============================================================================ files
def test_file_round_trip_keeps_point_orientations_bit_for_bit():
    rng = np.random.default_rng(11)
    m = _tree_mechanism()
    for k in range(4):
        m.add_point(f"r{k}", "d", rng.normal(size=3), R=random_rotation(rng))
    text = dump_mechanism(m)
    back = parse_mechanism(text)
    assert mechanism_differences(back, m) == []
    assert set(back.point_R) == set(m.point_R)
    for n in m.points:
        assert np.array_equal(back.point_rotation(n), m.point_rotation(n)), n
    assert dump_mechanism(back) == text                     # a fixed point
    tables = {t.split('name = "')[1].split('"')[0]: t for t in text.split("[[point]]")[1:]}
    assert "\nR = " not in tables["plain"] and "\nR = " in tables["tcp"]    # identity: not written
    assert "rpy" not in text                                # rotations are written as matrices
    _frames_equal(m.compile().tree, back.compile().tree, seed=5, tol=0.0)


def test_mechanism_differences_sees_a_point_orientation():
    a, b = _tree_mechanism(), _tree_mechanism()
    b.point_R["tcp"] = b.point_R["tcp"] @ rpy_to_R(np.array([0.0, 0.0, 1e-9]))
    d = mechanism_differences(a, b)
    assert len(d) == 1 and d[0].startswith("point 'tcp' R:")
    assert mechanism_differences(a, b, tol=1e-6) == []


_FILE = """[mechanism]
name = "m"

[[joint]]
name = "j"
type = "R"
parent = "ground"
child = "b"

[[point]]
name = "tcp"
body = "b"
xyz = [0.1, 0.2, 0.3]
{extra}
"""


def test_file_rpy_is_rpy_to_R_and_R_is_kept_as_written():
    rpy = [0.31, -0.72, 1.93]
    m = parse_mechanism(_FILE.format(extra=f"rpy = {rpy}"))
    assert np.array_equal(m.point_rotation("tcp"), rpy_to_R(np.array(rpy)))
    api = Mechanism("m", actuated=["j"])
    api.add_joint("j", "R", "ground", "b")
    api.add_point("tcp", "b", (0.1, 0.2, 0.3), rpy=rpy)
    assert mechanism_differences(m, api) == []
    R = random_rotation(np.random.default_rng(2))
    rows = ",\n     ".join("[" + ", ".join(repr(float(x)) for x in r) + "]" for r in R)
    m = parse_mechanism(_FILE.format(extra=f"R = [{rows}]"))
    assert np.array_equal(m.point_rotation("tcp"), R)
    m = parse_mechanism(_FILE.format(extra='rpy = [0, 0, "pi/2"]'))          # expressions, as for joints
    assert np.array_equal(m.point_rotation("tcp"), rpy_to_R(np.array([0.0, 0.0, np.pi / 2])))
    m = parse_mechanism(_FILE.format(extra="R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]"))
    assert m.point_R == {}


def test_file_orientation_errors_name_the_key():
    with pytest.raises(MechanismFileError) as e:
        parse_mechanism(_FILE.format(extra="rpy = [0, 0, 1]\nR = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]"), "x.toml")
    assert e.value.key == "point[1].R" and e.value.line == 15
    assert e.value.problem == "give either 'R' or 'rpy', not both"
    with pytest.raises(MechanismFileError) as e:
        parse_mechanism(_FILE.format(extra="R = [[1, 0, 0], [0, 1, 0], [0, 0, -1]]"), "x.toml")
    assert e.value.key == "point[1].R" and "not orthonormal with determinant +1" in e.value.problem
    with pytest.raises(MechanismFileError) as e:
        parse_mechanism(_FILE.format(extra="R = [[1, 0, 0], [0, 1, 0]]"), "x.toml")
    assert e.value.key == "point[1].R" and "3×3 matrix" in e.value.problem
    with pytest.raises(MechanismFileError) as e:
        parse_mechanism(_FILE.format(extra="rpy = [0, 1]"), "x.toml")
    assert e.value.key == "point[1].rpy" and "3 numbers" in e.value.problem
    with pytest.raises(MechanismFileError, match=r"point\[1\]: unknown key 'rpyy'; did you mean 'rpy'\?"):
        parse_mechanism(_FILE.format(extra="rpyy = [0, 0, 1]"), "x.toml")


def test_documented_point_example():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "docs" / "file-format.md").read_text(encoding="utf-8")
    blocks = [b for b in re.findall(r"^```toml\n(.*?)^```", text, re.S | re.M) if "tool frame" in b]
    assert len(blocks) == 1
    m = parse_mechanism(blocks[0])
    R = m.point_rotation("tcp")
    assert np.array_equal(R, rpy_to_R(np.array([0.0, np.pi / 2, 0.0])))
    assert np.allclose(R[:, 2], [1, 0, 0], atol=1e-15)          # "the tool's z axis along the rod's x axis"


# ============================================================================ from a tree model
def _oriented_builder_model():
    b = ModelBuilder()
    b.add_body("l1", "ground", "R", xyz=(0, 0, 0.3), rpy=(0.2, 0.0, 0.1), axis=(0, 0, 1))
    b.add_body("l2", "l1", "P", xyz=(0.2, 0.0, 0.1), axis=(0.3, 0.2, 1.0), post_R=rpy_to_R(np.array([0.4, 0.1, -0.2])),
               post_xyz=(0.0, 0.05, 0.1))
    b.add_body("l3", "l2", "spherical", xyz=(0.1, 0.1, 0.0))
    b.add_body("tool", "l3", "fixed", xyz=(0.0, 0.0, 0.12), rpy=(0.0, 0.5, 0.0))
    b.add_frame("tcp", "tool", xyz=(0.01, -0.02, 0.08), rpy=(1.2, -0.6, 2.5))
    b.add_frame("camera", "l2", xyz=(0.0, 0.1, 0.0), rpy=(-2.0, 0.3, 0.9))
    b.add_frame("marker", "l1", xyz=(0.2, 0.0, 0.0))                            # a plain point
    return b.build()


def _check_model_round_trip(model, name, seed):
    mech = mechanism_from_model(model, name=name)
    for fname, f in model.frames.items():
        body, xyz = mech.points[fname]
        assert body == model.names[f.body] and np.array_equal(xyz, f.p_BF)
        assert np.array_equal(mech.point_rotation(fname), f.R_BF), fname
    back = parse_mechanism(dump_mechanism(mech))
    assert mechanism_differences(back, mech) == []
    for m in (mech, back):
        names = _frames_equal(model, m.compile().tree, seed=seed)
    return mech, names


def test_mechanism_from_model_keeps_frame_orientations():
    model = _oriented_builder_model()
    mech, names = _check_model_round_trip(model, "builder", seed=1)
    assert {"tcp", "camera", "marker"} <= set(names)
    assert set(mech.point_R) == {"tcp", "camera"}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mechanism_from_random_tree_keeps_frame_orientations(seed):
    model = random_tree(7, seed=seed, n_frames=4)
    assert any(not np.array_equal(f.R_BF, np.eye(3)) for f in model.frames.values())
    _check_model_round_trip(model, f"random{seed}", seed=seed)


def test_ur5_urdf_with_tool_frames_through_a_mechanism_file(tmp_path):
    path = erd_robots_dir() / UR5
    plain = load_urdf(path)
    rng = np.random.default_rng(7)
    frames = {n: Frame(n, plain.body_index(b), random_rotation(rng), rng.normal(scale=0.1, size=3))
              for n, b in (("tcp", "tool0"), ("flange_cam", "wrist_3_link"), ("elbow_marker", "forearm_link"))}
    model = dataclasses.replace(plain, frames=frames)
    mech, names = _check_model_round_trip(model, "ur5", seed=3)
    assert set(frames) <= set(names) and set(mech.point_R) == set(frames)
    f = tmp_path / "ur5_tools.toml"
    f.write_text(dump_mechanism(mech), encoding="utf-8")
    _frames_equal(model, load_mechanism(f).compile().tree, seed=4)
    # the URDF itself (no named frames; fixed links such as tool0 are bodies) through load_mechanism
    _frames_equal(plain, load_mechanism(path).compile().tree, seed=5)
