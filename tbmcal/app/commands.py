"""The public operations behind the commands: simulate, modal, check (fit lives in .fitting).

Each takes a config (a path or a loaded :class:`Config`), does its work, writes its files and
returns a plain result the caller can print or inspect. The CLI is one caller among others.
"""

from __future__ import annotations

import io
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import atomic_write_text
from ..config import Config, load_config
from ..config.yaml_io import load_yaml
from ..exceptions import ConfigError, DataError, TbmcalError
from ..model import Modes, modal_analysis
from ..rundir_schema import CALIBRATED_YAML, FIT_JSON
from ..simulation import SimulationResult, check_time_step
from .scenario import Scenario, build_scenario, conditions_of


def _config(config: str | Path | Config) -> Config:
    return config if isinstance(config, Config) else load_config(config)


def read_params(path: str | Path) -> dict[str, float]:
    """Calibrated values from a ``calibrated.yaml`` (its ``calibration.parameters`` block), a
    flat YAML mapping ``{name: value}`` or a calibrated run directory (its fit.json's
    ``parameters.NAME.value``, else its calibrated.yaml)."""
    if Path(path).is_dir():
        run_dir = Path(path)
        if (run_dir / FIT_JSON).is_file():
            import json

            path = run_dir / FIT_JSON
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise ConfigError(f"cannot read {FIT_JSON}: {exc}", file=str(path)) from None
            data = data.get("parameters") if isinstance(data, Mapping) else None
        elif (run_dir / CALIBRATED_YAML).is_file():
            return read_params(run_dir / CALIBRATED_YAML)
        else:
            raise ConfigError(
                "expected a calibrated run directory (with fit.json or calibrated.yaml), "
                "a calibrated.yaml or a {name: value} YAML file",
                key="--params",
                file=str(run_dir),
            )
    else:
        data = load_yaml(path)
    if isinstance(data, Mapping) and isinstance(data.get("calibration"), Mapping):
        values = data["calibration"].get("parameters")
    else:
        values = data
    if not isinstance(values, Mapping) or not values:
        raise ConfigError(
            "expected calibration.parameters or a mapping {name: value}", file=str(path)
        )
    out = {}
    for k, v in values.items():
        if isinstance(v, Mapping):
            v = v.get("value")
        try:
            out[str(k)] = float(v)
        except (TypeError, ValueError):
            raise ConfigError(
                f"expected a number, found {v!r}", key=str(k), file=str(path)
            ) from None
    return out


def condition(config: str | Path | Config, number: int | None = None) -> Config:
    """Condition ``number`` (1-based; default 1) of a config whose ``measurement`` is a list
    (one per operating condition), else the config itself."""
    cfg = _config(config)
    conds = conditions_of(cfg)
    n = 1 if number is None else int(number)
    if not 1 <= n <= len(conds):
        raise ConfigError(
            f"condition {n} does not exist: the config has {len(conds)}",
            key="--condition",
            file=cfg.file,
        )
    return conds[n - 1]


def check_param_names(sc: Scenario, values: Mapping[str, float], cfg: Config) -> None:
    """ConfigError naming ``--params`` for a name the scenario cannot set."""
    from ..model.values import check_names

    check_names(values, sc.value_names(), key="--params", file=cfg.file)


def scenario_for(
    config: str | Path | Config,
    params: Mapping[str, float] | None = None,
    *,
    check: bool = True,
    condition_number: int | None = None,
) -> Scenario:
    """The config's scenario (of condition ``condition_number``, see :func:`condition`) with
    ``params`` (calibrated values) in place; unknown names are ConfigErrors naming the nearest
    valid one."""
    cfg = condition(config, condition_number)
    if params:
        check_param_names(build_scenario(cfg, check=check), params, cfg)
        return build_scenario(cfg, params=params, check=False)
    return build_scenario(cfg, check=check)


def band_upper_hz(scenario: Scenario) -> float:
    """Upper edge of the analysis band (Hz): the measurement's low-pass or Nyquist frequency,
    else the model's Nyquist frequency."""
    m = scenario.measurement
    upper = 0.5 / scenario.model.dt
    if m is not None:
        upper = min(upper, 0.5 * m.fs, m.spec.filter.lowpass_hz or np.inf)
    return float(upper)


@dataclass(frozen=True)
class SimulateOutput:
    """What ``simulate`` wrote and computed."""

    result: SimulationResult
    rms: dict[str, float]
    #: each sensor's unit, as rms.csv gives it (m/s2, m, rad, ...)
    units: dict[str, str] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)


def simulate(
    config: str | Path | Config,
    *,
    params: Mapping[str, float] | None = None,
    out: str | Path | None = None,
    condition_number: int | None = None,
) -> SimulateOutput:
    """Run the model once; write ``simulated.csv`` (time + one column per sensor, SI),
    ``rms.csv`` (sensor, rms, units) and ``loads.csv`` (the applied loads, see
    :func:`loads_frame`) into the run directory. A failed (diverged) run raises
    :class:`~tbmcal.TbmcalError` after writing nothing. condition_number: which measurement of
    a multi-condition config (1-based, default 1)."""
    cfg = _config(config)
    sc = scenario_for(cfg, params, condition_number=condition_number)
    check_time_step(modal_analysis(sc.model).frequencies_hz, sc.model.dt, band_upper_hz(sc),
                    integrator=sc.model.integrator)  # fmt: skip
    scale = sc.load_scales(params or {})
    res = sc.solver().run(load_scale=scale)  # type: ignore[arg-type]  # (a mapping works too)
    if not res.ok:
        raise SimulationFailed(f"simulation failed: {res.message}")
    window: slice | np.ndarray = slice(None)
    if sc.measurement is not None:
        window = res.time >= sc.measurement.segment_start_s - 1e-9
    rms = {n: float(np.sqrt(np.mean(res.outputs[i, window] ** 2))) for i, n in enumerate(res.names)}
    run_dir = cfg.run_dir(str(out) if out else None)
    frame = pd.DataFrame({"time_s": res.time, **dict(zip(res.names, res.outputs, strict=True))})
    buf = io.StringIO()
    frame.to_csv(buf, index=False, float_format="%.9g")
    atomic_write_text(run_dir / "simulated.csv", buf.getvalue())
    rows = ["sensor,rms,units"] + [f"{s.name},{rms[s.name]:.9g},{s.unit}" for s in sc.sensors]
    atomic_write_text(run_dir / "rms.csv", "\n".join(rows) + "\n")
    buf = io.StringIO()
    loads_frame(sc, scale).to_csv(buf, index=False, float_format="%.9g")
    atomic_write_text(run_dir / "loads.csv", buf.getvalue())
    files = [run_dir / name for name in ("simulated.csv", "rms.csv", "loads.csv")]
    return SimulateOutput(res, rms, units={s.name: s.unit for s in sc.sensors}, files=files)


def loads_frame(sc: Scenario, load_scale: float | Mapping[str, float] = 1.0) -> pd.DataFrame:
    """The forces the simulation applies, on its grid: ``time_s`` and one column per loaded
    DOF (named by the DOF; N, or N·m on a rotation), every force entry (generated, file, log
    channel, sine) summed through its gauge and scaled as the solver scales it. Base
    accelerations are not forces on a DOF and are left out."""
    from ..simulation.excitation import load_matrix, load_series

    forces = [ld for ld in sc.loads if not ld.is_base]
    cols: dict[str, np.ndarray] = {"time_s": sc.t}
    if forces:
        B = load_matrix(sc.model, forces, load_scale)
        F = load_series(forces, sc.t) @ B.T  # (n_steps, n_dofs)
        for j, name in enumerate(sc.model.dof_names):
            if np.any(B[j] != 0.0):
                cols[name] = F[:, j]
    return pd.DataFrame(cols)


class SimulationFailed(TbmcalError):
    """The model diverged or the nonlinear solve failed (a run failure, exit code 3)."""


def modal(
    config: str | Path | Config,
    *,
    params: Mapping[str, float] | None = None,
    out: str | Path | None = None,
    write: bool = True,
) -> Modes:
    """Natural frequencies and mode shapes; writes ``modes.csv`` (one row per mode)."""
    cfg = _config(config)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no time grid or data needed for modes
        sc = scenario_for(cfg, params) if params else None  # conditions share the model
    if sc is None:
        from ..model import build_model

        spec = cfg.model_section()
        spec.pop("solver", None)
        try:
            model = build_model(spec)
        except (ConfigError, DataError) as exc:
            raise exc.located(file=cfg.file) from None
    else:
        model = sc.model
    modes = modal_analysis(model)
    if write:
        run_dir = cfg.run_dir(str(out) if out else None)
        atomic_write_text(run_dir / "modes.csv", modes_frame(modes).to_csv(index=False))
    return modes


def modes_frame(modes: Modes) -> pd.DataFrame:
    rows = []
    for r in modes.table():
        kin = r["kinetic_energy_shares"]
        top = sorted(kin, key=kin.get, reverse=True)[:3]
        rows.append(
            {
                "index": r["index"],
                "frequency_hz": r["frequency_hz"],
                "damping_ratio": r["damping_ratio"],
                "dominant_dof": r["dominant_dof"],
                "dominant_body": r["dominant_body"],
                "dominant_spring": r["dominant_spring"],
                "kinetic_energy": "; ".join(f"{b} {kin[b]:.0%}" for b in top),
            }
        )
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class CheckSummary:
    """What ``check`` found: the model, loads, sensors, data quality and warnings."""

    config: str
    dofs: int
    springs: int
    nonlinear_springs: int
    path: str
    steps: int
    dt: float
    loads: list[str]
    sensors: list[dict[str, Any]]
    first_frequencies_hz: list[float]
    warnings: list[str]
    quality: Any = None  # pandas DataFrame of the data quality, when there is a measurement

    def as_dict(self) -> dict[str, Any]:
        d = {k: v for k, v in self.__dict__.items() if k != "quality"}
        if self.quality is not None:
            d["quality"] = self.quality.reset_index().to_dict(orient="records")
        return d


def _used_channels(table: pd.DataFrame, sc: Scenario) -> pd.DataFrame:
    """The quality rows of the channels the config uses (its sensors' and its measured
    loads'); ``attrs["not_shown"]``: how many other channels the file has."""
    used = {c for c in sc.channels.values() if c}
    used |= {str(getattr(e, "channel", "")) for e in sc.excitation} - {""}
    used |= {
        str(e.get("channel")) for e in sc.excitation if isinstance(e, dict) and e.get("channel")
    }
    keep = [c for c in table.index if str(c) in used]
    if not keep:  # nothing named (a config without channels): the whole file
        return table
    out = table.loc[keep]
    out.attrs["not_shown"] = len(table) - len(keep)
    return out


def check(config: str | Path | Config) -> CheckSummary:
    """Validate the config and its data without running a fit. With several measurements
    (conditions) every one is validated; the summary describes the first, the data-quality
    table covers all (indexed by condition and channel)."""
    cfg = _config(config)
    conds = conditions_of(cfg)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scenarios = [build_scenario(c) for c in conds]
        for c, s in zip(conds, scenarios, strict=True):
            try:
                s.measured_sensors()  # reads and validates every compared channel
            except (ConfigError, DataError) as exc:
                raise exc.located(file=c.file) from None
        if cfg.given("calibrate"):  # what fit builds: check passes iff fit starts
            from .fit_problem import preflight

            preflight(cfg)
        if cfg.given("batch"):
            from .batch_worker import batch_options

            batch_options(cfg)
        sc = scenarios[0]
        modes = modal_analysis(sc.model)
        for s in scenarios:
            check_time_step(modes.frequencies_hz, s.model.dt, band_upper_hz(s),
                            integrator=s.model.integrator)  # fmt: skip
        tables = {}
        for i, s in enumerate(scenarios, 1):
            if s.measurement is not None:
                from ..data import quality_table

                tables[i] = _used_channels(quality_table(s.measurement.record), s)
        quality = None
        if len(tables) == 1 and len(conds) == 1:
            quality = next(iter(tables.values()))
        elif tables:
            quality = pd.concat(tables, names=["condition"])
    path = sc.solver().path_for()
    return CheckSummary(
        config=cfg.file or "<memory>",
        dofs=sc.model.n_dofs,
        springs=len(sc.model.springs),
        nonlinear_springs=sum(s.nonlinear for s in sc.model.springs),
        path=path,
        steps=int(sc.t.size),
        dt=sc.model.dt,
        loads=[ld.label for ld in sc.loads],
        sensors=[
            {
                "name": s.name,
                "gauge": dict(s.gauge),
                "quantity": s.quantity,
                "channel": sc.channels.get(s.name),
            }
            for s in sc.sensors
        ],
        first_frequencies_hz=[float(f) for f in modes.frequencies_hz[:6]],
        warnings=list(dict.fromkeys(str(w.message) for w in caught)),  # once each
        quality=quality,
    )
