"""Optimizer ``random-search``: batches of uniform points in the unit cube, x0 first."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tbmcal._spec import option
from tbmcal.calibration.optimizers.base import Optimizer, OptimizerOptions, Start, guarded
from tbmcal.calibration.result import OptimizeResult
from tbmcal.value_rules import Rule


@dataclass(frozen=True, kw_only=True)
class RandomSearchOptions(OptimizerOptions):
    """batch: points drawn and evaluated together (one iteration)."""

    batch: int = option(8, Rule.COUNT)


class RandomSearch(Optimizer):
    """Seeded uniform random search (options: :class:`RandomSearchOptions`)."""

    name = "random-search"
    Options = RandomSearchOptions
    options: RandomSearchOptions

    def search(self, start: Start) -> OptimizeResult:
        tr = start.tracker(self.name)
        rng = np.random.default_rng(start.seed)

        def draw() -> tuple[int, str]:
            tr.evaluate(start.x0[None])
            while True:  # until the budget or the callback stops it
                tr.evaluate(rng.random((self.options.batch, tr.dim)))
                tr.iteration()

        status, message = guarded(tr, draw)
        return tr.result(status, message, self.name)
