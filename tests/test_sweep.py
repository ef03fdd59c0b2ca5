"""linkwork.sweep: chunked sweeps in-process and on a Dask cluster, the out_dir format, the CLI flags.

The in-process sweep is checked against the library's own calls on the same inputs
(``lw.kinematics`` for trees, ``lw.solve`` + ``lw.motion`` chunk by chunk for closed
loops); the distributed sweep against the in-process one, bit for bit, on a real
``LocalCluster`` of 2 worker processes (started twice in this module: once by the
test, once by ``scheduler="local"``), and after each no worker process of this one
is left.  Dask is part of the ``test`` extra: without it this module fails to import
(it is not skipped).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
import tracemalloc
import warnings

import numpy as np
import psutil
import pytest
from distributed import Client, LocalCluster

import linkwork as lw
from linkwork.cli import main
from linkwork.errors import InputError
from linkwork.loops import LoopWarning
from linkwork.sweep import FAST_MIN, MANIFEST, SweepResult, execute, load_sweep, make_plan, sweep
from linkwork.sweep.inputs import Grid, linspace_at
from linkwork.sweep.run import dumps

UR5 = lw.mechanisms.ur5()
# the UR5 with a named point: a tool tip 0.1 m along link6's z axis
UR5_TOOL = dataclasses.replace(UR5, frames={"tool0": lw.Frame("tool0", 6, np.eye(3), np.array([0.0, 0.0, 0.1]))})
KIN_FIELDS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B", "w_WB_W", "v_WB_W", "alpha_WB_W",
              "a_WB_W")
RPS_GRID = {"l1": (0.6, 1.6, 10), "l2": (0.6, 1.4, 8), "l3": 0.8}     # 80 samples, 9 outside the workspace


def ur5_state(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (n, 6)), rng.normal(size=(n, 6)), rng.normal(size=(n, 6))


def same(a: SweepResult, b: SweepResult):
    """Two sweeps hold the same fields with bit-identical values (NaN where the other has NaN)."""
    assert list(a.keys()) == list(b.keys())
    for k in a.keys():
        x, y = np.asarray(a[k]), np.asarray(b[k])
        assert x.shape == y.shape and x.dtype == y.dtype, k
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k


def new_children(before: set, timeout: float = 20.0) -> list:
    """Processes started below this one since ``before`` that are still alive after ``timeout`` s
    (multiprocessing's resource tracker, which lives as long as this process, is not counted)."""
    deadline = time.monotonic() + timeout
    while True:
        alive = []
        for p in psutil.Process().children(recursive=True):
            try:
                cmd = " ".join(p.cmdline())
            except psutil.Error:
                continue
            if p.pid not in before and "resource_tracker" not in cmd:
                alive.append(f"{p.pid}: {cmd}")
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.2)


def children() -> set:
    return {p.pid for p in psutil.Process().children(recursive=True)}


# ============================================================== in-process: trees
@pytest.mark.parametrize("engine", ["fast", pytest.param("compiled", marks=pytest.mark.slow), "numpy"])
def test_tree_in_process_equals_kinematics(engine):
    q, qd, qdd = ur5_state(5000)
    res = sweep(UR5_TOOL, q, qd=qd, qdd=qdd, outputs=["q", *KIN_FIELDS, "link6", "tool0"], chunk=1234,
                engine=engine, progress=False)
    ref = lw.kinematics(UR5, q, qd, qdd)
    assert res.n == 5000 and res.chunks[0] == (0, 1234) and res.chunks[-1] == (4936, 5000)
    assert res.bodies == UR5.names and res.input_names == UR5.q_names == res.q_names
    np.testing.assert_array_equal(res["q"], q)
    for k in KIN_FIELDS:
        assert res[k].shape == getattr(ref, k).shape
        np.testing.assert_allclose(res[k], getattr(ref, k), rtol=0, atol=1e-12, err_msg=k)
    b = UR5.body_index("link6")
    for qty, want in (("R", ref.R_WB[:, b]), ("p", ref.p_WB[:, b]), ("w", ref.w_WB_W[:, b]),
                      ("v", ref.v_WB_W[:, b]), ("alpha", ref.alpha_WB_W[:, b]), ("a", ref.a_WB_W[:, b])):
        np.testing.assert_allclose(res[f"link6.{qty}"], want, rtol=0, atol=1e-12, err_msg=qty)
    pk = lw.point_kinematics(ref, "link6", [0.0, 0.0, 0.1])
    for qty in ("p", "v", "a"):
        np.testing.assert_allclose(res[f"tool0.{qty}"], getattr(pk, qty), rtol=0, atol=1e-12, err_msg=qty)
    assert "tool0.w" not in res and res.descriptions["tool0.a"] == "tool0: classical acceleration in W"
    assert res.units["v_WB_W"] == "m/s" and res.units["alpha_WB_B"] == "rad/s^2" and res.units["q"] == "rad"


def test_tree_results_do_not_depend_on_the_chunk_and_bodies_select():
    q, qd, _ = ur5_state(3000, seed=1)
    a = sweep(UR5, q, qd=qd, progress=False)
    b = sweep(UR5, q, qd=qd, chunk=77, progress=False)
    same(a, b)
    assert list(a.keys()) == ["q", "R_WB", "p_WB", "w_WB_W", "v_WB_W"]      # the default outputs
    c = sweep(UR5, q, qd=qd, outputs=["p_WB", "v_WB_W"], bodies=["link6", 2], progress=False)
    assert c.bodies == ("link6", "link2") and c["p_WB"].shape == (3000, 2, 3)
    np.testing.assert_array_equal(c["p_WB"], a["p_WB"][:, [6, 2]])
    np.testing.assert_allclose(c["v_WB_W"], a["v_WB_W"][:, [6, 2]], rtol=0, atol=1e-15)
    # rates the same for every sample: a mapping (unnamed rates 0) or one vector
    d = sweep(UR5, q, qd={"q2": 1.5}, outputs=["link6.v"], progress=False)
    e = sweep(UR5, q, qd=[0, 1.5, 0, 0, 0, 0], outputs=["link6.v"], progress=False)
    same(d, e)
    ref = lw.kinematics(UR5, q, np.broadcast_to([0, 1.5, 0, 0, 0, 0], q.shape))
    np.testing.assert_allclose(d["link6.v"], ref.v_WB_W[:, 6], rtol=0, atol=1e-12)


# ============================================================== grids
def test_grid_specs_expand_in_meshgrid_order_lazily():
    for a, b, n in [(0, 1, 5), (0, 2 * np.pi, 73), (1.0, 1.0, 4), (3, -2, 1), (0.1, 0.7, 1000), (-1e-300, 1e-300, 7)]:
        np.testing.assert_array_equal(linspace_at(float(a), float(b), n, np.arange(n)), np.linspace(a, b, n))
    spec = {"q3": (0.0, 1.0, 4), "q1": (-1.0, 2.0, 3), "q2": 0.5, "q4": 0.0, "q5": (0.0, 0.2, 2), "q6": -1.0}
    res = sweep(UR5, spec, outputs=["q"], chunk=5, progress=False)
    g3, g1, g5 = np.meshgrid(np.linspace(0, 1, 4), np.linspace(-1, 2, 3), np.linspace(0, 0.2, 2), indexing="ij")
    want = np.stack([g1.ravel(), np.full(24, 0.5), g3.ravel(), np.zeros(24), g5.ravel(), np.full(24, -1.0)], -1)
    np.testing.assert_array_equal(res["q"], want)                    # the first range varies slowest
    assert res.manifest["inputs"] == {"kind": "grid", "fixed": {"q2": 0.5, "q4": 0.0, "q6": -1.0}, "grid": [
        {"name": "q3", "start": 0.0, "stop": 1.0, "steps": 4}, {"name": "q1", "start": -1.0, "stop": 2.0, "steps": 3},
        {"name": "q5", "start": 0.0, "stop": 0.2, "steps": 2}]}
    # a 10⁸-point grid: any chunk of rows is made on its own
    big = Grid(UR5.q_names, ((0, 0.0, 1.0, 1000), (1, -1.0, 1.0, 1000), (2, 0.0, 3.0, 100)), ((3, 0.0), (4, 0.0),
                                                                                           (5, 0.0)))
    assert big.n == 10**8
    rows = big.rows(54_321_000, 54_321_005)
    i, j, k = np.unravel_index(np.arange(54_321_000, 54_321_005), (1000, 1000, 100))
    np.testing.assert_array_equal(rows[:, :3], np.stack([np.linspace(0, 1, 1000)[i], np.linspace(-1, 1, 1000)[j],
                                                         np.linspace(0, 3, 100)[k]], -1))


# ============================================================== in-process: closed loops
def test_loop_in_process_equals_solve_and_motion_per_chunk():
    fb = lw.mechanisms.four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)
    theta = np.linspace(0, 2 * np.pi, 120)
    rd = np.linspace(-1, 1, 120)
    res = sweep(fb, {"theta2": theta}, qd={"theta2": rd}, qdd={"theta2": 0.5}, chunk=50,
                outputs=["q", "qd", "qdd", "p_WB", "a_WB_W", "C", "rocker.w", "residual"], progress=False)
    assert res.n_failed == 0 and res["converged"].all() and res.input_names == ("theta2",)
    for lo, hi in res.chunks:
        sol = lw.solve(fb, {"theta2": theta[lo:hi]})
        mot = lw.motion(sol, {"theta2": rd[lo:hi]}, {"theta2": 0.5})
        np.testing.assert_allclose(res["q"][lo:hi], sol.q_tree, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res["qd"][lo:hi], mot.qd_tree, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res["qdd"][lo:hi], mot.qdd_tree, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res["p_WB"][lo:hi], mot.kinematics.p_WB, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res["a_WB_W"][lo:hi], mot.kinematics.a_WB_W, rtol=0, atol=1e-12)
        pk = mot.point("C")
        np.testing.assert_allclose(res["C.p"][lo:hi], pk.p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res["C.v"][lo:hi], pk.v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res["C.a"][lo:hi], pk.a, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res["rocker.w"][lo:hi], mot.frame("rocker").w_space, rtol=0, atol=1e-12)
    assert (res["residual"] <= 1e-12).all()


def test_loop_samples_that_do_not_assemble_and_warm_starts():
    rps = lw.mechanisms.three_rps_ss(0.7, 1.0)
    with pytest.warns(LoopWarning, match="9 of 80 samples did not assemble"):
        res = sweep(rps, RPS_GRID, qd={"l1": 0.1}, outputs=["q", "platform", "S1"], chunk=16, progress=False)
    ok = res["converged"]
    assert res.n_failed == 9 and (~ok).sum() == 9
    act = [res.q_names.index(n) for n in ("l1", "l2", "l3")]
    pas = [i for i in range(len(res.q_names)) if i not in act]
    assert np.isfinite(res["q"][:, act]).all() and np.isnan(res["q"][~ok][:, pas]).all()
    for k in ("platform.p", "platform.R", "platform.w", "S1.p", "S1.v"):
        assert np.isnan(res[k][~ok]).all() and np.isfinite(res[k][ok]).all(), k
    x = np.stack(np.meshgrid(np.linspace(0.6, 1.6, 10), np.linspace(0.6, 1.4, 8), indexing="ij"), -1).reshape(-1, 2)
    sol = lw.solve(rps, {"l1": x[ok, 0], "l2": x[ok, 1], "l3": 0.8})
    np.testing.assert_allclose(res["platform.p"][ok], sol.point("platform"), rtol=0, atol=1e-10)
    # warm starts: with few iterations, most samples of a half turn of the crank are too far from the home
    # to converge, but each is close to an assembled neighbour; retried from those they all assemble, in the
    # home's assembly mode, as lw.follow along the path finds them (up to whole turns of an angle)
    fb = lw.mechanisms.four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)
    path = {"theta2": (0.0, np.pi, 100)}
    with pytest.warns(LoopWarning, match="did not assemble"):
        cold = sweep(fb, path, chunk=50, max_iter=6, warm_start=False, progress=False)
    warm = sweep(fb, path, chunk=50, max_iter=6, progress=False)
    assert warm.n_failed == 0 and cold.n_failed > 40
    walk = lw.follow(fb, {"theta2": np.linspace(0.0, np.pi, 100)}).q_tree
    turns = (warm["q"] - walk) / (2 * np.pi)
    np.testing.assert_allclose(turns, np.round(turns), rtol=0, atol=1e-10)


# ============================================================== out_dir
def test_out_dir_round_trip_and_manifest(tmp_path):
    q, qd, qdd = ur5_state(2500, seed=2)
    gathered = sweep(UR5, q, qd=qd, qdd=qdd, chunk=1000, progress=False)
    d = tmp_path / "ur5"
    written = sweep(UR5, q, qd=qd, qdd=qdd, chunk=1000, out_dir=d, progress=False)
    same(written, gathered)
    assert all(isinstance(written[k], np.memmap) for k in written.keys())
    back = load_sweep(d)
    same(back, gathered)
    assert back.chunks == gathered.chunks == ((0, 1000), (1000, 2000), (2000, 2500))
    man = json.loads((d / MANIFEST).read_text())
    assert man["format"] == "linkwork.sweep" and man["version"] == 1 and man["complete"] is True
    assert man["n"] == 2500 and man["chunk"] == 1000 and man["system"] == {"name": None, "kind": "tree"}
    assert man["chunks"] == [{"index": 0, "start": 0, "stop": 1000}, {"index": 1, "start": 1000, "stop": 2000},
                             {"index": 2, "start": 2000, "stop": 2500}]
    assert man["bodies"] == list(UR5.names) and man["q_names"] == list(UR5.q_names) and man["rates"] == "qd, qdd"
    assert set(man["fields"]) == {"q", "R_WB", "p_WB", "w_WB_W", "v_WB_W", "alpha_WB_W", "a_WB_W"}
    for k, f in man["fields"].items():
        arr = np.load(d / f["file"])
        assert list(arr.shape) == f["shape"] and str(arr.dtype) == f["dtype"], k
    assert man["fields"]["p_WB"]["shape"] == [2500, 7, 3] and man["fields"]["p_WB"]["unit"] == "m"
    assert man["fields"]["a_WB_W"]["unit"] == "m/s^2" and man["fields"]["R_WB"]["unit"] == "1"
    assert man["fields"]["q"]["column_units"] == ["rad"] * 6
    with pytest.raises(InputError, match="already holds a sweep"):
        sweep(UR5, q, out_dir=d, progress=False)
    sweep(UR5, q[:10], outputs=["p_WB"], out_dir=d, overwrite=True, progress=False)
    assert load_sweep(d)["p_WB"].shape == (10, 7, 3)
    with pytest.raises(InputError, match="no manifest.json"):
        load_sweep(tmp_path)


@pytest.mark.slow
def test_out_dir_memory_is_bounded_by_the_chunk(tmp_path):
    """200 000 samples × every field ≈ 270 MB of results; written chunk by chunk, the sweep's own
    allocations stay far below that."""
    spec = {"q1": (-np.pi, np.pi, 500), "q2": (-np.pi, np.pi, 400), "q3": 0.3, "q4": 0.0, "q5": 0.0, "q6": 0.0}
    full = 200_000 * 7 * 24 * 8
    tracemalloc.start()
    try:
        res = sweep(UR5, spec, qd=np.ones(6), qdd=np.ones(6), chunk=4096, out_dir=tmp_path / "big", progress=False)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert res.n == 200_000 and peak < full / 8, (peak, full)
    k = 123_456
    ref = lw.kinematics(UR5, np.asarray(res["q"][k:k + 3]), np.ones(6), np.ones(6))
    np.testing.assert_allclose(res["a_WB_W"][k:k + 3], ref.a_WB_W, rtol=0, atol=1e-12)


# ============================================================== engines, plans
@pytest.mark.slow
def test_engine_names_aliases_and_the_manifest():
    """engine= takes the library's names (numpy, generic, generated, auto) and the older fast/compiled; the
    manifest records the canonical name of the engine that ran ('auto': numpy below FAST_MIN samples)."""
    q, qd, qdd = ur5_state(300, seed=5)
    ref = sweep(UR5, q, qd=qd, qdd=qdd, engine="numpy", progress=False)
    assert ref.manifest["engine"] == "numpy" and sweep(UR5, q, progress=False).manifest["engine"] == "numpy"
    for new, old in (("generic", "fast"), ("generated", "compiled")):
        a = sweep(UR5, q, qd=qd, qdd=qdd, engine=new, progress=False)
        b = sweep(UR5, q, qd=qd, qdd=qdd, engine=old, progress=False)
        same(a, b)
        assert a.manifest["engine"] == b.manifest["engine"] == new
        for k in ref.keys():
            np.testing.assert_allclose(a[k], ref[k], rtol=0, atol=1e-12, err_msg=(new, k))
    big = sweep(UR5, np.zeros((FAST_MIN, 6)), outputs=["link6.p"], progress=False)
    assert big.manifest["engine"] == "generic"


def test_a_plan_is_checked_first_and_run_later(tmp_path):
    """make_plan checks everything and writes nothing; execute runs the (immutable) plan."""
    q = ur5_state(100, seed=6)[0]
    d = tmp_path / "later"
    plan = make_plan(UR5, q, outputs=["link6.p", "q"], chunk=30, out_dir=d)
    assert not d.exists()
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.n = 5
    assert plan.n == 100 and plan.chunks == ((0, 30), (30, 60), (60, 90), (90, 100))
    assert [(j.lo, j.hi) for j in plan.jobs(False)] == list(plan.chunks)
    assert [f.name for f in plan.task.fields] == ["link6.p", "q"] and plan.task.engine == "numpy"
    res = execute(plan, progress=False)
    assert res.out_dir == d and (d / MANIFEST).exists()
    same(res, sweep(UR5, q, outputs=["link6.p", "q"], chunk=30, progress=False))
    with pytest.raises(InputError, match="already holds a sweep"):
        make_plan(UR5, q, out_dir=d)
    with pytest.raises(InputError, match="engine must be"):
        make_plan(UR5, q, engine="fastest")


# ============================================================== errors
FOUR_BAR = lw.mechanisms.four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)


@pytest.mark.parametrize("system, kwargs, words", [
    (UR5, dict(inputs={"q1": [0.0], "q9": [1.0]}), "unknown name(s) ['q9']"),
    (UR5, dict(inputs={"q1": [0.0, 1.0]}), "missing value(s)"),
    (UR5, dict(inputs=np.zeros((4, 5))), "shape (N, 6)"),
    (UR5, dict(inputs=np.zeros(6)), "shape (N, 6)"),
    (UR5, dict(inputs=np.zeros((0, 6))), "no samples"),
    (UR5, dict(inputs=np.full((2, 6), np.nan)), "NaN"),
    (UR5, dict(inputs={**dict.fromkeys(UR5.q_names, 0.0), "q1": [0.0, 1.0], "q2": [0.0, 1.0, 2.0]}),
     "different lengths"),
    (UR5, dict(inputs={**dict.fromkeys(UR5.q_names, 0.0), "q1": (0.0, 1.0, 0)}), "steps must be at least 1"),
    (UR5, dict(inputs={**dict.fromkeys(UR5.q_names, 0.0), "q1": (0.0, 1.0, 2.5)}), "whole number"),
    (UR5, dict(inputs={**dict.fromkeys(UR5.q_names, 0.0), "q1": (0.0, 1.0, 3), "q2": [0.0, 1.0]}),
     "array in a grid spec"),
    (UR5, dict(inputs=np.zeros((3, 6)), outputs=["p_WB", "speed"]), "unknown output 'speed'"),
    (UR5, dict(inputs=np.zeros((3, 6)), outputs=["v_WB_W"]), "needs qd"),
    (UR5_TOOL, dict(inputs=np.zeros((3, 6)), qd=np.ones(6), outputs=["tool0.w"]), "a point has .p, .v, .a"),
    (UR5, dict(inputs=np.zeros((3, 6)), outputs=["converged"]), "for closed loops"),
    (UR5, dict(inputs=np.zeros((3, 6)), qd=np.zeros(5)), "qd must have shape (6,)"),
    (UR5, dict(inputs=np.zeros((3, 6)), qd={"q7": 1.0}), "qd: unknown name(s) ['q7']"),
    (UR5, dict(inputs=np.zeros((3, 6)), qdd=np.zeros(6)), "qdd was given without qd"),
    (UR5, dict(inputs=np.zeros((3, 6)), chunk=0), "chunk must be a positive integer"),
    (UR5, dict(inputs=np.zeros((3, 6)), bodies=["link9"]), "bodies:"),
    (UR5, dict(inputs=np.zeros((3, 6)), scheduler=42), "scheduler must be"),
    (UR5, dict(inputs=np.zeros((3, 6)), engine="gpu"), "engine must be"),
    (UR5, dict(inputs=np.zeros((3, 6)), guess={"q1": 0.0}), "guess is for closed loops"),
    (FOUR_BAR, dict(inputs={"theta4": [0.0]}), "unknown name(s) ['theta4']"),
    (FOUR_BAR, dict(inputs=np.zeros((3, 2))), "shape (N, 1)"),
    (FOUR_BAR, dict(inputs={"theta2": [0.0]}, outputs=["nowhere.p"]), "unknown output 'nowhere.p'"),
    ("four_bar", dict(inputs={"theta2": [0.0]}), "a linkwork Model (a tree) or a Mechanism"),
])
def test_bad_inputs_are_input_errors(system, kwargs, words):
    with pytest.raises(InputError) as e:
        sweep(system, progress=False, **kwargs)
    assert words in str(e.value), str(e.value)


@pytest.mark.slow
def test_dask_stays_optional():
    code = ("import sys, numpy as np, linkwork as lw\n"
            "from linkwork.sweep import sweep\n"
            "sweep(lw.mechanisms.ur5(), np.zeros((5000, 6)), progress=False)\n"
            "assert not any(m.split('.')[0] in ('dask', 'distributed') for m in sys.modules), 'dask imported'\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_progress_and_without_dask(monkeypatch):
    seen = []
    sweep(UR5, np.zeros((10, 6)), chunk=3, progress=lambda done, total: seen.append((done, total)))
    assert seen == [(3, 10), (6, 10), (9, 10), (10, 10)]
    monkeypatch.setitem(sys.modules, "distributed", None)       # as if Dask were not installed
    res = sweep(UR5, np.zeros((2, 6)), progress=False)            # in-process needs no Dask
    assert res.n == 2
    with pytest.raises(ImportError, match=r"linkwork\[dist\]"):
        sweep(UR5, np.zeros((2, 6)), scheduler="local", progress=False)


def test_models_and_mechanisms_travel_to_workers():
    import pickle

    with pytest.raises(TypeError):              # why sweep pickles with its own reducer: frames is a mappingproxy
        pickle.dumps(UR5)
    m = pickle.loads(dumps(UR5))
    assert m.names == UR5.names and dict(m.frames).keys() == dict(UR5.frames).keys()
    q, qd, qdd = ur5_state(50)
    np.testing.assert_array_equal(lw.kinematics(m, q, qd, qdd).a_WB_B, lw.kinematics(UR5, q, qd, qdd).a_WB_B)
    rps = lw.mechanisms.three_rps_ss(0.7, 1.0)
    rps.compile()
    copy = pickle.loads(dumps(rps))
    assert copy.memo_size == 0 and rps.memo_size == 1        # the caller's caches stay; the copy has none
    act = {"l1": 1.2, "l2": 1.0, "l3": 0.8}
    np.testing.assert_array_equal(lw.solve(copy, act).q_tree, lw.solve(rps, act).q_tree)


# ============================================================== Dask: a LocalCluster of 2 worker processes
@pytest.mark.slow
def test_distributed_equals_in_process(tmp_path, capsys):
    before = children()
    q, qd, qdd = ur5_state(40_000, seed=3)
    rps = lw.mechanisms.three_rps_ss(0.7, 1.0)
    fb = lw.mechanisms.four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)
    fb_path = {"theta2": (0.0, 2 * np.pi, 100)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LoopWarning)
        ref_tree = sweep(UR5, q, qd=qd, qdd=qdd, chunk=8192, progress=False)
        ref_rps = sweep(rps, RPS_GRID, qd={"l1": 0.1}, qdd={"l2": -0.2}, outputs=None, chunk=16, progress=False)
        ref_fb = sweep(fb, fb_path, qd={"theta2": 1.0}, chunk=50, max_iter=6, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster, set_as_default=False) as client:
        assert len(client.nthreads()) == 2
        got = sweep(UR5, q, qd=qd, qdd=qdd, chunk=8192, scheduler=client, progress=False)     # a Client
        same(got, ref_tree)
        got = sweep(UR5, q, qd=qd, qdd=qdd, chunk=8192, scheduler=client, engine="compiled", progress=False)
        assert list(got.keys()) == list(ref_tree.keys())
        for k in ref_tree.keys():                      # generated kernels, compiled on the workers
            np.testing.assert_allclose(got[k], ref_tree[k], rtol=0, atol=1e-12, err_msg=k)
        assert got.manifest["scheduler"].startswith("the Dask scheduler at tcp://")
        with pytest.warns(LoopWarning, match="9 of 80 samples did not assemble"):
            got = sweep(rps, RPS_GRID, qd={"l1": 0.1}, qdd={"l2": -0.2}, chunk=16,
                        scheduler=cluster.scheduler_address, progress=False)                  # an address
        same(got, ref_rps)
        got = sweep(fb, fb_path, qd={"theta2": 1.0}, chunk=50, max_iter=6, scheduler=cluster, progress=False)
        same(got, ref_fb)                              # warm starts: the same within each chunk, wherever it ran
        for write in ("client", "workers"):
            d = tmp_path / write
            got = sweep(UR5, q, qd=qd, qdd=qdd, chunk=8192, scheduler=client, out_dir=d, write=write,
                        progress=False)
            same(load_sweep(d), ref_tree)
        # the command line on the same cluster, writing NPY files
        rc = main(["sweep", "ur5", "--range", "q2=0:pi/2:60", "q3=0:pi/2:50", "--rates", "q2=1", "--output", "link6",
                   "--out-dir", str(tmp_path / "cli"), "--chunk", "500", "--scheduler", cluster.scheduler_address])
        out = capsys.readouterr().out
        assert rc == 0 and "3000 samples, 4 fields (q, link6.p, link6.v, ...)" in out and "on the Dask" in out
        assert client.status == "running"              # the caller's client and cluster are left running
    cli = load_sweep(tmp_path / "cli")
    ref = lw.kinematics(UR5, np.asarray(cli["q"]), np.broadcast_to([0, 1.0, 0, 0, 0, 0], (3000, 6)))
    np.testing.assert_allclose(cli["link6.p"], ref.p_WB[:, 6], rtol=0, atol=1e-12)
    np.testing.assert_allclose(cli["link6.w"], ref.w_WB_W[:, 6], rtol=0, atol=1e-12)
    assert new_children(before) == []


@pytest.mark.slow
def test_scheduler_local_starts_and_closes_its_cluster():
    before = children()
    spec = {"q1": (-1.0, 1.0, 40), "q2": (0.0, 2.0, 50), "q3": 0.1, "q4": 0.2, "q5": 0.3, "q6": 0.4}
    ref = sweep(UR5, spec, qd=np.ones(6), outputs=["link6", "p_WB"], chunk=300, progress=False)
    got = sweep(UR5, spec, qd=np.ones(6), outputs=["link6", "p_WB"], chunk=300, scheduler="local", n_workers=2,
                progress=False)
    same(got, ref)
    assert got.manifest["scheduler"] == "a local Dask cluster of 2 worker processes"
    assert new_children(before) == []

    def stop(done, total):                 # an error in the caller's process, mid-sweep
        raise KeyError("stop here")

    with pytest.raises(KeyError, match="stop here"):
        sweep(UR5, spec, outputs=["link6.p"], chunk=300, scheduler="local", progress=stop)
    assert new_children(before) == []       # the cluster was closed on the way out


# ============================================================== the command line
def test_cli_out_dir_chunk_and_errors(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["sweep", "three_rps", "--range", "l1=1.0:1.4:5", "l2=0.9:1.1:3", "--set", "l3=0.8"]
    assert main(argv + ["-o", "a.csv", "--out-dir", "ws", "--chunk", "4"]) == 0
    out = capsys.readouterr().out
    assert out == ("wrote a.csv: 15 rows, 12 columns (theta1, l1, theta2, ...); "
                   "wrote ws: 15 samples, 3 fields (q, platform.p, converged) and manifest.json\n")
    ws = load_sweep("ws")
    assert ws.manifest["chunks"][-1] == {"index": 3, "start": 12, "stop": 15} and ws["converged"].all()
    rows = np.loadtxt("a.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(rows[:, :9], ws["q"])
    np.testing.assert_array_equal(rows[:, 9:], ws["platform.p"])
    assert main(argv + ["-o", "b.csv", "--chunk", "1"]) == 0                    # the chunk changes nothing
    assert open("b.csv").read() == open("a.csv").read()
    capsys.readouterr()
    for extra, words in ((["--out-dir", "ws", "--chunk", "0"], "--chunk must be at least 1"),
                         ([], "give -o CSV, --out-dir DIR, or both"),
                         (["--out-dir", "ws", "--workers", "2"], "--workers N")):
        assert main(argv + extra) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, err
    assert main(["sweep", "four_bar", "--range", "theta2=0:1:3", "--out-dir", "fb"]) == 2
    assert "follows one assembly mode" in capsys.readouterr().err


@pytest.mark.slow
def test_overwrite_removes_the_old_sweep_and_the_cli_asks_for_it(tmp_path):
    import subprocess
    import sys
    d = tmp_path / "s"
    q = np.random.default_rng(2).uniform(-1, 1, (20, 6))
    sweep(UR5, q, qd=np.ones(6), out_dir=d, progress=False)
    old = {p.name for p in d.iterdir()}
    assert {"manifest.json", "q.npy"} <= old and len(old) > 4
    sweep(UR5, q[:5], outputs=["q"], out_dir=d, overwrite=True, progress=False)
    assert {p.name for p in d.iterdir()} == {"manifest.json", "q.npy"}          # nothing of the old one left
    (d / "notes.txt").write_text("mine")                                       # not the sweep's: kept
    sweep(UR5, q[:5], outputs=["q"], out_dir=d, overwrite=True, progress=False)
    assert (d / "notes.txt").read_text() == "mine"
    cmd = [sys.executable, "-m", "linkwork", "sweep", "ur5", "--range", "q2=0:1:4", "q3=0:1:3", "--out-dir", str(d),
           "--quiet"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 2 and "already holds a sweep" in r.stderr and "--overwrite" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run(cmd + ["--overwrite"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert load_sweep(d).n == 12 and (d / "notes.txt").exists()


@pytest.mark.parametrize("bad", ["nope", "tcp://", "inproc://x", "http://127.0.0.1:9", "tcp://host:0",
                                 "tcp://host:70000", "host:", ":8786", "tcp://a b:1"])
def test_malformed_scheduler_addresses_are_refused_before_dask(bad):
    import time
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="not 'local' or an address"):
        sweep(UR5, np.zeros((3, 6)), scheduler=bad, progress=False)
    assert time.perf_counter() - t0 < 5


def test_well_formed_addresses_pass_the_check():
    from linkwork.sweep.plan import check_scheduler
    for ok in ("local", "tcp://127.0.0.1:8786", "tls://sched.example.org:8786", "10.0.0.2:8786", "tcp://[::1]:8786"):
        check_scheduler(ok)


@pytest.mark.slow
def test_a_scheduler_that_does_not_answer_is_one_clear_error():
    import socket
    s = socket.socket()
    s.bind(("127.0.0.1", 0))                      # a port nobody listens on (bound, not listening)
    port = s.getsockname()[1]
    try:
        with pytest.raises(InputError, match="no Dask scheduler answered"):
            sweep(UR5, np.zeros((3, 6)), scheduler=f"tcp://127.0.0.1:{port}", progress=False)
    finally:
        s.close()
