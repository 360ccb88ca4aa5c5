"""Shared test helpers: paths and running the CLI as a real subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
#: the Berkeley shake-table logs, copied into the repository (BSD 2-Clause, README beside them)
REAL_DATA = ROOT / "measurements" / "real" / "berkeley_shake_table"


def run_cli(
    *args: str, cwd: Path | None = None, timeout: float = 600
) -> subprocess.CompletedProcess:
    """Run ``python -m tbmcal.cli ARGS`` in a subprocess; returns the completed process."""
    return subprocess.run(
        [sys.executable, "-m", "tbmcal.cli", *map(str, args)],
        cwd=cwd or ROOT,
        env=dict(os.environ),
        capture_output=True,
        text=True,
        timeout=timeout,
    )
