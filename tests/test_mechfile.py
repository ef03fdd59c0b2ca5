"""Mechanism files (TOML): round trips, shipped files, documented examples and golden error messages.

* Round trip: dump -> parse gives the same mechanism to exact float equality
  (``mechanisms_equal``), for every shipped mechanism and for random mechanisms
  with arbitrary placements, axes, limits, points, distances, frames and home.
* Shipped files: regenerating them from the Python builders gives identical text,
  and loading each equals its builder (and, for serial arms, the tree model's
  forward kinematics; for closed loops, the same solution).
* docs/file-format.md: every ```toml block loads; the 3-RPS solves to the lecture's θ.
* Malformed files: tests/data/bad/<case>.toml must fail with exactly the message in
  <case>.expected (set LINKWORK_UPDATE_GOLDEN=1 to rewrite the .expected files).
"""

from __future__ import annotations

import os
import re
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import linkwork as lw
from linkwork.errors import ModelError
from linkwork.io import (MechanismFileError, dump_mechanism, load_mechanism, load_urdf, mechanism_differences,
                         mechanism_from_model, mechanisms_equal, parse_mechanism, save_mechanism,
                         shipped_mechanisms)
from linkwork.mechanisms.catalogue import (SHIPPED_DIR, SHIPPED_NAMES, shipped_builders, shipped_mechanism_texts,
                                          write_shipped_mechanisms)
from linkwork.loops import Mechanism, solve
from linkwork.testing import random_rotation

ROOT = Path(__file__).resolve().parent.parent
BAD = Path(__file__).resolve().parent / "data" / "bad"
DATA = Path(__file__).resolve().parent / "data"
SHIPPED = ("planar_3r", "puma560", "stanford_arm", "scara", "ur5", "panda", "four_bar", "slider_crank",
           "three_rps", "three_rps_ss", "stewart_gough", "stewart_gough_ss", "planar_3rpr", "delta_robot")
L_LECTURE = {"l1": 1.2, "l2": 1.0, "l3": 0.8}


def _fk_equal(model_a, model_b, rng, n=5):
    """Same bodies, same q_limits, same poses of every body at random q (tolerance 1e-12)."""
    assert model_a.names == model_b.names and model_a.q_names == model_b.q_names
    assert np.array_equal(model_a.q_limits, model_b.q_limits)
    q = rng.uniform(-2, 2, (n, model_a.nq))
    ka, kb = lw.kinematics(model_a, q), lw.kinematics(model_b, q)
    assert np.allclose(ka.p_WB, kb.p_WB, atol=1e-12) and np.allclose(ka.R_WB, kb.R_WB, atol=1e-12)


# ============================================================================ round trips
def test_every_shipped_mechanism_round_trips_exactly():
    for name in SHIPPED:
        m = load_mechanism(name)
        text = dump_mechanism(m)
        back = parse_mechanism(text, f"{name}.toml")
        assert mechanism_differences(back, m) == [], name
        assert dump_mechanism(back) == text, name            # the writer is a fixed point


def _random_mechanism(rng, k):
    """A mechanism with loops, every joint type, arbitrary numbers, limits, points, constraints, home."""
    m = Mechanism(f"random {k} \"quoted\" \\ name", actuated=["j1", "j2"], cut=["loop"])
    types = ["R", "P", "spherical", "universal", "cylindrical", "fixed"]
    bodies = ["ground"]
    for i in range(1, 7):
        t = types[(i + k) % len(types)] if i > 2 else ("R" if i == 1 else "P")
        parent = bodies[rng.integers(len(bodies))]
        kw = dict(xyz=rng.normal(size=3), R=random_rotation(rng), child_xyz=rng.normal(size=3),
                  child_R=random_rotation(rng))
        if t in ("R", "P", "cylindrical"):
            kw["axis"] = rng.normal(size=3)                 # not unit: the file keeps the normalised axis
        elif t in ("spherical", "universal"):
            kw["axes"] = [rng.normal(size=3) for _ in range({"spherical": 3, "universal": 2}[t])]
        if t in ("R", "P") and rng.uniform() < 0.7:
            lo = rng.normal()
            kw["limits"] = (lo, lo + abs(rng.normal())) if rng.uniform() < 0.8 else (-np.inf, lo)
        m.add_joint(f"j{i}", t, parent, f"b{i}", **kw)
        bodies.append(f"b{i}")
    # a loop: a joint between two existing bodies
    m.add_joint("loop", "spherical", "b1", "b3", xyz=rng.normal(size=3), child_xyz=rng.normal(size=3))
    for i in range(4):
        m.add_point(f"P{i}", bodies[1 + i], rng.normal(size=3) * 10.0 ** rng.integers(-8, 8))
    m.add_distance("P0", "P1", abs(rng.normal()), name="rod one")
    m.add_distance("P2", "P3", 1e-7 * abs(rng.normal()))
    m.add_point_frame("frame", ["P0", "P1", "P2"], x_point=2, x_sense="inward")
    m.home = {"j1": rng.normal(), "j2": float(rng.normal()), "loop": rng.normal(size=3).tolist()}
    m.home = {k: np.asarray(v) if isinstance(v, list) else v for k, v in m.home.items()}
    m.output = "b2"
    m.output_coords = ("j2",)
    return m


def test_random_mechanisms_round_trip_exactly():
    rng = np.random.default_rng(7)
    for k in range(12):
        m = _random_mechanism(rng, k)
        back = parse_mechanism(dump_mechanism(m))
        assert mechanism_differences(back, m) == []
        # and the compiled tree is the same model
        ta, tb = m.compile().tree, back.compile().tree
        assert np.array_equal(ta.q_limits, tb.q_limits)
        _fk_equal(ta, tb, rng, 3)


def test_save_and_load_round_trip(tmp_path):
    m = lw.mechanisms.four_bar(4.0, 2.0, 2.0, 2.5, output="coupler")
    p = save_mechanism(m, tmp_path / "fb.toml", header="my 4-bar\nsecond line")
    assert p.read_text().startswith("# my 4-bar\n# second line\n")
    back = load_mechanism(p)
    assert mechanisms_equal(back, m) and back.output == "coupler" and back.output_coords is None
    assert back.cut == ("theta4",)


def test_mechanisms_equal_detects_each_difference():
    base = lw.mechanisms.three_rps_ss(0.7, 1.0)
    assert mechanisms_equal(base, lw.mechanisms.three_rps_ss(0.7, 1.0))
    changes = {
        "name": lambda m: setattr(m, "name", "other"),
        "actuated": lambda m: setattr(m, "actuated", ["l1", "l2"]),
        "home": lambda m: m.home.update(theta1=1.0),
        "point": lambda m: m.points.update(S1=("leg1", np.array([0.0, 0.0, 1e-15]))),
        "distance": lambda m: m.distances.__setitem__(0, m.distances[0][:2] + (1.0,) + m.distances[0][3:]),
        "frame": lambda m: m.point_frames.update(platform=(("S1", "S2", "S3"), 1, "outward")),
        "axis": lambda m: m.joints.__setitem__(1, replace(m.joints[1], axes=(np.array([0.0, 1, 0]),))),
        "limits": lambda m: m.joints.__setitem__(0, replace(m.joints[0], limits=(0.0, 1.0))),
        "placement": lambda m: m.joints.__setitem__(0, replace(m.joints[0], p_PJ=m.joints[0].p_PJ + [0, 0, 2e-16])),
    }
    for what, change in changes.items():
        other = lw.mechanisms.three_rps_ss(0.7, 1.0)
        change(other)
        assert not mechanisms_equal(base, other), what
        assert mechanism_differences(base, other), what
    other = lw.mechanisms.three_rps_ss(0.7, 1.0)
    changes["placement"](other)
    assert mechanisms_equal(base, other, tol=1e-15)           # the tolerance is honoured


def test_axes_are_normalised_but_unit_axes_kept_bit_for_bit():
    text = ('[mechanism]\nname = "a"\n[[joint]]\nname = "j"\ntype = "R"\nparent = "ground"\nchild = "b"\n'
            'axis = [1, 1, 0]\n[[joint]]\nname = "k"\ntype = "P"\nparent = "b"\nchild = "c"\n'
            'axis = [0.6, 0.8, 0.0]\n')
    m = parse_mechanism(text)
    assert np.allclose(m.joint("j").axes[0], [2 ** -0.5, 2 ** -0.5, 0], atol=1e-16)
    assert m.joint("k").axes[0].tolist() == [0.6, 0.8, 0.0]
    assert mechanisms_equal(parse_mechanism(dump_mechanism(m)), m)


def test_writer_refuses_symbolic_and_non_finite_values():
    with pytest.raises(ModelError, match="symbolic"):
        dump_mechanism(lw.mechanisms.three_rps_ss(sp.Symbol("a"), 1))
    m = Mechanism("x")
    m.add_joint("j", "R", "ground", "b")
    m.home = {"j": float("nan")}
    with pytest.raises(ModelError, match="non-finite"):
        dump_mechanism(m)


# ============================================================================ shipped files
def test_shipped_files_are_exactly_what_the_generator_writes(tmp_path):
    assert sorted(shipped_mechanisms()) == sorted(SHIPPED)
    texts = shipped_mechanism_texts()
    assert sorted(texts) == sorted(SHIPPED)
    for name, path in shipped_mechanisms().items():
        assert path.read_text(encoding="utf-8") == texts[name], (
            f"{path} is stale: run python src/linkwork/mechanisms/files/_generate.py")
    written = write_shipped_mechanisms(tmp_path)
    assert all(written[n].read_text(encoding="utf-8") == texts[n] for n in SHIPPED)


def test_loading_each_shipped_file_equals_its_python_builder():
    rng = np.random.default_rng(3)
    for name, (_, build) in shipped_builders().items():
        m = load_mechanism(name)
        assert mechanism_differences(m, build()) == [], name
    # serial arms: the compiled tree is the builder's model
    for name in ("puma560", "stanford_arm", "scara", "ur5", "panda"):
        _fk_equal(load_mechanism(name).compile().tree, getattr(lw.mechanisms, name)(), rng)
    _fk_equal(load_mechanism("planar_3r").compile().tree, lw.mechanisms.planar_3r(1.0, 1.0, 1.0), rng)
    assert load_mechanism("puma560").actuated == tuple(f"q{i}" for i in range(1, 7))
    assert load_mechanism("three_rps").name == "3-RPS"


def test_shipped_three_rps_solves_like_the_python_builder():
    guess = {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2, "s1": [0.0, 0.8, 0.0]}    # the slide's mode
    a = solve(load_mechanism("three_rps"), L_LECTURE, guess)
    b = solve(lw.mechanisms.three_rps(0.7, 1.0), L_LECTURE, guess)
    assert np.array_equal(a.q_tree, b.q_tree)
    assert np.allclose([a.q[f"theta{i}"] for i in (1, 2, 3)], [1.235674, 1.348060, 0.217184], atol=1e-6)
    c = solve(load_mechanism("three_rps_ss"), L_LECTURE, {k: v for k, v in guess.items() if k != "s1"})
    assert np.allclose(c.pose("platform")[1], a.pose("platform")[1], atol=1e-10)
    fb = solve(load_mechanism("four_bar"), {"theta2": 1.0})
    assert np.array_equal(fb.q_tree, solve(lw.mechanisms.four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": 1.0}).q_tree)


def test_package_data_ships_the_toml_files():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "mechanisms/files/*.toml" in cfg["tool"]["setuptools"]["package-data"]["linkwork"]
    assert SHIPPED_DIR == ROOT / "src" / "linkwork" / "mechanisms" / "files"


def test_the_catalogue_lives_in_mechanisms_and_is_reexported_where_it_was():
    import linkwork.io.mechfile as mf
    from linkwork.mechanisms import catalogue

    for n in ("SHIPPED_DIR", "SHIPPED_NAMES", "shipped_mechanisms", "shipped_builders", "shipped_mechanism_texts",
              "write_shipped_mechanisms"):
        assert getattr(mf, n) is getattr(catalogue, n), n
    assert lw.io.shipped_mechanisms is catalogue.shipped_mechanisms
    assert SHIPPED_NAMES == SHIPPED == tuple(shipped_builders())
    assert sorted(shipped_mechanisms()) == sorted(SHIPPED_NAMES)
    assert all(p.parent == SHIPPED_DIR and p.suffix == ".toml" for p in shipped_mechanisms().values())


# ============================================================================ the documentation
def _doc_examples():
    text = (ROOT / "docs" / "file-format.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```toml\n(.*?)^```", text, re.S | re.M)
    out = {}
    for k, b in enumerate(blocks):
        m = parse_mechanism(b, f"docs/file-format.md block {k + 1}")
        out[m.name] = m
    return out


def test_documented_examples_load():
    ex = _doc_examples()
    assert set(ex) == {"planar 3R", "four_bar", "3-RPS", "pendulum with a tool frame"}


def test_documented_serial_arm_is_the_planar_3r():
    m = _doc_examples()["planar 3R"]
    assert m.actuated == ("theta1", "theta2", "theta3")      # no loops, no actuated key: all R joints
    tree = m.compile().tree
    assert np.allclose(tree.q_limits[1], [-3 * np.pi / 4, 3 * np.pi / 4])
    ref = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    q = np.random.default_rng(0).uniform(-2, 2, (4, 3))
    assert np.allclose(lw.kinematics(tree, q).p_WB, lw.kinematics(ref, q).p_WB, atol=1e-12)
    sol_tip = lw.kinematics(tree, q).p_WB[:, tree.body_index("tool")]
    assert np.allclose(sol_tip[:, 0], np.cos(q[:, 0]) + np.cos(q[:, :2].sum(1)) + np.cos(q.sum(1)))


def test_documented_four_bar_is_the_builders_up_to_home():
    m = _doc_examples()["four_bar"]
    ref = lw.mechanisms.four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)
    assert all(d.startswith("home") for d in mechanism_differences(m, ref))
    assert mechanisms_equal(m, ref, tol=0.01)
    a, b = solve(m, {"theta2": 1.0}), solve(ref, {"theta2": 1.0})
    assert np.allclose(a.q_tree, b.q_tree, atol=1e-10)


def test_documented_three_rps_solves_to_the_lecture_theta():
    m = _doc_examples()["3-RPS"]
    ref = lw.mechanisms.three_rps(0.7, 1.0)
    assert mechanism_differences(m, ref) == []                 # the documented file is the builder, home included
    sol = solve(m, L_LECTURE)                                  # from the file's home: the slide's mode
    theta = np.array([sol.q[f"theta{i}"] for i in (1, 2, 3)])
    assert np.allclose(theta, [1.2357, 1.3481, 0.2172], atol=5e-5)
    assert np.all(np.abs(theta - [1.235, 1.348, 0.217]) < 1e-3)     # the slide's truncated figures


# ============================================================================ reading details
_ARM = """[mechanism]
name = "arm"
{mech}
[parameters]
{params}

[[joint]]
name = "theta1"
type = "revolute"
parent = "ground"
child = "link1"
{joint}

[[joint]]
name = "d2"
type = "Prismatic"
parent = "link1"
child = "link2"
axis = [1, 0, 0]
"""


def _arm(mech="", params="", joint=""):
    return parse_mechanism(_ARM.format(mech=mech, params=params, joint=joint), "arm.toml")


def test_parameters_expressions_and_aliases():
    m = _arm(params='side = "a*sqrt(3)"\na = 0.7\nang = "pi/2"', joint='xyz = ["side", "-a^2", 1e-3]\n'
             'rpy = [0, 0, "ang"]\nlimits = ["-ang", "ang"]')
    j = m.joint("theta1")
    assert j.type == "R" and m.joint("d2").type == "P"
    assert j.p_PJ.tolist() == [0.7 * 3 ** 0.5, -(0.7 ** 2), 1e-3]
    assert np.allclose(j.R_PJ, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert j.limits == (-np.pi / 2, np.pi / 2)
    assert m.compile().tree.q_limits[0].tolist() == [-np.pi / 2, np.pi / 2]
    assert m.actuated == ("theta1", "d2")            # a tree without 'actuated': every R and P joint


def test_actuated_defaults():
    assert _arm(mech="actuated = []").actuated == ()
    assert _arm(mech='actuated = ["d2"]').actuated == ("d2",)
    loop = load_mechanism("four_bar")
    text = dump_mechanism(loop).replace('actuated = ["theta2"]\n', "")
    assert parse_mechanism(text).actuated == ()      # a file with loops: nothing actuated by default


def test_one_sided_limits_and_inf_only_there():
    m = _arm(joint="limits = [-inf, 1.5]")
    assert m.joint("theta1").limits == (-np.inf, 1.5)
    with pytest.raises(MechanismFileError, match=r"^arm.toml: line 12: joint\[1\]\.xyz: the number inf is not finite$"):
        _arm(joint="xyz = [inf, 0, 0]")
    with pytest.raises(MechanismFileError, match="does not evaluate to a finite number|not defined"):
        _arm(joint='xyz = ["sqrt(-1)", 0, 0]')


def test_line_numbers_survive_multiline_arrays_and_strings():
    text = ('[mechanism]\nname = "m"\n\n[[joint]]\nname = "j"\ntype = "R"\nparent = "ground"\nchild = "b"\n'
            'R = [[1, 0, 0],\n     [0, 1, 0],\n     [0, 0, 1]]\n'
            '# [[joint]] in a comment\nchild_xyz = [0, 0,\n  "x"]\n')
    with pytest.raises(MechanismFileError) as e:
        parse_mechanism(text, "m.toml")
    assert e.value.line == 13 and e.value.key == "joint[1].child_xyz" and e.value.file == "m.toml"
    assert str(e.value).startswith("m.toml: line 13: joint[1].child_xyz: unknown name 'x'")


def test_inline_tables_and_dotted_keys_are_accepted():
    text = ('mechanism.name = "m"\njoint = [{name = "j", type = "R", parent = "ground", child = "b"},\n'
            '         {name = "k", type = "P", parent = "b", child = "c", xyz = [1, 2, 3]}]\n'
            'home = {j = 0.5}\n')
    m = parse_mechanism(text)
    assert [j.name for j in m.joints] == ["j", "k"] and m.home == {"j": 0.5}
    with pytest.raises(MechanismFileError, match=r"line 2: joint\[2\]: unknown key 'xzy'"):
        parse_mechanism(text.replace("xyz", "xzy"))


def test_home_composite_joints_and_coordinates():
    m = load_mechanism("stewart_gough_ss")
    assert m.home["rot"].tolist() == [0.0, 0.0, 0.0]
    text = dump_mechanism(m).replace("rot = [0.0, 0.0, 0.0]", "rot_2 = 0.25")
    assert parse_mechanism(text).home["rot_2"] == 0.25
    with pytest.raises(MechanismFileError, match=r"home\.rot: expected a list of 3 numbers, got 2"):
        parse_mechanism(dump_mechanism(m).replace("rot = [0.0, 0.0, 0.0]", "rot = [0, 0]"))


def test_urdf_and_tree_models_as_mechanisms():
    path = DATA / "two_link_arm.urdf"
    m = load_mechanism(path)
    model = load_urdf(path)
    assert m.name == "two_link_arm" and m.actuated == model.q_names
    _fk_equal(m.compile().tree, model, np.random.default_rng(5))
    assert mechanisms_equal(parse_mechanism(dump_mechanism(m)), m)
    # composite joints appear expanded; named frames become points (orientation dropped)
    b = lw.ModelBuilder()
    b.add_body("ball", "ground", "spherical", xyz=(1, 0, 0), q_name=["a", "b", "c"], post_xyz=(0, 0, 1))
    b.add_frame("marker", "ball", xyz=(0, 2, 0), rpy=(0.3, 0, 0))
    tree = b.build()
    mm = mechanism_from_model(tree, name="ball")
    assert [j.name for j in mm.joints] == ["a", "b", "c"] and mm.bodies[1:] == ["ball__1", "ball__2", "ball"]
    assert mm.points["marker"][0] == "ball" and mm.points["marker"][1].tolist() == [0.0, 2.0, 0.0]
    assert mm.joint("c").p_CJ.tolist() == [0.0, 0.0, -1.0]     # child placement = T_MB⁻¹
    _fk_equal(mm.compile().tree, tree, np.random.default_rng(6))


def test_load_mechanism_sources_and_their_errors(tmp_path):
    assert load_mechanism("three_rps.toml").name == "3-RPS"       # a shipped name, with or without suffix
    assert mechanisms_equal(load_mechanism(SHIPPED_DIR / "ur5.toml"), load_mechanism("ur5"))
    with pytest.raises(MechanismFileError, match="no shipped mechanism of that name; did you mean 'three_rps'"):
        load_mechanism("three_rsp")
    with pytest.raises(MechanismFileError, match="unknown file type '.yaml'"):
        (tmp_path / "m.yaml").write_text("x")
        load_mechanism(tmp_path / "m.yaml")
    with pytest.raises(MechanismFileError, match="is a directory"):
        load_mechanism(tmp_path)
    with pytest.raises(MechanismFileError, match="cannot read"):
        load_mechanism(tmp_path / "sub" / "missing.toml")
    (tmp_path / "latin1.toml").write_bytes(b'[mechanism]\nname = "\xe9"\n')
    with pytest.raises(MechanismFileError, match="not UTF-8"):
        load_mechanism(tmp_path / "latin1.toml")
    with pytest.raises(ModelError, match="closed loops|child of two"):
        load_mechanism(DATA / "closed_loop.urdf")
    assert issubclass(MechanismFileError, ModelError)


def test_mechanism_add_joint_limits():
    m = Mechanism("x")
    m.add_joint("j", "R", "ground", "b", limits=(-1, 2))
    m.add_joint("k", "P", "b", "c")
    assert m.joint("j").limits == (-1.0, 2.0) and m.joint("k").limits is None
    assert m.compile().tree.q_limits.tolist() == [[-1.0, 2.0], [-np.inf, np.inf]]
    with pytest.raises(ModelError, match="lower > upper"):
        m.add_joint("l", "R", "c", "d", limits=(2, 1))
    with pytest.raises(ModelError, match="R and P joints only"):
        m.add_joint("s", "spherical", "c", "e", limits=(0, 1))
    with pytest.raises(ModelError, match="two numbers"):
        m.add_joint("t", "R", "c", "f", limits=(0, "x"))


def test_expressions_are_never_evaluated_as_python(monkeypatch):
    import builtins

    def boom(*a, **k):
        raise AssertionError("eval/exec called")

    monkeypatch.setattr(builtins, "eval", boom)
    monkeypatch.setattr(builtins, "exec", boom)
    monkeypatch.setattr(sp, "sympify", boom)
    ex = _doc_examples()                                          # expressions everywhere, no eval
    assert ex["3-RPS"].joint("theta2").p_PJ[1] == 3 ** 0.5 / 2
    with pytest.raises(MechanismFileError, match="forbidden name '__import__'"):
        load_mechanism(BAD / "forbidden_name.toml")
    files = sorted((ROOT / "src" / "linkwork" / "io" / "mechfile").glob("*.py"))
    assert len(files) >= 7
    for f in files + [ROOT / "src" / "linkwork" / "io" / "expressions.py"]:
        src = f.read_text(encoding="utf-8")
        assert not re.search(r"(?<![.\w])(eval|exec|sympify|compile|__import__)\(", src), f


def test_joint_types_and_aliases_are_the_joint_rooms():
    """Every row and alias of linkwork.joints.JOINTS is a joint type of the file (any case), with its
    DOF, default axes and coordinate names; an unknown type lists them all, aliases with their meaning."""
    from linkwork.io.mechfile import JOINT_TYPES
    from linkwork.joints import JOINTS

    assert JOINT_TYPES == tuple(JOINTS)
    with pytest.raises(MechanismFileError, match="helical joint cannot be part of a closed-loop mechanism"):
        parse_mechanism(_TWO.format(mech="", type="screw", joint="", extra=""))     # a known type, refused
    for name, jt in JOINTS.items():
        if name == "H":
            continue
        for spelling in dict.fromkeys((name, name.upper(), name.lower(), *jt.aliases)):
            m = parse_mechanism(_TWO.format(mech="", type=spelling, joint="", extra=""))
            j = m.joint("j")
            assert j.type == name and j.dof == jt.dof, spelling
            assert [a.tolist() for a in j.axes] == [list(map(float, p.axis)) for p in jt.parts] or \
                (not jt.parts and [a.tolist() for a in j.axes] == [[0.0, 0.0, 1.0]])
            assert m.compile().q_names == jt.coordinate_names("j"), spelling
            assert m.actuated == (("j",) if jt.dof == 1 and not jt.is_composite else ())
    with pytest.raises(MechanismFileError) as e:
        parse_mechanism(_TWO.format(mech="", type="hinge", joint="", extra=""), "m.toml")
    msg = str(e.value)
    assert msg.startswith("m.toml: line 6: joint[1].type: unknown joint type 'hinge' (known: ")
    assert all(n in msg for n in JOINTS)
    for name, jt in JOINTS.items():
        assert all(f"{a} = {name}" in msg for a in jt.aliases if a.lower() != name.lower())


def test_file_errors_pickle_and_are_named_by_their_public_module():
    import pickle

    e = MechanismFileError("a.toml", "bad thing", "joint[1].xyz", 3)
    f = pickle.loads(pickle.dumps(e))
    assert type(f) is MechanismFileError and str(f) == str(e) == "a.toml: line 3: joint[1].xyz: bad thing"
    assert (f.file, f.problem, f.key, f.line) == ("a.toml", "bad thing", "joint[1].xyz", 3)
    assert MechanismFileError.__module__ == "linkwork.io.mechfile" and isinstance(e, ModelError)


def test_the_file_readers_are_small_modules_of_small_functions():
    import ast

    io_dir = ROOT / "src" / "linkwork" / "io"
    files = sorted((io_dir / "mechfile").glob("*.py")) + [io_dir / "urdf.py", io_dir / "expressions.py",
                                                          ROOT / "src" / "linkwork" / "mechanisms" / "catalogue.py"]
    long = []
    for f in files:
        text = f.read_text(encoding="utf-8")
        assert len(text.splitlines()) <= 600, f
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno >= 80:
                long.append(f"{f.name}:{node.lineno} {node.name}")
    assert long == []


# ============================================================================ golden error messages
_CASES = sorted(p.stem for p in BAD.glob("*.toml"))


def test_every_bad_case_has_its_expected_message():
    assert len(_CASES) >= 20
    assert sorted(p.stem for p in BAD.glob("*.expected")) == _CASES


@pytest.mark.parametrize("case", _CASES)
def test_golden_error_message(case):
    path = BAD / f"{case}.toml"
    with pytest.raises(MechanismFileError) as e:
        load_mechanism(path)
    msg = str(e.value)
    assert msg.startswith(str(path) + ": ")
    msg = f"{path.name}{msg[len(str(path)):]}"
    expected = BAD / f"{case}.expected"
    if os.environ.get("LINKWORK_UPDATE_GOLDEN"):
        expected.write_text(msg + "\n", encoding="utf-8")
    assert msg == expected.read_text(encoding="utf-8").rstrip("\n")


# ============================================================================ more validation
_TWO = """[mechanism]
name = "m"
{mech}
[[joint]]
name = "j"
type = "{type}"
parent = "ground"
child = "b"
{joint}
[[point]]
name = "A"
body = "b"
[[point]]
name = "B"
body = "ground"
xyz = [1, 0, 0]
[[point]]
name = "C"
body = "ground"
xyz = [0, 1, 0]
{extra}
"""


@pytest.mark.parametrize("kw, pattern", [
    (dict(joint='R = [[1,0,0],[0,1,0],[0,0,1]]\nrpy = [0,0,0]'), r"line 9: joint\[1\]\.R: give either 'R' or 'rpy'"),
    (dict(joint="axes = [[1,0,0]]"), r"line 9: joint\[1\]\.axes: 'axes' is for spherical and universal"),
    (dict(type="spherical", joint="axis = [1,0,0]"), r"joint\[1\]\.axis: a spherical joint takes 'axes'"),
    (dict(type="universal", joint="axes = [[1,0,0]]"), r"joint\[1\]\.axes: a universal joint takes 2 axes"),
    (dict(joint="axis = [0, 0, 0]"), r"line 9: joint\[1\]\.axis: joint axis \[0.0, 0.0, 0.0\] is zero"),
    (dict(type="fixed", joint="limits = [0, 1]"), r"limits apply to R and P joints only, not to a fixed"),
    (dict(joint="limits = [0]"), r"joint\[1\]\.limits: expected \[lower, upper\]"),
    (dict(joint="R = [[1,0],[0,1]]"), r"joint\[1\]\.R: expected a 3×3 matrix"),
    (dict(joint="xyz = 1"), r"joint\[1\]\.xyz: expected a list of 3 numbers, got an integer 1"),
    (dict(joint='xyz = [1, "2 3", 0]'), r"joint\[1\]\.xyz: unexpected '3' at position 3 in '2 3'"),
    (dict(joint='xyz = [1, {a = 1}, 0]'), r"expected a number or an expression, got a table"),
    (dict(mech='actuated = ["j", "j"]'), r"line 3: mechanism\.actuated: names listed more than once: \['j'\]"),
    (dict(mech='cut = ["k"]'), r"mechanism\.cut: cut joint 'k' does not exist"),
    (dict(mech='output_coords = ["jj"]'), r"mechanism\.output_coords: coordinate 'jj' does not exist; did you mean 'j'"),
    (dict(mech='name = "again"'), r"line 3: TOML syntax error"),
    (dict(extra='[[point]]\nname = "b"\nbody = "b"'), r"point\[4\]\.name: point name 'b' is also a body's name"),
    (dict(extra='[[point]]\nname = "A"\nbody = "b"'), r"point\[4\]\.name: duplicate point name 'A'"),
    (dict(extra='[[constraint]]\ntype = "distance"\npoints = ["A", "B"]\ndistance = -1'),
     r"constraint\[1\]\.distance: a distance must not be negative"),
    (dict(extra='[[constraint]]\ntype = "distance"\npoints = ["A", "D"]\ndistance = 1'),
     r"constraint\[1\]\.points: point 'D' does not exist"),
    (dict(extra='[[constraint]]\ntype = "distance"\npoints = ["A"]\ndistance = 1'),
     r"constraint\[1\]\.points: a distance constraint joins 2 points, got 1"),
    (dict(extra='[[constraint]]\ntype = "distance"\npoints = ["A", "B"]'),
     r"constraint\[1\]: missing required key 'distance' \(a distance constraint\)"),
    (dict(extra='[[constraint]]\ntype = "distance"\npoints = ["A", "B"]\ndistance = 1\nlength = 2'),
     r"constraint\[1\]: unknown key 'length'; allowed keys are type, name, points, distance"),
    (dict(extra='[[point_frame]]\nname = "f"\npoints = ["A", "B"]'), r"point_frame\[1\]\.points: a point frame needs at least 3"),
    (dict(extra='[[point_frame]]\nname = "f"\npoints = ["A", "B", "C"]\nx_point = 3'), r"point_frame\[1\]\.x_point: expected an index into points \(0 … 2"),
    (dict(extra='[[point_frame]]\nname = "f"\npoints = ["A", "B", "C"]\nx_sense = "up"'), r"x_sense: expected 'outward' or 'inward'"),
    (dict(extra='[[point_frame]]\nname = "A"\npoints = ["A", "B", "C"]'), r"point_frame\[1\]\.name: name 'A' is already used"),
    (dict(type="fixed", extra="[home]\nj = 1"), r"home\.j: joint 'j' is fixed: it has no coordinate"),
    (dict(extra="[home]\nj = [1, 2]"), r"home\.j: expected a number or an expression, got a list"),
    (dict(extra="[[body]]\nname = \"b\"\n[[body]]\nname = \"c\""), r"body\[2\]\.name: body 'c' is declared but no joint uses it"),
    (dict(extra="[[body]]\nname = \"ground\""), r"body\[1\]\.name: 'ground' is implicit"),
    (dict(extra="[[joint]]\nname = \"k\"\ntype = \"R\"\nparent = \"b\"\nchild = \"ground\""),
     r"joint\[2\]\.child: the ground cannot be a joint's child"),
    (dict(extra="[[joint]]\nname = \"k\"\ntype = \"R\"\nparent = \"b\"\nchild = \"b\""),
     r"joint\[2\]\.child: parent and child are the same body 'b'"),
    (dict(type="spherical", extra="[[joint]]\nname = \"j_2\"\ntype = \"R\"\nparent = \"b\"\nchild = \"c\""),
     r"joint\[2\]\.name: coordinate name 'j_2' is also used by joint\[1\]"),
    (dict(extra="[parameters]\nsqrt = 2"), r"parameters\.sqrt: parameter name 'sqrt' is reserved"),
    (dict(extra='[parameters]\n"a b" = 2'), r'parameters\."a b": parameter name \'a b\' is not a plain identifier'),
    (dict(extra='[parameters]\nx = "("'), r"parameters\.x: expected a number, a name or '\(' but found the end"),
    (dict(extra='[parameters]\nx = "' + "(" * 400 + "1" + ")" * 400 + '"'), r"nests parentheses, function calls, signs or powers more than 64 deep"),
    (dict(extra='[parameters]\nx = true'), r"parameters\.x: expected a number or an expression, got a boolean"),
    (dict(extra='[parameters]\nx = "1/0"'), r"parameters\.x: division by zero"),
    (dict(extra='[parameters.x]\ny = 1'), r"line 21: parameters\.x: expected a number or an expression, got a table"),
    (dict(extra='[joint]\nname = "x"'), r"TOML syntax error|must be an array of tables"),
])
def test_invalid_files_are_reported_with_key_and_line(kw, pattern):
    text = _TWO.format(**{"mech": "", "type": "R", "joint": "", "extra": "", **kw})
    with pytest.raises(MechanismFileError, match=pattern):
        parse_mechanism(text, "m.toml")


def test_the_valid_base_of_the_invalid_cases_loads():
    m = parse_mechanism(_TWO.format(mech="", type="R", joint="", extra=""))
    assert list(m.points) == ["A", "B", "C"] and m.actuated == ("j",)


def test_long_parameter_chains_resolve_without_recursion_limits():
    chain = "\n".join(f'p{i} = "p{i + 1} + 1"' for i in range(3000))
    m = parse_mechanism(_TWO.format(mech="", type="R", joint='xyz = ["p0", 0, 0]',
                                    extra=f"[parameters]\n{chain}\np3000 = 0.5"))
    assert m.joint("j").p_PJ[0] == 3000.5
    with pytest.raises(MechanismFileError, match=r"parameter 'p7' is defined in terms of itself: p7 -> p8 -> "):
        parse_mechanism(_TWO.format(mech="", type="R", joint="", extra=f"[parameters]\n{chain}\np3000 = \"p7\""))


def test_driven_distances_round_trip_and_are_validated():
    m = load_mechanism("stewart_gough_ss")
    assert m.actuated == tuple(f"l{i}" for i in range(1, 7)) and m.virtual_joints == {"px", "py", "pz", "rot"}
    again = parse_mechanism(dump_mechanism(m))
    assert mechanism_differences(m, again) == []
    text = dump_mechanism(m)
    bad = text.replace('name = "l2"\npoints', 'name = "l1"\npoints', 1)
    with pytest.raises(MechanismFileError, match="driven distance 'l1' is defined twice"):
        parse_mechanism(bad)
    bad = text.replace("actuated = true", 'actuated = "yes"', 1)
    with pytest.raises(MechanismFileError, match=r"actuated: expected true or false"):
        parse_mechanism(bad)
    bad = text.replace('name = "l3"\npoints', 'points', 1)
    with pytest.raises(MechanismFileError, match="name"):
        parse_mechanism(bad)
