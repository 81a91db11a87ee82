"""Static Stribeck friction, eq. (30), as a Drake system.

    τf(θ̇) = (Fc + Fs exp(-|θ̇/θ̇s|^β)) sign(θ̇) + Fv θ̇

τf has the sign of the velocity; the joint plant subtracts it (I θ̈ = u - τf),
so friction opposes motion. Eq. (29) prints ``+ τf``, which would push the
joint along its motion; the paper's Table V is matched only with ``- τf``
(see docs/REPRODUCTION.md). sign(0) = 0, as in the paper's simulation.
"""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
from pydrake import symbolic
from pydrake.symbolic import Expression
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from decoupled.errors import InputError, SimulationError
from decoupled.systems.scalar import SCALARS, default_instantiation, with_sign_of


@dataclasses.dataclass(frozen=True)
class StribeckParameters:
    """Coefficients of eq. (30); defaults are the paper's 2R values (ref. [36]).

    Attributes:
        coulomb: Fc (N·m).
        static: Fs, the extra standstill friction (N·m).
        viscous: Fv (N·m·s/rad).
        stribeck_velocity: θ̇s (rad/s), > 0.
        exponent: β, > 0.
    """

    coulomb: float = 3.40e-2
    static: float = 4.60e-2
    viscous: float = 3.68e-4
    stribeck_velocity: float = 10.68
    exponent: float = 1.93

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"friction {field.name} must be finite and non-negative, "
                                 f"got {value}")
        if self.stribeck_velocity <= 0 or self.exponent <= 0:
            raise InputError("friction stribeck_velocity and exponent must be positive")

    def scaled(self, factor: float) -> StribeckParameters:
        """All torques multiplied by ``factor`` (the paper's 3R friction is 30×)."""
        if not (math.isfinite(factor) and factor >= 0):
            raise InputError(f"friction scale must be finite and non-negative (--friction-scale), "
                             f"got {factor}")
        return dataclasses.replace(self, coulomb=factor * self.coulomb,
                                   static=factor * self.static,
                                   viscous=factor * self.viscous)

    def torque(self, velocity):
        """τf (N·m) at ``velocity`` (rad/s); accepts scalars or arrays."""
        v = np.asarray(velocity, dtype=float)
        if v.ndim == 0:
            return self.torque_at(float(v))
        stribeck = self.static * np.exp(-np.abs(v / self.stribeck_velocity) ** self.exponent)
        return (self.coulomb + stribeck) * np.sign(v) + self.viscous * v

    def torque_at(self, v: float) -> float:
        """τf (N·m) at one velocity ``v`` (rad/s), in plain floats (the hot path)."""
        if v == 0.0:
            return 0.0
        magnitude = self.coulomb + self.static * math.exp(
            -abs(v / self.stribeck_velocity) ** self.exponent)
        return math.copysign(magnitude, v) + self.viscous * v


def friction_from_scale(scale: float) -> StribeckParameters | None:
    """The paper's 2R coefficients times ``scale`` (30 for its 3R arm); None for 0.

    Raises InputError unless ``scale`` is finite and non-negative.
    """
    parameters = StribeckParameters().scaled(scale)
    return None if scale == 0 else parameters


@TemplateSystem.define("StribeckFriction_", T_list=SCALARS, scope=sys.modules[__name__])
def StribeckFriction_(T):

    class Impl(LeafSystem_[T]):
        """τf(θ̇) of eq. (30).

        Input ports:
            velocity: [θ̇ (rad/s)].
        Output ports:
            friction_torque: [τf (N·m)], same sign as θ̇ (the plant subtracts it).

        Instantiated for float (``StribeckFriction``) and symbolic expressions
        (``ToSymbolic()``); a non-finite velocity is an error in the float
        system only.
        """

        def _construct(self, parameters: StribeckParameters, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._p = parameters
            self.velocity_port = self.DeclareVectorInputPort("velocity", 1)
            # The torque depends on the velocity alone: said so, Drake needs no
            # symbolic copy of the system to find its direct feedthrough at Build.
            self.friction_torque_port = self.DeclareVectorOutputPort(
                "friction_torque", 1, self._calc_friction_torque,
                prerequisites_of_calc={self.all_input_ports_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._p, converter=converter)

        @property
        def parameters(self) -> StribeckParameters:
            return self._p

        def _calc_friction_torque(self, context, output):
            v = self.velocity_port.EvalBasicVector(context).GetAtIndex(0)
            if T is not float:
                output.SetAtIndex(0, _symbolic_torque(self._p, v))
                return
            if not math.isfinite(v):
                raise SimulationError(f"joint velocity is {v} rad/s at t = "
                                      f"{context.get_time():.6g} s")
            output.SetAtIndex(0, self._p.torque_at(v))

    return Impl


def _symbolic_torque(p: StribeckParameters, v: Expression) -> Expression:
    """Eq. (30) as an expression of the velocity v (rad/s), sign(0) = 0."""
    magnitude = p.coulomb + p.static * symbolic.exp(
        -symbolic.pow(symbolic.abs(v / p.stribeck_velocity), p.exponent))
    return with_sign_of(v, magnitude) + p.viscous * v


#: The friction system on floats (the default instantiation).
StribeckFriction = default_instantiation(StribeckFriction_)
