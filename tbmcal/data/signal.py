"""Signal preprocessing shared by measured and simulated signals: filter, resample, lag."""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from scipy import signal as sps

from ..exceptions import ConfigError, DataError


@dataclass(frozen=True)
class FilterSpec:
    """A zero-phase Butterworth filter: high-pass, low-pass or band-pass (Hz).

    ``order`` is the order of the analog prototype; filtering forward and backward
    (``sosfiltfilt``) doubles the attenuation and cancels the phase.
    """

    highpass_hz: float | None = None
    lowpass_hz: float | None = None
    order: int = 4
    key: str = "measurement.filter"

    @property
    def active(self) -> bool:
        return self.highpass_hz is not None or self.lowpass_hz is not None

    def sos(self, fs: float) -> np.ndarray | None:
        """Second-order sections for sample rate ``fs`` (Hz), or None without a filter."""
        if not self.active:
            return None
        nyq = 0.5 * fs
        if self.lowpass_hz is not None and self.lowpass_hz >= nyq:
            raise ConfigError(
                f"must be below the Nyquist frequency {nyq:.6g} Hz of a signal sampled at "
                f"{fs:.6g} Hz, found {self.lowpass_hz:g}",
                key=f"{self.key}.lowpass_hz",
            )
        if self.highpass_hz is not None and self.highpass_hz >= nyq:
            raise ConfigError(
                f"must be below the Nyquist frequency {nyq:.6g} Hz of a signal sampled at "
                f"{fs:.6g} Hz, found {self.highpass_hz:g}",
                key=f"{self.key}.highpass_hz",
            )
        if self.highpass_hz is not None and self.lowpass_hz is not None:
            return sps.butter(
                self.order, [self.highpass_hz, self.lowpass_hz], "bandpass", fs=fs, output="sos"
            )
        if self.highpass_hz is not None:
            return sps.butter(self.order, self.highpass_hz, "highpass", fs=fs, output="sos")
        return sps.butter(self.order, self.lowpass_hz, "lowpass", fs=fs, output="sos")

    def apply(self, x: np.ndarray, fs: float) -> np.ndarray:
        """Filter ``x`` (..., n_samples) sampled at ``fs`` Hz along the last axis, zero-phase."""
        x = np.asarray(x, dtype=np.float64)
        sos = self.sos(fs)
        if sos is None:
            return x.copy()
        if not np.all(np.isfinite(x)):
            raise DataError("cannot filter a signal with NaN or inf values", key=self.key)
        try:
            return sps.sosfiltfilt(sos, x, axis=-1)
        except ValueError as e:
            raise DataError(
                f"signal of {x.shape[-1]} samples is too short for the filter ({e})", key=self.key
            ) from None


def bandpass(
    x: np.ndarray,
    fs: float,
    highpass_hz: float | None = None,
    lowpass_hz: float | None = None,
    order: int = 4,
) -> np.ndarray:
    """Zero-phase Butterworth band-pass (or high/low-pass) of ``x`` along its last axis."""
    return FilterSpec(highpass_hz, lowpass_hz, order).apply(x, fs)


def resample_length(n: int, fs_from: float, fs_to: float) -> int:
    """Samples at k / fs_to that lie within the span of n samples at fs_from."""
    return int(np.floor((n - 1) * fs_to / fs_from + 1e-9)) + 1


def resample_plan(
    fs_from: float, fs_to: float, *, max_denominator: int = 1000
) -> tuple[str, int, int]:
    """How :func:`resample` goes from ``fs_from`` to ``fs_to``: ``("copy", 1, 1)``,
    ``("poly", up, down)`` (polyphase FIR) or ``("spline", 0, 0)`` (anti-alias + cubic spline).
    """
    if not (fs_from > 0 and fs_to > 0):
        raise ValueError(f"sample rates must be > 0, found {fs_from} and {fs_to}")
    ratio = fs_to / fs_from
    if abs(ratio - 1.0) < 1e-12:
        return "copy", 1, 1
    frac = Fraction(ratio).limit_denominator(max_denominator)
    if frac.numerator > 0 and abs(frac.numerator / frac.denominator / ratio - 1.0) < 1e-9:
        return "poly", frac.numerator, frac.denominator
    return "spline", 0, 0


def anti_alias_sos(fs_from: float, fs_to: float) -> np.ndarray | None:
    """The low-pass :func:`resample` applies before its spline (None when upsampling)."""
    if fs_to < fs_from:
        return sps.butter(8, 0.45 * fs_to, "lowpass", fs=fs_from, output="sos")
    return None


def resample(
    x: np.ndarray, fs_from: float, fs_to: float, *, max_denominator: int = 1000
) -> np.ndarray:
    """Anti-aliased resampling of ``x`` (..., n) from ``fs_from`` to ``fs_to`` (Hz).

    Output sample k is at time k / fs_to from the first input sample; the output has
    :func:`resample_length` samples. When fs_to/fs_from is a ratio up/down with
    denominators <= ``max_denominator`` (within 1e-9), a polyphase FIR filter
    (``scipy.signal.resample_poly``, Kaiser window) is used; otherwise the signal is
    low-passed at 0.45 fs_to (zero-phase Butterworth, order 8) when downsampling and then
    interpolated with a cubic spline.
    """
    x = np.asarray(x, dtype=np.float64)
    method, up, down = resample_plan(fs_from, fs_to, max_denominator=max_denominator)
    n = x.shape[-1]
    n_out = resample_length(n, fs_from, fs_to)
    if method == "copy":
        return x.copy()
    if method == "poly":
        y = sps.resample_poly(x, up, down, axis=-1)
        return y[..., :n_out]
    from scipy.interpolate import CubicSpline

    sos = anti_alias_sos(fs_from, fs_to)
    if sos is not None:
        x = sps.sosfiltfilt(sos, x, axis=-1)
    t_in = np.arange(n) / fs_from
    t_out = np.arange(n_out) / fs_to
    return CubicSpline(t_in, x, axis=-1)(np.minimum(t_out, t_in[-1]))


def estimate_lag(
    x: np.ndarray, reference: np.ndarray, fs: float, max_lag_s: float
) -> tuple[float, float]:
    """Delay (s) of ``x`` behind ``reference`` by cross-correlation, and the correlation.

    ``x(t) ~ reference(t - lag)``; the peak of |normalised cross-correlation| within
    ±``max_lag_s`` is refined to a fraction of a sample by a parabola through the three
    samples around it. The correlation returned is signed (negative: opposite axis sign).
    Both signals are mean-removed; they must be finite and of equal rate.
    """
    a = np.asarray(x, dtype=np.float64)
    r = np.asarray(reference, dtype=np.float64)
    a = a - a.mean()
    r = r - r.mean()
    denom = np.sqrt(np.sum(a * a) * np.sum(r * r))
    if denom == 0:
        raise DataError("cannot correlate a constant signal")
    c = sps.correlate(a, r, mode="full", method="fft") / denom
    lags = sps.correlation_lags(a.size, r.size, mode="full")
    m = int(round(max_lag_s * fs))
    sel = np.flatnonzero(np.abs(lags) <= m)
    i = sel[np.argmax(np.abs(c[sel]))]
    shift = 0.0
    if sel[0] < i < sel[-1]:
        y0, y1, y2 = np.abs(c[i - 1]), np.abs(c[i]), np.abs(c[i + 1])
        den = y0 - 2 * y1 + y2
        if den != 0:
            shift = 0.5 * (y0 - y2) / den
    return float((lags[i] + shift) / fs), float(c[i])


def shift_signal(x: np.ndarray, offset_s: float, fs: float) -> np.ndarray:
    """Move ``x`` later in time by ``offset_s``: y(t) = x(t - offset_s), linear interpolation.

    Samples where x has no data become NaN (no extrapolation).
    """
    x = np.asarray(x, dtype=np.float64)
    if offset_s == 0:
        return x.copy()
    n = x.size
    shift = offset_s * fs
    if abs(shift - round(shift)) < 1e-6:  # a whole number of samples: exact
        k = int(round(shift))
        y = np.full(n, np.nan)
        if k >= 0:
            y[k:] = x[: n - k] if k < n else y[k:]
        else:
            y[: n + k] = x[-k:]
        return y
    pos = np.arange(n) - shift
    return np.interp(pos, np.arange(n), x, left=np.nan, right=np.nan)
