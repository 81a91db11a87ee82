"""decoupled.systems.twisting: eq. (34) on a context."""

import math

import pytest

from decoupled.errors import InputError
from decoupled.systems.twisting import TwistingController, TwistingParameters

PAPER_2R = TwistingParameters(mu=1000.0, nu=1500.0, epsilon=0.8)


@pytest.mark.parametrize("eps, expected", [(0.0, 0.0), (0.5, 1.0 / 3.0), (0.8, 2.0 / 3.0),
                                           (0.99, 0.99 / 1.01)])
def test_position_exponent(eps, expected):
    assert TwistingParameters(1.0, 2.0, eps).position_exponent == pytest.approx(expected, rel=1e-15)


# Hand values. ε = 0.8: |e1|^(2/3) with e1 = 8e-3 is 4e-2; |e2|^0.8 with e2 = 1/32 is 1/16.
# ε = 0.5: |e1|^(1/3) with e1 = 8e-3 is 0.2; |e2|^0.5 with e2 = 0.04 is 0.2.
HAND = [
    (0.8, 8e-3, 1 / 32, -1000 / 16 - 1500 * 4e-2),
    (0.8, -8e-3, 1 / 32, -1000 / 16 + 1500 * 4e-2),
    (0.8, -8e-3, -1 / 32, 1000 / 16 + 1500 * 4e-2),
    (0.8, 0.0, 1 / 32, -1000 / 16),                 # e1 = 0
    (0.8, 8e-3, 0.0, -1500 * 4e-2),                 # e2 = 0
    (0.8, 0.0, 0.0, 0.0),                           # at the origin
    (0.5, 8e-3, 0.04, -1000 * 0.2 - 1500 * 0.2),
    (0.5, -8e-3, 0.04, -1000 * 0.2 + 1500 * 0.2),
    (0.0, 0.3, -2.0, 1000 - 1500),                  # ε = 0: classical twisting, ±μ ± ν
    (0.0, -1e-9, 1e-9, -1000 + 1500),
    (0.0, 0.0, 5.0, -1000),                         # sign(0) = 0
    (0.0, 0.0, 0.0, 0.0),
]


@pytest.mark.parametrize("eps, e1, e2, expected", HAND)
def test_control_law_by_hand(eps, e1, e2, expected):
    c = TwistingController(TwistingParameters(1000.0, 1500.0, eps))
    assert c.control_law(e1, e2) == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("e1, e2", [(1e-3, 2e-2), (-0.4, 3.0), (2e-6, -1e-7)])
def test_odd_symmetry(e1, e2):
    c = TwistingController(PAPER_2R)
    assert c.control_law(-e1, -e2) == -c.control_law(e1, e2)


def test_continuous_at_zero_error_for_positive_epsilon():
    c = TwistingController(PAPER_2R)
    assert abs(c.control_law(1e-15, 1e-15)) < 1e-5
    assert abs(c.control_law(-1e-15, 1e-15)) < 1e-5


def test_ports_and_feedthrough():
    c = TwistingController(PAPER_2R)
    assert c.num_input_ports() == 2 and c.num_output_ports() == 1
    assert c.GetInputPort("estimated_state").size() == 2
    assert c.GetInputPort("desired_state").size() == 2
    assert c.GetOutputPort("control").size() == 1
    assert c.num_continuous_states() == 0
    assert c.HasDirectFeedthrough(0, 0) and c.HasDirectFeedthrough(1, 0)
    assert c.parameters == PAPER_2R


@pytest.mark.parametrize("x, xd", [([0.1, 1.0], [0.1, 1.0]), ([0.092, 0.98], [0.1, 1.0 + 1 / 32]),
                                   ([1.57, 0.0], [1.5708, 0.01])])
def test_output_on_context(x, xd):
    c = TwistingController(PAPER_2R)
    context = c.CreateDefaultContext()
    c.GetInputPort("estimated_state").FixValue(context, x)
    c.GetInputPort("desired_state").FixValue(context, xd)
    e1, e2 = x[0] - xd[0], x[1] - xd[1]
    expected = (-1000.0 * math.copysign(abs(e2) ** 0.8, e2) if e2 else 0.0) \
        - (1500.0 * math.copysign(abs(e1) ** (2 / 3), e1) if e1 else 0.0)
    assert c.GetOutputPort("control").Eval(context)[0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("mu, nu", [(1000.0, 1000.0), (1500.0, 1000.0)])
def test_rejects_nu_not_above_mu(mu, nu):
    with pytest.raises(InputError, match="twisting needs nu > mu"):
        TwistingParameters(mu, nu, 0.8)


@pytest.mark.parametrize("eps", [-0.1, 1.0, 1.5])
def test_rejects_epsilon(eps):
    with pytest.raises(InputError, match=r"twisting epsilon must be in \[0, 1\)"):
        TwistingParameters(1000.0, 1500.0, eps)


@pytest.mark.parametrize("mu", [0.0, -1000.0])
def test_rejects_non_positive_mu(mu):
    with pytest.raises(InputError, match="twisting mu must be positive"):
        TwistingParameters(mu, 1500.0, 0.8)


@pytest.mark.parametrize("mu, nu, eps", [(math.nan, 1500.0, 0.8), (1000.0, math.inf, 0.8),
                                         (1000.0, 1500.0, math.nan)])
def test_rejects_non_finite(mu, nu, eps):
    with pytest.raises(InputError, match="must be finite"):
        TwistingParameters(mu, nu, eps)
