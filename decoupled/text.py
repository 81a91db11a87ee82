"""Numbers and parameter sets as text for people (summaries, reports)."""

from __future__ import annotations


def value(v, digits: int = 6) -> str:
    """A float to ``digits`` significant digits, a list in brackets, anything else as is."""
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value(x, digits) for x in v) + "]"
    return str(v)


def items(values: dict, digits: int = 6) -> str:
    """``{"kp": 2.0, "K": [1, 2]}`` -> "kp = 2, K = [1, 2]"."""
    return ", ".join(f"{k} = {value(v, digits)}" for k, v in values.items())
