"""After the search: the best point evaluated once, and everything fit.json says of it.

:func:`evaluate_best` simulates the config's values and the best point together, once per
condition, and keeps what every later step reads: the parameters' values, the model names'
values after ties, the first scenario's model, both evaluations, the compared signals and (a
waveform target) the residuals and the noise floor. :func:`analyse_best` hands them to the
identifiability analysis, the intervals and the global confidence (the Jacobian's points are
the only new simulations), :func:`fit_record` to the verdict and fit.json's record; the
outputs (tbmcal.app.fit_outputs) write the same signals.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .. import __version__
from ..calibration.evaluations import Evaluations
from ..calibration.identifiability import Identifiability, analyse, jacobian
from ..calibration.objective import PENALTY, Condition, Evaluation, Objective
from ..calibration.result import OptimizeResult
from ..calibration.space import ParameterSpace
from ..calibration.uncertainty import Uncertainty
from ..exceptions import FitWarning
from ..model import modal_analysis
from ..rundir_schema import FitRecord, ParameterRecord
from .fit_intervals import global_confidence, intervals
from .fit_outputs import error_table, parameter_units
from .fit_problem import Problem
from .model_metrics import judge_fit, modal_stand_in
from .model_metrics import noise_floor as waveform_floor

if TYPE_CHECKING:
    import pandas as pd

    from ..calibration.verdict import Verdict
    from ..model import Model

#: a condition's compared signals (n_sensors, n) before and after, or failure messages
Pair = tuple[np.ndarray | str, np.ndarray | str]


@dataclass(frozen=True)
class BestPoint:
    """The best point of a fit, evaluated once (values SI, signals in the compared window).

    x: unit cube (dim,); values: calibrated parameter -> value; targets: model name -> value
    after ties; model: the first scenario's model there; before/after: the objective at the
    config's values and at x; pairs: per condition the compared signals (before, after), None
    where the condition cannot simulate them (published values); floor: a waveform target's
    noise floor (None where not known)."""

    x: np.ndarray
    values: dict[str, float]
    targets: dict[str, float]
    model: Model
    before: Evaluation
    after: Evaluation
    pairs: list[Pair | None]
    floor: float | None = None

    @property
    def simulated(self) -> list[np.ndarray] | None:
        """Each condition's compared simulated signals at x (None unless all simulated)."""
        if not self.after.ok or any(p is None or isinstance(p[1], str) for p in self.pairs):
            return None
        return [cast(np.ndarray, cast(Pair, p)[1]) for p in self.pairs]

    def residuals(self, conditions: list[Condition]) -> list[np.ndarray] | None:
        """measured − simulated per condition (n_sensors, n); None where not simulated."""
        sim = self.simulated
        if sim is None or any(c.measured is None for c in conditions):
            return None
        return [cast(np.ndarray, c.measured) - y for c, y in zip(conditions, sim, strict=True)]

    def first_signals(self, conditions: list[Condition]) -> dict[str, np.ndarray] | None:
        """The first condition's simulated signal per sensor name at x (None if unknown)."""
        sim = self.simulated
        return None if sim is None else dict(zip(conditions[0].sensors, sim[0], strict=True))


def _pair(c: Condition, targets: dict[str, float]) -> Pair | None:
    """Condition c's compared signals at the config's values and at ``targets``, one batch."""
    try:
        before, after = Objective.signals(c, [{}, targets])
    except (AttributeError, TypeError, ValueError):
        return None
    return before, after


def evaluate_best(problem: Problem, x: np.ndarray) -> BestPoint:
    """The best point x (unit cube) evaluated once: one simulation of the config's values and
    one of x per condition (a plain objective scores those signals; the others, which compare
    no simulated signal, evaluate themselves)."""
    space, obj = problem.space, problem.objective
    targets = space.targets(x)
    pairs = [_pair(c, targets) for c in obj.conditions]
    if isinstance(obj, Objective) and all(p is not None for p in pairs):
        before, after = obj.score([list(cast(Pair, p)) for p in pairs])
    else:
        before, after = obj.evaluate([{}, targets])
    model = problem.scenarios[0].model_for(targets)[0]
    best = BestPoint(np.asarray(x), space.values(x), targets, model, before, after, pairs)
    residuals = best.residuals(obj.conditions) if obj.targets.kind.has_noise_floor() else None
    if residuals is None:
        return best
    floor = waveform_floor(problem.scenarios, residuals, obj.targets)
    return dataclasses.replace(best, floor=floor)


@dataclass(frozen=True)
class Analysis:
    """What the data say of the best point: identifiability, intervals, rival basins."""

    ident: Identifiability | None = None
    unc: Uncertainty | None = None
    rival_reasons: tuple[str, ...] = ()


def analyse_best(
    problem: Problem,
    best: BestPoint,
    result: OptimizeResult | None,
    opt: Any,
    seed: int,
    run_dir: Path | None,
    *,
    finished: bool,
    fit_evaluations: int,
) -> Analysis:
    """Identifiability (from the Jacobian at the best point), the intervals and their global
    confidence (rival basins, the modal stand-in's estimate); nothing for a failed best point
    or an empty space."""
    space, objective = problem.space, problem.objective
    after = best.after
    if not (after.ok and space.dim):
        return Analysis()

    def residuals_batch(X: np.ndarray) -> np.ndarray:
        return np.stack([e.residuals for e in objective.evaluate([space.targets(x) for x in X])])

    x_best = best.x
    J = jacobian(residuals_batch, x_best)
    ident = analyse(space.free_names, x_best, J, after.residuals,
                    labels=getattr(objective, "residual_labels", None))  # fmt: skip
    notes = getattr(objective, "identifiability_notes", ())
    if notes:
        ident = dataclasses.replace(
            ident, warning="; ".join([ident.warning, *notes] if ident.warning else notes)
        )
    unc = intervals(problem, best, J, ident, residuals_batch, seed, run_dir,
                    finished=finished, fit_evaluations=fit_evaluations)  # fmt: skip
    phases = (result.info.get("phases") or []) if result is not None else []
    unc, reasons = global_confidence(problem, unc, ident, best, phases, residuals_batch,
                                     _modal(problem, opt))  # fmt: skip
    und = [n for n, u in zip(unc.names, unc.undetermined, strict=True) if u]
    ident = dataclasses.replace(  # what the data determine, globally
        ident,
        determined=tuple(n for n in ident.names if n not in und),
        undetermined=tuple(n for n in ident.names if n in und),
    )
    return Analysis(ident, unc, tuple(reasons))


def _modal(problem: Problem, opt: Any) -> Evaluations | None:
    """The identified modes as an objective for the global confidence: the staged strategy's
    own, else (a local or warm search of a waveform or PSD target) built here."""
    modal = opt.stand_ins().get("modal")
    objective = problem.objective
    if modal is None and "modal" in objective.targets.kind.smooth_stand_ins():
        stand_in = modal_stand_in(problem.scenarios, objective.conditions, objective.targets)
        if stand_in is not None:
            modal = Evaluations(problem.space, stand_in.batch_fn, residuals=True, penalty=PENALTY)
    return modal


def verdict(problem: Problem, best: BestPoint, analysis: Analysis) -> Verdict:
    """The fit's verdict at the best point (each reason also warned as a FitWarning)."""
    objective, after = problem.objective, best.after
    at_bound = analysis.ident.at_bound if analysis.ident is not None else ()
    out = judge_fit(problem.scenarios, objective.targets, best.model, after.objective, at_bound,
                    after.ok, best.floor, best.first_signals(objective.conditions),
                    list(analysis.rival_reasons))  # fmt: skip
    for reason in out.reasons:
        warnings.warn(reason, FitWarning, stacklevel=3)
    return out


def parameter_records(
    problem: Problem, best: BestPoint, analysis: Analysis
) -> dict[str, ParameterRecord]:
    """fit.json's parameters: value, unit, start, bounds, scale, flags and intervals."""
    space, ident, unc = problem.space, analysis.ident, analysis.unc
    units = parameter_units(problem)
    params: dict[str, ParameterRecord] = {}
    for p in space.names:
        spec = space[p]
        params[p] = {
            "value": float(best.values[p]),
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
    return params


def _measurements(problem: Problem) -> list[dict[str, Any]]:
    """fit.json's measurement: each log's file, sha256, rate (Hz) and segment (s)."""
    return [
        {
            "file": sc.measurement.record.source,
            "sha256": sc.measurement.sha256,
            "sample_rate_hz": sc.measurement.fs,
            "segment_s": [sc.measurement.segment_start_s, sc.measurement.segment_end_s],
        }
        for sc in problem.scenarios
        if sc.measurement is not None
    ]


@dataclass(frozen=True)
class RunInfo:
    """How the search ran: its result (None when interrupted), status, message, optimizer,
    seed, its evaluation log, start time and monotonic start (s)."""

    result: OptimizeResult | None
    status: str
    message: str
    opt: Any
    seed: int
    evals: Evaluations
    started: datetime
    t0: float


def fit_record(
    problem: Problem, best: BestPoint, analysis: Analysis, run: RunInfo
) -> tuple[FitRecord, pd.DataFrame]:
    """fit.json's content and errors.csv's table at the best point."""
    objective, after, result = problem.objective, best.after, run.result
    smooth = result.info.get("smooth_nfev") if result is not None else None
    stand_ins = {str(k): int(v) for k, v in (smooth or {}).items()}
    errors = error_table(problem, best.before, after)
    judged = verdict(problem, best, analysis)
    sc0 = problem.scenarios[0]
    summary: FitRecord = {
        "status": run.status if run.status != "ok" or after.ok else "failed",
        "message": run.message if after.ok else after.message,
        "success": bool(result.success) if result is not None else False,
        "objective_before": best.before.objective,
        "objective_after": after.objective,
        "metric": objective.targets.metric,
        "error": objective.targets.error,
        "units": problem.unit,
        "parameters": parameter_records(problem, best, analysis),
        "errors": errors.to_dict(orient="records"),
        "optimizer": run.opt.settings(),
        "seed": run.seed,
        "nfev": int(run.evals.count),
        "nfev_total": int(run.evals.count) + sum(stand_ins.values()),
        "nfev_stand_ins": stand_ins,
        "nit": int(result.nit) if result is not None else 0,
        "evaluations_this_run": int(run.evals.n_evaluated),
        "wall_time_s": round(time.monotonic() - run.t0, 3),
        "started_utc": run.started.isoformat(timespec="seconds"),
        "finished_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "tbmcal_version": __version__,
        "config": problem.config.file,
        "config_sha256": problem.config.sha256,
        "measurement": _measurements(problem),
        "model": {
            "template": sc0.model.template,
            "dofs": sc0.model.n_dofs,
            "dt": sc0.model.dt,
            "integrator": objective.conditions[0].solver.integrator_info(),
        },
        "identifiability": _ident_record(analysis.ident, objective, best.targets),
        "uncertainty": analysis.unc.to_dict() if analysis.unc is not None else None,
        "phases": _phases(problem.space, result),
        "verdict": judged.to_dict(),
        "natural_frequencies_hz": [
            round(float(f), 6) for f in modal_analysis(best.model).frequencies_hz[:30]
        ],
        "ok": run.status == "ok" and after.ok,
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
