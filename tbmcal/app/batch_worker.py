"""One log of a batch: its time and keys, the batch options, its config and the work that
calibrates it (run in a worker: inline, a process or a dask task)."""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import shutil
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from .._io import atomic_write_text
from .._spec import from_mapping, option
from .._validate import as_int
from ..config import Config
from ..exceptions import ConfigError, DataError
from ..rundir_schema import FIT_JSON

WARM_MODES = ("reference", "previous", "none")
STATE_FILE = "batch.json"
STATE_VERSION = 1
_DEFAULT_BUDGET = 2000  # the optimizers' default max_evals


@dataclass
class LogOutcome:
    """One log of the batch: where it is, what happened to it, its fit summary."""

    file: Path
    sha256: str
    log_time: datetime
    log_time_source: str
    key: str
    run_dir: Path
    status: str = "pending"  # ok | failed | skipped (this run)
    result: str = ""  # ok | failed: the log's (possibly earlier) calibration outcome
    reason: str = ""
    failure_kind: str = ""  # data | error | interrupted
    start: str = ""  # cold | warm | cold-fallback
    summary: dict[str, Any] | None = None

    @property
    def name(self) -> str:
        return self.file.name


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


# -- log time and keys -------------------------------------------------------------------------
_NAME_TIME = re.compile(
    r"^(?P<Y>\d{4})(?P<s>-?)(?P<m>\d{2})(?P=s)(?P<d>\d{2})"
    r"(?:[T_ ](?P<H>\d{2})[:\-h]?(?P<M>\d{2})(?:[:\-]?(?P<S>\d{2}))?)?(?!\d)"
)


def log_time(path: str | Path) -> tuple[datetime, str]:
    """The time of a log: (time, "name") from a date at the start of the file name, else
    (modification time, "mtime"); naive datetimes in UTC."""
    path = Path(path)
    m = _NAME_TIME.match(path.name)
    if m:
        try:
            return (
                datetime(
                    int(m["Y"]),
                    int(m["m"]),
                    int(m["d"]),
                    int(m["H"] or 0),
                    int(m["M"] or 0),
                    int(m["S"] or 0),
                ),
                "name",
            )
        except ValueError:
            pass
    mtime = path.stat().st_mtime
    return datetime.fromtimestamp(mtime, UTC).replace(tzinfo=None, microsecond=0), "mtime"


def _config_key(cfg: Config) -> str:
    """sha256 of the config's content that shapes a fit: the mapping without
    ``measurement.file`` (each log replaces it) and the ``batch`` section, canonical JSON (so
    comments and formatting do not count)."""
    data = dict(cfg.data)
    data.pop("batch", None)
    if isinstance(data.get("measurement"), Mapping):
        data["measurement"] = {k: v for k, v in data["measurement"].items() if k != "file"}
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


# -- options -----------------------------------------------------------------------------------
def _warm_optimizer(value: Any, key: str) -> Mapping[str, Any] | str:
    if not isinstance(value, Mapping | str):
        raise ConfigError(f"expected a mapping, found {value!r}", key=key)
    return dict(value) if isinstance(value, Mapping) else value


@dataclass(frozen=True, kw_only=True)
class BatchOptions:
    """The ``batch:`` section: which logs (``pattern``), how each starts (``warm_start``, the
    ``reference`` log, ``warm_optimizer``, ``fallback_ratio``: a warm fit whose objective is
    above this × the start's is redone cold), when a change is drift (``drift_z``, optional
    ``drift_min_pct`` %) and how often ``--watch`` polls (``poll_s``, s)."""

    pattern: str = option("*.csv", "str")
    warm_start: str = option("reference", WARM_MODES)
    reference: str | None = option(None, "str")
    drift_min_pct: float = option(0.0, "float0")
    drift_z: float = option(3.0, "float+")
    threshold_pct: float | None = option(None, "float0")  # deprecated alias of drift_min_pct
    fallback_ratio: float = option(2.0, "float+")
    poll_s: float = option(30.0, "float+")
    warm_optimizer: Mapping[str, Any] | str | None = option(None, _warm_optimizer)


def batch_options(cfg: Config) -> BatchOptions:
    """The config's ``batch`` section validated, with the defaults (what ``tbmcal check``
    checks, with the optimizers of a first and a warm-started log); ConfigError naming file
    and key otherwise."""
    opts = _options(cfg, {})
    _check_optimizer_specs(cfg, *_optimizer_specs(cfg, None, opts.warm_optimizer))
    return opts


def _options(cfg: Config, overrides: Mapping[str, Any]) -> BatchOptions:
    """The ``batch`` section with ``overrides`` (run_batch's keywords; None: not given)."""
    section = cfg.data.get("batch") or {}
    try:
        given = {k: v for k, v in overrides.items() if v is not None}
        data = {**section, **given} if isinstance(section, Mapping) else section
        opts = from_mapping(BatchOptions, data, "batch")
        if opts.threshold_pct is not None:
            if "drift_min_pct" in section or "drift_min_pct" in given:
                raise ConfigError(
                    "give drift_min_pct only (threshold_pct is its deprecated alias)",
                    key="batch.threshold_pct",
                )
            warnings.warn(
                "batch.threshold_pct is deprecated: drift is flagged by the intervals of the "
                "estimates (z-score); batch.drift_min_pct is the optional minimum change",
                FutureWarning,
                stacklevel=3,
            )
            opts = replace(opts, drift_min_pct=opts.threshold_pct, threshold_pct=None)
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    return opts


def _optimizer_specs(
    cfg: Config, max_evals: int | None, warm: Any
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(full, warm) optimizer specs (checked by :func:`_check_optimizer_specs`)."""
    from ..calibration.optimizers import optimizer_section

    cal = cfg.data.get("calibrate") or {}
    try:
        full = optimizer_section(cal.get("optimizer"))
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    if max_evals is not None:
        full.pop("n_trials", None)
        full["max_evals"] = as_int(max_evals, "max_evals", minimum=1)
    budget = int(full.get("max_evals") or full.get("n_trials") or _DEFAULT_BUDGET)
    if warm is None and (cfg.data.get("targets") or {}).get("error") == "relative_rms":
        # the objective is a root sum of squares: from a start close to the optimum least
        # squares converges in a few Jacobians (batch demo: 50-65 evaluations, lower objective
        # on every log than Hooke-Jeeves with its whole 150)
        warm_spec: dict[str, Any] = {"name": "least-squares", "max_evals": max(60, budget // 4)}
    elif warm is None:
        warm_spec = {"name": "hooke-jeeves", "step": 0.05, "max_evals": max(60, budget // 4)}
    else:
        warm_spec = {"name": warm} if isinstance(warm, str) else dict(warm)
        warm_spec.setdefault("max_evals", max(60, budget // 4))
    return full, warm_spec


def _check_optimizer_specs(cfg: Config, full: Mapping[str, Any], warm: Mapping[str, Any]) -> None:
    """ConfigError naming the key for a wrong optimizer spec. Checked when a pass has a log to
    calibrate: an unchanged log's key holds these specs, so they were checked when it ran (and
    a rerun with nothing new does not import the optimizers)."""
    from ..calibration.optimizers import get_optimizer

    try:
        get_optimizer(full)
        get_optimizer(warm, key="batch.warm_optimizer")
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None


def _log_config(cfg: Config, log: Path, initial: Mapping[str, float] | None,
                optimizer: Mapping[str, Any]) -> Config:  # fmt: skip
    """CONFIG with the log as measurement.file, the optimizer and (warm) initial values."""
    data = copy.deepcopy(dict(cfg.data))
    data.pop("batch", None)
    data["measurement"] = {**data["measurement"], "file": str(log)}
    cal = data.setdefault("calibrate", {})
    cal["optimizer"] = dict(optimizer)
    if initial:
        params = cal.get("parameters") or {}
        for name, value in initial.items():
            spec = params.get(name)
            if not isinstance(spec, Mapping) or spec.get("fixed"):
                continue
            spec = dict(spec)
            spec.pop("value", None)
            spec["initial"] = float(value)
            params[name] = spec
    return cfg.with_data(data)


# -- the work for one log (runs in a worker) -----------------------------------------------------
def _write_state(run_dir: Path, state: Mapping[str, Any]) -> None:
    atomic_write_text(run_dir / STATE_FILE, json.dumps(state, indent=2, default=str))


def _read_state(run_dir: Path) -> dict[str, Any] | None:
    try:
        state = json.loads((run_dir / STATE_FILE).read_text())
    except (OSError, ValueError):
        return None
    return state if isinstance(state, dict) else None


def _calibrate_log(job: dict[str, Any]) -> dict[str, Any]:
    """Calibrate one log (warm, falling back to cold); returns the outcome as a plain dict.

    Never raises for a bad log or an interruption: the outcome says what happened.
    """
    from .._lock import RunLocked
    from .._outdir import mark
    from .fitting import FitInterrupted, fit

    cfg: Config = job["config"]
    log, run_dir = Path(job["log"]), Path(job["run_dir"])
    mark(run_dir, "tbmcal batch")  # the batch's own folder: its state file is tbmcal's
    old = _read_state(run_dir) or {}
    resume = bool(job["resume"] and old.get("key") == job["key"] and old.get("state") == "running")
    initial, attempt = job["initial"], "warm" if job["initial"] else "cold"
    if resume:
        initial, attempt = old.get("initial"), old.get("attempt", attempt)
        resume = _fit_is_attempts(run_dir, job["log_sha256"], attempt)
    state: dict[str, Any] = {
        "version": STATE_VERSION,
        "key": job["key"],
        "log": str(log),
        "log_sha256": job["log_sha256"],
        "config_key": job["config_key"],
        "config_sha256": job["config_sha256"],
        "state": "running",
        "attempt": attempt,
        "initial": initial,
        "start_from": job.get("start_from") if not resume else old.get("start_from"),
        "start_objective": job.get("start_objective") if not resume else old.get("start_objective"),
    }

    def run(kind: str, resume_fit: bool):
        state["attempt"] = kind
        _write_state(run_dir, state)
        spec = job["warm_spec"] if kind == "warm" else job["full_spec"]
        c = _log_config(cfg, log, initial if kind == "warm" else None, spec)
        return fit(c, out=run_dir, seed=job["seed"], resume=resume_fit, workers=1,
                   progress=False)  # fmt: skip

    out: dict[str, Any] = {"result": "failed", "reason": "", "failure_kind": "", "start": ""}
    try:
        if attempt == "warm":
            res = run("warm", resume)
            resume = False
            s = res.summary
            ref = state["start_objective"]
            ratio = job["fallback_ratio"]
            poor = s["status"] != "ok" or not _finite(s.get("objective_after"))
            if not poor and ref is not None and _finite(ref):
                poor = s["objective_after"] > ratio * max(float(ref), 1e-300)
            if poor:
                shutil.copyfile(run_dir / FIT_JSON, run_dir / "warm_attempt.json")
                state["warm_objective"] = s.get("objective_after")
                res = run("cold-fallback", False)
                out["start"] = "cold-fallback"
            else:
                out["start"] = "warm"
        else:
            res = run(attempt, resume)
            out["start"] = attempt
        s = res.summary
        out["summary"] = s
        if s["status"] == "ok":
            out["result"] = "ok"
        else:
            out["failure_kind"] = "data"
            out["reason"] = f"fit {s['status']}: {s.get('message') or ''}".strip()
    except (FitInterrupted, KeyboardInterrupt) as exc:
        out.update(failure_kind="interrupted", reason=str(exc) or "interrupted")
        return out  # state stays 'running': resume continues this fit
    except RunLocked as exc:  # another live process fits in this run directory: not final
        out.update(failure_kind="error", reason=str(exc))
        return out
    except (ConfigError, DataError) as exc:
        out.update(failure_kind="data", reason=str(exc))
    except Exception as exc:  # noqa: BLE001 - recorded per log; the batch goes on
        out.update(failure_kind="error", reason=f"{type(exc).__name__}: {exc}")
    state.update(
        state="done",
        result=out["result"],
        reason=out["reason"],
        failure_kind=out["failure_kind"],
        start=out["start"],
        finished_utc=datetime.now(UTC).isoformat(timespec="seconds"),
    )
    _write_state(run_dir, state)
    return out


def _fit_is_attempts(run_dir: Path, log_sha256: str, attempt: str) -> bool:
    """Whether the fit files in run_dir belong to the attempt batch.json names (so that
    ``fit(resume=True)`` continues it). Not when a kill came after batch.json recorded the
    attempt and before its fit wrote its first fit.json: fit.json is then still an earlier
    log's, or the finished warm attempt's (copied to warm_attempt.json) for a cold fallback."""
    fit_json = run_dir / FIT_JSON
    fit = _read_json(fit_json)
    if fit is None:
        return True
    shas = fit.get("measurement_sha256")
    if shas is None:
        shas = [m.get("sha256") for m in fit.get("measurement") or [] if isinstance(m, dict)]
    if shas and log_sha256 not in shas:
        return False
    if attempt == "cold-fallback":
        try:
            return (run_dir / "warm_attempt.json").read_bytes() != fit_json.read_bytes()
        except OSError:
            return True
    return True


def _finite(x: Any) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False
