"""``tbmcal batch CONFIG DATA_DIR``: recalibrate on every log in a folder and watch the drift.

Every file in DATA_DIR matching ``pattern`` (default ``*.csv``) replaces CONFIG's
``measurement.file`` and is calibrated with CONFIG's settings by :func:`tbmcal.fitting.fit`
into ``<out>/<log stem>/`` (default ``out``: ``<output.dir or reports/<name>>/batch``).
``<out>/summary.csv`` has one row per log, ``<out>/drift.csv`` and ``<out>/drift.png`` the
calibrated values over time.

Order and log time
    Logs are processed in time order. The time of a log is a date at the start of its file
    name (``2026-12-01T0800_*``, ``2026-12-01T08:00:00*``, ``2026-12-01_080000*``,
    ``20261201T0800*``, ``20261201_0800*``, ``20261201*``, ...; taken as UTC, as written),
    else the file's modification time (UTC). summary.csv says which (``log_time_source``).

Incremental
    Each run directory holds ``batch.json`` with the log's key: sha256 of (the config's content
    without ``measurement.file`` and ``batch``, as canonical JSON, so comments and layout do
    not count; the log's sha256; the settings that change results: seed, optimizer and
    max_evals, warm-start settings). The files a config refers to (load files) are not hashed.
    A rerun skips a log whose key is unchanged and whose last outcome is final (ok, or a
    failure caused by the log itself); it recalibrates changed logs, picks up new ones and
    retries logs that failed for another reason. ``force=True`` recalibrates everything.
    summary.csv keeps a skipped log's outcome in ``status`` (ok logs read ``skipped``, failed
    ones stay ``failed``); ``this_run`` says whether this run calibrated it or left it
    unchanged. An unchanged log costs a stat and a sha256; its report is not rendered again.
    summary.csv is rewritten after every finished log, so an interrupted batch keeps what is
    done; ``resume=True`` also continues the interrupted log's fit (``fit(resume=True)``)
    instead of restarting it.

Warm start (``warm_start``: reference | previous | none; default reference)
    ``reference``: the reference log (``reference``, else the first log in time order; if it
    fails, the next one) is fitted cold with the config's optimizer; every other log starts
    from the reference's calibrated values (``initial``, clipped into the bounds) with a
    reduced search, ``warm_optimizer`` (default: least squares when ``targets.error`` is
    relative_rms, else Hooke-Jeeves with step 0.05 of the unit range; a quarter of the full
    budget, at least 60 evaluations). The start point depends only on the
    reference, so all other logs run in parallel and the results do not depend on the
    workers or the scheduler. ``previous``: each log starts from the previous ok log in time
    order (tracks gradual drift best, but the logs run one after the other). ``none``: every
    log is fitted cold. A warm fit whose status is not ok, or whose objective exceeds
    ``fallback_ratio`` (default 2) times its start log's objective, is refitted cold with the
    full strategy (its warm attempt is kept as ``warm_attempt.json``); summary.csv's
    ``start`` column says cold, warm or cold-fallback.

Drift
    drift.csv, per parameter and ok log: the value, its 95 % interval (``lower``, ``upper``;
    ``reference_lower``, ``reference_upper`` the reference's), ``change_pct`` relative to the
    reference log (``reference``, else the first ok log) and ``z``, the change in units of the
    combined uncertainty of the two estimates: z = (v − v_ref) / sqrt(σ² + σ_ref²), in log
    space (ln v − ln v_ref) for a log-scale parameter. σ comes from fit.json
    ``parameters.NAME``: a log-scale parameter's ``interval_95`` (half its log width / 1.96),
    else ``std``, else ``interval_95``'s half-width / 1.96; a summary with neither (an old run
    directory) falls back to the Gauss-Newton ``identifiability.unit_std`` mapped through the
    bounds (:func:`physical_band`), which is far narrower than log-to-log scatter.
    ``interval_source`` says which. ``flagged`` is true when |z| > 1.96 AND
    |change_pct| ≥ ``drift_min_pct`` (default 0: the intervals alone decide); a parameter
    without an interval (z empty) is flagged only on ``drift_min_pct`` when that is set.
    ``threshold_pct`` is a deprecated alias of ``drift_min_pct`` (a FutureWarning). drift.png
    draws each estimate with its interval as an error bar.

Failures
    A log that cannot be read, lacks a channel or makes the model diverge is recorded as
    failed with the error message as its reason and the batch goes on. ``failure_kind``:
    ``data`` (a ConfigError/DataError raised for this log, or a fit that ended with status
    failed) or ``error`` (anything else: a bug, a crashed worker). BatchResult.data_failures
    and .other_failures count them; BatchResult.exit_code is 0 unless an ``error`` failure
    happened (3).

Parallel
    ``workers=N`` runs N logs at once in processes of a ``spawn`` pool (each fit's numba
    kernels use one thread, so N workers use N cores); ``workers=1`` runs in this process,
    also with one thread. ``scheduler="tcp://host:port"`` (or a ``distributed.Client``) sends
    the same work to a Dask cluster (``pip install tbmcal[distributed]``); its workers must
    see the same file paths. The same seeds give the same results in every mode.

Config section (optional; function arguments override it)::

    batch: {pattern: "*.csv", warm_start: reference, reference: 2026-12-01T0800_run.csv,
            drift_min_pct: 0, fallback_ratio: 2.0, poll_s: 30,
            warm_optimizer: {name: hooke-jeeves, step: 0.05, max_evals: 200}}

Progress (logs done / total, ETA) goes to stderr on a terminal only. ``watch=True`` keeps
polling DATA_DIR every ``poll_s`` seconds and calibrates new or changed logs once their size
and modification time are stable across a poll; stop it with Ctrl-C.
"""

from __future__ import annotations

import concurrent.futures as cf
import copy
import hashlib
import io
import json
import math
import multiprocessing
import os
import re
import shutil
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ._io import atomic_write_text
from ._progress import Progress
from ._validate import as_float, as_int, as_str, check_keys
from .config import Config, load_config
from .exceptions import ConfigError, DataError, TbmcalError

__all__ = [
    "BATCH_KEYS",
    "BatchInterrupted",
    "BatchResult",
    "LogOutcome",
    "log_time",
    "parameter_sigma",
    "physical_band",
    "run_batch",
]

#: keys of the optional ``batch:`` config section
BATCH_KEYS = (
    "pattern",
    "warm_start",
    "reference",
    "drift_min_pct",
    "threshold_pct",
    "fallback_ratio",
    "poll_s",
    "warm_optimizer",
)
WARM_MODES = ("reference", "previous", "none")
STATE_FILE = "batch.json"
STATE_VERSION = 1
DEFAULTS: dict[str, Any] = {
    "pattern": "*.csv",
    "warm_start": "reference",
    "reference": None,
    "drift_min_pct": 0.0,
    "threshold_pct": None,  # deprecated alias of drift_min_pct
    "fallback_ratio": 2.0,
    "poll_s": 30.0,
    "warm_optimizer": None,
}
_DEFAULT_BUDGET = 2000  # the optimizers' default max_evals


class BatchInterrupted(TbmcalError):
    """The batch was interrupted; finished logs are on disk and a rerun continues."""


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


@dataclass
class BatchResult:
    """What a batch did: per-log outcomes, the summary and drift tables, counts."""

    out: Path
    logs: list[LogOutcome]
    summary: pd.DataFrame
    drift: pd.DataFrame
    fitted: int = 0
    wall_time_s: float = 0.0
    reference: str | None = None
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def counts(self) -> dict[str, int]:
        c = {"total": len(self.logs), "ok": 0, "failed": 0, "skipped": 0}
        for lg in self.logs:
            c[lg.status] = c.get(lg.status, 0) + 1
        c["fitted"] = self.fitted
        c["flagged"] = int(self.drift["flagged"].sum()) if len(self.drift) else 0
        return c

    @property
    def data_failures(self) -> int:
        """Logs that failed because of the log itself (bad file, channels, diverged model)."""
        return sum(lg.status == "failed" and lg.failure_kind == "data" for lg in self.logs)

    @property
    def other_failures(self) -> int:
        """Logs that failed for another reason (a bug, a crashed worker)."""
        return sum(lg.status == "failed" and lg.failure_kind != "data" for lg in self.logs)

    @property
    def exit_code(self) -> int:
        """0 when every failure is a data failure, else 3 (the CLI's convention)."""
        return 3 if self.other_failures else 0

    def text(self) -> str:
        """Human-readable lines for the CLI."""
        c = self.counts
        lines = [
            f"batch: {c['total']} logs: {c['ok']} calibrated, {c['skipped']} unchanged "
            f"(skipped), {c['failed']} failed; {c['flagged']} drift flags",
        ]
        if self.data_failures:
            lines.append(f"{self.data_failures} log(s) failed on their data (see summary.csv):")
        for lg in self.logs:
            if lg.status == "failed":
                lines.append(f"  {lg.name}: [{lg.failure_kind}] {lg.reason}")
        earlier = [lg for lg in self.logs if lg.status == "skipped" and lg.result == "failed"]
        if earlier:
            lines.append(f"{len(earlier)} unchanged log(s) had failed before and were not retried:")
            lines += [f"  {lg.name}: {lg.reason}" for lg in earlier]
        lines.append(f"wrote {self.out}/summary.csv, drift.csv, drift.png")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (``--json``)."""
        return {
            "out": str(self.out),
            "counts": self.counts,
            "data_failures": self.data_failures,
            "other_failures": self.other_failures,
            "reference": self.reference,
            "wall_time_s": round(self.wall_time_s, 3),
            "logs": json.loads(self.summary.to_json(orient="records")),
            "flagged": json.loads(self.drift[self.drift["flagged"]].to_json(orient="records"))
            if len(self.drift)
            else [],
        }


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


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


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
def batch_options(cfg: Config) -> dict[str, Any]:
    """The config's ``batch`` section validated, with the defaults (what ``tbmcal check``
    checks, with the optimizers of a first and a warm-started log); ConfigError naming file
    and key otherwise."""
    opts = _options(cfg, {})
    _check_optimizer_specs(cfg, *_optimizer_specs(cfg, None, opts["warm_optimizer"]))
    return opts


def _options(cfg: Config, overrides: Mapping[str, Any]) -> dict[str, Any]:
    section = cfg.data.get("batch") or {}
    try:
        check_keys(section, "batch", BATCH_KEYS)
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    opts = dict(DEFAULTS)
    opts.update({k: v for k, v in section.items() if v is not None})
    opts.update({k: v for k, v in overrides.items() if v is not None})
    try:
        opts["pattern"] = as_str(opts["pattern"], "batch.pattern")
        if opts["warm_start"] not in WARM_MODES:
            raise ConfigError(
                f"expected one of {', '.join(WARM_MODES)}, found {opts['warm_start']!r}",
                key="batch.warm_start",
            )
        if opts["reference"] is not None:
            opts["reference"] = as_str(opts["reference"], "batch.reference")
        if opts["threshold_pct"] is not None:
            if "drift_min_pct" in section or overrides.get("drift_min_pct") is not None:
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
            opts["drift_min_pct"] = opts["threshold_pct"]
        opts["drift_min_pct"] = as_float(opts["drift_min_pct"], "batch.drift_min_pct",
                                         nonnegative=True)  # fmt: skip
        opts["fallback_ratio"] = as_float(opts["fallback_ratio"], "batch.fallback_ratio",
                                          positive=True)  # fmt: skip
        opts["poll_s"] = as_float(opts["poll_s"], "batch.poll_s", positive=True)
        wo = opts["warm_optimizer"]
        if wo is not None and not isinstance(wo, Mapping | str):
            raise ConfigError(f"expected a mapping, found {wo!r}", key="batch.warm_optimizer")
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    return opts


def _optimizer_specs(
    cfg: Config, max_evals: int | None, warm: Any
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(full, warm) optimizer specs (checked by :func:`_check_optimizer_specs`)."""
    from .calibration.optimizers import optimizer_spec

    cal = cfg.data.get("calibrate") or {}
    try:
        full = optimizer_spec(cal)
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
    from .calibration.optimizers import get_optimizer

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
    from ._lock import RunLocked
    from .fitting import FitInterrupted, fit

    cfg: Config = job["config"]
    log, run_dir = Path(job["log"]), Path(job["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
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
                shutil.copyfile(run_dir / "fit.json", run_dir / "warm_attempt.json")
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
    fit_json = run_dir / "fit.json"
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


# -- executors ---------------------------------------------------------------------------------
class _Inline:
    """Runs each job on submit, in this process."""

    capacity = 1

    def submit(self, job: dict[str, Any]) -> cf.Future:
        f: cf.Future = cf.Future()
        out = _calibrate_log(job)
        if out["failure_kind"] == "interrupted":
            raise KeyboardInterrupt
        f.set_result(out)
        return f

    def wait(self, futs: list) -> list:
        return [f for f in futs if f.done()]

    def close(self, cancel: bool = False) -> None:
        pass


#: one thread per worker process: N workers use N cores (as Dask's nanny does); without it each
#: worker's BLAS starts a thread per core and the fits run about twice as slow
_SINGLE_THREAD_ENV = {
    k: "1"
    for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
}


class _Pool:
    """A spawn-context process pool of single-threaded workers."""

    def __init__(self, workers: int):
        ctx = multiprocessing.get_context("spawn")
        self.capacity = workers
        # children inherit the environment when they start (on the first submits), so it is
        # set for the pool's lifetime; this process's BLAS and numba are already initialised
        self._saved = {k: os.environ.get(k) for k in _SINGLE_THREAD_ENV}
        os.environ.update(_SINGLE_THREAD_ENV)
        self.ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)

    def submit(self, job: dict[str, Any]) -> cf.Future:
        return self.ex.submit(_calibrate_log, job)

    def wait(self, futs: list) -> list:
        done, _ = cf.wait(futs, return_when=cf.FIRST_COMPLETED)
        return list(done)

    def close(self, cancel: bool = False) -> None:
        self.ex.shutdown(wait=True, cancel_futures=cancel)
        for k, v in self._saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class _Dask:
    """A Dask distributed client (address or Client)."""

    def __init__(self, scheduler: Any):
        try:
            import distributed
        except ImportError:
            raise ConfigError(
                "--scheduler needs Dask distributed: pip install 'tbmcal[distributed]'",
                key="scheduler",
            ) from None
        self.distributed = distributed
        if isinstance(scheduler, distributed.Client):
            self.client, self.own = scheduler, False
        else:
            try:
                self.client = distributed.Client(str(scheduler), timeout="30s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError(
                    f"cannot connect to the Dask scheduler at {scheduler}: {exc}",
                    key="scheduler",
                ) from None
            self.own = True
        n = len(self.client.scheduler_info().get("workers", {}))
        self.capacity = max(n, 1) * 4

    def submit(self, job: dict[str, Any]):
        return self.client.submit(_calibrate_log, job, pure=False)

    def wait(self, futs: list) -> list:
        done = self.distributed.wait(futs, return_when="FIRST_COMPLETED").done
        return list(done)

    def close(self, cancel: bool = False) -> None:
        if self.own:
            self.client.close()


def _executor(workers: int, scheduler: Any):
    if scheduler is not None:
        return _Dask(scheduler)
    if workers <= 1:
        return _Inline()
    return _Pool(workers)


# -- progress ----------------------------------------------------------------------------------
class _LiveProgress:
    """The batch's progress line: every log (unchanged ones count as finished), the logs this
    run finished and failed, and the elapsed wall time, refreshed every second also while a
    log is being fitted (a thread: the fits run in this process or wait on a pool)."""

    def __init__(self, bar: Progress, unchanged: int):
        import threading

        self.bar, self.unchanged, self.done, self.failed = bar, unchanged, 0, 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._show()
        self._thread = None
        if bar.enabled:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()

    def _show(self) -> None:
        with self._lock:
            note = f"{self.done} calibrated this run, {self.failed} failed"
            if self.unchanged:
                note += f", {self.unchanged} unchanged"
            self.bar.last = -1.0  # always redraw: the line is refreshed at most once a second
            self.bar.update(self.unchanged + self.done, note, fresh=self.done)

    def _tick(self) -> None:
        while not self._stop.wait(1.0):
            self._show()

    def finished(self, failed: bool) -> None:
        self.done += 1
        self.failed += bool(failed)
        self._show()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.bar.close()


# -- the batch ---------------------------------------------------------------------------------
def run_batch(
    config: str | Path | Config,
    data_dir: str | Path,
    *,
    out: str | Path | None = None,
    pattern: str | None = None,
    workers: int = 1,
    scheduler: Any = None,
    resume: bool = False,
    force: bool = False,
    seed: int | None = None,
    max_evals: int | None = None,
    progress: bool | None = None,
    watch: bool = False,
    poll_s: float | None = None,
    warm_start: str | None = None,
    reference: str | None = None,
    drift_min_pct: float | None = None,
    threshold_pct: float | None = None,
    fallback_ratio: float | None = None,
    warm_optimizer: Mapping[str, Any] | str | None = None,
    max_polls: int | None = None,
    on_log: Callable[[LogOutcome], None] | None = None,
) -> BatchResult:
    """Calibrate every log in ``data_dir`` with ``config`` (see the module docstring).

    Keyword arguments override the config's ``batch:`` section. ``on_log`` is called in this
    process after each log finishes. ``watch``: poll for new logs until Ctrl-C (or
    ``max_polls`` polls) and return the last pass's result. Raises ConfigError for a wrong
    config, data_dir or option, and BatchInterrupted on Ctrl-C (finished logs are kept).
    """
    cfg = config if isinstance(config, Config) else load_config(config)
    if cfg.path is not None and not cfg.path.is_absolute():
        cfg = Config(cfg.data, cfg.path.resolve(), cfg.sha256)
    opts = _options(
        cfg,
        {
            "pattern": pattern,
            "warm_start": warm_start,
            "reference": reference,
            "drift_min_pct": drift_min_pct,
            "threshold_pct": threshold_pct,
            "fallback_ratio": fallback_ratio,
            "poll_s": poll_s,
            "warm_optimizer": warm_optimizer,
        },
    )
    m = cfg.data.get("measurement")
    if not isinstance(m, Mapping):
        raise ConfigError(
            "batch needs one 'measurement' mapping (its file is replaced by each log)",
            key="measurement",
            file=cfg.file,
        )
    if not (cfg.data.get("calibrate") or {}).get("parameters"):
        raise ConfigError(
            "nothing to calibrate: add calibrate.parameters",
            key="calibrate.parameters",
            file=cfg.file,
        )
    full_spec, warm_spec = _optimizer_specs(cfg, max_evals, opts["warm_optimizer"])
    data_dir = Path(data_dir).resolve()
    if not data_dir.is_dir():
        raise ConfigError(f"not a folder: {data_dir}", key="DATA_DIR")
    if out is None:
        out = cfg.run_dir(None) / "batch"
    out = Path(out).resolve()
    workers = as_int(workers or 1, "workers", minimum=1)
    seed = seed if seed is not None else (cfg.data.get("calibrate") or {}).get("seed")
    settings = {
        "seed": seed,
        "optimizer": full_spec,
        "warm_start": opts["warm_start"],
        "reference": opts["reference"],
        "warm_optimizer": warm_spec,
        "fallback_ratio": opts["fallback_ratio"],
    }
    ctx = _Context(cfg, data_dir, out, opts, full_spec, warm_spec, settings, seed)
    if not watch and not ctx.listing():  # (watch waits for logs to arrive)
        there = sorted(p.name for p in data_dir.iterdir() if p.is_file())
        found = f"{len(there)} files there" + (f" ({', '.join(there[:5])}" + (
            ", ...)" if len(there) > 5 else ")") if there else "")  # fmt: skip
        raise ConfigError(
            f"no log in {data_dir} matches the pattern {opts['pattern']!r}; found {found}; "
            "give another --pattern (or batch.pattern)",
            key="--pattern" if pattern is not None else "batch.pattern",
            file=None if pattern is not None else cfg.file,
        )

    if not watch:
        return ctx.run_pass(workers, scheduler, resume, force, progress, on_log)
    result: BatchResult | None = None
    seen: dict[Path, tuple[int, int]] = {}
    processed: dict[Path, tuple[int, int]] = {}
    polls = 0
    try:
        while True:
            now = ctx.listing()
            ready = {p for p, sig in now.items() if result is None or seen.get(p) == sig}
            if result is None or any(processed.get(p) != now[p] for p in ready):
                result = ctx.run_pass(workers, scheduler, resume, force, progress, on_log,
                                      only=ready)  # fmt: skip
                processed.update({p: now[p] for p in ready})
                resume, force = False, False
            seen = now
            polls += 1
            if max_polls is not None and polls >= max_polls:
                break
            time.sleep(opts["poll_s"])
    except KeyboardInterrupt:
        if result is None:
            raise BatchInterrupted("batch interrupted before the first pass finished") from None
    return result


class _Context:
    """The fixed inputs of a batch and one pass over the folder."""

    def __init__(self, cfg, data_dir, out, opts, full_spec, warm_spec, settings, seed):
        self.cfg, self.data_dir, self.out, self.opts = cfg, data_dir, out, opts
        self.full_spec, self.warm_spec, self.settings, self.seed = (
            full_spec,
            warm_spec,
            settings,
            seed,
        )
        self.config_sha = _config_key(cfg)

    def listing(self) -> dict[Path, tuple[int, int]]:
        files = sorted(p for p in self.data_dir.glob(self.opts["pattern"]) if p.is_file())
        out = {}
        for p in files:
            try:
                st = p.stat()
            except OSError:
                continue
            out[p] = (st.st_size, st.st_mtime_ns)
        return out

    def plan(self, only: set[Path] | None) -> list[LogOutcome]:
        files = [p for p in self.listing() if only is None or p in only]
        logs, used = [], set()
        for p in files:
            t, src = log_time(p)
            sha = _sha256(p)
            key = hashlib.sha256(
                json.dumps(
                    {"config": self.config_sha, "log": sha, "settings": self.settings},
                    sort_keys=True,
                    default=str,
                ).encode()
            ).hexdigest()
            name = p.stem if p.stem not in used else p.name
            used.add(name)
            logs.append(LogOutcome(p, sha, t, src, key, self.out / name))
        logs.sort(key=lambda lg: (lg.log_time, lg.name))
        return logs

    def run_pass(self, *args, **kwargs) -> BatchResult:
        """One pass, holding ``<out>/.lock``: a second batch on the same folder is refused
        (RunLocked names the holder's pid) while this one runs; each log's fit holds its run
        directory's lock (see tbmcal._lock)."""
        from ._lock import RunLock

        with RunLock(self.out, "tbmcal batch"):
            return self._run_pass(*args, **kwargs)

    def _run_pass(self, workers, scheduler, resume, force, progress, on_log, only=None):
        t0 = time.monotonic()
        self.out.mkdir(parents=True, exist_ok=True)
        logs = self.plan(only)
        ref_name = self.opts["reference"]
        if ref_name is not None and not any(ref_name in (lg.name, lg.file.stem) for lg in logs):
            raise ConfigError(
                f"reference log '{ref_name}' is not in {self.data_dir} "
                f"(pattern {self.opts['pattern']})",
                key="batch.reference",
                file=self.cfg.file,
            )
        todo: list[LogOutcome] = []
        for lg in logs:
            st = _read_state(lg.run_dir)
            final = st is not None and st.get("state") == "done" and st.get("key") == lg.key
            final = final and (st.get("result") == "ok" or st.get("failure_kind") == "data")
            summary = _read_json(lg.run_dir / "fit.json") if final else None
            if final and not force and (summary is not None or st.get("result") != "ok"):
                lg.status, lg.result = "skipped", st["result"]
                lg.start, lg.failure_kind = st.get("start", ""), st.get("failure_kind", "")
                lg.reason = "unchanged since " + str(st.get("finished_utc", "the last run"))
                if st["result"] != "ok":
                    lg.reason += f" (failed: {st.get('reason', '')})"
                lg.summary = summary if st["result"] == "ok" else None
            else:
                todo.append(lg)
        if todo:
            _check_optimizer_specs(self.cfg, self.full_spec, self.warm_spec)
        bar = _LiveProgress(Progress("batch", len(logs), "logs", progress), len(logs) - len(todo))
        done = failed = 0
        ex = _executor(workers, scheduler)
        running: dict[Any, LogOutcome] = {}
        fitted = 0
        interrupted = False
        try:
            while any(lg.status == "pending" for lg in logs):
                for lg in todo:
                    if lg.status != "pending" or lg in running.values():
                        continue
                    if len(running) >= ex.capacity:
                        break
                    start = self._start_for(lg, logs, running)
                    if start is False:
                        continue
                    job = self._job(lg, start, resume)
                    running[ex.submit(job)] = lg
                if not running:  # nothing can start: should not happen; fail loudly
                    raise TbmcalError("batch scheduling deadlock (no log can start)")
                for fut in ex.wait(list(running)):
                    lg = running.pop(fut)
                    try:
                        res = fut.result()
                    except Exception as exc:  # noqa: BLE001 - a crashed worker
                        res = {"result": "failed", "failure_kind": "error", "start": "",
                               "reason": f"worker failed: {type(exc).__name__}: {exc}"}  # fmt: skip
                    if res["failure_kind"] == "interrupted":
                        raise KeyboardInterrupt
                    fitted += 1
                    lg.result, lg.reason = res["result"], res["reason"]
                    lg.failure_kind, lg.start = res["failure_kind"], res["start"]
                    lg.summary = res.get("summary")
                    lg.status = "ok" if lg.result == "ok" else "failed"
                    done, failed = done + 1, failed + (lg.status == "failed")
                    bar.finished(failed=lg.status == "failed")
                    self._write_tables(logs, final=False)
                    if on_log is not None:
                        on_log(lg)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            ex.close(cancel=True)
            bar.close()
        result = self._write_tables(logs, final=True)
        result.fitted, result.wall_time_s = fitted, time.monotonic() - t0
        if interrupted:
            done = sum(lg.status != "pending" for lg in logs)
            raise BatchInterrupted(
                f"batch interrupted: {done} of {len(logs)} logs finished (in {self.out}); "
                "rerun with --resume to continue"
            )
        return result

    # which values a log starts from: None (cold), a LogOutcome (warm from it), False (wait)
    def _start_for(self, lg: LogOutcome, logs: list[LogOutcome], running) -> Any:
        mode = self.opts["warm_start"]
        if mode == "none":
            return None
        if mode == "previous":
            before = [o for o in logs if (o.log_time, o.name) < (lg.log_time, lg.name)]
            if any(o.status == "pending" for o in before):
                return False
            ok = [o for o in before if o.result == "ok" and o.summary]
            return ok[-1] if ok else None
        anchor = self._anchor(logs)
        if anchor is None:
            return None  # nothing is ok and nothing is pending ahead of it
        if anchor is lg:
            return None
        if anchor.status == "pending":
            return False
        return anchor

    def _anchor(self, logs: list[LogOutcome]) -> LogOutcome | None:
        """The reference log (finished ok) or the pending log that would become it."""
        order = list(logs)
        ref = self.opts["reference"]
        if ref is not None:
            order.sort(key=lambda o: ref not in (o.name, o.file.stem))
        for o in order:
            if o.status == "pending":
                return o
            if o.result == "ok" and o.summary:
                return o
        return None

    def _job(self, lg: LogOutcome, start: LogOutcome | None, resume: bool) -> dict[str, Any]:
        initial, start_obj = None, None
        if start is not None and start.summary:
            initial = {}
            for name, p in start.summary["parameters"].items():
                if p.get("fixed"):
                    continue
                lo, hi = p["bounds"]
                initial[name] = float(min(max(float(p["value"]), lo), hi))
            start_obj = start.summary.get("objective_after")
        return {
            "config": self.cfg,
            "log": str(lg.file),
            "log_sha256": lg.sha256,
            "config_key": self.config_sha,
            "config_sha256": self.cfg.sha256,
            "run_dir": str(lg.run_dir),
            "key": lg.key,
            "initial": initial or None,
            "start_from": start.name if start is not None else None,
            "start_objective": start_obj,
            "full_spec": self.full_spec,
            "warm_spec": self.warm_spec,
            "seed": self.seed,
            "resume": resume,
            "fallback_ratio": self.opts["fallback_ratio"],
        }

    # -- tables ----------------------------------------------------------------------------------
    def _write_tables(self, logs: list[LogOutcome], final: bool) -> BatchResult:
        summary = summary_frame(logs)
        ref = self._drift_reference(logs)
        drift = drift_frame(logs, ref, self.opts["drift_min_pct"])
        files = {"summary": self.out / "summary.csv", "drift": self.out / "drift.csv"}
        _write_if_changed(files["summary"], _csv(summary))
        drift_changed = _write_if_changed(files["drift"], _csv(drift))
        if final:
            files["plot"] = self.out / "drift.png"
            if drift_changed or not files["plot"].exists():
                plot_drift(drift, files["plot"])
        return BatchResult(self.out, logs, summary, drift, reference=ref, files=files)

    def _drift_reference(self, logs: list[LogOutcome]) -> str | None:
        ok = [lg for lg in logs if lg.result == "ok" and lg.summary]
        ref = self.opts["reference"]
        for lg in ok:
            if ref is not None and ref in (lg.name, lg.file.stem):
                return lg.name
        return ok[0].name if ok else None


def _write_if_changed(path: Path, text: str) -> bool:
    """Write ``text`` unless the file already holds it (a rerun with nothing new leaves the
    tables, their modification times and the reports built on them alone)."""
    try:
        if path.read_text(encoding="utf-8") == text:
            return False
    except (OSError, ValueError):
        pass
    atomic_write_text(path, text)
    return True


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _csv(df: pd.DataFrame) -> str:
    buf = io.StringIO()
    df.to_csv(buf, index=False, float_format="%.9g")
    return buf.getvalue()


# -- tables and the plot -----------------------------------------------------------------------
def _error_column(row: Mapping[str, Any]) -> str:
    label = str(row.get("sensor"))
    extra = row.get("band") or row.get("feature")
    if extra:
        label += "_" + re.sub(r"[^\w.\-]+", "_", str(extra)).strip("_")
    return f"error_{label}_pct"


#: summary.csv ``this_run``: what this run did with the log
_THIS_RUN = {
    "ok": "calibrated",
    "failed": "calibrated (failed)",
    "skipped": "not retried (unchanged since the last run)",
    "pending": "not reached (interrupted)",
}


def summary_frame(logs: list[LogOutcome]) -> pd.DataFrame:
    """summary.csv: one row per log (see the module docstring for the columns)."""
    rows = []
    for lg in logs:
        s = lg.summary if lg.result == "ok" else None
        row: dict[str, Any] = {
            "file": lg.name,
            "sha256": lg.sha256,
            "log_time": lg.log_time.isoformat(),
            # a log that failed before and was not retried stays failed (this_run says why)
            "status": "failed" if lg.status == "skipped" and lg.result == "failed" else lg.status,
            "reason": lg.reason,
            "objective": s.get("objective_after") if s else np.nan,
            "verdict": (s.get("verdict") or {}).get("status", "") if s else "",
        }
        for e in (s or {}).get("errors") or []:
            row[_error_column(e)] = e.get("error_after_pct")
        for name, p in ((s or {}).get("parameters") or {}).items():
            row[name] = p.get("value")
        row.update(
            {
                "result": lg.result,
                "failure_kind": lg.failure_kind,
                "start": lg.start,
                "nfev": s.get("nfev") if s else np.nan,
                "this_run": _THIS_RUN.get(lg.status, lg.status),
                "log_time_source": lg.log_time_source,
                "run_dir": lg.run_dir.name,
            }
        )
        rows.append(row)
    cols = ["file", "sha256", "log_time", "status", "reason", "objective", "verdict"]
    df = pd.DataFrame(rows)
    if df.empty:
        return pd.DataFrame(columns=cols)
    err = [c for c in df.columns if c.startswith("error_") and c.endswith("_pct")]
    rest = [c for c in df.columns if c not in cols and c not in err]
    return df[cols + err + rest]


def physical_band(value: float, std: float | None, bounds, scale: str) -> tuple[float, float]:
    """(lower, upper) of a value from its unit-cube std: log scale value·(hi/lo)^(∓std),
    linear value ∓ std·(hi − lo); NaN when the std is unknown."""
    if std is None or not _finite(std):
        return math.nan, math.nan
    lo, hi = float(bounds[0]), float(bounds[1])
    std = abs(float(std))
    if scale == "log" and lo > 0:
        f = (hi / lo) ** std
        return value / f, value * f
    return value - std * (hi - lo), value + std * (hi - lo)


#: the two-sided 95 % quantile of the normal distribution
Z_95 = 1.959963984540054


def parameter_sigma(p: Mapping[str, Any], unit_std: Any = None) -> tuple[float, float, float, str]:
    """(lower, upper, sigma, source) of one fit.json parameter: its 95 % interval (SI) and
    its standard deviation in the space drift is judged in (natural log of the value for a
    log-scale parameter, SI otherwise).

    Sources, first found: a log-scale parameter's two-sided ``interval_95`` (sigma = half its
    width in log space / 1.96), ``std`` (SI; sigma = std / value on a log scale),
    ``interval_95`` (half-width / 1.96), else the Gauss-Newton ``unit_std`` of the
    identifiability analysis (:func:`physical_band`; the interval is ±1.96 of it). All NaN and
    source "" when none is known (an undetermined parameter, an old run directory).
    """
    v = float(p["value"])
    log = p.get("scale") == "log" and v > 0
    iv = p.get("interval_95")
    lo = hi = math.nan
    if isinstance(iv, list | tuple) and len(iv) == 2 and all(_finite(x) for x in iv):
        lo, hi = sorted((float(iv[0]), float(iv[1])))
    has_iv = _finite(lo) and _finite(hi) and hi > lo
    std = float(p["std"]) if _finite(p.get("std")) and float(p["std"]) > 0 else math.nan
    if log and has_iv and lo > 0 and not p.get("one_sided"):
        return lo, hi, (math.log(hi) - math.log(lo)) / (2 * Z_95), "interval_95"
    if _finite(std):
        sigma = std / v if log else std
        if not has_iv:
            lo, hi = _interval(v, sigma, log)
        return lo, hi, sigma, "std"
    if has_iv:
        if log and lo > 0:
            return lo, hi, (math.log(hi) - math.log(lo)) / (2 * Z_95), "interval_95"
        return lo, hi, (hi - lo) / (2 * Z_95), "interval_95"
    if unit_std is not None and _finite(unit_std) and float(unit_std) > 0:
        b_lo, b_hi = (float(b) for b in p["bounds"])
        if log and b_lo > 0:
            sigma = abs(float(unit_std)) * math.log(b_hi / b_lo)
        else:
            sigma = abs(float(unit_std)) * (b_hi - b_lo)
        lo, hi = _interval(v, sigma, log)
        return lo, hi, sigma, "identifiability"
    return math.nan, math.nan, math.nan, ""


def _interval(v: float, sigma: float, log: bool) -> tuple[float, float]:
    """The 95 % interval of a value with std ``sigma`` (in log space when ``log``)."""
    if log:
        return v * math.exp(-Z_95 * sigma), v * math.exp(Z_95 * sigma)
    return v - Z_95 * sigma, v + Z_95 * sigma


def drift_frame(
    logs: list[LogOutcome], reference: str | None, drift_min_pct: float = 0.0
) -> pd.DataFrame:
    """drift.csv: per ok log and parameter the value, its 95 % interval, the change vs the
    reference, the z-score of the change and the flag (see the module docstring)."""
    cols = ["log", "log_time", "parameter", "value", "lower", "upper", "reference",
            "reference_lower", "reference_upper", "change_pct", "z", "flagged",
            "interval_source"]  # fmt: skip
    ok = [lg for lg in logs if lg.result == "ok" and lg.summary]
    ref = next((lg for lg in ok if lg.name == reference), None)
    nan4 = (math.nan, math.nan, math.nan, math.nan)
    ref_est: dict[str, tuple[float, float, float, float]] = {}
    rows = []
    for lg in ([ref] if ref else []) + [lg for lg in ok if lg is not ref]:
        s = lg.summary or {}
        unit_std = ((s.get("identifiability") or {}).get("unit_std")) or {}
        for name, p in (s.get("parameters") or {}).items():
            if p.get("fixed"):
                continue
            v = float(p["value"])
            lower, upper, sigma, source = parameter_sigma(p, unit_std.get(name))
            log = p.get("scale") == "log"
            if lg is ref:
                ref_est[name] = (v, lower, upper, sigma)
            rv, rlo, rhi, rsigma = ref_est.get(name, nan4)
            change = 100.0 * (v / rv - 1.0) if _finite(rv) and rv != 0 else math.nan
            z = math.nan
            if lg is not ref and _finite(rv) and _finite(sigma) and _finite(rsigma):
                scale = math.hypot(sigma, rsigma)
                if log and v > 0 and rv > 0:
                    diff = math.log(v) - math.log(rv)
                else:
                    diff = v - rv
                z = diff / scale if scale > 0 else math.nan
            big = _finite(change) and abs(change) >= drift_min_pct
            if _finite(z):
                flagged = big and abs(z) > Z_95
            else:  # no interval to judge by: only a minimum change, when one is set
                flagged = big and drift_min_pct > 0
            rows.append(
                {
                    "log": lg.name,
                    "log_time": lg.log_time.isoformat(),
                    "parameter": name,
                    "value": v,
                    "lower": lower,
                    "upper": upper,
                    "reference": rv,
                    "reference_lower": rlo,
                    "reference_upper": rhi,
                    "change_pct": change,
                    "z": z,
                    "flagged": bool(lg is not ref and flagged),
                    "interval_source": source,
                    "_order": (lg.log_time, lg.name),
                }
            )
    if not rows:
        return pd.DataFrame(columns=cols).astype({"flagged": bool})
    df = pd.DataFrame(rows)
    df = df.sort_values(["parameter", "_order"], kind="stable").drop(columns="_order")
    return df[cols].reset_index(drop=True)


def plot_drift(drift: pd.DataFrame, path: str | Path) -> None:
    """drift.png: value vs log time per parameter, each with its 95 % interval as an error
    bar, the reference (and its interval) and the flags."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    params = list(dict.fromkeys(drift["parameter"])) if len(drift) else []
    n = max(len(params), 1)
    fig = Figure(figsize=(8, 2.2 * n + 0.6), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    if not params:
        axes[0].text(0.5, 0.5, "no calibrated log", ha="center", va="center")
        axes[0].set_axis_off()
    for ax, name in zip(axes, params, strict=False):
        d = drift[drift["parameter"] == name]
        t = pd.DatetimeIndex(pd.to_datetime(d["log_time"]))
        v = d["value"].to_numpy(dtype=float)
        lo, hi = d["lower"].to_numpy(dtype=float), d["upper"].to_numpy(dtype=float)
        has = np.isfinite(lo) & np.isfinite(hi)
        ax.plot(t, v, "-", color="C0", lw=1, alpha=0.6)
        ax.errorbar(t[has], v[has], yerr=[np.maximum(v[has] - lo[has], 0),
                    np.maximum(hi[has] - v[has], 0)], fmt="o", color="C0", capsize=3,
                    label="calibrated, 95 % interval")  # fmt: skip
        if (~has).any():
            ax.plot(t[~has], v[~has], "o", color="C0", mfc="none",
                    label="calibrated (no interval)")  # fmt: skip
        ref = d["reference"].iloc[0]
        if _finite(ref):
            ax.axhline(ref, color="0.4", ls="--", lw=1, label="reference")
            rlo, rhi = d["reference_lower"].iloc[0], d["reference_upper"].iloc[0]
            if _finite(rlo) and _finite(rhi):
                ax.axhspan(rlo, rhi, color="0.5", alpha=0.15, lw=0,
                           label="reference's 95 % interval")  # fmt: skip
        f = d[d["flagged"].astype(bool)]
        if len(f):
            ax.plot(pd.to_datetime(f["log_time"]), f["value"], "x", color="C3", ms=10, mew=2,
                    label="flagged")  # fmt: skip
        vals = d["value"].to_numpy(dtype=float)
        if len(vals) and np.all(vals > 0) and vals.max() / vals.min() > 10:
            ax.set_yscale("log")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    if params:  # (no calibrated log: nothing to label)
        axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("log time (UTC)")
    fig.autofmt_xdate()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    from ._io import atomic_write_bytes

    atomic_write_bytes(path, buf.getvalue())
