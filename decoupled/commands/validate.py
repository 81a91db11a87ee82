"""``decoupled validate``: the redesigned arm vs the original in closed loop.

Runs one kind of per-joint controller on every actuator of the redesigned
model and of its original counterpart (full multibody dynamics, gravity on),
compares each actuator with the double-integrator prediction, and adds a
computed-torque baseline on the original arm. See
:mod:`decoupled.validation.compare`.

Exit status 0 if the redesigned arm matches its prediction within the
tolerance, 1 if it does not, 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import math

from decoupled.controllers import CONTROLLERS
from decoupled.validation.compare import DEFAULT_TOLERANCE, METRICS, ROBOTS

_UNITS = {"ise": "rad²·s", "joule": "N²·m²·s", "max_torque": "N·m"}
_HEADERS = {"ise": "ISE", "joule": "Joule", "max_torque": "max |τ|"}


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "validate", help="closed loop on the full dynamics: redesigned vs original arm",
        description="Drive every actuator of the redesigned arm and of the original one "
        "with its own per-joint controller on the full multibody dynamics (gravity, "
        "Coriolis and centrifugal terms), compare with the double-integrator prediction, "
        "and run a computed-torque baseline on the original arm. Exit status 0: the "
        "redesigned arm matches its prediction within the tolerance; 1: it does not; "
        "2: bad input.")
    parser.add_argument("--robot", default="2r", choices=sorted(ROBOTS),
                        help="2r (2r_decoupled vs 2r_coupled, paper 2R gains) or kr16 "
                        "(kr16_decoupled vs kr16_original, paper 3R gains); default 2r")
    parser.add_argument("--controller", default="lqr", choices=CONTROLLERS,
                        help="per-joint controller on every actuator (default lqr)")
    parser.add_argument("--targets", type=float, nargs="+", metavar="DEG",
                        help="final actuator positions φf (deg), one for all or one per "
                        "actuator, in each arm's actuator coordinates (default 90)")
    parser.add_argument("--duration", type=float, default=1.0, metavar="S",
                        help="duration tf of the bang-bang motion (s, default 1)")
    parser.add_argument("--horizon", type=float, metavar="S",
                        help="simulated time over which metrics are taken (s, default tf)")
    parser.add_argument("--friction-scale", type=float, default=0.0, metavar="X",
                        help="Stribeck friction at every actuator, X times the paper's 2R "
                        "coefficients (default 0: none; the paper uses 1 for 2R, 30 for 3R)")
    parser.add_argument("--enforce-effort-limits", action="store_true",
                        help="clamp the actuation at the URDFs' effort limits (default: "
                        "lifted, like the double-integrator model; exceedances are "
                        "reported either way)")
    parser.add_argument("--no-computed-torque", action="store_true",
                        help="skip the computed-torque baseline")
    parser.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE, metavar="R",
                        help="allowed relative difference between the redesigned arm and "
                        f"its prediction (default {DEFAULT_TOLERANCE:g})")
    parser.add_argument("--plot", metavar="FILE",
                        help="write a figure of each actuator's tracking error and torque "
                        "(.png, .svg or .pdf)")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object instead of tables")
    return parser


def run(args) -> int:
    from decoupled.fileio import FIGURE_SUFFIXES, check_output_path
    from decoupled.validation.compare import validate

    if args.plot:  # before the run, which takes seconds
        check_output_path(args.plot, FIGURE_SUFFIXES)
    targets = None if args.targets is None else [math.radians(t) for t in args.targets]
    validation = validate(robot=args.robot, controller=args.controller, targets=targets,
                          duration=args.duration, horizon=args.horizon,
                          friction_scale=args.friction_scale,
                          enforce_effort_limits=args.enforce_effort_limits,
                          computed_torque=not args.no_computed_torque,
                          tolerance=args.tolerance, record=bool(args.plot))
    if args.plot:
        from decoupled.validation.plot import plot_validation

        plot_validation(validation, args.plot)
    if args.json:
        document = validation.to_dict()
        if args.plot:
            document["plot"] = str(args.plot)
        print(json.dumps(document, indent=2, allow_nan=False))
    else:
        print(summary(validation))
        if args.plot:
            print(f"\nfigure: {args.plot}")
    return 0 if validation.matches_prediction else 1


def summary(validation) -> str:
    """Readable tables: per actuator the redesigned arm (multibody and
    prediction), the original arm (multibody and its own prediction) and the
    computed-torque baseline; what the per-joint model leaves out; the cost of
    a control evaluation; warnings."""
    v = validation
    s = v.settings
    ref = v.decoupled_reference
    targets = ", ".join(f"{math.degrees(x):g}" for x in ref.targets)
    initial = ", ".join(f"{math.degrees(x):g}" for x in ref.initial)
    friction = ("none" if s["friction"] is None
                else f"Stribeck, {s['friction_scale']:g} x the paper's 2R coefficients")
    lines = [
        f"{v.robot}: {v.decoupled.model} (redesigned) vs {v.coupled.model} (original), "
        f"{v.controller} on every actuator",
        f"gains: {v.decoupled_design.rule}",
        f"reference: φ ({initial}) -> ({targets}) deg in {ref.duration:g} s, in each arm's "
        f"actuator coordinates; metrics over [0, {s['horizon']:g}] s",
        f"friction: {friction}; effort limits "
        f"{'enforced' if s['enforce_effort_limits'] else 'lifted (exceedances reported)'}; "
        f"integrator {s['integrator']['scheme']}, accuracy {s['integrator']['accuracy']}",
        "",
    ]
    header = f"  {'':<38}" + "".join(f"{_HEADERS[m] + ' (' + _UNITS[m] + ')':>22}"
                                     for m in METRICS)
    d_diff = v.differences("decoupled")
    c_diff = v.differences("coupled")
    ct = v.computed_torque
    for i in range(len(v.decoupled.joints)):
        d, c = v.decoupled.joints[i], v.coupled.joints[i]
        lines.append(f"actuator {i + 1}: {d.joint} (redesigned, I = "
                     f"{v.decoupled_design.inertias[i]:.4g} kg·m²) | {c.joint} (original, "
                     f"I(q = 0) = {v.coupled_design.inertias[i]:.4g} kg·m²)")
        lines.append(header)
        lines.append(_row("redesigned, multibody", d))
        lines.append(_row("redesigned, double integrator", v.prediction[i]))
        lines.append(_difference_row("relative difference", d_diff[i]))
        lines.append(_row("original, multibody", c))
        lines.append(_row("original, double integrator at I(q=0)", v.coupled_prediction[i]))
        lines.append(_difference_row("relative difference", c_diff[i]))
        if ct is not None:
            lines.append(_row("original, computed torque", ct.run.joints[i]))
        lines.append("")
    verdict = "yes" if v.matches_prediction else "NO"
    lines.append(f"redesigned arm matches its double-integrator prediction within "
                 f"{v.tolerance:.3g}: {verdict} (largest |relative difference| "
                 f"{v.largest_difference:.2e})")
    lines += ["", "what the per-joint model I·φ̈ leaves out along the reference "
              "(max |τ|, N·m):",
              f"  {'actuator':<28}{'I·φ̈':>12}{'inertia/coupling':>18}"
              f"{'Coriolis/centrif.':>19}{'gravity':>12}"]
    for label, rows in (("redesigned", v.reference_dynamics["decoupled"]),
                        ("original", v.reference_dynamics["coupled"])):
        for row in rows:
            lines.append(f"  {label + ' ' + row['joint']:<28}"
                         f"{row['max_model_torque']:>12.4g}"
                         f"{row['max_inertia_coupling_torque']:>18.4g}"
                         f"{row['max_velocity_torque']:>19.4g}"
                         f"{row['max_gravity_torque']:>12.4g}")
    if ct is not None:
        e, p = ct.evaluation, ct.per_joint_evaluation
        kp = ", ".join(f"{x:.4g}" for x in ct.kp)
        kd = ", ".join(f"{x:.4g}" for x in ct.kd)
        lines += ["", f"computed torque (Drake InverseDynamicsController on {ct.run.model}; "
                  f"kp = ({kp}) 1/s², kd = ({kd}) 1/s):",
                  f"  one control evaluation: {e.net * 1e6:.2f} µs (median {e.median * 1e6:.2f}"
                  f" µs incl. {e.overhead * 1e6:.2f} µs to set the input; {e.samples} samples)",
                  f"  {v.controller} on all {len(v.decoupled.joints)} actuators: "
                  f"{p.net * 1e6:.2f} µs (median {p.median * 1e6:.2f} µs incl. "
                  f"{p.overhead * 1e6:.2f} µs)",
                  f"  simulation: computed torque {_cost(ct.run)}; {v.controller} on the "
                  f"redesigned arm {_cost(v.decoupled)}; on the original arm "
                  f"{_cost(v.coupled)}"]
    if v.warnings:
        lines += ["", "warnings:"] + [f"  {w}" for w in v.warnings]
    return "\n".join(lines)


def _cost(run) -> str:
    if run.failure:
        return "failed (see warnings)"
    return f"{run.wall_time:.3f} s ({run.steps} steps)"


def _row(label: str, result) -> str:
    return f"  {label:<38}" + "".join(_number(getattr(result, m), ">22.5g") for m in METRICS)


def _difference_row(label: str, row: dict) -> str:
    return f"    {label:<36}" + "".join(_number(row[m], ">+22.2e") for m in METRICS)


def _number(value: float, spec: str) -> str:
    if math.isnan(value):
        return f"{'(run failed)':>22}"
    return format(value, spec)
