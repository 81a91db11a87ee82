"""The issue's acceptance case: the KR 16 with the paper's relocation."""

import numpy as np
import pytest

from decoupled.decoupling import check_decoupling
from decoupled.errors import InputError
from decoupled.models.loading import load_model
from decoupled.redesign import design, redesign
from decoupled.redesign.regressor import grid_with_points

RADIUS = 0.72
PAPER_MAP = [[1, 0, 0], [0, 1, 0], [0, 1, 1]]


def _moving_mass(name):
    plant = load_model(name).plant
    return sum(plant.GetBodyByName(link).default_mass() for link in design.moving_links(plant))


@pytest.fixture(scope="module")
def original():
    return load_model("kr16_original")


@pytest.fixture(scope="module")
def optimum(original):
    return redesign(original, envelope=RADIUS)


def test_auto_finds_the_papers_relocation_and_beats_the_hand_design(optimum):
    assert optimum.feasible
    np.testing.assert_array_equal(optimum.actuator_map.matrix, PAPER_MAP)
    assert [a.status for a in optimum.attempts] == ["infeasible", "optimal"]
    hand = _moving_mass("kr16_decoupled") - _moving_mass("kr16_original")
    assert hand == pytest.approx(404, abs=1)
    assert optimum.total_added_mass < 0.95 * hand
    assert optimum.added_mass("link_1").mass == 0.0
    assert optimum.objective_value == optimum.total_added_mass


def test_the_optimum_passes_the_check(optimum, tmp_path):
    written = load_model(optimum.to_urdf(tmp_path / "kr16_redesign.urdf"))
    np.testing.assert_array_equal(written.actuator_map.matrix, PAPER_MAP)
    report = check_decoupling(written.plant, written.actuator_map, samples=1000)
    assert report.decoupled, report.failed
    np.testing.assert_allclose(report.actuator_inertias, optimum.actuator_inertias, rtol=1e-9)


def test_envelope_and_positivity_are_honoured(optimum):
    for added in optimum.added:
        if added.mass == 0:
            continue
        scale = np.max(np.abs(added.pseudo_inertia))
        assert added.smallest_eigenvalue >= -1e-9 * scale
        assert added.envelope_margin >= -1e-9 * scale
        atoms = added.point_masses()
        assert sum(a.mass for a in atoms) == pytest.approx(added.mass, rel=1e-9)
        for atom in atoms:
            assert np.linalg.norm(atom.position - added.envelope.center) <= RADIUS * (1 + 1e-8)
        combined = added.combined()
        assert combined.is_physical()


def test_identity_is_infeasible_and_says_why(original):
    result = redesign(original, envelope=RADIUS, actuator_map="identity")
    assert not result.feasible
    worst = result.infeasibility.violations[0]
    assert worst.condition == "off_diagonal"
    assert worst.entry == ("joint_2_actuator", "joint_3_actuator")
    assert worst.value > 1.0  # kg·m², far above check's tolerance
    assert "M[joint_2_actuator, joint_3_actuator] cannot be made zero" in \
        result.infeasibility.reason
    assert result.to_dict()["infeasibility"]["violations"][0]["configuration_deg"] == [0, 0, 0]
    with pytest.raises(InputError, match="no redesign to write"):
        result.to_urdf("/tmp/never.urdf")


def test_scs_agrees_with_clarabel(optimum, original):
    scs = redesign(original, envelope=RADIUS, solver="scs")
    assert scs.solver == "scs"
    assert scs.total_added_mass == pytest.approx(optimum.total_added_mass, rel=1e-4)
    for a, b in zip(scs.added, optimum.added):
        assert a.mass == pytest.approx(b.mass, rel=1e-4, abs=1e-6)
    np.testing.assert_allclose(scs.actuator_inertias, optimum.actuator_inertias, rtol=1e-4)


def test_stable_to_the_sample_count(optimum, original):
    finer = redesign(original, envelope=RADIUS, oversampling=2)
    assert finer.samples["mass_matrix_configurations"] == 81
    assert finer.total_added_mass == pytest.approx(optimum.total_added_mass, rel=1e-7)
    np.testing.assert_allclose(finer.actuator_inertias, optimum.actuator_inertias, rtol=1e-7)


def test_too_few_samples_give_a_design_that_fails_the_check(original, monkeypatch, tmp_path):
    """Two angles per joint (0 and π) cannot tell a constant from cos 2q or
    sin q from 0. (Five is the least the degree bound guarantees; on this
    arm three happen to be enough.)"""
    monkeypatch.setattr(design, "exact_grids",
                        lambda plant, joints, oversampling: grid_with_points(plant, joints, 2, 2))
    coarse = redesign(original, envelope=RADIUS)
    assert coarse.feasible
    written = load_model(coarse.to_urdf(tmp_path / "coarse.urdf"))
    report = check_decoupling(written.plant, written.actuator_map, samples=1000)
    assert not report.decoupled


def test_inertia_objective_under_a_mass_limit(optimum, original):
    limit = 1.5 * optimum.total_added_mass
    result = redesign(original, envelope=RADIUS, objective="inertia", max_added_mass=limit)
    assert result.feasible
    assert result.total_added_mass <= limit * (1 + 1e-8)
    assert result.objective_value == pytest.approx(sum(result.actuator_inertias))
    assert result.objective_value < sum(optimum.actuator_inertias) - 1.0
    with pytest.raises(InputError, match="inertia objective needs a limit"):
        redesign(original, envelope=RADIUS, objective="inertia")


def test_a_mass_limit_below_the_optimum_is_reported(optimum, original):
    result = redesign(original, envelope=RADIUS, max_added_mass=300.0)
    assert not result.feasible
    assert result.infeasibility.minimum_added_mass == pytest.approx(
        optimum.total_added_mass, rel=1e-6)
    assert "needs 373.6 kg of added mass, more than the limit of 300 kg" in \
        result.infeasibility.reason


def test_per_link_envelopes_and_links(original):
    only_2 = redesign(original, envelope={"link_2": (0.0, 0.0, 0.0, 1.0),
                                          "link_3": 0.72})
    assert [a.link for a in only_2.added] == ["link_2", "link_3"]
    assert only_2.added_mass("link_2").envelope.radius == 1.0
    # A larger ball for link 2 lets it use less mass.
    assert only_2.total_added_mass < redesign(original, envelope=0.72).total_added_mass
    without_3 = redesign(original, envelope=0.72, links=["link_1", "link_2"])
    assert not without_3.feasible  # link 3's own centre of mass must move onto joint 3
    failing = {v.condition: v for v in without_3.infeasibility.violations}
    assert failing["gravity_torque"].entry == ("joint_3_actuator",)



@pytest.fixture(scope="module")
def heavy(original):
    """A ball of 0.1 m: feasible, but 362 times the arm's mass, and the
    solver leaves 2.8e-5 kg of noise on link 1."""
    return redesign(original, envelope=0.1)


def _link_text(urdf_text, link):
    start = urdf_text.index(f'<link name="{link}"')
    return urdf_text[start:urdf_text.index("</link>", start)]


def test_noise_level_mass_is_dropped(heavy, original, tmp_path):
    assert heavy.feasible
    link_1 = heavy.added_mass("link_1")
    assert link_1.mass == 0.0 and not link_1.negligible and not link_1.drawn
    assert link_1.point_masses() == ()
    out = heavy.to_urdf(tmp_path / "heavy.urdf")
    assert "decoupled_counterweight" not in _link_text(out.read_text(), "link_1")
    written = load_model(out)
    for name in ("link_1", "link_2"):
        before = original.plant.GetBodyByName(name).default_mass()
        after = written.plant.GetBodyByName(name).default_mass()
        assert after == pytest.approx(before + heavy.added_mass(name).mass, rel=1e-12)
    report = check_decoupling(written.plant, written.actuator_map, samples=1000)
    assert report.decoupled, report.failed


def test_a_design_far_heavier_than_the_arm_warns(heavy, optimum):
    moving = _moving_mass("kr16_original")
    assert heavy.moving_mass == pytest.approx(moving)
    assert heavy.added_mass_ratio == pytest.approx(heavy.total_added_mass / moving)
    assert heavy.added_mass_ratio > 300
    (warning,) = heavy.warnings
    assert f"adds {heavy.total_added_mass:.4g} kg" in warning
    assert f"{heavy.added_mass_ratio:.3g} times the arm's own moving mass" in warning
    assert "--max-added-mass" in warning and "--radius" in warning and "\n" not in warning
    assert heavy.to_dict()["warnings"] == [warning]
    assert optimum.added_mass_ratio < 10 and optimum.warnings == ()
    assert optimum.to_dict()["warnings"] == []


def test_noise_the_design_needs_is_kept_but_not_drawn(original, monkeypatch, tmp_path):
    # A noise level of 10 % of the arm's mass makes link 3's real 41 kg
    # counterweight "noise": dropping it would break the decoupling, so it
    # stays in the inertial, flagged, and is not drawn; link 1's noise goes.
    monkeypatch.setattr(design, "NOISE_MASS_FRACTION", 0.1)
    result = redesign(original, envelope=RADIUS)
    link_1, link_2, link_3 = result.added
    assert link_1.mass == 0.0 and not link_1.negligible
    assert not link_2.negligible and link_2.drawn
    assert link_3.negligible and not link_3.drawn
    assert link_3.mass == pytest.approx(41.28, rel=1e-3)
    assert link_3.point_masses() == () and link_3.to_dict()["negligible"] is True
    assert "ellipsoid" not in link_3.to_dict() and "point_masses" not in link_3.to_dict()
    text = result.to_urdf(tmp_path / "kept.urdf").read_text()
    assert 'visual name="decoupled_counterweight' not in _link_text(text, "link_3")
    assert "solver-noise mass is in this link's inertial" in _link_text(text, "link_3")
    written = load_model(tmp_path / "kept.urdf")
    assert check_decoupling(written.plant, written.actuator_map, samples=200).decoupled
