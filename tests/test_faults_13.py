"""The four gaps of issue 13's hardening left by the last session, each closed and checked here:

1. a sweep on Dask whose workers are lost (a LocalCluster of one worker process, SIGKILLed mid-sweep; or a
   worker dying in a chunk that Dask then gives up on, KilledWorker) is one
   :class:`~linkwork.errors.WorkerLostError` saying what happened and what the journal kept, and a
   worker-side I/O error with ``write="workers"`` is one InputError naming the chunk — never a bare
   ``FutureCancelledError`` / ``KilledWorker`` / "already forgotten"; on the command line: one line, exit 2;
2. Ctrl-C (a real SIGINT) while a local Dask cluster starts gives ``linkwork: interrupted``, exit 130, no
   traceback at exit, and an out_dir that ``load_sweep(partial=True)`` and ``--resume`` understand;
3. the sweep's manifest and chunk journal are fsynced, in order: a chunk's data files before the journal
   line that says they are written, that line before the chunk is reported; the directory after a rename
   or a new file;
4. ``linkwork plot -o`` and ``linkwork animate -o`` claim their output before computing (an unwritable or
   folder target is one line, exit 2, nothing computed) and leave nothing behind when writing fails.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import signal
import subprocess
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import linkwork as lw
from linkwork.cli import commands_pictures, main
from linkwork.errors import InputError, LinkworkError
from linkwork.sweep import MANIFEST, load_sweep, sweep
from linkwork.sweep import run as sweep_run
from linkwork.sweep.store import JOURNAL, written_chunks
from helpers import same_fields as same, ur5_q

UR5 = lw.mechanisms.ur5()


# ============================================================== 1. worker loss, worker-side I/O errors
@pytest.fixture(scope="module")
def one_worker():
    """A LocalCluster of one worker process (its nanny restarts it after a kill), and a client of it."""
    dist = pytest.importorskip("distributed")
    with dist.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.CRITICAL, scheduler_kwargs={"dashboard_address": ":0"}) as cluster, \
            dist.Client(cluster, set_as_default=False) as client:
        yield cluster, client


def worker_pids(client) -> list:
    client.wait_for_workers(1, timeout=60)
    return list(client.run(os.getpid).values())


def killer(pids, after: int):
    """A progress callback SIGKILLing the workers ``pids`` once ``after`` samples are done."""
    def progress(done, total):
        if done >= after:
            while pids:
                os.kill(pids.pop(), signal.SIGKILL)
    return progress


@pytest.mark.slow
def test_losing_every_worker_is_one_library_error_and_the_journal_resumes(tmp_path, one_worker):
    cluster, client = one_worker
    q, d = ur5_q(1000, seed=1), tmp_path / "s"
    with pytest.raises(LinkworkError) as e:
        sweep(UR5, q, qd=np.ones(6), chunk=100, scheduler=cluster, out_dir=d,
              progress=killer(worker_pids(client), 200))
    assert type(e.value).__name__ == "WorkerLostError" and isinstance(e.value, RuntimeError)
    msg = str(e.value)
    n = len(written_chunks(d, [(i, i + 100) for i in range(0, 1000, 100)]))
    assert 2 <= n < 10
    assert msg.startswith("the Dask workers were lost (") and "on chunk " in msg and "\n" not in msg, msg
    assert f"the sweep's journal keeps the {n} of 10 chunks written" in msg and "resume=True" in msg, msg
    res = sweep(UR5, q, qd=np.ones(6), chunk=100, out_dir=d, progress=False, resume=True)     # in-process
    same(res, sweep(UR5, q, qd=np.ones(6), chunk=100, progress=False))
    # in memory (no out_dir): nothing kept, and it says so
    with pytest.raises(LinkworkError, match=r"workers were lost .*nothing was kept \(no out_dir\)"):
        sweep(UR5, q, chunk=100, scheduler=client, progress=killer(worker_pids(client), 200))


@pytest.mark.slow
def test_cli_worker_loss_is_one_line_exit_2_and_resume_finishes_it(tmp_path, one_worker, monkeypatch, capsys):
    cluster, client = one_worker
    argv = ["sweep", "ur5", "--range", "q2=0:1:30", "q3=0:1:20", "--rates", "q2=1", "--chunk", "60", "--quiet"]
    ref, ws = tmp_path / "ref", tmp_path / "ws"
    assert main(argv + ["--out-dir", str(ref)]) == 0
    pids, real = worker_pids(client), sweep_run.record_chunk

    def record_then_kill(*a, **k):
        real(*a, **k)
        while pids:
            os.kill(pids.pop(), signal.SIGKILL)
    monkeypatch.setattr(sweep_run, "record_chunk", record_then_kill)
    capsys.readouterr()
    assert main(argv + ["--out-dir", str(ws), "--scheduler", cluster.scheduler_address]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("linkwork: error: the Dask workers were lost"), err
    assert "--resume" in err and "internal error" not in err and ("Cancelled" in err or "Killed" in err), err
    monkeypatch.undo()
    assert main(argv + ["--out-dir", str(ws), "--resume"]) == 0
    same(load_sweep(ws), load_sweep(ref))


def dying_plugin(chunk: int):
    """A Dask worker plugin whose worker process dies (os._exit) as it starts executing the sweep's chunk
    ``chunk`` (made here, so that it travels to the workers by value)."""
    from distributed import WorkerPlugin

    class DieOnChunk(WorkerPlugin):
        def transition(self, key, start, finish, **kwargs):
            if finish == "executing" and str(key).startswith("linkwork-sweep-") and str(key).endswith(f"-{chunk}"):
                os._exit(1)
    return DieOnChunk()


@pytest.mark.slow
def test_a_killed_worker_is_one_library_error_naming_the_chunk(tmp_path):
    """Two workers (the system survives on one), each task allowed no failure: the worker running chunk 3 dies
    in it, and Dask gives up on the chunk (KilledWorker)."""
    dask, dist = pytest.importorskip("dask"), pytest.importorskip("distributed")
    q, d = ur5_q(800, seed=4), tmp_path / "s"
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            dist.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                              silence_logs=logging.CRITICAL, scheduler_kwargs={"dashboard_address": ":0"}) as cluster, \
            dist.Client(cluster, set_as_default=False) as client:
        client.register_plugin(dying_plugin(3))
        with pytest.raises(LinkworkError) as e:
            sweep(UR5, q, chunk=100, scheduler=client, out_dir=d, progress=False)
    msg = str(e.value)
    assert type(e.value).__name__ == "WorkerLostError", msg
    # the chunk named is one the dead worker held: 3, or another it had been given (under load it may
    # hold two, and Dask reports whichever it gives up on first) — never one that was written
    named = re.match(r"the Dask workers were lost \(KilledWorker on chunk (\d+): ", msg)
    written = written_chunks(d, [(i, i + 100) for i in range(0, 800, 100)])
    assert named and int(named.group(1)) not in written and 3 not in written, msg
    assert f"keeps the {len(written)} of 8 chunks written" in msg, msg
    same(sweep(UR5, q, chunk=100, out_dir=d, progress=False, resume=True), sweep(UR5, q, chunk=100, progress=False))


@pytest.mark.slow
def test_a_worker_side_io_error_names_the_chunk_and_the_file(tmp_path, one_worker, monkeypatch):
    """write="workers": a field file removed under the sweep makes the workers' next write fail (an OSError on
    the worker); that is one InputError saying a worker could not write, which chunk and why."""
    cluster, client = one_worker
    worker_pids(client)
    q, d = ur5_q(600, seed=2), tmp_path / "s"
    real = sweep_run.record_chunk

    def record_then_remove(out_dir, index, *a):
        real(out_dir, index, *a)
        (Path(out_dir) / "p_WB.npy").unlink(missing_ok=True)
    monkeypatch.setattr(sweep_run, "record_chunk", record_then_remove)
    with pytest.raises(InputError) as e:
        sweep(UR5, q, chunk=100, scheduler=client, out_dir=d, write="workers", progress=False)
    msg = str(e.value)
    assert msg.startswith("a Dask worker could not write chunk ") and "p_WB.npy" in msg, msg
    assert "FileNotFoundError" in msg and str(d) in msg and "\n" not in msg, msg


# ============================================================== 2. Ctrl-C while a local cluster starts
START_UP_SIGINT = """
import os, signal, sys
import distributed.nanny as nanny

real = nanny.Nanny.instantiate


async def instantiate(self):
    # a real SIGINT to this process in the middle of the local cluster's start-up, one per worker (Ctrl-C
    # pressed twice): each nanny (in this process's event loop thread) is about to spawn its worker while
    # the main thread waits for them
    os.kill(os.getpid(), signal.SIGINT)
    return await real(self)


if __name__ == "__main__":
    nanny.Nanny.instantiate = instantiate
    from linkwork.cli import main
    sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.slow
def test_sigint_while_a_local_cluster_starts_is_the_ordinary_interrupt(tmp_path):
    script = tmp_path / "start_up_sigint.py"
    script.write_text(START_UP_SIGINT)
    argv = ["sweep", "ur5", "--range", "q2=0:1:40", "q3=0:1:30", "--chunk", "300", "--quiet"]
    ws = tmp_path / "ws"
    r = subprocess.run([sys.executable, str(script), *argv, "--out-dir", str(ws), "--scheduler", "local"],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 130, r.stderr
    assert r.stderr == "linkwork: interrupted\n", r.stderr                   # no traceback at exit
    assert json.loads((ws / MANIFEST).read_text())["complete"] is False
    with pytest.warns(UserWarning, match="0 of 4 chunks written"):
        part = load_sweep(ws, partial=True)
    assert part.missing.all()
    assert main(argv + ["--out-dir", str(ws), "--resume"]) == 0
    assert main(argv + ["--out-dir", str(tmp_path / "ref")]) == 0
    same(load_sweep(ws), load_sweep(tmp_path / "ref"))


def test_a_held_sigint_is_delivered_once_the_block_ends():
    """The SIGINTs held while a cluster starts (Ctrl-C pressed twice) reach the caller as one KeyboardInterrupt
    right after; the handler that was there is back; a handler of the caller's gets the signal."""
    held, after = sweep_run.sigint_held, []
    with pytest.raises(KeyboardInterrupt):
        with held():
            signal.raise_signal(signal.SIGINT)
            signal.raise_signal(signal.SIGINT)
            after.append("the block ran to its end")
    assert after == ["the block ran to its end"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with held():
        pass                                                                # no SIGINT: nothing raised
    got = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
    try:
        with held():
            signal.raise_signal(signal.SIGINT)
            assert got == []
        assert got == [signal.SIGINT]
    finally:
        signal.signal(signal.SIGINT, old)


# ============================================================== 3. fsync of the manifest and the journal
def test_the_journal_line_is_fsynced_after_the_data_and_before_the_chunk_is_reported(tmp_path, monkeypatch):
    if not os.path.isdir("/proc/self/fd"):
        pytest.skip("needs /proc/self/fd to name the file of a descriptor")
    d = tmp_path / "s"
    events, real = [], os.fsync

    def fsync(fd):
        path = os.readlink(f"/proc/self/fd/{fd}")
        if os.path.isdir(path):
            events.append(("dir", path))
        elif os.path.basename(path) == JOURNAL:
            events.append(("journal", len(Path(path).read_text().splitlines())))
        else:
            events.append(("file", os.path.basename(path)))
        real(fd)
    monkeypatch.setattr(os, "fsync", fsync)
    q = ur5_q(250, seed=3)
    res = sweep(UR5, q, qd=np.ones(6), chunk=100, out_dir=d, progress=lambda done, total: events.append(("done", done)))
    files = sorted(f["file"] for f in res.manifest["fields"].values())
    here = str(d.resolve())
    # the manifest (complete: false) first: its bytes, then the directory holding the renamed name
    assert events[:2] == [("file", "manifest.json.tmp"), ("dir", here)], events[:4]
    n = len(files)
    assert sorted(e[1] for e in events[2:2 + n]) == files and events[2 + n] == ("dir", here)   # preallocated
    js = [events.index(("journal", i)) for i in (1, 2, 3)]
    for s, j, hi in zip([3 + n] + [j + 1 for j in js[:-1]], js, (100, 200, 250)):
        assert sorted(e[1] for e in events[s:j] if e[0] == "file") == files, events[s:j]   # every data file
        assert events.index(("done", hi)) > j, events                           # before the line; then reported
    assert events[js[0] + 1] == ("dir", here)                                  # the journal's new name
    assert events[-2:] == [("file", "manifest.json.tmp"), ("dir", here)]      # complete: true, durably


# ============================================================== 4. plot -o and animate -o claimed first
@pytest.fixture
def pictures_never_computed(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("the picture was computed")
    monkeypatch.setattr(commands_pictures, "load", refuse)


def picture_args(cmd: str, target: str) -> list:
    if cmd == "plot":
        return ["plot", "four_bar", "--set", "theta2=1.0", "-o", target]
    return ["animate", "four_bar", "--trajectory", "t.csv", "-o", target.replace(".png", ".gif")]


@pytest.mark.parametrize("target, words", [("folder.png", "is a folder"), ("/proc/a.png", "cannot write there")])
@pytest.mark.parametrize("cmd", ["plot", "animate"])
def test_unwritable_pictures_fail_before_the_computation(tmp_path, monkeypatch, capsys, pictures_never_computed,
                                                         cmd, target, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "folder.png").mkdir()
    (tmp_path / "folder.gif").mkdir()
    (tmp_path / "t.csv").write_text("theta2\n0\n0.5\n1\n")
    assert main(picture_args(cmd, target)) == 2
    err = capsys.readouterr().err
    assert words in err and "internal error" not in err and err.count("\n") == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.gif", "folder.png", "t.csv"]   # no temporary


@pytest.mark.parametrize("cmd", ["plot", "animate"])
def test_a_full_disk_while_writing_a_picture_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch, capsys,
                                                                                  cmd):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.csv").write_text("theta2\n0\n0.5\n1\n")
    name = "out.png" if cmd == "plot" else "out.gif"
    (tmp_path / name).write_bytes(b"an older picture")
    seen = []

    def half_then_full(*a, **k):
        path = a[1]
        seen.append(os.path.basename(path))
        Path(path).write_bytes(b"GIF89a or \x89PNG, half of it")
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(commands_pictures.plot, "save" if cmd == "plot" else "animate", half_then_full)
    assert main(picture_args(cmd, name)) == 2
    err = capsys.readouterr().err
    assert "the disk is full" in err and "not written" in err and err.count("\n") == 1, err
    assert seen and seen[0] != name and seen[0].endswith(name[-4:])          # written beside it, same suffix
    assert (tmp_path / name).read_bytes() == b"an older picture"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([name, "t.csv"])


def test_a_picture_that_fails_to_compute_leaves_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["plot", "four_bar", "--set", "theta2=1_0", "-o", "x.png"]) == 2          # a bad value
    assert "theta2" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    assert main(["plot", "four_bar", "--set", "theta2=1.0", "-o", "x.png"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["x.png"]
    assert (tmp_path / "x.png").read_bytes()[:4] == b"\x89PNG"
