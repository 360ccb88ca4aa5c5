"""The calibration problem of a config: scenarios, objective, parameter space, validated once.

:func:`build_problem` builds (and checks) everything a fit evaluates; :func:`preflight` adds
what ``fit`` checks before it starts (the optimizer, the seed), and is what ``tbmcal check``
runs, so check passes exactly when a fit can start.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import as_int, check_keys, suggestion
from .calibration.evaluations import Evaluations
from .calibration.objective import (
    MODEL_METRICS,
    PENALTY,
    Condition,
    Objective,
    Targets,
    parse_targets,
)
from .calibration.optimizers import get_optimizer, optimizer_spec
from .calibration.space import ParameterSpace
from .config import Config, Scenario, build_scenario, conditions_of
from .data.units import G0
from .exceptions import ConfigError, DataError

CALIBRATE_KEYS = ("parameters", "optimizer", "seed", "uncertainty")
UNCERTAINTY_METHODS = ("auto", "laplace", "mcmc")
UNCERTAINTY_KEYS = ("method", "n_walkers", "n_steps")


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
        config_seed(cfg.data.get("calibrate") or {}, opt_spec)
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    return problem, opt_spec


def config_seed(cal: Mapping[str, Any], opt_spec: Mapping[str, Any]) -> int | None:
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


def staged(problem: Problem, opt: Any) -> Any:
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
    allowed |= set(sc.level_names())  # the excitation's levels (actuator peak forces)
    for name, spec in params.items():
        for target in (spec or {}).get("drives", [name]) if isinstance(spec, Mapping) else [name]:
            if target not in allowed:
                raise ConfigError(
                    f"'{target}' is not a parameter of template '{sc.model.template}' (a "
                    f"calibrated.yaml must be able to hold it); {suggestion(target, allowed)}",
                    key=f"calibrate.parameters.{name}",
                )
