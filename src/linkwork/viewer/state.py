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
from typing import Mapping

import numpy as np

from ..errors import InputError, LinkworkError
from ..kinematics import Kinematics, kinematics
from ..loops import LoopSolution, assembly_modes, follow, solve
from ..loops.ik import length_scale
from ..loops.loopmodel import output_frame
from ..loops.solver import mode_keys
from ..model import Model
from ..plot import closure_segments, segments, virtual_bodies

__all__ = ["Slider", "ViewerState", "length_scale", "as_viewable"]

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
    (or its frozen spec), or a file / shipped name (``ur5``, ``three_rps``, ``robot.urdf``)."""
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
    from pathlib import Path

    from ..io import load_mechanism, load_urdf

    suffix = Path(source).suffix.lower()
    if suffix == ".urdf":
        return Path(source).stem, load_urdf(Path(source)), None
    mech = load_mechanism(source)
    name, tree, closed = as_viewable(mech)
    return name, tree, closed


class ViewerState:
    """The inputs, the pose they give and a one-line status, for the viewer (see the module's text).

    ``source``: a Model, a Mechanism or a file / shipped name (:func:`as_viewable`).
    Attributes: ``name``, ``tree`` (the Model drawn), ``mechanism`` (None for a tree),
    ``closed``, ``sliders`` (one :class:`Slider` per input), ``scale`` (the length scale),
    ``inputs`` (name -> value of the pose shown), ``status`` ("" when the last request was
    met), ``ok``.  Methods are thread-safe (one lock), as GUI callbacks run in threads.
    """

    def __init__(self, source, *, name: str | None = None):
        self.name, self.tree, self.mechanism = as_viewable(source)
        self.name = name or self.name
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
        if kind == "R":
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
        unit = np.array([1.0 if s.kind == "R" else 1.0 / self.scale for s in self.sliders])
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

    def velocities(self, rates: Mapping, bodies=None, accelerations: bool = False):
        """(names, p (k, 3), v (k, 3)): origin and velocity v_WB_W of the chosen bodies (default: every
        body drawn) at the given input rates (missing = 0) — or, with ``accelerations``, the classical
        acceleration a_WB_W in place of v, at those rates and q̈_a = 0 (so a = dv/dt along the path
        a(t) = a + ȧ t).  Raises on a singular pose."""
        kin = self.kinematics(rates, accelerations)
        names = list(bodies) if bodies else [self.tree.names[i] for i in self._drawn_bodies()]
        idx = [kin.index(n) for n in names]
        return names, np.asarray(kin.p_WB, float)[idx], np.asarray(kin.a_WB_W if accelerations else kin.v_WB_W,
                                                                      float)[idx]


def _describe(values: Mapping) -> str:
    return ", ".join(f"{n} = {v:.6g}" for n, v in values.items())
