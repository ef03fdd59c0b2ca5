"""Polynomial homotopy continuation: all isolated solutions of a small square polynomial system.

:mod:`~linkwork.homotopy.system` (polynomials in monomial form, batched F and Jacobian),
:mod:`~linkwork.homotopy.tracker` (total-degree start system, gamma trick, predictor–corrector
path tracking), :mod:`~linkwork.homotopy.certify` (Smale's α-test),
:mod:`~linkwork.homotopy.solve` (the driver and its :class:`HomotopyResult` with the counts),
:mod:`~linkwork.homotopy.parameter` (parameter homotopy from a generic start set, cached on disk),
:mod:`~linkwork.homotopy.atoms` (coefficients C(p) as polynomials in cos/sin of angles and in lengths),
:mod:`~linkwork.homotopy.compiled` (the Numba path-tracking kernel both homotopies run on).
Generic: nothing here knows about mechanisms (:mod:`linkwork.loops.polynomial` makes the systems).
See docs/homotopy.md.
"""

from .atoms import AtomForm, atom_form
from .certify import alpha_test
from .compiled import AtomHomotopy, track_compiled
from .parameter import ParameterFamily, StartSet, build_start_set, cached_start_set, track_parameters
from .solve import HomotopyResult, solve_polynomials
from .system import PolySystem, monomial_form, monomials
from .tracker import TrackResult, start_solutions, track_paths

__all__ = ["PolySystem", "monomial_form", "monomials", "TrackResult", "start_solutions", "track_paths",
           "alpha_test", "HomotopyResult", "solve_polynomials", "ParameterFamily", "StartSet", "build_start_set",
           "cached_start_set", "track_parameters", "AtomForm", "AtomHomotopy", "atom_form", "track_compiled"]
