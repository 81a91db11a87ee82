"""decoupled.systems.bang_bang: eq. (18) and its Drake source."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus

from decoupled.errors import InputError
from decoupled.systems.bang_bang import BangBangProfile, BangBangSource

PROFILES = [
    BangBangProfile(),                                  # the paper's: 0 → 90° in 1 s
    BangBangProfile(0.0, math.radians(60.0), 0.8),
    BangBangProfile(0.3, -1.1, 2.5),                    # a negative motion from θ0 ≠ 0
    BangBangProfile(-0.2, 0.2, 0.05),
]
IDS = ["paper", "60deg_0.8s", "negative", "short"]


def eq18(profile, t):
    """Eq. (18) as printed, with θd(tf) read as the displacement θf − θ0."""
    D, tf = profile.theta_f - profile.theta_0, profile.t_f
    if t < tf / 2:
        return profile.theta_0 + 2.0 * (t / tf) ** 2 * D
    return profile.theta_0 + (-1.0 + 4.0 * (t / tf) - 2.0 * (t / tf) ** 2) * D


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
def test_acceleration_and_switch_times(profile):
    D = profile.theta_f - profile.theta_0
    assert profile.acceleration == pytest.approx(4.0 * D / profile.t_f**2, rel=1e-15)
    assert profile.switch_times == (profile.t_f / 2, profile.t_f)


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
def test_matches_eq18_and_its_derivatives(profile):
    tf, a = profile.t_f, profile.acceleration
    for t in np.linspace(0.0, tf, 41):
        theta, omega, alpha = profile(float(t))
        assert theta == pytest.approx(eq18(profile, t), abs=1e-14)
        # θ̇d and θ̈d against central differences of eq. (18) away from the switches.
        if min(abs(t - tf / 2), t, tf - t) > 1e-3 * tf:
            d = 1e-6 * tf
            assert omega == pytest.approx((eq18(profile, t + d) - eq18(profile, t - d)) / (2 * d),
                                          rel=1e-6, abs=1e-9)
            assert alpha == (a if t < tf / 2 else -a)


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
def test_continuous_at_the_switches_with_acceleration_jumps(profile):
    tf, a, D = profile.t_f, profile.acceleration, profile.theta_f - profile.theta_0
    delta = 1e-9 * tf
    # Over δ a continuous θd moves at most |θ̇d|max·δ and θ̇d at most |a|·δ; a jump
    # of either would be many orders of magnitude larger.
    bounds = (abs(a) * tf / 2 * delta * 1.01 + 1e-15, abs(a) * delta * 1.01 + 1e-15)
    for ts in (tf / 2, tf):
        left, at, right = profile(ts - delta), profile(ts), profile(ts + delta)
        for k in (0, 1):  # θd and θ̇d continuous
            assert abs(left[k] - at[k]) <= bounds[k]
            assert abs(right[k] - at[k]) <= bounds[k]
    # The values at tf/2: half the displacement at the peak velocity a·tf/2.
    theta, omega, _ = profile(tf / 2)
    assert theta == pytest.approx(profile.theta_0 + D / 2, abs=1e-14)
    assert omega == pytest.approx(a * tf / 2, rel=1e-14)
    # θ̈d: +a before tf/2, −a from tf/2 to tf (inclusive), 0 after.
    assert profile(tf / 2 - 1e-9 * tf)[2] == a
    assert profile(tf / 2)[2] == -a
    assert profile(tf)[2] == -a
    assert profile(tf * (1 + 1e-9))[2] == 0.0


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
def test_end_values_and_rest_outside(profile):
    assert profile(profile.t_f)[:2] == pytest.approx((profile.theta_f, 0.0), abs=1e-14)
    assert profile(0.0)[:2] == (profile.theta_0, 0.0)
    assert profile(-0.5) == (profile.theta_0, 0.0, 0.0)
    assert profile(3.0 * profile.t_f) == (profile.theta_f, 0.0, 0.0)


def test_peak_acceleration_is_the_minimum_for_rest_to_rest():
    # Any rest-to-rest motion of D in tf needs max|θ̈| ≥ 4D/tf²; the profile attains it.
    p = BangBangProfile(0.0, 2.0, 0.5)
    samples = p.sample(np.linspace(0.0, 0.5, 101))
    assert np.max(np.abs(samples[2])) == pytest.approx(4 * 2.0 / 0.5**2)


def test_sample_shape_and_values():
    p = BangBangProfile()
    times = [0.1, 0.5, 0.9]
    out = p.sample(times)
    assert out.shape == (3, 3)
    for k, t in enumerate(times):
        assert tuple(out[:, k]) == p(t)


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
def test_piecewise_polynomial_is_eq18(profile):
    pp = profile.as_piecewise_polynomial()
    assert pp.start_time() == 0.0 and pp.end_time() == profile.t_f
    velocity, acceleration = pp.derivative(1), pp.derivative(2)
    for t in np.linspace(0.0, profile.t_f, 23):
        theta, omega, alpha = profile(float(t))
        assert pp.value(t)[0, 0] == pytest.approx(theta, abs=1e-13)
        assert velocity.value(t)[0, 0] == pytest.approx(omega, abs=1e-12)
        assert acceleration.value(t)[0, 0] == pytest.approx(alpha, rel=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(t_f=0.0), "duration t_f must be positive"),
    (dict(t_f=-1.0), "duration t_f must be positive"),
    (dict(t_f=math.inf), "t_f must be finite"),
    (dict(t_f=math.nan), "t_f must be finite"),
    (dict(theta_f=math.nan), "theta_f must be finite"),
    (dict(theta_0=-math.inf), "theta_0 must be finite"),
])
def test_profile_rejects(kwargs, match):
    with pytest.raises(InputError, match=match):
        BangBangProfile(**kwargs)


# ------------------------------------------------------------------ the source ---

def test_source_ports():
    source = BangBangSource(BangBangProfile())
    assert source.num_input_ports() == 0
    assert source.GetOutputPort("desired_state").size() == 2
    assert source.GetOutputPort("desired_acceleration").size() == 1
    assert source.desired_state_port.get_name() == "desired_state"
    assert source.desired_acceleration_port.get_name() == "desired_acceleration"
    assert source.num_continuous_states() == 0


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
def test_source_equals_profile_everywhere(profile):
    source = BangBangSource(profile)
    context = source.CreateDefaultContext()
    tf = profile.t_f
    times = list(np.linspace(-0.3 * tf, 1.7 * tf, 97)) + [0.0, tf / 2, tf,
                                                             tf / 2 - 1e-9, tf / 2 + 1e-9]
    for t in times:
        context.SetTime(float(t))
        theta, omega, alpha = profile(float(t))
        state = source.desired_state_port.Eval(context)
        acc = source.desired_acceleration_port.Eval(context)
        assert state[0] == pytest.approx(theta, abs=1e-12), t
        assert state[1] == pytest.approx(omega, abs=1e-12), t
        assert acc[0] == pytest.approx(alpha, abs=1e-12), t


def test_simulator_steps_land_on_the_switches():
    profile = BangBangProfile(0.0, 1.0, 0.7)
    builder = DiagramBuilder()
    builder.AddSystem(BangBangSource(profile))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    times = []

    def monitor(context):
        times.append(context.get_time())
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    simulator.AdvanceTo(1.6)
    # Without continuous state the simulator goes event to event: k·tf/2.
    assert times[:3] == [0.0, 0.35, 0.7]          # tf/2 and tf exactly
    assert times[3:] == pytest.approx([1.05, 1.4, 1.6], abs=1e-15)


@pytest.mark.parametrize("theta_0, theta_f, t_f", [(0.0, 1.5708, 1.0), (0.3, -1.2, 0.7),
                                                  (1.0, 1.0, 2.0)])
def test_sample_is_the_pointwise_profile_bit_for_bit(theta_0, theta_f, t_f):
    from decoupled.trajectory import BangBangProfile as Profile

    profile = Profile(theta_0, theta_f, t_f)
    t = np.concatenate([np.linspace(-0.5, 1.5 * t_f, 2001), [0.0, t_f / 2, t_f]])
    expected = np.array([profile(float(x)) for x in t]).T
    np.testing.assert_array_equal(profile.sample(t), expected)
