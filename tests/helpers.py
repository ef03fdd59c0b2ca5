"""Derivative oracles shared by the tests: complex step and central differences
along the trajectory q(t) = q + q̇ t + ½ q̈ t², q̇(t) = q̇ + q̈ t.

Complex step: for an analytic f, f(x + i h ẋ) = f(x) + i h f'(x)ẋ + O(h²), so
Im f / h is the derivative with no subtractive cancellation; with h = 1e-20 the
O(h²) term is ~1e-40 and the result is exact to rounding (~1e-15 relative).

Central difference: (f(h) − f(−h)) / 2h has truncation error h² |f'''| / 6 and
rounding error ≈ ε |f| / h.  With h = 1e-5, |f|, |f'''| ≲ 10²: truncation
≲ 2e-9, rounding ≲ 2e-12 — so 1e-7 is a tolerance with margin that still
catches any wrong term (those are O(1)).
"""

from __future__ import annotations

import hashlib
import math
import importlib.metadata
import re
from pathlib import Path

import numpy as np

H_CS = 1e-20
H_FD = 1e-5
TOL_CS = 1e-11
TOL_FD = 1e-7


def along(q, qd, qdd, t):
    """State at time t (t may be complex) on the quadratic joint trajectory."""
    return q + qd * t + 0.5 * qdd * t * t, qd + qdd * t, qdd


def complex_step(f, q, qd, qdd, h=H_CS):
    """d/dt f(state(t)) at t = 0 by complex step; f takes (q, qd, qdd)."""
    qs = along(q.astype(complex), qd.astype(complex), qdd.astype(complex), 1j * h)
    return np.imag(f(*qs)) / h


def central(f, q, qd, qdd, h=H_FD):
    """d/dt f(state(t)) at t = 0 by a central difference."""
    return (f(*along(q, qd, qdd, h)) - f(*along(q, qd, qdd, -h))) / (2 * h)


def erd_robots_dir() -> Path:
    """The robots/ folder of the installed ``example-robot-data`` (part of the test extra: a missing
    package is an error, not a skip)."""
    dist = importlib.metadata.distribution("example-robot-data")
    marker = "example-robot-data/robots/"
    for f in dist.files or []:
        s = str(f).replace("\\", "/")
        if marker in s:
            return Path(dist.locate_file(s[: s.index(marker) + len(marker)]))
    raise AssertionError("example-robot-data is installed but has no robots/ folder")


# ---------------------------------------------------------------- docs' console examples (docs/cli.md, docs/tutorial.md)
def doc_blocks(text):
    """(files to write {name: text}, [(command, expected lines)]) of a page's examples (docs/cli.md, docs/tutorial.md)."""
    files, examples = {}, []
    lines = text.split("\n")
    pending, i = None, 0
    while i < len(lines):
        m = re.match(r"<!-- file: (\S+) -->", lines[i])
        if m:
            pending = m.group(1)
        if lines[i].startswith("```"):
            kind = lines[i][3:]
            j = i + 1
            while lines[j] != "```":
                j += 1
            body = lines[i + 1:j]
            if pending and kind:
                files[pending] = "\n".join(body) + "\n"
                pending = None
            if kind == "console":
                for line in body:
                    if line.startswith("$ "):
                        examples.append((line[2:], []))
                    else:
                        examples[-1][1].append(line)
            i = j
        i += 1
    return files, examples


CONSOLE_NUMBER = re.compile(r"-?\d+\.\d+(?:e[-+]?\d+)?|-?\d+e[-+]?\d+")


def same_line(want: str, got: str) -> bool:
    """Equal text; numbers equal to the shown decimals (and any two below 1e-9: solver residuals)."""
    if CONSOLE_NUMBER.sub("#", want) != CONSOLE_NUMBER.sub("#", got):
        return False
    for a, b in zip(CONSOLE_NUMBER.findall(want), CONSOLE_NUMBER.findall(got)):
        x, y = float(a), float(b)
        decimals = len(a.split(".")[1].split("e")[0]) if "." in a and "e" not in a else 12
        if not (abs(x - y) <= 1.01 * 10.0 ** -decimals + 1e-12 or (abs(x) < 1e-9 and abs(y) < 1e-9)):
            return False
    return True


def console_matches(want: list, got: list) -> bool:
    """The printed lines match the lines a page shows (`...` stands for any run of lines)."""
    if not want:
        return not got
    if want[0] == "...":
        return any(console_matches(want[1:], got[k:]) for k in range(len(got) + 1))
    return bool(got) and same_line(want[0], got[0]) and console_matches(want[1:], got[1:])


# ----------------------------------------------------------------------------- the test kernel cache
#: Generated kernels (linkwork's "generated" engine) and Numba's compilations of them are kept between
#: test runs in ``<checkout>/.pytest-kernels/`` (ignored by git; tests/conftest.py points
#: LINKWORK_CACHE_DIR there for the session only, never at the user's ~/.cache).
KERNEL_CACHE = ".pytest-kernels"

#: Generated kernel text may import helpers from linkwork (``from linkwork.engines.sincos import ...``),
#: and Numba's cache does not notice when such a callee in another file changes.  The generators write
#: that line as a string literal: every linkwork module named so is found, and the cache lives in a
#: subfolder named by the hash of their sources, so editing one of them starts a fresh cache while
#: every other edit keeps it.
GENERATED_IMPORT = re.compile(r"""["'](?:from|import)[ \t]+(linkwork(?:\.\w+)*)""")


def generated_code_imports(root: Path) -> list[Path]:
    """The source files of the linkwork modules that generated kernel text imports (``root`` the checkout)."""
    src = root / "src"
    names = set()
    for f in (src / "linkwork").rglob("*.py"):
        names.update(GENERATED_IMPORT.findall(f.read_text(encoding="utf-8", errors="replace")))
    files = set()
    for name in names:
        base = src.joinpath(*name.split("."))
        files.update(f for f in (base.with_suffix(".py"), base / "__init__.py") if f.is_file())
    return sorted(files)


def kernel_cache_dir(root: Path) -> Path:
    """``<root>/.pytest-kernels/<hash of the modules generated kernels import>``, created if missing."""
    h = hashlib.sha256()
    for f in generated_code_imports(root):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    d = root / KERNEL_CACHE / h.hexdigest()[:16]
    d.mkdir(parents=True, exist_ok=True)
    return d


# --------------------------------------------------------------------------------------------- closed loops
#: Finite-difference steps and tolerances of :func:`fd_check`.  The solver stops at |Φ|∞ ≤ 1e-13, so solved
#: coordinates carry an error δ ≈ 1e-13/σ_min(Φ_p) ≲ 1e-12.  Central differences with step h: velocity
#: error h²|q⁽³⁾|/6 + δ/h, acceleration error h²|q⁽⁴⁾|/12 + 4δ/h².  With h = 1e-4 (velocity) that is
#: ≲ 2e-8 + 1e-8; with h = 1e-3 (acceleration) ≲ 1e-6 + 4e-6 for derivatives of order ≤ 10 — hence the
#: tolerances 1e-6 and 1e-4 (relative to the size of the quantity + 1), while any wrong term is O(1).
LOOP_H_V, LOOP_H_A = 1e-4, 1e-3
LOOP_TOL_V, LOOP_TOL_A = 1e-6, 1e-4
LOOP_SOLVE_TOL = 1e-13


def _loop_along(a0, ad, add, t):
    return {k: a0[k] + ad[k] * t + 0.5 * add[k] * t * t for k in a0}


def fd_check(mech, a0, ad, add, guess=None, body_check=True):
    """Solve a closed-loop mechanism along q_a(t) = a0 + ȧ t + ½ ä t² and compare the analytic rates
    with central differences.

    Returns (solution at t = 0, motion) after asserting:
      Φ ≈ 0, Φ_q q̇ ≈ 0, Φ_q q̈ + b ≈ 0, and q̇, q̈, every body's v, ω, a, α vs differences.
    """
    from linkwork.loops import constraint_bias, constraint_jacobian, constraints, solve
    from linkwork.platform import angular_acceleration, angular_velocity

    H_V, H_A, TOL_V, TOL_A, SOLVE_TOL = LOOP_H_V, LOOP_H_A, LOOP_TOL_V, LOOP_TOL_A, LOOP_SOLVE_TOL
    sol = solve(mech, a0, guess, tol=SOLVE_TOL)
    assert np.all(sol.converged) and np.all(sol.residual <= SOLVE_TOL)
    mot = sol.motion(ad, add)
    lm = sol.model
    q, qd, qdd = sol.q_tree, mot.qd_tree, mot.qdd_tree
    assert np.abs(constraints(lm, q)).max() <= 1e-12
    J = constraint_jacobian(lm, q)
    assert np.abs(J @ qd).max() <= 1e-10 * (1 + np.abs(qd).max())
    assert np.abs(J @ qdd + constraint_bias(lm, q, qd)).max() <= 1e-9 * (1 + np.abs(qdd).max() + np.abs(qd).max() ** 2)
    ts = np.array([-H_A, -H_V, H_V, H_A])
    path = _loop_along(a0, ad, add, ts)
    sp = solve(mech, path, sol, tol=SOLVE_TOL)
    qm2, qm1, qp1, qp2 = sp.q_tree
    qd_fd = (qp1 - qm1) / (2 * H_V)
    qdd_fd = (qp2 - 2 * q + qm2) / H_A ** 2
    assert np.allclose(qd, qd_fd, atol=TOL_V * (1 + np.abs(qd).max())), (qd, qd_fd)
    assert np.allclose(qdd, qdd_fd, atol=TOL_A * (1 + np.abs(qdd).max())), (qdd, qdd_fd)
    if body_check:
        kin, kp = mot.kinematics, sp.kinematics
        R0 = kin.R_WB
        Rd = (kp.R_WB[2] - kp.R_WB[1]) / (2 * H_V)
        Rdd = (kp.R_WB[3] - 2 * R0 + kp.R_WB[0]) / H_A ** 2
        Rd_a = (kp.R_WB[3] - kp.R_WB[0]) / (2 * H_A)
        v_fd = (kp.p_WB[2] - kp.p_WB[1]) / (2 * H_V)
        a_fd = (kp.p_WB[3] - 2 * kin.p_WB + kp.p_WB[0]) / H_A ** 2
        sv = 1 + np.abs(kin.v_WB_W).max() + np.abs(kin.w_WB_W).max()
        sa = 1 + np.abs(kin.a_WB_W).max() + np.abs(kin.alpha_WB_W).max()
        assert np.allclose(kin.v_WB_W, v_fd, atol=TOL_V * sv)
        assert np.allclose(kin.w_WB_W, angular_velocity(R0, Rd), atol=TOL_V * sv)
        assert np.allclose(kin.a_WB_W, a_fd, atol=TOL_A * sa)
        assert np.allclose(kin.alpha_WB_W, angular_acceleration(R0, Rd_a, Rdd), atol=TOL_A * sa)
    return sol, mot


def random_loop(n: int, cut: str, seed: int):
    """Two random spatial chains of R/P joints from the ground, ground -> b1 -> … -> bk and
    ground -> b(k+1) -> … -> bn (k = n // 2), closed by a ``cut``-type joint between their end
    bodies, placed where the ends are at a random configuration q0 (so Φ(q0) = 0).  Both sides
    of the cut move, so every term of the product rule is exercised."""
    import linkwork as lw
    from linkwork.loops import Mechanism
    from linkwork.testing import random_rotation

    rng = np.random.default_rng(seed)
    m = Mechanism(f"random-{cut}-{seed}")
    k = n // 2
    for i in range(1, n + 1):
        parent = "ground" if i in (1, k + 1) else f"b{i - 1}"
        jt = "P" if rng.random() < 0.3 else "R"
        m.add_joint(f"j{i}", jt, parent, f"b{i}", xyz=rng.normal(scale=0.5, size=3),
                    R=random_rotation(rng), axis=rng.normal(size=3))
    q0 = rng.uniform(-1, 1, size=n)
    lm = m.compile([])
    kin = lw.kinematics(lm.tree, q0)
    r_c, R_c = rng.normal(scale=0.3, size=3), random_rotation(rng)
    ia, ib = lm.tree.body_index(f"b{k}"), lm.tree.body_index(f"b{n}")
    # the frame on the second chain's end at (R_c, r_c); the same frame placed on the first chain's end
    R_W, p_W = kin.R_WB[ib] @ R_c, kin.p_WB[ib] + kin.R_WB[ib] @ r_c
    Ra, pa = kin.R_WB[ia], kin.p_WB[ia]
    m.add_joint("close", cut, f"b{k}", f"b{n}", xyz=Ra.T @ (p_W - pa), R=Ra.T @ R_W, child_xyz=r_c, child_R=R_c)
    return m, q0


# ----------------------------------------------------------------------------- closed forms
def four_bar_pin(theta2, sign=1, a=1.0, b=3.0, c=3.5, d=4.0):
    """The coupler–rocker pin C of a four-bar (crank a from the origin, coupler b, rocker c pivoting at
    D = (d, 0)): an intersection of the circles |C − B| = b and |C − D| = c, with B = a (cos θ2, sin θ2).
    ``sign`` +1 is the one left of B → D (the shipped file's mode), −1 the other.  Returns (x, y, 0)."""
    B = np.array([a * math.cos(theta2), a * math.sin(theta2)])
    D = np.array([d, 0.0])
    e = np.linalg.norm(D - B)
    u = (D - B) / e
    along = (b * b - c * c + e * e) / (2 * e)
    h = math.sqrt(b * b - along * along)
    C = B + along * u + sign * h * np.array([-u[1], u[0]])
    return np.array([C[0], C[1], 0.0])


def _rot(axis: str, t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def puma560_ik(R_W6, p_W6, d1=0.672, a2=0.4318, d3=0.15005, a3=0.0203, d4=0.4318) -> np.ndarray:
    """The PUMA 560's closed-form inverse kinematics (standard DH of ``lw.mechanisms.puma560``): the
    8 solutions (8, 6) of a generic reachable pose — shoulder (X ≷ 0) × elbow (±acos) × wrist flip —
    written from the DH table alone (no linkwork call), angles in (−π, π].

    Frame 1 = Rz(q1) Tz(d1) Rx(π/2) has x1 = (cos q1, sin q1, 0), y1 = ẑ, z1 = (sin q1, −cos q1, 0); the
    wrist centre (origin of frames 4…6, as a4 = a5 = a6 = d5 = d6 = 0) is w = p − d1 ẑ = X x1 + Y y1 + d3 z1
    with (X, Y) = Rz(q2) [(a2, 0) + Rz(q3) (a3, d4)]:
        q1 = atan2(w_y, w_x) − atan2(−d3, X),  X = ±√(w_x² + w_y² − d3²),  Y = w_z;
        a3 cos q3 − d4 sin q3 = (X² + Y² − a2² − a3² − d4²) / (2 a2) = ρ cos(q3 + γ),  ρ = |(a3, d4)|,
        γ = atan2(d4, a3);   q2 = atan2(Y, X) − atan2(a3 s3 + d4 c3, a2 + a3 c3 − d4 s3).
    The wrist: R_36 = Rz(q4) Rx(π/2) Rz(q5) Rx(−π/2) Rz(q6) = Rz(q4) Ry(−q5) Rz(q6) = R_03ᵀ R_W6 with
    R_03 = Rz(q1) Rx(π/2) Rz(q2 + q3) Rx(−π/2): ZYZ angles, two branches (q4 + π, −q5, q6 + π)."""
    R_W6, p = np.asarray(R_W6, float), np.asarray(p_W6, float)
    w = p - np.array([0.0, 0.0, d1])
    rho, gam = math.hypot(a3, d4), math.atan2(d4, a3)
    out = []
    for X in (math.sqrt(w[0] ** 2 + w[1] ** 2 - d3 ** 2), -math.sqrt(w[0] ** 2 + w[1] ** 2 - d3 ** 2)):
        q1 = math.atan2(w[1], w[0]) - math.atan2(-d3, X)
        Y = w[2]
        k = (X * X + Y * Y - a2 * a2 - a3 * a3 - d4 * d4) / (2 * a2 * rho)
        for e in (1, -1):
            q3 = e * math.acos(k) - gam
            s3, c3 = math.sin(q3), math.cos(q3)
            q2 = math.atan2(Y, X) - math.atan2(a3 * s3 + d4 * c3, a2 + a3 * c3 - d4 * s3)
            R03 = _rot("z", q1) @ _rot("x", math.pi / 2) @ _rot("z", q2 + q3) @ _rot("x", -math.pi / 2)
            M = R03.T @ R_W6
            q4, beta, q6 = math.atan2(M[1, 2], M[0, 2]), math.atan2(math.hypot(M[0, 2], M[1, 2]), M[2, 2]), \
                math.atan2(M[2, 1], -M[2, 0])
            for flip in (0, 1):
                out.append([q1, q2, q3, q4 + flip * math.pi, -beta if not flip else beta, q6 + flip * math.pi])
    q = np.array(out)
    return np.pi - np.mod(np.pi - q, 2 * np.pi)


def ur5_q(n, seed=0):
    """n random UR5 configurations (n, 6), uniform in [−π, π)."""
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6))


def same_fields(a, b):
    """Two sweep results bit-identical, field by field (NaN where the other has NaN)."""
    assert list(a.keys()) == list(b.keys())
    for k in a.keys():
        x, y = np.asarray(a[k]), np.asarray(b[k])
        assert x.shape == y.shape and x.dtype == y.dtype, k
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k


def assert_symbolic_recursion_gives_the_numbers(model, seed: int) -> None:
    """lw.kinematics on SymPy joint symbols (unit rates), substituted at a random q, equals the NumPy
    recursion's p_WB and v_WB_B there (1e-10)."""
    import numpy as np
    import sympy as sp

    import linkwork as lw

    xs = sp.symbols(f"x0:{model.nq}", real=True)
    sym = lw.kinematics(model, np.array(xs, dtype=object), np.ones(model.nq))
    q = lw.testing.random_state(model, (), seed=seed)[0]
    num = lw.kinematics(model, q, np.ones(model.nq), engine="numpy")
    sub = dict(zip(xs, q))
    for f in ("p_WB", "v_WB_B"):
        got = np.array([[float(sp.sympify(e).subs(sub)) for e in row] for row in getattr(sym, f)[1:]])
        assert np.abs(got - getattr(num, f)[1:]).max() < 1e-10, f


def pinocchio_body_pairs(kin, pm, perm, fids, q, qd, qdd):
    """(state, body, field, ours, Pinocchio's) for every state s of (q, qd, qdd) (S, nq), every body b ≥ 1 and
    field (R_WB, p_WB, v_WB_B, w_WB_B, a_WB_B, alpha_WB_B) of ``kin`` (our Kinematics at those states), against
    Pinocchio's model ``pm`` (q order ``perm``, body frames ``fids``): its poses, LOCAL velocities and
    classical accelerations."""
    import pinocchio as pin

    data = pm.createData()
    for s in range(len(q)):
        pin.forwardKinematics(pm, data, q[s, perm], qd[s, perm], qdd[s, perm])
        pin.updateFramePlacements(pm, data)
        for b in range(1, len(fids)):
            M = data.oMf[fids[b]]
            vel = pin.getFrameVelocity(pm, data, fids[b], pin.LOCAL)
            acc = pin.getFrameClassicalAcceleration(pm, data, fids[b], pin.LOCAL)
            for what, want in (("R_WB", M.rotation), ("p_WB", M.translation), ("v_WB_B", vel.linear),
                               ("w_WB_B", vel.angular), ("a_WB_B", acc.linear), ("alpha_WB_B", acc.angular)):
                yield s, b, what, getattr(kin, what)[s, b], want


def assert_bodies_match_pinocchio(model, seed: int = 9, atol: float = 1e-11) -> None:
    """Every body's pose, velocity and classical acceleration (LOCAL) of ``model`` at three random states
    equal Pinocchio's on the model of ``linkwork.interop.to_pinocchio`` (an independent implementation)."""
    import numpy as np

    import linkwork as lw
    from linkwork.interop import pinocchio_q_order, to_pinocchio

    pm, fids = to_pinocchio(model)
    q, qd, qdd = lw.testing.random_state(model, (3,), seed=seed)
    kin = lw.kinematics(model, q, qd, qdd, engine="numpy")
    for s, b, what, got, want in pinocchio_body_pairs(kin, pm, pinocchio_q_order(model), fids, q, qd, qdd):
        assert np.abs(got - want).max() < atol, (s, model.names[b], what)
