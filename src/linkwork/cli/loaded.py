"""A mechanism file as the commands see it (:class:`Loaded`), and the document entries made from results.

A ``.urdf`` robot is read as the tree :class:`~linkwork.model.Model` it is and goes
straight to :func:`linkwork.kinematics`.  A ``.toml`` file (or a shipped file's name)
is a :class:`~linkwork.loops.Mechanism`: with loops it keeps its compiled loop model
(spanning tree, cut joints, actuated/passive partition); without loops only its tree
Model is kept.  The entries (bodies, points, point frames, coordinates) are the JSON
schema's (docs/json.md), filled from library results: bodies from the
:class:`~linkwork.kinematics.Kinematics` fields, points from
:func:`linkwork.point_kinematics`, point frames from :func:`linkwork.platform.frame_of_points`.

>>> ctx = load("planar_3r")
>>> ctx.closed, ctx.q_names, ctx.bodies
(False, ['theta1', 'theta2', 'theta3'], ['link1', 'link2', 'link3', 'tool'])
"""

from __future__ import annotations

import contextvars
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from .. import report
from ..errors import InputError, ModelError, did_you_mean
from ..io import load_mechanism, load_mjcf, load_urdf
from ..io.ets_text import from_ets
from ..joints import joint_type
from ..loops import assembly_modes
from ..model import Model
from ..platform import frame_of_points
from ..points import point_kinematics
from ..reduction import lock_joints
from .common import values

__all__ = ["Joint", "Loaded", "load", "state", "rigid", "point", "point_frame", "coordinates", "roles",
           "default_output", "guess", "modes", "actuated_values", "rates", "need_loops", "output_arrays"]


@dataclass(frozen=True)
class Joint:
    """A joint as the coordinate tables list it: its name, type, coordinates, and whether it is in the tree."""

    name: str
    type: str
    coords: tuple
    in_tree: bool = True


@dataclass(frozen=True, eq=False)
class Loaded:
    """A loaded mechanism with the names the commands need (nothing computed beyond compiling loops).

    ``tree``: the tree Model whose kinematics the commands compute; ``mech``: the
    Mechanism of a ``.toml`` file (None for a URDF robot); ``lm``: its loop model, for
    closed loops only.  ``points``: name -> (body name, xyz); ``point_frames``: name ->
    (points, x_point, x_sense); ``input_kinds``: "R"/"P" of every input.
    """

    source: str
    name: str
    tree: Model
    mech: object | None
    lm: object | None
    actuated: list
    bodies: list
    points: dict
    point_frames: dict
    joints: tuple
    input_kinds: dict
    driven: dict = field(default_factory=dict)
    home: dict = field(default_factory=dict)
    n_distances: int = 0
    locked: dict = field(default_factory=dict)          # --lock: coordinate -> the value it is fixed at

    @property
    def closed(self) -> bool:
        return self.lm is not None

    @property
    def q_names(self) -> list:
        return list(self.tree.q_names)

    @property
    def kind(self) -> dict:
        """"R" or "P" of every tree coordinate."""
        return _kinds(self.tree)

    @property
    def cut_joints(self) -> list:
        return [j.name for j in self.lm.cut_joints] if self.closed else []

    def input_names(self) -> list:
        """The values a user sets: the actuated joints of a closed-loop mechanism, every coordinate of a tree."""
        return self.actuated if self.closed else self.q_names

    def info(self) -> dict:
        return {"name": self.name, "source": self.source, "closed_loops": self.closed,
                "coordinates": self.q_names, "actuated": self.actuated, "bodies": self.bodies,
                "cut_joints": self.cut_joints}

    def title(self) -> str:
        parts = []
        if self.cut_joints:
            parts.append(f"cut at {', '.join(self.cut_joints)}")
        if self.n_distances:
            parts.append(f"{self.n_distances} distance constraint(s)")
        if self.driven:
            parts.append(f"{len(self.driven)} driven distance(s)")
        what = f"closed loops ({'; '.join(parts)})" if self.closed else "a tree (no loops)"
        if self.locked:
            what += "; locked " + ", ".join(f"{n} = {v:.6g}" for n, v in self.locked.items())
        name = self.name if self.name == self.source else f"{self.name} ({self.source})"
        return f"{name}: {what}; {len(self.q_names)} coordinates"


def _kinds(tree: Model) -> dict:
    """"R" or "P" of every tree coordinate."""
    return {n: tree.joint_type[tree.q_index.index(i)] for i, n in enumerate(tree.q_names)}


def _from_model(source: str, name: str, model: Model) -> Loaded:
    """A tree Model (a URDF robot): its named frames are the points, every coordinate is an input."""
    joints = tuple(Joint(model.q_names[model.q_index[i]], model.joint_type[i], (model.q_names[model.q_index[i]],))
                   for i in range(1, model.n_bodies) if model.joint_type[i] != "fixed" and i not in model.coupled)
    points = {n: (model.names[f.body], np.asarray(f.p_BF, dtype=float)) for n, f in model.frames.items()}
    return Loaded(source, name, model, None, None, list(model.q_names), list(model.names[1:]), points, {}, joints,
                  _kinds(model))


def _from_mechanism(source: str, mech) -> Loaded:
    """A Mechanism: closed loops keep their loop model, a tree only its tree Model."""
    lm = mech.compile()
    closed = lm.n_constraints > 0
    in_tree = {j.name for j in lm.tree_joints}
    joints = tuple(Joint(j.name, j.type, tuple(j.coord_names), j.name in in_tree) for j in mech.joints)
    driven = dict(getattr(mech, "driven_distances", {}))
    actuated = list(lm.actuated_names)
    if closed:
        types = {j.name: j.type for j in joints}
        kinds = {n: ("P" if n in driven else types[n]) for n in actuated}
    else:
        kinds = _kinds(lm.tree)
    return Loaded(source, mech.name, lm.tree, mech, lm if closed else None, actuated, list(mech.bodies[1:]),
                  dict(mech.points), dict(mech.point_frames), joints, kinds, driven, dict(mech.home),
                  len(mech.distances))


#: the URDF reading options of the running command (``--rename OLD=NEW``, ``--mimic MODE``): keyword
#: arguments of :func:`linkwork.load_urdf`, set by ``linkwork.cli.main`` for the command's duration
URDF_OPTIONS: contextvars.ContextVar = contextvars.ContextVar("linkwork_urdf_options", default=None)


def urdf_options(rename_tokens, mimic, lock_tokens=None, xacro_tokens=None) -> dict:
    """``load_urdf`` keywords from ``--rename OLD=NEW …`` tokens, ``--mimic`` and ``--xacro [NAME=VALUE …]``
    (None: not given), and the ``--lock NAME=VALUE`` tokens (``lock``: applied by :func:`load` after reading)."""
    rename = {}
    for t in rename_tokens or []:
        old, eq, new = t.partition("=")
        if not eq or not old.strip() or not new.strip():
            raise InputError(f"--rename {t!r}: expected OLD=NEW (a link's name in the file, then its body name)")
        rename[old.strip()] = new.strip()
    for t in lock_tokens or []:
        if "=" not in t:
            raise InputError(f"--lock {t!r}: expected NAME=VALUE (a joint coordinate and the value it is fixed at, "
                             "rad or length)")
    xacro = None
    if xacro_tokens is not None:
        xacro = {}
        for t in xacro_tokens:
            k, eq, v = t.partition("=")
            if not eq or not k.strip():
                raise InputError(f"--xacro {t!r}: expected NAME=VALUE (a <xacro:arg> of the file and its value)")
            xacro[k.strip()] = v
    return dict(rename=rename or None, mimic=mimic or "error", lock=list(lock_tokens or []), xacro=xacro)


def _locked(model: Model, tokens) -> tuple:
    """(the model with the ``--lock NAME=VALUE`` coordinates fixed (:func:`linkwork.lock_joints`), {name: value})."""
    if not tokens:
        return model, {}
    fixed = values(tokens, model.q_names, {}, "--lock", partial=True)
    return lock_joints(model, fixed), fixed


def _read_ets(path: Path) -> Model:
    """A ``.ets`` file: one elementary-transform sequence as text (:func:`linkwork.io.ets_text.from_ets`)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read {path}: {getattr(e, 'strerror', None) or e}") from None
    try:
        return from_ets(text)
    except ModelError as e:
        raise ModelError(f"{path}: {e}") from None


def _from_mjcf(source: str, loaded, lock) -> Loaded:
    """An MJCF file: a tree Model (``--lock`` applies), or a Mechanism when it has equality constraints."""
    if isinstance(loaded, Model):
        model, fixed = _locked(loaded, lock)
        return dataclasses.replace(_from_model(source, Path(source).stem, model), locked=fixed)
    if lock:
        raise InputError(f"--lock fixes joints of a tree; {source} has closed loops (<equality> constraints)")
    return _from_mechanism(source, loaded)


def load(source: str) -> Loaded:
    """The mechanism of a .toml, .urdf, .xacro, MJCF (.xml) or ETS (.ets) file, or of a shipped file's bare name (``three_rps``); a URDF
    is read with the running command's :data:`URDF_OPTIONS` (and its ``--lock`` coordinates fixed)."""
    opts = dict(URDF_OPTIONS.get() or {})
    lock = opts.pop("lock", None)
    if Path(source).suffix.lower() in (".urdf", ".xacro") and not Path(source).is_dir():
        model, fixed = _locked(load_urdf(Path(source), **opts), lock)
        return dataclasses.replace(_from_model(source, Path(source).name.split(".")[0], model), locked=fixed)
    if Path(source).suffix.lower() == ".ets" and not Path(source).is_dir():
        model, fixed = _locked(_read_ets(Path(source)), lock)
        return dataclasses.replace(_from_model(source, Path(source).stem, model), locked=fixed)
    if opts.get("xacro") is not None:
        raise InputError(f"--xacro expands a .xacro robot description; {source} is not one")
    if Path(source).suffix.lower() in (".xml", ".mjcf") and not Path(source).is_dir():
        return _from_mjcf(source, load_mjcf(Path(source)), lock)
    if lock:
        raise InputError(f"--lock fixes joints of a URDF robot; {source} is a mechanism file: make the joint "
                         "'fixed' in the file (or give its value with --q)")
    return _from_mechanism(source, load_mechanism(source))


# ---------------------------------------------------------------------- document entries
def rigid(kin, name: str, frame: str) -> dict:
    """A body's entry: its pose, and ω, v, α, a in the ground frame or its own (the Kinematics fields)."""
    b = kin.index(name)
    w = v = al = a = None
    own = frame == "body"
    if kin.w_WB_B is not None:
        w, v = (kin.w_WB_B, kin.v_WB_B) if own else (kin.w_WB_W, kin.v_WB_W)
        w, v = w[..., b, :], v[..., b, :]
        if kin.a_WB_B is not None:
            al, a = (kin.alpha_WB_B, kin.a_WB_B) if own else (kin.alpha_WB_W, kin.a_WB_W)
            al, a = al[..., b, :], a[..., b, :]
    return report.rigid_entry(name, kin.R_WB[..., b, :, :], kin.p_WB[..., b, :], w, v, al, a,
                              name if own else "ground")


def point(ctx: Loaded, kin, name: str, frame: str) -> dict:
    """A named point's entry (:func:`linkwork.point_kinematics`), its v, a in the ground frame or its body's."""
    body, xyz = ctx.points[name]
    pk = point_kinematics(kin, body, xyz, expressed_in="world" if frame == "ground" else body)
    return report.point_entry(name, body, pk.p, pk.v, pk.a, "ground" if frame == "ground" else body)


def _frame_motion(ctx: Loaded, kin, name: str):
    pts, x_point, x_sense = ctx.point_frames[name]
    return frame_of_points(kin, pts, x_point, x_sense, name=name)


def point_frame(ctx: Loaded, kin, name: str, frame: str) -> dict:
    """A point frame's entry (:func:`linkwork.platform.frame_of_points`), in the ground frame or its own."""
    f = _frame_motion(ctx, kin, name)
    if frame == "ground":
        w, v, al, a = f.w_WF_W, f.v_WF_W, f.alpha_WF_W, f.a_WF_W
    else:
        w, v, al, a = f.w_WF_F, f.v_WF_F, f.alpha_WF_F, f.a_WF_F
    return report.rigid_entry(name, f.R_WF, f.p_WF, w, v, al, a, "ground" if frame == "ground" else name,
                              points=ctx.point_frames[name][0])


def _selection(ctx: Loaded, bodies, points):
    """(bodies, points, point frames) to report: all, or those named by --body/--point."""
    if not bodies and not points:
        return ctx.bodies, list(ctx.points), list(ctx.point_frames)
    sb, sp, sf = [], [], []
    for n in bodies or []:
        if n in ctx.bodies:
            sb.append(n)
        elif n in ctx.point_frames:
            sf.append(n)
        else:
            raise InputError(f"--body: no body or point frame named {n!r}"
                             f"{did_you_mean(n, [*ctx.bodies, *ctx.point_frames])}; bodies are {', '.join(ctx.bodies)}"
                             + (f"; point frames {', '.join(ctx.point_frames)}" if ctx.point_frames else ""))
    for n in points or []:
        if n not in ctx.points:
            raise InputError(f"--point: no point named {n!r}{did_you_mean(n, ctx.points)}; points are "
                             f"{', '.join(ctx.points) or '(none)'}")
        sp.append(n)
    return sb, sp, sf


def one_body(ctx: Loaded, body: str | None) -> str:
    """The body of ``--body`` (default: the last one) of the tree; an InputError with a "did you mean"."""
    body = body or (ctx.bodies[-1] if ctx.bodies else None)
    if body is None or body not in ctx.tree.names or body == "ground":
        raise InputError(f"--body: no body named {body!r}{did_you_mean(body or '', ctx.bodies)}; bodies are "
                         f"{', '.join(ctx.bodies) or '(none)'}")
    return body


def state(ctx: Loaded, kin, frame: str, bodies, points) -> dict:
    """The ``frame``, ``bodies``, ``points`` and ``point_frames`` sections of a document."""
    sb, sp, sf = _selection(ctx, bodies, points)
    return {"frame": frame,
            "bodies": [rigid(kin, n, frame) for n in sb],
            "points": [point(ctx, kin, n, frame) for n in sp],
            "point_frames": [point_frame(ctx, kin, n, frame) for n in sf]}


def _column(x, i):
    return None if x is None else x[..., i]


def coordinates(ctx: Loaded, q_tree, qd_tree=None, qdd_tree=None, cut_values=None, role=None) -> list:
    """One entry per coordinate, joint by joint in the mechanism's order (cut joints included).

    ``role(name)`` gives each tree coordinate's role (default "input"); a cut joint's
    values (``cut_values``) are listed with role "cut", typed by the joint table's parts."""
    col = {n: i for i, n in enumerate(ctx.q_names)}
    kind = ctx.kind
    out = []
    for j in ctx.joints:
        if j.type == "fixed":
            continue
        if j.in_tree:
            for c in j.coords:
                i = col[c]
                out.append(report.coordinate_entry(c, j.name, kind[c], role(c) if role else "input", q_tree[..., i],
                                                   _column(qd_tree, i), _column(qdd_tree, i)))
        elif cut_values is not None and j.name in cut_values:
            vals = np.atleast_1d(np.asarray(cut_values[j.name], dtype=float))
            for c, part, v in zip(j.coords, joint_type(j.type).parts, vals):
                out.append(report.coordinate_entry(c, j.name, part.type, "cut", v))
    for name, (pa, pb) in ctx.driven.items():    # a length between two points
        i = col[name]
        out.append(report.coordinate_entry(name, f"{pa}-{pb}", "P", role(name) if role else "input", q_tree[..., i],
                                           _column(qd_tree, i), _column(qdd_tree, i)))
    return out


def roles(ctx: Loaded):
    """The role of a closed loop's tree coordinate: actuated or passive."""
    return lambda c: "actuated" if c in ctx.actuated else "passive"


def default_output(ctx: Loaded):
    """What a table of modes or a sweep shows by default: the first point frame, else a body named
    platform, else the last named point, else the last body."""
    if ctx.point_frames:
        return next(iter(ctx.point_frames))
    if "platform" in ctx.bodies:
        return "platform"
    if ctx.points:
        return list(ctx.points)[-1]
    return ctx.bodies[-1] if ctx.bodies else None


def output_arrays(ctx: Loaded, kin, name: str):
    """Batched (p, v, w) of a body, point or point frame in the ground frame (v, w None without rates)."""
    if name in ctx.points:
        body, xyz = ctx.points[name]
        pk = point_kinematics(kin, body, xyz)
        return np.asarray(pk.p), None if pk.v is None else np.asarray(pk.v), None
    if name in ctx.point_frames:
        f = _frame_motion(ctx, kin, name)
        return np.asarray(f.p_WF), None if f.v_WF_W is None else np.asarray(f.v_WF_W), \
            None if f.w_WF_W is None else np.asarray(f.w_WF_W)
    b = kin.index(name)
    v = None if kin.v_WB_B is None else np.asarray(kin.v_WB_W[:, b])
    w = None if kin.w_WB_B is None else np.asarray(kin.w_WB_W[:, b])
    return np.asarray(kin.p_WB[:, b]), v, w


# ---------------------------------------------------------------------- inputs of closed loops
def need_loops(ctx: Loaded, command: str, instead: str) -> None:
    if not ctx.closed:
        raise InputError(f"'linkwork {command}' is for closed loops, and {ctx.source} is a tree (no loops): "
                         + instead)


def modes(ctx: Loaded, actuated: Mapping, seed: int = 0) -> list:
    """The assembly modes as numbered by ``linkwork modes`` (its default: the homotopy)."""
    return assembly_modes(ctx.mech, actuated, seed=seed)


def guess(ctx: Loaded, args, actuated: Mapping):
    """The guess for solve/follow: an assembly mode (--mode), --guess over the home, or None."""
    if args.mode is not None and args.guess:
        raise InputError("give --mode or --guess, not both")
    if args.mode is not None:
        found = modes(ctx, actuated)
        if not 1 <= args.mode <= len(found):
            raise InputError(f"--mode {args.mode}: there are {len(found)} assembly mode(s) here, numbered "
                             f"1..{len(found)} (see 'linkwork modes')")
        return found[args.mode - 1]
    if not args.guess:
        return None
    if any("=" not in t for t in args.guess):
        raise InputError(f"--guess takes name=value pairs of the coordinates {', '.join(ctx.q_names)}")
    g = values(args.guess, ctx.q_names, ctx.kind, "--guess", args.deg, partial=True)
    return {**ctx.home, **g}


def actuated_values(ctx: Loaded, tokens, deg: bool, what: str = "--set", partial: bool = False) -> dict:
    """The inputs' values (closed loops: the actuated joints; trees: every coordinate)."""
    return values(tokens, ctx.input_names(), ctx.input_kinds, what, deg, partial)


def rates(ctx: Loaded, tokens, deg: bool, what: str) -> dict:
    """The inputs' rates (or accelerations); names left out are 0."""
    vals = actuated_values(ctx, tokens, deg, what, partial=True)
    return {n: vals.get(n, 0.0) for n in ctx.input_names()}
