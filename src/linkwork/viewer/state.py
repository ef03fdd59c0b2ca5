"""What the viewer shows for given slider values, without a browser: :class:`ViewerState`.

The viewer's numbers live here, apart from the viser wiring (:mod:`linkwork.viewer.app`), so that
they are tested without a browser.  A state holds the *inputs* (the actuated joints of a closed-loop
mechanism, every coordinate of a tree) and the pose they give:

* a tree (a :class:`~linkwork.model.Model`, a URDF robot, a mechanism file without loops):
  q = the slider values, the pose is :func:`linkwork.kinematics` (tree, q);
* closed loops (a :class:`~linkwork.loops.Mechanism` with cut joints): a move of the sliders from
  a₀ to a₁ is followed by :func:`linkwork.follow` along the straight path a₀ → a₁ from the
  previous solution (continuation: the passive joints follow and the assembly mode is kept);
  :meth:`ViewerState.modes` lists the assembly modes at the current inputs
  (:func:`linkwork.assembly_modes`) and :meth:`ViewerState.select_mode` jumps to one.

Playing a trajectory: :meth:`ViewerState.play` (times, a(t)) moves the inputs through
:meth:`~ViewerState.set_inputs` at each time — :meth:`~ViewerState.sine` and :meth:`~ViewerState.sweep`
make a(t) (a :class:`Trajectory`, with its rates ȧ(t)) — and returns the :class:`History`: t, the inputs,
q of every tree coordinate, p, v and |v| of chosen body origins or named points (``tree.frames``;
:meth:`~ViewerState.velocities` takes them too).

An input that does not assemble, meets a singularity on the way or leaves the joint limits is
not raised: :attr:`ViewerState.status` says why in one line, :attr:`ViewerState.ok` is False,
and the last good pose (and its inputs) is kept.

Slider ranges (:class:`Slider`): the model's joint limits where finite; otherwise ±π about 0
for a revolute input (about its home value if that lies outside) and home ± s for a prismatic
one, s the length scale (:func:`linkwork.loops.ik.length_scale`: the chain's reach; clipped at 0 when the
home value is ≥ 0).

>>> import numpy as np
>>> import linkwork as lw
>>> st = ViewerState(lw.mechanisms.planar_3r(1.0, 1.0, 1.0))
>>> [s.name for s in st.sliders], st.set_inputs({"theta1": np.pi / 2})
(['theta1', 'theta2', 'theta3'], True)
>>> np.round(st.kinematics().p_WB[-1], 12).tolist()        # the tool at (0, 3, 0)
[0.0, 3.0, 0.0]
"""

from __future__ import annotations

import math
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from ..errors import InputError, LinkworkError
from ..joints import ANGULAR
from ..kinematics import Kinematics, kinematics
from ..loops import LoopSolution, assembly_modes, follow, solve
from ..loops.ik import length_scale
from ..loops.loopmodel import output_frame
from ..loops.solver import mode_keys
from ..model import Model
from ..plot import closure_segments, segments, virtual_bodies

__all__ = ["Slider", "ViewerState", "Trajectory", "History", "length_scale", "as_viewable"]

#: largest step of one followed sample, in radians (or lengths of the scale); follow halves below it
FOLLOW_STEP = 0.1


@dataclass(frozen=True)
class Slider:
    """One input's slider: its name, ``kind`` ("R" revolute, "P" prismatic), range and start value."""

    name: str
    kind: str
    lower: float
    upper: float
    value: float

    @property
    def step(self) -> float:
        """The slider's resolution: 1/1000 of its range."""
        return (self.upper - self.lower) / 1000.0


def as_viewable(source):
    """(name, tree Model, mechanism or None) of what :class:`ViewerState` takes: a Model, a Mechanism
    (or its frozen spec), or a file / shipped name (``ur5``, ``three_rps``, ``robot.urdf``, ``robot.xml``)."""
    if isinstance(source, Model):
        return "model", source, None
    if hasattr(source, "compile"):
        lm = source.compile()
        name = getattr(source, "name", "mechanism")
        return (name, lm.tree, source) if lm.n_constraints > 0 else (name, lm.tree, None)
    if isinstance(source, (str, bytes)) or hasattr(source, "__fspath__"):
        return _load(str(source))
    raise InputError(f"view takes a Model, a Mechanism or a file name, not {type(source).__name__}")


def _load(source: str):
    from ..io import load_mechanism, load_mjcf, load_urdf

    suffix = Path(source).suffix.lower()
    if suffix == ".urdf":
        return Path(source).stem, load_urdf(Path(source)), None
    if suffix in (".xml", ".mjcf"):
        loaded = load_mjcf(Path(source))
        name, tree, closed = as_viewable(loaded)
        return Path(source).stem, tree, closed
    mech = load_mechanism(source)
    name, tree, closed = as_viewable(mech)
    return name, tree, closed


class ViewerState:
    """The inputs, the pose they give and a one-line status, for the viewer (see the module's text).

    ``source``: a Model, a Mechanism or a file / shipped name (:func:`as_viewable`).
    Attributes: ``name``, ``tree`` (the Model drawn), ``mechanism`` (None for a tree),
    ``closed``, ``sliders`` (one :class:`Slider` per input), ``scale`` (the length scale),
    ``inputs`` (name -> value of the pose shown), ``status`` ("" when the last request was
    met), ``ok``, ``urdf`` (the URDF file shown, or None).  Methods are thread-safe (one lock), as GUI callbacks run in threads.
    """

    def __init__(self, source, *, name: str | None = None, urdf=None):
        self.name, self.tree, self.mechanism = as_viewable(source)
        self.name = name or self.name
        is_file = isinstance(source, str) or hasattr(source, "__fspath__")
        if urdf is None and is_file and Path(source).suffix.lower() == ".urdf":
            urdf = source
        #: the URDF file whose visuals are drawn (:mod:`linkwork.viewer.meshes`; ``urdf``, or ``source`` when
        #: it is one), else None
        self.urdf = None if urdf is None else Path(urdf)
        self.closed = self.mechanism is not None
        self._lock = threading.RLock()
        self._modes: dict = {}
        self.status, self.ok = "", True
        if self.closed:
            self.lm = self.mechanism.compile()
            self.scale = float(self.lm.scale)
            q0 = np.asarray(self.lm.guess_vector(None), dtype=float)
            start = {n: float(q0[c]) for n, c in zip(self.lm.actuated_names, self.lm.actuated)}
            self._solution = solve(self.mechanism, start, q0)[()]
            self.input_names = list(self.lm.actuated_names)
            kinds = {n: self.tree.joint_type[self.tree.q_index.index(c)] for n, c in
                     zip(self.lm.actuated_names, self.lm.actuated)}
            self._skip = virtual_bodies(self.lm)
        else:
            self.lm, self.scale, self._skip = None, length_scale(self.tree), set()
            self.input_names = list(self.tree.q_names)
            kinds = {n: self.tree.joint_type[self.tree.q_index.index(i)] for i, n in enumerate(self.input_names)}
            start = {n: float(np.clip(0.0, *self._limits(n))) for n in self.input_names}
            self._q = np.array([start[n] for n in self.input_names])
        self.inputs = start
        self.sliders = [self._slider(n, kinds[n], start[n]) for n in self.input_names]

    # ------------------------------------------------------------------ ranges
    def _limits(self, name: str):
        lim = np.asarray(self.tree.q_limits, float)[list(self.tree.q_names).index(name)]
        return float(lim[0]), float(lim[1])

    def _slider(self, name: str, kind: str, value: float) -> Slider:
        lo, hi = self._limits(name)
        if math.isfinite(lo) and math.isfinite(hi) and hi > lo:
            return Slider(name, kind, lo, hi, value)
        if kind in ANGULAR:
            lo, hi = (-math.pi, math.pi) if abs(value) <= math.pi else (value - math.pi, value + math.pi)
        else:
            lo, hi = value - self.scale, value + self.scale
            lo = max(lo, 0.0) if value >= 0 else lo           # a length that starts ≥ 0 stays ≥ 0
        return Slider(name, kind, lo, hi, value)

    # ------------------------------------------------------------------ the pose
    @property
    def q_tree(self) -> np.ndarray:
        """The tree coordinates (nq,) of the pose shown."""
        with self._lock:
            return np.array(self._solution.q_tree if self.closed else self._q, dtype=float)

    @property
    def solution(self) -> LoopSolution | None:
        """The closed loops' :class:`~linkwork.loops.LoopSolution` of the pose shown (None for a tree)."""
        return self._solution if self.closed else None

    def kinematics(self, rates: Mapping | None = None, accelerations: bool = False) -> Kinematics:
        """The pose shown (with ω, v of every body when ``rates`` maps inputs to rates; missing = 0;
        with α, a — classical — too when ``accelerations``, at zero input accelerations q̈_a = 0).

        Tree: kinematics(tree, q, q̇ = rates, q̈ = 0); closed loops: the loop motion for the actuated
        rates (Φ_p q̇_p = −Φ_a q̇_a, Φ_p q̈_p = −b, :func:`linkwork.motion`)."""
        with self._lock:
            if rates is None:
                return self._solution.kinematics if self.closed else kinematics(self.tree, self._q)
            unknown = sorted(set(rates) - set(self.input_names))
            if unknown:
                raise InputError(f"rates for unknown inputs {unknown}; the inputs are {self.input_names}")
            qd = {n: float(rates.get(n, 0.0)) for n in self.input_names}
            if self.closed:
                return self._solution.motion(qd, dict.fromkeys(qd, 0.0) if accelerations else None).kinematics
            qdv = np.array([qd[n] for n in self.input_names])
            return kinematics(self.tree, self._q, qdv, np.zeros_like(qdv) if accelerations else None)

    def report(self) -> dict:
        """What the viewer shows, as plain data: inputs, tree coordinates, body origins, status."""
        with self._lock:
            kin = self.kinematics()
            return {"name": self.name, "closed": self.closed, "inputs": dict(self.inputs),
                    "q_tree": self.q_tree.tolist(), "p_WB": np.asarray(kin.p_WB, float).tolist(),
                    "status": self.status, "ok": self.ok, "mode": self.mode_index()}

    def _fail(self, why: str) -> bool:
        self.status, self.ok = why, False
        return False

    def set_inputs(self, values: Mapping) -> bool:
        """Move to new input values (a partial mapping: the others keep theirs).  True when the pose
        follows; False (with :attr:`status` saying why, the last good pose kept) when it cannot."""
        with self._lock:
            unknown = sorted(set(values) - set(self.input_names))
            if unknown:
                return self._fail(f"no input named {', '.join(unknown)}; the inputs are {', '.join(self.input_names)}")
            target = {**self.inputs, **{n: float(v) for n, v in values.items()}}
            bad = [n for n, v in target.items() if not math.isfinite(v)]
            if bad:
                return self._fail(f"{', '.join(bad)} must be a finite number")
            if not self.closed:
                return self._move_tree(target)
            return self._move_loops(target)

    def _move_tree(self, target: dict) -> bool:
        for n, v in target.items():
            lo, hi = self._limits(n)
            if not lo <= v <= hi:
                return self._fail(f"{n} = {v:.6g} is outside its limits [{lo:.6g}, {hi:.6g}]; "
                                  "showing the last pose inside them")
        self._q = np.array([target[n] for n in self.input_names])
        self.inputs, self.status, self.ok = target, "", True
        return True

    def _move_loops(self, target: dict) -> bool:
        a0 = np.array([self.inputs[n] for n in self.input_names])
        a1 = np.array([target[n] for n in self.input_names])
        unit = np.array([1.0 if s.kind in ANGULAR else 1.0 / self.scale for s in self.sliders])
        n = 2 + int(np.abs((a1 - a0) * unit).max() / FOLLOW_STEP)
        path = {name: np.linspace(a0[i], a1[i], n) for i, name in enumerate(self.input_names)}
        try:
            with warnings.catch_warnings(record=True) as rec:
                warnings.simplefilter("always")
                sol = follow(self.mechanism, path, self._solution.q_tree)
        except (LinkworkError, np.linalg.LinAlgError) as e:
            return self._fail(f"{_describe(target)}: {e}; showing the last good pose")
        if sol.stopped_at is not None:
            why = next((str(w.message) for w in rec), "the path stops")
            return self._fail(f"{_describe(target)} cannot be reached on this assembly mode ({why}); "
                              f"showing the last good pose {_describe(self.inputs)}")
        self._solution = sol[-1]
        self.inputs, self.status, self.ok = target, "", True
        return True

    # ------------------------------------------------------------------ assembly modes
    def modes(self) -> list:
        """The assembly modes at the current inputs (:func:`linkwork.assembly_modes`, cached per
        inputs); an empty list for a tree, or where none is found (then :attr:`status` says so)."""
        if not self.closed:
            return []
        with self._lock:
            key = tuple(self.inputs[n] for n in self.input_names)
            inputs = dict(self.inputs)
        if key not in self._modes:
            try:
                found = list(assembly_modes(self.mechanism, inputs))
            except LinkworkError as e:
                self.status = f"no assembly mode listed at {_describe(inputs)}: {e}"
                found = []
            with self._lock:
                self._modes = {key: found}            # only the latest inputs' list is kept
        return self._modes.get(key, [])

    def listed_modes(self) -> list:
        """The modes last listed for the current inputs, without searching (empty when not listed yet)."""
        with self._lock:
            return self._modes.get(tuple(self.inputs[n] for n in self.input_names), [])

    def mode_index(self) -> int | None:
        """The index in :meth:`listed_modes` of the pose shown (by the output frame's pose,
        :func:`~linkwork.loops.solver.mode_keys`), or None (a tree, not listed, or none matches)."""
        found = self.listed_modes()
        if not found:
            return None
        frame = output_frame(self.lm)
        keys = mode_keys(self.lm, np.array([m.q_tree for m in found]), frame)
        here = mode_keys(self.lm, self.q_tree[None, :], frame)[0]
        dist = np.abs(keys - here).max(axis=-1)
        k = int(np.argmin(dist))
        return k if dist[k] <= 1e-6 else None

    def select_mode(self, k: int) -> bool:
        """Jump to assembly mode ``k`` (0-based) of :meth:`modes` at the current inputs."""
        found = self.modes()
        with self._lock:
            if not 0 <= k < len(found):
                return self._fail(f"mode {k + 1}: there are {len(found)} assembly mode(s) listed here")
            self._solution = found[k]
            self.status, self.ok = "", True
            return True

    # ------------------------------------------------------------------ what is drawn
    def geometry(self) -> dict:
        """The picture as arrays (:func:`linkwork.plot.segments`, plus
        :func:`linkwork.plot.closure_segments` for closed loops, and a segment from each named point's
        body origin to the point): ``links`` (n, 2, 3), ``joints``
        (m, 3) with ``joint_types``, ``origins`` (nb, 3), ``rotations`` (nb, 3, 3), ``bodies``
        (indices drawn), ``dashed`` (k, 2, 3): the distance constraints' point pairs (SS rods) and any
        gap between a cut joint's two frames (none once the loops are closed)."""
        with self._lock:
            kin = self.kinematics()
            g = segments(kin, skip=self._skip)
            links, joints, types, dashed = list(g["links"]), list(g["joints"]), list(g["joint_types"]), []
            if self.closed:
                extra = closure_segments(self.lm, kin)
                links += list(extra["links"])
                dashed = list(extra["dashed"])
                joints += [j for j, _ in extra["joints"]]
                types += [t for _, t in extra["joints"]]
            bodies = self._drawn_bodies()
            origins = np.asarray(g["origins"], float)
            for name, p in g["frames"].items():                  # a named point hangs from its body's origin
                body = self.tree.frames[name].body
                if body in bodies and not np.allclose(p, origins[body]):
                    links.append(np.stack([origins[body], np.asarray(p, float)]))
            return {"links": np.array(links, float).reshape(-1, 2, 3), "joints": np.array(joints, float).reshape(-1, 3),
                    "joint_types": types, "origins": np.asarray(g["origins"], float),
                    "rotations": np.asarray(g["rotations"], float), "bodies": bodies,
                    "dashed": np.array(dashed, float).reshape(-1, 2, 3)}

    def _drawn_bodies(self) -> list:
        """Body indices with a frame and an arrow: all but the ground, the inner bodies of a virtual chain
        (those that carry another virtual body) and the coordinates of driven distances."""
        names, skip = self.tree.names, self._skip
        inner = {self.tree.parent[j] for j in skip}
        return [i for i in range(1, self.tree.n_bodies)
                if i not in skip or (i not in inner and not names[i].startswith("|"))]

    def point_names(self) -> list:
        """The model's named frames / points (``tree.frames``) on the bodies drawn: the extra entries of
        the arrows' list (:meth:`velocities` takes them as it takes body names)."""
        drawn = set(self._drawn_bodies())
        return [n for n, f in self.tree.frames.items() if f.body in drawn]

    def velocities(self, rates: Mapping, bodies=None, accelerations: bool = False):
        """(names, p (k, 3), v (k, 3)): origin and velocity v_WB_W of the chosen bodies (default: every
        body drawn) at the given input rates (missing = 0) — or, with ``accelerations``, the classical
        acceleration a_WB_W in place of v, at those rates and q̈_a = 0 (so a = dv/dt along the path
        a(t) = a + ȧ t).  A name may also be a named frame / point (:meth:`point_names`): its origin's
        p, v, a (:func:`linkwork.frame_kinematics`).  Raises on a singular pose or an unknown name."""
        kin = self.kinematics(rates, accelerations)
        names = list(bodies) if bodies else [self.tree.names[i] for i in self._drawn_bodies()]
        unknown = [n for n in names if n not in self.tree.frames and n not in self.tree.names]
        if unknown:
            raise InputError(f"no body or named point {', '.join(map(str, unknown))}; the points are "
                             f"{', '.join(self.point_names()) or '(none)'}")
        p, x = [], []
        for n in names:
            if n in self.tree.frames:
                fm = kin.frame(n)
                p.append(fm.p_WF)
                x.append(fm.a_WF_W if accelerations else fm.v_WF_W)
            else:
                i = kin.index(n)
                p.append(kin.p_WB[i])
                x.append((kin.a_WB_W if accelerations else kin.v_WB_W)[i])
        return names, np.asarray(p, float).reshape(-1, 3), np.asarray(x, float).reshape(-1, 3)

    # ------------------------------------------------------------------ playing a trajectory
    def sine(self, period: float, fraction: float = 0.25) -> "Trajectory":
        """Every input a_i(t) = c_i + A_i sin(2πt/T): A_i = ``fraction`` of its slider's half range, c_i the
        current value moved inside [lower + A_i, upper − A_i]."""
        amp = {s.name: fraction * (s.upper - s.lower) / 2 for s in self.sliders}
        centre = {s.name: float(np.clip(self.inputs[s.name], s.lower + amp[s.name], s.upper - amp[s.name]))
                  for s in self.sliders}
        return Trajectory(centre, amp, period)

    def sweep(self, name: str, period: float) -> "Trajectory":
        """Input ``name`` from its slider's lower end to the upper and back in one period T
        (a = m − h cos(2πt/T), m the middle, h the half range); the other inputs keep their values."""
        s = next((s for s in self.sliders if s.name == name), None)
        if s is None:
            raise InputError(f"no input named {name}; the inputs are {', '.join(self.input_names)}")
        half = 0.5 * (s.upper - s.lower) * (1 - 1e-9)              # a hair inside the ends (limits are closed)
        centre = {**self.inputs, name: 0.5 * (s.lower + s.upper)}
        return Trajectory(centre, {name: half}, period, phase=-math.pi / 2)

    def play_step(self, inputs_of_t, t: float, points=None) -> dict:
        """Move to ``inputs_of_t(t)`` (through :meth:`set_inputs`) and sample the pose: ``ok``, ``inputs``,
        ``q`` (tree coordinates), and p, v of the ``points`` (default :meth:`default_point`) at the rates
        ȧ(t) (``inputs_of_t.rates(t)`` when it has one, else central differences in t; v is NaN where the
        pose is singular or the sample was not reached)."""
        points = list(points) if points else [self.default_point()]
        with self._lock:
            ok = self.set_inputs(inputs_of_t(t))
            try:
                if not ok:                                 # the last good pose: not on the trajectory
                    raise InputError(self.status)
                _, p, v = self.velocities(_rates(inputs_of_t, t), points)
            except (LinkworkError, np.linalg.LinAlgError):
                kin = self.kinematics()
                p = np.array([kin.frame(n).p_WF for n in points], float).reshape(-1, 3)
                v = np.full_like(p, np.nan)
            return {"t": float(t), "ok": ok, "inputs": [self.inputs[n] for n in self.input_names],
                    "q": self.q_tree, "p": p, "v": v}

    def play(self, times, inputs_of_t, points=None) -> "History":
        """Play ``inputs_of_t`` (t -> {input: value}, e.g. :meth:`sine` / :meth:`sweep`) at ``times``:
        the :class:`History` of the inputs, q and the chosen points' p, v, |v| (one :meth:`play_step` each).

        >>> st = ViewerState("four_bar")
        >>> h = st.play(np.linspace(0.0, 2.0, 9), st.sine(period=2.0))
        >>> h.q.shape == (9, st.tree.nq), bool(h.ok.all())
        (True, True)
        """
        points = list(points) if points else [self.default_point()]
        samples = [self.play_step(inputs_of_t, t, points) for t in np.asarray(times, float).ravel()]
        stack = lambda k, shape: np.array([s[k] for s in samples], float).reshape(shape)  # noqa: E731
        n = len(samples)
        return History(stack("t", (n,)), list(self.input_names), stack("inputs", (n, -1)), list(self.tree.q_names),
                       stack("q", (n, self.tree.nq)), self.passive_coordinates(), points,
                       stack("p", (n, len(points), 3)), stack("v", (n, len(points), 3)),
                       np.array([s["ok"] for s in samples], bool))

    def default_point(self) -> str:
        """The point whose speed a play plots when none is chosen: the last body drawn (a serial arm's tool)."""
        drawn = self._drawn_bodies()
        if not drawn:
            raise InputError(f"{self.name} has no body to follow (only the ground)")
        return self.tree.names[drawn[-1]]

    def passive_coordinates(self) -> list:
        """Indices of the tree coordinates a play plots besides the inputs: the passive ones of closed
        loops (not actuated); every coordinate of a tree."""
        if not self.closed:
            return list(range(self.tree.nq))
        act = {int(c) for c in self.lm.actuated}
        return [c for c in range(self.tree.nq) if c not in act]


@dataclass(frozen=True)
class Trajectory:
    """Inputs along a play: a_i(t) = c_i + A_i sin(2πt/T + φ) for the inputs with an amplitude, c_i for the
    others; :meth:`rates` is ȧ(t).  Callable: ``trajectory(t)`` -> {input: value}.

    >>> tr = Trajectory({"x": 1.0}, {"x": 0.5}, period=4.0)
    >>> tr(1.0), tr.rates(0.0)["x"] == 0.5 * 2 * math.pi / 4.0
    ({'x': 1.5}, True)
    """

    centre: Mapping
    amplitude: Mapping
    period: float
    phase: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.period) and self.period > 0):
            raise InputError(f"the period of a play must be a positive number of seconds, not {self.period}")

    def __call__(self, t: float) -> dict:
        w = 2 * math.pi / self.period
        return {n: c + self.amplitude.get(n, 0.0) * math.sin(w * t + self.phase) for n, c in self.centre.items()}

    def rates(self, t: float) -> dict:
        w = 2 * math.pi / self.period
        return {n: self.amplitude.get(n, 0.0) * w * math.cos(w * t + self.phase) for n in self.centre}


@dataclass(frozen=True)
class History:
    """What :meth:`ViewerState.play` records, one row per time: ``t`` (n,), ``inputs`` (n, ni) in the order of
    ``input_names``, ``q`` (n, nq) the tree coordinates (``q_names``; ``passive``: the columns plotted besides
    the inputs), ``p``, ``v`` (n, k, 3) of the ``points`` (body origins or named points), ``ok`` (n,): the
    sample was reached (else the last good pose was kept)."""

    t: np.ndarray
    input_names: list
    inputs: np.ndarray
    q_names: list
    q: np.ndarray
    passive: list
    points: list
    p: np.ndarray
    v: np.ndarray
    ok: np.ndarray

    @property
    def speed(self) -> np.ndarray:
        """|v| (n, k) of each point."""
        return np.linalg.norm(self.v, axis=-1)


def _rates(inputs_of_t, t: float) -> dict:
    """ȧ(t): the trajectory's own ``rates`` when it has them, else central differences (h = 1e-6)."""
    if hasattr(inputs_of_t, "rates"):
        return dict(inputs_of_t.rates(t))
    h = 1e-6
    a, b = inputs_of_t(t + h), inputs_of_t(t - h)
    return {n: (a[n] - b[n]) / (2 * h) for n in a}


def _describe(values: Mapping) -> str:
    return ", ".join(f"{n} = {v:.6g}" for n, v in values.items())
