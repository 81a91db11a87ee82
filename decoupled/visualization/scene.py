"""What an arm looks like at a configuration, from Drake's own data.

:class:`ArmScene` loads any URDF with a ``SceneGraph``
(:func:`decoupled.models.load_model` with ``scene_graph=``) and, for joint
positions q, gives world-frame poses of its visual shapes, its joint axes,
each link's centre of mass and the whole arm's, and a skeleton through the
joint origins. Everything comes from the plant's kinematics, the SceneGraph's
geometry (illustration role; the collision geometry if the URDF has no
visual) and the plant's mass properties, so it works on a user's URDF as on
the bundled ones.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from decoupled.errors import InputError

DEFAULT_RGBA = (0.72, 0.72, 0.72, 1.0)


@dataclasses.dataclass(frozen=True, eq=False)
class PlacedShape:
    """A Drake shape at pose ``X_WG`` (RigidTransform) with colour ``rgba``."""

    name: str
    body: str
    shape: object  # pydrake.geometry.Shape
    X_WG: object
    rgba: tuple[float, float, float, float]


@dataclasses.dataclass(frozen=True)
class JointAxis:
    """A revolute or prismatic joint: ``origin`` (m) and unit ``direction``
    in the world frame."""

    name: str
    kind: str
    origin: np.ndarray
    direction: np.ndarray


@dataclasses.dataclass(frozen=True)
class CentreOfMass:
    """A body's (or, with ``body`` None, the arm's) mass (kg) and centre of
    mass (m, world frame)."""

    body: str | None
    mass: float
    position: np.ndarray


#: Larger than any arm: a visual beyond it is a typo (units, exponent) to report.
MAX_VISUAL_SIZE = 1e3  # m


def bounding_radius(shape) -> float:
    """The radius (m) of a ball about a primitive shape's origin that holds it
    (0 for meshes, which are measured from their vertices)."""
    from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Sphere

    if isinstance(shape, Sphere):
        return shape.radius()
    if isinstance(shape, Cylinder):
        return math.hypot(shape.radius(), shape.length() / 2)
    if isinstance(shape, Capsule):
        return shape.radius() + shape.length() / 2
    if isinstance(shape, Box):
        return 0.5 * math.sqrt(shape.width()**2 + shape.depth()**2 + shape.height()**2)
    if isinstance(shape, Ellipsoid):
        return max(shape.a(), shape.b(), shape.c())
    return 0.0


def check_visual_extent(name: str, body: str, extent: float) -> None:
    """InputError if a visual reaches ``extent`` (m) beyond MAX_VISUAL_SIZE."""
    if not extent <= MAX_VISUAL_SIZE:
        raise InputError(f"visual {name!r} of {body} reaches {extent:.3g} m from its "
                         f"link's origin (more than {MAX_VISUAL_SIZE:g} m): check its "
                         "geometry's size and origin")


class ArmScene:
    """A model loaded with its geometry, posed at joint positions.

    Args:
        name_or_path: a bundled model name or a URDF path.

    Attributes:
        model: the LoadedModel (its plant registered with ``scene_graph``).
        scene_graph: the SceneGraph holding the model's geometry.
    """

    def __init__(self, name_or_path):
        from pydrake.geometry import SceneGraph

        from decoupled.models.loading import load_model

        self.scene_graph = SceneGraph()
        self.model = load_model(name_or_path, scene_graph=self.scene_graph)
        self._context = self.model.plant.CreateDefaultContext()
        self._geometries = self._find_geometries()
        inspector = self.scene_graph.model_inspector()
        for body, gid in self._geometries:
            offset = float(np.linalg.norm(inspector.GetPoseInFrame(gid).translation()))
            check_visual_extent(inspector.GetName(gid).split("::")[-1], body.name(),
                                offset + bounding_radius(inspector.GetShape(gid)))

    @property
    def plant(self):
        return self.model.plant

    @property
    def name(self) -> str:
        return self.model.name

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the joints with positions, in the plant's position order."""
        plant = self.plant
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(self.model.model_instance)
                  if plant.get_joint(j).num_positions() > 0]
        return tuple(j.name() for j in sorted(joints, key=lambda j: j.position_start()))

    def positions_from_degrees(self, values) -> np.ndarray:
        """q from one value per joint in ``joint_names`` order: degrees for a
        revolute joint, metres for a prismatic one. Raises InputError for a
        wrong count, a value outside the joint's limits or a joint with several
        positions (e.g. a ball joint)."""
        plant = self.plant
        values = [float(v) for v in np.atleast_1d(values)]
        joints = [plant.GetJointByName(name, self.model.model_instance)
                  for name in self.joint_names]
        several = [j.name() for j in joints if j.num_positions() != 1]
        if several:
            raise InputError(f"{self.name}: joint(s) {', '.join(several)} have several "
                             "positions; give configurations to ArmScene.set_positions")
        if len(values) != len(joints):
            raise InputError(f"{self.name} has {len(joints)} joints "
                             f"({', '.join(self.joint_names)}), got {len(values)} value(s)")
        q = np.zeros(plant.num_positions())
        for joint, value in zip(joints, values):
            position = math.radians(value) if joint.type_name() == "revolute" else value
            low, high = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
            if not low - 1e-12 <= position <= high + 1e-12:
                unit, scale = ("deg", math.degrees) if joint.type_name() == "revolute" \
                    else ("m", float)
                raise InputError(f"{self.name}: joint {joint.name()} at {value:g} {unit} is "
                                 f"outside its limits [{scale(low):g}, {scale(high):g}] {unit}")
            q[joint.position_start()] = position
        return q

    @property
    def has_visuals(self) -> bool:
        return self._role_name == "illustration"

    def set_positions(self, q) -> None:
        """Poses the arm at ``q`` (rad or m, the plant's position order)."""
        q = np.asarray(q, dtype=float).reshape(-1)
        n = self.plant.num_positions()
        if q.size != n:
            raise InputError(f"{self.name} has {n} joint position(s) "
                             f"({', '.join(self.joint_names)}), got {q.size}")
        if not np.all(np.isfinite(q)):
            raise InputError(f"joint positions must be finite, got {q.tolist()}")
        self.plant.SetPositions(self._context, q)

    def shapes(self) -> list[PlacedShape]:
        """Every visual shape at the current configuration."""
        inspector = self.scene_graph.model_inspector()
        out = []
        for body, gid in self._geometries:
            X_WB = self.plant.EvalBodyPoseInWorld(self._context, body)
            out.append(PlacedShape(
                name=inspector.GetName(gid).split("::")[-1], body=body.name(),
                shape=inspector.GetShape(gid), X_WG=X_WB @ inspector.GetPoseInFrame(gid),
                rgba=self._colour(gid)))
        return out

    def joint_axes(self) -> list[JointAxis]:
        """Axes of the revolute and prismatic joints at the current configuration."""
        plant = self.plant
        out = []
        for index in plant.GetJointIndices(self.model.model_instance):
            joint = plant.get_joint(index)
            kind = joint.type_name()
            if kind == "revolute":
                axis = joint.revolute_axis()
            elif kind == "prismatic":
                axis = joint.translation_axis()
            else:
                continue
            X_WJ = plant.CalcRelativeTransform(self._context, plant.world_frame(),
                                               joint.frame_on_child())
            direction = X_WJ.rotation().multiply(np.asarray(axis, dtype=float))
            out.append(JointAxis(joint.name(), kind, X_WJ.translation().copy(),
                                 direction / np.linalg.norm(direction)))
        return out

    def centres_of_mass(self) -> list[CentreOfMass]:
        """Each body with mass, then the whole arm (``body`` None)."""
        plant = self.plant
        out = []
        for index in plant.GetBodyIndices(self.model.model_instance):
            body = plant.get_body(index)
            mass = body.get_mass(self._context)
            if not mass > 0:
                continue
            p_BoBcm = body.CalcCenterOfMassInBodyFrame(self._context)
            X_WB = plant.EvalBodyPoseInWorld(self._context, body)
            out.append(CentreOfMass(body.name(), float(mass), X_WB.multiply(p_BoBcm)))
        if out:
            total = sum(c.mass for c in out)
            position = sum(c.mass * c.position for c in out) / total
            out.append(CentreOfMass(None, float(total), position))
        return out

    def moving_mass(self) -> float:
        """Mass (kg) of the bodies not welded to the world."""
        plant = self.plant
        fixed = {b.index() for b in plant.GetBodiesWeldedTo(plant.world_body())}
        return float(sum(plant.get_body(b).get_mass(self._context)
                         for b in plant.GetBodyIndices(self.model.model_instance)
                         if b not in fixed))

    def skeleton(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Segments from each joint's origin to the origins of the joints on
        its child link (and to a childless link's centre of mass)."""
        plant = self.plant
        axes = {a.name: a for a in self.joint_axes()}
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(self.model.model_instance)]
        coms = {c.body: c.position for c in self.centres_of_mass() if c.body}
        segments = []
        for joint in joints:
            if joint.name() not in axes:
                continue
            start = axes[joint.name()].origin
            children = [j for j in joints if j.parent_body().index() == joint.child_body().index()
                        and j.name() in axes]
            ends = ([axes[c.name()].origin for c in children] if children
                    else [coms[joint.child_body().name()]]
                    if joint.child_body().name() in coms else [])
            segments += [(start, end) for end in ends if np.linalg.norm(end - start) > 0]
        return segments

    def characteristic_length(self) -> float:
        """A length (m) that sizes markers and axis lines: the largest extent
        of the joint origins, centres of mass and shape centres."""
        points = [a.origin for a in self.joint_axes()]
        points += [c.position for c in self.centres_of_mass()]
        points += [s.X_WG.translation() for s in self.shapes()]
        if len(points) < 2:
            return 1.0
        points = np.array(points)
        extent = float(np.max(np.ptp(points, axis=0)))
        return extent if extent > 0 and math.isfinite(extent) else 1.0

    # Internals -------------------------------------------------------------

    def _find_geometries(self):
        from pydrake.geometry import Role

        plant = self.plant
        inspector = self.scene_graph.model_inspector()
        bodies = [plant.world_body()] + [plant.get_body(b) for b in
                                          plant.GetBodyIndices(self.model.model_instance)]
        for role, name in ((Role.kIllustration, "illustration"), (Role.kProximity, "collision")):
            found = []
            for body in bodies:
                frame = plant.GetBodyFrameIdIfExists(body.index())
                if frame is None:
                    continue
                found += [(body, gid) for gid in inspector.GetGeometries(frame, role)]
            if found:
                self._role_name = name
                return found
        self._role_name = "none"
        return []

    def _colour(self, gid) -> tuple[float, float, float, float]:
        inspector = self.scene_graph.model_inspector()
        properties = inspector.GetIllustrationProperties(gid)
        if properties is None or not properties.HasProperty("phong", "diffuse"):
            return DEFAULT_RGBA
        rgba = properties.GetProperty("phong", "diffuse")
        return (rgba.r(), rgba.g(), rgba.b(), rgba.a())
