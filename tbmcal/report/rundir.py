"""Read a run directory (or a batch directory) into one tolerant record.

Reading never repairs anything and never fails on a missing or unreadable file inside the
directory: what is absent is listed in ``missing``, what could not be read in ``problems``, so
that a running, failed or interrupted fit still renders. Only a missing directory is an error.

A fit.json that says ``running`` is believed only while the run directory's lock (``.lock``,
see tbmcal._lock) is held by a live process: a run killed without a chance to write its
status (``kill -9``, a crash, a power cut) reads as ``interrupted`` (``killed`` is then true).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from tbmcal.data.units import G0
from tbmcal.exceptions import DataError
from tbmcal.rundir_schema import (
    BATCH_FILES,
    CALIBRATED_YAML,
    DRIFT_CSV,
    ERRORS_CSV,
    FIT_JSON,
    FRF_CSV,
    HISTORY_CSV,
    MAC_CSV,
    RUN_FILES,
    SIGNALS_CSV,
    SUMMARY_CSV,
    history_parameters,
)

__all__ = ["BATCH_FILES", "RUN_FILES", "RunData", "finite", "load_run"]


@dataclass
class RunData:
    """Everything a report shows, as read from ``path`` (None/empty where absent)."""

    path: Path
    #: fit.json: a FitRecord (see tbmcal.rundir_schema), a FitState while the fit runs
    fit: dict[str, Any] = field(default_factory=dict)
    errors: pd.DataFrame | None = None
    history: pd.DataFrame | None = None
    signals: pd.DataFrame | None = None
    frf: pd.DataFrame | None = None  # frf.csv: measured vs model FRF (optional)
    mac: pd.DataFrame | None = None  # mac.csv: measured vs model modes' MAC (optional)
    calibrated: dict[str, Any] | None = None
    summary: pd.DataFrame | None = None  # batch: summary.csv
    drift: pd.DataFrame | None = None  # batch: drift.csv
    runs: list[Path] = field(default_factory=list)  # batch: the run directories inside
    missing: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    #: the live process holding the run directory's lock (pid, host, ...), None when none does
    holder: dict[str, Any] | None = None
    #: the dead process's lock when a fit.json that says running was left by a killed run
    stale_lock: dict[str, Any] | None = None

    @property
    def killed(self) -> bool:
        """fit.json says running, but no live process holds the run directory: the run ended
        without writing its status (killed)."""
        return self.fit.get("status") == "running" and self.holder is None

    @property
    def is_batch(self) -> bool:
        return self.summary is not None or self.drift is not None

    @property
    def status(self) -> str:
        """ok | failed | interrupted | running | batch | unknown (no readable fit.json); a
        killed run (see ``killed``) is interrupted."""
        if self.killed:
            return "interrupted"
        if self.fit.get("status"):
            return str(self.fit["status"])
        return "batch" if self.is_batch else "unknown"

    @property
    def name(self) -> str:
        """The config's name (a batch: that of its runs' config), else the folder's."""
        if self.calibrated and isinstance(self.calibrated.get("name"), str):
            return self.calibrated["name"]
        cfg = self.fit.get("config")
        if cfg:
            return Path(cfg).stem
        if self.is_batch:
            for rd in self.runs:
                cal = _read_yaml(rd / CALIBRATED_YAML, RunData(rd))
                if cal and isinstance(cal.get("name"), str):
                    return cal["name"]
        return self.path.name

    @property
    def units(self) -> str:
        """The unit of the error table and of the plotted accelerations (g or m/s2)."""
        u = self.fit.get("units")
        if not u and self.errors is not None and "units" in self.errors:
            u = str(self.errors["units"].iloc[0]) if len(self.errors) else None
        return u or "m/s2"

    @property
    def signal_scale(self) -> float:
        """Factor from signals.csv (SI, m/s²) to the report's unit."""
        return 1.0 / G0 if self.units == "g" else 1.0

    def history_parameters(self) -> list[str]:
        """Calibrated parameter columns of history.csv (physical values), in file order."""
        return [] if self.history is None else history_parameters(self.history.columns)

    def parameter_scale(self, name: str) -> str:
        """linear | log: from fit.json, else log when the explored values span a decade."""
        spec = (self.fit.get("parameters") or {}).get(name) or {}
        if spec.get("scale") in ("linear", "log"):
            return spec["scale"]
        if self.history is not None and name in self.history:
            v = pd.to_numeric(self.history[name], errors="coerce").to_numpy(float)
            v = v[np.isfinite(v)]
            if v.size and v.min() > 0 and v.max() / v.min() >= 10:
                return "log"
        return "linear"


def _read_csv(path: Path, data: RunData) -> pd.DataFrame | None:
    if not path.exists():
        data.missing.append(path.name)
        return None
    try:
        # a growing history.csv may end in a torn line: skip it rather than fail
        return pd.read_csv(path, on_bad_lines="skip")
    except (OSError, ValueError) as exc:
        data.problems.append(f"{path.name} could not be read: {exc}")
        return None


def _read_json(path: Path, data: RunData) -> dict[str, Any]:
    if not path.exists():
        data.missing.append(path.name)
        return {}
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        data.problems.append(f"{path.name} could not be read: {exc}")
        return {}
    if not isinstance(obj, dict):
        data.problems.append(f"{path.name}: expected a JSON object, found {type(obj).__name__}")
        return {}
    return obj


def _read_yaml(path: Path, data: RunData) -> dict[str, Any] | None:
    if not path.exists():
        data.missing.append(path.name)
        return None
    try:
        import yaml

        obj = yaml.safe_load(path.read_text(encoding="utf-8"))
    except Exception as exc:  # noqa: BLE001 - any YAML problem is reported, not raised
        data.problems.append(f"{path.name} could not be read: {exc}")
        return None
    return obj if isinstance(obj, dict) else None


def load_run(run_dir: str | Path) -> RunData:
    """Read a run directory or a batch directory (summary.csv / drift.csv plus run dirs).

    Raises DataError naming the path when it does not exist or is not a directory.
    """
    path = Path(run_dir)
    if not path.exists():
        raise DataError(
            "run directory not found (expected a directory written by tbmcal fit)", file=str(path)
        )
    if not path.is_dir():
        raise DataError("expected a run directory, found a file", file=str(path))
    data = RunData(path=path)
    is_batch = any((path / f).exists() for f in BATCH_FILES) and not (path / FIT_JSON).exists()
    if is_batch:
        data.summary = _read_csv(path / SUMMARY_CSV, data)
        data.drift = _read_csv(path / DRIFT_CSV, data)
        data.runs = sorted(p.parent for p in path.glob(f"*/{FIT_JSON}"))
        return data
    from tbmcal._lock import LOCK_NAME, holder, read_lock

    data.holder = holder(path)  # before fit.json: a run that finishes meanwhile reads as done
    if data.holder is None:
        data.stale_lock = read_lock(path / LOCK_NAME) or None
    data.fit = _read_json(path / FIT_JSON, data)
    data.errors = _read_csv(path / ERRORS_CSV, data)
    data.history = _read_csv(path / HISTORY_CSV, data)
    data.signals = _read_csv(path / SIGNALS_CSV, data)
    for name in (FRF_CSV, MAC_CSV):  # optional: only where the logs give them
        if (path / name).exists():
            setattr(data, name.split(".")[0], _read_csv(path / name, data))
    data.calibrated = _read_yaml(path / CALIBRATED_YAML, data)
    if data.errors is None and data.fit.get("errors"):
        data.errors = pd.DataFrame(data.fit["errors"])
    return data


def finite(x: Any) -> float | None:
    """x as a float when it is a finite number, else None."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None
