"""Messages that mislead at extreme scales (issue 13, item 10): a huge axis is a direction, not "zero";
results that overflow from finite inputs are NaN on every engine, with the library's own warning."""

import math
import warnings

import numpy as np
import pytest

import linkwork as lw
from linkwork.errors import NonFiniteWarning
from linkwork.io.mechfile import MechanismFileError, parse_mechanism
from linkwork.so3 import safe_norm

URDF = ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
        '<child link="b"/><axis xyz="{}"/></joint></robot>')
TOML = '[mechanism]\nname = "m"\n[[joint]]\nname = "q"\ntype = "R"\nparent = "ground"\nchild = "b"\naxis = [{}]\n'


def axis_three_ways(xyz):
    b = lw.ModelBuilder()
    b.add_body("b", axis=xyz)
    return (b.build().axis[-1], lw.parse_urdf(URDF.format(" ".join(map(repr, xyz)))).axis[-1],
            parse_mechanism(TOML.format(", ".join(map(repr, xyz)))).compile().tree.axis[-1])


@pytest.mark.parametrize("xyz", [(1e200, 1e200, 0.0), (1e308, -1e308, 1e308), (-2.0, 0.0, 2.0),
                                 (3.0, 4.0, 0.0)])
def test_huge_and_tiny_axes_normalise(xyz):
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # no overflow warning from NumPy either
        got = axis_three_ways(xyz)
    s = max(abs(v) for v in xyz)
    want = np.array(xyz) / s / math.hypot(*(v / s for v in xyz))
    for a in got:
        np.testing.assert_allclose(a, want, rtol=0, atol=1e-15)


def test_zero_axes_are_still_zero():
    for call in (lambda: axis_three_ways((0.0, 0.0, 0.0)), lambda: axis_three_ways((1e-13, 0.0, 0.0))):
        with pytest.raises((lw.ModelError, MechanismFileError), match="is zero"):
            call()


def test_safe_norm_against_hypot():
    rng = np.random.default_rng(5)
    v = rng.normal(size=(50, 3)) * 10.0 ** rng.integers(-300, 300, (50, 1))
    np.testing.assert_allclose(safe_norm(v), [math.hypot(*r) for r in v], rtol=1e-15)
    assert safe_norm(np.zeros((2, 3))).tolist() == [0.0, 0.0]


def run(engine, q, qd, qdd):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        kin = lw.kinematics(lw.mechanisms.ur5(), q, qd, qdd, engine=engine)
    return kin, [x.category for x in w]


def state(scale, n=5000):
    q, qd, qdd = lw.testing.random_state(lw.mechanisms.ur5(), (n,), seed=0)
    return q, qd * scale, qdd * scale


ENGINES = ["numpy", "generic", pytest.param("generated", marks=pytest.mark.slow)]


@pytest.mark.parametrize("engine", ENGINES)
def test_overflowing_rates_are_nan_with_one_warning(engine):
    kin, cats = run(engine, *state(1e160))
    assert cats == [NonFiniteWarning]                   # ours, once; none of NumPy's RuntimeWarnings
    for f in ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"):
        assert not np.isinf(getattr(kin, f)).any(), f   # never inf: NaN, whatever the engine's order
    assert np.isfinite(kin.w_WB_B).all() and np.isnan(kin.a_WB_B).any()
    ref, _ = run("numpy", *state(1e160))
    ok = np.isfinite(kin.a_WB_B) & np.isfinite(ref.a_WB_B)
    # to rounding at the results' own scale (the generated kernel drops the 6e-17 litter of cos(π/2))
    np.testing.assert_allclose(kin.w_WB_B, ref.w_WB_B, rtol=0, atol=1e-12 * np.abs(ref.w_WB_B).max())
    np.testing.assert_allclose(kin.a_WB_B[ok], ref.a_WB_B[ok], rtol=0, atol=1e-12 * np.abs(ref.a_WB_B[ok]).max())
    if engine == "generic":                             # the same recursion: the same entries overflow
        assert (np.isnan(kin.a_WB_B) == np.isnan(ref.a_WB_B)).all()


@pytest.mark.parametrize("engine", ["numpy", "generic"])
def test_large_finite_results_give_no_warning(engine):
    kin, cats = run(engine, *state(1e100))
    assert cats == [] and np.isfinite(kin.a_WB_B).all()


def test_overflow_in_a_single_configuration_and_a_sweep():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    with pytest.warns(NonFiniteWarning, match="9 of a_WB_B"):
        kin = lw.kinematics(m, [0.0, 0.0, 0.0], [1e160, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert np.isnan(kin.a_WB_B[-1]).any() and not np.isinf(kin.a_WB_B).any()
    with pytest.warns(NonFiniteWarning):
        res = lw.sweep(m, np.zeros((4, 3)), qd=[1e160, 0.0, 0.0], qdd=[0.0, 0.0, 0.0], outputs=["a_WB_W"],
                       progress=False)
    assert not np.isinf(res["a_WB_W"]).any()
