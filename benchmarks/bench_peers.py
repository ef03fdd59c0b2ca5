"""linkwork against its peers: pose, velocity, classical acceleration and Jacobians, µs per configuration.

One run measures everyone on the *same* configurations of the same URDF robots
(UR5 and the humanoid Talos from example-robot-data):

=================  ==============================================================================
column             what is timed
=================  ==============================================================================
lw.fast            ``linkwork.fast.fast_kinematics`` (compiled kernel, all cores) / ``fast_jacobian``
lw.fast 1 thr      the same on one thread
lw.fast out=       the same writing into the arrays of a previous result (no allocation)
lw.compiled        ``lw.compile_kinematics(model)(q, …)``: a kernel generated for the robot (UR5 only: ~90 s
                   to compile for Talos); ``out=``: into a previous result (N = 1: ``into``, the lean entry)
lw.kinematics      the reference NumPy recursion (``lw.kinematics`` / ``lw.jacobian`` with engine="numpy"), batched
pin loop           Pinocchio called once per configuration from a Python loop:
                   pose ``framesForwardKinematics``; vel ``forwardKinematics(q, v)``;
                   acc ``forwardKinematics(q, v, a)``; jac ``computeFrameJacobian`` (EE, LOCAL_WORLD_ALIGNED)
pin loop +EE       acc, plus ``updateFramePlacements`` and the EE's ``getFrameClassicalAcceleration``
pin loop same      acc, plus every body frame's ``getFrameVelocity`` and ``getFrameClassicalAcceleration``
                   (LOCAL) — the outputs linkwork returns
pin rnea ∥2        ``pinocchio.rneaInParallel`` on 2 threads (RNEA = this forward pass + a backward pass
                   of forces; the batched, multithreaded C++ reference point); acc only
pk                 pytorch_kinematics, CPU, float64, batched: pose ``forward_kinematics`` (all frames),
                   jac ``SerialChain.jacobian`` (EE)
rtb                Robotics Toolbox (Python): pose ``fkine_all``; vel/acc add the EE only, J q̇ and
                   J q̈ + J̇ q̇ from ``jacob0`` and ``hessian0`` (= ``jacob0_dot``; it has no per-body
                   velocities); jac ``jacob0``
=================  ==============================================================================

Levels: ``pose`` (poses of all bodies), ``vel`` (+ velocities), ``acc`` (+ classical
accelerations), ``jac`` (geometric Jacobian of the end effector, world-aligned).
Batch sizes 1, 10³, 10⁵, 10⁶.  Each figure is the median of ``REPEATS`` timed runs
(after a warm-up).  Peers whose cost per configuration does not depend on N
(Python loops) and the reference path are timed on a sample of ``SAMPLE[peer]``
configurations and scaled per configuration; this is marked in the output.
linkwork's kernel is timed at the full batch, except Talos at 10⁶ (11.7 GB of
results), which runs as ten slices of 10⁵ into one reused ``out=`` (stated in the table).

A missing peer is skipped with a printed note.  ``--docs`` also writes the plots
(docs/img/) and the results section of docs/performance.md.

Run: ``python -m benchmarks`` (everything) or ``python -m benchmarks.bench_peers [--quick] [--docs]``.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import importlib.metadata
import os
import platform
import re
import statistics
import sys
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np

import linkwork as lw
from linkwork.testing import random_tree

BATCHES = (1, 1_000, 100_000, 1_000_000)
LEVELS = ("pose", "vel", "acc", "jac")
REPEATS = 3
SAMPLE = {"pin": 2_000, "rtb": 40, "pk": 10_000, "ref": 20_000, "ref jac": 500}
ROBOTS = {
    # name: (file under example-robot-data/robots/, mimic mode, end-effector body)
    "UR5": ("ur_description/urdf/ur5_robot.urdf", "error", "tool0"),
    "Talos": ("talos_data/robots/talos_reduced.urdf", "independent", "arm_left_7_link"),
}
BIG_SLICES = {"Talos": 100_000}            # robot: slice size at N = 10⁶ (memory)
SCALING_BATCHES = (1, 10, 100, 1_000, 10_000, 100_000, 1_000_000)
SCALING_BODIES = (6, 12, 24, 36, 48, 60)
ROOT = Path(__file__).resolve().parent.parent


def note(msg: str):
    print(f"  [note] {msg}", flush=True)


@contextlib.contextmanager
def quiet():
    """Silence the chatter of URDF parsers (stdout/stderr of C++ and Python alike)."""
    with open(os.devnull, "w") as dn, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        old_out, old_err = os.dup(1), os.dup(2)
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(dn.fileno(), 1)
        os.dup2(dn.fileno(), 2)
        try:
            with contextlib.redirect_stdout(dn), contextlib.redirect_stderr(dn):
                yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(old_out, 1)
            os.dup2(old_err, 2)
            os.close(old_out)
            os.close(old_err)


def median_time(fn, repeats=REPEATS, budget=None) -> float:
    """Median wall time (s) of ``repeats`` calls after one warm-up call.

    With ``budget`` (s), short calls are repeated more (up to 2000 times, within about
    that budget) so that a median of microsecond calls is still a median of many."""
    t0 = time.perf_counter()
    fn()
    first = time.perf_counter() - t0
    if budget is not None:
        repeats = int(min(2000, max(repeats, budget / max(first, 1e-9))))
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def erd_robots_dir() -> Path | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    marker = "example-robot-data/robots/"
    for f in dist.files or []:
        s = str(f).replace("\\", "/")
        if marker in s:
            return Path(dist.locate_file(s[: s.index(marker) + len(marker)]))
    return None


# ------------------------------------------------------------------------ peers
# Each peer's setup(robot) returns {level: make(q, qd, qdd) -> callable}, with q… in
# linkwork's column order (N, nq); it permutes them to its own order once, untimed.

class Robot:
    def __init__(self, name, path, mimic, ee):
        self.name, self.path, self.ee = name, path, ee
        self.model = lw.load_urdf(path, mimic=mimic)
        self.nb = self.model.n_bodies


def lw_fast(robot: Robot, threads=None, reuse=False):
    from linkwork.fast import fast_jacobian, fast_kinematics

    m, ee = robot.model, robot.ee

    def level(kind):
        def make(q, qd, qdd):
            args = {"pose": (q,), "vel": (q, qd), "acc": (q, qd, qdd)}.get(kind)
            if kind == "jac":
                return lambda: fast_jacobian(m, q, ee, threads=threads)
            if not reuse:
                return lambda: fast_kinematics(m, *args, threads=threads)
            holder = [fast_kinematics(m, *args, threads=threads)]
            return lambda: fast_kinematics(m, *args, threads=threads, out=holder[0])
        return make

    return {k: level(k) for k in (LEVELS if not reuse else LEVELS[:3])}


COMPILED_MAX_BODIES = 20        # compile_kinematics costs ~3 s for a 6-joint arm but ~90 s for Talos (61 bodies)


def lw_compiled(robot: Robot, reuse=False):
    """``compile_kinematics(model)``: a kernel generated for the robot (compiled once, untimed, before the runs)."""
    if robot.nb > COMPILED_MAX_BODIES:
        raise RuntimeError(f"not run for {robot.nb} bodies (compiling takes minutes; see docs/performance.md)")
    ck = lw.compile_kinematics(robot.model)

    def level(kind):
        def make(q, qd, qdd):
            args = {"pose": (q,), "vel": (q, qd), "acc": (q, qd, qdd)}[kind]
            held = ck(*args)
            if not reuse:
                return lambda: ck(*args)
            if len(q) == 1:                                   # one configuration: the lean entry
                one = ck(*[a[0] for a in args])
                rows = [np.ascontiguousarray(a[0]) for a in args]
                return lambda: ck.into(one, *rows)
            return lambda: ck(*args, out=held)
        return make

    return {k: level(k) for k in LEVELS[:3]}


def lw_ref(robot: Robot):
    m, ee = robot.model, robot.ee
    return {
        "pose": lambda q, qd, qdd: (lambda: lw.kinematics(m, q, engine="numpy")),
        "vel": lambda q, qd, qdd: (lambda: lw.kinematics(m, q, qd, engine="numpy")),
        "acc": lambda q, qd, qdd: (lambda: lw.kinematics(m, q, qd, qdd, engine="numpy")),
        "jac": lambda q, qd, qdd: (lambda: lw.jacobian(m, q, ee, engine="numpy")),
    }


def _pin_model(pin, robot):
    with quiet():
        pm = pin.buildModelFromUrdf(str(robot.path))
    if pm.nq != robot.model.nq:
        raise RuntimeError(f"Pinocchio's nq {pm.nq} != linkwork's {robot.model.nq}")
    perm = np.empty(pm.nq, dtype=int)
    for j in range(1, pm.njoints):
        perm[pm.idx_qs[j]] = robot.model.q_position(pm.names[j])
    fids = [pm.getFrameId(n, pin.FrameType.BODY) for n in robot.model.names[1:]]
    return pm, perm, fids


def pin_loop(robot: Robot, variant="plain"):
    import pinocchio as pin

    pm, perm, fids = _pin_model(pin, robot)
    data = pm.createData()
    ee = pm.getFrameId(robot.ee)
    L = pin.LOCAL

    def rows(*xs):
        return [[np.ascontiguousarray(r) for r in x[:, perm]] for x in xs]

    def pose(q, qd, qdd):
        (Q,) = rows(q)
        return lambda: [pin.framesForwardKinematics(pm, data, Q[k]) for k in range(len(Q))]

    def vel(q, qd, qdd):
        Q, V = rows(q, qd)
        return lambda: [pin.forwardKinematics(pm, data, Q[k], V[k]) for k in range(len(Q))]

    def acc(q, qd, qdd):
        Q, V, A = rows(q, qd, qdd)
        if variant == "plain":
            return lambda: [pin.forwardKinematics(pm, data, Q[k], V[k], A[k]) for k in range(len(Q))]
        if variant == "ee":
            def run():
                for k in range(len(Q)):
                    pin.forwardKinematics(pm, data, Q[k], V[k], A[k])
                    pin.updateFramePlacements(pm, data)
                    pin.getFrameClassicalAcceleration(pm, data, ee, L)
            return run

        def run_all():
            for k in range(len(Q)):
                pin.forwardKinematics(pm, data, Q[k], V[k], A[k])
                pin.updateFramePlacements(pm, data)
                for f in fids:
                    pin.getFrameVelocity(pm, data, f, L)
                    pin.getFrameClassicalAcceleration(pm, data, f, L)
        return run_all

    def jac(q, qd, qdd):
        (Q,) = rows(q)
        return lambda: [pin.computeFrameJacobian(pm, data, Q[k], ee, pin.LOCAL_WORLD_ALIGNED) for k in range(len(Q))]

    if variant == "plain":
        return {"pose": pose, "vel": vel, "acc": acc, "jac": jac}
    return {"acc": acc}


def pin_parallel(robot: Robot, threads=2):
    import pinocchio as pin

    if not hasattr(pin, "rneaInParallel"):
        raise RuntimeError("this Pinocchio has no rneaInParallel (built without OpenMP)")
    pm, perm, _ = _pin_model(pin, robot)
    pool = pin.ModelPool(pm, threads)

    def acc(q, qd, qdd):
        Q, V, A = (np.asfortranarray(x[:, perm].T) for x in (q, qd, qdd))
        tau = np.zeros((pm.nv, Q.shape[1]), order="F")
        return lambda: pin.rneaInParallel(threads, pool, Q, V, A, tau)

    return {"acc": acc}


def pk_peer(robot: Robot):
    import torch
    import pytorch_kinematics as pk

    torch.set_num_threads(os.cpu_count() or 1)
    with quiet():
        chain32 = pk.build_chain_from_urdf(robot.path.read_bytes())
        serial = pk.SerialChain(chain32, robot.ee).to(dtype=torch.float64)
        chain = chain32.to(dtype=torch.float64)
    cols = [robot.model.q_position(n) for n in chain.get_joint_parameter_names()]
    scols = [robot.model.q_position(n) for n in serial.get_joint_parameter_names()]

    def pose(q, qd, qdd):
        th = torch.from_numpy(np.ascontiguousarray(q[:, cols]))
        return lambda: chain.forward_kinematics(th)

    def jac(q, qd, qdd):
        th = torch.from_numpy(np.ascontiguousarray(q[:, scols]))
        return lambda: serial.jacobian(th)

    return {"pose": pose, "jac": jac}


def rtb_peer(robot: Robot):
    import roboticstoolbox as rtb
    from roboticstoolbox.models.URDF.URDFRobot import _parse_urdf

    text = re.sub(r"<(visual|collision)\b.*?</\1>", "", robot.path.read_text(), flags=re.S)  # no meshes
    with quiet():
        links, name = _parse_urdf(text)
        r = rtb.Robot(links, name=name)
    # RTB numbers q by its joint links (jindex); map each to linkwork's column via the URDF joint name
    child_of = {}
    for j in re.finditer(r'<joint\s+name="([^"]+)"[^>]*type="(revolute|continuous|prismatic)".*?<child\s+link="([^"]+)"',
                         text, flags=re.S):
        child_of[j.group(3)] = j.group(1)
    cols = np.empty(r.n, dtype=int)
    for lk in r.links:
        if lk.isjoint:
            cols[lk.jindex] = robot.model.q_position(child_of[lk.name])
    ee = next(lk for lk in r.links if lk.name == robot.ee)
    path = np.array(r.ets(end=ee).jindices, dtype=int)     # jacob0(…, end=ee) has these columns

    def rowsof(x):
        return [np.ascontiguousarray(row) for row in x[:, cols]]

    def pose(q, qd, qdd):
        Q = rowsof(q)
        return lambda: [r.fkine_all(x) for x in Q]

    def vel(q, qd, qdd):
        Q, V = rowsof(q), rowsof(qd)
        return lambda: [(r.fkine_all(x), r.jacob0(x, end=ee) @ v[path]) for x, v in zip(Q, V)]

    def acc(q, qd, qdd):
        Q, V, A = rowsof(q), rowsof(qd), rowsof(qdd)

        def run():
            for x, v, a in zip(Q, V, A):
                r.fkine_all(x)
                J = r.jacob0(x, end=ee)
                J @ v[path]
                vp = v[path]                            # jacob0_dot(q, q̇) for this end effector:
                J @ a[path] + np.tensordot(r.hessian0(x, end=ee, J0=J), vp, (0, 0)) @ vp
        return run

    def jac(q, qd, qdd):
        Q = rowsof(q)
        return lambda: [r.jacob0(x, end=ee) for x in Q]

    return {"pose": pose, "vel": vel, "acc": acc, "jac": jac}


PEERS = [
    # (column, factory, sampled?)
    ("lw.fast", lambda rb: lw_fast(rb), False),
    ("lw.fast 1 thr", lambda rb: lw_fast(rb, threads=1), False),
    ("lw.fast out=", lambda rb: lw_fast(rb, reuse=True), False),
    ("lw.compiled", lambda rb: lw_compiled(rb), False),
    ("lw.compiled out=", lambda rb: lw_compiled(rb, reuse=True), False),
    ("lw.kinematics", lw_ref, "ref"),
    ("pin loop", lambda rb: pin_loop(rb), "pin"),
    ("pin loop +EE", lambda rb: pin_loop(rb, "ee"), "pin"),
    ("pin loop same", lambda rb: pin_loop(rb, "all"), "pin"),
    ("pin rnea ∥2", lambda rb: pin_parallel(rb, 2), False),
    ("pk", pk_peer, "pk"),
    ("rtb", rtb_peer, "rtb"),
]


# ------------------------------------------------------------------------ measuring
def time_big_in_slices(robot, make_level, kind, q, qd, qdd, size):
    """lw.fast at a batch too big to hold: slices of `size` written into one reused result."""
    from linkwork.fast import fast_kinematics

    m = robot.model
    n = q.shape[0]
    if kind == "jac":
        from linkwork.fast import fast_jacobian

        def run():
            for lo in range(0, n, size):
                fast_jacobian(m, q[lo:lo + size], robot.ee)
        return median_time(run)
    args = {"pose": (q,), "vel": (q, qd), "acc": (q, qd, qdd)}[kind]
    holder = [fast_kinematics(m, *[a[:size] for a in args])]

    def run():
        for lo in range(0, n, size):
            fast_kinematics(m, *[a[lo:lo + size] for a in args], out=holder[0])
    return median_time(run)


def measure(robots, batches, samples, seed=0):
    """results[(robot, level, N, column)] = (µs per configuration, configurations timed, remark)."""
    results = {}
    rng = np.random.default_rng(seed)
    for rname, robot in robots.items():
        nq = robot.model.nq
        nmax = max(batches)
        q_all, qd_all, qdd_all = (rng.uniform(-1.0, 1.0, (nmax, nq)) for _ in range(3))
        for col, factory, sampled in PEERS:
            try:
                levels = factory(robot)
            except Exception as e:  # a missing or broken peer is skipped, not fatal
                note(f"{rname}: {col} skipped ({type(e).__name__}: {str(e).splitlines()[0][:100]})")
                continue
            for kind, make in levels.items():
                done = {}                         # sample size -> time: a capped sample is timed once
                cap = samples.get(f"{sampled} {kind}", samples.get(sampled)) if sampled else None
                for n in batches:
                    m = min(n, cap) if sampled else n
                    q, qd, qdd = q_all[:m], qd_all[:m], qdd_all[:m]
                    remark = f"sample of {m}" if m < n else ""
                    if col == "lw.fast" and n >= 1_000_000 and rname in BIG_SLICES:
                        t = time_big_in_slices(robot, make, kind, q, qd, qdd, BIG_SLICES[rname])
                        remark = f"{n // BIG_SLICES[rname]} slices of {BIG_SLICES[rname]} into one out="
                    elif col in ("lw.fast 1 thr", "lw.fast out=") and n >= 1_000_000 and rname in BIG_SLICES:
                        continue
                    elif m in done:
                        t = done[m]
                    else:
                        try:
                            fn = make(q, qd, qdd)
                            t = done[m] = median_time(fn, REPEATS, budget=0.3 if m < 1000 else None)
                        except Exception as e:  # a peer that cannot do this level on this robot
                            note(f"{rname}: {col} {kind} skipped ({type(e).__name__}: "
                                 f"{str(e).splitlines()[0][:100]})")
                            break
                    results[(rname, kind, n, col)] = (1e6 * t / m, m, remark)
                    del q, qd, qdd
            print(f"  {rname}: {col} done", flush=True)
    return results


def memory_study(robot, n=100_000, seed=1):
    """Peak traced allocation (MB) of one acc-level call: the result itself vs lw.fast vs lw.kinematics."""
    from linkwork.fast import fast_kinematics

    m = robot.model
    rng = np.random.default_rng(seed)
    q, qd, qdd = (rng.uniform(-1, 1, (n, m.nq)) for _ in range(3))
    result_mb = n * m.n_bodies * (9 + 15) * 8 / 1e6
    out = {}
    for name, fn in (("lw.fast", lambda: fast_kinematics(m, q, qd, qdd)),
                     ("lw.kinematics", lambda: lw.kinematics(m, q, qd, qdd, engine="numpy"))):
        fn()
        tracemalloc.start()
        kin = fn()
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        del kin
        out[name] = peak / 1e6
    return result_mb, out


def scaling_study(batches=SCALING_BATCHES, bodies=SCALING_BODIES, n_bodies_batch=100_000):
    """Kernel cost (acc level, all cores) against batch size (UR5 DH) and against bodies (random R chains)."""
    from linkwork.fast import fast_kinematics

    rng = np.random.default_rng(2)
    by_batch = []
    m = lw.mechanisms.ur5()
    for n in batches:
        q, qd, qdd = (rng.uniform(-1, 1, (n, m.nq)) for _ in range(3))
        by_batch.append((n, median_time(lambda: fast_kinematics(m, q, qd, qdd), REPEATS,
                                        budget=0.3 if n < 1000 else None)))
    by_bodies = []
    for nb in bodies:
        m = random_tree(nb, branching=0.0, prismatic_fraction=0.0, fixed_fraction=0.0, post_fraction=0.0, seed=nb)
        q, qd, qdd = (rng.uniform(-1, 1, (n_bodies_batch, m.nq)) for _ in range(3))
        by_bodies.append((nb, median_time(lambda: fast_kinematics(m, q, qd, qdd))))
    return by_batch, by_bodies


# ------------------------------------------------------------------------ reporting
COLS = [c for c, _, _ in PEERS]
RATIO_TO = ["pin loop", "pin loop +EE", "pin loop same", "pin rnea ∥2", "pk", "rtb", "lw.kinematics"]


def _fmt(x):
    if x is None:
        return "—"
    return f"{x:.3g}" if x < 100 else f"{x:,.0f}"


def tables(results, robots, batches):
    """Markdown tables: µs per configuration (median of REPEATS), and speed-ups of lw.fast."""
    out = []
    for rname, robot in robots.items():
        for kind in LEVELS:
            cols = [c for c in COLS if any((rname, kind, n, c) in results for n in batches)]
            if not cols:
                continue
            out.append(f"\n**{rname} ({robot.nb} bodies, nq = {robot.model.nq}) — {kind}**, µs per configuration\n")
            out.append("| N | " + " | ".join(cols) + " |")
            out.append("|---:|" + "---:|" * len(cols))
            remarks = set()
            for n in batches:
                cells = []
                for c in cols:
                    r = results.get((rname, kind, n, c))
                    cells.append(_fmt(None if r is None else r[0]) + ("*" if r and r[2].startswith("sample") else "")
                                 + ("†" if r and "slices" in r[2] else ""))
                    if r and "slices" in r[2]:
                        remarks.add(f"† {r[2]}")
                out.append(f"| {n:,} | " + " | ".join(cells) + " |")
            ratio_cols = [c for c in RATIO_TO if c in cols]
            for mine in ("lw.fast", "lw.compiled out="):
                base = {n: results.get((rname, kind, n, mine)) for n in batches}
                if not ratio_cols or not any(base.values()):
                    continue
                out.append(f"\nspeed-up of {mine} (peer time / {mine} time):\n")
                out.append("| N | " + " | ".join(ratio_cols) + " |")
                out.append("|---:|" + "---:|" * len(ratio_cols))
                for n in batches:
                    b = base[n]
                    cells = []
                    for c in ratio_cols:
                        r = results.get((rname, kind, n, c))
                        cells.append("—" if (r is None or b is None) else f"{r[0] / b[0]:.1f}×")
                    out.append(f"| {n:,} | " + " | ".join(cells) + " |")
            if remarks:
                out.append("\n" + "; ".join(sorted(remarks)))
    out.append("\n\\* timed on a sample of the configurations (cost per configuration independent of N), "
               f"scaled per configuration: pin {SAMPLE['pin']}, rtb {SAMPLE['rtb']}, pk {SAMPLE['pk']}, "
               f"lw.kinematics {SAMPLE['ref']} (its Jacobian {SAMPLE['ref jac']}).")
    return "\n".join(out)


def scaling_tables(by_batch, by_bodies):
    out = ["\n**Kernel cost against batch size** (UR5 DH, 7 bodies, pose + velocity + acceleration, all cores)\n",
           "| N | total time | µs per configuration | configurations / s |", "|---:|---:|---:|---:|"]
    for n, t in by_batch:
        out.append(f"| {n:,} | {t * 1e3:.4g} ms | {1e6 * t / n:.3g} | {n / t:.3g} |")
    out += ["\n**Kernel cost against number of bodies** (random revolute chains, N = 100,000, acc level)\n",
            "| bodies | µs per configuration | ns per body and configuration |", "|---:|---:|---:|"]
    for nb, t in by_bodies:
        out.append(f"| {nb} | {1e6 * t / 1e5:.3g} | {1e9 * t / 1e5 / nb:.3g} |")
    x = np.array([b for b, _ in by_bodies], float)
    y = np.array([1e6 * t / 1e5 for _, t in by_bodies])
    slope, icpt = np.polyfit(x, y, 1)
    r2 = 1 - np.sum((y - (slope * x + icpt)) ** 2) / np.sum((y - y.mean()) ** 2)
    out.append(f"\nleast-squares line: {slope * 1e3:.3g} ns per body + {icpt * 1e3:.3g} ns, R² = {r2:.4f}")
    return "\n".join(out)


def plots(results, robots, batches, by_batch, by_bodies, img_dir: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    img_dir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, len(robots), figsize=(6.2 * len(robots), 4.6), squeeze=False)
    style = {"lw.fast": "o-", "lw.fast 1 thr": "o--", "lw.fast out=": "o:", "lw.compiled": "P-",
             "lw.compiled out=": "P:", "lw.kinematics": "s-",
             "pin loop": "^-", "pin loop +EE": "^--", "pin loop same": "^:", "pin rnea ∥2": "v-", "pk": "D-", "rtb": "x-"}
    for ax, (rname, robot) in zip(axes[0], robots.items()):
        for c in COLS:
            kind = "acc" if c != "pk" else "pose"
            pts = [(n, results[(rname, kind, n, c)][0]) for n in batches if (rname, kind, n, c) in results]
            if pts:
                ns, us = zip(*pts)
                ax.loglog(ns, [1e6 / u for u in us], style.get(c, "-"), label=c + (" (poses only)" if c == "pk" else ""))
        ax.set_xlabel("batch size N (configurations per call)")
        ax.set_ylabel("configurations per second")
        ax.set_title(f"{rname} ({robot.nb} bodies): pose + velocity + classical acceleration")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(img_dir / "throughput_batch.png", dpi=110)
    plt.close(fig)

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.4))
    ns, ts = zip(*by_batch)
    a1.loglog(ns, [t * 1e3 for t in ts], "o-", label="lw.fast, total time of one call")
    a1.loglog(ns, [ns[-1] and ts[-1] * 1e3 * n / ns[-1] for n in ns], "k:", label="∝ N (through the last point)")
    a1.set_xlabel("batch size N")
    a1.set_ylabel("time of one call (ms)")
    a1.set_title("kernel cost against batch size (UR5 DH, acc level)")
    a1.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8)
    bs, tb = zip(*by_bodies)
    a2.plot(bs, [1e6 * t / 1e5 for t in tb], "o-", label="lw.fast (N = 100,000)")
    slope, icpt = np.polyfit(bs, [1e6 * t / 1e5 for t in tb], 1)
    a2.plot(bs, [slope * b + icpt for b in bs], "k:", label="least-squares line")
    for rname, robot in robots.items():
        r = results.get((rname, "acc", 100_000, "lw.fast"))
        if r:
            a2.plot([robot.nb], [r[0]], "s", label=f"{rname} URDF ({robot.nb} bodies)")
    a2.set_xlabel("number of bodies")
    a2.set_ylabel("µs per configuration")
    a2.set_title("kernel cost against number of bodies (acc level)")
    a2.grid(True, alpha=0.3)
    a2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(img_dir / "scaling.png", dpi=110)
    plt.close(fig)


def header():
    import numpy

    parts = [f"numpy {numpy.__version__}"]
    for mod, dist in (("numba", "numba"), ("pinocchio", "pin"), ("torch", "torch"),
                      ("pytorch_kinematics", "pytorch-kinematics"), ("roboticstoolbox", "roboticstoolbox-python")):
        try:
            parts.append(f"{mod} {importlib.metadata.version(dist)}")
        except importlib.metadata.PackageNotFoundError:
            parts.append(f"{mod} missing")
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{datetime.date.today().isoformat()}, {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            + ", ".join(parts))


def write_docs(text: str, tag: str = "results"):
    """Replace the text between ``<!-- tag:start -->`` and ``<!-- tag:end -->`` in docs/performance.md."""
    doc = ROOT / "docs" / "performance.md"
    start, end = f"<!-- {tag}:start -->", f"<!-- {tag}:end -->"
    body = doc.read_text() if doc.exists() else f"# Performance\n\n{start}\n{end}\n"
    if start not in body:
        body += f"\n{start}\n{end}\n"
    pre, rest = body.split(start, 1)
    _, post = rest.split(end, 1)
    doc.write_text(pre + start + "\n" + text + "\n" + end + post)
    print(f"wrote {doc}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small batches only (a smoke run, ~30 s)")
    ap.add_argument("--docs", action="store_true", help="write docs/img/*.png and the results in docs/performance.md")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        import numba  # noqa: F401
    except ImportError:
        print("bench_peers: numba is not installed, so linkwork.fast cannot run; skipping (pip install numba)")
        return
    d = erd_robots_dir()
    if d is None:
        print("bench_peers: example-robot-data is not installed; skipping (pip install example-robot-data)")
        return
    robots = {}
    for name, (rel, mimic, ee) in ROBOTS.items():
        with quiet():
            robots[name] = Robot(name, d / rel, mimic, ee)
    batches = (1, 1_000, 10_000) if args.quick else BATCHES
    print(f"linkwork vs peers — {header()}", flush=True)
    results = measure(robots, batches, SAMPLE)
    mem_robot = robots["UR5"]
    result_mb, peaks = memory_study(mem_robot, 20_000 if args.quick else 100_000)
    by_batch, by_bodies = scaling_study(SCALING_BATCHES[:5] if args.quick else SCALING_BATCHES,
                                        SCALING_BODIES[:3] if args.quick else SCALING_BODIES)
    n_mem = 20_000 if args.quick else 100_000
    text = [f"One run of `python -m benchmarks.bench_peers`: {header()}.",
            f"Medians of {REPEATS} timed runs after a warm-up.", tables(results, robots, batches),
            f"\n**Memory** (UR5 URDF, acc level, N = {n_mem:,}; peak traced allocation of one call): "
            f"result arrays {result_mb:.0f} MB; lw.fast peak {peaks['lw.fast']:.0f} MB; "
            f"lw.kinematics peak {peaks['lw.kinematics']:.0f} MB.",
            scaling_tables(by_batch, by_bodies),
            f"\ntotal benchmark time {time.perf_counter() - t0:.0f} s"]
    text = "\n".join(text)
    print(text)
    if args.docs:
        plots(results, robots, batches, by_batch, by_bodies, ROOT / "docs" / "img")
        write_docs(text)


if __name__ == "__main__":
    main()
