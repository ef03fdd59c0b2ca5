"""How a model is handed to the generic kernel: three small tables, each laid out here once, by name.

``bodies`` (n_bodies, len(BODY_COLUMNS)) int64, one row per body:
    ``parent``  index of the parent body (λ(i) < i)
    ``case``    which step of the kernel runs: ``CASES[case] = (joint type, has_post)``
    ``q_col``   the body's column in q, q̇, q̈ (0 for a fixed joint, which reads none)

``consts`` (n_bodies, WIDTH) float64, one row per body: the body's
:class:`~linkwork.kinematics.BodyConstants` flattened field by field (matrices
row-major) at the columns ``LAYOUT[field]`` — z, R_PJ, p_PJ, then Rodrigues'
constants u = R_PJ z, A = R_PJ z zᵀ, B = R_PJ − A, K = R_PJ [z]× (the model's
``axis_P``, ``rod_A/B/K``), then the post placement R_MB, p_MB, then the helical pitch h,
then the coupling qs, qo (a joint's value is qs·q + qo, its rates × qs).

``targets`` (n_targets, len(TARGET_COLUMNS) + max(nq, 1)) int64 and ``points`` (n_targets, 3)
float64, one row per Jacobian target (a point r on body b):
    ``body``, ``local`` (1: rows in the body frame, 0: in W), ``path_len``, then the
    moving joints (bodies) on the path from the ground to b, ``path_len`` of them.

The generated kernel (``_generic_kernel.py``) reads these tables through constants
printed from the names below — nowhere else is a column offset written.

>>> LAYOUT["R_PJ"], WIDTH, CASES[CASE_INDEX[("R", True)]]
(slice(3, 12, None), 60, ('R', True))
"""

from __future__ import annotations

import math
import weakref
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from .. import backend as bk
from ..errors import InputError
from ..jacobians import frame_arg, resolve_target
from ..joints import CODES, JOINTS, PRIMITIVE
from ..kinematics import BodyConstants, body_constants
from ..model import Model

__all__ = ["BODY_COLUMNS", "CONSTANT_SHAPES", "LAYOUT", "WIDTH", "TARGET_COLUMNS", "CASES", "CASE_INDEX",
           "LEVELS", "BodyTables", "body_tables", "target_tables", "make_target_tables"]

#: columns of the ``bodies`` table
BODY_COLUMNS = ("parent", "case", "q_col")
#: shape of each BodyConstants field, in the order of the ``consts`` row
CONSTANT_SHAPES = MappingProxyType({"z": (3,), "R_PJ": (3, 3), "p_PJ": (3,), "u": (3,), "A": (3, 3),
                                    "B": (3, 3), "K": (3, 3), "R_MB": (3, 3), "p_MB": (3,), "h": (),
                                    "qs": (), "qo": ()})
if tuple(CONSTANT_SHAPES) != BodyConstants._fields:      # pragma: no cover - a guard for whoever edits either
    raise ImportError("engines.layout.CONSTANT_SHAPES must list kinematics.BodyConstants' fields in order")


def _slices(shapes) -> dict:
    out, at = {}, 0
    for name, shape in shapes.items():
        n = math.prod(shape)
        out[name] = slice(at, at + n)
        at += n
    return out


#: BodyConstants field -> its columns in the ``consts`` table
LAYOUT = MappingProxyType(_slices(CONSTANT_SHAPES))
#: width of a ``consts`` row
WIDTH = max(s.stop for s in LAYOUT.values())
#: columns of the ``targets`` table before the path
TARGET_COLUMNS = ("body", "local", "path_len")
#: the kernel's steps: (primitive joint type, has_post), by the joint room's codes
CASES = tuple((jt, post) for jt in sorted(PRIMITIVE, key=CODES.__getitem__) for post in (False, True))
#: (joint type, has_post) -> case number
CASE_INDEX = MappingProxyType({c: n for n, c in enumerate(CASES)})
#: the kernel's levels: 0 poses, 1 + velocities, 2 + classical accelerations
LEVELS = ("pose", "vel", "acc")


class BodyTables(NamedTuple):
    """A numeric model as the generic kernel reads it (see the module docstring)."""

    bodies: np.ndarray
    consts: np.ndarray


_TABLES: "weakref.WeakKeyDictionary[Model, BodyTables]" = weakref.WeakKeyDictionary()


def body_tables(model: Model) -> BodyTables:
    """The ``bodies`` and ``consts`` tables of ``model``, made once per model.

    Raises InputError for anything but a numeric Model.

    >>> import linkwork as lw
    >>> t = body_tables(lw.mechanisms.planar_3r(1.0, 1.0, 1.0))
    >>> t.bodies[1].tolist(), t.consts[1, LAYOUT["z"]].tolist()        # body 1: parent 0, case R, q column 0
    ([0, 2, 0], [0.0, 0.0, 1.0])
    """
    try:
        return _TABLES[model]
    except (KeyError, TypeError):
        pass
    if not isinstance(model, Model):
        raise InputError(f"model must be a linkwork Model, got {type(model).__name__}")
    if model.is_symbolic:
        raise InputError("the compiled engines are numeric only and this model has SymPy constants; "
                         "use lw.kinematics / lw.jacobian (engine='numpy': the same formulas, symbolic backend)")
    nb = model.n_bodies
    bodies = np.zeros((nb, len(BODY_COLUMNS)), np.int64)
    consts = np.zeros((nb, WIDTH))
    for i, k in enumerate(body_constants(model)):
        bodies[i] = (model.parent[i], CASE_INDEX[(model.joint_type[i], bool(model.has_post[i]))],
                     max(model.q_index[i], 0))
        for name, cols in LAYOUT.items():
            consts[i, cols] = np.asarray(getattr(k, name), dtype=float).ravel()
    bodies[0] = 0
    got = BodyTables(bodies, consts)
    _TABLES[model] = got
    return got


_TARGETS: "weakref.WeakKeyDictionary[Model, dict]" = weakref.WeakKeyDictionary()
_TARGETS_PER_MODEL = 64


def _spec_key(spec, frame):
    """A hashable key for Jacobian targets (None when some item is not plain names/indices/numbers)."""
    items = []
    for s in spec:
        if isinstance(s, tuple) and len(s) == 2:
            body, point = s
            if point is not None and not isinstance(point, str):
                a = np.asarray(point)
                if a.dtype.kind not in "if" or a.shape != (3,):
                    return None
                point = tuple(float(x) for x in a)
            s = (body, point)
        if not isinstance(s, (str, int, np.integer, tuple)):
            return None
        items.append(s)
    return tuple(items), frame


def target_tables(model: Model, spec, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`make_target_tables`, memoised per model (a loop solver asks for the same targets every call).

    The tables are read by the kernels, never written."""
    key = _spec_key(spec, frame)
    if key is None:
        return make_target_tables(model, spec, frame)
    memo = _TARGETS.setdefault(model, {})
    try:
        return memo[key]
    except (KeyError, TypeError):
        pass
    got = make_target_tables(model, spec, frame)
    if len(memo) < _TARGETS_PER_MODEL:
        memo[key] = got
    return got


def make_target_tables(model: Model, spec, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """(targets, points) for Jacobian targets ``spec``: bodies (name or index), named frames (their
    origin) or (body, point) pairs; ``frame`` "world" or "body" (see the module docstring).

    >>> import linkwork as lw
    >>> targets, points = target_tables(lw.mechanisms.planar_3r(1.0, 1.0, 1.0), [(2, (0.5, 0.0, 0.0))], "world")
    >>> targets[0, :len(TARGET_COLUMNS)].tolist(), targets[0, len(TARGET_COLUMNS):].tolist(), points.tolist()
    ([2, 0, 2], [1, 2, 0], [[0.5, 0.0, 0.0]])
    """
    local = frame_arg(frame) is None
    items = []
    for s in spec:
        if isinstance(s, tuple) and len(s) == 2:
            body, point = s
        elif isinstance(s, str) and s in model.frames:
            body, point = None, s
        else:
            body, point = s, None
        b, r = resolve_target(model, body, point)
        r = bk.asarray(r)
        if r.shape != (3,) or r.dtype.kind != "f" or not np.all(np.isfinite(r)):
            raise InputError(f"a Jacobian point must be 3 finite real numbers in the compiled engines, got {r!r} "
                             "(lw.jacobian accepts batched or symbolic points)")
        items.append((b, r))
    nt, head = len(items), len(TARGET_COLUMNS)
    targets = np.zeros((nt, head + max(model.nq, 1)), np.int64)
    points = np.array([r for _, r in items], float).reshape(nt, 3)
    for g, (b, _) in enumerate(items):
        path = [i for i in model.ancestors(b) if i > 0 and JOINTS[model.joint_type[i]].dof > 0]
        targets[g, :head] = (b, local, len(path))
        targets[g, head:head + len(path)] = path
    return targets, points
