"""Writing a :class:`~linkwork.loops.Mechanism` as mechanism-file text, exactly.

Numbers are written with ``repr`` precision and rotations as matrices, so reading
the text back gives the same mechanism to the last bit
(:func:`~linkwork.io.mechfile.mechanisms_equal`).  One function per table of the
file: ``[mechanism]``, ``[[joint]]``, ``[[point]]``, ``[[constraint]]``,
``[[point_frame]]``, ``[home]``.

>>> import linkwork as lw
>>> print(dump_mechanism(lw.mechanisms.slider_crank(1.0, 3.0)).splitlines()[:3])
['[mechanism]', 'name = "slider_crank"', 'actuated = ["theta"]']
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...errors import ModelError
from ...loops import Mechanism
from .lines import BARE_KEY
from .vocabulary import MULTI_AXIS, default_axes

__all__ = ["dump_mechanism", "save_mechanism", "toml_string"]


def _num(x, where: str, allow_inf=False) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: cannot write {x!r} as a number (symbolic values are not written; "
                         "substitute numbers first)") from None
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ModelError(f"{where}: cannot write the non-finite number {v!r}")
    return repr(v)


def toml_string(s: str) -> str:
    """``s`` as a TOML basic string (quotes, backslashes and control characters escaped).

    >>> print(toml_string('a "b"\\\\'))
    "a \\"b\\"\\\\"
    """
    out = ['"']
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _key(k: str) -> str:
    return k if BARE_KEY.fullmatch(k) else toml_string(k)


def _vec(v, where) -> str:
    return "[" + ", ".join(_num(x, where) for x in np.asarray(v, dtype=object).reshape(-1)) + "]"


def _mat(R, where, indent) -> str:
    rows = [_vec(r, where) for r in np.asarray(R, dtype=object)]
    pad = " " * indent
    return "[" + (",\n" + pad + " ").join(rows) + "]"


def _names(xs) -> str:
    return "[" + ", ".join(toml_string(x) for x in xs) + "]"


def _is_eye(R) -> bool:
    try:
        return bool(np.array_equal(np.asarray(R, dtype=float), np.eye(3)))
    except (TypeError, ValueError):
        return False


def _is_zero(p) -> bool:
    try:
        return not np.any(np.asarray(p, dtype=float))
    except (TypeError, ValueError):
        return False


def _symbolic(a) -> bool:
    try:
        np.asarray(a, dtype=float)
        return False
    except (TypeError, ValueError):
        return True


# ============================================================================ the tables
def _mechanism_table(m: Mechanism) -> list:
    out = ["[mechanism]", f"name = {toml_string(m.name)}", f"actuated = {_names(m.actuated)}"]
    if m.cut:
        out.append(f"cut = {_names(m.cut)}")
    if m.output is not None:
        out.append(f"output = {toml_string(m.output)}")
    if m.output_coords is not None:
        out.append(f"output_coords = {_names(m.output_coords)}")
    if getattr(m, "virtual_joints", None):
        out.append(f"virtual = {_names(sorted(m.virtual_joints))}")
    return out


def _joint_table(j) -> list:
    """One ``[[joint]]``; zero offsets, identity rotations and the default axes are left out."""
    w = f"joint {j.name!r}"
    out = ["", "[[joint]]", f"name = {toml_string(j.name)}", f"type = {toml_string(j.type)}",
           f"parent = {toml_string(j.parent)}", f"child = {toml_string(j.child)}"]
    if not _is_zero(j.p_PJ):
        out.append(f"xyz = {_vec(j.p_PJ, w)}")
    if not _is_eye(j.R_PJ):
        out.append(f"R = {_mat(j.R_PJ, w, 4)}")
    if not _is_zero(j.p_CJ):
        out.append(f"child_xyz = {_vec(j.p_CJ, w)}")
    if not _is_eye(j.R_CJ):
        out.append(f"child_R = {_mat(j.R_CJ, w, 10)}")
    same = all(np.array_equal(np.asarray(a, dtype=object).astype(float), d) if not _symbolic(a) else False
               for a, d in zip(j.axes, default_axes(j.type)))
    if not same:
        if j.type in MULTI_AXIS:
            out.append("axes = [" + ", ".join(_vec(a, w) for a in j.axes) + "]")
        else:
            out.append(f"axis = {_vec(j.axes[0], w)}")
    if j.limits is not None:
        out.append(f"limits = [{_num(j.limits[0], w, True)}, {_num(j.limits[1], w, True)}]")
    return out


def _point_tables(m: Mechanism) -> list:
    out = []
    point_R = getattr(m, "point_R", {})
    for pn, (body, xyz) in m.points.items():
        out += ["", "[[point]]", f"name = {toml_string(pn)}", f"body = {toml_string(body)}",
                f"xyz = {_vec(xyz, f'point {pn!r}')}"]
        if pn in point_R and not _is_eye(point_R[pn]):
            out.append(f"R = {_mat(point_R[pn], f'point {pn!r}', 4)}")
    return out


def _constraint_tables(m: Mechanism) -> list:
    """``[[constraint]]`` tables: the distances, then the driven distances, then the ``[[point_frame]]``s."""
    out = []
    for pa, pb, dist, label in m.distances:
        out += ["", "[[constraint]]", 'type = "distance"']
        if label != f"|{pa}-{pb}|":
            out.append(f"name = {toml_string(label)}")
        out += [f"points = {_names([pa, pb])}", f"distance = {_num(dist, f'distance {label!r}')}"]
    for name, (pa, pb) in m.driven_distances.items():
        out += ["", "[[constraint]]", 'type = "distance"', f"name = {toml_string(name)}",
                f"points = {_names([pa, pb])}", "actuated = true"]
    for fn, (pts, xi, sense) in m.point_frames.items():
        out += ["", "[[point_frame]]", f"name = {toml_string(fn)}", f"points = {_names(pts)}",
                f"x_point = {int(xi)}", f"x_sense = {toml_string(sense)}"]
    return out


def _home_table(m: Mechanism) -> list:
    if not m.home:
        return []
    out = ["", "[home]"]
    for k, v in m.home.items():
        a = np.asarray(v, dtype=object)
        val = _num(v, f"home {k!r}") if a.ndim == 0 else _vec(a, f"home {k!r}")
        out.append(f"{_key(k)} = {val}")
    return out


# ============================================================================ public
def dump_mechanism(mechanism: Mechanism, header: str | None = None) -> str:
    """The mechanism as mechanism-file text (TOML) with plain numbers (``repr`` precision).

    ``header`` (optional) is written first as ``#`` comment lines.  Defaults are
    left out (zero ``xyz``, identity ``R``, the default axes); rotations are written
    as matrices ``R`` (never ``rpy``), so that reading the text back gives the same
    mechanism bit for bit.  ``actuated`` is always written.  Symbolic (SymPy) and
    non-finite values raise :class:`~linkwork.errors.ModelError`.  Attributes outside
    the format (``home_pose`` of some ready mechanisms) are not written.

    >>> m = Mechanism("pendulum").add_joint("theta", "R", "ground", "rod", axis=(0, 1, 0))
    >>> print(dump_mechanism(m, header="a pendulum"))
    # a pendulum
    <BLANKLINE>
    [mechanism]
    name = "pendulum"
    actuated = []
    <BLANKLINE>
    [[joint]]
    name = "theta"
    type = "R"
    parent = "ground"
    child = "rod"
    axis = [0.0, 1.0, 0.0]
    <BLANKLINE>
    """
    if not isinstance(mechanism, Mechanism):
        raise ModelError(f"dump_mechanism expects a Mechanism, got {type(mechanism).__name__}")
    m = mechanism
    out = [("# " + ln).rstrip() for ln in header.splitlines()] + [""] if header else []
    out += _mechanism_table(m)
    for j in m.joints:
        out += _joint_table(j)
    out += _point_tables(m) + _constraint_tables(m) + _home_table(m)
    return "\n".join(out) + "\n"


def save_mechanism(mechanism: Mechanism, path, header: str | None = None) -> Path:
    """Write :func:`dump_mechanism`'s text to ``path`` (UTF-8); returns the path."""
    text = dump_mechanism(mechanism, header)
    p = Path(path)
    p.write_text(text, encoding="utf-8")
    return p
