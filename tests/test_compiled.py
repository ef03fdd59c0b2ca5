"""linkwork.compiled: kernels generated for one model equal the reference recursion.

The generated program is the reference recursion run on SymPy symbols and reduced
by CSE, with constants below ``snap`` (1e-14) set to zero and products contracted
to fused multiply-adds: results agree with ``lw.kinematics`` to rounding
(~1e-15), and TOL = 1e-12 relative still catches any wrong term (O(1)).  Between
thread counts and chunk sizes every configuration runs the same code, so those
results must be bitwise equal.  Velocities and accelerations are also checked by
central differences of the kernel's own positions and velocities.  No timings are
asserted (benchmarks/ measure speed).

Compiling costs ~1–5 s per model and level, so the trees here are small.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import TOL_FD, central, erd_robots_dir

import linkwork as lw
from linkwork.errors import InputError
from linkwork.testing import random_state, random_tree

pytest.importorskip("numba")
from linkwork import compiled  # noqa: E402
from linkwork.compiled import compile_kinematics  # noqa: E402

TOL = 1e-12
FIELDS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")


def assert_same(kin, ref, fields=FIELDS):
    assert type(kin) is lw.Kinematics and kin.model is ref.model
    for f in fields:
        a, b = getattr(kin, f), getattr(ref, f)
        if b is None:
            assert a is None, f
            continue
        assert a.shape == b.shape and a.dtype == np.float64 and a.flags.c_contiguous, (f, a.shape, b.shape)
        scale = max(1.0, float(np.abs(b).max(initial=0.0)))
        err = float(np.abs(a - b).max(initial=0.0))
        assert err <= TOL * scale, f"{f}: max error {err:.3e} (scale {scale:.3g})"


TREES = [
    dict(n=1, seed=0),
    pytest.param(dict(n=7, seed=1, prismatic_fraction=0.3, fixed_fraction=0.2, post_fraction=0.4),
                 marks=pytest.mark.slow),                                                 # branching, all joint kinds
    pytest.param(dict(n=6, seed=5, prismatic_fraction=0.0, fixed_fraction=0.5, branching=0.0), marks=pytest.mark.slow),
]


@pytest.mark.parametrize("spec", TREES, ids=lambda s: f"n{s['n']}-s{s['seed']}")
def test_random_trees_all_levels(spec):
    m = random_tree(**spec)
    ck = compile_kinematics(m)
    q, qd, qdd = random_state(m, (17,), seed=spec["seed"] + 100)
    assert_same(ck(q), lw.kinematics(m, q))
    assert_same(ck(q, qd), lw.kinematics(m, q, qd))
    assert_same(ck(q, qd, qdd), lw.kinematics(m, q, qd, qdd))
    st = ck.stats["acc"]
    assert st["assignments"] > 0 and st["operations"] > 0 and "def kernel(" in st["source"]


@pytest.mark.slow
def test_finite_differences_of_the_kernels_own_results():
    """v = d/dt p and a = d/dt v of the compiled results themselves (world frame), and ω from Ṙ Rᵀ."""
    m = random_tree(6, seed=11, prismatic_fraction=0.4, post_fraction=0.5)
    ck = compile_kinematics(m)
    q, qd, qdd = random_state(m, (5,), seed=4)
    kin = ck(q, qd, qdd)
    dp = central(lambda *s: ck(*s).p_WB, q, qd, qdd)
    dv = central(lambda *s: ck(s[0], s[1]).v_WB_W, q, qd, qdd)
    dR = central(lambda *s: ck(s[0]).R_WB, q, qd, qdd)
    dw = central(lambda *s: ck(s[0], s[1]).w_WB_W, q, qd, qdd)
    W = dR @ np.swapaxes(kin.R_WB, -1, -2)
    w_fd = np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], axis=-1)
    for fd, got in ((dp, kin.v_WB_W), (dv, kin.a_WB_W), (w_fd, kin.w_WB_W), (dw, kin.alpha_WB_W)):
        assert np.abs(fd - got).max() <= TOL_FD * max(1.0, np.abs(got).max())


@pytest.mark.slow
@pytest.mark.parametrize("name", ["puma560", "ur5", "panda"])
def test_ready_robots(name):
    m = getattr(lw.mechanisms, name)()
    q, qd, qdd = random_state(m, (31,), seed=3)
    assert_same(compile_kinematics(m)(q, qd, qdd), lw.kinematics(m, q, qd, qdd))


@pytest.mark.slow
def test_ur5_urdf_equals_reference_and_fast_kernel():
    m = lw.load_urdf(erd_robots_dir() / "ur_description/urdf/ur5_robot.urdf")
    q, qd, qdd = random_state(m, (200,), seed=8)
    kin = compile_kinematics(m)(q, qd, qdd)
    assert_same(kin, lw.kinematics(m, q, qd, qdd))
    assert_same(kin, lw.fast_kinematics(m, q, qd, qdd))


@pytest.mark.slow
def test_batch_shapes_broadcast_and_empty_batches():
    m = lw.mechanisms.planar_3r(1.0, 0.6, 0.3)
    ck = compile_kinematics(m)
    q, qd, qdd = random_state(m, (2, 3), seed=1)
    kin = ck(q, qd[0], qdd[1, 2])                       # (2, 3, nq), (3, nq), (nq,)
    assert kin.p_WB.shape == (2, 3, m.n_bodies, 3)
    assert_same(kin, lw.kinematics(m, q, qd[0], qdd[1, 2]))
    assert ck(np.zeros((0, m.nq))).R_WB.shape == (0, m.n_bodies, 3, 3)
    assert_same(ck([0.1, 0.2, 0.3], {"theta1": 1.0, "theta2": 0.5, "theta3": -1.0}),
                lw.kinematics(m, [0.1, 0.2, 0.3], [1.0, 0.5, -1.0]))


@pytest.mark.slow
def test_threads_and_chunks_do_not_change_results_bitwise():
    m = lw.mechanisms.ur5()
    ck = compile_kinematics(m)
    q, qd, qdd = random_state(m, (5000,), seed=2)
    base = ck(q, qd, qdd, threads=1)
    for kw in (dict(threads=2), dict(threads=2, chunk=97), dict(threads=1, chunk=1000)):
        got = ck(q, qd, qdd, **kw)
        for f in FIELDS:
            assert np.array_equal(getattr(got, f), getattr(base, f)), (kw, f)
    # non-contiguous inputs are copied chunk by chunk, same numbers
    Q = np.asfortranarray(q)
    assert np.array_equal(ck(Q, qd, qdd, threads=2, chunk=333).a_WB_B, base.a_WB_B)


@pytest.mark.slow
def test_out_and_into_reuse_the_arrays():
    m = lw.mechanisms.puma560()
    ck = compile_kinematics(m)
    q, qd, qdd = random_state(m, (40,), seed=5)
    first = ck(q, qd, qdd)
    q2, qd2, qdd2 = random_state(m, (40,), seed=6)
    again = ck(q2, qd2, qdd2, out=first)
    assert again.a_WB_B is first.a_WB_B
    assert_same(again, lw.kinematics(m, q2, qd2, qdd2))
    one = ck(q[0], qd[0], qdd[0])
    for k in (1, 2):
        got = ck.into(one, q[k], qd[k], qdd[k])
        assert got is one
        assert_same(got, lw.kinematics(m, q[k], qd[k], qdd[k]))
    # a list, a (1, nq) row broadcast to the batch shape () is refused, wrong level refused
    assert_same(ck.into(one, list(q[3]), qd[3], qdd[3]), lw.kinematics(m, q[3], qd[3], qdd[3]))
    with pytest.raises(InputError, match="out holds the 'acc' level"):
        ck.into(one, q[0], qd[0])
    with pytest.raises(InputError, match="shape"):
        ck.into(one, q[:2], qd[0], qdd[0])
    with pytest.raises(InputError, match="shape"):                 # too short for the compiled one-configuration call
        ck.into(one, q[0], qd[0][:5].copy(), qdd[0])
    assert_same(ck.into(one, q[4].astype(np.float32), qd[4], qdd[4]),       # other dtypes: the general path
                lw.kinematics(m, q[4].astype(np.float32).astype(float), qd[4], qdd[4]))
    other = lw.mechanisms.ur5()
    with pytest.raises(InputError, match="earlier call of this compiled model"):
        ck.into(lw.kinematics(other, q[0], qd[0], qdd[0]), q[0], qd[0], qdd[0])
    with pytest.raises(InputError, match="earlier call of this compiled model"):
        ck(q, qd, qdd, out=lw.kinematics(other, q, qd, qdd))
    with pytest.raises(InputError, match="batch shape"):
        ck(*(x[:20].reshape(4, 5, -1) for x in (q, qd, qdd)), out=ck(q[:20], qd[:20], qdd[:20]))
    with pytest.raises(InputError, match="w_WB_B"):
        ck(q, qd, qdd, out=ck(q))
    pose = ck(q[:4])
    assert_same(ck.into(pose, q2[:4]), lw.kinematics(m, q2[:4]))


@pytest.mark.slow
def test_bad_input_is_named():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    ck = compile_kinematics(m)
    q = np.zeros((4, 3))
    bad = q.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InputError, match="qd"):
        ck(q, bad, q)
    with pytest.raises(InputError, match="q"):
        ck.into(ck(q[0]), np.array([0.0, np.inf, 0.0]))
    with pytest.raises(InputError, match="qdd"):                   # one configuration: the typed entry's path
        ck(q[0], q[0], np.array([0.0, 0.0, -np.inf]))
    single = ck(np.array([0.1, 0.2, 0.3]), np.array([1.0, -1.0, 0.5]))
    assert single.R_WB.flags.writeable and single.v_WB_B.shape == (m.n_bodies, 3)
    assert_same(single, lw.kinematics(m, [0.1, 0.2, 0.3], [1.0, -1.0, 0.5]))
    with pytest.raises(InputError, match="qdd was given without qd"):
        ck(q, None, q)
    with pytest.raises(InputError):
        ck(np.zeros((4, 2)))
    with pytest.raises(InputError, match="complex"):
        ck(q + 0j)
    with pytest.raises(InputError, match="chunk"):
        ck(q, chunk=0)
    with pytest.raises(InputError, match="level"):
        ck.kernel("jerk")
    with pytest.raises(InputError, match="SymPy"):
        compile_kinematics(lw.mechanisms.planar_3r())
    with pytest.raises(InputError, match="snap"):
        compile_kinematics(m, snap=-1.0)
    with pytest.raises(InputError, match="Model"):
        compile_kinematics("ur5")


@pytest.mark.slow
def test_generated_source_holds_no_user_text_and_is_cached_on_disk(tmp_path, monkeypatch):
    b = lw.ModelBuilder()
    evil = '"""; import os; os.system("false") #'
    b.add_body(evil, joint="R", q_name="x_" + "y" * 3)
    b.add_body("tool", evil, "fixed", xyz=(0.5, 0, 0))
    m = b.build()
    monkeypatch.setenv("LINKWORK_CACHE_DIR", str(tmp_path))
    ck = compiled.CompiledKinematics(m)
    src = ck.source("vel")
    assert evil not in src and "tool" not in src and "x_yyy" not in src
    files = list(tmp_path.glob("linkwork_compiled_*.py"))
    assert len(files) == 1 and files[0].read_text(encoding="utf-8") == src
    # an equal model made again finds the module already loaded (same kernel object)
    assert compiled.CompiledKinematics(m).kernel("vel") is ck.kernel("vel")
    q = np.array([0.4])
    assert_same(ck(q, [2.0]), lw.kinematics(m, q, [2.0]))


@pytest.mark.slow
def test_no_writable_cache_directory_still_works(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("LINKWORK_CACHE_DIR", str(blocker / "sub"))
    assert compiled.cache_dir() is None
    m = random_tree(3, seed=42)
    ck = compiled.CompiledKinematics(m, snap=0.0)
    q, qd, qdd = random_state(m, (3,), seed=0)
    assert_same(ck(q, qd, qdd), lw.kinematics(m, q, qd, qdd))


@pytest.mark.slow
def test_huge_angles_use_libm_and_blocks_of_sines_do_not_matter():
    """|q| ≥ 1e8 goes to libm (as the reference's np.sin); 300 configurations span three sin/cos blocks."""
    m = lw.mechanisms.planar_3r(1.0, 0.5, 0.25)
    ck = compile_kinematics(m)
    q, qd, qdd = random_state(m, (300,), seed=9)
    q[::7, 1] = 3.0e9 + q[::7, 1]
    q[5, 0] = -1.0e12
    got = ck(q, qd, qdd)
    ref = lw.kinematics(m, q, qd, qdd)
    assert_same(got, ref)
    for k in (0, 5, 127, 128, 299):                    # each configuration alone: the same numbers
        one = ck(q[k], qd[k], qdd[k])
        for f in FIELDS:
            assert np.array_equal(getattr(one, f), getattr(got, f)[k]), (k, f)
