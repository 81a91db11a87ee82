"""An independent, high-accuracy reference for one decoupled joint.

Nothing here imports ``decoupled``: the equations are written again from the
paper (eqs. 18, 22, 24–28, 30–34) and REPRODUCTION.md, and integrated with
scipy's ``solve_ivp`` so that ``decoupled.simulation.simulate`` (Drake) can be
held to them.

Equations (SI units):

* reference, eq. (18) with displacement D = θf − θ0 and a = 4 D / tf²:
  θd = θ0 + a t²/2 on [0, tf/2], θd = θf − a (tf − t)²/2 on [tf/2, tf];
* plant: I θ̈ = u − τf(θ̇), τf = (Fc + Fs exp(−|θ̇/θ̇s|^β)) sign(θ̇) + Fv θ̇,
  sign(0) = 0 (friction opposes motion, REPRODUCTION.md);
* lead: u = Gc(s) (θd − θ), Gc = Kc (T s + 1)/(α T s + 1),
  α = (1 − sin φm)/(1 + sin φm), T = 1/(ωc √α), Kc = √α K0 ("paper" rule) or
  Kc = √α I ωc² ("textbook" rule, design inertia I);
* LQR: u = K1 (θd − θ) + K2 (θ̇d − θ̇), K = R⁻¹ Bᵀ P from scipy's
  ``solve_continuous_are`` with A = [[0, 1], [0, 0]], B = [0, 1/I]ᵀ;
* MRAC: e = θ − θd, s = ė + λ e, v = θ̈d − 2λ ė − λ² e, u = Î v, dÎ/dt = −γ v s,
  Î(0) = design inertia;
* twisting: u = −μ |e2|^ε sign(e2) − ν |e1|^(ε/(2−ε)) sign(e1);
* PID (gains given, as Drake's PidController takes them):
  u = kp (θd − θ) + kd (θ̇d − θ̇) + ki c, c' = θd − θ, c(0) = 0.

How it is integrated:

* in error coordinates y = [e, ė, c, ∫e², ∫u²] (c: the lead's state, Î or
  the PID's integral),
  which keeps the small tracking error to full relative precision;
* piecewise over [0, tf/2] and [tf/2, tf], each piece with its own
  polynomial, so the switches of θ̈d are exact and one-sided limits at the
  piece ends are available;
* with friction, the sign discontinuity at θ̇ = 0 is handled by events:
  a joint whose velocity reaches zero while |u| ≤ Fc + Fs sticks
  (θ̇ ≡ 0, the Filippov solution that any fixed-step scheme chatters
  around) until |u| exceeds Fc + Fs;
* two passes: a first at rtol 1e-8 measures each state's magnitude, the
  second uses absolute tolerances ``rtol`` × those magnitudes;
* max |u| over the dense output of every segment on a grid at most
  ``max_grid_step`` apart, including both ends of each segment (the
  one-sided limits at tf/2 and tf), then refined by a bounded scalar search
  around the largest grid value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_are
from scipy.optimize import minimize_scalar

CONTROLLERS = ("lead", "lqr", "mrac", "twisting", "pid")


@dataclasses.dataclass(frozen=True)
class Case:
    """One closed-loop run.

    Attributes:
        controller: "lead", "lqr", "mrac", "twisting" or "pid".
        gains: controller parameters —
            lead: phase_lead_deg, crossover (rad/s), and gain K0 (N·m/rad)
                for rule "paper" or rule="textbook";
            lqr: q1, q2, r;  mrac: gamma, lam;  twisting: mu, nu, epsilon;
            pid: kp, ki, kd.
        plant_inertia: true I (kg·m²).
        design_inertia: the controller's I (kg·m²).
        theta_0, theta_f: rad;  t_f: s.
        friction: (Fc, Fs, Fv, θ̇s, β), already scaled, or None.
    """

    controller: str
    gains: Mapping[str, float]
    plant_inertia: float
    design_inertia: float
    theta_0: float = 0.0
    theta_f: float = math.pi / 2
    t_f: float = 1.0
    friction: tuple[float, float, float, float, float] | None = None


@dataclasses.dataclass(frozen=True)
class Metrics:
    ise: float          # ∫e² dt over [0, tf] (rad²·s)
    joule: float        # ∫u² dt (N²·m²·s)
    max_torque: float   # max |u| (N·m)
    final_error: float  # e(tf) (rad)
    segments: int       # solve_ivp calls in the final pass
    nfev: int           # right-hand-side evaluations in the final pass


# ---------------------------------------------------------------- designs ---

def lead_coefficients(phase_lead_deg: float, crossover: float, *, gain: float | None = None,
                      design_inertia: float | None = None) -> tuple[float, float, float]:
    """(Kc, T, α) of Gc(s) = Kc (T s + 1)/(α T s + 1).

    With ``gain`` (K0) the paper's rule Kc = √α K0; with ``design_inertia``
    the textbook rule Kc = √α I ωc² (|Gc/(I s²)| = 1 at ωc).
    """
    sin_phi = math.sin(math.radians(phase_lead_deg))
    alpha = (1.0 - sin_phi) / (1.0 + sin_phi)
    T = 1.0 / (crossover * math.sqrt(alpha))
    if (gain is None) == (design_inertia is None):
        raise ValueError("give exactly one of gain (paper rule) or design_inertia (textbook rule)")
    k0 = gain if gain is not None else design_inertia * crossover**2
    return math.sqrt(alpha) * k0, T, alpha


def lqr_gain(q1: float, q2: float, r: float, inertia: float) -> np.ndarray:
    """K = R⁻¹ Bᵀ P for the double integrator of inertia ``inertia``."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0 / inertia]])
    P = solve_continuous_are(A, B, np.diag([q1, q2]), np.array([[r]]))
    return (B.T @ P / r).reshape(2)


def signed_power(x, p):
    """|x|^p sign(x), 0 at x = 0 (also for p = 0); works on arrays."""
    x = np.asarray(x, dtype=float)
    return np.sign(x) * np.abs(x) ** p


# ------------------------------------------------------------ the closed loop ---

class _Loop:
    """Right-hand side, control law and friction of one Case."""

    def __init__(self, case: Case):
        if case.controller not in CONTROLLERS:
            raise ValueError(f"unknown controller {case.controller!r}")
        self.case = case
        self.I = float(case.plant_inertia)
        self.D = case.theta_f - case.theta_0
        self.a = 4.0 * self.D / case.t_f**2
        g = dict(case.gains)
        c = case.controller
        if c == "lead":
            if g.get("rule", "paper") == "paper":
                kc, T, alpha = lead_coefficients(g["phase_lead_deg"], g["crossover"],
                                                 gain=g["gain"])
            else:
                kc, T, alpha = lead_coefficients(g["phase_lead_deg"], g["crossover"],
                                                 design_inertia=case.design_inertia)
            # Gc = b1 + (b0 − b1 a0)/(s + a0) with b1 = Kc/α (the feedthrough), b0 = Kc/(αT)
            # and a0 = 1/(αT) (the pole); state c: c' = −a0 c + bx (θd − θ), u = c + b1 (θd − θ).
            self.b1 = kc / alpha
            self.a0 = 1.0 / (alpha * T)
            self.bx = kc / (alpha * T) - self.b1 * self.a0
        elif c == "lqr":
            self.K = lqr_gain(g["q1"], g["q2"], g["r"], case.design_inertia)
        elif c == "mrac":
            self.gamma, self.lam = float(g["gamma"]), float(g["lam"])
        elif c == "pid":
            self.kp, self.ki, self.kd = float(g["kp"]), float(g["ki"]), float(g["kd"])
        else:
            self.mu, self.nu, self.eps = float(g["mu"]), float(g["nu"]), float(g["epsilon"])
            self.p1 = self.eps / (2.0 - self.eps)
        if case.friction is None:
            self.friction = None
            self.f_static = 0.0
        else:
            self.friction = tuple(float(v) for v in case.friction)
            self.f_static = self.friction[0] + self.friction[1]

    # The reference on piece k (0: [0, tf/2], 1: [tf/2, tf]), one-sided at the ends.
    def desired(self, t, piece):
        c = self.case
        t = np.asarray(t, dtype=float)
        if piece == 0:
            return c.theta_0 + 0.5 * self.a * t * t, self.a * t, self.a + 0.0 * t
        r = c.t_f - t
        return c.theta_f - 0.5 * self.a * r * r, self.a * r, -self.a + 0.0 * t

    def control(self, t, y, piece):
        """u (N·m) at state y = [e, ė, c, ...]; vectorised over columns."""
        e, ed, xc = y[0], y[1], y[2]
        name = self.case.controller
        if name == "lead":
            return xc + self.b1 * (-e)
        if name == "lqr":
            return -self.K[0] * e - self.K[1] * ed
        if name == "mrac":
            acc = self.desired(t, piece)[2]
            return xc * (acc - 2.0 * self.lam * ed - self.lam**2 * e)
        if name == "pid":
            return -self.kp * e - self.kd * ed + self.ki * xc
        return -self.mu * signed_power(ed, self.eps) - self.nu * signed_power(e, self.p1)

    def velocity(self, t, y, piece):
        return self.desired(t, piece)[1] + y[1]

    def rhs(self, piece, mode):
        """The right-hand side on one piece in one friction mode, in plain floats."""
        c = self.case
        a = self.a if piece == 0 else -self.a
        t_f, inv_I, name = c.t_f, 1.0 / self.I, c.controller
        fr = self.friction

        def law(t, e, ed, xc):
            """(u, dc/dt)."""
            if name == "lead":
                return xc - self.b1 * e, -self.a0 * xc - self.bx * e
            if name == "lqr":
                return -self.K[0] * e - self.K[1] * ed, 0.0
            if name == "mrac":
                lam = self.lam
                v = a - 2.0 * lam * ed - lam * lam * e
                return xc * v, -self.gamma * v * (ed + lam * e)
            if name == "pid":
                return -self.kp * e - self.kd * ed + self.ki * xc, -e
            u = 0.0
            if ed != 0.0:
                u -= self.mu * math.copysign(abs(ed) ** self.eps, ed)
            if e != 0.0:
                u -= self.nu * math.copysign(abs(e) ** self.p1, e)
            return u, 0.0

        def f(t, y):
            e, ed, xc = float(y[0]), float(y[1]), float(y[2])
            u, xc_dot = law(t, e, ed, xc)
            if mode == 0:
                theta_ddot = 0.0     # stuck: static friction balances u
            elif fr is None:
                theta_ddot = u * inv_I
            else:
                v = (a * t if piece == 0 else -a * (t_f - t)) + ed
                fc, fs, fv, vs, beta = fr
                tau_f = mode * (fc + fs * math.exp(-abs(v / vs) ** beta)) + fv * v
                theta_ddot = (u - tau_f) * inv_I
            return [ed, theta_ddot - a, xc_dot, e * e, u * u]
        return f

    def jacobian(self, piece, mode):
        """∂f/∂y of ``rhs`` for the implicit methods (Radau, BDF).

        scipy's finite-difference Jacobian overflows on the columns that feed
        nothing back (∫e², ∫u²), so the implicit methods get this one. The
        twisting law's infinite slopes at zero error are capped (the Jacobian
        only steers the Newton iteration, not the accuracy).
        """
        c = self.case
        a = self.a if piece == 0 else -self.a
        name, inv_I, fr = c.controller, 1.0 / self.I, self.friction

        def jac(t, y):
            e, ed, xc = float(y[0]), float(y[1]), float(y[2])
            J = np.zeros((5, 5))
            du = np.zeros(3)        # ∂u/∂[e, ė, c]
            if name == "lead":
                u = xc - self.b1 * e
                du[:] = (-self.b1, 0.0, 1.0)
                J[2, 0], J[2, 2] = -self.bx, -self.a0
            elif name == "lqr":
                u = -self.K[0] * e - self.K[1] * ed
                du[:] = (-self.K[0], -self.K[1], 0.0)
            elif name == "mrac":
                lam = self.lam
                v = a - 2.0 * lam * ed - lam * lam * e
                s = ed + lam * e
                u = xc * v
                du[:] = (-xc * lam * lam, -2.0 * xc * lam, v)
                J[2, 0] = -self.gamma * (-lam * lam * s + v * lam)
                J[2, 1] = -self.gamma * (-2.0 * lam * s + v)
            elif name == "pid":
                u = -self.kp * e - self.kd * ed + self.ki * xc
                du[:] = (-self.kp, -self.kd, self.ki)
                J[2, 0] = -1.0
            else:
                u = (-self.mu * math.copysign(abs(ed) ** self.eps, ed) if ed else 0.0) \
                    - (self.nu * math.copysign(abs(e) ** self.p1, e) if e else 0.0)
                du[0] = -self.nu * self.p1 * max(abs(e), 1e-12) ** (self.p1 - 1.0)
                du[1] = -self.mu * self.eps * max(abs(ed), 1e-12) ** (self.eps - 1.0)
            J[0, 1] = 1.0
            if mode != 0:
                J[1, :3] = du * inv_I
                if fr is not None:
                    _fc, fs, fv, vs, beta = fr
                    v = (a * t if piece == 0 else -a * (c.t_f - t)) + ed
                    r = abs(v / vs)
                    slope = fv - mode * fs * math.exp(-r**beta) * beta * (
                        r ** (beta - 1.0) if r > 0 else 0.0) / vs * math.copysign(1.0, v)
                    J[1, 1] -= slope * inv_I
            J[3, 0] = 2.0 * e
            J[4, :3] = 2.0 * u * du
            return J
        return jac

    def initial_mode(self, t, y, piece):
        if self.friction is None:
            return 1
        v = self.velocity(t, y, piece)
        if v != 0.0:
            return 1 if v > 0 else -1
        u = float(self.control(t, y, piece))
        return 0 if abs(u) <= self.f_static else (1 if u > 0 else -1)


def _integrate(loop: _Loop, rtol: float, atol: np.ndarray, method: str, max_grid_step: float,
               max_segments: int = 1000):
    """One pass over [0, tf].

    Returns (final y, max |u|, max |y_i| over the dense grid, segments, nfev).
    """
    case = loop.case
    y = np.array([0.0, 0.0, case.design_inertia if case.controller == "mrac" else 0.0, 0.0, 0.0])
    peak, y_peak, segments, nfev = 0.0, np.abs(y), 0, 0
    bounds = ((0.0, 0.5 * case.t_f), (0.5 * case.t_f, case.t_f))
    for piece, (t0, t1) in enumerate(bounds):
        t, forced_mode = t0, None
        while True:
            if segments >= max_segments:
                raise RuntimeError(f"reference: more than {max_segments} segments (chattering?)")
            mode = loop.initial_mode(t, y, piece) if forced_mode is None else forced_mode
            forced_mode = None
            events = None
            if loop.friction is not None:
                if mode == 0:
                    def event(tt, yy, piece=piece):
                        return abs(float(loop.control(tt, yy, piece))) - loop.f_static
                    event.direction = 1
                else:
                    def event(tt, yy, piece=piece):
                        return loop.velocity(tt, yy, piece)
                    event.direction = -mode
                event.terminal = True
                events = [event]
            options = ({} if method in ("RK45", "RK23", "DOP853")
                       else {"jac": loop.jacobian(piece, mode)})
            sol = solve_ivp(loop.rhs(piece, mode), (t, t1), y, method=method, rtol=rtol,
                            atol=atol, dense_output=True, events=events, **options)
            if sol.status < 0:
                raise RuntimeError(f"reference: solve_ivp failed: {sol.message}")
            segments += 1
            nfev += sol.nfev
            t_end = float(sol.t[-1])
            u_max, y_max = _peaks(loop, sol.sol, t, t_end, piece, max_grid_step)
            peak, y_peak = max(peak, u_max), np.maximum(y_peak, y_max)
            y = sol.y[:, -1].copy()
            if sol.status == 1 and t_end < t1:
                if mode == 0:
                    # |u| reached Fc + Fs: the joint breaks away in the direction of u.
                    forced_mode = 1 if float(loop.control(t_end, y, piece)) > 0 else -1
                else:
                    # The joint came to rest: make θ̇ exactly zero; initial_mode then
                    # decides between sticking and reversing.
                    y[1] = -float(loop.desired(t_end, piece)[1])
                t = t_end
                continue
            break
    return y, peak, y_peak, segments, nfev


def _peaks(loop: _Loop, dense, t0: float, t1: float, piece: int, max_grid_step: float):
    """max |u| and max |y_i| of one segment's dense output, ends included."""
    if t1 <= t0:
        y0 = dense(t0)
        return abs(float(loop.control(t0, y0, piece))), np.abs(y0)
    n = max(3, math.ceil((t1 - t0) / max_grid_step) + 1)
    ts = np.linspace(t0, t1, n)
    ys = dense(ts)
    u = np.abs(loop.control(ts, ys, piece))
    k = int(np.argmax(u))
    best = float(u[k])
    if 0 < k < n - 1:
        res = minimize_scalar(lambda tt: -abs(float(loop.control(tt, dense(tt), piece))),
                              bounds=(ts[k - 1], ts[k + 1]), method="bounded",
                              options={"xatol": 1e-13 * max(1.0, t1)})
        best = max(best, -float(res.fun))
    return best, np.max(np.abs(ys), axis=1)


def simulate_reference(case: Case, *, rtol: float = 1e-11, method: str = "DOP853",
                       max_grid_step: float = 1e-5) -> Metrics:
    """Metrics of ``case`` over [0, tf], to about ``rtol``."""
    loop = _Loop(case)
    u_scale = max(abs(case.plant_inertia * loop.a), 1e-12)
    c_scale = case.design_inertia if case.controller == "mrac" else u_scale
    rough = np.array([max(abs(loop.D), 1e-6) * 1e-4, max(abs(loop.a) * case.t_f, 1e-6) * 1e-4,
                      c_scale, 1e-12, u_scale**2 * case.t_f])
    y, _, y_peak, _, _ = _integrate(loop, 1e-8, 1e-8 * rough, method, max_grid_step)
    # Absolute tolerances from the magnitudes the first pass saw.
    scale = np.maximum(y_peak, 1e-300)
    y, peak, _, segments, nfev = _integrate(loop, rtol, rtol * scale, method, max_grid_step)
    return Metrics(ise=float(y[3]), joule=float(y[4]), max_torque=peak,
                   final_error=float(y[0]), segments=segments, nfev=nfev)
