"""The per-joint controllers: one spec per controller, one table of them.

Each module here holds one controller's :class:`~decoupled.controllers.spec.ControllerSpec`
(parameters, design for an inertia, carrying over to another inertia, CLI
flags, design gains) next to its Drake system in :mod:`decoupled.systems`.
:data:`REGISTRY` is the only list of controllers: ``simulate``, ``validate``,
``reproduce``, the CLI and its help all read it. Adding a controller means
its module, one entry below, and its tests.
"""

from __future__ import annotations

from typing import Any

from decoupled.controllers import lead, lqr, mrac, pid, twisting
from decoupled.controllers.lead import LeadParameters
from decoupled.controllers.lqr import LqrWeights
from decoupled.controllers.mrac import MracParameters
from decoupled.controllers.pid import PidParameters
from decoupled.controllers.spec import (
    REQUIRED_INPUT_PORTS,
    ControllerSpec,
    Flag,
    check_controller_ports,
)
from decoupled.controllers.twisting import TwistingParameters
from decoupled.errors import InputError
from decoupled.systems.joint_plant import check_inertia

#: name -> spec: the paper's four controllers in its order, then this project's PID.
REGISTRY: dict[str, ControllerSpec] = {
    spec.name: spec for spec in (lead.SPEC, lqr.SPEC, mrac.SPEC, twisting.SPEC, pid.SPEC)
}

#: The controller names, in the table's order.
CONTROLLERS = tuple(REGISTRY)

_BY_TYPE = {spec.parameters_type: spec for spec in REGISTRY.values()}


def spec(name: str) -> ControllerSpec:
    """The spec of controller ``name``; InputError naming the choices if unknown."""
    key = name.lower() if isinstance(name, str) else name
    try:
        return REGISTRY[key]
    except (KeyError, TypeError):
        raise InputError(f"unknown controller {name!r}; choose one of "
                         f"{', '.join(CONTROLLERS)}") from None


def spec_of(parameters) -> ControllerSpec:
    """The spec whose parameter dataclass ``parameters`` is."""
    try:
        return _BY_TYPE[type(parameters)]
    except KeyError:
        raise InputError(f"unknown controller parameters {parameters!r}; expected one of "
                         + ", ".join(t.__name__ for t in _BY_TYPE)) from None


def controller_name(parameters) -> str:
    """The registry name of ``parameters``' controller, e.g. "lqr"."""
    return spec_of(parameters).name


def build_controller(parameters, design_inertia: float):
    """A Drake system for ``parameters``, designed for ``design_inertia`` (kg·m²)."""
    design_inertia = check_inertia(design_inertia, "design inertia")
    return spec_of(parameters).build(parameters, design_inertia)


def all_flags() -> dict[str, tuple[ControllerSpec, Flag]]:
    """Every controller flag's key -> (its spec, the flag); keys are unique."""
    out = {}
    for s in REGISTRY.values():
        for flag in s.flags:
            if flag.key in out:
                raise AssertionError(f"flag {flag.option} of {s.name} is also "
                                     f"{out[flag.key][0].name}'s")
            out[flag.key] = (s, flag)
    return out


#: Any registered controller's parameter dataclass (its spec's ``parameters_type``).
ControllerParameters = Any

__all__ = ["CONTROLLERS", "REGISTRY", "REQUIRED_INPUT_PORTS", "ControllerParameters",
           "ControllerSpec", "Flag", "LeadParameters", "LqrWeights", "MracParameters",
           "PidParameters", "TwistingParameters", "all_flags", "build_controller",
           "check_controller_ports", "controller_name", "spec", "spec_of"]
