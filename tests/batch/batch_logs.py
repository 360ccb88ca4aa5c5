"""Synthetic log folders for the batch tests (logs from measurements/batch_demo/make_batch_demo)."""

from __future__ import annotations

import copy
import sys
from datetime import datetime
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "measurements" / "batch_demo"
sys.path.insert(0, str(DEMO))

from make_batch_demo import K_DRIFTED, K_TRUE, make_log  # noqa: E402

TRUTH_LOGS = [f"2026-12-0{d}T0800_truth.csv" for d in (1, 2, 3, 4)]
DRIFT_LOG = "2026-12-05T0800_k2drift.csv"
CORRUPT_LOG = "2026-12-03T1200_corrupt.csv"


def write_config(folder: Path, first_log: Path, max_evals: int = 300) -> Path:
    """The demo config (4-mass chain, waveform metric) pointing at ``first_log``."""
    data = yaml.safe_load((DEMO / "batch_demo.yaml").read_text())
    data = copy.deepcopy(data)
    data["measurement"]["file"] = str(first_log)
    data["calibrate"]["optimizer"] = {"name": "auto", "max_evals": max_evals}
    path = folder / "chain.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def make_folder(folder: Path, *, drift: bool = True, corrupt: bool = True, n_truth: int = 4):
    folder.mkdir(parents=True, exist_ok=True)
    for i, name in enumerate(TRUTH_LOGS[:n_truth]):
        make_log(folder / name, K_TRUE, seed=10 + i)
    if drift:
        make_log(folder / DRIFT_LOG, K_DRIFTED, seed=20)
    if corrupt:
        (folder / CORRUPT_LOG).write_bytes(b"time_s,F2_N\n\x00\x01\xff garbage\n")
    return folder


def day_log(day: int, summary: dict | None, status: str, result: str):
    """A log of 2026-12-DD 08:00 with a hand-made fit summary (tests of the tables and the
    reference rules: no file behind it)."""
    from tbmcal.app.batch_worker import LogOutcome

    name = f"2026-12-{day:02d}T0800_log.csv"
    return LogOutcome(
        file=Path(name),
        sha256="0" * 64,
        log_time=datetime(2026, 12, day, 8),
        log_time_source="name",
        key="k",
        run_dir=Path(name).with_suffix(""),
        status=status,
        result=result,
        summary=summary,
    )
