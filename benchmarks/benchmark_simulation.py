"""How fast and how accurate is ``decoupled.simulation.simulate``?

For each controller on its paper row (2R and 3R) this times one
``simulate(...)`` call (default integrator: RK3 with error control) and, in
the same run, a fixed-step RK4 loop written in plain Python at the paper's
step h = 1e-5 s, in two honest versions:

* "plain":  the state is a numpy array and the derivative function returns a
  numpy array — what a typical user writes first;
* "scalar": hand-tuned, Python floats only (closures returning tuples, locals
  bound once, no numpy in the loop).

Both baselines integrate the same equations as the package (plant
I θ̈ = u − τf(θ̇) with sign(0) = 0, the controller, and ∫e², ∫u² as extra
states) piecewise over [0, tf/2] and [tf/2, tf] so that the steps land on the
switches; max |u| is sampled at every step and at both ends of each piece.

Accuracy is measured against the converged scipy reference of
``tests/reference.py`` (DOP853, rtol 1e-11, exact switches, stick–slip
events, max |u| from the dense output). Times are the median of N runs after
one warm-up run of each method.

    python benchmarks/benchmark_simulation.py [--repeats N] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import platform
import statistics
import sys
import time

import numpy as np

_TESTS = pathlib.Path(__file__).resolve().parent.parent / "tests"
if str(_TESTS) not in sys.path:
    sys.path.insert(0, str(_TESTS))

import reference  # noqa: E402  (tests/reference.py: the independent reference)

from decoupled.controllers import controller_name  # noqa: E402
from decoupled.fileio import write_text  # noqa: E402
from decoupled.scenarios import arm  # noqa: E402
from decoupled.simulation import simulate  # noqa: E402

STEP = 1e-5  # s, the paper's fixed step


# ------------------------------------------------------------------ designs ---

def _gains(case: reference.Case):
    """Controller coefficients from the same formulas as the reference."""
    g = case.gains
    if case.controller == "lead":
        if g.get("rule", "paper") == "paper":
            kc, T, alpha = reference.lead_coefficients(g["phase_lead_deg"], g["crossover"],
                                                       gain=g["gain"])
        else:
            kc, T, alpha = reference.lead_coefficients(g["phase_lead_deg"], g["crossover"],
                                                       design_inertia=case.design_inertia)
        # u = b1 (θd − θ) + x,  ẋ = −a0 x + bx (θd − θ)
        return {"b1": kc / alpha, "a0": 1.0 / (alpha * T),
                "bx": kc / (alpha * T) - kc / (alpha * alpha * T)}
    if case.controller == "lqr":
        k = reference.lqr_gain(g["q1"], g["q2"], g["r"], case.design_inertia)
        return {"k1": float(k[0]), "k2": float(k[1])}
    if case.controller == "mrac":
        return {"gamma": float(g["gamma"]), "lam": float(g["lam"])}
    eps = float(g["epsilon"])
    return {"mu": float(g["mu"]), "nu": float(g["nu"]), "eps": eps, "p1": eps / (2.0 - eps)}


def _pieces(case: reference.Case, h: float):
    """[(t_start, step, n_steps, θ̈d), ...] for the two halves; steps land on tf/2."""
    half = 0.5 * case.t_f
    n = max(1, round(half / h))
    a = 4.0 * (case.theta_f - case.theta_0) / case.t_f**2
    return [(0.0, half / n, n, a), (half, half / n, n, -a)]


# ------------------------------------------------------------ plain (numpy) ---

def rk4_plain(case: reference.Case, h: float = STEP) -> dict:
    """Fixed-step RK4, numpy state and numpy derivative. Returns the metrics."""
    g = _gains(case)
    I = case.plant_inertia
    th0, thf, tf = case.theta_0, case.theta_f, case.t_f
    fr = case.friction

    def desired(t, acc, first_half):
        if first_half:
            return th0 + 0.5 * acc * t * t, acc * t
        r = tf - t
        return thf + 0.5 * acc * r * r, -acc * r

    def control(t, x, acc, first_half):
        thd, thd_dot = desired(t, acc, first_half)
        e, ed = x[0] - thd, x[1] - thd_dot
        if case.controller == "lead":
            return x[2] + g["b1"] * (-e)
        if case.controller == "lqr":
            return -g["k1"] * e - g["k2"] * ed
        if case.controller == "mrac":
            lam = g["lam"]
            return x[2] * (acc - 2 * lam * ed - lam * lam * e)
        return (-g["mu"] * np.sign(ed) * np.abs(ed) ** g["eps"]
                - g["nu"] * np.sign(e) * np.abs(e) ** g["p1"])

    def friction(v):
        if fr is None:
            return 0.0
        fc, fs, fv, vs, beta = fr
        return (fc + fs * np.exp(-np.abs(v / vs) ** beta)) * np.sign(v) + fv * v

    def f(t, x, acc, first_half):
        thd, thd_dot = desired(t, acc, first_half)
        e, ed = x[0] - thd, x[1] - thd_dot
        u = control(t, x, acc, first_half)
        if case.controller == "lead":
            xc_dot = -g["a0"] * x[2] + g["bx"] * (-e)
        elif case.controller == "mrac":
            lam = g["lam"]
            v = acc - 2 * lam * ed - lam * lam * e
            xc_dot = -g["gamma"] * v * (ed + lam * e)
        else:
            xc_dot = 0.0
        return np.array([x[1], (u - friction(x[1])) / I, xc_dot, e * e, u * u])

    x = np.array([th0, 0.0, case.design_inertia if case.controller == "mrac" else 0.0, 0.0, 0.0])
    peak = 0.0
    for index, (t0, dt, n, acc) in enumerate(_pieces(case, h)):
        first = index == 0
        for k in range(n):
            t = t0 + k * dt
            peak = max(peak, abs(float(control(t, x, acc, first))))
            k1 = f(t, x, acc, first)
            k2 = f(t + 0.5 * dt, x + 0.5 * dt * k1, acc, first)
            k3 = f(t + 0.5 * dt, x + 0.5 * dt * k2, acc, first)
            k4 = f(t + dt, x + dt * k3, acc, first)
            x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        peak = max(peak, abs(float(control(t0 + n * dt, x, acc, first))))  # one-sided end
    return {"ise": float(x[3]), "joule": float(x[4]), "max_torque": peak,
            "final_error": float(x[0] - thf)}


# ------------------------------------------------------------ scalar floats ---

def rk4_scalar(case: reference.Case, h: float = STEP) -> dict:
    """Fixed-step RK4 on Python floats only, specialised per controller."""
    g = _gains(case)
    inv_I = 1.0 / case.plant_inertia
    th0, thf, tf = case.theta_0, case.theta_f, case.t_f
    name = case.controller
    exp, copysign = math.exp, math.copysign
    if case.friction is None:
        fc = fs = fv = 0.0
        inv_vs, beta, has_friction = 1.0, 1.0, False
    else:
        fc, fs, fv, vs, beta = case.friction
        inv_vs, has_friction = 1.0 / vs, True

    def make(acc, first_half):
        """u(t, x) and the derivative for one half of the profile."""
        def reference_state(t):
            if first_half:
                return th0 + 0.5 * acc * t * t, acc * t
            r = tf - t
            return thf + 0.5 * acc * r * r, -acc * r

        if name == "lead":
            b1, a0, bx = g["b1"], g["a0"], g["bx"]

            def law(t, th, om, xc):
                thd, _ = reference_state(t)
                err = thd - th
                return xc + b1 * err, -a0 * xc + bx * err, err
        elif name == "lqr":
            k1, k2 = g["k1"], g["k2"]

            def law(t, th, om, xc):
                thd, omd = reference_state(t)
                return k1 * (thd - th) + k2 * (omd - om), 0.0, thd - th
        elif name == "mrac":
            gamma, lam = g["gamma"], g["lam"]
            lam2 = lam * lam

            def law(t, th, om, xc):
                thd, omd = reference_state(t)
                e, ed = th - thd, om - omd
                v = acc - 2.0 * lam * ed - lam2 * e
                return xc * v, -gamma * v * (ed + lam * e), e
        else:
            mu, nu, eps, p1 = g["mu"], g["nu"], g["eps"], g["p1"]

            def law(t, th, om, xc):
                thd, omd = reference_state(t)
                e, ed = th - thd, om - omd
                u = 0.0
                if ed != 0.0:
                    u -= mu * copysign(abs(ed) ** eps, ed)
                if e != 0.0:
                    u -= nu * copysign(abs(e) ** p1, e)
                return u, 0.0, e

        def deriv(t, th, om, xc):
            u, xc_dot, e = law(t, th, om, xc)
            if has_friction and om != 0.0:
                tau_f = copysign(fc + fs * exp(-abs(om * inv_vs) ** beta), om) + fv * om
            else:
                tau_f = 0.0
            return om, (u - tau_f) * inv_I, xc_dot, e * e, u * u

        return law, deriv

    th, om = th0, 0.0
    xc = case.design_inertia if name == "mrac" else 0.0
    ise = joule = peak = 0.0
    pieces = _pieces(case, h)
    for index, (t0, dt, n, acc) in enumerate(pieces):
        law, deriv = make(acc, index == 0)
        half, sixth = 0.5 * dt, dt / 6.0
        for k in range(n):
            t = t0 + k * dt
            u0 = law(t, th, om, xc)[0]
            if abs(u0) > peak:
                peak = abs(u0)
            a1, b1_, c1, d1, e1 = deriv(t, th, om, xc)
            a2, b2, c2, d2, e2 = deriv(t + half, th + half * a1, om + half * b1_, xc + half * c1)
            a3, b3, c3, d3, e3 = deriv(t + half, th + half * a2, om + half * b2, xc + half * c2)
            a4, b4, c4, d4, e4 = deriv(t + dt, th + dt * a3, om + dt * b3, xc + dt * c3)
            th += sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            om += sixth * (b1_ + 2.0 * b2 + 2.0 * b3 + b4)
            xc += sixth * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
            ise += sixth * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
            joule += sixth * (e1 + 2.0 * e2 + 2.0 * e3 + e4)
        u_end = abs(law(t0 + n * dt, th, om, xc)[0])  # one-sided end value
        if u_end > peak:
            peak = u_end
    return {"ise": ise, "joule": joule, "max_torque": peak, "final_error": th - thf}


# --------------------------------------------------------------------- rows ---

def paper_rows():
    """(label, simulate kwargs, reference.Case) for each controller's paper row."""
    rows = []
    for name, table_lead, table_unc, table_fric in (("2r", "II", "IV", "V"),
                                                    ("3r", "III", "IV", "V")):
        A = arm(name)
        fr = A.friction
        friction = (fr.coulomb, fr.static, fr.viscous, fr.stribeck_velocity, fr.exponent)
        lead, lqr, mrac, tw = A.lead, A.lqr, A.mrac, A.twisting
        specs = [
            (f"lead {lead.phase_lead_deg:g}° {name.upper()} (Table {table_lead})", lead,
             dict(phase_lead_deg=lead.phase_lead_deg, crossover=lead.crossover, gain=lead.gain),
             A.design_inertia, None),
            (f"LQR {name.upper()} (Table {table_unc})", lqr,
             dict(q1=lqr.q_position, q2=lqr.q_velocity, r=lqr.r), A.uncertain_inertia, None),
            (f"MRAC {name.upper()} (Table {table_unc})", mrac,
             dict(gamma=mrac.gamma, lam=mrac.lam), A.uncertain_inertia, None),
            (f"twisting {name.upper()} (Table {table_fric})", tw,
             dict(mu=tw.mu, nu=tw.nu, epsilon=tw.epsilon), A.uncertain_inertia, friction),
        ]
        for label, params, gains, plant_inertia, fric in specs:
            kwargs = dict(controller=params, plant_inertia=plant_inertia,
                          design_inertia=A.design_inertia,
                          friction=None if fric is None else fr)
            case = reference.Case(controller=controller_name(params), gains=gains,
                                  plant_inertia=plant_inertia, design_inertia=A.design_inertia,
                                  friction=fric)
            rows.append((label, kwargs, case))
    return rows


def _median_time(fn, repeats: int):
    fn()  # warm-up
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def _rel(value: float, ref: float) -> float:
    return (value - ref) / ref if ref != 0 else float("nan")


def run(repeats: int = 5) -> list[dict]:
    results = []
    for label, kwargs, case in paper_rows():
        ref = reference.simulate_reference(case)
        t_drake, drake = _median_time(lambda kwargs=kwargs: simulate(**kwargs), repeats)
        t_plain, plain = _median_time(lambda case=case: rk4_plain(case), repeats)
        t_scalar, scalar = _median_time(lambda case=case: rk4_scalar(case), repeats)
        row = {"row": label, "reference": {"ise": ref.ise, "joule": ref.joule,
                                           "max_torque": ref.max_torque}}
        for key, t, m in (("drake", t_drake, {"ise": drake.ise, "joule": drake.joule,
                                              "max_torque": drake.max_torque}),
                          ("rk4_plain", t_plain, plain), ("rk4_scalar", t_scalar, scalar)):
            row[key] = {"time_s": t, **{k: m[k] for k in ("ise", "joule", "max_torque")},
                        "rel_error": {k: _rel(m[k], getattr(ref, k))
                                      for k in ("ise", "joule", "max_torque")}}
        row["drake"]["steps"] = drake.steps
        row["drake"]["derivative_evaluations"] = drake.derivative_evaluations
        row["speedup_vs_plain"] = t_plain / t_drake
        row["speedup_vs_scalar"] = t_scalar / t_drake
        results.append(row)
        print(f"  done: {label}", file=sys.stderr, flush=True)
    return results


def format_table(results: list[dict]) -> str:
    head = (f"{'row':<26} {'method':<11} {'time (s)':>9} {'speed-up':>9} "
            f"{'ISE rel.err':>12} {'Joule rel.err':>14} {'MT rel.err':>11}")
    lines = [head, "-" * len(head)]
    for r in results:
        for key, label in (("drake", "simulate"), ("rk4_plain", "RK4 plain"),
                           ("rk4_scalar", "RK4 scalar")):
            m = r[key]
            speed = "" if key == "drake" else f"{m['time_s'] / r['drake']['time_s']:.1f}x"
            e = m["rel_error"]
            lines.append(f"{r['row'] if key == 'drake' else '':<26} {label:<11} "
                         f"{m['time_s']:>9.4f} {speed:>9} {e['ise']:>+12.2e} "
                         f"{e['joule']:>+14.2e} {e['max_torque']:>+11.2e}")
    lines.append("")
    lines.append("speed-up = baseline time / simulate() time; rel.err = (method − reference)"
                 " / reference,")
    lines.append("reference = tests/reference.py (scipy DOP853, rtol 1e-11, exact switches).")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per method (median)")
    parser.add_argument("--json", type=pathlib.Path, help="also write the results here")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    results = run(args.repeats)
    print(format_table(results))
    if args.json:
        meta = {"repeats": args.repeats, "step_s": STEP, "python": sys.version.split()[0],
                "machine": platform.machine(), "processor": platform.processor(),
                "numpy": np.__version__}
        write_text(args.json, json.dumps({"meta": meta, "rows": results}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
