"""Run reports: ``render_report(run_dir)`` writes report.html (self-contained) and report.md.

Layers: :mod:`.rundir` reads a run directory tolerantly, :mod:`.format` holds the pure
formatters (numbers, tables → HTML/Markdown), :mod:`.plots`, :mod:`.plot_batch` and
:mod:`.plot_sweep` the matplotlib figures (PNG bytes, style in :mod:`.plot_style`); the
sections (:mod:`.run_summary`, :mod:`.result_tables`, :mod:`.signal_sections`,
:mod:`.batch_page`) add blocks and figures to a :class:`~.builder.Builder`; :mod:`.render`
assembles and writes, :mod:`.freshness` tells whether a report is current. Importing this
package does not import matplotlib.
"""

from __future__ import annotations

from .render import ReportOutput, render_report
from .rundir import RunData, load_run

__all__ = ["ReportOutput", "RunData", "load_run", "render_report"]
