"""Turn a config into what the solver needs: the model, loads on a time grid, sensors, data.

This is where the config's sections meet: ``model`` (explicit or a template), ``excitation``
entries (load files, log channels, base acceleration, generators, harmonic forces),
``sensors`` and ``measurement``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from .._spec import from_mapping
from .._validate import suggestion
from ..calibration.metric_kinds import METRICS
from ..config.excitation_spec import (
    ChannelLoad,
    ExcitationSpec,
    FileLoad,
    SineLoad,
    read_excitation,
)
from ..config.schema import Config
from ..config.sections import SensorSpec, SolverSpec, read_sensors, sensors_for
from ..exceptions import ConfigError, DataError
from ..model import Model, build_model
from ..model import values as model_values
from ..model.values import ModelFamily, ValueName
from ..simulation import Load, Sensor, Solver, time_grid

if TYPE_CHECKING:
    from ..data.measurement import Measurement
    from ..data.measurement_spec import MeasurementSpec


@dataclass
class Scenario:
    """A config made concrete: model, loads on the model grid ``t`` (s), sensors, data."""

    config: Config
    spec: Mapping[str, Any]  # the model: section (template form kept as given)
    model: Model
    loads: list[Load]
    sensors: list[Sensor]
    t: np.ndarray
    sensor_specs: tuple[SensorSpec, ...] = ()
    measurement: Measurement | None = None
    solver_spec: SolverSpec = field(default_factory=SolverSpec)
    #: the excitation entries read (generators as their mappings)
    excitation: tuple[ExcitationSpec | dict[str, Any], ...] = ()

    @property
    def channels(self) -> dict[str, str | None]:
        """Sensor name -> its log channel (None: not compared with the log)."""
        return {s.name: s.channel for s in self.sensor_specs}

    def solver(self) -> Solver:
        sp = self.solver_spec
        return Solver(self.model, self.loads, self.sensors, self.t, path=sp.path,
                      max_mode_hz=sp.max_mode_hz)  # fmt: skip

    @cached_property
    def family(self) -> ModelFamily:
        """The model and how calibrated values change it (what a calibration evaluates)."""
        return ModelFamily(self.model, self.spec, tuple(self.level_names()))

    def model_for(self, values: Mapping[str, float]) -> tuple[Model, float | dict[str, float]]:
        """The model with calibrated ``values`` in place, and the load scale (default 1) or,
        when ``values`` sets excitation levels, :meth:`load_scales`."""
        return self.family.model_for(values)

    def level_names(self) -> list[str]:
        """The calibratable excitation levels of the config's generators (actuator peaks)."""
        from ..simulation.loads import impact_levels

        names = [
            n
            for e in self.excitation
            if isinstance(e, Mapping) and e.get("generator") == "actuator_impacts"
            for n in impact_levels(e)
        ]
        return list(dict.fromkeys(names))  # one name drives every entry's actuator

    def load_scales(self, values: Mapping[str, float]) -> float | dict[str, float]:
        """What the solver scales the loads by for ``values``: the load scale (default 1), or
        with excitation levels among them a mapping of ``load_scale`` and each level."""
        return self.family.load_scales(values)

    def measured_sensors(self) -> tuple[list[str], np.ndarray]:
        """The sensors with a log channel and their measured signals (n_sensors, n) in SI on
        the simulation window, sign applied; reading them validates the channels (NaN and
        gaps, constant, clipped, units), each error naming ``sensors[i].channel``."""
        names, measured = [], []
        m = self.measurement
        for i, s in enumerate(self.sensor_specs):
            if m is None or not s.channel:
                continue
            x = m.channel(
                s.channel,
                quantity="acceleration",
                units=s.units,
                key=f"sensors[{i}].channel",
                window="simulation",
            )
            names.append(s.name)
            measured.append(x * s.sign)
        return names, np.array(measured)

    def measured_inputs(self) -> tuple[list[Load], np.ndarray]:
        """The excitation entries read from the log (channels: forces in N or N·m, base
        accelerations in m/s²) and their values (n_inputs, n) on the log's simulation window
        (SI, sign and offset applied, before interpolation onto the model grid). Empty when
        nothing measures the excitation (generated or file loads)."""
        m = self.measurement
        if m is None:
            return [], np.zeros((0, 0))
        times = m.time[m.simulation]
        by_label = {ld.label: ld for ld in self.loads}
        picked = [by_label[e.label] for e in self.excitation if isinstance(e, ChannelLoad)]
        values = [np.interp(times, ld.times, ld.values) for ld in picked]
        return picked, np.array(values).reshape(len(values), times.size)

    def value_names(self) -> list[str]:
        """Every name a calibration may set: model values, load_scale, excitation levels,
        template parameters (:func:`tbmcal.model.values.names`)."""
        return list(model_values.names(self.model, self.level_names()))

    def value_rules(self) -> dict[str, ValueName]:
        """:meth:`value_names` → each one's ValueName (its unit and rule)."""
        return model_values.names(self.model, self.level_names())


def _located(exc: ConfigError | DataError, cfg: Config) -> ConfigError | DataError:
    return exc.located(file=cfg.file)


def build_scenario(
    cfg: Config, *, params: Mapping[str, float] | None = None, check: bool = True
) -> Scenario:
    """Build the scenario of a config; errors name the config file and the key path."""
    try:
        return _build(cfg, params or {}, check)
    except (ConfigError, DataError) as exc:
        raise _located(exc, cfg) from None


def _build(cfg: Config, params: Mapping[str, float], check: bool) -> Scenario:
    spec = cfg.model_section()
    solver = from_mapping(SolverSpec, spec.pop("solver", None), "model.solver")
    model = build_model(spec, check=check)
    scenario = Scenario(cfg, spec, model, [], [], np.zeros(0), solver_spec=solver)
    measurement = None
    if cfg.given("measurement"):
        measurement = _measurement(cfg)
        if check:  # a rule that needs the log: the band below its Nyquist frequency
            measurement.check_band()
    scenario.measurement = measurement
    entries = scenario.excitation = cfg.parsed("excitation", read_excitation)
    if params:  # (after the excitation: its levels are among the names)
        model, scale = scenario.model_for(params)
        scenario.model = model

    # the time grid: the log (from its start or warm-up) or the file loads, else duration_s
    file_loads = [
        _file_load(cfg, model, e, f"excitation[{i}]")
        for i, e in enumerate(entries)
        if isinstance(e, FileLoad)
    ]
    if measurement is not None:
        t0, t1 = measurement.simulation_start_s, measurement.segment_end_s
        if model.duration_s is not None and model.duration_s < t1 - t0 - 1e-9:
            raise ConfigError(
                f"expected at least the {t1 - t0:g} s the measurement needs (from {t0:g} s, "
                f"the simulation's start, to {t1:g} s, the segment's end), found "
                f"{model.duration_s:g} s; with a measurement the segment sets the span: remove "
                "model.duration_s or shorten measurement.segment",
                key="model.duration_s",
            )
    elif file_loads:
        t0 = max(float(ld.times[0]) for ld in file_loads)
        t1 = min(float(ld.times[-1]) for ld in file_loads)
        if model.duration_s is not None:
            t1 = min(t1, t0 + model.duration_s)
    elif model.duration_s is not None:
        t0, t1 = 0.0, model.duration_s
    else:
        raise ConfigError(
            "no measurement and no load file to span the simulation: set model.duration_s (s)",
            key="model.duration_s",
        )
    duration = t1 - t0
    if measurement is not None:  # reach the window's last sample even when dt does not divide
        # the log's step; np.interp holds the last logged value for that fraction of a step
        duration = float(np.ceil(duration / model.dt - 1e-9)) * model.dt
    check_time_grid(model, measurement, duration)
    t = time_grid(model.dt, duration, t0)
    scenario.t = t

    loads: list[Load] = []
    file_iter = iter(file_loads)
    for i, e in enumerate(entries):
        key = f"excitation[{i}]"
        if isinstance(e, FileLoad):
            loads.append(next(file_iter))
        elif isinstance(e, ChannelLoad):
            loads.append(_channel_load(model, e, measurement, key))
        elif isinstance(e, SineLoad):
            loads.append(_sine_load(model, e, t, key))
        else:
            loads += _generator_loads(model, e, t, key, params)
    tg: Mapping[str, Any] = cfg.data.get("targets") or {}
    tg = tg if isinstance(tg, Mapping) else {}
    metric = METRICS.get(str(tg.get("metric", "rms")))
    # published modes alone (no log, RMS or ratio) need only the eigenproblem: no load
    modes_only = (tg.get("modes") is not None and measurement is None
                  and all(tg.get(k) is None for k in ("rms", "file", "ratios")))  # fmt: skip
    if not loads and not modes_only and (metric is None or metric.wants_excitation()):
        raise ConfigError("no excitation: add at least one entry", key="excitation")
    hold = model.dt if measurement is not None else 0.0  # the grid's overhang (see above)
    for ld in loads:
        if ld.times[0] > t[0] + 1e-9 or ld.times[-1] < t[-1] - hold - 1e-9:
            raise DataError(
                f"load '{ld.label}' spans {ld.times[0]:.6g}..{ld.times[-1]:.6g} s but the "
                f"simulation needs {t[0]:.6g}..{t[-1]:.6g} s",
                key="excitation",
            )
    scenario.loads = loads
    scenario.sensor_specs = cfg.parsed("sensors", read_sensors)
    scenario.sensors = sensors_for(model, scenario.sensor_specs)
    return scenario


#: model.dt above this many log steps: the simulation cannot follow the log's band
DT_COARSE_FACTOR = 4.0
#: time steps x DOFs of one simulation above this: minutes per simulation, hours per fit
MAX_STEP_DOFS = 5e7
#: the compared segment must hold this many periods of the lowest mode of interest
MIN_PERIODS = 3.0


def _check_newmark_stable(model: Model, w: np.ndarray) -> None:
    """Newmark with 2·beta < gamma is stable only while ω·dt stays below its limit for every
    mode: a step beyond it diverges on the first simulation (ConfigError naming model.newmark
    and the largest stable dt)."""
    if model.integrator != "newmark" or not np.isfinite(w).any():
        return
    from ..simulation.newmark_args import stability_limit

    limit = stability_limit(model.beta, model.gamma)
    wmax = float(np.max(w[np.isfinite(w)]))
    if wmax * model.dt > limit:
        raise ConfigError(
            f"beta = {model.beta:g}, gamma = {model.gamma:g} is unstable at dt = {model.dt:g} s: "
            f"it needs ω·dt <= {limit:.3g} for every mode, and the highest "
            f"({wmax / (2 * np.pi):.4g} Hz) has ω·dt = {wmax * model.dt:.3g}; use dt <= "
            f"{limit / wmax:.3g} s, or beta = 0.25 (unconditionally stable)",
            key="model.newmark",
        )


def check_time_grid(model: Model, measurement: Measurement | None, duration: float) -> None:
    """Reject a time grid that cannot work (ConfigError naming the key):

    - ``model.dt`` more than DT_COARSE_FACTOR (4) times the log's sample step;
    - more than MAX_STEP_DOFS (5e7) time steps x DOFs in one simulation (dt far too small);
    - a compared segment shorter than MIN_PERIODS (3) periods of the model's lowest flexible
      mode of interest (the lowest above ``measurement.filter.highpass_hz``, at the config's
      values): the data cannot tell that mode's stiffness.
    """
    steps = int(np.ceil(duration / model.dt - 1e-9)) + 1
    n = model.n_dofs
    if measurement is not None and model.dt > DT_COARSE_FACTOR * measurement.dt * (1 + 1e-9):
        raise ConfigError(
            f"dt = {model.dt:g} s is {model.dt / measurement.dt:.3g} times the log's sample step "
            f"({measurement.dt:.6g} s, {measurement.fs:.6g} Hz): the simulation would follow the "
            f"log only up to {0.5 / model.dt:.4g} Hz; use dt <= {measurement.dt:.6g} s (at most "
            f"{DT_COARSE_FACTOR:g} x the log step)",
            key="model.dt",
        )
    if steps * n > MAX_STEP_DOFS:
        raise ConfigError(
            f"dt = {model.dt:g} s over the {duration:.6g} s simulation is {steps:.3g} time steps "
            f"x {n} DOFs = {steps * n:.3g} (limit {MAX_STEP_DOFS:.0e}): one simulation would "
            "take minutes and a fit hours; use a larger dt or a shorter segment",
            key="model.dt",
        )
    from ..model.modal import undamped_modes

    K, _ = model.stiffness_damping()
    w, _ = undamped_modes(np.diag(model.mass_diagonal()), K)
    _check_newmark_stable(model, w)
    if measurement is None:
        return
    f = np.sort(w[np.isfinite(w)]) / (2 * np.pi)
    f = f[f > 1e-6 * max(float(f.max()) if f.size else 1.0, 1e-300)]
    hp = measurement.spec.filter.highpass_hz
    if hp is not None:
        f = f[f >= hp]
    if not f.size:
        return
    seg = measurement.segment_end_s - measurement.segment_start_s
    need = MIN_PERIODS / float(f[0])
    if seg < need * (1 - 1e-9):
        raise ConfigError(
            f"the compared segment is {seg:.4g} s, shorter than {MIN_PERIODS:g} periods "
            f"({need:.4g} s) of the model's lowest mode of interest ({f[0]:.4g} Hz"
            + (f", the lowest above highpass_hz = {hp:g}" if hp is not None else "")
            + "): the data cannot tell its stiffness; give a longer segment "
            f"(segment.duration_s >= {need:.3g}) or a highpass_hz above {f[0]:.3g} Hz",
            key=f"{measurement.key}.segment",
        )


def read_measurement(section: Any) -> MeasurementSpec:
    """The ``measurement`` section of one condition (for :meth:`Config.parsed`)."""
    from ..data import parse_measurement_spec

    if not isinstance(section, Mapping):
        raise ConfigError("expected a mapping", key="measurement")
    return parse_measurement_spec(section)


def _measurement(cfg: Config) -> Measurement:
    """The ``measurement`` section read once and its log loaded, the file paths resolved as
    every config path is (absolute, so that load_measurement joins nothing to them)."""
    from ..data import load_measurement

    spec = cfg.parsed("measurement", read_measurement)
    keys = {p: "measurement.file" + (f".{p}" if p else "") for p in spec.file}
    files = {p: str(cfg.resolve(f, keys[p]).absolute()) for p, f in spec.file.items()}
    return load_measurement(replace(spec, file=files), config_file=cfg.file)


def _file_load(cfg: Config, model: Model, e: FileLoad, key: str) -> Load:
    from ..data import ReadOptions, read_record

    gauge = e.gauge_on(model, key)
    path = cfg.resolve(e.file, f"{key}.file")
    column = e.column
    time_column = e.time_column or _first_column(path, f"{key}.file")
    rec = read_record(path, ReadOptions(time_column=time_column))
    if column not in rec.channels:
        raise DataError(
            f"no column '{column}'; {suggestion(column, rec.channels)} (columns: "
            f"{', '.join(rec.channels)})",
            key=f"{key}.column",
            file=str(path),
        )
    values = np.asarray(rec.channels[column], dtype=float)
    if not np.all(np.isfinite(values)):
        bad = int(np.flatnonzero(~np.isfinite(values))[0])
        raise DataError(
            f"column '{column}' has NaN/inf values (first at row {bad}, t = {rec.time[bad]:.6g} s)",
            key=f"{key}.column",
            file=str(path),
        )
    return e.load(np.asarray(rec.time), values * e.factor, gauge)


def _first_column(path: Any, key: str) -> str:
    """The first column's name of a CSV load file (its time column unless one is named)."""
    import pandas as pd

    try:
        return str(pd.read_csv(path, nrows=0, sep=None, engine="python").columns[0])
    except (ValueError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        raise DataError(
            f"cannot read the header of the load file: {exc}", key=key, file=str(path)
        ) from None


def _channel_load(model: Model, e: ChannelLoad, measurement: Measurement | None, key: str) -> Load:
    gauge = e.gauge_on(model, key)
    if measurement is None:
        raise ConfigError(
            "an excitation 'channel' needs a 'measurement' section", key=f"{key}.channel"
        )
    quantity = "acceleration" if gauge is None else _force_quantity(gauge)
    values = measurement.channel(
        e.channel, quantity=quantity, units=e.units, key=f"{key}.channel", window="simulation"
    )
    values = values * e.scale
    times = measurement.time[measurement.simulation]
    fs_model = 1.0 / model.dt
    if e.interpolate == "bandlimited" and fs_model > measurement.fs * (1 + 1e-9):
        values = measurement.resample(values, measurement.fs, fs_model)
        times = times[0] + model.dt * np.arange(values.size)
    return e.load(times, values, gauge)


def _force_quantity(gauge: Mapping[str, float]) -> str:
    rot = all(d.split(".")[1].startswith("r") for d in gauge)
    return "moment" if rot else "force"


def _sine_load(model: Model, e: SineLoad, t: np.ndarray, key: str) -> Load:
    gauge = e.gauge_on(model, key)
    s = e.sine
    wave = np.sin(2 * np.pi * s.frequency_hz * t + np.radians(s.phase_deg))
    return e.load(t, s.amplitude * e.factor * wave, gauge)


GENERATORS = ("cutterhead_loads", "actuator_impacts")


def _generator_loads(
    model: Model, e: Mapping[str, Any], t: np.ndarray, key: str, params: Mapping[str, float]
) -> list[Load]:
    """The generator's loads; calibrated excitation levels in ``params`` put in place."""
    name = e["generator"]
    if name not in GENERATORS:
        raise ConfigError(
            f"unknown generator '{name}'; valid: {', '.join(GENERATORS)}", key=f"{key}.generator"
        )
    from ..simulation.load_specs import cutterhead_spec, impacts_spec
    from ..simulation.loads import (
        generate_impacts,
        generate_loads_own,
        impact_dof_levels,
        impact_levels,
    )

    spec = {k: v for k, v in e.items() if k != "generator"}
    levels: dict[str, tuple[str, float]] = {}  # DOF -> its calibratable level (name, value)
    if name == "actuator_impacts":
        spec.update({k: params[n] for n, k in impact_levels(spec).items() if n in params})
        imp = impacts_spec(spec, key)
        times, series = t, generate_impacts(imp, t, key=key)
        levels = impact_dof_levels(imp)
    else:  # on the generator's own grid (see generate_loads_own)
        times, series = generate_loads_own(cutterhead_spec(spec, key), t, key=key)
    dofs = set(model.dof_names)
    loads = []
    for dof, values in series.items():
        if dof not in dofs:
            raise ConfigError(
                f"the generator loads DOF '{dof}' which the model does not have; "
                f"{suggestion(dof, dofs)}",
                key=key,
            )
        loads.append(
            Load(
                f"{dof}:{name}",
                times,
                np.asarray(values, dtype=float),
                gauge={dof: 1.0},
                level=levels.get(dof),
            )
        )
    return loads


def set_load_levels(data: dict, levels: Mapping[str, float]) -> None:
    """Write calibrated excitation ``levels`` (name → kN) into the config ``data`` in place:
    each actuator_impacts entry's key for that level (the top-level and every measurement's
    own excitation list)."""
    from ..simulation.loads import impact_levels

    ms = data.get("measurement")
    lists = [data.get("excitation") or []] + [
        m.get("excitation") or [] for m in (ms if isinstance(ms, list) else []) if m
    ]
    for entries in lists:
        for e in entries:
            if isinstance(e, dict) and e.get("generator") == "actuator_impacts":
                for name, k in impact_levels(e).items():
                    if name in levels:
                        e[k] = float(levels[name])


def conditions_of(cfg: Config) -> list[Config]:
    """One config per operating condition (:meth:`Config.conditions`)."""
    return cfg.conditions()
