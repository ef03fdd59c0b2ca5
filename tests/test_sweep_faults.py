"""Sweeps under faults (issue 13, items 1 and 4): a full disk is one library error, never SIGBUS; an
interrupted sweep records the chunks it wrote, refuses to pass its unwritten rows off as results, and
``resume=True`` / ``--resume`` finishes it to the bits of an uninterrupted run.

A full disk is simulated without root: ``os.posix_fallocate`` or the chunk writer raising ENOSPC, and
a real kernel limit (RLIMIT_FSIZE in a child process: the file-size limit gives EFBIG at allocation).
Interruptions: an exception raised in chunk k (monkeypatched ``run_chunk``) and a real SIGKILL of a
child process after k chunks.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import linkwork as lw
from linkwork.cli import main
from linkwork.errors import InputError
from linkwork.sweep import MANIFEST, load_sweep, make_plan, sweep
from linkwork.sweep import run as sweep_run
from linkwork.sweep import store
from linkwork.sweep.store import JOURNAL, field_bytes
from helpers import same_fields as same, ur5_q

UR5 = lw.mechanisms.ur5()
RPS = lw.mechanisms.three_rps_ss(0.7, 1.0)
RPS_GRID = {"l1": (0.6, 1.6, 10), "l2": (0.6, 1.4, 8), "l3": 0.8}     # 80 samples, 9 outside the workspace


def enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


class Boom(Exception):
    pass


def interrupt_at(monkeypatch, k, exc=Boom):
    """run_chunk raising ``exc`` in chunk k; returns the list of chunk indices run."""
    real, ran = sweep_run.run_chunk, []

    def run_chunk(system, task, job, reuse=None):
        if job.index == k:
            raise exc("interrupted")
        ran.append(job.index)
        return real(system, task, job, reuse)
    monkeypatch.setattr(sweep_run, "run_chunk", run_chunk)
    return ran


# ============================================================== item 1: a full disk
def test_full_disk_at_allocation_is_one_error_naming_the_directory_and_bytes(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "posix_fallocate", enospc)
    d = tmp_path / "full"
    q = ur5_q(300)
    with pytest.raises(InputError) as e:
        sweep(UR5, q, qd=np.ones(6), chunk=100, out_dir=d, progress=False)
    plan = make_plan(UR5, q, qd=np.ones(6), chunk=100)
    need = field_bytes(plan.task.fields, 300)
    msg = str(e.value)
    assert str(d) in msg and f"{need:,} bytes" in msg and "not enough space" in msg, msg
    assert list(d.iterdir()) == []                      # nothing half-made is left: no manifest, no .npy


def test_too_little_free_space_is_refused_before_any_file(tmp_path, monkeypatch):
    import shutil
    from collections import namedtuple
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10_000, 9_000, 1_000))
    with pytest.raises(InputError, match="1,000 bytes free"):
        sweep(UR5, ur5_q(50), out_dir=tmp_path / "s", progress=False)
    assert list((tmp_path / "s").iterdir()) == []


def test_full_disk_while_writing_a_chunk_is_one_error_and_the_sweep_resumes(tmp_path, monkeypatch):
    """A file system without fallocate (sparse files) that fills up during chunk 2: file writes raise
    ENOSPC (a memory map would have raised SIGBUS); the chunks before are recorded and resumable."""
    monkeypatch.delattr(os, "posix_fallocate", raising=False)
    real, calls = store.write_rows, []

    def write_rows(path, lo, v):
        calls.append(lo)
        if lo == 200:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, lo, v)
    monkeypatch.setattr(store, "write_rows", write_rows)
    q = ur5_q(450, seed=1)
    d = tmp_path / "s"
    with pytest.raises(InputError, match=r"not enough space for samples 200\.\.300 of 'q'"):
        sweep(UR5, q, qd=np.ones(6), chunk=100, out_dir=d, progress=False)
    man = json.loads((d / MANIFEST).read_text())
    assert man["complete"] is False and man["journal"] == JOURNAL
    assert [json.loads(x)["index"] for x in (d / JOURNAL).read_text().splitlines()] == [0, 1]
    monkeypatch.setattr(store, "write_rows", real)
    res = sweep(UR5, q, qd=np.ones(6), chunk=100, out_dir=d, progress=False, resume=True)
    same(res, sweep(UR5, q, qd=np.ones(6), chunk=100, progress=False))
    assert not (d / JOURNAL).exists() and load_sweep(d).manifest["complete"] is True


def test_chunks_are_written_with_file_writes_not_a_memory_map(tmp_path, monkeypatch):
    real = np.lib.format.open_memmap

    def no_memmap(*a, mode="r+", **k):
        assert mode == "r", "a memory map was opened for writing"
        return real(*a, mode=mode, **k)
    monkeypatch.setattr(np.lib.format, "open_memmap", no_memmap)
    q = ur5_q(120, seed=3)
    res = sweep(UR5, q, qd=np.ones(6), chunk=50, out_dir=tmp_path / "s", progress=False)
    same(res, sweep(UR5, q, qd=np.ones(6), chunk=50, progress=False))


@pytest.mark.slow
@pytest.mark.parametrize("where", [[], ["--scheduler", "local"]])
def test_cli_full_disk_under_a_real_file_size_limit_is_exit_2_and_one_line(tmp_path, where):
    """RLIMIT_FSIZE (no root needed): allocating past it fails in the kernel (EFBIG); the CLI says so in
    one line with exit status 2 — no SIGBUS (rc 135), no traceback, no half-made sweep.  On Dask too:
    the files are allocated before the cluster starts (so no worker meets a full disk either)."""
    resource = pytest.importorskip("resource")
    d = tmp_path / "ws"

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))
    cmd = [sys.executable, "-m", "linkwork", "sweep", "ur5", "--range", "q2=0:1:100", "q3=0:1:100", "--rates", "q2=1",
           "--out-dir", str(d), "--quiet", *where]
    r = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=limit, timeout=120)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert len(r.stderr.strip().splitlines()) == 1 and "not enough space" in r.stderr and str(d) in r.stderr
    assert not (d / MANIFEST).exists() and not list(d.glob("*.npy"))


# ============================================================== item 4: interrupted sweeps
def test_an_interrupted_sweep_is_refused_or_read_as_missing_and_resumes_bit_for_bit(tmp_path, monkeypatch):
    q = ur5_q(530, seed=4)
    d = tmp_path / "s"
    interrupt_at(monkeypatch, 3)
    with pytest.raises(Boom):
        sweep(UR5, q, qd=np.ones(6), chunk=100, out_dir=d, progress=False)
    with pytest.raises(InputError, match=r"did not finish \(3 of 6 chunks written\).*resume=True"):
        load_sweep(d)
    with pytest.warns(UserWarning, match="3 of 6 chunks written"):
        part = load_sweep(d, partial=True)
    assert part.missing.tolist() == [False] * 300 + [True] * 230
    assert np.isnan(part["p_WB"][300:]).all() and not np.isnan(part["p_WB"][:300]).any()
    monkeypatch.undo()
    ran = interrupt_at(monkeypatch, -1)
    res = sweep(UR5, q, qd=np.ones(6), chunk=100, out_dir=d, progress=False, resume=True)
    assert ran == [3, 4, 5]                                               # only the chunks not written
    ref = sweep(UR5, q, qd=np.ones(6), chunk=100, out_dir=tmp_path / "ref", progress=False)
    same(res, ref)
    same(load_sweep(d), ref)
    a, b = res.manifest, ref.manifest
    assert {k: v for k, v in a.items() if k != "elapsed_s"} == {k: v for k, v in b.items() if k != "elapsed_s"}
    before = len(ran)
    again = sweep(UR5, q, qd=np.ones(6), chunk=100, out_dir=d, progress=False, resume=True)   # complete: nothing to do
    assert len(ran) == before and again.manifest["complete"] is True
    same(again, ref)


def test_a_closed_loop_with_failures_resumes_with_an_honest_n_failed(tmp_path, monkeypatch):
    d = tmp_path / "rps"
    ref = sweep(RPS, RPS_GRID, outputs=["q", "platform.p"], chunk=16, progress=False, out_dir=tmp_path / "ref")
    assert ref.n_failed == 9
    interrupt_at(monkeypatch, 2)
    with pytest.raises(Boom):
        sweep(RPS, RPS_GRID, outputs=["q", "platform.p"], chunk=16, progress=False, out_dir=d)
    with pytest.warns(UserWarning, match="did not finish"):
        part = load_sweep(d, partial=True)
    conv = np.asarray(ref["converged"])
    assert part.n_failed == int((~conv[:32]).sum())                       # the written chunks' failures only
    assert part.missing[32:].all() and not part.missing[:32].any()
    assert np.isnan(part["platform.p"][32:]).all()
    monkeypatch.undo()
    with pytest.warns(lw.loops.LoopWarning):
        res = sweep(RPS, RPS_GRID, outputs=["q", "platform.p"], chunk=16, progress=False, out_dir=d, resume=True)
    same(res, ref)
    assert res.n_failed == load_sweep(d).n_failed == 9


def test_resume_refuses_another_call_and_bad_combinations(tmp_path, monkeypatch):
    q = ur5_q(200, seed=5)
    d = tmp_path / "s"
    interrupt_at(monkeypatch, 1)
    with pytest.raises(Boom):
        sweep(UR5, q, chunk=50, out_dir=d, progress=False)
    monkeypatch.undo()
    for kw in ({"chunk": 40}, {"outputs": ["q"]}, {"qd": np.ones(6)}):
        with pytest.raises(InputError, match="made by another call"):
            sweep(UR5, q, **{"chunk": 50, **kw}, out_dir=d, progress=False, resume=True)
    with pytest.raises(InputError, match="made by another call"):
        sweep(UR5, q + 1e-9, chunk=50, out_dir=d, progress=False, resume=True)
    with pytest.raises(InputError, match="contradict"):
        sweep(UR5, q, chunk=50, out_dir=d, progress=False, resume=True, overwrite=True)
    with pytest.raises(InputError, match="no sweep to resume"):
        sweep(UR5, q, chunk=50, out_dir=tmp_path / "none", progress=False, resume=True)
    with pytest.raises(InputError, match="give out_dir"):
        sweep(UR5, q, chunk=50, progress=False, resume=True)
    (d / "p_WB.npy").unlink()
    with pytest.raises(InputError, match="p_WB.npy is missing or damaged"):
        sweep(UR5, q, chunk=50, out_dir=d, progress=False, resume=True)


def test_a_torn_journal_line_is_not_a_chunk_written(tmp_path, monkeypatch):
    q = ur5_q(200, seed=6)
    d = tmp_path / "s"
    interrupt_at(monkeypatch, 2)
    with pytest.raises(Boom):
        sweep(UR5, q, chunk=50, out_dir=d, progress=False)
    with open(d / JOURNAL, "a") as f:
        f.write('{"index": 2, "start": 100, "sto')                    # a kill in the middle of a line
    assert store.written_chunks(d, ((0, 50), (50, 100), (100, 150), (150, 200))) == {0: 0, 1: 0}
    monkeypatch.undo()
    same(sweep(UR5, q, chunk=50, out_dir=d, progress=False, resume=True), sweep(UR5, q, chunk=50, progress=False))


@pytest.mark.slow
@pytest.mark.parametrize("sig, after", [("SIGKILL", 50), ("SIGKILL", 200), ("SIGKILL", 350), ("SIGTERM", 200),
                                        ("SIGINT", 200)])
def test_a_signal_after_k_chunks_then_resume_is_bit_identical(tmp_path, sig, after):
    d = tmp_path / "s"
    script = textwrap.dedent(f"""
        import os, signal, numpy as np, linkwork as lw
        from linkwork.sweep import sweep
        q = np.random.default_rng(7).uniform(-np.pi, np.pi, (400, 6))
        def progress(done, total):
            if done >= {after}:
                os.kill(os.getpid(), signal.{sig})
        sweep(lw.mechanisms.ur5(), q, qd=np.ones(6), chunk=50, out_dir={str(d)!r}, progress=progress)
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert r.returncode == -getattr(signal, sig), r.stderr          # killed by it (SIGINT: KeyboardInterrupt)
    assert json.loads((d / MANIFEST).read_text())["complete"] is False
    assert len(store.written_chunks(d, [(i, i + 50) for i in range(0, 400, 50)])) == after // 50
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (400, 6))
    res = sweep(UR5, q, qd=np.ones(6), chunk=50, out_dir=d, progress=False, resume=True)
    same(res, sweep(UR5, q, qd=np.ones(6), chunk=50, progress=False))


@pytest.mark.slow
def test_an_in_process_sweep_resumed_on_a_local_cluster_written_by_the_workers(tmp_path, monkeypatch):
    q = ur5_q(400, seed=8)
    d = tmp_path / "s"
    interrupt_at(monkeypatch, 3)
    with pytest.raises(Boom):
        sweep(UR5, q, qd=np.ones(6), chunk=50, out_dir=d, progress=False)
    monkeypatch.undo()
    res = sweep(UR5, q, qd=np.ones(6), chunk=50, out_dir=d, progress=False, resume=True, scheduler="local",
                n_workers=2, write="workers")
    same(res, sweep(UR5, q, qd=np.ones(6), chunk=50, progress=False))
    assert res.manifest["complete"] is True and not (d / JOURNAL).exists()


def test_cli_resume_finishes_an_interrupted_sweep(tmp_path, monkeypatch, capsys):
    argv = ["sweep", "three_rps", "--range", "l1=1.0:1.4:5", "l2=0.9:1.1:3", "--set", "l3=0.8", "--chunk", "4",
            "--quiet"]
    ref, ws = str(tmp_path / "ref"), str(tmp_path / "ws")
    assert main(argv + ["--out-dir", ref]) == 0
    interrupt_at(monkeypatch, 2, KeyboardInterrupt)
    assert main(argv + ["--out-dir", ws]) == 130
    capsys.readouterr()
    assert main(argv + ["--out-dir", ws]) == 2                            # a sweep is there: not replaced
    assert "already holds a sweep" in capsys.readouterr().err
    monkeypatch.undo()
    assert main(argv + ["--out-dir", ws, "--resume"]) == 0
    same(load_sweep(ws), load_sweep(ref))
    capsys.readouterr()
    assert main(argv + ["--out-dir", str(tmp_path / "ws2"), "--resume"]) == 2
    assert "no sweep to resume" in capsys.readouterr().err
