"""Figures of one joint's run: tracking and torque over time.

Uses matplotlib's non-interactive Agg backend; every figure is written
atomically (see :mod:`decoupled.fileio`).
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from decoupled.fileio import atomic_path  # noqa: E402


def save(fig, path, dpi: int = 120):
    """Saves ``fig`` to ``path`` atomically and closes it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def plot_tracking(trace, *, title: str, path, ideal_torque=None):
    """Angle (deg), tracking error (mrad) and torque (N·m) against time (s).

    ``ideal_torque``, if given, is I·θ̈d at ``trace.time`` (N·m), drawn dashed.
    """
    fig, (ax_angle, ax_error, ax_torque) = plt.subplots(
        3, 1, figsize=(7, 7.5), sharex=True, constrained_layout=True)
    deg = 180.0 / math.pi
    ax_angle.plot(trace.time, trace.theta_desired * deg, "k--", lw=1.2, label="desired θd")
    ax_angle.plot(trace.time, trace.theta * deg, lw=1.4, label="actual θ")
    ax_angle.set_ylabel("angle (deg)")
    ax_angle.legend(loc="lower right")
    ax_angle.set_title(title)
    ax_error.plot(trace.time, trace.error * 1e3, color="tab:red", lw=1.2)
    ax_error.set_ylabel("error θ − θd (mrad)")
    ax_torque.plot(trace.time, trace.control, color="tab:green", lw=1.4, label="actuator τ")
    if ideal_torque is not None:
        ax_torque.plot(trace.time, ideal_torque, "k--", lw=1.0, label="ideal I·θ̈d")
    ax_torque.set_ylabel("torque (N·m)")
    ax_torque.set_xlabel("time (s)")
    ax_torque.legend(loc="upper right")
    for ax in (ax_angle, ax_error, ax_torque):
        ax.grid(True, alpha=0.3)
    save(fig, path)
