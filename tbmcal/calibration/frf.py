"""Frequency response functions: measured (H1 estimator) and of a linear model (exact).

Measured: H1(f) = S_yu(f) S_uu(f)⁻¹ from Welch cross spectra (Bendat & Piersol, *Random Data*,
§7.2, eq. 7.27 for several inputs), with the multiple coherence γ²(f) = 1 − S_nn/S_yy of each
output: the share of its power the measured inputs explain linearly.

Model: the linearised model M ẍ + C ẋ + K x = B u, y = S·(x, ẋ or ẍ) + D u, evaluated exactly in
the frequency domain through the eigen decomposition of its first-order form (valid for any
damping, classical or not): H(ω) = Σ_r (c_r l_rᵀ B) / (iω − λ_r) + D.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import signal as sps


class MeasuredFRF(NamedTuple):
    """H1 estimate on ``f`` (Hz): ``H`` (nf, n_out, n_in), ``coherence`` (nf, n_out) multiple
    coherence, ``Syy`` (nf, n_out) output auto spectra (unit²/Hz)."""

    f: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    Syy: np.ndarray


def estimate_frf(y: np.ndarray, u: np.ndarray, fs: float, *, nperseg: int) -> MeasuredFRF:
    """H1 estimate of the FRF from inputs u (n_in, n) to outputs y (n_out, n) sampled at fs Hz
    (Hann window, 50 % overlap, mean removed)."""
    y = np.atleast_2d(np.asarray(y, float))
    u = np.atleast_2d(np.asarray(u, float))
    kw = {"fs": fs, "nperseg": nperseg, "detrend": "constant", "axis": -1}
    f, Suu = sps.csd(u[:, None, :], u[None, :, :], **kw)  # (n_in, n_in, nf): E[u_i* u_j]
    _, Syu = sps.csd(u[None, :, :], y[:, None, :], **kw)  # (n_out, n_in, nf): E[u_j* y_i]
    _, Syy = sps.welch(y, **kw)  # (n_out, nf)
    Suu = np.moveaxis(Suu, -1, 0)  # (nf, n_in, n_in), Suu[f, i, j] = E[u_i* u_j]
    Syu = np.moveaxis(Syu, -1, 0)  # (nf, n_out, n_in)
    # E[u_j* y_i] = Σ_k H_ik E[u_j* u_k], i.e. Syu = H Suuᵀ, so Hᵀ = Suu⁻¹ Syuᵀ per frequency
    H = np.swapaxes(np.linalg.solve(Suu, np.swapaxes(Syu, 1, 2)), 1, 2)
    Syy = Syy.T
    explained = np.einsum("fij,fjk,fik->fi", H.conj(), Suu, H).real
    coh = np.clip(explained / np.maximum(Syy, np.finfo(float).tiny), 0.0, 1.0)
    return MeasuredFRF(f, H, coh, Syy)


def model_frf(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    B: np.ndarray,
    S: np.ndarray,
    kind: np.ndarray,
    D: np.ndarray,
    f: np.ndarray,
) -> np.ndarray:
    """FRF (nf, n_out, n_in) of the model at frequencies f (Hz).

    M, C, K (n, n); B (n, n_in) load columns; S (n_out, n) sensor rows with ``kind`` (n_out,)
    0 acceleration, 1 velocity, 2 displacement; D (n_out, n_in) feedthrough (base excitation).
    """
    n = M.shape[0]
    Minv = np.diag(1.0 / np.diag(M)) if np.allclose(M, np.diag(np.diag(M))) else np.linalg.inv(M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -Minv @ K
    A[n:, n:] = -Minv @ C
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    Bs = W[:, n:] @ (Minv @ B)  # (2n, n_in) modal inputs
    w = 2 * np.pi * np.asarray(f, float)
    s = 1j * w
    G = 1.0 / (s[:, None] - lam[None, :])  # (nf, 2n)
    Vx = V[:n]  # displacement part of each eigenvector
    Sx = S @ Vx  # (n_out, 2n)
    # displacement response, then per output: × s (velocity) or × s² (acceleration)
    Hx = np.einsum("or,fr,ri->foi", Sx, G, Bs)
    power = np.where(kind == 0, 2, np.where(kind == 1, 1, 0))
    Hy = Hx * (s[:, None, None] ** power[None, :, None])
    return Hy + D[None, :, :]
