"""The README's account of the reproduction (rows within tolerance, the largest
differences per table, Tables IV and V in full), rewritten from a run.

Usage: python experiments/readme_tables.py [RESULTS_DIR]
(default: runs `decoupled reproduce` into a temporary folder first). Writes the
block between the README's ``reproduce-summary`` markers; tests/test_reproduction.py
fails when the README and a fresh run disagree.
"""

import argparse
import json
import sys
import tempfile
from pathlib import Path

from decoupled.cli import main as decoupled
from decoupled.fileio import write_text
from decoupled.reproduction.report import summary_markdown

README = Path(__file__).resolve().parent.parent / "README.md"
BEGIN, END = "<!-- reproduce-summary: begin -->", "<!-- reproduce-summary: end -->"


def replace_block(text: str, block: str) -> str:
    """``text`` with the part between the markers replaced by ``block``."""
    head, found, rest = text.partition(BEGIN)
    _, found_end, tail = rest.partition(END)
    if not (found and found_end):
        raise ValueError(f"README.md has no {BEGIN} … {END} block")
    return f"{head}{BEGIN}\n{block}\n{END}{tail}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="?", metavar="RESULTS_DIR",
                        help="a `decoupled reproduce` output folder")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as work:
        results = Path(args.results or work)
        if args.results is None and decoupled(["reproduce", "--out", work, "--quiet"]):
            return 1
        document = json.loads((results / "tables.json").read_text())
    write_text(README, replace_block(README.read_text(), summary_markdown(document)))
    print(f"wrote the reproduction summary into {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
