"""The spectral siblings of a point: other parameter sets whose model has its frequencies.

Where the compared band holds as many of the model's modes as there are free parameters that
move them, the frequencies fix those parameters only up to a finite set (a chain's one
spectrum is not two; calibration.basins.spectral_siblings). The staged search probes these
siblings of its best probe; their end points are then candidates of other basins for global
confidence like any other.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import TbmcalError
from ..model import modal_analysis
from .fit_problem import Problem

#: the unit-cube step that tells whether a parameter moves the modes
MOVE_STEP = 0.01


def spectral_siblings(problem: Problem, x: np.ndarray) -> list[np.ndarray]:
    """The siblings of x (unit cube): varied, the free parameters that move the modes;
    matched, the model's frequencies at x within the compared band. None searched (empty)
    unless those frequencies are as many as those parameters (more frequencies than
    parameters have siblings only by chance), with one condition measured."""
    from ..calibration import basins
    from .model_metrics import measured_io

    space, sc = problem.space, problem.scenarios[0]
    if len(problem.scenarios) != 1 or sc.measurement is None or space.dim < 2:
        return []
    x = np.asarray(x, dtype=float)

    def freqs(u: np.ndarray) -> np.ndarray:
        try:
            return modal_analysis(sc.model_for(space.targets(u))[0]).frequencies_hz
        except (TbmcalError, ValueError, np.linalg.LinAlgError):
            return np.array([np.nan])

    f0 = freqs(x)
    lo, hi = measured_io(sc, problem.objective.targets.band_hz).band_hz
    sel = (f0 >= lo) & (f0 <= hi)
    movable = []
    for j in range(space.dim):
        u = x.copy()
        u[j] += MOVE_STEP if u[j] < 0.5 else -MOVE_STEP
        f1 = freqs(u)
        if f1.shape != f0.shape or np.any(np.abs(f1 - f0) > 1e-9 * np.abs(f0).max()):
            movable.append(j)
    if len(movable) < 2 or int(sel.sum()) != len(movable):
        return []

    def in_band(u: np.ndarray) -> np.ndarray:
        f = freqs(u)
        return f[sel] if f.shape == f0.shape else np.full(int(sel.sum()), np.nan)

    return basins.spectral_siblings(in_band, x, movable)
