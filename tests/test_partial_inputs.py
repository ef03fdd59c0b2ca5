"""Coordinates and rates left out mean the same in Python and on the command line: q names left out are 0
(the home pose), rates and accelerations left out are 0 (at rest) — lw.kinematics' mappings, a loop
solution's motion() and `linkwork analyze --q name=value`; actuated *positions* of a loop are all needed."""

import json

import numpy as np
import pytest

import linkwork as lw
from linkwork.cli import main

RPS = lw.mechanisms.three_rps(0.7, 1.0)
GUESS = {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2}


def test_motion_rates_left_out_are_at_rest():
    sol = lw.solve(RPS, {"l1": 1.2, "l2": 1.0, "l3": 0.8}, guess=GUESS)
    part = sol.motion({"l1": 0.1}, {"l3": -0.2})
    full = sol.motion({"l1": 0.1, "l2": 0.0, "l3": 0.0}, {"l1": 0.0, "l2": 0.0, "l3": -0.2})
    assert part.qd.keys() == full.qd.keys() and part.qdd.keys() == full.qdd.keys()
    for k in full.qd:
        np.testing.assert_array_equal(part.qd[k], full.qd[k])
        np.testing.assert_array_equal(part.qdd[k], full.qdd[k])
    assert abs(part.qd["theta1"]) > 0                                       # it moves: l1 is driven
    with pytest.raises(lw.InputError, match="unknown joint"):
        sol.motion({"l9": 0.1})
    with pytest.raises(lw.InputError, match="missing"):
        lw.solve(RPS, {"l1": 1.2, "l2": 1.0}, guess=GUESS)                   # positions: every one


def test_cli_q_pairs_left_out_are_home(capsys):
    assert main(["analyze", "ur5", "--q", "q2=0.5", "q4=-1", "--json"]) == 0
    part = json.loads(capsys.readouterr().out)
    assert main(["analyze", "ur5", "--q", "0", "0.5", "0", "-1", "0", "0", "--json"]) == 0
    full = json.loads(capsys.readouterr().out)
    assert part["bodies"] == full["bodies"] and part["coordinates"] == full["coordinates"]
    assert main(["analyze", "ur5", "--q", "0.5"]) == 2                       # bare values: all of them
    assert "expected 6 values" in capsys.readouterr().err
