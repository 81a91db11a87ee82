"""The integrator each controller runs with by default, chosen by measurement.

``benchmarks/convergence.py`` runs every controller's loops (the paper's rows
on both arms, with and without friction, other parameters, the 2R arm's
second actuator, and the sweep runs where earlier defaults missed: MRAC near
its design with friction, whose ISE is a thousand times smaller, and a slow
PID motion with friction) under Drake's error-controlled integrators (explicit
Runge–Kutta at accuracies 1e-4 … 1e-8, implicit radau3 and implicit Euler at
1e-3 … 1e-6) and measures ISE, Joule and max torque against the independent
scipy reference (``tests/reference.py``). :data:`DEFAULTS` holds, per
controller, the setting with the least CPU time whose every error is within
the study's target (5e-4: half the 1e-3 at which the speed benchmark
compares with scipy, a twentieth of the reproduction's tightest tolerance);
``benchmarks/convergence.md`` has the tables and a test checks this table
against the committed study. A controller the study has not seen runs with
:data:`FALLBACK`. The implicit integrators are never chosen: with the
finite-difference Jacobians pydrake offers they fail on at least one loop at
22 of their 40 settings, mostly loops with friction (the step shrinks below
the minimum at the stick–slip transitions, or the run overruns its budget),
radau3 can stay inside one step for good, and where they finish every loop
none is within the target (the best, 2.9e-3) and their errors do not fall
steadily with the accuracy.

Why not one setting for all: the loops differ. Drake's error control weighs
the states in absolute terms, while the torques are gains times the small
tracking error, so the accuracy a metric needs depends on the controller's
gains; and fifth-order Runge–Kutta, best on the smooth loops, is worst on
the twisting law, which is not Lipschitz at zero error.
"""

from __future__ import annotations

import dataclasses
import math

from pydrake.systems.analysis import SimulatorConfig

from decoupled.errors import InputError

MAX_STEP = 1e-2
"""The largest step (s) of every default setting."""


@dataclasses.dataclass(frozen=True)
class Integration:
    """An error-controlled Drake integrator at an accuracy."""

    scheme: str
    accuracy: float

    def config(self, max_step_size: float = MAX_STEP) -> SimulatorConfig:
        if not (math.isfinite(max_step_size) and max_step_size > 0):
            raise InputError(f"maximum step must be positive, got {max_step_size} s")
        return SimulatorConfig(integration_scheme=self.scheme, accuracy=self.accuracy,
                               max_step_size=max_step_size, use_error_control=True)


#: Per controller name, the study's choice (benchmarks/convergence.md).
DEFAULTS: dict[str, Integration] = {
    "lead": Integration("runge_kutta3", 1e-5),
    "lqr": Integration("runge_kutta5", 3e-6),
    "mrac": Integration("runge_kutta5", 3e-7),
    "twisting": Integration("runge_kutta3", 3e-7),
    # The PID's integral state drives the torque through ki = I ω³ (~1e7 N·m/(rad·s)
    # on the paper's joints): absolute error control needs 1e-8 on it.
    "pid": Integration("runge_kutta5", 1e-8),
}

FALLBACK = Integration("runge_kutta3", 1e-6)
"""For a controller outside the study: RK3 at 1e-6, the former default."""


def default_integration(controller: str) -> Integration:
    """The default integrator of controller ``controller`` (a registry name)."""
    return DEFAULTS.get(controller, FALLBACK)


def default_config(controller: str) -> SimulatorConfig:
    """:func:`default_integration` as a Drake ``SimulatorConfig`` (10 ms maximum step)."""
    return default_integration(controller).config()
