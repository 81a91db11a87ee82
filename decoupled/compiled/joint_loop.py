"""A :class:`~decoupled.loop.JointLoop` compiled into one C++ system.

The ``JointLoop`` Diagram is the model one reads, tests and renders: about 20
subsystems in four nested diagrams, some of them Python ``LeafSystem``\\ s.
Evaluating it costs the diagram's bookkeeping and the Python calls on every
derivative evaluation. :class:`CompiledLoop` runs the same equations as one
``SymbolicVectorSystem`` (expressions evaluated in C++):

    ẋ = f(x, t),  x = the loop's continuous state in the Diagram's order,

obtained by :class:`~decoupled.compiled.flatten.FlatDiagram` from the loop's
own subsystems (any controller that supports symbolic scalars compiles, with
no per-controller formula), with the bang-bang reference in closed form
(:mod:`decoupled.compiled.reference`). Beside it, the same
timed events as the Diagram's ``SwitchingInstants`` put step boundaries on
tf/2 and tf, and a ``VectorLogSink`` records the torque at every step, as
the Diagram's metrics do; all three are C++. Started from the same state with the same integrator,
the two take the same steps and give the same ISE, Joule and max torque to
rounding (the tests hold them to 1e-9).
"""

from __future__ import annotations

import numpy as np
from pydrake.symbolic import Variable
from pydrake.systems.framework import Diagram, DiagramBuilder, TriggerType
from pydrake.systems.primitives import SymbolicVectorSystem, VectorLogSink

from decoupled.compiled.flatten import FlatDiagram
from decoupled.compiled.guards import bounded
from decoupled.compiled.reference import bang_bang_expressions
from decoupled.errors import InputError
from decoupled.systems.bang_bang import BangBangSource
from decoupled.systems.metrics import peak_magnitude

#: The loop's output ports logged at every step with ``record=True``.
RECORDED = ("state", "desired_state", "control")


def flat_equations(loop: Diagram, recorded) -> tuple[FlatDiagram, object, np.ndarray, tuple]:
    """(the loop's FlatDiagram, its bang-bang profile, the expressions of its
    output ports ``recorded`` stacked, ``recorded``): the reference in closed
    form instead of the BangBangSource.

    Raises:
        InputError: unless the loop has exactly one BangBangSource, or if a
            subsystem cannot be flattened.
    """
    sources = [s for s in loop.GetSystems() if isinstance(s, BangBangSource)]
    if len(sources) != 1:
        raise InputError(f"a compiled loop needs exactly one BangBangSource, "
                         f"'{loop.get_name()}' has {len(sources)}")
    profile = sources[0].profile
    time = Variable("t")
    flat = FlatDiagram(loop, time=time,
                       substitutes={sources[0]: bang_bang_expressions(profile, time)})
    recorded = tuple(recorded)
    signals = np.concatenate([flat.output(name) for name in recorded])
    return flat, profile, signals, recorded


class CompiledLoop(Diagram):
    """The equations of ``loop`` as one C++ system, with its events and torque log.

    Output ports:
        signals: what is logged at every step: [τ (N·m)], or with
            ``record=True`` [θ (rad), θ̇ (rad/s), θd (rad), θ̇d (rad/s), τ (N·m)].

    Args:
        loop: a JointLoop (or any Diagram with one ``BangBangSource``, a
            ``control`` output port and the other ports it is asked for).
        record: log the state and reference too (for :meth:`signals`).

    Raises:
        InputError: if a subsystem cannot be flattened (see FlatDiagram).
    """

    def __init__(self, loop: Diagram, *, record: bool = False):
        super().__init__()
        flat, profile, signals, self._recorded = flat_equations(
            loop, RECORDED if record else ("control",))
        builder = DiagramBuilder()
        self._equations = builder.AddNamedSystem("equations", SymbolicVectorSystem(
            time=flat.time, state=list(flat.state),
            dynamics=[bounded(d) for d in flat.dynamics],
            output=list(signals)))
        # Timed events at k·tf/2 put step boundaries on the switches, as the
        # Diagram's SwitchingInstants do, but in C++ (a periodic log, unread).
        switching = builder.AddNamedSystem("switching_instants", VectorLogSink(
            len(signals), {TriggerType.kPeriodic}, profile.switch_times[0]))
        # publish_period = 0: one sample at initialization and after every step.
        self._log = builder.AddNamedSystem("signal_log", VectorLogSink(len(signals), 0.0))
        for sink in (switching, self._log):
            builder.Connect(self._equations.get_output_port(), sink.get_input_port())
        builder.ExportOutput(self._equations.get_output_port(), "signals")
        builder.BuildInto(self)
        self._flat = flat
        self._loop = loop
        self._profile = profile

    @property
    def profile(self):
        return self._profile

    @property
    def flat(self) -> FlatDiagram:
        """The loop's equations as expressions."""
        return self._flat

    @property
    def equations(self) -> SymbolicVectorSystem:
        return self._equations

    def set_initial_state(self, root_context, loop_context=None) -> None:
        """Starts from the state of ``loop_context`` (a context of the JointLoop;
        by default its subsystems' default states: at rest at θ0, MRAC at Î(0))."""
        self._equations.GetMyMutableContextFromRoot(root_context).SetContinuousState(
            self._flat.initial_state(loop_context))

    def values(self, root_context, names) -> dict[str, np.ndarray]:
        """The JointLoop's output ports ``names`` (e.g. "ise", "joule",
        "tracking_error") at the time and state of ``root_context``."""
        context = self._equations.GetMyContextFromRoot(root_context)
        state = context.get_continuous_state_vector().CopyToVector()
        env = dict(zip(self._flat.state, state, strict=True))
        env[self._flat.time] = context.get_time()
        return self._flat.evaluate_outputs(names, env)

    def signals(self, root_context) -> tuple[np.ndarray, np.ndarray]:
        """(times (s), logged signals) at every step so far."""
        log = self._log.GetLog(self._log.GetMyContextFromRoot(root_context))
        return log.sample_times(), log.data()

    def max_torque(self, root_context) -> float:
        """max |τ| (N·m) over the steps so far, refined between them as the
        Diagram's metrics do (:func:`~decoupled.systems.metrics.peak_magnitude`)."""
        times, data = self.signals(root_context)
        return peak_magnitude(times, data[-1], self._profile.switch_times)
