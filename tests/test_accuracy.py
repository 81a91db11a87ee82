"""simulate() (Drake, default integrator) against the independent scipy reference.

tests/reference.py re-derives the closed loops from the paper and integrates
them to rtol 1e-11 with exact switches. Here we check that reference (against
an exact matrix-exponential solution of the linear loops, its own convergence,
and a second integrator), then hold ``simulate`` to it: ISE within 1 %, Joule
and max torque within 0.5 %, on parameters other than the paper's and on one
paper row per controller and arm.
"""

import functools
import math

import numpy as np
import pytest
import reference as ref
from scipy.linalg import expm

from decoupled.controllers import LeadParameters, PidParameters
from decoupled.controllers.pid import SPEC as PID_SPEC
from decoupled.controllers.pid import pid_gains
from decoupled.errors import SimulationError
from decoupled.scenarios import PAPER_ISE_STEP, PAPER_PROFILE, arm, paper_ise_step
from decoupled.simulation import fixed_step_config, simulate
from decoupled.systems.bang_bang import BangBangProfile
from decoupled.systems.friction import StribeckParameters
from decoupled.systems.lqr import LqrWeights
from decoupled.systems.mrac import MracParameters
from decoupled.systems.twisting import TwistingParameters

ISE_TOL, JOULE_TOL, MT_TOL = 1e-2, 5e-3, 5e-3


def friction_tuple(p):
    return None if p is None else (p.coulomb, p.static, p.viscous, p.stribeck_velocity, p.exponent)


def gains_of(params, design_inertia=None):
    if isinstance(params, LeadParameters):
        g = dict(phase_lead_deg=params.phase_lead_deg, crossover=params.crossover,
                 rule=params.rule)
        if params.rule == "paper":
            g["gain"] = params.gain
        return "lead", g
    if isinstance(params, LqrWeights):
        return "lqr", dict(q1=params.q_position, q2=params.q_velocity, r=params.r)
    if isinstance(params, MracParameters):
        return "mrac", dict(gamma=params.gamma, lam=params.lam)
    if isinstance(params, PidParameters):
        # The design (bandwidth -> triple pole) is the package's; the loop is the reference's.
        kp, ki, kd = pid_gains(params, design_inertia)
        return "pid", dict(kp=kp, ki=ki, kd=kd)
    return "twisting", dict(mu=params.mu, nu=params.nu, epsilon=params.epsilon)


# Parameters other than the paper's: 60° in 0.8 s, a 1.3 kg·m² joint with controllers
# designed for 1.1 kg·m², twice the paper's friction, and other gains.
OTHER_PROFILE = BangBangProfile(0.0, math.radians(60.0), 0.8)
OTHER_FRICTION = StribeckParameters().scaled(2.0)
OTHER = {
    "lead_paper_rule": LeadParameters(45.0, 120.0, 5.0e3, "paper"),
    "lead_textbook_rule": LeadParameters(50.0, 60.0, rule="textbook"),
    "lqr": LqrWeights(2.0e5, 5.0e3, 0.1),
    "mrac": MracParameters(gamma=5.0, lam=30.0),
    "twisting": TwistingParameters(mu=2000.0, nu=3500.0, epsilon=0.7),
    "pid": PidParameters(bandwidth=600.0),
}


def paper_row(arm_name, controller):
    """simulate() keywords of the paper's row for ``controller`` on ``arm_name``."""
    a = arm(arm_name)
    params = a.controller(controller)
    paper = dict(profile=PAPER_PROFILE, paper_step=paper_ise_step(controller))
    if controller == "lead":        # Tables II / III: plant = design, no friction
        return dict(controller=params, plant_inertia=a.design_inertia,
                    design_inertia=a.design_inertia, **paper)
    friction = a.friction if controller == "twisting" else None   # Table V vs Table IV
    return dict(controller=params, plant_inertia=a.uncertain_inertia,
                design_inertia=a.design_inertia, friction=friction, **paper)


CASES = {f"other-{k}": dict(controller=p, plant_inertia=1.3, design_inertia=1.1,
                            profile=OTHER_PROFILE, friction=OTHER_FRICTION)
         for k, p in OTHER.items()}
CASES.update({f"other-nofriction-{k}": dict(controller=OTHER[k], plant_inertia=1.3,
                                            design_inertia=1.1, profile=OTHER_PROFILE)
              for k in ("lead_paper_rule", "lqr", "mrac", "pid")})
CASES.update({f"paper-{a}-{c}": paper_row(a, c)
              for a in ("2r", "3r") for c in ("lead", "lqr", "mrac", "twisting")})
# PID (not in the paper) on the paper's joints, at its default: the LQR loop's bandwidth.
CASES.update({f"paper-{a}-pid": dict(
    controller=PID_SPEC.default_parameters(arm(a).design_inertia, arm(a).controller),
    plant_inertia=arm(a).uncertain_inertia, design_inertia=arm(a).design_inertia,
    profile=PAPER_PROFILE) for a in ("2r", "3r")})


def to_case(kwargs) -> ref.Case:
    name, gains = gains_of(kwargs["controller"],
                           kwargs.get("design_inertia", kwargs["plant_inertia"]))
    profile = kwargs.get("profile", BangBangProfile())
    return ref.Case(controller=name, gains=gains, plant_inertia=kwargs["plant_inertia"],
                    design_inertia=kwargs.get("design_inertia", kwargs["plant_inertia"]),
                    theta_0=profile.theta_0, theta_f=profile.theta_f, t_f=profile.t_f,
                    friction=friction_tuple(kwargs.get("friction")))


@functools.cache
def reference_of(key, rtol=1e-11, method="DOP853"):
    return ref.simulate_reference(to_case(CASES[key]), rtol=rtol, method=method)


@functools.cache
def drake_of(key):
    return simulate(**CASES[key])


# ------------------------------------------------------- the reference itself ---

def exact_linear_metrics(case: ref.Case, grid_step=1e-5):
    """ISE, Joule and a grid max |u| of a frictionless lead, LQR or PID loop, exactly.

    In error coordinates the loop is X' = M X with X = [z; θ̈d] and θ̈d constant on
    each half. (c X)² = (c ⊗ c)(X ⊗ X) and X ⊗ X obeys Z' = (M ⊕ M) Z, so
    ∫₀ʰ (c X)² ds is the corner of exp([[M ⊕ M, 0], [c ⊗ c, 0]] h) applied to
    X0 ⊗ X0 — matrix exponentials only, no time stepping (and, unlike Van Loan's
    form with −Mᵀ, nothing that overflows for a fast stable loop).
    """
    I = case.plant_inertia
    if case.controller == "lqr":
        k1, k2 = ref.lqr_gain(case.gains["q1"], case.gains["q2"], case.gains["r"],
                              case.design_inertia)
        # z = [e, ė]; u = −k1 e − k2 ė; ë = u/I − θ̈d
        M = np.array([[0, 1, 0], [-k1 / I, -k2 / I, -1], [0, 0, 0]], dtype=float)
        cu = np.array([-k1, -k2, 0.0])
        ce = np.array([1.0, 0.0, 0.0])
    elif case.controller == "pid":
        kp, ki, kd = case.gains["kp"], case.gains["ki"], case.gains["kd"]
        # z = [e, ė, c]; u = −kp e − kd ė + ki c; c' = −e; ë = u/I − θ̈d
        cu = np.array([-kp, -kd, ki, 0.0])
        M = np.zeros((4, 4))
        M[0, 1] = 1.0
        M[1, :] = cu / I
        M[1, 3] = -1.0
        M[2, 0] = -1.0
        ce = np.array([1.0, 0.0, 0.0, 0.0])
    else:
        g = case.gains
        if g.get("rule", "paper") == "paper":
            kc, T, alpha = ref.lead_coefficients(g["phase_lead_deg"], g["crossover"],
                                                 gain=g["gain"])
        else:
            kc, T, alpha = ref.lead_coefficients(g["phase_lead_deg"], g["crossover"],
                                                 design_inertia=case.design_inertia)
        # Gc(s) = Kc (Ts+1)/(αTs+1) on −e, in controllable form: w' = (−e − w)/(αT),
        # u = Kc (T w' + w).  z = [e, ė, w].
        p = 1.0 / (alpha * T)
        cu = np.array([-kc * T * p, 0.0, kc * (1.0 - T * p), 0.0])
        M = np.zeros((4, 4))
        M[0, 1] = 1.0
        M[1, :] = cu / I
        M[1, 3] = -1.0
        M[2, 0], M[2, 2] = -p, -p
        ce = np.array([1.0, 0.0, 0.0, 0.0])
    n = M.shape[0]
    a = 4.0 * (case.theta_f - case.theta_0) / case.t_f**2
    h = case.t_f / 2
    kron_sum = np.kron(M, np.eye(n)) + np.kron(np.eye(n), M)

    def integral_of_square(c, X0):
        big = np.zeros((n * n + 1, n * n + 1))
        big[: n * n, : n * n] = kron_sum
        big[n * n, : n * n] = np.kron(c, c)
        return float((expm(big * h) @ np.append(np.kron(X0, X0), 0.0))[-1])

    X = np.zeros(n)
    ise = joule = peak = 0.0
    for acc in (a, -a):
        X[-1] = acc
        ise += integral_of_square(ce, X)
        joule += integral_of_square(cu, X)
        steps = round(h / grid_step)
        step = expm(M * (h / steps))
        Y = X.copy()
        for _ in range(steps):
            peak = max(peak, abs(cu @ Y))
            Y = step @ Y
        peak = max(peak, abs(cu @ Y))
        X = expm(M * h) @ X
    return ise, joule, peak


@pytest.mark.parametrize("key", ["other-nofriction-lead_paper_rule", "other-nofriction-lqr",
                                 "paper-2r-lead", "paper-2r-lqr", "paper-3r-lqr",
                                 "other-nofriction-pid", "paper-2r-pid"])
def test_reference_matches_exact_linear_solution(key):
    ise, joule, peak = exact_linear_metrics(to_case(CASES[key]))
    r = reference_of(key)
    assert r.ise == pytest.approx(ise, rel=1e-8)
    assert r.joule == pytest.approx(joule, rel=1e-9)
    # The grid max is at most (ω·1e-5)² below the true max the reference finds.
    assert peak * (1 - 1e-12) <= r.max_torque <= peak * (1 + 1e-5)


@pytest.mark.parametrize("key", ["other-lead_textbook_rule", "other-lqr", "other-mrac",
                                 "paper-2r-mrac", "paper-2r-twisting"])
def test_reference_converges(key):
    fine, coarse = reference_of(key), reference_of(key, rtol=1e-9)
    for name in ("ise", "joule", "max_torque"):
        assert getattr(coarse, name) == pytest.approx(getattr(fine, name), rel=1e-6), name


@pytest.mark.parametrize("key", ["other-twisting", "paper-2r-twisting"])
def test_twisting_reference_agrees_with_an_implicit_integrator(key):
    # The twisting law is not Lipschitz at zero error: a second, implicit method
    # (Radau IIA, order 5) must land on the same numbers.
    fine, radau = reference_of(key), reference_of(key, rtol=1e-10, method="Radau")
    for name in ("ise", "joule", "max_torque"):
        assert getattr(radau, name) == pytest.approx(getattr(fine, name), rel=1e-6), name


def test_reference_sticks_at_the_start_under_friction():
    # LQR from rest under friction: u grows from 0, so the joint first sticks until
    # |u| > Fc + Fs (three segments: stick, slide in the first half, second half).
    assert reference_of("other-lqr").segments >= 3
    assert reference_of("other-nofriction-lqr").segments == 2


# --------------------------------------------------------- simulate() vs it ---

@pytest.mark.parametrize("key", sorted(CASES))
def test_simulate_matches_reference(key):
    r, d = reference_of(key), drake_of(key)
    assert d.ise == pytest.approx(r.ise, rel=ISE_TOL), "ISE"
    assert d.joule == pytest.approx(r.joule, rel=JOULE_TOL), "Joule"
    assert d.max_torque == pytest.approx(r.max_torque, rel=MT_TOL), "max torque"
    # The final error is not a reported metric; it must still be of the same size.
    assert abs(d.final_error - r.final_error) <= 0.05 * abs(r.final_error) + 1e-9


@pytest.mark.parametrize("key", sorted(k for k in CASES
                                        if k.startswith("paper-") and not k.endswith("-pid")))
def test_paper_ise_convention(key):
    d = drake_of(key)
    h = PAPER_ISE_STEP[d.controller]
    assert h == (1e-4 if d.controller == "mrac" else 1e-5)
    assert d.paper_step == h
    assert d.ise_paper == pytest.approx(d.ise / h, rel=1e-15)


def test_without_a_paper_step_there_is_no_paper_column():
    d = drake_of("other-lqr")
    assert d.paper_step is None and d.ise_paper is None


def test_paper_ise_step_can_be_overridden():
    d = simulate(**{**CASES["paper-2r-lqr"], "paper_step": 1e-3})
    assert d.paper_step == 1e-3
    assert d.ise_paper == pytest.approx(d.ise / 1e-3, rel=1e-15)


@pytest.mark.parametrize("key, table, row", [
    ("paper-2r-lead", "table2_lead_2r", 7),          # 70°: 3.99e-2
    ("paper-2r-mrac", "table4_uncertainty", 0),      # 3.8040e-4 (h = 1e-4)
    ("paper-2r-twisting", "table5_friction", 0),     # 4.0777e-4 (within ~10 %)
])
def test_paper_convention_reaches_the_printed_column(key, table, row):
    from decoupled import paper
    printed = paper.tables()[table]["rows"][row]["ise"]
    ours = drake_of(key).ise_paper
    tolerance = 0.15 if "twisting" in key else 5e-3
    assert ours == pytest.approx(printed, rel=tolerance)
    # ... and the true ∫e²dt is 1e4–1e5 times smaller than the printed column.
    assert drake_of(key).ise < printed * 1.01e-4


# --------------------------------------------------------------- divergence ---

def test_diverging_loop_raises_simulation_error():
    # The LQR loop's fast pole, ≈ −1.58e3 1/s, is outside explicit Euler's stability
    # region at a 10 ms step (|1 + hλ| ≈ 15): the discrete loop really diverges.
    with pytest.raises(SimulationError, match="diverged"):
        simulate(**CASES["paper-2r-lqr"], config=fixed_step_config(1e-2, "explicit_euler"))


def test_same_loop_at_a_stable_step_does_not_diverge():
    # At 0.1 ms, |1 + hλ| < 1: no divergence, and first-order accuracy (≈ 13 % on ISE).
    d = simulate(**CASES["paper-2r-lqr"], config=fixed_step_config(1e-4, "explicit_euler"))
    assert d.ise == pytest.approx(reference_of("paper-2r-lqr").ise, rel=0.2)
    assert d.joule == pytest.approx(reference_of("paper-2r-lqr").joule, rel=0.01)


# ------------------------------------------------------------- initial angle ---

def test_simulate_starts_at_theta_0():
    profile = BangBangProfile(0.3, 1.2, 1.0)
    kwargs = dict(controller=LqrWeights(6.0e5, 2.0e4, 0.05), plant_inertia=0.4,
                  profile=profile)
    r = ref.simulate_reference(to_case(kwargs))
    d = simulate(**kwargs)
    assert d.joule == pytest.approx(r.joule, rel=JOULE_TOL)
    assert d.max_torque == pytest.approx(r.max_torque, rel=MT_TOL)
