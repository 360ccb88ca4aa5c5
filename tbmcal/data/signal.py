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


#: the windowed-sinc resampler (a drifting clock, downsampling): scipy.signal.resample_poly's
#: filter, a Kaiser window (beta 5) over +-10 output sample periods
SINC_HALF_PERIODS = 10
SINC_KAISER_BETA = 5.0


def resample_plan(
    fs_from: float, fs_to: float, *, max_denominator: int = 1000
) -> tuple[str, int, int]:
    """How :func:`resample` goes from ``fs_from`` to ``fs_to``: ``("copy", 1, 1)``,
    ``("poly", up, down)`` (polyphase FIR), for any other ratio ``("sinc", 0, 0)`` when
    downsampling (:func:`sinc_operator`) or ``("spline", 0, 0)`` (cubic spline) when upsampling.
    """
    if not (fs_from > 0 and fs_to > 0):
        raise ValueError(f"sample rates must be > 0, found {fs_from} and {fs_to}")
    ratio = fs_to / fs_from
    if abs(ratio - 1.0) < 1e-12:
        return "copy", 1, 1
    frac = Fraction(ratio).limit_denominator(max_denominator)
    if frac.numerator > 0 and abs(frac.numerator / frac.denominator / ratio - 1.0) < 1e-9:
        return "poly", frac.numerator, frac.denominator
    return ("sinc", 0, 0) if ratio < 1.0 else ("spline", 0, 0)


def sinc_operator(n: int, fs_from: float, fs_to: float, rows: int | None = None):
    """The windowed-sinc downsampler as a sparse matrix (rows, n), CSR: output sample i (at
    time i / fs_to) is Σ_j w(j − p_i) x_j over the input samples j within ±SINC_HALF_PERIODS
    output periods of its position p_i = i·fs_from/fs_to, w(τ) = r·sinc(r·τ)·kaiser(τ/T)
    (r = fs_to/fs_from < 1, T = SINC_HALF_PERIODS / r input samples), each row's weights
    normalised to sum 1 over the whole stencil, samples beyond the record counted as zeros.
    At a ratio 1/down these are scipy.signal.resample_poly's taps: a drifting clock is
    resampled as the exact clock next to it. ``rows``: the first rows (default: all
    :func:`resample_length` of them)."""
    import scipy.sparse as sparse
    from scipy.special import i0

    r = fs_to / fs_from
    if not 0 < r < 1:
        raise ValueError(f"the sinc operator downsamples: fs_to/fs_from = {r:g}")
    n_out = resample_length(n, fs_from, fs_to) if rows is None else int(rows)
    half = SINC_HALF_PERIODS / r  # input samples
    width = 2 * int(np.ceil(half)) + 2
    p = np.arange(n_out) / r  # each output's position, input samples
    j = np.floor(p - half).astype(np.int64)[:, None] + np.arange(width)[None, :]
    tau = j - p[:, None]
    inside = np.abs(tau) <= half
    u = np.where(inside, tau / half, 1.0)
    w = r * np.sinc(r * tau) * i0(SINC_KAISER_BETA * np.sqrt(1.0 - u * u))
    w = np.where(inside, w, 0.0)
    w /= w.sum(axis=1, keepdims=True)
    keep = inside & (j >= 0) & (j < n) & (w != 0.0)
    counts = keep.sum(axis=1)
    indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return sparse.csr_matrix((w[keep], j[keep], indptr), shape=(n_out, n))


def resample(
    x: np.ndarray, fs_from: float, fs_to: float, *, max_denominator: int = 1000
) -> np.ndarray:
    """Anti-aliased resampling of ``x`` (..., n) from ``fs_from`` to ``fs_to`` (Hz).

    Output sample k is at time k / fs_to from the first input sample; the output has
    :func:`resample_length` samples. When fs_to/fs_from is a ratio up/down with
    denominators <= ``max_denominator`` (within 1e-9), a polyphase FIR filter
    (``scipy.signal.resample_poly``, Kaiser window) is used; otherwise the same windowed sinc
    at each output's fractional position when downsampling (:func:`sinc_operator`), a cubic
    spline when upsampling.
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
    if method == "sinc":
        a = sinc_operator(n, fs_from, fs_to)
        flat = x.reshape(-1, n)
        return np.asarray(a @ flat.T).T.reshape(x.shape[:-1] + (n_out,))
    from scipy.interpolate import CubicSpline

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
