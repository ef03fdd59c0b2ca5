"""The Jacobian's family against Pinocchio: J̇ (and J̇ q̇), ∂J/∂q and manipulability, µs per configuration.

linkwork evaluates a batch of N configurations in one call (``lw.jacobian_dot``, ``lw.hessian``,
``lw.manipulability``, NumPy); Pinocchio (C++) is called once per configuration from a Python loop on the
equivalent model (:func:`linkwork.interop.to_pinocchio`):

=================  ===================================================================================
column             what is timed
=================  ===================================================================================
J̇ (world)          lw: ``jacobian_dot(arm, q, qd)``; pin: ``computeJointJacobiansTimeVariation`` +
                   ``updateFramePlacements`` + ``getFrameJacobianTimeVariation(LOCAL_WORLD_ALIGNED)``
∂J/∂q              lw: ``hessian(arm, q)``; pin: ``computeJointKinematicHessians`` +
                   ``getJointKinematicHessian`` of the last joint (Pinocchio's is at the joint, in its frame)
manipulability     lw: ``manipulability(arm, q)`` (Yoshikawa); pin: ``computeFrameJacobian`` + NumPy's
                   sqrt(det(J Jᵀ)) per configuration
=================  ===================================================================================

Pinocchio is timed on a sample of ``PIN_SAMPLE`` configurations and scaled per configuration (its cost
per call does not depend on N); every figure is the median of ``REPEATS`` runs, all in one run.
Run: ``python -m benchmarks.bench_jacobian_family [--quick]``.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

import linkwork as lw
from linkwork.interop import pinocchio_q_order, to_pinocchio

BATCHES = (1, 1_000, 10_000)
PIN_SAMPLE = 1_000
REPEATS = 3


def _median(fn) -> float:
    fn()                                                  # warm-up
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _pinocchio(arm, q, qd):
    """Per-configuration callables over the first PIN_SAMPLE rows of q, qd (Pinocchio's joint order)."""
    import pinocchio as pin

    pm, frames = to_pinocchio(arm)
    data = pm.createData()
    fid = frames[-1]
    jid = pm.njoints - 1
    order = pinocchio_q_order(arm)
    qs, vs = q[:PIN_SAMPLE][:, order], qd[:PIN_SAMPLE][:, order]
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def jdot():
        for a, b in zip(qs, vs):
            pin.computeJointJacobiansTimeVariation(pm, data, a, b)
            pin.updateFramePlacements(pm, data)
            pin.getFrameJacobianTimeVariation(pm, data, fid, world)

    def hess():
        for a in qs:
            pin.computeJointKinematicHessians(pm, data, a)
            pin.getJointKinematicHessian(pm, data, jid, pin.ReferenceFrame.LOCAL)

    def manip():
        for a in qs:
            J = pin.computeFrameJacobian(pm, data, a, fid, world)
            np.sqrt(np.linalg.det(J @ J.T))

    return {"J̇ (world)": jdot, "∂J/∂q": hess, "manipulability": manip}, len(qs)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="batches up to 10³ only")
    quick = p.parse_args(argv).quick
    arm = lw.mechanisms.ur5()
    batches = BATCHES[:2] if quick else BATCHES
    rng = np.random.default_rng(0)
    print(f"UR5 (shipped, 6 R joints), end-effector rows; {platform.processor() or platform.machine()}, "
          f"µs per configuration (median of {REPEATS}); pin: a Python loop over {PIN_SAMPLE} configurations")
    print(f"{'quantity':<16}{'N':>8}{'linkwork':>12}{'pin loop':>12}{'pin / lw':>10}")
    for N in batches:
        q, qd = rng.uniform(-1, 1, (2, N, arm.nq))
        ours = {"J̇ (world)": lambda: lw.jacobian_dot(arm, q, qd), "∂J/∂q": lambda: lw.hessian(arm, q),
                "manipulability": lambda: lw.manipulability(arm, q)}
        peer, n_peer = _pinocchio(arm, q, qd)
        for name, fn in ours.items():
            t_lw = _median(fn) / N * 1e6
            t_pin = _median(peer[name]) / n_peer * 1e6
            print(f"{name:<16}{N:>8}{t_lw:>12.2f}{t_pin:>12.2f}{t_pin / t_lw:>10.2f}")


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
