"""Validate the redesigns on the full multibody dynamics, for both robots and
every controller (lead, LQR, MRAC, twisting, PID), and write figures and a summary.

    python experiments/validate_redesign.py --out results/validation

For each robot (2r, kr16) and controller (lead, lqr, mrac, twisting, pid) it runs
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
import sys
import time
from pathlib import Path

from decoupled.controllers import CONTROLLERS
from decoupled.errors import DecoupledError
from decoupled.fileio import make_folder, write_text
from decoupled.scenarios import ROBOTS, arm
from decoupled.validation import ValidationOptions, validate
from decoupled.validation.plot import plot_validation
from decoupled.validation.report import markdown


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=list(ROBOTS))
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS),
                        choices=CONTROLLERS)
    parser.add_argument("--friction", action="store_true",
                        help="the paper's friction: 1x (2r) / 30x (kr16) the 2R coefficients")
    parser.add_argument("--enforce-effort-limits", action="store_true")
    parser.add_argument("--tf", "--duration", dest="tf", type=float, default=1.0,
                        help="duration of the motion, s (default 1)")
    parser.add_argument("--timing", action="store_true",
                        help="also time one control evaluation of each controller")
    return parser.parse_args(argv)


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
            friction = arm(robot).friction_scale if args.friction else 0.0
            print(f"[{robot} {controller}] validating (friction scale {friction:g}) ...",
                  flush=True)
            start = time.perf_counter()
            options = ValidationOptions(controller=controller, tf=args.tf,
                                        friction_scale=friction, record=True,
                                        timing=args.timing,
                                        enforce_effort_limits=args.enforce_effort_limits)
            try:
                v = validate(robot=robot, options=options)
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
