"""Two ways to run a :class:`~decoupled.loop.JointLoop`, with the same numbers.

* ``"diagram"``: Drake's ``Simulator`` on the loop's ``Diagram`` itself, the
  model that users read, test and render;
* ``"compiled"``: the same equations as one C++ system (:class:`decoupled.compiled.CompiledLoop`),
  which takes the same steps and gives the same results to the last bit, 3–5×
  faster;
* ``"native"``: the same equations compiled to machine code and integrated
  by Drake's integrator algorithms rewritten in C
  (:class:`decoupled.compiled.native.NativeLoop`): the compiled engine's
  steps and numbers (to 1e-9), faster again; needs a C compiler.

``"auto"`` (the default) is ``"native"`` where a C compiler is found, else
``"compiled"``: the numbers are the same either way, only the time differs;
the result names the engine that ran.

All return a :class:`LoopRun`; all advance through
:func:`decoupled.stepping.advance` (step budget, minimum step, finite state).
:func:`run_arm_loop` does the same for an arm's per-actuator loop, returning an
:class:`ArmRun`: compiled, :class:`decoupled.compiled.CompiledArmLoop` (the
``MultibodyPlant`` and one C++ system for everything else); native,
:class:`decoupled.compiled.native_arm.NativeArmLoop` (the plant's rigid-body
dynamics, read from the plant's tree, compiled with the rest).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from decoupled.compiled.arm_loop import CompiledArmLoop
from decoupled.compiled.joint_loop import RECORDED, CompiledLoop
from decoupled.compiled.reference import bang_bang_samples
from decoupled.errors import InputError
from decoupled.stepping import (
    DEFAULT_MAX_STEPS,
    DEFAULT_MAX_WALL_TIME,
    DivergenceBound,
    advance,
)

ENGINES = ("auto", "native", "compiled", "diagram")

STALE_CACHE_SCHEMES = ("runge_kutta5", "bogacki_shampine3")
"""Integrators that, in drake 1.51.1, restart a rejected error-controlled step
from stale caches: they restore the state through a live reference after only
``SetTime``, so outputs that depend on the state alone (a plant's ``state``
port) keep the rejected stage's values and the retry's first derivative is
wrong. A one-leaf compiled loop is immune (its derivatives depend on time and
state together); the Diagram is run with caching disabled under these schemes,
which then gives the compiled loop's numbers bit for bit (tests/test_compiled.py
pins both the bug and the workaround)."""


@dataclasses.dataclass(frozen=True)
class LoopRun:
    """What one run of a joint loop gives (SI units).

    Attributes:
        ise: ∫e²dt (rad²·s).
        joule: ∫τ²dt (N²·m²·s).
        max_torque: max |τ| (N·m), refined between steps.
        final_error: θ − θd at the end (rad).
        steps, derivative_evaluations: integrator statistics.
        wall_time: seconds spent advancing the simulator.
        signals: with ``record``, "time" (s) and each port of
            :data:`RECORDED` (rows × samples) at every step; else None.
    """

    ise: float
    joule: float
    max_torque: float
    final_error: float
    steps: int
    derivative_evaluations: int
    wall_time: float
    signals: dict | None = None


def check_engine(engine: str, config: SimulatorConfig | None = None) -> str:
    """``engine`` as the engine that will run ``config``: "auto" resolved to
    "native" where a C compiler is found and the native engine has the
    integrator, else "compiled"; InputError for an unknown engine, or
    "native" without a compiler or the integrator."""
    if engine not in ENGINES:
        raise InputError(f"unknown engine {engine!r}; choose " + ", ".join(ENGINES))
    if engine in ("auto", "native"):
        from decoupled.compiled import c_build, native

        reason = None if config is None else native.unsupported(config)
        if engine == "native":
            c_build.compiler()   # InputError naming what is missing
            if reason:
                raise InputError(reason)
        elif reason or not c_build.compiler_available():
            return "compiled"
        return "native"
    return engine


def run_loop(loop, *, engine: str = "compiled", duration: float, config: SimulatorConfig,
             record: bool = False, max_steps: int = DEFAULT_MAX_STEPS,
             max_wall_time: float = DEFAULT_MAX_WALL_TIME,
             what: str = "simulation") -> LoopRun:
    """Runs ``loop`` from its default state over [0, duration] (s).

    ``loop`` is a JointLoop, or for the native engine also a
    :class:`~decoupled.compiled.native.NativeLoop` compiled before.

    Raises:
        InputError: on an unknown engine, or a loop that cannot be compiled.
        SimulationError: as :func:`decoupled.stepping.advance`.
    """
    run = {"compiled": _run_compiled, "diagram": _run_diagram,
           "native": _run_native}[check_engine(engine, config)]
    return run(loop, duration=duration, config=config, record=record, max_steps=max_steps,
               max_wall_time=max_wall_time,
               what=what)


def _statistics(simulator) -> dict:
    integrator = simulator.get_integrator()
    return {"steps": integrator.get_num_steps_taken(),
            "derivative_evaluations": integrator.get_num_derivative_evaluations()}


def _split_errors(state, desired) -> tuple[np.ndarray, np.ndarray]:
    """(position errors, speed errors) from the stacked [positions; speeds]
    ([θ; θ̇] of a joint, [φ; φ̇] of an arm's actuators) and their desired values."""
    n = len(state) // 2
    return state[:n] - desired[:n], state[n:] - desired[n:]


def _diagram_errors(loop, state_port: str):
    """The tracking errors (positions, speeds) of a loop run as a Diagram, from
    its ``state_port`` ([θ; θ̇] or [φ; φ̇]) and "desired_state" ports."""
    def errors(root_context):
        own = loop.GetMyContextFromRoot(root_context)
        return _split_errors(loop.GetOutputPort(state_port).Eval(own),
                             loop.GetOutputPort("desired_state").Eval(own))
    return errors


def _compiled_errors(compiled, state_port: str):
    """The same errors of a compiled loop."""
    def errors(root_context):
        values = compiled.values(root_context, (state_port, "desired_state"))
        return _split_errors(values[state_port], values["desired_state"])
    return errors


def _diagram_simulator(loop, logged, config: SimulatorConfig):
    """A Simulator of ``loop`` alone in a Diagram, logging its ports ``logged``
    at every step, with ``config`` applied (and caching off for the schemes
    that restart rejected steps from stale caches)."""
    builder = DiagramBuilder()
    builder.AddNamedSystem("loop", loop)
    loggers = {port: LogVectorOutput(loop.GetOutputPort(port), builder) for port in logged}
    simulator = Simulator(builder.Build())
    ApplySimulatorConfig(config, simulator)
    if config.use_error_control and config.integration_scheme in STALE_CACHE_SCHEMES:
        simulator.get_mutable_context().DisableCaching()
    return simulator, loggers


def _run_diagram(loop, *, duration, config, record, max_steps, max_wall_time,
                 what) -> LoopRun:
    simulator, loggers = _diagram_simulator(loop, RECORDED if record else (), config)
    context = simulator.get_mutable_context()
    loop_context = loop.GetMyContextFromRoot(context)
    wall_time = advance(simulator, duration, max_steps=max_steps,
                        max_wall_time=max_wall_time, what=what,
                        check=DivergenceBound(loop.profile, _diagram_errors(loop, "state")))
    signals = None
    if record:
        logs = {port: logger.FindLog(context) for port, logger in loggers.items()}
        signals = {"time": logs["state"].sample_times().copy(),
                   **{port: log.data().copy() for port, log in logs.items()}}
    return LoopRun(ise=float(loop.GetOutputPort("ise").Eval(loop_context)[0]),
                   joule=float(loop.GetOutputPort("joule").Eval(loop_context)[0]),
                   max_torque=loop.max_torque(loop_context),
                   final_error=float(loop.GetOutputPort("tracking_error").Eval(loop_context)[0]),
                   wall_time=wall_time, signals=signals, **_statistics(simulator))


def _run_compiled(loop, *, duration, config, record, max_steps, max_wall_time,
                  what) -> LoopRun:
    compiled = CompiledLoop(loop, record=record)
    simulator = Simulator(compiled)
    ApplySimulatorConfig(config, simulator)
    context = simulator.get_mutable_context()
    compiled.set_initial_state(context)
    wall_time = advance(simulator, duration, max_steps=max_steps,
                        max_wall_time=max_wall_time, what=what,
                        check=DivergenceBound(loop.profile, _compiled_errors(compiled, "state")))
    return _flat_run(loop, compiled.values(context, _METRICS),
                     compiled.signals(context) if record else None,
                     max_torque=compiled.max_torque(context), wall_time=wall_time,
                     statistics=_statistics(simulator))


_METRICS = ("ise", "joule", "tracking_error")


def _flat_run(loop, values: dict, logged, *, max_torque: float, wall_time: float,
              statistics: dict) -> LoopRun:
    """The LoopRun of a compiled or native run: ``values`` of :data:`_METRICS`
    at the end, ``logged`` (times, rows of :data:`RECORDED` stacked) or None."""
    signals = None
    if logged is not None:
        times, data = logged
        signals, row = {"time": times.copy()}, 0
        for port in RECORDED:
            size = loop.GetOutputPort(port).size()
            signals[port] = data[row:row + size].copy()
            row += size
    return LoopRun(ise=float(values["ise"][0]), joule=float(values["joule"][0]),
                   max_torque=max_torque, final_error=float(values["tracking_error"][0]),
                   wall_time=wall_time, signals=signals, **statistics)


def _run_native(loop, *, duration, config, record, max_steps, max_wall_time,
                what) -> LoopRun:
    from decoupled.compiled.native import NativeLoop, NativeSimulator

    if isinstance(loop, NativeLoop):
        native, loop = loop, loop.joint_loop
        if record and native.recorded != RECORDED:
            raise InputError("this NativeLoop was compiled without record=True")
    else:
        native = NativeLoop(loop, record=record)
    simulator = NativeSimulator(native, config)
    wall_time = advance(simulator, duration, max_steps=max_steps,
                        max_wall_time=max_wall_time, what=what,
                        check=DivergenceBound(loop.profile, _compiled_errors(native, "state")))
    return _flat_run(loop, native.values(simulator.get_context(), _METRICS),
                     simulator.signals() if record else None,
                     max_torque=native.max_torque(simulator), wall_time=wall_time,
                     statistics=_statistics(simulator))


@dataclasses.dataclass(frozen=True)
class ArmRun:
    """What one run of an arm's closed loop gives (n actuators, N steps; SI units).

    Attributes:
        ise, joule, max_torque, final_error: per actuator.
        time: (N,) sample times (s); control: τφ (n × N, N·m); actuation: the
            plant's input (per Drake actuator × N, N·m); plant_state: [q; v]
            (× N, rad, rad/s); desired_state: [φd; φ̇d] (2n × N).
        steps, derivative_evaluations, wall_time: as LoopRun.
        engine: the engine that ran ("native", "compiled" or "diagram").
        engine_note: with engine "auto", why the native engine did not run
            the plant (or None).
    """

    ise: np.ndarray
    joule: np.ndarray
    max_torque: np.ndarray
    final_error: np.ndarray
    time: np.ndarray
    control: np.ndarray
    actuation: np.ndarray
    plant_state: np.ndarray
    desired_state: np.ndarray
    steps: int
    derivative_evaluations: int
    wall_time: float
    engine: str
    engine_note: str | None = None


_ARM_LOGGED = ("plant_state", "desired_state", "actuation")


def run_arm_loop(loop, *, engine: str = "auto", horizon: float,
                 config: SimulatorConfig, max_steps: int,
                 max_wall_time: float = DEFAULT_MAX_WALL_TIME, what: str) -> ArmRun:
    """Runs an arm's closed loop (an ArmLoop, or with the "diagram" engine any
    ArmDiagram) from rest at its reference's φ0 over [0, horizon] (s).

    ``engine``: "native" (:class:`~decoupled.compiled.native_arm.NativeArmLoop`:
    the plant's rigid-body dynamics compiled too), "compiled" (the plant and
    one C++ system for the rest), "diagram", or "auto" (the default): native
    where a C compiler is found and the native engine models the plant and
    has the integrator, else compiled — for a computed-torque loop (an
    InverseDynamicsController) its Diagram — with ``ArmRun.engine_note``
    saying why the plant was not run natively. The native engine's numbers are the
    compiled engine's to rounding (not bit for bit: Newton–Euler, composite
    bodies and Cholesky where the plant uses its articulated-body algorithm).

    Raises:
        InputError: on an unknown engine, or "native" where it cannot run.
        SimulationError: as :func:`decoupled.stepping.advance`.
    """
    resolved = check_engine(engine, config)
    # auto's other engine: the Diagram for a computed-torque loop, whose controller's
    # plant compiles to inverse-dynamics expressions too large to be worth it.
    fallback = "diagram" if _has_inverse_dynamics(loop) else "compiled"
    kwargs = dict(horizon=horizon, config=config, max_steps=max_steps,
                  max_wall_time=max_wall_time, what=what)
    if engine == "auto" and resolved == "compiled":
        return dataclasses.replace(_ARM_ENGINES[fallback](loop, **kwargs),
                                   engine_note=_not_native(config))
    if resolved == "native":
        from decoupled.compiled.c_build import BuildError
        from decoupled.compiled.native_arm import NativeArmLoop, NativeArmUnsupported

        try:
            native = NativeArmLoop(loop)
        except (NativeArmUnsupported, BuildError) as e:
            if engine == "native":
                raise
            run = _ARM_ENGINES[fallback]
            if isinstance(e, BuildError):
                warnings.warn(f"{e}; running the {fallback} engine instead", RuntimeWarning,
                              stacklevel=2)
                return run(loop, **kwargs)
            return dataclasses.replace(run(loop, **kwargs), engine_note=str(e))
        return _run_arm_native(native, **kwargs)
    return _ARM_ENGINES[resolved](loop, **kwargs)


def _not_native(config) -> str:
    """Why check_engine resolved "auto" to another engine than native."""
    from decoupled.compiled import c_build, native

    if not c_build.compiler_available():
        return "no C compiler for the native engine (install gcc or set CC)"
    return native.unsupported(config) or "the native engine cannot run this configuration"


def _has_inverse_dynamics(loop) -> bool:
    from pydrake.systems.controllers import InverseDynamicsController

    return any(isinstance(s, InverseDynamicsController) for s in loop.GetSystems())


def _run_arm_diagram(loop, *, horizon, config, max_steps, max_wall_time, what) -> ArmRun:
    simulator, loggers = _diagram_simulator(loop, _ARM_LOGGED, config)
    context = simulator.get_mutable_context()
    loop.set_initial_state(context)
    loop_context = loop.GetMyContextFromRoot(context)
    wall_time = advance(simulator, horizon, max_steps=max_steps,
                        max_wall_time=max_wall_time, what=what,
                        check=DivergenceBound(loop.reference.profiles,
                                              _diagram_errors(loop, "actuator_state")))
    logs = {name: logger.FindLog(context) for name, logger in loggers.items()}
    times, control = loop.torque_samples(context)
    value = lambda name: loop.GetOutputPort(name).Eval(loop_context).copy()  # noqa: E731
    return ArmRun(ise=value("ise"), joule=value("joule"), max_torque=loop.max_torque(context),
                  final_error=value("tracking_error"), time=times, control=control,
                  actuation=logs["actuation"].data().copy(),
                  plant_state=logs["plant_state"].data().copy(),
                  desired_state=logs["desired_state"].data().copy(),
                  wall_time=wall_time, engine="diagram", **_statistics(simulator))


def _run_arm_compiled(loop, *, horizon, config, max_steps, max_wall_time, what) -> ArmRun:
    compiled = CompiledArmLoop(loop, loop.plant)
    simulator = Simulator(compiled)
    ApplySimulatorConfig(config, simulator)
    context = simulator.get_mutable_context()
    loop_context = loop.CreateDefaultContext()
    loop.set_initial_state(loop_context)
    compiled.set_initial_state(context, loop_context)
    wall_time = advance(simulator, horizon, max_steps=max_steps,
                        max_wall_time=max_wall_time, what=what,
                        check=DivergenceBound(loop.reference.profiles,
                                              _compiled_errors(compiled, "actuator_state")))
    return _flat_arm_run(loop, compiled.signals(context), compiled.values(context, _METRICS),
                         max_torque=compiled.max_torque(context), wall_time=wall_time,
                         engine="compiled", statistics=_statistics(simulator))


def _run_arm_native(native, *, horizon, config, max_steps, max_wall_time, what) -> ArmRun:
    from decoupled.compiled.native import NativeSimulator

    loop = native.loop
    simulator = NativeSimulator(native, config, native.initial_state())
    wall_time = advance(simulator, horizon, max_steps=max_steps,
                        max_wall_time=max_wall_time, what=what,
                        check=DivergenceBound(loop.reference.profiles,
                                              _compiled_errors(native, "actuator_state")))
    return _flat_arm_run(loop, native.signals(simulator),
                         native.values(simulator.get_context(), _METRICS),
                         max_torque=native.max_torque(simulator), wall_time=wall_time,
                         engine="native", statistics=_statistics(simulator))


def _flat_arm_run(loop, signals: dict, values: dict, *, max_torque, wall_time: float,
                  engine: str, statistics: dict) -> ArmRun:
    """The ArmRun of a compiled or native run: its logged ``signals``, the
    metrics ``values`` at the end, the desired state at the logged times."""
    desired = np.array([bang_bang_samples(p, signals["time"]) for p in loop.reference.profiles])
    return ArmRun(ise=values["ise"], joule=values["joule"], max_torque=max_torque,
                  final_error=values["tracking_error"], time=signals["time"],
                  control=signals["control"], actuation=signals["actuation"],
                  plant_state=signals["plant_state"],
                  desired_state=np.concatenate([desired[:, 0], desired[:, 1]]),
                  wall_time=wall_time, engine=engine, **statistics)


_ARM_ENGINES = {"compiled": _run_arm_compiled, "diagram": _run_arm_diagram}
