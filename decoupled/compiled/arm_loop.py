"""An arm's closed loop with everything but the ``MultibodyPlant`` compiled.

:class:`~decoupled.validation.arm_loop.ArmLoop` wires a ``MultibodyPlant`` to
per-actuator controllers, references, friction and metrics: some forty
subsystems around the plant. :class:`CompiledArmLoop` keeps the plant (a
clone) and replaces the rest by one ``SymbolicVectorSystem``:

    plant state [q; v] ──▶ equations ──τφ (and τf)──▶ u = B (…) ──▶ plant

whose state is the controllers' and metrics' continuous state and whose
expressions come from :class:`~decoupled.compiled.flatten.FlatDiagram`, with
the references (every ``BangBangSource``) in closed form. As in the Diagram,
timed events put steps on the references' switches and the torques τφ and
the plant state are logged at every step (all C++).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.symbolic import Expression, Variable
from pydrake.systems.framework import Diagram, DiagramBuilder, TriggerType
from pydrake.systems.primitives import (
    Demultiplexer,
    MatrixGain,
    SymbolicVectorSystem,
    VectorLogSink,
)

from decoupled.compiled.flatten import FlatDiagram
from decoupled.compiled.guards import bounded
from decoupled.compiled.reference import bang_bang_expressions
from decoupled.errors import InputError
from decoupled.systems.bang_bang import BangBangSource
from decoupled.systems.metrics import peak_magnitude


def bang_bang_sources(diagram: Diagram) -> list[BangBangSource]:
    """Every ``BangBangSource`` in ``diagram``, at any depth."""
    found = []
    for system in diagram.GetSystems():
        if isinstance(system, BangBangSource):
            found.append(system)
        elif isinstance(system, Diagram):
            found += bang_bang_sources(system)
    return found


def reference_substitutes(diagram: Diagram, time: Variable) -> dict:
    """{source: its outputs as expressions of ``time``} for every BangBangSource."""
    return {s: bang_bang_expressions(s.profile, time) for s in bang_bang_sources(diagram)}


def arm_equations(loop: Diagram, plant: MultibodyPlant,
                  substitutes=None) -> tuple[FlatDiagram, list[Variable]]:
    """(the FlatDiagram of ``loop`` around ``plant``, the Variables that stand
    for the plant's state [q; v]): the references in closed form, the plant's
    state output as those variables, and other ``substitutes`` (as
    FlatDiagram's).

    Raises:
        InputError: if the loop cannot be flattened, or it drives another input
            of the plant than its actuation.
    """
    time = Variable("t")
    state = [Variable(f"plant_x{i}") for i in range(plant.num_multibody_states())]
    outputs = [None] * plant.num_output_ports()
    outputs[plant.get_state_output_port().get_index()] = [Expression(v) for v in state]
    substitutes = {**reference_substitutes(loop, time), **(substitutes or {}), plant: outputs}
    flat = FlatDiagram(loop, time=time, substitutes=substitutes)
    for index in range(plant.num_input_ports()):
        port = plant.get_input_port(index)
        if index != plant.get_actuation_input_port().get_index() and \
                (plant, port.get_index()) in loop.connection_map():
            raise InputError(f"the compiled arm loop drives only the plant's actuation; "
                             f"'{port.get_name()}' is connected too")
    return flat, state


class CompiledArmLoop(Diagram):
    """``loop``'s plant (cloned) closed by the rest of ``loop`` as one C++ system.

    Args:
        loop: a Diagram holding ``plant`` at its top level, whose other
            subsystems support symbolic scalars (an ArmLoop); its output
            ports "control", "ise", "joule" and "tracking_error" are read.
        plant: the loop's MultibodyPlant; only its state output and
            actuation input may be connected.

    Raises:
        InputError: if the loop cannot be compiled (see FlatDiagram), or it
            uses another port of the plant.
    """

    def __init__(self, loop: Diagram, plant: MultibodyPlant):
        super().__init__()
        flat, state = arm_equations(loop, plant)
        time, nx = flat.time, len(state)
        control = list(flat.output("control"))
        # The actuation u = B (…) is a constant matrix in the loop; kept as a C++
        # MatrixGain after the equations it costs one product instead of one
        # expression per actuator (and rounds exactly as the Diagram's gain).
        source, _ = loop.connection_map()[(plant, plant.get_actuation_input_port().get_index())]
        gain = source if isinstance(source, MatrixGain) else None
        head = list(flat.subsystem_input(gain, 0) if gain is not None else
                    flat.subsystem_input(plant, plant.get_actuation_input_port().get_index()))
        where = [next((k for k, e in enumerate(head) if e.EqualTo(c)), None) for c in control]
        if None in where:
            where = list(range(len(head), len(head) + len(control)))
            head += control
        self._control_rows = where
        periods = sorted({s.profile.switch_times[0] for s in bang_bang_sources(loop)})

        builder = DiagramBuilder()
        self._plant = builder.AddNamedSystem("plant", plant.Clone())
        self._equations = builder.AddNamedSystem("equations", SymbolicVectorSystem(
            time=time, state=list(flat.state), input=state,
            dynamics=[bounded(d) for d in flat.dynamics], output=head))
        builder.Connect(self._plant.get_state_output_port(), self._equations.get_input_port())
        signals = self._equations.get_output_port()
        if gain is not None:
            actuation = builder.AddNamedSystem("actuation", MatrixGain(gain.D()))
            builder.Connect(signals, actuation.get_input_port())
            into_plant = actuation.get_output_port()
        else:
            n_act = plant.get_actuation_input_port().size()
            split = builder.AddNamedSystem("split", Demultiplexer([n_act, len(head) - n_act]))
            builder.Connect(signals, split.get_input_port())
            into_plant = split.get_output_port(0)
        builder.Connect(into_plant, self._plant.get_actuation_input_port())
        for k, period in enumerate(periods):
            # Timed events on the switches (an unread periodic log, C++).
            sink = builder.AddNamedSystem(f"switching_instants_{k}", VectorLogSink(
                signals.size(), {TriggerType.kPeriodic}, period))
            builder.Connect(signals, sink.get_input_port())
        # publish_period = 0: one sample at initialization and after every step.
        self._signal_log = builder.AddNamedSystem("signal_log", VectorLogSink(signals.size(), 0.0))
        self._actuation_log = builder.AddNamedSystem(
            "actuation_log", VectorLogSink(into_plant.size(), 0.0))
        self._state_log = builder.AddNamedSystem("state_log", VectorLogSink(nx, 0.0))
        builder.Connect(signals, self._signal_log.get_input_port())
        builder.Connect(into_plant, self._actuation_log.get_input_port())
        builder.Connect(self._plant.get_state_output_port(), self._state_log.get_input_port())
        builder.BuildInto(self)
        self._flat, self._loop, self._original_plant = flat, loop, plant
        self._state = state
        self._switch_times = tuple(sorted({t for s in bang_bang_sources(loop)
                                           for t in s.profile.switch_times}))

    @property
    def plant(self) -> MultibodyPlant:
        """The compiled loop's own plant (a clone of the loop's)."""
        return self._plant

    def set_initial_state(self, root_context, loop_context) -> None:
        """Starts from the state of ``loop_context``, a context of the loop
        (e.g. after the loop's own ``set_initial_state``)."""
        plant_context = self._original_plant.GetMyContextFromRoot(loop_context)
        self._plant.SetPositionsAndVelocities(
            self._plant.GetMyMutableContextFromRoot(root_context),
            self._original_plant.GetPositionsAndVelocities(plant_context))
        self._equations.GetMyMutableContextFromRoot(root_context).SetContinuousState(
            self._flat.initial_state(loop_context))

    def values(self, root_context, names) -> dict[str, np.ndarray]:
        """The loop's output ports ``names`` at the state of ``root_context``."""
        context = self._equations.GetMyContextFromRoot(root_context)
        plant_context = self._plant.GetMyContextFromRoot(root_context)
        state = context.get_continuous_state_vector().CopyToVector()
        env = dict(zip(self._flat.state, state, strict=True))
        env.update(zip(self._state, self._plant.GetPositionsAndVelocities(plant_context),
                       strict=True))
        env[self._flat.time] = context.get_time()
        return self._flat.evaluate_outputs(names, env)

    def _log(self, sink, root_context):
        return sink.GetLog(sink.GetMyContextFromRoot(root_context))

    def signals(self, root_context) -> dict[str, np.ndarray]:
        """At every step so far: "time" (s), "actuation" (plant input, N·m),
        "control" (τφ, N·m) and "plant_state" [q; v] (rad, rad/s)."""
        log = self._log(self._signal_log, root_context)
        return {"time": log.sample_times().copy(),
                "actuation": self._log(self._actuation_log, root_context).data().copy(),
                "control": log.data()[self._control_rows].copy(),
                "plant_state": self._log(self._state_log, root_context).data().copy()}

    def max_torque(self, root_context) -> np.ndarray:
        """max |τφ| (N·m) per actuator over the steps, refined between them as
        the Diagram's metrics do."""
        log = self._log(self._signal_log, root_context)
        times, data = log.sample_times(), log.data()[self._control_rows]
        return np.array([peak_magnitude(times, row, self._switch_times) for row in data])
