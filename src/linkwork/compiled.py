"""``compile_kinematics``: the generated engine under its first name (documented alias).

``compile_kinematics(model, *, snap=1e-14)`` returns a :class:`CompiledKinematics` ``ck`` whose
``ck(q[, qd[, qdd]], threads=…, chunk=…, out=…)`` and ``ck.into(kin, q, qd, qdd)`` compute what
``lw.kinematics`` computes, to rounding, with a kernel generated for this one model: the model's own
recursion run on SymPy symbols, reduced by CSE and printed as Numba code
(:mod:`linkwork.engines.generated`, :mod:`linkwork.engines.generated_source`).
``engine="generated"`` (alias ``"compiled"``) of :func:`linkwork.engines.kinematics` is the same call.

>>> import numpy as np, linkwork as lw
>>> from linkwork.compiled import compile_kinematics
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> ck = compile_kinematics(m)
>>> kin = ck([0.0, np.pi / 2, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
>>> np.round(kin.p_WB[-1], 12) + 0.0, np.round(kin.v_WB_W[-1], 12) + 0.0
(array([1., 2., 0.]), array([-2.,  1.,  0.]))
"""

from __future__ import annotations

from .engines.generated import LEVELS, CompiledKinematics, compile_kinematics
from .engines.generated_source import cache_dir

__all__ = ["compile_kinematics", "CompiledKinematics", "cache_dir", "LEVELS"]
