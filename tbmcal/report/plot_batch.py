"""The batch's drift figures → PNG bytes: :func:`drift` (the batch report's) and
:func:`drift_intervals` (``drift.png`` beside drift.csv, with intervals and the reference)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .plot_style import C_TARGET, WIDTH, figure, grid, png, styled
from .rundir import finite


@styled
def drift(df: pd.DataFrame, *, ncols: int = 2) -> bytes:
    """Each parameter's calibrated value over the logs (with lower/upper when given);
    flagged logs in red. df: log, [log_time], parameter, value, [lower, upper], [flagged]."""
    params = list(dict.fromkeys(df["parameter"].astype(str)))
    rows, cols = grid(len(params), ncols)
    fig = figure(WIDTH, 0.6 + 2.6 * rows)
    axes = fig.subplots(rows, cols, squeeze=False)
    use_time = False
    if "log_time" in df:
        tt = pd.to_datetime(df["log_time"], errors="coerce", utc=True)
        use_time = bool(tt.notna().all())
    for k, p in enumerate(params):
        ax = axes[k // cols][k % cols]
        d = df[df["parameter"].astype(str) == p]
        if use_time:
            x = pd.to_datetime(d["log_time"], utc=True).dt.tz_localize(None).to_numpy()
        else:
            x = np.arange(len(d))
        v = pd.to_numeric(d["value"], errors="coerce").to_numpy(float)
        ax.plot(x, v, "-o", color=C_TARGET, ms=4, lw=1)
        if {"lower", "upper"} <= set(d.columns):
            lo = pd.to_numeric(d["lower"], errors="coerce").to_numpy(float)
            hi = pd.to_numeric(d["upper"], errors="coerce").to_numpy(float)
            if np.isfinite(lo).any() and np.isfinite(hi).any():
                ax.fill_between(x, lo, hi, color=C_TARGET, alpha=0.15, lw=0, label="range")
        if "flagged" in d:
            fl = d["flagged"].astype(str).str.lower().isin(["1", "true", "yes"]).to_numpy()
            if fl.any():
                ax.plot(x[fl], v[fl], "o", color="#cf222e", ms=7, label="flagged")
                ax.legend(frameon=False)
        if not use_time:
            labels = d["log"].astype(str).tolist() if "log" in d else [str(i) for i in x]
            ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=7)
            ax.set_xlabel("log")
        else:
            ax.set_xlabel("log time")
            ax.tick_params(axis="x", rotation=30)
        ax.set_title(p)
        ax.set_ylabel("value (SI)")
    for k in range(len(params), rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    return png(fig)


def drift_intervals(drift: pd.DataFrame) -> bytes:
    """drift.png: value vs log time per parameter, each with its 95 % interval as an error
    bar, the reference (and its interval) and the flags. drift: drift.csv's columns."""
    params = list(dict.fromkeys(drift["parameter"])) if len(drift) else []
    n = max(len(params), 1)
    fig = figure(8.0, 2.2 * n + 0.6)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    if not params:
        axes[0].text(0.5, 0.5, "no calibrated log", ha="center", va="center")
        axes[0].set_axis_off()
    for ax, name in zip(axes, params, strict=False):
        d = drift[drift["parameter"] == name]
        t = pd.DatetimeIndex(pd.to_datetime(d["log_time"]))
        v = d["value"].to_numpy(dtype=float)
        lo, hi = d["lower"].to_numpy(dtype=float), d["upper"].to_numpy(dtype=float)
        has = np.isfinite(lo) & np.isfinite(hi)
        ax.plot(t, v, "-", color="C0", lw=1, alpha=0.6)
        ax.errorbar(t[has], v[has], yerr=[np.maximum(v[has] - lo[has], 0),
                    np.maximum(hi[has] - v[has], 0)], fmt="o", color="C0", capsize=3,
                    label="calibrated, 95 % interval")  # fmt: skip
        if (~has).any():
            ax.plot(t[~has], v[~has], "o", color="C0", mfc="none",
                    label="calibrated (no interval)")  # fmt: skip
        ref = d["reference"].iloc[0]
        if finite(ref) is not None:
            ax.axhline(ref, color="0.4", ls="--", lw=1, label="reference")
            rlo, rhi = d["reference_lower"].iloc[0], d["reference_upper"].iloc[0]
            if finite(rlo) is not None and finite(rhi) is not None:
                ax.axhspan(rlo, rhi, color="0.5", alpha=0.15, lw=0,
                           label="reference's 95 % interval")  # fmt: skip
        f = d[d["flagged"].astype(bool)]
        if len(f):
            ax.plot(pd.to_datetime(f["log_time"]), f["value"], "x", color="C3", ms=10, mew=2,
                    label="flagged")  # fmt: skip
        vals = d["value"].to_numpy(dtype=float)
        if len(vals) and np.all(vals > 0) and vals.max() / vals.min() > 10:
            ax.set_yscale("log")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    if params:  # (no calibrated log: nothing to label)
        axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("log time (UTC)")
    fig.autofmt_xdate()
    return png(fig)
