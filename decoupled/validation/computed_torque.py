"""Computed-torque baseline: Drake's ``InverseDynamicsController`` on an arm.

The model-based alternative to redesigning the arm: the controller cancels
the nonlinear, coupled dynamics with the full model,

    τq = M(q) (q̈d + kp (qd − q) + kd (q̇d − q̇)) + C(q, q̇) q̇ − τg(q),

tracking the same bang-bang reference (actuator coordinates mapped to the
joints by q = T⁻¹ φ) with the reference acceleration as feedforward. The
actuator torques it reports are τφ = T⁻ᵀ τq.

Gains (:func:`default_gains`): critically damped, kp = ω², kd = 2ω (1/s², 1/s),
with ω per joint the natural frequency √(K1/I) of the LQR loop the paper's
weights give at that actuator's nominal inertia I (K1 = √(q1/r)): the same
stiffness per unit inertia as the LQR loop, without its overdamping. With an
exact model and the feedforward the tracking error is zero whatever the
gains; they matter only against model error and disturbances (friction).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain

from decoupled.errors import InputError
from decoupled.systems.lqr import lqr_gain
from decoupled.validation.arm_diagram import ArmDiagram, as_model
from decoupled.validation.reference import ArmReference
from decoupled.validation.wiring import wire_arm


def default_gains(arm, inertias) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd) per joint: kp = ω², kd = 2ω, ω = √(K1/I) with K1 the paper's
    LQR position gain for ``arm`` at each nominal inertia I (kg·m²)."""
    omegas = np.array([math.sqrt(lqr_gain(arm.lqr, float(i))[0] / float(i)) for i in inertias])
    return omegas**2, 2.0 * omegas


def _gain_vector(values, n: int, what: str) -> np.ndarray:
    values = np.asarray(values, dtype=float).ravel()
    if values.size == 1:
        values = np.full(n, float(values[0]))
    if values.size != n or not np.all(np.isfinite(values)) or np.any(values < 0):
        raise InputError(f"computed torque {what}: need {n} finite non-negative values, "
                         f"got {values.tolist()}")
    return values


class ComputedTorqueLoop(ArmDiagram):
    """Drake's ``InverseDynamicsController`` closing a continuous plant.

    Output ports: as :class:`~decoupled.validation.arm_loop.ArmLoop`
    (``control`` is τφ = T⁻ᵀ τq, N·m), plus
        generalized_force: τq (N·m, per joint), the controller's output.

    Args:
        model: the LoadedModel to control (in no other diagram).
        control_model: a second LoadedModel of the same URDF, the
            controller's internal model (it must outlive the loop).
        reference: the motion of every actuator.
        kp, kd: joint-space gains (1/s², 1/s), one each or one for all.
        friction: as ArmLoop (a disturbance the controller does not model).
        torque_scales, enforce_effort_limits: as ArmLoop.
    """

    def __init__(self, model, control_model, reference: ArmReference, *, kp, kd,
                 friction=None, torque_scales=None, enforce_effort_limits: bool = False):
        super().__init__()
        model, control_model = as_model(model), as_model(control_model)
        plant = model.plant
        n = plant.num_velocities()
        self._kp = _gain_vector(kp, n, "kp")
        self._kd = _gain_vector(kd, n, "kd")
        builder = DiagramBuilder()
        wiring = wire_arm(builder, model, reference, friction=friction,
                          torque_scales=torque_scales,
                          enforce_effort_limits=enforce_effort_limits)
        try:
            controller = InverseDynamicsController(control_model.plant, self._kp,
                                                   np.zeros(n), self._kd, True)
        except RuntimeError as e:
            raise InputError(f"computed torque on '{model.name}': {e}") from None
        builder.AddNamedSystem("inverse_dynamics_controller", controller)
        C_inv = np.linalg.inv(wiring.C)  # q = C⁻¹ φ, v = C⁻¹ φ̇, τφ = C⁻ᵀ τq
        zero = np.zeros_like(C_inv)
        to_joints = builder.AddNamedSystem("desired_joint_state", MatrixGain(
            np.block([[C_inv, zero], [zero, C_inv]])))
        to_joint_acc = builder.AddNamedSystem("desired_joint_acceleration", MatrixGain(C_inv))
        to_actuators = builder.AddNamedSystem("actuator_torques", MatrixGain(C_inv.T))
        builder.Connect(wiring.reference.desired_state_port, to_joints.get_input_port())
        builder.Connect(wiring.reference.desired_acceleration_port,
                        to_joint_acc.get_input_port())
        builder.Connect(wiring.plant_state_port, controller.get_input_port_estimated_state())
        builder.Connect(to_joints.get_output_port(), controller.get_input_port_desired_state())
        builder.Connect(to_joint_acc.get_output_port(),
                        controller.get_input_port_desired_acceleration())
        builder.Connect(controller.get_output_port_generalized_force(),
                        to_actuators.get_input_port())
        wiring.close(builder, to_actuators.get_output_port())
        builder.ExportOutput(controller.get_output_port_generalized_force(), "generalized_force")
        self._finish(builder, model, reference, wiring)
        self._control_model = control_model  # the controller refers to its plant
        self._controller = controller

    @property
    def controller(self) -> InverseDynamicsController:
        return self._controller

    @property
    def kp(self) -> np.ndarray:
        return self._kp.copy()

    @property
    def kd(self) -> np.ndarray:
        return self._kd.copy()

    def description(self) -> dict:
        return {"loop": "computed torque (Drake InverseDynamicsController)",
                **self._common_description(),
                "kp": self._kp.tolist(), "kd": self._kd.tolist()}
