"""One log of a batch: its time and keys, the batch options, its config and the work that
calibrates it (run in a worker: inline, a process or a dask task)."""

from __future__ import annotations

import copy
import glob
import hashlib
import json
import math
import re
import shutil
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from .._io import atomic_write_text
from .._spec import Kind, Rule, from_mapping, option
from .._validate import as_int, as_str
from ..config import Config
from ..data.files import file_sha256
from ..exceptions import ConfigError, DataError, TbmcalWarning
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
    #: a multi-file log (``batch.files``): its files by prefix; ``file`` is then
    #: DATA_DIR/<log name>, which need not exist
    files: dict[str, Path] | None = None
    start_reason: str = ""  # why this start, and which attempt was kept
    warnings: list[str] = field(default_factory=list)  # the fit's warnings, in order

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


def log_time(path: str | Path, name: str | None = None) -> tuple[datetime, str]:
    """The time of a log: (time, "name") from a date at the start of ``name`` (default: the
    file name), else (the file's modification time, "mtime"); naive datetimes in UTC."""
    path = Path(path)
    m = _NAME_TIME.match(path.name if name is None else name)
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


def _file_templates(value: Any, key: str) -> dict[str, str]:
    """``files``: {prefix: file name with ``{log}`` once}, relative to DATA_DIR."""
    if not isinstance(value, Mapping) or not value:
        raise ConfigError(
            "expected a mapping prefix: file name with {log} where the log's name goes, e.g. "
            "{table: '{log}_table.csv', top: '{log}_top.csv'}, found " + repr(value),
            key=key,
        )
    out = {}
    for prefix, name in value.items():
        name = as_str(name, f"{key}.{prefix}")
        if name.count("{log}") != 1 or name.startswith("/"):
            raise ConfigError(
                f"expected a file name relative to DATA_DIR with '{{log}}' once, found {name!r}",
                key=f"{key}.{prefix}",
            )
        out[str(prefix)] = name
    return out


def grouped_logs(data_dir: Path, templates: Mapping[str, str]) -> dict[str, dict[str, Path]]:
    """The multi-file logs in ``data_dir`` (``batch.files``): log name -> {prefix: path}. A
    log's name is what ``{log}`` stands for (no '/') in a file that matches any prefix's
    template; a prefix whose file is absent keeps the path it would have (its fit fails on it,
    naming it)."""
    names = set()
    for name in templates.values():
        head, tail = name.split("{log}")
        rx = re.compile(re.escape(head) + r"([^/]+)" + re.escape(tail))
        for p in data_dir.glob(glob.escape(head) + "*" + glob.escape(tail)):
            m = rx.fullmatch(p.relative_to(data_dir).as_posix())
            if m and p.is_file():
                names.add(m[1])
    return {
        n: {prefix: data_dir / t.replace("{log}", n) for prefix, t in templates.items()}
        for n in sorted(names)
    }


def group_sha256(files: Mapping[str, Path]) -> str:
    """A multi-file log's sha256, as the merged record's (sha256 of its files' sorted
    sha256s; a missing file counts by its path)."""
    shas = [file_sha256(p) if p.is_file() else f"missing:{p}" for p in files.values()]
    return hashlib.sha256("".join(sorted(shas)).encode()).hexdigest()


def _overrides(value: Any, key: str) -> dict[str, dict[str, Any]]:
    """``overrides``: {log name: config mapping merged into CONFIG for that log}; not
    ``batch`` or ``measurement.file``, which the batch sets."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"expected a mapping log name: config changes, found {value!r}", key=key)
    out = {}
    for name, change in value.items():
        sub = f"{key}.{name}"
        if not isinstance(change, Mapping):
            raise ConfigError(f"expected a mapping of config changes, found {change!r}", key=sub)
        m = change.get("measurement")
        if "batch" in change or (isinstance(m, Mapping) and "file" in m):
            raise ConfigError(
                "a log's overrides cannot set batch or measurement.file (the batch sets them)",
                key=sub,
            )
        out[str(name)] = copy.deepcopy(dict(change))
    return out


@dataclass(frozen=True, kw_only=True)
class BatchOptions:
    """The ``batch:`` section: which logs (``pattern``), how each starts (``warm_start``, the
    ``reference`` log, ``warm_optimizer``, ``fallback_ratio``: a warm fit whose objective is
    above this × the start's is redone cold), when a change is drift (``drift_z``, optional
    ``drift_min_pct`` %), how often ``--watch`` polls (``poll_s``, s) and, for logs of several
    files, which files make one log (``files``: {prefix: name with ``{log}``}) and what differs
    for a given log (``overrides``: {log name: config changes})."""

    pattern: str = option("*.csv", Kind.STR)
    warm_start: str = option("reference", WARM_MODES)
    reference: str | None = option(None, Kind.STR)
    drift_min_pct: float = option(0.0, Rule.NONNEGATIVE)
    drift_z: float = option(3.0, Rule.POSITIVE)
    threshold_pct: float | None = option(
        None, Rule.NONNEGATIVE
    )  # deprecated alias of drift_min_pct
    fallback_ratio: float = option(2.0, Rule.POSITIVE)
    poll_s: float = option(30.0, Rule.POSITIVE)
    warm_optimizer: Mapping[str, Any] | str | None = option(None, _warm_optimizer)
    files: Mapping[str, str] | None = option(None, _file_templates)
    overrides: Mapping[str, Mapping[str, Any]] | None = option(None, _overrides)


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
        _check_file_prefixes(cfg, opts.files)
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    return opts


def _check_file_prefixes(cfg: Config, files: Mapping[str, str] | None) -> None:
    """``batch.files`` names the prefixes of ``measurement.file`` (a mapping), all of them."""
    if files is None:
        return
    m = cfg.measurement_mapping
    given = m.get("file") if m is not None else None
    want = sorted(given) if isinstance(given, Mapping) else []
    if sorted(files) != want:
        raise ConfigError(
            "batch.files must name the prefixes of measurement.file ("
            + (", ".join(want) or "a single file: give measurement.file as {prefix: file}")
            + f"), found {', '.join(files)}",
            key="batch.files",
        )


def _optimizer_specs(
    cfg: Config, max_evals: int | None, warm: Any
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(full, warm) optimizer specs (checked by :func:`_check_optimizer_specs`)."""
    from ..calibration.metric_kinds import parse_targets
    from .fit_problem import calibrate_spec

    try:
        full = dict(calibrate_spec(cfg).optimizer)  # (a copy: the overrides change it)
        error = cfg.parsed("targets", parse_targets).error
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    if max_evals is not None:
        full.pop("n_trials", None)
        full["max_evals"] = as_int(max_evals, "max_evals", minimum=1)
    budget = int(full.get("max_evals") or full.get("n_trials") or _DEFAULT_BUDGET)
    if warm is None and error == "relative_rms":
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


def _log_config(cfg: Config, log: Path | Mapping[str, str], initial: Mapping[str, float] | None,
                optimizer: Mapping[str, Any],
                override: Mapping[str, Any] | None = None) -> Config:  # fmt: skip
    """CONFIG with the log's ``batch.overrides`` entry merged in, the log as measurement.file
    (a path, or {prefix: path} for a multi-file log), the optimizer and (warm) initial
    values."""
    data = _merged(dict(cfg.data), override or {})
    data.pop("batch", None)
    file = {k: str(v) for k, v in log.items()} if isinstance(log, Mapping) else str(log)
    data["measurement"] = {**data["measurement"], "file": file}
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


def _merged(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of ``base`` with ``override`` merged in: mappings key by key, anything else
    (a value, a list) replaced."""
    out = copy.deepcopy(dict(base))
    for k, v in override.items():
        old = out.get(k)
        out[k] = _merged(old, v) if isinstance(old, Mapping) and isinstance(v, Mapping) else (
            copy.deepcopy(v))  # fmt: skip
    return out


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
    """Calibrate one log (warm, refitted cold when the warm fit is poor); returns the outcome
    as a plain dict: result, reason, failure_kind, start, start_reason, the fit's warnings and
    its summary.

    Never raises for a bad log or an interruption: the outcome says what happened.
    """
    from .._lock import RunLocked
    from .._outdir import mark
    from .fitting import FitInterrupted, fit

    cfg: Config = job["config"]
    log = job["log"] if isinstance(job["log"], Mapping) else Path(job["log"])
    run_dir = Path(job["run_dir"])
    mark(run_dir, "tbmcal batch")  # the batch's own folder: its state file is tbmcal's
    old = _read_state(run_dir) or {}
    resume = bool(job["resume"] and old.get("key") == job["key"] and old.get("state") == "running")
    initial, attempt = job["initial"], "warm" if job["initial"] else "cold"
    carried: dict[str, Any] = {}
    if resume:
        initial, attempt = old.get("initial"), old.get("attempt", attempt)
        resume = _fit_is_attempts(run_dir, job["log_sha256"], attempt)
        carried = {k: old[k] for k in ("refit_reason", "kept_reason") if old.get(k)}
    state: dict[str, Any] = {
        "version": STATE_VERSION,
        "key": job["key"],
        "log": str(log) if not isinstance(log, Mapping) else {k: str(v) for k, v in log.items()},
        "log_sha256": job["log_sha256"],
        "config_key": job["config_key"],
        "config_sha256": job["config_sha256"],
        "state": "running",
        "attempt": attempt,
        "initial": initial,
        "start_from": job.get("start_from") if not resume else old.get("start_from"),
        "start_objective": job.get("start_objective") if not resume else old.get("start_objective"),
        **carried,
    }

    def run(kind: str, resume_fit: bool) -> dict[str, Any]:
        state["attempt"] = kind
        _write_state(run_dir, state)
        warm = kind in ("warm", "warm-kept")
        spec = job["warm_spec"] if warm else job["full_spec"]
        c = _log_config(cfg, log, initial if warm else None, spec, job.get("override"))
        return fit(c, out=run_dir, seed=job["seed"], resume=resume_fit, workers=1,
                   progress=False).summary  # fmt: skip

    out: dict[str, Any] = {"result": "failed", "reason": "", "failure_kind": "", "start": "",
                           "start_reason": job.get("start_reason") or ""}  # fmt: skip
    with warnings.catch_warnings(record=True) as caught:
        # recorded per log (the batch re-issues them naming the log), every time they occur
        warnings.simplefilter("always", TbmcalWarning)
        try:
            s = _attempts(run, attempt, resume, state, job, run_dir)
            out["start"], out["start_reason"] = state["start"], state["start_reason"]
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
    out["warnings"] = [f"{w.category.__name__}: {w.message}" for w in caught]
    state.update(
        state="done",
        result=out["result"],
        reason=out["reason"],
        failure_kind=out["failure_kind"],
        start=out["start"],
        start_reason=out["start_reason"],
        warnings=out["warnings"],
        finished_utc=datetime.now(UTC).isoformat(timespec="seconds"),
    )
    _write_state(run_dir, state)
    return out


def _attempts(run, attempt: str, resume: bool, state: dict[str, Any], job: Mapping[str, Any],
              run_dir: Path) -> dict[str, Any]:  # fmt: skip
    """The fits of one log, from ``attempt`` on (cold; warm, then a cold refit if the warm fit
    is poor, then the warm fit again if the cold one is no better); the kept fit's summary.
    Sets state["start"] (how the kept fit started) and state["start_reason"] (why)."""
    given = job.get("start_reason") or ""
    if attempt == "cold":
        state["start"], state["start_reason"] = "cold", given
        return run("cold", resume)
    if attempt == "warm":
        s = run("warm", resume)
        resume = False
        why = refit_reason(s, state["start_objective"], job["fallback_ratio"])
        if why is None:
            state["start"], state["start_reason"] = "warm", given
            return s
        shutil.copyfile(run_dir / FIT_JSON, run_dir / WARM_ATTEMPT)
        state["warm_objective"] = s.get("objective_after")
        state["refit_reason"] = why
        attempt = "cold-fallback"
    refit = f"the warm fit from {state.get('start_from')} {state.get('refit_reason')}"
    if attempt == "cold-fallback":
        cold = run("cold-fallback", resume)
        resume = False
        warm = _read_json(run_dir / WARM_ATTEMPT)
        if warm is None or keeps_cold(cold, warm):
            state["start"] = "cold-fallback"
            why = _compared(cold, warm, "the warm")
            state["start_reason"] = f"{refit}; refitted cold and kept the cold fit ({why})"
            return cold
        shutil.copyfile(run_dir / FIT_JSON, run_dir / COLD_ATTEMPT)
        state["kept_reason"] = _compared(warm, cold, "the cold refit")
    # the warm fit is the better one: fitted again (the same seed and start give the same fit)
    # so that every file of the run directory is its
    s = run("warm-kept", resume)
    state["start"] = "warm"
    state["start_reason"] = (f"{refit}; refitted cold ({COLD_ATTEMPT}) and kept the warm fit "
                             f"({state.get('kept_reason')})")  # fmt: skip
    return s


#: a warm attempt that was refitted cold, and a cold refit that the warm attempt beat
WARM_ATTEMPT = "warm_attempt.json"
COLD_ATTEMPT = "cold_attempt.json"


def verdict_of(s: Mapping[str, Any] | None) -> str:
    """A fit summary's verdict status (good | suspect; "" when it has none)."""
    return str(((s or {}).get("verdict") or {}).get("status") or "")


def refit_reason(s: Mapping[str, Any], start_objective: Any, ratio: float) -> str | None:
    """Why a warm fit is refitted cold (None: it is kept): its status is not ok, its objective
    is not finite or above ``ratio`` × its start log's, or its verdict is suspect."""
    obj = s.get("objective_after")
    if s.get("status") != "ok":
        return f"ended {s.get('status')}"
    if not _finite(obj):
        return "has no finite objective"
    if _finite(start_objective) and float(obj) > ratio * max(float(start_objective), 1e-300):
        return (f"reached objective {float(obj):.4g} > {ratio:g} x its start log's "
                f"{float(start_objective):.4g}")  # fmt: skip
    if verdict_of(s) == "suspect":
        reasons = (s.get("verdict") or {}).get("reasons") or []
        return "came out suspect" + (f" ({reasons[0]})" if reasons else "")
    return None


def keeps_cold(cold: Mapping[str, Any], warm: Mapping[str, Any]) -> bool:
    """Whether a log's cold refit is kept over its warm attempt: a fit that ended ok over one
    that did not, then one whose verdict is not suspect over a suspect one; of two that are
    not suspect, the cold one (it inherits nothing from the reference's basin); of two suspect
    ones, the lower objective (a tie: the cold one)."""

    def rank(s: Mapping[str, Any]) -> tuple[bool, bool, float]:
        obj = s.get("objective_after")
        return (s.get("status") != "ok", verdict_of(s) == "suspect",
                float(obj) if _finite(obj) else math.inf)  # fmt: skip

    c, w = rank(cold), rank(warm)
    if c[:2] != w[:2]:
        return c[:2] < w[:2]
    return not c[1] or c[2] <= w[2]


def reference_rank(s: Mapping[str, Any]) -> tuple[bool, bool, bool, float]:
    """Sort key of fits of different logs as a reference, the better first: status ok, a
    verdict that is not suspect, then the lowest objective relative to the fit's noise floor
    (verdict.noise_floor; a fit without one after those with one, by its objective)."""
    obj = s.get("objective_after")
    floor = (s.get("verdict") or {}).get("noise_floor")
    has_floor = _finite(floor) and float(floor) > 0 and _finite(obj)
    misfit = float(obj) / float(floor) if has_floor else float(obj) if _finite(obj) else math.inf
    return (s.get("status") != "ok", verdict_of(s) == "suspect", not has_floor, misfit)


def _compared(kept: Mapping[str, Any], other: Mapping[str, Any] | None, label: str) -> str:
    """Why ``kept`` is the better fit of a log than ``other`` (the text after 'kept ...')."""
    if other is None:
        return f"{label} attempt's fit.json is missing"
    if other.get("status") != "ok":
        return f"{label} attempt ended {other.get('status')}"
    v, w = verdict_of(kept) or "none", verdict_of(other) or "none"
    if (v == "suspect") != (w == "suspect"):
        return f"verdict {v}, {label} attempt's {w}"
    if v != "suspect":  # of two fits that are not suspect, the cold one (keeps_cold)
        return (f"neither is suspect, and the cold fit inherits nothing from the reference; "
                f"objective {float(kept['objective_after']):.4g} against {label} attempt's "
                f"{float(other['objective_after']):.4g}")  # fmt: skip
    return (f"verdict {v}, objective {float(kept['objective_after']):.4g} against {label} "
            f"attempt's {float(other['objective_after']):.4g}")  # fmt: skip


def _fit_is_attempts(run_dir: Path, log_sha256: str, attempt: str) -> bool:
    """Whether the fit files in run_dir belong to the attempt batch.json names (so that
    ``fit(resume=True)`` continues it). Not when a kill came after batch.json recorded the
    attempt and before its fit wrote its first fit.json: fit.json is then still an earlier
    log's, or the attempt before it (copied to warm_attempt.json for a cold fallback, to
    cold_attempt.json for a warm fit kept over its cold refit)."""
    fit_json = run_dir / FIT_JSON
    fit = _read_json(fit_json)
    if fit is None:
        return True
    shas = fit.get("measurement_sha256")
    if shas is None:
        shas = [m.get("sha256") for m in fit.get("measurement") or [] if isinstance(m, dict)]
    if shas and log_sha256 not in shas:
        return False
    before = {"cold-fallback": WARM_ATTEMPT, "warm-kept": COLD_ATTEMPT}.get(attempt)
    if before is not None:
        try:
            return (run_dir / before).read_bytes() != fit_json.read_bytes()
        except OSError:
            return True
    return True


def _finite(x: Any) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False
