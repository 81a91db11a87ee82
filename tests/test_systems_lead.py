"""decoupled.systems.lead: eq. (22), the two design rules and the margins."""

import cmath
import math

import numpy as np
import pytest
from pydrake.systems.primitives import Linearize
from scipy.optimize import brentq, minimize_scalar

from decoupled.controllers import LeadParameters
from decoupled.errors import InputError
from decoupled.systems.lead import (
    LeadController,
    LeadDesign,
    design_lead_paper,
    design_lead_textbook,
    lead_compensator,
    loop_margins,
)

PHASES = [6.0, 20.0, 45.0, 70.0, 80.0]


def transfer(A, B, C, D, s):
    """C (s I − A)⁻¹ B + D, scalar."""
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    return complex((C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D)[0, 0])


def hand_gc(kc, T, alpha, omega):
    s = 1j * omega
    return kc * (T * s + 1) / (alpha * T * s + 1)


def real_crossover(design, inertia):
    """|Gc(jω)/(I (jω)²)| = 1 by bisection, and the phase margin there (deg)."""
    system = lead_compensator(design)

    def loop(w):
        return (transfer(system.A(), system.B(), system.C(), system.D(), 1j * w)
                / (inertia * (1j * w) ** 2))

    w = brentq(lambda w: abs(loop(w)) - 1.0, 1e-3, 1e7, xtol=1e-12, rtol=1e-14)
    return w, 180.0 + math.degrees(cmath.phase(loop(w)))


@pytest.mark.parametrize("phi", PHASES)
def test_paper_rule_coefficients(phi):
    d = design_lead_paper(phi, 89.44, 2.0e4)
    s = math.sin(math.radians(phi))
    alpha = (1 - s) / (1 + s)
    assert d.alpha == pytest.approx(alpha, rel=1e-15)
    assert d.time_constant == pytest.approx(1 / (89.44 * math.sqrt(alpha)), rel=1e-15)
    assert d.kc == pytest.approx(math.sqrt(alpha) * 2.0e4, rel=1e-15)
    assert d.rule == "paper"


def test_paper_70_degree_numbers():
    d = design_lead_paper()  # φm = 70°, ωc = 89.44 rad/s, K0 = 2×10⁴ N·m/rad
    assert d.alpha == pytest.approx(0.0310912, rel=1e-5)
    assert d.time_constant == pytest.approx(0.0634088, rel=1e-5)
    assert d.kc == pytest.approx(3526.54, rel=1e-5)


@pytest.mark.parametrize("phi", PHASES)
@pytest.mark.parametrize("crossover, gain", [(89.44, 2.0e4), (30.0, 5.0e2)])
def test_state_space_frequency_response_is_eq22(phi, crossover, gain):
    d = design_lead_paper(phi, crossover, gain)
    system = lead_compensator(d)
    assert system.num_continuous_states() == 1
    for omega in np.logspace(-2, 5, 29):
        expected = hand_gc(d.kc, d.time_constant, d.alpha, omega)
        got = transfer(system.A(), system.B(), system.C(), system.D(), 1j * omega)
        assert abs(got - expected) <= 1e-12 * abs(expected)
        assert abs(d.frequency_response(omega) - expected) <= 1e-13 * abs(expected)
    # DC gain Kc, high-frequency gain Kc/α.
    assert system.D()[0, 0] == pytest.approx(d.kc / d.alpha, rel=1e-14)
    assert transfer(system.A(), system.B(), system.C(), system.D(), 0.0) == pytest.approx(d.kc,
                                                                                            rel=1e-13)


@pytest.mark.parametrize("phi", PHASES)
def test_maximum_phase_lead_is_phi_m_at_the_crossover(phi):
    d = design_lead_paper(phi, 89.44, 2.0e4)
    res = minimize_scalar(lambda x: -cmath.phase(d.frequency_response(10.0**x)),
                          bounds=(-1, 5), method="bounded", options={"xatol": 1e-10})
    assert 10.0**res.x == pytest.approx(89.44, rel=1e-4)
    assert math.degrees(-res.fun) == pytest.approx(phi, abs=1e-8)
    # ... and |Gc(jωc)| = Kc/√α = K0: the magnitude the paper's rule sets at ωc.
    assert abs(d.frequency_response(89.44)) == pytest.approx(2.0e4, rel=1e-13)


@pytest.mark.parametrize("phi, crossover, inertia", [
    (70.0, 89.44, 0.4), (45.0, 50.0, 1.3), (30.0, 200.0, 57.6), (6.0, 10.0, 2.0)])
def test_textbook_rule_really_crosses_over_with_the_margin(phi, crossover, inertia):
    d = design_lead_textbook(phi, crossover, inertia)
    assert d.rule == "textbook"
    assert d.gain == pytest.approx(inertia * crossover**2, rel=1e-15)
    w, pm = real_crossover(d, inertia)
    assert w == pytest.approx(crossover, rel=1e-9)
    assert pm == pytest.approx(phi, abs=1e-7)
    w2, pm2 = loop_margins(d, inertia)
    assert w2 == pytest.approx(crossover, rel=1e-9)
    assert pm2 == pytest.approx(phi, abs=1e-7)


@pytest.mark.parametrize("phi, crossover, margin", [(70.0, 428.0, 48.0), (6.0, 233.0, 4.0)])
def test_paper_rule_misses_its_crossover(phi, crossover, margin):
    # REPRODUCTION.md: the magnitude condition was solved on G = I/s², so the loop with
    # the real plant 1/(0.4 s²) crosses over near 428 rad/s (70°) / 233 rad/s (6°).
    d = design_lead_paper(phi, 89.44, 2.0e4)
    w, pm = real_crossover(d, 0.4)
    assert w == pytest.approx(crossover, abs=1.0)
    assert pm == pytest.approx(margin, abs=0.5)
    w2, pm2 = loop_margins(d, 0.4)
    assert w2 == pytest.approx(w, rel=1e-9)
    assert pm2 == pytest.approx(pm, abs=1e-7)


def test_loop_margins_on_3r():
    d = design_lead_paper(70.0, 89.44, 2.0e6)
    w, pm = real_crossover(d, 57.6)
    assert loop_margins(d, 57.6) == pytest.approx((w, pm), rel=1e-9)


# -------------------------------------------------------------- the controller ---

def test_controller_ports_and_feedthrough():
    c = LeadController(design_lead_paper())
    assert c.GetInputPort("estimated_state").size() == 2
    assert c.GetInputPort("desired_state").size() == 2
    assert c.num_input_ports() == 2
    assert c.GetOutputPort("control").size() == 1 and c.num_output_ports() == 1
    assert c.num_continuous_states() == 1
    est = c.GetInputPort("estimated_state").get_index()
    des = c.GetInputPort("desired_state").get_index()
    assert c.HasDirectFeedthrough(est, 0)
    assert c.HasDirectFeedthrough(des, 0)
    assert c.design == design_lead_paper()


@pytest.mark.parametrize("phi", [10.0, 70.0])
def test_controller_is_gc_on_position_error(phi):
    # Linearise the diagram: from θd the transfer is Gc(s), from θ it is −Gc(s), and the
    # velocities are ignored (the lead acts on θd − θ only).
    d = design_lead_paper(phi)
    c = LeadController(d)
    context = c.CreateDefaultContext()
    c.GetInputPort("estimated_state").FixValue(context, [0.0, 0.0])
    c.GetInputPort("desired_state").FixValue(context, [0.0, 0.0])
    for port, sign in (("desired_state", 1.0), ("estimated_state", -1.0)):
        lin = Linearize(c, context, input_port_index=c.GetInputPort(port).get_index(),
                        output_port_index=c.GetOutputPort("control").get_index())
        for omega in (0.0, 1.0, 89.44, 428.0, 1e4):
            expected = sign * hand_gc(d.kc, d.time_constant, d.alpha, omega)
            got = transfer(lin.A(), lin.B()[:, [0]], lin.C(), lin.D()[:, [0]], 1j * omega)
            assert abs(got - expected) <= 1e-10 * abs(expected)
            vel = transfer(lin.A(), lin.B()[:, [1]], lin.C(), lin.D()[:, [1]], 1j * omega)
            assert vel == 0


def test_controller_output_and_state_derivative():
    # The documented realisation: ẋ = (e − x)/(αT), u = Kc(1 − 1/α) x + (Kc/α) e, e = θd − θ.
    d = design_lead_paper(40.0)
    a, T, kc = d.alpha, d.time_constant, d.kc
    c = LeadController(d)
    context = c.CreateDefaultContext()
    for x, theta, theta_d in ((0.0, 0.0, 0.0), (0.01, 0.2, 0.25), (-0.03, 1.0, 0.9)):
        context.SetContinuousState([x])
        c.GetInputPort("estimated_state").FixValue(context, [theta, 5.0])
        c.GetInputPort("desired_state").FixValue(context, [theta_d, -3.0])
        e = theta_d - theta
        assert c.GetOutputPort("control").Eval(context)[0] == pytest.approx(
            kc * (1 - 1 / a) * x + kc / a * e, rel=1e-13, abs=1e-12)
        assert c.EvalTimeDerivatives(context).CopyToVector()[0] == pytest.approx(
            (e - x) / (a * T), rel=1e-13, abs=1e-13)


# ------------------------------------------------------------------- errors ---

@pytest.mark.parametrize("phi", [0.0, 90.0, -10.0, 95.0, math.nan])
def test_paper_rule_rejects_phase(phi):
    with pytest.raises(InputError, match=r"phase lead must be in \(0°, 90°\)"):
        design_lead_paper(phi)


@pytest.mark.parametrize("phi", [0.0, 90.0, -5.0])
def test_textbook_rule_rejects_phase(phi):
    with pytest.raises(InputError, match=r"phase margin must be in \(0°, 90°\)"):
        design_lead_textbook(phi, 89.44, 0.4)


@pytest.mark.parametrize("crossover", [0.0, -89.44, math.inf, math.nan])
def test_rejects_crossover(crossover):
    with pytest.raises(InputError, match="lead crossover frequency must be positive"):
        design_lead_paper(70.0, crossover)
    with pytest.raises(InputError, match="lead crossover frequency must be positive"):
        design_lead_textbook(70.0, crossover, 0.4)


@pytest.mark.parametrize("gain", [0.0, -2.0e4, math.inf])
def test_paper_rule_rejects_gain(gain):
    with pytest.raises(InputError, match="lead gain K0 must be positive"):
        design_lead_paper(70.0, 89.44, gain)


@pytest.mark.parametrize("inertia", [0.0, -0.4, math.nan])
def test_textbook_rule_rejects_inertia(inertia):
    with pytest.raises(InputError, match="design inertia must be positive"):
        design_lead_textbook(70.0, 89.44, inertia)


def test_loop_margins_rejects_inertia():
    with pytest.raises(InputError, match="inertia must be positive"):
        loop_margins(design_lead_paper(), 0.0)


def test_lead_parameters_rule():
    with pytest.raises(InputError, match="lead rule must be 'paper' or 'textbook'"):
        LeadParameters(rule="bode")
    # "paper" ignores the design inertia; "textbook" uses it.
    assert LeadParameters().design(57.6) == design_lead_paper()
    assert LeadParameters(45.0, 50.0, rule="textbook").design(1.3) == \
        design_lead_textbook(45.0, 50.0, 1.3)
    assert isinstance(LeadParameters().design(0.4), LeadDesign)
