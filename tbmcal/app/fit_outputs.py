"""What a fit writes: calibrated.yaml (the config with the calibrated values), errors.csv/.md,
signals.csv and fit.json, each atomically."""

from __future__ import annotations

import copy
import io
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from .._io import atomic_write_text, json_default
from ..calibration.objective import Objective
from ..config import Config, dump_yaml
from ..model import values as model_values
from ..rundir_schema import (
    CALIBRATED_YAML,
    ERRORS_CSV,
    ERRORS_MD,
    FIT_JSON,
    SIGNALS_CSV,
    FitRecord,
    errors_columns,
)
from .fit_problem import Problem
from .scenario import set_load_levels

if TYPE_CHECKING:
    from .fit_post import BestPoint


def parameter_units(problem: Problem) -> dict[str, str]:
    """Each calibrated parameter's unit as the config gives its values: the model's (SI: N/m,
    kg, ...) or the key's suffix (``impact_axial_kn``: kN); that of the first name it drives."""
    sc = problem.scenarios[0]
    known = model_values.names(sc.model, sc.level_names())
    out = {}
    for name in problem.space.names:
        first = (list(problem.space[name].targets_names) or [name])[0]
        v = known.get(first) or known.get(name)
        unit = v.unit if v is not None else model_values.suffix_unit(first)
        out[name] = unit if unit and unit != "-" else model_values.suffix_unit(first)
    return out


def error_table(problem: Problem, before: Any, after: Any) -> pd.DataFrame:
    obj = problem.objective
    kind = obj.targets.kind
    kinds = getattr(obj, "kinds", None)  # published targets: rms, ratio, mode per row
    rows = []
    for i, label in enumerate(obj.labels):
        sensor, _, feature = label.partition("[") if kinds is None else (label, "", "")
        row = {"sensor": sensor}
        if feature:
            row[kind.feature_column] = feature.rstrip("]")
        item = kinds[i] if kinds is not None else "rms"
        scale = kind.unit_scale(item, problem.unit_factor)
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
        if kinds is not None:  # each row its own unit
            row["units"] = {"rms": problem.unit, "ratio": "ratio", "mode": "Hz"}[item]
        rows.append(row)
    feature = (kind.feature_column if kinds is None and any("[" in label for label in obj.labels)
               else None)  # fmt: skip
    return pd.DataFrame(rows, columns=errors_columns(feature, after.mac is not None))


def signals_frame(problem: Problem, best: BestPoint) -> pd.DataFrame:
    """The compared signals (SI) before and after: time_s, then per sensor ``<sensor>.measured``
    (absent for published values), ``<sensor>.before`` and ``<sensor>.after``; with several
    conditions, one block of rows per condition with a ``condition`` column. The best point's
    signals as simulated once (:func:`tbmcal.app.fit_post.evaluate_best`)."""
    obj = problem.objective
    frames = []
    for c, pair in zip(obj.conditions, best.pairs, strict=True):
        if not c.solver.loads:  # metric modal without an excitation: nothing to simulate
            continue
        # (a condition whose simulation raised: again here, to raise its error)
        before, after = pair if pair is not None else Objective.signals(c, [{}, best.targets])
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
    """The config with the calibrated ``values`` (parameter -> value, SI) in place, each tie's
    names set (and file paths valid from run_dir)."""
    cfg = problem.config
    data = copy.deepcopy(dict(cfg.data))
    targets = problem.space.expand(values)
    sc = problem.scenarios[0]
    levels = {n: targets.pop(n) for n in sc.level_names() if n in targets}
    set_load_levels(data, levels)  # each actuator_impacts entry's axial_kn / horizontal_kn
    model_values.write_config(data, targets, sc.model)
    _rebase_paths(data, cfg, run_dir)
    data["calibration"] = dict(calibration)
    return data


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


def record_failure(run_dir: Path, exc: BaseException) -> None:
    """fit.json of a fit that stopped on an error (a full disk, an unwritable file): status
    failed and the reason, so it is not left saying running. Best effort: when even that cannot
    be written (the disk is full), fit.json is rewritten in place, where its blocks already
    are."""
    path = run_dir / FIT_JSON
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        state = {}
    if not isinstance(state, dict) or state.get("status") != "running":
        return
    state.update(status="failed", ok=False,
                 message=f"stopped on an error: {' '.join(str(exc).split())[:300]}")  # fmt: skip
    text = json.dumps(state, indent=2, default=json_default)
    try:
        atomic_write_text(path, text)
    except OSError:
        try:
            with open(path, "r+", encoding="utf-8") as f:
                f.write(text)
                f.truncate()
        except OSError:
            pass


def write_outputs(
    problem: Problem, run_dir: Path, summary: FitRecord, errors: pd.DataFrame, best: BestPoint
) -> None:
    """Write errors.csv/.md, calibrated.yaml (not for a failed fit), signals.csv, frf.csv and
    mac.csv (where the logs give them) and fit.json, each atomically, from the best point as
    evaluated once."""
    values = {k: v["value"] for k, v in summary["parameters"].items()}
    cal = calibrated_config(problem, values, run_dir, _calibration_block(summary))
    params = summary["parameters"]
    buf = io.StringIO()
    errors.to_csv(buf, index=False, float_format="%.6g")
    atomic_write_text(run_dir / ERRORS_CSV, buf.getvalue())
    atomic_write_text(
        run_dir / ERRORS_MD, _markdown(errors, f"Errors: {problem.config.name}", params)
    )
    if summary["status"] == "failed":  # no calibrated values to use: no calibrated.yaml
        (run_dir / CALIBRATED_YAML).unlink(missing_ok=True)
    else:
        atomic_write_text(run_dir / CALIBRATED_YAML, dump_yaml(cal))
    buf = io.StringIO()
    signals_frame(problem, best).to_csv(buf, index=False, float_format="%.7g")
    atomic_write_text(run_dir / SIGNALS_CSV, buf.getvalue())
    if summary["status"] != "failed":
        from .fit_spectra import write_spectra

        write_spectra(problem, run_dir, best.targets, best.model)
    atomic_write_text(
        run_dir / FIT_JSON, json.dumps(summary, indent=2, default=json_default, allow_nan=True)
    )


def _calibration_block(summary: FitRecord) -> dict[str, Any]:
    """calibrated.yaml's ``calibration`` section: what fit.json says of the calibrated values
    (status, objectives, values, errors, provenance, verdict, intervals)."""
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
    return json.loads(json.dumps(calibration, default=json_default))
