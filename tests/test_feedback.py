"""No wait without feedback (issue 11, item 3): a linear symbolic printer, the CSE route of
``linkwork symbolic``, ``linkwork codegen``, the progress bar, the fast CSV sweep.

The project has no timed asserts: the seconds are measured and printed (``pytest -s``), and
a generous alarm (:func:`hang_guard`) only stops a run that hangs (the old printer took
~11 minutes for the PUMA's raw forms).
"""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import io
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import sympy as sp
from sympy.printing.pretty.pretty_symbology import pretty_use_unicode
from sympy.printing.str import StrPrinter

import linkwork as lw
from linkwork import plot, progress, report, symbolic
from linkwork.cli import main
from linkwork.cli.commands_symbolic import AUTO_CSE_OPS, choose_method
from linkwork.kinematics import kinematics

HANG_S = 300


@contextlib.contextmanager
def hang_guard(seconds: int = HANG_S):
    """Fail (not hang) if the block runs longer than ``seconds`` — a guard, not a timing."""
    def boom(*_):
        raise AssertionError(f"still running after {seconds} s: the printer is not linear")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run_main(argv, capsys, code=0):
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == code, cap.err
    return cap


class OldPrinter(symbolic._TextPrinter):
    """The printer as it was: every ``_print`` recomputed (no memo) — the reference for exact text."""

    def _print(self, expr, **kwargs):
        return StrPrinter._print(self, expr, **kwargs)


def old_text(e, unicode: bool) -> str:
    prev = pretty_use_unicode(True)
    try:
        return OldPrinter(unicode).doprint(e)
    finally:
        pretty_use_unicode(prev)


def puma():
    from linkwork.cli.loaded import load

    tree = load("puma560").tree
    q, qd, qdd = symbolic.joint_symbols(tree)
    return tree, (q, qd, qdd), kinematics(tree, q, qd, qdd)


# ------------------------------------------------------------------------------------ the printer
@pytest.mark.slow
@pytest.mark.parametrize("unicode", [True, False])
def test_memoised_printer_prints_what_the_old_one_printed(unicode):
    """Exact text equality with the unmemoised printer on small and mid-size raw and compacted forms."""
    from linkwork.cli.loaded import load

    for name in ("planar_3r", "scara"):
        tree = load(name).tree
        q, qd, qdd = symbolic.joint_symbols(tree)
        kin = kinematics(tree, q, qd, qdd)
        b = len(tree.names) - 1
        for arr in (kin.R_WB[b], kin.p_WB[b], kin.v_WB_W[b], kin.a_WB_W[b], kin.alpha_WB_B[b]):
            for e in symbolic.tidy(arr).flat:
                assert symbolic.to_text(e, unicode) == old_text(e, unicode)
            for e in symbolic.compact(arr, q).flat:
                assert symbolic.to_text(e, unicode) == old_text(e, unicode)
    # a mid-size raw form: the PUMA's wrist-centre orientation (3 joints), where the old printer is still quick
    tree, (q, qd, qdd), kin = puma()
    for e in symbolic.tidy(kin.R_WB[3]).flat:
        assert symbolic.to_text(e, unicode) == old_text(e, unicode)


@pytest.mark.slow
def test_puma_raw_forms_print_fast_and_mean_the_expression():
    """The PUMA's raw tip acceleration printed (it took minutes); the ASCII text read back by SymPy is
    the same function as the expression (an independent reference: SymPy's parser and evaluation)."""
    tree, (q, qd, qdd), kin = puma()
    arr = symbolic.tidy(kin.a_WB_W[-1])
    with hang_guard():
        t0 = time.perf_counter()
        text = [symbolic.to_text(e, unicode=False) for e in arr.flat]
        uni = symbolic.to_text(arr)
        dt = time.perf_counter() - t0
    print(f"\nPUMA raw a_WB_W printed in {dt:.2f} s ({sum(map(len, text))} characters)")
    assert uni.startswith("(") and len(uni) > 10_000
    names = {str(s): s for s in (*q, *qd, *qdd)}
    rng = np.random.default_rng(11)
    for t, e in zip(text, arr.flat):
        back = sp.sympify(t, locals=names)                     # our own output, in a test
        assert back.free_symbols <= set(names.values())
        for _ in range(2):
            sub = dict(zip((*q, *qd, *qdd), rng.uniform(-1.5, 1.5, 18)))
            want = float(e.xreplace(sub))
            assert abs(float(back.xreplace(sub)) - want) <= 1e-12 * (1 + abs(want))
    # and it is the numeric kinematics
    x = rng.uniform(-1.5, 1.5, 18)
    num = lw.kinematics(tree, x[:6], x[6:12], x[12:]).a_WB_W[-1]
    sub = dict(zip((*q, *qd, *qdd), x))
    got = [float(sp.sympify(t, locals=names).xreplace(sub)) for t in text]
    np.testing.assert_allclose(got, num, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_cli_symbolic_puma_raw_and_default(capsys):
    with hang_guard():
        t0 = time.perf_counter()
        raw = run_main(["symbolic", "puma560", "--simplify", "none", "--ascii"], capsys).out
        t1 = time.perf_counter()
        pose = run_main(["symbolic", "puma560", "--only", "pose", "--ascii"], capsys).out
        t2 = time.perf_counter()
    print(f"\nlinkwork symbolic puma560 --simplify none: {t1 - t0:.1f} s; --only pose (auto = cse): {t2 - t1:.1f} s")
    assert "origin acceleration a in the ground frame" in raw and "straight-line program" not in raw
    assert "as a straight-line program" in pose and "s12 = sin" not in pose
    check_cse_pose(pose)


def check_cse_pose(text: str):
    """Evaluate the printed program and R, p numerically; compare with lw.kinematics."""
    from linkwork.cli.loaded import load

    tree = load("puma560").tree
    rng = np.random.default_rng(5)
    x = rng.uniform(-2, 2, 6)
    env = {f"q{i + 1}": sp.Float(v) for i, v in enumerate(x)}
    lines = text.splitlines()
    k = lines.index("orientation R (columns: the body's axes in the ground frame)")
    for line in lines[:k]:
        if line.startswith("  ") and " = " in line and "straight-line program" not in line:
            name, rhs = (s.strip() for s in line.split(" = ", 1))
            env[name] = sp.sympify(rhs, locals=env).evalf(20)
    rows = []
    for line in lines[k + 1:k + 4]:
        cells = line.split("[", 1)[1].rsplit("]", 1)[0].strip()
        rows.append([float(sp.sympify(c, locals=env)) for c in cells.split("   ")])
    kin = lw.kinematics(tree, x)
    np.testing.assert_allclose(rows, kin.R_WB[-1], atol=1e-12)
    p = []
    j = lines.index("origin p in the ground frame [m]")
    for line, axis in zip(lines[j + 1:j + 4], "xyz"):
        p.append(float(sp.sympify(line.split(f"{axis}:", 1)[1], locals=env)))
    np.testing.assert_allclose(p, kin.p_WB[-1], atol=1e-12)


def test_auto_keeps_fourier_for_small_bodies_and_takes_cse_for_arms():
    from linkwork.cli.loaded import load

    for name, want in (("planar_3r", "fourier"), ("scara", "fourier"), ("puma560", "cse")):
        tree = load(name).tree
        q, _, _ = symbolic.joint_symbols(tree)
        kin = kinematics(tree, q)
        assert choose_method("auto", kin, len(tree.names) - 1) == want, (name, AUTO_CSE_OPS)
    assert choose_method("none", None, 0) == "none"


def test_cli_symbolic_cse_on_the_3r_is_the_closed_form(capsys):
    out = run_main(["symbolic", "planar_3r", "--simplify", "cse", "--only", "pose", "--ascii"], capsys).out
    assert "straight-line program" in out and "s1 = sin(theta1)" in out
    tex = run_main(["symbolic", "planar_3r", "--simplify", "cse", "--only", "pose", "--latex"], capsys).out
    assert "\\begin{aligned}" in tex and "s_{1} &= \\sin{\\left(\\theta_{1} \\right)}" in tex


# ------------------------------------------------------------------------------------ codegen CLI
@pytest.mark.slow
def test_codegen_numpy_source_reproduces_the_kinematics(tmp_path, capsys):
    from linkwork.cli.loaded import load

    tree = load("puma560").tree
    path = tmp_path / "puma_kin.py"
    out = run_main(["codegen", "puma560", "--what", "pose", "--what", "velocity", "--what", "jacobian",
                    "-o", str(path)], capsys).out
    assert out.startswith(f"wrote {path}: numpy kinematics(q, qd) -> R, p, w, v, J of 'link6'")
    spec = importlib.util.spec_from_file_location("puma_kin", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rng = np.random.default_rng(2)
    x, xd = rng.uniform(-2, 2, (2, 4, 6))
    R, p, w, v, J = mod.kinematics(x, xd)
    kin = lw.kinematics(tree, x, xd)
    np.testing.assert_allclose(R, kin.R_WB[:, -1], atol=1e-12)
    np.testing.assert_allclose(p, kin.p_WB[:, -1], atol=1e-12)
    np.testing.assert_allclose(w, kin.w_WB_W[:, -1], atol=1e-12)
    np.testing.assert_allclose(v, kin.v_WB_W[:, -1], atol=1e-12)
    np.testing.assert_allclose(J, lw.jacobian(tree, x), atol=1e-12)
    # stdout when no -o; the body frame is the library's frame_kinematics
    src = run_main(["codegen", "planar_3r", "--what", "velocity", "--frame", "body", "--name", "f3r"], capsys).out
    ns = {}
    exec(compile(src, "<codegen cli>", "exec"), ns)                # the test runs the text we generated
    w3, v3 = ns["f3r"](x[0, :3], xd[0, :3])
    kin3 = lw.kinematics(load("planar_3r").tree, x[0, :3], xd[0, :3])
    np.testing.assert_allclose(v3, kin3.v_WB_B[-1], atol=1e-12)
    np.testing.assert_allclose(w3, kin3.w_WB_B[-1], atol=1e-12)


@pytest.mark.slow
def test_codegen_c_compiles_and_runs(tmp_path, capsys):
    """Generated C compiles with the system compiler (gcc on Debian: required, never skipped) and runs."""
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc is not None, "a C compiler (cc/gcc) is required for this test: apt-get install gcc"
    from linkwork.cli.loaded import load

    src = tmp_path / "puma.c"
    run_main(["codegen", "puma560", "--lang", "c", "--what", "pose", "--what", "acceleration", "-o", str(src)],
             capsys)
    subprocess.run([cc, "-std=c99", "-Wall", "-Werror", "-c", str(src), "-o", str(tmp_path / "puma.o")],
                   check=True)
    main_c = tmp_path / "main.c"
    main_c.write_text("#include <stdio.h>\n"
                      "void kinematics(const double *q, const double *qd, const double *qdd, double *out);\n"
                      "int main(void) { double q[6], qd[6], qdd[6], out[18];\n"
                      "  for (int i = 0; i < 6; ++i) scanf(\"%lf\", q + i);\n"
                      "  for (int i = 0; i < 6; ++i) scanf(\"%lf\", qd + i);\n"
                      "  for (int i = 0; i < 6; ++i) scanf(\"%lf\", qdd + i);\n"
                      "  kinematics(q, qd, qdd, out);\n"
                      "  for (int i = 0; i < 18; ++i) printf(\"%.17g\\n\", out[i]); return 0; }\n")
    exe = tmp_path / "puma"
    subprocess.run([cc, "-std=c99", str(main_c), str(tmp_path / "puma.o"), "-lm", "-o", str(exe)], check=True)
    x = np.random.default_rng(4).uniform(-2, 2, 18)
    res = subprocess.run([str(exe)], input=" ".join(repr(float(v)) for v in x), capture_output=True, text=True,
                         check=True)
    got = np.array(res.stdout.split(), dtype=float)
    kin = lw.kinematics(load("puma560").tree, x[:6], x[6:12], x[12:])
    pk = lw.point_kinematics(kin, len(kin.model.names) - 1, np.zeros(3))
    np.testing.assert_allclose(got[:9], kin.R_WB[-1].ravel(), atol=1e-12)
    np.testing.assert_allclose(got[9:12], kin.p_WB[-1], atol=1e-12)
    np.testing.assert_allclose(got[12:15], kin.alpha_WB_W[-1], atol=1e-11)
    np.testing.assert_allclose(got[15:18], pk.a, atol=1e-11)


def test_codegen_refuses_bad_arguments(tmp_path, capsys):
    err = run_main(["codegen", "planar_3r", "--body", "nope"], capsys, code=2).err
    assert "no body named 'nope'" in err
    err = run_main(["codegen", "planar_3r", "--lang", "c", "-o", str(tmp_path / "x.py")], capsys, code=2).err
    assert "must end in .c" in err
    err = run_main(["codegen", "planar_3r", "--name", "not a name"], capsys, code=2).err
    assert "not an identifier" in err


# ------------------------------------------------------------------------------------ progress bars
class FakeTTY(io.StringIO):
    def isatty(self):
        return True


def test_bar_draws_rate_and_eta_on_a_terminal_only():
    tty = FakeTTY()
    with progress.bar(50, "work", stream=tty, unit="sample") as b:
        for _ in range(5):
            b.update(10)
    text = tty.getvalue()
    assert b.shown and "work" in text and "50/50" in text and "sample/s" in text and "<" in text   # rate, ETA
    pipe = io.StringIO()
    b2 = progress.bar(50, "work", stream=pipe)
    b2.update(50)
    b2.close()
    assert pipe.getvalue() == "" and not b2.shown and b2.done == 50
    quiet = FakeTTY()
    progress.bar(5, "q", stream=quiet, enabled=False).update(5)
    assert quiet.getvalue() == ""
    assert list(progress.track([1, 2, 3], "t", stream=FakeTTY())) == [1, 2, 3]
    assert not progress.is_terminal(object())


def test_ticking_bar_redraws_during_one_long_call():
    tty = FakeTTY()
    with progress.bar(None, "waiting", stream=tty, tick=True) as b:
        b.set("homotopy")
        time.sleep(1.2)
    assert tty.getvalue().count("waiting") >= 2 and "homotopy" in tty.getvalue()


def test_cli_bars_appear_on_a_fake_terminal_and_never_in_captured_output(monkeypatch, capsys, tmp_path):
    args = ["sweep", "planar_3r", "--range", "theta1=0:1:40", "--set", "theta2=0", "theta3=0",
            "-o", str(tmp_path / "s.csv")]
    cap = run_main(args, capsys)                                 # captured: no terminal, no bar
    assert "it/s" not in cap.err and "sample/s" not in cap.err and "%|" not in cap.err
    fake = FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake)
    assert main(args) == 0
    assert "linkwork sweep" in fake.getvalue() and "40/40" in fake.getvalue()
    fake2 = FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake2)
    assert main(args + ["--quiet"]) == 0
    assert fake2.getvalue() == ""
    fake3 = FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake3)
    assert main(["symbolic", "planar_3r", "--only", "pose"]) == 0
    assert "symbolic tool" in fake3.getvalue() and "step" in fake3.getvalue()
    fake4 = FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake4)
    assert main(["codegen", "planar_3r", "--what", "pose", "--quiet"]) == 0
    assert fake4.getvalue() == ""


def test_library_sweep_bar_is_the_progress_bar(monkeypatch):
    fake = FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake)
    lw.sweep(lw.mechanisms.planar_3r(1, 1, 1), np.zeros((30, 3)), outputs=["tool.p"], chunk=10, progress=True)
    assert "linkwork.sweep" in fake.getvalue() and "30/30" in fake.getvalue()


# ------------------------------------------------------------------------------------ CSV sweeps
def test_fast_csv_writer_is_byte_identical_and_large_sweeps_point_to_out_dir(tmp_path, capsys, monkeypatch):
    from linkwork.cli import commands_sweep

    rng = np.random.default_rng(0)
    blocks = [rng.normal(size=(7, 4)), np.array([[np.nan, np.inf, -0.0, 1e-300]]), rng.normal(size=(3, 4)) * 1e9]
    header = ["a", "b,c", "d", "e"]
    fast, ref = tmp_path / "fast.csv", tmp_path / "ref.csv"
    assert commands_sweep.write_csv_blocks(fast, header, iter(blocks), 11) == 11
    report.write_csv(ref, header, [r for b in blocks for r in b.tolist()])
    assert fast.read_bytes() == ref.read_bytes()
    with open(fast, newline="") as f:
        rows = list(csv.reader(f))
    np.testing.assert_array_equal(np.array(rows[1:], dtype=float), np.concatenate(blocks))
    monkeypatch.setattr(commands_sweep, "CSV_HINT_ROWS", 30)
    cap = run_main(["sweep", "planar_3r", "--range", "theta1=0:1:40", "--set", "theta2=0", "theta3=0",
                    "-o", str(tmp_path / "s.csv")], capsys)
    assert "--out-dir" in cap.err and "40 rows as CSV" in cap.err and "--out-dir" not in cap.out
    cap = run_main(["sweep", "planar_3r", "--range", "theta1=0:1:20", "--set", "theta2=0", "theta3=0",
                    "-o", str(tmp_path / "t.csv")], capsys)
    assert cap.err == ""


@pytest.mark.slow
def test_modes_and_animate_show_bars_on_a_terminal(monkeypatch, capsys, tmp_path):
    fake = FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake)
    assert main(["modes", "three_rps_ss", "--set", "1.2", "1.0", "0.8", "--method", "multistart"]) == 0
    assert "assembly modes" in fake.getvalue() and "multistart" in fake.getvalue()
    traj = tmp_path / "crank.csv"
    traj.write_text("t,theta2\n" + "".join(f"{0.1 * k},{0.2 * k}\n" for k in range(4)))
    fake2 = FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake2)
    assert main(["animate", "four_bar", "--trajectory", str(traj), "-o", str(tmp_path / "a.gif")]) == 0
    assert "animate" in fake2.getvalue() and "4/4" in fake2.getvalue() and "frame/s" in fake2.getvalue()
    fake3 = FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake3)
    assert main(["animate", "four_bar", "--trajectory", str(traj), "-o", str(tmp_path / "b.gif"), "--quiet"]) == 0
    assert fake3.getvalue() == ""
    capsys.readouterr()


# ---------------------------------------------------------------- extras checked before any work
@pytest.mark.parametrize("argv, hidden, needs", [
    (["sweep", "planar_3r", "--range", "theta1=0:1:5", "-o", "s.csv", "--plot", "s.png"], "matplotlib", "matplotlib"),
    (["plot", "planar_3r", "--q", "0", "0", "0", "-o", "p.png"], "matplotlib", "matplotlib"),
    (["animate", "planar_3r", "--trajectory", "traj.csv", "-o", "a.mp4"], "imageio_ffmpeg", "imageio-ffmpeg"),
])
def test_a_missing_extra_is_named_before_anything_is_computed_or_written(argv, hidden, needs, tmp_path,
                                                                      monkeypatch, capsys):
    """Without the plot extra the command stops at once (exit 2, one line naming it): the model is never
    loaded (a spy on the loader) and no output file appears."""
    import linkwork.cli.loaded as loaded
    from linkwork.cli import commands_pictures, commands_sweep

    monkeypatch.chdir(tmp_path)
    (tmp_path / "traj.csv").write_text("theta1,theta2,theta3\n0,0,0\n0.1,0,0\n")
    calls = []

    def spy(*a, **k):
        calls.append(a)
        return loaded.load(*a, **k)

    for mod in (commands_sweep, commands_pictures):
        monkeypatch.setattr(mod, "load", spy)
    real = plot.installed
    monkeypatch.setattr(plot, "installed", lambda m: m != hidden and real(m))
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needs in err and "linkwork[plot]" in err, err
    assert calls == [] and sorted(p.name for p in tmp_path.iterdir()) == ["traj.csv"]
    monkeypatch.setattr(plot, "installed", real)             # with the extra, the same command runs
    assert main(argv) == 0 and calls
