"""Robustness at scale: ``decoupled sweep``.

A sweep runs controllers on the same grid points and Monte Carlo samples of
any parameters — of one decoupled joint (many runs integrated in one Drake
simulation, :mod:`decoupled.sweep.batch`) or of a multibody arm with a
payload (:mod:`decoupled.sweep.arm`) — on local processes or a Dask cluster,
into a Parquet table with one row per run (:mod:`decoupled.sweep.table`),
written chunk by chunk and resumable (:mod:`decoupled.sweep.runner`), and
robustness figures drawn from that table (:func:`decoupled.sweep.figures.draw_figures`,
which the command calls)::

    from decoupled.sweep import SweepSpec, check_spec, read_results, run_sweep

    checked = check_spec(SweepSpec(
        controllers=["lqr", "mrac"], samples=1000, seed=0,
        parameters={"plant_inertia": "uniform:0.3:0.7", "design_inertia": 0.4,
                    "friction_scale": 1.0}))
    run_sweep(checked, "results/mc", workers=2)
    table = read_results("results/mc")   # a pyarrow Table (.to_pandas() needs pandas)

    from decoupled.sweep.figures import draw_figures
    draw_figures("results/mc")            # results/mc/figures/*.png
"""

from decoupled.sweep.runner import run_sweep
from decoupled.sweep.spec import SweepSpec, check_spec, load_spec
from decoupled.sweep.table import read_results

__all__ = ["SweepSpec", "check_spec", "load_spec", "read_results", "run_sweep"]
