"""linkwork.engines: the generated generic kernel is what its generator prints, the tables it reads are the
model's quantities at the layout's columns, one engine= keyword chooses among engines that agree, and the
batch driver splits work without changing it.

Equality of the engines with the reference on random trees, ready robots and URDFs, bitwise results
across threads and chunks, out= buffers and bad inputs are tests/test_fast.py and tests/test_compiled.py;
here the floor itself.  Tolerances as there: 1e-12 relative (differences are rounding, ~1e-15; a wrong
term is O(1)).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

import linkwork as lw
from linkwork import codegen, engines, printers, symbolic
from linkwork.engines import driver, generate, layout
from linkwork.errors import InputError
from linkwork.joints import CODES, JOINTS, PRIMITIVE
from linkwork.kinematics import BodyConstants
from linkwork.kinematics import kinematics as reference
from linkwork.testing import random_state, random_tree

TOL = 1e-12
FIELDS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")


def assert_same(a, b):
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert (x is None) == (y is None), f
        if y is not None:
            assert x.shape == y.shape, f
            assert np.abs(x - y).max(initial=0.0) <= TOL * max(1.0, np.abs(y).max(initial=0.0)), f


# ------------------------------------------------------------------ the generated kernel
def test_checked_in_kernel_is_what_the_generator_prints_now():
    """Edit the body step, the joint room or the layout, and this fails until
    `python -m linkwork.engines.generate` has rewritten the kernel."""
    assert generate.KERNEL_FILE.read_text(encoding="utf-8") == generate.generic_source()


def test_every_joint_case_of_the_joint_room_is_a_branch():
    src = generate.generic_source()
    assert layout.CASES == tuple((jt, post) for jt in sorted(PRIMITIVE, key=CODES.get) for post in (False, True))
    for n, (jt, post) in enumerate(layout.CASES):
        desc = f"{jt} joint, {'with' if post else 'no'} post placement"
        assert f"# {desc}: body_step(parent P, {jt!r}, constants of i, {post})" in src
        assert (f"# {desc}: w = R_WB w_B" in src) == (JOINTS[jt].dof > 0)     # a Jacobian column per moving case
    assert "_kernel_py" not in src and "C[i, " not in src                      # no hand kernel, no magic offsets
    for name, cols in layout.LAYOUT.items():
        assert f"AT_{name.upper()} = {cols.start}\n" in src


@pytest.mark.slow
def test_generator_is_deterministic_and_reads_only_what_each_case_uses():
    a, b = generate.generic_source(), generate.generic_source()
    assert a == b
    fixed = a.split("# fixed joint, no post placement")[1].split("elif case ==")[0]
    assert "sincos(" not in fixed and "qd[kq, j]" not in fixed                # a fixed joint reads no input
    prismatic = a.split("# P joint, no post placement: body_step")[1].split("elif case ==")[0]
    assert "d = q[kq, j]" in prismatic and "sincos(" not in prismatic


# ------------------------------------------------------------------ the layout
def test_layout_is_the_body_constants_in_order_without_gaps():
    assert tuple(layout.LAYOUT) == BodyConstants._fields
    at = 0
    for name, cols in layout.LAYOUT.items():
        assert cols.start == at and cols.stop - cols.start == int(np.prod(layout.CONSTANT_SHAPES[name]))
        at = cols.stop
    assert at == layout.WIDTH


def test_tables_hold_the_models_named_quantities():
    m = random_tree(9, seed=3, prismatic_fraction=0.3, fixed_fraction=0.2, post_fraction=0.5)
    t = layout.body_tables(m)
    assert layout.body_tables(m) is t                                            # once per model
    model_field = {"z": m.axis, "R_PJ": m.R_PJ, "p_PJ": m.p_PJ, "u": m.axis_P, "A": m.rod_A, "B": m.rod_B,
                   "K": m.rod_K, "R_MB": m.R_MB, "p_MB": m.p_MB, "h": m.pitch,
                   "qs": m.q_scale, "qo": m.q_offset}
    for i in range(1, m.n_bodies):
        for name, cols in layout.LAYOUT.items():
            assert np.array_equal(t.consts[i, cols], np.asarray(model_field[name][i], float).ravel()), (i, name)
        parent, case, q_col = t.bodies[i]
        assert parent == m.parent[i] and layout.CASES[case] == (m.joint_type[i], bool(m.has_post[i]))
        assert q_col == max(m.q_index[i], 0)
    with pytest.raises(InputError, match="SymPy constants"):
        layout.body_tables(lw.mechanisms.planar_3r())


def test_target_tables_list_the_moving_joints_on_the_path():
    b = lw.ModelBuilder()
    b.add_body("a", joint="R")
    b.add_body("f", "a", "fixed", xyz=(1, 0, 0))
    b.add_body("c", "f", "P", axis=(1, 0, 0))
    b.add_body("side", "a", "R", xyz=(0, 1, 0))
    m = b.build()
    targets, points = layout.target_tables(m, ["c", ("side", (0.5, 0.0, 0.0))], "body")
    head = len(layout.TARGET_COLUMNS)
    body, local, n = targets[0, :head]
    assert (body, local, n) == (m.body_index("c"), 1, 2)
    assert targets[0, head:head + n].tolist() == [m.body_index("a"), m.body_index("c")]
    assert targets[1, head:head + targets[1, 2]].tolist() == [m.body_index("a"), m.body_index("side")]
    assert points.tolist() == [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]


# ------------------------------------------------------------------ one engine= keyword
def test_engine_names_aliases_and_unknown():
    assert [engines.engine_name(e) for e in ("auto", "numpy", "generic", "generated", "fast", "compiled")] == \
        ["auto", "numpy", "generic", "generated", "generic", "generated"]
    for bad in ("numba", "", None, 3):
        with pytest.raises(InputError, match="'auto', 'numpy', 'generic', 'generated'"):
            engines.engine_name(bad)
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="engine must be one of"):
        engines.kinematics(m, [0.0, 0.0, 0.0], engine="turbo")
    with pytest.raises(InputError, match="engine must be one of"):
        engines.jacobian(m, [0.0, 0.0, 0.0], engine="turbo")


def test_auto_chooses_as_documented():
    m = lw.mechanisms.ur5()
    big, small = np.zeros((engines.AUTO_MIN, 6)), np.zeros((engines.AUTO_MIN - 1, 6))
    choose = engines.choose_engine
    assert choose(m, "auto", big) == "generic" and choose(m, "auto", small) == "numpy"
    assert choose(m, "auto", np.zeros((64, 1, 6)), np.zeros((64, 6))) == "generic"      # the broadcast batch counts
    assert choose(m, "auto", big + 0j) == "numpy"                                      # complex: complex step
    assert choose(m, "auto", list(sp.symbols("a:6"))) == "numpy"                       # SymPy input
    assert choose(lw.mechanisms.planar_3r(), "auto", np.zeros((5000, 3))) == "numpy"   # symbolic model
    assert choose(m, "generated", small) == "generated" and choose(m, "numpy", big) == "numpy"


@pytest.mark.slow
def test_every_engine_gives_the_reference():
    m = random_tree(7, seed=21, prismatic_fraction=0.3, fixed_fraction=0.2, post_fraction=0.4)
    q, qd, qdd = random_state(m, (engines.AUTO_MIN + 3,), seed=5)
    ref = reference(m, q, qd, qdd)
    for e in ("auto", "numpy", "generic", "generated", "fast", "compiled"):
        assert_same(engines.kinematics(m, q, qd, qdd, engine=e), ref)
    assert_same(engines.kinematics(m, q[:5], engine="generic"), engines.kinematics(m, q[:5], engine="numpy"))
    Jref = engines.jacobian(m, q[:50], 4, (0.1, 0.2, 0.3), "body", engine="numpy")
    for e in ("auto", "generic", "generated"):
        J = engines.jacobian(m, q[:50], 4, (0.1, 0.2, 0.3), "body", engine=e)
        assert np.abs(J - Jref).max() <= TOL * max(1.0, np.abs(Jref).max())


def test_symbolic_and_complex_go_to_the_reference():
    m = lw.mechanisms.planar_3r()
    q, qd, _ = symbolic.joint_symbols(m)
    kin = engines.kinematics(m, q, qd)
    assert kin.v_WB_B.dtype == object
    mn = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    z = np.array([0.1, 0.2, 0.3]) + 1e-20j
    assert engines.kinematics(mn, z).p_WB.dtype.kind == "c"
    with pytest.raises(InputError, match="complex"):
        engines.kinematics(mn, z, engine="generic")
    r = sp.Symbol("r")
    J = engines.jacobian(mn, [0.0, 0.0, 0.0], point=[r, 0, 0])                         # a symbolic point: numpy
    assert J.dtype == object


def test_numpy_engine_writes_into_out():
    m = lw.mechanisms.puma560()
    q, qd, qdd = random_state(m, (20,), seed=1)
    q2, qd2, qdd2 = random_state(m, (20,), seed=2)
    out = engines.kinematics(m, q, qd, qdd, engine="generic")
    got = engines.kinematics(m, q2, qd2, qdd2, engine="numpy", out=out)
    assert got is out
    assert_same(got, engines.kinematics(m, q2, qd2, qdd2, engine="numpy"))
    with pytest.raises(InputError, match="out: w_WB_B"):
        engines.kinematics(m, q2, engine="numpy", out=engines.kinematics(m, q, qd, engine="numpy"))


@pytest.mark.slow
def test_without_numba_auto_is_numpy_and_named_engines_say_why():
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np, linkwork as lw\n"
        "from linkwork import engines\n"
        "m = lw.mechanisms.ur5(); q = np.zeros((5000, 6))\n"
        "assert engines.choose_engine(m, 'auto', q) == 'numpy'\n"
        "assert engines.kinematics(m, q).p_WB.shape == (5000, m.n_bodies, 3)\n"
        "try:\n"
        "    engines.kinematics(m, q, engine='generic')\n"
        "except ImportError as e:\n"
        "    assert 'pip install numba' in str(e), e\n"
        "    print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr


# ------------------------------------------------------------------ the batch driver
def test_batch_inputs_broadcast_and_refuse():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    b = driver.batch_inputs(m, np.zeros((2, 1, 3)), np.ones(3), np.zeros((4, 3)))
    assert b.shape == (2, 4) and b.size == 8 and [r.shape for r in b.rows] == [(8, 3)] * 3
    assert driver.batch_inputs(m, [0, 1, 2]).q.dtype == np.float64
    with pytest.raises(InputError, match="do not broadcast"):
        driver.batch_inputs(m, np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(InputError, match="qdd was given without qd"):
        driver.batch_inputs(m, np.zeros(3), None, np.zeros(3))


def test_run_chunks_covers_the_batch_once_in_aligned_tasks():
    seen = []
    total = driver.run_chunks(10_000, 3000, 3, lambda lo, hi: (seen.append((lo, hi)), float(hi - lo))[1])
    assert total == 10_000.0
    seen.sort()
    assert seen[0][0] == 0 and seen[-1][1] == 10_000 and all(a[1] == b[0] for a, b in zip(seen, seen[1:]))
    assert all((hi - lo) % driver.SPLIT_ALIGN == 0 for lo, hi in seen[:-1])
    small = []
    driver.run_chunks(100, 30, 4, lambda lo, hi: small.append((lo, hi)) or 0.0)    # below PARALLEL_MIN: in order
    assert small == [(0, 30), (30, 60), (60, 90), (90, 100)]


def test_result_arrays_check_out_buffers():
    shapes = [(4, 3), None]
    fresh = driver.result_arrays(None, shapes, ("a", "b"))
    assert fresh[0].shape == (4, 3) and fresh[1] is None
    assert driver.result_arrays([fresh[0], None], shapes, ("a", "b"))[0] is fresh[0]
    with pytest.raises(InputError, match="out: a must be"):
        driver.result_arrays([np.zeros((4, 3), np.float32), None], shapes, ("a", "b"))
    with pytest.raises(InputError, match="out: a must be"):
        driver.result_arrays([np.zeros((3, 4)).T, None], shapes, ("a", "b"))


# ------------------------------------------------------------------ one set of printers
def test_one_set_of_printers():
    assert codegen.NumpyCode is printers.NumpyCode and codegen.MathCode is printers.MathCode
    assert symbolic.NumpyCode is printers.NumpyCode                     # lambdify prints with it
    x = sp.Symbol("x")
    f = symbolic.lambdify(x, 1 / x + sp.Float(0.1))
    assert f(np.array([4.0])).tolist() == [0.35]
    assert printers.MathCode().doprint(sp.Float(0.1) * x) == "0.1*x"


def test_jacobian_target_tables_are_memoised_per_model_and_keyed_on_their_values():
    from linkwork.engines import layout

    m = lw.mechanisms.puma560()
    spec = [(3, (0.1, 0.2, 0.3)), "link6"]
    first = layout.target_tables(m, spec, "world")
    assert layout.target_tables(m, [(3, np.array([0.1, 0.2, 0.3])), "link6"], "world") is first
    fresh = layout.make_target_tables(m, spec, "world")
    assert all(np.array_equal(a, b) for a, b in zip(first, fresh))
    moved = layout.target_tables(m, [(3, (0.1, 0.2, 0.4)), "link6"], "world")
    assert moved is not first and moved[1][0, 2] == 0.4
    local = layout.target_tables(m, spec, "body")
    assert local is not first and not np.array_equal(local[0], first[0])
    assert layout.target_tables(lw.mechanisms.puma560(), spec, "world") is not first     # another model
