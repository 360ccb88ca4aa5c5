"""The report being built (blocks, figures, warnings) and the helpers its sections share."""

from __future__ import annotations

from collections.abc import Callable
from datetime import UTC, datetime
from types import ModuleType
from typing import Any

import numpy as np
import pandas as pd

from ..rundir_schema import stage_group
from . import format as fm


class Builder:
    """Collects blocks and figures; a plot that raises becomes a warning, not a failed report."""

    def __init__(self, progress: Callable[[str], None] | None = None) -> None:
        #: told what is drawn or rendered next (a progress line)
        self.progress = progress
        self.blocks: list[fm.Block] = []
        self.nav: list[tuple[str, str]] = []
        self.warnings: list[str] = []
        self.figures: list[fm.Figure] = []

    def tell(self, what: str) -> None:
        """Say what comes next on the progress line, if any."""
        if self.progress is not None:
            self.progress(what)

    def add(self, *blocks: fm.Block) -> None:
        self.blocks.extend(blocks)

    def section(self, title: str, anchor: str) -> None:
        self.nav.append((anchor, title))
        self.blocks.append(fm.Heading(title, 2, anchor))

    def figure(self, name: str, caption: str, make: Callable[[], bytes], only: str = "") -> bool:
        self.tell(f"drawing {name}")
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


def short_sha(s: Any) -> str:
    """The first 12 characters of a hash, for tables."""
    return f"{s[:12]}…" if isinstance(s, str) and len(s) > 12 else str(s or "–")


def utc(s: Any) -> str:
    """An ISO time as "YYYY-MM-DD HH:MM:SS UTC" ("–" when absent)."""
    if not s:
        return "–"
    try:
        return datetime.fromisoformat(str(s)).astimezone(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    except ValueError:
        return str(s)


def history_ok(h: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A history's (evaluation index, objective, which evaluations succeeded)."""
    idx = pd.to_numeric(h.get("index", pd.Series(range(len(h)))), errors="coerce").to_numpy(float)
    obj = pd.to_numeric(h["objective"], errors="coerce").to_numpy(float)
    ok = h["status"].astype(str).eq("ok").to_numpy() if "status" in h else np.isfinite(obj)
    return idx, obj, ok & np.isfinite(obj)


def stage_groups(h: pd.DataFrame) -> np.ndarray:
    """Each history row's group: its stand-in's name (``frf``, ``modal``) or ``target`` (a
    history.csv without a ``stage`` column holds the target's rows only)."""
    if "stage" not in h:
        return np.full(len(h), "target", dtype=object)
    return h["stage"].map(stage_group).to_numpy(dtype=object)


def best_so_far(h: pd.DataFrame | None) -> tuple[int, float | None, int | None]:
    """(evaluations of every stage, best objective of the target's, row of the best) of a
    history."""
    if h is None or "objective" not in h or not len(h):
        return 0, None, None
    _, obj, ok = history_ok(h)
    ok = ok & (stage_groups(h) == "target")  # a stand-in's objective is another quantity
    if not ok.any():
        return len(h), None, None
    i = int(np.argmin(np.where(ok, obj, np.inf)))
    return len(h), float(obj[i]), i


def plots_module() -> ModuleType:
    """:mod:`.plots`, imported on first use (matplotlib loads only when a plot is drawn)."""
    from . import plots

    return plots
