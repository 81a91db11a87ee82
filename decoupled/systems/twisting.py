"""Orlov's modified twisting controller, eq. (34), as a Drake ``LeafSystem``.

With e1 = θ − θd and e2 = θ̇ − θ̇d,

    u = −μ |e2|^ε sign(e2) − ν |e1|^(ε/(2−ε)) sign(e1),   ν > μ > 0, 0 ≤ ε < 1.

The law is pure feedback (no feedforward), continuous for ε > 0, and not
Lipschitz at zero error: the integrator's behaviour there matters (see
``decoupled.simulation``). ε = 0 gives the classical (discontinuous) twisting law.
"""

from __future__ import annotations

import dataclasses
import math
import sys

from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from decoupled.errors import InputError, SimulationError
from decoupled.systems.scalar import SCALARS, default_instantiation
from decoupled.systems.scalar import signed_power as symbolic_signed_power


@dataclasses.dataclass(frozen=True)
class TwistingParameters:
    """Attributes:
        mu: μ, the velocity-error gain (N·m·(s/rad)^ε), > 0.
        nu: ν, the position-error gain, > μ.
        epsilon: ε in [0, 1).
    """

    mu: float
    nu: float
    epsilon: float

    def __post_init__(self):
        if not all(math.isfinite(v) for v in (self.mu, self.nu, self.epsilon)):
            raise InputError("twisting mu, nu and epsilon must be finite (--mu, --nu, --epsilon)")
        if not self.mu > 0:
            raise InputError(f"twisting mu must be positive (--mu), got {self.mu}")
        if not self.nu > self.mu:
            raise InputError(f"twisting needs nu > mu (--nu, --mu), got nu = {self.nu} <= "
                             f"mu = {self.mu}")
        if not 0.0 <= self.epsilon < 1.0:
            raise InputError(f"twisting epsilon must be in [0, 1) (--epsilon), got {self.epsilon}")

    @property
    def position_exponent(self) -> float:
        """ε / (2 − ε), the exponent on |e1|."""
        return self.epsilon / (2.0 - self.epsilon)


def _signed_power(x: float, p: float) -> float:
    """|x|^p sign(x), with 0 at x = 0 for every p (including p = 0)."""
    if x == 0.0:
        return 0.0
    return math.copysign(abs(x) ** p, x)


@TemplateSystem.define("TwistingController_", T_list=SCALARS, scope=sys.modules[__name__])
def TwistingController_(T):

    class Impl(LeafSystem_[T]):
        """u = −μ|e2|^ε sign(e2) − ν|e1|^(ε/(2−ε)) sign(e1).

        Input ports:
            estimated_state: [θ (rad), θ̇ (rad/s)].
            desired_state: [θd (rad), θ̇d (rad/s)].
        Output ports:
            control: u (N·m); direct feedthrough from both inputs.

        Instantiated for float (``TwistingController``) and symbolic
        expressions (``ToSymbolic()``); a non-finite torque is an error in
        the float system only.
        """

        def _construct(self, parameters: TwistingParameters, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._p = parameters
            self._signed_power = _signed_power if T is float else symbolic_signed_power
            self.estimated_state_port = self.DeclareVectorInputPort("estimated_state", 2)
            self.desired_state_port = self.DeclareVectorInputPort("desired_state", 2)
            # A static law of the two inputs (declared: no symbolic feedthrough test at Build).
            self.control_port = self.DeclareVectorOutputPort(
                "control", 1, self._calc_control,
                prerequisites_of_calc={self.all_input_ports_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._p, converter=converter)

        @property
        def parameters(self) -> TwistingParameters:
            return self._p

        def control_law(self, e1, e2):
            """Eq. (34) for position error e1 (rad) and velocity error e2 (rad/s)."""
            p = self._p
            return (-p.mu * self._signed_power(e2, p.epsilon)
                    - p.nu * self._signed_power(e1, p.position_exponent))

        def _calc_control(self, context, output):
            x = self.estimated_state_port.EvalBasicVector(context)
            xd = self.desired_state_port.EvalBasicVector(context)
            u = self.control_law(x.GetAtIndex(0) - xd.GetAtIndex(0),
                                 x.GetAtIndex(1) - xd.GetAtIndex(1))
            if T is float and not math.isfinite(u):
                raise SimulationError(f"twisting control is {u} N·m at t = "
                                      f"{context.get_time():.6g} s (the loop diverged)")
            output.SetAtIndex(0, u)

    return Impl


#: The controller on floats (the default instantiation).
TwistingController = default_instantiation(TwistingController_)
