"""What a metric is (:class:`Metric`) and the ``targets:`` keys every metric shares
(:class:`Targets`); a metric with options of its own subclasses :class:`Targets`.

A leaf of the calibration package: the objectives and the metric modules import it, it
imports neither. :data:`METRICS`, the registry a Targets looks its metric up in, is filled by
:mod:`tbmcal.calibration.metric_kinds`, which makes every Targets (``parse_targets``, or a
registered metric's ``targets`` class).

Nothing heavy is imported here (no numba, no scipy): the report reads the captions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._spec import Kind, Segment, option
from .._validate import as_float, as_int, as_str, check_keys, suggestion
from ..exceptions import ConfigError

if TYPE_CHECKING:
    from ..simulation import Load, Sensor
    from .condition import Condition

ERRORS = ("relative_abs_sum", "relative_rms", "max_relative")
UNITS = ("g", "m/s2")
Band = tuple[float, float]
#: the smooth stand-ins of a comparison of simulated signals: the logs' FRF, then their modes
LOG_STAND_INS = ("frf", "modal")

#: every registered metric by name (filled by :mod:`tbmcal.calibration.metric_kinds`)
METRICS: dict[str, Metric] = {}


@dataclass(frozen=True)
class MeasuredIO:
    """One condition's logs seen as a linear system: sensor signals y (n_sensors, n) and the
    measured excitation u (n_inputs, n) at fs Hz, and the compared band (Hz)."""

    sensors: tuple[Sensor, ...]
    y: np.ndarray
    inputs: tuple[Load, ...]
    u: np.ndarray
    fs: float
    band_hz: Band


@dataclass(frozen=True)
class Metric:
    """One ``targets.metric``: its config keys and how the rest of tbmcal treats it.

    What differs between metrics is behaviour, as methods whose defaults are those of a
    per-sensor RMS comparison: a new metric subclasses Metric, overrides what differs and is
    registered by one :func:`register_metric` call (or a line in ``metric_kinds._ALL``). The
    fields declare the rest: its ``targets:`` class, the report's caption and the errors.csv
    column of a feature label.
    """

    name: str
    targets: type[Targets]  # its targets: section (the shared keys and its own)
    caption: str = ""  # the report's note on the errors table
    feature_column: str = "feature"  # errors.csv column of a feature label

    # -- what the fit around the comparison does ----------------------------------------------
    def accepts_published(self) -> bool:
        """Can compare published values (``targets.rms``, ``file``, ``modes``, ``ratios``)
        instead of a log; False here."""
        return False

    def wants_excitation(self) -> bool:
        """Needs an excitation entry: it compares simulated signals; True here."""
        return True

    def smooth_stand_ins(self) -> tuple[str, ...]:
        """The model metrics ``auto`` searches first on the same logs, each where the logs
        allow it, in order (:data:`LOG_STAND_INS`); none here."""
        return ()

    def residual_blocks(self, conditions: Sequence[Condition]) -> list[int] | None:
        """The residual vector's runs of consecutive samples, one per sensor and condition;
        None here: the residuals are not samples."""
        return None

    def has_noise_floor(self) -> bool:
        """The logs' noise bounds the objective from below: the fit estimates that floor from
        its residuals and the verdict weighs the objective against it; False here."""
        return False

    def jackknife_intervals(self) -> bool:
        """The intervals come from a block jackknife of the logs, not the residuals' noise
        alone; False here."""
        return False

    def plots_errors(self) -> bool:
        """The report plots the errors before and after, not the values beside the targets:
        values that agree can hide a mismatch; False here."""
        return False

    # -- what is compared ---------------------------------------------------------------------
    def labels(self, targets: Targets) -> list[str]:
        """The names of the features (``""`` for a single one)."""
        return [""]

    def features(self, targets: Targets, x: np.ndarray, fs: float) -> np.ndarray:
        """Compared signals x (n_sensors, n) at fs Hz -> features (n_sensors, n_features)."""
        from .metrics import rms

        return rms(x)[:, None]

    # -- the objective of simulated signals (calibration.objective.Objective) ------------------
    def check_conditions(self, conditions: Sequence[Condition], targets: Targets) -> None:
        """ConfigError when a condition cannot be compared by this metric (none here)."""

    def residual_count(self, condition: Condition) -> int:
        """The length of a condition's residual block: one per sensor and feature."""
        return int(np.asarray(condition.measured_features).size)

    def compare(
        self, targets: Targets, condition: Condition, x: np.ndarray, feats: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """One condition's signed relative errors (n_sensors · n_features,) of simulated
        signals x (n_sensors, n) with features ``feats``, and its residual block (sqrt(w)·e)."""
        m = condition.measured_features
        e = (feats.ravel() - m.ravel()) / m.ravel()
        w = np.repeat([targets.weights.get(s, 1.0) for s in condition.sensors], m.shape[1])
        return e, np.sqrt(w) * e

    def unit_scale(self, item: str, factor: float) -> float:
        """The divisor of an errors.csv value of ``item`` (rms, ratio, mode) for the config's
        acceleration unit (``factor``: m/s² per unit)."""
        return factor if item == "rms" else 1

    # -- a model metric: scored on the linear model alone -------------------------------------
    def build(
        self, conditions: Sequence[Condition], ios: Sequence[MeasuredIO], targets: Targets
    ) -> Any:
        """The objective of a model metric from each condition's :class:`MeasuredIO`."""
        raise ValueError(f"metric {self.name} is not a model metric")

    @property
    def model(self) -> bool:
        """Scored on the linear model alone (it has its own ``build``): smooth, cheap."""
        return type(self).build is not Metric.build


class ModelMetric(Metric):
    """A metric scored on the linear model alone (no time integration): it implements
    ``build``; its errors.csv values are not in the acceleration unit."""

    def unit_scale(self, item: str, factor: float) -> float:
        return 1


def register_metric(metric: Metric) -> Metric:
    """Make ``metric`` the ``targets.metric`` of its name (returns it)."""
    METRICS[metric.name] = metric
    return metric


def metric_name(value: Any, key: str) -> str:
    """A registered metric's name (an option kind)."""
    if value not in METRICS:
        raise ConfigError(f"unknown metric '{value}'; {suggestion(str(value), METRICS)}", key=key)
    return value


def _error(value: Any, key: str) -> str:
    if value not in ERRORS:
        raise ConfigError(f"unknown error '{value}'; {suggestion(str(value), ERRORS)}", key=key)
    return value


def _unit(value: Any, key: str) -> str:
    if value not in UNITS:
        raise ConfigError(f"unknown unit '{value}'; valid: g, m/s2", key=key)
    return value


def _sensor_values(value: Any, key: str, *, positive: bool) -> dict[str, float]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"expected {{sensor: value}}, found {value!r}", key=key)
    return {str(k): as_float(v, f"{key}.{k}", positive=positive, nonnegative=not positive)
            for k, v in value.items()}  # fmt: skip


def _weights(value: Any, key: str) -> dict[str, float]:
    return _sensor_values(value, key, positive=False)


def _published(value: Any, key: str) -> dict[str, float]:
    out = _sensor_values(value, key, positive=True)
    if not out:
        raise ConfigError("expected {sensor: rms}", key=key)
    return out


def band(value: Any, key: str) -> Band:
    """``[lo, hi]`` in Hz with 0 <= lo < hi (an option kind)."""
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ConfigError(f"expected [lo, hi] in Hz, found {value!r}", key=key)
    lo = as_float(value[0], key, nonnegative=True)
    hi = as_float(value[1], key, positive=True)
    if hi <= lo:
        raise ConfigError(f"upper edge {hi:g} Hz must exceed lower edge {lo:g} Hz", key=key)
    return lo, hi


def segment_length(value: Any, key: str) -> int:
    """A Welch segment length: an integer >= 16 samples (an option kind)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 16:
        raise ConfigError(f"expected an integer >= 16, found {value!r}", key=key)
    return as_int(value, key)


@dataclass(frozen=True)
class PublishedRatio:
    """A published RMS ratio RMS(sensor) / RMS(reference) (e.g. a transmission; 0.59 = 59 %)."""

    sensor: str
    reference: str
    value: float
    label: str


RATIO_KEYS = ("sensor", "reference", "value", "label")


def _ratios(value: Any, key: str) -> tuple[PublishedRatio, ...]:
    """``targets.ratios``: a non-empty list of ``{sensor, reference, value, label}``."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, list) or not value:
        raise ConfigError(
            f"expected a non-empty list of {{sensor, reference, value}}, found {value!r}", key=key
        )
    out: list[PublishedRatio] = []
    for i, item in enumerate(value):
        k = f"{key}[{i}]"
        check_keys(item, k, RATIO_KEYS, required=("sensor", "reference", "value"))
        a, b = as_str(item["sensor"], f"{k}.sensor"), as_str(item["reference"], f"{k}.reference")
        if a == b:
            raise ConfigError(f"a ratio of sensor '{a}' to itself is 1", key=f"{k}.reference")
        v = as_float(item["value"], f"{k}.value", positive=True)
        label = item.get("label") or f"{a}/{b}"
        label = as_str(label, f"{k}.label")
        if any(r.label == label for r in out):
            raise ConfigError(f"duplicate ratio label '{label}'", key=f"{k}.label")
        out.append(PublishedRatio(a, b, v, label))
    return tuple(out)


def _modes(value: Any, key: str) -> Any:
    """``targets.modes``: a list of published modes, or the path of a file of them (read by
    the fit, like ``targets.file``)."""
    if isinstance(value, str):
        return as_str(value, key)
    from ..data.published import parse_modes

    return parse_modes(value, key)


@dataclass(frozen=True, kw_only=True)
class Targets:
    """``targets:``: what is compared (``metric``) and how the per-item errors combine.

    ``rms`` holds published RMS values (sensor -> value in the config's unit, ``units``) instead
    of a log; ``file`` names a file of them (read into ``rms`` by the fit). ``modes`` (published
    natural frequencies, Hz, optionally shapes at named sensors; or a file of them) and
    ``ratios`` (published RMS ratios between two sensors) add to a log or to published values
    (metric rms: :mod:`tbmcal.calibration.published_objective`).
    """

    metric: str = option("rms", metric_name)
    error: str = option("relative_abs_sum", _error)
    weights: Mapping[str, float] = option(kind=_weights, factory=dict)
    units: str | None = option(None, _unit)
    rms: Mapping[str, float] | None = option(None, _published)
    file: str | None = option(None, Kind.STR)
    segment: Segment = option(kind=Segment, factory=Segment)
    #: published modes (a tuple of PublishedMode), or a file of them until the fit reads it
    modes: Any = option(None, _modes)
    ratios: tuple[PublishedRatio, ...] | None = option(None, _ratios)

    def validate(self, key: str) -> None:
        for name in ("modes", "ratios"):
            if getattr(self, name) is not None and not self.kind.accepts_published():
                raise ConfigError(f"published {name} need metric rms, not {self.metric}",
                                  key=f"{key}.{name}")  # fmt: skip
        if self.rms is not None and self.file is not None:
            raise ConfigError("give the published values once: targets.rms or targets.file",
                              key=f"{key}.file")  # fmt: skip
        if (self.rms is not None or self.file is not None) and not self.kind.accepts_published():
            raise ConfigError(f"published rms values need metric rms, not {self.metric}",
                              key=f"{key}.{'rms' if self.rms is not None else 'file'}")  # fmt: skip

    @property
    def kind(self) -> Metric:
        """The metric's description in the registry."""
        return METRICS[self.metric]

    @property
    def band_hz(self) -> Band | None:
        """The compared band (Hz) of a model metric; None: the measurement filter's."""
        return None

    @property
    def output_only(self) -> bool:
        """Identify the modes without the measured excitation."""
        return False

    def feature_labels(self) -> list[str]:
        return self.kind.labels(self)

    def features(self, x: np.ndarray, fs: float) -> np.ndarray:
        """The compared features of signals x (n_sensors, n) → (n_sensors, n_features)."""
        return self.kind.features(self, x, fs)

    @property
    def published_modes(self) -> tuple[Any, ...]:
        """The published modes (PublishedMode, once read; empty when none are given)."""
        return self.modes if isinstance(self.modes, tuple) else ()

    def item_labels(self) -> list[str]:
        """The labels of the published modes and ratios (weights may name them too)."""
        return [m.label for m in self.published_modes] + [r.label for r in self.ratios or ()]

    def check_sensors(self, sensors: Sequence[str], key: str = "targets") -> None:
        """ConfigError naming the key of a weight, published value, ratio or mode shape of an
        unknown sensor (a weight may also name a published mode or ratio by its label)."""
        for section, values in (("weights", self.weights), ("rms", self.rms or {})):
            valid = [*sensors, *self.item_labels()] if section == "weights" else sensors
            for name in values:
                if name not in valid:
                    raise ConfigError(f"unknown sensor '{name}'; {suggestion(name, valid)}",
                                      key=f"{key}.{section}.{name}")  # fmt: skip
        for i, r in enumerate(self.ratios or ()):
            for field in ("sensor", "reference"):
                name = getattr(r, field)
                if name not in sensors:
                    raise ConfigError(f"unknown sensor '{name}'; {suggestion(name, sensors)}",
                                      key=f"{key}.ratios[{i}].{field}")  # fmt: skip
        for i, m in enumerate(self.published_modes):
            for name in m.shape:
                if name not in sensors:
                    raise ConfigError(f"unknown sensor '{name}'; {suggestion(name, sensors)}",
                                      key=f"{key}.modes[{i}].shape.{name}")  # fmt: skip

    def published(self, factor: float) -> dict[str, float] | None:
        """The published values in SI (``factor``: the config's unit in SI, 9.80665 for g)."""
        return None if self.rms is None else {k: v * factor for k, v in self.rms.items()}
