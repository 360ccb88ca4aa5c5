"""Parameter sweeps: the sensor RMS of a config as one model or load parameter varies.

``sweep(config, "k_adl1", [1e9, 3e9])`` runs the config once per value and writes
``sweep.csv`` (the parameter, the RMS of every sensor in SI (m/s² for acceleration), status,
message) and ``sweep.png`` (RMS per sensor against the value) into the run directory
(``<run dir>/sweep/`` by default).

Names (``--param``), looked up in this order:

1. model values, as ``tbmcal simulate --params`` and calibration take them: a spring (its k)
   or ``spring.k`` / ``spring.c`` / ``spring.backlash``, ``body.mass``, ``body.inertia.rx``,
   ``modal_zeta``, ``rayleigh.alpha`` / ``rayleigh.beta``, ``load_scale`` and, for a template,
   every numeric template parameter (``k_adl1``, ``cutterhead.mass``, ``backlash_m`` ...);
2. a key of the config's one generator entry (``penetration_mm``, ``rpm``, ``seed``, or a
   nested one by its last part or its path: ``soft_share`` = ``composite.soft_share``);
3. explicitly ``excitation[i].KEY`` (any numeric key of entry i, e.g. ``excitation[0].rpm``,
   ``excitation[1].scale``, ``excitation[2].sine.amplitude``).

A model value changes only the model, so the values run together through the solver's batch
evaluation (one kernel call for a chunk of values) when the structure stays the same; a load
parameter changes the excitation, so every value builds its own scenario. A value whose
simulation diverges is a row with status ``failed``; a value the model or generator rejects
(a negative stiffness, a penetration above the cutter radius) is a ConfigError naming
``--values``.

Calibrated values (``--params``): a calibrated.yaml, a YAML mapping ``{name: value}`` or a
calibrated run directory (its fit.json) sets the model before the swept value is applied (the
swept value wins when it is one of them). With a run directory, every swept RMS also gets a
95 % prediction band: ``draws`` (default 50) parameter sets are drawn from the fit's Gaussian —
per parameter the std of fit.json ``parameters.NAME`` (``interval_95`` / ``std``, else the
identifiability ``unit_std``, as drift uses them:
:func:`tbmcal.app.batch_tables.parameter_sigma`), in log space for a log-scale parameter,
correlated by ``identifiability.correlation`` when fit.json has it, clipped into the bounds;
a parameter without a std stays at its value — and run with every value through the same
batch evaluation. When the run directory holds the
fit's MCMC samples (``mcmc_state.npz`` and fit.json ``uncertainty.mcmc``), the sets are picked
from the posterior samples after burn-in instead (:func:`mcmc_parameters`). The band is the
2.5 and 97.5 percentiles of the draws' RMS (``<sensor>_lo``, ``<sensor>_hi`` in sweep.csv,
shaded in sweep.png; the line stays the calibrated values' RMS). ``seed`` makes the draws
repeatable.
"""

from __future__ import annotations

import copy
import io
import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write_bytes, atomic_write_text
from .._progress import Progress
from ..config import Config, load_config
from ..exceptions import ConfigError, DataError
from ..model import Model, modal_analysis
from ..simulation import SimulationResult, check_time_step
from .commands import band_upper_hz, check_param_names
from .scenario import Scenario, build_scenario
from .sweep_draws import DRAWS, parameter_sets
from .sweep_names import SweepParam, parse_values, resolve_param


# -- running ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepResult:
    """One sweep: ``rms[i, j]`` is sensor j's RMS (SI) at ``values[i]`` (NaN when failed)."""

    param: SweepParam
    values: list[float]
    sensors: list[str]
    units: list[str]
    rms: np.ndarray
    status: list[str]
    messages: list[str]
    run_dir: Path
    files: list[Path] = field(default_factory=list)
    wall_time_s: float = 0.0
    #: the 95 % band (2.5 / 97.5 percentiles of the drawn parameter sets' RMS), like rms
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None
    #: draws per value that ran (``n_draws[i]``) of ``draws``
    n_draws: list[int] = field(default_factory=list)
    draws: int = 0
    params_source: str = ""

    @property
    def n_failed(self) -> int:
        return sum(s != "ok" for s in self.status)

    def table(self) -> list[dict[str, Any]]:
        """One row per value: value, rms {sensor: value or None}, status, message."""
        return [
            {
                "value": v,
                "rms": {
                    s: (None if math.isnan(self.rms[i, j]) else float(self.rms[i, j]))
                    for j, s in enumerate(self.sensors)
                },
                "status": self.status[i],
                "message": self.messages[i],
                **(
                    {
                        "band_95": {
                            s: _pair(self.lo[i, j], self.hi[i, j])
                            for j, s in enumerate(self.sensors)
                        },
                        "draws_ok": self.n_draws[i],
                    }
                    if self.lo is not None and self.hi is not None
                    else {}
                ),
            }
            for i, v in enumerate(self.values)
        ]

    def as_dict(self) -> dict[str, Any]:
        return {
            "param": self.param.name,
            "kind": self.param.kind,
            "key": self.param.key,
            "unit": self.param.unit,
            "sensors": list(self.sensors),
            "units": dict(zip(self.sensors, self.units, strict=True)),
            "rows": self.table(),
            "failed": self.n_failed,
            "params": self.params_source or None,
            "draws": self.draws,
            "wall_time_s": self.wall_time_s,
            "files": [str(f) for f in self.files],
        }

    def text(self) -> str:
        """The sweep as a fixed-width table (RMS in the sensors' SI units)."""
        w0 = max(len(self.param.name), 12)
        widths = [max(len(s), 11) for s in self.sensors]
        unit_line = (
            f"[{self.param.unit}]".rjust(w0)
            + " "
            + " ".join(f"[{u}]".rjust(w) for u, w in zip(self.units, widths, strict=True))
        )
        lines = [
            self.param.name.rjust(w0)
            + " "
            + " ".join(s.rjust(w) for s, w in zip(self.sensors, widths, strict=True))
            + "  status",
            unit_line,
        ]
        for i, v in enumerate(self.values):
            cells = [
                ("-" if math.isnan(x) else f"{x:.5g}").rjust(w)
                for x, w in zip(self.rms[i], widths, strict=True)
            ]
            status = self.status[i] + (f" ({self.messages[i]})" if self.messages[i] else "")
            lines.append(f"{v:>{w0}.6g} " + " ".join(cells) + "  " + status)
        if self.lo is not None and self.hi is not None:
            lines.append(f"95 % bands from {self.draws} parameter sets drawn from "
                         f"the fit of {self.params_source}:")  # fmt: skip
            for i, v in enumerate(self.values):
                cells = [
                    ("-" if not np.isfinite(a) else f"{a:.4g}-{b:.4g}").rjust(w)
                    for a, b, w in zip(self.lo[i], self.hi[i], widths, strict=True)
                ]
                lines.append(f"{v:>{w0}.6g} " + " ".join(cells))
        return "\n".join(lines)


def _pair(a: float, b: float) -> list[float] | None:
    return [float(a), float(b)] if np.isfinite(a) and np.isfinite(b) else None


def _as_number(p: SweepParam, v: float, cfg: Config) -> float | int:
    if p.integer:
        if not float(v).is_integer():
            raise ConfigError(
                f"'{p.name}' takes whole numbers, found {v:g}", key="--values", file=cfg.file
            )
        return int(v)
    return v


def _check_model_value(p: SweepParam, sc: Scenario, v: float, cfg: Config) -> None:
    """Range checks for values set directly on the model (model.values.apply does none; a
    template parameter that is not also a model value is checked by the template)."""
    from ..model.values import names

    name = p.name
    kind = getattr(names(sc.model).get(name), "kind", None)
    if kind not in ("spring", "body", "damping", "load_scale"):
        return
    if kind == "body":
        ok, rule = v > 0, "> 0"
    elif name == "modal_zeta":
        ok, rule = 0 <= v < 1, "in [0, 1)"
    else:  # spring k, c, backlash; rayleigh; load_scale
        ok, rule = v >= 0, ">= 0"
    if not ok:
        raise ConfigError(f"'{name}' must be {rule}, found {v:g}", key="--values", file=cfg.file)


def _window(sc: Scenario, res: SimulationResult) -> Any:
    if sc.measurement is None:
        return slice(None)
    return res.time >= sc.measurement.segment_start_s - 1e-9


def _rms(sc: Scenario, res: SimulationResult) -> np.ndarray:
    w = _window(sc, res)
    return np.sqrt(np.mean(res.outputs[:, w] ** 2, axis=1))


def _same_structure(solver: Any, model: Model) -> bool:
    """True when ``model`` can run on ``solver`` (same DOFs and nonlinear springs/errors)."""
    if model.dof_names != solver.model.dof_names:
        return False
    nl, nl0 = model.nonlinear_springs(), solver.model.nonlinear_springs()
    if nl.names != nl0.names:
        return False
    return bool(np.array_equal(nl.error_series(solver.t).T, solver.nl_err))


def _rejected(p: SweepParam, v: float, exc: ConfigError | DataError, cfg: Config) -> ConfigError:
    where = exc.key or ""
    return ConfigError(
        f"{p.name} = {v:g} is not valid: " + (f"{where}: " if where else "") + exc.message,
        key="--values",
        file=cfg.file,
    )


def sweep(
    config: str | Path | Config,
    param: str,
    values: str | Sequence[float],
    *,
    params: str | Path | Mapping[str, float] | None = None,
    draws: int = DRAWS,
    seed: int = 0,
    out: str | Path | None = None,
    progress: bool | None = None,
    write: bool = True,
) -> SweepResult:
    """Simulate the config at every value of ``param`` and write ``sweep.csv``/``sweep.png``.

    ``values`` is a list or ``"V1,V2,..."`` in the parameter's unit (SI for model values, the
    generator's own units for load keys: ``penetration_mm`` in mm/rev). ``params``: calibrated
    values (a calibrated.yaml, a ``{name: value}`` YAML or mapping, or a run directory with a
    fit.json, which adds 95 % bands from ``draws`` parameter sets; module docstring). ``out``
    is the run directory (default ``<config run dir>/sweep``); progress: None = on a terminal
    only.
    """
    t0 = time.monotonic()
    cfg = config if isinstance(config, Config) else load_config(config)
    vals = parse_values(values)
    with warnings.catch_warnings(record=True) as early:
        warnings.simplefilter("always")
        base = build_scenario(cfg)
    p = resolve_param(cfg, param, base)
    numbers = [_as_number(p, v, cfg) for v in vals]
    base_values, samples, source = parameter_sets(params, draws, seed)
    check_param_names(base, base_values, cfg)
    sets = [base_values, *samples]

    sensors = [s.name for s in base.sensors]
    units = [s.unit for s in base.sensors]
    rms_all = np.full((len(vals), len(sets), len(sensors)), np.nan)
    status = ["ok"] * len(vals)
    messages = [""] * len(vals)
    bar = Progress("sweep", len(vals) * len(sets), "runs" if samples else "values", progress)

    def record(i: int, d: int, sc: Scenario, res: SimulationResult) -> None:
        if res.ok:
            rms_all[i, d] = _rms(sc, res)
        elif d == 0:
            status[i], messages[i] = "failed", res.message

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if p.kind == "model":
            _run_model_sweep(cfg, base, p, numbers, sets, record, bar, status)
        else:
            _run_load_sweep(cfg, p, numbers, sets, record, bar, status)
    bar.close()
    _rewarn([*early, *caught], len(vals))

    lo = hi = None
    n_draws: list[int] = []
    if samples:
        drawn = rms_all[:, 1:]
        ok = np.all(np.isfinite(drawn), axis=2)  # (values, draws)
        n_draws = [int(k) for k in ok.sum(axis=1)]
        lo = np.full((len(vals), len(sensors)), np.nan)
        hi = lo.copy()
        for i in range(len(vals)):
            if ok[i].any():
                lo[i], hi[i] = np.percentile(drawn[i, ok[i]], [2.5, 97.5], axis=0)
            if n_draws[i] < len(samples) and status[i] == "ok":
                messages[i] = f"{len(samples) - n_draws[i]} of {len(samples)} draws failed"
    run_dir = Path(out) if out else cfg.run_dir() / "sweep"
    result = SweepResult(
        p, vals, sensors, units, rms_all[:, 0], status, messages, run_dir, [],
        time.monotonic() - t0, lo, hi, n_draws, len(samples), source,
    )  # fmt: skip
    if write:
        run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(run_dir / "sweep.csv", sweep_csv(result))
        from ..report.plot_sweep import sweep_rms  # imported late: it loads matplotlib

        atomic_write_bytes(run_dir / "sweep.png", sweep_rms(result))
        result = _with_files(result, [run_dir / "sweep.csv", run_dir / "sweep.png"])
    return result


def _with_files(r: SweepResult, files: list[Path]) -> SweepResult:
    from dataclasses import replace

    return replace(r, files=files)


def _rewarn(caught: list[warnings.WarningMessage], n: int) -> None:
    """Re-emit the warnings of the runs once each (per kind: first message and a count)."""
    seen: dict[type, tuple[str, int]] = {}
    for w in caught:
        msg, count = seen.get(w.category, (str(w.message), 0))
        seen[w.category] = (msg, count + 1)
    for cat, (msg, count) in seen.items():
        extra = f" ({count} similar warnings over {n} values)" if count > 1 else ""
        warnings.warn(msg + extra, cat, stacklevel=3)


Record = Callable[[int, int, Scenario, SimulationResult], None]


def _run_model_sweep(
    cfg: Config,
    base: Scenario,
    p: SweepParam,
    numbers: list[float | int],
    sets: list[dict[str, float]],
    record: Record,
    bar: Progress,
    status: list[str],
) -> None:
    # runs: (value index, set index, model, load scale); set 0 is the calibrated values
    runs: list[tuple[int, int, Model, float]] = []
    for i, v in enumerate(numbers):
        _check_model_value(p, base, float(v), cfg)
        for d, values in enumerate(sets):
            try:
                model, scale = base.model_for({**values, p.name: v})
            except (ConfigError, DataError) as exc:
                if d == 0:
                    raise _rejected(p, float(v), exc, cfg) from None
                continue  # a draw the model rejects: it does not count in the band
            runs.append((i, d, model, scale))
    for _, d, model, _ in runs:
        if d == 0:
            check_time_step(modal_analysis(model).frequencies_hz, model.dt, band_upper_hz(base),
                            integrator=model.integrator)  # fmt: skip
    solver = base.solver()
    batchable = [k for k, r in enumerate(runs) if _same_structure(solver, r[2])]
    chunk = _threads()
    done = 0

    def update() -> None:
        bar.update(done, f"{sum(s != 'ok' for s in status)} failed")

    for start in range(0, len(batchable), chunk):
        idx = batchable[start : start + chunk]
        results = solver.run_batch([runs[k][2] for k in idx], load_scales=[runs[k][3] for k in idx])
        for k, res in zip(idx, results, strict=True):
            record(runs[k][0], runs[k][1], base, res)
        done += len(idx)
        update()
    for k in sorted(set(range(len(runs))) - set(batchable)):
        i, d, _, scale = runs[k]
        try:  # another structure (n_pinions, a spring turning nonlinear): its own scenario
            sc = build_scenario(cfg, params={**sets[d], p.name: numbers[i]}, check=False)
        except (ConfigError, DataError) as exc:
            if d == 0:
                raise _rejected(p, float(numbers[i]), exc, cfg) from None
            continue
        record(i, d, sc, sc.solver().run(load_scale=scale))
        done += 1
        update()


def _run_load_sweep(
    cfg: Config,
    p: SweepParam,
    numbers: list[float | int],
    sets: list[dict[str, float]],
    record: Record,
    bar: Progress,
    status: list[str],
) -> None:
    scenarios = []
    for v in numbers:  # build (and so validate) every value before running any
        data = copy.deepcopy(dict(cfg.data))
        node = data["excitation"][p.entry]
        for part in p.path[:-1]:
            if not isinstance(node.get(part), Mapping):
                node[part] = {}
            node = node[part]
        node[p.path[-1]] = v
        try:
            scenarios.append(build_scenario(cfg.with_data(data), check=False))
        except (ConfigError, DataError) as exc:
            raise _rejected(p, float(v), exc, cfg) from None
    done = 0
    for i, sc in enumerate(scenarios):
        runs: list[tuple[int, Model, float]] = []
        for d, values in enumerate(sets):
            try:
                model, scale = sc.model_for(values) if values else (sc.model, 1.0)
            except (ConfigError, DataError) as exc:
                if d == 0:
                    raise _rejected(p, float(numbers[i]), exc, cfg) from None
                continue
            runs.append((d, model, scale))
        if i == 0:
            m0 = runs[0][1]
            check_time_step(modal_analysis(m0).frequencies_hz, m0.dt, band_upper_hz(sc),
                            integrator=m0.integrator)  # fmt: skip
        solver = sc.solver()
        batch = []
        for d, model, scale in runs:
            if model is sc.model:
                record(i, d, sc, solver.run(load_scale=scale))
            elif _same_structure(solver, model):
                batch.append((d, model, scale))
            else:
                own = build_scenario(sc.config, params=sets[d], check=False)
                record(i, d, own, own.solver().run(load_scale=scale))
        chunk = _threads()
        for start in range(0, len(batch), chunk):
            part = batch[start : start + chunk]
            results = solver.run_batch([m for _, m, _ in part], load_scales=[s for *_, s in part])
            for (d, _, _), res in zip(part, results, strict=True):
                record(i, d, sc, res)
        done += len(sets)
        bar.update(done, f"{sum(s != 'ok' for s in status)} failed")


def _threads() -> int:
    try:
        import numba

        return max(1, int(numba.get_num_threads()))
    except Exception:  # noqa: BLE001 - numba missing or disabled: one set per call
        return 1


# -- outputs ---------------------------------------------------------------------------------
def sweep_csv(r: SweepResult) -> str:
    """``sweep.csv``: the parameter, ``<sensor>_rms_<unit>`` per sensor (with a 95 % band:
    then ``<sensor>_lo``, ``<sensor>_hi`` after it, and ``draws_ok``), status, message."""
    import pandas as pd

    cols: dict[str, Any] = {r.param.name: r.values}
    for j, (s, u) in enumerate(zip(r.sensors, r.units, strict=True)):
        cols[f"{s}_rms_{u.replace('/', '_')}"] = r.rms[:, j]
        if r.lo is not None and r.hi is not None:
            cols[f"{s}_lo"] = r.lo[:, j]
            cols[f"{s}_hi"] = r.hi[:, j]
    if r.lo is not None:
        cols["draws_ok"] = r.n_draws
    cols["status"] = r.status
    cols["message"] = r.messages
    buf = io.StringIO()
    pd.DataFrame(cols).to_csv(buf, index=False, float_format="%.9g")
    return buf.getvalue()


__all__ = ["SweepResult", "sweep", "sweep_csv"]
