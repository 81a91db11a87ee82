"""Command-line options shared by the commands, read from one place: the
robots (:data:`decoupled.scenarios.ROBOTS`) and every controller's flags
(:data:`decoupled.controllers.REGISTRY`)."""

from __future__ import annotations

import argparse
import math

from decoupled import controllers
from decoupled.errors import InputError


def robot_name(value: str) -> str:
    """argparse type: a bundled robot's canonical name ("3r" -> "kr16")."""
    from decoupled.scenarios import robot

    try:
        return robot(value).name
    except InputError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def robot_names() -> str:
    from decoupled.scenarios import ROBOTS

    return "|".join(ROBOTS)


def add_robot_argument(parser, *, default: str | None, help: str) -> None:
    parser.add_argument("--robot", type=robot_name, default=default, metavar=robot_names(),
                        help=help)


def add_controller_argument(parser, **kwargs) -> None:
    parser.add_argument("--controller", type=str.lower, choices=controllers.CONTROLLERS,
                        **kwargs)


def add_controller_flags(parser) -> None:
    """One argument group per controller with its spec's flags."""
    for spec in controllers.REGISTRY.values():
        group = parser.add_argument_group(spec.title)
        for flag in spec.flags:
            n = len(flag.fields)
            group.add_argument(flag.option, dest=flag.key,
                               type=str if flag.choices else float,
                               nargs=n if n > 1 else None, choices=flag.choices,
                               metavar=(flag.metavar if n > 1 else flag.metavar[0])
                               if flag.metavar and not flag.choices else None,
                               help=flag.help)


def controller_flag_values(args) -> dict:
    """Every controller flag given on the command line: key -> value."""
    return {key: getattr(args, key) for key in controllers.all_flags()
            if getattr(args, key, None) is not None}


def apply_controller_flags(parameters, args):
    """``parameters`` with the flags of their controller applied; InputError
    naming any flag given that belongs to another controller."""
    return controllers.spec_of(parameters).with_overrides(parameters,
                                                          controller_flag_values(args))


def add_budget_arguments(group, *, max_steps: int) -> None:
    """--max-steps and --max-wall-time: when a run is given up."""
    from decoupled.stepping import DEFAULT_MAX_WALL_TIME

    group.add_argument("--max-steps", type=int, default=max_steps, metavar="N",
                       help=f"integrator steps a run may take before it is given up "
                       f"(default {max_steps})")
    group.add_argument("--max-wall-time", type=float, default=DEFAULT_MAX_WALL_TIME,
                       metavar="S", help="wall time a run may take before it is given up, s "
                       f"(default {DEFAULT_MAX_WALL_TIME:g}; inf for none)")


def add_engine_argument(group, *, help: str) -> None:
    """--engine auto|native|compiled|diagram (decoupled.engines), default auto."""
    group.add_argument("--engine", choices=("auto", "native", "compiled", "diagram"),
                       default="auto", help=help)


def add_arm_motion_arguments(group, *, horizon_help: str) -> None:
    """--theta-f (rad, one for all or one per actuator), its alias --targets
    (deg), --tf (alias --duration) and --horizon: an arm's reference motion in
    its actuator coordinates (read back with :func:`final_positions`)."""
    group.add_argument("--theta-f", type=float, nargs="+", metavar="RAD",
                       help="final actuator positions φf (rad), one for all or one per "
                       "actuator (default π/2)")
    group.add_argument("--targets", type=float, nargs="+", metavar="DEG",
                       help="φf in degrees (alias of --theta-f)")
    group.add_argument("--tf", "--duration", dest="tf", type=float, default=1.0,
                       metavar="S", help="duration of the bang-bang motion, s (default 1)")
    group.add_argument("--horizon", type=float, metavar="S", help=horizon_help)


def final_positions(args):
    """φf in rad from --theta-f or --targets (deg), or None; InputError for both."""
    if args.targets is not None and args.theta_f is not None:
        raise InputError("give --theta-f (rad) or --targets (deg), not both")
    return args.theta_f if args.targets is None else [math.radians(t) for t in args.targets]
