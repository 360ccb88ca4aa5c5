"""Per-channel data-quality table of a record."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .measurement import clip_fraction
from .record import Record, time_stats
from .units import G0, unit_quantity


def quality_table(record: Record, *, unit_ratio_tolerance: float = 0.25) -> pd.DataFrame:
    """One row per channel: rms, rms_ac (mean removed), peak, mean, clip_fraction, nan_count,
    nan_runs, time_gaps, sample_rate_hz, jitter and a ``warning`` text.

    Warnings: ``constant``; ``clipped`` (more than 1 % of samples at the rails);
    ``NaN``; and ``~9.81x neighbours`` / ``~1/9.81x neighbours`` when the channel's rms_ac
    is within ±``unit_ratio_tolerance`` (relative) of 9.81 (or 1/9.81) times the median
    rms_ac of the other channels in no unit or an acceleration unit — a g vs m/s² mix-up.
    """
    tb = time_stats(record.time)
    rows = []
    for name, x in record.channels.items():
        f = x[np.isfinite(x)]
        nan = int(x.size - f.size)
        m = np.concatenate([[0], (~np.isfinite(x)).astype(np.int8), [0]])
        runs = int(np.count_nonzero(np.diff(m) == 1))
        rows.append(
            {
                "channel": name,
                "units": record.units.get(name, ""),
                "rms": float(np.sqrt(np.mean(f * f))) if f.size else np.nan,
                "rms_ac": float(np.std(f)) if f.size else np.nan,
                "peak": float(np.max(np.abs(f))) if f.size else np.nan,
                "mean": float(np.mean(f)) if f.size else np.nan,
                "clip_fraction": clip_fraction(x),
                "nan_count": nan,
                "nan_runs": runs,
                "time_gaps": tb.gaps,
                "sample_rate_hz": tb.sample_rate_hz,
                "jitter": tb.jitter,
                "warning": [],
            }
        )
    df = pd.DataFrame(rows)
    cand = [
        i
        for i, r in df.iterrows()
        if (not r["units"] or unit_quantity(r["units"]) == "acceleration")
        and np.isfinite(r["rms_ac"])
        and r["rms_ac"] > 0
    ]
    for i, r in df.iterrows():
        w = r["warning"]
        if r["rms_ac"] == 0:
            w.append("constant")
        elif r["clip_fraction"] > 0.01:
            w.append(f"clipped ({100 * r['clip_fraction']:.3g} % at rails)")
        if r["nan_count"]:
            n_inf = int(np.isinf(record.channels[df.at[i, "channel"]]).sum())
            if n_inf < r["nan_count"]:
                w.append(f"NaN ({r['nan_count'] - n_inf} of {r['nan_count']} bad values in "
                         f"{r['nan_runs']} runs)" if n_inf else
                         f"NaN ({r['nan_count']} in {r['nan_runs']} runs)")  # fmt: skip
            if n_inf:
                w.append(f"inf ({n_inf} infinite values)")
        others = [df.at[j, "rms_ac"] for j in cand if j != i]
        if i in cand and len(others) >= 1:
            ratio = r["rms_ac"] / float(np.median(others))
            tol = unit_ratio_tolerance
            if abs(ratio / G0 - 1) <= tol:
                w.append(f"~9.81x neighbours' RMS ({ratio:.3g}x): in m/s2 among g channels?")
            elif abs(ratio * G0 - 1) <= tol:
                w.append(f"~1/9.81x neighbours' RMS ({ratio:.3g}x): in g among m/s2 channels?")
    df["warning"] = ["; ".join(w) for w in df["warning"]]
    return df.set_index("channel")
