"""Section 4.2's "difference between the actuator torque and the ideal torque".

The paper reports the largest |τ − τ_ideal| "after the rise time" without
defining either. We define them explicitly:

* the ideal torque is the one that moves the true inertia along the reference,
  τ_ideal = I·θ̈d (optionally plus the friction at the desired velocity,
  τf(θ̇d), i.e. what a perfect controller would have to supply; at rest,
  τf's limit in the direction of the motion);
* in each half of the motion, [0, tf/2) and [tf/2, tf), the rise ends at the
  first instant after the switch at which the torque reaches the ideal level
  (the usual rise time, to the first crossing) or |τ − τ_ideal| stops
  decreasing (it came as close as it will); "after the rise time" is from
  there to the end of that half, so an overshoot counts.

The value is the maximum of |τ − τ_ideal| over those windows, sampled at
every integrator step.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class TorqueDeviation:
    """Attributes:
        value: max |τ − τ_ideal| after the rise (N·m).
        at_time: where it occurs (s).
        rise_times: per half, time from the switch to the end of the rise (s).
        windows: the (start, end) intervals searched (s).
        difference: τ − τ_ideal at every trace sample (N·m).
    """

    value: float
    at_time: float
    rise_times: tuple
    windows: tuple
    difference: np.ndarray


def torque_deviation(trace, profile, inertia: float, friction=None) -> TorqueDeviation:
    """The deviation of ``trace``'s torque from the ideal, as defined above.

    ``friction`` (StribeckParameters or None) adds τf(θ̇d) to the ideal torque.
    """
    t = trace.time
    ideal = profile.torque(inertia, t)
    if friction is not None:
        # At rest (θ̇d = 0, the start of the motion) the ideal torque is the limit
        # from the side the motion leaves to: friction's sign(0) = 0 would make
        # it jump by the static friction at the first step and end the rise there.
        v = np.asarray(trace.theta_dot_desired, dtype=float)
        v = np.where(v == 0, np.sign(ideal) * np.finfo(float).tiny, v)
        ideal = ideal + friction.torque(v)
    difference = trace.control - ideal
    half = profile.switch_times[0]
    best, best_t, rises, windows = 0.0, float("nan"), [], []
    for start, end in ((0.0, half), (half, profile.t_f)):
        inside = np.nonzero((t >= start) & (t < end))[0]
        if len(inside) < 2:
            continue
        d = difference[inside]
        gap = np.abs(d)
        # Reached: τ − τ_ideal changed sign; or |τ − τ_ideal| stopped decreasing.
        ends = np.nonzero((np.sign(d[1:]) != np.sign(d[0])) | (gap[1:] >= gap[:-1]))[0]
        if len(ends) == 0:
            continue
        first = inside[ends[0] + 1] if np.sign(d[ends[0] + 1]) != np.sign(d[0]) \
            else inside[ends[0]]
        rises.append(float(t[first] - start))
        windows.append((float(t[first]), float(end)))
        after = inside[inside >= first]
        k = after[np.argmax(np.abs(difference[after]))]
        if abs(difference[k]) > best:
            best, best_t = float(abs(difference[k])), float(t[k])
    return TorqueDeviation(value=best, at_time=best_t, rise_times=tuple(rises),
                           windows=tuple(windows), difference=difference)
