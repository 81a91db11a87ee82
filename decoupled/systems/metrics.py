"""The paper's performance indices, accumulated while the simulator runs.

    ISE   = ∫ e² dt     (rad²·s), eq. (19), e = θ − θd
    Joule = ∫ τ² dt     (N²·m²·s), eq. (20)
    MT    = max |τ|     (N·m)

ISE and Joule are continuous states integrated by the simulator's own
integrator. They are integrated in scaled form, ∫(e/e_s)² and ∫(τ/τ_s)², so
that the integrator's error control, which weighs every state in absolute
terms, treats a Joule value of 10⁵ N²·m²·s (the 3R arm) like one of 10 (the
2R arm). MT is a discrete state sampled at every step boundary (including the
timed events of the reference) and maxed with the present value at output.

The paper's "ISE" column is not ∫e²dt but ∫e²dt divided by a sampling step
(REPRODUCTION.md); that conversion is made where the step is known, not here.
"""

from __future__ import annotations

import math

from pydrake.symbolic import Variable
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import Demultiplexer, Multiplexer, SymbolicVectorSystem

from decoupled.errors import InputError


class PeakTracker(LeafSystem):
    """max |τ| over the step boundaries so far and the present input.

    Input ports:
        control: [τ (N·m)].
    Output ports:
        max_torque: [max |τ| (N·m)]; direct feedthrough from ``control``.
    Discrete state:
        [max |τ| at the step boundaries so far], zero initially.
    """

    def __init__(self):
        super().__init__()
        self.control_port = self.DeclareVectorInputPort("control", 1)
        self._peak = self.DeclareDiscreteState(1)
        self.DeclarePerStepDiscreteUpdateEvent(self._sample)
        self.max_torque_port = self.DeclareVectorOutputPort(
            "max_torque", 1, self._calc_max_torque,
            prerequisites_of_calc={self.xd_ticket(), self.control_port.ticket()})

    def _sample(self, context, discrete_state):
        tau = abs(self.control_port.EvalBasicVector(context).GetAtIndex(0))
        peak = context.get_discrete_state(self._peak).GetAtIndex(0)
        if tau > peak:
            discrete_state.get_mutable_vector(self._peak).SetAtIndex(0, tau)
        return EventStatus.Succeeded()

    def _calc_max_torque(self, context, output):
        tau = abs(self.control_port.EvalBasicVector(context).GetAtIndex(0))
        output.SetAtIndex(0, max(context.get_discrete_state(self._peak).GetAtIndex(0), tau))


def _check_scale(value: float, what: str) -> float:
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"metrics {what} must be positive, got {value}")
    return float(value)


class TrackingMetrics(Diagram):
    """ISE, Joule effect and maximum torque of one joint.

    Input ports:
        tracking_error: [e (rad)].
        control: [τ (N·m)].
    Output ports:
        ise: [∫e²dt (rad²·s)]; state only.
        joule: [∫τ²dt (N²·m²·s)]; state only.
        max_torque: [max |τ| (N·m)]; direct feedthrough from ``control``.

    Args:
        error_scale: e_s (rad), the error that counts as "one" for step-size control.
        torque_scale: τ_s (N·m), likewise for the torque; the ideal torque
            I·a of the reference is a good choice.

    The integrands are evaluated in C++ (a ``SymbolicVectorSystem``), so the
    metrics add no Python call to a derivative evaluation.
    """

    def __init__(self, *, error_scale: float = 1.0, torque_scale: float = 1.0):
        super().__init__()
        es = _check_scale(error_scale, "error_scale")
        ts = _check_scale(torque_scale, "torque_scale")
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
        peak = builder.AddNamedSystem("peak", PeakTracker())
        builder.Connect(stack.get_output_port(), integrals.get_input_port())
        builder.Connect(integrals.get_output_port(), split.get_input_port())
        builder.ExportInput(stack.get_input_port(0), "tracking_error")
        control = builder.ExportInput(stack.get_input_port(1), "control")
        builder.ConnectInput(control, peak.control_port)
        builder.ExportOutput(split.get_output_port(0), "ise")
        builder.ExportOutput(split.get_output_port(1), "joule")
        builder.ExportOutput(peak.max_torque_port, "max_torque")
        builder.BuildInto(self)
        self.tracking_error_port = self.GetInputPort("tracking_error")
        self.control_port = self.GetInputPort("control")
        self.ise_port = self.GetOutputPort("ise")
        self.joule_port = self.GetOutputPort("joule")
        self.max_torque_port = self.GetOutputPort("max_torque")
