"""Integrate a batch of one-joint runs in one Drake simulation.

:func:`simulate_batch` is the batched counterpart of
:func:`decoupled.simulation.simulate`: the same loop, reference, friction and
metrics for N runs at once (:class:`~decoupled.sweep.batch.loop.BatchedJointLoop`,
one ``LeafSystem`` with vector ports, one entry per run),
integrated by Drake's ``Simulator`` with a *fixed* step in normalised time
τ = t / tf. A fixed step makes every run's numbers a function of its own
parameters and the step count alone — not of the batch it shares, whose
other runs an error-controlled step would otherwise depend on — and, with
``steps`` a power of two, the steps land exactly on τ = 1/2 (tf/2) and
τ = 1 (tf) for every run whatever its tf.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from decoupled import controllers
from decoupled.errors import InputError
from decoupled.stepping import final_error_limit
from decoupled.sweep.batch.loop import BatchedJointLoop
from decoupled.sweep.batch.plant import BatchedStribeck
from decoupled.systems.friction import StribeckParameters
from decoupled.trajectory import BangBangProfile

#: Drake's fixed-step scheme for batches (3 derivative evaluations per step).
DEFAULT_SCHEME = "runge_kutta3"

#: Explicit schemes a batch may use with a fixed step.
SCHEMES = ("runge_kutta2", "runge_kutta3", "runge_kutta5")


@dataclasses.dataclass(frozen=True)
class JointRun:
    """One run of the one-joint loop: :func:`decoupled.simulation.simulate`'s
    arguments (SI units)."""

    controller: object
    plant_inertia: float
    design_inertia: float
    profile: BangBangProfile = dataclasses.field(default_factory=BangBangProfile)
    friction: StribeckParameters | None = None


@dataclasses.dataclass(frozen=True)
class BatchResult:
    """Metrics of N runs (arrays of N; NaN where a run diverged).

    Attributes:
        ise: ∫e²dt (rad²·s).   joule: ∫τ²dt (N²·m²·s).   max_torque: max |τ| (N·m).
        final_error: θ − θd at tf (rad).
        diverged: True for a run whose metrics are non-finite, whose final
            error exceeds 10 × max(|θf − θ0|, 1 rad), or whose position or
            speed error exceeded its divergence bound on the way
            (:class:`decoupled.stepping.DivergenceBound`): simulate()'s rules.
        excursion: per run, the largest error over its bound (> 1: diverged).
        steps: fixed steps per run.   wall_time: the batch's simulation (s).
    """

    ise: np.ndarray
    joule: np.ndarray
    max_torque: np.ndarray
    final_error: np.ndarray
    diverged: np.ndarray
    steps: int
    wall_time: float
    excursion: np.ndarray | None = None

    def reason(self, i: int) -> str | None:
        """Why run i failed, in words, or None."""
        if not self.diverged[i]:
            return None
        beyond = ("" if self.excursion is None or not self.excursion[i] > 1 else
                  f"; an error reached {self.excursion[i]:.3g} times its bound (100 times "
                  "the reference's travel or peak speed)")
        return (f"diverged: final tracking error {self.final_error[i]:.3g} rad, ISE "
                f"{self.ise[i]:.3g} rad²·s, max torque {self.max_torque[i]:.3g} N·m{beyond}")


def check_steps(steps: int) -> int:
    """``steps`` if it is a power of two ≥ 4 (so that steps land on τ = 1/2)."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 4 \
            or steps & (steps - 1):
        raise InputError(f"steps per run must be a power of two >= 4, got {steps!r}")
    return int(steps)


def build_batch(runs: Sequence[JointRun]) -> BatchedJointLoop:
    """The batched loop of ``runs`` (one controller kind for all)."""
    if not runs:
        raise InputError("a batch needs at least one run")
    specs = {controllers.spec_of(r.controller).name for r in runs}
    if len(specs) != 1:
        raise InputError(f"a batch runs one controller, got {', '.join(sorted(specs))}")
    spec = controllers.spec(specs.pop())
    t_f = np.array([r.profile.t_f for r in runs])
    law = spec.batched([r.controller for r in runs], np.array([r.design_inertia for r in runs]))
    return BatchedJointLoop(
        law, plant_inertias=np.array([r.plant_inertia for r in runs]),
        theta_0=np.array([r.profile.theta_0 for r in runs]),
        theta_f=np.array([r.profile.theta_f for r in runs]), t_f=t_f,
        friction=BatchedStribeck.of(r.friction for r in runs))


def simulate_batch(runs: Sequence[JointRun], *, steps: int,
                   scheme: str = DEFAULT_SCHEME) -> BatchResult:
    """Runs every one of ``runs`` over its [0, tf] with ``steps`` fixed steps.

    Raises InputError for a bad batch (mixed controllers, a controller
    without a batched law, a step count that is not a power of two); a
    diverging run does not raise, it is marked in ``diverged``.
    """
    steps = check_steps(steps)
    if scheme not in SCHEMES:
        raise InputError(f"batch integrator must be one of {', '.join(SCHEMES)}, got "
                         f"{scheme!r}")
    loop = build_batch(runs)
    simulator = Simulator(loop)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, max_step_size=1.0 / steps,
                                         use_error_control=False), simulator)
    context = simulator.get_mutable_context()
    start = time.perf_counter()
    with np.errstate(all="ignore"):  # a diverging run turns non-finite in its own entries
        simulator.Initialize()
        simulator.AdvanceTo(1.0)
        ise, joule, max_torque = loop.metrics(context)
    wall_time = time.perf_counter() - start
    taken = simulator.get_integrator().get_num_steps_taken()
    if taken != steps:
        raise AssertionError(f"the batch took {taken} steps, not {steps}")

    final_error = loop.final_error(context)
    limit = final_error_limit([r.profile.theta_f - r.profile.theta_0 for r in runs])
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(ise) & np.isfinite(joule) & np.isfinite(max_torque) \
            & np.isfinite(final_error)
        excursion = loop.excursion(context)
        diverged = ~finite | (np.abs(np.where(finite, final_error, 0.0)) > limit) \
            | ~(excursion <= 1.0)
    for array in (ise, joule, max_torque, final_error):
        array[~finite] = np.nan
    return BatchResult(ise=ise, joule=joule, max_torque=max_torque, final_error=final_error,
                       diverged=diverged, steps=steps, wall_time=wall_time,
                       excursion=excursion)


def steps_for(time_step: float, t_f: float) -> int:
    """The smallest power of two whose steps over ``t_f`` (s) are at most
    ``time_step`` (s) long."""
    return max(4, 1 << math.ceil(math.log2(t_f / time_step)))
