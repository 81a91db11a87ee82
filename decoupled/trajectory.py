"""The bang-bang reference trajectory of eq. (18), without Drake.

Between θ0 and θf the joint accelerates at +a for tf/2 and decelerates at -a
for tf/2, with a = 4 (θf - θ0) / tf², then holds θf. The profile reaches θf
with zero velocity at tf and minimises the peak acceleration (hence the peak
torque of a pure inertia) over all rest-to-rest motions of duration tf.
:mod:`decoupled.systems.bang_bang` makes Drake sources of it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from decoupled.errors import InputError

_FLAGS = {"theta_0": "theta-0", "theta_f": "theta-f", "t_f": "tf"}


@dataclasses.dataclass(frozen=True)
class BangBangProfile:
    """Eq. (18): rest-to-rest motion θ0 → θf in tf seconds.

    Attributes:
        theta_0: initial angle (rad).
        theta_f: final angle (rad).
        t_f: duration (s), > 0.
    """

    theta_0: float = 0.0
    theta_f: float = math.pi / 2
    t_f: float = 1.0

    def __post_init__(self):
        for name in ("theta_0", "theta_f", "t_f"):
            if not math.isfinite(getattr(self, name)):
                raise InputError(f"bang-bang {name} must be finite (--{_FLAGS[name]}), got "
                                 f"{getattr(self, name)}")
        if not self.t_f > 0:
            raise InputError(f"bang-bang duration t_f must be positive (--tf), got {self.t_f} s")
        if not (self.t_f * self.t_f > 0 and math.isfinite(self.acceleration)):
            raise InputError(f"bang-bang motion of {self.theta_f - self.theta_0:g} rad in "
                             f"{self.t_f:g} s needs a non-finite acceleration")

    @property
    def acceleration(self) -> float:
        """The magnitude-signed acceleration a of the first half (rad/s²)."""
        return 4.0 * (self.theta_f - self.theta_0) / (self.t_f * self.t_f)

    def ideal_torque(self, inertia: float) -> float:
        """|I·a| (N·m): the torque that moves ``inertia`` along the profile."""
        return abs(inertia * self.acceleration)

    def torque_scale(self, inertia: float) -> float:
        """The torque (N·m) that counts as "one" for error control of the Joule
        integral: :meth:`ideal_torque`, or 1 N·m for a joint that (all but)
        does not move (below 1e-12 N·m). InputError, naming the flags, if the
        ideal torque is beyond what double precision can square."""
        ideal = self.ideal_torque(inertia)
        if not (math.isfinite(ideal) and ideal * ideal < math.inf):
            raise InputError(
                f"a motion of {self.theta_f - self.theta_0:g} rad in {self.t_f:g} s of a "
                f"{inertia:g} kg·m² joint (--theta-0, --theta-f, --tf, --inertia) needs a "
                f"torque of {ideal:g} N·m, beyond double precision")
        return ideal if ideal >= 1e-12 else 1.0

    def torque(self, inertia: float, times) -> np.ndarray:
        """I·θ̈d (N·m) at each of ``times`` (s): the ideal torque over time."""
        return inertia * self.sample(times)[2]

    @property
    def switch_times(self) -> tuple[float, float]:
        """The instants where θ̈d jumps: tf/2 and tf (s)."""
        return (0.5 * self.t_f, self.t_f)

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(θd, θ̇d, θ̈d) at time t.

        The acceleration is +a on [0, tf/2), −a on [tf/2, tf] and 0 after tf;
        before t = 0 the joint rests at θ0.
        """
        a = self.acceleration
        half = 0.5 * self.t_f
        if t < 0.0:
            return self.theta_0, 0.0, 0.0
        if t < half:
            return self.theta_0 + 0.5 * a * t * t, a * t, a
        if t <= self.t_f:
            r = self.t_f - t
            return self.theta_f - 0.5 * a * r * r, a * r, -a
        return self.theta_f, 0.0, 0.0

    def as_piecewise_polynomial(self):
        """θd(t) on [0, tf] as an exact piecewise quadratic.

        A cubic Hermite segment with the profile's end values and slopes is
        the quadratic of eq. (18) itself, so nothing is approximated.
        """
        half = 0.5 * self.t_f
        middle = 0.5 * (self.theta_0 + self.theta_f)
        from pydrake.trajectories import PiecewisePolynomial

        return PiecewisePolynomial.CubicHermite(
            [0.0, half, self.t_f],
            np.array([[self.theta_0, middle, self.theta_f]]),
            np.array([[0.0, self.acceleration * half, 0.0]]))

    def sample(self, times) -> np.ndarray:
        """Vectorised (θd, θ̇d, θ̈d) at each time: an array of shape (3, N), the
        same numbers as :meth:`__call__` at each time."""
        t = np.asarray(times, dtype=float).reshape(-1)
        a, half, t_f = self.acceleration, 0.5 * self.t_f, self.t_f
        out = np.empty((3, t.size))
        out[0], out[1], out[2] = self.theta_f, 0.0, 0.0  # after tf
        rising = (t >= 0.0) & (t < half)
        falling = (t >= half) & (t <= t_f)
        before = t < 0.0
        out[:, before] = np.array([[self.theta_0], [0.0], [0.0]])
        tr = t[rising]
        out[0, rising] = self.theta_0 + 0.5 * a * tr * tr
        out[1, rising] = a * tr
        out[2, rising] = a
        r = t_f - t[falling]
        out[0, falling] = self.theta_f - 0.5 * a * r * r
        out[1, falling] = a * r
        out[2, falling] = -a
        return out
