"""``decoupled redesign`` through decoupled.cli.main: output, exit codes,
and a one-line message for every kind of bad input."""

import json
import os
import re

import arms
import pytest

from decoupled.cli import main
from decoupled.models.bundled import bundled_path
from decoupled.models.loading import load_model

KEYS = {"feasible", "total_added_mass", "added_mass", "actuator_map", "actuator_inertias",
        "objective", "solver", "solve_time", "output", "check"}

PRISMATIC = (
    '<?xml version="1.0"?>\n'
    '<robot name="slider">\n'
    '  <link name="world"/>\n'
    '  <link name="link_1"><inertial><mass value="1"/>'
    '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>\n'
    '  <link name="link_2"><inertial><mass value="1"/>'
    '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>\n'
    '  <joint name="joint_1" type="revolute"><parent link="world"/><child link="link_1"/>'
    '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>\n'
    '  <joint name="joint_2" type="prismatic"><parent link="link_1"/><child link="link_2"/>'
    '<axis xyz="1 0 0"/><limit lower="0" upper="1" effort="10" velocity="1"/></joint>\n'
    '  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type>'
    '<joint name="joint_1">'
    '<hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>'
    '<actuator name="a1"><mechanicalReduction>1</mechanicalReduction></actuator>'
    '</transmission>\n'
    '  <transmission name="t2"><type>transmission_interface/SimpleTransmission</type>'
    '<joint name="joint_2">'
    '<hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>'
    '<actuator name="a2"><mechanicalReduction>1</mechanicalReduction></actuator>'
    '</transmission>\n'
    '</robot>\n'
)

FLOATING = PRISMATIC.replace('<joint name="joint_1" type="revolute"><parent link="world"/>',
                             '<joint name="base" type="floating"><parent link="world"/>'
                             '<child link="link_1"/></joint>\n  <joint name="joint_1" '
                             'type="revolute"><parent link="link_1"/>').replace(
    '<child link="link_1"/><axis xyz="0 0 1"/>', '<child link="link_2"/><axis xyz="0 0 1"/>', 1)
FLOATING = FLOATING.replace(FLOATING[FLOATING.index('  <joint name="joint_2"'):
                                     FLOATING.index('  <transmission name="t1"')], "")
FLOATING = FLOATING.replace(FLOATING[FLOATING.index('  <transmission name="t2"'):
                                     FLOATING.index("</robot>")], "")


def _run(capsys, *args):
    status = main(["redesign", *args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_kr16_json(capsys, tmp_path):
    out = tmp_path / "kr16.urdf"
    status, stdout, err = _run(capsys, "kr16_original", "--out", str(out), "--radius", "0.72",
                               "--json")
    assert status == 0
    document = json.loads(stdout)
    assert set(document) >= KEYS
    assert document["feasible"] is True
    assert document["output"] == str(out) and out.is_file()
    assert document["actuator_map"] == [[1, 0, 0], [0, 1, 0], [0, 1, 1]]
    assert document["total_added_mass"] == pytest.approx(sum(document["added_mass"].values()))
    assert document["objective"] == {"name": "mass", "value": document["total_added_mass"],
                                     "unit": "kg"}
    assert document["check"]["decoupled"] is True and document["check"]["samples"] == 1000
    assert document["solver"] == "clarabel" and document["solve_time"] > 0
    assert load_model(out).actuator_map.matrix.tolist() == document["actuator_map"]
    assert document["warnings"] == [] and document["added_mass_ratio"] < 10
    assert err == ""


def test_2r_summary(capsys, tmp_path):
    status, stdout, _ = _run(capsys, "2r_coupled", "--out", str(tmp_path / "2r.urdf"),
                             "--radius", "0.15")
    assert status == 0
    assert "decoupled by adding 6.09 kg" in stdout
    assert "3 point masses" in stdout
    assert "decoupled check at 1000 samples: decoupled" in stdout


def test_links_and_envelopes(capsys, tmp_path):
    status, stdout, _ = _run(capsys, "kr16_original", "--out", str(tmp_path / "k.urdf"),
                             "--envelope", "link_2=0,0,0,1.0", "--envelope",
                             "link_3=-0.1,0,0,0.7", "--json", "--check-samples", "50")
    assert status == 0
    document = json.loads(stdout)
    assert set(document["added_mass"]) == {"link_2", "link_3"}
    assert document["links"][1]["envelope"] == {"center": [-0.1, 0.0, 0.0], "radius": 0.7}


def test_infeasible_is_exit_1_with_the_reason(capsys, tmp_path):
    out = tmp_path / "never.urdf"
    status, stdout, err = _run(capsys, "kr16_original", "--out", str(out), "--radius", "0.72",
                               "--actuator-map", "identity")
    assert status == 1
    assert "NOT possible" in stdout
    assert "M[joint_2_actuator, joint_3_actuator] cannot be made zero" in stdout
    assert "no URDF written" in stdout and not out.exists()
    # The contract of exit 1: exactly one line on stderr that says why.
    assert err.count("\n") == 1 and err.startswith("decoupled redesign: no decoupling design: ")
    assert "M[joint_2_actuator, joint_3_actuator] cannot be made zero" in err
    assert err.rstrip().endswith("no URDF written")
    status, stdout, err = _run(capsys, "kr16_original", "--out", str(out), "--radius", "0.72",
                               "--actuator-map", "identity", "--json")
    document = json.loads(stdout)
    assert status == 1 and document["feasible"] is False and document["output"] is None
    assert err.count("\n") == 1 and "no decoupling design" in err
    assert document["infeasibility"]["violations"][0]["entry"] == [
        "joint_2_actuator", "joint_3_actuator"]


def test_inertia_objective(capsys, tmp_path):
    status, stdout, _ = _run(capsys, "kr16_original", "--out", str(tmp_path / "k.urdf"),
                             "--radius", "0.72", "--objective", "inertia",
                             "--max-added-mass", "500", "--json", "--check-samples", "50")
    document = json.loads(stdout)
    assert status == 0 and document["objective"]["name"] == "inertia"
    assert document["total_added_mass"] <= 500 * (1 + 1e-8)


@pytest.fixture
def bad_models(tmp_path):
    (tmp_path / "prismatic.urdf").write_text(PRISMATIC)
    (tmp_path / "floating.urdf").write_text(FLOATING)
    return tmp_path


@pytest.mark.parametrize("args, message", [
    (["MISSING", "--radius", "0.5"], "missing.urdf: no such file"),
    (["2r_coupled", "--radius", "0"], "--radius must be > 0"),
    (["2r_coupled", "--radius", "-1"], "--radius must be > 0"),
    (["2r_coupled", "--envelope", "link_2=0,0,0,-1"], "radius must be > 0"),
    (["2r_coupled", "--envelope", "link_9=0,0,0,0.5"], "unknown link 'link_9'"),
    (["2r_coupled", "--envelope", "world=0,0,0,0.5"], "link 'world' does not move"),
    (["2r_coupled", "--envelope", "link_2=0,0,0"], "expected 4 numbers"),
    (["2r_coupled", "--envelope", "link_2"], "expected LINK=x,y,z,r"),
    (["2r_coupled", "--envelope", "link_2=a,0,0,1"], "must be numbers"),
    (["2r_coupled", "--envelope", "link_2=0,0,0,1", "--envelope", "link_2=0,0,0,2"],
     "more than once"),
    (["2r_coupled"], "give an envelope"),
    (["2r_coupled", "--radius", "0.2", "--links", "link_9"], "unknown link 'link_9'"),
    (["2r_coupled", "--envelope", "link_2=0,0,0,1", "--links", "link_1"], "no envelope for"),
    (["2r_coupled", "--radius", "0.2", "--objective", "inertia"], "needs --max-added-mass"),
    (["2r_coupled", "--radius", "0.2", "--max-added-mass", "-1"], "--max-added-mass must be"),
    (["2r_coupled", "--radius", "0.2", "--actuator-map", "NOPE.json"], "cannot read"),
    (["2r_coupled", "--radius", "0.2", "--actuator-map", "best"], "must be one of auto"),
    (["2r_coupled", "--radius", "0.2", "--check-samples", "0"], "--check-samples must be"),
    (["2r_coupled", "--radius", "0.2", "--oversampling", "0"], "--oversampling must be"),
    (["PRISMATIC", "--radius", "0.2"], "joint 'joint_2' is prismatic: only revolute"),
    (["FLOATING", "--radius", "0.2"], "specified as type floating which is not supported"),
])
def test_bad_input_is_exit_2_with_one_line(capsys, tmp_path, bad_models, args, message):
    args = [{"MISSING": str(tmp_path / "missing.urdf"),
             "PRISMATIC": str(bad_models / "prismatic.urdf"),
             "FLOATING": str(bad_models / "floating.urdf"),
             "NOPE.json": str(tmp_path / "nope.json")}.get(a, a) for a in args]
    out = tmp_path / "out.urdf"
    status, stdout, err = _run(capsys, *args[:1], "--out", str(out), *args[1:])
    assert status == 2
    assert message in err and err.count("\n") == 1, err
    assert stdout == "" and not out.exists()


@pytest.mark.parametrize("out, message", [("arm.xml", "must end in .urdf"),
                                          ("missing/arm.urdf", "does not exist")])
def test_bad_output_path_fails_before_any_work(capsys, tmp_path, out, message):
    status, _, err = _run(capsys, "2r_coupled", "--out", str(tmp_path / out), "--radius", "0.2")
    assert status == 2 and message in err and err.count("\n") == 1


def test_check_suggests_redesign(capsys):
    assert main(["check", "2r_coupled"]) == 1
    out = capsys.readouterr().out
    assert "decoupled redesign" in out and "--out NEW.urdf --radius R" in out
    assert main(["check", "2r_decoupled"]) == 0
    assert "decoupled redesign" not in capsys.readouterr().out


def test_a_planar_arm_from_a_file(capsys, tmp_path):
    path = arms.write(arms.planar_arm(**arms.THREE_LINK), tmp_path / "planar.urdf")
    status, stdout, _ = _run(capsys, path, "--out", str(tmp_path / "p.urdf"), "--radius", "0.3",
                             "--json", "--check-samples", "100")
    document = json.loads(stdout)
    assert status == 0 and len(document["maps_tried"]) == 6
    assert document["actuator_map"] == [[1, 0, 0], [1, 1, 0], [1, 1, 1]]


@pytest.fixture
def user_kr16(tmp_path):
    """A user's copy of the bundled KR 16 (not a bundled name)."""
    path = tmp_path / "myarm.urdf"
    path.write_text(bundled_path("kr16_original").read_text())
    return path


def test_a_design_far_heavier_than_the_arm_warns_on_stderr(capsys, tmp_path, user_kr16):
    out = tmp_path / "x.urdf"
    status, stdout, err = _run(capsys, str(user_kr16), "--radius", "0.1", "--out", str(out))
    assert status == 0 and out.is_file()
    assert err.count("\n") == 1 and err.startswith("decoupled redesign: warning: the design "
                                                   "adds 8.873e+04 kg, 362 times the arm's own "
                                                   "moving mass of 245 kg")
    assert "--max-added-mass" in err
    # link 1's 2.8e-5 kg of solver noise is gone: no mass, no point masses drawn.
    assert re.search(r"^link_1 +0$", stdout, re.MULTILINE), stdout
    assert "point mass" not in stdout.split("link_1", 1)[1].split("\n", 1)[0]
    assert main(["check", str(out), "--samples", "1000"]) == 0
    capsys.readouterr()
    status, stdout, err = _run(capsys, str(user_kr16), "--radius", "0.1", "--out", str(out),
                               "--json", "--check-samples", "50")
    document = json.loads(stdout)
    assert status == 0 and len(document["warnings"]) == 1
    assert document["warnings"][0] in err and document["added_mass_ratio"] > 300
    assert document["moving_mass"] == pytest.approx(245.0)
    assert document["added_mass"]["link_1"] == 0.0


def test_kept_noise_is_listed_as_not_drawn(capsys, tmp_path, monkeypatch):
    from decoupled.redesign import design

    monkeypatch.setattr(design, "NOISE_MASS_FRACTION", 0.1)
    status, stdout, _ = _run(capsys, "kr16_original", "--radius", "0.72", "--out",
                             str(tmp_path / "k.urdf"), "--check-samples", "50")
    assert status == 0
    assert re.search(r"^link_3 +41\.28 +solver noise, kept in the inertial .* not drawn$",
                     stdout, re.MULTILINE), stdout


def _same_file_paths(tmp_path, source):
    (tmp_path / "link.urdf").symlink_to(source)
    (tmp_path / "folder").symlink_to(tmp_path, target_is_directory=True)
    os.link(source, tmp_path / "hard.urdf")
    return {"the same name": source, "a symbolic link to it": tmp_path / "link.urdf",
            "through a linked folder": tmp_path / "folder" / source.name,
            "a relative name": os.path.relpath(source),
            "a hard link": tmp_path / "hard.urdf"}


@pytest.mark.parametrize("how", ["the same name", "a symbolic link to it",
                                 "through a linked folder", "a relative name", "a hard link"])
def test_the_output_may_not_overwrite_the_input(capsys, tmp_path, user_kr16, how):
    before = user_kr16.read_bytes()
    out = _same_file_paths(tmp_path, user_kr16)[how]
    status, stdout, err = _run(capsys, str(user_kr16), "--radius", "0.72", "--out", str(out))
    assert status == 2 and stdout == "" and err.count("\n") == 1
    assert "is the URDF the redesign starts from" in err
    assert user_kr16.read_bytes() == before


def test_a_bundled_model_may_not_be_overwritten(capsys):
    path = bundled_path("2r_coupled")
    before = path.read_bytes()
    status, _, err = _run(capsys, "2r_coupled", "--radius", "0.2", "--out", str(path))
    assert status == 2 and "is the URDF the redesign starts from" in err
    assert path.read_bytes() == before


def test_a_design_that_fails_the_check_says_so_on_stderr(capsys, tmp_path, monkeypatch):
    from decoupled.redesign import design
    from decoupled.redesign.regressor import grid_with_points

    # Two angles per joint: a "design" that only looks decoupled on them.
    monkeypatch.setattr(design, "exact_grids",
                        lambda plant, joints, oversampling: grid_with_points(plant, joints, 2, 2))
    out = tmp_path / "coarse.urdf"
    status, stdout, err = _run(capsys, "kr16_original", "--radius", "0.72", "--out", str(out),
                               "--check-samples", "200")
    assert status == 1 and "NOT decoupled" in stdout
    assert err.count("\n") == 1
    assert err.startswith(f"decoupled redesign: wrote {out}, but it fails the decoupling check "
                          "at 200 samples (")
