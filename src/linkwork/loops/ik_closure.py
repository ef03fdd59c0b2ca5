"""Every inverse-kinematics solution of a serial arm, as the loop closure of a mechanism.

The frame F of a tree Model must coincide with a target G.  That is a closed loop made of

  (a) the arm's joints from the ground to F's body (passive; placements, axes and types of the
      Model's joints, R, P and fixed), and
  (b) a virtual target chain from the ground to a body ``target``: prismatic ``target_px``,
      ``target_py``, ``target_pz`` along x, y, z, then revolutes ``target_rx``, ``target_ry``,
      ``target_rz`` about x, y, z — all six actuated, so that

          p_WG = (px, py, pz),     R_WG = R_x(a) R_y(b) R_z(c)      (:func:`target_values`),

  (c) closed by a cut (:func:`ik_mechanism`'s ``cut``): ``"weld"``, a ``fixed`` cut joint
      ``target_weld`` between F (placed at (R_BF, p_BF) on its body) and G — 6 rows (3 positions and
      x_F·y_G = y_F·z_G = z_F·x_G = 0) — or ``"joint"``: G carries the body B of the arm's last
      (revolute) joint by a tree weld T_GB = T_BF⁻¹ and that joint is cut — 5 rows (3 coincidence,
      2 axis alignment n₁·k_C = n₂·k_C = 0), its angle read from its frames.

Nothing else is written for inverse kinematics: :func:`linkwork.loops.polynomial.polynomial_system`
derives the polynomial closure of this mechanism (for a 6R arm 12 unknowns c_i, s_i with the weld, 10
with the cut joint, the target pose as the parameters) and the homotopy machinery solves it.  Both
cuts admit solutions that are not the pose: the weld's orientation rows also vanish when R_WFᵀ R_WG is
one of 7 other rotations (the half turns diag(1, −1, −1), … and four signed cyclic permutations of the
axes: 8 branches), the axis rows when k_C = −k_P (2 branches) — so :func:`all_ik_solutions` cuts the
last joint when it is a revolute (:func:`closure_cut`), and checks every candidate through the forward
kinematics, R_WF = R_WG and p_WF = p_WG (to 1e-10 relative to the arm's length scale L); the others
are counted as ``other_orientation`` in the report, not returned.

>>> import numpy as np, linkwork as lw
>>> m = lw.mechanisms.puma560()
>>> q = np.array([0.3, 0.5, -1.0, 0.4, 0.6, -0.2])
>>> T = lw.kinematics(m, q).T_WB[-1]
>>> mech = ik_mechanism(m, "link6")
>>> sol = lw.solve(mech, target_values(T[:3, :3], T[:3, 3]), guess=dict(zip(m.q_names, q + 0.05)))
>>> bool(np.allclose([sol.q[n] for n in m.q_names], q, atol=1e-9))
True
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..framemotion import FrameMotion
from ..kinematics import kinematics
from ..model import Model
from .errors import NoAssemblyError
from .mechanism import Mechanism
from .solver import assembly_modes, levenberg_marquardt

__all__ = ["TARGET_COORDS", "ik_mechanism", "target_values", "rotation_xyz", "IKSolutions", "all_ik_solutions",
           "IK_METHODS", "closure_cut"]

#: the actuated coordinates of the virtual target chain: the position of G, then the x-y-z angles of R_WG
TARGET_COORDS = ("target_px", "target_py", "target_pz", "target_rx", "target_ry", "target_rz")
#: the bodies of the target chain (the last one is G) and the weld (cut) joint
_TARGET_BODIES = ("target__px", "target__py", "target__pz", "target__rx", "target__ry", "target")
WELD = "target_weld"
#: how the closure's solutions are found: the homotopy of the arm's own closure (complete), the general 6R
#: family (:mod:`linkwork.loops.ik_6r`: one start set for every 6R arm and pose, complete) or a multistart
#: (fast, never complete)
IK_METHODS = ("homotopy", "general_6r", "multistart")


def rotation_xyz(a, b, c) -> np.ndarray:
    """R = R_x(a) R_y(b) R_z(c), the rotation of the target chain (shape (3, 3)).

    >>> bool(np.allclose(rotation_xyz(0.1, 0, 0)[1:, 1:], [[np.cos(0.1), -np.sin(0.1)], [np.sin(0.1), np.cos(0.1)]]))
    True
    """
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    Rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def target_values(R_WG, p_WG) -> dict:
    """The actuated values of the target chain for the pose (R_WG, p_WG): p_WG and x-y-z angles with
    R_WG = R_x(a) R_y(b) R_z(c):

        b = atan2(R₀₂, √(R₁₂² + R₂₂²)) ∈ [−π/2, π/2],  a = atan2(−R₁₂, R₂₂),  c = atan2(−R₀₁, R₀₀);
        at cos b = 0 (gimbal lock) a = 0 and c = atan2(R₁₀, R₁₁).

    Either branch of the angles gives the same pose, which is all the closure sees.

    >>> v = target_values(rotation_xyz(0.3, -0.2, 1.1), [1.0, 2.0, 3.0])
    >>> [round(v[k], 12) for k in TARGET_COORDS]
    [1.0, 2.0, 3.0, 0.3, -0.2, 1.1]
    """
    R = np.asarray(R_WG, dtype=float)
    p = np.asarray(p_WG, dtype=float)
    if R.shape != (3, 3) or p.shape != (3,) or not (np.all(np.isfinite(R)) and np.all(np.isfinite(p))):
        raise InputError(f"target_values takes one finite pose: R (3, 3) and p (3,), got {R.shape} and {p.shape}")
    cb = float(np.hypot(R[1, 2], R[2, 2]))
    b = float(np.arctan2(R[0, 2], cb))
    if cb > 1e-12:
        a, c = float(np.arctan2(-R[1, 2], R[2, 2])), float(np.arctan2(-R[0, 1], R[0, 0]))
    else:
        a, c = 0.0, float(np.arctan2(R[1, 0], R[1, 1]))
    return dict(zip(TARGET_COORDS, [float(x) for x in p] + [a, b, c]))


def _check_model(model: Model, frame: str) -> list:
    """The bodies from the ground's child to F's body; InputError for what the closure cannot take."""
    if not isinstance(model, Model):
        raise InputError(f"inverse kinematics needs a tree Model (e.g. lw.mechanisms.puma560()), got "
                         f"{type(model).__name__}")
    if model.is_symbolic:
        raise InputError("all inverse-kinematics solutions need a numeric model (no symbolic lengths)")
    f = model.frame(frame)                                    # ModelError naming the frames if unknown
    path = model.ancestors(f.body)[1:]
    taken = set(TARGET_COORDS) | set(_TARGET_BODIES) | {WELD}
    clash = sorted(taken & (set(model.q_names) | set(model.names)))
    if clash:
        raise InputError(f"the model uses the names {clash}, which the inverse-kinematics closure reserves "
                         f"for its target chain")
    for i in path:
        if model.joint_type[i] not in ("R", "P", "fixed"):
            raise InputError(f"body {model.names[i]!r}: a {model.joint_type[i]!r} joint cannot enter the "
                             f"inverse-kinematics closure (R, P and fixed joints only)")
    if not any(model.joint_type[i] != "fixed" for i in path):
        raise InputError(f"frame {frame!r} does not move: no joint between it and the ground")
    return path


def _placement(model: Model, i: int):
    """(R_PJ, p_PJ, R_CJ, p_CJ) of body i's joint as a mechanism joint: T_MB on the child is the joint's
    placement there inverted, R_CJ = R_MBᵀ, p_CJ = −R_MBᵀ p_MB (so T_PB = T_PJ X_J(q) T_MB)."""
    R_MB, p_MB = np.asarray(model.R_MB[i], float), np.asarray(model.p_MB[i], float)
    return np.asarray(model.R_PJ[i], float), np.asarray(model.p_PJ[i], float), R_MB.T, -R_MB.T @ p_MB


def _add_arm_joint(mech: Mechanism, model: Model, i: int) -> str:
    jt = model.joint_type[i]
    name = model.q_names[model.q_index[i]] if jt != "fixed" else f"fixed:{model.names[i]}"
    R_PJ, p_PJ, R_CJ, p_CJ = _placement(model, i)
    kw = {} if jt == "fixed" else {"axis": np.asarray(model.axis[i], float)}
    mech.add_joint(name, jt, model.names[model.parent[i]], model.names[i], R=R_PJ, xyz=p_PJ, child_R=R_CJ,
                   child_xyz=p_CJ, **kw)
    return name


def _last_to_frame(model: Model, path: list, last: int, frame: str):
    """T_{B F} = (R, p): the frame F in the body of the last moving joint (the fixed bodies after it)."""
    R, p = np.eye(3), np.zeros(3)
    for i in path[path.index(last) + 1:]:
        R_PJ, p_PJ = np.asarray(model.R_PJ[i], float), np.asarray(model.p_PJ[i], float)
        R_MB, p_MB = np.asarray(model.R_MB[i], float), np.asarray(model.p_MB[i], float)
        p, R = p + R @ (p_PJ + R_PJ @ p_MB), R @ R_PJ @ R_MB
    f = model.frame(frame)
    return R @ np.asarray(f.R_BF, float), p + R @ np.asarray(f.p_BF, float)


def ik_mechanism(model: Model, frame: str, cut: str = "weld") -> Mechanism:
    """The closed loop whose closure is the inverse kinematics of ``frame`` (module docstring).

    The arm's joint from body P to body B is the Model's (R_PJ, p_PJ) on P, axis in J, and T_MB on B
    as the joint's placement on the child (:func:`_placement`).  Joint names = the Model's coordinate
    names (a fixed joint: ``fixed:<body>``); body names = the Model's.  Joint limits are not put into
    the mechanism (the closure's solutions are all found, then filtered by the limits).  The six
    target joints are actuated and ``virtual``.

    ``cut="weld"``: the ``fixed`` cut ``target_weld`` between F and G (6 rows; the arm's coordinates
    are all tree coordinates: 12 unknowns for a 6R).  ``cut="joint"`` (the last moving joint must be
    a revolute): G carries that joint's body B by a tree weld, T_GB = T_BF⁻¹, and the last joint itself
    is cut — 3 coincidence rows and 2 axis rows, its angle computed from its frames; 10 unknowns for a
    6R, and the axis rows have only 2 branches (k_C = ±k_P) where the weld's orientation rows have 8.

    >>> import linkwork as lw
    >>> m = ik_mechanism(lw.mechanisms.puma560(), "link6")
    >>> m.actuated == TARGET_COORDS, m.cut, m.compile().tree.nq
    (True, ('target_weld',), 12)
    >>> ik_mechanism(lw.mechanisms.puma560(), "link6", cut="joint").compile().tree.nq
    11
    """
    if cut not in ("weld", "joint"):
        raise InputError(f"ik_mechanism: cut must be 'weld' or 'joint', got {cut!r}")
    path = _check_model(model, frame)
    last = [i for i in path if model.joint_type[i] != "fixed"][-1]
    if cut == "joint" and model.joint_type[last] != "R":
        raise InputError(f"ik_mechanism(cut='joint') cuts the last moving joint, which must be a revolute; "
                         f"{model.names[last]!r} is {model.joint_type[last]!r} (use cut='weld')")
    last_name = model.q_names[model.q_index[last]]
    mech = Mechanism(f"ik {frame}", actuated=TARGET_COORDS, cut=[WELD if cut == "weld" else last_name])
    for i in (path if cut == "weld" else path[:path.index(last)]):
        _add_arm_joint(mech, model, i)
    parent = "ground"
    for k, (coord, body) in enumerate(zip(TARGET_COORDS, _TARGET_BODIES)):
        mech.add_joint(coord, "P" if k < 3 else "R", parent, body, axis=np.eye(3)[k % 3])
        parent = body
    if cut == "weld":
        f = model.frame(frame)
        mech.add_joint(WELD, "fixed", model.names[f.body], _TARGET_BODIES[-1], R=np.asarray(f.R_BF, float),
                       xyz=np.asarray(f.p_BF, float))
    else:
        R_BF, p_BF = _last_to_frame(model, path, last, frame)
        mech.add_joint(WELD, "fixed", _TARGET_BODIES[-1], model.names[last], R=R_BF.T, xyz=-R_BF.T @ p_BF)
        _add_arm_joint(mech, model, last)
    mech.virtual_joints = set(TARGET_COORDS)
    mech.home = {n: 0.0 for n in TARGET_COORDS}
    return mech


@dataclass(frozen=True, eq=False)
class IKSolutions:
    """Every inverse-kinematics solution of one target (:func:`all_ik_solutions`).

    ``q`` (k, nq): the solutions inside the joint limits, sorted (lexicographically, angles wrapped into
    (−π, π] and, where the limits allow, moved by a whole turn into them); ``outside_limits`` (j, nq):
    solutions of the pose that violate a joint limit (not dropped: reported here); ``position_error``,
    ``angle_error`` (k,): |Δp|∞ (model units) and |Δθ| (rad) of each through the forward kinematics;
    ``certified`` (k,): Smale's α-test passed for the closure's solution (False for the multistart);
    ``motion``: the :class:`~linkwork.framemotion.FrameMotion` of the frame at ``q``; ``report``: the
    homotopy's counts (paths, finite, real, at_infinity, failed, extraneous, path_jumps), ``complete``,
    ``method``, and ``solutions`` (of the pose, limits or not), ``other_orientation`` (closure solutions
    with R_WFᵀ R_WG ≠ I, see the module), ``outside_limits``; ``scale``: the length scale L.
    """

    q: np.ndarray
    outside_limits: np.ndarray
    position_error: np.ndarray
    angle_error: np.ndarray
    certified: np.ndarray
    motion: FrameMotion
    frame: str
    scale: float
    report: dict = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """True when the homotopy accounted for every path (no failure, no jump): every solution is listed."""
        return bool(self.report.get("complete", False))

    def __len__(self) -> int:
        return len(self.q)


def _closure_solutions(mech, values: dict, method: str, seed: int, n_starts: int):
    """(q_tree (k, nq), certified (k,), report) of the closure's real solutions (none: an empty q, the
    solver's message in ``report["no_real_solution"]``)."""
    try:
        return _closure_solve(mech, values, method, seed, n_starts)
    except NoAssemblyError as err:
        report = dict(method=method, complete=False, real=0, no_real_solution=str(err))
        return np.zeros((0, mech.compile().tree.nq)), np.zeros(0, dtype=bool), report


def _closure_solve(mech, values: dict, method: str, seed: int, n_starts: int):
    if method == "homotopy":
        from .polynomial import homotopy_modes
        return _modes_q(mech, homotopy_modes(mech, values, seed=seed, start="parameter", distinct="configuration"))
    found = assembly_modes(mech, values, method="multistart", distinct="configuration", n_starts=n_starts, seed=seed)
    q = np.stack([s.q_tree for s in found]) if len(found) else np.zeros((0, mech.compile().tree.nq))
    return q, np.zeros(len(found), dtype=bool), dict(method="multistart", complete=False, n_starts=n_starts,
                                                     real=len(found))


def _wrap_into_limits(model: Model, q: np.ndarray) -> np.ndarray:
    """Revolute coordinates wrapped into (−π, π], then moved by ±2π into their limits where that helps."""
    q = q.copy()
    lo, hi = np.asarray(model.q_limits, float).T
    for i in range(1, model.n_bodies):
        if model.joint_type[i] != "R":
            continue
        c = model.q_index[i]
        x = np.pi - np.mod(np.pi - q[:, c], 2 * np.pi)
        for turn in (2 * np.pi, -2 * np.pi):
            out = (x < lo[c]) | (x > hi[c])
            moved = x + turn
            x = np.where(out & (moved >= lo[c]) & (moved <= hi[c]), moved, x)
        q[:, c] = x
    return q


def _pose_errors(model: Model, frame: str, q: np.ndarray, R_WG, p_WG):
    """(|Δp|∞ (k,), |Δθ| (k,), motion) of the frame at q (k, nq) against the target, by forward kinematics;
    |Δθ| = angle of R_WGᵀ R_WF = arccos((tr − 1)/2), taken as ‖R_WF − R_WG‖_F / √2 (exact to O(θ³))."""
    fm = kinematics(model, q)[frame]
    dp = np.abs(fm.p - p_WG).max(-1) if len(q) else np.zeros(0)
    dth = np.linalg.norm(fm.R - R_WG, axis=(-2, -1)) / np.sqrt(2) if len(q) else np.zeros(0)
    return dp, dth, fm


def _distinct_rows(q: np.ndarray, tol: float) -> list:
    keep: list[int] = []
    for i in range(len(q)):
        if all(np.abs(q[i] - q[j]).max() > tol for j in keep):
            keep.append(i)
    return keep


def closure_cut(model: Model, frame: str) -> str:
    """The cut :func:`all_ik_solutions` uses: ``"joint"`` (the last moving joint, 2 orientation branches)
    when that joint is a revolute, else ``"weld"`` (8 branches)."""
    path = _check_model(model, frame)
    return "joint" if [model.joint_type[i] for i in path if model.joint_type[i] != "fixed"][-1] == "R" else "weld"


def _modes_q(mech, found):
    """(q_tree (k, nq), certified (k,), report) of one HomotopyModes list."""
    cert = np.array(found.report.get("mode_certified", [False] * len(found)), dtype=bool)
    report = {k: v for k, v in found.report.items() if k != "mode_certified"}
    q = np.stack([s.q_tree for s in found]) if len(found) else np.zeros((0, mech.compile().tree.nq))
    return q, cert, report


def _finish(model: Model, frame: str, mech, found, R_WG, p_WG, L: float, tol: float) -> IKSolutions:
    """The IKSolutions of one target from the closure's solutions ``found`` = (q_tree, certified, report):
    polished, read as the model's coordinates, FK-checked, deduplicated, sorted, split by the limits."""
    q_tree, cert, report = found
    q = np.zeros((0, model.nq))
    if len(q_tree):
        lm = mech.compile()
        q_tree, _, _, _, _ = levenberg_marquardt(lm, q_tree, lm.passive, 1e-13, 8)
        named = lm.joint_values(q_tree)                        # a cut last joint: from its frames
        q = np.stack([np.asarray(named[n], float) for n in model.q_names], -1)
    return _finish_q(model, frame, q, cert, report, R_WG, p_WG, L, tol)


def _finish_q(model: Model, frame: str, q, cert, report: dict, R_WG, p_WG, L: float, tol: float) -> IKSolutions:
    """The IKSolutions of one target from real joint vectors q (k, nq) of the closure: wrapped, FK-checked,
    deduplicated, sorted, split by the limits."""
    q = _wrap_into_limits(model, np.asarray(q, float).reshape(-1, model.nq))
    dp, dth, _ = _pose_errors(model, frame, q, R_WG, p_WG)
    good = (dp <= tol * L) & (dth <= tol)
    q, cert = q[good], cert[good]
    keep = _distinct_rows(q, 1e-8)
    q, cert = q[keep], cert[keep]
    order = np.lexsort(np.round(q, 9).T[::-1]) if len(q) else np.zeros(0, int)
    q, cert = q[order], cert[order]
    lo, hi = np.asarray(model.q_limits, float).T
    inside = np.all((q >= lo) & (q <= hi), axis=-1)
    dp, dth, fm = _pose_errors(model, frame, q[inside], R_WG, p_WG)
    report = dict(report, solutions=len(q), other_orientation=int((~good).sum()),
                  outside_limits=int((~inside).sum()))
    return IKSolutions(q[inside], q[~inside], dp, dth, cert[inside], fm, frame, float(L), report)


def all_ik_solutions(model: Model, frame: str, R_WG, p_WG, L: float, *, method: str = "homotopy", seed: int = 0,
                     n_starts: int = 400, tol: float = 1e-10):
    """Every joint vector q with the frame ``frame`` at (R_WG (3, 3), p_WG (3,)): the real solutions of the
    closure of :func:`ik_mechanism` (``method="homotopy"``: the parameter homotopy of
    :func:`linkwork.loops.polynomial.homotopy_modes`, complete with probability one when the report says
    so; ``"general_6r"``, a 6R arm only: the parameter homotopy of the general 6R family from its one
    start set, 16 paths a target, no derivation per arm — :func:`linkwork.loops.ik_6r.general_6r_ik`;
    ``"multistart"``: ``n_starts`` seeded Levenberg–Marquardt starts, fast, never complete), each
    polished by Levenberg–Marquardt on the closure (the general 6R family: by Newton on its own
    system), kept if the forward kinematics reproduce the pose,

        |p_WF(q) − p_WG|∞ ≤ tol · L   and   ‖R_WF(q) − R_WG‖ ≤ tol,

    wrapped (:class:`IKSolutions`), deduplicated, split by the joint limits and sorted.  L is the arm's
    length scale (:func:`linkwork.loops.ik.length_scale`; the caller passes it).  Called by
    ``lw.inverse_kinematics(..., all_solutions=True)``, which checks the target first.

    A batch of K targets, R_WG (K, 3, 3) and p_WG (K, 3), gives a list of K IKSolutions; with the homotopy
    all K × S paths are tracked in one batch (:func:`linkwork.loops.polynomial.homotopy_modes_batch`).
    """
    if method not in IK_METHODS:
        raise InputError(f"all inverse-kinematics solutions: method must be one of {IK_METHODS}, got {method!r}")
    R_WG, p_WG = np.asarray(R_WG, float), np.asarray(p_WG, float)
    if method == "general_6r":
        return _general_6r(model, frame, R_WG, p_WG, L, seed, tol)
    mech = ik_mechanism(model, frame, cut=closure_cut(model, frame))
    if p_WG.ndim == 1:
        found = _closure_solutions(mech, target_values(R_WG, p_WG), method, seed, n_starts)
        return _finish(model, frame, mech, found, R_WG, p_WG, L, tol)
    if p_WG.ndim != 2 or R_WG.shape != p_WG.shape[:1] + (3, 3):
        raise InputError(f"all_ik_solutions: one pose or a batch R (K, 3, 3), p (K, 3), got {R_WG.shape}, {p_WG.shape}")
    values = [target_values(R, p) for R, p in zip(R_WG, p_WG)]
    if method == "homotopy" and len(values):
        from .polynomial import homotopy_modes_batch
        columns = {k: np.array([v[k] for v in values]) for k in TARGET_COORDS}
        found = [_modes_q(mech, f) for f in homotopy_modes_batch(mech, columns, seed=seed, distinct="configuration")]
    else:
        found = [_closure_solutions(mech, v, method, seed, n_starts) for v in values]
    return [_finish(model, frame, mech, f, R, p, L, tol) for f, R, p in zip(found, R_WG, p_WG)]


def _general_6r(model: Model, frame: str, R_WG, p_WG, L: float, seed: int, tol: float):
    """``method="general_6r"``: the real solutions of :func:`linkwork.loops.ik_6r.general_6r_ik`, finished
    as the closure's (one IKSolutions, or a list for a batch)."""
    from .ik_6r import general_6r_ik       # SymPy and the homotopy tracker: imported when used (start-up)
    _check_model(model, frame)
    one = p_WG.ndim == 1
    if not one and (p_WG.ndim != 2 or R_WG.shape != p_WG.shape[:1] + (3, 3)):
        raise InputError(f"all_ik_solutions: one pose or a batch R (K, 3, 3), p (K, 3), got {R_WG.shape}, {p_WG.shape}")
    R, p = R_WG.reshape(-1, 3, 3), p_WG.reshape(-1, 3)
    out = []
    for s, Rk, pk in zip(general_6r_ik(model, frame, R, p, L, seed=seed), R, p):
        report = dict(s.report, real=int(s.real.sum()))
        out.append(_finish_q(model, frame, s.q[s.real].real, s.certified[s.real], report, Rk, pk, L, tol))
    return out[0] if one else out