"""Joint limits are checked where a person gives coordinates: Model.outside_limits names each coordinate
outside its limits (over a batch), and `linkwork analyze` warns (one line; in --json its warnings) while
still computing — kinematics is defined beyond the limits."""

import json

import numpy as np

import linkwork as lw
from linkwork.cli import main

PUMA = lw.mechanisms.puma560()


def test_outside_limits_against_the_model_limits_over_a_batch():
    lo, hi = PUMA.q_limits[:, 0], PUMA.q_limits[:, 1]
    assert np.all(np.isfinite(lo)) and np.all(lo < hi)
    q = np.tile((lo + hi) / 2, (4, 1))
    assert PUMA.outside_limits(q) == []
    q[1, 0], q[3, 0], q[2, 4] = hi[0] + 0.5, lo[0] - 0.25, lo[4] - 1e-9
    got = PUMA.outside_limits(q)
    assert [g[0] for g in got] == [PUMA.q_names[0], PUMA.q_names[4]]
    assert got[0][1:] == (lo[0] - 0.25, hi[0] + 0.5, lo[0], hi[0])
    assert PUMA.outside_limits(np.tile(hi, (2, 1))) == []                # the limits themselves are inside
    free = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)                         # no limits: nothing is outside
    assert free.outside_limits(np.full((3, 3), 1e6)) == []


def test_analyze_warns_and_computes(capsys):
    hi = PUMA.q_limits[0, 1]
    args = ["analyze", "puma560", "--q", repr(float(hi) + 1.0), "0", "0", "0", "0", "0"]
    assert main(args + ["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["warnings"]) == 1 and "q1 = " in doc["warnings"][0] and "outside its joint limits" in doc["warnings"][0]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "outside its joint limits" in err
    assert main(["analyze", "puma560", "--q", "0", "0", "0", "0", "0", "0"]) == 0
    assert "limits" not in capsys.readouterr().err
