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
identifiability ``unit_std``, as drift uses them: :func:`tbmcal.batch.parameter_sigma`), in
log space for a log-scale parameter, correlated by ``identifiability.correlation`` when
fit.json has it, clipped into the bounds; a parameter without a std stays at its value — and
run with every value through the same batch evaluation. When the run directory holds the
fit's MCMC samples (``mcmc_state.npz`` and fit.json ``uncertainty.mcmc``), the sets are picked
from the posterior samples after burn-in instead (:func:`mcmc_parameters`). The band is the
2.5 and 97.5 percentiles of the draws' RMS (``<sensor>_lo``, ``<sensor>_hi`` in sweep.csv,
shaded in sweep.png; the line stays the calibrated values' RMS). ``seed`` makes the draws
repeatable.
"""

from __future__ import annotations

import copy
import io
import json
import math
import re
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._io import atomic_write_bytes, atomic_write_text
from ._progress import Progress
from ._validate import nearest
from .api import band_upper_hz
from .config import Config, Scenario, build_scenario, load_config
from .exceptions import ConfigError, DataError, TbmcalWarning
from .model import Model, modal_analysis
from .simulation import SimulationResult, check_time_step

UNITS = {"acceleration": "m/s2", "velocity": "m/s", "displacement": "m"}
PLOT_UNITS = {"m/s2": "m/s²", "m/s": "m/s", "m": "m"}

#: numeric keys of the cutterhead_loads generator (docs/templates.md), by mode
GENERATOR_COMMON = (
    "penetration_mm",
    "rpm",
    "seed",
    "motors",
    "ring_teeth",
    "pinion_teeth",
    "reducer_ratio",
    "gear_efficiency",
    "motor_ripple",
    "load_scale",
    "ramp_s",
)
GENERATOR_MODE = {
    "cutters": (
        "fluctuation",
        "face_offset_m",
        "rock.ucs_mpa",
        "rock.tensile_mpa",
        "cutter.radius_m",
        "cutter.tip_width_m",
        "cutter.spacing_m",
        "cutter.c",
        "cutter.psi",
        "layout.count",
        "layout.face_radius_m",
        "layout.arms",
        "layout.twist_deg",
        "impacts.rate_hz",
        "impacts.factor",
        "impacts.duration_s",
        "composite.interface_m",
        "composite.soft_share",
        "composite.direction_deg",
        "composite.soft_ucs_mpa",
        "composite.soft_tensile_mpa",
        "composite.hard_coefficient",
    ),
    "statistical": (
        "periodic_share",
        "fluctuation.torque",
        "fluctuation.axial",
        "torque_law.a_knm",
        "torque_law.b_knm",
        "rms.torque_knm",
        "rms.axial_kn",
        "rms.lateral_kn",
        "rms.vertical_kn",
        "rms.overturning_y_knm",
        "rms.overturning_x_knm",
    ),
}
INTEGER_KEYS = {"seed", "motors", "ring_teeth", "pinion_teeth", "count", "arms"}
_EXPLICIT = re.compile(r"^excitation\[(\d+)\]\.(.+)$")


# -- naming ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepParam:
    """A resolved ``--param``: what it sets and its unit.

    ``kind`` is ``"model"`` (a model value or template parameter, set like ``--params``) or
    ``"load"`` (key ``path`` of excitation entry ``entry``); ``key`` is its config key path.
    """

    name: str
    kind: str
    key: str
    unit: str
    entry: int | None = None
    path: tuple[str, ...] = ()
    integer: bool = False


def parse_values(text: str | Sequence[float]) -> list[float]:
    """``"V1,V2,..."`` → floats; ConfigError naming ``--values`` for an empty list, an empty
    item or a non-numeric / non-finite one."""
    if not isinstance(text, str):
        items = list(text)
    else:
        items = [s.strip() for s in text.split(",")]
        if not text.strip():
            raise ConfigError(
                "expected a comma-separated list of numbers, found ''", key="--values"
            )
    if not items:
        raise ConfigError("expected at least one value", key="--values")
    out = []
    for i, s in enumerate(items):
        if isinstance(s, str) and not s:
            raise ConfigError(f"item {i + 1} of {text!r} is empty", key="--values")
        try:
            x = float(s)
        except (TypeError, ValueError):
            raise ConfigError(
                f"expected a number, found {s!r} (item {i + 1})", key="--values"
            ) from None
        if not math.isfinite(x):
            raise ConfigError(f"expected a finite number, found {s!r}", key="--values")
        out.append(x)
    return out


def _entries(cfg: Config) -> list[Mapping[str, Any]]:
    entries = cfg.data.get("excitation") or []
    return [e for e in entries if isinstance(e, Mapping)] if isinstance(entries, list) else []


def _numeric_leaves(d: Mapping[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out = []
    for k, v in d.items():
        if isinstance(v, Mapping):
            out += _numeric_leaves(v, (*prefix, str(k)))
        elif isinstance(v, int | float) and not isinstance(v, bool):
            out.append((*prefix, str(k)))
    return out


def _entry_keys(e: Mapping[str, Any]) -> list[tuple[str, ...]]:
    """The numeric keys of an excitation entry: its own, plus the generator's known ones."""
    keys = _numeric_leaves({k: v for k, v in e.items() if k != "generator"})
    if e.get("generator") == "cutterhead_loads":
        mode = e.get("mode", "cutters")
        for name in GENERATOR_COMMON + GENERATOR_MODE.get(mode, ()):
            path = tuple(name.split("."))
            if path not in keys and not _blocked(e, path):
                keys.append(path)
    return keys


def _blocked(e: Mapping[str, Any], path: tuple[str, ...]) -> bool:
    """True when a parent of ``path`` in ``e`` is a non-mapping (fluctuation: 0.3 vs .axial)."""
    node: Any = e
    for part in path[:-1]:
        node = node.get(part) if isinstance(node, Mapping) else None
        if node is None:
            return False
        if not isinstance(node, Mapping):
            return True
    return isinstance(node, Mapping) and isinstance(node.get(path[-1]), Mapping)


def _unit_from_suffix(name: str) -> str:
    last = name.rsplit(".", 1)[-1]
    for suffix, unit in (
        ("_mm", "mm"),
        ("_mpa", "MPa"),
        ("_knm", "kN·m"),
        ("_kn", "kN"),
        ("_hz", "Hz"),
        ("_deg", "deg"),
        ("_m", "m"),
        ("_s", "s"),
        ("_pa", "Pa"),
    ):
        if last.endswith(suffix):
            return unit
    return {"rpm": "rev/min", "amplitude": "N or m/s²"}.get(last, "-")


def _model_unit(model: Model, name: str, template_units: Mapping[str, str]) -> str:
    if name in template_units:
        return template_units[name]
    head, _, rest = name.partition(".")
    if name == "load_scale" or name == "modal_zeta":
        return "-"
    if name == "rayleigh.alpha":
        return "1/s"
    if name == "rayleigh.beta":
        return "s"
    if rest == "mass":
        return "kg"
    if rest.startswith("inertia."):
        return "kg·m²"
    springs = {s.name: s for s in model.springs}
    if head in springs:
        rot = all(d.split(".")[1].startswith("r") for d in springs[head].gauge)
        return {
            "": "N·m/rad" if rot else "N/m",
            "k": "N·m/rad" if rot else "N/m",
            "c": "N·m·s/rad" if rot else "N·s/m",
            "backlash": "rad" if rot else "m",
        }[rest]
    return "-"


def _template_params(model: Model) -> dict[str, Any]:
    """Numeric template parameters of the model's template → their Param (empty if none)."""
    if not model.template:
        return {}
    from .model import templates

    params = templates.TEMPLATES[model.template].parameters
    return {n: p for n, p in params.items() if p.kind not in ("bool", "angles")}


def model_names(scenario: Scenario) -> list[str]:
    """The model values and numeric template parameters a sweep (or ``--params``) can set."""
    tp = _template_params(scenario.model)
    names = list(scenario.model.value_names()) + ["load_scale"] + list(tp)
    return list(dict.fromkeys(names))


def load_names(cfg: Config) -> list[str]:
    """Every explicit load parameter name, ``excitation[i].KEY``."""
    return [
        f"excitation[{i}]." + ".".join(p)
        for i, e in enumerate(_entries(cfg))
        for p in _entry_keys(e)
    ]


def resolve_param(cfg: Config, name: str, scenario: Scenario | None = None) -> SweepParam:
    """What ``name`` sets (module docstring: the naming rules); ConfigError naming ``--param``
    with the nearest valid name for an unknown or ambiguous one."""
    sc = scenario or build_scenario(cfg)
    tp = _template_params(sc.model)
    mnames = model_names(sc)
    if name in mnames:
        also = [
            f"excitation[{i}]." + ".".join(q)
            for i, e in enumerate(_entries(cfg))
            if "generator" in e
            for q in _entry_keys(e)
            if ".".join(q) == name or q[-1] == name
        ]
        if also:
            warnings.warn(
                f"'{name}' is a model parameter and also a load parameter: sweeping the "
                f"model's (give {also[0]} for the load's)",
                TbmcalWarning,
                stacklevel=2,
            )
        p = tp.get(name)
        unit = _model_unit(sc.model, name, {n: q.unit for n, q in tp.items()})
        key = f"model.parameters.{name}" if p is not None else name
        return SweepParam(name, "model", key, unit, integer=p is not None and p.kind == "int")
    entries = _entries(cfg)
    m = _EXPLICIT.match(name)
    if m:
        i, path = int(m.group(1)), tuple(m.group(2).split("."))
        if i >= len(entries):
            raise ConfigError(
                f"unknown parameter '{name}': the config has {len(entries)} excitation "
                f"entr{'y' if len(entries) == 1 else 'ies'}",
                key="--param",
                file=cfg.file,
            )
        if path in _entry_keys(entries[i]):
            return _load_param(name, i, path)
    else:
        hits = []
        for i, e in enumerate(entries):
            if "generator" not in e:
                continue
            for path in _entry_keys(e):
                if ".".join(path) == name or path[-1] == name:
                    hits.append((i, path))
        if len(hits) == 1:
            return _load_param(name, *hits[0])
        if len(hits) > 1:
            opts = ", ".join(f"excitation[{i}]." + ".".join(p) for i, p in hits)
            raise ConfigError(
                f"'{name}' is ambiguous: it is a key of several excitation entries; use one "
                f"of {opts}",
                key="--param",
                file=cfg.file,
            )
    raise ConfigError(_unknown_message(name, sc, cfg), key="--param", file=cfg.file)


def _load_param(name: str, entry: int, path: tuple[str, ...]) -> SweepParam:
    key = f"excitation[{entry}]." + ".".join(path)
    return SweepParam(
        name, "load", key, _unit_from_suffix(key), entry, path, integer=path[-1] in INTEGER_KEYS
    )


def _unknown_message(name: str, sc: Scenario, cfg: Config) -> str:
    mnames = model_names(sc)
    lnames = load_names(cfg)
    plain = [
        ".".join(p) if len(p) == 1 else p[-1]
        for e in _entries(cfg)
        if "generator" in e
        for p in _entry_keys(e)
    ]
    near = nearest(name, mnames + lnames + plain)
    head = f"unknown parameter '{name}'; " + (f"did you mean '{near}'? " if near else "")
    tp = list(_template_params(sc.model))
    springs = [s.name for s in sc.model.springs]
    bodies = [b.name for b in sc.model.bodies]

    def few(xs: list[str], n: int = 8) -> str:
        return ", ".join(xs[:n]) + (f", ... ({len(xs)} in all)" if len(xs) > n else "")

    parts = []
    if tp:
        parts.append(f"template parameters {few(tp)}")
    parts.append(f"springs {few(springs)} (or SPRING.k, .c, .backlash)")
    parts.append(f"bodies {few(bodies)} as BODY.mass, BODY.inertia.rx|ry|rz")
    parts.append("modal_zeta, rayleigh.alpha, rayleigh.beta, load_scale")
    gens = [i for i, e in enumerate(_entries(cfg)) if "generator" in e]
    if len(gens) == 1:
        keys = [".".join(p) for p in _entry_keys(_entries(cfg)[gens[0]])]
        parts.append(f"load parameters {few(keys, 12)} (or excitation[{gens[0]}].KEY)")
    elif lnames:
        parts.append(f"load parameters {few(lnames, 12)}")
    return head + "valid: " + "; ".join(parts)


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
    """Range checks for values set directly on the model (Model.with_values does none; a
    template parameter that is not also a model value is checked by the template)."""
    name = p.name
    if name not in sc.model.value_names() and name != "load_scale":
        return
    rest = name.partition(".")[2]
    if rest == "mass" or rest.startswith("inertia."):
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


#: parameter sets drawn from a fit for the prediction bands
DRAWS = 50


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
    _check_names(base, base_values, cfg)
    sets = [base_values, *samples]

    sensors = [s.name for s in base.sensors]
    units = [UNITS[s.quantity] for s in base.sensors]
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
        atomic_write_bytes(run_dir / "sweep.png", sweep_plot(result))
        result = _with_files(result, [run_dir / "sweep.csv", run_dir / "sweep.png"])
    return result


def parameter_sets(
    params: str | Path | Mapping[str, float] | None, draws: int = DRAWS, seed: int = 0
) -> tuple[dict[str, float], list[dict[str, float]], str]:
    """(calibrated values, drawn parameter sets, where from) of ``--params``: no draws unless
    it is a run directory with a fit.json (then ``draws`` sets, see :func:`draw_parameters`)."""
    if params is None:
        return {}, [], ""
    if isinstance(params, Mapping):
        return {str(k): float(v) for k, v in params.items()}, [], "mapping"
    from .api import read_params

    path = Path(params)
    values = read_params(path)
    fit_json = path / "fit.json"
    if not path.is_dir() or not fit_json.is_file():
        return values, [], str(path)
    try:
        fit_summary = json.loads(fit_json.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read {fit_json}: {exc}", key="--params") from None
    n = int(draws)
    if n < 0:
        raise ConfigError(f"expected a number >= 0, found {draws!r}", key="--draws")
    sets = mcmc_parameters(path, fit_summary, n, seed, values)
    if sets is not None:
        return values, sets, f"{path} (mcmc samples)"
    return values, draw_parameters(fit_summary, n, seed, values), str(path)


def mcmc_parameters(
    run_dir: Path,
    fit_summary: Mapping[str, Any],
    n: int = DRAWS,
    seed: int = 0,
    values: Mapping[str, float] | None = None,
) -> list[dict[str, float]] | None:
    """``n`` parameter sets picked (without replacement) from the posterior samples of the
    fit's MCMC (``mcmc_state.npz``: its chain after fit.json's ``uncertainty.mcmc.burn_in``,
    thinned by ``thin``; unit-cube points of the free parameters in fit.json's order); None
    when the run has no MCMC samples that match its fit.json."""
    info = (fit_summary.get("uncertainty") or {}).get("mcmc")
    npz = Path(run_dir) / "mcmc_state.npz"
    if not isinstance(info, Mapping) or not npz.is_file() or n <= 0:
        return None
    params = fit_summary.get("parameters") or {}
    free = [(k, q) for k, q in params.items() if not q.get("fixed")]
    try:
        with np.load(npz) as st:
            chain = np.asarray(st["chain"], dtype=float)
        steps = int(info.get("n_steps") or chain.shape[0])
        burn, thin = int(info.get("burn_in") or 0), max(1, int(info.get("thin") or 1))
        samples = chain[:steps][burn::thin].reshape(-1, chain.shape[-1])
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return None
    if samples.shape[1] != len(free) or not len(samples):
        return None
    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(len(samples), size=min(n, len(samples)), replace=False))
    base = dict(values) if values is not None else {k: float(q["value"]) for k, q in params.items()}
    out = []
    for u in samples[pick]:
        d = dict(base)
        for (name, q), ui in zip(free, np.clip(u, 0.0, 1.0), strict=True):
            lo, hi = (float(b) for b in q["bounds"])
            if q.get("scale") == "log" and lo > 0:
                d[name] = float(math.exp(math.log(lo) + ui * (math.log(hi) - math.log(lo))))
            else:
                d[name] = float(lo + ui * (hi - lo))
        out.append(d)
    return out


def draw_parameters(
    fit_summary: Mapping[str, Any],
    n: int = DRAWS,
    seed: int = 0,
    values: Mapping[str, float] | None = None,
) -> list[dict[str, float]]:
    """``n`` parameter sets from a fit summary's Gaussian: every free parameter with a std
    (:func:`tbmcal.batch.parameter_sigma`) drawn around its value (in log space for a
    log-scale one) with ``identifiability.correlation`` when present, clipped into its
    bounds; every other name of ``values`` (default: the summary's values) as it is."""
    from .batch import parameter_sigma

    params = fit_summary.get("parameters") or {}
    ident = fit_summary.get("identifiability") or {}
    unit_std = ident.get("unit_std") or {}
    base = dict(values) if values is not None else {k: float(q["value"]) for k, q in params.items()}
    names, mu, sig, logs, bounds = [], [], [], [], []
    for name, q in params.items():
        if q.get("fixed") or n <= 0:
            continue
        sigma = parameter_sigma(q, unit_std.get(name))[2]
        if not (math.isfinite(sigma) and sigma > 0):
            continue
        v = float(q["value"])
        log = q.get("scale") == "log" and v > 0
        names.append(name)
        mu.append(math.log(v) if log else v)
        sig.append(sigma)
        logs.append(log)
        bounds.append(tuple(float(b) for b in q.get("bounds") or (-np.inf, np.inf)))
    if not names:
        return []
    k = len(names)
    corr = np.eye(k)
    order = list(ident.get("parameters") or [])
    table = ident.get("correlation")
    if order and isinstance(table, list):
        idx = {nm: i for i, nm in enumerate(order)}
        for a, na in enumerate(names):
            for b, nb in enumerate(names):
                if a != b and na in idx and nb in idx:
                    try:
                        r = float(table[idx[na]][idx[nb]])
                    except (TypeError, ValueError, IndexError):
                        r = math.nan
                    corr[a, b] = r if math.isfinite(r) else 0.0
    sd = np.asarray(sig)
    w, vec = np.linalg.eigh(0.5 * (corr + corr.T) * np.outer(sd, sd))
    factor = vec * np.sqrt(np.clip(w, 0.0, None))
    z = np.random.default_rng(seed).standard_normal((n, k))
    x = np.asarray(mu) + z @ factor.T
    out = []
    for row in x:
        d = dict(base)
        for name, xi, log, (b_lo, b_hi) in zip(names, row, logs, bounds, strict=True):
            d[name] = float(min(max(math.exp(xi) if log else float(xi), b_lo), b_hi))
        out.append(d)
    return out


def _check_names(sc: Scenario, values: Mapping[str, float], cfg: Config) -> None:
    from ._validate import suggestion

    valid = set(sc.value_names())
    for name in values:
        if name not in valid:
            raise ConfigError(
                f"unknown parameter '{name}'; {suggestion(name, valid)}",
                key="--params",
                file=cfg.file,
            )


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
            check_time_step(modal_analysis(model).frequencies_hz, model.dt, band_upper_hz(base))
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
            check_time_step(modal_analysis(m0).frequencies_hz, m0.dt, band_upper_hz(sc))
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


def sweep_plot(r: SweepResult) -> bytes:
    """``sweep.png``: RMS per sensor against the value (one axis per sensor unit), with the
    95 % band shaded when there is one."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    x = np.asarray(r.values, dtype=float)
    order = np.argsort(x, kind="stable")
    groups = list(dict.fromkeys(r.units))
    fig = Figure(figsize=(9.0, 3.2 * len(groups) + 0.6), dpi=100, layout="constrained")
    axes = fig.subplots(len(groups), 1, squeeze=False)[:, 0]
    failed = x[[s != "ok" for s in r.status]]
    logx = bool(np.all(x > 0) and x.max() / x.min() >= 10)
    for ax, unit in zip(axes, groups, strict=True):
        for j, s in enumerate(r.sensors):
            if r.units[j] == unit:
                (line,) = ax.plot(x[order], r.rms[order, j], marker="o", ms=4, label=s)
                if r.lo is not None and r.hi is not None:
                    ax.fill_between(x[order], r.lo[order, j], r.hi[order, j], alpha=0.2, lw=0,
                                    color=line.get_color(),
                                    label=f"{s}: 95 % band ({r.draws} draws)")  # fmt: skip
        for k, xf in enumerate(failed):
            ax.axvline(xf, color="#d1242f", ls=":", lw=1, label="failed" if k == 0 else None)
        if logx:
            ax.set_xscale("log")
        what = {"m/s2": "RMS acceleration", "m/s": "RMS velocity", "m": "RMS displacement"}
        ax.set_ylabel(f"{what.get(unit, 'RMS')} [{PLOT_UNITS.get(unit, unit)}]")
        ax.set_xlabel(f"{r.param.name} [{r.param.unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    axes[0].set_title(f"sensor RMS against {r.param.name}")
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


__all__ = [
    "SweepParam",
    "SweepResult",
    "load_names",
    "model_names",
    "draw_parameters",
    "mcmc_parameters",
    "parameter_sets",
    "parse_values",
    "resolve_param",
    "sweep",
    "sweep_csv",
    "sweep_plot",
]
