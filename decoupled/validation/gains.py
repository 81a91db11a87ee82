"""The paper's controller gains, redesigned for each actuator's inertia.

The paper designs every controller for one joint of a reference inertia
I_ref (``Arm.design_inertia``: 0.4 kg·m² for the 2R arm, 57.6 kg·m² for the
3R one). A real arm has one inertia I per actuator (what
:func:`decoupled.decoupling.check_decoupling` reports; for a coupled arm its
value at the nominal configuration q = 0). :func:`redesign` carries each
design over to inertia I; where the design does not depend on the inertia
it is left as printed:

* LQR: the same Q and R, and Drake's ``LinearQuadraticRegulator`` at I
  (:func:`decoupled.controllers.build_controller` does this). K1 = √(q1/r)
  does not change; K2 = √(q2/r + 2 I K1) does. This is the optimal design
  for I, not a copy of the reference loop.
* Lead (paper rule): K0 ← K0 · I / I_ref, with φm and ωc unchanged. The
  loop Gc(s)/(I s²) is then exactly the paper's reference loop, so the
  tracking error is the reference joint's for the same reference. (The
  paper's own formula, K0 = ωc²/I, would make K0 *fall* as the inertia
  grows; it is the misprint of eq. (21), see REPRODUCTION.md, and is not
  kept.) The textbook rule already designs from I and is left unchanged.
* MRAC: the initial estimate Î(0) = I (``build_controller``), λ unchanged,
  and γ ← γ · I / I_ref, so that the relative estimate Î/I adapts at the
  paper's rate (d(Î/I)/dt = −(γ/I) v s).
* Modified twisting: μ ← μ · I / I_ref and ν ← ν · I / I_ref, ε unchanged.
  The error then obeys ë = −(μ/I)|ė|^ε sign ė − (ν/I)|e|^(ε/(2−ε)) sign e − θ̈d,
  the paper's reference loop again.

For an actuator whose inertia equals I_ref (the 2R arm's first joint, 0.4
kg·m²) every rule returns the paper's parameters unchanged.
"""

from __future__ import annotations

import dataclasses
import math

from decoupled.controllers import ControllerParameters, controller_name
from decoupled.scenarios import Arm
from decoupled.systems.joint_plant import check_inertia
from decoupled.validation.run import json_number


def redesign(parameters: ControllerParameters, *, reference_inertia: float,
             inertia: float) -> ControllerParameters:
    """``parameters``, designed for ``reference_inertia``, carried over to
    ``inertia`` (kg·m²) by the rules in this module's docstring."""
    reference_inertia = check_inertia(reference_inertia, "reference inertia")
    inertia = check_inertia(inertia, "actuator inertia")
    ratio = inertia / reference_inertia
    name = controller_name(parameters)
    if math.isclose(ratio, 1.0, rel_tol=1e-9):
        return parameters  # the paper's own inertia (up to rounding in the check)
    if name == "lead":
        if parameters.rule == "textbook":
            return parameters
        return dataclasses.replace(parameters, gain=parameters.gain * ratio)
    if name == "mrac":
        return dataclasses.replace(parameters, gamma=parameters.gamma * ratio)
    if name == "twisting":
        return dataclasses.replace(parameters, mu=parameters.mu * ratio,
                                   nu=parameters.nu * ratio)
    return parameters  # LQR: the same weights; the gain is solved at the inertia.


def actuator_controllers(arm: Arm, controller: str, inertias) -> tuple[ControllerParameters, ...]:
    """The paper's ``controller`` for ``arm``, redesigned for each of ``inertias`` (kg·m²).

    An unknown name is refused by :meth:`decoupled.scenarios.Arm.controller`.
    """
    parameters = arm.controller(controller)
    return tuple(redesign(parameters, reference_inertia=arm.design_inertia, inertia=float(i))
                 for i in inertias)


def describe(parameters: ControllerParameters) -> dict:
    """The parameters as a JSON-ready dict, with the controller's name."""
    out = {"controller": controller_name(parameters)}
    out.update({f.name: json_number(getattr(parameters, f.name))
                for f in dataclasses.fields(parameters)})
    return out


__all__ = ["actuator_controllers", "describe", "redesign"]
