"""Elementary transform sequences (linkwork.ets, linkwork.io.ets_text) against independent references.

* random sequences at random q: every link frame and the tool against 4×4 homogeneous matrices
  multiplied out here, by hand (cos/sin written out, no linkwork rotation code); velocities and
  accelerations against differences of those poses along q(t) = q + q̇ t + ½ q̈ t²;
* the Franka Panda as the Robotics Toolbox writes its ETS (models/ETS/Panda.py), as objects, as text
  and as the Toolbox's own printout, against example-robot-data's panda.urdf through Pinocchio;
* bad input: one-line ModelErrors naming the token and its position.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp

import linkwork as lw
from helpers import central, complex_step, erd_robots_dir
from linkwork import ets
from linkwork.errors import ModelError
from linkwork.io.ets_text import from_ets as from_ets_any
from linkwork.io.ets_text import parse_ets

TOL = 1e-12


# ------------------------------------------------------------------------------------------ hand matrices
def hand_T(kind: str, v):
    """The 4×4 matrix of one elementary transform, written out (v may be complex: complex steps)."""
    T = np.eye(4, dtype=complex if np.iscomplexobj(v) else float)
    if kind[0] == "t":
        T["xyz".index(kind[1]), 3] = v
        return T
    c, s = np.cos(v), np.sin(v)
    i, j = {"Rx": (1, 2), "Ry": (2, 0), "Rz": (0, 1)}[kind]   # the plane the rotation turns
    T[i, i], T[i, j], T[j, i], T[j, j] = c, -s, s, c
    return T


def hand_frames(spec, q):
    """[T after joint 1, …, T after joint n, T of the whole sequence] for spec = [(kind, value, sign)]:
    value None is a joint, moved by sign · q_k."""
    T, out, k = np.eye(4, dtype=complex if np.iscomplexobj(q) else float), [], 0
    for kind, value, sign in spec:
        if value is None:
            T = T @ hand_T(kind, sign * q[k])
            out.append(T)
            k += 1
        else:
            T = T @ hand_T(kind, value)
    return out + [T]


def random_spec(rng, n_items):
    spec = []
    for _ in range(n_items):
        kind = ets.KINDS[rng.integers(6)]
        spec.append((kind, None, rng.choice([1, -1])) if rng.random() < 0.4 else (kind, rng.uniform(-2, 2), 1))
    if all(v is not None for _, v, _ in spec):
        spec.insert(int(rng.integers(len(spec) + 1)), (ets.KINDS[rng.integers(6)], None, -1))
    return spec


def as_objects(spec):
    out = ets.ETS()
    for kind, value, sign in spec:
        make = getattr(ets, kind)
        out = out * (make(flip=sign < 0) if value is None else make(value))
    return out


def as_text(spec):
    """The sequence as text, written here (joints numbered from 1, '-' for a flipped one)."""
    words, k = [], 0
    for kind, value, sign in spec:
        if value is None:
            k += 1
            words.append(f"{kind}({'-' if sign < 0 else ''}q{k})")
        else:
            words.append(f"{kind}({value!r})")
    return " * ".join(words)


def as_tuples(spec):
    k, out = 0, []
    for kind, value, sign in spec:
        k += value is None
        out.append((kind, f"{'-' if sign < 0 else ''}q{k}") if value is None else (kind, value))
    return out


SEEDS = range(12)


@pytest.mark.parametrize("seed", SEEDS)
def test_random_sequences_give_the_hand_multiplied_poses(seed):
    rng = np.random.default_rng(seed)
    spec = random_spec(rng, int(rng.integers(1, 14)))
    n = sum(v is None for _, v, _ in spec)
    models = [ets.from_ets(as_objects(spec)), from_ets_any(as_text(spec)), ets.from_ets(as_tuples(spec)),
              from_ets_any(str(as_objects(spec)))]
    for m in models:
        assert m.nq == n and m.n_bodies == n + 1 and m.q_names == tuple(f"q{k + 1}" for k in range(n))
        assert m.joint_type[1:] == tuple("R" if k[0] == "R" else "P" for k, v, _ in spec if v is None)
        for q in rng.uniform(-3, 3, (3, n)):
            want = hand_frames(spec, q)
            kin = lw.kinematics(m, q)
            for b in range(1, n + 1):
                np.testing.assert_allclose(kin.R_WB[b], want[b - 1][:3, :3], rtol=0, atol=TOL)
                np.testing.assert_allclose(kin.p_WB[b], want[b - 1][:3, 3], rtol=0, atol=TOL)
            tool = kin.frame("tool")
            np.testing.assert_allclose(tool.R_WF, want[-1][:3, :3], rtol=0, atol=TOL)
            np.testing.assert_allclose(tool.p_WF, want[-1][:3, 3], rtol=0, atol=TOL)


def _w_of(R, Rdot):
    S = Rdot @ R.T                                          # [ω]× = Ṙ Rᵀ
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


@pytest.mark.parametrize("seed", SEEDS)
def test_random_sequences_rates_match_differences_of_the_hand_poses(seed):
    """v, ω by central differences of the hand poses; a, α by central differences of their complex-step
    derivatives (so the second derivative carries one difference's error only)."""
    rng = np.random.default_rng(100 + seed)
    spec = random_spec(rng, int(rng.integers(2, 14)))
    n = sum(v is None for _, v, _ in spec)
    m = ets.from_ets(as_objects(spec))
    q, qd, qdd = rng.uniform(-2, 2, (3, n))
    kin = lw.kinematics(m, q, qd, qdd)
    for which in range(n + 1):                              # every link, then the tool
        fm = kin.frame("tool" if which == n else which + 1)

        def pose(q_, qd_, qdd_):
            return hand_frames(spec, q_)[which]

        def w_exact(q_, qd_, qdd_):
            T = pose(q_, qd_, qdd_)
            return _w_of(T[:3, :3].real, complex_step(lambda *s: pose(*s)[:3, :3], q_, qd_, qdd_))

        Td = central(pose, q, qd, qdd)
        np.testing.assert_allclose(fm.v_WF_W, Td[:3, 3], rtol=0, atol=1e-7)
        np.testing.assert_allclose(fm.w_WF_W, _w_of(pose(q, qd, qdd)[:3, :3], Td[:3, :3]), rtol=0, atol=1e-7)
        a = central(lambda *s: complex_step(lambda *t: pose(*t)[:3, 3], *s), q, qd, qdd)
        np.testing.assert_allclose(fm.a_WF_W, a, rtol=0, atol=1e-7)
        np.testing.assert_allclose(fm.alpha_WF_W, central(w_exact, q, qd, qdd), rtol=0, atol=1e-7)


def test_the_three_spellings_and_the_printout_build_the_same_model():
    rng = np.random.default_rng(7)
    spec = random_spec(rng, 10)
    a, b = ets.from_ets(as_objects(spec)), from_ets_any(str(as_objects(spec)))
    for f in ("axis", "R_PJ", "p_PJ", "R_MB", "p_MB"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert a.names == b.names and a.q_names == b.q_names and a.joint_type == b.joint_type


# ------------------------------------------------------------------------------------------ the Panda
D2R = math.pi / 180
#: robotics-toolbox-python, roboticstoolbox/models/ETS/Panda.py: link0 … link6 (joints q1 … q7), then ee
PANDA = (ets.tz(0.333) * ets.Rz() * ets.Rx(-90 * D2R) * ets.Rz() * ets.Rx(90 * D2R) * ets.tz(0.316) * ets.Rz()
         * ets.tx(0.0825) * ets.Rx(90 * D2R) * ets.Rz() * ets.tx(-0.0825) * ets.Rx(-90 * D2R) * ets.tz(0.384)
         * ets.Rz() * ets.Rx(90 * D2R) * ets.Rz() * ets.tx(0.088) * ets.Rx(90 * D2R) * ets.tz(0.107) * ets.Rz())
PANDA_EE = ets.tz(0.103) * ets.Rz(-math.pi / 4)
PANDA_TEXT = ("tz(0.333) Rz(q1) Rx(-pi/2) Rz(q2) Rx(pi/2) tz(0.316) Rz(q3) tx(0.0825) Rx(pi/2) Rz(q4) "
              "tx(-0.0825) Rx(-pi/2) tz(0.384) Rz(q5) Rx(pi/2) Rz(q6) tx(0.088) Rx(pi/2) tz(0.107) Rz(q7)")
#: the Toolbox's print(ets) of the same sequence: ⊕ between transforms, angles in degrees, joints from q0
PANDA_PRINTED = ("tz(0.333) ⊕ Rz(q0) ⊕ Rx(-90°) ⊕ Rz(q1) ⊕ Rx(90°) ⊕ tz(0.316) ⊕ Rz(q2) ⊕ tx(0.0825) ⊕ "
                 "Rx(90°) ⊕ Rz(q3) ⊕ tx(-0.0825) ⊕ Rx(-90°) ⊕ tz(0.384) ⊕ Rz(q4) ⊕ Rx(90°) ⊕ Rz(q5) ⊕ "
                 "tx(0.088) ⊕ Rx(90°) ⊕ tz(0.107) ⊕ Rz(q6) ⊕ tz(0.103) ⊕ Rz(-45°)")


@pytest.fixture(scope="module")
def pin_panda():
    pm = pin.buildModelFromUrdf(str(erd_robots_dir() / "panda_description" / "urdf" / "panda.urdf"))
    cols = [pm.joints[pm.getJointId(f"panda_joint{k}")].idx_q for k in range(1, 8)]
    return pm, cols


def _pin_state(pm, cols, x):
    out = np.zeros(pm.nq)
    out[cols] = x
    return out


def _same_pose(fm, M, what):
    np.testing.assert_allclose(fm.R_WF, M.rotation, rtol=0, atol=TOL, err_msg=what)
    np.testing.assert_allclose(fm.p_WF, M.translation, rtol=0, atol=TOL, err_msg=what)


@pytest.mark.parametrize("form", ["objects", "text", "printed"])
def test_panda_ets_matches_the_urdf_through_pinocchio(pin_panda, form):
    """Links 1-6 are the URDF's panda_link1-6; the ETS's end (after Rz(q7)) is panda_link8, not link7: the
    URDF's fixed 0.107 m from link7 to link8 sits before Rz(q7) in the ETS (tz and Rz commute).  The
    Toolbox's ee, tz(0.103) Rz(−45°), is panda_hand moved 0.103 m along its z."""
    pm, cols = pin_panda
    data = pm.createData()
    m = {"objects": lambda: ets.from_ets(PANDA * PANDA_EE),
         "text": lambda: from_ets_any(PANDA_TEXT + " tz(0.103) Rz(-pi/4)"),
         "printed": lambda: from_ets_any(PANDA_PRINTED)}[form]()
    assert m.nq == 7 and m.joint_type[1:] == ("R",) * 7
    link8, hand = pm.getFrameId("panda_link8"), pm.getFrameId("panda_hand")
    ee = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.103]))
    rng = np.random.default_rng(8)
    for _ in range(5):
        q, qd, qdd = rng.uniform(-2.5, 2.5, 7), rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
        qp, vp, ap = (_pin_state(pm, cols, x) for x in (q, qd, qdd))
        pin.forwardKinematics(pm, data, qp, vp, ap)
        pin.updateFramePlacements(pm, data)
        kin = lw.kinematics(m, q, qd, qdd)
        for k in range(1, 7):
            _same_pose(kin.frame(k), data.oMi[pm.getJointId(f"panda_joint{k}")], f"{form}: link{k}")
        _same_pose(kin.frame(7), data.oMf[link8], f"{form}: link8")
        _same_pose(kin.frame("tool"), data.oMf[hand] * ee, f"{form}: ee")
        vel = pin.getFrameVelocity(pm, data, link8, pin.LOCAL_WORLD_ALIGNED)
        acc = pin.getFrameClassicalAcceleration(pm, data, link8, pin.LOCAL_WORLD_ALIGNED)
        end = kin.frame(7)
        for got, want in ((end.w_WF_W, vel.angular), (end.v_WF_W, vel.linear),
                          (end.alpha_WF_W, acc.angular), (end.a_WF_W, acc.linear)):
            np.testing.assert_allclose(got, want, rtol=0, atol=TOL)


# ------------------------------------------------------------------------------------------ the rest of the API
def test_names_limits_prefix_and_the_tool_frame():
    e = ets.tz(0.3) * ets.Rz(name="theta", qlim=(-1, 1)) * ets.tx(0.5) * ets.tz("-d") * ets.Rx(0.2)
    m = ets.from_ets(e, name="arm")
    assert m.names == ("ground", "arm1", "arm2") and m.q_names == ("theta", "d")
    np.testing.assert_array_equal(m.q_limits, [[-1, 1], [-np.inf, np.inf]])
    assert ets.from_ets(e, q_names=["a", "b"]).q_names == ("a", "b")
    assert list(ets.from_ets(e, tool="flange").frames) == ["flange"]
    q = np.array([0.4, 0.25])
    want = hand_frames([("tz", 0.3, 1), ("Rz", None, 1), ("tx", 0.5, 1), ("tz", None, -1), ("Rx", 0.2, 1)], q)[-1]
    fm = lw.kinematics(m, q).frame("tool")
    np.testing.assert_allclose(fm.R_WF, want[:3, :3], rtol=0, atol=TOL)
    np.testing.assert_allclose(fm.p_WF, want[:3, 3], rtol=0, atol=TOL)
    assert ets.from_ets(ets.Rz() * ets.tx(1.0) * ets.Rz(), tool=None).frames == {}
    assert e.n == 2 and e.structure == "RP" and str(e) == "tz(0.3) Rz(theta) tx(0.5) tz(-d) Rx(0.2)"


def test_symbolic_constants_give_a_symbolic_model():
    L, a = sp.symbols("L a", real=True)
    e = ets.tz(L) * ets.Rz() * ets.Rx(a) * ets.ty(2 * L) * ets.Rz() * ets.tx(L)
    m = ets.from_ets(e)
    assert m.is_symbolic
    q = np.array([0.3, -0.8])
    kin = lw.kinematics(m, q).frame("tool")
    vals = {L: 0.7, a: -0.4}
    want = hand_frames([("tz", 0.7, 1), ("Rz", None, 1), ("Rx", -0.4, 1), ("ty", 1.4, 1), ("Rz", None, 1),
                        ("tx", 0.7, 1)], q)[-1]
    got_p = np.array([float(sp.sympify(x).subs(vals)) for x in kin.p_WF])
    got_R = np.array([[float(sp.sympify(x).subs(vals)) for x in row] for row in kin.R_WF])
    np.testing.assert_allclose(got_p, want[:3, 3], rtol=0, atol=TOL)
    np.testing.assert_allclose(got_R, want[:3, :3], rtol=0, atol=TOL)


def test_text_params_and_separators():
    text = "tz(L1) * Rz(q1) ⊕ Rx(-pi/2) Rz(-q2)tx(L1/2 + sqrt(2)) Ry(30°)"
    got = parse_ets(text, params={"L1": 0.4})
    want = ets.tz(0.4) * ets.Rz(name="q1") * ets.Rx(-math.pi / 2) * ets.Rz(name="q2", flip=True) \
        * ets.tx(0.2 + math.sqrt(2)) * ets.Ry(30 * math.pi / 180)
    assert got == want
    assert [e.name for e in parse_ets("Rz() tx(1) Rz()") if e.is_joint] == [None, None]
    assert from_ets_any("Rz() tx(1) Rz()").q_names == ("q1", "q2")


def _position(text, token):
    return text.index(token) + 1


BAD_TEXT = [
    # (text, the token the message names, the text the position is found at, what else it says)
    ("tz(0.3) Rq(q1)", "'Rq'", "Rq", "unknown elementary transform"),
    ("tz(0.3) rz(q1)", "'rz'", "rz", "did you mean 'Rz'"),
    ("__import__('os')", "'__import__'", "__import__", "unknown elementary transform"),
    ("Rz(__import__('os'))", "__import__('os')", "__import__", "cannot read the argument"),
    ("tz(0.3) Rz(q1.real)", "'q1.real'", "q1.real", "cannot read the argument"),
    ("tz(0.3) Rz(2*q1)", "'2*q1'", "2*q1", "Rz(q1) or Rz(-q1)"),
    ("tz(0.3) Rz(q1) ; import os", "'; import os'", "; import", "unexpected"),
    ("tz(0.3) Rz(q1) tx(1", "tx", "tx(1", "never closed"),
    ("tz(0.3) Rz q1", "Rz", "Rz q1", "needs '('"),
    ("tz(0.3) Rz(q1) tz(5°)", "tz(5°)", "tz(5°)", "degrees"),
    ("tz(0.3) Rz(q1) tz('a')", "\"'a'\"", "'a'", "cannot read the argument"),
    ("tz(0.3) Rz(q1) tz(1/0)", "'1/0'", "1/0", "division by zero"),
]


@pytest.mark.parametrize("text,token,at,says", BAD_TEXT)
def test_bad_text_is_one_line_naming_the_token_and_its_position(text, token, at, says):
    with pytest.raises(ModelError) as err:
        from_ets_any(text)
    msg = str(err.value)
    assert "\n" not in msg and token in msg and says in msg and f"position {_position(text, at)}" in msg, msg


@pytest.mark.parametrize("build,says", [
    (lambda: ets.ET("Rq"), "unknown elementary transform 'Rq'"),
    (lambda: ets.from_ets([("tz", 0.3), ("Rw",)]), "ETS item 2: unknown elementary transform 'Rw'"),
    (lambda: ets.from_ets([("tz", 0.3), 5]), "ETS item 2 must be"),
    (lambda: ets.Rz(float("nan")), "not finite"),
    (lambda: ets.Rz("2*q"), "a text value names a joint"),
    (lambda: ets.tz(0.3, flip=True), "is a constant"),
    (lambda: ets.Rz(qlim=(1, -1)), "lower > upper"),
    (lambda: ets.Rz(np.ones(3)), "one number"),
    (lambda: ets.from_ets([]), "empty"),
    (lambda: ets.from_ets([ets.tz(1.0)]), "has no joint"),
    (lambda: ets.from_ets(ets.Rz("a") * ets.Rz("a")), "joint name 'a' is used by joints 1 and 2"),
    (lambda: ets.from_ets(ets.Rz() * ets.Rz(), q_names=["a"]), "q_names must give 2 names"),
    (lambda: ets.from_ets("Rz(q1)"), "is text"),
    (lambda: ets.from_ets(ets.Rz() * ets.tz(1.0), tool=None), "ends in constant transforms"),
    (lambda: ets.Rz() * 3, "the right factor"),
    (lambda: from_ets_any(ets.Rz(), params={"a": 1.0}), "params are for ETS text"),
    (lambda: parse_ets("tx(pi)", params={"pi": 1.0}), "'pi'"),
    (lambda: parse_ets("x" * 100_001), "longer than"),
])
def test_bad_objects_are_one_line_model_errors(build, says):
    with pytest.raises(ModelError) as err:
        build()
    assert says in str(err.value) and "\n" not in str(err.value), str(err.value)


def test_the_command_line_reads_an_ets_file_and_lw_names_it(pin_panda, tmp_path, capsys):
    """`linkwork analyze panda.ets`: the Toolbox's Panda as text in a file, every link where Pinocchio puts
    the URDF's; a bad file is one line naming the file and the token; lw.from_ets is the text reader."""
    import json

    from linkwork.cli import main

    assert lw.from_ets is from_ets_any and lw.ETS is ets.ETS
    pm, cols = pin_panda
    data = pm.createData()
    path = tmp_path / "panda.ets"
    path.write_text(PANDA_TEXT + "\n")
    q = np.random.default_rng(3).uniform(-2, 2, 7)
    assert main(["analyze", str(path), "--q", *map(repr, q.tolist()), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    pin.forwardKinematics(pm, data, _pin_state(pm, cols, q))
    for k in range(1, 7):
        np.testing.assert_allclose(doc["bodies"][k - 1]["p"], data.oMi[pm.getJointId(f"panda_joint{k}")].translation,
                                   atol=TOL)
    path.write_text("tz(0.333) Rz(q1) Rq(0.1)")
    assert main(["analyze", str(path), "--q", "0"]) == 2
    err = capsys.readouterr().err
    assert "panda.ets" in err and "'Rq'" in err and err.count("\n") == 1
