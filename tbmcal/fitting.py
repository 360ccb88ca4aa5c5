"""``tbmcal fit``: from a config to calibrated.yaml, errors.csv/.md, history.csv and fit.json.

The run directory is always consistent: every file is written atomically, history.csv grows by
whole batches, and ``resume=True`` replays the (deterministic, seeded) optimizer through the
evaluation cache loaded from history.csv (and history_residuals.bin), so no finished evaluation
is repeated and the result is that of an uninterrupted run (optuna replays its seeded study).
Resuming refuses another config, other data or another seed than the run's; on a finished fit
it does nothing (``FitOutput.note`` says so). One live fit per run directory: ``.lock`` (see
tbmcal._lock). An interruption (Ctrl-C, SIGTERM on the command line) writes fit.json with
``status: interrupted`` and the best point so far, then raises :class:`FitInterrupted`.
"""

from __future__ import annotations

import copy
import io
import json
import math
import os
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import __version__
from ._io import atomic_write_text
from ._lock import RunLock
from ._progress import Progress
from ._validate import as_int, check_keys, suggestion
from .calibration.evaluations import Evaluations
from .calibration.identifiability import Identifiability, analyse, jacobian
from .calibration.objective import (
    MODEL_METRICS,
    PENALTY,
    Condition,
    Objective,
    Targets,
    parse_targets,
)
from .calibration.optimizers import get_optimizer, optimizer_spec
from .calibration.optimizers.least_squares import LeastSquares
from .calibration.optimizers.optuna_search import OptunaSearch, drop_study
from .calibration.optimizers.staged import Staged
from .calibration.space import ParameterSpace
from .calibration.uncertainty import Uncertainty
from .config import Config, Scenario, build_scenario, conditions_of, dump_yaml, load_config
from .exceptions import ConfigError, DataError, FitWarning, TbmcalError, TbmcalWarning
from .model import modal_analysis
from .model_metrics import judge_fit

CALIBRATE_KEYS = ("parameters", "optimizer", "seed", "uncertainty")
UNCERTAINTY_METHODS = ("auto", "laplace", "mcmc")
UNCERTAINTY_KEYS = ("method", "n_walkers", "n_steps")
#: auto runs mcmc only when its estimated cost (mean evaluation time × walkers × steps) is below
#: auto samples with mcmc when walkers × steps × (model time steps × DOFs per evaluation) is at
#: most this: about 10 s at the 1.8e7–3.3e7 DOF-steps/s measured on the chain and shake-table
#: configs (a count, not a clock, so the choice is the same on every machine and every resume)
MCMC_BUDGET_WORK = 2e8
G0 = 9.80665


class FitInterrupted(TbmcalError):
    """The fit was interrupted; what was finished is on disk and ``resume`` continues it."""


@dataclass(frozen=True)
class FitOutput:
    """What a fit produced (the same as fit.json, as Python objects)."""

    run_dir: Path
    summary: dict[str, Any]
    errors: pd.DataFrame
    #: set when nothing was done (``resume`` on a finished fit): what the user is told
    note: str = ""

    @property
    def parameters(self) -> dict[str, float]:
        return {k: v["value"] for k, v in self.summary["parameters"].items()}


# -- building the problem ----------------------------------------------------------------------
def _units_factor(cfg: Config) -> tuple[str, float]:
    """The acceleration unit the user reads (measurement.units, or targets.units) and its SI
    factor."""
    m = cfg.data.get("measurement")
    m = m[0] if isinstance(m, list) and m else m
    unit = (m or {}).get("units") if isinstance(m, Mapping) else None
    unit = unit or (cfg.data.get("targets") or {}).get("units") or "m/s2"
    if unit not in ("g", "m/s2"):
        raise ConfigError(
            f"unknown unit '{unit}'; valid: g, m/s2", key="targets.units", file=cfg.file
        )
    return unit, (G0 if unit == "g" else 1.0)


def _condition(sc: Scenario, targets: Targets, label: str) -> Condition:
    sensor_cfg = {s["name"]: s for s in sc.config.data.get("sensors") or []}
    m = sc.measurement
    if m is None:
        if not targets.published:
            raise ConfigError(
                "nothing to compare: give a measurement (with sensor channels) "
                "or published values in targets.rms",
                key="targets",
            )
        names = [s.name for s in sc.sensors if s.name in targets.published]
        dt = sc.model.dt
        start, dur = targets.segment
        i0 = int(round(start / dt))
        i1 = sc.t.size if dur is None else min(sc.t.size, i0 + int(round(dur / dt)) + 1)
        if i1 - i0 < 2:
            raise ConfigError(
                f"targets.segment {start:g} s (+{dur}) leaves no samples of the "
                f"{sc.t[-1]:.6g} s simulation",
                key="targets.segment",
            )
        meas = np.array([[targets.published[n]] for n in names])
        return Condition(
            label,
            sc.solver(),
            sc.model_for,
            names,
            lambda y: y[:, i0:i1],
            1.0 / dt,
            None,
            meas,
            sc.t[i0:i1],
        )
    names, measured = sc.measured_sensors()
    if not names:
        raise ConfigError("no sensor has a 'channel' to compare with the log", key="sensors")
    fs = m.fs
    sim_sl, seg_sl = m.simulation, m.segment
    n_sim = sim_sl.stop - sim_sl.start
    seg = slice(seg_sl.start - sim_sl.start, seg_sl.stop - sim_sl.start)
    measured = m.bandpass(measured, fs)[:, seg]
    from .calibration.comparison import Comparison

    solver = sc.solver()
    # resampling to the log's rate, the window, the filter and the segment: built once, applied
    # per evaluation (DataError, key model.dt, when the simulation is shorter than the window)
    comparison = Comparison(solver.t.size, 1.0 / sc.model.dt, fs, n_sim, seg, m.spec.filter)

    _ = sensor_cfg
    return Condition(
        label,
        solver,
        sc.model_for,
        names,
        comparison.apply,
        fs,
        measured,
        targets.features(measured, fs),
        m.time[seg_sl],
    )


@dataclass
class Problem:
    """Everything a fit needs, built (and validated) from a config."""

    config: Config
    scenarios: list[Scenario]
    objective: Objective
    space: ParameterSpace
    unit: str
    unit_factor: float


def build_problem(cfg: Config) -> Problem:
    """Build the scenarios, objective and parameter space; every error names file and key."""
    try:
        check_keys(cfg.data.get("calibrate") or {}, "calibrate", CALIBRATE_KEYS)
        params = (cfg.data.get("calibrate") or {}).get("parameters")
        if not params:
            raise ConfigError(
                "nothing to calibrate: add calibrate.parameters", key="calibrate.parameters"
            )
        unit, factor = _units_factor(cfg)
    except (ConfigError, DataError) as exc:
        raise exc.located(file=cfg.file) from None
    scenarios = [build_scenario(c) for c in conditions_of(cfg)]
    try:
        sensors = [s.name for s in scenarios[0].sensors]
        targets = parse_targets(_targets_spec(cfg, factor), sensors, acc_factor=factor)
        names = scenarios[0].value_names()
        if scenarios[0].model.template:
            _check_template_names(scenarios[0], params)
        space = ParameterSpace.from_config(params, known_names=names)
        uncertainty_spec(cfg.data.get("calibrate") or {}, dim=space.dim)
        labels = [f"run{i + 1}" for i in range(len(scenarios))]
        conds = [_condition(sc, targets, lab) for sc, lab in zip(scenarios, labels, strict=True)]
        objective = _objective(scenarios, conds, targets)
    except (ConfigError, DataError) as exc:
        raise exc.located(file=cfg.file) from None
    return Problem(cfg, scenarios, objective, space, unit, factor)


def _targets_spec(cfg: Config, factor: float) -> Mapping[str, Any] | None:
    """``targets`` with ``file:`` (published values, YAML or CSV, in the file's own units or
    else the config's) read into ``rms:`` in the config's units."""
    spec = cfg.data.get("targets")
    if not isinstance(spec, Mapping) or spec.get("file") is None:
        return spec
    from .data import read_published
    from .data.units import si_factor

    if spec.get("rms") is not None:
        raise ConfigError("give the published values once: targets.rms or targets.file",
                          key="targets.file")  # fmt: skip
    pub = read_published(cfg.resolve(spec["file"], "targets.file"), metric="rms")
    f = si_factor(pub.units) / factor if pub.units else 1.0
    out = {k: v for k, v in spec.items() if k != "file"}
    out["rms"] = {name: v * f for name, v in pub.values.items()}
    return out


def preflight(cfg: Config) -> tuple[Problem, dict[str, Any]]:
    """Everything ``fit`` checks before it starts, without touching the run directory: the
    problem (every section, with the data) and the optimizer's validated spec."""
    problem = build_problem(cfg)
    try:
        opt_spec = optimizer_spec(cfg.data.get("calibrate") or {})
        get_optimizer(opt_spec)
        _seed_of(cfg.data.get("calibrate") or {}, opt_spec)
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    return problem, opt_spec


def _seed_of(cal: Mapping[str, Any], opt_spec: Mapping[str, Any]) -> int | None:
    """The config's seed: calibrate.seed, else calibrate.optimizer.seed (the same if both)."""
    a, b = cal.get("seed"), opt_spec.get("seed")
    if a is not None and b is not None and a != b:
        raise ConfigError(f"calibrate.seed {a} and calibrate.optimizer.seed {b} disagree; give "
                          "one", key="calibrate.optimizer.seed")  # fmt: skip
    return a if a is not None else b


def uncertainty_spec(cal: Mapping[str, Any], dim: int | None = None) -> dict[str, Any]:
    """``calibrate.uncertainty`` validated: {method, n_walkers (None: the sampler's default),
    n_steps}; ConfigError naming the key (and the nearest valid name) otherwise. dim: the
    number of free parameters (n_walkers must be even and ≥ 2·dim)."""
    key = "calibrate.uncertainty"
    raw = cal.get("uncertainty")
    raw = {} if raw is None else raw
    if isinstance(raw, str):
        raw = {"method": raw}
    check_keys(raw, key, UNCERTAINTY_KEYS)
    method = raw.get("method", "auto")
    if method not in UNCERTAINTY_METHODS:
        raise ConfigError(
            f"unknown method {method!r}; {suggestion(str(method), UNCERTAINTY_METHODS)}",
            key=f"{key}.method",
        )
    if method == "mcmc" and not _mcmc_available():
        raise ConfigError("method mcmc is not available", key=f"{key}.method")
    walkers = raw.get("n_walkers")
    out = {
        "method": method,
        "n_walkers": None if walkers is None else as_int(walkers, f"{key}.n_walkers", minimum=2),
        "n_steps": as_int(raw.get("n_steps", 1000), f"{key}.n_steps", minimum=1),
    }
    k = out["n_walkers"]
    if k is not None and (k % 2 or (dim is not None and k < 2 * dim)):
        need = f"an even number ≥ 2 × {dim} free parameters" if dim else "an even number"
        raise ConfigError(f"n_walkers must be {need}, found {k}", key=f"{key}.n_walkers")
    return out


def _objective(scenarios: list[Scenario], conds: list[Condition], targets: Targets) -> Any:
    from . import model_metrics

    if targets.metric == "frf":
        return model_metrics.frf_objective(scenarios, conds, targets)
    if targets.metric == "modal":
        return model_metrics.modal_objective(scenarios, conds, targets)
    return Objective(conds, targets)


def _staged(problem: Problem, opt: Any) -> Any:
    """``auto`` on a waveform/PSD target: the staged strategy on the logs' FRF or modes; on an
    frf/modal target (no simulation per evaluation): a dense screen."""
    from .calibration.optimizers import GlobalRefine
    from .calibration.optimizers.staged import Staged, dense
    from .model_metrics import smooth_objectives

    if not isinstance(opt, GlobalRefine) or opt.smooth != "auto":
        return opt
    obj = problem.objective
    if obj.targets.metric in MODEL_METRICS and opt.n_screen is None:
        return dense(opt, problem.space.dim, max(opt.max_evals, opt.smooth_evals))
    try:
        smooth = smooth_objectives(problem.scenarios, obj.conditions, obj.targets)
    except (ConfigError, DataError):
        smooth = []
    if not smooth:
        return opt
    stand_ins = {
        s.targets.metric: Evaluations(problem.space, s.batch_fn, residuals=True, penalty=PENALTY)
        for s in smooth
    }
    return Staged(opt, stand_ins)


def _check_template_names(sc: Scenario, params: Mapping[str, Any]) -> None:
    from .model import templates

    allowed = set(templates.defaults(sc.model.template)) | {
        "load_scale",
        "modal_zeta",
        "rayleigh.alpha",
        "rayleigh.beta",
    }
    for name, spec in params.items():
        for target in (spec or {}).get("drives", [name]) if isinstance(spec, Mapping) else [name]:
            if target not in allowed:
                raise ConfigError(
                    f"'{target}' is not a parameter of template '{sc.model.template}' (a "
                    f"calibrated.yaml must be able to hold it); {suggestion(target, allowed)}",
                    key=f"calibrate.parameters.{name}",
                )


# -- progress ----------------------------------------------------------------------------------
# -- the fit ---------------------------------------------------------------------------------------
def fit(
    config: str | Path | Config,
    *,
    out: str | Path | None = None,
    optimizer: str | None = None,
    max_evals: int | None = None,
    seed: int | None = None,
    resume: bool = False,
    storage: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
) -> FitOutput:
    """Calibrate the config's ``calibrate.parameters`` and write the run directory.

    optimizer/max_evals/seed/storage override ``calibrate.optimizer``; workers sets the number
    of threads of the batch kernels (default: all cores); progress: None = on a terminal only.
    """
    if not workers:
        return _fit(config, out, optimizer, max_evals, seed, resume, storage, progress)
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(workers), numba.config.NUMBA_NUM_THREADS)))
    try:
        return _fit(config, out, optimizer, max_evals, seed, resume, storage, progress)
    finally:
        numba.set_num_threads(before)  # the caller's setting, for later fits in this process


def _fit(config, out, optimizer, max_evals, seed, resume, storage, progress) -> FitOutput:
    started = datetime.now(UTC)
    t0 = time.monotonic()
    cfg = config if isinstance(config, Config) else load_config(config)
    problem, opt_spec = preflight(cfg)
    run_dir = cfg.run_dir(str(out) if out else None)
    config_seed = _seed_of(cfg.data.get("calibrate") or {}, opt_spec)
    if optimizer:
        opt_spec = {"name": optimizer}
    if max_evals is not None:
        opt_spec[
            "n_trials"
            if opt_spec.get("name") == "optuna" and "n_trials" in opt_spec
            else "max_evals"
        ] = int(max_evals)
    if opt_spec.get("name") == "optuna":
        opt_spec["storage"] = (
            storage or opt_spec.get("storage") or (f"sqlite:///{(run_dir / 'study.db').resolve()}")
        )
    try:
        opt = get_optimizer(opt_spec)
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    run_dir.mkdir(parents=True, exist_ok=True)  # after every check of the input: nothing left

    opt = _staged(problem, opt)
    lock = RunLock(run_dir, "tbmcal fit").acquire()  # RunLocked when a live run holds it
    try:
        old = _check_resume(run_dir, cfg, problem, seed) if resume else None
        if resume and old is None:  # (a history.csv without fit.json is not a run to continue)
            warnings.warn(
                f"--resume: no earlier run in {run_dir} (no fit.json): starting a fresh fit",
                TbmcalWarning,
                stacklevel=3,
            )
            resume = False
        if old is not None and old.get("status") in ("ok", "failed") and old.get("finished_utc"):
            return _finished_output(run_dir, old)
        if seed is None and resume:  # a resumed run keeps its seed (another --seed is refused)
            seed = _recorded_seed(run_dir)
        if seed is None:
            seed = config_seed
        if seed is None:  # an unseeded fit draws one and records it: it can be rerun, and resumed
            seed = int(np.random.SeedSequence().entropy % 2**31)
        if not resume:  # the earlier run's files go first, fit.json before history.csv: a kill
            # in between never leaves one run's fit.json with another run's history
            for name in ("fit.json", "history.csv", "history_residuals.bin"):
                (run_dir / name).unlink(missing_ok=True)
            if isinstance(opt, OptunaSearch):
                _fresh_study(opt, run_dir)
        meas_sha = [sc.measurement.sha256 for sc in problem.scenarios if sc.measurement is not None]
        state = {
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
        atomic_write_text(run_dir / "fit.json", json.dumps(state, indent=2))

        space, objective = problem.space, problem.objective
        total = opt.max_evals
        bar = Progress("fit", total, "evaluations", progress)
        evals: Evaluations | None = None

        def batch_fn(values: list[dict[str, float]]):
            res = objective.batch_fn(values)
            if evals is not None:
                best = min(evals.best_objective, float(np.min(res[0])))
                bar.update(
                    evals.count + len(values), f"best {best:.6g}", evals.n_evaluated + len(values)
                )
            return res

        # least squares asks for residual vectors of points evaluated earlier (the staged
        # strategy: its candidates), and a resume must not simulate them again
        evals = Evaluations(
            space,
            batch_fn,
            path=run_dir / "history.csv",
            resume=resume,
            residuals=True,
            penalty=PENALTY,
            store_residuals=isinstance(opt, (LeastSquares, Staged)),
        )
        status, message = "ok", ""
        result = None
        try:
            result = opt.minimize(
                evals, x0=space.x0(), seed=seed, checkpoint=run_dir / "optimizer_state.json"
            )
        except KeyboardInterrupt:
            status, message = "interrupted", "interrupted; rerun with --resume to continue"
        finally:
            bar.close()
        if result is not None:
            x_best = np.asarray(result.x)
            message = result.message
        elif evals.best_x is not None:
            x_best = np.asarray(evals.best_x)
        else:
            x_best = space.x0()
        summary, errors = _summarise(
            problem, x_best, result, evals, status, message, opt, started, t0, seed, run_dir
        )
        _write_outputs(problem, run_dir, summary, errors, x_best)
    finally:
        lock.release()
    if status == "interrupted":
        raise FitInterrupted(
            f"fit interrupted after {evals.count} evaluations; what is done "
            f"is in {run_dir}; rerun with --resume to continue"
        )
    return FitOutput(run_dir, summary, errors)


def _finished_output(run_dir: Path, old: dict[str, Any]) -> FitOutput:
    """``resume`` on a finished fit: its output as on disk, nothing written."""
    try:
        errors = pd.read_csv(run_dir / "errors.csv")
    except (OSError, ValueError):
        errors = pd.DataFrame(old.get("errors") or [])
    note = (
        f"nothing to resume: the fit in {run_dir} finished (status {old['status']}, "
        f"{old.get('nfev', '?')} evaluations, {old['finished_utc']}); its files are unchanged. "
        "Run without --resume to fit again."
    )
    return FitOutput(run_dir, old, errors, note=note)


def _fresh_study(opt: OptunaSearch, run_dir: Path) -> None:
    """A fresh (not resumed) optuna fit starts a new study: the run directory's study.db is
    removed, a study of the same name in another storage is replaced (with a warning)."""
    own = f"sqlite:///{(run_dir / 'study.db').resolve()}"
    if opt.storage == own:
        for suffix in ("", "-journal", "-wal", "-shm"):
            (run_dir / f"study.db{suffix}").unlink(missing_ok=True)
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
    state_file = run_dir / "fit.json"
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
        seed = json.loads((run_dir / "fit.json").read_text()).get("seed")
    except (OSError, ValueError):
        return None
    return int(seed) if isinstance(seed, int) else None


def _summarise(
    problem: Problem,
    x_best: np.ndarray,
    result: Any,
    evals: Evaluations,
    status: str,
    message: str,
    opt: Any,
    started: datetime,
    t0: float,
    seed: Any,
    run_dir: Path | None = None,
) -> tuple[dict, pd.DataFrame]:
    space, objective = problem.space, problem.objective
    before, after = objective.evaluate([{}, space.targets(x_best)])

    def residuals_batch(X: np.ndarray) -> np.ndarray:
        return np.stack([e.residuals for e in objective.evaluate([space.targets(x) for x in X])])

    ident: Identifiability | None = None
    unc: Uncertainty | None = None
    if after.ok and space.dim:
        J = jacobian(residuals_batch, x_best)
        ident = analyse(space.free_names, x_best, J, after.residuals)
        unc = _uncertainty(problem, x_best, J, after.residuals, ident, residuals_batch, seed,
                           run_dir if status == "ok" else None)  # fmt: skip
    values = space.values(x_best)
    params = {}
    for p in space.names:
        spec = space[p]
        params[p] = {
            "value": float(values[p]),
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
            params[p].update(unc.parameter(p))
    errors = _error_table(problem, before, after)
    ok = status == "ok" and after.ok
    residuals = None
    if objective.targets.metric == "waveform" and after.ok:
        best = space.targets(x_best)
        residuals = [c.measured - Objective.signals(c, [best])[0] for c in objective.conditions]
    model_best = problem.scenarios[0].model_for(space.targets(x_best))[0]
    at_bound = ident.at_bound if ident is not None else ()
    verdict = judge_fit(problem.scenarios, objective.targets, model_best, after.objective,
                        at_bound, after.ok, residuals)  # fmt: skip
    for reason in verdict.reasons:
        warnings.warn(reason, FitWarning, stacklevel=2)
    model_after, _ = problem.scenarios[0].model_for(space.targets(x_best))
    freqs = modal_analysis(model_after).frequencies_hz
    summary = {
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
        },
        "identifiability": ident.to_dict() if ident is not None else None,
        "uncertainty": unc.to_dict() if unc is not None else None,
        "phases": _phases(space, result),
        "verdict": verdict.to_dict(),
        "natural_frequencies_hz": [round(float(f), 6) for f in freqs[:30]],
        "ok": ok,
    }
    return summary, errors


def _uncertainty(
    problem: Problem,
    x: np.ndarray,
    J: np.ndarray,
    r: np.ndarray,
    ident: Identifiability,
    residuals_batch: Callable[[np.ndarray], np.ndarray],
    seed: Any,
    run_dir: Path | None,
) -> Uncertainty:
    """The parameters' intervals by ``calibrate.uncertainty.method`` (auto: laplace, and mcmc
    when the posterior may be far from Gaussian and sampling fits MCMC_BUDGET_WORK). run_dir None
    (an interrupted fit): laplace only."""
    from .calibration import uncertainty as uq

    space, obj = problem.space, problem.objective
    spec = uncertainty_spec(problem.config.data.get("calibrate") or {})
    blocks = None
    if obj.targets.metric == "waveform":  # one block of samples per sensor and condition
        blocks = [c.measured.shape[1] for c in obj.conditions for _ in c.sensors]
    base = uq.laplace(space.free_names, x, J, r, space.from_unit, blocks=blocks,
                      undetermined=ident.undetermined)  # fmt: skip
    warns = list(base.warnings)
    fs = [c.fs for c in obj.conditions if c.fs]
    model = problem.scenarios[0].model
    free = [space[n] for n in space.free_names]
    lo_b, hi_b = np.array([p.lo for p in free]), np.array([p.hi for p in free])
    bias = np.zeros(space.dim)
    if fs and obj.targets.metric not in MODEL_METRICS:
        bias = _step_bias(problem, x, J, r)
        base = uq.widen(base, bias, lo_b, hi_b)
        pct = {n: round(100 * float(b), 6) for n, b in zip(space.free_names, bias, strict=True)}
        base = base.replace(extra={"discretisation": {"dt": model.dt, "bias_pct": pct}})
        if np.max(np.abs(bias)) > uq.DISCRETISATION_LIMIT:
            worst = max(pct, key=lambda n: abs(pct[n]))
            warns.append(
                f"the step model.dt = {model.dt:g} s biases the estimates (up to "
                f"{pct[worst]:+.2g} % on {worst}, from a rerun at dt/2); the intervals include "
                "it, a smaller model.dt removes it"
            )
    n_walkers = spec["n_walkers"] or max(2 * space.dim + 2, 16)  # mcmc.default_walkers
    # work of one evaluation: time steps × DOFs; the model metrics: residuals × DOFs
    size = r.size if obj.targets.metric in MODEL_METRICS else None
    per_eval = sum((size or c.solver.t.size) * c.solver.model.n_dofs for c in obj.conditions)
    cost = n_walkers * spec["n_steps"] * per_eval / MCMC_BUDGET_WORK  # in budgets
    method, reason = spec["method"], "configured"
    if run_dir is None and method != "laplace":
        method, reason = "laplace", "the fit did not finish: laplace only"
    if method == "auto":
        why = uq.needs_sampling(base, x, ident.correlation)
        if not why:
            method = "laplace"
            reason = "auto: near-Gaussian (nothing near a bound, no strong correlation)"
        elif cost > 1.0:
            method = "laplace"
            reason = f"auto: {'; '.join(why)}; mcmc would cost {cost:.2g} × the budget "
            reason += f"({MCMC_BUDGET_WORK:.0e} DOF-steps, about 10 s)"
        elif not _mcmc_available():
            method = "laplace"
            reason = f"auto: {'; '.join(why)}, but mcmc is not available"
        else:
            method, reason = "mcmc", f"auto: {'; '.join(why)} (mcmc {cost:.2g} × the budget)"
    if method == "laplace":
        return base.replace(reason=reason, warnings=tuple(warns))
    if not _mcmc_available():
        raise ConfigError("method mcmc is not available", key="calibrate.uncertainty.method",
                          file=problem.config.file)  # fmt: skip
    from .calibration import mcmc

    m, s2 = base.n_residuals, base.noise_std**2
    beta = base.n_effective / m / max(s2, 1e-300)

    def log_prob_batch(X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        out = np.full(X.shape[0], -np.inf)
        inside = np.all((X >= 0.0) & (X <= 1.0), axis=1)
        if inside.any():
            R = residuals_batch(X[inside])
            out[inside] = -0.5 * beta * np.sum(R**2, axis=1)
        return out

    state = run_dir / "mcmc_state.npz" if run_dir is not None else None
    cov = uq.unit_covariance(base, ident.correlation)  # the walkers start from the Laplace fit
    kw = {"n_walkers": spec["n_walkers"], "n_steps": spec["n_steps"], "init_scale": cov,
          "seed": seed if isinstance(seed, int) else None}  # fmt: skip
    try:
        post = mcmc.sample(log_prob_batch, np.asarray(x, dtype=float), checkpoint=state, **kw)
    except ValueError:
        if state is None or not state.exists():
            raise
        state.unlink()  # another run's chain (other optimum or settings): sample afresh
        post = mcmc.sample(log_prob_batch, np.asarray(x, dtype=float), checkpoint=state, **kw)
    u = uq.from_samples(space.free_names, x, post.samples, space.from_unit, base)
    u = uq.widen(u, bias, lo_b, hi_b)
    rhat = np.nan_to_num(np.asarray(post.rhat, dtype=float), nan=np.inf)
    if rhat.size and rhat.max() > 1.1:
        warns.append(f"mcmc has not converged (max R-hat {rhat.max():.3g} > 1.1): raise "
                     "calibrate.uncertainty.n_steps")  # fmt: skip
    extra = {**base.extra, "mcmc": post.to_dict()}
    return u.replace(reason=reason, warnings=tuple(warns), extra=extra)


def _step_bias(problem: Problem, x: np.ndarray, J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Relative bias (n,) the step model.dt puts on each free parameter's estimate: the residuals
    rerun at dt/2 give the discretisation error of the signals (Richardson, second order:
    e(dt) ≈ 4/3 (r(dt) − r(dt/2))), mapped to the parameters by the Jacobian's pseudo-inverse.
    From the Newmark period error of the highest mode below Nyquist when the rerun fails."""
    from .calibration import uncertainty as uq

    space, obj = problem.space, problem.objective
    dt = problem.scenarios[0].model.dt
    try:
        data = copy.deepcopy(dict(problem.config.data))
        data["model"]["dt"] = dt / 2
        fine = build_problem(replace(problem.config, data=data))
        ev = fine.objective.evaluate([space.targets(x)])[0]
        if not ev.ok or ev.residuals.shape != r.shape:
            raise ValueError(ev.message or "another residual size")
    except (TbmcalError, ValueError, KeyError, TypeError):
        model = problem.scenarios[0].model_for(space.targets(x))[0]
        fs = min(c.fs for c in obj.conditions)
        rel = uq.discretisation_bias(dt, modal_analysis(model).frequencies_hz, 0.5 * fs)
        return np.full(space.dim, rel)
    shift = np.linalg.pinv(J) @ (4.0 / 3.0 * (r - ev.residuals))
    v0 = space.from_unit(x)
    v1 = space.from_unit(np.clip(x + shift, 0.0, 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(v0 != 0, v1 / v0 - 1.0, 0.0)
    return np.nan_to_num(rel)


def _mcmc_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("tbmcal.calibration.mcmc") is not None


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


def _error_table(problem: Problem, before: Any, after: Any) -> pd.DataFrame:
    obj = problem.objective
    metric = obj.targets.metric
    scale = problem.unit_factor if metric in ("rms", "waveform", "psd_bands", "rainflow") else 1
    rows = []
    for i, label in enumerate(obj.labels):
        sensor, _, feature = label.partition("[")
        row = {"sensor": sensor}
        if feature:
            row["band" if metric == "psd_bands" else "feature"] = feature.rstrip("]")
        meas = obj.measured[i] / scale
        sb = before.simulated[i] / scale
        sa = after.simulated[i] / scale
        row.update(
            {
                "measured": meas,
                "simulated_before": sb,
                "simulated_after": sa,
                "error_before_pct": 100 * before.errors[i],
                "error_after_pct": 100 * after.errors[i],
                "units": problem.unit,
            }
        )
        if after.mac is not None:  # metric modal: the paired shapes' agreement
            row["mac_before"] = float(before.mac[i]) if before.mac is not None else np.nan
            row["mac_after"] = float(after.mac[i])
            row["units"] = "Hz"
        rows.append(row)
    return pd.DataFrame(rows)


def signals_frame(problem: Problem, x_best: np.ndarray) -> pd.DataFrame:
    """The compared signals (SI) before and after: time_s, then per sensor ``<sensor>.measured``
    (absent for published values), ``<sensor>.before`` and ``<sensor>.after``; with several
    conditions, one block of rows per condition with a ``condition`` column."""
    obj, space = problem.objective, problem.space
    frames = []
    for c in obj.conditions:
        if not c.solver.loads:  # metric modal without an excitation: nothing to simulate
            continue
        before, after = Objective.signals(c, [{}, space.targets(x_best)])
        cols: dict[str, Any] = {"condition": c.label, "time_s": c.time}
        for i, name in enumerate(c.sensors):
            if c.measured is not None:
                cols[f"{name}.measured"] = c.measured[i]
            for tag, sig in (("before", before), ("after", after)):
                cols[f"{name}.{tag}"] = sig[i] if not isinstance(sig, str) else np.nan
        frames.append(pd.DataFrame(cols))
    if not frames:
        return pd.DataFrame({"time_s": []})
    df = pd.concat(frames, ignore_index=True)
    return df if len(obj.conditions) > 1 else df.drop(columns="condition")


def _markdown(df: pd.DataFrame, title: str, parameters: Mapping[str, Any] | None = None) -> str:
    cols = list(df.columns)
    lines = [
        f"# {title}",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "|".join("---" for _ in cols) + "|",
    ]
    for _, r in df.iterrows():
        cells = []
        for c in cols:
            v = r[c]
            if isinstance(v, float):
                cells.append(f"{v:.2f}" if c.endswith("_pct") else f"{v:.6g}")
            else:
                cells.append(str(v))
        lines.append("| " + " | ".join(cells) + " |")
    if parameters:
        lines += _parameter_lines(parameters)
    return "\n".join(lines) + "\n"


def _parameter_lines(parameters: Mapping[str, Any]) -> list[str]:
    """errors.md's parameter table: value, 95 % interval, std and flags (SI)."""
    lines = ["", "## Parameters", "", "| parameter | value | 95 % interval | std | note |",
             "|---|---|---|---|---|"]  # fmt: skip
    for name, p in parameters.items():
        iv = p.get("interval_95")
        interval = f"[{iv[0]:.6g}, {iv[1]:.6g}]" if iv and None not in iv else "–"
        std = f"{p['std']:.3g}" if p.get("std") is not None else "–"
        note = []
        if p.get("fixed"):
            note.append("fixed")
        if p.get("one_sided"):
            note.append(f"one-sided (reaches the {p['one_sided']} bound)")
        if p.get("undetermined"):
            note.append("not determined: interval = bounds")
        lines.append(f"| {name} | {p['value']:.6g} | {interval} | {std} | {', '.join(note)} |")
    return lines


def calibrated_config(
    problem: Problem, values: Mapping[str, float], run_dir: Path, calibration: Mapping[str, Any]
) -> dict:
    """The config with the calibrated values in place (and file paths valid from run_dir)."""
    cfg = problem.config
    data = copy.deepcopy(dict(cfg.data))
    model = data["model"]
    targets = problem.space.targets(problem.space.to_unit(values))
    load_scale = targets.pop("load_scale", None)
    for name, value in targets.items():
        _set_value(model, name, float(value))
    if load_scale is not None:
        for e in data.get("excitation") or []:
            if "base" in e:
                continue
            key = "load_scale" if "generator" in e else "scale"
            e[key] = float(e.get(key, 1.0)) * float(load_scale)
    _rebase_paths(data, cfg, run_dir)
    data["calibration"] = dict(calibration)
    return data


def _set_value(model: dict, name: str, value: float) -> None:
    if name in ("modal_zeta", "rayleigh.alpha", "rayleigh.beta"):
        damping = model.setdefault("damping", {}) or {}
        model["damping"] = damping
        if name == "modal_zeta":
            damping["modal_zeta"] = value
        else:
            damping.setdefault("rayleigh", {})[name.split(".")[1]] = value
        return
    if model.get("template"):
        model.setdefault("parameters", {})[name] = value
        return
    head, _, rest = name.partition(".")
    for s in model.get("springs") or []:
        if s["name"] == head and rest in ("", "k", "c", "backlash"):
            s[rest or "k"] = value
            return
    for b in model.get("bodies") or []:
        if b["name"] == head and rest == "mass":
            b["mass"] = value
            return
        if b["name"] == head and rest.startswith("inertia."):
            b.setdefault("inertia", {})[rest.split(".", 1)[1]] = value
            return
    raise KeyError(name)


def _rebase_paths(data: dict, cfg: Config, run_dir: Path) -> None:
    def rel(value: str, key: str) -> str:
        return os.path.relpath(cfg.resolve(value, key).resolve(), run_dir.resolve())

    for i, e in enumerate(data.get("excitation") or []):
        if "file" in e:
            e["file"] = rel(e["file"], f"excitation[{i}].file")
    ms = data.get("measurement")
    for j, m in enumerate(ms if isinstance(ms, list) else [ms] if ms else []):
        f = m.get("file")
        if isinstance(f, str):
            m["file"] = rel(f, "measurement.file")
        elif isinstance(f, Mapping):
            m["file"] = {k: rel(v, f"measurement.file.{k}") for k, v in f.items()}
        for i, e in enumerate(m.get("excitation") or []):
            if "file" in e:
                e["file"] = rel(e["file"], f"measurement[{j}].excitation[{i}].file")
    data.pop("output", None)


def _write_outputs(
    problem: Problem, run_dir: Path, summary: dict, errors: pd.DataFrame, x_best: np.ndarray
) -> None:
    values = {k: v["value"] for k, v in summary["parameters"].items()}
    calibration = {
        "status": summary["status"],
        "objective_before": summary["objective_before"],
        "objective_after": summary["objective_after"],
        "parameters": values,
        "errors_pct": {
            r["sensor"]
            + (
                f"[{r.get('band') or r.get('feature')}]"
                if r.get("band") or r.get("feature")
                else ""
            ): {"before": r["error_before_pct"], "after": r["error_after_pct"]}
            for r in summary["errors"]
        },
        "optimizer": summary["optimizer"],
        "evaluations": summary["nfev"],
        "wall_time_s": summary["wall_time_s"],
        "tbmcal_version": summary["tbmcal_version"],
        "config_sha256": summary["config_sha256"],
        "measurement_sha256": [m["sha256"] for m in summary["measurement"]],
        "started_utc": summary["started_utc"],
        "finished_utc": summary["finished_utc"],
        "verdict": {k: summary["verdict"][k] for k in ("status", "reasons")},
    }
    params = summary["parameters"]
    if any("interval_95" in v for v in params.values()):
        calibration["interval_95"] = {
            k: v["interval_95"] for k, v in params.items() if "interval_95" in v
        }
        sides = {k: v["one_sided"] for k, v in params.items() if v.get("one_sided")}
        if sides:
            calibration["one_sided"] = sides
        u = summary.get("uncertainty") or {}
        calibration["uncertainty"] = {
            k: u[k] for k in ("method", "reason", "n_effective", "noise_std", "warnings") if k in u
        }
    calibration = json.loads(json.dumps(calibration, default=_plain))
    cal = calibrated_config(problem, values, run_dir, calibration)
    buf = io.StringIO()
    errors.to_csv(buf, index=False, float_format="%.6g")
    atomic_write_text(run_dir / "errors.csv", buf.getvalue())
    atomic_write_text(
        run_dir / "errors.md", _markdown(errors, f"Errors: {problem.config.name}", params)
    )
    atomic_write_text(run_dir / "calibrated.yaml", dump_yaml(cal))
    buf = io.StringIO()
    signals_frame(problem, x_best).to_csv(buf, index=False, float_format="%.7g")
    atomic_write_text(run_dir / "signals.csv", buf.getvalue())
    atomic_write_text(
        run_dir / "fit.json", json.dumps(summary, indent=2, default=_plain, allow_nan=True)
    )


def _plain(o: Any) -> Any:
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, float) and not math.isfinite(o):
        return None
    raise TypeError(type(o).__name__)


ProgressFn = Callable[[int, float], None]
