"""Runs of the one-joint loop: batched with per-run step refinement, or one
``simulate`` each.

**Batched**: each controller's runs are integrated
together (:func:`~decoupled.sweep.batch.engine.simulate_batch`) with a fixed
number of steps S per run, then again with 2S; a run whose ISE, Joule
effect and maximum torque all change by less than the tolerance is done
(with the finer result), the others go on to 4S, and so on up to the step
budget. A run's numbers therefore depend on its own parameters alone, never
on the batch it shares, and each carries its own error estimate
(``step_error``, the relative change of the last doubling). A run that
diverges at two successive step counts is reported as diverged; one that
has not converged within the budget, as ``unconverged`` with its finest
numbers.

**simulate**: :func:`decoupled.simulation.simulate` per run (error-controlled
RK3), the toolkit's reference: 7–19 ms of CPU a run on the native engine,
whatever the law, where a batch costs its steps (many for the twisting and
PID laws) whatever its size. Engine "auto" (the default) picks one of the two
per controller by the runs of it a chunk holds
(:data:`decoupled.sweep.spec.BATCHED_FROM`).
"""

from __future__ import annotations

import dataclasses
import math
import time

from decoupled import controllers
from decoupled.errors import InputError, SimulationError
from decoupled.scenarios import arm as paper_arm
from decoupled.scenarios import paper_ise_step
from decoupled.scenarios import robot as bundled_robot
from decoupled.stepping import DEFAULT_MAX_WALL_TIME
from decoupled.sweep import parameters as registry
from decoupled.sweep.batch.engine import JointRun, simulate_batch
from decoupled.sweep.spec import DEFAULT_FIRST_STEPS, FIRST_STEPS
from decoupled.systems.friction import friction_from_scale
from decoupled.trajectory import BangBangProfile

#: The relative differences' floor, as a fraction of each metric's natural
#: scale (an rms error of RESOLUTION × the travel for ISE, a torque of
#: RESOLUTION × the ideal torque I·a for MT, squared for Joule): below it a
#: metric counts as zero (MRAC's ISE on an exact inertia is ≈ 1e-15 rad²·s).
RESOLUTION = 1e-5

METRICS = ("ise", "joule", "max_torque")


def resolve(row: dict, robot: str, checked: set | None = None) -> tuple[dict, JointRun, float]:
    """(every parameter of the run, keyed like its columns; the run; its
    paper_step) from a design row. InputError for a value the run refuses.
    ``checked`` remembers the (parameters, design inertia) pairs whose
    controller has been built once already."""
    gains = paper_arm(bundled_robot(robot).arm)
    name = row["controller"]
    spec = controllers.spec(name)
    fields = registry.controller_fields(name)
    parameters = gains.controller(name)
    overrides = {fields[k]: row[k] for k in fields if k in row}
    if overrides:
        parameters = dataclasses.replace(parameters, **overrides)
    design = row.get("design_inertia")
    plant = row.get("plant_inertia")
    if plant is None and "inertia_ratio" in row:
        design = gains.design_inertia if design is None else design
        plant = row["inertia_ratio"] * design
    plant = gains.design_inertia if plant is None else plant
    design = plant if design is None else design
    profile = BangBangProfile(theta_0=row.get("theta_0", 0.0),
                              theta_f=row.get("theta_f", math.pi / 2), t_f=row.get("tf", 1.0))
    friction_scale = row.get("friction_scale", 0.0)
    run = JointRun(controller=parameters, plant_inertia=plant, design_inertia=design,
                   profile=profile, friction=friction_from_scale(friction_scale))
    if checked is None or (parameters, design) not in checked:
        spec.build(parameters, design)  # the controller's own checks (≈ 0.3 ms)
        if checked is not None:
            checked.add((parameters, design))
    values = {"plant_inertia": plant, "design_inertia": design, "inertia_ratio": plant / design,
              "friction_scale": friction_scale, "theta_0": profile.theta_0,
              "theta_f": profile.theta_f, "tf": profile.t_f}
    values.update({column: getattr(parameters, field) for column, field in fields.items()})
    return values, run, paper_ise_step(name)


def _floors(run: JointRun) -> dict:
    p = run.profile
    span = abs(p.theta_f - p.theta_0) or 1.0
    torque = p.torque_scale(run.plant_inertia)
    return {"ise": (RESOLUTION * span) ** 2 * p.t_f,
            "joule": (RESOLUTION * torque) ** 2 * p.t_f,
            "max_torque": RESOLUTION * torque}


def relative_change(fine: dict, coarse: dict, floors: dict) -> float:
    """max over the metrics of |fine − coarse| / max(|fine|, floor)."""
    return max(abs(fine[m] - coarse[m]) / max(abs(fine[m]), floors[m]) for m in METRICS)


@dataclasses.dataclass
class _Progress:
    """One run through the step levels."""

    index: int
    run: JointRun
    floors: dict
    previous: dict | None = None
    diverged_before: bool = False
    wall_time: float = 0.0


def run_batched(runs: list[JointRun], *, first_steps: int, tolerance: float,
                max_steps: int) -> list[dict]:
    """Per run: metrics, status, reason, steps, step_error, wall_time (see
    the module docstring). All runs must share one controller."""
    out: list[dict | None] = [None] * len(runs)
    pending = [_Progress(i, r, _floors(r)) for i, r in enumerate(runs)]
    steps = first_steps
    while pending:
        batch = simulate_batch([p.run for p in pending], steps=steps)
        share = batch.wall_time / len(pending)
        still = []
        for k, p in enumerate(pending):
            p.wall_time += share
            metrics = {"ise": float(batch.ise[k]), "joule": float(batch.joule[k]),
                       "max_torque": float(batch.max_torque[k]),
                       "final_error": float(batch.final_error[k])}
            record = {**metrics, "steps": steps, "wall_time": p.wall_time}
            if batch.diverged[k]:
                if p.diverged_before or steps >= max_steps:
                    out[p.index] = {**record, "status": "diverged", "reason": batch.reason(k),
                                    "step_error": math.nan}
                    continue
                p.diverged_before, p.previous = True, None
                still.append(p)
                continue
            p.diverged_before = False
            if p.previous is not None:
                change = relative_change(metrics, p.previous, p.floors)
                if change <= tolerance:
                    out[p.index] = {**record, "status": "ok", "reason": None,
                                    "step_error": change}
                    continue
                if steps >= max_steps:
                    out[p.index] = {**record, "status": "unconverged",
                                    "reason": f"metrics still change by {change:.2g} (relative) "
                                    f"from {steps // 2} to {steps} steps; raise max_steps",
                                    "step_error": change}
                    continue
            elif steps >= max_steps:
                out[p.index] = {**record, "status": "unconverged",
                                "reason": f"max_steps {max_steps} leaves no step doubling "
                                "to estimate the error", "step_error": math.nan}
                continue
            p.previous = metrics
            still.append(p)
        pending = still
        steps *= 2
    return out


def run_simulate(run: JointRun, paper_step: float, *,
                 max_wall_time: float = DEFAULT_MAX_WALL_TIME) -> dict:
    """One run through :func:`decoupled.simulation.simulate` (its step
    budget, and ``max_wall_time`` s)."""
    from decoupled.simulation import simulate

    start = time.perf_counter()
    try:
        result = simulate(controller=run.controller, plant_inertia=run.plant_inertia,
                          design_inertia=run.design_inertia, profile=run.profile,
                          friction=run.friction, paper_step=paper_step,
                          max_wall_time=max_wall_time)
    except SimulationError as e:
        return {"ise": math.nan, "joule": math.nan, "max_torque": math.nan,
                "final_error": math.nan, "steps": 0, "step_error": math.nan,
                "wall_time": time.perf_counter() - start,
                "status": "diverged" if "diverged" in str(e) else "failed", "reason": str(e)}
    return {"ise": result.ise, "joule": result.joule, "max_torque": result.max_torque,
            "final_error": result.final_error, "steps": result.steps,
            "step_error": math.nan, "wall_time": result.wall_time, "status": "ok",
            "reason": None, "simulation_engine": result.parameters["engine"]}


def run_rows(rows: list[dict], *, robot: str, engines: dict[str, str], steps: int,
             tolerance: float, max_steps: int,
             max_wall_time: float = DEFAULT_MAX_WALL_TIME) -> list[dict]:
    """The result rows of design ``rows`` of a joint-loop sweep; ``engines``
    names each controller's engine, "batched" (``steps``, ``tolerance``,
    ``max_steps``) or "simulate" (``max_wall_time``)."""
    results: list[dict | None] = [None] * len(rows)
    groups: dict[str, list] = {}
    checked: set = set()
    for i, row in enumerate(rows):
        engine = engines[row["controller"]]
        base = {k: row[k] for k in ("run", "controller", "point", "sample")}
        try:
            values, run, paper_step = resolve(row, robot, checked)
        except InputError as e:
            given = {k: v for k, v in row.items() if k not in base}
            results[i] = {**base, **given, "status": "invalid", "reason": str(e),
                          "engine": engine}
            continue
        base.update(values, paper_step=paper_step, engine=engine)
        if engine == "simulate":
            results[i] = {**base, **run_simulate(run, paper_step,
                                                 max_wall_time=max_wall_time)}
        else:
            groups.setdefault(row["controller"], []).append((i, base, run))
    for name, members in groups.items():
        first = steps or FIRST_STEPS.get(name, DEFAULT_FIRST_STEPS)
        first = min(first, max_steps)
        outcomes = run_batched([m[2] for m in members], first_steps=first,
                               tolerance=tolerance, max_steps=max_steps)
        for (i, base, _), outcome in zip(members, outcomes, strict=True):
            results[i] = {**base, **outcome}
    for r in results:
        if r.get("paper_step") and r.get("ise") is not None:
            r["ise_paper"] = r["ise"] / r["paper_step"]
    return results


__all__ = ["FIRST_STEPS", "METRICS", "relative_change", "resolve", "run_batched", "run_rows",
           "run_simulate"]
