"""Pictures are real images with non-trivial content, and their geometry is right."""

import numpy as np
import pytest

import linkwork as lw
from linkwork import plot
from linkwork.testing import random_state, random_tree


def _image_stats(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    rgb = img[..., :3]
    non_white = np.mean(np.any(rgb < 0.95, axis=-1))
    return img.shape, non_white, len(np.unique(rgb.reshape(-1, 3).round(2), axis=0))


@pytest.mark.slow
def test_draw_writes_a_non_blank_png(tmp_path):
    m = lw.mechanisms.planar_3r(1.0, 0.8, 0.5)
    out = tmp_path / "arm.png"
    plot.save(plot.draw(lw.kinematics(m, [0.3, 0.6, -0.4]), frames=True, title="3R"), out)
    shape, ink, colours = _image_stats(out)
    assert shape[0] > 300 and shape[1] > 300
    assert 0.01 < ink < 0.9          # something is drawn, and it is not a solid fill
    assert colours > 10              # links, joints, axes in several colours


def test_segments_follow_the_chain_geometry():
    m = lw.mechanisms.planar_3r(1.0, 0.8, 0.5)
    th = np.array([0.3, 0.6, -0.4])
    g = plot.segments(lw.kinematics(m, th))
    c = np.cumsum(th)
    elbow = np.array([np.cos(c[0]), np.sin(c[0]), 0.0])
    np.testing.assert_allclose(g["joints"][1], elbow, atol=1e-15)
    tip = elbow + 0.8 * np.array([np.cos(c[1]), np.sin(c[1]), 0]) + 0.5 * np.array([np.cos(c[2]), np.sin(c[2]), 0])
    np.testing.assert_allclose(g["origins"][-1], tip, atol=1e-15)
    assert g["joint_types"] == ["R", "R", "R", "fixed"]


@pytest.mark.slow
def test_svg_and_animation(tmp_path):
    m = random_tree(5, seed=2)
    q, _, _ = random_state(m, (6,), seed=1)
    kin = lw.kinematics(m, q)
    plot.save(plot.draw(kin, index=(0,)), tmp_path / "tree.svg")
    assert (tmp_path / "tree.svg").read_text().lstrip().startswith("<?xml")
    plot.animate(kin, tmp_path / "motion.gif", fps=5)
    from PIL import Image

    with Image.open(tmp_path / "motion.gif") as im:
        assert im.n_frames == 6 and im.size[0] > 200


def test_bad_input():
    m = lw.mechanisms.planar_3r()
    import sympy as sp

    kin = lw.kinematics(m, list(sp.symbols("a b c")))
    with pytest.raises(lw.InputError, match="numeric"):
        plot.draw(kin)
    mn = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    with pytest.raises(lw.InputError, match="select one configuration"):
        plot.draw(lw.kinematics(mn, np.zeros((2, 3))))
    with pytest.raises(lw.InputError, match="at least 2"):
        plot.animate(lw.kinematics(mn, np.zeros(3)), "x.gif")


def test_notebook_reprs():
    """A model renders as a PNG in Jupyter; symbolic results render as LaTeX."""
    png = lw.mechanisms.puma560()._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    assert lw.mechanisms.planar_3r()._repr_png_() is None          # symbolic lengths: no picture
    m = lw.mechanisms.planar_3r()
    th, thd, _ = lw.symbolic.joint_symbols(m)
    tex = lw.kinematics(m, th, thd)._repr_latex_()
    assert tex.startswith("$$") and r"\dot{\theta}_{1}" in tex and r"{}^{3}V_{3}" in tex
    assert lw.kinematics(lw.mechanisms.planar_3r(1.0, 1.0, 1.0), [0.0] * 3)._repr_latex_() is None
    view = lw.symbolic.show(lw.kinematics(m, th, thd).w_WB_B[3])
    assert r"\dot{\theta}_{1} + \dot{\theta}_{2} + \dot{\theta}_{3}" in view._repr_latex_()


def test_closed_loop_pictures_include_the_cut_joints():
    """A solved 4-bar: the cut joint's two sides are drawn and coincide (the loop is closed)."""
    m = lw.mechanisms.four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)
    sol = lw.solve(m, {"theta2": np.linspace(0.5, 1.5, 4)})
    kin = sol.kinematics
    extra = plot.closure_segments(m, kin, (1,))
    assert len(extra["joints"]) == len(m.compile().cut_joints) >= 1
    assert extra["dashed"] == []                        # closed: no gap between the cut joint's frames
    for loc, _ in extra["joints"]:                      # the cut joint sits where both its bodies say
        assert np.all(np.isfinite(loc))
    fig = plot.draw(kin, index=(1,), loops=m)
    n_lines_with = len(fig.axes[0].lines)
    n_lines_without = len(plot.draw(kin, index=(1,)).axes[0].lines)
    assert n_lines_with == n_lines_without + len(extra["links"])


@pytest.mark.slow
def test_distance_constraints_are_dashed(tmp_path):
    m = lw.mechanisms.three_rps_ss(0.7, 1.0)
    sol = lw.solve(m, {"l1": 1.2, "l2": 1.0, "l3": 0.8})
    extra = plot.closure_segments(m, sol.kinematics)
    assert len(extra["dashed"]) == 3
    for seg in extra["dashed"]:                         # each is a platform side: a√3 long
        assert np.linalg.norm(seg[1] - seg[0]) == pytest.approx(0.7 * np.sqrt(3), abs=1e-9)
    solb = lw.solve(m, {"l1": np.array([1.2, 1.1]), "l2": np.array([1.0, 1.0]), "l3": np.array([0.8, 0.85])})
    plot.animate(solb.kinematics, tmp_path / "rps.gif", fps=2, loops=m)
    assert (tmp_path / "rps.gif").stat().st_size > 1000


def test_driven_legs_are_drawn_and_virtual_chains_are_not():
    """Stewart–Gough in the driven-distance form: six solid legs of the solved lengths; the
    virtual free chain and the length coordinates are not drawn."""
    ang = np.deg2rad([0, 50, 120, 170, 240, 290])
    B = np.stack([np.cos(ang), np.sin(ang), 0 * ang], -1)
    P = 0.5 * np.stack([np.cos(ang + 0.4), np.sin(ang + 0.4), 0 * ang], -1)
    m = lw.mechanisms.stewart_gough_ss(B, P, home_height=1.0)
    pose_p = np.array([0.05, -0.02, 1.1])                       # lengths from a pose (inverse kinematics)
    lengths = {f"l{i + 1}": float(np.linalg.norm(pose_p + P[i] - B[i])) for i in range(6)}
    sol = lw.solve(m, lengths)
    kin = sol.kinematics
    extra = plot.closure_segments(m, kin)
    legs = sorted(float(np.linalg.norm(s[1] - s[0])) for s in extra["links"])
    np.testing.assert_allclose(legs, sorted(lengths.values()), atol=1e-9)
    skip = plot.virtual_bodies(m)
    names = {kin.model.names[i] for i in skip}
    assert {"cx", "cy", "cz", "platform", "|l1|", "|l6|"} <= names
    drawn = plot.segments(kin, (), skip)
    assert len(drawn["joints"]) == kin.model.n_bodies - 1 - len(skip)
    fig = plot.draw(kin, loops=m)
    assert len(fig.axes[0].lines) >= 6


def test_mechanism_renders_as_a_picture_in_notebooks():
    png = lw.mechanisms.three_rps(0.7, 1.0)._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    m = lw.mechanisms.three_rps(0.7, 1.0)
    m.home = {}                                   # no actuated values to assemble at: no picture
    assert m._repr_png_() is None
