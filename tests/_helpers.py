"""Shared test helpers: paths and running the CLI (in this process, or as a real subprocess)."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import traceback
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
#: the Berkeley shake-table logs, copied into the repository (BSD 2-Clause, README beside them)
REAL_DATA = ROOT / "measurements" / "real" / "berkeley_shake_table"


def run_cli(
    *args: str, cwd: Path | None = None, timeout: float = 600, isolated: bool = False
) -> subprocess.CompletedProcess:
    """``tbmcal ARGS`` as a completed process (returncode, stdout, stderr): by default
    ``tbmcal.cli.main`` in this process, in ``cwd`` (no interpreter start, no imports paid
    again); ``isolated=True``: ``python -m tbmcal.cli ARGS`` in a real subprocess (what the
    smoke tests check: the entry point, signals, process-wide state)."""
    if isolated:
        return run_cli_subprocess(*args, cwd=cwd, timeout=timeout)
    from tbmcal.cli import main

    argv = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    before = os.getcwd()
    show = warnings.showwarning  # main replaces it for its "tbmcal: warning:" lines
    try:
        os.chdir(cwd or ROOT)
        with (
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
            warnings.catch_warnings(),
        ):
            warnings.simplefilter("default")  # as a fresh interpreter: each warning once
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's usage errors, --help, --version
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
            except Exception:  # noqa: BLE001 - --debug: the traceback, exit 1 as python's
                err.write(traceback.format_exc())
                code = 1
    finally:
        os.chdir(before)
        warnings.showwarning = show
    return subprocess.CompletedProcess(["tbmcal", *argv], code, out.getvalue(), err.getvalue())


def run_cli_subprocess(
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


def _stage_groups(stages) -> list[str]:
    """Each history.csv row's stage group: 'target', or the stand-in ('frf', 'modal') of a
    stage named 'frf:screen', 'modal:hooke-jeeves[1]' ..."""
    return [s.split(":")[0] if ":" in s else "target" for s in map(str, stages)]


def target_rows(path: Path) -> int:
    """history.csv's rows of the target's own evaluations (the stand-ins' rows come first and
    cost no simulation); 0 while the file is absent or has no row."""
    import pandas as pd

    try:
        hist = pd.read_csv(path)
    except (OSError, ValueError):
        return 0
    if "stage" not in hist.columns:
        return len(hist)
    return _stage_groups(hist["stage"]).count("target")


def stage_points(history) -> list[tuple]:
    """(stage group, unit-cube point) of each history.csv row: each is evaluated once (the two
    stand-ins screen the same points, each once)."""
    cols = [c for c in history.columns if c.startswith("unit.")]
    groups = _stage_groups(history["stage"])
    return [(g, *r) for g, r in zip(groups, history[cols].to_numpy(), strict=True)]
