"""Sweeps: the kinematics of millions of samples, chunk by chunk, in-process or on a Dask cluster.

:func:`sweep` evaluates a tree (a :class:`~linkwork.model.Model`) or a closed-loop
:class:`~linkwork.loops.Mechanism` at many input samples — an array, a mapping of
1-D arrays, or a grid ``{name: (start, stop, steps)}`` that is expanded chunk by
chunk, so that a 10⁷-point grid never exists at once — and returns the chosen
outputs gathered into arrays, or writes them, chunk by chunk, to one ``.npy``
file per field with a ``manifest.json`` (memory bounded by the chunk size).

It is two steps, each a module of this package:

* **plan** (:mod:`~linkwork.sweep.plan`): every argument checked once into an
  immutable :class:`~linkwork.sweep.plan.Plan` — the system, the inputs
  (:mod:`~linkwork.sweep.inputs`), the engine (:mod:`linkwork.engines`), the
  output fields (:mod:`~linkwork.sweep.fields`), the chunks;
* **run** (:mod:`~linkwork.sweep.run`): the chunks (:mod:`~linkwork.sweep.chunk`)
  executed in this process (``scheduler=None``, the default; Dask is not needed),
  on a ``dask.distributed.LocalCluster`` of ``n_workers`` processes started and
  closed for the call (``scheduler="local"``), or on the workers of an address, a
  ``Client`` or a cluster object (used and left running); gathered in memory or
  written to ``out_dir`` (:mod:`~linkwork.sweep.store`).

The numbers do not depend on where the chunks ran: each chunk is computed by the
same function from the same inputs (workers get an exact copy of the model), so a
distributed result equals the in-process one bit for bit.  Trees do not depend on
the chunk size either; closed loops do, through the warm starts.

Per chunk:

* **trees**: the generic Numba kernel (:func:`linkwork.fast.fast_kinematics`) — or
  :func:`linkwork.kinematics` (NumPy, the same formulas, ~30× slower on big batches)
  when Numba is not installed or the sweep has fewer than :data:`FAST_MIN` samples
  (``engine="auto"``; ``"generic"``/``"numpy"``/``"generated"`` choose, ``"fast"`` and
  ``"compiled"`` are the older names of the first and the last);
* **closed loops**: :func:`linkwork.solve` for the whole chunk at once from
  ``guess`` (default: the mechanism's home), then — with ``warm_start=True`` —
  every sample that did not assemble is solved again from the solution of the
  nearest assembled sample before it in the input order (after it, if there is
  none before), in up to :data:`RETRIES` rounds; samples that still do not
  assemble have ``converged = False`` and NaN outputs (their actuated inputs are
  kept in ``q``).  Then :func:`linkwork.motion` for the rates (``qd``, ``qdd``);
  samples at a direct singularity (or within the solver's accuracy of one) keep their
  positions and get NaN rates.  The
  tree's kinematics of the solved coordinates comes from the tree engine above;
* **closed loops over a grid of two or more ranges**: one assembly mode, by continuation
  from neighbours (:func:`linkwork.loops.grid.solve_grid`, solved once per process, each
  chunk taking its rows; see :mod:`linkwork.sweep.chunk`): samples not reached from the
  seed without crossing a singularity are not assembled, revolute angles wrapped to (−π, π].

An ``out_dir`` is written safely (:mod:`~linkwork.sweep.store`): the manifest first, the files
with their blocks allocated (a full disk is one InputError naming the directory and the bytes,
before any chunk runs), chunks by ordinary file writes, each journalled once written; an
interrupted sweep is refused by :func:`load_sweep` (``partial=True`` marks the missing samples)
and ``sweep(..., resume=True)`` finishes it, bit for bit.

>>> import numpy as np, linkwork as lw
>>> from linkwork.sweep import sweep
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> res = sweep(m, {"theta1": (0.0, np.pi / 2, 3), "theta2": 0.0, "theta3": 0.0}, outputs=["tool.p"],
...             progress=False)
>>> res["tool.p"].round(6) + 0.0
array([[3.     , 0.     , 0.     ],
       [2.12132, 2.12132, 0.     ],
       [0.     , 3.     , 0.     ]])
"""

from .plan import CHUNK_LOOP, CHUNK_TREE, FAST_MIN, MAX_CHUNKS, MAX_SAMPLES, RETRIES, Plan, make_plan
from .run import execute, sweep
from .store import FORMAT, FORMAT_VERSION, MANIFEST, SweepResult, load_sweep

__all__ = ["sweep", "SweepResult", "load_sweep", "CHUNK_TREE", "CHUNK_LOOP", "FAST_MIN", "RETRIES",
           "MAX_SAMPLES", "MAX_CHUNKS", "MANIFEST", "FORMAT", "FORMAT_VERSION", "Plan", "make_plan", "execute"]
