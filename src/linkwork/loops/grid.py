"""One assembly mode over a regular grid of actuated values: continuation from neighbours.

Solving every sample of a grid on its own (from one guess) lands each on whichever assembly
mode the corrector happens to reach, so a workspace map mixes modes.  :func:`solve_grid`
instead solves one **seed** sample (the grid sample nearest the guess, or the index given)
and fills the grid breadth-first from it, one front at a time (batched: the unsolved
neighbours — index ±1 along one axis — of the samples solved last, each from one of them,
its parent s): each is predicted along the tangent of the solution surface,

    Φ_p Δq_p = −Φ_a Δa,     Δa = a_j − a_s          (:func:`~linkwork.loops.continuation.tangent_step`)

and corrected by Levenberg–Marquardt in q_p, with the same-branch test of
:func:`~linkwork.loops.follow`: the correction c = |q − q_pred|∞ must stay below
:data:`~linkwork.loops.continuation.RHO` · h (h the step, in the mechanism's unit coordinates),
the step is halved (at most ``max_halvings`` times) where it does not, and an accepted point
must keep σ_min/σ_max(Φ_p) ≥ ``sing_tol`` and the seed's sign of det(U₀ᵀ Φ_p) (U₀ the left
singular vectors of the seed's Φ_p): a sample is only ever reached from the seed's side of
every direct singularity.  A sample that cannot be reached so — outside the workspace, or
only in another mode — is **marked** (``converged`` False, passive coordinates NaN), never
filled from another mode.  ``mode`` labels each sample: +1 reached from the seed, 0 not;
with ``label_others=True`` the unreached samples are solved on their own from the guess and
those that assemble get −1 (the sign of det(U₀ᵀ Φ_p) opposite to the seed's: another mode)
or +2 (the seed's sign, but not connected to the seed on this grid) — their ``converged``
stays False; those at a singularity (σ_min/σ_max < ``sing_tol``) stay 0, unfilled.  Revolute
passive angles are wrapped to (−π, π] (``wrap=True``); the walk itself uses the unwrapped values, so neighbouring samples stay consistent.

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import four_bar
>>> sol = solve_grid(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": np.linspace(0.0, np.pi, 5)})
>>> sol.grid_shape, bool(sol.converged.all()), sol.mode.tolist()
((5,), True, [1, 1, 1, 1, 1])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import ConvergenceError, InputError
from .continuation import MAX_HALVINGS, RHO
from .loopmodel import LoopModel
from .options import check_options
from .results import LoopSolution
from .scaling import from_unit, to_unit, unit_model
from .solver import complete_guess, levenberg_marquardt, resolve_actuated, solve

__all__ = ["solve_grid", "GridSolution", "wrap_angles", "revolute_columns", "tangent_steps"]

ROUNDING = 1e-9           # corrections at this level (unit coordinates) are always accepted


@dataclass(frozen=True, eq=False)
class GridSolution(LoopSolution):
    """A :class:`~linkwork.loops.LoopSolution` over a grid: ``q_tree`` (*grid_shape, nq); ``mode``
    (*grid_shape,) int: +1 reached from the seed, 0 not (−1 / +2 with ``label_others``, see
    :mod:`~linkwork.loops.grid`); ``seed`` the seed's grid index; ``parent`` the flat index of the
    neighbour each sample was continued from (−1: the seed, or not reached)."""

    mode: np.ndarray | None = None
    seed: tuple = ()
    parent: np.ndarray | None = None

    @property
    def grid_shape(self) -> tuple:
        return self.q_tree.shape[:-1]


def revolute_columns(lm: LoopModel) -> list:
    """The passive columns of q driven by revolute joints (their values are angles, 2π-periodic)."""
    t = lm.tree
    rev = {t.q_index[b] for b in range(t.n_bodies) if t.joint_type[b] == "R" and t.q_index[b] >= 0}
    return [c for c in lm.passive if c in rev]


def wrap_angles(x):
    """x wrapped to (−π, π]: π − ((π − x) mod 2π).

    >>> wrap_angles(np.array([np.pi, -np.pi, 3 * np.pi / 2, -8.759])).round(4).tolist()
    [3.1416, 3.1416, -1.5708, -2.4758]
    """
    return np.pi - np.mod(np.pi - np.asarray(x, dtype=float), 2.0 * np.pi)


def _axes(lm: LoopModel, grid: Mapping):
    """(axes [(column, values)], slowest first, held [(column, value)]) of a grid mapping."""
    cols = dict(zip(lm.actuated_names, lm.actuated))
    axes, held = [], []
    for name, v in grid.items():
        a = np.asarray(v, dtype=float)
        if a.ndim == 0:
            held.append((cols[name], float(a)))
        elif a.ndim == 1 and a.size >= 1 and np.isfinite(a).all():
            axes.append((cols[name], a))
        else:
            raise InputError(f"grid axis {name!r} must be a scalar or a 1-D array of finite values")
    return axes, held


def tangent_steps(lm: LoopModel, q, a1, *, fast: bool | None = None) -> np.ndarray:
    """:func:`~linkwork.loops.continuation.tangent_step` batched: q (n, nq) to the actuated values a1 (n, na),
    Φ_p Δq_p = −Φ_a Δa by the pseudo-inverse of Φ_p (least squares), in unit coordinates."""
    A, P = list(lm.actuated), list(lm.passive)
    q = np.array(q, dtype=float, copy=True)
    d = np.zeros_like(q)
    d[:, A] = np.asarray(a1, dtype=float) - q[:, A]
    du = to_unit(lm, d)
    if P:
        J = unit_model(lm).phi_q(to_unit(lm, q), fast=fast).reshape(q.shape[0], -1, q.shape[1])
        rhs = -np.einsum("nij,nj->ni", J[:, :, A], du[:, A])
        du[:, P] = np.einsum("nji,ni->nj", np.linalg.pinv(J[:, :, P]), rhs)
    q[:, A] = np.asarray(a1, dtype=float)
    q[:, P] += from_unit(lm, du)[:, P]
    return q


class _Branch:
    """The seed's branch data and the acceptance test of the continuation steps (batched)."""

    def __init__(self, lm, tol, sing_tol, max_halvings, fast):
        self.lm, self.tol, self.sing_tol, self.max_halvings, self.fast = lm, tol, sing_tol, max_halvings, fast
        self.P, self.A = list(lm.passive), list(lm.actuated)
        self.U0, self.sign0 = None, None

    def sign(self, q):
        """sign det(U₀ᵀ Φ_p) at q (..., nq), 0 where σ_min/σ_max(Φ_p) < sing_tol (U₀: at the first call)."""
        q = np.asarray(q, dtype=float)
        if not self.P:
            return np.ones(q.shape[:-1])
        Jp = unit_model(self.lm).phi_q(to_unit(self.lm, q), self.P, fast=self.fast)
        if self.U0 is None:
            self.U0 = np.linalg.svd(Jp.reshape(-1, *Jp.shape[-2:])[0])[0][:, :len(self.P)]
        s = np.linalg.svd(Jp, compute_uv=False)
        sg = np.sign(np.linalg.det(np.einsum("ji,...jk->...ik", self.U0, Jp)))
        return np.where(s[..., -1] < self.sing_tol * np.maximum(s[..., 0], 1e-300), 0.0, sg)

    def dist(self, x, y, cols):
        return np.abs(to_unit(self.lm, x - y)[..., cols]).max(-1, initial=0.0)

    def advance(self, q, a1):
        """From the solved q (n, nq) to the actuated values a1 (n, na) on the seed's branch, by sub-steps
        halved where the same-branch test fails: (q, |Φ|∞, iterations, reached (n,))."""
        q = np.array(q, dtype=float)
        n = q.shape[0]
        a0, a1 = q[:, self.A].copy(), np.asarray(a1, dtype=float)
        t, h, halv = np.zeros(n), np.ones(n), np.zeros(n, dtype=int)
        r, total = np.zeros(n), np.zeros(n, dtype=np.int64)
        live = np.ones(n, dtype=bool)
        while live.any():
            i = np.flatnonzero(live)
            h[i] = np.minimum(h[i], 1.0 - t[i])
            end = t[i] + h[i] >= 1.0
            target = np.where(end[:, None], a1[i], a0[i] + (t[i] + h[i])[:, None] * (a1[i] - a0[i]))
            q_pred = tangent_steps(self.lm, q[i], target, fast=self.fast)
            q_new, r_new, it, conv, _ = levenberg_marquardt(self.lm, q_pred, self.P, self.tol, 60, self.fast)
            total[i] += np.asarray(it, dtype=np.int64)
            step = np.maximum(self.dist(q_pred, q[i], self.P), self.dist(q_pred, q[i], self.A))
            ok = np.asarray(conv, dtype=bool) & (self.dist(q_new, q_pred, self.P) <= np.maximum(RHO * step, ROUNDING))
            if ok.any():
                ok[ok] = self.sign(q_new[ok]) == self.sign0
            good, bad = i[ok], i[~ok]
            q[good], r[good], t[good], h[good] = q_new[ok], np.asarray(r_new)[ok], t[good] + h[good], 2 * h[good]
            live[good[end[ok]]] = False
            h[bad], halv[bad] = h[bad] / 2.0, halv[bad] + 1
            live[bad[halv[bad] > self.max_halvings]] = False
        return q, r, total, t >= 1.0


def _seed_index(lm, axes, guess, seed):
    if seed is not None:
        idx = tuple(int(i) for i in np.atleast_1d(seed))
        if len(idx) != len(axes) or any(not 0 <= i < len(a) for i, (_, a) in zip(idx, axes)):
            raise InputError(f"seed {seed!r} is not an index of the grid of shape {tuple(len(a) for _, a in axes)}")
        return idx
    q0 = np.asarray(lm.guess_vector(guess), dtype=float).reshape(-1, lm.tree.nq)[0]
    return tuple(int(np.argmin(np.abs(a - q0[c]))) for c, a in axes)


def _try_seed(lm, br, x0, guess, tol, fast):
    """(q, |Φ|∞, iterations) of the sample x0 solved from the guess, or (None, |Φ|∞, why) (branch data set)."""
    q0 = np.asarray(lm.guess_vector(guess), dtype=float).reshape(-1, lm.tree.nq)[0].copy()
    q0[br.A] = x0
    q0, it0 = complete_guess(lm, q0, guess, tol, 60, fast)
    q, r, it, conv, _ = levenberg_marquardt(lm, q0, lm.passive, tol, 60, fast)
    if not bool(conv):
        return None, float(r), "does not assemble from the guess"
    br.U0 = None
    br.sign0 = float(br.sign(q))
    if br.sign0 == 0.0:
        return None, float(r), "is singular"
    return q, float(r), int(it) + int(it0)


def _solve_seed(lm, br, X, shape, s, explicit, guess, tol, fast):
    """(seed index, (q, |Φ|∞, iterations)): the sample s, or — when it does not assemble and was not
    given — the assembled sample nearest to it (grid steps over the axis lengths), each sample
    solved from the guess.  ConvergenceError (with the residual) when none assembles."""
    i = int(np.ravel_multi_index(s, shape))
    q, r, why = _try_seed(lm, br, X[i, br.A], guess, tol, fast)
    if q is not None:
        return s, (q, r, why)
    msg = (f"solve_grid: the seed sample {X[i, br.A].tolist()} {why} (|Φ|∞ = {r:.3g}); give a guess near an "
           "assembly or another seed")
    if explicit:
        raise ConvergenceError(msg)
    q0 = np.broadcast_to(np.asarray(lm.guess_vector(guess), dtype=float).reshape(-1, lm.tree.nq)[0], X.shape).copy()
    q0[:, br.A] = X[:, br.A]
    conv = np.asarray(levenberg_marquardt(lm, q0, lm.passive, tol, 60, fast)[3], dtype=bool)
    idx = np.stack(np.unravel_index(np.arange(X.shape[0]), shape), -1) / np.maximum(np.array(shape) - 1, 1)
    dist = np.abs(idx - idx[i]).sum(-1)
    for j in np.flatnonzero(conv)[np.argsort(dist[conv], kind="stable")][:8]:
        q, r, why = _try_seed(lm, br, X[j, br.A], guess, tol, fast)
        if q is not None:
            return tuple(int(k) for k in np.unravel_index(j, shape)), (q, r, why)
    raise ConvergenceError(msg + "; no other sample of the grid assembles from the guess either")


def _neighbours(front, shape, reached):
    """(unreached neighbours j, one solved parent each) of the samples ``front`` (flat indices)."""
    idx = np.unravel_index(front, shape)
    js, ps = [], []
    for ax in range(len(shape)):
        for d in (-1, 1):
            k = idx[ax] + d
            inside = (k >= 0) & (k < shape[ax])
            moved = [x[inside] for x in idx]
            moved[ax] = k[inside]
            js.append(np.ravel_multi_index(tuple(moved), shape))
            ps.append(front[inside])
    j, p = np.concatenate(js), np.concatenate(ps)
    keep = ~reached[j]
    j, first = np.unique(j[keep], return_index=True)
    return j, p[keep][first]


def _fill(br, shape, X, seed, q_seed):
    """Breadth-first continuation from the seed, one front (the samples first reached together) at a
    time, batched: (q (n, nq), residual, iterations, reached, parent)."""
    n, nq = X.shape[0], q_seed[0].shape[0]
    q = np.full((n, nq), np.nan)
    res, its = np.full(n, np.nan), np.zeros(n, dtype=np.int64)
    reached, parent = np.zeros(n, dtype=bool), np.full(n, -1, dtype=np.int64)
    s = int(np.ravel_multi_index(seed, shape))
    q[s], res[s], its[s] = q_seed
    reached[s] = True
    front = np.array([s], dtype=np.int64)
    while front.size:
        j, p = _neighbours(front, shape, reached)
        if not j.size:
            break
        qj, rj, itj, ok = br.advance(q[p], X[j][:, br.A])
        j, p = j[ok], p[ok]
        q[j], res[j], its[j] = qj[ok], rj[ok], itj[ok]
        reached[j], parent[j] = True, p
        front = j
    return q, res, its, reached, parent


def _label_others(mechanism, lm, br, X, q, reached, mode, guess, tol, fast):
    """mode −1 / +2 for the unreached samples that assemble on their own from the guess (q filled)."""
    rows = np.flatnonzero(~reached)
    if not rows.size:
        return
    sol = solve(mechanism, {k: X[rows, c] for k, c in zip(lm.actuated_names, lm.actuated)}, guess, tol=tol,
                raise_on_failure=False, fast=fast)
    qr, ok = np.asarray(sol.q_tree).reshape(rows.size, -1), np.asarray(sol.converged, dtype=bool).reshape(-1)
    sg = np.zeros(rows.size)
    sg[ok] = br.sign(qr[ok])
    lab = sg != 0.0
    q[rows[lab]] = qr[lab]
    mode[rows[lab]] = np.where(sg[lab] == br.sign0, 2, -1)


def solve_grid(mechanism, grid: Mapping, guess=None, *, seed=None, label_others: bool = False, wrap: bool = True,
               tol: float = 1e-12, sing_tol: float = 1e-6, max_halvings: int = MAX_HALVINGS,
               fast: bool | None = None) -> GridSolution:
    """Solve a mechanism over the grid of actuated values ``grid`` — each actuated name mapped to a 1-D
    array (an axis; the first varies slowest, as ``np.meshgrid(..., indexing="ij")``) or a scalar
    (held) — by continuation from neighbours on the seed's assembly mode (see :mod:`~linkwork.loops.grid`).

    ``guess`` selects the seed's mode (as in :func:`~linkwork.loops.solve`; default the home) and,
    unless ``seed`` (a grid index) is given, the seed: the grid sample nearest the guess's actuated
    values.  ``q_tree`` is (*shape, nq); samples not reached from the seed without crossing a
    singularity have ``converged`` False and NaN passive coordinates (actuated ones kept).
    When the nearest sample does not assemble from the guess (and ``seed`` is not given), the
    nearest one that does is the seed; ConvergenceError (with the residual) when none does.

    >>> from linkwork.io import load_mechanism
    >>> import numpy as np
    >>> fb = load_mechanism("tests/data/repro/five_bar.toml")
    >>> sol = solve_grid(fb, {"theta1": np.linspace(1.6, 2.0, 3), "theta2": np.linspace(1.2, 1.5, 3)})
    >>> sol.grid_shape, int(sol.converged.sum()), bool(np.abs(sol.q_tree).max() <= np.pi)
    ((3, 3), 9, True)
    """
    check_options("solve_grid", tol=tol, sing_tol=sing_tol, max_halvings=max_halvings)
    lm = resolve_actuated(mechanism, grid)
    if set(grid) != set(lm.actuated_names):
        raise InputError(f"solve_grid needs a value or an axis for every actuated input {lm.actuated_names}")
    axes, held = _axes(lm, grid)
    shape = tuple(len(a) for _, a in axes)
    X = np.zeros((int(np.prod(shape, dtype=np.int64)), lm.tree.nq))
    for (c, a), g in zip(axes, np.meshgrid(*[a for _, a in axes], indexing="ij")):
        X[:, c] = g.ravel()
    for c, v in held:
        X[:, c] = v
    br = _Branch(lm, tol, sing_tol, int(max_halvings), fast)
    s, q_seed = _solve_seed(lm, br, X, shape, _seed_index(lm, axes, guess, seed), seed is not None, guess, tol,
                            fast)
    q, res, its, reached, parent = _fill(br, shape, X, s, q_seed)
    q[:, br.A] = X[:, br.A]
    mode = reached.astype(np.int64)
    if label_others:
        _label_others(mechanism, lm, br, X, q, reached, mode, guess, tol, fast)
    if wrap:
        rc = revolute_columns(lm)
        q[:, rc] = wrap_angles(q[:, rc])
    return GridSolution(lm, q.reshape(*shape, -1), res.reshape(shape), its.reshape(shape), reached.reshape(shape),
                        None, mode.reshape(shape), s, parent.reshape(shape))
