"""The browser viewer: a :class:`~linkwork.viewer.state.ViewerState` wired to a viser server.

`viser <https://viser.studio>`_ (the ``view`` extra) serves a three.js scene and GUI widgets
from this process to a local browser page (no internet).  The scene shows every body as a
link between its joint frames (dark grey; a cut joint's two halves too), distance constraints
(SS rods) as blue-grey bars, joints as markers (revolute blue, prismatic orange, others green), and — with
*frames* — every body's x, y, z axes (red, green, blue).  The panel has one slider per input
(:attr:`ViewerState.sliders`), *frames*, *velocity arrows* with one *rate* slider per input
(rad/s, or length units/s; each starts at 1) and the body origin or named point (``point C``) that
gets the arrow (default: every body origin), and for closed loops the *assembly mode* list (filled in
the background by :meth:`ViewerState.modes` at the current inputs) and a status line.

*play* moves the inputs along a trajectory (:meth:`ViewerState.sine`: every input about its value,
or :meth:`ViewerState.sweep` of one input over its slider range and back; period T) in a thread, one
:meth:`ViewerState.play_step` (the sliders' own path: closed loops followed) per frame, and plots the
time histories — the inputs, q (the passive coordinates of closed loops), |v| of the *arrows of*
point (the last body for "all") — in uPlot panels; unticking *play*, the duration running out or
:meth:`Viewer.stop` ends the thread (joined).  A URDF's visuals (:mod:`linkwork.viewer.meshes`) are
scene nodes added once and moved with their bodies; *meshes* shows or hides them, and a file that
cannot be drawn is a note on the status line.

A velocity arrow is v_WB_W · τ from the body's origin, with one τ for all arrows chosen so
that the longest is 0.3 of the length scale; the status line gives max |v|.  *acceleration arrows*
do the same (orange) for the classical acceleration a_WB_W at those rates and zero input
accelerations (q̈_a = 0: a = dv/dt along the path a(t) = a + ȧ t).

viser is imported when a viewer starts; without it :func:`require_viser` raises an
ImportError naming ``pip install "linkwork[view]"``.
"""

from __future__ import annotations

import contextlib
import io
import sys
import threading
import time

import numpy as np

from ..errors import LinkworkError
from ..joints import ANGULAR
from .meshes import urdf_visuals, visual_mesh, visual_poses
from .state import ViewerState

__all__ = ["Viewer", "view", "require_viser", "INSTALL_HINT"]

INSTALL_HINT = 'the viewer needs viser: pip install "linkwork[view]"'
_ALL = "all bodies"
_SINE = "sine (all inputs)"
_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
            "#17becf")
#: seconds between two samples of a play, and the most samples the history panel keeps
_FRAME, _KEEP = 0.05, 600
_JOINT_COLOURS = {"R": (31, 119, 180), "P": (255, 127, 14)}


def require_viser():
    """The viser module, or an ImportError naming the ``view`` extra."""
    try:
        import viser
    except ImportError as e:
        raise ImportError(INSTALL_HINT) from e
    return viser


def _wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices (..., 3, 3)."""
    from viser import transforms

    return np.asarray(transforms.SO3.from_matrix(np.asarray(R, float)).wxyz)


class Viewer:
    """A running viewer of ``source`` (a Model, a Mechanism, a file or shipped name, or a ViewerState).

    ``url`` is where to point a browser; ``state`` the numbers shown; :meth:`move` sets inputs as a
    slider would; :meth:`stop` ends the server.  ``port=0`` takes a free port.

    >>> v = Viewer("planar_3r", port=0)
    >>> v.move({"theta1": 0.5}), v.state.inputs["theta1"], v.sliders["theta1"].value
    (True, 0.5, 0.5)
    >>> v.stop()
    """

    def __init__(self, source, *, host: str = "127.0.0.1", port: int = 8080, name: str | None = None):
        viser = require_viser()
        self.state = source if isinstance(source, ViewerState) else ViewerState(source, name=name)
        with contextlib.redirect_stdout(io.StringIO()):          # viser's own banner: we print one URL
            self.server = viser.ViserServer(host=host, port=port, label=f"linkwork · {self.state.name}",
                                            verbose=False)
        self.host, self.port = host, self.server.get_port()
        self._lock = threading.RLock()
        self._modes_busy = threading.Lock()
        self._echo = threading.local()
        self._nodes: dict = {}
        self.redraws, self._mesh_note = 0, ""
        self._stop_play = threading.Event()
        self._player: threading.Thread | None = None
        self.history: list = []                   # the samples of the last play (ViewerState.play_step rows)
        self._play_rates: dict | None = None      # while a trajectory plays: its rates, for the arrows
        self._build_gui()
        self._build_meshes()
        self._build_play()
        self._camera()
        self.redraw()
        if self.state.closed:
            import sympy  # noqa: F401 - the mode search imports it; first imports racing in two threads break

            self._list_modes_later()

    @property
    def url(self) -> str:
        host = "localhost" if self.host in ("0.0.0.0", "") else self.host
        return f"http://{host}:{self.port}"

    # ------------------------------------------------------------------ the panel
    def _build_gui(self) -> None:
        gui, st = self.server.gui, self.state
        gui.add_markdown(f"**{st.name}**: " + ("closed loops; the sliders are the actuated joints"
                                               if st.closed else "a tree; one slider per joint"))
        self.status = gui.add_markdown("status: ok")
        self.sliders = {}
        with gui.add_folder("inputs"):
            for s in st.sliders:
                h = gui.add_slider(f"{s.name} ({'rad' if s.kind == 'R' else 'length'})", s.lower, s.upper,
                                   s.step, s.value)
                h.on_update(lambda _e, n=s.name: self._on_slider(n))
                self.sliders[s.name] = h
        if st.closed:
            self.mode_list = gui.add_dropdown("assembly mode", ["(searching…)"])
            self.mode_list.on_update(lambda _e: self._on_mode())
            gui.add_button("list modes here").on_click(lambda _e: self._list_modes_later())
        self.frames = gui.add_checkbox("frames", False)
        self.frames.on_update(lambda _e: self.redraw())
        with gui.add_folder("motion"):
            self.arrows = gui.add_checkbox("velocity arrows", False)
            self.accel = gui.add_checkbox("acceleration arrows", False)
            names = [st.tree.names[i] for i in st.geometry()["bodies"]]
            self._arrow_names = {_ALL: None, **{n: n for n in names},
                                 **{f"point {n}": n for n in st.point_names()}}
            self.arrow_body = gui.add_dropdown("arrows of", list(self._arrow_names))
            self.rates = {}
            for s in st.sliders:
                u = 1.0 if s.kind in ANGULAR else st.scale
                self.rates[s.name] = gui.add_slider(f"rate {s.name}", -2 * u, 2 * u, u / 100, u)
            for h in (self.arrows, self.accel, self.arrow_body, *self.rates.values()):
                h.on_update(lambda _e: self.redraw())

    def _camera(self) -> None:
        g = self.state.geometry()
        pts = np.concatenate([g["links"].reshape(-1, 3), g["origins"]])
        lo, hi = pts.min(0), pts.max(0)
        centre, r = (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)) / 2, 0.5 * self.state.scale)
        self.server.scene.set_up_direction("+z")
        cam = self.server.initial_camera
        cam.look_at = tuple(centre)
        planar = hi[2] - lo[2] < 1e-9 * self.state.scale            # drawn in the xy plane: look from above
        direction = np.array([0.0, -0.35, 1.0]) if planar else np.array([0.45, -0.8, 0.55])
        cam.position = tuple(centre + 2.6 * r * direction / np.linalg.norm(direction))

    # ------------------------------------------------------------------ callbacks
    def _on_slider(self, name: str) -> None:
        value = float(self.sliders[name].value)
        if value != self.state.inputs.get(name):          # not an echo of the state's own value
            self.move({name: value}, sync_sliders=False)

    def move(self, values, *, sync_sliders: bool = True) -> bool:
        """Set inputs as the sliders would (True when the pose follows), redraw, relist the modes."""
        with self._lock:
            ok = self.state.set_inputs(values)
            if sync_sliders:                              # the sliders show what was asked for
                for n, v in values.items():
                    if n in self.sliders:
                        self.sliders[n].value = float(v)
            self.redraw()
        if self.state.closed:
            self._list_modes_later()
        return ok

    def _on_mode(self) -> None:
        if getattr(self._echo, "on", False) or not self.mode_list.value.startswith("mode "):
            return
        k = int(self.mode_list.value.split()[1]) - 1
        with self._lock:
            if k != self.state.mode_index():              # not an echo of the mode shown
                self.state.select_mode(k)
                self.redraw()

    def _list_modes_later(self) -> None:
        """List the modes at the current inputs in a thread (one at a time; again if the inputs moved)."""
        def work():
            if not self._modes_busy.acquire(blocking=False):
                return
            try:
                while True:
                    here = dict(self.state.inputs)
                    found = self.state.modes()
                    if here == self.state.inputs:
                        break
                if self.server is not None:                # not stopped meanwhile
                    self._show_modes(found)
            except Exception as e:   # noqa: BLE001 - a background search must not kill the server
                if self.server is not None:
                    self._set_status(f"mode search failed: {e}")
            finally:
                self._modes_busy.release()

        threading.Thread(target=work, daemon=True, name="linkwork-modes").start()

    def _show_modes(self, found) -> None:
        k = self.state.mode_index()
        options = [f"mode {i + 1}" for i in range(len(found))] or ["(none found)"]
        if found and k is None:
            options = ["(followed)", *options]
        self._echo.on = True           # this thread's own settings call _on_mode back at once: not a pick
        try:
            self.mode_list.options = options
            self.mode_list.value = options[0] if k is None else f"mode {k + 1}"
        finally:
            self._echo.on = False

    # ------------------------------------------------------------------ the scene
    def _put(self, key: str, add, arrays: dict, **kw) -> None:
        """Add scene node ``key`` (``add(name, **arrays, **kw)``), or — when it exists with arrays of the
        same shapes — update its arrays in place (no flicker while a slider is dragged)."""
        h = self._nodes.get(key)
        if h is not None and all(np.shape(getattr(h, a)) == np.shape(v) for a, v in arrays.items()):
            for a, v in arrays.items():
                setattr(h, a, v)
            if "visible" in kw:
                h.visible = kw["visible"]
            return
        self._drop(key)
        self._nodes[key] = add(f"/mechanism/{key}", **arrays, **kw)

    def _drop(self, key: str) -> None:
        old = self._nodes.pop(key, None)
        if old is not None:
            old.remove()

    def redraw(self) -> None:
        """Draw the state's pose (links, joints, frames, arrows) and its status."""
        with self._lock:
            if self.server is None:
                return
            st, scene = self.state, self.server.scene
            g, s = st.geometry(), st.scale
            self._put("links", scene.add_line_segments, {"points": g["links"]}, colors=(60, 60, 60),
                      thickness=0.012 * s)
            if len(g["dashed"]):                          # distance constraints: the rods of SS pairs
                self._put("rods", scene.add_line_segments, {"points": g["dashed"]}, colors=(70, 90, 170),
                          thickness=0.008 * s)
            else:
                self._drop("rods")
            colours = np.array([_JOINT_COLOURS.get(t, (44, 160, 44)) for t in g["joint_types"]], np.uint8)
            small = self.meshes is not None and bool(self.meshes.value)     # markers smaller beside meshes
            key, other = ("joints_small", "joints") if small else ("joints", "joints_small")
            self._drop(other)
            self._put(key, scene.add_point_cloud, {"points": g["joints"]}, colors=colours.reshape(-1, 3),
                      point_size=(0.02 if small else 0.05) * s, point_shape="circle", precision="float32")
            b = g["bodies"]
            self._put("frames", scene.add_batched_axes, {"batched_wxyzs": _wxyz(g["rotations"][b]),
                                                         "batched_positions": g["origins"][b]},
                      axes_length=0.12 * s, axes_radius=0.006 * s, visible=bool(self.frames.value))
            self._draw_meshes()
            self._set_status(self._draw_arrows())
            self.redraws += 1

    def _draw_arrows(self) -> str:
        parts = [self._arrows("velocity", self.arrows.value, False, (150, 40, 200), "v", "s"),
                 self._arrows("acceleration", self.accel.value, True, (230, 120, 20), "a", "s²")]
        return "; ".join(p for p in parts if p)

    def _arrows(self, key: str, on: bool, accelerations: bool, colour, sym: str, unit: str) -> str:
        """Arrows x·τ (x = v or a of the chosen origins), one τ so that the longest is 0.3 of the scale; at the
        rate sliders' rates, or while a trajectory plays at its own rates ȧ(t)."""
        if not on:
            self._drop(key)
            return ""
        body = self._arrow_names.get(self.arrow_body.value)
        try:
            rates = self._play_rates or {n: float(h.value) for n, h in self.rates.items()}
            _, p, x = self.state.velocities(rates, None if body is None else [body], accelerations)
        except (LinkworkError, np.linalg.LinAlgError) as e:
            self._drop(key)
            return f"no {key} here: {e}"
        xmax = float(np.linalg.norm(x, axis=-1).max(initial=0.0))
        s = self.state.scale
        tau = 0.3 * s / xmax if xmax > 0 else 0.0
        self._put(key, self.server.scene.add_arrows, {"points": np.stack([p, p + tau * x], 1)},
                  colors=colour, shaft_radius=0.008 * s, head_radius=0.02 * s, head_length=0.04 * s)
        return f"max |{sym}| = {xmax:.4g} (arrows drawn × {tau:.3g} {unit})"

    def _set_status(self, extra: str = "") -> None:
        st = self.state
        text = ("ok" if st.ok else st.status) + (f"; {extra}" if extra else "") + self._mesh_note
        self.status.content = f"status: {text}"

    # ------------------------------------------------------------------ playing a trajectory
    def _build_play(self) -> None:
        gui, st = self.server.gui, self.state
        with gui.add_folder("play"):
            self.trajectory = gui.add_dropdown("trajectory", [_SINE, *[f"sweep {n}" for n in st.input_names]])
            self.period = gui.add_number("period T (s)", 4.0, min=0.1, max=600.0, step=0.1)
            self.duration = gui.add_number("duration (s; 0: until stopped)", 0.0, min=0.0, max=3600.0, step=0.5)
            self.play = gui.add_checkbox("play", False)
            self.play.on_update(lambda _e: self.start_play() if self.play.value else self.stop_play())
            ins, q = st.input_names, [st.tree.q_names[c] for c in st.passive_coordinates()]
            self.plots = {"inputs": self._plot("q (every joint)" if not st.closed else "inputs", ins)}
            if st.closed:
                self.plots["q"] = self._plot("passive q", q)
            self.plots["speed"] = self._plot("|v| of the point of 'arrows of'", ["|v|"])     # titled when played

    def _plot(self, title: str, labels):
        series = [{"label": "t (s)"}, *({"label": n, "stroke": _PALETTE[i % len(_PALETTE)], "width": 1.5}
                                        for i, n in enumerate(labels))]
        return self.server.gui.add_uplot(tuple(np.zeros(1) for _ in series), tuple(series), title=title,
                                         scales={"x": {"time": False}}, aspect=1.6)   # t in seconds, not dates

    def _trajectory(self):
        st, T, name = self.state, float(self.period.value), self.trajectory.value
        return st.sine(T) if name == _SINE else st.sweep(name[len("sweep "):], T)

    def start_play(self) -> None:
        """Play the chosen trajectory in a thread (ViewerState.play_step each frame) until :meth:`stop_play`,
        the duration or :meth:`stop`; the history panel shows t -> inputs, q, |v| as it plays."""
        with self._lock:
            if self.server is None or (self._player is not None and self._player.is_alive()):
                return
            try:
                traj = self._trajectory()
            except LinkworkError as e:
                self._set_status(f"cannot play: {e}")
                return
            self._stop_play.clear()
            self.history = []
            self._player = threading.Thread(target=self._play_loop, args=(traj, float(self.duration.value)),
                                            daemon=True, name="linkwork-play")
            self._player.start()

    def stop_play(self) -> None:
        """Stop a play and wait for its thread to end (idempotent)."""
        self._stop_play.set()
        player = self._player
        if player is not None and player is not threading.current_thread():
            player.join(timeout=60)
        self._player = None

    def _play_loop(self, traj, duration: float) -> None:
        t0 = time.monotonic()
        try:
            while not self._stop_play.is_set():
                t = time.monotonic() - t0
                if duration > 0 and t > duration:
                    break
                with self._lock:
                    if self.server is None:
                        return
                    point = self._arrow_names.get(self.arrow_body.value)
                    self._play_rates = dict(traj.rates(t)) if hasattr(traj, "rates") else None
                    row = self.state.play_step(traj, t, None if point is None else [point])
                    row["point"] = point or self.state.default_point()
                    self.history = [*self.history[-_KEEP + 1:], row]
                    for n, x in zip(self.state.input_names, row["inputs"]):
                        self.sliders[n].value = float(x)          # equal to the state's: no second move
                    self.redraw()
                    self._draw_history()
                self._stop_play.wait(max(0.0, _FRAME - (time.monotonic() - t0 - t)))
        except Exception as e:   # noqa: BLE001 - a play must not kill the server
            if self.server is not None:
                self._set_status(f"play stopped: {e}")
        finally:
            self._play_rates = None                                # the arrows follow the sliders again
        if self.server is not None and not self._stop_play.is_set():
            self.play.value = False                              # ran its duration: the box unticks
        if self.server is not None and self.state.closed:
            self._list_modes_later()

    def _draw_history(self) -> None:
        """The history panel from :attr:`history`: inputs, q (passive ones for closed loops), |v|."""
        rows = self.history
        t = np.array([r["t"] for r in rows])
        ins = np.array([r["inputs"] for r in rows], float).reshape(len(rows), -1)
        self.plots["inputs"].data = (t, *ins.T)
        if "q" in self.plots:
            q = np.array([r["q"] for r in rows], float)[:, self.state.passive_coordinates()]
            self.plots["q"].data = (t, *q.T)
        self.plots["speed"].data = (t, np.array([np.linalg.norm(r["v"][0]) for r in rows]))
        title = f"|v| of {rows[-1]['point']}" if rows else None
        if title and self.plots["speed"].title != title:
            self.plots["speed"].title = title

    # ------------------------------------------------------------------ URDF visuals
    def _build_meshes(self) -> None:
        """One scene node per URDF visual (added once; :meth:`redraw` moves them), and the *meshes* box."""
        self.visual_nodes, self._mesh_note, self.meshes = [], "", None
        if self.state.urdf is None:
            return
        try:
            visuals, notes = urdf_visuals(self.state.urdf, self.state.tree)
        except LinkworkError as e:
            visuals, notes = [], [str(e)]
        R, p = visual_poses(self.state.kinematics(), visuals)
        for i, vis in enumerate(visuals):
            try:
                mesh = visual_mesh(vis)
            except LinkworkError as e:
                notes.append(str(e))
                continue
            h = self.server.scene.add_mesh_trimesh(f"/mechanism/visuals/{i}", mesh, wxyz=_wxyz(R[i]),
                                                   position=p[i])
            self.visual_nodes.append((vis, h))
        if notes:
            self._mesh_note = f"; {notes[0]}" + (f" (and {len(notes) - 1} more)" if len(notes) > 1 else "")
        if self.visual_nodes:
            self.meshes = self.server.gui.add_checkbox("meshes", True)
            self.meshes.on_update(lambda _e: self.redraw())

    def _draw_meshes(self) -> None:
        if not self.visual_nodes:
            return
        on = bool(self.meshes.value)
        R, p = visual_poses(self.state.kinematics(), [v for v, _ in self.visual_nodes])
        for (_, h), Ri, pi in zip(self.visual_nodes, R, p):
            h.visible = on
            if on:
                h.wxyz, h.position = _wxyz(Ri), pi

    # ------------------------------------------------------------------ life
    def stop(self) -> None:
        """Stop the server (idempotent)."""
        server, self.server = self.server, None          # callbacks and the mode search see it stopped
        self.stop_play()
        if server is not None:
            with contextlib.redirect_stdout(io.StringIO()):
                server.stop()

    def _repr_html_(self) -> str:        # a notebook shows the page inline
        return f'<iframe src="{self.url}" width="100%" height="520" style="border:0"></iframe>'

    def wait(self) -> None:
        """Block until Ctrl-C (KeyboardInterrupt propagates after the server is stopped)."""
        try:
            while True:
                time.sleep(0.5)
        finally:
            self.stop()


def _in_notebook() -> bool:
    ip = sys.modules.get("IPython")
    return bool(ip and getattr(ip, "get_ipython", lambda: None)() is not None)


def view(source, *, port: int = 8080, host: str = "127.0.0.1", open_browser: bool = False,
         block: bool | None = None) -> Viewer:
    """Serve an interactive viewer of ``source`` (a Model, a Mechanism, a file or shipped name).

    ``block`` (default: yes, except in a notebook) waits until Ctrl-C, then stops the server;
    otherwise the running :class:`Viewer` is returned (``viewer.stop()`` ends it; in a notebook
    it displays as the page itself).  ``port=0`` takes a free port; ``open_browser`` opens the page.
    """
    v = Viewer(source, host=host, port=port)
    if open_browser:
        import webbrowser

        webbrowser.open(v.url)
    if block is None:
        block = not _in_notebook()
    if block:
        v.wait()
    return v
