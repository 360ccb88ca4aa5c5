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

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from make_synthetic import TRUTH, write_log  # noqa: E402

K_TRUE = tuple(TRUTH["k_N_per_m"])
K_DRIFTED = (K_TRUE[0], 0.75 * K_TRUE[1], K_TRUE[2], K_TRUE[3])


def make_log(
    path: str | Path,
    k=K_TRUE,
    seed: int = 1,
    duration_s: float = 6.0,
    fs: float = 200.0,
    noise: float = 0.03,
) -> Path:
    """Write one synthetic log of the chain with stiffnesses ``k`` (see ``write_log``)."""
    path = Path(path)
    return write_log(path, np.random.default_rng(seed), k, duration_s, fs, noise)


def main() -> None:
    for day in range(1, 7):
        k = K_TRUE if day <= 4 else K_DRIFTED
        tag = "truth" if day <= 4 else "k2drift25pct"
        make_log(HERE / f"2026-12-0{day}T0800_synthetic_{tag}.csv", k, seed=100 + day)


if __name__ == "__main__":
    main()
