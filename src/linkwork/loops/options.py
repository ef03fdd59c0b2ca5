"""The solver options of the closed-loop entry points, checked once: InputError naming the bad one.

``solve``, ``assembly_modes``, ``follow``, ``solve_grid`` and the homotopy take tolerances, iteration and
start counts and seeds from the user; a NaN tolerance would make every comparison false (a converged
solve reported as failed, or the reverse), a float iteration count fails deep inside ``range``, a negative
seed inside NumPy's generator.  :func:`check_options` rejects them at the door.

>>> check_options("solve", tol=1e-12, max_iter=60)
>>> check_options("solve", tol=float("nan"))
Traceback (most recent call last):
...
linkwork.errors.InputError: solve: tol must be a finite number > 0, got nan
"""

from __future__ import annotations

import math
from numbers import Integral, Real

from ..errors import InputError

__all__ = ["check_options"]

#: options that are tolerances (finite, > 0), counts (integers ≥ 1), or seeds and counts that may be 0
POSITIVE = ("tol", "sing_tol", "jump", "near", "rate_tol")
COUNTS = ("max_iter", "n_starts")
NON_NEGATIVE = ("seed", "max_halvings")
#: the options for which None means "the default" (for the others None is an error, not a silent default)
OPTIONAL = ("jump", "n_starts")
#: the largest count: more starts or iterations than this cannot be held or run (NumPy's own limit is an error
#: about dimensions, not a MemoryError)
MAX_COUNT = 2**40


def _positive_number(v) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(float(v)) and float(v) > 0


def _integer(v, low: int) -> bool:
    return isinstance(v, Integral) and not isinstance(v, bool) and int(v) >= low


def check_options(what: str, **options) -> None:
    """InputError (naming ``what`` and the option) unless every given option is valid: tolerances
    ``tol``, ``sing_tol``, ``jump`` finite numbers > 0; ``max_iter``, ``n_starts`` integers ≥ 1;
    ``seed``, ``max_halvings`` integers ≥ 0; counts at most MAX_COUNT.  None means "the default" for the
    options in OPTIONAL and is an error for the others."""
    for name, v in options.items():
        if v is None and name in OPTIONAL:
            continue
        if name in POSITIVE and not _positive_number(v):
            raise InputError(f"{what}: {name} must be a finite number > 0, got {v!r}")
        if name in COUNTS and not _integer(v, 1):
            raise InputError(f"{what}: {name} must be an integer ≥ 1, got {v!r}")
        if name in COUNTS and int(v) > MAX_COUNT:
            raise InputError(f"{what}: {name} must be at most 2**40, got {v!r}")
        if name in NON_NEGATIVE and not _integer(v, 0):
            raise InputError(f"{what}: {name} must be an integer ≥ 0, got {v!r}")
        if name not in POSITIVE + COUNTS + NON_NEGATIVE:
            raise InputError(f"{what}: unknown option {name!r}")
