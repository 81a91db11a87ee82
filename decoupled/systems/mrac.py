"""Model-reference adaptive control, eqs. (31)–(33), as a Drake ``LeafSystem``.

With e = θ − θd:

    s = ė + λ e,   v = θ̈d − 2λ ė − λ² e,   u = Î v,   dÎ/dt = −γ v s.

The inertia estimate Î (kg·m²) is the system's continuous state. If Î equals
the true inertia, the error obeys ë + 2λė + λ²e = 0 (a double pole at −λ);
the update law is the gradient rule of ref. [37] for the unknown Î.
"""

from __future__ import annotations

import dataclasses
import math

from pydrake.systems.framework import BasicVector, LeafSystem

from decoupled.errors import InputError
from decoupled.systems.joint_plant import check_inertia


@dataclasses.dataclass(frozen=True)
class MracParameters:
    """Attributes:
        gamma: adaptation gain γ (kg·m²·s³/rad²), > 0.
        lam: λ, the reference model's double pole (1/s), > 0.
    """

    gamma: float
    lam: float

    def __post_init__(self):
        if not (math.isfinite(self.gamma) and self.gamma > 0):
            raise InputError(f"MRAC gamma must be positive, got {self.gamma}")
        if not (math.isfinite(self.lam) and self.lam > 0):
            raise InputError(f"MRAC lambda must be positive, got {self.lam} 1/s")


class MracController(LeafSystem):
    """u = Î (θ̈d − 2λė − λ²e), dÎ/dt = −γ v s.

    Input ports:
        estimated_state: [θ (rad), θ̇ (rad/s)].
        desired_state: [θd (rad), θ̇d (rad/s)].
        desired_acceleration: [θ̈d (rad/s²)].
    Output ports:
        control: u (N·m); direct feedthrough from all inputs.
        inertia_estimate: Î (kg·m²); depends on the state only.
    Continuous state:
        Î (kg·m²), initialised to the design inertia.
    """

    def __init__(self, parameters: MracParameters, design_inertia: float):
        super().__init__()
        design_inertia = check_inertia(design_inertia, "MRAC initial inertia estimate")
        self._p = parameters
        self.estimated_state_port = self.DeclareVectorInputPort("estimated_state", 2)
        self.desired_state_port = self.DeclareVectorInputPort("desired_state", 2)
        self.desired_acceleration_port = self.DeclareVectorInputPort("desired_acceleration", 1)
        self.DeclareContinuousState(BasicVector([float(design_inertia)]))
        self.control_port = self.DeclareVectorOutputPort("control", 1, self._calc_control)
        self.inertia_estimate_port = self.DeclareVectorOutputPort(
            "inertia_estimate", 1, self._calc_inertia_estimate,
            prerequisites_of_calc={self.xc_ticket()})

    @property
    def parameters(self) -> MracParameters:
        return self._p

    def _signals(self, context):
        """(v, s) of eqs. (32)–(33)."""
        x = self.estimated_state_port.Eval(context)
        xd = self.desired_state_port.Eval(context)
        acc = self.desired_acceleration_port.Eval(context)[0]
        lam = self._p.lam
        e = x[0] - xd[0]
        e_dot = x[1] - xd[1]
        return acc - 2.0 * lam * e_dot - lam * lam * e, e_dot + lam * e

    def _calc_control(self, context, output):
        v, _ = self._signals(context)
        output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(0) * v)

    def _calc_inertia_estimate(self, context, output):
        output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(0))

    def DoCalcTimeDerivatives(self, context, derivatives):
        v, s = self._signals(context)
        derivatives.get_mutable_vector().SetAtIndex(0, -self._p.gamma * v * s)
