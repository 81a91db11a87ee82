"""Per-actuator controller design for a loaded arm.

Each actuator's controller is designed for that actuator's inertia as
:func:`decoupled.decoupling.check_decoupling` reports it: the diagonal of the
mass matrix in actuator coordinates, M_φ = T⁻ᵀ M_q T⁻¹, at the nominal
configuration (q = 0, clipped into the joint limits). On a decoupled arm it
is the same at every configuration; on a coupled arm it is only its value at
the nominal configuration, and the design ignores the coupling and gravity
that the check reports (that is the point of comparing the two).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from decoupled.controllers import ControllerParameters, controller_name
from decoupled.decoupling import DecouplingReport, check_decoupling
from decoupled.errors import InputError
from decoupled.scenarios import Arm, arm as paper_arm
from decoupled.validation.gains import actuator_controllers, describe


@dataclasses.dataclass(frozen=True)
class ArmDesign:
    """What each actuator's controller is designed from.

    Attributes:
        names: the actuators (actuator map order).
        inertias: the design inertia of each (kg·m²).
        parameters: each actuator's controller parameters.
        report: the decoupling check the inertias come from.
        rule: how the parameters were obtained ("paper <arm>, redesigned per
            inertia" or "given").
    """

    names: tuple[str, ...]
    inertias: tuple[float, ...]
    parameters: tuple[ControllerParameters, ...]
    report: DecouplingReport
    rule: str

    @property
    def controller(self) -> str:
        """The controllers' name if they are all of one kind, else "mixed"."""
        names = {controller_name(p) for p in self.parameters}
        return names.pop() if len(names) == 1 else "mixed"

    def to_dict(self) -> dict:
        return {"rule": self.rule, "decoupled": self.report.decoupled,
                "failed_conditions": list(self.report.failed),
                "nominal_configuration_rad": list(self.report.nominal_configuration),
                "actuators": [{"actuator": n, "design_inertia": i, **describe(p)}
                              for n, i, p in zip(self.names, self.inertias, self.parameters)]}


def resolve_arm(arm) -> Arm:
    """An ``Arm`` from itself or from its name ("2r", "3r")."""
    if isinstance(arm, Arm):
        return arm
    if arm is None:
        raise InputError("give arm='2r' or '3r' (whose paper gains to redesign) "
                         "when the controller is given by name")
    return paper_arm(str(arm))


def design_controllers(model, controller, *, arm=None,
                       report: DecouplingReport | None = None) -> ArmDesign:
    """Controller parameters for every actuator of ``model`` (a LoadedModel).

    Args:
        controller: "lead", "lqr", "mrac" or "twisting" — the paper's
            parameters for ``arm``, redesigned for each actuator's inertia
            (:mod:`decoupled.validation.gains`); or one ControllerParameters
            for every actuator, or a sequence of them, one per actuator, used
            as given (each is still built for its actuator's inertia).
        arm: "2r", "3r" or an ``Arm``; required with a controller name.
        report: a decoupling check of this model, if already computed.
    """
    if report is None:
        report = check_decoupling(model.plant, model.actuator_map)
    names = tuple(report.actuator_names)
    inertias = tuple(float(i) for i in report.actuator_inertias)
    for name, inertia in zip(names, inertias):
        if not (math.isfinite(inertia) and inertia > 0):
            raise InputError(f"actuator '{name}' has inertia {inertia} kg·m² at the "
                             "nominal configuration; a controller needs a positive one")
    if isinstance(controller, str):
        resolved = resolve_arm(arm)
        parameters = actuator_controllers(resolved, controller, inertias)
        rule = (f"paper {resolved.name} {controller}, designed for "
                f"{resolved.design_inertia:g} kg·m², redesigned for each actuator's inertia")
    elif isinstance(controller, Sequence):
        parameters = tuple(controller)
        if len(parameters) != len(names):
            raise InputError(f"{len(parameters)} controllers for {len(names)} actuators")
        for p in parameters:
            controller_name(p)
        rule = "given per actuator"
    else:
        controller_name(controller)
        parameters = (controller,) * len(names)
        rule = "given, the same for every actuator"
    return ArmDesign(names=names, inertias=inertias, parameters=tuple(parameters),
                     report=report, rule=rule)
