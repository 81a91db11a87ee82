"""PID through Drake's ``PidController``, designed by bandwidth.

u = kp (θd − θ) + ki ∫(θd − θ) dt + kd (θ̇d − θ̇), pure feedback like the
paper's lead and LQR. On the double integrator I θ̈ = u the closed loop is

    I s³ + kd s² + kp s + ki = 0,

and the design places a triple pole at s = −ω: kd = 3 I ω, kp = 3 I ω²,
ki = I ω³. The closed loop from θd to θ is then
T(s) = (3 (s/ω)² + 3 (s/ω) + 1) / (s/ω + 1)³, whose −3 dB bandwidth is
3.899 ω (with a 2.2 dB peak at 1.15 ω) whatever the inertia, so ω follows
from the bandwidth asked for: :class:`PidParameters` holds that bandwidth.

The paper has no PID. Its default for a joint (:meth:`PidSpec.default_parameters`)
matches the bandwidth of that joint's LQR loop, T(s) = (K2 s + K1) /
(I s² + K2 s + K1): 1592 rad/s for the paper's 2R joint, 700 rad/s for its 3R
joint. This controller is the proof that a controller is added in one module
and one line of the table.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from decoupled.controllers.spec import ControllerSpec, Flag, ParameterLookup
from decoupled.errors import InputError
from decoupled.systems.joint_plant import check_inertia

HALF_POWER = 1.0 / math.sqrt(2.0)


@dataclasses.dataclass(frozen=True)
class PidParameters:
    """Attributes:
        bandwidth: the closed loop's −3 dB bandwidth (rad/s), > 0.
    """

    bandwidth: float

    def __post_init__(self):
        if not (math.isfinite(self.bandwidth) and self.bandwidth > 0):
            raise InputError(f"PID bandwidth must be positive (--bandwidth), got {self.bandwidth} "
                             "rad/s")


def closed_loop_bandwidth(numerator, denominator) -> float:
    """The −3 dB bandwidth (rad/s) of T(s) = numerator(s)/denominator(s)
    (coefficients, highest power first, T(0) ≠ 0): the lowest frequency at
    which |T(jω)| falls below |T(0)|/√2 and stays there."""
    num, den = np.asarray(numerator, dtype=float), np.asarray(denominator, dtype=float)
    dc = abs(num[-1] / den[-1])
    roots = np.abs(np.concatenate([np.roots(num), np.roots(den)]))
    roots = roots[roots > 0]
    lo, hi = math.log10(roots.min()) - 3.0, math.log10(roots.max()) + 3.0
    omega = np.logspace(lo, hi, int(200 * (hi - lo)) + 1)

    def gain(w):
        s = 1j * w
        return np.abs(np.polyval(num, s) / np.polyval(den, s)) / dc

    above = np.nonzero(gain(omega) >= HALF_POWER)[0]
    if above.size == 0 or above[-1] == omega.size - 1:
        raise InputError("the closed loop has no finite −3 dB bandwidth")
    a, b = omega[above[-1]], omega[above[-1] + 1]
    for _ in range(60):  # bisection in log ω between the last sample above and the next
        m = math.sqrt(a * b)
        a, b = (m, b) if gain(m) >= HALF_POWER else (a, m)
    return math.sqrt(a * b)


@functools.cache
def _bandwidth_per_pole() -> float:
    """−3 dB bandwidth of the triple-pole PID loop per unit ω (3.899)."""
    return closed_loop_bandwidth([3.0, 3.0, 1.0], [1.0, 3.0, 3.0, 1.0])


def pid_gains(parameters: PidParameters, inertia: float) -> tuple[float, float, float]:
    """(kp (N·m/rad), ki (N·m/(rad·s)), kd (N·m·s/rad)) for a joint of ``inertia`` (kg·m²)."""
    inertia = check_inertia(inertia, "design inertia")
    omega = parameters.bandwidth / _bandwidth_per_pole()
    gains = (3.0 * inertia * omega * omega, inertia * omega * omega * omega,
             3.0 * inertia * omega)  # products overflow to inf (** would raise)
    if not all(math.isfinite(g) for g in gains):
        raise InputError(f"PID bandwidth {parameters.bandwidth:g} rad/s gives non-finite "
                         "gains")
    return gains


class PidSpec(ControllerSpec):
    name = "pid"
    title = "PID (Drake's PidController), triple pole"
    parameters_type = PidParameters
    flags = (Flag("--bandwidth", ("bandwidth",), "PID: the closed loop's −3 dB bandwidth, "
                  "rad/s (default: the LQR loop's)", ("RAD_S",)),)

    def build(self, parameters: PidParameters, design_inertia: float):
        from pydrake.systems.controllers import PidController

        self.check_parameters(parameters)
        kp, ki, kd = pid_gains(parameters, design_inertia)
        return PidController(kp=[kp], ki=[ki], kd=[kd])

    def batched(self, parameters, design_inertias):
        """u = kp (θd − θ) + ki z + kd (θ̇d − θ̇), z' = θd − θ per run: the law
        of Drake's ``PidController`` that :meth:`build` uses."""
        from decoupled.controllers.batched import LinearLaw, check_batch

        for p in parameters:
            self.check_parameters(p)
        _, inertias = check_batch(parameters, design_inertias)
        kp, ki, kd = np.array([pid_gains(p, float(i))
                               for p, i in zip(parameters, inertias, strict=True)]).T
        return LinearLaw(kp=kp, kd=kd, kz=ki, rate_e=-np.ones(kp.size), rate_z=np.zeros(kp.size))

    def gains(self, system, design_inertia: float) -> dict:
        return {"kp": float(system.get_Kp_vector()[0]), "ki": float(system.get_Ki_vector()[0]),
                "kd": float(system.get_Kd_vector()[0])}

    def default_parameters(self, design_inertia: float,
                           paper: ParameterLookup) -> PidParameters:
        """The bandwidth of the LQR loop of ``paper("lqr")`` at ``design_inertia``."""
        from decoupled.systems.lqr import lqr_gain

        inertia = check_inertia(design_inertia, "design inertia")
        k1, k2 = lqr_gain(paper("lqr"), inertia)
        return PidParameters(bandwidth=closed_loop_bandwidth([k2, k1], [inertia, k2, k1]))


SPEC = PidSpec()
