"""Every place that takes a name suggests the closest known one (linkwork.errors.did_you_mean, one helper):
bodies, frames and coordinates of a model, joint types, a loop's actuated joints and guesses, sweep outputs,
the CLI's --body/--point/--q/--range, and the mechanism-file reader."""

import pytest

import linkwork as lw
from linkwork.cli import main
from linkwork.errors import did_you_mean

UR5 = lw.mechanisms.ur5()
RPS = lw.mechanisms.three_rps(0.7, 1.0)


def test_the_helper_suggests_only_close_names():
    assert did_you_mean("lnk6", UR5.names) == "; did you mean 'link6'?"
    assert did_you_mean("elbow", UR5.names) == ""
    assert did_you_mean(3, UR5.names) == ""                                 # not a name: no suggestion


@pytest.mark.parametrize("call, words", [
    (lambda: UR5.body_index("lnk6"), "no body named 'lnk6'; did you mean 'link6'?"),
    (lambda: UR5.frame("link_6"), "no frame or body named 'link_6'; did you mean 'link6'?"),
    (lambda: UR5.q_position("q_6"), "no joint coordinate named 'q_6'; did you mean 'q6'?"),
    (lambda: lw.joints.joint_type("revolut"), "unknown joint type 'revolut'; did you mean 'revolute'?"),
    (lambda: lw.solve(RPS, {"l1": 1.2, "l2": 1.0, "l33": 0.8}), "unknown joint(s) ['l33']; did you mean 'l3'?"),
    (lambda: lw.solve(RPS, {"l1": 1.2, "l2": 1.0, "l3": 0.8}, guess={"theta11": 1.0}), "did you mean 'theta1'?"),
    (lambda: lw.sweep(UR5, {"q1": (0, 1, 3), **{f"q{i}": 0.0 for i in range(2, 7)}}, outputs=["lnk6.p"],
                      progress=False), "unknown output 'lnk6.p'; did you mean 'link6'?"),
])
def test_library_lookups_suggest(call, words):
    with pytest.raises(lw.LinkworkError) as e:
        call()
    assert words in str(e.value), str(e.value)


@pytest.mark.parametrize("argv, words", [
    (["analyze", "ur5", "--q", "0", "0", "0", "0", "0", "0", "--body", "lnk6"], "did you mean 'link6'?"),
    (["analyze", "ur5", "--q", "q1=0", "q2=0", "q3=0", "q4=0", "q5=0", "qq6=0"], "did you mean 'q6'?"),
    (["sweep", "planar_3r", "--range", "theta_1=0:1:3", "-o", "x.csv", "--quiet"], "did you mean 'theta1'?"),
    (["codegen", "ur5", "--body", "link66"], "no body named 'link66'; did you mean 'link6'?"),
    (["symbolic", "ur5", "--body", "lnk6", "--quiet"], "no body named 'lnk6'; did you mean 'link6'?"),
])
def test_cli_lookups_suggest_in_one_line(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1, err
