"""Cost and memory before failing (issue 13, item 9): the URDF reader and model builder are linear in the
links, a sweep too big to plan or hold is refused before anything is allocated, and an output file is
claimed before the computation and written whole or not at all."""

import errno
import os
import subprocess
import sys
import textwrap
import time
import tracemalloc

import numpy as np
import pytest

import linkwork as lw
from linkwork import so3
from linkwork.cli import commands_sweep, main
from linkwork.sweep import MAX_CHUNKS, MAX_SAMPLES


def chain_urdf(n: int) -> str:
    """n revolute joints, each placed at 0.1 m along x and turned by rpy (0.01, 0.02, 0.03)."""
    parts = ['<robot name="chain">', '<link name="l0"/>']
    for i in range(1, n + 1):
        parts.append(f'<link name="l{i}"/><joint name="j{i}" type="revolute"><parent link="l{i - 1}"/>'
                     f'<child link="l{i}"/><origin xyz="0.1 0 0" rpy="0.01 0.02 0.03"/><axis xyz="0 0 1"/>'
                     f'<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    return "\n".join(parts + ["</robot>"])


def elementary(rpy):
    """R_z(y) R_y(p) R_x(r) as three explicit matrices multiplied (the reference)."""
    r, p, y = rpy
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


# ----------------------------------------------------------------------------- the URDF reader
# The reader's cost per link (linear in the links since issue 13: it was quadratic) is measured by
# benchmarks/bench_urdf_build.py, not here: a ratio of CPU times is not a test (it failed CI at 2.7 on a
# loaded machine where it reads ~1 idle).  The tests check what is deterministic: the long chain is right.
@pytest.mark.slow
def test_a_long_chain_builds_right():
    n = 20000
    t0 = time.process_time()
    m = lw.parse_urdf(chain_urdf(n))
    assert time.process_time() - t0 < 120.0           # a hang guard only (2.5 s CPU here; 24.5 s when quadratic)
    assert m.nq == n and m.parent[-1] == n
    # the tip at q = 0 against the placements composed by hand
    R, p = np.eye(3), np.zeros(3)
    R_step = elementary((0.01, 0.02, 0.03))
    for _ in range(n):
        p = p + R @ np.array([0.1, 0.0, 0.0])
        R = R @ R_step
    kin = lw.kinematics(m, np.zeros(n))
    np.testing.assert_allclose(kin.p_WB[-1], p, atol=1e-9 * n)
    np.testing.assert_allclose(kin.R_WB[-1], R, atol=1e-9 * n)


def test_rpy_to_R_written_out_matches_the_three_products():
    rng = np.random.default_rng(3)
    x = rng.uniform(-4, 4, (200, 3))
    x[:5] = 0.0
    x[5:10, 1] = np.pi / 2                               # gimbal lock
    want = np.stack([elementary(v) for v in x])
    np.testing.assert_allclose(so3.rpy_to_R(x), want, rtol=0, atol=1e-15)
    for v, w in zip(x[:20], want):                       # one rotation (the scalar road)
        np.testing.assert_allclose(so3.rpy_to_R(v), w, rtol=0, atol=1e-15)
        np.testing.assert_allclose(so3.rpy_to_R(list(v)), w, rtol=0, atol=1e-15)
    assert so3.rpy_to_R(np.float32([0.1, 0.2, 0.3])).dtype == np.float64
    assert so3.rpy_to_R(np.zeros((2, 0, 3))).shape == (2, 0, 3, 3)
    z = x[:4] + 1e-3j                                    # complex angles (complex-step derivatives)
    d = (so3.rpy_to_R(z).imag / 1e-3)
    fd = (np.stack([elementary(v + 1e-7) for v in x[:4]]) - want[:4]) / 1e-7
    np.testing.assert_allclose(d, fd, atol=1e-5)


def test_builder_lookups_and_errors_unchanged():
    b = lw.ModelBuilder()
    b.add_body("a", joint="R")
    with pytest.raises(lw.ModelError, match="already exists"):
        b.add_body("a", joint="R")
    with pytest.raises(lw.ModelError, match="parent 'zz' does not exist"):
        b.add_body("c", parent="zz")
    with pytest.raises(lw.ModelError, match="parent .* does not exist"):
        b.add_body("c", parent=["a"])
    with pytest.raises(lw.ModelError, match="used twice"):
        b.add_body("d", parent="a", q_name="q1")
    b.add_frame("tool", "a", xyz=(1, 0, 0))
    with pytest.raises(lw.ModelError, match="already exists"):
        b.add_body("tool", parent="a")
    m = b.build()
    assert m.names == ("ground", "a") and m.q_names == ("q1",)


# ----------------------------------------------------------------------------- sweep sizes
def refused_quickly(call, match):
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(lw.InputError, match=match) as e:
            call()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert time.perf_counter() - t0 < 2.0 and peak < 5_000_000, peak   # was 3.8 GB over 24 s
    return str(e.value)


def test_a_huge_grid_is_refused_before_allocating():
    m = lw.mechanisms.planar_3r(1, 1, 1)
    spec = {"theta1": (0.0, 1.0, 10**6), "theta2": (0.0, 1.0, 10**6), "theta3": 0.0}
    msg = refused_quickly(lambda: lw.sweep(m, spec, progress=False), "1,000,000,000,000 samples")
    assert "1000000 × 1000000" in msg and f"{MAX_SAMPLES:,}" in msg
    many = {"theta1": (0.0, 1.0, 10**5), "theta2": (0.0, 1.0, 10**3), "theta3": 0.0}
    msg = refused_quickly(lambda: lw.sweep(m, many, chunk=10, progress=False), "10,000,000 chunks")
    assert f"{MAX_CHUNKS:,}" in msg and "chunk ≥ 100" in msg


def test_results_bigger_than_memory_are_refused_without_out_dir():
    m = lw.mechanisms.planar_3r(1, 1, 1)
    spec = {"theta1": (0.0, 1.0, 10**5), "theta2": (0.0, 1.0, 10**4), "theta3": 0.0}
    msg = refused_quickly(lambda: lw.sweep(m, spec, progress=False), "more than this machine's memory")
    assert "give out_dir" in msg
    small = lw.sweep(m, {"theta1": (0.0, 1.0, 5), "theta2": 0.0, "theta3": 0.0}, progress=False)
    assert small.n == 5


# ----------------------------------------------------------------------------- CLI outputs
@pytest.fixture
def never_computed(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("the sweep was computed")
    monkeypatch.setattr(commands_sweep, "sweep", refuse)
    monkeypatch.setattr(commands_sweep, "follow", refuse)


@pytest.mark.parametrize("target, words", [("folder.csv", "is a folder"), ("/proc/a.csv", "cannot write there")])
@pytest.mark.parametrize("flag", ["-o", "--plot"])
def test_unwritable_outputs_fail_before_the_computation(tmp_path, monkeypatch, capsys, never_computed,
                                                        target, words, flag):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "folder.csv").mkdir()
    target = target if flag == "-o" else target.replace(".csv", ".png")
    (tmp_path / "folder.png").mkdir()
    args = ["sweep", "planar_3r", "--range", "theta1=0:1:5", "--quiet"]
    args += ["-o", target] if flag == "-o" else ["-o", "ok.csv", "--plot", target]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert words in err and "internal error" not in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.csv", "folder.png"]   # no temporary left


def test_a_full_disk_while_writing_the_csv_is_one_error(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out.csv").write_text("an older file\n")
    real = commands_sweep.write_csv_blocks

    def half_then_full(path, header, blocks, total, show=True):
        real(path, header, [next(iter(blocks))[:2]], 2, False)
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(commands_sweep, "write_csv_blocks", half_then_full)
    assert main(["sweep", "planar_3r", "--range", "theta1=0:1:50", "-o", "out.csv", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "the disk is full" in err and "not written" in err and err.count("\n") == 1
    assert (tmp_path / "out.csv").read_text() == "an older file\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_a_complete_csv_is_written_as_before(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "planar_3r", "--range", "theta1=0:1:5", "-o", "a.csv", "--quiet"]) == 0
    lines = (tmp_path / "a.csv").read_text().splitlines()
    assert len(lines) == 6 and lines[0].startswith("theta1,")
    assert oct(os.stat(tmp_path / "a.csv").st_mode & 0o777) == oct(0o666 & ~_umask())
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]


def _umask() -> int:
    u = os.umask(0)
    os.umask(u)
    return u


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_FSIZE and SIGXFSZ as on Linux")
def test_a_file_size_limit_in_a_real_process(tmp_path):
    (tmp_path / "big.csv").write_text("old\n")
    script = textwrap.dedent("""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20000, resource.RLIM_INFINITY))
        from linkwork.cli import main
        sys.exit(main(["sweep", "planar_3r", "--range", "theta1=0:1:2000", "-o", "big.csv", "--quiet"]))
    """)
    r = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "the disk is full (or a quota or file-size limit" in r.stderr and r.stderr.count("\n") == 1
    assert (tmp_path / "big.csv").read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["big.csv"]
