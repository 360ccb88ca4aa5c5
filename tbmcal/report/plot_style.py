"""The report's figure style, shared by every plot module: matplotlib on Agg (headless, no
pyplot state), the page width, colours, rc settings, and the PNG helpers."""

from __future__ import annotations

import functools
import io
import math
from collections.abc import Callable
from typing import ParamSpec

import matplotlib

matplotlib.use("Agg")  # no display: headless rendering only (before anything imports pyplot)

from matplotlib.figure import Figure  # noqa: E402

P = ParamSpec("P")

DPI = 100
WIDTH = 11.0  # in: 1100 px, the report's content width
C_MEAS, C_BEFORE, C_AFTER, C_TARGET = "#24292f", "#8c959f", "#d1242f", "#0969da"
_RC = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
}


def png(fig: Figure) -> bytes:
    """The figure as PNG bytes at DPI."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def figure(w: float, h: float) -> Figure:
    """A figure of w x h inches with constrained layout."""
    return Figure(figsize=(w, h), dpi=DPI, layout="constrained")


def styled(fn: Callable[P, bytes]) -> Callable[P, bytes]:
    """Run a plot function under the report's rc style (artists read rcParams when made)."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> bytes:
        with matplotlib.rc_context(_RC):
            return fn(*args, **kwargs)

    return wrapper


def grid(n: int, ncols: int) -> tuple[int, int]:
    """(rows, columns) of a grid for n panels in at most ncols columns."""
    ncols = max(1, min(ncols, n))
    return math.ceil(n / ncols), ncols
