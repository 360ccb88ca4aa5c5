"""fit(workers=N) sets the kernels' threads for that fit only."""

from __future__ import annotations

import numba
from _helpers import CONFIGS

from tbmcal.fitting import fit


def test_workers_do_not_leak_into_later_fits(tmp_path):
    before = numba.get_num_threads()
    fit(
        CONFIGS / "synthetic_recovery.yaml",
        out=tmp_path / "run",
        workers=1,
        max_evals=8,
        progress=False,
    )
    assert numba.get_num_threads() == before
