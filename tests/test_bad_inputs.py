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


def test_damaged_sweep_manifests_and_an_out_dir_that_is_a_file(tmp_path):
    import json

    from linkwork.sweep import load_sweep
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(lw.InputError, match="cannot be read as a sweep manifest"):
        load_sweep(tmp_path)
    (tmp_path / "manifest.json").write_text(json.dumps({"format": "linkwork.sweep", "complete": True}))
    with pytest.raises(lw.InputError, match="incomplete or damaged"):
        load_sweep(tmp_path)
    (tmp_path / "manifest.json").write_text("[1, 2]")
    with pytest.raises(lw.InputError, match="not a JSON object"):
        load_sweep(tmp_path)
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(lw.InputError, match="is a file"):
        lw.sweep(lw.mechanisms.ur5(), np.zeros((3, 6)), out_dir=f, progress=False)


@pytest.mark.parametrize("extra, words", [([], "not a UTF-8 text CSV"), (["--fps", "1e-300"], "--fps must be between")])
def test_binary_trajectories_and_absurd_frame_rates(tmp_path, capsys, extra, words):
    from linkwork.cli import main
    csv = tmp_path / "t.csv"
    if extra:
        csv.write_text("theta1,theta2,theta3\n0,0,0\n0.1,0,0\n")
    else:
        csv.write_bytes(b"\xff\xfe\x00\x01garbage")
    assert main(["animate", "planar_3r", "--trajectory", str(csv), "-o", str(tmp_path / "a.gif"), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
