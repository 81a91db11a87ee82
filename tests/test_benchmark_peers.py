"""The speed benchmark's rule for a peer's "reliable" tolerance.

benchmarks/speed.py compares simulate() with scipy at two tolerances per
method: the loosest that meets the error limit (picked knowing the answer)
and the loosest from which every tighter one meets it too. No timing here.
"""

import importlib.util
import pathlib
import sys

import pytest

_BENCHMARKS = pathlib.Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.fixture(scope="module")
def peer():
    sys.path.insert(0, str(_BENCHMARKS))   # scipy_peer imports its neighbour common
    try:
        spec = importlib.util.spec_from_file_location("scipy_peer", _BENCHMARKS / "scipy_peer.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(_BENCHMARKS))
    return module


def _scan(*errors):
    """A scan from loose to tight: None marks a failed solve."""
    return [{"rtol": 10.0 ** -(k + 2), "failed": "x"} if e is None else
            {"rtol": 10.0 ** -(k + 2), "largest_error": e, "errors": {}, "nfev": 10 * k}
            for k, e in enumerate(errors)]


@pytest.mark.parametrize("errors, reliable", [
    ((0.5, 1e-4, 2e-3, 1e-4, 1e-5), 1e-5),    # a lucky pass at 1e-3, a miss at 1e-4
    ((0.5, 1e-4, 1e-4, 1e-5), 1e-3),          # monotone: the loosest passing one
    ((1e-4, 1e-5), 1e-2),                     # every one passes
    ((1e-4, 1e-5, 5e-3), None),               # the tightest misses
    ((1e-4, None, 1e-5), 1e-4),               # a failed solve counts as a miss
    ((0.5, 1e-4, 1e-5, None), None),
])
def test_reliable_tolerance_is_the_loosest_of_the_passing_tail(peer, errors, reliable):
    chosen = peer.reliable_tolerance(_scan(*errors), 1e-3)
    assert (None if chosen is None else chosen["rtol"]) == pytest.approx(reliable)
