"""``decoupled.redesign.redesign`` from Python: inputs it accepts and the
one-line errors for those it does not."""

import numpy as np
import pytest

from decoupled.errors import InputError, ModelError
from decoupled.models.loading import load_model
from decoupled.redesign import Ball, redesign


def test_accepts_a_path_a_loaded_model_and_a_plant():
    by_name = redesign("2r_coupled", envelope=0.2)
    by_model = redesign(load_model("2r_coupled"), envelope=Ball(0.2))
    by_plant = redesign(load_model("2r_coupled").plant, envelope={"link_2": 0.2})
    assert by_name.total_added_mass == pytest.approx(by_model.total_added_mass, rel=1e-9)
    assert by_plant.total_added_mass == pytest.approx(by_name.total_added_mass, rel=1e-9)
    assert by_plant.model == "plant" and [a.link for a in by_plant.added] == ["link_2"]


def test_to_dict_is_json_ready():
    import json

    document = redesign("2r_coupled", envelope=0.2).to_dict()
    json.dumps(document, allow_nan=False)
    assert document["samples"] == {"mass_matrix_configurations": 5, "gravity_configurations": 9,
                                   "oversampling": 1}
    assert document["links"][1]["point_masses"]


def _free_body_plant():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import RevoluteJoint, SpatialInertia

    plant = MultibodyPlant(0.0)
    base = plant.AddRigidBody("base", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    arm = plant.AddRigidBody("arm", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    joint = plant.AddJoint(RevoluteJoint("joint", base.body_frame(), arm.body_frame(),
                                         [0, 0, 1]))
    plant.AddJointActuator("motor", joint)
    plant.Finalize()
    return plant


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(envelope=0.2, objective="speed"), InputError, "objective must be one of mass, inertia"),
    (dict(envelope=0.2, solver="mosek"), InputError, "solver must be one of clarabel, scs"),
    (dict(envelope=0.2, oversampling=0), InputError, "oversampling must be an integer >= 1"),
    (dict(envelope=0.2, max_added_mass=-1.0), InputError, "max_added_mass must be"),
    (dict(envelope=0.2, objective="inertia"), InputError, "needs a limit on the added mass"),
    (dict(envelope=-0.2), InputError, "radius must be finite and > 0"),
    (dict(envelope="big"), InputError, "must be a Ball, a radius or"),
    (dict(envelope={"link_2": (0, 0, 1)}), InputError, "must be a Ball, a radius or"),
    (dict(envelope={"elbow": 0.2}), InputError, "unknown link 'elbow'"),
    (dict(envelope={"world": 0.2}), InputError, "does not move"),
    (dict(envelope={"link_2": 0.2}, links=["link_1"]), InputError, "no envelope for link"),
    (dict(envelope=0.2, links="link_2"), InputError, "not one string"),
    (dict(envelope=0.2, links=[]), InputError, "no link may receive mass"),
    (dict(envelope=0.2, links=["link_2", "link_2"]), InputError, "repeat a name"),
])
def test_bad_arguments(kwargs, error, match):
    with pytest.raises(error, match=match):
        redesign("2r_coupled", **kwargs)


def test_bad_models():
    with pytest.raises(InputError, match="model must be a URDF path"):
        redesign(42, envelope=0.2)
    with pytest.raises(ModelError, match=r"'arm' is floating|body 'base' is floating"):
        redesign(_free_body_plant(), envelope=0.2)
    from pydrake.multibody.plant import MultibodyPlant

    with pytest.raises(ModelError, match="must be finalized"):
        redesign(MultibodyPlant(0.0), envelope=0.2)


def test_result_lookup():
    result = redesign("2r_coupled", envelope=0.2)
    assert result.added_mass("link_2").mass == result.total_added_mass
    with pytest.raises(KeyError):
        result.added_mass("link_9")
    assert np.all(np.isfinite(result.actuator_inertias))


def test_an_actuator_map_object_in_any_joint_order():
    from decoupled.models.actuator_map import ActuatorMap

    shuffled = ActuatorMap(("m1", "m2", "m3"), ("joint_3", "joint_1", "joint_2"),
                           [[0, 1, 0], [0, 0, 1], [1, 0, 1]])  # m3: q2 + q3
    result = redesign("kr16_original", envelope=0.72, actuator_map=shuffled)
    assert result.feasible
    assert result.actuator_map.joint_names == ("joint_1", "joint_2", "joint_3")
    np.testing.assert_array_equal(result.actuator_map.matrix, [[1, 0, 0], [0, 1, 0], [0, 1, 1]])
    assert result.total_added_mass == pytest.approx(
        redesign("kr16_original", envelope=0.72).total_added_mass, rel=1e-9)


def test_the_frontier_experiment_runs(tmp_path):
    """experiments/redesign_frontier.py runs and finds no optimum heavier than
    a hand design (it had exited 1 where the 2R optimum equals the hand one)."""
    import pathlib
    import subprocess
    import sys

    script = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "redesign_frontier.py"
    done = subprocess.run([sys.executable, str(script), "--out", str(tmp_path), "--points", "4"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-1500:] + done.stderr[-1500:]
    assert (tmp_path / "frontier.json").exists()
