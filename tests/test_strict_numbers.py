"""Numbers in files and on the command line are ASCII decimal literals (issue 13, item 8): Python's float()
also reads "1_0" as 10, Arabic-Indic "١" and full-width "１" digits as numbers — Pinocchio rejects all of these —
and URDF's <axis/> without xyz silently became the x axis."""

import pytest

import linkwork as lw
from linkwork.cli import main
from linkwork.io.expressions import ExpressionError, decimal, evaluate

URDF = """<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="{xyz}"/>{axis}
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""


@pytest.mark.parametrize("text", ["1_0", "١", "１", "1.0.0", "", "0x10", "1e", "--1"])
def test_non_decimal_text_is_not_a_number(text):
    with pytest.raises(ValueError):
        decimal(text)


@pytest.mark.parametrize("text, value", [("1", 1.0), ("-.5", -0.5), ("+2.", 2.0), (" 1e-3 ", 1e-3), ("7E2", 700.0)])
def test_decimal_literals(text, value):
    assert decimal(text) == value


@pytest.mark.parametrize("xyz", ["1_0 0 0", "١ 0 0", "0 １ 0"])
def test_urdf_numbers_are_strict(xyz):
    with pytest.raises(lw.ModelError, match="must be 3 numbers"):
        lw.parse_urdf(URDF.format(xyz=xyz, axis='<axis xyz="0 0 1"/>'))
    m = lw.parse_urdf(URDF.format(xyz="1 0 0", axis='<axis xyz="0 0 1"/>'))
    assert m.axis[-1].tolist() == [0.0, 0.0, 1.0]


def test_urdf_axis_without_xyz_is_an_error_naming_the_element():
    with pytest.raises(lw.ModelError, match="<axis> needs its xyz"):
        lw.parse_urdf(URDF.format(xyz="0 0 0", axis="<axis/>"))
    assert lw.parse_urdf(URDF.format(xyz="0 0 0", axis="")).axis[-1].tolist() == [1.0, 0.0, 0.0]  # no <axis>: x


@pytest.mark.parametrize("text", ["١+1", "１", "1_0*2"])
def test_expressions_read_ascii_digits_only(text):
    with pytest.raises(ExpressionError):
        evaluate(text)
    assert evaluate("2*pi/4") == pytest.approx(1.5707963267948966)


@pytest.mark.parametrize("value", ["١", "１", "1_0"])
def test_cli_values_are_strict(value, capsys):
    assert main(["solve", "four_bar", "--set", f"theta2={value}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "theta2" in err[0]
    assert main(["demo", "--numeric-only", "--theta", value, "0", "0"]) == 2
