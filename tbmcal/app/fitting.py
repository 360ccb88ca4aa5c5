"""``tbmcal fit``: from a config to calibrated.yaml, errors.csv/.md, history.csv and fit.json.

The run directory is always consistent: every file is written atomically, history.csv grows by
whole batches, and ``resume=True`` replays the (deterministic, seeded) optimizer through the
evaluation cache loaded from history.csv (and history_residuals.bin), so no finished evaluation
is repeated and the result is that of an uninterrupted run (optuna replays its seeded study).
Resuming refuses another config, other data or another seed than the run's; on a finished fit
it does nothing (``FitResult.note`` says so). One live fit per run directory: ``.lock`` (see
tbmcal._lock). An interruption (Ctrl-C, SIGTERM on the command line) writes fit.json with
``status: interrupted`` and the best point so far, then raises :class:`FitInterrupted`.
``write=False`` runs the same fit in memory: no run directory, no file.
"""

from __future__ import annotations

import json
import time
import warnings
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd

from .. import __version__
from .._io import atomic_write_text
from .._lock import RunLock
from .._progress import Progress, StageClock
from ..calibration.evaluations import Evaluations
from ..calibration.objective import (
    PENALTY,
)
from ..calibration.optimizers import REGISTRY, Optimizer, get_optimizer, optimizer_class
from ..calibration.result import OptimizeResult
from ..config import Config, load_config
from ..config.storage import check_storage_file, resolve_storage
from ..exceptions import ConfigError, DataError, TbmcalError, TbmcalWarning
from ..rundir_schema import (
    ERRORS_CSV,
    FIT_JSON,
    HISTORY_CSV,
    OPTIMIZER_STATE,
    RESET_FILES,
    STUDY_DB,
    FitRecord,
    FitState,
)
from .fit_outputs import record_failure, write_outputs
from .fit_post import BestPoint, RunInfo, analyse_best, evaluate_best, fit_record
from .fit_problem import Problem, config_seed, preflight, staged
from .fit_result import FitResult
from .fit_resume import verify_history


class FitInterrupted(TbmcalError):
    """The fit was interrupted; what was finished is on disk and ``resume`` continues it."""


# -- the fit ---------------------------------------------------------------------------------------
def fit(
    config: str | Path | Config,
    *,
    out: str | Path | None = None,
    optimizer: str | Optimizer | None = None,
    max_evals: int | None = None,
    seed: int | None = None,
    resume: bool = False,
    storage: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    write: bool = True,
) -> FitResult:
    """Calibrate the config's ``calibrate.parameters`` and write the run directory.

    optimizer: a name or an Optimizer (its seed counts as the config's), replacing
    ``calibrate.optimizer``; max_evals/seed/storage override it; workers sets the number of
    threads of the batch kernels (default: all cores); progress: None = on a terminal only;
    write=False: nothing is written (``out`` is ignored, the result's run_dir is None).
    """
    if resume and not write:
        raise ValueError("resume=True continues a run directory: it needs write=True")
    args = (config, out, optimizer, max_evals, seed, resume, storage, progress, write)
    if not workers:
        return _fit(*args)
    import numba

    before = numba.get_num_threads()
    limit = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    numba.set_num_threads(max(1, min(int(workers), limit)))
    try:
        return _fit(*args)
    finally:
        numba.set_num_threads(before)  # the caller's setting, for later fits in this process


def _optimizer(
    opt_spec: dict[str, Any],
    optimizer: str | Optimizer | None,
    max_evals: int | None,
    storage: str | None,
    run_dir: Path | None,
) -> Optimizer:
    """The optimizer to run: the config's ``opt_spec``, or ``optimizer`` (a name or an
    instance), with the max_evals and storage overrides (a fit that writes keeps an optimizer's
    persistent state, optuna's study, in the run directory's study.db by default)."""
    if isinstance(optimizer, Optimizer):
        opt_spec = optimizer.settings()
    elif optimizer:
        opt_spec = {"name": optimizer}
    name = opt_spec.get("name")
    # an unknown name: the base class's defaults here, get_optimizer's error below
    cls = optimizer_class(name) if isinstance(name, str) and name in REGISTRY else Optimizer
    if max_evals is not None:
        key = next((k for k in cls.budget_options if k in opt_spec), "max_evals")
        opt_spec[key] = int(max_evals)
    if cls.storage_option is not None:
        own = f"sqlite:///{(run_dir / STUDY_DB).resolve()}" if run_dir is not None else None
        opt_spec[cls.storage_option] = storage or opt_spec.get(cls.storage_option) or own
    if isinstance(optimizer, Optimizer) and opt_spec == optimizer.settings():
        return optimizer
    return get_optimizer(opt_spec)


def _fit(
    config: str | Path | Config,
    out: str | Path | None,
    optimizer: str | Optimizer | None,
    max_evals: int | None,
    seed: int | None,
    resume: bool,
    storage: str | None,
    progress: bool | None,
    write: bool,
) -> FitResult:
    started = datetime.now(UTC)
    t0 = time.monotonic()
    cfg, problem, opt, run_dir, seed_in_config = _prepare(config, out, optimizer, max_evals,
                                                          storage, write)  # fmt: skip
    opt = staged(problem, opt)
    lock = RunLock(run_dir, "tbmcal fit").acquire() if run_dir is not None else None
    # (acquire raises RunLocked when a live run holds the run directory)
    try:
        begun = _begin(run_dir, cfg, problem, opt, seed, seed_in_config, resume, started)
        if isinstance(begun, FitResult):  # resume on a finished fit
            return begun
        seed, resume, kept = begun
        result, status, message, evals = _search(problem, opt, run_dir, resume, seed, kept,
                                                 progress)  # fmt: skip
        if result is not None:
            x_best = np.asarray(result.x)
            message = result.message
            result = result.replace(parameters=problem.space.values(x_best))
        elif evals.best_x is not None:
            x_best = np.asarray(evals.best_x)
        else:
            x_best = problem.space.x0()
        run = RunInfo(result, status, message, opt, seed, evals, started, t0)
        summary, errors, best = _summarise(problem, x_best, run, run_dir)
        if run_dir is not None:
            write_outputs(problem, run_dir, summary, errors, best)
    except Exception as exc:
        if run_dir is not None and not isinstance(exc, TbmcalError):  # not left "running"
            record_failure(run_dir, exc)
        raise
    finally:
        if lock is not None:
            lock.release()
    if status == "interrupted":
        where = (
            f"what is done is in {run_dir}; rerun with --resume to continue"
            if run_dir is not None
            else "nothing was written (write=False)"
        )
        raise FitInterrupted(f"fit interrupted after {evals.count} evaluations; {where}")
    return FitResult.from_summary(summary, errors, run_dir=run_dir, optimize=result)


def _prepare(
    config: str | Path | Config,
    out: str | Path | None,
    optimizer: str | Optimizer | None,
    max_evals: int | None,
    storage: str | None,
    write: bool,
) -> tuple[Config, Problem, Optimizer, Path | None, int | None]:
    """Every check of the input, then the run directory claimed: the config, the problem, the
    optimizer, the run directory (None when not writing) and the config's (or the given
    optimizer's) seed."""
    cfg = config if isinstance(config, Config) else load_config(config)
    problem, opt_spec = preflight(cfg)
    run_dir = cfg.run_dir(str(out) if out else None, claim=False) if write else None
    seed_in_config = config_seed(problem.calibrate)
    if isinstance(optimizer, Optimizer) and optimizer.seed is not None:
        seed_in_config = optimizer.seed
    if isinstance(opt_spec.get("storage"), str):  # relative: from the config's folder
        opt_spec["storage"] = resolve_storage(opt_spec["storage"], cfg.base_dir)
    given = storage or opt_spec.get("storage")  # (not the run directory's own study.db)
    try:
        opt = _optimizer(opt_spec, optimizer, max_evals, storage, run_dir)
        if given and opt.storage_url() == given:
            check_storage_file(given, "--storage" if storage else "calibrate.optimizer.storage")
    except ConfigError as exc:
        raise exc.located(file=None if storage else cfg.file) from None
    if run_dir is not None:
        cfg.claim(run_dir, str(out) if out else None)  # after every check of the input
    return cfg, problem, opt, run_dir, seed_in_config


def _begin(
    run_dir: Path | None,
    cfg: Config,
    problem: Problem,
    opt: Any,
    seed: int | None,
    seed_in_config: int | None,
    resume: bool,
    started: datetime,
) -> FitResult | tuple[int, bool, bytes | None]:
    """The run started: the earlier run checked (a finished one's output returned as is), the
    seed settled, a fresh run's old files removed and fit.json saying running. Returns the
    seed, whether it resumes, and the earlier fit.json's bytes (a resume)."""
    old = _check_resume(run_dir, cfg, problem, seed) if run_dir and resume else None
    if resume and old is None:  # (a history.csv without fit.json is not a run to continue)
        warnings.warn(
            f"--resume: no earlier run in {run_dir} (no fit.json): starting a fresh fit",
            TbmcalWarning,
            stacklevel=4,
        )
        resume = False
    if old is not None and old.get("status") in ("ok", "failed") and old.get("finished_utc"):
        return _finished_output(cast(Path, run_dir), old)
    if seed is None and run_dir and resume:  # a resumed run keeps its seed (another --seed
        seed = _recorded_seed(run_dir)  # is refused)
    if seed is None:
        seed = seed_in_config
    if seed is None:  # an unseeded fit draws one and records it: it can be rerun, and resumed
        seed = int(cast(int, np.random.SeedSequence().entropy) % 2**31)
    if not resume:  # the earlier run's files go first (see RESET_FILES)
        for path in [run_dir / name for name in RESET_FILES] if run_dir else []:
            path.unlink(missing_ok=True)
        _fresh_storage(opt, run_dir)
    meas_sha = [sc.measurement.sha256 for sc in problem.scenarios if sc.measurement is not None]
    state: FitState = {
        "config_sha256": cfg.sha256,
        "seed": seed,
        "measurement_sha256": meas_sha,
        "started_utc": started.isoformat(timespec="seconds"),
        "status": "running",
        "tbmcal_version": __version__,
    }
    if old is not None:  # a resumed run: fit.json says running again (the lock tells whether
        # it still is); the first start is kept
        state["started_utc"] = old.get("started_utc") or state["started_utc"]
        state["resumed_utc"] = started.isoformat(timespec="seconds")
    kept = (run_dir / FIT_JSON).read_bytes() if run_dir is not None and old else None
    if run_dir is not None:
        atomic_write_text(run_dir / FIT_JSON, json.dumps(state, indent=2))
    return seed, resume, kept


def _search(
    problem: Problem,
    opt: Any,
    run_dir: Path | None,
    resume: bool,
    seed: int,
    kept: bytes | None,
    progress: bool | None,
) -> tuple[OptimizeResult | None, str, str, Evaluations]:
    """The search, through the evaluation log (history.csv, replayed on a resume): its result
    (None when interrupted), status, message and the log."""
    space, objective = problem.space, problem.objective
    # least squares asks for residual vectors of points evaluated earlier (the staged
    # strategy: its candidates), and a resume must not simulate them again
    evals = Evaluations(
        space,
        objective.batch_fn,
        path=run_dir / HISTORY_CSV if run_dir is not None else None,
        resume=resume,
        residuals=True,
        penalty=PENALTY,
        store_residuals=opt.stores_residuals,
    )
    evals.stage = opt.name
    bar, logs = _progress(opt, evals, progress)
    if resume and evals.n_loaded and run_dir is not None:  # checked first (fit_resume)
        verify_history(evals, objective, run_dir / FIT_JSON, kept)
    status, message = "ok", ""
    result = None
    try:
        result = opt.minimize(
            evals,
            x0=space.x0(),
            seed=seed,
            checkpoint=run_dir / OPTIMIZER_STATE if run_dir is not None else None,
        )
    except KeyboardInterrupt:
        status, message = "interrupted", "interrupted; rerun with --resume to continue"
    finally:
        bar.close()
        for log in logs.values():  # later evaluations (the intervals) are not the search's
            if log is not evals:
                log.detach()
        evals.on_batch = None
    return result, status, message, evals


def _progress(
    opt: Any, evals: Evaluations, enabled: bool | None
) -> tuple[Progress, dict[str, Evaluations]]:
    """The fit's progress line over every stage (the staged strategy's stand-ins first, each
    within its budget, then the target's max_evals), and the logs by stage; the stand-ins'
    evaluations go into history.csv too. Announces a cold kernel cache's one-time compile."""
    from ..kernels import COMPILE_S, jit_cache_cold

    logs: dict[str, Evaluations] = {}
    for name, log in opt.stand_ins().items():
        if isinstance(log, Evaluations):
            log.attach(evals, name)
            logs[name] = log
    logs["target"] = evals
    cap = opt.stand_in_evals() if len(logs) > 1 else 0
    budgets = {k: cap if k != "target" else opt.max_evals for k in logs}
    clock = StageClock(budgets, {k: log.count for k, log in logs.items()})
    bar = Progress("fit", clock.total, "evaluations", enabled)
    cold = bar.enabled and jit_cache_cold()  # (before anything compiles)
    if cold:
        lo, hi = COMPILE_S
        first = "the first simulation" + (" (after the stand-ins)" if len(logs) > 1 else "")
        bar.say(f"{first} compiles the kernels (numba, once per installation: about {lo}-{hi} "
                "s on 2 cores, silent; later fits skip it)")  # fmt: skip

        def announce(n: int) -> None:
            evals.before_batch = None
            if len(logs) > 1:
                bar.say(f"stand-ins done; compiling the simulation kernels now (about {lo}-{hi} s)")

        evals.before_batch = announce

    def tick(stage: str) -> Any:
        def on_batch(n: int) -> None:
            clock.record(stage, n)
            log = logs[stage]
            where = "" if len(logs) == 1 else f"{stage}, "
            bar.update(clock.total_done, f"{where}best {log.best_objective:.4g}",
                       total=clock.total, eta=clock.eta_text(), bound=True)  # fmt: skip

        return on_batch

    for stage, log in logs.items():
        log.on_batch = tick(stage)
    return bar, logs


def _finished_output(run_dir: Path, old: Mapping[str, Any]) -> FitResult:
    """``resume`` on a finished fit: its output as on disk, nothing written."""
    try:
        errors = pd.read_csv(run_dir / ERRORS_CSV)
    except (OSError, ValueError):
        errors = pd.DataFrame(old.get("errors") or [])
    failed = old["status"] == "failed"
    note = (
        f"{'error: ' if failed else ''}nothing to resume: the fit in {run_dir} finished "
        f"(status {old['status']}, {old.get('nfev', '?')} evaluations, {old['finished_utc']})"
        + (f": {' '.join(str(old.get('message') or '').split())[:200]}" if failed else "")
        + "; its files are unchanged. Run without --resume to fit again."
    )
    return FitResult.from_summary(cast(FitRecord, old), errors, run_dir=run_dir, note=note)


def _fresh_storage(opt: Optimizer, run_dir: Path | None) -> None:
    """A fresh (not resumed) fit of an optimizer with a persistent storage (optuna's study)
    starts anew: the run directory's study.db is removed, what another storage holds under
    the optimizer's name is replaced (with a warning)."""
    url = opt.storage_url()
    if url is None:  # none, or in memory (write=False): always fresh
        return
    if run_dir is not None and url == f"sqlite:///{(run_dir / STUDY_DB).resolve()}":
        for suffix in ("", "-journal", "-wal", "-shm"):
            (run_dir / f"{STUDY_DB}{suffix}").unlink(missing_ok=True)
        return
    replaced = opt.drop_stored()
    if replaced:
        warnings.warn(
            f"a fresh fit: replaced {replaced} in {url}; --resume continues a study instead",
            TbmcalWarning,
            stacklevel=4,
        )


def _check_resume(run_dir: Path, cfg: Config, problem: Problem, seed: int | None) -> dict | None:
    """The earlier run's fit.json (None when there is none); ConfigError/DataError, naming the
    file that changed, when resuming would mix two problems: another config, other data, or
    another seed than the run's."""
    state_file = run_dir / FIT_JSON
    if not state_file.exists():
        return None
    try:
        old = json.loads(state_file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DataError(
            f"cannot resume: not readable ({exc}); run without --resume to start again",
            file=str(state_file),
        ) from None
    if not isinstance(old, dict):
        raise DataError(
            "cannot resume: expected a JSON object; run without --resume to start again",
            file=str(state_file),
        )
    again = f"run without --resume to start again, or use another --out than {run_dir}"
    if old.get("config_sha256") and cfg.sha256 and old["config_sha256"] != cfg.sha256:
        raise ConfigError(
            "the config changed since this run started (sha256 differs): --resume would mix "
            f"two problems; {again}",
            file=cfg.file,
        )
    was = old.get("measurement_sha256")
    if was is None and isinstance(old.get("measurement"), list):  # a summary (interrupted)
        was = [m.get("sha256") for m in old["measurement"] if isinstance(m, dict)]
    now = [sc.measurement for sc in problem.scenarios if sc.measurement is not None]
    if isinstance(was, list) and was:
        if len(was) != len(now):
            raise DataError(
                f"this run started with {len(was)} measurement(s), the config now has "
                f"{len(now)}: --resume would mix two problems; {again}",
                file=cfg.file,
            )
        for m, sha in zip(now, was, strict=True):
            if sha and sha != m.sha256:
                raise DataError(
                    f"the data changed since this run started (sha256 {m.sha256[:12]}… differs "
                    f"from {str(sha)[:12]}… in {state_file.name}'s measurement_sha256): --resume "
                    f"would mix two problems; {again}",
                    file=str(m.record.source),
                )
    recorded = old.get("seed")
    if seed is not None and isinstance(recorded, int) and int(seed) != recorded:
        raise ConfigError(
            f"seed {seed} (--seed) is not the seed {recorded} this run started with: --resume "
            f"would mix two searches; resume with --seed {recorded} (or without --seed); or "
            f"{again}",
            file=str(state_file),
        )
    return old


def _recorded_seed(run_dir: Path) -> int | None:
    """The seed an interrupted run in run_dir drew (fit.json), if any."""
    try:
        seed = json.loads((run_dir / FIT_JSON).read_text()).get("seed")
    except (OSError, ValueError):
        return None
    return int(seed) if isinstance(seed, int) else None


def _summarise(
    problem: Problem,
    x_best: np.ndarray,
    run: RunInfo,
    run_dir: Path | None = None,
) -> tuple[FitRecord, pd.DataFrame, BestPoint]:
    """fit.json's content, errors.csv's table and the best point (x_best: unit cube), which
    is simulated once here (fit_post)."""
    best = evaluate_best(problem, x_best)
    analysis = analyse_best(problem, best, run.result, run.opt, run.seed, run_dir,
                            finished=run.status == "ok",
                            fit_evaluations=int(run.evals.count))  # fmt: skip
    summary, errors = fit_record(problem, best, analysis, run)
    return summary, errors, best
