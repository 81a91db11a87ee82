"""Graphviz pictures of the closed loops.

``loop_graphviz`` gives the DOT source of a loop's Drake ``Diagram``
(``GetGraphvizString``); ``render`` turns it into SVG and PNG with Graphviz's
``dot`` when that program is installed (Debian/Ubuntu: ``apt install
graphviz``; macOS: ``brew install graphviz``). Without ``dot`` only the DOT
source is written, and the caller is told so.
"""

from __future__ import annotations

import contextlib
import re
import shutil
import subprocess
from pathlib import Path

from decoupled.errors import DecoupledError
from decoupled.fileio import atomic_path, write_text


def paper_loop(controller: str, robot: str = "2r", friction_scale: float = 1.0):
    """The ``JointLoop`` of the paper's ``controller`` on ``robot``'s joint
    ("2r" or "kr16"; the paper's "3r" arm names are accepted too)."""
    from decoupled.controllers import build_controller
    from decoupled.loop import JointLoop
    from decoupled.scenarios import PAPER_PROFILE, arm
    from decoupled.systems.friction import friction_from_scale

    a = arm(robot)
    loop = JointLoop(build_controller(a.controller(controller), a.design_inertia),
                     plant_inertia=a.design_inertia, profile=PAPER_PROFILE,
                     friction=friction_from_scale(friction_scale))
    loop.set_name(f"{controller}_loop")
    return loop


# Drake names graph nodes after each system's process-wide id (``s42``,
# ``cluster42diagram``...), which depends on what was built before.
_SYSTEM_ID = re.compile(r"(digraph _|clusters?|\bs)(\d+)"
                        r"(?=diagram\b|subsystems\b|out\b|in\b|\b| \{)")


def loop_graphviz(loop) -> str:
    """DOT source of ``loop`` with every nested diagram expanded.

    System ids are renumbered in order of appearance and each run of edges is
    sorted (Drake emits them in memory order), so the same loop gives the same
    text in any process and the committed ``diagrams/`` stay stable.
    """
    ids: dict[str, int] = {}

    def renumber(match):
        number = ids.setdefault(match.group(2), len(ids) + 1)
        return f"{match.group(1)}{number}"

    lines = _SYSTEM_ID.sub(renumber, loop.GetGraphvizString()).split("\n")
    out, edges = [], []
    for line in lines:
        if " -> " in line:
            edges.append(line)
            continue
        out += sorted(edges) + [line]
        edges = []
    return "\n".join(out + sorted(edges))


def dot_available() -> bool:
    return shutil.which("dot") is not None


#: What ``dot`` renders for ``decoupled diagram --out FILE``.
RENDERED_SUFFIXES = (".svg", ".png", ".pdf")


def render_file(dot_source: str, path: Path) -> Path:
    """Renders ``dot_source`` into ``path`` (its suffix, one of
    RENDERED_SUFFIXES, picks the format) with ``dot``, atomically. Raises
    DecoupledError if dot fails."""
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    with atomic_path(path) as tmp:
        done = subprocess.run(["dot", f"-T{fmt}", "-o", str(tmp)], input=dot_source,
                              text=True, capture_output=True)
        if done.returncode != 0:
            raise DecoupledError(f"graphviz dot failed on {path}: {done.stderr.strip()}")
    return path


def render(dot_source: str, stem: Path, formats=("svg", "png")) -> list[Path]:
    """Writes ``stem``.dot and, if ``dot`` is installed, ``stem``.<format> for each
    format. Returns the files written."""
    stem = Path(stem)
    written = [write_text(stem.with_suffix(".dot"), dot_source)]
    if not dot_available():
        return written
    targets = [stem.with_suffix(f".{fmt}") for fmt in formats]
    # One dot process lays the graph out once and writes every format.
    with contextlib.ExitStack() as stack:
        temporary = [stack.enter_context(atomic_path(target)) for target in targets]
        command = ["dot"]
        for fmt, tmp in zip(formats, temporary, strict=True):
            command += [f"-T{fmt}", "-o", str(tmp)]
        done = subprocess.run(command, input=dot_source, text=True, capture_output=True)
        if done.returncode != 0:
            raise DecoupledError(f"graphviz dot failed on {stem}: {done.stderr.strip()}")
    return written + targets
