"""xacro on request (linkwork.io.xacro, docs/urdf.md): a .xacro file is refused unless asked for (its
expressions are evaluated by the xacro processor); asked for — ``load_urdf(path, xacro={...})`` or
``--xacro NAME=VALUE`` — it is expanded by xacrodoc and equals the same robot written by hand as URDF
(the reference), with <xacro:arg> values, macros, properties and arithmetic."""

from __future__ import annotations

import json

import numpy as np
import pytest

import linkwork as lw
from linkwork.cli import main
from linkwork.io.xacro import XACRO_HINT, expand_xacro

XACRO = """<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="reach" default="0.4"/>
  <xacro:property name="upper" value="0.7"/>
  <xacro:macro name="revolute" params="name parent child x rpy:='0 0 0'">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/><child link="${child}"/>
      <origin xyz="${x} 0 0" rpy="${rpy}"/><axis xyz="0 0 1"/>
      <limit lower="${-pi/2}" upper="${pi/2}" effort="1" velocity="1"/>
    </joint>
  </xacro:macro>
  <link name="base"/><link name="upper_arm"/><link name="forearm"/><link name="tool"/>
  <xacro:revolute name="shoulder" parent="base" child="upper_arm" x="0"/>
  <xacro:revolute name="elbow" parent="upper_arm" child="forearm" x="${upper}" rpy="${pi/2} 0 0"/>
  <joint name="tool_mount" type="fixed">
    <parent link="forearm"/><child link="tool"/><origin xyz="$(arg reach) 0 0"/>
  </joint>
</robot>
"""


def by_hand(reach: float) -> str:
    """The same robot written out (the reference: no macro, no expression)."""
    lim = f'<limit lower="{-np.pi / 2!r}" upper="{np.pi / 2!r}" effort="1" velocity="1"/>'
    return f"""<robot name="arm"><link name="base"/><link name="upper_arm"/><link name="forearm"/><link name="tool"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper_arm"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>{lim}</joint>
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.7 0 0" rpy="{np.pi / 2!r} 0 0"/><axis xyz="0 0 1"/>{lim}</joint>
  <joint name="tool_mount" type="fixed"><parent link="forearm"/><child link="tool"/>
    <origin xyz="{reach!r} 0 0"/></joint></robot>"""


@pytest.fixture
def xacro_file(tmp_path):
    p = tmp_path / "arm.urdf.xacro"
    p.write_text(XACRO)
    return p


def same_motion(a: lw.Model, b: lw.Model) -> None:
    assert a.names == b.names and a.q_names == b.q_names
    np.testing.assert_allclose(a.q_limits, b.q_limits, atol=1e-15)
    q, qd, qdd = (np.random.default_rng(k).uniform(-1, 1, (4, a.nq)) for k in range(3))
    ka, kb = lw.kinematics(a, q, qd, qdd), lw.kinematics(b, q, qd, qdd)
    for f in ("R_WB", "p_WB", "v_WB_W", "a_WB_W"):
        np.testing.assert_allclose(getattr(ka, f), getattr(kb, f), atol=1e-14, err_msg=f)


def test_a_xacro_file_is_refused_unless_asked_for(xacro_file):
    with pytest.raises(lw.ModelError, match=r"arm\.urdf\.xacro: xacro is a macro language .*xacro=\{\}"):
        lw.load_urdf(xacro_file)
    with pytest.raises(lw.ModelError, match="this is a xacro file, not URDF: .*--xacro"):
        lw.parse_urdf(XACRO)


@pytest.mark.parametrize("args, reach", [({}, 0.4), ({"reach": "0.25"}, 0.25), ({"reach": 0.5}, 0.5)])
def test_expanded_xacro_is_the_robot_written_by_hand(xacro_file, args, reach):
    same_motion(lw.load_urdf(xacro_file, xacro=args), lw.parse_urdf(by_hand(reach)))


def test_xacro_errors_are_one_line_naming_the_file(tmp_path, xacro_file):
    bad = tmp_path / "bad.urdf.xacro"
    bad.write_text(XACRO.replace("${upper}", "${upperr}"))
    with pytest.raises(lw.ModelError, match=r"bad\.urdf\.xacro: xacro could not expand the file: .*upperr") as e:
        lw.load_urdf(bad, xacro={})
    assert "\n" not in str(e.value)
    with pytest.raises(lw.ModelError, match="no such file"):
        lw.load_urdf(tmp_path / "none.urdf.xacro", xacro={})
    for args in (["reach"], {"reach": True}, {"": "1"}):
        with pytest.raises(lw.ModelError, match="xacro argument|must map"):
            expand_xacro(xacro_file, args)


def test_a_missing_extra_names_it(xacro_file, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "xacrodoc", None)
    with pytest.raises(ImportError, match=r"linkwork\[xacro\]"):
        lw.load_urdf(xacro_file, xacro={})
    assert "xacrodoc" in XACRO_HINT


def test_cli_xacro_with_arguments(xacro_file, capsys):
    argv = ["analyze", str(xacro_file), "--q", "0.3", "0.2", "--body", "tool", "--json"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--xacro" in err and err.count("\n") == 1
    assert main(argv + ["--xacro", "reach=0.25"]) == 0
    doc = json.loads(capsys.readouterr().out)
    want = lw.kinematics(lw.parse_urdf(by_hand(0.25)), [0.3, 0.2])
    np.testing.assert_allclose(doc["bodies"][0]["p"], want.p_WB[-1], atol=1e-12)
    assert doc["mechanism"]["name"] == "arm"
    assert main(argv + ["--xacro", "reach"]) == 2
    assert "expected NAME=VALUE" in capsys.readouterr().err
    assert main(["analyze", "four_bar", "--q", "0", "0", "0", "--xacro"]) == 2
    assert "not one" in capsys.readouterr().err
