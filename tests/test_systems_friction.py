"""decoupled.systems.friction: eq. (30), sign(0) = 0, and the Drake system."""

import math

import numpy as np
import pytest

from decoupled.errors import InputError
from decoupled.systems.friction import StribeckFriction, StribeckParameters

FC, FS, FV, VS, BETA = 3.40e-2, 4.60e-2, 3.68e-4, 10.68, 1.93  # the paper's 2R values


def test_defaults_are_the_papers_2r_coefficients():
    p = StribeckParameters()
    assert (p.coulomb, p.static, p.viscous, p.stribeck_velocity, p.exponent) == \
        (FC, FS, FV, VS, BETA)


# Values worked out by hand from eq. (30) at points where the Stribeck term is simple.
HAND = [
    (0.0, 0.0),                                             # sign(0) = 0
    (VS, FC + FS / math.e + FV * VS),                       # |v/vs|^β = 1
    (-VS, -(FC + FS / math.e + FV * VS)),
    (2 * VS, FC + FS * math.exp(-(2.0 ** BETA)) + FV * 2 * VS),
    (1e-12, FC + FS + FV * 1e-12),                          # breakaway: Fc + Fs
    (-1e-12, -(FC + FS) - FV * 1e-12),
    (500.0, FC + FV * 500.0),                               # exp(-(46.8)^1.93) underflows
    (-500.0, -(FC + FV * 500.0)),
]


@pytest.mark.parametrize("velocity, expected", HAND)
def test_torque_by_hand(velocity, expected):
    assert StribeckParameters().torque(velocity) == pytest.approx(expected, rel=1e-13, abs=0)


def test_torque_at_zero_is_exactly_zero():
    assert StribeckParameters().torque(0.0) == 0.0
    assert StribeckParameters().torque(-0.0) == 0.0


def test_large_velocity_tends_to_coulomb_plus_viscous():
    p = StribeckParameters()
    for v in (50.0, 80.0, 200.0):
        stribeck = FS * math.exp(-((v / VS) ** BETA))
        assert p.torque(v) - (FC + FV * v) == pytest.approx(stribeck, rel=1e-9, abs=1e-16)
    assert p.torque(50.0) - (FC + FV * 50.0) < 1e-9  # the Stribeck term has died out


def test_odd_symmetry_and_arrays():
    p = StribeckParameters()
    v = np.linspace(-40.0, 40.0, 81)
    tau = p.torque(v)
    assert isinstance(tau, np.ndarray) and tau.shape == v.shape
    np.testing.assert_array_equal(p.torque(-v), -tau)
    assert np.all(np.sign(tau) == np.sign(v))  # friction has the sign of the velocity
    assert isinstance(p.torque(1.0), float)


def test_stribeck_dip():
    # Static friction exceeds sliding friction: |τf| drops from Fc + Fs towards Fc, then
    # the viscous term makes it grow again.
    p = StribeckParameters()
    assert p.torque(1e-9) > p.torque(VS) > p.torque(3 * VS)
    assert p.torque(1000.0) > p.torque(3 * VS)


@pytest.mark.parametrize("factor", [0.0, 2.0, 30.0])
def test_scaled(factor):
    p = StribeckParameters()
    q = p.scaled(factor)
    assert (q.coulomb, q.static, q.viscous) == pytest.approx(
        (factor * FC, factor * FS, factor * FV))
    assert (q.stribeck_velocity, q.exponent) == (VS, BETA)   # not torques: unchanged
    for v in (-20.0, -0.3, 0.0, 0.7, 5.0, 60.0):
        assert q.torque(v) == pytest.approx(factor * p.torque(v), rel=1e-14, abs=1e-300)


@pytest.mark.parametrize("factor", [-1.0, math.nan, math.inf])
def test_scaled_rejects(factor):
    with pytest.raises(InputError, match="friction scale must be finite and non-negative"):
        StribeckParameters().scaled(factor)


@pytest.mark.parametrize("field", ["coulomb", "static", "viscous", "stribeck_velocity", "exponent"])
@pytest.mark.parametrize("value", [-1e-3, math.nan, math.inf])
def test_rejects_negative_or_non_finite_coefficients(field, value):
    with pytest.raises(InputError, match=f"friction {field} must be finite and non-negative"):
        StribeckParameters(**{field: value})


@pytest.mark.parametrize("field", ["stribeck_velocity", "exponent"])
def test_rejects_zero_stribeck_velocity_or_exponent(field):
    with pytest.raises(InputError, match="stribeck_velocity and exponent must be positive"):
        StribeckParameters(**{field: 0.0})


def test_zero_torque_coefficients_are_allowed():
    p = StribeckParameters(coulomb=0.0, static=0.0, viscous=0.0)
    assert p.torque(3.0) == 0.0


# ----------------------------------------------------------------- the system ---

def test_system_ports_and_feedthrough():
    system = StribeckFriction(StribeckParameters())
    assert system.num_input_ports() == 1 and system.num_output_ports() == 1
    assert system.velocity_port.get_name() == "velocity" and system.velocity_port.size() == 1
    assert system.friction_torque_port.get_name() == "friction_torque"
    assert system.friction_torque_port.size() == 1
    assert system.HasDirectFeedthrough(0, 0)
    assert system.num_continuous_states() == 0
    assert system.parameters == StribeckParameters()


@pytest.mark.parametrize("velocity, expected", HAND)
def test_system_output_by_hand(velocity, expected):
    system = StribeckFriction(StribeckParameters())
    context = system.CreateDefaultContext()
    system.velocity_port.FixValue(context, [velocity])
    assert system.friction_torque_port.Eval(context)[0] == pytest.approx(expected, rel=1e-13, abs=0)


def test_system_matches_torque_and_scales():
    p = StribeckParameters().scaled(30.0)
    system = StribeckFriction(p)
    context = system.CreateDefaultContext()
    for v in np.linspace(-25.0, 25.0, 51):
        system.velocity_port.FixValue(context, [v])
        assert system.friction_torque_port.Eval(context)[0] == pytest.approx(p.torque(v),
                                                                             rel=1e-14, abs=0)
