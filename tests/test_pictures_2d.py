"""Pictures people keep (issue 11, item 2): a planar mechanism is drawn in 2-D in its own plane (``view="auto"``)
or in the view asked for, labels name only the bodies the user named and sit off the markers and each
other; the CLI's ``plot``/``animate --view``; MP4 animations (imageio-ffmpeg's ffmpeg) and the time
histories of an animated trajectory, whose rates are checked against the exact velocity analysis."""

import numpy as np
import pytest

import linkwork as lw
from linkwork import plot
from linkwork.cli import main

P3R = lw.mechanisms.planar_3r(1.0, 0.8, 0.5)


def test_choose_view_finds_the_plane_or_keeps_3d():
    assert plot.choose_view("auto", [[0, 0, 0], [1, 2, 0], [3, 1, 0]]) == (0, 1)
    assert plot.choose_view("auto", [[0, 5, 0], [1, 5, 2]]) == (0, 2)
    assert plot.choose_view("auto", [[0, 0, 0], [1, 2, 3]]) == (0, 1, 2)
    assert plot.choose_view("auto", [[0, 0, 0], [1, 2, 1e-12]]) == (0, 1)      # rounding is flat
    assert plot.choose_view("yz", [[0, 0, 0], [1, 2, 3]]) == (1, 2)
    with pytest.raises(lw.InputError, match="view must be"):
        plot.choose_view("top", [[0, 0, 0]])


def test_labels_keep_off_markers_and_each_other():
    anchors = np.array([[0.0, 0.0], [0.05, 0.0], [0.1, 0.0], [0.15, 0.0]])      # crowded
    markers = np.array([[0.0, 0.0], [0.05, 0.0], [0.1, 0.0], [0.15, 0.0], [0.0, 0.3]])
    at = plot.place_labels(anchors, markers, 0.1)
    d = np.linalg.norm(at[:, None] - np.concatenate([markers, at])[None], axis=-1)
    d[np.arange(4), len(markers) + np.arange(4)] = np.inf                        # a label and itself
    assert np.all(np.linalg.norm(at - anchors, axis=1) == pytest.approx(0.1))    # each beside its anchor
    assert d.min() >= 0.09 - 1e-12


def _texts(fig):
    return sorted(t.get_text() for t in fig.axes[0].texts)


def test_planar_in_2d_spatial_in_3d_and_only_user_names():
    fig = plot.draw(lw.kinematics(P3R, [0.3, 0.4, -0.2]))
    assert fig.axes[0].name == "rectilinear" and _texts(fig) == ["link1", "link2", "link3", "tool"]
    assert fig.axes[0].get_xlabel() == "x [m]" and fig.axes[0].get_ylabel() == "y [m]"
    fig = plot.draw(lw.kinematics(P3R, [0.3, 0.4, -0.2]), view="3d")
    assert fig.axes[0].name == "3d"
    rps = lw.mechanisms.three_rps(0.7, 1.0)
    sol = lw.solve(rps, {"l1": 1.2, "l2": 1.0, "l3": 0.8}, guess={"theta1": 1.2, "theta2": 1.3, "theta3": 0.2})
    fig = plot.draw(sol.kinematics, loops=rps.compile())
    names = _texts(fig)
    assert fig.axes[0].name == "3d" and "platform" in names
    assert all("__" not in n and not n.startswith("|") for n in names)          # no internal bodies
    assert any("__" in n for n in sol.kinematics.model.names)                     # (there are some)


def test_cli_plot_and_animate_views(tmp_path, capsys):
    out = tmp_path / "a.png"
    assert main(["plot", "four_bar", "--set", "theta2=0.8", "-o", str(out)]) == 0
    assert out.stat().st_size > 5000
    assert main(["plot", "ur5", "--q", "q2=-1", "--view", "xz", "-o", str(tmp_path / "b.png")]) == 0
    traj = tmp_path / "t.csv"
    traj.write_text("theta2\n" + "\n".join(f"{0.1 * k}" for k in range(6)) + "\n")
    assert main(["animate", "four_bar", "--trajectory", str(traj), "-o", str(tmp_path / "c.gif"), "--quiet"]) == 0
    assert (tmp_path / "c.gif").stat().st_size > 5000
    assert main(["plot", "ur5", "--q", "q2=-1", "--view", "top", "-o", str(tmp_path / "d.png")]) == 2
    assert "invalid choice" in capsys.readouterr().err


@pytest.mark.slow
def test_animate_mp4_and_the_time_histories_against_the_exact_rates(tmp_path, monkeypatch, capsys):
    import imageio_ffmpeg

    from linkwork.cli import commands_pictures
    t = np.linspace(0.0, 1.0, 41)
    theta2 = 0.5 + 0.8 * np.sin(2.0 * t)
    traj = tmp_path / "t.csv"
    traj.write_text("t,theta2\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, theta2)))
    seen = {}
    real = commands_pictures.plot.histories

    def keep(path, tt, series, title=None):
        seen.update(t=tt, series=series)
        real(path, tt, series, title)
    monkeypatch.setattr(commands_pictures.plot, "histories", keep)
    out, hist = tmp_path / "a.mp4", tmp_path / "h.png"
    assert main(["animate", "four_bar", "--trajectory", str(traj), "-o", str(out), "--histories", str(hist),
                 "--quiet"]) == 0
    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == 41 and hist.stat().st_size > 10000
    # the plotted rates (differences of the followed samples) against the library's exact velocity analysis
    fb = lw.mechanisms.four_bar(4.0, 1.0, 3.0, 3.5)
    qd_plot = seen["series"]["q̇ [rad/s, m/s]"]
    for k in (5, 20, 35):
        sol = lw.solve(fb, {"theta2": theta2[k]}, guess={"phi3": seen["series"]["q [rad, m]"]["phi3"][k],
                                                         "theta4": seen["series"]["q [rad, m]"]["theta4"][k]})
        mot = sol.motion({"theta2": 1.6 * np.cos(2.0 * t[k])})
        for name in ("phi3", "theta4"):
            assert abs(qd_plot[name][k] - float(mot.qd[name])) < 2e-3 * (1 + abs(float(mot.qd[name]))), name
        acc = sol.motion({"theta2": 1.6 * np.cos(2.0 * t[k])}, {"theta2": -3.2 * np.sin(2.0 * t[k])})
        for name in ("B", "C"):                      # the points' |v| and |a|: differences against the exact ones
            exact = float(np.linalg.norm(mot.point(name).v_WF_W))
            assert abs(seen["series"]["point speed |v| [m/s]"][name][k] - exact) < 2e-3 * (1 + exact), name
            exact = float(np.linalg.norm(acc.point(name).a_WF_W))
            assert abs(seen["series"]["point acceleration |a| [m/s²]"][name][k] - exact) < 1e-2 * (1 + exact), name
    assert "h.png: q, q̇, q̈ of 3 coordinates, |v| and |a| of 2 point(s)" in capsys.readouterr().out


@pytest.mark.parametrize("unit", [1.0, 1000.0])
def test_a_planar_workspace_is_drawn_in_2d_and_a_spatial_one_in_3d(tmp_path, unit):
    """sweep_plot's workspace: points in a plane z = c (in m or mm; unassembled samples nan) in 2-D over the
    other two axes, equal scales; points off every plane in 3-D; one swept input: the identically-zero z
    column left out and the input's unit on the axis."""
    rng = np.random.default_rng(0)
    a, b = rng.uniform(0, 1, (2, 200))
    header = ["a", "b", "P.x", "P.y", "P.z"]
    planar = np.stack([a, b, unit * np.cos(a), unit * np.sin(b), np.full(200, 0.3 * unit)], -1)
    planar[:7, 2:] = np.nan
    fig = plot.sweep_plot(tmp_path / "w.png", header, planar, ["a", "b"], ["P"], "five")
    assert fig.axes[0].name == "rectilinear" and fig.axes[0].get_xlabel() == "x [m]" and \
        fig.axes[0].get_ylabel() == "y [m]"
    np.testing.assert_allclose(fig.axes[0].collections[0].get_offsets()[7:], planar[7:, 2:4])
    side = planar[:, [0, 1, 4, 2, 3]]                        # the plane x = c: drawn over y and z
    fig = plot.sweep_plot(tmp_path / "s.png", header, side, ["a", "b"], ["P"])
    assert (fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()) == ("y [m]", "z [m]")
    spatial = planar.copy()
    spatial[:, 4] = unit * a * b
    assert plot.sweep_plot(tmp_path / "3.png", header, spatial, ["a", "b"], ["P"]).axes[0].name == "3d"
    history = np.c_[a, np.cos(a), np.sin(a), np.zeros(200)]
    fig = plot.sweep_plot(tmp_path / "h.png", ["a", "P.x", "P.y", "P.z"], history, ["a"], ["P"], units={"a": "rad"})
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["P.x", "P.y"]
    assert fig.axes[-1].get_xlabel() == "a [rad]"
    for f in ("w.png", "s.png", "3.png", "h.png"):
        assert (tmp_path / f).stat().st_size > 5000
