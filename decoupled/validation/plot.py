"""Figure of a validation: each actuator's tracking error and torque,
redesigned vs original arm (matplotlib, Agg backend, no display needed).

One column per actuator; top row e = φ − φd (mrad, as in the one-joint
figures of :mod:`decoupled.plotting`), bottom row τφ (N·m).
Lines: the redesigned arm on the full dynamics (solid), its double-integrator
prediction (dashed; on a decoupled arm it lies on top), the original arm
(solid) and, on the torque row, the computed-torque baseline on the original
arm (dotted), which is the torque its exact inverse dynamics needs.
"""

from __future__ import annotations

import math
from pathlib import Path

from decoupled.fileio import FIGURE_SUFFIXES, check_output_path


def plot_validation(validation, path) -> Path:
    """Writes the figure to ``path`` (.png, .svg or .pdf; atomically) and
    returns the path. The predictions need traces: run
    :func:`~decoupled.validation.compare.validate` with ``record=True``.

    Raises InputError, before drawing anything, if ``path`` cannot be written
    (see :func:`decoupled.fileio.check_output_path`).
    """
    path = check_output_path(path, FIGURE_SUFFIXES)
    # Imported here so that importing this module does not load matplotlib;
    # decoupled.plotting selects the Agg backend before pyplot is imported.
    from decoupled.plotting import closed_on_error, plt, save

    v = validation
    n = len(v.redesigned.run.joints)
    height = 6.0 + LEGEND_ROW_HEIGHT * _legend_rows(v, n)
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n, height), squeeze=False, sharex=True)
    with closed_on_error(fig):
        d = v.redesigned.run.trace
        c = v.original.run.trace if v.original is not None else None
        ct = v.computed_torque.run.trace if v.computed_torque is not None else None
        for i in range(n):
            top, bottom = axes[0, i], axes[1, i]
            if c is not None:
                top.plot(c.time, c.error[i] * 1e3, color="tab:red", lw=1.2,
                         label=f"original ({v.original.model})")
                bottom.plot(c.time, c.control[i], color="tab:red", lw=1.2, label="original")
            top.plot(d.time, d.error[i] * 1e3, color="tab:blue", lw=1.6,
                     label=f"redesigned ({v.redesigned.model})")
            bottom.plot(d.time, d.control[i], color="tab:blue", lw=1.6, label="redesigned")
            prediction = v.redesigned.prediction[i].trace
            if prediction is not None:
                top.plot(prediction.time, prediction.error * 1e3, "k--", lw=0.9,
                         label="double integrator (prediction)")
                bottom.plot(prediction.time, prediction.control, "k--", lw=0.9,
                            label="double integrator")
            if ct is not None:
                bottom.plot(ct.time, ct.control[i], ":", color="tab:green", lw=1.4,
                            label="computed torque on original")
            title = f"actuator {i + 1}: {v.redesigned.run.joints[i].joint}"
            if v.original is not None:
                title += f" | {v.original.run.joints[i].joint}"
            top.set_title(title, fontsize=9)
            top.set_ylabel("tracking error φ − φd (mrad)")
            bottom.set_ylabel("actuator torque τφ (N·m)")
            bottom.set_xlabel("time (s)")
            for ax in (top, bottom):
                ax.grid(True, alpha=0.3)
        # One legend for every panel, below them all, where it covers no data.
        handles, labels = axes[0, 0].get_legend_handles_labels()
        if ct is not None:
            more, more_labels = axes[1, 0].get_legend_handles_labels()
            handles.append(more[-1])
            labels.append(more_labels[-1])
        rows = _legend_rows(v, n)
        fig.legend(handles, labels, loc="lower center", ncol=_legend_columns(v, n),
                   fontsize=8, frameon=False, bbox_to_anchor=(0.5, 0.0))
        ref = v.redesigned.reference
        initial = ", ".join(f"{math.degrees(x):g}" for x in ref.initial)
        targets = ", ".join(f"{math.degrees(x):g}" for x in ref.targets)
        fig.suptitle(f"{v.robot}, {v.controller}: φ ({initial}) → ({targets}) deg in "
                     f"{ref.duration:g} s, gravity on", fontsize=11)
        fig.tight_layout(rect=(0, LEGEND_ROW_HEIGHT * rows / height, 1, 1))
    save(fig, path, dpi=120)
    return path


LEGEND_ROW_HEIGHT = 0.28
"""Figure height (inches) a row of the legend below the panels takes."""


def _legend_entries(v) -> int:
    return (1 + (v.original is not None) + (v.redesigned.prediction[0].trace is not None)
            + (v.computed_torque is not None))


def _legend_columns(v, n: int) -> int:
    return min(_legend_entries(v), 2 * n)


def _legend_rows(v, n: int) -> int:
    return math.ceil(_legend_entries(v) / _legend_columns(v, n))
