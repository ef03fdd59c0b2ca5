"""``fast_kinematics`` and ``fast_jacobian``: the generic engine under its first names (documented aliases).

``fast_kinematics(model, q, qd, qdd, *, jacobian_of=None, frame="world", chunk=CHUNK, threads=None, out=None)``
is :func:`linkwork.engines.generic.generic_kinematics` and ``fast_jacobian(model, q, body, point, frame)``
is :func:`linkwork.engines.generic.generic_jacobian`: one Numba kernel for every model, generated from
the one body step (:mod:`linkwork.engines.generate`), so that

    fast_kinematics(model, q, qd, qdd) == lw.kinematics(model, q, qd, qdd)          (to rounding, ~1e-15)

for numeric models and real inputs, as one compiled pass over the configurations on all cores.
``engine="generic"`` (alias ``"fast"``) of :func:`linkwork.engines.kinematics` is the same call.
Numba is optional for ``import linkwork``; these raise ImportError without it.

>>> import numpy as np, linkwork as lw
>>> from linkwork.fast import fast_kinematics
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> kin = fast_kinematics(m, [0.0, np.pi / 2, 0.0], [1.0, 0.0, 0.0])
>>> np.round(kin.p_WB[-1], 12) + 0.0          # the tool frame, as lw.kinematics gives it
array([1., 2., 0.])
>>> np.round(kin.v_WB_W[-1], 12) + 0.0
array([-2.,  1.,  0.])
"""

from __future__ import annotations

from .engines.driver import CHUNK, default_threads
from .engines.generic import generic_jacobian, generic_kinematics

__all__ = ["fast_kinematics", "fast_jacobian", "default_threads", "CHUNK"]

#: the generic engine's kinematics (alias of :func:`linkwork.engines.generic.generic_kinematics`)
fast_kinematics = generic_kinematics
#: the generic engine's Jacobian (alias of :func:`linkwork.engines.generic.generic_jacobian`)
fast_jacobian = generic_jacobian
