"""simulate(): the step budget, the configurations and the fileio checks it relies on."""

import dataclasses
import math

import pytest
from pydrake.systems.analysis import SimulatorConfig

from decoupled.errors import InputError, SimulationError
from decoupled.fileio import atomic_path, check_output_path, make_folder
from decoupled.scenarios import arm
from decoupled.simulation import (
    default_simulator_config,
    fixed_step_config,
    integrator_description,
    simulate,
)
from decoupled.systems.friction import StribeckParameters, friction_from_scale


def test_step_budget_stops_a_run_and_says_so():
    # The run needs about 1100 steps: not hopeless at 800, so it goes on to the budget.
    config = SimulatorConfig(integration_scheme="runge_kutta5", accuracy=3e-7,
                             max_step_size=1e-2, use_error_control=True)
    with pytest.raises(SimulationError, match=r"gave up after (\d+) integrator steps "
                       r"\(budget 800, --max-steps\) at t = ") as failure:
        simulate(controller=arm("2r").lqr, plant_inertia=0.4, max_steps=800, config=config)
    # Checked between chunks sized to a quarter of what is left: a small overshoot only.
    steps = int(failure.value.args[0].split("after ")[1].split()[0])
    assert 800 < steps <= 1000


@pytest.mark.parametrize("engine", ["compiled", "diagram", "native"])
def test_a_diverging_loop_stops_at_its_bound_with_the_reason(engine):
    from decoupled.compiled.c_build import compiler_available

    if engine == "native" and not compiler_available():
        pytest.skip("no C compiler (cc or $CC) for the native engine")
    import time

    from decoupled.controllers.pid import PidParameters

    # A PID designed for 0.4 kg·m² on a 40 kg·m² joint is unstable (Routh: kd kp < I ki):
    # by t = 0.35 s the joint spins at 1.7e3 rad/s. Unbounded, the next chunk (to 1 s)
    # ran for more than ten minutes at ever smaller steps.
    start = time.perf_counter()
    with pytest.raises(SimulationError, match=r"pid simulation diverged at t = 0\.3495\d* s: "
                       r"speed error -1\.74e\+03 rad/s, beyond 100 times its reference's "
                       r"peak speed \(314 rad/s\)"):
        simulate(controller=PidParameters(1592.0), plant_inertia=40.0, design_inertia=0.4,
                 engine=engine)
    assert time.perf_counter() - start < 10


def test_the_divergence_bound_follows_the_reference():
    from decoupled.stepping import DivergenceBound
    from decoupled.trajectory import BangBangProfile

    bound = DivergenceBound(BangBangProfile(0.0, 2.0, 0.5), lambda context: context)
    assert bound.position == pytest.approx([200.0]) and bound.speed == pytest.approx([800.0])
    assert bound((199.0, -799.0)) is None
    assert "tracking error 201 rad, beyond 100 times its reference's travel" in bound((201, 0))
    tiny = DivergenceBound([BangBangProfile(0.0, 1e-6, 1.0)] * 2, lambda context: context)
    assert tiny.position == pytest.approx([100.0, 100.0])  # at least 1 rad
    assert tiny(([0.0, 0.0], [0.0, -101.0])).startswith("speed error of actuator 2 -101 rad/s")


def test_a_hopeless_run_stops_at_once_saying_what_it_would_need():
    import time

    from decoupled.trajectory import BangBangProfile

    start = time.perf_counter()
    # At once: 1e6 s needs at least 1e8 steps of the largest step.
    with pytest.raises(SimulationError, match=r"lqr simulation of 1e\+06 s needs at least "
                       r"1e\+08 steps of at most 0\.01 s, .*--max-steps"):
        simulate(controller=arm("2r").lqr, plant_inertia=0.4,
                 profile=BangBangProfile(0.0, 1.0, 1e6))
    # After a few hundred steps: ε = 0.3 chatters at ~1e8 steps/s from the start.
    twisting = dataclasses.replace(arm("2r").twisting, epsilon=0.3)
    with pytest.raises(SimulationError, match=r"twisting simulation would need about .*e\+0[78] "
                       r"integrator steps to reach 1 s \(it took \d+ for the first"):
        simulate(controller=twisting, plant_inertia=0.4)
    assert time.perf_counter() - start < 3.0


def test_the_wall_time_budget_stops_a_slow_run():
    import time

    from decoupled.trajectory import BangBangProfile

    # ε = 0.5 over a 20 s motion: about 10⁸ steps, minutes on any engine; the step
    # budget raised so that the wall-time budget is what stops it.
    twisting = dataclasses.replace(arm("2r").twisting, epsilon=0.5)
    start = time.perf_counter()
    with pytest.raises(SimulationError, match=r"stopped after 1\.\d s of wall time \(budget "
                       r"1 s, --max-wall-time\)"):
        simulate(controller=twisting, plant_inertia=0.4, max_wall_time=1.0,
                 profile=BangBangProfile(0.0, 1.5707963267948966, 20.0), max_steps=10**9)
    assert time.perf_counter() - start < 2.0


@pytest.mark.parametrize("steps, wall, message", [
    (0, 1.0, r"--max-steps\) must be an integer >= 1"),
    (1.5, 1.0, r"--max-steps\) must be an integer >= 1"),
    (10, 0.0, r"--max-wall-time\) must be positive"),
    (10, math.nan, r"--max-wall-time\) must be positive"),
])
def test_bad_budgets(steps, wall, message):
    with pytest.raises(InputError, match=message):
        simulate(controller=arm("2r").lqr, plant_inertia=0.4, max_steps=steps,
                 max_wall_time=wall)


@pytest.mark.parametrize("budget", [20_000, 40_000])
def test_step_budget_of_a_longer_run_is_kept_closely(budget):
    twisting = arm("2r").twisting
    steep = dataclasses.replace(twisting, epsilon=0.6)   # ~1.4e5 steps to converge
    with pytest.raises(SimulationError, match=rf"\(budget {budget}, --max-steps\)") as failure:
        simulate(controller=steep, plant_inertia=0.4, max_steps=budget)
    steps = int(failure.value.args[0].split("after ")[1].split()[0])
    assert budget < steps <= 1.5 * budget


def test_fixed_step_budget_is_checked_before_the_run():
    with pytest.raises(SimulationError, match=r"of 1 s needs at least 1e\+05 steps of at most "
                       r"1e-05 s, more than the step budget of 99999"):
        simulate(controller=arm("2r").lqr, plant_inertia=0.4, max_steps=99_999,
                 config=fixed_step_config(1e-5, "explicit_euler"))


def test_budget_is_not_hit_by_a_paper_row():
    r = simulate(controller=arm("2r").lqr, plant_inertia=0.4)
    assert 0 < r.steps < 10_000


def test_default_config_and_its_description():
    config = default_simulator_config(accuracy=1e-5, max_step_size=5e-3)
    assert integrator_description(config) == {
        "scheme": "runge_kutta3", "accuracy": 1e-5, "max_step_size": 5e-3,
        "error_control": True}
    assert integrator_description(fixed_step_config(1e-4))["accuracy"] is None


@pytest.mark.parametrize("kwargs, match", [
    (dict(accuracy=0.0), "accuracy must be in"), (dict(accuracy=math.nan), "accuracy must be in"),
    (dict(max_step_size=-1.0), "maximum step must be positive"),
])
def test_default_config_rejects(kwargs, match):
    with pytest.raises(InputError, match=match):
        default_simulator_config(**kwargs)


def test_friction_from_scale():
    assert friction_from_scale(0.0) is None
    assert friction_from_scale(30.0) == StribeckParameters().scaled(30.0)
    for bad in (-1.0, math.inf, math.nan):
        with pytest.raises(InputError, match="friction scale must be finite and non-negative"):
            friction_from_scale(bad)


def test_scalar_and_vector_friction_agree():
    p = StribeckParameters().scaled(3.0)
    for v in (-12.0, -1e-3, 0.0, 2e-4, 7.5, 40.0):
        assert p.torque(v) == p.torque_at(v)
        assert p.torque([v])[0] == pytest.approx(p.torque_at(v), rel=1e-15, abs=0)


def test_output_path_checks(tmp_path):
    assert check_output_path(tmp_path / "a.png", (".png",)) == tmp_path / "a.png"
    with pytest.raises(InputError, match=r"must end in \.png"):
        check_output_path(tmp_path / "a.txt", (".png",))
    with pytest.raises(InputError, match="does not exist"):
        check_output_path(tmp_path / "missing" / "a.png")
    with pytest.raises(InputError, match="it is a folder"):
        check_output_path(tmp_path)
    (tmp_path / "f").write_text("")
    with pytest.raises(InputError, match="is not a folder"):
        check_output_path(tmp_path / "f" / "a.png")
    with pytest.raises(InputError, match=r"cannot create folder .*f/sub: Not a directory"):
        make_folder(tmp_path / "f" / "sub")


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".json" and tmp.name.startswith(".out.")
        tmp.write_text("whole")
    assert target.read_text() == "whole" and list(tmp_path.iterdir()) == [target]


def test_partial_files_are_marked_and_removed_only_when_asked(tmp_path):
    from decoupled.fileio import PARTIAL, remove_partial_files

    target = tmp_path / "figures" / "fig.png"
    target.parent.mkdir()
    with atomic_path(target) as tmp:
        assert tmp.name.startswith(f".fig{PARTIAL}") and tmp.suffix == ".png"
        tmp.write_bytes(b"half")
        remove_partial_files(tmp_path)  # what a terminated writer leaves
        assert not tmp.exists()
        tmp.write_bytes(b"whole")
    assert target.read_bytes() == b"whole"
    (tmp_path / "keep.png").write_bytes(b"x")
    remove_partial_files(tmp_path)
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["fig.png", "keep.png"]


def test_a_write_probe_left_by_a_killed_process_is_a_partial_file(tmp_path, monkeypatch):
    # Killed between creating and deleting its probe, a reproduce worker left
    # figures/.decoupled-write-test.* behind, which remove_partial_files missed.
    from decoupled import fileio

    monkeypatch.setattr(fileio.os, "unlink", lambda path: None)   # the process "dies" here
    fileio.check_writable_folder(tmp_path)
    monkeypatch.undo()
    (probe,) = tmp_path.iterdir()
    fileio.remove_partial_files(tmp_path)
    assert not probe.exists()
