"""The loop-closure equations of a mechanism as functions: Φ(q), Φ_q(q), b(q, q̇), and Φ in SymPy.

These take a :class:`~linkwork.loops.Mechanism` (compiled with its declared actuated set),
its frozen description, or a compiled :class:`~linkwork.loops.loopmodel.LoopModel`, and tree
coordinates q (..., nq) in ``q_names`` order — numbers, complex numbers (complex step) or
SymPy expressions, all through the same closure code (:mod:`linkwork.loops.closure`).

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import slider_crank
>>> m = slider_crank(1.0, 3.0)
>>> Phi, q = constraint_equations(m)
>>> len(Phi), [str(x) for x in q]
(5, ['theta', 'phi', 's'])
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from .. import backend as bk
from ..errors import InputError
from .loopmodel import LoopModel
from .mechanism import Mechanism, MechanismSpec

__all__ = ["as_loop_model", "constraints", "constraint_jacobian", "constraint_bias", "constraint_equations"]


def as_loop_model(mech, actuated=None) -> LoopModel:
    """A LoopModel as it is, or a Mechanism / MechanismSpec compiled (for ``actuated``, default declared).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = as_loop_model(four_bar(4.0, 1.0, 3.0, 3.5))
    >>> as_loop_model(lm) is lm, lm.actuated_names
    (True, ('theta2',))
    """
    if isinstance(mech, LoopModel):
        return mech
    if isinstance(mech, (Mechanism, MechanismSpec)):
        return mech.compile(actuated)
    raise InputError(f"expected a Mechanism, got {type(mech).__name__}")


def constraints(mechanism, q):
    """Φ(q) (..., m) for tree coordinates q (..., nq) (numbers or SymPy expressions).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> constraints(four_bar(4.0, 1.0, 3.0, 3.5), np.zeros(3)).round(12)[:3] + 0.0   # open at q = 0
    array([3.5, 0. , 0. ])
    """
    return as_loop_model(mechanism).phi(q)


def constraint_jacobian(mechanism, q):
    """Φ_q(q) (..., m, nq): the product rule on the engine's frame Jacobians (closure's (C1)).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> constraint_jacobian(four_bar(4.0, 1.0, 3.0, 3.5), np.zeros(3)).shape
    (5, 3)
    """
    return as_loop_model(mechanism).phi_q(q)


def constraint_bias(mechanism, q, qd):
    """b(q, q̇) (..., m): Φ̈ = Φ_q q̈ + b.

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> constraint_bias(four_bar(4.0, 1.0, 3.0, 3.5), np.zeros(3), np.zeros(3)).round(12) + 0.0   # at rest
    array([0., 0., 0., 0., 0.])
    """
    return as_loop_model(mechanism).bias(q, qd)


def constraint_equations(mechanism, symbols: Mapping | None = None):
    """The loop equations Φ as SymPy expressions from the same code path.

    Returns ``(Phi, q)``: an object array (m,) and the SymPy symbols used for the
    tree coordinates (by default a Symbol named after each coordinate; ``symbols``
    may map coordinate names to other symbols or expressions).

    >>> from linkwork.mechanisms.parallel import slider_crank
    >>> Phi, q = constraint_equations(slider_crank(1.0, 3.0))
    >>> sorted(str(s) for s in Phi[0].free_symbols)
    ['phi', 's', 'theta']
    """
    import sympy as sp

    lm = as_loop_model(mechanism)
    q = [symbols.get(n, sp.Symbol(n)) if symbols else sp.Symbol(n) for n in lm.q_names]
    qv = bk.asarray(np.array(q, dtype=object), symbolic=True)
    return lm.phi(qv), qv
