"""Synthetic logs for the identification-hygiene tests, from a generator of their own.

Modal superposition of a small structure (mass matrix M, stiffness K, classical damping ζ):
every mode r is a 2-state block q̈_r + 2ζω_r q̇_r + ω_r² q_r = φ_rᵀ b u(t) with mass-normalised
shapes φ_r, and the sensors read accelerations Σ_r φ_r q̈_r (plus the base acceleration for a
base-driven structure, whose influence vector is b = -M·1). The continuous model is discretised
exactly for an input linear between samples (scipy.signal.cont2discrete 'foh') and run with
dlsim: neither tbmcal's integrator nor tests/chain_logs.py's chain builder.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal


@dataclass(frozen=True)
class Log:
    fs: float
    outputs: np.ndarray  # (n_sensors, n) accelerations, m/s²
    excitation: np.ndarray  # (1, n): the force (N) or base acceleration (m/s²) that drove it
    frequencies_hz: np.ndarray  # the structure's natural frequencies, ascending
    shapes: np.ndarray  # (n_modes, n_dofs) mass-normalised


def modal_response(M, K, zeta, fs, u, *, b, base=False) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations (n_dofs, len(u)) of every DOF, with the natural frequencies (Hz)."""
    w2, phi = linalg.eigh(K, M)  # K φ = ω² M φ, φᵀ M φ = I
    w = np.sqrt(w2)
    n = w.size
    A = np.zeros((2 * n, 2 * n))
    B = np.zeros((2 * n, 1))
    C = np.zeros((n, 2 * n))
    gamma = phi.T @ np.asarray(b, float)  # modal participation of the input
    for r in range(n):
        A[2 * r, 2 * r + 1] = 1.0
        A[2 * r + 1, 2 * r] = -w2[r]
        A[2 * r + 1, 2 * r + 1] = -2.0 * zeta * w[r]
        B[2 * r + 1, 0] = gamma[r]
        C[:, 2 * r] = -w2[r] * phi[:, r]  # q̈_r = γ_r u - 2ζω q̇ - ω² q
        C[:, 2 * r + 1] = -2.0 * zeta * w[r] * phi[:, r]
    D = (phi @ gamma)[:, None] + (1.0 if base else 0.0)  # absolute acceleration on a base
    sys = signal.cont2discrete((A, B, C, D), 1.0 / fs, method="foh")
    _, y, _ = signal.dlsim((*sys[:4], 1.0 / fs), np.asarray(u, float)[:, None])
    return y.T, w / (2 * np.pi)


def chain(masses, stiffnesses) -> tuple[np.ndarray, np.ndarray]:
    """M and K of a shear chain ground–k1–m1–k2–m2–…"""
    n = len(masses)
    K = np.zeros((n, n))
    for i, k in enumerate(stiffnesses):
        K[i, i] += k
        if i:
            K[[i - 1, i], [i - 1, i]] += k
            K[i - 1, i] -= k
            K[i, i - 1] -= k
    return np.diag(np.asarray(masses, float)), K


def _noisy(y: np.ndarray, noise: float, rng) -> np.ndarray:
    return y + noise * y.std(axis=1, keepdims=True) * rng.standard_normal(y.shape)


def _broadband(rng, n: int, fs: float, lo: float = 0.3) -> np.ndarray:
    sos = signal.butter(4, [lo, 0.4 * fs], "bandpass", fs=fs, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal(n))
    return x / x.std()


#: a 3-story shear chain on a base (modes 6.54, 9.10, 12.37 Hz)
MASSES = (1.0, 1.0, 0.8)
STIFF = (2.0e3, 1.6e3, 1.2e3)


def sine_driven(
    *, f0: float = 1.497, seed: int = 0, fs: float = 100.0, duration_s: float = 120.0
) -> Log:
    """The chain on a table driven by a distorted sine at f0 (harmonics 2 and 3 at 30 % and
    15 % of its amplitude) plus broadband motion of a fifth of its RMS; 2 % sensor noise."""
    rng = np.random.default_rng(seed)
    n = int(duration_s * fs)
    t = np.arange(n) / fs
    phase = rng.uniform(0, 2 * np.pi, 3)
    line = sum(
        a * np.sin(2 * np.pi * k * f0 * t + p)
        for k, a, p in zip((1, 2, 3), (1.0, 0.3, 0.15), phase, strict=True)
    )
    u = line / line.std() + 0.2 * _broadband(rng, n, fs)
    M, K = chain(MASSES, STIFF)
    y, f = modal_response(M, K, 0.02, fs, u, b=-np.diag(M), base=True)
    _, phi = linalg.eigh(K, M)
    return Log(fs, _noisy(y, 0.02, rng), u[None, :], f, phi.T)


def lagged(lags_s=(0.007, 0.042, 0.021), *, seed: int = 0, fs: float = 1000.0) -> Log:
    """The chain under broadband base motion; sensor i's clock runs lags_s[i] behind the
    base channel's (whole samples at fs); 60 s, 2 % noise."""
    rng = np.random.default_rng(seed)
    n = int(60 * fs)
    pad = int(round(max(lags_s) * fs))
    u = _broadband(rng, n + pad, fs)
    M, K = chain(MASSES, STIFF)
    y, f = modal_response(M, K, 0.02, fs, u, b=-np.diag(M), base=True)
    y = _noisy(y, 0.02, rng)
    shifted = np.array([yy[pad - int(round(lag * fs)) : pad - int(round(lag * fs)) + n]
                        for yy, lag in zip(y, lags_s, strict=True)])  # fmt: skip
    _, phi = linalg.eigh(K, M)
    return Log(fs, shifted, u[None, pad:], f, phi.T)


#: the close pair's shapes (rows, orthogonal): at sensors on DOFs 1 and 2 (0-based 0, 1) the
#: first two are the same to MAC 0.997, at all three they differ (MAC 0)
DIFFERENT = ((1.0, 1.0, 1.0), (1.0, 0.0, -1.0), (1.0, -2.0, 1.0))
ALIKE = ((1.0, 1.0, 1.0), (1.0, 0.9, -1.9), (-2.8, 2.9, -0.1))


def close_pair(
    *, shapes=DIFFERENT, seed: int = 0, fs: float = 100.0, duration_s: float = 600.0
) -> Log:
    """Three DOFs, unit masses, modes at 7.71, 7.84 (1.7 % apart) and 16 Hz with orthogonal
    shapes, ζ = 1 %, random forces on the three DOFs in fixed proportions (every mode driven);
    output-only, 2 % noise."""
    rng = np.random.default_rng(seed)
    phi = np.array(shapes, float)
    phi /= np.linalg.norm(phi, axis=1, keepdims=True)
    w = 2 * np.pi * np.array([7.71, 7.84, 16.0])
    K = phi.T @ np.diag(w**2) @ phi  # M = I: K = Φᵀ Ω² Φ with Φ orthonormal (rows = shapes)
    n = int(duration_s * fs)
    u = _broadband(rng, n, fs)
    y, f = modal_response(np.eye(3), K, 0.01, fs, u, b=np.array([1.0, -0.3, 0.2]))
    return Log(fs, _noisy(y, 0.02, rng), u[None, :], f, phi)


def lightly_damped(*, zeta: float = 0.001, seed: int = 3, fs: float = 100.0) -> Log:
    """The chain with ζ = 0.1 %, a broadband force on the first mass, 600 s, 2 % noise,
    output-only: modes as sharp as lines, but driven at random."""
    rng = np.random.default_rng(seed)
    u = _broadband(rng, int(600 * fs), fs)
    M, K = chain(MASSES, STIFF)
    y, f = modal_response(M, K, zeta, fs, u, b=np.array([1.0, 0.0, 0.0]))
    _, phi = linalg.eigh(K, M)
    return Log(fs, _noisy(y, 0.02, rng), u[None, :], f, phi.T)
