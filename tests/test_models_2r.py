"""The 2R models against closed forms written from the chosen part values."""

import math

import numpy as np
import pytest

from decoupled.models import load_model
from decoupled.models import spatial_2r as s2r

GRAVITY = 9.81


def link_2_about_joint(side_offset, counterweight=None):
    """Link 2's inertia about the axes' intersection O (link-2 frame: z along
    joint 2, x along the arm), its mass and its first moment Σ m x, summed
    from the parts by hand."""
    e = side_offset
    L, r = s2r.ARM_LENGTH, s2r.ARM_RADIUS
    m_arm, m_tool, m_hub = s2r.ARM_MASS, s2r.TOOL_MASS, s2r.HUB_MASS
    hub_transverse = m_hub * (3 * s2r.HUB_RADIUS**2 + s2r.HUB_LENGTH**2) / 12
    arm_transverse = m_arm * (3 * r**2 + L**2) / 12
    tool_own = 0.4 * m_tool * s2r.TOOL_RADIUS**2
    J = np.zeros((3, 3))
    J[0, 0] = hub_transverse + m_arm * r**2 / 2 + m_arm * e**2 + tool_own + m_tool * e**2
    J[1, 1] = (hub_transverse + arm_transverse + m_arm * ((L / 2)**2 + e**2)
               + tool_own + m_tool * (L**2 + e**2))
    J[2, 2] = (m_hub * s2r.HUB_RADIUS**2 / 2 + arm_transverse + m_arm * (L / 2)**2
               + tool_own + m_tool * L**2)
    J[0, 2] = J[2, 0] = -(m_arm * L / 2 + m_tool * L) * e
    mass = m_hub + m_arm + m_tool
    first_moment = m_arm * L / 2 + m_tool * L
    if counterweight is not None:
        m, x, y = counterweight.mass, -counterweight.setback, counterweight.lateral_offset
        own = 0.4 * m * counterweight.radius**2
        J += 2 * np.diag([own + m * y**2, own + m * x**2, own + m * (x**2 + y**2)])
        mass += 2 * m
        first_moment += 2 * m * x
    return J, mass, first_moment


def closed_form_mass_matrix(I1, J, q2):
    # Link 2 turns about the fixed point O with ω = q̇1 ẑ0 + q̇2 ẑ2, and the
    # vertical ẑ0 in link 2's frame is (sin q2, cos q2, 0).
    u = np.array([math.sin(q2), math.cos(q2), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    return np.array([[I1 + u @ J @ u, u @ J @ z], [z @ J @ u, z @ J @ z]])


@pytest.fixture(scope="module")
def design():
    return s2r.design()


def mass_matrix_and_gravity(model, q):
    plant = model.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return plant.CalcMassMatrix(context), plant.CalcGravityGeneralizedForces(context)


def test_decoupled_2r_actuator_inertias_match_the_chosen_values(design):
    J, _mass, first_moment = link_2_about_joint(0.0, design.counterweight)
    assert first_moment == pytest.approx(0, abs=1e-15)  # centre of mass on O
    assert J[0, 0] == pytest.approx(J[1, 1], rel=1e-13)  # Ix2 = Iy2 = I*
    I1 = (0.5 * s2r.ALUMINIUM_DENSITY * math.pi * s2r.TURNTABLE_THICKNESS
          * design.turntable_radius**4 + 0.5 * s2r.COLUMN_MASS * s2r.COLUMN_RADIUS**2)
    assert I1 + J[0, 0] == pytest.approx(0.4, rel=1e-12)  # the paper's value
    assert J[2, 2] < 0.4
    assert design.actuator_inertias == pytest.approx((0.4, J[2, 2]), rel=1e-12)

    model = load_model("2r_decoupled")
    for q in ([0, 0], [0.3, -1.2], [-2.5, 2.0]):
        M, g = mass_matrix_and_gravity(model, q)
        np.testing.assert_allclose(M, np.diag([0.4, J[2, 2]]), atol=1e-9)
        np.testing.assert_allclose(g, 0, atol=1e-9)


@pytest.mark.parametrize("q", [(0, 0), (0.4, 0.7), (-1.0, -1.9), (2.9, 1.3)])
def test_coupled_2r_mass_matrix_and_gravity_match_the_closed_form(design, q):
    J, _mass, first_moment = link_2_about_joint(s2r.SIDE_OFFSET)
    model = load_model("2r_coupled")
    M, g = mass_matrix_and_gravity(model, q)
    np.testing.assert_allclose(M, closed_form_mass_matrix(design.I1, J, q[1]), rtol=1e-9,
                               atol=1e-12)
    np.testing.assert_allclose(g, [0, -GRAVITY * first_moment * math.cos(q[1])],
                               rtol=1e-9, atol=1e-12)


def test_coupled_2r_is_coupled_and_configuration_dependent(design):
    J, _, _ = link_2_about_joint(s2r.SIDE_OFFSET)
    assert J[0, 2] != 0  # the arm off the hub's mid-plane couples the joints
    upright = closed_form_mass_matrix(design.I1, J, math.pi / 2)
    level = closed_form_mass_matrix(design.I1, J, 0.0)
    assert upright[0, 1] != 0
    assert upright[0, 0] != pytest.approx(level[0, 0])


def test_both_2r_models_share_link_1_and_joints():
    coupled, decoupled = s2r.coupled_arm(), s2r.decoupled_arm()
    assert coupled.joints == decoupled.joints
    assert coupled.links[1].body.mass == decoupled.links[1].body.mass
    np.testing.assert_array_equal(coupled.links[1].body.inertia,
                                  decoupled.links[1].body.inertia)
