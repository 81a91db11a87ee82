"""``decoupled sweep``: many runs of one joint or of a multibody arm, into a table.

Either a spec file (``decoupled sweep SPEC.yaml --out DIR``, see
:mod:`decoupled.sweep.spec`) or the same from flags::

    decoupled sweep --controller lqr,mrac --vary plant_inertia=uniform:0.3:0.7 \\
        --samples 1000 --seed 0 --design-inertia 0.4 --friction-scale 1 --out DIR

Exit status 0 when the sweep completed (runs that diverged are rows of the
table, not errors), 2 on a bad spec (before anything is written), 130 on
Ctrl-C and 143 on SIGTERM (the finished chunks stay; ``--resume`` finishes
the sweep).
"""

from __future__ import annotations

import argparse
import math
import signal

from decoupled.commands.options import add_controller_flags, add_robot_argument
from decoupled.errors import InputError

#: simulate's joint flags -> sweep parameter names.
_JOINT_FLAGS = {"inertia": "plant_inertia", "design_inertia": "design_inertia",
                "theta_0": "theta_0", "theta_f": "theta_f", "tf": "tf",
                "friction_scale": "friction_scale"}

#: Flags that are fields of the spec (SweepSpec) of the same name.
_SPEC_FLAGS = ("loop", "robot", "controller", "samples", "seed", "engine", "steps",
               "tolerance", "max_steps", "max_wall_time")


def add_parser(subparsers) -> argparse.ArgumentParser:
    from decoupled.stepping import DEFAULT_MAX_WALL_TIME
    from decoupled.sweep.spec import (
        BATCHED_FROM,
        DEFAULT_FIRST_STEPS,
        DEFAULT_MAX_STEPS,
        DEFAULT_TOLERANCE,
        ENGINES,
        FIRST_STEPS,
    )

    parser = subparsers.add_parser(
        "sweep", help="many runs (grids, Monte Carlo) of the joint loop or the arm into a "
        "Parquet table",
        description="Run a sweep — controllers compared on the same grid points and Monte "
        "Carlo samples of any parameters — and write DIR/results.parquet (one row per run: "
        "every parameter, ise, ise_paper, joule, max_torque, steps, wall time, status), "
        "chunk by chunk, and robustness figures in DIR/figures. Give a spec file, or the "
        "sweep as flags. Distributions: uniform:LO:HI, normal:MEAN:SD[:LO:HI], "
        "lognormal:MU:SIGMA[:LO:HI], grid:LO:HI:N, loggrid:LO:HI:N, values:A,B,...")
    parser.add_argument("spec", nargs="?", metavar="SPEC.yaml",
                        help="the sweep as YAML (see experiments/sweeps/); or use the flags")
    run = parser.add_argument_group("running")
    run.add_argument("--out", required=True, metavar="DIR", help="output folder")
    run.add_argument("--workers", type=int, metavar="N",
                     help="local worker processes (default: one per CPU); with --scheduler, "
                     "the workers the chunks are cut for (default: the cluster's)")
    run.add_argument("--scheduler", metavar="ADDRESS",
                     help="run on a Dask cluster: its scheduler's address, e.g. "
                     "tcp://10.0.0.5:8786 (needs dask[distributed])")
    run.add_argument("--resume", action="store_true",
                     help="finish the sweep in --out, skipping the chunks on disk")
    run.add_argument("--chunk-size", type=int, metavar="N",
                     help="runs per chunk (a task, and a file of results; a joint sweep's "
                     "chunk holds one controller's runs; default: a batched controller's "
                     "runs split evenly over the workers, 16 to 1024 a chunk; otherwise "
                     "about four chunks per worker, 1 to 64 runs each)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--no-figures", action="store_true", help="do not draw the figures")

    sweep = parser.add_argument_group("the sweep, as flags (instead of SPEC.yaml)")
    sweep.add_argument("--loop", choices=("joint", "arm"),
                       help="joint (default): one decoupled joint; arm: every actuator of "
                       "a multibody arm, as validate")
    add_robot_argument(sweep, default=None,
                       help="whose paper gains (and design inertia, or bundled model); "
                       "default 2r")
    sweep.add_argument("--controller", type=_names, metavar="NAME[,NAME...]",
                       help="controllers to compare (default lqr)")
    sweep.add_argument("--vary", action="append", default=[], metavar="NAME=DIST",
                       help="a parameter and how it varies, e.g. plant_inertia=grid:0.2:1.2:11 "
                       "(repeatable, one per parameter)")
    sweep.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help="a fixed parameter, e.g. payload_mass=10 (repeatable, one per "
                       "parameter)")
    sweep.add_argument("--samples", type=int, metavar="N",
                       help="Monte Carlo samples of the random parameters (default 1; needs "
                       "a uniform, normal or lognormal parameter)")
    sweep.add_argument("--seed", type=int, metavar="N",
                       help="seed of the Monte Carlo draws (default 0)")
    sweep.add_argument("--allow-coupled", action="store_true",
                       help="arm: run models that fail the decoupling check too (controllers "
                       "designed for their inertias at q = 0), as validate --allow-coupled; "
                       "also with SPEC.yaml")
    sweep.add_argument("--max-wall-time", type=float, metavar="S",
                       help="engine simulate and the arm: wall time a run may take before it "
                       f"is given up, s (default {DEFAULT_MAX_WALL_TIME:g}; inf for none). "
                       "The batched engine has no per-run wall-time budget: its runs share "
                       "one fixed-step simulation, bounded by --max-steps")
    batched = parser.add_argument_group("the joint loop's engines")
    batched.add_argument("--engine", choices=ENGINES,
                         help="batched: a chunk's runs in one fixed-step Drake simulation, "
                         "steps doubled until converged (fastest for many runs of the "
                         "smooth controllers); simulate: one simulate() per run (error "
                         "control, 7-19 ms of CPU a run on the native engine); auto "
                         "(default): each controller batched where a chunk holds enough "
                         "of its runs ("
                         + ", ".join(f"{name} {n}" for name, n in BATCHED_FROM.items())
                         + "), else through simulate() where a C compiler is found; "
                         "batched if a batched option is given, simulate with "
                         "--max-wall-time")
    first = ", ".join(f"{name} {n}" for name, n in FIRST_STEPS.items())
    batched.add_argument("--steps", type=int, metavar="N",
                         help="batched: first steps per run, a power of two (default per "
                         f"controller: {first}; others {DEFAULT_FIRST_STEPS})")
    batched.add_argument("--tolerance", type=float, metavar="R",
                         help="batched: relative change of ISE, Joule and max torque at "
                         f"which doubling the steps stops (default {DEFAULT_TOLERANCE:g})")
    batched.add_argument("--max-steps", type=int, metavar="N",
                         help="batched: most steps a run may be given, a power of two; a run "
                         "not converged by then is reported unconverged (default "
                         f"{DEFAULT_MAX_STEPS})")
    joint = parser.add_argument_group("fixed parameters (simulate's flags)")
    joint.add_argument("--inertia", type=float, metavar="KGM2", help="plant inertia, kg·m²")
    joint.add_argument("--design-inertia", type=float, metavar="KGM2",
                       help="the controller's model of the inertia, kg·m²")
    joint.add_argument("--theta-0", type=float, metavar="RAD", help="initial angle, rad")
    joint.add_argument("--theta-f", type=float, metavar="RAD", help="final angle, rad")
    joint.add_argument("--tf", type=float, metavar="S", help="duration of the motion, s")
    joint.add_argument("--friction-scale", type=float, metavar="X",
                       help="Stribeck friction × the paper's 2R coefficients")
    add_controller_flags(parser)
    return parser


def _names(text: str) -> list[str]:
    return [n.strip().lower() for n in text.split(",") if n.strip()]


def _pair(text: str, option: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise InputError(f"{option} {text!r}: expected NAME=VALUE")
    return name.strip(), value.strip()


def _scalar(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def _option(key: str) -> str:
    return "--" + key.replace("_", "-")


def spec_from_args(args):
    """(The SweepSpec that the flags describe, or the file's; what the
    messages call its fields and parameters; the options given explicitly).

    A parameter may come from one flag only: given twice (``--vary`` twice,
    ``--inertia`` and ``--vary plant_inertia=...``, ``--set`` and ``--vary``)
    it is refused, naming both.
    """
    from decoupled import controllers
    from decoupled.sweep.parameters import ALIASES
    from decoupled.sweep.spec import SweepSpec, load_spec, options_in

    given = [k for k in _SPEC_FLAGS if getattr(args, k, None) is not None]
    given += [k for k in (*_JOINT_FLAGS, *controllers.all_flags())
              if getattr(args, k, None) is not None]
    if args.vary or args.set:
        given.append("vary/set")
    if args.spec:
        if given:
            raise InputError(f"give the sweep as {args.spec} or as flags, not both (also "
                             f"given: {', '.join(_option(g) for g in given)})")
        spec = load_spec(args.spec)
        named = options_in(args.spec)
        if not args.allow_coupled:
            return spec, {}, named
        spec.allow_coupled = True
        return spec, {"allow_coupled": "--allow-coupled"}, named | {"allow_coupled"}
    spec = SweepSpec()
    labels = {key: _option(key) for key in _SPEC_FLAGS if key != "controller"}
    labels.update(controllers="--controller", allow_coupled="--allow-coupled")
    for key in _SPEC_FLAGS:
        if key != "controller" and getattr(args, key, None) is not None:
            setattr(spec, key, getattr(args, key))
    if args.controller is not None:
        spec.controllers = args.controller
    spec.allow_coupled = args.allow_coupled
    parameters = {}

    def put(name, value, label):
        canonical = ALIASES.get(name, name)
        if canonical in parameters:
            raise InputError(f"{canonical}: given twice, by {labels[canonical]} and {label}; "
                             "give each parameter once")
        parameters[canonical] = value
        labels[canonical] = label

    for flag, name in _JOINT_FLAGS.items():
        if getattr(args, flag, None) is not None:
            put(name, getattr(args, flag), _option(flag))
    for key, (_, flag) in controllers.all_flags().items():
        value = getattr(args, key, None)
        if value is None:
            continue
        values = value if isinstance(value, list) else [value]
        if len(flag.fields) == 1:
            put(key, values[0], flag.option)
        else:
            for field, v in zip(flag.fields, values, strict=True):
                put(field, v, f"{flag.option} ({field})")
    for option, texts in (("--set", args.set), ("--vary", args.vary)):
        for text in texts:
            name, value = _pair(text, option)
            put(name, _scalar(value), f"{option} {name}")
    spec.parameters = parameters
    explicit = frozenset(k for k in _SPEC_FLAGS if getattr(args, k, None) is not None)
    if args.allow_coupled:
        explicit |= {"allow_coupled"}
    return spec, labels, explicit


def _runs(n: int) -> str:
    return f"{n} run{'' if n == 1 else 's'}"


def _engines(outcome) -> str:
    """The joint loop's engines in words: "engine batched", or per
    controller "lqr batched, twisting simulate"; "" for the arm."""
    engines = dict(outcome.engines)
    if len(set(engines.values())) == 1:
        return f"engine {next(iter(engines.values()))}"
    return ", ".join(f"{name} {engine}" for name, engine in engines.items())


def summary(outcome, *, scheduler: bool, engine: str = "") -> str:
    """The line the command prints when the sweep is complete (with the
    joint loop's engines, ``engine``)."""
    counts = ", ".join(f"{n} {status}" for status, n in sorted(outcome.statuses.items()))
    table = f"{_runs(outcome.runs)} ({counts})"
    if outcome.ran == 0:
        return f"nothing left to run: {table} already in {outcome.folder} -> {outcome.results}"
    where = "on the Dask cluster" if scheduler else \
        f"on {outcome.workers} worker{'' if outcome.workers == 1 else 's'}"
    rate = f"{outcome.ran / outcome.wall_time if outcome.wall_time > 0 else math.inf:.3g}"
    rate += " run/s" if rate == "1" else " runs/s"
    if engine:
        rate += f", {engine}"
    timing = f"in {outcome.wall_time:.1f} s {where} ({rate})"
    if outcome.ran == outcome.runs:
        return f"{table} {timing} -> {outcome.results}"
    kept = outcome.runs - outcome.ran
    return (f"{table}: {outcome.ran} ran now {timing}, {kept} {'was' if kept == 1 else 'were'} "
            f"on disk already -> {outcome.results}")


def run(args) -> int:
    from decoupled.cli import Terminated, say
    from decoupled.sweep.runner import MANIFEST, run_sweep
    from decoupled.sweep.spec import check_spec

    spec, labels, explicit = spec_from_args(args)
    checked = check_spec(spec, labels, explicit)
    try:
        outcome = run_sweep(checked, args.out, workers=args.workers, scheduler=args.scheduler,
                            resume=args.resume, chunk_size=args.chunk_size,
                            progress=not args.no_progress)
    except (KeyboardInterrupt, Terminated) as e:
        # The CLI's words and statuses for Ctrl-C and SIGTERM, on one line with
        # what is left and how to finish.
        terminated = isinstance(e, Terminated)
        word = "terminated" if terminated else "interrupted"
        line = word
        from pathlib import Path

        if (Path(args.out) / MANIFEST).is_file():
            line += (f"; the finished chunks are in {args.out}: rerun with --resume to "
                     "finish the sweep")
        say("sweep", line)
        return 128 + (signal.SIGTERM if terminated else signal.SIGINT)
    figures = []
    if not args.no_figures:
        from decoupled.sweep.figures import draw_figures

        figures = draw_figures(outcome.folder)
    print(summary(outcome, scheduler=args.scheduler is not None, engine=_engines(outcome)))
    for path in figures:
        print(f"  figure {path}")
    return 0
