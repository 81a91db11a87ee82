"""Actuator maps: the relocation candidates and the map file format."""

import json
import math

import arms
import numpy as np
import pytest

from decoupled.errors import InputError
from decoupled.models.loading import load_model
from decoupled.models.urdf_writer import RevoluteJoint, SerialArm
from decoupled.redesign import actuator_maps, redesign


def _matrices(plant):
    return [c.actuator_map.matrix.tolist() for c in actuator_maps.relocation_candidates(plant)]


def test_kr16_candidates_relocate_only_onto_the_parallel_axis():
    plant = load_model("kr16_original").plant
    assert _matrices(plant) == [np.eye(3).tolist(), [[1, 0, 0], [0, 1, 0], [0, 1, 1]]]


def test_planar_candidates_fewest_relocations_first(tmp_path):
    plant = load_model(arms.write(arms.planar_arm(**arms.THREE_LINK), tmp_path / "p.urdf")).plant
    candidates = actuator_maps.relocation_candidates(plant)
    assert len(candidates) == 6  # motor 2 on axis 1 or not; motor 3 on axis 1, 2 or not
    assert [c.relocations for c in candidates] == [0, 1, 1, 1, 2, 2]
    assert candidates[0].actuator_map.is_identity
    for candidate in candidates:
        T = candidate.actuator_map.matrix
        assert np.all(np.triu(T, 1) == 0) and np.all(np.diag(T) == 1)
        assert set(np.unique(T)) <= {0.0, 1.0}


def test_six_link_turntable_has_120_candidates(tmp_path):
    plant = load_model(arms.write(arms.turntable_arm(**arms.SIX_LINK), tmp_path / "t.urdf")).plant
    candidates = actuator_maps.relocation_candidates(plant)
    assert len(candidates) == math.factorial(5)  # joint 1 is vertical, 2..6 parallel
    assert all(c.actuator_map.matrix[i, 0] == 0 for c in candidates for i in range(1, 6))


def test_an_antiparallel_axis_gets_coefficient_minus_one(tmp_path):
    arm = arms.planar_arm(masses=(2.0, 1.0), lengths=(0.3, 0.2))
    flipped = RevoluteJoint(**{**arm.joints[1].__dict__, "axis": (0, 0, -1)})
    arm = SerialArm(arm.name, arm.description, arm.links, (arm.joints[0], flipped))
    plant = load_model(arms.write(arm, tmp_path / "f.urdf")).plant
    assert _matrices(plant)[1] == [[1, 0], [-1, 1]]


def test_the_relocated_planar_arm_uses_absolute_angles(tmp_path):
    result = redesign(arms.write(arms.planar_arm(**arms.THREE_LINK), tmp_path / "p.urdf"),
                      envelope=0.3)
    assert result.feasible
    np.testing.assert_array_equal(result.actuator_map.matrix, np.tril(np.ones((3, 3))))
    assert [a.status for a in result.attempts][:4] == ["infeasible"] * 4


def _write(tmp_path, document):
    path = tmp_path / "map.json"
    path.write_text(json.dumps(document) if not isinstance(document, str) else document)
    return path


def test_map_file_with_reordered_joints_and_names(tmp_path):
    plant = load_model("kr16_original").plant
    path = _write(tmp_path, {"joints": ["joint_3", "joint_2", "joint_1"],
                             "matrix": [[0, 0, 1], [0, 1, 0], [1, 1, 0]],
                             "actuators": ["m1", "m2", "m3"]})
    actuator_map = actuator_maps.read_map_file(path, plant)
    assert actuator_map.names == ("m1", "m2", "m3")
    np.testing.assert_array_equal(actuator_map.matrix, [[1, 0, 0], [0, 1, 0], [0, 1, 1]])
    assert actuator_maps.describe(actuator_map)[2] == "m3: phi = q(joint_2) + q(joint_3)"
    result = redesign("kr16_original", envelope=0.72, actuator_map=str(path))
    assert result.feasible and result.actuator_map.names == ("m1", "m2", "m3")


def test_bare_matrix_map_file(tmp_path):
    plant = load_model("kr16_original").plant
    path = _write(tmp_path, [[1, 0, 0], [0, 1, 0], [0, 1, 1]])
    assert actuator_maps.read_map_file(path, plant).names == (
        "joint_1_actuator", "joint_2_actuator", "joint_3_actuator")


@pytest.mark.parametrize("document, match", [
    ("{not json", "not JSON"),
    ({"joints": ["joint_1", "joint_2", "joint_3"]}, "expected an object with a 'matrix'"),
    ({"matrix": [[1, 0], [0, 1]]}, r"must be 3 x 3 finite numbers .* got shape 2x2"),
    ({"matrix": [[1, 0, 0], [0, 1, 0], [0, 1, "a"]]}, "rows of numbers"),
    ({"matrix": [[1, 0, 0], [0, 1, 0], [0, 2, 0]]}, "singular"),
    ({"matrix": np.eye(3).tolist(), "joints": ["joint_1", "joint_2", "elbow"]},
     "must list the actuated joints"),
    ({"matrix": np.eye(3).tolist(), "actuators": ["a", "a", "b"]}, "repeats an actuator name"),
    ({"matrix": np.eye(3).tolist(), "actuators": ["a"]}, "'actuators' must be 3 names"),
    ({"matrix": np.eye(3).tolist(), "scale": 2}, "unknown key"),
])
def test_bad_map_files(tmp_path, document, match):
    plant = load_model("kr16_original").plant
    with pytest.raises(InputError, match=match):
        actuator_maps.read_map_file(_write(tmp_path, document), plant)


def test_missing_map_file(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        actuator_maps.read_map_file(tmp_path / "nope.json", load_model("kr16_original").plant)


def test_unknown_map_choice():
    with pytest.raises(InputError, match="actuator map must be one of auto, identity, model"):
        redesign("kr16_original", envelope=0.72, actuator_map="best")


def test_model_map_is_the_urdfs_own():
    result = redesign("kr16_decoupled", envelope=0.72, actuator_map="model")
    assert result.actuator_map.names == ("motor_1", "motor_2", "motor_3")
    assert result.feasible and result.total_added_mass == 0.0

