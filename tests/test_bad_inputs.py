"""Inputs that used to escape as Python's own exceptions (issue 13, item 7) now raise the library's, naming
what is wrong: nesting that blew the recursion limit, text that is not Unicode, a NUL in a path, an unknown XML
encoding, actuated arrays that do not broadcast."""

import numpy as np
import pytest

import linkwork as lw
from linkwork.io import expressions as ex
from linkwork.io.mechfile import MechanismFileError, parse_mechanism
from linkwork.mechanisms.parallel import three_rps_ss


@pytest.mark.parametrize("text", ["(" * 200 + "1" + ")" * 200, "-" * 999 + "1", "sqrt(" * 80 + "1" + ")" * 80,
                                  "2^" * 100 + "1"])
def test_deep_expressions_say_how_deep(text):
    with pytest.raises(ex.ExpressionError, match="more than 64 deep"):
        ex.evaluate(text)
    assert ex.evaluate("(" * 60 + "1" + ")" * 60) == 1.0


def test_long_parameter_chains():
    chain = {f"p{i}": f"p{i + 1} + 1" for i in range(150)} | {"p150": 1.0}
    with pytest.raises(ex.ExpressionError, match="more than 64 deep"):
        ex.resolve(chain)
    short = {f"p{i}": f"p{i + 1} + 1" for i in range(30)} | {"p30": 1.0}
    assert ex.resolve(short)["p0"] == 31.0


def test_deeply_nested_mechanism_file():
    with pytest.raises(MechanismFileError, match="nested too deeply"):
        parse_mechanism("a = " + "[" * 600 + "]" * 600)


def test_urdf_text_paths_and_encodings():
    with pytest.raises(lw.ModelError, match="not Unicode text"):
        lw.parse_urdf('<robot name="r\ud800"><link name="a"/></robot>')
    with pytest.raises(lw.ModelError, match="embedded null"):
        lw.load_urdf("a\0b.urdf")
    with pytest.raises(lw.ModelError, match="the path is empty"):
        lw.load_urdf("")
    with pytest.raises(lw.ModelError, match="unknown encoding"):
        lw.parse_urdf(b'<?xml version="1.0" encoding="klingon"?><robot name="r"><link name="a"/></robot>')


def test_actuated_arrays_that_do_not_broadcast():
    with pytest.raises(lw.InputError, match="do not broadcast"):
        lw.solve(three_rps_ss(0.7, 1.0), {"l1": np.ones(3), "l2": np.ones(2), "l3": 1.0})
