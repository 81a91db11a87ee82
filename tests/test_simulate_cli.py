"""`decoupled simulate`: JSON output, overrides, exit statuses and messages."""

import json

import pytest

from decoupled.cli import main


def run_json(capsys, *argv):
    assert main(["simulate", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_has_the_metrics_and_the_parameters_used(capsys):
    doc = run_json(capsys, "--controller", "lqr", "--inertia", "0.5", "--design-inertia", "0.4")
    for key in ("ise", "ise_paper", "paper_step", "joule", "max_torque", "parameters"):
        assert key in doc
    assert doc["paper_step"] == 1e-5
    assert doc["ise_paper"] == pytest.approx(doc["ise"] / 1e-5)
    p = doc["parameters"]
    assert p["plant_inertia"] == 0.5 and p["design_inertia"] == 0.4
    assert p["controller_parameters"] == {"q_position": 6e5, "q_velocity": 2e4, "r": 0.05}
    # Table IV's 2R LQR row, to the tolerance the reproduction holds it to.
    assert doc["joule"] == pytest.approx(9.8852, rel=0.02)
    assert doc["max_torque"] == pytest.approx(3.1613, rel=0.02)


def test_design_inertia_defaults_to_the_plant_inertia(capsys):
    doc = run_json(capsys, "--controller", "lqr", "--inertia", "0.7")
    assert doc["parameters"]["design_inertia"] == 0.7


def test_overrides_reach_the_controller(capsys):
    # ε ≥ 0.7 keeps the run short: with smaller ε the law is so steep near zero error
    # that the error-controlled integrator crawls (the README's "Numerics" section).
    doc = run_json(capsys, "--controller", "twisting", "--mu", "800", "--nu", "1200",
                   "--epsilon", "0.75", "--theta-f", "1.0", "--tf", "0.8", "--friction-scale", "2")
    p = doc["parameters"]
    assert p["controller_parameters"] == {"mu": 800.0, "nu": 1200.0, "epsilon": 0.75}
    assert p["profile"] == {"theta_0": 0.0, "theta_f": 1.0, "t_f": 0.8}
    assert p["friction"]["coulomb"] == pytest.approx(2 * 3.40e-2)
    assert p["duration"] == 0.8


def test_lead_rule_and_gains(capsys):
    doc = run_json(capsys, "--controller", "lead", "--phase-lead", "50", "--lead-rule", "textbook",
                   "--crossover", "60")
    assert doc["parameters"]["controller_parameters"]["rule"] == "textbook"
    assert doc["parameters"]["controller_parameters"]["phase_lead_deg"] == 50.0


def test_3r_picks_the_3r_gains(capsys):
    doc = run_json(capsys, "--robot", "3r", "--controller", "lqr")
    assert doc["parameters"]["plant_inertia"] == 57.6
    assert doc["parameters"]["controller_parameters"]["q_position"] == 6e8


def test_summary_names_units_and_convention(capsys):
    assert main(["simulate", "--controller", "lqr"]) == 0
    out = capsys.readouterr().out
    for text in ("rad²·s", "N²·m²·s", "N·m", "h = 1e-05 s", "runge_kutta3"):
        assert text in out


def test_plot_is_written(tmp_path, capsys):
    target = tmp_path / "run.png"
    assert main(["simulate", "--controller", "lqr", "--plot", str(target)]) == 0
    assert target.stat().st_size > 10_000
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("argv, message", [
    (["--controller", "twisting", "--nu", "900"], "nu > mu"),
    (["--controller", "twisting", "--epsilon", "1"], r"epsilon must be in \[0, 1\)"),
    (["--controller", "twisting", "--epsilon", "-0.1"], r"epsilon must be in \[0, 1\)"),
    (["--controller", "lqr", "--inertia", "-1"], "plant inertia must be positive"),
    (["--controller", "lqr", "--design-inertia", "0"], "design inertia must be positive"),
    (["--controller", "lqr", "--tf", "0"], "duration t_f must be positive"),
    (["--controller", "lqr", "--r", "0"], "R must be positive"),
    (["--controller", "mrac", "--gamma", "-2"], "gamma must be positive"),
    (["--controller", "lead", "--phase-lead", "95"], r"phase lead must be in \(0°, 90°\)"),
    (["--controller", "lqr", "--friction-scale", "-1"], "friction scale must be"),
    (["--controller", "lqr", "--gamma", "3"], "--gamma does not apply to the lqr controller"),
    (["--controller", "lqr", "--integrator", "rk99"], "unknown integrator 'rk99'"),
    (["--controller", "lqr", "--accuracy", "2"], "accuracy must be in"),
    (["--controller", "lqr", "--fixed-step", "inf"], "fixed step must be positive and finite"),
    (["--controller", "lqr", "--fixed-step", "0"], "fixed step must be positive and finite"),
    (["--controller", "lqr", "--tf", "1e-300"], "needs a non-finite acceleration"),
    (["--controller", "lqr", "--theta-f", "1e300"], "torque_scale .* is out of range"),
    (["--controller", "lead", "--lead-gain", "1e308"], "gives non-finite coefficients"),
    (["--controller", "lqr", "--inertia", "1e-308"], "LQR design failed"),
    (["--controller", "lqr", "--plot", "/tmp/decoupled-no-suffix"], "must end in .png"),
    (["--controller", "lqr", "--plot", "/nonexistent-folder/x.png"], "does not exist"),
])
def test_bad_parameters_exit_2_with_one_line(capsys, argv, message):
    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert pytest.importorskip("re").search(message, err), err


def test_unknown_controller_is_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--controller", "pid"])
    assert e.value.code == 2
    assert "invalid choice: 'pid'" in capsys.readouterr().err


def test_plot_into_a_file_as_folder_is_exit_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["simulate", "--controller", "lqr", "--plot", str(blocker / "x.png")]) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert main(["simulate", "--controller", "lqr", "--plot", str(tmp_path)]) == 2
    assert "it is a folder" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    # Non-finite adaptation at once: raised by the MRAC system, not waited for.
    ["--controller", "mrac", "--gamma", "1e308", "--inertia", "0.5", "--design-inertia", "0.4"],
    # A loop so stiff that error control asks for steps below 1e-10 s.
    ["--controller", "lead", "--lead-gain", "1e20"],
])
def test_runaway_loops_fail_fast_with_exit_1(capsys, argv):
    assert main(["simulate", *argv]) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and err.count("\n") == 1


def test_diverging_simulation_is_reported_with_exit_1(capsys):
    # Explicit Euler at 5 ms is unstable on the LQR loop's fast pole (≈ −1581 rad/s).
    status = main(["simulate", "--controller", "lqr", "--fixed-step", "0.005",
                   "--integrator", "explicit_euler"])
    assert status == 1
    err = capsys.readouterr().err
    assert "diverged" in err and err.count("\n") == 1
