"""The ``linkwork demo`` command line, run for real (``python -m linkwork`` and the installed script).

The demo's printed numbers are checked against the planar 3R's closed forms,
computed here with ``math`` (never with linkwork): the origin of frame k is
Σⱼ₍ⱼ₌₁..ₖ₋₁₎ lⱼ (cos φⱼ, sin φⱼ) with φⱼ = θ₁ + … + θⱼ, its velocity
Σ lⱼ φ̇ⱼ (−sin φⱼ, cos φⱼ) and its acceleration Σ lⱼ [φ̈ⱼ (−sin φⱼ, cos φⱼ) − φ̇ⱼ² (cos φⱼ, sin φⱼ)];
in the frame's own coordinates the vectors are rotated by −φₖ.

The 3-RPS tables are checked against the values recorded in docs/closed-loops.md (found
there by three formulations and finite differences) and against the library's Python API
(the SS-pair form solved here).  The picture is checked to be a real image with content.
The other subcommands are tested in test_cli_commands.py.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from linkwork import __version__
from linkwork.cli import main

BODIES = ("link1", "link2", "link3", "tool")
SCRIPT = Path(sys.executable).parent / ("linkwork.exe" if os.name == "nt" else "linkwork")


def run(cmd, encoding="utf-8", cwd=None):
    env = dict(os.environ, PYTHONIOENCODING=encoding)
    return subprocess.run(cmd, capture_output=True, text=True, encoding=encoding, env=env, timeout=120, cwd=cwd)


def closed_form(lengths, theta_deg, theta_dot, theta_ddot):
    """{body: (x, y, vx, vy, ax, ay, wz, alphaz, vx_B, vy_B, ax_B, ay_B)} for the planar 3R."""
    th = [math.radians(a) for a in theta_deg]
    phi = [sum(th[:j + 1]) for j in range(3)]
    phid = [sum(theta_dot[:j + 1]) for j in range(3)]
    phidd = [sum(theta_ddot[:j + 1]) for j in range(3)]
    out = {}
    for k, body in enumerate(BODIES, start=1):          # frame k's origin: links 1..k-1 before it
        x = y = vx = vy = ax = ay = 0.0
        for j in range(k - 1):
            L, cj, sj = lengths[j], math.cos(phi[j]), math.sin(phi[j])
            x, y = x + L * cj, y + L * sj
            vx, vy = vx - L * phid[j] * sj, vy + L * phid[j] * cj
            ax += -L * phidd[j] * sj - L * phid[j] ** 2 * cj
            ay += L * phidd[j] * cj - L * phid[j] ** 2 * sj
        own = min(k, 3) - 1                              # the tool turns with link 3
        c, s = math.cos(phi[own]), math.sin(phi[own])
        out[body] = (x, y, vx, vy, ax, ay, phid[own], phidd[own],
                     c * vx + s * vy, -s * vx + c * vy, c * ax + s * ay, -s * ax + c * ay)
    return out


def parse_tables(stdout):
    """{body: numbers of its ground-frame row + numbers of its own-frame row}."""
    rows = {b: [] for b in BODIES}
    for line in stdout.splitlines():
        parts = line.split()
        if parts and parts[0] in BODIES and len(parts) > 4:
            nums = [p for p in parts[1:] if not p.startswith("{")]
            rows[parts[0]] += [float(p) for p in nums]
    return rows


def check_numbers(stdout, lengths, theta_deg, theta_dot, theta_ddot):
    rows = parse_tables(stdout)
    expected = closed_form(lengths, theta_deg, theta_dot, theta_ddot)
    for body in BODIES:
        assert len(rows[body]) == 12, (body, rows[body])
        for k, (got, want) in enumerate(zip(rows[body], expected[body])):
            assert abs(got - want) < 1.0e-6, f"{body} column {k}: printed {got}, closed form {want:.9f}"


DEFAULT_INPUTS = ((1.0, 0.8, 0.5), (30.0, 45.0, -20.0), (0.5, -0.3, 0.8), (0.1, 0.2, -0.1))

# docs/closed-loops.md, "The lecture's 3-RPS": the values to 6 decimals
RPS_DOC = {
    "theta": (1.235674, 1.348060, 0.217184),
    "centroid": (0.035464, 0.161747, 0.760308),
    "x": (0.814106, -0.231067, 0.532765),
    "z": (-0.532765, -0.662231, 0.526888),
    "theta_dot": (0.018961, 0.037354, 0.069510),
    "centroid_v": (0.002640, 0.023232, 0.099376),
    "w_space": (0.057063, -0.053803, -0.003424),
    "w_body": (0.057063, -0.053803, 0.003424),
}
SLIDE = {"theta": (1.235, 1.348, 0.217), "centroid": (0.0352, 0.1617, 0.7601)}


def rps_api():
    """The same quantities from the library's Python API (the SS-pair form, the slide's start)."""
    import linkwork as lw

    m = lw.mechanisms.three_rps_ss(0.7, 1.0)
    sol = lw.solve(m, {"l1": 1.2, "l2": 1.0, "l3": 0.8}, {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2})
    mot = sol.motion({"l1": 0.12, "l2": 0.10, "l3": 0.08})
    f = mot.frame("platform")
    return {"theta": [float(sol.q[f"theta{i}"]) for i in (1, 2, 3)], "centroid": f.p, "x": f.R[:, 0],
            "z": f.R[:, 2], "R": f.R, "theta_dot": [float(mot.qd[f"theta{i}"]) for i in (1, 2, 3)],
            "centroid_v": f.pd, "w_space": f.w_space, "w_body": f.w_body}


def _rows(out, pattern):
    """Numbers of the lines whose label matches ``pattern`` (the label is everything before the numbers)."""
    found = []
    for line in out.splitlines():
        m = re.match(r"^\s*(.*?)\s+(-?\d+\.\d+)(?:\s+(-?\d+\.?\d*))?\s*$", line)
        if m and re.search(pattern, m.group(1)):
            found.append([float(x) for x in m.groups()[1:] if x is not None])
    return found


def check_rps(out):
    """The demo's 3-RPS tables: the library's values, the slide's printed figures beside them, the note."""
    api = rps_api()
    unicode = "θ" in out
    th, thd, w = ("θ", "θ̇", "ω") if unicode else ("theta", "theta_dot", "w")
    pos = [r for r in _rows(out, rf"^{th}\d \[rad\]$")]
    assert len(pos) == 3
    for i, (ours, slide) in enumerate(pos):
        assert abs(ours - RPS_DOC["theta"][i]) < 1.5e-6 and abs(ours - api["theta"][i]) < 1e-6
        assert slide == SLIDE["theta"][i]
    cen = _rows(out, r"^centroid [xyz] \[m\]$")
    assert [c[1] for c in cen] == list(SLIDE["centroid"])
    for key, pat in (("centroid", r"^centroid [xyz] \[m\]$"), ("x", r"platform x axis"), ("z", r"platform normal"),
                     ("theta_dot", rf"^{thd}\d \[rad/s\]$"), ("centroid_v", r"^centroid v[xyz] \[m/s\]$"),
                     ("w_space", rf"^{w}[xyz] space"), ("w_body", rf"^{w}[xyz] body")):
        got = [r[0] for r in _rows(out, pat)]
        assert len(got) == 3, (key, got)
        np.testing.assert_allclose(got, RPS_DOC[key], atol=1.5e-6, err_msg=key)
        np.testing.assert_allclose(got, api[key], atol=1e-6, err_msg=key)
    # the full rotation matrix: its rows are printed with the label x, y, z and three numbers
    lines = [l.split() for l in out.splitlines() if re.match(r"^\s+[xyz]\s+-?\d+\.\d+\s+-?\d+\.\d+\s+-?\d", l)]
    np.testing.assert_allclose([[float(v) for v in l[1:]] for l in lines], api["R"], atol=1e-6)
    assert "docs/closed-loops.md" in out and "do not follow from its inputs" in out


def check_picture(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    assert img.shape[0] > 300 and img.shape[1] > 600            # two panels side by side
    rgb = img[..., :3]
    ink = np.mean(np.any(rgb < 0.95, axis=-1))
    assert 0.01 < ink < 0.9                                      # drawn, and not a solid fill
    assert len(np.unique(rgb.reshape(-1, 3).round(2), axis=0)) > 10
    red = np.mean((rgb[..., 0] > 0.6) & (rgb[..., 1] < 0.35) & (rgb[..., 2] < 0.35))
    assert red > 1e-4                                            # the dashed platform sides (tab:red)


@pytest.mark.slow
def test_python_m_linkwork_demo(tmp_path):
    t0 = time.perf_counter()
    r = run([sys.executable, "-m", "linkwork", "demo"], cwd=tmp_path)     # the default picture path
    elapsed = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert elapsed < 120, f"linkwork demo took {elapsed:.1f} s"           # a hang guard (~3 s idle; 15.6 s seen under load)
    out = r.stdout
    picture = tmp_path / "linkwork-demo.png"
    assert f"written to {picture.resolve()}" in out
    check_picture(picture)
    check_rps(out)
    # the inputs are stated
    assert "l = (1, 0.8, 0.5) m" in out and "θ = (30, 45, -20)°" in out
    assert "(0.5, -0.3, 0.8) rad/s" in out and "(0.1, 0.2, -0.1) rad/s²" in out
    # the slides' results, in their notation (lecture 8, 57:28 and 1:01:03)
    assert "¹ω₁ = (0, 0, θ̇₁)" in out
    assert "²ω₂ = (0, 0, θ̇₁ + θ̇₂)" in out
    assert "³ω₃ = (0, 0, θ̇₁ + θ̇₂ + θ̇₃)" in out
    assert "²V₂ = (l₁s₂θ̇₁, l₁c₂θ̇₁, 0)" in out
    assert "²V̇₂ = (-l₁c₂θ̇₁² + l₁s₂θ̈₁, l₁s₂θ̇₁² + l₁c₂θ̈₁, 0)" in out
    assert "(l₁s₂₃ + l₂s₃)θ̇₁ + l₂s₃θ̇₂" in out                      # ³V₃, x
    assert "⁰O₄ = (l₁c₁ + l₂c₁₂ + l₃c₁₂₃, l₁s₁ + l₂s₁₂ + l₃s₁₂₃, 0)" in out
    for label in ("¹V̇₁", "³V̇₃", "⁴V₄", "⁴V̇₄", "⁰V₄", "⁰V̇₄", "⁰ω̇₄"):
        assert label + " = " in out, label
    assert "[m/s²]" in out and "[rad/s]" in out
    check_numbers(out, *DEFAULT_INPUTS)


@pytest.mark.slow
@pytest.mark.skipif(not SCRIPT.exists(), reason=f"no installed linkwork script next to {sys.executable}")
def test_installed_script_with_chosen_inputs():
    inputs = ((0.7, 1.3, 0.4), (-10.0, 125.0, 60.0), (1.5, -0.25, 0.75), (-0.3, 0.9, 2.0))
    args = ["--lengths", *map(str, inputs[0]), "--theta", *map(str, inputs[1]),
            "--theta-dot", *map(str, inputs[2]), "--theta-ddot", *map(str, inputs[3])]
    r = run([str(SCRIPT), "demo", "--numeric-only", "--no-picture", *args])
    assert r.returncode == 0, r.stderr
    assert "θ = (-10, 125, 60)°" in r.stdout
    assert "Picture" not in r.stdout
    assert "Symbolic" not in r.stdout
    check_numbers(r.stdout, *inputs)


@pytest.mark.slow
def test_ascii_terminal_gets_ascii(tmp_path):
    pic = tmp_path / "sub dir" / "demo.svg"
    pic.parent.mkdir()
    r = run([sys.executable, "-m", "linkwork", "demo", "--picture", str(pic)], encoding="ascii", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r.stdout.encode("ascii")                                # nothing outside ASCII
    assert pic.read_text().lstrip().startswith("<?xml") and pic.stat().st_size > 20_000
    assert not (tmp_path / "linkwork-demo.png").exists()
    check_rps(r.stdout)
    assert "^2V_2 = (l1*s2*thetadot1, l1*c2*thetadot1, 0)" in r.stdout
    assert "m/s^2" in r.stdout
    check_numbers(r.stdout, *DEFAULT_INPUTS)


@pytest.mark.slow
@pytest.mark.skipif(not SCRIPT.exists(), reason=f"no installed linkwork script next to {sys.executable}")
def test_unknown_subcommand_is_one_line_exit_2():
    r = run([str(SCRIPT), "frobnicate"])
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("linkwork: error: ")
    assert "frobnicate" in lines[0] and "Traceback" not in r.stderr


# ------------------------------------------------------------------ in-process main()
@pytest.mark.parametrize("argv, words", [
    (["demo", "--theta", "nan", "0", "0"], "finite"),
    (["demo", "--no-picture", "--lengths", "1", "1", "0"], "positive"),
    (["demo", "--numeric-only", "--picture", "demo.jpg"], ".png, .svg or .pdf"),
    (["demo", "--lengths", "1", "2"], "--lengths"),
    (["demo", "--lengths", "-1", "1", "1"], "positive"),
    (["demo", "--theta", "x", "0", "0"], "invalid float"),
    ([], "no command"),
])
def test_errors_are_one_line_with_status_2(capsys, argv, words):
    assert main(argv) == 2
    cap = capsys.readouterr()
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("linkwork: error: ") and words in lines[0], cap.err
    assert "Traceback" not in cap.err


def test_debug_shows_the_traceback():
    from linkwork.errors import InputError

    with pytest.raises(InputError):
        main(["demo", "--numeric-only", "--theta", "nan", "0", "0", "--debug"])
    with pytest.raises(InputError):
        main(["--debug", "demo", "--numeric-only", "--theta", "nan", "0", "0"])


def test_version_and_help(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"linkwork {__version__}"
    assert main(["--help"]) == 0
    assert "demo" in capsys.readouterr().out


def test_demo_without_matplotlib_prints_its_tables_and_says_why_there_is_no_picture(tmp_path, monkeypatch, capsys):
    """matplotlib is the optional 'plot' extra: without it the demo still runs and names the extra."""
    import builtins

    from linkwork.cli import main as cli_main

    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name == "matplotlib" or name.startswith("matplotlib."):
            raise ImportError("No module named 'matplotlib'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_matplotlib)
    rc = cli_main(["demo", "--numeric-only", "--picture", str(tmp_path / "d.png")])
    out = capsys.readouterr().out
    assert rc == 0
    assert "No picture: linkwork's pictures need matplotlib: pip install 'linkwork[plot]'" in out
    assert "3-RPS" in out and not (tmp_path / "d.png").exists()
    rc = cli_main(["plot", "four_bar", "--set", "theta2=1.0", "-o", str(tmp_path / "f.png")])
    err = capsys.readouterr().err
    assert rc == 2 and err == "linkwork: error: linkwork's pictures need matplotlib: pip install 'linkwork[plot]'\n"
