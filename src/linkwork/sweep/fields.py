"""A sweep's outputs: which arrays (N, …) it fills, their units and how a chunk computes each.

Output names (``outputs=`` of :func:`linkwork.sweep`):

* the :class:`~linkwork.kinematics.Kinematics` fields ``R_WB``, ``p_WB``, ``w_WB_B``,
  ``v_WB_B``, ``alpha_WB_B``, ``a_WB_B`` and their ground-frame views ``w_WB_W``,
  ``v_WB_W``, ``alpha_WB_W``, ``a_WB_W`` (N, n_bodies, 3[, 3]);
* ``q``, ``qd``, ``qdd`` (N, nq); closed loops also ``converged``, ``residual``, ``iterations``;
* ``NAME`` or ``NAME.QTY`` of a body, a named point or a point frame: QTY ``R``, ``p``,
  ``w``, ``v``, ``alpha``, ``a`` in the ground frame (points: ``p``, ``v``, ``a``).

>>> import linkwork as lw
>>> fs, sel, bodies = plan_fields(lw.mechanisms.planar_3r(1, 1, 1), "tree", ["tool.p", "q"], None, 0)
>>> [(f.name, f.shape, f.unit) for f in fs]
[('tool.p', (3,), 'm'), ('q', (3,), 'rad')]
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, LinkworkError, did_you_mean
from ..model import Model

__all__ = ["Field", "KIN_FIELDS", "QUANTITIES", "plan_fields", "file_names"]

KIN_FIELDS = {
    # name: (attribute of Kinematics, per-body shape, unit, needs: 0 pose / 1 qd / 2 qdd, description)
    "R_WB": ("R_WB", (3, 3), "1", 0, "orientation of each body in the ground frame W"),
    "p_WB": ("p_WB", (3,), "m", 0, "position of each body origin in W"),
    "w_WB_B": ("w_WB_B", (3,), "rad/s", 1, "angular velocity, expressed in the body"),
    "v_WB_B": ("v_WB_B", (3,), "m/s", 1, "velocity of the body origin, expressed in the body"),
    "alpha_WB_B": ("alpha_WB_B", (3,), "rad/s^2", 2, "angular acceleration, expressed in the body"),
    "a_WB_B": ("a_WB_B", (3,), "m/s^2", 2, "classical acceleration of the body origin, expressed in the body"),
    "w_WB_W": ("w_WB_B", (3,), "rad/s", 1, "angular velocity, expressed in W"),
    "v_WB_W": ("v_WB_B", (3,), "m/s", 1, "velocity of the body origin, expressed in W"),
    "alpha_WB_W": ("alpha_WB_B", (3,), "rad/s^2", 2, "angular acceleration, expressed in W"),
    "a_WB_W": ("a_WB_B", (3,), "m/s^2", 2, "classical acceleration of the body origin, expressed in W"),
}
#: quantities of a named body, point or point frame (all in W): shape, unit, needs, description
QUANTITIES = {
    "R": ((3, 3), "1", 0, "orientation in W (columns: its axes)"),
    "p": ((3,), "m", 0, "position in W"),
    "w": ((3,), "rad/s", 1, "angular velocity in W"),
    "v": ((3,), "m/s", 1, "velocity in W"),
    "alpha": ((3,), "rad/s^2", 2, "angular acceleration in W"),
    "a": ((3,), "m/s^2", 2, "classical acceleration in W"),
}
_POINT_QUANTITIES = ("p", "v", "a")
_RIGID_QUANTITIES = ("R", "p", "w", "v", "alpha", "a")
_NEEDS_WORD = {1: "qd (rates)", 2: "qdd (accelerations)"}
_LOOP_FIELDS = {"converged": ("bool", "1", "whether the loop-closure solve converged"),
                "residual": ("float64", "mixed (m, 1, m^2)", "|Φ|∞ reached by the loop-closure solve"),
                "iterations": ("int64", "1", "solver iterations (all rounds)")}
_COORD_UNITS = {"q": ("", ""), "qd": ("/s", " rate"), "qdd": ("/s^2", " acceleration")}


@dataclass(frozen=True)
class Field:
    """One output: its name, per-sample shape, dtype, unit, description and how a chunk computes it."""

    name: str
    shape: tuple
    dtype: str
    unit: str
    description: str
    what: tuple             # ("kin", attr, in_W) | ("coord", "q"/"qd"/"qdd") | ("loop", key)
    #                         | ("body", b, qty) | ("point", b, r, qty) | ("pframe", name, qty)
    column_units: tuple | None = None


def _default_outputs(kind: str, rate_order: int) -> list:
    outputs = ["q", "R_WB", "p_WB"]
    if rate_order >= 1:
        outputs += ["w_WB_W", "v_WB_W"] + (["qd"] if kind == "loop" else [])
    if rate_order >= 2:
        outputs += ["alpha_WB_W", "a_WB_W"] + (["qdd"] if kind == "loop" else [])
    if kind == "loop":
        outputs += ["residual"]
    return outputs


def _bodies(tree: Model, bodies):
    """(indices along the body axis or None for every body, their names)."""
    if bodies is None:
        return None, tuple(tree.names)
    if isinstance(bodies, (str, int, np.integer)):
        bodies = [bodies]
    try:
        sel = tuple(tree.body_index(b) for b in bodies)
    except LinkworkError as e:
        raise InputError(f"bodies: {e}") from None
    return sel, tuple(tree.names[i] for i in sel)


class _Planner:
    """Turns output names into :class:`Field` rows, checking the rates each needs."""

    def __init__(self, system, tree: Model, kind: str, rate_order: int, nsel: int):
        self.tree, self.kind, self.rate_order, self.nsel = tree, kind, rate_order, nsel
        mech = not isinstance(system, Model)
        self.points = dict(system.points) if mech else {}
        self.pframes = dict(system.point_frames) if mech else {}
        self.frames = dict(tree.frames)
        self.fields: list = []

    def need(self, level: int, name: str) -> None:
        if level > self.rate_order:
            raise InputError(f"output {name!r} needs {_NEEDS_WORD[level]}, which this sweep was not given")

    def add(self, f: Field) -> None:
        if any(g.name == f.name for g in self.fields):
            raise InputError(f"output {f.name!r} asked for twice")
        self.fields.append(f)

    def kin(self, o: str) -> None:
        attr, shape, unit, lvl, desc = KIN_FIELDS[o]
        self.need(lvl, o)
        self.add(Field(o, (self.nsel, *shape), "float64", unit, desc + " (body axis: the manifest's bodies)",
                       ("kin", attr, o.endswith("_W"))))

    def coord(self, o: str) -> None:
        tree = self.tree
        self.need({"q": 0, "qd": 1, "qdd": 2}[o], o)
        suffix, word = _COORD_UNITS[o]
        kinds = [tree.joint_type[tree.q_index.index(i)] for i in range(tree.nq)]
        cu = tuple({"R": "rad", "P": "m"}[k] + suffix for k in kinds)
        unit = cu[0] if len(set(cu)) == 1 else "mixed (column_units)"
        desc = ("joint coordinates" if o == "q" else f"joint coordinate{word}s") + " (columns: q_names)"
        if self.kind == "loop":
            desc += "; NaN where the loops did not close" if o == "q" else "; NaN where not determined"
        self.add(Field(o, (tree.nq,), "float64", unit, desc, ("coord", o), cu))

    def loop(self, o: str) -> None:
        if self.kind != "loop":
            raise InputError(f"output {o!r} is for closed loops; this is a tree")
        dtype, unit, desc = _LOOP_FIELDS[o]
        self.add(Field(o, (), dtype, unit, desc, ("loop", o)))

    def _unknown(self, o: str) -> InputError:
        tree, points, frames, pframes = self.tree, self.points, self.frames, self.pframes
        valid = list(KIN_FIELDS) + ["q"] + (["qd", "qdd", "converged", "residual", "iterations"]
                                            if self.kind == "loop" else ["qd", "qdd"])
        known = [*valid, *tree.names[1:], *points, *frames, *pframes]
        return InputError(f"unknown output {o!r}{did_you_mean(o.split('.')[0], known)}: give a field ({', '.join(valid)}) or a body, point or "
                          f"point frame name, optionally with .R/.p/.w/.v/.alpha/.a (bodies: "
                          f"{', '.join(tree.names[1:])}"
                          + (f"; points: {', '.join(list(points) or list(frames))}" if points or frames else "")
                          + (f"; point frames: {', '.join(pframes)}" if pframes else "") + ")")

    def named(self, o: str) -> None:
        """``NAME`` or ``NAME.QTY`` of a body, a point frame or a point."""
        name, dot, qty = o.rpartition(".")
        if not dot or qty not in QUANTITIES:
            name, qty = o, None
        if name in self.tree.names:
            what, qtys = ("body", self.tree.names.index(name)), _RIGID_QUANTITIES
        elif name in self.pframes:
            what, qtys = ("pframe", name), _RIGID_QUANTITIES
        elif name in self.points or name in self.frames:
            f = self.tree.frame(name)
            what, qtys = ("point", f.body, tuple(np.asarray(f.p_BF, float).tolist())), _POINT_QUANTITIES
        else:
            raise self._unknown(o)
        if qty is None:
            chosen = [k for k in qtys if QUANTITIES[k][2] <= self.rate_order]
        elif qty not in qtys:
            raise InputError(f"output {o!r}: a point has {', '.join('.' + k for k in qtys)} "
                             "(no orientation or angular rates)")
        else:
            chosen = [qty]
        for k in chosen:
            shape, unit, lvl, desc = QUANTITIES[k]
            self.need(lvl, f"{name}.{k}")
            self.add(Field(f"{name}.{k}", shape, "float64", unit, f"{name}: {desc}", what + (k,)))

    def output(self, o) -> None:
        if not isinstance(o, str):
            raise InputError(f"outputs must be names (strings), got {o!r}")
        if o in KIN_FIELDS:
            self.kin(o)
        elif o in ("q", "qd", "qdd"):
            self.coord(o)
        elif o in _LOOP_FIELDS:
            self.loop(o)
        else:
            self.named(o)


def plan_fields(system, kind: str, outputs, bodies, rate_order: int, tree: Model | None = None):
    """(fields, body indices of the kinematics fields or None, their body names) for ``outputs``.

    ``system`` is the swept Model or Mechanism, ``tree`` its tree Model (default: ``system``).
    """
    tree = system if tree is None else tree
    if outputs is None:
        outputs = _default_outputs(kind, rate_order)
    elif isinstance(outputs, str):
        outputs = [outputs]
    outputs = list(outputs)
    if kind == "loop" and "converged" not in outputs:
        outputs.append("converged")
    sel, body_names = _bodies(tree, bodies)
    planner = _Planner(system, tree, kind, rate_order, len(body_names))
    for o in outputs:
        planner.output(o)
    return tuple(planner.fields), sel, body_names


def file_names(fields) -> dict:
    """The ``.npy`` file of each field (its name, made safe for file systems, unique ignoring case).

    >>> file_names([Field("tool.p", (3,), "float64", "m", "", ()), Field("a/b", (), "float64", "1", "", ())])
    {'tool.p': 'tool.p.npy', 'a/b': 'a_b.npy'}
    """
    names, used = {}, set()
    for f in fields:
        base = re.sub(r"[^A-Za-z0-9_.-]", "_", f.name) or "field"
        name, k = base, 1
        while name.lower() in used:
            k += 1
            name = f"{base}-{k}"
        used.add(name.lower())
        names[f.name] = name + ".npy"
    return names
