"""The numbers printed in the seed paper, kept for comparison only.

``data/paper_tables.json`` is a verbatim copy of the paper's tables and
parameters (``docs/REPRODUCTION.md`` says what they encode).
The printed results are only ever the "paper" column next to "ours"; of the
parameters, the trajectory defines ``scenarios.PAPER_PROFILE`` and Table I is
design input to the KR 16 models.
"""

from __future__ import annotations

import functools
import json
from importlib import resources


@functools.cache
def _load() -> dict:
    text = resources.files("decoupled").joinpath("data/paper_tables.json").read_text()
    return json.loads(text)


def tables() -> dict:
    """All tables of the paper, keyed as in ``paper_tables.json``."""
    return {k: v for k, v in _load().items() if k not in ("_about", "parameters")}


def parameters() -> dict:
    """The paper's printed parameters (trajectory, gains, friction, Table I)."""
    return _load()["parameters"]
