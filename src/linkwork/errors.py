"""The library's own exception types.

Every error that a caller can cause (bad shapes, NaN input, an impossible model)
is raised as a subclass of :class:`LinkworkError`, with a message that names the
argument or model element at fault.
"""

from __future__ import annotations

__all__ = ["LinkworkError", "ModelError", "InputError", "ConvergenceError", "SingularityError", "WorkerLostError",
           "LinkworkWarning", "NonFiniteWarning"]


class LinkworkError(Exception):
    """Base class of every error raised by linkwork."""


class ModelError(LinkworkError, ValueError):
    """The model (bodies, joints, axes, placements, DH table) is malformed."""


class InputError(LinkworkError, ValueError):
    """A call's input (q, q̇, q̈, a body or point name) has the wrong shape, type or value."""


class ConvergenceError(LinkworkError, RuntimeError):
    """An iterative solver did not converge; the message carries the residual reached."""


class SingularityError(LinkworkError, RuntimeError):
    """A configuration is singular for the requested operation."""


class WorkerLostError(LinkworkError, RuntimeError):
    """The workers running a computation (a sweep's Dask workers) were lost; the message says what was kept."""


class LinkworkWarning(UserWarning):
    """Base class of linkwork's own warnings (those not about closed loops: see linkwork.loops.LoopWarning)."""


class NonFiniteWarning(LinkworkWarning, RuntimeWarning):
    """Results overflowed the float range although every input was finite; those entries are NaN."""
