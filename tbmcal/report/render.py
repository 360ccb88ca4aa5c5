"""Assemble a report from a run directory: read (rundir) → blocks (format) + PNGs (plots) → write.

``render_report(run_dir)`` writes ``report.html`` (one self-contained file) and ``report.md``
with its images in ``report_files/``. It renders whatever the directory holds: a finished fit,
a fit in progress (fit.json says ``running``: the convergence so far), a failed or interrupted
one (what failed, which files are missing), or a batch directory (summary.csv, drift.csv).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from tbmcal import __version__
from tbmcal._io import atomic_write_bytes, atomic_write_text
from tbmcal.exceptions import DataError

from . import format as fm
from .rundir import BATCH_FILES, RUN_FILES, RunData, finite, load_run

IMAGE_DIR = "report_files"
MAX_SIGNAL_PANELS = 12


@dataclass(frozen=True)
class ReportOutput:
    """What render_report wrote: html and markdown paths, images, run status, and warnings
    (missing or unreadable files, skipped plots, identifiability)."""

    html: Path
    markdown: Path
    images: tuple[Path, ...]
    status: str
    warnings: tuple[str, ...]

    @property
    def paths(self) -> tuple[Path, ...]:
        """Every file written."""
        return (self.html, self.markdown, *self.images)


class _Builder:
    """Collects blocks and figures; a plot that raises becomes a warning, not a failed report."""

    def __init__(self) -> None:
        self.blocks: list[fm.Block] = []
        self.nav: list[tuple[str, str]] = []
        self.warnings: list[str] = []
        self.figures: list[fm.Figure] = []

    def add(self, *blocks: fm.Block) -> None:
        self.blocks.extend(blocks)

    def section(self, title: str, anchor: str) -> None:
        self.nav.append((anchor, title))
        self.blocks.append(fm.Heading(title, 2, anchor))

    def figure(self, name: str, caption: str, make: Callable[[], bytes], only: str = "") -> bool:
        try:
            png = make()
        except Exception as exc:  # noqa: BLE001 - one bad plot must not lose the report
            self.warnings.append(f"plot {name} skipped: {type(exc).__name__}: {exc}")
            self.blocks.append(fm.Para(f"({name}: plot failed: {exc})", small=True))
            return False
        fig = fm.Figure(name, png, caption, only)
        self.figures.append(fig)
        self.blocks.append(fig)
        return True


# -- helpers -------------------------------------------------------------------------------------


def _short_sha(s: Any) -> str:
    return f"{s[:12]}…" if isinstance(s, str) and len(s) > 12 else str(s or "–")


def _utc(s: Any) -> str:
    if not s:
        return "–"
    try:
        return datetime.fromisoformat(str(s)).astimezone(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    except ValueError:
        return str(s)


def _history_ok(h: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    idx = pd.to_numeric(h.get("index", pd.Series(range(len(h)))), errors="coerce").to_numpy(float)
    obj = pd.to_numeric(h["objective"], errors="coerce").to_numpy(float)
    ok = h["status"].astype(str).eq("ok").to_numpy() if "status" in h else np.isfinite(obj)
    return idx, obj, ok & np.isfinite(obj)


def _best_so_far(h: pd.DataFrame | None) -> tuple[int, float | None, int | None]:
    """(evaluations, best objective, row of the best) of a history."""
    if h is None or "objective" not in h or not len(h):
        return 0, None, None
    _, obj, ok = _history_ok(h)
    if not ok.any():
        return len(h), None, None
    i = int(np.argmin(np.where(ok, obj, np.inf)))
    return len(h), float(obj[i]), i


TAGS = ("measured", "before", "after")


def _column(g: pd.DataFrame, name: str, scale: float) -> np.ndarray | None:
    if name not in g:
        return None
    return pd.to_numeric(g[name], errors="coerce").to_numpy(float) * scale


def _signal_channels(
    sig: pd.DataFrame, scale: float
) -> list[tuple[str, np.ndarray, list[tuple[str, Any, Any, Any]]]]:
    """signals.csv → per condition: (label, time, [(sensor, measured, before, after)])."""
    groups = [("", sig)] if "condition" not in sig else list(sig.groupby("condition", sort=False))
    out = []
    for cond, g in groups:
        sensors = list(
            dict.fromkeys(
                c.rsplit(".", 1)[0]
                for c in g.columns
                if c.endswith((".measured", ".before", ".after"))
            )
        )
        chans = []
        for s in sensors:
            chans.append((s, *(_column(g, f"{s}.{tag}", scale) for tag in TAGS)))
        out.append((str(cond), g["time_s"].to_numpy(float), chans))
    return out


# -- sections ------------------------------------------------------------------------------------


def _status_notices(b: _Builder, run: RunData) -> None:
    fit, status = run.fit, run.status
    missing = [f for f in RUN_FILES if f in run.missing]
    if status == "running":
        n, best, _ = _best_so_far(run.history)
        text = f" Started {_utc(fit.get('started_utc'))}; {n} evaluations so far"
        text += f", best objective {fm.fmt_num(best)}." if best is not None else "."
        text += " This report shows what is on disk now; render it again for the final result."
        b.add(fm.Notice("progress", "Fit in progress — results are not final.", text))
    elif status == "failed":
        msg = fit.get("message") or "no message recorded"
        items = tuple(f"missing: {f}" for f in missing)
        b.add(fm.Notice("error", "The fit failed.", f" {msg}", items))
    elif status == "interrupted" and run.killed:  # fit.json says running, nobody holds the lock
        n, best, _ = _best_so_far(run.history)
        who = run.stale_lock or {}
        text = f" Started {_utc(fit.get('started_utc'))}; the process"
        text += f" (pid {who['pid']})" if who.get("pid") else ""
        text += f" stopped without finishing (killed?) after {n} evaluations"
        text += f", best objective {fm.fmt_num(best)}." if best is not None else "."
        text += " Nothing finished is lost: rerun tbmcal fit with --resume to continue."
        items = tuple(f"missing: {f}" for f in missing if f != "fit.json")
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


def _identifiability_notice(b: _Builder, run: RunData) -> None:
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


def _summary(b: _Builder, run: RunData) -> None:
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
            f = Path(str(m.get("file", "–")))
            rows.append(("data", f"{f.name} (in {f.parent})"))
            rows.append(
                (
                    "data details",
                    f"sha256 {_short_sha(m.get('sha256'))}, {segtxt}, "
                    f"{fm.fmt_num(m.get('sample_rate_hz'))} Hz",
                )
            )
    elif isinstance(meas, list):
        rows.append(("data", "published target values (no measurement log)"))
    elif fit.get("measurement_sha256"):
        rows.append(("data sha256", ", ".join(_short_sha(s) for s in fit["measurement_sha256"])))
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
        ev = f"{fit['nfev']} evaluations"
        if fit.get("evaluations_this_run") not in (None, fit["nfev"]):
            ev += f" ({fit['evaluations_this_run']} this run)"
        ev += f", {fit.get('nit', '–')} iterations, seed {fit.get('seed', '–')}"
        rows.append(("evaluations", ev))
    elif run.history is not None:
        n, best, _ = _best_so_far(run.history)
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
            ("config", f"{fit.get('config', '–')} (sha256 {_short_sha(fit.get('config_sha256'))})")
        )
    rows.append(
        ("started / finished", f"{_utc(fit.get('started_utc'))} / {_utc(fit.get('finished_utc'))}")
    )
    rows.append(("tbmcal version", str(fit.get("tbmcal_version", "–"))))
    rows.append(("run directory", str(run.path)))
    b.add(fm.kv_table(rows))


_METRIC_NOTES = {
    "rms": "RMS values; error = (simulated − target) / target in %",
    "waveform": "RMS of the compared signals; error = normalised RMS error of the waveform in %",
    "psd_bands": "band RMS from the Welch PSD; error = relative error per band in %",
    "rainflow": "rainflow features; error = relative error in %",
}


def _errors(b: _Builder, run: RunData, published: bool) -> None:
    e = run.errors
    if e is None or not len(e):
        return
    b.section("Errors per sensor", "errors")
    unit = fm.fmt_unit(run.units)
    sub = next((c for c in ("band", "feature") if c in e.columns), None)
    tname = "published target" if published else "measured"
    cols = [
        "sensor",
        *([sub] if sub else []),
        f"{tname} ({unit})",
        f"simulated before ({unit})",
        f"simulated after ({unit})",
        "error before (%)",
        "error after (%)",
    ]
    rows, flagged = [], set()
    for i, r in enumerate(e.to_dict(orient="records")):
        eb, ea = finite(r.get("error_before_pct")), finite(r.get("error_after_pct"))
        if eb is not None and ea is not None and abs(ea) > abs(eb):
            flagged.add(i)
        rows.append(
            (
                str(r.get("sensor")),
                *([str(r.get(sub))] if sub else []),
                fm.fmt_num(r.get("measured")),
                fm.fmt_num(r.get("simulated_before")),
                fm.fmt_num(r.get("simulated_after")),
                fm.fmt_pct(r.get("error_before_pct")),
                fm.fmt_pct(r.get("error_after_pct")),
            )
        )
    note = _METRIC_NOTES.get(str(run.fit.get("metric")), "")
    cap = f"{note}." if note else ""
    cap += (" Before: the model with the config's own values (its model: section), not the "
            "search start of the parameter table; after: the calibrated values.")  # fmt: skip
    if flagged:
        cap += " Highlighted rows got worse after calibration."
    b.add(
        fm.Table(
            tuple(cols),
            tuple(rows),
            "l" * (1 + bool(sub)) + "r" * 5,
            cap.strip(),
            frozenset(flagged),
            css_class="errors",
        )
    )
    labels = [
        str(r["sensor"]) + (f" [{r[sub]}]" if sub else "") for r in e.to_dict(orient="records")
    ]
    b.figure(
        "targets",
        f"{tname.capitalize()} values beside the simulated ones before and after calibration "
        f"({unit}).",
        lambda: _plots().target_bars(
            labels,
            pd.to_numeric(e["measured"], errors="coerce").to_numpy(float),
            pd.to_numeric(e["simulated_before"], errors="coerce").to_numpy(float),
            pd.to_numeric(e["simulated_after"], errors="coerce").to_numpy(float),
            ylabel=f"value ({unit})",
            target_label="published target" if published else "measured",
        ),
    )


def _parameters(b: _Builder, run: RunData) -> None:
    params = run.fit.get("parameters") or {}
    ident = run.fit.get("identifiability") or {}
    sens = ident.get("sensitivities") or {}
    if not params:
        n, best, i = _best_so_far(run.history)
        names = run.history_parameters()
        if i is None or not names:
            return
        b.section("Parameters (best so far)", "parameters")
        row = run.history.iloc[i]
        b.add(
            fm.Table(
                ("parameter", "best so far"),
                tuple((p, fm.fmt_num(row[p])) for p in names),
                "lr",
                f"From history.csv, evaluation {int(row.get('index', i))} of {n}.",
            )
        )
        return
    b.section("Calibrated parameters", "parameters")
    rows, flagged = [], set()
    pos: dict[str, list] = {"names": [], "value": [], "initial": [], "bounds": [], "scales": [],
                            "flagged": [], "intervals": []}  # fmt: skip
    for k, (name, p) in enumerate(params.items()):
        lo, hi = (p.get("bounds") or [None, None])[:2]
        scale = p.get("scale", "linear")
        flags = []
        if p.get("fixed"):
            flags.append("fixed")
        if p.get("at_bound") or name in (ident.get("at_bound") or []):
            flags.append("at bound")
        if p.get("determined") is False or name in (ident.get("undetermined") or []):
            flags.append("not determined")
        bad = bool({"at bound", "not determined"} & set(flags))
        if bad:
            flagged.add(k)
        drives = p.get("drives") or []
        if drives and list(drives) != [name]:
            flags.append("drives " + ", ".join(drives))
        position = fm.bound_position(p.get("value"), lo, hi, scale)
        iv = p.get("interval_95") or [None, None]
        band = tuple(fm.bound_position(v, lo, hi, scale) for v in iv[:2])
        band = band if len(band) == 2 and None not in band else None
        bar = fm.Bar(
            position,
            fm.bound_position(p.get("initial"), lo, hi, scale),
            bad,
            f"{100 * position:.0f} % of the {scale} range" if position is not None else "–",
            band,
        )
        rows.append(
            (
                name,
                fm.fmt_num(p.get("value")),
                fm.fmt_num(p.get("initial")),
                fm.fmt_num(lo),
                fm.fmt_num(hi),
                scale,
                bar,
                _interval_cell(p),
                fm.fmt_num(sens.get(name), 3),
                fm.tags(flags) if flags else "",
            )
        )
        if lo is not None and hi is not None:
            pos["names"].append(name)
            pos["value"].append(p.get("value"))
            pos["initial"].append(p.get("initial"))
            pos["bounds"].append((lo, hi))
            pos["scales"].append(scale)
            pos["flagged"].append(bad)
            pos["intervals"].append(iv[:2] if band is not None else None)
    b.add(
        fm.Table(
            (
                "parameter",
                "calibrated",
                "search start",
                "lower",
                "upper",
                "scale",
                "position in bounds",
                "95 % interval",
                "sensitivity",
                "flags",
            ),
            tuple(rows),
            "lrrrrllrrl",
            "Values in SI units. Search start: where the optimizer began (the parameter's "
            "initial, else the middle of its bounds); it may differ from the config's model "
            "value, which is what the error table's 'before' simulates. Bar: calibrated value "
            "(blue; red when flagged), its 95 % interval (shaded band) and search start (circle) "
            "within the bounds, on a log axis for log-scale parameters. 95 % interval: fit.json's "
            "interval_95 (one-sided: it "
            "reaches that bound; not determined: the bounds). Sensitivity: norm of the "
            "residuals' derivative in the optimizer's unit space.",
            frozenset(flagged),
            css_class="params",
        )
    )
    if pos["names"]:
        b.figure(
            "parameters",
            "Calibrated values and their 95 % intervals within their bounds.",
            lambda: _plots().parameter_positions(**pos),
            only="md",
        )


def _interval_cell(p: dict) -> str:
    """A parameter's 95 % interval for the table: [lo, hi], and which bound it reaches."""
    iv = p.get("interval_95")
    if not iv or len(iv) != 2 or None in iv:
        return "–"
    text = f"[{fm.fmt_num(iv[0])}, {fm.fmt_num(iv[1])}]"
    if p.get("undetermined"):
        return text + " (not determined)"
    if p.get("one_sided"):
        return text + f" (one-sided, {p['one_sided']} bound)"
    return text


def _identifiability(b: _Builder, run: RunData) -> None:
    ident = run.fit.get("identifiability") or {}
    names, corr = ident.get("parameters") or [], ident.get("correlation")
    if not names or corr is None:
        return
    b.section("Identifiability", "identifiability")
    sv = ident.get("singular_values") or []
    b.add(
        fm.Para(
            f"{ident.get('n_residuals', '–')} residuals; determined: "
            f"{', '.join(ident.get('determined') or []) or 'none'}; singular values of the "
            f"Jacobian: {', '.join(fm.fmt_num(s, 3) for s in sv)}.",
            small=True,
        )
    )
    if len(names) > 1:
        c = np.array([[np.nan if v is None else v for v in row] for row in corr], dtype=float)
        b.figure(
            "correlation",
            "Parameter correlation at the optimum: |values| near 1 mean the "
            "data constrain only a combination of the two parameters.",
            lambda: _plots().correlation_heatmap(names, c),
        )


def _posterior(b: _Builder, run: RunData) -> None:
    """The mcmc posterior's corner plot, from the run's ``mcmc_state.npz`` (the sampler's
    checkpoint) with fit.json's ``uncertainty.mcmc`` burn-in and thinning."""
    info = (run.fit.get("uncertainty") or {}).get("mcmc")
    state = run.path / "mcmc_state.npz"
    if not isinstance(info, dict) or not state.is_file():
        return
    params = run.fit.get("parameters") or {}
    names = [k for k, v in params.items() if isinstance(v, dict) and not v.get("fixed")]
    b.section("Posterior", "posterior")
    try:
        with np.load(state) as st:
            chain = np.asarray(st["chain"], dtype=float)
        burn, thin = int(info.get("burn_in") or 0), max(1, int(info.get("thin") or 1))
        if chain.ndim != 3 or chain.shape[2] != len(names) or burn >= chain.shape[0]:
            raise ValueError(f"chain of shape {chain.shape} does not match {len(names)} "
                             f"free parameters and burn-in {burn}")  # fmt: skip
    except (OSError, KeyError, ValueError, TypeError) as exc:
        b.warnings.append(f"mcmc_state.npz unreadable: {exc}")
        b.add(fm.Para(f"(posterior: mcmc_state.npz unreadable: {exc})", small=True))
        return
    u = chain[burn::thin].reshape(-1, len(names))
    si = np.empty_like(u)
    for j, nm in enumerate(names):
        lo, hi = (float(v) for v in params[nm]["bounds"])
        log = params[nm].get("scale") == "log"
        si[:, j] = lo * (hi / lo) ** u[:, j] if log else lo + u[:, j] * (hi - lo)
    scales = [params[nm].get("scale", "linear") for nm in names]
    best = [params[nm].get("value") for nm in names]
    truths = best if all(isinstance(v, int | float) for v in best) else None
    rhat = [r for r in info.get("rhat") or [] if r is not None]
    b.add(
        fm.Para(
            f"{info.get('n_walkers', '–')} walkers × {info.get('n_steps', '–')} steps, "
            f"burn-in {burn}, thinned by {thin}: {u.shape[0]} samples, "
            f"~{info.get('n_effective', '–')} effective; acceptance "
            f"{fm.fmt_num(info.get('acceptance'), 2)}; max R-hat "
            f"{fm.fmt_num(max(rhat), 3) if rhat else '–'}.",
            small=True,
        )
    )
    b.figure(
        "posterior",
        "Posterior samples (mcmc): marginals on the diagonal, pairs below; red lines: the "
        "optimum. A ridge or a pile-up at an edge shows a correlated or bound-limited parameter.",
        lambda: _plots().corner_plot(names, si, truths, scales=scales),
    )


def _verdict(b: _Builder, run: RunData) -> None:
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
    modes = v.get("modes") or []
    if modes:
        rows, flagged = [], set()
        for i, m in enumerate(modes):
            rows.append((str(i + 1), fm.fmt_num(m["measured_hz"]),
                         fm.fmt_num(100 * m["damping_ratio"], 3), fm.fmt_num(m["quality"], 3),
                         str(m["model_mode"]), fm.fmt_num(m["model_hz"]),
                         fm.fmt_pct(m["error_pct"]), fm.fmt_num(m["mac"], 3)))  # fmt: skip
            if abs(m["error_pct"]) > 3 or m["mac"] < 0.6:
                flagged.add(i)
        b.add(fm.Table(
            ("measured mode", "f (Hz)", "ζ (%)", "quality", "model mode", "f model (Hz)",
             "frequency error", "MAC"),
            tuple(rows), "rrrrrrrr",
            "Measured vs model modes: modes identified in the logs, each paired with a model "
            "mode by MAC and frequency (after the fit).",
            frozenset(flagged),
        ))  # fmt: skip


def _signals(b: _Builder, run: RunData, published: bool) -> None:
    if run.signals is None or "time_s" not in run.signals:
        return
    groups = _signal_channels(run.signals, run.signal_scale)
    panels = sum(len(ch) for _, _, ch in groups)
    if not panels:
        return
    b.section("Signals", "signals")
    if published:
        b.add(
            fm.Notice(
                "info",
                "Published target values: there is no measured signal.",
                " Shown: the simulated signals before and after calibration; the target "
                "values are in the error table.",
            )
        )
    if panels > MAX_SIGNAL_PANELS:
        b.add(
            fm.Para(
                f"Showing the first {MAX_SIGNAL_PANELS} of {panels} sensor signals.", small=True
            )
        )
        b.warnings.append(f"signals: only the first {MAX_SIGNAL_PANELS} of {panels} plotted")
    unit = run.units
    nat = [finite(f) for f in run.fit.get("natural_frequencies_hz") or []]
    left = MAX_SIGNAL_PANELS
    for k, (cond, t, chans) in enumerate(groups):
        chans = chans[:left]
        left -= len(chans)
        if not chans:
            break
        suffix = f"_{k}" if len(groups) > 1 else ""
        where = f" (condition {cond})" if cond else ""
        what = (
            "simulated before (dashed) and after"
            if published
            else "measured (thin black, drawn on top), simulated before (grey, dashed) and "
            "after (wide red, underneath)"
        )
        b.figure(
            f"timeseries{suffix}",
            f"Time series{where}: {what}; left a zoom window, right the moving-RMS "
            f"envelope of the whole record ({fm.fmt_unit(unit)}).",
            lambda t=t, chans=chans: _plots().time_series(t, chans, unit=unit),
        )
        b.figure(
            f"psd{suffix}",
            f"Power spectral density (Welch){where}; dotted: natural frequencies of the "
            "calibrated model.",
            lambda t=t, chans=chans: _plots().psd_overlay(t, chans, unit=unit, natural_hz=nat),
        )


def _search(b: _Builder, run: RunData) -> None:
    h = run.history
    if h is None or "objective" not in h or not len(h):
        return
    b.section("Search", "search")
    idx, obj, ok = _history_ok(h)
    n_fail = int((~ok).sum())
    if n_fail:
        b.add(
            fm.Para(
                f"{n_fail} of {len(h)} evaluations failed (shown as × on the x axis).", small=True
            )
        )
    b.figure(
        "convergence",
        "Objective per evaluation and the best so far (log scale); dashed: "
        "the objective of the initial config.",
        lambda: _plots().convergence(
            idx,
            obj,
            ok,
            objective_before=finite(run.fit.get("objective_before")),
            metric=str(run.fit.get("metric") or ""),
        ),
    )
    names = run.history_parameters()
    if not names:
        return
    params = run.fit.get("parameters") or {}
    values = {p: pd.to_numeric(h[p], errors="coerce").to_numpy(float) for p in names}
    bounds = {p: tuple(params[p]["bounds"]) for p in names if params.get(p, {}).get("bounds")}
    best = {p: params[p]["value"] for p in names if "value" in params.get(p, {})}
    scales = {p: run.parameter_scale(p) for p in names}
    b.figure(
        "traces",
        "Parameter values tried per evaluation (log axis for log-scale "
        "parameters); dashed: bounds, red: calibrated value.",
        lambda: _plots().parameter_traces(idx, values, scales=scales, bounds=bounds, best=best),
    )


def _batch(b: _Builder, run: RunData, render_runs: bool) -> None:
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
            "Calibrated value of each parameter per log (shaded: lower–upper; red: flagged).",
            lambda: _cached_png(run.path, "drift", "drift.csv") or _plots().drift(d),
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
    elif d is not None:
        b.warnings.append("drift.csv lacks parameter/value columns; drift plot skipped")
    s = run.summary
    if s is not None and len(s):
        b.section("Summary per log", "logs")
        s = s.drop(columns=[c for c in _SUMMARY_HIDDEN if c in s.columns])
        if "sha256" in s.columns:
            s = s.assign(sha256=[_short_sha(v) for v in s["sha256"]])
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
        for rd in run.runs:
            status = "–"
            try:
                if render_runs and not report_is_current(rd):
                    status = render_report(rd).status
                else:  # unchanged since its report was rendered (a batch rerun): keep it
                    status = _fit_status(rd)
                rel = os.path.relpath(rd / "report.html", run.path)
                link = fm.Link(rel, rel) if render_runs else "–"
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
        fit = json.loads((rd / "fit.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "unknown"
    status = str(fit.get("status") or "unknown") if isinstance(fit, dict) else "unknown"
    return "interrupted" if status == "running" and holder(rd) is None else status


def _cached_png(folder: Path, name: str, source: str) -> bytes | None:
    """The figure ``name`` of the report already in ``folder`` when this tbmcal version drew
    it after ``source`` (the file it is drawn from) last changed, else None (draw it)."""
    png, src, html = folder / IMAGE_DIR / f"{name}.png", folder / source, folder / "report.html"
    try:
        if png.stat().st_mtime_ns < src.stat().st_mtime_ns or not _by_this_version(html):
            return None
        return png.read_bytes()
    except OSError:
        return None


def _by_this_version(html: Path) -> bool:
    """Whether report.html was generated by this tbmcal version (its footer says)."""
    with open(html, "rb") as f:
        f.seek(max(html.stat().st_size - 4096, 0))
        tail = f.read().decode("utf-8", "replace")
    return f"Generated by tbmcal {__version__} on" in tail


def report_is_current(run_dir: str | Path) -> bool:
    """True when ``run_dir``'s report.html and report.md were rendered by this tbmcal version
    after every other file in the directory last changed (so rendering again would give the
    same report, apart from its date)."""
    d = Path(run_dir)
    html, md = d / "report.html", d / "report.md"
    try:
        rendered = min(html.stat().st_mtime_ns, md.stat().st_mtime_ns)
        if not _by_this_version(html):
            return False
        for p in d.iterdir():
            if p.name in ("report.html", "report.md", IMAGE_DIR) or p.is_dir():
                continue
            if p.stat().st_mtime_ns > rendered:
                return False
    except OSError:
        return False
    return True


# summary.csv columns the batch report leaves to the CSV (bookkeeping, not results)
_SUMMARY_HIDDEN = ("result", "log_time_source", "run_dir")


def _plots():
    from . import plots  # imported late: matplotlib is loaded only when a plot is drawn

    return plots


# -- the public function -------------------------------------------------------------------------


def build(run: RunData, *, render_runs: bool = True) -> _Builder:
    """The report's blocks and figures for a loaded run (no files written)."""
    b = _Builder()
    if run.is_batch:
        _batch(b, run, render_runs)
        return b
    published = bool(run.fit.get("measurement") == []) or (
        run.signals is not None and not any(c.endswith(".measured") for c in run.signals.columns)
    )
    _status_notices(b, run)
    _identifiability_notice(b, run)
    _summary(b, run)
    _verdict(b, run)
    _errors(b, run, published)
    _parameters(b, run)
    _identifiability(b, run)
    _posterior(b, run)
    _signals(b, run, published)
    _search(b, run)
    return b


def render_report(
    run_dir: str | Path, *, out: str | Path | None = None, render_runs: bool = True
) -> ReportOutput:
    """Render ``report.html`` (self-contained) and ``report.md`` (+ ``report_files/*.png``).

    run_dir: a run directory written by ``tbmcal fit`` (finished, running, failed or
    interrupted) or a batch directory; out: where to write (default: run_dir). For a batch
    directory, render_runs also renders each run's own report and links it.
    Raises DataError naming the path when run_dir does not exist.
    """
    run = load_run(run_dir)
    known = (*RUN_FILES, *BATCH_FILES)
    if not run.is_batch and not any((run.path / f).exists() for f in known):
        raise DataError(
            "not a run directory: it holds none of " + ", ".join(known) + " (expected a folder "
            "written by tbmcal fit or tbmcal batch; an unfinished fit has at least fit.json)",
            file=str(run.path),
        )
    out_dir = Path(out) if out is not None else run.path
    b = build(run, render_runs=render_runs)
    now = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    kind = "batch report" if run.is_batch else "calibration report"
    title = f"tbmcal {kind}: {run.name}"
    footer = f"Generated by tbmcal {__version__} on {now} from {run.path}."

    img_dir = out_dir / IMAGE_DIR
    img_dir.mkdir(parents=True, exist_ok=True)
    for old in img_dir.glob("*.png"):
        old.unlink()
    images: dict[str, str] = {}
    written: list[Path] = []
    for f in b.figures:
        p = img_dir / f"{f.name}.png"
        atomic_write_bytes(p, f.png)
        images[f.name] = f"{IMAGE_DIR}/{f.name}.png"
        written.append(p)
    status = run.status
    html_path, md_path = out_dir / "report.html", out_dir / "report.md"
    atomic_write_text(
        html_path, fm.to_html(title, b.blocks, status=status, nav=b.nav, footer=footer)
    )
    atomic_write_text(
        md_path, fm.to_markdown(title, b.blocks, images=images, status=status, footer=footer)
    )
    return ReportOutput(html_path, md_path, tuple(written), status, tuple(b.warnings))
