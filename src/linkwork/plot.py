"""Pictures of models: bodies as links, joints marked, frames optional (Matplotlib, imported lazily).

The drawing is computed from a :class:`~linkwork.kinematics.Kinematics` result:
each body is drawn as the segments parent origin → joint location → body
origin, where the joint location is the joint frame's origin
``p_WP + R_WP p_PJ``.  Revolute joints are circles, prismatic joints squares,
the ground a triangle; named frames are dots, and ``frames=True`` draws each
body's x/y/z axes in red/green/blue; a planar mechanism is drawn in 2-D (:func:`choose_view`).
:func:`animate` writes a GIF or MP4 along a batch, :func:`histories` the time histories of a
trajectory, :func:`sweep_plot` the histories or the workspace of a sweep (``linkwork sweep --plot``),
:func:`mode_count_map` how many real assembly modes there are over a 2-D slice of actuator space.

>>> import linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 0.8, 0.5)
>>> fig = draw(lw.kinematics(m, [0.3, 0.4, -0.2]))
>>> len(fig.axes)
1
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .errors import InputError
from .kinematics import Kinematics
from .points import point_kinematics

__all__ = ["require", "installed", "draw", "histories", "choose_view", "place_labels", "user_named", "VIEWS", "segments", "closure_segments", "virtual_bodies", "animate", "save", "pyplot", "sweep_plot", "mode_count_map"]


PLOT_HINT = "linkwork's pictures need matplotlib: pip install 'linkwork[plot]'"
MP4_HINT = "MP4 output needs imageio-ffmpeg: pip install 'linkwork[plot]'"


def require(mp4: bool = False) -> None:
    """Raise the ImportError naming the plot extra now (before any work) when a picture could not be written.

    Matplotlib is looked up, not imported (``importlib.util.find_spec``); ``mp4`` adds imageio-ffmpeg.

    >>> require(mp4=True)                    # installed: nothing happens
    """
    if not installed("matplotlib"):
        raise ImportError(PLOT_HINT)
    if mp4 and not installed("imageio_ffmpeg"):
        raise ImportError(MP4_HINT)


def installed(module: str) -> bool:
    """Whether ``module`` can be imported, found without importing it.

    >>> installed("numpy"), installed("no_such_module_here")
    (True, False)
    """
    import importlib.util

    return importlib.util.find_spec(module) is not None


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (imported on first use), or an ImportError naming the plot extra."""
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - matplotlib is in the plot/test extras
        raise ImportError(PLOT_HINT) from e
    return plt


def segments(kin: Kinematics, index=(), skip=()) -> dict:
    """The geometry that :func:`draw` shows, as plain arrays (numeric results only).

    Returns a dict with ``links`` (n, 2, 3) line segments, ``joints`` (n, 3) joint
    locations with ``joint_types``, ``origins`` (nb, 3), ``frames`` name -> (3,).
    ``index`` picks one configuration from a batched result; the bodies in ``skip``
    (indices) get no link to their parent and no joint marker (virtual chains).
    """
    if kin.R_WB.dtype == object:
        raise InputError("pictures need numeric kinematics; substitute numbers for the symbols first")
    m = kin.model
    R = np.asarray(kin.R_WB[index], dtype=float)
    p = np.asarray(kin.p_WB[index], dtype=float)
    if R.ndim != 3:
        raise InputError(f"index {index!r} must select one configuration of batch shape {kin.batch_shape}")
    links, joints, types = [], [], []
    for i in range(1, m.n_bodies):
        if i in skip:
            continue
        P = m.parent[i]
        j = p[P] + R[P] @ np.asarray(m.p_PJ[i], dtype=float)
        links.append((p[P], j))
        if not np.allclose(j, p[i]):
            links.append((j, p[i]))
        joints.append(j)
        types.append(m.joint_type[i])
    frames = {name: p[f.body] + R[f.body] @ np.asarray(f.p_BF, dtype=float) for name, f in m.frames.items()}
    return {"links": np.array(links).reshape(-1, 2, 3), "joints": np.array(joints).reshape(-1, 3),
            "joint_types": types, "origins": p, "rotations": R, "frames": frames, "skip": set(skip)}


def closure_segments(loops, kin: Kinematics, index=()) -> dict:
    """What a closed loop adds to the spanning tree that :func:`segments` gives.

    ``loops`` is a :class:`~linkwork.loops.LoopModel` (or a Mechanism, compiled).
    Returns ``links``: the two sides of each cut joint (its bodies' origins to the
    joint, solid like the tree's links); ``joints``: (location, type) of each cut
    joint; ``dashed``: the gap between a cut joint's two frames (none once the loop
    is closed) and each distance constraint between its two points; driven distances
    (actuated legs) are solid ``links``.
    """
    lm = loops.compile() if hasattr(loops, "compile") else loops
    tree = lm.tree
    out = {"links": [], "joints": [], "dashed": []}
    p = np.asarray(kin.p_WB, dtype=float)[index]

    def pt(b, r):
        return np.asarray(point_kinematics(kin, b, r).p, dtype=float)[index]

    def add(key, a, b):
        if not np.allclose(a, b, atol=1e-9):
            out[key].append(np.stack([a, b]))

    for j in lm.cut_joints:
        P, C = tree.body_index(j.parent), tree.body_index(j.child)
        jp, jc = pt(P, j.p_PJ), pt(C, j.p_CJ)
        add("links", p[P], jp)
        add("links", jc, p[C])
        add("dashed", jp, jc)
        out["joints"].append((jp, j.type))
    pairs = [("dashed", a, b) for a, b, _, _ in lm.mechanism.distances]
    pairs += [("links", a, b) for a, b in getattr(lm.mechanism, "driven_distances", {}).values()]
    for key, a, b in pairs:
        fa, fb = tree.frame(a), tree.frame(b)
        add(key, pt(fa.body, fa.p_BF), pt(fb.body, fb.p_BF))
    return out


def virtual_bodies(loops) -> set:
    """Tree bodies that a picture leaves out: the coordinates of driven distances and the
    bodies moved by a mechanism's ``virtual_joints`` (a free chain that only carries a pose)."""
    lm = loops.compile() if hasattr(loops, "compile") else loops
    tree = lm.tree
    virtual = set(getattr(lm.mechanism, "virtual_joints", ()))
    names = set()
    for j in lm.mechanism.joints:
        if j.name in virtual and j in lm.tree_joints:
            names.add(j.child)
            names.update(n for n in tree.names if n.startswith(j.child + "__"))
    names.update(f"|{d}|" for d in getattr(lm, "lengths", ()))
    return {tree.body_index(n) for n in names if n in tree.names}


#: the views a picture can take: the ground frame's axes drawn (x, y, z indices)
VIEWS = {"3d": (0, 1, 2), "xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


def choose_view(view: str, points) -> tuple:
    """The axes drawn: :data:`VIEWS` [view]; ``"auto"`` — a plane when the points (n, 3) are flat along
    an axis (extent ≤ 1e-9 of the largest: a planar mechanism drawn in 2-D), else 3-D.

    >>> choose_view("auto", [[0, 0, 0], [1, 2, 0]]), choose_view("auto", [[0, 0, 0], [1, 0, 2]])
    ((0, 1), (0, 2))
    """
    if view != "auto":
        if view not in VIEWS:
            raise InputError(f"view must be auto or one of {', '.join(VIEWS)}, got {view!r}")
        return VIEWS[view]
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    ext = P.max(0) - P.min(0) if len(P) else np.ones(3)
    flat = ext <= 1e-9 * max(float(ext.max()), 1e-300)
    if not flat.any():
        return VIEWS["3d"]
    return tuple(sorted(int(k) for k in np.argsort(-ext)[:2]))


def _xyz(dims, P):
    """The drawn coordinates of points P (..., 3): one array per axis of the view."""
    P = np.asarray(P, dtype=float).reshape(-1, 3)
    return [P[:, k] for k in dims]


def _draw_closure(ax, extra, dims=(0, 1, 2)):
    for seg in extra["links"]:
        ax.plot(*_xyz(dims, seg), color="0.25", lw=3, solid_capstyle="round")
    for seg in extra["dashed"]:
        ax.plot(*_xyz(dims, seg), linestyle="--", color="tab:red", lw=1.5)
    for xyz, t in extra["joints"]:
        marker, colour = {"R": ("o", "tab:blue"), "P": ("s", "tab:orange")}.get(t, ("D", "tab:green"))
        ax.scatter(*_xyz(dims, xyz), s=45, marker=marker, facecolor="white", edgecolor=colour, lw=1.5, zorder=3)


def _extent(g):
    pts = [g["origins"], g["joints"]] + [np.array(list(g["frames"].values())).reshape(-1, 3)]
    pts = np.concatenate(pts)
    lo, hi = pts.min(0), pts.max(0)
    c, r = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-3) * 1.15
    return c, r


def user_named(name: str) -> bool:
    """Whether a body is one the user named (a label is drawn): not an internal body of a multi-coordinate
    joint or a virtual chain (``platform__1``, ``|d1|``)."""
    return "__" not in name and not name.startswith("|")


def place_labels(anchors, others, step: float) -> np.ndarray:
    """Label positions (k, d) beside their ``anchors`` (k, d) (drawn coordinates), greedily: each takes the
    first of 8 offsets (``step`` away) at least 0.9 ``step`` from every placed label and every point of
    ``others`` (markers), else the one farthest from them — labels neither sit on markers nor on each other."""
    A = np.asarray(anchors, dtype=float).reshape(len(anchors), -1)
    d = A.shape[1]
    ring = np.array([[np.cos(a), np.sin(a)] for a in np.pi / 4 * np.arange(8) + np.pi / 8])
    offsets = step * (np.concatenate([ring, np.zeros((8, d - 2))], 1) if d > 2 else ring)
    taken = [np.asarray(others, dtype=float).reshape(-1, d)]
    out = np.empty_like(A)
    for i, a in enumerate(A):
        cand = a + offsets
        near = np.concatenate(taken)
        dist = np.linalg.norm(cand[:, None] - near[None], axis=-1).min(1) if len(near) else np.full(8, np.inf)
        ok = np.flatnonzero(dist >= 0.9 * step)
        out[i] = cand[ok[0]] if len(ok) else cand[int(np.argmax(dist))]
        taken.append(out[i][None])
    return out


def _draw_into(ax, g, frames: bool, labels: bool, names, scale: float, dims=(0, 1, 2)):
    for a, b in g["links"]:
        ax.plot(*_xyz(dims, [a, b]), color="0.25", lw=3, solid_capstyle="round")
    for xyz, t in zip(g["joints"], g["joint_types"]):
        if t in ("R", "P"):
            ax.scatter(*_xyz(dims, xyz), s=45, marker="o" if t == "R" else "s", facecolor="white",
                       edgecolor="tab:blue" if t == "R" else "tab:orange", lw=1.5, zorder=3)
    ax.scatter(*_xyz(dims, [0, 0, 0]), s=80, marker="^", color="black", zorder=3)
    for f in g["frames"].values():
        ax.scatter(*_xyz(dims, f), s=15, color="tab:purple", zorder=3)
    if frames:
        for p, R in zip(g["origins"], g["rotations"]):
            for k, col in enumerate(("tab:red", "tab:green", "tab:blue")):
                ax.plot(*_xyz(dims, [p, p + scale * R[:, k]]), color=col, lw=1)
    if not labels:
        return
    shown = [(nm, g["origins"][i], "0.3") for i, nm in enumerate(names)
             if i and i not in g["skip"] and user_named(nm)]
    shown += [(nm, f, "tab:purple") for nm, f in g["frames"].items() if user_named(nm)]
    if not shown:
        return
    anchors = np.array([_xyz(dims, p) for _, p, _ in shown]).reshape(len(shown), len(dims))
    markers = np.array(_xyz(dims, np.concatenate([g["joints"].reshape(-1, 3), g["origins"]]))).T
    at = place_labels(anchors, markers, 0.6 * scale)
    for (nm, _, colour), xy in zip(shown, at):
        ax.text(*xy, nm, fontsize=7, color=colour, ha="center", va="center")


def draw(kin: Kinematics, ax=None, index=(), frames: bool = False, labels: bool = True, title: str | None = None,
         loops=None, view: str = "auto"):
    """Draw one configuration of ``kin`` and return the Matplotlib figure: in 2-D when the mechanism is
    planar (``view="auto"``: :func:`choose_view`), else in 3-D, or as ``view`` says (3d, xy, xz, yz).
    Labels name only the bodies and frames the user named (:func:`user_named`), placed off the
    markers and each other (:func:`place_labels`).

    ``loops``: the :class:`~linkwork.loops.LoopModel` (or Mechanism) that ``kin``
    solves, to draw its cut joints and distance constraints too (:func:`closure_segments`)."""
    plt = pyplot()
    g = segments(kin, index, virtual_bodies(loops) if loops is not None else ())
    extra = closure_segments(loops, kin, index) if loops is not None else None
    dims = choose_view(view, _all_points(g, extra))
    if ax is not None and (len(dims) == 3) != hasattr(ax, "get_zlim"):   # the axes given decide 2-D or 3-D
        dims = VIEWS["3d"] if hasattr(ax, "get_zlim") else choose_view("auto", _all_points(g, extra))[:2]
    if ax is None:
        fig = plt.figure(figsize=(6, 6))
        ax = fig.add_subplot(projection="3d" if len(dims) == 3 else None)
    else:
        fig = ax.figure
    c, r = _extent(g)
    _draw_into(ax, g, frames, labels, kin.model.names, 0.2 * r, dims)
    if extra is not None:
        _draw_closure(ax, extra, dims)
    _square(ax, c, r, dims)
    if title:
        ax.set_title(title)
    return fig


def _all_points(g, extra=None) -> np.ndarray:
    """Every point a picture draws (n, 3): origins, joints, frames and what a loop adds."""
    pts = [g["origins"], g["joints"].reshape(-1, 3), np.array(list(g["frames"].values())).reshape(-1, 3)]
    if extra is not None:
        pts += [np.asarray(s, dtype=float).reshape(-1, 3) for s in extra["links"] + extra["dashed"]]
    return np.concatenate(pts)


def _square(ax, c, r, dims=(0, 1, 2)):
    set_lim = (ax.set_xlim, ax.set_ylim) + ((ax.set_zlim,) if len(dims) == 3 else ())
    set_label = (ax.set_xlabel, ax.set_ylabel) + ((ax.set_zlabel,) if len(dims) == 3 else ())
    for k, lim, lab in zip(dims, set_lim, set_label):
        lim(c[k] - r, c[k] + r)
        lab(f"{'xyz'[k]} [m]")
    if len(dims) == 2:
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3, alpha=0.5)
        return
    try:
        ax.set_box_aspect((1, 1, 1))
    except AttributeError:  # pragma: no cover
        pass


def save(fig, path) -> None:
    """Write a figure to ``path`` (format from the suffix: png, svg, pdf)."""
    fig.savefig(path, dpi=110, bbox_inches="tight")
    pyplot().close(fig)


def animate(kin: Kinematics, path, fps: int = 15, frames: bool = False, title: str | None = None,
            loops=None, progress=None, view: str = "auto") -> None:
    """Write an animation of a batched result (T, nb, …): a GIF (Pillow) or, for a ``.mp4`` path, an
    H.264 video through the ffmpeg that the ``imageio-ffmpeg`` package carries (the ``plot`` extra);
    ``loops`` and ``view`` as in :func:`draw`; ``progress(i, T)`` (if given) is called as frame i is drawn."""
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    writer = _mp4_writer(fps) if str(path).lower().endswith(".mp4") else PillowWriter(fps=fps)
    if len(kin.batch_shape) != 1 or kin.batch_shape[0] < 2:
        raise InputError(f"animate needs a 1-D batch of at least 2 configurations, got batch {kin.batch_shape}")
    T = kin.batch_shape[0]
    skip = virtual_bodies(loops) if loops is not None else ()
    gs = [segments(kin, (t,), skip) for t in range(T)]
    cs, rs = zip(*(_extent(g) for g in gs))
    lo = np.min([c - r for c, r in zip(cs, rs)], axis=0)
    hi = np.max([c + r for c, r in zip(cs, rs)], axis=0)
    c, r = (lo + hi) / 2, float((hi - lo).max()) / 2
    extras = [closure_segments(loops, kin, (t,)) if loops is not None else None for t in range(T)]
    dims = choose_view(view, np.concatenate([_all_points(g, e) for g, e in zip(gs, extras)]))
    fig = plt.figure(figsize=(5, 5))
    ax = fig.add_subplot(projection="3d" if len(dims) == 3 else None)

    def frame(t):
        ax.cla()
        _draw_into(ax, gs[t], frames, False, kin.model.names, 0.2 * r, dims)
        if extras[t] is not None:
            _draw_closure(ax, extras[t], dims)
        _square(ax, c, r, dims)
        ax.set_title(f"{title + ' — ' if title else ''}{t + 1}/{T}")

    anim = FuncAnimation(fig, frame, frames=T, interval=1000 / fps)
    anim.save(str(path), writer=writer, progress_callback=progress)
    plt.close(fig)


def _mp4_writer(fps: int):
    """Matplotlib's FFMpegWriter on imageio-ffmpeg's ffmpeg binary (no system ffmpeg needed)."""
    try:
        import imageio_ffmpeg
    except ImportError as e:
        raise ImportError(MP4_HINT) from e
    import matplotlib
    from matplotlib.animation import FFMpegWriter

    matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
    return FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])


def histories(path, t, series: dict, title: str | None = None) -> None:
    """Time histories of a trajectory, one panel per quantity: ``series`` maps a panel title with its unit
    (e.g. ``"q [rad, m]"``) to {curve name: values (T,)} against ``t`` (T,) in s; written to ``path``
    (png, svg, pdf).

    >>> import numpy as np, tempfile, os
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     histories(os.path.join(d, "h.png"), t, {"q [rad]": {"theta1": np.sin(t)}})
    ...     os.path.getsize(os.path.join(d, "h.png")) > 1000
    True
    """
    plt = pyplot()
    t = np.asarray(t, dtype=float)
    fig, axes = plt.subplots(len(series), 1, figsize=(7, 2.2 * len(series) + 0.6), sharex=True, squeeze=False)
    for ax, (label, curves) in zip(axes[:, 0], series.items()):
        for name, y in curves.items():
            ax.plot(t, np.asarray(y, dtype=float), lw=1.4, label=name)
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3, alpha=0.5)
        if 1 < len(curves) <= 12:
            ax.legend(fontsize=7, ncol=min(len(curves), 6), loc="best")
    axes[-1, 0].set_xlabel("t [s]")
    if title:
        axes[0, 0].set_title(title)
    save(fig, path)


def _flat_axis(points: np.ndarray) -> int | None:
    """The coordinate (0, 1, 2) in which every point of ``points`` (n, 3) has one value (a planar output's
    workspace), relative to the points' extent; None when there is none."""
    span = np.ptp(points, axis=0) if len(points) else np.zeros(3)
    flat = np.flatnonzero(span <= 1e-9 * max(float(span.max(initial=0.0)), 1e-300))
    return int(flat[-1]) if len(flat) and span.max(initial=0.0) > 0 else None


def _histories_panels(plt, data, col, header, swept: str, unit: str, title: str):
    """One swept input: every output column against it; columns identically 0 (z of a planar output) left out."""
    x = data[:, col[swept]]

    def cols(suffixes):
        return [h for h in header if "." in h and h.rsplit(".", 1)[1] in suffixes and np.any(data[:, col[h]] != 0)]

    groups = [("position [m]", cols(("x", "y", "z"))), ("velocity [m/s]", cols(("vx", "vy", "vz"))),
              ("angular velocity [rad/s]", cols(("wx", "wy", "wz"))),
              ("coordinates [rad or m]", [h for h in header if "." not in h and h != swept])]
    groups = [(t, hs) for t, hs in groups if hs]
    fig, axes = plt.subplots(len(groups), 1, figsize=(7, 2.6 * len(groups)), sharex=True, squeeze=False)
    for ax, (t, hs) in zip(axes[:, 0], groups):
        for h in hs:
            ax.plot(x, data[:, col[h]], label=h)
        ax.set_ylabel(t)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="best")
    axes[-1, 0].set_xlabel(f"{swept} [{unit}]" if unit else swept)
    if title:
        axes[0, 0].set_title(title)
    return fig


def sweep_plot(path, header: Sequence[str], rows: Sequence[Sequence[float]], swept: Sequence[str],
               outputs: Sequence[str], title: str = "", units=None):
    """Plot a sweep: with one swept input, every output column against it (positions, velocities,
    the coordinates; ``units`` {input: "rad" or "m"} labels its axis); with several, the outputs'
    positions (the workspace) — in 2-D when they all lie in a plane x, y or z = const (a planar
    output), else as a 3-D point cloud.  Returns the (closed) figure."""
    plt = pyplot()
    data = np.asarray(rows, dtype=float).reshape(-1, len(header))
    col = {h: i for i, h in enumerate(header)}
    if len(swept) == 1:
        fig = _histories_panels(plt, data, col, header, swept[0], (units or {}).get(swept[0], ""), title)
    else:
        c = data[:, col[swept[0]]]
        pts = {o: data[:, [col[f"{o}.x"], col[f"{o}.y"], col[f"{o}.z"]]] for o in outputs}
        every = np.concatenate(list(pts.values()))
        flat = _flat_axis(every[np.isfinite(every).all(axis=1)])     # samples that did not assemble are nan
        fig = plt.figure(figsize=(6, 6))
        if flat is None:
            ax = fig.add_subplot(projection="3d")
            for o, p in pts.items():
                ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=c, s=6, cmap="viridis", label=o)
            ax.set_zlabel("z [m]")
            axes = (0, 1)
        else:
            ax = fig.add_subplot()
            axes = tuple(k for k in range(3) if k != flat)
            for o, p in pts.items():
                sc = ax.scatter(p[:, axes[0]], p[:, axes[1]], c=c, s=6, cmap="viridis", label=o)
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(True, alpha=0.3)
            fig.colorbar(sc, ax=ax, shrink=0.8, label=swept[0])
        ax.set_xlabel(f"{'xyz'[axes[0]]} [m]")
        ax.set_ylabel(f"{'xyz'[axes[1]]} [m]")
        ax.set_title(f"{title + ': ' if title else ''}workspace over {', '.join(swept)} (colour: {swept[0]})")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return fig


def mode_count_map(mechanism, ranges, fixed=None, ax=None, title: str | None = None, seed: int = 0):
    """A map of the number of real assembly modes over a 2-D slice of actuator space: ``ranges`` maps two
    actuated names to 1-D arrays a (n1,), b (n2,) (the x and y axes), ``fixed`` the other actuated
    values.  The counts are :func:`linkwork.loops.polynomial.real_mode_counts` (parameter homotopy from
    the cached start set, all n1 · n2 instances in one batch); cell (i, j) is coloured by counts[i, j]
    (one colour per count 0 … S, S the generic number of complex solutions; grey where the solve was
    not complete).  The colour boundaries are the direct-kinematic singularities, where two real modes
    meet and turn into a complex pair.  Returns the figure (drawn into ``ax`` if given); ``fig.counts``
    and ``fig.n_complex`` hold the numbers.

    >>> from linkwork.mechanisms.parallel import slider_crank
    >>> mode_count_map(slider_crank(1.0, 3.0), {"theta": [0.0, 1.0], "s": [0.0]})
    Traceback (most recent call last):
    ...
    linkwork.errors.InputError: real_mode_counts: grid and fixed must name the actuated values theta once each, got theta, s
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap

    from .loops.polynomial import real_mode_counts

    plt = pyplot()
    counts, S = real_mode_counts(mechanism, ranges, fixed, seed=seed)
    (na, a), (nb, b) = ((k, np.asarray(v, dtype=float)) for k, v in ranges.items())
    fig = ax.figure if ax is not None else plt.figure(figsize=(6, 5))
    ax = ax if ax is not None else fig.add_subplot()
    colours = ["0.75"] + [plt.get_cmap("viridis", S + 1)(k) for k in range(S + 1)]
    norm = BoundaryNorm(np.arange(-1.5, S + 1.5), len(colours))
    mesh = ax.pcolormesh(a, b, counts.T, cmap=ListedColormap(colours), norm=norm, shading="nearest")
    bar = fig.colorbar(mesh, ax=ax, ticks=np.arange(-1, S + 1))
    bar.ax.set_yticklabels(["incomplete"] + [str(k) for k in range(S + 1)])
    bar.set_label(f"real assembly modes (of {S} complex)")
    ax.set_xlabel(na)
    ax.set_ylabel(nb)
    fixed_text = ", ".join(f"{k} = {float(v):.4g}" for k, v in (fixed or {}).items())
    ax.set_title(title or f"{getattr(mechanism, 'name', 'mechanism')}: real assembly modes"
                 + (f" ({fixed_text})" if fixed_text else ""))
    fig.counts, fig.n_complex = counts, S
    return fig
