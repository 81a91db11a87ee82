"""The "native" engine: a joint loop's equations as machine code.

:class:`~decoupled.compiled.joint_loop.CompiledLoop` runs the loop's flat
equations through Drake's ``Simulator`` as a ``SymbolicVectorSystem``, whose
expression trees are interpreted at every derivative evaluation (2–3 µs).
:class:`NativeLoop` writes the same expressions as C (common subexpressions
computed once, every number a parameter, so that loops of one structure
share one library), compiles them with the system's C compiler once per
structure (cached on disk, see :func:`cache_dir`), and integrates them with
``native_integrator.c``: Drake's ``runge_kutta3``, ``runge_kutta5`` and
``explicit_euler`` with Drake's step-size control and step boundaries, so
that it takes the steps the compiled engine takes and gives its numbers
(the tests hold them to 1e-9). :class:`NativeSimulator` has the part of
``Simulator``'s interface that :func:`decoupled.stepping.advance` uses, so
the step budget, the minimum step and the divergence checks are the same.

Needs a C compiler: ``$CC``, else ``cc``; without one the engine is refused
with an :class:`~decoupled.errors.InputError` (nothing falls back silently).
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import pathlib
import re
import shutil
import subprocess
import tempfile

import numpy as np
from pydrake.symbolic import Expression, Variable, Variables

from decoupled.compiled.guards import bounded
from decoupled.compiled.joint_loop import RECORDED, flat_equations
from decoupled.errors import InputError
from decoupled.systems.metrics import peak_magnitude

SCHEMES = {"explicit_euler": 1, "runge_kutta2": 2, "runge_kutta3": 3, "runge_kutta5": 5}
"""The integrators the native engine has (Drake's names) and their codes."""

ERROR_CONTROLLED = ("runge_kutta3", "runge_kutta5")
"""Those of :data:`SCHEMES` with error control (the others: fixed steps only)."""


def unsupported(config) -> str | None:
    """Why the native engine cannot run a Drake ``SimulatorConfig``, or None."""
    scheme = config.integration_scheme
    if scheme not in SCHEMES:
        return (f"the native engine integrates with {', '.join(SCHEMES)}, not {scheme!r} "
                "(use the compiled engine)")
    if config.use_error_control and scheme not in ERROR_CONTROLLED:
        return f"{scheme} has no error control: run it with fixed steps"
    return None

FLAGS = ("-O2", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off", "-fno-math-errno")
"""``-ffp-contract=off``: no fused multiply-adds, which would round
differently from Drake's arithmetic; ``-fno-math-errno``: the math functions
are pure (no errno), so repeated calls are computed once."""

_INTEGRATOR = pathlib.Path(__file__).with_name("native_integrator.c")
_SETTINGS = ("T", "IDEAL", "STEPS", "EVALS", "MAX_STEP", "ACCURACY", "MIN_STEP", "SCHEME",
             "FIXED", "EVENT_PERIOD", "FAILED_STEP", "LOGGED")
_S = {name: i for i, name in enumerate(_SETTINGS)}
_LOG_FULL, _BELOW_MINIMUM = -1, -2

_FUNCTIONS = {name: name for name in ("pow", "exp", "log", "sqrt", "sin", "cos", "tan",
                                       "asin", "acos", "atan", "atan2", "sinh", "cosh",
                                       "tanh", "ceil", "floor")}
_FUNCTIONS.update({"abs": "fabs", "max": "drake_max", "min": "drake_min"})
_INNERMOST = re.compile(r"(?<![A-Za-z0-9_])([A-Za-z_][A-Za-z0-9_]*)?\(([^()]*)\)")
_NUMBER = re.compile(r"(?<![A-Za-z0-9_.\[])(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf|nan)"
                     r"(?![A-Za-z0-9_.])")
_PRELUDE = """#include <math.h>
/* std::max and std::min, which Drake's max and min are: unlike fmax and fmin
   they return the first argument when a comparison with NaN fails. */
static inline double drake_max(double a, double b) { return a < b ? b : a; }
static inline double drake_min(double a, double b) { return b < a ? b : a; }
"""


class _Translation:
    """Expressions as C statements, from Drake's printed form of them.

    ``Expression.to_string`` is exact: every number is printed to 17
    significant digits (it reads back as the same double), sums and products
    in the order ``Evaluate`` folds them, every compound term in parentheses
    or as ``f(...)``, and ``if (c) then a else b``, ``and``, ``or``, ``max``,
    ``min``, ``abs`` map one to one onto C. Innermost parentheses are
    replaced by temporaries, pass by pass, each distinct one computed once
    (``const double v3 = ...;``); numbers become parameters ``p[k]``, so the
    code depends on the loop's structure only and one library serves every
    parameter value. Unlike Drake's ``if_then_else``, both branches are
    computed (without side effects; the one not taken is unused).
    """

    def __init__(self):
        self.constants: list[float] = []
        self.lines: list[str] = []
        self._memo: dict[tuple, str] = {}

    def _constant(self, match) -> str:
        self.constants.append(float(match.group(0)))
        return f"p[{len(self.constants) - 1}]"

    def _c(self, text: str) -> str:
        if text.startswith("if "):
            text = text[3:].replace(" then ", " ? ").replace(" else ", " : ")
        text = text.replace(" and ", " && ").replace(" or ", " || ")
        return _NUMBER.sub(self._constant, text)

    def _innermost(self, match) -> str:
        name, inside = match.groups()
        key = (name, inside)
        temporary = self._memo.get(key)
        if temporary is None:
            if name is None:
                code = f"({self._c(inside)})"
            elif name in _FUNCTIONS:
                code = f"{_FUNCTIONS[name]}({self._c(inside)})"
            else:
                raise InputError(f"the native engine cannot compile the function {name!r} "
                                 "in the loop's equations")
            temporary = self._memo[key] = f"v{len(self._memo)}"
            self.lines.append(f"  const double {temporary} = {code};")
        return temporary

    def __call__(self, printed: str) -> str:
        """C for ``printed`` (temporaries appended to :attr:`lines`)."""
        while "(" in printed:
            printed, count = _INNERMOST.subn(self._innermost, printed)
            if count == 0:
                raise InputError("the native engine cannot read the loop's expression "
                                 f"{printed[:60]!r}")
        return self._c(printed.strip())

    def function(self, name: str, printed, target: str) -> str:
        """A C function ``name(p, t, x, target)`` that writes ``printed``."""
        self.lines, self._memo = [], {}
        values = [self(text) for text in printed]
        body = "\n".join(self.lines + [f"  {target}[{i}] = {v};" for i, v in enumerate(values)])
        return (f"static void {name}(const double* restrict p, double t, "
                f"const double* restrict x, double* restrict {target}) {{\n"
                f"  (void)p; (void)t; (void)x;\n{body}\n}}\n")


_IDENTIFIER = re.compile(r"(?<![A-Za-z0-9_.])[A-Za-z_][A-Za-z0-9_]*(?![A-Za-z0-9_(])")


def _printed(expressions, names: dict[str, str], allowed: Variables) -> list[str]:
    """Each expression printed, its variables' names replaced by ``names``.

    The expressions are printed as they are (not after substituting other
    variables, which would re-sort sums and products by the new variables'
    ids and so change the order of additions)."""
    out = []

    def variable(match):
        return names.get(match.group(0), match.group(0))

    for e in expressions:
        e = e if isinstance(e, Expression) else Expression(
            e if isinstance(e, Variable) else float(e))
        unknown = [v.get_name() for v in e.GetVariables() if not allowed.include(v)]
        if unknown:
            raise InputError(f"the native engine cannot compile the loop's equations: they "
                             f"use {', '.join(sorted(unknown))}, neither the time nor a state")
        out.append(_IDENTIFIER.sub(variable, e.to_string()))
    return out


def c_source(flat, signals) -> tuple[str, np.ndarray]:
    """(C source, parameter values) of ``flat``'s bounded dynamics and of
    ``signals`` (expressions logged at every step)."""
    variables = [flat.time, *flat.state]
    names = {flat.time.get_name(): "t"}
    names.update({v.get_name(): f"x[{i}]" for i, v in enumerate(flat.state)})
    if len(names) != len(variables) or not all(
            re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", v.get_name()) for v in variables):
        raise InputError("the native engine needs the time and the states named apart by "
                         "plain identifiers: " + ", ".join(v.get_name() for v in variables))
    allowed = Variables(variables)
    translate = _Translation()
    derivatives = translate.function(
        "derivatives", _printed([bounded(d) for d in flat.dynamics], names, allowed), "xdot")
    logged = translate.function("signals", _printed(signals, names, allowed), "y")
    source = (f"/* generated by decoupled.compiled.native */\n{_PRELUDE}"
              f"#define NX {len(flat.state)}\n#define NS {len(signals)}\n"
              f"{derivatives}{logged}")
    return source, np.array(translate.constants, dtype=float)


def cache_dir() -> pathlib.Path:
    """Where compiled loops are kept: ``$DECOUPLED_CACHE``, else
    ``$XDG_CACHE_HOME/decoupled`` (``~/.cache/decoupled``), subfolder native/."""
    root = os.environ.get("DECOUPLED_CACHE")
    if not root:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                               ".cache")
        root = os.path.join(xdg, "decoupled")
    return pathlib.Path(root) / "native"


def compiler() -> str:
    """The C compiler: ``$CC`` (its first word), else ``cc``; InputError if absent."""
    name = (os.environ.get("CC") or "cc").split()[0]
    path = shutil.which(name)
    if path is None:
        raise InputError(f"the native engine needs a C compiler: {name!r} was not found "
                         "(install gcc or set CC), or use the compiled engine")
    return path


_LIBRARIES: dict[str, ctypes.CDLL] = {}


def library(source: str) -> ctypes.CDLL:
    """``source`` with the integrator, compiled (once per machine) and loaded."""
    full = source + '\n#include "' + str(_INTEGRATOR) + '"\n'
    cc = compiler()
    key = hashlib.sha256("\0".join([full, _INTEGRATOR.read_text(), cc, *FLAGS])
                         .encode()).hexdigest()[:24]
    if key in _LIBRARIES:
        return _LIBRARIES[key]
    folder = cache_dir()
    shared = folder / f"loop_{key}.so"
    if not shared.exists():
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as work:
            c_file = pathlib.Path(work) / "loop.c"
            c_file.write_text(full)
            built = pathlib.Path(work) / "loop.so"
            done = subprocess.run([cc, *FLAGS, "-o", str(built), str(c_file), "-lm"],
                                  capture_output=True, text=True)
            if done.returncode != 0:
                raise InputError(f"the native engine could not compile a loop with {cc}: "
                                 + (done.stderr.strip().splitlines() or ["no message"])[-1])
            os.replace(built, shared)   # atomic: another process may be doing the same
    lib = ctypes.CDLL(str(shared))
    pointer = ctypes.POINTER(ctypes.c_double)
    lib.initialize.restype = ctypes.c_long
    lib.initialize.argtypes = [pointer] * 5
    lib.evaluate.restype = None
    lib.evaluate.argtypes = [pointer, ctypes.c_double, pointer, pointer, pointer]
    lib.advance_to.restype = ctypes.c_long
    lib.advance_to.argtypes = [pointer, pointer, pointer, ctypes.c_double, pointer, pointer,
                               ctypes.c_long]
    _LIBRARIES[key] = lib
    return lib


class _State:
    """What ``Simulator.get_context()`` gives :func:`decoupled.stepping.advance`."""

    def __init__(self, settings: np.ndarray, x: np.ndarray):
        self._settings, self._x = settings, x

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
        self._throws = True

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
        loosest = {"runge_kutta3": 1e-1, "runge_kutta5": 1e-3}.get(scheme, math.inf)
        accuracy = min(config.accuracy, loosest) if math.isfinite(config.accuracy) else (
            {"runge_kutta3": 1e-3}.get(scheme, 1e-5))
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
        pointer = ctypes.POINTER(ctypes.c_double)
        self._p = loop.parameters.ctypes.data_as(pointer)
        self._xp = self._x.ctypes.data_as(pointer)
        self._sp = s.ctypes.data_as(pointer)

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
        pointer = ctypes.POINTER(ctypes.c_double)
        self.loop.library.initialize(
            self._p, self._xp, self._sp, self._times.ctypes.data_as(pointer),
            self._log.ctypes.data_as(pointer))

    def AdvanceTo(self, boundary: float) -> None:
        pointer = ctypes.POINTER(ctypes.c_double)
        while True:
            done = self.loop.library.advance_to(
                self._p, self._xp, self._sp, boundary, self._times.ctypes.data_as(pointer),
                self._log.ctypes.data_as(pointer), len(self._times))
            if done == 0:
                return
            if done == _LOG_FULL:
                self._times = np.resize(self._times, 2 * len(self._times))
                self._log = np.concatenate([self._log, np.empty_like(self._log)])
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


class NativeLoop:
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

    def __init__(self, loop, *, record: bool = False):
        flat, profile, signals, self.recorded = flat_equations(
            loop, RECORDED if record else ("control",))
        source, self.parameters = c_source(flat, signals)
        self.library = library(source)
        self.flat, self.profile = flat, profile
        self.num_signals = len(signals)
        self.event_period = profile.switch_times[0]
        self.joint_loop = loop
        self.records_state = record

    def initial_state(self) -> np.ndarray:
        return self.flat.initial_state(None)

    def evaluate(self, time: float, state) -> tuple[np.ndarray, np.ndarray]:
        """(ẋ, the logged signals) at ``time`` (s) and ``state``, by the compiled code."""
        pointer = ctypes.POINTER(ctypes.c_double)
        x = np.ascontiguousarray(state, dtype=float)
        xdot, y = np.empty(len(self.flat.state)), np.empty(self.num_signals)
        self.library.evaluate(self.parameters.ctypes.data_as(pointer), time,
                              x.ctypes.data_as(pointer), xdot.ctypes.data_as(pointer),
                              y.ctypes.data_as(pointer))
        return xdot, y

    def values(self, context: _State, names) -> dict[str, np.ndarray]:
        env = dict(zip(self.flat.state, context.CopyToVector(), strict=True))
        env[self.flat.time] = context.get_time()
        return self.flat.evaluate_outputs(names, env)

    def max_torque(self, simulator: NativeSimulator) -> float:
        times, data = simulator.signals()
        return peak_magnitude(times, data[-1], self.profile.switch_times)


def compiler_available() -> bool:
    try:
        compiler()
    except InputError:
        return False
    return True


__all__ = [
    "ERROR_CONTROLLED",
    "SCHEMES",
    "NativeLoop",
    "NativeSimulator",
    "c_source",
    "cache_dir",
    "compiler",
    "compiler_available",
    "library",
    "unsupported",
]
