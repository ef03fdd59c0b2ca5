"""Scale invariance of the closed-loop solver (issue 10, item 5): a mechanism in mm behaves like the same one in m.

Every ready parallel mechanism (the shipped builders) and every regression file of
``tests/data/repro`` is built at scales 1e-3, 1 and 1e3 (all lengths multiplied by
:func:`linkwork.loops.scaling.scaled_mechanism`); solving from home at nearby inputs must
give the same solution (lengths scaled, angles equal) in the same number of iterations
(to within one), and assembly_modes the same modes.
"""

from pathlib import Path

import numpy as np
import pytest

import linkwork as lw
from linkwork.io.mechfile.reader import load_mechanism
from linkwork.loops.scaling import from_unit, length_columns, scaled_mechanism, to_unit, unit_model
from linkwork.mechanisms.catalogue import shipped_builders
from linkwork.mechanisms.parallel import delta_robot, four_bar, slider_crank

REPRO = Path(__file__).parent / "data" / "repro"
SERIAL = ("planar_3r", "puma560", "stanford_arm", "scara", "ur5", "panda")
SCALES = (1e-3, 1.0, 1e3)


def _mechanisms():
    out = {n: f for n, (_, f) in shipped_builders().items() if n not in SERIAL}
    out.update({p.name: (lambda p=p: load_mechanism(p)) for p in sorted(REPRO.glob("*.toml"))})
    return out


MECHS = _mechanisms()


def _inputs(lm):
    """Actuated values near home: angles + 0.05 rad, lengths × 1.02."""
    q, L = lm.guess_vector(None), length_columns(lm)
    return {n: q[c] * 1.02 if L[c] else q[c] + 0.05 for n, c in zip(lm.actuated_names, lm.actuated)}


def test_the_ready_mechanisms_are_all_covered():
    assert {"four_bar", "slider_crank", "three_rps", "three_rps_ss", "stewart_gough", "stewart_gough_ss",
            "planar_3rpr", "delta_robot", "five_bar.toml", "fourbar_dist.toml", "rssr.toml"} <= set(MECHS)


def test_scaled_mechanism_scales_every_length_and_keeps_angles():
    m = slider_crank(1.0, 3.0, 0.2)
    for k in SCALES:
        sol = lw.solve(scaled_mechanism(m, k), {"theta": 0.4})
        r, L, e = k * 1.0, k * 3.0, k * 0.2                         # closed form: s = r cos θ + √(L² − (r sin θ − e)²)
        s = r * np.cos(0.4) + np.sqrt(L ** 2 - (r * np.sin(0.4) - e) ** 2)
        assert np.isclose(float(sol.q["s"]), s, rtol=1e-12)
    lm = scaled_mechanism(four_bar(4.0, 1.0, 3.0, 3.5), 1e3).compile()
    assert lm.scale == pytest.approx(4e3) and unit_model(lm).scale == pytest.approx(1.0)
    q = np.array([0.3, -1.0, 2.0])
    assert np.array_equal(from_unit(lm, to_unit(lm, q)), q)


@pytest.mark.parametrize("name", sorted(MECHS))
def test_solve_is_scale_invariant(name):
    m = MECHS[name]()
    sols = {}
    for k in SCALES:
        spec = scaled_mechanism(m, k)
        lm = spec.compile()
        sol = lw.solve(spec, _inputs(lm))
        q = sol.q_tree.copy()
        q[length_columns(lm)] /= k
        sols[k] = (q, int(sol.iterations), float(sol.residual))
    q1, it1, _ = sols[1.0]
    for k, (q, it, r) in sols.items():
        assert abs(it - it1) <= 1, (k, it, it1)
        assert r <= 1e-12
        assert np.allclose(q, q1, rtol=0, atol=1e-9), (k, np.abs(q - q1).max())


@pytest.mark.parametrize("name", sorted(set(MECHS) - {"stewart_gough"}))
def test_assembly_modes_are_scale_invariant(name):
    # (stewart_gough, the 6-UPS joint graph, lists each posture once per U-joint flip: ~90 entries, so a
    # multistart's count there depends on rounding; its solve is checked above)
    m = MECHS[name]()
    found = {}
    for k in SCALES:
        spec = scaled_mechanism(m, k)
        lm = spec.compile()
        qs = np.array([s.q_tree for s in lw.assembly_modes(spec, _inputs(lm), n_starts=100)])
        qs[:, length_columns(lm)] /= k
        found[k] = qs
    for k, qs in found.items():
        assert qs.shape == found[1.0].shape, (k, len(qs), len(found[1.0]))
        assert np.allclose(qs, found[1.0], atol=1e-7)


def test_delta_robot_in_millimetres_solves_like_in_metres():
    """The issue's example: a delta built in mm solves from home at a nearby input (the tolerance was
    an absolute 1e-12, below the rounding of squared lengths of ~200 mm) in the iterations of metres."""
    out = {}
    for unit, k in (("m", 1.0), ("mm", 1e3)):
        m = delta_robot(0.2 * k, 0.05 * k, 0.3 * k, 0.6 * k)
        lm = m.compile()
        q = lm.guess_vector(None)
        act = {n: q[c] + 0.1 for n, c in zip(lm.actuated_names, lm.actuated)}
        sol = lw.solve(m, act)
        p = sol.q_tree.copy()
        p[length_columns(lm)] /= k
        out[unit] = (p, int(sol.iterations), len(lw.assembly_modes(m, act)))
    assert out["mm"][1] == out["m"][1] and out["mm"][2] == out["m"][2]
    assert np.allclose(out["mm"][0], out["m"][0], atol=1e-9)


def test_singularity_measure_is_scale_free():
    # the four-bar's direct singularity of classify_singularity's doctest, at three scales
    th2 = np.arccos((1.0 + 4.5 ** 2 - 16.0) / 9.0)
    B = np.array([np.cos(th2), np.sin(th2)])
    C = (B + [4.5, 0.0]) / 2
    q = np.array([th2, np.arctan2(*(C - B)[::-1]) - th2, np.arctan2(*(C - [4.5, 0.0])[::-1])])
    reps = [lw.loops.classify_singularity(scaled_mechanism(four_bar(4.5, 1.0, 2.0, 2.0), k), q) for k in SCALES]
    assert all(bool(r.direct) for r in reps)
    near = q + [0.0, 0.05, 0.0]
    sig = [float(lw.loops.classify_singularity(scaled_mechanism(four_bar(4.5, 1.0, 2.0, 2.0), k), near).sigma_p)
           for k in SCALES]
    assert np.allclose(sig, sig[1], rtol=1e-9)


@pytest.mark.parametrize("name, inp", [("fourbar_dist.toml", "theta2"), ("rssr.toml", "theta"), ("watt2.toml", "theta2")])
def test_follow_is_scale_invariant(name, inp):
    m = MECHS[name]()
    path = {inp: np.linspace(0.0, 2 * np.pi, 73)}
    out = {}
    for k in SCALES:
        sol = lw.follow(scaled_mechanism(m, k), path)
        q = sol.q_tree.copy()
        q[:, length_columns(sol.model)] /= k
        out[k] = (q, sol.iterations, sol.stopped_at)
    for k, (q, it, stop) in out.items():
        assert stop == out[1.0][2] and q.shape == out[1.0][0].shape
        assert np.allclose(q, out[1.0][0], atol=1e-9)
        assert np.abs(it - out[1.0][1]).max() <= 1
