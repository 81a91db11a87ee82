"""``decoupled validate`` through decoupled.cli.main: exit codes, JSON, tables, plot."""

import json

import pytest

from decoupled.cli import main

METRIC_KEYS = {"joint", "ise", "joule", "max_torque"}


@pytest.fixture(scope="module")
def lqr_2r_json():
    """One full run (computed torque included), shared by the JSON tests."""
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(["validate", "--robot", "2r", "--controller", "lqr", "--json"])
    return status, out.getvalue()


def test_json_is_one_object_with_the_three_lists(lqr_2r_json):
    status, out = lqr_2r_json
    assert status == 0
    document = json.loads(out)  # exactly one JSON object
    for key in ("decoupled", "coupled", "prediction"):
        assert isinstance(document[key], list) and len(document[key]) == 2
        for row in document[key]:
            assert set(row) >= METRIC_KEYS
    assert [r["joint"] for r in document["decoupled"]] == ["joint_1_actuator",
                                                           "joint_2_actuator"]
    assert document["robot"] == "2r" and document["controller"] == "lqr"
    assert document["matches_prediction"] is True
    assert document["largest_difference"] < 1e-3


def test_json_agrees_with_itself(lqr_2r_json):
    document = json.loads(lqr_2r_json[1])
    for row, d, p in zip(document["relative_differences"]["decoupled_vs_prediction"],
                         document["decoupled"], document["prediction"]):
        for m in ("ise", "joule", "max_torque"):
            assert row[m] == pytest.approx((d[m] - p[m]) / p[m], rel=1e-9, abs=1e-15)
    # The design inertias are the decoupling check's.
    inertias = document["parameters"]["design_inertias"]["decoupled"]
    assert inertias == pytest.approx([0.4, 0.2021549], rel=1e-6)


def test_json_has_the_computed_torque_baseline(lqr_2r_json):
    ct = json.loads(lqr_2r_json[1])["computed_torque"]
    assert ct["model"] == "2r_coupled"
    assert all(row["ise"] < 1e-12 for row in ct["joints"])  # exact model, feedforward
    assert ct["evaluation_us"]["median_us"] > 0
    assert ct["per_joint_evaluation_us"]["median_us"] > 0
    assert ct["simulation"]["computed_torque"]["steps"] > 0
    assert len(ct["kp"]) == len(ct["kd"]) == 2


def test_the_coupled_arm_differs_and_gravity_says_why(lqr_2r_json):
    document = json.loads(lqr_2r_json[1])
    coupled = document["relative_differences"]["coupled_vs_its_prediction"]
    assert abs(coupled[1]["joule"]) > 1.0  # joint 2 holds the arm against gravity
    dynamics = document["reference_dynamics"]
    assert dynamics["coupled"][1]["max_gravity_torque"] > 1.0
    assert all(row["max_deviation_torque"] < 1e-9 for row in dynamics["decoupled"])


def test_the_table_has_units_and_a_verdict(capsys, tmp_path):
    figure = tmp_path / "validate.png"
    status = main(["validate", "--robot", "2r", "--controller", "twisting",
                   "--targets", "45", "30", "--duration", "0.8", "--no-computed-torque",
                   "--plot", str(figure)])
    assert status == 0
    out = capsys.readouterr().out
    for text in ("ISE (rad²·s)", "Joule (N²·m²·s)", "max |τ| (N·m)",
                 "redesigned, multibody", "redesigned, double integrator",
                 "original, multibody", "(45, 30) deg in 0.8 s",
                 "matches its double-integrator prediction within 0.01: yes",
                 "gravity", f"figure: {figure}"):
        assert text in out, text
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_tolerance_that_cannot_be_met_is_exit_1(capsys):
    assert main(["validate", "--robot", "2r", "--controller", "lqr", "--json",
                 "--no-computed-torque", "--tolerance", "1e-15"]) == 1
    assert json.loads(capsys.readouterr().out)["matches_prediction"] is False


@pytest.mark.parametrize("argv, message", [
    (["--duration", "0"], "duration must be positive, got 0.0 s"),
    (["--targets", "200"], "target outside the joint limits: joint 'joint_1'"),
    (["--targets", "10", "20", "30"], "targets: got 3 values for 2 actuators"),
    (["--friction-scale", "-1"], "friction scale must be finite and non-negative"),
    (["--horizon", "-2"], "horizon must be positive"),
])
def test_bad_input_is_exit_2_with_one_line(capsys, argv, message):
    assert main(["validate", "--robot", "2r", "--no-computed-torque", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("decoupled validate: error: ") and message in err
    assert err.count("\n") == 1


@pytest.mark.parametrize("argv", [["--robot", "puma"], ["--controller", "pid"]])
def test_unknown_choices_are_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as e:
        main(["validate", *argv])
    assert e.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


@pytest.mark.parametrize("name, message", [
    ("x.foo", "the file name must end in .png, .svg, .pdf"),
    ("missing/x.png", "does not exist"),
    ("a_file/x.png", "is not a folder"),
    ("a_folder", "it is a folder"),
])
def test_a_bad_plot_path_is_exit_2_before_the_run(capsys, monkeypatch, tmp_path, name,
                                                  message):
    import decoupled.validation.compare as compare

    def no_run(**kwargs):
        raise AssertionError("the run started before the plot path was checked")

    monkeypatch.setattr(compare, "validate", no_run)
    (tmp_path / "a_file").write_text("not a folder")
    (tmp_path / "a_folder.png").mkdir()
    path = tmp_path / ("a_folder.png" if name == "a_folder" else name)
    assert main(["validate", "--robot", "2r", "--plot", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("decoupled validate: error: cannot write ") and message in err
    assert err.count("\n") == 1
    assert not (tmp_path / "x.foo").exists()


def test_plot_validation_checks_its_path_before_drawing(tmp_path):
    from decoupled.errors import InputError
    from decoupled.validation.plot import plot_validation

    # The validation is never looked at: the path is refused first.
    with pytest.raises(InputError, match="the file name must end in"):
        plot_validation(None, tmp_path / "figure.txt")
    with pytest.raises(InputError, match="does not exist"):
        plot_validation(None, tmp_path / "missing" / "figure.png")
