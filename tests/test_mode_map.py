"""How many real assembly modes over a 2-D slice of actuator space (issue 10, item 4):
``linkwork.loops.polynomial.real_mode_counts`` and the picture ``linkwork.plot.mode_count_map``.

References, independent of the homotopy: the five-bar's closed form (elbows B1 = l1 (cos θ1, sin θ1),
B2 = (d, 0) + l1 (cos θ2, sin θ2); the two distal links l2 meet in 2 real points iff |B1 − B2| < 2 l2, else
in none: the boundary |B1 − B2| = 2 l2 is its direct-kinematic singularity, the distal links collinear), and
``lw.assembly_modes(..., method="homotopy")`` (the total-degree homotopy: other paths, other start system)
at sample points; for the planar 3-RPR the counts are even and at most its sextic's 6.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import linkwork as lw
from linkwork.errors import InputError
from linkwork.io import load_mechanism
from linkwork.loops.errors import NoAssemblyError
from linkwork.loops.polynomial import real_mode_counts
from linkwork.loops.scaling import scaled_mechanism
from linkwork.mechanisms.parallel import four_bar, planar_3rpr

REPRO = Path(__file__).parent / "data" / "repro"
D, L1, L2 = 1.0, 1.0, 1.2                       # the five_bar.toml parameters
T1 = np.linspace(-np.pi, np.pi, 12)
T2 = np.linspace(-2.0, 4.0, 12)


@pytest.fixture(scope="module")
def five_bar():
    return load_mechanism(REPRO / "five_bar.toml")


def closed_form_counts(t1, t2, k=1.0):
    """2 where the distal links (l2, l2) can meet the elbows, else 0: |B1 − B2| < 2 l2."""
    A1, A2 = np.meshgrid(t1, t2, indexing="ij")
    B1 = k * L1 * np.stack([np.cos(A1), np.sin(A1)], -1)
    B2 = k * np.stack([D + L1 * np.cos(A2), L1 * np.sin(A2)], -1)
    r = np.linalg.norm(B1 - B2, axis=-1)
    assert np.abs(r - 2 * k * L2).min() > 1e-3 * k      # no sample on the boundary itself
    return np.where(r < 2 * k * L2, 2, 0)


def homotopy_mode_count(mech, actuated):
    try:
        return len(lw.assembly_modes(mech, actuated, method="homotopy"))
    except NoAssemblyError:
        return 0


def test_five_bar_counts_equal_the_closed_form(five_bar):
    counts, S = real_mode_counts(five_bar, {"theta1": T1, "theta2": T2})
    assert S == 2 and counts.shape == (12, 12) and counts.dtype.kind == "i"
    assert np.all(counts >= 0) and np.all(counts % 2 == 0) and np.all(counts <= S)
    ref = closed_form_counts(T1, T2)
    assert np.array_equal(counts, ref)
    assert 0 < (ref == 0).sum() < ref.size                # the slice crosses the singularity
    for i, j in [(0, 0), (5, 7), (11, 3), (int(np.argmin(ref)) // 12, int(np.argmin(ref)) % 12)]:
        n = homotopy_mode_count(five_bar, {"theta1": float(T1[i]), "theta2": float(T2[j])})
        assert n == counts[i, j]


@pytest.mark.slow
def test_five_bar_axes_swap_and_scale(five_bar):
    a, b = T1[::2], T2[::2]
    counts, _ = real_mode_counts(five_bar, {"theta1": a, "theta2": b})
    swapped, _ = real_mode_counts(five_bar, {"theta2": b, "theta1": a})
    assert np.array_equal(swapped, counts.T)                 # first name = first axis
    mm, S = real_mode_counts(scaled_mechanism(five_bar, 1e3), {"theta1": a, "theta2": b})   # in mm
    assert S == 2 and np.array_equal(mm, closed_form_counts(a, b, 1e3)) and np.array_equal(mm, counts)


def test_fixed_values_and_input_errors(five_bar):
    col, _ = real_mode_counts(five_bar, {"theta1": T1, "theta2": T2[[4]]})
    assert col.shape == (12, 1) and np.array_equal(col[:, 0], closed_form_counts(T1, T2[[4]])[:, 0])
    bad = [({"theta1": T1}, None), ({"theta1": T1, "theta2": T2}, {"theta2": 0.1}),
           ({"theta1": T1, "phi1": T2}, None), ({"theta1": T1, "theta2": [[0.1]]}, None),
           ({"theta1": T1, "theta2": [np.nan]}, None), ({"theta1": [], "theta2": T2}, None)]
    for grid, fixed in bad:
        with pytest.raises(InputError):
            real_mode_counts(five_bar, grid, fixed)
    with pytest.raises(InputError):                           # a 4-bar has one actuator: no 2-D slice
        real_mode_counts(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": T1, "phi3": T2})


@pytest.mark.slow
def test_mode_count_map_is_a_picture_of_the_counts(five_bar, tmp_path):
    from matplotlib.image import imread

    from linkwork.plot import mode_count_map, pyplot, save

    fig = mode_count_map(five_bar, {"theta1": T1, "theta2": T2})
    assert np.array_equal(fig.counts, closed_form_counts(T1, T2)) and fig.n_complex == 2
    ax = fig.axes[0]
    assert ax.get_xlabel() == "theta1" and ax.get_ylabel() == "theta2"
    assert np.array_equal(np.asarray(ax.collections[0].get_array()).reshape(12, 12), fig.counts.T)
    save(fig, tmp_path / "modes.png")
    img = imread(tmp_path / "modes.png")
    assert img.shape[0] > 100 and img.shape[1] > 100
    colours = np.unique(np.round(img[..., :3].reshape(-1, 3), 2), axis=0)
    assert len(colours) > 10 and img[..., :3].std() > 0.05   # not blank
    plt = pyplot()
    f2, ax2 = plt.subplots()
    assert mode_count_map(five_bar, {"theta1": T1[:3], "theta2": T2[:3]}, ax=ax2, title="t") is f2
    assert ax2.get_title() == "t"
    plt.close(f2)


@pytest.mark.slow
def test_planar_3rpr_counts_are_even_and_at_most_six():
    m = planar_3rpr([[0.0, 0.0], [1.0, 0.0], [0.5, 0.9]], [[0.0, 0.0], [0.4, 0.0], [0.2, 0.3]])
    lm = m.compile()
    home = dict(zip(lm.actuated_names, lm.actuated_values({k: m.home[k] for k in lm.actuated_names}, "home")))
    r2 = home["rho2"] * np.linspace(0.6, 1.6, 6)
    r3 = home["rho3"] * np.linspace(0.6, 1.6, 6)
    counts, S = real_mode_counts(m, {"rho2": r2, "rho3": r3}, {"rho1": home["rho1"]})
    assert S == 6 and counts.shape == (6, 6)
    assert np.all(counts >= 0) and np.all(counts % 2 == 0) and np.all(counts <= 6)
    assert counts.max() >= 2
    for i, j in [(0, 0), (2, 3)]:
        n = homotopy_mode_count(m, {"rho1": home["rho1"], "rho2": float(r2[i]), "rho3": float(r3[j])})
        assert n == counts[i, j]
