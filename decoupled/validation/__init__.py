"""Closing the loop on the full multibody dynamics: per-joint controllers on
every actuator of a ``MultibodyPlant``, redesigned vs original arm, against
the double-integrator model, with a computed-torque baseline."""

from decoupled.validation.arm_loop import ArmLoop, build_arm_loop, build_decoupled_loop
from decoupled.validation.compare import (ROBOTS, ComputedTorqueResult, Validation,
                                          compare_designs, validate)
from decoupled.validation.computed_torque import ComputedTorqueLoop, default_gains
from decoupled.validation.design import ArmDesign, design_controllers
from decoupled.validation.gains import actuator_controllers, redesign
from decoupled.validation.reference import ArmReference, arm_reference
from decoupled.validation.run import ArmResult, JointMetrics, simulate_arm

__all__ = ["ArmDesign", "ArmLoop", "ArmReference", "ArmResult", "ComputedTorqueLoop",
           "ComputedTorqueResult", "JointMetrics", "ROBOTS", "Validation",
           "actuator_controllers", "arm_reference", "build_arm_loop", "build_decoupled_loop",
           "compare_designs", "default_gains", "design_controllers", "redesign",
           "simulate_arm", "validate"]
