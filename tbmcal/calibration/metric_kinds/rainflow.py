"""Metric ``rainflow``: rainflow-interval statistics (after [C], docs/references.md).

The signal is cut into intervals of ``rainflow.interval_s``; the features are the mean over
the intervals of the interval peak and of the interval mean amplitude, each compared by its
relative error. Suited to logs with impacts that dominate the peaks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._spec import option
from ...value_rules import Rule
from ..targets import Metric, Targets

FEATURES = ("interval_peak", "interval_mean_amplitude")


@dataclass(frozen=True, kw_only=True)
class RainflowOptions:
    """``targets.rainflow``: the interval length (s)."""

    interval_s: float = option(1.0, Rule.POSITIVE)


@dataclass(frozen=True, kw_only=True)
class RainflowTargets(Targets):
    """``targets:`` of metric rainflow."""

    rainflow: RainflowOptions = option(kind=RainflowOptions, factory=RainflowOptions)


class RainflowMetric(Metric):
    """The interval statistics of each sensor as its features (FEATURES)."""

    def features(self, targets: Targets, x: np.ndarray, fs: float) -> np.ndarray:
        from ..metrics import rainflow_interval_stats

        assert isinstance(targets, RainflowTargets)
        st = rainflow_interval_stats(x, fs, interval_s=targets.rainflow.interval_s)
        return np.stack([st.peak_mean, st.amplitude_mean], axis=-1)

    def labels(self, targets: Targets) -> list[str]:
        return list(FEATURES)


METRIC = RainflowMetric(
    name="rainflow",
    targets=RainflowTargets,
    caption="rainflow features; error = relative error in %",
)
