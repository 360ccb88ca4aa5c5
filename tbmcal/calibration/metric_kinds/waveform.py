"""Metric ``waveform``: NRMSE = RMS(sim − meas)/RMS(meas) per sensor, sample by sample.

Needs a log and a measured excitation (the signals must be in phase); the least-squares
residuals are the weighted sample residuals (one block per sensor and condition), the table
shows both RMS values. ``auto`` first searches the logs' FRF and modes.
"""

from __future__ import annotations

from ..targets import Metric, Targets

METRIC = Metric(
    name="waveform",
    targets=Targets,
    caption="RMS of the compared signals; error = normalised RMS error of the waveform in %",
    waveform=True,
    smooth_first=True,
)
