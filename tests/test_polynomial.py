"""The polynomial form of a mechanism's closure (linkwork.loops.polynomial) and the homotopy count of its
assembly modes, against Φ itself, Φ_q, Freudenstein's quadratic, the slider-crank closed form, the
planar 3-RPR's sextic (6 complex solutions) and multistart Levenberg–Marquardt (a lower bound)."""

import numpy as np
import pytest

import linkwork as lw
from linkwork.loops import Mechanism
from linkwork.loops.polynomial import homotopy_solve, polynomial_system
from linkwork.mechanisms.parallel import four_bar, planar_3rpr, slider_crank, three_rps

BASE = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.9]]
PLATFORM = [[0.0, 0.0], [0.4, 0.0], [0.2, 0.3]]


def mechanisms():
    return [four_bar(4.0, 1.0, 3.0, 3.5), four_bar(4.0, 1.0, 3.0, 3.5, output="coupler"), slider_crank(1.0, 3.0, 0.3),
            planar_3rpr(BASE, PLATFORM), three_rps(0.7, 1.0), distance_four_bar(4.0, 1.0, 3.0, 3.5)]


def distance_four_bar(d, a, b, c):
    """A 4-bar written by hand as a user would: two pivots and the coupler as a distance."""
    m = Mechanism("fourbar_dist", actuated=["theta2"])
    m.add_joint("theta2", "R", "ground", "crank")
    m.add_joint("theta4", "R", "ground", "rocker", xyz=(d, 0, 0))
    m.add_point("B", "crank", (a, 0, 0))
    m.add_point("C", "rocker", (c, 0, 0))
    m.add_distance("B", "C", b)
    return m


def freudenstein_theta4(d, a, b, c, theta2):
    """The rocker angles θ₄ of a 4-bar (Freudenstein): K1 cos θ₄ − K2 cos θ₂ + K3 = cos(θ₂ − θ₄), solved
    as a quadratic in tan(θ₄/2); [] when it does not assemble."""
    K1, K2, K3 = d / a, d / c, (a * a - b * b + c * c + d * d) / (2 * a * c)
    A = np.cos(theta2) - K1 - K2 * np.cos(theta2) + K3
    B = -2 * np.sin(theta2)
    C = K1 - (K2 + 1) * np.cos(theta2) + K3
    disc = B * B - 4 * A * C
    if disc < 0:
        return []
    return sorted(float(np.angle(np.exp(2j * np.arctan2(-B + s * np.sqrt(disc), 2 * A)))) for s in (1, -1))


@pytest.mark.parametrize("k", range(6))
def test_polynomial_rows_are_phi_at_cos_sin(k):
    m = mechanisms()[k]
    lm = m.compile()
    ps = polynomial_system(lm)
    assert len(ps.equations) == len(ps.variables)                      # all these are square
    rng = np.random.default_rng(k)
    q = rng.uniform(-np.pi, np.pi, (5, lm.tree.nq))
    for i, kind in enumerate(lm.coordinate_kinds()):
        if kind == "P":
            q[:, i] = rng.uniform(0.5, 2.0, 5) * lm.scale
    x = ps.from_q(q)
    qa = q[:, list(lm.actuated)]
    phi, phi_q = lm.phi(q), lm.phi_q(q)
    for n in range(5):
        F, J = ps.evaluate(x[n:n + 1], qa[n])
        nr = len(ps.rows)
        assert np.allclose(F[0, :nr], phi[n, list(ps.rows)], atol=1e-12 * lm.scale ** 2)
        assert np.allclose(F[0, nr:], 0, atol=1e-14)                  # the circles at (cos, sin)
        dropped = [r for r in range(lm.n_constraints) if r not in ps.rows]
        assert np.allclose(phi[n, dropped], 0, atol=1e-12 * lm.scale ** 2)
        for col, kind, j in ps.slots:                                  # chain rule: Φ_q = J dx/dq
            dq = (J[0, :nr, j] * -x[n, j + 1] + J[0, :nr, j + 1] * x[n, j]) if kind == "R" else J[0, :nr, j] / lm.scale
            assert np.allclose(dq.real, phi_q[n, list(ps.rows), col], atol=1e-10 * lm.scale ** 2)
    assert np.allclose(ps.to_q(x, qa[0])[:, list(lm.passive)] % (2 * np.pi),
                       np.where(np.array(lm.coordinate_kinds()) == "R", q % (2 * np.pi), q)[:, list(lm.passive)]
                       % (2 * np.pi))


@pytest.mark.parametrize("theta2", [0.0, 0.5, 2.0, -2.5])
def test_four_bar_has_the_two_freudenstein_assemblies(theta2):
    d, a, b, c = 4.0, 1.0, 3.0, 3.5
    for m in (four_bar(d, a, b, c), distance_four_bar(d, a, b, c)):
        lm = m.compile()
        r, q = homotopy_solve(polynomial_system(lm), {"theta2": theta2})
        assert r.complete and r.counts["finite"] == 2 and r.counts["real"] == 2 and r.counts["certified"] == 2
        assert r.counts["paths"] == r.counts["finite_paths"] + r.counts["at_infinity"]
        th4 = sorted(np.angle(np.exp(1j * q[:, lm.q_names.index("theta4")])))
        ref = freudenstein_theta4(d, a, b, c, theta2)
        assert np.allclose(np.angle(np.exp(1j * (np.array(th4) - np.array(ref)))), 0, atol=1e-12)
        assert np.abs(lm.phi(q)).max() < 1e-12 * lm.scale ** 2


@pytest.mark.slow
def test_four_bar_generic_counts_on_random_instances():
    rng = np.random.default_rng(42)
    for _ in range(6):
        d, a, b, c = rng.uniform(0.5, 3.0, 4)
        theta2 = rng.uniform(-np.pi, np.pi)
        ps = polynomial_system(four_bar(d, a, b, c).compile())
        r, q = homotopy_solve(ps, {"theta2": theta2}, seed=1)
        ref = freudenstein_theta4(d, a, b, c, theta2)
        assert r.complete and r.counts["finite"] == 2            # 2 complex assemblies, always
        assert r.counts["real"] == len(ref) and r.counts["certified"] == len(ref)


@pytest.mark.slow
def test_slider_crank_matches_its_closed_form_in_any_units():
    for scale in (1e-3, 1.0, 1e3):
        r_, l_, e_ = 1.0 * scale, 3.0 * scale, 0.3 * scale
        m = slider_crank(r_, l_, e_)
        lm = m.compile()
        for theta in (0.0, 0.7, 2.5):
            r, q = homotopy_solve(polynomial_system(lm), {"theta": theta})
            root = np.sqrt(l_ ** 2 - (r_ * np.sin(theta) - e_) ** 2)
            ref = np.sort(r_ * np.cos(theta) + np.array([-root, root]))
            assert r.complete and r.counts["finite"] == 2 and r.counts["certified"] == 2
            assert np.allclose(np.sort(q[:, lm.q_names.index("s")]), ref, rtol=0, atol=1e-12 * scale)


def test_four_bar_in_millimetres_gives_the_same_angles():
    base = homotopy_solve(polynomial_system(four_bar(4.0, 1.0, 3.0, 3.5).compile()), {"theta2": 0.5})[1]
    mm = homotopy_solve(polynomial_system(four_bar(4000.0, 1000.0, 3000.0, 3500.0).compile()), {"theta2": 0.5})[1]
    assert np.allclose(np.sort(base, 0), np.sort(mm, 0), atol=1e-12)


def test_symbolic_mechanisms_and_batches_are_refused():
    ps = polynomial_system(four_bar(4.0, 1.0, 3.0, 3.5).compile())
    with pytest.raises(lw.InputError):
        homotopy_solve(ps, {"theta2": [0.1, 0.2]})
    with pytest.raises(lw.InputError):
        ps.coefficients([0.1, 0.2])


def three_rpr_reference(m, values, seed):
    """Multistart LM's real modes (a lower bound for the complete count)."""
    return lw.assembly_modes(m, values, n_starts=400, seed=seed)


@pytest.mark.slow
@pytest.mark.parametrize("instance", range(3))
def test_planar_3rpr_has_six_complex_assemblies(instance):
    rng = np.random.default_rng(100 + instance)
    m = planar_3rpr(BASE, PLATFORM) if instance == 0 else \
        planar_3rpr(rng.uniform(-1, 1, (3, 2)) * 2, rng.uniform(-1, 1, (3, 2)), home=(0.1, 0.2, rng.uniform(-1, 1)))
    values = {k: float(v) for k, v in m.home.items()}             # the home pose: at least one real mode
    lm = m.compile()
    r, q = homotopy_solve(polynomial_system(lm), values, seed=instance)
    assert r.complete and r.counts["paths"] == 256 and r.counts["finite"] == 6
    assert r.counts["real"] % 2 == 0 and r.counts["certified"] == r.counts["real"] >= 2
    assert np.abs(lm.phi(q)).max() < 1e-12 * lm.scale ** 2
    ref = three_rpr_reference(m, values, instance)
    assert len(ref) <= r.counts["real"]
    for s in ref:                                   # every multistart mode is one of the homotopy's
        diff = np.angle(np.exp(1j * (q[:, list(lm.passive)] - s.q_tree[list(lm.passive)])))
        assert np.min(np.abs(diff).max(1)) < 1e-8


def test_assembly_modes_by_homotopy_reports_every_path():
    m = four_bar(4.0, 1.0, 3.0, 3.5)
    modes = lw.assembly_modes(m, {"theta2": 0.5}, method="homotopy")
    rep = modes.report
    assert rep["method"] == "homotopy" and rep["complete"] and rep["modes"] == 2 and rep["mode_certified"] == [True, True]
    assert rep["paths"] == rep["finite_paths"] + rep["extraneous"] + rep["at_infinity"] + rep["failed"]
    assert lw.assembly_modes(m, {"theta2": 0.5}).modes_report.method == "homotopy"      # the default
    ms = lw.assembly_modes(m, {"theta2": 0.5}, n_starts=40)               # giving n_starts picks multistart
    assert not hasattr(ms, "report") and ms.modes_report.method == "multistart" and not ms.modes_report.complete
    got = sorted(float(s.q["theta4"]) for s in modes)
    assert np.allclose(got, sorted(float(s.q["theta4"]) for s in ms), atol=1e-10)
    for s in modes:
        assert s.converged and s.residual < 1e-12
    with pytest.raises(lw.InputError):
        lw.assembly_modes(m, {"theta2": 0.5}, method="bertini")


def test_homotopy_says_when_nothing_assembles():
    with pytest.raises(lw.ConvergenceError, match="homotopy counts"):
        lw.assembly_modes(four_bar(4.0, 1.0, 1.0, 1.0), {"theta2": 0.0}, method="homotopy")  # |BD| = 3 > 1 + 1


def test_lecture_3rps_in_ss_form_has_16_complex_and_8_real_modes():
    from linkwork.mechanisms.parallel import three_rps_ss
    m = three_rps_ss(0.7, 1.0)
    values = {"l1": 1.2, "l2": 1.0, "l3": 0.8}
    lm = m.compile()
    ps = polynomial_system(lm)
    assert ps.degrees.tolist() == [2] * 6
    r, q = homotopy_solve(ps, values)
    assert r.complete and r.counts["paths"] == 64 and r.counts["finite"] == 16 and r.counts["real"] == 8
    assert r.counts["certified"] == 8
    th = [lm.q_names.index(n) for n in ("theta1", "theta2", "theta3")]
    assert np.min(np.abs(q[:, th] - [1.236, 1.348, 0.217]).max(1)) < 1e-3       # the lecture's fsolve answer
    for row in q:                                   # each real mode is the LM solution from it
        s = lw.solve(m, values, guess={n: float(row[i]) for n, i in zip(("theta1", "theta2", "theta3"), th)})
        assert np.abs(s.q_tree[th] - row[th]).max() < 1e-12
    ms = lw.assembly_modes(m, values, n_starts=300)  # multistart: a lower bound, each among the 8
    assert len(ms) <= 8
    for s in ms:
        assert np.min(np.abs(np.angle(np.exp(1j * (q[:, th] - s.q_tree[th])))).max(1)) < 1e-8


def test_too_many_paths_are_refused_not_run():
    ps = polynomial_system(three_rps(0.7, 1.0).compile())       # the spherical joint in the tree: 3 angles
    assert int(np.prod(ps.degrees)) == 147456
    with pytest.raises(lw.InputError, match="147456 paths"):
        homotopy_solve(ps, {"l1": 1.2, "l2": 1.0, "l3": 0.8})


def test_many_parameter_sets_in_one_batch():
    from linkwork.homotopy import solve_polynomials
    d, a, b, c = 2.0, 1.2, 1.5, 1.0
    ps = polynomial_system(four_bar(d, a, b, c).compile())
    theta2 = np.linspace(-3.0, 3.0, 7)
    C = ps.coefficients(theta2[:, None])
    assert C.shape[0] == 7
    results = solve_polynomials(ps.system_at(theta2[:, None]))
    for t2, r in zip(theta2, results):
        assert r.complete and r.counts["finite"] == 2
        assert r.counts["real"] == len(freudenstein_theta4(d, a, b, c, t2))


@pytest.mark.slow
def test_actuated_order_and_tiny_mechanisms():
    # actuated listed against the tree order, and a 3-RPR in nanometres: the same modes
    m = planar_3rpr(BASE, PLATFORM)
    values = {k: float(v) for k, v in m.home.items()}
    lm = m.compile(["rho3", "rho1", "rho2"])
    ps = polynomial_system(lm)
    assert [str(p) for p in ps.parameters] == ["rho3", "rho1", "rho2"]
    x = ps.from_q(lm.guess_vector(None))
    F, _ = ps.evaluate(x, [values["rho3"], values["rho1"], values["rho2"]])
    assert np.abs(F).max() < 1e-12
    from linkwork.mechanisms.parallel import three_rps_ss
    tiny = polynomial_system(three_rps_ss(0.7e-7, 1e-7).compile())     # driven lengths l² ~ 1e-14: kept
    assert tiny.degrees.tolist() == [2] * 6
    r, _ = homotopy_solve(tiny, {"l1": 1.2e-7, "l2": 1.0e-7, "l3": 0.8e-7})
    assert r.complete and r.counts["finite"] == 16 and r.counts["real"] == 8


# ---------------------------------------------------------------- parameter homotopy from the cached start set

def _solve_matches(m, lm, values, q):
    """Each real homotopy solution is lw.solve's answer started from it (to 1e-12), and solves Φ."""
    pas = list(lm.passive)
    assert np.abs(lm.phi(q)).max(initial=0.0) < 1e-12 * lm.scale ** 2 if len(q) else True
    for row in q:
        s = lw.solve(m, values, guess={lm.q_names[i]: float(row[i]) for i in pas})
        assert np.abs(np.angle(np.exp(1j * (s.q_tree[pas] - row[pas])))).max() < 1e-12


@pytest.mark.slow
def test_four_bar_batch_by_parameter_homotopy(tmp_path, monkeypatch):
    from linkwork.loops.polynomial import homotopy_solve_batch, start_set
    monkeypatch.setenv("LINKWORK_CACHE_DIR", str(tmp_path))
    d, a, b, c = 4.0, 1.0, 3.0, 3.5
    m = four_bar(d, a, b, c)
    lm = m.compile()
    ps = polynomial_system(lm)
    st = start_set(ps)
    assert st.source == "built" and st.counts.tolist() == [2, 2, 4]      # 2 generic, stable over two γ
    st2 = start_set(ps)
    assert st2.source == "disk" and np.array_equal(st.solutions, st2.solutions)
    theta2 = np.random.default_rng(5).uniform(-np.pi, np.pi, (20, 1))
    results, qs = homotopy_solve_batch(ps, theta2)
    for t2, r, q in zip(theta2[:, 0], results, qs):
        assert r.complete and r.counts["paths"] == 2 and r.counts["finite"] == 2
        ref = freudenstein_theta4(d, a, b, c, t2)
        assert r.counts["real"] == len(ref) == r.counts["certified"]
        k = lm.q_names.index("theta4")
        assert np.allclose(sorted(np.angle(np.exp(1j * q[:, k]))), ref, atol=1e-10)
        _solve_matches(m, lm, {"theta2": float(t2)}, q)
    # the mapping form, and one instance through homotopy_solve(start="parameter")
    r1, _ = homotopy_solve_batch(ps, {"theta2": theta2[:3, 0]})
    assert [r.counts["real"] for r in r1] == [r.counts["real"] for r in results[:3]]
    r, q = homotopy_solve(ps, {"theta2": float(theta2[0, 0])}, start="parameter")
    assert r.counts["paths"] == 2 and np.allclose(q, qs[0])
    with pytest.raises(lw.InputError):
        homotopy_solve(ps, {"theta2": 0.5}, start="monodromy")
    with pytest.raises(lw.InputError):
        homotopy_solve_batch(ps, np.ones((3, 2)))


@pytest.mark.slow
def test_modes_batch_and_a_changed_geometry_gets_its_own_start_set(tmp_path, monkeypatch):
    from linkwork.loops.polynomial import homotopy_modes, homotopy_modes_batch, start_set, start_set_key
    monkeypatch.setenv("LINKWORK_CACHE_DIR", str(tmp_path))
    out = homotopy_modes_batch(four_bar(4.0, 1.0, 1.0, 1.0), {"theta2": [0.0, np.pi]})
    assert len(out[0]) == 0 and out[0].report["real"] == 0 and out[0].report["finite"] == 2  # |BD| = 3 > 2
    assert len(out[1]) == 0 and out[1].report["complete"] and out[1].report["paths"] == 2          # |BD| = 5
    one = homotopy_modes(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": 0.5}, start="parameter")
    assert one.report["start"] == "parameter" and one.report["paths"] == 2 and one.report["mode_certified"] == [True, True]
    k1 = start_set_key(polynomial_system(four_bar(4.0, 1.0, 3.0, 3.5).compile()))
    k2 = start_set_key(polynomial_system(four_bar(4.0, 1.0, 3.0, 3.6).compile()))
    assert k1 != k2 and k1 == start_set_key(polynomial_system(four_bar(4.0, 1.0, 3.0, 3.5).compile()))
    ps = polynomial_system(four_bar(4.0, 1.0, 3.0, 3.5).compile(["theta2"]))
    assert start_set(ps).source == "disk"                                        # keyed by structure


@pytest.mark.slow
def test_planar_3rpr_batch_has_six_on_every_instance(tmp_path, monkeypatch):
    from linkwork.loops.polynomial import homotopy_solve_batch, start_set
    monkeypatch.setenv("LINKWORK_CACHE_DIR", str(tmp_path))
    m = planar_3rpr(BASE, PLATFORM)
    lm = m.compile()
    ps = polynomial_system(lm)
    st = start_set(ps)
    assert st.counts.tolist() == [6, 6, 256]            # the sextic: 6 of the 256 total-degree paths, twice
    home = lm.actuated_values({k: float(v) for k, v in m.home.items() if k in lm.actuated_names}, "home")
    V = home * np.random.default_rng(8).uniform(0.8, 1.25, (20, 3))
    results, qs = homotopy_solve_batch(ps, V)
    for v, r, q in zip(V, results, qs):
        assert r.complete and r.counts["paths"] == 6 and r.counts["finite"] == 6
        assert r.counts["real"] % 2 == 0 and r.counts["certified"] == r.counts["real"]
        _solve_matches(m, lm, dict(zip(lm.actuated_names, map(float, v))), q)
    assert sum(r.counts["real"] > 0 for r in results) >= 5
    for v, r in list(zip(V, results))[:2]:              # the total-degree homotopy agrees (independent paths)
        ref = homotopy_solve(ps, dict(zip(lm.actuated_names, map(float, v))))[0]
        assert ref.counts["finite"] == 6 and ref.counts["real"] == r.counts["real"]
        for z in ref.solutions:
            assert np.min(np.abs(r.solutions - z).max(1)) < 1e-8


@pytest.mark.slow
def test_lecture_3rps_ss_by_parameter_homotopy_equals_total_degree(tmp_path, monkeypatch):
    from linkwork.loops.polynomial import homotopy_solve_batch
    from linkwork.mechanisms.parallel import three_rps_ss
    monkeypatch.setenv("LINKWORK_CACHE_DIR", str(tmp_path))
    m = three_rps_ss(0.7, 1.0)
    lm = m.compile()
    ps = polynomial_system(lm)
    V = np.vstack([[1.2, 1.0, 0.8], np.random.default_rng(2).uniform(0.8, 1.3, (5, 3))])
    results, qs = homotopy_solve_batch(ps, V)
    for v, r, q in zip(V, results, qs):
        assert r.complete and r.counts["paths"] == 16 and r.counts["finite"] == 16
        ref, qref = homotopy_solve(ps, dict(zip(("l1", "l2", "l3"), map(float, v))))
        assert r.counts["real"] == ref.counts["real"] == len(q)
        for row in qref:
            assert np.min(np.abs(np.angle(np.exp(1j * (q - row)))).max(1)) < 1e-10
    th = [lm.q_names.index(n) for n in ("theta1", "theta2", "theta3")]
    assert results[0].counts["real"] == 8
    assert np.min(np.abs(qs[0][:, th] - [1.236, 1.348, 0.217]).max(1)) < 1e-3   # the lecture's fsolve answer


@pytest.mark.slow
def test_parameter_homotopy_in_any_units(tmp_path, monkeypatch):
    from linkwork.loops.polynomial import homotopy_solve_batch, start_set_key
    monkeypatch.setenv("LINKWORK_CACHE_DIR", str(tmp_path))
    theta2 = np.array([[0.3], [1.7], [-2.5]])
    got = []
    for s in (1e-6, 1.0, 1e3):
        lm = four_bar(4.0 * s, 1.0 * s, 3.0 * s, 3.5 * s).compile()
        rs, qs = homotopy_solve_batch(polynomial_system(lm), theta2)
        assert all(r.complete and r.counts["finite"] == 2 for r in rs)
        got.append([sorted(q[:, lm.q_names.index("theta4")]) for q in qs])
    assert np.allclose(got[0], got[1], atol=1e-10) and np.allclose(got[2], got[1], atol=1e-10)
    for t2, ref in zip(theta2[:, 0], got[1]):
        assert np.allclose(np.angle(np.exp(1j * np.array(ref))), freudenstein_theta4(4.0, 1.0, 3.0, 3.5, t2), atol=1e-10)
    # nanometre geometries that differ by 1 % get different start sets (the key is relative, not absolute)
    k = [start_set_key(polynomial_system(four_bar(4e-9, 1e-9, 3e-9, c).compile())) for c in (3.5e-9, 3.535e-9)]
    assert k[0] != k[1]
