"""The runs of a sweep: grid points crossed with Monte Carlo samples, per controller.

Runs are numbered in a fixed order — controller (the spec's order), then
grid point (the product of the grids that apply to that controller, the
first grid varying slowest), then sample — so that any range of run numbers
can be rebuilt anywhere from the spec alone (a resumed sweep, a worker).

Each random parameter is drawn from its own stream, seeded by the spec's
seed and the parameter's name: sample k has the same value for every
controller and grid point (paired comparisons), and adding or removing a
parameter does not change the others' draws.
"""

from __future__ import annotations

import itertools
import zlib

import numpy as np

from decoupled.sweep.spec import CheckedSpec


def parameter_stream(seed: int, name: str) -> np.random.Generator:
    """The random stream of parameter ``name`` under ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(
        seed, spawn_key=(zlib.crc32(name.encode("utf-8")),)))


class SweepDesign:
    """Every run of ``checked``: :attr:`total` runs, :meth:`rows` of any range.

    A row is a dict: ``run``, ``controller``, ``point`` (grid point index
    within the controller), ``sample`` (Monte Carlo index), and each given
    parameter's value (fixed, grid point or draw), keyed by name.
    """

    def __init__(self, checked: CheckedSpec):
        self.checked = checked
        self.samples = checked.samples
        self._draws = {a.name: a.distribution.sample(parameter_stream(checked.spec.seed, a.name),
                                                     self.samples)
                       for a in checked.axes if a.random}
        self._blocks = []
        start = 0
        for controller in checked.controllers:
            grids = [a for a in checked.axes if a.grid and a.applies_to(controller)]
            points = list(itertools.product(*(a.distribution.points() for a in grids)))
            # A controller that no random parameter applies to would run the same
            # numbers `samples` times over: once is its whole Monte Carlo.
            samples = self.samples if any(a.random and a.applies_to(controller)
                                          for a in checked.axes) else 1
            self._blocks.append((controller, start, grids, points, samples))
            start += len(points) * samples
        self.total = start

    def controller_ranges(self) -> list[tuple[str, int, int]]:
        """(controller, first run, one past its last run), in run order."""
        return [(controller, offset, offset + len(points) * samples)
                for controller, offset, _, points, samples in self._blocks]

    def grid_names(self, controller: str) -> list[str]:
        return next([a.name for a in b[2]] for b in self._blocks if b[0] == controller)

    def rows(self, start: int = 0, stop: int | None = None) -> list[dict]:
        """Rows of runs start .. stop − 1."""
        stop = self.total if stop is None else min(stop, self.total)
        out = []
        for controller, offset, grids, points, samples in self._blocks:
            end = offset + len(points) * samples
            fixed = {a.name: a.value for a in self.checked.axes
                     if a.distribution is None and a.applies_to(controller)}
            random = [name for name in self._draws
                      if self.checked.axis(name).applies_to(controller)]
            for run in range(max(start, offset), min(stop, end)):
                point, sample = divmod(run - offset, samples)
                row = {"run": run, "controller": controller, "point": point, "sample": sample,
                       **fixed}
                row.update({a.name: v for a, v in zip(grids, points[point], strict=True)})
                row.update({name: float(self._draws[name][sample]) for name in random})
                out.append(row)
        return out
