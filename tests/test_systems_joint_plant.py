"""decoupled.systems.joint_plant: I θ̈ = u − τf(θ̇) on a context."""

import math

import numpy as np
import pytest

from decoupled.errors import InputError
from decoupled.systems.friction import StribeckParameters
from decoupled.systems.joint_plant import JointPlant, check_inertia, double_integrator


@pytest.mark.parametrize("value", [0.4, 57.6, 3, np.float64(1.3)])
def test_check_inertia_accepts(value):
    out = check_inertia(value)
    assert isinstance(out, float) and out == float(value)


@pytest.mark.parametrize("value, match", [
    (0.0, "inertia must be positive and finite"),
    (-0.4, "inertia must be positive and finite"),
    (math.nan, "inertia must be positive and finite"),
    (math.inf, "inertia must be positive and finite"),
    ("heavy", "inertia must be a number"),
    (None, "inertia must be a number"),
])
def test_check_inertia_rejects(value, match):
    with pytest.raises(InputError, match=match):
        check_inertia(value)


def test_check_inertia_names_what():
    with pytest.raises(InputError, match="design inertia must be positive"):
        check_inertia(-1.0, "design inertia")


@pytest.mark.parametrize("inertia", [0.4, 72.0])
def test_double_integrator_is_eqs_6_to_8(inertia):
    system = double_integrator(inertia)
    np.testing.assert_array_equal(system.A(), [[0.0, 1.0], [0.0, 0.0]])
    np.testing.assert_allclose(system.B(), [[0.0], [1.0 / inertia]], rtol=1e-15)
    np.testing.assert_array_equal(system.C(), np.eye(2))
    np.testing.assert_array_equal(system.D(), np.zeros((2, 1)))
    assert not system.HasDirectFeedthrough(0, 0)


def plant_context(plant, theta, theta_dot, u):
    context = plant.CreateDefaultContext()
    context.SetContinuousState([theta, theta_dot])
    plant.GetInputPort("control").FixValue(context, [u])
    return context


def test_frictionless_ports():
    plant = JointPlant(0.5)
    assert plant.num_input_ports() == 1 and plant.GetInputPort("control").size() == 1
    assert plant.num_output_ports() == 1 and plant.GetOutputPort("state").size() == 2
    assert not plant.HasOutputPort("friction_torque")
    assert plant.num_continuous_states() == 2
    assert not plant.HasDirectFeedthrough(0, 0)
    assert plant.inertia == 0.5


def test_friction_ports():
    plant = JointPlant(0.5, StribeckParameters())
    assert plant.GetOutputPort("friction_torque").size() == 1
    state = plant.GetOutputPort("state").get_index()
    friction = plant.GetOutputPort("friction_torque").get_index()
    # Friction depends on the velocity (a state), never directly on u.
    assert not plant.HasDirectFeedthrough(0, state)
    assert not plant.HasDirectFeedthrough(0, friction)


@pytest.mark.parametrize("inertia", [0.4, 72.0])
@pytest.mark.parametrize("theta, theta_dot, u",
                         [(0.0, 0.0, 2.5), (1.2, -3.0, -7.0), (-0.5, 4.0, 0.0)])
def test_frictionless_derivatives(inertia, theta, theta_dot, u):
    plant = JointPlant(inertia)
    context = plant_context(plant, theta, theta_dot, u)
    np.testing.assert_array_equal(plant.GetOutputPort("state").Eval(context), [theta, theta_dot])
    xdot = plant.EvalTimeDerivatives(context).CopyToVector()
    np.testing.assert_allclose(xdot, [theta_dot, u / inertia], rtol=1e-15, atol=0)


def hand_friction(v, scale=1.0):
    if v == 0.0:
        return 0.0
    fc, fs, fv, vs, beta = 3.40e-2, 4.60e-2, 3.68e-4, 10.68, 1.93
    return scale * ((fc + fs * math.exp(-abs(v / vs) ** beta)) * math.copysign(1.0, v) + fv * v)


@pytest.mark.parametrize("scale", [1.0, 30.0])
@pytest.mark.parametrize("theta_dot", [0.0, 1e-9, 0.8, 10.68, -2.5, 60.0])
@pytest.mark.parametrize("u", [0.0, 3.0, -1.0])
def test_friction_opposes_motion(scale, theta_dot, u):
    inertia = 0.5
    plant = JointPlant(inertia, StribeckParameters().scaled(scale))
    context = plant_context(plant, 0.3, theta_dot, u)
    tau_f = hand_friction(theta_dot, scale)
    assert plant.GetOutputPort("friction_torque").Eval(context)[0] == pytest.approx(
        tau_f, rel=1e-13, abs=0)
    xdot = plant.EvalTimeDerivatives(context).CopyToVector()
    assert xdot[0] == theta_dot
    assert xdot[1] == pytest.approx((u - tau_f) / inertia, rel=1e-13, abs=1e-300)
    if u == 0.0 and theta_dot != 0.0:
        assert math.copysign(1.0, xdot[1]) == -math.copysign(1.0, theta_dot)  # decelerates


def test_at_rest_friction_is_zero():
    # sign(0) = 0: a resting joint feels no friction, so it accelerates at u / I.
    plant = JointPlant(0.4, StribeckParameters())
    context = plant_context(plant, 0.0, 0.0, 0.01)
    assert plant.EvalTimeDerivatives(context).CopyToVector()[1] == pytest.approx(0.01 / 0.4)


@pytest.mark.parametrize("inertia", [0.0, -1.0, math.nan, math.inf])
def test_plant_rejects_inertia(inertia):
    with pytest.raises(InputError, match="plant inertia must be positive"):
        JointPlant(inertia)
