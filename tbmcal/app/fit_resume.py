"""What ``fit --resume`` reuses is checked before it is trusted.

A resumed fit replays the optimizer through the objectives history.csv recorded. A row whose
objective was edited, or that belongs to another model or other data than the run's, would
steer the search (and claim a best point it never had). :func:`verify_history` evaluates a
sample of the loaded rows again (the best row, the first, the last and a few spread between
them) and refuses, with a DataError naming history.csv and the line, when one disagrees.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._io import atomic_write_bytes
from ..calibration.evaluations import Evaluations
from ..calibration.objective import Objective
from ..exceptions import DataError
from ..rundir_schema import HISTORY_CSV

#: a recomputed objective agrees with the recorded one within this relative tolerance (the
#: kernels are deterministic; the margin covers the 12-decimal cache key of the point)
RTOL = 1e-6
#: rows re-evaluated besides the best one
SAMPLE = 4


def _rows(evals: Evaluations) -> list[tuple[int, np.ndarray, float]]:
    """(row index, unit point, objective) of every loaded row that finished (status ok)."""
    out = []
    for key, row in evals._index.items():  # noqa: SLF001 - the log's own record of rows
        f = evals._cache[key][0]  # noqa: SLF001
        if math.isfinite(f) and (evals.penalty is None or f < evals.penalty):
            out.append((row, np.frombuffer(key, dtype=float).copy(), float(f)))
    return sorted(out, key=lambda r: r[0])


def verify_history(
    evals: Evaluations, objective: Objective, fit_json: Path, kept: bytes | None
) -> int:
    """Evaluate a sample of the history's rows again; the number checked. DataError naming
    history.csv and the line of the first row whose objective disagrees; fit.json is then put
    back as it was (``kept``: its bytes before the resume)."""
    rows = _rows(evals)
    if not rows:
        return 0
    best = min(rows, key=lambda r: r[2])
    spread = np.linspace(0, len(rows) - 1, min(SAMPLE, len(rows))).round().astype(int)
    sample = {best[0]: best, **{rows[i][0]: rows[i] for i in spread}}
    picked = sorted(sample.values(), key=lambda r: r[0])
    space = evals.space
    got = objective.evaluate([space.targets(x) for _, x, _ in picked])
    for (row, _, recorded), ev in zip(picked, got, strict=True):
        now = float(ev.objective)
        if not math.isclose(now, recorded, rel_tol=RTOL, abs_tol=1e-300):
            if kept is not None:
                atomic_write_bytes(fit_json, kept)
            raise DataError(
                f"line {row + 2}: cannot resume: the recorded objective {recorded:.6g} is not "
                f"what this point gives now ({now:.6g}): the file was edited, or it belongs to "
                "another model or other data; run without --resume to start again",
                file=str(evals.path or HISTORY_CSV),
            )
    return len(picked)
