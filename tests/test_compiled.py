"""decoupled.compiled: a JointLoop compiled into one C++ system gives the Diagram's numbers.

The compiled loop is built from the loop's own subsystems, so these tests
hold it to the Diagram on every controller — lead (both rules), LQR, MRAC,
twisting, and Drake's PidController as a controller the compile step has
never been told about — with and without friction: the same derivatives on
a context (bitwise), the same steps, and ISE, Joule and max torque within
1e-9 (in practice identical).
"""

import math

import numpy as np
import pytest
from pydrake.symbolic import Evaluate, Variable
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ZeroOrderHold

from decoupled.compiled import CompiledLoop, FlatDiagram
from decoupled.compiled.guards import BOUND, bounded
from decoupled.compiled.reference import bang_bang_expressions
from decoupled.controllers import LeadParameters, build_controller
from decoupled.engines import run_loop
from decoupled.errors import InputError, SimulationError
from decoupled.loop import JointLoop
from decoupled.scenarios import PAPER_PROFILE, arm
from decoupled.simulation import default_simulator_config, fixed_step_config, simulate
from decoupled.systems.bang_bang import BangBangProfile, BangBangSource
from decoupled.systems.lqr import lqr_gain
from decoupled.systems.mrac import MracParameters

PAPER = arm("2r")
FRICTION = PAPER.friction
SHORT = BangBangProfile(0.2, 1.1, 0.4)


def pid_with_lqr_gains(design_inertia):
    """Drake's PidController with the LQR's K as kp, kd (and an integral term)."""
    k1, k2 = lqr_gain(PAPER.lqr, design_inertia)
    return PidController(kp=[k1], ki=[0.2 * k1], kd=[k2])


CONTROLLERS = {
    "lead": lambda i: build_controller(PAPER.lead, i),
    "lead_textbook": lambda i: build_controller(LeadParameters(50.0, 60.0, rule="textbook"), i),
    "lqr": lambda i: build_controller(PAPER.lqr, i),
    "mrac": lambda i: build_controller(PAPER.mrac, i),
    "twisting": lambda i: build_controller(PAPER.twisting, i),
    "pid": pid_with_lqr_gains,
}


def loop_of(name, friction=None, profile=PAPER_PROFILE, plant_inertia=0.5):
    return JointLoop(CONTROLLERS[name](0.4), plant_inertia=plant_inertia, profile=profile,
                     friction=friction)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
@pytest.mark.parametrize("friction", [None, FRICTION], ids=["frictionless", "friction"])
def test_derivatives_match_the_diagram_bitwise(name, friction):
    # Drake's PidController sums three terms, which its symbolic form orders its own way:
    # equal to rounding there; bitwise for the project's systems and Drake's linear ones.
    same = np.array_equal if name != "pid" else (
        lambda a, b: np.allclose(a, b, rtol=1e-14, atol=0))
    loop = loop_of(name, friction)
    compiled = CompiledLoop(loop)
    flat = compiled.flat
    context = loop.CreateDefaultContext()
    x0 = context.get_continuous_state_vector().CopyToVector()
    rng = np.random.default_rng(7)
    for t in [0.0, 0.25, 0.5, 0.73, 1.0, 1.2]:
        x = x0 + rng.normal(scale=0.05, size=x0.size)
        context.SetTime(t)
        context.SetContinuousState(x)
        expected = loop.EvalTimeDerivatives(context).CopyToVector()
        env = dict(zip(flat.state, x, strict=False))
        env[flat.time] = t
        assert same(Evaluate(np.array(flat.dynamics), env).ravel(), expected)
        for port in ("control", "tracking_error", "ise", "joule", "state", "desired_state"):
            assert same(Evaluate(flat.output(port), env).ravel(),
                        loop.GetOutputPort(port).Eval(context)), port


# RK5 rejects steps here, which is where the Diagram needs its caching off (engines).
CONFIGS = {"rk3": default_simulator_config(),
           "rk5": SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-5,
                                  max_step_size=1e-2, use_error_control=True),
           "euler": fixed_step_config(1e-4, "explicit_euler")}


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
@pytest.mark.parametrize("friction", [None, FRICTION], ids=["frictionless", "friction"])
@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_runs_match_the_diagram(name, friction, config):
    runs = {engine: run_loop(loop_of(name, friction, SHORT), engine=engine, duration=SHORT.t_f,
                             config=CONFIGS[config], record=True)
            for engine in ("diagram", "compiled")}
    diagram, compiled = runs["diagram"], runs["compiled"]
    assert compiled.steps == diagram.steps
    for metric in ("ise", "joule", "max_torque", "final_error"):
        assert getattr(compiled, metric) == pytest.approx(getattr(diagram, metric), rel=1e-9,
                                                          abs=1e-300), metric
    # Drake's PidController rounds its sum differently in C++ and as an expression
    # (an ulp); friction's switch at zero speed, at the start, amplifies that to
    # ~1e-9 of the trace, while the metrics still agree to 1e-11.
    trace_tolerance = 1e-8 if name == "pid" and friction is not None else 1e-9
    for port in ("time", "state", "desired_state", "control"):
        scale = np.max(np.abs(diagram.signals[port]))
        assert np.allclose(compiled.signals[port], diagram.signals[port], rtol=0,
                           atol=trace_tolerance * scale), port


def test_drake_restarts_a_rejected_step_from_stale_caches():
    """Pins the drake 1.51.1 behaviour behind engines.STALE_CACHE_SCHEMES: after a
    rejected step the integrator does SetTime(t0) and writes x0 through a live
    reference; a Diagram's state-only outputs keep the rejected stage's values.
    If this starts failing, Drake fixed it and the workaround can go."""
    loop = loop_of("lead")
    context = loop.CreateDefaultContext()
    x0 = context.get_continuous_state_vector().CopyToVector()
    state = context.get_mutable_continuous_state_vector()   # the integrator's live reference
    context.SetTime(0.004)
    context.SetContinuousState(x0 + 0.01)
    loop.EvalTimeDerivatives(context)
    context.SetTime(0.001)
    state.SetFromVector(x0)
    stale = loop.EvalTimeDerivatives(context).CopyToVector()
    fresh = loop.CreateDefaultContext()
    fresh.SetTime(0.001)
    assert not np.array_equal(stale, loop.EvalTimeDerivatives(fresh).CopyToVector())


@pytest.mark.parametrize("robot", ["2r", "3r"])
@pytest.mark.parametrize("controller", ["lead", "lqr", "mrac", "twisting"])
def test_simulate_paper_rows_on_both_engines(robot, controller):
    a = arm(robot)
    kwargs = dict(controller=a.controller(controller), plant_inertia=a.uncertain_inertia,
                  design_inertia=a.design_inertia, friction=a.friction)
    compiled = simulate(**kwargs, engine="compiled")
    diagram = simulate(**kwargs, engine="diagram")
    assert compiled.parameters["engine"] == "compiled"
    assert diagram.parameters["engine"] == "diagram"
    for metric in ("ise", "joule", "max_torque"):
        assert getattr(compiled, metric) == pytest.approx(getattr(diagram, metric), rel=1e-9)


@pytest.mark.parametrize("profile", [PAPER_PROFILE, SHORT, BangBangProfile(1.0, -0.5, 2.0)])
def test_reference_is_the_trajectory_source_bitwise(profile):
    t = Variable("t")
    desired_state, desired_acceleration = bang_bang_expressions(profile, t)
    source = BangBangSource(profile)
    context = source.CreateDefaultContext()
    times = np.concatenate([np.linspace(-0.1, 1.2 * profile.t_f, 997),
                            [0.0, 0.5 * profile.t_f, profile.t_f]])
    for time in times:
        context.SetTime(time)
        expected = np.concatenate([source.desired_state_port.Eval(context),
                                   source.desired_acceleration_port.Eval(context)])
        got = [e.Evaluate({t: time}) for e in desired_state + desired_acceleration]
        assert np.array_equal(got, expected), time


def test_initial_state_is_the_loops():
    loop = loop_of("mrac")
    context = loop.CreateDefaultContext()
    controller = loop.GetSubsystemByName("controller")
    controller.set_inertia_estimate(loop.GetMutableSubsystemContext(controller, context), 0.45)
    flat = CompiledLoop(loop).flat
    x0 = flat.initial_state(context)
    assert np.array_equal(x0, context.get_continuous_state_vector().CopyToVector())
    assert next(v.get_name() for v in flat.state) == "controller_x0"


# ------------------------------------------------------------ what cannot compile ---

class PythonController(LeafSystem):
    """A controller on floats only (no TemplateSystem)."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorInputPort("estimated_state", 2)
        self.DeclareVectorInputPort("desired_state", 2)
        self.DeclareVectorOutputPort("control", 1, lambda context, out: out.SetAtIndex(0, 0.0))


class SampledController(Diagram):
    """A PID behind a zero-order hold: discrete state."""

    def __init__(self):
        super().__init__()
        builder = DiagramBuilder()
        pid = builder.AddSystem(PidController([1.0], [0.0], [0.1]))
        hold = builder.AddSystem(ZeroOrderHold(1e-3, 1))
        builder.Connect(pid.get_output_port(), hold.get_input_port())
        builder.ExportInput(pid.get_input_port_estimated_state(), "estimated_state")
        builder.ExportInput(pid.get_input_port_desired_state(), "desired_state")
        builder.ExportOutput(hold.get_output_port(), "control")
        builder.BuildInto(self)


@pytest.mark.parametrize("controller, match", [
    (PythonController, "does not support symbolic scalars"),
    (SampledController, "has discrete or abstract state"),
])
def test_a_loop_that_cannot_compile_is_refused_by_name(controller, match):
    loop = JointLoop(controller(), plant_inertia=0.4, profile=PAPER_PROFILE)
    with pytest.raises(InputError, match=match):
        CompiledLoop(loop)
    # ... and the Diagram still runs it.
    assert run_loop(loop, engine="diagram", duration=0.01,
                    config=default_simulator_config()).steps > 0


def test_flat_diagram_names_an_unconnected_input():
    builder = DiagramBuilder()
    builder.AddNamedSystem("pid", PidController([1.0], [0.0], [0.1]))
    diagram = builder.Build()
    with pytest.raises(InputError, match=r"input 'estimated_state' of subsystem 'pid'.*"
                       "is not connected"):
        FlatDiagram(diagram, time=Variable("t")).subsystem_output(
            diagram.GetSubsystemByName("pid"), 0)


def test_unknown_engine_is_an_input_error():
    with pytest.raises(InputError,
                       match="unknown engine 'fast'; choose auto, native, compiled, diagram"):
        simulate(controller=PAPER.lqr, plant_inertia=0.4, engine="fast")


# ------------------------------------------------------------------- runaways ---

@pytest.mark.parametrize("value, expected", [(1.5, 1.5), (-2.0, -2.0), (math.inf, BOUND),
                                             (-math.inf, -BOUND), (1e305, BOUND)])
def test_bounded(value, expected):
    x = Variable("x")
    assert bounded(x * 1.0).Evaluate({x: value}) == expected


def test_bounded_maps_nan_to_the_bound():
    x, y = Variable("x"), Variable("y")
    assert bounded(x * y).Evaluate({x: math.inf, y: 0.0}) == BOUND   # inf · 0 = NaN


@pytest.mark.parametrize("kwargs", [
    # The adaptation rate overflows at t = 0 (inf · 0 = NaN): the Diagram's MRAC raises;
    # compiled, the bounded derivative drives error control to its minimum step.
    dict(controller=MracParameters(gamma=1e308, lam=50.0), plant_inertia=0.5, design_inertia=0.4),
    dict(controller=LeadParameters(gain=1e20), plant_inertia=0.4),
    dict(controller=PAPER.lqr, plant_inertia=0.4, config=fixed_step_config(5e-3, "explicit_euler")),
])
def test_runaways_fail_fast_on_the_compiled_engine(kwargs):
    with pytest.raises(SimulationError, match="diverged"):
        simulate(**kwargs)


def test_step_budget_on_the_compiled_engine():
    with pytest.raises(SimulationError, match=r"gave up after \d+ integrator steps \(budget "
                       r"1000, --max-steps\)"):
        simulate(controller=PAPER.twisting, plant_inertia=0.4, max_steps=1000)
    with pytest.raises(SimulationError, match=r"needs at least 100 steps of at most 0\.01 s"):
        simulate(controller=PAPER.twisting, plant_inertia=0.4, max_steps=50)
