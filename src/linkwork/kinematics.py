"""The outward recursion: pose, velocity and classical acceleration of every body.

This module is the lecture's propagation formulas, body by body from the ground
outward (parents before children).  For body B with parent P, joint frame J and
moved joint frame M (= B when the model has no post placement T_MB), unit joint
axis z (in M), joint rate q̇ and acceleration q̈:

Pose (the product of homogeneous transforms along the chain)
    R_PM = R_PJ · rot(z, q)          p_PM_P = p_PJ                  (R joint)
    R_PM = R_PJ                      p_PM_P = p_PJ + R_PJ · z q     (P joint)
    R_PM = R_PJ · rot(z, q)          p_PM_P = p_PJ + R_PJ · z h q   (H joint, pitch h: R and P, ḋ = h q̇)
    R_WB = R_WP · R_PB               p_WB   = p_WP + R_WP · p_PB_P

Velocity (lecture: ⁱωᵢ = ⁱ⁻¹ᵢR ⁱ⁻¹ωᵢ₋₁ + θ̇ᵢ Ẑ,  ⁱVᵢ = ⁱ⁻¹ᵢR (ⁱ⁻¹Vᵢ₋₁ + ⁱ⁻¹ωᵢ₋₁ × ⁱ⁻¹Oᵢ) [+ ḋᵢ Ẑ])
    w_WM_M = R_MP · w_WP_P + q̇ z                                   (R joint)
    w_WM_M = R_MP · w_WP_P                                         (P joint)
    v_WM_M = R_MP · (v_WP_P + w_WP_P × p_PM_P)   [+ q̇ z for P]

Classical acceleration (lecture slides "propagation of acceleration")
    alpha_WM_M = R_MP · alpha_WP_P + (R_MP · w_WP_P) × q̇ z + q̈ z    (R joint)
    alpha_WM_M = R_MP · alpha_WP_P                                 (P joint)
    a_WM_M     = R_MP · (a_WP_P + alpha_WP_P × p_PM_P + w_WP_P × (w_WP_P × p_PM_P))
                 [+ 2 w_WM_M × q̇ z + q̈ z   for P: Coriolis and relative terms]

A fixed joint, and the constant post placement T_MB, are the same rigid
transport with no joint term.  Accelerations are *classical*: ``a_WB_B`` is the
acceleration of the material point at B's origin (d²p_WB/dt² expressed in B),
not a spatial acceleration.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Mapping, NamedTuple

import numpy as np

from . import backend as bk
from .errors import InputError, NonFiniteWarning
from .framemotion import FrameMotion, fixed_frame_motion, transport
from .joints import joint_rates, joint_transform
from .model import Model
from .se3 import make_T
from .so3 import matvec, transpose

__all__ = ["Kinematics", "kinematics", "joint_vector", "BodyState", "BodyConstants", "body_step", "body_constants",
           "flag_overflow"]


@dataclass(frozen=True, eq=False)
class Kinematics:
    """Pose, velocity and classical acceleration of every body, batched over ``...``.

    Body index 0 is the ground.  Fields (``nb = model.n_bodies``):

    ===============  ================  =====================================================
    ``R_WB``         (..., nb, 3, 3)   orientation of each body in the ground frame W
    ``p_WB``         (..., nb, 3)      position of each body origin in W
    ``w_WB_B``       (..., nb, 3)      angular velocity in W, expressed in B (ⁱωᵢ)
    ``v_WB_B``       (..., nb, 3)      velocity of B's origin in W, expressed in B (ⁱVᵢ)
    ``alpha_WB_B``   (..., nb, 3)      angular acceleration, expressed in B (ⁱω̇ᵢ)
    ``a_WB_B``       (..., nb, 3)      classical acceleration of B's origin, in B (ⁱV̇ᵢ)
    ===============  ================  =====================================================

    Velocity fields are ``None`` when no q̇ was given, accelerations when no q̈.
    The ``*_W`` properties give the same vectors expressed in the ground frame;
    ``kin["tool0"]`` (or ``kin.frame(name)``, ``kin.body(name)``) gives one body's or named
    frame's motion as a :class:`~linkwork.framemotion.FrameMotion`.
    """

    model: Model
    R_WB: np.ndarray
    p_WB: np.ndarray
    w_WB_B: np.ndarray | None = None
    v_WB_B: np.ndarray | None = None
    alpha_WB_B: np.ndarray | None = None
    a_WB_B: np.ndarray | None = None

    @property
    def batch_shape(self) -> tuple:
        """The leading (batch) dimensions ``...``."""
        return self.p_WB.shape[:-2]

    @property
    def T_WB(self) -> np.ndarray:
        """Homogeneous transforms (..., nb, 4, 4) of every body in W."""
        return make_T(self.R_WB, self.p_WB)

    def _in_W(self, x):
        return None if x is None else matvec(self.R_WB, x)

    @property
    def w_WB_W(self):
        """Angular velocity expressed in W (the space-fixed ⁰ωᵢ)."""
        return self._in_W(self.w_WB_B)

    @property
    def v_WB_W(self):
        """Velocity of each body origin expressed in W (d p_WB / dt)."""
        return self._in_W(self.v_WB_B)

    @property
    def alpha_WB_W(self):
        """Angular acceleration expressed in W."""
        return self._in_W(self.alpha_WB_B)

    @property
    def a_WB_W(self):
        """Classical acceleration of each body origin expressed in W (d² p_WB / dt²)."""
        return self._in_W(self.a_WB_B)

    def index(self, body) -> int:
        """Body index from a name or index."""
        return self.model.body_index(body)

    def frame(self, name) -> FrameMotion:
        """The motion of a body or named frame (by name, or a body index) as a :class:`FrameMotion`.

        A named frame F fixed on body B at (R_BF, p_BF) moves as B transported to it (equations F1–F3
        of :mod:`linkwork.framemotion`); a body is the frame with R_BF = I, p_BF = 0.
        """
        if isinstance(name, str) and name in self.model.frames:
            f = self.model.frames[name]
            b, R_BF, p_BF = f.body, f.R_BF, f.p_BF
        else:
            b = self.model.body_index(name)
            name, R_BF, p_BF = self.model.names[b], np.eye(3), np.zeros(3)
        sym = self.R_WB.dtype == object
        R_BF, p_BF = (bk.asarray(x, symbolic=True) if sym else x for x in (R_BF, p_BF))
        sel = [None if x is None else x[..., b, :] for x in (self.w_WB_B, self.v_WB_B, self.alpha_WB_B, self.a_WB_B)]
        return fixed_frame_motion(self.R_WB[..., b, :, :], self.p_WB[..., b, :], R_BF, p_BF, *sel, name=name)

    def body(self, name) -> FrameMotion:
        """The motion of a body, by name or index, as a :class:`FrameMotion`."""
        return self.frame(self.model.body_index(name))

    def __getitem__(self, name) -> FrameMotion:
        """``kin["tool0"]``: :meth:`frame` (a body or named frame, by name; or a body index)."""
        return self.frame(name)


_RESULT_FIELDS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")


def flag_overflow(kin: "Kinematics", where: str = "kinematics") -> "Kinematics":
    """Results that overflowed from finite inputs (|x| beyond 1.8e308: rates ~1e160 square to inf, and
    inf − inf is NaN) become NaN in every engine alike, with one :class:`~linkwork.errors.NonFiniteWarning`
    naming the fields; ``kin`` (its arrays changed in place) is returned.  One sum per field when all is
    finite (a finite sum means every entry is finite).

    >>> import warnings, numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     kin = lw.kinematics(m, [0.0, 0.0, 0.0], [1e160, 0.0, 0.0], [0.0, 0.0, 0.0])
    >>> bool(np.isnan(kin.a_WB_B).any()), bool(np.isinf(kin.a_WB_B).any()), w[0].category.__name__
    (True, False, 'NonFiniteWarning')
    """
    bad = []
    for f in _RESULT_FIELDS:
        x = getattr(kin, f)
        if x is None or x.dtype.kind != "f" or x.size == 0:
            continue
        with np.errstate(over="ignore", invalid="ignore"):
            if np.isfinite(x.sum()):
                continue
        mask = ~np.isfinite(x)
        if mask.any():
            x[mask] = np.nan
            bad.append(f"{int(mask.sum())} of {f}")
    if bad:
        warnings.warn(f"{where}: results overflowed the float range from finite inputs ({', '.join(bad)}); they "
                      "are NaN — rates or lengths this large do not fit in float64 (scale them down)",
                      NonFiniteWarning, stacklevel=3)
    return kin


def joint_vector(model: Model, x, name: str = "q") -> np.ndarray:
    """Validate a joint-space input and return it as an array of shape (..., nq).

    ``x`` may be an array-like (..., nq) or a mapping from coordinate names to
    values.  Numbers must be finite; SymPy expressions give an object array.  A mapping's values
    broadcast against each other (a scalar holds a coordinate fixed); shapes that do not are an
    InputError naming them, as is a ``model`` that is not a Model.  Coordinates a mapping leaves out
    are 0 — the home pose for q, at rest for rates and accelerations (as the CLI's name=value pairs).

    >>> import linkwork as lw
    >>> joint_vector(lw.mechanisms.ur5(), {"q2": 0.5}).tolist()
    [0.0, 0.5, 0.0, 0.0, 0.0, 0.0]
    """
    if not isinstance(model, Model):
        raise InputError(f"model must be a linkwork Model, got {type(model).__name__}")
    if isinstance(x, Mapping):
        unknown = sorted(set(x) - set(model.q_names))
        if unknown:
            raise InputError(f"{name}: unknown joint coordinate(s) {unknown}; the model has {list(model.q_names)}")
        try:
            vals = [bk.asarray(x.get(k, 0.0)) for k in model.q_names]
        except InputError as e:
            raise InputError(f"{name}: {e}") from None
        try:
            shape = np.broadcast_shapes(*[v.shape for v in vals]) if vals else ()
        except ValueError:
            shapes = ", ".join(f"{k} {v.shape}" for k, v in zip(model.q_names, vals))
            raise InputError(f"{name}: the values' shapes do not broadcast against each other: {shapes}") from None
        arr = np.stack([np.broadcast_to(v, shape) for v in vals], -1) if vals else np.zeros((0,))
        x = bk.asarray(arr)
    else:
        try:
            x = bk.asarray(x)
        except InputError as e:
            raise InputError(f"{name} must be numbers or SymPy expressions: {e}") from None
    if x.dtype != object and x.dtype.kind not in "fc":
        raise InputError(f"{name} must hold numbers, got dtype {x.dtype}")
    if x.dtype != object and x.dtype.itemsize < (16 if x.dtype.kind == "c" else 8):
        x = x.astype(complex if x.dtype.kind == "c" else float)   # compute in double precision
    if x.ndim == 0 or x.shape[-1] != model.nq:
        raise InputError(f"{name} must have shape (..., {model.nq}) for this model's {model.nq} joint coordinates "
                         f"{list(model.q_names)}, got shape {x.shape}")
    if x.dtype != object and not np.all(np.isfinite(x)):
        bad = np.argwhere(~np.isfinite(x))[0].tolist()
        raise InputError(f"{name} contains NaN or infinite values (first at index {bad})")
    return x


class BodyConstants(NamedTuple):
    """One body's constants for :func:`body_step` (rows of the :class:`~linkwork.model.Model` arrays).

    ``z`` joint axis (in J); ``R_PJ``, ``p_PJ`` joint placement; ``u``, ``A``, ``B``, ``K``
    Rodrigues' constants (:func:`linkwork.joints.rodrigues_constants`); ``R_MB``, ``p_MB``
    the post placement (used only when ``has_post``); ``h`` the helical pitch (0 unless an H joint);
    ``qs``, ``qo`` the coupling (joint value qs·q + qo; read with the joint inputs, not by the step).
    """

    z: np.ndarray
    R_PJ: np.ndarray
    p_PJ: np.ndarray
    u: np.ndarray
    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    R_MB: np.ndarray
    p_MB: np.ndarray
    h: np.ndarray
    qs: np.ndarray
    qo: np.ndarray


class BodyState(NamedTuple):
    """The motion of one body: pose in W and (optionally) velocities and classical accelerations in B."""

    R_WB: np.ndarray
    p_WB: np.ndarray
    w_WB_B: np.ndarray | None = None
    v_WB_B: np.ndarray | None = None
    alpha_WB_B: np.ndarray | None = None
    a_WB_B: np.ndarray | None = None


_CONSTANT_FIELDS = ("axis", "R_PJ", "p_PJ", "axis_P", "rod_A", "rod_B", "rod_K", "R_MB", "p_MB", "pitch",
                    "q_scale", "q_offset")


def body_constants(model: Model, symbolic: bool = False) -> list[BodyConstants]:
    """Every body's :class:`BodyConstants` (index 0, the ground, included), as SymPy objects if ``symbolic``."""
    arrays = [getattr(model, n) for n in _CONSTANT_FIELDS]
    if symbolic:
        arrays = [bk.asarray(a, symbolic=True) for a in arrays]
    return [BodyConstants(*(a[i] for a in arrays)) for i in range(model.n_bodies)]


def _add(x, dx):
    return x if dx is None else x + dx


def body_step(parent: BodyState, jtype: str, k: BodyConstants, has_post: bool,
              c=None, s=None, d=None, qd=None, qdd=None) -> BodyState:
    """One step of the outward recursion: the parent's state, the body's constants and its joint
    inputs -> the body's state.  Pure; NumPy (batched over ``...``) or SymPy arrays alike.

    With (R_PM, p_PM_P) from :func:`linkwork.joints.joint_transform` (c, s = cos q, sin q; d = q —
    for an H joint all three are given and the slide is h d, h = ``k.h``) and (Δw, Δv, Δalpha, Δa)
    from :func:`linkwork.joints.joint_rates`:

        w_WM_M, v_WM_M, alpha_WM_M, a_WM_M = transport(R_MP, p_PM_P, parent) + joint terms  (F2, F3, J4, J5)
        M -> B: one more rigid transport by (R_MB, p_MB) when ``has_post``                  (K1)
        R_WB = R_WP R_PB          p_WB = p_WP + R_WP p_PB_P                                (K2)

    (F2, F3: :func:`linkwork.framemotion.transport`.)

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> ground = BodyState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))
    >>> b1 = body_step(ground, "R", body_constants(m)[1], False, c=1.0, s=0.0, qd=2.0)
    >>> b1.w_WB_B.tolist()
    [0.0, 0.0, 2.0]
    """
    R_PM, p_PM = joint_transform(jtype, k.R_PJ, k.p_PJ, k.u, k.A, k.B, k.K, c, s,
                                 d * k.h if jtype == "H" else d)
    w, v, al, a = transport(transpose(R_PM), p_PM, *parent[2:])
    if w is not None:
        dw, dv, dal, da = joint_rates(jtype, k.z, w, qd, qdd if al is not None else None, k.h)
        w, v, al, a = _add(w, dw), _add(v, dv), _add(al, dal), _add(a, da)
    R_PB, p_PB = R_PM, p_PM
    if has_post:
        R_PB = R_PM @ k.R_MB
        p_PB = p_PM + matvec(R_PM, k.p_MB)
        w, v, al, a = transport(transpose(k.R_MB), k.p_MB, w, v, al, a)
    R_WP = parent.R_WB
    return BodyState(R_WP @ R_PB, parent.p_WB + matvec(R_WP, p_PB), w, v, al, a)


def _joint_inputs(model: Model, i: int, q, qd, qdd):
    """(c, s, d, q̇, q̈) of body i's joint: cos/sin of a revolute angle, a prismatic displacement
    (a helical joint: all three, d = q)."""
    k = model.q_index[i]
    if k < 0:
        return None, None, None, None, None
    x, xd, xdd = q[..., k], None if qd is None else qd[..., k], None if qdd is None else qdd[..., k]
    m, o = model.q_scale[i], model.q_offset[i]
    if m != 1 or o != 0:                       # a coupled (mimic) joint: value m q + o, rates × m
        m, o = (bk.asarray(v, symbolic=True)[()] if bk.is_symbolic(x) else float(v) for v in (m, o))
        x, xd, xdd = x * m + o, None if xd is None else xd * m, None if xdd is None else xdd * m
    jt = model.joint_type[i]
    c, s, d = (bk.cos(x), bk.sin(x), None) if jt == "R" else (bk.cos(x), bk.sin(x), x) if jt == "H" else (None, None, x)
    return c, s, d, xd, xdd


def kinematics(model: Model, q, qd=None, qdd=None) -> Kinematics:
    """Outward recursion: pose, velocity and classical acceleration of every body.

    For body B with parent P and joint axis z (in B), R_PB = R_PJ · rot(z, q):

        w_WB_B     = R_PBᵀ w_WP_P + q̇ z                                      (R joint)
        alpha_WB_B = R_PBᵀ alpha_WP_P + (R_PBᵀ w_WP_P) × q̇ z + q̈ z           (R joint)
        v_WB_B     = R_PBᵀ (v_WP_P + w_WP_P × p_PB_P)       [+ ḋ z]           (P joint)
        a_WB_B     = R_PBᵀ (a_WP_P + alpha_WP_P × p_PB_P + w_WP_P × (w_WP_P × p_PB_P))
                     [+ 2 w_WB_B × ḋ z + d̈ z]                                  (P joint)

    and a helical joint of pitch h (``model.pitch``) is the R and the P terms on one axis with
    d = h q, ḋ = h q̇, d̈ = h q̈ (:mod:`linkwork.joints`, J1 and J4).

    Shapes: ``q``, ``qd``, ``qdd`` (..., nq) (or mappings from coordinate names),
    broadcast against each other -> fields (..., n_bodies, 3[, 3]).  Without
    ``qd`` only poses are computed; without ``qdd`` no accelerations.  SymPy
    inputs (or a model with symbolic constants) give SymPy results from the same
    code; complex inputs stay complex (complex-step derivatives work).

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> kin = lw.kinematics(m, [0.0, np.pi / 2, 0.0], [1.0, 0.0, 0.0])
    >>> np.round(kin.p_WB[-1], 12) + 0.0          # the tool frame
    array([1., 2., 0.])
    >>> np.round(kin.v_WB_W[-1], 12) + 0.0        # ω × r for a rigid swing about z
    array([-2.,  1.,  0.])
    """
    q = joint_vector(model, q, "q")
    qd = None if qd is None else joint_vector(model, qd, "qd")
    qdd = None if qdd is None else joint_vector(model, qdd, "qdd")
    if qdd is not None and qd is None:
        raise InputError("qdd was given without qd; accelerations need the joint rates too")
    try:
        batch = np.broadcast_shapes(*[x.shape[:-1] for x in (q, qd, qdd) if x is not None])
    except ValueError:
        shapes = [None if x is None else x.shape for x in (q, qd, qdd)]
        raise InputError(f"q, qd, qdd batch shapes do not broadcast: {shapes}") from None

    symbolic = model.is_symbolic or bk.is_symbolic(q, qd, qdd)
    dtype = bk.result_dtype(q, qd, qdd, model.p_PJ) if not symbolic else object
    consts = body_constants(model, symbolic)
    if symbolic:
        q, qd, qdd = (None if x is None else bk.asarray(x, symbolic=True) for x in (q, qd, qdd))

    I3 = np.broadcast_to(bk.eye(3, dtype), batch + (3, 3))
    zero3 = bk.zeros(batch + (3,), dtype)
    ground = BodyState(I3, zero3, *((zero3, zero3) if qd is not None else (None, None)),
                       *((zero3, zero3) if qdd is not None else (None, None)))
    states = [ground]
    with np.errstate(over="ignore", invalid="ignore"):           # an overflow is flagged once, below
        for i in range(1, model.n_bodies):
            states.append(body_step(states[model.parent[i]], model.joint_type[i], consts[i], model.has_post[i],
                                    *_joint_inputs(model, i, q, qd, qdd)))
    tails = ((3, 3), (3,), (3,), (3,), (3,), (3,))

    def st(xs, tail):
        return None if xs[0] is None else np.stack([np.broadcast_to(x, batch + tail) for x in xs], -1 - len(tail))

    kin = Kinematics(model, *(st(xs, tail) for xs, tail in zip(zip(*states), tails)))
    return kin if symbolic else flag_overflow(kin)
