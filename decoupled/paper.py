"""The numbers printed in the seed paper, kept for comparison only.

``data/paper_tables.json`` is a verbatim copy of the paper's tables and
parameters (see ``REPRODUCTION.md`` in the paper's folder for what they encode).
Nothing in the toolkit computes a result from these tables: they are the
"paper" column next to "ours".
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
