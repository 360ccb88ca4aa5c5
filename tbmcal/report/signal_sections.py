"""Report sections of the recorded curves: the signals (time series, moving-RMS envelope, PSD)
from signals.csv and the search (convergence, parameter traces) from history.csv."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from . import format as fm
from .builder import Builder, history_ok, plots_module, stage_groups
from .result_tables import parameter_unit
from .rundir import RunData, finite

MAX_SIGNAL_PANELS = 12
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


def add_signals(b: Builder, run: RunData, published: bool) -> None:
    """Time series with their moving-RMS envelope, and PSDs, per condition (at most
    MAX_SIGNAL_PANELS sensors)."""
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
            lambda t=t, chans=chans: plots_module().time_series(t, chans, unit=unit),
        )
        b.figure(
            f"psd{suffix}",
            f"Power spectral density (Welch){where}; dotted: natural frequencies of the "
            "calibrated model.",
            lambda t=t, chans=chans: plots_module().psd_overlay(
                t, chans, unit=unit, natural_hz=nat
            ),
        )


def add_search(b: Builder, run: RunData) -> None:
    """The convergence of the objective and the parameter values tried, from history.csv."""
    h = run.history
    if h is None or "objective" not in h or not len(h):
        return
    b.section("Search", "search")
    idx, obj, ok = history_ok(h)
    n_fail = int((~ok).sum())
    if n_fail:
        b.add(
            fm.Para(
                f"{n_fail} of {len(h)} evaluations failed (shown as × on the x axis).", small=True
            )
        )
    groups = stage_groups(h)
    staged = sorted(set(groups) - {"target"})
    by_stage = (
        f" One panel per stage: the stand-ins ({', '.join(staged)}) each minimise their own "
        "objective before the target's."
        if staged
        else ""
    )
    b.figure(
        "convergence",
        "Objective per evaluation and the best so far (log scale); dashed: "
        f"the objective of the initial config.{by_stage}",
        lambda: plots_module().convergence(
            idx,
            obj,
            ok,
            objective_before=finite(run.fit.get("objective_before")),
            metric=str(run.fit.get("metric") or ""),
            groups=list(groups),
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
    units = {p: parameter_unit(p, params.get(p) or {}) for p in names}
    b.figure(
        "traces",
        "Parameter values tried per evaluation, every stage's (log axis for log-scale "
        "parameters); dashed: bounds, red: calibrated value.",
        lambda: plots_module().parameter_traces(
            idx, values, scales=scales, bounds=bounds, best=best, units=units
        ),
    )


def add_modal_figures(b: Builder, run: RunData) -> None:
    """The FRF overlay (frf.csv) and the MAC matrix (mac.csv), where the fit wrote them."""
    frf, mac = run.frf, run.mac
    has_frf = frf is not None and {"f_hz", "measured_abs", "after_abs"} <= set(frf.columns)
    has_mac = mac is not None and {"measured_hz", "model_hz", "mac"} <= set(mac.columns)
    if not (has_frf or has_mac):
        return
    b.section("Modal comparison", "modal")
    if has_frf:
        assert frf is not None
        pairs = {}
        for (s, u), d in frf.groupby(["sensor", "input"], sort=False):
            pairs[f"{s} / {u}"] = {c: d[c].to_numpy(float) for c in d.columns
                                   if c not in ("sensor", "input")}  # fmt: skip
        b.figure(
            "frf",
            "Frequency response (transmissibility for a base excitation) of each sensor per "
            "measured input: measured H1 estimate (black, faded where the coherence γ² < 0.5), "
            "the model before (dotted) and after the fit (dashed red); blue: coherence.",
            lambda: plots_module().frf_overlay(pairs),
        )
    if has_mac:
        assert mac is not None
        meas = mac.drop_duplicates("measured_mode").sort_values("measured_mode")
        model = mac.drop_duplicates("model_mode").sort_values("model_mode")
        m = mac.pivot(index="measured_mode", columns="model_mode", values="mac")
        b.figure(
            "mac",
            "MAC of the modes identified in the logs (rows) against the calibrated model's "
            "modes at the same sensors (columns): a paired mode is a cell near 1 on its row.",
            lambda: plots_module().mac_matrix(
                meas["measured_hz"].to_numpy(float),
                model["model_hz"].to_numpy(float),
                m.to_numpy(float),
            ),  # fmt: skip
        )
