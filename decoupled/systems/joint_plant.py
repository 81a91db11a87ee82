"""One decoupled joint: the double integrator of eqs. (6)–(8), with friction.

After the redesign each actuator sees a pure inertia I, so each joint obeys

    I θ̈ = u − τf(θ̇),

with state x = [θ, θ̇]. The friction-free part is Drake's ``LinearSystem``
with A = [[0, 1], [0, 0]], B = [[0], [1/I]]; we output the full state
(C = identity) because the state-feedback controllers need θ̇ as well as θ.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, Demultiplexer, Gain, LinearSystem

from decoupled.errors import InputError
from decoupled.systems.friction import StribeckFriction, StribeckParameters


def check_inertia(inertia: float, what: str = "inertia", flag: str = "") -> float:
    """Returns ``inertia`` as a float, or raises InputError (naming ``flag``, the
    option that set it, if given) if it is not a real > 0."""
    where = f" ({flag})" if flag else ""
    if isinstance(inertia, bool) or not isinstance(inertia, numbers.Real):
        raise InputError(f"{what} must be a number{where}, got {inertia!r}")
    value = float(inertia)
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{what} must be positive and finite{where}, got {inertia} kg·m²")
    return value


def double_integrator(inertia: float, initial_state=(0.0, 0.0)) -> LinearSystem:
    """Eqs. (6)–(8): ẋ = A x + B u, y = x, for a joint of the given inertia (kg·m²).

    Input: u (N·m). Output: [θ (rad), θ̇ (rad/s)]; default state ``initial_state``.
    """
    inertia = check_inertia(inertia)
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0 / inertia]])
    system = LinearSystem(A, B, np.eye(2), np.zeros((2, 1)))
    system.configure_default_state(np.asarray(initial_state, dtype=float))
    return system


class JointPlant(Diagram):
    """I θ̈ = u − τf(θ̇): the double integrator closed with Stribeck friction.

    Input ports:
        control: u, the actuator torque (N·m).
    Output ports:
        state: [θ (rad), θ̇ (rad/s)].
        friction_torque: τf (N·m), present only when friction is modelled.

    The joint starts at rest at ``initial_angle`` (rad).
    With ``friction=None`` the joint is frictionless and the diagram holds the
    double integrator alone (no zero-valued friction block to evaluate).
    ``friction_as_printed=True`` adds τf instead (eq. 29 as printed, which
    pushes the joint along its motion); it exists only to show that the paper's
    Table V is not reproduced that way.
    """

    def __init__(self, inertia: float, friction: StribeckParameters | None = None, *,
                 initial_angle: float = 0.0, friction_as_printed: bool = False):
        super().__init__()
        self._inertia = check_inertia(inertia, "plant inertia")
        builder = DiagramBuilder()
        if not math.isfinite(initial_angle):
            raise InputError(f"initial angle must be finite, got {initial_angle}")
        integrator = builder.AddNamedSystem(
            "double_integrator", double_integrator(self._inertia, (float(initial_angle), 0.0)))
        if friction is None:
            builder.ExportInput(integrator.get_input_port(), "control")
        else:
            stribeck = builder.AddNamedSystem("friction", StribeckFriction(friction))
            net = builder.AddNamedSystem("net_torque", Adder(2, 1))
            sign, role = (1.0, "assist_motion") if friction_as_printed else (-1.0, "oppose_motion")
            negate = builder.AddNamedSystem(role, Gain(sign, 1))
            velocity = builder.AddNamedSystem("velocity", Demultiplexer(2, 1))
            builder.Connect(integrator.get_output_port(), velocity.get_input_port())
            builder.Connect(velocity.get_output_port(1), stribeck.velocity_port)
            builder.Connect(stribeck.friction_torque_port, negate.get_input_port())
            builder.Connect(negate.get_output_port(), net.get_input_port(1))
            builder.Connect(net.get_output_port(), integrator.get_input_port())
            builder.ExportInput(net.get_input_port(0), "control")
            builder.ExportOutput(stribeck.friction_torque_port, "friction_torque")
        builder.ExportOutput(integrator.get_output_port(), "state")
        builder.BuildInto(self)

    @property
    def inertia(self) -> float:
        """The true joint inertia I (kg·m²)."""
        return self._inertia
