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

import dataclasses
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
from ..calibration.identifiability import Identifiability, analyse, jacobian
from ..calibration.objective import (
    PENALTY,
    Objective,
)
from ..calibration.optimizers import Optimizer, get_optimizer
from ..calibration.optimizers.least_squares import LeastSquares
from ..calibration.optimizers.optuna_search import OptunaSearch, drop_study
from ..calibration.optimizers.staged import Staged
from ..calibration.result import OptimizeResult
from ..calibration.space import ParameterSpace
from ..calibration.uncertainty import Uncertainty
from ..config import Config, load_config
from ..config.storage import check_storage_file, resolve_storage
from ..exceptions import ConfigError, DataError, FitWarning, TbmcalError, TbmcalWarning
from ..model import modal_analysis
from ..rundir_schema import (
    ERRORS_CSV,
    FIT_JSON,
    HISTORY_CSV,
    OPTIMIZER_STATE,
    RESET_FILES,
    STUDY_DB,
    FitRecord,
    FitState,
    ParameterRecord,
)
from .fit_intervals import global_confidence, intervals
from .fit_outputs import error_table, parameter_units, record_failure, write_outputs
from .fit_problem import Problem, config_seed, preflight, staged
from .fit_result import FitResult
from .fit_resume import verify_history
from .model_metrics import judge_fit, modal_stand_in
from .model_metrics import noise_floor as waveform_floor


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
    instance), with the max_evals and optuna storage overrides (a fit that writes keeps its
    optuna study in the run directory's study.db by default)."""
    if isinstance(optimizer, Optimizer):
        opt_spec = optimizer.settings()
    elif optimizer:
        opt_spec = {"name": optimizer}
    if max_evals is not None:
        n_trials = opt_spec.get("name") == "optuna" and "n_trials" in opt_spec
        opt_spec["n_trials" if n_trials else "max_evals"] = int(max_evals)
    if opt_spec.get("name") == "optuna":
        own = f"sqlite:///{(run_dir / STUDY_DB).resolve()}" if run_dir is not None else None
        opt_spec["storage"] = storage or opt_spec.get("storage") or own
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
        if isinstance(opt, OptunaSearch) and given and opt.storage == given:
            check_storage_file(given, "--storage" if storage else "calibrate.optimizer.storage")
    except ConfigError as exc:
        raise exc.located(file=None if storage else cfg.file) from None
    if run_dir is not None:
        cfg.claim(run_dir, str(out) if out else None)  # after every check of the input

    opt = staged(problem, opt)
    lock = RunLock(run_dir, "tbmcal fit").acquire() if run_dir is not None else None
    # (acquire raises RunLocked when a live run holds the run directory)
    try:
        old = _check_resume(run_dir, cfg, problem, seed) if run_dir and resume else None
        if resume and old is None:  # (a history.csv without fit.json is not a run to continue)
            warnings.warn(
                f"--resume: no earlier run in {run_dir} (no fit.json): starting a fresh fit",
                TbmcalWarning,
                stacklevel=3,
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
            if isinstance(opt, OptunaSearch):
                _fresh_study(opt, run_dir)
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
            store_residuals=isinstance(opt, (LeastSquares, Staged)),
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
        if result is not None:
            x_best = np.asarray(result.x)
            message = result.message
            result = result.replace(parameters=space.values(x_best))
        elif evals.best_x is not None:
            x_best = np.asarray(evals.best_x)
        else:
            x_best = space.x0()
        summary, errors = _summarise(
            problem, x_best, result, evals, status, message, opt, started, t0, seed, run_dir
        )
        if run_dir is not None:
            write_outputs(problem, run_dir, summary, errors, x_best)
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


def _progress(
    opt: Any, evals: Evaluations, enabled: bool | None
) -> tuple[Progress, dict[str, Evaluations]]:
    """The fit's progress line over every stage (the staged strategy's stand-ins first, each
    within its budget, then the target's max_evals), and the logs by stage; the stand-ins'
    evaluations go into history.csv too. Announces a cold kernel cache's one-time compile."""
    from ..calibration.optimizers.staged import stand_in_budget
    from ..kernels import COMPILE_S, jit_cache_cold

    logs: dict[str, Evaluations] = {}
    if isinstance(opt, Staged):
        for name, log in opt.smooth.items():
            if isinstance(log, Evaluations):
                log.attach(evals, name)
                logs[name] = log
    logs["target"] = evals
    cap = stand_in_budget(opt.max_evals, opt.options.smooth_evals) if len(logs) > 1 else 0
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


def _fresh_study(opt: OptunaSearch, run_dir: Path | None) -> None:
    """A fresh (not resumed) optuna fit starts a new study: the run directory's study.db is
    removed, a study of the same name in another storage is replaced (with a warning)."""
    if opt.storage is None:  # in memory (write=False): always fresh
        return
    if run_dir is not None and opt.storage == f"sqlite:///{(run_dir / STUDY_DB).resolve()}":
        for suffix in ("", "-journal", "-wal", "-shm"):
            (run_dir / f"{STUDY_DB}{suffix}").unlink(missing_ok=True)
        return
    n = drop_study(opt.storage, opt.study_name)
    if n:
        warnings.warn(
            f"a fresh fit: replaced study '{opt.study_name}' ({n} trials) in {opt.storage}; "
            "--resume continues a study instead",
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
    result: OptimizeResult | None,
    evals: Evaluations,
    status: str,
    message: str,
    opt: Any,
    started: datetime,
    t0: float,
    seed: int,
    run_dir: Path | None = None,
) -> tuple[FitRecord, pd.DataFrame]:
    """fit.json's content and errors.csv's table at x_best (unit cube)."""
    space, objective = problem.space, problem.objective
    before, after = objective.evaluate([{}, space.targets(x_best)])

    def residuals_batch(X: np.ndarray) -> np.ndarray:
        return np.stack([e.residuals for e in objective.evaluate([space.targets(x) for x in X])])

    best = space.targets(x_best)
    simulated = _best_signals(objective, best) if after.ok else None
    residuals = None
    floor = None
    if objective.targets.kind.waveform and after.ok and simulated is not None:
        residuals = [cast(np.ndarray, c.measured) - y
                     for c, y in zip(objective.conditions, simulated, strict=True)]  # fmt: skip
        floor = waveform_floor(problem.scenarios, residuals, objective.targets)
    ident: Identifiability | None = None
    unc: Uncertainty | None = None
    rival_reasons: list[str] = []
    if after.ok and space.dim:
        J = jacobian(residuals_batch, x_best)
        ident = analyse(space.free_names, x_best, J, after.residuals,
                        labels=getattr(objective, "residual_labels", None))  # fmt: skip
        notes = getattr(objective, "identifiability_notes", ())
        if notes:
            ident = dataclasses.replace(
                ident, warning="; ".join([ident.warning, *notes] if ident.warning else notes)
            )
        unc = intervals(problem, x_best, J, after.residuals, ident, residuals_batch, seed,
                        run_dir, finished=status == "ok",
                        fit_evaluations=int(evals.count))  # fmt: skip
        phases = (result.info.get("phases") or []) if result is not None else []
        modal = opt.smooth.get("modal") if isinstance(opt, Staged) else None
        if modal is None and objective.targets.kind.smooth_first:  # a local or warm search
            stand_in = modal_stand_in(problem.scenarios, objective.conditions, objective.targets)
            if stand_in is not None:
                modal = Evaluations(space, stand_in.batch_fn, residuals=True, penalty=PENALTY)
        unc, rival_reasons = global_confidence(
            problem, unc, ident, x_best, after.residuals, after.objective, phases,
            residuals_batch, modal, floor,
        )  # fmt: skip
        und = [n for n, u in zip(unc.names, unc.undetermined, strict=True) if u]
        ident = dataclasses.replace(  # what the data determine, globally
            ident,
            determined=tuple(n for n in ident.names if n not in und),
            undetermined=tuple(n for n in ident.names if n in und),
        )
    smooth = result.info.get("smooth_nfev") if result is not None else None
    stand_ins = {str(k): int(v) for k, v in (smooth or {}).items()}
    values = space.values(x_best)
    params: dict[str, ParameterRecord] = {}
    units = parameter_units(problem)
    for p in space.names:
        spec = space[p]
        params[p] = {
            "value": float(values[p]),
            "unit": units[p],
            "initial": float(spec.initial),
            "bounds": [float(spec.lo), float(spec.hi)],
            "scale": spec.scale,
            "fixed": bool(spec.fixed),
            "drives": list(spec.targets_names),
        }
        if ident is not None and p in ident.names:
            params[p]["at_bound"] = p in ident.at_bound
            params[p]["determined"] = p in ident.determined
        if unc is not None and p in unc.names:
            params[p].update(cast(ParameterRecord, unc.parameter(p)))
    errors = error_table(problem, before, after)
    ok = status == "ok" and after.ok
    model_best = problem.scenarios[0].model_for(best)[0]
    at_bound = ident.at_bound if ident is not None else ()
    first = None
    if simulated is not None:
        first = dict(zip(objective.conditions[0].sensors, simulated[0], strict=True))
    verdict = judge_fit(problem.scenarios, objective.targets, model_best, after.objective,
                        at_bound, after.ok, floor, first, rival_reasons)  # fmt: skip
    for reason in verdict.reasons:
        warnings.warn(reason, FitWarning, stacklevel=2)
    freqs = modal_analysis(model_best).frequencies_hz
    summary: FitRecord = {
        "status": status if status != "ok" or after.ok else "failed",
        "message": message if after.ok else after.message,
        "success": bool(result.success) if result is not None else False,
        "objective_before": before.objective,
        "objective_after": after.objective,
        "metric": objective.targets.metric,
        "error": objective.targets.error,
        "units": problem.unit,
        "parameters": params,
        "errors": errors.to_dict(orient="records"),
        "optimizer": opt.settings(),
        "seed": seed,
        "nfev": int(evals.count),
        "nfev_total": int(evals.count) + sum(stand_ins.values()),
        "nfev_stand_ins": stand_ins,
        "nit": int(result.nit) if result is not None else 0,
        "evaluations_this_run": int(evals.n_evaluated),
        "wall_time_s": round(time.monotonic() - t0, 3),
        "started_utc": started.isoformat(timespec="seconds"),
        "finished_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "tbmcal_version": __version__,
        "config": problem.config.file,
        "config_sha256": problem.config.sha256,
        "measurement": [
            {
                "file": sc.measurement.record.source,
                "sha256": sc.measurement.sha256,
                "sample_rate_hz": sc.measurement.fs,
                "segment_s": [sc.measurement.segment_start_s, sc.measurement.segment_end_s],
            }
            for sc in problem.scenarios
            if sc.measurement is not None
        ],
        "model": {
            "template": problem.scenarios[0].model.template,
            "dofs": problem.scenarios[0].model.n_dofs,
            "dt": problem.scenarios[0].model.dt,
            "integrator": problem.objective.conditions[0].solver.integrator_info(),
        },
        "identifiability": _ident_record(ident, objective, best),
        "uncertainty": unc.to_dict() if unc is not None else None,
        "phases": _phases(space, result),
        "verdict": verdict.to_dict(),
        "natural_frequencies_hz": [round(float(f), 6) for f in freqs[:30]],
        "ok": ok,
    }
    return summary, errors


def _ident_record(ident: Identifiability | None, objective: Any,
                  best: dict[str, float]) -> dict[str, Any] | None:  # fmt: skip
    """fit.json's identifiability; with published modes, the model mode each is paired with."""
    if ident is None:
        return None
    out = ident.to_dict()
    table = getattr(objective, "paired_table", None)
    if table is not None and objective.targets.published_modes:
        out["published_modes"] = table(best)
    return out


def _best_signals(objective: Any, best: dict[str, float]) -> list[np.ndarray] | None:
    """Each condition's compared simulated signals at the best point (None where a condition
    cannot simulate them, like published values, or a simulation fails)."""
    out = []
    for c in objective.conditions:
        try:
            y = Objective.signals(c, [best])[0]
        except (AttributeError, TypeError, ValueError):
            return None
        if isinstance(y, str):
            return None
        out.append(y)
    return out


def _phases(space: ParameterSpace, result: Any) -> list[dict[str, Any]]:
    """Each stage of the search: phase, objective (the one it minimised), evaluations (running
    total of the target's, or of its own for a smooth stage) and, where known, parameters."""
    out = []
    for p in (result.info.get("phases") or []) if result is not None else []:
        row = {"phase": p["phase"], "objective": p.get("objective", "target"),
               "fun": float(p["fun"]), "evaluations": int(p["nfev"])}  # fmt: skip
        if "x" in p:
            row["parameters"] = {k: float(v) for k, v in space.values(np.array(p["x"])).items()}
        if "candidates" in p:
            row["candidates"] = [
                {"fun": float(c["fun"]),
                 "parameters": {k: float(v) for k, v in space.values(np.array(c["x"])).items()}}
                for c in p["candidates"]
            ]  # fmt: skip
        out.append(row)
    return out
