"""Solving the loop-closure equations: Levenberg–Marquardt, solve, assembly modes, mobility.

**Levenberg–Marquardt** (:func:`levenberg_marquardt`), per sample, with J = Φ_q[..., cols]
and D = diag(JᵀJ) + ε:

    (JᵀJ + μ D) Δ = −Jᵀ Φ,     trial q + Δ accepted if |Φ|² falls (μ ← μ/3), else μ ← 8μ

(μ in [1e-12, 1e12]).  Each sample keeps its own μ and iteration count and leaves the
working set when |Φ|∞ ≤ tol; the batch runs in blocks of :data:`BLOCK` configurations
(by the engines' batch driver, on every core from :data:`PARALLEL_MIN`), each block one
engine evaluation per iteration.  The solver is the compiled iteration
(:mod:`linkwork.loops.kernels`: the compiled engine's poses and body Jacobians, then the
closure rows, the acceptance and the next step per sample in one kernel).  This module's
NumPy version of the same iteration, on batched arrays with Φ and Φ_q of the reference
engine, is the reference (``fast=False``, symbolic or complex models, no Numba) and the
tests' oracle: the same iterates to rounding.  A sample's iterates do not depend on its
block, its batch or the threads.

The iteration runs on the mechanism's *unit model* (:mod:`linkwork.loops.scaling`: every
length over the mechanism's length scale s), so ``tol`` is relative to s and a mechanism
in millimetres iterates like the same one in metres.  :func:`solve` runs it in the passive
coordinates from a guess (the guess selects the assembly mode; a partial mapping is
completed near its named values first, :func:`complete_guess`), :func:`assembly_modes`
from many seeded random starts (deduplicated by the output frame's pose, with a :class:`ModesReport`), and
:func:`rank_mobility` in all coordinates (to count n_q − rank Φ_q at an assembled
configuration); :func:`linkwork.loops.follow` (:mod:`linkwork.loops.continuation`) walks a
path of actuated values.

>>> import numpy as np
>>> from linkwork.mechanisms.parallel import four_bar
>>> sol = solve(four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5), {"theta2": np.pi / 3})
>>> bool(sol.converged), float(sol.residual) < 1e-12
(True, True)
>>> len(assembly_modes(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": 0.9}, n_starts=40))    # the two circle crossings
2
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..errors import ConvergenceError, InputError, ModelError, did_you_mean
from ..engines.driver import run_chunks
from .errors import NoAssemblyError
from .kernels import compiled_solve_block, prepare
from .loopmodel import LoopModel, known_inputs_text, output_frame, use_compiled
from .options import check_options
from .mechanism import Mechanism, MechanismSpec
from .results import LoopSolution
from .scaling import from_unit, to_unit, unit_model

__all__ = ["levenberg_marquardt", "solve", "complete_guess", "guess_columns", "assembly_modes", "canonical",
           "ModesReport", "AssemblyModes", "output_frame", "mode_keys", "distinct_modes",
           "rank_mobility", "assemble",
           "actuation_mobility", "resolve_actuated", "BLOCK", "PARALLEL_MIN"]

#: configurations per block of the solver (a block's working arrays stay in cache)
BLOCK = 1024
#: iterations of a partial guess's completion (:func:`complete_guess`: a least-squares problem, it never
#: reaches tol; a dozen damped steps bring the unnamed coordinates to the named ones' branch)
COMPLETION_ITER = 12
#: batches from this size are solved block by block on every core (the engines' default threads)
PARALLEL_MIN = 4096

_MOBILITY: "weakref.WeakKeyDictionary[LoopModel, int]" = weakref.WeakKeyDictionary()


# ----------------------------------------------------------------------------- Levenberg–Marquardt
def _inf_norm(F):
    return np.abs(F).max(axis=-1, initial=0.0)


def _damped_step(F, J, ss, mu):
    """(Δ, stationarity) of one LM step per sample: (JᵀJ + μ D) Δ = −JᵀΦ, D = diag(JᵀJ) + 1e-12, and
    |JᵀΦ| / √(tr(JᵀJ) |Φ|²) (the cosine between Φ and the range of J: 0 at a least-squares minimum).
    A singular or non-finite system gives Δ = 0 (the trial is then rejected and μ grows)."""
    Jt = np.swapaxes(J, -1, -2)
    g = (Jt @ F[..., None])[..., 0]
    H = Jt @ J
    d = np.diagonal(H, axis1=-2, axis2=-1)
    grad = np.sqrt(np.sum(g * g, -1)) / np.maximum(1e-300, np.sqrt(np.sum(d, -1) * ss))
    n = H.shape[-1]
    H[..., np.arange(n), np.arange(n)] += mu[:, None] * (d + 1e-12)
    try:
        step = np.linalg.solve(H, -g[..., None])[..., 0]
    except np.linalg.LinAlgError:
        step = np.zeros_like(g)
        for k in range(len(g)):
            try:
                step[k] = np.linalg.solve(H[k], -g[k])
            except np.linalg.LinAlgError:
                pass
    return np.where(np.isfinite(step), step, 0.0), grad


class _Block:
    """The reference iteration's state of the still-active samples of one block (``idx``: their numbers)."""

    def __init__(self, lm, q, idx, cols):
        self.lm, self.cols = lm, cols
        self.idx, self.q = idx, q
        self.F, self.J = self.evaluate(q)
        self.ss = np.sum(self.F * self.F, -1)
        self.r = _inf_norm(self.F)
        self.mu = np.full(len(idx), 1e-6)
        self.it = np.zeros(len(idx), dtype=np.int64)
        self.grad = np.full(len(idx), np.inf)

    def evaluate(self, q):
        return self.lm.closure(q, self.cols, fast=False)

    def keep(self, mask):
        for name in ("idx", "q", "F", "J", "ss", "r", "mu", "it", "grad"):
            setattr(self, name, getattr(self, name)[mask])

    def iterate(self):
        """One trial per sample: the damped step, Φ and Φ_q at q + Δ, accept or reject, update μ."""
        step, self.grad = _damped_step(self.F, self.J, self.ss, self.mu)
        qt = self.q.copy()
        qt[:, self.cols] += step
        Ft, Jt = self.evaluate(qt)
        sst = np.sum(Ft * Ft, -1)
        acc = sst < self.ss
        self.it += 1
        self.mu = np.clip(np.where(acc, self.mu / 3.0, self.mu * 8.0), 1e-12, 1e12)
        self.q[acc], self.F[acc], self.J[acc] = qt[acc], Ft[acc], Jt[acc]
        self.ss[acc], self.r[acc] = sst[acc], _inf_norm(Ft[acc])


def _reference_solve_block(lm, qf, out, lo, hi, cols, tol, max_iter):
    """The reference Levenberg–Marquardt on the configurations lo..hi of qf (written back in place,
    with ``out`` = (|Φ|∞, iterations, stationarity)): NumPy on the block's arrays, Φ and Φ_q by the
    reference engine (:meth:`LoopModel.closure` with fast=False)."""
    r_out, it_out, grad_out = out
    b = _Block(lm, qf[lo:hi].copy(), np.arange(lo, hi), cols)

    def leave(mask):
        i = b.idx[mask]
        qf[i], r_out[i], it_out[i], grad_out[i] = b.q[mask], b.r[mask], b.it[mask], b.grad[mask]

    for _ in range(max_iter):
        done = b.r <= tol
        if not cols:
            break
        if done.any():                          # the converged leave the working set
            leave(done)
            b.keep(~done)
            if not len(b.idx):
                break
        b.iterate()
    leave(np.ones(len(b.idx), dtype=bool))


def _over_blocks(n: int, task, parallel: bool) -> None:
    """task(lo, hi) over [0, n) in blocks of :data:`BLOCK` by the engines' batch driver, on every core
    from :data:`PARALLEL_MIN` configurations when ``parallel`` (the compiled blocks release the GIL)."""
    threads = None if parallel and n >= PARALLEL_MIN else 1
    run_chunks(n, BLOCK, threads, lambda lo, hi: task(lo, hi) or 0.0)


def levenberg_marquardt(lm: LoopModel, q0, cols: Sequence[int], tol: float = 1e-12, max_iter: int = 60,
                        fast: bool | None = None):
    """Batched Levenberg–Marquardt on the coordinates ``cols`` of q (the others stay fixed).

        (JᵀJ + μ D) Δ = −Jᵀ Φ,   J = Φ_q[..., cols],   D = diag(JᵀJ) + ε

    from q0 (..., nq), at most ``max_iter`` trials per sample.  Returns (q, |Φ|∞, iterations,
    converged, stalled) with stalled = |JᵀΦ| ≪ |J| |Φ| at |Φ|∞ > tol: a least-squares local
    minimum, i.e. no assembly from this start.  It iterates on the unit model
    (:func:`~linkwork.loops.scaling.unit_model`: lengths over the mechanism's scale s), so |Φ|∞
    and ``tol`` are in units of s and the iterates do not depend on the mechanism's units; the
    coordinates outside ``cols`` come back exactly as given.  ``fast``: None (default) runs the compiled
    iteration where it applies (a numeric model, Numba), False the NumPy reference on the
    reference engine, True requires the compiled one — the same iterates to rounding.

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> q, r, it, conv, stalled = levenberg_marquardt(lm, lm.guess_vector(None), lm.passive)
    >>> bool(conv), bool(r <= 1e-12), bool(stalled)
    (True, True, False)
    """
    cols = [int(c) for c in cols]
    user_lm, lm = lm, unit_model(lm)              # iterate in units of the mechanism's length scale
    q = to_unit(user_lm, q0)
    batch, nq = q.shape[:-1], q.shape[-1]
    compiled = use_compiled(lm, fast, q)
    qf = q.reshape(-1, nq)
    N = qf.shape[0]
    out = (np.zeros(N), np.zeros(N, dtype=int), np.full(N, np.inf))
    if compiled:
        prepare(lm, cols)
    block = compiled_solve_block if compiled else _reference_solve_block
    _over_blocks(N, lambda lo, hi: block(lm, qf, out, lo, hi, cols, tol, max_iter), compiled)
    r, it, grad = (x.reshape(batch) for x in out)
    q = from_unit(user_lm, q)
    fixed = [c for c in range(nq) if c not in set(cols)]
    q[..., fixed] = np.asarray(q0, dtype=float)[..., fixed]       # the held coordinates exactly as given
    conv = r <= tol
    stalled = ~conv & (grad < 1e-6)
    if not batch:                     # one configuration: NumPy scalars
        return q, r[()], it[()], conv[()], stalled[()]
    return q, r, it, conv, stalled


# ----------------------------------------------------------------------------- mobility
def assemble(lm: LoopModel, q=None, seed: int = 0):
    """(q, True): a configuration with Φ(q) = 0 near ``q`` (default: home) by Levenberg–Marquardt in all
    coordinates — from q, else the best of 16 seeded perturbed starts; (q, False) if none closes.

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> q, ok = assemble(lm)
    >>> ok, bool(abs(lm.phi(q)).max() < 1e-10)
    (True, True)
    """
    q0 = lm.guess_vector(None) if q is None else np.asarray(q, dtype=float)
    q0 = q0.reshape(-1, lm.tree.nq)[:1]
    allc = list(range(lm.tree.nq))
    qs, r, *_ = levenberg_marquardt(lm, q0, allc, 1e-11, 80)
    if r[0] <= 1e-11:
        return qs[0], True
    rng = np.random.default_rng(seed)
    starts = np.repeat(q0, 16, 0) + 0.3 * rng.normal(size=(16, lm.tree.nq))
    qs, r, *_ = levenberg_marquardt(lm, starts, allc, 1e-11, 80)
    k = int(np.argmin(r))
    return (qs[k], True) if r[k] <= 1e-11 else (q0[0], False)


def rank_mobility(lm: LoopModel, q=None, tol: float = 1e-8):
    """(n_q − rank Φ_q, rank, q, assembled) at an assembled configuration near ``q`` (default: home).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> rank_mobility(four_bar(4.0, 1.0, 3.0, 3.5).compile())[:2]      # 5 rows, rank 2: mobility 1
    (1, 2)
    """
    qa, ok = assemble(lm, q)
    if lm.n_constraints == 0:
        return lm.tree.nq, 0, qa, ok
    s = np.linalg.svd(unit_model(lm).phi_q(to_unit(lm, qa)), compute_uv=False)
    rank = int(np.sum(s > tol * max(1.0, s[0])))
    return lm.tree.nq - rank, rank, qa, ok


def actuation_mobility(lm: LoopModel) -> int:
    """:func:`rank_mobility` at home, memoised per compiled model (how many inputs ``solve`` needs).

    >>> from linkwork.mechanisms.parallel import three_rps
    >>> actuation_mobility(three_rps(0.7, 1.0).compile())
    3
    """
    m = _MOBILITY.get(lm)
    if m is None:
        m = _MOBILITY[lm] = rank_mobility(lm)[0]
    return m


def resolve_actuated(mechanism, actuated: Mapping) -> LoopModel:
    """The compiled model for the actuated names (the declared set, or the mapping's keys), checked
    against the mobility (InputError: unknown names, too many or too few inputs).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> resolve_actuated(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": 0.1}).actuated_names
    ('theta2',)
    """
    if not isinstance(mechanism, (Mechanism, MechanismSpec)):
        raise InputError(f"expected a Mechanism, got {type(mechanism).__name__}")
    if not isinstance(actuated, Mapping):
        raise InputError(f"actuated must map joint names to values, got {type(actuated).__name__}")
    known = [j.name for j in mechanism.joints] + list(mechanism.driven_distances)
    unknown = [k for k in actuated if k not in known]
    if unknown:
        raise InputError(f"actuated: unknown joint(s) {unknown}{did_you_mean(unknown[0], known)}; "
                         f"{known_inputs_text(mechanism)}")
    names = mechanism.actuated or tuple(actuated)
    lm = mechanism.compile(names)
    mob = actuation_mobility(lm)
    if len(names) != mob:
        word = "too many" if len(names) > mob else "too few"
        raise InputError(f"{word} actuated joints: {list(names)} are {len(names)}, but the mechanism's mobility "
                         f"(nq − rank Φ_q at an assembled configuration) is {mob}")
    return lm


# ----------------------------------------------------------------------------- solve
def _failure(lm, qa, r, it, conv, stalled, tol):
    """The NoAssemblyError / ConvergenceError of the first failed sample, naming its residual."""
    bad = np.argwhere(~np.atleast_1d(conv))
    idx = tuple(bad[0]) if np.ndim(conv) else ()
    r0 = float(np.asarray(r)[idx])
    vals = {k: float(np.asarray(qa)[idx + (i,)]) for i, k in enumerate(lm.actuated_names)}
    where = f" (sample {idx}, {int(np.sum(~conv))} of {np.size(conv)} failed)" if np.ndim(conv) else ""
    if np.asarray(stalled)[idx]:
        return NoAssemblyError(f"no assembly for actuated values {vals}{where}: the loop-closure residual "
                               f"stalls at |Φ|∞ = {r0:.3g} > tol {tol:g} at a least-squares minimum "
                               "(the loops cannot close from this guess; assembly_modes searches many starts)")
    return ConvergenceError(f"loop-closure solve did not converge for actuated values {vals}{where}: "
                            f"|Φ|∞ = {r0:.3g} after {int(np.asarray(it)[idx])} iterations (tol {tol:g})")


def solve(mechanism, actuated: Mapping, guess=None, *, tol: float = 1e-12, max_iter: int = 60,
          raise_on_failure: bool = True, fast: bool | None = None) -> LoopSolution:
    """Solve Φ(q_a, q_p) = 0 for the passive coordinates, batched over the actuated values.

    ``actuated`` maps each actuated joint (or driven distance) to a value or an array
    (a batch, shapes broadcast); ``guess`` is None (the mechanism's ``home``), a mapping
    of joint names, a previous :class:`~linkwork.loops.LoopSolution` or a full coordinate
    array; it selects the assembly mode — a previous solution of nearby inputs (a warm
    start along a trajectory) typically converges in 2 iterations.  A mapping that names
    only some passive coordinates means "near these": the others are completed with the
    named ones held (:func:`complete_guess`) before all are released.  Damped Newton
    (:func:`levenberg_marquardt`) per sample:

        (Φ_pᵀ Φ_p + μ D) Δq_p = −Φ_pᵀ Φ

    Each sample converges on its own (its μ, its iteration count) and leaves the batch
    when |Φ|∞ ≤ ``tol`` (rows in units of the mechanism's length scale: the unit residual,
    :mod:`linkwork.loops.scaling`).  ``fast``: None (default) evaluates Φ and Φ_q with the compiled
    engine when the mechanism is numeric and Numba is installed, False with the NumPy
    reference (the same iterates to rounding), True requires the compiled engine.

    Returns a :class:`~linkwork.loops.LoopSolution` with ``residual``, ``iterations`` and
    ``converged`` per sample.  A sample that fails raises :class:`NoAssemblyError` (the
    residual stalled at a least-squares minimum > 0: no assembly from this start) or
    :class:`~linkwork.errors.ConvergenceError`, both naming the residual — unless
    ``raise_on_failure=False``.

    >>> import numpy as np
    >>> from linkwork.mechanisms.parallel import slider_crank
    >>> sol = solve(slider_crank(1.0, 3.0), {"theta": np.array([0.0, np.pi / 2])})     # a batch of two
    >>> sol.q["s"].round(9).tolist()                                     # r cos θ + √(l² − r² sin² θ)
    [4.0, 2.828427125]
    """
    check_options("solve", tol=tol, max_iter=max_iter)
    lm = resolve_actuated(mechanism, actuated)
    qa = lm.actuated_values(actuated, "actuated")
    g = lm.guess_vector(guess)
    try:
        batch = np.broadcast_shapes(qa.shape[:-1], g.shape[:-1])
    except ValueError:
        raise InputError(f"solve: the guess's batch shape {g.shape[:-1]} does not broadcast with the actuated "
                         f"values' {qa.shape[:-1]}") from None
    q0 = np.array(np.broadcast_to(g, batch + (lm.tree.nq,)), dtype=float)
    q0[..., list(lm.actuated)] = np.broadcast_to(qa, batch + (len(lm.actuated),))
    q0, it0 = complete_guess(lm, q0, guess, tol, max_iter, fast)
    q, r, it, conv, stalled = levenberg_marquardt(lm, q0, lm.passive, tol, max_iter, fast)
    it = it + it0
    if raise_on_failure and not np.all(conv):
        raise _failure(lm, qa, r, it, conv, stalled, tol)
    return LoopSolution(lm, q, r, it, conv)


def guess_columns(lm: LoopModel, guess: Mapping) -> list:
    """The tree coordinates (columns of q) that a guess mapping names (a multi-coordinate joint: all its
    coordinates; a cut joint names none).

    >>> from linkwork.mechanisms.parallel import three_rps
    >>> guess_columns(three_rps(0.7, 1.0).compile(), {"theta1": 1.2, "s1": [0, 0, 0]})
    [0, 6, 7, 8]
    """
    by_joint = {j.name: j.coord_names for j in lm.tree_joints if j.dof > 1}
    cols: set = set()
    for k in guess:
        names = (k,) if k in lm.q_names else by_joint.get(k, ())
        cols.update(lm.q_names.index(n) for n in names)
    return sorted(cols)


def complete_guess(lm: LoopModel, q0, guess, tol: float, max_iter: int, fast=None):
    """(q0, iterations): a guess mapping that names only some passive coordinates is completed first —
    the named ones held at their guessed values (as if actuated) while the others are solved in the
    least-squares sense, min |Φ|² over the unnamed q_p — so that releasing them all then converges to
    the assembly mode nearest to the named values, not to whatever the unnamed zeros/home select.
    A guess that is not a mapping, or names all or none of the passive coordinates, is unchanged.

    >>> from linkwork.mechanisms.parallel import three_rps
    >>> lm = three_rps(0.7, 1.0).compile()
    >>> q0 = lm.guess_vector({"theta1": 1.2, "theta2": 1.3, "theta3": 0.2, "l1": 1.2, "l2": 1.0, "l3": 0.8})
    >>> q1, it = complete_guess(lm, q0, {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2}, 1e-12, 60)
    >>> q1[[0, 2, 4]].tolist(), bool(abs(lm.phi(q1)).max() < abs(lm.phi(q0)).max())   # θ held, Φ reduced
    ([1.2, 1.3, 0.2], True)
    """
    if not isinstance(guess, Mapping):
        return q0, 0
    named = set(guess_columns(lm, guess))
    free = [c for c in lm.passive if c not in named]
    if not free or len(free) == len(lm.passive):
        return q0, 0
    q1, _, it, _, _ = levenberg_marquardt(lm, q0, free, tol, min(max_iter, COMPLETION_ITER), fast)
    return q1, it


def _wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


def _config_key(q: np.ndarray, lm: LoopModel) -> np.ndarray:
    """Every body's pose (positions over the length scale) as one vector per configuration."""
    kin = lm.tree_kinematics(q)
    return np.concatenate([kin.p_WB.reshape(kin.p_WB.shape[:-2] + (-1,)) / lm.scale,
                           kin.R_WB.reshape(kin.R_WB.shape[:-3] + (-1,))], -1)


def canonical(lm: LoopModel, q: np.ndarray) -> np.ndarray:
    """Revolute coordinates wrapped to (−π, π], |b| ≤ π/2 for x-y-z spherical joints, |l| for driven
    distances (only l² enters Φ: ±l is one configuration).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> lm = four_bar(4.0, 1.0, 3.0, 3.5).compile()
    >>> canonical(lm, np.array([7.0, -4.0, 3.0])).round(6).tolist()        # angles wrapped to (−π, π]
    [0.716815, 2.283185, 3.0]
    """
    q = np.array(q, dtype=float, copy=True)
    for j in lm.tree_joints:
        if j.type == "spherical":
            c = [lm.q_names.index(n) for n in j.coord_names]
            b = _wrap(q[..., c[1]])
            flip = np.abs(b) > np.pi / 2
            q[..., c[0]] = np.where(flip, q[..., c[0]] + np.pi, q[..., c[0]])
            q[..., c[1]] = np.where(flip, np.pi - b, b)
            q[..., c[2]] = np.where(flip, q[..., c[2]] + np.pi, q[..., c[2]])
    for i, k in enumerate(lm.coordinate_kinds()):
        if k == "R":
            q[..., i] = _wrap(q[..., i])
    for d in lm.lengths:
        i = lm.q_names.index(d)
        q[..., i] = np.abs(q[..., i])
    return q


@dataclass(frozen=True)
class ModesReport:
    """How a list of assembly modes was found, and how far it can be trusted.

    ``method`` ``"multistart"`` or ``"homotopy"``; ``complete``: the list is every real mode (homotopy
    with every path accounted for; multistart: always False); ``modes`` the modes listed; ``distinct``
    ``"output"`` (distinct poses of the ``output`` frame) or ``"configuration"`` (of every body);
    multistart: ``n_starts``, ``seed``, ``converged`` (starts that closed the loops); homotopy: the path
    counts (``paths`` tracked = finite_paths + extraneous + at_infinity + failed; ``finite`` distinct
    complex solutions, ``real``, ``singular``, ``path_jumps``, ``certified``) and ``mode_certified``
    (Smale's α-test per listed mode), ``start`` (the homotopy's start system: "total_degree" or
    "parameter") and ``start_set`` (for "parameter": how the start set was made, a dict of
    :func:`linkwork.loops.polynomial.start_set_info`); ``note``: why the default homotopy was not used;
    fields that do not apply are None.

    >>> r = ModesReport("multistart", False, 2, "output", "rocker", n_starts=40, seed=0, converged=40)
    >>> r.summary()
    'multistart: 40 starts, 2 distinct modes — may be incomplete'
    """

    method: str
    complete: bool
    modes: int
    distinct: str
    output: str | None
    n_starts: int | None = None
    seed: int | None = None
    converged: int | None = None
    paths: int | None = None
    finite_paths: int | None = None
    finite: int | None = None
    real: int | None = None
    at_infinity: int | None = None
    singular: int | None = None
    failed: int | None = None
    extraneous: int | None = None
    path_jumps: int | None = None
    certified: int | None = None
    mode_certified: tuple | None = None
    start: str | None = None
    start_set: dict | None = None
    note: str | None = None

    def summary(self) -> str:
        """One line: what was searched and what was found (never "all" for multistart)."""
        if self.method == "multistart":
            return (f"multistart: {self.n_starts} starts, {self.modes} distinct modes — may be incomplete"
                    + (f" ({self.note})" if self.note else ""))
        how = ""
        if self.start_set and self.start_set.get("method") == "monodromy":
            how = (f" (start set of {self.start_set['solutions']} {self.start_set['classes']} classes by monodromy, "
                   f"stable over its last 10 loops)")
        return (f"homotopy: {self.paths} paths tracked, {self.finite} complex solutions, {self.real} real, "
                f"{self.modes} distinct modes — " + ("complete" if self.complete else "may be incomplete") + how)

    def as_dict(self) -> dict:
        """The report as plain JSON values (``mode_certified`` a list or None)."""
        d = {f: getattr(self, f) for f in self.__dataclass_fields__}
        d["mode_certified"] = None if self.mode_certified is None else list(self.mode_certified)
        return d


class AssemblyModes(list):
    """The real assembly modes found (a list of :class:`~linkwork.loops.LoopSolution`, the order of
    :func:`assembly_modes`), with ``modes_report``: a :class:`ModesReport` (both methods)."""

    modes_report: ModesReport


def mode_keys(lm: LoopModel, q: np.ndarray, frame: str | None) -> np.ndarray:
    """(k, m) one vector per configuration q (k, nq): [p_WF / s, R_WF] of ``frame`` (s the length
    scale), or of every body when ``frame`` is None — equal keys, one physical configuration."""
    kin = lm.tree_kinematics(q)
    if frame is None:
        return _config_key(q, lm)
    f = lm.frame_motion(kin, frame)
    return np.concatenate([np.reshape(f.p_WF, (len(q), -1)) / lm.scale, np.reshape(f.R_WF, (len(q), -1))], -1)


def distinct_modes(lm: LoopModel, q: np.ndarray, frame: str | None, tol: float = 1e-6) -> list:
    """Indices of the first configuration of q (k, nq), in order, of each distinct key
    (:func:`mode_keys`: differing by more than ``tol``, relative to the length scale)."""
    keys = mode_keys(lm, q, frame)
    keep: list[int] = []
    for i in range(len(q)):
        if all(np.abs(keys[i] - keys[j]).max() > tol for j in keep):
            keep.append(i)
    return keep


def _distinct_frame(lm: LoopModel, distinct: str):
    if distinct not in ("output", "configuration"):
        raise InputError(f"assembly_modes: distinct must be 'output' or 'configuration', got {distinct!r}")
    return output_frame(lm) if distinct == "output" else None


def _homotopy(mechanism, lm, actuated, seed, distinct):
    from .polynomial import homotopy_modes
    found = homotopy_modes(mechanism, actuated, seed=seed, distinct=distinct)
    frame = _distinct_frame(lm, distinct)
    q = np.stack([s.q_tree for s in found])
    order = np.lexsort(np.round(canonical(lm, q), 6).T[::-1])              # the multistart's order
    keep = [int(order[k]) for k in distinct_modes(lm, q[order], frame, 1e-8)]
    out = type(found)(found[k] for k in keep)
    cert = tuple(found.report["mode_certified"][k] for k in keep)
    out.report = dict(found.report, modes=len(keep), mode_certified=list(cert))
    out.result = found.result
    counts = {k: int(found.report[k]) for k in ("paths", "finite_paths", "finite", "real", "at_infinity",
                                                "singular", "failed", "extraneous", "path_jumps", "certified")}
    out.modes_report = ModesReport("homotopy", bool(found.report["complete"]), len(keep), distinct, frame,
                                   seed=seed, mode_certified=cert, start=found.report.get("start"),
                                   start_set=found.report.get("start_set"), **counts)
    return out


def assembly_modes(mechanism, actuated: Mapping, *, n_starts: int | None = None, seed: int = 0,
                   tol: float = 1e-12, max_iter: int = 80, method: str | None = None,
                   distinct: str = "output") -> list:
    """The real assembly modes found for one set of actuated values: an :class:`AssemblyModes` list of
    LoopSolution, with ``modes_report`` (a :class:`ModesReport`: how they were found, whether complete).

    ``distinct="output"`` (default) counts physical configurations: distinct poses of the output frame
    (:func:`output_frame`: the mechanism's ``output``, else its ``platform``), so coordinate doubles and
    universal-joint flips (a leg turned by π about its axis) count once; ``"configuration"`` lists every
    variant with a distinct pose of any body.  Keys compare to 1e-6 of the length scale.

    ``method``: by default ``"homotopy"`` — complete — unless ``n_starts`` is given (then
    ``"multistart"``); a mechanism whose closure has no polynomial form (symbolic lengths, a joint that is
    not polynomial in cos, sin and its displacement) gets multistart, and its report's ``note`` says why.

    ``method="homotopy"``: every mode by polynomial homotopy, with a report of how every path ended
    (:func:`linkwork.loops.polynomial.homotopy_modes`; large mechanisms by monodromy, docs/homotopy.md); the
    result also keeps its ``report`` dict.

    ``method="multistart"``: ``n_starts`` (default 200) seeded random passive starts are solved in one batch; converged
    ones are deduplicated, verified by residual, put in canonical coordinates (angles in (−π, π]) and
    sorted — the same seed gives the same list.  Never a proof that all were found: its report says
    ``complete=False``.  Raises :class:`NoAssemblyError` if no start closes the loops.

    >>> from linkwork.mechanisms.parallel import slider_crank
    >>> modes = assembly_modes(slider_crank(1.0, 3.0), {"theta": 0.0}, n_starts=20)
    >>> sorted(round(float(s.q["s"]), 9) for s in modes)                      # the slider right or left
    [-2.0, 4.0]
    >>> modes.modes_report.complete, modes.modes_report.summary()
    (False, 'multistart: 20 starts, 2 distinct modes — may be incomplete')
    """
    check_options("assembly_modes", n_starts=n_starts, seed=seed, tol=tol, max_iter=max_iter)
    chosen = method is not None
    method = method if chosen else ("multistart" if n_starts is not None else "homotopy")
    n_starts = 200 if n_starts is None else int(n_starts)
    if method not in ("multistart", "homotopy"):
        raise InputError(f"assembly_modes: method must be 'multistart' or 'homotopy', got {method!r}")
    lm = resolve_actuated(mechanism, actuated)
    frame = _distinct_frame(lm, distinct)
    note = None
    if method == "homotopy" and not chosen and lm.tree.is_symbolic:
        method, note = "multistart", "homotopy needs numeric lengths (this mechanism is symbolic)"
    if method == "homotopy" and not chosen and not (lm.n_constraints and lm.passive):
        method, note = "multistart", "no closure equation in a passive coordinate: one configuration"
    if method == "homotopy":
        try:
            return _homotopy(mechanism, lm, actuated, seed, distinct)
        except ModelError as e:                 # no polynomial form: say so, and search by multistart
            if chosen:
                raise
            note = f"no polynomial form of the closure ({e}); multistart used"
    qa = lm.actuated_values(actuated, "actuated")
    if qa.ndim != 1:
        raise InputError("assembly_modes takes one set of actuated values (scalars), not a batch")
    rng = np.random.default_rng(seed)
    q0 = np.zeros((n_starts, lm.tree.nq))
    q0[:, list(lm.passive)] = lm.random_passive(rng, (n_starts,))
    q0[:, list(lm.actuated)] = qa
    q, r, it, conv, _ = levenberg_marquardt(lm, q0, lm.passive, tol, max_iter)
    if not np.any(conv):
        raise NoAssemblyError(f"no assembly mode for actuated values {dict(zip(lm.actuated_names, qa.tolist()))}: "
                              f"none of {n_starts} seeded starts closes the loops (smallest |Φ|∞ = {r.min():.3g})")
    q = canonical(lm, q[conv])
    order = np.lexsort(np.round(q, 6).T[::-1])
    modes = [int(order[k]) for k in distinct_modes(lm, q[order], frame)]
    qm, r, it, ok, _ = levenberg_marquardt(lm, q[modes], lm.passive, tol, 5)      # polish and verify
    out = AssemblyModes(LoopSolution(lm, qm[k], r[k], it[k], ok[k]) for k in range(len(modes)) if ok[k])
    out.modes_report = ModesReport("multistart", False, len(out), distinct, frame, n_starts=n_starts,
                                   seed=seed, converged=int(conv.sum()), note=note)
    return out
