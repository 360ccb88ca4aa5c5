"""The sweep's plot → PNG bytes: ``sweep.png``, RMS per sensor against the swept value."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .plot_style import figure, png

if TYPE_CHECKING:
    from tbmcal.app.sweep import SweepResult

PLOT_UNITS = {"m/s2": "m/s²", "rad/s2": "rad/s²"}


def sweep_rms(r: SweepResult) -> bytes:
    """``sweep.png``: RMS per sensor against the value (one axis per sensor unit), with the
    95 % band shaded when there is one."""
    x = np.asarray(r.values, dtype=float)
    order = np.argsort(x, kind="stable")
    groups = list(dict.fromkeys(r.units))
    fig = figure(9.0, 3.2 * len(groups) + 0.6)
    axes = fig.subplots(len(groups), 1, squeeze=False)[:, 0]
    failed = x[[s != "ok" for s in r.status]]
    logx = bool(np.all(x > 0) and x.max() / x.min() >= 10)
    for ax, unit in zip(axes, groups, strict=True):
        for j, s in enumerate(r.sensors):
            if r.units[j] == unit:
                (line,) = ax.plot(x[order], r.rms[order, j], marker="o", ms=4, label=s)
                if r.lo is not None and r.hi is not None:
                    ax.fill_between(x[order], r.lo[order, j], r.hi[order, j], alpha=0.2, lw=0,
                                    color=line.get_color(),
                                    label=f"{s}: 95 % band ({r.draws} draws)")  # fmt: skip
        for k, xf in enumerate(failed):
            ax.axvline(xf, color="#d1242f", ls=":", lw=1, label="failed" if k == 0 else None)
        if logx:
            ax.set_xscale("log")
        what = {"m/s2": "RMS acceleration", "m/s": "RMS velocity", "m": "RMS displacement",
                "rad/s2": "RMS angular acceleration", "rad/s": "RMS angular velocity",
                "rad": "RMS rotation"}  # fmt: skip
        ax.set_ylabel(f"{what.get(unit, 'RMS')} [{PLOT_UNITS.get(unit, unit)}]")
        ax.set_xlabel(f"{r.param.name} [{r.param.unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    axes[0].set_title(f"sensor RMS against {r.param.name}")
    return png(fig)
