"""The helical (screw) joint "H" of pitch h: a turn q about the axis and a slide h q along it.

Independent routes: the same tree with each H joint replaced by a cylindrical joint (an R and a P
joint on one axis, built by the builder's own expansion) whose slide is fed h q, h q̇, h q̈ by hand;
central differences of poses and velocities; Pinocchio's JointModelHelicalUnaligned; and every
engine against the NumPy recursion.
"""

import numpy as np
import pytest

import linkwork as lw
from linkwork.errors import ModelError
from linkwork.so3 import rpy_to_R

from helpers import assert_bodies_match_pinocchio, assert_symbolic_recursion_gives_the_numbers, central

TOL = 1e-12


def _spec(n, seed):
    """n random bodies: (name, parent, type, xyz, rpy, axis, pitch, post) with R, P, H and fixed joints."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        jt = ["H", "H", "R", "P", "fixed"][rng.integers(5)] if i else "H"
        post = (rng.normal(size=3), rng.uniform(-3, 3, 3)) if rng.random() < 0.4 else None
        out.append((f"b{i}", "ground" if i == 0 else f"b{rng.integers(i)}", jt, rng.normal(size=3),
                    rng.uniform(-3, 3, 3), rng.normal(size=3), float(rng.normal()) * 0.3, post))
    return out


def _models(spec):
    """(the model with H joints, the same tree with each H a cylindrical joint of the same axis)."""
    a, b = lw.ModelBuilder(), lw.ModelBuilder()
    for name, parent, jt, xyz, rpy, axis, h, post in spec:
        kw = dict(xyz=xyz, rpy=rpy, axis=axis)
        if post is not None:
            kw.update(post_xyz=post[0], post_R=rpy_to_R(post[1]))
        if jt == "H":
            a.add_body(name, parent, "helical", pitch=h, q_name=name, **kw)
            b.add_body(name, parent, "cylindrical", q_name=(name + "_t", name + "_d"), **kw)
        else:
            if jt == "fixed":
                kw.pop("axis")
            else:
                kw["q_name"] = name
            a.add_body(name, parent, jt, **kw)
            b.add_body(name, parent, jt, **kw)
    for m in (a, b):
        m.add_frame("tip", spec[-1][0], xyz=(0.2, -0.1, 0.3), rpy=(0.1, 0.2, 0.3))
    return a.build(), b.build()


def _feed(m, eq, x):
    """x (..., nq) of the H model -> the equivalent chain's columns: θ -> (θ, h θ) for every H joint."""
    out = {}
    for i in range(1, m.n_bodies):
        k = m.q_index[i]
        if k < 0:
            continue
        name = m.q_names[k]
        if m.joint_type[i] == "H":
            out[name + "_t"], out[name + "_d"] = x[..., k], m.pitch[i] * x[..., k]
        else:
            out[name] = x[..., k]
    return np.stack([out[n] for n in eq.q_names], -1)


SPECS = [_spec(1, 0), _spec(4, 1), _spec(7, 2), _spec(9, 3)]


@pytest.mark.parametrize("spec", SPECS)
def test_helical_equals_an_R_and_P_pair_fed_h_q_by_hand(spec):
    m, eq = _models(spec)
    assert "H" in m.joint_type and "H" not in eq.joint_type
    q, qd, qdd = lw.testing.random_state(m, (6,), seed=7, scale=1.5)
    got = lw.kinematics(m, q, qd, qdd, engine="numpy")
    want = lw.kinematics(eq, _feed(m, eq, q), _feed(m, eq, qd), _feed(m, eq, qdd), engine="numpy")
    for name in [*m.names[1:], "tip"]:
        g, w = got[name], want[name]
        for f in ("R_WF", "p_WF", "w_WF_F", "v_WF_F", "alpha_WF_F", "a_WF_F"):
            err = np.abs(getattr(g, f) - getattr(w, f)).max()
            assert err < TOL, (name, f, err)


@pytest.mark.parametrize("spec", SPECS[1:])
def test_jacobian_column_is_the_R_column_plus_h_times_the_P_column(spec):
    m, eq = _models(spec)
    q = lw.testing.random_state(m, (3,), seed=2)[0]
    for target in [dict(point="tip"), *(dict(body=n) for n in m.names[1:])]:
        J, Je = lw.jacobian(m, q, engine="numpy", **target), lw.jacobian(eq, _feed(m, eq, q), engine="numpy", **target)
        for i in range(1, m.n_bodies):
            k = m.q_index[i]
            if k < 0:
                continue
            n = m.q_names[k]
            if m.joint_type[i] == "H":
                want = Je[..., eq.q_position(n + "_t")] + m.pitch[i] * Je[..., eq.q_position(n + "_d")]
            else:
                want = Je[..., eq.q_position(n)]
            assert np.abs(J[..., k] - want).max() < TOL, (target, n)


def test_rates_are_the_derivatives_of_poses_and_velocities():
    m, _ = _models(SPECS[2])
    q, qd, qdd = lw.testing.random_state(m, (), seed=11)

    def kin(*s):
        return lw.kinematics(m, *s, engine="numpy")

    k = kin(q, qd, qdd)
    dR = central(lambda *s: kin(*s).R_WB, q, qd, qdd)
    dp = central(lambda *s: kin(*s).p_WB, q, qd, qdd)
    dv = central(lambda *s: kin(*s).v_WB_W, q, qd, qdd)
    dw = central(lambda *s: kin(*s).w_WB_W, q, qd, qdd)
    W = dR @ np.swapaxes(k.R_WB, -1, -2)                   # Ṙ Rᵀ = [w_W]
    w = np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], -1)
    for got, want, what in ((k.v_WB_W, dp, "v"), (k.w_WB_W, w, "w"), (k.a_WB_W, dv, "a"),
                            (k.alpha_WB_W, dw, "alpha")):
        assert np.abs(got - want).max() < 1e-7 * max(1.0, np.abs(want).max()), what
    # the pitch is a slide per radian: q -> q + 1 along a lone H joint moves the body h along its axis
    b = lw.ModelBuilder()
    b.add_body("nut", joint="screw", pitch=0.25, axis=(1, 1, 0), xyz=(0.3, 0, 0))
    n = b.build()
    d = lw.kinematics(n, [1.0]).p_WB[1] - lw.kinematics(n, [0.0]).p_WB[1]
    assert np.abs(d - 0.25 * np.array([1, 1, 0]) / np.sqrt(2)).max() < TOL


def test_symbolic_recursion_gives_the_numbers():
    assert_symbolic_recursion_gives_the_numbers(_models(SPECS[1])[0], seed=5)


# ------------------------------------------------------------------------------- every engine
def _engine_cases():
    m, _ = _models(SPECS[1])
    return m, lw.testing.random_state(m, (5,), seed=3)


def test_generic_kernel_equals_the_numpy_recursion():
    m, (q, qd, qdd) = _engine_cases()
    ref = lw.kinematics(m, q, qd, qdd, engine="numpy")
    got = lw.kinematics(m, q, qd, qdd, engine="generic")
    for f in ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"):
        assert np.abs(getattr(got, f) - getattr(ref, f)).max() < TOL, f
    for frame in ("world", "body"):
        Jg = lw.jacobian(m, q, point="tip", frame=frame, engine="generic")
        assert np.abs(Jg - lw.jacobian(m, q, point="tip", frame=frame, engine="numpy")).max() < TOL, frame


def test_generated_kernel_equals_the_numpy_recursion():
    m, (q, qd, qdd) = _engine_cases()
    ref = lw.kinematics(m, q, qd, qdd, engine="numpy")
    got = lw.compile_kinematics(m)(q, qd, qdd)
    for f in ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"):
        assert np.abs(getattr(got, f) - getattr(ref, f)).max() < TOL, f


def test_codegen_numpy_function_equals_the_recursion():
    from linkwork.codegen import derive
    m, (q, qd, qdd) = _engine_cases()
    d = derive(m, ("R", "p", "w", "v", "alpha", "a", "J"), body="b3")
    kin = lw.kinematics(m, q, qd, qdd, engine="numpy")
    pk = lw.point_kinematics(kin, 4, np.zeros(3))
    ref = dict(R=kin.R_WB[:, 4], p=kin.p_WB[:, 4], w=kin.w_WB_W[:, 4], v=pk.v, alpha=kin.alpha_WB_W[:, 4], a=pk.a,
               J=lw.jacobian(m, q, body=4, engine="numpy"))
    assert m.names[4] == "b3"
    for name, got in zip(d.outputs, d.to_function("numpy")(q, qd, qdd)):
        assert np.abs(got - ref[name]).max() < 1e-11, name


# ------------------------------------------------------------------------------- Pinocchio
def test_pinocchio_helical_joint_agrees_body_by_body():
    from linkwork.interop import to_pinocchio
    m, _ = _models(SPECS[3])
    pm, _ = to_pinocchio(m)
    assert sum(j.shortname().startswith("JointModelHelical") for j in pm.joints) == m.joint_type.count("H")
    assert_bodies_match_pinocchio(m)


# ------------------------------------------------------------------------------- locking, loops, bad input
def test_locking_a_helical_joint_keeps_its_slide_and_the_others_keep_their_pitch():
    m, _ = _models(SPECS[2])
    hs = [m.q_names[m.q_index[i]] for i in range(1, m.n_bodies) if m.joint_type[i] == "H"]
    r = lw.lock_joints(m, {hs[0]: 0.7})
    q = lw.testing.random_state(r, (), seed=1)[0]
    full = np.insert(q, m.q_position(hs[0]), 0.7)
    assert np.abs(lw.kinematics(r, q).p_WB - lw.kinematics(m, full).p_WB).max() < TOL
    merged = lw.merge_fixed(m)                   # fixed bodies folded away: the H joints keep their pitch
    assert merged.joint_type.count("H") == m.joint_type.count("H")
    kin, kin_m = lw.kinematics(merged, full), lw.kinematics(m, full)
    for name in merged.names[1:]:
        assert np.abs(kin[name].p_WF - kin_m[name].p_WF).max() < TOL, name


def test_loops_refuse_helical_joints_by_name():
    with pytest.raises(ModelError, match="joint 'h'.*helical joint cannot be part of a closed-loop mechanism"):
        lw.Mechanism("screw").add_joint("h", "screw", "ground", "nut")
    from linkwork.loops.errors import refuse_helical
    m, _ = _models(SPECS[1])
    with pytest.raises(ModelError, match=r"polynomial .*cannot take helical joints \('b0'"):
        refuse_helical(m, "the polynomial (homotopy) form")
    refuse_helical(lw.mechanisms.planar_3r(1.0, 1.0, 1.0), "x")                  # nothing to refuse


def test_exporters_refuse_a_helical_joint_by_name():
    from linkwork.io.mjcf_writer import to_mjcf
    from linkwork.io.urdf_writer import to_urdf
    m, _ = _models(SPECS[1])
    for write in (to_urdf, to_mjcf):
        with pytest.raises(ModelError, match=r"no helical joint, and bodies \['b0'\]"):
            write(m)
    locked = lw.lock_joints(m, {"b0": 0.3})
    assert "<robot" in to_urdf(locked)                       # locked, it is a fixed joint: exported


@pytest.mark.parametrize("kw,words", [
    (dict(joint="H"), "needs pitch="), (dict(joint="helical", pitch=float("nan")), "finite"),
    (dict(joint="screw", pitch=float("inf")), "finite"), (dict(joint="H", pitch="0.1"), "real number"),
    (dict(joint="H", pitch=True), "real number"), (dict(joint="H", pitch=[0.1]), "real number"),
    (dict(joint="R", pitch=0.1), "pitch is for helical joints"),
    (dict(joint="cylindrical", pitch=0.1), "pitch is for helical joints"),
])
def test_bad_pitch_is_a_model_error(kw, words):
    with pytest.raises(ModelError, match=words):
        lw.ModelBuilder().add_body("nut", **kw)


def test_a_model_checks_its_pitch_row():
    m, _ = _models(SPECS[1])
    import dataclasses
    with pytest.raises(ModelError, match="needs their pitch"):
        dataclasses.replace(m, pitch=None)
    with pytest.raises(ModelError, match="shape"):
        dataclasses.replace(m, pitch=np.zeros(2))
    with pytest.raises(ModelError, match="non-finite"):
        dataclasses.replace(m, pitch=np.full(m.n_bodies, np.nan))
    bad = np.zeros(m.n_bodies)
    bad[[i for i in range(1, m.n_bodies) if m.joint_type[i] != "H"][0]] = 0.1
    with pytest.raises(ModelError, match="helical"):
        dataclasses.replace(m, pitch=bad)
    assert not m.pitch.flags.writeable


def test_a_helical_coordinate_is_an_angle_everywhere_names_meet_units():
    """H's coordinate is an angle (joints.ANGULAR): --deg converts it, reports give it rad and a ° column,
    the viewer's slider spans ±π — as for R, unlike P."""
    import math

    from linkwork import report
    from linkwork.cli.common import values
    from linkwork.joints import ANGULAR, JOINTS

    assert set(ANGULAR) == {n for n, j in JOINTS.items() if j.kinds == ("angle",) and not j.is_composite}
    assert "H" in ANGULAR and "P" not in ANGULAR
    kinds = {"h": "H", "d": "P"}
    got = values(["h=90", "d=0.5"], ["h", "d"], kinds, "--q", deg=True)
    assert got == {"h": math.pi / 2, "d": 0.5}
    assert report.coordinate_entry("h", "h", "H", "input", 1.0)["unit"] == "rad"
    assert report.coordinate_entry("d", "d", "P", "input", 1.0)["unit"] == "m"
