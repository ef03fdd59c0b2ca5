"""The start sets of a mechanism's closure: the family F(x; p) over its actuated values, the key of its
start set on disk, the generic points, and how the start set is made — the total-degree homotopy for small
closures (every configuration, or one solution per class with quaternions), monodromy for large ones (one
solution per class: a pose of the output frame, or a configuration).

:mod:`linkwork.loops.polynomial` derives the closure's polynomial form and solves it from these start sets
(its names are re-exported there); this module knows the form (``ps``, a
:class:`~linkwork.loops.polynomial.PolynomialSystem`) only through its attributes, and imports nothing of it.

>>> import linkwork as lw
>>> from linkwork.loops.polynomial import polynomial_system
>>> ps = polynomial_system(lw.mechanisms.four_bar(4.0, 1.0, 3.0, 3.5).compile())
>>> st = start_set(ps)
>>> len(st.solutions), _start_method(ps)
(2, 'total_degree')
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy

from ..errors import ConvergenceError, InputError
from ..homotopy.atoms import atom_form
from ..homotopy.parameter import (ParameterFamily, build_start_set, cached_start_set, rebased, start_set_path,
                                 structure_key)
from .loopmodel import output_frame
from .quaternion_form import complex_xyz_angles, quaternion_keys, start_set_by_class

__all__ = ["parameter_family", "start_set_key", "generic_parameters", "DIRECT_MAX_PATHS", "CLASSES", "complex_q",
           "class_keys", "loop_parameters", "monodromy_start_set", "start_set", "start_set_info",
           "resolve_start"]


@lru_cache(maxsize=32)
def parameter_family(ps: PolynomialSystem) -> ParameterFamily:
    """The closure as a family F(x; p) over its actuated values p (complex allowed), with its atom form
    (polynomial coefficients in cos/sin of actuated angles and in lengths: the compiled tracker) when it has one."""
    return ParameterFamily(ps.exponents, ps.coefficients, len(ps.parameters),
                           atom_form(ps.coefficient_exprs, ps.parameters, _is_angle(ps)))


def _is_angle(ps: PolynomialSystem) -> np.ndarray:
    kinds = ps.loop_model.coordinate_kinds()
    return np.array([kinds[i] == "R" for i in ps.loop_model.actuated], bool)


@lru_cache(maxsize=32)
def start_set_key(ps: PolynomialSystem) -> str:
    """The structure hash of the start set: the monomials E, which coefficients depend on the actuated
    values, which actuated values are angles, and the coefficients at a fixed probe point (they carry the
    geometry: a start set belongs to one geometry) — no names, nothing the user typed."""
    pars = set(ps.parameters)
    varies = np.array([[bool(sympy.sympify(c).free_symbols & pars) for c in row] for row in ps.coefficient_exprs])
    ang = _is_angle(ps)
    k = len(ps.parameters)
    probe = np.where(ang, 0.37 + 0.11 * np.arange(k), ps.loop_model.scale * (0.83 + 0.07 * np.arange(k)))
    C = ps.coefficients(probe[None].astype(complex)).ravel() + 0.0                 # + 0.0: no −0
    digits = " ".join(f"{v.real:.12e},{v.imag:.12e}" for v in C)                 # 13 significant digits
    return structure_key(ps.exponents, varies, ang, digits, np.array(ps.loop_model.scale))


def generic_parameters(ps: PolynomialSystem, seed: int) -> np.ndarray:
    """A random complex parameter point (k,) of the mechanism's size: lengths L (1 + ¼ z), angles
    2π u + ¼ i v (z complex normal, u uniform, v normal; seeded)."""
    rng = np.random.default_rng(seed)
    k = len(ps.parameters)
    z = rng.standard_normal(k) + 1j * rng.standard_normal(k)
    ang = 2 * np.pi * rng.random(k) + 0.25j * rng.standard_normal(k)
    return np.where(_is_angle(ps), ang, ps.loop_model.scale * (1.0 + 0.25 * z))


#: a start set is made by the total-degree homotopy up to this many paths, above it by monodromy
DIRECT_MAX_PATHS = 2000

#: what one start solution stands for: every configuration, or one pose of the output frame
CLASSES = ("configuration", "output")


def complex_q(ps: PolynomialSystem, x, values) -> np.ndarray:
    """Tree coordinates (N, nq), complex, of points x (N, n) (complex allowed): q = −i log(c + i s)
    (c + i s = e^{iq} when c² + s² = 1), q = L d; actuated = values (k,)."""
    lm = ps.loop_model
    x = np.atleast_2d(np.asarray(x, dtype=complex))
    q = np.zeros((len(x), lm.tree.nq), dtype=complex)
    q[:, list(lm.actuated)] = np.asarray(values, dtype=complex)
    for col, kind, k in ps.slots:
        q[:, col] = -1j * np.log(x[:, k] + 1j * x[:, k + 1]) if kind == "R" else lm.scale * x[:, k]
    for cols, k in ps.quaternions:              # angles whose R_x R_y R_z is R(q): the pose is R(q)'s
        q[:, list(cols)] = complex_xyz_angles(x[:, k:k + 4])
    return q


def class_keys(ps: PolynomialSystem, classes: str):
    """keys(x, p) → (N, r): what tells solutions apart — ``"output"``: the output frame's pose
    (:func:`~linkwork.loops.loopmodel.output_frame`: its position over the length scale and rotation, or a
    point frame's points), computed by the tree kinematics at complex coordinates; ``"configuration"``:
    x itself.  Holomorphic in x, so a class is carried along a path."""
    lm = ps.loop_model
    frame = output_frame(lm) if classes == "output" else None
    if frame is None:
        return lambda x, p: np.atleast_2d(np.asarray(x, dtype=complex))
    pts = lm.mechanism.point_frames.get(frame, (None,))[0]
    if ps.quaternions:                          # the pose by the recursion with R(q): no angles
        return quaternion_keys(ps, frame, pts)

    def keys(x, p):
        kin = lm.tree_kinematics(complex_q(ps, x, p), fast=False)
        if pts is not None:
            return np.concatenate([kin.frame(n).p_WF for n in pts], -1) / lm.scale
        f = kin.frame(frame)
        return np.concatenate([f.p_WF / lm.scale, f.R_WF.reshape(len(f.p_WF), -1)], -1)

    return keys


def _direct(ps: PolynomialSystem) -> bool:
    """Whether the closure is small enough for the total-degree homotopy — its start solves and, with
    start="auto", its solves — at most DIRECT_MAX_PATHS paths (the degrees of the squared-up system).
    Never with quaternions: q and −q would be two start solutions of one pose, which the monodromy
    start set by output pose tracks once."""
    return not ps.quaternions and _small(ps)


def _small(ps: PolynomialSystem) -> bool:
    d = np.sort(ps.degrees)[::-1][:len(ps.variables)]
    return float(np.prod(d.astype(float))) <= DIRECT_MAX_PATHS


def _start_method(ps: PolynomialSystem) -> str:
    """How start_set(method="auto") makes the start set: "total_degree" (every configuration), "by_class"
    (quaternions, at most DIRECT_MAX_PATHS paths: total degree, one solution per class) or "monodromy"."""
    return "total_degree" if _direct(ps) else ("by_class" if _small(ps) else "monodromy")


def _seed(ps: PolynomialSystem, fam, rng, key_seed: int):
    """A point (x, p) of the closure's incidence variety from a random complex configuration."""
    from ..homotopy.monodromy import seed_point
    lm = ps.loop_model
    ang = _is_angle(ps)
    p_scale = np.where(ang, 1.0, lm.scale)
    for attempt in range(8):
        q = 0.7 * (rng.standard_normal(lm.tree.nq) + 1j * rng.standard_normal(lm.tree.nq))
        x = ps.from_q(q)[0]
        for c, kind, k in ps.slots:
            if kind == "P":
                x[k] = q[c] * 0.5 + 0.3j
        for _, k in ps.quaternions:             # z / √(z·z): any point of the complex unit sphere (seeds
            z = rng.standard_normal(4) + 1j * rng.standard_normal(4)      # from angles: one component)
            x[k:k + 4] = z / np.sqrt(np.sum(z * z))
        try:
            return seed_point(fam, x, generic_parameters(ps, key_seed + 17 * attempt + 1), p_scale=p_scale)
        except ConvergenceError:
            continue
    raise ConvergenceError(f"monodromy: no point of the closure of {lm.mechanism.name!r} found from 8 random starts")


def loop_parameters(ps: PolynomialSystem, seed: int) -> np.ndarray:
    """A random complex parameter point for a monodromy loop: lengths L z (z complex normal: wide, so that
    loops wind around many branch points), angles 2π u + ¼ i v (u uniform, v normal; seeded): cos and sin
    of order 1 (angles z gave a 6R arm's target orientation entries ~ cosh³ 2; its loops lost 10 % of paths)."""
    rng = np.random.default_rng(seed)
    k = len(ps.parameters)
    z, u, v = rng.standard_normal(k) + 1j * rng.standard_normal(k), rng.random(k), rng.standard_normal(k)
    return np.where(_is_angle(ps), 2 * np.pi * u + 0.25j * v, ps.loop_model.scale * z)


def monodromy_start_set(ps: PolynomialSystem, classes: str = "output", *, seed: int = 0, stable_loops: int = 10):
    """The start set by monodromy (:mod:`linkwork.homotopy.monodromy`): one solution per class ("output": a pose
    of the output frame, or "configuration"), loops through :func:`loop_parameters`, then ``rebased``."""
    from ..homotopy.monodromy import start_set_by_monodromy
    fam, rng = parameter_family(ps), np.random.default_rng(seed + 4242)
    x0, p0 = _seed(ps, fam, rng, seed)
    st = start_set_by_monodromy(fam, x0, p0, classify=class_keys(ps, classes), seed=seed, stable_loops=stable_loops,
                                random_parameters=lambda i: loop_parameters(ps, seed * 1_000_003 + i + 11),
                                fresh_points=lambda i: _seed(ps, fam, rng, seed + 5000 + 31 * i))
    return rebased(fam, st, generic_parameters(ps, seed))


def start_set(ps: PolynomialSystem, *, max_paths: int = 20000, classes: str = "output", method: str = "auto"):
    """The mechanism's :class:`~linkwork.homotopy.parameter.StartSet`: loaded from the disk cache (keyed
    by :func:`start_set_key`, the method and the classes) or made — ``method="total_degree"``: two
    total-degree solves at :func:`generic_parameters` (every configuration); ``"monodromy"``:
    :func:`monodromy_start_set` (one solution per class); ``"auto"``: total degree up to
    DIRECT_MAX_PATHS paths, else monodromy; with quaternions, up to DIRECT_MAX_PATHS paths, "by_class":
    the total-degree solve reduced to one solution per class (quaternion_form.start_set_by_class)."""
    if classes not in CLASSES:
        raise InputError(f"start_set: classes must be one of {CLASSES}, got {classes!r}")
    if method not in ("auto", "total_degree", "by_class", "monodromy"):
        raise InputError(f"start_set: method must be 'auto', 'total_degree', 'by_class' or 'monodromy', got {method!r}")
    if method == "auto":
        method = _start_method(ps)
    fam = parameter_family(ps)
    if method == "total_degree":
        key = start_set_key(ps)
        build = (lambda: build_start_set(fam, generic_parameters(ps, int(key[:8], 16)), max_paths=max_paths))
    elif method == "by_class":
        key = structure_key(start_set_key(ps), "by_class", classes)
        build = (lambda: start_set_by_class(fam, generic_parameters(ps, int(key[:8], 16)), class_keys(ps, classes),
                                            max_paths=max_paths))
    else:
        seed = int(structure_key(start_set_key(ps), "monodromy", classes)[:8], 16) % 100_000   # the old loops' seed
        key = structure_key(start_set_key(ps), "monodromy", "rebased", "clean-loops", classes)      # new files
        build = (lambda: monodromy_start_set(ps, classes, seed=seed))
    if start_set_path(key) is not None:
        return cached_start_set(key, len(ps.variables), build)
    if key not in _START_SETS:                  # no writable disk cache: keep it in memory, not rebuilt per call
        if len(_START_SETS) >= 32:
            _START_SETS.pop(next(iter(_START_SETS)))
        _START_SETS[key] = cached_start_set(key, len(ps.variables), build)
    return _START_SETS[key]


_START_SETS: dict = {}


def start_set_info(ps: PolynomialSystem, classes: str = "output") -> dict:
    """What the parameter homotopy started from, for a report: method ("total_degree": two agreeing
    total-degree solves; "monodromy": loops until 10 in a row and 5 fresh points found nothing new),
    classes, solutions, and (monodromy) loops and paths, or (total degree) its paths per run."""
    st = start_set(ps, classes=classes)
    how = _start_method(ps)
    mono = how == "monodromy"
    info = dict(method="monodromy" if mono else "total_degree", classes=classes if how != "total_degree" else
                "configuration", solutions=int(len(st.solutions)), source=st.source)
    info.update(dict(loops=int(st.counts[1]), paths=int(st.counts[2])) if mono else dict(paths=int(st.counts[2])))
    return info


def resolve_start(ps: PolynomialSystem, start: str) -> str:
    """"total_degree" or "parameter" for a ``start`` of :data:`~linkwork.loops.polynomial.START_METHODS` ("auto":
    by the total degree)."""
    if start != "auto":
        return start
    return "total_degree" if _direct(ps) else "parameter"
