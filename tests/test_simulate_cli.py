"""`decoupled simulate`: JSON output, overrides, exit statuses and messages."""

import json

import pytest

from decoupled.cli import main
from decoupled.compiled.c_build import compiler_available
from decoupled.integration import DEFAULTS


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
    assert p["inertia"] == 0.5 and p["design_inertia"] == 0.4
    assert p["controller_parameters"] == {"q": [6e5, 2e4], "r": 0.05}
    assert p["gains"]["K"] == pytest.approx([3464.10, 634.64], abs=0.01)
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
    assert (p["theta_0"], p["theta_f"], p["tf"]) == (0.0, 1.0, 0.8)
    assert p["friction"]["coulomb"] == pytest.approx(2 * 3.40e-2)
    assert p["duration"] == 0.8


def test_lead_rule_and_gains(capsys):
    doc = run_json(capsys, "--controller", "lead", "--phase-lead", "50", "--lead-rule", "textbook",
                   "--crossover", "60")
    # The textbook rule computes its own K0: the unused --lead-gain is not listed.
    assert doc["parameters"]["controller_parameters"] == {
        "phase_lead": 50.0, "crossover": 60.0, "lead_rule": "textbook"}
    gains = doc["parameters"]["gains"]
    # The textbook rule really crosses over at ωc with margin φm.
    assert gains["loop_crossover"] == pytest.approx(60.0, rel=1e-9)
    assert gains["phase_margin_deg"] == pytest.approx(50.0, rel=1e-9)


@pytest.mark.parametrize("robot", ["kr16", "3r"])
def test_kr16_picks_the_3r_gains(capsys, robot):
    doc = run_json(capsys, "--robot", robot, "--controller", "lqr")
    assert doc["robot"] == "kr16"
    assert doc["parameters"]["inertia"] == 57.6
    assert doc["parameters"]["controller_parameters"]["q"] == [6e8, 8e7]
    assert doc["parameters"]["gains"]["K"] == pytest.approx([109545, 40157], abs=1)


def test_every_controller_runs_and_reports_its_gains(capsys):
    from decoupled.controllers import CONTROLLERS

    for controller in CONTROLLERS:
        doc = run_json(capsys, "--controller", controller)
        assert doc["controller"] == controller and doc["parameters"]["gains"]


def test_pid_row(capsys):
    doc = run_json(capsys, "--controller", "pid")
    p = doc["parameters"]
    # Tuned for the 2R LQR loop's -3 dB bandwidth, 1592 rad/s; a triple pole at
    # ω = bandwidth / 3.899 gives kp = 3 I ω², ki = I ω³, kd = 3 I ω.
    assert p["controller_parameters"]["bandwidth"] == pytest.approx(1592.06, rel=1e-5)
    omega = p["gains"]["kd"] / (3 * 0.4)
    assert p["gains"]["kp"] == pytest.approx(3 * 0.4 * omega**2, rel=1e-12)
    assert p["gains"]["ki"] == pytest.approx(0.4 * omega**3, rel=1e-12)
    assert omega == pytest.approx(1592.06 / 3.899, rel=1e-3)
    assert doc["paper_step"] == 1e-5 and doc["final_error"] == pytest.approx(0, abs=1e-9)


def test_summary_names_units_and_convention(capsys):
    assert main(["simulate", "--controller", "lqr"]) == 0
    out = capsys.readouterr().out
    lqr = DEFAULTS["lqr"]
    for text in ("rad²·s", "N²·m²·s", "N·m", "h = 1e-05 s",
                 f"{lqr.scheme}, accuracy {lqr.accuracy:g}"):
        assert text in out


@pytest.mark.parametrize("argv, scheme, accuracy", [
    ([], DEFAULTS["lqr"].scheme, DEFAULTS["lqr"].accuracy),              # the controller's own
    (["--accuracy", "1e-5"], DEFAULTS["lqr"].scheme, 1e-5),              # its scheme, this one
    (["--integrator", "bogacki_shampine3"], "bogacki_shampine3",         # this scheme, its
     DEFAULTS["lqr"].accuracy),                                          # accuracy
    (["--fixed-step", "1e-4"], "runge_kutta3", None),
])
def test_integrator_flags_override_the_controllers_default(capsys, argv, scheme, accuracy):
    assert main(["simulate", "--controller", "lqr", "--json", *argv]) == 0
    integrator = json.loads(capsys.readouterr().out)["parameters"]["integrator"]
    assert integrator["scheme"] == scheme and integrator["accuracy"] == accuracy


def test_engines_give_the_same_numbers(capsys):
    out = {}
    engines = ("compiled", "diagram") + (("native",) if compiler_available() else ())
    for engine in engines:
        assert main(["simulate", "--controller", "twisting", "--friction-scale", "1",
                     "--json", "--engine", engine]) == 0
        out[engine] = json.loads(capsys.readouterr().out)
    for engine in engines:
        for metric in ("ise", "joule", "max_torque"):
            assert out[engine][metric] == pytest.approx(out["diagram"][metric], rel=1e-9)
        assert out[engine]["parameters"]["engine"] == engine


def test_a_textbook_lead_plot_shows_no_lead_gain(tmp_path, capsys, monkeypatch):
    import decoupled.plotting

    titles = []
    monkeypatch.setattr(decoupled.plotting, "plot_tracking",
                        lambda trace, *, title, **kwargs: titles.append(title))
    for rule in ("textbook", "paper"):
        assert main(["simulate", "--controller", "lead", "--lead-rule", rule,
                     "--plot", str(tmp_path / "lead.png")]) == 0
        assert "parameters       phase_lead = 70" in capsys.readouterr().out
    textbook, paper = titles
    assert "lead_gain" not in textbook and "lead_rule = textbook" in textbook
    assert "lead_gain = 2e+04" in paper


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
    (["--controller", "pid", "--mu", "3", "--nu", "4"],
     "--mu, --nu do not apply to the pid controller"),
    (["--controller", "pid", "--bandwidth", "-3"], "PID bandwidth must be positive"),
    (["--controller", "lqr", "--integrator", "rk99"], "unknown integrator 'rk99'"),
    (["--controller", "lqr", "--accuracy", "2"], "accuracy must be in"),
    (["--controller", "lqr", "--fixed-step", "inf"], "fixed step must be positive and finite"),
    (["--controller", "lqr", "--fixed-step", "0"], "fixed step must be positive and finite"),
    (["--controller", "lqr", "--tf", "1e-300"], "needs a non-finite acceleration"),
    (["--controller", "lqr", "--theta-f", "1e300"],
     r"\(--theta-0, --theta-f, --tf, --inertia\) needs a torque"),
    (["--controller", "lead", "--lead-gain", "1e308"], "gives non-finite coefficients"),
    (["--controller", "lead", "--lead-rule", "textbook", "--lead-gain", "5"],
     "--lead-gain does not apply to --lead-rule textbook: that rule computes K0"),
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
        main(["simulate", "--controller", "pd"])
    assert e.value.code == 2
    assert "invalid choice: 'pd'" in capsys.readouterr().err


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


def test_csv_has_every_step(tmp_path, capsys):
    target = tmp_path / "run.csv"
    assert main(["simulate", "--controller", "lqr", "--csv", str(target), "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)["steps"]
    lines = target.read_text().splitlines()
    assert lines[0] == "t_s,theta_desired_rad,theta_rad,error_rad,torque_Nm"
    rows = [[float(x) for x in line.split(",")] for line in lines[1:]]
    assert len(rows) >= steps
    t, desired, theta, error, _ = zip(*rows, strict=True)
    assert t[0] == 0.0 and t[-1] == pytest.approx(1.0)
    assert all(abs(e - (a - d)) <= 1e-15 for e, a, d in zip(error, theta, desired, strict=True))


def test_csv_path_is_checked_before_the_run(tmp_path, capsys):
    assert main(["simulate", "--controller", "lqr", "--csv", str(tmp_path / "x.txt")]) == 2
    assert "must end in .csv" in capsys.readouterr().err


def test_a_negative_ise_is_called_what_it_is(capsys):
    """MRAC on its exact design tracks to ~1e-17 rad²·s, below what its default
    accuracy resolves: the ISE comes out slightly negative, and is said to be
    integration error rather than shown as a result."""
    import json

    from decoupled.cli import main

    assert main(["simulate", "--controller", "mrac", "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["ise"] < 0 and document["ise_below_resolution"] is True
    assert main(["simulate", "--controller", "mrac"]) == 0
    assert "below the integrator's resolution: an ISE cannot be negative" in \
        capsys.readouterr().out
    assert main(["simulate", "--controller", "lqr", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["ise_below_resolution"] is False
