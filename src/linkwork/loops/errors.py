"""The warnings and exceptions of the closed-loop code.

>>> issubclass(NoAssemblyError, ConvergenceError), issubclass(SingularityWarning, LoopWarning)
(True, True)
"""

from __future__ import annotations

from ..errors import ConvergenceError, ModelError

__all__ = ["LoopWarning", "SingularityWarning", "MobilityWarning", "NoAssemblyError", "refuse_helical"]


class LoopWarning(UserWarning):
    """Base class of the warnings issued by the closed-loop code."""


class SingularityWarning(LoopWarning):
    """A configuration or a followed path is at (or reaches) a singularity or branch point."""


class MobilityWarning(LoopWarning):
    """The actuated count does not match the mobility, or the mobility counts disagree."""


class NoAssemblyError(ConvergenceError):
    """The loop-closure equations have no (real) solution for the given actuated values."""


def refuse_helical(tree, what: str) -> None:
    """ModelError naming the helical ('H') joints of a loop's spanning ``tree`` (a Model), if any:
    θ and h·θ together are not polynomial in (cos θ, sin θ), so ``what`` cannot take them; likewise coupled
    (mimic) joints, m·θ + o."""
    coupled = [tree.names[i] for i in getattr(tree, "coupled", ())]
    if coupled:
        raise ModelError(f"{what} cannot take coupled (mimic) joints ({', '.join(map(repr, coupled))})")
    helical = [tree.names[i] for i in range(1, tree.n_bodies) if tree.joint_type[i] == "H"]
    if helical:
        raise ModelError(f"{what} cannot take helical joints ({', '.join(map(repr, helical))}): the closure is "
                         "not polynomial in (cos θ, sin θ, h θ)")
