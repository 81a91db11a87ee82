"""How fast is ``decoupled sweep`` against a scipy loop on the same runs?

The study of issue 10: N one-joint runs of the paper's 2R joint with its
friction, plant inertia uniform in [0.3, 0.7] kg·m² (seed 0), controllers
designed for 0.4 kg·m², 0 → π/2 rad in 1 s. Side by side, in one process
tree, with the same worker count (default 2):

* **sweep**: :func:`decoupled.sweep.runner.run_sweep` with its default
  engine, "auto": the batched engine (N runs per Drake simulation, fixed
  steps refined per run until the metrics change by < 2e-4) from
  ``BATCHED_FROM`` runs of a controller up, one native ``simulate()`` per run
  below (the table names which ran), on a process pool, Parquet chunks
  written — exactly what ``decoupled sweep --workers 2`` does, process start
  included;
* **scipy**: a loop of ``scipy.integrate.solve_ivp`` calls on a Python
  right-hand side (state [θ, θ̇, controller state, ∫e², ∫u²]; friction as
  eq. (30) with sign(0) = 0; integrated over [0, tf/2] and [tf/2, tf] so that
  the reference's switch is exact; max |u| on the dense output, 2001 points
  per half, ends included), over a ``multiprocessing.Pool`` of the same size.
  Its method and tolerance are chosen by calibration: for LSODA, RK45 and
  DOP853, the loosest rtol (1e-3, 3e-4, ... 1e-10; atol = rtol × each state's
  scale) that keeps ISE, Joule and max torque within 1e-3 of the converged
  values (``tests/reference.py``, DOP853 at rtol 1e-11 with stick–slip
  events) on K calibration runs spread over the inertia range; the fastest
  of the three at its own tolerance is then run on all N runs and, if any
  run is off by more than 1e-3, tightened and run again.

Relative differences use the sweep's floors (a metric below 1e-5 of its
natural scale counts as zero: MRAC's ISE when the inertia is exact).
Reported: wall and CPU time (this process and its children), the ratio,
and both paths' worst error against the converged reference over all N runs. Results: ``--json`` and
``--markdown`` (defaults benchmarks/results_sweep.{json,md}).

    python benchmarks/benchmark_sweep.py [--runs 1000] [--controllers lqr,mrac,twisting]
        [--twisting-runs 200] [--workers 2] [--calibration 9]
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import multiprocessing
import os
import pathlib
import platform
import sys
import tempfile
import time

import numpy as np

_HERE = pathlib.Path(__file__).resolve().parent
_TESTS = _HERE.parent / "tests"
if str(_TESTS) not in sys.path:
    sys.path.insert(0, str(_TESTS))

import reference  # noqa: E402  (tests/reference.py: the independent converged reference)

from decoupled.fileio import write_text  # noqa: E402
from decoupled.scenarios import arm  # noqa: E402
from decoupled.sweep.joint import RESOLUTION  # noqa: E402
from decoupled.sweep.runner import run_sweep  # noqa: E402
from decoupled.sweep.spec import SweepSpec, check_spec  # noqa: E402
from decoupled.sweep.table import read_results  # noqa: E402

METHODS = ("LSODA", "RK45", "DOP853")
TOLERANCES = (1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 1e-9, 1e-10)
METRICS = ("ise", "joule", "max_torque")
PAPER = arm("2r")
FRICTION = PAPER.friction
DESIGN, THETA_F, TF = 0.4, math.pi / 2, 1.0
GRID = 2001


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


# ------------------------------------------------------------- the scipy loop ---

def _law(controller: str):
    """(u(e, ė, acc, c), dc/dt(e, ė, acc, c), c(0)) of the paper's 2R gains,
    from the reference's own design formulas; works on floats and arrays."""
    if controller == "lqr":
        w = PAPER.lqr
        k1, k2 = reference.lqr_gain(w.q_position, w.q_velocity, w.r, DESIGN)
        return (lambda e, ed, acc, c: -k1 * e - k2 * ed), (lambda e, ed, acc, c: 0.0), 0.0
    if controller == "mrac":
        g, lam = PAPER.mrac.gamma, PAPER.mrac.lam

        def v(e, ed, acc):
            return acc - 2.0 * lam * ed - lam * lam * e

        return ((lambda e, ed, acc, c: c * v(e, ed, acc)),
                (lambda e, ed, acc, c: -g * v(e, ed, acc) * (ed + lam * e)), DESIGN)
    if controller == "twisting":
        mu, nu, eps = PAPER.twisting.mu, PAPER.twisting.nu, PAPER.twisting.epsilon
        p = eps / (2.0 - eps)
        return ((lambda e, ed, acc, c: -mu * np.sign(ed) * np.abs(ed) ** eps
                 - nu * np.sign(e) * np.abs(e) ** p), (lambda e, ed, acc, c: 0.0), 0.0)
    raise ValueError(controller)


def scipy_run(controller: str, inertia: float, method: str, rtol: float) -> dict:
    """One run as a scipy user writes it (see the module docstring)."""
    from scipy.integrate import solve_ivp

    u_of, c_rate, c0 = _law(controller)
    fc, fs, fv, vs, beta = (FRICTION.coulomb, FRICTION.static, FRICTION.viscous,
                            FRICTION.stribeck_velocity, FRICTION.exponent)
    a = 4.0 * THETA_F / TF**2
    scale = np.array([THETA_F, a * TF, c0 or inertia * a, (1e-3 * THETA_F) ** 2 * TF,
                      (inertia * a) ** 2 * TF])
    y = np.array([0.0, 0.0, c0, 0.0, 0.0])
    peak, nfev = 0.0, 0
    for half, (t0, t1) in enumerate(((0.0, 0.5 * TF), (0.5 * TF, TF))):
        acc = a if half == 0 else -a

        def desired(t, half=half):
            if half == 0:
                return 0.5 * a * t * t, a * t
            r = TF - t
            return THETA_F - 0.5 * a * r * r, a * r

        def f(t, state, acc=acc, desired=desired):
            theta, speed, c = state[0], state[1], state[2]
            theta_d, speed_d = desired(t)
            e, ed = theta - theta_d, speed - speed_d
            u = u_of(e, ed, acc, c)
            tau = 0.0 if speed == 0.0 else math.copysign(
                fc + fs * math.exp(-abs(speed / vs) ** beta), speed) + fv * speed
            return [speed, (u - tau) / inertia, c_rate(e, ed, acc, c), e * e, u * u]

        sol = solve_ivp(f, (t0, t1), y, method=method, rtol=rtol, atol=rtol * scale,
                        dense_output=True)
        if sol.status != 0:
            raise RuntimeError(sol.message)
        nfev += sol.nfev
        ts = np.linspace(t0, t1, GRID)
        ys = sol.sol(ts)
        theta_d, speed_d = desired(ts)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = u_of(ys[0] - theta_d, ys[1] - speed_d, acc, ys[2])
        peak = max(peak, float(np.max(np.abs(u))))
        y = sol.y[:, -1]
    return {"ise": float(y[3]), "joule": float(y[4]), "max_torque": peak, "nfev": nfev}


def _scipy_task(args):
    return scipy_run(*args)


def converged(controller: str, inertia: float) -> dict:
    gains = {"lqr": dict(q1=PAPER.lqr.q_position, q2=PAPER.lqr.q_velocity, r=PAPER.lqr.r),
             "mrac": dict(gamma=PAPER.mrac.gamma, lam=PAPER.mrac.lam),
             "twisting": dict(mu=PAPER.twisting.mu, nu=PAPER.twisting.nu,
                              epsilon=PAPER.twisting.epsilon)}[controller]
    f = FRICTION
    m = reference.simulate_reference(reference.Case(
        controller, gains, inertia, DESIGN, theta_f=THETA_F, t_f=TF,
        friction=(f.coulomb, f.static, f.viscous, f.stribeck_velocity, f.exponent)))
    return {"ise": m.ise, "joule": m.joule, "max_torque": m.max_torque}


def _floors(inertia: float) -> dict:
    torque = inertia * 4.0 * THETA_F / TF**2
    return {"ise": (RESOLUTION * THETA_F) ** 2 * TF, "joule": (RESOLUTION * torque) ** 2 * TF,
            "max_torque": RESOLUTION * torque}


def error(values: dict, truth: dict, inertia: float) -> float:
    floors = _floors(inertia)
    return max(abs(values[m] - truth[m]) / max(abs(truth[m]), floors[m]) for m in METRICS)


# ------------------------------------------------------------------ the study ---

def sweep_spec(controller: str, runs: int):
    return check_spec(SweepSpec(controllers=[controller], samples=runs, seed=0, parameters={
        "plant_inertia": "uniform:0.3:0.7", "design_inertia": DESIGN,
        "friction_scale": 1.0, "theta_f": THETA_F, "tf": TF}))


def _converged_task(args):
    return converged(*args)


def _pool(workers: int):
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    return multiprocessing.get_context(method).Pool(workers)


def _subset_cost(controller: str, method: str, rtol: float, inertias, truths):
    """(worst error, CPU s per run, evaluations per run) on the calibration runs,
    or None if solve_ivp fails."""
    start = time.process_time()
    try:
        results = [scipy_run(controller, i, method, rtol) for i in inertias]
    except RuntimeError:
        return None
    cpu = (time.process_time() - start) / len(inertias)
    worst = max(error(r, t, i) for r, t, i in zip(results, truths, inertias, strict=True))
    return worst, cpu, float(np.mean([r["nfev"] for r in results]))


def _loosest(controller: str, method: str, inertias, truths, tighter_than=None):
    """The loosest tolerance (tighter than ``tighter_than``) passing on the
    calibration runs: {rtol, worst_error, cpu_per_run, nfev_per_run} or None."""
    for rtol in TOLERANCES:
        if tighter_than is not None and rtol >= tighter_than:
            continue
        cost = _subset_cost(controller, method, rtol, inertias, truths)
        if cost is not None and cost[0] <= 1e-3:
            return {"rtol": rtol, "worst_error": cost[0], "cpu_per_run": cost[1],
                    "nfev_per_run": cost[2]}
    return None


def study(controller: str, runs: int, workers: int, calibration: int) -> dict:
    """One controller's comparison (see the module docstring)."""
    checked = sweep_spec(controller, runs)
    print(f"[{controller}] sweep of {runs} runs on {workers} workers ...", flush=True)
    with tempfile.TemporaryDirectory() as folder:
        cpu0, wall0 = _cpu(), time.perf_counter()
        outcome = run_sweep(checked, folder, workers=workers, progress=False)
        sweep_wall, sweep_cpu = time.perf_counter() - wall0, _cpu() - cpu0
        table = read_results(folder).to_pylist()
    inertias = [r["plant_inertia"] for r in table]
    print(f"[{controller}] converged reference on all {runs} runs ...", flush=True)
    with _pool(workers) as pool:
        truths = pool.map(_converged_task, [(controller, i) for i in inertias], chunksize=4)
    sweep_errors = [error(r, t, i) if r["status"] == "ok" else math.inf
                    for r, t, i in zip(table, truths, inertias, strict=True)]
    order = np.argsort(inertias)
    picks = [int(order[k]) for k in np.linspace(0, runs - 1, calibration).round().astype(int)]
    subset = ([inertias[k] for k in picks], [truths[k] for k in picks])
    print(f"[{controller}] calibrating solve_ivp on {calibration} runs ...", flush=True)
    methods = {m: _loosest(controller, m, *subset) for m in METHODS}
    candidates = {m: c for m, c in methods.items() if c is not None}
    attempts = []
    while True:
        best = min(candidates, key=lambda m: candidates[m]["cpu_per_run"])
        rtol = candidates[best]["rtol"]
        print(f"[{controller}] scipy {best} rtol {rtol:g} on all {runs} runs ...", flush=True)
        cpu0, wall0 = _cpu(), time.perf_counter()
        with _pool(workers) as pool:
            results = pool.map(_scipy_task, [(controller, i, best, rtol) for i in inertias],
                               chunksize=max(1, runs // (8 * workers)))
        scipy_wall, scipy_cpu = time.perf_counter() - wall0, _cpu() - cpu0
        worst = max(error(r, t, i) for r, t, i in zip(results, truths, inertias, strict=True))
        attempts.append({"method": best, "rtol": rtol, "worst_error": worst,
                         "wall_s": scipy_wall})
        if worst <= 1e-3:
            break
        tighter = _loosest(controller, best, *subset, tighter_than=rtol)
        if tighter is None:
            del candidates[best]
        else:
            candidates[best] = tighter
    steps = [r["steps"] for r in table]
    ok = [e for e in sweep_errors if math.isfinite(e)]
    return {
        "controller": controller, "runs": runs, "workers": workers,
        "engine": dict(checked.engines)[controller], "statuses": outcome.statuses,
        "sweep": {"wall_s": sweep_wall, "cpu_s": sweep_cpu,
                  "worst_error": max(ok), "median_error": float(np.median(ok)),
                  "runs_beyond_1e-3": sum(e > 1e-3 for e in sweep_errors),
                  "steps_per_run": {str(k): steps.count(k) for k in sorted(set(steps))}},
        "scipy": {"method": best, "rtol": rtol, "wall_s": scipy_wall, "cpu_s": scipy_cpu,
                  "worst_error": worst, "calibration": methods, "attempts": attempts},
        "wall_ratio": sweep_wall / scipy_wall, "cpu_ratio": sweep_cpu / scipy_cpu,
    }


def _conditions(workers: int) -> dict:
    import pydrake
    import scipy

    cpu = "unknown"
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "cpu": cpu, "cpus": os.cpu_count(), "workers": workers,
            "load_average": os.getloadavg(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__,
            "drake": getattr(pydrake, "__version__", "1.51.1")}


def _steps_text(counts: dict) -> str:
    """The batched engine's few step counts as they are; error-controlled
    runs' many as a range and median."""
    if len(counts) <= 4:
        return str(counts)
    steps = sorted(int(k) for k, n in counts.items() for _ in range(n))
    return f"{steps[0]}–{steps[-1]} (median {int(np.median(steps))})"


def markdown(report: dict) -> str:
    c = report["conditions"]
    lines = [
        "# decoupled sweep vs a scipy loop", "",
        f"{c['date']}, {c['cpu']}, {c['cpus']} CPUs, {c['workers']} workers on each side, "
        f"load average {c['load_average'][0]:.2f} at the start; Python {c['python']}, "
        f"numpy {c['numpy']}, scipy {c['scipy']}, drake {c['drake']}. "
        "`python benchmarks/benchmark_sweep.py` (the 2R joint with friction, plant inertia "
        "uniform in [0.3, 0.7] kg·m², designed for 0.4).", "",
        "| controller | runs | sweep engine | sweep wall (s) | sweep CPU (s) | scipy method, "
        "rtol | scipy wall (s) | scipy CPU (s) | wall ratio | CPU ratio | worst error vs "
        "converged, all runs: sweep / scipy |",
        "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in report["studies"]:
        s, p = r["sweep"], r["scipy"]
        lines.append(
            f"| {r['controller']} | {r['runs']} | {r.get('engine', 'batched')} | "
            f"{s['wall_s']:.2f} | {s['cpu_s']:.2f} | "
            f"{p['method']}, {p['rtol']:g} | {p['wall_s']:.2f} | {p['cpu_s']:.2f} | "
            f"{r['wall_ratio']:.3f} | {r['cpu_ratio']:.3f} | "
            f"{s['worst_error']:.1e} / {p['worst_error']:.1e} |")
    lines += ["", "Ratio: sweep / scipy (below 0.2 meets the target of issue 10). Errors: "
              "max over ISE, Joule, max torque of |x − converged| / max(|converged|, floor), "
              "converged = tests/reference.py. Calibration of solve_ivp (loosest rtol within "
              "1e-3 of converged on the calibration runs, CPU per run there; then verified on "
              "every run and tightened until every run is within 1e-3):", ""]
    for r in report["studies"]:
        parts = []
        for method, m in r["scipy"]["calibration"].items():
            parts.append(f"{method} " + ("none passes" if m is None else
                                         f"rtol {m['rtol']:g}: {m['cpu_per_run'] * 1e3:.0f} ms, "
                                         f"{m['nfev_per_run']:.0f} evaluations"))
        tried = ", ".join(f"{a['method']} {a['rtol']:g} (worst {a['worst_error']:.1e})"
                          for a in r["scipy"]["attempts"])
        lines.append(f"- {r['controller']}: " + "; ".join(parts)
                     + f"; on every run: {tried}; sweep steps per run: "
                     f"{_steps_text(r['sweep']['steps_per_run'])}, statuses {r['statuses']}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--twisting-runs", type=int, default=200,
                        help="runs of the twisting study (its scipy loop is slow)")
    parser.add_argument("--controllers", default="lqr,mrac,twisting")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--calibration", type=int, default=9)
    parser.add_argument("--json", default=str(_HERE / "results_sweep.json"))
    parser.add_argument("--markdown", default=str(_HERE / "results_sweep.md"))
    args = parser.parse_args(argv)
    report = {"conditions": _conditions(args.workers), "studies": []}
    for controller in args.controllers.split(","):
        runs = args.twisting_runs if controller == "twisting" else args.runs
        report["studies"].append(study(controller, runs, args.workers, args.calibration))
        print(markdown(report), flush=True)
    report["conditions"]["load_average_end"] = os.getloadavg()
    write_text(args.json, json.dumps(report, indent=2) + "\n")
    write_text(args.markdown, markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
