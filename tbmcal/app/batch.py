"""``tbmcal batch CONFIG DATA_DIR``: recalibrate on every log in a folder and watch the drift.

Every file in DATA_DIR matching ``pattern`` (default ``*.csv``) replaces CONFIG's
``measurement.file`` and is calibrated with CONFIG's settings by :func:`tbmcal.app.fitting.fit`
into ``<out>/<log stem>/`` (default ``out``: ``<output.dir or reports/<name>>/batch``).
``<out>/summary.csv`` has one row per log, ``<out>/drift.csv`` and ``<out>/drift.png`` the
calibrated values over time.

Multi-file logs (``files``)
    A log of several files (``measurement.file: {prefix: path}``, e.g. one file per sensor)
    is named by ``batch.files: {prefix: name with {log}}``, relative to DATA_DIR: every file
    that matches a prefix's name gives a log, ``{log}`` its name (no '/': a sub-folder per log
    is ``"{log}/table.csv"``), and the log's files are the names with ``{log}`` replaced (a
    missing one makes that log fail, naming it). ``pattern`` is not used then. The log's time
    is a date at the start of its name, else its newest file's modification time; its sha256
    is the merged record's (of its files' sha256s); its run directory ``<out>/<log name>/``.

Per-log settings (``overrides``)
    ``overrides: {log name: config changes}`` merges the changes into CONFIG for that log only
    (mappings key by key, lists and values replaced), e.g. a sensor remounted between
    sessions: its sign or which level it sat on. Not ``batch`` or ``measurement.file``. The
    changes are part of that log's key (batch.json): editing them recalibrates it. A name that
    matches no log is an error.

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
    ``reference``: the reference log (``reference``, else the first log in time order) is
    fitted cold with the config's optimizer. If it fails or its verdict is suspect, it is not
    used: the next log in time order is fitted cold in its place, and so on until a fit is ok
    and not suspect (after MAX_REFERENCE_TRIES = 3 suspect ones, the best of them by
    :func:`~tbmcal.app.batch_worker.reference_rank`: lowest objective relative to its noise
    floor); summary.csv ``role`` names this warm-start reference. Every other log starts
    from its calibrated values (``initial``, clipped into the bounds) with a
    reduced search, ``warm_optimizer`` (default: least squares when ``targets.error`` is
    relative_rms, else Hooke-Jeeves with step 0.05 of the unit range; a quarter of the full
    budget, at least 60 evaluations). The start point depends only on the
    reference, so all other logs run in parallel and the results do not depend on the
    workers or the scheduler. ``previous``: each log starts from the previous ok log in time
    order whose verdict is not suspect (tracks gradual drift best, but the logs run one after
    the other). ``none``: every log is fitted cold. A warm fit whose status is not ok, whose
    verdict is suspect, or whose objective exceeds ``fallback_ratio`` (default 2) times its
    start log's objective, is refitted cold with the full strategy (the warm attempt's fit.json
    is kept as ``warm_attempt.json``). The better fit is kept
    (:func:`~tbmcal.app.batch_worker.keeps_cold`: status ok, then a verdict that is not
    suspect; of two fits that are not suspect the cold one, which inherits nothing from the
    reference; of two suspect ones the lower objective, a tie to the cold); when that is the
    warm one it is fitted again (same seed and start: the same fit) so that the run directory
    is all its own, and the cold refit's fit.json is kept as ``cold_attempt.json``. summary.csv's
    ``start`` column says how the kept fit started (cold, warm or cold-fallback),
    ``start_reason`` why, and for a refit which attempt was kept and why.

Drift
    The drift reference is the configured ``reference`` (else the first ok log in time order)
    unless its verdict is suspect; then the best-verdict ok log (not suspect, then the lowest
    objective relative to its noise floor, ``verdict.noise_floor``). BatchResult.reference and
    .reference_reason, the console and summary.csv ``role`` say which and why.
    drift.csv, per parameter and ok log: the value, its 95 % interval (``lower``, ``upper``;
    ``reference_lower``, ``reference_upper`` the reference's), ``change_pct`` relative to the
    drift reference and ``z``, the change in units of the
    combined uncertainty of the two estimates: z = (v − v_ref) / sqrt(σ² + σ_ref²), in log
    space (ln v − ln v_ref) for a log-scale parameter. σ comes from fit.json
    ``parameters.NAME``: its two-sided ``interval_95`` as the fit wrote it (half its width, in
    log space for a log-scale parameter, / 1.96: the interval covers the other basins that fit
    as well), or ``std`` when that is wider; else ``std``, else a one-sided interval's
    half-width / 1.96; a summary with neither (an old run
    directory) falls back to the Gauss-Newton ``identifiability.unit_std`` mapped through the
    bounds (:func:`physical_band`), which is far narrower than log-to-log scatter.
    ``interval_source`` says which. ``flagged`` is true when |z| > ``drift_z`` (default 3,
    the control-chart limit: with honest intervals an unchanged parameter passes it by chance
    in 0.27 % of comparisons, where 1.96 would flag 5 %, one in every 20 parameter-logs) AND
    |change_pct| ≥ ``drift_min_pct`` (default 0: the intervals alone decide); a parameter
    without an interval (z empty) is flagged only on ``drift_min_pct`` when that is set.
    A parameter that this log's fit or the reference's does not determine (fit.json
    ``determined`` false or ``undetermined`` true) is not judged: ``assessable`` false, z
    empty, never flagged, ``note`` says which fit; its change is still in ``change_pct``.
    Where this log's fit or the reference's recorded a model-form gap (fit.json
    ``uncertainty.modal_estimate``: the identified modes alone give a value outside the
    waveform's interval, which is then conditional on the model), a flag also needs the modes'
    estimates of the two logs to differ by |z| > ``drift_z`` (their block-jackknife errors,
    ``modal_estimate_unit_std``; a fit without a gap counts with its own value and sigma);
    otherwise it is not flagged and ``note`` says "not confirmed by the identified modes".
    ``verdict`` is the log's.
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
            drift_min_pct: 0, drift_z: 3, fallback_ratio: 2.0, poll_s: 30,
            warm_optimizer: {name: hooke-jeeves, step: 0.05, max_evals: 200},
            files: {table: "{log}__Ground_Floor.csv", top: "{log}__Top_Floor.csv"},
            overrides: {2026-12-03T0800_run.csv: {sensors: [...]}}}

Warnings
    A fit's warnings (its verdict's reasons, ...) are recorded in the worker and issued again
    in this process as BatchLogWarning, ``"<log>: <category>: <message>"``; summary.csv
    ``warnings`` keeps them (`` | `` between them), batch.json too.

Progress (logs done / total, ETA) goes to stderr on a terminal only. ``watch=True`` keeps
polling DATA_DIR every ``poll_s`` seconds and calibrates new or changed logs once their size
and modification time are stable across a poll; stop it with Ctrl-C.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import stat
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from .._io import atomic_write_text
from .._progress import Progress
from .._validate import as_int
from ..config import Config, load_config
from ..data.files import file_sha256
from ..exceptions import ConfigError, TbmcalError, TbmcalWarning
from ..rundir_schema import DRIFT_CSV, FIT_JSON, SUMMARY_CSV
from .batch_executors import _executor, _LiveProgress
from .batch_tables import (
    drift_frame,
    plot_drift,
    summary_frame,
)
from .batch_worker import (
    LogOutcome,
    _check_optimizer_specs,
    _config_key,
    _optimizer_specs,
    _options,
    _read_json,
    _read_state,
    group_sha256,
    grouped_logs,
    log_time,
    reference_rank,
    verdict_of,
)

__all__ = ["BatchInterrupted", "BatchResult", "run_batch"]

#: in warm_start reference, how many reference candidates come out suspect before the best of
#: them is used as the start anyway (the warm fits from it are refitted cold when suspect)
MAX_REFERENCE_TRIES = 3


class BatchInterrupted(TbmcalError):
    """The batch was interrupted; finished logs are on disk and a rerun continues."""


class BatchLogWarning(TbmcalWarning):
    """A warning of one log's fit, issued again by the batch with the log's name first."""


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
    #: why ``reference`` is the drift reference (the configured or first log, or the
    #: best-verdict log when that one is suspect)
    reference_reason: str = ""

    @property
    def counts(self) -> dict[str, int]:
        c = {"total": len(self.logs), "ok": 0, "failed": 0, "skipped": 0, "failed_unchanged": 0}
        for lg in self.logs:
            if lg.status == "skipped" and lg.result == "failed":  # failed before, not retried:
                c["failed"] += 1  # still a failed log (counted apart as unchanged too)
                c["failed_unchanged"] += 1
            else:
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
        again = (
            f" ({c['failed_unchanged']} of them unchanged, not retried)"
            if c["failed_unchanged"]
            else ""
        )
        lines = [
            f"batch: {c['total']} logs: {c['ok']} calibrated, {c['skipped']} unchanged "
            f"(skipped), {c['failed']} failed{again}; {c['flagged']} drift flags",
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
        lines += _reference_lines(self)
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
            "reference_reason": self.reference_reason,
            "not_assessable": int((~self.drift["assessable"]).sum()) if len(self.drift) else 0,
            "wall_time_s": round(self.wall_time_s, 3),
            "logs": json.loads(self.summary.to_json(orient="records")),
            "flagged": json.loads(self.drift[self.drift["flagged"]].to_json(orient="records"))
            if len(self.drift)
            else [],
        }


def _reference_lines(res: BatchResult) -> list[str]:
    """The console's lines on the drift reference, the starts that were refitted and the
    changes drift cannot judge (undetermined parameters)."""
    lines = []
    if res.reference:
        lines.append(f"drift reference: {res.reference} ({res.reference_reason})")
    for lg in res.logs:
        if lg.status == "ok" and lg.start_reason and "refitted cold" in lg.start_reason:
            lines.append(f"  {lg.name}: {lg.start_reason}")
    d = res.drift
    if len(d) and not d["assessable"].all():
        na = d[~d["assessable"]]
        lines.append(f"{len(na)} change(s) not assessable (parameter not determined; see "
                     "drift.csv note):")  # fmt: skip
        lines += [f"  {r.log}: {r.parameter}: {r.note}" for r in na.itertuples()]
    return lines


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
    drift_z: float | None = None,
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
            "drift_z": drift_z,
            "threshold_pct": threshold_pct,
            "fallback_ratio": fallback_ratio,
            "poll_s": poll_s,
            "warm_optimizer": warm_optimizer,
        },
    )
    if cfg.measurement_mapping is None:
        raise ConfigError(
            "batch needs one 'measurement' mapping (its file is replaced by each log)",
            key="measurement",
            file=cfg.file,
        )
    from .fit_problem import calibrate_spec

    try:
        cal = calibrate_spec(cfg)
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    if not cal.parameters:
        raise ConfigError(
            "nothing to calibrate: add calibrate.parameters",
            key="calibrate.parameters",
            file=cfg.file,
        )
    full_spec, warm_spec = _optimizer_specs(cfg, max_evals, opts.warm_optimizer)
    data_dir = Path(data_dir).resolve()
    if not data_dir.is_dir():
        raise ConfigError(f"not a folder: {data_dir}", key="DATA_DIR")
    from .._outdir import claim

    key = "--out" if out is not None else ("output.dir" if cfg.output.dir else "name")
    if out is None:
        out = cfg.run_dir(None) / "batch"
    out = Path(out).resolve()
    claim(out, key=key, file=None if key == "--out" else cfg.file, inputs=cfg.input_files(),
          input_dirs=[data_dir], command="tbmcal batch", create=False)  # fmt: skip
    workers = as_int(workers or 1, "workers", minimum=1)
    seed = seed if seed is not None else cal.seed
    settings = {
        "seed": seed,
        "optimizer": full_spec,
        "warm_start": opts.warm_start,
        "reference": opts.reference,
        "warm_optimizer": warm_spec,
        "fallback_ratio": opts.fallback_ratio,
    }
    ctx = _Context(cfg, data_dir, out, opts, full_spec, warm_spec, settings, seed)
    if not watch and not ctx.listing() and opts.files:
        raise ConfigError(
            f"no log in {data_dir} matches batch.files ({', '.join(opts.files.values())})",
            key="batch.files",
            file=cfg.file,
        )
    if not watch and not ctx.listing():  # (watch waits for logs to arrive)
        there = sorted(p.name for p in data_dir.iterdir() if p.is_file())
        found = f"{len(there)} files there" + (f" ({', '.join(there[:5])}" + (
            ", ...)" if len(there) > 5 else ")") if there else "")  # fmt: skip
        raise ConfigError(
            f"no log in {data_dir} matches the pattern {opts.pattern!r}; found {found}; "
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
            time.sleep(opts.poll_s)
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
        self._reported: set[Path] = set()

    def listing(self) -> dict[Path, Any]:
        """The logs matching the pattern: regular files outside the batch's own output and
        any folder tbmcal writes (a pattern such as ``**/*.csv`` would read summary.csv
        back); a log that cannot be read (a dangling symbolic link) is reported, once."""
        from .._outdir import is_tbmcal_dir

        if self.opts.files:
            return self._grouped_listing()
        out = {}
        for p in sorted(self.data_dir.glob(self.opts.pattern)):
            if p.is_relative_to(self.out) or any(
                is_tbmcal_dir(d) for d in p.parents
                if d != self.data_dir and d.is_relative_to(self.data_dir)
            ):  # fmt: skip
                continue
            try:
                st = p.stat()
            except OSError as exc:
                self._report(p, "a symbolic link to a missing file" if p.is_symlink()
                             else f"cannot be read ({exc.strerror})")  # fmt: skip
                continue
            if not stat.S_ISREG(st.st_mode):
                if not p.is_dir():
                    self._report(p, "not a regular file")
                continue
            out[p] = (st.st_size, st.st_mtime_ns)
        return out

    def _report(self, p: Path, why: str) -> None:
        if p not in self._reported:
            self._reported.add(p)
            target = f" ({os.readlink(p)})" if p.is_symlink() else ""
            warnings.warn(f"{p}: {why}{target}: left out of the batch", TbmcalWarning,
                          stacklevel=3)  # fmt: skip

    def _grouped_listing(self) -> dict[Path, Any]:
        """Multi-file logs (``batch.files``): DATA_DIR/<log name> -> the (size, mtime) of each
        of its files (None for a missing one); the files themselves in ``self.groups``."""
        self.groups = grouped_logs(self.data_dir, self.opts.files or {})
        out: dict[Path, Any] = {}
        for name, files in self.groups.items():
            sig = []
            for f in files.values():
                try:
                    st = f.stat()
                    sig.append((st.st_size, st.st_mtime_ns))
                except OSError:
                    sig.append(None)
            out[self.data_dir / name] = tuple(sig)
        return out

    def plan(self, only: set[Path] | None) -> list[LogOutcome]:
        files = [p for p in self.listing() if only is None or p in only]
        logs, used = [], set()
        for p in files:
            group = getattr(self, "groups", {}).get(p.name) if self.opts.files else None
            if group is not None:  # a multi-file log: its name, newest file, merged sha256
                there = [f for f in group.values() if f.is_file()]
                newest = max(there, key=lambda f: f.stat().st_mtime_ns)
                t, src = log_time(newest, name=p.name)
                logs.append(LogOutcome(p, group_sha256(group), t, src, "", self.out / p.name,
                                       files=group))  # fmt: skip
                logs[-1].key = self._key(logs[-1].sha256)
                continue
            t, src = log_time(p)
            sha = file_sha256(p)
            key = self._key(sha)
            name = p.stem if p.stem not in used else p.name
            used.add(name)
            logs.append(LogOutcome(p, sha, t, src, key, self.out / name))
        logs.sort(key=lambda lg: (lg.log_time, lg.name))
        return self._with_overrides(logs, only is None)

    def _key(self, sha: str, override: Mapping[str, Any] | None = None) -> str:
        """A log's key: its sha256 with the config's and the settings' (batch.json), and its
        ``batch.overrides`` entry when it has one."""
        parts = {"config": self.config_sha, "log": sha, "settings": self.settings}
        if override:
            parts["override"] = override
        return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()

    def _override(self, lg: LogOutcome) -> dict[str, Any] | None:
        """The log's ``batch.overrides`` entry (by its name or file stem), if any."""
        given = self.opts.overrides or {}
        return next((dict(v) for k, v in given.items() if k in (lg.name, lg.file.stem)), None)

    def _with_overrides(self, logs: list[LogOutcome], every: bool) -> list[LogOutcome]:
        """The logs' keys with their overrides; ConfigError for an override naming no log
        (checked when ``every`` log is planned)."""
        for lg in logs:
            if (ov := self._override(lg)) is not None:
                lg.key = self._key(lg.sha256, ov)
        names = {n for lg in logs for n in (lg.name, lg.file.stem)}
        unknown = [k for k in self.opts.overrides or {} if k not in names]
        if every and unknown:
            raise ConfigError(
                f"batch.overrides names no log in {self.data_dir}: {', '.join(unknown)} (logs: "
                f"{', '.join(lg.name for lg in logs[:5])}{', ...' if len(logs) > 5 else ''})",
                key="batch.overrides",
                file=self.cfg.file,
            )
        return logs

    def run_pass(self, *args, **kwargs) -> BatchResult:
        """One pass, holding ``<out>/.lock``: a second batch on the same folder is refused
        (RunLocked names the holder's pid) while this one runs; each log's fit holds its run
        directory's lock (see tbmcal._lock)."""
        from .._lock import RunLock

        with RunLock(self.out, "tbmcal batch"):
            return self._run_pass(*args, **kwargs)

    def _run_pass(self, workers, scheduler, resume, force, progress, on_log, only=None):
        from .._outdir import mark

        t0 = time.monotonic()
        mark(self.out, "tbmcal batch")
        logs = self.plan(only)
        ref_name = self.opts.reference
        if ref_name is not None and not any(ref_name in (lg.name, lg.file.stem) for lg in logs):
            raise ConfigError(
                f"reference log '{ref_name}' is not in {self.data_dir} "
                f"(pattern {self.opts.pattern})",
                key="batch.reference",
                file=self.cfg.file,
            )
        todo: list[LogOutcome] = []
        for lg in logs:
            st = _read_state(lg.run_dir)
            final = st is not None and st.get("state") == "done" and st.get("key") == lg.key
            final = final and (st.get("result") == "ok" or st.get("failure_kind") == "data")
            summary = _read_json(lg.run_dir / FIT_JSON) if final else None
            if final and not force and (summary is not None or st.get("result") != "ok"):
                lg.status, lg.result = "skipped", st["result"]
                lg.start, lg.failure_kind = st.get("start", ""), st.get("failure_kind", "")
                lg.reason = "unchanged since " + str(st.get("finished_utc", "the last run"))
                if st["result"] != "ok":
                    lg.reason += f" (failed: {st.get('reason', '')})"
                lg.summary = summary if st["result"] == "ok" else None
                lg.start_reason = str(st.get("start_reason") or "")
                lg.warnings = list(st.get("warnings") or [])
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
                    job["start_reason"] = self._start_reason(lg, start, logs)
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
                    _took(lg, res)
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
        mode = self.opts.warm_start
        if mode == "none":
            return None
        if mode == "previous":
            before = [o for o in logs if (o.log_time, o.name) < (lg.log_time, lg.name)]
            if any(o.status == "pending" for o in before):
                return False
            ok = [o for o in before if o.result == "ok" and o.summary]
            ok = [o for o in ok if verdict_of(o.summary) != "suspect"]  # not a suspect start
            return ok[-1] if ok else None
        anchor = self._anchor(logs)
        if anchor is None:
            return None  # nothing is ok and nothing is pending ahead of it
        if anchor is lg:
            return None
        if anchor.status == "pending":
            return False
        return anchor

    def _candidates(self, logs: list[LogOutcome]) -> list[LogOutcome]:
        """The logs in the order they are tried as the reference: the configured one first,
        then time order."""
        order = list(logs)
        ref = self.opts.reference
        if ref is not None:
            order.sort(key=lambda o: ref not in (o.name, o.file.stem))
        return order

    def _anchor(self, logs: list[LogOutcome]) -> LogOutcome | None:
        """The log the others start warm from, or the pending log that is fitted cold to see
        whether it can be: the first candidate whose fit is ok and not suspect; a candidate
        that fails or comes out suspect passes to the next one (fitted cold). After
        MAX_REFERENCE_TRIES suspect ones, the best of them (:func:`reference_rank`)."""
        suspect: list[LogOutcome] = []
        for o in self._candidates(logs):
            if o.status == "pending":
                return o
            if o.result == "ok" and o.summary:
                if verdict_of(o.summary) != "suspect":
                    return o
                suspect.append(o)
                if len(suspect) == MAX_REFERENCE_TRIES:
                    break
        return min(suspect, key=lambda o: reference_rank(o.summary or {})) if suspect else None

    def _start_reason(self, lg: LogOutcome, start: LogOutcome | None, logs) -> str:
        """Why ``lg`` starts as it does (summary.csv ``start_reason``)."""
        mode = self.opts.warm_start
        if mode == "none":
            return "warm_start none: every log is fitted cold"
        if start is not None:
            what = "the previous ok log" if mode == "previous" else "the warm-start reference"
            note = "" if verdict_of(start.summary) != "suspect" else (
                f"; it is suspect: the best of {MAX_REFERENCE_TRIES} suspect reference "
                "candidates")  # fmt: skip
            return f"warm from {start.name} ({what}{note})"
        if mode == "previous":
            return "fitted cold: no earlier ok log with a verdict that is not suspect"
        order = self._candidates(logs)
        earlier = [o for o in order[: order.index(lg)] if o.status != "pending"]
        if not earlier:
            first = "the configured reference" if self.opts.reference else "the first log"
            return f"reference candidate ({first}), fitted cold"
        suspect = [o.name for o in earlier if o.result == "ok"]
        failed = [o.name for o in earlier if o.result != "ok"]
        why = [f"{', '.join(suspect)} are suspect"] if suspect else []
        why += [f"{', '.join(failed)} failed"] if failed else []
        return f"reference candidate, fitted cold: the earlier candidate(s) {'; '.join(why)}"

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
            "log": {k: str(v) for k, v in lg.files.items()} if lg.files else str(lg.file),
            "override": self._override(lg),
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
            "fallback_ratio": self.opts.fallback_ratio,
        }

    # -- tables ----------------------------------------------------------------------------------
    def _write_tables(self, logs: list[LogOutcome], final: bool) -> BatchResult:
        ref, why = self._drift_reference(logs)
        summary = summary_frame(logs, self._roles(logs, ref, why))
        drift = drift_frame(logs, ref, self.opts.drift_min_pct, self.opts.drift_z)
        files = {"summary": self.out / SUMMARY_CSV, "drift": self.out / DRIFT_CSV}
        _write_if_changed(files["summary"], _csv(summary))
        drift_changed = _write_if_changed(files["drift"], _csv(drift))
        if final:
            files["plot"] = self.out / "drift.png"
            if drift_changed or not files["plot"].exists():
                plot_drift(drift, files["plot"], _units(logs))
        return BatchResult(self.out, logs, summary, drift, reference=ref, files=files,
                           reference_reason=why)  # fmt: skip

    def _drift_reference(self, logs: list[LogOutcome]) -> tuple[str | None, str]:
        """(the log drift is measured against, why): the configured reference (else the first
        ok log in time order) unless its verdict is suspect; then the best-verdict ok log
        (:func:`reference_rank`: not suspect, then the lowest objective relative to its noise
        floor; time order breaks ties)."""
        ok = [lg for lg in logs if lg.result == "ok" and lg.summary]
        if not ok:
            return None, ""
        ref = self.opts.reference
        given = next((lg for lg in ok if ref is not None and ref in (lg.name, lg.file.stem)), None)
        first = given or ok[0]
        what = "the configured reference" if given is not None else "the first ok log"
        if verdict_of(first.summary) != "suspect":
            return first.name, what
        best = min(ok, key=lambda lg: reference_rank(lg.summary or {}))
        if best is first:
            return first.name, f"{what}; suspect, but no ok log has a verdict that is not"
        s = best.summary or {}
        floor = (s.get("verdict") or {}).get("noise_floor")
        how = f"objective {float(s['objective_after']):.4g}"
        how += f" = {float(s['objective_after']) / float(floor):.3g} x its noise floor" if (
            floor) else ""  # fmt: skip
        verdict = verdict_of(s) or "none"
        return best.name, (f"{what}, {first.name}, is suspect: the best-verdict log instead "
                           f"(verdict {verdict}, {how})")  # fmt: skip

    def _roles(self, logs: list[LogOutcome], ref: str | None, why: str = "") -> dict[str, str]:
        """summary.csv ``role``: the warm-start reference and the drift reference (last, with
        why: ``drift reference (WHY)``)."""
        roles: dict[str, list[str]] = {}
        anchor = self._anchor(logs) if self.opts.warm_start == "reference" else None
        if anchor is not None and anchor.status != "pending":
            roles[anchor.name] = ["warm-start reference"]
        if ref is not None:
            role = f"drift reference ({why})" if why else "drift reference"
            roles.setdefault(ref, []).append(role)
        return {k: ", ".join(v) for k, v in roles.items()}


def _took(lg: LogOutcome, res: Mapping[str, Any]) -> None:
    """A finished log's start reason and warnings; the warnings are issued again here, each
    naming its log (a worker's own would not say which log they are about)."""
    lg.start_reason = str(res.get("start_reason") or "")
    lg.warnings = list(res.get("warnings") or [])
    for w in lg.warnings:
        warnings.warn(f"{lg.name}: {w}", BatchLogWarning, stacklevel=2)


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


def _csv(df: pd.DataFrame) -> str:
    buf = io.StringIO()
    df.to_csv(buf, index=False, float_format="%.9g")
    return buf.getvalue()


def _units(logs: list[LogOutcome]) -> dict[str, str]:
    """Each calibrated parameter's unit, from the first log whose fit.json records them."""
    for lg in logs:
        params = (lg.summary or {}).get("parameters") or {}
        units = {n: str(p["unit"]) for n, p in params.items() if p.get("unit")}
        if units:
            return units
    return {}
