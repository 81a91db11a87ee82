"""The paper's figures, drawn from our own computations.

File names carry the paper's figure numbers (``fig07_lead_2r_tracking.png``...).
"""

from __future__ import annotations

import math

import numpy as np

from decoupled.plotting import DEG, plt, save, torque_figure, tracking_figure
from decoupled.scenarios import PAPER_PROFILE, arm
from decoupled.systems.friction import StribeckParameters
from decoupled.systems.lead import loop_margins

#: Paper figure numbers of the per-run figures, by (controller, robot).
RUN_FIGURES = {
    ("lead", "2r"): (7, 8),
    ("lead", "3r"): (9, 10),
    ("lqr", "2r"): (11, 12),
    ("lqr", "3r"): (13, 14),
    ("mrac", "2r"): (16, 18),
    ("mrac", "3r"): (17, 19),
    ("twisting", "2r"): (20, 22),
    ("twisting", "3r"): (21, 23),
}
DEVIATION_FIGURES = {"2r": 24, "3r": 25}

CONTROLLER_TITLES = {"lead": "lead compensator (φm = 70°)", "lqr": "LQR",
                     "mrac": "MRAC", "twisting": "modified twisting"}


def figure_name(number: int, what: str) -> str:
    return f"fig{number:02d}_{what}.png"


def draw_run_figures(trace, *, controller: str, robot: str, plant_inertia: float,
                     design_inertia: float, friction_scale: float, folder) -> list[str]:
    """Tracking and torque figures of one run; returns the file names."""
    tracking_no, torque_no = RUN_FIGURES[(controller, robot)]
    conditions = f"I = {plant_inertia:g} kg·m²"
    if design_inertia != plant_inertia:
        conditions += f", designed for {design_inertia:g}"
    if friction_scale:
        conditions += f", friction × {friction_scale:g}"
    where = f"decoupled {robot.upper()} ({conditions})"
    ideal = PAPER_PROFILE.torque(plant_inertia, trace.time)
    names = [figure_name(tracking_no, f"{controller}_{robot}_tracking"),
             figure_name(torque_no, f"{controller}_{robot}_torque")]
    save(tracking_figure(trace, title=f"Fig. {tracking_no}: {CONTROLLER_TITLES[controller]}, "
                         f"trajectory tracking\n{where}"), folder / names[0])
    save(torque_figure(trace, ideal_torque=ideal,
                       title=f"Fig. {torque_no}: {CONTROLLER_TITLES[controller]}, torque\n{where}"),
         folder / names[1])
    return names


def draw_deviation_figure(trace, deviation, *, robot: str, folder) -> str:
    """Figs. 24–25: actuator torque minus ideal torque, with the window used."""
    number = DEVIATION_FIGURES[robot]
    fig, ax = plt.subplots(figsize=(7, 3.8), constrained_layout=True)
    ax.plot(trace.time, deviation.difference, lw=1.0, color="tab:purple",
            label="τ − I·θ̈d")
    for start, end in deviation.windows:
        ax.axvspan(start, end, color="tab:orange", alpha=0.12)
    ax.axhline(deviation.value, color="k", lw=0.8, ls=":",
               label=f"max |τ − I·θ̈d| after the rise = {deviation.value:.4g} N·m")
    ax.axhline(-deviation.value, color="k", lw=0.8, ls=":")
    span = 4 * deviation.value
    ax.set_ylim(-span, span)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("torque difference (N·m)")
    ax.set_title(f"Fig. {number}: modified twisting, actuator minus ideal torque\n"
                 f"decoupled {robot.upper()} (shaded: after the rise time)", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, alpha=0.3)
    name = figure_name(number, f"twisting_{robot}_torque_deviation")
    save(fig, folder / name)
    return name


def draw_profile(folder) -> str:
    """Fig. 5: the bang-bang profile of eq. (18)."""
    p = PAPER_PROFILE
    t = np.linspace(-0.05 * p.t_f, 1.1 * p.t_f, 1201)
    t = np.sort(np.concatenate([t, np.array(p.switch_times) - 1e-9, [0.0 - 1e-9]]))
    theta, theta_dot, theta_ddot = p.sample(t)
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True, constrained_layout=True)
    axes[0].plot(t, theta * DEG)
    axes[0].set_ylabel("θd (deg)")
    axes[1].plot(t, theta_dot, color="tab:orange")
    axes[1].set_ylabel("θ̇d (rad/s)")
    axes[2].plot(t, theta_ddot, color="tab:green")
    axes[2].set_ylabel("θ̈d (rad/s²)")
    axes[2].set_xlabel("time (s)")
    axes[0].set_title(f"Fig. 5: bang-bang profile, eq. (18)\n{math.degrees(p.theta_0):g}° → "
                      f"{math.degrees(p.theta_f):g}° in {p.t_f:g} s, θ̈d = ±{p.acceleration:.4g} rad/s²",
                      fontsize=10)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    name = figure_name(5, "bang_bang_profile")
    save(fig, folder / name)
    return name


def draw_bode(folder, robot: str = "2r") -> str:
    """Fig. 6: Bode plot of Gc(s)/(I s²) at φm = 70°, real crossover and margin marked."""
    a = arm(robot)
    design = a.lead.design(a.design_inertia)
    inertia = a.design_inertia
    omega = np.logspace(0, 4, 800)
    loop = design.frequency_response(omega) / (inertia * (1j * omega) ** 2)
    magnitude = 20 * np.log10(np.abs(loop))
    phase = np.degrees(np.unwrap(np.angle(loop)))
    phase -= 360.0 * np.round((phase[0] + 180.0) / 360.0)  # start near −180°
    crossover, margin = loop_margins(design, inertia)
    fig, (ax_mag, ax_phase) = plt.subplots(2, 1, figsize=(7, 6), sharex=True,
                                           constrained_layout=True)
    ax_mag.semilogx(omega, magnitude)
    ax_mag.axhline(0, color="k", lw=0.8)
    ax_mag.set_ylabel("|L(jω)| (dB)")
    ax_phase.semilogx(omega, phase)
    ax_phase.axhline(-180, color="k", lw=0.8)
    ax_phase.set_ylabel("∠L(jω) (deg)")
    ax_phase.set_xlabel("ω (rad/s)")
    for ax in (ax_mag, ax_phase):
        ax.axvline(design.crossover, color="tab:gray", ls="--", lw=1.0,
                   label=f"paper's ωc = {design.crossover:g} rad/s (max lead {design.phase_lead_deg:g}°)")
        ax.axvline(crossover, color="tab:red", lw=1.2,
                   label=f"real crossover {crossover:.4g} rad/s")
        ax.grid(True, which="both", alpha=0.3)
    ax_phase.annotate(f"phase margin {margin:.3g}°", xy=(crossover, -180 + margin),
                      xytext=(crossover * 1.6, -180 + margin + 25),
                      arrowprops={"arrowstyle": "->"})
    ax_phase.plot([crossover, crossover], [-180, -180 + margin], color="tab:red", lw=3)
    ax_mag.legend(loc="lower left", fontsize=8)
    ax_mag.set_title(f"Fig. 6: open loop L(s) = Gc(s) / (I s²) of the paper's lead design\n"
                     f"φm = {design.phase_lead_deg:g}°, K0 = {design.gain:g} N·m/rad, "
                     f"I = {inertia:g} kg·m² ({robot.upper()})", fontsize=10)
    name = figure_name(6, f"lead_bode_{robot}")
    save(fig, folder / name)
    return name


def draw_friction(folder) -> str:
    """Fig. 15: the Stribeck friction curve of eq. (30), 2R coefficients."""
    friction = StribeckParameters()
    v = np.linspace(-40, 40, 2001)
    v = np.sort(np.concatenate([v, [-1e-9, 0.0, 1e-9]]))
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    ax.plot(v, friction.torque(v))
    ax.axhline(0, color="k", lw=0.6)
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("joint velocity θ̇ (rad/s)")
    ax.set_ylabel("friction torque τf (N·m)")
    ax.set_title("Fig. 15: Stribeck friction, eq. (30), 2R coefficients (3R: × 30)\n"
                 "the plant subtracts τf, so friction opposes motion", fontsize=10)
    ax.grid(True, alpha=0.3)
    name = figure_name(15, "friction_curve")
    save(fig, folder / name)
    return name
