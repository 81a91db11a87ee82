"""The four per-joint controllers, by parameters, and one way to build each.

A controller is described by an immutable parameter object; ``build_controller``
turns it into a Drake system with input ports ``estimated_state`` and
``desired_state`` (MRAC also ``desired_acceleration``) and output ``control``,
designed for the given *design* inertia (the controller's model of the joint).
"""

from __future__ import annotations

import dataclasses
from typing import Union

from pydrake.systems.framework import System

from decoupled.errors import InputError
from decoupled.systems.lead import (LeadController, LeadDesign, design_lead_paper,
                                    design_lead_textbook)
from decoupled.systems.joint_plant import check_inertia
from decoupled.systems.lqr import LqrController, LqrWeights
from decoupled.systems.mrac import MracController, MracParameters
from decoupled.systems.twisting import TwistingController, TwistingParameters


@dataclasses.dataclass(frozen=True)
class LeadParameters:
    """What a lead compensator is designed from.

    Attributes:
        phase_lead_deg: φm (deg). With rule "paper" the compensator's maximum
            phase lead; with rule "textbook" the loop's phase margin.
        crossover: ωc (rad/s). With "paper" where the maximum lead sits;
            with "textbook" the loop's gain crossover.
        gain: K0 (N·m/rad), used by the "paper" rule only (Kc = √α K0).
        rule: "paper" (docs/REPRODUCTION.md) or "textbook" (true plant 1/(I s²)).
    """

    phase_lead_deg: float = 70.0
    crossover: float = 89.44
    gain: float = 2.0e4
    rule: str = "paper"

    def __post_init__(self):
        if self.rule not in ("paper", "textbook"):
            raise InputError(f"lead rule must be 'paper' or 'textbook', got {self.rule!r}")

    def design(self, design_inertia: float) -> LeadDesign:
        if self.rule == "paper":
            return design_lead_paper(self.phase_lead_deg, self.crossover, self.gain)
        return design_lead_textbook(self.phase_lead_deg, self.crossover, design_inertia)


ControllerParameters = Union[LeadParameters, LqrWeights, MracParameters, TwistingParameters]

CONTROLLER_NAMES = {
    LeadParameters: "lead",
    LqrWeights: "lqr",
    MracParameters: "mrac",
    TwistingParameters: "twisting",
}


#: The controller names, in the paper's order.
CONTROLLERS = tuple(CONTROLLER_NAMES.values())

#: Input ports every controller system has (MRAC also ``desired_acceleration``).
REQUIRED_INPUT_PORTS = ("estimated_state", "desired_state")


def check_controller_ports(system: System) -> None:
    """InputError unless ``system`` has the controller ports the loops connect."""
    for name in REQUIRED_INPUT_PORTS:
        if not system.HasInputPort(name):
            raise InputError(f"controller {system.get_name()!r} has no input port {name!r}")
    if not system.HasOutputPort("control"):
        raise InputError(f"controller {system.get_name()!r} has no output port 'control'")


def controller_name(parameters: ControllerParameters) -> str:
    """"lead", "lqr", "mrac" or "twisting"."""
    try:
        return CONTROLLER_NAMES[type(parameters)]
    except KeyError:
        raise InputError(f"unknown controller parameters {parameters!r}") from None


def build_controller(parameters: ControllerParameters, design_inertia: float) -> System:
    """A Drake system for ``parameters``, designed for ``design_inertia`` (kg·m²)."""
    design_inertia = check_inertia(design_inertia, "design inertia")
    name = controller_name(parameters)
    if name == "lead":
        return LeadController(parameters.design(design_inertia))
    if name == "lqr":
        return LqrController(parameters, design_inertia)
    if name == "mrac":
        return MracController(parameters, design_inertia)
    return TwistingController(parameters)
