"""Runs of the multibody arm: ``decoupled validate``'s closed loop, one run per
simulation, with an optional payload on the last link.

A payload is a point mass (or a solid sphere of ``payload_radius``) welded to
the last link — the child link of the last actuated joint — at
(``payload_x``, ``payload_y``, ``payload_z``) in that link's frame: what the
counterweights of a redesign were not designed for. The controllers are
designed for the arm *without* the payload (each actuator's inertia as the
decoupling check reports it for the unloaded model, the paper gains of the
sweep's robot carried over, as ``validate`` does), so the payload is a model
error they have to live with. Each run is one
:func:`decoupled.validation.simulate_arm` (RK3, error control, accuracy 1e-6).
"""

from __future__ import annotations

import functools
import math
import time

from decoupled import controllers
from decoupled.errors import DecoupledError, InputError
from decoupled.scenarios import arm as paper_arm
from decoupled.scenarios import robot as bundled_robot
from decoupled.stepping import DEFAULT_MAX_WALL_TIME
from decoupled.sweep import parameters as registry

PAYLOAD_DEFAULTS = {"payload_mass": 0.0, "payload_x": 0.0, "payload_y": 0.0,
                    "payload_z": 0.0, "payload_radius": 0.0}


def last_link(plant, model_instance, joint_names) -> str:
    """The child link of the last actuated joint (in the actuator map's order)."""
    return plant.GetJointByName(joint_names[-1], model_instance).child_body().name()


def load_with_payload(model: str, *, mass: float, position, radius: float = 0.0):
    """``model`` loaded with a payload of ``mass`` (kg) at ``position`` (m, in
    the last link's frame); the model itself for a zero mass."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.tree import SpatialInertia, UnitInertia

    from decoupled.models.actuator_map import actuated_joint_names
    from decoupled.models.loading import load_model

    if not (math.isfinite(mass) and mass >= 0):
        raise InputError(f"payload_mass must be >= 0, got {mass} kg")
    if mass == 0:
        return load_model(model)

    def attach(plant, instance):
        joints = actuated_joint_names(plant) if plant.num_actuators() else None
        if not joints:
            raise InputError(f"{model}: no actuated joint to find the last link by")
        link = last_link(plant, instance, joints)
        inertia = (SpatialInertia.SolidSphereWithMass(mass, radius) if radius > 0 else
                   SpatialInertia(mass, [0.0, 0.0, 0.0], UnitInertia(0.0, 0.0, 0.0)))
        body = plant.AddRigidBody("payload", instance, inertia)
        plant.WeldFrames(plant.GetBodyByName(link, instance).body_frame(), body.body_frame(),
                         RigidTransform(list(position)))

    return load_model(model, before_finalize=attach)


@functools.cache
def nominal_inertias(model: str) -> tuple[float, ...]:
    """Each actuator's inertia (kg·m²) of the unloaded ``model``, as the
    decoupling check reports it: what the controllers are designed for."""
    from decoupled.decoupling import check_decoupling
    from decoupled.models.loading import load_model

    loaded = load_model(model)
    report = check_decoupling(loaded.plant, loaded.actuator_map, samples=1)
    return tuple(float(i) for i in report.actuator_inertias)


def resolve(row: dict, robot: str) -> dict:
    """Every parameter of an arm run (its columns), defaults filled in."""
    from decoupled.validation.reference import DEFAULT_DURATION, DEFAULT_TARGET

    name = row["controller"]
    gains = paper_arm(bundled_robot(robot).arm)
    fields = registry.controller_fields(name)
    base = gains.controller(name)
    values = {"model": row.get("model", bundled_robot(robot).decoupled),
              "friction_scale": row.get("friction_scale", 0.0),
              "theta_0": row.get("theta_0", 0.0), "theta_f": row.get("theta_f", DEFAULT_TARGET),
              "tf": row.get("tf", DEFAULT_DURATION)}
    values.update({k: row.get(k, v) for k, v in PAYLOAD_DEFAULTS.items()})
    values.update({column: row.get(column, getattr(base, field))
                   for column, field in fields.items()})
    return values


def run_arm(values: dict, controller: str, robot: str, *,
            max_wall_time: float = DEFAULT_MAX_WALL_TIME) -> dict:
    """One arm run (validate's step budget, and ``max_wall_time`` s):
    per-actuator metrics (lists), status and reason."""
    import dataclasses

    from decoupled.errors import SimulationError
    from decoupled.validation.arm_loop import build_arm_loop
    from decoupled.validation.compare import friction_parameters
    from decoupled.validation.design import design_controllers
    from decoupled.validation.reference import arm_reference
    from decoupled.validation.run import simulate_arm

    start = time.perf_counter()
    try:
        spec = controllers.spec(controller)
        gains = paper_arm(bundled_robot(robot).arm)
        fields = registry.controller_fields(controller)
        parameters = dataclasses.replace(
            gains.controller(controller), **{f: values[c] for c, f in fields.items()})
        model = load_with_payload(values["model"], mass=values["payload_mass"],
                                  position=(values["payload_x"], values["payload_y"],
                                            values["payload_z"]),
                                  radius=values["payload_radius"])
        reference = arm_reference(model.actuator_map, model.joint_limits,
                                  targets=values["theta_f"], initial=values["theta_0"],
                                  duration=values["tf"])
        design = design_controllers(model, controller, gains=gains,
                                    flags=spec.describe(parameters),
                                    design_inertias=nominal_inertias(values["model"]))
        friction = friction_parameters(values["friction_scale"], len(reference.names))
        loop = build_arm_loop(model, design, reference, friction=friction)
        result = simulate_arm(loop=loop, max_wall_time=max_wall_time)
    except SimulationError as e:
        return {"status": "diverged" if "diverged" in str(e) else "failed", "reason": str(e),
                "wall_time": time.perf_counter() - start}
    except DecoupledError as e:
        return {"status": "invalid", "reason": str(e), "wall_time": time.perf_counter() - start}
    return {"status": "ok", "reason": None, "joints": [j.joint for j in result.joints],
            "ise": [j.ise for j in result.joints], "joule": [j.joule for j in result.joints],
            "max_torque": [j.max_torque for j in result.joints],
            "final_error": [j.final_error for j in result.joints],
            "steps": result.steps, "wall_time": result.wall_time,
            "warnings": list(result.warnings), "simulation_engine": result.parameters["engine"]}


#: The warning of a run on a model that fails the decoupling check.
COUPLED_WARNING = ("the model is not dynamically decoupled: the controllers are designed "
                   "for its inertias at q = 0")


def run_rows(rows: list[dict], *, robot: str, max_wall_time: float = DEFAULT_MAX_WALL_TIME,
             coupled=()) -> list[dict]:
    """The result rows of design ``rows`` of an arm sweep: per-actuator
    columns ``ise_1`` … (1-based, the actuator map's order), and their
    totals ``ise`` and ``joule`` (sums) and ``max_torque`` (the largest).
    A run of a model in ``coupled`` (run although it fails the decoupling
    check) says so in its ``warnings``."""
    out = []
    for row in rows:
        base = {k: row[k] for k in ("run", "controller", "point", "sample")}
        values = resolve(row, robot)
        result = run_arm(values, row["controller"], robot, max_wall_time=max_wall_time)
        if result["status"] == "ok" and values["model"] in coupled:
            result["warnings"] = [COUPLED_WARNING, *result["warnings"]]
        record = {**base, **values, "engine": "arm", "status": result["status"],
                  "reason": result["reason"], "wall_time": result["wall_time"]}
        if result["status"] == "ok":
            for m in ("ise", "joule", "max_torque", "final_error"):
                for i, v in enumerate(result[m], start=1):
                    record[f"{m}_{i}"] = v
            record["ise"] = sum(result["ise"])
            record["joule"] = sum(result["joule"])
            record["max_torque"] = max(result["max_torque"])
            record["steps"] = result["steps"]
            record["simulation_engine"] = result["simulation_engine"]
            record["warnings"] = "; ".join(result["warnings"]) or None
        out.append(record)
    return out
