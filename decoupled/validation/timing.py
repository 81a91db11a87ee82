"""The cost of one control evaluation, measured.

The paper claims the redesign removes the "computational burden" of
model-based control. :func:`evaluation_time` measures it: on a context of
the controller alone, with every input fixed, it changes the estimated
state (alternating between two nearby states, so that Drake's caches must
recompute everything downstream) and evaluates the control output, many
times, and reports the median wall time of one change + evaluation (the
smallest median of a few repeats, since other processes only ever add
time). The median of the change alone is reported too (``overhead``): it is
the same for every controller and is not part of the control law.

For per-joint control one control step evaluates every actuator's
controller; :func:`per_joint_evaluation_time` sums their medians.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from decoupled.errors import InputError

DEFAULT_SAMPLES = 2000
DEFAULT_REPEATS = 5


@dataclasses.dataclass(frozen=True)
class EvaluationTime:
    """Median wall times (s) of one evaluation; see the module docstring.

    Attributes:
        median: change of the estimated state + evaluation of the control.
        overhead: the change of the estimated state alone.
        samples: evaluations timed.
    """

    median: float
    overhead: float
    samples: int

    @property
    def net(self) -> float:
        """median − overhead (s), the control law itself."""
        return max(self.median - self.overhead, 0.0)

    def to_dict(self) -> dict:
        return {"median_us": self.median * 1e6, "overhead_us": self.overhead * 1e6,
                "net_us": self.net * 1e6, "samples": self.samples}


def evaluation_time(system, *, output, inputs: dict, vary: str,
                    perturbation: np.ndarray, samples: int = DEFAULT_SAMPLES,
                    repeats: int = DEFAULT_REPEATS) -> EvaluationTime:
    """Times ``system``'s output port ``output`` (a name).

    Args:
        inputs: a value for every input port, by name.
        vary: the input port to change between evaluations.
        perturbation: added to ``inputs[vary]`` on every other evaluation.
        samples: evaluations to time per repeat (after as many warm-up ones).
        repeats: repeats; the smallest median is kept.
    """
    if samples < 1 or repeats < 1:
        raise InputError(f"timing needs samples >= 1 and repeats >= 1, got {samples}, "
                         f"{repeats}")
    context = system.CreateDefaultContext()
    fixed = {name: system.GetInputPort(name).FixValue(context, np.asarray(value, dtype=float))
             for name, value in inputs.items()}
    port = system.GetOutputPort(output)
    vector = fixed[vary].GetMutableData().get_mutable_value()
    states = (np.asarray(inputs[vary], dtype=float),
              np.asarray(inputs[vary], dtype=float) + np.asarray(perturbation, dtype=float))
    clock = time.perf_counter_ns

    def run(evaluate: bool) -> np.ndarray:
        out = np.empty(samples)
        for k in range(2 * samples):
            start = clock()
            fixed[vary].GetMutableData()  # marks the input changed
            vector.SetFromVector(states[k & 1])
            if evaluate:
                port.Eval(context)
            stop = clock()
            if k >= samples:
                out[k - samples] = stop - start
        return out

    overhead = min(float(np.median(run(False))) for _ in range(repeats)) * 1e-9
    median = min(float(np.median(run(True))) for _ in range(repeats)) * 1e-9
    return EvaluationTime(median=median, overhead=overhead, samples=int(samples))


def per_joint_evaluation_time(controllers, joint_inputs, *,
                              samples: int = DEFAULT_SAMPLES) -> EvaluationTime:
    """The sum over actuators of each controller's :func:`evaluation_time`.

    ``joint_inputs[i]`` holds controller i's inputs by port name (those it
    has); its ``estimated_state`` is varied by 1e-3 rad, 1e-3 rad/s.
    """
    total, overhead = 0.0, 0.0
    for controller, inputs in zip(controllers, joint_inputs):
        used = {k: v for k, v in inputs.items() if controller.HasInputPort(k)}
        t = evaluation_time(controller, output="control", inputs=used, vary="estimated_state",
                            perturbation=np.full(2, 1e-3), samples=samples)
        total += t.median
        overhead += t.overhead
    return EvaluationTime(median=total, overhead=overhead, samples=int(samples))
