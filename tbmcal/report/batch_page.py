"""The report of a batch directory: parameter drift, the summary per log and the run list
(each run's own report rendered and linked)."""

from __future__ import annotations

import html
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from ..rundir_schema import FIT_JSON
from . import format as fm
from .builder import Builder, short_sha
from .freshness import cached_png, report_is_current
from .rundir import RunData

# summary.csv columns the batch report leaves to the CSV (bookkeeping, not results)
SUMMARY_HIDDEN = ("result", "log_time_source", "run_dir")
# summary.csv columns the page shows first (then the calibrated values, the errors and the
# rest) and last (the file's hash and a failure's reason: long, read only when needed)
SUMMARY_FIRST = ("file", "log_time", "status", "verdict", "objective")
SUMMARY_LAST = ("reason", "sha256")


def _reference_notices(b: Builder, d: pd.DataFrame, s: pd.DataFrame | None) -> None:
    """Which log drift is measured against and why (summary.csv ``role``), and the changes
    drift.csv could not judge (``assessable`` false: a parameter a fit does not determine)."""
    if s is not None and "role" in s.columns:
        for r in s.to_dict(orient="records"):
            role = str(r.get("role") or "")
            at = role.find("drift reference")  # last in the role, with why in parentheses
            if at >= 0:
                why = role[at + len("drift reference") :].strip()
                why = why[1:-1] if why.startswith("(") and why.endswith(")") else why
                b.add(fm.Notice("info", f"Drift reference: {r.get('file')}.", f" {why}"))
    if "assessable" in d.columns:
        na = d[~d["assessable"].astype(str).str.lower().isin(["1", "true", "yes"])]
        if len(na):
            b.add(
                fm.Notice(
                    "warning",
                    f"{len(na)} change(s) not assessable.",
                    " The parameter is not determined by one of the two fits, so its change "
                    "is not judged as drift.",
                    tuple(
                        f"{r.get('log')}: {r.get('parameter')}: {r.get('note')}"
                        for r in na.to_dict(orient="records")
                    ),  # fmt: skip
                )
            )


def _truthy(col: pd.Series) -> pd.Series:
    return col.astype(str).str.lower().isin(["1", "true", "yes"])


def _num(v: Any) -> float | None:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def change_text(change_pct: Any, z: Any) -> str:
    """A drift row's change as the page says it: ``−25.0 %, z = −8.1`` (z "–" when the change
    is not judged)."""
    c, zz = _num(change_pct), _num(z)
    if c is None:
        return "–"
    return f"{c:+.1f} %".replace("-", "−") + (
        f", z = {zz:+.1f}".replace("-", "−") if zz is not None else ""
    )


def batch_units(run: RunData) -> dict[str, str]:
    """Each calibrated parameter's unit, from the first run directory's fit.json that has
    one (a batch of one config: the same for every log)."""
    import json

    from .result_tables import parameter_unit

    for rd in run.runs:
        try:
            fit = json.loads((rd / FIT_JSON).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        params = fit.get("parameters") if isinstance(fit, dict) else None
        if params:
            return {n: parameter_unit(n, p) for n, p in params.items()}
    return {}


def _counts(run: RunData) -> str:
    """What the folder holds, in counts that add up: logs by status, run directories."""
    s = run.summary
    n_runs = f"{len(run.runs)} run director{'y' if len(run.runs) == 1 else 'ies'}"
    if s is None or "status" not in s:
        return f" {n_runs}."
    by = s["status"].astype(str).value_counts().to_dict()
    parts = ", ".join(f"{n} {k}" for k, n in by.items())
    verdicts = s.get("verdict", pd.Series(dtype=str)).fillna("").astype(str)
    vs = ", ".join(f"{n} {k}" for k, n in verdicts[verdicts != ""].value_counts().items())
    no_dir = len(s) - len(run.runs)
    why = f" ({no_dir} log(s) without one: they failed before a fit started)" if no_dir > 0 else ""
    return (
        f" {len(s)} logs ({parts}){'; verdicts: ' + vs if vs else ''}; {n_runs}{why}. "
        "Tables (both on this page, below): summary.csv (one row per log), drift.csv (one row "
        "per log and parameter)."
    )


def summary_columns(s: pd.DataFrame, parameters: list[str]) -> list[str]:
    """summary.csv's columns in the page's order: file, time, status, verdict, objective, the
    calibrated values, the errors, the rest, and last the reason and the sha256."""
    cols = [c for c in s.columns if c not in SUMMARY_HIDDEN]
    first = [c for c in SUMMARY_FIRST if c in cols]
    last = [c for c in SUMMARY_LAST if c in cols]
    values = [c for c in parameters if c in cols and c not in first + last]
    errors = [c for c in cols if c.startswith("error_") and c not in first + last + values]
    rest = [c for c in cols if c not in first + last + values + errors]
    return first + values + errors + rest + last


def _drift_table(b: Builder, d: pd.DataFrame, units: dict[str, str]) -> None:
    """drift.csv as it is: one row per log and parameter (the lead table's cells, long form),
    flagged rows highlighted."""
    flagged = _truthy(d["flagged"]) if "flagged" in d else pd.Series(False, index=d.index)
    cols = ["log", "parameter", "unit", "value", "95 % interval", "reference", "change (%)",
            "z", "flagged"]  # fmt: skip
    extra = [c for c in ("interval_source", "note") if c in d.columns]
    cols += ["interval from" if c == "interval_source" else c for c in extra]
    rows, bad = [], set()
    for i, (k, r) in enumerate(d.iterrows()):
        lo, hi = _num(r.get("lower")), _num(r.get("upper"))
        interval = "–" if lo is None or hi is None else f"[{fm.fmt_num(lo)}, {fm.fmt_num(hi)}]"
        change, z = _num(r.get("change_pct")), _num(r.get("z"))
        flag = bool(flagged[k])
        if flag:
            bad.add(i)
        cells = [
            str(r.get("log")),
            str(r.get("parameter")),
            fm.fmt_unit(units.get(str(r.get("parameter")), "")) or "-",
            fm.fmt_num(r.get("value")),
            interval,
            fm.fmt_num(r.get("reference")),
            "–" if change is None else f"{change:+.1f}".replace("-", "−"),
            "–" if z is None else f"{z:+.2g}".replace("-", "−"),
            "⚑ yes" if flag else "no",
        ]
        for c in extra:
            v = r.get(c)
            cells.append("" if v is None or (isinstance(v, float) and math.isnan(v)) else str(v))
        rows.append(tuple(cells))
    b.add(fm.Table(tuple(cols), tuple(rows), "lll" + "rrrrrl" + "l" * len(extra),
                   "drift.csv: each log's calibrated value of each parameter with its 95 % "
                   "interval, the reference log's value, the change against it (%) and z (the "
                   "change over the combined standard deviation of both fits); highlighted: "
                   "flagged as drift.", frozenset(bad)))  # fmt: skip


def _lead_table(b: Builder, d: pd.DataFrame, s: pd.DataFrame | None, units: dict) -> None:
    """One row per log: time, verdict, and per parameter its value with the 95 % interval and
    its change against the reference with z; the reference marked, flagged rows highlighted."""
    params = list(dict.fromkeys(d["parameter"]))
    if s is not None and not {"file", "status"} <= set(s.columns):
        s = None  # (a summary.csv of another layout: the drift rows alone)
    flagged = _truthy(d["flagged"]) if "flagged" in d else pd.Series(False, index=d.index)
    by_time = d.sort_values("log_time", kind="stable") if "log_time" in d else d
    logs = list(dict.fromkeys(by_time["log"]))
    if s is not None and {"file", "log_time"} <= set(s.columns):  # the failed ones too
        order = s.sort_values("log_time", kind="stable")["file"].astype(str).tolist()
        logs = order + [lg for lg in logs if lg not in order]
    status = {} if s is None else dict(zip(s["file"].astype(str), s["status"].astype(str),
                                           strict=False))  # fmt: skip
    verdict = {} if s is None or "verdict" not in s else dict(
        zip(s["file"].astype(str), s["verdict"].fillna("").astype(str), strict=False))  # fmt: skip
    times = {} if s is None else dict(zip(s["file"].astype(str), s["log_time"].astype(str),
                                          strict=False))  # fmt: skip
    rows, bad = [], set()
    for i, lg in enumerate(logs):
        rd = d[d["log"] == lg]
        is_ref = (
            bool(rd["note"].astype(str).eq("the drift reference").any()) if "note" in rd else False
        )
        name = fm.RawHTML(
            f'{html.escape(lg)} <span class="tag ref">reference</span>', f"{lg} (reference)"
        ) if is_ref else lg  # fmt: skip
        t = str(times.get(lg) or (rd["log_time"].iloc[0] if len(rd) and "log_time" in rd else "–"))
        v = verdict.get(lg) or (str(rd["verdict"].iloc[0]) if len(rd) and "verdict" in rd else "")
        st = status.get(lg, "ok")
        cells: list[Any] = [name, t.replace("T", " ")[:16], v or st]
        for p in params:
            r = rd[rd["parameter"] == p]
            if not len(r):
                cells.append("–")
                continue
            r0 = r.iloc[0]
            value, interval = fm.interval_text(r0["value"], r0.get("lower"), r0.get("upper"))
            if _num(r0.get("lower")) is None:
                interval = ""
            if is_ref:
                change = "reference"
            else:
                mark = "⚑ " if bool(flagged[r.index[0]]) else ""
                change = mark + change_text(r0.get("change_pct"), r0.get("z"))
            cells.append(fm.RawHTML(
                f'<b>{html.escape(value)}</b> <small>{html.escape(interval)}</small><br>'
                f'<span class="change">{html.escape(change)}</span>',
                f"{value} {interval}; {change}",
            ))  # fmt: skip
            if bool(flagged[r.index[0]]):
                bad.add(i)
        rows.append(tuple(cells))
    cols = ["log", "log time", "verdict"]
    for p in params:
        unit = fm.fmt_unit(units.get(p, ""))
        cols.append(f"{p} ({unit})" if unit and unit != "-" else p)
    b.add(
        fm.Table(
            tuple(cols),
            tuple(rows),
            "lll" + "r" * len(params),
            "Each log's calibrated values (bold) with their 95 % intervals, and below them the "
            "change against the "
            "reference log (z: the change over the combined standard deviation of both fits); "
            "⚑ and highlighted rows: flagged as drift. A log that failed has no values (its "
            "reason is in summary.csv).",
            frozenset(bad),
            css_class="batch",
        )
    )


def add_batch(b: Builder, run: RunData, render_run: Callable[[Path], str] | None) -> None:
    """The batch page; render_run(run_dir) renders a run's own report and returns its status
    (None: the runs are listed with the status in their fit.json, not rendered or linked)."""
    b.add(fm.Notice("info", "Batch directory.", _counts(run)))
    units = batch_units(run)
    for p in run.problems:
        b.add(fm.Notice("warning", "A file could not be read.", f" {p}"))
    b.warnings.extend(run.problems)
    if run.missing:
        b.warnings.extend(f"missing {f}" for f in run.missing)
    d = run.drift
    if d is not None and {"parameter", "value", "log"} <= set(d.columns) and len(d):
        b.section("Results per log", "results")
        _lead_table(b, d, run.summary, units)
        if "flagged" in d:
            fl = d[_truthy(d["flagged"])]
            if len(fl):
                b.add(
                    fm.Notice(
                        "warning",
                        f"{len(fl)} drift value(s) flagged.",
                        "",
                        tuple(
                            f"{r.get('log')}: {r.get('parameter')} = {fm.fmt_num(r.get('value'))}"
                            f" {fm.fmt_unit(units.get(str(r.get('parameter')), ''))}".rstrip()
                            + f" (reference {fm.fmt_num(r.get('reference'))}; "
                            f"change {change_text(r.get('change_pct'), r.get('z'))})"
                            for r in fl.to_dict(orient="records")
                        ),
                    )
                )
        _reference_notices(b, d, run.summary)
        b.section("Parameter drift", "drift")
        b.figure(
            "drift",
            "Calibrated value of each parameter per log with its 95 % interval, the reference "
            "(dashed; shaded: its interval) and the flagged logs (×, with their change).",
            lambda: cached_png(run.path, "drift", "drift.csv") or _drift_png(d, units),
        )
        b.section("drift.csv", "drift-table")
        _drift_table(b, d, units)
    elif d is not None:
        b.warnings.append("drift.csv lacks parameter/value columns; drift plot skipped")
    s = run.summary
    if s is not None and len(s):
        b.section("Summary per log", "logs")
        params = [] if d is None or "parameter" not in d else list(dict.fromkeys(d["parameter"]))
        s = s[summary_columns(s, params)]
        if "sha256" in s.columns:
            s = s.assign(sha256=[short_sha(v) for v in s["sha256"]])
        b.add(
            fm.Table(
                tuple(map(str, s.columns)),
                tuple(
                    tuple(fm.fmt_num(v) if isinstance(v, float) else str(v) for v in r)
                    for r in s.itertuples(index=False)
                ),
                "".join("r" if pd.api.types.is_numeric_dtype(s[c]) else "l" for c in s.columns),
            )
        )
    if run.runs:
        b.section("Runs", "runs")
        verdicts = _verdicts(run.summary)
        rows = []
        for i, rd in enumerate(run.runs):
            status = "–"
            try:
                if render_run is not None and not report_is_current(rd):
                    b.tell(f"rendering run {i + 1}/{len(run.runs)}'s report ({rd.name})")
                    status = render_run(rd)
                else:  # unchanged since its report was rendered (a batch rerun): keep it
                    status = _fit_status(rd)
                rel = os.path.relpath(rd / "report.html", run.path)
                link = fm.Link(rel, rel) if render_run is not None else "–"
            except Exception as exc:  # noqa: BLE001 - a broken run is listed, not fatal
                b.warnings.append(f"run {rd.name}: report failed: {exc}")
                link = "–"
            rows.append((rd.name, verdicts.get(rd.name) or status, link))
        b.add(fm.Table(("run", "verdict (or status)", "report"), tuple(rows), "lll",
                       "A finished fit's verdict (good, suspect), otherwise its status (failed, "
                       "interrupted)."))  # fmt: skip


def _verdicts(s: pd.DataFrame | None) -> dict[str, str]:
    """Run directory name -> its fit's verdict, from summary.csv (a log not retried keeps the
    verdict its fit had: "skipped" is what this run did, not what the fit says)."""
    if s is None or not {"run_dir", "verdict"} <= set(s.columns):
        return {}
    out = {}
    for r in s.to_dict(orient="records"):
        v = r.get("verdict")
        if isinstance(v, str) and v:
            out[str(r.get("run_dir"))] = v
    return out


def _fit_status(rd: Path) -> str:
    """The status in a run directory's fit.json (without reading its other files); a run that
    says running while no live process holds its lock was killed: interrupted."""
    import json

    from tbmcal._lock import holder

    try:
        fit = json.loads((rd / FIT_JSON).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "unknown"
    status = str(fit.get("status") or "unknown") if isinstance(fit, dict) else "unknown"
    return "interrupted" if status == "running" and holder(rd) is None else status


def _drift_png(d: pd.DataFrame, units: dict[str, str] | None = None) -> bytes:
    from .plot_batch import drift_intervals  # imported late: it loads matplotlib

    return drift_intervals(d, units=units)
