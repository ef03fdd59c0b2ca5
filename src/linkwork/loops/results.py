"""The results of the closed-loop code: data, with one-line accessors into the modules that compute.

* :class:`LoopSolution` — solved positions (batched), residual, iterations, convergence;
* :class:`~linkwork.loops.motion.LoopMotion` — the rates and every body's motion
  (:func:`~linkwork.loops.motion.motion`);
* :class:`~linkwork.loops.singularities.SingularityReport` — direct / inverse singularity
  per sample (:func:`~linkwork.loops.singularities.classify_singularity`).

A frame of a result (a body, a named point, a point frame) comes out as the one
frame-motion type :class:`~linkwork.framemotion.FrameMotion`.

>>> import numpy as np
>>> from linkwork.loops import solve
>>> from linkwork.mechanisms.parallel import four_bar
>>> sol = solve(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": np.array([0.5, 1.0])})
>>> sol.batch_shape, sol.frame("C").p_WF.shape, sol[1].q["theta2"].item()
((2,), (2, 3), 1.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..framemotion import FrameMotion
from ..kinematics import Kinematics
from .loopmodel import LoopModel
from .motion import LoopMotion, motion
from .singularities import SingularityReport, classify_singularity

__all__ = ["LoopSolution", "LoopMotion", "SingularityReport"]


@dataclass(frozen=True, eq=False)
class LoopSolution:
    """Solved positions of a closed-loop mechanism, batched over ``...``.

    ``q_tree`` (..., nq): tree coordinates (``model.q_names``); ``q`` maps every
    joint name to its value (composite joints: (..., k); cut joints: computed from
    the relative pose of their frames) and every driven distance to its length;
    ``residual`` |Φ|∞, ``iterations`` and ``converged`` per sample; ``kinematics``
    the poses of every tree body; ``stopped_at`` (from :func:`~linkwork.loops.follow`)
    the step where a followed path stopped, or None.
    """

    model: LoopModel
    q_tree: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    stopped_at: int | None = None

    @property
    def batch_shape(self):
        return self.q_tree.shape[:-1]

    @property
    def kinematics(self) -> Kinematics:
        """The poses of every tree body (the compiled engine when it applies)."""
        return self.model.tree_kinematics(self.q_tree)

    @property
    def q(self) -> dict:
        """Joint name -> value (cut joints from their frames' relative pose), driven distance -> length."""
        return self.model.joint_values(self.q_tree)

    def frame(self, name: str) -> FrameMotion:
        """The pose (R_WF, p_WF) of a body, a named point (R_WF = R_WB R_BF; R_BF = I unless the point
        was given an orientation) or a point frame, as a :class:`~linkwork.framemotion.FrameMotion`."""
        return self.model.frame_motion(self.kinematics, name)

    def pose(self, name: str):
        """(R_WF (..., 3, 3), p_WF (..., 3)) of :meth:`frame` — the shorthand for ``frame(name).R_WF, .p_WF``."""
        f = self.frame(name)
        return f.R_WF, f.p_WF

    def point(self, name: str):
        """Position p_WF (..., 3) in W of a named point or body origin — ``frame(name).p_WF``."""
        return self.frame(name).p_WF

    def singularity(self, tol: float = 1e-8) -> SingularityReport:
        """:func:`~linkwork.loops.classify_singularity` of the solved configurations."""
        return classify_singularity(self.model, self.q_tree, tol)

    def motion(self, qd, qdd=None) -> LoopMotion:
        """Velocities (and accelerations) for actuated rates ``qd`` (mapping), see :func:`~linkwork.loops.motion`."""
        return motion(self, qd, qdd)

    def __getitem__(self, idx) -> "LoopSolution":
        idx = idx if isinstance(idx, tuple) else (idx,)
        return LoopSolution(self.model, self.q_tree[idx], self.residual[idx], self.iterations[idx],
                            self.converged[idx])
