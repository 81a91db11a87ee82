"""How fast is decoupled, against its peers, in one run on this machine?

Three measurements, each against a peer timed in the same run:

1. One joint loop per paper row (2R and 3R: lead 70°, MRAC with inertia
   error, LQR and twisting with friction): ``simulate(...)`` with its
   defaults — warm (the native loop kept from the previous call with the
   same arguments), cold (built in every call) and on the compiled engine —
   against
   scipy's ``solve_ivp`` with a Python right-hand side — LSODA, RK45 and
   DOP853, each at the loosest tolerance that keeps ISE, Joule and max
   torque within 1e-3 of the converged reference (``tests/reference.py``) — in two styles: "tuned"
   (float arithmetic, the motion's two halves solved separately so no step
   crosses the switch, absolute tolerances scaled per state from a pilot
   solve made once, outside the timing: :mod:`scipy_peer`) and "plain"
   (numpy right-hand side, one solve over [0, tf] with the switch inside,
   atol 1e-9). Samples are interleaved, medians of ``--repeats`` (wall and
   CPU time per call); a sample is as many back-to-back calls as take 50 ms
   (``common.interleaved_medians``).
2. ``decoupled reproduce``: CPU time (user + sys of the command and every
   process it waited for: workers, Graphviz) and wall time; with
   ``--baseline TREE`` the same command from another source tree (e.g. a
   ``git archive`` of the previous version) is run alternately with it.
3. ``decoupled validate --robot kr16 --controller lqr``'s simulation of the
   redesigned arm (engine auto, and compiled) against a plain Drake script
   closing the same loop (:mod:`plain_drake_arm`: MultibodyPlant, one C++
   MatrixGain controller, RK3), interleaved, median of ``--repeats``.

    python benchmarks/speed.py [--repeats 5] [--baseline TREE] [--out benchmarks/speed]

writes ``speed.json`` (every number, with the machine's conditions before
and after) and ``speed.md`` (the tables).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings

import common
import numpy as np
import plain_drake_arm
import scipy_peer
from scipy.integrate import solve_ivp

from decoupled.fileio import write_text
from decoupled.simulation import simulate

LIMIT = 1e-3
"""The relative error of ISE, Joule and max torque at which loops are compared."""


class PlainPeer(scipy_peer.Peer):
    """What one writes first: numpy right-hand side, one solve over [0, tf]."""

    ATOL = 1e-9

    def solve(self, method: str, rtol: float) -> dict:
        c, half = self.case, 0.5 * self.case.t_f
        first, second = (h[2] for h in self._halves())
        laws = (self._law(first), self._law(second))
        fr, inv_I = self.friction, self.inv_I

        def law(t, y):
            return laws[0 if t < half else 1](t, y[0], y[1], y[2])

        def f(t, y):
            u, xc_dot, e = law(t, y)
            tau_f = 0.0 if fr is None else (
                (fr[0] + fr[1] * np.exp(-np.abs(y[1] / fr[3]) ** fr[4])) * np.sign(y[1])
                + fr[2] * y[1])
            return np.array([y[1], (u - tau_f) * inv_I, xc_dot, e * e, u * u])

        sol = solve_ivp(f, (0.0, c.t_f), self.y0(), method=method, rtol=rtol, atol=self.ATOL)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        peak = max(abs(law(t, y)[0]) for t, y in zip(sol.t, sol.y.T, strict=False))
        return {"ise": float(sol.y[3, -1]), "joule": float(sol.y[4, -1]), "max_torque": peak,
                "nfev": sol.nfev}


def _fastest(peers: dict, names) -> str | None:
    timed = [n for n in names if "wall_s" in peers.get(n, {})]
    return min(timed, key=lambda n: peers[n]["wall_s"]) if timed else None


def loop_rows(repeats: int) -> list[dict]:
    rows = []
    for label, kwargs in common.paper_rows().items():
        case = common.reference_case(kwargs)
        converged = common.reference.simulate_reference(case)
        peers, functions = {}, {"simulate": lambda kwargs=kwargs: simulate(**kwargs),
                                "simulate cold": lambda kwargs=kwargs: _cold(kwargs),
                                "simulate compiled": lambda kwargs=kwargs: simulate(
                                    **kwargs, engine="compiled")}
        scans = {}
        for style, cls in (("tuned", scipy_peer.Peer), ("plain", PlainPeer)):
            peer = cls(case)
            for method in scipy_peer.METHODS:
                name = f"{style} {method}"
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    warnings.simplefilter("ignore", UserWarning)   # LSODA's own notes
                    if style == "tuned":
                        scans[method] = scipy_peer.tolerance_scan(peer, method, converged)
                        passing = [e for e in scans[method] if "errors" in e
                                   and e["largest_error"] <= LIMIT]
                        reliable = scipy_peer.reliable_tolerance(scans[method], LIMIT)
                        if reliable is not None:
                            peers[f"{name} reliable"] = {
                                "rtol": reliable["rtol"], "errors": reliable["errors"],
                                "nfev": reliable["nfev"]}
                            if not passing or reliable["rtol"] != passing[0]["rtol"]:
                                functions[f"{name} reliable"] = (
                                    lambda peer=peer, method=method, rtol=reliable["rtol"]:
                                    peer.solve(method, rtol))
                        else:
                            peers[f"{name} reliable"] = {"failed": "no reliable rtol"}
                        if not passing:
                            peers[name] = {"failed": f"no rtol within {LIMIT:g}"}
                            continue
                        rtol, errors, nfev = (passing[0]["rtol"], passing[0]["errors"],
                                              passing[0]["nfev"])
                    else:
                        try:
                            rtol, errors, out = scipy_peer.loosest_tolerance(
                                peer, method, converged, LIMIT)
                        except RuntimeError as e:
                            peers[name] = {"failed": str(e)}
                            continue
                        nfev = out["nfev"]
                peers[name] = {"rtol": rtol, "errors": errors, "nfev": nfev}
                functions[name] = (lambda peer=peer, method=method, rtol=rtol:
                                   peer.solve(method, rtol))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.simplefilter("ignore", UserWarning)
            timed = common.interleaved_medians(functions, repeats)
        result = timed["simulate"][2]
        row = {"row": label,
               "reference": {m: getattr(converged, m) for m in common.METRICS},
               "simulate": {"wall_s": timed["simulate"][0], "cpu_s": timed["simulate"][1],
                            "cold_wall_s": timed["simulate cold"][0],
                            "cold_cpu_s": timed["simulate cold"][1],
                            "engine": result.parameters["engine"],
                            "steps": result.steps,
                            "derivative_evaluations": result.derivative_evaluations,
                            "integrator": result.parameters["integrator"],
                            "errors": common.relative_errors(result, converged)},
               "compiled_engine": {"wall_s": timed["simulate compiled"][0],
                                   "cpu_s": timed["simulate compiled"][1],
                                   "steps": timed["simulate compiled"][2].steps,
                                   "errors": common.relative_errors(
                                       timed["simulate compiled"][2], converged)},
               "peers": peers, "tuned_scans": scans}
        for name, (wall, cpu, _) in timed.items():
            if not name.startswith("simulate"):
                peers[name].update(wall_s=wall, cpu_s=cpu)
        for method in scipy_peer.METHODS:   # the same rtol: the same timing
            loosest, reliable = peers.get(f"tuned {method}", {}), peers[f"tuned {method} reliable"]
            if "wall_s" not in reliable and "wall_s" in loosest \
                    and reliable.get("rtol") == loosest["rtol"]:
                reliable.update(wall_s=loosest["wall_s"], cpu_s=loosest["cpu_s"])
        groups = {"tuned": [f"tuned {m}" for m in scipy_peer.METHODS],
                  "reliable": [f"tuned {m} reliable" for m in scipy_peer.METHODS],
                  "explicit": [f"tuned {m}" for m in scipy_peer.EXPLICIT],
                  "plain": [f"plain {m}" for m in scipy_peer.METHODS]}
        for group, names in groups.items():
            best = _fastest(peers, names)
            row[f"fastest_{group}"] = best
            if best is not None:
                row[f"ratio_{group}"] = row["simulate"]["wall_s"] / peers[best]["wall_s"]
                row[f"ratio_{group}_cpu"] = row["simulate"]["cpu_s"] / peers[best]["cpu_s"]
                row[f"ratio_{group}_cold"] = (row["simulate"]["cold_wall_s"]
                                              / peers[best]["wall_s"])
                row[f"ratio_{group}_compiled"] = (row["compiled_engine"]["wall_s"]
                                                  / peers[best]["wall_s"])
        rows.append(row)
        print(f"  {label}: simulate {1e3 * row['simulate']['wall_s']:.1f} ms, "
              f"{row['fastest_tuned']} "
              f"{1e3 * peers[row['fastest_tuned']]['wall_s']:.1f} ms",
              file=sys.stderr, flush=True)
    return rows


def _cold(kwargs):
    """``simulate(**kwargs)`` with no loop kept from an earlier call: the design,
    the Diagram, its flattening and the C generation in the timing (the C is
    compiled once per machine and loaded from the disk cache)."""
    from decoupled.simulation import _native_loop

    _native_loop.cache_clear()
    return simulate(**kwargs)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _reproduce_once(tree: str | None) -> dict:
    env = dict(os.environ)
    if tree is not None:  # that source tree's package first on the path
        env["PYTHONPATH"] = os.pathsep.join([tree] + [p for p in [env.get("PYTHONPATH")] if p])
    with tempfile.TemporaryDirectory() as out:
        cpu0, wall0 = _children_cpu(), time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "decoupled", "reproduce", "--out", out,
                               "--quiet"], capture_output=True, text=True, env=env,
                              cwd=tree or None)
        return {"cpu_s": _children_cpu() - cpu0, "wall_s": time.perf_counter() - wall0,
                "exit_status": done.returncode, "load_average_1_min": os.getloadavg()[0]}


def _summary(runs: list[dict]) -> dict:
    return {"runs": runs, "cpu_s": statistics.median(r["cpu_s"] for r in runs),
            "wall_s": statistics.median(r["wall_s"] for r in runs),
            "all_rows_within_tolerance": all(r["exit_status"] == 0 for r in runs)}


def reproduce_runs(repeats: int, baseline: str | None = None) -> dict:
    """``reproduce``'s CPU and wall time; with ``baseline`` (a source tree),
    that tree's ``reproduce`` alternately with this one."""
    ours, theirs = [], []
    for _ in range(repeats):
        ours.append(_reproduce_once(None))
        if baseline:
            theirs.append(_reproduce_once(baseline))
    out = _summary(ours)
    out["workers"] = len(os.sched_getaffinity(0))
    if baseline:
        out["baseline"] = dict(_summary(theirs), tree=baseline)
    return out


def kr16(repeats: int) -> dict:
    """validate's arm run on each engine and the plain Drake script, interleaved:
    the simulation (AdvanceTo) and the whole run (loading, design, the loop,
    the engine's build, the simulation)."""
    from decoupled.validation import build_decoupled_loop, simulate_arm

    def ours(engine):
        start = time.perf_counter()
        loop = build_decoupled_loop("kr16_decoupled", "lqr", gains="3r")
        result = simulate_arm(loop=loop, engine=engine)
        return {"wall_s": result.wall_time, "whole_s": time.perf_counter() - start,
                "steps": result.steps, "engine": result.parameters["engine"],
                "derivative_evaluations": result.derivative_evaluations}

    def plain():
        start = time.perf_counter()
        return dict(plain_drake_arm.run(), whole_s=time.perf_counter() - start)

    runs = {"ours": lambda: ours("auto"), "compiled": lambda: ours("compiled"), "plain": plain}
    samples = {name: [] for name in runs}
    for run in runs.values():   # warm-up
        run()
    for _ in range(repeats):
        for name, run in runs.items():
            samples[name].append(run())
    out = {}
    for name, results in samples.items():
        out[name] = {"wall_s": statistics.median(r["wall_s"] for r in results),
                     "whole_s": statistics.median(r["whole_s"] for r in results),
                     "steps": results[-1]["steps"], "engine": results[-1].get("engine"),
                     "derivative_evaluations": results[-1]["derivative_evaluations"]}
    out["ratio"] = out["ours"]["wall_s"] / out["plain"]["wall_s"]
    out["ratio_compiled"] = out["compiled"]["wall_s"] / out["plain"]["wall_s"]
    out["ratio_whole"] = out["ours"]["whole_s"] / out["plain"]["whole_s"]
    return out


def _ms(seconds: float) -> str:
    return f"{1e3 * seconds:.1f} ms"


def markdown(data: dict) -> str:
    c, after = data["conditions"], data.get("conditions_after", data["conditions"])
    lines = ["# Speed", "",
             f"Generated by `benchmarks/speed.py` on {c['date']}: {c['processor']}, "
             f"{c['cpus']} CPUs, load average {_load(c)} at the start and {_load(after)} at "
             f"the end (1, 5, 15 min), Python {c['python']}, drake {c['drake']}, scipy "
             f"{c['scipy']}, matplotlib {c.get('matplotlib', '(not recorded)')}. "
             f"Medians of {data['repeats']} interleaved runs; in the first "
             "table a run is a batch of back-to-back calls of one function taking about "
             "50 ms, and its time per call is quoted.", "",
             "## One joint loop: `simulate()` against scipy's `solve_ivp`", "",
             "`simulate()` with its defaults (engine `auto`: the native engine where a C "
             "compiler is found, as here). *warm*: the loop's compiled form kept from the "
             "previous call with the same arguments, as the peers' coefficients are computed "
             "once outside their timing; *cold*: none kept (the design, the Diagram, its "
             "flattening and the C generation in every call; the C itself compiled once per "
             "machine); *compiled*: the compiled engine (Drake's Simulator on one C++ "
             "system, the default before the native engine) with the same steps. "
             "Peers (`solve_ivp`, Python right-hand side): tuned — float RHS, the two "
             "halves solved apart, atol scaled per state from a pilot solve made once, outside "
             "the timing; plain — numpy RHS, one solve across the switch, atol 1e-9. "
             "*loosest*: each method at the loosest rtol whose ISE, Joule and max torque are "
             f"within {LIMIT:g} of converged (the issue's rule: picked knowing the answer); "
             "*reliable*: the loosest rtol from which every tighter one of the scan is within "
             f"{LIMIT:g} too (what a user can pick without knowing it); *explicit*: RK45 and "
             "DOP853 only (at their loosest), the class of Drake's error-controlled "
             "integrators.", "",
             "| loop | `simulate()` warm / cold / compiled | steps | its largest error "
             "| fastest tuned, loosest | ratio | fastest tuned, reliable | ratio "
             "| fastest tuned explicit | ratio | fastest plain | ratio |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def peer(r, group):
        name = r.get(f"fastest_{group}")
        if name is None:
            return "none within the limit | –"
        p = r["peers"][name]
        cold = "" if f"ratio_{group}_cold" not in r else (
            f" (cold {r[f'ratio_{group}_cold']:.1f}×, compiled "
            f"{r[f'ratio_{group}_compiled']:.1f}×)")
        return (f"{name.split()[1]} {_ms(p['wall_s'])} (rtol {p['rtol']:.0e}, {p['nfev']} ev.) "
                f"| {r[f'ratio_{group}']:.1f}× / {r[f'ratio_{group}_cpu']:.1f}×{cold}")

    for r in data.get("rows", []):
        s = r["simulate"]
        worst = max(abs(e) for e in s["errors"].values())
        timing = _ms(s["wall_s"]) if "cold_wall_s" not in s else (
            f"{_ms(s['wall_s'])} / {_ms(s['cold_wall_s'])} / "
            f"{_ms(r['compiled_engine']['wall_s'])}")
        lines.append(
            f"| {r['row']} | {timing} | {s['steps']} ({s['derivative_evaluations']} "
            f"ev.) | {worst:.0e} | " + " | ".join(peer(r, g) for g in
                                                   ("tuned", "reliable", "explicit", "plain"))
            + " |")
    lines += ["", "ratio = `simulate()` (warm) time / the peer's, wall / CPU, and in "
              "parentheses the cold and compiled-engine wall-time ratios; ev. = derivative "
              "evaluations.", ""]
    scanned = [r for r in data.get("rows", []) if "LSODA" in r.get("tuned_scans", {})]
    if scanned:
        rtols = [e["rtol"] for e in scanned[0]["tuned_scans"]["LSODA"]
                 if 1e-8 * 0.99 <= e["rtol"] <= 1e-2 * 1.01]
        lines += ["### Tuned LSODA's largest error at each rtol", "",
                  "Its error does not fall steadily with the tolerance on these loops, so the "
                  "loosest passing rtol is partly luck.", "",
                  "| loop | " + " | ".join(f"{t:.0e}" for t in rtols) + " |",
                  "|---|" + "---|" * len(rtols)]
        for r in scanned:
            by = {e["rtol"]: e for e in r["tuned_scans"]["LSODA"]}
            cells = ["failed" if "failed" in by[t] else f"{by[t]['largest_error']:.0e}"
                     for t in rtols]
            lines.append(f"| {r['row']} | " + " | ".join(cells) + " |")
        methods = list(scanned[0]["tuned_scans"])
        lines += ["", f"### Every tuned method over the same {len(rtols)} rtols", "",
                  f"Settings within {LIMIT:g} / the reliable rtol (– if none) / the largest "
                  "error.", "",
                  "| loop | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
        for r in scanned:
            cells = []
            for method in methods:
                scan = [e for e in r["tuned_scans"][method] if e["rtol"] in rtols]
                good = [e for e in scan if "errors" in e and e["largest_error"] <= LIMIT]
                worst = max((e.get("largest_error", math.inf) for e in scan), default=math.nan)
                reliable = scipy_peer.reliable_tolerance(r["tuned_scans"][method], LIMIT)
                cells.append(f"{len(good)}/{len(scan)}, "
                             + ("–" if reliable is None else f"{reliable['rtol']:.0e}")
                             + (", failed" if math.isinf(worst) else f", {worst:.0e}"))
            lines.append(f"| {r['row']} | " + " | ".join(cells) + " |")
        lines.append("")
    rep = data.get("reproduce")
    lines += [] if rep is None else ["## `decoupled reproduce`", "",
              f"CPU {rep['cpu_s']:.1f} s (user + sys, every process), wall {rep['wall_s']:.1f} s, "
              f"{rep['workers']} workers; runs: "
              + ", ".join(f"{r['cpu_s']:.1f} s CPU / {r['wall_s']:.1f} s wall" for r in rep["runs"])
              + f"; all rows within tolerance: {rep['all_rows_within_tolerance']}."]
    if rep is not None and "baseline" in rep:
        b = rep["baseline"]
        lines += ["", f"Baseline `{b['tree']}`, run alternately with it: CPU {b['cpu_s']:.1f} s, "
                  f"wall {b['wall_s']:.1f} s; runs: "
                  + ", ".join(f"{r['cpu_s']:.1f} s / {r['wall_s']:.1f} s" for r in b["runs"])
                  + f"; all rows within tolerance: {b['all_rows_within_tolerance']}."]
    lines.append("")
    k = data.get("kr16")
    if k is None:
        return "\n".join(lines)
    lines += ["## KR 16, LQR on every actuator: validate's arm simulation vs plain Drake", "",
              "*simulation*: the integration alone (AdvanceTo, or the native engine's); "
              "*whole run*: loading the URDF, the design, the loop, the engine's build "
              "(flattening, the plant's tree and the C for the native engine; "
              "the C compiled once per machine) and the simulation.", "",
              "| | simulation | whole run | steps | derivative evaluations |",
              "|---|---|---|---|---|"]
    labels = {"ours": f"`validate --robot kr16 --controller lqr`, engine auto "
                      f"({k['ours']['engine']})",
              "compiled": "the same, engine compiled (the MultibodyPlant in Drake's Simulator)",
              "plain": "plain Drake script (benchmarks/plain_drake_arm.py)"}
    for name, label in labels.items():
        r = k[name]
        lines.append(f"| {label} | {_ms(r['wall_s'])} | {_ms(r['whole_s'])} | {r['steps']} | "
                     f"{r['derivative_evaluations']} |")
    lines += ["", f"simulation ratio to plain Drake: {k['ratio']:.2f}× (auto), "
              f"{k['ratio_compiled']:.2f}× (compiled); whole run: {k['ratio_whole']:.2f}×.", ""]
    return "\n".join(lines)


def _load(conditions) -> str:
    load = conditions.get("load_average_1_5_15_min")
    return "unknown" if load is None else "/".join(f"{v:.2f}" for v in load)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--reproduce-repeats", type=int, default=3)
    parser.add_argument("--baseline", metavar="TREE",
                        help="also time `reproduce` from this source tree, alternately")
    parser.add_argument("--only", choices=("loops", "kr16", "reproduce"), nargs="+",
                        help="run only these parts, keeping the others from STEM.json")
    parser.add_argument("--out", default=str(common.HERE / "speed"),
                        help="output stem: STEM.json and STEM.md")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.reproduce_repeats < 1:
        parser.error("repeats must be at least 1")
    parts = args.only or ("loops", "kr16", "reproduce")
    previous = pathlib.Path(args.out + ".json")
    data = json.loads(previous.read_text()) if args.only and previous.exists() else {}
    data.update(repeats=args.repeats, conditions=common.conditions())
    if "loops" in parts:
        data["rows"] = loop_rows(args.repeats)
    if "kr16" in parts:
        data["kr16"] = kr16(args.repeats)
    if "reproduce" in parts:
        data["reproduce"] = reproduce_runs(args.reproduce_repeats, args.baseline)
    data["conditions_after"] = common.conditions()
    write_text(args.out + ".json", json.dumps(data, indent=1))
    write_text(args.out + ".md", markdown(data))
    print(markdown(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
