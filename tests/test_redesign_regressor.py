"""The regressor against Drake, and the claim that its grids are exact."""

import itertools

import arms
import numpy as np
import pytest

from decoupled.decoupling import actuated_revolute_joints
from decoupled.models.loading import load_model
from decoupled.redesign import pseudo_inertia
from decoupled.redesign.regressor import build_regressor, exact_grids


@pytest.fixture(scope="module", params=["kr16_original", "2r_coupled", "planar", "turntable"])
def model(request, tmp_path_factory):
    if request.param == "planar":
        path = arms.write(arms.planar_arm(**arms.THREE_LINK),
                          tmp_path_factory.mktemp("a") / "p.urdf")
        return load_model(path)
    if request.param == "turntable":
        arm = arms.turntable_arm(masses=(5.0, 4.0, 3.0, 2.0), lengths=(0.3, 0.4, 0.3, 0.2))
        return load_model(arms.write(arm, tmp_path_factory.mktemp("a") / "t.urdf"))
    return load_model(request.param)


def _joints_and_bodies(model):
    joints = actuated_revolute_joints(model.plant, model.actuator_map)
    return joints, [joint.child_body() for joint in joints]


def _random_pseudo_inertia(rng):
    A = rng.normal(size=(4, 4))
    J = A @ A.T + 0.1 * np.eye(4)  # J ≻ 0: a valid body
    return J * rng.uniform(0.5, 20.0)


def _set_parameters(plant, context, bodies, Js):
    from pydrake.multibody.tree import SpatialInertia, UnitInertia

    for body, J in zip(bodies, Js):
        mass = J[3, 3]
        G = pseudo_inertia.inertia_about_origin(J) / mass
        body.SetSpatialInertiaInBodyFrame(context, SpatialInertia(
            mass, J[:3, 3] / mass, UnitInertia(G[0, 0], G[1, 1], G[2, 2], G[0, 1], G[0, 2],
                                               G[1, 2])))


def test_regressor_matches_drake_for_random_parameters(model):
    plant = model.plant
    joints, bodies = _joints_and_bodies(model)
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (25, len(joints)))
    regressor = build_regressor(plant, joints, bodies, q, q)
    Js = [_random_pseudo_inertia(rng) for _ in bodies]
    x = np.concatenate([pseudo_inertia.to_vector(J) for J in Js])
    context = plant.CreateDefaultContext()
    _set_parameters(plant, context, bodies, Js)
    for k, configuration in enumerate(q):
        plant.SetPositions(context, configuration)
        M = plant.CalcMassMatrix(context)
        g = plant.CalcGravityGeneralizedForces(context)
        np.testing.assert_allclose(regressor.mass_matrix_regressor[k] @ x, M,
                                   atol=1e-12 * np.max(np.abs(M)), rtol=0)
        np.testing.assert_allclose(regressor.gravity_regressor[k] @ x, g,
                                   atol=1e-12 * np.max(np.abs(g)), rtol=0)


def test_regressor_of_the_arm_itself_is_drakes_mass_matrix(model):
    joints, bodies = _joints_and_bodies(model)
    mass_grid, gravity_grid = exact_grids(model.plant, joints)
    regressor = build_regressor(model.plant, joints, bodies, mass_grid, gravity_grid)
    own = np.concatenate([pseudo_inertia.to_vector(pseudo_inertia.from_spatial_inertia(
        body.default_spatial_inertia())) for body in bodies])
    M = regressor.mass_matrices
    np.testing.assert_allclose(regressor.mass_matrix_regressor @ own, M,
                               atol=1e-12 * np.max(np.abs(M)), rtol=0)
    g = regressor.gravity_forces
    np.testing.assert_allclose(regressor.gravity_regressor @ own, g,
                               atol=1e-12 * np.max(np.abs(g)), rtol=0)


def _dirichlet(x, count):
    """Trigonometric interpolation kernel for ``count`` = 2K + 1 equispaced points."""
    K = (count - 1) // 2
    return (1 + 2 * sum(np.cos(k * x) for k in range(1, K + 1))) / count


def _interpolate(grid, values, counts, q):
    """The trigonometric polynomial through ``values`` on the tensor grid."""
    weights = np.ones(len(grid))
    for axis, count in enumerate(counts):
        if count > 1:
            weights *= _dirichlet(q[axis] - grid[:, axis], count)
    return np.tensordot(weights, values, axes=1)


def test_the_grids_determine_m_and_g_everywhere(model):
    """M interpolated from 5 angles per joint (1 for joints on the world) and
    g from 3 are Drake's at random configurations, for random parameters:
    the degree bounds of the regressor module hold."""
    plant = model.plant
    joints, bodies = _joints_and_bodies(model)
    mass_grid, gravity_grid = exact_grids(plant, joints)
    mass_counts = [len(np.unique(mass_grid[:, a])) for a in range(len(joints))]
    assert mass_counts[0] == 1 and set(mass_counts[1:]) <= {5}
    rng = np.random.default_rng(5)
    context = plant.CreateDefaultContext()
    _set_parameters(plant, context, bodies, [_random_pseudo_inertia(rng) for _ in bodies])

    def evaluate(configurations, what):
        out = []
        for configuration in configurations:
            plant.SetPositions(context, configuration)
            out.append(plant.CalcMassMatrix(context) if what == "M"
                       else plant.CalcGravityGeneralizedForces(context))
        return np.array(out)

    on_grid_M, on_grid_g = evaluate(mass_grid, "M"), evaluate(gravity_grid, "g")
    for configuration in rng.uniform(-np.pi, np.pi, (20, len(joints))):
        M = evaluate([configuration], "M")[0]
        g = evaluate([configuration], "g")[0]
        np.testing.assert_allclose(_interpolate(mass_grid, on_grid_M, mass_counts, configuration),
                                   M, atol=1e-10 * np.max(np.abs(M)), rtol=0)
        np.testing.assert_allclose(_interpolate(gravity_grid, on_grid_g, [3] * len(joints),
                                                configuration),
                                   g, atol=1e-10 * max(np.max(np.abs(g)), 1e-300), rtol=0)


def test_a_coarser_grid_cannot_determine_m():
    """Three angles per joint miss M's second harmonics (cos 2q): the
    interpolant from them is wrong away from the grid."""
    model = load_model("kr16_original")
    _joints, _ = _joints_and_bodies(model)
    plant = model.plant
    context = plant.CreateDefaultContext()
    angles = 2 * np.pi * np.arange(3) / 3
    grid = np.array([(0.0, a, b) for a, b in itertools.product(angles, angles)])
    values = []
    for configuration in grid:
        plant.SetPositions(context, configuration)
        values.append(plant.CalcMassMatrix(context))
    q = np.array([0.0, 0.4, 1.1])
    plant.SetPositions(context, q)
    M = plant.CalcMassMatrix(context)
    error = np.max(np.abs(_interpolate(grid, np.array(values), [1, 3, 3], q) - M))
    assert error > 1e-3 * np.max(np.abs(M))


def test_m_does_not_depend_on_the_first_joint(model):
    plant = model.plant
    joints, _ = _joints_and_bodies(model)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(9)
    q = rng.uniform(-np.pi, np.pi, len(joints))
    plant.SetPositions(context, q)
    M = plant.CalcMassMatrix(context)
    q[joints[0].position_start()] += 1.234
    plant.SetPositions(context, q)
    np.testing.assert_allclose(plant.CalcMassMatrix(context), M, atol=1e-12 * np.max(np.abs(M)))
