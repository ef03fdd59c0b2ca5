"""The warnings and exceptions of the closed-loop code.

>>> issubclass(NoAssemblyError, ConvergenceError), issubclass(SingularityWarning, LoopWarning)
(True, True)
"""

from __future__ import annotations

from ..errors import ConvergenceError

__all__ = ["LoopWarning", "SingularityWarning", "MobilityWarning", "NoAssemblyError"]


class LoopWarning(UserWarning):
    """Base class of the warnings issued by the closed-loop code."""


class SingularityWarning(LoopWarning):
    """A configuration or a followed path is at (or reaches) a singularity or branch point."""


class MobilityWarning(LoopWarning):
    """The actuated count does not match the mobility, or the mobility counts disagree."""


class NoAssemblyError(ConvergenceError):
    """The loop-closure equations have no (real) solution for the given actuated values."""
