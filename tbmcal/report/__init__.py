"""Run reports: ``render_report(run_dir)`` writes report.html (self-contained) and report.md.

Layers: :mod:`.rundir` reads a run directory tolerantly, :mod:`.format` holds the pure
formatters (numbers, tables → HTML/Markdown), :mod:`.plots` the matplotlib figures (PNG bytes),
:mod:`.render` assembles and writes. Importing this package does not import matplotlib.
"""

from __future__ import annotations

from .render import ReportOutput, render_report
from .rundir import RunData, load_run

__all__ = ["ReportOutput", "RunData", "load_run", "render_report"]
