"""Metric ``psd_bands``: band RMS from the Welch PSD in each of ``bands`` ([lo, hi) Hz);
relative error per sensor and band. ``auto`` first searches the logs' FRF and modes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._spec import option
from ...exceptions import ConfigError
from ..targets import LOG_STAND_INS, Band, Metric, Targets, band


def _bands(value: Any, key: str) -> tuple[Band, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError("psd_bands needs bands: [[lo, hi], ...] in Hz", key=key)
    return tuple(band(b, f"{key}[{i}]") for i, b in enumerate(value))


@dataclass(frozen=True, kw_only=True)
class PsdBandsTargets(Targets):
    """``targets:`` of metric psd_bands: ``bands`` (required), [[lo, hi], ...] in Hz."""

    bands: tuple[Band, ...] = option((), _bands)

    def validate(self, key: str) -> None:
        super().validate(key)
        if not self.bands:
            raise ConfigError("psd_bands needs bands: [[lo, hi], ...] in Hz", key=f"{key}.bands")


class PsdBandsMetric(Metric):
    """One feature per band: its RMS from the Welch PSD."""

    def features(self, targets: Targets, x: np.ndarray, fs: float) -> np.ndarray:
        from ..metrics import band_rms

        assert isinstance(targets, PsdBandsTargets)
        return band_rms(x, fs, targets.bands)

    def smooth_stand_ins(self) -> tuple[str, ...]:
        return LOG_STAND_INS

    def labels(self, targets: Targets) -> list[str]:
        assert isinstance(targets, PsdBandsTargets)
        return [f"{lo:g}-{hi:g}Hz" for lo, hi in targets.bands]


METRIC = PsdBandsMetric(
    name="psd_bands",
    targets=PsdBandsTargets,
    caption="band RMS from the Welch PSD; error = relative error per band in %",
    feature_column="band",
)
