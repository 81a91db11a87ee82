"""The paper's figures, drawn from our own computations.

File names carry the paper's figure numbers (``fig07_lead_2r_tracking.png``...).
Every draw function returns the file name; :func:`caption` gives the caption
that report.md prints under it: the paper's own caption (quoted) and what
ours shows, with its conditions.
"""

from __future__ import annotations

import math

import numpy as np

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

#: The paper's figure captions, as printed.
PAPER_CAPTIONS = {
    1: "2R spatial serial manipulator.",
    2: "3R spatial serial manipulator.",
    3: "Initial structure.",
    4: "With relocated actuators.",
    5: "\"Bang-bang\" profile used for generation of motion in the dynamically decoupled 2R "
       "spatial serial manipulator.",
    6: "Frequency domain response with 70° phase lead compensator.",
    7: "Trajectory tracking of lead compensator in the decoupled 2R spatial serial manipulator.",
    8: "Torque generation of lead compensator in the decoupled 2R spatial serial manipulator.",
    9: "Trajectory tracking of lead compensator in the decoupled 3R spatial serial manipulator.",
    10: "Torque generation of lead compensator in the decoupled 3R spatial serial manipulator.",
    11: "Trajectory tracking of LQR in the decoupled 2R manipulator.",
    12: "Torque generation of LQR in the decoupled 2R manipulator.",
    13: "Trajectory tracking of LQR in the decoupled 3R manipulator.",
    14: "Torque generation of LQR in the decoupled 3R manipulator.",
    15: "Joint friction curve.",
    16: "Trajectory tracking of MRAC in the decoupled 2R manipulator.",
    17: "Trajectory tracking of MRAC in the decoupled 3R manipulator.",
    18: "Torque generation of MRAC in the decoupled 2R manipulator.",
    19: "Torque generation of MRAC in the decoupled 3R manipulator.",
    20: "Trajectory tracking of modified twisting controller in the decoupled 2R manipulator.",
    21: "Trajectory tracking of modified twisting controller in the decoupled 3R manipulator.",
    22: "Torque generation of modified twisting controller in the decoupled 2R manipulator.",
    23: "Torque generation of modified twisting controller in the decoupled 3R manipulator.",
    24: "Difference between the actuator torque and the ideal torque in the decoupled 2R "
        "manipulator.",
    25: "Difference between the actuator torque and the ideal torque in the decoupled 3R "
        "manipulator.",
}


def figure_name(number: int, what: str) -> str:
    return f"fig{number:02d}_{what}.png"


def caption(number: int, ours: str) -> str:
    """The report's caption of figure ``number``: the paper's, then ours."""
    printed = PAPER_CAPTIONS.get(number)
    head = f"Fig. {number}. " + (f"Paper: “{printed}” " if printed else "")
    return head + "Ours: " + ours


def _run_conditions(*, plant_inertia: float, design_inertia: float,
                    friction_scale: float) -> str:
    conditions = f"I = {plant_inertia:g} kg·m²"
    if design_inertia != plant_inertia:
        conditions += f", designed for {design_inertia:g}"
    if friction_scale:
        conditions += f", friction × {friction_scale:g}"
    return conditions


def run_figure_captions(*, controller: str, robot: str, plant_inertia: float,
                        design_inertia: float, friction_scale: float) -> dict:
    """{file name: caption} of :func:`draw_run_figures`' two figures."""
    tracking_no, torque_no = RUN_FIGURES[(controller, robot)]
    where = (f"{CONTROLLER_TITLES[controller]} on the decoupled {robot.upper()} joint, "
             + _run_conditions(plant_inertia=plant_inertia, design_inertia=design_inertia,
                               friction_scale=friction_scale))
    return {
        figure_name(tracking_no, f"{controller}_{robot}_tracking"): caption(
            tracking_no, f"{where}: desired θd (dashed) and actual θ in deg, and the tracking "
            "error θ − θd in mrad, against time in s."),
        figure_name(torque_no, f"{controller}_{robot}_torque"): caption(
            torque_no, f"{where}: the actuator torque and the ideal I·θ̈d (dashed) in N·m."),
    }


def draw_run_figures(trace, *, controller: str, robot: str, plant_inertia: float,
                     design_inertia: float, friction_scale: float, folder) -> list[str]:
    """Tracking and torque figures of one run; returns the file names."""
    from decoupled.plotting import save, torque_figure, tracking_figure

    tracking_no, torque_no = RUN_FIGURES[(controller, robot)]
    conditions = _run_conditions(plant_inertia=plant_inertia, design_inertia=design_inertia,
                                 friction_scale=friction_scale)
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


def deviation_caption(robot: str, deviation) -> str:
    number = DEVIATION_FIGURES[robot]
    return caption(number, "τ − I·θ̈d of Table V's twisting run in N·m against time in s, "
                   f"the rises (grey) and the windows after them (orange) searched for the "
                   f"maximum, {deviation.value:.4g} N·m at t = {deviation.at_time:.4f} s (the "
                   "definitions are in the Section 4.2 table above); the spikes at the "
                   "switches are off the scale and marked with their values.")


def _clipped_peaks(time, values, limit):
    """(t, value) of the extreme sample in each run of |values| > limit."""
    outside = np.abs(values) > limit
    peaks, k = [], 0
    while k < len(values):
        if not outside[k]:
            k += 1
            continue
        end = k
        while end + 1 < len(values) and outside[end + 1]:
            end += 1
        i = k + int(np.argmax(np.abs(values[k:end + 1])))
        peaks.append((float(time[i]), float(values[i])))
        k = end + 1
    return peaks


def draw_deviation_figure(trace, deviation, *, robot: str, plant_inertia: float,
                          design_inertia: float, friction_scale: float, controller,
                          folder) -> str:
    """Figs. 24–25: actuator torque minus ideal torque over the motion (top)
    and close to each switch (bottom), where the rises (grey; a millisecond or
    so) end and the windows searched after them (orange) begin; the spikes
    beyond the scale are marked with their values; the run's conditions are in
    the title."""
    from decoupled.plotting import place_axes, plt, save, set_title

    number = DEVIATION_FIGURES[robot]
    t, difference = trace.time, deviation.difference
    fig = plt.figure(figsize=(7.8, 7.0))
    grid = fig.add_gridspec(2, 2, height_ratios=(1.5, 1))
    place_axes(fig, hspace=0.45, wspace=0.28, bottom=1.15)  # the legend goes below
    ax = fig.add_subplot(grid[0, :])
    zooms = [fig.add_subplot(grid[1, k]) for k in range(2)]
    span = 4 * deviation.value
    half_starts = (0.0, PAPER_PROFILE.switch_times[0])
    at = int(np.argmin(np.abs(t - deviation.at_time)))
    for axis in [ax] + zooms:
        axis.plot(t, difference, lw=1.0, color="tab:purple", label="τ − I·θ̈d")
        for k, (start, end) in enumerate(deviation.windows):
            rise_start = max(s for s in half_starts if s <= start)
            axis.axvspan(rise_start, start, color="0.5", alpha=0.35, lw=0,
                         label="rise (not searched)" if k == 0 else None)
            axis.axvspan(start, end, color="tab:orange", alpha=0.13, lw=0,
                         label="after the rise (searched)" if k == 0 else None)
        for level in (deviation.value, -deviation.value):
            axis.axhline(level, color="k", lw=0.8, ls=":")
        axis.plot([t[at]], [difference[at]], "o", color="k", ms=5,
                  label=f"max |τ − I·θ̈d| after the rise = {deviation.value:.4g} N·m "
                        f"(t = {deviation.at_time:.4f} s)")
        axis.set_ylim(-span, span)
        axis.grid(True, alpha=0.3)
    for k, (peak_t, peak) in enumerate(_clipped_peaks(t, difference, span)):
        edge = 0.93 * span * np.sign(peak)
        for axis in [ax] + zooms:
            axis.plot([peak_t], [edge], marker="^" if peak > 0 else "v", color="tab:red", ms=7,
                      ls="", label="spike beyond the scale" if k == 0 else None)
        ax.annotate(f"{peak:.3g} N·m at t = {peak_t:.3f} s", xy=(peak_t, edge),
                    xytext=(8, -12 if peak > 0 else 6), textcoords="offset points",
                    fontsize=7.5, color="tab:red")
    for axis, switch, (start, _) in zip(zooms, half_starts, deviation.windows):
        width = max(4 * (start - switch), 2e-3)
        axis.set_xlim(switch - 0.25 * width, switch + width)
        set_title(axis, f"close to t = {switch:g} s: rise {1e3 * (start - switch):.2g} ms",
                  fontsize=8.5)
        axis.set_xlabel("time (s)")
        axis.tick_params(labelsize=7.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("torque difference (N·m)")
    zooms[0].set_ylabel("torque difference (N·m)")
    conditions = _run_conditions(plant_inertia=plant_inertia, design_inertia=design_inertia,
                                 friction_scale=friction_scale)
    set_title(ax, f"Fig. {number}: modified twisting, actuator minus ideal torque, decoupled "
              f"{robot.upper()}\n{conditions}; μ = {controller.mu:g}, ν = {controller.nu:g}, "
              f"ε = {controller.epsilon:g}", fontsize=10)
    # Below the axes, where it can cover neither the curve nor the spikes' labels.
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=2, fontsize=7.5,
               bbox_to_anchor=(0.5, 0.01), frameon=False)
    name = figure_name(number, f"twisting_{robot}_torque_deviation")
    save(fig, folder / name)
    return name


def static_caption(key: str) -> str:
    """Caption of the static figure ``key`` ("profile", "bode" or "friction")."""
    if key == "profile":
        p = PAPER_PROFILE
        return caption(5, f"eq. (18) from {math.degrees(p.theta_0):g}° to "
                       f"{math.degrees(p.theta_f):g}° in {p.t_f:g} s: θd in deg, θ̇d in "
                       "rad/s and θ̈d in rad/s² against time in s.")
    if key == "bode":
        a = arm("2r")
        design = a.lead.design(a.design_inertia)
        crossover, margin = loop_margins(design, a.design_inertia)
        return caption(6, f"the open loop Gc(s)/(I s²) of the paper's design (φm = "
                       f"{design.phase_lead_deg:g}°, I = {a.design_inertia:g} kg·m²): the "
                       f"maximum lead sits at the paper's ωc = {design.crossover:g} rad/s, but "
                       f"the loop crosses 0 dB at {crossover:.4g} rad/s with {margin:.3g}° of "
                       "phase margin (finding 2).")
    if key == "friction":
        return caption(15, "eq. (30) with ref. [36]'s coefficients: friction torque in N·m "
                       "against joint velocity in rad/s; the speeds the paper's motion "
                       "reaches are shaded, and shown close up on the right.")
    raise KeyError(key)


def draw_profile(folder) -> str:
    """Fig. 5: the bang-bang profile of eq. (18)."""
    from decoupled.plotting import DEG, place_axes, plt, save, set_title

    p = PAPER_PROFILE
    t = np.linspace(-0.05 * p.t_f, 1.1 * p.t_f, 1201)
    t = np.sort(np.concatenate([t, np.array(p.switch_times) - 1e-9, [0.0 - 1e-9]]))
    theta, theta_dot, theta_ddot = p.sample(t)
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    place_axes(fig, hspace=0.1)
    axes[0].plot(t, theta * DEG)
    axes[0].set_ylabel("θd (deg)")
    axes[1].plot(t, theta_dot, color="tab:orange")
    axes[1].set_ylabel("θ̇d (rad/s)")
    axes[2].plot(t, theta_ddot, color="tab:green")
    axes[2].set_ylabel("θ̈d (rad/s²)")
    axes[2].set_xlabel("time (s)")
    set_title(axes[0], f"Fig. 5: bang-bang profile, eq. (18)\n{math.degrees(p.theta_0):g}° → "
              f"{math.degrees(p.theta_f):g}° in {p.t_f:g} s, θ̈d = ±{p.acceleration:.4g} rad/s²",
              fontsize=10)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    name = figure_name(5, "bang_bang_profile")
    save(fig, folder / name)
    return name


def draw_bode(folder, robot: str = "2r") -> str:
    """Fig. 6: Bode plot of Gc(s)/(I s²) at φm = 70°, real crossover and margin marked."""
    from decoupled.plotting import place_axes, plt, save, set_title

    a = arm(robot)
    design = a.lead.design(a.design_inertia)
    inertia = a.design_inertia
    omega = np.logspace(0, 4, 800)
    loop = design.frequency_response(omega) / (inertia * (1j * omega) ** 2)
    magnitude = 20 * np.log10(np.abs(loop))
    phase = np.degrees(np.unwrap(np.angle(loop)))
    phase -= 360.0 * np.round((phase[0] + 180.0) / 360.0)  # start near −180°
    crossover, margin = loop_margins(design, inertia)
    fig, (ax_mag, ax_phase) = plt.subplots(2, 1, figsize=(7, 6.4), sharex=True)
    place_axes(fig, hspace=0.08)
    ax_mag.semilogx(omega, magnitude, label="|L(jω)|")
    ax_mag.axhline(0, color="k", lw=0.8)
    ax_mag.set_ylabel("|L(jω)| (dB)")
    ax_phase.semilogx(omega, phase, label="∠L(jω)")
    ax_phase.axhline(-180, color="k", lw=0.8)
    ax_phase.set_ylabel("∠L(jω) (deg)")
    ax_phase.set_xlabel("ω (rad/s)")
    for ax in (ax_mag, ax_phase):
        ax.axvline(design.crossover, color="tab:gray", ls="--", lw=1.0,
                   label=f"paper's ωc = {design.crossover:g} rad/s (max lead "
                         f"{design.phase_lead_deg:g}°)")
        ax.axvline(crossover, color="tab:red", lw=1.0, ls="-.",
                   label=f"real crossover {crossover:.4g} rad/s")
        ax.grid(True, which="both", alpha=0.3)
    ax_mag.plot([crossover], [0.0], "o", color="tab:red", ms=5)
    # The margin as a dimension line beside the crossover, not on it.
    ax_phase.plot([crossover], [-180 + margin], "o", color="tab:red", ms=5,
                  label=f"phase margin {margin:.3g}° = 180° + ∠L(jωc)")
    beside = crossover * 1.45
    ax_phase.annotate("", xy=(beside, -180 + margin), xytext=(beside, -180),
                      arrowprops={"arrowstyle": "<->", "color": "tab:red", "lw": 1.0})
    ax_phase.plot([crossover, beside], [-180 + margin] * 2, color="tab:red", lw=0.6, ls=":")
    ax_phase.text(beside * 1.08, -180 + margin / 2, f"{margin:.3g}°", color="tab:red",
                  va="center", fontsize=9)
    ax_mag.legend(loc="lower left", fontsize=8)
    ax_phase.legend(loc="lower left", fontsize=8)
    set_title(ax_mag, f"Fig. 6: open loop L(s) = Gc(s) / (I s²) of the paper's lead design\n"
              f"φm = {design.phase_lead_deg:g}°, K0 = {design.gain:g} N·m/rad, "
              f"I = {inertia:g} kg·m² ({robot.upper()})", fontsize=10)
    name = figure_name(6, f"lead_bode_{robot}")
    save(fig, folder / name)
    return name


def draw_friction(folder) -> str:
    """Fig. 15: the Stribeck friction curve of eq. (30), 2R coefficients, with
    the speeds the paper's motion reaches marked (and a close-up of them)."""
    from decoupled.plotting import place_axes, plt, save, set_title

    friction = StribeckParameters()
    profile = PAPER_PROFILE
    speeds = profile.sample(np.linspace(0, profile.t_f, 2001))[1]
    low, high = float(min(speeds.min(), 0.0)), float(speeds.max())
    fig, (ax_all, ax_motion) = plt.subplots(1, 2, figsize=(9.5, 4.2), width_ratios=(1.6, 1))
    place_axes(fig, top=0.75, wspace=0.15)
    for ax, (v_min, v_max) in ((ax_all, (-40, 40)), (ax_motion, (low - 0.5, high + 1.0))):
        v = np.linspace(v_min, v_max, 2001)
        v = np.sort(np.concatenate([v, [-1e-9, 0.0, 1e-9]]))
        ax.plot(v, friction.torque(v), label="τf(θ̇)")
        ax.axvspan(low, high, color="tab:green", alpha=0.15, lw=0,
                   label=f"the motion's speeds: {low:g} to {high:.4g} rad/s")
        ax.axhline(0, color="k", lw=0.6)
        ax.axvline(0, color="k", lw=0.6)
        ax.set_xlabel("joint velocity θ̇ (rad/s)")
        ax.grid(True, alpha=0.3)
    ax_all.set_ylabel("friction torque τf (N·m)")
    ax_all.legend(loc="lower right", fontsize=8)
    set_title(ax_motion, "close-up: the motion's speeds", fontsize=9)
    fig.suptitle("Fig. 15: Stribeck friction, eq. (30), 2R coefficients (3R: × 30); the plant "
                 f"subtracts τf, so friction opposes motion\nthe paper's motion "
                 f"{math.degrees(profile.theta_0):g}° → {math.degrees(profile.theta_f):g}° in "
                 f"{profile.t_f:g} s reaches θ̇d = {high:.4g} rad/s (eq. 18)", fontsize=10)
    name = figure_name(15, "friction_curve")
    save(fig, folder / name)
    return name
