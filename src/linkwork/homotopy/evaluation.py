"""Polynomial systems evaluated by the compiled kernel: :func:`system_eval` is ``PolySystem.evaluate``
(and :func:`~linkwork.homotopy.tracker.projective_eval`) on :mod:`linkwork.homotopy.compiled`'s evaluation
kernel — the end-point refinement, the residuals, the singularity test and the α-test of a batch of
solutions, where the NumPy evaluation was half of a Stewart–Gough solve.

>>> import numpy as np
>>> from linkwork.homotopy.system import PolySystem
>>> F = PolySystem(np.array([[2, 0], [0, 1], [0, 0]]), np.array([[1.0, 0, -4.0], [0, 1.0, -1.0]]))  # x² − 4, y − 1
>>> f, J = system_eval(F, np.array([[2.0, 1.0]]))
>>> float(np.abs(f).max()), J[0].real.tolist()
(0.0, [[4.0, 0.0], [0.0, 1.0]])
"""

from __future__ import annotations

import weakref

import numpy as np

from ..errors import InputError
from .compiled import total_degree_homotopy
from .tracker import projective_eval

__all__ = ["system_eval", "system_newton", "system_homotopy", "system_degrees", "use_homotopy"]

_SYSTEMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def system_eval(F, x, group=None, jacobian: bool = True, projective: bool = False):
    """``F.evaluate(x, group, jacobian)`` of a :class:`~linkwork.homotopy.system.PolySystem` by the compiled
    evaluation kernel (the same values to rounding, ≈ 10–30× faster on large batches): F at t = 0 of its
    total-degree homotopy, at X = (1, x), so F = H[:, :m] and DF = H_X[:, :m, 1:].  ``projective``: x are
    projective points X (N, n + 1) and the result is (F^h, ∂F^h/∂X) on F's degrees, as
    :func:`~linkwork.homotopy.tracker.projective_eval`.  A system that is not square goes to NumPy (its
    ``evaluate``; projective: ``projective_eval``).  The kernel data is kept per system object (weakly)."""
    x = np.asarray(x, dtype=complex)
    n, m = F.n_vars, F.n_eqs
    g = np.zeros(len(x), np.int64) if group is None else np.asarray(group, np.int64)
    if m != n:
        return projective_eval(F, x, g) if projective else F.evaluate(x, g, jacobian)
    hom = system_homotopy(F)
    X = x if projective else np.concatenate([np.ones((len(x), 1), complex), x], 1)
    H, HX, _ = hom.evaluate(X, np.zeros(len(X)), g)
    if projective:
        return H[:, :m], HX[:, :m]
    return H[:, :m], (HX[:, :m, 1:] if jacobian else None)


def system_degrees(F) -> np.ndarray:
    """The degrees (n,) ``system_eval(F, X, projective=True)`` homogenises a square ``F`` with: those of the
    homotopy :func:`system_homotopy` evaluates it on (F's own, or the tracking degrees :func:`use_homotopy`
    set); F's degrees for a system that is not square."""
    if F.n_vars != F.n_eqs:
        return np.asarray(F.degrees)
    return np.asarray(system_homotopy(F).degrees)


def system_homotopy(F):
    """A homotopy whose t = 0 is the square ``F`` (kept per system object, weakly): the one
    :func:`use_homotopy` gave, else F's total-degree homotopy."""
    hom = _SYSTEMS.get(F)
    if hom is None:
        hom = _SYSTEMS[F] = total_degree_homotopy(F, 1.0, np.ones(F.n_vars + 1))
    return hom


def use_homotopy(F, hom) -> None:
    """Evaluate ``F`` (its coefficient set b = group b of ``hom``) at t = 0 of ``hom`` from now on: the homotopy
    its paths were tracked on, whose H(·, 0) is [F^h; a · X − 1] to rounding — one structure (and, for large
    batches, one generated function) for tracking and summary."""
    if hom.exponents.shape[1] != F.n_vars or F.n_vars != F.n_eqs or len(hom.Pu) != F.n_groups:
        raise InputError(f"use_homotopy: a homotopy in {hom.exponents.shape[1]} unknowns with {len(hom.Pu)} groups "
                         f"for a system of {F.n_eqs} equations in {F.n_vars} with {F.n_groups} sets")
    _SYSTEMS[F] = hom


def system_newton(F, x, group=None, iters: int = 8):
    """x (N, n) after at most ``iters`` Newton steps on a square ``F``, each point stopping once its step is at
    the rounding level (‖Δx‖ ≤ 1e-14 (1 + ‖x‖)) — by the compiled kernel
    (:func:`~linkwork.homotopy.newton.newton_compiled`, affine, on :func:`system_homotopy`); None when F is not
    square (the caller then takes NumPy's loop).

    >>> from linkwork.homotopy.system import PolySystem
    >>> F = PolySystem(np.array([[2, 0], [0, 1], [0, 0]]), np.array([[1.0, 0, -4.0], [0, 1.0, -1.0]]))
    >>> np.round(system_newton(F, np.array([[1.5, 0.0]])).real, 12).tolist()
    [[2.0, 1.0]]
    """
    from .newton import newton_compiled
    x = np.asarray(x, dtype=complex)
    if F.n_vars != F.n_eqs:
        return None
    g = np.zeros(len(x), np.int64) if group is None else np.asarray(group, np.int64)
    X = np.concatenate([np.ones((len(x), 1), complex), x], 1)
    return newton_compiled(system_homotopy(F), X, g, affine=True, iters=iters)[0][:, 1:]
