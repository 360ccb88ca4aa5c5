"""The batch's drift figure → PNG bytes: :func:`drift_intervals`, both ``drift.png`` beside
drift.csv and the batch report's figure."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from matplotlib.ticker import FuncFormatter

from .format import fmt_num, fmt_unit
from .plot_style import figure, png
from .rundir import finite


def drift_intervals(drift: pd.DataFrame, units: Mapping[str, str] | None = None) -> bytes:
    """Value vs log time per parameter, each with its 95 % interval as an error bar, the
    reference (and its interval) and the flags, each labelled with its change and z. drift:
    drift.csv's columns; a column it lacks (a drift.csv of an older version) is left out of
    the figure, the logs are numbered when their times are not all known. units: each
    parameter's unit (its axis label). The legend sits above the panels, the axes keep a
    margin: no point is clipped at an edge."""
    drift = drift.copy()
    for col in ("lower", "upper", "reference", "reference_lower", "reference_upper"):
        drift[col] = pd.to_numeric(drift.get(col, np.nan), errors="coerce")
    flags = drift.get("flagged", pd.Series(False, index=drift.index))
    drift["flagged"] = flags.astype(str).str.lower().isin(["1", "true", "yes"])
    use_time = False
    if "log_time" in drift:
        times = pd.to_datetime(drift["log_time"], errors="coerce", utc=True)
        use_time = bool(times.notna().all())
    if use_time:
        drift["_x"] = times.dt.tz_localize(None)
    else:  # the logs in order of appearance
        logs = drift["log"] if "log" in drift else drift.groupby("parameter").cumcount()
        drift["_x"] = pd.factorize(logs)[0]
    params = list(dict.fromkeys(drift["parameter"])) if len(drift) else []
    n = max(len(params), 1)
    fig = figure(8.0, 2.2 * n + 0.6)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    if not params:
        axes[0].text(0.5, 0.5, "no calibrated log", ha="center", va="center")
        axes[0].set_axis_off()
    for ax, name in zip(axes, params, strict=False):
        d = drift[drift["parameter"] == name]
        t = pd.DatetimeIndex(d["_x"]) if use_time else d["_x"].to_numpy()
        v = pd.to_numeric(d["value"], errors="coerce").to_numpy(dtype=float)
        lo, hi = d["lower"].to_numpy(dtype=float), d["upper"].to_numpy(dtype=float)
        has = np.isfinite(lo) & np.isfinite(hi)
        ax.plot(t, v, "-", color="C0", lw=1, alpha=0.6)
        if has.any():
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
        fl = d["flagged"].to_numpy(dtype=bool)
        if fl.any():
            ax.plot(t[fl], v[fl], "x", color="C3", ms=10, mew=2, label="flagged", clip_on=False)
            nan = pd.Series(np.nan, index=d.index)  # (a drift.csv without them)
            change = pd.to_numeric(d.get("change_pct", nan), errors="coerce").to_numpy(float)
            z = pd.to_numeric(d.get("z", nan), errors="coerce").to_numpy(float)
            for n, k in enumerate(np.flatnonzero(fl)):  # staggered: neighbours do not overlap
                text = f"{change[k]:+.1f} %" if np.isfinite(change[k]) else "flagged"
                text += f"\nz {z[k]:+.1f}" if np.isfinite(z[k]) else ""
                ax.annotate(text.replace("-", "−"), (t[k], v[k]), xytext=(0, 10 + 24 * (n % 2)),
                            textcoords="offset points", fontsize=8, color="C3", ha="center",
                            va="bottom", annotation_clip=False)  # fmt: skip
        vals = v[np.isfinite(v)]
        if len(vals) and np.all(vals > 0) and vals.max() / vals.min() > 10:
            ax.set_yscale("log")
        unit = fmt_unit((units or {}).get(name) or "")
        ax.set_ylabel(f"{name} ({unit})" if unit and unit != "-" else name)
        ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: fmt_num(y, 4)))
        ax.margins(x=0.08, y=0.35 if fl.any() else 0.2)
        ax.grid(alpha=0.3)
    if params:  # (no calibrated log: nothing to label) above the panels, off the data
        handles, labels = axes[0].get_legend_handles_labels()
        for ax in axes[1:]:
            for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                if lab not in labels:
                    handles.append(h)
                    labels.append(lab)
        axes[0].legend(handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.02),
                       ncols=min(len(labels), 4), fontsize="small", frameon=False)  # fmt: skip
    if use_time:
        axes[-1].set_xlabel("log time (UTC)")
        fig.autofmt_xdate()
    else:
        logs = pd.unique(drift["log"]) if "log" in drift else np.arange(drift["_x"].max() + 1)
        axes[-1].set_xticks(np.arange(len(logs)), [str(x) for x in logs], rotation=30,
                            ha="right", fontsize=7)  # fmt: skip
        axes[-1].set_xlabel("log")
    return png(fig)
