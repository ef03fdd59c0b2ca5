"""Presentation for the command line: JSON documents, aligned tables, pictures, progress.

Formatting only — no mathematics.  The command line (:mod:`linkwork.cli`)
computes with the library and hands plain results (arrays, names) to the
functions here, which

* build the JSON document of a result (:func:`document`, schema
  ``linkwork.result`` version :data:`SCHEMA_VERSION`, the file
  ``linkwork/schema/result.schema.json``, documented in ``docs/json.md``);
* turn a document into readable, aligned terminal tables (:func:`kinematics_text`,
  :func:`modes_text`, :func:`mobility_text`);
* lay out symbolic expressions (:func:`vector_lines`, :func:`matrix_lines`);
* write CSV files,
  (progress bars: :mod:`linkwork.progress`).

Every number in a document is in SI units (:data:`UNITS`): lengths in m, angles
in rad, time in s.

>>> print("\\n".join(table(["body", "x [m]"], [["link1", fmt(1.0)], ["tool", fmt(-0.25)]])))
body       x [m]
link1   1.000000
tool   -0.250000
"""

from __future__ import annotations

import csv
import importlib.metadata
import json
import math
import unicodedata
from importlib import resources
from typing import Iterable, Mapping, Sequence

import numpy as np

from .joints import ANGULAR
from .plot import sweep_plot  # noqa: F401  (documented here too: the CLI's sweep pictures)

__all__ = [
    "SCHEMA_ID", "SCHEMA_NAME", "SCHEMA_VERSION", "UNITS", "schema", "document", "to_json",
    "fmt", "table", "width", "rigid_entry", "point_entry", "coordinate_entry",
    "kinematics_text", "modes_text", "mobility_text", "vector_lines", "matrix_lines",
    "write_csv", "json_number", "wrap_terms", "supports_unicode", "package_version", "sweep_plot",
    "equation_lines", "ascii_text", "SUBSCRIPT",
]

SCHEMA_NAME = "linkwork.result"
SCHEMA_VERSION = 1
SCHEMA_ID = "urn:linkwork:schema:result:1"

#: Units of every number in a JSON document (and of the tables' columns).
UNITS = {
    "length": "m",
    "angle": "rad",
    "time": "s",
    "position": "m",
    "rotation": "1",
    "angular_velocity": "rad/s",
    "velocity": "m/s",
    "angular_acceleration": "rad/s^2",
    "acceleration": "m/s^2",
    "revolute_coordinate": "rad",
    "prismatic_coordinate": "m",
}


# ----------------------------------------------------------------------------- JSON
def package_version() -> str:
    """linkwork's version, as installed (the documents' ``linkwork_version``).

    >>> package_version().count(".") >= 1
    True
    """
    try:
        return importlib.metadata.version("linkwork")
    except importlib.metadata.PackageNotFoundError:     # pragma: no cover - a source tree never installed
        return "unknown"


def supports_unicode(stream) -> bool:
    """Whether ``stream``'s encoding can write the symbols of the tables (θ̇₁²ω̇ⁱ–°); else plain ASCII.

    >>> import io
    >>> supports_unicode(io.TextIOWrapper(io.BytesIO(), encoding="ascii"))
    False
    """
    enc = getattr(stream, "encoding", None) or "ascii"
    try:
        "θ̇₁²ω̇ⁱ–°".encode(enc)
    except (UnicodeEncodeError, LookupError):
        return False
    return True


def schema() -> dict:
    """The JSON Schema (draft 2020-12) of the documents, read from the package data."""
    text = resources.files("linkwork").joinpath("schema/result.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


def json_number(x):
    """A JSON number (None for NaN/inf, which JSON cannot hold).

    >>> json_number(2), json_number(float("nan"))
    (2.0, None)
    """
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def _list(x):
    if x is None:
        return None
    a = np.asarray(x, dtype=float)
    return [_list(r) for r in a] if a.ndim > 1 else [json_number(v) for v in a]


def coordinate_entry(name: str, joint: str, kind: str, role: str, q, qd=None, qdd=None) -> dict:
    """One joint coordinate: ``kind`` "R" (rad) or "P" (m); ``role`` input/actuated/passive/cut."""
    return {"name": name, "joint": joint, "type": kind, "role": role, "unit": "rad" if kind in ANGULAR else "m",
            "q": json_number(q), "qd": json_number(qd), "qdd": json_number(qdd)}


def rigid_entry(name: str, R, p, w=None, v=None, alpha=None, a=None, expressed_in: str = "ground",
                points: Sequence[str] | None = None) -> dict:
    """A body or point frame: R (3×3, columns = its axes in the ground frame), origin p (ground frame),
    ω, v, α, a (expressed in ``expressed_in``; None where not computed)."""
    e = {"name": name, "R": _list(R), "p": _list(p), "w": _list(w), "v": _list(v), "alpha": _list(alpha),
         "a": _list(a), "expressed_in": expressed_in}
    if points is not None:
        e["points"] = list(points)
    return e


def point_entry(name: str, body: str, p, v=None, a=None, expressed_in: str = "ground") -> dict:
    """A named point on ``body``: position p (ground frame), velocity v and acceleration a."""
    return {"name": name, "body": body, "p": _list(p), "v": _list(v), "a": _list(a), "expressed_in": expressed_in}


def document(command: str, mechanism: Mapping, **sections) -> dict:
    """A result document: the schema's header, ``mechanism`` (name, source, closed_loops,
    coordinates, actuated, bodies), then the command's sections (``None`` ones left out)."""
    doc = {"schema": SCHEMA_NAME, "schema_version": SCHEMA_VERSION, "linkwork_version": package_version(),
           "command": command, "mechanism": dict(mechanism), "units": dict(UNITS)}
    order = ["frame", "coordinates", "solver", "singularity", "mode", "bodies", "points", "point_frames",
             "output", "search", "report", "modes", "mobility"]
    for k in sorted(sections, key=lambda k: order.index(k) if k in order else len(order)):
        if sections[k] is not None or k == "mode":
            doc[k] = sections[k]
    doc.setdefault("warnings", [])
    return doc


def _flat(x) -> bool:
    """A list of numbers, or of lists of numbers (a vector or a matrix: written on one line)."""
    return isinstance(x, list) and all(
        v is None or isinstance(v, (int, float)) or (isinstance(v, list) and all(
            w is None or isinstance(w, (int, float)) for w in v)) for v in x)


def _dump(x, indent: int) -> str:
    pad, inner = " " * indent, " " * (indent + 2)
    if isinstance(x, dict):
        if not x:
            return "{}"
        items = [f"{inner}{json.dumps(str(k), ensure_ascii=False)}: {_dump(v, indent + 2)}" for k, v in x.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(x, list) and x and not _flat(x) and not all(isinstance(v, str) for v in x):
        return "[\n" + ",\n".join(inner + _dump(v, indent + 2) for v in x) + "\n" + pad + "]"
    return json.dumps(x, allow_nan=False, ensure_ascii=False)


def to_json(doc: Mapping) -> str:
    """The document as indented JSON text (vectors and matrices on one line; strict: no NaN).

    >>> print(to_json({"p": [1.0, 2.5, 0.0], "names": ["a", "b"], "R": [[1, 0], [0, 1]]}))
    {
      "p": [1.0, 2.5, 0.0],
      "names": ["a", "b"],
      "R": [[1, 0], [0, 1]]
    }
    <BLANKLINE>
    """
    return _dump(doc, 0) + "\n"


# ----------------------------------------------------------------------------- tables
def width(s: str) -> int:
    """Columns a string takes in a terminal (combining accents take none)."""
    return sum(0 if unicodedata.combining(ch) else 1 for ch in s)


def fmt(v, digits: int = 6) -> str:
    """A number with ``digits`` decimals (−0 and values below half a unit of the last digit print as 0);
    ``-`` for a missing value."""
    if v is None:
        return "-"
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    if abs(v) < 0.5 * 10.0 ** -digits:
        v = 0.0
    return f"{v + 0.0:.{digits}f}"


def table(header: Sequence[str], rows: Sequence[Sequence[str]], left: int = 1) -> list[str]:
    """Aligned columns: the first ``left`` columns left-aligned (names), the rest right-aligned."""
    rows = [list(r) for r in rows]
    cols = list(zip(header, *rows)) if rows else [(h,) for h in header]
    widths = [max(width(s) for s in col) for col in cols]

    def line(cells):
        out = []
        for k, (s, w) in enumerate(zip(cells, widths)):
            pad = " " * (w - width(s))
            out.append(s + pad if k < left else pad + s)
        return "  ".join(out).rstrip()

    return [line(header)] + [line(r) for r in rows]


def _glyphs(unicode: bool) -> dict:
    if unicode:
        return {"w": "ω", "al": "α", "s2": "s²", "qd": "q̇", "qdd": "q̈", "deg": "°", "Phi": "Φ", "lam": "λ",
                "sum": "Σ", "minus": "−", "dash": "—", "inf": "∞", "times": "×"}
    return {"w": "w", "al": "alpha", "s2": "s^2", "qd": "qd", "qdd": "qdd", "deg": "deg", "Phi": "Phi",
            "lam": "lambda", "sum": "sum", "minus": "-", "dash": "-", "inf": "inf", "times": "x"}


_ASCII = {"ü": "u", "–": "-", "—": "-", "−": "-", "λ": "lambda", "Σ": "sum", "Φ": "Phi", "ω": "w", "α": "alpha",
          "σ": "sigma", "ᵢ": "_i", "∞": "inf", "²": "^2", "°": "deg", "×": "x", "…": "...", "θ": "theta",
          "₀": "0", "₁": "1", "₂": "2", "₃": "3", "₄": "4", "₅": "5", "₆": "6", "₇": "7", "₈": "8", "₉": "9",
          "\u0307": "dot", "\u0308": "ddot", "≈": "~", "→": "->"}


def ascii_text(text: str) -> str:
    """Plain ASCII for a terminal that cannot show Unicode: known symbols spelt out, other accents dropped.

    >>> ascii_text("Grübler–Kutzbach (λ = 6): Σfᵢ − 1, |Φ|∞, ω̇")
    'Grubler-Kutzbach (lambda = 6): sumf_i - 1, |Phi|inf, wdot'
    """
    out = "".join(_ASCII.get(ch, ch) for ch in text)
    return unicodedata.normalize("NFKD", out).encode("ascii", "ignore").decode("ascii")


def _finish(lines: Sequence[str], unicode: bool) -> str:
    text = "\n".join(lines) + "\n"
    return text if unicode else ascii_text(text)


def _indent(lines: Iterable[str], n: int = 2) -> list[str]:
    return [" " * n + s if s else s for s in lines]


def _coordinate_lines(coords: Sequence[Mapping], g: dict) -> list[str]:
    have_qd = any(c["qd"] is not None for c in coords)
    have_qdd = any(c["qdd"] is not None for c in coords)
    header = ["coordinate", "joint", "type", "role", "q", "unit", f"q [{g['deg']}]"]
    if have_qd:
        header.append(f"{g['qd']} [/s]")
    if have_qdd:
        header.append(f"{g['qdd']} [/{g['s2']}]")
    rows = []
    for c in coords:
        deg = fmt(math.degrees(c["q"]), 4) if c["type"] in ANGULAR and c["q"] is not None else ""
        r = [c["name"], c["joint"], c["type"], c["role"], fmt(c["q"]), c["unit"], deg]
        if have_qd:
            r.append(fmt(c["qd"]))
        if have_qdd:
            r.append(fmt(c["qdd"]))
        rows.append(r)
    return table(header, rows, left=4)


def _frame_phrase(entries: Sequence[Mapping]) -> str:
    ins = {e["expressed_in"] for e in entries}
    if ins == {"ground"}:
        return "expressed in the ground frame"
    return "each expressed in its own frame"


def _rigid_lines(title: str, entries: Sequence[Mapping], g: dict, what: str = "body") -> list[str]:
    """Position, orientation, velocity and acceleration tables of bodies or point frames."""
    out = [f"{title}: origin p [m] in the ground frame"]
    out += _indent(table([what, "x", "y", "z"], [[e["name"]] + [fmt(x) for x in e["p"]] for e in entries]))
    out += ["", f"{title}: orientation R (columns: the {what}'s x, y, z axes in the ground frame)"]
    rows = []
    for e in entries:
        for k, r in enumerate(e["R"]):
            rows.append([e["name"] if k == 0 else ""] + [fmt(x) for x in r])
    out += _indent(table([what, "R[:, x]", "R[:, y]", "R[:, z]"], rows))
    if any(e["w"] is not None for e in entries):
        w = g["w"]
        out += ["", f"{title}: angular velocity {w} [rad/s] and origin velocity v [m/s], {_frame_phrase(entries)}"]
        out += _indent(table([what, f"{w}x", f"{w}y", f"{w}z", "vx", "vy", "vz"],
                             [[e["name"]] + [fmt(x) for x in (e["w"] or [None] * 3) + (e["v"] or [None] * 3)]
                              for e in entries]))
    if any(e["alpha"] is not None for e in entries):
        al, s2 = g["al"], g["s2"]
        out += ["", f"{title}: angular acceleration {al} [rad/{s2}] and origin acceleration a [m/{s2}], "
                    f"{_frame_phrase(entries)}"]
        out += _indent(table([what, f"{al}x", f"{al}y", f"{al}z", "ax", "ay", "az"],
                             [[e["name"]] + [fmt(x) for x in (e["alpha"] or [None] * 3) + (e["a"] or [None] * 3)]
                              for e in entries]))
    return out


def _point_lines(entries: Sequence[Mapping], g: dict) -> list[str]:
    out = ["Points: position p [m] in the ground frame"]
    out += _indent(table(["point", "on body", "x", "y", "z"],
                         [[e["name"], e["body"]] + [fmt(x) for x in e["p"]] for e in entries], left=2))
    if any(e["v"] is not None for e in entries):
        ins = {e["expressed_in"] for e in entries}
        phrase = "expressed in the ground frame" if ins == {"ground"} else "each expressed in its body's frame"
        has_a = any(e["a"] is not None for e in entries)
        head = "Points: velocity v [m/s]" + (f" and acceleration a [m/{g['s2']}]" if has_a else "") + f", {phrase}"
        cols = ["point", "vx", "vy", "vz"] + (["ax", "ay", "az"] if has_a else [])
        rows = [[e["name"]] + [fmt(x) for x in (e["v"] or [None] * 3) + ((e["a"] or [None] * 3) if has_a else [])]
                for e in entries]
        out += ["", head] + _indent(table(cols, rows))
    return out


def kinematics_text(doc: Mapping, unicode: bool = True, header: Sequence[str] = ()) -> str:
    """The tables of an ``analyze`` or ``solve`` document."""
    g = _glyphs(unicode)
    out = list(header)
    if doc.get("solver"):
        s = doc["solver"]
        state = "converged" if s["converged"] else "NOT converged"
        out.append(f"Loop closure: {state}, |{g['Phi']}|{g['inf']} = {s['residual']:.3g} after "
                   f"{s['iterations']} iterations" + (f" (assembly mode {doc['mode']})" if doc.get("mode") else ""))
    if doc.get("singularity"):
        s = doc["singularity"]
        sig = "σ" if unicode else "sigma"
        smin = "-" if s["sigma_p"] is None else f"{s['sigma_p']:.3g}"
        out.append(f"Singularity: {s['description']} ({sig}_min of {g['Phi']}_p relative to |{g['Phi']}_q|: {smin})")
    if out:
        out.append("")
    coords = doc.get("coordinates") or []
    if coords:
        out += ["Joint coordinates (q in rad or m; rates per s, accelerations per s²)".replace(
            "s²", g["s2"]), *_indent(_coordinate_lines(coords, g)), ""]
    if doc.get("bodies"):
        out += _rigid_lines("Bodies", doc["bodies"], g) + [""]
    if doc.get("points"):
        out += _point_lines(doc["points"], g) + [""]
    if doc.get("point_frames"):
        names = ", ".join(f"{e['name']} (from {', '.join(e['points'])})" for e in doc["point_frames"])
        out += [f"Point frames: {names}; origin at the points' centroid"]
        out += _rigid_lines("Point frames", doc["point_frames"], g, "frame") + [""]
    while out and not out[-1]:
        out.pop()
    return _finish(out, unicode)


def modes_report_lines(rep: Mapping | None) -> list:
    """The search report of a ``modes`` document as lines: multistart one line ("may be incomplete",
    never "all"); homotopy a table of the path counts, the certificates and whether the list is complete."""
    if not rep:
        return []
    n = rep["modes"]
    if rep["method"] == "multistart":
        return [f"multistart: {rep['n_starts']} starts, {n} distinct modes — may be incomplete "
                "(--method homotopy accounts for every path)"]
    cert = rep.get("mode_certified") or []
    rows = [["paths tracked", str(rep["paths"])], ["complex solutions found", str(rep["finite"])],
            ["real", str(rep["real"])], ["distinct modes listed", str(n)],
            ["at infinity", str(rep["at_infinity"])], ["singular", str(rep["singular"])],
            ["failed", str(rep["failed"])], ["path jumps", str(rep["path_jumps"])],
            ["certified (α-test)", f"{sum(bool(c) for c in cert)} of {n}"],
            ["complete", "yes" if rep["complete"] else "no"]]
    st = rep.get("start_set")
    if st:
        how = (f"monodromy, {st['loops']} loops, {st['paths']} paths, stable over its last 10" if st["method"] == "monodromy"
               else f"total degree, two agreeing runs of {st['paths']} paths")
        rows.append(["start set", f"{st['solutions']} ({st['classes']} classes; {how})"])
    by = f"the pose of {rep['output']}" if rep["distinct"] == "output" and rep.get("output") else "every body's pose"
    return [f"homotopy report (modes distinct by {by}):"] + _indent(table(["", ""], rows)[1:])


def modes_text(doc: Mapping, unicode: bool = True, header: Sequence[str] = ()) -> str:
    """The numbered table of an ``modes`` document: passive coordinates, the output's origin, the
    residual (and, by homotopy, each mode's certificate), then the search report."""
    out = list(header)
    modes = doc["modes"]
    if not modes:
        return "\n".join(out + ["no assembly mode found"]) + "\n"
    out_name = doc.get("output")
    names = [c["name"] for c in modes[0]["coordinates"] if c["role"] == "passive"]
    units = {c["name"]: c["unit"] for c in modes[0]["coordinates"]}
    head = ["mode"] + [f"{n} [{units[n]}]" for n in names]
    if out_name:
        head += [f"{out_name} x [m]", "y [m]", "z [m]"]
    head.append("residual")
    certs = any(m.get("certified") is not None for m in modes)
    if certs:
        head.append("certified")
    rows = []
    for m in modes:
        vals = {c["name"]: c["q"] for c in m["coordinates"]}
        r = [str(m["index"])] + [fmt(vals[n]) for n in names]
        if out_name:
            r += [fmt(x) for x in m["output"]["p"]]
        r.append(f"{m['residual']:.1e}")
        if certs:
            r.append("yes" if m.get("certified") else "no")
        rows.append(r)
    out += _indent(table(head, rows))
    rep = modes_report_lines(doc.get("report"))
    out += [""] + rep if rep else []
    return _finish(out, unicode)


def mobility_text(doc: Mapping, unicode: bool = True, header: Sequence[str] = ()) -> str:
    """Both mobility counts, how they are made up, and what they mean."""
    m = doc["mobility"]
    kinds = ", ".join(f"{d['count']} {t} ({d['freedom']} each)" for t, d in m["joint_types"].items())
    N, J, S, D = m["n_bodies"], m["n_joints"], m["sum_freedoms"], m["n_distances"]
    dist = f" − {D}" if D else ""
    out = list(header) + [
        f"  N = {N} bodies (with the ground), J = {J} joints: {kinds}; Σf = {S}; {D} distance constraint(s) "
        "(each counts −1)",
        "",
        "Grübler–Kutzbach count, M = λ(N − J − 1) + Σfᵢ − distances:",
        f"  spatial (λ = 6): 6({N} − {J} − 1) + {S}{dist} = {m['grubler_spatial']}",
        f"  planar  (λ = 3): 3({N} − {J} − 1) + {S}{dist} = {m['grubler_planar']}" if m["planar"] else
        "  planar  (λ = 3): not applicable (the joint axes are not all perpendicular to one plane)",
        "",
        "Rank (true) mobility, M = n_q − rank Φ_q at an assembled configuration:",
        f"  {m['n_coordinates']} − {m['rank']} = {m['rank_mobility']}  ({m['n_constraints']} constraint rows on "
        f"{m['n_coordinates']} tree coordinates" + ("" if m["assembled"] else "; NOT assembled") + ")",
        "",
        f"Actuated joints: {m['n_actuated']}" + (f" ({', '.join(m['actuated'])})" if m["actuated"] else "")
        + (" = the mobility" if m["n_actuated"] == m["rank_mobility"] else f" — not the mobility {m['rank_mobility']}"),
        "",
        "What the counts mean:",
        "  Grübler–Kutzbach adds up the joints' freedoms and subtracts λ for every independent loop; it",
        "  assumes that all loop-closure constraints are independent, so it depends only on the joint list.",
        "  The rank mobility is the number of independent ways the mechanism can move near an assembled",
        "  configuration (the dimension of the solution set of Φ(q) = 0): its true degrees of freedom,",
        "  and the number of actuated joints that fix its configuration.",
    ]
    counted = m["grubler_planar"] if m["planar"] else m["grubler_spatial"]
    if counted == m["rank_mobility"]:
        out.append(f"  Here they agree: M = {m['rank_mobility']}.")
    else:
        out.append(f"  Here they differ ({counted} vs {m['rank_mobility']}): some constraints are dependent "
                   "(special geometry, or an overconstrained mechanism).")
    if m["notes"]:
        out += ["", "Notes:"] + [f"  - {n}" for n in m["notes"]]
    return _finish(out, unicode)


# ----------------------------------------------------------------------------- expressions
SUBSCRIPT = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def equation_lines(label: str, text: str, cols: int = 100) -> list[str]:
    """``  label:`` and the equation ``text = 0`` below it, wrapped at its top-level + and −."""
    body = wrap_terms(text + " = 0", 6, cols)
    return [f"  {label}:"] + ["    " + (b if k == 0 else "  " + b) for k, b in enumerate(body)]


def _split_terms(s: str) -> list[str]:
    """Split ``a + b - c`` at its top-level '+'/'-' (outside parentheses), keeping the signs."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(s):
        depth += ch == "("
        depth -= ch == ")"
        if depth == 0 and i > 0 and s[i - 1] == " " and ch in "+-" and s[i + 1:i + 2] == " ":
            parts.append(s[start:i - 1])
            start = i
    parts.append(s[start:])
    return parts


def wrap_terms(s: str, indent: int, cols: int) -> list[str]:
    """Lines of at most ``cols`` columns (after ``indent``) of the expression ``s``, broken between its terms.

    >>> wrap_terms("a + b + c", 0, 6)
    ['a + b', '+ c']
    """
    lines, cur = [], ""
    for term in _split_terms(s):
        piece = term if not cur else " " + term
        if cur and indent + width(cur + piece) > cols:
            lines.append(cur)
            cur = term
        else:
            cur += piece
    lines.append(cur)
    return lines


def vector_lines(label: str, texts: Sequence[str], one_line: str, cols: int = 100,
                 names: Sequence[str] = ("x", "y", "z")) -> list[str]:
    """``  label = (a, b, c)`` on one line if it fits in ``cols``, else one wrapped component a line.

    ``texts`` are the components' text, ``one_line`` the whole vector's."""
    head = f"  {label} = "
    if width(head + one_line) <= cols:
        return [head + one_line]
    pad = " " * width(head)
    out = []
    for k, (name, c) in enumerate(zip(names, texts)):
        first = f"{head if k == 0 else pad}{name}: "
        wrapped = wrap_terms(c, width(first) + 2, cols)
        out.append(first + wrapped[0])
        out += [" " * (width(first) + 2) + w for w in wrapped[1:]]
    return out


def matrix_lines(label: str, rows: Sequence[Sequence[str]], cols: int = 100) -> list[str]:
    """A 3×3 matrix of expression texts, as aligned rows (or one entry a line when too wide)."""
    head = f"  {label} = "
    pad = " " * width(head)
    widths = [max(width(r[k]) for r in rows) for k in range(len(rows[0]))]
    lines = []
    for i, r in enumerate(rows):
        cells = [c + " " * (w - width(c)) for c, w in zip(r, widths)]
        lines.append((head if i == 0 else pad) + "[ " + "   ".join(cells).rstrip() + " ]")
    if max(width(s) for s in lines) <= cols:
        return lines
    out = []
    for i, r in enumerate(rows):
        for k, c in enumerate(r):
            first = f"{head if (i, k) == (0, 0) else pad}[{i + 1},{k + 1}]: "
            wrapped = wrap_terms(c, width(first) + 2, cols)
            out.append(first + wrapped[0])
            out += [" " * (width(first) + 2) + w for w in wrapped[1:]]
    return out


# ----------------------------------------------------------------------------- pictures, files
def write_csv(path, header: Sequence[str], rows: Iterable[Sequence]) -> int:
    """Write a CSV file (numbers with full precision, ``nan`` for a missing value); returns the row count."""
    n = 0
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([repr(float(x)) if isinstance(x, (float, np.floating)) else x for x in r])
            n += 1
    return n


