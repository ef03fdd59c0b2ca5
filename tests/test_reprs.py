"""Reprs and notebook display (linkwork.notebook): one-line reprs with names and shapes, small HTML tables
whose cells are the results' own numbers, and pictures that decline quietly without Matplotlib."""

from __future__ import annotations

import sys
from html.parser import HTMLParser

import numpy as np
import pytest

import linkwork as lw

VOID = {"br", "hr", "img", "meta", "link", "input", "col"}


class Table(HTMLParser):
    """Checks that tags nest (every opened tag closed, in order) and collects the caption and the cells."""

    def __init__(self):
        super().__init__()
        self.stack, self.rows, self.caption, self.errors = [], [], "", []
        self._cell = None

    def handle_starttag(self, tag, attrs):
        if tag in VOID:
            return
        self.stack.append(tag)
        if tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = ""

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
            return
        self.stack.pop()
        if tag in ("td", "th"):
            self.rows[-1].append(self._cell)
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data
        elif self.stack and self.stack[-1] == "caption":
            self.caption += data


def parse(html: str) -> Table:
    t = Table()
    t.feed(html)
    t.close()
    assert not t.errors and not t.stack, (t.errors, t.stack)
    assert t.rows and all(len(r) == len(t.rows[0]) for r in t.rows), "every row has the header's width"
    return t


def numbers(cell: str) -> np.ndarray:
    return np.array([float(x) for x in cell.strip("[]").split(",")])


def one_line(r: str) -> str:
    assert "\n" not in r and len(r) < 150, (len(r), r)
    return r


@pytest.fixture(scope="module")
def ur5_batch():
    m = lw.mechanisms.ur5()
    q = np.random.default_rng(1).uniform(-2, 2, (1000, m.nq))
    return m, q, lw.kinematics(m, q, np.ones_like(q), 0.5 * np.ones_like(q))


@pytest.fixture(scope="module")
def four_bar():
    return lw.mechanisms.four_bar(4.0, 1.0, 3.0, 3.5)


def test_kinematics_repr_and_html(ur5_batch):
    m, q, kin = ur5_batch
    r = one_line(repr(kin))
    assert r.startswith("Kinematics(") and "(1000,)" in r and f"{m.n_bodies} bodies" in r
    assert m.names[-1] in r and "velocity" in r and "acceleration" in r
    assert str(kin) == r
    t = parse(kin._repr_html_())
    assert t.rows[0][:2] == ["body", "p_WB"]
    assert [row[0] for row in t.rows[1:]] == list(m.names)
    assert "(1000, 7, 3)" in t.caption
    for i, row in enumerate(t.rows[1:]):          # the first sample's values, to the 4 digits shown
        np.testing.assert_allclose(numbers(row[1]), kin.p_WB[0, i], rtol=1e-3, atol=1e-3)
        np.testing.assert_allclose(numbers(row[-1]), kin.a_WB_B[0, i], rtol=1e-3, atol=1e-3)


def test_unbatched_and_symbolic_kinematics():
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    r = one_line(repr(lw.kinematics(m, [0.1, 0.2, 0.3])))
    assert "single" in r and "pose" in r and "velocity" not in r
    ms = lw.mechanisms.planar_3r()
    ks = lw.kinematics(ms, lw.symbolic.joint_symbols(ms)[0])
    assert "symbolic" in one_line(repr(ks))
    assert ks._repr_html_() is None and ks._repr_latex_().startswith("$$")
    empty = lw.kinematics(m, np.zeros((0, m.nq)))
    assert "batch (0,)" in one_line(repr(empty)) and empty._repr_html_() is None     # nothing to show


def test_frame_motion(ur5_batch):
    m, q, kin = ur5_batch
    fm = kin.body(m.names[-1])
    r = one_line(repr(fm))
    assert repr(m.names[-1]) in r and "(1000,)" in r and "in world" in r
    t = parse(fm._repr_html_())
    got = {row[0]: row for row in t.rows[1:]}
    assert set(got) >= {"p_WF", "v_WF_W", "a_WF_W"}
    np.testing.assert_allclose(numbers(got["p_WF"][2]), fm.p_WF[0], rtol=1e-3, atol=1e-3)
    assert got["p_WF"][1] == "(1000, 3)"


def test_loop_solution_and_motion(four_bar):
    th = np.linspace(0.2, 1.2, 5)
    sol = lw.solve(four_bar, {"theta2": th})
    r = one_line(repr(sol))
    assert r.startswith("LoopSolution(") and four_bar.name in r and "(5,)" in r and "converged 5/5" in r
    assert len(repr(sol)) < 150                    # was 5 KB of internals
    t = parse(sol._repr_html_())
    names = [row[0] for row in t.rows[1:]]
    assert names[:-1] == list(sol.model.tree.q_names)
    np.testing.assert_allclose([float(row[1]) for row in t.rows[1:-1]], sol.q_tree[0], rtol=1e-5, atol=1e-6)
    mo = sol.motion({"theta2": np.ones(5)}, {"theta2": np.zeros(5)})
    r = one_line(repr(mo))
    assert r.startswith("LoopMotion(") and "qd qdd" in r and "(5,)" in r
    t = parse(mo._repr_html_())
    np.testing.assert_allclose([float(row[1]) for row in t.rows[1:]], mo.qd_tree[0], rtol=1e-5, atol=1e-6)


def test_modes_mobility_singularity(four_bar):
    modes = lw.assembly_modes(four_bar, {"theta2": 0.4})
    r = one_line(repr(modes))
    assert f"{len(modes)} modes" in r and len(modes) == 2          # the 4-bar's two assembly modes (open/crossed)
    one_line(repr(modes.modes_report))
    r = one_line(repr(modes.result))                                  # the homotopy's own counts
    assert r.startswith("HomotopyResult(") and f"{int(modes.result.real.sum())} real" in r
    rep = lw.mobility(four_bar)
    r = one_line(repr(rep))
    assert "grubler 1" in r and "rank 1" in r                       # Grübler: 3(4 − 1) − 2·4 = 1
    t = parse(rep._repr_html_())
    assert any(row[0].startswith("Grübler") and row[1] == "1" for row in t.rows)
    sr = lw.classify_singularity(four_bar, lw.solve(four_bar, {"theta2": np.linspace(0.2, 1.2, 3)}).q_tree)
    assert "(3,)" in one_line(repr(sr))


def test_monodromy_result_repr():
    from linkwork.homotopy.monodromy import MonodromyResult
    res = MonodromyResult(np.zeros((16, 6), complex), np.zeros(3), loops=9, paths=300, failed=0, stable=True,
                          fresh_checked=2, history=(4, 12, 16), clean=9)
    assert one_line(repr(res)) == "MonodromyResult(16 solutions in 6 unknowns, 9 loops, 300 paths, 9 clean, 0 failed, stable)"


def test_ik_solution_repr():
    m = lw.mechanisms.ur5()
    target = lw.kinematics(m, np.full(m.nq, 0.3))[m.names[-1]]
    sol = lw.inverse_kinematics(m, m.names[-1], (target.R_WF, target.p_WF), guess=np.full(m.nq, 0.25))
    r = one_line(repr(sol))
    assert r.startswith("IKSolution(") and repr(m.names[-1]) in r and "converged 1/1" in r


def test_sweep_result(tmp_path):
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    q = np.random.default_rng(2).uniform(-1, 1, (40, m.nq))
    res = lw.sweep(m, q, progress=False)
    r = one_line(repr(res))
    assert "n 40" in r and "p_WB (40, 5, 3)" in r
    t = parse(res._repr_html_())
    rows = {row[0]: row for row in t.rows[1:]}
    assert set(rows) == set(res.keys())
    np.testing.assert_allclose(numbers(rows["q"][4]), q[0], rtol=1e-3, atol=1e-3)
    many = lw.sweep(m, q, progress=False, outputs=None, out_dir=tmp_path / "s")
    assert "out_dir" in one_line(repr(many))


def test_pictures_decline_without_matplotlib(monkeypatch, four_bar):
    m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    assert m._repr_png_()[:4] == b"\x89PNG"
    for name in [k for k in sys.modules if k == "matplotlib" or k.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)           # `import matplotlib` now raises ImportError
    with pytest.raises(ImportError):
        import matplotlib  # noqa: F401
    assert m._repr_png_() is None
    assert four_bar._repr_png_() is None
    assert lw.mechanisms.planar_3r()._repr_png_() is None          # symbolic: no picture either way
