"""Shared cases of the identification tests: chain logs as arrays, and matching modes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from chain_logs import TRUTHS, ZETA, write_chain_log

FREQ_TOL = 0.005  # relative
ZETA_TOL = 0.10  # relative

#: input-output: the default 30 s, 1 kHz logs (force measured)
IO_CASES = [(0, 0), (0, 1), (1, 0), (1, 1)]  # (truth, seed)
#: output-only: (truth, seed, force_dof). 600 s at 200 Hz: the damping of a mode driven by an
#: unknown white force cannot be estimated better than about 1/sqrt(ζ ω T) (relative standard
#: deviation; 19 % for the 7 Hz modes over 30 s, 4.4 % over 600 s), so a 30 s log cannot meet a
#: 10 % tolerance; see tests/identify/test_chain.py
OO_CASES = [(0, 2, 0), (0, 3, 1), (1, 2, 0), (1, 3, 1)]


def chain_arrays(path: Path, truth: int, seed: int, **kw):
    """(log, outputs (3, n), force (1, n), fs) of a chain log written to ``path``."""
    log = write_chain_log(path, TRUTHS[truth], seed=seed, **kw)
    d = np.loadtxt(log.path, delimiter=",", skiprows=1)
    fs = 1.0 / (d[1, 0] - d[0, 0])
    return log, d[:, 2:].T, d[:, 1][None, :], fs


def match(truth_hz: np.ndarray, modes) -> tuple[np.ndarray, np.ndarray]:
    """Relative frequency and damping errors of the identified mode nearest each true one."""
    f = modes.frequency_hz
    assert f.size, "no modes identified"
    idx = [int(np.argmin(np.abs(f - t))) for t in truth_hz]
    return f[idx] / truth_hz - 1.0, modes.damping_ratio[idx] / ZETA - 1.0
