"""Shared test helpers: paths, running the CLI in-process and as a real subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
SHARED = ROOT.parent / "shared"
REAL_DATA = SHARED / "data" / "real" / "berkeley_shake_table"


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run ``python -m tbmcal.cli ARGS`` in a subprocess; returns the completed process."""
    env = dict(os.environ)
    return subprocess.run(
        [sys.executable, "-m", "tbmcal.cli", *args],
        cwd=cwd or ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture
def cli():
    return run_cli
