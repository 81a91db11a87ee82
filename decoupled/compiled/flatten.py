"""A Drake ``Diagram``'s continuous dynamics as one set of symbolic expressions.

Every leaf system is converted with ``ToSymbolic()`` and evaluated once per
port on a context whose continuous state is one fresh ``Variable`` per entry,
whose time is a time ``Variable`` and whose inputs are placeholder
variables; the expressions of the outputs each input is connected to —
followed through the connection maps of the nested diagrams and their
exported ports — are then substituted for the placeholders that appear
(which also tells the direct feedthrough). What comes out is ẋ = f(x, t) for
the stacked state, in the diagram's own order, and any port's value as an
expression of x and t.

The expressions round as the Diagram does: each leaf's output is ``held``
(:func:`decoupled.systems.scalar.held`), so Drake's flattening of sums and
products never reorders operations across systems, and the leaves' own
symbolic laws keep their float code's order. Evaluated on the same numbers,
a flattened loop gives the Diagram's derivatives to the last bit (the tests
check this), so the same integrator takes the same steps.

Some subsystems can be *substituted*: their outputs are given as expressions
(the bang-bang reference in closed form; a ``MultibodyPlant``'s state as
input variables) and they contribute no state. Nothing here knows which
controller, plant or metric a diagram holds: any leaf that supports symbolic
scalars (Drake's C++ primitives, ``PidController``, ``LinearSystem``, the
project's ``TemplateSystem``\\ s) is flattened alike.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import numpy as np
from pydrake.symbolic import Evaluate, Expression, ExpressionKind, Variable
from pydrake.systems.framework import Diagram, InputPortIndex, OutputPortIndex, System

from decoupled.errors import InputError
from decoupled.systems.scalar import held

_REORDERED = (ExpressionKind.Add, ExpressionKind.Mul)


def _describe(system: System) -> str:
    return f"subsystem '{system.get_name()}' ({type(system).__name__})"


def _hold(value: Expression) -> Expression:
    return held(value) if value.get_kind() in _REORDERED else value


class _Leaf:
    """A leaf system's symbolic copy, evaluated once per port on placeholders.

    Its context has one Variable per continuous state entry and, on every
    input, one placeholder Variable per entry; an output's expression then
    shows which inputs it depends on (its direct feedthrough, without Drake's
    costly sparsity analysis), and the inputs' expressions are substituted in.
    """

    def __init__(self, system: System, time: Variable, name: str):
        if system.num_discrete_state_groups() or system.num_abstract_states():
            raise InputError(f"{_describe(system)} has discrete or abstract state; only "
                             "continuous-time loops can be compiled")
        converted = system.ToSymbolicMaybe()
        if converted is None:
            raise InputError(f"{_describe(system)} does not support symbolic scalars, so "
                             "the loop cannot be compiled (make it a TemplateSystem)")
        self.system = system
        self._converted = converted
        # From the float system: a scalar conversion need not keep a configured
        # default state (LinearSystem's does not).
        self.default_state = (system.CreateDefaultContext().get_continuous_state_vector()
                              .CopyToVector() if system.num_continuous_states() else np.zeros(0))
        context = converted.CreateDefaultContext()
        context.SetTime(Expression(time))
        self.state = [Variable(f"{name}_x{i}") for i in range(context.num_continuous_states())]
        if self.state:
            context.SetContinuousState(np.array([Expression(v) for v in self.state]))
        self.placeholders = []
        for i in range(converted.num_input_ports()):
            port = converted.get_input_port(i)
            variables = [Variable(f"{name}_u{i}_{j}") for j in range(port.size())]
            port.FixValue(context, np.array([Expression(v) for v in variables]))
            self.placeholders.append(variables)
        self._by_placeholder = {v.get_id(): i for i, vs in enumerate(self.placeholders)
                                for v in vs}
        self._context = context

    def _evaluate(self, what, calc):
        try:
            return calc()
        except InputError:
            raise
        except (RuntimeError, TypeError, ValueError) as e:
            raise InputError(f"{_describe(self.system)} cannot be evaluated on symbolic "
                             f"scalars ({what()}): {e}") from None

    def output(self, port: int):
        return self._evaluate(
            lambda: f"output {self.system.get_output_port(port).get_name()}",
            lambda: list(self._converted.get_output_port(port).Eval(self._context)))

    def derivatives(self):
        return self._evaluate(lambda: "time derivatives", lambda: list(
            self._converted.EvalTimeDerivatives(self._context).CopyToVector()))

    def inputs_in(self, expressions) -> list[int]:
        """The input ports whose placeholders appear in ``expressions``."""
        ports = set()
        for e in expressions:
            for v in e.GetVariables():
                port = self._by_placeholder.get(v.get_id())
                if port is not None:
                    ports.add(port)
        return sorted(ports)


class FlatDiagram:
    """The expressions of ``diagram``'s continuous dynamics.

    Args:
        diagram: a Diagram whose leaf systems (other than those inside
            ``substitutes``) support symbolic scalars and have continuous
            state only.
        time: the Variable that stands for time.
        substitutes: subsystem (at any depth) -> one sequence of expressions
            per output port (None for a port that must not be used); those
            subsystems are not converted and add no state.

    Attributes:
        time: the time Variable.
        state: the state Variables, in the diagram's continuous-state order
            (substituted subsystems left out).
        dynamics: ẋ for each entry of ``state``.

    Raises:
        InputError: naming the leaf that cannot be flattened (no symbolic
            support, discrete or abstract state, an unconnected input, or a
            law that fails on expressions).
    """

    def __init__(self, diagram: Diagram, *, time: Variable,
                 substitutes: Mapping[System, Sequence[Sequence[Expression]]] | None = None):
        self.time = time
        self._diagram = diagram
        self._substitutes = {
            id(s): [None if v is None else np.array(list(v), dtype=object) for v in values]
            for s, values in (substitutes or {}).items()}
        self._parent = {}       # id(system) -> the diagram it is in
        self._exported = {}     # (id(child), input) -> (diagram, diagram input)
        self._connections = {}  # id(diagram) -> its connection map
        self._leaves = {}       # id(leaf) -> _Leaf
        self._prefixes = set()  # the leaves' variable prefixes
        self._outputs = {}      # (id(system), output) -> expressions
        self._in_progress = set()
        self._stacked = {}      # output names -> (their expressions stacked, sizes)
        self._state_leaves = []
        self._alive = []
        state = []
        self._walk(diagram, state)
        self.state = tuple(state)
        dynamics = []
        for leaf in self._state_leaves:
            dynamics += list(self._derivatives(leaf))
        self.dynamics = tuple(dynamics)

    def _walk(self, diagram: Diagram, state: list) -> None:
        # Systems are looked up by id(): keeping every wrapper alive makes pybind
        # hand back the same Python object for a C++ subsystem on every call.
        self._alive.append(diagram)
        self._connections[id(diagram)] = diagram.connection_map()
        for system in diagram.GetSystems():
            self._alive.append(system)
            self._parent[id(system)] = diagram
            if id(system) in self._substitutes:
                continue
            if isinstance(system, Diagram):
                for j in range(system.num_input_ports()):
                    for child, index in system.GetInputPortLocators(InputPortIndex(j)):
                        self._alive.append(child)
                        self._exported[(id(child), int(index))] = (system, j)
                self._walk(system, state)
            elif system.num_continuous_states() or system.num_discrete_state_groups() \
                    or system.num_abstract_states():
                leaf = self._leaf(system)
                state += leaf.state
                self._state_leaves.append(system)

    def _leaf(self, system: System) -> _Leaf:
        if id(system) not in self._leaves:
            self._leaves[id(system)] = _Leaf(system, self.time, self._variable_prefix(system))
        return self._leaves[id(system)]

    def _variable_prefix(self, system: System) -> str:
        """The system's name made a C identifier, unique among the leaves: its
        variables (``{prefix}_x0``, …) then print as distinct plain names,
        which the native engine's C generator relies on."""
        prefix = re.sub(r"\W", "_", system.get_name() or "system", flags=re.ASCII)
        if not re.match(r"[A-Za-z_]", prefix):
            prefix = "s_" + prefix
        unique, n = prefix, 1
        while unique in self._prefixes:
            n += 1
            unique = f"{prefix}_{n}"
        self._prefixes.add(unique)
        return unique

    def subsystem_output(self, system: System, port: int) -> np.ndarray:
        """The expressions of output ``port`` of a subsystem at any depth."""
        port = int(port)
        key = (id(system), port)
        if id(system) in self._substitutes:
            value = self._substitutes[id(system)][port]
            if value is None:
                raise InputError(f"output '{system.get_output_port(port).get_name()}' of "
                                 f"{_describe(system)} is not available to the compiled system")
            return value
        if key in self._outputs:
            return self._outputs[key]
        if key in self._in_progress:
            raise InputError(f"{_describe(system)}: algebraic loop through output {port}")
        self._in_progress.add(key)
        if isinstance(system, Diagram):
            value = self.subsystem_output(*system.get_output_port_locator(OutputPortIndex(port)))
        else:
            leaf = self._leaf(system)
            value = self._resolve(leaf, leaf.output(port))
            value = np.array([_hold(v) for v in value], dtype=object)
        self._in_progress.discard(key)
        self._outputs[key] = value
        return value

    def _resolve(self, leaf: _Leaf, expressions) -> np.ndarray:
        """``expressions`` of ``leaf``'s placeholders with its inputs substituted,
        resolving only the inputs that appear (its direct feedthrough)."""
        substitution = {}
        for port in leaf.inputs_in(expressions):
            for placeholder, value in zip(leaf.placeholders[port],
                                          self.subsystem_input(leaf.system, port), strict=False):
                substitution[placeholder] = value
        if not substitution:
            return np.array(list(expressions), dtype=object)
        return np.array([e.Substitute(substitution) for e in expressions], dtype=object)

    def subsystem_input(self, system: System, port: int) -> np.ndarray:
        """The expressions arriving at input ``port`` of a subsystem at any depth."""
        port = int(port)
        parent = self._parent.get(id(system))
        if parent is not None:
            source = self._connections[id(parent)].get((system, InputPortIndex(port)))
            if source is not None:
                return self.subsystem_output(*source)
            if (id(system), port) in self._exported:
                return self.subsystem_input(*self._exported[(id(system), port)])
        raise InputError(f"input '{system.get_input_port(port).get_name()}' of "
                         f"{_describe(system)} is not connected")

    def output(self, name: str) -> np.ndarray:
        """The expressions of the diagram's exported output port ``name``."""
        port = self._diagram.GetOutputPort(name)
        return self.subsystem_output(*self._diagram.get_output_port_locator(port.get_index()))

    def evaluate_outputs(self, names, env: Mapping) -> dict[str, np.ndarray]:
        """The exported output ports ``names`` evaluated at ``env`` (a value for
        the time, every state variable and any other variable they use)."""
        names = tuple(names)
        stacked = self._stacked.get(names)
        if stacked is None:  # called between every chunk of a run: looked up once
            ports = [self.output(name) for name in names]
            stacked = self._stacked[names] = (np.concatenate(ports), [len(p) for p in ports])
        expressions, sizes = stacked
        flat = Evaluate(expressions, env).reshape(-1)
        out, start = {}, 0
        for name, size in zip(names, sizes):
            out[name] = flat[start:start + size]
            start += size
        return out

    def _derivatives(self, system: System) -> np.ndarray:
        leaf = self._leaf(system)
        return self._resolve(leaf, leaf.derivatives())

    def initial_state(self, diagram_context=None) -> np.ndarray:
        """The values of :attr:`state` in ``diagram_context``, a context of the
        original diagram (not of a diagram containing it); by default the
        subsystems' default states."""
        values = []
        for system in self._state_leaves:
            if diagram_context is None:
                values.append(self._leaf(system).default_state)
            else:
                values.append(self._leaf_context(system, diagram_context)
                              .get_continuous_state_vector().CopyToVector())
        return np.concatenate(values) if values else np.zeros(0)

    def _leaf_context(self, leaf: System, diagram_context):
        path = [leaf]
        while self._parent[id(path[-1])] is not self._diagram:
            path.append(self._parent[id(path[-1])])
        context = diagram_context
        parent = self._diagram
        for system in reversed(path):
            context = parent.GetSubsystemContext(system, context)
            parent = system
        return context
