"""Notebook display hooks: how models, mechanisms and results show themselves in Jupyter.

The top floor of the library: it is the only place that ties the data types of
the lower floors to the picture and formula modules (:mod:`linkwork.plot`,
:mod:`linkwork.symbolic`).  :func:`install` (called by ``import linkwork``)
attaches Jupyter's rich-display methods to the classes:

* ``Model._repr_png_`` — a numeric model drawn at q = 0 (symbolic models: no picture);
* ``Mechanism._repr_png_`` — a mechanism assembled at its home values, cut joints drawn;
* ``Kinematics._repr_latex_`` — a symbolic, unbatched result as one LaTeX line per body and quantity.

>>> import linkwork as lw
>>> lw.mechanisms.planar_3r(1.0, 1.0, 1.0)._repr_png_()[:4]
b'\\x89PNG'
"""

from __future__ import annotations

import io

import numpy as np

from .errors import LinkworkError
from .kinematics import Kinematics, kinematics
from .loops import Mechanism, solve
from .model import Model
from .plot import draw, save
from .symbolic import latex

__all__ = ["model_png", "mechanism_png", "kinematics_latex", "install"]


def _png(fig) -> bytes:
    buf = io.BytesIO()
    save(fig, buf)
    return buf.getvalue()


def model_png(model: Model) -> bytes | None:
    """A numeric model drawn at q = 0, as PNG bytes (None for a symbolic model)."""
    if model.is_symbolic:
        return None
    return _png(draw(kinematics(model, np.zeros(model.nq))))


def mechanism_png(mech: Mechanism) -> bytes | None:
    """The mechanism assembled at its home guess, drawn with its cut joints, as PNG bytes
    (None if the home does not give every actuated value or does not assemble)."""
    actuated = mech.actuated
    if any(not isinstance(mech.home.get(a), (int, float)) for a in actuated):
        return None
    try:
        sol = solve(mech, {a: float(mech.home[a]) for a in actuated})
    except LinkworkError:
        return None
    return _png(draw(sol.kinematics, loops=mech, title=mech.name))


_LATEX_FIELDS = (("p_WB", "{}^{0}O_{%d}"), ("w_WB_B", "{}^{%d}\\omega_{%d}"), ("v_WB_B", "{}^{%d}V_{%d}"),
                 ("alpha_WB_B", "{}^{%d}\\dot\\omega_{%d}"), ("a_WB_B", "{}^{%d}\\dot V_{%d}"))


def kinematics_latex(kin: Kinematics) -> str | None:
    """A symbolic, unbatched result as LaTeX: one aligned line per body and quantity (None otherwise)."""
    if kin.R_WB.dtype != object or kin.batch_shape:
        return None
    rows = []
    for i in range(1, kin.model.n_bodies):
        for f, sym in _LATEX_FIELDS:
            x = getattr(kin, f)
            if x is None:
                continue
            lhs = sym % ((i,) if f == "p_WB" else (i, i))
            rows.append(f"{lhs} &= {latex(x[i])} && \\text{{{kin.model.names[i]}}}")
    return "$$\\begin{aligned}" + " \\\\ ".join(rows) + "\\end{aligned}$$"


def install() -> None:
    """Attach the display hooks to the classes (idempotent)."""
    Model._repr_png_ = model_png
    Mechanism._repr_png_ = mechanism_png
    Kinematics._repr_latex_ = kinematics_latex
