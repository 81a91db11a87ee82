"""check_decoupling on the bundled models and on plants built in code."""

import dataclasses
import math
import time

import numpy as np
import pytest

from decoupled.decoupling import CONDITIONS, DecouplingReport, check_decoupling
from decoupled.errors import InputError, ModelError
from decoupled.models import load_model
from decoupled.models.actuator_map import ActuatorMap

GRAVITY = 9.81
HEADLINE_KEYS = {"decoupled", "actuator_inertias", "max_off_diagonal",
                 "max_inertia_variation", "max_gravity_torque", "samples"}


def check(name, **kwargs):
    model = load_model(name)
    return check_decoupling(model.plant, model.actuator_map, **kwargs)


@pytest.mark.parametrize("name, failed", [
    ("2r_decoupled", ()),
    ("kr16_decoupled", ()),
    ("2r_coupled", CONDITIONS),
    ("kr16_original", CONDITIONS),
])
def test_bundled_models(name, failed):
    report = check(name)
    assert report.decoupled is (not failed)
    assert report.failed == failed
    assert report.samples == 100
    assert set(report.to_dict()) >= HEADLINE_KEYS


def test_decoupled_2r_reports_its_actuator_inertias():
    from decoupled.models import spatial_2r

    report = check("2r_decoupled")
    assert report.actuator_inertias == pytest.approx(
        spatial_2r.design().actuator_inertias, rel=1e-10)
    assert report.actuator_inertias[0] == pytest.approx(0.4, rel=1e-12)


def test_original_kr16_worst_gravity_torque_is_the_outstretched_arm():
    report = check("kr16_original")
    # Motor 2 holds links 2 and 3 horizontal at q = 0, the nominal sample.
    assert report.max_gravity_torque == pytest.approx(
        GRAVITY * (83 * 0.465 + 40 * (0.93 + 0.405)), rel=1e-12)
    assert report.gravity_torque.entry == ("joint_2_actuator",)
    assert report.gravity_torque.configuration == (0.0, 0.0, 0.0)
    # M(q = 0) of the arm as built, from Table I.
    np.testing.assert_allclose(report.actuator_inertias, [
        1.56 + 6.43 + 83 * 0.465**2 + 2.25 + 40 * (0.93 + 0.405)**2,
        6.43 + 83 * 0.465**2 + 2.25 + 40 * (0.93 + 0.405)**2,
        2.25 + 40 * 0.405**2], rtol=1e-12)
    assert report.off_diagonal.entry == ("joint_2_actuator", "joint_3_actuator")


def test_decoupled_kr16_needs_its_actuator_map():
    # In joint coordinates the redesign is linear (constant M, no gravity) but
    # coupled: joint 2 moves link 3's absolute angle too.
    model = load_model("kr16_decoupled")
    report = check_decoupling(model.plant)
    assert report.failed == ("off_diagonal",)
    assert report.actuator_names == ("joint_1_actuator", "joint_2_actuator",
                                     "joint_3_actuator")


def test_nominal_configuration_is_the_first_sample():
    report = check("2r_coupled", samples=1)
    assert report.samples == 1
    assert report.nominal_configuration == (0.0, 0.0)
    assert report.max_inertia_variation == 0.0


def test_same_seed_same_report_other_seed_other_samples():
    first, again, other = (check("2r_coupled", seed=s) for s in (3, 3, 4))
    assert first.to_dict() == again.to_dict()
    assert first.off_diagonal.configuration != other.off_diagonal.configuration


def test_tolerances_are_relative_and_settable():
    strict = check("kr16_decoupled")
    largest = max(strict.actuator_inertias)
    assert strict.off_diagonal.tolerance == pytest.approx(1e-6 * largest)
    moving_mass = 122 + sum(load_model("kr16_decoupled").plant.GetBodyByName(f"link_{i}")
                            .default_mass() for i in (2, 3))
    assert strict.gravity_torque_scale == pytest.approx(
        GRAVITY * math.sqrt(largest * moving_mass))
    # Loose enough, the original arm passes the gravity test but not the others.
    loose = check("kr16_original", gravity_rtol=1.0)
    assert loose.failed == ("off_diagonal", "inertia_variation")


def test_report_is_frozen_and_json_ready():
    import json

    report = check("kr16_decoupled", samples=5)
    assert isinstance(report, DecouplingReport)
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.samples = 3
    document = json.loads(json.dumps(report.to_dict()))
    assert list(document)[:6] == ["decoupled", "actuator_inertias", "max_off_diagonal",
                                  "max_inertia_variation", "max_gravity_torque", "samples"]
    assert set(document["conditions"]) == set(CONDITIONS)


def test_one_context_for_all_samples():
    model = load_model("kr16_original")

    class CountingPlant:
        contexts = 0

        def __getattr__(self, name):
            return getattr(model.plant, name)

        def CreateDefaultContext(self):
            CountingPlant.contexts += 1
            return model.plant.CreateDefaultContext()

    check_decoupling(CountingPlant(), model.actuator_map, samples=50)
    assert CountingPlant.contexts == 1


def test_load_and_check_take_well_under_a_second():
    load_model("kr16_decoupled")  # pydrake imported, caches warm
    start = time.perf_counter()
    model = load_model("kr16_decoupled")
    check_decoupling(model.plant, model.actuator_map, samples=100)
    assert time.perf_counter() - start < 1.0


# Plants built in code ---------------------------------------------------------

def pendulum(com_offset, *, limits=None, actuated=True, extra=None):
    """A 1 kg, 0.1 m solid sphere on a revolute joint about world y, its
    centre ``com_offset`` (m) along x."""
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import RevoluteJoint, RotationalInertia, SpatialInertia

    plant = MultibodyPlant(0.0)
    inertia = SpatialInertia.MakeFromCentralInertia(
        1.0, [com_offset, 0, 0], RotationalInertia(0.004, 0.004, 0.004))
    body = plant.AddRigidBody("bob", inertia)
    joint = plant.AddJoint(RevoluteJoint("pin", plant.world_frame(), body.body_frame(),
                                         [0, 1, 0]))
    if limits is not None:
        joint.set_position_limits([limits[0]], [limits[1]])
    if actuated:
        plant.AddJointActuator("pin_motor", joint)
    if extra is not None:
        extra(plant, body)
    plant.Finalize()
    return plant


def test_a_balanced_pendulum_is_decoupled():
    report = check_decoupling(pendulum(0.0))
    assert report.decoupled
    assert report.actuator_inertias == pytest.approx((0.4 * 0.1**2,))
    assert report.actuator_names == ("pin_motor",)


def test_an_unbalanced_pendulum_fails_on_gravity_only():
    report = check_decoupling(pendulum(0.3), samples=10)
    assert report.failed == ("gravity_torque",)
    assert report.actuator_inertias == pytest.approx((0.4 * 0.1**2 + 0.3**2,))
    assert report.max_gravity_torque == pytest.approx(GRAVITY * 0.3)  # horizontal at q = 0


def test_nominal_is_clipped_into_the_limits():
    report = check_decoupling(pendulum(0.3, limits=(0.5, 1.0)), samples=20)
    assert report.nominal_configuration == (0.5,)
    assert all(0.5 <= c.configuration[0] <= 1.0 for c in report.conditions)


def test_an_explicit_actuator_map_scales_the_inertia():
    # φ = 2 q: the motor sees a quarter of the joint inertia.
    plant = pendulum(0.0)
    actuator_map = ActuatorMap(("geared",), ("pin",), [[2.0]])
    report = check_decoupling(plant, actuator_map)
    assert report.actuator_inertias == pytest.approx((0.4 * 0.1**2 / 4,))


@pytest.mark.parametrize("samples", [0, -3, 2.5, True])
def test_bad_sample_count(samples):
    with pytest.raises(InputError, match="samples must be an integer >= 1"):
        check_decoupling(pendulum(0.0), samples=samples)


def test_bad_seed_and_tolerances():
    plant = pendulum(0.0)
    with pytest.raises(InputError, match="seed must be an integer >= 0"):
        check_decoupling(plant, seed=-1)
    with pytest.raises(InputError, match="inertia_rtol must be a finite number"):
        check_decoupling(plant, inertia_rtol=-1e-3)
    with pytest.raises(InputError, match="gravity_rtol must be a finite number"):
        check_decoupling(plant, gravity_rtol=float("nan"))


def test_unfinalized_plant():
    from pydrake.multibody.plant import MultibodyPlant

    with pytest.raises(ModelError, match="must be finalized"):
        check_decoupling(MultibodyPlant(0.0))


def test_plant_without_actuators():
    with pytest.raises(ModelError, match="no actuators"):
        check_decoupling(pendulum(0.0, actuated=False))


def test_unactuated_joint():
    def passive_second_link(plant, parent):
        from pydrake.multibody.tree import RevoluteJoint, SpatialInertia, UnitInertia

        child = plant.AddRigidBody("tip", SpatialInertia(1.0, [0, 0, 0],
                                                         UnitInertia.SolidSphere(0.1)))
        plant.AddJoint(RevoluteJoint("passive", parent.body_frame(), child.body_frame(),
                                     [0, 0, 1]))

    with pytest.raises(ModelError, match="joint 'passive' \\(revolute\\) has no actuator"):
        check_decoupling(pendulum(0.0, extra=passive_second_link))


def test_floating_body():
    def free_body(plant, _):
        from pydrake.multibody.tree import SpatialInertia, UnitInertia

        plant.AddRigidBody("free", SpatialInertia(1.0, [0, 0, 0], UnitInertia.SolidSphere(0.1)))

    with pytest.raises(ModelError, match=r"has no actuator.*floating"):
        check_decoupling(pendulum(0.0, extra=free_body))


def test_prismatic_joint():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import PrismaticJoint, SpatialInertia, UnitInertia

    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("slider", SpatialInertia(1.0, [0, 0, 0],
                                                       UnitInertia.SolidSphere(0.1)))
    joint = plant.AddJoint(PrismaticJoint("rail", plant.world_frame(), body.body_frame(),
                                          [1, 0, 0]))
    plant.AddJointActuator("rail_motor", joint)
    plant.Finalize()
    with pytest.raises(ModelError, match="joint 'rail' is prismatic"):
        check_decoupling(plant)


def test_the_check_takes_a_loaded_model_a_name_or_a_path():
    from decoupled.models.loading import load_model, resolve_path

    for model in (load_model("kr16_decoupled"), "kr16_decoupled",
                  resolve_path("kr16_decoupled")):
        report = check_decoupling(model, samples=20)
        assert report.decoupled and len(report.actuator_names) == 3
    with pytest.raises(InputError, match=r"check_decoupling takes a MultibodyPlant, .*got int"):
        check_decoupling(3)
