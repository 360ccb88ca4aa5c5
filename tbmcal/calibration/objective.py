"""Objectives: simulated vs measured sensors → per-sensor errors → one number (and residuals).

``targets:`` chooses what is compared (``metric``) and how the per-sensor errors combine
(``error``, with ``weights``):

- ``rms``: RMS over the compared window; error (sim − meas)/meas;
- ``waveform``: NRMSE = RMS(sim − meas)/RMS(meas) (needs a measured excitation: the
  signals are compared sample by sample); the table shows both RMS values;
- ``psd_bands``: band RMS from the Welch PSD in each of ``bands`` ([lo, hi] Hz); relative
  error per band;
- ``rainflow``: rainflow-interval statistics (after [C], docs/references.md): the mean over
  intervals of the interval peak and of the interval mean amplitude; relative error of each.

``relative_abs_sum`` is Σ wᵢ|eᵢ| ([A] eq. 8), ``relative_rms`` sqrt(Σ wᵢ eᵢ² / Σ wᵢ),
``max_relative`` max wᵢ|eᵢ|. The residual vector handed to least squares is sqrt(wᵢ)·eᵢ, or for
``waveform`` the weighted sample residuals scaled so that their sum of squares is Σ wᵢ NRMSEᵢ².
Several conditions (measurements) add up. A failed simulation scores ``PENALTY``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validate import as_float, check_keys, suggestion
from ..exceptions import ConfigError
from ..model import Model
from ..simulation import Solver
from . import metrics as mt

METRICS = ("rms", "waveform", "psd_bands", "rainflow", "frf", "modal")
ERRORS = ("relative_abs_sum", "relative_rms", "max_relative")
TARGET_KEYS = (
    "metric", "error", "weights", "rms", "units", "file", "bands", "rainflow", "segment", "frf",
    "modal",
)  # fmt: skip
#: metrics scored on the linear model alone (no time integration): smooth in the parameters
MODEL_METRICS = ("frf", "modal")
PENALTY = 1.0e6
RAINFLOW_FEATURES = ("interval_peak", "interval_mean_amplitude")


@dataclass(frozen=True)
class Targets:
    """The parsed ``targets:`` section."""

    metric: str = "rms"
    error: str = "relative_abs_sum"
    weights: Mapping[str, float] = field(default_factory=dict)
    bands: tuple[tuple[float, float], ...] = ()
    interval_s: float = 1.0
    published: Mapping[str, float] | None = None  # sensor -> RMS (SI), instead of a log
    segment: tuple[float, float | None] = (0.0, None)  # window of a simulation without a log
    band_hz: tuple[float, float] | None = None  # frf / modal: compared band (default: filter's)
    nperseg: int | None = None  # frf: Welch segment length (samples)
    output_only: bool = False  # modal: identify without the measured excitation

    def feature_labels(self) -> list[str]:
        if self.metric == "psd_bands":
            return [f"{lo:g}-{hi:g}Hz" for lo, hi in self.bands]
        if self.metric == "rainflow":
            return list(RAINFLOW_FEATURES)
        return [""]

    def features(self, x: np.ndarray, fs: float) -> np.ndarray:
        """The compared features of signals x (n_sensors, n) → (n_sensors, n_features)."""
        if self.metric in ("rms", "waveform"):
            return mt.rms(x)[:, None]
        if self.metric == "psd_bands":
            return mt.band_rms(x, fs, self.bands)
        st = mt.rainflow_interval_stats(x, fs, interval_s=self.interval_s)
        return np.stack([st.peak_mean, st.amplitude_mean], axis=-1)


def parse_targets(
    spec: Mapping[str, Any] | None,
    sensors: Sequence[str],
    *,
    acc_factor: float = 1.0,
    key: str = "targets",
) -> Targets:
    """Validate ``targets:``; ``acc_factor`` converts published values to m/s² (9.80665 for g)."""
    spec = spec or {}
    check_keys(spec, key, TARGET_KEYS)
    metric = spec.get("metric", "rms")
    if metric not in METRICS:
        raise ConfigError(
            f"unknown metric '{metric}'; {suggestion(str(metric), METRICS)}", key=f"{key}.metric"
        )
    error = spec.get("error", "relative_abs_sum")
    if error not in ERRORS:
        raise ConfigError(
            f"unknown error '{error}'; {suggestion(str(error), ERRORS)}", key=f"{key}.error"
        )
    weights = {}
    for name, w in (spec.get("weights") or {}).items():
        if name not in sensors:
            raise ConfigError(
                f"unknown sensor '{name}'; {suggestion(str(name), sensors)}",
                key=f"{key}.weights.{name}",
            )
        weights[name] = as_float(w, f"{key}.weights.{name}", nonnegative=True)
    bands: list[tuple[float, float]] = []
    if metric == "psd_bands":
        raw = spec.get("bands")
        if not isinstance(raw, list) or not raw:
            raise ConfigError("psd_bands needs bands: [[lo, hi], ...] in Hz", key=f"{key}.bands")
        for i, b in enumerate(raw):
            bk = f"{key}.bands[{i}]"
            if not isinstance(b, list) or len(b) != 2:
                raise ConfigError(f"expected [lo, hi] in Hz, found {b!r}", key=bk)
            lo = as_float(b[0], bk, nonnegative=True)
            hi = as_float(b[1], bk, positive=True)
            if hi <= lo:
                raise ConfigError(f"upper edge {hi:g} Hz must exceed lower edge {lo:g} Hz", key=bk)
            bands.append((lo, hi))
    elif "bands" in spec:
        raise ConfigError(f"bands apply to metric psd_bands, not {metric}", key=f"{key}.bands")
    rf = spec.get("rainflow") or {}
    check_keys(rf, f"{key}.rainflow", ("interval_s",))
    interval = as_float(rf.get("interval_s", 1.0), f"{key}.rainflow.interval_s", positive=True)
    published = None
    if "rms" in spec:
        if metric != "rms":
            raise ConfigError(
                f"published rms values need metric rms, not {metric}", key=f"{key}.rms"
            )
        published = {}
        for name, v in (spec["rms"] or {}).items():
            if name not in sensors:
                raise ConfigError(
                    f"unknown sensor '{name}'; {suggestion(str(name), sensors)}",
                    key=f"{key}.rms.{name}",
                )
            published[name] = as_float(v, f"{key}.rms.{name}", positive=True) * acc_factor
        if not published:
            raise ConfigError("expected {sensor: rms}", key=f"{key}.rms")
    seg = spec.get("segment") or {}
    check_keys(seg, f"{key}.segment", ("start_s", "duration_s"))
    start = as_float(seg.get("start_s", 0.0), f"{key}.segment.start_s", nonnegative=True)
    dur = seg.get("duration_s")
    if dur is not None:
        dur = as_float(dur, f"{key}.segment.duration_s", positive=True)
    band, nperseg, output_only = _model_metric_options(spec, metric, key)
    return Targets(
        metric, error, weights, tuple(bands), interval, published, (start, dur), band, nperseg,
        output_only,
    )  # fmt: skip


def _model_metric_options(
    spec: Mapping[str, Any], metric: str, key: str
) -> tuple[tuple[float, float] | None, int | None, bool]:
    """``targets.frf: {band_hz, nperseg}`` and ``targets.modal: {band_hz, output_only}``."""
    for other in MODEL_METRICS:
        if other in spec and other != metric:
            raise ConfigError(f"{other} options apply to metric {other}, not {metric}",
                              key=f"{key}.{other}")  # fmt: skip
    if metric not in MODEL_METRICS:
        return None, None, False
    sub = spec.get(metric) or {}
    sk = f"{key}.{metric}"
    check_keys(sub, sk, ("band_hz", "nperseg") if metric == "frf" else ("band_hz", "output_only"))
    band = None
    if sub.get("band_hz") is not None:
        b = sub["band_hz"]
        if not isinstance(b, list) or len(b) != 2:
            raise ConfigError(f"expected [lo, hi] in Hz, found {b!r}", key=f"{sk}.band_hz")
        band = (as_float(b[0], f"{sk}.band_hz", nonnegative=True),
                as_float(b[1], f"{sk}.band_hz", positive=True))  # fmt: skip
        if band[1] <= band[0]:
            raise ConfigError(f"upper edge {band[1]:g} Hz must exceed lower edge {band[0]:g} Hz",
                              key=f"{sk}.band_hz")  # fmt: skip
    nperseg = sub.get("nperseg")
    if nperseg is not None and (isinstance(nperseg, bool) or not isinstance(nperseg, int)
                                or nperseg < 16):  # fmt: skip
        raise ConfigError(f"expected an integer >= 16, found {nperseg!r}", key=f"{sk}.nperseg")
    output_only = sub.get("output_only", False)
    if not isinstance(output_only, bool):
        raise ConfigError(f"expected true or false, found {output_only!r}",
                          key=f"{sk}.output_only")  # fmt: skip
    return band, nperseg, output_only


def combine_errors(errors: np.ndarray, weights: np.ndarray, kind: str) -> float:
    """One number from per-item errors: relative_abs_sum, relative_rms or max_relative."""
    w = weights
    if kind == "relative_abs_sum":
        return float(np.sum(w * np.abs(errors)))
    if kind == "relative_rms":
        return float(np.sqrt(np.sum(w * errors**2) / max(np.sum(w), 1e-300)))
    return float(np.max(w * np.abs(errors)))


@dataclass
class Condition:
    """One operating condition (one measurement and its excitation).

    ``to_signals`` turns the solver's outputs (n_out, n_steps) into the compared signals
    (n_sensors, n) at ``fs`` Hz (resampled to the log's rate, filtered, cut to the segment);
    ``measured`` holds the measured signals (or None for published values) and
    ``measured_features`` (n_sensors, n_features); ``time`` the compared window (s).
    """

    label: str
    solver: Solver
    make_model: Callable[[Mapping[str, float]], tuple[Model, float]]
    sensors: list[str]
    to_signals: Callable[[np.ndarray], np.ndarray]
    fs: float
    measured: np.ndarray | None
    measured_features: np.ndarray
    time: np.ndarray | None = None  # (n,) s, the compared window


@dataclass(frozen=True)
class Evaluation:
    """One parameter set scored: objective, residuals, per-item errors and features."""

    objective: float
    residuals: np.ndarray
    errors: np.ndarray  # (n_items,) signed relative errors (NRMSE for waveform)
    simulated: np.ndarray  # (n_items,) simulated features
    ok: bool = True
    message: str = ""
    mac: np.ndarray | None = None  # metric modal: (n_items,) MAC of each paired mode


class Objective:
    """Scores parameter sets over one or more conditions with one batch kernel call each."""

    def __init__(self, conditions: Sequence[Condition], targets: Targets):
        if targets.metric == "waveform" and any(c.measured is None for c in conditions):
            raise ConfigError(
                "metric waveform compares signals: it needs a measurement log, "
                "not published values",
                key="targets.metric",
            )
        self.conditions = list(conditions)
        self.targets = targets
        labels, weights, measured = [], [], []
        for c in self.conditions:
            for i, s in enumerate(c.sensors):
                for j, f in enumerate(targets.feature_labels()):
                    prefix = f"{c.label}:" if len(self.conditions) > 1 else ""
                    labels.append(f"{prefix}{s}" + (f"[{f}]" if f else ""))
                    weights.append(targets.weights.get(s, 1.0))
                    measured.append(c.measured_features[i, j])
        self.labels = labels
        self.weights = np.array(weights)
        self.measured = np.array(measured)
        if np.any(self.measured <= 0):
            bad = [lab for lab, m in zip(labels, self.measured, strict=True) if m <= 0]
            raise ConfigError(
                f"measured value is zero for {', '.join(bad)}: a relative error "
                "needs a non-zero reference",
                key="targets",
            )

    @property
    def n_residuals(self) -> int:
        if self.targets.metric != "waveform":
            return len(self.labels)
        return sum(c.measured.size for c in self.conditions)

    def combine(self, errors: np.ndarray) -> float:
        """The objective from per-item errors (see the module docstring)."""
        return combine_errors(errors, self.weights, self.targets.error)

    def evaluate(self, values: Sequence[Mapping[str, float]]) -> list[Evaluation]:
        """Score each parameter set (values: calibrated model name → value, SI)."""
        k = len(values)
        errors = np.zeros((k, len(self.labels)))
        sim = np.zeros((k, len(self.labels)))
        residuals = [[] for _ in range(k)]
        failed: dict[int, str] = {}
        col = 0
        for c in self.conditions:
            nf = c.measured_features.shape[1]
            width = len(c.sensors) * nf
            for i, x in enumerate(self.signals(c, values)):
                if isinstance(x, str):
                    failed.setdefault(i, f"{c.label}: {x}")
                    continue
                feats = self.targets.features(x, c.fs)
                sim[i, col : col + width] = feats.ravel()
                if self.targets.metric == "waveform":
                    rm = c.measured_features[:, 0]
                    e = np.sqrt(np.mean((x - c.measured) ** 2, axis=1)) / rm
                    w = np.array([self.targets.weights.get(s, 1.0) for s in c.sensors])
                    scale = np.sqrt(w) / (rm * np.sqrt(x.shape[1]))
                    residuals[i].append(((x - c.measured) * scale[:, None]).ravel())
                else:
                    e = (feats.ravel() - c.measured_features.ravel()) / c.measured_features.ravel()
                errors[i, col : col + width] = e
            col += width
        out = []
        for i in range(k):
            if i in failed:
                out.append(
                    Evaluation(
                        PENALTY,
                        np.full(self.n_residuals, np.sqrt(PENALTY)),
                        np.full(len(self.labels), np.nan),
                        np.full(len(self.labels), np.nan),
                        False,
                        failed[i],
                    )
                )
                continue
            if self.targets.metric == "waveform":
                r = np.concatenate(residuals[i])
            else:
                r = np.sqrt(self.weights) * errors[i]
            out.append(Evaluation(self.combine(errors[i]), r, errors[i], sim[i]))
        return out

    @staticmethod
    def signals(c: Condition, values: Sequence[Mapping[str, float]]) -> list[np.ndarray | str]:
        """The compared simulated signals (n_sensors, n) of each parameter set under condition
        c, or the failure message of its simulation."""
        built = [c.make_model(v) for v in values]
        results = c.solver.run_batch([m for m, _ in built], load_scales=[s for _, s in built])
        names = list(results[0].names)
        idx = [names.index(s) for s in c.sensors]
        out: list[np.ndarray | str] = []
        for r in results:
            if not r.ok:
                out.append(r.message)
                continue
            x = c.to_signals(r.outputs[idx])
            out.append(x if np.all(np.isfinite(x)) else "non-finite simulated signal")
        return out

    def batch_fn(self, values: list[dict[str, float]]) -> tuple[np.ndarray, np.ndarray]:
        """For :class:`~tbmcal.calibration.evaluations.Evaluations`: objectives and residuals."""
        ev = self.evaluate(values)
        return np.array([e.objective for e in ev]), np.stack([e.residuals for e in ev])
