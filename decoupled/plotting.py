"""Figures of one joint's run: tracking and torque over time.

Uses matplotlib's non-interactive Agg backend; every figure is written
atomically (see :mod:`decoupled.fileio`).
"""

from __future__ import annotations

import contextlib
import functools
import math
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from decoupled.fileio import atomic_path

DEG = 180.0 / math.pi


def place_axes(fig, *, left=0.85, right=0.2, top=0.6, bottom=0.55, hspace=0.25, wspace=0.3):
    """Fixed margins (inches) instead of a layout engine: matplotlib's
    constrained layout measures every text several times and costs as much as
    drawing the figure. ``top`` leaves room for a two-line title."""
    width, height = fig.get_size_inches()
    fig.subplots_adjust(left=left / width, right=1 - right / width, top=1 - top / height,
                        bottom=bottom / height, hspace=hspace, wspace=wspace)


def set_title(ax, text: str, **kwargs) -> None:
    """``ax.set_title`` at a fixed height, just above the axes: placed
    automatically, matplotlib measures every tick label of the figure to lift
    the title over any at the top (there are none here), a quarter of the
    time it takes to draw a figure."""
    ax.set_title(text, y=1.0, **kwargs)


def save(fig, path, dpi: int = 110):
    """Saves ``fig`` to ``path`` atomically and closes it (also when saving fails).

    A character that the font lacks (e.g. in a name from the user's URDF) is
    drawn as a box, not reported as a warning."""
    try:
        with atomic_path(path) as tmp, warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r"Glyph \d+ .* missing from")
            # zlib level 3 instead of PIL's 6: 40 % less time encoding, files 8 % larger.
            extra = {"pil_kwargs": {"compress_level": 3}} \
                if str(path).lower().endswith(".png") else {}
            fig.savefig(tmp, dpi=dpi, **extra)
    finally:
        plt.close(fig)


def closes_its_figures_on_error(draw):
    """Decorates a function that creates figures: if it raises, the figures it
    created are closed (as :func:`closed_on_error` does for one figure)."""
    @functools.wraps(draw)
    def wrapper(*args, **kwargs):
        before = set(plt.get_fignums())
        try:
            return draw(*args, **kwargs)
        except BaseException:
            for number in set(plt.get_fignums()) - before:
                plt.close(number)
            raise
    return wrapper


@contextlib.contextmanager
def closed_on_error(fig):
    """Closes ``fig`` if drawing it fails, so that no figure outlives an error."""
    try:
        yield fig
    except BaseException:
        plt.close(fig)
        raise


def _finish(ax, xlabel=True):
    ax.grid(True, alpha=0.3)
    if xlabel:
        ax.set_xlabel("time (s)")


def _draw_tracking(ax_angle, ax_error, trace):
    ax_angle.plot(trace.time, trace.theta_desired * DEG, "k--", lw=1.2, label="desired θd")
    ax_angle.plot(trace.time, trace.theta * DEG, lw=1.4, alpha=0.85, label="actual θ")
    ax_angle.set_ylabel("joint angle (deg)")
    ax_angle.legend(loc="lower right")
    ax_error.plot(trace.time, trace.error * 1e3, color="tab:red", lw=1.2)
    ax_error.set_ylabel("θ − θd (mrad)")
    _finish(ax_angle, xlabel=False)


def _draw_torque(ax, trace, ideal_torque):
    if ideal_torque is not None:
        ax.plot(trace.time, ideal_torque, "k--", lw=1.0, label="ideal I·θ̈d")
    ax.plot(trace.time, trace.control, color="tab:green", lw=1.4, label="actuator τ")
    ax.set_ylabel("torque (N·m)")
    ax.legend(loc="upper right")


def tracking_figure(trace, *, title: str):
    """Desired and actual angle (deg) above the tracking error θ − θd (mrad)."""
    fig, (ax_angle, ax_error) = plt.subplots(2, 1, figsize=(7, 5), sharex=True,
                                             height_ratios=(2, 1))
    place_axes(fig, hspace=0.08)
    _draw_tracking(ax_angle, ax_error, trace)
    set_title(ax_angle, title, fontsize=10)
    _finish(ax_error)
    return fig


def torque_figure(trace, *, title: str, ideal_torque=None):
    """Actuator torque (N·m) and, if given, the ideal I·θ̈d at ``trace.time``."""
    fig, ax = plt.subplots(figsize=(7, 3.8))
    place_axes(fig)
    _draw_torque(ax, trace, ideal_torque)
    set_title(ax, title, fontsize=10)
    _finish(ax)
    return fig


def plot_tracking(trace, *, title: str, path, ideal_torque=None):
    """Angle (deg), tracking error (mrad) and torque (N·m) against time (s), one file.

    ``ideal_torque``, if given, is I·θ̈d at ``trace.time`` (N·m), drawn dashed.
    """
    lines = title.count("\n") + 1
    fig, (ax_angle, ax_error, ax_torque) = plt.subplots(
        3, 1, figsize=(7, 7.5 + 0.15 * max(lines - 2, 0)), sharex=True)
    place_axes(fig, hspace=0.08, top=0.35 + 0.15 * lines)
    _draw_tracking(ax_angle, ax_error, trace)
    set_title(ax_angle, title, fontsize=10 if lines <= 2 else 8.5)
    _draw_torque(ax_torque, trace, ideal_torque)
    _finish(ax_error, xlabel=False)
    _finish(ax_torque)
    save(fig, path)
