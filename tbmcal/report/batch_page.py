"""The report of a batch directory: parameter drift, the summary per log and the run list
(each run's own report rendered and linked)."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from ..rundir_schema import FIT_JSON
from . import format as fm
from .builder import Builder, short_sha
from .freshness import cached_png, report_is_current
from .rundir import RunData

# summary.csv columns the batch report leaves to the CSV (bookkeeping, not results)
SUMMARY_HIDDEN = ("result", "log_time_source", "run_dir")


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


def add_batch(b: Builder, run: RunData, render_run: Callable[[Path], str] | None) -> None:
    """The batch page; render_run(run_dir) renders a run's own report and returns its status
    (None: the runs are listed with the status in their fit.json, not rendered or linked)."""
    b.add(
        fm.Notice(
            "info",
            "Batch directory.",
            f" {len(run.runs)} run directories; summary.csv and drift.csv below.",
        )
    )
    for p in run.problems:
        b.add(fm.Notice("warning", "A file could not be read.", f" {p}"))
    b.warnings.extend(run.problems)
    if run.missing:
        b.warnings.extend(f"missing {f}" for f in run.missing)
    d = run.drift
    if d is not None and {"parameter", "value"} <= set(d.columns) and len(d):
        b.section("Parameter drift", "drift")
        b.figure(
            "drift",
            "Calibrated value of each parameter per log with its 95 % interval, the reference "
            "(dashed; shaded: its interval) and the flagged logs (×).",
            lambda: cached_png(run.path, "drift", "drift.csv") or _drift_png(d),
        )
        if "flagged" in d:
            fl = d[d["flagged"].astype(str).str.lower().isin(["1", "true", "yes"])]
            if len(fl):
                b.add(
                    fm.Notice(
                        "warning",
                        f"{len(fl)} drift value(s) flagged.",
                        "",
                        tuple(
                            f"{r.get('log')}: {r.get('parameter')} = {fm.fmt_num(r.get('value'))}"
                            for r in fl.to_dict(orient="records")
                        ),
                    )
                )
        _reference_notices(b, d, run.summary)
    elif d is not None:
        b.warnings.append("drift.csv lacks parameter/value columns; drift plot skipped")
    s = run.summary
    if s is not None and len(s):
        b.section("Summary per log", "logs")
        s = s.drop(columns=[c for c in SUMMARY_HIDDEN if c in s.columns])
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
            rows.append((rd.name, status, link))
        b.add(fm.Table(("run", "status", "report"), tuple(rows), "lll"))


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


def _drift_png(d: pd.DataFrame) -> bytes:
    from .plot_batch import drift_intervals  # imported late: it loads matplotlib

    return drift_intervals(d)
