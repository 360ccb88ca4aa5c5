"""Report sections of the results: errors per sensor, calibrated parameters, identifiability
(correlation) and the mcmc posterior."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from tbmcal.calibration.metric_kinds import METRICS

from . import format as fm
from .builder import Builder, best_so_far, plots_module
from .rundir import RunData, finite


def add_errors(b: Builder, run: RunData, published: bool) -> None:
    """errors.csv as a table (rows that got worse highlighted) and the target bar chart."""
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
    kind = METRICS.get(str(run.fit.get("metric")))
    note = kind.caption if kind is not None else ""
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
    if kind is not None and kind.plots_errors():  # equal RMS says nothing of the waveforms' match
        b.figure(
            "targets",
            "Waveform error (NRMSE) per sensor before and after calibration (%): the RMS "
            "values of two signals can agree while their waveforms do not.",
            lambda: plots_module().error_bars(
                labels,
                pd.to_numeric(e["error_before_pct"], errors="coerce").to_numpy(float),
                pd.to_numeric(e["error_after_pct"], errors="coerce").to_numpy(float),
            ),
        )
        return
    b.figure(
        "targets",
        f"{tname.capitalize()} values beside the simulated ones before and after calibration "
        f"({unit}).",
        lambda: plots_module().target_bars(
            labels,
            pd.to_numeric(e["measured"], errors="coerce").to_numpy(float),
            pd.to_numeric(e["simulated_before"], errors="coerce").to_numpy(float),
            pd.to_numeric(e["simulated_after"], errors="coerce").to_numpy(float),
            ylabel=f"value ({unit})",
            target_label="published target" if published else "measured",
        ),
    )


def add_parameters(b: Builder, run: RunData) -> None:
    """The calibrated parameters (or the best so far of an unfinished fit) within their bounds."""
    params = run.fit.get("parameters") or {}
    ident = run.fit.get("identifiability") or {}
    sens = ident.get("sensitivities") or {}
    if not params:
        n, best, i = best_so_far(run.history)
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
                _value_cell(p),
                fm.fmt_unit(parameter_unit(name, p)),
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
                "unit",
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
            "lrlrrrllrrl",
            "Values in the unit column's unit (the config's: SI, or what the name's suffix "
            "says, such as kN for impact_axial_kn); rounded so that a value and its interval's "
            "bounds differ where they do. Search start: where the optimizer began (the parameter's "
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
            lambda: plots_module().parameter_positions(**pos),
            only="md",
        )


def parameter_unit(name: str, p: Mapping[str, Any]) -> str:
    """A fit.json parameter's unit (``unit``; an older fit.json: what the name's suffix says,
    ``impact_axial_kn`` kN, else "-")."""
    from ..model.values import suffix_unit

    unit = p.get("unit")
    return str(unit) if unit else suffix_unit((list(p.get("drives") or []) or [name])[0])


def _value_cell(p: Mapping[str, Any]) -> str:
    """The calibrated value, with the digits its interval needs to differ from it."""
    iv = p.get("interval_95")
    if not iv or len(iv) != 2 or None in iv:
        return fm.fmt_num(p.get("value"))
    return fm.interval_text(p.get("value"), iv[0], iv[1])[0]


def _interval_cell(p: dict) -> str:
    """A parameter's 95 % interval for the table: [lo, hi], and which bound it reaches."""
    iv = p.get("interval_95")
    if not iv or len(iv) != 2 or None in iv:
        return "–"
    text = fm.interval_text(p.get("value"), iv[0], iv[1])[1]
    if p.get("undetermined"):
        return text + " (not determined)"
    if p.get("one_sided"):
        return text + f" (one-sided, {p['one_sided']} bound)"
    return text


def add_identifiability(b: Builder, run: RunData) -> None:
    """Singular values and the parameter correlation heatmap at the optimum."""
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
            lambda: plots_module().correlation_heatmap(names, c),
        )


def add_posterior(b: Builder, run: RunData) -> None:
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
        lambda: plots_module().corner_plot(names, si, truths, scales=scales),
    )
