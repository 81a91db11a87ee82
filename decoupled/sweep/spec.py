"""What a sweep runs: the spec, read from YAML with Drake's typed loader.

A spec file (``decoupled sweep SPEC.yaml``) is read by
``pydrake.common.yaml.yaml_load_typed`` into :class:`SweepSpec`, Drake's
scenario convention::

    loop: joint                  # joint (one joint) or arm (validate's multibody arm)
    robot: 2r                    # whose paper gains (and design inertia / bundled models)
    controllers: [lqr, mrac]     # compared on the same samples
    parameters:                  # each fixed (a number or a word) or varied
      design_inertia: 0.4
      friction_scale: 1
      plant_inertia: !Uniform {min: 0.3, max: 0.7}    # or "uniform:0.3:0.7"
    samples: 1000                # Monte Carlo samples (only with random parameters)
    seed: 0

Distributions: :mod:`decoupled.sweep.distributions`; parameter names:
:mod:`decoupled.sweep.parameters`. Grids (and value lists) are crossed with
each other, and with the Monte Carlo samples if there are random
parameters; every controller runs the same points and samples.
:func:`check_spec` refuses a bad spec with an InputError that names the
field, and refuses what would be ignored or overridden too: samples without
a random parameter, a parameter given twice, an option that does not apply
to the loop or engine (:func:`run_options`), a model that is not
dynamically decoupled without ``allow_coupled``.

A model given as a relative path is relative to the working directory (as
on the command line); the checked spec holds its absolute path, so the
``spec.yaml`` a sweep writes runs from anywhere.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the fields' types.
import dataclasses
import math
import os
from pathlib import Path

from decoupled import controllers
from decoupled.errors import InputError
from decoupled.stepping import DEFAULT_MAX_WALL_TIME
from decoupled.sweep import parameters as registry
from decoupled.sweep.distributions import (
    DISTRIBUTIONS,
    Choices,
    Gaussian,
    Grid,
    LogNormal,
    Uniform,
    Values,
    looks_like_distribution,
    parse_distribution,
)

#: A parameter's value in a spec: fixed (a number or a word) or a distribution.
ParameterValue = float | str | Uniform | Gaussian | LogNormal | Grid | Values | Choices

ENGINES = ("auto", "batched", "simulate")

#: The batched engine's options: given, they make engine "auto" batched.
BATCHED_OPTIONS = ("steps", "tolerance", "max_steps")

#: Engine "auto" runs a controller batched where a batch of its runs (a
#: chunk's) holds at least this many, through ``simulate`` (native) where it
#: holds fewer: about where the two cost the same CPU (README, Engines; with
#: 2 workers a controller's runs make two batches). A native ``simulate``
#: costs 7–19 ms of CPU a run whatever the law, mostly building its loop; a
#: batch costs its steps whatever its size, and the twisting and PID laws
#: need many.
BATCHED_FROM = {"lead": 160, "lqr": 50, "mrac": 80, "twisting": 750, "pid": 400}
DEFAULT_BATCHED_FROM = 160

DEFAULT_TOLERANCE = 2e-4
DEFAULT_MAX_STEPS = 1 << 17

#: The batched engine's first step count per run (steps over tf) for each
#: controller: where the paper's joints, 0.3–0.7 kg·m² with the paper's
#: friction, come within the default tolerance after one doubling. Other
#: controllers start at DEFAULT_FIRST_STEPS.
FIRST_STEPS = {"lead": 4096, "lqr": 2048, "mrac": 1024, "twisting": 8192, "pid": 2048}
DEFAULT_FIRST_STEPS = 2048



@dataclasses.dataclass
class SweepSpec:
    """A sweep (see the module docstring).

    Attributes:
        loop: "joint" (one decoupled joint, as ``decoupled simulate``) or
            "arm" (every actuator of a multibody arm, as ``decoupled validate``).
        robot: "2r" or "kr16": the paper gains the controllers start from;
            for the joint loop also the default design inertia, for the arm
            the default model (its redesign).
        controllers: registered controller names.
        parameters: name -> a fixed value or a distribution.
        samples: Monte Carlo samples (needed, and used, only with random
            parameters).
        seed: of the Monte Carlo draws.
        engine: joint loop only: "batched" (many runs per Drake simulation,
            fixed steps refined per run until converged), "simulate" (one
            ``decoupled.simulation.simulate`` per run) or "auto" (the
            default: per controller, whichever is the faster for the runs of
            it a chunk holds; see :func:`resolve_engine`,
            :func:`controller_engines`). The checked spec's ``engines`` say
            which runs each controller.
        steps: the batched engine's first step count per run (a power of
            two; 0: the controller's default).
        tolerance: the batched engine refines a run's steps until its
            metrics change by less than this (relative) when the steps double.
        max_steps: the most steps a run may be given before it is reported
            as not converged (the batched engine).
        max_wall_time: engine simulate and the arm loop: the wall-time
            budget of each run (s; inf: none), as ``simulate
            --max-wall-time``. The batched engine has none: its runs share
            one fixed-step simulation, bounded by ``max_steps``.
        allow_coupled: the arm loop: run models that fail the decoupling
            check too, as ``validate --allow-coupled`` (the controllers are
            designed for their inertias at q = 0). Without it such a model is
            refused, except the original of ``robot`` (the arm its redesign
            is compared with, as ``validate --robot`` runs it).
    """

    loop: str = "joint"
    robot: str = "2r"
    controllers: list[str] = dataclasses.field(default_factory=lambda: ["lqr"])
    parameters: dict[str, ParameterValue] = dataclasses.field(default_factory=dict)
    samples: int = 1
    seed: int = 0
    engine: str = "auto"
    steps: int = 0
    tolerance: float = DEFAULT_TOLERANCE
    max_steps: int = DEFAULT_MAX_STEPS
    max_wall_time: float = DEFAULT_MAX_WALL_TIME
    allow_coupled: bool = False


#: The options after ``seed``; which apply depends on the loop and engine.
OPTIONS = ("engine", "steps", "tolerance", "max_steps", "max_wall_time", "allow_coupled")


def run_options(spec: SweepSpec) -> tuple[str, ...]:
    """The options (of :data:`OPTIONS`) that apply to ``spec``'s loop and
    engine: the others must keep their defaults and are not written."""
    if spec.loop == "arm":
        return ("max_wall_time", "allow_coupled")
    if spec.engine == "simulate":
        return ("engine", "max_wall_time")
    if spec.engine == "auto":   # each option at its default (resolve_engine)
        return ("engine",)
    return ("engine", "steps", "tolerance", "max_steps")


@dataclasses.dataclass(frozen=True)
class Axis:
    """One parameter of a checked spec.

    Attributes:
        parameter: what it is.
        value: the fixed value, or None.
        distribution: how it varies, or None.
    """

    parameter: registry.Parameter
    value: object = None
    distribution: object = None

    @property
    def name(self) -> str:
        return self.parameter.name

    @property
    def random(self) -> bool:
        return self.distribution is not None and self.distribution.random

    @property
    def grid(self) -> bool:
        return self.distribution is not None and not self.distribution.random

    def applies_to(self, controller: str) -> bool:
        return self.parameter.controller in (None, controller)

    def describe(self) -> dict:
        if self.distribution is None:
            return {"fixed": self.value}
        return {"vary": self.distribution.text(), "random": self.random}


@dataclasses.dataclass(frozen=True)
class CheckedSpec:
    """A spec with every name resolved and every value checked; ``spec`` is
    the normalised spec (canonical names, distributions parsed)."""

    spec: SweepSpec
    robot: str
    controllers: tuple[str, ...]
    axes: tuple[Axis, ...]
    #: The arm models run although they fail the decoupling check.
    coupled: tuple[str, ...] = ()
    #: The joint loop: (controller, "batched" or "simulate"), the engine that
    #: runs each controller (engine "auto" resolved per controller, for
    #: chunks of MAX_BATCH runs; :func:`decoupled.sweep.run_sweep` resolves it
    #: again for the chunks it cuts).
    engines: tuple[tuple[str, str], ...] = ()

    @property
    def loop(self) -> str:
        return self.spec.loop

    @property
    def random(self) -> bool:
        return any(a.random for a in self.axes)

    @property
    def samples(self) -> int:
        return self.spec.samples if self.random else 1

    def axis(self, name: str) -> Axis | None:
        return next((a for a in self.axes if a.name == name), None)

    def describe(self) -> dict:
        auto = {"engines": dict(self.engines)} if self.spec.engine == "auto" and \
            self.engines else {}
        return {"loop": self.loop, "robot": self.robot, "controllers": list(self.controllers),
                "parameters": {a.name: a.describe() for a in self.axes},
                "samples": self.samples, "seed": self.spec.seed,
                **{k: getattr(self.spec, k) for k in run_options(self.spec)}, **auto}

    def to_yaml(self) -> str:
        """The spec as YAML that :func:`load_spec` reads back to the same
        sweep: the options that apply only (and ``steps`` only when set)."""
        from pydrake.common.yaml import yaml_dump_typed

        text = yaml_dump_typed(self.spec)
        keep = set(run_options(self.spec)) - ({"steps"} if not self.spec.steps else set())
        dropped = tuple(f"{k}:" for k in OPTIONS if k not in keep)
        return "".join(line for line in text.splitlines(keepends=True)
                       if not line.startswith(dropped))  # each a one-line scalar


def load_spec(path) -> SweepSpec:
    """The spec in the YAML file ``path``; InputError for an unreadable file
    or one that does not fit :class:`SweepSpec` (naming the field)."""
    from pydrake.common.yaml import yaml_load_typed

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"cannot read sweep spec {path}: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise InputError(f"cannot read sweep spec {path}: not a text file") from None
    try:
        spec = yaml_load_typed(schema=SweepSpec, data=text)
    except Exception as e:  # yaml.YAMLError, RuntimeError, ValueError from the loader
        raise InputError(f"{path}: {_yaml_message(e)}") from None
    if spec is None or not isinstance(spec, SweepSpec):
        raise InputError(f"{path}: not a sweep spec (expected a YAML mapping)")
    twice = _repeated_key(text)
    if twice is not None:  # the loader would keep the last one silently
        raise InputError(f"{path}: {twice} is given twice")
    single = _scalar_controllers(text)
    if single is not None:  # the loader would read "controllers: lqr" as ['l', 'q', 'r']
        spec.controllers = [name.strip() for name in single.split(",") if name.strip()]
    return spec


def options_in(path) -> frozenset:
    """The options (:data:`OPTIONS`) the spec file ``path`` names, at any
    value: the command line takes them as given, as it takes its flags
    (``tolerance: 2e-4``, the default, still makes engine "auto" batched)."""
    import yaml

    try:
        root = yaml.compose(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return frozenset()   # load_spec reports it
    if not isinstance(root, yaml.MappingNode):
        return frozenset()
    return frozenset(key.value for key, _ in root.value if key.value in OPTIONS)


def _scalar_controllers(text: str) -> str | None:
    """The value of a top-level ``controllers:`` given as one word (or a
    comma-separated list) instead of a YAML list, else None."""
    import yaml

    root = yaml.compose(text)
    if not isinstance(root, yaml.MappingNode):
        return None
    for key, value in root.value:
        if key.value == "controllers" and isinstance(value, yaml.ScalarNode):
            return value.value
    return None


def _repeated_key(text: str) -> str | None:
    """A key given twice at the top level or under ``parameters`` (as
    "parameters: plant_inertia"), else None."""
    import yaml

    def repeated(node):
        seen = set()
        for key, _ in node.value:
            if isinstance(key, yaml.ScalarNode):
                if key.value in seen:
                    return key.value
                seen.add(key.value)
        return None

    root = yaml.compose(text)
    if not isinstance(root, yaml.MappingNode):
        return None
    if (key := repeated(root)) is not None:
        return key
    for key, value in root.value:
        if key.value == "parameters" and isinstance(value, yaml.MappingNode):
            name = repeated(value)
            if name is not None:
                return f"parameters: {name}"
    return None


def _yaml_message(error: Exception) -> str:
    text = " ".join(str(error).split())
    if "did not match any of the allowed type options" in text:
        tag = text.split("'")[1] if "'" in text else "?"
        field = text.split("for '")[1].split("'")[0] if "for '" in text else "?"
        return (f"{field}: unknown distribution tag !{tag}; use one of "
                + ", ".join(f"!{d.__name__}" for d in DISTRIBUTIONS))
    if "were unknown to the schema" in text:
        return "unknown field " + text.split("The fields ")[1].split(" were")[0].strip("[]")
    return text


def check_spec(spec: SweepSpec, labels: dict | None = None,
               given=frozenset()) -> CheckedSpec:
    """``spec`` resolved and checked; InputError naming the first bad field.

    ``labels`` maps a field or parameter name to what the message should
    call it instead (the command line passes its flags: ``"tf": "--tf"``);
    ``given`` names the options given explicitly, refused if they do not
    apply even at their default value.
    """
    from decoupled.scenarios import robot as bundled_robot

    labels = labels or {}

    def label(name):
        return labels.get(name, name)

    if spec.loop not in registry.LOOPS:
        raise InputError(f"{label('loop')}: unknown loop {spec.loop!r}; choose one of "
                         + ", ".join(registry.LOOPS))
    robot = bundled_robot(spec.robot).name
    names = list(spec.controllers) if isinstance(spec.controllers, list) else []
    if not names:
        raise InputError(f"{label('controllers')}: name at least one controller; choose from "
                         + ", ".join(controllers.CONTROLLERS))
    resolved = []
    for name in names:
        try:
            resolved.append(controllers.spec(name).name)
        except InputError as e:
            raise InputError(f"{label('controllers')}: {e}") from None
    if len(set(resolved)) != len(resolved):
        raise InputError(f"{label('controllers')}: a controller is named twice")
    if spec.engine not in ENGINES:
        raise InputError(f"{label('engine')}: unknown engine {spec.engine!r}; choose one of "
                         + ", ".join(ENGINES))
    if spec.loop == "joint":
        _check_auto_options(spec, label, given)
        spec = dataclasses.replace(spec, engine=resolve_engine(spec, given))
    if spec.loop == "joint" and spec.engine == "batched":
        for name in resolved:
            if not _has_batched_law(name):
                raise InputError(f"{label('controllers')}: the {name} controller has no "
                                 "batched law; sweep it with engine: simulate (--engine "
                                 "simulate)")
    _check_counts(spec, label)
    _check_options(spec, label, given)
    axes = []
    for key, value in spec.parameters.items():
        axis = _axis(key, value, spec.loop, label(key))
        if axis.parameter.controller and axis.parameter.controller not in resolved:
            raise InputError(f"{label(key)}: a parameter of the {axis.parameter.controller} "
                             f"controller, which is not among the controllers "
                             f"({', '.join(resolved)})")
        if any(a.name == axis.name for a in axes):
            raise InputError(f"{axis.name}: given twice (also as {key!r})")
        axes.append(axis)
    names_given = {a.name for a in axes}
    if {"plant_inertia", "inertia_ratio"} <= names_given:
        raise InputError("inertia_ratio: give plant_inertia or inertia_ratio, not both")
    _check_lead_gain(axes, label)
    if spec.samples != 1 and not any(a.random for a in axes):
        raise InputError(f"{label('samples')}: {spec.samples} Monte Carlo samples need a "
                         "random parameter (uniform, normal or lognormal); grids and value "
                         "lists run each point once, and a run with the same parameters "
                         "gives the same numbers")
    coupled = ()
    if spec.loop == "arm":
        axes, coupled = _check_models(axes, robot, spec.allow_coupled, label("model"))
    normalized = dataclasses.replace(
        spec, robot=robot, controllers=list(resolved),
        parameters={a.name: a.value if a.distribution is None else a.distribution
                    for a in axes})
    checked = CheckedSpec(spec=normalized, robot=robot, controllers=tuple(resolved),
                          axes=tuple(axes), coupled=coupled)
    if spec.loop != "joint":
        return checked
    return dataclasses.replace(checked, engines=controller_engines(checked))


def resolve_engine(spec: SweepSpec, given=frozenset()) -> str:
    """``spec``'s joint-loop engine once its options are read: "auto"
    becomes "batched" if a batched option (:data:`BATCHED_OPTIONS`) is given
    or set, "simulate" if ``max_wall_time`` is; otherwise it stays "auto"
    (see :func:`controller_engines`)."""
    if spec.engine != "auto":
        return spec.engine
    if any(_option_set(spec, name, given) for name in BATCHED_OPTIONS):
        return "batched"
    if _option_set(spec, "max_wall_time", given):
        return "simulate"
    return "auto"


def _option_set(spec: SweepSpec, name: str, given) -> bool:
    return name in given or getattr(spec, name) != getattr(SweepSpec(), name)


def _check_auto_options(spec: SweepSpec, label, given) -> None:
    """Under engine "auto", a batched option and a wall-time budget ask for
    different engines: refused, naming both, rather than blaming an engine
    that was never asked for."""
    if spec.engine != "auto" or not _option_set(spec, "max_wall_time", given):
        return
    batched = next((n for n in BATCHED_OPTIONS if _option_set(spec, n, given)), None)
    if batched is not None:
        raise InputError(f"{label(batched)} and {label('max_wall_time')} ask for different "
                         f"engines: {label(batched)} is the batched engine's option, "
                         f"{label('max_wall_time')} engine simulate's; give one of them, or "
                         f"choose the engine with {label('engine')}")


def _has_batched_law(name: str) -> bool:
    return type(controllers.spec(name)).batched is not controllers.ControllerSpec.batched


#: The most runs a batched chunk holds (``decoupled.sweep.runner``).
MAX_BATCH = 1024


def controller_engines(checked: CheckedSpec, batch: int | dict = MAX_BATCH, design=None
                       ) -> tuple[tuple[str, str], ...]:
    """(controller, engine) for each controller of a joint-loop sweep: its
    engine, or for "auto" "batched" where a batch of its runs — all of them,
    at most ``batch`` (the chunk size, or per controller a mapping) — holds
    :data:`BATCHED_FROM` runs or more, and "simulate" (one native
    ``simulate()`` a run) where it holds fewer and a C compiler is found;
    "batched" without one; "simulate" always for a controller without a
    batched law. A batch costs its steps whatever its size, a ``simulate()``
    its run. ``design``: the sweep's SweepDesign, if made already."""
    engine = checked.spec.engine
    if engine != "auto":
        return tuple((name, engine) for name in checked.controllers)
    from decoupled.engines import check_engine
    from decoupled.simulation import default_simulator_config
    from decoupled.sweep.design import SweepDesign

    native = check_engine("auto", default_simulator_config()) == "native"
    if design is None:
        design = SweepDesign(checked)
    runs = {name: stop - start for name, start, stop in design.controller_ranges()}
    size = batch if isinstance(batch, dict) else dict.fromkeys(runs, batch)

    def engine_of(name):
        if not _has_batched_law(name):
            return "simulate"
        if not native:
            return "batched"
        # A controller a resumed folder's sizes do not name: that sweep is another.
        return "batched" if min(runs[name], size.get(name, MAX_BATCH)) >= BATCHED_FROM.get(
            name, DEFAULT_BATCHED_FROM) else "simulate"
    return tuple((name, engine_of(name)) for name in checked.controllers)


def _check_lead_gain(axes, label) -> None:
    """lead_gain with a lead_rule that can be "textbook", which computes K0
    itself (as ``simulate --lead-rule textbook --lead-gain`` is refused)."""
    by_name = {a.name: a for a in axes}
    rule, gain = by_name.get("lead_rule"), by_name.get("lead_gain")
    if rule is None or gain is None:
        return
    rules = [rule.value] if rule.distribution is None else \
        list(getattr(rule.distribution, "values", []))
    if "textbook" in rules:
        raise InputError(f"{label('lead_gain')}: does not apply to the textbook lead rule, "
                         "which computes K0 from the crossover, the phase lead and the design "
                         "inertia; sweep the paper rule alone to vary it")


def _check_counts(spec: SweepSpec, label):
    def whole(name, value, low):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise InputError(f"{label(name)}: must be a whole number >= {low}, got {value!r}")

    whole("samples", spec.samples, 1)
    whole("seed", spec.seed, 0)
    whole("steps", spec.steps, 0)
    whole("max_steps", spec.max_steps, 2)
    for name in ("steps", "max_steps"):
        value = getattr(spec, name)
        if value and value & (value - 1):
            raise InputError(f"{label(name)}: must be a power of two (so that steps land on "
                             f"tf/2), got {value}")
    if spec.steps > spec.max_steps:
        raise InputError(f"{label('steps')}: {spec.steps} is above {label('max_steps')} "
                         f"{spec.max_steps}")
    if not (isinstance(spec.tolerance, (int, float)) and math.isfinite(spec.tolerance)
            and 0 < spec.tolerance < 1):
        raise InputError(f"{label('tolerance')}: must be in (0, 1), got {spec.tolerance!r}")
    wall = spec.max_wall_time
    if isinstance(wall, bool) or not isinstance(wall, (int, float)) or not wall > 0:
        raise InputError(f"{label('max_wall_time')}: must be a positive number of seconds "
                         f"(inf: no budget), got {wall!r}")
    if not isinstance(spec.allow_coupled, bool):
        raise InputError(f"{label('allow_coupled')}: must be true or false, got "
                         f"{spec.allow_coupled!r}")


def _check_options(spec: SweepSpec, label, given):
    """An option that does not apply to the loop or engine must keep its
    default (it would be ignored)."""
    applies = run_options(spec)
    engine = ("the arm loop" if spec.loop == "arm" else
              "engine simulate" if spec.engine == "simulate" else "the batched engine")
    why = {"engine": "the arm loop has one engine, validate's multibody simulation",
           "steps": "only the batched engine has fixed steps; the others control the error",
           "tolerance": "only the batched engine refines its steps",
           "max_steps": "only the batched engine has a budget of fixed steps",
           "max_wall_time": "its runs share one fixed-step simulation, bounded by "
                            f"{label('max_steps')}; engine simulate and the arm loop have "
                            "a per-run wall-time budget",
           "allow_coupled": "the joint loop has no multibody model to check"}
    for name in OPTIONS:
        if name not in applies and _option_set(spec, name, given):
            where = "the joint loop" if name == "allow_coupled" else engine
            raise InputError(f"{label(name)} does not apply to {where}: {why[name]}")


def _axis(key: str, value, loop: str, label: str) -> Axis:
    p = registry.parameter(key, loop)
    if isinstance(value, str) and (looks_like_distribution(value)
                                   or (not p.text and ":" in value)):
        value = parse_distribution(value, label)
    if isinstance(value, DISTRIBUTIONS):
        value.check(label)
        if p.text != isinstance(value, Choices):
            kind = "words" if p.text else "numbers"
            raise InputError(f"{label}: takes {kind}, got {value.text()}")
        if not p.text:
            p.check_distribution(value, label)
        if isinstance(value, (Values, Choices)) and len(value.values) == 1:
            return Axis(p, value=value.points()[0])  # one value is a fixed value
        return Axis(p, distribution=value)
    if isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    p.check_value(value, label)
    return Axis(p, value=value)


def _check_models(axes, robot: str, allow_coupled: bool, label: str):
    """(The axes with each model file as an absolute path, the models that
    fail the decoupling check but are run). Every model of an arm sweep must
    load, and be dynamically decoupled unless ``allow_coupled`` or it is
    the robot's original: validate's rule and its refusal
    (:func:`decoupled.validation.arm_loop.not_decoupled_error`)."""
    from decoupled.decoupling import check_decoupling
    from decoupled.models.bundled import BUNDLED_MODELS
    from decoupled.models.loading import load_model, resolve_path
    from decoupled.scenarios import robot as bundled_robot
    from decoupled.validation.arm_loop import not_decoupled_error
    from decoupled.validation.compare import DEFAULT_CHECK_SAMPLES

    axis = next((a for a in axes if a.name == "model"), None)
    models = ([bundled_robot(robot).decoupled] if axis is None else
              [axis.value] if axis.distribution is None else axis.distribution.points())
    absolute = {}
    coupled = []
    original = os.path.realpath(resolve_path(bundled_robot(robot).original))
    for model in models:
        try:
            path = resolve_path(model)
            absolute[model] = model if model in BUNDLED_MODELS else os.path.abspath(path)
            loaded = load_model(absolute[model])
            report = check_decoupling(loaded.plant, loaded.actuator_map,
                                      samples=DEFAULT_CHECK_SAMPLES)
        except InputError as e:
            raise InputError(f"{label}: {e}") from None
        if not report.decoupled:
            if not allow_coupled and os.path.realpath(path) != original:
                raise InputError(f"{label}: {not_decoupled_error(loaded, report)}") from None
            coupled.append(absolute[model])
    if axis is not None:
        if axis.distribution is None:
            axis = dataclasses.replace(axis, value=absolute[axis.value])
        else:
            axis = dataclasses.replace(axis, distribution=Choices(
                values=[absolute[m] for m in axis.distribution.points()]))
        axes = [axis if a.name == "model" else a for a in axes]
    return axes, tuple(coupled)
