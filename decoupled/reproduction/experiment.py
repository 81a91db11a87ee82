"""Running one group of the paper's experiments on its own.

The scripts in ``experiments/`` call :func:`main` with the tables (and extra
runs and figures) they reproduce; it runs those tasks exactly as
``decoupled reproduce`` does and prints paper | ours | difference.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from decoupled.errors import InputError
from decoupled.fileio import make_folder
from decoupled.reproduction import findings, report
from decoupled.reproduction.runner import default_workers, plan, run_all


def main(*, name: str, description: str, tables=(), extras=(), figures=(), argv=None) -> int:
    """Runs the rows of ``tables``, the runs in ``extras`` and the static
    ``figures`` (task keys), writes figures into --out, prints the tables
    (for Table V also the torque deviation and the twisting integrator study).
    Exit status 0 if every row is within tolerance, 1 if not."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", default=f"results/{name}", metavar="DIR",
                        help=f"folder for the figures (default results/{name})")
    parser.add_argument("--jobs", type=int, default=default_workers(), metavar="N")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    out = Path(args.out)
    try:
        make_folder(out / "figures")
    except InputError as e:
        parser.error(str(e))
    planned = plan()
    unknown = sorted((set(extras) | set(figures)) - {t.key for t in planned})
    if unknown:  # a script out of step with the plan: say so, not a KeyError at the end
        raise ValueError(f"{name}: no such task: {', '.join(unknown)}")
    tasks = [t for t in planned if (t.kind == "row" and t.row.table in tables)
             or t.key in extras or t.key in figures]
    start = time.perf_counter()
    results = run_all(tasks, out, workers=args.jobs)
    all_ok = True
    for table in tables:
        title, header, fields = report.TABLE_TITLES[table]
        records = [report.row_record(t.row, results[t.key][1]) for t in tasks
                   if t.kind == "row" and t.row.table == table]
        all_ok &= all(r["within_tolerance"] for r in records)
        print(f"\n{title} (ISE in the paper's convention, ∫e²dt / h; Joule N²·m²·s; MT N·m)")
        print("\n".join(report.metric_table(records, header, fields)))
    if "table5_friction" in tables:
        records = {t.key: report.run_record(t.row, results[t.key][1])
                   for t in tasks if t.kind == "row"}
        print("\nSection 4.2: max |τ − I·θ̈d| after the rise time (defined in report.md)")
        for row in report.deviation_records(records):
            print(f"  {row['robot']}: paper {row['paper']['value']:g} N·m, ours {row['value']:.4g} "
                  f"N·m ({100 * row['relative_difference']['value']:+.1f} %); with the ideal "
                  f"torque including friction {row['value_ideal_with_friction']:.4g} N·m")
        runs = {k: results[k][1] for k in extras}
        if any(k.startswith("twisting_") for k in runs):
            print("\nTwisting: how the metrics move with the integrator")
            print("\n".join(findings.twisting_integrators(records, runs)))
    drawn = sorted(f for _, payload in results.values() for f in payload.get("figures", []))
    print(f"\n{len(tasks)} runs in {time.perf_counter() - start:.1f} s; "
          f"{len(drawn)} figures in {out / 'figures'}/")
    return 0 if all_ok else 1
