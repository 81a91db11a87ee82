"""Visual geometry of the bundled arms: drawn where the parts are, without
changing the dynamics."""

import math

import numpy as np
import pytest
from pydrake.geometry import Role, SceneGraph

from decoupled.decoupling import check_decoupling
from decoupled.models import BUNDLED_MODELS, kr16, load_model, spatial_2r, visuals
from decoupled.models.bundled import GENERATORS
from decoupled.models.rigid_body import RigidBody, steel_sphere_radius
from decoupled.models.urdf_writer import Link, SerialArm, materials, to_urdf, without_visuals


def write_arm(tmp_path, arm, name):
    path = tmp_path / f"{name}.urdf"
    path.write_text(to_urdf(arm, generator="test"), encoding="utf-8")
    return path


def sample_configurations(plant, count, seed=7):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-math.pi, math.pi, plant.num_positions()) for _ in range(count)]


@pytest.mark.parametrize("name", BUNDLED_MODELS)
def test_visuals_leave_the_dynamics_bitwise_identical(tmp_path, name):
    arm = GENERATORS[name]()
    assert any(link.visuals for link in arm.links)
    bare = load_model(write_arm(tmp_path, without_visuals(arm), "bare"))
    drawn = load_model(write_arm(tmp_path, arm, "drawn"))
    with_geometry = load_model(write_arm(tmp_path, arm, "geometry"), scene_graph=SceneGraph())
    contexts = [(m.plant, m.plant.CreateDefaultContext()) for m in (bare, drawn, with_geometry)]
    for q in sample_configurations(bare.plant, 25):
        matrices, gravity = [], []
        for plant, context in contexts:
            plant.SetPositions(context, q)
            plant.SetVelocities(context, np.ones(plant.num_velocities()))
            matrices.append(plant.CalcMassMatrix(context))
            gravity.append(np.concatenate([plant.CalcGravityGeneralizedForces(context),
                                           plant.CalcBiasTerm(context)]))
        for other in (1, 2):
            assert np.array_equal(matrices[0], matrices[other])
            assert np.array_equal(gravity[0], gravity[other])
    reports = [check_decoupling(m.plant, m.actuator_map).to_dict()
               for m in (bare, drawn, with_geometry)]
    assert reports[0] == reports[1] == reports[2]


def test_committed_models_match_their_visual_free_inertials():
    """The generated text differs from the visual-free one only by visuals,
    materials and comments."""
    import xml.etree.ElementTree as ET

    def dynamics_elements(text):
        root = ET.fromstring(text)
        for material in root.findall("material"):
            root.remove(material)
        for link in root.findall("link"):
            for visual in link.findall("visual"):
                link.remove(visual)
        for element in root.iter():
            element.text = (element.text or "").strip() or None
            element.tail = None
        return ET.tostring(root)

    for generator in GENERATORS.values():
        arm = generator()
        assert (dynamics_elements(to_urdf(arm, "x"))
                == dynamics_elements(to_urdf(without_visuals(arm), "x")))


def geometries(model, scene_graph):
    """{visual name: (body name, X_BG)} of the illustration geometry."""
    inspector = scene_graph.model_inspector()
    plant = model.plant
    bodies = [plant.world_body()] + [plant.get_body(b) for b in
                                     plant.GetBodyIndices(model.model_instance)]
    out = {}
    for body in bodies:
        frame = plant.GetBodyFrameIdIfExists(body.index())
        for gid in inspector.GetGeometries(frame, Role.kIllustration):
            out[inspector.GetName(gid).split("::")[-1]] = (body, inspector.GetPoseInFrame(gid),
                                                           inspector.GetShape(gid), gid)
    return out


def colour(scene_graph, gid):
    rgba = scene_graph.model_inspector().GetIllustrationProperties(gid).GetProperty(
        "phong", "diffuse")
    return (rgba.r(), rgba.g(), rgba.b(), rgba.a())


@pytest.fixture(scope="module", params=BUNDLED_MODELS)
def drawn_model(request):
    scene_graph = SceneGraph()
    model = load_model(request.param, scene_graph=scene_graph)
    return model, scene_graph, geometries(model, scene_graph)


def test_every_link_is_drawn(drawn_model):
    model, _, found = drawn_model
    bodies = {body.name() for body, *_ in found.values()}
    plant = model.plant
    for index in plant.GetBodyIndices(model.model_instance):
        assert plant.get_body(index).name() in bodies


def test_added_mass_only_on_the_redesigns(drawn_model):
    model, scene_graph, found = drawn_model
    added = [name for name, (_, _, _, gid) in found.items()
             if colour(scene_graph, gid) == visuals.ADDED_MASS.rgba]
    if model.name in ("2r_decoupled", "kr16_decoupled"):
        assert added and all(name.startswith("counterweight") for name in added)
    else:
        assert added == []


MOTOR_AXES = {
    # visual -> the joint whose axis it sits on; the KR 16's motor 1 stands
    # beside joint 1 on the base (parallel), every other motor is coaxial.
    "2r_coupled": {"motor_1": "joint_1", "motor_2": "joint_2"},
    "2r_decoupled": {"motor_1": "joint_1", "motor_2": "joint_2"},
    "kr16_original": {"motor_2": "joint_2", "motor_3": "joint_3"},
    "kr16_decoupled": {"motor_2": "joint_2", "motor_3": "joint_2"},
}


def test_motors_sit_on_their_joint_axes(drawn_model):
    model, _, found = drawn_model
    plant = model.plant
    context = plant.CreateDefaultContext()
    for q in sample_configurations(plant, 5, seed=3):
        plant.SetPositions(context, q)
        for motor, joint_name in MOTOR_AXES[model.name].items():
            body, X_BG, _shape, _ = found[motor]
            X_WG = plant.EvalBodyPoseInWorld(context, body) @ X_BG
            joint = plant.GetJointByName(joint_name)
            X_WJ = plant.CalcRelativeTransform(context, plant.world_frame(),
                                               joint.frame_on_child())
            axis = X_WJ.rotation().multiply(joint.revolute_axis())
            motor_axis = X_WG.rotation().matrix()[:, 2]  # a cylinder's axis is its z
            offset = X_WG.translation() - X_WJ.translation()
            # 1e-9: the URDF writes π/2 to 12 digits.
            assert np.linalg.norm(np.cross(axis, motor_axis)) < 1e-9
            assert np.linalg.norm(offset - (offset @ axis) * axis) < 1e-9


def test_kr16_motor_1_stands_beside_joint_1():
    scene_graph = SceneGraph()
    model = load_model("kr16_original", scene_graph=scene_graph)
    body, X_BG, _, _ = geometries(model, scene_graph)["motor_1"]
    assert body.name() == "world"
    assert np.allclose(X_BG.rotation().matrix()[:, 2], [0, 0, 1])


def test_relocated_motor_3_is_on_link_1_and_the_original_at_the_elbow():
    placements = {}
    for name in ("kr16_original", "kr16_decoupled"):
        scene_graph = SceneGraph()
        found = geometries(load_model(name, scene_graph=scene_graph), scene_graph)
        placements[name] = found["motor_3"][0].name()
        assert ("belt_upper" in found) == (name == "kr16_decoupled")
    assert placements == {"kr16_original": "link_2", "kr16_decoupled": "link_1"}


@pytest.mark.parametrize("name, link, pair", [
    ("2r_decoupled", "link_2", lambda: spatial_2r.design().counterweight),
    ("kr16_decoupled", "link_2", lambda: kr16.redesign().counterweight_2),
    ("kr16_decoupled", "link_3", lambda: kr16.redesign().counterweight_3),
])
def test_counterweights_are_drawn_as_the_spheres_of_their_inertia(name, link, pair):
    pair = pair()
    scene_graph = SceneGraph()
    found = geometries(load_model(name, scene_graph=scene_graph), scene_graph)
    prefix = "counterweight" if name.startswith("2r") else f"counterweight_{link[-1]}"
    centres = []
    for side in ("pos", "neg"):
        body, X_BG, shape, _ = found[f"{prefix}_sphere_{side}"]
        assert body.name() == link
        assert shape.radius() == pytest.approx(steel_sphere_radius(pair.mass), rel=1e-11)
        centres.append(X_BG.translation())
    assert np.allclose(centres, pair.centres, rtol=0, atol=1e-11)
    # The spheres of that radius and mass are exactly the pair's inertia.
    spheres = [RigidBody.solid_sphere(pair.mass, c, pair.radius) for c in pair.centres]
    both = spheres[0] + spheres[1]
    assert np.array_equal(both.inertia, pair.body().inertia)


@pytest.mark.parametrize("i", range(3))
def test_kr16_links_are_drawn_as_the_cylinders_of_table_1(i):
    table = kr16.TableI.from_paper()
    body = table.link_body(i)
    radius, length = body.equivalent_cylinder(2 if i == 0 else 0)
    assert length == pytest.approx(table.l[i], rel=5e-3)
    assert 0.05 < radius < 0.2
    cylinder = RigidBody.solid_cylinder(body.mass, body.com, radius, length,
                                        axis=2 if i == 0 else 0)
    assert np.allclose(cylinder.inertia, body.inertia, rtol=1e-12, atol=0)


def test_equivalent_cylinder_inverts_solid_cylinder_and_rejects_a_flat_body():
    body = RigidBody.solid_cylinder(3.0, (0, 0, 0), 0.1, 0.7, axis=1)
    assert body.equivalent_cylinder(1) == pytest.approx((0.1, 0.7), rel=1e-12)
    flat = RigidBody.from_principal(1.0, (0, 0, 0), (1.0, 0.01, 0.01))
    with pytest.raises(ValueError, match="no solid cylinder along axis 0"):
        flat.equivalent_cylinder(0)


def test_rod_must_be_axis_aligned():
    assert visuals.rod("r", visuals.MOTOR, (0, 0, 0), (0, 2, 0), 0.1).xyz == (0, 1, 0)
    with pytest.raises(ValueError, match="must run along one axis"):
        visuals.rod("r", visuals.MOTOR, (0, 0, 0), (1, 1, 0), 0.1)


def test_two_colours_with_one_name_are_refused():
    red = visuals.Material("paint", (1, 0, 0, 1), "red")
    blue = visuals.Material("paint", (0, 0, 1, 1), "blue")
    arm = SerialArm("a", "", (Link("world", None, visuals=(
        visuals.sphere("s1", red, (0, 0, 0), 1), visuals.sphere("s2", blue, (0, 0, 0), 1))),),
        ())
    with pytest.raises(ValueError, match="two materials named 'paint'"):
        materials(arm)
