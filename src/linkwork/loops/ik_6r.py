"""Every inverse-kinematics solution of any 6R arm from one start set: the general 6R family.

Every serial arm of six revolute joints is a standard Denavit–Hartenberg chain (:func:`dh_of_arm`)
between a constant base placement T_W0 and a constant tool placement T_6F:

    T_WF(q) = T_W0 · Π_i Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i) · T_6F,      θ_i = q_i + offset_i.

So the inverse kinematics of *every* 6R arm is one family of polynomial systems whose parameters are
the link constants (α_i, a_i / L, d_i / L; d_1 = a_6 = α_6 = d_6 = 0 by the choice of frames 0 and 6)
and the target pose of frame 6 in frame 0, T_06 = T_W0⁻¹ T_WG T_6F⁻¹ = (R_06, p_06 / L) with R_06 =
rpy_to_R(roll, pitch, yaw) (20 parameters, L the arm's length scale).  The loop is cut in the middle
(halving the degrees):

    T_03(θ_1, θ_2, θ_3) = T_06 · T_36(θ_4, θ_5, θ_6)⁻¹,                                 (1)

both sides derived by :func:`linkwork.kinematics.kinematics` on symbols — the left from the DH rows
1–3 (:func:`linkwork.dh.from_dh`), the right's T_36⁻¹ = Rx(−α_6) Tx(−a_6) Tz(−d_6) Rz(−θ_6) ⋯ from the
rows 6, 5, 4 in Craig's (modified) convention with the negated constants and joint values −θ_i — so
every entry is multilinear in (c_i, s_i) = (cos θ_i, sin θ_i): degree ≤ 3, where T_06 = T_03 T_36
written out has degree 6.  Unknowns (c_1, s_1, …, c_6, s_6); equations: the 12 entries of (1) and the
6 circles c_i² + s_i² − 1 (18 in 12 unknowns; the tracker squares them up at random).  Nothing in it
is written for one arm.

The generic system has 16 isolated solutions (Lee & Liang 1988; Raghavan & Roth 1993; Tsai & Morgan
1985 by homotopy).  The **start set** — the 16 at one random complex parameter point — is made *once*
(:func:`general_6r_start_set`: monodromy from one point of the incidence variety, got exactly by
choosing random complex joint angles and link constants and computing the pose; stopped after
STABLE_LOOPS loops and FRESH fresh points without a new solution) and cached on disk; every arm and
pose is then one parameter homotopy of 16 paths (:func:`general_6r_ik`), batched over targets.
Special arms (the PUMA 560's offsets and right angles) are the same family at special parameters: the
paths whose solutions do not exist there end at infinity and are counted so.

>>> import linkwork as lw
>>> arm = dh_of_arm(lw.mechanisms.puma560(), "link6", 1.0)          # its DH table, base and tool
>>> family_parameters(arm, np.eye(3), [0.5, -0.15, 1.0]).shape       # α, a/L, d/L, rpy, p/L of T_06
(1, 20)

``general_6r_family()`` (65 monomials in 12 unknowns, degrees 2 and 3) and ``general_6r_ik`` are
exercised by tests/test_ik_all.py (a derivation of ≈ 2 s, a start set of ≈ 6–20 s once, then
≈ 0.6–0.8 s per pose on 2 loaded cores).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy

from ..dh import from_dh
from ..errors import ConvergenceError, InputError, ModelError
from ..homotopy import ParameterFamily, StartSet, cached_start_set, monomial_form, track_parameters
from ..homotopy.atoms import atom_coefficients, atom_form
from ..homotopy.parameter import RETRY_STEPS
from ..homotopy.monodromy import start_set_by_monodromy
from ..homotopy.parameter import save_start_set, start_set_path, structure_key
from ..homotopy.certify import alpha_test
from ..homotopy.solve import square_up_coefficients, with_retries
from ..homotopy.system import PolySystem
from ..kinematics import kinematics
from ..model import Model
from ..so3 import R_to_rpy, rpy_to_R

__all__ = ["SixRFamily", "general_6r_family", "DHArm", "dh_of_arm", "family_parameters", "general_6r_start_set",
           "SixRSolutions", "general_6r_ik", "STABLE_LOOPS", "FRESH", "GENERIC_COUNT"]

#: monodromy stops after this many loops in a row, then FRESH fresh points, found nothing new
STABLE_LOOPS, FRESH = 10, 5
#: the generic number of complex solutions of the 6R inverse kinematics (Lee & Liang 1988)
GENERIC_COUNT = 16


@dataclass(frozen=True, eq=False)
class SixRFamily:
    """The general 6R family of the module: ``family`` (:class:`~linkwork.homotopy.ParameterFamily`, the
    compiled tracker's atom form included), ``variables`` (c_1, s_1, …, c_6, s_6), ``parameters`` (α_1..5,
    a_1..5, d_2..5, roll, pitch, yaw, px, py, pz: SymPy symbols), ``is_angle`` (20,), ``degrees`` (18,),
    and ``fk`` (θ (6,), dh (14,) → (R_06, p_06), complex allowed: the two halves' lambdified kinematics)."""

    family: ParameterFamily
    variables: tuple
    parameters: tuple
    is_angle: np.ndarray
    degrees: np.ndarray
    fk: object


def _half(rows, values, convention):
    """(R, p) of a symbolic DH chain (the library's kinematics on SymPy objects) at joint values ``values``."""
    kin = kinematics(from_dh(rows, convention=convention), np.array(values, dtype=object))
    return kin.R_WB[-1], kin.p_WB[-1]


@lru_cache(maxsize=1)
def general_6r_family() -> SixRFamily:
    """The family (1) of the module, derived once per process (about 3 s).  Frame 0 sits at the foot of
    the common normal of axes 1 and 2 and frame 6 is frame 5 turned by θ_6 (:func:`dh_of_arm`), so
    d_1 = a_6 = α_6 = d_6 = 0 for every arm: 14 link constants and 6 pose values."""
    al, a, d = (list(sympy.symbols(f"{n}1:7", real=True)) for n in ("alpha", "a", "d"))
    link = tuple(al[:5]) + tuple(a[:5]) + tuple(d[1:5])
    al[5] = a[5] = d[5] = d[0] = sympy.Integer(0)
    th = sympy.symbols("theta1:7", real=True)
    rpy, pg = sympy.symbols("roll pitch yaw", real=True), sympy.symbols("px py pz", real=True)
    R03, p03 = _half([dict(a=a[i], alpha=al[i], d=d[i]) for i in range(3)], th[:3], "standard")
    Ri, pi_ = _half([dict(a=-a[i], alpha=-al[i], d=-d[i]) for i in (5, 4, 3)], [-th[i] for i in (5, 4, 3)],
                    "modified")                                                     # T_36⁻¹ = (Ri, pi_)
    R06 = rpy_to_R(np.array(rpy, dtype=object))
    rows = list((R03 - R06 @ Ri).ravel()) + list(p03 - (np.array(pg, dtype=object) + R06 @ pi_))
    c, s = sympy.symbols("c1:7"), sympy.symbols("s1:7")
    repl = {f(th[i]): v[i] for i in range(6) for f, v in ((sympy.cos, c), (sympy.sin, s))}
    eqs = [sympy.expand(sympy.expand(r).xreplace(repl)) for r in rows]
    if any(e.free_symbols & set(th) for e in eqs):
        raise ModelError("the 6R closure is not polynomial in (cos θ, sin θ)")        # cannot happen: a guard
    eqs += [c[i] ** 2 + s[i] ** 2 - 1 for i in range(6)]
    variables = tuple(v for i in range(6) for v in (c[i], s[i]))
    parameters = link + tuple(rpy) + tuple(pg)
    is_angle = np.array([True] * 5 + [False] * 9 + [True] * 3 + [False] * 3)
    E, C = monomial_form(eqs, variables)
    form = atom_form(C, parameters, is_angle)
    fam = ParameterFamily(E, lambda P: atom_coefficients(form, P), len(parameters), form)
    deg = PolySystem(E, atom_coefficients(form, np.full((1, len(parameters)), 0.3))).degrees
    halves = (sympy.lambdify([th[:3], link], [R03.tolist(), p03.tolist()], "numpy"),
              sympy.lambdify([th[3:], link], [Ri.tolist(), pi_.tolist()], "numpy"))

    def fk(theta, dh):
        """(R_06, p_06) = T_03 · T_36 at DH angles θ (6,) and the 14 link constants dh (α_1..5, a_1..5, d_2..5)."""
        A = [np.array(v, dtype=complex) for v in halves[0](theta[:3], dh)]
        B = [np.array(v, dtype=complex) for v in halves[1](theta[3:], dh)]
        R36 = B[0].T
        return A[0] @ R36, A[1] - A[0] @ R36 @ B[1]

    return SixRFamily(fam, variables, parameters, is_angle, deg, fk)


@dataclass(frozen=True, eq=False)
class DHArm:
    """A 6R arm as a standard DH chain (:func:`dh_of_arm`): ``alpha``, ``a``, ``d``, ``offset`` (6,) with
    θ_i = q_i + offset_i (q in the order of ``q_columns``, the arm's coordinate columns in the Model),
    ``T_W0`` and ``T_6F`` (4, 4) the base and tool placements, ``scale`` L."""

    alpha: np.ndarray
    a: np.ndarray
    d: np.ndarray
    offset: np.ndarray
    T_W0: np.ndarray
    T_6F: np.ndarray
    q_columns: tuple
    scale: float


def _frame(x, z, o) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], -1)
    T[:3, 3] = o
    return T


def _normal(o1, z1, o2, z2, O_prev, x_prev, tol):
    """(P1 on line 1, P2 on line 2, x): the common normal of two joint axes, x its unit direction from line 1
    to line 2 (z1 × z2 where they meet; through O_prev where they are parallel, x_prev where they coincide).
    ``tol`` (a length): closer lines meet; directions whose |z1 × z2| ≤ 1e-12 are parallel."""
    n = np.cross(z1, z2)
    if np.linalg.norm(n) > 1e-12:                                           # skew or intersecting
        w, b = o1 - o2, float(z1 @ z2)
        t1 = (b * (z2 @ w) - z1 @ w) / (1.0 - b * b)
        t2 = ((z2 @ w) - b * (z1 @ w)) / (1.0 - b * b)
        P1, P2 = o1 + t1 * z1, o2 + t2 * z2
        if np.linalg.norm(P2 - P1) <= tol:
            return P1, P1, n / np.linalg.norm(n)
        return P1, P2, (P2 - P1) / np.linalg.norm(P2 - P1)
    P1 = O_prev
    P2 = o2 + ((P1 - o2) @ z2) * z2
    if np.linalg.norm(P2 - P1) <= tol:                                      # the same line
        return P1, P1, x_prev
    return P1, P2, (P2 - P1) / np.linalg.norm(P2 - P1)


def _axes(model: Model, frame: str):
    """(points o (6, 3), unit directions z (6, 3), coordinate columns, T_WF at q = 0) of the arm's six
    revolute joints at q = 0; InputError unless the path to the frame has exactly six moving joints, all R."""
    f = model.frame(frame)
    path = model.ancestors(f.body)[1:]
    moving = [i for i in path if model.joint_type[i] != "fixed"]
    if model.coupled:
        raise InputError("the general 6R family needs six independent revolute joints; bodies "
                         f"{[model.names[i] for i in model.coupled]} have coupled (mimic) joints")
    if len(moving) != 6 or any(model.joint_type[i] != "R" for i in moving):
        raise InputError(f"the general 6R family needs six revolute joints between the ground and {frame!r}, got "
                         f"{[model.joint_type[i] for i in moving]}")
    kin = kinematics(model, np.zeros(model.nq))
    o, z = [], []
    for i in moving:
        R_WP, p_WP = kin.R_WB[model.parent[i]], kin.p_WB[model.parent[i]]
        R_WJ = R_WP @ np.asarray(model.R_PJ[i], float)
        axis = R_WJ @ np.asarray(model.axis[i], float)
        o.append(p_WP + R_WP @ np.asarray(model.p_PJ[i], float))
        z.append(axis / np.linalg.norm(axis))
    fm = kin[frame]
    T_WF = np.eye(4)
    T_WF[:3, :3], T_WF[:3, 3] = fm.R, fm.p
    return np.array(o), np.array(z), tuple(int(model.q_index[i]) for i in moving), T_WF


def _signed_angle(u, v, k) -> float:
    """The angle from u to v about the unit axis k (u, v ⊥ k)."""
    return float(np.arctan2(np.cross(u, v) @ k, u @ v))


def dh_of_arm(model: Model, frame: str, L: float) -> DHArm:
    """The standard DH chain of the 6R arm from the ground to ``frame`` (Spong's construction on the joint
    axes at q = 0): z_(i−1) along joint i's axis, x_i along the common normal from axis i to axis i + 1,

        d_i = (P1_i − O_(i−1)) · z_(i−1),  a_i = (P2_i − P1_i) · x_i,
        θ_i(0) = ∠(x_(i−1), x_i) about z_(i−1) = offset_i,  α_i = ∠(z_(i−1), z_i) about x_i,

    frame 0 on axis 1 at the foot of its common normal with axis 2 (d_1 = 0; T_W0), frame 6 = frame 5
    turned by θ_6 (a_6 = α_6 = d_6 = 0) and the rest in T_6F.
    Checked: the DH chain's forward kinematics equals the model's at three random q to 1e-9 L (ModelError
    otherwise).  L: the arm's length scale (tolerances).

    >>> import linkwork as lw
    >>> arm = dh_of_arm(lw.mechanisms.puma560(), "link6", 1.0)
    >>> np.round(np.abs(arm.alpha), 6).tolist(), np.round(np.abs(arm.a), 4).tolist()
    ([1.570796, 0.0, 1.570796, 1.570796, 1.570796, 0.0], [0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0])
    """
    o, z, cols, T_WF = _axes(model, frame)
    tol = 1e-12 * max(L, 1e-300)
    x0 = np.cross(z[0], np.eye(3)[int(np.argmin(np.abs(z[0])))])
    x_prev = x0 / np.linalg.norm(x0)
    O_prev = _normal(o[0], z[0], o[1], z[1], o[0], x_prev, 1e-9 * L)[0]           # so d_1 = 0
    T_W0 = _frame(x_prev, z[0], O_prev)
    alpha, a, d, offset = (np.zeros(6) for _ in range(4))
    for i in range(5):
        P1, P2, x = _normal(o[i], z[i], o[i + 1], z[i + 1], O_prev, x_prev, 1e-9 * L)
        d[i] = (P1 - O_prev) @ z[i]
        a[i] = (P2 - P1) @ x
        offset[i] = _signed_angle(x_prev, x, z[i])
        alpha[i] = _signed_angle(z[i], z[i + 1], x)
        x_prev, O_prev = x, P2
    T_6F = np.linalg.solve(_frame(x_prev, z[5], O_prev), T_WF)
    arm = DHArm(alpha, a, d, offset, T_W0, T_6F, cols, float(L))
    _check_dh(model, frame, arm, tol)
    return arm


def _check_dh(model: Model, frame: str, arm: DHArm, tol: float) -> None:
    rows = [dict(a=float(arm.a[i]), alpha=float(arm.alpha[i]), d=float(arm.d[i]), offset=float(arm.offset[i]))
            for i in range(6)]
    chain = from_dh(rows, base=arm.T_W0, tool=arm.T_6F)
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (3, model.nq))
    want = kinematics(model, q)[frame]
    got = kinematics(chain, q[:, list(arm.q_columns)])
    err = max(np.abs(got.p_WB[:, -1] - want.p).max() / arm.scale, np.abs(got.R_WB[:, -1] - want.R).max())
    if not err <= 1e3 * tol / arm.scale + 1e-9:
        raise ModelError(f"the DH chain of {frame!r} does not reproduce the arm (error {err:.3g}); "
                         "please report this arm")


def _rpy(R) -> np.ndarray:
    """Roll, pitch, yaw (K, 3) of rotations R (K, 3, 3) with rpy_to_R(rpy) = R, also at gimbal lock
    (cos pitch = 0: roll = 0, yaw from the remaining block)."""
    rpy = R_to_rpy(R)
    lock = np.hypot(R[:, 0, 0], R[:, 1, 0]) < 1e-9
    yaw = np.arctan2(-R[:, 0, 1], R[:, 1, 1])
    rpy[lock] = np.stack([np.zeros(lock.sum()), rpy[lock, 1], yaw[lock]], -1)
    return rpy


def family_parameters(arm: DHArm, R_WG, p_WG) -> np.ndarray:
    """The family's parameters (K, 20) for targets R_WG (K, 3, 3), p_WG (K, 3): (α_1..5, a_1..5 / L,
    d_2..5 / L) and the
    pose of frame 6 in frame 0, T_06 = T_W0⁻¹ T_WG T_6F⁻¹, as (roll, pitch, yaw, p_06 / L)."""
    R_WG, p_WG = np.asarray(R_WG, float).reshape(-1, 3, 3), np.asarray(p_WG, float).reshape(-1, 3)
    T = np.zeros((len(p_WG), 4, 4))
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R_WG, p_WG, 1.0
    T06 = np.linalg.solve(arm.T_W0, T) @ np.linalg.inv(arm.T_6F)
    dh = np.concatenate([arm.alpha[:5], arm.a[:5] / arm.scale, arm.d[1:5] / arm.scale])
    return np.concatenate([np.tile(dh, (len(T), 1)), _rpy(T06[:, :3, :3]), T06[:, :3, 3] / arm.scale], -1)


def _complex_point(fam: SixRFamily, rng, imag: float):
    """(x, p): an exact point of the incidence variety — random complex DH angles θ and constants, the
    pose (R_06, p_06) their forward kinematics, its complex roll, pitch, yaw: pitch = asin(−R₂₀),
    roll = −i log((R₂₂ + i R₂₁)/cos pitch), yaw = −i log((R₀₀ + i R₁₀)/cos pitch)."""
    z = lambda k: rng.standard_normal(k) + 1j * imag * rng.standard_normal(k)        # noqa: E731
    dh = np.concatenate([2 * np.pi * rng.random(5) + 1j * imag * rng.standard_normal(5), 1.0 + 0.3 * z(9)])
    th = 2 * np.pi * rng.random(6) + 1j * imag * rng.standard_normal(6)
    R, p = fam.fk(th, dh)
    pitch = np.arcsin(-R[2, 0])
    cp = np.cos(pitch)
    rpy = [-1j * np.log((R[2, 2] + 1j * R[2, 1]) / cp), pitch, -1j * np.log((R[0, 0] + 1j * R[1, 0]) / cp)]
    return np.ravel(np.stack([np.cos(th), np.sin(th)], -1)), np.concatenate([dh, rpy, p])


def _start_set_key(fam: SixRFamily) -> str:
    Eu, K, ang = fam.family.atoms
    return structure_key("general-6r", fam.family.exponents, Eu, K, ang, np.array([STABLE_LOOPS, FRESH]))


def _monodromy(fam: SixRFamily, seed: int) -> StartSet:
    """The start set by monodromy (see the module) from an exact point over a near-real p₀ (imaginary
    parts ~0.2, so that its 16 solutions are moderate), loops through p₀ + ½ z (z complex normal)."""
    rng = np.random.default_rng(seed)
    x0, p0 = _complex_point(fam, rng, 0.2)
    fresh_rng = np.random.default_rng(seed + 1)
    return start_set_by_monodromy(
        fam.family, x0, p0, seed=seed, stable_loops=STABLE_LOOPS, fresh=FRESH,
        random_parameters=lambda i: p0 + 0.5 * (rng.standard_normal(len(p0)) + 1j * rng.standard_normal(len(p0))),
        fresh_points=lambda i: _complex_point(fam, fresh_rng, 0.2))


@lru_cache(maxsize=1)
def general_6r_start_set() -> StartSet:
    """The family's start set (the 16 solutions over one complex parameter point): from the disk cache
    (keyed by the family's structure) or made by :func:`_monodromy` (about 6–20 s) and stored.  Its size
    is checked against the known count GENERIC_COUNT: a stored set of another size (made by an older
    tracker) is made again; monodromy runs of seeds 0, 1, 2 that stabilise short of it are discarded, and
    ConvergenceError says so if all do."""
    fam = general_6r_family()
    key = _start_set_key(fam)

    def build() -> StartSet:
        sizes = []
        for seed in range(3):
            try:
                st = _monodromy(fam, seed)
            except ConvergenceError as err:
                sizes.append(str(err))
                continue
            if len(st.solutions) == GENERIC_COUNT:
                return st
            sizes.append(f"{len(st.solutions)} solutions")
        raise ConvergenceError(f"the general 6R start set: monodromy did not reach the {GENERIC_COUNT} solutions "
                               f"(seeds 0–2: {sizes})")

    st = cached_start_set(key, len(fam.variables), build)
    if len(st.solutions) != GENERIC_COUNT:
        st = build()
        path = start_set_path(key)
        st = StartSet(st.solutions, st.p_generic, st.counts, key, "built")
        if path is not None:
            save_start_set(path, st)
    return st


@dataclass(frozen=True, eq=False)
class SixRSolutions:
    """Every isolated solution of one target (:func:`general_6r_ik`): ``q`` (k, nq) complex, the Model's
    coordinates (θ_i − offset_i on the arm's columns, 0 elsewhere; real parts wrapped into (−π, π] for the
    real ones), ``real`` and ``certified`` (k,) (Smale's α-test on the squared-up system at the solution),
    ``report``: the homotopy's counts (paths, finite, real, at_infinity, failed, path_jumps, certified,
    certified_all, separated, retries), ``complete``, ``method`` and ``start_set``."""

    q: np.ndarray
    real: np.ndarray
    certified: np.ndarray
    report: dict


def _track(fam: SixRFamily, st: StartSet, P: np.ndarray, seed: int) -> list:
    """The HomotopyResult per row of P (K, 20): the parameter homotopy, instances not complete tracked again
    with seeds seed + k (another γ arc and patch; :func:`~linkwork.homotopy.solve.with_retries`)."""
    return with_retries(track_parameters(fam.family, st, P, seed=seed),
                        lambda bad, k: track_parameters(fam.family, st, P[bad], seed=seed + k, **RETRY_STEPS))


def general_6r_ik(model: Model, frame: str, R_WG, p_WG, L: float, *, seed: int = 0) -> list:
    """Every solution q of T_WF(q) = (R_WG, p_WG) for a 6R arm, for K targets R_WG (K, 3, 3), p_WG (K, 3):
    a list of K :class:`SixRSolutions`, by the parameter homotopy of the general 6R family from its one
    start set (16 paths per target, all targets in one batch).  L: the arm's length scale.

    >>> import linkwork as lw                                               # doctest: +SKIP
    >>> m = lw.mechanisms.puma560()                                         # doctest: +SKIP
    >>> fm = lw.kinematics(m, np.array([0.3, 0.5, -1.0, 0.4, 0.6, -0.2]))["link6"]   # doctest: +SKIP
    >>> [s] = general_6r_ik(m, "link6", fm.R[None], fm.p[None], 1.0)         # doctest: +SKIP
    >>> s.report["paths"], s.report["finite"], s.report["at_infinity"], int(s.real.sum())   # doctest: +SKIP
    (16, 8, 8, 8)
    """
    R_WG, p_WG = np.asarray(R_WG, float), np.asarray(p_WG, float)
    if R_WG.ndim != 3 or R_WG.shape[1:] != (3, 3) or p_WG.shape != (len(R_WG), 3) or not (
            np.all(np.isfinite(R_WG)) and np.all(np.isfinite(p_WG))):
        raise InputError(f"general_6r_ik: finite targets R_WG (K, 3, 3) and p_WG (K, 3) needed, got {R_WG.shape}, "
                         f"{p_WG.shape}")
    arm = dh_of_arm(model, frame, L)
    fam, st = general_6r_family(), general_6r_start_set()
    P = family_parameters(arm, R_WG, p_WG)
    info = dict(method="monodromy", classes="configuration", solutions=int(len(st.solutions)),
                loops=int(st.counts[1]), paths=int(st.counts[2]), source=st.source, family="general_6r")
    out = []
    for r in _track(fam, st, P, seed):
        theta = -1j * np.log(r.solutions[:, 0::2] + 1j * r.solutions[:, 1::2]) if len(r.solutions) else \
            np.zeros((0, 6), complex)
        theta[r.real] = np.arctan2(r.solutions[r.real, 1::2].real, r.solutions[r.real, 0::2].real)
        q = np.zeros((len(theta), model.nq), complex)
        q[:, list(arm.q_columns)] = theta - arm.offset
        q[r.real] = np.pi - np.mod(np.pi - q[r.real].real, 2 * np.pi)
        cert, apart = _certify(fam, P[len(out)], r, seed + r.counts["retries"])
        report = dict(r.counts, complete=bool(r.complete), method="general_6r", start_set=info,
                      certified=int(cert[r.real].sum()), certified_all=int(cert.sum()), separated=apart)
        out.append(SixRSolutions(q, np.asarray(r.real, bool), cert, report))
    return out


def _certify(fam: SixRFamily, p: np.ndarray, r, seed: int):
    """(certified (k,), separated): Smale's α-test at every solution on the squared-up system of ``seed``
    (real ones at their real point), and whether the balls of radius 2β about them, where their zeros lie,
    are pairwise disjoint (then the certified zeros are distinct).  Done here for all (k ≤ 16 points): the
    homotopy skips the solutions it calls singular by σ_min/σ_max of the Jacobian, which is small at every
    large solution (|x| ≳ 15) however regular; the α-test's μ is the scale-free measure."""
    k = len(r.solutions)
    if not k:
        return np.zeros(0, bool), True
    C = fam.family.coefficients(p[None].astype(complex))
    d_full = PolySystem(fam.family.exponents, C).degrees
    F = PolySystem(fam.family.exponents, square_up_coefficients(C, d_full, len(fam.variables), seed))
    x = np.where(np.asarray(r.real, bool)[:, None], r.solutions.real, r.solutions)
    a = alpha_test(F, x)
    beta = np.where(a["certified"], a["beta"], np.inf)
    dist = np.linalg.norm(x[:, None] - x[None], axis=-1) + np.diag(np.full(k, np.inf))
    return a["certified"], bool(np.all(np.isfinite(beta)) and np.all(dist > 2 * (beta[:, None] + beta[None])))
