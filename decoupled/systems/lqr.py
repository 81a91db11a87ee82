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
            raise InputError(f"LQR Q must be non-negative and finite (--q), got "
                             f"diag({self.q_position}, {self.q_velocity})")
        if not (math.isfinite(self.r) and self.r > 0):
            raise InputError(f"LQR R must be positive and finite (--r), got {self.r}")
        if self.q_position == 0:
            raise InputError("LQR q_position must be positive (--q Q1 Q2: Q1): with Q[0,0] = 0 the "
                             "angle is not penalised")

    @property
    def Q(self) -> np.ndarray:
        return np.diag([self.q_position, self.q_velocity])

    @property
    def R(self) -> np.ndarray:
        return np.array([[self.r]])


def _solve(weights: LqrWeights, inertia: float, function, *args):
    """Drake's LQR, with its failures (e.g. an ill-conditioned Riccati equation
    for an absurd inertia or weight) as InputError naming the inputs."""
    try:
        return function(*args)
    except RuntimeError as e:
        raise InputError(
            f"LQR design failed for Q = diag({weights.q_position:g}, {weights.q_velocity:g}), "
            f"R = {weights.r:g} at I = {inertia:g} kg·m² (--q, --r, --design-inertia): "
            f"{' '.join(str(e).split())}") from None


def closed_form_gain(weights: LqrWeights, inertia: float) -> np.ndarray:
    """K1 = √(q1/r), K2 = √(q2/r + 2 I K1): the Riccati solution in closed form."""
    k1 = math.sqrt(weights.q_position / weights.r)
    return np.array([k1, math.sqrt(weights.q_velocity / weights.r + 2.0 * inertia * k1)])


def _checked(K, weights: LqrWeights, inertia: float) -> np.ndarray:
    """``K`` if it is the optimum (the closed form to 1e-6), else InputError: a
    Riccati solution that double precision cannot resolve is no design."""
    K = np.asarray(K, dtype=float).reshape(2)
    with np.errstate(over="ignore", invalid="ignore"):
        try:
            expected = closed_form_gain(weights, inertia)
        except (OverflowError, ValueError):
            expected = np.full(2, math.inf)
        good = (np.all(np.isfinite(K)) and np.all(K > 0) and np.all(np.isfinite(expected))
                and np.allclose(K, expected, rtol=1e-6, atol=0.0))
    if not good:
        raise InputError(
            f"LQR design failed for Q = diag({weights.q_position:g}, {weights.q_velocity:g}), "
            f"R = {weights.r:g} at I = {inertia:g} kg·m² (--q, --r): Drake's Riccati solution "
            f"K = [{K[0]:.4g}, {K[1]:.4g}] is not the optimum [{expected[0]:.4g}, "
            f"{expected[1]:.4g}]; keep Q/R and I within what double precision resolves")
    return K


def lqr_gain(weights: LqrWeights, inertia: float) -> np.ndarray:
    """K = [K1 (N·m/rad), K2 (N·m·s/rad)] for the design inertia (kg·m²)."""
    system = double_integrator(inertia)
    K, _ = _solve(weights, inertia, LinearQuadraticRegulator, system.A(), system.B(),
                  weights.Q, weights.R)
    return _checked(K, weights, inertia)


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
        regulator = _solve(weights, float(design_inertia), LinearQuadraticRegulator, model,
                           weights.Q, weights.R)
        self._gain = _checked(-np.asarray(regulator.D()), weights, float(design_inertia))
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
