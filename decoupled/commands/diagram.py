"""``decoupled diagram``: the Graphviz picture of one controller's closed loop."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from decoupled.commands.options import add_controller_argument, add_robot_argument


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "diagram", help="draw a closed loop's Drake Diagram with Graphviz",
        description="Write the Graphviz (DOT) source of the closed loop of one controller "
        "on the paper's joint, with every subsystem expanded, and render it to SVG and PNG "
        "when Graphviz's `dot` is installed (apt install graphviz).")
    add_controller_argument(parser, required=True,
                            help="the controller whose closed loop to draw")
    add_robot_argument(parser, default="2r",
                       help="whose joint and paper gains: 2r (default) or kr16")
    parser.add_argument("--friction-scale", type=float, default=0.0, metavar="X",
                        help="Stribeck friction as a multiple of the paper's 2R "
                        "coefficients, as in simulate: 0 = none (default: the loop has no "
                        "friction system), 1 = 2R, 30 = the paper's 3R; above 0 the loop "
                        "has a StribeckFriction block (the repository's diagrams/ use 1)")
    parser.add_argument("--out", metavar="FILE",
                        help="FILE.dot: write the DOT source and, with dot installed, "
                        "FILE.svg and FILE.png beside it; FILE.svg, FILE.png or FILE.pdf: "
                        "render that file (needs dot); without --out the DOT source goes "
                        "to stdout")
    return parser


def _check_out(out: str) -> Path:
    """The --out path, or InputError before any work if it cannot be written."""
    from decoupled.diagrams import RENDERED_SUFFIXES, dot_available
    from decoupled.errors import InputError
    from decoupled.fileio import check_output_path

    path = check_output_path(out, (".dot",) + RENDERED_SUFFIXES)
    if path.suffix.lower() != ".dot" and not dot_available():
        raise InputError(f"cannot write {path}: rendering needs Graphviz's `dot`, which is "
                         f"not installed (apt install graphviz); --out "
                         f"{path.with_suffix('.dot')} writes the DOT source")
    return path


def run(args) -> int:
    from decoupled.diagrams import dot_available, loop_graphviz, paper_loop, render, render_file

    out = None if args.out is None else _check_out(args.out)
    source = loop_graphviz(paper_loop(args.controller, args.robot, args.friction_scale))
    if out is None:
        sys.stdout.write(source)
        return 0
    if out.suffix.lower() != ".dot":
        print(f"wrote {render_file(source, out)}")
        return 0
    for path in render(source, out):
        print(f"wrote {path}")
    if not dot_available():
        print("graphviz `dot` not found: wrote the DOT source only "
              "(install it with `apt install graphviz` to render SVG/PNG)")
    return 0
