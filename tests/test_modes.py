"""Assembly modes as physical configurations, with a report of how they were found (issue 10, item 3).

References independent of the code under test: the four-bar's two circle intersections (closed form),
the lecture's 3-RPS (16 complex solutions, 8 real: docs/closed-loops.md's centroid heights), and the
Stewart–Gough platform's two models (the 6-UPS joint graph and the SS distance form) that must agree
on the platform's poses; every JSON document is checked against the schema.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

import linkwork as lw
from linkwork.cli import main
from linkwork.errors import InputError
from linkwork.loops.solver import AssemblyModes, ModesReport, distinct_modes, output_frame
from helpers import four_bar_pin
from linkwork.mechanisms.parallel import four_bar, stewart_gough, stewart_gough_ss, three_rps_ss

RPS_MODES_Z = (0.7603, 0.9434, 0.6058, 0.4975)     # docs/closed-loops.md: centroid z of the 8 modes, ±
SCHEMA = lw.report.schema()
_JSON_TYPES = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None), "integer": int,
               "number": (int, float)}

RPS_SET = ["--set", "1.2", "1.0", "0.8"]
ANG_B = np.deg2rad([0, 10, 120, 130, 240, 250])
ANG_P = np.deg2rad([-20, 40, 100, 160, 220, 280])
BASE = np.stack([np.cos(ANG_B), np.sin(ANG_B), 0 * ANG_B], 1)
PLAT = 0.6 * np.stack([np.cos(ANG_P), np.sin(ANG_P), 0 * ANG_P], 1)
ALL = re.compile(r"\ball\b", re.IGNORECASE)


def _sg_lengths(p=(0.05, -0.03, 1.0)):
    """l_i = |p + P_i − B_i| for a level platform at p (inverse kinematics, closed form)."""
    return {f"l{i + 1}": float(np.linalg.norm(np.asarray(p) + PLAT[i] - BASE[i])) for i in range(6)}


def _rocker_angles(theta2, d=4.0):
    """Both θ₄ of the four-bar: the angles of C − D for the two circle intersections (helpers.four_bar_pin)."""
    return sorted(math.atan2(*(four_bar_pin(theta2, s)[:2] - (d, 0.0))[::-1]) for s in (1, -1))


def _keys_fit(x: dict, schema: dict) -> None:
    """x has the schema object's required keys, no others; typed values of the listed types/enums."""
    props = schema["properties"]
    assert set(schema.get("required", ())) <= set(x) and set(x) <= set(props), set(x) ^ set(props)
    for k, v in x.items():
        if "enum" in props[k]:
            assert v in props[k]["enum"], (k, v)
        if "type" in props[k]:
            types = props[k]["type"] if isinstance(props[k]["type"], list) else [props[k]["type"]]
            assert any(isinstance(v, _JSON_TYPES[t]) and not (t == "integer" and isinstance(v, bool))
                       for t in types if t in _JSON_TYPES), (k, v, types)


def valid(doc: dict) -> dict:
    """The modes document's new parts against result.schema.json (the full validator: test_cli_commands)."""
    assert set(doc) <= set(SCHEMA["properties"]) and doc["command"] == "modes"
    _keys_fit(doc["report"], SCHEMA["$defs"]["modes_report"])
    for m in doc["modes"]:
        _keys_fit(m, SCHEMA["$defs"]["mode"])
    return doc


def _run(argv, capsys):
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return cap.out


def _platform_poses(modes):
    return sorted(tuple(np.round(np.concatenate([s.pose("platform")[1], s.pose("platform")[0].ravel()]), 6))
                  for s in modes)


# ------------------------------------------------------------------ the library
def test_the_output_frame_is_the_mechanisms_output_else_its_platform():
    assert output_frame(four_bar(4.0, 1.0, 3.0, 3.5).compile()) == "rocker"
    assert output_frame(four_bar(4.0, 1.0, 3.0, 3.5, output="coupler").compile()) == "coupler"
    assert output_frame(stewart_gough(BASE, PLAT).compile()) == "platform"
    assert output_frame(three_rps_ss(0.7, 1.0).compile()) == "platform"          # a point frame


def test_universal_joint_flips_count_once():
    """The 6-UPS joint graph and the SS form: the same platform poses; the joint graph's
    configuration variants (U-joint flips) are at least as many."""
    L = _sg_lengths()
    ug = lw.assembly_modes(stewart_gough(BASE, PLAT), L, n_starts=100, seed=0)
    ss = lw.assembly_modes(stewart_gough_ss(BASE, PLAT), L, n_starts=100, seed=0)
    assert isinstance(ug, AssemblyModes) and len(ug) == len(ss) >= 2
    assert np.allclose(_platform_poses(ug), _platform_poses(ss), atol=2e-6)
    assert any(np.allclose(s.pose("platform")[1], [0.05, -0.03, 1.0], atol=1e-9) for s in ug)   # the given pose
    variants = lw.assembly_modes(stewart_gough(BASE, PLAT), L, n_starts=100, seed=0, distinct="configuration")
    assert len(variants) >= len(ug) and len(variants) > len(ug)                    # flips do occur here
    assert variants.modes_report.distinct == "configuration" and variants.modes_report.output is None
    poses = {tuple(np.round(s.pose("platform")[1], 5)) for s in variants}
    assert len(poses) == len(ug)                                                   # the variants: the same poses


def test_distinct_modes_is_scale_relative():
    m_m, m_mm = four_bar(4.0, 1.0, 3.0, 3.5), four_bar(4000.0, 1000.0, 3000.0, 3500.0)
    a = lw.assembly_modes(m_m, {"theta2": 0.9}, n_starts=40)
    b = lw.assembly_modes(m_mm, {"theta2": 0.9}, n_starts=40)
    assert len(a) == len(b) == 2
    got = sorted(float(s.q["theta4"]) for s in b)
    np.testing.assert_allclose(got, _rocker_angles(0.9), atol=1e-9)
    q = np.stack([s.q_tree for s in b])
    assert distinct_modes(b[0].model, np.concatenate([q, q + 1e-9]), "rocker") == [0, 1]     # 1e-9 rad: one mode
    assert distinct_modes(b[0].model, np.concatenate([q, q + 1e-4]), "rocker") == [0, 1, 2, 3]


def test_the_multistart_report_is_never_complete():
    modes = lw.assembly_modes(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": 0.9}, n_starts=40, seed=3)
    rep = modes.modes_report
    assert isinstance(rep, ModesReport) and rep.method == "multistart" and rep.complete is False
    assert (rep.n_starts, rep.seed, rep.modes) == (40, 3, 2) and 1 <= rep.converged <= 40
    assert rep.paths is None and rep.mode_certified is None
    assert "may be incomplete" in rep.summary() and not ALL.search(rep.summary())
    assert not hasattr(modes, "report")                       # tests/test_polynomial.py: multistart has no .report


@pytest.mark.slow
def test_the_homotopy_report_of_the_3rps():
    modes = lw.assembly_modes(three_rps_ss(0.7, 1.0), {"l1": 1.2, "l2": 1.0, "l3": 0.8}, method="homotopy")
    rep = modes.modes_report
    assert (rep.method, rep.complete, rep.finite, rep.real, rep.modes, rep.failed) == ("homotopy", True, 16, 8, 8, 0)
    assert rep.paths == rep.finite_paths + rep.extraneous + rep.at_infinity + rep.failed
    assert rep.mode_certified == (True,) * 8 and rep.certified == 8
    z = sorted(float(s.pose("platform")[1][2]) for s in modes)
    np.testing.assert_allclose(z, sorted(s * v for v in RPS_MODES_Z for s in (1, -1)), atol=1e-4)
    assert modes.report["modes"] == 8 and modes.report["complete"]                # the homotopy's dict is kept
    assert rep.as_dict()["start"] == modes.report.get("start") and rep.as_dict()["mode_certified"] == [True] * 8
    with pytest.raises(InputError, match="distinct"):
        lw.assembly_modes(three_rps_ss(0.7, 1.0), {"l1": 1.2, "l2": 1.0, "l3": 0.8}, distinct="bodies")


# ------------------------------------------------------------------ the command line
def test_modes_command_four_bar_homotopy(capsys):
    doc = valid(json.loads(_run(["modes", "four_bar", "--set", "theta2=1.0", "--method", "homotopy", "--json"],
                                capsys)))
    rep = doc["report"]
    assert (rep["method"], rep["complete"], rep["paths"], rep["real"], rep["modes"]) == ("homotopy", True, 4, 2, 2)
    assert [m["certified"] for m in doc["modes"]] == [True, True]
    got = sorted(next(c["q"] for c in m["coordinates"] if c["name"] == "theta4") for m in doc["modes"])
    np.testing.assert_allclose(got, _rocker_angles(1.0), atol=1e-9)
    text = _run(["modes", "four_bar", "--set", "theta2=1.0", "--method", "homotopy"], capsys)
    assert re.search(r"paths tracked\s+4\n", text) and re.search(r"complete\s+yes\n", text)
    assert re.search(r"certified \(α-test\)\s+2 of 2\n", text)


@pytest.mark.slow
def test_modes_command_three_rps_ss_homotopy(capsys):
    args = ["modes", "three_rps_ss", *RPS_SET, "--method", "homotopy"]
    doc = valid(json.loads(_run(args + ["--json"], capsys)))
    rep = doc["report"]
    assert (rep["finite"], rep["real"], rep["complete"], rep["mode_certified"]) == (16, 8, True, [True] * 8)
    assert rep["output"] == "platform" and rep["distinct"] == "output" and len(doc["modes"]) == 8
    z = sorted(m["output"]["p"][2] for m in doc["modes"])
    np.testing.assert_allclose(z, sorted(s * v for v in RPS_MODES_Z for s in (1, -1)), atol=1e-4)
    text = _run(args, capsys)
    for label, value in [("complex solutions found", "16"), ("real", "8"), ("paths tracked", "64"),
                         ("at infinity", "48"), ("singular", "0"), ("failed", "0"), ("complete", "yes"),
                         ("certified \\(α-test\\)", "8 of 8")]:
        assert re.search(rf"^  {label}\s+{value}$", text, re.MULTILINE), label
    rows = [l for l in text.splitlines() if re.match(r"^\s+\d\s", l)]
    assert len(rows) == 8 and all(l.endswith("yes") for l in rows)


def test_modes_command_multistart_says_it_may_be_incomplete(capsys):
    args = ["modes", "three_rps", *RPS_SET, "--starts", "120"]
    text = _run(args, capsys)
    assert "multistart: 120 starts, 8 distinct modes — may be incomplete" in text
    assert not ALL.search(text) and "complete" not in text.replace("incomplete", "")
    doc = valid(json.loads(_run(args + ["--json"], capsys)))
    rep = doc["report"]
    assert (rep["method"], rep["complete"], rep["n_starts"], rep["modes"]) == ("multistart", False, 120, 8)
    assert rep["paths"] is None and all(m["certified"] is None for m in doc["modes"])
    assert doc["search"] == {"n_starts": 120, "seed": 0}


def test_modes_command_lists_configuration_variants(capsys):
    doc = valid(json.loads(_run(["modes", "four_bar", "--set", "theta2=1.0", "--distinct", "configuration",
                                 "--json"], capsys)))
    assert doc["report"]["distinct"] == "configuration" and len(doc["modes"]) == 2    # a 4-bar has no doubles
