"""An independent generator of chain logs for identification tests (not tbmcal's integrator).

A chain ground–k1–m1–k2–m2–…–kn–mn with classical modal damping ζ, driven by a random force on
one mass. The response is the exact discretisation of the continuous state-space model for a
force that is linear between samples (first-order hold: scipy.signal.cont2discrete 'foh', then
dlsim), so it carries no Newmark period error. Accelerations get Gaussian noise of ``noise`` ×
each channel's RMS; the force is logged clean (or not at all, for output-only cases).
"""

from __future__ import annotations

import functools
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import signal

#: the issue's case: masses 4e4–2.4e5 kg, stiffnesses 6e8–3e9 N/m; three truths
MASSES = (2.4e5, 1.2e5, 8.0e4, 4.0e4)
TRUTHS = (
    (3.0e9, 1.5e9, 1.0e9, 6.0e8),
    (1.2e9, 2.6e9, 7.0e8, 1.6e9),
    (2.0e9, 8.0e8, 2.4e9, 9.0e8),
)
ZETA = 0.02


def chain_matrices(m, k) -> tuple[np.ndarray, np.ndarray]:
    """Mass and stiffness matrices of the chain (k[0] to ground)."""
    n = len(m)
    K = np.zeros((n, n))
    for i, ki in enumerate(k):
        K[i, i] += ki
        if i > 0:
            K[i - 1, i - 1] += ki
            K[i - 1, i] -= ki
            K[i, i - 1] -= ki
    return np.diag(np.asarray(m, float)), K


def chain_modes(m, k, zeta=ZETA) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies (Hz, ascending) and mass-normalised shapes (n, n) of the chain."""
    M, K = chain_matrices(m, k)
    sm = np.sqrt(np.diag(M))
    w2, v = np.linalg.eigh(K / np.outer(sm, sm))
    return np.sqrt(w2) / (2 * np.pi), v / sm[:, None]


def chain_response(m, k, zeta, fs, force, dof=0) -> np.ndarray:
    """Accelerations (n, len(force)) at rate fs (Hz) for a force (N) on ``dof``, exact for a
    force linear between samples."""
    M, K = chain_matrices(m, k)
    n = len(m)
    _, phi = chain_modes(m, k)
    w = 2 * np.pi * chain_modes(m, k)[0]
    Mphi = M @ phi
    C = (Mphi * (2 * zeta * w)) @ Mphi.T
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.zeros((2 * n, 1))
    B[n + dof, 0] = 1.0 / M[dof, dof]
    Cout = np.hstack([-Minv @ K, -Minv @ C])
    D = Minv[:, [dof]]
    Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, Cout, D), 1.0 / fs, method="foh")
    _, y, _ = signal.dlsim((Ad, Bd, Cd, Dd, 1.0 / fs), force[:, None])
    return y.T


@dataclass(frozen=True)
class ChainLog:
    path: Path
    k: tuple[float, ...]
    frequencies_hz: np.ndarray
    sensors: tuple[int, ...]


def write_chain_log(
    path: Path,
    k=TRUTHS[0],
    *,
    seed: int = 0,
    m=MASSES,
    zeta: float = ZETA,
    fs: float = 1000.0,
    duration_s: float = 30.0,
    noise: float = 0.05,
    sensors=(0, 2, 3),
    force_dof: int = 0,
    force_rms_n: float = 2.0e5,
) -> ChainLog:
    """Write time_s, F_N and A<i> columns (m/s²) of the chain driven by a random force
    (white, band-limited to 0.5–0.3·fs Hz) on ``force_dof``; returns what was used. Each
    distinct log is generated once per test run (:func:`_log_text`) and copied after that."""
    key = (tuple(map(float, k)), int(seed), tuple(map(float, m)), float(zeta), float(fs),
           float(duration_s), float(noise), tuple(map(int, sensors)), int(force_dof),
           float(force_rms_n))  # fmt: skip
    Path(path).write_text(_log_text(*key))
    return ChainLog(Path(path), tuple(k), chain_modes(m, k)[0], tuple(sensors))


@functools.lru_cache(maxsize=32)
def _log_text(k, seed, m, zeta, fs, duration_s, noise, sensors, force_dof, force_rms_n) -> str:
    """The CSV text of :func:`write_chain_log`'s log (its arguments, hashable)."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs)) + 1
    sos = signal.butter(4, [0.5, 0.3 * fs], "bandpass", fs=fs, output="sos")
    f = signal.sosfiltfilt(sos, rng.standard_normal(n))
    f *= force_rms_n / np.sqrt(np.mean(f**2))
    acc = chain_response(m, k, zeta, fs, f, force_dof)[list(sensors)]
    acc += noise * np.sqrt(np.mean(acc**2, axis=1, keepdims=True)) * rng.standard_normal(acc.shape)
    cols = {"time_s": np.arange(n) / fs, "F_N": f}
    cols.update({f"A{i + 1}": a for i, a in zip(sensors, acc, strict=True)})
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols),
               comments="", fmt="%.10g")  # fmt: skip
    return buf.getvalue()


def chain_config(
    log: ChainLog,
    *,
    m=MASSES,
    factor: float = 25.0,
    bounds: dict | None = None,
    measured_force: bool = True,
    metric: str = "waveform",
    start: tuple[float, ...] | None = None,
    dt: float = 2.5e-4,
    optimizer: dict | None = None,
    seed: int = 1,
) -> dict:
    """A tbmcal config for the log: stiffnesses bounded log-uniformly over ``factor`` around
    the geometric middle of the chain's range (6e8–3e9), starting from the middle of the
    bounds (``start`` overrides), modal damping known."""
    mid = float(np.sqrt(6e8 * 3e9))
    lo, hi = mid / float(np.sqrt(factor)), mid * float(np.sqrt(factor))
    n = len(m)
    bounds = bounds or {}
    start = start or tuple(
        float(np.sqrt(np.prod(bounds.get(f"k{i + 1}", (lo, hi))))) for i in range(n)
    )
    springs = [{"name": "k1", "between": ["m1.x", "ground"], "k": start[0]}] + [
        {"name": f"k{i + 1}", "between": [f"m{i}.x", f"m{i + 1}.x"], "k": start[i]}
        for i in range(1, n)
    ]
    cfg = {
        "name": "chain",
        "model": {
            "bodies": [
                {"name": f"m{i + 1}", "mass": float(mi), "dofs": ["x"]} for i, mi in enumerate(m)
            ],
            "springs": springs,
            "damping": {"modal_zeta": ZETA},
            "dt": dt,
        },
        "measurement": {
            "file": str(log.path),
            "time_column": "time_s",
            "units": "m/s2",
            "segment": {"start_s": 2.0, "duration_s": 25.0},
        },
        "sensors": [
            {"name": f"a{i + 1}", "channel": f"A{i + 1}", "dof": f"m{i + 1}.x"} for i in log.sensors
        ],
        "targets": {"metric": metric, "error": "relative_rms"},
        "calibrate": {
            "parameters": {
                f"k{i + 1}": {
                    "bounds": list(bounds.get(f"k{i + 1}", (lo, hi))),
                    "scale": "log",
                    "initial": float(start[i]),
                }
                for i in range(n)
            },
            "seed": seed,
        },
    }
    if measured_force:
        cfg["excitation"] = [{"dof": "m1.x", "channel": "F_N"}]
    if optimizer:
        cfg["calibrate"]["optimizer"] = optimizer
    return cfg
