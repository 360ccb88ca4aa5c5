"""Generate the SYNTHETIC batch demo logs in this folder (run: python make_batch_demo.py).

Six short logs of the 4-mass chain of ../make_synthetic.py (same masses, modal damping 2 %,
random forces on m2 and m4 band-limited to 0.5-30 Hz, response by scipy.signal.lsim at 1 kHz,
sampled at 200 Hz, 3 % Gaussian noise on the accelerations), 6 s each, one per day, each with
its own random forces. Logs 1-4 use the documented stiffnesses k = 4.0e6, 3.0e6, 2.5e6, 2.0e6
N/m; logs 5-6 have k2 lowered by 25 % (2.25e6 N/m): the drift ``tbmcal batch`` should flag.
Columns: time_s, F2_N, F4_N, A1..A4 (m/s²). ``make_log`` is reused by tests and benchmarks.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy import signal

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from make_synthetic import TRUTH, chain_response  # noqa: E402

K_TRUE = tuple(TRUTH["k_N_per_m"])
K_DRIFTED = (K_TRUE[0], 0.75 * K_TRUE[1], K_TRUE[2], K_TRUE[3])
COLUMNS = ("time_s", "F2_N", "F4_N", "A1", "A2", "A3", "A4")


def make_log(
    path: str | Path,
    k=K_TRUE,
    seed: int = 1,
    duration_s: float = 6.0,
    fs: float = 200.0,
    noise: float = 0.03,
) -> Path:
    """Write one synthetic log (CSV, the columns above) of the chain with stiffnesses ``k``."""
    up = 5
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs)) + 1
    t = np.arange(n) / fs
    sos = signal.butter(4, [0.5, 30.0], "bandpass", fs=fs, output="sos")
    f2 = signal.sosfiltfilt(sos, rng.standard_normal(n))
    f4 = signal.sosfiltfilt(sos, rng.standard_normal(n))
    f2 *= 300.0 / np.sqrt(np.mean(f2**2))
    f4 *= 500.0 / np.sqrt(np.mean(f4**2))
    tf = np.arange((n - 1) * up + 1) / (fs * up)
    acc = chain_response(
        TRUTH["masses_kg"],
        list(k),
        TRUTH["modal_zeta"],
        tf,
        {1: np.interp(tf, t, f2), 3: np.interp(tf, t, f4)},
    )[:, ::up]
    acc = acc + noise * np.sqrt(np.mean(acc**2, axis=1, keepdims=True)) * rng.standard_normal(
        acc.shape
    )
    path = Path(path)
    np.savetxt(
        path,
        np.column_stack([t, f2, f4, *acc]),
        delimiter=",",
        header=",".join(COLUMNS),
        comments="",
        fmt="%.8g",
    )
    return path


def main() -> None:
    for day in range(1, 7):
        k = K_TRUE if day <= 4 else K_DRIFTED
        tag = "truth" if day <= 4 else "k2drift25pct"
        make_log(HERE / f"2026-12-0{day}T0800_synthetic_{tag}.csv", k, seed=100 + day)


if __name__ == "__main__":
    main()
