"""Metric ``rms``: the RMS of each sensor over the compared window; error (sim − meas)/meas.

The only metric that can compare published values (``targets.rms`` or ``targets.file``)
instead of a log.
"""

from __future__ import annotations

from ..targets import Metric, Targets


class RmsMetric(Metric):
    """The default comparison; it alone can compare published values instead of a log."""

    def accepts_published(self) -> bool:
        return True


METRIC = RmsMetric(
    name="rms",
    targets=Targets,
    caption="RMS values; error = (simulated − target) / target in %",
)
