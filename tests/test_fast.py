"""linkwork.fast: the compiled kernel equals the reference recursion, on every kind of tree.

The reference is ``lw.kinematics`` / ``lw.jacobian`` (NumPy, one call per body).
The kernel evaluates the same formulas in another order (R_PM distributed as
A + c (R_PJ − A) + s R_PJ[z]×, its own sin/cos), so results agree to rounding,
not bit for bit: with quantities of size ≲ 10 and ≲ 60 bodies the differences
are ~1e-14, and TOL = 1e-12 (relative to max(1, |reference|)) still catches any
wrong term, which would be O(1).  Between thread counts and chunk sizes the
kernel runs the same code on each configuration, so those results must be
*bitwise* equal.  No timings are asserted here (see benchmarks/).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import erd_robots_dir

import linkwork as lw
from linkwork.errors import InputError, ModelError
from linkwork.testing import random_state, random_tree

pytest.importorskip("numba")
from linkwork.engines.sincos import sincos_array  # noqa: E402
from linkwork.fast import fast_jacobian, fast_kinematics  # noqa: E402

TOL = 1e-12
FIELDS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")


def assert_same(kin, ref, fields=FIELDS):
    assert type(kin) is lw.Kinematics
    assert kin.model is ref.model
    for f in fields:
        a, b = getattr(kin, f), getattr(ref, f)
        if b is None:
            assert a is None, f
            continue
        assert a.shape == b.shape and a.dtype == np.float64, (f, a.shape, b.shape)
        assert a.flags.c_contiguous, f
        scale = max(1.0, float(np.abs(b).max(initial=0.0)))
        err = float(np.abs(a - b).max(initial=0.0))
        assert err <= TOL * scale, f"{f}: max error {err:.3e} (scale {scale:.3g})"


def assert_close(a, b):
    assert a.shape == b.shape
    scale = max(1.0, float(np.abs(b).max(initial=0.0)))
    err = float(np.abs(a - b).max(initial=0.0))
    assert err <= TOL * scale, f"max error {err:.3e}"


# ------------------------------------------------------------------ random trees
TREES = [
    dict(n=1, seed=0),
    dict(n=6, seed=1),
    dict(n=12, seed=2, branching=0.0),                              # a chain
    dict(n=15, seed=3, branching=0.8),                              # bushy
    dict(n=10, seed=4, prismatic_fraction=0.7, fixed_fraction=0.0),
    dict(n=10, seed=5, prismatic_fraction=0.0, fixed_fraction=0.5),
    dict(n=12, seed=6, post_fraction=1.0),                          # every body has T_MB
    dict(n=20, seed=7, prismatic_fraction=0.3, fixed_fraction=0.2, post_fraction=0.5),
    dict(n=40, seed=8),
    dict(n=60, seed=9, branching=0.5),
]


@pytest.mark.parametrize("spec", TREES, ids=lambda s: f"n{s['n']}-s{s['seed']}")
def test_random_trees_all_levels(spec):
    m = random_tree(**spec)
    q, qd, qdd = random_state(m, (23,), seed=spec["seed"] + 100)
    assert_same(fast_kinematics(m, q), lw.kinematics(m, q))
    assert_same(fast_kinematics(m, q, qd), lw.kinematics(m, q, qd))
    assert_same(fast_kinematics(m, q, qd, qdd), lw.kinematics(m, q, qd, qdd))


@pytest.mark.parametrize("seed", range(5))
def test_random_trees_jacobians(seed):
    m = random_tree(14, seed=seed + 20, prismatic_fraction=0.4, post_fraction=0.4)
    q, qd, _ = random_state(m, (9,), seed=seed)
    for frame in ("world", "body"):
        for body in (1, m.n_bodies // 2, -1):
            assert_close(fast_jacobian(m, q, body, frame=frame), lw.jacobian(m, q, body, frame=frame))
        r = np.array([0.3, -0.2, 0.5])
        assert_close(fast_jacobian(m, q, 3, r, frame=frame), lw.jacobian(m, q, 3, r, frame=frame))
        assert_close(fast_jacobian(m, q, point="f1", frame=frame), lw.jacobian(m, q, point="f1", frame=frame))
    # the same Jacobians from fast_kinematics, and J q̇ = [v; w] of the point (the definition)
    kin, J = fast_kinematics(m, q, qd, jacobian_of=[-1, "f2", (2, r)])
    assert J.shape == (9, 3, 6, m.nq)
    assert_close(J[:, 0], lw.jacobian(m, q, -1))
    assert_close(J[:, 1], lw.jacobian(m, q, point="f2"))
    assert_close(J[:, 2], lw.jacobian(m, q, 2, r))
    pk = lw.point_kinematics(kin, 2, r)
    assert_close(np.einsum("...ij,...j->...i", J[:, 2], qd), np.concatenate([pk.v, kin.w_WB_W[:, 2]], -1))


def test_jacobian_columns_off_the_path_are_zero():
    b = lw.ModelBuilder()
    b.add_body("a", joint="R")
    b.add_body("left", "a", "R", xyz=(1, 0, 0))
    b.add_body("right", "a", "P", xyz=(0, 1, 0), axis=(1, 0, 0))
    m = b.build()
    q = np.array([0.3, -0.4, 0.2])
    J = fast_jacobian(m, q, "left")
    assert np.all(J[:, m.q_position("q3")] == 0.0) and np.any(J[:, m.q_position("q2")] != 0.0)
    assert_close(J, lw.jacobian(m, q, "left"))


# ------------------------------------------------------------------ ready robots and URDF
READY = ["puma560", "stanford_arm", "scara", "ur5", "panda"]


@pytest.mark.parametrize("name", READY)
def test_ready_robots(name):
    m = getattr(lw.mechanisms, name)()
    q, qd, qdd = random_state(m, (31,), seed=3)
    assert_same(fast_kinematics(m, q, qd, qdd), lw.kinematics(m, q, qd, qdd))
    assert_close(fast_jacobian(m, q), lw.jacobian(m, q))


def test_planar_3r_numeric():
    m = lw.mechanisms.planar_3r(1.0, 0.7, 0.4)
    q, qd, qdd = random_state(m, (5,), seed=0)
    assert_same(fast_kinematics(m, q, qd, qdd), lw.kinematics(m, q, qd, qdd))


def _erd_robot(rel: str) -> Path:
    path = erd_robots_dir() / rel
    assert path.is_file(), path
    return path


@pytest.mark.parametrize("rel, mimic", [("ur_description/urdf/ur5_robot.urdf", "error"),
                                        ("talos_data/robots/talos_reduced.urdf", "independent")],
                         ids=["ur5-urdf", "talos"])
def test_urdf_robots(rel, mimic):
    m = lw.load_urdf(_erd_robot(rel), mimic=mimic)
    q, qd, qdd = random_state(m, (17,), seed=4)
    assert_same(fast_kinematics(m, q, qd, qdd), lw.kinematics(m, q, qd, qdd))
    kin, J = fast_kinematics(m, q, qd, qdd, jacobian_of=[-1, m.n_bodies // 2], frame="body")
    assert_close(J[:, 1], lw.jacobian(m, q, m.n_bodies // 2, frame="body"))


def test_only_fixed_joints():
    b = lw.ModelBuilder()
    b.add_body("a", joint="fixed", xyz=(1, 0, 0), rpy=(0.1, 0.2, 0.3))
    b.add_body("b", "a", "fixed", xyz=(0, 2, 0))
    m = b.build()
    q = np.zeros((4, 0))
    assert_same(fast_kinematics(m, q, q, q), lw.kinematics(m, q, q, q))
    assert fast_jacobian(m, q).shape == (4, 6, 0)


# ------------------------------------------------------------------ batch shapes, broadcasting, inputs
@pytest.mark.parametrize("batch", [(), (1,), (2, 3), (0,), (2, 1, 3)])
def test_batch_shapes(batch):
    m = random_tree(8, seed=11)
    q, qd, qdd = random_state(m, batch, seed=2)
    kin = fast_kinematics(m, q, qd, qdd)
    assert kin.batch_shape == batch and kin.R_WB.shape == batch + (m.n_bodies, 3, 3)
    assert_same(kin, lw.kinematics(m, q, qd, qdd))
    J = fast_jacobian(m, q)
    assert J.shape == batch + (6, m.nq)
    assert_close(J, lw.jacobian(m, q))


def test_broadcasting_and_noncontiguous_inputs():
    m = random_tree(9, seed=12)
    rng = np.random.default_rng(0)
    q = rng.normal(size=(2, 1, m.nq))
    qd = rng.normal(size=(m.nq,))                       # one q̇ for the whole batch
    qdd = rng.normal(size=(3, m.nq))
    kin = fast_kinematics(m, q, qd, qdd)
    assert kin.batch_shape == (2, 3)
    assert_same(kin, lw.kinematics(m, q, qd, qdd))
    big = rng.normal(size=(50, 2 * m.nq))[:, ::2]       # strided view
    assert_same(fast_kinematics(m, big, big[::-1]), lw.kinematics(m, big, big[::-1]))
    ro = np.array(big)
    ro.setflags(write=False)                            # read-only input
    assert_same(fast_kinematics(m, ro), lw.kinematics(m, ro))
    f32 = big.astype(np.float32)                        # converted to float64 first (the reference takes
    assert_same(fast_kinematics(m, f32), lw.kinematics(m, f32.astype(float)))   # sin of float32 in float32)


def test_lists_ints_and_mappings():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    assert_same(fast_kinematics(m, [0, 1, 2], [1, 0, 0]), lw.kinematics(m, [0, 1, 2], [1, 0, 0]))
    named = {"theta1": np.array([0.1, 0.2]), "theta2": 0.3, "theta3": np.array([0.0, -1.0])}
    assert_same(fast_kinematics(m, named), lw.kinematics(m, named))


def test_large_angles_use_libm():
    m = lw.mechanisms.puma560()
    q = np.array([[3e8, -7e9, 1e12, 2.5e8, -1e8, 5e15], [1e8 - 1, 0.5, -1e8 + 1, 2.0, 0.0, 1e-300]])
    assert_same(fast_kinematics(m, q), lw.kinematics(m, q))


def test_sincos_within_an_ulp_of_libm():
    rng = np.random.default_rng(5)
    x = np.concatenate([
        rng.uniform(-4, 4, 20000), rng.uniform(-1e4, 1e4, 20000), rng.uniform(-1e8, 1e8, 5000),
        np.arange(-40, 41) * (np.pi / 4), np.arange(-40, 41) * (np.pi / 2) + 1e-9,
        [0.0, -0.0, 1e-300, 5e-324, 1e-8, np.pi, 1e9, -3e12, 1e300],
    ])
    s, c = sincos_array(x)
    assert np.abs(s - np.sin(x)).max() <= 2.3e-16
    assert np.abs(c - np.cos(x)).max() <= 2.3e-16


# ------------------------------------------------------------------ chunks and threads
def test_chunks_and_threads_do_not_change_results():
    m = random_tree(16, seed=13, prismatic_fraction=0.3, post_fraction=0.3)
    n = 3 * 4096 + 37                                   # above the parallel threshold, ragged tail
    q, qd, qdd = random_state(m, (n,), seed=3)
    base, Jb = fast_kinematics(m, q, qd, qdd, jacobian_of=[-1, 5], threads=1, chunk=n)
    for threads, chunk in [(1, 1000), (2, 4096), (2, 999), (3, 64), (2, 1)]:
        kin, J = fast_kinematics(m, q, qd, qdd, jacobian_of=[-1, 5], threads=threads, chunk=chunk)
        for f in FIELDS:
            assert np.array_equal(getattr(kin, f), getattr(base, f)), (threads, chunk, f)
        assert np.array_equal(J, Jb), (threads, chunk)
    sample = slice(0, n, 97)                            # and the chunked result is still the reference's
    assert_same(lw.Kinematics(m, *[np.ascontiguousarray(getattr(base, f)[sample]) for f in FIELDS]),
                lw.kinematics(m, q[sample], qd[sample], qdd[sample]))


def test_parallel_with_broadcast_input_copies_chunks():
    m = lw.mechanisms.ur5()
    q, _, _ = random_state(m, (5000,), seed=1)
    qd = np.linspace(-1, 1, m.nq)                       # broadcast view: copied chunk by chunk
    kin = fast_kinematics(m, q, qd, threads=2, chunk=700)
    ref = fast_kinematics(m, q, np.broadcast_to(qd, q.shape).copy(), threads=1)
    for f in FIELDS[:4]:
        assert np.array_equal(getattr(kin, f), getattr(ref, f))


def test_out_reuses_the_arrays():
    m = random_tree(7, seed=14)
    q, qd, qdd = random_state(m, (40,), seed=1)
    q2, qd2, qdd2 = random_state(m, (40,), seed=2)
    kin = fast_kinematics(m, q, qd, qdd)
    again = fast_kinematics(m, q2, qd2, qdd2, out=kin)
    assert all(getattr(again, f) is getattr(kin, f) or np.shares_memory(getattr(again, f), getattr(kin, f))
               for f in FIELDS)
    assert_same(again, lw.kinematics(m, q2, qd2, qdd2))
    kj = fast_kinematics(m, q, jacobian_of=-1)
    kj2 = fast_kinematics(m, q2, jacobian_of=-1, out=kj)
    assert np.shares_memory(kj2[1], kj[1])
    assert_close(kj2[1], lw.jacobian(m, q2, -1))
    with pytest.raises(InputError, match="out: R_WB"):
        fast_kinematics(m, q2[:10], out=kin)                        # batch differs
    with pytest.raises(InputError, match="out: w_WB_B"):
        fast_kinematics(m, q2, qd2, out=fast_kinematics(m, q))      # fields differ
    with pytest.raises(InputError, match="same model"):
        fast_kinematics(random_tree(7, seed=14), q2, out=kin)     # an equal model, but another object


# ------------------------------------------------------------------ other linkwork functions take the result
def test_points_and_frames_on_the_fast_result():
    m = random_tree(10, seed=16)
    q, qd, qdd = random_state(m, (6,), seed=0)
    kin, ref = fast_kinematics(m, q, qd, qdd), lw.kinematics(m, q, qd, qdd)
    r = np.array([0.1, 0.2, -0.3])
    a, b = lw.point_kinematics(kin, 4, r), lw.point_kinematics(ref, 4, r)
    for x, y in ((a.p, b.p), (a.v, b.v), (a.a, b.a)):
        assert_close(x, y)
    fa, fb = lw.frame_kinematics(kin, "f1"), lw.frame_kinematics(ref, "f1")
    assert_close(fa.a_WF_F, fb.a_WF_F)
    assert_close(kin.a_WB_W, ref.a_WB_W)


# ------------------------------------------------------------------ bad input
def test_bad_inputs_raise_linkwork_errors():
    m = lw.mechanisms.ur5()
    q = np.zeros(6)
    with pytest.raises(InputError, match=r"shape \(\.\.\., 6\)"):
        fast_kinematics(m, np.zeros(5))
    with pytest.raises(InputError, match="NaN or infinite"):
        fast_kinematics(m, np.array([0, 0, np.nan, 0, 0, 0.0]))
    with pytest.raises(InputError, match=r"qd contains NaN or infinite values \(first at index \[1, 4\]\)"):
        qd = np.zeros((3, 6))
        qd[1, 4] = np.inf
        fast_kinematics(m, np.zeros((3, 6)), qd)
    with pytest.raises(InputError, match="qdd contains NaN"):
        fast_kinematics(m, q, q, np.full(6, -np.inf))
    with pytest.raises(InputError, match="NaN"):                     # caught in a parallel run too
        big = np.zeros((9000, 6))
        big[8999, 0] = np.nan
        fast_kinematics(m, big, threads=2)
    with pytest.raises(InputError, match="qdd was given without qd"):
        fast_kinematics(m, q, None, q)
    with pytest.raises(InputError, match="do not broadcast"):
        fast_kinematics(m, np.zeros((2, 6)), np.zeros((3, 6)))
    with pytest.raises(InputError, match="complex"):
        fast_kinematics(m, q + 1e-20j)
    with pytest.raises(InputError, match="must hold numbers|must be numbers"):
        fast_kinematics(m, np.array(["a"] * 6))
    p3 = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)                        # names left out are 0, as in lw.kinematics
    np.testing.assert_array_equal(fast_kinematics(p3, {"theta2": 0.4}).p_WB, fast_kinematics(p3, [0.0, 0.4, 0.0]).p_WB)
    for bad in (0, -1, 2.5, True, "4"):
        with pytest.raises(InputError, match="chunk must be a positive integer"):
            fast_kinematics(m, q, chunk=bad)
        with pytest.raises(InputError, match="threads must be a positive integer or None"):
            fast_kinematics(m, q, threads=bad)
    with pytest.raises(InputError, match="frame must be 'world' or 'body'"):
        fast_jacobian(m, q, frame="local")
    with pytest.raises(InputError, match="frame must be 'world' or 'body'"):
        fast_kinematics(m, q, jacobian_of=-1, frame="W")
    with pytest.raises(ModelError, match="no body named 'nope'"):
        fast_jacobian(m, q, "nope")
    with pytest.raises(InputError, match="3 finite real numbers"):
        fast_jacobian(m, q, -1, np.zeros((4, 3)))
    with pytest.raises(InputError, match="empty list"):
        fast_kinematics(m, q, jacobian_of=[])
    with pytest.raises(InputError, match="must be a linkwork Model"):
        fast_kinematics("ur5", q)
    with pytest.raises(InputError, match="out must be a result"):
        fast_kinematics(m, q, out=np.zeros(3))


def test_symbolic_is_refused_with_a_pointer_to_the_reference():
    import sympy as sp

    m = lw.mechanisms.planar_3r()                       # symbolic lengths l1, l2, l3
    assert m.is_symbolic
    with pytest.raises(InputError, match="lw.kinematics"):
        fast_kinematics(m, [0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="lw.kinematics"):
        fast_jacobian(m, [0.0, 0.0, 0.0])
    th = sp.symbols("t1:4")
    with pytest.raises(InputError, match="SymPy.*lw.kinematics"):
        fast_kinematics(lw.mechanisms.planar_3r(1.0, 1.0, 1.0), list(th))


# ------------------------------------------------------------------ numba stays optional
@pytest.mark.slow
def test_import_linkwork_without_numba_and_a_clear_error():
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np, linkwork as lw\n"
        "from linkwork.fast import fast_kinematics\n"
        "m = lw.mechanisms.ur5(); lw.kinematics(m, np.zeros(6))\n"
        "try:\n"
        "    fast_kinematics(m, np.zeros(6))\n"
        "except ImportError as e:\n"
        "    assert 'pip install numba' in str(e) and 'lw.kinematics' in str(e), e\n"
        "    print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr
