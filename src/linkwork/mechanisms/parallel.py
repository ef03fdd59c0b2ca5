"""Closed-loop (parallel) mechanisms, as joint graphs for :mod:`linkwork.loops`.

Each function returns a fresh :class:`linkwork.loops.Mechanism` with its actuated
joints named and a ``home`` guess (which selects the assembly mode that
:func:`linkwork.loops.solve` finds when given no guess).

>>> import numpy as np
>>> from linkwork.loops import solve
>>> sol = solve(slider_crank(1.0, 3.0), {"theta": 0.0})
>>> round(float(sol.q["s"]), 12)                     # crank and rod in line: r + l
4.0
"""

from __future__ import annotations

import numpy as np

from ..backend import is_symbolic
from ..errors import ModelError
from ..loops import Mechanism
from ..so3 import rot_z

__all__ = ["four_bar", "slider_crank", "three_rps", "three_rps_ss", "stewart_gough", "stewart_gough_ss",
           "stewart_geometry", "planar_3rpr", "delta_robot"]


def _circle_intersection(B, D, b, c, sign=1.0):
    """The point C with |C − B| = b, |C − D| = c, left (sign=+1) of the line B -> D (2D)."""
    e = np.hypot(*(D - B))
    u = (D - B) / e
    along = (b * b - c * c + e * e) / (2 * e)
    h = np.sqrt(max(b * b - along * along, 0.0))
    return B + along * u + sign * h * np.array([-u[1], u[0]])


def four_bar(ground: float, crank: float, coupler: float, rocker: float, output: str = "rocker",
             theta2_home: float = np.pi / 3) -> Mechanism:
    """A planar 4-bar: ground pivots at (0,0,0) and (ground,0,0), all joint axes z.

    Links (Freudenstein's numbering): 1 ground (d), 2 crank (a), 3 coupler (b),
    4 rocker (c).  Joints: ``theta2`` ground–crank (the crank's absolute angle,
    actuated), ``phi3`` crank–coupler (θ₃ − θ₂), ``theta4`` ground–rocker (the
    rocker's absolute angle θ₄) and ``phi4`` coupler–rocker (θ₄ − θ₃).  Each link's
    x axis runs along it.

    ``output`` is the lecture's choice of output link: ``"rocker"`` (θ₄ — the
    usual function generator; the loop is cut at the coupler–rocker joint, so θ₄
    is a tree coordinate) or ``"coupler"`` (rigid-body guidance; the tree is the
    open chain ground–crank–coupler–rocker, cut at the rocker's ground pivot).
    The choice is stored as ``mechanism.output``; results are the same.
    """
    if output not in ("rocker", "coupler"):
        raise ModelError(f"output must be 'rocker' or 'coupler', got {output!r}")
    a, b, c, d = crank, coupler, rocker, ground
    m = Mechanism("four_bar", actuated=["theta2"], cut=["phi4"] if output == "rocker" else ["theta4"])
    m.add_joint("theta2", "R", "ground", "crank")
    m.add_joint("phi3", "R", "crank", "coupler", xyz=(a, 0, 0))
    m.add_joint("theta4", "R", "ground", "rocker", xyz=(d, 0, 0))
    m.add_joint("phi4", "R", "coupler", "rocker", xyz=(b, 0, 0), child_xyz=(c, 0, 0))
    m.add_point("B", "crank", (a, 0, 0))
    m.add_point("C", "rocker", (c, 0, 0))
    m.output = output
    m.output_coords = ("theta4",) if output == "rocker" else None
    # home guess: the open configuration (C left of B -> D) at theta2_home, if it assembles
    B = a * np.array([np.cos(theta2_home), np.sin(theta2_home)])
    D = np.array([d, 0.0])
    C = _circle_intersection(B, D, b, c)
    th3 = np.arctan2(*(C - B)[::-1])
    th4 = np.arctan2(*(C - D)[::-1])
    m.home = {"theta2": theta2_home, "phi3": th3 - theta2_home, "theta4": th4, "phi4": th4 - th3}
    return m


def slider_crank(crank: float, rod: float, offset: float = 0.0) -> Mechanism:
    """A slider-crank: crank ``theta`` (actuated) at the origin, rod ``phi`` (relative), slider ``s``
    along the ground's x axis on the line y = ``offset``, and the rod–slider pin ``psi``.

    Closed form (the oracle): s = r cos θ + √(l² − (r sin θ − e)²).
    """
    r, l, e = crank, rod, offset
    m = Mechanism("slider_crank", actuated=["theta"])
    m.add_joint("theta", "R", "ground", "crank")
    m.add_joint("phi", "R", "crank", "rod", xyz=(r, 0, 0))
    m.add_joint("s", "P", "ground", "slider", xyz=(0, e, 0), axis=(1, 0, 0))
    m.add_joint("psi", "R", "rod", "slider", xyz=(l, 0, 0))
    beta = np.arcsin(np.clip(e / l, -1, 1))
    m.home = {"theta": 0.0, "phi": beta, "s": r + np.sqrt(max(l * l - e * e, 0.0))}
    return m


def _rps_geometry(a, b):
    sym = is_symbolic(a, b)             # SymPy objects, seen without importing SymPy (start-up)
    if sym:
        import sympy as sp
        h = sp.sqrt(3) / 2
        cs = [(sp.S.One, sp.S.Zero), (-sp.S.Half, h), (-sp.S.Half, -h)]
    else:
        cs = [(1.0, 0.0), (-0.5, np.sqrt(3) / 2), (-0.5, -np.sqrt(3) / 2)]
    out = []
    for c, s in cs:
        R_J = np.array([[-c, 0, -s], [-s, 0, c], [0, 1, 0]], dtype=object if sym else float)   # [−r̂, ẑ, t]
        R_leg_home = np.array([[0, c, -s], [0, s, c], [1, 0, 0]], dtype=object if sym else float)  # [ẑ, r̂, t]
        out.append((c, s, R_J, R_leg_home))
    return out


def _rps_legs(m: Mechanism, a, b):
    geo = _rps_geometry(a, b)
    for i, (c, s, R_J, _) in enumerate(geo, start=1):
        # revolute at B_i = b (cos φ_i, sin φ_i, 0) about the tangent t_i; the leg is the moved x axis:
        #   leg direction = −cos θ_i r̂_i + sin θ_i ẑ,  so S_i = B_i + l_i (−cos θ_i r̂_i + sin θ_i ẑ)
        m.add_joint(f"theta{i}", "R", "ground", f"link{i}", xyz=(b * c, b * s, 0), R=R_J)
        m.add_joint(f"l{i}", "P", f"link{i}", f"leg{i}", axis=(1, 0, 0))
    return geo


#: a guess in the lecture's assembly mode at its example input l = (1.2, 1.0, 0.8) m (slide: θ ≈ (1.235, 1.348, 0.217));
#: ``solve`` without a guess starts here, so the default answer is the slide's mode
_RPS_LECTURE_HOME = {"theta1": 1.2, "theta2": 1.3, "theta3": 0.2, "l1": 1.2, "l2": 1.0, "l3": 0.8}


def three_rps(a, b) -> Mechanism:
    """The lecture's 3-RPS as a joint graph: base circumradius ``b``, platform circumradius ``a``.

    Leg i (φ_i = 0°, 120°, 240°): revolute ``theta{i}`` at B_i = b(cos φ_i, sin φ_i, 0)
    about the base circle's tangent, prismatic ``l{i}`` (actuated) along the leg,
    spherical ``s{i}`` to the platform at a(cos φ_i, sin φ_i, 0) in the platform
    frame.  So S_i = B_i + l_i(−cos θ_i r̂_i + sin θ_i ẑ): the lecture's S₁ and S₂,
    and S₃ = (−b/2 + (l₃/2) c₃, −(√3/2) b + (√3/2) l₃ c₃, l₃ s₃) (the slide prints
    S₃'s y with S₂'s signs, a typo).  The platform body's frame is the slide's:
    origin at the centroid, x toward S₁, z = (S₂ − S₁) × (S₃ − S₁) normalised.
    Bodies ``link{i}``, ``leg{i}`` (origin at S_i), ``platform``; points ``S1..S3``.
    The loop is cut at ``s2`` and ``s3`` (3 position rows each).  The home guess is
    the lecture's assembly mode near its example input (θ ≈ (1.2, 1.3, 0.2)).
    """
    m = Mechanism("3-RPS", actuated=["l1", "l2", "l3"])
    geo = _rps_legs(m, a, b)
    for i, (c, s, _, R_home) in enumerate(geo, start=1):
        m.add_joint(f"s{i}", "spherical", f"leg{i}", "platform", child_xyz=(a * c, a * s, 0), child_R=R_home)
    for i, (c, s, _, _) in enumerate(geo, start=1):
        m.add_point(f"S{i}", "platform", (a * c, a * s, 0))
    m.home = dict(_RPS_LECTURE_HOME, s1=[0.0, 0.8, 0.0])
    return m


def three_rps_ss(a, b) -> Mechanism:
    """The 3-RPS in the lecture's SS-pair form: the three RP legs (as in :func:`three_rps`) and
    the distance constraints |S_i − S_j|² = 3a² (the platform's sides a√3).

    No platform body: the platform frame ``"platform"`` is a point frame from S₁, S₂,
    S₃ (centroid, x toward S₁, z = (S₂ − S₁) × (S₃ − S₁)), the slide's convention.
    ``a``, ``b`` may be SymPy symbols (for the symbolic loop equations).
    """
    m = Mechanism("3-RPS (SS pairs)", actuated=["l1", "l2", "l3"])
    _rps_legs(m, a, b)
    for i in (1, 2, 3):
        m.add_point(f"S{i}", f"leg{i}", (0, 0, 0))
    if is_symbolic(a):
        import sympy as sp
    k = a * (sp.sqrt(3) if is_symbolic(a) else np.sqrt(3))
    for i, j in ((1, 2), (2, 3), (3, 1)):
        m.add_distance(f"S{i}", f"S{j}", k, name=f"eta{i}")
    m.add_point_frame("platform", ["S1", "S2", "S3"], x_point=0, x_sense="outward")
    m.home = dict(_RPS_LECTURE_HOME)
    return m


def _frame_with_z(d):
    """A rotation whose z column is the unit vector d."""
    d = np.asarray(d, float) / np.linalg.norm(d)
    e = np.eye(3)[int(np.argmin(np.abs(d)))]
    x = np.cross(e, d)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(d, x), d], -1)


def _six_legs(name, base_points, platform_points, home_height):
    """(B, P, home position) of a 6-leg platform: 6 base points (in W) and 6 platform points (in the
    platform frame); home at R = I, p = (0, 0, home_height), by default the base's circumradius."""
    B = np.asarray(base_points, dtype=float)
    Pp = np.asarray(platform_points, dtype=float)
    if B.shape != (6, 3) or Pp.shape != (6, 3):
        raise ModelError(f"{name} needs 6 base and 6 platform points (6, 3), got {B.shape}, {Pp.shape}")
    h = float(np.max(np.linalg.norm(B[:, :2], axis=1))) if home_height is None else float(home_height)
    return B, Pp, np.array([0.0, 0.0, h])


def stewart_gough(base_points, platform_points, home_height: float | None = None) -> Mechanism:
    """A Stewart–Gough 6-UPS platform: leg i joins base point ``base_points[i]`` (in W) to
    platform point ``platform_points[i]`` (in the platform frame).

    Leg i: universal ``u{i}`` at the base point (its joint frame's z along the home
    leg), prismatic ``l{i}`` (actuated; the leg length |S_i − B_i|), spherical
    ``s{i}`` at the platform.  The home pose is R = I, p = (0, 0, home_height)
    (default: the base's circumradius), where every other coordinate is 0; the loop
    is cut at ``s2..s6``.  Bodies ``lower{i}``, ``upper{i}``, ``platform``; points ``P{i}``.
    """
    B, Pp, home_p = _six_legs("stewart_gough", base_points, platform_points, home_height)
    m = Mechanism("stewart_gough", actuated=[f"l{i}" for i in range(1, 7)])
    home = {}
    for i in range(6):
        k = i + 1
        d = home_p + Pp[i] - B[i]
        L = float(np.linalg.norm(d))
        if L < 1e-9:
            raise ModelError(f"leg {k} has zero length at the home pose; give another home_height")
        R_U = _frame_with_z(d)
        m.add_joint(f"u{k}", "universal", "ground", f"lower{k}", xyz=B[i], R=R_U)
        m.add_joint(f"l{k}", "P", f"lower{k}", f"upper{k}", axis=(0, 0, 1))
        home[f"l{k}"] = L
    for i in range(6):
        m.add_joint(f"s{i + 1}", "spherical", f"upper{i + 1}", "platform", child_xyz=Pp[i],
                    child_R=_frame_with_z(home_p + Pp[i] - B[i]))
        m.add_point(f"P{i + 1}", "platform", Pp[i])
    m.home = home
    m.home_pose = (np.eye(3), home_p)
    return m


def _free_platform(m: Mechanism) -> None:
    """Hang body ``platform`` from the ground by a virtual free chain — prismatic ``px``, ``py``,
    ``pz`` along x, y, z and spherical ``rot`` — so that its six pose coordinates are tree coordinates
    (marked virtual: pictures leave the chain out)."""
    m.add_joint("px", "P", "ground", "cx", axis=(1, 0, 0))
    m.add_joint("py", "P", "cx", "cy", axis=(0, 1, 0))
    m.add_joint("pz", "P", "cy", "cz", axis=(0, 0, 1))
    m.add_joint("rot", "spherical", "cz", "platform")
    m.virtual_joints = {"px", "py", "pz", "rot"}


def stewart_geometry(seed: int = 3) -> tuple:
    """(base_points (6, 3), platform_points (6, 3)): a 6-6 Stewart–Gough geometry in general position —
    attachment points near the angles (0, 10, 120, 130, 240, 250)° on the unit base circle and
    (−20, 40, 100, 160, 220, 280)° on a platform circle of radius 0.6, each perturbed by 0.05 rad and
    lifted by 0.1 σ out of plane (seeded), so that no special structure lowers the count of 40 postures.

    >>> base, plat = stewart_geometry()
    >>> base.shape, plat.shape, bool(abs(np.linalg.norm(base[:, :2], axis=1) - 1).max() < 1e-12)
    ((6, 3), (6, 3), True)
    """
    rng = np.random.default_rng(seed)
    a = np.deg2rad([0, 10, 120, 130, 240, 250]) + 0.05 * rng.standard_normal(6)
    b = np.deg2rad([-20, 40, 100, 160, 220, 280]) + 0.05 * rng.standard_normal(6)
    base = np.stack([np.cos(a), np.sin(a), 0.1 * rng.standard_normal(6)], 1)
    plat = 0.6 * np.stack([np.cos(b), np.sin(b), 0.1 * rng.standard_normal(6)], 1)
    return base, plat


def stewart_gough_ss(base_points, platform_points, home_height: float | None = None) -> Mechanism:
    """The Stewart–Gough platform of :func:`stewart_gough` in the compact form: six driven distances.

    The platform hangs from the ground by a virtual free chain — prismatic ``px``, ``py``,
    ``pz`` along x, y, z and spherical ``rot`` (x-y-z angles) — so that its pose is six tree
    coordinates, and each leg is the driven distance ``l{i}`` = |P_i − B_i| (actuated)
    between the ground point ``B{i}`` (``base_points[i]``, in W) and the platform point
    ``P{i}`` (``platform_points[i]``, in the platform frame): 6 unknowns, 6 rows
    |P_i − B_i|² − l_i² = 0, against 30 unknowns and 15 rows for the joint graph.  The
    geometry conventions are :func:`stewart_gough`'s: the body ``platform`` has the same
    pose for the same leg lengths, home R = I, p = (0, 0, home_height) (default: the base's
    circumradius), where px = py = 0, pz = home_height and rot = 0.
    The spherical coordinates are singular at a middle angle of ±π/2 (a tilt of 90°, far
    outside any Stewart platform's workspace).

    >>> import numpy as np
    >>> from linkwork.loops import solve
    >>> a, b = np.deg2rad([0, 10, 120, 130, 240, 250]), np.deg2rad([-20, 40, 100, 160, 220, 280])
    >>> base = np.stack([np.cos(a), np.sin(a), 0 * a], 1)
    >>> plat = 0.6 * np.stack([np.cos(b), np.sin(b), 0 * b], 1)
    >>> m = stewart_gough_ss(base, plat)
    >>> p = np.array([0.02, -0.01, 1.05])                 # a pose (R = I) and its leg lengths
    >>> legs = {f"l{i + 1}": np.linalg.norm(p + plat[i] - base[i]) for i in range(6)}
    >>> sol = solve(m, legs)
    >>> np.round(sol.pose("platform")[1], 12) + 0.0
    array([ 0.02, -0.01,  1.05])
    """
    B, Pp, home_p = _six_legs("stewart_gough_ss", base_points, platform_points, home_height)
    m = Mechanism("stewart_gough_ss")
    _free_platform(m)
    for i in range(6):
        k = i + 1
        L = float(np.linalg.norm(home_p + Pp[i] - B[i]))
        if L < 1e-9:
            raise ModelError(f"leg {k} has zero length at the home pose; give another home_height")
        m.add_point(f"B{k}", "ground", B[i])
        m.add_point(f"P{k}", "platform", Pp[i])
        m.add_distance(f"B{k}", f"P{k}", L, name=f"l{k}", actuated=True)
    m.home.update({"pz": float(home_p[2]), "rot": np.zeros(3)})
    m.home_pose = (np.eye(3), home_p)
    return m


def planar_3rpr(base_points, platform_points, home=None) -> Mechanism:
    """A planar 3-RPR: leg i joins base point ``base_points[i]`` (x, y) to platform point
    ``platform_points[i]`` (x, y in the platform frame) by revolute ``alpha{i}``,
    prismatic ``rho{i}`` (actuated, the leg length) and revolute ``beta{i}``; all axes z.

    ``home = (x, y, φ)`` is the platform pose where alpha, beta = 0 (default: the
    base centroid, φ = 0).  The loop is cut at ``beta2``, ``beta3``.
    """
    B = np.asarray(base_points, dtype=float)
    Pp = np.asarray(platform_points, dtype=float)
    if B.shape != (3, 2) or Pp.shape != (3, 2):
        raise ModelError(f"planar_3rpr needs 3 base and 3 platform points (3, 2), got {B.shape}, {Pp.shape}")
    x0, y0, ph0 = (B[:, 0].mean(), B[:, 1].mean(), 0.0) if home is None else home
    Rh = np.array([[np.cos(ph0), -np.sin(ph0)], [np.sin(ph0), np.cos(ph0)]])
    m = Mechanism("planar_3rpr", actuated=["rho1", "rho2", "rho3"])
    hm = {}
    gam = []
    for i in range(3):
        k = i + 1
        S = np.array([x0, y0]) + Rh @ Pp[i]
        d = S - B[i]
        L = float(np.hypot(*d))
        if L < 1e-9:
            raise ModelError(f"leg {k} has zero length at the home pose; give another home")
        g = float(np.arctan2(d[1], d[0]))
        gam.append(g)
        m.add_joint(f"alpha{k}", "R", "ground", f"rlink{k}", xyz=(B[i, 0], B[i, 1], 0), R=rot_z(g))
        m.add_joint(f"rho{k}", "P", f"rlink{k}", f"leg{k}", axis=(1, 0, 0))
        hm[f"rho{k}"] = L
    for i in range(3):
        m.add_joint(f"beta{i + 1}", "R", f"leg{i + 1}", "platform", child_xyz=(Pp[i, 0], Pp[i, 1], 0),
                    child_R=rot_z(gam[i] - ph0))
        m.add_point(f"P{i + 1}", "platform", (Pp[i, 0], Pp[i, 1], 0))
    m.home = hm
    m.home_pose = (x0, y0, ph0)
    return m


def _delta_arm(m: Mechanism, k: int, base_radius: float, upper: float):
    """Arm k's actuated revolute ``theta{k}`` at base_radius r̂ about t̂; returns (r̂, t̂)."""
    ph = 2 * np.pi * (k - 1) / 3
    r = np.array([np.cos(ph), np.sin(ph), 0.0])
    t = np.array([-np.sin(ph), np.cos(ph), 0.0])
    # joint frame: x = r̂ (along the arm), z = t̂, y = z × x = −ẑ, so that +θ turns the arm downward
    R_J = np.stack([r, np.cross(t, r), t], -1)
    m.add_joint(f"theta{k}", "R", "ground", f"arm{k}", xyz=base_radius * r, R=R_J)
    return r, t


def delta_robot(base_radius: float, platform_radius: float, upper: float, lower: float,
                width: float | None = None, parallelograms: bool = True) -> Mechanism:
    """A delta robot (Clavel): three actuated arms ``theta1..theta3`` and parallelogram forearms.

    Arm i (φ_i = 0°, 120°, 240°) turns about the tangent of the base circle at
    base_radius (r̂_i); its elbow E_i is at ``upper`` along r̂_i (θ = 0: horizontal,
    positive θ downward).  Each forearm is a parallelogram of two rods of length ``lower``
    from E_i ± (width/2) t̂_i to the platform at platform_radius r̂_i ± (width/2) t̂_i.

    ``parallelograms=True`` (the default) — **the real robot**: the parallelograms keep the platform
    level, so it only translates: it hangs from the ground by the virtual prismatic chain
    ``px``, ``py``, ``pz`` (R_WP = I always) and each forearm is one distance row, its
    midline |E_i − Q_i| = lower with Q_i = p + platform_radius r̂_i (under a pure translation
    the two rods of a parallelogram give the same row).  For given θ the platform centre
    is on the three spheres |p − (E_i − platform_radius r̂_i)| = lower: two assemblies,
    platform below and above the arms.  Points ``E{i}a/b``, ``Q{i}a/b`` are the rods' ends.

    ``parallelograms=False`` — **the six-rod model**: six SS rods (distance constraints ``rod{i}a``, ``rod{i}b``) and a platform on
    the virtual free chain ``px``, ``py``, ``pz``, ``rot`` (spherical).  At the level
    assemblies it moves as the real robot (3 DOF, R = I), but six distances do not force
    R = I: for the same θ it has further assemblies in which the platform is tilted (8 in
    all for the catalogue's delta, 2 level + 6 tilted) — the rods keep their lengths while
    the parallelograms' ends are not parallel, which a delta's parallelogram joints exclude.
    """
    w = 0.25 * lower if width is None else width
    m = Mechanism("delta_robot", actuated=["theta1", "theta2", "theta3"])
    if parallelograms:
        for axis, nm, child, parent in (((1, 0, 0), "px", "cx", "ground"), ((0, 1, 0), "py", "cy", "cx"),
                                        ((0, 0, 1), "pz", "platform", "cy")):
            m.add_joint(nm, "P", parent, child, axis=axis)
        m.virtual_joints = {"px", "py", "pz"}
    else:
        _free_platform(m)
    for k in (1, 2, 3):
        r, t = _delta_arm(m, k, base_radius, upper)
        for sgn, tag in ((1, "a"), (-1, "b")):
            m.add_point(f"E{k}{tag}", f"arm{k}", (upper, 0, sgn * w / 2))
            m.add_point(f"Q{k}{tag}", "platform", platform_radius * r + sgn * w / 2 * t)
            if not parallelograms:
                m.add_distance(f"E{k}{tag}", f"Q{k}{tag}", lower, name=f"rod{k}{tag}")
        if parallelograms:
            m.add_point(f"E{k}", f"arm{k}", (upper, 0, 0))
            m.add_point(f"Q{k}", "platform", platform_radius * r)
            m.add_distance(f"E{k}", f"Q{k}", lower, name=f"forearm{k}")
    zh = -np.sqrt(max(lower ** 2 - (base_radius + upper - platform_radius) ** 2, 0.0))
    m.home = {"pz": zh} if parallelograms else {"pz": zh, "rot": np.zeros(3)}
    return m
