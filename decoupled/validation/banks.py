"""Banks of the project's one-joint systems, one per actuator, as Diagrams
with vector ports: references, metrics and friction.

Vectors over the n actuators are ordered as the actuator map's ``names``;
states are stacked, [φ1 … φn, φ̇1 … φ̇n], as in Drake's plant state.
Every block between the one-joint systems is a C++ primitive
(``Multiplexer``, ``Demultiplexer``, ``MatrixGain``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from decoupled.errors import InputError
from decoupled.systems.bang_bang import BangBangProfile, BangBangSource, SwitchingInstants
from decoupled.systems.friction import StribeckFriction, StribeckParameters
from decoupled.systems.metrics import TrackingMetrics


def interleaving(n: int) -> np.ndarray:
    """P (2n × 2n) with P [x; ẋ] = [x1, ẋ1, x2, ẋ2, …]."""
    P = np.zeros((2 * n, 2 * n))
    for i in range(n):
        P[2 * i, i] = 1.0
        P[2 * i + 1, n + i] = 1.0
    return P


class ReferenceBank(Diagram):
    """Every actuator's bang-bang reference of eq. (18).

    As :class:`~decoupled.systems.bang_bang.BangBangSource`, per actuator: the
    profile as an exact piecewise polynomial in a ``TrajectorySource``. The
    timed events that make the simulator step onto the switching instants
    (a :class:`~decoupled.systems.bang_bang.SwitchingInstants`) are declared
    once per distinct tf/2, not once per actuator: an arm's actuators share
    tf, so one suffices.

    Output ports:
        desired_state: [φd (rad, n), φ̇d (rad/s, n)], stacked.
        desired_acceleration: [φ̈d (rad/s², n)].
        desired_state_<i>: [φd,i (rad), φ̇d,i (rad/s)] of actuator i (0-based).
        desired_acceleration_<i>: [φ̈d,i (rad/s²)].
    """

    def __init__(self, profiles: Sequence[BangBangProfile]):
        super().__init__()
        n = len(profiles)
        if n == 0:
            raise InputError("a reference bank needs at least one profile")
        builder = DiagramBuilder()
        states = builder.AddNamedSystem("stack_desired_states", Multiplexer([2] * n))
        accelerations = builder.AddNamedSystem("stack_desired_accelerations",
                                               Multiplexer([1] * n))
        unzip = builder.AddNamedSystem("unzip", MatrixGain(interleaving(n).T))
        for i, profile in enumerate(profiles):
            source = builder.AddNamedSystem(f"reference_{i}",
                                            BangBangSource(profile, switching_instants=False))
            state, acceleration = source.desired_state_port, source.desired_acceleration_port
            builder.Connect(state, states.get_input_port(i))
            builder.Connect(acceleration, accelerations.get_input_port(i))
            builder.ExportOutput(state, f"desired_state_{i}")
            builder.ExportOutput(acceleration, f"desired_acceleration_{i}")
        periods = sorted({profile.switch_times[0] for profile in profiles})
        for k, period in enumerate(periods):
            builder.AddNamedSystem(f"switching_instants_{k}", SwitchingInstants(period))
        builder.Connect(states.get_output_port(), unzip.get_input_port())
        builder.ExportOutput(unzip.get_output_port(), "desired_state")
        builder.ExportOutput(accelerations.get_output_port(), "desired_acceleration")
        builder.BuildInto(self)
        self._profiles = tuple(profiles)
        self.desired_state_port = self.GetOutputPort("desired_state")
        self.desired_acceleration_port = self.GetOutputPort("desired_acceleration")
        self.joint_desired_state_ports = tuple(
            self.GetOutputPort(f"desired_state_{i}") for i in range(n))
        self.joint_desired_acceleration_ports = tuple(
            self.GetOutputPort(f"desired_acceleration_{i}") for i in range(n))

    @property
    def profiles(self) -> tuple[BangBangProfile, ...]:
        return self._profiles


class MetricsBank(Diagram):
    """One :class:`~decoupled.systems.metrics.TrackingMetrics` per actuator.

    Input ports:
        tracking_error: [e = φ − φd (rad, n)].
        control: [τφ (N·m, n)].
    Output ports:
        ise: [∫e²dt (rad²·s, n)].
        joule: [∫τ²dt (N²·m²·s, n)].
    After a simulation, :meth:`max_torque` gives max |τ| per actuator (N·m).

    Args:
        torque_scales: τ_s per actuator (N·m), the torque that counts as one
            for the integrator's error control (see TrackingMetrics).
        switch_times: instants where the torques may jump (s), e.g. the
            reference's tf/2 and tf.
    """

    def __init__(self, torque_scales: Sequence[float], switch_times: Sequence[float] = ()):
        super().__init__()
        n = len(torque_scales)
        builder = DiagramBuilder()
        errors = builder.AddNamedSystem("split_errors", Demultiplexer(n, 1))
        controls = builder.AddNamedSystem("split_controls", Demultiplexer(n, 1))
        outputs = {name: builder.AddNamedSystem(f"stack_{name}", Multiplexer([1] * n))
                   for name in ("ise", "joule")}
        self._metrics = []
        for i, scale in enumerate(torque_scales):
            metrics = builder.AddNamedSystem(f"metrics_{i}", TrackingMetrics(
                torque_scale=float(scale), switch_times=tuple(switch_times)))
            self._metrics.append(metrics)
            builder.Connect(errors.get_output_port(i), metrics.tracking_error_port)
            builder.Connect(controls.get_output_port(i), metrics.control_port)
            builder.Connect(metrics.ise_port, outputs["ise"].get_input_port(i))
            builder.Connect(metrics.joule_port, outputs["joule"].get_input_port(i))
        builder.ExportInput(errors.get_input_port(), "tracking_error")
        builder.ExportInput(controls.get_input_port(), "control")
        for name, mux in outputs.items():
            builder.ExportOutput(mux.get_output_port(), name)
        builder.BuildInto(self)
        self.tracking_error_port = self.GetInputPort("tracking_error")
        self.control_port = self.GetInputPort("control")
        self.ise_port = self.GetOutputPort("ise")
        self.joule_port = self.GetOutputPort("joule")

    def torque_samples(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(times (s, N), τ (N·m, n × N)) recorded so far at every step, in
        this bank's ``context``."""
        samples = [m.torque_samples(self.GetSubsystemContext(m, context)) for m in self._metrics]
        return samples[0][0].copy(), np.array([torques for _, torques in samples], dtype=float)

    def max_torque(self, context) -> np.ndarray:
        """max |τ| (N·m) per actuator so far, in this bank's ``context``."""
        return np.array([m.max_torque(self.GetSubsystemContext(m, context))
                         for m in self._metrics], dtype=float)


class FrictionBank(Diagram):
    """Stribeck friction, eq. (30), at each actuator.

    Input ports:
        velocity: [φ̇ (rad/s, n)].
    Output ports:
        friction_torque: [τf (N·m, n)], each with the sign of its φ̇ (the
            loop subtracts it from the actuator torque, so it opposes motion).
    """

    def __init__(self, parameters: Sequence[StribeckParameters]):
        super().__init__()
        n = len(parameters)
        builder = DiagramBuilder()
        split = builder.AddNamedSystem("split_velocities", Demultiplexer(n, 1))
        stack = builder.AddNamedSystem("stack_friction", Multiplexer([1] * n))
        for i, p in enumerate(parameters):
            friction = builder.AddNamedSystem(f"friction_{i}", StribeckFriction(p))
            builder.Connect(split.get_output_port(i), friction.velocity_port)
            builder.Connect(friction.friction_torque_port, stack.get_input_port(i))
        builder.ExportInput(split.get_input_port(), "velocity")
        builder.ExportOutput(stack.get_output_port(), "friction_torque")
        builder.BuildInto(self)
        self._parameters = tuple(parameters)
        self.velocity_port = self.GetInputPort("velocity")
        self.friction_torque_port = self.GetOutputPort("friction_torque")

    @property
    def parameters(self) -> tuple[StribeckParameters, ...]:
        return self._parameters
