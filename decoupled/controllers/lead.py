"""The lead compensator's spec: parameters, design rules, scaling, flags.

The system is :class:`decoupled.systems.lead.LeadController` (a
``LinearSystem`` on e = θd − θ). Two design rules:

* "paper": the compensator's maximum phase lead φm placed at ωc, Kc = √α K0
  with K0 given (docs/REPRODUCTION.md: the paper's K0 = ωc²/I solves the
  magnitude condition on its misprinted plant I/s²);
* "textbook": crossover ωc and phase margin φm on the true plant 1/(I s²).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from decoupled.controllers.spec import ControllerSpec, Flag
from decoupled.errors import InputError
from decoupled.systems.joint_plant import check_inertia
from decoupled.systems.lead import (
    LeadController,
    LeadDesign,
    design_lead_paper,
    design_lead_textbook,
    loop_margins,
)

RULES = ("paper", "textbook")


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
        if self.rule not in RULES:
            raise InputError(f"lead rule must be 'paper' or 'textbook', got {self.rule!r}")

    def design(self, design_inertia: float) -> LeadDesign:
        if self.rule == "paper":
            return design_lead_paper(self.phase_lead_deg, self.crossover, self.gain)
        return design_lead_textbook(self.phase_lead_deg, self.crossover, design_inertia)


class LeadSpec(ControllerSpec):
    name = "lead"
    title = "lead compensator"
    parameters_type = LeadParameters
    flags = (
        Flag("--phase-lead", ("phase_lead_deg",), "φm: maximum phase lead (paper rule) or "
             "phase margin (textbook rule), deg", ("DEG",)),
        Flag("--crossover", ("crossover",), "ωc, rad/s (paper: 89.44)", ("RAD_S",)),
        Flag("--lead-gain", ("gain",), "K0 of the paper rule, Kc = √α K0, N·m/rad "
             "(2r: 2e4, kr16: 2e6)", ("NM_RAD",)),
        Flag("--lead-rule", ("rule",), "paper: max lead φm at ωc, Kc = √α K0; textbook: "
             "crossover ωc and phase margin φm on the true plant 1/(I s²)", ("RULE",),
             choices=RULES),
    )

    def with_overrides(self, parameters: LeadParameters, values) -> LeadParameters:
        """``parameters`` with the flags in ``values`` applied; InputError for
        --lead-gain with the textbook rule, which computes K0 itself (from
        ωc, φm and the design inertia) and would ignore it."""
        out = super().with_overrides(parameters, values)
        if out.rule == "textbook" and values.get("lead_gain") is not None:
            raise InputError("--lead-gain does not apply to --lead-rule textbook: that rule "
                             "computes K0 from --crossover, --phase-lead and the design "
                             "inertia")
        return out

    def describe(self, parameters: LeadParameters) -> dict:
        """The flags' values, without --lead-gain under the textbook rule
        (which does not use it; its K0 is in the design gains)."""
        described = super().describe(parameters)
        if parameters.rule == "textbook":
            del described["lead_gain"]
        return described

    def build(self, parameters: LeadParameters, design_inertia: float):
        self.check_parameters(parameters)
        return LeadController(parameters.design(check_inertia(design_inertia,
                                                              "design inertia")))

    def scale(self, parameters: LeadParameters, *, reference_inertia: float,
              inertia: float) -> LeadParameters:
        """Paper rule: K0 · I / I_ref with φm and ωc unchanged, so that
        Gc(s)/(I s²) is the reference loop itself. (The paper's own formula,
        K0 = ωc²/I, would make K0 fall as the inertia grows: the misprint of
        eq. 21, not kept.) The textbook rule designs from I already."""
        if parameters.rule == "textbook":
            return parameters
        return dataclasses.replace(parameters, gain=parameters.gain * (inertia / reference_inertia))

    def batched(self, parameters, design_inertias):
        """Every run's Gc(s) = Kc/α + Kc (1 − 1/α)/(α T s + 1) on θd − θ, the
        realisation of :func:`decoupled.systems.lead.lead_compensator`:
        z' = (θd − θ − z)/(α T), u = (Kc/α)(θd − θ) + Kc (1 − 1/α) z."""
        from decoupled.controllers.batched import LinearLaw, check_batch

        for p in parameters:
            self.check_parameters(p)
        _, inertias = check_batch(parameters, design_inertias)
        designs = [p.design(float(i)) for p, i in zip(parameters, inertias, strict=True)]
        alpha = np.array([d.alpha for d in designs])
        T = np.array([d.time_constant for d in designs])
        kc = np.array([d.kc for d in designs])
        pole = 1.0 / (alpha * T)
        return LinearLaw(kp=kc / alpha, kd=np.zeros(len(designs)), kz=kc * (1.0 - 1.0 / alpha),
                         rate_e=-pole, rate_z=-pole)

    def gains(self, system: LeadController, design_inertia: float) -> dict:
        """Kc (N·m/rad), α, T (s), K0 and the loop's real crossover (rad/s)
        and phase margin (deg) on 1/(I s²) at the design inertia."""
        d = system.design
        crossover, margin = loop_margins(d, design_inertia)
        return {"kc": d.kc, "alpha": d.alpha, "time_constant": d.time_constant,
                "k0": d.gain, "rule": d.rule, "loop_crossover": crossover,
                "phase_margin_deg": margin}


SPEC = LeadSpec()
