"""The parameters a sweep can fix or vary, and what each may take.

Names are the keys of ``decoupled simulate``'s flags and JSON (``tf``,
``theta_f``, ``friction_scale``, ``design_inertia``, the controllers' flag
keys such as ``lead_gain``, ``gamma``, ``bandwidth``), with these
additions: ``plant_inertia`` (``simulate --inertia``; ``inertia`` is
accepted) and ``inertia_ratio`` (the plant's inertia as a multiple of the
design's); a flag that takes several values is swept field by field
(``--q Q1 Q2`` is ``q_position`` and ``q_velocity``); the arm loop's
``model`` and a payload on the last link (``payload_mass``, ``payload_x``,
``payload_y``, ``payload_z``, ``payload_radius``). Every name is also the
column of the results table.
"""

from __future__ import annotations

import dataclasses
import functools
import math

from decoupled.errors import InputError

LOOPS = ("joint", "arm")


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One sweepable parameter.

    Attributes:
        name: its key (and column).
        unit: SI unit ("" if none).
        help: what it is.
        domain: "positive", "nonnegative", "real" or "text" (a word).
        loops: the loops it applies to.
        controller: the controller whose parameter it is (None: the loop's).
        field: that controller's parameter dataclass field.
    """

    name: str
    unit: str
    help: str
    domain: str = "real"
    loops: tuple[str, ...] = LOOPS
    controller: str | None = None
    field: str | None = None

    @property
    def text(self) -> bool:
        return self.domain == "text"

    def check_value(self, value, label: str | None = None) -> None:
        """InputError unless ``value`` is in the domain (a word for a text
        parameter, else a finite number; sign for positive/nonnegative).
        ``label`` names it in the message (default: its name; the command
        line passes the flag, e.g. "--tf")."""
        label = label or self.name
        if self.text:
            if not isinstance(value, str):
                raise InputError(f"{label} takes a word, got {value!r}")
            return
        if isinstance(value, (str, bool)) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise InputError(f"{label} takes a finite number, got {value!r}")
        if not self._allows(value):
            raise InputError(f"{label} must be {self._wanted()}, got "
                             f"{self._with_unit(value)}")

    def check_distribution(self, distribution, label: str | None = None) -> None:
        """InputError if ``distribution`` (a numeric one) can give a value
        outside the domain: a random one that can draw it, a grid or a list
        of values that holds it."""
        label = label or self.name
        low, _ = distribution.support()
        if self._allows(low):
            return
        text = distribution.text()
        if not distribution.random:
            raise InputError(f"{label}: {text} includes {self._with_unit(low)}, but "
                             f"{self.name} must be {self._wanted()}")
        if low == -math.inf:
            raise InputError(f"{label}: {text} is unbounded below, but {self.name} must be "
                             f"{self._wanted()} (truncate it: normal:MEAN:SD:LO:HI)")
        raise InputError(f"{label}: {text} can draw values down to {self._with_unit(low)}, "
                         f"but {self.name} must be {self._wanted()}")

    def _allows(self, value: float) -> bool:
        if self.domain == "positive":
            return value > 0
        if self.domain == "nonnegative":
            return value >= 0
        return True

    def _wanted(self) -> str:
        return "positive" if self.domain == "positive" else ">= 0"

    def _with_unit(self, value: float) -> str:
        return f"{value:g} {self.unit}" if self.unit else f"{value:g}"


_LOOP_PARAMETERS = (
    Parameter("plant_inertia", "kg·m²", "the true joint inertia", "positive", ("joint",)),
    Parameter("design_inertia", "kg·m²", "the controller's model of the inertia",
              "positive", ("joint",)),
    Parameter("inertia_ratio", "", "plant inertia / design inertia", "positive", ("joint",)),
    Parameter("friction_scale", "", "Stribeck friction as a multiple of the paper's 2R "
              "coefficients", "nonnegative"),
    Parameter("theta_0", "rad", "initial angle (every actuator, for the arm)"),
    Parameter("theta_f", "rad", "final angle (every actuator, for the arm)"),
    Parameter("tf", "s", "duration of the bang-bang motion", "positive"),
    Parameter("model", "", "the arm: a bundled model or a URDF path", "text", ("arm",)),
    Parameter("payload_mass", "kg", "a payload welded to the last link", "nonnegative",
              ("arm",)),
    Parameter("payload_x", "m", "payload position in the last link's frame", "real",
              ("arm",)),
    Parameter("payload_y", "m", "payload position in the last link's frame", "real",
              ("arm",)),
    Parameter("payload_z", "m", "payload position in the last link's frame", "real",
              ("arm",)),
    Parameter("payload_radius", "m", "the payload as a solid sphere (0: a point mass)",
              "nonnegative", ("arm",)),
)

#: Other names accepted for a parameter.
ALIASES = {"inertia": "plant_inertia"}


def _probe_domain(spec, field: str) -> str:
    """The sign domain of a controller field, from the controller's own
    checks (its parameter dataclass and its design): refusing 0 and −|x|
    makes it positive, refusing only −|x| makes it non-negative."""
    from decoupled.scenarios import arm

    paper = arm("2r")
    base = paper.controller(spec.name)
    value = getattr(base, field)
    if isinstance(value, str):
        return "text"

    def accepted(x):
        try:
            spec.build(dataclasses.replace(base, **{field: x}), paper.design_inertia)
        except InputError:
            return False
        return True

    if accepted(-abs(value) - 1.0):
        return "real"
    return "nonnegative" if accepted(0.0) else "positive"


@functools.cache
def _controller_parameters() -> tuple[Parameter, ...]:
    from decoupled import controllers

    out = []
    for spec in controllers.REGISTRY.values():
        for flag in spec.flags:
            for i, field in enumerate(flag.fields):
                name = flag.key if len(flag.fields) == 1 else field
                unit = flag.metavar[i] if flag.metavar else ""
                out.append(Parameter(name, "", f"{spec.name}: {flag.help}"
                                     + (f" ({unit})" if len(flag.fields) > 1 else ""),
                                     _probe_domain(spec, field), LOOPS, spec.name, field))
    return tuple(out)


@functools.cache
def registry() -> dict[str, Parameter]:
    """name -> Parameter for every sweepable parameter."""
    table = {p.name: p for p in _LOOP_PARAMETERS}
    for p in _controller_parameters():
        if p.name in table:
            raise AssertionError(f"controller parameter {p.name} clashes with a loop parameter")
        table[p.name] = p
    return table


def parameter(name: str, loop: str) -> Parameter:
    """The parameter ``name`` (or its alias) of ``loop``; InputError naming
    the choices for an unknown one."""
    from decoupled import controllers

    key = ALIASES.get(name, name)
    table = registry()
    if key not in table:
        multi = {f.key: f for _, f in controllers.all_flags().values() if len(f.fields) > 1}
        if key in multi:
            raise InputError(f"unknown parameter {name!r}: {multi[key].option} takes "
                             f"{len(multi[key].fields)} values; sweep its fields "
                             + " and ".join(multi[key].fields))
        raise InputError(f"unknown parameter {name!r}; choose one of "
                         + ", ".join(p for p in table if loop in table[p].loops))
    p = table[key]
    if loop not in p.loops:
        raise InputError(f"parameter {name!r} does not apply to the {loop} loop (only to "
                         f"the {', '.join(p.loops)} loop)")
    return p


def controller_fields(controller: str) -> dict[str, str]:
    """Column name -> dataclass field of ``controller``'s parameters."""
    return {p.name: p.field for p in registry().values() if p.controller == controller}
