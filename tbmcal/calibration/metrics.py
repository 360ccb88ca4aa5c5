"""Error metrics between simulated and measured signals (pure functions on arrays).

Signals are (n_samples,) or (n_sensors, n_samples) arrays; time runs along the last axis.
Units are whatever the inputs carry (SI inside tbmcal); frequencies in Hz.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy import signal as sps

from ..kernels.signal import rainflow_cycles as _rainflow_kernel
from ..kernels.signal import reversals as _reversals_kernel

Band = tuple[float, float]


def rms(x: np.ndarray, *, window: slice | None = None, axis: int = -1) -> np.ndarray:
    """Root mean square along ``axis`` (over ``window`` of that axis when given)."""
    x = np.asarray(x, dtype=np.float64)
    if window is not None:
        x = np.moveaxis(np.moveaxis(x, axis, -1)[..., window], -1, axis)
    return np.sqrt(np.mean(x * x, axis=axis))


def moving_rms(x: np.ndarray, n_window: int, step: int | None = None) -> np.ndarray:
    """RMS over consecutive windows of ``n_window`` samples every ``step`` (default: no
    overlap) along the last axis; shape (..., n_windows)."""
    x = np.asarray(x, dtype=np.float64)
    step = step or n_window
    if n_window < 1 or step < 1 or n_window > x.shape[-1]:
        raise ValueError(f"need 1 <= n_window <= {x.shape[-1]} and step >= 1")
    c = np.concatenate([np.zeros(x.shape[:-1] + (1,)), np.cumsum(x * x, axis=-1)], axis=-1)
    starts = np.arange(0, x.shape[-1] - n_window + 1, step)
    ms = (c[..., starts + n_window] - c[..., starts]) / n_window
    return np.sqrt(np.maximum(ms, 0.0))


def relative_error(simulated: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """(simulated - measured) / measured, elementwise (e.g. per-sensor RMS values)."""
    s = np.asarray(simulated, dtype=np.float64)
    m = np.asarray(measured, dtype=np.float64)
    return (s - m) / m


def nrmse(simulated: np.ndarray, measured: np.ndarray, *, axis: int = -1) -> np.ndarray:
    """Waveform error: RMS of (simulated - measured) / RMS of measured (dimensionless)."""
    s = np.asarray(simulated, dtype=np.float64)
    m = np.asarray(measured, dtype=np.float64)
    if s.shape != m.shape:
        raise ValueError(f"shapes differ: simulated {s.shape}, measured {m.shape}")
    return rms(s - m, axis=axis) / rms(m, axis=axis)


def default_nperseg(n: int, fs: float) -> int:
    """Welch segment length: about 4 s (0.25 Hz resolution), a power of 2, at most n."""
    return int(min(n, 2 ** int(np.round(np.log2(max(fs * 4.0, 16.0))))))


def psd(x: np.ndarray, fs: float, *, nperseg: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD (Hann window, 50 % overlap, mean removed): frequencies (Hz) and density
    (unit²/Hz) along the last axis."""
    x = np.asarray(x, dtype=np.float64)
    nper = nperseg or default_nperseg(x.shape[-1], fs)
    return sps.welch(x, fs=fs, nperseg=nper, axis=-1, detrend="constant")


def _band_masks(f: np.ndarray, bands: Sequence[Band]) -> list[np.ndarray]:
    masks = []
    for lo, hi in bands:
        if not hi > lo:
            raise ValueError(f"band ({lo}, {hi}): the upper edge must exceed the lower")
        m = (f >= lo) & (f < hi)
        if not m.any():
            raise ValueError(f"band ({lo}, {hi}) Hz holds no PSD bin (resolution {f[1]:.3g} Hz)")
        masks.append(m)
    return masks


def band_rms(
    x: np.ndarray, fs: float, bands: Sequence[Band], *, nperseg: int | None = None
) -> np.ndarray:
    """RMS in each band [lo, hi) Hz from the Welch PSD: sqrt(Σ P df); shape (..., n_bands)."""
    f, p = psd(x, fs, nperseg=nperseg)
    df = f[1] - f[0]
    return np.stack(
        [np.sqrt(np.sum(p[..., m], axis=-1) * df) for m in _band_masks(f, bands)], axis=-1
    )


def log_psd_error(
    simulated: np.ndarray,
    measured: np.ndarray,
    fs: float,
    bands: Sequence[Band],
    *,
    nperseg: int | None = None,
) -> np.ndarray:
    """RMS over each band's PSD bins of 10·log10(P_sim / P_meas), in dB; (..., n_bands).

    PSD values below 1e-12 of the measured maximum are floored there (no log of zero).
    """
    f, ps = psd(simulated, fs, nperseg=nperseg)
    _, pm = psd(measured, fs, nperseg=nperseg)
    floor = 1e-12 * np.max(pm, axis=-1, keepdims=True)
    floor = np.where(floor > 0, floor, np.finfo(float).tiny)
    d = 10.0 * np.log10(np.maximum(ps, floor) / np.maximum(pm, floor))
    return np.stack(
        [np.sqrt(np.mean(d[..., m] ** 2, axis=-1)) for m in _band_masks(f, bands)], axis=-1
    )


def peak_frequencies(
    x: np.ndarray,
    fs: float,
    n_peaks: int = 3,
    *,
    fmin: float = 0.0,
    fmax: float | None = None,
    nperseg: int | None = None,
) -> np.ndarray:
    """Frequencies (Hz) of the ``n_peaks`` highest local maxima of the Welch PSD within
    [fmin, fmax], highest first, refined by a parabola through log-PSD; NaN where fewer
    peaks exist. Shape (..., n_peaks)."""
    f, p = psd(x, fs, nperseg=nperseg)
    fmax = f[-1] if fmax is None else fmax
    df = f[1] - f[0]
    flat = p.reshape(-1, p.shape[-1])
    out = np.full((flat.shape[0], n_peaks), np.nan)
    sel = (f >= fmin) & (f <= fmax)
    for r, row in enumerate(flat):
        idx, _ = sps.find_peaks(row)
        idx = idx[sel[idx]]
        idx = idx[np.argsort(row[idx])[::-1]][:n_peaks]
        for j, i in enumerate(idx):
            y0, y1, y2 = np.log(np.maximum(row[i - 1 : i + 2], np.finfo(float).tiny))
            den = y0 - 2 * y1 + y2
            out[r, j] = f[i] + (0.5 * (y0 - y2) / den * df if den != 0 else 0.0)
    return out.reshape(p.shape[:-1] + (n_peaks,))


class Cycles(NamedTuple):
    """Rainflow cycles: range, mean, count (1 full, 0.5 half), start and end sample index."""

    range: np.ndarray
    mean: np.ndarray
    count: np.ndarray
    i_start: np.ndarray
    i_end: np.ndarray


def rainflow(x: np.ndarray) -> Cycles:
    """Rainflow cycles of a 1-D signal by ASTM E1049-85 §5.4.4 (three-point rule; residue
    counted as half cycles; first and last samples are turning points)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"rainflow expects a 1-D signal, found shape {x.shape}")
    return Cycles(*_rainflow_kernel(x, _reversals_kernel(x)))


def rainflow_count(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct cycle ranges (ascending) and their summed counts."""
    c = rainflow(x)
    ranges, inv = np.unique(c.range, return_inverse=True)
    return ranges, np.bincount(inv, weights=c.count, minlength=ranges.size)


class RainflowIntervalStats(NamedTuple):
    """Per-interval rainflow amplitudes and their statistics over the intervals.

    ``peak``/``mean_amplitude`` have shape (..., n_intervals): the largest cycle amplitude
    (range/2) and the count-weighted mean amplitude in each interval; the other fields are
    their mean and standard deviation over the intervals, shape (...).
    """

    peak: np.ndarray
    mean_amplitude: np.ndarray
    peak_mean: np.ndarray
    peak_std: np.ndarray
    amplitude_mean: np.ndarray
    amplitude_std: np.ndarray


def rainflow_interval_stats(
    x: np.ndarray, fs: float, *, interval_s: float | None = None, n_intervals: int | None = None
) -> RainflowIntervalStats:
    """Rainflow-interval statistics (after [C], docs/references.md): split the signal (last
    axis) into equal intervals (``interval_s`` long, or ``n_intervals``; a short remainder is left
    out), rainflow-count each, and take per interval the peak and the mean amplitude, then
    their mean and spread (std, ddof=0) over the intervals. Robust to a few impacts
    dominating the global peak."""
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[-1]
    if (interval_s is None) == (n_intervals is None):
        raise ValueError("give exactly one of interval_s and n_intervals")
    m = int(round(interval_s * fs)) if interval_s is not None else n // int(n_intervals)
    k = n // m if m >= 2 else 0
    if k < 1:
        raise ValueError(f"intervals of {m} samples do not fit a signal of {n} samples")
    flat = x.reshape(-1, n)
    peak = np.empty((flat.shape[0], k))
    amp = np.empty((flat.shape[0], k))
    for r, row in enumerate(flat):
        for j in range(k):
            c = rainflow(row[j * m : (j + 1) * m])
            a = 0.5 * c.range
            peak[r, j] = a.max() if a.size else 0.0
            amp[r, j] = np.sum(a * c.count) / np.sum(c.count) if a.size else 0.0
    shp = x.shape[:-1]
    peak = peak.reshape(shp + (k,))
    amp = amp.reshape(shp + (k,))
    return RainflowIntervalStats(peak, amp, peak.mean(-1), peak.std(-1), amp.mean(-1), amp.std(-1))
