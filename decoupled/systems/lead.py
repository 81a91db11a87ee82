"""Lead compensator, eq. (22): Gc(s) = Kc (T s + 1) / (α T s + 1), on e = θd − θ.

Two design rules are offered; they differ in how the gain is chosen.

* ``design_lead_paper(phase_lead_deg, crossover, gain)`` — the paper's rule
  (docs/REPRODUCTION.md): α = (1 − sin φm)/(1 + sin φm), T = 1/(ωc √α) places the
  compensator's *maximum phase lead* φm at ωc, and Kc = √α · K0 with K0 given.
  The paper took K0 = ωc²/I = 2×10⁴ N·m/rad for the 2R arm, i.e. it solved the
  magnitude condition on its eq. (21), G(s) = I/s², although the plant is
  1/(I s²). So φm is *not* the loop's phase margin and ωc is *not* its gain
  crossover: at φm = 70° the real crossover is ≈ 428 rad/s with ≈ 48° margin.
* ``design_lead_textbook(phase_margin_deg, crossover, inertia)`` — the
  textbook rule on the true plant 1/(I s²): the same α and T, and
  Kc = √α · I ωc², so the loop really crosses over at ωc with phase margin φm.

``loop_margins`` gives the real crossover and phase margin of either design.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LinearSystem

from decoupled.errors import InputError
from decoupled.systems.joint_plant import check_inertia
from decoupled.systems.tracking_error import POSITION_LAG, export_tracking_error


@dataclasses.dataclass(frozen=True)
class LeadDesign:
    """A lead compensator Kc (T s + 1)/(α T s + 1) and how it was designed.

    Attributes:
        phase_lead_deg: φm, the maximum phase lead (deg), reached at ``crossover``.
        crossover: ωc, where the maximum lead is placed (rad/s).
        gain: K0 (N·m/rad); Kc = √α K0.
        rule: "paper" or "textbook".
    """

    phase_lead_deg: float
    crossover: float
    gain: float
    rule: str

    @property
    def alpha(self) -> float:
        s = math.sin(math.radians(self.phase_lead_deg))
        return (1.0 - s) / (1.0 + s)

    @property
    def time_constant(self) -> float:
        """T (s)."""
        return 1.0 / (self.crossover * math.sqrt(self.alpha))

    @property
    def kc(self) -> float:
        """Kc (N·m/rad), the compensator's DC gain."""
        return math.sqrt(self.alpha) * self.gain

    def frequency_response(self, omega) -> np.ndarray:
        """Gc(jω) (N·m/rad) at the angular frequencies ``omega`` (rad/s)."""
        s = 1j * np.asarray(omega, dtype=float)
        T, a = self.time_constant, self.alpha
        return self.kc * (T * s + 1.0) / (a * T * s + 1.0)


def _check_design_inputs(phase_deg: float, crossover: float, what: str):
    if not (math.isfinite(phase_deg) and 0.0 < phase_deg < 90.0):
        raise InputError(f"{what} must be in (0°, 90°) (--phase-lead), got {phase_deg}°")
    if not (math.isfinite(crossover) and crossover > 0.0):
        raise InputError(f"lead crossover frequency must be positive (--crossover), got "
                         f"{crossover} rad/s")


def _checked(design: LeadDesign) -> LeadDesign:
    """``design`` if its α, T and Kc are finite and positive (InputError otherwise)."""
    with np.errstate(all="ignore"):
        try:
            values = (design.alpha, design.time_constant, design.alpha * design.time_constant,
                      design.kc)
        except (ZeroDivisionError, OverflowError):
            values = (math.nan,)
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise InputError(f"a lead design with φm = {design.phase_lead_deg:g}°, ωc = "
                         f"{design.crossover:g} rad/s and K0 = {design.gain:g} N·m/rad has no "
                         "finite positive time constant or gain (--phase-lead, --crossover, "
                         "--lead-gain)")
    return design


def design_lead_paper(phase_lead_deg: float = 70.0, crossover: float = 89.44,
                      gain: float = 2.0e4) -> LeadDesign:
    """The paper's rule: maximum lead φm at ωc, Kc = √α K0 (K0 in N·m/rad)."""
    _check_design_inputs(phase_lead_deg, crossover, "phase lead")
    if not (math.isfinite(gain) and gain > 0.0):
        raise InputError(f"lead gain K0 must be positive (--lead-gain), got {gain} N·m/rad")
    return _checked(LeadDesign(float(phase_lead_deg), float(crossover), float(gain), "paper"))


def design_lead_textbook(phase_margin_deg: float, crossover: float,
                         inertia: float) -> LeadDesign:
    """Crossover ωc (rad/s) and phase margin φm (deg) on the plant 1/(I s²)."""
    _check_design_inputs(phase_margin_deg, crossover, "phase margin")
    inertia = check_inertia(inertia, "design inertia")
    try:
        gain = inertia * crossover * crossover
    except OverflowError:
        gain = math.inf
    return _checked(LeadDesign(float(phase_margin_deg), float(crossover), gain, "textbook"))


def loop_margins(design: LeadDesign, inertia: float) -> tuple[float, float]:
    """Real gain crossover (rad/s) and phase margin (deg) of Gc(s)/(I s²).

    |L(jω)| is strictly decreasing, so the crossover is the one positive root
    of I² α²T² w³ + I² w² − Kc² T² w − Kc² = 0 in w = ω².
    """
    inertia = check_inertia(inertia)
    T, a, kc = design.time_constant, design.alpha, design.kc
    with np.errstate(all="ignore"):
        coefficients = [inertia**2 * a**2 * T**2, inertia**2, -(kc * T) ** 2, -kc**2]
        roots = (np.roots(coefficients) if np.all(np.isfinite(coefficients))
                 and coefficients[0] > 0 else np.array([]))
    positive = [r.real for r in roots if abs(r.imag) < 1e-9 * abs(r) and r.real > 0]
    if not positive:
        raise InputError(f"the lead loop on a {inertia:g} kg·m² joint (Kc = {kc:g} N·m/rad, "
                         f"T = {T:g} s) has no gain crossover double precision can find "
                         "(--design-inertia, --lead-gain, --crossover)")
    w = max(positive)
    omega = math.sqrt(w)
    phase_margin = math.degrees(math.atan(omega * T) - math.atan(a * omega * T))
    return omega, phase_margin


def lead_compensator(design: LeadDesign) -> LinearSystem:
    """Gc(s) as a first-order ``LinearSystem`` from e (rad) to u (N·m).

    Gc = Kc/α + Kc (1 − 1/α)/(α T s + 1), realised as
    ẋ = (e − x)/(α T),  u = Kc (1 − 1/α) x + (Kc/α) e.
    """
    a, T, kc = design.alpha, design.time_constant, design.kc
    coefficients = (1.0 / (a * T), kc * (1.0 - 1.0 / a), kc / a)
    if not all(math.isfinite(c) for c in coefficients):
        raise InputError(f"lead compensator K0 = {design.gain:g} N·m/rad, ωc = "
                         f"{design.crossover:g} rad/s gives non-finite coefficients")
    return LinearSystem(A=[[-coefficients[0]]], B=[[coefficients[0]]],
                        C=[[coefficients[1]]], D=[[coefficients[2]]])


class LeadController(Diagram):
    """Pure feedback u = Gc(s) (θd − θ), no feedforward (as in the paper).

    Input ports:
        estimated_state: [θ (rad), θ̇ (rad/s)].
        desired_state: [θd (rad), θ̇d (rad/s)].
    Output ports:
        control: u (N·m).
    """

    def __init__(self, design: LeadDesign):
        super().__init__()
        self._design = design
        builder = DiagramBuilder()
        error = export_tracking_error(builder, POSITION_LAG)
        compensator = builder.AddNamedSystem("lead_compensator", lead_compensator(design))
        builder.Connect(error, compensator.get_input_port())
        builder.ExportOutput(compensator.get_output_port(), "control")
        builder.BuildInto(self)

    @property
    def design(self) -> LeadDesign:
        return self._design
