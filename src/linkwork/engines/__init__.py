"""The engine floor: every way of running the one recursion, chosen by one ``engine=`` keyword.

============================  ===============================================================================
:mod:`~.dispatch`             ``kinematics``, ``jacobian``: ``engine="auto" | "numpy" | "generic" | "generated"``
:mod:`~.generic`              the generic engine: one Numba kernel for every model (``fast_kinematics``)
:mod:`~.generate`             writes that kernel (``_generic_kernel.py``) from ``kinematics.body_step``, per joint case
:mod:`~.layout`               the tables it reads, laid out once by name
:mod:`~.generated`            the generated engine: a kernel per model (``compile_kinematics``)
:mod:`~.generated_source`     the source of those kernels and their on-disk cache
:mod:`~.programs`             straight-line programs from SymPy results (snap, trigonometry, CSE)
:mod:`~.driver`               the batch driver: inputs, chunks, threads, ``out=`` buffers, the finite check
:mod:`~.sincos`               the kernels' sin/cos (Cephes, ≤ 1 ulp)
============================  ===============================================================================

The SymPy → code printers they share with :mod:`linkwork.codegen` and
:func:`linkwork.symbolic.lambdify` are :mod:`linkwork.printers`.

>>> import numpy as np, linkwork as lw
>>> from linkwork import engines
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> [engines.kinematics(m, [0.0, np.pi / 2, 0.0], engine=e).p_WB[-1].round(12).tolist()
...  for e in ("numpy", "generic")]
[[1.0, 2.0, 0.0], [1.0, 2.0, 0.0]]
"""

from .dispatch import AUTO_MIN, ENGINE_ALIASES, ENGINES, choose_engine, engine_name, jacobian, kinematics
from .driver import CHUNK, default_threads
from .generated import CompiledKinematics, compile_kinematics
from .generic import generic_jacobian, generic_kinematics

__all__ = ["kinematics", "jacobian", "choose_engine", "engine_name", "ENGINES", "ENGINE_ALIASES", "AUTO_MIN",
           "generic_kinematics", "generic_jacobian", "compile_kinematics", "CompiledKinematics", "CHUNK",
           "default_threads"]
