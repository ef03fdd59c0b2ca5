"""The compiled (Numba) path tracker: one kernel for every homotopy of the package.

A homotopy here has one form.  The coefficients of the target are polynomials in parameter atoms
(:mod:`linkwork.homotopy.atoms`: cos p_j, sin p_j of an angle, else p_j),

    C(p) = Σ_u K[u] · Π_a u_a(p)^Eu[u, a]                       (K (Tu, m, T), Eu (Tu, n_atoms)),

and along a path (t from 1 to 0, groups g of paths, k(g) the coefficient set of group g)

    C(t) = ( Σ_u K[k(g), u] · mon_u(u(P(s(t)))) ) / w[g][:, None],   P(s) = (1 − s) Pu[g] + s Pg,
    s(t) = γ t / (1 + (γ − 1) t),     H(X, t) = [F^h(X; C(t)); a · X − 1],

F^h the homogenisation (projective degrees d fixed) of F(x; C) = C · x^E, on the affine patch a · X = 1.
H_t is analytic by the chain rule: dP/dt = (Pg − Pu[g]) ds/dt, du/dP (−sin, cos or 1), dmon/du.

- The **parameter homotopy** (:func:`~linkwork.homotopy.track_parameters`): the family's atoms, K the
  square-up map applied to the family's K (it is linear in the coefficient rows), w the row weights.
- The **total-degree homotopy** (:func:`~linkwork.homotopy.track_paths`), H = (1 − t) F + t γ G: two
  non-angle parameters P = (1 − t, γ t) (Pu = (1, 0), Pg = (0, γ), segment γ = 1 so s = t), Eu the
  identity, K[0] = C_F (on E extended by G's monomials x_i^{d_i} and 1), K[1] = C_G; k(g) = g.

:func:`track_compiled` runs the predictor–corrector of :func:`~linkwork.homotopy.tracker.track` (the
NumPy reference, kept as the oracle of the tests) with exactly its rules, one path per ``numba.prange``
iteration (blocks of 8 paths share a workspace): RK4 on dX/dt = −H_X⁻¹ H_t (k1 the last correction's
velocity, kept after a rejection); at most ``corrector_iters`` Newton corrections, stopping when converged
(‖ΔX‖ ≤ tol ‖X‖), accepted when they converge, contract (‖ΔX_{k+1}‖ ≤ ½ ‖ΔX_k‖) and the first is
≤ max_correction ‖X‖; the next step h · clip(0.9 (ρ/e)^(1/5), ¼, 2) from the first correction
e = ‖ΔX₁‖/‖X‖ (≤ max_step; at least halved on a rejection); the same statuses.  Large batches evaluate
by generated straight-line code (:mod:`~.straight_line`); arrays go borrowed (:mod:`~.borrow`).
Linear systems by Gaussian elimination with partial pivoting (an exactly zero pivot gives NaN, so the
step is rejected, where NumPy's reference would take a least-squares step).  complex128 throughout.
Compiled on first use, with Numba's on-disk cache like the project's other kernels (the first compile
takes 30–70 s on a loaded 2-core machine; a later process loads it in about a second).

>>> import numpy as np
>>> from linkwork.homotopy.system import PolySystem
>>> F = PolySystem(np.array([[2], [0]]), np.array([[1.0, -4.0]]))           # x² − 4
>>> patch = np.array([0.6, 0.8j])
>>> hom = total_degree_homotopy(F, np.exp(0.7j), patch)
>>> X0 = np.array([[1, 1], [1, -1]], complex) / (np.array([[1, 1], [1, -1]]) @ patch)[:, None]
>>> X, t, status, steps, rejected = track_compiled(hom, X0, np.zeros(2, np.int64))
>>> sorted(np.round((X[:, 1] / X[:, 0]).real, 8).tolist()), status.tolist()
([-2.0, 2.0], [1, 1])
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass

import numpy as np

from ..engines.driver import require_numba
from . import elimination
from .elimination import gauss_solve
from ..errors import InputError

__all__ = ["AtomHomotopy", "total_degree_homotopy", "track_compiled", "kernel_parts", "TRACKING", "REACHED", "INFINITY",
           "ENDGAME", "FAILED"]

TRACKING, REACHED, INFINITY, ENDGAME, FAILED = 0, 1, 2, 3, 4

#: corrector="estimate" ends the corrections on their bound only on steps that end above this t; below it
#: (the endgame's zone, where paths end singular or at infinity) the rule is strict
ESTIMATE_UNTIL = 0.1


# ----------------------------------------------------------------------------- the homotopy data
@dataclass(frozen=True, eq=False)
class AtomHomotopy:
    """The homotopy of the module: ``exponents`` E (T, n), projective ``degrees`` d (n,), atom
    ``atom_exponents`` Eu (Tu, n_atoms), ``is_angle`` (k,), ``K`` (nK, Tu, n, T), ``kidx`` (B,) each
    group's coefficient set, ``Pu`` (B, k), ``Pg`` (k,), row weights ``w`` (B, n), segment ``gamma``,
    ``patch`` a (n + 1,).  ``arrays`` (set on construction) is the kernel's tuple of contiguous arrays."""

    exponents: np.ndarray
    degrees: np.ndarray
    atom_exponents: np.ndarray
    is_angle: np.ndarray
    K: np.ndarray
    kidx: np.ndarray
    Pu: np.ndarray
    Pg: np.ndarray
    w: np.ndarray
    gamma: complex
    patch: np.ndarray

    def __post_init__(self):
        E = np.ascontiguousarray(self.exponents, np.int64)
        K = np.asarray(self.K, complex)
        n = E.shape[1]
        Pu = np.atleast_2d(np.asarray(self.Pu, complex))
        if K.ndim != 4 or K.shape[2] != n or K.shape[3] != E.shape[0] or len(self.degrees) != n:
            raise InputError(f"AtomHomotopy: K (nK, Tu, {n}, {E.shape[0]}) and {n} degrees needed, "
                             f"got {K.shape} and {len(self.degrees)}")
        if np.shape(self.w) != (len(Pu), n) or np.shape(self.patch) != (n + 1,) or len(self.kidx) != len(Pu):
            raise InputError("AtomHomotopy: w (B, n), kidx (B,) and patch (n + 1,) needed")
        object.__setattr__(self, "arrays", _kernel_arrays(E, np.asarray(self.degrees, np.int64),
                                                          np.asarray(self.atom_exponents, np.int64),
                                                          np.asarray(self.is_angle, bool), K,
                                                          np.asarray(self.kidx, np.int64), Pu,
                                                          np.asarray(self.Pg, complex), np.asarray(self.w, complex),
                                                          complex(self.gamma), np.asarray(self.patch, complex)))

    def evaluate(self, X, t, group, generated: bool | None = None):
        """(H (N, n+1), H_X (N, n+1, n+1), H_t (N, n+1)) at projective points X (N, n + 1), times t (N,),
        groups (N,) — the compiled evaluation the tracker uses (``generated`` as in :func:`track_compiled`)."""
        X, group = self.points(X, group, "AtomHomotopy.evaluate", copy=False)
        N, n1 = X.shape
        H, HX, Ht = np.zeros((N, n1), complex), np.zeros((N, n1, n1), complex), np.zeros((N, n1), complex)
        _kernels()[1](X, np.ascontiguousarray(np.broadcast_to(t, (N,)), float), group,
                      *self.kernel_data(N, generated), H, HX, Ht)
        return H, HX, Ht

    def points(self, X, group, who: str, copy: bool = True):
        """(X (N, n + 1) complex, C-ordered — a copy if ``copy``, for the kernels that work in place; group (N,)
        int64) checked for the kernels: InputError for another width or a group outside [0, B) (the kernels
        do not check bounds)."""
        X = np.array(X, dtype=complex, order="C") if copy else np.ascontiguousarray(X, complex)
        N, B = len(X), len(self.arrays[11])
        group = np.ascontiguousarray(np.broadcast_to(np.asarray(group, np.int64), (N,)))
        if X.ndim != 2 or X.shape[1] != self.exponents.shape[1] + 1:
            raise InputError(f"{who}: points (N, {self.exponents.shape[1] + 1}) needed, got {X.shape}")
        if N and (group.min() < 0 or group.max() >= B):
            raise InputError(f"{who}: groups must lie in [0, {B}), got [{group.min()}, {group.max()}]")
        return X, group

    def kernel_data(self, n_paths: int, generated: bool | None = None) -> tuple:
        """The kernels' arguments (``arrays``, function, flag): the structural evaluation — the structure's
        generated straight-line function (:mod:`linkwork.homotopy.straight_line`) when ``generated`` is True, or
        None and :func:`~linkwork.homotopy.straight_line.worth_generating` says so for ``n_paths``; else the
        tables (flag 0).  The function travels apart from the tables: Numba types a tuple holding a cfunc
        in ≈ 0.5 ms a call, apart in ≈ 10 µs; the kernels join them."""
        from . import straight_line
        noop = _kernels()[2]
        if generated is None:
            generated = straight_line.worth_generating(self.arrays, n_paths)
        if generated:
            return self.arrays, straight_line.structural_function(self.arrays), np.ones(1, np.int64)
        return self.arrays, noop, np.zeros(1, np.int64)


def _kernel_arrays(E, d, Eu, ang, K, kidx, Pu, Pg, w, gamma, patch) -> tuple:
    """The kernel's tuple of arrays: the structural entries (row, term, X₀ power) of C; per coefficient
    set, K's constant atom monomial as C0 (nK, entries) and its other terms as sparse (u, entry, value)
    triples, and the entries they touch (the only ones that vary along a path: vptr, ve); atoms,
    parameters, 1/w, γ, patch, the monomials x^E[t] as (variable, exponent) lists (mptr, mvar, mexp), and
    the distinct (X₀ power, term) pairs of the entries (ez: each entry's pair; zp, zt; zptr: their gradients)."""
    nK, Tu, n, T = K.shape
    used = np.any(K != 0, axis=(0, 1))                                            # (n, T)
    ei, et = np.nonzero(used)
    ep = np.maximum(d[ei] - E.sum(1)[et], 0)
    entry = -np.ones((n, T), np.int64)
    entry[ei, et] = np.arange(len(ei))
    zero = np.flatnonzero(~Eu.reshape(Tu, -1).any(1))                            # the constant atom monomial
    u0 = int(zero[0]) if len(zero) else -1
    C0 = np.zeros((nK, len(ei)), complex)
    kptr, ku, ke, kv, vptr, ve = [0], [], [], [], [0], []
    for k in range(nK):
        u, i, tt = np.nonzero(K[k])
        const = u == u0
        np.add.at(C0[k], entry[i[const], tt[const]], K[k][u[const], i[const], tt[const]])
        u, i, tt = u[~const], i[~const], tt[~const]
        ku.append(u)
        ke.append(entry[i, tt])
        kv.append(K[k][u, i, tt])
        kptr.append(kptr[-1] + len(u))
        ve.append(np.unique(entry[i, tt]))
        vptr.append(vptr[-1] + len(ve[-1]))
    a_of = np.concatenate([[0], np.cumsum(np.where(ang, 2, 1))])[:-1] if len(ang) else np.zeros(0, np.int64)
    mt, mv = np.nonzero(E)                                                        # sparse monomials
    mptr = np.concatenate([[0], np.cumsum(np.bincount(mt, minlength=len(E)))])
    zk, ez = np.unique(np.stack([ep, et], 1).reshape(-1, 2), axis=0, return_inverse=True)   # (X₀ power, term)
    zp, zt, ez = zk[:, 0], zk[:, 1], np.asarray(ez).reshape(-1)
    zptr = np.concatenate([[0], np.cumsum(np.diff(mptr)[zt])])
    hp, jp = _row_programs(n, ei, ez, zp, zt, zptr, mptr, mv)
    ut, ua = np.nonzero(Eu.reshape(Tu, -1))                                       # sparse atom monomials
    up = [np.concatenate([[0], np.cumsum(np.bincount(ut, minlength=Tu))]), ua, Eu.reshape(Tu, -1)[ut, ua]]
    c = np.ascontiguousarray
    i64 = np.int64
    return (c(E, i64), c(ep, i64), c(ei, i64), c(et, i64), c(kptr, i64), c(np.concatenate(ku), i64),
            c(np.concatenate(ke), i64), c(np.concatenate(kv), complex), c(Eu.reshape(Tu, -1), i64),
            c(a_of, i64), c(ang, i64), c(Pu, complex), c(Pg, complex), c(kidx, i64), c(1.0 / w, complex),
            c(np.array([gamma]), complex), c(patch, complex), c(mptr, i64), c(mv, i64), c(E[mt, mv], i64),
            c(C0, complex), c(vptr, i64), c(np.concatenate(ve), i64), c(ez, i64), c(zp, i64), c(zt, i64), c(zptr, i64),
            *(c(a, i64) for a in hp + jp + up))


def _row_programs(n, ei, ez, zp, zt, zptr, mptr, mv):
    """Which products c_e · v_s make each H_i and each nonzero H_X[i, j], as CSR lists over the value
    vector v = (X₀^p x^E[t] per pair z; ∂/∂X₀ per pair; ∂/∂x_j per pair and variable): (hptr, hc, hs)
    per row and (jptr, jr, jj, jc, js) per (row, column) — so the kernel sums each output in a register."""
    Z, e = len(zp), np.arange(len(ei))
    h = np.stack([ei, e, ez], 1).reshape(-1, 3)
    x0 = zp[ez] > 0                                                     # the X₀ column's products
    cnt = np.diff(mptr)[zt[ez]]                                         # each entry's term's variables
    re = np.repeat(e, cnt)
    r = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    j = np.concatenate([np.stack([ei[x0] * (n + 1), e[x0], Z + ez[x0]], 1).reshape(-1, 3),
                        np.stack([ei[re] * (n + 1) + mv[mptr[zt[ez[re]]] + r] + 1, re, 2 * Z + zptr[ez[re]] + r],
                                 1).reshape(-1, 3)]).astype(np.int64)
    h, j = (a[np.lexsort((a[:, 2], a[:, 1], a[:, 0]))] for a in (h.astype(np.int64), j))    # = sorted tuples
    hptr = np.searchsorted(h[:, 0], np.arange(n + 1))
    targets, start = np.unique(j[:, 0], return_index=True)
    jptr = np.append(start, len(j))
    return [hptr, h[:, 1], h[:, 2]], [jptr, targets // (n + 1), targets % (n + 1), j[:, 1], j[:, 2]]


def total_degree_homotopy(F, gamma: complex, patch) -> AtomHomotopy:
    """H = (1 − t) F + t γ G (G_i = x_i^{d_i} − 1) as an :class:`AtomHomotopy`: parameters
    P(t) = (1 − t, γ t), K[g] = (C_F[g], C_G) on E extended by G's monomials (see the module)."""
    E = np.asarray(F.exponents, np.int64)
    d = np.asarray(F.degrees, np.int64)
    B, n, T0 = F.coefficients.shape
    index = {tuple(e): k for k, e in enumerate(E.tolist())}
    extra = [tuple(int(d[i]) if j == i else 0 for j in range(n)) for i in range(n)] + [tuple([0] * n)]
    for e in extra:
        if e not in index:
            index[e] = len(index)
    Ex = np.array(sorted(index, key=index.get), np.int64).reshape(len(index), n)
    K = np.zeros((B, 2, n, len(Ex)), complex)
    K[:, 0, :, :T0] = F.coefficients
    for i in range(n):
        K[:, 1, i, index[extra[i]]] += 1.0
        K[:, 1, i, index[extra[-1]]] -= 1.0
    Pu = np.tile(np.array([1.0, 0.0], complex), (B, 1))
    return AtomHomotopy(Ex, d, np.eye(2, dtype=np.int64), np.zeros(2, bool), K, np.arange(B), Pu,
                        np.array([0.0, complex(gamma)]), np.ones((B, n)), 1.0, np.asarray(patch, complex))


# ----------------------------------------------------------------------------- the driver
def track_compiled(hom: AtomHomotopy, X, group, *, tol: float = 1e-8, corrector_iters: int = 3,
                   max_correction: float = 0.1, first_step: float = 0.05, max_step: float = 0.5,
                   min_step: float = 1e-14, endgame_t: float = 1e-3, infinity_tol: float = 1e-6,
                   max_steps: int = 20000, step_error: float = 1e-3, t_start=1.0, t_end: float = 0.0,
                   corrector: str = "strict", generated: bool | None = None):
    """Track the paths of ``hom`` from projective start points X (N, n + 1) at t = ``t_start`` (scalar or
    (N,)) to t = ``t_end``, path i in group ``group[i]``: (X, t, status, steps, rejected) as
    :func:`~linkwork.homotopy.tracker.track` returns them (the same rules and defaults), computed by the
    compiled kernel in parallel over paths.  ``corrector``: when the corrections stop (``"strict"`` or
    ``"estimate"`` above t = ESTIMATE_UNTIL: :func:`~linkwork.homotopy.tracker.track`).  ``generated``: the
    structure's straight-line evaluation (True), the table-driven one (False) or, None, the straight-line
    one for batches large enough (:func:`~linkwork.homotopy.straight_line.worth_generating`) — the same
    sums either way."""
    X, group = hom.points(X, group, "track_compiled")
    N = len(X)
    fopt = np.array([tol, max_correction, first_step, max_step, min_step, endgame_t, infinity_tol, step_error,
                     t_end], float)
    iopt = np.array([corrector_iters, max_steps, corrector_rule(corrector)], np.int64)
    t = np.array(np.broadcast_to(np.asarray(t_start, float), (N,)))
    status, steps, rejected = (np.zeros(N, np.int64) for _ in range(3))
    if N:
        _kernels()[0](X, group, *hom.kernel_data(N, generated), fopt, iopt, t, status, steps, rejected)
    return X, t, status, steps, rejected


def corrector_rule(corrector: str) -> int:
    """The kernel's code of a ``corrector`` rule: 0 "strict", 1 "estimate"; InputError for another name."""
    rules = ("strict", "estimate")
    if corrector not in rules:
        raise InputError(f"corrector must be one of {rules}, got {corrector!r}")
    return rules.index(corrector)


# ----------------------------------------------------------------------------- kernel bodies (Python)
def _coefficients_py(t, g, hd, want_t, ws):
    """C(t) and dC/dt of group g on the structural entries, into ws[0], ws[1] (dC/dt only on the varying
    entries) — kept when the last call was at the same (t, g) (RK4's two midpoint stages, the corrections
    at the step's end: C(t) 3 times a step instead of 7; ws[11] holds that last (t, g, with dC/dt, the
    group of the constant part ws[12] and of K / w, ws[13])).  The tables are unpacked only past the
    memo (each array named is a reference count taken and dropped: 0.4 µs a call)."""
    memo = ws[11]
    if memo[3] != g:
        _new_group(g, hd, ws)
        memo[3], memo[0] = g, np.nan
    if memo[0] == t and memo[1] == g and (memo[2] > 0.5 or not want_t):
        return
    memo[0], memo[1], memo[2] = t, g, 1.0 if want_t else 0.0
    _coefficients_at(t, g, hd, want_t, ws)


def _new_group_py(g, hd, ws):
    """A new group's constant part (ws[12], copied into C: only the varying entries are written later) and
    K / w (ws[13]); ċ zeroed (the straight-line H_t sums over every set's varying entries)."""
    ei, kptr, ke, kv, kidx, winv, C0 = hd[2], hd[4], hd[6], hd[7], hd[13], hd[14], hd[20]
    c, ct, cbase, kvw = ws[0], ws[1], ws[12], ws[13]
    k = kidx[g]
    for e in range(len(ei)):
        cbase[e] = C0[k, e] * winv[g, ei[e]]
        c[e] = cbase[e]
        ct[e] = 0.0
    for q in range(kptr[k], kptr[k + 1]):
        kvw[q] = kv[q] * winv[g, ei[ke[q]]]


def _coefficients_at_py(t, g, hd, want_t, ws):
    """C(t) (and dC/dt if ``want_t``) of group g, its constant part and K / w already made."""
    (E, ep, ei, et, kptr, ku, ke, kv, Eu, a_of, ang, Pu, Pg, kidx, winv, gam, patch, mptr, mvar, mexp, C0, vptr, ve,
     ez, zp, zt, zptr, hptr, hc, hs, jptr, jr, jj, jc, js, uptr, uat, uex, sfn, sflag) = hd
    c, ct, A, dA, apw, um, dum = ws[0], ws[1], ws[2], ws[3], ws[4], ws[9], ws[10]
    cbase, kvw = ws[12], ws[13]
    k = kidx[g]
    den = 1.0 + (gam[0] - 1.0) * t
    s = gam[0] * t / den
    ds = gam[0] / (den * den)
    for j in range(len(a_of)):                          # atoms u(P(s(t))) and du/dt
        P = (1.0 - s) * Pu[g, j] + s * Pg[j]
        dP = (Pg[j] - Pu[g, j]) * ds
        a = a_of[j]
        if ang[j]:
            cp, sp = np.cos(P), np.sin(P)
            A[a], A[a + 1] = cp, sp
            dA[a], dA[a + 1] = -sp * dP, cp * dP
        else:
            A[a], dA[a] = P, dP
    na = Eu.shape[1]
    for a in range(na):
        apw[a, 0] = 1.0
        for e in range(1, apw.shape[1]):
            apw[a, e] = apw[a, e - 1] * A[a]
    for u in range(Eu.shape[0]):                        # atom monomials and their t-derivatives (sparse)
        mon = 1.0 + 0.0j
        for q in range(uptr[u], uptr[u + 1]):
            mon *= apw[uat[q], uex[q]]
        um[u] = mon
        if want_t:
            dmon = 0.0j
            for q in range(uptr[u], uptr[u + 1]):
                r = uex[q] * apw[uat[q], uex[q] - 1] * dA[uat[q]]
                for q2 in range(uptr[u], uptr[u + 1]):
                    if q2 != q:
                        r *= apw[uat[q2], uex[q2]]
                dmon += r
            dum[u] = dmon
    for q in range(vptr[k], vptr[k + 1]):              # the other entries hold the constant part already
        c[ve[q]] = cbase[ve[q]]
        ct[ve[q]] = 0.0
    for q in range(kptr[k], kptr[k + 1]):
        c[ke[q]] += kvw[q] * um[ku[q]]
        if want_t:
            ct[ke[q]] += kvw[q] * dum[ku[q]]


def _evaluate_py(X, t, g, hd, want_t, ws, H, HX, Ht):
    """(H, H_X, H_t) of the homotopy at one projective point X, time t, group g (into H, HX, Ht): the
    coefficients, then the structure's generated straight-line code (hd[38], when hd[39][0]) or the tables."""
    _coefficients(t, g, hd, want_t, ws)
    if hd[39][0]:
        hd[38](X, ws[0], ws[1], hd[16], H, HX, Ht)
    else:
        _tables(X, g, hd, want_t, ws, H, HX, Ht)


def _tables_py(X, g, hd, want_t, ws, H, HX, Ht):
    """The structural part of _evaluate from the tables; the monomials x^E[t] sparse (only their
    variables: mptr, mvar, mexp)."""
    (E, ep, ei, et, kptr, ku, ke, kv, Eu, a_of, ang, Pu, Pg, kidx, winv, gam, patch, mptr, mvar, mexp, C0, vptr, ve,
     ez, zp, zt, zptr, hptr, hc, hs, jptr, jr, jj, jc, js, uptr, uat, uex, sfn, sflag) = hd
    c, ct, pw, p0, mx, gx = ws[0], ws[1], ws[5], ws[6], ws[7], ws[8]
    T, n = E.shape
    for j in range(n):
        pw[j, 0] = 1.0
        for e in range(1, pw.shape[1]):
            pw[j, e] = pw[j, e - 1] * X[j + 1]
    p0[0] = 1.0
    for e in range(1, len(p0)):
        p0[e] = p0[e - 1] * X[0]
    for tt in range(T):
        mon = 1.0 + 0.0j
        for q in range(mptr[tt], mptr[tt + 1]):
            mon *= pw[mvar[q], mexp[q]]
        mx[tt] = mon
        for q in range(mptr[tt], mptr[tt + 1]):
            r = mexp[q] * pw[mvar[q], mexp[q] - 1]
            for q2 in range(mptr[tt], mptr[tt + 1]):
                if q2 != q:
                    r *= pw[mvar[q2], mexp[q2]]
            gx[q] = r
    zv = ws[14]                                         # X₀^p x^E[t] per pair, ∂/∂X₀, ∂/∂x_j (v of _row_programs)
    Z = len(zp)
    for z in range(Z):
        tt, p = zt[z], zp[z]
        zv[z] = p0[p] * mx[tt]
        zv[Z + z] = p * p0[p - 1] * mx[tt] if p > 0 else 0.0j
        o, q0 = 2 * Z + zptr[z], mptr[tt]
        for r in range(mptr[tt + 1] - q0):
            zv[o + r] = p0[p] * gx[q0 + r]
    for i in range(n):                                  # each output summed in a register
        acc = 0.0j
        for q in range(hptr[i], hptr[i + 1]):
            acc += c[hc[q]] * zv[hs[q]]
        H[i] = acc
        Ht[i] = 0.0
    for i in range(n + 1):
        for j in range(n + 1):
            HX[i, j] = 0.0
    Ht[n] = 0.0
    for k in range(len(jr)):
        acc = 0.0j
        for q in range(jptr[k], jptr[k + 1]):
            acc += c[jc[q]] * zv[js[q]]
        HX[jr[k], jj[k]] = acc
    if want_t:                                          # only the entries that vary along the path
        k = kidx[g]
        for q in range(vptr[k], vptr[k + 1]):
            e = ve[q]
            Ht[ei[e]] += ct[e] * zv[ez[e]]
    s = -1.0 + 0.0j
    for j in range(n + 1):
        s += patch[j] * X[j]
        HX[n, j] = patch[j]
    H[n] = s


def _workspace_py(hd, n1):
    """The per-path scratch arrays of _coefficients / _evaluate."""
    (E, ep, ei, et, kptr, ku, ke, kv, Eu, a_of, ang, Pu, Pg, kidx, winv, gam, patch, mptr, mvar, mexp, C0, vptr, ve,
     ez, zp, zt, zptr, hptr, hc, hs, jptr, jr, jj, jc, js, uptr, uat, uex, sfn, sflag) = hd
    ne, Tu, na = len(ei), Eu.shape[0], Eu.shape[1]
    me = max(1, np.max(E)) if E.size else 1
    mu = max(1, np.max(Eu)) if Eu.size else 1
    md = max(1, np.max(ep)) if ep.size else 1
    T, n = E.shape
    z = np.zeros
    return (z(ne, np.complex128), z(ne, np.complex128), z(na, np.complex128), z(na, np.complex128),
            z((na, mu + 1), np.complex128), z((n, me + 1), np.complex128), z(md + 1, np.complex128),
            z(T, np.complex128), z(len(mvar), np.complex128), z(Tu, np.complex128), z(Tu, np.complex128),
            np.full(4, np.nan), z(ne, np.complex128), z(len(kv), np.complex128),
            z(2 * len(zp) + zptr[-1], np.complex128))


def _velocity_py(X, t, g, hd, ws, H, HX, Ht, v):
    """v = −H_X⁻¹ H_t at (X, t)."""
    _evaluate(X, t, g, hd, True, ws, H, HX, Ht)
    for i in range(len(Ht)):
        Ht[i] = -Ht[i]
    _solve(HX, Ht, v, H, v, False)


def _predict_py(X, t, dt, g, hd, ws, H, HX, Ht, K, Xt, Xp):
    """RK4: Xp = X + dt/6 (k1 + 2 k2 + 2 k3 + k4) (K (5, n1): k1 given in K[0], the stages, and the
    next k1 from the corrector in K[4]; Xt scratch; one call site of the velocity, so the kernel holds
    one copy of the evaluation)."""
    n1 = len(X)
    for s in range(1, 4):
        f = 1.0 if s == 3 else 0.5
        for i in range(n1):
            Xt[i] = X[i] + f * dt * K[s - 1, i]
        _velocity(Xt, t + f * dt, g, hd, ws, H, HX, Ht, K[s])
    for i in range(n1):
        Xp[i] = X[i] + dt / 6.0 * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])


def _correct_py(X, t, g, hd, ws, H, HX, Ht, dX, v, iters, tol, max_correction, estimate):
    """Newton on H(·, t) in place, stopping when converged (a step ≤ tol ‖X‖, or with ``estimate`` a later
    step whose bound (2) of tracker.remaining_error is): (ok, e) — ok when converged, contracting and the
    first step small; e = ‖ΔX₁‖/‖X‖ (the predictor's relative error); v the velocity −H_X⁻¹ H_t at the
    last point evaluated (the next step's k1: tracker._correct)."""
    ok, done, prev, first = True, False, 0.0, np.nan
    n1 = len(X)
    for k in range(iters):
        _evaluate(X, t, g, hd, True, ws, H, HX, Ht)
        for i in range(n1):
            Ht[i] = -Ht[i]
        _solve(HX, H, dX, Ht, v, True)
        nd, sc = 0.0, 0.0
        for i in range(n1):
            X[i] -= dX[i]
            nd += dX[i].real ** 2 + dX[i].imag ** 2
            sc += X[i].real ** 2 + X[i].imag ** 2
        nd, sc = np.sqrt(nd), np.sqrt(sc)
        ok = ok and np.isfinite(nd)
        if k == 0:
            ok = ok and nd <= max_correction * sc
            first = nd / sc
        else:
            ok = ok and nd <= 0.5 * prev
        done = nd <= tol * sc
        if estimate and k > 0 and nd < prev:
            theta = nd / prev
            done = done or nd * theta / (1.0 - theta) <= tol * sc
        prev = nd
        if done:
            break
    return ok and done, first


def _factor_py(e, rho):
    """h's factor 0.9 (ρ/e)^(1/5) clipped to [¼, 2] (¼ when e is not finite): tracker.step_factor."""
    if not np.isfinite(e):
        return 0.25
    f = 0.9 * (rho / max(e, 1e-300)) ** 0.2
    return min(max(f, 0.25), 2.0)


def _buffers_py(n1):
    """A path's arrays: H, H_X, H_t, the RK4 stages K (5, n1), Xt, Xp, ΔX."""
    z = np.zeros
    return (z(n1, np.complex128), z((n1, n1), np.complex128), z(n1, np.complex128), z((5, n1), np.complex128),
            z(n1, np.complex128), z(n1, np.complex128), z(n1, np.complex128))


def _track_path_py(X, g, t, hd, ws, bufs, fopt, iopt):
    """One path from t to t_end (X in place): (t, status, steps, rejected) — the rules of ``tracker.track``;
    the tables hd, workspace ws and buffers bufs borrowed (:mod:`~linkwork.homotopy.borrow`: the caller owns them)."""
    tol, max_correction, first_step, max_step = fopt[0], fopt[1], fopt[2], fopt[3]
    min_step, endgame_t, infinity_tol, rho, t_end = fopt[4], fopt[5], fopt[6], fopt[7], fopt[8]
    iters, max_steps, estimate = iopt[0], iopt[1], iopt[2] == 1
    n1 = len(X)
    hd, ws, (X,) = _borrow(hd), _borrow(ws), _borrow((X,))
    H, HX, Ht, K, Xt, Xp, dX = _borrow(bufs)
    h = first_step
    status, steps, rejected = TRACKING, 0, 0
    have_k1 = False                                     # K[0] = k1 at (X, t): kept after a rejection too
    for _ in range(max_steps if t > t_end else 0):
        dt = -min(h, t - t_end)
        if not have_k1:
            _velocity(X, t, g, hd, ws, H, HX, Ht, K[0])
            have_k1 = True
        _predict(X, t, dt, g, hd, ws, H, HX, Ht, K, Xt, Xp)
        ok, e = _correct(Xp, t + dt, g, hd, ws, H, HX, Ht, dX, K[4], iters, tol, max_correction,
                         estimate and t + dt > ESTIMATE_UNTIL)
        fac = _factor(e, rho)
        if ok:
            X[:] = Xp
            K[0, :] = K[4]
            t = t + dt
            if abs(t - t_end) < 1e-15:
                t = t_end
            steps += 1
            h = min(h * fac, max_step)
            if t <= t_end:
                status = REACHED
            if t < endgame_t:
                nx = 0.0
                for i in range(n1):
                    nx += X[i].real ** 2 + X[i].imag ** 2
                if abs(X[0]) < infinity_tol * np.sqrt(nx):
                    status = INFINITY
        else:
            h, rejected = h * min(fac, 0.5), rejected + 1
            if h < min_step:
                status = ENDGAME if t < endgame_t else FAILED
        if status != TRACKING:
            break
    if status == TRACKING:
        status = REACHED if t <= t_end else FAILED
    return t, status, steps, rejected


def _track_kernel_py(X, group, tables, sfn, sflag, fopt, iopt, t, status, steps, rejected):
    """Every path (rows of X, in place), in parallel over blocks of 8 paths (one workspace each)."""
    hd = tables + (sfn, sflag)
    for b in _prange((len(X) + 7) // 8):
        ws, bufs = _workspace(hd, X.shape[1]), _buffers(X.shape[1])
        for p in range(8 * b, min(8 * b + 8, len(X))):
            t[p], status[p], steps[p], rejected[p] = _track_path(X[p], group[p], t[p], hd, ws, bufs, fopt, iopt)


def _eval_block_py(X, t, group, hd, ws, H, HX, Ht, lo, hi):
    """(H, H_X, H_t) at rows lo … hi − 1 of X (hd, ws borrowed: the caller owns them)."""
    hd, ws = _borrow(hd), _borrow(ws)
    for p in range(lo, hi):
        _evaluate(X[p], t[p], group[p], hd, True, ws, H[p], HX[p], Ht[p])


def _eval_kernel_py(X, t, group, tables, sfn, sflag, H, HX, Ht):
    """(H, H_X, H_t) at every row of X, in parallel over blocks of 64 rows (one workspace each)."""
    hd = tables + (sfn, sflag)
    for b in _prange((len(X) + 63) // 64):
        ws = _workspace(hd, X.shape[1])
        _eval_block(X, t, group, hd, ws, H, HX, Ht, 64 * b, min(64 * b + 64, len(X)))


def _noop_py(X, c, ct, patch, H, HX, Ht):
    """The structural-function argument of a table-driven evaluation (never called)."""


_prange = range
_solve = _coefficients = _evaluate = _workspace = _velocity = _predict = _correct = _factor = _track_path = None
_new_group = _coefficients_at = _tables = _buffers = _eval_block = _borrow = None
_KERNELS: tuple | None = None
_LOCK = threading.Lock()


def kernel_parts() -> dict:
    """The compiled inline pieces other kernels build on (evaluate, solve, workspace, buffers, borrow)."""
    _kernels()
    return dict(evaluate=_evaluate, solve=_solve, workspace=_workspace, buffers=_buffers, borrow=_borrow)


def _kernels():
    """(track kernel, evaluation kernel, the no-op structural function), compiled on first use (or loaded
    from Numba's on-disk cache)."""
    global _KERNELS, _prange, _solve, _coefficients, _evaluate, _workspace, _velocity, _predict, _correct
    global _factor, _track_path, _new_group, _coefficients_at, _tables, _buffers, _eval_block, _borrow
    if _KERNELS is None:
        with _LOCK:
            if _KERNELS is None:
                numba = require_numba("linkwork.homotopy's compiled path tracker")
                warnings.filterwarnings("ignore", "First-class function type feature is experimental",
                                        numba.NumbaExperimentalFeatureWarning)      # ours: the structural cfunc
                opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")
                inline = numba.njit(inline="always", **opts)
                _prange = numba.prange
                elimination.bind(inline)                    # gauss_solve's helpers compiled first
                _solve, _coefficients, _evaluate = inline(gauss_solve), inline(_coefficients_py), inline(_evaluate_py)
                _workspace, _velocity, _predict = inline(_workspace_py), inline(_velocity_py), inline(_predict_py)
                _correct, _factor = inline(_correct_py), inline(_factor_py)
                _new_group, _coefficients_at = inline(_new_group_py), inline(_coefficients_at_py)
                _tables, _buffers = inline(_tables_py), inline(_buffers_py)
                from .borrow import borrow as _borrow
                _track_path = numba.njit(**opts)(_track_path_py)
                _eval_block = numba.njit(**opts)(_eval_block_py)
                from .straight_line import signature
                noop = numba.cfunc(signature(), cache=True)(_noop_py)
                _KERNELS = (numba.njit(parallel=True, **opts)(_track_kernel_py),
                            numba.njit(parallel=True, **opts)(_eval_kernel_py), noop)
    return _KERNELS
