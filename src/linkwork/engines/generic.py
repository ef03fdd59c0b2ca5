"""The generic engine: one compiled kernel for every model, generated from the one body step.

:func:`generic_kinematics` returns exactly what :func:`linkwork.kinematics.kinematics` returns — the
same :class:`~linkwork.kinematics.Kinematics`, same shapes, C-contiguous, values equal to
rounding (~1e-15) — for numeric models and real inputs, as one compiled (Numba) pass over the
configurations:

* the kernel (``_generic_kernel.py``) is :func:`linkwork.kinematics.body_step` run on SymPy
  symbols once per joint case and printed (:mod:`linkwork.engines.generate`), so its formulas
  are the reference's by construction; for body B with parent P, (c, s) = (cos q, sin q):

      R_PM = A + c B + s K  (R)      p_PM_P = p_PJ + u d  (P)           (joint room, J1–J3)
      w_WB_B = R_BP w_WP_P + q̇ z     v_WB_B = R_BP (v_WP_P + w_WP_P × p_PB_P) [+ ḋ z]
      alpha_WB_B = R_BP alpha_WP_P + (R_BP w_WP_P) × q̇ z + q̈ z
      a_WB_B = R_BP (a_WP_P + alpha_WP_P × p_PB_P + w_WP_P × (w_WP_P × p_PB_P)) [+ 2 w × ḋ z + d̈ z]
      R_WB = R_WP R_PB               p_WB = p_WP + R_WP p_PB_P

* one configuration at a time, bodies in order, every intermediate a register scalar, the
  parent's state read back from the result rows just written (in L1): the memory is the result
  plus O(threads · chunk · nq) for input copies, whatever the batch size;
* the model is three small tables laid out by name (:mod:`linkwork.engines.layout`); sin/cos
  are the inlined Cephes polynomials of :mod:`linkwork.engines.sincos` (libm beyond 1e8);
* the Jacobian column of joint j at a point Q is the step at unit rate carried to Q:
  ``w = R_WB w_B``, ``v = R_WB v_B + w × (p_WQ − p_WB)`` (rows [linear; angular]);
* batches are cut into chunks on threads by :mod:`linkwork.engines.driver`; results do not
  depend on ``threads`` or ``chunk``, bit for bit.

Numba is optional for ``import linkwork``; calling these functions without it raises
ImportError (no silent fallback).  Measurements and history: docs/performance.md.

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> kin = generic_kinematics(m, [0.0, np.pi / 2, 0.0], [1.0, 0.0, 0.0])
>>> np.round(kin.p_WB[-1], 12) + 0.0          # the tool frame, as lw.kinematics gives it
array([1., 2., 0.])
>>> np.round(kin.v_WB_W[-1], 12) + 0.0
array([-2.,  1.,  0.])
"""

from __future__ import annotations

import threading

import numpy as np

from ..errors import InputError
from ..jacobians import frame_arg
from ..kinematics import Kinematics, flag_overflow
from ..model import Model
from .driver import CHUNK, batch_inputs, check_finite, contiguous_rows, positive_int, require_numba, result_arrays, \
    run_chunks, unflat
from .layout import TARGET_COLUMNS, body_tables, target_tables

__all__ = ["generic_kinematics", "generic_jacobian", "generic_kernel", "FIELDS"]

#: the Kinematics fields, in the order of the kernel's ``out`` tuple
FIELDS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")

_KERNEL = None
_LOCK = threading.Lock()
_DUMMIES = {}


def generic_kernel():
    """The compiled generic kernel (compiled, or loaded from Numba's on-disk cache, on first use)."""
    global _KERNEL
    if _KERNEL is None:
        require_numba("linkwork's generic engine (fast_kinematics)")
        with _LOCK:
            if _KERNEL is None:
                from . import _generic_kernel            # imports numba: only when the engine is used

                _KERNEL = _generic_kernel.kernel
    return _KERNEL


def _dummies(nq: int):
    """Placeholders for what a call does not compute (the kernel never touches them)."""
    if nq not in _DUMMIES:
        _DUMMIES[nq] = (np.zeros((1, 1, 3)), np.zeros((1, 0, 6, 1)),
                        np.zeros((0, len(TARGET_COLUMNS) + 1), np.int64), np.zeros((0, 3)), np.zeros((1, nq)))
    return _DUMMIES[nq]


def _run(model: Model, tables, batch, targets, chunk, threads, out):
    """The kernel over the flattened batch -> (six result arrays (N, …) or None, J (N, nt, 6, nq) or None)."""
    kernel = generic_kernel()
    nb, nq, N = model.n_bodies, model.nq, batch.size
    level = 0 if batch.qd is None else (1 if batch.qdd is None else 2)
    nt = 0 if targets is None else len(targets[0])
    shapes = [(N, nb, 3, 3), (N, nb, 3)] + [(N, nb, 3) if level >= 1 else None] * 2 \
        + [(N, nb, 3) if level >= 2 else None] * 2 + [(N, nt, 6, nq) if nt else None]
    res = result_arrays(out, shapes, FIELDS + ("J",))
    if res[6] is not None:
        res[6].fill(0.0)                      # columns of joints off the path stay 0
    dummy_state, dummy_J, no_targets, no_points, dummy_q = _dummies(nq)
    states = tuple([dummy_state if x is None else x for x in res[:6]])
    J = dummy_J if res[6] is None else res[6]
    tg, pts = (no_targets, no_points) if targets is None else targets
    rows = batch.rows

    def task(lo, hi):
        # the kernel reads rows 0..hi-lo of the q arrays and writes rows lo..hi of the results
        qs = [dummy_q if x is None else contiguous_rows(x, lo, hi) for x in rows]
        return kernel(tables.bodies, tables.consts, qs[0], qs[1], qs[2], level, tg, pts, states, J, lo, hi)

    check_finite(model, run_chunks(N, chunk, threads, task), batch.q, batch.qd, batch.qdd)
    return res[:6], res[6]


def _flat_out(out, want_J: bool):
    """The arrays of an ``out`` argument, flattened to (N, …) views, in _run's order."""
    if out is None:
        return None
    kin, J = (out, None) if isinstance(out, Kinematics) else (out if isinstance(out, tuple) and len(out) == 2
                                                              else (None, None))
    if not isinstance(kin, Kinematics) or (want_J and not isinstance(J, np.ndarray)):
        raise InputError("out must be a result of an earlier fast_kinematics call of the same form "
                         "(a Kinematics, or a (Kinematics, J) pair when jacobian_of is given)")
    nb = kin.model.n_bodies
    tails = {"R_WB": (nb, 3, 3)}
    flat = [None if getattr(kin, f) is None else getattr(kin, f).reshape((-1,) + tails.get(f, (nb, 3)))
            for f in FIELDS]
    flat.append((J.reshape((-1,) + J.shape[-3:]) if J.ndim >= 3 else J) if want_J else None)
    return flat


def _check_out(model: Model, out, single: bool):
    """``out`` as (Kinematics, J with a target axis) after checking it belongs to ``model``."""
    kin_out = out if isinstance(out, Kinematics) else (out[0] if isinstance(out, tuple) and out else None)
    if not isinstance(kin_out, Kinematics) or kin_out.model is not model:
        raise InputError("out must be a result of an earlier fast_kinematics call on the same model")
    if single:
        J_prev = out[1] if isinstance(out, tuple) and len(out) == 2 else None
        return kin_out, None if J_prev is None else J_prev[..., None, :, :]
    return out


def generic_kinematics(model: Model, q, qd=None, qdd=None, *, jacobian_of=None, frame: str = "world",
                       chunk: int = CHUNK, threads: int | None = None, out=None):
    """Outward recursion, generated and compiled: the :func:`linkwork.kinematics.kinematics` result, fast.

    The formulas are the body step's (module docstring).  Shapes: ``q``, ``qd``, ``qdd``
    (..., nq) (or mappings from coordinate names), broadcast against each other -> a
    :class:`~linkwork.kinematics.Kinematics` with fields (..., n_bodies, 3[, 3]), equal to
    the reference to rounding (C-contiguous, like the reference's).

    ``jacobian_of``: a body (name or index), a named frame (its origin) or a
    ``(body, point)`` pair — or a list of them; then the call returns ``(kin, J)`` with J
    (..., 6, nq) (for a list: (..., k, 6, nq)), each equal to
    ``lw.jacobian(model, q, body, point, frame)``; ``frame``: ``"world"`` or ``"body"``.

    ``chunk`` configurations make one thread task (working memory besides the result:
    O(threads · chunk · nq)); ``threads`` (default: every core of the process) run the
    tasks; results do not depend on either.  ``out``: the result of an earlier call of the
    same form (model, batch shape, fields, Jacobian targets) whose arrays are overwritten
    and returned.  Numeric models and real inputs only (InputError otherwise; the numpy
    engine does symbolic and complex).  Needs Numba.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.puma560()
    >>> q, qd, qdd = lw.testing.random_state(m, (1000,), seed=1)
    >>> kin, J = generic_kinematics(m, q, qd, qdd, jacobian_of=-1)
    >>> ref = lw.kinematics(m, q, qd, qdd)
    >>> bool(np.abs(kin.a_WB_B - ref.a_WB_B).max() < 1e-12), J.shape
    (True, (1000, 6, 6))
    >>> bool(np.abs(np.einsum("...ij,...j->...i", J[..., :3, :], qd) - kin.v_WB_W[:, -1]).max() < 1e-12)
    True
    """
    tables = body_tables(model)               # checks the model (made once per model)
    batch = batch_inputs(model, q, qd, qdd)
    chunk = positive_int(chunk, "chunk")
    threads = positive_int(threads, "threads", allow_none=True)
    single, targets = None, None
    if jacobian_of is not None:
        single = not isinstance(jacobian_of, list)
        spec = [jacobian_of] if single else jacobian_of
        if not spec:
            raise InputError("jacobian_of is an empty list; give at least one body or frame")
        targets = target_tables(model, spec, frame)
    else:
        frame_arg(frame)
    if out is not None:
        out = _check_out(model, out, single)
    outs, J = _run(model, tables, batch, targets, chunk, threads, _flat_out(out, targets is not None))
    kin = flag_overflow(Kinematics(model, *[unflat(b, batch.shape) for b in outs]), "generic_kinematics")
    if J is None:
        return kin
    J = unflat(J, batch.shape)
    return kin, (J[..., 0, :, :] if single else J)


def generic_jacobian(model: Model, q, body=None, point=None, frame: str = "world", *, chunk: int = CHUNK,
                     threads: int | None = None) -> np.ndarray:
    """Geometric Jacobian (..., 6, nq) of a point on a body, rows [linear; angular] — :func:`linkwork.jacobian`, fast.

    Column j, for joint j on the path from the ground to ``body`` (zero otherwise), is the body
    step at q̇ = e_j carried to the point Q (w_B, v_B the joint's unit-rate terms in its body):

        w = R_WB w_B          v = R_WB v_B + w × (p_WQ − p_WB)       (R: [z_W × (p_WQ − p_WJ); z_W], P: [z_W; 0])

    ``body``: name or index (default the last body); ``point``: 3 numbers in the body frame
    (default its origin) or a named frame; ``frame``: ``"world"`` or ``"body"``.
    ``q`` (..., nq) -> (..., 6, nq), equal to ``lw.jacobian`` to rounding.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> generic_jacobian(m, [0.0, 0.0, 0.0])[:3].round(12) + 0.0
    array([[0., 0., 0.],
           [3., 2., 1.],
           [0., 0., 0.]])
    """
    tables = body_tables(model)
    batch = batch_inputs(model, q)
    chunk = positive_int(chunk, "chunk")
    threads = positive_int(threads, "threads", allow_none=True)
    targets = target_tables(model, [(body, point)], frame)
    _, J = _run(model, tables, batch, targets, chunk, threads, None)
    return unflat(J[:, 0], batch.shape)
