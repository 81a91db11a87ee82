"""``decoupled simulate``: one joint, one controller, any parameters.

``--robot`` picks the paper's gains and design inertia for that arm; every
parameter can be overridden. Exit status 0 on success, 2 on bad input, 1 if
the simulation diverged.
"""

from __future__ import annotations

import argparse
import json
import math
import textwrap

from decoupled import text
from decoupled.commands.options import (
    add_budget_arguments,
    add_controller_argument,
    add_controller_flags,
    add_engine_argument,
    add_robot_argument,
    apply_controller_flags,
)
from decoupled.stepping import DEFAULT_MAX_STEPS


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "simulate", help="simulate one decoupled joint under one controller",
        description="Simulate I θ̈ = u − τf(θ̇) tracking the bang-bang reference of eq. (18) "
        "under one controller and report ISE, Joule effect and maximum torque. "
        "--robot picks the paper's gains for that robot's joint; every parameter can be "
        "overridden.")
    add_robot_argument(parser, default="2r",
                       help="the robot whose paper gains and joint inertia to use: 2r (0.4 "
                       "kg·m²) or kr16 (the paper's 3R, 57.6 kg·m²); default 2r")
    add_controller_argument(parser, required=True, help="the joint's controller")
    joint = parser.add_argument_group("joint and reference")
    joint.add_argument("--inertia", type=float, metavar="KGM2",
                       help="true plant inertia, kg·m² (default: the robot's design inertia, "
                       "0.4 for 2r, 57.6 for kr16; the paper's Section 4 uses 0.5 / 72)")
    joint.add_argument("--design-inertia", type=float, metavar="KGM2",
                       help="the controller's model of the inertia, kg·m² (default: same as "
                       "--inertia)")
    joint.add_argument("--theta-0", type=float, default=0.0, metavar="RAD",
                       help="initial angle, rad (default 0)")
    joint.add_argument("--theta-f", type=float, default=math.pi / 2, metavar="RAD",
                       help="final angle, rad (default π/2)")
    joint.add_argument("--tf", type=float, default=1.0, metavar="S",
                       help="duration of the motion, s (default 1)")
    joint.add_argument("--friction-scale", type=float, default=0.0, metavar="X",
                       help="Stribeck friction as a multiple of the paper's 2R coefficients: "
                       "0 = none (default), 1 = 2R, 30 = the paper's 3R")
    add_controller_flags(parser)
    numerics = parser.add_argument_group("integration")
    numerics.add_argument("--integrator", metavar="SCHEME",
                          help="Drake integration scheme (default: the controller's, chosen "
                          "by the convergence study in benchmarks/convergence.md)")
    numerics.add_argument("--accuracy", type=float,
                          help="target accuracy with error control (default: the controller's)")
    numerics.add_argument("--fixed-step", type=float, metavar="S",
                          help="integrate with this fixed step instead of error control")
    add_budget_arguments(numerics, max_steps=DEFAULT_MAX_STEPS)
    add_engine_argument(numerics,
                        help="auto (default): native where a C compiler is found, else "
                        "compiled; native: the loop's equations as machine code, "
                        "integrated by Drake's integrators rewritten in C; compiled: the "
                        "equations as one C++ system run by Drake's Simulator; diagram: "
                        "Drake's Simulator on the loop's Diagram itself. The same steps "
                        "and numbers on every engine; only the time differs")
    output = parser.add_argument_group("output")
    output.add_argument("--json", action="store_true",
                        help="print one JSON object instead of a summary")
    output.add_argument("--plot", metavar="FILE",
                        help="save tracking and torque over time (PNG, SVG or PDF)")
    output.add_argument("--csv", metavar="FILE",
                        help="save every integrator step as CSV: t (s), θd, θ, e = θ − θd "
                        "(rad), τ (N·m)")
    return parser


def controller_parameters(arm, args):
    """The arm's parameters for ``args.controller`` with the flags applied."""
    return apply_controller_flags(arm.controller(args.controller), args)


def run(args) -> int:
    from decoupled.fileio import FIGURE_SUFFIXES, check_output_path
    from decoupled.integration import default_integration
    from decoupled.scenarios import paper_ise_step, robot
    from decoupled.simulation import default_simulator_config, fixed_step_config, simulate
    from decoupled.systems.friction import friction_from_scale
    from decoupled.trajectory import BangBangProfile

    if args.plot:
        check_output_path(args.plot, FIGURE_SUFFIXES)
    if args.csv:
        check_output_path(args.csv, (".csv",))
    arm = robot(args.robot).gains
    parameters = controller_parameters(arm, args)
    inertia = arm.design_inertia if args.inertia is None else args.inertia
    design_inertia = inertia if args.design_inertia is None else args.design_inertia
    profile = BangBangProfile(theta_0=args.theta_0, theta_f=args.theta_f, t_f=args.tf)
    config = None  # the controller's default (decoupled.integration)
    if args.fixed_step is not None:
        config = fixed_step_config(args.fixed_step, args.integrator or "runge_kutta3")
    elif args.integrator is not None or args.accuracy is not None:
        own = default_integration(args.controller)
        config = default_simulator_config(accuracy=own.accuracy if args.accuracy is None
                                          else args.accuracy)
        config.integration_scheme = args.integrator or own.scheme
    if config is not None:
        _check_scheme(config.integration_scheme)
    result = simulate(controller=parameters, plant_inertia=inertia,
                      design_inertia=design_inertia, profile=profile,
                      friction=friction_from_scale(args.friction_scale),
                      config=config, paper_step=paper_ise_step(args.controller),
                      record=bool(args.plot or args.csv), engine=args.engine,
                      max_steps=args.max_steps, max_wall_time=args.max_wall_time)
    if args.plot:
        _plot(result, profile, inertia, args)
    if args.csv:
        _write_csv(result, args.csv)
    if args.json:
        document = {"robot": args.robot, **result.to_dict()}
        document["parameters"]["friction_scale"] = args.friction_scale
        print(json.dumps(document, indent=2))
    else:
        print(summary(result, args))
    return 0


def _check_scheme(scheme: str):
    from pydrake.systems.analysis import GetIntegrationSchemes

    from decoupled.errors import InputError

    if scheme not in GetIntegrationSchemes():
        raise InputError(f"unknown integrator {scheme!r}; Drake offers "
                         + ", ".join(GetIntegrationSchemes()))


def _plot(result, profile, inertia, args):
    from decoupled.plotting import plot_tracking

    trace = result.trace
    ideal = profile.torque(inertia, trace.time)
    p = result.parameters
    friction = "" if p["friction"] is None else f", friction × {args.friction_scale:g}"
    design = textwrap.fill(f"{text.items(p['controller_parameters'], digits=4)}; gains "
                           f"{text.items(p['gains'], digits=4)}", width=100)
    title = (f"{args.controller} on the {args.robot} joint: I = {inertia:g} kg·m², designed for "
             f"{p['design_inertia']:g} kg·m²{friction}\n{design}")
    plot_tracking(trace, title=title, path=args.plot, ideal_torque=ideal)


CSV_COLUMNS = ("t_s", "theta_desired_rad", "theta_rad", "error_rad", "torque_Nm")


def _write_csv(result, path) -> None:
    """Every integrator step: t (s), θd, θ, e = θ − θd (rad), τ (N·m)."""
    import csv
    import io

    from decoupled.fileio import write_text

    trace = result.trace
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for row in zip(trace.time, trace.theta_desired, trace.theta, trace.error, trace.control,
                   strict=True):
        writer.writerow(f"{x:.17g}" for x in row)
    write_text(path, buffer.getvalue())


def summary(result, args) -> str:
    p = result.parameters
    integ = p["integrator"]
    how = (f"accuracy {integ['accuracy']:g}" if integ["error_control"]
           else f"fixed step {integ['max_step_size']:g} s")
    lines = [
        f"{result.controller} controller on the {args.robot} joint",
        f"  plant inertia    {p['inertia']:g} kg·m²  (controller designed for "
        f"{p['design_inertia']:g} kg·m²)",
        f"  reference        {p['theta_0']:g} → {p['theta_f']:.6g} rad "
        f"({math.degrees(p['theta_f'] - p['theta_0']):.4g}° travel) in {p['tf']:g} s, "
        "bang-bang eq. (18)",
        "  friction         "
        f"{'none' if p['friction'] is None else f'Stribeck × {args.friction_scale:g}'}",
        "  parameters       " + text.items(p["controller_parameters"]),
        "  design gains     " + text.items(p["gains"]),
        f"  ISE              {result.ise:.6g} rad²·s  (paper's column ∫e²dt / h with "
        f"h = {result.paper_step:g} s: {result.ise_paper:.6g})"
        + ("; below the integrator's resolution: an ISE cannot be negative, the tracking "
           "error is too small for this accuracy (--accuracy, --fixed-step)"
           if result.ise_below_resolution else ""),
        f"  Joule effect     {result.joule:.6g} N²·m²·s",
        f"  max |torque|     {result.max_torque:.6g} N·m",
        f"  final error      {result.final_error:.3g} rad",
        f"  integrator       {integ['scheme']}, {how}: {result.steps} steps, "
        f"{result.wall_time * 1e3:.0f} ms ({result.parameters['engine']} engine)",
    ]
    return "\n".join(lines)

