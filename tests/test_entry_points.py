"""The API boundary's remaining holes of issue 13, item 7: a mapping whose values do not broadcast, a model
or Kinematics that is None, np.matrix and masked arrays — one behaviour on every engine."""

import importlib.util

import numpy as np
import pytest

import linkwork as lw

ENGINES = ["numpy", "generic", "auto"] if importlib.util.find_spec("numba") else ["numpy", "auto"]

ARM = lw.mechanisms.planar_3r(1.0, 0.7, 0.4)
N = 3000                                              # above the auto rule's threshold: a compiled engine


@pytest.mark.parametrize("engine", ENGINES)
def test_mappings_that_do_not_broadcast(engine):
    bad = {"theta1": np.zeros(2), "theta2": np.zeros(3), "theta3": 0.0}
    with pytest.raises(lw.InputError, match=r"do not broadcast.*theta1 \(2,\), theta2 \(3,\)"):
        lw.kinematics(ARM, bad, engine=engine)
    with pytest.raises(lw.InputError, match="qd: the values' shapes do not broadcast"):
        lw.kinematics(ARM, np.zeros((2, 3)), {"theta1": np.zeros(4), "theta2": np.zeros(5), "theta3": 0.0},
                      engine=engine)
    good = {"theta1": np.linspace(0, 1, N), "theta2": 0.3, "theta3": np.zeros((1, N))}
    kin = lw.kinematics(ARM, good, engine=engine)
    want = lw.kinematics(ARM, np.stack([np.linspace(0, 1, N), np.full(N, 0.3), np.zeros(N)], -1)[None])
    np.testing.assert_allclose(kin.p_WB, want.p_WB, atol=1e-12)


@pytest.mark.parametrize("call", [
    lambda: lw.kinematics(None, [0.0, 0.0, 0.0]),
    lambda: lw.joint_vector(None, [0.0, 0.0, 0.0]),
    lambda: lw.jacobian_bias(None, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    lambda: lw.point_kinematics(None, "tool", [0.0, 0.0, 0.0]),
    lambda: lw.frame_kinematics(None, "tool"),
    lambda: lw.merge_fixed(None),
    lambda: lw.kinematics("planar_3r", [0.0, 0.0, 0.0]),
], ids=["kinematics", "joint_vector", "jacobian_bias", "point_kinematics", "frame_kinematics", "merge_fixed",
        "a-name"])
def test_none_for_the_model_is_the_librarys_error(call):
    with pytest.raises(lw.LinkworkError, match="must be"):
        call()


@pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")
@pytest.mark.parametrize("engine", ENGINES)
def test_np_matrix_reads_as_its_array(engine):
    q = np.random.default_rng(0).uniform(-1, 1, (N, 3))
    kin = lw.kinematics(ARM, np.matrix(q), np.matrix(q), engine=engine)
    ref = lw.kinematics(ARM, q, q, engine="numpy")
    assert type(kin.p_WB) is np.ndarray and kin.p_WB.shape == ref.p_WB.shape
    np.testing.assert_allclose(kin.p_WB, ref.p_WB, atol=1e-12)
    np.testing.assert_allclose(kin.v_WB_B, ref.v_WB_B, atol=1e-12)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("which", ["q", "qd"])
def test_masked_arrays_are_refused_by_every_engine_first_call_or_not(engine, which):
    m = np.ma.masked_array(np.ones((N, 3)), np.zeros((N, 3), bool))
    m.mask[7, 1] = True
    plain = np.ones((N, 3))
    for _ in range(2):                                 # a warm-up does not change the answer
        with pytest.raises(lw.InputError, match="masked array"):
            lw.kinematics(ARM, m if which == "q" else plain, m if which == "qd" else plain, engine=engine)
        lw.kinematics(ARM, plain, plain, engine=engine)


def test_masked_arrays_are_refused_by_sweeps_too():
    m = np.ma.masked_array(np.zeros((3, 3)), np.eye(3))
    for call in (lambda: lw.sweep(ARM, m, progress=False),
                 lambda: lw.sweep(ARM, {"theta1": m[:, 0], "theta2": 0.0, "theta3": 0.0}, progress=False),
                 lambda: lw.sweep(ARM, np.zeros((3, 3)), qd=m, progress=False)):
        with pytest.raises(lw.InputError, match="masked array"):
            call()
    assert lw.sweep(ARM, m.filled(0.0), progress=False).n == 3


def test_loop_entry_points_refuse_what_is_not_a_mechanism_or_a_solution():
    import linkwork as lw
    from linkwork.errors import InputError
    from linkwork.loops.singularities import classify_singularity, rate_uncertainty
    from linkwork.mechanisms.parallel import four_bar
    m = four_bar(4.0, 1.0, 3.0, 3.5)
    sol = lw.solve(m, {"theta2": 0.5})
    for call, word in [(lambda: classify_singularity(None, sol.q_tree), "Mechanism"),
                       (lambda: rate_uncertainty("m", sol.q_tree), "Mechanism"),
                       (lambda: lw.mobility(None), "Mechanism"),
                       (lambda: lw.loops.motion(None, {"theta2": 1.0}), "LoopSolution"),
                       (lambda: lw.solve(m, {"theta2": np.ma.masked_array([0.5, 0.7], [False, True])}), "masked"),
                       (lambda: lw.solve(m, {"theta2": np.array([0.5, 0.6])}, guess={"phi3": np.zeros(3)}),
                        "does not broadcast")]:
        with pytest.raises(InputError, match=word):
            call()
