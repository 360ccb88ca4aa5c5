"""Generate the synthetic logs in this folder (run: python measurements/make_synthetic.py).

synthetic_chain4_noise3pct.csv — a 4-mass chain (ground–k1–m1–k2–m2–k3–m3–k4–m4) with the
documented truth below, driven by a measured random force on m4 and m2 (band-limited 0.5–30 Hz,
piecewise linear between the 200 Hz samples). The response is computed independently of tbmcal
with scipy.signal.lsim on the continuous state-space model (exact for piecewise-linear input,
evaluated at 1 kHz), sampled at 200 Hz; Gaussian noise of 3 % of each channel's RMS is added to
the accelerations (the forces are logged clean). Columns: time_s, F2_N, F4_N, A1..A4 (m/s²).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import signal

HERE = Path(__file__).resolve().parent
TRUTH = {
    "masses_kg": [200.0, 150.0, 120.0, 100.0],
    "k_N_per_m": [4.0e6, 3.0e6, 2.5e6, 2.0e6],
    "modal_zeta": 0.02,
}
FS, DURATION, UP = 200.0, 20.0, 5


def chain_matrices(m, k):
    n = len(m)
    K = np.zeros((n, n))
    for i, ki in enumerate(k):
        K[i, i] += ki
        if i > 0:
            K[i - 1, i - 1] += ki
            K[i - 1, i] -= ki
            K[i, i - 1] -= ki
    return np.diag(m), K


def chain_response(m, k, zeta, t, forces):
    """Accelerations (n, len(t)) of the chain under forces {dof index: samples on t}."""
    M, K = chain_matrices(m, k)
    w2, v = np.linalg.eigh(K / np.sqrt(np.outer(m, m)))
    phi = v / np.sqrt(np.asarray(m))[:, None]
    w = np.sqrt(w2)
    Mphi = M @ phi
    C = (Mphi * (2 * zeta * w)) @ Mphi.T
    n = len(m)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.zeros((2 * n, n))
    B[n:] = Minv
    Cout = np.hstack([-Minv @ K, -Minv @ C])
    U = np.zeros((t.size, n))
    for i, f in forces.items():
        U[:, i] = f
    _, y, _ = signal.lsim((A, B, Cout, Minv), U, t)
    return y.T


def write_log(path, rng, k, duration_s=DURATION, fs=FS, noise=0.03):
    """Write a log of the chain with stiffnesses ``k``: random forces on m2 and m4 (0.5-30 Hz,
    300 and 500 N RMS), the lsim response at UP x fs (forces linear in between) sampled at fs,
    Gaussian noise of ``noise`` x each acceleration's RMS. Columns time_s, F2_N, F4_N, A1..A4."""
    n = int(round(duration_s * fs)) + 1
    t = np.arange(n) / fs
    sos = signal.butter(4, [0.5, 30.0], "bandpass", fs=fs, output="sos")
    f2 = signal.sosfiltfilt(sos, rng.standard_normal(n))
    f4 = signal.sosfiltfilt(sos, rng.standard_normal(n))
    f2 *= 300.0 / np.sqrt(np.mean(f2**2))
    f4 *= 500.0 / np.sqrt(np.mean(f4**2))
    tf = np.arange((n - 1) * UP + 1) / (fs * UP)
    acc = chain_response(
        TRUTH["masses_kg"],
        list(k),
        TRUTH["modal_zeta"],
        tf,
        {1: np.interp(tf, t, f2), 3: np.interp(tf, t, f4)},
    )[:, ::UP]
    acc = acc + noise * np.sqrt(np.mean(acc**2, axis=1, keepdims=True)) * rng.standard_normal(
        acc.shape
    )
    np.savetxt(
        path,
        np.column_stack([t, f2, f4, *acc]),
        delimiter=",",
        header="time_s,F2_N,F4_N,A1,A2,A3,A4",
        comments="",
        fmt="%.8g",
    )
    return path


def main() -> None:
    rng = np.random.default_rng(20261213)
    write_log(HERE / "synthetic_chain4_noise3pct.csv", rng, TRUTH["k_N_per_m"])


if __name__ == "__main__":
    main()
