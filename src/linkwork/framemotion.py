"""The one result type for "the motion of a frame": pose, velocity and classical acceleration.

A frame F (a body, a named frame fixed on one, a point — a frame whose
orientation is its body's, R_BF = I —, a platform found from points) moves
with

    R_WF, p_WF                       its pose in the ground frame W
    w_WF_W, v_WF_W                   angular velocity, velocity of its origin, expressed in W
    alpha_WF_W, a_WF_W               angular and classical acceleration of its origin, in W

and the same vectors expressed in F are ``x_F = R_WFᵀ x_W`` (the ``*_F``
properties).  ``.R``, ``.p``, ``.v``, ``.a``, ``.w``, ``.alpha`` are short
aliases; ``.v``/``.a``/``.w``/``.alpha`` are expressed in ``expressed_in``
(``"world"`` unless the producer was asked for another frame, then in that
frame, whose orientation is ``R_WE``).

A frame fixed on body B at (R_BF, p_BF) moves as a rigid transport of B:

    R_WF = R_WB R_BF           p_WF = p_WB + R_WB p_BF                             (F1)
    w_WF = w_WB                v_WF = v_WB + w_WB × p_BF                            (F2)
    alpha_WF = alpha_WB        a_WF = a_WB + alpha_WB × p_BF + w_WB × (w_WB × p_BF)  (F3)

>>> import numpy as np
>>> fm = fixed_frame_motion(np.eye(3), np.zeros(3), np.eye(3), np.array([1.0, 0, 0]),
...                         w_WB_B=np.array([0, 0, 2.0]), v_WB_B=np.zeros(3))
>>> fm.p.tolist(), fm.v.tolist()
([1.0, 0.0, 0.0], [0.0, 2.0, 0.0])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .so3 import cross, matvec, skew, transpose

__all__ = ["FrameMotion", "fixed_frame_motion", "transport"]


def transport(R_BP, p_PB_P, w, v, alpha, a):
    """Rigid transport of a frame P's motion (expressed in P) to a frame B fixed in it at p_PB_P:  (F2, F3)

        w_B = R_BP w_P              v_B = R_BP (v_P + w_P × p)
        alpha_B = R_BP alpha_P      a_B = R_BP (a_P + alpha_P × p + w_P × (w_P × p))

    Missing levels are ``None`` (velocities without accelerations, or neither).

    >>> w, v, al, a = transport(np.eye(3), np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), np.zeros(3), None, None)
    >>> v.tolist(), al
    ([0.0, 1.0, 0.0], None)
    """
    out_w = out_v = out_alpha = out_a = None
    if w is not None:
        out_w = matvec(R_BP, w)
        wxp = cross(w, p_PB_P)
        out_v = matvec(R_BP, v + wxp)
        if alpha is not None:
            out_alpha = matvec(R_BP, alpha)
            out_a = matvec(R_BP, a + cross(alpha, p_PB_P) + cross(w, wxp))
    return out_w, out_v, out_alpha, out_a


_LEVELS = ("w", "v", "alpha", "a")


@dataclass(frozen=True, eq=False)
class FrameMotion:
    """Pose and motion of a frame F, batched over ``...``: R_WF (..., 3, 3), vectors (..., 3).

    Vectors are held both expressed in W (``w_WF_W`` …) and in F (``w_WF_F`` …).  A producer gives
    the set it computes natively (the recursion: in F; a platform from points: in W) and the other
    is derived once, x_W = R_WF x_F (so a symbolic result is never rotated there and back).
    Velocity fields are ``None`` when no rates were given, accelerations when no accelerations.
    See the module docstring for the formulas and aliases.
    """

    R_WF: np.ndarray
    p_WF: np.ndarray
    w_WF_W: np.ndarray | None = None
    v_WF_W: np.ndarray | None = None
    alpha_WF_W: np.ndarray | None = None
    a_WF_W: np.ndarray | None = None
    name: str = ""
    expressed_in: str = "world"
    R_WE: np.ndarray | None = None
    w_WF_F: np.ndarray | None = None
    v_WF_F: np.ndarray | None = None
    alpha_WF_F: np.ndarray | None = None
    a_WF_F: np.ndarray | None = None

    def __post_init__(self):
        for x in _LEVELS:
            in_W, in_F = getattr(self, f"{x}_WF_W"), getattr(self, f"{x}_WF_F")
            if in_W is None and in_F is not None:
                object.__setattr__(self, f"{x}_WF_W", matvec(self.R_WF, in_F))
            elif in_F is None and in_W is not None:
                object.__setattr__(self, f"{x}_WF_F", matvec(transpose(self.R_WF), in_W))

    @classmethod
    def in_frame(cls, R_WF, p_WF, w_WF_F=None, v_WF_F=None, alpha_WF_F=None, a_WF_F=None, **kw) -> "FrameMotion":
        """A FrameMotion from vectors expressed in F itself (the W set is derived)."""
        return cls(R_WF, p_WF, w_WF_F=w_WF_F, v_WF_F=v_WF_F, alpha_WF_F=alpha_WF_F, a_WF_F=a_WF_F, **kw)

    # ------------------------------------------------------------- aliases
    def _expressed(self, x):
        return x if self.R_WE is None or x is None else matvec(transpose(self.R_WE), x)

    @property
    def R(self):
        """R_WF."""
        return self.R_WF

    @property
    def p(self):
        """p_WF, the origin's position in W."""
        return self.p_WF

    @property
    def w(self):
        """Angular velocity, expressed in ``expressed_in``."""
        return self._expressed(self.w_WF_W)

    @property
    def v(self):
        """Velocity of the origin, expressed in ``expressed_in``."""
        return self._expressed(self.v_WF_W)

    @property
    def alpha(self):
        """Angular acceleration, expressed in ``expressed_in``."""
        return self._expressed(self.alpha_WF_W)

    @property
    def a(self):
        """Classical acceleration of the origin, expressed in ``expressed_in``."""
        return self._expressed(self.a_WF_W)

    # ------------------------------------------- the names of linkwork.platform.PointFrame (aliases)
    @property
    def w_space(self):
        """w_WF_W (PointFrame's name: ω in the space frame, vee(Ṙ Rᵀ))."""
        return self.w_WF_W

    @property
    def w_body(self):
        """w_WF_F (PointFrame's name: ω in the body frame, vee(Rᵀ Ṙ))."""
        return self.w_WF_F

    @property
    def alpha_space(self):
        """alpha_WF_W (PointFrame's name)."""
        return self.alpha_WF_W

    @property
    def alpha_body(self):
        """alpha_WF_F (PointFrame's name)."""
        return self.alpha_WF_F

    @property
    def pd(self):
        """v_WF_W = ṗ_WF (PointFrame's name)."""
        return self.v_WF_W

    @property
    def pdd(self):
        """a_WF_W = p̈_WF (PointFrame's name)."""
        return self.a_WF_W

    @property
    def Rd(self):
        """Ṙ_WF = [w_WF_W]× R_WF (PointFrame's name)."""
        return None if self.w_WF_W is None else skew(self.w_WF_W) @ self.R_WF

    @property
    def Rdd(self):
        """R̈_WF = ([alpha_WF_W]× + [w_WF_W]×²) R_WF (PointFrame's name)."""
        if self.alpha_WF_W is None:
            return None
        S = skew(self.w_WF_W)
        return (skew(self.alpha_WF_W) + S @ S) @ self.R_WF

    @property
    def T_WF(self) -> np.ndarray:
        """Homogeneous transform (..., 4, 4)."""
        from .se3 import make_T

        return make_T(self.R_WF, self.p_WF)

    @property
    def batch_shape(self) -> tuple:
        """The leading (batch) dimensions ``...``."""
        return self.p_WF.shape[:-1]


def fixed_frame_motion(R_WB, p_WB, R_BF, p_BF, w_WB_B=None, v_WB_B=None, alpha_WB_B=None, a_WB_B=None,
                       name: str = "") -> FrameMotion:
    """The motion of a frame fixed on a body at (R_BF, p_BF), from the body's state (vectors in B).  (F1)–(F3)

    >>> fm = fixed_frame_motion(np.eye(3), np.zeros(3), np.eye(3), np.array([0.0, 1, 0]),
    ...                         np.array([0, 0, 1.0]), np.zeros(3), np.zeros(3), np.zeros(3))
    >>> fm.a_WF_W.round(12).tolist()          # centripetal, toward the axis
    [0.0, -1.0, 0.0]
    """
    R_WF = R_WB @ R_BF
    p_WF = p_WB + matvec(R_WB, p_BF)
    w, v, al, a = transport(transpose(R_BF), p_BF, w_WB_B, v_WB_B, alpha_WB_B, a_WB_B)   # in F
    return FrameMotion.in_frame(R_WF, p_WF, w, v, al, a, name=name)
