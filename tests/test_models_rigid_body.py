import math

import numpy as np
import pytest

from decoupled.models.counterweights import counterweight_pair
from decoupled.models.rigid_body import STEEL_DENSITY, RigidBody, steel_sphere_radius


def test_two_point_masses_compose_by_the_parallel_axis_theorem():
    # 1 kg at x = 0 and 3 kg at x = 2: centre of mass at 1.5, and about it
    # Iyy = Izz = 1·1.5² + 3·0.5² = 3.
    body = RigidBody.point(1.0, (0, 0, 0)) + RigidBody.point(3.0, (2, 0, 0))
    assert body.mass == 4.0
    np.testing.assert_allclose(body.com, (1.5, 0, 0))
    np.testing.assert_allclose(body.inertia, np.diag([0, 3, 3]), atol=1e-15)


def test_products_of_inertia_follow_the_tensor_sign_convention():
    # URDF's ixy is the tensor entry -Σ m x y.
    body = RigidBody.point(2.0, (1, 1, 0))
    np.testing.assert_allclose(body.inertia_about((0, 0, 0))[0, 1], -2.0)


def test_inertia_about_a_point_adds_m_d_squared():
    rod = RigidBody.solid_cylinder(3.0, (0.5, 0, 0), radius=0.0, length=1.0, axis=0)
    # A thin rod about its end: m L² / 3.
    assert rod.inertia_about((0, 0, 0))[1, 1] == pytest.approx(1.0)


@pytest.mark.parametrize("mass", [0.5, 20.0, 181.0])
def test_steel_sphere_has_the_density_of_steel(mass):
    radius = steel_sphere_radius(mass)
    assert 4 / 3 * math.pi * radius**3 * STEEL_DENSITY == pytest.approx(mass)
    sphere = RigidBody.steel_sphere(mass, (0, 0, 0))
    np.testing.assert_allclose(sphere.inertia, 0.4 * mass * radius**2 * np.eye(3))


@pytest.mark.parametrize("moments, physical", [
    ((1, 1, 1), True),
    ((1, 1, 2), True),          # a flat plate: on the boundary
    ((57.7, 6.43, 6.43), False),  # the paper's link 2
    ((0.5, 0.1, 0.1), False),
])
def test_triangle_inequality(moments, physical):
    body = RigidBody.from_principal(1.0, (0, 0, 0), moments)
    assert body.is_physical() is physical
    assert (body.triangle_margin() >= 0) is physical


def test_rigid_body_rejects_a_non_positive_mass():
    with pytest.raises(ValueError, match="mass must be positive"):
        RigidBody.point(0.0, (0, 0, 0))


@pytest.mark.parametrize("first_moment, gap, offset", [
    (16.2, 8.68, 0.6), (0.5, 0.1, 0.15), (1.0, -0.2, 0.3), (0.0, 2.0, 0.5)])
def test_counterweight_pair_cancels_the_moment_and_fills_the_gap(first_moment, gap, offset):
    pair = counterweight_pair(first_moment, gap, offset)
    body = pair.body()
    assert body.mass * body.com[0] == pytest.approx(-first_moment, abs=1e-12)
    about_joint = body.inertia_about((0, 0, 0))
    assert about_joint[0, 0] - about_joint[1, 1] == pytest.approx(gap, abs=1e-12)
    off_diagonal = about_joint - np.diag(np.diag(about_joint))
    assert np.all(off_diagonal == 0)


def test_counterweight_pair_rejects_a_zero_offset():
    with pytest.raises(ValueError, match="lateral offset must be positive"):
        counterweight_pair(1.0, 1.0, 0.0)
