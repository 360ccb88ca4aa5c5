"""Shared fixtures of the report tests: one real (small) fit per session, and its report."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def fit_run(synthetic_fit) -> Path:
    """A finished run directory of a real 60-evaluation fit (tests/conftest.py, shared)."""
    return synthetic_fit.run_dir


@pytest.fixture(scope="session")
def report(fit_run):
    """The report of fit_run, rendered once."""
    from tbmcal.report import render_report

    return render_report(fit_run)


@pytest.fixture(scope="session")
def fit_json(fit_run) -> dict:
    return json.loads((fit_run / "fit.json").read_text())


@pytest.fixture()
def run_copy(fit_run, tmp_path) -> Path:
    """A copy of the finished run (without its report) to modify."""
    dst = tmp_path / "copy"
    shutil.copytree(fit_run, dst, ignore=shutil.ignore_patterns("report*"))
    return dst
