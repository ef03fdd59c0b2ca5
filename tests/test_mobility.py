"""Mobility: the lecture's Grübler–Kutzbach count and the rank of Φ_q."""

from __future__ import annotations

import pytest

from linkwork.loops import Mechanism, MobilityWarning
from linkwork.mechanisms.parallel import four_bar, slider_crank, three_rps, three_rps_ss
from linkwork.mobility import grubler_kutzbach, mobility


def test_grubler_kutzbach_formula():
    assert grubler_kutzbach(8, 9, [1] * 6 + [3] * 3, 6) == 3            # 3-RPS, as the lecture counts it
    assert grubler_kutzbach(4, 4, [1] * 4, 3) == 1                      # planar 4-bar
    assert grubler_kutzbach(4, 4, [1] * 4, 6) == -2                     # the same counted in space


def test_planar_four_bar_rank_planar_and_spatial_counts():
    r = mobility(four_bar(4.0, 1.0, 3.0, 3.5))
    assert r.planar and r.lam == 3
    assert r.rank_mobility == 1 and r.grubler_planar == 1 and r.grubler == 1
    assert r.grubler_spatial == -2
    assert r.n_constraints == 5 and r.rank == 2                          # revolute cut: 5 rows, 2 independent
    assert any("counted in space" in n for n in r.notes)


def test_slider_crank_and_3rps():
    r = mobility(slider_crank(1.0, 3.0))
    assert r.planar and r.rank_mobility == 1 and r.grubler == 1
    for m in (three_rps(0.7, 1.0), three_rps_ss(0.7, 1.0)):
        r = mobility(m)
        assert (r.grubler, r.rank_mobility) == (3, 3) and not r.notes


def test_actuated_count_mismatch_is_reported():
    m = four_bar(4.0, 1.0, 3.0, 3.5)
    m.actuated = ["theta2", "theta4"]
    with pytest.warns(MobilityWarning, match="over-actuated"):
        r = mobility(m)
    assert any("over-actuated" in n for n in r.notes)
    m2 = three_rps_ss(0.7, 1.0)
    m2.actuated = ["l1", "l2"]
    with pytest.warns(MobilityWarning, match="under-actuated"):
        mobility(m2)


def test_special_geometry_disagreement():
    """Two revolute joints on one axis between the ground and a link (a redundant loop):
    the count says the link is locked, the rank says it turns (the cut's 5 rows have rank 0)."""
    m = Mechanism("double", actuated=["a"])
    m.add_joint("a", "R", "ground", "link")
    m.add_joint("b", "R", "ground", "link")         # the same axis
    r = mobility(m)
    # N = 2, J = 2, Σf = 2: 6(2 − 2 − 1) + 2 = −4 spatial, 3(−1) + 2 = −1 planar; truly 1 DOF
    assert r.rank_mobility == 1 and r.grubler != 1
    assert any("gives" in n for n in r.notes)
