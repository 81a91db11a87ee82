"""Closing the loop on the full multibody dynamics: per-joint controllers on
every actuator of a ``MultibodyPlant``, redesigned vs original arm, against
the double-integrator model, with a computed-torque baseline."""

from decoupled.validation.arm_loop import ArmLoop, build_arm_loop, build_decoupled_loop
from decoupled.validation.compare import (
    ArmValidation,
    ComputedTorqueResult,
    Validation,
    ValidationOptions,
    validate,
)
from decoupled.validation.computed_torque import ComputedTorqueLoop, default_gains
from decoupled.validation.design import ArmDesign, carry_over, design_controllers
from decoupled.validation.reference import ArmReference, arm_reference
from decoupled.validation.run import ArmResult, JointMetrics, simulate_arm

__all__ = ["ArmDesign", "ArmLoop", "ArmReference", "ArmResult", "ArmValidation",
           "ComputedTorqueLoop", "ComputedTorqueResult", "JointMetrics", "Validation",
           "ValidationOptions", "arm_reference", "build_arm_loop", "build_decoupled_loop",
           "carry_over", "default_gains", "design_controllers", "simulate_arm", "validate"]
