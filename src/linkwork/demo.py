"""The ``linkwork demo``: the lecture's examples end to end — the planar 3R arm, symbolically and
in numbers, the 3-RPS parallel platform, and a picture of both.

Lecture 8 (slides 55:20–1:05:53) works the planar 3R arm by hand with the
outward recursion.  The demo runs the library's one recursion twice:

1. with SymPy symbols (θᵢ, θ̇ᵢ, θ̈ᵢ and link lengths lᵢ), simplified at the
   boundary and printed in the slides' notation s₁₂ = sin(θ₁+θ₂), c₁₂₃ …:
   ⁱωᵢ, ⁱVᵢ, ⁱω̇ᵢ, ⁱV̇ᵢ of links 1–3 in their own frames, then the tool frame {4}
   (l₃ along x₃ from O₃) in its own frame and in the ground frame {0};
2. with numbers (defaults below), as tables with units.

Then the lecture's 3-RPS (a = 0.7 m, b = 1 m, l = (1.2, 1.0, 0.8) m, solved from
the slide's starting guess θ ≈ (1.2, 1.3, 0.2)): the passive angles θ, the
platform centroid and rotation matrix next to the slide's printed figures, and
the velocity level for l̇ = (0.12, 0.10, 0.08) m/s.  The slide's printed
*velocity* figures do not follow from its inputs (docs/closed-loops.md), so the
demo prints the library's values and says so.  Finally a picture of both
mechanisms is written (``picture``; :data:`DEFAULT_PICTURE` by default).

>>> text = report(unicode=False)
>>> print(text.splitlines()[0])
linkwork demo: the lecture's planar 3R arm (lecture 8, slides 55:20-1:05:53)
>>> # tool origin: (l1 c1 + l2 c12 + l3 c123, l1 s1 + l2 s12 + l3 s123) at 30°, 75°, 55°
>>> [line.split()[:3] for line in text.splitlines() if line.lstrip().startswith("tool ")][0]
['tool', '1.359869', '1.682317']
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import InputError
from .kinematics import kinematics
from .loops import solve
from .mechanisms import planar_3r, three_rps_ss
from .platform import frame_of_points
from .plot import draw, pyplot
from .report import supports_unicode, table, width as _width, wrap_terms

__all__ = ["DEFAULTS", "DEFAULT_PICTURE", "RPS", "report", "run", "write_picture"]

#: The demo's default numeric inputs (lengths in m, angles in degrees, rates in rad/s, rad/s²).
DEFAULTS = {
    "lengths": (1.0, 0.8, 0.5),
    "theta_deg": (30.0, 45.0, -20.0),
    "theta_dot": (0.5, -0.3, 0.8),
    "theta_ddot": (0.1, 0.2, -0.1),
}

#: Where ``linkwork demo`` writes its picture unless told otherwise (relative: the current directory).
DEFAULT_PICTURE = "linkwork-demo.png"

#: The lecture's 3-RPS example: circumradii (m), leg lengths (m), leg rates (m/s), the slide's
#: starting guess for θ (rad), and the slide's printed position figures.
RPS = {
    "a": 0.7, "b": 1.0,
    "l": (1.2, 1.0, 0.8),
    "l_dot": (0.12, 0.10, 0.08),
    "guess": (1.2, 1.3, 0.2),
    "slide": {"theta": (1.235, 1.348, 0.217), "centroid": (0.0352, 0.1617, 0.7601),
              "x": (0.814, -0.231, 0.533), "z": (-0.533, -0.662, 0.527)},
}

_SUP = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
_WIDTH = 100          # wrap long expressions at about this many columns


def _label(sym: str, frame: int, body: int, unicode: bool) -> str:
    """ᶠsymᵦ (the lecture's left superscript = frame the vector is expressed in)."""
    if unicode:
        glyph = {"w": "ω", "V": "V", "wdot": "ω\u0307", "Vdot": "V\u0307", "O": "O"}[sym]
        return str(frame).translate(_SUP) + glyph + str(body).translate(_SUB)
    return f"^{frame}{sym}_{body}"



def _wrap(s: str, indent: int, width: int = _WIDTH) -> list[str]:
    return wrap_terms(s, indent, width)


def _vector_lines(label: str, vec, unicode: bool) -> list[str]:
    """``  label = (x, y, z)`` on one line, or one component a line when long."""
    from . import symbolic                 # SymPy: imported when the demo runs, not by `linkwork --help`
    head = f"  {label} = "
    one = symbolic.to_text(vec, unicode)
    if _width(head + one) <= _WIDTH:
        return [head + one]
    pad = " " * _width(head)
    comps = [symbolic.to_text(c, unicode) for c in vec]
    out = []
    for k, (name, c) in enumerate(zip("xyz", comps)):
        first = f"{head if k == 0 else pad}{name}: "
        wrapped = _wrap(c, _width(first) + 2)
        out.append(first + wrapped[0])
        out += [" " * (_width(first) + 2) + w for w in wrapped[1:]]
    return out


def _symbolic_lines(unicode: bool) -> list[str]:
    from . import symbolic
    model = planar_3r()
    q, qd, qdd = symbolic.joint_symbols(model)
    kin = kinematics(model, q, qd, qdd)

    def c(x):
        return symbolic.compact(x, q)

    th = "θ" if unicode else "theta"
    lines = [
        "Symbolic (the slides' results, from the library's recursion run on SymPy symbols)",
        (f"  l₁, l₂, l₃ link lengths; θᵢ, θ̇ᵢ, θ̈ᵢ joint angles, rates, accelerations;\n"
         f"  sᵢⱼ = sin(θᵢ+θⱼ), cᵢⱼₖ = cos(θᵢ+θⱼ+θₖ), …; ⁱXᵢ = vector of frame {{i}} expressed in {{i}}\n"
         f"  (ω = angular velocity, V = velocity of the frame's origin, ω̇, V̇ = their time derivatives)")
        if unicode else
        ("  l1, l2, l3 link lengths; thetaI, thetadotI, thetaddotI joint angles, rates, accelerations;\n"
         "  s12 = sin(theta1+theta2), c123 = cos(theta1+theta2+theta3), ...; ^iX_i = vector of frame {i}"
         " expressed in {i}\n  (w = angular velocity, V = velocity of the frame's origin, dot = time derivative)"),
    ]
    for i in (1, 2, 3):
        lines.append(f"Link {i}, frame {{{i}}} ({th}{i} about z{i - 1}):" if not unicode
                     else f"Link {i}, frame {{{i}}} (θ{str(i).translate(_SUB)} about z{str(i - 1).translate(_SUB)}):")
        for sym, arr in (("w", kin.w_WB_B), ("V", kin.v_WB_B), ("wdot", kin.alpha_WB_B), ("Vdot", kin.a_WB_B)):
            lines += _vector_lines(_label(sym, i, i, unicode), c(arr[i]), unicode)
    tool = model.body_index("tool")
    lines.append(f"Tool frame {{{tool}}} (l3 along x3 from O3), in its own frame:" if not unicode
                 else f"Tool frame {{{tool}}} (l₃ along x₃ from O₃), in its own frame:")
    for sym, arr in (("w", kin.w_WB_B), ("V", kin.v_WB_B), ("wdot", kin.alpha_WB_B), ("Vdot", kin.a_WB_B)):
        lines += _vector_lines(_label(sym, tool, tool, unicode), c(arr[tool]), unicode)
    lines.append(f"Tool frame {{{tool}}} in the ground frame {{0}}:")
    for sym, arr in (("O", kin.p_WB), ("w", kin.w_WB_W), ("V", kin.v_WB_W), ("wdot", kin.alpha_WB_W),
                     ("Vdot", kin.a_WB_W)):
        lines += _vector_lines(_label(sym, 0, tool, unicode), c(arr[tool]), unicode)
    return [s for line in lines for s in line.split("\n")]


def _triple(x, what: str) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in x)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be 3 numbers, got {x!r}") from None
    if len(vals) != 3:
        raise InputError(f"{what} must be 3 numbers (one per joint of the planar 3R), got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"{what} must be finite numbers, got {list(vals)}")
    return vals


def _fmt(v: float) -> str:
    return f"{v + 0.0:.6f}"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    cols = list(zip(header, *rows))
    widths = [max(_width(s) for s in col) for col in cols]

    def line(cells):
        out = []
        for k, (s, w) in enumerate(zip(cells, widths)):
            pad = " " * (w - _width(s))
            out.append(s + pad if k == 0 else pad + s)
        return "  ".join(out).rstrip()

    return [line(header)] + [line(r) for r in rows]


def _numeric_lines(lengths, theta_deg, theta_dot, theta_ddot, unicode: bool) -> list[str]:
    lengths = _triple(lengths, "lengths")
    theta_deg = _triple(theta_deg, "theta")
    theta_dot = _triple(theta_dot, "theta_dot")
    theta_ddot = _triple(theta_ddot, "theta_ddot")
    if min(lengths) <= 0:
        raise InputError(f"link lengths must be positive, got {list(lengths)}")
    model = planar_3r(*lengths)
    q = np.radians(theta_deg)
    kin = kinematics(model, q, np.array(theta_dot), np.array(theta_ddot))

    def tup(v):
        return "(" + ", ".join(f"{x:g}" for x in v) + ")"

    if unicode:
        m_s2, rad_s2, deg, th, w, wd = "m/s²", "rad/s²", "°", "θ", "ω", "ω̇"
    else:
        m_s2, rad_s2, deg, th, w, wd = "m/s^2", "rad/s^2", " deg", "theta", "w", "wdot"
    inputs = [
        "Numbers (the same recursion on floats) for",
        f"  l = {tup(lengths)} m,  {th} = {tup(theta_deg)}{deg},",
        f"  {th}{'̇' if unicode else '_dot'} = {tup(theta_dot)} rad/s,  "
        f"{th}{'̈' if unicode else '_ddot'} = {tup(theta_ddot)} {rad_s2}",
    ]
    names = model.names[1:]
    pW, vW, aW = kin.p_WB[1:], kin.v_WB_W[1:], kin.a_WB_W[1:]
    wW, alW = kin.w_WB_W[1:], kin.alpha_WB_W[1:]
    vB, aB = kin.v_WB_B[1:], kin.a_WB_B[1:]
    rows = [[n, _fmt(p[0]), _fmt(p[1]), _fmt(v[0]), _fmt(v[1]), _fmt(a[0]), _fmt(a[1]), _fmt(om[2]), _fmt(al[2])]
            for n, p, v, a, om, al in zip(names, pW, vW, aW, wW, alW)]
    ground = _table(["body", "x [m]", "y [m]", "vx [m/s]", "vy [m/s]", f"ax [{m_s2}]", f"ay [{m_s2}]",
                     f"{w}z [rad/s]", f"{wd}z [{rad_s2}]"], rows)
    rows_b = [[n, f"{{{k}}}", _fmt(v[0]), _fmt(v[1]), _fmt(a[0]), _fmt(a[1])]
              for k, (n, v, a) in enumerate(zip(names, vB, aB), start=1)]
    own = _table(["body", "frame", "vx [m/s]", "vy [m/s]", f"ax [{m_s2}]", f"ay [{m_s2}]"], rows_b)
    rest = max(np.abs(x[:, 2]).max() for x in (pW, vW, aW, vB, aB))
    rest = max(rest, max(np.abs(x[:, :2]).max() for x in (wW, alW)))
    zero_note = ("  (z components of positions, velocities and accelerations, and x, y components of "
                 f"{w} and {wd}, are all 0" + (")" if rest < 1e-12 else f" to within {rest:.1e})"))
    return inputs + [
        "",
        "Origin of each frame in the ground frame {0}: position, velocity, acceleration, angular velocity "
        "and acceleration",
        *["  " + s for s in ground],
        "",
        f"Velocity and acceleration of each origin expressed in the body's own frame ({'ⁱVᵢ, ⁱV̇ᵢ' if unicode else '^iV_i, ^iVdot_i'})",
        *["  " + s for s in own],
        zero_note,
    ]


def report(lengths=DEFAULTS["lengths"], theta_deg=DEFAULTS["theta_deg"], theta_dot=DEFAULTS["theta_dot"],
           theta_ddot=DEFAULTS["theta_ddot"], unicode: bool = True, numeric_only: bool = False) -> str:
    """The demo's text: symbolic results in the slides' notation, then numeric tables.

    ``lengths`` (m), ``theta_deg`` (degrees), ``theta_dot`` (rad/s), ``theta_ddot``
    (rad/s²): three numbers each.  ``unicode=False`` gives plain ASCII.
    """
    head = "linkwork demo: the lecture's planar 3R arm (lecture 8, slides 55:20" + \
           ("–" if unicode else "-") + "1:05:53)"
    numeric = _numeric_lines(lengths, theta_deg, theta_dot, theta_ddot, unicode)   # validate inputs first
    lines = [head, ""]
    if not numeric_only:
        lines += _symbolic_lines(unicode) + [""]
    lines += numeric
    lines += [""] + _rps_lines(unicode)
    return "\n".join(lines) + "\n"


def run(out=None, *, unicode: bool | None = None, picture: str | None = DEFAULT_PICTURE, **inputs) -> int:
    """Write :func:`report` to ``out`` (default stdout); Unicode if the stream can encode it.
    Then write the picture of both mechanisms to ``picture`` (None: no picture) and say where."""
    out = sys.stdout if out is None else out
    if unicode is None:
        unicode = supports_unicode(out)
    if picture:
        _check_picture_path(picture)
    out.write(report(unicode=unicode, **inputs))
    out.flush()
    if picture:
        try:
            path = write_picture(picture, **{k: v for k, v in inputs.items() if k != "numeric_only"})
        except ImportError as e:          # matplotlib is the optional 'plot' extra
            out.write(f"\nNo picture: {e}\n")
        else:
            out.write(f"\nPicture of the planar 3R and the 3-RPS written to {os.path.abspath(path)}\n")
        out.flush()
    return 0


# ----------------------------------------------------------------------------- the 3-RPS
def _rps():
    """The 3-RPS (SS-pair form) solved in the slide's assembly mode, with its velocity level."""
    m = three_rps_ss(RPS["a"], RPS["b"])
    sol = solve(m, {f"l{i}": v for i, v in enumerate(RPS["l"], 1)},
                {f"theta{i}": v for i, v in enumerate(RPS["guess"], 1)})
    mot = sol.motion({f"l{i}": v for i, v in enumerate(RPS["l_dot"], 1)})
    return m, sol, mot


def _rps_lines(unicode: bool) -> list[str]:
    m, sol, mot = _rps()
    f = frame_of_points(mot.kinematics, *m.point_frames["platform"])
    theta = [float(sol.q[f"theta{i}"]) for i in (1, 2, 3)]
    theta_dot = [float(mot.qd[f"theta{i}"]) for i in (1, 2, 3)]
    R, p = np.asarray(f.R, float), np.asarray(f.p, float)
    sl = RPS["slide"]
    if unicode:
        th, thd, ld, w, sq = "θ", "θ̇", "l̇", "ω", "ᵀ"
    else:
        th, thd, ld, w, sq = "theta", "theta_dot", "l_dot", "w", "^T"

    def tup(v):
        return "(" + ", ".join(f"{x:g}" for x in v) + ")"

    rows = [[f"{th}{i} [rad]", _fmt(theta[i - 1]), f"{sl['theta'][i - 1]:g}"] for i in (1, 2, 3)]
    rows += [[f"centroid {c} [m]", _fmt(p[k]), f"{sl['centroid'][k]:g}"] for k, c in enumerate("xyz")]
    rows += [[f"R[{c}, x] (platform x axis)", _fmt(R[k, 0]), f"{sl['x'][k]:g}"] for k, c in enumerate("xyz")]
    rows += [[f"R[{c}, z] (platform normal)", _fmt(R[k, 2]), f"{sl['z'][k]:g}"] for k, c in enumerate("xyz")]
    rot = table(["", "x axis", "y axis", "z axis"], [[f"  {c}"] + [_fmt(R[k, j]) for j in range(3)]
                                                       for k, c in enumerate("xyz")])
    vel = [[f"{thd}{i} [rad/s]", _fmt(theta_dot[i - 1])] for i in (1, 2, 3)]
    vel += [[f"centroid v{c} [m/s]", _fmt(f.v_WF_W[k])] for k, c in enumerate("xyz")]
    vel += [[f"{w}{c} space [rad/s]", _fmt(f.w_WF_W[k])] for k, c in enumerate("xyz")]
    vel += [[f"{w}{c} body [rad/s]", _fmt(f.w_WF_F[k])] for k, c in enumerate("xyz")]
    return [
        f"The lecture's 3-RPS: a = {RPS['a']:g} m, b = {RPS['b']:g} m, l = {tup(RPS['l'])} m "
        f"(solved from {th} {'≈' if unicode else '~'} {tup(RPS['guess'])} rad, the slide's start)",
        f"  passive angles {th}, platform frame (origin at the centroid of S1, S2, S3, x toward S1,",
        f"  z = (S2 - S1) x (S3 - S1)); the slide's figures are rounded or truncated (its centroid from its {th})",
        *["  " + s for s in table(["quantity", "linkwork", "slide"], rows)],
        "",
        f"  platform rotation matrix R (columns: its x, y, z axes in the ground frame)",
        *["  " + s for s in rot],
        "",
        f"Velocity level for {ld} = {tup(RPS['l_dot'])} m/s: passive rates, centroid velocity, angular velocity",
        f"  (space: vee(R{'̇' if unicode else 'dot'} R{sq}); body: vee(R{sq} R{'̇' if unicode else 'dot'}))",
        *["  " + s for s in table(["quantity", "linkwork"], vel)],
        f"  Note: these are the library's values; they satisfy {'Φ' if unicode else 'Phi'}_q q{'̇' if unicode else 'dot'} = 0 "
        "and agree with finite differences.",
        f"  The slide's printed velocity figures do not follow from its inputs (its {thd} is its {th} divided",
        f"  by 10, its centroid velocity is 10{'×' if unicode else 'x'} this one, for {ld} = l): see docs/closed-loops.md.",
    ]


def _check_picture_path(path) -> None:
    p = Path(path)
    if p.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise InputError(f"--picture {str(path)!r}: the file name must end in .png, .svg or .pdf")
    if not p.parent.is_dir():
        raise InputError(f"--picture {str(path)!r}: the folder {str(p.parent)!r} does not exist")


def write_picture(path, lengths=DEFAULTS["lengths"], theta_deg=DEFAULTS["theta_deg"], **_ignored) -> str:
    """Draw the planar 3R (at ``theta_deg``) and the 3-RPS (the slide's mode; dashed: the SS pairs) side by
    side and write the picture to ``path`` (.png, .svg, .pdf).  Returns ``path``."""
    _check_picture_path(path)
    lengths = _triple(lengths, "lengths")
    arm = planar_3r(*lengths)
    kin_arm = kinematics(arm, np.radians(_triple(theta_deg, "theta")))
    m, sol, _ = _rps()
    kin_rps = sol.kinematics
    plt = pyplot()
    fig = plt.figure(figsize=(11, 5.5))
    ax1 = fig.add_subplot(1, 2, 1)                       # planar: drawn in its plane (x, y)
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    draw(kin_arm, ax=ax1, frames=True, title="planar 3R")
    draw(kin_rps, ax=ax2, loops=m, frames=False, title="3-RPS, l = (1.2, 1.0, 0.8) m (dashed: platform sides)")
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return str(path)
