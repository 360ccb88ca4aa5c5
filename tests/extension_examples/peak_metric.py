"""Metric ``peak``: the largest absolute value of each sensor's signal; relative error."""

from __future__ import annotations

import numpy as np

from tbmcal.calibration.targets import Metric, Targets


class PeakMetric(Metric):
    """One feature per sensor: max |x| over the compared window."""

    def features(self, targets: Targets, x: np.ndarray, fs: float) -> np.ndarray:
        return np.max(np.abs(x), axis=1)[:, None]


METRIC = PeakMetric(name="peak", targets=Targets, caption="peak values; error = relative error %")
