"""Simulate an arm's closed loop and collect each actuator's metrics.

:func:`simulate_arm` runs an :class:`~decoupled.validation.arm_loop.ArmLoop`
(or a :class:`~decoupled.validation.computed_torque.ComputedTorqueLoop`)
with Drake's ``Simulator`` over [0, horizon] under the same integrator as the
one-joint :func:`decoupled.simulation.simulate` (RK3, error control at
accuracy 1e-6, by default), so that on a decoupled arm the two can be
compared number for number. It records every step (C++ loggers of the
plant state, the reference and the actuation; the torques from the metrics'
own record) and checks the run against the model's limits: Drake's continuous plant clamps the
actuation to the effort limits (so a commanded torque above a limit is not
what the arm received) and does not enforce position or speed limits.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from decoupled.engines import run_arm_loop
from decoupled.errors import InputError, SimulationError
from decoupled.simulation import default_simulator_config, integrator_description
from decoupled.stepping import DEFAULT_MAX_WALL_TIME, final_error_limit


@dataclasses.dataclass(frozen=True)
class JointMetrics:
    """One actuator's metrics over [0, horizon] (SI units).

    Attributes:
        joint: the actuator's name.
        ise: ∫e²dt (rad²·s), e = φ − φd.
        joule: ∫τφ²dt (N²·m²·s).
        max_torque: max |τφ| (N·m).
        final_error: e at the end (rad).
    """

    joint: str
    ise: float
    joule: float
    max_torque: float
    final_error: float

    def to_dict(self) -> dict:
        """JSON-ready; a metric of a failed run (NaN) becomes None."""
        return {k: json_number(v) for k, v in dataclasses.asdict(self).items()}


def json_number(value):
    """``value`` unless it is a non-finite float, which becomes None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclasses.dataclass(frozen=True)
class ArmTrace:
    """Signals at every integrator step: time (s, N); per actuator (n × N)
    φ, φ̇, φd, φ̇d (rad, rad/s) and τφ (N·m); the plant's q, v (rad, rad/s)
    and commanded actuation u (N·m) per Drake actuator."""

    time: np.ndarray
    phi: np.ndarray
    phi_dot: np.ndarray
    phi_desired: np.ndarray
    phi_dot_desired: np.ndarray
    control: np.ndarray
    q: np.ndarray
    v: np.ndarray
    actuation: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """e = φ − φd (rad), n × N."""
        return self.phi - self.phi_desired


@dataclasses.dataclass(frozen=True)
class ArmResult:
    """One closed-loop run of an arm.

    Attributes:
        model: the model's name.
        joints: per-actuator metrics.
        steps, derivative_evaluations: integrator statistics.
        wall_time: seconds spent in ``AdvanceTo``.
        actuation_peaks: max |u| per Drake joint actuator (N·m), commanded.
        effort_limits: the actuators' effort limits (N·m).
        warnings: limits the run exceeded, in words.
        parameters: what the run used (controllers, reference, friction, integrator).
        trace: every step's signals.
        failure: why the run did not complete (then every metric is NaN and
            the trace empty), or None.
    """

    model: str
    joints: tuple[JointMetrics, ...]
    steps: int
    derivative_evaluations: int
    wall_time: float
    actuation_peaks: tuple[float, ...]
    effort_limits: tuple[float, ...]
    warnings: tuple[str, ...]
    parameters: dict
    trace: ArmTrace = dataclasses.field(repr=False)
    failure: str | None = None

    @classmethod
    def failed(cls, model: str, names, message: str, parameters: dict | None = None
               ) -> ArmResult:
        """The record of a run that did not complete."""
        nan = math.nan
        n = len(names)
        empty = np.zeros((n, 0))
        trace = ArmTrace(time=np.zeros(0), phi=empty, phi_dot=empty, phi_desired=empty,
                         phi_dot_desired=empty, control=empty, q=empty, v=empty,
                         actuation=empty)
        return cls(model=model, joints=tuple(JointMetrics(name, nan, nan, nan, nan)
                                             for name in names),
                   steps=0, derivative_evaluations=0, wall_time=nan, actuation_peaks=(),
                   effort_limits=(), warnings=(), parameters=parameters or {},
                   trace=trace, failure=message)

    def metric(self, name: str) -> np.ndarray:
        """One metric ("ise", "joule", "max_torque", "final_error") per actuator."""
        return np.array([getattr(j, name) for j in self.joints])

    def to_dict(self) -> dict:
        return {"model": self.model, "joints": [j.to_dict() for j in self.joints],
                "failure": self.failure,
                "steps": self.steps, "derivative_evaluations": self.derivative_evaluations,
                "wall_time": json_number(self.wall_time),
                "actuation_peaks": list(self.actuation_peaks),
                "effort_limits": [json_number(x) for x in self.effort_limits],
                "warnings": list(self.warnings), "parameters": self.parameters}


DEFAULT_MAX_STEPS = 200_000
"""Step budget of one arm run; a loop that needs more is reported, not waited
for. A tenth of the one-joint budget
(:data:`decoupled.simulation.DEFAULT_MAX_STEPS`): a step of the multibody loop
costs several times one of a joint loop."""


def simulate_arm(*, loop, horizon: float | None = None,
                 config: SimulatorConfig | None = None,
                 max_steps: int = DEFAULT_MAX_STEPS,
                 max_wall_time: float = DEFAULT_MAX_WALL_TIME,
                 engine: str = "auto") -> ArmResult:
    """Runs ``loop`` from rest at its reference's φ0 over [0, horizon].

    Args:
        loop: an ArmLoop or ComputedTorqueLoop (not yet in another diagram).
        horizon: simulated time (s); defaults to the reference's duration tf,
            over which the paper takes its metrics.
        config: Drake ``SimulatorConfig``; defaults to
            :func:`decoupled.simulation.default_simulator_config`.
        max_steps: integrator steps allowed before the run is abandoned (a
            saturated or nearly unstable loop can make error control take
            tiny steps for minutes).
        max_wall_time: wall-time budget of the run (s).
        engine: "auto" (default), "native", "compiled" or "diagram" (see
            :func:`decoupled.engines.run_arm_loop`); ``parameters["engine"]``
            names the engine that ran. The computed-torque loop's controller
            runs natively too (its model's inverse dynamics in C); on the
            compiled engine its MultibodyPlant becomes inverse-dynamics
            expressions so large that the Diagram is faster.

    Raises:
        InputError: on a non-positive horizon.
        SimulationError: if the integrator fails (also a step below
            :data:`decoupled.simulation.MINIMUM_STEP`), the loop diverges or it
            needs more than ``max_steps`` steps (see
            :func:`decoupled.simulation.advance`).
    """
    reference = loop.reference
    horizon = reference.duration if horizon is None else float(horizon)
    if not (math.isfinite(horizon) and horizon > 0):
        raise InputError(f"horizon must be positive, got {horizon} s")
    config = config or default_simulator_config()

    try:
        run = run_arm_loop(loop, engine=engine, horizon=horizon, config=config,
                           max_steps=max_steps, max_wall_time=max_wall_time,
                           what=f"{loop.model.name}: the closed loop")
    except SimulationError as e:
        if "gave up after" not in str(e):
            raise
        raise SimulationError(
            f"{e}; a saturated loop does this too (see enforce_effort_limits)") from None

    names = tuple(reference.names)
    n = len(names)
    ise, joule, max_torque, final_error = run.ise, run.joule, run.max_torque, run.final_error
    limit = np.max(final_error_limit(np.subtract(reference.targets, reference.initial)))
    values = np.concatenate([ise, joule, max_torque, final_error])
    if not np.all(np.isfinite(values)) or np.max(np.abs(final_error)) > limit:
        raise SimulationError(
            f"{loop.model.name}: the loop diverged: final tracking errors "
            f"{', '.join(f'{e:.3g}' for e in final_error)} rad")

    nq = loop.plant.num_positions()
    q, v = run.plant_state[:nq], run.plant_state[nq:]
    trace = ArmTrace(
        time=run.time, phi=loop.C @ q, phi_dot=loop.C @ v,
        phi_desired=run.desired_state[:n], phi_dot_desired=run.desired_state[n:],
        control=run.control, q=q, v=v, actuation=run.actuation)

    peaks, limits, warnings = _check_limits(loop, trace)
    parameters = {"horizon": horizon, "reference": reference.to_dict(),
                  "integrator": integrator_description(config), "engine": run.engine,
                  **({"engine_note": run.engine_note} if run.engine_note else {}),
                  **getattr(loop, "description", dict)()}
    joints = tuple(JointMetrics(joint=names[i], ise=float(ise[i]), joule=float(joule[i]),
                                max_torque=float(max_torque[i]),
                                final_error=float(final_error[i])) for i in range(n))
    return ArmResult(model=loop.model.name, joints=joints, steps=run.steps,
                     derivative_evaluations=run.derivative_evaluations,
                     wall_time=run.wall_time, actuation_peaks=peaks, effort_limits=limits,
                     warnings=warnings, parameters=parameters, trace=trace)


def _check_limits(loop, trace: ArmTrace):
    """Commanded actuation peaks, the URDF's effort limits and warnings
    about the limits the run exceeded."""
    plant = loop.plant
    limits_of = dict(zip(loop.model.joint_limits.names, loop.model.joint_limits.effort))
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    peaks = tuple(float(np.max(np.abs(row))) if row.size else 0.0 for row in trace.actuation)
    limits = tuple(float(limits_of.get(a.joint().name(), math.inf)) for a in actuators)
    enforced = math.isfinite(actuators[0].effort_limit()) if actuators else False
    consequence = ("Drake clamped the actuation, so the arm received less than the "
                   "controller asked" if enforced else
                   "a real actuator would saturate (limits not enforced in this run)")
    warnings = []
    for actuator, peak, limit in zip(actuators, peaks, limits):
        if peak > limit:
            warnings.append(
                f"{actuator.name()} (joint '{actuator.joint().name()}'): commanded "
                f"{peak:.4g} N·m exceeds its effort limit {limit:.4g} N·m; {consequence}")
    for i, joint in enumerate(loop.model.joint_limits.names):
        j = plant.GetJointByName(joint)
        q = trace.q[j.position_start()]
        v = trace.v[j.velocity_start()]
        lo, hi = loop.model.joint_limits.lower[i], loop.model.joint_limits.upper[i]
        if q.size and (q.min() < lo or q.max() > hi):
            warnings.append(
                f"joint '{joint}' left its position limits [{math.degrees(lo):.1f}, "
                f"{math.degrees(hi):.1f}] deg (reached {math.degrees(q.min()):.1f} .. "
                f"{math.degrees(q.max()):.1f} deg); the continuous plant does not "
                "enforce them")
        speed = loop.model.joint_limits.velocity[i]
        if v.size and np.max(np.abs(v)) > speed:
            warnings.append(f"joint '{joint}' exceeded its speed limit {speed:.3g} rad/s "
                            f"(reached {np.max(np.abs(v)):.3g} rad/s)")
    return peaks, limits, tuple(warnings)
