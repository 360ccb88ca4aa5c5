"""Puts tests/ on sys.path so that test modules can ``from _helpers import ...``; the fixtures
many test folders share, computed once per test run."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def synthetic_fit(tmp_path_factory):
    """One real (small) fit of configs/synthetic_recovery.yaml for the whole run: 60
    evaluations of every stage, seed 1 (a FitResult; its run directory is not to be changed:
    copy it first)."""
    import warnings

    from _helpers import CONFIGS

    import tbmcal
    from tbmcal.exceptions import FitWarning

    out = tmp_path_factory.mktemp("synthetic_fit") / "run"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitWarning)  # a short fit: its verdict warns
        return tbmcal.fit(CONFIGS / "synthetic_recovery.yaml", out=out, max_evals=60, seed=1,
                          progress=False)  # fmt: skip
