"""The batch's tables and plot: summary.csv, drift.csv (values, 95 % intervals, the change
against the reference and its z-score, the flags) and drift.png."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .batch_worker import LogOutcome, _finite, verdict_of


# -- tables and the plot -----------------------------------------------------------------------
def _error_column(row: Mapping[str, Any]) -> str:
    label = str(row.get("sensor"))
    extra = row.get("band") or row.get("feature")
    if extra:
        label += "_" + re.sub(r"[^\w.\-]+", "_", str(extra)).strip("_")
    return f"error_{label}_pct"


#: summary.csv ``this_run``: what this run did with the log
_THIS_RUN = {
    "ok": "calibrated",
    "failed": "calibrated (failed)",
    "skipped": "not retried (unchanged since the last run)",
    "pending": "not reached (interrupted)",
}


def summary_frame(logs: list[LogOutcome], roles: Mapping[str, str] | None = None) -> pd.DataFrame:
    """summary.csv: one row per log (see the module docstring for the columns); ``roles``:
    log name -> its ``role`` (drift reference, warm-start reference)."""
    rows = []
    for lg in logs:
        s = lg.summary if lg.result == "ok" else None
        row: dict[str, Any] = {
            "file": lg.name,
            "sha256": lg.sha256,
            "log_time": lg.log_time.isoformat(),
            # a log that failed before and was not retried stays failed (this_run says why)
            "status": "failed" if lg.status == "skipped" and lg.result == "failed" else lg.status,
            "reason": lg.reason,
            "objective": s.get("objective_after") if s else np.nan,
            "verdict": (s.get("verdict") or {}).get("status", "") if s else "",
        }
        for e in (s or {}).get("errors") or []:
            row[_error_column(e)] = e.get("error_after_pct")
        for name, p in ((s or {}).get("parameters") or {}).items():
            row[name] = p.get("value")
        row.update(
            {
                "result": lg.result,
                "failure_kind": lg.failure_kind,
                "start": lg.start,
                "start_reason": lg.start_reason,
                "role": (roles or {}).get(lg.name, ""),
                "warnings": " | ".join(lg.warnings),
                "nfev": s.get("nfev") if s else np.nan,
                "this_run": _THIS_RUN.get(lg.status, lg.status),
                "log_time_source": lg.log_time_source,
                "run_dir": lg.run_dir.name,
            }
        )
        rows.append(row)
    cols = ["file", "sha256", "log_time", "status", "reason", "objective", "verdict"]
    df = pd.DataFrame(rows)
    if df.empty:
        return pd.DataFrame(columns=cols)
    err = [c for c in df.columns if c.startswith("error_") and c.endswith("_pct")]
    rest = [c for c in df.columns if c not in cols and c not in err]
    return df[cols + err + rest]


def physical_band(value: float, std: float | None, bounds, scale: str) -> tuple[float, float]:
    """(lower, upper) of a value from its unit-cube std: log scale value·(hi/lo)^(∓std),
    linear value ∓ std·(hi − lo); NaN when the std is unknown."""
    if std is None or not _finite(std):
        return math.nan, math.nan
    lo, hi = float(bounds[0]), float(bounds[1])
    std = abs(float(std))
    if scale == "log" and lo > 0:
        f = (hi / lo) ** std
        return value / f, value * f
    return value - std * (hi - lo), value + std * (hi - lo)


#: the two-sided 95 % quantile of the normal distribution
Z_95 = 1.959963984540054


def parameter_sigma(p: Mapping[str, Any], unit_std: Any = None) -> tuple[float, float, float, str]:
    """(lower, upper, sigma, source) of one fit.json parameter: its 95 % interval (SI) and
    its standard deviation in the space drift is judged in (natural log of the value for a
    log-scale parameter, SI otherwise).

    A two-sided ``interval_95`` is used as fit.json writes it (it carries the global
    uncertainty: a second basin that fits as well widens it): sigma = half its width (in log
    space on a log scale) / 1.96, or the sigma of ``std`` (SI; std / value on a log scale) when
    that is wider; source ``interval_95`` or ``std``, whichever gave sigma. Else, first found:
    ``std``, a one-sided ``interval_95`` (half-width / 1.96), the Gauss-Newton ``unit_std`` of
    the identifiability analysis (:func:`physical_band`; the interval is ±1.96 of it). All NaN
    and source "" when none is known (an old run directory).
    """
    v = float(p["value"])
    log = p.get("scale") == "log" and v > 0
    iv = p.get("interval_95")
    lo = hi = math.nan
    if isinstance(iv, list | tuple) and len(iv) == 2 and all(_finite(x) for x in iv):
        lo, hi = sorted((float(iv[0]), float(iv[1])))
    has_iv = _finite(lo) and _finite(hi) and hi > lo
    std = float(p["std"]) if _finite(p.get("std")) and float(p["std"]) > 0 else math.nan
    if has_iv and not p.get("one_sided") and (lo > 0 or not log):
        width = math.log(hi) - math.log(lo) if log else hi - lo
        sigma = width / (2 * Z_95)
        by_std = (std / v if log else std) if _finite(std) else math.nan
        if _finite(by_std) and by_std > sigma:
            return lo, hi, by_std, "std"
        return lo, hi, sigma, "interval_95"
    if _finite(std):
        sigma = std / v if log else std
        if not has_iv:
            lo, hi = _interval(v, sigma, log)
        return lo, hi, sigma, "std"
    if has_iv:
        if log and lo > 0:
            return lo, hi, (math.log(hi) - math.log(lo)) / (2 * Z_95), "interval_95"
        return lo, hi, (hi - lo) / (2 * Z_95), "interval_95"
    if unit_std is not None and _finite(unit_std) and float(unit_std) > 0:
        b_lo, b_hi = (float(b) for b in p["bounds"])
        if log and b_lo > 0:
            sigma = abs(float(unit_std)) * math.log(b_hi / b_lo)
        else:
            sigma = abs(float(unit_std)) * (b_hi - b_lo)
        lo, hi = _interval(v, sigma, log)
        return lo, hi, sigma, "identifiability"
    return math.nan, math.nan, math.nan, ""


def _interval(v: float, sigma: float, log: bool) -> tuple[float, float]:
    """The 95 % interval of a value with std ``sigma`` (in log space when ``log``)."""
    if log:
        return v * math.exp(-Z_95 * sigma), v * math.exp(Z_95 * sigma)
    return v - Z_95 * sigma, v + Z_95 * sigma


def drift_frame(
    logs: list[LogOutcome],
    reference: str | None,
    drift_min_pct: float = 0.0,
    drift_z: float = 3.0,
) -> pd.DataFrame:
    """drift.csv: per ok log and parameter the value, its 95 % interval, the change vs the
    reference, the z-score of the change and the flag (see the module docstring).

    A change is judged (``assessable``) only where both this log's and the reference's fit
    determine the parameter (fit.json ``determined`` not false, ``undetermined`` not true) and
    this log's fit is not suspect; otherwise z is empty, the row is not flagged and ``note``
    says why."""
    cols = ["log", "log_time", "parameter", "value", "lower", "upper", "reference",
            "reference_lower", "reference_upper", "change_pct", "z", "flagged",
            "interval_source", "assessable", "note", "verdict"]  # fmt: skip
    ok = [lg for lg in logs if lg.result == "ok" and lg.summary]
    ref = next((lg for lg in ok if lg.name == reference), None)
    nan4 = (math.nan, math.nan, math.nan, math.nan)
    ref_est: dict[str, tuple[float, float, float, float]] = {}
    ref_determined: dict[str, bool] = {}
    rows = []
    for lg in ([ref] if ref else []) + [lg for lg in ok if lg is not ref]:
        s = lg.summary or {}
        unit_std = ((s.get("identifiability") or {}).get("unit_std")) or {}
        for name, p in (s.get("parameters") or {}).items():
            if p.get("fixed"):
                continue
            v = float(p["value"])
            lower, upper, sigma, source = parameter_sigma(p, unit_std.get(name))
            log = p.get("scale") == "log"
            if lg is ref:
                ref_est[name] = (v, lower, upper, sigma)
                ref_determined[name] = determined(p)
            rv, rlo, rhi, rsigma = ref_est.get(name, nan4)
            change = 100.0 * (v / rv - 1.0) if _finite(rv) and rv != 0 else math.nan
            note = _not_assessable(p, ref_determined.get(name, True), lg is ref, reference)
            if not note and lg is not ref and verdict_of(s) == "suspect":
                note = "not assessable: this log's fit is suspect (see its verdict)"
            z = math.nan
            if note:
                pass  # an undetermined parameter's change is not drift: not judged
            elif lg is not ref and _finite(rv) and _finite(sigma) and _finite(rsigma):
                scale = math.hypot(sigma, rsigma)
                if log and v > 0 and rv > 0:
                    diff = math.log(v) - math.log(rv)
                else:
                    diff = v - rv
                z = diff / scale if scale > 0 else math.nan
            big = _finite(change) and abs(change) >= drift_min_pct and not note
            assessable = not note
            if _finite(z):
                flagged = big and abs(z) > drift_z
                z_modes = _modes_z(s, ref.summary if ref else {}, name, p)
                if flagged and _finite(z_modes) and abs(z_modes) <= drift_z:
                    flagged = False
                    note = (f"not confirmed by the identified modes: their estimates differ by "
                            f"z {z_modes:.2f} (model form: see fit.json uncertainty)")  # fmt: skip
            else:  # no interval to judge by: only a minimum change, when one is set
                flagged = big and drift_min_pct > 0
            rows.append(
                {
                    "log": lg.name,
                    "log_time": lg.log_time.isoformat(),
                    "parameter": name,
                    "value": v,
                    "lower": lower,
                    "upper": upper,
                    "reference": rv,
                    "reference_lower": rlo,
                    "reference_upper": rhi,
                    "change_pct": change,
                    "z": z,
                    "flagged": bool(lg is not ref and flagged),
                    "interval_source": source,
                    "assessable": assessable,
                    "note": note or ("the drift reference" if lg is ref else ""),
                    "verdict": verdict_of(s),
                    "_order": (lg.log_time, lg.name),
                }
            )
    if not rows:
        return pd.DataFrame(columns=cols).astype({"flagged": bool, "assessable": bool})
    df = pd.DataFrame(rows)
    df = df.sort_values(["parameter", "_order"], kind="stable").drop(columns="_order")
    return df[cols].reset_index(drop=True)


def _modes_side(s: Mapping[str, Any], name: str, p: Mapping[str, Any]) -> tuple[float, float]:
    """(value, sigma) of a parameter by the identified modes alone, in drift's space (log of
    the value on a log scale): fit.json's ``modal_estimate`` and its block-jackknife
    ``modal_estimate_unit_std`` where the fit recorded a model-form gap, else the fit's own
    value and sigma (the modes lie within its interval); NaN when neither is known."""
    u = s.get("uncertainty") or {}
    v, su = (u.get("modal_estimate") or {}).get(name), (u.get("modal_estimate_unit_std") or {})
    log = p.get("scale") == "log"
    if v is None:
        unit_std = ((s.get("identifiability") or {}).get("unit_std")) or {}
        sp = (s.get("parameters") or {}).get(name) or p
        _, _, sigma, _ = parameter_sigma(sp, unit_std.get(name))
        v = float(sp["value"])
    else:
        v = float(v)
        sd = su.get(name)
        b_lo, b_hi = (float(b) for b in p["bounds"])
        if not _finite(sd):
            return math.nan, math.nan
        sigma = float(sd) * (math.log(b_hi / b_lo) if log and b_lo > 0 else b_hi - b_lo)
    return (math.log(v) if log and v > 0 else v), sigma


def _modes_z(
    s: Mapping[str, Any], ref: Mapping[str, Any], name: str, p: Mapping[str, Any]
) -> float:
    """The z-score of a parameter's change by the identified modes' estimates of this log and
    the reference (NaN unless one of them recorded a model-form gap: then the waveform's
    intervals are conditional on the model and the modes are the evidence that is not)."""
    if not any(
        name in ((x.get("uncertainty") or {}).get("modal_estimate") or {}) for x in (s, ref)
    ):
        return math.nan
    a, sa = _modes_side(s, name, p)
    b, sb = _modes_side(ref, name, p)
    scale = math.hypot(sa, sb)
    return (a - b) / scale if _finite(scale) and scale > 0 else math.nan


def determined(p: Mapping[str, Any]) -> bool:
    """Whether a fit.json parameter is determined by its log (``determined`` not false and
    ``undetermined`` not true; an old run directory without either counts as determined)."""
    return p.get("determined") is not False and not p.get("undetermined")


def _not_assessable(p: Mapping[str, Any], ref_ok: bool, is_ref: bool, ref: str | None) -> str:
    """Why a drift row's change cannot be judged ("" when it can)."""
    if not determined(p):
        what = "the reference's fit" if is_ref else "this log's fit"
        return f"not assessable: {what} does not determine it"
    if not ref_ok and not is_ref:
        return f"not assessable: the reference's fit ({ref}) does not determine it"
    return ""


def plot_drift(
    drift: pd.DataFrame, path: str | Path, units: Mapping[str, str] | None = None
) -> None:
    """Write drift.png to ``path``: :func:`tbmcal.report.plot_batch.drift_intervals` (units:
    each parameter's, for its axis)."""
    from .._io import atomic_write_bytes
    from ..report.plot_batch import drift_intervals  # imported late: it loads matplotlib

    atomic_write_bytes(path, drift_intervals(drift, units=units))
