"""The closed loop of one decoupled joint, as a Drake ``Diagram``.

    reference ──desired_state, desired_acceleration──▶ controller ──control──▶ plant
        │                                                 ▲                      │
        │                                                 └────estimated_state───┤
        └──────────────▶ tracking error e = θ − θd ──▶ metrics ◀──control────────┘

The plant has the *true* inertia; the controller is built by the caller
from its own *design* inertia, so parameter uncertainty (Section 4) is just a
difference between the two.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, System
from pydrake.systems.primitives import MatrixGain, Multiplexer

from decoupled.controllers import check_controller_ports
from decoupled.systems.bang_bang import BangBangProfile, BangBangSource
from decoupled.systems.friction import StribeckParameters
from decoupled.systems.joint_plant import JointPlant
from decoupled.systems.metrics import TrackingMetrics


class JointLoop(Diagram):
    """Reference, controller, joint plant (with optional friction) and metrics.

    Output ports:
        state: [θ (rad), θ̇ (rad/s)].
        desired_state: [θd (rad), θ̇d (rad/s)].
        control: τ (N·m).
        tracking_error: e = θ − θd (rad).
        ise: ∫e²dt (rad²·s).
        joule: ∫τ²dt (N²·m²·s).
    After a simulation, :meth:`max_torque` gives max |τ| (N·m).
    The joint starts at rest at the profile's θ0.

    Args:
        controller: a system with input ports ``estimated_state`` and
            ``desired_state`` (and optionally ``desired_acceleration``) and an
            output port ``control``.
        plant_inertia: the true joint inertia (kg·m²).
        profile: the bang-bang reference.
        friction: Stribeck coefficients, or None for a frictionless joint.
        friction_as_printed: add τf as eq. (29) prints it (see ``JointPlant``).
    """

    def __init__(self, controller: System, *, plant_inertia: float,
                 profile: BangBangProfile, friction: StribeckParameters | None = None,
                 friction_as_printed: bool = False):
        super().__init__()
        check_controller_ports(controller)
        builder = DiagramBuilder()
        reference = builder.AddNamedSystem("reference", BangBangSource(profile))
        builder.AddNamedSystem("controller", controller)
        plant = builder.AddNamedSystem("plant", JointPlant(
            plant_inertia, friction, initial_angle=profile.theta_0,
            friction_as_printed=friction_as_printed))
        metrics = builder.AddNamedSystem(
            "metrics", TrackingMetrics(torque_scale=profile.torque_scale(plant_inertia),
                                       switch_times=profile.switch_times))
        stack = builder.AddNamedSystem("stack_states", Multiplexer([2, 2]))
        error = builder.AddNamedSystem("tracking_error",
                                       MatrixGain(np.array([[1.0, 0.0, -1.0, 0.0]])))

        state = plant.GetOutputPort("state")
        desired_state = reference.desired_state_port
        control = controller.GetOutputPort("control")
        builder.Connect(state, controller.GetInputPort("estimated_state"))
        builder.Connect(desired_state, controller.GetInputPort("desired_state"))
        if controller.HasInputPort("desired_acceleration"):
            builder.Connect(reference.desired_acceleration_port,
                            controller.GetInputPort("desired_acceleration"))
        builder.Connect(control, plant.GetInputPort("control"))
        builder.Connect(state, stack.get_input_port(0))
        builder.Connect(desired_state, stack.get_input_port(1))
        builder.Connect(stack.get_output_port(), error.get_input_port())
        builder.Connect(error.get_output_port(), metrics.tracking_error_port)
        builder.Connect(control, metrics.control_port)

        builder.ExportOutput(state, "state")
        builder.ExportOutput(desired_state, "desired_state")
        builder.ExportOutput(control, "control")
        builder.ExportOutput(error.get_output_port(), "tracking_error")
        builder.ExportOutput(metrics.ise_port, "ise")
        builder.ExportOutput(metrics.joule_port, "joule")
        builder.BuildInto(self)
        self._profile = profile
        self._plant_inertia = plant.inertia
        self._metrics = metrics

    @property
    def profile(self) -> BangBangProfile:
        return self._profile

    @property
    def plant_inertia(self) -> float:
        return self._plant_inertia

    def max_torque(self, context) -> float:
        """max |τ| (N·m) over the steps simulated in this loop's ``context``."""
        return self._metrics.max_torque(self.GetSubsystemContext(self._metrics, context))
