"""The polynomial form of a mechanism's loop closure, derived from the same recursion as Φ.

Φ(q) is the closure rows of :mod:`linkwork.loops.closure` run on the spanning tree's kinematics
(:meth:`LoopModel.phi` on a SymPy object array: the reference path).  Every revolute coordinate
enters Φ only through cos q and sin q (joint_transform's R_PM = A + cos q · B + sin q · K), every
prismatic coordinate linearly (p_PM = p_PJ + u d).  So with, for each passive coordinate,

    revolute  q_k:  (c_k, s_k) for (cos q_k, sin q_k), and the equation c_k² + s_k² − 1 = 0,
    prismatic q_k:  q_k = L · d_k    (L the mechanism's length scale: d_k is dimensionless),

and the actuated values as parameters (an actuated angle a enters the coefficients as cos a, sin a),
Φ becomes a polynomial system in (c, s, d) whose coefficients are functions of the parameters —
nothing in it is written by hand for a mechanism.  Rows that vanish identically (a planar
mechanism's out-of-plane rows) are dropped, and terms below 1e-12 of their row's largest, both
measured at typical values (variables 1, actuated lengths L, angles 0.7) — the rounding of rotation
matrices, cos(π/2) ≈ 6e-17 — are set to zero so that they do not raise the degrees.

A passive spherical tree joint (x-y-z parts R_x(a) R_y(b) R_z(c)) is written by ``spherical``:
``"angles"`` (the default of :func:`polynomial_system`) as its three (c, s) pairs — entries cubic, two angle
triples per pose, badly scaled solutions near cos b = 0 —, ``"quaternion"`` (the default of
:func:`cached_polynomial_system`, which the solvers use) as a unit quaternion (w, x, y, z) with
R = (w² − |v|²) I + 2 v vᵀ + 2 w [v]× and the equation w² + x² + y² + z² − 1 = 0, substituted in the same
recursion (:mod:`linkwork.loops.quaternion_form`) and the rows reduced modulo that equation; q and −q
are one pose.  ``to_q`` maps the solution back to the tree's x-y-z angles.

>>> from linkwork.mechanisms.parallel import four_bar
>>> ps = polynomial_system(four_bar(4.0, 1.0, 3.0, 3.5).compile())
>>> [str(v) for v in ps.variables], [str(p) for p in ps.parameters], ps.degrees.tolist()
(['c_phi3', 's_phi3', 'c_theta4', 's_theta4'], ['theta2'], [1, 1, 2, 2])
>>> r, q = homotopy_solve(ps, {"theta2": 0.5})
>>> r.counts["paths"], r.counts["finite"], r.counts["real"], r.complete
(4, 2, 2, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Mapping

import numpy as np
import sympy

from ..errors import InputError, ModelError
from ..homotopy import PolySystem, monomial_form, solve_polynomials
from ..homotopy.solve import with_retries
from ..homotopy.parameter import RETRY_STEPS, track_parameters
from .errors import NoAssemblyError, refuse_helical
from .loopmodel import LoopModel
from .options import check_options
from .quaternion_form import (SPHERICAL_FORMS, closure_rows, quaternion_of_xyz, reduce_unit, spherical_tree_joints,
                              xyz_angles)
from .results import LoopSolution
from .start_sets import (CLASSES, DIRECT_MAX_PATHS, class_keys, complex_q, generic_parameters,
                         loop_parameters, monodromy_start_set, parameter_family, resolve_start, start_set,
                         start_set_info, start_set_key)

__all__ = ["PolynomialSystem", "polynomial_system", "cached_polynomial_system", "homotopy_solve", "homotopy_modes",
           "HomotopyModes", "CHOP", "parameter_family", "generic_parameters", "start_set_key", "start_set",
           "homotopy_solve_batch", "homotopy_modes_batch", "real_mode_counts", "START_METHODS", "DIRECT_MAX_PATHS",
           "CLASSES", "complex_q", "class_keys", "loop_parameters", "monodromy_start_set", "resolve_start", "start_set_info"]

#: how homotopy_solve starts: every path of the total-degree homotopy, the cached generic start set, or
#: "auto" (total degree up to DIRECT_MAX_PATHS paths, else the start set)
START_METHODS = ("auto", "total_degree", "parameter")

#: term coefficients below CHOP × the row's largest are rounding, set to zero
CHOP = 1e-12


@dataclass(frozen=True, eq=False)
class PolynomialSystem:
    """A mechanism's closure as polynomials: ``variables`` (SymPy symbols c_/s_ per passive revolute,
    d_ per passive prismatic, dimensionless), ``parameters`` (one symbol per actuated value, in the
    mechanism's units), ``equations`` (closure rows, then the circles c² + s² − 1, then the unit
    quaternions' w² + x² + y² + z² − 1), their monomial form ``exponents`` (T, n) and
    ``coefficient_exprs`` (m, T), and ``slots``: per passive tree coordinate not in a quaternion (column
    in q, kind "R"/"P", index of its first variable); ``rows``: the row of Φ each closure equation is
    (the first ``len(rows)`` equations); ``quaternions``: per spherical joint in the quaternion form
    (its three columns a, b, c in q, index of its w; x, y, z follow)."""

    loop_model: LoopModel
    variables: tuple
    parameters: tuple
    equations: tuple
    exponents: np.ndarray
    coefficient_exprs: np.ndarray
    slots: tuple
    coefficient_function: object
    rows: tuple = ()
    quaternions: tuple = ()

    @property
    def degrees(self) -> np.ndarray:
        return self.system_at(np.zeros(len(self.parameters)) + 0.3).degrees

    def coefficients(self, values) -> np.ndarray:
        """C (B, m, T) for actuated values (B, k) or (k,) (``parameters`` order); complex values (a generic
        parameter point) give the holomorphic continuation (cos, sin of a complex angle)."""
        v = np.atleast_2d(np.asarray(values, dtype=complex if np.iscomplexobj(values) else float))
        if v.shape[-1] != len(self.parameters):
            raise InputError(f"{len(self.parameters)} actuated values needed ({[str(p) for p in self.parameters]}), "
                             f"got shape {np.shape(values)}")
        flat = self.coefficient_function(*v.T)
        m, T = self.coefficient_exprs.shape
        C = np.empty((len(v), m * T), dtype=complex)
        for j, c in enumerate(flat):                    # a constant entry broadcasts down its column
            C[:, j] = c
        return C.reshape(len(v), m, T)

    def system_at(self, values) -> PolySystem:
        """The :class:`~linkwork.homotopy.PolySystem` for actuated values (B, k) or (k,)."""
        return PolySystem(self.exponents, self.coefficients(values))

    def evaluate(self, x, values):
        """(F (N, m), J (N, m, n)) at points x (N, n) for one set of actuated values (k,)."""
        return self.system_at(values).evaluate(np.atleast_2d(x))

    def to_q(self, x, values) -> np.ndarray:
        """Tree coordinates (N, nq) of real points x (N, n): q = atan2(s, c), q = L d, a quaternion's x-y-z
        angles (:func:`~linkwork.loops.quaternion_form.xyz_angles`, |b| ≤ π/2); actuated = values ((k,) or (N, k))."""
        lm = self.loop_model
        x = np.real(np.atleast_2d(x))
        q = np.zeros((len(x), lm.tree.nq))
        q[:, list(lm.actuated)] = np.asarray(values, dtype=float)
        for col, kind, k in self.slots:
            q[:, col] = np.arctan2(x[:, k + 1], x[:, k]) if kind == "R" else lm.scale * x[:, k]
        for cols, k in self.quaternions:
            q[:, list(cols)] = xyz_angles(x[:, k:k + 4])
        return q

    def from_q(self, q) -> np.ndarray:
        """The variables (N, n) of tree coordinates q (N, nq) (complex q: their holomorphic continuation)."""
        q = np.atleast_2d(np.asarray(q, dtype=complex if np.iscomplexobj(q) else float))
        x = np.zeros((len(q), len(self.variables)), dtype=q.dtype)
        for col, kind, k in self.slots:
            if kind == "R":
                x[:, k], x[:, k + 1] = np.cos(q[:, col]), np.sin(q[:, col])
            else:
                x[:, k] = q[:, col] / self.loop_model.scale
        for cols, k in self.quaternions:
            x[:, k:k + 4] = quaternion_of_xyz(q[:, list(cols)])
        return x


def _chop(expr, typical: dict):
    """expr expanded, with the terms whose size at ``typical`` values (variables 1, lengths L, angles 0.7)
    is below CHOP × the largest set to zero."""
    terms = sympy.Add.make_args(sympy.expand(expr))
    mags = [abs(complex(sympy.N(t.xreplace(typical)))) for t in terms]
    big = max(mags, default=0.0)
    return sympy.Add(*[t for t, m in zip(terms, mags) if m > CHOP * big])


def _symbols(lm: LoopModel, joints: tuple = ()):
    """(q as a SymPy object array, variables, parameters (``actuated_names`` order), sin/cos replacements,
    slots, quaternion slots, quaternion symbols): the spherical ``joints`` get (w, x, y, z) at their
    first column, their columns of q are left unused."""
    refuse_helical(lm.tree, "the polynomial (homotopy) form of the closure")
    kinds = lm.coordinate_kinds()
    q = np.empty(lm.tree.nq, dtype=object)
    parameters = [sympy.Symbol(f"a{k}", real=True) for k in range(len(lm.actuated))]
    variables, repl, slots, qslots, quats = [], {}, [], [], []
    first = {s.cols[0]: s for s in joints}
    rest = {c for s in joints for c in s.cols[1:]}
    for i, name in enumerate(lm.q_names):
        if i in first:
            qt = [sympy.Symbol(f"q{e}_{first[i].name}") for e in "wxyz"]
            qslots.append((first[i].cols, len(variables)))
            quats.append(tuple(qt))
            variables += qt
        elif i in rest:
            continue
        elif i in lm.actuated:
            q[i] = parameters[lm.actuated.index(i)]
        elif kinds[i] == "R":
            th = sympy.Symbol(f"_q{i}", real=True)
            c, s = sympy.Symbol(f"c_{name}"), sympy.Symbol(f"s_{name}")
            q[i] = th
            repl[sympy.cos(th)], repl[sympy.sin(th)] = c, s
            slots.append((i, "R", len(variables)))
            variables += [c, s]
        else:
            d = sympy.Symbol(f"d_{name}")
            q[i] = lm.scale * d
            slots.append((i, "P", len(variables)))
            variables.append(d)
    return q, variables, parameters, repl, tuple(slots), tuple(qslots), tuple(quats)


def polynomial_system(lm: LoopModel, spherical: str = "angles") -> PolynomialSystem:
    """The polynomial closure of a compiled mechanism (see the module): derived from :meth:`LoopModel.phi`
    on symbols, checked to be polynomial in the variables (ModelError otherwise).  ``spherical``: how a
    passive spherical tree joint is written, "angles" (three (c, s) pairs) or "quaternion" (a unit
    quaternion, :mod:`linkwork.loops.quaternion_form`).

    >>> from linkwork.mechanisms.parallel import three_rps
    >>> ps = polynomial_system(three_rps(0.7, 1.0).compile(), spherical="quaternion")
    >>> [str(v) for v in ps.variables[6:]], ps.quaternions, str(ps.equations[-1])
    (['qw_s1', 'qx_s1', 'qy_s1', 'qz_s1'], (((6, 7, 8), 6),), 'qw_s1**2 + qx_s1**2 + qy_s1**2 + qz_s1**2 - 1')
    """
    if lm.tree.is_symbolic:
        raise InputError("polynomial_system needs a numeric mechanism (no symbolic lengths)")
    if spherical not in SPHERICAL_FORMS:
        raise InputError(f"polynomial_system: spherical must be one of {SPHERICAL_FORMS}, got {spherical!r}")
    joints = spherical_tree_joints(lm) if spherical == "quaternion" else ()
    q, variables, parameters, repl, slots, qslots, quats = _symbols(lm, joints)
    rows = closure_rows(lm, q, joints, quats) if joints else lm.phi(q, fast=False)
    thetas = {sympy.Symbol(f"_q{i}", real=True) for i, _, _ in [s for s in slots if s[1] == "R"]}
    eqs, kept = [], []
    kinds = lm.coordinate_kinds()
    typical = {v: 1.0 for v in variables}
    typical.update({p: (lm.scale if kinds[i] == "P" else 0.7) for p, i in zip(parameters, lm.actuated)})
    for i, r in enumerate(rows):
        e = sympy.expand(sympy.sympify(r)).xreplace(repl)
        e = _chop(reduce_unit(e, quats) if quats else e, typical)
        if e.free_symbols & thetas:
            raise ModelError(f"closure row {r} is not polynomial in (cos q, sin q) of its angles")
        if e.free_symbols & set(variables):
            eqs.append(e)
            kept.append(i)
        elif e != 0 and not e.free_symbols:
            raise ModelError(f"a closure row does not depend on the passive coordinates and is {e} ≠ 0")
    for _, kind, k in slots:
        if kind == "R":
            eqs.append(variables[k] ** 2 + variables[k + 1] ** 2 - 1)
    eqs += [sum(v * v for v in qt) - 1 for qt in quats]
    named = [sympy.Symbol(n, real=True) for n in lm.actuated_names]
    eqs = [e.xreplace(dict(zip(parameters, named))) for e in eqs]
    E, Cx = monomial_form(eqs, variables)
    fn = sympy.lambdify(named, list(Cx.ravel()), "numpy")
    return PolynomialSystem(lm, tuple(variables), tuple(named), tuple(eqs), E, Cx, slots, fn, tuple(kept), qslots)


def homotopy_solve(ps: PolynomialSystem, actuated: Mapping, *, seed: int = 0, max_paths: int = 20000,
                   start: str = "total_degree", classes: str = "output"):
    """(HomotopyResult, q (k, nq)): every isolated solution of the closure for one set of actuated values
    (a mapping name -> value), and the tree coordinates of the real ones (in ``result.real`` order).

    ``start="total_degree"`` tracks all Π d_i paths; ``start="parameter"`` only the paths of the cached
    generic start set (:func:`start_set`, one solution per ``classes``), along the parameter homotopy
    (docs/homotopy.md); ``"auto"``: total degree up to DIRECT_MAX_PATHS paths, else parameter."""
    values = ps.loop_model.actuated_values(actuated, "actuated")
    if values.ndim != 1:
        raise InputError("homotopy_solve takes one set of actuated values (scalars), not a batch "
                         "(homotopy_solve_batch takes many)")
    if start not in START_METHODS:
        raise InputError(f"homotopy_solve: start must be one of {START_METHODS}, got {start!r}")
    start = resolve_start(ps, start)
    if start == "parameter":
        [r], [q] = homotopy_solve_batch(ps, values[None], seed=seed, max_paths=max_paths, classes=classes)
        return r, q
    r = solve_polynomials(ps.system_at(values), seed=seed, max_paths=max_paths)
    return r, ps.to_q(r.solutions[r.real], values)


def homotopy_solve_batch(ps: PolynomialSystem, values, *, seed: int = 0, max_paths: int = 20000,
                         classes: str = "output"):
    """(results, qs): per set of actuated values — ``values`` an array (K, k) in ``parameters`` order or
    a mapping name -> array (K,) — its HomotopyResult (``counts["paths"]`` = the start set's size) and the
    tree coordinates (r, nq) of its real solutions; all K × S paths tracked in one batch.  With a
    monodromy start set (``classes="output"``) there is one path per output pose, so the results list
    one solution per pose.  An instance whose paths did not all end cleanly (a failure or a jump) is
    tracked again with another γ and patch (:func:`~linkwork.homotopy.solve.with_retries`, up to
    ``homotopy.solve.RETRIES`` times); ``counts["retries"]`` says how often."""
    if isinstance(values, Mapping):
        values = ps.loop_model.actuated_values(values, "actuated")
    V = np.atleast_2d(np.asarray(values, dtype=float))
    if V.ndim != 2 or V.shape[1] != len(ps.parameters) or not np.all(np.isfinite(V)):
        raise InputError(f"homotopy_solve_batch: finite values (K, {len(ps.parameters)}) needed, got {np.shape(values)}")
    st = start_set(ps, max_paths=max_paths, classes=classes)
    fam = parameter_family(ps)
    results = with_retries(track_parameters(fam, st, V, seed=seed),
                           lambda bad, k: track_parameters(fam, st, V[bad], seed=seed + k, **RETRY_STEPS))
    real = [np.real(r.solutions[r.real]).reshape(-1, len(ps.variables)) for r in results]
    q = ps.to_q(np.concatenate(real), np.repeat(V, [len(x) for x in real], axis=0))   # one call for all
    return results, np.split(q, np.cumsum([len(x) for x in real])[:-1])


class HomotopyModes(list):
    """The real assembly modes found by homotopy (a list of :class:`~linkwork.loops.LoopSolution`), with
    ``report``: the path counts of :class:`~linkwork.homotopy.HomotopyResult` plus ``complete``,
    ``method``, ``modes`` and ``mode_certified`` (one flag per listed mode: Smale's α-test passed), and ``result``."""

    report: dict
    result: object

    def __repr__(self) -> str:
        """One line: ``HomotopyModes(2 modes, homotopy, complete)`` (the modes themselves: ``list(modes)``)."""
        rep = getattr(self, "report", None) or {}
        done = "complete" if rep.get("complete") else "not complete"
        return f"{type(self).__name__}({len(self)} modes, {rep.get('method', 'homotopy')}, {done})"


@lru_cache(maxsize=32)
def cached_polynomial_system(lm: LoopModel, spherical: str = "quaternion") -> PolynomialSystem:
    """:func:`polynomial_system`, memoised per compiled model and ``spherical`` (the latest 32); spherical
    tree joints as unit quaternions by default (the form the solvers use)."""
    return polynomial_system(lm, spherical)


def _distinct_configurations(lm: LoopModel, q: np.ndarray) -> list:
    """Indices of q (k, nq) whose bodies' poses differ (positions over the length scale, to 1e-8)."""
    kin = lm.tree_kinematics(q)
    keys = np.concatenate([kin.p_WB.reshape(len(q), -1) / lm.scale, kin.R_WB.reshape(len(q), -1)], -1)
    keep: list[int] = []
    for i in range(len(q)):
        if all(np.abs(keys[i] - keys[j]).max() > 1e-8 for j in keep):
            keep.append(i)
    return keep


def _modes(lm: LoopModel, r, q, start: str, start_info: dict | None = None) -> HomotopyModes:
    """The HomotopyModes (maybe empty) of one result r and its real solutions' coordinates q."""
    report = dict(r.counts, complete=bool(r.complete), method="homotopy", start=start, start_set=start_info)
    keep = _distinct_configurations(lm, q) if len(q) else []
    cert = r.certified[r.real]
    res = np.abs(lm.phi(q[keep])).max(-1) if keep else np.zeros(0)
    out = HomotopyModes(LoopSolution(lm, q[k], res[i], np.int64(0), np.bool_(res[i] <= 1e-10 * lm.scale ** 2))
                        for i, k in enumerate(keep))
    out.report = dict(report, modes=len(keep), mode_certified=[bool(cert[k]) for k in keep])
    out.result = r
    return out


def _compiled(mechanism, actuated):
    if not isinstance(actuated, Mapping):
        raise InputError(f"actuated must map joint names to values, got {type(actuated).__name__}")
    lm = mechanism.compile(tuple(actuated) if set(actuated) != set(mechanism.actuated) else None)
    if not (lm.n_constraints and lm.passive):
        raise InputError(f"{lm.mechanism.name!r} has no closure equation in a passive coordinate: its one "
                         "configuration is given by the actuated values (lw.solve returns it)")
    return lm, cached_polynomial_system(lm)


def homotopy_modes(mechanism, actuated: Mapping, *, seed: int = 0, start: str = "auto",
                   distinct: str = "output") -> HomotopyModes:
    """Every real assembly mode of ``mechanism`` for one set of ``actuated`` values, by homotopy on its
    polynomial closure (``start``: "total_degree", "parameter" from the cached generic start set, or
    "auto": total degree up to DIRECT_MAX_PATHS paths, else parameter; ``distinct``: what a start
    solution of a monodromy-made start set stands for, "output" (a pose of the output frame: U-joint
    flips and angle doubles are not tracked twice) or "configuration"): a
    :class:`HomotopyModes` list (one LoopSolution per distinct configuration: equal body poses count once),
    its ``report`` saying how every path ended.  The list is complete (with probability one) only when
    ``report["complete"]``.  Raises NoAssemblyError when no real solution exists (the report's counts in
    the message).

    >>> from linkwork.mechanisms.parallel import slider_crank
    >>> modes = homotopy_modes(slider_crank(1.0, 3.0), {"theta": 0.0})
    >>> sorted(round(float(s.q["s"]), 9) for s in modes), modes.report["complete"], modes.report["mode_certified"]
    ([-2.0, 4.0], True, [True, True])
    """
    lm, ps = _compiled(mechanism, actuated)
    check_options("homotopy_modes", seed=seed)
    if distinct not in CLASSES:
        raise InputError(f"homotopy_modes: distinct must be one of {CLASSES}, got {distinct!r}")
    start = resolve_start(ps, start)
    r, q = homotopy_solve(ps, actuated, seed=seed, start=start, classes=distinct)
    out = _modes(lm, r, q, start, start_set_info(ps, distinct) if start == "parameter" else None)
    if not len(out):
        rep = {k: v for k, v in out.report.items() if k not in ("modes", "mode_certified")}
        raise NoAssemblyError(f"no real assembly mode for actuated values {dict(actuated)}: homotopy counts {rep}")
    return out


def homotopy_modes_batch(mechanism, actuated: Mapping, *, seed: int = 0, distinct: str = "output") -> list:
    """:func:`homotopy_modes` for many sets of actuated values at once (a mapping name -> array (K,)), by
    the parameter homotopy from the cached start set, all paths in one batch: a list of K
    :class:`HomotopyModes` (an empty one, with its report, where nothing assembles).

    >>> from linkwork.mechanisms.parallel import four_bar
    >>> out = homotopy_modes_batch(four_bar(4.0, 1.0, 3.0, 3.5), {"theta2": [0.1, 0.5, 0.9]})
    >>> [(len(m), m.report["paths"], m.report["finite"], m.report["complete"]) for m in out]
    [(2, 2, 2, True), (2, 2, 2, True), (2, 2, 2, True)]
    """
    lm, ps = _compiled(mechanism, actuated)
    results, qs = homotopy_solve_batch(ps, actuated, seed=seed, classes=distinct)
    info = start_set_info(ps, distinct)
    return [_modes(lm, r, q, "parameter", info) for r, q in zip(results, qs)]


def real_mode_counts(mechanism, grid: Mapping, fixed: Mapping | None = None, *, seed: int = 0):
    """(counts, n_complex) over a 2-D slice of actuator space: ``grid`` maps two actuated names to 1-D
    arrays a (n1,), b (n2,), ``fixed`` gives the other actuated values.  counts[i, j] is the number of
    real assembly modes (distinct configurations, as :func:`homotopy_modes`) at (a[i], b[j]), or −1
    where the solve was not complete; n_complex is the start set's size S, the generic number of complex
    solutions, so 0 ≤ counts ≤ S.  All n1 · n2 · S paths of the parameter homotopy run in one batch.
    The count changes only across direct-kinematic singularities (two real modes meet and turn complex).

    A five-bar (cranks 1 at pivots 1 apart, distal links 1.2): 2 real modes where the elbows are closer
    than 2.4, none where they are farther apart:

    >>> from linkwork.loops.mechanism import Mechanism
    >>> five = (Mechanism("five_bar", actuated=["theta1", "theta2"], cut=["pe"])
    ...         .add_joint("theta1", "R", "ground", "prox1")
    ...         .add_joint("phi1", "R", "prox1", "dist1", xyz=(1.0, 0, 0))
    ...         .add_joint("theta2", "R", "ground", "prox2", xyz=(1.0, 0, 0))
    ...         .add_joint("phi2", "R", "prox2", "dist2", xyz=(1.0, 0, 0))
    ...         .add_joint("pe", "R", "dist1", "dist2", xyz=(1.2, 0, 0), child_xyz=(1.2, 0, 0)))
    >>> counts, S = real_mode_counts(five, {"theta1": [0.0, 3.0], "theta2": [-1.0, 2.0]})
    >>> counts.tolist(), S
    ([[2, 2], [0, 2]], 2)
    """
    fixed = dict(fixed or {})
    names = list(grid)
    if len(names) != 2 or set(names) & set(fixed):
        raise InputError(f"real_mode_counts: grid needs exactly two actuated names not in fixed, got {names}")
    if sorted(names + list(fixed)) != sorted(mechanism.actuated):
        raise InputError(f"real_mode_counts: grid and fixed must name the actuated values "
                         f"{', '.join(mechanism.actuated)} once each, got {', '.join(names + list(fixed))}")
    a, b = (np.asarray(grid[k], dtype=float) for k in names)
    if a.ndim != 1 or b.ndim != 1 or not (a.size and b.size) or not np.all(np.isfinite(np.r_[a, b])):
        raise InputError(f"real_mode_counts: two finite 1-D arrays needed, got shapes {a.shape}, {b.shape}")
    A, B = np.meshgrid(a, b, indexing="ij")
    values = {names[0]: A.ravel(), names[1]: B.ravel()}
    values.update({k: np.full(A.size, float(v)) for k, v in fixed.items()})
    out = homotopy_modes_batch(mechanism, values, seed=seed)
    counts = np.array([len(m) if m.report["complete"] else -1 for m in out], dtype=int).reshape(A.shape)
    return counts, int(out[0].report["paths"])
