"""The figures of a fit's report (signals, spectra, targets, search, parameters, posterior) →
PNG bytes; the style is :mod:`.plot_style`'s, the batch's drift is in :mod:`.plot_batch`, the
sweep's plot in :mod:`.plot_sweep`.

Every function takes plain arrays or DataFrames and returns the PNG; none reads files. Axes are
labelled with units; accelerations are in the report's unit (the fit's ``units``, g or m/s²).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.colors import LinearSegmentedColormap
from matplotlib.ticker import FuncFormatter, NullFormatter

from tbmcal.calibration.metrics import moving_rms

from .format import bound_position, fmt_num, fmt_unit
from .plot_style import C_AFTER, C_BEFORE, C_MEAS, C_TARGET, WIDTH, figure, grid, png, styled


def sample_rate(t: np.ndarray) -> float:
    """Sample rate (Hz) of a uniformly sampled time vector."""
    d = np.diff(np.asarray(t, dtype=float))
    d = d[np.isfinite(d) & (d > 0)]
    return float(1.0 / np.median(d)) if d.size else 1.0


def rms_envelope(t: np.ndarray, x: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """RMS over consecutive windows of window_s seconds (calibration.metrics.moving_rms);
    non-finite samples are left out of their window's mean: (window centres (s), RMS)."""
    x = np.asarray(x, dtype=float)
    n = max(1, int(round(window_s * sample_rate(t))))
    m = x.size // n
    if m == 0:
        return np.asarray(t[:1], float), np.array([np.sqrt(np.nanmean(x**2))])
    x = x[: m * n]
    centres = np.asarray(t[: m * n], float).reshape(m, n).mean(axis=1)
    ok = np.isfinite(x)
    if ok.all():
        return centres, moving_rms(x, n)
    count = ok.reshape(m, n).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return centres, moving_rms(np.where(ok, x, 0.0), n) * np.sqrt(n / count)


def readable_zoom(
    t: np.ndarray, signals: Sequence[np.ndarray | None], periods: float = 12.0
) -> float:
    """A zoom width (s) showing about ``periods`` cycles of the signals' dominant frequency,
    within 0.25–2 s."""
    fs = sample_rate(t)
    spec = None
    for x in signals:
        if x is None or not np.isfinite(x).all():
            continue
        p = np.abs(np.fft.rfft(np.asarray(x, float) - np.mean(x))) ** 2
        spec = p if spec is None else spec + p
    if spec is None or spec.size < 3 or not spec[1:].any():
        return 2.0
    f_peak = (1 + int(np.argmax(spec[1:]))) * fs / (2 * (spec.size - 1))
    return float(np.clip(periods / f_peak, 0.25, 2.0))


def zoom_window(t: np.ndarray, width_s: float) -> tuple[float, float]:
    """A window of width_s seconds centred in the record (the whole record if shorter)."""
    t0, t1 = float(np.nanmin(t)), float(np.nanmax(t))
    if t1 - t0 <= width_s:
        return t0, t1
    mid = 0.5 * (t0 + t1)
    return mid - width_s / 2, mid + width_s / 2


# -- signals -------------------------------------------------------------------------------------


@styled
def time_series(
    t: np.ndarray,
    channels: Sequence[tuple[str, np.ndarray | None, np.ndarray | None, np.ndarray | None]],
    *,
    unit: str,
    zoom_s: float | None = None,
) -> bytes:
    """Per channel (label, measured, before, after): a zoom window and the full-length moving
    RMS envelope. measured may be None (published targets): only simulated signals are drawn.
    zoom_s: the window's width in s (default: about 12 periods of the dominant frequency)."""
    unit = fmt_unit(unit)
    n = len(channels)
    fig = figure(WIDTH, 0.4 + 2.1 * n)
    gs = fig.add_gridspec(n, 2, width_ratios=[1.0, 1.35])
    t = np.asarray(t, dtype=float)
    if zoom_s is None:
        zoom_s = readable_zoom(t, [c[1] if c[1] is not None else c[3] for c in channels])
    a, b = zoom_window(t, zoom_s)
    zm = (t >= a) & (t <= b)
    dur = float(t[-1] - t[0]) if t.size > 1 else 1.0
    win = max(dur / 120.0, 4.0 / sample_rate(t))
    for i, (label, meas, before, after) in enumerate(channels):
        az = fig.add_subplot(gs[i, 0])
        ae = fig.add_subplot(gs[i, 1])
        for ax, kind in ((az, "zoom"), (ae, "env")):
            for sig, name, style in (
                # measured solid black, the calibrated model dashed red on top: where they
                # agree the black shows through the dashes' gaps, where they part both show
                (meas, "measured", {"color": C_MEAS, "lw": 1.1, "zorder": 3}),
                (before, "before", {"color": C_BEFORE, "lw": 0.9, "ls": ":", "zorder": 2}),
                (
                    after,
                    "calibrated",
                    {"color": C_AFTER, "lw": 1.5, "ls": (0, (5, 3)), "zorder": 4},
                ),  # fmt: skip
            ):
                if sig is None:
                    continue
                sig = np.asarray(sig, dtype=float)
                if not np.isfinite(sig).any():
                    continue
                if kind == "zoom":
                    ax.plot(t[zm], sig[zm], label=name, **style)
                else:
                    tc, r = rms_envelope(t, sig, win)
                    ax.plot(tc, r, label=name, **style)
        az.set_title(f"{label}: {b - a:.3g} s window")
        ae.set_title(f"{label}: moving RMS, {win:.2g} s windows, whole record")
        az.set_ylabel(f"acceleration ({unit})")
        ae.set_ylabel(f"RMS ({unit})")
        ae.set_ylim(bottom=0)
        if i == n - 1:
            az.set_xlabel("time (s)")
            ae.set_xlabel("time (s)")
        if i == 0:
            az.legend(loc="upper right", ncols=3, frameon=False)
    return png(fig)


@styled
def psd_overlay(
    t: np.ndarray,
    channels: Sequence[tuple[str, np.ndarray | None, np.ndarray | None, np.ndarray | None]],
    *,
    unit: str,
    natural_hz: Sequence[float] = (),
    ncols: int = 2,
) -> bytes:
    """Welch PSD per channel (label, measured, before, after), log y, with the model's natural
    frequencies (after calibration) as dotted vertical lines."""
    from scipy.signal import welch

    unit = fmt_unit(unit)
    fs = sample_rate(t)
    n = len(channels)
    rows, cols = grid(n, ncols)
    fig = figure(WIDTH, 0.5 + 2.9 * rows)
    axes = fig.subplots(rows, cols, squeeze=False)
    nper = int(min(len(t), 2 ** int(np.ceil(np.log2(max(fs * 4.0, 256))))))
    fmax = fs / 2
    for k, (label, meas, before, after) in enumerate(channels):
        ax = axes[k // cols][k % cols]
        spectra: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for sig, name, style in (
            (meas, "measured", {"color": C_MEAS, "lw": 0.9, "zorder": 4}),
            (before, "before", {"color": C_BEFORE, "lw": 0.9, "ls": "--", "zorder": 2}),
            (after, "after", {"color": C_AFTER, "lw": 2.0, "alpha": 0.6, "zorder": 3}),
        ):
            if sig is None:
                continue
            x = np.asarray(sig, dtype=float)
            if not np.isfinite(x).all() or not np.any(x):
                continue
            f, p = welch(x, fs=fs, nperseg=nper)
            spectra[name] = (f[1:], p[1:])
            ax.semilogy(f[1:], p[1:], label=name, **style)
        (ylo, yhi), xhi = psd_limits(spectra, fmax)
        nat = [f for f in natural_hz if f is not None and 0 < f < xhi]
        for j, fn in enumerate(nat):
            ax.axvline(
                fn, color=C_TARGET, lw=0.8, ls=":", label="natural frequencies" if j == 0 else None
            )
        ax.set_xlim(0, xhi)
        if yhi > ylo > 0:
            ax.set_ylim(ylo, yhi)
        ax.set_title(label)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"PSD (({unit})²/Hz)")
        if k == 0:
            ax.legend(loc="upper right", frameon=False)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    return png(fig)


#: decades of PSD shown below the data's peak (the dynamic range of a good accelerometer log)
PSD_DECADES = 7.0


def psd_limits(
    spectra: Mapping[str, tuple[np.ndarray, np.ndarray]], fmax: float
) -> tuple[tuple[float, float], float]:
    """((y low, y high), x high) of a PSD panel: y from the data's (measured, else every
    curve's) peak down to its floor, at most PSD_DECADES decades, so a filtered band's
    roll-off or a model's 1e-20 tail does not squash the data to a line; x up to where the
    data leave that range for good (a filter's stop band), else Nyquist."""
    ref = [spectra["measured"]] if "measured" in spectra else list(spectra.values())
    p_all = np.concatenate([p for _, p in spectra.values()]) if spectra else np.zeros(0)
    p_ref = np.concatenate([p for _, p in ref]) if ref else np.zeros(0)
    p_ref = p_ref[np.isfinite(p_ref) & (p_ref > 0)]
    p_all = p_all[np.isfinite(p_all) & (p_all > 0)]
    if not p_ref.size:
        return (0.0, 0.0), fmax
    hi = float(max(p_ref.max(), p_all.max())) * 3.0
    floor = float(np.percentile(p_ref, 2)) / 3.0
    lo = max(floor, hi * 10.0**-PSD_DECADES)
    xhi = fmax
    f, p = ref[0]
    inside = f[p > hi * 10.0**-PSD_DECADES]  # beyond: a stop band below the range shown
    if inside.size and inside.max() < 0.8 * fmax:
        xhi = float(min(fmax, 1.15 * inside.max()))
    return (lo, hi), xhi


@styled
def target_bars(
    labels: Sequence[str],
    target: Sequence[float],
    before: Sequence[float],
    after: Sequence[float],
    *,
    ylabel: str,
    target_label: str = "target",
) -> bytes:
    """Grouped bars per item: target (measured or published), simulated before and after."""
    n = len(labels)
    fig = figure(min(WIDTH, 2.5 + 0.9 * n), 3.4)
    ax = fig.add_subplot()
    x = np.arange(n)
    w = 0.27
    ax.bar(x - w, target, w, label=target_label, color=C_TARGET)
    ax.bar(x, before, w, label="before", color=C_BEFORE)
    ax.bar(x + w, after, w, label="after", color=C_AFTER)
    ax.set_xticks(x, labels, rotation=30 if n > 6 else 0, ha="right" if n > 6 else "center")
    ax.set_ylabel(ylabel)
    ax.grid(axis="x", visible=False)
    ax.legend(frameon=False, ncols=3, loc="upper center", bbox_to_anchor=(0.5, 1.15))
    return png(fig)


@styled
def error_bars(labels: Sequence[str], before: Sequence[float], after: Sequence[float]) -> bytes:
    """Grouped bars per sensor: the error (%) before and after calibration."""
    n = len(labels)
    fig = figure(min(WIDTH, 2.5 + 0.7 * n), 3.4)
    ax = fig.add_subplot()
    x = np.arange(n)
    w = 0.38
    ax.bar(x - w / 2, before, w, label="before", color=C_BEFORE)
    ax.bar(x + w / 2, after, w, label="after", color=C_AFTER)
    ax.set_xticks(x, labels, rotation=30 if n > 6 else 0, ha="right" if n > 6 else "center")
    ax.set_ylabel("error (%)")
    ax.grid(axis="x", visible=False)
    ax.legend(frameon=False, ncols=2, loc="upper center", bbox_to_anchor=(0.5, 1.15))
    return png(fig)


# -- the search ----------------------------------------------------------------------------------


@styled
def convergence(
    index: np.ndarray,
    objective: np.ndarray,
    ok: np.ndarray,
    *,
    objective_before: float | None = None,
    metric: str = "",
    groups: Sequence[str] | None = None,
) -> bytes:
    """Objective per evaluation (points), best so far (line), log y; failed ones as ticks. With
    ``groups`` (each row's stage group: a stand-in's name or ``target``) one panel per group,
    in the order they ran, on one evaluation axis: each minimises its own objective."""
    index = np.asarray(index, dtype=float)
    obj = np.asarray(objective, dtype=float)
    ok = np.asarray(ok, dtype=bool) & np.isfinite(obj) & (obj > 0)
    g = np.asarray(groups if groups is not None else ["target"] * len(obj), dtype=object)
    names = list(dict.fromkeys(g.tolist())) or ["target"]
    fig = figure(WIDTH, 0.6 + 2.6 * len(names) if len(names) > 1 else 3.6)
    axes = fig.subplots(len(names), 1, squeeze=False, sharex=True)[:, 0]
    for ax, name in zip(axes, names, strict=True):
        sel = g == name
        idx, f, good_rows = index[sel], obj[sel], ok[sel]
        if good_rows.any():
            ax.scatter(idx[good_rows], f[good_rows], s=9, color=C_BEFORE, alpha=0.7,
                       label="evaluation", lw=0)  # fmt: skip
            best = np.minimum.accumulate(np.where(good_rows, f, np.inf))
            good = np.isfinite(best)
            ax.step(idx[good], best[good], where="post", color=C_AFTER, lw=1.6,
                    label="best so far")  # fmt: skip
            ax.set_yscale("log")
        if (~good_rows).any():
            lo = ax.get_ylim()[0] if good_rows.any() else 0.0
            ax.plot(idx[~good_rows], np.full((~good_rows).sum(), lo), "x", color="#cf222e", ms=4,
                    label="failed evaluation", clip_on=False)  # fmt: skip
        before = objective_before if name == "target" else None
        if before is not None and np.isfinite(before) and before > 0:
            ax.axhline(before, color=C_TARGET, lw=0.9, ls="--", label="initial config")
        what = f"objective ({metric})" if metric and name == "target" else "objective"
        if name != "target":
            what = f"{name} objective"
        ax.set_ylabel(what)
        if len(names) > 1:
            role = "stand-in stage" if name != "target" else "the target"
            ax.set_title(f"{name} ({role}): {int(sel.sum())} evaluations", loc="left")
        ax.legend(frameon=False, loc="upper right")
    axes[-1].set_xlabel("evaluation index (every stage, in the order they ran)")
    return png(fig)


@styled
def parameter_traces(
    index: np.ndarray,
    values: Mapping[str, np.ndarray],
    *,
    scales: Mapping[str, str],
    bounds: Mapping[str, tuple[float, float]] = {},  # noqa: B006 - read only
    best: Mapping[str, float] = {},  # noqa: B006 - read only
    ncols: int = 2,
    units: Mapping[str, str] = {},  # noqa: B006 - read only
) -> bytes:
    """Each parameter's value per evaluation (log y for log-scale ones), bounds dashed; units:
    each parameter's unit (y label)."""
    names = list(values)
    rows, cols = grid(len(names), ncols)
    fig = figure(WIDTH, 0.4 + 2.3 * rows)
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    for k, name in enumerate(names):
        ax = axes[k // cols][k % cols]
        v = np.asarray(values[name], dtype=float)
        ax.plot(index, v, ".", ms=3, color=C_BEFORE, alpha=0.8)
        if name in best and best[name] is not None:
            ax.axhline(best[name], color=C_AFTER, lw=1.2, label="calibrated")
        for bnd in bounds.get(name, ()):
            ax.axhline(bnd, color="#57606a", lw=0.8, ls="--")
        if scales.get(name) == "log" and np.nanmin(v) > 0:
            ax.set_yscale("log")
        ax.set_title(name)
        ax.set_ylabel(f"value [{fmt_unit(units.get(name) or '-')}]")
        if k // cols == rows - 1 or k + cols >= len(names):
            ax.set_xlabel("evaluation index")
            ax.tick_params(labelbottom=True)
        if k == 0 and best:
            ax.legend(frameon=False, loc="upper right")
    for k in range(len(names), rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    return png(fig)


@styled
def parameter_positions(
    names: Sequence[str],
    value: Sequence[float],
    initial: Sequence[float],
    bounds: Sequence[tuple[float, float]],
    scales: Sequence[str],
    flagged: Sequence[bool],
    intervals: Sequence[Sequence[float] | None] | None = None,
) -> bytes:
    """Each parameter's calibrated (and initial) value as a position within its bounds, with its
    95 % interval (SI [lo, hi] or None per parameter) as a band."""
    n = len(names)
    fig = figure(WIDTH * 0.8, 0.8 + 0.42 * n)
    ax = fig.add_subplot()
    y = np.arange(n)[::-1]
    ivs = list(intervals) if intervals is not None else [None] * n
    rows = zip(y, value, initial, bounds, scales, flagged, ivs, strict=True)
    for yi, v, v0, (lo, hi), sc, fl, iv in rows:
        ax.barh(yi, 1.0, height=0.5, color="#eaeef2", edgecolor="#d0d7de")
        band = [bound_position(e, lo, hi, sc) for e in iv] if iv is not None else [None]
        if None not in band:
            color = "#cf222e" if fl else C_TARGET
            ax.barh(yi, max(band[1] - band[0], 0.004), left=band[0], height=0.32, color=color,
                    alpha=0.35, linewidth=0)  # fmt: skip
        p = bound_position(v, lo, hi, sc)
        p0 = bound_position(v0, lo, hi, sc)
        if p0 is not None:
            ax.plot(p0, yi, "o", mfc="white", mec="#57606a", ms=6)
        if p is not None:
            ax.plot(p, yi, "D", color="#cf222e" if fl else C_TARGET, ms=7)
        ax.text(-0.01, yi, fmt_num(lo, 3), ha="right", va="center", fontsize=8)
        ax.text(
            1.01,
            yi,
            fmt_num(hi, 3) + ("  (log)" if sc == "log" else ""),
            ha="left",
            va="center",
            fontsize=8,
        )
    ax.set_yticks(y, [f"{nm} = {fmt_num(v)}" for nm, v in zip(names, value, strict=True)])
    ax.tick_params(axis="y", length=0, pad=48)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.7, n - 0.3)
    ax.set_xticks([0, 0.25, 0.5, 0.75, 1.0], ["lower", "", "middle", "", "upper"])
    ax.set_xlabel(
        "position within bounds (◇ calibrated, band 95 % interval, ○ initial; red: flagged)"
    )
    ax.grid(axis="y", visible=False)
    for s in ("left", "bottom"):
        ax.spines[s].set_visible(False)
    return png(fig)


_CORR = LinearSegmentedColormap.from_list("corr", ["#0550ae", "#f6f8fa", "#cf222e"])


@styled
def correlation_heatmap(names: Sequence[str], corr: np.ndarray) -> bytes:
    """The parameter correlation matrix, annotated; undefined entries grey."""
    c = np.asarray(corr, dtype=float)
    n = len(names)
    side = min(7.5, 1.8 + 0.62 * n)
    fig = figure(side + 1.2, side)
    ax = fig.add_subplot()
    cmap = _CORR.with_extremes(bad="#d0d7de")
    im = ax.imshow(np.ma.masked_invalid(c), cmap=cmap, vmin=-1, vmax=1)
    if n <= 16:
        for i in range(n):
            for j in range(n):
                v = c[i, j]
                txt = "–" if not np.isfinite(v) else f"{v:.2f}"
                ax.text(
                    j,
                    i,
                    txt,
                    ha="center",
                    va="center",
                    fontsize=8 if n < 10 else 6,
                    color="white" if np.isfinite(v) and abs(v) > 0.6 else "#1f2328",
                )
    ax.set_xticks(range(n), names, rotation=45, ha="right")
    ax.set_yticks(range(n), names)
    ax.grid(False)
    fig.colorbar(im, ax=ax, shrink=0.8, label="correlation")
    ax.set_title("parameter correlation (Gauss-Newton covariance at the optimum)")
    return png(fig)


@styled
def corner_plot(
    names: Sequence[str],
    samples_si: np.ndarray,
    truths: Sequence[float] | None = None,
    *,
    scales: Sequence[str] | None = None,
) -> bytes:
    """Posterior samples (k, n) in SI: marginal histograms on the diagonal, 2-D histograms of
    each pair below it; log axes where ``scales`` says ``log``; ``truths`` drawn as lines."""
    x = np.asarray(samples_si, dtype=float)
    if x.ndim != 2 or x.shape[1] != len(names) or x.shape[0] < 2:
        raise ValueError(f"samples must be (k >= 2, {len(names)}), got {x.shape}")
    n = len(names)
    sc = list(scales) if scales is not None else ["linear"] * n
    logs = [s == "log" and bool(np.all(x[:, j] > 0)) for j, s in enumerate(sc)]
    side = min(WIDTH, 1.2 + 2.2 * n)
    fig = figure(side, side)
    axes = fig.subplots(n, n, squeeze=False)
    nb = int(np.clip(np.sqrt(x.shape[0]) / 2, 10, 40))

    def edges(j: int) -> np.ndarray:
        lo, hi = float(np.min(x[:, j])), float(np.max(x[:, j]))
        if logs[j]:
            if hi <= lo:
                lo, hi = lo / 1.001, hi * 1.001
            return np.geomspace(lo, hi, nb + 1)
        if hi <= lo:
            lo, hi = lo - 0.5 * (abs(lo) or 1) * 1e-3, hi + 0.5 * (abs(hi) or 1) * 1e-3
        return np.linspace(lo, hi, nb + 1)

    e = [edges(j) for j in range(n)]
    for i in range(n):
        for j in range(n):
            ax = axes[i][j]
            if j > i:
                ax.set_visible(False)
                continue
            if i == j:
                ax.hist(x[:, j], bins=e[j], color=C_TARGET, histtype="stepfilled", alpha=0.6)
                q = np.quantile(x[:, j], [0.025, 0.5, 0.975])
                for v, ls in zip(q, (":", "-", ":"), strict=True):
                    ax.axvline(v, color=C_MEAS, ls=ls, lw=0.8)
                ax.set_yticks([])
                ax.set_title(f"{names[j]} = {fmt_num(q[1], 3)}", fontsize=8)
            else:
                ax.hist2d(x[:, j], x[:, i], bins=[e[j], e[i]], cmap="Blues", cmin=1)
                ax.set_yscale("log" if logs[i] else "linear")
                if truths is not None:
                    ax.axhline(truths[i], color=C_AFTER, lw=0.8)
            ax.set_xscale("log" if logs[j] else "linear")
            ax.set_xlim(e[j][0], e[j][-1])
            if truths is not None:
                ax.axvline(truths[j], color=C_AFTER, lw=0.8)
            if i < n - 1:
                ax.tick_params(labelbottom=False)
            else:
                ax.set_xlabel(names[j])
            if j > 0 or i == 0:
                ax.tick_params(labelleft=False)
            else:
                ax.set_ylabel(names[i])
            ax.tick_params(labelsize=7)
            ax.grid(False)
    fig.suptitle(
        f"posterior samples ({x.shape[0]}): 2.5 / 50 / 97.5 % quantiles"
        + (", red: reference values" if truths is not None else "")
    )
    return png(fig)


# -- modal figures -------------------------------------------------------------------------------


@styled
def frf_overlay(
    frf: Mapping[str, Mapping[str, np.ndarray]], *, unit: str = "", ncols: int = 2
) -> bytes:
    """Per output/input pair (label → f_hz, measured_abs, before_abs, after_abs, coherence):
    |H| on log axes, measured solid black (faded where the coherence is below 0.5), the model
    before dotted grey and after dashed red; the coherence on a twin axis."""
    names = list(frf)
    rows, cols = grid(len(names), ncols)
    fig = figure(WIDTH, 0.5 + 2.8 * rows)
    axes = fig.subplots(rows, cols, squeeze=False)
    for k, name in enumerate(names):
        ax = axes[k // cols][k % cols]
        d = frf[name]
        f = np.asarray(d["f_hz"], dtype=float)
        meas = np.asarray(d["measured_abs"], dtype=float)
        coh = np.asarray(d.get("coherence", np.ones_like(f)), dtype=float)
        ax.plot(f, meas, color=C_MEAS, lw=0.6, alpha=0.35)
        ax.plot(f, np.where(coh >= 0.5, meas, np.nan), color=C_MEAS, lw=1.2, label="measured (H1)")
        ax.plot(f, d["before_abs"], color=C_BEFORE, lw=1.0, ls=":", label="model before")
        ax.plot(f, d["after_abs"], color=C_AFTER, lw=1.5, ls=(0, (5, 3)), label="model after")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.set_title(name)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"|H| ({fmt_unit(unit)})" if unit else "|H|")
        tw = ax.twinx()
        tw.plot(f, coh, color=C_TARGET, lw=0.7, alpha=0.5)
        tw.set_ylim(0, 1.05)
        tw.set_ylabel("coherence γ²", color=C_TARGET)
        if k == 0:
            ax.legend(frameon=False, loc="lower left", fontsize="small")
    for k in range(len(names), rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    return png(fig)


@styled
def mac_matrix(measured_hz: Sequence[float], model_hz: Sequence[float], mac: np.ndarray) -> bytes:
    """MAC of each measured mode (rows) against each model mode (columns), values written in
    the cells; 1 = the same shape at the sensors."""
    m = np.asarray(mac, dtype=float)
    fig = figure(min(WIDTH, 2.0 + 0.9 * m.shape[1]), 1.2 + 0.55 * m.shape[0])
    ax = fig.add_subplot()
    im = ax.imshow(m, vmin=0.0, vmax=1.0, cmap="Blues", aspect="auto")
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            ax.text(j, i, f"{m[i, j]:.2f}", ha="center", va="center", fontsize=8,
                    color="white" if m[i, j] > 0.6 else "black")  # fmt: skip
    ticks = [f"{k + 1}\n{fmt_num(f, 3)} Hz" for k, f in enumerate(model_hz)]
    ax.set_xticks(range(m.shape[1]), ticks, fontsize=8)
    ax.set_yticks(range(m.shape[0]), [f"{fmt_num(f, 3)} Hz" for f in measured_hz], fontsize=8)
    ax.set_xlabel("model mode (calibrated)")
    ax.set_ylabel("measured mode")
    fig.colorbar(im, ax=ax, label="MAC")
    return png(fig)
