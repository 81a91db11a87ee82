"""Simulate one decoupled joint under one controller and collect the metrics.

``simulate(...)`` builds the closed loop (:class:`decoupled.loop.JointLoop`),
runs it over the reference's duration — by default its equations compiled
to machine code and integrated by Drake's integrator algorithms in C where a
C compiler is found, else compiled into one C++ system run by Drake's
``Simulator``; the same steps and numbers either way
(:mod:`decoupled.engines`) — and reads ISE, Joule effect and maximum torque.
A native loop is kept for the next 32 calls with the same loop
(:func:`native_loop`), so a repeated run costs its integration only.

Integrator: by default each controller's own error-controlled setting
(:mod:`decoupled.integration`), chosen by a convergence study against an
independent reference so that ISE, Joule and max torque are within 5e-4 on its loops.
The reference declares timed events at its switching instants, so steps
land exactly on them; between them the loop is smooth except for the
twisting law at zero error, which is continuous but not Lipschitz (error
control then takes small steps near the zero crossings; it still converges,
see the tests). We measured Drake's ``radau3`` to be unreliable here (step
counts that grow and shrink erratically with the requested accuracy), so it
is not offered as a default. Any Drake ``SimulatorConfig`` can be passed,
e.g. the paper's fixed 1e-5 s step.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings

import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from decoupled import controllers
from decoupled.controllers import ControllerParameters
from decoupled.engines import check_engine, run_loop
from decoupled.errors import InputError, SimulationError
from decoupled.integration import default_config
from decoupled.loop import JointLoop
from decoupled.stepping import (  # noqa: F401 (re-exported)
    DEFAULT_MAX_STEPS,
    DEFAULT_MAX_WALL_TIME,
    MINIMUM_STEP,
    advance,
    check_budgets,
    check_duration,
    final_error_limit,
)
from decoupled.systems.friction import StribeckParameters
from decoupled.systems.joint_plant import check_inertia
from decoupled.trajectory import BangBangProfile


def default_simulator_config(*, accuracy: float = 1e-6,
                             max_step_size: float = 1e-2) -> SimulatorConfig:
    """RK3 with error control at ``accuracy``; steps of at most ``max_step_size`` (s)."""
    if not (math.isfinite(accuracy) and 0 < accuracy < 1):
        raise InputError(f"accuracy must be in (0, 1), got {accuracy}")
    if not (math.isfinite(max_step_size) and max_step_size > 0):
        raise InputError(f"maximum step must be positive, got {max_step_size} s")
    return SimulatorConfig(integration_scheme="runge_kutta3", accuracy=accuracy,
                           max_step_size=max_step_size, use_error_control=True)


def fixed_step_config(step: float = 1e-5, scheme: str = "runge_kutta2") -> SimulatorConfig:
    """A fixed-step configuration like the paper's (1e-5 s)."""
    if not (math.isfinite(step) and step > 0):
        raise InputError(f"fixed step must be positive and finite, got {step} s")
    return SimulatorConfig(integration_scheme=scheme, max_step_size=step,
                           use_error_control=False)


def integrator_description(config: SimulatorConfig) -> dict:
    """The integrator settings of ``config``, JSON-ready."""
    return {"scheme": config.integration_scheme,
            "accuracy": config.accuracy if config.use_error_control else None,
            "max_step_size": config.max_step_size,
            "error_control": config.use_error_control}


@dataclasses.dataclass(frozen=True)
class Trace:
    """Signals at every integrator step (s, rad, rad/s, N·m)."""

    time: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_desired: np.ndarray
    theta_dot_desired: np.ndarray
    control: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """e = θ − θd (rad)."""
        return self.theta - self.theta_desired


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Metrics of one run over [0, duration].

    Attributes:
        controller: the controller's registry name, e.g. "lqr".
        ise: ∫e²dt (rad²·s).
        ise_paper: ise / paper_step, the paper's "ISE" column (rad², a sum of
            e² over samples paper_step apart), or None without a paper_step.
        paper_step: the sampling step h of that convention (s), or None.
        joule: ∫τ²dt (N²·m²·s).
        max_torque: max |τ| (N·m).
        final_error: θ − θd at the end (rad).
        steps, derivative_evaluations: integrator statistics.
        wall_time: seconds spent in the simulator.
        parameters: every parameter the run used, keyed like the CLI's flags
            (inertia, design_inertia, theta_0, theta_f, tf, the controller's
            flags under "controller_parameters"), and the design gains the
            controller actually used under "gains".
        trace: per-step signals if requested, else None.
    """

    controller: str
    ise: float
    ise_paper: float | None
    paper_step: float | None
    joule: float
    max_torque: float
    final_error: float
    steps: int
    derivative_evaluations: int
    wall_time: float
    parameters: dict
    trace: Trace | None = None

    @property
    def ise_below_resolution(self) -> bool:
        """An ISE below zero: ∫e²dt cannot be, so the value is integration
        error on a tracking error too small for the accuracy (MRAC on its
        exact design: about 1e-14 rad²·s off a true 1e-17). Only the sign
        tells it; a tighter ``--accuracy`` or a fixed step resolves it."""
        return self.ise < 0

    def to_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out.pop("trace")
        out["ise_below_resolution"] = self.ise_below_resolution
        return out


def native_loop(controller: ControllerParameters, *, plant_inertia: float,
                design_inertia: float, profile: BangBangProfile,
                friction: StribeckParameters | None, friction_as_printed: bool = False,
                record: bool = False):
    """(the controller's system, the JointLoop as a NativeLoop) for these
    arguments, built once and kept for the 32 most recent argument sets:
    what defines a loop is frozen dataclasses and numbers, so equal
    arguments mean an equal loop. Parameters that cannot be hashed (a
    controller's own mutable dataclass) are built anew on every call."""
    arguments = (controller, plant_inertia, design_inertia, profile, friction,
                 friction_as_printed, record)
    try:
        hash(arguments)
    except TypeError:
        return _native_loop.__wrapped__(*arguments)
    return _native_loop(*arguments)


@functools.lru_cache(maxsize=32)
def _native_loop(controller, plant_inertia, design_inertia, profile, friction,
                 friction_as_printed, record):
    from decoupled.compiled.native import NativeLoop

    system, loop = _joint_loop(controller, plant_inertia, design_inertia, profile, friction,
                               friction_as_printed)
    return system, NativeLoop(loop, record=record)


def _joint_loop(controller, plant_inertia, design_inertia, profile, friction,
                friction_as_printed):
    """(the controller's system designed for ``design_inertia``, its JointLoop)."""
    system = controllers.spec_of(controller).build(controller, design_inertia)
    return system, JointLoop(system, plant_inertia=plant_inertia, profile=profile,
                             friction=friction, friction_as_printed=friction_as_printed)


def simulate(*, controller: ControllerParameters, plant_inertia: float,
             design_inertia: float | None = None,
             profile: BangBangProfile | None = None,
             friction: StribeckParameters | None = None,
             duration: float | None = None,
             config: SimulatorConfig | None = None,
             paper_step: float | None = None,
             record: bool = False,
             friction_as_printed: bool = False,
             max_steps: int = DEFAULT_MAX_STEPS,
             max_wall_time: float = DEFAULT_MAX_WALL_TIME,
             engine: str = "auto") -> SimulationResult:
    """Runs one joint of inertia ``plant_inertia`` (kg·m²) under ``controller``.

    Args:
        controller: parameters of any registered controller
            (:data:`decoupled.controllers.REGISTRY`).
        plant_inertia: the true inertia (kg·m²).
        design_inertia: the inertia the controller is designed for (kg·m²);
            defaults to ``plant_inertia``.
        profile: the bang-bang reference; default ``BangBangProfile()``,
            0 → π/2 rad in 1 s.
        friction: Stribeck coefficients
            (:class:`decoupled.systems.friction.StribeckParameters`: N·m, N·m·s/rad,
            rad/s), or None for none.
        duration: simulated time (s); defaults to the profile's tf, over which
            the paper takes its metrics.
        config: Drake ``SimulatorConfig``; defaults to the controller's own
            (:mod:`decoupled.integration`, chosen by a convergence study).
        paper_step: h (s) of the paper's ISE convention, ∫e²dt / h
            (:func:`decoupled.scenarios.paper_ise_step`); None: no ise_paper.
        record: keep per-step signals in ``result.trace``.
        friction_as_printed: add τf as eq. (29) prints it, instead of
            subtracting it (for showing that the printed sign is wrong).
        max_steps: the step budget (see :func:`decoupled.stepping.advance`).
        max_wall_time: the wall-time budget (s; see :func:`decoupled.stepping.advance`).
        engine: "auto" (default: "native" where a C compiler is found, else
            "compiled"), "native" (the loop's equations as machine code,
            integrated in C), "compiled" (as one C++ system run by Drake's
            Simulator) or "diagram" (Drake's Simulator on the JointLoop
            Diagram itself); all take the same steps and give the same
            numbers (:mod:`decoupled.engines`); ``parameters["engine"]``
            names the one that ran.

    Raises:
        InputError: on a non-physical parameter.
        SimulationError: if the integrator fails, the loop diverges or the
            run needs more than ``max_steps`` steps or ``max_wall_time``
            seconds.
    """
    spec = controllers.spec_of(controller)
    name = spec.name
    plant_inertia = check_inertia(plant_inertia, "plant inertia", "--inertia")
    design_inertia = plant_inertia if design_inertia is None else check_inertia(
        design_inertia, "design inertia", "--design-inertia")
    profile = BangBangProfile() if profile is None else profile
    duration = profile.t_f if duration is None else float(duration)
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be positive, got {duration} s")
    if paper_step is not None and not (math.isfinite(paper_step) and paper_step > 0):
        raise InputError(f"paper_step must be positive, got {paper_step} s")
    config = config or default_config(name)
    requested, engine = engine, check_engine(engine, config)
    max_steps, max_wall_time = check_budgets(max_steps, max_wall_time)
    spec.check_integration(controller, config)
    check_duration(duration, config.max_step_size, max_steps, f"{name} simulation")

    if engine == "native":
        from decoupled.compiled.c_build import BuildError

        try:
            system, loop = native_loop(controller, plant_inertia=plant_inertia,
                                       design_inertia=design_inertia, profile=profile,
                                       friction=friction,
                                       friction_as_printed=friction_as_printed, record=record)
        except BuildError as e:
            if requested != "auto":
                raise
            # Said, not silent: the same numbers, slower; the result names the engine.
            warnings.warn(f"{e}; running the compiled engine instead", RuntimeWarning,
                          stacklevel=2)
            engine = "compiled"
    if engine != "native":
        system, loop = _joint_loop(controller, plant_inertia, design_inertia, profile,
                                   friction, friction_as_printed)
    run = run_loop(loop, engine=engine, duration=duration, config=config, record=record,
                   max_steps=max_steps, max_wall_time=max_wall_time,
                   what=f"{name} simulation")
    ise, joule, max_torque, final_error = run.ise, run.joule, run.max_torque, run.final_error
    if not all(math.isfinite(v) for v in (ise, joule, max_torque, final_error)) \
            or abs(final_error) > final_error_limit(profile.theta_f - profile.theta_0):
        raise SimulationError(
            f"{name} loop diverged: final tracking error {final_error:.3g} rad "
            f"(ISE {ise:.3g} rad²·s, max torque {max_torque:.3g} N·m)")

    trace = None
    if record:
        signals = run.signals
        trace = Trace(time=signals["time"], theta=signals["state"][0],
                      theta_dot=signals["state"][1], theta_desired=signals["desired_state"][0],
                      theta_dot_desired=signals["desired_state"][1],
                      control=signals["control"][0])

    parameters = {
        "controller": name,
        "controller_parameters": spec.describe(controller),
        "gains": spec.gains(system, design_inertia),
        "inertia": plant_inertia,
        "design_inertia": design_inertia,
        "theta_0": profile.theta_0,
        "theta_f": profile.theta_f,
        "tf": profile.t_f,
        "friction": None if friction is None else dataclasses.asdict(friction),
        "friction_as_printed": friction_as_printed,
        "duration": duration,
        "integrator": integrator_description(config),
        "engine": engine,
    }
    return SimulationResult(
        controller=name, ise=ise, ise_paper=None if paper_step is None else ise / paper_step,
        paper_step=paper_step,
        joule=joule, max_torque=max_torque, final_error=final_error,
        steps=run.steps, derivative_evaluations=run.derivative_evaluations,
        wall_time=run.wall_time, parameters=parameters, trace=trace)
