"""Metric ``frf``: the model's FRF against the H1 estimate from the logs (see
:mod:`tbmcal.calibration.frf_objective`); needs a measured excitation.

``targets.frf``: ``band_hz`` [lo, hi] (default: the filter's band, else 0 .. 0.8 × Nyquist) and
``nperseg`` (Welch segment, samples, >= 16; default see ``frf_objective.default_nperseg``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..._spec import option
from ...exceptions import ConfigError
from ..targets import Band, MeasuredIO, ModelMetric, Targets, band, segment_length

if TYPE_CHECKING:
    from ..condition import Condition
    from ..frf_objective import FrfObjective


@dataclass(frozen=True, kw_only=True)
class FrfOptions:
    """``targets.frf``: the compared band (Hz) and the Welch segment length (samples)."""

    band_hz: Band | None = option(None, band)
    nperseg: int | None = option(None, segment_length)


@dataclass(frozen=True, kw_only=True)
class FrfTargets(Targets):
    """``targets:`` of metric frf."""

    frf: FrfOptions = option(kind=FrfOptions, factory=FrfOptions)

    @property
    def band_hz(self) -> Band | None:
        return self.frf.band_hz


class FrfMetric(ModelMetric):
    """The FRF distance, scored on the linear model."""

    def build(
        self, conditions: Sequence[Condition], ios: Sequence[MeasuredIO], targets: Targets
    ) -> FrfObjective:
        return build(conditions, ios, targets)


def build(
    conditions: Sequence[Condition], ios: Sequence[MeasuredIO], targets: Targets
) -> FrfObjective:
    """The FRF objective; ConfigError naming targets.metric when a condition does not measure
    its excitation, targets.frf.band_hz when the band holds fewer than 4 usable bins."""
    from ..frf_objective import FrfData, FrfObjective, measured_frf

    nperseg = targets.frf.nperseg if isinstance(targets, FrfTargets) else None
    data = []
    for io in ios:
        if not io.inputs:
            raise ConfigError(
                "metric frf needs a measured excitation: an excitation entry with a log "
                "'channel' (a force, or a base acceleration)",
                key="targets.metric",
            )
        est, w = measured_frf(io.y, io.u, io.fs, io.band_hz, nperseg=nperseg)
        if est.f.size < 4:
            raise ConfigError(f"the band {io.band_hz[0]:g}-{io.band_hz[1]:g} Hz holds "
                              f"{est.f.size} FRF bins", key="targets.frf.band_hz")  # fmt: skip
        data.append(FrfData(est, w, io.inputs, io.sensors))
    return FrfObjective(conditions, data, targets)


METRIC = FrfMetric(name="frf", targets=FrfTargets)
