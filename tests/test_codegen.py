"""Code generation from the symbolic recursion (linkwork.codegen).

Every generated function is checked against the reference path — ``lw.kinematics``
followed by ``lw.point_kinematics`` / ``lw.frame_kinematics`` / ``lw.jacobian`` —
on random batches, to 1e-12 (observed: a few 1e-15; SymPy only reorders the
recursion's sums and products, so the two agree to rounding).  The operation
counts are computed, not asserted from memory; the C source is compiled with gcc.
"""

from __future__ import annotations

import ast
import ctypes
import functools
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import sympy as sp

import linkwork as lw
from linkwork.codegen import OUTPUTS, derive
from linkwork.errors import InputError, LinkworkError, ModelError
from linkwork.testing import random_state, random_tree

ALL = tuple(OUTPUTS)
TOL = 1e-12


# ----------------------------------------------------------------------------- reference
def reference(model, q, qd, qdd, body=None, point=None, frame="world"):
    """The outputs from the library's numeric path, independently of codegen."""
    kin = lw.kinematics(model, q, qd, qdd)
    if qd is None:                                       # poses only
        b = model.frame(point).body if isinstance(point, str) else model.body_index(-1 if body is None else body)
        r = model.frame(point).p_BF if isinstance(point, str) else np.zeros(3) if point is None else point
        return dict(R=kin.R_WB[..., b, :, :], p=lw.point_kinematics(kin, b, r).p)
    if isinstance(point, str):
        f = model.frame(point)
        b = f.body
        fk = lw.frame_kinematics(kin, point)
        if frame == "world":
            pk = lw.point_kinematics(kin, b, f.p_BF)
            return dict(R=fk.R_WF, p=fk.p_WF, w=kin.w_WB_W[..., b, :], v=pk.v, alpha=kin.alpha_WB_W[..., b, :],
                        a=pk.a, J=lw.jacobian(model, q, point=point))
        Jb = lw.jacobian(model, q, point=point, frame="body")
        R_FB = f.R_BF.T
        return dict(R=fk.R_WF, p=fk.p_WF, w=fk.w_WF_F, v=fk.v_WF_F, alpha=fk.alpha_WF_F, a=fk.a_WF_F,
                    J=np.concatenate([R_FB @ Jb[..., :3, :], R_FB @ Jb[..., 3:, :]], axis=-2))
    b = model.body_index(-1 if body is None else body)
    r = np.zeros(3) if point is None else np.asarray(point, dtype=float)
    world = frame == "world"
    pk = lw.point_kinematics(kin, b, r, expressed_in="world" if world else model.names[b])
    return dict(R=kin.R_WB[..., b, :, :], p=pk.p, v=pk.v, a=pk.a,
                w=(kin.w_WB_W if world else kin.w_WB_B)[..., b, :],
                alpha=(kin.alpha_WB_W if world else kin.alpha_WB_B)[..., b, :],
                J=lw.jacobian(model, q, body=b, point=r, frame="world" if world else "body"))


def assert_matches(d, outs, ref, tol=TOL):
    assert len(outs) == len(d.outputs)
    for name, got in zip(d.outputs, outs):
        want = np.asarray(ref[name], dtype=float)
        assert got.shape == want.shape, name
        err = np.max(np.abs(got - want))
        assert err <= tol, f"{name}: max error {err:.3e}"


# ----------------------------------------------------------------------------- cases
# (seed, n bodies, body, point, frame, outputs): trees with R, P, fixed joints, branches, post placements
RANDOM_CASES = [
    (0, 6, None, None, "world", ALL),
    (2, 6, 4, [0.1, -0.2, 0.3], "local", ("R", "p", "w", "v", "alpha", "a")),
    (3, 5, None, "f1", "world", ALL),
    (5, 4, None, "f1", "local", ALL),
]


@functools.lru_cache(maxsize=None)
def derived_random(i):
    seed, n, body, point, frame, outs = RANDOM_CASES[i]
    m = random_tree(n, seed=seed)
    return m, derive(m, outs, body=body, point=None if point is None else (point if isinstance(point, str)
                                                                          else list(point)), frame=frame)


@functools.lru_cache(maxsize=None)
def derived_puma():
    return derive(lw.mechanisms.puma560(), ("p", "v", "a"))


@functools.lru_cache(maxsize=None)
def derived_planar_symbolic():
    return derive(lw.mechanisms.planar_3r(), ("R", "p", "w", "v", "alpha", "a", "J"))


def symbolic_puma():
    """PUMA 560 with its lengths as symbols (exact twists ±π/2): numbers for them give puma560()."""
    d1, a2, a3, d3, d4 = sp.symbols("d1 a2 a3 d3 d4", real=True)
    pi2 = sp.pi / 2
    rows = [dict(d=d1, a=0, alpha=pi2), dict(d=0, a=a2, alpha=0), dict(d=d3, a=a3, alpha=-pi2),
            dict(d=d4, a=0, alpha=pi2), dict(d=0, a=0, alpha=-pi2), dict(d=0, a=0, alpha=0)]
    return lw.from_dh(rows, "standard"), dict(d1=0.672, a2=0.4318, a3=0.0203, d3=0.15005, d4=0.4318)


# ----------------------------------------------------------------------------- equality with the reference
@pytest.mark.slow
@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("i", range(len(RANDOM_CASES)))
def test_random_trees_match_reference(i, backend):
    if backend == "numba":
        pytest.importorskip("numba")
    seed, n, body, point, frame, outs = RANDOM_CASES[i]
    m, d = derived_random(i)
    assert len(m.ancestors(d.body)) >= 4, "the case must exercise a real chain (>= 3 joints to the target)"
    q, qd, qdd = random_state(m, (4, 3), seed=100 + i)
    f = d.to_function(backend)
    assert_matches(d, f(q, qd, qdd), reference(m, q, qd, qdd, body, point, frame))


@pytest.mark.parametrize("backend", ["numpy", pytest.param("numba", marks=pytest.mark.slow)])
def test_puma560_tip_matches_reference(backend):
    if backend == "numba":
        pytest.importorskip("numba")
    m = lw.mechanisms.puma560()
    d = derived_puma()
    q, qd, qdd = random_state(m, (50,), seed=7, scale=2.0)
    f = d.to_function(backend)
    assert f.inputs == ("q", "qd", "qdd") and f.params == ()
    assert_matches(d, f(q, qd, qdd), reference(m, q, qd, qdd))
    p, v, a = f(q[0], qd[0], qdd[0])                       # one configuration: shape (3,)
    assert p.shape == v.shape == a.shape == (3,)


@pytest.mark.parametrize("backend", ["numpy", pytest.param("numba", marks=pytest.mark.slow)])
def test_planar_3r_numeric_lengths(backend):
    if backend == "numba":
        pytest.importorskip("numba")
    m = lw.mechanisms.planar_3r(0.9, 0.6, 0.35)
    d = derive(m, ALL)
    assert d.params == ()
    q, qd, qdd = random_state(m, (2, 5), seed=3)
    assert_matches(d, d.to_function(backend)(q, qd, qdd), reference(m, q, qd, qdd))


@pytest.mark.parametrize("backend", ["numpy", pytest.param("numba", marks=pytest.mark.slow)])
def test_symbolic_lengths_become_arguments(backend):
    if backend == "numba":
        pytest.importorskip("numba")
    d = derived_planar_symbolic()
    assert [str(s) for s in d.params] == ["l1", "l2", "l3"]
    f = d.to_function(backend)
    assert f.params == ("l1", "l2", "l3")
    L = (1.1, 0.7, 0.5)
    m = lw.mechanisms.planar_3r(*L)
    q, qd, qdd = random_state(m, (6,), seed=4)
    assert_matches(d, f(q, qd, qdd, *L), reference(m, q, qd, qdd))
    # lengths batched with the configurations: each row its own arm
    lengths = np.random.default_rng(5).uniform(0.2, 2.0, (6, 3))
    outs = f(q, qd, qdd, lengths[:, 0], lengths[:, 1], lengths[:, 2])
    for k in range(6):
        mk = lw.mechanisms.planar_3r(*lengths[k])
        ref = reference(mk, q[k], qd[k], qdd[k])
        assert_matches(d, [o[k] for o in outs], ref)


def test_symbolic_puma_under_10_s_and_equal_to_numeric_puma():
    m, vals = symbolic_puma()
    d = derive(m, ("p", "v", "a"))
    assert sum(d.timings.values()) < 10.0, d.timings             # the budget for the 6-DOF tip v, a
    assert {str(s) for s in d.params} == set(vals)
    ops = d.count_ops()
    assert ops.after * 10 < ops.before, ops
    f = d.to_function()
    num = lw.mechanisms.puma560()
    q, qd, qdd = random_state(num, (20,), seed=8)
    assert_matches(d, f(q, qd, qdd, *[vals[str(s)] for s in d.params]), reference(num, q, qd, qdd))


@pytest.mark.slow
def test_symbolic_point_coordinates_are_parameters():
    x, y = sp.symbols("x y", real=True)
    m = lw.mechanisms.puma560()
    d = derive(m, ("p", "v", "a"), point=[x, 0, y])
    assert d.params == (x, y)
    q, qd, qdd = random_state(m, (5,), seed=9)
    assert_matches(d, d.to_function()(q, qd, qdd, 0.1, -0.3), reference(m, q, qd, qdd, point=[0.1, 0.0, -0.3]))


@pytest.mark.slow
def test_only_the_needed_inputs_are_arguments():
    m = lw.mechanisms.puma560()
    assert derive(m, ("p", "R")).inputs == ("q",)
    assert derive(m, ("w",)).inputs == ("q", "qd")
    q = random_state(m, (3,), seed=1)[0]
    p, R = derive(m, ("p", "R")).to_function()(q)
    ref = reference(m, q, None, None)
    np.testing.assert_allclose(p, ref["p"], rtol=0, atol=TOL)
    np.testing.assert_allclose(R, ref["R"], rtol=0, atol=TOL)


def test_numpy_function_keeps_complex_input_complex_step_gives_the_velocity():
    """p along q + i h q̇: Im p / h = ṗ = v, from the generated p alone (h = 1e-20: exact to rounding)."""
    m = lw.mechanisms.puma560()
    d = derive(m, ("p", "v"))
    f = d.to_function()
    q, qd, _ = random_state(m, (10,), seed=11)
    h = 1e-20
    (pc, _vc) = f(q + 1j * h * qd, qd)
    _, v = f(q, qd)
    np.testing.assert_allclose(pc.imag / h, v, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_simplify_names_angle_sums_and_stays_equal():
    m = lw.mechanisms.planar_3r()
    d = derive(m, ("p", "v", "a"), simplify=True)
    defs = {str(s): e for s, e in d.program}
    th1, th2, th3 = (sp.Symbol(f"theta{k}", real=True) for k in (1, 2, 3))
    assert defs["s12"] == sp.sin(th1 + th2) and defs["c123"] == sp.cos(th1 + th2 + th3)
    assert d.count_ops().after < derived_planar_symbolic().count_ops().after
    L = (0.8, 0.5, 0.3)
    mn = lw.mechanisms.planar_3r(*L)
    q, qd, qdd = random_state(mn, (7,), seed=12)
    assert_matches(d, d.to_function()(q, qd, qdd, *L), reference(mn, q, qd, qdd))


@pytest.mark.slow
def test_numba_parallel_kernel():
    pytest.importorskip("numba")
    m = lw.mechanisms.planar_3r(1.0, 0.5, 0.25)
    d = derive(m, ("p", "a"))
    q, qd, qdd = random_state(m, (300,), seed=13)
    assert_matches(d, d.to_function("numba", parallel=True)(q, qd, qdd), reference(m, q, qd, qdd))


# ----------------------------------------------------------------------------- the program itself
def test_op_count_drops_and_program_equals_plain_expressions():
    d = derived_puma()
    ops = d.count_ops()
    assert ops.after < ops.before and ops.ratio > 10, ops
    # substituting the program back gives the plain symbolic run's expressions exactly (an identity, not
    # a trigonometric simplification: expand(difference) is 0)
    dp = derived_planar_symbolic()
    back = dp.expressions()
    for k in dp.outputs:
        for e1, e2 in zip(back[k].flat, dp.raw[k].flat):
            assert sp.expand(e1 - e2) == 0, k


def test_program_is_straight_line_and_only_sin_cos():
    d = derived_puma()
    known = set(d.q) | set(d.qd) | set(d.qdd)
    for s, e in d.program:
        assert e.free_symbols <= known, s                       # only inputs and earlier assignments
        assert all(f.func in (sp.sin, sp.cos) for f in e.atoms(sp.Function))
        known.add(s)
    assert [str(s) for s, _ in d.program[:2]] == ["s1", "c1"]


@pytest.mark.slow
def test_snap_removes_rounding_litter():
    m = lw.mechanisms.puma560()
    snapped, plain = derived_puma(), derive(m, ("p", "v", "a"), snap=0)
    assert any(abs(float(f)) < 1e-14 for e in plain.raw["a"].flat for f in e.atoms(sp.Float))
    assert not any(abs(float(f)) < 1e-14 for e in snapped.raw["a"].flat for f in e.atoms(sp.Float))
    assert snapped.count_ops().after < plain.count_ops().after
    q, qd, qdd = random_state(m, (10,), seed=14)
    for a, b in zip(snapped.to_function()(q, qd, qdd), plain.to_function()(q, qd, qdd)):
        np.testing.assert_allclose(a, b, rtol=0, atol=TOL)


def test_snap_in_symbolic_constants():
    """Object-array constants (a symbol next to rounding litter) are snapped too, real ones kept."""
    l = sp.Symbol("l", positive=True)
    b = lw.ModelBuilder()
    b.add_body("a", "ground", "R", axis=(0, 1, 0))
    b.add_body("b", "a", "R", xyz=(l, 3e-17, 2e-9))
    b.add_body("tip", "b", "fixed", xyz=(l, 0, 0))
    d = derive(b.build(), ("p", "a"))
    floats = {float(f) for e in d.raw["p"].flat for f in e.atoms(sp.Float)}
    assert floats and all(abs(x) > 1e-14 for x in floats) and 2e-9 in floats, floats


def test_snap_keeps_small_but_real_constants():
    """A 1e-9 m link is geometry, not rounding: it must survive the default snap (1e-14)."""
    m = lw.mechanisms.planar_3r(1.0, 1e-9, 1.0)
    d = derive(m, ("p", "v"))
    q, qd, _ = random_state(m, (5,), seed=17)
    ref = reference(m, q, qd, np.zeros_like(q))
    assert_matches(d, d.to_function()(q, qd), ref, tol=1e-15)   # dropping the 1e-9 would err by ~1e-9


def test_latex_has_one_line_per_assignment_and_output():
    d = derived_planar_symbolic()
    tex = d.latex()
    assert tex.startswith("\\begin{aligned}") and tex.endswith("\\end{aligned}")
    assert tex.count("&=") == len(d.program) + len(d.outputs)
    assert "s_{1} &= \\sin{\\left(\\theta_{1} \\right)}" in tex and "\\dot{\\theta}_{1}" in tex


# ----------------------------------------------------------------------------- standalone source
def imports_of(src):
    out = set()
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            out.add((node.module or ".").split(".")[0])
    return out


def test_numpy_source_is_standalone(tmp_path):
    d = derived_planar_symbolic()
    src = d.to_numpy_source("planar3r")
    assert imports_of(src) == {"numpy"}
    assert imports_of(d.to_numba_source("g")) == {"numpy", "math", "numba"}
    path = tmp_path / "planar3r.py"
    path.write_text(src)
    m = lw.mechanisms.planar_3r(1.0, 2.0, 0.5)
    q, qd, qdd = random_state(m, (3,), seed=15)
    np.save(tmp_path / "in.npy", np.stack([q, qd, qdd]))
    np.save(tmp_path / "want.npy", np.asarray(reference(m, q, qd, qdd)["a"]))
    code = textwrap.dedent(f"""
        import sys, importlib.util
        sys.modules["linkwork"] = None                     # the generated module must not need linkwork
        import numpy as np
        spec = importlib.util.spec_from_file_location("planar3r", {str(path)!r})
        mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)
        q, qd, qdd = np.load({str(tmp_path / "in.npy")!r})
        a = mod.planar3r(q, qd, qdd, 1.0, 2.0, 0.5)[5]
        assert np.max(np.abs(a - np.load({str(tmp_path / "want.npy")!r}))) < 1e-12
        try:
            mod.planar3r(q[:, :2], qd, qdd, 1.0, 2.0, 0.5)
        except ValueError as e:
            assert "q must have shape (..., 3)" in str(e), e
        else:
            raise AssertionError("no error for a wrong shape")
        print("ok")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


@pytest.mark.slow
def test_c_source_compiles_and_matches(tmp_path):
    gcc = shutil.which("gcc")
    if gcc is None:
        print("gcc not found: the C code generation cannot be compile-tested here")
        pytest.skip("gcc is not installed")
    dp = derived_puma()
    ds, vals = derive(symbolic_puma()[0], ("p", "v", "a")), symbolic_puma()[1]
    srcs = [tmp_path / "puma.c", tmp_path / "puma_sym.c"]
    srcs[0].write_text(dp.to_c_source("puma"))
    srcs[1].write_text(ds.to_c_source("puma_sym"))
    lib_path = tmp_path / "libkin.so"
    res = subprocess.run([gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC",
                          *map(str, srcs), "-o", str(lib_path), "-lm"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    lib = ctypes.CDLL(str(lib_path))
    dbl = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.puma_batch.argtypes = [ctypes.c_long, dbl, dbl, dbl, dbl]
    lib.puma_sym_batch.argtypes = [ctypes.c_long, dbl, dbl, dbl, dbl, dbl]
    m = lw.mechanisms.puma560()
    n = 40
    q, qd, qdd = (np.ascontiguousarray(x) for x in random_state(m, (n,), seed=16))
    ref = reference(m, q, qd, qdd)
    want = np.concatenate([ref["p"], ref["v"], ref["a"]], axis=-1)
    out = np.empty((n, 9))
    lib.puma_batch(n, q, qd, qdd, out)
    assert np.max(np.abs(out - want)) < TOL
    out2 = np.empty((n, 9))
    params = np.array([vals[str(s)] for s in ds.params])
    lib.puma_sym_batch(n, q, qd, qdd, params, out2)
    assert np.max(np.abs(out2 - want)) < TOL


# ----------------------------------------------------------------------------- errors
def test_bad_derive_arguments_are_linkwork_errors():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    cases = [
        (dict(outputs=("p", "jerk")), InputError, "unknown output"),
        (dict(outputs=("p", "p")), InputError, "repeated"),
        (dict(outputs=()), InputError, "non-empty"),
        (dict(point=[1.0, 2.0]), InputError, "point must be 3"),
        (dict(point=[[1.0, 2.0, 3.0]]), InputError, "point must be 3"),
        (dict(point=[sp.Symbol("x"), 0]), InputError, "point must be 3"),
        (dict(point=["a", 0, 0]), InputError, "point"),
        (dict(point=[sp.Symbol("theta1", real=True), 0, 0]), InputError, "joint symbols"),
        (dict(point="nowhere"), ModelError, "nowhere"),
        (dict(body="nobody"), ModelError, "nobody"),
        (dict(frame="body"), InputError, "frame"),
        (dict(simplify="maybe"), InputError, "simplify"),
        (dict(snap=-1.0), InputError, "snap"),
    ]
    for kw, err, text in cases:
        with pytest.raises(err, match=text):
            derive(m, **kw)
    with pytest.raises(InputError, match="Model"):
        derive("planar_3r")


def test_bad_calls_of_generated_functions_are_linkwork_errors():
    d = derived_planar_symbolic()
    f = d.to_function()
    q = np.zeros((4, 3))
    with pytest.raises(InputError, match=r"q must have shape \(\.\.\., 3\)"):
        f(np.zeros((4, 2)), q, q, 1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="qdd must have shape"):
        f(q, q, np.zeros(3 * 4), 1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="must hold numbers"):
        f(np.array([["a", "b", "c"]]), q, q, 1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="parameter l2"):
        f(q, q, q, 1.0, "x", 1.0)
    with pytest.raises(LinkworkError):
        f(q, q, q[:3], 1.0, 1.0, 1.0)                               # batches (4,) and (3,) do not broadcast
    with pytest.raises(InputError, match="backend"):
        d.to_function("fortran")
    for bad in ("not an identifier", "q", "for", "_hidden", "sin"):
        with pytest.raises(InputError, match="function name"):
            d.to_numpy_source(bad)
    pytest.importorskip("numba")
    g = d.to_function("numba")
    with pytest.raises(InputError, match="real inputs"):
        g(q + 0j, q, q, 1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="q must have shape"):
        g(np.zeros(2), q, q, 1.0, 1.0, 1.0)
