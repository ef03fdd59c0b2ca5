"""Symbolic kinematics: the lecture's planar 3R results proven, symbolic ≡ numeric, display helpers.

The expected planar 3R expressions are written here by hand from the lecture
(slides 55:20–1:05:53, transcript /work/shared/seed/lecture-08-…txt) or derived
here, independently of linkwork, by differentiating the closed-form position of a
frame along θ(t) with ``sympy.diff`` and rotating by the frame's absolute angle
θ₁+…+θᵢ (all joint axes are parallel, so ⁰ᵢR = Rz(θ₁+…+θᵢ)).  Equality is proven
with ``sympy.simplify(computed − expected) == 0`` on the library's raw output (not on
linkwork's own ``simplify``), after one exact rewrite of the difference: Fu's
product-to-sum rule TR8 and expansion, which turn the trigonometric polynomial into
sums of sin/cos of combined angles.  That is an identity, so the proof stands; it
only spares ``sympy.simplify`` a search that takes seconds per component.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import linkwork as lw
from sympy.simplify.fu import TR8

from linkwork import symbolic as S
from linkwork.errors import InputError, ModelError
from linkwork.testing import random_state, random_tree

# ----------------------------------------------------------------- the test's own symbols
l1, l2, l3 = (sp.Symbol(f"l{k}", positive=True) for k in (1, 2, 3))
th = [sp.Symbol(f"theta{k}", real=True) for k in (1, 2, 3)]
thd = [sp.Symbol(f"thetadot{k}", real=True) for k in (1, 2, 3)]
thdd = [sp.Symbol(f"thetaddot{k}", real=True) for k in (1, 2, 3)]
t = sp.Symbol("t", real=True)
TH = [sp.Function(f"th{k}", real=True)(t) for k in (1, 2, 3)]     # θ(t), for sympy.diff


def s(*idx):
    """The slides' s12 = sin(θ₁ + θ₂) (1-based indices)."""
    return sp.sin(sum(th[i - 1] for i in idx))


def c(*idx):
    return sp.cos(sum(th[i - 1] for i in idx))


def along_t(expr):
    """Replace θ(t), θ̇(t), θ̈(t) in a diff result by the plain symbols θ, θ̇, θ̈."""
    expr = expr.subs({TH[k].diff(t, 2): thdd[k] for k in range(3)})
    expr = expr.subs({TH[k].diff(t): thd[k] for k in range(3)})
    return expr.subs({TH[k]: th[k] for k in range(3)})


def origin_xy(n):
    """Closed-form ground-frame (x, y) of frame n's origin along θ(t): Σ lⱼ (cos, sin)(θ₁+…+θⱼ)."""
    L = (l1, l2, l3)
    x = sum(L[j] * sp.cos(sum(TH[:j + 1])) for j in range(n - 1))
    y = sum(L[j] * sp.sin(sum(TH[:j + 1])) for j in range(n - 1))
    return sp.S(x), sp.S(y)


def derived(n, order, frame):
    """d^order/dt^order of frame n's origin (n = 1..4; 4 = tool), in W (frame=0) or in frame n itself."""
    x, y = origin_xy(n)
    vx, vy = along_t(x.diff(t, order)), along_t(y.diff(t, order))
    if frame == 0:
        return [vx, vy, 0]
    phi = sum(th[:min(n, 3)])              # absolute angle of frame n (the tool is fixed to link 3)
    return [sp.cos(phi) * vx + sp.sin(phi) * vy, -sp.sin(phi) * vx + sp.cos(phi) * vy, 0]   # Rz(φ)ᵀ v


def assert_proven_equal(computed, expected):
    computed = np.asarray(computed, dtype=object)
    assert computed.shape == (len(expected),)
    for k, (a, b) in enumerate(zip(computed, expected)):
        diff = sp.simplify(sp.expand(TR8(sp.expand(a - b))))
        assert diff == 0, f"component {k}: {a} - ({b}) simplifies to {diff}, not 0"


@pytest.fixture(scope="module")
def kin3r():
    m = lw.mechanisms.planar_3r()
    q, qd, qdd = S.joint_symbols(m)
    return m, q, lw.kinematics(m, q, qd, qdd)


# -------------------------------------------------------------------------- joint symbols
def test_joint_symbols_are_the_lecture_symbols():
    q, qd, qdd = S.joint_symbols(lw.mechanisms.planar_3r())
    assert list(q) == th and list(qd) == thd and list(qdd) == thdd      # same names and assumptions
    assert q.dtype == object and q.shape == (3,)
    assert S.latex(q[0]) == r"\theta_{1}"
    assert S.latex(qd[0]) == r"\dot{\theta}_{1}"
    assert S.latex(qdd[2]) == r"\ddot{\theta}_{3}"
    assert sp.pretty(qd[1], use_unicode=True) == "θ̇₂"


@pytest.mark.parametrize("name, rate, accel, tex", [
    ("q3", "qdot3", "qddot3", r"\dot{q}_{3}"),
    ("x", "xdot", "xddot", r"\dot{x}"),
    ("phi", "phidot", "phiddot", r"\dot{\phi}"),
    ("leg_2", "legdot_2", "legddot_2", r"\dot{leg}_{2}"),
    ("12", "12dot", "12ddot", None),                # nothing to put an accent on: appended
])
def test_rate_names(name, rate, accel, tex):
    q, qd, qdd = S.joint_symbols([name])
    assert (str(q[0]), str(qd[0]), str(qdd[0])) == (name, rate, accel)
    if tex is not None:
        assert S.latex(qd[0]) == tex


def test_joint_symbols_bad_input():
    with pytest.raises(ModelError, match="clashing"):
        S.joint_symbols(["x", "xdot"])              # x's rate would be the coordinate 'xdot'
    with pytest.raises(InputError):
        S.joint_symbols("theta1")
    with pytest.raises(InputError):
        S.joint_symbols([1, 2])


# ----------------------------------------------------------------- the slides, proven
def test_oracle_is_sound():
    """The derivation helper itself, on the one case the transcript spells out fully (²V₂)."""
    assert sp.simplify(derived(2, 1, 2)[0] - l1 * s(2) * thd[0]) == 0
    assert sp.simplify(derived(2, 1, 2)[1] - l1 * c(2) * thd[0]) == 0


def test_link1(kin3r):
    _, _, kin = kin3r
    assert_proven_equal(kin.w_WB_B[1], [0, 0, thd[0]])               # ¹ω₁ = (0, 0, θ̇₁)
    assert_proven_equal(kin.v_WB_B[1], [0, 0, 0])                    # O₁ = O₀ does not move
    # The transcript reads "the acceleration 1a1 is 0 and 1a1 is θ̈1" (OCR lost the dots and the
    # ω): it means ¹V̇₁ = 0 and ¹ω̇₁ = (0, 0, θ̈₁).
    assert_proven_equal(kin.alpha_WB_B[1], [0, 0, thdd[0]])
    assert_proven_equal(kin.a_WB_B[1], [0, 0, 0])


def test_link2(kin3r):
    _, _, kin = kin3r
    assert_proven_equal(kin.w_WB_B[2], [0, 0, thd[0] + thd[1]])      # ²ω₂
    # The transcript labels the next result "1α1 = (0 0 θ̈1 + θ̈2)"; θ̈₁ + θ̈₂ can only belong to
    # link 2, so it is ²ω̇₂ (a label typo).
    assert_proven_equal(kin.alpha_WB_B[2], [0, 0, thdd[0] + thdd[1]])
    V2 = [l1 * s(2) * thd[0], l1 * c(2) * thd[0], 0]                  # ²V₂ = (l₁s₂θ̇₁, l₁c₂θ̇₁, 0)
    assert_proven_equal(kin.v_WB_B[2], V2)
    # ²V̇₂ = (−l₁c₂θ̇₁² + l₁s₂θ̈₁, l₁s₂θ̇₁² + l₁c₂θ̈₁, 0); the transcript's OCR drops the dots and
    # squares ("-l1 c2 θ1 + l1 s2 θ1"), the narration restores them: θ̇₁² centripetal, θ̈₁ tangential.
    A2 = [-l1 * c(2) * thd[0] ** 2 + l1 * s(2) * thdd[0], l1 * s(2) * thd[0] ** 2 + l1 * c(2) * thdd[0], 0]
    assert_proven_equal(kin.a_WB_B[2], A2)
    assert_proven_equal(A2, derived(2, 2, 2))                         # the slide agrees with d²/dt²


def test_link3(kin3r):
    _, _, kin = kin3r
    assert_proven_equal(kin.w_WB_B[3], [0, 0, thd[0] + thd[1] + thd[2]])        # ³ω₃
    # "the angular acceleration will be θ̈1 θ̈2 θ̈3 as its Z component": the sum.
    assert_proven_equal(kin.alpha_WB_B[3], [0, 0, thdd[0] + thdd[1] + thdd[2]])
    V3 = [(l1 * s(2, 3) + l2 * s(3)) * thd[0] + l2 * s(3) * thd[1],
          (l1 * c(2, 3) + l2 * c(3)) * thd[0] + l2 * c(3) * thd[1], 0]
    assert_proven_equal(kin.v_WB_B[3], V3)
    assert_proven_equal(V3, derived(3, 1, 3))
    # ³V̇₃ is only described in the transcript: θ̇₁² and (θ̇₁+θ̇₂)² centripetal terms, θ̈₁ and θ̈₂
    # tangential ones, sin/cos of θ₂+θ₃ and θ₃.  Written out (by hand, from ²V̇₂ and the rigid
    # transport over l₂ along x₂, then rotated by −θ₃):
    A3 = [-l1 * c(2, 3) * thd[0] ** 2 - l2 * c(3) * (thd[0] + thd[1]) ** 2
          + l1 * s(2, 3) * thdd[0] + l2 * s(3) * (thdd[0] + thdd[1]),
          l1 * s(2, 3) * thd[0] ** 2 + l2 * s(3) * (thd[0] + thd[1]) ** 2
          + l1 * c(2, 3) * thdd[0] + l2 * c(3) * (thdd[0] + thdd[1]), 0]
    assert_proven_equal(A3, derived(3, 2, 3))
    assert_proven_equal(kin.a_WB_B[3], A3)


def test_tool_in_its_own_frame(kin3r):
    m, _, kin = kin3r
    T = m.body_index("tool")
    assert_proven_equal(kin.w_WB_B[T], [0, 0, sum(thd)])
    assert_proven_equal(kin.alpha_WB_B[T], [0, 0, sum(thdd)])
    assert_proven_equal(kin.v_WB_B[T], derived(4, 1, 4))
    assert_proven_equal(kin.a_WB_B[T], derived(4, 2, 4))


@pytest.mark.slow
def test_tool_in_the_ground_frame(kin3r):
    m, _, kin = kin3r
    T = m.body_index("tool")
    assert_proven_equal(kin.p_WB[T], [l1 * c(1) + l2 * c(1, 2) + l3 * c(1, 2, 3),
                                      l1 * s(1) + l2 * s(1, 2) + l3 * s(1, 2, 3), 0])
    assert_proven_equal(kin.w_WB_W[T], [0, 0, sum(thd)])
    # "the acceleration is very simple it is nothing but θ̈1 θ̈2 and θ̈3": their sum, about z.
    assert_proven_equal(kin.alpha_WB_W[T], [0, 0, sum(thdd)])
    # The transcript prints the y component as "− l1c1θ̇1 − l2c12(θ̇1+θ̇2) − l3c123(θ̇1+θ̇2+θ̇3)": a sign
    # typo — y = l1s1 + l2s12 + l3s123 and d(sin)/dt = +cos, so every term is positive.
    V = [-l1 * s(1) * thd[0] - l2 * s(1, 2) * (thd[0] + thd[1]) - l3 * s(1, 2, 3) * sum(thd),
         l1 * c(1) * thd[0] + l2 * c(1, 2) * (thd[0] + thd[1]) + l3 * c(1, 2, 3) * sum(thd), 0]
    assert_proven_equal(V, derived(4, 1, 0))
    assert_proven_equal(kin.v_WB_W[T], V)
    # The acceleration as the transcript describes it: tangential terms l₁θ̈₁, l₂(θ̈₁+θ̈₂),
    # l₃(θ̈₁+θ̈₂+θ̈₃) (garbled there as "l2(θ1+θ2) and l1θ3") and centripetal θ̇₁², (θ̇₁+θ̇₂)²,
    # (θ̇₁+θ̇₂+θ̇₃)²; "wherever there is a sin for the tangential acceleration you will have a cosine"
    # in the y component.  The expected value is the derivative of the closed-form x, y along θ(t).
    A_slide = [-l1 * s(1) * thdd[0] - l2 * s(1, 2) * (thdd[0] + thdd[1]) - l3 * s(1, 2, 3) * sum(thdd)
               - l1 * c(1) * thd[0] ** 2 - l2 * c(1, 2) * (thd[0] + thd[1]) ** 2 - l3 * c(1, 2, 3) * sum(thd) ** 2,
               l1 * c(1) * thdd[0] + l2 * c(1, 2) * (thdd[0] + thdd[1]) + l3 * c(1, 2, 3) * sum(thdd)
               - l1 * s(1) * thd[0] ** 2 - l2 * s(1, 2) * (thd[0] + thd[1]) ** 2 - l3 * s(1, 2, 3) * sum(thd) ** 2, 0]
    A = derived(4, 2, 0)
    assert_proven_equal(A_slide, A)
    assert_proven_equal(kin.a_WB_W[T], A)


@pytest.mark.slow
def test_simplify_gives_the_slide_forms_exactly(kin3r):
    """simplify() needs no further sympy.simplify: its output is *structurally* the slide's form."""
    m, q, kin = kin3r
    T = m.body_index("tool")
    sV = S.simplify(kin.v_WB_W[T])
    expected_x = sp.expand(-l1 * s(1) * thd[0] - l2 * s(1, 2) * (thd[0] + thd[1]) - l3 * s(1, 2, 3) * sum(thd))
    assert sp.expand(sV[0]) == expected_x
    assert S.simplify(kin.v_WB_B[2]).tolist() == [l1 * s(2) * thd[0], l1 * c(2) * thd[0], 0]
    sA = S.simplify(kin.a_WB_W[T])            # the tool's ground-frame acceleration: exact cancellation
    assert sp.expand(sA[1] - derived(4, 2, 0)[1]) == 0


# -------------------------------------------------------------------- compact, latex
def test_compact_gives_the_slide_notation(kin3r):
    _, q, kin = kin3r
    s23, s3, c23, c3, s2, c2 = sp.symbols("s23 s3 c23 c3 s2 c2")
    V3 = S.compact(kin.v_WB_B[3], q)
    assert V3.shape == (3,)
    assert V3[0] == (l1 * s23 + l2 * s3) * thd[0] + l2 * s3 * thd[1]        # structurally, not just equal
    assert V3[1] == (l1 * c23 + l2 * c3) * thd[0] + l2 * c3 * thd[1]
    assert V3[2] == 0
    assert S.compact(kin.v_WB_B[2], q).tolist() == [l1 * s2 * thd[0], l1 * c2 * thd[0], 0]


def test_compact_indices_follow_q_and_leave_other_angles():
    a, b, x = sp.symbols("a b x", real=True)
    e = sp.sin(a + b) + sp.cos(b) + sp.cos(a - b) + sp.sin(2 * a) + sp.sin(x)
    out = S.compact(e, [b, a])                           # positions: b -> 1, a -> 2
    assert out == sp.Symbol("s12") + sp.Symbol("c1") + sp.cos(a - b) + sp.sin(2 * a) + sp.sin(x)
    many = [sp.Symbol(f"q{k}", real=True) for k in range(1, 12)]
    assert S.compact(sp.cos(many[0] + many[9]), many) == sp.Symbol("c_1,10")
    with pytest.raises(InputError):
        S.compact(e, [a + b])                            # q must be symbols


def test_latex(kin3r):
    _, q, kin = kin3r
    tex = S.latex(S.compact(kin.v_WB_B[2], q))
    assert tex.startswith(r"\begin{pmatrix}") and tex.endswith(r"\end{pmatrix}")
    assert r"\dot{\theta}_{1}" in tex and "s_{2}" in tex and "c_{2}" in tex
    assert tex.count(r"\\") == 2                         # a 3-vector is a column
    assert S.latex(thdd[0]) == r"\ddot{\theta}_{1}"
    assert S.latex(np.eye(2, dtype=int), mat_str="bmatrix").startswith(r"\begin{bmatrix}")
    with pytest.raises(InputError):
        S.latex(np.zeros((2, 2, 2)))


@pytest.mark.parametrize("unit", [1.0, 1000.0])
def test_display_drops_the_dh_twists_rounding_litter_in_any_units(unit):
    """The PUMA's DH twists leave cos(π/2) = 6.1e-17 in the raw forms (and its products with lengths, ×1000
    in millimetres): latex and to_text drop them; the tidied form is the same function (checked by
    evaluation at random angles against the raw one) and equals the form of the model snapped at its
    constants (codegen's snapped_model, an independent route)."""
    import dataclasses

    from linkwork.engines.programs import snapped_model

    m = lw.mechanisms.puma560()
    m = dataclasses.replace(m, p_PJ=unit * np.asarray(m.p_PJ), p_MB=unit * np.asarray(m.p_MB))
    q, _, _ = S.joint_symbols(m)
    raw = lw.kinematics(m, q).p_WB[-1]
    assert any(abs(float(f)) < 1e-13 * unit for e in raw for f in e.atoms(sp.Float))   # the litter is there
    tidy = S.tidy(raw)
    assert all(abs(float(f)) > 1e-6 for e in tidy for f in e.atoms(sp.Float))
    for text in (S.latex(raw), S.to_text(raw, unicode=False)):
        assert "e-1" not in text and "10^{-1" not in text
    f_raw, f_tidy = sp.lambdify(list(q), list(raw)), sp.lambdify(list(q), list(tidy))
    for x in np.random.default_rng(4).uniform(-np.pi, np.pi, (5, 6)):
        np.testing.assert_allclose(f_tidy(*x), f_raw(*x), rtol=0, atol=1e-14 * unit)
    snapped = lw.kinematics(snapped_model(m, 1e-14), q).p_WB[-1]
    assert all(S.tidy(sp.expand(a - b)) == 0 for a, b in zip(tidy, S.tidy(snapped)))   # up to rounding


def test_to_text():
    s2, s23, s3 = sp.symbols("s2 s23 s3")
    assert S.to_text([l1 * s2 * thd[0], 0]) == "(l₁s₂θ̇₁, 0)"
    assert S.to_text((l1 * s23 + l2 * s3) * thd[0] + l2 * s3 * thd[1]) == "(l₁s₂₃ + l₂s₃)θ̇₁ + l₂s₃θ̇₂"
    assert S.to_text(-l1 * thd[0] ** 2 + thdd[0], unicode=False) == "-l1*thetadot1**2 + thetaddot1"


def test_text_is_never_parsed():
    for f in (S.simplify, S.latex, S.to_text):
        with pytest.raises(InputError, match="does not parse text"):
            f("theta1 + 1")
        with pytest.raises(InputError):
            f([sp.Symbol("x"), "y"])
    with pytest.raises(InputError):
        S.lambdify(sp.Symbol("x"), "x**2")


def test_simplify_keeps_shape_and_value():
    x, y = sp.symbols("x y", real=True)
    xd = sp.Symbol("xdot", real=True)
    arr = np.array([[sp.sin(x) ** 2 + sp.cos(x) ** 2, xd * (sp.sin(x) * sp.cos(y) + sp.cos(x) * sp.sin(y))],
                    [0, 2.5]], dtype=object)
    out = S.simplify(arr)
    assert out.shape == (2, 2) and out.dtype == object
    assert out[0, 0] == 1 and out[1, 0] == 0
    assert out[0, 1] == xd * sp.sin(x + y)
    assert S.simplify(sp.sin(x) * sp.cos(x), method="trigsimp") == sp.sin(2 * x) / 2
    assert isinstance(S.simplify(x), sp.Basic)                  # a scalar stays a scalar
    with pytest.raises(InputError):
        S.simplify(x, method="magic")


# ---------------------------------------------------------------------- lambdify
def test_lambdify_broadcasts_constants_and_batches():
    x, y, z = sp.symbols("x y z")
    f = S.lambdify([np.array([x, y]), z], [[x * z, 0], [1, sp.cos(y)]])
    out = f(np.ones((4, 1, 2)), np.full((5,), 2.0))
    assert out.shape == (4, 5, 2, 2)
    np.testing.assert_array_equal(out[..., 0, 1], 0.0)           # the constant 0 fills the batch
    np.testing.assert_array_equal(out[..., 1, 0], 1.0)
    np.testing.assert_allclose(out[..., 0, 0], 2.0)
    np.testing.assert_allclose(out[..., 1, 1], np.cos(1.0))
    assert f([0.0, 0.0], 3.0).shape == (2, 2)                    # no batch
    g = S.lambdify(x, 0)                                         # a constant expression
    assert g(np.zeros((3, 2))).shape == (3, 2) and not g(np.zeros(3)).any()


def test_lambdify_complex_step():
    """Complex inputs stay complex: Im f(x + ih)/h is f'(x) to machine precision."""
    x = sp.Symbol("x")
    f = S.lambdify(x, [sp.sin(x) * x ** 2])
    x0, h = 0.7, 1e-30
    d = f(x0 + 1j * h)[0].imag / h
    assert abs(d - (np.cos(x0) * x0 ** 2 + 2 * x0 * np.sin(x0))) < 1e-15


def test_lambdify_errors():
    x, y = sp.symbols("x y")
    with pytest.raises(InputError, match="not arguments"):
        S.lambdify(x, x + y)
    with pytest.raises(InputError, match="more than once"):
        S.lambdify([x, x], x)
    with pytest.raises(InputError):
        S.lambdify([x + y], x)
    f = S.lambdify(np.array([x, y]), x + y)
    with pytest.raises(InputError, match="shape"):
        f(np.zeros((4, 3)))
    with pytest.raises(InputError, match="argument"):
        f(np.zeros(2), np.zeros(2))
    g = S.lambdify([np.array([x]), np.array([y])], x + y)
    with pytest.raises(InputError, match="broadcast"):
        g(np.zeros((3, 1)), np.zeros((4, 1)))


# --------------------------------------------------------------- symbolic ≡ numeric
FIELDS = ("R_WB", "p_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B")
TREES = [
    dict(n=5, seed=0),
    dict(n=4, prismatic_fraction=0.5, post_fraction=0.7, seed=3),
    dict(n=3, branching=0.9, fixed_fraction=0.34, seed=3),
]


def _flat(kin, batch):
    return np.concatenate([getattr(kin, f).reshape(batch + (-1,)) for f in FIELDS], axis=-1)


def test_the_trees_cover_every_joint_kind():
    models = [random_tree(**kw) for kw in TREES]
    kinds = {jt for m in models for jt in m.joint_type[1:]}
    assert kinds == {"R", "P", "fixed"}
    assert any(any(m.has_post) for m in models)
    assert any(m.parent[i] != i - 1 for m in models for i in range(1, m.n_bodies))   # a real branch
    assert all(m.n_bodies - 1 <= 5 for m in models)


@pytest.mark.parametrize("kw", [pytest.param(kw, marks=pytest.mark.slow) if kw["n"] > 3 else kw for kw in TREES],
                         ids=lambda kw: f"n{kw['n']}-seed{kw['seed']}")
def test_symbolic_equals_numeric_on_random_trees(kw):
    m = random_tree(**kw)
    q, qd, qdd = S.joint_symbols(m)
    sym = lw.kinematics(m, q, qd, qdd)
    assert sym.a_WB_B.dtype == object
    f = S.lambdify((q, qd, qdd), _flat(sym, ()))
    Q, QD, QDD = random_state(m, (4, 3), seed=10 * kw["n"] + kw["seed"])
    got = f(Q, QD, QDD)
    ref = _flat(lw.kinematics(m, Q, QD, QDD), (4, 3))
    assert got.shape == ref.shape == (4, 3, m.n_bodies * 24)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_symbolic_constants_substituted_equal_numeric():
    """planar_3r() with symbolic lengths: substitute numbers, or pass them as an argument."""
    m = lw.mechanisms.planar_3r()
    q, qd, qdd = S.joint_symbols(m)
    sym = _flat(lw.kinematics(m, q, qd, qdd), ())
    lengths = (1.0, 0.8, 0.5)
    rep = dict(zip((l1, l2, l3), lengths))
    subbed = np.array([e.xreplace(rep) for e in sym], dtype=object)
    Q, QD, QDD = random_state(m, (6,), seed=4)
    ref = _flat(lw.kinematics(lw.mechanisms.planar_3r(*lengths), Q, QD, QDD), (6,))
    np.testing.assert_allclose(S.lambdify((q, qd, qdd), subbed)(Q, QD, QDD), ref, rtol=1e-12, atol=1e-12)
    g = S.lambdify((q, qd, qdd, np.array([l1, l2, l3])), S.simplify(sym))
    np.testing.assert_allclose(g(Q, QD, QDD, lengths), ref, rtol=1e-12, atol=1e-12)
    with pytest.raises(InputError, match="l1"):
        S.lambdify((q, qd, qdd), sym)                            # the lengths are still free
