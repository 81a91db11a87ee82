"""The benchmark's hand-written RK4 baselines integrate the right equations.

benchmarks/benchmark_simulation.py times simulate() against two fixed-step RK4
loops written in Python; those loops are only a fair baseline if they are
correct. On a short horizon they must agree with the scipy reference (and with
each other). No timing is asserted anywhere.
"""

import importlib.util
import math
import pathlib

import pytest
import reference as ref

_PATH = pathlib.Path(__file__).resolve().parent.parent / "benchmarks" / "benchmark_simulation.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("benchmark_simulation", _PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


FRICTION = (2 * 3.40e-2, 2 * 4.60e-2, 2 * 3.68e-4, 10.68, 1.93)
SHORT = dict(theta_0=0.0, theta_f=0.12, t_f=0.06)  # 6 000 steps of 1e-5 s
CASES = {
    "lead": ref.Case("lead", dict(phase_lead_deg=60.0, crossover=150.0, gain=1.0e4), 0.5, 0.4,
                     **SHORT),
    "lead_textbook_friction": ref.Case("lead", dict(phase_lead_deg=50.0, crossover=200.0,
                                                    rule="textbook"), 0.5, 0.4,
                                       friction=FRICTION, **SHORT),
    "lqr_friction": ref.Case("lqr", dict(q1=6.0e5, q2=2.0e4, r=0.05), 0.5, 0.4,
                             friction=FRICTION, **SHORT),
    "mrac": ref.Case("mrac", dict(gamma=20.0, lam=50.0), 0.5, 0.4, **SHORT),
    "twisting_friction": ref.Case("twisting", dict(mu=1000.0, nu=1500.0, epsilon=0.8), 0.5, 0.4,
                                  friction=FRICTION, **SHORT),
}
# RK4 at 1e-5 s is ~1e-10 accurate on the smooth loops; friction's sign(0) and the
# twisting law's non-Lipschitz point cost it a few digits (measured: ~1e-6).
TOLERANCE = {"lead": 1e-8, "lead_textbook_friction": 1e-5, "lqr_friction": 1e-5,
             "mrac": 1e-8, "twisting_friction": 1e-5}


@pytest.fixture(scope="module")
def references():
    return {k: ref.simulate_reference(c) for k, c in CASES.items()}


@pytest.mark.parametrize("key", sorted(CASES))
@pytest.mark.parametrize("loop", ["rk4_plain", "rk4_scalar"])
def test_baseline_agrees_with_reference(bench, references, key, loop):
    out = getattr(bench, loop)(CASES[key])
    r = references[key]
    tol = TOLERANCE[key]
    assert out["ise"] == pytest.approx(r.ise, rel=tol)
    assert out["joule"] == pytest.approx(r.joule, rel=tol)
    # The baselines sample |u| every 1e-5 s; the reference finds the peak between samples.
    assert r.max_torque * (1 - max(tol, 1e-6)) <= out["max_torque"] <= r.max_torque * (1 + tol)
    assert out["final_error"] == pytest.approx(r.final_error, rel=max(tol, 1e-6), abs=1e-12)


@pytest.mark.parametrize("key", sorted(CASES))
def test_plain_and_scalar_baselines_are_the_same_scheme(bench, key):
    plain, scalar = bench.rk4_plain(CASES[key]), bench.rk4_scalar(CASES[key])
    for name in ("ise", "joule", "max_torque", "final_error"):
        assert scalar[name] == pytest.approx(plain[name], rel=1e-9, abs=1e-15), name


def test_pieces_land_on_the_switch(bench):
    pieces = bench._pieces(ref.Case("lqr", {}, 1.0, 1.0, t_f=0.8), 1e-5)
    (t0, h0, n0, a0), (t1, _h1, n1, a1) = pieces
    assert (t0, t1) == (0.0, 0.4) and n0 == n1 == 40000
    assert t0 + n0 * h0 == pytest.approx(0.4, abs=1e-15)
    assert a0 == -a1 == pytest.approx(4 * math.pi / 2 / 0.64)


def test_rows_cover_every_controller_on_both_arms(bench):
    rows = bench.paper_rows()
    assert len(rows) == 8
    assert sorted(case.controller for _, _, case in rows) == sorted(
        ["lead", "lqr", "mrac", "twisting"] * 2)
    for _label, kwargs, case in rows:
        assert kwargs["plant_inertia"] == case.plant_inertia
        assert (kwargs["friction"] is None) == (case.friction is None)
