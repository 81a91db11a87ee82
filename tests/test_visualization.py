"""Posed geometry from Drake (ArmScene), the matplotlib drawing and `decoupled draw`."""

import math

import numpy as np
import pytest

from decoupled.cli import main
from decoupled.errors import InputError
from decoupled.visualization.drawing import Panel, draw_arms, printable, tessellate
from decoupled.visualization.scene import ArmScene


@pytest.fixture(scope="module")
def scenes():
    return {name: ArmScene(name) for name in
            ("2r_coupled", "2r_decoupled", "kr16_original", "kr16_decoupled")}


def random_configurations(scene, count=6, seed=5):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.5, 1.5, scene.plant.num_positions()) for _ in range(count)]


def test_joint_axes_of_the_2r_arm_at_zero(scenes):
    scene = scenes["2r_decoupled"]
    scene.set_positions([0.0, 0.0])
    axes = {a.name: a for a in scene.joint_axes()}
    assert np.allclose(axes["joint_1"].origin, 0) and np.allclose(axes["joint_1"].direction,
                                                                  [0, 0, 1])
    assert np.allclose(axes["joint_2"].origin, [0, 0, 0.3])
    assert np.allclose(np.abs(axes["joint_2"].direction), [0, 1, 0], atol=1e-11)


def test_joint_axes_turn_with_joint_1(scenes):
    scene = scenes["kr16_original"]
    scene.set_positions([math.pi / 2, 0.0, 0.0])
    axes = {a.name: a for a in scene.joint_axes()}
    # Joint 2's axis is link 1's -y; a quarter turn about z takes it to +x.
    assert np.allclose(axes["joint_2"].direction, [1, 0, 0], atol=1e-11)
    assert np.allclose(axes["joint_3"].origin, [0, 0.93, 0.52], atol=1e-11)


@pytest.mark.parametrize("name, balanced", [("2r_decoupled", True), ("kr16_decoupled", True),
                                            ("2r_coupled", False), ("kr16_original", False)])
def test_the_redesigns_centre_of_mass_does_not_move(scenes, name, balanced):
    """Gravity balancing, seen from the drawing's data: the whole arm's centre
    of mass stays put on the redesigns and moves on the originals."""
    scene = scenes[name]
    centres = []
    for q in random_configurations(scene):
        scene.set_positions(q)
        (arm,) = [c for c in scene.centres_of_mass() if c.body is None]
        centres.append(arm.position)
    spread = np.max(np.ptp(np.array(centres), axis=0))
    assert (spread < 1e-9) == balanced


def test_link_2_centre_of_mass_sits_at_the_axes_intersection(scenes):
    scene = scenes["2r_decoupled"]
    for q in random_configurations(scene):
        scene.set_positions(q)
        link_2 = next(c for c in scene.centres_of_mass() if c.body == "link_2")
        assert np.allclose(link_2.position, [0, 0, 0.3], atol=1e-9)


def test_moving_mass(scenes):
    assert scenes["kr16_original"].moving_mass() == pytest.approx(245.0)
    assert scenes["kr16_decoupled"].moving_mass() == pytest.approx(648.7, abs=0.05)


def test_shapes_follow_the_links(scenes):
    scene = scenes["kr16_original"]
    scene.set_positions([0.0, 0.0, 0.0])
    shapes = {s.name: s for s in scene.shapes()}
    assert shapes["base"].body == "world"
    # Link 3's cylinder: centred at lc3 = 0.405 m along it, from joint 3 at (0.93, 0, 0.52).
    assert np.allclose(shapes["link_3_structure"].X_WG.translation(), [0.93 + 0.405, 0, 0.52])
    assert shapes["link_3_structure"].rgba == pytest.approx((0.93, 0.45, 0.05, 1.0))


def test_positions_from_degrees(scenes):
    scene = scenes["kr16_original"]
    assert np.allclose(scene.positions_from_degrees([90, 0, -45]),
                       [math.pi / 2, 0, -math.pi / 4])
    with pytest.raises(InputError, match=r"has 3 joints .* got 2 value"):
        scene.positions_from_degrees([1, 2])
    with pytest.raises(InputError, match=r"joint joint_1 at 400 deg is outside its limits "
                                         r"\[-\d+, \d+\] deg"):
        scene.positions_from_degrees([400, 0, 0])
    with pytest.raises(InputError, match="must be finite"):
        scene.set_positions([0, math.nan, 0])


URDF = """<?xml version="1.0"?>
<robot name="user_arm">
  <link name="base"><inertial><mass value="3"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>{base}</link>
  <link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>{arm}</link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="0" upper="1" effort="5" velocity="1"/></joint>
  <transmission name="t"><type>transmission_interface/SimpleTransmission</type>
    <joint name="slide"/><actuator name="m"/></transmission>
</robot>
"""


def write_urdf(tmp_path, base="", arm=""):
    path = tmp_path / "user_arm.urdf"
    path.write_text(URDF.format(base=base, arm=arm))
    return path


def test_a_user_urdf_with_collision_geometry_only_is_drawn_from_it(tmp_path):
    collision = '<collision><geometry><box size="0.1 0.2 0.3"/></geometry></collision>'
    scene = ArmScene(write_urdf(tmp_path, arm=collision))
    assert scene.has_visuals is False
    assert scene.joint_names == ("slide",)
    assert np.allclose(scene.positions_from_degrees([0.25]), [0.25])  # metres
    scene.set_positions([0.25])
    (shape,) = scene.shapes()
    assert np.allclose(shape.X_WG.translation(), [0, 0, 0.25])
    assert scene.moving_mass() == 1.0  # the base is welded to the world


def test_a_urdf_without_geometry_draws_its_kinematics(tmp_path):
    scene = ArmScene(write_urdf(tmp_path))
    assert scene.shapes() == []
    assert len(scene.skeleton()) == 1  # joint origin to the arm's centre of mass
    path = draw_arms([Panel(scene, np.array([0.5]))], path=tmp_path / "k.png")
    assert path.stat().st_size > 5_000


def test_a_mesh_is_drawn_as_its_convex_hull(tmp_path):
    from pydrake.geometry import Mesh

    obj = tmp_path / "tetra.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    faces = tessellate(Mesh(str(obj), 2.0))
    assert len(faces) == 4 and all(f.shape == (4, 3) for f in faces)
    assert np.max(np.vstack(faces)) == pytest.approx(2.0)


def test_every_face_is_a_quad():
    """Polygons of one length: matplotlib pads ragged ones with garbage."""
    from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, HalfSpace, Sphere

    for shape in (Box(1, 2, 3), Cylinder(0.1, 1), Sphere(0.2), Capsule(0.1, 0.5),
                  Ellipsoid(0.1, 0.2, 0.3)):
        faces = tessellate(shape)
        assert faces and all(f.shape == (4, 3) for f in faces)
    with pytest.raises(InputError, match="cannot draw a HalfSpace"):
        tessellate(HalfSpace())


def test_two_panels_twice_in_one_process(tmp_path, scenes):
    """Warnings are errors: a second multi-panel figure used to overflow."""
    for k in range(2):
        q = np.radians([30, 30])
        path = draw_arms([Panel(scenes["2r_coupled"], q, "a"), Panel(scenes["2r_decoupled"], q,
                                                                    "b")],
                         path=tmp_path / f"two{k}.png", title="t", note="n")
        assert path.stat().st_size > 20_000


def test_draw_command(tmp_path, capsys):
    out = tmp_path / "kr16.png"
    assert main(["draw", "--robot", "kr16", "--compare", "--q", "30", "35", "-60",
                 "--out", str(out)]) == 0
    assert out.stat().st_size > 30_000
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    svg = tmp_path / "arm.svg"
    assert main(["draw", "2r_coupled", "--view", "10", "30", "--out", str(svg)]) == 0
    assert svg.read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize("args, message", [
    ([], "give either --robot 2r|kr16 or a URDF"),
    (["2r_coupled", "--robot", "2r"], "give either --robot 2r|kr16 or a URDF"),
    (["2r_coupled", "--original"], "--original and --compare go with --robot"),
    (["--robot", "2r", "--original", "--compare"], "give --original or --compare, not both"),
    (["--robot", "2r", "--q", "10"], "has 2 joints (joint_1, joint_2), got 1 value"),
    (["no_such.urdf"], "no such file"),
])
def test_draw_errors_are_exit_2(tmp_path, capsys, args, message):
    out = tmp_path / "x.png"
    assert main(["draw", *args, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_draw_checks_the_output_suffix_first(tmp_path, capsys):
    assert main(["draw", "--robot", "2r", "--out", str(tmp_path / "x.jpg")]) == 2
    assert "must end in .png, .svg, .pdf" in capsys.readouterr().err


@pytest.mark.parametrize("visual, message", [
    ('<visual><geometry><mesh filename="missing.obj"/></geometry></visual>',
     "missing.obj' which does not exist"),
    ('<visual><geometry><box size="1 1 1"/></geometry><material name="nothing"/></visual>',
     "Material 'nothing' not previously defined"),
])
def test_geometry_is_parsed_strictly_too(tmp_path, capsys, visual, message):
    """Loading with a SceneGraph reads the geometry; what Drake only warns
    about is a one-line error here (loading without one ignores visuals)."""
    path = write_urdf(tmp_path, arm=visual)
    assert main(["draw", str(path), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"decoupled draw: error: {path}: line ") and message in err
    from decoupled.models import load_model

    assert load_model(path).plant.num_positions() == 1


def test_printable_keeps_line_breaks_and_replaces_other_controls():
    # A two-line title stays two lines; a URDF name's control characters are not drawn.
    assert printable("original (Table I)\nkr16_original") == "original (Table I)\nkr16_original"
    assert printable("link\x00\t\x1b1") == "link???1"


def _labels(panels):
    from decoupled.visualization.drawing import legend_handles

    return [handle.get_label() for handle in legend_handles(panels)]


def test_the_paper_is_named_only_for_the_bundled_models(tmp_path, scenes):
    from decoupled.models.bundled import bundled_path

    q = np.zeros(3)
    bundled = _labels([Panel(scenes["kr16_original"], q)])
    assert "the structure as designed (the paper's parts)" in bundled
    copy = tmp_path / "myarm.urdf"
    copy.write_text(bundled_path("kr16_original").read_text())
    user = _labels([Panel(ArmScene(copy), q)])
    assert "the structure as designed" in user
    assert not any("paper" in label for label in user), user
    # Side by side with a bundled model, the shared legend does not claim the paper either.
    mixed = _labels([Panel(scenes["kr16_original"], q), Panel(ArmScene(copy), q)])
    assert not any("paper" in label for label in mixed), mixed
    both = _labels([Panel(scenes["kr16_original"], q), Panel(scenes["kr16_decoupled"], q)])
    assert {"the structure as designed (the paper's parts)",
            "mass added by the redesign (counterweights)"} <= set(both)
