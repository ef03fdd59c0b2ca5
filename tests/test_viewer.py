"""The interactive viewer (docs/viewer.md): the numbers behind the sliders (ViewerState, no browser),
the viser server and the ``linkwork view`` command, and — marked slow — a real headless Chromium that
loads the page, moves a slider and sees the pose and the picture change.

References are independent of the viewer: lw.kinematics for trees; the four-bar's pin C as a circle
intersection (helpers.four_bar_pin, each branch by its sign) for closed loops; central differences
of the poses for the velocity arrows.
"""

from __future__ import annotations

import base64
import io
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from helpers import four_bar_pin

import linkwork as lw
from linkwork.cli import main
from linkwork.mechanisms.parallel import four_bar
from linkwork.viewer import INSTALL_HINT, Viewer, ViewerState, length_scale

DATA = Path(__file__).resolve().parent / "data"
ROOT = Path(__file__).resolve().parents[1]


def pin_C(st: ViewerState) -> np.ndarray:
    return np.asarray(st.solution.point("C"), float)


def branch(st: ViewerState) -> int:
    """+1 / −1: which circle intersection (helpers.four_bar_pin) the viewer's pin C is, asserting it is one."""
    th = st.inputs["theta2"]
    C = pin_C(st)
    d = {s: np.abs(C - four_bar_pin(th, s)).max() for s in (1, -1)}
    s = min(d, key=d.get)
    assert d[s] < 1e-9, (th, C, d)
    return s


# ============================================================== trees: slider -> lw.kinematics
@pytest.mark.parametrize("source", ["ur5", "puma560", str(DATA / "two_link_arm.urdf")])
def test_tree_sliders_give_the_kinematics_of_those_values(source):
    st = ViewerState(source)
    assert not st.closed and [s.name for s in st.sliders] == list(st.tree.q_names)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = np.array([rng.uniform(max(s.lower, -2.0), min(s.upper, 2.0)) for s in st.sliders])
        assert st.set_inputs(dict(zip(st.input_names, q))) and st.ok and st.status == ""
        ref = lw.kinematics(st.tree, q)
        np.testing.assert_allclose(st.kinematics().p_WB, ref.p_WB, atol=1e-12)
        np.testing.assert_allclose(st.kinematics().R_WB, ref.R_WB, atol=1e-12)
        np.testing.assert_allclose(st.report()["p_WB"], ref.p_WB, atol=1e-12)
        g = st.geometry()
        ends = g["links"].reshape(-1, 3)                        # every body origin is an end of a link
        for i in g["bodies"]:
            assert np.abs(ends - ref.p_WB[i]).max(axis=1).min() < 1e-12


def test_slider_ranges_follow_the_limits_else_pi_or_the_length_scale():
    st = ViewerState(str(DATA / "two_link_arm.urdf"))
    lim = dict(zip(st.tree.q_names, np.asarray(st.tree.q_limits)))
    for s in st.sliders:
        lo, hi = lim[s.name]
        if np.isfinite(lo):
            assert (s.lower, s.upper) == (lo, hi)
        else:
            assert (s.lower, s.upper) == (-math.pi, math.pi)
    assert any(np.isfinite(lim[s.name][0]) for s in st.sliders) and any(
        not np.isfinite(lim[s.name][0]) for s in st.sliders)
    rps = ViewerState("three_rps")                             # legs l: prismatic, home ± s, kept ≥ 0
    for s in rps.sliders:
        assert s.kind == "P" and math.isclose(s.upper, s.value + rps.scale) and s.lower == max(0, s.value - rps.scale)
    b = lw.ModelBuilder()                                       # a model in mm: the range scales with it
    b.add_body("l1", "ground", "P", q_name="j1", xyz=(0, 0, 300.0))
    b.add_body("l2", "l1", "R", q_name="j2", xyz=(200.0, 0, 0))
    mm = ViewerState(b.build())
    assert mm.scale == length_scale(mm.tree) == 500.0 and mm.sliders[0].upper == 500.0


def test_a_tree_input_outside_its_limits_is_shown_and_the_pose_kept():
    st = ViewerState(str(DATA / "two_link_arm.urdf"))
    s = next(s for s in st.sliders if np.isfinite(s.upper))
    before = st.q_tree
    assert st.set_inputs({s.name: s.upper + 1.0}) is False
    assert not st.ok and "outside its limits" in st.status and s.name in st.status
    np.testing.assert_array_equal(st.q_tree, before)
    assert st.set_inputs({"no_such_joint": 0.0}) is False and "no input named no_such_joint" in st.status
    assert st.set_inputs({s.name: float("nan")}) is False and "finite" in st.status
    assert st.set_inputs({s.name: 0.5}) and st.ok and st.status == ""


# ============================================================== closed loops
def test_a_closed_loop_follows_the_slider_on_one_assembly_mode():
    st = ViewerState(four_bar(4.0, 1.0, 3.0, 3.5))
    assert st.closed and st.input_names == ["theta2"]
    start = branch(st)
    for th in np.linspace(st.inputs["theta2"], st.inputs["theta2"] + 2 * np.pi, 25)[1:]:
        assert st.set_inputs({"theta2": th}), st.status
        assert branch(st) == start                             # the crank turns, the mode is kept
        assert float(np.abs(lw.constraints(st.mechanism, st.q_tree)).max()) < 1e-9
    # one big jump (a slider dragged fast) is followed too, on the same mode
    assert st.set_inputs({"theta2": -2.5}) and branch(st) == start


def test_mode_switching_gives_each_mode():
    st = ViewerState("four_bar")
    modes = st.modes()
    assert len(modes) == 2                                      # a four-bar has two circuits
    seen = set()
    th0 = st.inputs["theta2"]
    for k in range(len(modes)):
        assert st.set_inputs({"theta2": th0}) and st.select_mode(k) and st.mode_index() == k
        b = branch(st)
        seen.add(b)
        assert st.report()["mode"] == k
        for th in th0 + np.linspace(0.25, 2.0, 8):              # each mode is followed, not re-solved from home
            assert st.set_inputs({"theta2": th}) and branch(st) == b
    assert seen == {1, -1}
    assert st.select_mode(2) is False and "2 assembly mode(s)" in st.status
    k = st.mode_index()                                         # after a move, still on that branch
    b = branch(st)
    assert st.set_inputs({"theta2": st.inputs["theta2"] + 0.3}) and branch(st) == b
    assert st.listed_modes() == [] and len(st.modes()) == 2 and st.mode_index() is not None
    assert k is not None


def test_an_input_that_does_not_assemble_is_shown_not_raised():
    st = ViewerState(four_bar(4.0, 3.0, 1.0, 1.5, theta2_home=0.0))   # the crank cannot turn past ~0.5 rad
    before, inputs = st.q_tree, dict(st.inputs)
    assert st.set_inputs({"theta2": np.pi}) is False                    # |B − D| = 7 > b + c
    assert not st.ok and "cannot be reached" in st.status and "last good pose" in st.status
    np.testing.assert_array_equal(st.q_tree, before)
    assert st.inputs == inputs and st.report()["ok"] is False
    assert st.set_inputs({"theta2": 0.1}) and st.ok and st.status == ""  # and it carries on from there
    assert abs(np.abs(pin_C(st) - four_bar_pin(0.1, 1, 3.0, 1.0, 1.5)).max()) < 1e-9 or \
        abs(np.abs(pin_C(st) - four_bar_pin(0.1, -1, 3.0, 1.0, 1.5)).max()) < 1e-9


def test_velocity_and_acceleration_arrows_are_derivatives_of_the_pose():
    for st, rates in ((ViewerState("ur5"), {"q1": 0.7, "q2": -0.4, "q3": 1.0}),
                      (ViewerState("three_rps"), {"l1": 0.12, "l2": 0.10, "l3": -0.08})):
        names, p, v = st.velocities(rates)
        assert len(names) == len(st.geometry()["bodies"]) and p.shape == v.shape == (len(names), 3)
        h, a0 = 1e-4, dict(st.inputs)             # O(h²) truncation and solve error / h both ~1e-8
        ps, vs = [], []
        for sgn in (1, -1):
            assert st.set_inputs({n: a0[n] + sgn * h * r for n, r in rates.items()}), st.status
            ps.append(np.asarray(st.kinematics().p_WB, float)[[st.tree.names.index(n) for n in names]])
            vs.append(st.velocities(rates, names)[2])
        fd = (ps[0] - ps[1]) / (2 * h)
        np.testing.assert_allclose(v, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
        assert st.set_inputs(a0)
        _, _, a = st.velocities(rates, names, accelerations=True)     # classical, at q̈_a = 0: dv/dt
        fd = (vs[0] - vs[1]) / (2 * h)
        np.testing.assert_allclose(a, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
        assert np.abs(a).max() > 0.01
        assert np.abs(v).max() > 0.05
        one, _, _ = st.velocities(rates, [names[-1]])
        assert one == [names[-1]]


def test_a_platform_carried_by_a_virtual_chain_gets_its_frame_and_arrow():
    st = ViewerState("delta_robot")                    # platform = the end of the virtual chain px, py, pz
    drawn = {st.tree.names[i] for i in st.geometry()["bodies"]}
    assert "platform" in drawn and not drawn & {"cx", "cy"}
    names, p, v = st.velocities({"theta1": 1.0, "theta2": 1.0, "theta3": 1.0}, ["platform"])
    h, a0 = 1e-4, dict(st.inputs)
    z = []
    for sgn in (1, -1):
        assert st.set_inputs({n: a0[n] + sgn * h for n in a0}), st.status
        z.append(np.asarray(st.kinematics().p_WB, float)[st.tree.names.index("platform")])
    np.testing.assert_allclose(v[0], (z[0] - z[1]) / (2 * h), atol=1e-6)
    assert abs(v[0][2]) > 0.01 and np.abs(v[0][:2]).max() < 1e-9      # equal rates: straight up or down


# ============================================================== the server and the command
def _get(url: str) -> str:
    with urllib.request.urlopen(url, timeout=10) as r:
        return r.read().decode("utf-8", "replace")


def test_the_server_starts_on_a_free_port_moves_and_stops():
    v = Viewer("four_bar", port=0)
    try:
        assert v.port > 0 and v.url == f"http://127.0.0.1:{v.port}"
        assert "<html" in _get(v.url).lower()
        before = v.state.report()["p_WB"]
        assert v.move({"theta2": 2.0}) and v.state.report()["p_WB"] != before
        assert v.sliders["theta2"].value == 2.0 and v.status.content == "status: ok"
        v.arrows.value = True                                  # arrows on: the status gives max |v|
        assert "max |v|" in v.status.content
        v.accel.value = True
        assert "max |v|" in v.status.content and "max |a|" in v.status.content
        v.frames.value = True
        assert v.redraws >= 3
    finally:
        v.stop()
    v.stop()                                                   # idempotent
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", v.port), timeout=2):
        pass


@pytest.mark.slow
def test_lw_view_takes_a_model_or_a_mechanism_and_returns_the_running_viewer():
    for obj in (lw.mechanisms.planar_3r(1.0, 0.8, 0.5), four_bar(4.0, 1.0, 3.0, 3.5)):
        v = lw.view(obj, port=0, block=False)
        try:
            assert isinstance(v, Viewer) and "<html" in _get(v.url).lower()
            assert v.state.closed == (not isinstance(obj, lw.Model))
            assert v._repr_html_().startswith(f'<iframe src="{v.url}"')
        finally:
            v.stop()


def test_the_view_command_serves_and_prints_its_url(capsys):
    assert main(["view", "ur5", "--port", "0", "--duration", "0.3", "--no-browser"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("viewing ur5 (a tree") and "http://127.0.0.1:" in out and "viser" not in out


def test_the_view_command_reads_files_as_every_command_does(monkeypatch, capsys, tmp_path):
    """--mimic and --lock apply (example-robot-data's Panda: 7 sliders, its visuals still drawn), and an
    MJCF file with an <equality> connect is a closed loop; the server itself is stood in for."""
    import linkwork.viewer as viewer_pkg
    from helpers import erd_robots_dir

    seen = []

    class Stand:
        def __init__(self, state, host, port):
            seen.append(state)
            self.state, self.url = state, f"http://{host}:{port}"

        def stop(self):
            pass

    monkeypatch.setattr(viewer_pkg, "Viewer", Stand)
    panda = erd_robots_dir() / "panda_description/urdf/panda.urdf"
    argv = ["view", str(panda), "--duration", "0", "--mimic", "independent", "--lock",
            "panda_finger_joint1=0.02", "panda_finger_joint2=0.02"]
    assert main(argv) == 0
    st = seen[-1]
    assert [s.name for s in st.sliders] == [f"panda_joint{k}" for k in range(1, 8)] and st.urdf == panda
    loop = tmp_path / "loop.xml"
    loop.write_text("""<mujoco><compiler angle="radian"/><worldbody>
      <body name="crank"><joint name="a" axis="0 0 1"/><geom size="0.1"/>
        <body name="rod" pos="1 0 0"><joint name="b" axis="0 0 1"/><geom size="0.1"/></body></body>
      <body name="rocker" pos="3 1 0"><joint name="c" axis="0 0 1"/><geom size="0.1"/></body>
    </worldbody><equality><connect body1="rod" body2="rocker" anchor="2 0 0"/></equality>
    <actuator><motor joint="a"/></actuator></mujoco>""")
    assert main(["view", str(loop), "--duration", "0"]) == 0
    assert seen[-1].closed and "closed loops" in capsys.readouterr().out
    assert ViewerState(str(loop)).closed


def test_the_view_command_without_viser_names_the_extra(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "viser", None)            # `import viser` fails as if not installed
    assert main(["view", "ur5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"linkwork: error: {INSTALL_HINT}"] and 'pip install "linkwork[view]"' in err[0]


@pytest.mark.slow
def test_ctrl_c_stops_the_view_command_cleanly():
    p = subprocess.Popen([sys.executable, "-m", "linkwork", "view", "four_bar", "--port", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        line = p.stdout.readline()
        assert "http://127.0.0.1:" in line, line
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        p.kill()
    assert p.returncode == 130 and err.strip() == "linkwork: interrupted" and "Traceback" not in err + out


# ============================================================== a real browser
class DevTools:
    """The smallest Chrome DevTools Protocol client: one page, calls answered in order, events kept."""

    def __init__(self, ws_url: str):
        import websocket

        self.ws = websocket.create_connection(ws_url, timeout=30, suppress_origin=True)
        self.n, self.events = 0, []

    def __call__(self, method: str, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv())
            if m.get("id") == self.n:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def js(self, expression: str):
        r = self("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def screenshot(self) -> np.ndarray:
        from PIL import Image

        png = base64.b64decode(self("Page.captureScreenshot", format="png")["data"])
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)

    def errors(self) -> list:
        out = []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.exceptionThrown":
                out.append(p["exceptionDetails"].get("exception", {}).get("description") or str(p)[:300])
            elif m == "Runtime.consoleAPICalled" and p.get("type") == "error":
                out.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
            elif m == "Log.entryAdded" and p["entry"].get("level") == "error":
                out.append(p["entry"].get("text", ""))
        return out


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    pytest.fail("the browser test needs Debian's chromium: apt-get install -y chromium", pytrace=False)


def _until(cond, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = cond()
        if got:
            return got
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _start_browser(profile: str):
    p = subprocess.Popen([chromium(), "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                          "--enable-unsafe-swiftshader", "--no-first-run", "--disable-extensions",
                          "--remote-debugging-port=0", f"--user-data-dir={profile}", "--window-size=1000,700",
                          "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    active = Path(profile) / "DevToolsActivePort"
    _until(lambda: active.exists() and len(active.read_text().split()) >= 2, 30, "chromium's DevTools port")
    port = active.read_text().split()[0]
    tabs = json.loads(_get(f"http://127.0.0.1:{port}/json/list"))
    return p, DevTools(next(t for t in tabs if t["type"] == "page")["webSocketDebuggerUrl"])


def _steady_screenshot(page: DevTools, timeout: float = 30.0) -> np.ndarray:
    """A screenshot once the picture stops changing (the scene arrived, the camera settled): two in a row
    0.5 s apart that differ in fewer than 10 pixels."""
    last = page.screenshot()
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        time.sleep(0.5)
        shot = page.screenshot()
        if int((np.abs(shot - last).sum(-1) > 40).sum()) < 10:
            return shot
        last = shot
    raise AssertionError(f"the picture did not settle within {timeout} s")


def _changed_region(a: np.ndarray, b: np.ndarray, panel) -> tuple:
    """(number of changed pixels outside the GUI panel, their bounding box, the drawing's bounding box)."""
    diff = np.abs(a - b).sum(-1) > 40
    ink = (np.abs(a - 255).sum(-1) > 60) | (np.abs(b - 255).sum(-1) > 60)     # not the white background
    x0, y0, x1, y1 = panel
    for m in (diff, ink):
        m[max(int(y0) - 4, 0):int(y1) + 4, max(int(x0) - 4, 0):int(x1) + 4] = False
        m[-60:, :80] = False                                   # the orientation gizmo, bottom left
    box = lambda m: (lambda ys, xs: (xs.min(), ys.min(), xs.max(), ys.max()) if len(xs) else None)(*np.nonzero(m))
    return int(diff.sum()), box(diff), box(ink)


@pytest.mark.slow
def test_a_headless_browser_moves_a_slider_and_sees_the_mechanism_move():
    v = Viewer("four_bar", port=0)
    profile = tempfile.mkdtemp(prefix="linkwork-chromium-")
    proc = None
    try:
        proc, page = _start_browser(profile)
        page("Runtime.enable"), page("Log.enable"), page("Page.enable")
        page("Page.navigate", url=v.url)
        _until(lambda: page.js("document.querySelectorAll('[role=slider]').length") >= 2, 40, "the sliders")
        _until(lambda: page.js("!!document.querySelector('canvas')"), 20, "the 3-D canvas")
        # the play panel's three time-history plots (inputs, passive q, |v|) are uPlot charts on the page
        _until(lambda: page.js("document.querySelectorAll('.uplot').length") >= 3, 20, "the history plots")
        # toasts (e.g. 'software WebGL') come and go by themselves: hide them so they do not count as change
        page.js("document.head.insertAdjacentHTML('beforeend', "
                "'<style>.mantine-Notifications-root{display:none!important}</style>'); 1")
        panel = page.js("""(() => { let e = document.querySelector('[role=slider]');
            while (e.parentElement && e.getBoundingClientRect().width < 250) e = e.parentElement;
            while (e.parentElement && e.parentElement.getBoundingClientRect().width < 500) e = e.parentElement;
            const r = e.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; })()""")
        shot1 = _steady_screenshot(page)
        before = v.state.report()
        label = page.js("document.querySelector('[role=slider]').getAttribute('aria-valuenow')")
        # click the first slider (theta2) at 80 % of its track, as a person would (the mouse, not arrow
        # keys: those also turn viser's camera); Mantine moves the thumb there and viser sends the value
        x0, y0, x1, y1 = page.js("""(() => { const r = document.querySelector('[role=slider]')
            .closest('.mantine-Slider-root').getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; })()""")
        x, y = x0 + 0.8 * (x1 - x0), (y0 + y1) / 2
        page("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)
        page("Input.dispatchMouseEvent", type="mousePressed", x=x, y=y, button="left", clickCount=1)
        page("Input.dispatchMouseEvent", type="mouseReleased", x=x, y=y, button="left", clickCount=1)
        _until(lambda: v.state.inputs["theta2"] > before["inputs"]["theta2"] + 0.5, 20,
               "the server to see the slider move")
        shot2 = _steady_screenshot(page)
        after = v.state.report()
        assert after["ok"] and after["p_WB"] != before["p_WB"]
        assert abs(after["inputs"]["theta2"] - float(
            page.js("document.querySelector('[role=slider]').getAttribute('aria-valuenow')"))) < 1e-9
        assert float(label) == pytest.approx(before["inputs"]["theta2"], abs=1e-2)
        keep = os.environ.get("LINKWORK_VIEWER_SHOTS")           # a folder to keep the two pictures in
        if keep:
            from PIL import Image

            for k, shot in enumerate((shot1, shot2), 1):
                Image.fromarray(shot.astype(np.uint8)).save(Path(keep) / f"viewer_{k}.png")
        n, changed, drawing = _changed_region(shot1, shot2, panel)
        print("panel", panel, "changed pixels", n, "changed box", changed, "drawing box", drawing)
        assert drawing is not None and n > 200, f"the picture did not change ({n} pixels)"
        assert (drawing[0] - 5 <= changed[0] and changed[2] <= drawing[2] + 5 and drawing[1] - 5 <= changed[1]
                and changed[3] <= drawing[3] + 5), (changed, drawing)
        assert page.errors() == []
    finally:
        v.stop()
        if proc is not None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        shutil.rmtree(profile, ignore_errors=True)


# ============================================================== playing a trajectory
def _tree_point_speed_fd(st, q_of_t, t, dt, body):
    """Central difference in t of the body origin's position from lw.kinematics (the reference)."""
    i = st.tree.names.index(body)
    p = [np.asarray(lw.kinematics(st.tree, q_of_t(t + s * dt)).p_WB, float)[i] for s in (1, -1)]
    return (p[0] - p[1]) / (2 * dt)


def test_a_play_of_a_tree_moves_q_along_the_sine_and_records_the_speed_of_the_tool():
    st = ViewerState("ur5")
    T, frac = 3.0, 0.25
    tr = st.sine(period=T, fraction=frac)
    amp = {s.name: frac * (s.upper - s.lower) / 2 for s in st.sliders}     # by hand, from the sliders
    centre = {s.name: min(max(st.inputs[s.name], s.lower + amp[s.name]), s.upper - amp[s.name]) for s in st.sliders}
    q_of_t = lambda t: np.array([centre[n] + amp[n] * math.sin(2 * math.pi * t / T) for n in st.input_names])
    times = np.linspace(0.0, T, 13)
    h = st.play(times, tr)
    assert h.ok.all() and h.points == [st.tree.names[-1]] and h.passive == list(range(st.tree.nq))
    np.testing.assert_allclose(h.q, [q_of_t(t) for t in times], atol=1e-12)
    np.testing.assert_allclose(h.inputs, h.q, atol=0)
    i = st.tree.names.index(h.points[0])
    np.testing.assert_allclose(h.p[:, 0], [np.asarray(lw.kinematics(st.tree, q_of_t(t)).p_WB)[i] for t in times],
                               atol=1e-12)
    fd = np.array([_tree_point_speed_fd(st, q_of_t, t, 1e-5, h.points[0]) for t in times])
    np.testing.assert_allclose(h.v[:, 0], fd, atol=1e-7)
    np.testing.assert_allclose(h.speed[:, 0], np.linalg.norm(fd, axis=1), atol=1e-7)
    assert h.speed.max() > 0.1


def test_a_play_without_rates_differences_the_trajectory_and_a_named_point_can_be_followed():
    b = lw.ModelBuilder()
    b.add_body("l1", "ground", "R", q_name="j1", axis=(0, 0, 1))
    b.add_body("l2", "l1", "R", q_name="j2", xyz=(1.0, 0, 0), axis=(0, 0, 1))
    b.add_frame("tip", "l2", xyz=(0.7, 0.2, 0.0))
    st = ViewerState(b.build())
    assert st.point_names() == ["tip"]
    q_of_t = lambda t: {"j1": 0.3 * t, "j2": 1.0 - 0.5 * t * t}              # a plain function: no .rates
    times = np.linspace(0.0, 1.0, 5)
    h = st.play(times, q_of_t, points=["tip", "l2"])
    for k, t in enumerate(times):                  # tip by hand: planar 2R with a point (0.7, 0.2) on link 2
        a, c = 0.3 * t, 1.0 - 0.5 * t * t
        ad, cd = 0.3, -t
        p = np.array([math.cos(a) + 0.7 * math.cos(a + c) - 0.2 * math.sin(a + c),
                      math.sin(a) + 0.7 * math.sin(a + c) + 0.2 * math.cos(a + c), 0.0])
        v = np.array([-math.sin(a) * ad - (0.7 * math.sin(a + c) + 0.2 * math.cos(a + c)) * (ad + cd),
                      math.cos(a) * ad + (0.7 * math.cos(a + c) - 0.2 * math.sin(a + c)) * (ad + cd), 0.0])
        np.testing.assert_allclose(h.p[k, 0], p, atol=1e-12)
        np.testing.assert_allclose(h.v[k, 0], v, atol=1e-8)          # the rates by central differences
    with pytest.raises(lw.errors.InputError, match="no body or named point nowhere"):
        st.velocities({}, ["nowhere"])


def test_a_play_of_closed_loops_follows_the_loops_and_its_speed_is_the_derivative_of_the_poses():
    st = ViewerState("three_rps")
    T = 4.0
    tr = st.sine(period=T)
    dt = 1e-3
    times = 0.7 + dt * np.arange(-6, 7)
    h = st.play(times, tr, points=["S1", "platform"])
    assert h.ok.all() and set(h.passive).isdisjoint(int(c) for c in st.lm.actuated) and len(h.passive) > 0
    np.testing.assert_allclose(h.inputs, [[tr(t)[n] for n in h.input_names] for t in times], atol=1e-12)
    for q in h.q:
        assert float(np.abs(lw.constraints(st.mechanism, q)).max()) < 1e-9
    fd = (h.p[2:] - h.p[:-2]) / (2 * dt)                       # central differences of the played poses
    np.testing.assert_allclose(h.v[1:-1], fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
    assert np.abs(h.v).max() > 0.01


def test_a_sweep_takes_one_input_from_its_lower_end_to_the_upper_and_back_on_one_mode():
    st = ViewerState(four_bar(4.0, 1.0, 3.0, 3.5))
    s = st.sliders[0]
    start = branch(st)
    h = st.play(np.linspace(0.0, 2.0, 41), st.sweep("theta2", period=2.0), points=["C"])
    assert h.ok.all()
    th = h.inputs[:, 0]
    assert th[0] == pytest.approx(s.lower, abs=1e-6) and th[20] == pytest.approx(s.upper, abs=1e-6)
    assert th[-1] == pytest.approx(s.lower, abs=1e-6) and np.all(np.diff(th[:21]) > 0)
    for k in range(len(th)):                                   # pin C on the starting circuit all the way
        d = {sg: np.abs(h.p[k, 0] - four_bar_pin(th[k], sg)).max() for sg in (1, -1)}
        assert d[start] < 1e-9, (k, d)
    with pytest.raises(lw.errors.InputError, match="no input named nope"):
        st.sweep("nope", 1.0)
    with pytest.raises(lw.errors.InputError, match="positive"):
        st.sine(period=0.0)


def test_the_viewer_plays_draws_the_history_and_stopping_leaves_no_thread():
    v = Viewer("four_bar", port=0)
    try:
        v.period.value = 1.0
        v.arrow_body.value = "point C"
        ref = v.state.sine(1.0)                                # what the play will follow, from here
        v.play.value = True
        _until(lambda: len(v.history) >= 5, 30, "five samples of the play")
        v.play.value = False                                   # the box again: the thread ends
        assert v._player is None and not any(t.name == "linkwork-play" for t in __import__("threading").enumerate())
        rows, st = v.history, v.state
        assert v.sliders["theta2"].value == st.inputs["theta2"] == rows[-1]["inputs"][0]   # the slider moved along
        assert all(r["ok"] for r in rows) and np.diff([r["t"] for r in rows]).min() > 0
        np.testing.assert_allclose([r["inputs"][0] for r in rows], [ref(r["t"])["theta2"] for r in rows], atol=1e-12)
        t, *series = v.plots["q"].data
        assert len(t) == len(rows) and len(series) == len(st.passive_coordinates())
        np.testing.assert_allclose(np.array(series).T, np.array([r["q"] for r in rows])[:, st.passive_coordinates()])
        for r in rows:
            assert float(np.abs(lw.constraints(st.mechanism, r["q"])).max()) < 1e-9
        speed = []                                             # the speed plot: |v| of C at ȧ(t), by the state
        for r in rows:
            assert st.set_inputs({"theta2": r["inputs"][0]})
            speed.append(np.linalg.norm(st.velocities(ref.rates(r["t"]), ["C"])[2][0]))
        np.testing.assert_allclose(v.plots["speed"].data[1], speed, rtol=1e-9)
        assert max(speed) > 0
        assert v._play_rates is None                           # the arrows follow the rate sliders again
        v.arrows.value = True                                  # a play's arrows: v of C at ȧ(t), then at the sliders'
        for rates in (ref.rates(rows[-1]["t"]), None):
            v._play_rates = rates
            v.redraw()
            shown = float(v.status.content.split("max |v| = ")[1].split()[0])
            want = st.velocities(rates or {"theta2": v.rates["theta2"].value}, ["C"])[2][0]
            assert abs(shown - np.linalg.norm(want)) <= 1e-3 * np.linalg.norm(want)
        v.duration.value = 0.4                                 # a duration: the play ends by itself
        v.play.value = True
        _until(lambda: v.play.value is False, 30, "the play to end after its duration")
        assert max(r["t"] for r in v.history) <= 0.4 + 1e-9
        v.duration.value = 0.0
        v.play.value = True
        _until(lambda: len(v.history) >= 2, 30, "a second play")
    finally:
        v.stop()                                               # stopping the server stops the play
    assert not any(t.name == "linkwork-play" for t in __import__("threading").enumerate())


# ============================================================== arrows of named points
@pytest.mark.parametrize("source, rates, points", [
    ("four_bar", {"theta2": 1.3}, ["B", "C"]),
    ("three_rps", {"l1": 0.12, "l2": 0.10, "l3": -0.08}, ["S1", "S3"]),
])
def test_arrows_of_named_points_are_derivatives_of_their_positions(source, rates, points):
    st = ViewerState(source)
    assert set(points) <= set(st.point_names())
    names, p, v = st.velocities(rates, points)
    _, _, a = st.velocities(rates, points, accelerations=True)

    def where(name):                                           # p_WB + R_WB p_BF, composed by hand
        kin, f = st.kinematics(), st.tree.frames[name]
        return np.asarray(kin.p_WB, float)[f.body] + np.asarray(kin.R_WB, float)[f.body] @ np.asarray(f.p_BF, float)

    np.testing.assert_allclose(p, [where(n) for n in points], atol=1e-12)
    h, a0 = 1e-4, dict(st.inputs)
    ps, vs = [], []
    for sgn in (1, -1):
        assert st.set_inputs({n: a0[n] + sgn * h * r for n, r in rates.items()}), st.status
        ps.append(np.array([where(n) for n in points]))
        vs.append(st.velocities(rates, points)[2])
    fd = (ps[0] - ps[1]) / (2 * h)
    np.testing.assert_allclose(v, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
    fd = (vs[0] - vs[1]) / (2 * h)
    np.testing.assert_allclose(a, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
    assert np.abs(v).max() > 0.01 and np.abs(a).max() > 0.001


def test_the_arrows_list_offers_the_named_points():
    v = Viewer("four_bar", port=0)
    try:
        assert {"point B", "point C"} <= set(v.arrow_body.options)
        v.arrow_body.value = "point C"
        v.arrows.value = True
        _, _, vC = v.state.velocities({n: float(h.value) for n, h in v.rates.items()}, ["C"])
        assert f"max |v| = {np.linalg.norm(vC):.4g}" in v.status.content
        pts = np.asarray(v._nodes["velocity"].points)
        np.testing.assert_allclose(pts[0, 0], v.state.solution.point("C"), atol=1e-6)   # float32 on the wire
    finally:
        v.stop()
