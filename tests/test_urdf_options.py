"""URDF reading options in Python and on the command line: ``rename`` (a link named like linkwork's body 0,
'ground', that is not the root) and ``mimic`` — ``--rename OLD=NEW`` and ``--mimic independent`` on every
command that reads a file, e.g. example-robot-data's Panda (finger joint 2 mimics 1)."""

import json

import numpy as np
import pytest

import linkwork as lw
from linkwork.cli import main
from helpers import erd_robots_dir

GROUNDED = ('<robot name="r"><link name="base"/><link name="ground"/><link name="tip"/>'
            '<joint name="j" type="revolute"><parent link="base"/><child link="ground"/><origin xyz="1 0 0"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
            '<joint name="k" type="fixed"><parent link="ground"/><child link="tip"/><origin xyz="0.5 0 0"/>'
            '</joint></robot>')


def test_rename_a_link_called_ground():
    with pytest.raises(lw.ModelError, match=r"rename=\{'ground': 'ground_link'\} \(CLI: --rename"):
        lw.parse_urdf(GROUNDED)
    m = lw.parse_urdf(GROUNDED, rename={"ground": "ground_link"})
    assert m.names == ("ground", "base", "ground_link", "tip") and m.parent == (-1, 0, 1, 2)
    kin = lw.kinematics(m, [np.pi / 2])
    np.testing.assert_allclose(kin["tip"].p_WF, [1.0, 0.5, 0.0], atol=1e-15)     # 1 along x, then 0.5 turned
    for bad, words in (({"grnd": "x"}, "did you mean 'ground'"), ({"ground": "tip"}, "used twice"),
                       ({"ground": "ground"}, "not a usable body name"), ("ground", "must map")):
        with pytest.raises(lw.ModelError, match=words):
            lw.parse_urdf(GROUNDED, rename=bad)


def test_cli_rename_and_its_errors(tmp_path, capsys):
    f = tmp_path / "grounded.urdf"
    f.write_text(GROUNDED)
    assert main(["analyze", str(f), "--q", "0.5"]) == 2
    assert "--rename ground=ground_link" in capsys.readouterr().err
    assert main(["analyze", str(f), "--q", "0.5", "--rename", "ground=ground_link", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [b["name"] for b in doc["bodies"]][-2:] == ["ground_link", "tip"]
    assert main(["analyze", str(f), "--q", "0.5", "--rename", "ground"]) == 2
    err = capsys.readouterr().err
    assert "expected OLD=NEW" in err and err.count("\n") == 1


def test_cli_mimic_independent_loads_the_panda(capsys):
    path = erd_robots_dir() / "panda_description/urdf/panda.urdf"
    assert main(["analyze", str(path), "--q", "panda_joint2=0.3"]) == 2
    err = capsys.readouterr().err
    assert "mimic joints are not supported" in err and "--mimic independent" in err and err.count("\n") == 1
    assert main(["analyze", str(path), "--q", "panda_joint2=0.3", "--mimic", "independent", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    m = lw.load_urdf(path, mimic="independent")
    q = np.zeros(m.nq)
    q[m.q_position("panda_joint2")] = 0.3
    want = lw.kinematics(m, q).p_WB
    got = np.array([b["p"] for b in doc["bodies"]])
    np.testing.assert_allclose(got, want[1:], atol=1e-12)
