"""Which integrator and accuracy for each controller? A convergence study.

For every controller, ``simulate(...)`` (compiled engine) runs the study's
loops (:func:`common.study_cases`: the paper's rows on both arms with and
without friction, other parameters, the 2R arm's second actuator) under each
error-controlled Drake integrator — explicit ``runge_kutta3``,
``runge_kutta5``, ``bogacki_shampine3`` at accuracies 1e-4 … 1e-8, implicit
``radau3`` and ``implicit_euler`` (finite-difference Jacobians, the only
choice pydrake 1.51 offers) at 1e-3 … 1e-6 — and the relative errors of ISE,
Joule and max torque against the scipy reference are recorded with the
steps and the CPU time of the ``simulate`` call (median of ``--repeats``;
it includes building and compiling the loop, ~10 ms per loop on this
machine, the same for every setting of a loop, so it does not change the
choice; the committed study's times were taken with the compiled loop
reused and are the runs' alone). The chosen setting of a controller is the
one with the least total CPU time whose every error on every loop is within
:data:`TARGET` (:func:`choose`); ``decoupled.integration.DEFAULTS`` must
hold that choice (a test checks it against the committed JSON).

The study also looks at the max-torque bias the issue reports (LQR on the 2R
joint 2): the torque sampled at the steps and refined between them, against
the reference, at several accuracies and maximum steps.

    python benchmarks/convergence.py [--repeats N] [--out benchmarks/convergence]

writes ``convergence.json`` (every number) and ``convergence.md`` (tables).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import pathlib
import statistics
import sys
import time

import common
import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from decoupled.errors import SimulationError
from decoupled.fileio import write_text
from decoupled.simulation import simulate

TARGET = 5e-4
"""Largest relative error allowed on ISE, Joule and max torque on every
studied loop: half the 1e-3 at which the speed benchmark compares with
scipy, twenty times inside the reproduction's tightest tolerance (1 %)."""

ACCURACIES = (1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8)
IMPLICIT_ACCURACIES = (1e-3, 1e-4, 1e-5, 1e-6)
SCHEMES = {"runge_kutta3": ACCURACIES, "runge_kutta5": ACCURACIES,
           "bogacki_shampine3": ACCURACIES, "radau3": IMPLICIT_ACCURACIES,
           "implicit_euler": IMPLICIT_ACCURACIES}
ENGINE = "compiled"
"""The engine the committed study was timed on. The native engine takes the
same steps and gives the same errors; its CPU times differ (the choice
weighs them), so a study on it is a new study."""

MAX_STEPS = 300_000
MAX_WALL_TIME = 5.0
"""Wall-time budget of one run (s): an implicit setting that needs longer is
recorded as failed (radau3 at 1e-6 on the lead loop ran out of 30 s)."""

IMPLICIT = ("radau3", "implicit_euler")
HARD_TIMEOUT = 30.0
"""Implicit settings run in a child process killed after this long (s): drake
1.51.1's radau3 can stay inside one step for good (MRAC, 3R, inertia error
and friction, at 1e-3 and 1e-4), where no budget checked between steps is
ever reached."""


def setting_key(scheme: str, accuracy: float) -> str:
    return f"{scheme}@{accuracy:g}"


def config_of(key: str, max_step_size: float = 1e-2) -> SimulatorConfig:
    scheme, accuracy = key.split("@")
    return SimulatorConfig(integration_scheme=scheme, accuracy=float(accuracy),
                           max_step_size=max_step_size, use_error_control=True)


def run_setting(kwargs, key, repeats):
    config = config_of(key)
    times, result = [], None
    for _ in range(repeats):
        try:
            seconds, result = common.cpu_time(
                lambda: simulate(**kwargs, config=config, max_steps=MAX_STEPS, engine=ENGINE,
                                 max_wall_time=MAX_WALL_TIME))
        except SimulationError as e:
            return {"failed": str(e)}
        times.append(seconds)
    return {"cpu_s": statistics.median(times), "steps": result.steps,
            "values": {m: getattr(result, m) for m in common.METRICS}}


def run_isolated(kwargs, key, repeats):
    """:func:`run_setting` in a forked child, abandoned after HARD_TIMEOUT."""
    with multiprocessing.get_context("fork").Pool(1) as pool:
        job = pool.apply_async(run_setting, (kwargs, key, repeats))
        try:
            return job.get(HARD_TIMEOUT)
        except multiprocessing.TimeoutError:
            return {"failed": f"did not return within {HARD_TIMEOUT:g} s (stuck inside "
                              "one integrator step)"}


def choose(study: dict, target: float = TARGET) -> dict:
    """{controller: setting key}: the least total CPU among the settings whose
    every loop is within ``target`` on every metric."""
    chosen = {}
    for controller, settings in study["runs"].items():
        best = None
        for key, runs in settings.items():
            if any("failed" in r for r in runs.values()):
                continue
            worst = max(abs(e) for r in runs.values() for e in r["errors"].values())
            if worst > target:
                continue
            total = sum(r["cpu_s"] for r in runs.values())
            if best is None or total < best[0]:
                best = (total, key)
        if best is None:
            raise RuntimeError(f"no setting keeps {controller} within {target:g}")
        chosen[controller] = best[1]
    return chosen


def mt_bias(repeats: int) -> dict:
    """LQR on the 2R second actuator: sampled vs refined max torque vs reference."""

    kwargs = common.study_cases()["lqr"]["2r joint 2"]
    ref = common.reference.simulate_reference(common.reference_case(kwargs))
    rows = []
    for accuracy in (1e-5, 1e-6, 1e-7, 1e-8):
        for max_step in (1e-2, 1e-3, 1e-4):
            config = SimulatorConfig(integration_scheme="runge_kutta3", accuracy=accuracy,
                                     max_step_size=max_step, use_error_control=True)
            r = simulate(**kwargs, config=config, record=True, engine=ENGINE)
            t, u = r.trace.time, np.abs(r.trace.control)
            k = int(np.argmax(u))
            rows.append({"scheme": "runge_kutta3", "accuracy": accuracy,
                         "max_step_size": max_step, "steps": r.steps,
                         "sampled": float(u[k]) / ref.max_torque - 1.0,
                         "refined": r.max_torque / ref.max_torque - 1.0,
                         "peak_time": float(t[k]),
                         "step_at_peak": float(min(t[k + 1] - t[k], t[k] - t[k - 1]))})
    # The same run with the exact state between samples: refinement cannot help
    # if the sampled torques are themselves off.
    return {"case": "lqr 2r joint 2 (I = 0.2022 kg·m², designed for it)",
            "reference": ref.max_torque, "rows": rows}


def run(repeats: int, only=None, previous: dict | None = None) -> dict:
    keys = [setting_key(s, a) for s, accuracies in SCHEMES.items() for a in accuracies]
    cases = {k: v for k, v in common.study_cases().items() if not only or k in only}
    references = dict(previous["references"]) if previous else {}
    runs = dict(previous["runs"]) if previous else {}
    for controller, loops in cases.items():
        references[controller] = {}
        runs[controller] = {k: {} for k in keys}
        for name, kwargs in loops.items():
            start = time.perf_counter()
            ref = common.reference.simulate_reference(common.reference_case(kwargs))
            references[controller][name] = {m: getattr(ref, m) for m in common.METRICS}
            for key in keys:
                isolated = key.split("@")[0] in IMPLICIT
                out = (run_isolated if isolated else run_setting)(kwargs, key, repeats)
                if "values" in out:
                    out["errors"] = {m: (out["values"][m] - getattr(ref, m)) / abs(getattr(ref, m))
                                     for m in common.METRICS}
                runs[controller][key][name] = out
            print(f"  {controller} / {name}: {time.perf_counter() - start:.1f} s",
                  file=sys.stderr, flush=True)
    study = {"target": TARGET, "repeats": repeats, "conditions": common.conditions(),
             "max_step_size": 1e-2, "references": references, "runs": runs}
    study["chosen"] = choose(study)
    study["mt_bias"] = mt_bias(repeats)
    return study


def _reason(message: str) -> str:
    """The gist of a SimulationError message, for a table cell."""
    for gist in ("did not return", "wall time", "smaller than minimum", "integrator steps",
                 "diverged"):
        if gist in message:
            return {"did not return": f"stuck in one step for {HARD_TIMEOUT:g} s",
                    "wall time": f"over the {MAX_WALL_TIME:g} s budget",
                    "smaller than minimum": "step below the minimum",
                    "integrator steps": "over the step budget",
                    "diverged": "diverged"}[gist]
    return message.split(":")[0][:60]


def markdown(study: dict) -> str:
    lines = ["# Integrator convergence study", "",
             f"Generated by `benchmarks/convergence.py` on {study['conditions']['date']} "
             f"({study['conditions']['processor']}, {study['conditions']['cpus']} CPUs, load "
             f"{study['conditions']['load_average_1_5_15_min']}). Relative errors of "
             "`simulate(...)` (compiled engine, maximum step 10 ms) against the scipy "
             "reference (tests/reference.py, DOP853 at rtol 1e-11), largest over the loops "
             "of each controller; CPU time summed over them (median of "
             f"{study['repeats']}). Chosen: the least CPU time with every error within "
             f"{study['target']:g} (**bold**).", ""]
    for controller, settings in study["runs"].items():
        loops = list(study["references"][controller])
        lines += [f"## {controller}", "", "Loops: " + ", ".join(loops) + ".", "",
                  "| setting | ISE | Joule | max torque | steps | CPU (ms) |",
                  "|---|---|---|---|---|---|"]
        for key, runs in settings.items():
            failed = [name for name, r in runs.items() if "failed" in r]
            done = [r for r in runs.values() if "failed" not in r]
            name = f"**{key}**" if study["chosen"][controller] == key else key
            if failed:
                name += (f" — failed on {len(failed)} of {len(runs)} loops ({failed[0]}: "
                         f"{_reason(runs[failed[0]]['failed'])}); the others:")
            if not done:
                lines.append(f"| {name} | | | | | |")
                continue
            worst = {m: max(abs(r["errors"][m]) for r in done) for m in common.METRICS}
            steps = sum(r["steps"] for r in done)
            cpu = 1e3 * sum(r["cpu_s"] for r in done)
            lines.append(f"| {name} | {worst['ise']:.1e} | {worst['joule']:.1e} | "
                         f"{worst['max_torque']:.1e} | {steps} | {cpu:.0f} |")
        lines.append("")
    bias = study["mt_bias"]
    lines += ["## The max-torque bias (LQR, 2R second actuator)", "",
              f"{bias['case']}; reference max |τ| = {bias['reference']:.10g} N·m. Relative "
              "error of the largest sampled torque and of the refined peak "
              "(`peak_magnitude`), RK3:", "",
              "| accuracy | max step (s) | steps | sampled | refined | peak at (s) "
              "| step there (s) |",
              "|---|---|---|---|---|---|---|"]
    for r in bias["rows"]:
        lines.append(f"| {r['accuracy']:g} | {r['max_step_size']:g} | {r['steps']} | "
                     f"{r['sampled']:+.2e} | {r['refined']:+.2e} | {r['peak_time']:.4f} | "
                     f"{r['step_at_peak']:.1e} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per setting (median)")
    parser.add_argument("--out", default=str(common.HERE / "convergence"),
                        help="output stem: STEM.json and STEM.md")
    parser.add_argument("--only", nargs="+", metavar="CONTROLLER",
                        help="rerun these controllers only, keeping the others' results "
                        "from STEM.json")
    args = parser.parse_args(argv)
    previous = None
    if args.only:
        previous = json.loads(pathlib.Path(args.out + ".json").read_text())
    study = run(args.repeats, args.only, previous)
    write_text(args.out + ".json", json.dumps(study, indent=1))
    write_text(args.out + ".md", markdown(study))
    print(markdown(study))
    return 0


if __name__ == "__main__":
    sys.exit(main())
