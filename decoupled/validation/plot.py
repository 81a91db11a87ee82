"""Figure of a validation: each actuator's tracking error and torque,
redesigned vs original arm (matplotlib, Agg backend, no display needed).

One column per actuator; top row e = φ − φd (deg), bottom row τφ (N·m).
Lines: the redesigned arm on the full dynamics (solid), its double-integrator
prediction (dashed; on a decoupled arm it lies on top), the original arm
(solid) and, on the torque row, the computed-torque baseline on the original
arm (dotted), which is the torque its exact inverse dynamics needs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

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
    from decoupled.plotting import plt, save

    v = validation
    n = len(v.decoupled.joints)
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n, 6.0), squeeze=False, sharex=True)
    d, c = v.decoupled.trace, v.coupled.trace
    ct = v.computed_torque.run.trace if v.computed_torque is not None else None
    for i in range(n):
        top, bottom = axes[0, i], axes[1, i]
        top.plot(c.time, np.degrees(c.error[i]), color="tab:red", lw=1.2,
                 label=f"original ({v.coupled.model})")
        top.plot(d.time, np.degrees(d.error[i]), color="tab:blue", lw=1.6,
                 label=f"redesigned ({v.decoupled.model})")
        bottom.plot(c.time, c.control[i], color="tab:red", lw=1.2, label="original")
        bottom.plot(d.time, d.control[i], color="tab:blue", lw=1.6, label="redesigned")
        prediction = v.prediction[i].trace
        if prediction is not None:
            top.plot(prediction.time, np.degrees(prediction.error), "k--", lw=0.9,
                     label="double integrator (prediction)")
            bottom.plot(prediction.time, prediction.control, "k--", lw=0.9,
                        label="double integrator")
        if ct is not None:
            bottom.plot(ct.time, ct.control[i], ":", color="tab:green", lw=1.4,
                        label="computed torque on original")
        top.set_title(f"actuator {i + 1}: {v.decoupled.joints[i].joint} | "
                      f"{v.coupled.joints[i].joint}", fontsize=9)
        top.set_ylabel("tracking error φ − φd (deg)")
        bottom.set_ylabel("actuator torque τφ (N·m)")
        bottom.set_xlabel("time (s)")
        for ax in (top, bottom):
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[1, 0].legend(fontsize=7, loc="best")
    targets = ", ".join(f"{math.degrees(x):g}" for x in v.decoupled_reference.targets)
    fig.suptitle(f"{v.robot}, {v.controller}: φ 0 → ({targets}) deg in "
                 f"{v.decoupled_reference.duration:g} s, gravity on", fontsize=11)
    fig.tight_layout()
    save(fig, path, dpi=120)
    return path
