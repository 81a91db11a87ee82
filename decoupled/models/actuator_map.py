"""The map from joint coordinates q to actuator coordinates φ = T q.

A relocated actuator drives a combination of joints: on the redesigned KR 16
the third motor sits on joint 2's axis and turns link 3's absolute angle,
φ3 = q2 + q3. Drake's plant knows only joint torques, so the map is stored in
the URDF next to the model, in a custom element that Drake's parser ignores
without a warning (even with strict parsing)::

    <robot name="..." xmlns:decoupled="urn:decoupled:urdf:1">
      ...
      <decoupled:actuator_map>
        <decoupled:actuator name="motor_3">
          <decoupled:joint name="joint_2" coefficient="1"/>
          <decoupled:joint name="joint_3" coefficient="1"/>
        </decoupled:actuator>
      </decoupled:actuator_map>

Each ``actuator`` is one row of T: its coordinate is the sum of
``coefficient × joint position`` over its ``joint`` children (joints it does
not list have coefficient 0). The columns of T are the actuated joints in the
plant's actuator order. A URDF without the element means T = identity over the
actuated joints, one actuator per ``<transmission>``.

By virtual work the actuator torques τ_φ act on the joints as τ_q = Tᵀ τ_φ.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import numpy as np

from decoupled.errors import ModelError

NAMESPACE = "urn:decoupled:urdf:1"
"""XML namespace of the ``decoupled:`` elements in a URDF."""

_CONDITION_LIMIT = 1e10


@dataclasses.dataclass(frozen=True, eq=False)
class ActuatorMap:
    """φ = T q: actuator coordinates from the positions of ``joint_names``.

    ``names[i]`` is the actuator whose coordinate is row i of ``matrix``;
    ``joint_names[j]`` is the joint of column j (rad for both, revolute).
    """

    names: tuple[str, ...]
    joint_names: tuple[str, ...]
    matrix: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        matrix = np.array(self.matrix, dtype=float)
        matrix.setflags(write=False)
        object.__setattr__(self, "matrix", matrix)

    @classmethod
    def identity(cls, names, joint_names) -> ActuatorMap:
        """One actuator per joint, φ = q."""
        return cls(names, joint_names, np.eye(len(joint_names)))

    @property
    def is_identity(self) -> bool:
        return (self.matrix.shape[0] == self.matrix.shape[1]
                and np.array_equal(self.matrix, np.eye(len(self.names))))

    def actuator_positions(self, joint_positions) -> np.ndarray:
        """φ = T q (rad), q ordered as ``joint_names``."""
        return self.matrix @ np.asarray(joint_positions, dtype=float)

    def joint_positions(self, actuator_positions) -> np.ndarray:
        """q = T⁻¹ φ (rad)."""
        return np.linalg.solve(self.matrix, np.asarray(actuator_positions, dtype=float))

    def joint_torques(self, actuator_torques) -> np.ndarray:
        """τ_q = Tᵀ τ_φ (N·m), ordered as ``joint_names``."""
        return self.matrix.T @ np.asarray(actuator_torques, dtype=float)

    def actuation_matrix(self, plant) -> np.ndarray:
        """B (num_actuators × n) such that the plant's actuation input is
        u = B τ_φ: each Drake joint actuator carries its joint's share of
        τ_q = Tᵀ τ_φ (N·m)."""
        columns = {name: j for j, name in enumerate(self.joint_names)}
        rows = [self.matrix[:, columns[plant.get_joint_actuator(i).joint().name()]]
                for i in plant.GetJointActuatorIndices()]
        return np.array(rows).reshape(plant.num_actuators(), len(self.names))

    def coordinate_matrix(self, plant) -> np.ndarray:
        """C (n × num_positions) such that φ = C q for the plant's full
        position vector q (and φ̇ = C v, the joints being revolute)."""
        selection = np.zeros((len(self.joint_names), plant.num_positions()))
        for j, name in enumerate(self.joint_names):
            selection[j, plant.GetJointByName(name).position_start()] = 1.0
        return self.matrix @ selection

    def validate(self, plant, source: str) -> None:
        """Raises ModelError unless T is square and invertible and its columns
        are exactly the joints that the plant's actuators drive (in any
        order). ``source`` names the model in messages."""
        actuated = actuated_joint_names(plant)
        if len(set(self.names)) != len(self.names):
            raise ModelError(f"{source}: actuator map repeats an actuator name: "
                             f"{', '.join(self.names)}")
        unknown = [j for j in self.joint_names if not plant.HasJointNamed(j)]
        if unknown:
            raise ModelError(f"{source}: actuator map names joint(s) "
                             f"{_quoted(unknown)} that the model does not have")
        if set(self.joint_names) != set(actuated) or len(self.joint_names) != len(actuated):
            missing = [j for j in actuated if j not in self.joint_names]
            unactuated = [j for j in self.joint_names if j not in actuated]
            problems = []
            if missing:
                problems.append(f"actuated joint(s) {_quoted(missing)} missing from the map")
            if unactuated:
                problems.append(f"joint(s) {_quoted(unactuated)} in the map have no "
                                "<transmission>")
            raise ModelError(f"{source}: actuator map does not match the actuated joints "
                             f"({'; '.join(problems) or 'repeated joints'})")
        rows, columns = self.matrix.shape
        if rows != columns:
            raise ModelError(f"{source}: actuator map has {rows} actuator(s) for "
                             f"{columns} actuated joint(s); T must be square")
        if not np.all(np.isfinite(self.matrix)):
            raise ModelError(f"{source}: actuator map has a non-finite coefficient")
        with np.errstate(all="ignore"):
            condition = np.linalg.cond(self.matrix)
        if not condition < _CONDITION_LIMIT:
            magnitudes = np.abs(self.matrix)
            nonzero = magnitudes[magnitudes > 0]
            i, j = np.unravel_index(np.argmax(magnitudes), magnitudes.shape)
            if nonzero.size and nonzero.max() / nonzero.min() > _CONDITION_LIMIT:
                raise ModelError(
                    f"{source}: actuator map T cannot be inverted in double precision: its "
                    f"coefficients range from {nonzero.min():.3g} to {nonzero.max():.3g} "
                    f"(actuator '{self.names[i]}', joint '{self.joint_names[j]}': "
                    f"{self.matrix[i, j]:.3g})")
            raise ModelError(f"{source}: actuator map T is singular (condition number "
                             f"{condition:.3g}): the actuators cannot set every joint")


def actuated_joint_names(plant) -> tuple[str, ...]:
    """Names of the joints driven by the plant's actuators, in actuator order."""
    return tuple(plant.get_joint_actuator(index).joint().name()
                 for index in plant.GetJointActuatorIndices())


def default_actuator_map(plant) -> ActuatorMap:
    """T = identity: the plant's own actuators, one per actuated joint."""
    names = [plant.get_joint_actuator(i).name() for i in plant.GetJointActuatorIndices()]
    return ActuatorMap.identity(names, actuated_joint_names(plant))


def read_actuator_map(root: ET.Element, actuated_joints, source: str) -> ActuatorMap | None:
    """The map in a parsed URDF ``<robot>`` element, or None if it has none.
    Columns follow ``actuated_joints`` (the plant's actuator order); a joint the
    map names outside that list is an error."""
    maps = [child for child in root if _local_name(child.tag) == "actuator_map"]
    if not maps:
        return None
    foreign = [child.tag for child in maps if child.tag != f"{{{NAMESPACE}}}actuator_map"]
    if foreign:
        raise ModelError(f"{source}: <actuator_map> must be in the namespace "
                         f"xmlns:decoupled=\"{NAMESPACE}\", found {foreign[0]}")
    if len(maps) > 1:
        raise ModelError(f"{source}: more than one <decoupled:actuator_map>")
    columns = {name: j for j, name in enumerate(actuated_joints)}
    names, rows = [], []
    for actuator in maps[0]:
        if actuator.tag != f"{{{NAMESPACE}}}actuator":
            raise ModelError(f"{source}: unexpected <{_local_name(actuator.tag)}> in "
                             "<decoupled:actuator_map> (expected <decoupled:actuator>)")
        name = _required(actuator, "name", source)
        row = np.zeros(len(columns))
        for term in actuator:
            if term.tag != f"{{{NAMESPACE}}}joint":
                raise ModelError(f"{source}: unexpected <{_local_name(term.tag)}> in "
                                 f"actuator '{name}' (expected <decoupled:joint>)")
            joint = _required(term, "name", source)
            if joint not in columns:
                raise ModelError(f"{source}: actuator map: actuator '{name}' uses joint "
                                 f"'{joint}', which is not an actuated joint of the model "
                                 f"(actuated: {', '.join(actuated_joints) or 'none'})")
            try:
                row[columns[joint]] += float(_required(term, "coefficient", source))
            except ValueError:
                raise ModelError(f"{source}: actuator map: coefficient of '{joint}' in "
                                 f"'{name}' is not a number") from None
        names.append(name)
        rows.append(row)
    if not rows:
        raise ModelError(f"{source}: <decoupled:actuator_map> lists no actuators")
    return ActuatorMap(names, tuple(actuated_joints), np.array(rows))


def actuator_map_xml(actuator_map: ActuatorMap, indent: str = "  ") -> str:
    """The ``<decoupled:actuator_map>`` element for a URDF (without a
    trailing newline). Zero coefficients are left out."""
    lines = [f"{indent}<decoupled:actuator_map>"]
    for name, row in zip(actuator_map.names, actuator_map.matrix):
        lines.append(f'{indent}  <decoupled:actuator name="{name}">')
        for joint, coefficient in zip(actuator_map.joint_names, row):
            if coefficient != 0:
                lines.append(f'{indent}    <decoupled:joint name="{joint}" '
                             f'coefficient="{coefficient:.12g}"/>')
        lines.append(f"{indent}  </decoupled:actuator>")
    lines.append(f"{indent}</decoupled:actuator_map>")
    return "\n".join(lines)


def _quoted(names) -> str:
    return ", ".join(f"'{name}'" for name in names)


def _local_name(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _required(element: ET.Element, attribute: str, source: str) -> str:
    value = element.get(attribute)
    if value is None:
        raise ModelError(f"{source}: <decoupled:{_local_name(element.tag)}> needs a "
                         f"'{attribute}' attribute")
    return value
