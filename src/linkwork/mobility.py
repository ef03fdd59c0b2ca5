"""Mobility of a closed-loop mechanism: Grübler–Kutzbach count and true (rank) mobility.

The lecture's count (N bodies including the ground, J joints, fᵢ the freedoms of
joint i, λ = 6 in space and 3 in the plane):

    M_GK = λ (N − J − 1) + Σ fᵢ

A user distance constraint |S_a − S_b| = k is the lecture's SS pair, i.e. a
binary link with two spherical joints: λ(1 − 2) + 3 + 3 = 0 for λ = 6, less the
link's idle spin about its own axis — so each one counts −1 (in the plane an RR
link gives 3(1 − 2) + 2 = −1 as well).

The true mobility is the dimension of the solution set of Φ(q) = 0 near an
assembled configuration:

    M = n_q − rank Φ_q(q)        (q: the spanning tree's coordinates)

They differ when constraints are dependent (a planar loop counted with λ = 6
has rank Φ_q < its row count) or at special geometry; :func:`mobility` says so.

>>> from linkwork.mechanisms.parallel import three_rps
>>> r = mobility(three_rps(0.7, 1.0))
>>> r.grubler, r.rank_mobility
(3, 3)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .kinematics import kinematics
from .loops.errors import MobilityWarning
from .loops.mechanism import Mechanism, MechanismSpec
from .loops.solver import rank_mobility
from .so3 import matvec

__all__ = ["MobilityReport", "grubler_kutzbach", "rank_mobility", "mobility"]


def grubler_kutzbach(n_bodies: int, n_joints: int, freedoms, lam: int = 6) -> int:
    """λ (N − J − 1) + Σ fᵢ, exactly as the lecture writes it.

    >>> grubler_kutzbach(8, 9, [1] * 6 + [3] * 3)      # the 3-RPS
    3
    >>> grubler_kutzbach(4, 4, [1] * 4, lam=3)         # a planar 4-bar
    1
    """
    return int(lam * (n_bodies - n_joints - 1) + sum(freedoms))


@dataclass
class MobilityReport:
    """Both mobility counts, what they are made of, and notes on any disagreement."""

    n_bodies: int
    n_joints: int
    freedoms: list
    n_distances: int
    planar: bool
    lam: int
    grubler: int                 # the count with λ = lam (3 if planar else 6)
    grubler_spatial: int         # λ = 6
    grubler_planar: int | None   # λ = 3, only for planar mechanisms
    n_constraints: int
    rank: int
    rank_mobility: int
    n_actuated: int
    assembled: bool
    notes: list = field(default_factory=list)

    def __str__(self):
        lines = [f"Grübler–Kutzbach (λ={self.lam}): {self.grubler}; spatial (λ=6): {self.grubler_spatial}"
                 + ("" if self.grubler_planar is None else f"; planar (λ=3): {self.grubler_planar}"),
                 f"rank: n_q − rank Φ_q = {self.rank_mobility} ({self.n_constraints} rows, rank {self.rank})"]
        return "\n".join(lines + self.notes)


def _is_planar(lm, q) -> bool:
    mech = lm.mechanism
    if any(j.type not in ("R", "P", "fixed") for j in mech.joints):
        return False
    kin = kinematics(lm.tree, q)
    rs, ps = [], []
    for j in mech.joints:
        if j.type == "fixed":
            continue
        R = kin.R_WB[lm.tree.body_index(j.parent)] @ np.asarray(j.R_PJ, float)
        a = matvec(R, np.asarray(j.axes[0], float))
        (rs if j.type == "R" else ps).append(a)
    if not rs:
        return False
    n = rs[0]
    return all(np.linalg.norm(np.cross(n, r)) < 1e-9 for r in rs) and all(abs(n @ p) < 1e-9 for p in ps)


def mobility(mechanism, q=None, actuated=None, tol: float = 1e-8) -> MobilityReport:
    """Mobility by Grübler–Kutzbach (λ = 3 for planar mechanisms, else 6; both reported) and by
    rank of Φ_q at an assembled configuration near ``q`` (default: the mechanism's home guess).

    ``notes`` say when the counts differ and when the number of actuated joints
    does not match the (rank) mobility; the latter also warns (:class:`MobilityWarning`).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> r = mobility(four_bar(4.0, 1.0, 3.0, 3.5))
    >>> r.planar, r.grubler, r.rank_mobility, r.grubler_spatial
    (True, 1, 1, -2)
    """
    lm = mechanism.compile(actuated) if isinstance(mechanism, (Mechanism, MechanismSpec)) else mechanism
    if not hasattr(lm, "mechanism") or not hasattr(lm, "phi_q"):
        raise InputError(f"mobility: expected a Mechanism, got {type(mechanism).__name__}")
    mech = lm.mechanism
    N = len(mech.bodies)
    J = len(mech.joints)
    f = [j.dof for j in mech.joints]
    nd = len(mech.distances)
    m_rank, rank, qa, ok = rank_mobility(lm, q, tol)
    planar = _is_planar(lm, qa)
    g6 = grubler_kutzbach(N, J, f, 6) - nd
    g3 = grubler_kutzbach(N, J, f, 3) - nd if planar else None
    lam = 3 if planar else 6
    g = g3 if planar else g6
    na = len(lm.actuated_names)
    notes = []
    if lm.n_constraints == 0:
        notes.append("a tree (no loops): every joint coordinate is independent, so both counts are the sum "
                     "of the joints' freedoms")
    if not ok:
        notes.append("could not assemble the mechanism near its home guess: the rank was taken at an "
                     "unassembled configuration")
    if g != m_rank:
        notes.append(f"Grübler–Kutzbach with λ={lam} gives {g} but the constraint Jacobian gives {m_rank}: "
                     f"{lm.n_constraints - rank} of the {lm.n_constraints} constraint rows are dependent "
                     "(special geometry / overconstrained)" if lm.n_constraints > rank else
                     f"Grübler–Kutzbach with λ={lam} gives {g} but the constraint Jacobian gives {m_rank}")
    if planar and g6 != m_rank:
        notes.append(f"counted in space (λ=6) the planar mechanism gives {g6}, not {m_rank}: the loop-closure "
                     f"rows out of the plane are dependent ({lm.n_constraints} rows, rank {rank})")
    if na and na != m_rank:
        msg = (f"{na} actuated joints {list(lm.actuated_names)} but the mobility is {m_rank}: "
               + ("over-actuated (the actuated values would have to be compatible)" if na > m_rank else
                  "under-actuated (the passive coordinates are not determined)"))
        notes.append(msg)
        warnings.warn(msg, MobilityWarning, stacklevel=2)
    return MobilityReport(N, J, f, nd, planar, lam, g, g6, g3, lm.n_constraints, rank, m_rank, na, ok, notes)
