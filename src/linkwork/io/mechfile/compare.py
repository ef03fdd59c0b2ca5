"""Equality of two mechanisms, field by field (what the round-trip tests of the file format check).

>>> import linkwork as lw
>>> a, b = lw.mechanisms.four_bar(4.0, 1.0, 3.0, 3.5), lw.mechanisms.four_bar(4.0, 1.0, 3.0, 3.25)
>>> mechanisms_equal(a, a), mechanisms_equal(a, b), mechanism_differences(a, b)[0]
(True, False, "joint 'phi4' p_CJ: [3.5, 0.0, 0.0] != [3.25, 0.0, 0.0]")
"""

from __future__ import annotations

import numpy as np

from ...loops import Mechanism

__all__ = ["mechanism_differences", "mechanisms_equal"]


def _eq(a, b, tol: float) -> bool:
    try:
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
    except (TypeError, ValueError):
        return bool(np.all(np.asarray(a, dtype=object) == np.asarray(b, dtype=object)))
    if a.shape != b.shape:
        return False
    if tol == 0.0:
        return bool(np.array_equal(a, b))
    return bool(np.allclose(a, b, rtol=0.0, atol=tol))


def _joint_differences(x, y, tol: float) -> list:
    d = []
    for f in ("type", "parent", "child"):
        if getattr(x, f) != getattr(y, f):
            d.append(f"joint {x.name!r} {f}: {getattr(x, f)!r} != {getattr(y, f)!r}")
    for f in ("R_PJ", "p_PJ", "R_CJ", "p_CJ"):
        if not _eq(getattr(x, f), getattr(y, f), tol):
            d.append(f"joint {x.name!r} {f}: {np.asarray(getattr(x, f)).tolist()} != "
                     f"{np.asarray(getattr(y, f)).tolist()}")
    if len(x.axes) != len(y.axes) or not all(_eq(p, q, tol) for p, q in zip(x.axes, y.axes)):
        d.append(f"joint {x.name!r} axes: {[np.asarray(v).tolist() for v in x.axes]} != "
                 f"{[np.asarray(v).tolist() for v in y.axes]}")
    if (x.limits is None) != (y.limits is None) or (x.limits is not None and not _eq(x.limits, y.limits, tol)):
        d.append(f"joint {x.name!r} limits: {x.limits} != {y.limits}")
    return d


def _point_differences(a: Mechanism, b: Mechanism, tol: float) -> list:
    if list(a.points) != list(b.points):
        return [f"points: {list(a.points)} != {list(b.points)}"]
    d = []
    for n in a.points:
        (ba, pa), (bb, pb) = a.points[n], b.points[n]
        if ba != bb or not _eq(pa, pb, tol):
            d.append(f"point {n!r}: {ba} {np.asarray(pa).tolist()} != {bb} {np.asarray(pb).tolist()}")
        Ra, Rb = a.point_rotation(n), b.point_rotation(n)
        if not _eq(Ra, Rb, tol):
            d.append(f"point {n!r} R: {np.asarray(Ra).tolist()} != {np.asarray(Rb).tolist()}")
    return d


def _constraint_differences(a: Mechanism, b: Mechanism, tol: float) -> list:
    d = []
    if len(a.distances) != len(b.distances):
        d.append(f"distances: {len(a.distances)} != {len(b.distances)} constraints")
    else:
        for x, y in zip(a.distances, b.distances):
            if x[0] != y[0] or x[1] != y[1] or x[3] != y[3] or not _eq(x[2], y[2], tol):
                d.append(f"distance: {x} != {y}")
    if set(getattr(a, "virtual_joints", ())) != set(getattr(b, "virtual_joints", ())):
        d.append(f"virtual joints: {sorted(a.virtual_joints)} != {sorted(b.virtual_joints)}")
    if dict(a.driven_distances) != dict(b.driven_distances):
        d.append(f"driven distances: {a.driven_distances} != {b.driven_distances}")
    if {k: (tuple(v[0]), int(v[1]), v[2]) for k, v in a.point_frames.items()} != \
            {k: (tuple(v[0]), int(v[1]), v[2]) for k, v in b.point_frames.items()}:
        d.append(f"point_frames: {a.point_frames} != {b.point_frames}")
    return d


def mechanism_differences(a: Mechanism, b: Mechanism, tol: float = 0.0) -> list:
    """What differs between two mechanisms (empty if equal): name, joints (type, parent, child,
    both placements, axes, limits — numbers to within ``tol``, exactly by default), points (body,
    position, orientation), distances, point frames, actuated, cut, output, output_coords and home."""
    d = []
    for attr in ("name", "bodies", "actuated", "cut", "output", "output_coords"):
        va, vb = getattr(a, attr), getattr(b, attr)
        if (tuple(va) if isinstance(va, (list, tuple)) else va) != (tuple(vb) if isinstance(vb, (list, tuple)) else vb):
            d.append(f"{attr}: {va!r} != {vb!r}")
    ja, jb = [j.name for j in a.joints], [j.name for j in b.joints]
    if ja != jb:
        d.append(f"joints: {ja} != {jb}")
    else:
        for x, y in zip(a.joints, b.joints):
            d += _joint_differences(x, y, tol)
    d += _point_differences(a, b, tol) + _constraint_differences(a, b, tol)
    if set(a.home) != set(b.home):
        d.append(f"home keys: {sorted(a.home)} != {sorted(b.home)}")
    else:
        for k in a.home:
            if not _eq(a.home[k], b.home[k], tol):
                d.append(f"home {k!r}: {a.home[k]!r} != {b.home[k]!r}")
    return d


def mechanisms_equal(a: Mechanism, b: Mechanism, tol: float = 0.0) -> bool:
    """True if :func:`mechanism_differences` finds nothing (exact float equality by default)."""
    return not mechanism_differences(a, b, tol)
