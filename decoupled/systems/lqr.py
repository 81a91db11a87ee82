"""LQR for the double integrator, through Drake's ``LinearQuadraticRegulator``.

The gain minimises ∫(xᵀQx + uᵀRu)dt for ẋ = A x + B u (eq. 24) with the
*design* inertia; the controller is state-error feedback without feedforward,
u = −K (x − xd) = K1 (θd − θ) + K2 (θ̇d − θ̇), as in the paper.

For A = [[0, 1], [0, 0]], B = [[0], [1/I]], Q = diag(q1, q2) and R = r the
Riccati equation has the closed form K1 = √(q1/r), K2 = √(q2/r + 2 I K1).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.systems.controllers import LinearQuadraticRegulator
from pydrake.systems.framework import Diagram, DiagramBuilder

from decoupled.errors import InputError
from decoupled.systems.joint_plant import check_inertia, double_integrator
from decoupled.systems.tracking_error import STATE_ERROR, export_tracking_error


@dataclasses.dataclass(frozen=True)
class LqrWeights:
    """Q = diag(q_position, q_velocity), R = r (eq. 28)."""

    q_position: float
    q_velocity: float
    r: float

    def __post_init__(self):
        if not (self.q_position >= 0 and self.q_velocity >= 0 and
                math.isfinite(self.q_position) and math.isfinite(self.q_velocity)):
            raise InputError(f"LQR Q must be non-negative, got diag({self.q_position}, {self.q_velocity})")
        if not (math.isfinite(self.r) and self.r > 0):
            raise InputError(f"LQR R must be positive, got {self.r}")
        if self.q_position == 0:
            raise InputError("LQR q_position must be positive: with Q[0,0] = 0 the angle is not penalised")

    @property
    def Q(self) -> np.ndarray:
        return np.diag([self.q_position, self.q_velocity])

    @property
    def R(self) -> np.ndarray:
        return np.array([[self.r]])


def _solve(function, *args):
    """Drake's LQR, with its failures (e.g. an ill-conditioned Riccati equation
    for an absurd inertia or weight) as InputError."""
    try:
        return function(*args)
    except RuntimeError as e:
        raise InputError(f"LQR design failed: {e}") from None


def lqr_gain(weights: LqrWeights, inertia: float) -> np.ndarray:
    """K = [K1 (N·m/rad), K2 (N·m·s/rad)] for the design inertia (kg·m²)."""
    system = double_integrator(inertia)
    K, _ = _solve(LinearQuadraticRegulator, system.A(), system.B(), weights.Q, weights.R)
    return K.reshape(2)


class LqrController(Diagram):
    """u = −K (x − xd), K from Drake's ``LinearQuadraticRegulator``.

    Input ports:
        estimated_state: [θ (rad), θ̇ (rad/s)].
        desired_state: [θd (rad), θ̇d (rad/s)].
    Output ports:
        control: u (N·m).
    """

    def __init__(self, weights: LqrWeights, design_inertia: float):
        super().__init__()
        self._weights = weights
        model = double_integrator(check_inertia(design_inertia, "design inertia"))
        regulator = _solve(LinearQuadraticRegulator, model, weights.Q, weights.R)
        self._gain = -np.asarray(regulator.D()).reshape(2)
        builder = DiagramBuilder()
        error = export_tracking_error(builder, STATE_ERROR)
        builder.AddNamedSystem("lqr", regulator)
        builder.Connect(error, regulator.get_input_port())
        builder.ExportOutput(regulator.get_output_port(), "control")
        builder.BuildInto(self)

    @property
    def gain(self) -> np.ndarray:
        """K = [K1, K2] as computed by Drake."""
        return self._gain.copy()
