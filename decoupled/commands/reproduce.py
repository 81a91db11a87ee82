"""``decoupled reproduce``: every table and figure of the paper, one command.

Writes DIR/tables.json, DIR/report.md, DIR/runs.json, DIR/figures/*.png and
DIR/diagrams/*. Exit status 0 if every row is within its tolerance, 1 if not
(the rows are named), 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "reproduce", help="reproduce every table and figure of the paper",
        description="Run every experiment of the paper and write tables.json, report.md "
        "(paper | ours | difference, and the findings), figures/ and diagrams/ into DIR.")
    parser.add_argument("--out", default="results", metavar="DIR",
                        help="output folder (default results/)")
    parser.add_argument("--jobs", type=int, metavar="N",
                        help="worker processes (default: the CPUs available)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


def run(args) -> int:
    from decoupled.diagrams import dot_available
    from decoupled.errors import InputError
    from decoupled.fileio import make_folder, write_text
    from decoupled.reproduction.report import (
        build_report,
        build_tables,
        compared_rows,
        outside_tolerance,
        to_json,
    )
    from decoupled.reproduction.runner import default_workers, plan, run_all

    start = time.perf_counter()
    if not str(args.out).strip():
        raise InputError("--out needs a folder name, got an empty one")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder")
    workers = default_workers() if args.jobs is None else args.jobs
    if workers < 1:
        raise InputError(f"--jobs must be at least 1, got {workers}")
    for folder in (out, out / "figures", out / "diagrams"):
        make_folder(folder)

    tasks = plan()
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    say(f"decoupled reproduce: {len(tasks)} tasks on {workers} worker(s) into {out}/")
    rendered = dot_available()
    if not rendered:
        say("  Graphviz's `dot` not found: the loop diagrams are written as DOT sources only "
            "(apt install graphviz to render them as SVG/PNG)")

    def progress(done, total, task, seconds):
        say(f"  [{done:2d}/{total}] {task.label} ({seconds:.2f} s)")

    results = run_all(tasks, out, workers=workers, progress=progress)
    document, records = build_tables(results)
    extras = {t.key: results[t.key][1] for t in tasks if t.kind == "run"}
    figures = sorted(f for _, payload in results.values() for f in payload.get("figures", []))
    captions = {k: v for _, payload in results.values()
                for k, v in payload.get("captions", {}).items()}
    diagrams = sorted(f for _, payload in results.values() for f in payload.get("files", []))
    wall = time.perf_counter() - start
    report = build_report(document, records, extras, figures=figures, diagrams=diagrams,
                          wall_time=wall, workers=workers, captions=captions,
                          diagrams_rendered=rendered)
    runs = {key: {"seconds": seconds, **payload} for key, (seconds, payload) in results.items()}
    write_text(out / "runs.json", json.dumps(runs, indent=2, ensure_ascii=False, default=list))
    write_text(out / "tables.json", to_json(document))
    write_text(out / "report.md", report)

    failing = outside_tolerance(document)
    total = compared_rows(document)
    say(f"wrote {out / 'tables.json'}, {out / 'report.md'}, {len(figures)} figures, "
        f"{len(diagrams)} diagram files" + ("" if rendered else " (DOT sources only)"))
    say(f"{total - len(failing)} of {total} rows within tolerance; "
        f"total wall time {time.perf_counter() - start:.1f} s")
    for line in failing:
        print(f"outside tolerance: {line}", file=sys.stderr)
    return 1 if failing else 0
