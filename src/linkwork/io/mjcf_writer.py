"""Write a :class:`~linkwork.model.Model` or a closed-loop :class:`~linkwork.loops.Mechanism` as MuJoCo
MJCF (docs/export.md), the inverse of :mod:`linkwork.io.mjcf`.

Mapping (linkwork → MJCF, ``<compiler angle="radian" autolimits="true">``):

* body ``B`` → ``<body name="B" pos quat>`` nested in its parent, placed at q = 0, its frame the
  body frame.  With T_PB = T_PJ · X_J(q) · T_MB: ``pos``/``quat`` = T_PJ · T_MB, and the joint,
  written in B, is ``hinge`` about R_MBᵀ·axis through −R_MBᵀ·p_MB (``slide``: along R_MBᵀ·axis), so
  MuJoCo's body frame is linkwork's for every q and ``qpos`` is q (``ref`` = 0); ``range`` from
  finite ``q_limits`` (a half-open limit is refused: MuJoCo's range is two numbers).  Composite
  joints are already chains of R/P bodies (``B__1`` …): each is one MuJoCo body with one joint.
* a named frame or point → ``<site name pos quat>`` on its body.
* geoms (MuJoCo needs mass on moving bodies): a sphere of radius r at every body origin and a
  capsule of radius r/2 from it to each child's joint origin and each site, r = ``radius`` (default
  2 % of the largest placement length); ``contype="0" conaffinity="0"``, so they never collide (they
  are for mass and for looking at).
* a Mechanism: its spanning tree (``mechanism.compile()``) as above, a ``<motor>`` on each actuated
  joint, and each cut joint as ``<equality>`` constraints between sites at its frame J on the two
  bodies (``{cut}_p`` on the parent, ``{cut}_c`` on the child; site constraints hold at any qpos,
  not only from MuJoCo's qpos0):

  - ``spherical`` → ``<connect name=cut site1 site2>``: J's origins coincide (3 rows);
  - ``R`` → two connects, ``cut`` at J's origin and ``cut__axis`` at a point a distance L along the
    axis (sites ``cut__axis_p``/``_c``; L = the mechanism's length scale): 6 rows holding the 5 of a
    revolute joint (MuJoCo takes redundant rows);
  - ``fixed`` → ``<weld name=cut site1 site2>``: the two J frames coincide (6 rows);
  - ``P``, ``universal``, ``cylindrical`` → refused (:class:`~linkwork.errors.ModelError`): connect and
    weld cannot leave a slide or a cross-axis angle free — cut the loop elsewhere (``cut=[...]``).

  A distance constraint |p_a − p_b| = k (``add_distance``, an SS pair) becomes a spatial tendon
  through the points' sites and ``<equality><tendon tendon1 polycoef="k − L0 0 0 0 0">`` (MuJoCo holds
  L − L0 = polycoef[0], L0 the length at qpos0 = 0; :func:`~linkwork.io.mjcf.load_mjcf` does not read
  tendon equalities back).  A driven distance (a length that is an input) is refused; point frames
  (``add_point_frame``) are derived, so not written.

``qpos=`` (a mapping coordinate → value, or a :class:`~linkwork.loops.LoopSolution` of one sample) adds
``<keyframe><key name="home">``, e.g. an assembled configuration to start a simulation from
(``mujoco.mj_resetDataKeyframe(m, d, 0)``).

>>> import linkwork as lw
>>> text = to_mjcf(lw.mechanisms.planar_3r(1.0, 1.0, 1.0), name="arm")
>>> lw.load_mjcf(text).q_names
('theta1', 'theta2', 'theta3')
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import ModelError
from ..kinematics import kinematics
from ..loops.mechanism import Mechanism
from ..model import Model
from ..so3 import R_to_quat
from .urdf_writer import numbers_text, numeric_arrays, unique_name, xml_element

__all__ = ["to_mjcf", "save_mjcf", "CUT_JOINT_MJCF"]

#: what each cut joint type becomes (None: refused, with the reason)
CUT_JOINT_MJCF = {"spherical": "connect", "R": "two connects along the axis", "fixed": "weld",
                  "P": None, "universal": None, "cylindrical": None}


def _pose_attrs(R, p) -> dict:
    """``pos`` and (unless R = I) ``quat`` attributes of a placement."""
    attrs = {"pos": numbers_text(p)}
    if not np.array_equal(R, np.eye(3)):
        attrs["quat"] = numbers_text(R_to_quat(R))
    return attrs


def _scale(arr) -> float:
    lengths = np.linalg.norm(np.concatenate([arr["p_PJ"], arr["p_MB"]]), axis=-1)
    s = float(lengths.max()) if lengths.size else 0.0
    return s if s > 0 else 1.0


def _limits_attrs(name: str, lo: float, hi: float) -> dict:
    if (lo, hi) == (-math.inf, math.inf):
        return {}
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ModelError(f"to_mjcf: coordinate {name!r} has the half-open limits ({lo}, {hi}); MuJoCo's range "
                         "is two finite numbers — give both limits, or none")
    if not lo < hi:
        raise ModelError(f"to_mjcf: coordinate {name!r} has limits ({lo}, {hi}); MuJoCo's range needs "
                         "lower < upper (lock such a joint instead: linkwork.lock_joints)")
    return {"range": numbers_text([lo, hi]), "limited": "true"}


def _joint_attrs(model: Model, arr, i: int):
    """The ``<joint>`` attributes of body ``i`` (None: fixed), in the body frame B."""
    jt = model.joint_type[i]
    if jt == "fixed":
        return None
    Rt = arr["R_MB"][i].T
    k = model.q_index[i]
    attrs = {"name": model.q_names[k], "type": "hinge" if jt == "R" else "slide"}
    if jt == "R" and np.any(arr["p_MB"][i]):
        attrs["pos"] = numbers_text(-(Rt @ arr["p_MB"][i]))
    attrs["axis"] = numbers_text(Rt @ arr["axis"][i])
    attrs.update(_limits_attrs(model.q_names[k], *arr["q_limits"][k]))
    return attrs


def _body_lines(model: Model, arr, sites: dict, radius: float) -> tuple:
    """The ``<worldbody>`` lines (bodies nested depth first, without recursion) and the joint order."""
    children = {i: [] for i in range(model.n_bodies)}
    for i in range(1, model.n_bodies):
        children[model.parent[i]].append(i)
    geom = {"contype": "0", "conaffinity": "0"}
    lines, order = [xml_element("worldbody", {}, 1, close=False)], []
    stack = [("open", 0, 1)]
    while stack:
        what, i, depth = stack.pop()
        if what == "close":
            lines.append(f"{'  ' * depth}</body>")
            continue
        if i:
            R = arr["R_PJ"][i] @ arr["R_MB"][i]
            p = arr["p_PJ"][i] + arr["R_PJ"][i] @ arr["p_MB"][i]
            lines.append(xml_element("body", {"name": model.names[i], **_pose_attrs(R, p)}, depth, close=False))
            ja = _joint_attrs(model, arr, i)
            if ja is not None:
                lines.append(xml_element("joint", ja, depth + 1))
                order.append(ja["name"])
            lines.append(xml_element("geom", {"type": "sphere", "size": numbers_text([radius]), **geom}, depth + 1))
            ends = [arr["p_PJ"][c] for c in children[i]] + [p for _, p in sites.get(i, {}).values()]
            for e in ends:
                if np.linalg.norm(e) > 1e-9 * radius:
                    lines.append(xml_element("geom", {"type": "capsule", "size": numbers_text([radius / 2]),
                                                      "fromto": numbers_text([0, 0, 0, *e]), **geom}, depth + 1))
        for sname, (R, p) in sites.get(i, {}).items():
            lines.append(xml_element("site", {"name": sname, **_pose_attrs(R, p)}, depth + 1))
        if i:
            stack.append(("close", i, depth))
        stack.extend(("open", c, depth + 1) for c in reversed(children[i]))
    lines.append("  </worldbody>")
    return lines, order


def _model_sites(model: Model, arr) -> dict:
    sites: dict = {}
    for fname, f in model.frames.items():
        sites.setdefault(f.body, {})[fname] = arr[f"frame:{fname}"]
    return sites


def _cut_equalities(lm, tree: Model, sites: dict, length: float, eq_names: set) -> list:
    """The ``<equality>`` children for the cut joints of a compiled mechanism (sites added to ``sites``)."""
    taken = set(tree.names) | set(tree.frames)
    out = []
    for j in lm.cut_joints:
        how = CUT_JOINT_MJCF.get(j.type)
        if how is None:
            raise ModelError(f"to_mjcf: cut joint {j.name!r} is a {j.type} joint; MuJoCo's connect and weld "
                             "constraints cannot leave its motion free. Cut the loop at a spherical, revolute "
                             "or fixed joint instead (Mechanism(..., cut=[...]))")
        P, C = tree.body_index(j.parent), tree.body_index(j.child)
        RP, pP, RC, pC = (np.asarray(x, dtype=float) for x in (j.R_PJ, j.p_PJ, j.R_CJ, j.p_CJ))
        ends = [("", pP, pC)]
        if j.type == "R":
            u = np.asarray(j.axes[0], dtype=float)
            ends.append(("__axis", pP + length * (RP @ u), pC + length * (RC @ u)))
        for tag, a, b in ends:
            s1, s2 = unique_name(f"{j.name}{tag}_p", taken), unique_name(f"{j.name}{tag}_c", taken)
            sites.setdefault(P, {})[s1] = (RP, a)
            sites.setdefault(C, {})[s2] = (RC, b)
            out.append(xml_element("weld" if j.type == "fixed" else "connect",
                                   {"name": unique_name(j.name + tag, eq_names), "site1": s1, "site2": s2}, 2))
    return out


def _mechanism_parts(mech: Mechanism):
    """(tree model, compiled mechanism) of a Mechanism, refusing what MJCF cannot hold."""
    if mech.driven_distances:
        raise ModelError(f"to_mjcf: mechanism {mech.name!r} has driven distances {list(mech.driven_distances)} "
                         "(a length that is an input); MJCF has no equality for that — model the legs as "
                         "joints (e.g. a prismatic joint between two spherical ones)")
    lm = mech.compile()
    return lm.tree, lm


def _distance_parts(lm, tree: Model, eq_names: set) -> tuple:
    """(``<tendon>`` lines, ``<equality>`` lines) holding each distance constraint |p_a − p_b| = k.

    A spatial tendon through the two points' sites, and ``<tendon tendon1 polycoef="k − L0 0 0 0 0">``:
    MuJoCo constrains L − L0 = polycoef[0], L0 the tendon's length at qpos0 (q = 0 here)."""
    kin = kinematics(tree, np.zeros(tree.nq))
    tendons, eqs = [], []
    for pa, pb, dist, label in lm.mechanism.distances:
        try:
            k = float(dist)
        except (TypeError, ValueError):
            raise ModelError(f"to_mjcf: distance {label!r} is {dist!r}; a file needs a number") from None
        L0 = float(np.linalg.norm(kin[pa].p_WF - kin[pb].p_WF))
        name = unique_name(label, eq_names)
        tendons += [xml_element("spatial", {"name": name}, 2, close=False), xml_element("site", {"site": pa}, 3),
                    xml_element("site", {"site": pb}, 3), "    </spatial>"]
        coef = numbers_text([k - L0, 0, 0, 0, 0])
        eqs.append(xml_element("tendon", {"name": name, "tendon1": name, "polycoef": coef}, 2))
    return tendons, eqs


def _keyframe(qpos, order: list, q_names: tuple) -> list:
    if hasattr(qpos, "q_tree"):
        q = np.asarray(qpos.q_tree, dtype=float)
        if q.shape != (len(q_names),):
            raise ModelError(f"to_mjcf: qpos must be one configuration, got a batch of shape {q.shape[:-1]}")
        qpos = dict(zip(q_names, q.tolist()))
    if not isinstance(qpos, Mapping):
        raise ModelError(f"to_mjcf: qpos must map coordinate names to values, got {type(qpos).__name__}")
    unknown = [k for k in qpos if k not in q_names]
    if unknown:
        raise ModelError(f"to_mjcf: qpos names unknown coordinates {unknown}; they are {list(q_names)}")
    try:
        vals = [float(qpos.get(n, 0.0)) for n in order]
    except (TypeError, ValueError):
        raise ModelError("to_mjcf: qpos values must be numbers") from None
    if not all(math.isfinite(v) for v in vals):
        raise ModelError("to_mjcf: qpos values must be finite")
    return ["  <keyframe>", xml_element("key", {"name": "home", "qpos": numbers_text(vals)}, 2), "  </keyframe>"]


def to_mjcf(model_or_mechanism, name: str | None = None, *, radius: float | None = None, qpos=None) -> str:
    """The MJCF text of a numeric :class:`~linkwork.model.Model` or a :class:`~linkwork.loops.Mechanism`.

    ``name``: ``<mujoco model=…>`` (default: the mechanism's name, or ``"linkwork"``); ``radius``: the
    geoms' size (default 2 % of the largest placement); ``qpos``: an optional home keyframe (a mapping
    coordinate → value, or a one-sample LoopSolution).  See the module docstring for the mapping;
    :func:`~linkwork.io.mjcf.load_mjcf` and MuJoCo read it back.  What MJCF cannot express is a
    :class:`~linkwork.errors.ModelError` naming it.
    """
    x = model_or_mechanism
    if isinstance(x, Mechanism):
        tree, lm = _mechanism_parts(x)
        name = name or x.name
    elif isinstance(x, Model):
        tree, lm = x, None
    else:
        raise ModelError(f"to_mjcf writes a linkwork Model or Mechanism, got {type(x).__name__}")
    arr = numeric_arrays(tree, "to_mjcf")
    if tree.coupled:
        raise ModelError(f"to_mjcf: bodies {[tree.names[i] for i in tree.coupled]} have coupled (mimic) joints; "
                         "MJCF's <equality joint> is a soft constraint on a joint of its own, not a coupled "
                         "coordinate, so it is not written (save as URDF: <mimic>, or lock the coordinate)")
    if "world" in tree.names:
        raise ModelError("to_mjcf: a body named 'world' (MuJoCo's name for the world body); rename it")
    if radius is None:
        radius = 0.02 * _scale(arr)
    if not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0):
        raise ModelError(f"to_mjcf: radius must be a positive number, got {radius!r}")
    sites = _model_sites(tree, arr)
    eq_names: set = set()                         # one name per equality (tendons: the same names)
    eqs = [] if lm is None else _cut_equalities(lm, tree, sites, lm.scale, eq_names)
    tendons, dist_eqs = ([], []) if lm is None else _distance_parts(lm, tree, eq_names)
    eqs += dist_eqs
    bodies, order = _body_lines(tree, arr, sites, float(radius))
    out = ['<?xml version="1.0"?>', xml_element("mujoco", {"model": name or "linkwork"}, 0, close=False),
           xml_element("compiler", {"angle": "radian", "autolimits": "true"}, 1), *bodies]
    if tendons:
        out += ["  <tendon>", *tendons, "  </tendon>"]
    if eqs:
        out += ["  <equality>", *eqs, "  </equality>"]
    if lm is not None and lm.actuated_names:
        out += ["  <actuator>", *[xml_element("motor", {"name": a, "joint": a}, 2) for a in lm.actuated_names],
                "  </actuator>"]
    if qpos is not None:
        out += _keyframe(qpos, order, tree.q_names)
    return "\n".join(out + ["</mujoco>"]) + "\n"


def save_mjcf(model_or_mechanism, path, name: str | None = None, **options) -> Path:
    """Write :func:`to_mjcf` (``options``: ``radius``, ``qpos``) to ``path`` (UTF-8); returns the path."""
    if not isinstance(path, (str, os.PathLike)) or not str(os.fspath(path)).strip():
        raise ModelError(f"save_mjcf: give a file path, got {path!r}")
    path = Path(path)
    text = to_mjcf(model_or_mechanism, name=name, **options)
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as e:
        raise ModelError(f"cannot write MJCF file {str(path)!r}: {e.strerror or e}") from None
    return path
