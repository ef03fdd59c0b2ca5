"""Closed-loop mechanisms: a joint graph cut into a spanning tree plus loop-closure constraints.

A :class:`Mechanism` is a set of bodies joined by joints that may form loops; each
joint names its parent and child body and its frame's placement on **both**
(``xyz``/``R`` on the parent, ``child_xyz``/``child_R`` on the child).  The library
chooses a spanning tree (actuated joints first, spherical joints last, joints the
user names in ``cut=`` never) and turns every remaining *cut* joint into rows of

    Φ(q) = 0,     q = the tree's joint coordinates (..., nq)

with only the rows that the joint type constrains (:data:`linkwork.joints.JOINTS`'
``cut_rows``: spherical 3, universal 4, cylindrical 4, revolute 5, prismatic 5, fixed 6).
User constraints add rows too: ``add_distance(A, B, k)`` is the lecture's SS pair
``|S_A − S_B|² − k² = 0``, and ``add_distance(A, B, name="l1", actuated=True)`` a *driven*
one, ``|S_A − S_B|² − l1² = 0`` with the length an input (a UPS leg reduced to its
distance: a Stewart–Gough platform is then 6 unknowns and 6 rows).

Every row is a dot product of kinematic vectors (a direction on a body, or the
difference of two points), so Φ_q is the product rule on the engine's frame Jacobians
(jaxsim's J_WF1 − J_WF2 pattern) and the bias b = Φ̈ at q̈ = 0 comes from the ordinary
recursion run with q̈ = 0 — no hand-derived second-derivative terms.  Partitioning q
into actuated (a) and passive (p) coordinates:

    positions       Φ(q_a, q_p) = 0          damped Newton / Levenberg–Marquardt in q_p
    velocities      Φ_p q̇_p = −Φ_a q̇_a
    accelerations   Φ_p q̈_p = −Φ_a q̈_a − b

The package, one concept per module (lowest first): :mod:`~linkwork.loops.errors`,
:mod:`~linkwork.loops.closure` (rows, Φ, Φ_q, b on arrays), :mod:`~linkwork.loops.loopmodel`
(spanning tree, the compiled :class:`~linkwork.loops.loopmodel.LoopModel`, the engines),
:mod:`~linkwork.loops.mechanism` (the builder and its frozen description),
:mod:`~linkwork.loops.singularities`, :mod:`~linkwork.loops.motion`,
:mod:`~linkwork.loops.results`, :mod:`~linkwork.loops.solver` (Levenberg–Marquardt, solve,
assembly modes, follow, rank mobility), :mod:`~linkwork.loops.constraints`.

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import four_bar
>>> m = four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)
>>> sol = solve(m, {"theta2": np.pi / 3})
>>> bool(sol.converged), float(sol.residual) < 1e-12
(True, True)
>>> mot = sol.motion({"theta2": 1.0}, {"theta2": 0.0})
>>> float(np.abs(constraint_jacobian(m, sol.q_tree) @ mot.qd_tree).max()) < 1e-12
True
"""

from __future__ import annotations

from types import MappingProxyType

from ..joints import JOINTS
from .closure import ClosurePlan, ClosureRow, Difference, Direction, cut_rows
from .constraints import constraint_bias, constraint_equations, constraint_jacobian, constraints
from .errors import LoopWarning, MobilityWarning, NoAssemblyError, SingularityWarning
from .loopmodel import LoopModel, point_frame_motion
from .mechanism import Mechanism, MechanismJoint, MechanismSpec
from .motion import LoopMotion, motion
from .results import LoopSolution
from .singularities import SingularityReport, classify_singularity
from .continuation import follow
from .grid import GridSolution, solve_grid
from .solver import assembly_modes, levenberg_marquardt, resolve_actuated, solve

__all__ = [
    "Mechanism", "LoopModel", "LoopSolution", "LoopMotion", "SingularityReport",
    "LoopWarning", "SingularityWarning", "MobilityWarning", "NoAssemblyError",
    "solve", "assembly_modes", "follow", "solve_grid", "GridSolution", "motion", "classify_singularity",
    "constraints", "constraint_jacobian", "constraint_bias", "constraint_equations", "JOINT_ROWS",
    "MechanismJoint", "MechanismSpec", "ClosureRow", "ClosurePlan", "Direction", "Difference", "cut_rows",
    "levenberg_marquardt", "resolve_actuated", "point_frame_motion",
]

#: rows each joint type leaves constrained when it is cut (6 − its degrees of freedom): a documented
#: view of the joint room's ``JOINTS[type].cut_rows``
JOINT_ROWS = MappingProxyType({name: j.cut_rows for name, j in JOINTS.items() if j.cut})   # not H: loops refuse it
