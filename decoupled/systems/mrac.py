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
import sys

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from decoupled.errors import InputError, SimulationError
from decoupled.systems.joint_plant import check_inertia
from decoupled.systems.scalar import SCALARS, default_instantiation, held


@dataclasses.dataclass(frozen=True)
class MracParameters:
    """Attributes:
        gamma: adaptation gain γ (kg·m²·s²/rad²: dÎ/dt = −γ v s with v in rad/s², s in rad/s), > 0.
        lam: λ, the reference model's double pole (1/s), > 0.
    """

    gamma: float
    lam: float

    def __post_init__(self):
        if not (math.isfinite(self.gamma) and self.gamma > 0):
            raise InputError(f"MRAC gamma must be positive and finite (--gamma), got {self.gamma}")
        if not (math.isfinite(self.lam) and self.lam > 0):
            raise InputError(f"MRAC lambda must be positive and finite (--lambda), got "
                             f"{self.lam} 1/s")


@TemplateSystem.define("MracController_", T_list=SCALARS, scope=sys.modules[__name__])
def MracController_(T):

    class Impl(LeafSystem_[T]):
        """u = Î (θ̈d − 2λė − λ²e), dÎ/dt = −γ v s.

        Input ports:
            estimated_state: [θ (rad), θ̇ (rad/s)].
            desired_state: [θd (rad), θ̇d (rad/s)].
            desired_acceleration: [θ̈d (rad/s²)].
        Output ports:
            control: u (N·m); direct feedthrough from all inputs.
            inertia_estimate: Î (kg·m²); depends on the state only.
        Continuous state:
            Î / Î(0), the estimate relative to the design inertia it starts from.
            Drake's error control weighs states in absolute terms; relative to
            Î(0) the estimate is O(1) for a 0.4 kg·m² joint and a 57.6 kg·m² one
            alike (use :meth:`inertia_estimate` or the port to read Î itself).

        Instantiated for float (``MracController``) and symbolic expressions
        (``ToSymbolic()``); a non-finite adaptation rate is an error in the
        float system only.
        """

        def _construct(self, parameters: MracParameters, design_inertia: float,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            design_inertia = check_inertia(design_inertia, "MRAC initial inertia estimate")
            self._p = parameters
            self.estimated_state_port = self.DeclareVectorInputPort("estimated_state", 2)
            self.desired_state_port = self.DeclareVectorInputPort("desired_state", 2)
            self.desired_acceleration_port = self.DeclareVectorInputPort("desired_acceleration", 1)
            self._initial_estimate = design_inertia
            self.DeclareContinuousState(BasicVector_[T]([1.0]))
            # v and s feed both the control and the update law: compute them once
            # per change of the inputs, not once per use.
            self._signals_cache = self.DeclareCacheEntry(
                description="mrac signals (v, s)",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(BasicVector_[T](2)),
                    calc=self._calc_signals),
                prerequisites_of_calc={self.all_input_ports_ticket()})
            self.control_port = self.DeclareVectorOutputPort(
                "control", 1, self._calc_control,
                prerequisites_of_calc={self.all_input_ports_ticket(), self.xc_ticket()})
            self.inertia_estimate_port = self.DeclareVectorOutputPort(
                "inertia_estimate", 1, self._calc_inertia_estimate,
                prerequisites_of_calc={self.xc_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._p, other._initial_estimate, converter=converter)

        @property
        def parameters(self) -> MracParameters:
            return self._p

        @property
        def initial_estimate(self) -> float:
            """Î(0) (kg·m²), the design inertia."""
            return self._initial_estimate

        def inertia_estimate(self, context) -> float:
            """Î (kg·m²) in ``context``."""
            return self._initial_estimate * context.get_continuous_state_vector().GetAtIndex(0)

        def set_inertia_estimate(self, context, inertia: float):
            """Sets Î (kg·m²) in ``context``."""
            context.get_mutable_continuous_state_vector().SetAtIndex(
                0, inertia / self._initial_estimate)

        def _calc_signals(self, context, value):
            """(v, s) of eqs. (32)–(33)."""
            x = self.estimated_state_port.EvalBasicVector(context)
            xd = self.desired_state_port.EvalBasicVector(context)
            acc = self.desired_acceleration_port.EvalBasicVector(context).GetAtIndex(0)
            lam = self._p.lam
            e = x.GetAtIndex(0) - xd.GetAtIndex(0)
            e_dot = x.GetAtIndex(1) - xd.GetAtIndex(1)
            signals = value.get_mutable_value()
            if T is float:
                signals.SetAtIndex(0, acc - 2.0 * lam * e_dot - lam * lam * e)
                signals.SetAtIndex(1, e_dot + lam * e)
                return
            # The same operations in the same order (see scalar.held).
            e, e_dot = held(e), held(e_dot)
            signals.SetAtIndex(0, held(held(acc - 2.0 * lam * e_dot) - lam * lam * e))
            signals.SetAtIndex(1, held(e_dot + lam * e))

        def _signals(self, context):
            signals = self._signals_cache.Eval(context)
            return signals.GetAtIndex(0), signals.GetAtIndex(1)

        def _calc_control(self, context, output):
            v, _ = self._signals(context)
            estimate = self.inertia_estimate(context)
            output.SetAtIndex(0, (estimate if T is float else held(estimate)) * v)

        def _calc_inertia_estimate(self, context, output):
            output.SetAtIndex(0, self.inertia_estimate(context))

        def DoCalcTimeDerivatives(self, context, derivatives):
            v, s = self._signals(context)
            if T is float:
                rate = -self._p.gamma * v * s / self._initial_estimate
            else:
                rate = held(held(-self._p.gamma * v) * s) / self._initial_estimate
            if T is float and not math.isfinite(rate):
                # An error-controlled integrator would shrink its step forever.
                raise SimulationError(f"MRAC adaptation rate is {rate} at t = "
                                      f"{context.get_time():.6g} s (the loop diverged)")
            derivatives.get_mutable_vector().SetAtIndex(0, rate)

    return Impl


#: The controller on floats (the default instantiation).
MracController = default_instantiation(MracController_)
