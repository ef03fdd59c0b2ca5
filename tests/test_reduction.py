"""merge_fixed: folding fixed joints into frames changes no motion.

Every check computes the same quantity two ways — on the original model, where a
fixed body is a body of the recursion, and on the reduced one, where it is a
named frame on its nearest surviving ancestor — and compares them to 1e-12:

* kept bodies: R_WB, p_WB, w/v/alpha/a (in B) and the world and body Jacobians;
* removed bodies: ``frame_kinematics(reduced, name)`` against the original body's
  motion, and the world Jacobian of the frame's origin;
* named frames (also those that sat on removed bodies): ``frame_kinematics``;
* the UR5 URDF, additionally against Pinocchio's joint placements and motions;
* a symbolic model, by substituting numbers into both symbolic results.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp

import linkwork as lw
from helpers import erd_robots_dir
from linkwork.errors import ModelError
from linkwork.reduction import merge_fixed
from linkwork.testing import random_rotation, random_state, random_tree

TOL = 1e-12
BATCH = (3,)

# (n, branching, prismatic_fraction, fixed_fraction, post_fraction, seed)
TREES = [
    (6, 0.4, 0.3, 0.3, 0.3, 0),
    (8, 0.5, 0.3, 0.4, 0.5, 1),
    (10, 0.4, 0.3, 0.3, 0.4, 2),
    (12, 0.6, 0.4, 0.5, 0.5, 3),
    (12, 0.3, 0.2, 0.4, 0.6, 4),
    (15, 0.5, 0.3, 0.3, 0.3, 5),
    (15, 0.7, 0.3, 0.6, 0.7, 6),
    (20, 0.4, 0.3, 0.4, 0.5, 7),
]
BODY_FIELDS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")
FRAME_FIELDS = ("R_WF", "p_WF", "w_WF_F", "v_WF_F", "alpha_WF_F", "a_WF_F")


def _tree(spec):
    n, br, pf, ff, post, seed = spec
    return random_tree(n, branching=br, prismatic_fraction=pf, fixed_fraction=ff, post_fraction=post,
                       seed=seed, n_frames=6)


def _chain_tree():
    """Hand-made: fixed bodies on the ground, chains of fixed bodies with post placements, a fixed body
    with several children (moving and fixed), frames on fixed bodies, a fixed leaf."""
    rng = np.random.default_rng(123)

    def place():
        return dict(xyz=rng.normal(scale=0.5, size=3), R=random_rotation(rng))

    def post():
        return dict(post_xyz=rng.normal(scale=0.4, size=3), post_R=random_rotation(rng))

    b = lw.ModelBuilder()
    b.add_body("mount", "ground", "fixed", **place(), **post())
    b.add_body("base", "mount", "fixed", **place())
    b.add_body("a", "base", "R", axis=rng.normal(size=3), **place(), **post())
    b.add_body("f1", "a", "fixed", **place(), **post())
    b.add_body("f2", "f1", "fixed", **place(), **post())
    b.add_body("f3", "f2", "fixed", **place())
    b.add_body("c", "f3", "P", axis=rng.normal(size=3), **place())
    b.add_body("d", "f2", "R", axis=rng.normal(size=3), **place(), **post())
    b.add_body("e", "f3", "R", axis=rng.normal(size=3), **place())
    b.add_body("tip", "e", "fixed", **place(), **post())
    b.add_body("side", "base", "P", axis=rng.normal(size=3), **place())
    for k, body in enumerate(("mount", "f2", "f3", "tip", "c", "a")):
        b.add_frame(f"F{k}", body, xyz=rng.normal(scale=0.3, size=3), R=random_rotation(rng))
    return b.build()


MODELS = {f"tree{k}": (lambda s=s: _tree(s)) for k, s in enumerate(TREES)}
MODELS["chain_tree"] = _chain_tree


def _body(kin, field, b):
    """Row ``b`` (the body axis) of a Kinematics field, batched or not."""
    return np.take(getattr(kin, field), b, axis=-3 if field == "R_WB" else -2)


def _removed(model, keep=()):
    kept = {model.body_index(k) for k in keep}
    return [i for i in range(1, model.n_bodies) if model.joint_type[i] == "fixed" and i not in kept]


def _close(got, want, what):
    got, want = np.asarray(got, float), np.asarray(want, float)
    assert got.shape == want.shape, f"{what}: shape {got.shape} != {want.shape}"
    err = np.abs(got - want).max() if got.size else 0.0
    assert err < TOL, f"{what}: max abs error {err:.3e}"


def _check_agreement(model, reduced, q, qd, qdd, keep=()):
    """Every body and frame of ``model`` has the same motion in ``reduced``."""
    kin = lw.kinematics(model, q, qd, qdd)
    red = lw.kinematics(reduced, q, qd, qdd)
    removed = set(_removed(model, keep))
    for b in range(1, model.n_bodies):
        name = model.names[b]
        if b in removed:
            assert name not in reduced.names and name in reduced.frames, name
            fk = lw.frame_kinematics(red, name)
            for bf, ff in zip(BODY_FIELDS, FRAME_FIELDS):
                _close(getattr(fk, ff), _body(kin, bf, b), f"removed body {name}: {bf}")
        else:
            r = reduced.body_index(name)
            for f in BODY_FIELDS:
                _close(_body(red, f, r), _body(kin, f, b), f"kept body {name}: {f}")
    for name in model.frames:
        want, got = lw.frame_kinematics(kin, name), lw.frame_kinematics(red, name)
        for f in FRAME_FIELDS:
            _close(getattr(got, f), getattr(want, f), f"frame {name}: {f}")


def _check_jacobians(model, reduced, q, keep=()):
    removed = set(_removed(model, keep))
    for b in range(1, model.n_bodies):
        name = model.names[b]
        if b in removed:      # the origin of the frame it became; body rows would be in a different frame
            _close(lw.jacobian(reduced, q, point=name, frame="world"),
                   lw.jacobian(model, q, body=name, frame="world"), f"world Jacobian of removed {name}")
        else:
            for frame in ("world", "body"):
                _close(lw.jacobian(reduced, q, body=name, frame=frame),
                       lw.jacobian(model, q, body=name, frame=frame), f"{frame} Jacobian of {name}")
    for name in model.frames:
        _close(lw.jacobian(reduced, q, point=name, frame="world"),
               lw.jacobian(model, q, point=name, frame="world"), f"world Jacobian of frame {name}")


def _check_valid(reduced, original):
    assert isinstance(reduced, lw.Model)
    assert reduced.parent[0] == -1 and reduced.names[0] == "ground"
    assert all(0 <= reduced.parent[i] < i for i in range(1, reduced.n_bodies))
    for f in ("axis", "R_PJ", "p_PJ", "R_MB", "p_MB", "q_limits"):
        assert not getattr(reduced, f).flags.writeable, f
    for fr in reduced.frames.values():
        assert not fr.R_BF.flags.writeable and not fr.p_BF.flags.writeable, fr.name
        assert 0 <= fr.body < reduced.n_bodies
    with pytest.raises(TypeError):
        reduced.frames["x"] = None                                     # read-only mapping
    assert not set(reduced.names) & set(reduced.frames)
    assert reduced.q_names == original.q_names
    np.testing.assert_array_equal(reduced.q_limits, original.q_limits)
    kept = [original.names.index(n) for n in reduced.names]
    assert kept == sorted(kept)                                        # surviving bodies keep their order
    assert [original.q_index[i] for i in kept] == list(reduced.q_index)
    assert [original.has_post[i] for i in kept] == list(reduced.has_post)
    np.testing.assert_array_equal(reduced.axis, original.axis[kept])


# --------------------------------------------------------------------------- random trees
@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_body_and_frame_keeps_its_motion(name):
    model = MODELS[name]()
    reduced = merge_fixed(model)
    removed = _removed(model)
    assert removed, "the test model must have fixed bodies to fold"
    assert reduced.n_bodies == model.n_bodies - len(removed)
    assert "fixed" not in reduced.joint_type[1:]
    _check_valid(reduced, model)
    q, qd, qdd = random_state(model, batch=BATCH, seed=sum(map(ord, name)))
    _check_agreement(model, reduced, q, qd, qdd)
    _check_agreement(model, reduced, q[0], qd[0], qdd[0])             # unbatched too
    _check_jacobians(model, reduced, q)


def test_the_models_cover_the_interesting_cases():
    """The cases above include chains of fixed bodies, fixed bodies with a post placement, with moving
    children, on the ground, with several children, and frames on removed bodies."""
    seen = dict(chain=0, post=0, moving_child=0, on_ground=0, branching=0, frame_on_removed=0, prismatic=0)
    for make in MODELS.values():
        m = make()
        rem = set(_removed(m))
        for i in rem:
            kids = m.children(i)
            seen["chain"] += m.parent[i] in rem
            seen["post"] += m.has_post[i]
            seen["moving_child"] += any(c not in rem for c in kids)
            seen["on_ground"] += m.parent[i] == 0
            seen["branching"] += len(kids) > 1
        seen["frame_on_removed"] += sum(f.body in rem for f in m.frames.values())
        seen["prismatic"] += sum(1 for t in m.joint_type if t == "P")
    assert all(seen.values()), seen


def test_frames_on_removed_bodies_move_to_the_surviving_ancestor():
    model = _chain_tree()
    reduced = merge_fixed(model)
    assert reduced.names == ("ground", "a", "c", "d", "e", "side")
    # F0 on mount (on the ground), F1 on f2, F2 on f3 (a chain on a), F3 on tip (on e)
    assert [reduced.names[reduced.frames[f"F{k}"].body] for k in range(6)] == ["ground", "a", "a", "e", "c", "a"]
    for k in (4, 5):                                                    # frames on kept bodies: unchanged
        f, g = model.frames[f"F{k}"], reduced.frames[f"F{k}"]
        np.testing.assert_array_equal(g.R_BF, f.R_BF)
        np.testing.assert_array_equal(g.p_BF, f.p_BF)
    assert reduced.parent[reduced.body_index("c")] == reduced.body_index("a")
    assert reduced.parent[reduced.body_index("side")] == 0
    # the composed placement is not the identity, so the comparison below is not vacuous
    assert np.abs(reduced.frames["f3"].p_BF).max() > 0.1
    q, qd, qdd = random_state(model, batch=(5,), seed=9)
    _check_agreement(model, reduced, q, qd, qdd)


def test_nothing_to_remove_and_idempotence():
    model = random_tree(6, fixed_fraction=0.0, seed=3)
    assert "fixed" not in model.joint_type[1:]
    same = merge_fixed(model)
    assert same.names == model.names
    q, qd, qdd = random_state(model, batch=BATCH, seed=1)
    _check_agreement(model, same, q, qd, qdd)
    reduced = merge_fixed(_chain_tree())
    again = merge_fixed(reduced)
    assert again.names == reduced.names and dict(again.frames).keys() == dict(reduced.frames).keys()


# --------------------------------------------------------------------------- keep=
def test_keep_leaves_named_fixed_bodies():
    model = _chain_tree()
    keep = ("f2", model.body_index("tip"), 0)                          # a name, an index, and the ground
    reduced = merge_fixed(model, keep=keep)
    assert "f2" in reduced.names and "tip" in reduced.names
    assert reduced.joint_type[reduced.body_index("f2")] == "fixed"
    assert "f1" in reduced.frames and "f3" in reduced.frames and "f2" not in reduced.frames
    assert reduced.names[reduced.frames["f3"].body] == "f2"             # f3 folds into the kept f2
    assert reduced.parent[reduced.body_index("f2")] == reduced.body_index("a")
    _check_valid(reduced, model)
    q, qd, qdd = random_state(model, batch=BATCH, seed=4)
    _check_agreement(model, reduced, q, qd, qdd, keep=keep)
    _check_jacobians(model, reduced, q, keep=keep)
    # keeping a moving body changes nothing; a single name need not be wrapped in a tuple
    assert merge_fixed(model, keep="a").names == merge_fixed(model).names
    assert merge_fixed(model, keep="tip").names == merge_fixed(model, keep=["tip"]).names


@pytest.mark.parametrize("bad", ["nope", 99, -99])
def test_unknown_keep_is_a_model_error(bad):
    with pytest.raises(ModelError, match=str(bad)):
        merge_fixed(_chain_tree(), keep=[bad])


# --------------------------------------------------------------------------- UR5 URDF and Pinocchio
def _ur5_path():
    path = erd_robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    assert path.is_file(), f"{path} missing from example-robot-data"
    return path


def test_ur5_urdf_reduces_to_its_moving_links_and_agrees_with_pinocchio():
    path = _ur5_path()
    model = lw.load_urdf(path)
    reduced = merge_fixed(model)
    n_moving = sum(t != "fixed" for t in model.joint_type[1:])
    assert reduced.n_bodies == 1 + n_moving == 7
    _check_valid(reduced, model)
    assert set(model.names[1:]) - set(reduced.names) <= set(reduced.frames)
    rng = np.random.default_rng(5)
    q, qd, qdd = (rng.uniform(-2.0, 2.0, (4, model.nq)) for _ in range(3))
    _check_agreement(model, reduced, q, qd, qdd)
    _check_jacobians(model, reduced, q)

    # Pinocchio's joints are exactly the merged moving bodies (URDF child link frame = joint frame)
    pm = pin.buildModelFromUrdf(str(path))
    data = pm.createData()
    assert pm.njoints == reduced.n_bodies
    perm = np.empty(pm.nq, dtype=int)                                   # q_pin = q_lw[perm]
    for j in range(1, pm.njoints):
        perm[pm.idx_qs[j]] = model.q_position(pm.names[j])
    body_of_joint = [0] + [reduced.q_index.index(model.q_position(pm.names[j])) for j in range(1, pm.njoints)]
    for j in range(1, pm.njoints):                                      # same tree
        assert body_of_joint[pm.parents[j]] == reduced.parent[body_of_joint[j]]
    kin = lw.kinematics(reduced, q, qd, qdd)
    for s in range(len(q)):
        pin.forwardKinematics(pm, data, q[s, perm], qd[s, perm], qdd[s, perm])
        pin.updateFramePlacements(pm, data)
        for j in range(1, pm.njoints):
            b = body_of_joint[j]
            M, v = data.oMi[j], data.v[j]
            a = pin.getClassicalAcceleration(pm, data, j, pin.LOCAL)
            for what, got, want in (("R_WB", kin.R_WB, M.rotation), ("p_WB", kin.p_WB, M.translation),
                                    ("w_WB_B", kin.w_WB_B, v.angular), ("v_WB_B", kin.v_WB_B, v.linear),
                                    ("alpha_WB_B", kin.alpha_WB_B, a.angular), ("a_WB_B", kin.a_WB_B, a.linear)):
                _close(got[s, b], want, f"{reduced.names[b]} vs Pinocchio joint {pm.names[j]}: {what}")
        # the folded links are Pinocchio's BODY frames, with the same placement on the same joint
        red_s = lw.kinematics(reduced, q[s])
        for name, f in reduced.frames.items():
            fid = pm.getFrameId(name, pin.FrameType.BODY)
            assert body_of_joint[pm.frames[fid].parentJoint] == f.body, name
            fk = lw.frame_kinematics(red_s, name)
            _close(fk.R_WF, data.oMf[fid].rotation, f"frame {name}: R_WF vs Pinocchio")
            _close(fk.p_WF, data.oMf[fid].translation, f"frame {name}: p_WF vs Pinocchio")


# --------------------------------------------------------------------------- symbolic models
def _numeric(expr_array, subs):
    return np.array(sp.Matrix(np.asarray(expr_array, dtype=object).reshape(-1)).subs(subs).evalf(30),
                    dtype=float).reshape(np.shape(expr_array))


def test_symbolic_planar_3r():
    model = lw.mechanisms.planar_3r()                  # lengths l1, l2, l3 are symbols; "tool" is fixed
    assert model.is_symbolic and model.joint_type[-1] == "fixed"
    reduced = merge_fixed(model)
    assert reduced.names == ("ground", "link1", "link2", "link3") and reduced.is_symbolic
    assert reduced.frames["tool"].body == 3
    assert sp.simplify(reduced.frames["tool"].p_BF[0] - sp.Symbol("l3", positive=True)) == 0
    th = sp.symbols("theta1:4")
    thd = sp.symbols("thetad1:4")
    thdd = sp.symbols("thetadd1:4")
    kin = lw.kinematics(model, th, thd, thdd)
    fk = lw.frame_kinematics(lw.kinematics(reduced, th, thd, thdd), "tool")
    b = model.body_index("tool")
    for bf, ff in zip(BODY_FIELDS, FRAME_FIELDS):     # exact: the difference simplifies to zero
        diff = sp.Matrix(np.asarray(getattr(fk, ff) - _body(kin, bf, b), dtype=object).reshape(-1))
        assert sp.simplify(diff) == sp.zeros(diff.shape[0], 1), ff
    # and numerically, against the numeric model with the same lengths
    L = (0.7, 1.1, 0.4)
    q, qd, qdd = random_state(model, seed=2)
    subs = {**dict(zip(sp.symbols("l1:4", positive=True), L)), **dict(zip(th, q)), **dict(zip(thd, qd)),
            **dict(zip(thdd, qdd))}
    num = lw.kinematics(lw.mechanisms.planar_3r(*L), q, qd, qdd)
    for bf, ff in zip(BODY_FIELDS, FRAME_FIELDS):
        _close(_numeric(getattr(fk, ff), subs), _body(num, bf, b), f"symbolic tool {ff} vs numeric")


@pytest.mark.slow
def test_symbolic_chain_with_post_placements_and_frames():
    """Symbolic lengths and angles in fixed placements, a chain of fixed bodies with post placements, a
    moving child of a fixed body and a frame on a fixed body: substituted, both models agree."""
    a, c, d, phi, psi = sp.symbols("a c d phi psi", real=True)
    vals = {a: 0.8, c: -0.3, d: 0.45, phi: 0.7, psi: -1.2}

    def build(x):
        b = lw.ModelBuilder()
        b.add_body("l1", "ground", "R", axis=(0, 1, 1), xyz=(x[a], 0, 0.2))
        b.add_body("k1", "l1", "fixed", xyz=(x[a], x[c], 0), rpy=(x[phi], 0.3, 0), post_xyz=(0, x[d], 0),
                   post_R=lw.so3.rot_x(x[psi]))
        b.add_body("k2", "k1", "fixed", xyz=(0, 0, x[d]), rpy=(0, x[psi], 0))
        b.add_body("l2", "k2", "P", axis=(1, 0, 0), xyz=(x[c], 0, 0.5))
        b.add_body("l3", "k1", "R", axis=(0, 0, 1), xyz=(0.1, x[a], 0), rpy=(0, 0, x[phi]))
        b.add_frame("tcp", "k2", xyz=(x[d], 0.1, 0), rpy=(x[phi], 0, 0))
        return b.build()

    model = build({k: k for k in vals})
    assert model.is_symbolic
    reduced = merge_fixed(model)
    assert reduced.names == ("ground", "l1", "l2", "l3") and reduced.is_symbolic
    _check_valid(reduced, model)
    q, qd, qdd = (tuple(sp.symbols(f"{p}1:4")) for p in ("q", "qd", "qdd"))
    kin, red = lw.kinematics(model, q, qd, qdd), lw.kinematics(reduced, q, qd, qdd)
    nq, nqd, nqdd = random_state(model, seed=8)
    subs = {**{k: sp.Float(v) for k, v in vals.items()}, **dict(zip(q, nq)), **dict(zip(qd, nqd)),
            **dict(zip(qdd, nqdd))}
    numeric = lw.kinematics(build(vals), nq, nqd, nqdd)
    for name in ("l1", "l2", "l3"):
        b, r = model.body_index(name), reduced.body_index(name)
        for f in BODY_FIELDS:
            got = _numeric(_body(red, f, r), subs)
            _close(got, _numeric(_body(kin, f, b), subs), f"{name} {f}: reduced vs original (symbolic)")
            _close(got, _body(numeric, f, b), f"{name} {f}: reduced symbolic vs numeric")
    for name in ("k1", "k2", "tcp"):
        fk = lw.frame_kinematics(red, name)
        want = (lw.frame_kinematics(numeric, name) if name == "tcp" else None)
        for bf, ff in zip(BODY_FIELDS, FRAME_FIELDS):
            ref = getattr(want, ff) if want is not None else _body(numeric, bf, model.body_index(name))
            _close(_numeric(getattr(fk, ff), subs), ref, f"{name} {ff}: reduced symbolic vs numeric")
