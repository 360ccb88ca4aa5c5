"""Report sections about the run itself: status notices, the identifiability warning, the
summary table (model, data, optimizer, evaluations, times) and the verdict."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..rundir_schema import FIT_JSON, evaluations_text
from . import format as fm
from .builder import Builder, best_so_far, short_sha, utc
from .rundir import RUN_FILES, RunData, finite


def add_status_notices(b: Builder, run: RunData) -> None:
    """A notice for a running, failed, interrupted or incomplete run, and the unreadable files."""
    fit, status = run.fit, run.status
    missing = [f for f in RUN_FILES if f in run.missing]
    if status == "running":
        n, best, _ = best_so_far(run.history)
        text = f" Started {utc(fit.get('started_utc'))}; {n} evaluations so far"
        text += f", best objective {fm.fmt_num(best)}." if best is not None else "."
        text += " This report shows what is on disk now; render it again for the final result."
        b.add(fm.Notice("progress", "Fit in progress — results are not final.", text))
    elif status == "failed":
        msg = fit.get("message") or "no message recorded"
        items = tuple(f"missing: {f}" for f in missing)
        b.add(fm.Notice("error", "The fit failed.", f" {msg}", items))
    elif status == "interrupted" and run.killed:  # fit.json says running, nobody holds the lock
        n, best, _ = best_so_far(run.history)
        who = run.stale_lock or {}
        text = f" Started {utc(fit.get('started_utc'))}; the process"
        text += f" (pid {who['pid']})" if who.get("pid") else ""
        text += f" stopped without finishing (killed?) after {n} evaluations"
        text += f", best objective {fm.fmt_num(best)}." if best is not None else "."
        text += " Nothing finished is lost: rerun tbmcal fit with --resume to continue."
        items = tuple(f"missing: {f}" for f in missing if f != FIT_JSON)
        b.add(fm.Notice("warning", "The fit was interrupted (its process is gone).", text, items))
    elif status == "interrupted":
        msg = fit.get("message") or "interrupted"
        items = tuple(f"missing: {f}" for f in missing)
        b.add(
            fm.Notice(
                "warning",
                "The fit was interrupted; results are the best point so far.",
                f" {msg}",
                items,
            )
        )
    elif status == "unknown":
        items = tuple(f"missing: {f}" for f in missing)
        b.add(
            fm.Notice(
                "error",
                "No readable fit.json: this is not a (complete) run directory.",
                f" {run.path}",
                items,
            )
        )
    elif missing:
        b.add(
            fm.Notice(
                "warning",
                "Some output files are missing; their sections are skipped.",
                "",
                tuple(f"missing: {f}" for f in missing),
            )
        )
    for p in run.problems:
        b.add(fm.Notice("warning", "A file could not be read.", f" {p}"))
    if status not in ("unknown", "running") and not run.killed and missing:
        b.warnings.extend(f"missing {f}" for f in missing)
    b.warnings.extend(run.problems)


def add_identifiability_notice(b: Builder, run: RunData) -> None:
    """fit.json's identifiability warning: undetermined parameters and those at a bound."""
    ident = run.fit.get("identifiability") or {}
    items = []
    warning = ident.get("warning") or ""
    if ident.get("undetermined") and "not determined" not in warning:
        items.append("not determined by the data: " + ", ".join(ident["undetermined"]))
    if ident.get("at_bound"):
        items.append("at a bound of the search range: " + ", ".join(ident["at_bound"]))
    if warning or items:
        b.add(
            fm.Notice(
                "warning",
                "Identifiability warning.",
                f" {warning}" if warning else "",
                tuple(items),
            )
        )
        b.warnings.append("identifiability: " + "; ".join([warning, *items]).strip("; "))


def add_summary(b: Builder, run: RunData) -> None:
    """The summary table: status, model, data, targets, optimizer, evaluations, times."""
    fit = run.fit
    b.section("Summary", "summary")
    rows: list[tuple[str, str]] = []
    msg = fit.get("message")
    rows.append(("status", run.status + (f" — {msg}" if msg else "")))
    if "success" in fit:
        rows.append(("optimizer converged", "yes" if fit["success"] else "no"))
    model = fit.get("model") or {}
    if model:
        kind = f"template {model['template']}" if model.get("template") else "explicit model"
        rows.append(
            (
                "model",
                f"{kind}, {model.get('dofs', '–')} DOFs, dt = {fm.fmt_num(model.get('dt'))} s",
            )
        )
        integ = model.get("integrator") or {}
        if integ.get("integrator") == "exact":
            n = integ.get("input_substeps") or 1
            rows.append(("integrator", f"exact (first-order hold, no period error); loads "
                         f"integrated at {fm.fmt_num(1e3 * integ.get('input_step_s', 0))} ms "
                         f"({n} per model step)"))  # fmt: skip
        elif integ.get("integrator") == "newmark":
            beta, gamma = fm.fmt_num(integ.get("beta")), fm.fmt_num(integ.get("gamma"))
            rows.append(("integrator", f"newmark (β = {beta}, γ = {gamma}; period error "
                         "(ω·dt)²/12)"))  # fmt: skip
    meas = fit.get("measurement")
    if meas:
        for m in meas:
            seg = m.get("segment_s") or [None, None]
            a, e = finite(seg[0]), finite(seg[1])
            segtxt = (
                f"segment {fm.fmt_num(a)}–{fm.fmt_num(e)} s ({fm.fmt_num(e - a)} s)"
                if a is not None and e is not None
                else "whole record"
            )
            rows.append(("data", _relative(m.get("file"), fit.get("config"))))
            rows.append(
                (
                    "data details",
                    f"sha256 {short_sha(m.get('sha256'))}, {segtxt}, "
                    f"{fm.fmt_num(m.get('sample_rate_hz'))} Hz",
                )
            )
    elif isinstance(meas, list):
        rows.append(("data", "published target values (no measurement log)"))
    elif fit.get("measurement_sha256"):
        rows.append(("data sha256", ", ".join(short_sha(s) for s in fit["measurement_sha256"])))
    if fit.get("metric"):
        rows.append(
            (
                "targets",
                f"metric {fit['metric']}, error {fit.get('error', '–')}, "
                f"units {fm.fmt_unit(run.units)}",
            )
        )
    opt = fit.get("optimizer")
    if isinstance(opt, dict) and opt:
        settings = ", ".join(f"{k}={v}" for k, v in opt.items() if k != "name" and v is not None)
        rows.append(("optimizer", f"{opt.get('name', '–')} ({settings})"))
    if "nfev" in fit:
        ev = evaluations_text(fit)
        if fit.get("evaluations_this_run") not in (None, fit["nfev"]):
            ev += f" ({fit['evaluations_this_run']} of the target's this run)"
        ev += f", {fit.get('nit', '–')} iterations, seed {fit.get('seed', '–')}"
        rows.append(("evaluations", ev))
    elif run.history is not None:
        n, best, _ = best_so_far(run.history)
        rows.append(("evaluations so far", f"{n} (best objective {fm.fmt_num(best)})"))
    if "wall_time_s" in fit:
        rows.append(("wall time", fm.fmt_duration(fit["wall_time_s"]) + " (start to end of the "
                     "fit: includes reading the data and, in a fresh process, the one-time "
                     "numba compile of the kernels)"))  # fmt: skip
    ob, oa = finite(fit.get("objective_before")), finite(fit.get("objective_after"))
    if ob is not None or oa is not None:
        change = f" ({100 * (oa - ob) / ob:+.1f} %)" if ob and oa is not None else ""
        rows.append(("objective before → after",
                     f"{fm.fmt_num(ob)} → {fm.fmt_num(oa)}{change} (before: the model at the "
                     "config's own values; after: calibrated)"))  # fmt: skip
    if fit.get("config") or fit.get("config_sha256"):
        rows.append(
            (
                "config",
                f"{Path(str(fit.get('config') or '–')).name} "
                f"(sha256 {short_sha(fit.get('config_sha256'))})",
            )
        )
    rows.append(
        ("started / finished", f"{utc(fit.get('started_utc'))} / {utc(fit.get('finished_utc'))}")
    )
    rows.append(("tbmcal version", str(fit.get("tbmcal_version", "–"))))
    rows.append(("run directory", str(run.path)))
    b.add(fm.kv_table(rows))


def add_verdict(b: Builder, run: RunData) -> None:
    """The verdict (good | suspect, reasons) and the measured vs model modes table."""
    v = run.fit.get("verdict") or {}
    if not v:
        return
    b.section("Verdict", "verdict")
    if v.get("status") == "suspect":
        b.add(fm.Notice("warning", "Verdict: suspect — the fit is probably wrong", "",
                        tuple(v.get("reasons") or ())))  # fmt: skip
    else:
        floor = v.get("noise_floor")
        extra = f" (noise floor of the objective {fm.fmt_num(floor)})" if floor else ""
        b.add(fm.Para(f"Verdict: good — no check found a sign of a wrong fit{extra}."))
    for note in v.get("notes") or ():
        b.add(fm.Para(f"Checked: {note}."))
    modes = v.get("modes") or []
    if modes:
        rows, flagged = [], set()
        for i, m in enumerate(modes):
            share = _pct_or_none(m.get("power_share", m.get("predicted_share")))
            rows.append((m.get("pairing", "paired"), fm.fmt_num(m.get("measured_hz")),
                         fm.fmt_num(_pct_or_none(m.get("damping_ratio")), 3),
                         fm.fmt_num(m.get("quality"), 3), str(m.get("model_mode") or "–"),
                         fm.fmt_num(m.get("model_hz")), fm.fmt_pct(m.get("error_pct")),
                         _mac_text(m.get("mac")), fm.fmt_num(share, 3)))  # fmt: skip
            if m.get("pairing", "paired") != "paired":
                flagged.add(i)
        b.add(fm.Table(
            ("pairing", "measured f (Hz)", "ζ (%)", "quality", "model mode", "model f (Hz)",
             "frequency error (%)", "MAC", "power share (%)"),
            tuple(rows), "lrrrrrrrr",
            "Measured vs model modes: each measured mode paired with a model mode where "
            "frequency and MAC say they belong together (after the fit); unmodelled: a measured "
            "mode the model does not have; not measured: a model mode in the band the logs do "
            "not show. Power share: of the measured power (measured modes) or of the model's "
            "simulated response (model modes).",
            frozenset(flagged),
        ))  # fmt: skip


def _relative(file: Any, config: Any) -> str:
    """A data file's path as seen from the config's folder (how the config names it), or as
    recorded when there is no config or it is on another drive."""
    if not file:
        return "–"
    if not config:
        return str(file)
    try:
        rel = os.path.relpath(Path(str(file)), Path(str(config)).resolve().parent)
    except ValueError:
        return str(file)
    return f"{rel} (from the config's folder)"


def _mac_text(v: Any) -> str:
    """A MAC with three decimals (0.998, 1.000: not "1", which reads as an index)."""
    x = finite(v)
    return "–" if x is None else f"{x:.3f}"


def _pct_or_none(v: Any) -> float | None:
    return None if v is None else 100.0 * float(v)
