"""How much of a set of signals each mode carries: the verdict's test of what sensors can see.

The share of mode r in signals y (n_sensors, n) at fs Hz is the power of y projected on the
mode's shape ψ_r at the sensors within ±``HALF_BAND`` of its frequency, over the total power of
all sensors in the analysed band:

    share_r = Σ_{|f/f_r − 1| ≤ HALF_BAND} ψ̂_rᵀ Re G(f) ψ̂_r  /  Σ_{f in band} tr G(f),

G the cross-spectral density matrix (Welch, Hann window, segments of ``SEGMENT_S`` s or the
record) and ψ̂_r = ψ_r/‖ψ_r‖. Applied to the model's own simulated response under the fit's
excitation it says whether the model predicts a mode visible at these sensors (a mode of a
symmetric machine whose shape has a node at every sensor, or that the loads do not drive,
carries nothing); applied to the measured signals, how much of the logs a measured mode
explains. Shares of modes closer than the band overlap: a share is an upper bound.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

#: relative half-width of the band around each mode (the verdict's frequency tolerance)
HALF_BAND = 0.03
#: Welch segment length (s): a frequency resolution of 1/16 Hz, 1.6 % at 4 Hz
SEGMENT_S = 16.0


def mode_shares(
    y: np.ndarray,
    fs: float,
    frequency_hz: np.ndarray,
    shapes: np.ndarray,
    band_hz: tuple[float, float] | None = None,
) -> np.ndarray:
    """Share (k,) in [0, 1] of the power of y (n_sensors, n) that each of k modes (frequencies
    in Hz, shapes (k, n_sensors) at the same sensors) carries; see the module docstring."""
    y = np.atleast_2d(np.asarray(y, dtype=float))
    f_modes = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    psi = np.atleast_2d(np.asarray(shapes, dtype=float)).reshape(f_modes.size, y.shape[0])
    if f_modes.size == 0 or y.shape[1] < 8:
        return np.zeros(f_modes.size)
    nper = int(min(y.shape[1], max(64, round(SEGMENT_S * fs))))
    f, G = signal.csd(y[:, None, :], y[None, :, :], fs=fs, nperseg=nper, axis=-1)
    G = np.real(G)  # (p, p, nf): the projection of a real shape needs only the real part
    lo, hi = band_hz if band_hz is not None else (0.0, 0.5 * fs)
    in_band = (f >= lo) & (f <= hi)
    total = float(np.sum(np.trace(G[:, :, in_band], axis1=0, axis2=1)))
    if not total > 0:
        return np.zeros(f_modes.size)
    out = np.zeros(f_modes.size)
    for r, (fr, v) in enumerate(zip(f_modes, psi, strict=True)):
        norm = float(v @ v)
        near = in_band & (np.abs(f / max(fr, 1e-12) - 1.0) <= HALF_BAND)
        if norm > 0 and near.any():
            u = v / np.sqrt(norm)
            out[r] = float(np.einsum("i,ijf,j->", u, G[:, :, near], u)) / total
    return np.clip(out, 0.0, 1.0)
