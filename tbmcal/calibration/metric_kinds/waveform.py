"""Metric ``waveform``: NRMSE = RMS(sim − meas)/RMS(meas) per sensor, sample by sample.

Needs a log and a measured excitation (the signals must be in phase); the least-squares
residuals are the weighted sample residuals (one block per sensor and condition), the table
shows both RMS values. ``auto`` first searches the logs' FRF and modes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import ConfigError
from ..targets import LOG_STAND_INS, Metric, Targets

if TYPE_CHECKING:
    from ..condition import Condition


class WaveformMetric(Metric):
    """The errors are NRMSEs; the residuals the weighted samples, one block per sensor."""

    def check_conditions(self, conditions: Sequence[Condition], targets: Targets) -> None:
        if any(c.measured is None for c in conditions):
            raise ConfigError(
                f"metric {targets.metric} compares signals: it needs a measurement log, "
                "not published values",
                key="targets.metric",
            )

    def smooth_stand_ins(self) -> tuple[str, ...]:
        return LOG_STAND_INS

    def residual_blocks(self, conditions: Sequence[Condition]) -> list[int] | None:
        return [int(np.asarray(c.measured).shape[1]) for c in conditions for _ in c.sensors]

    def has_noise_floor(self) -> bool:
        return True

    def plots_errors(self) -> bool:
        return True

    def residual_count(self, condition: Condition) -> int:
        return int(np.asarray(condition.measured).size)

    def compare(
        self, targets: Targets, condition: Condition, x: np.ndarray, feats: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """NRMSE per sensor, RMS(x − measured)/RMS(measured), and the sample residuals
        scaled so that their sum of squares is Σ wᵢ NRMSEᵢ²."""
        measured = np.asarray(condition.measured)
        rm = condition.measured_features[:, 0]
        e = np.sqrt(np.mean((x - measured) ** 2, axis=1)) / rm
        w = np.array([targets.weights.get(s, 1.0) for s in condition.sensors])
        scale = np.sqrt(w) / (rm * np.sqrt(x.shape[1]))
        return e, ((x - measured) * scale[:, None]).ravel()


METRIC = WaveformMetric(
    name="waveform",
    targets=Targets,
    caption="RMS of the compared signals; error = normalised RMS error of the waveform in %",
)
