"""The ``linkwork`` subcommands on the shipped mechanism files: numbers, JSON schema, pictures, errors.

Every number the command line prints is checked against an independent computation done
here: closed forms written with ``math`` (the planar 3R, the slider-crank, the four-bar's
circle intersection and the 3-RPS loop equation η), the values recorded in
docs/closed-loops.md, or the library's Python API on the Python-built mechanisms (never
on the command line's own output).  Most runs are in-process (``main([...])`` with
capsys); a handful run the real command in a subprocess.  Every JSON document is
validated against ``linkwork/schema/result.schema.json`` with the small validator below
(the ``jsonschema`` package is not a dependency); a test checks that the schema uses only
the keywords that validator implements.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import linkwork as lw
from linkwork import progress, report
from linkwork.cli import main

from helpers import console_matches, doc_blocks, four_bar_pin

DOCS = Path(__file__).resolve().parent.parent / "docs"
RPS_SET = ["--set", "l1=1.2", "l2=1.0", "l3=0.8"]
RPS_RATES = ["--rates", "l1=0.12", "l2=0.10", "l3=0.08"]
# docs/closed-loops.md, "The lecture's 3-RPS"
RPS_DOC = {"theta": (1.235674, 1.348060, 0.217184), "centroid": (0.035464, 0.161747, 0.760308),
           "x": (0.814106, -0.231067, 0.532765), "z": (-0.532765, -0.662231, 0.526888),
           "theta_dot": (0.018961, 0.037354, 0.069510), "centroid_v": (0.002640, 0.023232, 0.099376),
           "w_space": (0.057063, -0.053803, -0.003424), "w_body": (0.057063, -0.053803, 0.003424)}
RPS_MODES_Z = (0.7603, 0.9434, 0.6058, 0.4975)     # docs/closed-loops.md: centroid z of the 8 modes, ±


# ============================================================== a small JSON Schema validator
SUPPORTED = {"$schema", "$id", "$ref", "$defs", "title", "description", "type", "const", "enum", "properties",
             "required", "additionalProperties", "items", "minItems", "maxItems", "minimum", "allOf", "anyOf",
             "if", "then"}
_TYPES = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None)}


def _is_type(x, t) -> bool:
    if t == "integer":
        return isinstance(x, int) and not isinstance(x, bool)
    if t == "number":
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
    return isinstance(x, _TYPES[t])


def validate(x, schema, root=None, path="$") -> list[str]:
    """Errors of ``x`` against the draft 2020-12 subset in SUPPORTED (an empty list: valid)."""
    root = schema if root is None else root
    errs: list[str] = []
    if "$ref" in schema:
        ref = schema["$ref"]
        assert ref.startswith("#/"), ref
        target = root
        for part in ref[2:].split("/"):
            target = target[part]
        errs += validate(x, target, root, path)
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_is_type(x, t) for t in types):
            return errs + [f"{path}: {x!r:.60} is not of type {types}"]
    if "const" in schema and not (x == schema["const"] and type(x) is type(schema["const"])):
        errs.append(f"{path}: {x!r} is not {schema['const']!r}")
    if "enum" in schema and x not in schema["enum"]:
        errs.append(f"{path}: {x!r} is not one of {schema['enum']}")
    if "minimum" in schema and _is_type(x, "number") and x < schema["minimum"]:
        errs.append(f"{path}: {x} < {schema['minimum']}")
    if isinstance(x, dict):
        props = schema.get("properties", {})
        for k in schema.get("required", []):
            if k not in x:
                errs.append(f"{path}: missing {k!r}")
        for k, v in x.items():
            if k in props:
                errs += validate(v, props[k], root, f"{path}.{k}")
            elif schema.get("additionalProperties") is False:
                errs.append(f"{path}: unexpected key {k!r}")
            elif isinstance(schema.get("additionalProperties"), dict):
                errs += validate(v, schema["additionalProperties"], root, f"{path}.{k}")
    if isinstance(x, list):
        if "minItems" in schema and len(x) < schema["minItems"]:
            errs.append(f"{path}: {len(x)} items < {schema['minItems']}")
        if "maxItems" in schema and len(x) > schema["maxItems"]:
            errs.append(f"{path}: {len(x)} items > {schema['maxItems']}")
        if "items" in schema:
            for i, v in enumerate(x):
                errs += validate(v, schema["items"], root, f"{path}[{i}]")
    for sub in schema.get("allOf", []):
        errs += validate(x, sub, root, path)
    if "anyOf" in schema and all(validate(x, sub, root, path) for sub in schema["anyOf"]):
        errs.append(f"{path}: matches none of anyOf")
    if "if" in schema and not validate(x, schema["if"], root, path):
        errs += validate(x, schema.get("then", {}), root, path)
    return errs


SCHEMA = report.schema()


def valid(doc) -> dict:
    errs = validate(doc, SCHEMA)
    assert not errs, errs[:5]
    return doc


def test_the_schema_uses_only_what_the_validator_checks():
    assert SCHEMA["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    keys = set()

    def walk(s, in_props=False):
        if isinstance(s, dict):
            for k, v in s.items():
                if not in_props:
                    keys.add(k)
                walk(v, in_props=(k in ("properties", "$defs") and not in_props))
        elif isinstance(s, list):
            for v in s:
                walk(v)

    walk(SCHEMA)
    assert keys <= SUPPORTED, keys - SUPPORTED


def test_the_validator_rejects_bad_documents():
    doc = run_json(["mobility", "four_bar"])
    bad = json.loads(json.dumps(doc))
    bad["schema_version"] = 2
    bad["mobility"]["rank"] = "2"
    del bad["units"]["length"]
    bad["extra"] = 1
    errs = validate(bad, SCHEMA)
    assert len(errs) >= 4, errs
    solve = run_json(["solve", "four_bar", "--set", "1.0"])
    del solve["solver"]                      # required when command == "solve" (if/then)
    solve["bodies"][0]["p"] = [0.0, 1.0]     # a vector has 3 numbers
    assert len(validate(solve, SCHEMA)) == 2


# ============================================================== helpers
def run_main(argv, capsys, code=0):
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == code, cap.err
    return cap


_CAPSYS = None


@pytest.fixture(autouse=True)
def _keep_capsys(capsys):
    global _CAPSYS
    _CAPSYS = capsys
    yield
    _CAPSYS = None


def run_json(argv) -> dict:
    cap = run_main(argv + ["--json"], _CAPSYS)
    return valid(json.loads(cap.out))


def entry(doc, section, name):
    return next(e for e in doc[section] if e["name"] == name)


def coord(doc, name):
    return entry(doc, "coordinates", name)


def subprocess_run(args, cwd=None):
    env = dict(os.environ, PYTHONIOENCODING="utf-8")
    return subprocess.run([sys.executable, "-m", "linkwork", *args], capture_output=True, text=True,
                          encoding="utf-8", env=env, timeout=120, cwd=cwd)


def image_stats(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    rgb = img[..., :3]
    return img.shape, float(np.mean(np.any(rgb < 0.95, axis=-1))), len(np.unique(rgb.reshape(-1, 3).round(2), axis=0))


def planar_3r(theta, theta_dot=(0, 0, 0), theta_ddot=(0, 0, 0), lengths=(1.0, 1.0, 1.0)):
    """Closed form of the shipped planar 3R (unit links): {body: (p, v, a, wz, alphaz)} in the ground frame."""
    phi = np.cumsum(theta)
    phid = np.cumsum(theta_dot)
    phidd = np.cumsum(theta_ddot)
    out = {}
    for k, body in enumerate(("link1", "link2", "link3", "tool"), start=1):
        p, v, a = np.zeros(3), np.zeros(3), np.zeros(3)
        for j in range(k - 1):
            L, c, s = lengths[j], math.cos(phi[j]), math.sin(phi[j])
            p += L * np.array([c, s, 0])
            v += L * phid[j] * np.array([-s, c, 0])
            a += L * (phidd[j] * np.array([-s, c, 0]) - phid[j] ** 2 * np.array([c, s, 0]))
        own = min(k, 3) - 1
        out[body] = (p, v, a, phid[own], phidd[own], phi[own])
    return out


def slider_crank(theta, r=1.0, l=3.0):
    """s(θ) = r cos θ + √(l² − r² sin² θ) and ds/dθ (the shipped file: r = 1, l = 3, no offset)."""
    D = math.sqrt(l * l - (r * math.sin(theta)) ** 2)
    return r * math.cos(theta) + D, -r * math.sin(theta) - r * r * math.sin(theta) * math.cos(theta) / D


def four_bar_C(theta2):
    """The coupler–rocker pin C of the shipped four-bar (ground 4, crank 1, coupler 3, rocker 3.5) in the
    file's assembly mode (left of B → D): :func:`helpers.four_bar_pin`."""
    return four_bar_pin(theta2)


# ============================================================== analyze
def test_analyze_planar_3r_json_is_the_closed_form(capsys):
    th, thd, thdd = (0.4, -1.1, 0.7), (0.5, -0.3, 0.8), (0.1, 0.2, -0.1)
    doc = run_json(["analyze", "planar_3r", "--q", *map(str, th), "--qd", *map(str, thd),
                    "--qdd", *(f"theta{i + 1}={v}" for i, v in enumerate(thdd))])
    assert doc["command"] == "analyze" and doc["frame"] == "ground" and not doc["mechanism"]["closed_loops"]
    assert [c["role"] for c in doc["coordinates"]] == ["input"] * 3
    assert [coord(doc, f"theta{i}")["qdd"] for i in (1, 2, 3)] == list(thdd)
    cf = planar_3r(th, thd, thdd)
    for body, (p, v, a, wz, alz, ang) in cf.items():
        e = entry(doc, "bodies", body)
        np.testing.assert_allclose(e["p"], p, atol=1e-12)
        np.testing.assert_allclose(e["v"], v, atol=1e-12)
        np.testing.assert_allclose(e["a"], a, atol=1e-12)
        np.testing.assert_allclose(e["w"], [0, 0, wz], atol=1e-12)
        np.testing.assert_allclose(e["alpha"], [0, 0, alz], atol=1e-12)
        np.testing.assert_allclose(e["R"], [[math.cos(ang), -math.sin(ang), 0], [math.sin(ang), math.cos(ang), 0],
                                            [0, 0, 1]], atol=1e-12)
        assert e["expressed_in"] == "ground"


def test_analyze_planar_3r_table_in_degrees(capsys):
    """The table's numbers (6 decimals); --deg reads angles and rates in degrees."""
    cap = run_main(["analyze", "planar_3r", "--q", "30", "45", "-20", "--qd", "theta2=-30", "--deg",
                    "--body", "tool", "--body", "link2"], capsys)
    cf = planar_3r(np.radians([30, 45, -20]), np.radians([0, -30, 0]))
    rows = {}
    for line in cap.out.splitlines():
        parts = line.split()
        if parts and parts[0] in ("tool", "link2", "theta1", "theta2"):
            rows.setdefault(parts[0], []).append(parts[1:])
    assert rows["theta2"][0][5] == "45.0000"                    # the degree column
    assert abs(float(rows["theta2"][0][6]) - math.radians(-30)) < 1e-6
    for body in ("tool", "link2"):
        p, v, _, wz, _, _ = cf[body]
        pos, R, vel = rows[body][0], rows[body][1], rows[body][2]
        np.testing.assert_allclose([float(x) for x in pos], p, atol=1e-6)
        np.testing.assert_allclose([float(x) for x in vel], [0, 0, wz, *v], atol=1e-6)
    assert "link1" not in cap.out.split("Bodies")[1]            # only the chosen bodies


@pytest.mark.parametrize("frame", ["ground", "body"])
def test_analyze_puma560_file_matches_the_python_model(capsys, frame):
    """The shipped file, read by the command line, against the Python DH model (Corke's table)."""
    q = [0.3, -0.8, 0.5, 1.1, -0.4, 0.9]
    qd = [0.2, 0.1, -0.5, 0.3, 0.7, -1.0]
    qdd = [1.0, -0.5, 0.2, 0.0, 0.3, 0.1]
    doc = run_json(["analyze", "puma560", "--q", *map(str, q), "--qd", *map(str, qd), "--qdd", *map(str, qdd),
                    "--frame", frame])
    m = lw.mechanisms.puma560()
    kin = lw.kinematics(m, q, qd, qdd)
    fields = ("w_WB_W", "v_WB_W", "alpha_WB_W", "a_WB_W") if frame == "ground" else \
        ("w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")
    assert [b["name"] for b in doc["bodies"]] == list(m.names[1:])
    for b in doc["bodies"]:
        i = m.body_index(b["name"])
        np.testing.assert_allclose(b["p"], kin.p_WB[i], atol=1e-12)
        np.testing.assert_allclose(b["R"], kin.R_WB[i], atol=1e-12)
        for key, f in zip(("w", "v", "alpha", "a"), fields):
            np.testing.assert_allclose(b[key], getattr(kin, f)[i], atol=1e-12, err_msg=(b["name"], key))
        assert b["expressed_in"] == ("ground" if frame == "ground" else b["name"])


def test_analyze_a_urdf_robot_is_its_tree_model(capsys, monkeypatch):
    """A URDF robot is the tree Model that lw.load_urdf reads: the command gives lw.kinematics of that
    Model bit for bit, in its own body order, and never goes through the closed-loop machinery."""
    path = Path(__file__).resolve().parent / "data" / "branchy.urdf"
    m = lw.load_urdf(path)
    q, qd, qdd = np.random.default_rng(4).normal(size=(3, m.nq)).tolist()

    def refuse(*args, **kwargs):
        raise AssertionError("a tree went through Mechanism.compile")

    monkeypatch.setattr(lw.Mechanism, "compile", refuse)
    doc = run_json(["analyze", str(path), "--q", *map(repr, q), "--qd", *map(repr, qd), "--qdd", *map(repr, qdd)])
    kin = lw.kinematics(m, q, qd, qdd)
    assert doc["mechanism"]["bodies"] == [b["name"] for b in doc["bodies"]] == list(m.names[1:])
    assert doc["mechanism"]["coordinates"] == [c["name"] for c in doc["coordinates"]] == list(m.q_names)
    assert not doc["mechanism"]["closed_loops"] and doc["mechanism"]["cut_joints"] == []
    for b in doc["bodies"]:
        i = m.body_index(b["name"])
        for key, f in (("R", "R_WB"), ("p", "p_WB"), ("w", "w_WB_W"), ("v", "v_WB_W"), ("alpha", "alpha_WB_W"),
                       ("a", "a_WB_W")):
            np.testing.assert_array_equal(b[key], getattr(kin, f)[i], err_msg=(b["name"], key))


@pytest.mark.parametrize("engine", ["numpy", "generic", "generated", "auto", "fast", "compiled"])
def test_analyze_engines_are_the_closed_form(capsys, engine):
    """--engine takes the library's engine names (and the older fast/compiled): each gives the closed form."""
    th, thd, thdd = (0.4, -1.1, 0.7), (0.5, -0.3, 0.8), (0.1, 0.2, -0.1)
    doc = run_json(["analyze", "planar_3r", "--q", *map(str, th), "--qd", *map(str, thd), "--qdd",
                    *map(str, thdd), "--engine", engine])
    for body, (p, v, a, wz, alz, _) in planar_3r(th, thd, thdd).items():
        e = entry(doc, "bodies", body)
        for key, want in (("p", p), ("v", v), ("a", a), ("w", [0, 0, wz]), ("alpha", [0, 0, alz])):
            np.testing.assert_allclose(e[key], want, rtol=0, atol=1e-12, err_msg=(engine, body, key))


def test_point_frames_are_frames_through_the_points_kinematics():
    """lw.platform.frame_of_points (what the commands report for a point frame) is frame_from_points of the
    points' positions, velocities and accelerations (point_kinematics), as a FrameMotion."""
    m = lw.mechanisms.three_rps_ss(0.7, 1.0)
    sol = lw.solve(m, {"l1": 1.2, "l2": 1.0, "l3": 0.8}, {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2})
    kin = sol.motion({"l1": 0.12, "l2": -0.1, "l3": 0.08}, {"l1": 0.3, "l2": 0.0, "l3": -0.2}).kinematics
    f = lw.platform.frame_of_points(kin, ["S1", "S2", "S3"], 1, "inward", name="platform")
    pks = [lw.point_kinematics(kin, *m.points[n]) for n in ("S1", "S2", "S3")]
    ref = lw.frame_from_points(*(np.stack([getattr(pk, k) for pk in pks], -2) for k in "pva"), x_point=1,
                               x_sense="inward")
    assert f.name == "platform"
    for got, want in ((f.R_WF, ref.R), (f.p_WF, ref.p), (f.v_WF_W, ref.pd), (f.a_WF_W, ref.pdd),
                      (f.w_WF_W, ref.w_space), (f.alpha_WF_W, ref.alpha_space), (f.w_WF_F, ref.w_body),
                      (f.alpha_WF_F, ref.alpha_body)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    still = lw.platform.frame_of_points(sol.kinematics, ["S1", "S2", "S3"])
    assert still.w_WF_W is None and still.a_WF_W is None
    still_inward = lw.platform.frame_of_points(sol.kinematics, ["S1", "S2", "S3"], 1, "inward")
    np.testing.assert_array_equal(still_inward.R_WF, f.R_WF)        # the pose does not depend on the rates
    np.testing.assert_array_equal(still.p_WF, f.p_WF)


def test_analyze_on_a_closed_loop_file_warns_when_the_loops_are_open(capsys):
    cap = run_main(["analyze", "three_rps", "--q", *["0"] * 9, "--point", "S1", "--json"], capsys)
    doc = valid(json.loads(cap.out))
    assert any("not closed" in w for w in doc["warnings"])
    assert cap.err.count("linkwork: warning: ") == 1 and "not closed" in cap.err
    # at q = 0 leg 1 is the moved x axis of its revolute: S1 = B1 + l1(−r̂1) + the platform point
    assert entry(doc, "points", "S1")["body"] == "platform"


# ============================================================== solve
def check_rps_doc(doc, body_frame=False):
    th = [coord(doc, f"theta{i}") for i in (1, 2, 3)]
    np.testing.assert_allclose([c["q"] for c in th], RPS_DOC["theta"], atol=1.5e-6)
    np.testing.assert_allclose([c["qd"] for c in th], RPS_DOC["theta_dot"], atol=1.5e-6)
    assert {c["role"] for c in th} == {"passive"} and coord(doc, "l2")["role"] == "actuated"


@pytest.mark.slow
def test_solve_three_rps_json_in_a_subprocess(tmp_path):
    """The real command on the shipped 3-RPS: passive angles, platform pose and velocity as in the docs
    and as the Python API gives for the SS-pair form."""
    r = subprocess_run(["solve", "three_rps", *RPS_SET, *RPS_RATES, "--json"], cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    doc = valid(json.loads(r.stdout))
    check_rps_doc(doc)
    assert doc["solver"]["converged"] and doc["solver"]["residual"] < 1e-10 and doc["mode"] is None
    assert not doc["singularity"]["direct"] and not doc["singularity"]["inverse"]
    plat = entry(doc, "bodies", "platform")
    np.testing.assert_allclose(plat["p"], RPS_DOC["centroid"], atol=1.5e-6)
    np.testing.assert_allclose(np.array(plat["R"])[:, 0], RPS_DOC["x"], atol=1.5e-6)
    np.testing.assert_allclose(np.array(plat["R"])[:, 2], RPS_DOC["z"], atol=1.5e-6)
    np.testing.assert_allclose(plat["v"], RPS_DOC["centroid_v"], atol=1.5e-6)
    np.testing.assert_allclose(plat["w"], RPS_DOC["w_space"], atol=1.5e-6)
    assert plat["alpha"] is None and plat["a"] is None
    # the API, on the other formulation
    m = lw.mechanisms.three_rps_ss(0.7, 1.0)
    sol = lw.solve(m, {"l1": 1.2, "l2": 1.0, "l3": 0.8}, {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2})
    mot = sol.motion({"l1": 0.12, "l2": 0.10, "l3": 0.08})
    f = mot.frame("platform")
    np.testing.assert_allclose(plat["p"], f.p, atol=1e-9)
    np.testing.assert_allclose(plat["R"], f.R, atol=1e-9)
    np.testing.assert_allclose(plat["v"], f.pd, atol=1e-9)
    np.testing.assert_allclose(plat["w"], f.w_space, atol=1e-9)
    for i in (1, 2, 3):
        S = entry(doc, "points", f"S{i}")
        pk = mot.point(f"S{i}")
        np.testing.assert_allclose(S["p"], pk.p, atol=1e-9)
        np.testing.assert_allclose(S["v"], pk.v, atol=1e-9)
    cut = [c for c in doc["coordinates"] if c["role"] == "cut"]
    assert [c["name"] for c in cut] == ["s2_1", "s2_2", "s2_3", "s3_1", "s3_2", "s3_3"]
    assert all(c["qd"] is None for c in cut)


def test_solve_three_rps_ss_point_frame_in_the_body_frame(capsys):
    doc = run_json(["solve", "three_rps_ss", "--set", "1.2", "1.0", "0.8", "--guess", "theta1=1.2",
                    "theta2=1.3", "theta3=0.2", *RPS_RATES, "--accels", "l1=0", "--frame", "body"])
    check_rps_doc(doc)
    pf = entry(doc, "point_frames", "platform")
    assert pf["points"] == ["S1", "S2", "S3"] and pf["expressed_in"] == "platform"
    np.testing.assert_allclose(pf["p"], RPS_DOC["centroid"], atol=1.5e-6)
    np.testing.assert_allclose(pf["w"], RPS_DOC["w_body"], atol=1.5e-6)
    R = np.array(pf["R"])
    np.testing.assert_allclose(R @ pf["v"], RPS_DOC["centroid_v"], atol=1.5e-6)    # v in the platform's axes
    # the angular acceleration for constant leg rates: the API's, in the body frame
    m = lw.mechanisms.three_rps_ss(0.7, 1.0)
    sol = lw.solve(m, {"l1": 1.2, "l2": 1.0, "l3": 0.8}, {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2})
    f = sol.motion({"l1": 0.12, "l2": 0.10, "l3": 0.08}, {"l1": 0, "l2": 0, "l3": 0}).frame("platform")
    np.testing.assert_allclose(pf["alpha"], f.alpha_body, atol=1e-9)
    np.testing.assert_allclose(R @ pf["a"], f.pdd, atol=1e-9)


def test_solve_slider_crank_matches_the_closed_form(capsys):
    theta, w = 0.7, 2.0
    doc = run_json(["solve", "slider_crank", "--set", f"theta={theta}", "--rates", f"theta={w}", "--accels",
                    "theta=0", "--body", "slider"])
    s, ds = slider_crank(theta)
    h = 1e-4
    d2s = (slider_crank(theta + h)[0] - 2 * s + slider_crank(theta - h)[0]) / h ** 2
    e = entry(doc, "bodies", "slider")
    np.testing.assert_allclose(e["p"], [s, 0, 0], atol=1e-12)
    np.testing.assert_allclose(e["v"], [ds * w, 0, 0], atol=1e-10)
    np.testing.assert_allclose(e["a"], [d2s * w * w, 0, 0], atol=1e-6)
    assert abs(coord(doc, "s")["q"] - s) < 1e-12 and abs(coord(doc, "s")["qd"] - ds * w) < 1e-10


def test_solve_four_bar_table_in_the_file_mode(capsys):
    th2, w2 = math.pi / 3, 1.5
    cap = run_main(["solve", "four_bar", "--set", "theta2=pi/3", "--rates", f"theta2={w2}", "--point", "C"], capsys)
    C = four_bar_C(th2)
    h = 1e-6
    vC = (four_bar_C(th2 + h) - four_bar_C(th2 - h)) / (2 * h) * w2
    nums = [l.split() for l in cap.out.splitlines() if l.strip().startswith("C ")]
    np.testing.assert_allclose([float(x) for x in nums[0][2:]], C, atol=1e-6)      # C  rocker  x y z
    np.testing.assert_allclose([float(x) for x in nums[1][1:4]], vC, atol=1e-6)    # C  vx vy vz
    assert "Loop closure: converged" in cap.out and "not singular" in cap.out
    assert re.search(r"theta2\s+theta2\s+R\s+actuated\s+1\.047198\s+rad\s+60\.0000\s+1\.500000", cap.out)


def test_solve_mode_k_is_the_kth_of_modes(capsys):
    modes = run_json(["modes", "three_rps", *RPS_SET])
    k = next(m["index"] for m in modes["modes"] if abs(m["output"]["p"][2] + 0.9434) < 1e-3)
    doc = run_json(["solve", "three_rps", *RPS_SET, "--mode", str(k)])
    assert doc["mode"] == k
    want = {c["name"]: c["q"] for c in modes["modes"][k - 1]["coordinates"]}
    for c in doc["coordinates"]:
        if c["role"] != "cut":
            assert abs(c["q"] - want[c["name"]]) < 1e-9
    assert abs(entry(doc, "bodies", "platform")["p"][2] + 0.9434) < 1e-4


# ============================================================== modes
def test_modes_of_the_three_rps(capsys):
    doc = run_json(["modes", "three_rps", "--set", "1.2", "1.0", "0.8"])
    assert doc["output"] == "platform" and doc["search"] == {"n_starts": None, "seed": 0}     # the homotopy
    assert doc["report"]["method"] == "homotopy" and doc["report"]["complete"] and doc["report"]["finite"] == 16
    assert [m["index"] for m in doc["modes"]] == list(range(1, 9))
    z = sorted(m["output"]["p"][2] for m in doc["modes"])
    np.testing.assert_allclose(z, sorted([s * v for v in RPS_MODES_Z for s in (1, -1)]), atol=1e-4)
    m = lw.mechanisms.three_rps(0.7, 1.0)                         # every mode closes the Python model's loops
    names = doc["mechanism"]["coordinates"]
    for mode in doc["modes"]:
        vals = {c["name"]: c["q"] for c in mode["coordinates"]}
        assert np.abs(lw.constraints(m, np.array([vals[n] for n in names]))).max() < 1e-9
    # the table: numbered rows, aligned
    cap = run_main(["modes", "three_rps", "--set", "1.2", "1.0", "0.8"], capsys)
    rows = [l for l in cap.out.splitlines() if re.match(r"^\s+\d\s", l)]
    assert len(rows) == 8 and len({len(r) for r in rows}) == 1
    assert "8 real assembly mode(s)" in cap.out


def test_modes_of_the_four_bar_are_both_circle_intersections(capsys):
    doc = run_json(["modes", "four_bar", "--set", "theta2=1.0"])
    assert doc["output"] == "C" and len(doc["modes"]) == 2
    C_up = four_bar_C(1.0)
    B = np.array([math.cos(1.0), math.sin(1.0), 0])
    C_down = 2 * (B + (np.array([4.0, 0, 0]) - B) * ((C_up - B) @ (np.array([4.0, 0, 0]) - B))
                  / np.linalg.norm(np.array([4.0, 0, 0]) - B) ** 2) - C_up       # the mirror across B -> D
    got = sorted((tuple(np.round(m["output"]["p"], 9)) for m in doc["modes"]), key=lambda p: p[1])
    np.testing.assert_allclose(got, sorted([C_up, C_down], key=lambda p: p[1]), atol=1e-9)


# ============================================================== mobility
@pytest.mark.parametrize("name, N, J, f, planar, gk6, rank", [
    ("four_bar", 4, 4, 4, True, 6 * (4 - 4 - 1) + 4, 1),
    ("three_rps", 8, 9, 3 + 3 + 9, False, 3, 3),
    ("stewart_gough", 14, 18, 12 + 6 + 18, False, 6, 6),
    ("planar_3r", 5, 4, 3, True, 3, 3),
])
def test_mobility_counts(capsys, name, N, J, f, planar, gk6, rank):
    doc = run_json(["mobility", name])
    m = doc["mobility"]
    assert (m["n_bodies"], m["n_joints"], m["sum_freedoms"], m["planar"]) == (N, J, f, planar)
    assert m["grubler_spatial"] == 6 * (N - J - 1) + f == gk6
    assert m["grubler_planar"] == (3 * (N - J - 1) + f if planar else None)
    assert m["rank_mobility"] == rank == m["n_actuated"]
    assert sum(d["count"] for d in m["joint_types"].values()) == J


def test_mobility_text_says_what_the_counts_mean(capsys):
    out = run_main(["mobility", "four_bar"], capsys).out
    assert "spatial (λ = 6): 6(4 − 4 − 1) + 4 = -2" in out
    assert "planar  (λ = 3): 3(4 − 4 − 1) + 4 = 1" in out
    assert "3 − 2 = 1" in out and "What the counts mean" in out and "true degrees of freedom" in out
    assert "dependent" in out                                     # the library's note on the λ = 6 count
    out = run_main(["mobility", "delta_robot", "--ascii"], capsys).out
    out.encode("ascii")
    assert "3 distance constraint(s)" in out and "6(7 - 6 - 1) + 6 - 3 = 3" in out         # the real delta


# ============================================================== symbolic
def _sympify_text(text, extra):
    import sympy as sp

    return sp.sympify(text, locals=extra)


@pytest.mark.slow
def test_symbolic_planar_3r_is_the_closed_form(capsys):
    import sympy as sp

    out = run_main(["symbolic", "planar_3r", "--ascii", "--only", "pose", "--only", "velocity"], capsys).out
    th = sp.symbols("theta1:4")
    thd = sp.symbols("thetadot1:4")
    c = {f"c{''.join(k)}": sp.cos(sum(th[int(i) - 1] for i in k)) for k in ("1", "12", "123", "2", "23", "3")}
    s = {f"s{''.join(k)}": sp.sin(sum(th[int(i) - 1] for i in k)) for k in ("1", "12", "123", "2", "23", "3")}
    names = {**c, **s, **{str(x): x for x in th + thd}}
    p_line = next(l for l in out.splitlines() if l.strip().startswith("p = "))
    p = _sympify_text(p_line.split("=", 1)[1].strip(), names)
    v_x = next(l for l in out.splitlines() if l.strip().startswith("v = x: ")).split("x:", 1)[1]
    v_y = next(l for l in out.splitlines() if l.strip().startswith("y: ")).split("y:", 1)[1]
    rng = np.random.default_rng(3)
    for _ in range(5):
        vals = rng.uniform(-2, 2, 6)
        sub = dict(zip(th + thd, vals))
        cf = planar_3r(vals[:3], vals[3:])["tool"]
        np.testing.assert_allclose([float(x.subs(sub)) for x in p], cf[0], atol=1e-12)
        np.testing.assert_allclose([float(_sympify_text(v_x, names).subs(sub)),
                                    float(_sympify_text(v_y, names).subs(sub))], cf[1][:2], atol=1e-12)
    assert "w = (0, 0, thetadot1 + thetadot2 + thetadot3)" in out
    uni = run_main(["symbolic", "planar_3r", "--only", "pose"], capsys).out
    assert "p = (c₁ + c₁₂ + c₁₂₃, s₁ + s₁₂ + s₁₂₃, 0)" in uni
    tex = run_main(["symbolic", "planar_3r", "--body", "link3", "--latex", "--only", "pose"], capsys).out
    assert "p = \\begin{pmatrix}c_{1} + c_{12}\\\\s_{1} + s_{12}\\\\0\\end{pmatrix}" in tex
    assert all(l.startswith(("%", "R = ", "p = ")) for l in tex.splitlines() if l)


@pytest.mark.slow
def test_symbolic_three_rps_ss_gives_the_lecture_eta(capsys):
    """η_ij = 3b² − 3a² + lᵢ² + lⱼ² + lᵢlⱼcᵢcⱼ − 2lᵢlⱼsᵢsⱼ − 3b lᵢcᵢ − 3b lⱼcⱼ (docs/closed-loops.md)."""
    import sympy as sp

    out = run_main(["symbolic", "three_rps_ss", "--ascii"], capsys).out
    eqs = [" ".join(block.split("\n", 1)[1].split()) for block in re.split(r"\n  Phi\d \[eta\d\]:", out)[1:]]
    assert len(eqs) == 3 and all(e.endswith(" = 0") for e in eqs)
    eqs = [e[:-len(" = 0")] for e in eqs]
    th, ls = sp.symbols("theta1:4"), sp.symbols("l1:4")
    names = {str(x): x for x in th + ls}
    a, b = 0.7, 1.0

    def eta(i, j):
        return (3 * b * b - 3 * a * a + ls[i] ** 2 + ls[j] ** 2 + ls[i] * ls[j] * sp.cos(th[i]) * sp.cos(th[j])
                - 2 * ls[i] * ls[j] * sp.sin(th[i]) * sp.sin(th[j]) - 3 * b * ls[i] * sp.cos(th[i])
                - 3 * b * ls[j] * sp.cos(th[j]))

    rng = np.random.default_rng(0)
    for text, (i, j) in zip(eqs, ((0, 1), (1, 2), (2, 0))):
        e = _sympify_text(text, names)
        for _ in range(4):
            sub = dict(zip(th + ls, rng.uniform(-2, 2, 6)))
            assert abs(float(e.subs(sub)) - float(eta(i, j).subs(sub))) < 1e-9


@pytest.mark.slow
def test_symbolic_loop_rows_name_what_they_constrain(capsys):
    out = run_main(["symbolic", "four_bar"], capsys).out
    assert "Φ₁ [phi4: x position]:" in out and "identically 0 (a dependent row)" in out
    assert "3.5cos(θ₄)" in out
    both = run_main(["symbolic", "slider_crank", "--body", "rod", "--only", "pose"], capsys).out
    assert "Loop-closure equations" in both and "Closed forms of body 'rod'" in both


# ============================================================== plot, animate
@pytest.mark.slow
def test_plot_writes_real_pictures(tmp_path, capsys):
    png = tmp_path / "rps.png"
    out = run_main(["plot", "three_rps", *RPS_SET, "-o", str(png), "--frames"], capsys).out
    assert out.strip() == f"wrote {png} (2 cut joint(s))"
    shape, ink, colours = image_stats(png)
    assert shape[0] > 300 and shape[1] > 300 and 0.01 < ink < 0.9 and colours > 10
    svg = tmp_path / "delta.svg"
    run_main(["plot", "delta_robot", "--set", "0.3", "0.3", "0.3", "-o", str(svg), "--no-labels"], capsys)
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and text.count("<path") > 20
    assert "stroke-dasharray" in text                               # the six rods, dashed
    arm = tmp_path / "arm.png"
    run_main(["plot", "ur5", "--q", "0", "-1", "1", "0", "1", "0", "-o", str(arm), "--title", "UR5"], capsys)
    assert image_stats(arm)[1] > 0.01


@pytest.mark.slow
def test_plot_in_a_subprocess_with_the_installed_script(tmp_path):
    r = subprocess_run(["plot", "four_bar", "--set", "theta2=1.0", "-o", "four_bar.png"], cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    shape, ink, colours = image_stats(tmp_path / "four_bar.png")
    assert shape[0] > 300 and 0.01 < ink < 0.9 and colours > 10


@pytest.mark.slow
def test_animate_follows_the_trajectory(tmp_path, capsys):
    from PIL import Image

    path = tmp_path / "crank.csv"
    path.write_text("t,theta2\n" + "".join(f"{0.1 * k},{0.3 * k}\n" for k in range(6)))
    gif = tmp_path / "fb.gif"
    out = run_main(["animate", "four_bar", "--trajectory", str(path), "-o", str(gif)], capsys).out
    assert "6 frames at 10 frames/s" in out
    with Image.open(gif) as im:
        assert im.n_frames == 6 and im.size[0] > 200
        im.seek(3)
        frame = np.asarray(im.convert("RGB"), dtype=float) / 255
    assert np.mean(np.any(frame < 0.95, axis=-1)) > 0.01
    arm = tmp_path / "arm.csv"
    arm.write_text("theta1,theta2,theta3\n0,0,0\n10,20,30\n20,40,60\n")
    out = run_main(["animate", "planar_3r", "--trajectory", str(arm), "--deg", "-o", str(tmp_path / "a.gif"),
                    "--fps", "2"], capsys).out
    assert "3 frames at 2 frames/s" in out


# ============================================================== sweep
@pytest.mark.slow
def test_sweep_slider_crank_history(tmp_path, capsys):
    out_csv, pic = tmp_path / "slider.csv", tmp_path / "slider.png"
    cap = run_main(["sweep", "slider_crank", "--range", "theta=0:2*pi:37", "--rates", "theta=2", "--output", "slider",
                    "--output", "rod", "-o", str(out_csv), "--plot", str(pic)], capsys)
    assert cap.err == ""                                # no progress bar: stderr is not a terminal
    with open(out_csv) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 37
    assert list(rows[0])[:3] == ["theta", "phi", "s"] and "slider.vx" in rows[0] and "rod.wz" in rows[0]
    for r in rows:
        th = float(r["theta"])
        s, ds = slider_crank(th)
        assert abs(float(r["slider.x"]) - s) < 1e-10 and abs(float(r["slider.vx"]) - 2 * ds) < 1e-9
        assert abs(float(r["rod.x"]) - math.cos(th)) < 1e-10      # the rod's origin is the crank pin
    shape, ink, _ = image_stats(pic)
    assert shape[0] > 300 and ink > 0.01


@pytest.mark.slow
def test_sweep_grid_and_the_progress_bar(tmp_path, capsys):
    out_csv = tmp_path / "ws.csv"
    run_main(["sweep", "three_rps", "--range", "l1=1.0:1.4:3", "l2=0.9:1.1:2", "--set", "l3=0.8", "-o", str(out_csv),
              "--quiet", "--plot", str(tmp_path / "ws.png")], capsys)
    with open(out_csv) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    m = lw.mechanisms.three_rps(0.7, 1.0)
    for r in rows:
        act = {k: float(r[k]) for k in ("l1", "l2", "l3")}
        sol = lw.solve(m, act, {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2, "s1": [0.0, 0.8, 0.0]})
        np.testing.assert_allclose([float(r[f"platform.{c}"]) for c in "xyz"], sol.point("platform"), atol=1e-8)
    # the bar itself (linkwork.progress): drawn only on a terminal, never when quiet
    tty = io.StringIO()
    tty.isatty = lambda: True
    with progress.bar(4, "x", stream=tty) as b:
        for _ in range(4):
            b.update()
    assert "x" in tty.getvalue() and "4/4" in tty.getvalue()
    quiet = io.StringIO()
    quiet.isatty = lambda: True
    progress.bar(4, "x", enabled=False, stream=quiet).update(2)
    assert quiet.getvalue() == ""


def test_solve_lists_the_driven_distances_as_actuated_coordinates(capsys):
    lengths = {f"l{i}": 1.0 + 0.01 * i for i in range(1, 7)}
    args = ["solve", "stewart_gough_ss", "--set", *[f"{k}={v}" for k, v in lengths.items()],
            "--rates", *[f"{k}={0.1 if k == 'l1' else 0.0}" for k in lengths]]
    doc = run_json(args)
    sol = lw.solve(lw.io.load_mechanism("stewart_gough_ss"), lengths)
    for k, v in lengths.items():
        c = coord(doc, k)
        assert c["role"] == "actuated" and c["q"] == pytest.approx(v, abs=1e-12) and c["unit"] == "m"
    assert coord(doc, "l1")["qd"] == pytest.approx(0.1) and coord(doc, "l2")["qd"] == 0.0
    np.testing.assert_allclose(coord(doc, "pz")["q"], sol.q["pz"], atol=1e-10)
    text = run_main(args, capsys).out
    assert text.splitlines()[0].startswith("stewart_gough_ss: closed loops (6 driven distance(s))")
    assert re.search(r"^\s+l6\s+B6-P6\s+P\s+actuated\s+1\.060000", text, re.M), text


@pytest.mark.parametrize("engine", [pytest.param("compiled", marks=pytest.mark.slow), "numpy"])
def test_sweep_engines_give_the_same_tree(tmp_path, capsys, engine):
    base = ["sweep", "planar_3r", "--range", "theta2=0:90:5", "theta3=-30:30:3", "--deg", "--rates", "theta1=1",
            "--output", "tool", "--quiet"]
    run_main(base + ["-o", str(tmp_path / "a.csv"), "--engine", "fast"], capsys)
    run_main(base + ["-o", str(tmp_path / "b.csv"), "--engine", engine], capsys)
    with open(tmp_path / "a.csv") as fa, open(tmp_path / "b.csv") as fb:
        ra, rb = list(csv.DictReader(fa)), list(csv.DictReader(fb))
    assert len(ra) == len(rb) == 15
    for x, y in zip(ra, rb):
        np.testing.assert_allclose([float(x[k]) for k in x], [float(y[k]) for k in x], rtol=0, atol=1e-12)


@pytest.mark.slow
def test_sweep_in_a_subprocess_tree_and_no_bar(tmp_path):
    r = subprocess_run(["sweep", "planar_3r", "--range", "theta2=0:90:4", "--deg", "--set", "theta1=90",
                        "--output", "tool", "-o", "arm.csv"], cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert r.stdout.startswith("wrote arm.csv: 4 rows")
    with open(tmp_path / "arm.csv") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        th = [float(r[f"theta{i}"]) for i in (1, 2, 3)]
        assert th[0] == pytest.approx(math.pi / 2) and th[2] == 0.0
        np.testing.assert_allclose([float(r[f"tool.{c}"]) for c in "xyz"], planar_3r(th)["tool"][0], atol=1e-12)


# ============================================================== errors
@pytest.mark.parametrize("argv, words", [
    (["analyze", "no_such_mechanism", "--q", "0"], "no_such_mechanism"),
    (["analyze", "planar_3r", "--q", "1", "2"], "expected 3 values"),
    (["analyze", "planar_3r", "--q", "theta1=0", "theta2=0", "theta4=0"], "unknown name 'theta4'"),
    (["analyze", "planar_3r", "--q", "theta1=0", "0", "0"], "not a mix"),
    (["analyze", "planar_3r", "--q", "0", "0", "foo(1)"], "cannot read 'foo(1)'"),
    (["analyze", "planar_3r", "--q", "0", "0", "0", "--body", "link9"], "no body or point frame named 'link9'"),
    (["analyze", "planar_3r"], "--q"),
    (["analyze", "planar_3r", "--q", "0", "0", "0", "--engine", "gpu"], "invalid choice: 'gpu'"),
    (["solve", "planar_3r", "--set", "0", "0", "0"], "is a tree"),
    (["solve", "three_rps", "--set", "l1=1.2", "l2=1.0"], "missing l3"),
    (["solve", "three_rps", "--set", "0.1", "0.1", "0.1"], "did not converge"),
    (["solve", "three_rps", *RPS_SET, "--mode", "9"], "8 assembly mode(s)"),
    (["solve", "three_rps", *RPS_SET, "--mode", "1", "--guess", "theta1=1"], "not both"),
    (["solve", "three_rps", *RPS_SET, "--guess", "theta9=1"], "unknown name 'theta9'"),
    (["modes", "four_bar", "--set", "theta2=1", "--body", "nowhere"], "no body, point or point frame"),
    (["plot", "four_bar", "--set", "1", "-o", "x.jpg"], ".png or .svg or .pdf"),
    (["plot", "four_bar", "--set", "1", "--q", "0", "0", "0", "-o", "x.png"], "not allowed with"),
    (["sweep", "four_bar", "--range", "theta2=0:1", "-o", "x.csv"], "START:STOP:STEPS"),
    (["sweep", "four_bar", "--range", "theta2=0:1:0", "-o", "x.csv"], "at least 1"),
    (["sweep", "four_bar", "--range", "phi3=0:1:3", "-o", "x.csv"], "unknown name 'phi3'"),
    (["symbolic", "planar_3r", "--body", "ground"], "no body named 'ground'"),
])
def test_errors_are_one_line_with_status_2(tmp_path, capsys, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    cap = capsys.readouterr()
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("linkwork: error: ") and words in lines[0], cap.err
    assert "Traceback" not in cap.err and cap.out == ""


def test_csv_errors_and_singularities(tmp_path, capsys, monkeypatch):
    from linkwork.io.mechfile import dump_mechanism

    monkeypatch.chdir(tmp_path)
    Path("bad.csv").write_text("t,theta9\n0,1\n1,2\n")
    Path("nan.csv").write_text("theta2\n0\nx\n")
    for csv_file, words in (("bad.csv", "unknown column(s) theta9"), ("nan.csv", "line 3, column theta2")):
        assert main(["animate", "four_bar", "--trajectory", csv_file, "-o", "a.gif"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, err
    # a parallelogram four-bar folded flat: a direct singularity, where the rates are not determined
    Path("para.toml").write_text(dump_mechanism(lw.mechanisms.four_bar(2.0, 1.0, 2.0, 1.0, theta2_home=1.0)))
    flat = ["solve", "para.toml", "--set", "0", "--guess", "phi3=0", "theta4=0"]
    assert main(flat + ["--rates", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("linkwork: error: cannot solve") and "direct (forward-kinematic) singularity" in err
    assert err.count("\n") == 1
    doc = run_json(flat)
    assert doc["singularity"]["direct"] and any("direct" in w for w in doc["warnings"])
    # the crank–coupler dead point of the shipped four-bar: an inverse singularity, a warning
    doc = run_json(["solve", "four_bar", "--set", "theta2=acos(0.6171875)", "--rates", "theta2=1"])
    assert doc["singularity"]["inverse"] and any("inverse singularity" in w for w in doc["warnings"])
    assert capsys.readouterr().err.count("linkwork: warning: ") == 0     # already read by run_json
    with pytest.raises(lw.SingularityError):
        main(flat + ["--rates", "1", "--debug"])


@pytest.mark.slow
def test_bad_input_in_a_subprocess(tmp_path):
    r = subprocess_run(["analyze", "planar_3r", "--q", "1", "2"], cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == ("linkwork: error: --q: expected 3 values (theta1, theta2, theta3), got 2; or name=value pairs "
                        "for some of them\n")


# ============================================================== docs/cli.md
@pytest.mark.slow
def test_docs_examples(tmp_path, capsys, monkeypatch):
    """Every example of docs/cli.md runs, and prints what the page shows."""
    monkeypatch.chdir(tmp_path)
    files, examples = doc_blocks((DOCS / "cli.md").read_text(encoding="utf-8"))
    for name, text in files.items():
        Path(name).write_text(text)
    assert len(examples) >= 18
    commands = {shlex.split(c)[1] for c, _ in examples}
    assert commands >= {"demo", "analyze", "solve", "modes", "mobility", "symbolic", "plot", "animate", "sweep"}
    for cmd, want in examples:
        argv = shlex.split(cmd)
        assert argv[0] == "linkwork"
        rc = main(argv[1:])
        cap = capsys.readouterr()
        got = (cap.out + cap.err).rstrip("\n").split("\n")
        assert rc == (2 if any(w.startswith("linkwork: error:") for w in want) else 0), (cmd, cap.err)
        assert console_matches(want, got), f"{cmd}\n--- docs/cli.md shows:\n" + "\n".join(want) + \
            "\n--- the command prints:\n" + "\n".join(got)
    for picture in ("three_rps.png", "four_bar.svg", "four_bar.gif", "slider.png", "demo.png"):
        assert Path(picture).stat().st_size > 5000, picture


def test_json_doc_example_is_a_valid_document():
    """docs/json.md's example is an abridged document: its full version is what solve writes."""
    text = (DOCS / "json.md").read_text(encoding="utf-8")
    example = json.loads(re.search(r"```json\n(.*?)\n```", text, re.S).group(1))
    assert example["schema"] == "linkwork.result" and example["schema_version"] == 1
    for key in ("frame", "coordinates", "solver", "singularity", "mode", "bodies", "points", "point_frames"):
        assert key in example and key in SCHEMA["properties"]
    for key in SCHEMA["$defs"]["units"]["required"]:
        assert key in text
