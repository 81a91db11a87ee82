"""The "native" engine: a joint loop's equations as machine code.

:class:`~decoupled.compiled.joint_loop.CompiledLoop` runs the loop's flat
equations through Drake's ``Simulator`` as a ``SymbolicVectorSystem``, whose
expression trees are interpreted at every derivative evaluation (2–3 µs).
:class:`NativeLoop` writes the same expressions as C (common subexpressions
computed once, every number a parameter, so that loops of one structure
share one library), compiles them with the system's C compiler once per
structure (:mod:`decoupled.compiled.c_build`), and integrates them with
``native_integrator.c``: Drake's ``runge_kutta3`` and ``runge_kutta5`` (error
control), ``runge_kutta2`` and ``explicit_euler`` (fixed steps) with Drake's
step-size control and step boundaries, so
that it takes the steps the compiled engine takes and gives its numbers
(the tests hold them to 1e-9). :class:`NativeSimulator` has the part of
``Simulator``'s interface that :func:`decoupled.stepping.advance` uses, so
the step budget, the minimum step and the divergence checks are the same.

:class:`~decoupled.compiled.native_arm.NativeArmLoop` does the same for an
arm's loop, its ``MultibodyPlant`` included, on the same simulator.

Needs a C compiler: ``$CC``, else ``cc``; without one, or where a loop
cannot be built, ``engine="native"`` is refused with an
:class:`~decoupled.errors.InputError` and ``"auto"`` runs the compiled engine
(with a warning in the second case).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from decoupled.compiled.c_build import library
from decoupled.compiled.c_code import c_source
from decoupled.compiled.joint_loop import RECORDED, flat_equations
from decoupled.errors import InputError
from decoupled.systems.metrics import peak_magnitude

SCHEMES = {"explicit_euler": 1, "runge_kutta2": 2, "runge_kutta3": 3, "runge_kutta5": 5}
"""The integrators the native engine has (Drake's names) and their codes."""

ERROR_CONTROLLED = ("runge_kutta3", "runge_kutta5")
"""Those of :data:`SCHEMES` with error control (the others: fixed steps only)."""


def unsupported(config) -> str | None:
    """Why the native engine cannot run a Drake ``SimulatorConfig``, or None."""
    if config.start_time != 0 or config.target_realtime_rate != 0:
        return ("the native engine starts at t = 0 and runs as fast as it can (use the "
                "compiled engine for start_time or target_realtime_rate)")
    scheme = config.integration_scheme
    if scheme not in SCHEMES:
        return (f"the native engine integrates with {', '.join(SCHEMES)}, not {scheme!r} "
                "(use the compiled engine)")
    if config.use_error_control and scheme not in ERROR_CONTROLLED:
        return f"{scheme} has no error control: run it with fixed steps"
    return None


_SETTINGS = ("T", "IDEAL", "STEPS", "EVALS", "MAX_STEP", "ACCURACY", "MIN_STEP", "SCHEME",
             "FIXED", "EVENT_PERIOD", "FAILED_STEP", "LOGGED", "K1_VALID")
_S = {name: i for i, name in enumerate(_SETTINGS)}
_LOG_FULL, _BELOW_MINIMUM, _PAUSED = -1, -2, -3


class _State:
    """What ``Simulator.get_context()`` gives :func:`decoupled.stepping.advance`."""

    def __init__(self, settings: np.ndarray, x: np.ndarray):
        self._settings, self._x = settings, x
        self.state_pointer = x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def get_time(self) -> float:
        return float(self._settings[_S["T"]])

    def get_continuous_state_vector(self):
        return self

    def CopyToVector(self) -> np.ndarray:
        return self._x.copy()


class _Integrator:
    """What ``Simulator.get_integrator()`` gives :func:`decoupled.stepping.advance`."""

    def __init__(self, settings: np.ndarray):
        self._s = settings

    def get_maximum_step_size(self) -> float:
        return float(self._s[_S["MAX_STEP"]])

    def get_fixed_step_mode(self) -> bool:
        return bool(self._s[_S["FIXED"]])

    def set_requested_minimum_step_size(self, step: float) -> None:
        self._s[_S["MIN_STEP"]] = step

    def get_requested_minimum_step_size(self) -> float:
        return float(self._s[_S["MIN_STEP"]])

    def set_throw_on_minimum_step_size_violation(self, throws: bool) -> None:
        if not throws:
            raise InputError("the native engine always stops below the minimum step")

    def get_num_steps_taken(self) -> int:
        return int(self._s[_S["STEPS"]])

    def get_num_derivative_evaluations(self) -> int:
        return int(self._s[_S["EVALS"]])


class NativeSimulator:
    """A :class:`NativeLoop` advanced by its compiled integrator, with the
    ``Simulator`` methods that :func:`decoupled.stepping.advance` calls.

    Args:
        loop: the NativeLoop.
        config: a Drake ``SimulatorConfig``: ``integration_scheme`` one of
            :data:`SCHEMES`, ``accuracy``, ``max_step_size`` (s),
            ``use_error_control`` (explicit Euler: fixed steps only).
        x0: the initial state (default: the loop's).

    Raises:
        InputError: for an integrator the engine does not have.
    """

    def __init__(self, loop: NativeLoop, config, x0=None):
        scheme = config.integration_scheme
        reason = unsupported(config)
        if reason:
            raise InputError(reason)
        fixed = not config.use_error_control
        if not (math.isfinite(config.max_step_size) and config.max_step_size > 0):
            raise InputError(f"maximum step must be positive, got {config.max_step_size} s")
        # Drake's working accuracy: NaN gives the scheme's default, anything looser than
        # the scheme's loosest gives the loosest.
        loosest = {"runge_kutta3": 1e-1, "runge_kutta5": 1e-3}.get(scheme, math.inf)
        accuracy = ({"runge_kutta3": 1e-3}.get(scheme, 1e-5) if math.isnan(config.accuracy)
                    else min(config.accuracy, loosest))
        if not fixed and not accuracy > 0:
            raise InputError(f"accuracy must be positive, got {config.accuracy}")
        self.loop = loop
        s = np.zeros(len(_SETTINGS))
        s[_S["IDEAL"]] = math.nan
        s[_S["MAX_STEP"]] = config.max_step_size
        s[_S["ACCURACY"]] = accuracy
        s[_S["SCHEME"]] = SCHEMES[scheme]
        s[_S["FIXED"]] = float(fixed)
        s[_S["EVENT_PERIOD"]] = loop.event_period
        self._s = s
        self._x = np.array(loop.initial_state() if x0 is None else x0, dtype=float)
        self._x0 = self._x.copy()
        self._context = _State(s, self._x)
        self._integrator = _Integrator(s)
        self._times = np.empty(1024)
        self._log = np.empty((1024, loop.num_signals))
        self._log_pointers()
        pointer = ctypes.POINTER(ctypes.c_double)
        self._p = loop.parameters_pointer
        self._k1 = np.zeros(len(self._x))   # ẋ at the last logged sample
        self._xp = self._x.ctypes.data_as(pointer)
        self._sp = s.ctypes.data_as(pointer)
        self._k1p = self._k1.ctypes.data_as(pointer)

    def _log_pointers(self) -> None:
        pointer = ctypes.POINTER(ctypes.c_double)
        self._times_p = self._times.ctypes.data_as(pointer)
        self._log_p = self._log.ctypes.data_as(pointer)

    def get_context(self) -> _State:
        return self._context

    get_mutable_context = get_context

    def get_integrator(self) -> _Integrator:
        return self._integrator

    get_mutable_integrator = get_integrator

    def Initialize(self) -> None:
        self._x[:] = self._x0
        for name in ("T", "STEPS", "EVALS"):
            self._s[_S[name]] = 0.0
        self.loop.library.initialize(self._p, self._xp, self._sp, self._k1p, self._times_p,
                                     self._log_p)

    def AdvanceTo(self, boundary: float) -> None:
        while True:
            done = self.loop.library.advance_to(self._p, self._xp, self._sp, self._k1p, boundary,
                                                self._times_p, self._log_p, len(self._times))
            if done == 0:
                return
            if done == _PAUSED:   # back in Python now and then: Ctrl-C is heard
                continue
            if done == _LOG_FULL:
                self._times = np.resize(self._times, 2 * len(self._times))
                self._log = np.concatenate([self._log, np.empty_like(self._log)])
                self._log_pointers()
                continue
            if done == _BELOW_MINIMUM:
                raise RuntimeError(
                    f"Error control wants to select step smaller than minimum allowed "
                    f"({self._integrator.get_requested_minimum_step_size():g} s): "
                    f"{self._s[_S['FAILED_STEP']]:.3g} s")
            raise RuntimeError(f"the native integrator failed (code {done})")

    def signals(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (s), logged signals (signals × steps)) so far."""
        n = int(self._s[_S["LOGGED"]])
        return self._times[:n], self._log[:n].T


class NativeEquations:
    """What a loop compiled by the native engine holds: its C library with the
    (read-only) parameters, the output ports of :attr:`REPORTED` compiled in
    one buffer, and the number of signals logged at every step; the
    attributes a :class:`NativeSimulator` reads, besides ``event_period``
    and ``initial_state()``."""

    REPORTED: tuple[str, ...] = ()

    def _compile(self, source: str, parameters: np.ndarray, reported, num_signals: int):
        """Loads ``source`` (:func:`decoupled.compiled.c_build.library`) with
        ``parameters``; ``reported``: the expressions of each port of
        :attr:`REPORTED`, in the order ``source`` stacks them."""
        self._slices, start = {}, 0
        for name, expressions in zip(self.REPORTED, reported, strict=True):
            self._slices[name] = slice(start, start + len(expressions))
            start += len(expressions)
        self._reported_size = start
        self.library = library(source)
        self.parameters = parameters
        self.parameters.setflags(write=False)   # shared by every run of this loop
        self.parameters_pointer = self.parameters.ctypes.data_as(
            ctypes.POINTER(ctypes.c_double))
        self.num_signals = num_signals

    def evaluate(self, time: float, state) -> tuple[np.ndarray, np.ndarray]:
        """(ẋ, the logged signals) at ``time`` (s) and ``state``, by the compiled code."""
        pointer = ctypes.POINTER(ctypes.c_double)
        x = np.ascontiguousarray(state, dtype=float)
        xdot, y = np.empty(len(x)), np.empty(self.num_signals)
        self.library.evaluate(self.parameters_pointer, time,
                              x.ctypes.data_as(pointer), xdot.ctypes.data_as(pointer),
                              y.ctypes.data_as(pointer))
        return xdot, y

    def _reported(self, context: _State, names) -> dict[str, np.ndarray]:
        """Ports ``names`` of :attr:`REPORTED` at the time and state of ``context``."""
        # A buffer per call: one loop may serve several threads (ctypes releases the GIL).
        out = np.empty(self._reported_size)
        self.library.outputs(self.parameters_pointer, context.get_time(),
                             context.state_pointer,
                             out.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        return {name: out[self._slices[name]] for name in names}


class NativeLoop(NativeEquations):
    """The equations of a JointLoop as compiled C, with what it logs.

    The same interface as :class:`~decoupled.compiled.joint_loop.CompiledLoop`
    where the engines use it (:meth:`values`, :meth:`max_torque`), on a
    :class:`NativeSimulator`'s context.

    Args:
        loop: a JointLoop.
        record: log [θ, θ̇, θd, θ̇d, τ] at every step instead of [τ].

    Raises:
        InputError: if the loop cannot be flattened or compiled, or there is
            no C compiler.
    """

    REPORTED = ("state", "desired_state", "ise", "joule", "tracking_error")
    """The output ports compiled for :meth:`values` (the divergence checks
    between chunks and the final metrics); others are evaluated by Drake."""

    def __init__(self, loop, *, record: bool = False):
        flat, profile, signals, self.recorded = flat_equations(
            loop, RECORDED if record else ("control",))
        reported = [flat.output(name) for name in self.REPORTED]
        source, parameters = c_source(flat, signals, np.concatenate(reported))
        self._compile(source, parameters, reported, len(signals))
        self.flat, self.profile = flat, profile
        self.event_period = profile.switch_times[0]
        self.joint_loop = loop

    def initial_state(self) -> np.ndarray:
        return self.flat.initial_state(None)

    def values(self, context: _State, names) -> dict[str, np.ndarray]:
        """The loop's output ports ``names`` at the time and state of ``context``."""
        if all(name in self._slices for name in names):
            return self._reported(context, names)
        env = dict(zip(self.flat.state, context.CopyToVector(), strict=True))
        env[self.flat.time] = context.get_time()
        return self.flat.evaluate_outputs(names, env)

    def max_torque(self, simulator: NativeSimulator) -> float:
        times, data = simulator.signals()
        return peak_magnitude(times, data[-1], self.profile.switch_times)


__all__ = ["ERROR_CONTROLLED", "SCHEMES", "NativeEquations", "NativeLoop", "NativeSimulator",
           "unsupported"]
