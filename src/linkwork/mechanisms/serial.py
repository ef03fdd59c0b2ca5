"""Serial arms: the lecture's planar 3R and common industrial robots.

The industrial arms are built with :func:`linkwork.from_dh` from published
Denavit–Hartenberg tables; each function returns a fresh, numeric model whose
bodies ``link1 … linkn`` carry the DH frames 1 … n (``tool`` is a fixed tool or
flange frame where the source defines one) and whose joint coordinates are
named ``q1 … qn``.  Lengths are in metres, angles in radians.

Standard DH (Corke's ``DHRobot``):  T_(i-1)i = Rz(θᵢ) · Tz(dᵢ) · Tx(aᵢ) · Rx(αᵢ)
Modified DH (Craig, Franka):        T_(i-1)i = Rx(αᵢ₋₁) · Tx(aᵢ₋₁) · Rz(θᵢ) · Tz(dᵢ)
with θᵢ = qᵢ (+ offset) for a revolute row and dᵢ = qᵢ (+ d) for a prismatic one.
"""

from __future__ import annotations

from math import pi

import numpy as np

from ..dh import from_dh
from ..model import Model, ModelBuilder

__all__ = ["planar_3r", "puma560", "stanford_arm", "scara", "ur5", "panda"]

_DEG = pi / 180
_INCH = 0.0254


def planar_3r(l1=None, l2=None, l3=None) -> Model:
    """The lecture's planar 3R arm: three parallel z axes, links of length l1, l2, l3.

    Frame 1 turns by θ₁ about the ground's z at the origin, frame 2 sits at
    (l1, 0, 0) in frame 1, frame 3 at (l2, 0, 0) in frame 2, and the tool frame at
    (l3, 0, 0) in frame 3 (bodies ``link1``, ``link2``, ``link3``, ``tool``;
    coordinates ``theta1..theta3``).  Lengths left out are SymPy symbols
    ``l1, l2, l3``, which gives the slides' closed forms.

    >>> planar_3r().p_PJ[2].tolist()
    [l1, 0, 0]
    """
    if any(v is None for v in (l1, l2, l3)):
        import sympy as sp                  # symbolic lengths only: SymPy is imported when used (start-up)
    L = [sp.Symbol(f"l{k}", positive=True) if v is None else v for k, v in enumerate((l1, l2, l3), start=1)]
    b = ModelBuilder()
    b.add_body("link1", "ground", "R", q_name="theta1")
    b.add_body("link2", "link1", "R", q_name="theta2", xyz=(L[0], 0, 0))
    b.add_body("link3", "link2", "R", q_name="theta3", xyz=(L[1], 0, 0))
    b.add_body("tool", "link3", "fixed", xyz=(L[2], 0, 0))
    return b.build()


def puma560() -> Model:
    """Unimation PUMA 560, standard DH, as the earlier version of Corke's ``models.DH.Puma560``.

    Source: Peter Corke, Robotics Toolbox for Python,
    ``roboticstoolbox/models/DH/Puma560.py`` as first released (kinematic data of
    Corke & Armstrong-Hélouvry, ICRA 1994; joint limits of Wang & Chen 1991).  The
    shoulder height d₁ = 0.672 m (mounting surface to shoulder axis) is part of
    row 1, as in that file (the MATLAB toolbox's ``mdl_puma560`` has d₁ = 0).
    The file's later versions write d₁ = 26.45 in = 0.67183 m (0.672 is that value
    rounded: poses differ by 1.7e-4 m in z) and narrow three limits (q2 ±110°,
    q3 ±135°, q4 ±266°); a, d₃, d₄ and α are unchanged.  For the later table,
    ``from_dh`` with those rows.

    =====  ========  =======  ======  =====  ===============
    joint  name      d        a       α      qlim (deg)
    =====  ========  =======  ======  =====  ===============
    q1     waist     0.672    0       π/2    −160 … 160
    q2     shoulder  0        0.4318  0      −45 … 225
    q3     elbow     0.15005  0.0203  −π/2   −225 … 45
    q4     wrist 1   0.4318   0       π/2    −110 … 170
    q5     wrist 2   0        0       −π/2   −100 … 100
    q6     wrist 3   0        0       0      −266 … 266
    =====  ========  =======  ======  =====  ===============

    Bodies ``link1 … link6``; no tool.  At the zero pose ``qz`` the wrist
    frame has R = I and p = (a₂ + a₃, −d₃, d₁ + d₄): the value Corke's wiki
    prints for ``p560.fkine(qz)``, (0.4521, −0.15, 0.4318), raised by d₁.

    >>> import numpy as np, linkwork as lw
    >>> m = puma560()
    >>> m.nq, m.names[-1]
    (6, 'link6')
    >>> kin = lw.kinematics(m, np.zeros(6))
    >>> np.round(kin.p_WB[-1], 5) + 0.0
    array([ 0.4521 , -0.15005,  1.1038 ])
    >>> np.allclose(kin.R_WB[-1], np.eye(3))
    True
    """
    rows = [
        dict(d=0.672, a=0.0, alpha=pi / 2, qlim=(-160 * _DEG, 160 * _DEG)),
        dict(d=0.0, a=0.4318, alpha=0.0, qlim=(-45 * _DEG, 225 * _DEG)),
        dict(d=0.15005, a=0.0203, alpha=-pi / 2, qlim=(-225 * _DEG, 45 * _DEG)),
        dict(d=0.4318, a=0.0, alpha=pi / 2, qlim=(-110 * _DEG, 170 * _DEG)),
        dict(d=0.0, a=0.0, alpha=-pi / 2, qlim=(-100 * _DEG, 100 * _DEG)),
        dict(d=0.0, a=0.0, alpha=0.0, qlim=(-266 * _DEG, 266 * _DEG)),
    ]
    return from_dh(rows, "standard")


def stanford_arm() -> Model:
    """The Stanford arm (Scheinman), standard DH, as Corke's ``models.DH.Stanford``; RRPRRR.

    Source: Peter Corke, Robotics Toolbox for Python,
    ``roboticstoolbox/models/DH/Stanford.py`` (kinematics from Stanford AIM-177,
    Fig. 2.3).  Joint 3 is prismatic: its row has θ₃ = −π/2 and d₃ = q3.

    =====  ========  ====  =====  ======  =====  ========================
    joint  name      type  d      a       α      qlim
    =====  ========  ====  =====  ======  =====  ========================
    q1     waist     R     0.412  0       −π/2   ±170°
    q2     shoulder  R     0.154  0       π/2    ±170°
    q3     boom      P     q3     0.0203  0      12 … 50 in, θ₃ = −π/2
    q4     wrist 1   R     0      0       −π/2   ±170°
    q5     wrist 2   R     0      0       π/2    ±90°
    q6     wrist 3   R     0      0       0      ±170°
    =====  ========  ====  =====  ======  =====  ========================

    At q = 0 (worked by hand from the table): frame 2 is the ground's
    orientation at (0, d₂, d₁), Rz(−π/2)·Tx(a₃) of row 3 gives the wrist
    (0, d₂ − a₃, d₁) = (0, 0.1337, 0.412), and q3 extends it along the ground's z.

    >>> import numpy as np, linkwork as lw
    >>> m = stanford_arm()
    >>> m.nq, m.joint_type[3]
    (6, 'P')
    >>> np.round(lw.kinematics(m, [0, 0, 0.5, 0, 0, 0]).p_WB[-1], 6) + 0.0
    array([0.    , 0.1337, 0.912 ])
    """
    rows = [
        dict(d=0.412, a=0.0, alpha=-pi / 2, qlim=(-170 * _DEG, 170 * _DEG)),
        dict(d=0.154, a=0.0, alpha=pi / 2, qlim=(-170 * _DEG, 170 * _DEG)),
        dict(type="P", theta=-pi / 2, a=0.0203, alpha=0.0, qlim=(12 * _INCH, (12 + 38) * _INCH)),
        dict(d=0.0, a=0.0, alpha=-pi / 2, qlim=(-170 * _DEG, 170 * _DEG)),
        dict(d=0.0, a=0.0, alpha=pi / 2, qlim=(-90 * _DEG, 90 * _DEG)),
        dict(d=0.0, a=0.0, alpha=0.0, qlim=(-170 * _DEG, 170 * _DEG)),
    ]
    return from_dh(rows, "standard")


def scara() -> Model:
    """A SCARA: the Adept Cobra 600, standard DH, as Corke's ``models.DH.Cobra600``; RRPR.

    Source: Peter Corke, Robotics Toolbox for Python,
    ``roboticstoolbox/models/DH/Cobra600.py``.

    =====  ==========  ====  =====  =====  ===  ============
    joint  name        type  d      a      α    qlim
    =====  ==========  ====  =====  =====  ===  ============
    q1     shoulder    R     0.387  0.325  0    ±50°
    q2     elbow       R     0      0.275  π    ±88°
    q3     quill       P     q3     0      0    0 … 0.210 m
    q4     wrist roll  R     0      0      0    none
    =====  ==========  ====  =====  =====  ===  ============

    Row 2's twist α = π turns z downward, so the quill q3 lowers the tool:
    at q = 0 the end frame is at (a₁ + a₂, 0, d₁) = (0.6, 0, 0.387) with
    R = diag(1, −1, −1) (worked by hand from the table).

    >>> import numpy as np, linkwork as lw
    >>> m = scara()
    >>> m.nq, m.joint_type[1:]
    (4, ('R', 'R', 'P', 'R'))
    >>> np.round(lw.kinematics(m, [0, 0, 0.1, 0]).p_WB[-1], 12) + 0.0
    array([0.6  , 0.   , 0.287])
    """
    rows = [
        dict(d=0.387, a=0.325, alpha=0.0, qlim=(-50 * _DEG, 50 * _DEG)),
        dict(d=0.0, a=0.275, alpha=pi, qlim=(-88 * _DEG, 88 * _DEG)),
        dict(type="P", theta=0.0, a=0.0, alpha=0.0, qlim=(0.0, 0.210)),
        dict(d=0.0, a=0.0, alpha=0.0),
    ]
    return from_dh(rows, "standard")


def ur5() -> Model:
    """Universal Robots UR5 (CB3), standard DH as Universal Robots publishes it.

    Source: Universal Robots, "Parameters for calculations of kinematics and
    dynamics" (UR support article; also table "UR5 serie 3" of the CB3 manual).
    Corke's ``models.DH.UR5`` has the same table except d₁ = 0.089459, a typo
    for UR's 0.089159.  UR's "a" is Wikipedia's "r".  No joint limits are set.

    =====  ==========  ========  ========  =====
    joint  name        d         a         α
    =====  ==========  ========  ========  =====
    q1     base        0.089159  0         π/2
    q2     shoulder    0         −0.425    0
    q3     elbow       0         −0.39225  0
    q4     wrist 1     0.10915   0         π/2
    q5     wrist 2     0.09465   0         −π/2
    q6     wrist 3     0.0823    0         0
    =====  ==========  ========  ========  =====

    At q = 0 (worked by hand from the table) the flange frame 6 is at
    (a₂ + a₃, −d₄ − d₆, d₁ − d₅) with x₆ = x₀, y₆ = z₀, z₆ = −y₀.

    >>> import numpy as np, linkwork as lw
    >>> kin = lw.kinematics(ur5(), np.zeros(6))
    >>> np.round(kin.p_WB[-1], 6) + 0.0
    array([-0.81725 , -0.19145 , -0.005491])
    >>> np.round(kin.R_WB[-1], 12) + 0.0
    array([[ 1.,  0.,  0.],
           [ 0.,  0., -1.],
           [ 0.,  1.,  0.]])
    """
    d = (0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823)
    a = (0.0, -0.425, -0.39225, 0.0, 0.0, 0.0)
    alpha = (pi / 2, 0.0, 0.0, pi / 2, -pi / 2, 0.0)
    return from_dh([dict(d=d[k], a=a[k], alpha=alpha[k]) for k in range(6)], "standard")


def panda() -> Model:
    """Franka Emika Panda, MODIFIED (Craig) DH as Franka documents it, with the flange as ``tool``.

    Source: Franka Control Interface documentation, "Control parameters
    specifications" → "Denavit–Hartenberg parameters" and the joint-limit
    table (frankaemika/docs, ``control_parameters.rst``, ``dh-parameters.csv``,
    ``control-parameters-joint-panda.csv``).  Rows give (aᵢ₋₁, dᵢ, αᵢ₋₁):

    =====  ========  =======  =====  ===================
    joint  a (m)     d (m)    α      qlim (rad)
    =====  ========  =======  =====  ===================
    q1     0         0.333    0      −2.8973 … 2.8973
    q2     0         0        −π/2   −1.7628 … 1.7628
    q3     0         0.316    π/2    −2.8973 … 2.8973
    q4     0.0825    0        π/2    −3.0718 … −0.0698
    q5     −0.0825   0.384    −π/2   −2.8973 … 2.8973
    q6     0         0        π/2    −0.0175 … 3.7525
    q7     0.088     0        π/2    −2.8973 … 2.8973
    =====  ========  =======  =====  ===================

    The fixed body ``tool`` is Franka's flange frame, Tz(0.107) from frame 7.
    (Corke's ``models.DH.Panda`` folds the 0.107 into d₇ and adds a hand
    offset; here frame 7 stays where Franka puts it.)  At q = 0 the flange is
    at (0.088, 0, 0.926) with R = diag(1, −1, −1), the value quoted in
    robotics-toolbox-matlab issue #125 from Franka's table.

    >>> import numpy as np, linkwork as lw
    >>> m = panda()
    >>> m.nq, m.names[-1]
    (7, 'tool')
    >>> kin = lw.kinematics(m, np.zeros(7))
    >>> np.round(kin.p_WB[-1], 12) + 0.0
    array([0.088, 0.   , 0.926])
    >>> np.round(np.diag(kin.R_WB[-1]), 12) + 0.0
    array([ 1., -1., -1.])
    """
    a = (0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088)
    d = (0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0)
    alpha = (0.0, -pi / 2, pi / 2, pi / 2, -pi / 2, pi / 2, pi / 2)
    qlim = ((-2.8973, 2.8973), (-1.7628, 1.7628), (-2.8973, 2.8973), (-3.0718, -0.0698),
            (-2.8973, 2.8973), (-0.0175, 3.7525), (-2.8973, 2.8973))
    tool = np.eye(4)
    tool[2, 3] = 0.107
    rows = [dict(a=a[k], d=d[k], alpha=alpha[k], qlim=qlim[k]) for k in range(7)]
    return from_dh(rows, "modified", tool=tool)
