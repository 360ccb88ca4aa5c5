"""The calibration problem of a config: scenarios, objective, parameter space, validated once.

:func:`build_problem` builds (and checks) everything a fit evaluates; :func:`preflight` adds
what ``fit`` checks before it starts (the optimizer, the seed), and is what ``tbmcal check``
runs, so check passes exactly when a fit can start.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from .._spec import Kind, Rule, from_mapping, option
from .._validate import suggestion
from ..calibration.evaluations import Evaluations
from ..calibration.metric_kinds import Targets, parse_targets
from ..calibration.objective import PENALTY, Condition, Objective
from ..calibration.optimizers import get_optimizer, optimizer_section
from ..calibration.space import ParameterSpace, ParameterSpec, read_parameters
from ..config import Config
from ..data.units import G0
from ..exceptions import ConfigError, DataError
from .scenario import Scenario, build_scenario, conditions_of

UNCERTAINTY_METHODS = ("auto", "laplace", "mcmc")


@dataclass(frozen=True, kw_only=True)
class UncertaintySpec:
    """``calibrate.uncertainty`` (or just its method): method (auto: laplace, and mcmc when the
    posterior may be far from Gaussian; laplace; mcmc), n_walkers (MCMC walkers, even and ≥ 2 ×
    the free parameters; None: the sampler's default), n_steps (MCMC steps per walker)."""

    method: str = option("auto", UNCERTAINTY_METHODS)
    n_walkers: int | None = option(None, Rule.COUNT)
    n_steps: int = option(1000, Rule.COUNT)

    def validate(self, key: str, dim: int | None = None) -> None:
        """ConfigError for an odd n_walkers, or fewer than 2 × ``dim`` free parameters."""
        k = self.n_walkers
        if k is not None and (k % 2 or (dim is not None and k < 2 * dim)):
            need = f"an even number ≥ 2 × {dim} free parameters" if dim else "an even number"
            raise ConfigError(f"n_walkers must be {need}, found {k}", key=f"{key}.n_walkers")


def _uncertainty(value: Any, key: str) -> UncertaintySpec:
    return from_mapping(UncertaintySpec, {"method": value} if isinstance(value, str) else value,
                        key)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class CalibrateSpec:
    """The ``calibrate`` section. parameters: name -> :class:`ParameterSpec` (the space is
    built from them with the model's names, :meth:`ParameterSpace.from_specs`);
    optimizer: the section as written, a bare name made ``{name: NAME}`` (``get_optimizer``
    builds it; fit and batch override its keys); seed: the fit's seed (calibrate.optimizer.seed
    may give it instead, see :func:`config_seed`); uncertainty: :class:`UncertaintySpec`."""

    parameters: dict[str, ParameterSpec] = option(kind=read_parameters, factory=dict)
    optimizer: dict[str, Any] = option(kind=optimizer_section, factory=lambda: {"name": "auto"})
    seed: int | None = option(None, Kind.SEED)
    uncertainty: UncertaintySpec = option(kind=_uncertainty, factory=UncertaintySpec)


def calibrate_spec(cfg: Config) -> CalibrateSpec:
    """The config's ``calibrate`` section read, once per config (ConfigError naming the key
    path otherwise)."""
    return cfg.parsed("calibrate", _read_calibrate)


def _read_calibrate(section: Any) -> CalibrateSpec:
    return from_mapping(CalibrateSpec, section, "calibrate")


def _units_factor(cfg: Config, targets: Targets) -> tuple[str, float]:
    """The acceleration unit the user reads (measurement.units, or targets.units) and its SI
    factor."""
    unit = cfg.measurements[0].get("units") if cfg.measurements else None
    unit = unit or targets.units or "m/s2"
    if unit not in ("g", "m/s2"):
        raise ConfigError(
            f"unknown unit '{unit}'; valid: g, m/s2", key="targets.units", file=cfg.file
        )
    return unit, (G0 if unit == "g" else 1.0)


def _condition(sc: Scenario, targets: Targets, label: str, factor: float) -> Condition:
    """One condition of the objective, compared with the scenario's log or (none) with the
    published values; ``factor``: the config's acceleration unit in SI."""
    m = sc.measurement
    if m is None:
        published = targets.published(factor) or {}
        ratio_sensors = {n for r in targets.ratios or () for n in (r.sensor, r.reference)}
        if not published and not ratio_sensors and not targets.published_modes:
            raise ConfigError(
                "nothing to compare: give a measurement (with sensor channels), published "
                "values in targets.rms, published ratios (targets.ratios) or modes "
                "(targets.modes)",
                key="targets",
            )
        names = [s.name for s in sc.sensors if s.name in published or s.name in ratio_sensors]
        return Condition.from_published(label, sc.solver(), sc.family, names, published,
                                        targets.segment)  # fmt: skip
    names, measured = sc.measured_sensors()
    if not names:
        raise ConfigError("no sensor has a 'channel' to compare with the log", key="sensors")
    return Condition.from_log(label, sc.solver(), sc.family, names, measured, m, targets)


@dataclass
class Problem:
    """Everything a fit needs, built (and validated) from a config."""

    config: Config
    scenarios: list[Scenario]
    objective: Objective
    space: ParameterSpace
    unit: str
    unit_factor: float
    calibrate: CalibrateSpec


def build_problem(cfg: Config) -> Problem:
    """Build the scenarios, objective and parameter space; every error names file and key."""
    try:
        cal = calibrate_spec(cfg)
        params = cal.parameters
        if not params:
            raise ConfigError(
                "nothing to calibrate: add calibrate.parameters", key="calibrate.parameters"
            )
        targets = cfg.parsed("targets", parse_targets)
        unit, factor = _units_factor(cfg, targets)
    except (ConfigError, DataError) as exc:
        raise exc.located(file=cfg.file) from None
    scenarios = [build_scenario(c) for c in conditions_of(cfg)]
    try:
        sensors = [s.name for s in scenarios[0].sensors]
        targets = _targets_spec(cfg, targets, sensors, factor)
        names = scenarios[0].value_rules()
        if scenarios[0].model.template:
            _check_template_names(scenarios[0], params)
        space = ParameterSpace.from_specs(params, known_names=names)
        cal.uncertainty.validate("calibrate.uncertainty", dim=space.dim)
        labels = [f"run{i + 1}" for i in range(len(scenarios))]
        conds = [_condition(sc, targets, lab, factor)
                 for sc, lab in zip(scenarios, labels, strict=True)]  # fmt: skip
        objective = _objective(scenarios, conds, targets)
    except (ConfigError, DataError) as exc:
        raise exc.located(file=cfg.file) from None
    return Problem(cfg, scenarios, objective, space, unit, factor, cal)


def _targets_spec(cfg: Config, targets: Targets, sensors: list[str], factor: float) -> Targets:
    """``targets`` with ``file:`` (published values, YAML or CSV, in the file's own units or
    else the config's) read into ``rms:`` in the config's units (``factor``: that unit in SI),
    every named sensor checked against ``sensors``."""
    if targets.file is not None:
        from ..data import read_published
        from ..data.units import si_factor

        pub = read_published(cfg.resolve(targets.file, "targets.file"), metric="rms")
        f = si_factor(pub.units) / factor if pub.units else 1.0
        targets = replace(targets, rms={name: v * f for name, v in pub.values.items()})
    if isinstance(targets.modes, str):  # a file of published modes
        from ..data import read_published_modes

        targets = replace(
            targets, modes=read_published_modes(cfg.resolve(targets.modes, "targets.modes"))
        )
    targets.check_sensors(sensors)
    return targets


def preflight(cfg: Config) -> tuple[Problem, dict[str, Any]]:
    """Everything ``fit`` checks before it starts, without touching the run directory: the
    problem (every section, with the data) and a copy of the optimizer's section, checked by
    building the optimizer."""
    problem = build_problem(cfg)
    try:
        get_optimizer(problem.calibrate.optimizer)
        config_seed(problem.calibrate)
    except ConfigError as exc:
        raise exc.located(file=cfg.file) from None
    return problem, dict(problem.calibrate.optimizer)


def config_seed(cal: CalibrateSpec) -> int | None:
    """The config's seed: calibrate.seed, else calibrate.optimizer.seed (the same if both)."""
    a, b = cal.seed, cal.optimizer.get("seed")
    if a is not None and b is not None and a != b:
        raise ConfigError(f"calibrate.seed {a} and calibrate.optimizer.seed {b} disagree; give "
                          "one", key="calibrate.optimizer.seed")  # fmt: skip
    return a if a is not None else b


def _objective(scenarios: list[Scenario], conds: list[Condition], targets: Targets) -> Any:
    if targets.published_modes or targets.ratios:
        from ..calibration.published_objective import PublishedObjective

        if len(conds) > 1:
            key = "targets.modes" if targets.published_modes else "targets.ratios"
            raise ConfigError(f"published modes and ratios compare one condition, found "
                              f"{len(conds)} measurements", key=key)  # fmt: skip
        return PublishedObjective(conds[0], targets)
    if targets.kind.model:
        from .model_metrics import model_objective

        return model_objective(scenarios, conds, targets)
    return Objective(conds, targets)


def staged(problem: Problem, opt: Any) -> Any:
    """``auto`` on a waveform/PSD target: the staged strategy on the logs' FRF or modes; on an
    frf/modal target (no simulation per evaluation): a dense screen within the larger of
    max_evals and the stand-ins' budget (staged.stand_in_budget)."""
    from ..calibration.optimizers.staged import Staged, dense, stand_in_budget
    from .model_metrics import smooth_objectives

    if not opt.stages_on_stand_ins():
        return opt
    obj = problem.objective
    if obj.targets.kind.model and opt.n_screen is None:
        budget = max(opt.max_evals, stand_in_budget(opt.max_evals, opt.smooth_evals))
        return dense(opt, problem.space.dim, budget)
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
    from .siblings import spectral_siblings

    return Staged(opt, stand_ins, siblings=lambda x: spectral_siblings(problem, x))


def _check_template_names(sc: Scenario, params: Mapping[str, ParameterSpec]) -> None:
    from ..model.values import storable

    allowed = set(storable(sc.model, sc.level_names()))  # with the actuators' peak forces
    for name, spec in params.items():
        for target in spec.drives or (name,):
            if target not in allowed:
                raise ConfigError(
                    f"'{target}' is not a parameter of template '{sc.model.template}' (a "
                    f"calibrated.yaml must be able to hold it); {suggestion(target, allowed)}",
                    key=f"calibrate.parameters.{name}",
                )
