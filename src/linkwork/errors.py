"""The library's own exception types.

Every error that a caller can cause (bad shapes, NaN input, an impossible model)
is raised as a subclass of :class:`LinkworkError`, with a message that names the
argument or model element at fault.
"""

from __future__ import annotations

__all__ = ["did_you_mean", "LinkworkError", "ModelError", "InputError", "ConvergenceError", "SingularityError", "WorkerLostError",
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


def did_you_mean(name, known) -> str:
    """``"; did you mean 'x'?"`` for the closest of the names ``known`` to ``name`` (difflib ratio ≥ 0.6),
    else ``""`` — the one suggestion of every "unknown name" message.

    >>> did_you_mean("lnk6", ["link5", "link6", "tool"]), did_you_mean("zzz", ["a", "b"])
    ("; did you mean 'link6'?", '')
    """
    import difflib

    if not isinstance(name, str):
        return ""
    close = difflib.get_close_matches(name, [str(k) for k in known], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""
