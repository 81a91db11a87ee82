"""decoupled.systems.metrics: ISE (19), Joule (20) and MT on a context and in time."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Sine

from decoupled.errors import InputError
from decoupled.systems.metrics import TrackingMetrics, peak_magnitude

SCALES = [dict(), dict(error_scale=1e-4, torque_scale=3.14),
          dict(error_scale=2.0, torque_scale=452.0)]


def test_ports_and_feedthrough():
    m = TrackingMetrics()
    assert [m.get_input_port(i).get_name() for i in range(2)] == ["tracking_error", "control"]
    assert m.tracking_error_port.size() == 1 and m.control_port.size() == 1
    assert [m.get_output_port(i).get_name() for i in range(2)] == ["ise", "joule"]
    err, ctl = m.tracking_error_port.get_index(), m.control_port.get_index()
    ise, joule = m.ise_port.get_index(), m.joule_port.get_index()
    # The integrals are states: no direct feedthrough (no false algebraic loops).
    for i in (err, ctl):
        assert not m.HasDirectFeedthrough(i, ise)
        assert not m.HasDirectFeedthrough(i, joule)
    assert m.num_continuous_states() == 2
    assert m.num_discrete_state_groups() == 0


@pytest.mark.parametrize("scales", SCALES)
@pytest.mark.parametrize("e, tau", [(0.0, 0.0), (1e-3, 3.2), (-0.2, -450.0)])
def test_integrands_are_e2_and_tau2(scales, e, tau):
    m = TrackingMetrics(**scales)
    es, ts = scales.get("error_scale", 1.0), scales.get("torque_scale", 1.0)
    context = m.CreateDefaultContext()
    m.tracking_error_port.FixValue(context, [e])
    m.control_port.FixValue(context, [tau])
    rates = m.EvalTimeDerivatives(context).CopyToVector()
    # The states are ∫(e/es)² and ∫(τ/ts)²; the outputs es²·x0 and ts²·x1 grow at e², τ².
    assert es**2 * rates[0] == pytest.approx(e * e, rel=1e-14, abs=0)
    assert ts**2 * rates[1] == pytest.approx(tau * tau, rel=1e-14, abs=0)
    if not scales:
        np.testing.assert_allclose(rates, [e * e, tau * tau], rtol=1e-15)


@pytest.mark.parametrize("scales", SCALES)
def test_outputs_from_state(scales):
    m = TrackingMetrics(**scales)
    es, ts = scales.get("error_scale", 1.0), scales.get("torque_scale", 1.0)
    context = m.CreateDefaultContext()
    m.tracking_error_port.FixValue(context, [0.0])
    m.control_port.FixValue(context, [0.0])
    assert m.ise_port.Eval(context)[0] == 0.0 and m.joule_port.Eval(context)[0] == 0.0
    context.SetContinuousState([0.7, 1.9])
    assert m.ise_port.Eval(context)[0] == pytest.approx(es**2 * 0.7, rel=1e-15)
    assert m.joule_port.Eval(context)[0] == pytest.approx(ts**2 * 1.9, rel=1e-15)


def test_max_torque_before_any_step_is_zero():
    m = TrackingMetrics()
    context = m.CreateDefaultContext()
    assert m.max_torque(context) == 0.0


@pytest.mark.parametrize("k", [3, 40, 77])
@pytest.mark.parametrize("h", [1e-3, 1e-2])
def test_peak_magnitude_refines_a_smooth_peak(k, h):
    # A sin wave sampled every h with its peak between samples: the raw maximum is
    # second-order low, the parabola third-order close.
    A, w = 2.5, 7.0
    t = np.arange(0.0, 1.0, h) + 0.37 * h
    peak = peak_magnitude(t, A * np.sin(w * t + 0.3 + 0.01 * k))
    raw = np.max(np.abs(A * np.sin(w * t + 0.3 + 0.01 * k)))
    assert abs(peak - A) <= (w * h) ** 3 * A
    assert abs(peak - A) <= abs(raw - A) + 1e-15


def test_peak_magnitude_is_not_interpolated_across_a_break():
    # A kink at t = 0.5 (|τ| peaks there): interpolating across it would overshoot.
    t = np.linspace(0.0, 1.0, 101)
    y = 1.0 - np.abs(t - 0.5)
    assert peak_magnitude(t, y, breaks=[0.5]) == pytest.approx(1.0, abs=1e-15)
    # With the break one sample later the middle sample is not at it: still no overshoot,
    # because the break lies inside the bracket.
    assert peak_magnitude(t, y, breaks=[0.51]) == pytest.approx(1.0, abs=1e-15)


def test_peak_magnitude_takes_the_magnitude_and_handles_few_samples():
    assert peak_magnitude([], []) == 0.0
    assert peak_magnitude([0.0, 1.0], [-3.0, 2.0]) == 3.0
    t = np.linspace(0, 1, 11)
    assert peak_magnitude(t, -np.sin(np.pi * t)) == pytest.approx(1.0, rel=1e-3)


def run_metrics(error_source, control_source, t_end, max_step=1e-3, **scales):
    builder = DiagramBuilder()
    m = builder.AddSystem(TrackingMetrics(**scales))
    e = builder.AddSystem(error_source)
    u = builder.AddSystem(control_source)
    builder.Connect(e.get_output_port(0), m.tracking_error_port)
    builder.Connect(u.get_output_port(0), m.control_port)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_maximum_step_size(max_step)
    simulator.AdvanceTo(t_end)
    ctx = m.GetMyContextFromRoot(simulator.get_context())
    return (m.ise_port.Eval(ctx)[0], m.joule_port.Eval(ctx)[0], m.max_torque(ctx))


def test_constant_signals():
    ise, joule, mt = run_metrics(ConstantVectorSource([0.2]), ConstantVectorSource([-3.0]), 2.0)
    assert ise == pytest.approx(0.2**2 * 2.0, rel=1e-12)
    assert joule == pytest.approx(9.0 * 2.0, rel=1e-12)
    assert mt == 3.0


@pytest.mark.parametrize("scales", SCALES)
def test_sinusoids(scales):
    # e = B cos ωt, τ = A sin ωt on [0, T]: closed-form integrals, peak A at ωt = π/2.
    A, B, w, T = 450.0, 1e-3, 5.0, 2.0
    ise, joule, mt = run_metrics(Sine([B], [w], [math.pi / 2]), Sine([A], [w], [0.0]), T,
                                 **scales)
    assert ise == pytest.approx(B**2 * (T / 2 + math.sin(2 * w * T) / (4 * w)), rel=1e-6)
    assert joule == pytest.approx(A**2 * (T / 2 - math.sin(2 * w * T) / (4 * w)), rel=1e-6)
    # The peak is sampled at step boundaries (≤ 1 ms apart) and refined: within (ωh)³.
    assert abs(mt - A) <= A * (w * 1e-3) ** 3


@pytest.mark.parametrize("kwargs, match", [
    (dict(error_scale=0.0), "metrics error_scale must be positive"),
    (dict(error_scale=-1.0), "metrics error_scale must be positive"),
    (dict(torque_scale=math.nan), "metrics torque_scale must be positive"),
    (dict(torque_scale=math.inf), "metrics torque_scale must be positive"),
])
def test_rejects_scales(kwargs, match):
    with pytest.raises(InputError, match=match):
        TrackingMetrics(**kwargs)
