"""Spherical tree joints as unit quaternions in the polynomial form of a loop closure.

A spherical joint of the tree is three revolute parts about x, y, z (:data:`linkwork.joints.JOINTS`),
R_PM = R_PJ · R_x(a) R_y(b) R_z(c): written with three (c, s) pairs its entries are cubic, every pose has two
angle triples (a + π, π − b, c + π), and near the gimbal lock cos b = 0 the solutions of the polynomial
system run off to large values.  :func:`closure_rows` runs the same outward recursion as Φ
(:func:`linkwork.kinematics.body_step` body by body, then :func:`~linkwork.loops.closure.closure_vectors`
and :func:`~linkwork.loops.closure.phi_of`), with the joint's three parts replaced by one rotation of a
quaternion q = (w, x, y, z), v = (x, y, z):

    R(q) = (w² − |v|²) I + 2 v vᵀ + 2 w [v]×,          w² + x² + y² + z² − 1 = 0           (Q1)

quadratic in q, with no representation singularity; q and −q are the same pose (the output-pose classes
of a monodromy start set merge them).  :func:`reduce_unit` takes each closure row to its normal form
modulo (Q1) (w² → 1 − |v|²: at most linear in w), which removes the |q|⁴ terms of squared lengths.
Back to the tree's x-y-z angles (:func:`xyz_angles`): b and a from the third column R e_z =
(sin b, −sin a cos b, cos a cos b), then c from (R_x(a) R_y(b))ᵀ R = R_z(c) — exact to rounding also at
cos b = 0 (any a then serves, c takes up the rest); :func:`quaternion_of_xyz` is the inverse, the half-angle
product q_x(a) ⊗ q_y(b) ⊗ q_z(c) (holomorphic: complex angles give the complex quaternion).

>>> import numpy as np
>>> from linkwork.so3 import rot_x, rot_y, rot_z
>>> abc = np.array([[0.3, np.pi / 2, -0.4], [2.0, -0.7, 3.0]])
>>> Q = quaternion_of_xyz(abc)
>>> R = rotation(Q)
>>> bool(np.allclose(R[1], rot_x(2.0) @ rot_y(-0.7) @ rot_z(3.0)))
True
>>> back = xyz_angles(Q)
>>> bool(np.allclose(rotation(quaternion_of_xyz(back)), R, atol=1e-15))
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy

from ..errors import ConvergenceError
from ..homotopy import StartSet, solve_polynomials
from ..homotopy.certify import condition_number
from ..kinematics import BodyState, body_constants, body_step
from .closure import closure_vectors, phi_of

__all__ = ["SphericalJoint", "spherical_tree_joints", "rotation", "quaternion_of_xyz", "xyz_angles",
           "complex_xyz_angles", "tree_poses", "quaternion_keys", "closure_rows", "reduce_unit", "SPHERICAL_FORMS",
           "start_set_by_class", "MU_MAX"]

#: how polynomial_system writes a passive spherical tree joint: three (c, s) pairs, or a unit quaternion
SPHERICAL_FORMS = ("angles", "quaternion")

_XYZ = np.eye(3)


@dataclass(frozen=True)
class SphericalJoint:
    """A passive spherical joint of the tree written as a quaternion: its ``name``, its three tree
    coordinate columns ``cols`` (a, b, c of R_x(a) R_y(b) R_z(c)) and its three bodies ``bodies``
    (the two intermediate frames, then the child)."""

    name: str
    cols: tuple
    bodies: tuple


def _referenced_bodies(lm) -> set:
    plan = lm.plan
    used = {int(b) for b in plan.dir_body} | {int(b) for b in plan.pt_body} | {int(b) for b, _ in plan.targets}
    return used | {int(f.body) for f in lm.tree.frames.values()}


def spherical_tree_joints(lm) -> tuple:
    """The spherical joints of ``lm``'s tree that take the quaternion form: all three coordinates passive,
    the default x, y, z axes, and no row, point or frame on the two intermediate bodies (others keep
    their (c, s) pairs).

    >>> from linkwork.mechanisms.parallel import stewart_gough_ss
    >>> import numpy as np
    >>> a = np.linspace(0, 2 * np.pi, 7)[:6]
    >>> ring = np.stack([np.cos(a), np.sin(a), 0 * a], 1)
    >>> [(s.name, s.cols) for s in spherical_tree_joints(stewart_gough_ss(ring, 0.5 * ring[::-1]).compile())]
    [('rot', (3, 4, 5))]
    """
    tree, out = lm.tree, []
    used = _referenced_bodies(lm)
    for j in lm.tree_joints:
        if j.type != "spherical":
            continue
        cols = tuple(tree.q_names.index(n) for n in j.coord_names)
        bodies = tuple(tree.names.index(n) for n in (f"{j.child}__1", f"{j.child}__2", j.child))
        ok = not (set(cols) & set(lm.actuated)) and not (set(bodies[:2]) & used)
        ok = ok and all(tree.joint_type[b] == "R" and tree.q_index[b] == c for b, c in zip(bodies, cols))
        ok = ok and all(np.array_equal(tree.axis[b], _XYZ[k]) for k, b in enumerate(bodies))
        ok = ok and tree.parent[bodies[1]] == bodies[0] and tree.parent[bodies[2]] == bodies[1]
        ok = ok and not (tree.has_post[bodies[0]] or tree.has_post[bodies[1]])
        ok = ok and all(np.array_equal(tree.R_PJ[b], np.eye(3)) and not np.any(tree.p_PJ[b]) for b in bodies[1:])
        if ok:
            out.append(SphericalJoint(j.name, cols, bodies))
    return tuple(out)


def rotation(Q):
    """R(q) (..., 3, 3) of quaternions Q (..., 4), by (Q1): exact on the unit sphere, homogeneous quadratic
    (numbers, complex numbers or SymPy objects)."""
    Q = np.asarray(Q)
    w, x, y, z = (Q[..., k] for k in range(4))
    n = w * w - x * x - y * y - z * z
    return np.stack([np.stack([n + 2 * x * x, 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), n + 2 * y * y, 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), n + 2 * z * z], -1)], -2)


def quaternion_of_xyz(abc) -> np.ndarray:
    """q (..., 4) of R_x(a) R_y(b) R_z(c) for angles abc (..., 3): the Hamilton product of the half-angle
    quaternions (cos a/2, sin a/2, 0, 0) ⊗ (cos b/2, 0, sin b/2, 0) ⊗ (cos c/2, 0, 0, sin c/2)."""
    abc = np.asarray(abc)
    ca, cb, cc = (np.cos(abc[..., k] / 2) for k in range(3))
    sa, sb, sc = (np.sin(abc[..., k] / 2) for k in range(3))
    return np.stack([ca * cb * cc - sa * sb * sc, sa * cb * cc + ca * sb * sc,
                     ca * sb * cc - sa * cb * sc, ca * cb * sc + sa * sb * cc], -1)


def _rx_ry(a, b):
    """R_x(a) R_y(b) (..., 3, 3) (complex angles allowed)."""
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    z = 0 * a
    return np.stack([np.stack([cb, z, sb], -1), np.stack([sa * sb, ca, -sa * cb], -1),
                     np.stack([-ca * sb, sa, ca * cb], -1)], -2)


def xyz_angles(Q) -> np.ndarray:
    """Real x-y-z angles (..., 3), |b| ≤ π/2, of quaternions Q (..., 4) (normalised first): b, a from
    R e_z, then c from (R_x(a) R_y(b))ᵀ R = R_z(c), so that R_x(a) R_y(b) R_z(c) = R(q) to rounding."""
    Q = np.real(np.asarray(Q))
    R = rotation(Q / np.linalg.norm(Q, axis=-1, keepdims=True))
    r = R[..., :, 2]
    b = np.arctan2(r[..., 0], np.hypot(r[..., 1], r[..., 2]))
    a = np.arctan2(-r[..., 1], r[..., 2])
    M = np.einsum("...ji,...jk->...ik", _rx_ry(a, b), R)
    return np.stack([a, b, np.arctan2(M[..., 1, 0], M[..., 0, 0])], -1)


def complex_xyz_angles(Q) -> np.ndarray:
    """Complex x-y-z angles (..., 3) with R_x(a) R_y(b) R_z(c) = R(q) for complex quaternions on the
    complex unit sphere (the holomorphic continuation of :func:`xyz_angles`, away from cos b = 0):
    cos b = √(r₁² + r₂²), e^{ib} = cos b + i r₀, e^{ia} = (r₂ − i r₁)/cos b (r = R e_z), then
    e^{ic} = M₀₀ + i M₁₀ with M = (R_x(a) R_y(b))ᵀ R."""
    R = rotation(np.asarray(Q, dtype=complex))
    r = R[..., :, 2]
    cb = np.sqrt(r[..., 1] ** 2 + r[..., 2] ** 2)
    b = -1j * np.log(cb + 1j * r[..., 0])
    a = -1j * np.log((r[..., 2] - 1j * r[..., 1]) / cb)
    M = np.einsum("...ji,...jk->...ik", _rx_ry(a, b), R)
    return np.stack([a, b, -1j * np.log(M[..., 0, 0] + 1j * M[..., 1, 0])], -1)


def _inputs(tree, i: int, q, cos, sin):
    """(c, s, d) of body i's joint from the coordinates q (..., nq) (cos/sin of a revolute angle)."""
    k = tree.q_index[i]
    if k < 0:
        return None, None, None
    return (cos(q[..., k]), sin(q[..., k]), None) if tree.joint_type[i] == "R" else (None, None, q[..., k])


def tree_poses(lm, q, joints, quaternions):
    """(R_WB (..., n_bodies, 3, 3), p_WB (..., n_bodies, 3)): the outward recursion of
    :func:`linkwork.kinematics.kinematics` at the coordinates q (..., nq) — SymPy objects (nq,), or numbers,
    complex allowed —, except that each spherical joint of ``joints`` (its coordinates in q unused) moves
    by R(q) of (Q1) for its quaternion in ``quaternions`` ((..., 4) each): its child's state is one fixed
    step with R_PJ R(q) in place of R_PJ R_x R_y R_z.  The two intermediate bodies of such a joint get
    zeros (nothing reads them)."""
    tree = lm.tree
    symbolic = isinstance(q, np.ndarray) and q.dtype == object
    cos, sin = (np.vectorize(sympy.cos), np.vectorize(sympy.sin)) if symbolic else (np.cos, np.sin)
    q = np.asarray(q, dtype=object if symbolic else complex)
    consts = body_constants(tree, symbolic)
    inner = {b for j in joints for b in j.bodies[:2]}
    child = {j.bodies[2]: (j, np.asarray(qt, dtype=q.dtype)) for j, qt in zip(joints, quaternions)}
    zero = np.zeros(q.shape[:-1] + (3,), dtype=q.dtype)
    I3 = np.broadcast_to(np.eye(3, dtype=int).astype(q.dtype), q.shape[:-1] + (3, 3))
    states = [BodyState(I3, zero)]
    for i in range(1, tree.n_bodies):
        if i in inner:
            states.append(BodyState(0 * I3, zero))
        elif i in child:
            j, qt = child[i]
            first = consts[j.bodies[0]]
            k = consts[i]._replace(R_PJ=first.R_PJ @ rotation(qt), p_PJ=first.p_PJ)
            states.append(body_step(states[tree.parent[j.bodies[0]]], "fixed", k, tree.has_post[i]))
        else:
            states.append(body_step(states[tree.parent[i]], tree.joint_type[i], consts[i], tree.has_post[i],
                                    *_inputs(tree, i, q, cos, sin)))
    R = np.stack([np.broadcast_to(st.R_WB, I3.shape) for st in states], -3)
    return R, np.stack([np.broadcast_to(st.p_WB, zero.shape) for st in states], -2)


def closure_rows(lm, q, joints, quaternions) -> np.ndarray:
    """Φ (m,) as SymPy expressions of the coordinates q (nq,) (SymPy objects) and the quaternions (4
    symbols each) of the spherical ``joints``: :func:`tree_poses`, then the closure vectors and rows of
    :mod:`linkwork.loops.closure`, as :meth:`LoopModel.phi` builds them."""
    R, p = tree_poses(lm, q, joints, quaternions)
    return phi_of(lm.plan, closure_vectors(lm.plan, R, p))


def quaternion_keys(ps, frame: str, points=None):
    """keys(x, p) → (N, r) for a polynomial system ``ps`` with quaternions: the pose of ``frame`` (its
    position over the length scale and rotation; or, for ``points``, those frames' positions) by
    :func:`tree_poses` at complex points x (N, n) — R(q) itself, no angles, so holomorphic in x and equal
    for q and −q.  The revolute coordinates are q = −i log(c + i s), the prismatic q = L d."""
    lm = ps.loop_model
    by_cols = {j.cols: j for j in spherical_tree_joints(lm)}
    joints = [by_cols[cols] for cols, _ in ps.quaternions]
    frames = [lm.tree.frame(n) for n in (points if points is not None else [frame])]

    def keys(x, p):
        x = np.atleast_2d(np.asarray(x, dtype=complex))
        q = np.zeros((len(x), lm.tree.nq), dtype=complex)
        q[:, list(lm.actuated)] = np.asarray(p, dtype=complex)
        for col, kind, k in ps.slots:
            q[:, col] = -1j * np.log(x[:, k] + 1j * x[:, k + 1]) if kind == "R" else lm.scale * x[:, k]
        R, p_WB = tree_poses(lm, q, joints, [x[:, k:k + 4] for _, k in ps.quaternions])
        out = [(p_WB[:, f.body] + R[:, f.body] @ np.asarray(f.p_BF, float)) / lm.scale for f in frames]
        if points is None:
            out.append((R[:, frames[0].body] @ np.asarray(frames[0].R_BF, float)).reshape(len(x), -1))
        return np.concatenate(out, -1)

    return keys


def reduce_unit(expr, quaternions):
    """The normal form of the expanded polynomial ``expr`` modulo w² + x² + y² + z² − 1 for each
    quaternion (w, x, y, z) of ``quaternions``: every w^k becomes w^(k mod 2) (1 − x² − y² − z²)^(k div 2).
    Equal to expr on the unit spheres, at most linear in each w, of no higher degree."""
    for w, x, y, z in quaternions:
        rest = 1 - x * x - y * y - z * z
        out = []
        for t in sympy.Add.make_args(sympy.expand(expr)):
            c, e = t.as_coeff_exponent(w)
            e = int(e)
            out.append(t if e < 2 else c * w ** (e % 2) * rest ** (e // 2))
        expr = sympy.expand(sympy.Add(*out))
    return expr


#: a start solution of :func:`start_set_by_class` must have Shub & Smale's μ below this (nonsingular)
MU_MAX = 1e8


def _one_per_class(keys, tol: float = 1e-6) -> list:
    """Indices of ``keys`` (K, r), one per class: keys equal to a kept one (relative tol) are dropped."""
    keep: list[int] = []
    for i, k in enumerate(keys):
        scale = 1.0 + np.abs(k).max(initial=0.0)
        if all(np.abs(k - keys[j]).max() > tol * scale for j in keep):
            keep.append(i)
    return keep


def start_set_by_class(family, p, classify, *, seeds=(0, 1), max_paths: int = 20000) -> StartSet:
    """The start set at the generic point p (k,) with one solution per class (``classify(x, p)`` → keys):
    the total-degree homotopy run once per seed (other γ and patch), its finite end points reduced to
    one per class.  For a system whose every class holds several solutions (q and −q of a quaternion):
    the total degree's own certificate of completeness, with the monodromy start set's size.
    ConvergenceError unless every run is complete (no failed path, no jump), every kept solution is
    nonsingular by the scale-free μ (< MU_MAX: a large complex solution, ‖x‖ ~ 10², is kept), and all
    runs give the same classes.  ``counts`` = [classes, classes of the last run, paths per run]."""
    p = np.asarray(p, dtype=complex).reshape(family.n_params)
    F = family.system(p[None])
    found = []
    for s in seeds:
        r = solve_polynomials(F, seed=s, max_paths=max_paths)
        x = r.solutions
        keep = _one_per_class(classify(x, p)) if len(x) else []
        mu = condition_number(F, x[keep]) if keep else np.zeros(0)
        if not r.complete or not np.all(mu < MU_MAX):
            raise ConvergenceError(f"the generic instance's total-degree solve (seed {s}) is not clean: counts "
                                   f"{r.counts}; largest μ {float(np.max(mu, initial=0.0)):.3g}")
        found.append((x[keep], classify(x[keep], p) if keep else np.zeros((0, 1)), r.counts["paths"]))
    (x0, k0, paths), (_, k1, _) = found[0], found[-1]
    same = len(k0) == len(k1) and all(len(_one_per_class(np.concatenate([k0, k[None]]))) == len(k0) for k in k1)
    if not same:
        raise ConvergenceError(f"the generic start set did not stabilise: {[len(f[0]) for f in found]} classes "
                               f"over seeds {list(seeds)}")
    return StartSet(x0.astype(complex), p, np.array([len(k0), len(k1), paths], np.int64))
