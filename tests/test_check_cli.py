"""``decoupled check`` through decoupled.cli.main: exit codes, JSON, summary."""

import json

import pytest

from decoupled.cli import main
from decoupled.models import kr16
from decoupled.models.urdf_writer import to_urdf

HEADLINE_KEYS = {"decoupled", "actuator_inertias", "max_off_diagonal",
                 "max_inertia_variation", "max_gravity_torque", "samples"}


@pytest.mark.parametrize("name, status", [("2r_decoupled", 0), ("kr16_decoupled", 0),
                                          ("2r_coupled", 1), ("kr16_original", 1)])
def test_exit_status_and_json(capsys, name, status):
    assert main(["check", name, "--json", "--samples", "20"]) == status
    out = capsys.readouterr().out
    document = json.loads(out)  # exactly one JSON object
    assert set(document) >= HEADLINE_KEYS
    assert document["decoupled"] is (status == 0)
    assert document["samples"] == 20
    assert document["model"] == name


def test_summary_names_the_failing_condition_and_where(capsys):
    assert main(["check", "kr16_original"]) == 1
    out = capsys.readouterr().out
    assert "NOT decoupled" in out
    assert "FAIL gravity torque" in out
    assert "gravity torque on joint_2_actuator at q = (0.00, 0.00, 0.00) deg = " \
           "(0.0000, 0.0000, 0.0000) rad" in out
    assert "FAIL off-diagonal inertia" in out
    assert "M[joint_2_actuator, joint_3_actuator] at q = (" in out


@pytest.mark.parametrize("json_flag", [[], ["--json"]])
def test_a_failing_check_says_so_in_one_line_on_stderr(capsys, json_flag):
    assert main(["check", "kr16_original", "--samples", "20", *json_flag]) == 1
    out, err = capsys.readouterr()
    assert out.strip()  # the report stays on stdout
    assert err.count("\n") == 1
    assert err.startswith("decoupled check: kr16_original is not decoupled: off-diagonal "
                          "inertia ")
    assert "at M[joint_2_actuator, joint_3_actuator] > tolerance" in err
    assert "gravity torque 902.5 N·m on joint_2_actuator > tolerance 0.001531 N·m" in err
    assert main(["check", "kr16_decoupled", "--samples", "20"]) == 0
    assert capsys.readouterr().err == ""


def test_summary_of_a_decoupled_model(capsys):
    assert main(["check", "kr16_decoupled", "--samples", "10", "--seed", "7"]) == 0
    out = capsys.readouterr().out
    assert "decoupled (10 samples, seed 7)" in out
    assert "FAIL" not in out
    for motor in ("motor_1", "motor_2", "motor_3"):
        assert motor in out


def test_tolerances_from_the_command_line(capsys):
    assert main(["check", "kr16_original", "--json", "--gravity-rtol", "1",
                 "--inertia-rtol", "1"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["decoupled"] is True
    assert document["tolerances"]["off_diagonal"] >= max(document["actuator_inertias"])


def test_missing_file_is_exit_2(capsys, tmp_path):
    assert main(["check", str(tmp_path / "missing.urdf")]) == 2
    err = capsys.readouterr().err
    assert "missing.urdf: no such file" in err and err.count("\n") == 1


@pytest.mark.parametrize("samples", ["0", "-1"])
def test_bad_samples_is_exit_2(capsys, samples):
    assert main(["check", "2r_decoupled", "--samples", samples]) == 2
    assert "samples must be an integer >= 1" in capsys.readouterr().err


def test_non_numeric_samples_is_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["check", "2r_decoupled", "--samples", "many"])
    assert e.value.code == 2


def test_non_physical_inertia_is_exit_2(capsys, tmp_path):
    path = tmp_path / "printed.urdf"
    path.write_text(to_urdf(kr16.paper_printed_arm(), generator="test"))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "non-physical inertia" in err and "Traceback" not in err


def test_malformed_xml_is_exit_2(capsys, tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'></robot>")
    assert main(["check", str(path)]) == 2
    assert "malformed XML at line 1" in capsys.readouterr().err
