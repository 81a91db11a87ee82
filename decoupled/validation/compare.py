"""Redesigned vs original arm in closed loop, against the double-integrator model.

:func:`validate` runs one controller kind, on every actuator, three ways:

* ``decoupled``: on the full multibody dynamics of the redesigned arm;
* ``prediction``: the project's one-joint :func:`decoupled.simulation.simulate`
  per actuator, a double integrator of that actuator's inertia with the same
  controller, reference, friction and integrator — what the paper's tables
  assume. On a decoupled arm the two must agree;
* ``coupled``: on the full dynamics of the original arm, with controllers
  designed the same way for its inertias at q = 0 (and
  ``coupled_prediction``, the double integrators of those inertias), so the
  effect of gravity and coupling shows as the difference;

plus a computed-torque baseline on the original arm
(:mod:`decoupled.validation.computed_torque`) with its cost per control
evaluation against the per-joint controllers'. Targets are in each arm's own
actuator coordinates φ = T q: both arms' motors make the same bang-bang
moves, which on the KR 16 are different joint motions (the redesign's third
motor turns link 3's absolute angle, the original's its relative angle).

Differences are relative, (x − p) / max(|p|, floor). The floor is what the
integrator resolves: with r = 10 × its accuracy (1e-5 by default), an rms
tracking error of r · |φf − φ0| for ISE, (r · |φf − φ0|)² · horizon (rad²·s),
and a torque of r · I|a| for max |τ| (squared, times the horizon, for Joule).
So an ISE that is zero up to the integrator on both sides (MRAC with an
exact inertia estimate: both ≈ 1e-15 rad²·s, an rms error of 3e-8 rad) does
not count as a difference, while every ISE the paper's controllers produce
(≥ 1e-9 rad²·s) is held to the full relative tolerance.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from decoupled.controllers import CONTROLLERS
from decoupled.decoupling import check_decoupling
from decoupled.errors import InputError, ModelError, SimulationError
from decoupled.models.loading import load_model
from decoupled.simulation import (SimulationResult, default_simulator_config,
                                  integrator_description, simulate)
from decoupled.systems.friction import StribeckParameters, friction_from_scale
from decoupled.validation.arm_diagram import as_model
from decoupled.validation.arm_loop import build_arm_loop
from decoupled.validation.computed_torque import ComputedTorqueLoop, default_gains
from decoupled.validation.design import ArmDesign, design_controllers, resolve_arm
from decoupled.validation.dynamics import reference_torques
from decoupled.validation.reference import DEFAULT_DURATION, ArmReference, arm_reference
from decoupled.validation.run import DEFAULT_MAX_STEPS, ArmResult, json_number, simulate_arm
from decoupled.validation.timing import (DEFAULT_SAMPLES, EvaluationTime, evaluation_time,
                                         per_joint_evaluation_time)

METRICS = ("ise", "joule", "max_torque")
DEFAULT_TOLERANCE = 0.01
"""The decoupled arm must match its double-integrator prediction within 1 %."""

RESOLUTION = 10.0
"""The floor's multiple of the integrator's accuracy."""


@dataclasses.dataclass(frozen=True)
class RobotPair:
    """A redesigned model, its original counterpart, and whose paper gains to use."""

    name: str
    decoupled: str
    coupled: str
    arm: str


ROBOTS = {
    "2r": RobotPair("2r", decoupled="2r_decoupled", coupled="2r_coupled", arm="2r"),
    "kr16": RobotPair("kr16", decoupled="kr16_decoupled", coupled="kr16_original", arm="3r"),
}


def robot_pair(name: str) -> RobotPair:
    try:
        return ROBOTS[str(name).lower()]
    except KeyError:
        raise InputError(f"unknown robot {name!r}; choose one of {', '.join(ROBOTS)}") from None


@dataclasses.dataclass(frozen=True)
class ComputedTorqueResult:
    """The computed-torque baseline on the original arm.

    Attributes:
        run: its closed-loop run (metrics, torques, wall time).
        kp, kd: joint gains (1/s², 1/s).
        evaluation: cost of one InverseDynamicsController evaluation.
        per_joint_evaluation: cost of one step of the per-joint controllers
            (all actuators) on the redesigned arm.
    """

    run: ArmResult
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    evaluation: EvaluationTime
    per_joint_evaluation: EvaluationTime

    def to_dict(self, per_joint_run: ArmResult) -> dict:
        """The run's :meth:`ArmResult.to_dict`, the gains, the evaluation
        times and both simulations' cost."""
        return {
            **self.run.to_dict(),
            "kp": list(self.kp), "kd": list(self.kd),
            "gain_rule": "critically damped, kp = w^2, kd = 2 w, w = sqrt(K1/I) of the "
                         "paper's LQR at each actuator's nominal inertia",
            "evaluation_us": self.evaluation.to_dict(),
            "per_joint_evaluation_us": self.per_joint_evaluation.to_dict(),
            "evaluation_ratio": self.evaluation.net / self.per_joint_evaluation.net
            if self.per_joint_evaluation.net > 0 else None,
            "simulation": {"computed_torque": _run_cost(self.run),
                           "per_joint_on_redesigned_arm": _run_cost(per_joint_run)},
        }


def _run_cost(run: ArmResult) -> dict:
    return {"wall_time": json_number(run.wall_time), "steps": run.steps,
            "derivative_evaluations": run.derivative_evaluations, "failure": run.failure}


@dataclasses.dataclass(frozen=True)
class Validation:
    """Everything :func:`validate` measured; see the module docstring."""

    robot: str
    controller: str
    decoupled_reference: ArmReference
    coupled_reference: ArmReference
    decoupled_design: ArmDesign
    coupled_design: ArmDesign
    decoupled: ArmResult
    coupled: ArmResult
    prediction: tuple[SimulationResult, ...]
    coupled_prediction: tuple[SimulationResult, ...]
    floors: dict
    coupled_floors: dict
    reference_dynamics: dict
    computed_torque: ComputedTorqueResult | None
    tolerance: float
    settings: dict

    def differences(self, which: str = "decoupled") -> list[dict]:
        """Per actuator, (x − p)/max(|p|, floor) for each metric: the
        decoupled arm against ``prediction`` ("decoupled"), or the coupled one
        against ``coupled_prediction`` ("coupled")."""
        run, predictions, floors = {
            "decoupled": (self.decoupled, self.prediction, self.floors),
            "coupled": (self.coupled, self.coupled_prediction, self.coupled_floors),
        }[which]
        rows = []
        for i, (joint, p) in enumerate(zip(run.joints, predictions)):
            row = {"joint": joint.joint}
            for m in METRICS:
                row[m] = relative_difference(getattr(joint, m), getattr(p, m), floors[m][i])
            rows.append(row)
        return rows

    def _json_differences(self, which: str) -> list[dict]:
        return [{k: json_number(v) for k, v in row.items()} for row in self.differences(which)]

    @property
    def largest_difference(self) -> float:
        """max |difference| of the decoupled arm from its prediction."""
        return float(max(abs(row[m]) for row in self.differences() for m in METRICS))

    @property
    def warnings(self) -> tuple[str, ...]:
        """Every limit a run exceeded and every run that failed, in words,
        each prefixed with its run: "redesigned", "original" or "computed torque"."""
        runs = [("redesigned", self.decoupled), ("original", self.coupled)]
        if self.computed_torque is not None:
            runs.append(("computed torque", self.computed_torque.run))
        out = []
        for label, run in runs:
            out += [f"{label}: {w}" for w in run.warnings]
            if run.failure:
                out.append(f"{label}: the run failed: {run.failure}")
        return tuple(out)

    @property
    def matches_prediction(self) -> bool:
        return bool(self.largest_difference <= self.tolerance)

    def to_dict(self) -> dict:
        def predictions(results, names):
            return [{"joint": n, **{k: json_number(v) for k, v in (
                        ("ise", r.ise), ("joule", r.joule), ("max_torque", r.max_torque),
                        ("final_error", r.final_error))},
                     "plant_inertia": r.parameters["plant_inertia"]}
                    for n, r in zip(names, results)]

        coupled_vs_decoupled = []
        for i, (a, b) in enumerate(zip(self.coupled.joints, self.decoupled.joints)):
            coupled_vs_decoupled.append(
                {"joint": a.joint, "decoupled_joint": b.joint,
                 **{m: json_number(relative_difference(getattr(a, m), getattr(b, m),
                                                       self.floors[m][i]))
                    for m in METRICS}})
        out = {
            "robot": self.robot,
            "controller": self.controller,
            "decoupled": [j.to_dict() for j in self.decoupled.joints],
            "coupled": [j.to_dict() for j in self.coupled.joints],
            "prediction": predictions(self.prediction, self.decoupled_reference.names),
            "coupled_prediction": predictions(self.coupled_prediction,
                                              self.coupled_reference.names),
            "relative_differences": {
                "decoupled_vs_prediction": self._json_differences("decoupled"),
                "coupled_vs_its_prediction": self._json_differences("coupled"),
                "coupled_vs_decoupled": coupled_vs_decoupled,
            },
            "matches_prediction": self.matches_prediction,
            "failures": {"coupled": self.coupled.failure,
                         "computed_torque": (self.computed_torque.run.failure
                                             if self.computed_torque is not None else None)},
            "largest_difference": json_number(self.largest_difference),
            "tolerance": self.tolerance,
            "difference_floors": {"decoupled": self.floors, "coupled": self.coupled_floors},
            "reference_dynamics": self.reference_dynamics,
            "models": {"decoupled": self.decoupled.model, "coupled": self.coupled.model},
            "designs": {"decoupled": self.decoupled_design.to_dict(),
                        "coupled": self.coupled_design.to_dict()},
            "references": {"decoupled": self.decoupled_reference.to_dict(),
                           "coupled": self.coupled_reference.to_dict()},
            "parameters": self.settings,
            "runs": {"decoupled": self.decoupled.to_dict(),
                     "coupled": self.coupled.to_dict()},
            "computed_torque": (self.computed_torque.to_dict(self.decoupled)
                                if self.computed_torque is not None else None),
        }
        return out


def relative_difference(value: float, reference: float, floor: float) -> float:
    """(value − reference) / max(|reference|, floor); 0 if both are 0, NaN if
    either is NaN (a failed run)."""
    if math.isnan(value) or math.isnan(reference):
        return math.nan
    scale = max(abs(reference), floor)
    if scale == 0.0:
        return 0.0 if value == reference else math.inf
    return float((value - reference) / scale)


def _floors(reference: ArmReference, inertias, horizon: float, accuracy: float) -> dict:
    """Per metric and actuator, the floor of the relative differences (see
    the module docstring)."""
    r = RESOLUTION * accuracy
    profiles = reference.profiles
    spans = [abs(p.theta_f - p.theta_0) or 1.0 for p in profiles]
    scales = reference.torque_scales(inertias)
    return {"ise": [(r * span) ** 2 * horizon for span in spans],
            "joule": [(r * s) ** 2 * horizon for s in scales],
            "max_torque": [r * s for s in scales]}


def _resolved_accuracy(config: SimulatorConfig) -> float:
    """The accuracy the difference floors are built on: the configuration's,
    with error control. A fixed-step run has none (its configuration still
    carries Drake's default, 1e-4, which it does not use and which would make
    the floors 10⁴ times larger); the floors then assume the default
    configuration's accuracy."""
    if config.use_error_control:
        return config.accuracy
    return default_simulator_config().accuracy


def friction_parameters(scale) -> StribeckParameters | None:
    """Every actuator's friction for a validation: the paper's 2R Stribeck
    coefficients times ``scale`` (:func:`~decoupled.systems.friction.friction_from_scale`;
    0 or None: none)."""
    if scale is None:
        return None
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise InputError(f"friction scale must be a number, got {scale!r}") from None
    return friction_from_scale(scale)


def _predict(design: ArmDesign, reference: ArmReference, friction, horizon, config,
             record) -> tuple[SimulationResult, ...]:
    return tuple(simulate(controller=p, plant_inertia=i, profile=profile, friction=friction,
                          duration=horizon, config=config, record=record)
                 for p, i, profile in zip(design.parameters, design.inertias,
                                          reference.profiles))


def _timing_inputs(reference: ArmReference):
    """Per actuator, controller inputs a quarter of the way into the motion."""
    t = 0.25 * reference.duration
    rows = []
    for profile in reference.profiles:
        theta, theta_dot, acc = profile(t)
        rows.append({"estimated_state": [theta + 1e-3, theta_dot - 1e-3],
                     "desired_state": [theta, theta_dot], "desired_acceleration": [acc]})
    return rows


def _computed_torque(coupled_path, arm, reference: ArmReference, inertias, friction,
                     horizon, config, enforce_effort_limits, samples: int,
                     max_steps: int) -> tuple:
    """The baseline's run, gains and the cost of one evaluation of its controller."""
    kp, kd = default_gains(arm, inertias)
    loop = ComputedTorqueLoop(load_model(coupled_path), load_model(coupled_path), reference,
                              kp=kp, kd=kd, friction=friction,
                              torque_scales=reference.torque_scales(inertias),
                              enforce_effort_limits=enforce_effort_limits)
    try:
        run = simulate_arm(loop=loop, horizon=horizon, config=config, max_steps=max_steps)
    except SimulationError as e:
        run = ArmResult.failed(loop.model.name, reference.names, str(e), loop.description())

    # The loop's own controller, timed on a context of its own.
    rows = _timing_inputs(reference)
    phi = np.array([r["desired_state"][0] for r in rows])
    phi_dot = np.array([r["desired_state"][1] for r in rows])
    acc = np.array([r["desired_acceleration"][0] for r in rows])
    C = loop.C
    desired = np.concatenate([np.linalg.solve(C, phi), np.linalg.solve(C, phi_dot)])
    ct_time = evaluation_time(
        loop.controller, output="generalized_force",
        inputs={"estimated_state": desired + 1e-3, "desired_state": desired,
                "desired_acceleration": np.linalg.solve(C, acc)},
        vary="estimated_state", perturbation=np.full(desired.size, 1e-3), samples=samples)
    return run, kp, kd, ct_time


def validate(*, robot: str = "2r", controller: str = "lqr", targets=None, initial=None,
             duration: float = DEFAULT_DURATION, friction_scale: float = 0.0,
             horizon: float | None = None, enforce_effort_limits: bool = False,
             computed_torque: bool = True, config: SimulatorConfig | None = None,
             tolerance: float = DEFAULT_TOLERANCE, timing_samples: int = DEFAULT_SAMPLES,
             record: bool = False, max_steps: int = DEFAULT_MAX_STEPS) -> Validation:
    """Runs ``controller`` on a bundled robot pair ("2r" or "kr16").

    See :func:`compare_designs` for the arguments; ``robot`` picks the
    models (2r_decoupled/2r_coupled, kr16_decoupled/kr16_original) and the
    paper gains (2r, 3r).
    """
    pair = robot_pair(robot)
    return compare_designs(decoupled=pair.decoupled, coupled=pair.coupled, arm=pair.arm,
                           controller=controller, targets=targets, initial=initial,
                           duration=duration, friction_scale=friction_scale,
                           horizon=horizon, enforce_effort_limits=enforce_effort_limits,
                           computed_torque=computed_torque, config=config,
                           tolerance=tolerance, timing_samples=timing_samples,
                           record=record, max_steps=max_steps, robot_name=pair.name)


def compare_designs(*, decoupled, coupled, arm, controller: str = "lqr", targets=None,
                    initial=None, duration: float = DEFAULT_DURATION,
                    friction_scale: float = 0.0, horizon: float | None = None,
                    enforce_effort_limits: bool = False, computed_torque: bool = True,
                    config: SimulatorConfig | None = None,
                    tolerance: float = DEFAULT_TOLERANCE,
                    timing_samples: int = DEFAULT_SAMPLES, record: bool = False,
                    max_steps: int = DEFAULT_MAX_STEPS,
                    robot_name: str | None = None) -> Validation:
    """The redesigned model ``decoupled`` and the original ``coupled``
    (bundled names or URDF paths) under the same kind of controller.

    Args:
        arm: "2r" or "3r": whose paper gains to redesign per actuator.
        controller: "lead", "lqr", "mrac" or "twisting".
        targets, initial: φf, φ0 (rad) per actuator or one for all, in each
            model's own actuator coordinates; default 0 → 90°.
        duration: tf of the bang-bang motion (s), > 0.
        friction_scale: Stribeck friction at every actuator as a multiple of
            the paper's 2R coefficients (0: none; the paper uses 1 for the
            2R arm and 30 for the 3R arm).
        horizon: simulated time (s); default tf.
        enforce_effort_limits: clamp at the URDFs' effort limits (default:
            lifted, as in the double-integrator model; exceedances are
            reported either way).
        computed_torque: also run the computed-torque baseline on ``coupled``.
        config: Drake SimulatorConfig for every run (default RK3, 1e-6).
        tolerance: the relative difference allowed between the decoupled arm
            and its prediction.
        timing_samples: evaluations timed per controller.
        record: keep the predictions' per-step traces (for plots).
        max_steps: integrator step budget of each multibody run.

    Raises:
        InputError / ModelError: unknown controller, bad targets or duration,
            a model that cannot be loaded or closed in a loop, or a
            ``decoupled`` model that fails the decoupling check.
        SimulationError: if the redesigned arm's run fails or diverges. A
            failure of the original arm's or the computed-torque run is
            recorded in its ArmResult (``failure``) instead.
    """
    # The one check of the name on this path, before any model is loaded (the
    # designs then take the paper's parameters through Arm.controller).
    if controller not in CONTROLLERS:
        raise InputError(f"unknown controller {controller!r}; choose {', '.join(CONTROLLERS)}")
    arm = resolve_arm(arm)
    friction = friction_parameters(friction_scale)
    config = config or default_simulator_config()
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise InputError(f"tolerance must be positive, got {tolerance}")

    decoupled_model, coupled_model = as_model(decoupled), as_model(coupled)
    d_report = check_decoupling(decoupled_model.plant, decoupled_model.actuator_map)
    if not d_report.decoupled:
        raise ModelError(
            f"model '{decoupled_model.name}' was given as the redesigned arm but is not "
            f"dynamically decoupled ({', '.join(d_report.failed)} fail); "
            "run `decoupled check` on it")
    c_report = check_decoupling(coupled_model.plant, coupled_model.actuator_map)
    d_reference = arm_reference(decoupled_model.actuator_map, decoupled_model.joint_limits,
                                targets=targets, initial=initial, duration=duration)
    c_reference = arm_reference(coupled_model.actuator_map, coupled_model.joint_limits,
                                targets=targets, initial=initial, duration=duration)
    horizon = d_reference.duration if horizon is None else float(horizon)
    if not (math.isfinite(horizon) and horizon > 0):
        raise InputError(f"horizon must be positive, got {horizon} s")
    d_design = design_controllers(decoupled_model, controller, arm=arm, report=d_report)
    c_design = design_controllers(coupled_model, controller, arm=arm, report=c_report)

    d_loop = build_arm_loop(decoupled_model, d_design, d_reference, friction=friction,
                            enforce_effort_limits=enforce_effort_limits)
    d_run = simulate_arm(loop=d_loop, horizon=horizon, config=config, max_steps=max_steps)
    # The original arm is what the redesign is compared with: if its loop
    # fails (e.g. saturated), that is a finding, recorded rather than raised.
    c_loop = build_arm_loop(coupled_model, c_design, c_reference, friction=friction,
                            enforce_effort_limits=enforce_effort_limits)
    try:
        c_run = simulate_arm(loop=c_loop, horizon=horizon, config=config, max_steps=max_steps)
    except SimulationError as e:
        c_run = ArmResult.failed(coupled_model.name, c_reference.names, str(e),
                                 c_loop.description())
    prediction = _predict(d_design, d_reference, friction, horizon, config, record)
    c_prediction = _predict(c_design, c_reference, friction, horizon, config, record)

    accuracy = _resolved_accuracy(config)
    # The plants are in the loops now; evaluated on contexts of their own they
    # give the same torques as freshly loaded copies (tested).
    dynamics = {
        "decoupled": reference_torques(decoupled_model, d_reference, d_design.inertias),
        "coupled": reference_torques(coupled_model, c_reference, c_design.inertias),
    }

    ct = None
    if computed_torque:
        run, kp, kd, ct_time = _computed_torque(
            coupled_model.path, arm, c_reference, c_design.inertias, friction, horizon,
            config, enforce_effort_limits, timing_samples, max_steps)
        per_joint = per_joint_evaluation_time(d_loop.controllers,
                                              _timing_inputs(d_reference),
                                              samples=timing_samples)
        ct = ComputedTorqueResult(run=run, kp=tuple(kp), kd=tuple(kd), evaluation=ct_time,
                                  per_joint_evaluation=per_joint)

    settings = {"robot": robot_name, "arm_gains": arm.name, "controller": controller,
                "duration": d_reference.duration, "horizon": horizon,
                "friction_scale": float(friction_scale or 0.0),
                "friction": None if friction is None else dataclasses.asdict(friction),
                "enforce_effort_limits": bool(enforce_effort_limits),
                "integrator": integrator_description(config),
                "design_inertias": {"decoupled": list(d_design.inertias),
                                    "coupled_at_nominal_configuration": list(c_design.inertias)}}
    return Validation(
        robot=robot_name or decoupled_model.name, controller=controller,
        decoupled_reference=d_reference, coupled_reference=c_reference,
        decoupled_design=d_design, coupled_design=c_design,
        decoupled=d_run, coupled=c_run, prediction=prediction,
        coupled_prediction=c_prediction,
        floors=_floors(d_reference, d_design.inertias, horizon, accuracy),
        coupled_floors=_floors(c_reference, c_design.inertias, horizon, accuracy),
        reference_dynamics=dynamics, computed_torque=ct, tolerance=float(tolerance),
        settings=settings)
