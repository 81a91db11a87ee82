"""The batched one-joint loop: each system on a context against its one-joint
counterpart, then whole batches against simulate() and against each other."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from decoupled import controllers
from decoupled.controllers import CONTROLLERS
from decoupled.controllers.batched import batched_controller_system
from decoupled.errors import InputError
from decoupled.scenarios import arm
from decoupled.simulation import default_simulator_config, simulate
from decoupled.sweep.batch.engine import JointRun, check_steps, simulate_batch
from decoupled.sweep.batch.loop import BatchedJointLoop
from decoupled.sweep.batch.plant import BatchedStribeck
from decoupled.sweep.batch.reference import BangBangBatch
from decoupled.sweep.joint import run_batched
from decoupled.systems.friction import StribeckParameters
from decoupled.trajectory import BangBangProfile

PAPER = arm("2r")


def test_reference_matches_eq_18_for_every_run_in_normalised_time():
    theta_0, theta_f, t_f = np.array([0.0, 0.2]), np.array([1.5, -0.4]), np.array([1.0, 0.5])
    reference = BangBangBatch(theta_0, theta_f, t_f)
    for tau in (0.0, 0.2, 0.5, 0.7, 1.0):
        segment = 0 if tau < 0.5 else 1
        theta_d, speed_d = reference.desired(tau, segment)
        acc = reference.acceleration(segment)
        for i in range(2):
            profile = BangBangProfile(theta_0[i], theta_f[i], t_f[i])
            expected = profile(tau * t_f[i])
            assert theta_d[i] == pytest.approx(expected[0], abs=1e-14)
            assert speed_d[i] == pytest.approx(expected[1], abs=1e-13)
            assert acc[i] == pytest.approx(expected[2], rel=1e-14)


def _loop(name, inertias, friction=None, t_f=(1.0, 0.5)):
    n = len(inertias)
    law = controllers.spec(name).batched([PAPER.controller(name)] * n, [0.4] * n)
    return BatchedJointLoop(law, plant_inertias=inertias, theta_0=0.0, theta_f=np.pi / 2,
                            t_f=np.array(t_f), friction=BatchedStribeck.of([friction] * n))


def test_the_loop_switches_segment_after_the_step_that_ends_at_tf_over_2():
    # The step ending at τ = 1/2 integrates the acceleration phase; the next
    # the deceleration (one-sided values, exactly).
    loop = _loop("lqr", [0.4, 0.4])
    simulator = Simulator(loop)
    simulator.AdvanceTo(0.5)
    assert loop.segment(simulator.get_context()) == 0
    simulator.AdvanceTo(0.75)
    assert loop.segment(simulator.get_context()) == 1


def test_loop_derivatives_are_the_joint_loop_in_normalised_time():
    friction = StribeckParameters()
    loop = _loop("mrac", [0.4, 2.0], friction)
    context = loop.CreateDefaultContext()
    tau = 0.25
    context.SetTime(tau)
    x = context.get_continuous_state_vector().CopyToVector()
    x[:4] = [0.1, 0.2, 0.5, -3.0]   # θ, θ̇ of both runs
    x[4:6] = [1.1, 0.9]             # MRAC's Î/Î(0)
    context.SetContinuousState(x)
    derivatives = loop.EvalTimeDerivatives(context).CopyToVector()
    for i, (inertia, t_f) in enumerate(zip([0.4, 2.0], [1.0, 0.5], strict=True)):
        theta_d, speed_d, acc = BangBangProfile(t_f=t_f)(tau * t_f)
        e, e_dot = x[i] - theta_d, x[2 + i] - speed_d
        lam, gamma = PAPER.mrac.lam, PAPER.mrac.gamma
        v = acc - 2 * lam * e_dot - lam * lam * e
        u = 0.4 * x[4 + i] * v
        assert derivatives[i] == pytest.approx(t_f * x[2 + i])
        assert derivatives[2 + i] == pytest.approx(
            t_f * (u - friction.torque(x[2 + i])) / inertia, rel=1e-12)
        assert derivatives[4 + i] == pytest.approx(t_f * -gamma * v * (e_dot + lam * e) / 0.4,
                                                   rel=1e-12)
        assert derivatives[6 + i] == pytest.approx(t_f * e * e, rel=1e-12)
        assert derivatives[8 + i] == pytest.approx(t_f * u * u, rel=1e-12)
    assert loop.control_port.Eval(context)[0] == pytest.approx(
        0.4 * x[4] * (4 * np.pi / 2 - 2 * PAPER.mrac.lam * (x[2] - 2 * np.pi * 0.25)
                      - PAPER.mrac.lam**2 * (x[0] - np.pi / 4 * 0.25)), rel=1e-12)


def _one_joint_control(parameters, design_inertia, x, xd, acc, state=None):
    system = controllers.build_controller(parameters, design_inertia)
    context = system.CreateDefaultContext()
    system.GetInputPort("estimated_state").FixValue(context, x)
    system.GetInputPort("desired_state").FixValue(context, xd)
    if system.HasInputPort("desired_acceleration"):
        system.GetInputPort("desired_acceleration").FixValue(context, [acc])
    if state is not None:
        context.SetContinuousState(state)
    return system.GetOutputPort("control").Eval(context)[0], system, context


@pytest.mark.parametrize("name", CONTROLLERS)
def test_each_batched_law_is_its_controller_entry_by_entry(name):
    rng = np.random.default_rng(3)
    n = 4
    s = controllers.spec(name)
    base = PAPER.controller(name)
    field = next(f.name for f in dataclasses.fields(base)
                 if isinstance(getattr(base, f.name), float))
    parameters = [dataclasses.replace(base, **{field: getattr(base, field) * k})
                  for k in (1.0, 1.1, 0.9, 1.2)]
    inertias = np.array([0.4, 0.5, 0.3, 1.0])
    law = s.batched(parameters, inertias)
    system = batched_controller_system(law)
    context = system.CreateDefaultContext()
    x, xd, acc = rng.normal(size=2 * n) * 0.1, rng.normal(size=2 * n) * 0.1, rng.normal(size=n)
    system.GetInputPort("estimated_state").FixValue(context, x)
    system.GetInputPort("desired_state").FixValue(context, xd)
    if system.HasInputPort("desired_acceleration"):
        system.GetInputPort("desired_acceleration").FixValue(context, acc)
    z = context.get_continuous_state_vector().CopyToVector()
    if z.size:
        z = 1.0 + 0.1 * rng.normal(size=z.size)  # MRAC Î/Î(0); lead and PID states
        context.SetContinuousState(z)
    u = system.GetOutputPort("control").Eval(context)
    rates = system.EvalTimeDerivatives(context).CopyToVector() if z.size else None
    for i in range(n):
        state = [z[i]] if z.size else None
        expected, one_system, one = _one_joint_control(
            parameters[i], inertias[i], x[[i, n + i]], xd[[i, n + i]], acc[i], state)
        assert u[i] == pytest.approx(expected, rel=1e-12, abs=1e-12), i
        if rates is not None:
            rate = one_system.EvalTimeDerivatives(one).CopyToVector()[0]
            assert rates[i] == pytest.approx(rate, rel=1e-12, abs=1e-12), i


def test_a_controller_without_a_batched_law_is_an_input_error():
    class Plain(controllers.ControllerSpec):
        name = "plain"

    with pytest.raises(InputError, match="plain controller has no batched law"):
        Plain().batched([object()], [1.0])


@pytest.mark.parametrize("steps", [0, 2, 3, 1000, 1.5, True])
def test_steps_must_be_a_power_of_two(steps):
    with pytest.raises(InputError, match="power of two"):
        check_steps(steps)


def _runs(name, inertias, friction=PAPER.friction, **profile):
    return [JointRun(PAPER.controller(name), i, 0.4, BangBangProfile(**profile), friction)
            for i in inertias]


def _relative(a, b):
    return abs(a - b) / abs(b)


# Every controller, refined per run, agrees with simulate() (error-controlled
# RK3, accuracy 1e-7: simulate's own error, up to 5e-4 at its per-controller
# defaults, must not use up the tolerance) within 1e-3 on the paper's joint
# with friction, at plant inertias around the design; measured worst
# differences are in the README.
@pytest.mark.parametrize("name", CONTROLLERS)
def test_refined_batches_agree_with_simulate(name):
    inertias = [0.35, 0.55] if name in ("lqr", "mrac") else [0.55]
    runs = _runs(name, inertias)
    from decoupled.sweep.joint import FIRST_STEPS

    results = run_batched(runs, first_steps=FIRST_STEPS[name], tolerance=2e-4,
                          max_steps=1 << 16)
    for run, result in zip(runs, results, strict=True):
        assert result["status"] == "ok"
        reference = simulate(controller=run.controller, plant_inertia=run.plant_inertia,
                             design_inertia=0.4, friction=run.friction,
                             config=default_simulator_config(accuracy=1e-7))
        for metric in ("ise", "joule", "max_torque"):
            assert _relative(result[metric], getattr(reference, metric)) < 1e-3, metric


def test_a_batch_with_another_duration_lands_on_its_own_switches():
    # tf = 0.5 s and 2 s in one batch: each as simulate() alone.
    runs = _runs("lqr", [0.4, 0.4])
    runs = [dataclasses.replace(runs[0], profile=BangBangProfile(t_f=0.5)),
            dataclasses.replace(runs[1], profile=BangBangProfile(theta_f=1.0, t_f=2.0))]
    results = run_batched(runs, first_steps=2048, tolerance=2e-4, max_steps=1 << 15)
    for run, result in zip(runs, results, strict=True):
        reference = simulate(controller=run.controller, plant_inertia=0.4, profile=run.profile,
                             friction=run.friction)
        assert _relative(result["joule"], reference.joule) < 1e-3
        assert _relative(result["max_torque"], reference.max_torque) < 1e-3


def test_results_do_not_depend_on_the_batch():
    runs = _runs("mrac", [0.3, 0.45, 0.7])
    together = run_batched(runs, first_steps=1024, tolerance=2e-4, max_steps=1 << 14)
    alone = [run_batched(runs[:1], first_steps=1024, tolerance=2e-4, max_steps=1 << 14)[0]]
    reversed_ = run_batched(runs[::-1], first_steps=1024, tolerance=2e-4,
                            max_steps=1 << 14)[::-1]
    for a, b, c in zip(together, alone + together[1:], reversed_, strict=True):
        for metric in ("ise", "joule", "max_torque", "final_error"):
            assert a[metric] == pytest.approx(b[metric], rel=1e-9, abs=0)
            assert a[metric] == pytest.approx(c[metric], rel=1e-9, abs=0)
        assert a["steps"] == b["steps"] == c["steps"]


def test_a_diverging_run_is_marked_and_does_not_touch_the_others():
    # PID designed for 0.4 kg·m² on a plant of 6 kg·m²: I > 9 I_design
    # breaks the Routh condition kd kp > I ki, a real (not numerical) instability.
    runs = _runs("pid", [0.4, 6.0, 0.5], friction=None)
    together = run_batched(runs, first_steps=1024, tolerance=1e-2, max_steps=1 << 13)
    assert [r["status"] for r in together] == ["ok", "diverged", "ok"]
    assert "diverged" in together[1]["reason"]
    alone = run_batched([runs[0]], first_steps=1024, tolerance=1e-2, max_steps=1 << 13)[0]
    assert together[0]["ise"] == pytest.approx(alone["ise"], rel=1e-9, abs=0)
    assert together[0]["steps"] == alone["steps"]


def test_a_run_that_does_not_settle_within_the_budget_is_unconverged():
    result = run_batched(_runs("twisting", [0.3]), first_steps=2048, tolerance=2e-4,
                         max_steps=4096)[0]
    assert result["status"] == "unconverged"
    assert "raise max_steps" in result["reason"]
    assert math.isfinite(result["ise"]) and result["step_error"] > 2e-4


def test_simulate_batch_reports_its_steps_and_time():
    result = simulate_batch(_runs("lqr", [0.4]), steps=512)
    assert result.steps == 512 and result.wall_time > 0


def test_a_run_beyond_the_divergence_bound_is_diverged_as_in_simulate():
    from decoupled.controllers.pid import PidParameters
    from decoupled.errors import SimulationError

    # PID designed for 0.4 kg·m²: unstable on the 40 kg·m² joint, fine on 0.4 and 0.6.
    runs = [JointRun(PidParameters(1592.0), inertia, 0.4) for inertia in (40.0, 0.4, 0.6)]
    result = simulate_batch(runs, steps=4096)
    assert result.diverged.tolist() == [True, False, False]
    assert result.excursion[0] > 1 and np.all(result.excursion[1:] < 1e-3)
    assert "times its bound (100 times the reference's travel or peak speed)" \
        in result.reason(0)
    with pytest.raises(SimulationError, match="diverged"):
        simulate(controller=runs[0].controller, plant_inertia=40.0, design_inertia=0.4)
