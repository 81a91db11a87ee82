"""MRAC's spec, eqs. (31)–(33) (:class:`decoupled.systems.mrac.MracController`):
the estimate Î starts at the design inertia."""

from __future__ import annotations

import dataclasses

import numpy as np

from decoupled.controllers.batched import BatchedLaw, check_batch
from decoupled.controllers.spec import ControllerSpec, Flag
from decoupled.systems.mrac import MracController, MracParameters

__all__ = ["SPEC", "BatchedMrac", "MracParameters", "MracSpec"]


class BatchedMrac(BatchedLaw):
    """Eqs. (31)–(33) over arrays: v = θ̈d − 2λė − λ²e, s = ė + λe,
    u = Î v, dÎ/dt = −γ v s, with the state z = Î / Î(0) per run (as
    :class:`decoupled.systems.mrac.MracController`), starting at 1 (Î(0) =
    the design inertia)."""

    num_states = 1
    uses_acceleration = True

    def __init__(self, gamma, lam, initial_estimates):
        initial = np.asarray(initial_estimates, dtype=float)
        super().__init__(initial.size)
        self.initial_state = np.ones((1, initial.size))
        self._gamma = np.asarray(gamma, dtype=float) / initial
        self._lam = np.asarray(lam, dtype=float)
        self._initial = initial

    def _v_s(self, e, e_dot, acceleration):
        lam = self._lam
        return acceleration - 2.0 * lam * e_dot - lam * lam * e, e_dot + lam * e

    def control(self, e, e_dot, acceleration, z):
        v, _ = self._v_s(e, e_dot, acceleration)
        return self._initial * z[0] * v

    def rates(self, e, e_dot, acceleration, z):
        v, s = self._v_s(e, e_dot, acceleration)
        return (-self._gamma * v * s)[np.newaxis, :]


class MracSpec(ControllerSpec):
    name = "mrac"
    title = "model-reference adaptive control"
    parameters_type = MracParameters
    flags = (
        Flag("--gamma", ("gamma",), "adaptation gain γ, kg·m²·s²/rad²", ("GAMMA",)),
        Flag("--lambda", ("lam",), "λ, the reference model's double pole, 1/s", ("LAMBDA",)),
    )

    def build(self, parameters: MracParameters, design_inertia: float) -> MracController:
        self.check_parameters(parameters)
        return MracController(parameters, design_inertia)

    def scale(self, parameters: MracParameters, *, reference_inertia: float,
              inertia: float) -> MracParameters:
        """γ · I / I_ref, λ unchanged: the relative estimate Î/I then adapts at
        the reference rate (d(Î/I)/dt = −(γ/I) v s)."""
        return dataclasses.replace(parameters,
                                   gamma=parameters.gamma * (inertia / reference_inertia))

    def batched(self, parameters, design_inertias) -> BatchedMrac:
        for p in parameters:
            self.check_parameters(p)
        _, inertias = check_batch(parameters, design_inertias)
        return BatchedMrac(gamma=[p.gamma for p in parameters], lam=[p.lam for p in parameters],
                           initial_estimates=inertias)

    def gains(self, system: MracController, design_inertia: float) -> dict:
        p = system.parameters
        return {"gamma": p.gamma, "lambda": p.lam, "initial_estimate": system.initial_estimate}


SPEC = MracSpec()
