"""The LeafSystems on symbolic scalars: ToSymbolic() gives the float law in closed form.

Each float system and its ``ToSymbolic()`` copy are evaluated on the same
numbers (the symbolic one through ``Expression.Evaluate``); they must agree,
including at the nonsmooth points (zero velocity, zero error).
"""

import inspect
import math
import sys

import numpy as np
import pytest
from pydrake.common import cpp_template
from pydrake.symbolic import Expression, Variable
from pydrake.systems import scalar_conversion
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from decoupled.systems.friction import StribeckFriction, StribeckFriction_, StribeckParameters
from decoupled.systems.mrac import MracController, MracController_, MracParameters
from decoupled.systems.scalar import SCALARS, default_instantiation
from decoupled.systems.twisting import (
    TwistingController,
    TwistingController_,
    TwistingParameters,
)


def symbolic_inputs(system, sizes):
    """The symbolic copy of ``system``, its context and one Variable per input entry."""
    converted = system.ToSymbolic()
    context = converted.CreateDefaultContext()
    variables = []
    for port, size in enumerate(sizes):
        v = [Variable(f"u{port}_{i}") for i in range(size)]
        converted.get_input_port(port).FixValue(context, np.array([Expression(x) for x in v]))
        variables.append(v)
    return converted, context, variables


def evaluate(expression, variables, values):
    env = {v: float(x) for vs, xs in zip(variables, values, strict=True)
           for v, x in zip(vs, xs, strict=True)}
    return expression.Evaluate(env)


@pytest.mark.parametrize("velocity", [-12.0, -1e-3, 0.0, 2e-4, 7.5, 40.0])
def test_friction_symbolic_matches_float(velocity):
    p = StribeckParameters().scaled(3.0)
    system = StribeckFriction(p)
    converted, context, variables = symbolic_inputs(system, [1])
    expression = converted.get_output_port().Eval(context)[0]
    assert evaluate(expression, variables, [[velocity]]) == pytest.approx(
        p.torque_at(velocity), rel=1e-15, abs=0)
    assert converted.parameters == p


EPSILONS = (0.0, 0.5, 0.8)
ERRORS = [(8e-3, 1 / 32), (-8e-3, 1 / 32), (0.0, -0.2), (3e-4, 0.0), (0.0, 0.0), (-0.4, -3.0)]


@pytest.mark.parametrize("eps", EPSILONS)
@pytest.mark.parametrize("e1, e2", ERRORS)
def test_twisting_symbolic_matches_float(eps, e1, e2):
    system = TwistingController(TwistingParameters(1000.0, 1500.0, eps))
    converted, context, variables = symbolic_inputs(system, [2, 2])
    expression = converted.GetOutputPort("control").Eval(context)[0]
    xd = [0.3, -1.0]
    x = [xd[0] + e1, xd[1] + e2]
    expected = system.control_law(x[0] - xd[0], x[1] - xd[1])
    assert evaluate(expression, variables, [x, xd]) == pytest.approx(expected, rel=1e-14, abs=0)


def test_twisting_symbolic_has_the_same_sparsity():
    converted = TwistingController(TwistingParameters(1000.0, 1500.0, 0.8)).ToSymbolic()
    assert converted.HasDirectFeedthrough(0, 0) and converted.HasDirectFeedthrough(1, 0)


@pytest.mark.parametrize("estimate", [0.4, 0.55])
def test_mrac_symbolic_matches_float(estimate):
    params = MracParameters(gamma=2.0, lam=50.0)
    system = MracController(params, 0.4)
    converted, context, variables = symbolic_inputs(system, [2, 2, 1])
    state = Variable("relative_estimate")
    context.SetContinuousState([Expression(state)])
    values = [[0.11, 0.9], [0.1, 1.0], [6.28]]
    relative = estimate / 0.4
    env_values = [*values, [relative]]
    env_variables = [*variables, [state]]
    control = converted.GetOutputPort("control").Eval(context)[0]
    rate = converted.EvalTimeDerivatives(context).CopyToVector()[0]

    float_context = system.CreateDefaultContext()
    for port, value in enumerate(values):
        system.get_input_port(port).FixValue(float_context, value)
    system.set_inertia_estimate(float_context, estimate)
    expected_control = system.GetOutputPort("control").Eval(float_context)[0]
    expected_rate = system.EvalTimeDerivatives(float_context).CopyToVector()[0]
    assert evaluate(control, env_variables, env_values) == pytest.approx(expected_control,
                                                                         rel=1e-14)
    assert evaluate(rate, env_variables, env_values) == pytest.approx(expected_rate, rel=1e-14)
    # The inertia estimate output depends on the state only, in both.
    assert not converted.HasDirectFeedthrough(0, 1) and not system.HasDirectFeedthrough(0, 1)
    assert converted.initial_estimate == 0.4
    assert math.isfinite(expected_rate)


def _probe_template(name):
    """A fresh one-input TemplateSystem on SCALARS, defined in this module."""
    @TemplateSystem.define(name, T_list=SCALARS, scope=sys.modules[__name__])
    def template(T):
        class Impl(LeafSystem_[T]):
            def _construct(self, converter=None):
                LeafSystem_[T].__init__(self, converter)
                self.DeclareVectorInputPort("u", 1)

            def _construct_copy(self, other, converter=None):
                Impl._construct(self, converter=converter)
        return Impl
    return template


def test_default_instantiation_matches_pydrakes_without_inspecting_the_stack(monkeypatch):
    by_pydrake = _probe_template("ProbeA_")[None]
    original = cpp_template._get_module_from_stack

    def no_stack(*args, **kwargs):
        raise AssertionError("inspect.stack() called")
    monkeypatch.setattr(inspect, "stack", no_stack)
    ours = default_instantiation(_probe_template("ProbeB_"))
    assert cpp_template._get_module_from_stack is original
    for method in ("ToScalarType", "ToScalarTypeMaybe"):
        assert getattr(ours, method)._scope is getattr(by_pydrake, method)._scope \
            is scalar_conversion
    monkeypatch.undo()
    converted = ours().ToSymbolic()
    assert type(converted).__name__.startswith("ProbeB_")


def test_default_instantiation_restores_pydrake_after_an_error():
    @TemplateSystem.define("Broken_", T_list=SCALARS, scope=sys.modules[__name__])
    def broken(T):
        class Impl(LeafSystem_[T]):  # no _construct: pydrake refuses it
            pass
        return Impl
    original = cpp_template._get_module_from_stack
    with pytest.raises(RuntimeError, match="does not define `_construct`"):
        default_instantiation(broken)
    assert cpp_template._get_module_from_stack is original


@pytest.mark.parametrize("make, method, feedthrough", [
    (lambda: StribeckFriction(StribeckParameters()), "_calc_friction_torque", [True]),
    (lambda: TwistingController(TwistingParameters(1000.0, 1500.0, 0.8)), "_calc_control",
     [True, True]),
    (lambda: MracController(MracParameters(2.0, 50.0), 0.4), "_calc_control",
     [True, True, True]),
], ids=["friction", "twisting", "mrac"])
def test_build_finds_the_feedthrough_without_a_symbolic_copy(monkeypatch, make, method,
                                                             feedthrough):
    """The outputs declare what they depend on, so that Drake's Build does not
    evaluate a symbolic copy of the system to find its direct feedthrough
    (a millisecond of every loop's build)."""
    from pydrake.systems.framework import DiagramBuilder

    system = make()
    template = {"StribeckFriction": StribeckFriction_, "TwistingController": TwistingController_,
                "MracController": MracController_}[type(system).__name__.split("_")[0]]
    symbolic = template[Expression]
    calls = []
    original = getattr(symbolic, method)

    def counted(self, *args):
        calls.append(1)
        return original(self, *args)
    monkeypatch.setattr(symbolic, method, counted)
    builder = DiagramBuilder()
    builder.AddSystem(system)
    for i in range(system.num_input_ports()):
        builder.ExportInput(system.get_input_port(i))
    builder.ExportOutput(system.get_output_port(0))
    diagram = builder.Build()
    assert calls == []
    assert [diagram.HasDirectFeedthrough(i, 0) for i in range(system.num_input_ports())] \
        == feedthrough
