"""decoupled.systems.mrac: eqs. (31)–(33) on a context."""

import math

import pytest

from decoupled.errors import InputError
from decoupled.systems.mrac import MracController, MracParameters

PARAMS = MracParameters(gamma=2.0, lam=50.0)


def controller_context(c, inertia_estimate, x, xd, acc):
    context = c.CreateDefaultContext()
    c.set_inertia_estimate(context, inertia_estimate)
    c.GetInputPort("estimated_state").FixValue(context, x)
    c.GetInputPort("desired_state").FixValue(context, xd)
    c.GetInputPort("desired_acceleration").FixValue(context, [acc])
    return context


def test_ports_state_and_feedthrough():
    c = MracController(PARAMS, 0.4)
    names = [c.get_input_port(i).get_name() for i in range(c.num_input_ports())]
    assert names == ["estimated_state", "desired_state", "desired_acceleration"]
    assert [c.get_input_port(i).size() for i in range(3)] == [2, 2, 1]
    control = c.GetOutputPort("control")
    estimate = c.GetOutputPort("inertia_estimate")
    assert control.size() == 1 and estimate.size() == 1
    for i in range(3):
        assert c.HasDirectFeedthrough(i, control.get_index())
        assert not c.HasDirectFeedthrough(i, estimate.get_index())
    assert c.num_continuous_states() == 1
    assert c.parameters == PARAMS


@pytest.mark.parametrize("design_inertia", [0.4, 57.6])
def test_estimate_starts_at_the_design_inertia(design_inertia):
    c = MracController(PARAMS, design_inertia)
    context = c.CreateDefaultContext()
    assert c.GetOutputPort("inertia_estimate").Eval(context)[0] == design_inertia
    assert c.inertia_estimate(context) == design_inertia
    # The state is Î/Î(0), O(1) whatever the arm, for the integrator's error control.
    assert context.get_continuous_state_vector().CopyToVector()[0] == 1.0


POINTS = [  # (Î, [θ, θ̇], [θd, θ̇d], θ̈d)
    (0.4, [0.0, 0.0], [0.0, 0.0], 2 * math.pi),
    (0.45, [0.101, 1.02], [0.1, 1.0], 2 * math.pi),
    (0.52, [0.78, 3.2], [0.785, 3.14], -2 * math.pi),
    (60.0, [1.0, 0.0], [1.0, 0.0], 0.0),
    (70.0, [1.2, -0.3], [1.19, -0.25], -2.0),
]


@pytest.mark.parametrize("gamma, lam", [(2.0, 50.0), (200.0, 50.0), (5.0, 30.0)])
@pytest.mark.parametrize("estimate, x, xd, acc", POINTS)
def test_control_and_update_law(gamma, lam, estimate, x, xd, acc):
    c = MracController(MracParameters(gamma, lam), 0.4)
    context = controller_context(c, estimate, x, xd, acc)
    e, e_dot = x[0] - xd[0], x[1] - xd[1]
    v = acc - 2 * lam * e_dot - lam**2 * e
    s = e_dot + lam * e
    assert c.GetOutputPort("control").Eval(context)[0] == pytest.approx(estimate * v, rel=1e-13,
                                                                          abs=1e-12)
    assert c.GetOutputPort("inertia_estimate").Eval(context)[0] == pytest.approx(estimate,
                                                                                 rel=1e-15)
    # d(Î/Î0)/dt = −γ v s / Î0.
    assert 0.4 * c.EvalTimeDerivatives(context).CopyToVector()[0] == pytest.approx(
        -gamma * v * s, rel=1e-13, abs=1e-12)


def test_perfect_tracking_is_a_fixed_point():
    # No error: u = Î θ̈d (the ideal torque when Î = I) and the estimate does not move.
    c = MracController(PARAMS, 0.5)
    context = controller_context(c, 0.5, [0.3, 2.0], [0.3, 2.0], 6.0)
    assert c.GetOutputPort("control").Eval(context)[0] == pytest.approx(3.0, rel=1e-15)
    assert c.EvalTimeDerivatives(context).CopyToVector()[0] == 0.0


def test_lagging_joint_raises_the_estimate():
    # Behind the reference while accelerating (e < 0, ė < 0, θ̈d > 0): v > 0, s < 0,
    # so dÎ/dt = −γ v s > 0 — too little torque means too small an estimate.
    c = MracController(PARAMS, 0.4)
    context = controller_context(c, 0.4, [0.099, 0.99], [0.1, 1.0], 2 * math.pi)
    assert c.EvalTimeDerivatives(context).CopyToVector()[0] > 0


@pytest.mark.parametrize("field, value", [("gamma", 0.0), ("gamma", -2.0), ("gamma", math.nan),
                                          ("lam", 0.0), ("lam", -50.0), ("lam", math.inf)])
def test_parameters_reject(field, value):
    kwargs = {"gamma": 2.0, "lam": 50.0, field: value}
    name = "gamma" if field == "gamma" else "lambda"
    with pytest.raises(InputError, match=f"MRAC {name} must be positive"):
        MracParameters(**kwargs)


@pytest.mark.parametrize("inertia", [0.0, -0.4, math.nan, math.inf])
def test_rejects_initial_estimate(inertia):
    with pytest.raises(InputError, match="MRAC initial inertia estimate must be positive"):
        MracController(PARAMS, inertia)
