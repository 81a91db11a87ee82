"""The peer of the speed benchmark: one joint loop solved with scipy's ``solve_ivp``.

What a careful user writes: the closed loop's right-hand side as a Python
function on floats (state [θ, θ̇, controller state, ∫e², ∫u²]), integrated
over [0, tf/2] and [tf/2, tf] separately so that no solver steps across the
switch of θ̈d, with absolute tolerances scaled per state (``rtol`` times the
magnitude each state reaches), and max |u| taken at the solver's steps.
The controllers' coefficients come from tests/reference.py (independent of
the package).
"""

from __future__ import annotations

import math

import numpy as np
from common import reference
from scipy.integrate import solve_ivp

METHODS = ("LSODA", "RK45", "DOP853", "BDF", "Radau")
EXPLICIT = ("RK45", "DOP853")
"""The explicit Runge–Kutta methods: the class of Drake's error-controlled integrators."""


class Peer:
    """The loop of one ``reference.Case`` as a scipy problem."""

    def __init__(self, case: reference.Case):
        loop = reference._Loop(case)   # the reference's coefficients (gains, friction)
        self.case = case
        self.name = case.controller
        self.inv_I = 1.0 / case.plant_inertia
        self.a = loop.a
        self.friction = loop.friction
        if self.name == "lead":
            self.b1, self.a0, self.bx = loop.b1, loop.a0, loop.bx
        elif self.name == "lqr":
            self.k1, self.k2 = (float(k) for k in loop.K)
        elif self.name == "mrac":
            self.gamma, self.lam = loop.gamma, loop.lam
        else:
            self.mu, self.nu, self.eps, self.p1 = loop.mu, loop.nu, loop.eps, loop.p1
        self.scale = None

    def _halves(self):
        c = self.case
        half = 0.5 * c.t_f
        a = self.a

        def first(t):
            return c.theta_0 + 0.5 * a * t * t, a * t, a

        def second(t):
            return c.theta_f - 0.5 * a * (c.t_f - t) ** 2, a * (c.t_f - t), -a

        return ((0.0, half, first), (half, c.t_f, second))

    def _law(self, desired):
        """u(t, y) and dxc/dt for one half of the motion, in plain floats."""
        name, copysign = self.name, math.copysign
        if name == "lead":
            b1, a0, bx = self.b1, self.a0, self.bx

            def law(t, th, om, xc):
                err = desired(t)[0] - th
                return xc + b1 * err, -a0 * xc + bx * err, -err
        elif name == "lqr":
            k1, k2 = self.k1, self.k2

            def law(t, th, om, xc):
                thd, omd, _ = desired(t)
                return k1 * (thd - th) + k2 * (omd - om), 0.0, th - thd
        elif name == "mrac":
            gamma, lam = self.gamma, self.lam

            def law(t, th, om, xc):
                thd, omd, acc = desired(t)
                e, ed = th - thd, om - omd
                v = acc - 2.0 * lam * ed - lam * lam * e
                return xc * v, -gamma * v * (ed + lam * e), e
        else:
            mu, nu, eps, p1 = self.mu, self.nu, self.eps, self.p1

            def law(t, th, om, xc):
                thd, omd, _ = desired(t)
                e, ed = th - thd, om - omd
                u = 0.0
                if ed != 0.0:
                    u -= mu * copysign(abs(ed) ** eps, ed)
                if e != 0.0:
                    u -= nu * copysign(abs(e) ** p1, e)
                return u, 0.0, e
        return law

    def _rhs(self, law):
        inv_I, fr, exp, copysign = self.inv_I, self.friction, math.exp, math.copysign

        def f(t, y):
            th, om, xc = y[0], y[1], y[2]
            u, xc_dot, e = law(t, th, om, xc)
            tau_f = 0.0
            if fr is not None and om != 0.0:
                fc, fs, fv, vs, beta = fr
                tau_f = copysign(fc + fs * exp(-abs(om / vs) ** beta), om) + fv * om
            return [om, (u - tau_f) * inv_I, xc_dot, e * e, u * u]
        return f

    def y0(self):
        c = self.case
        return np.array([c.theta_0, 0.0, c.design_inertia if self.name == "mrac" else 0.0,
                         0.0, 0.0])

    def solve(self, method: str, rtol: float) -> dict:
        """ISE, Joule, max |u| (at the steps) and evaluations with ``method`` at ``rtol``."""
        if self.scale is None:
            self.scale = self._magnitudes()
        y = self.y0()
        peak, nfev = 0.0, 0
        for t0, t1, desired in self._halves():
            law = self._law(desired)
            sol = solve_ivp(self._rhs(law), (t0, t1), y, method=method, rtol=rtol,
                            atol=rtol * self.scale)
            if sol.status < 0:
                raise RuntimeError(f"{method} failed: {sol.message}")
            nfev += sol.nfev
            for t, yk in zip(sol.t, sol.y.T, strict=False):
                peak = max(peak, abs(law(t, yk[0], yk[1], yk[2])[0]))
            y = sol.y[:, -1]
        return {"ise": float(y[3]), "joule": float(y[4]), "max_torque": peak, "nfev": nfev}

    def _magnitudes(self):
        """max |y_i| over a tight solve (floor 1e-12), for absolute tolerances."""
        y = self.y0()
        top = np.abs(y)
        for t0, t1, desired in self._halves():
            sol = solve_ivp(self._rhs(self._law(desired)), (t0, t1), y, method="DOP853",
                            rtol=1e-8, atol=1e-12)
            top = np.maximum(top, np.max(np.abs(sol.y), axis=1))
            y = sol.y[:, -1]
        return np.maximum(top, 1e-12)


#: Tolerances tried, loosest first.
RTOLS = tuple(10.0 ** (-k / 2) for k in range(2, 21))


def _errors(out: dict, converged) -> dict:
    return {m: (out[m] - getattr(converged, m)) / abs(getattr(converged, m))
            for m in ("ise", "joule", "max_torque")}


def loosest_tolerance(peer: Peer, method: str, converged, limit: float = 1e-3):
    """The loosest rtol of :data:`RTOLS` at which ISE, Joule and max torque are
    within ``limit`` (relative) of ``converged``, and those errors."""
    for rtol in RTOLS:
        try:
            out = peer.solve(method, rtol)
        except (RuntimeError, ValueError, OverflowError):
            continue
        errors = _errors(out, converged)
        if all(abs(e) <= limit for e in errors.values()):
            return rtol, errors, out
    raise RuntimeError(f"{method}: no tolerance down to {RTOLS[-1]:g} is within {limit:g}")


def tolerance_scan(peer: Peer, method: str, converged) -> list[dict]:
    """Every rtol of :data:`RTOLS`: its largest relative error and evaluations
    (or why it failed)."""
    scan = []
    for rtol in RTOLS:
        try:
            out = peer.solve(method, rtol)
        except (RuntimeError, ValueError, OverflowError) as e:
            scan.append({"rtol": rtol, "failed": str(e)})
            continue
        errors = _errors(out, converged)
        scan.append({"rtol": rtol, "errors": errors, "nfev": out["nfev"],
                     "largest_error": max(abs(v) for v in errors.values())})
    return scan


def reliable_tolerance(scan: list[dict], limit: float = 1e-3):
    """The loosest rtol of ``scan`` from which every tighter one is within
    ``limit`` too — what a user can pick without knowing the answer — or None.

    On the nonsmooth loops the error of a solver need not fall with its
    tolerance (the scans in speed.json: LSODA on the twisting loop can be
    within 1e-3 at one rtol and percents off at the next tighter one), so the
    loosest passing rtol can be a lucky one."""
    chosen = None
    for entry in reversed(scan):   # tightest first
        if "failed" in entry or entry["largest_error"] > limit:
            break
        chosen = entry
    return chosen
