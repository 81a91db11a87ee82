"""The results table: one row per run, its columns and their types.

Every run is a row, whatever became of it: ``status`` is "ok", "diverged"
(the loop blew up, or its final error exceeds 10 × the travel),
"unconverged" (the batched engine's step budget ran out before its metrics
settled: the finest numbers are kept), "invalid" (a parameter the run's
controller or reference refuses) or "failed" (the simulation failed), with
``reason`` in words. Columns (SI units):

* ``run``, ``controller``, ``point`` (grid point), ``sample`` (Monte Carlo draw);
* every parameter of the run, defaults filled in (see
  :mod:`decoupled.sweep.parameters`), and the controller's own, of the
  controllers in the sweep (null for another controller's rows);
* ``ise`` (rad²·s), ``joule`` (N²·m²·s), ``max_torque`` (N·m),
  ``final_error`` (rad); joint loop: ``ise_paper`` = ise / ``paper_step``
  (the paper's ISE column), ``step_error`` (the batched engine's estimate of
  its relative error); arm loop: per actuator ``ise_1``, ``joule_1``,
  ``max_torque_1``, ``final_error_1``, ... (the actuator map's order; the
  unnumbered ones are sums, the largest for max_torque) and ``warnings``
  (limits the run exceeded);
* ``steps`` (integrator steps), ``wall_time`` (s; a batched run's share of
  its batches), ``engine`` ("batched", "simulate" or "arm") and, for a run
  simulated by ``simulate``/``simulate_arm``, ``simulation_engine``: the
  engine that ran it ("native", "compiled"; see :mod:`decoupled.engines`).
"""

from __future__ import annotations

from decoupled.sweep import parameters as registry
from decoupled.sweep.spec import CheckedSpec

#: status values
STATUSES = ("ok", "diverged", "unconverged", "invalid", "failed")

_JOINT_PARAMETERS = ("plant_inertia", "design_inertia", "inertia_ratio", "friction_scale",
                     "theta_0", "theta_f", "tf")
_ARM_PARAMETERS = ("model", "payload_mass", "payload_x", "payload_y", "payload_z",
                   "payload_radius", "friction_scale", "theta_0", "theta_f", "tf")


def columns(checked: CheckedSpec, actuators: int = 0) -> list[tuple[str, str]]:
    """(name, type) of every column, type "int", "float" or "text"."""
    out = [("run", "int"), ("controller", "text"), ("point", "int"), ("sample", "int"),
           ("status", "text"), ("reason", "text")]
    table = registry.registry()
    names = _JOINT_PARAMETERS if checked.loop == "joint" else _ARM_PARAMETERS
    out += [(n, "text" if table[n].text else "float") for n in names]
    for p in table.values():
        if p.controller in checked.controllers:
            out.append((p.name, "text" if p.text else "float"))
    out += [("ise", "float"), ("joule", "float"), ("max_torque", "float"),
            ("final_error", "float")]
    if checked.loop == "joint":
        out += [("ise_paper", "float"), ("paper_step", "float"), ("step_error", "float")]
    else:
        for metric in ("ise", "joule", "max_torque", "final_error"):
            out += [(f"{metric}_{i}", "float") for i in range(1, actuators + 1)]
        out.append(("warnings", "text"))
    out += [("steps", "int"), ("wall_time", "float"), ("engine", "text"),
            ("simulation_engine", "text")]
    return out


def arrow_schema(column_types):
    import pyarrow as pa

    kinds = {"int": pa.int64(), "float": pa.float64(), "text": pa.string()}
    return pa.schema([(name, kinds[kind]) for name, kind in column_types])


def to_arrow(rows: list[dict], column_types):
    """``rows`` as a pyarrow Table with exactly these columns (missing -> null)."""
    import pyarrow as pa

    schema = arrow_schema(column_types)
    names = [name for name, _ in column_types]
    data = {name: [row.get(name) for row in rows] for name in names}
    return pa.Table.from_pydict(data, schema=schema)


def read_results(path):
    """The results table of a sweep (its folder or ``results.parquet``) as a
    pyarrow Table; ``.to_pandas()`` gives a DataFrame where pandas is installed."""
    from pathlib import Path

    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        path = path / "results.parquet"
    return pq.read_table(path)
