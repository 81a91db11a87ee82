"""Advancing a ``Simulator`` with runaway protection and no per-step Python call.

A diverging or nearly unstable loop shows in one of three ways, each caught
without a Python callback on every step (which would cost more than a step
of a compiled loop):

* error control asks for a step below :data:`MINIMUM_STEP` (non-finite
  derivatives do this too): Drake throws, and :func:`advance` reports it;
* the run needs more steps than its budget, or more wall time: the simulator
  advances in chunks of simulated time — the first one :data:`FIRST_CHUNK_STEPS`
  of the smallest allowed steps long, each next one at most :data:`GROWTH`
  times longer and sized at the step rate measured so far to take at most
  :data:`CHUNK_STEPS` steps and a quarter of the remaining budget — and the
  step count, the wall time, the projected step count and the state (all
  finite) are checked between chunks, so a hopeless run (e.g. a duration of
  10⁶ s) stops within about a second, saying how many steps it would need,
  and Ctrl-C is heard. Chunk boundaries depend on step counts only, never on
  the clock, so the numbers are the same on a busy machine. A fixed-step run
  knows its step count in advance and is checked before it starts, then
  advanced in chunks of whole steps;
* the caller's bound on the state, checked between the same chunks (for a
  joint or an arm's actuators, :class:`DivergenceBound`: errors far beyond
  the reference's travel or speed), and its final check of the metrics.

What this cannot bound is a step rate that explodes a thousandfold inside one
chunk while the state stays inside the bound at the chunk's start (a loop
diverging so slowly is caught at the next check, but that chunk may be long).
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from decoupled.errors import SimulationError

DEFAULT_MAX_STEPS = 2_000_000
"""Step budget of one run (about a minute of a loop with Python systems); a
loop that needs more is reported as an error, not waited for."""

MINIMUM_STEP = 1e-10
"""Smallest step (s) error control may ask for before the run is declared
stiff beyond reason or diverging (the paper's loops never go below 1e-7 s)."""

CHUNK_STEPS = 20_000
"""Steps a chunk may take at the rate measured so far (a few tenths of a
second of a compiled loop), so that the budgets and Ctrl-C are looked at
often; chunks are sized from step counts only, so a run's steps (and its
numbers) do not depend on the machine's speed."""

FIRST_CHUNK_STEPS = 10_000
"""The first chunk is this many of the smallest steps error control may take
(:data:`MINIMUM_STEP`) long, or 1/64 of the run if that is shorter: however
stiff the loop, it ends after about this many steps."""

GROWTH = 4.0
"""A chunk is at most this many times as long (in simulated time) as the one
before."""

BUDGET_PER_CHUNK = 0.25
"""The share of the remaining step budget a chunk may use at the measured rate."""

DEFAULT_MAX_WALL_TIME = 30.0
"""Wall-time budget of one run (s): a run that needs longer is stopped and
reported (raise it with ``max_wall_time`` / ``--max-wall-time``)."""

DIVERGED = 100.0
"""A joint whose position or speed error exceeds this multiple of its
reference's travel or peak speed has diverged (:class:`DivergenceBound`)."""

PROJECT_AFTER = 1000
"""Steps after which the step rate is trusted for a projection (before, the
short first chunks cut the steps)."""

HOPELESS = 20.0
"""A run whose projected step count (at its mean step rate so far) exceeds
this multiple of the budget is stopped at once rather than when it reaches
the budget: so far from it that an uneven step rate cannot explain it."""


def _fixed_steps(integrator, start: float, end: float) -> int:
    step = integrator.get_maximum_step_size()
    return math.ceil((end - start) / step - 1e-9)


class _Stop(Exception):
    """A reason to stop that is not a failure inside Drake (budget, state)."""


def _check_state(context, what: str) -> None:
    state = context.get_continuous_state_vector().CopyToVector()
    if not np.all(np.isfinite(state)):
        raise _Stop(f"{what} diverged: the state is not finite at t = "
                    f"{context.get_time():.6g} s")


PROGRESS_AFTER = 2.0
"""Wall time (s) after which a run reports its progress, if a reporter is set."""

_progress = None


def report_progress(callback) -> None:
    """Sets (or, with None, clears) ``callback(what, t, duration, steps, elapsed)``,
    called between chunks of any run that has taken more than
    :data:`PROGRESS_AFTER` seconds (the command line sets one on a terminal)."""
    global _progress
    _progress = callback


def check_budgets(max_steps, max_wall_time) -> tuple[int, float]:
    """The budgets as (int, float), or InputError naming the flag."""
    from decoupled.errors import InputError

    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) \
            or max_steps < 1:
        raise InputError(f"the step budget (--max-steps) must be an integer >= 1, got "
                         f"{max_steps!r}")
    try:
        max_wall_time = float(max_wall_time)
    except (TypeError, ValueError):
        raise InputError("the wall-time budget (--max-wall-time) must be a number of "
                         f"seconds, got {max_wall_time!r}") from None
    if not (max_wall_time > 0):  # inf is allowed: no wall-time budget
        raise InputError(f"the wall-time budget (--max-wall-time) must be positive, got "
                         f"{max_wall_time:g} s")
    return int(max_steps), max_wall_time


FINAL_DIVERGED = 10.0
"""A run whose final tracking error exceeds this multiple of its travel (at
least 1 rad) has diverged (:func:`final_error_limit`)."""


def final_error_limit(travel) -> np.ndarray | float:
    """The final tracking error (rad) beyond which a motion of ``travel`` (rad,
    elementwise) has diverged: :data:`FINAL_DIVERGED` times it, at least 1 rad."""
    return FINAL_DIVERGED * np.maximum(np.abs(travel), 1.0)


def divergence_limits(travel, t_f) -> tuple[np.ndarray, np.ndarray]:
    """(position error limit (rad), speed error limit (rad/s)) of bang-bang
    motions of ``travel`` (rad) in ``t_f`` (s), elementwise: :data:`DIVERGED`
    times the travel (at least 1 rad) and the peak speed 2·travel/tf (at
    least 1 rad/s)."""
    span = np.abs(np.asarray(travel, dtype=float))
    return (DIVERGED * np.maximum(span, 1.0),
            DIVERGED * np.maximum(2.0 * span / np.asarray(t_f, dtype=float), 1.0))


class DivergenceBound:
    """The bound past which tracking is obviously divergent, derived from the
    reference of each joint (or actuator): a position error of
    :data:`DIVERGED` times its travel (at least 1 rad), or a speed error of
    :data:`DIVERGED` times its peak speed (at least 1 rad/s). ``errors(context)``
    gives the position errors (rad) and speed errors (rad/s), one per profile
    in ``profiles`` (or for one ``BangBangProfile``); called with a context,
    the bound returns None or the reason.
    """

    def __init__(self, profiles, errors):
        profiles = list(profiles) if isinstance(profiles, (list, tuple)) else [profiles]
        self.position, self.speed = divergence_limits(
            [p.theta_f - p.theta_0 for p in profiles], [p.t_f for p in profiles])
        self._errors = errors
        self._many = len(profiles) > 1

    def __call__(self, context) -> str | None:
        positions, speeds = (np.atleast_1d(np.asarray(e, dtype=float))
                             for e in self._errors(context))
        for kind, errors, bounds, unit, scale in (
                ("tracking", positions, self.position, "rad", "travel"),
                ("speed", speeds, self.speed, "rad/s", "peak speed")):
            beyond = np.nonzero(np.abs(errors) > bounds)[0]
            if beyond.size:
                i = beyond[0]
                which = f" of actuator {i + 1}" if self._many else ""
                return (f"{kind} error{which} {errors[i]:.3g} {unit}, beyond {DIVERGED:g} "
                        f"times its reference's {scale} ({bounds[i]:.3g} {unit})")
        return None


def advance(simulator: Simulator, duration: float, *, max_steps: int = DEFAULT_MAX_STEPS,
            max_wall_time: float = DEFAULT_MAX_WALL_TIME,
            what: str = "simulation", check=None) -> float:
    """Initializes ``simulator`` and advances it to ``duration`` (s); returns the wall time.

    ``check(context)``, if given, is called between chunks (and at the end)
    and returns None or the reason the run has diverged (e.g.
    :class:`DivergenceBound`), which stops it.

    Raises SimulationError, naming ``what``, if the integrator fails (a step
    below :data:`MINIMUM_STEP`, or a system raising on non-finite values),
    the state stops being finite, or the run needs more than ``max_steps``
    steps or ``max_wall_time`` seconds (see the module docstring for how
    that is checked).
    """
    max_steps, max_wall_time = check_budgets(max_steps, max_wall_time)
    integrator = simulator.get_mutable_integrator()
    check_duration(duration, integrator.get_maximum_step_size(), max_steps, what)
    context = simulator.get_context()
    fixed = integrator.get_fixed_step_mode()
    if not fixed:
        integrator.set_requested_minimum_step_size(min(MINIMUM_STEP, 1e-6 * duration))
        integrator.set_throw_on_minimum_step_size_violation(True)
    start = time.perf_counter()
    try:
        simulator.Initialize()
        budget = _Budget(max_steps, max_wall_time, what, start, check)
        if fixed:
            _advance_fixed(simulator, duration, budget)
        else:
            _advance_in_chunks(simulator, duration, budget)
        budget.check_state(context)
    except _Stop as e:
        raise SimulationError(str(e)) from None
    except (RuntimeError, OverflowError, ValueError, ZeroDivisionError) as e:
        raise SimulationError(
            f"{what} failed at t = {context.get_time():.6g} s (the loop probably "
            f"diverged): {e}") from None
    finally:
        if _progress is not None and hasattr(_progress, "done"):
            _progress.done()  # the run's progress line, if shown, goes
    return time.perf_counter() - start


def check_duration(duration: float, largest_step: float, max_steps: int, what: str) -> None:
    """SimulationError if a run of ``duration`` (s) cannot fit the step budget
    even at the largest step size (s): it needs at least duration / step steps."""
    if math.isfinite(largest_step) and largest_step > 0:
        least = duration / largest_step
        if least > max_steps:
            count = f"at least {least:.3g}" if math.isfinite(least) else "more than 1e308"
            raise SimulationError(
                f"{what} of {duration:g} s needs {count} steps of at most "
                f"{largest_step:g} s, more than the step budget of {max_steps} "
                "(--max-steps); shorten the run or raise the budget")


class _Budget:
    """The step and wall-time budgets of one run, and their messages."""

    def __init__(self, max_steps: int, max_wall_time: float, what: str, start: float,
                 check=None):
        self.max_steps, self.max_wall_time, self.what, self.start = (
            max_steps, max_wall_time, what, start)
        self._check = check

    def check_state(self, context) -> None:
        """The state finite, and within the caller's bound if it gave one."""
        _check_state(context, self.what)
        if self._check is not None:
            reason = self._check(context)
            if reason:
                raise _Stop(f"{self.what} diverged at t = {context.get_time():.6g} s: "
                            f"{reason}")

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def check(self, steps: int, now: float, duration: float, projected: float) -> None:
        if _progress is not None and self.elapsed() > PROGRESS_AFTER:
            _progress(self.what, now, duration, steps, self.elapsed())
        if steps > self.max_steps:
            raise _Stop(
                f"{self.what} gave up after {steps} integrator steps (budget "
                f"{self.max_steps}, --max-steps) at t = {now:.4g} s of {duration:g} s "
                f"({self.elapsed():.1f} s of wall time): the loop is too stiff or nearly "
                "unstable for these parameters")
        if projected > HOPELESS * self.max_steps:
            raise _Stop(
                f"{self.what} would need about {projected:.3g} integrator steps to reach "
                f"{duration:g} s (it took {steps} for the first {now:.4g} s), more than the "
                f"step budget of {self.max_steps} (--max-steps); shorten the run or raise "
                "the budget")
        if self.elapsed() > self.max_wall_time:
            raise _Stop(
                f"{self.what} stopped after {self.elapsed():.1f} s of wall time (budget "
                f"{self.max_wall_time:g} s, --max-wall-time) at t = {now:.4g} s of "
                f"{duration:g} s ({steps} steps): the loop is too stiff for these parameters "
                "or the run too long")

    def chunk(self, *, steps: int, step_rate: float, previous: float) -> float:
        """The next chunk's length (s of simulated time), from step counts only."""
        allowed = min(CHUNK_STEPS, BUDGET_PER_CHUNK * (self.max_steps - steps))
        return min(GROWTH * previous, max(allowed, 1.0) / max(step_rate, 1e-300))


def _advance_fixed(simulator, duration, budget: _Budget):
    integrator = simulator.get_integrator()
    context = simulator.get_context()
    step = integrator.get_maximum_step_size()
    t0 = context.get_time()
    needed = math.ceil((duration - t0) / step - 1e-9)
    if needed > budget.max_steps:
        raise _Stop(f"{budget.what} needs {needed} fixed steps of {step:g} s to reach "
                    f"{duration:g} s, more than the step budget of {budget.max_steps} "
                    "(--max-steps)")
    # Chunks of CHUNK_STEPS whole steps (one AdvanceTo when the run is shorter).
    done = 0
    while True:
        done = min(needed, done + CHUNK_STEPS)
        simulator.AdvanceTo(duration if done == needed else t0 + done * step)
        budget.check_state(context)
        if done == needed:
            return
        budget.check(integrator.get_num_steps_taken(), context.get_time(), duration, 0.0)


def _advance_in_chunks(simulator, duration, budget: _Budget):
    integrator = simulator.get_integrator()
    context = simulator.get_context()
    t0 = last_time = context.get_time()
    last_steps = integrator.get_num_steps_taken()
    smallest = integrator.get_requested_minimum_step_size()
    length = min((duration - t0) / 64, FIRST_CHUNK_STEPS * max(smallest, 1e-300))
    target = t0 + length
    while True:
        simulator.AdvanceTo(target)
        now, steps = context.get_time(), integrator.get_num_steps_taken()
        budget.check_state(context)
        if now >= duration:  # done: the budgets only stop runs that are not
            return
        mean_rate = steps / (now - t0)
        # Projected only once steps, not the chunks' ends, set the step size.
        projected = steps + mean_rate * (duration - now) if steps >= PROJECT_AFTER else 0.0
        budget.check(steps, now, duration, projected)
        # Steps per simulated second: the larger of the last chunk's and the mean.
        rate = max((steps - last_steps) / (now - last_time), mean_rate)
        length = budget.chunk(steps=steps, step_rate=rate, previous=now - last_time)
        target = min(duration, now + length)
        last_time, last_steps = now, steps
