"""The KR 16 models: Table I as built, the computed redesign, the paper's."""

import math

import numpy as np
import pytest

from decoupled.errors import ModelError
from decoupled.models import kr16, load_model
from decoupled.models.urdf_writer import to_urdf

GRAVITY = 9.81
TABLE = dict(l=(0.52, 0.93, 0.81), m=(122, 83, 40), lc=(0.26, 0.465, 0.405),
             Ix=(3.52, 0.82, 0.13), Iy=(3.52, 6.43, 2.25), Iz=(1.56, 6.43, 2.25))


def test_table_i_is_the_papers():
    table = kr16.TableI.from_paper()
    for key, values in TABLE.items():
        assert getattr(table, key) == values


def drake_dynamics(model, q):
    plant = model.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return plant.CalcMassMatrix(context), plant.CalcGravityGeneralizedForces(context)


def drake_link(model, name):
    """(mass, centre of mass, inertia about the centre of mass) of a link as
    Drake parsed it, in the link frame."""
    body = model.plant.GetBodyByName(name)
    spatial = body.default_spatial_inertia()
    com = spatial.get_com()
    about_com = spatial.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    return spatial.get_mass(), com, about_com


@pytest.fixture(scope="module")
def original():
    return load_model("kr16_original")


@pytest.fixture(scope="module")
def decoupled():
    return load_model("kr16_decoupled")


@pytest.fixture(scope="module")
def design():
    return kr16.redesign()


def test_original_gravity_torque_at_q0_matches_table_i(original):
    (_, l2, _), (_, m2, m3), (_, lc2, lc3) = TABLE["l"], TABLE["m"], TABLE["lc"]
    # Arm horizontal: joint 2 carries link 2 at lc2 and link 3 at l2 + lc3.
    expected = [0, GRAVITY * (m2 * lc2 + m3 * (l2 + lc3)), GRAVITY * m3 * lc3]
    assert expected[1] == pytest.approx(902.47095)
    _, g = drake_dynamics(original, [0, 0, 0])
    # Drake's gravity generalized force pulls the arm down (negative q2, q3).
    np.testing.assert_allclose(-g, expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(kr16.original_gravity_torques(), expected, rtol=1e-12)


@pytest.mark.parametrize("q", [(0.3, 0.5, -0.8), (-2.0, 1.4, 2.1)])
def test_original_gravity_and_planar_inertias_match_the_closed_form(original, q):
    (_, l2, _), (_, m2, m3), (_, lc2, lc3) = TABLE["l"], TABLE["m"], TABLE["lc"]
    Iz2, Iz3 = TABLE["Iz"][1:]
    _, q2, q3 = q
    M, g = drake_dynamics(original, q)
    np.testing.assert_allclose(g, [0, -GRAVITY * ((m2 * lc2 + m3 * l2) * math.cos(q2)
                                                  + m3 * lc3 * math.cos(q2 + q3)),
                                   -GRAVITY * m3 * lc3 * math.cos(q2 + q3)],
                               rtol=1e-10, atol=1e-9)
    # Joints 2 and 3 form a planar two-link arm.
    M23 = Iz3 + m3 * (lc3**2 + l2 * lc3 * math.cos(q3))
    M22 = Iz2 + m2 * lc2**2 + Iz3 + m3 * (l2**2 + lc3**2 + 2 * l2 * lc3 * math.cos(q3))
    np.testing.assert_allclose(M[1:, 1:], [[M22, M23], [M23, Iz3 + m3 * lc3**2]],
                               rtol=1e-10)


def test_redesign_balances_gravity(design):
    link_2, link_3 = design.links[1:]
    np.testing.assert_allclose(link_3.com, 0, atol=1e-15)  # lc3 = 0
    np.testing.assert_allclose(link_2.com[1:], 0, atol=1e-15)
    m2, m3 = design.masses[1:]
    assert m2 * design.r2 == pytest.approx(m3 * TABLE["l"][1], rel=1e-13)
    assert design.r2 > 0  # behind joint 2, outside O2O3


def test_redesign_satisfies_conditions_12_and_13(design):
    m2, m3 = design.masses[1:]
    l2 = TABLE["l"][1]
    assert design.Ix2 == pytest.approx(design.Iy2 + m3 * l2**2 + m2 * design.r2**2,
                                       rel=1e-13)
    assert design.Ix3 == pytest.approx(design.Iy3, rel=1e-13)
    for body in design.links:
        inertia = body.inertia
        assert np.all(inertia - np.diag(np.diag(inertia)) == 0)  # principal link axes


def test_redesign_bodies_are_physical(design):
    for body in design.links:
        assert body.is_physical()
        small, middle, large = body.principal_moments()
        assert large <= small + middle


def test_redesign_keeps_table_i_inside(design):
    # The counterweights only add mass: each link is Table I's plus a pair.
    for i, pair in ((1, design.counterweight_2), (2, design.counterweight_3)):
        assert design.masses[i] == pytest.approx(TABLE["m"][i] + pair.total_mass)
        assert pair.lateral_offset == kr16.DEFAULT_LATERAL_OFFSET


def test_drake_sees_the_redesigned_links_as_designed(decoupled, design):
    m2, com2, I2 = drake_link(decoupled, "link_2")
    m3, com3, I3 = drake_link(decoupled, "link_3")
    l2 = TABLE["l"][1]
    r2 = -com2[0]
    np.testing.assert_allclose(com3, 0, atol=1e-12)
    assert m2 * r2 == pytest.approx(m3 * l2, rel=1e-10)
    assert I2[0, 0] == pytest.approx(I2[1, 1] + m3 * l2**2 + m2 * r2**2, rel=1e-10)  # (12)
    assert I3[0, 0] == pytest.approx(I3[1, 1], rel=1e-10)  # (13)
    for name in ("link_1", "link_2", "link_3"):
        body = decoupled.plant.GetBodyByName(name)
        assert body.default_spatial_inertia().IsPhysicallyValid()


def test_redesigned_actuator_inertias_match_eqs_15_to_17(decoupled, design):
    T = decoupled.actuator_map.matrix
    T_inverse = np.linalg.inv(T)
    for q in ([0, 0, 0], [1.0, -0.5, 2.0], [-3.0, 2.5, -2.0]):
        M, g = drake_dynamics(decoupled, q)
        np.testing.assert_allclose(T_inverse.T @ M @ T_inverse,
                                   np.diag(design.actuator_inertias), rtol=1e-10,
                                   atol=1e-8)
        np.testing.assert_allclose(g, 0, atol=1e-8)


def test_redesign_is_heavier_than_the_paper_says(design):
    paper_values = kr16.paper_formula_inertias()
    np.testing.assert_allclose(paper_values, [61.5088, 57.6988, 2.25], rtol=1e-5)
    # A physical redesign needs Iz2 >= Ix2 - Iy2, so every motor sees more.
    assert all(ours > theirs for ours, theirs in zip(design.actuator_inertias, paper_values))


@pytest.mark.parametrize("offset", [0.4, 0.9])
def test_redesign_holds_for_other_lateral_offsets(offset, tmp_path):
    from decoupled.decoupling import check_decoupling

    design = kr16.redesign(lateral_offset=offset)
    path = tmp_path / "kr16.urdf"
    path.write_text(to_urdf(kr16.decoupled_arm(design), generator="test"))
    model = load_model(path)
    report = check_decoupling(model.plant, model.actuator_map, samples=20)
    assert report.decoupled
    np.testing.assert_allclose(report.actuator_inertias, design.actuator_inertias,
                               rtol=1e-10)


def test_papers_printed_redesign_is_not_a_rigid_body():
    link_1, link_2, link_3 = kr16.paper_printed_redesign()
    assert link_2.inertia[0, 0] == pytest.approx(57.6988, rel=1e-5)
    assert not link_2.is_physical()
    assert link_2.triangle_margin() < -40  # 6.43 + 6.43 - 57.7
    assert link_1.is_physical() and link_3.is_physical()


def test_papers_printed_redesign_is_rejected_by_the_loader(tmp_path):
    path = tmp_path / "kr16_paper_printed.urdf"
    path.write_text(to_urdf(kr16.paper_printed_arm(), generator="test"))
    with pytest.raises(ModelError, match=r"link 'link_2' has a non-physical inertia.*"
                                         r"triangle inequality"):
        load_model(path)


def test_redesign_actuator_map_relocates_motor_3(decoupled):
    actuator_map = decoupled.actuator_map
    assert actuator_map.names == ("motor_1", "motor_2", "motor_3")
    assert actuator_map.joint_names == ("joint_1", "joint_2", "joint_3")
    np.testing.assert_array_equal(actuator_map.matrix, [[1, 0, 0], [0, 1, 0], [0, 1, 1]])
    np.testing.assert_allclose(actuator_map.joint_torques([0, 0, 5.0]), [0, 5.0, 5.0])
