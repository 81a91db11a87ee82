"""The paper's Figs. 1–4 (the arms) and the overview picture, drawn from the
bundled URDFs with :mod:`decoupled.visualization.drawing`.

Fig. 1 is the 2R arm before and after mass redistribution, Fig. 2 the
KR 16's kinematics (joint axes, links, Table I's centres of mass), Fig. 3 the
KR 16 as built and Fig. 4 the redesign with its relocated third motor. The
overview puts the original and redesigned KR 16 beside their tracking errors
under the same per-joint lead compensator (the closed loops of ``decoupled
validate``, built with its public ``build_decoupled_loop`` and ``simulate_arm``).
"""

from __future__ import annotations

import numpy as np

from decoupled.integration import Integration
from decoupled.reproduction.figures import caption, figure_name

#: Configurations drawn (deg): enough of every joint turned to show the arm in 3-D.
POSE_2R = (30.0, 30.0)
POSE_KR16 = (30.0, 35.0, -60.0)

#: (elevation, azimuth) in deg for Fig. 4: from the side of the belt and motor 3.
FIG4_VIEW = (25.0, 125.0)

_NAMES = {1: "2r_arm", 2: "kr16_kinematics", 3: "kr16_initial", 4: "kr16_relocated"}
OVERVIEW_NAME = "overview_kr16.png"
CONTROLLER_NAMES = {"lead": "lead compensator", "lqr": "LQR", "mrac": "MRAC",
                    "twisting": "modified twisting controller"}


def _pose_text(pose) -> str:
    return "q = (" + ", ".join(f"{v:g}°" for v in pose) + ")"


def _panel(model: str, pose, title: str = "", shapes: bool = True):
    from decoupled.visualization.drawing import Panel
    from decoupled.visualization.scene import ArmScene

    scene = ArmScene(model)
    mass = scene.moving_mass()
    return Panel(scene, scene.positions_from_degrees(pose),
                 f"{title or scene.name}\n{scene.name}, moving mass {mass:.4g} kg", shapes)


def arm_figure_caption(number: int) -> str:
    if number == 1:
        return caption(1, f"our 2R arm before (2r_coupled: the arm bolted to the hub's side) "
                       f"and after (2r_decoupled: arm centred, steel counterweights in blue) "
                       f"mass redistribution, at {_pose_text(POSE_2R)}; after it, link 2's "
                       "centre of mass sits at the axes' intersection (gravity balanced) and "
                       "Ix2 = Iy2.")
    if number == 2:
        return caption(2, f"the KUKA KR 16 R1610 supporting structure as a 3R spatial arm at "
                       f"{_pose_text(POSE_KR16)}: its joint axes (A1 vertical, A2 ∥ A3 "
                       "horizontal), the links as lines between the joints, and Table I's "
                       "centres of mass.")
    if number == 3:
        return caption(3, "kr16_original: Table I's links drawn as the solid cylinders with "
                       "their mass and inertia (orange), motors 2 and 3 on joints 2 and 3; "
                       "gravity-loaded and coupled.")
    if number == 4:
        return caption(4, "kr16_decoupled: motor 3 moved onto joint 2's axis, driving link 3's "
                       "absolute angle φ3 = q2 + q3 through a belt (light grey); a pair of "
                       "steel counterweights beside each of links 2 and 3 (blue) balances "
                       "gravity and satisfies eqs. (12)–(13).")
    raise KeyError(number)


def draw_arm_figure(number: int, folder) -> str:
    """Fig. ``number`` (1–4) into ``folder``; returns the file name."""
    from decoupled.visualization.drawing import DEFAULT_VIEW, draw_arms

    name = figure_name(number, _NAMES[number])
    if number == 1:
        panels = [_panel("2r_coupled", POSE_2R, "before redistribution"),
                  _panel("2r_decoupled", POSE_2R, "after redistribution")]
        title = "Fig. 1: the 2R spatial serial manipulator"
    elif number == 2:
        panels = [_panel("kr16_original", POSE_KR16, "kinematics", shapes=False)]
        title = "Fig. 2: the KR 16 as a 3R spatial serial manipulator"
    elif number == 3:
        panels = [_panel("kr16_original", POSE_KR16, "initial structure")]
        title = "Fig. 3: KR 16, initial structure (Table I)"
    else:
        panels = [_panel("kr16_decoupled", POSE_KR16, "relocated actuator, counterweights")]
        title = "Fig. 4: KR 16 with the relocated actuator (seen from motor 3's side)"
    pose = POSE_2R if number == 1 else POSE_KR16
    draw_arms(panels, path=folder / name, title=f"{title}\n{_pose_text(pose)}",
              view=FIG4_VIEW if number == 4 else DEFAULT_VIEW)
    return name


OVERVIEW_CONTROLLER = "lead"

#: The overview's integrator: a figure's accuracy. RK3 at 1e-4 takes half the
#: steps of the lead compensator's default (1e-5) and draws the same curves:
#: they differ from a run at 1e-8 by about 1e-4 of their range, far below a
#: line's width (tests/test_reproduction.py holds them to 1e-3 of it).
OVERVIEW_INTEGRATION = Integration("runge_kutta3", 1e-4)


def overview_caption() -> str:
    integration = OVERVIEW_INTEGRATION
    return ("The project in one picture: the KUKA KR 16 as built (left) and redesigned for "
            "control (middle: counterweights in blue, motor 3 on joint 2's axis), and the "
            "tracking errors of the same per-joint lead compensator (the paper's φm = 70° "
            "design, redesigned for each actuator's inertia) on each, closed around the full "
            "multibody dynamics (right; the loops of `decoupled validate --robot kr16 "
            f"--controller lead`, integrated with {integration.scheme} at accuracy "
            f"{integration.accuracy:g}, a figure's accuracy: validate's tighter default "
            "draws the same curves). On the redesign the three actuators' "
            "errors coincide: each is the same double-integrator loop. On the original, gravity "
            "and coupling make joints 2 and 3 lag and sag (no integral action holds them).")


def overview_trace(loop):
    """The overview's run of an arm loop (:data:`OVERVIEW_INTEGRATION`)."""
    from decoupled.validation import simulate_arm

    return simulate_arm(loop=loop, config=OVERVIEW_INTEGRATION.config()).trace


def draw_overview(folder, controller: str = OVERVIEW_CONTROLLER) -> str:
    """The README's first picture: original and redesigned KR 16 and their
    per-actuator tracking errors under the same controller."""
    from decoupled.plotting import plt, save, set_title
    from decoupled.validation import build_decoupled_loop
    from decoupled.visualization.drawing import draw_arm, legend_handles, set_equal_limits

    panels = [_panel("kr16_original", POSE_KR16, "original (Table I)"),
              _panel("kr16_decoupled", POSE_KR16, "redesigned for control")]
    traces = {}
    for label, model, coupled in (("original", "kr16_original", True),
                                  ("redesigned", "kr16_decoupled", False)):
        loop = build_decoupled_loop(model, controller, gains="3r", allow_coupled=coupled)
        traces[label] = overview_trace(loop)
    fig = plt.figure(figsize=(14, 5.0))
    grid = fig.add_gridspec(1, 3, width_ratios=(1, 1, 1.3))
    points = []
    axes = []
    for i, panel in enumerate(panels):
        ax = fig.add_subplot(grid[0, i], projection="3d", computed_zorder=False)
        points += draw_arm(ax, panel)
        axes.append(ax)
    for ax in axes:
        set_equal_limits(ax, np.vstack(points))
    ax = fig.add_subplot(grid[0, 2])
    colours = ("tab:blue", "tab:orange", "tab:green")
    for label, style in (("original", "--"), ("redesigned", "-")):
        trace = traces[label]
        error = (trace.phi - trace.phi_desired) * 1e3
        for j, row in enumerate(error):
            ax.plot(trace.time, row, ls=style, color=colours[j], lw=1.4,
                    label=f"{label}, actuator {j + 1}")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tracking error φ − φd (mrad)")
    set_title(ax, f"same {CONTROLLER_NAMES.get(controller, controller)} on every actuator, "
              "0 → 90° in 1 s, full dynamics\nsolid: redesigned (all three coincide); "
              "dashed: original", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="best")
    fig.legend(handles=legend_handles(panels), loc="lower center", ncol=4, fontsize=7.5,
               frameon=False)
    fig.suptitle("decoupled: redesign a manipulator's mass distribution so that simple "
                 "per-joint controllers track (KUKA KR 16, "
                 f"{_pose_text(POSE_KR16)})", fontsize=11)
    fig.subplots_adjust(left=0.0, right=0.985, top=0.86, bottom=0.16, wspace=0.12)
    save(fig, folder / OVERVIEW_NAME)
    return OVERVIEW_NAME
