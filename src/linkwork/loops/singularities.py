"""Singular configurations of a closed-loop mechanism, detected and named (never divided through).

With the passive coordinates split into the output o and the internal rest i
(Gosselin–Angeles), the rate equation Φ_q q̇ = 0 reads

    Φ_a q̇_a + Φ_o q̇_o + Φ_i q̇_i = 0

* **direct** (forward-kinematic, type II): rank Φ_p < n_p — the passive joints can
  move with the actuators locked; Φ_p q̇_p = −Φ_a q̇_a does not fix q̇_p;
* **inverse** (type I): rank [Φ_a Φ_i] < n_a + n_i — some actuator motion q̇_a ≠ 0
  leaves the output still (a limit / dead point of the output).

Ranks are counted from singular values relative to |Φ_q|_F (``tol``).

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import four_bar
>>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
>>> rep = classify_singularity(lm, lm.guess_vector(None))
>>> bool(rep.singular), rep.describe()
(False, 'not singular')
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import InputError
from .loopmodel import LoopModel
from .mechanism import Mechanism, MechanismSpec
from .scaling import to_unit, unit_model

__all__ = ["SingularityReport", "classify_singularity", "singular_values", "numerical_rank", "equilibrated",
           "rate_uncertainty", "RATE_TOL"]

#: the relative change of the rate map (:func:`rate_uncertainty`) above which the passive rates are not
#: determined by a solved configuration (``motion(..., rate_tol=)``)
RATE_TOL = 1e-2
#: the a-priori bound |Φ|/σ_min(Φ_p)² under which :func:`rate_uncertainty` skips the perturbation test
RATE_SCREEN = 1e-7


@dataclass(frozen=True, eq=False)
class SingularityReport:
    """Singularity classification per sample (batch shape ``...``), Gosselin–Angeles style.

    ``direct``: rank Φ_p < n_p; ``inverse``: rank [Φ_a Φ_i] < n_a + n_i (with every
    passive coordinate as output: rank Φ_a < n_a); ``rank_p``/``rank_a`` those ranks;
    ``sigma_p``/``sigma_a`` the smallest singular values of Φ_p and [Φ_a Φ_i] relative to |Φ_q|;
    ``conditioning`` the scale-free σ_min/σ_max of Φ_p with its rows and columns equilibrated
    (:func:`equilibrated`; in the mechanism's unit coordinates): 1/``conditioning`` bounds how
    much Φ_p q̇_p = −Φ_a q̇_a can amplify the actuated rates, whatever the units.
    """

    direct: np.ndarray
    inverse: np.ndarray
    rank_p: np.ndarray
    rank_a: np.ndarray
    sigma_p: np.ndarray
    sigma_a: np.ndarray
    conditioning: np.ndarray | None = None

    @property
    def singular(self):
        """Direct or inverse."""
        return self.direct | self.inverse

    def describe(self, index=()) -> str:
        """What sample ``index`` is, in words."""
        kinds = []
        if np.asarray(self.direct)[index]:
            kinds.append(f"direct (forward-kinematic) singularity: rank Φ_p = {np.asarray(self.rank_p)[index]}, "
                         f"σ_min(Φ_p) = {np.asarray(self.sigma_p)[index]:.3g}")
        if np.asarray(self.inverse)[index]:
            kinds.append(f"inverse singularity: an actuator motion leaves the output still "
                         f"(rank [Φ_a Φ_i] = {np.asarray(self.rank_a)[index]}, "
                         f"σ_min = {np.asarray(self.sigma_a)[index]:.3g})")
        if not kinds and bool(self.near_direct()[index]):
            c = float(np.asarray(self.conditioning)[index])
            return (f"near a direct singularity: σ_min/σ_max of the equilibrated Φ_p = {c:.3g} "
                    f"(passive rates up to ~{1 / c:.3g} × the actuated ones)")
        return "; ".join(kinds) or "not singular"

    def near_direct(self, ratio: float = 1e-3):
        """Samples whose equilibrated Φ_p has σ_min/σ_max below ``ratio`` (rates amplified > 1/ratio)."""
        if self.conditioning is None:
            return np.zeros(np.shape(self.direct), dtype=bool)
        return np.asarray(self.conditioning) < ratio


def singular_values(M) -> np.ndarray:
    """Singular values (..., min(m, n)) of M (..., m, n), descending; empty for an empty matrix.

    >>> singular_values(np.diag([3.0, 0.5])).tolist(), singular_values(np.zeros((2, 0))).shape
    ([3.0, 0.5], (0,))
    """
    return np.linalg.svd(M, compute_uv=False) if M.shape[-1] and M.shape[-2] else np.zeros(M.shape[:-2] + (0,))


def equilibrated(M) -> np.ndarray:
    """M (..., m, n) with every row, then every column, divided by its largest |entry| (zero ones kept):
    the row and column units drop out of σ_min/σ_max.

    >>> equilibrated(np.array([[2.0, 0.0], [0.0, 1e-6]])).tolist()
    [[1.0, 0.0], [0.0, 1.0]]
    """
    M = np.asarray(M, dtype=float)
    r = np.abs(M).max(axis=-1, keepdims=True, initial=0.0)
    M = M / np.where(r > 0, r, 1.0)
    c = np.abs(M).max(axis=-2, keepdims=True, initial=0.0)
    return M / np.where(c > 0, c, 1.0)


def numerical_rank(s, ref, tol):
    """The number of singular values s (..., k) above tol · max(ref, 1).

    >>> int(numerical_rank(np.array([2.0, 1e-3, 1e-12]), np.array(2.0), 1e-8))
    2
    """
    return np.sum(s > tol * np.maximum(ref, 1.0)[..., None], axis=-1)


def classify_singularity(lm_or_mech, q, tol: float = 1e-8, output: Sequence[str] | None = None) -> SingularityReport:
    """Classify q (..., nq) as direct and/or inverse singular from SVDs of Φ_p and [Φ_a Φ_i].

    ``output``: names of the passive coordinates that are the output (default: the
    mechanism's ``output_coords``, else all passive coordinates).

    >>> import numpy as np
    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.5, 1.0, 2.0, 2.0).compile()          # B, C, D in line at this crank angle:
    >>> th2 = np.arccos((1.0 + 4.5 ** 2 - 16.0) / 9.0)       # a direct (type II) singularity
    >>> B = np.array([np.cos(th2), np.sin(th2)]); C = (B + [4.5, 0.0]) / 2
    >>> q = np.array([th2, np.arctan2(*(C - B)[::-1]) - th2, np.arctan2(*(C - [4.5, 0.0])[::-1])])
    >>> rep = classify_singularity(lm, q)
    >>> bool(rep.direct), bool(rep.inverse)
    (True, False)
    """
    lm = _loop_model(lm_or_mech)
    out = output if output is not None else lm.mechanism.output_coords
    out_cols = list(lm.passive) if out is None else [lm.q_names.index(n) for n in out]
    internal = [c for c in lm.passive if c not in out_cols]
    J = unit_model(lm).phi_q(to_unit(lm, np.asarray(q, dtype=float)))      # rows and lengths in units of the scale
    ref = np.sqrt(np.sum(J * J, axis=(-1, -2)))
    Jp, Ja = J[..., list(lm.passive)], J[..., list(lm.actuated) + internal]
    sp_, sa = singular_values(Jp), singular_values(Ja)
    rp, ra = numerical_rank(sp_, ref, tol), numerical_rank(sa, ref, tol)

    def smin(s):
        return s[..., -1] / np.maximum(ref, 1e-300) if s.shape[-1] else np.full(s.shape[:-1], np.inf)

    # with no passive output (a tree, or every coordinate actuated) no actuator motion can leave an output still
    inverse = (ra < Ja.shape[-1]) & bool(out_cols)
    se = singular_values(equilibrated(Jp))
    nz = min(Jp.shape[-2:])
    cond = se[..., nz - 1] / np.maximum(se[..., 0], 1e-300) if nz else np.full(Jp.shape[:-2], np.inf)
    return SingularityReport(rp < len(lm.passive), inverse, rp, ra, smin(sp_), smin(sa), cond)


def _loop_model(lm_or_mech) -> LoopModel:
    """A LoopModel as it is, a Mechanism compiled; InputError for anything else."""
    lm = lm_or_mech.compile() if isinstance(lm_or_mech, (Mechanism, MechanismSpec)) else lm_or_mech
    if not isinstance(lm, LoopModel):
        raise InputError(f"expected a Mechanism or a compiled LoopModel, got {type(lm_or_mech).__name__}")
    return lm


def _lipschitz(um, qu, P, h: float = 1e-5) -> np.ndarray:
    """L ≥ |Φ_p(q + x) − Φ_p(q)|₂ / |x| near q (k, nq), the unit model's: √(Σ_j |∂Φ_p/∂q_j|₂²) over the
    passive q_j, each derivative by a central difference of step h."""
    L2 = np.zeros(qu.shape[0])
    for j in P:
        qp, qm = qu.copy(), qu.copy()
        qp[:, j] += h
        qm[:, j] -= h
        L2 += singular_values((um.phi_q(qp, P) - um.phi_q(qm, P)) / (2 * h))[:, 0] ** 2
    return np.sqrt(L2)


def rate_uncertainty(lm_or_mech, q, sigma_p=None, screen: float = RATE_SCREEN) -> np.ndarray:
    """The relative uncertainty of the passive rates at a solved q (..., nq), Kantorovich's

        h = L · r / σ²,   r = max(|Φ(q)|₂, 8 ε),  σ = σ_min(Φ_p),  L = Lipschitz constant of Φ_p

    all in the unit model (:mod:`linkwork.loops.scaling`), so h is scale-free.  The solve leaves q
    within η ≈ r / σ of a root; over that distance Φ_p changes by L η, so the rates
    q̇_p = −Φ_p⁺ Φ_a q̇_a change by ≈ L η / σ = h relative to themselves, and for h ≤ ½ Newton's
    theorem (Kantorovich) certifies a root in the ball at which Φ_p is regular.  At a direct
    singularity the solve stopped short of (a double root: LM converges linearly, |Φ| ~ 1e-12 at
    σ ~ 1e-6) h ≈ ½: the rates are not determined; at a regular configuration h ~ 1e-16.  Samples
    whose r / σ_rel² (``sigma_p``: :attr:`SingularityReport.sigma_p`, computed when None) stays
    below ``screen`` get h = 0 (L is then not estimated: one Φ_q per passive coordinate).

    >>> import numpy as np
    >>> from linkwork.loops import solve
    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 2.0, 3.0, 3.0).compile()      # s + l = p + q: a change point at θ2 = π
    >>> [bool(rate_uncertainty(lm, solve(lm.mechanism, {"theta2": t}).q_tree) > RATE_TOL) for t in (2.0, np.pi)]
    [False, True]
    """
    lm = _loop_model(lm_or_mech)
    P = list(lm.passive)
    um, qu = unit_model(lm), to_unit(lm, np.asarray(q, dtype=float))
    batch, qu = qu.shape[:-1], qu.reshape(-1, qu.shape[-1])
    out = np.zeros(qu.shape[0])
    if not P or not lm.actuated or not qu.shape[0]:
        return out.reshape(batch)
    r = np.maximum(np.sqrt(np.sum(um.phi(qu) ** 2, axis=-1)), 8 * np.finfo(float).eps)
    if sigma_p is None:
        sigma_p = classify_singularity(lm, q).sigma_p
    sig = np.broadcast_to(np.asarray(sigma_p, dtype=float), batch).reshape(-1)
    sel = np.flatnonzero(~(r / np.maximum(sig, 1e-300) ** 2 <= screen))
    if sel.size:
        s = singular_values(um.phi_q(qu[sel], P))[:, -1]
        h = _lipschitz(um, qu[sel], P) * r[sel] / np.maximum(s, 1e-300) ** 2
        out[sel] = np.where(np.isnan(h), np.inf, h)
    return out.reshape(batch)
