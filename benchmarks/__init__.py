"""Timing scripts (not tests).  Run all of them with ``python -m benchmarks`` from the repository root
(install the ``bench`` extra first: ``pip install -e ".[bench]"``); see benchmarks/README.md.

* :mod:`benchmarks.bench_puma` — batched pose + velocity + classical acceleration of the
  PUMA 560 with ``lw.kinematics`` against Pinocchio called in a Python loop.
* :mod:`benchmarks.bench_stewart` — batched Stewart–Gough forward kinematics (solutions per
  second, cold and warm start) with the residuals reached.
* :mod:`benchmarks.bench_peers` — the fused kernel ``lw.fast_kinematics`` against Pinocchio
  (loop and ``rneaInParallel``), pytorch_kinematics and the Robotics Toolbox on UR5 and Talos,
  batch sizes 1 … 10⁶; ``--docs`` rewrites docs/performance.md.
* :mod:`benchmarks.bench_compiled` — kernels generated per model (``lw.compile_kinematics``) against
  Pinocchio on the UR5, all bodies, 3 rounds with medians and per-round speed-ups; one configuration.
* :mod:`benchmarks.bench_symbolic` — symbolic derivation with common-subexpression elimination
  (operation counts against a plain derivation and ``sympy.physics.mechanics``) and the speed
  of the generated NumPy/Numba functions.
"""
