"""One ``engine=`` keyword: which implementation of the one recursion computes a call.

===============  =====================================================================================
``"numpy"``      the reference itself, :func:`linkwork.kinematics.kinematics` / :func:`linkwork.jacobians.jacobian`:
                 NumPy per body, batched; symbolic (SymPy) and complex (complex-step) inputs too
``"generic"``    one Numba kernel for every model, generated from the body step per joint case
                 (:mod:`linkwork.engines.generic`); alias ``"fast"``
``"generated"``  a Numba kernel generated for the model (:mod:`linkwork.engines.generated`; seconds to
                 compile once per model, then the fastest); alias ``"compiled"``
``"auto"``       ``"numpy"`` for symbolic or complex inputs, symbolic models, batches of fewer than
                 :data:`AUTO_MIN` configurations or without Numba; ``"generic"`` otherwise
===============  =====================================================================================

All engines return the same :class:`~linkwork.kinematics.Kinematics` (equal to rounding), so the
choice is one of speed only.

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> choose_engine(m, "auto", np.zeros((10, 3))), choose_engine(m, "auto", np.zeros((5000, 3))), choose_engine(m, "fast")
('numpy', 'generic', 'generic')
>>> kin = kinematics(m, [0.0, np.pi / 2, 0.0], [1.0, 0.0, 0.0], engine="generic")
>>> np.round(kin.v_WB_W[-1], 12) + 0.0
array([-2.,  1.,  0.])
"""

from __future__ import annotations

import importlib.util
import math
from types import MappingProxyType

import numpy as np

from ..errors import InputError
from ..jacobians import jacobian as numpy_jacobian
from ..kinematics import Kinematics, joint_vector
from ..kinematics import kinematics as numpy_kinematics
from ..model import Model
from .driver import CHUNK, positive_int
from .generated import compile_kinematics
from .generic import generic_jacobian, generic_kinematics

__all__ = ["ENGINES", "ENGINE_ALIASES", "AUTO_MIN", "engine_name", "choose_engine", "kinematics", "jacobian"]

#: the values of ``engine=``
ENGINES = ("auto", "numpy", "generic", "generated")
#: other accepted spellings (the names of the engines' first public functions)
ENGINE_ALIASES = MappingProxyType({"fast": "generic", "compiled": "generated"})
#: ``"auto"`` uses a compiled engine from this many configurations on
AUTO_MIN = 4096

_HAS_NUMBA = importlib.util.find_spec("numba") is not None


def engine_name(engine) -> str:
    """The canonical name of ``engine`` (an alias resolved); InputError naming the choices otherwise.

    >>> engine_name("compiled"), engine_name("numpy")
    ('generated', 'numpy')
    """
    name = ENGINE_ALIASES.get(engine, engine) if isinstance(engine, str) else None
    if name not in ENGINES:
        choices = ", ".join(repr(e) for e in ENGINES)
        aliases = ", ".join(f"{a!r} for {b!r}" for a, b in ENGINE_ALIASES.items())
        raise InputError(f"engine must be one of {choices} (or {aliases}), got {engine!r}")
    return name


def _numeric_batch(model: Model, xs):
    """(inputs as arrays, batch size N, whether all are real numbers) — converting only what is not an ndarray."""
    arrays, real = [], True
    for x, name in zip(xs, ("q", "qd", "qdd")):
        if x is not None and not isinstance(x, np.ndarray):
            x = joint_vector(model, x, name)
        if x is not None:
            real = real and x.dtype != object and x.dtype.kind != "c"
        arrays.append(x)
    try:
        shape = np.broadcast_shapes(*[x.shape[:-1] for x in arrays if x is not None])
    except ValueError:
        return arrays, 0, real                  # the engine chosen reports it
    return arrays, math.prod(shape), real


def _choose(model: Model, engine, xs) -> tuple[str, list]:
    """(engine name, inputs): ``"auto"`` resolved by the rule of the module docstring; the inputs converted
    to arrays where that was needed to decide."""
    name = engine_name(engine)
    if name != "auto":
        return name, list(xs)
    if not isinstance(model, Model):
        raise InputError(f"model must be a linkwork Model, got {type(model).__name__}")
    if model.is_symbolic or not _HAS_NUMBA or xs[0] is None:
        return "numpy", list(xs)
    arrays, N, real = _numeric_batch(model, xs)
    return ("generic" if real and N >= AUTO_MIN else "numpy"), arrays


def choose_engine(model: Model, engine="auto", q=None, qd=None, qdd=None) -> str:
    """The engine a call runs on: ``engine`` itself (canonical name) unless it is ``"auto"``, then by the rule
    of the module docstring (the inputs matter only for ``"auto"``).

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.ur5()
    >>> choose_engine(m, "auto", np.zeros((5000, 6)) + 0j), choose_engine(m, "compiled", np.zeros(6))
    ('numpy', 'generated')
    """
    return _choose(model, engine, (q, qd, qdd))[0]


def _copy_into(out, kin: Kinematics) -> Kinematics:
    """The numpy engine with ``out=``: the reference's result copied into out's arrays."""
    if not isinstance(out, Kinematics) or out.model is not kin.model:
        raise InputError("out must be a Kinematics result of an earlier call on the same model")
    for f in ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"):
        a, b = getattr(out, f), getattr(kin, f)
        if (a is None) != (b is None) or (b is not None and (a.shape != b.shape or not a.flags.writeable)):
            raise InputError(f"out: {f} does not fit this call (a result of the same call on the same model "
                             "and batch is needed)")
        if b is not None:
            np.copyto(a, b)
    return out


def kinematics(model: Model, q, qd=None, qdd=None, *, engine: str = "auto", chunk: int = CHUNK,
               threads: int | None = None, out=None) -> Kinematics:
    """Pose, velocity and classical acceleration of every body, on the engine ``engine``.

    The outward recursion of :func:`linkwork.kinematics.kinematics` (for body B with parent P):

        w_WB_B     = R_BP w_WP_P + q̇ z                                        (R joint)
        alpha_WB_B = R_BP alpha_WP_P + (R_BP w_WP_P) × q̇ z + q̈ z              (R joint)
        v_WB_B     = R_BP (v_WP_P + w_WP_P × p_PB_P)       [+ ḋ z]             (P joint)
        a_WB_B     = R_BP (a_WP_P + alpha_WP_P × p_PB_P + w_WP_P × (w_WP_P × p_PB_P))
                     [+ 2 w_WB_B × ḋ z + d̈ z]                                    (P joint)

    Shapes: ``q``, ``qd``, ``qdd`` (..., nq) (or mappings from coordinate names) -> fields
    (..., n_bodies, 3[, 3]).  ``engine``: see the module docstring.  ``chunk``, ``threads``:
    work split of the compiled engines (results do not depend on them; the numpy engine
    ignores them); ``out``: an earlier result of the same form whose arrays are overwritten.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.ur5()
    >>> q, qd, qdd = lw.testing.random_state(m, (5000,), seed=0)
    >>> a, b = kinematics(m, q, qd, qdd), kinematics(m, q, qd, qdd, engine="numpy")   # auto: generic here
    >>> bool(np.abs(a.a_WB_B - b.a_WB_B).max() < 1e-12)
    True
    """
    name, (q, qd, qdd) = _choose(model, engine, (q, qd, qdd))
    chunk = positive_int(chunk, "chunk")
    threads = positive_int(threads, "threads", allow_none=True)
    if name == "generic":
        return generic_kinematics(model, q, qd, qdd, chunk=chunk, threads=threads, out=out)
    if name == "generated":
        return compile_kinematics(model)(q, qd, qdd, chunk=chunk, threads=threads, out=out)
    kin = numpy_kinematics(model, q, qd, qdd)
    return kin if out is None else _copy_into(out, kin)


def _plain_point(point) -> bool:
    """True for what the compiled Jacobians take: no point, a frame name, or 3 real numbers."""
    if point is None or isinstance(point, str):
        return True
    try:
        r = np.asarray(point)
    except (TypeError, ValueError):
        return False
    return r.shape == (3,) and r.dtype.kind in "fiu"


def jacobian(model: Model, q, body=None, point=None, frame: str = "world", *, engine: str = "auto",
             chunk: int = CHUNK, threads: int | None = None) -> np.ndarray:
    """Geometric Jacobian (..., 6, nq) of a point on a body, rows [linear; angular], on the engine ``engine``.

    Column j is the velocity the recursion gives for q̇ = e_j (:func:`linkwork.jacobians.jacobian`):
    for a joint on the path to the body, [z_W × (p_WQ − p_WJ); z_W] (R) or [z_W; 0] (P).
    ``"auto"`` also takes ``"numpy"`` for batched or symbolic points; ``"generated"`` has no
    Jacobian kernel of its own and computes with the generic kernel's generated columns.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> jacobian(m, [0.0, 0.0, 0.0], engine="generic")[:3].round(12) + 0.0
    array([[0., 0., 0.],
           [3., 2., 1.],
           [0., 0., 0.]])
    """
    name, (q, _, _) = _choose(model, engine, (q, None, None))
    if engine_name(engine) == "auto" and not _plain_point(point):
        name = "numpy"
    chunk = positive_int(chunk, "chunk")
    threads = positive_int(threads, "threads", allow_none=True)
    if name in ("generic", "generated"):
        return generic_jacobian(model, q, body, point, frame, chunk=chunk, threads=threads)
    return numpy_jacobian(model, q, body, point, frame)
