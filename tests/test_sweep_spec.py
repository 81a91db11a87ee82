"""Sweep specs: distributions, YAML, the checks that refuse bad specs, the run design."""

import argparse
import math
import pathlib

import numpy as np
import pytest

from decoupled.cli import main
from decoupled.compiled import c_build
from decoupled.errors import InputError
from decoupled.models.loading import resolve_path
from decoupled.sweep.design import SweepDesign
from decoupled.sweep.distributions import (
    Choices,
    Gaussian,
    Grid,
    LogNormal,
    Uniform,
    Values,
    parse_distribution,
)
from decoupled.sweep.spec import BATCHED_FROM, SweepSpec, check_spec, load_spec


@pytest.mark.parametrize("text, expected", [
    ("uniform:0.3:0.7", Uniform(0.3, 0.7)),
    ("normal:1:0.1", Gaussian(1.0, 0.1)),
    ("normal:1:0.1:0.5:1.5", Gaussian(1.0, 0.1, 0.5, 1.5)),
    ("lognormal:0:0.5", LogNormal(0.0, 0.5)),
    ("grid:0.2:1.2:11", Grid(0.2, 1.2, 11)),
    ("loggrid:1:100:3", Grid(1.0, 100.0, 3, log=True)),
    ("values:0,1,30", Values([0.0, 1.0, 30.0])),
    ("values:kr16_decoupled,kr16_original", Choices(["kr16_decoupled", "kr16_original"])),
])
def test_compact_distributions(text, expected):
    assert parse_distribution(text, "x") == expected


def test_grids_and_draws():
    assert Grid(0.2, 1.2, 6).points() == pytest.approx([0.2, 0.4, 0.6, 0.8, 1.0, 1.2])
    assert Grid(1.0, 100.0, 3, log=True).points() == pytest.approx([1.0, 10.0, 100.0])
    rng = np.random.default_rng(0)
    draws = Gaussian(0.5, 0.3, 0.2, 0.8).sample(rng, 2000)
    assert draws.min() >= 0.2 and draws.max() <= 0.8 and abs(draws.mean() - 0.5) < 0.02
    assert np.all(LogNormal(0.0, 1.0).sample(rng, 100) > 0)


def test_a_yaml_spec_with_tags_and_compact_text(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("""
controllers: [lqr, mrac]
parameters:
  design_inertia: 0.4
  friction_scale: 1
  plant_inertia: !Uniform {min: 0.3, max: 0.7}
  gamma: "lognormal:0.7:0.2"
  lead_rule: textbook
samples: 10
seed: 3
""")
    with pytest.raises(InputError, match="lead_rule: a parameter of the lead controller"):
        check_spec(load_spec(path))
    path.write_text(path.read_text().replace("  lead_rule: textbook\n", ""))
    checked = check_spec(load_spec(path))
    assert checked.controllers == ("lqr", "mrac") and checked.samples == 10
    assert checked.axis("plant_inertia").random and checked.axis("gamma").random
    assert checked.axis("friction_scale").value == 1.0


def load_spec_text(text):
    import tempfile
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "spec.yaml"
        path.write_text(text)
        return load_spec(path)


def _spec(**kwargs):
    return SweepSpec(**{"controllers": ["lqr"], **kwargs})


# One line naming the field, for every kind of bad spec.
@pytest.mark.parametrize("spec, message", [
    (_spec(controllers=["lqr", "pd"]), r"controllers: unknown controller 'pd'"),
    (_spec(controllers=[]), r"controllers: name at least one"),
    (_spec(parameters={"stiffness": 1.0}), r"unknown parameter 'stiffness'"),
    (_spec(parameters={"q": 1.0}), r"--q takes 2 values; sweep its fields q_position"),
    (_spec(parameters={"plant_inertia": "uniform:0.7:0.3"}), r"plant_inertia: empty range"),
    (_spec(parameters={"tf": "grid:1:1:3"}), r"tf: empty range"),
    (_spec(parameters={"plant_inertia": "uniform:-0.1:0.7"}),
     r"plant_inertia: uniform:-0.1:0.7 can draw values down to -0.1 kg·m², but "
     r"plant_inertia must be positive$"),
    (_spec(parameters={"plant_inertia": "normal:0.5:0.1"}),
     r"plant_inertia: normal:0.5:0.1 is unbounded below.*truncate it"),
    (_spec(parameters={"design_inertia": "grid:0:1:5"}),
     r"design_inertia: grid:0:1:5 includes 0 kg·m², but design_inertia must be positive$"),
    (_spec(parameters={"inertia_ratio": "values:1,-2"}),
     r"inertia_ratio: values:1,-2 includes -2, but inertia_ratio must be positive"),
    (_spec(parameters={"r": "normal:0.05:0.01"}), r"r: normal.*\(truncate it"),
    (_spec(parameters={"friction_scale": -1.0}), r"^friction_scale must be >= 0, got -1$"),
    (_spec(parameters={"plant_inertia": "gauss:1:2"}), r"plant_inertia: unknown distribution"),
    (_spec(parameters={"plant_inertia": "uniform:0.3"}), r"plant_inertia: uniform takes 2"),
    (_spec(parameters={"plant_inertia": "normal:0.5:0.1:0.9:0.8"}),
     r"plant_inertia: empty truncation"),
    (_spec(parameters={"plant_inertia": 0.4, "inertia_ratio": 1.2}), r"not both"),
    (_spec(parameters={"payload_mass": 1.0}), r"payload_mass.*does not apply to the joint"),
    (_spec(parameters={"lead_rule": "values:paper,textbook"}, controllers=["lqr"]),
     r"lead_rule: a parameter of the lead controller"),
    (_spec(parameters={"lead_rule": "grid:0:1:2"}, controllers=["lead"]),
     r"lead_rule: takes words"),
    (_spec(parameters={"lead_rule": "textbook", "lead_gain": "values:1e4,2e4"},
           controllers=["lead"]), r"^lead_gain: does not apply to the textbook lead rule"),
    (_spec(parameters={"lead_rule": "values:paper,textbook", "lead_gain": 1e4},
           controllers=["lead"]), r"^lead_gain: does not apply to the textbook lead rule"),
    (_spec(loop="legs"), r"loop: unknown loop"),
    (_spec(engine="gpu"), r"engine: unknown engine"),
    (_spec(steps=1000), r"steps: must be a power of two"),
    (_spec(tolerance=0.0), r"tolerance: must be in"),
    (_spec(robot="puma"), r"unknown robot"),
    (_spec(loop="arm", parameters={"model": "values:kr16_decoupled,nowhere.urdf"}),
     r"model: nowhere.urdf: no such file"),
    (_spec(samples=0, parameters={"plant_inertia": "uniform:0.3:0.7"}),
     r"^samples: must be a whole number >= 1, got 0$"),
    (_spec(samples=3, parameters={"plant_inertia": "grid:0.3:0.7:3"}),
     r"^samples: 3 Monte Carlo samples need a random parameter \(uniform, normal or lognormal"),
    (_spec(tolerance=0.5, engine="simulate"),
     r"^tolerance does not apply to engine simulate: only the batched engine refines"),
    (_spec(max_steps=1024, engine="simulate"), r"^max_steps does not apply to engine simulate"),
    (_spec(max_wall_time=5.0, engine="batched"), r"^max_wall_time does not apply to the "
     r"batched engine: its runs share one fixed-step simulation"),
    (_spec(max_wall_time=5.0, steps=1024), r"^steps and max_wall_time ask for different "
     r"engines: steps is the batched engine's option, max_wall_time engine simulate's; give "
     r"one of them, or choose the engine with engine$"),
    (_spec(max_wall_time=5.0, tolerance=1e-3), r"^tolerance and max_wall_time ask for "
     r"different engines"),
    (_spec(max_wall_time=5.0, steps=1024, engine="batched"), r"^max_wall_time does not "
     r"apply to the batched engine"),
    (_spec(allow_coupled=True), r"^allow_coupled does not apply to the joint loop"),
    (_spec(loop="arm", steps=1024), r"^steps does not apply to the arm loop"),
    (_spec(loop="arm", engine="simulate"), r"^engine does not apply to the arm loop"),
    (_spec(loop="arm", max_wall_time=0.0), r"^max_wall_time: must be a positive number of "
     r"seconds \(inf: no budget\), got 0.0$"),
    (_spec(loop="arm", robot="kr16", parameters={"model": "2r_coupled"}),
     r"^model: model '2r_coupled' is not dynamically decoupled \(off diagonal .* "
     r"--allow-coupled"),
])
def test_bad_specs_are_refused_naming_the_field(spec, message):
    with pytest.raises(InputError, match=message):
        check_spec(spec)


@pytest.mark.parametrize("text, message", [
    ("samples: many\n", "invalid literal"),
    ("parameters: {plant_inertia: !Triangle {a: 1}}\n", "plant_inertia: unknown distribution tag "
     "!Triangle"),
    ("parameters: {plant_inertia: !Uniform {low: 1}}\n", "unknown field 'low'"),
    ("colour: red\n", "unknown field 'colour'"),
    ("controllers: [lqr\n", "s.yaml"),
])
def test_malformed_files_name_the_field(tmp_path, text, message):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        load_spec(path)


@pytest.mark.parametrize("text, message", [
    ("parameters:\n  plant_inertia: 0.3\n  plant_inertia: uniform:0.3:0.7\n",
     "parameters: plant_inertia is given twice"),
    ("seed: 1\nseed: 2\n", "seed is given twice"),
])
def test_a_key_given_twice_in_a_file_is_refused(tmp_path, text, message):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=f"^{path}: {message}$"):
        load_spec(path)


def test_options_that_apply_are_kept_and_written_and_the_others_not():
    arm = check_spec(_spec(loop="arm", max_wall_time=math.inf))
    assert arm.describe()["max_wall_time"] == math.inf
    assert not {"engine", "steps", "tolerance", "max_steps"} & set(arm.describe())
    text = arm.to_yaml()
    assert "max_wall_time: .inf" in text and "allow_coupled: false" in text
    for key in ("engine", "steps", "tolerance", "max_steps"):
        assert f"\n{key}:" not in text, key
    batched = check_spec(_spec(engine="batched")).to_yaml()
    assert "engine: batched" in batched and "max_steps: 131072" in batched
    assert "\nsteps:" not in batched and "max_wall_time" not in batched  # 0: per controller
    assert "\nsteps: 512" in check_spec(_spec(steps=512)).to_yaml()


def test_a_model_path_is_stored_absolute_and_the_written_spec_runs_from_elsewhere(
        tmp_path, monkeypatch):
    import shutil

    from decoupled.models.loading import resolve_path

    (tmp_path / "models").mkdir()
    shutil.copy(resolve_path("2r_decoupled"), tmp_path / "models" / "my_arm.urdf")
    monkeypatch.chdir(tmp_path / "models")
    checked = check_spec(_spec(loop="arm", parameters={"model": "my_arm.urdf"}))
    assert checked.axis("model").value == str(tmp_path / "models" / "my_arm.urdf")
    (tmp_path / "spec.yaml").write_text(checked.to_yaml())
    monkeypatch.chdir(tmp_path)
    again = check_spec(load_spec(tmp_path / "spec.yaml"))
    assert again.describe() == checked.describe()
    with pytest.raises(InputError, match=r"model: my_arm\.urdf: no such file"):
        check_spec(_spec(loop="arm", parameters={"model": "my_arm.urdf"}))  # cwd-relative
    monkeypatch.chdir(tmp_path / "models")
    choices = check_spec(_spec(loop="arm", parameters={
        "model": "values:2r_decoupled,my_arm.urdf"})).axis("model").distribution
    assert choices.values == ["2r_decoupled", str(tmp_path / "models" / "my_arm.urdf")]


def test_a_coupled_model_runs_as_the_robots_original_or_when_allowed():
    pair = check_spec(_spec(loop="arm", robot="kr16",
                            parameters={"model": "values:kr16_decoupled,kr16_original"}))
    assert pair.coupled == ("kr16_original",)  # validate --robot kr16 runs it too
    allowed = check_spec(_spec(loop="arm", robot="kr16", allow_coupled=True,
                               parameters={"model": "2r_coupled"}))
    assert allowed.coupled == ("2r_coupled",)
    # The original given by its path is the original too.
    path = str(resolve_path("kr16_original"))
    by_path = check_spec(_spec(loop="arm", robot="kr16", parameters={"model": path}))
    assert by_path.coupled == (path,)


def test_one_controller_may_be_given_without_a_list(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("controllers: lqr, pid\n")
    assert load_spec(path).controllers == ["lqr", "pid"]


def test_an_unreadable_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read sweep spec"):
        load_spec(tmp_path / "missing.yaml")
    with pytest.raises(InputError, match="cannot read sweep spec"):
        load_spec(tmp_path)


@pytest.mark.parametrize("argv, message", [
    (["--controller", "lqr,pd"], "unknown controller 'pd'"),
    (["--vary", "stiffness=uniform:1:2"], "unknown parameter 'stiffness'"),
    (["--vary", "plant_inertia=uniform:0.5:0.5"], "plant_inertia: empty range"),
    (["--vary", "plant_inertia=normal:0.5:0.2"],
     "--vary plant_inertia: normal:0.5:0.2 is unbounded below"),
    (["--vary", "plant_inertia"], "expected NAME=VALUE"),
    (["--controller", "lqr", "--gamma", "3"], "--gamma: a parameter of the mrac controller"),
    (["SPEC.yaml"], "cannot read sweep spec SPEC.yaml"),
    # Checked before the folder is made.
    (["--workers", "0"], "--workers must be at least 1, got 0"),
    (["--chunk-size", "0"], "--chunk-size must be at least 1, got 0"),
    (["--scheduler", "notanaddress"], "--scheduler 'notanaddress': not a scheduler address "
     "(missing port number"),
    (["--scheduler", "ftp://host:1"], "not a scheduler address (unknown address scheme"),
    # Ignored or overridden input, refused naming the flag.
    (["--samples", "0", "--vary", "plant_inertia=uniform:0.3:0.7"],
     "--samples: must be a whole number >= 1, got 0"),
    (["--samples", "3"], "--samples: 3 Monte Carlo samples need a random parameter"),
    (["--samples", "3", "--vary", "tf=grid:1:2:3"], "--samples: 3 Monte Carlo samples need"),
    (["--vary", "tf=grid:1:2:3", "--vary", "tf=values:1,2"],
     "tf: given twice, by --vary tf and --vary tf; give each parameter once"),
    (["--inertia", "0.5", "--vary", "plant_inertia=grid:0.3:0.7:3"],
     "plant_inertia: given twice, by --inertia and --vary plant_inertia"),
    (["--set", "plant_inertia=0.5", "--vary", "inertia=grid:0.3:0.7:3"],
     "plant_inertia: given twice, by --set plant_inertia and --vary inertia"),
    (["--q", "1e5", "1e3", "--vary", "q_position=loggrid:1e4:1e6:3"],
     "q_position: given twice, by --q (q_position) and --vary q_position"),
    (["--tf", "0"], "error: --tf must be positive, got 0 s\n"),
    (["--inertia", "-1"], "error: --inertia must be positive, got -1 kg·m²\n"),
    (["--vary", "tf=uniform:0:2", "--samples", "4"],
     "error: --vary tf: uniform:0:2 can draw values down to 0 s, but tf must be positive\n"),
    (["--friction-scale", "-1"], "error: --friction-scale must be >= 0, got -1\n"),
    # Options that do not apply to the loop or engine.
    (["--loop", "arm", "--steps", "1024"], "--steps does not apply to the arm loop"),
    (["--loop", "arm", "--engine", "batched"], "--engine does not apply to the arm loop"),
    (["--engine", "batched", "--max-wall-time", "5"], "--max-wall-time does not apply to the "
     "batched engine: its runs share one fixed-step simulation, bounded by --max-steps"),
    (["--steps", "1024", "--max-wall-time", "5"], "--steps and --max-wall-time ask for "
     "different engines: --steps is the batched engine's option, --max-wall-time engine "
     "simulate's; give one of them, or choose the engine with --engine"),
    (["--max-steps", "131072", "--max-wall-time", "30"], "--max-steps and --max-wall-time "
     "ask for different engines"),   # both given at their defaults
    (["--engine", "simulate", "--tolerance", "1e-3"],
     "--tolerance does not apply to engine simulate"),
    (["--allow-coupled"], "--allow-coupled does not apply to the joint loop"),
    # A coupled arm, as validate refuses it.
    (["--loop", "arm", "--set", "model=2r_coupled", "--robot", "kr16"],
     "error: --set model: model '2r_coupled' is not dynamically decoupled (off diagonal"),
])
def test_the_command_exits_2_with_one_line(tmp_path, capsys, argv, message):
    status = main(["sweep", *argv, "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_allow_coupled_goes_with_a_spec_file_too(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text("loop: arm\nrobot: kr16\nparameters: {model: 2r_coupled}\n")
    status = main(["sweep", str(path), "--out", str(tmp_path / "out")])
    assert status == 2 and "--allow-coupled" in capsys.readouterr().err
    from decoupled.commands.sweep import spec_from_args

    spec, labels, given = spec_from_args(_parse([str(path), "--allow-coupled"]))
    assert spec.allow_coupled and check_spec(spec, labels, given).coupled == ("2r_coupled",)


def _parse(argv):
    from decoupled.cli import make_parser

    return make_parser().parse_args(["sweep", *argv, "--out", "unused"])


def test_the_design_crosses_grids_with_samples_and_shares_the_samples():
    checked = check_spec(_spec(
        controllers=["lqr", "mrac"],
        parameters={"plant_inertia": "uniform:0.3:0.7", "friction_scale": "values:0,1",
                    "gamma": "grid:1:3:3", "design_inertia": 0.4},
        samples=4, seed=7))
    design = SweepDesign(checked)
    assert design.total == 2 * 4 + 2 * 3 * 4  # lqr: friction × samples; mrac: × gamma
    rows = design.rows()
    assert [r["run"] for r in rows] == list(range(design.total))
    lqr = [r for r in rows if r["controller"] == "lqr"]
    mrac = [r for r in rows if r["controller"] == "mrac"]
    assert "gamma" not in lqr[0] and {r["gamma"] for r in mrac} == {1.0, 2.0, 3.0}
    by_sample = {}
    for r in rows:
        by_sample.setdefault(r["sample"], set()).add(r["plant_inertia"])
    assert all(len(v) == 1 for v in by_sample.values())  # sample k: one inertia everywhere
    assert design.rows(5, 9) == rows[5:9]
    again = SweepDesign(check_spec(_spec(
        controllers=["lqr"], parameters={"plant_inertia": "uniform:0.3:0.7", "tf": "uniform:1:2"},
        samples=4, seed=7))).rows()
    assert [r["plant_inertia"] for r in again] == [r["plant_inertia"] for r in lqr[:4]]


def test_a_single_value_list_is_a_fixed_value():
    checked = check_spec(_spec(parameters={"tf": "values:2"}))
    assert checked.axis("tf").value == 2.0 and not checked.random
    assert SweepDesign(checked).total == 1
    assert math.isclose(SweepDesign(checked).rows()[0]["tf"], 2.0)


@pytest.mark.parametrize("path", sorted(
    (pathlib.Path(__file__).resolve().parent.parent / "experiments" / "sweeps").glob("*.yaml")),
    ids=lambda p: p.name)
def test_the_example_specs_check(path):
    checked = check_spec(load_spec(path))
    assert SweepDesign(checked).total > 0


def test_a_controller_without_a_batched_law_needs_the_simulate_engine(monkeypatch):
    from decoupled import controllers

    class Plain(controllers.ControllerSpec):
        name = "plain"

    monkeypatch.setitem(controllers.REGISTRY, "plain", Plain())
    with pytest.raises(InputError, match="controllers: the plain controller has no batched law"):
        check_spec(_spec(controllers=["plain"], engine="batched"))
    assert check_spec(_spec(controllers=["plain"], engine="simulate")).controllers == ("plain",)
    monkeypatch.setattr(c_build, "compiler_available", lambda: False)
    # Engine auto: that controller through simulate(), the others as they would run.
    checked = check_spec(_spec(controllers=["plain", "lqr"], samples=200,
                               parameters={"plant_inertia": "uniform:0.3:0.7"}))
    assert checked.engines == (("plain", "simulate"), ("lqr", "batched"))
    monkeypatch.setattr(c_build, "compiler_available", lambda: True)
    assert check_spec(_spec(controllers=["plain", "lqr"])).engines == (
        ("plain", "simulate"), ("lqr", "simulate"))   # 1 run of lqr: simulate() where native


@pytest.mark.parametrize("native", [True, False])
@pytest.mark.parametrize("options, given, expected", [
    ({"steps": 1024}, (), "batched"),
    ({"tolerance": 1e-3}, (), "batched"),
    ({"max_steps": 1 << 15}, (), "batched"),
    ({}, ("max_steps",), "batched"),   # given at its default value
    ({"max_wall_time": 12.5}, (), "simulate"),
    ({}, ("max_wall_time",), "simulate"),
    ({"engine": "batched"}, (), "batched"),
    ({"engine": "simulate"}, (), "simulate"),
])
def test_engine_auto_follows_the_options_given(monkeypatch, native, options, given, expected):
    monkeypatch.setattr(c_build, "compiler_available", lambda: native)
    checked = check_spec(_spec(controllers=["lqr", "twisting"], **options), given=given)
    assert checked.spec.engine == expected
    assert checked.engines == (("lqr", expected), ("twisting", expected))
    assert f"engine: {expected}" in checked.to_yaml() and "engines" not in checked.describe()


@pytest.mark.parametrize("samples, lqr, twisting", [
    (BATCHED_FROM["lqr"] - 1, "simulate", "simulate"),
    (BATCHED_FROM["lqr"], "batched", "simulate"),
    (BATCHED_FROM["twisting"], "batched", "batched"),
])
def test_engine_auto_batches_a_controller_from_its_number_of_runs_up(samples, lqr, twisting):
    if not c_build.compiler_available():
        pytest.skip("no C compiler: engine auto is batched")
    spec = _spec(controllers=["lqr", "twisting"], samples=samples,
                 parameters={"plant_inertia": "uniform:0.3:0.7"})
    checked = check_spec(spec)
    assert checked.spec.engine == "auto"
    assert checked.engines == (("lqr", lqr), ("twisting", twisting))
    assert checked.describe()["engines"] == {"lqr": lqr, "twisting": twisting}
    text = checked.to_yaml()
    assert "engine: auto" in text and "\nsteps:" not in text and "max_wall_time" not in text
    assert check_spec(load_spec_text(text)).describe() == checked.describe()


def test_engine_auto_is_batched_without_the_native_engine(monkeypatch):
    monkeypatch.setattr(c_build, "compiler_available", lambda: False)
    checked = check_spec(_spec(controllers=["lqr", "pid"]))
    assert checked.engines == (("lqr", "batched"), ("pid", "batched"))


def test_the_arm_loop_keeps_engine_auto_out_of_its_spec():
    checked = check_spec(_spec(loop="arm"))
    assert checked.spec.engine == "auto" and "engine" not in checked.describe()


def test_a_controller_no_random_parameter_applies_to_runs_each_point_once():
    checked = check_spec(_spec(controllers=["lqr", "mrac"], samples=5,
                               parameters={"gamma": "uniform:10:30",
                                           "plant_inertia": "grid:0.3:0.5:2"}))
    design = SweepDesign(checked)
    assert design.controller_ranges() == [("lqr", 0, 2), ("mrac", 2, 12)]
    rows = design.rows()
    assert [(r["controller"], r["point"], r["sample"]) for r in rows[:3]] == [
        ("lqr", 0, 0), ("lqr", 1, 0), ("mrac", 0, 0)]
    assert len({r["gamma"] for r in rows if r["controller"] == "mrac"}) == 5


@pytest.mark.parametrize("line, engine", [("", "auto"), ("tolerance: 2.0e-4\n", "batched"),
                                          ("max_wall_time: 30.0\n", "simulate")])
def test_a_spec_file_names_options_as_the_flags_do(tmp_path, line, engine):
    from decoupled.commands.sweep import spec_from_args
    from decoupled.sweep.spec import options_in

    path = tmp_path / "s.yaml"
    path.write_text("controllers: [lqr]\n" + line)
    assert options_in(path) == frozenset(k for k in ("tolerance", "max_wall_time") if k in line)
    parser = argparse.ArgumentParser()
    subparsers = parser.add_subparsers()
    from decoupled.commands import sweep
    sweep.add_parser(subparsers)
    args = parser.parse_args(["sweep", str(path), "--out", str(tmp_path / "o")])
    spec, labels, given = spec_from_args(args)
    assert check_spec(spec, labels, given).spec.engine == engine
