"""Bad solver options and actuated values raise InputError naming what is wrong (issue 13, item 7: before this,
NaN tolerances were accepted, n_starts=0 and max_iter=1.5 died in NumPy/range, seed=-1 in NumPy's generator)."""

import numpy as np
import pytest

import linkwork as lw
from linkwork.loops.grid import solve_grid
from linkwork.loops.options import check_options
from linkwork.loops.polynomial import homotopy_modes
from linkwork.mechanisms.parallel import four_bar

M = four_bar(4.0, 1.0, 3.0, 3.5)
ONE = {"theta2": 0.5}
PATH = {"theta2": np.linspace(0.2, 0.6, 5)}

BAD = [
    ("n_starts", lambda v: lw.assembly_modes(M, ONE, n_starts=v), [0, -3, 2.5, True, "10"]),
    ("tol", lambda v: lw.assembly_modes(M, ONE, n_starts=10, tol=v), [float("nan"), -1.0, 0.0, float("inf"), "1e-9"]),
    ("max_iter", lambda v: lw.assembly_modes(M, ONE, n_starts=10, max_iter=v), [1.5, 0]),
    ("seed", lambda v: lw.assembly_modes(M, ONE, seed=v), [-1, 0.5]),
    ("seed", lambda v: homotopy_modes(M, ONE, seed=v), [-2]),
    ("tol", lambda v: lw.solve(M, ONE, tol=v), [float("nan"), -1e-9]),
    ("max_iter", lambda v: lw.solve(M, ONE, max_iter=v), [1.5, 0]),
    ("jump", lambda v: lw.follow(M, PATH, jump=v), [0, -1.0, float("nan")]),
    ("sing_tol", lambda v: lw.follow(M, PATH, sing_tol=v), [float("nan"), 0.0]),
]


@pytest.mark.parametrize("name, call, values", BAD, ids=[f"{b[0]}-{i}" for i, b in enumerate(BAD)])
def test_bad_options_name_the_option(name, call, values):
    for v in values:
        with pytest.raises(lw.InputError, match=name):
            call(v)


def test_grid_options_and_good_values_pass():
    with pytest.raises(lw.InputError, match="max_halvings"):
        solve_grid(M, {"theta2": np.linspace(0.2, 0.6, 3)}, max_halvings=-1)
    check_options("x", tol=1e-9, sing_tol=np.float64(1e-6), max_iter=np.int64(5), n_starts=3, seed=0, jump=None)
    with pytest.raises(lw.InputError, match="unknown option"):
        check_options("x", colour=3)
    assert len(lw.assembly_modes(M, ONE, n_starts=np.int64(20), tol=np.float64(1e-12), seed=np.int64(1))) == 2


@pytest.mark.parametrize("value", ["x", "1.5", None, 1 + 2j, [0.1, "a"]])
def test_actuated_values_that_are_not_real_numbers(value):
    with pytest.raises(lw.InputError, match="theta2.*real numbers"):
        lw.solve(M, {"theta2": value})
    with pytest.raises(lw.InputError, match="theta2.*real numbers"):
        lw.assembly_modes(M, {"theta2": value})
