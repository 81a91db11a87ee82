"""Validate the redesigns on the full multibody dynamics, for both robots and
all four controllers, and write figures and a summary.

    python experiments/validate_redesign.py --out results/validation

For each robot (2r, kr16) and controller (lead, lqr, mrac, twisting) it runs
:func:`decoupled.validation.validate` (redesigned arm, its double-integrator
prediction, the original arm, the computed-torque baseline on the original
arm) and writes

* ``<robot>_<controller>.png``: each actuator's tracking error and torque,
  redesigned vs original (see :mod:`decoupled.validation.plot`);
* ``summary.json``: every validation's ``to_dict()``;
* ``summary.md``: the tables below, every number computed here.

Options: ``--friction`` adds the paper's Section 4 friction (1 × the 2R
coefficients on the 2R arm, 30 × on the KR 16); ``--enforce-effort-limits``
clamps at the URDFs' effort limits; ``--robots``/``--controllers`` select.
Exit status 0 if every redesigned arm matched its prediction, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from decoupled.controllers import CONTROLLERS
from decoupled.errors import DecoupledError
from decoupled.fileio import make_folder, write_text
from decoupled.validation import validate
from decoupled.validation.plot import plot_validation

PAPER_FRICTION = {"2r": 1.0, "kr16": 30.0}


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument("--robots", nargs="+", default=["2r", "kr16"], choices=["2r", "kr16"])
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS),
                        choices=CONTROLLERS)
    parser.add_argument("--friction", action="store_true",
                        help="the paper's friction: 1x (2r) / 30x (kr16) the 2R coefficients")
    parser.add_argument("--enforce-effort-limits", action="store_true")
    parser.add_argument("--duration", type=float, default=1.0, help="tf (s)")
    return parser.parse_args(argv)


def markdown(validations) -> str:
    lines = ["# Redesigned vs original arm on the full multibody dynamics", ""]
    first = validations[0]
    s = first.settings
    lines += [f"Reference: every actuator 0 → 90° in {s['duration']:g} s (bang-bang), "
              f"gravity on, integrator {s['integrator']['scheme']} at accuracy "
              f"{s['integrator']['accuracy']}; effort limits "
              f"{'enforced' if s['enforce_effort_limits'] else 'lifted'}.", ""]
    lines += ["## Redesigned arm vs its double-integrator prediction", "",
              "| robot | controller | actuator | ISE (rad²·s) | Joule (N²·m²·s) | "
              "max τ (N·m) | rel. diff ISE | rel. diff Joule | rel. diff max τ |",
              "|---|---|---|---|---|---|---|---|---|"]
    for v in validations:
        for joint, diff in zip(v.decoupled.joints, v.differences("decoupled")):
            lines.append(f"| {v.robot} | {v.controller} | {joint.joint} | {joint.ise:.4g} | "
                         f"{joint.joule:.4g} | {joint.max_torque:.4g} | {diff['ise']:+.1e} | "
                         f"{diff['joule']:+.1e} | {diff['max_torque']:+.1e} |")
    lines += ["", "Largest |relative difference| per run: " + ", ".join(
        f"{v.robot}/{v.controller} {v.largest_difference:.1e}" for v in validations), ""]
    lines += ["## Original arm, same controllers (designed at its inertia at q = 0)", "",
              "| robot | controller | actuator | ISE (rad²·s) | Joule (N²·m²·s) | max τ (N·m) | "
              "ISE / redesigned | Joule / redesigned | vs own prediction: ISE | Joule |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for v in validations:
        if v.coupled.failure:
            lines.append(f"| {v.robot} | {v.controller} | all | run failed (see warnings) "
                         "| | | | | | |")
            continue
        for c, d, diff in zip(v.coupled.joints, v.decoupled.joints, v.differences("coupled")):
            lines.append(
                f"| {v.robot} | {v.controller} | {c.joint} | {c.ise:.4g} | {c.joule:.4g} | "
                f"{c.max_torque:.4g} | {_ratio(c.ise, d.ise)} | {_ratio(c.joule, d.joule)} | "
                f"{diff['ise']:+.2g} | {diff['joule']:+.2g} |")
    lines += ["", "## Torques the per-joint model leaves out, along the reference (max, N·m)",
              "", "| robot | arm | actuator | I·φ̈ | inertia/coupling | Coriolis/centrifugal | "
              "gravity |", "|---|---|---|---|---|---|---|"]
    seen = set()
    for v in validations:
        if v.robot in seen:
            continue
        seen.add(v.robot)
        for arm, rows in (("redesigned", v.reference_dynamics["decoupled"]),
                          ("original", v.reference_dynamics["coupled"])):
            for r in rows:
                lines.append(f"| {v.robot} | {arm} | {r['joint']} | {r['max_model_torque']:.4g} "
                             f"| {r['max_inertia_coupling_torque']:.3g} | "
                             f"{r['max_velocity_torque']:.3g} | {r['max_gravity_torque']:.3g} |")
    cts = [v for v in validations if v.computed_torque is not None]
    if cts:
        lines += ["", "## Computed torque on the original arm vs per-joint control",
                  "", "| robot | per-joint controller | CT ISE (rad²·s, per actuator) | "
                  "CT Joule (N²·m²·s) | CT eval (µs) | per-joint eval, all actuators (µs) | "
                  "CT sim (s, steps) | per-joint sim on redesign (s, steps) |",
                  "|---|---|---|---|---|---|---|---|"]
        for v in cts:
            ct = v.computed_torque
            if ct.run.failure:
                lines.append(f"| {v.robot} | {v.controller} | run failed (see warnings) | | "
                             f"{ct.evaluation.net * 1e6:.2f} | "
                             f"{ct.per_joint_evaluation.net * 1e6:.2f} | | |")
                continue
            lines.append(
                f"| {v.robot} | {v.controller} | "
                f"{', '.join(f'{j.ise:.2g}' for j in ct.run.joints)} | "
                f"{', '.join(f'{j.joule:.4g}' for j in ct.run.joints)} | "
                f"{ct.evaluation.net * 1e6:.2f} | {ct.per_joint_evaluation.net * 1e6:.2f} | "
                f"{ct.run.wall_time:.2f}, {ct.run.steps} | "
                f"{v.decoupled.wall_time:.2f}, {v.decoupled.steps} |")
        lines += ["", "Evaluation times are medians of one control-output evaluation after a "
                  "change of the estimated state, minus the time of that change alone."]
    warnings = [(v, w) for v in validations for w in v.warnings]
    if warnings:
        lines += ["", "## Warnings", ""]
        lines += [f"- {v.robot}/{v.controller}: {w}" for v, w in warnings]
    return "\n".join(lines) + "\n"


def _ratio(a: float, b: float) -> str:
    return f"{a / b:.3g}" if b > 0 and math.isfinite(a / b) else "—"


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        make_folder(args.out)
    except DecoupledError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    validations, documents, ok = [], [], True
    for robot in args.robots:
        for controller in args.controllers:
            friction = PAPER_FRICTION[robot] if args.friction else 0.0
            print(f"[{robot} {controller}] validating (friction scale {friction:g}) ...",
                  flush=True)
            start = time.perf_counter()
            try:
                v = validate(robot=robot, controller=controller, duration=args.duration,
                             friction_scale=friction, record=True,
                             enforce_effort_limits=args.enforce_effort_limits)
            except DecoupledError as e:
                print(f"[{robot} {controller}] error: {e}", file=sys.stderr, flush=True)
                ok = False
                continue
            figure = plot_validation(v, args.out / f"{robot}_{controller}.png")
            verdict = "matches" if v.matches_prediction else "DOES NOT match"
            print(f"[{robot} {controller}] {time.perf_counter() - start:.1f} s: redesigned "
                  f"arm {verdict} its prediction (largest |difference| "
                  f"{v.largest_difference:.1e}); wrote {figure}", flush=True)
            ok &= v.matches_prediction
            validations.append(v)
            documents.append(v.to_dict())
    if not validations:
        return 2
    write_text(args.out / "summary.json", json.dumps(documents, indent=2, allow_nan=False))
    write_text(args.out / "summary.md", markdown(validations))
    print(f"wrote {args.out / 'summary.md'} and {args.out / 'summary.json'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
