"""Loading URDFs strictly, the bundled models, and the actuator map element."""

import logging

import numpy as np
import pytest

from decoupled.errors import ModelError
from decoupled.models import BUNDLED_MODELS, load_model
from decoupled.models.actuator_map import NAMESPACE, ActuatorMap
from decoupled.models.bundled import bundled_path, generated_urdf

LINK = """
  <link name="{name}">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="1"/>
      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>"""

JOINT = """
  <joint name="{name}" type="revolute">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="5" velocity="3"/>
  </joint>"""

TRANSMISSION = """
  <transmission name="{joint}_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="{joint}"/>
    <actuator name="{joint}_motor"/>
  </transmission>"""


def two_link_urdf(*, ixx=0.1, transmissions=("j1", "j2"), actuator_map="",
                  namespace=True, world=True):
    declaration = f' xmlns:decoupled="{NAMESPACE}"' if namespace else ""
    parts = ['<?xml version="1.0"?>', f'<robot name="two_link"{declaration}>']
    parts.append('  <link name="world"/>' if world else "")
    parts.append(LINK.format(name="l1", ixx=0.1))
    parts.append(LINK.format(name="l2", ixx=ixx))
    if world:
        parts.append(JOINT.format(name="j1", parent="world", child="l1"))
    else:
        parts.append(LINK.format(name="base", ixx=0.1))
        parts.append(JOINT.format(name="j1", parent="base", child="l1"))
    parts.append(JOINT.format(name="j2", parent="l1", child="l2"))
    parts += [TRANSMISSION.format(joint=joint) for joint in transmissions]
    parts += [actuator_map, "</robot>"]
    return "\n".join(parts)


def write(tmp_path, text, name="model.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def map_element(*rows):
    actuators = []
    for name, terms in rows:
        joints = "".join(f'<decoupled:joint name="{j}" coefficient="{c}"/>'
                         for j, c in terms)
        actuators.append(f'<decoupled:actuator name="{name}">{joints}</decoupled:actuator>')
    return f"<decoupled:actuator_map>{''.join(actuators)}</decoupled:actuator_map>"


@pytest.mark.parametrize("name", BUNDLED_MODELS)
def test_committed_urdf_is_what_the_generator_writes(name):
    assert bundled_path(name).read_text(encoding="utf-8") == generated_urdf(name), (
        f"urdf/{name}.urdf is stale: run python -m decoupled.models")


@pytest.mark.parametrize("name", BUNDLED_MODELS)
def test_bundled_models_load_as_continuous_plants(name):
    model = load_model(name)
    plant = model.plant
    assert plant.is_finalized() and plant.time_step() == 0
    assert model.name == name and model.welded_base is None
    assert plant.num_actuators() == plant.num_velocities() == len(model.actuator_map.names)
    limits = model.joint_limits
    assert limits.names == model.actuator_map.joint_names
    assert np.all(limits.lower < 0) and np.all(limits.upper > 0)
    assert np.all(limits.effort > 0) and np.all(np.isfinite(limits.velocity))


def test_a_path_loads_like_the_bundled_name():
    by_path = load_model(str(bundled_path("kr16_decoupled")))
    assert by_path.path == load_model("kr16_decoupled").path


@pytest.mark.parametrize("name", BUNDLED_MODELS)
def test_drake_parses_bundled_models_without_any_warning(name, caplog):
    # Not even without strict parsing: the actuator map element is ignored silently.
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)  # must outlive the parser
    with caplog.at_level(logging.DEBUG, logger="drake"):
        Parser(plant).AddModels(str(bundled_path(name)))
    assert [r for r in caplog.records if r.levelno >= logging.WARNING] == []


def test_a_urdf_without_map_means_identity(tmp_path):
    model = load_model(write(tmp_path, two_link_urdf()))
    assert model.actuator_map.is_identity
    assert model.actuator_map.names == ("j1_motor", "j2_motor")
    assert model.actuator_map.joint_names == ("j1", "j2")


def test_the_map_in_the_urdf_is_read(tmp_path):
    text = two_link_urdf(actuator_map=map_element(
        ("a", [("j1", 1)]), ("b", [("j1", 1), ("j2", 2.5)])))
    model = load_model(write(tmp_path, text))
    assert model.actuator_map.names == ("a", "b")
    np.testing.assert_array_equal(model.actuator_map.matrix, [[1, 0], [1, 2.5]])


def test_a_free_base_link_is_welded_and_reported(tmp_path):
    model = load_model(write(tmp_path, two_link_urdf(world=False)))
    assert model.welded_base == "base"
    assert model.plant.num_velocities() == 2


def test_missing_file(tmp_path):
    with pytest.raises(ModelError, match=r"nothere\.urdf: no such file.*bundled models"):
        load_model(tmp_path / "nothere.urdf")


def test_unknown_bundled_name():
    with pytest.raises(ModelError, match="no such file"):
        load_model("kr17_decoupled")


def test_malformed_xml(tmp_path):
    path = write(tmp_path, two_link_urdf().replace("</robot>", "</robo>"))
    with pytest.raises(ModelError, match=r"model\.urdf: malformed XML at line \d+"):
        load_model(path)


def test_not_a_urdf(tmp_path):
    with pytest.raises(ModelError, match="not a URDF"):
        load_model(write(tmp_path, "<sdf/>"))


def test_non_physical_inertia_is_rejected_not_substituted(tmp_path):
    path = write(tmp_path, two_link_urdf(ixx=0.5))
    with pytest.raises(ModelError, match=r"model\.urdf: line \d+: link 'l2' has a "
                                         r"non-physical inertia.*triangle inequality"):
        load_model(path)


def test_any_drake_warning_is_an_error(tmp_path):
    text = two_link_urdf().replace('<actuator name="j1_motor"/>',
                                   '<actuator name="j1_motor"><mechanicalReduction>2'
                                   '</mechanicalReduction></actuator>')
    with pytest.raises(ModelError, match=r"line \d+: .*mechanicalReduction"):
        load_model(write(tmp_path, text))


def test_no_actuators(tmp_path):
    with pytest.raises(ModelError, match=r"no actuators.*<transmission>"):
        load_model(write(tmp_path, two_link_urdf(transmissions=())))


@pytest.mark.parametrize("rows, message", [
    ([("a", [("j1", 1)]), ("b", [("j3", 1)])], "'j3', which is not an actuated joint"),
    ([("a", [("j1", 1), ("j2", 1)])], "1 actuator.* for 2 actuated joint"),
    ([("a", [("j1", 1)]), ("b", [("j1", 2)])], "singular"),
    ([("a", [("j1", 1)]), ("a", [("j2", 1)])], "repeats an actuator name"),
    ([("a", [("j1", "one")]), ("b", [("j2", 1)])], "not a number"),
])
def test_map_that_does_not_match_the_joints(tmp_path, rows, message):
    with pytest.raises(ModelError, match=message):
        load_model(write(tmp_path, two_link_urdf(actuator_map=map_element(*rows))))


def test_map_joint_without_transmission(tmp_path):
    text = two_link_urdf(transmissions=("j1",),
                         actuator_map=map_element(("a", [("j1", 1), ("j2", 1)])))
    with pytest.raises(ModelError, match="'j2', which is not an actuated joint"):
        load_model(write(tmp_path, text))


def test_map_without_namespace_declaration(tmp_path):
    text = two_link_urdf(namespace=False, actuator_map=map_element(("a", [("j1", 1)])))
    with pytest.raises(ModelError, match=r"unbound prefix.*xmlns:decoupled"):
        load_model(write(tmp_path, text))


def test_map_in_a_foreign_namespace(tmp_path):
    text = two_link_urdf(actuator_map=map_element(("a", [("j1", 1)]))).replace(
        NAMESPACE, "urn:someone-else")
    with pytest.raises(ModelError, match="must be in the namespace"):
        load_model(write(tmp_path, text))


def test_map_validation_against_a_plant():
    model = load_model("2r_decoupled")
    wrong = ActuatorMap(("a", "b"), ("joint_1", "elbow"), np.eye(2))
    with pytest.raises(ModelError, match="'elbow' that the model does not have"):
        wrong.validate(model.plant, "2r")


def test_two_unconnected_root_links(tmp_path):
    stray = LINK.format(name="stray", ixx=0.1)
    path = write(tmp_path, two_link_urdf(world=False).replace("</robot>", stray + "\n</robot>"))
    with pytest.raises(ModelError, match=r"2 unconnected root links \(base, stray\)"):
        load_model(path)


def test_negative_mass(tmp_path):
    path = write(tmp_path, two_link_urdf().replace('<mass value="1"/>', '<mass value="-1"/>', 1))
    with pytest.raises(ModelError, match="link 'l1' has a non-positive mass"):
        load_model(path)


def test_actuation_and_coordinate_matrices_follow_the_plant():
    model = load_model("kr16_decoupled")
    plant, actuator_map = model.plant, model.actuator_map
    B = actuator_map.actuation_matrix(plant)
    tau_motors = np.array([1.0, 2.0, 3.0])
    # Motor 3 pushes on joint 3 and, through the parallelogram, on joint 2.
    np.testing.assert_allclose(B @ tau_motors, [1.0, 5.0, 3.0])
    np.testing.assert_allclose(plant.MakeActuationMatrix() @ B,
                               actuator_map.matrix.T)  # generalized forces = Tᵀ τ_φ
    C = actuator_map.coordinate_matrix(plant)
    np.testing.assert_allclose(C @ [0.1, 0.2, 0.3], [0.1, 0.2, 0.5])
