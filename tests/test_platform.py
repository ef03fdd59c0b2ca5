"""frame_from_points and ω, α from R, Ṙ, R̈ — against rigid-body motion and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from linkwork.errors import InputError
from linkwork.platform import angular_acceleration, angular_velocity, frame_from_points
from linkwork.so3 import cross, rot_axis, skew
from linkwork.testing import random_rotation

TRI = np.array([[1.0, 0, 0], [-0.5, np.sqrt(3) / 2, 0], [-0.5, -np.sqrt(3) / 2, 0]])


def _rigid(t, R0, p0, w, v, al, a, body_pts):
    """Points of a body moving with constant angular acceleration about a fixed axis-free law:
    R(t) = rot(ŵ, |w|t + ½|α|t²) R0 with α ∥ w, p(t) = p0 + v t + ½ a t²."""
    n = w / np.linalg.norm(w)
    ang = np.linalg.norm(w) * t + 0.5 * (al @ n) * t * t
    R = rot_axis(n, ang) @ R0
    p = p0 + v * t + 0.5 * a * t * t
    return R, p, p + body_pts @ R.T


def test_frame_of_the_reference_triangle_and_conventions():
    f = frame_from_points(TRI)
    assert np.allclose(f.R, np.eye(3)) and np.allclose(f.p, 0)
    g = frame_from_points(TRI, x_sense="inward")
    assert np.allclose(g.R[:, 0], [-1, 0, 0]) and np.allclose(g.R[:, 2], [0, 0, 1])
    h = frame_from_points(TRI[[0, 2, 1]])                 # reversed order flips the normal
    assert np.allclose(h.R[:, 2], [0, 0, -1])
    k = frame_from_points(TRI, x_point=1)
    assert np.allclose(k.R[:, 0], TRI[1])


def test_rates_of_a_rigid_body_equal_its_twist_and_differences():
    rng = np.random.default_rng(0)
    R0, p0 = random_rotation(rng), rng.normal(size=3)
    w = rng.normal(size=3)
    al = 0.7 * w / np.linalg.norm(w)
    v, a = rng.normal(size=3), rng.normal(size=3)
    pts = rng.normal(size=(3, 3))          # three points: always coplanar with their centroid
    R, p, P = _rigid(0.0, R0, p0, w, v, al, a, pts)
    wd = cross(w, P - p)
    V = v + wd
    A = a + cross(al, P - p) + cross(w, wd)
    f = frame_from_points(P, V, A)
    assert np.allclose(f.w_space, w, atol=1e-12)
    assert np.allclose(f.alpha_space, al, atol=1e-12)
    assert np.allclose(f.w_body, f.R.T @ w, atol=1e-12)
    assert np.allclose(f.alpha_body, f.R.T @ al, atol=1e-12)
    # Ṙ and R̈ against central differences of the frame of the moving points (h = 1e-4: error ~1e-8)
    h = 1e-4
    Fm, Fp = (frame_from_points(_rigid(s, R0, p0, w, v, al, a, pts)[2]) for s in (-h, h))
    assert np.allclose(f.Rd, (Fp.R - Fm.R) / (2 * h), atol=1e-7)
    assert np.allclose(f.Rdd, (Fp.R - 2 * f.R + Fm.R) / h ** 2, atol=1e-5)
    assert np.allclose(f.pd, (Fp.p - Fm.p) / (2 * h), atol=1e-7)


def test_angular_velocity_formulas_and_batch():
    rng = np.random.default_rng(1)
    R = random_rotation(rng, (5,))
    w = rng.normal(size=(5, 3))
    Rd = skew(w) @ R
    assert np.allclose(angular_velocity(R, Rd), w)
    assert np.allclose(angular_velocity(R, Rd, "body"), np.einsum("nji,nj->ni", R, w))
    al = rng.normal(size=(5, 3))
    Rdd = (skew(al) + skew(w) @ skew(w)) @ R
    assert np.allclose(angular_acceleration(R, Rd, Rdd), al)
    with pytest.raises(InputError):
        angular_velocity(R, Rd, "wrong")


def test_symbolic_frame():
    t = sp.Symbol("t", real=True)
    c, s_ = sp.cos(t), sp.sin(t)
    Rz = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]], dtype=object)
    P = np.array([Rz @ p for p in TRI.tolist()], dtype=object)     # the triangle turned by t
    P = np.vectorize(sp.nsimplify)(P)
    f = frame_from_points(P)
    assert sp.simplify(f.R[0, 0] - c) == 0 and sp.simplify(f.R[1, 0] - s_) == 0
    assert sp.simplify(f.R[2, 2] - 1) == 0


def test_bad_points():
    with pytest.raises(InputError, match="n >= 3"):
        frame_from_points(np.zeros((2, 3)))
    with pytest.raises(InputError, match="x_sense"):
        frame_from_points(TRI, x_sense="up")
    with pytest.raises(InputError, match="velocities too"):
        frame_from_points(TRI, None, TRI)


def test_the_frame_is_a_frame_motion_with_the_old_names_as_aliases():
    """frame_from_points returns the one frame-motion type: w_WF_W = vee(Ṙ Rᵀ), v_WF_W = ṗ, and the
    PointFrame names (w_space, w_body, pd, Rd, …) read the same numbers."""
    import linkwork as lw

    rng = np.random.default_rng(3)
    R0, p0 = random_rotation(rng), rng.normal(size=3)
    w, v, a = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    al = -1.3 * w / np.linalg.norm(w)                       # _rigid turns about a fixed axis
    pts = rng.normal(size=(3, 3))                           # coplanar with their centroid
    _, p, P = _rigid(0.0, R0, p0, w, v, al, a, pts)
    wd = cross(w, P - p)
    f = frame_from_points(P, v + wd, a + cross(al, P - p) + cross(w, wd), name="plate")
    assert isinstance(f, lw.FrameMotion) and lw.platform.PointFrame is lw.FrameMotion and f.name == "plate"
    assert np.allclose(f.w_WF_W, w, atol=1e-12) and np.allclose(f.alpha_WF_W, al, atol=1e-12)
    assert np.allclose(f.w_WF_F, f.R_WF.T @ w, atol=1e-12) and np.allclose(f.v_WF_W, np.mean(v + wd, 0), atol=1e-12)
    assert f.w_space is f.w_WF_W and f.pd is f.v_WF_W and f.pdd is f.a_WF_W and f.alpha_space is f.alpha_WF_W
    assert np.allclose(f.Rd, skew(w) @ f.R, atol=1e-12) and np.allclose(f.w_body, f.w_WF_F, atol=0)
    g = frame_from_points(P)
    assert g.w_WF_W is None and g.Rd is None and g.Rdd is None
