"""Parameter homotopy from a cached generic instance: track only the paths that can end finite.

A family F(x; p) of polynomial systems (exponents E shared, coefficients C(p) holomorphic in the
parameters p ∈ ℂᵏ) has, for p outside a proper analytic subset (the discriminant), the same number N of
isolated finite solutions; the *start set* is the N solutions at one random complex p_g.  For the
user's parameters p_u the homotopy (Morgan & Sommese, *Coefficient-parameter polynomial continuation*,
1989; Sommese & Wampler 2005, ch. 7)

    H(x, t) = F(x; p(s(t))),   p(s) = (1 − s) p_u + s p_g,   s(t) = γ t / (1 + (γ − 1) t),

is tracked from the start set at t = 1 to t = 0 (s(1) = 1, s(0) = 0).  First with γ = 1, the straight
segment [p_u, p_g]: the discriminant is a complex hypersurface (real codimension 2), so for almost every
p_g the segment misses it for t ∈ (0, 1] and every isolated solution of F(x; p_u) is the end of a path
(Morgan & Sommese's theorem; HomotopyContinuation.jl's default).  A retry (``seed`` ≠ 0,
:func:`segment_gamma`) bends the segment into an arc, γ = e^{iθ} with |θ| ≤ π/4 (the gamma trick): a
different path between the same end points.  Wide arcs cost more and can fail — γ near −1 swings p(s) far
out (s → ∞ as γ → −1 at t = ½): on the Stewart–Gough platform random γ on the whole circle took 1.0–2.8×
the steps of γ = 1, and for the general 6R family (angles among its parameters: cos and sin of a far
complex angle overflow) whole edges failed.  Monodromy's edges take arcs within ±135° (:func:`wide_gamma`),
and every homotopy here moves the target's angles by whole turns to within π of the start's
(:func:`nearest_turns`: the same systems, a shorter segment).
N paths instead of the total degree Π d_i (3-RPR: 6 instead of 256).  Tracking is projective (the
degrees d of the generic system), with the predictor–corrector of :func:`~linkwork.homotopy.tracker.track`;
H_t = F^h(X; ∂C/∂t), ∂C/∂t = (central difference of C along dp/dt) — only the predictor uses it.
Each row of the squared-up system is divided by its largest |coefficient| at p_u (constant in t).

**Completeness rests on the start set**: it is made by the total-degree homotopy at p_g twice, with
two γ's and patches (seeds 0 and 1); it is accepted only if neither run failed, jumped or ended
singular and both found the same solutions (the stabilisation evidence).  :func:`cached_start_set` stores
it on disk (``cache_dir()/homotopy``, an ``.npz`` of complex arrays read with ``allow_pickle=False``, its
key and a SHA-256 checksum checked on load; a corrupt or mismatched file is discarded with a warning).

>>> E = np.array([[2], [0]])                                        # x² − p
>>> fam = ParameterFamily(E, lambda P: np.stack([np.ones(len(P)), -P[:, 0]], -1)[:, None, :], 1)
>>> st = build_start_set(fam, np.array([0.3 + 0.8j]))
>>> len(st.solutions), st.counts.tolist()                           # 2 solutions, twice, of 2 paths
(2, [2, 2, 2])
>>> [r] = track_parameters(fam, st, np.array([[4.0]]))
>>> sorted(np.round(r.solutions[:, 0].real, 12).tolist()), r.counts["paths"], r.complete
([-2.0, 2.0], 2, True)
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from ..engines.generated_source import cache_dir
from ..errors import ConvergenceError, InputError
from .compiled import AtomHomotopy, track_compiled
from .endgame import endgame_runner
from .evaluation import use_homotopy
from .newton import newton_compiled
from .solve import end_points, normalise_rows, solve_polynomials, square_up_coefficients, summarise_batch
from .system import PolySystem
from .tracker import projective_starts, projective_terms, random_patch, track

__all__ = ["ParameterFamily", "StartSet", "build_start_set", "track_parameters", "rebased", "structure_key",
           "start_set_path", "save_start_set", "load_start_set", "cached_start_set", "START_SET_VERSION",
           "segment_gamma", "wide_gamma", "nearest_turns", "WIDE_ARC"]

#: bump when the start-set file's layout or its construction changes (old files then do not match); 2: the
#: tracker's step rules changed (sets built by older trackers could be incomplete: a 6R set held 10 of 32)
START_SET_VERSION = 2


@dataclass(frozen=True)
class ParameterFamily:
    """F(x; p) = C(p) · x^E: ``exponents`` E (T, n), ``coefficients`` a function P (N, k) complex →
    C (N, m, T) complex (holomorphic in P), ``n_params`` k; ``atoms`` None or the same C(p) as an
    :class:`~linkwork.homotopy.compiled.AtomForm` (polynomials in cos p_j, sin p_j of angles and p_j of
    the others) — then :func:`track_parameters` runs the compiled tracker."""

    exponents: np.ndarray
    coefficients: Callable
    n_params: int
    atoms: object = None

    def system(self, P) -> PolySystem:
        """The PolySystem of parameter sets P (B, k) (B coefficient groups)."""
        return PolySystem(self.exponents, self.coefficients(np.atleast_2d(np.asarray(P, dtype=complex))))


@dataclass(frozen=True)
class StartSet:
    """The finite solutions (S, n) of a family at its generic parameters ``p_generic`` (k,), ``counts``
    [S, the second run's count, total-degree paths per run], ``key`` (its structure hash, "" if none)
    and ``source`` ("built" or "disk")."""

    solutions: np.ndarray
    p_generic: np.ndarray
    counts: np.ndarray
    key: str = ""
    source: str = "built"


def _same_points(a, b, tol: float = 1e-6) -> bool:
    if a.shape != b.shape:
        return False
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1) <= tol * (1 + np.linalg.norm(a, axis=1))[:, None]
    return bool(d.any(1).all() and d.any(0).all())


def build_start_set(family: ParameterFamily, p_generic, *, seeds=(0, 1), max_paths: int = 20000) -> StartSet:
    """The start set at ``p_generic`` by the total-degree homotopy, run once per seed (different γ and
    patch); ConvergenceError unless every run is complete (no failed path, no jump), has no singular
    solution, and all runs give the same solutions."""
    p = np.asarray(p_generic, dtype=complex).reshape(family.n_params)
    F = family.system(p[None])
    runs = [solve_polynomials(F, seed=s, max_paths=max_paths) for s in seeds]
    for s, r in zip(seeds, runs):
        if not r.complete or r.counts["singular"]:
            raise ConvergenceError(f"the generic instance's total-degree solve (seed {s}) is not clean: counts "
                                   f"{r.counts}; residual {float(np.max(r.residuals, initial=0.0)):.3g}")
    if not all(_same_points(runs[0].solutions, r.solutions) for r in runs[1:]):
        raise ConvergenceError("the generic start set did not stabilise: counts "
                               f"{[r.counts['finite'] for r in runs]} over seeds {list(seeds)}")
    counts = np.array([runs[0].counts["finite"], runs[-1].counts["finite"], runs[0].counts["paths"]], np.int64)
    return StartSet(runs[0].solutions.astype(complex), p, counts)


def _evaluator(family, d, patch, Pu, pg, w, gamma, squared):
    """evaluate(X, t, group) → (H, H_X, H_t) of the parameter homotopy (see the module)."""
    E = family.exponents

    def coeffs(P, g):
        return squared(family.coefficients(P)) / w[g]

    def evaluate(X, t, g):
        den = 1.0 + (gamma - 1.0) * t
        s, ds = gamma * t / den, gamma / den ** 2
        P = (1.0 - s)[:, None] * Pu[g] + s[:, None] * pg
        v = (pg - Pu[g]) * ds[:, None]                                      # dp/dt
        nv = np.maximum(np.linalg.norm(v, axis=1), 1e-300)
        h = (1e-6 * np.maximum(np.linalg.norm(P, axis=1), np.linalg.norm(pg)) / nv)[:, None]
        Ct = (coeffs(P + h * v, g) - coeffs(P - h * v, g)) / (2.0 * h[:, :, None])
        f, J, ft = projective_terms(E, d, X, coeffs(P, g), Ct)
        H = np.concatenate([f, (X @ patch - 1.0)[:, None]], 1)
        HX = np.concatenate([J, np.broadcast_to(patch, (len(X), 1, len(patch)))], 1)
        Ht = np.concatenate([ft, np.zeros((len(X), 1))], 1)
        return H, HX, Ht

    return evaluate


#: the step rules of a retry (:func:`~linkwork.homotopy.solve.with_retries`): the total-degree homotopy's
#: careful start (first step 0.05, at most 0.5) where the first try starts at half the segment, and the
#: strict corrector (tracker eq. (2) is the first try's)
RETRY_STEPS = dict(first_step=0.05, max_step=0.5, corrector="strict")


def segment_gamma(seed: int) -> complex:
    """γ of the parameter segment's arc: 1 (the straight segment) for seed 0, else e^{iθ}, θ uniform in
    [−π/4, π/4] (seeded): another path between the same end points, for a retry.  (Monodromy edges take
    wider arcs: :func:`wide_gamma`.)

    >>> segment_gamma(0), round(abs(segment_gamma(3)), 12), bool(abs(np.angle(segment_gamma(3))) <= np.pi / 4)
    (1.0, 1.0, True)
    """
    if seed == 0:
        return 1.0
    return complex(np.exp(1j * (np.random.default_rng(seed + 104729).random() - 0.5) * np.pi / 2))


#: the monodromy edges' arcs: γ = e^{iθ}, |θ| ≤ WIDE_ARC — wide for the loops' variety, short of the
#: half turn where s(t) runs off to ∞ (max |s| = 1 at |θ| ≤ π/2, ≈ 1.5 at 3π/4, 2.7 at 0.88π)
WIDE_ARC = 0.75 * np.pi


def wide_gamma(seed: int) -> complex:
    """γ = e^{iθ}, θ uniform on [−WIDE_ARC, WIDE_ARC] (seeded): the monodromy edges' arcs.  On the
    whole circle (before), a γ near −1 took p(s) out to 2–3 × the segment's length, and for the general
    6R family's angles (cos, sin of p(s)) to coefficients of e^{10}: 27 to 30 of 30 paths of an edge ran
    to ‖x‖ ~ 10⁴ and failed.

    >>> g = wide_gamma(5)
    >>> round(abs(g), 12), bool(abs(np.angle(g)) <= WIDE_ARC)
    (1.0, True)
    """
    u = np.random.default_rng(seed + 104729).random()
    return complex(np.exp(1j * WIDE_ARC * (2.0 * u - 1.0)))


def nearest_turns(family: ParameterFamily, p_from, P) -> np.ndarray:
    """P (B, k) with each angle parameter moved by whole turns to within π of p_from's (in its real
    part): the same systems (an angle enters by its cos and sin, :class:`~.compiled.AtomForm`), and the
    segment between them no longer than it need be — a generic point's angles are anywhere in [0, 2π),
    the user's in (−π, π].  P unchanged for a family without atoms (no angles known).

    >>> fam = ParameterFamily(np.zeros((1, 1), np.int64), None, 2, (None, None, np.array([False, True])))
    >>> nearest_turns(fam, np.array([0.0, 6.0]), np.array([[7.0, 0.5 + 1j]])).round(6).tolist()
    [[(7+0j), (6.783185+1j)]]
    """
    P = np.array(P, dtype=complex)
    if family.atoms is None:
        return P
    ang = np.asarray(family.atoms[2], bool)
    turns = np.round((P.real - np.asarray(p_from).real) / (2 * np.pi)) * ang
    return P - 2 * np.pi * turns


def track_parameters(family: ParameterFamily, start: StartSet, P_user, *, seed: int = 0, tol: float = 1e-8,
                     residual_tol: float = 1e-8, real_tol: float = 1e-8, singular_tol: float = 1e-6,
                     merge_tol: float = 1e-6, infinity_tol: float = 1e-6, max_steps: int = 20000,
                     gamma: complex | None = None, first_step: float = 0.5, max_step: float = 1.0,
                     corrector: str = "estimate") -> list:
    """One :class:`~linkwork.homotopy.HomotopyResult` per parameter set in ``P_user`` (B, k): the start
    set's paths tracked to every set in one batch (B × S paths); ``seed`` fixes γ (:func:`segment_gamma`,
    unless ``gamma`` is given),
    the patch and the squaring-up matrix; tolerances as in :func:`~linkwork.homotopy.solve_polynomials`.
    The first step is half the segment and a step may be all of it (``first_step``, ``max_step``; the
    tracker's step rule (1) then adapts): a parameter path from a generic start is short and well
    conditioned, and starting at the total-degree homotopy's 0.05 spent 5 of its ≈ 6.4 steps growing
    the step (Stewart–Gough, 300 instances: 6.8 → 4.9 step attempts per path, all complete, no retry).
    The corrections stop on their a-posteriori bound (``corrector="estimate"``, eq. (2) of
    :mod:`~linkwork.homotopy.tracker`, above t = 0.1: Stewart–Gough 26.7 → 22.8 evaluations per path); a retry of an
    instance takes :data:`RETRY_STEPS` with its new γ — smaller steps and the strict rule.  With
    ``family.atoms`` the compiled kernel tracks (H_t analytic), else the NumPy loop (H_t by differences).
    Every start solution is a root of the whole system, so its path ends at one (its continuation): a
    path ending at a root of the squared-up system only (``counts["extraneous"]``) has jumped, and the
    result is not ``complete`` (its retry tracks the instance again) — the general 6R family's did, on
    4 corrections a step, and was counted complete with 15 of its 16 solutions."""
    Pu = np.atleast_2d(np.asarray(P_user, dtype=complex))
    if Pu.shape[-1] != family.n_params or Pu.ndim != 2:
        raise InputError(f"track_parameters: parameter sets (B, {family.n_params}) needed, got {np.shape(P_user)}")
    pg = np.asarray(start.p_generic, dtype=complex)
    Cg = family.coefficients(pg[None])
    n = family.exponents.shape[1]
    if Cg.shape[1] < n:
        raise InputError(f"{Cg.shape[1]} equations in {n} unknowns: solutions are not isolated")
    d_full = PolySystem(family.exponents, Cg).degrees

    def squared(C):
        return square_up_coefficients(C, d_full, n, seed)

    d = PolySystem(family.exponents, squared(Cg)).degrees
    Cu = family.coefficients(Pu)
    Csq = squared(Cu)
    w = np.abs(Csq).max(-1, keepdims=True)
    w = np.where(w > 0, w, 1.0)
    Pu = nearest_turns(family, pg, Pu)                              # the same systems, a shorter way
    B, S = len(Pu), len(start.solutions)
    patch = random_patch(n + 1, seed)
    gamma = segment_gamma(seed) if gamma is None else complex(gamma)
    X0 = np.tile(projective_starts(start.solutions, patch), (B, 1))
    if family.atoms is None:                                        # the NumPy reference loop
        ev, newton = _evaluator(family, d, patch, Pu, pg, w, gamma, squared), None

        def run(X, g, **kw):
            return track(ev, X, g, **kw)
    else:                                                           # compiled: C(t) from the atom form
        Eu, K, ang = family.atoms
        hom = AtomHomotopy(family.exponents, d, Eu, ang, squared(K)[None], np.zeros(B, np.int64), Pu, pg, w[..., 0],
                           gamma, patch)
        ev = hom.evaluate

        def newton(X, g):
            return newton_compiled(hom, X, g)

        def run(X, g, **kw):
            return track_compiled(hom, X, g, **kw)

    def trk(X, a, b, g, tol, rule="strict"):                      # the endgame's runs: strict
        out = run(X, g, tol=tol, infinity_tol=infinity_tol, max_steps=max_steps, t_start=a, t_end=b,
                  first_step=first_step, max_step=max_step, corrector=rule)
        return out[0], out[2]
    group = np.repeat(np.arange(B), S)
    X, status = trk(X0, 1.0, 0.0, group, tol, corrector)
    opts = dict(residual_tol=residual_tol, real_tol=real_tol, singular_tol=singular_tol, merge_tol=merge_tol,
                infinity_tol=infinity_tol)
    Fsq = PolySystem(family.exponents, Csq / w)
    if family.atoms is not None:                                    # the summary evaluates on the tracking structure
        use_homotopy(Fsq, hom)
    x, kind = end_points(Fsq, X, status, patch, opts, group, ev, endgame_runner(trk, ev, X0, group), newton)
    out = summarise_batch(Fsq, PolySystem(family.exponents, normalise_rows(Cu)), (x, kind), opts, S, B)
    return [replace(r, complete=r.complete and r.counts["extraneous"] == 0) for r in out]


def rebased(fam: ParameterFamily, st: StartSet, p, tries: int = 3) -> StartSet:
    """The start set ``st`` carried to the parameter point p (k,) — for a mechanism a generic point of its own
    size, where monodromy's p₀ is wherever its seed's Gauss–Newton left it (the 6-UPS Stewart–Gough's had
    a leg length of 0.17i: start solutions with ‖x‖ ~ 10²–10³, every solve's paths 18 steps long in the
    median) — if every path arrives, at as many distinct solutions (strict corrector, the retries' step
    rules; another γ up to ``tries`` times); else ``st``.

    >>> def coefficients(P):                                     # x² − p
    ...     P = np.atleast_2d(P)
    ...     return np.stack([np.ones(len(P)), -P[:, 0]], -1)[:, None]
    >>> fam = ParameterFamily(np.array([[2], [0]]), coefficients, 1)
    >>> st = StartSet(np.array([[1.0 + 0j], [-1.0]]), np.array([1.0 + 0j]), np.zeros(3, np.int64))
    >>> moved = rebased(fam, st, np.array([4.0 + 1j]))
    >>> np.round(moved.solutions[:, 0] ** 2, 10).tolist(), moved.p_generic.tolist()
    ([(4+1j), (4+1j)], [(4+1j)])
    """
    for k in range(tries):
        [r] = track_parameters(fam, st, np.asarray(p, complex)[None], seed=k, **RETRY_STEPS)
        if r.complete and r.counts["finite"] == len(st.solutions):
            return StartSet(np.array(r.solutions, complex), np.asarray(p, complex), st.counts)
    return st


def structure_key(*parts) -> str:
    """SHA-256 (hex) of arrays and strings (their dtype, shape and bytes) and START_SET_VERSION."""
    h = hashlib.sha256(f"linkwork-start-set-{START_SET_VERSION}".encode())
    for p in parts:
        a = np.ascontiguousarray(p) if not isinstance(p, str) else None
        h.update(p.encode() if a is None else f"{a.dtype.str}{a.shape}".encode() + a.tobytes())
    return h.hexdigest()


def start_set_path(key: str) -> Path | None:
    """``cache_dir()/homotopy/start-<key>.npz``, or None when there is no writable cache directory."""
    base = cache_dir()
    if base is None:
        return None
    try:
        (base / "homotopy").mkdir(exist_ok=True)
    except OSError:
        return None
    return base / "homotopy" / f"start-{key[:40]}.npz"


def _checksum(key: str, p, sols, counts) -> str:
    return structure_key(key, np.asarray(p, complex), np.asarray(sols, complex), np.asarray(counts, np.int64))


def save_start_set(path: Path, st: StartSet) -> None:
    """Write ``st`` to ``path`` atomically (a temporary file, then a rename): arrays only, no pickle."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, key=np.array(st.key), solutions=st.solutions.astype(complex),
                     p_generic=st.p_generic.astype(complex), counts=st.counts.astype(np.int64),
                     checksum=np.array(_checksum(st.key, st.p_generic, st.solutions, st.counts)))
        os.replace(tmp, path)
    except OSError:
        if os.path.exists(tmp):
            os.unlink(tmp)


def load_start_set(path: Path, key: str, n_vars: int) -> StartSet | None:
    """The start set stored at ``path`` if its key, shapes and checksum are right; else None, after a
    one-line warning (the file is then rebuilt by the caller)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            k, sols, p, counts, ck = (z[f] for f in ("key", "solutions", "p_generic", "counts", "checksum"))
        ok = (str(k) == key and sols.dtype == complex and sols.ndim == 2 and sols.shape[1] == n_vars
              and counts.shape == (3,) and str(ck) == _checksum(key, p, sols, counts))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        ok, why = False, type(e).__name__
    else:
        why = "key or checksum mismatch"
    if not ok:
        warnings.warn(f"linkwork: discarded the homotopy start-set cache file {path.name} ({why}); rebuilding it",
                      stacklevel=3)
        return None
    return StartSet(sols, p, counts, key, "disk")


#: start sets read in this process, by file: (size, mtime) when read, the set (a file changed since is read again)
_LOADED: dict = {}


def cached_start_set(key: str, n_vars: int, build: Callable[[], StartSet]) -> StartSet:
    """The start set of structure ``key``: from the disk cache if a valid file is there (read and checked once
    per process while the file's size and time stay the same: 5 ms a call for a batch's solve), else
    ``build()`` (then stored)."""
    path = start_set_path(key)
    if path is not None and path.exists():
        stat = path.stat()
        seen = _LOADED.get(str(path))
        if seen is not None and seen[0] == (stat.st_size, stat.st_mtime_ns) and seen[1].solutions.shape[1] == n_vars:
            return seen[1]
        st = load_start_set(path, key, n_vars)
        if st is not None:
            if len(_LOADED) >= 32:
                _LOADED.pop(next(iter(_LOADED)))
            _LOADED[str(path)] = ((stat.st_size, stat.st_mtime_ns), st)
            return st
    st = build()
    st = StartSet(st.solutions, st.p_generic, st.counts, key, "built")
    if path is not None:
        save_start_set(path, st)
    return st
