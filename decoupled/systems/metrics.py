"""The paper's performance indices, accumulated while the simulator runs.

    ISE   = ∫ e² dt     (rad²·s), eq. (19), e = θ − θd
    Joule = ∫ τ² dt     (N²·m²·s), eq. (20)
    MT    = max |τ|     (N·m)

ISE and Joule are continuous states integrated by the simulator's own
integrator, in scaled form, ∫(e/e_s)² and ∫(τ/τ_s)², so that the
integrator's error control, which weighs every state in absolute terms,
treats a Joule value of 10⁵ N²·m²·s (the 3R arm) like one of 10 (the 2R arm).
The integrands are evaluated in C++ (a ``SymbolicVectorSystem``).

MT comes from the torque at every integrator step, recorded by a C++
``VectorLogSink`` (the steps include the reference's switching instants),
and is refined between samples by :func:`peak_magnitude`. A per-step Python
callback would cost more than the rest of a step.

The paper's "ISE" column is not ∫e²dt but ∫e²dt divided by a sampling step
(docs/REPRODUCTION.md); that conversion is made where the step is known, not here.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.symbolic import Variable
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    Multiplexer,
    SymbolicVectorSystem,
    VectorLogSink,
)

from decoupled.errors import InputError


def peak_magnitude(times, values, breaks=()) -> float:
    """max |value| over samples of a piecewise-smooth signal, refined between them.

    Around every sampled local maximum within 0.1 % of the largest sample, a
    parabola through it and its two neighbours gives the peak between
    samples, provided all three lie in one smooth piece: no instant of
    ``breaks`` (where the signal may jump or kink) strictly after the first
    of them. A maximum at a break is taken as sampled. The error of the
    refinement is third order in the step, against second order for the raw
    samples.
    """
    t = np.asarray(times, dtype=float)
    y = np.abs(np.asarray(values, dtype=float))
    if len(y) == 0:
        return 0.0
    best = float(y.max())
    if len(y) < 3:
        return best
    breaks = np.asarray(breaks, dtype=float)
    inner = np.nonzero((y[1:-1] >= y[:-2]) & (y[1:-1] >= y[2:])
                       & (y[1:-1] >= best * (1 - 1e-3)))[0] + 1
    for k in inner:
        t0, t1, t2 = t[k - 1], t[k], t[k + 1]
        if np.any((breaks > t0) & (breaks <= t2)) or not (t0 < t1 < t2):
            continue
        # Parabola through the three samples, in divided differences.
        d01 = (y[k] - y[k - 1]) / (t1 - t0)
        d12 = (y[k + 1] - y[k]) / (t2 - t1)
        curvature = (d12 - d01) / (t2 - t0)
        if curvature >= 0:
            continue
        vertex = 0.5 * (t0 + t1) - d01 / (2 * curvature)
        if t0 <= vertex <= t2:
            best = max(best, float(y[k - 1] + d01 * (vertex - t0)
                                   + curvature * (vertex - t0) * (vertex - t1)))
    return best


def _check_scale(value: float, what: str) -> float:
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"metrics {what} must be positive, got {value}")
    if not (0 < value * value < math.inf):
        raise InputError(f"metrics {what} {value:g} is out of range: its square is not a "
                         "finite positive number")
    return float(value)


class TrackingMetrics(Diagram):
    """ISE, Joule effect and maximum torque of one joint.

    Input ports:
        tracking_error: [e (rad)].
        control: [τ (N·m)].
    Output ports:
        ise: [∫e²dt (rad²·s)]; state only.
        joule: [∫τ²dt (N²·m²·s)]; state only.
    After a simulation, :meth:`max_torque` gives max |τ| (N·m) over the steps.

    Args:
        error_scale: e_s (rad), the error that counts as "one" for step-size control.
        torque_scale: τ_s (N·m), likewise for the torque; the ideal torque
            I·a of the reference is a good choice.
        switch_times: instants where the torque may jump or kink (s); the
            peak is not interpolated across them.
    """

    def __init__(self, *, error_scale: float = 1.0, torque_scale: float = 1.0,
                 switch_times=()):
        super().__init__()
        es = _check_scale(error_scale, "error_scale")
        ts = _check_scale(torque_scale, "torque_scale")
        self._switch_times = tuple(float(t) for t in switch_times)
        e, tau = Variable("e"), Variable("tau")
        ise, joule = Variable("ise_scaled"), Variable("joule_scaled")
        integrals = SymbolicVectorSystem(
            state=[ise, joule], input=[e, tau],
            dynamics=[(e / es) ** 2, (tau / ts) ** 2],
            output=[es**2 * ise, ts**2 * joule])
        builder = DiagramBuilder()
        stack = builder.AddNamedSystem("stack_inputs", Multiplexer([1, 1]))
        builder.AddNamedSystem("integrals", integrals)
        split = builder.AddNamedSystem("split", Demultiplexer(2, 1))
        # publish_period = 0: one sample at initialization and after every step.
        self._torque_log = builder.AddNamedSystem("torque_log", VectorLogSink(1, 0.0))
        builder.Connect(stack.get_output_port(), integrals.get_input_port())
        builder.Connect(integrals.get_output_port(), split.get_input_port())
        builder.ExportInput(stack.get_input_port(0), "tracking_error")
        control = builder.ExportInput(stack.get_input_port(1), "control")
        builder.ConnectInput(control, self._torque_log.get_input_port())
        builder.ExportOutput(split.get_output_port(0), "ise")
        builder.ExportOutput(split.get_output_port(1), "joule")
        builder.BuildInto(self)
        self.tracking_error_port = self.GetInputPort("tracking_error")
        self.control_port = self.GetInputPort("control")
        self.ise_port = self.GetOutputPort("ise")
        self.joule_port = self.GetOutputPort("joule")

    def torque_samples(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(times (s), τ (N·m)) recorded so far in this system's ``context``."""
        log = self._torque_log.GetLog(self.GetSubsystemContext(self._torque_log, context))
        return log.sample_times(), log.data()[0]

    def max_torque(self, context) -> float:
        """max |τ| (N·m) over the recorded steps, refined between them."""
        return peak_magnitude(*self.torque_samples(context), self._switch_times)
