"""decoupled.systems.lqr: eqs. (24)–(28) against the closed form and the paper."""

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from decoupled.errors import InputError
from decoupled.scenarios import arm
from decoupled.systems.lqr import LqrController, LqrWeights, lqr_gain

CASES = [  # (q1, q2, r, I)
    (6.0e5, 2.0e4, 0.05, 0.4),     # the paper's 2R weights
    (6.0e8, 8.0e7, 0.05, 57.6),    # the 3R weights of scenarios.py
    (1.0, 1.0, 1.0, 1.0),          # K = [1, √3]
    (2.0e5, 0.0, 0.1, 1.1),        # no velocity weight
    (1.0e3, 5.0e2, 2.0, 72.0),
]


def closed_form(q1, q2, r, inertia):
    k1 = math.sqrt(q1 / r)
    return np.array([k1, math.sqrt(q2 / r + 2.0 * inertia * k1)])


@pytest.mark.parametrize("q1, q2, r, inertia", CASES)
def test_gain_is_the_closed_form(q1, q2, r, inertia):
    expected = closed_form(q1, q2, r, inertia)
    np.testing.assert_allclose(lqr_gain(LqrWeights(q1, q2, r), inertia), expected, rtol=1e-9)
    np.testing.assert_allclose(LqrController(LqrWeights(q1, q2, r), inertia).gain, expected,
                               rtol=1e-9)


@pytest.mark.parametrize("q1, q2, r, inertia", CASES)
def test_closed_form_solves_the_riccati_equation(q1, q2, r, inertia):
    # The oracle itself, against scipy's CARE (not Drake): K = R⁻¹ Bᵀ P.
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0 / inertia]])
    P = solve_continuous_are(A, B, np.diag([q1, q2]), np.array([[r]]))
    np.testing.assert_allclose((B.T @ P / r).ravel(), closed_form(q1, q2, r, inertia), rtol=1e-8)
    # The closed loop A − B K is Hurwitz.
    K = closed_form(q1, q2, r, inertia).reshape(1, 2)
    assert np.all(np.linalg.eigvals(A - B @ K).real < 0)


def test_paper_2r_gain_to_the_printed_digits():
    k = lqr_gain(arm("2r").lqr, arm("2r").design_inertia)
    assert (round(k[0], 2), round(k[1], 2)) == (3464.10, 634.64)


def test_paper_3r_gain_to_the_printed_digits():
    # The paper prints K = [109540, 40160] (five digits) without its weights.
    k = lqr_gain(arm("3r").lqr, arm("3r").design_inertia)
    assert (round(k[0], -1), round(k[1], -1)) == (109540.0, 40160.0)


def test_weights_matrices():
    w = LqrWeights(6.0e5, 2.0e4, 0.05)
    np.testing.assert_array_equal(w.Q, np.diag([6.0e5, 2.0e4]))
    np.testing.assert_array_equal(w.R, [[0.05]])


def test_controller_ports_and_feedthrough():
    c = LqrController(LqrWeights(6.0e5, 2.0e4, 0.05), 0.4)
    assert c.num_input_ports() == 2 and c.num_output_ports() == 1
    est, des = c.GetInputPort("estimated_state"), c.GetInputPort("desired_state")
    assert est.size() == 2 and des.size() == 2
    assert c.GetOutputPort("control").size() == 1
    assert c.num_continuous_states() == 0
    assert c.HasDirectFeedthrough(est.get_index(), 0)
    assert c.HasDirectFeedthrough(des.get_index(), 0)


@pytest.mark.parametrize("x, xd", [([0.0, 0.0], [0.0, 0.0]), ([0.1, -2.0], [0.15, 1.0]),
                                   ([1.5, 0.3], [1.2, 0.0])])
def test_controller_output_is_state_error_feedback(x, xd):
    q1, q2, r, inertia = 6.0e5, 2.0e4, 0.05, 0.4
    c = LqrController(LqrWeights(q1, q2, r), inertia)
    context = c.CreateDefaultContext()
    c.GetInputPort("estimated_state").FixValue(context, x)
    c.GetInputPort("desired_state").FixValue(context, xd)
    k1, k2 = closed_form(q1, q2, r, inertia)
    expected = k1 * (xd[0] - x[0]) + k2 * (xd[1] - x[1])
    assert c.GetOutputPort("control").Eval(context)[0] == pytest.approx(expected, rel=1e-9,
                                                                         abs=1e-9)


@pytest.mark.parametrize("r", [0.0, -0.05, math.nan, math.inf])
def test_rejects_r(r):
    with pytest.raises(InputError, match="LQR R must be positive"):
        LqrWeights(6.0e5, 2.0e4, r)


@pytest.mark.parametrize("q1, q2", [(-1.0, 2.0e4), (6.0e5, -1.0), (math.nan, 1.0), (1.0, math.inf)])
def test_rejects_q(q1, q2):
    with pytest.raises(InputError, match="LQR Q must be non-negative"):
        LqrWeights(q1, q2, 0.05)


def test_rejects_unpenalised_angle():
    with pytest.raises(InputError, match="q_position must be positive"):
        LqrWeights(0.0, 2.0e4, 0.05)


@pytest.mark.parametrize("inertia", [0.0, -0.4, math.nan])
def test_controller_rejects_design_inertia(inertia):
    with pytest.raises(InputError, match="design inertia must be positive"):
        LqrController(LqrWeights(6.0e5, 2.0e4, 0.05), inertia)
