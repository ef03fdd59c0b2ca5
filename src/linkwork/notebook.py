"""Reprs and notebook display: how models, mechanisms and results show themselves in a shell and in Jupyter.

The top floor of the library: it is the only place that ties the data types of
the lower floors to the picture and formula modules (:mod:`linkwork.plot`,
:mod:`linkwork.symbolic`, both imported only when a picture or a formula is asked for, so
``import linkwork`` loads neither Matplotlib nor SymPy).  :func:`install` (called by
``import linkwork``) attaches to the classes:

* one-line ``__repr__`` with names and shapes — ``Kinematics``, ``FrameMotion``, ``LoopSolution`` (and
  ``GridSolution``), ``LoopMotion``, ``IKSolution``, ``SingularityReport``, ``MobilityReport``,
  ``AssemblyModes``, ``ModesReport``;
* ``_repr_html_`` — a small table (:func:`html_table`: names, shapes, the first sample's values) for
  numeric kinematics, frame motions, loop solutions and motions and mobility reports (the sweep's
  ``SweepResult`` has its own, made with :func:`html_table`);
* ``Model._repr_png_`` — a numeric model drawn at q = 0; ``Mechanism._repr_png_`` — assembled at its home
  values, cut joints drawn.  Both return None (Jupyter then shows the next format) for a symbolic model,
  and quietly when Matplotlib is not installed;
* ``Kinematics._repr_latex_`` — a symbolic, unbatched result as one LaTeX line per body and quantity.

>>> import linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> m._repr_png_()[:4]
b'\\x89PNG'
>>> lw.kinematics(m, [[0.1, 0.2, 0.3]] * 10, [[1.0, 0.0, 0.0]] * 10)
Kinematics(5 bodies ground…tool, batch (10,), pose velocity)
"""

from __future__ import annotations

import html
import io

import numpy as np

from .errors import LinkworkError
from .framemotion import FrameMotion
from .kinematics import Kinematics, kinematics
from .loops import LoopMotion, LoopSolution, Mechanism, SingularityReport, solve
from .loops.grid import GridSolution
from .loops.ik import IKSolution
from .loops.solver import AssemblyModes, ModesReport
from .mobility import MobilityReport
from .model import Model

__all__ = ["model_png", "mechanism_png", "kinematics_latex", "install", "html_table", "shape_text",
           "matplotlib_available", "kinematics_repr", "frame_motion_repr", "loop_solution_repr",
           "loop_motion_repr", "mobility_repr", "sweep_repr", "sweep_html"]

#: results with at most this many bodies (rows) show the first sample's values in their HTML table
SMALL_ROWS = 40


def matplotlib_available() -> bool:
    """True if Matplotlib can be imported (the ``plot`` extra); displays that need it decline otherwise."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _png(fig) -> bytes:
    from .plot import save
    buf = io.BytesIO()
    save(fig, buf)
    return buf.getvalue()


def model_png(model: Model) -> bytes | None:
    """A numeric model drawn at q = 0, as PNG bytes (None for a symbolic model, or without Matplotlib)."""
    if model.is_symbolic or not matplotlib_available():
        return None
    from .plot import draw
    return _png(draw(kinematics(model, np.zeros(model.nq))))


def mechanism_png(mech: Mechanism) -> bytes | None:
    """The mechanism assembled at its home guess, drawn with its cut joints, as PNG bytes
    (None if the home does not give every actuated value or does not assemble, or without Matplotlib)."""
    actuated = mech.actuated
    if any(not isinstance(mech.home.get(a), (int, float)) for a in actuated) or not matplotlib_available():
        return None
    try:
        sol = solve(mech, {a: float(mech.home[a]) for a in actuated})
    except LinkworkError:
        return None
    from .plot import draw
    return _png(draw(sol.kinematics, loops=mech, title=mech.name))


_LATEX_FIELDS = (("p_WB", "{}^{0}O_{%d}"), ("w_WB_B", "{}^{%d}\\omega_{%d}"), ("v_WB_B", "{}^{%d}V_{%d}"),
                 ("alpha_WB_B", "{}^{%d}\\dot\\omega_{%d}"), ("a_WB_B", "{}^{%d}\\dot V_{%d}"))


def kinematics_latex(kin: Kinematics) -> str | None:
    """A symbolic, unbatched result as LaTeX: one aligned line per body and quantity (None otherwise)."""
    if kin.R_WB.dtype != object or kin.batch_shape:
        return None
    from .symbolic import latex
    rows = []
    for i in range(1, kin.model.n_bodies):
        for f, sym in _LATEX_FIELDS:
            x = getattr(kin, f)
            if x is None:
                continue
            lhs = sym % ((i,) if f == "p_WB" else (i, i))
            rows.append(f"{lhs} &= {latex(x[i])} && \\text{{{kin.model.names[i]}}}")
    return "$$\\begin{aligned}" + " \\\\ ".join(rows) + "\\end{aligned}$$"


# ---------------------------------------------------------------------------------------------------------
# one-line reprs

def shape_text(shape) -> str:
    """``(1000,)`` for a batch, ``single`` for an unbatched result."""
    shape = tuple(shape)
    return f"batch {shape}" if shape else "single"


def _motion_words(pose, velocity, acceleration) -> str:
    return " ".join(w for w, x in (("pose", pose), ("velocity", velocity), ("acceleration", acceleration))
                    if x is not None)


def _symbolic(x) -> bool:
    return isinstance(x, np.ndarray) and x.dtype == object


def _model_label(model: Model) -> str:
    """The model's name where it has one (shipped models), and its bodies: ``ur5: 7 bodies ground…tool0``."""
    name = getattr(model, "name", "") or ""
    n = model.n_bodies
    bodies = f"{n} bodies {model.names[0]}…{model.names[-1]}" if n > 1 else f"{n} body"
    return f"{name}: {bodies}" if name else bodies


def kinematics_repr(kin: Kinematics) -> str:
    """``Kinematics(ur5: 7 bodies ground…tool0, batch (1000,), pose velocity acceleration)``."""
    kind = ", symbolic" if _symbolic(kin.R_WB) else ""
    return (f"Kinematics({_model_label(kin.model)}, {shape_text(kin.batch_shape)}, "
            f"{_motion_words(kin.R_WB, kin.w_WB_B, kin.a_WB_B)}{kind})")


def frame_motion_repr(fm: FrameMotion) -> str:
    """``FrameMotion('tool0', batch (1000,), pose velocity, in world)``."""
    name = repr(fm.name) + ", " if fm.name else ""
    return (f"FrameMotion({name}{shape_text(np.shape(fm.p_WF)[:-1])}, "
            f"{_motion_words(fm.R_WF, fm.v_WF_W, fm.a_WF_W)}, in {fm.expressed_in})")


def _mechanism_name(loop_model) -> str:
    mech = getattr(loop_model, "mechanism", None)
    return getattr(mech, "name", "") or "mechanism"


def _residual_text(residual) -> str:
    r = np.asarray(residual)
    if r.size == 0 or r.dtype == object:
        return ""
    return f", max |Φ| {float(np.nanmax(np.abs(r))):.1e}"


def loop_solution_repr(sol: LoopSolution) -> str:
    """``LoopSolution(fourbar: nq 4, batch (5,), converged 5/5, max |Φ| 1.2e-15)``."""
    conv = np.asarray(sol.converged)
    stopped = "" if sol.stopped_at is None else f", stopped at {sol.stopped_at}"
    return (f"{type(sol).__name__}({_mechanism_name(sol.model)}: nq {np.shape(sol.q_tree)[-1]}, "
            f"{shape_text(sol.batch_shape)}, converged {int(conv.sum())}/{conv.size}"
            f"{_residual_text(sol.residual)}{stopped})")


def loop_motion_repr(mo: LoopMotion) -> str:
    """``LoopMotion(fourbar: nq 4, batch (5,), qd qdd, 5 bodies)``."""
    rates = "qd" if mo.qdd_tree is None else "qd qdd"
    return (f"LoopMotion({_mechanism_name(mo.solution.model)}: nq {np.shape(mo.qd_tree)[-1]}, "
            f"{shape_text(np.shape(mo.qd_tree)[:-1])}, {rates}, {mo.kinematics.model.n_bodies} bodies)")


def ik_repr(sol: IKSolution) -> str:
    """``IKSolution('tool0', batch (8,), converged 8/8, max residual 3.1e-12)``."""
    conv = np.asarray(sol.converged)
    return (f"IKSolution({sol.frame!r}, nq {np.shape(sol.q)[-1]}, {shape_text(np.shape(sol.q)[:-1])}, "
            f"converged {int(conv.sum())}/{conv.size}, max residual {float(np.max(sol.residual)):.1e})")


def singularity_repr(rep: SingularityReport) -> str:
    """``SingularityReport(batch (100,), direct 2, inverse 0)``."""
    d, i = np.asarray(rep.direct), np.asarray(rep.inverse)
    return f"SingularityReport({shape_text(d.shape)}, direct {int(d.sum())}, inverse {int(i.sum())})"


def _count(n: int, word: str) -> str:
    return f", {n} {word}{'' if n == 1 else 's'}"


def mobility_repr(rep: MobilityReport) -> str:
    """``MobilityReport(grubler 1, rank 1, 4 bodies, 4 joints, actuated 1, assembled)``."""
    return (f"MobilityReport(grubler {rep.grubler}, rank {rep.rank_mobility}, {rep.n_bodies} bodies, "
            f"{rep.n_joints} joints, actuated {rep.n_actuated}, {'assembled' if rep.assembled else 'not assembled'}"
            f"{', planar' if rep.planar else ''}{_count(len(rep.notes), 'note') if rep.notes else ''})")


def modes_report_repr(rep: ModesReport) -> str:
    """``ModesReport(homotopy: 4 modes, complete, distinct by output)``."""
    return (f"ModesReport({rep.method}: {rep.modes} modes, {'complete' if rep.complete else 'not complete'}, "
            f"distinct by {rep.distinct})")


def assembly_modes_repr(modes: AssemblyModes) -> str:
    """``AssemblyModes(4 modes, homotopy, complete)``."""
    rep = getattr(modes, "modes_report", None)
    how = "" if rep is None else f", {rep.method}, {'complete' if rep.complete else 'not complete'}"
    return f"{type(modes).__name__}({len(modes)} modes{how})"


# ---------------------------------------------------------------------------------------------------------
# HTML tables

def _cell(x) -> str:
    if isinstance(x, (float, np.floating)):
        return f"{x:.6g}"
    if isinstance(x, np.ndarray) and x.dtype != object and x.ndim == 1 and x.size <= 8:
        return "[" + ", ".join(f"{v:.4g}" for v in x) + "]"
    return str(x)


def html_table(caption: str, header, rows) -> str:
    """A small HTML table: ``caption`` above, one ``<th>`` per header name, one row per item of ``rows``
    (cells: numbers to 6 digits, vectors of up to 8 to 4); every text escaped."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(c))}</td>" for c in r) + "</tr>" for r in rows)
    return (f"<table><caption>{html.escape(caption)}</caption><thead><tr>{head}</tr></thead>"
            f"<tbody>{body}</tbody></table>")


def _first(x):
    """The first sample of a batched array (..., k) -> (k,)."""
    x = np.asarray(x)
    return x.reshape(-1, *x.shape[-1:])[0] if x.ndim > 1 else x


def kinematics_html(kin: Kinematics) -> str | None:
    """Numeric kinematics: one row per body (its name; p_WB, ω, v, α, a of the first sample), small results."""
    if _symbolic(kin.R_WB) or kin.model.n_bodies > SMALL_ROWS or np.size(kin.p_WB) == 0:
        return None
    fields = [f for f in ("p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B") if getattr(kin, f) is not None]
    arrays = {f: np.asarray(getattr(kin, f)) for f in fields}
    first = {f: a.reshape(-1, *a.shape[-2:])[0] for f, a in arrays.items()}
    rows = [[name] + [first[f][i] for f in fields] for i, name in enumerate(kin.model.names)]
    shapes = ", ".join(f"{f} {arrays[f].shape}" for f in fields)
    note = " (first sample)" if kin.batch_shape else ""
    return html_table(f"{kinematics_repr(kin)}; {shapes}{note}", ["body"] + fields, rows)


def frame_motion_html(fm: FrameMotion) -> str | None:
    """A numeric frame motion: one row per vector (shape, the first sample's value)."""
    names = ("p_WF", "w_WF_W", "v_WF_W", "alpha_WF_W", "a_WF_W")
    vals = [(n, getattr(fm, n)) for n in names if getattr(fm, n) is not None]
    if any(_symbolic(np.asarray(v)) or np.size(v) == 0 for _, v in vals):
        return None
    rows = [[n, np.shape(v), _first(v)] for n, v in vals]
    return html_table(frame_motion_repr(fm), ["field", "shape", "first sample"], rows)


def loop_solution_html(sol: LoopSolution) -> str | None:
    """A numeric loop solution: one row per tree coordinate (name, the first sample's value)."""
    q = np.asarray(sol.q_tree)
    if q.dtype == object or q.shape[-1] > SMALL_ROWS or q.size == 0:
        return None
    rows = [[name, v] for name, v in zip(sol.model.tree.q_names, _first(q))]
    rows.append(["residual |Φ|∞", float(np.asarray(sol.residual).reshape(-1)[0])])
    return html_table(loop_solution_repr(sol), ["coordinate", "value (first sample)"], rows)


def loop_motion_html(mo: LoopMotion) -> str | None:
    """Numeric loop rates: one row per tree coordinate (name, q̇ and q̈ of the first sample)."""
    qd = np.asarray(mo.qd_tree)
    if qd.dtype == object or qd.shape[-1] > SMALL_ROWS or qd.size == 0:
        return None
    qdd = None if mo.qdd_tree is None else _first(mo.qdd_tree)
    names = mo.solution.model.tree.q_names
    rows = [[n, v] + ([] if qdd is None else [qdd[k]]) for k, (n, v) in enumerate(zip(names, _first(qd)))]
    return html_table(loop_motion_repr(mo), ["coordinate", "qd"] + ([] if qdd is None else ["qdd"]), rows)


def mobility_html(rep: MobilityReport) -> str:
    """The counts of a mobility report, one row each, then its notes."""
    rows = [["Grübler–Kutzbach (λ=%d)" % rep.lam, rep.grubler], ["rank mobility n_q − rank Φ_q", rep.rank_mobility],
            ["constraint rows", rep.n_constraints], ["rank Φ_q", rep.rank], ["bodies", rep.n_bodies],
            ["joints", rep.n_joints], ["actuated", rep.n_actuated], ["assembled", rep.assembled]]
    rows += [["note", n] for n in rep.notes]
    return html_table(mobility_repr(rep), ["quantity", "value"], rows)


def sweep_repr(res) -> str:
    """``SweepResult(n 1000, 4 fields p_WB (1000, 7, 3), q (1000, 6), …, 0 failed, out_dir 'd')``: the first
    fields with their shapes, as many as fit in about 150 characters (a ``SweepResult`` of :mod:`linkwork.sweep`)."""
    tail = f", {res.n_failed} failed" + (f", out_dir {str(res.out_dir)!r}" if res.out_dir is not None else "")
    head = f"SweepResult(n {res.n}, {len(res.fields)} fields"
    shown = []
    for name, arr in res.fields.items():
        item = f"{name} {tuple(np.shape(arr))}"
        if len(head) + len(tail) + sum(len(x) + 2 for x in shown) + len(item) + 6 > 150:
            shown.append("…")
            break
        shown.append(item)
    return head + (" " + ", ".join(shown) if shown else "") + tail + ")"


def sweep_html(res) -> str:
    """A sweep's fields, one row each: name, shape, unit, description, the first sample (if small)."""
    rows = []
    for name, arr in res.fields.items():
        a = np.asarray(arr[:1]) if len(np.shape(arr)) else np.asarray(arr)
        rows.append([name, tuple(np.shape(arr)), res.units.get(name, ""), res.descriptions.get(name, ""),
                     a.reshape(-1) if 0 < a.size <= 8 else "…"])
    return html_table(sweep_repr(res), ["field", "shape", "unit", "description", "first sample"], rows)


def install() -> None:
    """Attach the reprs and display hooks to the classes (idempotent)."""
    Model._repr_png_ = model_png
    Mechanism._repr_png_ = mechanism_png
    Kinematics._repr_latex_ = kinematics_latex
    for cls, rep, htm in ((Kinematics, kinematics_repr, kinematics_html),
                          (FrameMotion, frame_motion_repr, frame_motion_html),
                          (LoopSolution, loop_solution_repr, loop_solution_html),
                          (GridSolution, loop_solution_repr, loop_solution_html),
                          (LoopMotion, loop_motion_repr, loop_motion_html),
                          (MobilityReport, mobility_repr, mobility_html),
                          (IKSolution, ik_repr, None), (SingularityReport, singularity_repr, None),
                          (ModesReport, modes_report_repr, None), (AssemblyModes, assembly_modes_repr, None)):
        cls.__repr__ = rep
        if htm is not None:
            cls._repr_html_ = htm
