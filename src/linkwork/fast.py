"""The outward recursion fused and compiled: poses, velocities, classical accelerations, Jacobians.

:func:`fast_kinematics` returns exactly what :func:`linkwork.kinematics` returns
— the same :class:`~linkwork.kinematics.Kinematics`, same shapes, same
C-contiguous layout, values equal to rounding (~1e-15) — for numeric models and
real inputs, but as one compiled (Numba) pass over the configurations instead of
one NumPy call per body and formula:

* the formulas are kinematics.py's, line for line — the joint step, the rigid
  transport ``_transport``, the joint terms, the post placement, the pose
  composition; each stage of ``_kernel_py`` quotes the line it mirrors, and
  ``tests/test_fast.py`` proves the two equal on random trees and real robots;
* one configuration at a time, every intermediate a register scalar, the
  parent's state read back from the result rows just written (in L1): no
  temporary the size of the batch, so the memory is the result plus
  O(threads · chunk · nq) for input copies, whatever the batch size;
* R_PM = R_PJ · rot(z, q) is evaluated as A + cos q · (R_PJ − A) + sin q · R_PJ [z]×
  with A = R_PJ z zᵀ precomputed per model (Rodrigues' formula distributed over
  R_PJ), and sin/cos come from an inlined Cephes ``_sincos`` (≤ 1 ulp from libm);
* the batch is split into chunks run on ``threads`` threads (the kernel releases
  the GIL); every configuration is computed by the same code whatever the
  split, so results do not depend on ``threads`` or ``chunk``.

(A structure-of-arrays variant — SIMD across blocks of configurations — was
measured too: its compute is faster, but writing results in this layout, or
in a batch-innermost one with 24 · n_bodies output streams, made it slower at
10⁵–10⁶ configurations; see docs/performance.md.)

Numba is optional for ``import linkwork``; calling these functions without it
raises ImportError (no silent fallback to the ~30× slower reference path).

>>> import numpy as np, linkwork as lw
>>> from linkwork.fast import fast_kinematics
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> kin = fast_kinematics(m, [0.0, np.pi / 2, 0.0], [1.0, 0.0, 0.0])
>>> np.round(kin.p_WB[-1], 12) + 0.0          # the tool frame, as lw.kinematics gives it
array([1., 2., 0.])
>>> np.round(kin.v_WB_W[-1], 12) + 0.0
array([-2.,  1.,  0.])
"""

from __future__ import annotations

import math
import os
import threading
import weakref
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import backend as bk
from .errors import InputError
from .jacobians import _frame_arg, _target
from .kinematics import Kinematics, joint_vector
from .model import Model

__all__ = ["fast_kinematics", "fast_jacobian", "default_threads", "CHUNK"]

#: thread tasks are multiples of this many configurations (cache-line friendly splits)
_B = 32
#: default number of configurations per thread task (bounds the working memory)
CHUNK = 16384
#: below this many configurations everything runs in the calling thread
_PARALLEL_MIN = 4096
#: |q| beyond which a revolute angle is reduced by libm instead of _sincos
_SINCOS_BIG = 1.0e8

_JT_CODE = {"fixed": 0, "R": 1, "P": 2}


# --------------------------------------------------------------------------- sin, cos
# Cephes' sin/cos (Moshier): reduce by n = round(x · 2/π) with π/2 split in three
# parts (exact products for |n| < 2²⁹), then minimax polynomials on [−π/4, π/4].
_PIO2_1 = 2 * 7.85398125648498535156e-1
_PIO2_2 = 2 * 3.77489470793079817668e-8
_PIO2_3 = 2 * 2.69515142907905952645e-15
_TWO_OVER_PI = 0.63661977236758134308
_S1, _S2, _S3, _S4, _S5, _S6 = (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
                                -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1)
_C1, _C2, _C3, _C4, _C5, _C6 = (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
                                2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2)


def _sincos_py(x):
    """(sin x, cos x) without branches (so that a loop of it vectorizes); |x| < 1e8.

    With n = round(x · 2/π) and r = x − n π/2 (|r| ≤ π/4), (sin x, cos x) is
    (S, C), (C, −S), (−S, −C) or (−C, S) for n mod 4 = 0, 1, 2, 3, where
    S = sin r and C = cos r are Cephes' polynomials.
    """
    n = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    zz = r * r
    s = r + r * zz * (((((_S1 * zz + _S2) * zz + _S3) * zz + _S4) * zz + _S5) * zz + _S6)
    c = 1.0 - 0.5 * zz + zz * zz * (((((_C1 * zz + _C2) * zz + _C3) * zz + _C4) * zz + _C5) * zz + _C6)
    quadrant = np.int64(n) & 3
    swap = quadrant & 1
    sv = c if swap else s
    cv = s if swap else c
    sn = -sv if quadrant & 2 else sv
    cs = -cv if (quadrant + 1) & 2 else cv
    return sn, cs


def _sincos_array_py(x, s, c):
    """s[t], c[t] = sin x[t], cos x[t] for a 1-D array (libm beyond |x| ≥ 1e8); the tests' handle on _sincos."""
    for t in range(x.shape[0]):
        s[t], c[t] = _sincos_nb(x[t])
    for t in range(x.shape[0]):
        if abs(x[t]) >= _SINCOS_BIG:
            s[t] = math.sin(x[t])
            c[t] = math.cos(x[t])


# --------------------------------------------------------------------------- the kernel
# One configuration k at a time, bodies in order, every quantity a local scalar; the
# parent's state is read back from the result arrays (just written, so in L1).
# Model constants (see _constants): I[i] = (parent, joint code 0 fixed/1 R/2 P, q column, has_post),
#   C[i] = z(0:3) u=R_PJ z(3:6) R_PJ(6:15) p_PJ(15:18) R_MB(18:27) p_MB(27:30)
#          A=R_PJ z zᵀ(30:39) R_PJ−A(39:48) R_PJ[z]×(48:57)      (matrices row-major)

def _kernel_py(I, C, q, qd, qdd, do_vel, do_acc, g_body, g_r, g_local, anc, n_anc,
               R, p, w, v, al, a, J, start, stop):
    nbod = I.shape[0]
    n_g = g_body.shape[0]
    chk = 0.0                                 # stays 0 unless some q, q̇, q̈ read is NaN or ±inf
    for k in range(start, stop):
        kq = k - start                        # q's row 0 is configuration `start`
        # ---- the ground: R_WB = I, all else 0
        for r in range(3):
            for c in range(3):
                R[k, 0, r, c] = 1.0 if r == c else 0.0
            p[k, 0, r] = 0.0
            if do_vel:
                w[k, 0, r] = 0.0
                v[k, 0, r] = 0.0
            if do_acc:
                al[k, 0, r] = 0.0
                a[k, 0, r] = 0.0
        for i in range(1, nbod):
            P = I[i, 0]
            jt = I[i, 1]
            j = I[i, 2]
            z0, z1, z2 = C[i, 0], C[i, 1], C[i, 2]
            # ---- joint step P -> M (kinematics.py, "joint step P -> M"):
            #   R joint:  R_PM = R_PJ[i] @ rot_axis(z, q[..., k]);  p_PM = p_PJ[i]
            #   with rot_axis = c I + s [z]× + (1 − c) z zᵀ (so3.rot_axis), distributed:
            #             R_PM = A + c (R_PJ − A) + s R_PJ [z]×,   A = R_PJ z zᵀ   (model constants)
            #   P joint:  R_PM = R_PJ[i];  p_PM = p_PJ[i] + matvec(R_PJ[i], z) * q[..., k]
            #   fixed:    R_PM = R_PJ[i];  p_PM = p_PJ[i]
            x0, x1, x2 = C[i, 15], C[i, 16], C[i, 17]
            if jt == 1:
                th = q[kq, j]
                chk += th * 0.0
                if abs(th) < _SINCOS_BIG:
                    sn, cs = _sincos_nb(th)
                else:
                    sn, cs = math.sin(th), math.cos(th)
                m00 = C[i, 30] + cs * C[i, 39] + sn * C[i, 48]
                m01 = C[i, 31] + cs * C[i, 40] + sn * C[i, 49]
                m02 = C[i, 32] + cs * C[i, 41] + sn * C[i, 50]
                m10 = C[i, 33] + cs * C[i, 42] + sn * C[i, 51]
                m11 = C[i, 34] + cs * C[i, 43] + sn * C[i, 52]
                m12 = C[i, 35] + cs * C[i, 44] + sn * C[i, 53]
                m20 = C[i, 36] + cs * C[i, 45] + sn * C[i, 54]
                m21 = C[i, 37] + cs * C[i, 46] + sn * C[i, 55]
                m22 = C[i, 38] + cs * C[i, 47] + sn * C[i, 56]
            else:
                m00, m01, m02 = C[i, 6], C[i, 7], C[i, 8]
                m10, m11, m12 = C[i, 9], C[i, 10], C[i, 11]
                m20, m21, m22 = C[i, 12], C[i, 13], C[i, 14]
                if jt == 2:
                    d = q[kq, j]
                    chk += d * 0.0
                    x0 += C[i, 3] * d
                    x1 += C[i, 4] * d
                    x2 += C[i, 5] * d
            w0 = w1 = w2 = v0 = v1 = v2 = l0 = l1 = l2 = a0 = a1 = a2 = 0.0
            if do_vel:
                # ---- _transport(R_MP = R_PMᵀ, p_PM, w_P, v_P, alpha_P, a_P):
                #   w = R_MP w_P;  wxp = w_P × p_PM;  v = R_MP (v_P + wxp)
                pw0, pw1, pw2 = w[k, P, 0], w[k, P, 1], w[k, P, 2]
                w0 = m00 * pw0 + m10 * pw1 + m20 * pw2
                w1 = m01 * pw0 + m11 * pw1 + m21 * pw2
                w2 = m02 * pw0 + m12 * pw1 + m22 * pw2
                c0 = pw1 * x2 - pw2 * x1
                c1 = pw2 * x0 - pw0 * x2
                c2 = pw0 * x1 - pw1 * x0
                u0 = v[k, P, 0] + c0
                u1 = v[k, P, 1] + c1
                u2 = v[k, P, 2] + c2
                v0 = m00 * u0 + m10 * u1 + m20 * u2
                v1 = m01 * u0 + m11 * u1 + m21 * u2
                v2 = m02 * u0 + m12 * u1 + m22 * u2
                if do_acc:
                    #   alpha = R_MP alpha_P;  a = R_MP (a_P + alpha_P × p_PM + w_P × wxp)
                    pa0, pa1, pa2 = al[k, P, 0], al[k, P, 1], al[k, P, 2]
                    l0 = m00 * pa0 + m10 * pa1 + m20 * pa2
                    l1 = m01 * pa0 + m11 * pa1 + m21 * pa2
                    l2 = m02 * pa0 + m12 * pa1 + m22 * pa2
                    e0 = a[k, P, 0] + (pa1 * x2 - pa2 * x1) + (pw1 * c2 - pw2 * c1)
                    e1 = a[k, P, 1] + (pa2 * x0 - pa0 * x2) + (pw2 * c0 - pw0 * c2)
                    e2 = a[k, P, 2] + (pa0 * x1 - pa1 * x0) + (pw0 * c1 - pw1 * c0)
                    a0 = m00 * e0 + m10 * e1 + m20 * e2
                    a1 = m01 * e0 + m11 * e1 + m21 * e2
                    a2 = m02 * e0 + m12 * e1 + m22 * e2
                # ---- joint terms (kinematics.py): zqd = z q̇
                if jt == 1:
                    #   R: al = al + cross(w, zqd) + z q̈  (w still R_MP w_P);  w = w + zqd
                    qv = qd[kq, j]
                    chk += qv * 0.0
                    y0, y1, y2 = z0 * qv, z1 * qv, z2 * qv
                    if do_acc:
                        qa = qdd[kq, j]
                        chk += qa * 0.0
                        l0 = l0 + (w1 * y2 - w2 * y1) + z0 * qa
                        l1 = l1 + (w2 * y0 - w0 * y2) + z1 * qa
                        l2 = l2 + (w0 * y1 - w1 * y0) + z2 * qa
                    w0 += y0
                    w1 += y1
                    w2 += y2
                elif jt == 2:
                    #   P: v = v + zqd;  a = a + 2 cross(w, zqd) + z q̈
                    qv = qd[kq, j]
                    chk += qv * 0.0
                    y0, y1, y2 = z0 * qv, z1 * qv, z2 * qv
                    v0 += y0
                    v1 += y1
                    v2 += y2
                    if do_acc:
                        qa = qdd[kq, j]
                        chk += qa * 0.0
                        a0 = a0 + 2 * (w1 * y2 - w2 * y1) + z0 * qa
                        a1 = a1 + 2 * (w2 * y0 - w0 * y2) + z1 * qa
                        a2 = a2 + 2 * (w0 * y1 - w1 * y0) + z2 * qa
            if I[i, 3]:
                # ---- constant post placement M -> B (kinematics.py, "post placement"):
                #   R_PB = R_PM @ R_MB[i];  p_PB = p_PM + matvec(R_PM, p_MB[i])
                #   w, v, al, a = _transport(R_MB[i]ᵀ, p_MB[i], w, v, al, a)
                b00, b01, b02 = C[i, 18], C[i, 19], C[i, 20]
                b10, b11, b12 = C[i, 21], C[i, 22], C[i, 23]
                b20, b21, b22 = C[i, 24], C[i, 25], C[i, 26]
                s0, s1, s2 = C[i, 27], C[i, 28], C[i, 29]
                x0 = x0 + (m00 * s0 + m01 * s1 + m02 * s2)
                x1 = x1 + (m10 * s0 + m11 * s1 + m12 * s2)
                x2 = x2 + (m20 * s0 + m21 * s1 + m22 * s2)
                n00 = m00 * b00 + m01 * b10 + m02 * b20
                n01 = m00 * b01 + m01 * b11 + m02 * b21
                n02 = m00 * b02 + m01 * b12 + m02 * b22
                n10 = m10 * b00 + m11 * b10 + m12 * b20
                n11 = m10 * b01 + m11 * b11 + m12 * b21
                n12 = m10 * b02 + m11 * b12 + m12 * b22
                n20 = m20 * b00 + m21 * b10 + m22 * b20
                n21 = m20 * b01 + m21 * b11 + m22 * b21
                n22 = m20 * b02 + m21 * b12 + m22 * b22
                m00, m01, m02, m10, m11, m12, m20, m21, m22 = n00, n01, n02, n10, n11, n12, n20, n21, n22
                if do_vel:
                    pw0, pw1, pw2 = w0, w1, w2
                    w0 = b00 * pw0 + b10 * pw1 + b20 * pw2
                    w1 = b01 * pw0 + b11 * pw1 + b21 * pw2
                    w2 = b02 * pw0 + b12 * pw1 + b22 * pw2
                    c0 = pw1 * s2 - pw2 * s1
                    c1 = pw2 * s0 - pw0 * s2
                    c2 = pw0 * s1 - pw1 * s0
                    u0, u1, u2 = v0 + c0, v1 + c1, v2 + c2
                    v0 = b00 * u0 + b10 * u1 + b20 * u2
                    v1 = b01 * u0 + b11 * u1 + b21 * u2
                    v2 = b02 * u0 + b12 * u1 + b22 * u2
                    if do_acc:
                        pa0, pa1, pa2 = l0, l1, l2
                        l0 = b00 * pa0 + b10 * pa1 + b20 * pa2
                        l1 = b01 * pa0 + b11 * pa1 + b21 * pa2
                        l2 = b02 * pa0 + b12 * pa1 + b22 * pa2
                        e0 = a0 + (pa1 * s2 - pa2 * s1) + (pw1 * c2 - pw2 * c1)
                        e1 = a1 + (pa2 * s0 - pa0 * s2) + (pw2 * c0 - pw0 * c2)
                        e2 = a2 + (pa0 * s1 - pa1 * s0) + (pw0 * c1 - pw1 * c0)
                        a0 = b00 * e0 + b10 * e1 + b20 * e2
                        a1 = b01 * e0 + b11 * e1 + b21 * e2
                        a2 = b02 * e0 + b12 * e1 + b22 * e2
            # ---- pose composition:  R_WB = R_WP @ R_PB;  p_WB = p_WP + matvec(R_WP, p_PB)
            for r in range(3):
                g0, g1, g2 = R[k, P, r, 0], R[k, P, r, 1], R[k, P, r, 2]
                R[k, i, r, 0] = g0 * m00 + g1 * m10 + g2 * m20
                R[k, i, r, 1] = g0 * m01 + g1 * m11 + g2 * m21
                R[k, i, r, 2] = g0 * m02 + g1 * m12 + g2 * m22
                p[k, i, r] = p[k, P, r] + (g0 * x0 + g1 * x1 + g2 * x2)
            if do_vel:
                w[k, i, 0], w[k, i, 1], w[k, i, 2] = w0, w1, w2
                v[k, i, 0], v[k, i, 1], v[k, i, 2] = v0, v1, v2
            if do_acc:
                al[k, i, 0], al[k, i, 1], al[k, i, 2] = l0, l1, l2
                a[k, i, 0], a[k, i, 1], a[k, i, 2] = a0, a1, a2
        # ---- Jacobians (jacobians.py: column j is the velocity for q̇ = e_j), in W:
        #   R joint i on the path:  [ z_W × (p_WQ − p_WJ) ; z_W ]       P joint:  [ z_W ; 0 ]
        #   z_W = R_WP u, u = R_PJ z (R_PM z = R_PJ z: rot(z, q) leaves z fixed); p_WJ = p_WP + R_WP p_PJ;
        #   p_WQ = p_Wb + R_Wb r;  frame="body" re-expresses both rows in b:  R_Wbᵀ [ … ; … ]
        for g in range(n_g):
            b = g_body[g]
            r0, r1, r2 = g_r[g, 0], g_r[g, 1], g_r[g, 2]
            pq0 = p[k, b, 0] + (R[k, b, 0, 0] * r0 + R[k, b, 0, 1] * r1 + R[k, b, 0, 2] * r2)
            pq1 = p[k, b, 1] + (R[k, b, 1, 0] * r0 + R[k, b, 1, 1] * r1 + R[k, b, 1, 2] * r2)
            pq2 = p[k, b, 2] + (R[k, b, 2, 0] * r0 + R[k, b, 2, 1] * r1 + R[k, b, 2, 2] * r2)
            for h in range(n_anc[g]):
                i = anc[g, h]
                P = I[i, 0]
                j = I[i, 2]
                u0, u1, u2 = C[i, 3], C[i, 4], C[i, 5]
                zw0 = R[k, P, 0, 0] * u0 + R[k, P, 0, 1] * u1 + R[k, P, 0, 2] * u2
                zw1 = R[k, P, 1, 0] * u0 + R[k, P, 1, 1] * u1 + R[k, P, 1, 2] * u2
                zw2 = R[k, P, 2, 0] * u0 + R[k, P, 2, 1] * u1 + R[k, P, 2, 2] * u2
                if I[i, 1] == 1:
                    x0, x1, x2 = C[i, 15], C[i, 16], C[i, 17]
                    d0 = pq0 - (p[k, P, 0] + (R[k, P, 0, 0] * x0 + R[k, P, 0, 1] * x1 + R[k, P, 0, 2] * x2))
                    d1 = pq1 - (p[k, P, 1] + (R[k, P, 1, 0] * x0 + R[k, P, 1, 1] * x1 + R[k, P, 1, 2] * x2))
                    d2 = pq2 - (p[k, P, 2] + (R[k, P, 2, 0] * x0 + R[k, P, 2, 1] * x1 + R[k, P, 2, 2] * x2))
                    l0 = zw1 * d2 - zw2 * d1
                    l1 = zw2 * d0 - zw0 * d2
                    l2 = zw0 * d1 - zw1 * d0
                    a0, a1, a2 = zw0, zw1, zw2
                else:
                    l0, l1, l2 = zw0, zw1, zw2
                    a0 = a1 = a2 = 0.0
                if g_local[g]:
                    J[k, g, 0, j] = R[k, b, 0, 0] * l0 + R[k, b, 1, 0] * l1 + R[k, b, 2, 0] * l2
                    J[k, g, 1, j] = R[k, b, 0, 1] * l0 + R[k, b, 1, 1] * l1 + R[k, b, 2, 1] * l2
                    J[k, g, 2, j] = R[k, b, 0, 2] * l0 + R[k, b, 1, 2] * l1 + R[k, b, 2, 2] * l2
                    J[k, g, 3, j] = R[k, b, 0, 0] * a0 + R[k, b, 1, 0] * a1 + R[k, b, 2, 0] * a2
                    J[k, g, 4, j] = R[k, b, 0, 1] * a0 + R[k, b, 1, 1] * a1 + R[k, b, 2, 1] * a2
                    J[k, g, 5, j] = R[k, b, 0, 2] * a0 + R[k, b, 1, 2] * a1 + R[k, b, 2, 2] * a2
                else:
                    J[k, g, 0, j] = l0
                    J[k, g, 1, j] = l1
                    J[k, g, 2, j] = l2
                    J[k, g, 3, j] = a0
                    J[k, g, 4, j] = a1
                    J[k, g, 5, j] = a2
    return chk


_sincos_nb = None          # the compiled functions, made on first use (numba is optional)
_kernel_nb = None
_sincos_array_nb = None
_COMPILE_LOCK = threading.Lock()


def _compiled():
    """The compiled kernel (compiling, or loading Numba's on-disk cache, on first use)."""
    global _sincos_nb, _kernel_nb, _sincos_array_nb
    if _kernel_nb is None:
        with _COMPILE_LOCK:
            if _kernel_nb is None:
                try:
                    import numba
                except ImportError as e:
                    raise ImportError(
                        "linkwork.fast needs Numba, which is not installed: `pip install numba` "
                        "(or linkwork's `fast` extra). lw.kinematics / lw.jacobian compute the same "
                        "results without it, about 30× slower on large batches."
                    ) from e
                opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")
                _sincos_nb = numba.njit(inline="always", **opts)(_sincos_py)
                _sincos_array_nb = numba.njit(**opts)(_sincos_array_py)
                _kernel_nb = numba.njit(**opts)(_kernel_py)
    return _kernel_nb


def _sincos_array(x: np.ndarray):
    """Compiled (sin x, cos x) of a float64 array — the kernel's sin/cos, exposed for testing."""
    _compiled()
    x = np.ascontiguousarray(x, dtype=float).ravel()
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_array_nb(x, s, c)
    return s, c


# --------------------------------------------------------------------------- model constants
_CONSTS: "weakref.WeakKeyDictionary[Model, tuple]" = weakref.WeakKeyDictionary()


def _skew(k):
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])


def _constants(model: Model):
    """(I, C): the model as two flat arrays (see the kernel's header), cached per model.

    Raises InputError for anything but a numeric Model (checked once per model)."""
    try:
        return _CONSTS[model]
    except (KeyError, TypeError):
        pass
    if not isinstance(model, Model):
        raise InputError(f"model must be a linkwork Model, got {type(model).__name__}")
    if model.is_symbolic:
        raise InputError("linkwork.fast is numeric only and this model has SymPy constants; "
                         "use lw.kinematics / lw.jacobian (the same formulas, symbolic backend)")
    nb = model.n_bodies
    I = np.zeros((nb, 4), np.int64)
    C = np.zeros((nb, 57))
    for i in range(nb):
        jt = model.joint_type[i]
        z = np.asarray(model.axis[i], float)
        R_PJ = np.asarray(model.R_PJ[i], float)
        A = R_PJ @ np.outer(z, z)
        I[i] = (model.parent[i], _JT_CODE[jt], max(model.q_index[i], 0), bool(model.has_post[i]))
        C[i, 0:3] = z
        C[i, 3:6] = R_PJ @ z
        C[i, 6:15] = R_PJ.ravel()
        C[i, 15:18] = np.asarray(model.p_PJ[i], float)
        C[i, 18:27] = np.asarray(model.R_MB[i], float).ravel()
        C[i, 27:30] = np.asarray(model.p_MB[i], float)
        C[i, 30:39] = A.ravel()
        C[i, 39:48] = (R_PJ - A).ravel()
        C[i, 48:57] = (R_PJ @ _skew(z)).ravel()
    got = (I, C)
    _CONSTS[model] = got
    return got


# --------------------------------------------------------------------------- threads
_POOL: ThreadPoolExecutor | None = None
_POOL_SIZE = 0
_POOL_LOCK = threading.Lock()


def default_threads() -> int:
    """Threads used when ``threads=None``: the cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _pool(n: int) -> ThreadPoolExecutor:
    global _POOL, _POOL_SIZE
    with _POOL_LOCK:
        if _POOL is None or _POOL_SIZE < n:
            if _POOL is not None:
                _POOL.shutdown(wait=False)
            _POOL = ThreadPoolExecutor(max_workers=n, thread_name_prefix="linkwork-fast")
            _POOL_SIZE = n
        return _POOL


# --------------------------------------------------------------------------- checks
def _joint_input(model, x, name):
    """q, q̇ or q̈ as a float64 array (..., nq).  A float64 ndarray of the right width is taken as it
    is (the kernel checks finiteness as it reads); anything else goes through ``joint_vector``."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.ndim >= 1 and x.shape[-1] == model.nq:
        return x
    x = joint_vector(model, x, name)
    if x.dtype == object:
        raise InputError(f"{name} holds SymPy expressions; linkwork.fast is numeric only — use lw.kinematics, "
                         "which evaluates the same formulas symbolically")
    if x.dtype.kind == "c":
        raise InputError(f"{name} is complex; linkwork.fast computes in float64 only — use lw.kinematics "
                         "for complex inputs (complex-step derivatives)")
    return x if x.dtype == np.float64 else x.astype(np.float64)


def _check_int(x, name, allow_none=False):
    if x is None and allow_none:
        return None
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 1:
        raise InputError(f"{name} must be a positive integer{' or None' if allow_none else ''}, got {x!r}")
    return int(x)


def _targets(model: Model, spec, frame: str):
    """Jacobian targets -> (bodies (ng,), points (ng, 3), local flags (ng,), ancestors (ng, nq), counts)."""
    local = _frame_arg(frame) is None
    items = []
    for s in spec:
        if isinstance(s, tuple) and len(s) == 2:
            body, point = s
        elif isinstance(s, str) and s in model.frames:
            body, point = None, s
        else:
            body, point = s, None
        b, r = _target(model, body, point)
        r = bk.asarray(r)
        if r.shape != (3,) or r.dtype.kind != "f" or not np.all(np.isfinite(r)):
            raise InputError(f"a Jacobian point must be 3 finite real numbers in linkwork.fast, got {r!r} "
                             "(lw.jacobian accepts batched or symbolic points)")
        items.append((b, r))
    ng, nq = len(items), model.nq
    g_body = np.array([b for b, _ in items], np.int64)
    g_r = np.array([r for _, r in items], float).reshape(ng, 3)
    g_local = np.full(ng, local, np.bool_)
    anc = np.full((ng, max(nq, 1)), -1, np.int64)
    n_anc = np.zeros(ng, np.int64)
    for g, (b, _) in enumerate(items):
        path = [i for i in model.ancestors(b) if i > 0 and model.joint_type[i] != "fixed"]
        anc[g, :len(path)] = path
        n_anc[g] = len(path)
    return g_body, g_r, g_local, anc, n_anc


_DUMMIES = None


def _dummies():
    """Placeholders for the arrays a call does not compute (the kernel never touches them)."""
    global _DUMMIES
    if _DUMMIES is None:
        no_targets = (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0, np.bool_), np.zeros((0, 1), np.int64),
                      np.zeros(0, np.int64))
        _DUMMIES = (np.zeros((1, 1, 3)), np.zeros((1, 0, 6, 1)), no_targets)
    return _DUMMIES


# --------------------------------------------------------------------------- driver
def _contiguous_rows(x, lo, hi):
    """Rows lo:hi of x (N, nq) as a C-contiguous, writeable float64 array (a copy of one chunk if needed)."""
    rows = x if lo == 0 and hi == x.shape[0] else x[lo:hi]
    if rows.flags.c_contiguous and rows.flags.writeable:
        return rows
    return np.array(rows, dtype=np.float64, order="C")


def _out_arrays(out, shapes, what):
    """The result arrays to write: fresh, or those of ``out`` after checking that they fit."""
    if out is None:
        return [None if sh is None else np.empty(sh) for sh in shapes]
    arrays = []
    for name, arr, sh in zip(what, out, shapes):
        if sh is None:
            arrays.append(None)
            continue
        if (not isinstance(arr, np.ndarray) or arr.shape != sh or arr.dtype != np.float64
                or not arr.flags.c_contiguous or not arr.flags.writeable):
            got = None if not isinstance(arr, np.ndarray) else (arr.shape, arr.dtype)
            raise InputError(f"out: {name} must be a writeable C-contiguous float64 array of shape {sh} "
                             f"(a result of the same call on the same model and batch), got {got}")
        arrays.append(arr)
    return arrays


def _run(model, q, qd, qdd, targets, chunk, threads, out):
    """Run the kernel over the flattened batch; returns (batch, six result arrays (N, …) or None, J or None)."""
    kernel = _compiled()
    I, C = _constants(model)
    nb, nq = model.n_bodies, model.nq
    batch, N, flat = _flatten(q, qd, qdd, nq)
    do_vel, do_acc = qd is not None, qdd is not None
    ng = 0 if targets is None else len(targets[0])
    shapes = [(N, nb, 3, 3), (N, nb, 3)] + [(N, nb, 3) if do_vel else None] * 2 \
        + [(N, nb, 3) if do_acc else None] * 2 + [(N, ng, 6, nq) if ng else None]
    res = _out_arrays(out, shapes, ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B", "J"))
    if res[6] is not None:
        res[6].fill(0.0)                      # columns of joints off the path stay 0
    dummy_v, dummy_J, tg0 = _dummies()
    args_out = [dummy_v if x is None else x for x in res[:6]] + [dummy_J if res[6] is None else res[6]]
    tg = tg0 if targets is None else targets
    dummy_q = np.zeros((1, nq))

    def task(lo, hi):
        # the kernel reads rows 0..hi-lo of the q arrays and writes rows lo..hi of the results
        qs = [dummy_q if x is None else _contiguous_rows(x, lo, hi) for x in flat]
        return kernel(I, C, qs[0], qs[1], qs[2], do_vel, do_acc, *tg, *args_out, lo, hi)

    _check_finite(model, _parallel(N, chunk, threads, task), q, qd, qdd)
    return batch, res[:6], res[6]


def _flatten(q, qd, qdd, nq):
    """The broadcast batch shape, its size N and the inputs as (N, nq) arrays (views where possible)."""
    shapes = [x.shape[:-1] for x in (q, qd, qdd) if x is not None]
    if all(sh == shapes[0] for sh in shapes):
        batch = shapes[0]
    else:
        try:
            batch = np.broadcast_shapes(*shapes)
        except ValueError:
            got = [None if x is None else x.shape for x in (q, qd, qdd)]
            raise InputError(f"q, qd, qdd batch shapes do not broadcast: {got}") from None
    N = math.prod(batch)
    flat = [None if x is None else (x.reshape(N, nq) if x.shape[:-1] == batch
                                    else np.broadcast_to(x, batch + (nq,)).reshape(N, nq))
            for x in (q, qd, qdd)]
    return batch, N, flat


def _parallel(N, chunk, threads, task) -> float:
    """Run ``task(lo, hi)`` over [0, N) in chunks, on ``threads`` threads from N ≥ _PARALLEL_MIN; sum of results."""
    chk = 0.0
    if N:
        nthreads = 1 if N < _PARALLEL_MIN else (default_threads() if threads is None else threads)
        if nthreads == 1:
            for lo in range(0, N, chunk):
                chk += task(lo, min(N, lo + chunk))
        else:
            per = -(-min(chunk, -(-N // nthreads)) // _B) * _B       # balanced, a multiple of _B
            futures = [_pool(nthreads).submit(task, lo, min(N, lo + per)) for lo in range(0, N, per)]
            chk = sum(f.result() for f in futures)
    return chk


def _check_finite(model, chk, q, qd, qdd):
    """A kernel's check sum is 0 unless an input was NaN or ±inf: then joint_vector names which."""
    if chk != 0.0:
        for x, name in zip((q, qd, qdd), ("q", "qd", "qdd")):
            if x is not None:
                joint_vector(model, x, name)
        raise InputError("q, qd or qdd contains NaN or infinite values")  # pragma: no cover - found above


def _unflat(buf, batch):
    """(N, …) result -> (batch…, …) (a view: reshaping the leading axis of a C-contiguous array)."""
    if buf is None or (len(batch) == 1 and buf.shape[0] == batch[0]):
        return buf
    return buf.reshape(batch + buf.shape[1:])


def _flat_out(out, want_J):
    """The arrays of an ``out`` argument, flattened to (N, …) views, in _run's order."""
    if out is None:
        return None
    kin, J = (out, None) if isinstance(out, Kinematics) else (out if isinstance(out, tuple) and len(out) == 2
                                                              else (None, None))
    if not isinstance(kin, Kinematics) or (want_J and not isinstance(J, np.ndarray)):
        raise InputError("out must be a result of an earlier fast_kinematics call of the same form "
                         "(a Kinematics, or a (Kinematics, J) pair when jacobian_of is given)")
    nb = kin.model.n_bodies
    flat = []
    for x, tail in ((kin.R_WB, (nb, 3, 3)), (kin.p_WB, (nb, 3)), (kin.w_WB_B, (nb, 3)), (kin.v_WB_B, (nb, 3)),
                    (kin.alpha_WB_B, (nb, 3)), (kin.a_WB_B, (nb, 3))):
        flat.append(None if x is None else x.reshape((-1,) + tail))
    if want_J:
        flat.append(J.reshape((-1,) + J.shape[-3:]) if J.ndim >= 3 else J)
    else:
        flat.append(None)
    return flat


def fast_kinematics(model: Model, q, qd=None, qdd=None, *, jacobian_of=None, frame: str = "world",
                    chunk: int = CHUNK, threads: int | None = None, out=None):
    """Outward recursion, fused and compiled: the :func:`linkwork.kinematics` result, fast.

    The formulas are :func:`linkwork.kinematics`'s (for body B with parent P, R_PB = R_PJ · rot(z, q)):

        w_WB_B     = R_PBᵀ w_WP_P + q̇ z                                      (R joint)
        alpha_WB_B = R_PBᵀ alpha_WP_P + (R_PBᵀ w_WP_P) × q̇ z + q̈ z           (R joint)
        v_WB_B     = R_PBᵀ (v_WP_P + w_WP_P × p_PB_P)       [+ ḋ z]           (P joint)
        a_WB_B     = R_PBᵀ (a_WP_P + alpha_WP_P × p_PB_P + w_WP_P × (w_WP_P × p_PB_P))
                     [+ 2 w_WB_B × ḋ z + d̈ z]                                  (P joint)

    Shapes: ``q``, ``qd``, ``qdd`` (..., nq) (or mappings from coordinate names),
    broadcast against each other -> a :class:`~linkwork.kinematics.Kinematics`
    with fields (..., n_bodies, 3[, 3]), equal to ``lw.kinematics(model, q, qd, qdd)``
    to rounding (C-contiguous, like the reference's).

    ``jacobian_of``: a body (name or index), a named frame (its origin) or a
    ``(body, point)`` pair — or a list of them; then the call returns
    ``(kin, J)`` with J (..., 6, nq) (for a list: (..., k, 6, nq)), each equal to
    ``lw.jacobian(model, q, body, point, frame)``; ``frame``: ``"world"`` or ``"body"``.

    ``chunk`` configurations make one thread task (working memory besides the
    result: O(threads · chunk · nq)); ``threads`` (default: every core of the
    process, :func:`default_threads`) run the tasks; results do not depend on
    either.  ``out``: the result of an earlier call of the same form (model,
    batch shape, fields, Jacobian targets) whose arrays are overwritten and
    returned — sweeps over millions of configurations in slices then allocate
    nothing.  Numeric models and real inputs only (InputError otherwise;
    lw.kinematics does symbolic and complex).  Needs Numba.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.puma560()
    >>> q, qd, qdd = lw.testing.random_state(m, (1000,), seed=1)
    >>> kin, J = fast_kinematics(m, q, qd, qdd, jacobian_of=-1)
    >>> ref = lw.kinematics(m, q, qd, qdd)
    >>> bool(np.abs(kin.a_WB_B - ref.a_WB_B).max() < 1e-12), J.shape
    (True, (1000, 6, 6))
    >>> bool(np.abs(np.einsum("...ij,...j->...i", J[..., :3, :], qd) - kin.v_WB_W[:, -1]).max() < 1e-12)
    True
    """
    _constants(model)                         # checks the model (once per model)
    q = _joint_input(model, q, "q")
    qd = None if qd is None else _joint_input(model, qd, "qd")
    qdd = None if qdd is None else _joint_input(model, qdd, "qdd")
    if qdd is not None and qd is None:
        raise InputError("qdd was given without qd; accelerations need the joint rates too")
    chunk = _check_int(chunk, "chunk")
    threads = _check_int(threads, "threads", allow_none=True)
    single, targets = None, None
    if jacobian_of is not None:
        single = not isinstance(jacobian_of, list)
        spec = [jacobian_of] if single else jacobian_of
        if not spec:
            raise InputError("jacobian_of is an empty list; give at least one body or frame")
        targets = _targets(model, spec, frame)
    else:
        _frame_arg(frame)
    if out is not None:
        kin_out = out if isinstance(out, Kinematics) else (out[0] if isinstance(out, tuple) and out else None)
        if not isinstance(kin_out, Kinematics) or kin_out.model is not model:
            raise InputError("out must be a result of an earlier fast_kinematics call on the same model")
        if single:
            J_prev = out[1] if isinstance(out, tuple) and len(out) == 2 else None
            out = (kin_out, None if J_prev is None else J_prev[..., None, :, :])
    batch, outs, J = _run(model, q, qd, qdd, targets, chunk, threads, _flat_out(out, targets is not None))
    kin = Kinematics(model, *[_unflat(b, batch) for b in outs])
    if J is None:
        return kin
    J = _unflat(J, batch)
    return kin, (J[..., 0, :, :] if single else J)


def fast_jacobian(model: Model, q, body=None, point=None, frame: str = "world", *, chunk: int = CHUNK,
                  threads: int | None = None) -> np.ndarray:
    """Geometric Jacobian (..., 6, nq) of a point on a body, rows [linear; angular] — :func:`linkwork.jacobian`, fast.

    Column j, for joint j on the path from the ground to ``body`` (zero otherwise),
    with z_W the joint axis and p_WJ the joint origin in W and Q the point:

        R joint:  [ z_W × (p_WQ − p_WJ) ; z_W ]          P joint:  [ z_W ; 0 ]

    (the velocity that the recursion gives for q̇ = e_j).  ``body``: name or
    index (default the last body); ``point``: 3 numbers in the body frame
    (default its origin) or a named frame; ``frame``: ``"world"`` or ``"body"``.
    ``q`` (..., nq) -> (..., 6, nq), equal to ``lw.jacobian`` to rounding.

    >>> import numpy as np, linkwork as lw
    >>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
    >>> fast_jacobian(m, [0.0, 0.0, 0.0])[:3].round(12) + 0.0
    array([[0., 0., 0.],
           [3., 2., 1.],
           [0., 0., 0.]])
    """
    _constants(model)
    q = _joint_input(model, q, "q")
    chunk = _check_int(chunk, "chunk")
    threads = _check_int(threads, "threads", allow_none=True)
    targets = _targets(model, [(body, point)], frame)
    batch, _, J = _run(model, q, None, None, targets, chunk, threads, None)
    return _unflat(J[:, 0], batch)
